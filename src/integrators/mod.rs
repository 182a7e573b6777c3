//! Integrators: stochastic progressive photon mapping (the heart of Caustica).

pub mod direct;
pub mod fpenv;
pub mod path;
pub mod sppm;
pub mod subsurface;
pub mod volpath;

/// Settings of the `sppm` integrator (pbrt-v3 names and defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct SppmSettings {
    /// `numiterations` / `iterations` (64)
    pub iterations: u32,
    /// `maxdepth` (5)
    pub max_depth: u32,
    /// `photonsperiteration` (−1: the number of pixels in the crop window)
    pub photons_per_iteration: i64,
    /// `imagewritefrequency`: write every this many iterations (0: after the last only)
    pub write_frequency: u32,
    /// `radius` (1)
    pub radius: f32,
    /// `adaptivelights` (true): photons choose their light by where its photons were
    /// useful in earlier iterations (see `sppm::photon_lights`)
    pub adaptive_lights: bool,
    /// `lightsamplestrategy` (a Caustica extension for SPPM: `spatial`, the light BVH, by
    /// default; `uniform` as pbrt-v3's SPPM; `power`): how direct lighting at visible points
    /// chooses its light
    pub light_strategy: path::LightStrategy,
    /// `--seed` (0): scrambles the camera samples' Halton digits and shifts the photons'
    /// Halton points, so that runs with different seeds have independent noise; 0 is the
    /// unscrambled sequences of pbrt-v3
    pub seed: u64,
    /// `radiusschedule` (a Caustica extension): `perpixel` (SPPM's, the default) or `global`
    pub radius_schedule: RadiusSchedule,
    /// `volumeradius` (a Caustica extension; 0, the default: [`VOLUME_RADIUS_FACTOR`] times
    /// the surface radius): the initial radius of volume visible points in media
    pub volume_radius: f32,
}

/// The default initial volume radius over the surface radius: a ball gathers photons from a
/// volume, a disc from an area, and photon events in a medium are far sparser per unit
/// volume than hits per unit area on the surfaces they light, so the ball starts larger (it
/// shrinks by the same rule).
pub const VOLUME_RADIUS_FACTOR: f32 = 4.0;

impl SppmSettings {
    /// The initial radius of volume visible points.
    pub fn initial_volume_radius(&self) -> f32 {
        if self.volume_radius > 0.0 {
            self.volume_radius
        } else {
            VOLUME_RADIUS_FACTOR * self.radius
        }
    }
}

/// How the gather radius shrinks over iterations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RadiusSchedule {
    /// SPPM's (§4.4 of SPPM.md): each pixel's radius shrinks with the photons it collected;
    /// every iteration builds on the ones before
    #[default]
    PerPixel,
    /// Knaus and Zwicker's probabilistic PPM: the radius of iteration i is the same for every
    /// pixel, r²ᵢ₊₁ = r²ᵢ (i + α)/(i + 1) (1-based i, α = 2/3), and every iteration is an
    /// independent estimate, averaged — so iterations can run anywhere, in any order
    Global,
}

impl Default for SppmSettings {
    fn default() -> Self {
        SppmSettings {
            iterations: 64,
            max_depth: 5,
            photons_per_iteration: -1,
            write_frequency: 0,
            radius: 1.0,
            adaptive_lights: true,
            light_strategy: path::LightStrategy::Bvh,
            seed: 0,
            radius_schedule: RadiusSchedule::PerPixel,
            volume_radius: 0.0,
        }
    }
}

/// Which integrator the scene asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegratorSettings {
    /// stochastic progressive photon mapping
    Sppm(SppmSettings),
    /// path tracing
    Path(path::PathSettings),
}

/// The path tracer's sampler for the scene's `Sampler` directive with `spp` samples per pixel.
/// Types without an implementation of their own map to the nearest one (the builder warns).
/// `seed` selects independent noise (0: the default sequences).
pub fn make_sampler(
    scene: &crate::scene::Scene,
    spp: u32,
    seed: u64,
) -> crate::sampling::samplers::Sampler {
    use crate::sampling::samplers::*;
    let s = &scene.sampler;
    let res = [
        scene.film.resolution[0] as i32,
        scene.film.resolution[1] as i32,
    ];
    match s.name.as_str() {
        "random" => IndependentSampler::new(spp, seed).into(),
        "stratified" => {
            if spp == s.x_samples * s.y_samples {
                StratifiedSampler::new(s.x_samples, s.y_samples, s.jitter, seed).into()
            } else {
                // --spp changed the count: keep a square-ish stratification.
                let x = (spp as f64).sqrt().ceil() as u32;
                let y = spp.div_ceil(x.max(1));
                StratifiedSampler::new(x, y, s.jitter, seed).into()
            }
        }
        "sobol" => SobolSampler::new(spp, res, seed).into(),
        "02sequence" | "lowdiscrepancy" | "maxmindist" => ZeroTwoSampler::new(spp, seed).into(),
        _ => HaltonSampler::new(spp, res, seed).into(),
    }
}
