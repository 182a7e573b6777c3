//! The state of an SPPM render and its passes, one method per step of §4.
//!
//! [`Sppm::iterate`] runs one iteration: the camera pass (§4.1), the grid (§4.2), the photon
//! pass (§4.3) and the statistics update (§4.4). An iteration changes the persistent state
//! (the pixels' statistics and direct light, the photons' light choice) only in its last
//! step, so one that is abandoned half way (Ctrl-C, the time limit) leaves the state exactly
//! as the iterations before left it.

use super::camera_pass::{self, Tile, TileOutput, TileScratch};
use super::gather::{self, CoveredCells, PhotonBins};
use super::grid::{GridShape, VisiblePointGrid};
use super::photon_lights::{LightTally, PhotonLights};
use super::photon_pass::{self, PhotonStats};
use super::state::{self, Checkpoint, Pixels};
use super::update::{self, PixelStats};
use super::volume::{VolumePhoton, VolumePoint, VolumeState};
use super::{
    form_image, DepositMode, LightReport, PixelAtomics, PixelState, RadiusStats, RenderError,
    RenderOptions, RenderReport, SppmContext, TiledPixels, VisiblePoint, AUTO_RADIUS_PIXELS,
    GATHER_BATCH, PHOTON_CHUNK,
};
use crate::integrators::{fpenv, RadiusSchedule, SppmSettings};
use crate::memory;
use crate::sampling::samplers::HaltonSampler;
use crate::sampling::Distribution1D;
use crate::scene::Scene;
use crate::spectrum::Rgb;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// When to abandon the running iteration: the stop flag (Ctrl-C) or the time limit. It is
/// polled once per tile of the camera pass and per chunk of photons (a clock read and an
/// atomic load per 8192 photons: no measurable cost).
pub struct Abort<'a> {
    /// set by the signal handler
    pub stop: Option<&'a AtomicBool>,
    /// the end of the time limit
    pub deadline: Option<Instant>,
}

impl Abort<'_> {
    /// Whether to stop now.
    #[inline]
    pub fn now(&self) -> bool {
        self.stop.is_some_and(|s| s.load(Ordering::Relaxed))
            || self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// An SPPM render in progress.
pub struct Sppm<'a> {
    ctx: SppmContext<'a>,
    opts: &'a RenderOptions,
    layout: TiledPixels,
    /// persistent per-pixel state (tile order)
    pixels: Vec<PixelState>,
    /// this iteration's visible points
    vps: Vec<VisiblePoint>,
    /// photon sums of the atomic deposit mode
    atomics: Vec<PixelAtomics>,
    /// this iteration's (Φ, M) per pixel
    accum: Vec<(Rgb, u32)>,
    bins: PhotonBins,
    scratch: Vec<TileScratch>,
    base_sampler: HaltonSampler,
    photon_lights: PhotonLights,
    covered: CoveredCells,
    totals: PhotonStats,
    /// this iteration's radii, its photons' light tallies and the photon chunks' results:
    /// kept across iterations, so that an iteration allocates nothing once the first ones
    /// have sized them
    radii: Vec<f32>,
    tally: LightTally,
    chunks: Vec<PhotonChunk>,
    /// the global schedule's fixed-point sums of the iterations' estimates (tile order);
    /// empty under the per-pixel schedule
    sums: Vec<[i128; 3]>,
    /// the volume visible points and statistics (scenes with media only)
    vol: Option<VolumeState>,
    /// scene and settings, as checkpoints record them
    identity: state::Identity,
    /// what the render did so far (`iterations`: those of this shard completed)
    pub report: RenderReport,
    /// when the render started
    pub start: Instant,
}

/// One work chunk's photons: their hits inside the grid, volume events, statistics and
/// light tallies.
#[derive(Default)]
struct PhotonChunk {
    hits: Vec<gather::StagedHit>,
    events: Vec<VolumePhoton>,
    stats: PhotonStats,
    tally: LightTally,
}

impl PhotonChunk {
    /// Empty again, for `n_lights` lights (keeping the memory).
    fn reset(&mut self, n_lights: usize) {
        self.hits.clear();
        self.events.clear();
        self.stats = PhotonStats::default();
        if self.tally.shot.len() == n_lights {
            self.tally.reset();
        } else {
            self.tally = LightTally::new(n_lights);
        }
    }
}

/// `chunks[..n]`, there and emptied for `n_lights` lights.
fn fresh_chunks(chunks: &mut Vec<PhotonChunk>, n: usize, n_lights: usize) -> &mut [PhotonChunk] {
    if chunks.len() < n {
        chunks.resize_with(n, PhotonChunk::default);
    }
    for c in &mut chunks[..n] {
        c.reset(n_lights);
    }
    &mut chunks[..n]
}

