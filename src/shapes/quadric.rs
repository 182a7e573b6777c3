//! Quadrics in object space: `sphere`, `disk`, `cylinder` (and, in later issues, cone,
//! paraboloid, hyperboloid). Rays are transformed to object space and the quadratic is solved
//! in f64; hit points are reprojected onto the surface, so the error bound stays tight.

use super::{SurfaceInteraction, NONE};
use crate::geometry::{gamma, vec2, vec3, Ray, Transform, Vec3, PI};
use crate::sampling::{concentric_sample_disk, uniform_sample_sphere};

/// The kind of quadric and its parameters (object space).
#[derive(Clone, Copy, Debug)]
pub enum QuadricKind {
    /// pbrt `sphere`: radius, zmin, zmax, phimax (radians)
    Sphere {
        /// radius
        radius: f32,
        /// clipping
        z_min: f32,
        /// clipping
        z_max: f32,
        /// θ at z_min
        theta_z_min: f32,
        /// θ at z_max
        theta_z_max: f32,
        /// sweep
        phi_max: f32,
    },
    /// pbrt `disk`: height, radius, innerradius, phimax (radians)
    Disk {
        /// z of the disk
        height: f32,
        /// outer radius
        radius: f32,
        /// inner radius
        inner_radius: f32,
        /// sweep
        phi_max: f32,
    },
    /// pbrt `cone`
    Cone(super::revolution::Cone),
    /// pbrt `paraboloid`
    Paraboloid(super::revolution::Paraboloid),
    /// pbrt `hyperboloid`
    Hyperboloid(super::revolution::Hyperboloid),
    /// pbrt `cylinder`: radius, zmin, zmax, phimax (radians)
    Cylinder {
        /// radius
        radius: f32,
        /// lower end
        z_min: f32,
        /// upper end
        z_max: f32,
        /// sweep
        phi_max: f32,
    },
}

/// A quadric with its placement.
#[derive(Clone, Debug)]
pub struct Quadric {
    /// shape and parameters
    pub kind: QuadricKind,
    /// object to world
    pub object_to_world: Transform,
    /// world to object
    pub world_to_object: Transform,
    /// reverse orientation XOR the transform swaps handedness
    pub flip_normals: bool,
    /// the transform is a rotation, translation and uniform scale
    pub similarity: bool,
    /// uniform scale factor when `similarity`
    pub scale: f32,
    /// alpha texture (float), or [`NONE`]
    pub alpha: u32,
    /// world centre and radius of a full sphere under a similarity transform (derived at
    /// construction from the fields above)
    world_sphere: Option<(Vec3, f32)>,
    /// Nothing reads this shape's (u, v) or ∂n/∂u, ∂n/∂v (the scene builder sets it where
    /// every material's lobes are fixed and no alpha texture varies): its interactions
    /// leave them zero and skip φ and θ, an `atan2` and an `acos` per hit (1.2 % of the
    /// Cornell box's path-tracing instructions, 2 % of its time in perf samples).
    pub lean: bool,
}

/// A sampled point on a shape: position, error bound, oriented normal, and density
/// with respect to area (or, for [`Quadric::sample_from`], solid angle).
#[derive(Clone, Copy, Debug)]
pub struct ShapeSample {
    /// point
    pub p: Vec3,
    /// its error bound
    pub p_error: Vec3,
    /// oriented geometric normal
    pub n: Vec3,
    /// density
    pub pdf: f32,
}

impl QuadricKind {
    /// Sphere from pbrt parameters (phimax in degrees).
    pub fn sphere(radius: f32, z_min: f32, z_max: f32, phi_max_deg: f32) -> QuadricKind {
        let radius = radius.abs();
        let lo = z_min.min(z_max).clamp(-radius, radius);
        let hi = z_min.max(z_max).clamp(-radius, radius);
        QuadricKind::Sphere {
            radius,
            z_min: lo,
            z_max: hi,
            theta_z_min: (lo / radius).clamp(-1.0, 1.0).acos(),
            theta_z_max: (hi / radius).clamp(-1.0, 1.0).acos(),
            phi_max: phi_max_deg.clamp(0.0, 360.0).to_radians(),
        }
    }
    /// Disk from pbrt parameters.
    pub fn disk(height: f32, radius: f32, inner_radius: f32, phi_max_deg: f32) -> QuadricKind {
        QuadricKind::Disk {
            height,
            radius,
            inner_radius,
            phi_max: phi_max_deg.clamp(0.0, 360.0).to_radians(),
        }
    }
    /// Cylinder from pbrt parameters.
    pub fn cylinder(radius: f32, z_min: f32, z_max: f32, phi_max_deg: f32) -> QuadricKind {
        QuadricKind::Cylinder {
            radius,
            z_min: z_min.min(z_max),
            z_max: z_min.max(z_max),
            phi_max: phi_max_deg.clamp(0.0, 360.0).to_radians(),
        }
    }

    /// Object-space bounds.
    pub fn object_bounds(&self) -> (Vec3, Vec3) {
        match *self {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
                ..
            } => (vec3(-radius, -radius, z_min), vec3(radius, radius, z_max)),
            QuadricKind::Disk { height, radius, .. } => {
                (vec3(-radius, -radius, height), vec3(radius, radius, height))
            }
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
                ..
            } => (vec3(-radius, -radius, z_min), vec3(radius, radius, z_max)),
            QuadricKind::Cone(c) => {
                let (a, b) = c.bounds();
                (Vec3::from_array(a), Vec3::from_array(b))
            }
            QuadricKind::Paraboloid(c) => {
                let (a, b) = c.bounds();
                (Vec3::from_array(a), Vec3::from_array(b))
            }
            QuadricKind::Hyperboloid(c) => {
                let (a, b) = c.bounds();
                (Vec3::from_array(a), Vec3::from_array(b))
            }
        }
    }

    /// Object-space area.
    pub fn object_area(&self) -> f32 {
        match *self {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
                phi_max,
                ..
            } => phi_max * radius * (z_max - z_min),
            QuadricKind::Disk {
                radius,
                inner_radius,
                phi_max,
                ..
            } => phi_max * 0.5 * (radius * radius - inner_radius * inner_radius),
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
                phi_max,
            } => (z_max - z_min) * radius * phi_max,
            QuadricKind::Cone(c) => c.area(),
            QuadricKind::Paraboloid(c) => c.area(),
            QuadricKind::Hyperboloid(c) => c.area(),
        }
    }

    /// The other quadrics' object-space hit.
    fn extra_hit(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        t_max: f64,
    ) -> Option<super::revolution::QuadricHit> {
        match self {
            QuadricKind::Cone(c) => c.intersect(o, d, t_max),
            QuadricKind::Paraboloid(c) => c.intersect(o, d, t_max),
            QuadricKind::Hyperboloid(c) => c.intersect(o, d, t_max),
            _ => None,
        }
    }

    /// The other quadrics' local geometry.
    fn extra_geometry(&self, p: [f64; 3], phi: f64) -> Option<super::revolution::Geometry> {
        match self {
            QuadricKind::Cone(c) => Some(c.geometry(p, phi)),
            QuadricKind::Paraboloid(c) => Some(c.geometry(p, phi)),
            QuadricKind::Hyperboloid(c) => Some(c.geometry(p, phi)),
            _ => None,
        }
    }

    /// The other quadrics' area sample (object space).
    fn extra_sample(&self, u: [f32; 2]) -> Option<([f32; 3], [f32; 3], f32)> {
        match self {
            QuadricKind::Cone(c) => c.sample_area(u),
            QuadricKind::Paraboloid(c) => c.sample_area(u),
            QuadricKind::Hyperboloid(c) => c.sample_area(u),
            _ => None,
        }
    }
}

