//! Turns parsed directives into a [`Scene`]: the graphics state (transforms, materials,
//! area lights, named things), shapes, lights, textures, camera and options.

use super::error::{Loc, SceneError, Warning};
use super::params::ParamSet;
use super::parser::{ActiveKind, Directive, ParserTarget};
use super::{SamplerSettings, Scene};
use crate::accel::{Geometry, Instance, PrimInfo, PrimSet, ShapeRef};
use crate::camera::{Camera, Projection};
use crate::film::FilmSettings;
use crate::geometry::animated::AnimatedTransform;
use crate::geometry::{matrix_from_pbrt, vec2, vec3, Bounds3, Transform, Vec3};
use crate::integrators::{IntegratorSettings, SppmSettings};
use crate::lights::{AreaShape, EnvMap, Light};
use crate::materials::{Material, MaterialKind};
use crate::shapes::{loopsubdiv, ply, Quadric, QuadricKind, TriangleMesh, NONE};
use crate::spectral;
use crate::spectrum::Rgb;
use crate::textures::mipmap::{FilterMode, MipMap, WrapMode};
use crate::textures::{AaMode, Mapping2D, Texture, Textures};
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
    /// subsurface profile tables by (g, η) bits
    bssrdf_tables: HashMap<(u32, u32), Arc<crate::bssrdf::BssrdfTable>>,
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

    /// A light's image map (infinite, goniometric, projection) as pbrt-v3 reads it: float
    /// files as stored, 8-bit files as value / 255 with no sRGB decoding (pbrt-v3's image
    /// reader decodes nothing; only image *textures* apply their `gamma` parameter).
    fn load_light_image(
        &self,
        path: &Path,
        floc: &Loc,
        what: &str,
    ) -> Result<(usize, usize, Vec<Rgb>), SceneError> {
        if !path.exists() {
            return Err(err(
                floc,
                format!("{what} '{}': file not found", path.display()),
            ));
        }
        let img = crate::imageio::read_image(path).map_err(|e| err(floc, e.message))?;
        let texels = img
            .image
            .pixels
            .iter()
            .map(|p| Rgb::from_array(*p))
            .collect();
        Ok((img.image.width, img.image.height, texels))
    }

    fn need_options(&self, loc: &Loc, what: &str) -> Result<(), SceneError> {
        if self.world_begun {
            return Err(err(loc, format!("{what} must come before WorldBegin")));
        }
        Ok(())
    }

    // ---- textures -------------------------------------------------------------------

    fn float_tex(
        &mut self,
        geom: Option<&ParamSet>,
        mat: &ParamSet,
        name: &str,
        default: f32,
    ) -> Result<u32, SceneError> {
        for ps in geom.into_iter().chain(std::iter::once(mat)) {
            if let Some((tname, loc)) = ps.texture(name)? {
                return match self.gs.float_textures.get(&tname) {
                    Some(&UNKNOWN_TEXTURE) => Ok(self.textures.float_const(default)),
                    Some(&id) => Ok(id),
                    None => Err(err(&loc, format!("undefined float texture \"{tname}\""))),
                };
            }
            if let Some(v) = ps.float(name)? {
                return Ok(self.textures.float_const(v));
            }
        }
        Ok(self.textures.float_const(default))
    }

    fn float_tex_opt(
        &mut self,
        geom: Option<&ParamSet>,
        mat: &ParamSet,
        name: &str,
    ) -> Result<Option<u32>, SceneError> {
        let present = geom.map(|g| g.has(name)).unwrap_or(false) || mat.has(name);
        if present {
            Ok(Some(self.float_tex(geom, mat, name, 0.0)?))
        } else {
            Ok(None)
        }
    }

    fn spectrum_tex(
        &mut self,
        geom: Option<&ParamSet>,
        mat: &ParamSet,
        dir: &Path,
        name: &str,
        default: Rgb,
    ) -> Result<u32, SceneError> {
        for ps in geom.into_iter().chain(std::iter::once(mat)) {
            if let Some((tname, loc)) = ps.texture(name)? {
                return match self.gs.spectrum_textures.get(&tname) {
                    Some(&UNKNOWN_TEXTURE) => Ok(self.textures.spectrum_const(default)),
                    Some(&id) => Ok(id),
                    None => Err(err(&loc, format!("undefined spectrum texture \"{tname}\""))),
                };
            }
            if let Some(v) = ps.spectrum(name, &self.dirs(dir))? {
                return Ok(self.textures.spectrum_const(v));
            }
        }
        Ok(self.textures.spectrum_const(default))
    }

    fn make_texture(
        &mut self,
        name: String,
        ty: &str,
        class: &str,
        params: ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let is_float = match ty {
            "float" => true,
            "spectrum" | "color" | "rgb" => false,
            other => {
                return Err(err(
                    loc,
                    format!("unknown texture type \"{other}\": expected \"float\" or \"spectrum\""),
                ))
            }
        };
        let id = match (is_float, class) {
            (true, "constant") => Some(self.float_tex(None, &params, "value", 1.0)?),
            (false, "constant") => {
                Some(self.spectrum_tex(None, &params, dir, "value", Rgb::WHITE)?)
            }
            (true, "scale") => {
                let a = self.float_tex(None, &params, "tex1", 1.0)?;
                let b = self.float_tex(None, &params, "tex2", 1.0)?;
                Some(self.textures.add_float(Texture::Scale(a, b)))
            }
            (false, "scale") => {
                let a = self.spectrum_tex(None, &params, dir, "tex1", Rgb::WHITE)?;
                let b = self.spectrum_tex(None, &params, dir, "tex2", Rgb::WHITE)?;
                Some(self.textures.add_spectrum(Texture::Scale(a, b)))
            }
            (true, "mix") => {
                let tex1 = self.float_tex(None, &params, "tex1", 0.0)?;
                let tex2 = self.float_tex(None, &params, "tex2", 1.0)?;
                let amount = self.float_tex(None, &params, "amount", 0.5)?;
                Some(self.textures.add_float(Texture::Mix { tex1, tex2, amount }))
            }
            (false, "mix") => {
                let tex1 = self.spectrum_tex(None, &params, dir, "tex1", Rgb::BLACK)?;
                let tex2 = self.spectrum_tex(None, &params, dir, "tex2", Rgb::WHITE)?;
                let amount = self.float_tex(None, &params, "amount", 0.5)?;
                Some(
                    self.textures
                        .add_spectrum(Texture::Mix { tex1, tex2, amount }),
                )
            }
            (_, "imagemap") => {
                let mapping = self.mapping(&params)?;
                let map = self.image_map(&params, loc, dir)?;
                Some(if is_float {
                    self.textures.add_float(Texture::Image { mapping, map })
                } else {
                    self.textures.add_spectrum(Texture::Image { mapping, map })
                })
            }
            (_, "checkerboard") => {
                let dim = params.int_or("dimension", 2)?;
                let aa = match params.string_or("aamode", "closedform")?.as_str() {
                    "none" => AaMode::None,
                    "closedform" => AaMode::ClosedForm,
                    other => {
                        let l = params.loc_of("aamode").unwrap_or(loc).clone();
                        self.warn(
                            &l,
                            format!("checkerboard aamode \"{other}\" is unknown; using closedform"),
                        );
                        AaMode::ClosedForm
                    }
                };
                if dim != 2 && dim != 3 {
                    let l = params.loc_of("dimension").unwrap_or(loc);
                    return Err(err(
                        l,
                        format!("checkerboard dimension must be 2 or 3, found {dim}"),
                    ));
                }
                let mapping = if dim == 2 {
                    Some(self.mapping(&params)?)
                } else {
                    None
                };
                let w2t = self.ctm().inverse();
                if is_float {
                    let tex1 = self.float_tex(None, &params, "tex1", 1.0)?;
                    let tex2 = self.float_tex(None, &params, "tex2", 0.0)?;
                    Some(self.textures.add_float(match mapping {
                        Some(mapping) => Texture::Checkerboard2D {
                            mapping,
                            tex1,
                            tex2,
                            aa,
                        },
                        None => Texture::Checkerboard3D { w2t, tex1, tex2 },
                    }))
                } else {
                    let tex1 = self.spectrum_tex(None, &params, dir, "tex1", Rgb::WHITE)?;
                    let tex2 = self.spectrum_tex(None, &params, dir, "tex2", Rgb::BLACK)?;
                    Some(self.textures.add_spectrum(match mapping {
                        Some(mapping) => Texture::Checkerboard2D {
                            mapping,
                            tex1,
                            tex2,
                            aa,
                        },
                        None => Texture::Checkerboard3D { w2t, tex1, tex2 },
                    }))
                }
            }
            (_, "dots") => {
                let mapping = self.mapping(&params)?;
                if is_float {
                    let inside = self.float_tex(None, &params, "inside", 1.0)?;
                    let outside = self.float_tex(None, &params, "outside", 0.0)?;
                    Some(self.textures.add_float(Texture::Dots {
                        mapping,
                        inside,
                        outside,
                    }))
                } else {
                    let inside = self.spectrum_tex(None, &params, dir, "inside", Rgb::WHITE)?;
                    let outside = self.spectrum_tex(None, &params, dir, "outside", Rgb::BLACK)?;
                    Some(self.textures.add_spectrum(Texture::Dots {
                        mapping,
                        inside,
                        outside,
                    }))
                }
            }
            (_, "fbm") | (_, "wrinkled") | (_, "windy") => {
                let w2t = self.ctm().inverse();
                let octaves = params.int_or("octaves", 8)?.clamp(0, 64) as i32;
                let omega = params.float_or("roughness", 0.5)?;
                let make = |c: &str| -> (Texture<f32>, Texture<Rgb>) {
                    match c {
                        "fbm" => (
                            Texture::Fbm {
                                w2t,
                                omega,
                                octaves,
                            },
                            Texture::Fbm {
                                w2t,
                                omega,
                                octaves,
                            },
                        ),
                        "wrinkled" => (
                            Texture::Wrinkled {
                                w2t,
                                omega,
                                octaves,
                            },
                            Texture::Wrinkled {
                                w2t,
                                omega,
                                octaves,
                            },
                        ),
                        _ => (Texture::Windy { w2t }, Texture::Windy { w2t }),
                    }
                };
                let (f, sp) = make(class);
                Some(if is_float {
                    self.textures.add_float(f)
                } else {
                    self.textures.add_spectrum(sp)
                })
            }
            (false, "marble") => {
                let w2t = self.ctm().inverse();
                Some(self.textures.add_spectrum(Texture::Marble {
                    w2t,
                    octaves: params.int_or("octaves", 8)?.clamp(0, 64) as i32,
                    omega: params.float_or("roughness", 0.5)?,
                    scale: params.float_or("scale", 1.0)?,
                    variation: params.float_or("variation", 0.2)?,
                }))
            }
            (_, "bilerp") => {
                let mapping = self.mapping(&params)?;
                if is_float {
                    let v = [
                        params.float_or("v00", 0.0)?,
                        params.float_or("v01", 1.0)?,
                        params.float_or("v10", 0.0)?,
                        params.float_or("v11", 1.0)?,
                    ];
                    Some(self.textures.add_float(Texture::Bilerp { mapping, v }))
                } else {
                    let d = self.dirs(dir);
                    let v = [
                        params.spectrum("v00", &d)?.unwrap_or(Rgb::BLACK),
                        params.spectrum("v01", &d)?.unwrap_or(Rgb::WHITE),
                        params.spectrum("v10", &d)?.unwrap_or(Rgb::BLACK),
                        params.spectrum("v11", &d)?.unwrap_or(Rgb::WHITE),
                    ];
                    Some(self.textures.add_spectrum(Texture::Bilerp { mapping, v }))
                }
            }
            (false, "uv") => {
                let mapping = self.mapping(&params)?;
                Some(self.textures.add_spectrum(Texture::Uv { mapping }))
            }
            _ => None,
        };
        let id = match id {
            Some(id) => {
                self.check_unused(&params, &format!("texture \"{class}\""));
                id
            }
            None => {
                params.mark_all_used();
                self.warn_once(
                    &format!("texture:{class}"),
                    loc,
                    format!("texture class \"{class}\" is not supported yet; parameters using it get their default value"),
                );
                UNKNOWN_TEXTURE
            }
        };
        if is_float {
            Rc::make_mut(&mut self.gs.float_textures).insert(name, id);
        } else {
            Rc::make_mut(&mut self.gs.spectrum_textures).insert(name, id);
        }
        Ok(())
    }

    /// A 2-D texture mapping from pbrt parameters (`mapping` and its parameters).
    fn mapping(&mut self, ps: &ParamSet) -> Result<Mapping2D, SceneError> {
        let w2t = self.ctm().inverse();
        let kind = ps.string_or("mapping", "uv")?;
        Ok(match kind.as_str() {
            "uv" => Mapping2D::Uv {
                su: ps.float_or("uscale", 1.0)?,
                sv: ps.float_or("vscale", 1.0)?,
                du: ps.float_or("udelta", 0.0)?,
                dv: ps.float_or("vdelta", 0.0)?,
            },
            "spherical" => Mapping2D::Spherical(w2t),
            "cylindrical" => Mapping2D::Cylindrical(w2t),
            "planar" => Mapping2D::Planar {
                vs: Vec3::from_array(ps.vector3("v1")?.unwrap_or([1.0, 0.0, 0.0])),
                vt: Vec3::from_array(ps.vector3("v2")?.unwrap_or([0.0, 1.0, 0.0])),
                ds: ps.float_or("udelta", 0.0)?,
                dt: ps.float_or("vdelta", 0.0)?,
            },
            other => {
                let l = ps.loc_of("mapping").cloned();
                return Err(SceneError {
                    loc: l,
                    message: format!(
                        "unknown texture mapping \"{other}\": expected uv, spherical, cylindrical or planar"
                    ),
                });
            }
        })
    }

    /// Load (or reuse) the MIP map of an `imagemap` texture.
    fn image_map(
        &mut self,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<Arc<MipMap>, SceneError> {
        let file = ps
            .string("filename")?
            .ok_or_else(|| err(loc, "imagemap needs \"string filename\""))?;
        let floc = ps
            .loc_of("filename")
            .cloned()
            .unwrap_or_else(|| loc.clone());
        let path = self.resolve(dir, &file);
        let lower = file.to_ascii_lowercase();
        let eight_bit_ext = [".png", ".tga", ".jpg", ".jpeg"]
            .iter()
            .any(|e| lower.ends_with(e));
        let gamma = ps.bool_or("gamma", eight_bit_ext)?;
        let scale = ps.float_or("scale", 1.0)?;
        let trilinear = ps.bool_or("trilinear", false)?;
        let max_aniso = ps.float_or("maxanisotropy", 8.0)?;
        let wrap = match ps.string_or("wrap", "repeat")?.as_str() {
            "repeat" => WrapMode::Repeat,
            "black" => WrapMode::Black,
            "clamp" => WrapMode::Clamp,
            other => {
                let l = ps.loc_of("wrap").unwrap_or(loc);
                return Err(err(
                    l,
                    format!("unknown wrap mode \"{other}\": expected repeat, black or clamp"),
                ));
            }
        };
        let key = format!(
            "{}|{gamma}|{}|{trilinear}|{}|{wrap:?}",
            path.display(),
            scale.to_bits(),
            max_aniso.to_bits()
        );
        if let Some(m) = self.image_cache.get(&key) {
            return Ok(m.clone());
        }
        if !path.exists() {
            return Err(err(
                &floc,
                format!("image texture '{}': file not found", path.display()),
            ));
        }
        let img = crate::imageio::read_image(&path).map_err(|e| err(&floc, e.message))?;
        let pixels: Vec<[f32; 3]> = img
            .image
            .pixels
            .iter()
            .map(|p| {
                let c = if gamma {
                    p.map(crate::imageio::srgb_to_linear)
                } else {
                    *p
                };
                c.map(|v| v * scale)
            })
            .collect();
        let filter = if trilinear {
            FilterMode::Trilinear
        } else {
            FilterMode::Ewa
        };
        let map = Arc::new(MipMap::new(
            img.image.width,
            img.image.height,
            pixels,
            wrap,
            filter,
            max_aniso,
        ));
        self.image_cache.insert(key, map.clone());
        Ok(map)
    }

    // ---- materials ------------------------------------------------------------------

    fn make_material(
        &mut self,
        ty: &str,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        let remap = |ps: &ParamSet| -> Result<bool, SceneError> {
            match geom {
                Some(g) if g.has("remaproughness") => g.bool_or("remaproughness", true),
                _ => ps.bool_or("remaproughness", true),
            }
        };
        let kind = match ty {
            "matte" => MaterialKind::Matte(crate::materials::Matte {
                kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.5))?,
                sigma: self.float_tex(geom, mp, "sigma", 0.0)?,
            }),
            "plastic" => MaterialKind::Plastic(crate::materials::Plastic {
                kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.25))?,
                ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.25))?,
                roughness: self.float_tex(geom, mp, "roughness", 0.1)?,
                remap: remap(mp)?,
            }),
            "mirror" => MaterialKind::Mirror(crate::materials::Mirror {
                kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::splat(0.9))?,
            }),
            "glass" => {
                let eta = match self.float_tex_opt(geom, mp, "eta")? {
                    Some(e) => e,
                    None => self.float_tex(geom, mp, "index", 1.5)?,
                };
                MaterialKind::Glass(crate::materials::Glass {
                    kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::WHITE)?,
                    kt: self.spectrum_tex(geom, mp, dir, "Kt", Rgb::WHITE)?,
                    eta,
                    urough: self.float_tex(geom, mp, "uroughness", 0.0)?,
                    vrough: self.float_tex(geom, mp, "vroughness", 0.0)?,
                    remap: remap(mp)?,
                })
            }
            "metal" => {
                let (ceta, ck) = spectral::copper_eta_k();
                let eta = self.spectrum_tex(geom, mp, dir, "eta", Rgb::from_array(ceta))?;
                let k = self.spectrum_tex(geom, mp, dir, "k", Rgb::from_array(ck))?;
                let rough = self.float_tex(geom, mp, "roughness", 0.01)?;
                let urough = self.float_tex_opt(geom, mp, "uroughness")?.unwrap_or(rough);
                let vrough = self.float_tex_opt(geom, mp, "vroughness")?.unwrap_or(rough);
                MaterialKind::Metal(crate::materials::Metal {
                    eta,
                    k,
                    urough,
                    vrough,
                    remap: remap(mp)?,
                })
            }
            "uber" => {
                let rough = self.float_tex(geom, mp, "roughness", 0.1)?;
                let urough = self.float_tex_opt(geom, mp, "uroughness")?.unwrap_or(rough);
                let vrough = self.float_tex_opt(geom, mp, "vroughness")?.unwrap_or(rough);
                let eta = match self.float_tex_opt(geom, mp, "eta")? {
                    Some(e) => e,
                    None => self.float_tex(geom, mp, "index", 1.5)?,
                };
                MaterialKind::Uber(crate::materials::Uber {
                    kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.25))?,
                    ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.25))?,
                    kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::BLACK)?,
                    kt: self.spectrum_tex(geom, mp, dir, "Kt", Rgb::BLACK)?,
                    urough,
                    vrough,
                    eta,
                    opacity: self.spectrum_tex(geom, mp, dir, "opacity", Rgb::WHITE)?,
                    remap: remap(mp)?,
                })
            }
            "substrate" => MaterialKind::Substrate(crate::materials::Substrate {
                kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.5))?,
                ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.5))?,
                urough: self.float_tex(geom, mp, "uroughness", 0.1)?,
                vrough: self.float_tex(geom, mp, "vroughness", 0.1)?,
                remap: remap(mp)?,
            }),
            "translucent" => MaterialKind::Translucent(crate::materials::Translucent {
                kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.25))?,
                ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.25))?,
                reflect: self.spectrum_tex(geom, mp, dir, "reflect", Rgb::splat(0.5))?,
                transmit: self.spectrum_tex(geom, mp, dir, "transmit", Rgb::splat(0.5))?,
                roughness: self.float_tex(geom, mp, "roughness", 0.1)?,
                remap: remap(mp)?,
            }),
            "mix" => {
                let pick = |which: &str| -> Result<u32, SceneError> {
                    let name = mp.string(which)?.ok_or_else(|| {
                        err(loc, format!("mix material needs \"string {which}\""))
                    })?;
                    match self.gs.named_materials.get(&name) {
                        Some(d) => Ok(d.id),
                        None => Err(err(
                            mp.loc_of(which).unwrap_or(loc),
                            format!("undefined named material \"{name}\""),
                        )),
                    }
                };
                let m1 = pick("namedmaterial1")?;
                let m2 = pick("namedmaterial2")?;
                MaterialKind::Mix(crate::materials::Mix {
                    m1,
                    m2,
                    amount: self.spectrum_tex(geom, mp, dir, "amount", Rgb::splat(0.5))?,
                })
            }
            "disney" => {
                let names = [
                    ("metallic", 0.0),
                    ("eta", 1.5),
                    ("roughness", 0.5),
                    ("speculartint", 0.0),
                    ("anisotropic", 0.0),
                    ("sheen", 0.0),
                    ("sheentint", 0.5),
                    ("clearcoat", 0.0),
                    ("clearcoatgloss", 1.0),
                    ("spectrans", 0.0),
                    ("flatness", 0.0),
                    ("difftrans", 1.0),
                ];
                let mut v = [0u32; 12];
                for (o, (n, d)) in v.iter_mut().zip(names) {
                    *o = self.float_tex(geom, mp, n, d)?;
                }
                mp.mark_used("scatterdistance");
                MaterialKind::Disney(crate::materials::Disney {
                    color: self.spectrum_tex(geom, mp, dir, "color", Rgb::splat(0.5))?,
                    v,
                    thin: mp.bool_or("thin", false)?,
                })
            }
            "hair" => {
                let sigma_a = if mp.has("sigma_a") {
                    crate::materials::HairAbsorption::SigmaA(self.spectrum_tex(
                        geom,
                        mp,
                        dir,
                        "sigma_a",
                        Rgb::BLACK,
                    )?)
                } else if mp.has("color") {
                    crate::materials::HairAbsorption::Color(self.spectrum_tex(
                        geom,
                        mp,
                        dir,
                        "color",
                        Rgb::WHITE,
                    )?)
                } else {
                    let eu = self.float_tex(
                        geom,
                        mp,
                        "eumelanin",
                        if mp.has("pheomelanin") { 0.0 } else { 1.3 },
                    )?;
                    let ph = self.float_tex(geom, mp, "pheomelanin", 0.0)?;
                    crate::materials::HairAbsorption::Melanin(eu, ph)
                };
                MaterialKind::Hair(crate::materials::Hair {
                    sigma_a,
                    eta: self.float_tex(geom, mp, "eta", 1.55)?,
                    beta_m: self.float_tex(geom, mp, "beta_m", 0.3)?,
                    beta_n: self.float_tex(geom, mp, "beta_n", 0.3)?,
                    alpha: self.float_tex(geom, mp, "alpha", 2.0)?,
                })
            }
            "fourier" => {
                let file = mp
                    .string("bsdffile")?
                    .ok_or_else(|| err(loc, "fourier material needs \"string bsdffile\""))?;
                let floc = mp
                    .loc_of("bsdffile")
                    .cloned()
                    .unwrap_or_else(|| loc.clone());
                let path = self.resolve(dir, &file);
                let key = path.display().to_string();
                let table = match self.fourier_cache.get(&key) {
                    Some(t) => *t,
                    None => {
                        if !path.exists() {
                            return Err(err(
                                &floc,
                                format!("BSDF file '{}': file not found", path.display()),
                            ));
                        }
                        let t = crate::bsdf::ext::fourier::read_bsdf_file(&path).map_err(|e| {
                            err(&floc, format!("BSDF file '{}': {e}", path.display()))
                        })?;
                        // Tables live as long as the program (lobes are plain values).
                        let t: &'static crate::bsdf::ext::fourier::FourierTable =
                            Box::leak(Box::new(t));
                        self.fourier_cache.insert(key, t);
                        t
                    }
                };
                MaterialKind::Fourier(crate::materials::Fourier { table })
            }
            "subsurface" | "kdsubsurface" => self.subsurface_material(ty, geom, mp, loc, dir)?,
            "" | "none" | "interface" => MaterialKind::Interface,
            other => {
                self.warn_once(
                    &format!("material:{other}"),
                    loc,
                    format!("material \"{other}\" is not supported yet; using \"matte\" instead"),
                );
                mp.mark_all_used();
                MaterialKind::Matte(crate::materials::Matte {
                    kd: self.spectrum_tex(
                        None,
                        &ParamSet::default(),
                        dir,
                        "Kd",
                        Rgb::splat(0.5),
                    )?,
                    sigma: self.textures.float_const(0.0),
                })
            }
        };
        let bump = self.float_tex_opt(geom, mp, "bumpmap")?.unwrap_or(NONE);
        mp.mark_used("type");
        self.materials.push(Material { kind, bump });
        Ok((self.materials.len() - 1) as u32)
    }

    /// A constant float parameter, the shape's overriding the material's (as pbrt-v3).
    fn float_param(
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        name: &str,
        default: f32,
    ) -> Result<f32, SceneError> {
        match geom {
            Some(g) if g.has(name) => g.float_or(name, default),
            _ => mp.float_or(name, default),
        }
    }

    /// The profile table for (g, η), computed once per scene.
    fn bssrdf_table(&mut self, g: f32, eta: f32) -> Arc<crate::bssrdf::BssrdfTable> {
        let key = (g.to_bits(), eta.to_bits());
        self.bssrdf_tables
            .entry(key)
            .or_insert_with(|| Arc::new(crate::bssrdf::BssrdfTable::new(g, eta)))
            .clone()
    }

    /// `subsurface` and `kdsubsurface` (pbrt-v3's parameters and defaults).
    fn subsurface_material(
        &mut self,
        ty: &str,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let located = |name: &str| mp.loc_of(name).cloned().unwrap_or_else(|| loc.clone());
        let eta = Self::float_param(geom, mp, "eta", 1.33)?;
        if !(eta > 0.0 && eta.is_finite()) {
            return Err(err(
                &located("eta"),
                format!("{ty}: \"eta\" must be positive, found {eta}"),
            ));
        }
        let scale = Self::float_param(geom, mp, "scale", 1.0)?;
        let mut g = Self::float_param(geom, mp, "g", 0.0)?;
        if !(g > -1.0 && g < 1.0) {
            return Err(err(
                &located("g"),
                format!("{ty}: \"g\" must lie in (-1, 1), found {g}"),
            ));
        }
        let remap = match geom {
            Some(gp) if gp.has("remaproughness") => gp.bool_or("remaproughness", true)?,
            _ => mp.bool_or("remaproughness", true)?,
        };
        let boundary = crate::materials::Boundary {
            kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::WHITE)?,
            kt: self.spectrum_tex(geom, mp, dir, "Kt", Rgb::WHITE)?,
            urough: self.float_tex(geom, mp, "uroughness", 0.0)?,
            vrough: self.float_tex(geom, mp, "vroughness", 0.0)?,
            remap,
            eta,
        };
        if ty == "kdsubsurface" {
            let kd = self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.5))?;
            let mfp = self.spectrum_tex(geom, mp, dir, "mfp", Rgb::WHITE)?;
            return Ok(MaterialKind::KdSubsurface(crate::materials::KdSubsurface {
                boundary,
                kd,
                mfp,
                scale,
                table: self.bssrdf_table(g, eta),
            }));
        }
        // pbrt-v3's default medium is whole milk's, in mm⁻¹.
        let (mut sa, mut ss) = (
            crate::spectrum::rgb(0.0011, 0.0024, 0.014),
            crate::spectrum::rgb(2.55, 3.21, 3.77),
        );
        if let Some(name) = mp.string("name")? {
            match crate::bssrdf::measured::lookup(&name) {
                Some((a, s)) => {
                    sa = Rgb::from_array(a);
                    ss = Rgb::from_array(s);
                    // The table holds reduced scattering coefficients: g must be 0.
                    g = 0.0;
                }
                None => {
                    return Err(err(
                        &located("name"),
                        format!(
                            "subsurface: unknown measured medium \"{name}\" (known: {})",
                            crate::bssrdf::measured::names()
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ))
                }
            }
        }
        let sigma_a = self.spectrum_tex(geom, mp, dir, "sigma_a", sa)?;
        let sigma_s = self.spectrum_tex(geom, mp, dir, "sigma_s", ss)?;
        Ok(MaterialKind::Subsurface(crate::materials::Subsurface {
            boundary,
            sigma_a,
            sigma_s,
            scale,
            table: self.bssrdf_table(g, eta),
        }))
    }

    fn default_material(&mut self, dir: &Path, loc: &Loc) -> Result<u32, SceneError> {
        if let Some(id) = self.default_material {
            return Ok(id);
        }
        let id = self.make_material("matte", None, &ParamSet::default(), loc, dir)?;
        self.default_material = Some(id);
        Ok(id)
    }

    /// The material for a shape: the current one, rebuilt if the shape overrides any of
    /// its parameters (pbrt-v3 lets shape parameters override material parameters).
    fn material_for_shape(
        &mut self,
        shape_params: &ParamSet,
        dir: &Path,
        loc: &Loc,
    ) -> Result<u32, SceneError> {
        let Some(desc) = self.gs.material.clone() else {
            return self.default_material(dir, loc);
        };
        let overrides = shape_params
            .iter()
            .any(|p| !p.name.is_empty() && desc_uses(&desc.ty, &p.name));
        if overrides {
            self.make_material(&desc.ty, Some(shape_params), &desc.params, &desc.loc, dir)
        } else {
            Ok(desc.id)
        }
    }

    // ---- shapes ---------------------------------------------------------------------

    /// The current transform's motion over `TransformTimes`, when its start and end differ.
    fn ctm_motion(&self) -> Option<AnimatedTransform> {
        let [a, b] = self.gs.ctm;
        (a != b)
            .then(|| AnimatedTransform::new(a, self.transform_times.0, b, self.transform_times.1))
    }

    /// A shape whose transform moves during the shutter (pbrt-v3's animated shapes): built in
    /// its own object space as a one-shape object and placed by a moving instance. As in
    /// pbrt-v3 it cannot be an area light; inside an object definition (where instances
    /// cannot nest) the start transform is used.
    fn moving_shape(
        &mut self,
        ty: &str,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        if self.current_object.is_some() {
            self.warn_once(
                "motion-object",
                loc,
                "moving shapes inside an object definition are not supported; the start transform is used",
            );
            return self.shape(ty, ps, loc, dir);
        }
        let motion = self.ctm_motion().expect("the transform moves");
        let saved = (self.gs.ctm, self.gs.area_light.take());
        if saved.1.is_some() {
            self.warn_once(
                "motion-arealight",
                loc,
                "a moving shape cannot be an area light (as in pbrt-v3); it does not emit",
            );
        }
        self.gs.ctm = [Transform::IDENTITY; 2];
        self.current_object = Some((String::new(), Vec::new()));
        let built = self.shape(ty, ps, loc, dir);
        let (_, prims) = self.current_object.take().expect("object open");
        self.gs.ctm = saved.0;
        self.gs.area_light = saved.1;
        built?;
        let with_bounds: Vec<(PrimInfo, Bounds3)> = prims
            .into_iter()
            .map(|p| {
                let b =
                    crate::accel::prim_bounds(&self.geometry, p.shape, &self.geometry.object_sets);
                (p, b)
            })
            .collect();
        if with_bounds.is_empty() {
            return Ok(());
        }
        let set = PrimSet::build(with_bounds, &self.geometry);
        if set.is_empty() {
            return Ok(());
        }
        self.geometry.object_sets.push(set);
        let set = (self.geometry.object_sets.len() - 1) as u32;
        let t = self.gs.ctm[0];
        self.geometry.instances.push(Instance {
            set,
            world_to_instance: t.inverse(),
            instance_to_world: t,
            motion: Some(Box::new(motion)),
        });
        let k = (self.geometry.instances.len() - 1) as u32;
        self.add_prim(ShapeRef::Instance(k), NONE, NONE);
        Ok(())
    }

    fn add_prim(&mut self, shape: ShapeRef, material: u32, area_light: u32) {
        let info = PrimInfo {
            shape,
            material,
            area_light,
            alpha: NONE,
        };
        match &mut self.current_object {
            Some((_, prims)) => prims.push(info),
            None => self.prims.push(info),
        }
    }

    fn area_light_params(
        &mut self,
        loc: &Loc,
        dir: &Path,
    ) -> Result<Option<(Rgb, bool)>, SceneError> {
        let Some(al) = self.gs.area_light.clone() else {
            return Ok(None);
        };
        if self.current_object.is_some() {
            self.warn_once(
                "arealight-instance",
                loc,
                "area lights are not supported inside object instances (as in pbrt-v3); the shape does not emit",
            );
            return Ok(None);
        }
        match al.ty.as_str() {
            "diffuse" | "area" => {
                let l = al
                    .params
                    .spectrum("L", &self.dirs(dir))?
                    .unwrap_or(Rgb::WHITE);
                let scale = al
                    .params
                    .spectrum("scale", &self.dirs(dir))?
                    .unwrap_or(Rgb::WHITE);
                let two_sided = al.params.bool_or("twosided", false)?;
                al.params.mark_used("nsamples");
                al.params.mark_used("samples");
                if !al.reported.replace(true) {
                    self.check_unused(&al.params, &format!("area light \"{}\"", al.ty));
                }
                Ok(Some((l * scale, two_sided)))
            }
            other => {
                self.warn_once(
                    &format!("arealight:{other}"),
                    &al.loc,
                    format!("area light \"{other}\" is not supported; the shape does not emit"),
                );
                Ok(None)
            }
        }
    }

    fn add_mesh(&mut self, mesh: TriangleMesh, material: u32, emit: Option<(Rgb, bool)>) {
        let mesh_id = self.geometry.meshes.len() as u32;
        let n = mesh.len();
        self.geometry.meshes.push(mesh);
        for tri in 0..n as u32 {
            let light = match emit {
                Some((l, two_sided)) => {
                    let area = self.geometry.meshes[mesh_id as usize].area(tri as usize);
                    self.lights.push(Light::Area {
                        shape: AreaShape::Triangle { mesh: mesh_id, tri },
                        l,
                        two_sided,
                        area,
                    });
                    (self.lights.len() - 1) as u32
                }
                None => NONE,
            };
            self.add_prim(ShapeRef::Triangle { mesh: mesh_id, tri }, material, light);
        }
    }

    fn build_mesh(
        &self,
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        tangents: Option<Vec<Vec3>>,
        uvs: Option<Vec<crate::geometry::Vec2>>,
        indices: Vec<u32>,
    ) -> TriangleMesh {
        let t = self.ctm();
        TriangleMesh {
            p: positions.iter().map(|p| t.point(*p)).collect(),
            n: normals.map(|v| v.iter().map(|n| t.normal(*n).normalize()).collect()),
            s: tangents.map(|v| v.iter().map(|s| t.vector(*s)).collect()),
            uv: uvs,
            indices,
            flip_normals: self.gs.reverse_orientation ^ t.swaps_handedness(),
            alpha: self.current_alpha.0,
            shadow_alpha: self.current_alpha.1,
        }
    }

    fn shape(&mut self, ty: &str, ps: &ParamSet, loc: &Loc, dir: &Path) -> Result<(), SceneError> {
        let material = self.material_for_shape(ps, dir, loc)?;
        // Alpha masks (meshes): a float texture or value; where it is 0 the surface is cut away.
        let alpha = match self.float_tex_opt(Some(ps), &ParamSet::default(), "alpha")? {
            Some(id) if self.textures.float_constant(id) == Some(1.0) => NONE,
            Some(id) => id,
            None => NONE,
        };
        let shadow_alpha =
            match self.float_tex_opt(Some(ps), &ParamSet::default(), "shadowalpha")? {
                Some(id) if self.textures.float_constant(id) == Some(1.0) => NONE,
                Some(id) => id,
                None => alpha,
            };
        if (alpha != NONE || shadow_alpha != NONE)
            && !matches!(ty, "trianglemesh" | "plymesh" | "loopsubdiv")
        {
            self.warn_once(
                "alpha-quadric",
                loc,
                format!("alpha masks are supported on triangle meshes; ignored on \"{ty}\""),
            );
        }
        self.current_alpha = (alpha, shadow_alpha);
        match ty {
            "trianglemesh" => {
                let (p, ploc) = match ps.point3s("P")? {
                    Some((v, l)) => (to_vec3s(v), l.clone()),
                    None => return Err(err(loc, "trianglemesh needs \"point3 P\"")),
                };
                let indices = match ps.ints("indices")? {
                    Some((v, l)) => {
                        let l = l.clone();
                        check_indices(v, p.len(), &l)?
                    }
                    None if p.len() == 3 => vec![0, 1, 2],
                    None => return Err(err(loc, "trianglemesh needs \"integer indices\"")),
                };
                let n = match ps.normals("N")? {
                    Some((v, l)) => {
                        let n = to_vec3s(v);
                        if n.len() != p.len() {
                            return Err(err(
                                l,
                                format!(
                                    "\"N\" has {} normals but \"P\" has {} points",
                                    n.len(),
                                    p.len()
                                ),
                            ));
                        }
                        Some(n)
                    }
                    None => None,
                };
                let s = match ps.point3s("S")? {
                    Some((v, l)) => {
                        let s = to_vec3s(v);
                        if s.len() != p.len() {
                            return Err(err(
                                l,
                                format!(
                                    "\"S\" has {} tangents but \"P\" has {} points",
                                    s.len(),
                                    p.len()
                                ),
                            ));
                        }
                        Some(s)
                    }
                    None => None,
                };
                let uv_name = if ps.has("uv") { "uv" } else { "st" };
                let uv = match ps.point2s(uv_name)? {
                    Some((v, l)) => {
                        if v.len() / 2 != p.len() {
                            return Err(err(
                                l,
                                format!(
                                    "\"{uv_name}\" has {} pairs but \"P\" has {} points",
                                    v.len() / 2,
                                    p.len()
                                ),
                            ));
                        }
                        Some(
                            v.chunks(2)
                                .map(|c| vec2(c[0] as f32, c[1] as f32))
                                .collect(),
                        )
                    }
                    None => None,
                };
                let _ = ploc;
                let emit = self.area_light_params(loc, dir)?;
                let mesh = self.build_mesh(p, n, s, uv, indices);
                self.add_mesh(mesh, material, emit);
            }
            "plymesh" => {
                let file = ps
                    .string("filename")?
                    .ok_or_else(|| err(loc, "plymesh needs \"string filename\""))?;
                let floc = ps
                    .loc_of("filename")
                    .cloned()
                    .unwrap_or_else(|| loc.clone());
                let path = self.resolve(dir, &file);
                let m = ply::read_ply(&path).map_err(|e| {
                    let msg = if !path.exists() {
                        format!("PLY file '{}': file not found", path.display())
                    } else {
                        e.message
                    };
                    err(&floc, msg)
                })?;
                for d in ["displacement.edgelength", "edgelength"] {
                    ps.mark_used(d);
                }
                if ps.has("displacementmap") {
                    ps.mark_used("displacementmap");
                    self.warn_once(
                        "displacement",
                        loc,
                        "PLY displacement maps are not supported; ignored",
                    );
                }
                let emit = self.area_light_params(loc, dir)?;
                let mesh = self.build_mesh(
                    m.positions.iter().map(|p| Vec3::from_array(*p)).collect(),
                    m.normals
                        .map(|v| v.iter().map(|n| Vec3::from_array(*n)).collect()),
                    None,
                    m.uvs.map(|v| v.iter().map(|t| vec2(t[0], t[1])).collect()),
                    m.indices,
                );
                self.add_mesh(mesh, material, emit);
            }
            "loopsubdiv" => {
                let levels = ps.int_or("nlevels", ps.int_or("levels", 3)?)?;
                let (p, _) = ps
                    .point3s("P")?
                    .ok_or_else(|| err(loc, "loopsubdiv needs \"point3 P\""))?;
                let p: Vec<[f32; 3]> = to_vec3s(p).iter().map(|v| v.to_array()).collect();
                let (idx, iloc) = ps
                    .ints("indices")?
                    .ok_or_else(|| err(loc, "loopsubdiv needs \"integer indices\""))?;
                let iloc = iloc.clone();
                let idx = check_indices(idx, p.len(), &iloc)?;
                let levels = levels.clamp(0, 8) as u32;
                let m = loopsubdiv::loop_subdivide(levels, &idx, &p)
                    .map_err(|e| err(&iloc, format!("loop subdivision failed: {e}")))?;
                let emit = self.area_light_params(loc, dir)?;
                // pbrt-v3 takes a vertex's limit tangents around its one-ring in clockwise
                // order, so its limit normals point away from the side on which the control
                // triangles wind counter-clockwise. Those normals orient the triangles (the
                // geometric normal is turned towards them), which decides the side that a
                // one-sided area light emits from and the side that plastic's Fresnel term
                // (η = 1.5 on the normal's side) treats as outside: use pbrt-v3's.
                let mesh = self.build_mesh(
                    m.positions.iter().map(|p| Vec3::from_array(*p)).collect(),
                    Some(m.normals.iter().map(|n| -Vec3::from_array(*n)).collect()),
                    None,
                    None,
                    m.indices,
                );
                self.add_mesh(mesh, material, emit);
            }
            "sphere" | "disk" | "cylinder" | "cone" | "paraboloid" | "hyperboloid" => {
                if ty != "hyperboloid" {
                    let r = ps.float_or("radius", 1.0)?;
                    if !(r > 0.0) {
                        let l = ps.loc_of("radius").unwrap_or(loc);
                        return Err(err(
                            l,
                            format!("{ty}: \"radius\" must be positive, found {r}"),
                        ));
                    }
                }
                let kind = match ty {
                    "cone" => QuadricKind::Cone(crate::shapes::quadrics2::Cone::new(
                        ps.float_or("height", 1.0)?,
                        ps.float_or("radius", 1.0)?,
                        ps.float_or("phimax", 360.0)?,
                    )),
                    "paraboloid" => {
                        QuadricKind::Paraboloid(crate::shapes::quadrics2::Paraboloid::new(
                            ps.float_or("radius", 1.0)?,
                            ps.float_or("zmin", 0.0)?,
                            ps.float_or("zmax", 1.0)?,
                            ps.float_or("phimax", 360.0)?,
                        ))
                    }
                    "hyperboloid" => {
                        QuadricKind::Hyperboloid(crate::shapes::quadrics2::Hyperboloid::new(
                            ps.point3("p1")?.unwrap_or([0.0, 0.0, 0.0]),
                            ps.point3("p2")?.unwrap_or([1.0, 1.0, 1.0]),
                            ps.float_or("phimax", 360.0)?,
                        ))
                    }
                    "sphere" => {
                        let r = ps.float_or("radius", 1.0)?;
                        QuadricKind::sphere(
                            r,
                            ps.float_or("zmin", -r)?,
                            ps.float_or("zmax", r)?,
                            ps.float_or("phimax", 360.0)?,
                        )
                    }
                    "disk" => QuadricKind::disk(
                        ps.float_or("height", 0.0)?,
                        ps.float_or("radius", 1.0)?,
                        ps.float_or("innerradius", 0.0)?,
                        ps.float_or("phimax", 360.0)?,
                    ),
                    _ => QuadricKind::cylinder(
                        ps.float_or("radius", 1.0)?,
                        ps.float_or("zmin", -1.0)?,
                        ps.float_or("zmax", 1.0)?,
                        ps.float_or("phimax", 360.0)?,
                    ),
                };
                let q = Quadric::new(kind, self.ctm(), self.gs.reverse_orientation, NONE);
                let qid = self.geometry.quadrics.len() as u32;
                let area = q.area();
                self.geometry.quadrics.push(q);
                let light = match self.area_light_params(loc, dir)? {
                    Some((l, two_sided)) => {
                        self.lights.push(Light::Area {
                            shape: AreaShape::Quadric(qid),
                            l,
                            two_sided,
                            area,
                        });
                        (self.lights.len() - 1) as u32
                    }
                    None => NONE,
                };
                self.add_prim(ShapeRef::Quadric(qid), material, light);
            }
            "nurbs" | "heightfield" => {
                let m = if ty == "heightfield" {
                    let nu = ps.int_or("nu", 0)?;
                    let nv = ps.int_or("nv", 0)?;
                    let (z, zloc) = ps
                        .floats("Pz")?
                        .ok_or_else(|| err(loc, "heightfield needs \"float Pz\""))?;
                    let zloc = zloc.clone();
                    let z: Vec<f32> = z.iter().map(|v| *v as f32).collect();
                    crate::shapes::nurbs::heightfield(nu.max(0) as usize, nv.max(0) as usize, &z)
                        .map_err(|e| err(&zloc, format!("heightfield: {e}")))?
                } else {
                    let gi = |n: &str| -> Result<usize, SceneError> {
                        Ok(ps
                            .int(n)?
                            .ok_or_else(|| err(loc, format!("nurbs needs \"integer {n}\"")))?
                            .max(0) as usize)
                    };
                    let (nu, nv, uo, vo) = (gi("nu")?, gi("nv")?, gi("uorder")?, gi("vorder")?);
                    let knots = |n: &str| -> Result<Vec<f32>, SceneError> {
                        Ok(ps
                            .floats(n)?
                            .ok_or_else(|| err(loc, format!("nurbs needs \"float {n}\"")))?
                            .0
                            .iter()
                            .map(|v| *v as f32)
                            .collect())
                    };
                    let uk = knots("uknots")?;
                    let vk = knots("vknots")?;
                    let u0 =
                        ps.float_or("u0", uk.get(uo.saturating_sub(1)).copied().unwrap_or(0.0))?;
                    let u1 = ps.float_or("u1", uk.get(nu).copied().unwrap_or(1.0))?;
                    let v0 =
                        ps.float_or("v0", vk.get(vo.saturating_sub(1)).copied().unwrap_or(0.0))?;
                    let v1 = ps.float_or("v1", vk.get(nv).copied().unwrap_or(1.0))?;
                    let pts: Vec<[f32; 4]> = if let Some((pw, _)) = ps.floats("Pw")? {
                        pw.chunks_exact(4)
                            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32])
                            .collect()
                    } else {
                        let (p, _) = ps
                            .point3s("P")?
                            .ok_or_else(|| err(loc, "nurbs needs \"point3 P\" or \"float Pw\""))?;
                        p.chunks_exact(3)
                            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32, 1.0])
                            .collect()
                    };
                    crate::shapes::nurbs::tessellate_nurbs(
                        nu, nv, uo, vo, &uk, &vk, u0, u1, v0, v1, &pts, 30,
                    )
                    .map_err(|e| err(loc, format!("nurbs: {e}")))?
                };
                let emit = self.area_light_params(loc, dir)?;
                let normals = if m.normals.len() == m.positions.len() && !m.normals.is_empty() {
                    Some(m.normals.iter().map(|n| Vec3::from_array(*n)).collect())
                } else {
                    None
                };
                let uvs = if m.uvs.len() == m.positions.len() {
                    Some(m.uvs.iter().map(|t| vec2(t[0], t[1])).collect())
                } else {
                    None
                };
                let mesh = self.build_mesh(
                    m.positions.iter().map(|p| Vec3::from_array(*p)).collect(),
                    normals,
                    None,
                    uvs,
                    m.indices,
                );
                self.add_mesh(mesh, material, emit);
            }
            "curve" => {
                let (p, _) = ps
                    .point3s("P")?
                    .ok_or_else(|| err(loc, "curve needs \"point3 P\""))?;
                let p: Vec<[f32; 3]> = p
                    .chunks_exact(3)
                    .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
                    .collect();
                let basis = ps.string_or("basis", "bezier")?;
                let degree = ps.int_or("degree", 3)?;
                let cty = ps.string_or("type", "flat")?;
                let width = ps.float_or("width", 1.0)?;
                let w0 = ps.float_or("width0", width)?;
                let w1 = ps.float_or("width1", width)?;
                let normals: Vec<[f32; 3]> = match ps.normals("N")? {
                    Some((n, _)) => n
                        .chunks_exact(3)
                        .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
                        .collect(),
                    None => Vec::new(),
                };
                let split = ps.int_or("splitdepth", 3)?.clamp(0, 12) as u32;
                let segs = crate::shapes::curve::curve_segments(
                    &p,
                    &basis,
                    degree.clamp(0, 16) as u32,
                    &cty,
                    [w0, w1],
                    &normals,
                )
                .map_err(|e| err(loc, e))?;
                if self.gs.area_light.is_some() {
                    self.warn_once(
                        "arealight-curve",
                        loc,
                        "curves cannot be area lights (as in pbrt-v3); the curve does not emit",
                    );
                }
                let t = self.ctm();
                for mut seg in segs {
                    seg.split_depth = split;
                    self.geometry.curves.push(crate::accel::Curve {
                        seg,
                        object_to_world: t,
                        world_to_object: t.inverse(),
                    });
                    let id = (self.geometry.curves.len() - 1) as u32;
                    self.add_prim(ShapeRef::Curve(id), material, NONE);
                }
            }
            other => {
                ps.mark_all_used();
                self.warn_once(
                    &format!("shape:{other}"),
                    loc,
                    format!("shape \"{other}\" is not supported yet; skipped"),
                );
                return Ok(());
            }
        }
        self.check_unused(ps, &format!("shape \"{ty}\""));
        Ok(())
    }

    // ---- lights ---------------------------------------------------------------------

    fn light(&mut self, ty: &str, ps: &ParamSet, loc: &Loc, dir: &Path) -> Result<(), SceneError> {
        let t = self.ctm();
        let dirs = self.dirs(dir);
        let scale = ps.spectrum("scale", &dirs)?.unwrap_or(Rgb::WHITE);
        let p3 = |name: &str, d: [f32; 3]| -> Result<Vec3, SceneError> {
            Ok(Vec3::from_array(ps.point3(name)?.unwrap_or(d)))
        };
        let light = match ty {
            "point" => {
                let i = ps.spectrum("I", &dirs)?.unwrap_or(Rgb::WHITE) * scale;
                let from = p3("from", [0.0; 3])?;
                Some(Light::Point {
                    p: t.point(from),
                    i,
                })
            }
            "spot" => {
                let i = ps.spectrum("I", &dirs)?.unwrap_or(Rgb::WHITE) * scale;
                let from = p3("from", [0.0; 3])?;
                let to = p3("to", [0.0, 0.0, 1.0])?;
                let cone = ps.float_or("coneangle", 30.0)?;
                let delta = ps.float_or("conedeltaangle", 5.0)?;
                Some(Light::spot(&t, from, to, i, cone, delta))
            }
            "distant" => {
                let l = ps.spectrum("L", &dirs)?.unwrap_or(Rgb::WHITE) * scale;
                let from = p3("from", [0.0; 3])?;
                let to = p3("to", [0.0, 0.0, 1.0])?;
                let w = t.vector(from - to).normalize();
                if w.length_squared() == 0.0 {
                    return Err(err(
                        loc,
                        "distant light: \"from\" and \"to\" are the same point",
                    ));
                }
                Some(Light::Distant {
                    w,
                    l,
                    center: Vec3::ZERO,
                    radius: 1.0,
                })
            }
            "infinite" | "exinfinite" => {
                let l = ps.spectrum("L", &dirs)?.unwrap_or(Rgb::WHITE) * scale;
                ps.mark_used("samples");
                ps.mark_used("nsamples");
                let map = match ps.string("mapname")? {
                    Some(file) => {
                        let floc = ps.loc_of("mapname").cloned().unwrap_or_else(|| loc.clone());
                        let path = self.resolve(dir, &file);
                        let (w, h, texels) =
                            self.load_light_image(&path, &floc, "environment map")?;
                        let texels = texels.into_iter().map(|c| c * l).collect();
                        EnvMap::new(w, h, texels)
                    }
                    None => EnvMap::new(1, 1, vec![l]),
                };
                Some(Light::infinite(t, map))
            }
            "goniometric" | "projection" => {
                let i = ps.spectrum("I", &dirs)?.unwrap_or(Rgb::WHITE) * scale;
                let map = match ps.string("mapname")? {
                    Some(file) => {
                        let floc = ps.loc_of("mapname").cloned().unwrap_or_else(|| loc.clone());
                        let path = self.resolve(dir, &file);
                        Some(self.load_light_image(&path, &floc, "light image")?)
                    }
                    None => None,
                };
                let kind = if ty == "goniometric" {
                    crate::lights::PointMapKind::Goniometric
                } else {
                    let fov = ps.float_or("fov", 45.0)?;
                    let aspect = match &map {
                        Some((w, h, _)) => *w as f32 / *h as f32,
                        None => 1.0,
                    };
                    let screen = if aspect > 1.0 {
                        [-aspect, aspect, -1.0, 1.0]
                    } else {
                        [-1.0, 1.0, -1.0 / aspect, 1.0 / aspect]
                    };
                    let tan_half = (fov.to_radians() / 2.0).tan();
                    let corner = (screen[1] * screen[1] + screen[3] * screen[3]).sqrt() * tan_half;
                    crate::lights::PointMapKind::Projection {
                        tan_half,
                        screen,
                        cos_total: corner.atan().cos(),
                    }
                };
                let map = map.map(|(w, h, t)| EnvMap::new(w, h, t));
                Some(crate::lights::point_map_light(t, i, kind, map))
            }
            other => {
                ps.mark_all_used();
                self.warn_once(
                    &format!("light:{other}"),
                    loc,
                    format!("light \"{other}\" is not supported yet; skipped"),
                );
                None
            }
        };
        if let Some(l) = light {
            self.lights.push(l);
            self.check_unused(ps, &format!("light \"{ty}\""));
        }
        Ok(())
    }

    // ---- finishing ------------------------------------------------------------------

    /// Build the scene after the last directive.
    pub fn finish(mut self) -> Result<Scene, SceneError> {
        if !self.world_begun {
            return Err(SceneError::new(
                "the scene has no WorldBegin: nothing to render",
            ));
        }
        if self
            .geometry
            .meshes
            .iter()
            .any(|m| m.alpha != NONE || m.shadow_alpha != NONE)
        {
            self.geometry.alpha_textures = Some(Box::new(self.textures.clone()));
        }
        let prims = std::mem::take(&mut self.prims);
        self.geometry.finish(prims);
        let bounds = self.geometry.bounds();
        let bounds = if bounds.is_empty() {
            Bounds3::new(Vec3::splat(-1.0), Vec3::splat(1.0))
        } else {
            bounds
        };
        for l in &mut self.lights {
            l.preprocess(&bounds);
        }
        let infinite_lights = self
            .lights
            .iter()
            .enumerate()
            .filter(|(_, l)| l.is_infinite())
            .map(|(i, _)| i as u32)
            .collect();

        // Film.
        let mut film = FilmSettings::default();
        if let Some(f) = self.film.take() {
            if f.ty != "image" && f.ty != "rgb" {
                self.warn_once(
                    "film",
                    &f.loc,
                    format!("film \"{}\" is not supported; using \"image\"", f.ty),
                );
            }
            let ps = &f.params;
            film.resolution = [
                ps.int_or("xresolution", 1280)?.clamp(1, 1 << 16) as usize,
                ps.int_or("yresolution", 720)?.clamp(1, 1 << 16) as usize,
            ];
            if let Some((c, l)) = ps.floats("cropwindow")? {
                if c.len() != 4 {
                    return Err(err(
                        l,
                        format!("\"cropwindow\" needs 4 values but has {}", c.len()),
                    ));
                }
                film.crop = [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32];
            }
            film.filename = PathBuf::from(ps.string_or("filename", "pbrt.exr")?);
            film.scale = ps.float_or("scale", 1.0)?;
            film.max_sample_luminance = ps.float_or("maxsampleluminance", f32::INFINITY)?;
            film.diagonal = ps.float_or("diagonal", 35.0)?;
            let ps = f.params;
            self.check_unused(&ps, "the film");
        }

        if let Some(r) = self.resolution_override {
            film.resolution = [r[0].max(1), r[1].max(1)];
        }

        // Camera.
        let camera = {
            let (desc, camera_to_world) = match self.camera.take() {
                Some((d, t)) => (Some(d), t),
                None => (None, Transform::IDENTITY),
            };
            let empty = ParamSet::default();
            let ps = desc.as_ref().map(|d| &d.params).unwrap_or(&empty);
            let ty = desc
                .as_ref()
                .map(|d| d.ty.as_str())
                .unwrap_or("perspective");
            let projection = match ty {
                "perspective" => Projection::Perspective,
                "orthographic" => Projection::Orthographic,
                "environment" => Projection::Environment,
                "realistic" => Projection::Realistic,
                other => {
                    let l = desc.as_ref().map(|d| d.loc.clone());
                    if let Some(l) = l {
                        self.warn_once(
                            "camera",
                            &l,
                            format!(
                                "camera \"{other}\" is not supported yet; using \"perspective\""
                            ),
                        );
                    }
                    ps.mark_all_used();
                    Projection::Perspective
                }
            };
            let [xr, yr] = film.resolution;
            let aspect = ps.float_or("frameaspectratio", xr as f32 / yr as f32)?;
            let screen = match ps.floats("screenwindow")? {
                Some((s, l)) => {
                    if s.len() != 4 {
                        return Err(err(
                            l,
                            format!("\"screenwindow\" needs 4 values but has {}", s.len()),
                        ));
                    }
                    [s[0] as f32, s[1] as f32, s[2] as f32, s[3] as f32]
                }
                None => Camera::default_screen(aspect),
            };
            let mut fov = ps.float_or("fov", 90.0)?;
            if let Some(h) = ps.float("halffov")? {
                if h > 0.0 {
                    fov = 2.0 * h;
                }
            }
            let lens = ps.float_or("lensradius", 0.0)?;
            let focal = ps.float_or("focaldistance", 1e6)?;
            let shutter = [
                ps.float_or("shutteropen", 0.0)?,
                ps.float_or("shutterclose", 1.0)?,
            ];
            if !(shutter[0].is_finite() && shutter[1].is_finite() && shutter[0] <= shutter[1]) {
                let l = ps.loc_of("shutterclose").or(ps.loc_of("shutteropen"));
                return Err(SceneError {
                    loc: l.or(desc.as_ref().map(|d| &d.loc)).cloned(),
                    message: format!(
                        "the camera's shutter must open before it closes, found {} and {}",
                        shutter[0], shutter[1]
                    ),
                });
            }
            let mut cam = Camera::new(
                projection,
                camera_to_world,
                film.resolution,
                screen,
                fov,
                lens,
                focal,
            )
            .ok_or_else(|| SceneError {
                loc: desc.as_ref().map(|d| d.loc.clone()),
                message: "the camera's parameters give a degenerate projection".into(),
            })?;
            cam.shutter = shutter;
            cam.motion = self.camera_motion.take().map(Box::new);
            if projection == Projection::Realistic {
                let d = desc.as_ref().expect("realistic needs a Camera directive");
                let ps = &d.params;
                let file = ps
                    .string("lensfile")?
                    .ok_or_else(|| err(&d.loc, "camera \"realistic\" needs \"string lensfile\""))?;
                let floc = ps
                    .loc_of("lensfile")
                    .cloned()
                    .unwrap_or_else(|| d.loc.clone());
                let cdir = self.camera_dir.clone();
                let path = self.resolve(&cdir, &file);
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    err(
                        &floc,
                        format!(
                            "lens file '{}': {}",
                            path.display(),
                            super::parser::io_reason(&e)
                        ),
                    )
                })?;
                let elements = crate::camera::realistic::parse_lens_file(&text)
                    .map_err(|e| err(&floc, format!("lens file '{}': {e}", path.display())))?;
                let aperture = ps.float_or("aperturediameter", 1.0)?;
                let focus = ps.float_or("focusdistance", 10.0)?;
                let simple = ps.bool_or("simpleweighting", true)?;
                let lens_system = crate::camera::realistic::RealisticCamera::new(
                    elements,
                    aperture,
                    focus,
                    film.diagonal,
                    film.resolution,
                    simple,
                )
                .map_err(|e| err(&d.loc, format!("realistic camera: {e}")))?;
                cam.lens_system = Some(Box::new(lens_system));
            }
            if let Some(d) = desc {
                self.check_unused(&d.params, &format!("camera \"{}\"", d.ty));
            }
            cam
        };

        // Sampler.
        let mut sampler = SamplerSettings::default();
        if let Some(s) = self.sampler.take() {
            sampler.name = s.ty.clone();
            match s.ty.as_str() {
                "halton" | "random" | "stratified" | "sobol" | "02sequence" | "lowdiscrepancy" => {}
                "maxmindist" => self.warn_once(
                    "sampler",
                    &s.loc,
                    "sampler \"maxmindist\" is not implemented; the (0,2)-sequence sampler is used",
                ),
                other => {
                    self.warn_once(
                        "sampler",
                        &s.loc,
                        format!("sampler \"{other}\" is not supported; \"halton\" is used"),
                    );
                    sampler.name = "halton".into();
                }
            }
            sampler.pixel_samples = s.params.int_or("pixelsamples", 16)?.clamp(1, 1 << 24) as u32;
            sampler.x_samples = s.params.int_or("xsamples", 4)?.clamp(1, 1 << 12) as u32;
            sampler.y_samples = s.params.int_or("ysamples", 4)?.clamp(1, 1 << 12) as u32;
            sampler.jitter = s.params.bool_or("jitter", true)?;
            s.params.mark_used("dimensions");
            self.check_unused(&s.params, &format!("sampler \"{}\"", s.ty));
        }

        // Pixel filter.
        let filter = match self.filter.take() {
            None => {
                crate::filters::Filter::new("box", None, None, None, None, None, None).expect("box")
            }
            Some(f) => {
                let ps = &f.params;
                let made = crate::filters::Filter::new(
                    &f.ty,
                    ps.float("xwidth")?,
                    ps.float("ywidth")?,
                    ps.float("alpha")?,
                    ps.float("B")?,
                    ps.float("C")?,
                    ps.float("tau")?,
                );
                match made {
                    Some(filt) => {
                        self.check_unused(&f.params, &format!("pixel filter \"{}\"", f.ty));
                        filt
                    }
                    None => {
                        f.params.mark_all_used();
                        self.warn_once(
                            "filter",
                            &f.loc,
                            format!(
                                "pixel filter \"{}\" is not supported; \"box\" is used",
                                f.ty
                            ),
                        );
                        crate::filters::Filter::new("box", None, None, None, None, None, None)
                            .expect("box")
                    }
                }
            }
        };

        // Integrator.
        let integrator = match self.integrator.take() {
            None => IntegratorSettings::Sppm(SppmSettings::default()),
            Some(i) => match i.ty.as_str() {
                "sppm" => {
                    let ps = &i.params;
                    let mut s = SppmSettings::default();
                    let iters = ps.int_or("numiterations", 64)?;
                    let iters = ps.int_or("iterations", iters)?;
                    if iters < 1 {
                        return Err(err(
                            ps.loc_of("numiterations")
                                .or(ps.loc_of("iterations"))
                                .unwrap_or(&i.loc),
                            "sppm: the number of iterations must be at least 1",
                        ));
                    }
                    s.iterations = iters.min(u32::MAX as i64) as u32;
                    let md = ps.int_or("maxdepth", 5)?;
                    s.max_depth = md.clamp(0, 1 << 16) as u32;
                    s.photons_per_iteration = ps.int_or("photonsperiteration", -1)?;
                    if s.photons_per_iteration == 0 || s.photons_per_iteration < -1 {
                        return Err(err(ps.loc_of("photonsperiteration").unwrap_or(&i.loc), "sppm: photonsperiteration must be positive (or -1 for one photon per pixel)"));
                    }
                    let wf = ps.int_or("imagewritefrequency", 0)?;
                    s.write_frequency = if wf <= 0 || wf >= 1 << 31 {
                        0
                    } else {
                        wf as u32
                    };
                    s.radius = ps.float_or("radius", 1.0)?;
                    if !(s.radius > 0.0) || !s.radius.is_finite() {
                        return Err(err(
                            ps.loc_of("radius").unwrap_or(&i.loc),
                            "sppm: radius must be a positive number",
                        ));
                    }
                    self.check_unused(&i.params, "integrator \"sppm\"");
                    IntegratorSettings::Sppm(s)
                }
                "path" => {
                    let ps = &i.params;
                    let md = ps.int_or("maxdepth", 5)?;
                    let rr = ps.float_or("rrthreshold", 1.0)?;
                    let strategy = ps.string_or("lightsamplestrategy", "spatial")?;
                    let light_strategy = match strategy.as_str() {
                        "uniform" => crate::integrators::path::LightStrategy::Uniform,
                        "power" => crate::integrators::path::LightStrategy::Power,
                        "spatial" => crate::integrators::path::LightStrategy::Bvh,
                        other => {
                            return Err(err(
                                ps.loc_of("lightsamplestrategy").unwrap_or(&i.loc),
                                format!("unknown lightsamplestrategy \"{other}\": expected uniform, power or spatial"),
                            ))
                        }
                    };
                    let direct = match ps.string_or("directstrategy", "mis")?.as_str() {
                        "mis" => crate::integrators::direct::DirectStrategy::Mis,
                        "light" => crate::integrators::direct::DirectStrategy::Light,
                        "bsdf" => crate::integrators::direct::DirectStrategy::Bsdf,
                        other => {
                            return Err(err(
                                ps.loc_of("directstrategy").unwrap_or(&i.loc),
                                format!(
                                "unknown directstrategy \"{other}\": expected mis, light or bsdf"
                            ),
                            ))
                        }
                    };
                    ps.mark_used("pixelbounds");
                    let settings = crate::integrators::path::PathSettings {
                        max_depth: md.clamp(0, 1 << 16) as u32,
                        rr_threshold: rr,
                        light_strategy,
                        direct,
                    };
                    self.check_unused(&i.params, "integrator \"path\"");
                    IntegratorSettings::Path(settings)
                }
                other => {
                    i.params.mark_all_used();
                    self.warn_once(
                        "integrator",
                        &i.loc,
                        format!("integrator \"{other}\" is not supported; rendering with \"sppm\" and its default settings"),
                    );
                    IntegratorSettings::Sppm(SppmSettings::default())
                }
            },
        };

        if !self.stack.is_empty() {
            let (_, kind, l) = self.stack.last().expect("non-empty").clone();
            let what = match kind {
                Block::Attribute => "AttributeBegin",
                Block::Transform => "TransformBegin",
                Block::Object => "ObjectBegin",
            };
            self.warn(&l, format!("{what} without a matching end"));
        }

        let needs_differentials = self.textures.needs_differentials();
        let has_motion =
            camera.motion.is_some() || self.geometry.instances.iter().any(|i| i.motion.is_some());
        Ok(Scene {
            geometry: self.geometry,
            materials: self.materials,
            textures: self.textures,
            lights: self.lights,
            infinite_lights,
            camera,
            film,
            integrator,
            sampler,
            filter,
            needs_differentials,
            has_motion,
            warnings: self.warnings,
        })
    }
}