/// Runs `f` on every tile (its index, the tile, its scratch, visible points and volume
/// points) in parallel, by halving the list of tiles: their pixels are consecutive runs of
/// `vps` (which starts at the first tile's first pixel), so the slices split without a
/// vector of them. `None` if some tile's run was abandoned.
#[allow(clippy::type_complexity)]
fn for_tiles<F>(
    tiles: &[Tile],
    first: usize,
    scratch: &mut [TileScratch],
    vps: &mut [VisiblePoint],
    vvp: &mut [VolumePoint],
    f: &F,
) -> Option<TileOutput>
where
    F: Fn(
            usize,
            &Tile,
            &mut TileScratch,
            &mut [VisiblePoint],
            &mut [VolumePoint],
        ) -> Option<TileOutput>
        + Sync,
{
    match tiles.len() {
        0 => Some(TileOutput::default()),
        1 => f(first, &tiles[0], &mut scratch[0], vps, vvp),
        n => {
            let m = n / 2;
            let split = tiles[m].start - tiles[0].start;
            let (v0, v1) = vps.split_at_mut(split);
            let (w0, w1) = if vvp.is_empty() {
                (
                    <&mut [VolumePoint]>::default(),
                    <&mut [VolumePoint]>::default(),
                )
            } else {
                vvp.split_at_mut(split)
            };
            let (s0, s1) = scratch.split_at_mut(m);
            let (a, b) = rayon::join(
                || for_tiles(&tiles[..m], first, s0, v0, w0, f),
                || for_tiles(&tiles[m..], first + m, s1, v1, w1, f),
            );
            Some(a?.merge(b?))
        }
    }
}

/// Bytes of state per pixel, for the memory check.
fn bytes_per_pixel(deposit: DepositMode, global: bool) -> usize {
    let base = std::mem::size_of::<PixelState>()
        + if global { 48 } else { 0 }
        + std::mem::size_of::<VisiblePoint>()
        + std::mem::size_of::<(Rgb, u32)>()
        // the radii, the image and the grid's entries
        + 4 + std::mem::size_of::<Rgb>() + 16;
    match deposit {
        DepositMode::Atomic => base + std::mem::size_of::<PixelAtomics>(),
        DepositMode::Gather => base,
    }
}

