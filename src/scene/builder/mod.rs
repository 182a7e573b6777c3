//! Turns parsed directives into a [`Scene`]: the graphics state (transforms, materials,
//! area lights, named things), shapes, lights, textures, camera and options.
//!
//! One file per part: [`directives`] dispatches the parser's directives by group,
//! [`shapes`], [`materials`], [`textures`] and [`lights`] build one kind of thing each (one
//! function per type), and [`options`] turns the recorded options into the camera, film,
//! sampler, filter and integrator of the final [`Scene`].
//!
//! [`Scene`]: super::Scene

mod directives;
mod lights;
mod materials;
mod media;
mod options;
mod shapes;
mod textures;

use super::error::{Loc, SceneError, Warning};
use super::params::ParamSet;
use crate::accel::{Geometry, PrimInfo};
use crate::geometry::animated::AnimatedTransform;
use crate::geometry::Transform;
use crate::lights::Light;
use crate::materials::Material;
use crate::shapes::NONE;
use crate::textures::mipmap::MipMap;
use crate::textures::Textures;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

/// A material as declared, kept so shapes can override its parameters.
#[derive(Debug)]
struct MaterialDesc {
    ty: String,
    params: ParamSet,
    loc: Loc,
    /// the material built with no overrides
    id: u32,
}

#[derive(Clone, Debug)]
struct AreaLightDesc {
    ty: String,
    params: Rc<ParamSet>,
    loc: Loc,
    /// unused parameters were reported (after the first shape read them)
    reported: Rc<std::cell::Cell<bool>>,
}

#[derive(Clone, Debug)]
struct GraphicsState {
    ctm: [Transform; 2],
    active: [bool; 2],
    reverse_orientation: bool,
    material: Option<Rc<MaterialDesc>>,
    area_light: Option<AreaLightDesc>,
    named_materials: Rc<HashMap<String, Rc<MaterialDesc>>>,
    float_textures: Rc<HashMap<String, u32>>,
    spectrum_textures: Rc<HashMap<String, u32>>,
    /// `MediumInterface`: (inside, outside) medium ids, NONE for vacuum
    medium: [u32; 2],
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Block {
    Attribute,
    Transform,
    Object,
}

struct OptionDesc {
    ty: String,
    params: ParamSet,
    loc: Loc,
}

/// Receives directives and builds the scene.
pub struct Builder {
    main_dir: PathBuf,
    gs: GraphicsState,
    stack: Vec<(GraphicsState, Block, Loc)>,
    named_coords: HashMap<String, [Transform; 2]>,
    camera: Option<(OptionDesc, Transform)>,
    film: Option<OptionDesc>,
    sampler: Option<OptionDesc>,
    filter: Option<OptionDesc>,
    integrator: Option<OptionDesc>,
    world_begun: bool,
    world_ended: bool,
    geometry: Geometry,
    prims: Vec<PrimInfo>,
    materials: Vec<Material>,
    textures: Textures,
    lights: Vec<Light>,
    objects: HashMap<String, u32>,
    current_object: Option<(String, Vec<PrimInfo>)>,
    warnings: Vec<Warning>,
    warned: HashSet<String>,
    default_material: Option<u32>,
    image_cache: HashMap<String, Arc<MipMap>>,
    /// alpha and shadow-alpha textures of the shape being built
    current_alpha: (u32, u32),
    /// directory of the file with the Camera directive (for a lens file)
    camera_dir: PathBuf,
    fourier_cache: HashMap<String, &'static crate::bsdf::ext::fourier::FourierTable>,
    /// render at this resolution instead of the film's (previews, tests)
    pub resolution_override: Option<[usize; 2]>,
    /// `TransformTimes` (0, 1)
    transform_times: (f32, f32),
    /// the camera's motion, when its transform is animated
    camera_motion: Option<AnimatedTransform>,
    /// where each light of `lights` was declared (for errors about its power)
    light_locs: Vec<Loc>,
    /// FNV-1a 64 of the texts of the scene files parsed (with their includes)
    pub(crate) source_hash: u64,
    /// the contents of every file read while building (meshes, images, tables as well)
    reads: crate::fileio::ContentHash,
    /// subsurface profile tables by (g, η) bits
    bssrdf_tables: HashMap<(u32, u32), Arc<crate::bssrdf::BssrdfTable>>,
    /// `MakeNamedMedium`: the media and their names
    media: Vec<crate::media::Medium>,
    named_media: HashMap<String, u32>,
    /// medium interfaces of shapes (index 0: none)
    interfaces: Vec<[u32; 2]>,
    /// the medium of each light of `lights`
    light_media: Vec<u32>,
    /// the camera's medium
    camera_medium: u32,
}

const UNKNOWN_TEXTURE: u32 = u32::MAX - 1;

fn err(loc: &Loc, msg: impl Into<String>) -> SceneError {
    SceneError::at(loc, msg)
}

impl Builder {
    /// A builder resolving relative paths against `main_dir` (as well as each file's own
    /// directory).
    pub fn new(main_dir: &Path) -> Builder {
        Builder {
            main_dir: main_dir.to_path_buf(),
            gs: GraphicsState {
                ctm: [Transform::IDENTITY; 2],
                active: [true, true],
                reverse_orientation: false,
                material: None,
                area_light: None,
                named_materials: Rc::new(HashMap::new()),
                float_textures: Rc::new(HashMap::new()),
                spectrum_textures: Rc::new(HashMap::new()),
                medium: [NONE, NONE],
            },
            stack: Vec::new(),
            named_coords: HashMap::new(),
            camera: None,
            film: None,
            sampler: None,
            filter: None,
            integrator: None,
            world_begun: false,
            world_ended: false,
            geometry: Geometry::default(),
            prims: Vec::new(),
            materials: Vec::new(),
            textures: Textures::default(),
            lights: Vec::new(),
            objects: HashMap::new(),
            current_object: None,
            warnings: Vec::new(),
            warned: HashSet::new(),
            default_material: None,
            image_cache: HashMap::new(),
            current_alpha: (NONE, NONE),
            camera_dir: main_dir.to_path_buf(),
            fourier_cache: HashMap::new(),
            resolution_override: None,
            transform_times: (0.0, 1.0),
            camera_motion: None,
            bssrdf_tables: HashMap::new(),
            media: Vec::new(),
            named_media: HashMap::new(),
            interfaces: vec![[NONE, NONE]],
            light_media: Vec::new(),
            camera_medium: NONE,
            light_locs: Vec::new(),
            source_hash: crate::integrators::sppm::state::FNV_START,
            reads: crate::fileio::ContentHash::start(),
        }
    }

