//! The importance of light-BVH children evaluated four at a time in SIMD lanes: a [`Quad`]
//! holds the two children of two interior nodes (lanes 0, 1 and 2, 3). Every step down the
//! tree needs both children of a node, and the scalar [`Importance::at`] spent two square
//! roots, a division and a reciprocal per child one after the other; a small tree's quads
//! are all evaluated at once before the walk, which then only looks values up (see
//! [`super::LightBvh`]).
//!
//! [`Quad::at`] performs, lane by lane, exactly the operations of [`Importance::at`] in the
//! same order (IEEE single precision, no fused multiply-adds), so the two agree bit for bit
//! (up to the sign of a zero); the tests check this. Its maxima are `fast_max` (SSE `maxps`,
//! which returns the second operand when either is NaN): the second operand is never NaN
//! here (a constant or a box's squared half diagonal), so that is `f32::max`'s result too.

use super::Importance;
use crate::geometry::Vec3;
use wide::f32x4;

/// Four [`Importance`]s side by side, one per lane: the two children of one interior node in
/// lanes 0 and 1 (slot 0), those of another in lanes 2 and 3 (slot 1). Unused lanes are
/// zero and their values meaningless.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
pub(super) struct Quad {
    cx: [f32; 4],
    cy: [f32; 4],
    cz: [f32; 4],
    half_diag2: [f32; 4],
    wx: [f32; 4],
    wy: [f32; 4],
    wz: [f32; 4],
    phi: [f32; 4],
    cos_o: [f32; 4],
    sin_o: [f32; 4],
    cos_e: [f32; 4],
    /// ANDed with cos θw: clears the sign bit for two-sided lights, keeps it otherwise
    abs_mask: [f32; 4],
}

#[inline(always)]
fn lanes(v: [f32; 4]) -> f32x4 {
    f32x4::from_array(v)
}

#[inline(always)]
fn splat(v: f32) -> f32x4 {
    f32x4::splat(v)
}

/// cos(max(0, a − b)) lane by lane, as `cos_sub_clamped`.
#[inline(always)]
fn cos_sub_clamped(cos_a: f32x4, sin_a: f32x4, cos_b: f32x4, sin_b: f32x4) -> f32x4 {
    cos_a
        .simd_gt(cos_b)
        .select(splat(1.0), cos_a * cos_b + sin_a * sin_b)
}

/// sin from cos lane by lane, as `sin_from_cos`.
#[inline(always)]
fn sin_from_cos(c: f32x4) -> f32x4 {
    (splat(1.0) - c * c).fast_max(splat(0.0)).sqrt()
}

impl Quad {
    /// Puts the children `a` and `b` of one node in slot `slot` (0 or 1): lanes `2 slot` and
    /// `2 slot + 1`.
    pub(super) fn set(&mut self, slot: usize, a: &Importance, b: &Importance) {
        let mask = |i: &Importance| {
            f32::from_bits(if i.two_sided {
                0x7fff_ffff
            } else {
                0xffff_ffff
            })
        };
        let (la, lb) = (2 * (slot & 1), 2 * (slot & 1) + 1);
        let mut put = |field: fn(&mut Quad) -> &mut [f32; 4], f: fn(&Importance) -> f32| {
            let v = field(self);
            v[la] = f(a);
            v[lb] = f(b);
        };
        put(|q| &mut q.cx, |i| i.centre.x);
        put(|q| &mut q.cy, |i| i.centre.y);
        put(|q| &mut q.cz, |i| i.centre.z);
        put(|q| &mut q.half_diag2, |i| i.half_diag2);
        put(|q| &mut q.wx, |i| i.w.x);
        put(|q| &mut q.wy, |i| i.w.y);
        put(|q| &mut q.wz, |i| i.w.z);
        put(|q| &mut q.phi, |i| i.phi);
        put(|q| &mut q.cos_o, |i| i.cos_theta_o);
        put(|q| &mut q.sin_o, |i| i.sin_theta_o);
        put(|q| &mut q.cos_e, |i| i.cos_theta_e);
        put(|q| &mut q.abs_mask, mask);
    }

    /// The four lanes' importance at `p` with normal `n`: [`Importance::at`] of each.
    #[inline(always)]
    pub(super) fn at(&self, p: Vec3, n: Vec3) -> [f32; 4] {
        self.lanes_at(p, n).to_array()
    }

    /// [`Self::at`] as a vector.
    #[inline(always)]
    pub(super) fn lanes_at(&self, p: Vec3, n: Vec3) -> f32x4 {
        let (dx, dy, dz) = (
            splat(p.x) - lanes(self.cx),
            splat(p.y) - lanes(self.cy),
            splat(p.z) - lanes(self.cz),
        );
        let d2 = dx * dx + dy * dy + dz * dz;
        let half_diag2 = lanes(self.half_diag2);
        let d2c = d2.fast_max(half_diag2).fast_max(splat(1e-20));
        let inside = d2.simd_le(half_diag2);
        let s2 = half_diag2 / d2;
        let cos_u = inside.select(splat(-1.0), (splat(1.0) - s2).fast_max(splat(0.0)).sqrt());
        let sin_u = inside.select(splat(0.0), s2.sqrt());
        let inv = splat(1.0) / d2.sqrt();
        let away = d2.simd_gt(splat(0.0));
        let (wix, wiy, wiz) = (
            away.select(dx * inv, splat(0.0)),
            away.select(dy * inv, splat(0.0)),
            away.select(dz * inv, splat(0.0)),
        );
        let cos_w = lanes(self.wx) * wix + lanes(self.wy) * wiy + lanes(self.wz) * wiz;
        let cos_w = cos_w & lanes(self.abs_mask);
        let sin_w = sin_from_cos(cos_w);
        let (cos_o, sin_o) = (lanes(self.cos_o), lanes(self.sin_o));
        let cos_x = cos_o * cos_u - sin_o * sin_u;
        let sin_x = sin_o * cos_u + cos_o * sin_u;
        let cos_p = cos_o
            .simd_le(-cos_u)
            .select(splat(1.0), cos_sub_clamped(cos_w, sin_w, cos_x, sin_x));
        let dark = cos_p.simd_lt(lanes(self.cos_e));
        let cos_i = if n == Vec3::ZERO {
            splat(1.0)
        } else {
            let c = (splat(n.x) * wix + splat(n.y) * wiy + splat(n.z) * wiz).abs();
            cos_sub_clamped(c, sin_from_cos(c), cos_u, sin_u)
        };
        let v = lanes(self.phi) * cos_p * cos_i / d2c;
        let v = v.is_finite().select(v.fast_max(splat(0.0)), splat(0.0));
        dark.select(splat(0.0), v)
    }
}
