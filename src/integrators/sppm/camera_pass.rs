//! §4.1 of SPPM.md: the camera pass. One Halton camera sample per pixel per iteration
//! (the iteration is the pixel's sample index); emission at depth 0 and after specular
//! bounces; one-light MIS direct lighting at every vertex (where the path goes on, its
//! BSDF half is the continuation, whose emission is then MIS-weighted); a visible point at
//! the first diffuse vertex (or glossy at the last depth); Russian roulette on the
//! throughput.

use super::volume::VolumePoint;
use super::{PixelState, SppmContext, VisiblePoint};
use crate::bsdf::{Lobe, TransportMode, DIFFUSE, GLOSSY, REFLECTION, TRANSMISSION};
use crate::geometry::Ray;
use crate::geometry::{vec2, Bounds3, Vec2, Vec3};
use crate::integrators::direct::DirectStrategy::{self, Mis};
use crate::integrators::direct::{
    bsdf_at, found_emission, light_sample_mis, sample_one_light, PrevVertex,
};
use crate::integrators::volpath::{light_sample_media, Scatterer};
use crate::materials::TexDiffs;
use crate::media::MediumSample;
use crate::sampling::samplers::HaltonSampler;
use crate::sampling::Rng;
use crate::shapes::NONE;
use crate::spectrum::Rgb;

/// Most consecutive interface (no-material) surfaces a ray passes before it is dropped.
pub const MAX_INTERFACE_CROSSINGS: u32 = 256;

/// A 16×16 (or smaller, at the edges) block of pixels, stored contiguously.
#[derive(Clone, Copy, Debug)]
pub struct Tile {
    /// first column (raster)
    pub x0: usize,
    /// first row (raster)
    pub y0: usize,
    /// width
    pub w: usize,
    /// height
    pub h: usize,
    /// index of the tile's first pixel in the pixel arrays
    pub start: usize,
}

/// Per-tile scratch memory kept across iterations: the lobes of its visible points.
#[derive(Clone, Debug, Default)]
pub struct TileScratch {
    /// lobes, cleared at the start of every iteration (capacity is kept)
    pub lobes: Vec<Lobe>,
}

/// What one tile's camera paths produced, besides the visible points themselves.
#[derive(Clone, Copy, Debug)]
pub struct TileOutput {
    /// pixels that found a visible point
    pub visible_points: usize,
    /// union of the boxes p ± r of the visible points (r: the pixel's current radius)
    pub bounds: Bounds3,
    /// the largest of those radii
    pub max_radius: f32,
    /// camera paths whose light was not finite (dropped)
    pub non_finite: u64,
}

impl Default for TileOutput {
    fn default() -> Self {
        TileOutput {
            visible_points: 0,
            bounds: Bounds3::EMPTY,
            max_radius: 0.0,
            non_finite: 0,
        }
    }
}

impl TileOutput {
    /// Counts a visible point at `p` of throughput `beta` whose pixel's radius is `r` (one
    /// that carries nothing is stored but neither counted nor bounded).
    #[inline]
    fn add_visible_point(&mut self, p: Vec3, beta: Rgb, r: f32) {
        if !beta.is_black() {
            self.visible_points += 1;
            self.bounds = self
                .bounds
                .union_point(p - Vec3::splat(r))
                .union_point(p + Vec3::splat(r));
            self.max_radius = self.max_radius.max(r);
        }
    }

    /// The output of two tiles together.
    pub fn merge(self, o: TileOutput) -> TileOutput {
        TileOutput {
            visible_points: self.visible_points + o.visible_points,
            bounds: self.bounds.union(o.bounds),
            max_radius: self.max_radius.max(o.max_radius),
            non_finite: self.non_finite + o.non_finite,
        }
    }
}

/// A pixel's camera ray of an iteration: the ray, its weight and, when some texture filters by
/// ray differentials, the ray with its offsets.
type PixelRay = (Ray, f32, Option<crate::camera::CameraRay>);

/// Starts pixel (`px`, `py`)'s sample of `iteration` and draws its film position (raster).
#[inline(always)]
fn film_position(sampler: &mut HaltonSampler, px: usize, py: usize, iteration: u32) -> Vec2 {
    sampler.start_pixel_sample([px as i32, py as i32], iteration);
    let film = sampler.get_pixel_2d();
    vec2(px as f32 + film[0], py as f32 + film[1])
}

