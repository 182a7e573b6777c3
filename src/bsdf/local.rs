//! Trigonometry of directions in the local shading frame (normal = +z).

use crate::geometry::{vec3, Vec3};

/// cos θ
#[inline(always)]
pub fn cos_theta(w: Vec3) -> f32 {
    w.z
}
/// cos² θ
#[inline(always)]
pub fn cos2_theta(w: Vec3) -> f32 {
    w.z * w.z
}
/// |cos θ|
#[inline(always)]
pub fn abs_cos_theta(w: Vec3) -> f32 {
    w.z.abs()
}
/// sin² θ
#[inline(always)]
pub fn sin2_theta(w: Vec3) -> f32 {
    (1.0 - cos2_theta(w)).max(0.0)
}
/// sin θ
#[inline(always)]
pub fn sin_theta(w: Vec3) -> f32 {
    sin2_theta(w).sqrt()
}
/// tan θ
#[inline(always)]
pub fn tan_theta(w: Vec3) -> f32 {
    sin_theta(w) / cos_theta(w)
}
/// tan² θ
#[inline(always)]
pub fn tan2_theta(w: Vec3) -> f32 {
    sin2_theta(w) / cos2_theta(w)
}
/// cos φ
#[inline(always)]
pub fn cos_phi(w: Vec3) -> f32 {
    let s = sin_theta(w);
    if s == 0.0 {
        1.0
    } else {
        (w.x / s).clamp(-1.0, 1.0)
    }
}
/// sin φ
#[inline(always)]
pub fn sin_phi(w: Vec3) -> f32 {
    let s = sin_theta(w);
    if s == 0.0 {
        0.0
    } else {
        (w.y / s).clamp(-1.0, 1.0)
    }
}
/// cos² φ
#[inline(always)]
pub fn cos2_phi(w: Vec3) -> f32 {
    cos_phi(w) * cos_phi(w)
}
/// sin² φ
#[inline(always)]
pub fn sin2_phi(w: Vec3) -> f32 {
    sin_phi(w) * sin_phi(w)
}
/// Both directions on the same side of the surface.
#[inline(always)]
pub fn same_hemisphere(a: Vec3, b: Vec3) -> bool {
    a.z * b.z > 0.0
}
/// The density of a cosine-weighted reflection lobe: |cos θi| / π on the side of `wo`, 0 on
/// the other.
#[inline(always)]
pub fn lambertian_pdf(wo: Vec3, wi: Vec3) -> f32 {
    if same_hemisphere(wo, wi) {
        abs_cos_theta(wi) * crate::geometry::INV_PI
    } else {
        0.0
    }
}
/// Mirror `wo` about `n`.
#[inline(always)]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    -wo + n * (2.0 * wo.dot(n))
}
/// Refract `wi` through the interface with normal `n` (same side as `wi`) and relative
/// index η = η_i/η_t; `None` on total internal reflection.
#[inline(always)]
pub fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = n.dot(wi);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = eta * eta * sin2_i;
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wi * eta + n * (eta * cos_i - cos_t))
}
/// The +z normal.
pub const NZ: Vec3 = vec3(0.0, 0.0, 1.0);
