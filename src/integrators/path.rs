//! pbrt-v3's `path` integrator: unidirectional path tracing with next-event estimation
//! (one light sample per vertex, MIS against BSDF sampling), emission counted only at the
//! camera vertex and after specular bounces (MIS covers the rest), and Russian roulette.
//!
//! | scene syntax | parameters (defaults) |
//! |---|---|
//! | `Integrator "path"` | `maxdepth` (5), `rrthreshold` (1), `lightsamplestrategy` (`spatial`: the light BVH of [`crate::lights::sampler`]; `uniform`, `power`), `directstrategy` (`mis`; `light` or `bsdf` alone, for testing) |
//!
//! The film uses filter importance sampling: each camera sample's film offset is drawn from
//! the pixel filter and weighted by f/pdf, and a pixel is Σ w L / Σ w — the same limit as
//! pbrt-v3's splatting, with no writes to neighbouring pixels (so tiles are independent and
//! the image does not depend on the thread count).

use super::direct::{bsdf_at, found_emission, light_sample_mis, DirectStrategy, PrevVertex};
use crate::bsdf::{Bsdf, TransportMode, SPECULAR, TRANSMISSION};
use crate::filters::FilterSampler;
use crate::geometry::{vec2, Vec3};
use crate::integrators::sppm::{RenderError, RenderOptions, RenderReport, TiledPixels};
use crate::lights::sampler::LightSampler;
use crate::sampling::samplers::{SampleSource, Sampler, WithSampler};
use crate::scene::Scene;
use crate::spectrum::Rgb;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How direct lighting chooses a light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightStrategy {
    /// every light equally likely
    Uniform,
    /// proportional to power
    Power,
    /// by the light BVH, which knows where the shading point is (pbrt-v3's `spatial`)
    Bvh,
}

impl LightStrategy {
    /// The light sampler for a scene.
    pub fn build(self, scene: &Scene) -> LightSampler {
        match self {
            LightStrategy::Uniform => LightSampler::uniform(&scene.lights),
            LightStrategy::Power => LightSampler::power(&scene.lights),
            LightStrategy::Bvh => LightSampler::bvh(&scene.lights, &scene.geometry),
        }
    }
}

/// Settings of the path tracer.
#[derive(Clone, Debug, PartialEq)]
pub struct PathSettings {
    /// `maxdepth` (5)
    pub max_depth: u32,
    /// `rrthreshold` (1)
    pub rr_threshold: f32,
    /// `lightsamplestrategy`
    pub light_strategy: LightStrategy,
    /// `directstrategy` (a Caustica extension: `mis`, `light`, `bsdf`)
    pub direct: DirectStrategy,
    /// `Integrator "volpath"`: track participating media ([`super::volpath`])
    pub volumetric: bool,
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            max_depth: 5,
            rr_threshold: 1.0,
            light_strategy: LightStrategy::Bvh,
            direct: DirectStrategy::Mis,
            volumetric: false,
        }
    }
}

/// Radiance along one camera path: pbrt-v3's PathIntegrator, with the BSDF half of direct
/// lighting taken from the path's own continuation (emission found by a non-specular bounce
/// is weighted against light sampling there) instead of a separate ray.
pub fn li(
    scene: &Scene,
    settings: &PathSettings,
    lights: &LightSampler,
    ray: crate::geometry::Ray,
    sampler: &mut Sampler,
    primary: Option<(&crate::camera::CameraRay, f32)>,
) -> Rgb {
    let mut bsdf = Bsdf::empty(TransportMode::Radiance);
    li_in(scene, settings, lights, ray, sampler, primary, &mut bsdf)
}