/// Object-space hit: t, point (reprojected), and φ.
struct ObjHit {
    t: f64,
    p: [f64; 3],
    phi: f64,
}

/// A point near a sphere of radius `r` about the origin moved onto it, and its φ (a point
/// on the z axis is nudged off it, so that φ is defined).
fn on_sphere(mut p: [f64; 3], r: f64) -> [f64; 3] {
    let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    if len > 0.0 {
        for v in &mut p {
            *v *= r / len;
        }
    }
    if p[0] == 0.0 && p[1] == 0.0 {
        p[0] = 1e-5 * r;
    }
    p
}

/// A point near the plane z = `height` moved onto it.
fn on_plane(mut p: [f64; 3], height: f32) -> [f64; 3] {
    p[2] = height as f64;
    p
}

/// A point near a cylinder of radius `r` about the z axis moved onto it.
fn on_cylinder(mut p: [f64; 3], r: f64) -> [f64; 3] {
    let len = (p[0] * p[0] + p[1] * p[1]).sqrt();
    if len > 0.0 {
        p[0] *= r / len;
        p[1] *= r / len;
    }
    p
}

/// In `f32`, as pbrt-v3 computes it (its point is in `f32` too): glibc's `f64` `atan2` took
/// about 230 instructions a call, a hit on a sphere in the Cornell box 1.5 % of its path
/// tracer's time.
fn phi_of(x: f64, y: f64) -> f64 {
    let p = (y as f32).atan2(x as f32);
    f64::from(if p < 0.0 { p + 2.0 * PI } else { p })
}

/// Roots of a t² + b t + c = 0 in ascending order.
fn quadratic(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let q = if b < 0.0 {
        -0.5 * (b - root)
    } else {
        -0.5 * (b + root)
    };
    let (mut t0, mut t1) = (q / a, if q != 0.0 { c / q } else { q / a });
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    Some((t0, t1))
}

impl Quadric {
    /// Build with derived flags.
    pub fn new(
        kind: QuadricKind,
        object_to_world: Transform,
        reverse_orientation: bool,
        alpha: u32,
    ) -> Quadric {
        let m = &object_to_world.m;
        let col = |j: usize| (m[0][j] * m[0][j] + m[1][j] * m[1][j] + m[2][j] * m[2][j]).sqrt();
        let (sx, sy, sz) = (col(0), col(1), col(2));
        let dot = |a: usize, b: usize| m[0][a] * m[0][b] + m[1][a] * m[1][b] + m[2][a] * m[2][b];
        let tol = 1e-5 * sx.max(sy).max(sz) * sx.max(sy).max(sz);
        let similarity = (sx - sy).abs() <= 1e-5 * sx
            && (sx - sz).abs() <= 1e-5 * sx
            && dot(0, 1).abs() <= tol
            && dot(0, 2).abs() <= tol
            && dot(1, 2).abs() <= tol
            && m[3] == [0.0, 0.0, 0.0, 1.0];
        let mut q = Quadric {
            kind,
            world_to_object: object_to_world.inverse(),
            flip_normals: reverse_orientation ^ object_to_world.swaps_handedness(),
            object_to_world,
            similarity,
            scale: sx as f32,
            alpha,
            world_sphere: None,
            lean: false,
        };
        q.world_sphere = q.full_sphere_in_world();
        q
    }

    /// World-space bounds.
    pub fn world_bounds(&self) -> crate::geometry::Bounds3 {
        let (lo, hi) = self.kind.object_bounds();
        self.object_to_world
            .bounds(&crate::geometry::Bounds3::new(lo, hi))
    }

    /// The oriented world normal of a flat quadric (a disk), None for curved ones.
    pub fn flat_normal(&self) -> Option<Vec3> {
        match self.kind {
            QuadricKind::Disk { .. } => {
                let n = self.object_to_world.normal(vec3(0.0, 0.0, 1.0)).normalize();
                Some(if self.flip_normals { -n } else { n })
            }
            _ => None,
        }
    }

