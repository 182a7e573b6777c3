//! The record of a ray hitting a surface.

use crate::geometry::{offset_ray_origin, Ray, Vec2, Vec3, SHADOW_EPSILON};

/// No area light / no material marker.
pub const NONE: u32 = u32::MAX;

/// Local geometry at a ray–surface hit, in world space.
#[derive(Clone, Copy, Debug, Default)]
pub struct SurfaceInteraction {
    /// hit point
    pub p: Vec3,
    /// absolute error bound of `p`, per axis
    pub p_error: Vec3,
    /// ray parameter of the hit
    pub t: f32,
    /// geometric normal (unit), oriented by pbrt-v3's rules (shape winding, reverse
    /// orientation, handedness, and towards the shading normal where one is given)
    pub n: Vec3,
    /// surface parameterisation
    pub uv: Vec2,
    /// ∂p/∂u
    pub dpdu: Vec3,
    /// ∂p/∂v
    pub dpdv: Vec3,
    /// shading normal (unit, same hemisphere as `n`)
    pub ns: Vec3,
    /// shading tangent (unit, perpendicular to `ns`)
    pub ss: Vec3,
    /// shading ∂p/∂u and ∂p/∂v as pbrt-v3 keeps them (the unit shading frame vectors for
    /// meshes with normals, the shape's own derivatives otherwise), for bump mapping
    pub shading_dpdu: Vec3,
    /// see `shading_dpdu`
    pub shading_dpdv: Vec3,
    /// ∂n/∂u of the shading normal (for bump mapping)
    pub dndu: Vec3,
    /// ∂n/∂v of the shading normal
    pub dndv: Vec3,
    /// direction towards the ray origin (−ray.d, normalised)
    pub wo: Vec3,
    /// material index ([`NONE`]: an interface, the ray passes through)
    pub material: u32,
    /// area light index, or [`NONE`]
    pub area_light: u32,
    /// medium interface of the surface (index into the scene's `medium_interfaces`; 0: the
    /// surface does not change the medium)
    pub medium_interface: u32,
    /// time of the ray that found the hit (rays leaving the surface keep it)
    pub time: f32,
}

impl SurfaceInteraction {
    /// A ray leaving the surface in direction `d`, with its origin offset off the surface.
    #[inline]
    pub fn spawn_ray(&self, d: Vec3) -> Ray {
        let o = offset_ray_origin(self.p, self.p_error, self.n, d);
        Ray::new(o, d, f32::INFINITY).at_time(self.time)
    }

    /// A ray leaving the surface towards `p2` (a point not on a surface), stopping just short.
    #[inline]
    pub fn spawn_ray_to(&self, p2: Vec3) -> Ray {
        let o = offset_ray_origin(self.p, self.p_error, self.n, p2 - self.p);
        Ray::new(o, p2 - o, 1.0 - SHADOW_EPSILON).at_time(self.time)
    }

    /// A ray leaving the surface towards a point `p2` on another surface (with its normal and
    /// error bound); both ends are offset so that neither surface is hit.
    #[inline]
    pub fn spawn_ray_to_surface(&self, p2: Vec3, p2_err: Vec3, n2: Vec3) -> Ray {
        let o = offset_ray_origin(self.p, self.p_error, self.n, p2 - self.p);
        let t = offset_ray_origin(p2, p2_err, n2, o - p2);
        Ray::new(o, t - o, 1.0 - SHADOW_EPSILON).at_time(self.time)
    }
}