/// [`li`] building each vertex's BSDF in `bsdf` (a radiance-mode scratch that a tile's paths
/// share: every vertex overwrites it before reading it, and making an empty one is a
/// memory copy of the whole BSDF per path).
fn li_in<S: SampleSource>(
    scene: &Scene,
    settings: &PathSettings,
    lights: &LightSampler,
    mut ray: crate::geometry::Ray,
    sampler: &mut S,
    primary: Option<(&crate::camera::CameraRay, f32)>,
    bsdf: &mut Bsdf,
) -> Rgb {
    let mut l = Rgb::BLACK;
    let mut beta = Rgb::WHITE;
    // The last scattering vertex, meaningful while `after_scattering` (not an `Option`:
    // building one had the vertex assembled in a temporary and copied in wider pieces than
    // it was written, a store-forwarding stall per bounce, 5 % of this function's samples
    // on the Cornell box).
    let mut prev = PrevVertex {
        p: Vec3::ZERO,
        n: Vec3::ZERO,
        pdf: 0.0,
    };
    let mut after_scattering = false;
    let mut eta_scale = 1.0f32;
    let mut bounces = 0u32;
    let mut crossings = 0u32;
    loop {
        let hit = scene.intersect(&ray);
        l += beta
            * found_emission(
                scene,
                lights,
                settings.direct,
                &ray,
                hit.as_ref(),
                after_scattering.then_some(&prev),
            );
        let Some(si) = hit.as_ref() else { break };
        if bounces >= settings.max_depth {
            break;
        }
        let diffs = match primary {
            Some((c, scale)) if bounces == 0 && crossings == 0 => {
                crate::materials::TexDiffs::at(si, c, scale)
            }
            _ => None,
        };
        if !bsdf_at(scene, si, TransportMode::Radiance, diffs.as_ref(), bsdf) {
            crossings += 1;
            if crossings > crate::integrators::sppm::camera_pass::MAX_INTERFACE_CROSSINGS {
                break;
            }
            ray = si.spawn_ray(ray.d);
            continue;
        }
        let wo = si.wo;
        // The light sample's three dimensions are computed only where it is taken (they
        // are consumed either way, so later dimensions do not move).
        if settings.direct != DirectStrategy::Bsdf
            && bsdf.has_component(crate::bsdf::ALL & !SPECULAR)
            && !scene.lights.is_empty()
        {
            let u_choice = sampler.get_1d();
            let u_light = sampler.get_2d();
            let ld = light_sample_mis(
                scene,
                lights,
                si,
                &bsdf.view(),
                u_choice,
                u_light,
                settings.direct,
            );
            l += beta * ld;
        } else {
            sampler.skip(3);
        }
        let Some(bs) = bsdf.sample_f(wo, sampler.get_2d()) else {
            break;
        };
        if bs.f.is_black() || bs.pdf == 0.0 {
            break;
        }
        beta = beta * bs.f * (bs.wi.abs_dot(bsdf.geo.frame.z) / bs.pdf);
        // Field by field, straight into `prev` (a whole struct went through a temporary).
        prev.p = si.p;
        prev.n = bsdf.geo.frame.z;
        prev.pdf = bs.pdf;
        after_scattering = !bs.is_specular();
        if bs.flags & SPECULAR != 0 && bs.flags & TRANSMISSION != 0 {
            let eta = bsdf.eta;
            eta_scale *= if wo.dot(si.n) > 0.0 {
                eta * eta
            } else {
                1.0 / (eta * eta)
            };
        }
        ray = si.spawn_ray(bs.wi);
        let all = &scene.materials;
        let subsurface = (bs.flags & TRANSMISSION != 0)
            .then(|| all[si.material as usize].bssrdf_source(all))
            .flatten();
        if let Some(m) = subsurface {
            // Light refracted into a translucent object leaves it elsewhere.
            let ctx = crate::materials::tex_ctx(si, diffs.as_ref());
            let Some(exit) = leave_object(scene, settings, lights, si, m, &ctx, bsdf, sampler)
            else {
                break;
            };
            l += beta * exit.direct;
            beta *= exit.beta;
            prev = exit.prev;
            after_scattering = true;
            ray = exit.ray;
        }
        let rr_beta = beta * eta_scale;
        if rr_beta.max_component() < settings.rr_threshold && bounces > 3 {
            let q = (1.0 - rr_beta.max_component()).max(0.05);
            if sampler.get_1d() < q {
                break;
            }
            beta /= 1.0 - q;
        }
        if !beta.is_finite() {
            break;
        }
        bounces += 1;
    }
    l
}

