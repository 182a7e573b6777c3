//! The `--stats` JSON document (serde): scene, settings, times, photons, memory, radii,
//! per-light photons and the `--reference` measurements. Non-finite numbers become `null`.

use super::convergence::ConvergencePoint;
use crate::integrators::sppm::RenderReport;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// The integrator settings in use.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "integrator", rename_all = "lowercase")]
pub enum Settings {
    /// stochastic progressive photon mapping
    Sppm {
        /// iterations asked for
        iterations: u32,
        /// maximum path depth
        max_depth: u32,
        /// photons per iteration (resolved)
        photons_per_iteration: u64,
        /// the initial radius (resolved, also for `--radius auto`)
        initial_radius: f32,
        /// write every this many iterations (0: at the end)
        image_write_frequency: u32,
        /// adaptive photon light selection
        adaptive_lights: bool,
    },
    /// the path tracer
    Path {
        /// samples per pixel
        samples_per_pixel: u32,
        /// maximum path depth
        max_depth: u32,
        /// Russian roulette threshold
        rr_threshold: f32,
    },
}

/// Seconds spent in each pass.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Times {
    /// wall time of the render
    pub total: f64,
    /// camera pass
    pub camera_pass: f64,
    /// grid build
    pub grid: f64,
    /// photon pass
    pub photon_pass: f64,
    /// statistics update
    pub update: f64,
    /// image formation and writing
    pub write: f64,
}

/// Final radius statistics over pixels.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Radius {
    /// smallest
    pub min: f32,
    /// median
    pub median: f32,
    /// largest
    pub max: f32,
}

/// One light's photons.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LightStats {
    /// photons that left the light
    pub photons_shot: u64,
    /// of those, photons that arrived where a visible point could see them
    pub photons_reaching_visible_points: u64,
    /// the probability of choosing the light in the last iteration
    pub selection_probability: f64,
}

/// The image size (the crop window's).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImageSize {
    /// width
    pub width: usize,
    /// height
    pub height: usize,
}

/// The whole document.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// scene files (or the demo scene)
    pub scene: Vec<String>,
    /// integrator settings
    pub settings: Settings,
    /// iterations completed
    pub iterations_completed: u32,
    /// time limit or interrupt
    pub stopped_early: bool,
    /// samples dropped because they were NaN or infinite
    pub non_finite_samples: u64,
    /// the seed of the samples (`--seed`)
    pub seed: u64,
    /// per-pass times
    pub times: Times,
    /// photons traced (0 for the path tracer)
    pub photons_traced: u64,
    /// visible points of the last iteration
    pub visible_points: usize,
    /// grid cells per visible point's box (insertions with atomic deposits; cells gathered
    /// from, in the grid the gather chose, otherwise)
    pub grid_cells_per_visible_point: f64,
    /// visible points examined per photon hit
    pub checks_per_photon_hit: f64,
    /// peak resident memory, if known
    pub peak_memory_bytes: Option<u64>,
    /// final radii
    pub radius: Radius,
    /// per light, in scene order
    pub lights: Vec<LightStats>,
    /// image size
    pub image: ImageSize,
    /// the `--reference` image, if any
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// with `--reference`: the error after every iteration
    #[serde(skip_serializing_if = "Option::is_none")]
    pub convergence: Option<Vec<ConvergencePoint>>,
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

impl Stats {
    /// The document of a finished render.
    pub fn new(scenes: &[PathBuf], r: &RenderReport, settings: Settings, path: bool) -> Stats {
        let scene = if scenes.is_empty() {
            vec!["(built-in demo scene)".to_string()]
        } else {
            scenes.iter().map(|p| p.display().to_string()).collect()
        };
        let t = &r.times;
        Stats {
            scene,
            settings,
            iterations_completed: r.iterations,
            stopped_early: r.stopped_early,
            non_finite_samples: r.non_finite_samples,
            seed: 0,
            times: Times {
                total: secs(r.total),
                camera_pass: secs(t.camera),
                grid: secs(t.grid),
                photon_pass: secs(t.photons),
                update: secs(t.update),
                write: secs(t.write),
            },
            photons_traced: if path { 0 } else { r.photons_emitted },
            visible_points: r.visible_points,
            grid_cells_per_visible_point: r.cells_per_visible_point,
            checks_per_photon_hit: r.checks_per_lookup,
            peak_memory_bytes: super::peak_memory_bytes(),
            radius: Radius {
                min: r.radius.min,
                median: r.radius.median,
                max: r.radius.max,
            },
            lights: r
                .lights
                .iter()
                .map(|l| LightStats {
                    photons_shot: l.shot,
                    photons_reaching_visible_points: l.reached,
                    selection_probability: l.probability,
                })
                .collect(),
            image: ImageSize {
                width: r.width,
                height: r.height,
            },
            reference: None,
            convergence: None,
        }
    }

    /// Pretty-printed JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into());
        s.push('\n');
        s
    }
}