    /// World-space area (exact for similarity transforms, an estimate otherwise).
    pub fn area(&self) -> f32 {
        let a = self.kind.object_area();
        if self.similarity {
            return a * self.scale * self.scale;
        }
        // Average area scale over a grid of parameter samples.
        let n = 16;
        let mut s = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                let (po, dpdu, dpdv) = self.param_point(u);
                let _ = po;
                let obj = dpdu.cross(dpdv).length();
                let w = self
                    .object_to_world
                    .vector(dpdu)
                    .cross(self.object_to_world.vector(dpdv))
                    .length();
                if obj > 0.0 {
                    s += (w / obj) as f64;
                }
            }
        }
        a * (s / (n * n) as f64) as f32
    }

    fn ray_to_object(&self, ray: &Ray) -> ([f64; 3], [f64; 3]) {
        let m = &self.world_to_object.m;
        let (ox, oy, oz) = (ray.o.x as f64, ray.o.y as f64, ray.o.z as f64);
        let (dx, dy, dz) = (ray.d.x as f64, ray.d.y as f64, ray.d.z as f64);
        let o = [
            m[0][0] * ox + m[0][1] * oy + m[0][2] * oz + m[0][3],
            m[1][0] * ox + m[1][1] * oy + m[1][2] * oz + m[1][3],
            m[2][0] * ox + m[2][1] * oy + m[2][2] * oz + m[2][3],
        ];
        let d = [
            m[0][0] * dx + m[0][1] * dy + m[0][2] * dz,
            m[1][0] * dx + m[1][1] * dy + m[1][2] * dz,
            m[2][0] * dx + m[2][1] * dy + m[2][2] * dz,
        ];
        (o, d)
    }

    /// The closest object-space hit; with `detail` false only `t` is meaningful for a full
    /// sphere (its point and φ are not needed to accept the hit).
    fn object_hit(&self, ray: &Ray, detail: bool) -> Option<ObjHit> {
        let (o, d) = self.ray_to_object(ray);
        let t_max = ray.t_max as f64;
        let at = |t: f64| [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
        match self.kind {
            QuadricKind::Cone(_) | QuadricKind::Paraboloid(_) | QuadricKind::Hyperboloid(_) => {
                let h = self.kind.extra_hit(o, d, t_max)?;
                Some(ObjHit {
                    t: h.t,
                    p: h.p,
                    phi: h.phi,
                })
            }
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
                phi_max,
                ..
            } => {
                let r = radius as f64;
                let a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                let b = 2.0 * (d[0] * o[0] + d[1] * o[1] + d[2] * o[2]);
                let c = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - r * r;
                if c > 0.0 && b >= 0.0 {
                    // From outside, moving away (every photon leaving a sphere light, every
                    // ray reflected off a sphere): `quadratic` would find two roots of
                    // product c / a > 0 and sum −b / a ≤ 0 — with these very values, q ≤ 0
                    // gives q / a ≤ 0 and c / q < 0 — which the test below rejects; its
                    // root and divisions are skipped.
                    return None;
                }
                let (t0, t1) = quadratic(a, b, c)?;
                let full = z_min <= -radius && z_max >= radius && phi_max >= 2.0 * PI;
                for t in [t0, t1] {
                    if t <= 0.0 || t >= t_max {
                        continue;
                    }
                    if full && !detail {
                        return Some(ObjHit {
                            t,
                            p: [0.0; 3],
                            phi: 0.0,
                        });
                    }
                    let p = on_sphere(at(t), r);
                    let phi = phi_of(p[0], p[1]);
                    if !full
                        && ((z_min > -radius && p[2] < z_min as f64)
                            || (z_max < radius && p[2] > z_max as f64)
                            || phi > phi_max as f64)
                    {
                        continue;
                    }
                    return Some(ObjHit { t, p, phi });
                }
                None
            }
            QuadricKind::Disk {
                height,
                radius,
                inner_radius,
                phi_max,
            } => {
                if d[2] == 0.0 {
                    return None;
                }
                let t = (height as f64 - o[2]) / d[2];
                if t <= 0.0 || t >= t_max {
                    return None;
                }
                let p = on_plane(at(t), height);
                let dist2 = p[0] * p[0] + p[1] * p[1];
                let (r, ri) = (radius as f64, inner_radius as f64);
                if dist2 > r * r || dist2 < ri * ri {
                    return None;
                }
                let phi = phi_of(p[0], p[1]);
                if phi > phi_max as f64 {
                    return None;
                }
                Some(ObjHit { t, p, phi })
            }
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
                phi_max,
            } => {
                let r = radius as f64;
                let a = d[0] * d[0] + d[1] * d[1];
                let b = 2.0 * (d[0] * o[0] + d[1] * o[1]);
                let c = o[0] * o[0] + o[1] * o[1] - r * r;
                if a == 0.0 {
                    return None;
                }
                let (t0, t1) = quadratic(a, b, c)?;
                for t in [t0, t1] {
                    if t <= 0.0 || t >= t_max {
                        continue;
                    }
                    let p = on_cylinder(at(t), r);
                    let phi = phi_of(p[0], p[1]);
                    if p[2] < z_min as f64 || p[2] > z_max as f64 || phi > phi_max as f64 {
                        continue;
                    }
                    return Some(ObjHit { t, p, phi });
                }
                None
            }
        }
    }

    /// True when no shadow ray from `p` to a point that [`Self::sample_from`] gives for `p`
    /// can meet this shape before that point, so shadow rays may skip testing it: a disk
    /// (a line meets its plane once), and a full sphere seen from outside (the sample is the
    /// nearest root along its direction) or from inside (a convex shape is left once). Not
    /// in the thin shell just outside a sphere where `sample_from` samples the whole area.
    pub fn cannot_shadow_samples_from(&self, p: Vec3) -> bool {
        match (self.kind, self.world_sphere) {
            (QuadricKind::Disk { .. }, _) => true,
            (QuadricKind::Sphere { .. }, Some((center, radius))) => {
                let d2 = p.distance_squared(center);
                samples_by_cone(d2, radius) || d2 < radius * radius * 0.9999
            }
            _ => false,
        }
    }

    /// Closest hit parameter t in (0, ray.t_max), if any.
    #[inline]
    pub fn intersect_t(&self, ray: &Ray) -> Option<f32> {
        self.object_hit(ray, false).map(|h| h.t as f32)
    }

    /// The object-space point, ∂p/∂u and ∂p/∂v at parameters (u, v) ∈ [0,1]².
    fn param_point(&self, uv: [f32; 2]) -> (Vec3, Vec3, Vec3) {
        let (u, v) = (uv[0], uv[1]);
        match self.kind {
            QuadricKind::Cone(_) | QuadricKind::Paraboloid(_) | QuadricKind::Hyperboloid(_) => {
                match self.kind.extra_sample(uv) {
                    Some((p, _, _)) => {
                        let pd = [p[0] as f64, p[1] as f64, p[2] as f64];
                        let phi = pd[1].atan2(pd[0]);
                        let phi = if phi < 0.0 {
                            phi + 2.0 * std::f64::consts::PI
                        } else {
                            phi
                        };
                        let g = self.kind.extra_geometry(pd, phi).expect("extra kind");
                        (
                            Vec3::from_array(p),
                            Vec3::from_array(g.1),
                            Vec3::from_array(g.2),
                        )
                    }
                    None => (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO),
                }
            }
            QuadricKind::Sphere {
                radius,
                theta_z_min,
                theta_z_max,
                phi_max,
                ..
            } => {
                let phi = u * phi_max;
                let theta = theta_z_min + v * (theta_z_max - theta_z_min);
                let (st, ct) = theta.sin_cos();
                let (sp, cp) = phi.sin_cos();
                let p = vec3(radius * st * cp, radius * st * sp, radius * ct);
                let dpdu = vec3(-phi_max * p.y, phi_max * p.x, 0.0);
                let dpdv = vec3(p.z * cp, p.z * sp, -radius * st) * (theta_z_max - theta_z_min);
                (p, dpdu, dpdv)
            }
            QuadricKind::Disk {
                height,
                radius,
                inner_radius,
                phi_max,
            } => {
                let phi = u * phi_max;
                let r = radius - v * (radius - inner_radius);
                let (sp, cp) = phi.sin_cos();
                let p = vec3(r * cp, r * sp, height);
                let dpdu = vec3(-phi_max * p.y, phi_max * p.x, 0.0);
                let dpdv = vec3(cp, sp, 0.0) * (inner_radius - radius);
                (p, dpdu, dpdv)
            }
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
                phi_max,
            } => {
                let phi = u * phi_max;
                let (sp, cp) = phi.sin_cos();
                let p = vec3(radius * cp, radius * sp, z_min + v * (z_max - z_min));
                let dpdu = vec3(-phi_max * p.y, phi_max * p.x, 0.0);
                let dpdv = vec3(0.0, 0.0, z_max - z_min);
                (p, dpdu, dpdv)
            }
        }
    }

    /// Object-space (u, v), ∂p/∂u, ∂p/∂v, ∂n/∂u, ∂n/∂v at a reprojected hit point.
    fn local_geometry(&self, p: [f64; 3], phi: f64) -> ([f32; 2], Vec3, Vec3, Vec3, Vec3) {
        let pv = vec3(p[0] as f32, p[1] as f32, p[2] as f32);
        if let Some((uv, dpdu, dpdv, dndu, dndv)) = self.kind.extra_geometry(p, phi) {
            return (
                uv,
                Vec3::from_array(dpdu),
                Vec3::from_array(dpdv),
                Vec3::from_array(dndu),
                Vec3::from_array(dndv),
            );
        }
        match self.kind {
            QuadricKind::Sphere {
                radius,
                theta_z_min,
                theta_z_max,
                phi_max,
                ..
            } => {
                let cos_theta = (pv.z / radius).clamp(-1.0, 1.0);
                let uv = if self.lean {
                    [0.0, 0.0]
                } else {
                    let theta = cos_theta.acos();
                    let v = (theta - theta_z_min) / (theta_z_max - theta_z_min);
                    [phi as f32 / phi_max, v]
                };
                let z_radius = (pv.x * pv.x + pv.y * pv.y).sqrt();
                let inv_z = if z_radius > 0.0 { 1.0 / z_radius } else { 0.0 };
                let (cp, sp) = (pv.x * inv_z, pv.y * inv_z);
                let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
                let dth = theta_z_max - theta_z_min;
                let dpdu = vec3(-phi_max * pv.y, phi_max * pv.x, 0.0);
                let dpdv = vec3(pv.z * cp, pv.z * sp, -radius * sin_theta) * dth;
                // For a sphere the normal is p / r, so ∂n/∂u = ∂p/∂u / r.
                (uv, dpdu, dpdv, dpdu * (1.0 / radius), dpdv * (1.0 / radius))
            }
            QuadricKind::Disk {
                radius,
                inner_radius,
                phi_max,
                ..
            } => {
                let dist = (pv.x * pv.x + pv.y * pv.y).sqrt();
                let u = phi as f32 / phi_max;
                let v = (radius - dist) / (radius - inner_radius);
                let dpdu = vec3(-phi_max * pv.y, phi_max * pv.x, 0.0);
                let dpdv = if dist > 0.0 {
                    vec3(pv.x, pv.y, 0.0) * ((inner_radius - radius) / dist)
                } else {
                    vec3(inner_radius - radius, 0.0, 0.0)
                };
                ([u, v], dpdu, dpdv, Vec3::ZERO, Vec3::ZERO)
            }
            QuadricKind::Cylinder {
                radius,
                z_min,
                z_max,
                phi_max,
            } => {
                let u = phi as f32 / phi_max;
                let v = (pv.z - z_min) / (z_max - z_min);
                let dpdu = vec3(-phi_max * pv.y, phi_max * pv.x, 0.0);
                let dpdv = vec3(0.0, 0.0, z_max - z_min);
                ([u, v], dpdu, dpdv, dpdu * (1.0 / radius), Vec3::ZERO)
            }
            QuadricKind::Cone(_) | QuadricKind::Paraboloid(_) | QuadricKind::Hyperboloid(_) => {
                ([0.0, 0.0], Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO)
            }
        }
    }

    fn object_error(&self, p: Vec3) -> Vec3 {
        match self.kind {
            QuadricKind::Sphere { .. }
            | QuadricKind::Cone(_)
            | QuadricKind::Paraboloid(_)
            | QuadricKind::Hyperboloid(_) => p.abs() * gamma(5),
            QuadricKind::Disk { .. } => Vec3::ZERO,
            QuadricKind::Cylinder { .. } => vec3(p.x, p.y, 0.0).abs() * gamma(3),
        }
    }

    /// The object-space hit at the ray's parameter `t`, which [`Self::intersect_t`] accepted:
    /// the ray point moved onto the surface. The other quadrics re-run their test, with a
    /// slightly larger `t_max` so that the same root is found (None: rounding lost it).
    fn hit_at(&self, ray: &Ray, t: f32) -> Option<ObjHit> {
        let (o, d) = self.ray_to_object(ray);
        let tt = t as f64;
        let at = [o[0] + tt * d[0], o[1] + tt * d[1], o[2] + tt * d[2]];
        let p = match self.kind {
            QuadricKind::Sphere { radius, .. } => on_sphere(at, radius as f64),
            QuadricKind::Disk { height, .. } => on_plane(at, height),
            QuadricKind::Cylinder { radius, .. } => on_cylinder(at, radius as f64),
            QuadricKind::Cone(_) | QuadricKind::Paraboloid(_) | QuadricKind::Hyperboloid(_) => {
                let mut r = *ray;
                r.t_max = crate::geometry::next_float_up(t.max(0.0)) * (1.0 + 4.0 * f32::EPSILON);
                return self.object_hit(&r, true);
            }
        };
        // φ only gives u: unread where nothing reads (u, v).
        let phi = if self.lean { 0.0 } else { phi_of(p[0], p[1]) };
        Some(ObjHit { t: tt, p, phi })
    }

    /// Full surface interaction for a hit at the ray's parameter `t`.
    pub fn interaction(&self, ray: &Ray, t: f32) -> Option<SurfaceInteraction> {
        let h = self.hit_at(ray, t)?;
        let (uv, dpdu, dpdv, dndu, dndv) = self.local_geometry(h.p, h.phi);
        let po = vec3(h.p[0] as f32, h.p[1] as f32, h.p[2] as f32);
        let err_o = self.object_error(po);
        let o2w = &self.object_to_world;
        let (p, p_error) = o2w.point_with_error_in(po, err_o);
        let n_obj = dpdu.cross(dpdv);
        let mut n = o2w.normal(n_obj).normalize();
        if n.length_squared() == 0.0 {
            // Degenerate parameterisation (a pole): fall back to the analytic normal.
            n = match self.kind {
                QuadricKind::Sphere { .. } => o2w.normal(po).normalize(),
                _ => o2w.normal(vec3(0.0, 0.0, 1.0)).normalize(),
            };
        }
        if self.flip_normals {
            n = -n;
        }
        let dpdu_w = o2w.vector(dpdu);
        let dpdv_w = o2w.vector(dpdv);
        let mut ss = dpdu_w.normalize();
        if ss.length_squared() == 0.0 || ss.cross(n).length_squared() < 1e-12 {
            ss = crate::geometry::coordinate_system(n).0;
        } else {
            ss = (ss - n * n.dot(ss)).normalize();
        }
        // What only textures and bump maps read: left zero on a lean quadric.
        let (uv, dndu, dndv) = if self.lean {
            (vec2(0.0, 0.0), Vec3::ZERO, Vec3::ZERO)
        } else {
            (vec2(uv[0], uv[1]), o2w.normal(dndu), o2w.normal(dndv))
        };
        Some(SurfaceInteraction {
            p,
            p_error,
            t: h.t as f32,
            n,
            uv,
            dpdu: dpdu_w,
            dpdv: dpdv_w,
            ns: n,
            ss,
            shading_dpdu: dpdu_w,
            shading_dpdv: dpdv_w,
            dndu,
            dndv,
            wo: -ray.d.normalize_near_unit(),
            material: NONE,
            area_light: NONE,
            medium_interface: 0,
            time: ray.time,
        })
    }

    /// The oriented world normal at an object-space point with tangents.
    fn world_normal(&self, dpdu: Vec3, dpdv: Vec3, po: Vec3) -> Vec3 {
        let mut n = self.object_to_world.normal(dpdu.cross(dpdv)).normalize();
        if n.length_squared() == 0.0 {
            n = match self.kind {
                QuadricKind::Sphere { .. } => self.object_to_world.normal(po).normalize(),
                _ => self.object_to_world.normal(vec3(0.0, 0.0, 1.0)).normalize(),
            };
        }
        if self.flip_normals {
            -n
        } else {
            n
        }
    }

    /// Ratio of world-space to object-space area at a point with tangents dpdu, dpdv.
    fn area_scale(&self, dpdu: Vec3, dpdv: Vec3) -> f32 {
        if self.similarity {
            return self.scale * self.scale;
        }
        let obj = dpdu.cross(dpdv).length();
        let w = self
            .object_to_world
            .vector(dpdu)
            .cross(self.object_to_world.vector(dpdv))
            .length();
        if obj > 0.0 {
            w / obj
        } else {
            self.scale * self.scale
        }
    }

    /// A point sampled uniformly by object-space area; the pdf is per world-space area.
    pub fn sample_area(&self, u: [f32; 2]) -> ShapeSample {
        if let Some((center, radius)) = self.world_sphere {
            // A uniform point on the world sphere (a similarity maps uniform to uniform).
            let d = uniform_sample_sphere(u);
            let offset = d * radius;
            let area = 4.0 * PI * radius * radius;
            return ShapeSample {
                p: center + offset,
                p_error: (center.abs() + offset.abs()) * gamma(6),
                n: if self.flip_normals { -d } else { d },
                pdf: if area > 0.0 { 1.0 / area } else { 0.0 },
            };
        }
        let (po, dpdu, dpdv) = match self.kind {
            QuadricKind::Sphere {
                radius,
                z_min,
                z_max,
                phi_max,
                ..
            } => {
                // Uniform in z (Archimedes) and φ is uniform in area.
                let z = z_min + u[0] * (z_max - z_min);
                let phi = u[1] * phi_max;
                let rr = (radius * radius - z * z).max(0.0).sqrt();
                let p = vec3(rr * phi.cos(), rr * phi.sin(), z);
                let theta = (z / radius).clamp(-1.0, 1.0).acos();
                let (st, ct) = theta.sin_cos();
                let (sp, cp) = phi.sin_cos();
                let dpdu = vec3(-phi_max * p.y, phi_max * p.x, 0.0);
                let dpdv = vec3(ct * cp, ct * sp, -st) * -radius;
                let _ = st;
                (p, dpdu, dpdv)
            }
            QuadricKind::Disk {
                height,
                radius,
                inner_radius,
                phi_max,
            } => {
                if inner_radius == 0.0 && phi_max >= 2.0 * PI {
                    let d = concentric_sample_disk(u);
                    let p = vec3(d.x * radius, d.y * radius, height);
                    (p, vec3(-p.y, p.x, 0.0), vec3(p.x, p.y, 0.0) * -1.0)
                } else {
                    let r = (u[0] * (radius * radius - inner_radius * inner_radius)
                        + inner_radius * inner_radius)
                        .sqrt();
                    let phi = u[1] * phi_max;
                    let p = vec3(r * phi.cos(), r * phi.sin(), height);
                    (p, vec3(-p.y, p.x, 0.0), vec3(p.x, p.y, 0.0) * -1.0)
                }
            }
            QuadricKind::Cylinder { .. }
            | QuadricKind::Cone(_)
            | QuadricKind::Paraboloid(_)
            | QuadricKind::Hyperboloid(_) => self.param_point(u),
        };
        // The disk's tangents above only fix the orientation; make them non-degenerate.
        let (dpdu, dpdv) = if let QuadricKind::Disk { .. } = self.kind {
            (vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0))
        } else {
            (dpdu, dpdv)
        };
        let n = match self.kind {
            QuadricKind::Disk { .. } => {
                let n = self.object_to_world.normal(vec3(0.0, 0.0, 1.0)).normalize();
                if self.flip_normals {
                    -n
                } else {
                    n
                }
            }
            _ => self.world_normal(dpdu, dpdv, po),
        };
        let (p, p_error) = self
            .object_to_world
            .point_with_error_in(po, self.object_error(po));
        let area = self.kind.object_area() * self.area_scale(dpdu, dpdv);
        ShapeSample {
            p,
            p_error,
            n,
            pdf: if area > 0.0 { 1.0 / area } else { 0.0 },
        }
    }

    /// Density per world area at a hit (for MIS of area lights), given its tangents.
    pub fn pdf_area(&self, si: &SurfaceInteraction) -> f32 {
        let to_obj = &self.world_to_object;
        let (du, dv) = (to_obj.vector(si.dpdu), to_obj.vector(si.dpdv));
        let scale = match self.kind {
            QuadricKind::Disk { .. } => {
                if self.similarity {
                    self.scale * self.scale
                } else {
                    self.area_scale(vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0))
                }
            }
            _ => self.area_scale(du, dv),
        };
        let a = self.kind.object_area() * scale;
        if a > 0.0 {
            1.0 / a
        } else {
            0.0
        }
    }

    /// Sample a point as seen from `ref_p`, returning the density per solid angle. Full
    /// spheres under similarity transforms sample the cone they subtend; everything else
    /// samples by area.
    pub fn sample_from(&self, ref_p: Vec3, u: [f32; 2]) -> Option<ShapeSample> {
        if let Some((center, radius)) = self.world_sphere {
            let dc2 = ref_p.distance_squared(center);
            if samples_by_cone(dc2, radius) {
                let omc = one_minus_cos_max(dc2, radius);
                let dc = dc2.sqrt();
                let frame = crate::geometry::Frame::from_z((center - ref_p) / dc);
                // A direction uniform in the cone, at θ with 1 − cos θ = u₀ (1 − cos θmax).
                let e = u[0] * omc;
                let cos_t = 1.0 - e;
                let sin2_t = (e * (2.0 - e)).max(0.0);
                // Where it meets the sphere first: at the angle α about the centre from the
                // sphere's point nearest `ref_p`, cos α = (D/r) sin²θ + cos θ √(1 − (D/r)² sin²θ)
                // (D the distance to the centre), in the plane of the direction and the axis.
                let dr = dc / radius;
                let cos_a =
                    (dr * sin2_t + cos_t * (1.0 - dr * dr * sin2_t).max(0.0).sqrt()).min(1.0);
                let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
                let (sin_phi, cos_phi) = (u[1] * 2.0 * PI).sin_cos();
                let mut pn = frame.to_world(vec3(sin_a * cos_phi, sin_a * sin_phi, -cos_a));
                let p = center + pn * radius;
                let p_error = p.abs() * gamma(5);
                if self.flip_normals {
                    pn = -pn;
                }
                return Some(ShapeSample {
                    p,
                    p_error,
                    n: pn,
                    pdf: cone_pdf(omc),
                });
            }
        }
        let mut s = self.sample_area(u);
        let wi = s.p - ref_p;
        let d2 = wi.length_squared();
        if d2 == 0.0 {
            return None;
        }
        let cos = s.n.abs_dot(wi / d2.sqrt());
        if cos == 0.0 {
            return None;
        }
        s.pdf *= d2 / cos;
        if !s.pdf.is_finite() {
            return None;
        }
        Some(s)
    }

    /// The world centre and radius when this is a full sphere under a similarity transform.
    fn full_sphere_in_world(&self) -> Option<(Vec3, f32)> {
        if let QuadricKind::Sphere {
            radius,
            z_min,
            z_max,
            phi_max,
            ..
        } = self.kind
        {
            if self.similarity && z_min <= -radius && z_max >= radius && phi_max >= 2.0 * PI {
                return Some((self.object_to_world.point(Vec3::ZERO), radius * self.scale));
            }
        }
        None
    }

    /// The density of every direction [`Self::sample_from`] gives from `ref_p` when it
    /// samples the cone that a full sphere subtends there (the same value as its samples
    /// carry); None when it samples otherwise.
    pub fn cone_pdf_from(&self, ref_p: Vec3) -> Option<f32> {
        let (center, radius) = self.world_sphere?;
        let dc2 = ref_p.distance_squared(center);
        if !samples_by_cone(dc2, radius) {
            return None;
        }
        Some(cone_pdf(one_minus_cos_max(dc2, radius)))
    }

    /// Solid-angle density of [`Self::sample_from`] for the direction `wi` from `ref_p`
    /// that hits this shape at `si`.
    pub fn pdf_from(&self, ref_p: Vec3, si: &SurfaceInteraction) -> f32 {
        if let Some(pdf) = self.cone_pdf_from(ref_p) {
            return pdf;
        }
        let wi = si.p - ref_p;
        let d2 = wi.length_squared();
        let cos = si.n.abs_dot(wi.normalize());
        if cos == 0.0 {
            return 0.0;
        }
        self.pdf_area(si) * d2 / cos
    }
}