/// What [`leave_object`] found, relative to the path's throughput β at the entry point: the
/// factor that takes β to the ray leaving the exit point, the direct light at the exit (to
/// be multiplied by β), where the path now is, and its next ray.
struct Leaving {
    beta: Rgb,
    direct: Rgb,
    prev: PrevVertex,
    ray: crate::geometry::Ray,
}

/// pbrt-v3's subsurface step: from the entry point `si` (whose BSDF sample refracted into the
/// object), sample the exit point, light it directly, and sample the direction the light
/// leaves in. `m` is the material whose BSSRDF the hit has (`Material::bssrdf_source`). None
/// ends the path (no exit found).
#[allow(clippy::too_many_arguments)]
fn leave_object<S: SampleSource>(
    scene: &Scene,
    settings: &PathSettings,
    lights: &LightSampler,
    si: &crate::shapes::SurfaceInteraction,
    m: &crate::materials::Material,
    ctx: &crate::textures::TexCtx,
    bsdf: &Bsdf,
    sampler: &mut S,
) -> Option<Leaving> {
    let b = m.bssrdf(si, ctx, &scene.textures)?;
    let (u1, u2) = (sampler.get_1d(), sampler.get_2d());
    let exit = super::subsurface::sample_exit(
        scene,
        &b,
        si,
        &bsdf.geo.frame,
        si.material,
        u1,
        u2,
        TransportMode::Radiance,
    )?;
    let (u_choice, u_light) = (sampler.get_1d(), sampler.get_2d());
    let direct = if settings.direct != DirectStrategy::Bsdf && !scene.lights.is_empty() {
        exit.weight
            * light_sample_mis(
                scene,
                lights,
                &exit.si,
                &exit.bsdf.view(),
                u_choice,
                u_light,
                settings.direct,
            )
    } else {
        Rgb::BLACK
    };
    let bs = exit.bsdf.sample_f(exit.si.wo, sampler.get_2d())?;
    if bs.f.is_black() || !(bs.pdf > 0.0) {
        return None;
    }
    Some(Leaving {
        beta: exit.weight * bs.f * (bs.wi.abs_dot(exit.bsdf.geo.frame.z) / bs.pdf),
        direct,
        prev: PrevVertex {
            p: exit.si.p,
            n: exit.bsdf.geo.frame.z,
            pdf: bs.pdf,
        },
        ray: exit.si.spawn_ray(bs.wi),
    })
}

/// A pixel's weighted samples so far.
#[derive(Clone, Copy, Debug, Default)]
struct PixelSum {
    /// Σ w L
    sum: Rgb,
    /// Σ w (in `f32`, as pbrt-v3's film keeps it: 16 bytes a pixel, and the sum of `f32`
    /// values `sum` holds has no more precision than this)
    w: f32,
}

impl PixelSum {
    fn value(&self) -> Rgb {
        if self.w != 0.0 {
            self.sum / self.w
        } else {
            Rgb::BLACK
        }
    }
}

/// What tracing a pixel's samples needs.
struct TileTracer<'a> {
    scene: &'a Scene,
    settings: &'a PathSettings,
    lights: &'a LightSampler,
    sampler: &'a Sampler,
    filter: &'a FilterSampler,
    diff_scale: f32,
    max_lum: f32,
    non_finite: &'a std::sync::atomic::AtomicU64,
}