impl<'a> Sppm<'a> {
    /// The state before the first iteration; an error if the film's state cannot be
    /// allocated.
    pub fn new(
        scene: &'a Scene,
        settings: &'a SppmSettings,
        opts: &'a RenderOptions,
    ) -> Result<Sppm<'a>, RenderError> {
        let bounds = scene.film.pixel_bounds();
        let n = bounds.area();
        let what = format!(
            "SPPM's state for the film's {} x {} pixels (\"xresolution\", \"yresolution\", \"cropwindow\")",
            bounds.width(),
            bounds.height()
        );
        let global = settings.radius_schedule == RadiusSchedule::Global;
        if !global && opts.shard != state::Shard::default() {
            return Err(RenderError::Scene(
                "shards need the global radius schedule (--radius-schedule global): under the per-pixel schedule every iteration builds on the ones before".into(),
            ));
        }
        let media = scene.has_media();
        if media && (global || opts.checkpoint.is_some() || opts.resume.is_some()) {
            return Err(RenderError::Scene(
                "scenes with participating media render with the per-pixel radius schedule, without checkpoints or shards (not yet supported with media)".into(),
            ));
        }
        let vol_bytes = if media {
            VolumeState::BYTES_PER_PIXEL
        } else {
            0
        };
        memory::check(
            n as u128,
            (bytes_per_pixel(opts.deposit, global) + vol_bytes) as u128,
            &what,
        )
        .map_err(RenderError::Scene)?;
        let vol = if media {
            Some(
                VolumeState::new(n, settings.initial_volume_radius())
                    .map_err(RenderError::Scene)?,
            )
        } else {
            None
        };
        let fail = |e: String| RenderError::Scene(e);
        let stats = PixelStats {
            radius: settings.radius,
            n: 0.0,
            tau: Rgb::BLACK,
        };
        let pixels = memory::try_filled(
            n,
            PixelState {
                ld: Rgb::BLACK,
                stats,
            },
            &what,
        )
        .map_err(fail)?;
        let vps = memory::try_filled(n, VisiblePoint::default(), &what).map_err(fail)?;
        let atomics = match opts.deposit {
            DepositMode::Atomic => {
                memory::try_with(n, &what, |_| PixelAtomics::default()).map_err(fail)?
            }
            DepositMode::Gather => Vec::new(),
        };
        let accum = memory::try_filled(n, (Rgb::BLACK, 0), &what).map_err(fail)?;
        let sums = if global {
            memory::try_filled(n, [0i128; 3], &what).map_err(fail)?
        } else {
            Vec::new()
        };
        let layout = TiledPixels::new(bounds);
        let photons_per_iteration = if settings.photons_per_iteration > 0 {
            settings.photons_per_iteration as u64
        } else {
            n as u64
        };
        let res = [
            scene.film.resolution[0] as i32,
            scene.film.resolution[1] as i32,
        ];
        let base_sampler = HaltonSampler::new(settings.iterations, res, settings.seed);
        // The dimensions a surface camera path can reach (a few for the pixel, the lens and
        // the time; at most 8 per vertex), so that no iteration builds one (beyond 32
        // vertices the rest are built when first reached).
        base_sampler.prepare_dimensions(8 + 8 * (settings.max_depth as usize).min(32));
        Ok(Sppm {
            ctx: SppmContext {
                scene,
                settings,
                light_distr: Distribution1D::new(&[1.0]),
                direct_lights: settings.light_strategy.build(scene),
                photons_per_iteration,
                grid: VisiblePointGrid::default(),
                diff_scale: 1.0 / (settings.iterations.max(1) as f32).sqrt(),
            },
            opts,
            scratch: vec![TileScratch::default(); layout.tiles.len()],
            layout,
            pixels,
            vps,
            atomics,
            accum,
            bins: PhotonBins::default(),
            base_sampler,
            // Under the global schedule iterations are independent: no adaptation.
            photon_lights: PhotonLights::new(&scene.lights, settings.adaptive_lights && !global),
            sums,
            vol,
            identity: state::Identity {
                settings: state::settings_identity(settings, opts),
                ..opts.identity.clone()
            },
            covered: CoveredCells::default(),
            totals: PhotonStats::default(),
            radii: Vec::new(),
            tally: LightTally::new(scene.lights.len()),
            chunks: Vec::new(),
            report: RenderReport {
                photons_per_iteration,
                initial_radius: settings.radius,
                ..Default::default()
            },
            start: Instant::now(),
        })
    }

    fn global(&self) -> bool {
        !self.sums.is_empty()
    }

    /// Frees the buffers that photon passes reuse, once no more passes will run: the final
    /// image and its encoding then do not add to them (the memory peak stays that of the
    /// photon pass).
    pub fn release_photon_buffers(&mut self) {
        self.chunks = Vec::new();
        self.bins = PhotonBins::default();
        if let Some(vol) = self.vol.as_mut() {
            vol.release_table();
        }
    }

    /// Before the first iteration of the global schedule with `--radius auto`: the camera
    /// pass of iteration 0 measures the initial radius (every shard does, so all agree).
    /// False if abandoned.
    pub fn prepare(&mut self, abort: &Abort<'_>) -> bool {
        if self.global() && self.opts.auto_radius && self.opts.resume.is_none() {
            if self.camera_pass(0, abort).is_none() {
                return false;
            }
            self.choose_auto_radius();
        }
        true
    }

    /// Runs iteration `iter` (0-based); false if it was abandoned (then nothing changed).
    pub fn iterate(&mut self, iter: u32, abort: &Abort<'_>) -> bool {
        if self.global() {
            let r = state::global_radius(self.report.initial_radius, iter);
            for p in self.pixels.iter_mut() {
                p.stats.radius = r;
            }
        }
        let t0 = Instant::now();
        let Some(tiles) = self.camera_pass(iter, abort) else {
            return false;
        };
        let t1 = Instant::now();
        self.report.times.camera += t1 - t0;
        // The per-pixel schedule measures `--radius auto` at its first iteration.
        let measure = !self.global() && self.opts.auto_radius && self.report.iterations == 0;
        if measure {
            self.choose_auto_radius();
        }
        self.ctx
            .light_distr
            .copy_from(self.photon_lights.distribution());
        let mut radii = std::mem::take(&mut self.radii);
        radii.clear();
        radii.extend(self.pixels.iter().map(|p| p.stats.radius));
        let photons = match self.opts.deposit {
            DepositMode::Atomic => self.photon_pass_atomic(iter, &radii, t1, abort),
            DepositMode::Gather => {
                // The camera pass measured the bounds, unless the radius changed since.
                let shape = if measure {
                    let vps = &self.vps;
                    GridShape::new(vps.len(), &|i: usize| {
                        (!vps[i].beta.is_black()).then(|| (vps[i].p, radii[i]))
                    })
                } else {
                    GridShape::from_bounds(self.vps.len(), tiles.bounds, tiles.max_radius)
                };
                self.report.times.grid += t1.elapsed();
                self.photon_pass_gather(iter, shape, &radii, abort)
            }
        };
        self.radii = radii;
        let Some(stats) = photons else {
            return false;
        };
        let t3 = Instant::now();
        self.totals = self.totals.merge(stats);
        self.photon_lights.update(&self.tally);
        self.report.photons_emitted += self.ctx.photons_per_iteration;
        if self.global() {
            self.update_global(tiles);
        } else {
            self.update(tiles);
        }
        self.report.times.update += t3.elapsed();
        self.report.iterations += 1;
        true
    }

    /// §4.1, parallel over tiles; `None` if abandoned.
    fn camera_pass(&mut self, iter: u32, abort: &Abort<'_>) -> Option<TileOutput> {
        let tiles = &self.layout.tiles;
        // Without media every tile gets an empty slice of volume points (never touched).
        let vvp: &mut [VolumePoint] = match self.vol.as_mut() {
            Some(vol) => &mut vol.points,
            None => &mut [],
        };
        let pixels = &self.pixels;
        let ctx = &self.ctx;
        let base = &self.base_sampler;
        let trace = |ti: usize,
                     tile: &Tile,
                     sc: &mut TileScratch,
                     v: &mut [VisiblePoint],
                     vv: &mut [VolumePoint]| {
            if abort.now() {
                return None;
            }
            let mut sampler = base.clone();
            let p = &pixels[tile.start..tile.start + tile.w * tile.h];
            Some(camera_pass::trace_tile(
                ctx,
                iter,
                tile,
                ti as u32,
                &mut sampler,
                sc,
                p,
                v,
                vv,
            ))
        };
        let out = for_tiles(tiles, 0, &mut self.scratch, &mut self.vps, vvp, &trace)?;
        self.report.visible_points = out.visible_points;
        Some(out)
    }

    /// `--radius auto`: every pixel starts at [`AUTO_RADIUS_PIXELS`] times the median
    /// footprint of the first iteration's visible points.
    fn choose_auto_radius(&mut self) {
        let mut fp: Vec<f32> = self
            .vps
            .iter()
            .filter(|v| !v.beta.is_black() && v.footprint > 0.0 && v.footprint.is_finite())
            .map(|v| v.footprint)
            .collect();
        if fp.is_empty() {
            return;
        }
        let mid = fp.len() / 2;
        let (_, m, _) = fp.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        let r0 = AUTO_RADIUS_PIXELS * *m;
        for p in self.pixels.iter_mut() {
            p.stats.radius = r0;
        }
        if let Some(vol) = self.vol.as_mut() {
            if self.ctx.settings.volume_radius == 0.0 {
                let rv = crate::integrators::VOLUME_RADIUS_FACTOR * r0;
                vol.stats.iter_mut().for_each(|s| s.radius = rv);
            }
        }
        self.report.initial_radius = r0;
    }
}