/// Where a tile's camera rays come from: [`camera_ray`], or a pinhole camera's closed form
/// where nothing else (motion, a lens, ray differentials) is needed. The tile's loop is
/// compiled once for each: with one loop for both, the two rays met in a stack slot that the
/// closed form wrote in pieces and the loop read whole, a store-forwarding stall per ray
/// (a tenth of the camera pass's own samples in killeroo-simple).
trait RaySource: Copy {
    /// Pixel (`px`, `py`)'s camera ray of this iteration, as [`camera_ray`] gives it.
    fn ray(
        self,
        scene: &crate::scene::Scene,
        sampler: &mut HaltonSampler,
        px: usize,
        py: usize,
        iteration: u32,
    ) -> Option<PixelRay>;
}

/// Any camera ([`camera_ray`]).
#[derive(Clone, Copy)]
struct AnyCamera;

impl RaySource for AnyCamera {
    #[inline(always)]
    fn ray(
        self,
        scene: &crate::scene::Scene,
        sampler: &mut HaltonSampler,
        px: usize,
        py: usize,
        iteration: u32,
    ) -> Option<PixelRay> {
        camera_ray(scene, sampler, px, py, iteration)
    }
}

/// A pinhole camera that needs no time, lens sample or differentials: the same samples
/// drawn and the same ray as [`camera_ray`] gives.
#[derive(Clone, Copy)]
struct PlainPinhole<'a>(&'a crate::camera::Pinhole);

impl RaySource for PlainPinhole<'_> {
    #[inline(always)]
    fn ray(
        self,
        _scene: &crate::scene::Scene,
        sampler: &mut HaltonSampler,
        px: usize,
        py: usize,
        iteration: u32,
    ) -> Option<PixelRay> {
        let p_film = film_position(sampler, px, py, iteration);
        Some((self.0.ray(p_film), 1.0, None))
    }
}

/// Trace one iteration's camera paths for one tile. Nothing but `vps` and `scratch` is
/// written: each pixel's emitted and direct light goes into its visible point's `ld`, which
/// the statistics update adds to the pixel (so an iteration that is abandoned leaves no trace).
#[allow(clippy::too_many_arguments)]
pub fn trace_tile(
    ctx: &SppmContext<'_>,
    iteration: u32,
    tile: &Tile,
    tile_index: u32,
    sampler: &mut HaltonSampler,
    scratch: &mut TileScratch,
    pixels: &[PixelState],
    vps: &mut [VisiblePoint],
    vvps: &mut [VolumePoint],
) -> TileOutput {
    let scene = ctx.scene;
    let cam = &scene.camera;
    // What `camera_ray` needs beyond the film sample: a time, a lens sample, differentials.
    let needs_more = scene.has_motion
        || cam.needs_lens_sample()
        || (scene.needs_differentials && cam.lens_system.is_none());
    let out = TileIo {
        ctx,
        iteration,
        tile,
        tile_index,
        pixels,
    };
    match cam.pinhole().filter(|_| !needs_more) {
        Some(ph) => out.trace(PlainPinhole(ph), sampler, scratch, vps, vvps),
        None => out.trace(AnyCamera, sampler, scratch, vps, vvps),
    }
}

/// What [`trace_tile`] reads.
struct TileIo<'a, 'b> {
    ctx: &'a SppmContext<'b>,
    iteration: u32,
    tile: &'a Tile,
    tile_index: u32,
    pixels: &'a [PixelState],
}