impl TileTracer<'_> {
    /// Adds samples `range` of pixel (px, py) to `acc`, in sample order.
    fn samples<S: SampleSource>(
        &self,
        s: &mut S,
        bsdf: &mut Bsdf,
        px: usize,
        py: usize,
        range: std::ops::Range<u32>,
        acc: &mut PixelSum,
    ) {
        let scene = self.scene;
        for i in range {
            s.start_pixel_sample([px as i32, py as i32], i);
            let u = s.get_pixel_2d();
            let (offset, w) = self.filter.sample(u);
            // The time sample (pbrt-v3's order: film, time, lens) only when something
            // moves, so that static images keep their samples.
            let time = scene.has_motion.then(|| scene.camera.time(s.get_1d()));
            let lens = if scene.camera.lens_radius > 0.0 {
                s.get_2d()
            } else {
                [0.5, 0.5]
            };
            let p_film = vec2(px as f32 + 0.5 + offset[0], py as f32 + 0.5 + offset[1]);
            let mut l = if self.settings.volumetric {
                let mut ray = scene.camera.generate_ray_main(p_film, lens);
                if let Some(t) = time {
                    ray = scene.camera.retime(ray, t);
                }
                super::volpath::li(scene, self.settings, self.lights, ray, s, bsdf)
            } else if scene.needs_differentials {
                let mut cr = scene.camera.generate_ray(p_film, lens);
                if let Some(t) = time {
                    cr = scene.camera.retime_all(cr, t);
                }
                let diffs = Some((&cr, self.diff_scale));
                li_in(scene, self.settings, self.lights, cr.ray, s, diffs, bsdf)
            } else {
                let mut ray = scene.camera.generate_ray_main(p_film, lens);
                if let Some(t) = time {
                    ray = scene.camera.retime(ray, t);
                }
                li_in(scene, self.settings, self.lights, ray, s, None, bsdf)
            };
            // The last guard: a non-finite sample is dropped and counted.
            if !l.is_finite() {
                self.non_finite.fetch_add(1, Ordering::Relaxed);
                continue;
            }
            let y = l.luminance();
            if y > self.max_lum {
                l *= self.max_lum / y;
            }
            acc.sum += l * w;
            acc.w += w;
        }
    }
}

/// One pass: samples `range` of every pixel, added to a copy of `sums` in `next`, in
/// parallel over tiles. False (and `next` partly written) if `abort` said stop.
fn render_pass(
    t: &TileTracer<'_>,
    layout: &TiledPixels,
    sums: &[PixelSum],
    next: &mut [PixelSum],
    range: std::ops::Range<u32>,
    abort: &(dyn Fn() -> bool + Sync),
) -> bool {
    let stopped = AtomicBool::new(false);
    let mut rest: &mut [PixelSum] = next;
    let mut chunks = Vec::with_capacity(layout.tiles.len());
    for tile in &layout.tiles {
        let (a, b) = rest.split_at_mut(tile.w * tile.h);
        chunks.push((tile, a));
        rest = b;
    }
    chunks.into_par_iter().for_each(|(tile, out)| {
        if stopped.load(Ordering::Relaxed) || abort() {
            stopped.store(true, Ordering::Relaxed);
            return;
        }
        let _flush = crate::integrators::fpenv::FlushDenormals::new();
        out.copy_from_slice(&sums[tile.start..tile.start + tile.w * tile.h]);
        t.sampler.clone().with_concrete(TileWork {
            tracer: t,
            tile,
            out,
            range: range.clone(),
        });
    });
    !stopped.load(Ordering::Relaxed)
}

/// One tile's samples `range`, added to its pixels' sums `out` (tile order).
struct TileWork<'a, 't> {
    tracer: &'a TileTracer<'t>,
    tile: &'a crate::integrators::sppm::camera_pass::Tile,
    out: &'a mut [PixelSum],
    range: std::ops::Range<u32>,
}

impl WithSampler for TileWork<'_, '_> {
    type Output = ();

    fn run<S: SampleSource>(self, s: &mut S) {
        let tile = self.tile;
        let mut bsdf = Bsdf::empty(TransportMode::Radiance);
        for ty in 0..tile.h {
            for tx in 0..tile.w {
                let acc = &mut self.out[ty * tile.w + tx];
                self.tracer.samples(
                    s,
                    &mut bsdf,
                    tile.x0 + tx,
                    tile.y0 + ty,
                    self.range.clone(),
                    acc,
                );
            }
        }
    }
}