impl<'a> Sppm<'a> {
    /// §4.2 and §4.3 as the reference design: a grid of visible points, atomic adds.
    fn photon_pass_atomic(
        &mut self,
        iter: u32,
        radii: &[f32],
        t1: Instant,
        abort: &Abort<'_>,
    ) -> Option<PhotonStats> {
        let vps = &self.vps;
        self.ctx.grid.build(vps.len(), |i: usize| {
            (!vps[i].beta.is_black()).then(|| (vps[i].p, radii[i]))
        });
        self.report.times.grid += t1.elapsed();
        if self.report.visible_points > 0 {
            self.report.cells_per_visible_point =
                self.ctx.grid.entry_count() as f64 / self.report.visible_points as f64;
        }
        let n_lights = self.ctx.scene.lights.len();
        let t2 = Instant::now();
        let (ctx, atomics, ppi) = (&self.ctx, &self.atomics, self.ctx.photons_per_iteration);
        let tiles = &self.scratch;
        let mut total = PhotonStats::default();
        self.tally.reset();
        let volume = self.vol.as_ref().is_some_and(|v| v.count() > 0);
        if ctx.grid.entry_count() > 0 || volume {
            let n = ppi.div_ceil(PHOTON_CHUNK as u64) as usize;
            let done = fresh_chunks(&mut self.chunks, n, n_lights)
                .par_iter_mut()
                .enumerate()
                .map(|(c, ch)| {
                    if abort.now() {
                        return false;
                    }
                    let _flush = fpenv::FlushDenormals::new();
                    let lo = (c * PHOTON_CHUNK) as u64;
                    let PhotonChunk {
                        events: vev,
                        stats,
                        tally,
                        ..
                    } = ch;
                    let mut bsdf = crate::bsdf::Bsdf::empty(crate::bsdf::TransportMode::Importance);
                    for k in lo..(lo + PHOTON_CHUNK as u64).min(ppi) {
                        photon_pass::trace_photon(
                            ctx,
                            iter,
                            k,
                            &mut bsdf,
                            stats,
                            tally,
                            |p, wi, b, s| {
                                photon_pass::deposit_atomic(ctx, p, wi, b, vps, tiles, atomics, s)
                            },
                            |e| {
                                if volume {
                                    vev.push(e)
                                }
                            },
                        );
                    }
                    true
                })
                .reduce(|| true, |a, b| a && b);
            if !done {
                self.clear_atomics();
                return None;
            }
            self.merge_chunks(n, &mut total);
        }
        for (a, acc) in self.atomics.iter().zip(self.accum.iter_mut()) {
            let m = a.m.load(Ordering::Relaxed);
            if m > 0 {
                let phi = |c: usize| f32::from_bits(a.phi[c].load(Ordering::Relaxed));
                *acc = (Rgb::from_array([phi(0), phi(1), phi(2)]), m);
            }
        }
        self.clear_atomics();
        self.report.times.photons += t2.elapsed();
        Some(total)
    }