/// True when a full sphere is sampled, from a point at squared distance `dc2` from its
/// centre, by the cone of directions it subtends (pbrt-v3's choice, with a margin so that
/// points on the surface count as inside); nearer points sample its whole area.
#[inline]
fn samples_by_cone(dc2: f32, radius: f32) -> bool {
    dc2 > radius * radius * 1.0001
}

/// 1 − cos θmax of the cone that a sphere of radius `radius` subtends from squared distance
/// `dc2` to its centre (outside it), as sin²θmax / (1 + cos θmax), which keeps its precision for the small cones of distant lights (killeroo-simple's
/// sphere: 1 − cos θmax = 2·10⁻⁴, a third of whose digits the subtraction would lose).
#[inline]
fn one_minus_cos_max(dc2: f32, radius: f32) -> f32 {
    let sin2_max = (radius * radius / dc2).min(1.0);
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    sin2_max / (1.0 + cos_max)
}

/// The density of directions uniform in a cone with 1 − cos θmax = `one_minus_cos`.
#[inline]
fn cone_pdf(one_minus_cos: f32) -> f32 {
    1.0 / (2.0 * PI * one_minus_cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_sphere(t: Transform) -> Quadric {
        Quadric::new(QuadricKind::sphere(1.0, -1.0, 1.0, 360.0), t, false, NONE)
    }

    #[test]
    fn rays_leaving_a_sphere_from_outside_never_hit_it_and_rays_coming_back_do() {
        // The early rejection in `object_hit` (outside and moving away) against its
        // converse: the same points, the direction reversed towards the sphere.
        let t =
            Transform::translate(vec3(0.3, -0.2, 4.0)) * Transform::scale(1.5, 1.5, 1.5).unwrap();
        let s = unit_sphere(t);
        let mut rng = crate::sampling::Rng::new(7);
        let centre = vec3(0.3, -0.2, 4.0);
        for _ in 0..2000 {
            let n = crate::sampling::uniform_sample_sphere(rng.uniform2());
            // On the surface (offset outward by a hair) or well away from it.
            let dist = if rng.uniform() < 0.5 {
                1.5 * 1.0001
            } else {
                1.5 + 3.0 * rng.uniform()
            };
            let o = centre + n * dist;
            let mut d = crate::sampling::uniform_sample_sphere(rng.uniform2());
            if d.dot(n) < 0.0 {
                d = -d;
            }
            let away = Ray::new(o, d, f32::INFINITY);
            assert_eq!(s.intersect_t(&away), None, "{o:?} {d:?}");
            let back = Ray::new(o, -n, f32::INFINITY);
            assert!(s.intersect_t(&back).is_some(), "{o:?}");
        }
    }

    #[test]
    fn hits_at_the_accepted_t_match_a_rerun_of_the_test() {
        // `hit_at` moves the ray point at the accepted t onto the surface instead of solving
        // again: the same point and φ as the re-run test, to rounding.
        let t =
            Transform::translate(vec3(0.3, -0.2, 4.0)) * Transform::scale(1.5, 1.5, 1.5).unwrap();
        let shapes = [
            QuadricKind::sphere(1.0, -1.0, 1.0, 360.0),
            QuadricKind::sphere(1.0, -0.5, 0.8, 270.0),
            QuadricKind::disk(0.2, 1.0, 0.3, 300.0),
            QuadricKind::cylinder(0.8, -1.0, 1.0, 360.0),
        ];
        let mut rng = crate::sampling::Rng::new(3);
        for kind in shapes {
            let q = Quadric::new(kind, t, false, NONE);
            let mut hits = 0;
            for _ in 0..4000 {
                let target = vec3(0.3, -0.2, 4.0)
                    + crate::sampling::uniform_sample_sphere(rng.uniform2()) * 1.6;
                let o = vec3(rng.uniform() - 0.5, rng.uniform() - 0.5, -1.0);
                let ray = Ray::new(o, (target - o).normalize(), f32::INFINITY);
                let Some(th) = q.intersect_t(&ray) else {
                    continue;
                };
                let mut r = ray;
                r.t_max = crate::geometry::next_float_up(th) * (1.0 + 4.0 * f32::EPSILON);
                let old = q.object_hit(&r, true).unwrap();
                let new = q.hit_at(&ray, th).unwrap();
                let dp = (0..3)
                    .map(|k| (old.p[k] - new.p[k]).abs())
                    .fold(0.0, f64::max);
                assert!(dp < 1e-5, "{kind:?}: {:?} vs {:?}", old.p, new.p);
                assert!((old.phi - new.phi).abs() < 1e-5, "{kind:?}");
                hits += 1;
            }
            assert!(hits > 500, "{kind:?}: {hits} hits");
        }
    }

    #[test]
    fn lean_interactions_differ_only_in_what_they_skip() {
        let t = Transform::translate(vec3(0.3, -0.2, 4.0))
            * Transform::rotate(30.0, [1.0, 2.0, 0.5]).unwrap()
            * Transform::scale(1.5, 1.5, 1.5).unwrap();
        let kinds = [
            QuadricKind::sphere(1.0, -1.0, 1.0, 360.0),
            QuadricKind::sphere(1.0, -0.4, 0.8, 270.0),
            QuadricKind::disk(0.2, 1.0, 0.3, 300.0),
            QuadricKind::cylinder(1.0, -0.5, 0.7, 360.0),
        ];
        let mut rng = crate::sampling::Rng::new(11);
        for kind in kinds {
            let full = Quadric::new(kind, t, false, NONE);
            let lean = Quadric {
                lean: true,
                ..full.clone()
            };
            let mut hits = 0;
            for _ in 0..2000 {
                let o = vec3(0.3, -0.2, 4.0)
                    + crate::sampling::uniform_sample_sphere(rng.uniform2()) * 4.0;
                let j = vec3(rng.uniform(), rng.uniform(), rng.uniform()) - Vec3::splat(0.5);
                let target = vec3(0.3, -0.2, 4.0) + j * 2.0;
                let ray = Ray::new(o, target - o, f32::INFINITY);
                let Some(th) = full.intersect_t(&ray) else {
                    continue;
                };
                let (a, b) = (full.interaction(&ray, th), lean.interaction(&ray, th));
                let (a, b) = (a.unwrap(), b.unwrap());
                hits += 1;
                // Everything but (u, v) and the normal's derivatives, bit for bit.
                assert_eq!(
                    (a.p, a.p_error, a.n, a.ns, a.ss, a.dpdu, a.dpdv),
                    (b.p, b.p_error, b.n, b.ns, b.ss, b.dpdu, b.dpdv),
                    "{kind:?}"
                );
                assert_eq!(
                    (a.shading_dpdu, a.shading_dpdv, a.wo, a.t),
                    (b.shading_dpdu, b.shading_dpdv, b.wo, b.t)
                );
                assert_eq!(
                    (b.uv, b.dndu, b.dndv),
                    (vec2(0.0, 0.0), Vec3::ZERO, Vec3::ZERO)
                );
                assert!(
                    a.uv != vec2(0.0, 0.0),
                    "{kind:?}: the full hit has its (u, v)"
                );
            }
            assert!(hits > 300, "{kind:?}: {hits} hits");
        }
    }

    #[test]
    fn sphere_hits_and_normals() {
        let s = unit_sphere(Transform::translate(vec3(0.0, 0.0, 5.0)));
        let ray = Ray::new(Vec3::ZERO, vec3(0.0, 0.0, 1.0), f32::INFINITY);
        let t = s.intersect_t(&ray).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        let si = s.interaction(&ray, t).unwrap();
        assert!((si.p - vec3(0.0, 0.0, 4.0)).length() < 1e-4);
        assert!((si.n - vec3(0.0, 0.0, -1.0)).length() < 1e-4, "{:?}", si.n);
        // From inside, the far side is hit with an outward normal.
        let inside = Ray::new(vec3(0.0, 0.0, 5.0), vec3(1.0, 0.0, 0.0), f32::INFINITY);
        let t = s.intersect_t(&inside).unwrap();
        assert!((t - 1.0).abs() < 1e-5);
        let si = s.interaction(&inside, t).unwrap();
        assert!((si.n - vec3(1.0, 0.0, 0.0)).length() < 1e-4);
        // Reverse orientation flips, handedness flips back.
        let r = Quadric::new(
            QuadricKind::sphere(1.0, -1.0, 1.0, 360.0),
            Transform::IDENTITY,
            true,
            NONE,
        );
        let ray = Ray::new(vec3(0.0, 0.0, -3.0), vec3(0.0, 0.0, 1.0), f32::INFINITY);
        let si = r.interaction(&ray, r.intersect_t(&ray).unwrap()).unwrap();
        assert!(si.n.z > 0.99);
    }

    #[test]
    fn partial_sphere_and_miss() {
        let s = Quadric::new(
            QuadricKind::sphere(1.0, -0.5, 0.5, 360.0),
            Transform::IDENTITY,
            false,
            NONE,
        );
        // Through the cut-off cap: hits the inside of the far band? No: straight down the z axis misses.
        let ray = Ray::new(vec3(0.0, 0.0, 3.0), vec3(0.0, 0.0, -1.0), f32::INFINITY);
        assert!(s.intersect_t(&ray).is_none());
        let ray = Ray::new(vec3(3.0, 0.0, 0.0), vec3(-1.0, 0.0, 0.0), f32::INFINITY);
        assert!((s.intersect_t(&ray).unwrap() - 2.0).abs() < 1e-5);
        let half = Quadric::new(
            QuadricKind::sphere(1.0, -1.0, 1.0, 180.0),
            Transform::IDENTITY,
            false,
            NONE,
        );
        let ray = Ray::new(vec3(0.0, -3.0, 0.0), vec3(0.0, 1.0, 0.0), f32::INFINITY);
        // The y < 0 half is cut away: the ray enters through the open side and hits y = +1.
        assert!((half.intersect_t(&ray).unwrap() - 4.0).abs() < 1e-5);
    }

    #[test]
    fn disk_and_cylinder() {
        let d = Quadric::new(
            QuadricKind::disk(1.0, 2.0, 0.5, 360.0),
            Transform::IDENTITY,
            false,
            NONE,
        );
        let ray = Ray::new(vec3(1.0, 0.0, 3.0), vec3(0.0, 0.0, -1.0), f32::INFINITY);
        let t = d.intersect_t(&ray).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        let si = d.interaction(&ray, t).unwrap();
        assert!(si.n.z > 0.999);
        let hole = Ray::new(vec3(0.2, 0.0, 3.0), vec3(0.0, 0.0, -1.0), f32::INFINITY);
        assert!(d.intersect_t(&hole).is_none());
        let c = Quadric::new(
            QuadricKind::cylinder(1.0, -1.0, 1.0, 360.0),
            Transform::IDENTITY,
            false,
            NONE,
        );
        let ray = Ray::new(vec3(5.0, 0.0, 0.5), vec3(-1.0, 0.0, 0.0), f32::INFINITY);
        let t = c.intersect_t(&ray).unwrap();
        assert!((t - 4.0).abs() < 1e-5);
        let si = c.interaction(&ray, t).unwrap();
        assert!(si.n.x > 0.999);
        let above = Ray::new(vec3(5.0, 0.0, 1.5), vec3(-1.0, 0.0, 0.0), f32::INFINITY);
        assert!(c.intersect_t(&above).is_none());
    }

    #[test]
    fn area_sampling_pdfs() {
        let s = unit_sphere(Transform::scale(2.0, 2.0, 2.0).unwrap());
        assert!((s.area() - 16.0 * PI).abs() < 1e-3);
        let smp = s.sample_area([0.3, 0.7]);
        assert!((smp.p.length() - 2.0).abs() < 1e-4);
        assert!((smp.pdf - 1.0 / (16.0 * PI)).abs() < 1e-6);
        let d = Quadric::new(
            QuadricKind::disk(0.0, 1.0, 0.0, 360.0),
            Transform::scale(1.0, 3.0, 1.0).unwrap(),
            false,
            NONE,
        );
        assert!((d.area() - 3.0 * PI).abs() < 1e-3);
        assert!((d.sample_area([0.2, 0.9]).pdf - 1.0 / (3.0 * PI)).abs() < 1e-5);
    }

    #[test]
    fn full_sphere_area_samples_are_uniform_on_the_world_sphere() {
        let c = vec3(150.0, 120.0, 20.0);
        let t = Transform::translate(c)
            * Transform::rotate(40.0, [1.0, 1.0, 0.0]).unwrap()
            * Transform::scale(3.0, 3.0, 3.0).unwrap();
        for reverse in [false, true] {
            let s = Quadric::new(QuadricKind::sphere(1.0, -1.0, 1.0, 360.0), t, reverse, NONE);
            let mut rng = crate::sampling::Rng::new(11);
            let n = 20000;
            let (mut mean, mut zz) = (Vec3::ZERO, 0.0f64);
            for _ in 0..n {
                let smp = s.sample_area(rng.uniform2());
                let d = (smp.p - c) / 3.0;
                assert!((d.length() - 1.0).abs() < 1e-5);
                assert!(smp.p_error.x >= 0.0 && smp.p_error.max_component() < 1e-3);
                let outward = smp.n.dot(d);
                assert!((outward - if reverse { -1.0 } else { 1.0 }).abs() < 1e-4);
                assert!((smp.pdf - 1.0 / (36.0 * PI)).abs() < 1e-7);
                mean += d / n as f32;
                zz += (d.z * d.z) as f64 / n as f64;
            }
            // Uniform on the sphere: zero mean, E[z²] = 1/3 (standard errors ~0.004, 0.002).
            assert!(mean.length() < 0.03, "{mean:?}");
            assert!((zz - 1.0 / 3.0).abs() < 0.01, "{zz}");
        }
    }

    #[test]
    fn cone_samples_are_the_first_hits_of_their_directions_with_a_precise_density() {
        let c = vec3(1.0, -2.0, 3.0);
        let mut rng = crate::sampling::Rng::new(8);
        // killeroo-simple's light (1 − cos θmax = 2·10⁻⁴), a near sphere and one between.
        for (r, dist) in [(3.0f32, 150.0f32), (1.0, 1.3), (0.5, 40.0)] {
            let t = Transform::translate(c) * Transform::rotate(30.0, [0.0, 1.0, 1.0]).unwrap();
            let q = Quadric::new(QuadricKind::sphere(r, -r, r, 360.0), t, false, NONE);
            let sin2 = (f64::from(r) / f64::from(dist)).powi(2);
            let exact = 1.0 / (2.0 * std::f64::consts::PI * sin2 / (1.0 + (1.0 - sin2).sqrt()));
            let (mut worst, mut off) = (0.0f32, 0);
            for _ in 0..5000 {
                let p = c + crate::sampling::uniform_sample_sphere(rng.uniform2()) * dist;
                let s = q.sample_from(p, rng.uniform2()).expect("a sample");
                assert!(((s.p - c).length() - r).abs() <= 1e-5 * (r + dist), "{s:?}");
                assert!(s.n.dot(p - s.p) >= 0.0, "the far side: {s:?}");
                let rel = (f64::from(s.pdf) - exact).abs() / exact;
                assert!(rel < 2e-6, "pdf {} against {exact}", s.pdf);
                let d = (s.p - p).normalize();
                let t = q.intersect_t(&Ray::new(p, d, f32::INFINITY));
                let miss = t.map_or(f32::INFINITY, |t| (p + d * t).distance(s.p));
                worst = worst.max(miss);
                off += usize::from(miss > 1e-4 * (r + dist));
            }
            // Only grazing directions, where the hit moves fastest with the direction, may
            // land a little off their sample.
            assert!(
                off <= 25 && worst < 2e-2 * r,
                "r {r}: {off} off, worst {worst}"
            );
        }
    }

    #[test]
    fn shapes_that_cannot_shadow_their_own_samples() {
        let c = vec3(150.0, 120.0, 20.0);
        let t = Transform::translate(c)
            * Transform::rotate(40.0, [1.0, 1.0, 0.0]).unwrap()
            * Transform::scale(3.0, 3.0, 3.0).unwrap();
        let sphere = Quadric::new(QuadricKind::sphere(1.0, -1.0, 1.0, 360.0), t, false, NONE);
        let disk = Quadric::new(QuadricKind::disk(0.0, 1.0, 0.0, 360.0), t, false, NONE);
        let cylinder = Quadric::new(QuadricKind::cylinder(1.0, -1.0, 1.0, 360.0), t, false, NONE);
        let mut rng = crate::sampling::Rng::new(5);
        // Self-shadowed samples: the shortcut must never skip one (up to rounding at grazing
        // angles), and the cylinder shows that they exist where it is not taken.
        let shadowed = |q: &Quadric, rng: &mut crate::sampling::Rng, scale: f32| {
            let (mut skipped, mut hit, mut tested) = (0, 0, 0);
            for _ in 0..20000 {
                let dir = crate::sampling::uniform_sample_sphere(rng.uniform2());
                let p = c + dir * (scale * (0.05 + 2.0 * rng.uniform()));
                let Some(smp) = q.sample_from(p, rng.uniform2()) else {
                    continue;
                };
                tested += 1;
                let ray = Ray::new(p, smp.p - p, 1.0 - 1e-3);
                let blocked = q.intersect_t(&ray).is_some();
                if q.cannot_shadow_samples_from(p) {
                    skipped += 1;
                    hit += usize::from(blocked);
                } else if blocked {
                    hit += 1_000_000;
                }
            }
            (skipped, hit, tested)
        };
        let (skipped, hit, tested) = shadowed(&sphere, &mut rng, 3.0);
        assert!(
            skipped > tested * 9 / 10 && hit <= tested / 1000,
            "{skipped} {hit}"
        );
        let (skipped, hit, tested) = shadowed(&disk, &mut rng, 3.0);
        assert!(skipped == tested && hit <= tested / 1000, "{skipped} {hit}");
        let (skipped, hit, _) = shadowed(&cylinder, &mut rng, 3.0);
        assert!(skipped == 0 && hit >= 1_000_000, "{skipped} {hit}");
        // Just outside the sphere the whole area is sampled: no shortcut there.
        let p = c + vec3(3.0 * 1.00001, 0.0, 0.0);
        assert!(!sphere.cannot_shadow_samples_from(p));
        assert!(sphere.cannot_shadow_samples_from(c + vec3(4.0, 0.0, 0.0)));
        assert!(sphere.cannot_shadow_samples_from(c + vec3(1.0, 0.0, 0.0)));
    }
}
