//! Stochastic progressive photon mapping, as `../shared/SPPM.md` specifies.
//!
//! The driver reads like §4: for each iteration, the camera pass ([`camera_pass`]), the
//! visible-point grid ([`grid`]), the photon pass ([`photon_pass`]) and the statistics
//! update ([`update`]), then the image write of §4.5 when it is due.
//!
//! Deliberate differences from pbrt-v3 (see the README): an escaping camera ray adds
//! infinite-light emission only at depth 0 or after a specular bounce; the default
//! `imagewritefrequency` means "after the last iteration only"; float images are 32-bit;
//! photon paths apply the adjoint shading-normal correction of §7; a visible point whose BSDF
//! sample could carry at most 10⁻³ of a light's direct light samples that light alone
//! (`direct::bsdf_sampling_negligible`).

pub mod camera_pass;
pub mod driver;
pub mod gather;
pub mod grid;
pub mod photon_lights;
pub mod photon_pass;
pub mod state;
pub mod update;
pub mod volume;

use crate::bsdf::BsdfFrame;
use crate::film::PixelBounds;
use crate::geometry::Vec3;
use crate::integrators::direct::total_power;
use crate::integrators::SppmSettings;
use crate::sampling::Distribution1D;
use crate::scene::Scene;
use crate::spectrum::Rgb;
use camera_pass::Tile;
use grid::VisiblePointGrid;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32};
use std::time::{Duration, Instant};
use update::PixelStats;

/// Tile edge in pixels.
pub const TILE: usize = 16;
/// Photons per parallel work item.
pub const PHOTON_CHUNK: usize = 8192;

/// A pixel's visible point of the current iteration.
#[derive(Clone, Copy, Debug, Default)]
pub struct VisiblePoint {
    /// position
    pub p: Vec3,
    /// outgoing direction (towards the camera)
    pub wo: Vec3,
    /// camera-path throughput (black: no visible point)
    pub beta: Rgb,
    /// BSDF frame
    pub geo: BsdfFrame,
    /// first lobe in the tile's pool
    pub lobe_start: u32,
    /// number of lobes
    pub lobe_count: u32,
    /// tile whose pool holds the lobes
    pub tile: u32,
    /// width of the pixel's footprint at the visible point (world units), for `--radius auto`
    pub footprint: f32,
    /// this iteration's emitted and direct light along the camera path
    pub ld: Rgb,
}

impl VisiblePoint {
    /// Its lobes, in the pool of its tile's scratch.
    #[inline(always)]
    pub fn lobes<'t>(&self, tiles: &'t [camera_pass::TileScratch]) -> &'t [crate::bsdf::Lobe] {
        let start = self.lobe_start as usize;
        &tiles[self.tile as usize].lobes[start..start + self.lobe_count as usize]
    }
}

/// Persistent per-pixel state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelState {
    /// Σ over iterations of emitted + direct light along the camera path
    pub ld: Rgb,
    /// photon statistics
    pub stats: PixelStats,
}

/// Per-pixel quantities added to concurrently by the photon pass.
#[derive(Debug, Default)]
pub struct PixelAtomics {
    /// Φ, one f32 (as bits) per channel
    pub phi: [AtomicU32; 3],
    /// M
    pub m: AtomicU32,
}

/// The photons' light choice: proportional to each light's power (luminance).
pub fn light_power_distribution(lights: &[crate::lights::Light]) -> Distribution1D {
    let powers: Vec<f32> = lights
        .iter()
        .map(|l| l.power().luminance().max(0.0))
        .collect();
    Distribution1D::new(&powers)
}

/// What the passes share.
pub struct SppmContext<'a> {
    /// the scene
    pub scene: &'a Scene,
    /// settings (after command-line overrides)
    pub settings: &'a SppmSettings,
    /// light choice for photons: by power
    pub light_distr: Distribution1D,
    /// light choice for direct lighting at visible points: the light BVH
    pub direct_lights: crate::lights::sampler::LightSampler,
    /// photons per iteration (resolved)
    pub photons_per_iteration: u64,
    /// this iteration's grid
    pub grid: VisiblePointGrid,
    /// ray-differential scale for texture filtering: 1/√iterations, as pbrt-v3
    pub diff_scale: f32,
}

/// How photons reach visible points (both give the same pairs; see [`gather`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DepositMode {
    /// record photon hits, bin them, and let each visible point gather (no atomics,
    /// bit-identical for any thread count) — the default
    #[default]
    Gather,
    /// the reference design: a grid of visible points and atomic adds per photon
    Atomic,
}