    /// Adds the first `n` chunks' statistics and light tallies to the iteration's, in photon
    /// order, and gathers their volume photons (scenes with media).
    fn merge_chunks(&mut self, n: usize, total: &mut PhotonStats) {
        for ch in &self.chunks[..n] {
            *total = total.merge(ch.stats);
            self.tally.add(&ch.tally);
        }
        if let Some(vol) = self.vol.as_mut() {
            // The volume photons are gathered where the chunks hold them (one copy of the
            // largest buffer with media, and no allocation).
            let chunks = &self.chunks;
            let (checks, deposits) = vol.gather(n, |c| chunks[c].events.as_slice());
            total.checks += checks;
            total.deposits += deposits;
        }
    }

    fn clear_atomics(&self) {
        for a in &self.atomics {
            a.m.store(0, Ordering::Relaxed);
            for c in &a.phi {
                c.store(0, Ordering::Relaxed);
            }
        }
    }

    /// §4.2 and §4.3 by gathering: photon hits are recorded in batches, binned by cell,
    /// and every visible point gathers the hits of its cells (no atomics).
    fn photon_pass_gather(
        &mut self,
        iter: u32,
        shape: Option<GridShape>,
        radii: &[f32],
        abort: &Abort<'_>,
    ) -> Option<PhotonStats> {
        let t2 = Instant::now();
        let mut total = PhotonStats::default();
        self.tally.reset();
        let volume = self.vol.as_ref().is_some_and(|v| v.count() > 0);
        // Without surface visible points the surface hits go nowhere (an empty grid).
        let Some(shape) = shape.or_else(|| volume.then(GridShape::empty)) else {
            return Some(total);
        };
        if self.photon_lights.adapts() {
            self.covered.build(&shape, &self.vps, radii);
        }
        let ppi = self.ctx.photons_per_iteration;
        let mut batch_start = 0u64;
        while batch_start < ppi {
            let batch_end = (batch_start + GATHER_BATCH).min(ppi);
            let Some(n) = self.trace_batch(iter, &shape, (batch_start, batch_end), volume, abort)
            else {
                self.accum.fill((Rgb::BLACK, 0));
                return None;
            };
            self.merge_chunks(n, &mut total);
            let hits = self.chunks[..n].iter().map(|c| c.hits.as_slice());
            let gshape =
                self.bins
                    .build_best(&shape, gather::GATHER_COARSENING, &self.vps, radii, hits);
            let g = gather::gather_all(
                &gshape,
                &self.bins,
                &self.vps,
                &self.scratch,
                radii,
                &mut self.accum,
            );
            total.checks += g.checks;
            total.deposits += g.deposits;
            if batch_start == 0 && self.report.visible_points > 0 {
                // Every batch visits the same cells.
                self.report.cells_per_visible_point =
                    g.cells as f64 / self.report.visible_points as f64;
            }
            batch_start = batch_end;
        }
        self.report.times.photons += t2.elapsed();
        Some(total)
    }

    /// Photons `lo..hi` of `iter`, traced in parallel chunks into `self.chunks`: their hits
    /// inside the grid, and their volume events when `volume`. Returns how many chunks there
    /// are, `None` if abandoned.
    fn trace_batch(
        &mut self,
        iter: u32,
        shape: &GridShape,
        (lo, hi): (u64, u64),
        volume: bool,
        abort: &Abort<'_>,
    ) -> Option<usize> {
        let (ctx, covered) = (&self.ctx, &self.covered);
        let n_lights = ctx.scene.lights.len();
        let n = (hi - lo).div_ceil(PHOTON_CHUNK as u64) as usize;
        let done = fresh_chunks(&mut self.chunks, n, n_lights)
            .par_iter_mut()
            .enumerate()
            .map(|(c, ch)| {
                if abort.now() {
                    return false;
                }
                let _flush = fpenv::FlushDenormals::new();
                let start = lo + (c * PHOTON_CHUNK) as u64;
                let PhotonChunk {
                    hits,
                    events: vev,
                    stats,
                    tally,
                } = ch;
                let mut bsdf = crate::bsdf::Bsdf::empty(crate::bsdf::TransportMode::Importance);
                for k in start..(start + PHOTON_CHUNK as u64).min(hi) {
                    photon_pass::trace_photon(
                        ctx,
                        iter,
                        k,
                        &mut bsdf,
                        stats,
                        tally,
                        |p, wi, beta, s| {
                            let (cell, inside) = shape.to_grid(p);
                            if inside {
                                s.lookups += 1;
                                hits.push(gather::StagedHit { p, wi, beta });
                            }
                            inside && covered.contains(cell)
                        },
                        |e| {
                            if volume {
                                vev.push(e)
                            }
                        },
                    );
                }
                true
            })
            .reduce(|| true, |a, b| a && b);
        done.then_some(n)
    }

