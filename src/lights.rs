//! Lights: radiance sampling for direct lighting, emission sampling for photons, and power.
//!
//! | scene syntax | parameters (defaults) |
//! |---|---|
//! | `LightSource "point"` | `I` (1), `from` (0 0 0), `scale` (1) |
//! | `LightSource "spot"` | `I` (1), `from` (0 0 0), `to` (0 0 1), `coneangle` (30), `conedeltaangle` (5), `scale` |
//! | `LightSource "distant"` | `L` (1), `from` (0 0 0), `to` (0 0 1), `scale` |
//! | `LightSource "infinite"` | `L` (1), `scale`, `mapname` (an environment map, later issue) |
//! | `LightSource "goniometric"` | `I` (1), `scale`, `mapname` (an image of intensity over (φ, θ)) |
//! | `LightSource "projection"` | `I` (1), `scale`, `fov` (45), `mapname` (the projected image) |
//! | `AreaLightSource "diffuse"` (or `"area"`) | `L` (1), `twosided` (false), `scale` (1) |

use crate::accel::Geometry;
use crate::geometry::{
    coordinate_system, spherical_direction, spherical_phi, spherical_theta, vec3, Bounds3, Frame,
    Ray, Transform, Vec3, INV_4PI, PI,
};
use crate::sampling::{
    concentric_sample_disk, cosine_hemisphere_pdf, cosine_sample_hemisphere, uniform_cone_pdf,
    uniform_sample_cone, uniform_sample_sphere, Distribution2D, ONE_MINUS_EPSILON,
};
use crate::shapes::SurfaceInteraction;
use crate::spectrum::Rgb;

/// The shape an area light sits on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AreaShape {
    /// triangle `tri` of mesh `mesh`
    Triangle {
        /// mesh
        mesh: u32,
        /// triangle
        tri: u32,
        /// the oriented normal when it is the same at every point of the triangle
        /// ([`TriangleMesh::constant_oriented_normal`]), so that samples need not derive it
        normal: Option<Vec3>,
    },
    /// a quadric
    Quadric(u32),
}

/// An environment map for the infinite light: a lat-long image with its sampling
/// distribution (a constant `L` is a 1×1 map).
#[derive(Clone, Debug)]
pub struct EnvMap {
    /// width
    pub width: usize,
    /// height
    pub height: usize,
    /// texels, row-major, top row (θ = 0) first
    pub texels: Vec<Rgb>,
    distrib: Distribution2D,
    /// the radiance of every direction when all texels are equal (`"rgb L"` without a map):
    /// such a map is sampled uniformly over the sphere, which is exact for it, instead of by
    /// its lat-long distribution, which would put as many samples on a sliver of sky at a
    /// pole as on a band of the same height at the horizon (and costs an `atan2` and an
    /// `acos` per density)
    constant: Option<Rgb>,
}

impl EnvMap {
    /// Build from texels (each scaled already); the density follows luminance · sin θ.
    pub fn new(width: usize, height: usize, texels: Vec<Rgb>) -> EnvMap {
        let mut f = vec![0.0f32; width * height];
        for v in 0..height {
            let sin_theta = (PI * (v as f32 + 0.5) / height as f32).sin();
            for u in 0..width {
                f[v * width + u] = texels[v * width + u].luminance().max(0.0) * sin_theta;
            }
        }
        let constant = texels
            .split_first()
            .and_then(|(&t0, rest)| rest.iter().all(|t| *t == t0).then_some(t0));
        EnvMap {
            width,
            height,
            distrib: Distribution2D::new(&f, width, height),
            texels,
            constant,
        }
    }

    /// A direction in the map's own space for `u`, with its radiance and its solid-angle
    /// density (None where the density is zero).
    #[inline]
    fn sample_dir(&self, u: [f32; 2]) -> Option<(Vec3, Rgb, f32)> {
        if let Some(c) = self.constant {
            return Some((uniform_sample_sphere(u), c, INV_4PI));
        }
        let (uv, map_pdf) = self.distrib.sample_continuous(u);
        if map_pdf == 0.0 {
            return None;
        }
        let theta = uv[1] * PI;
        let phi = uv[0] * 2.0 * PI;
        let (st, ct) = theta.sin_cos();
        if st == 0.0 {
            return None;
        }
        let w = spherical_direction(st, ct, phi);
        Some((w, self.lookup(uv[0], uv[1]), map_pdf / (2.0 * PI * PI * st)))
    }

