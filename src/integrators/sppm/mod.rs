//! Stochastic progressive photon mapping, as `../shared/SPPM.md` specifies.
//!
//! The driver reads like §4: for each iteration, the camera pass ([`camera_pass`]), the
//! visible-point grid ([`grid`]), the photon pass ([`photon_pass`]) and the statistics
//! update ([`update`]), then the image write of §4.5 when it is due.
//!
//! Deliberate differences from pbrt-v3 (see the README): an escaping camera ray adds
//! infinite-light emission only at depth 0 or after a specular bounce; the default
//! `imagewritefrequency` means "after the last iteration only"; float images are 32-bit;
//! photon paths apply the adjoint shading-normal correction of §7.

pub mod camera_pass;
pub mod gather;
pub mod grid;
pub mod photon_lights;
pub mod photon_pass;
pub mod update;

use crate::bsdf::{BsdfFrame, Lobe};
use crate::film::PixelBounds;
use crate::geometry::Vec3;
use crate::integrators::direct::total_power;
use crate::integrators::fpenv;
use crate::integrators::SppmSettings;
use crate::sampling::samplers::HaltonSampler;
use crate::sampling::Distribution1D;
use crate::scene::Scene;
use crate::spectrum::Rgb;
use camera_pass::{Tile, TileOutput, TileScratch};
use grid::VisiblePointGrid;
use photon_pass::PhotonStats;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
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
}

/// Persistent per-pixel state.
#[derive(Clone, Copy, Debug)]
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
    /// grid insertions per visible point (last iteration)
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

    /// Reorder tile-ordered values into row-major order of the bounds.
    pub fn to_row_major<T: Copy + Default>(&self, values: &[T]) -> Vec<T> {
        let w = self.bounds.width();
        let mut out = vec![T::default(); self.bounds.area()];
        for t in &self.tiles {
            for ty in 0..t.h {
                for tx in 0..t.w {
                    let dst = (t.y0 - self.bounds.y0 + ty) * w + (t.x0 - self.bounds.x0 + tx);
                    out[dst] = values[t.start + ty * t.w + tx];
                }
            }
        }
        out
    }
}

/// Split `v` into the tiles' contiguous pieces.
fn split_tiles<'a, T>(mut v: &'a mut [T], tiles: &[Tile]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(tiles.len());
    for t in tiles {
        let (a, b) = v.split_at_mut(t.w * t.h);
        out.push(a);
        v = b;
    }
    out
}

/// Progress callback: (iteration completed (1-based), total iterations, photons so far, elapsed).
pub type Progress<'a> = &'a (dyn Fn(u32, u32, u64, Duration) + Sync);