/// Photons traced per batch in gather mode (bounds the photon-hit buffer).
pub const GATHER_BATCH: u64 = 1 << 18;

/// How a render is run.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// deposit strategy
    pub deposit: DepositMode,
    /// images to write (format by extension), every write
    pub outputs: Vec<PathBuf>,
    /// no progress output
    pub quiet: bool,
    /// stop after the iteration during which this much time has passed
    pub time_limit: Option<Duration>,
    /// choose the initial radius from the first iteration's pixel footprints
    /// ([`AUTO_RADIUS_PIXELS`] times their median)
    pub auto_radius: bool,
    /// called with the current image after every iteration (live previews, convergence
    /// measurements); the image is formed only when this is set
    pub on_image: Option<ImageHook>,
    /// the iterations to render (all of them by default); other shards need the global
    /// radius schedule
    pub shard: state::Shard,
    /// where and how often to save the state
    pub checkpoint: Option<CheckpointSpec>,
    /// the state to continue from
    pub resume: Option<std::sync::Arc<state::Checkpoint>>,
    /// the scene's identity, recorded in checkpoints and checked on resume
    pub identity: state::Identity,
}

/// `--checkpoint FILE --checkpoint-every N`.
#[derive(Clone, Debug)]
pub struct CheckpointSpec {
    /// the file (written atomically)
    pub path: PathBuf,
    /// also every this many iterations (0: only at the end, at the time limit or a stop)
    pub every: u32,
}

/// The image after an iteration, as given to [`RenderOptions::on_image`].
pub struct IterationImage<'a> {
    /// iterations done (for the path tracer: its samples per pixel, once, at the end)
    pub iteration: u32,
    /// width (the crop window's)
    pub width: usize,
    /// height
    pub height: usize,
    /// row-major pixels, the film scale applied
    pub pixels: &'a [Rgb],
    /// time since the render started
    pub elapsed: Duration,
}

/// A callback for [`IterationImage`]s.
#[derive(Clone)]
pub struct ImageHook(pub std::sync::Arc<dyn Fn(&IterationImage<'_>) + Send + Sync>);

impl std::fmt::Debug for ImageHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ImageHook")
    }
}

/// `--radius auto`: the initial radius is this many pixel footprints (the median over the
/// first iteration's visible points of the width of one pixel projected along the camera path).
pub const AUTO_RADIUS_PIXELS: f32 = 2.0;

/// Time spent in each pass, summed over iterations.
#[derive(Clone, Copy, Debug, Default)]
pub struct PassTimes {
    /// camera pass
    pub camera: Duration,
    /// grid build
    pub grid: Duration,
    /// photon pass
    pub photons: Duration,
    /// statistics update
    pub update: Duration,
    /// image formation and writing
    pub write: Duration,
}

/// Radius statistics over pixels.
#[derive(Clone, Copy, Debug, Default)]
pub struct RadiusStats {
    /// smallest
    pub min: f32,
    /// median
    pub median: f32,
    /// largest
    pub max: f32,
}

/// What a render did.
#[derive(Clone, Debug, Default)]
pub struct RenderReport {
    /// iterations completed
    pub iterations: u32,
    /// photons per iteration
    pub photons_per_iteration: u64,
    /// photons emitted in total
    pub photons_emitted: u64,
    /// per-pass times
    pub times: PassTimes,
    /// wall time
    pub total: Duration,
    /// visible points of the last iteration
    pub visible_points: usize,
    /// grid cells per visible point's box, last iteration (its insertions with atomic
    /// deposits; with gathering, the cells it gathers from, in the grid the gather chose)
    pub cells_per_visible_point: f64,
    /// visible points examined per photon lookup (all iterations)
    pub checks_per_lookup: f64,
    /// deposits per photon lookup
    pub deposits_per_lookup: f64,
    /// final radii
    pub radius: RadiusStats,
    /// the run was stopped early (time limit or interrupt)
    pub stopped_early: bool,
    /// the initial radius used
    pub initial_radius: f32,
    /// images written
    pub writes: u32,
    /// the final image, row-major over the crop window, with the film scale applied
    pub image: Vec<Rgb>,
    /// its width
    pub width: usize,
    /// its height
    pub height: usize,
    /// per light (scene order): photons shot, photons that reached a visible point, and the
    /// final photon selection probability
    pub lights: Vec<LightReport>,
    /// samples dropped because they were not finite (camera paths, pixels' photon sums)
    pub non_finite_samples: u64,
}