    /// The solid-angle density with which [`Self::sample_dir`] picks the unit direction `w`
    /// (map space).
    #[inline]
    fn pdf_dir(&self, w: Vec3) -> f32 {
        if self.constant.is_some() {
            return INV_4PI;
        }
        let theta = spherical_theta(w);
        let st = theta.sin();
        if st == 0.0 {
            return 0.0;
        }
        self.distrib
            .pdf([spherical_phi(w) / (2.0 * PI), theta / PI])
            / (2.0 * PI * PI * st)
    }

    /// Radiance from the map-space direction `d` (any length).
    #[inline]
    fn radiance(&self, d: Vec3) -> Rgb {
        if let Some(c) = self.constant {
            return c;
        }
        let w = d.normalize();
        self.lookup(spherical_phi(w) / (2.0 * PI), spherical_theta(w) / PI)
    }

    /// Bilinear lookup at (u, v) ∈ [0,1]² (u wraps, v clamps).
    pub fn lookup(&self, u: f32, v: f32) -> Rgb {
        if self.width == 1 && self.height == 1 {
            return self.texels[0];
        }
        let x = u * self.width as f32 - 0.5;
        let y = v * self.height as f32 - 0.5;
        let x0 = x.floor();
        let y0 = y.floor();
        let (dx, dy) = (x - x0, y - y0);
        let tex = |xi: i64, yi: i64| {
            let xi = xi.rem_euclid(self.width as i64) as usize;
            let yi = yi.clamp(0, self.height as i64 - 1) as usize;
            self.texels[yi * self.width + xi]
        };
        let (x0, y0) = (x0 as i64, y0 as i64);
        tex(x0, y0) * ((1.0 - dx) * (1.0 - dy))
            + tex(x0 + 1, y0) * (dx * (1.0 - dy))
            + tex(x0, y0 + 1) * ((1.0 - dx) * dy)
            + tex(x0 + 1, y0 + 1) * (dx * dy)
    }

    /// Mean texel value weighted by solid angle.
    pub fn average(&self) -> Rgb {
        let mut s = Rgb::BLACK;
        let mut w = 0.0;
        for v in 0..self.height {
            let st = (PI * (v as f32 + 0.5) / self.height as f32).sin();
            for u in 0..self.width {
                s += self.texels[v * self.width + u] * st;
                w += st;
            }
        }
        if w > 0.0 {
            s / w
        } else {
            Rgb::BLACK
        }
    }
}

/// A light.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // lights are few and not on a per-ray copy path
pub enum Light {
    /// isotropic point light
    Point {
        /// position
        p: Vec3,
        /// intensity
        i: Rgb,
    },
    /// spotlight with smooth falloff
    Spot {
        /// position
        p: Vec3,
        /// frame whose z is the cone axis
        frame: Frame,
        /// intensity
        i: Rgb,
        /// cos of the total cone half-angle
        cos_total: f32,
        /// cos of the angle where falloff starts
        cos_falloff: f32,
    },
    /// directional light
    Distant {
        /// unit direction towards the light
        w: Vec3,
        /// radiance
        l: Rgb,
        /// scene bounding sphere centre
        center: Vec3,
        /// scene bounding sphere radius
        radius: f32,
    },
    /// diffuse emitter on a shape
    Area {
        /// the shape
        shape: AreaShape,
        /// emitted radiance
        l: Rgb,
        /// emits on both sides
        two_sided: bool,
        /// world-space area of the shape
        area: f32,
    },
    /// a point light whose intensity varies with direction through an image (pbrt's
    /// `goniometric` and `projection` lights)
    PointMap {
        /// position
        p: Vec3,
        /// world to light (rotation)
        to_light: Transform,
        /// light to world
        to_world: Transform,
        /// intensity scale
        i: Rgb,
        /// how a direction finds its image coordinates
        kind: PointMapKind,
        /// the image (none: constant 1)
        map: Option<Box<EnvMap>>,
        /// emitted power (numerically integrated)
        power: Rgb,
    },
    /// environment light
    Infinite {
        /// radiance map (scale applied)
        map: Box<EnvMap>,
        /// light to world
        to_world: Transform,
        /// world to light
        to_light: Transform,
        /// scene bounding sphere centre
        center: Vec3,
        /// scene bounding sphere radius
        radius: f32,
    },
}