/// The image of `sums`, row-major, film scale applied.
fn pass_image(layout: &TiledPixels, sums: &[PixelSum], scale: f32) -> Vec<Rgb> {
    layout.map_to_row_major(sums, |p| p.value() * scale)
}

/// Render with the path tracer: `spp` samples per pixel with `sampler` (cloned per tile),
/// filter `filter`, in progressive passes; a stop (`stop`, the time limit) abandons the
/// running pass and the image is that of the passes completed (none: an empty image).
pub fn render(
    scene: &Scene,
    settings: &PathSettings,
    sampler: &Sampler,
    filter: &FilterSampler,
    opts: &RenderOptions,
    stop: Option<&AtomicBool>,
) -> Result<RenderReport, RenderError> {
    let start = Instant::now();
    let bounds = scene.film.pixel_bounds();
    let layout = TiledPixels::new(bounds);
    let lights = settings.light_strategy.build(scene);
    let spp = sampler.samples_per_pixel();
    let diff_scale = 1.0 / (spp.max(1) as f32).sqrt();
    let max_lum = scene.film.max_sample_luminance;
    let what = format!(
        "the path tracer's image of the film's {} x {} pixels (\"xresolution\", \"yresolution\", \"cropwindow\")",
        bounds.width(),
        bounds.height()
    );
    // The sums, the next pass's copy of them, and the row-major image.
    crate::memory::check(
        bounds.area() as u128,
        (2 * std::mem::size_of::<PixelSum>() + std::mem::size_of::<Rgb>()) as u128,
        &what,
    )
    .map_err(RenderError::Scene)?;
    // Sums of weighted samples per pixel (tile order), and the next pass's copy of them.
    let mut sums = crate::memory::try_filled(bounds.area(), PixelSum::default(), &what)
        .map_err(RenderError::Scene)?;
    let mut next = sums.clone();
    let stopped = AtomicBool::new(false);
    let non_finite = std::sync::atomic::AtomicU64::new(0);
    let tracer = TileTracer {
        scene,
        settings,
        lights: &lights,
        sampler,
        filter,
        diff_scale,
        max_lum,
        non_finite: &non_finite,
    };
    let mut done = 0u32;
    let mut report = RenderReport::default();
    // Progressive passes of 1, 1, 2, 4, … samples (at most 256): a stop abandons the running
    // pass, and the image is that of the passes completed, with every pixel at the same count.
    while done < spp {
        let end = spp.min(done + done.clamp(1, 256));
        let complete = render_pass(&tracer, &layout, &sums, &mut next, done..end, &|| {
            opts.time_limit.is_some_and(|l| start.elapsed() >= l)
                || stop.is_some_and(|s| s.load(Ordering::Relaxed))
        });
        if !complete {
            stopped.store(true, Ordering::Relaxed);
            break;
        }
        std::mem::swap(&mut sums, &mut next);
        done = end;
        if let Some(hook) = &opts.on_image {
            let img = pass_image(&layout, &sums, scene.film.scale);
            (hook.0)(&crate::integrators::sppm::IterationImage {
                iteration: done,
                width: bounds.width(),
                height: bounds.height(),
                pixels: &img,
                elapsed: start.elapsed(),
            });
        }
    }
    report.iterations = done;
    report.stopped_early = stopped.load(Ordering::Relaxed);
    report.width = bounds.width();
    report.height = bounds.height();
    if done == 0 {
        report.total = start.elapsed();
        report.non_finite_samples = non_finite.load(Ordering::Relaxed);
        return Ok(report);
    }
    // The image replaces the sums before it is encoded: peak memory is the render's.
    drop(next);
    let img = pass_image(&layout, &sums, scene.film.scale);
    drop(sums);
    for path in &opts.outputs {
        crate::film::write_pixels(path, bounds, &img, 1.0)
            .map_err(|e| RenderError::Output(e.message))?;
        report.writes += 1;
    }
    report.image = img;
    report.non_finite_samples = non_finite.load(Ordering::Relaxed);
    report.total = start.elapsed();
    report.times.camera = report.total;
    Ok(report)
}
