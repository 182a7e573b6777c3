//! Scenes: the pbrt-v3 parser, the builder that turns directives into objects, and the
//! built [`Scene`] the integrators render.

mod builder;
pub mod error;
pub mod params;
pub mod parser;

pub use builder::Builder;
pub use error::{Loc, SceneError, Warning};

use crate::accel::Geometry;
use crate::camera::Camera;
use crate::film::FilmSettings;
use crate::geometry::Ray;
use crate::integrators::IntegratorSettings;
use crate::lights::Light;
use crate::materials::Material;
use crate::shapes::SurfaceInteraction;
use crate::spectrum::Rgb;
use crate::textures::Textures;
use std::path::Path;

/// The scene's `Sampler` directive (used by the path tracer; SPPM has its own).
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerSettings {
    /// type name
    pub name: String,
    /// samples per pixel
    pub pixel_samples: u32,
    /// stratified: x samples
    pub x_samples: u32,
    /// stratified: y samples
    pub y_samples: u32,
    /// stratified: jitter
    pub jitter: bool,
}

impl Default for SamplerSettings {
    fn default() -> Self {
        SamplerSettings {
            name: "halton".into(),
            pixel_samples: 16,
            x_samples: 4,
            y_samples: 4,
            jitter: true,
        }
    }
}

/// A renderable scene.
pub struct Scene {
    /// shapes and the acceleration structure
    pub geometry: Geometry,
    /// materials
    pub materials: Vec<Material>,
    /// textures
    pub textures: Textures,
    /// lights
    pub lights: Vec<Light>,
    /// indices of infinite lights
    pub infinite_lights: Vec<u32>,
    /// camera
    pub camera: Camera,
    /// film
    pub film: FilmSettings,
    /// integrator
    pub integrator: IntegratorSettings,
    /// sampler (for the path tracer)
    pub sampler: SamplerSettings,
    /// pixel filter (for the path tracer)
    pub filter: crate::filters::Filter,
    /// warnings produced while loading
    pub warnings: Vec<Warning>,
    /// some texture filters with screen-space derivatives (camera rays then carry them)
    pub needs_differentials: bool,
    /// FNV-1a 64 of the texts of the scene files (in the order parsed, with their includes) and
    /// of the contents of every file read to build it (meshes, images, tables): what
    /// checkpoints record to recognise the scene
    pub source_hash: u64,
    /// the camera or some geometry moves during the shutter (camera rays and photons then
    /// carry a time sample; without motion they take none, so static images do not change)
    pub has_motion: bool,
    /// participating media (`MakeNamedMedium`)
    pub media: Vec<crate::media::Medium>,
    /// (inside, outside) media of the surfaces that separate two media; index 0 stands for
    /// "no change" (see [`crate::shapes::SurfaceInteraction::medium_interface`])
    pub medium_interfaces: Vec<[u32; 2]>,
    /// the medium each light sits in ([`NONE`](crate::shapes::NONE): vacuum)
    pub light_media: Vec<u32>,
    /// the medium the camera sits in
    pub camera_medium: u32,
}

impl Scene {
    /// Closest hit with its full interaction.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceInteraction> {
        let hit = self.geometry.intersect(ray)?;
        Some(self.geometry.interaction(ray, &hit))
    }

    /// True when something blocks the ray within (0, t_max).
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.geometry.occluded(ray)
    }

    /// True when the surface at `si` has no material (`Material ""`): rays pass through it.
    #[inline]
    pub fn is_boundary(&self, si: &SurfaceInteraction) -> bool {
        si.material == crate::shapes::NONE || self.materials[si.material as usize].is_interface()
    }

    /// True when the scene has participating media (only then do integrators track them).
    #[inline]
    pub fn has_media(&self) -> bool {
        !self.media.is_empty()
    }

    /// The medium a ray leaving `si` in direction `w` travels in, when it was in `current`
    /// before: the side of the surface's interface that `w` points to (the geometric
    /// normal's side is the outside), or `current` for a surface that separates nothing.
    #[inline]
    pub fn medium_after(
        &self,
        si: &SurfaceInteraction,
        w: crate::geometry::Vec3,
        current: u32,
    ) -> u32 {
        if si.medium_interface == 0 {
            return current;
        }
        let [inside, outside] = self.medium_interfaces[si.medium_interface as usize];
        if w.dot(si.n) > 0.0 {
            outside
        } else {
            inside
        }
    }

    /// Transmittance along the shadow ray `ray` (from its origin to `ray.at(ray.t_max)`)
    /// that starts in `medium`: zero if a surface with a material blocks it, else the
    /// product of the media's transmittances over the pieces between the material-less
    /// boundaries it crosses (pbrt-v3's `VisibilityTester::Tr`).
    pub fn transmittance(&self, ray: &Ray, medium: u32, rng: &mut crate::sampling::Rng) -> Rgb {
        let mut tr = Rgb::WHITE;
        let mut ray = *ray;
        let mut medium = medium;
        let target = ray.at(ray.t_max);
        for _ in 0..MAX_BOUNDARY_CROSSINGS {
            let hit = self.intersect(&ray);
            if let Some(si) = &hit {
                if !self.is_boundary(si) {
                    return Rgb::BLACK;
                }
            }
            if medium != crate::shapes::NONE {
                let t_end = hit.as_ref().map_or(ray.t_max, |si| si.t);
                tr *= self.media[medium as usize].tr(&ray, t_end, rng);
                if tr.is_black() {
                    return tr;
                }
            }
            let Some(si) = hit else {
                return tr;
            };
            medium = self.medium_after(&si, ray.d, medium);
            ray = si.spawn_ray_to(target);
        }
        Rgb::BLACK
    }
}

/// Boundaries a shadow ray may cross before it counts as blocked (a guard against rays
/// that creep along a surface; real scenes cross a handful).
const MAX_BOUNDARY_CROSSINGS: usize = 64;

/// Load a scene file (and its includes).
pub fn load_file(path: &Path) -> Result<Scene, SceneError> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut b = Builder::new(&dir);
    parser::parse_file(path, &mut b)?;
    b.finish()
}

/// Load a scene file, rendering at `resolution` whatever its film says (for previews and tests;
/// the film's aspect ratio is the caller's business).
pub fn load_file_at_resolution(path: &Path, resolution: [usize; 2]) -> Result<Scene, SceneError> {
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut b = Builder::new(&dir);
    b.resolution_override = Some(resolution);
    parser::parse_file(path, &mut b)?;
    b.finish()
}

/// Load a scene from text; relative file names resolve against `dir`.
pub fn load_str(text: &str, name: &str, dir: &Path) -> Result<Scene, SceneError> {
    let mut b = Builder::new(dir);
    parser::parse_str(text, name, dir, &mut b)?;
    b.finish()
}