impl TileIo<'_, '_> {
    /// [`trace_tile`] with the rays of `rays`.
    fn trace<R: RaySource>(
        &self,
        rays: R,
        sampler: &mut HaltonSampler,
        scratch: &mut TileScratch,
        vps: &mut [VisiblePoint],
        vvps: &mut [VolumePoint],
    ) -> TileOutput {
        let (ctx, iteration, tile, tile_index, pixels) = (
            self.ctx,
            self.iteration,
            self.tile,
            self.tile_index,
            self.pixels,
        );
        let _flush = crate::integrators::fpenv::FlushDenormals::new();
        let scene = ctx.scene;
        let max_depth = ctx.settings.max_depth;
        let lights = &ctx.direct_lights;
        let (spread_angle, spread_offset) = scene.camera.pixel_spread();
        scratch.lobes.clear();
        let mut out = TileOutput::default();
        let mut bsdf = crate::bsdf::Bsdf::empty(TransportMode::Radiance);
        for ty in 0..tile.h {
            for tx in 0..tile.w {
                let k = ty * tile.w + tx;
                let (px, py) = (tile.x0 + tx, tile.y0 + ty);
                let Some((mut ray, weight, cam_ray)) = rays.ray(scene, sampler, px, py, iteration)
                else {
                    vps[k] = VisiblePoint::default();
                    continue;
                };
                let mut beta = Rgb::splat(weight);
                let mut ld = Rgb::BLACK;
                let mut specular_bounce = false;
                let mut prev: Option<PrevVertex> = None;
                let mut depth = 0u32;
                let mut crossings = 0u32;
                let mut path_len = 0.0f32;
                vps[k] = VisiblePoint::default();
                let media = scene.has_media();
                let mut medium = scene.camera_medium;
                let mut rng = media.then(|| pixel_rng(ctx, px, py, iteration));
                if media {
                    vvps[k] = VolumePoint::default();
                }
                while depth < max_depth {
                    let hit = scene.intersect(&ray);
                    if let (true, Some(rng)) = (medium != NONE, rng.as_mut()) {
                        let t_end = hit.as_ref().map_or(f32::INFINITY, |si| si.t);
                        let seg = Segment {
                            medium,
                            ray: &ray,
                            t_end,
                            depth,
                        };
                        if !seg.trace(ctx, &mut beta, &mut ld, sampler, rng, &mut vvps[k]) {
                            break;
                        }
                    }
                    // Emission the path finds: at full weight from the camera and after specular
                    // bounces, MIS-weighted after a bounce that took the BSDF half of a
                    // vertex's direct lighting (`prev`).
                    let sees_emission = depth == 0 || specular_bounce || prev.is_some();
                    let Some(si) = hit.as_ref() else {
                        if sees_emission {
                            ld += beta
                                * found_emission(scene, lights, Mis, &ray, None, prev.as_ref());
                        }
                        break;
                    };
                    path_len += si.t * ray.d.length();
                    let diffs = match &cam_ray {
                        Some(c) if depth == 0 && crossings == 0 => {
                            TexDiffs::at(si, c, ctx.diff_scale)
                        }
                        _ => None,
                    };
                    if !bsdf_at(
                        scene,
                        si,
                        TransportMode::Radiance,
                        diffs.as_ref(),
                        &mut bsdf,
                    ) {
                        crossings += 1;
                        if crossings > MAX_INTERFACE_CROSSINGS {
                            break;
                        }
                        medium = scene.medium_after(si, ray.d, medium);
                        ray = si.spawn_ray(ray.d);
                        continue;
                    }
                    let wo = si.wo;
                    if sees_emission {
                        ld += beta
                            * found_emission(scene, lights, Mis, &ray, Some(si), prev.as_ref());
                    }
                    let is_diffuse = bsdf.has_component(DIFFUSE | REFLECTION | TRANSMISSION);
                    let ends = is_diffuse || depth + 1 >= max_depth;
                    if let Some(u) = DirectSamples::draw(sampler, rng.is_some(), ends, &bsdf, scene)
                    {
                        ld += beta
                            * match rng.as_mut() {
                                // In media: a light sample with the transmittance to the light.
                                Some(rng) => light_sample_media(
                                    scene,
                                    lights,
                                    &Scatterer::Surface(si, &bsdf.view()),
                                    medium,
                                    u.choice,
                                    u.light,
                                    DirectStrategy::Light,
                                    rng,
                                ),
                                None => surface_direct(scene, lights, si, &bsdf, ends, &u),
                            };
                    }
                    if is_diffuse
                        || (depth == max_depth - 1
                            && bsdf.has_component(GLOSSY | REFLECTION | TRANSMISSION))
                    {
                        let start = scratch.lobes.len() as u32;
                        scratch.lobes.extend_from_slice(bsdf.lobes());
                        vps[k] = VisiblePoint {
                            p: si.p,
                            wo,
                            beta,
                            geo: bsdf.geo,
                            lobe_start: start,
                            lobe_count: bsdf.lobes().len() as u32,
                            tile: tile_index,
                            footprint: spread_offset + spread_angle * path_len,
                            ld: Rgb::BLACK,
                        };
                        out.add_visible_point(si.p, beta, pixels[k].stats.radius);
                        break;
                    }
                    if depth + 1 < max_depth {
                        let u = sampler.get_2d();
                        let Some(bs) = bsdf.sample_f(wo, u) else {
                            break;
                        };
                        if bs.f.is_black() || bs.pdf == 0.0 {
                            break;
                        }
                        specular_bounce = bs.is_specular();
                        // Outside media the BSDF half of this vertex's direct lighting is the
                        // continuation itself (see `surface_direct`).
                        prev = (rng.is_none() && !specular_bounce).then_some(PrevVertex {
                            p: si.p,
                            n: bsdf.geo.frame.z,
                            pdf: bs.pdf,
                        });
                        beta = beta * bs.f * (bs.wi.abs_dot(bsdf.geo.frame.z) / bs.pdf);
                        let lum = beta.luminance();
                        if lum < 0.25 {
                            let continue_prob = lum.min(1.0);
                            if sampler.get_1d() > continue_prob || continue_prob <= 0.0 {
                                break;
                            }
                            beta /= continue_prob;
                        }
                        if !beta.is_finite() {
                            break;
                        }
                        medium = scene.medium_after(si, bs.wi, medium);
                        ray = si.spawn_ray(bs.wi);
                    }
                    depth += 1;
                }
                // The last guard: a non-finite sample is dropped and counted.
                if ld.is_finite() {
                    vps[k].ld = ld;
                } else {
                    out.non_finite += 1;
                }
            }
        }
        out
    }
}