/// Material parameter names by material type (for shape overrides).
fn desc_uses(ty: &str, name: &str) -> bool {
    let common = ["bumpmap"];
    let names: &[&str] = match ty {
        "matte" => &["Kd", "sigma"],
        "plastic" => &["Kd", "Ks", "roughness", "remaproughness"],
        "mirror" => &["Kr"],
        "glass" => &[
            "Kr",
            "Kt",
            "eta",
            "index",
            "uroughness",
            "vroughness",
            "remaproughness",
        ],
        "metal" => &[
            "eta",
            "k",
            "roughness",
            "uroughness",
            "vroughness",
            "remaproughness",
        ],
        "uber" => &[
            "Kd",
            "Ks",
            "Kr",
            "Kt",
            "roughness",
            "uroughness",
            "vroughness",
            "eta",
            "index",
            "opacity",
            "remaproughness",
        ],
        _ => &[],
    };
    names.contains(&name) || common.contains(&name)
}

fn to_vec3s(v: &[f64]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| vec3(c[0] as f32, c[1] as f32, c[2] as f32))
        .collect()
}

fn check_indices(v: &[f64], n_points: usize, loc: &Loc) -> Result<Vec<u32>, SceneError> {
    if !v.len().is_multiple_of(3) {
        return Err(err(
            loc,
            format!(
                "\"indices\" needs a multiple of 3 values (triangles) but has {}",
                v.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(v.len());
    for (k, &i) in v.iter().enumerate() {
        if i < 0.0 || i as usize >= n_points {
            return Err(err(
                loc,
                format!(
                    "index {} (value {} of \"indices\") is out of range: the mesh has {} points",
                    i,
                    k + 1,
                    n_points
                ),
            ));
        }
        out.push(i as u32);
    }
    Ok(out)
}

impl ParserTarget for Builder {
    fn directive(&mut self, d: Directive, loc: &Loc, dir: &Path) -> Result<(), SceneError> {
        if self.world_ended {
            return Err(err(loc, "directive after WorldEnd"));
        }
        match d {
            Directive::Identity => self.set(Transform::IDENTITY),
            Directive::Translate(v) => self.apply(Transform::translate(vec3(
                v[0] as f32,
                v[1] as f32,
                v[2] as f32,
            ))),
            Directive::Scale(v) => {
                let t = Transform::scale(v[0], v[1], v[2])
                    .ok_or_else(|| err(loc, "Scale by zero makes the transform singular"))?;
                self.apply(t)
            }
            Directive::Rotate(a, axis) => {
                let t = Transform::rotate(a, axis)
                    .ok_or_else(|| err(loc, "Rotate needs a non-zero axis"))?;
                self.apply(t)
            }
            Directive::LookAt(v) => {
                let t = Transform::look_at([v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]])
                    .ok_or_else(|| {
                        err(loc, "LookAt: the eye and target coincide, or \"up\" is parallel to the viewing direction")
                    })?;
                self.apply(t)
            }
            Directive::CoordinateSystem(name) => {
                self.named_coords.insert(name, self.gs.ctm);
            }
            Directive::CoordSysTransform(name) => match self.named_coords.get(&name).copied() {
                Some(t) => {
                    for (i, ti) in t.iter().enumerate() {
                        if self.gs.active[i] {
                            self.gs.ctm[i] = *ti;
                        }
                    }
                }
                None => self.warn(
                    loc,
                    format!("coordinate system \"{name}\" is not defined; ignored"),
                ),
            },
            Directive::Transform(m) | Directive::ConcatTransform(m) => {
                let concat = matches!(d, Directive::ConcatTransform(_));
                let t = Transform::from_matrix(matrix_from_pbrt(&m))
                    .ok_or_else(|| err(loc, "the transform matrix is singular"))?;
                if concat {
                    self.apply(t)
                } else {
                    self.set(t)
                }
            }
            Directive::TransformBegin => {
                self.stack
                    .push((self.gs.clone(), Block::Transform, loc.clone()));
            }
            Directive::TransformEnd => match self.stack.pop() {
                Some((gs, Block::Transform, _)) => {
                    self.gs.ctm = gs.ctm;
                    self.gs.active = gs.active;
                }
                Some(other) => {
                    self.stack.push(other);
                    return Err(err(
                        loc,
                        "TransformEnd does not match the open AttributeBegin/ObjectBegin",
                    ));
                }
                None => return Err(err(loc, "TransformEnd without TransformBegin")),
            },
            Directive::ActiveTransform(k) => {
                self.gs.active = match k {
                    ActiveKind::Start => [true, false],
                    ActiveKind::End => [false, true],
                    ActiveKind::All => [true, true],
                }
            }
            Directive::TransformTimes(t0, t1) => {
                self.need_options(loc, "TransformTimes")?;
                if !(t0.is_finite() && t1.is_finite() && t0 <= t1) {
                    return Err(err(
                        loc,
                        format!("TransformTimes needs a start time no later than the end time, found {t0} and {t1}"),
                    ));
                }
                self.transform_times = (t0 as f32, t1 as f32);
            }
            Directive::AttributeBegin => {
                self.stack
                    .push((self.gs.clone(), Block::Attribute, loc.clone()));
            }
            Directive::AttributeEnd => match self.stack.pop() {
                Some((gs, Block::Attribute, _)) => self.gs = gs,
                Some(other) => {
                    self.stack.push(other);
                    return Err(err(
                        loc,
                        "AttributeEnd does not match the open TransformBegin/ObjectBegin",
                    ));
                }
                None => return Err(err(loc, "AttributeEnd without AttributeBegin")),
            },
            Directive::ReverseOrientation => {
                self.gs.reverse_orientation = !self.gs.reverse_orientation
            }
            Directive::Camera(ty, params) => {
                self.need_options(loc, "Camera")?;
                let camera_to_world = self.ctm().inverse();
                let end_to_world = self.gs.ctm[1].inverse();
                self.camera_motion = (camera_to_world != end_to_world).then(|| {
                    AnimatedTransform::new(
                        camera_to_world,
                        self.transform_times.0,
                        end_to_world,
                        self.transform_times.1,
                    )
                });
                self.named_coords
                    .insert("camera".into(), [camera_to_world, end_to_world]);
                self.camera = Some((
                    OptionDesc {
                        ty,
                        params,
                        loc: loc.clone(),
                    },
                    camera_to_world,
                ));
                self.camera_dir = dir.to_path_buf();
            }
            Directive::Film(ty, params) => {
                self.film = Some(self.option("Film", ty, params, loc)?);
            }
            Directive::Sampler(ty, params) => {
                self.sampler = Some(self.option("Sampler", ty, params, loc)?);
            }
            Directive::PixelFilter(ty, params) => {
                self.filter = Some(self.option("PixelFilter", ty, params, loc)?);
            }
            Directive::Integrator(ty, params) => {
                self.integrator = Some(self.option("Integrator", ty, params, loc)?);
            }
            Directive::Accelerator(_, params) => {
                self.need_options(loc, "Accelerator")?;
                params.mark_all_used();
            }
            Directive::WorldBegin => {
                if self.world_begun {
                    return Err(err(loc, "a second WorldBegin"));
                }
                self.world_begun = true;
                self.gs.ctm = [Transform::IDENTITY; 2];
                self.gs.active = [true, true];
                self.named_coords.insert("world".into(), self.gs.ctm);
            }
            Directive::WorldEnd => {
                self.need_world(loc, "WorldEnd")?;
                self.world_ended = true;
            }
            Directive::Material(ty, params) => {
                self.need_world(loc, "Material")?;
                let id = self.make_material(&ty, None, &params, loc, dir)?;
                self.check_unused(&params, &format!("material \"{ty}\""));
                self.gs.material = Some(Rc::new(MaterialDesc {
                    ty,
                    params,
                    loc: loc.clone(),
                    id,
                }));
            }
            Directive::MakeNamedMaterial(name, params) => {
                self.need_world(loc, "MakeNamedMaterial")?;
                let ty = params.string("type")?.ok_or_else(|| {
                    err(
                        loc,
                        format!("MakeNamedMaterial \"{name}\" needs a \"string type\" parameter"),
                    )
                })?;
                let id = self.make_material(&ty, None, &params, loc, dir)?;
                self.check_unused(&params, &format!("material \"{ty}\""));
                let desc = Rc::new(MaterialDesc {
                    ty,
                    params,
                    loc: loc.clone(),
                    id,
                });
                Rc::make_mut(&mut self.gs.named_materials).insert(name, desc);
            }
            Directive::NamedMaterial(name) => {
                self.need_world(loc, "NamedMaterial")?;
                match self.gs.named_materials.get(&name) {
                    Some(d) => self.gs.material = Some(d.clone()),
                    None => return Err(err(loc, format!("undefined named material \"{name}\""))),
                }
            }
            Directive::Texture {
                name,
                ty,
                class,
                params,
            } => {
                self.need_world(loc, "Texture")?;
                self.make_texture(name, &ty, &class, params, loc, dir)?;
            }
            Directive::LightSource(ty, params) => {
                self.need_world(loc, "LightSource")?;
                self.light(&ty, &params, loc, dir)?;
            }
            Directive::AreaLightSource(ty, params) => {
                self.need_world(loc, "AreaLightSource")?;
                self.gs.area_light = Some(AreaLightDesc {
                    ty,
                    params: Rc::new(params),
                    loc: loc.clone(),
                    reported: Rc::new(std::cell::Cell::new(false)),
                });
            }
            Directive::Shape(ty, params) => {
                self.need_world(loc, "Shape")?;
                if self.gs.ctm[0] != self.gs.ctm[1] {
                    self.moving_shape(&ty, &params, loc, dir)?;
                } else {
                    self.shape(&ty, &params, loc, dir)?;
                }
            }
            Directive::ObjectBegin(name) => {
                self.need_world(loc, "ObjectBegin")?;
                if self.current_object.is_some() {
                    return Err(err(loc, "ObjectBegin inside another object definition"));
                }
                self.stack
                    .push((self.gs.clone(), Block::Object, loc.clone()));
                self.current_object = Some((name, Vec::new()));
            }
            Directive::ObjectEnd => {
                match self.stack.pop() {
                    Some((gs, Block::Object, _)) => self.gs = gs,
                    Some(other) => {
                        self.stack.push(other);
                        return Err(err(
                            loc,
                            "ObjectEnd does not match the open AttributeBegin/TransformBegin",
                        ));
                    }
                    None => return Err(err(loc, "ObjectEnd without ObjectBegin")),
                }
                let (name, prims) = self.current_object.take().expect("object open");
                let with_bounds: Vec<(PrimInfo, Bounds3)> = prims
                    .into_iter()
                    .map(|p| {
                        (
                            p,
                            crate::accel::prim_bounds(
                                &self.geometry,
                                p.shape,
                                &self.geometry.object_sets,
                            ),
                        )
                    })
                    .collect();
                let set = PrimSet::build(with_bounds, &self.geometry);
                self.geometry.object_sets.push(set);
                self.objects
                    .insert(name, (self.geometry.object_sets.len() - 1) as u32);
            }
            Directive::ObjectInstance(name) => {
                self.need_world(loc, "ObjectInstance")?;
                if self.current_object.is_some() {
                    return Err(err(loc, "ObjectInstance inside an object definition"));
                }
                let Some(&set) = self.objects.get(&name) else {
                    return Err(err(loc, format!("undefined object \"{name}\"")));
                };
                if self.geometry.object_sets[set as usize].is_empty() {
                    return Ok(());
                }
                let t = self.ctm();
                let motion = self.ctm_motion().map(Box::new);
                self.geometry.instances.push(Instance {
                    set,
                    world_to_instance: t.inverse(),
                    instance_to_world: t,
                    motion,
                });
                let k = (self.geometry.instances.len() - 1) as u32;
                self.add_prim(ShapeRef::Instance(k), NONE, NONE);
            }
            Directive::MakeNamedMedium(_, params) => {
                params.mark_all_used();
                self.warn_once(
                    "media",
                    loc,
                    "participating media are ignored (SPPM does not simulate them, as in pbrt-v3)",
                );
            }
            Directive::MediumInterface(_, _) => {
                self.warn_once(
                    "media",
                    loc,
                    "participating media are ignored (SPPM does not simulate them, as in pbrt-v3)",
                );
            }
        }
        Ok(())
    }
}