/// How a [`Light::PointMap`] maps directions to its image.
#[derive(Clone, Copy, Debug)]
pub enum PointMapKind {
    /// (φ/2π, θ/π) of the light-space direction with y and z swapped (pbrt-v3)
    Goniometric,
    /// a perspective projection of the image through the light's +z
    Projection {
        /// tan of half the field of view
        tan_half: f32,
        /// screen window [x0, x1, y0, y1] at unit distance
        screen: [f32; 4],
        /// cos of the half-angle of the cone around the screen window
        cos_total: f32,
    },
}

impl PointMapKind {
    /// Image (u, v) of a unit light-space direction, or None outside the image.
    fn uv(&self, w: Vec3) -> Option<[f32; 2]> {
        match *self {
            PointMapKind::Goniometric => {
                let wp = vec3(w.x, w.z, w.y);
                Some([spherical_phi(wp) / (2.0 * PI), spherical_theta(wp) / PI])
            }
            PointMapKind::Projection {
                tan_half, screen, ..
            } => {
                if w.z < 1e-3 {
                    return None;
                }
                let x = w.x / (w.z * tan_half);
                let y = w.y / (w.z * tan_half);
                if x < screen[0] || x > screen[1] || y < screen[2] || y > screen[3] {
                    return None;
                }
                Some([
                    (x - screen[0]) / (screen[1] - screen[0]),
                    (y - screen[2]) / (screen[3] - screen[2]),
                ])
            }
        }
    }
}

/// Builds a goniometric or projection light and integrates its power.
pub fn point_map_light(
    to_world: Transform,
    i: Rgb,
    kind: PointMapKind,
    map: Option<EnvMap>,
) -> Light {
    let to_light = to_world.inverse();
    let p = to_world.point(Vec3::ZERO);
    let map = map.map(Box::new);
    let value = |w: Vec3| -> Rgb {
        match kind.uv(w) {
            Some([u, v]) => match &map {
                Some(m) => m.lookup(u, v),
                None => Rgb::WHITE,
            },
            None => Rgb::BLACK,
        }
    };
    // ∫ value dω over the sphere (goniometric) or the cone (projection), midpoint rule.
    let (n, cos_min) = match kind {
        PointMapKind::Goniometric => (512usize, -1.0f32),
        PointMapKind::Projection { cos_total, .. } => (512usize, cos_total),
    };
    let mut sum = Rgb::BLACK;
    for a in 0..n {
        let ct = cos_min + (1.0 - cos_min) * (a as f32 + 0.5) / n as f32;
        let st = (1.0 - ct * ct).max(0.0).sqrt();
        for b in 0..n {
            let phi = 2.0 * PI * (b as f32 + 0.5) / n as f32;
            sum += value(spherical_direction(st, ct, phi));
        }
    }
    let solid = 2.0 * PI * (1.0 - cos_min);
    let power = i * sum * (solid / (n * n) as f32);
    Light::PointMap {
        p,
        to_light,
        to_world,
        i,
        kind,
        map,
        power,
    }
}

/// A radiance sample towards a light.
#[derive(Clone, Copy, Debug)]
pub struct LiSample {
    /// unit direction from the reference point to the light
    pub wi: Vec3,
    /// incident radiance (intensity / d² for point lights)
    pub li: Rgb,
    /// solid-angle density (1 for delta lights)
    pub pdf: f32,
    /// point on the light (far away for directional ones)
    pub p: Vec3,
    /// its error bound
    pub p_error: Vec3,
    /// its normal (zero for point-like lights)
    pub n: Vec3,
}

/// An emitted ray sample.
#[derive(Clone, Copy, Debug)]
pub struct LeSample {
    /// the ray
    pub ray: Ray,
    /// normal at the origin (the ray direction for point-like lights)
    pub n: Vec3,
    /// density of the origin (area measure, or 1 for delta positions)
    pub pdf_pos: f32,
    /// density of the direction (solid angle, or 1 for delta directions)
    pub pdf_dir: f32,
    /// emitted radiance
    pub le: Rgb,
}

fn smooth_falloff(cos_theta: f32, cos_total: f32, cos_falloff: f32) -> f32 {
    if cos_theta < cos_total {
        return 0.0;
    }
    if cos_theta >= cos_falloff {
        return 1.0;
    }
    let delta = (cos_theta - cos_total) / (cos_falloff - cos_total);
    (delta * delta) * (delta * delta)
}

