//! pbrt-v3's `volpath` integrator: the path tracer of [`super::path`] in participating media.
//!
//! | scene syntax | parameters (defaults) |
//! |---|---|
//! | `Integrator "volpath"` | `maxdepth` (5), `rrthreshold` (1), `lightsamplestrategy` (`spatial`, `uniform`, `power`) |
//!
//! Every segment of the path that lies in a medium takes a free-flight sample
//! ([`crate::media::Medium::sample`]): a scattering event there is a path vertex with direct
//! lighting through the Henyey–Greenstein phase function (one light sample, MIS against phase
//! sampling, as at surfaces against BSDF sampling) and a phase-sampled continuation; passing
//! through multiplies the throughput by the transmittance weight. Shadow rays carry the
//! transmittance of the media they cross and pass through material-less boundaries
//! ([`Scene::transmittance`]); a ray crossing a boundary takes the medium on the side it
//! goes to. The media's own random numbers (distances, ratio tracking) come from a
//! per-sample stream seeded by one sampler dimension, since their count is unbounded.
//! Subsurface materials are rendered by their boundary only (as by SPPM).

use super::direct::found_emission;
use super::direct::{bsdf_at, light_sample_weight, sample_light, DirectStrategy, PrevVertex};
use super::path::PathSettings;
use crate::bsdf::{BsdfRef, TransportMode, ALL, SPECULAR, TRANSMISSION};
use crate::geometry::{Ray, Vec3};
use crate::lights::sampler::LightSampler;
use crate::lights::Light;
use crate::media::{HenyeyGreenstein, MediumSample};
use crate::sampling::samplers::SampleSource;
use crate::sampling::Rng;
use crate::scene::Scene;
use crate::shapes::{SurfaceInteraction, NONE};
use crate::spectrum::Rgb;

/// How a vertex scatters light, for direct lighting.
#[derive(Clone, Copy)]
pub enum Scatterer<'a> {
    /// a surface with its BSDF (and the medium the path arrived in)
    Surface(&'a SurfaceInteraction, &'a BsdfRef<'a>),
    /// a point in a medium with its phase function, seen from direction `wo`
    Medium {
        /// the point
        p: Vec3,
        /// towards the previous vertex
        wo: Vec3,
        /// the medium's phase function
        phase: HenyeyGreenstein,
    },
}

impl Scatterer<'_> {
    fn p(&self) -> Vec3 {
        match self {
            Scatterer::Surface(si, _) => si.p,
            Scatterer::Medium { p, .. } => *p,
        }
    }

    /// The normal the light chooser weighs with (zero in a medium: any direction).
    fn n(&self) -> Vec3 {
        match self {
            Scatterer::Surface(_, b) => b.geo.frame.z,
            Scatterer::Medium { .. } => Vec3::ZERO,
        }
    }

    /// (f · |cos|, density of the continuation's sample) towards `wi`.
    fn f_pdf(&self, wi: Vec3) -> (Rgb, f32) {
        match self {
            Scatterer::Surface(si, b) => {
                let (f, pdf) = b.f_pdf(si.wo, wi, ALL);
                (f * wi.abs_dot(b.geo.frame.z), pdf)
            }
            Scatterer::Medium { wo, phase, .. } => {
                let p = phase.p(*wo, wi);
                (Rgb::splat(p), p)
            }
        }
    }

    /// The shadow ray towards the light sample's point and the medium it starts in.
    fn shadow_ray(
        &self,
        scene: &Scene,
        light: &Light,
        ls: &crate::lights::LiSample,
        medium: u32,
    ) -> (Ray, u32) {
        match self {
            Scatterer::Surface(si, _) => {
                let ray = match light {
                    Light::Area { .. } => si.spawn_ray_to_surface(ls.p, ls.p_error, ls.n),
                    _ => si.spawn_ray_to(ls.p),
                };
                (ray, scene.medium_after(si, ls.wi, medium))
            }
            Scatterer::Medium { p, .. } => (Ray::new(*p, ls.p - *p, 1.0 - SHADOW_EPSILON), medium),
        }
    }
}