    /// §4.4: the radius and flux update, and this iteration's direct light added to the
    /// pixels (a pixel whose photons summed to a non-finite value keeps its statistics: the
    /// sample is dropped and counted).
    fn update(&mut self, tiles: TileOutput) {
        let dropped: u64 = self
            .pixels
            .par_iter_mut()
            .zip(self.vps.par_iter_mut())
            .zip(self.accum.par_iter_mut())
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
                px.ld += vp.ld;
                *acc = (Rgb::BLACK, 0);
                vp.beta = Rgb::BLACK;
                vp.lobe_count = 0;
                bad
            })
            .sum();
        let vol_dropped = self.vol.as_mut().map_or(0, |v| v.update());
        self.report.non_finite_samples += dropped + vol_dropped + tiles.non_finite;
    }

    /// The global schedule's update: this iteration's estimate at each pixel, direct light
    /// plus β Φ / (π r² N), added to the pixel's fixed-point sum.
    fn update_global(&mut self, tiles: TileOutput) {
        let np = self.ctx.photons_per_iteration as f64;
        let dropped: u64 = self
            .sums
            .par_iter_mut()
            .zip(self.pixels.par_iter())
            .zip(self.vps.par_iter_mut())
            .zip(self.accum.par_iter_mut())
            .with_min_len(4096)
            .map(|(((sum, px), vp), acc)| {
                let (phi, m) = *acc;
                let r = px.stats.radius as f64;
                let area = std::f64::consts::PI * r * r * np;
                let photons = if m > 0 {
                    (vp.beta * phi) * (1.0 / area) as f32
                } else {
                    Rgb::BLACK
                };
                let mut bad = 0;
                let est = vp.ld + photons;
                if est.is_finite() {
                    for (c, v) in est.to_array().into_iter().enumerate() {
                        let (s, clamped) = state::add_fixed(sum[c], state::to_fixed(v));
                        sum[c] = s;
                        bad |= clamped as u64;
                    }
                } else {
                    bad = 1;
                }
                *acc = (Rgb::BLACK, 0);
                vp.beta = Rgb::BLACK;
                vp.lobe_count = 0;
                bad
            })
            .sum();
        self.report.non_finite_samples += dropped + tiles.non_finite;
    }

    /// The image of the iterations done, row-major over the crop window, film scale applied.
    pub fn image(&self) -> Vec<Rgb> {
        let scale = self.ctx.scene.film.scale;
        if self.global() {
            let n = self.report.iterations as u64;
            let px: Vec<Rgb> = self
                .sums
                .par_iter()
                .with_min_len(4096)
                .map(|s| state::global_pixel(s, n, scale))
                .collect();
            return self.layout.to_row_major(&px);
        }
        let surface = form_image(
            &self.layout,
            &self.pixels,
            self.report.iterations,
            self.ctx.photons_per_iteration,
        );
        let Some(vol) = &self.vol else {
            return surface.into_iter().map(|c| c * scale).collect();
        };
        let photons = self.report.iterations.max(1) as f64 * self.ctx.photons_per_iteration as f64;
        let v: Vec<Rgb> = vol
            .stats
            .par_iter()
            .with_min_len(4096)
            .map(|s| super::volume::estimate_volume(s, photons))
            .collect();
        let v = self.layout.to_row_major(&v);
        surface
            .into_iter()
            .zip(v)
            .map(|(a, b)| (a + b) * scale)
            .collect()
    }

    /// Writes `img` to every output.
    pub fn write(&mut self, img: &[Rgb]) -> Result<(), RenderError> {
        for path in &self.opts.outputs {
            crate::film::write_pixels(path, self.layout.bounds, img, 1.0)
                .map_err(|e| RenderError::Output(e.message))?;
        }
        if !self.opts.outputs.is_empty() {
            self.report.writes += 1;
        }
        Ok(())
    }

    /// The state as a checkpoint.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            meta: self.meta(),
            pixels: if self.global() {
                Pixels::Global(self.layout.to_row_major(&self.sums))
            } else {
                Pixels::PerPixel(self.layout.to_row_major(&self.pixels))
            },
        }
    }

    /// The checkpoint's scalars.
    fn meta(&self) -> state::Meta {
        let b = self.layout.bounds;
        let t = &self.photon_lights.total;
        let settings = self.ctx.settings;
        state::Meta {
            format: state::FORMAT.into(),
            version: state::VERSION,
            identity: self.identity.clone(),
            schedule: if self.global() { "global" } else { "perpixel" }.into(),
            iterations: settings.iterations,
            shard: self.opts.shard,
            done: self.report.iterations,
            photons_per_iteration: self.ctx.photons_per_iteration,
            initial_radius: self.report.initial_radius,
            film_scale: self.ctx.scene.film.scale,
            bounds: [b.x0, b.x1, b.y0, b.y1],
            photons_emitted: self.report.photons_emitted,
            non_finite_samples: self.report.non_finite_samples,
            light_shot: t.shot.clone(),
            light_reached: t.reached.clone(),
            light_emitted: t.emitted.clone(),
            light_useful: t.useful.clone(),
        }
    }

    /// Continues from `ck`, which must be of this scene, these settings and this shard.
    pub fn restore(&mut self, ck: &Checkpoint) -> Result<(), String> {
        let m = &ck.meta;
        let b = self.layout.bounds;
        let mine = self.meta();
        if m.identity.scene_hash != mine.identity.scene_hash {
            return Err(format!(
                "the checkpoint was made from other scene files (content hash {}, these are {})",
                m.identity.scene_hash, mine.identity.scene_hash
            ));
        }
        if m.identity.settings != mine.identity.settings {
            return Err(format!(
                "the checkpoint was made with other settings:\n  checkpoint: {}\n  now:        {}",
                m.identity.settings, mine.identity.settings
            ));
        }
        if m.schedule != mine.schedule || m.shard != mine.shard {
            return Err(format!(
                "the checkpoint is of the {} schedule, shard {}/{}; this render is {}, shard {}/{}",
                m.schedule,
                m.shard.index,
                m.shard.count,
                mine.schedule,
                mine.shard.index,
                mine.shard.count
            ));
        }
        if self.global() && m.iterations != mine.iterations {
            return Err(format!(
                "the checkpoint's global schedule has {} iterations, this render {}: they must agree",
                m.iterations, mine.iterations
            ));
        }
        if m.bounds != [b.x0, b.x1, b.y0, b.y1]
            || m.photons_per_iteration != mine.photons_per_iteration
        {
            return Err(
                "the checkpoint's film, crop window or photon count differ from this render's"
                    .into(),
            );
        }
        let n_lights = self.ctx.scene.lights.len();
        if [
            m.light_shot.len(),
            m.light_reached.len(),
            m.light_emitted.len(),
            m.light_useful.len(),
        ]
        .iter()
        .any(|l| *l != n_lights)
        {
            return Err("the checkpoint's lights differ from the scene's".into());
        }
        match &ck.pixels {
            Pixels::PerPixel(px) if !self.global() => self.pixels = self.layout.from_row_major(px),
            Pixels::Global(s) if self.global() => self.sums = self.layout.from_row_major(s),
            _ => return Err("the checkpoint's pixel state is of the other schedule".into()),
        }
        self.report.iterations = m.done;
        self.report.photons_emitted = m.photons_emitted;
        self.report.non_finite_samples = m.non_finite_samples;
        self.report.initial_radius = m.initial_radius;
        self.photon_lights.restore(LightTally {
            shot: m.light_shot.clone(),
            reached: m.light_reached.clone(),
            emitted: m.light_emitted.clone(),
            useful: m.light_useful.clone(),
        });
        Ok(())
    }

    /// The report, with the per-light and radius statistics and `image` as the final image.
    pub fn finish(mut self, image: Vec<Rgb>) -> RenderReport {
        let r = &mut self.report;
        r.total = self.start.elapsed();
        let probabilities = self.photon_lights.probabilities();
        r.lights = (0..self.ctx.scene.lights.len())
            .map(|l| LightReport {
                shot: self.photon_lights.total.shot[l],
                reached: self.photon_lights.total.reached[l],
                probability: probabilities[l],
            })
            .collect();
        if self.totals.lookups > 0 {
            r.checks_per_lookup = self.totals.checks as f64 / self.totals.lookups as f64;
            r.deposits_per_lookup = self.totals.deposits as f64 / self.totals.lookups as f64;
        }
        let mut radii: Vec<f32> = self.pixels.iter().map(|p| p.stats.radius).collect();
        radii.sort_by(|a, b| a.total_cmp(b));
        if !radii.is_empty() {
            r.radius = RadiusStats {
                min: radii[0],
                median: radii[radii.len() / 2],
                max: radii[radii.len() - 1],
            };
        }
        if !image.is_empty() {
            r.width = self.layout.bounds.width();
            r.height = self.layout.bounds.height();
        }
        r.image = image;
        self.report
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::alloc_count;
    use crate::integrators::IntegratorSettings;

    /// The demo scene at 48 × 48 pixels.
    fn demo_scene() -> crate::scene::Scene {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.pbrt");
        crate::scene::load_file_at_resolution(&path, [48, 48]).unwrap()
    }

    /// A box lit from the ceiling with a sphere of fog in it (24 × 24 pixels).
    fn fog_scene() -> crate::scene::Scene {
        let text = r#"MakeNamedMedium "fog" "string type" "homogeneous"
  "rgb sigma_a" [0.1 0.1 0.1] "rgb sigma_s" [1.5 1.5 1.5] "float g" 0.3
LookAt 0 1 3.6  0 1 0  0 1 0
Camera "perspective" "float fov" [40]
Film "image" "integer xresolution" [24] "integer yresolution" [24]
Integrator "sppm" "float radius" 0.1
WorldBegin
Material "matte" "rgb Kd" [0.6 0.6 0.6]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3  4 5 6 4 6 7  8 9 10 8 10 11]
  "point P" [-1 0 -1  1 0 -1  1 0 1  -1 0 1   -1 2 -1  -1 2 1  1 2 1  1 2 -1
             -1 0 -1  -1 2 -1  1 2 -1  1 0 -1]
AttributeBegin
AreaLightSource "diffuse" "rgb L" [4 4 4]
Translate 0 1.98 0
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-0.5 0 -0.5  0.5 0 -0.5  0.5 0 0.5  -0.5 0 0.5]
AttributeEnd
AttributeBegin
Material ""
MediumInterface "fog" ""
Translate 0 1 0
Shape "sphere" "float radius" 0.8
AttributeEnd
WorldEnd
"#;
        crate::scene::load_str(text, "fog.pbrt", std::path::Path::new(".")).unwrap()
    }

    /// Heap allocations made by `iters` iterations after `warm` warm-up iterations of
    /// `scene`, on a pool of two threads of which every allocation is counted; and whether
    /// volume photons reached a volume visible point.
    fn allocations_per_iteration(
        scene: &crate::scene::Scene,
        deposit: DepositMode,
        global: bool,
    ) -> (f64, bool) {
        let IntegratorSettings::Sppm(mut settings) = scene.integrator.clone() else {
            panic!("an SPPM scene");
        };
        settings.iterations = 24;
        settings.photons_per_iteration = 4000;
        if global {
            settings.radius_schedule = RadiusSchedule::Global;
        }
        let opts = RenderOptions {
            deposit,
            quiet: true,
            ..Default::default()
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .start_handler(|_| alloc_count::count_this_thread(true))
            .build()
            .unwrap();
        // The warm-up lets the buffers reach their size: they grow by doubling, and the
        // photon counts of a chunk vary between iterations (with media, four warm-up
        // iterations left one growth in the six after them).
        let (warm, iters) = (8, 12);
        pool.install(|| {
            let mut sppm = Sppm::new(scene, &settings, &opts).unwrap();
            let abort = Abort {
                stop: None,
                deadline: None,
            };
            assert!(sppm.prepare(&abort));
            for i in 0..warm {
                assert!(sppm.iterate(i, &abort));
            }
            let before = alloc_count::allocations();
            for i in warm..warm + iters {
                assert!(sppm.iterate(i, &abort));
            }
            let n = (alloc_count::allocations() - before) as f64 / f64::from(iters);
            let volume = sppm
                .vol
                .as_ref()
                .is_some_and(|v| v.stats.iter().any(|s| s.n > 0.0));
            (n, volume)
        })
    }

    #[test]
    fn iterations_allocate_nothing() {
        let demo = demo_scene();
        let fog = fog_scene();
        for (scene, name, deposit, global) in [
            (&demo, "demo", DepositMode::Gather, false),
            (&demo, "demo", DepositMode::Atomic, false),
            (&demo, "demo", DepositMode::Gather, true),
            (&fog, "fog", DepositMode::Gather, false),
            (&fog, "fog", DepositMode::Atomic, false),
        ] {
            let (n, volume) = allocations_per_iteration(scene, deposit, global);
            assert_eq!(volume, name == "fog", "{name} {deposit:?}: volume photons");
            assert_eq!(
                n, 0.0,
                "{name} {deposit:?} (global schedule: {global}): {n} allocations per iteration"
            );
        }
    }
}