/// Pixel (`px`, `py`)'s camera ray of this iteration: the ray, its weight and, when some
/// texture filters by ray differentials, the ray with its offsets; None where the camera
/// has no ray for the sample. Starts the pixel's sample and draws the film position, the
/// time (only when something moves: each pixel's own, from its sample of this iteration, as
/// pbrt-v3) and the lens position (a pinhole needs none).
#[inline(always)]
fn camera_ray(
    scene: &crate::scene::Scene,
    sampler: &mut HaltonSampler,
    px: usize,
    py: usize,
    iteration: u32,
) -> Option<PixelRay> {
    let p_film = film_position(sampler, px, py, iteration);
    let time = scene
        .has_motion
        .then(|| scene.camera.time(sampler.get_1d()));
    let lens = if scene.camera.needs_lens_sample() {
        sampler.get_2d()
    } else {
        [0.5, 0.5]
    };
    // Offset rays for texture filtering, only when some texture can use them.
    let cam_ray = if scene.needs_differentials && scene.camera.lens_system.is_none() {
        Some(scene.camera.generate_ray(p_film, lens))
    } else {
        None
    };
    let cam_ray = match (cam_ray, time) {
        (Some(c), Some(t)) => Some(scene.camera.retime_all(c, t)),
        (c, _) => c,
    };
    let (ray, weight) = match &cam_ray {
        Some(c) => (c.ray, 1.0),
        None => {
            let (r, w) = scene.camera.generate_ray_weighted(p_film, lens)?;
            (time.map_or(r, |t| scene.camera.retime(r, t)), w)
        }
    };
    Some((ray, weight, cam_ray))
}

/// The sample values of one vertex's direct lighting.
struct DirectSamples {
    choice: f32,
    light: [f32; 2],
    scatter: [f32; 2],
}

impl DirectSamples {
    /// The five dimensions of a vertex's direct lighting, or `None` where outside media
    /// the vertex sees no light directly (a purely specular BSDF, or no light in the
    /// scene). Only the dimensions that the vertex uses are computed (the rest are skipped,
    /// so every later dimension is the same): the BSDF sample only where both halves of MIS
    /// are sampled here (a surface vertex where the path `ends`).
    #[inline]
    fn draw(
        sampler: &mut HaltonSampler,
        media: bool,
        ends: bool,
        bsdf: &crate::bsdf::Bsdf,
        scene: &crate::scene::Scene,
    ) -> Option<DirectSamples> {
        let lit = media
            || (bsdf.has_component(crate::bsdf::ALL & !crate::bsdf::SPECULAR)
                && !scene.lights.is_empty());
        if !lit {
            sampler.skip(5);
            return None;
        }
        let choice = sampler.get_1d();
        let light = sampler.get_2d();
        let scatter = if ends && !media {
            sampler.get_2d()
        } else {
            sampler.skip(2);
            [0.0; 2]
        };
        Some(DirectSamples {
            choice,
            light,
            scatter,
        })
    }
}

/// Direct lighting at a surface vertex outside media. Where the path `ends` (a visible point,
/// or the last depth) both halves of MIS are sampled here ([`sample_one_light`]); where it goes
/// on, only the light sample is, weighted against the continuation's density, and the
/// continuation's own BSDF sample is the other half (emission it finds is weighted by
/// [`found_emission`]): the same estimate in expectation, for one ray fewer per vertex. Only
/// for a vertex that sees light directly ([`DirectSamples::draw`]).
fn surface_direct(
    scene: &crate::scene::Scene,
    lights: &crate::lights::sampler::LightSampler,
    si: &crate::shapes::SurfaceInteraction,
    bsdf: &crate::bsdf::Bsdf,
    ends: bool,
    u: &DirectSamples,
) -> Rgb {
    let view = bsdf.view();
    if ends {
        sample_one_light(scene, lights, si, &view, u.choice, u.light, u.scatter)
    } else {
        light_sample_mis(scene, lights, si, &view, u.choice, u.light, Mis)
    }
}

