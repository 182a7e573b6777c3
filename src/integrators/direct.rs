//! Direct lighting by one light sample with multiple importance sampling (light sample
//! and BSDF sample, power heuristic), shared by the SPPM camera pass and the path tracer.

use crate::bsdf::{BsdfRef, ALL, SPECULAR};
use crate::geometry::Vec3;
use crate::lights::sampler::LightSampler;
use crate::lights::{AreaShape, LiSample, Light};
use crate::materials::tex_ctx;
use crate::sampling::power_heuristic;
use crate::scene::Scene;
use crate::shapes::SurfaceInteraction;
use crate::spectrum::Rgb;

/// The total emitted power luminance of a scene's lights.
pub fn total_power(scene: &Scene) -> f32 {
    scene
        .lights
        .iter()
        .map(|l| l.power().luminance().max(0.0))
        .filter(|p| p.is_finite())
        .sum()
}

/// Emitted radiance of the surface at `si` towards `w` (zero unless it is an area light).
#[inline]
pub fn surface_le(scene: &Scene, si: &SurfaceInteraction, w: Vec3) -> Rgb {
    if si.area_light == crate::shapes::NONE {
        return Rgb::BLACK;
    }
    scene.lights[si.area_light as usize].l(si.n, w)
}

/// Radiance from infinite lights along an escaping ray direction.
#[inline]
pub fn escaped_le(scene: &Scene, ray: &crate::geometry::Ray) -> Rgb {
    let mut l = Rgb::BLACK;
    for &i in &scene.infinite_lights {
        l += scene.lights[i as usize].le(ray);
    }
    l
}

/// One-sample direct lighting at `si` with BSDF `bsdf`: chooses a light with `lights` and
/// `u_choice`, then MIS of a light sample (`u_light`) and a BSDF sample (`u_scatter`) of that
/// light. Specular lobes are excluded (their contribution comes from the path).
pub fn sample_one_light(
    scene: &Scene,
    lights: &LightSampler,
    si: &SurfaceInteraction,
    bsdf: &BsdfRef<'_>,
    u_choice: f32,
    u_light: [f32; 2],
    u_scatter: [f32; 2],
) -> Rgb {
    if scene.lights.is_empty() {
        return Rgb::BLACK;
    }
    let Some((idx, pmf)) = lights.sample(si.p, bsdf.geo.frame.z, u_choice) else {
        return Rgb::BLACK;
    };
    estimate_direct(scene, idx, si, bsdf, u_light, u_scatter) / pmf
}

/// True when nothing blocks the segment from `si` to the light sample `ls`.
#[inline]
fn unoccluded(scene: &Scene, light: &Light, si: &SurfaceInteraction, ls: &LiSample) -> bool {
    let Light::Area { shape, .. } = light else {
        return !scene.occluded(&si.spawn_ray_to(ls.p));
    };
    let shadow = si.spawn_ray_to_surface(ls.p, ls.p_error, ls.n);
    match *shape {
        AreaShape::Quadric(q)
            if scene.geometry.quadrics[q as usize].cannot_shadow_samples_from(si.p) =>
        {
            !scene.geometry.occluded_before_quadric(&shadow, q)
        }
        _ => !scene.occluded(&shadow),
    }
}

/// Which strategies the path tracer's direct lighting combines: both with multiple importance
/// sampling (the default), or one of them alone (for testing that all three agree).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DirectStrategy {
    /// light sampling and BSDF sampling, power heuristic
    #[default]
    Mis,
    /// light sampling only (BSDF-sampled rays that hit a light add nothing)
    Light,
    /// BSDF sampling only (no light samples; lights are found by the path)
    Bsdf,
}