impl Light {
    /// A spotlight from pbrt parameters (angles in degrees).
    pub fn spot(
        to_world: &Transform,
        from: Vec3,
        to: Vec3,
        i: Rgb,
        cone_angle: f32,
        cone_delta: f32,
    ) -> Light {
        let p = to_world.point(from);
        let axis = to_world.vector(to - from).normalize();
        let axis = if axis.length_squared() > 0.0 {
            axis
        } else {
            vec3(0.0, 0.0, 1.0)
        };
        Light::Spot {
            p,
            frame: Frame::from_z(axis),
            i,
            cos_total: cone_angle.to_radians().cos(),
            cos_falloff: (cone_angle - cone_delta).to_radians().cos(),
        }
    }

    /// An infinite light; `map` holds texels already multiplied by L and scale.
    pub fn infinite(to_world: Transform, map: EnvMap) -> Light {
        Light::Infinite {
            map: Box::new(map),
            to_light: to_world.inverse(),
            to_world,
            center: Vec3::ZERO,
            radius: 0.0,
        }
    }

    /// Intensity of a point-map light in world direction `w` (unit) from the light.
    fn point_map_intensity(&self, w: Vec3) -> Rgb {
        match self {
            Light::PointMap {
                to_light,
                i,
                kind,
                map,
                ..
            } => {
                let wl = to_light.vector(w).normalize();
                match kind.uv(wl) {
                    Some([u, v]) => match map {
                        Some(m) => *i * m.lookup(u, v),
                        None => *i,
                    },
                    None => Rgb::BLACK,
                }
            }
            _ => Rgb::BLACK,
        }
    }

    /// Tell scene-sized lights the scene's bounds.
    pub fn preprocess(&mut self, bounds: &Bounds3) {
        let (c, r) = bounds.bounding_sphere();
        let r = if r > 0.0 && r.is_finite() { r } else { 1.0 };
        match self {
            Light::Distant { center, radius, .. } | Light::Infinite { center, radius, .. } => {
                *center = c;
                *radius = r;
            }
            _ => {}
        }
    }