    fn warn(&mut self, loc: &Loc, msg: impl Into<String>) {
        self.warnings.push(Warning {
            loc: Some(loc.clone()),
            message: msg.into(),
        });
    }

    /// Warn once per key.
    fn warn_once(&mut self, key: &str, loc: &Loc, msg: impl Into<String>) {
        if self.warned.insert(key.to_string()) {
            self.warn(loc, msg);
        }
    }

    fn check_unused(&mut self, ps: &ParamSet, what: &str) {
        let w = ps.unused(what);
        self.warnings.extend(w);
    }

    fn apply(&mut self, t: Transform) {
        for i in 0..2 {
            if self.gs.active[i] {
                self.gs.ctm[i] = self.gs.ctm[i] * t;
            }
        }
    }

    fn set(&mut self, t: Transform) {
        for i in 0..2 {
            if self.gs.active[i] {
                self.gs.ctm[i] = t;
            }
        }
    }

    fn ctm(&self) -> Transform {
        self.gs.ctm[0]
    }

    fn resolve(&self, dir: &Path, file: &str) -> PathBuf {
        let p = dir.join(file);
        if p.exists() {
            return p;
        }
        let q = self.main_dir.join(file);
        if q.exists() {
            q
        } else {
            p
        }
    }

    fn dirs<'a>(&'a self, dir: &'a Path) -> [&'a Path; 2] {
        [dir, self.main_dir.as_path()]
    }

    fn need_world(&self, loc: &Loc, what: &str) -> Result<(), SceneError> {
        if !self.world_begun {
            return Err(err(loc, format!("{what} is only allowed after WorldBegin")));
        }
        if self.world_ended {
            return Err(err(loc, format!("{what} after WorldEnd")));
        }
        Ok(())
    }

    /// A rendering option (Film, Sampler, ...), which must come before WorldBegin.
    fn option(
        &self,
        what: &str,
        ty: String,
        params: ParamSet,
        loc: &Loc,
    ) -> Result<OptionDesc, SceneError> {
        self.need_options(loc, what)?;
        Ok(OptionDesc {
            ty,
            params,
            loc: loc.clone(),
        })
    }

    fn need_options(&self, loc: &Loc, what: &str) -> Result<(), SceneError> {
        if self.world_begun {
            return Err(err(loc, format!("{what} must come before WorldBegin")));
        }
        Ok(())
    }
}