/// The light-sampling half of the path tracer's direct lighting at `si`: one light chosen by
/// `lights` (with probability pmf), one point on it, weighted against the density with which
/// the path's *continuation* (a BSDF sample over all lobes) would have found it. The other
/// half is [`emission_weight`] at the next hit.
pub fn light_sample_mis(
    scene: &Scene,
    lights: &LightSampler,
    si: &SurfaceInteraction,
    bsdf: &BsdfRef<'_>,
    u_choice: f32,
    u_light: [f32; 2],
    strategy: DirectStrategy,
) -> Rgb {
    let Some((light, ls, pmf)) =
        sample_light(scene, lights, si.p, bsdf.geo.frame.z, u_choice, u_light)
    else {
        return Rgb::BLACK;
    };
    // The continuation samples among all lobes (a specular one has density 0 here).
    let (f, scatter_pdf) = bsdf.f_pdf(si.wo, ls.wi, ALL);
    let f = f * ls.wi.abs_dot(bsdf.geo.frame.z);
    if f.is_black() || !unoccluded(scene, light, si, &ls) {
        return Rgb::BLACK;
    }
    let light_pdf = pmf * ls.pdf;
    f * ls.li * (light_sample_weight(light, strategy, light_pdf, scatter_pdf) / light_pdf)
}

/// One light chosen by `lights` for a point `p` with normal `n` and one sample of it: the
/// light, the sample (with a positive density and non-black radiance) and the light's pmf.
/// Forced inline (as are `Bsdf::sample_f` and its parts): returned through memory, its
/// tuple's first wide load waited for the field-by-field stores (a store-forwarding stall,
/// a third of its own samples on the Cornell box's path tracer).
#[inline(always)]
pub fn sample_light<'s>(
    scene: &'s Scene,
    lights: &LightSampler,
    p: Vec3,
    n: Vec3,
    u_choice: f32,
    u_light: [f32; 2],
) -> Option<(&'s Light, LiSample, f32)> {
    let (idx, pmf) = lights.sample(p, n, u_choice)?;
    let light = &scene.lights[idx];
    let ls = light.sample_li(&scene.geometry, p, u_light)?;
    (ls.pdf > 0.0 && !ls.li.is_black()).then_some((light, ls, pmf))
}

/// The MIS weight of a light sample of density `light_pdf` (light choice included) against
/// the scattering continuation's density `scatter_pdf` (1 for delta lights and when only
/// one strategy is used).
#[inline]
pub fn light_sample_weight(
    light: &Light,
    strategy: DirectStrategy,
    light_pdf: f32,
    scatter_pdf: f32,
) -> f32 {
    if light.is_delta() || strategy != DirectStrategy::Mis {
        1.0
    } else {
        power_heuristic(light_pdf, scatter_pdf)
    }
}

/// Where the path tracer's last scattering happened, for weighting emission it finds.
#[derive(Clone, Copy, Debug)]
pub struct PrevVertex {
    /// position
    pub p: Vec3,
    /// shading normal
    pub n: Vec3,
    /// density of the BSDF sample that left it (solid angle)
    pub pdf: f32,
}

/// The MIS weight of emission from light `light_idx` found by a BSDF sample from `prev`,
/// whose light-sampling density there is `light_pdf` (solid angle, before light choice).
#[inline]
pub fn emission_weight(
    lights: &LightSampler,
    prev: &PrevVertex,
    light_idx: usize,
    light_pdf: f32,
    strategy: DirectStrategy,
) -> f32 {
    match strategy {
        DirectStrategy::Bsdf => 1.0,
        DirectStrategy::Light => 0.0,
        DirectStrategy::Mis => {
            let pl = lights.pmf(prev.p, prev.n, light_idx) * light_pdf;
            power_heuristic(prev.pdf, pl)
        }
    }
}

/// Emission found by the path at `hit` (or, escaping, from the environment), weighted
/// against light sampling at the previous vertex (`prev`: None after the camera or a
/// specular bounce, where light sampling could not have found it).
pub fn found_emission(
    scene: &Scene,
    lights: &LightSampler,
    strategy: DirectStrategy,
    ray: &crate::geometry::Ray,
    hit: Option<&SurfaceInteraction>,
    prev: Option<&PrevVertex>,
) -> Rgb {
    match hit {
        Some(si) => {
            if si.area_light == crate::shapes::NONE {
                return Rgb::BLACK;
            }
            let le = surface_le(scene, si, si.wo);
            match prev {
                None => le,
                Some(pv) if !le.is_black() => {
                    let idx = si.area_light as usize;
                    let pdf = scene.lights[idx].pdf_li_area(&scene.geometry, pv.p, si);
                    le * emission_weight(lights, pv, idx, pdf, strategy)
                }
                Some(_) => Rgb::BLACK,
            }
        }
        None => match prev {
            None => escaped_le(scene, ray),
            Some(pv) => {
                let mut l = Rgb::BLACK;
                for &i in &scene.infinite_lights {
                    let light = &scene.lights[i as usize];
                    let pdf = light.pdf_li_dir(ray.d.normalize());
                    l += light.le(ray) * emission_weight(lights, pv, i as usize, pdf, strategy);
                }
                l
            }
        },
    }
}