/// How one light's photons fared over a render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightReport {
    /// photons that left the light
    pub shot: u64,
    /// of those, photons that arrived where a visible point could see them
    pub reached: u64,
    /// the probability of choosing the light in the last iteration
    pub probability: f64,
}

/// Errors that stop a render.
#[derive(Debug)]
pub enum RenderError {
    /// the scene cannot be rendered as asked
    Scene(String),
    /// an image could not be written
    Output(String),
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::Scene(s) => write!(f, "error: {s}"),
            RenderError::Output(s) => write!(f, "error: {s}"),
        }
    }
}

impl std::error::Error for RenderError {}

/// The pixels, stored tile by tile.
pub struct TiledPixels {
    /// rendered region
    pub bounds: PixelBounds,
    /// tiles in storage order
    pub tiles: Vec<Tile>,
}

impl TiledPixels {
    /// Split the bounds into tiles.
    pub fn new(bounds: PixelBounds) -> TiledPixels {
        let mut tiles = Vec::new();
        let mut start = 0;
        let mut y = bounds.y0;
        while y < bounds.y1 {
            let h = TILE.min(bounds.y1 - y);
            let mut x = bounds.x0;
            while x < bounds.x1 {
                let w = TILE.min(bounds.x1 - x);
                tiles.push(Tile {
                    x0: x,
                    y0: y,
                    w,
                    h,
                    start,
                });
                start += w * h;
                x += w;
            }
            y += h;
        }
        TiledPixels { bounds, tiles }
    }

    /// Reorder row-major values of the bounds into tile order.
    pub fn from_row_major<T: Copy + Default>(&self, values: &[T]) -> Vec<T> {
        let w = self.bounds.width();
        let mut out = vec![T::default(); self.bounds.area()];
        for t in &self.tiles {
            for ty in 0..t.h {
                for tx in 0..t.w {
                    let src = (t.y0 - self.bounds.y0 + ty) * w + (t.x0 - self.bounds.x0 + tx);
                    out[t.start + ty * t.w + tx] = values[src];
                }
            }
        }
        out
    }

    /// Reorder tile-ordered values into row-major order of the bounds.
    pub fn to_row_major<T: Copy + Default>(&self, values: &[T]) -> Vec<T> {
        self.map_to_row_major(values, |v| *v)
    }

    /// `f` of each tile-ordered value, in row-major order of the bounds (one buffer, no copy
    /// of `values` in between).
    pub fn map_to_row_major<T, U: Copy + Default>(
        &self,
        values: &[T],
        f: impl Fn(&T) -> U,
    ) -> Vec<U> {
        let w = self.bounds.width();
        let mut out = vec![U::default(); self.bounds.area()];
        for t in &self.tiles {
            for ty in 0..t.h {
                for tx in 0..t.w {
                    let dst = (t.y0 - self.bounds.y0 + ty) * w + (t.x0 - self.bounds.x0 + tx);
                    out[dst] = f(&values[t.start + ty * t.w + tx]);
                }
            }
        }
        out
    }
}

/// Progress callback: (iteration completed (1-based), total iterations, photons so far, elapsed).
pub type Progress<'a> = &'a (dyn Fn(u32, u32, u64, Duration) + Sync);

/// Render `scene` with SPPM. `stop` (Ctrl-C) and the time limit are polled inside the passes:
/// the iteration running then is abandoned, and the image is that of the iterations done
/// before it (none: no image is written and the report's image is empty). With
/// `opts.resume` the render continues from a checkpoint; with `opts.checkpoint` it saves its
/// state every so often and at the end; `opts.shard` renders only some iterations.
pub fn render(
    scene: &Scene,
    settings: &SppmSettings,
    opts: &RenderOptions,
    stop: Option<&AtomicBool>,
    progress: Option<Progress<'_>>,
) -> Result<RenderReport, RenderError> {
    check_renderable(scene, settings)?;
    let mut sppm = driver::Sppm::new(scene, settings, opts)?;
    if let Some(ck) = &opts.resume {
        sppm.restore(ck).map_err(RenderError::Scene)?;
    }
    let abort = driver::Abort {
        stop,
        deadline: opts.time_limit.map(|l| sppm.start + l),
    };
    let total = opts.shard.len(settings.iterations);
    let mut written = None;
    let mut image = Vec::new();
    if sppm.prepare(&abort) {
        let todo = opts.shard.iterations(settings.iterations);
        for iter in todo.skip(sppm.report.iterations as usize) {
            if abort.now() || !sppm.iterate(iter, &abort) {
                break;
            }
            let done = sppm.report.iterations;
            let last = done == total || abort.now();
            if last {
                sppm.release_photon_buffers();
            }
            let t = Instant::now();
            image = after_iteration(&mut sppm, scene, settings, opts, last, &mut written)?;
            sppm.report.times.write += t.elapsed();
            if let Some(p) = progress {
                p(
                    done,
                    total,
                    sppm.report.photons_emitted,
                    sppm.start.elapsed(),
                );
            }
            if last {
                break;
            }
        }
    }
    sppm.release_photon_buffers();
    let done = sppm.report.iterations;
    if done > 0 && written != Some(done) {
        // Stopped mid-iteration, or resumed from a finished checkpoint.
        image = sppm.image();
        sppm.write(&image)?;
    }
    if let Some(c) = &opts.checkpoint {
        save_checkpoint(&sppm, &c.path, &image)?;
    }
    sppm.report.stopped_early = done < total;
    Ok(sppm.finish(if done > 0 { image } else { Vec::new() }))
}