/// The media's random numbers for pixel (px, py) in `iteration` (their count is unbounded,
/// so they come from a stream of their own, seeded by the pixel, the iteration and the seed).
fn pixel_rng(ctx: &SppmContext<'_>, px: usize, py: usize, iteration: u32) -> Rng {
    use crate::sampling::samplers::mix64;
    let key = ((py as u64) << 40) ^ ((px as u64) << 20) ^ u64::from(iteration);
    Rng::new(mix64(
        key ^ mix64(ctx.settings.seed.wrapping_add(0x006d_6564_6961)),
    ))
}

/// A camera ray's segment through a medium, up to the surface it hits at `t_end`.
struct Segment<'a> {
    medium: u32,
    ray: &'a Ray,
    t_end: f32,
    depth: u32,
}

impl Segment<'_> {
    /// Samples the segment: passing through scales β (true: go on to the surface);
    /// a scattering event adds its direct light (a light sample through the phase
    /// function, with the transmittance to the light) and records the pixel's volume
    /// visible point there (false: the path ends, as at a surface visible point).
    fn trace(
        &self,
        ctx: &SppmContext<'_>,
        beta: &mut Rgb,
        ld: &mut Rgb,
        sampler: &mut HaltonSampler,
        rng: &mut Rng,
        vvp: &mut VolumePoint,
    ) -> bool {
        let scene = ctx.scene;
        let medium = &scene.media[self.medium as usize];
        match medium.sample(self.ray, self.t_end, rng) {
            MediumSample::Absorbed => false,
            MediumSample::Pass { weight } => {
                *beta *= weight;
                !beta.is_black()
            }
            MediumSample::Scatter { p, weight, .. } => {
                *beta *= weight;
                let wo = -self.ray.d.normalize();
                let phase = medium.phase();
                let (u_choice, u_light) = (sampler.get_1d(), sampler.get_2d());
                let at = Scatterer::Medium { p, wo, phase };
                *ld += *beta
                    * light_sample_media(
                        scene,
                        &ctx.direct_lights,
                        &at,
                        self.medium,
                        u_choice,
                        u_light,
                        DirectStrategy::Light,
                        rng,
                    );
                if self.depth < ctx.settings.max_depth && beta.is_finite() {
                    *vvp = VolumePoint {
                        p,
                        wo,
                        beta: *beta,
                        g: phase.g,
                    };
                }
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pinhole shortcut draws the same samples and gives the same rays as the general
    /// camera ray, bit for bit (and is not taken where a lens needs samples).
    #[test]
    fn plain_pinhole_rays_are_the_camera_rays() {
        let text = r#"LookAt 0.3 0.2 5  0 0.1 0  0 1 0
            Camera "perspective" "float fov" [37]
            Film "image" "integer xresolution" [40] "integer yresolution" [30]
            WorldBegin
            Shape "sphere" "float radius" [1]
            WorldEnd"#;
        let dir = std::env::temp_dir();
        let scene = crate::scene::load_str(text, "pinhole.pbrt", &dir).unwrap();
        let ph = scene.camera.pinhole().expect("a pinhole camera");
        assert!(!scene.camera.needs_lens_sample() && !scene.has_motion);
        let mut a = HaltonSampler::new(8, [40, 30], 0);
        let mut b = a.clone();
        for iteration in 0..3 {
            for (px, py) in [(0, 0), (17, 3), (39, 29), (5, 22)] {
                let (ra, wa, ca) = camera_ray(&scene, &mut a, px, py, iteration).unwrap();
                let (rb, wb, cb) = PlainPinhole(ph)
                    .ray(&scene, &mut b, px, py, iteration)
                    .unwrap();
                assert_eq!(format!("{ra:?} {wa}"), format!("{rb:?} {wb}"));
                assert!(ca.is_none() && cb.is_none());
                // The next dimension is the same in both: as many were drawn.
                assert_eq!(a.get_1d(), b.get_1d());
            }
        }
        let lens = text.replace(
            "\"float fov\" [37]",
            "\"float fov\" [37] \"float lensradius\" [0.1]",
        );
        let thin = crate::scene::load_str(&lens, "lens.pbrt", &dir).unwrap();
        assert!(thin.camera.pinhole().is_none());
    }
}