/// How far short of the light a shadow ray from a medium point stops (of its length).
const SHADOW_EPSILON: f32 = 1e-4;

/// One light sample at a scattering vertex in media: light chosen by `lights`, one point on
/// it, the transmittance to it, and the MIS weight against the continuation's sampling
/// (which finds the light through [`emission_weight`]). `medium` is the medium the path
/// arrived in.
#[allow(clippy::too_many_arguments)]
pub fn light_sample_media(
    scene: &Scene,
    lights: &LightSampler,
    at: &Scatterer<'_>,
    medium: u32,
    u_choice: f32,
    u_light: [f32; 2],
    strategy: DirectStrategy,
    rng: &mut Rng,
) -> Rgb {
    let Some((light, ls, pmf)) = sample_light(scene, lights, at.p(), at.n(), u_choice, u_light)
    else {
        return Rgb::BLACK;
    };
    let (f, scatter_pdf) = at.f_pdf(ls.wi);
    if f.is_black() {
        return Rgb::BLACK;
    }
    let (shadow, start) = at.shadow_ray(scene, light, &ls, medium);
    let tr = scene.transmittance(&shadow, start, rng);
    if tr.is_black() {
        return Rgb::BLACK;
    }
    let light_pdf = pmf * ls.pdf;
    f * ls.li * tr * (light_sample_weight(light, strategy, light_pdf, scatter_pdf) / light_pdf)
}

/// The state of one camera path.
struct PathState {
    l: Rgb,
    beta: Rgb,
    prev: Option<PrevVertex>,
    eta_scale: f32,
    bounces: u32,
    medium: u32,
}

/// Radiance along one camera path in a scene with media, building each vertex's BSDF in
/// `bsdf` (a radiance-mode scratch that a tile's paths share, as in [`super::path`]).
pub fn li(
    scene: &Scene,
    settings: &PathSettings,
    lights: &LightSampler,
    mut ray: Ray,
    sampler: &mut impl SampleSource,
    bsdf: &mut crate::bsdf::Bsdf,
) -> Rgb {
    let mut rng = Rng::new((f64::from(sampler.get_1d()) * 4_294_967_296.0) as u64);
    let mut st = PathState {
        l: Rgb::BLACK,
        beta: Rgb::WHITE,
        prev: None,
        eta_scale: 1.0,
        bounces: 0,
        medium: scene.camera_medium,
    };
    let mut crossings = 0u32;
    loop {
        let hit = scene.intersect(&ray);
        if st.medium != NONE {
            let t_end = hit.as_ref().map_or(f32::INFINITY, |si| si.t);
            match scene.media[st.medium as usize].sample(&ray, t_end, &mut rng) {
                MediumSample::Absorbed => break,
                MediumSample::Pass { weight } => st.beta *= weight,
                MediumSample::Scatter { p, weight, .. } => {
                    st.beta *= weight;
                    match medium_vertex(
                        scene, settings, lights, &mut st, &ray, p, sampler, &mut rng,
                    ) {
                        Some(next) => {
                            ray = next;
                            continue;
                        }
                        None => break,
                    }
                }
            }
        }
        st.l += st.beta
            * found_emission(
                scene,
                lights,
                settings.direct,
                &ray,
                hit.as_ref(),
                st.prev.as_ref(),
            );
        let Some(si) = hit.as_ref() else { break };
        if st.bounces >= settings.max_depth {
            break;
        }
        if !bsdf_at(scene, si, TransportMode::Radiance, None, bsdf) {
            crossings += 1;
            if crossings > crate::integrators::sppm::camera_pass::MAX_INTERFACE_CROSSINGS {
                break;
            }
            st.medium = scene.medium_after(si, ray.d, st.medium);
            ray = si.spawn_ray(ray.d);
            continue;
        }
        match surface_vertex(
            scene, settings, lights, &mut st, si, bsdf, sampler, &mut rng,
        ) {
            Some(next) => ray = next,
            None => break,
        }
    }
    st.l
}