/// §4.5 after a completed iteration: the image for the hook, the image files when due, and
/// the checkpoint when due. Returns the image if it was formed.
fn after_iteration(
    sppm: &mut driver::Sppm<'_>,
    scene: &Scene,
    settings: &SppmSettings,
    opts: &RenderOptions,
    last: bool,
    written: &mut Option<u32>,
) -> Result<Vec<Rgb>, RenderError> {
    let done = sppm.report.iterations;
    let due = settings.write_frequency > 0 && done.is_multiple_of(settings.write_frequency);
    let checkpoint_due = opts
        .checkpoint
        .as_ref()
        .is_some_and(|c| c.every > 0 && done.is_multiple_of(c.every) && !last);
    if !(due || last || checkpoint_due || opts.on_image.is_some()) {
        return Ok(Vec::new());
    }
    let img = sppm.image();
    if let Some(hook) = &opts.on_image {
        let b = scene.film.pixel_bounds();
        (hook.0)(&IterationImage {
            iteration: done,
            width: b.width(),
            height: b.height(),
            pixels: &img,
            elapsed: sppm.start.elapsed(),
        });
    }
    if due || last {
        sppm.write(&img)?;
        *written = Some(done);
    }
    if checkpoint_due {
        let c = opts.checkpoint.as_ref().expect("checked above");
        save_checkpoint(sppm, &c.path, &img)?;
    }
    Ok(img)
}

/// Writes the state with `preview` (the current image, or nothing yet) to `path`.
fn save_checkpoint(
    sppm: &driver::Sppm<'_>,
    path: &std::path::Path,
    preview: &[Rgb],
) -> Result<(), RenderError> {
    let ck = sppm.checkpoint();
    let preview = if preview.is_empty() {
        let (w, h) = ck.size();
        vec![Rgb::BLACK; w * h]
    } else {
        preview.to_vec()
    };
    state::write(path, &ck, &preview).map_err(RenderError::Output)
}

/// What makes a scene unrenderable with SPPM, found before any work is done.
fn check_renderable(scene: &Scene, settings: &SppmSettings) -> Result<(), RenderError> {
    if scene.lights.is_empty() {
        return Err(RenderError::Scene(
            "the scene has no lights: SPPM needs at least one light with non-zero power".into(),
        ));
    }
    let power = total_power(scene);
    if !(power > 0.0) {
        return Err(RenderError::Scene(
            "all of the scene's lights have zero power: nothing would be lit".into(),
        ));
    }
    if settings.photons_per_iteration > MAX_PHOTONS_PER_ITERATION as i64 {
        return Err(RenderError::Scene(format!(
            "\"photonsperiteration\" is {}, more than the {} photons per iteration that the per-pixel photon counts can hold",
            settings.photons_per_iteration, MAX_PHOTONS_PER_ITERATION
        )));
    }
    Ok(())
}

/// The most photons one iteration may trace (a pixel's count of photons in an iteration is
/// a `u32`).
pub const MAX_PHOTONS_PER_ITERATION: u64 = u32::MAX as u64;

/// The current image (row-major over the crop window), before the film scale.
pub fn form_image(
    layout: &TiledPixels,
    pixels: &[PixelState],
    iterations: u32,
    photons_per_iteration: u64,
) -> Vec<Rgb> {
    let values: Vec<Rgb> = pixels
        .par_iter()
        .with_min_len(4096)
        .map(|p| update::estimate(p.ld, &p.stats, iterations as u64, photons_per_iteration))
        .collect();
    layout.to_row_major(&values)
}