/// Render `scene` with SPPM. `stop` is polled between iterations (Ctrl-C).
pub fn render(
    scene: &Scene,
    settings: &SppmSettings,
    opts: &RenderOptions,
    stop: Option<&AtomicBool>,
    progress: Option<Progress<'_>>,
) -> Result<RenderReport, RenderError> {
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
    let start = Instant::now();
    let bounds = scene.film.pixel_bounds();
    let layout = TiledPixels::new(bounds);
    let n_pixels = bounds.area();
    let photons_per_iteration = if settings.photons_per_iteration > 0 {
        settings.photons_per_iteration as u64
    } else {
        n_pixels as u64
    };
    let mut ctx = SppmContext {
        scene,
        settings,
        light_distr: Distribution1D::new(&[1.0]),
        direct_lights: settings.light_strategy.build(scene),
        photons_per_iteration,
        grid: VisiblePointGrid::default(),
        diff_scale: 1.0 / (settings.iterations.max(1) as f32).sqrt(),
    };
    let mut pixels = vec![
        PixelState {
            ld: Rgb::BLACK,
            stats: PixelStats {
                radius: settings.radius,
                n: 0.0,
                tau: Rgb::BLACK,
            },
        };
        n_pixels
    ];
    let mut vps = vec![VisiblePoint::default(); n_pixels];
    let atomics: Vec<PixelAtomics> = match opts.deposit {
        DepositMode::Atomic => (0..n_pixels).map(|_| PixelAtomics::default()).collect(),
        DepositMode::Gather => Vec::new(),
    };
    let mut accum: Vec<(Rgb, u32)> = vec![(Rgb::BLACK, 0); n_pixels];
    let mut bins = gather::PhotonBins::default();
    let mut scratch: Vec<TileScratch> = vec![TileScratch::default(); layout.tiles.len()];
    let res = [
        scene.film.resolution[0] as i32,
        scene.film.resolution[1] as i32,
    ];
    let base_sampler = HaltonSampler::new(settings.iterations, res, 0);
    let mut report = RenderReport {
        photons_per_iteration,
        initial_radius: settings.radius,
        ..Default::default()
    };
    let mut totals = PhotonStats::default();
    let n_lights = scene.lights.len();
    let mut photon_lights =
        photon_lights::PhotonLights::new(&scene.lights, settings.adaptive_lights);
    let mut covered = gather::CoveredCells::default();
    let n_iter = settings.iterations;
    for iter in 0..n_iter {
        // 4.1 camera pass, parallel over tiles.
        let t0 = Instant::now();
        let tiles_out: TileOutput;
        {
            let px = split_tiles(&mut pixels, &layout.tiles);
            let vp = split_tiles(&mut vps, &layout.tiles);
            let ctx_ref = &ctx;
            let out = layout
                .tiles
                .par_iter()
                .zip(scratch.par_iter_mut())
                .zip(px.into_par_iter().zip(vp.into_par_iter()))
                .enumerate()
                .map(|(ti, ((tile, sc), (p, v)))| {
                    let mut sampler = base_sampler.clone();
                    camera_pass::trace_tile(ctx_ref, iter, tile, ti as u32, &mut sampler, sc, p, v)
                })
                .reduce(TileOutput::default, TileOutput::merge);
            report.visible_points = out.visible_points;
            tiles_out = out;
        }
        let t1 = Instant::now();
        report.times.camera += t1 - t0;
        if iter == 0 && opts.auto_radius {
            let mut fp: Vec<f32> = vps
                .iter()
                .filter(|v| !v.beta.is_black() && v.footprint > 0.0 && v.footprint.is_finite())
                .map(|v| v.footprint)
                .collect();
            if !fp.is_empty() {
                let mid = fp.len() / 2;
                let (_, m, _) = fp.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
                let r0 = AUTO_RADIUS_PIXELS * *m;
                for p in pixels.iter_mut() {
                    p.stats.radius = r0;
                }
                report.initial_radius = r0;
            }
        }

        // 4.2 grid and 4.3 photon pass, with this iteration's choice of lights.
        ctx.light_distr = photon_lights.distribution().clone();
        let mut iteration_tally = photon_lights::LightTally::new(n_lights);
        let radii: Vec<f32> = pixels.iter().map(|p| p.stats.radius).collect();
        let points = |i: usize| {
            let v = &vps[i];
            if v.beta.is_black() {
                None
            } else {
                Some((v.p, radii[i]))
            }
        };
        let lobes: Vec<&[Lobe]> = scratch.iter().map(|s| s.lobes.as_slice()).collect();
        let (stats, t2) = match opts.deposit {
            DepositMode::Atomic => {
                ctx.grid.build(n_pixels, points);
                let t2 = Instant::now();
                report.times.grid += t2 - t1;
                if report.visible_points > 0 {
                    report.cells_per_visible_point =
                        ctx.grid.entry_count() as f64 / report.visible_points as f64;
                }
                let ctx_ref = &ctx;
                let vps_ref = &vps;
                let atomics_ref = &atomics;
                let lobes_ref = &lobes;
                let n_chunks = photons_per_iteration.div_ceil(PHOTON_CHUNK as u64);
                let stats = if ctx.grid.entry_count() == 0 {
                    PhotonStats::default()
                } else {
                    (0..n_chunks)
                        .into_par_iter()
                        .map(|c| {
                            let _flush = fpenv::FlushDenormals::new();
                            let mut s = PhotonStats::default();
                            let mut tally = photon_lights::LightTally::new(n_lights);
                            let lo = c * PHOTON_CHUNK as u64;
                            let hi = (lo + PHOTON_CHUNK as u64).min(photons_per_iteration);
                            for k in lo..hi {
                                photon_pass::trace_photon(
                                    ctx_ref,
                                    iter,
                                    k,
                                    &mut s,
                                    &mut tally,
                                    |p, wi, beta, s| {
                                        photon_pass::deposit_atomic(
                                            ctx_ref,
                                            p,
                                            wi,
                                            beta,
                                            vps_ref,
                                            lobes_ref,
                                            atomics_ref,
                                            s,
                                        )
                                    },
                                );
                            }
                            (s, tally)
                        })
                        .collect::<Vec<_>>()
                        .into_iter()
                        .fold(PhotonStats::default(), |acc, (s, t)| {
                            iteration_tally.add(&t);
                            acc.merge(s)
                        })
                };
                for (a, acc) in atomics.iter().zip(accum.iter_mut()) {
                    let m = a.m.load(Ordering::Relaxed);
                    if m > 0 {
                        *acc = (
                            Rgb::from_array([
                                f32::from_bits(a.phi[0].load(Ordering::Relaxed)),
                                f32::from_bits(a.phi[1].load(Ordering::Relaxed)),
                                f32::from_bits(a.phi[2].load(Ordering::Relaxed)),
                            ]),
                            m,
                        );
                        a.m.store(0, Ordering::Relaxed);
                        for c in &a.phi {
                            c.store(0, Ordering::Relaxed);
                        }
                    }
                }
                (stats, t2)
            }
            DepositMode::Gather => {
                // The camera pass measured the bounds, unless the radius changed since.
                let shape = if iter == 0 && opts.auto_radius {
                    grid::GridShape::new(n_pixels, &points)
                } else {
                    grid::GridShape::from_bounds(n_pixels, tiles_out.bounds, tiles_out.max_radius)
                };
                let t2 = Instant::now();
                report.times.grid += t2 - t1;
                let mut stats = PhotonStats::default();
                if let Some(shape) = shape {
                    if photon_lights.adapts() {
                        covered.build(&shape, &vps, &radii);
                    }
                    let ctx_ref = &ctx;
                    let mut batch_start = 0u64;
                    while batch_start < photons_per_iteration {
                        let batch_end = (batch_start + GATHER_BATCH).min(photons_per_iteration);
                        let n_chunks = (batch_end - batch_start).div_ceil(PHOTON_CHUNK as u64);
                        let covered_ref = &covered;
                        let traced: Vec<(
                            Vec<gather::PhotonHit>,
                            PhotonStats,
                            photon_lights::LightTally,
                        )> = (0..n_chunks)
                            .into_par_iter()
                            .map(|c| {
                                let _flush = fpenv::FlushDenormals::new();
                                let mut s = PhotonStats::default();
                                let mut tally = photon_lights::LightTally::new(n_lights);
                                let lo = batch_start + c * PHOTON_CHUNK as u64;
                                let hi = (lo + PHOTON_CHUNK as u64).min(batch_end);
                                let mut hits = Vec::with_capacity(PHOTON_CHUNK * 2);
                                for k in lo..hi {
                                    photon_pass::trace_photon(
                                        ctx_ref,
                                        iter,
                                        k,
                                        &mut s,
                                        &mut tally,
                                        |p, wi, beta, s| {
                                            let (cell, inside) = shape.to_grid(p);
                                            if inside {
                                                s.lookups += 1;
                                                hits.push(gather::PhotonHit { p, wi, beta, cell });
                                            }
                                            inside && covered_ref.contains(cell)
                                        },
                                    );
                                }
                                (hits, s, tally)
                            })
                            .collect();
                        let mut chunks = Vec::with_capacity(traced.len());
                        for (h, s, t) in traced {
                            stats = stats.merge(s);
                            iteration_tally.add(&t);
                            chunks.push(h);
                        }
                        bins.build(&shape, &chunks);
                        let g = gather::gather_all(&shape, &bins, &vps, &lobes, &radii, &mut accum);
                        stats.checks += g.checks;
                        stats.deposits += g.deposits;
                        if batch_start == 0 && report.visible_points > 0 {
                            // Every batch visits the same cells.
                            report.cells_per_visible_point =
                                g.cells as f64 / report.visible_points as f64;
                        }
                        batch_start = batch_end;
                    }
                }
                (stats, t2)
            }
        };
        totals = totals.merge(stats);
        photon_lights.update(&iteration_tally);
        report.photons_emitted += photons_per_iteration;
        let t3 = Instant::now();
        report.times.photons += t3 - t2;

        // 4.4 statistics update (a pixel whose photons summed to a non-finite value keeps
        // its statistics: the sample is dropped and counted).
        let dropped: u64 = pixels
            .par_iter_mut()
            .zip(vps.par_iter_mut())
            .zip(accum.par_iter_mut())
            .with_min_len(4096)
            .map(|((px, vp), acc)| {
                let (phi, m) = *acc;
                let mut bad = 0;
                if m > 0 {
                    let next = update::update(px.stats, phi, m, vp.beta);
                    if next.tau.is_finite() {
                        px.stats = next;
                    } else {
                        bad = 1;
                    }
                }
                *acc = (Rgb::BLACK, 0);
                vp.beta = Rgb::BLACK;
                vp.lobe_count = 0;
                bad
            })
            .sum();
        report.non_finite_samples += dropped + tiles_out.non_finite;
        let t4 = Instant::now();
        report.times.update += t4 - t3;
        report.iterations = iter + 1;

        let out_of_time = opts
            .time_limit
            .map(|l| start.elapsed() >= l)
            .unwrap_or(false);
        let interrupted = stop.map(|s| s.load(Ordering::Relaxed)).unwrap_or(false);
        let last = iter + 1 == n_iter || out_of_time || interrupted;
        if last && iter + 1 < n_iter {
            report.stopped_early = true;
        }
        // 4.5 image write.
        let due = settings.write_frequency > 0 && (iter + 1) % settings.write_frequency == 0;
        if due || last || opts.on_image.is_some() {
            let img: Vec<Rgb> = form_image(&layout, &pixels, iter + 1, photons_per_iteration)
                .into_iter()
                .map(|c| c * scene.film.scale)
                .collect();
            if let Some(hook) = &opts.on_image {
                (hook.0)(&IterationImage {
                    iteration: iter + 1,
                    width: bounds.width(),
                    height: bounds.height(),
                    pixels: &img,
                    elapsed: start.elapsed(),
                });
            }
            if due || last {
                for path in &opts.outputs {
                    crate::film::write_pixels(path, layout.bounds, &img, 1.0)
                        .map_err(|e| RenderError::Output(e.message))?;
                }
                if !opts.outputs.is_empty() {
                    report.writes += 1;
                }
            }
            if last {
                report.image = img;
                report.width = bounds.width();
                report.height = bounds.height();
            }
        }
        report.times.write += t4.elapsed();
        if let Some(p) = progress {
            p(iter + 1, n_iter, report.photons_emitted, start.elapsed());
        }
        if last {
            break;
        }
    }
    report.total = start.elapsed();
    report.lights = (0..n_lights)
        .map(|l| LightReport {
            shot: photon_lights.total.shot[l],
            reached: photon_lights.total.reached[l],
            probability: photon_lights.probabilities()[l],
        })
        .collect();
    if totals.lookups > 0 {
        report.checks_per_lookup = totals.checks as f64 / totals.lookups as f64;
        report.deposits_per_lookup = totals.deposits as f64 / totals.lookups as f64;
    }
    let mut radii: Vec<f32> = pixels.iter().map(|p| p.stats.radius).collect();
    radii.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    if !radii.is_empty() {
        report.radius = RadiusStats {
            min: radii[0],
            median: radii[radii.len() / 2],
            max: radii[radii.len() - 1],
        };
    }
    Ok(report)
}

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