/// The largest power-heuristic weight that the BSDF-sampled half of [`estimate_direct`] may
/// carry for the light to be sampled alone instead (see [`bsdf_sampling_negligible`]).
pub const NEGLIGIBLE_BSDF_WEIGHT: f32 = 1e-3;

/// True when, at `p` with outgoing `wo`, the power-heuristic weight of a BSDF sample that
/// reaches `light` is at most [`NEGLIGIBLE_BSDF_WEIGHT`] wherever it lands: the BSDF's
/// density is nowhere above [`BsdfRef::pdf_bound`] and the light's nowhere below
/// [`Light::pdf_li_lower_bound`]. A small light far away (the sphere of killeroo-simple,
/// 1/800 of the density of a diffuse lobe) is then sampled alone.
#[inline]
pub fn bsdf_sampling_negligible(
    scene: &Scene,
    light: &Light,
    p: Vec3,
    bsdf: &BsdfRef<'_>,
    wo: Vec3,
    flags: u8,
) -> bool {
    let pl = light.pdf_li_lower_bound(&scene.geometry, p);
    let tau = NEGLIGIBLE_BSDF_WEIGHT;
    pl > 0.0 && {
        let pb = bsdf.pdf_bound(wo, flags);
        pb * pb * (1.0 - tau) <= tau * pl * pl
    }
}

/// Direct lighting from light `light_idx` with MIS, or from a light sample alone where
/// [`bsdf_sampling_negligible`] holds: either estimate's expectation is the light's direct
/// light (light sampling reaches every point of the light that BSDF sampling could), and
/// where the BSDF sample's weight is below a thousandth the two differ in nothing but the
/// BSDF sample, its shape intersection and its shadow ray, which are skipped.
pub fn estimate_direct(
    scene: &Scene,
    light_idx: usize,
    si: &SurfaceInteraction,
    bsdf: &BsdfRef<'_>,
    u_light: [f32; 2],
    u_scatter: [f32; 2],
) -> Rgb {
    estimate_direct_with(scene, light_idx, si, bsdf, [u_light, u_scatter], true)
}

/// [`estimate_direct`], with `light_alone_where_negligible` false: always both halves of MIS.
fn estimate_direct_with(
    scene: &Scene,
    light_idx: usize,
    si: &SurfaceInteraction,
    bsdf: &BsdfRef<'_>,
    [u_light, u_scatter]: [[f32; 2]; 2],
    light_alone_where_negligible: bool,
) -> Rgb {
    let flags = ALL & !SPECULAR;
    let light = &scene.lights[light_idx];
    let geo = &scene.geometry;
    let wo = si.wo;
    let alone = light.is_delta()
        || (light_alone_where_negligible
            && bsdf_sampling_negligible(scene, light, si.p, bsdf, wo, flags));
    let mut ld = Rgb::BLACK;
    if let Some(ls) = light.sample_li(geo, si.p, u_light) {
        if ls.pdf > 0.0 && !ls.li.is_black() {
            // Alone, the light sample needs no BSDF density.
            let (f, scatter_pdf) = if alone {
                (bsdf.f(wo, ls.wi, flags), 0.0)
            } else {
                bsdf.f_pdf(wo, ls.wi, flags)
            };
            let f = f * ls.wi.abs_dot(bsdf.geo.frame.z);
            if !f.is_black() && unoccluded(scene, light, si, &ls) {
                if alone {
                    ld += f * ls.li / ls.pdf;
                } else {
                    let w = power_heuristic(ls.pdf, scatter_pdf);
                    ld += f * ls.li * (w / ls.pdf);
                }
            }
        }
    }
    if !alone {
        ld += bsdf_sample_of_light(scene, light, si, bsdf, u_scatter);
    }
    ld
}

