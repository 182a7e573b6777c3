//! §4.3 of SPPM.md: the photon pass. Photon k of iteration i uses the Halton index
//! h = i·photons + k and successive radical-inverse dimensions of h; photons deposit from
//! their second hit on, carry importance-transport BSDFs (with the adjoint shading-normal
//! correction of §7) and are terminated by Russian roulette on their throughput.

use super::{PixelAtomics, SppmContext, VisiblePoint};
use crate::bsdf::{BsdfRef, TransportMode, ALL};
use crate::geometry::Ray;
use crate::integrators::direct::bsdf_at;
use crate::media::MediumSample;
use crate::sampling::radical_inverse;
use crate::shapes::NONE;
use crate::spectrum::Rgb;
use std::sync::atomic::Ordering;

/// Counters of one photon pass (summed over photons).
#[derive(Clone, Copy, Debug, Default)]
pub struct PhotonStats {
    /// photons that left a light
    pub emitted: u64,
    /// photon hits at which the grid was searched
    pub lookups: u64,
    /// visible points examined in those searches
    pub checks: u64,
    /// deposits (visible points within their radius)
    pub deposits: u64,
    /// grid cells the visible points' boxes cover, summed (gathering only)
    pub cells: u64,
}

impl PhotonStats {
    /// Sum.
    pub fn merge(mut self, o: PhotonStats) -> PhotonStats {
        self.emitted += o.emitted;
        self.lookups += o.lookups;
        self.checks += o.checks;
        self.deposits += o.deposits;
        self.cells += o.cells;
        self
    }
}

/// Add `v` to an f32 stored as bits, atomically (relaxed: passes are separated by joins).
#[inline(always)]
pub fn atomic_add_f32(a: &std::sync::atomic::AtomicU32, v: f32) {
    let mut cur = a.load(Ordering::Relaxed);
    loop {
        let new = (f32::from_bits(cur) + v).to_bits();
        match a.compare_exchange_weak(cur, new, Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return,
            Err(x) => cur = x,
        }
    }
}

#[allow(clippy::too_many_arguments)]
/// Deposit into the reference grid with atomics (§4.3 as written): every visible point of
/// the hit's bucket within its radius gets β·f added to Φ and 1 to M. True when the bucket
/// held visible points (the photon arrived where it can be seen).
#[inline]
pub fn deposit_atomic(
    ctx: &SppmContext<'_>,
    p: crate::geometry::Vec3,
    wi: crate::geometry::Vec3,
    beta: Rgb,
    vps: &[VisiblePoint],
    tiles: &[super::camera_pass::TileScratch],
    atomics: &[PixelAtomics],
    stats: &mut PhotonStats,
) -> bool {
    let bucket = ctx.grid.bucket(p);
    if bucket.is_empty() {
        return false;
    }
    stats.lookups += 1;
    stats.checks += bucket.len() as u64;
    for e in bucket {
        if e.p.distance_squared(p) > e.r2 {
            continue;
        }
        let vp = &vps[e.pixel as usize];
        let bsdf = BsdfRef {
            geo: &vp.geo,
            lobes: vp.lobes(tiles),
            mode: TransportMode::Radiance,
        };
        let phi = beta * bsdf.f(vp.wo, wi, ALL);
        let a = &atomics[e.pixel as usize];
        if !phi.is_black() {
            atomic_add_f32(&a.phi[0], phi.r);
            atomic_add_f32(&a.phi[1], phi.g);
            atomic_add_f32(&a.phi[2], phi.b);
        }
        a.m.fetch_add(1, Ordering::Relaxed);
        stats.deposits += 1;
    }
    true
}