/// A scattering event in the medium at `p`: direct light through the phase function, then
/// the phase-sampled continuation (None: the path ends).
#[allow(clippy::too_many_arguments)]
fn medium_vertex(
    scene: &Scene,
    settings: &PathSettings,
    lights: &LightSampler,
    st: &mut PathState,
    ray: &Ray,
    p: Vec3,
    sampler: &mut impl SampleSource,
    rng: &mut Rng,
) -> Option<Ray> {
    if st.bounces >= settings.max_depth {
        return None;
    }
    let wo = -ray.d.normalize();
    let phase = scene.media[st.medium as usize].phase();
    let at = Scatterer::Medium { p, wo, phase };
    let (u_choice, u_light) = (sampler.get_1d(), sampler.get_2d());
    if settings.direct != DirectStrategy::Bsdf && !scene.lights.is_empty() {
        st.l += st.beta
            * light_sample_media(
                scene,
                lights,
                &at,
                st.medium,
                u_choice,
                u_light,
                settings.direct,
                rng,
            );
    }
    let (wi, pdf) = phase.sample_p(wo, sampler.get_2d());
    if !(pdf > 0.0) {
        return None;
    }
    // f / pdf = 1 for exact phase sampling: β is unchanged.
    st.prev = Some(PrevVertex {
        p,
        n: Vec3::ZERO,
        pdf,
    });
    st.bounces += 1;
    roulette(settings, st, sampler)?;
    Some(Ray::new(p, wi, f32::INFINITY).at_time(ray.time))
}

/// A surface vertex with BSDF `bsdf`: direct light with transmittance, then the
/// BSDF-sampled continuation (None: the path ends).
#[allow(clippy::too_many_arguments)]
fn surface_vertex(
    scene: &Scene,
    settings: &PathSettings,
    lights: &LightSampler,
    st: &mut PathState,
    si: &SurfaceInteraction,
    bsdf: &crate::bsdf::Bsdf,
    sampler: &mut impl SampleSource,
    rng: &mut Rng,
) -> Option<Ray> {
    let wo = si.wo;
    let (u_choice, u_light) = (sampler.get_1d(), sampler.get_2d());
    if settings.direct != DirectStrategy::Bsdf
        && bsdf.has_component(ALL & !SPECULAR)
        && !scene.lights.is_empty()
    {
        let view = bsdf.view();
        st.l += st.beta
            * light_sample_media(
                scene,
                lights,
                &Scatterer::Surface(si, &view),
                st.medium,
                u_choice,
                u_light,
                settings.direct,
                rng,
            );
    }
    let bs = bsdf.sample_f(wo, sampler.get_2d())?;
    if bs.f.is_black() || bs.pdf == 0.0 {
        return None;
    }
    st.beta = st.beta * bs.f * (bs.wi.abs_dot(bsdf.geo.frame.z) / bs.pdf);
    st.prev = (!bs.is_specular()).then_some(PrevVertex {
        p: si.p,
        n: bsdf.geo.frame.z,
        pdf: bs.pdf,
    });
    if bs.flags & SPECULAR != 0 && bs.flags & TRANSMISSION != 0 {
        let eta = bsdf.eta;
        st.eta_scale *= if wo.dot(si.n) > 0.0 {
            eta * eta
        } else {
            1.0 / (eta * eta)
        };
    }
    st.medium = scene.medium_after(si, bs.wi, st.medium);
    st.bounces += 1;
    roulette(settings, st, sampler)?;
    Some(si.spawn_ray(bs.wi))
}

/// pbrt-v3's Russian roulette after the fourth bounce (None: the path ends).
fn roulette(
    settings: &PathSettings,
    st: &mut PathState,
    sampler: &mut impl SampleSource,
) -> Option<()> {
    let rr_beta = st.beta * st.eta_scale;
    if rr_beta.max_component() < settings.rr_threshold && st.bounces > 4 {
        let q = (1.0 - rr_beta.max_component()).max(0.05);
        if sampler.get_1d() < q {
            return None;
        }
        st.beta /= 1.0 - q;
    }
    st.beta.is_finite().then_some(())
}