/// The BSDF-sampled half of [`estimate_direct`] for one (non-delta) light. The direction is
/// drawn first and the BSDF's value and density are computed only for a direction that
/// reaches the light (most miss a small light: then nothing else is computed).
fn bsdf_sample_of_light(
    scene: &Scene,
    light: &Light,
    si: &SurfaceInteraction,
    bsdf: &BsdfRef<'_>,
    u_scatter: [f32; 2],
) -> Rgb {
    let flags = ALL & !SPECULAR;
    let geo = &scene.geometry;
    let Some(drawn) = bsdf.draw(si.wo, u_scatter, flags) else {
        return Rgb::BLACK;
    };
    let specular = drawn.is_specular();
    let ray = si.spawn_ray(drawn.wi);
    // The sample's f·cos and its weight over its density, once the light is reached.
    let weighted = |light_pdf: f32| -> Option<(Rgb, f32)> {
        let bs = bsdf.settle(si.wo, drawn, flags)?;
        let f = bs.f * bs.wi.abs_dot(bsdf.geo.frame.z);
        if f.is_black() || bs.pdf <= 0.0 {
            return None;
        }
        let w = if specular {
            1.0
        } else {
            power_heuristic(bs.pdf, light_pdf)
        };
        Some((f, w / bs.pdf))
    };
    if light.is_infinite() {
        // Only an unoccluded ray sees the environment.
        let light_pdf = light.pdf_li_dir(drawn.wi);
        if light_pdf > 0.0 {
            if let Some((f, scale)) = weighted(light_pdf) {
                if !scene.occluded(&ray) {
                    return f * light.le(&ray) * scale;
                }
            }
        }
    } else if let Some(lsi) = light.intersect_shape(geo, &ray) {
        // The ray reaches this light iff it hits the light's shape and nothing lies in
        // between: the same as "the first scene hit is this light", for the price of a
        // shadow ray instead of a closest hit.
        let light_pdf = light.pdf_li_area(geo, si.p, &lsi);
        let li = light.l(lsi.n, -drawn.wi);
        if light_pdf > 0.0 && !li.is_black() {
            if let Some((f, scale)) = weighted(light_pdf) {
                let shadow = si.spawn_ray_to_surface(lsi.p, lsi.p_error, lsi.n);
                if !scene.occluded(&shadow) {
                    return f * li * scale;
                }
            }
        }
    }
    Rgb::BLACK
}