/// A Halton value under `--seed`: a Cranley–Patterson rotation of dimension `dim` by an
/// offset hashed from (seed, dim). Each photon's point stays uniformly distributed and the
/// sequence keeps its discrepancy, so estimates stay unbiased and as converged; different
/// seeds give independent offsets.
#[inline]
pub fn seeded(u: f32, seed: u64, dim: usize) -> f32 {
    let h =
        crate::sampling::samplers::mix64(seed ^ (dim as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let shift = (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32);
    let v = u + shift;
    let v = if v >= 1.0 { v - 1.0 } else { v };
    v.min(crate::sampling::ONE_MINUS_EPSILON)
}

/// The medium a photon leaves its light in. Lights at infinity (infinite and distant) emit
/// from outside the scene, beyond every medium boundary, whatever medium they were declared
/// in: the photon is in the medium on the near side of the first boundary it meets (none
/// met: the declared one).
fn emission_medium(
    scene: &crate::scene::Scene,
    light: &crate::lights::Light,
    ray: &crate::geometry::Ray,
    declared: u32,
) -> u32 {
    if !matches!(
        light,
        crate::lights::Light::Infinite { .. } | crate::lights::Light::Distant { .. }
    ) {
        return declared;
    }
    let Some(hit) = scene.geometry.intersect(ray) else {
        return declared;
    };
    let si = scene.geometry.interaction(ray, &hit);
    if si.medium_interface == 0 {
        return declared;
    }
    // The side the ray arrives from: the opposite of the side it would leave towards.
    scene.medium_after(&si, -ray.d, declared)
}

/// A photon's light and emitted ray from its first dimensions (`ri(0)` the light, 1–4 the
/// ray, 5 its time when something moves): (light, ray, throughput), or None for a sample
/// that carries nothing.
#[inline(always)]
fn emit(ctx: &SppmContext<'_>, ri: &impl Fn(usize) -> f32) -> Option<(usize, Ray, Rgb)> {
    let scene = ctx.scene;
    let (light_idx, light_pmf, _) = ctx.light_distr.sample_discrete(ri(0));
    if light_pmf == 0.0 {
        return None;
    }
    let light = &scene.lights[light_idx];
    let mut le = light.sample_le(&scene.geometry, [ri(1), ri(2)], [ri(3), ri(4)])?;
    if scene.has_motion {
        le.ray.time = scene.camera.time(ri(5));
    }
    if le.pdf_pos == 0.0 || le.pdf_dir == 0.0 || le.le.is_black() {
        return None;
    }
    let beta = le.le * (le.n.abs_dot(le.ray.d) / (light_pmf * le.pdf_pos * le.pdf_dir));
    (!beta.is_black() && beta.is_finite()).then_some((light_idx, le.ray, beta))
}

/// The photon's Russian roulette at a bounce from throughput `beta` to `b_new` (§4.3): the
/// termination probability q = max(0, 1 − lum(b_new) / lum(beta)), or None where the path
/// ends anyway (no throughput before, or not a finite one after).
#[inline(always)]
fn roulette(beta: Rgb, b_new: Rgb) -> Option<f32> {
    let lum = beta.luminance();
    if !(lum > 0.0) || !b_new.is_finite() {
        return None;
    }
    Some((1.0 - b_new.luminance() / lum).max(0.0))
}

/// Trace photon `k` of `iteration`; `on_hit(p, wi, β)` is called at every hit from the
/// second on (where the photon is deposited) and says whether a visible point can see it
/// there, which `tally` records for the photon's light. `bsdf` is scratch memory for the
/// photon's BSDFs (one for many photons: making an empty one copies its lobe array, a
/// memory copy per photon).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn trace_photon(
    ctx: &SppmContext<'_>,
    iteration: u32,
    k: u64,
    bsdf: &mut crate::bsdf::Bsdf,
    stats: &mut PhotonStats,
    tally: &mut super::photon_lights::LightTally,
    mut on_hit: impl FnMut(crate::geometry::Vec3, crate::geometry::Vec3, Rgb, &mut PhotonStats) -> bool,
    mut on_medium: impl FnMut(super::volume::VolumePhoton),
) {
    let scene = ctx.scene;
    let h = iteration as u64 * ctx.photons_per_iteration + k;
    let seed = ctx.settings.seed;
    let ri = |dim: usize| {
        let u = radical_inverse(dim, h);
        if seed == 0 {
            u
        } else {
            seeded(u, seed, dim)
        }
    };
    let Some((light_idx, mut ray, mut beta)) = emit(ctx, &ri) else {
        return;
    };
    let light = &scene.lights[light_idx];
    // Dimensions 0–4 chose the light and its ray, 5 is the photon's time.
    let mut dim = 6usize;
    stats.emitted += 1;
    tally.shot[light_idx] += 1;
    tally.emitted[light_idx] += beta.luminance() as f64;
    let mut reached = false;
    let mut depth = 0u32;
    let mut crossings = 0u32;
    let mut medium = scene.light_media.get(light_idx).copied().unwrap_or(NONE);
    if scene.has_media() {
        medium = emission_medium(scene, light, &ray, medium);
    }
    let mut rng = scene.has_media().then(|| {
        crate::sampling::Rng::new(crate::sampling::samplers::mix64(h ^ seed.rotate_left(17)))
    });
    while depth < ctx.settings.max_depth {
        let hit = scene.geometry.intersect(&ray);
        if let (true, Some(rng)) = (medium != NONE, rng.as_mut()) {
            let t_end = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
            let m = &scene.media[medium as usize];
            match m.sample(&ray, t_end, rng) {
                MediumSample::Absorbed => break,
                MediumSample::Pass { weight } => beta *= weight,
                MediumSample::Scatter { p, weight, .. } => {
                    let b_new = beta * weight;
                    let wi = -ray.d.normalize();
                    if depth > 0 {
                        let phi = b_new.safe_div(m.sigma_s_at(p));
                        if phi.is_finite() && !phi.is_black() {
                            on_medium(super::volume::VolumePhoton { p, wi, phi });
                        }
                    }
                    let Some(q) = roulette(beta, b_new) else {
                        break;
                    };
                    let (u_dir, u_rr) = ([ri(dim), ri(dim + 1)], ri(dim + 2));
                    dim += 3;
                    if u_rr < q {
                        break;
                    }
                    beta = b_new / (1.0 - q);
                    let (w, _) = m.phase().sample_p(wi, u_dir);
                    ray = Ray::new(p, w, f32::INFINITY).at_time(ray.time);
                    depth += 1;
                    continue;
                }
            }
        }
        let Some(hit) = hit else {
            break;
        };
        let si = scene.geometry.interaction(&ray, &hit);
        if depth > 0 && on_hit(si.p, si.wo, beta, stats) {
            tally.useful[light_idx] += beta.luminance() as f64;
            if !reached {
                reached = true;
                tally.reached[light_idx] += 1;
            }
        }
        if !bsdf_at(scene, &si, TransportMode::Importance, None, bsdf) {
            crossings += 1;
            if crossings > super::camera_pass::MAX_INTERFACE_CROSSINGS {
                break;
            }
            medium = scene.medium_after(&si, ray.d, medium);
            ray = si.spawn_ray(ray.d);
            continue;
        }
        let wo = si.wo;
        let u = [ri(dim), ri(dim + 1)];
        dim += 2;
        let Some(bs) = bsdf.sample_f(wo, u) else {
            break;
        };
        if bs.f.is_black() || bs.pdf == 0.0 {
            break;
        }
        // Importance transport with shading normals (§7): f·|ωi·ns|/pdf times the adjoint
        // correction |ωo·ns||ωi·ng| / (|ωo·ng||ωi·ns|).
        let wo_ng = wo.abs_dot(si.n);
        if wo_ng == 0.0 {
            break;
        }
        let ns = bsdf.geo.frame.z;
        let b_new: Rgb = beta * bs.f * (wo.abs_dot(ns) * bs.wi.abs_dot(si.n) / (wo_ng * bs.pdf));
        let Some(q) = roulette(beta, b_new) else {
            break;
        };
        // No sample is below q = 0 (a bounce that keeps the throughput, as a specular one
        // does): the dimension is consumed without being computed.
        let stop = q > 0.0 && ri(dim) < q;
        dim += 1;
        if stop {
            break;
        }
        beta = b_new / (1.0 - q);
        medium = scene.medium_after(&si, bs.wi, medium);
        ray = si.spawn_ray(bs.wi);
        depth += 1;
    }
}
