//! Where light that entered a translucent object leaves it: probe rays through the object
//! (see [`crate::bssrdf`] for the model and the sampling strategy).

use crate::bsdf::{Bsdf, Lobe, TransportMode};
use crate::bssrdf::{fresnel_moment1, TabulatedBssrdf};
use crate::geometry::{Frame, Ray, Vec3, PI};
use crate::scene::Scene;
use crate::shapes::SurfaceInteraction;
use crate::spectrum::Rgb;

/// Most hits on the object that one probe segment keeps (more are counted but not kept; a
/// segment through an object this convoluted is rare enough that the choice among the first
/// ones is a negligible bias).
const MAX_PROBE_HITS: usize = 32;

/// An exit point with the BSDF light leaves by, and the factor Sp(pi) / pdf(pi).
pub struct Exit {
    /// the exit point (its `wo` is its shading normal, as in pbrt-v3)
    pub si: SurfaceInteraction,
    /// the directional term Sw as a BSDF
    pub bsdf: Bsdf,
    /// Sp(pi) / pdf(pi)
    pub weight: Rgb,
}

#[allow(clippy::too_many_arguments)] // the sample's parts are separate on purpose
/// Samples the point where light entering at `po` (shading frame `frame`, on material
/// `material`) leaves the object: `u1` chooses the probe axis, the colour channel and the
/// hit, `u2` the radius and angle.
pub fn sample_exit(
    scene: &Scene,
    b: &TabulatedBssrdf<'_>,
    po: &SurfaceInteraction,
    frame: &Frame,
    material: u32,
    u1: f32,
    u2: [f32; 2],
    mode: TransportMode,
) -> Option<Exit> {
    let (ss, ts, ns) = (frame.x, frame.y, frame.z);
    let (vx, vy, vz, u1) = if u1 < 0.5 {
        (ss, ts, ns, u1 * 2.0)
    } else if u1 < 0.75 {
        (ts, ns, ss, (u1 - 0.5) * 4.0)
    } else {
        (ns, ss, ts, (u1 - 0.75) * 4.0)
    };
    let ch = ((u1 * 3.0) as usize).min(2);
    let u1 = (u1 * 3.0 - ch as f32).min(crate::sampling::ONE_MINUS_EPSILON);
    let r = b.sample_sr(ch, u2[0])?;
    let r_max = b.sample_sr(ch, 0.999)?;
    if !(r >= 0.0 && r < r_max) {
        return None;
    }
    let phi = 2.0 * PI * u2[1];
    let l = 2.0 * (r_max * r_max - r * r).sqrt();
    let base = po.p + (vx * phi.cos() + vy * phi.sin()) * r - vz * (l * 0.5);
    let target = base + vz * l;
    let (hits, found) = probe(scene, base, target, po.time, material);
    if found == 0 {
        return None;
    }
    let kept = found.min(MAX_PROBE_HITS);
    let chosen = ((u1 * found as f32) as usize).min(found - 1).min(kept - 1);
    let mut si = hits[chosen];
    let sp = b.sr(po.p.distance(si.p));
    let pdf = b.pdf_sp(po.p, [ss, ts, ns], si.p, si.n) / found as f32;
    if !(pdf > 0.0) || sp.is_black() {
        return None;
    }
    si.wo = si.ns;
    let mut bsdf = Bsdf::new(si.ns, si.ss, si.n, mode);
    let eta = b.eta;
    bsdf.add(Lobe::SubsurfaceExit {
        eta,
        inv_c_pi: 1.0 / ((1.0 - 2.0 * fresnel_moment1(1.0 / eta)) * PI),
        scale: Rgb::splat(if mode == TransportMode::Radiance {
            eta * eta
        } else {
            1.0
        }),
    });
    Some(Exit {
        si,
        bsdf,
        weight: sp / pdf,
    })
}

/// The hits on `material` along the segment from `base` to `target` (the first
/// [`MAX_PROBE_HITS`] of them) and how many there were.
fn probe(
    scene: &Scene,
    base: Vec3,
    target: Vec3,
    time: f32,
    material: u32,
) -> ([SurfaceInteraction; MAX_PROBE_HITS], usize) {
    let mut hits = [SurfaceInteraction::default(); MAX_PROBE_HITS];
    let mut found = 0usize;
    let mut ray =
        Ray::new(base, target - base, 1.0 - crate::geometry::SHADOW_EPSILON).at_time(time);
    // Each step moves past one surface; a segment crossing more than this many is given up.
    for _ in 0..4 * MAX_PROBE_HITS {
        let Some(si) = scene.intersect(&ray) else {
            break;
        };
        if si.material == material {
            if found < MAX_PROBE_HITS {
                hits[found] = si;
            }
            found += 1;
        }
        ray = si.spawn_ray_to(target);
        if !(ray.d.length_squared() > 0.0) {
            break;
        }
    }
    (hits, found)
}