/// Build the BSDF at a hit into `out`, for the given transport mode (false: an interface,
/// which has none).
#[inline(always)]
pub fn bsdf_at(
    scene: &Scene,
    si: &SurfaceInteraction,
    mode: crate::bsdf::TransportMode,
    diffs: Option<&crate::materials::TexDiffs>,
    out: &mut crate::bsdf::Bsdf,
) -> bool {
    if si.material == crate::shapes::NONE {
        return false;
    }
    let m = &scene.materials[si.material as usize];
    let ctx = tex_ctx(si, diffs);
    m.bsdf_into(&scene.materials, si, &ctx, &scene.textures, mode, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{Bsdf, TransportMode};
    use crate::geometry::{vec3, Ray};
    use crate::sampling::Rng;

    /// A floor (`floor` material) under a sphere light of radius `r` whose centre is `h`
    /// above the origin, with radiance 1.
    fn scene(floor: &str, r: f32, h: f32) -> Scene {
        let text = format!(
            r#"LookAt 0 5 -5  0 0 0  0 1 0
Camera "perspective"
WorldBegin
AttributeBegin
  Translate 0 {h} 0
  AreaLightSource "diffuse" "rgb L" [ 1 1 1 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "sphere" "float radius" [ {r} ]
AttributeEnd
AttributeBegin
  {floor}
  Shape "trianglemesh" "point P" [ -50 0 -50  50 0 -50  50 0 50  -50 0 50 ]
    "integer indices" [ 0 1 2 0 2 3 ]
AttributeEnd
WorldEnd
"#
        );
        crate::scene::load_str(&text, "direct-test.pbrt", std::path::Path::new("."))
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// The mean and the standard error of `n` estimates of [`estimate_direct_with`] (red) at
    /// the floor's point under the light, seen from above at `tilt` off the normal; and
    /// whether [`bsdf_sampling_negligible`] holds there.
    fn estimate(s: &Scene, tilt: f32, alone_allowed: bool, n: usize) -> (f64, f64, bool) {
        let o = vec3(tilt.sin(), tilt.cos(), 0.0) * 0.5;
        let si = s
            .intersect(&Ray::new(o, -o, f32::INFINITY))
            .expect("the floor");
        let mut bsdf = Bsdf::empty(TransportMode::Radiance);
        assert!(bsdf_at(s, &si, TransportMode::Radiance, None, &mut bsdf));
        let view = bsdf.view();
        let light = &s.lights[0];
        let negligible = bsdf_sampling_negligible(s, light, si.p, &view, si.wo, ALL & !SPECULAR);
        let mut rng = Rng::new(41);
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let u = [rng.uniform2(), rng.uniform2()];
            let v = estimate_direct_with(s, 0, &si, &view, u, alone_allowed).r as f64;
            sum += v;
            sum2 += v * v;
        }
        let mean = sum / n as f64;
        let var = (sum2 / n as f64 - mean * mean).max(0.0);
        (mean, (var / n as f64).sqrt(), negligible)
    }

    #[test]
    fn a_small_far_light_is_sampled_alone_with_the_analytic_mean() {
        // Directly below a sphere of radius r at height h, a Lambertian floor of albedo ρ
        // reflects ρ L sin²α = ρ (r / h)².
        let (r, h, rho) = (0.2f32, 10.0f32, 0.5f64);
        let s = scene(r#"Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]"#, r, h);
        let exact = rho * f64::from(r / h).powi(2);
        let (alone, se_alone, negligible) = estimate(&s, 0.0, true, 4000);
        assert!(negligible, "the light should be sampled alone here");
        let (mis, se_mis, _) = estimate(&s, 0.0, false, 4000);
        for (name, m, se) in [("alone", alone, se_alone), ("MIS", mis, se_mis)] {
            assert!(
                (m - exact).abs() <= 4.0 * se + 1e-4 * exact,
                "{name}: {m} ± {se} against {exact}"
            );
        }
    }

    #[test]
    fn a_near_large_light_keeps_both_halves_of_mis() {
        let (r, h, rho) = (1.0f32, 1.5f32, 0.5f64);
        let s = scene(r#"Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]"#, r, h);
        let exact = rho * f64::from(r / h).powi(2);
        let (m, se, negligible) = estimate(&s, 0.0, true, 20_000);
        assert!(!negligible);
        assert!(
            (m - exact).abs() <= 4.0 * se + 1e-4 * exact,
            "{m} ± {se} against {exact}"
        );
    }

    #[test]
    fn glossy_light_alone_and_mis_agree() {
        // Glossy plastic seen at an angle: no closed form, so the two estimators are
        // compared with each other.
        let plastic = r#"Material "plastic" "rgb Kd" [ 0.3 0.3 0.3 ] "rgb Ks" [ 0.5 0.5 0.5 ] "float roughness" [ 0.05 ]"#;
        let s = scene(plastic, 0.3, 8.0);
        for tilt in [0.0f32, 0.4, 1.0] {
            let (alone, se_a, negligible) = estimate(&s, tilt, true, 20_000);
            assert!(negligible, "tilt {tilt}");
            let (mis, se_m, _) = estimate(&s, tilt, false, 20_000);
            let tol = 4.0 * (se_a * se_a + se_m * se_m).sqrt() + 1e-3 * mis.abs();
            assert!(
                (alone - mis).abs() <= tol,
                "tilt {tilt}: alone {alone} ± {se_a}, MIS {mis} ± {se_m}"
            );
            assert!(alone > 0.0);
        }
    }
}