    /// True for lights with a delta position or direction (cannot be hit by rays).
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. }
                | Light::Spot { .. }
                | Light::Distant { .. }
                | Light::PointMap { .. }
        )
    }

    /// True for the environment light.
    pub fn is_infinite(&self) -> bool {
        matches!(self, Light::Infinite { .. })
    }

    /// Total emitted power (flux): the mean photon weight of [`Self::sample_le`].
    pub fn power(&self) -> Rgb {
        match self {
            Light::Point { i, .. } => *i * (4.0 * PI),
            // The exact integral of the falloff: full intensity inside the inner cone, then
            // ((cos θ − cos_total)/(cos_falloff − cos_total))⁴ (pbrt-v3 uses an approximation;
            // power only steers light selection, and the exact value makes it equal the mean
            // photon weight).
            Light::Spot {
                i,
                cos_total,
                cos_falloff,
                ..
            } => *i * (2.0 * PI * ((1.0 - cos_falloff) + (cos_falloff - cos_total) / 5.0)),
            Light::Distant { l, radius, .. } => *l * (PI * radius * radius),
            Light::Area {
                l, two_sided, area, ..
            } => *l * (area * PI * if *two_sided { 2.0 } else { 1.0 }),
            // Flux through the disk that photons start on: π R² ∫ L dω (pbrt-v3 omits the
            // 4π of the solid-angle integral).
            Light::Infinite { map, radius, .. } => {
                map.average() * (4.0 * PI * PI * radius * radius)
            }
            Light::PointMap { power, .. } => *power,
        }
    }

    /// The power by which pbrt-v3 chooses among lights (its `Power()`): the exact flux for
    /// most lights, but π r² L for infinite lights (without the 4π of the solid angle) and
    /// its approximation of the spotlight's falloff. Photons start from this distribution;
    /// their weights always use the probability actually used, so only noise depends on it.
    pub fn selection_power(&self) -> Rgb {
        match self {
            Light::Infinite { map, radius, .. } => map.average() * (PI * radius * radius),
            Light::Spot {
                i,
                cos_total,
                cos_falloff,
                ..
            } => *i * (2.0 * PI * (1.0 - 0.5 * (cos_falloff + cos_total))),
            _ => self.power(),
        }
    }

    /// Emitted radiance of an area light at a point with normal `n`, in direction `w`.
    #[inline]
    pub fn l(&self, n: Vec3, w: Vec3) -> Rgb {
        match self {
            Light::Area { l, two_sided, .. } => {
                if *two_sided || n.dot(w) > 0.0 {
                    *l
                } else {
                    Rgb::BLACK
                }
            }
            _ => Rgb::BLACK,
        }
    }

    /// Radiance arriving along a ray that escapes the scene (infinite lights only).
    #[inline]
    pub fn le(&self, ray: &Ray) -> Rgb {
        match self {
            Light::Infinite { map, to_light, .. } => map.radiance(to_light.vector(ray.d)),
            _ => Rgb::BLACK,
        }
    }

    /// A uniform area sample of the shape (`area` its area).
    fn sample_area_shape(
        geo: &Geometry,
        shape: AreaShape,
        area: f32,
        u: [f32; 2],
    ) -> (Vec3, Vec3, Vec3, f32) {
        match shape {
            AreaShape::Triangle { mesh, tri, normal } => {
                geo.meshes[mesh as usize].sample_with(tri as usize, u, normal, area)
            }
            AreaShape::Quadric(q) => {
                let s = geo.quadrics[q as usize].sample_area(u);
                (s.p, s.p_error, s.n, s.pdf)
            }
        }
    }

    /// What this light can deliver where, for the light BVH (None: unbounded, i.e. infinite
    /// and distant lights).
    pub fn bounds(&self, geo: &Geometry) -> Option<sampler::LightBounds> {
        use sampler::LightBounds;
        let omni = |bounds: Bounds3, phi: f32| LightBounds {
            bounds,
            phi,
            w: vec3(0.0, 0.0, 1.0),
            cos_theta_o: -1.0,
            cos_theta_e: 0.0,
            two_sided: false,
        };
        let weight = |c: Rgb| c.max_component().max(0.0);
        match self {
            Light::Distant { .. } | Light::Infinite { .. } => None,
            Light::Point { p, i } => Some(omni(Bounds3::point(*p), weight(*i))),
            Light::Spot {
                p,
                frame,
                i,
                cos_total,
                cos_falloff,
            } => {
                let theta_o = cos_falloff.clamp(-1.0, 1.0).acos();
                let theta_total = cos_total.clamp(-1.0, 1.0).acos();
                Some(LightBounds {
                    bounds: Bounds3::point(*p),
                    phi: weight(*i),
                    w: frame.z,
                    cos_theta_o: *cos_falloff,
                    cos_theta_e: (theta_total - theta_o).max(0.0).cos(),
                    two_sided: false,
                })
            }
            Light::PointMap {
                p,
                to_world,
                kind,
                power,
                ..
            } => match kind {
                PointMapKind::Goniometric => {
                    Some(omni(Bounds3::point(*p), weight(*power) * INV_4PI))
                }
                PointMapKind::Projection { cos_total, .. } => {
                    let solid = 2.0 * PI * (1.0 - cos_total);
                    Some(LightBounds {
                        bounds: Bounds3::point(*p),
                        phi: weight(*power) / solid.max(1e-6),
                        w: to_world.vector(vec3(0.0, 0.0, 1.0)).normalize(),
                        cos_theta_o: *cos_total,
                        cos_theta_e: 1.0,
                        two_sided: false,
                    })
                }
            },
            Light::Area {
                shape,
                l,
                two_sided,
                area,
            } => {
                let phi = weight(*l) * area * if *two_sided { 2.0 } else { 1.0 };
                match *shape {
                    AreaShape::Triangle { mesh, tri, .. } => {
                        let m = &geo.meshes[mesh as usize];
                        let [p0, p1, p2] = m.positions(tri as usize);
                        let b = Bounds3::point(p0).union_point(p1).union_point(p2);
                        // With shading normals the orientation can change across a
                        // triangle; then bound it as two-sided.
                        let third = 1.0 / 3.0;
                        let corners = [
                            [1.0, 0.0, 0.0],
                            [0.0, 1.0, 0.0],
                            [0.0, 0.0, 1.0],
                            [third, third, third],
                        ];
                        let ns = corners.map(|c| m.oriented_normal(tri as usize, c));
                        let agree = ns.iter().all(|n| n.dot(ns[3]) > 0.0);
                        Some(LightBounds {
                            bounds: b,
                            phi,
                            w: ns[3],
                            cos_theta_o: 1.0,
                            cos_theta_e: 0.0,
                            two_sided: *two_sided || !agree,
                        })
                    }
                    AreaShape::Quadric(q) => {
                        let qd = &geo.quadrics[q as usize];
                        let b = qd.world_bounds();
                        match qd.flat_normal() {
                            Some(n) => Some(LightBounds {
                                bounds: b,
                                phi,
                                w: n,
                                cos_theta_o: 1.0,
                                cos_theta_e: 0.0,
                                two_sided: *two_sided,
                            }),
                            // A curved emitter shows on average a quarter of its area (a
                            // convex body's mean projected area).
                            None => Some(omni(b, phi * 0.25)),
                        }
                    }
                }
            }
        }
    }

    /// Sample incident radiance at `ref_p` (a point with normal `ref_n`, unused by most lights).
    ///
    /// Forced inline for area lights, the common case: called, its 64-byte sample came back
    /// through memory written a field at a time, and the caller's first wide load of it
    /// waited for the stores (a store-forwarding stall: a quarter of `light_sample_mis`'s own
    /// samples on the Cornell box's path tracer; inlined, its frame takes 0.5 % fewer
    /// instructions, killeroo-simple's SPPM frame 0.7 %). Other lights take
    /// [`Self::sample_li_other`].
    #[inline(always)]
    pub fn sample_li(&self, geo: &Geometry, ref_p: Vec3, u: [f32; 2]) -> Option<LiSample> {
        match self {
            Light::Area { shape, area, .. } => self.sample_li_area(geo, shape, *area, ref_p, u),
            _ => self.sample_li_other(ref_p, u),
        }
    }

    /// [`Self::sample_li`] of an area light with shape `shape` of area `area`.
    #[inline(always)]
    fn sample_li_area(
        &self,
        geo: &Geometry,
        shape: &AreaShape,
        area: f32,
        ref_p: Vec3,
        u: [f32; 2],
    ) -> Option<LiSample> {
        let (p, p_error, n, pdf) = match *shape {
            AreaShape::Triangle { mesh, tri, normal } => {
                let (p, pe, n, pdf_a) =
                    geo.meshes[mesh as usize].sample_with(tri as usize, u, normal, area);
                let d = p - ref_p;
                let d2 = d.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                let cos = n.abs_dot(d / d2.sqrt());
                if cos == 0.0 {
                    return None;
                }
                (p, pe, n, pdf_a * d2 / cos)
            }
            AreaShape::Quadric(q) => {
                let s = geo.quadrics[q as usize].sample_from(ref_p, u)?;
                (s.p, s.p_error, s.n, s.pdf)
            }
        };
        let d = p - ref_p;
        let d2 = d.length_squared();
        if pdf == 0.0 || d2 == 0.0 || !pdf.is_finite() {
            return None;
        }
        let wi = d / d2.sqrt();
        Some(LiSample {
            wi,
            li: self.l(n, -wi),
            pdf,
            p,
            p_error,
            n,
        })
    }

    /// [`Self::sample_li`] of every light but an area light.
    fn sample_li_other(&self, ref_p: Vec3, u: [f32; 2]) -> Option<LiSample> {
        match self {
            Light::Point { p, i } => {
                let d = *p - ref_p;
                let d2 = d.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                Some(LiSample {
                    wi: d / d2.sqrt(),
                    li: *i / d2,
                    pdf: 1.0,
                    p: *p,
                    p_error: Vec3::ZERO,
                    n: Vec3::ZERO,
                })
            }
            Light::Spot {
                p,
                frame,
                i,
                cos_total,
                cos_falloff,
            } => {
                let d = *p - ref_p;
                let d2 = d.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let f = smooth_falloff(-wi.dot(frame.z), *cos_total, *cos_falloff);
                Some(LiSample {
                    wi,
                    li: *i * (f / d2),
                    pdf: 1.0,
                    p: *p,
                    p_error: Vec3::ZERO,
                    n: Vec3::ZERO,
                })
            }
            Light::PointMap { p, .. } => {
                let d = *p - ref_p;
                let d2 = d.length_squared();
                if d2 == 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                Some(LiSample {
                    wi,
                    li: self.point_map_intensity(-wi) / d2,
                    pdf: 1.0,
                    p: *p,
                    p_error: Vec3::ZERO,
                    n: Vec3::ZERO,
                })
            }
            Light::Distant { w, l, radius, .. } => Some(LiSample {
                wi: *w,
                li: *l,
                pdf: 1.0,
                p: ref_p + *w * (2.0 * radius),
                p_error: Vec3::ZERO,
                n: Vec3::ZERO,
            }),
            Light::Area { .. } => None,
            Light::Infinite {
                map,
                to_world,
                radius,
                ..
            } => {
                let (w, li, pdf) = map.sample_dir(u)?;
                let wi = to_world.vector(w).normalize();
                Some(LiSample {
                    wi,
                    li,
                    pdf,
                    p: ref_p + wi * (2.0 * radius),
                    p_error: Vec3::ZERO,
                    n: Vec3::ZERO,
                })
            }
        }
    }

    /// The ray's hit on this area light's own shape, if any (ignoring everything else).
    pub fn intersect_shape(&self, geo: &Geometry, ray: &Ray) -> Option<SurfaceInteraction> {
        let Light::Area { shape, .. } = self else {
            return None;
        };
        match *shape {
            AreaShape::Triangle { mesh, tri, .. } => {
                let m = &geo.meshes[mesh as usize];
                let [p0, p1, p2] = m.positions(tri as usize);
                let sh = crate::shapes::RayShear::new(ray.d);
                let (t, b0, b1, b2) =
                    crate::shapes::intersect_triangle(ray.o, &sh, ray.t_max, p0, p1, p2)?;
                Some(m.interaction(tri as usize, ray, t, [b0, b1, b2]))
            }
            AreaShape::Quadric(q) => {
                let qd = &geo.quadrics[q as usize];
                let t = qd.intersect_t(ray)?;
                qd.interaction(ray, t)
            }
        }
    }

    /// A lower bound of the solid-angle density of every sample [`Self::sample_li`] gives
    /// from `ref_p` (0 where none is known: every light but a triangle or a sphere sampled
    /// by its cone). A triangle's density `d² / (A cos)` is at least `d_min² / A`, with
    /// `d_min` the distance to the sphere about its centroid through its farthest vertex.
    pub fn pdf_li_lower_bound(&self, geo: &Geometry, ref_p: Vec3) -> f32 {
        let Light::Area { shape, area, .. } = self else {
            return 0.0;
        };
        match *shape {
            AreaShape::Triangle { mesh, tri, .. } => {
                let [p0, p1, p2] = geo.meshes[mesh as usize].positions(tri as usize);
                let c = (p0 + p1 + p2) * (1.0 / 3.0);
                let r2 = c
                    .distance_squared(p0)
                    .max(c.distance_squared(p1))
                    .max(c.distance_squared(p2));
                let d_min = c.distance(ref_p) - r2.sqrt();
                if d_min > 0.0 && *area > 0.0 {
                    d_min * d_min / *area
                } else {
                    0.0
                }
            }
            AreaShape::Quadric(q) => geo.quadrics[q as usize].cone_pdf_from(ref_p).unwrap_or(0.0),
        }
    }

    /// Solid-angle density of [`Self::sample_li`] from `ref_p` for a ray that hit this area
    /// light at `si`.
    pub fn pdf_li_area(&self, geo: &Geometry, ref_p: Vec3, si: &SurfaceInteraction) -> f32 {
        match self {
            Light::Area { shape, area, .. } => match shape {
                AreaShape::Triangle { .. } => {
                    // `area` is the triangle's own (`TriangleMesh::area`).
                    let area = *area;
                    let d = si.p - ref_p;
                    let d2 = d.length_squared();
                    let cos = si.n.abs_dot(d.normalize());
                    if cos == 0.0 || area == 0.0 {
                        0.0
                    } else {
                        d2 / (cos * area)
                    }
                }
                AreaShape::Quadric(q) => geo.quadrics[*q as usize].pdf_from(ref_p, si),
            },
            _ => 0.0,
        }
    }

    /// Solid-angle density of [`Self::sample_li`] for direction `wi` (infinite light).
    pub fn pdf_li_dir(&self, wi: Vec3) -> f32 {
        match self {
            Light::Infinite { map, to_light, .. } => map.pdf_dir(to_light.vector(wi).normalize()),
            _ => 0.0,
        }
    }

    /// Sample an emitted ray (photon emission): `u1` for the position, `u2` for the direction.
    pub fn sample_le(&self, geo: &Geometry, u1: [f32; 2], u2: [f32; 2]) -> Option<LeSample> {
        match self {
            Light::Point { p, i } => {
                let d = uniform_sample_sphere(u1);
                Some(LeSample {
                    ray: Ray::new(*p, d, f32::INFINITY),
                    n: d,
                    pdf_pos: 1.0,
                    pdf_dir: INV_4PI,
                    le: *i,
                })
            }
            Light::Spot {
                p,
                frame,
                i,
                cos_total,
                cos_falloff,
            } => {
                let local = uniform_sample_cone(u1, *cos_total);
                let d = frame.to_world(local);
                Some(LeSample {
                    ray: Ray::new(*p, d, f32::INFINITY),
                    n: d,
                    pdf_pos: 1.0,
                    pdf_dir: uniform_cone_pdf(*cos_total),
                    le: *i * smooth_falloff(local.z, *cos_total, *cos_falloff),
                })
            }
            Light::PointMap {
                p, to_world, kind, ..
            } => {
                let (d, pdf_dir) = match kind {
                    PointMapKind::Goniometric => (uniform_sample_sphere(u1), INV_4PI),
                    PointMapKind::Projection { cos_total, .. } => (
                        to_world
                            .vector(uniform_sample_cone(u1, *cos_total))
                            .normalize(),
                        uniform_cone_pdf(*cos_total),
                    ),
                };
                Some(LeSample {
                    ray: Ray::new(*p, d, f32::INFINITY),
                    n: d,
                    pdf_pos: 1.0,
                    pdf_dir,
                    le: self.point_map_intensity(d),
                })
            }
            Light::Distant {
                w,
                l,
                center,
                radius,
            } => {
                let (v1, v2) = coordinate_system(*w);
                let cd = concentric_sample_disk(u1);
                let p_disk = *center + (v1 * cd.x + v2 * cd.y) * *radius;
                Some(LeSample {
                    ray: Ray::new(p_disk + *w * *radius, -*w, f32::INFINITY),
                    n: -*w,
                    pdf_pos: 1.0 / (PI * radius * radius),
                    pdf_dir: 1.0,
                    le: *l,
                })
            }
            Light::Area {
                shape,
                two_sided,
                area,
                ..
            } => {
                let (p, p_error, n, pdf_pos) = Self::sample_area_shape(geo, *shape, *area, u1);
                if pdf_pos == 0.0 {
                    return None;
                }
                let (w_local, pdf_dir) = if *two_sided {
                    if u2[0] < 0.5 {
                        let u = [(u2[0] * 2.0).min(ONE_MINUS_EPSILON), u2[1]];
                        let w = cosine_sample_hemisphere(u);
                        (w, 0.5 * cosine_hemisphere_pdf(w.z))
                    } else {
                        let u = [((u2[0] - 0.5) * 2.0).min(ONE_MINUS_EPSILON), u2[1]];
                        let mut w = cosine_sample_hemisphere(u);
                        let pdf = 0.5 * cosine_hemisphere_pdf(w.z);
                        w.z = -w.z;
                        (w, pdf)
                    }
                } else {
                    let w = cosine_sample_hemisphere(u2);
                    (w, cosine_hemisphere_pdf(w.z))
                };
                if pdf_dir == 0.0 {
                    return None;
                }
                let frame = Frame::from_z(n);
                let w = frame.to_world(w_local);
                let o = crate::geometry::offset_ray_origin(p, p_error, n, w);
                Some(LeSample {
                    ray: Ray::new(o, w, f32::INFINITY),
                    n,
                    pdf_pos,
                    pdf_dir,
                    le: self.l(n, w),
                })
            }
            Light::Infinite {
                map,
                to_world,
                center,
                radius,
                ..
            } => {
                let (w, le, pdf_dir) = map.sample_dir(u1)?;
                let d = -to_world.vector(w).normalize();
                let (v1, v2) = coordinate_system(-d);
                let cd = concentric_sample_disk(u2);
                let p_disk = *center + (v1 * cd.x + v2 * cd.y) * *radius;
                Some(LeSample {
                    ray: Ray::new(p_disk - d * *radius, d, f32::INFINITY),
                    n: d,
                    pdf_pos: 1.0 / (PI * radius * radius),
                    pdf_dir,
                    le,
                })
            }
        }
    }
}

pub mod sampler;

#[cfg(test)]
mod tests;
