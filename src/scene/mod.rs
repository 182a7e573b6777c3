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
    /// FNV-1a 64 of the texts of the scene files (in the order parsed, with their includes):
    /// what checkpoints record to recognise the scene
    pub source_hash: u64,
    /// the camera or some geometry moves during the shutter (camera rays and photons then
    /// carry a time sample; without motion they take none, so static images do not change)
    pub has_motion: bool,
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
}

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
