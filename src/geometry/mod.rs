//! Vectors, rays, bounds, transforms, shading frames and robust ray spawning.

pub mod animated;
pub mod dvec;
pub mod simd;
mod transform;
mod vector;

pub use transform::{invert, matrix_from_pbrt, Mat4, Transform};
pub use vector::{coordinate_system, vec2, vec3, Vec2, Vec3};

/// π as f32.
pub const PI: f32 = std::f32::consts::PI;
/// 1/π.
pub const INV_PI: f32 = std::f32::consts::FRAC_1_PI;
/// 1/(2π).
pub const INV_2PI: f32 = 0.5 * std::f32::consts::FRAC_1_PI;
/// 1/(4π).
pub const INV_4PI: f32 = 0.25 * std::f32::consts::FRAC_1_PI;

/// Half an ulp of 1.0: the machine epsilon of rounding error analysis.
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// The bound γ_n = nε/(1 − nε) of n successive roundings (pbrt-v3 §3.9.2).
#[inline(always)]
pub fn gamma(n: i32) -> f32 {
    (n as f32 * MACHINE_EPSILON) / (1.0 - n as f32 * MACHINE_EPSILON)
}

/// The next representable f32 above `v`.
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// The next representable f32 below `v`.
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// A ray with origin, direction and parametric extent (0, t_max).
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// origin
    pub o: Vec3,
    /// direction (not necessarily unit)
    pub d: Vec3,
    /// parametric end
    pub t_max: f32,
    /// time within the shutter interval (moving geometry is placed at this time)
    pub time: f32,
}

impl Ray {
    /// A ray at time 0.
    #[inline(always)]
    pub fn new(o: Vec3, d: Vec3, t_max: f32) -> Ray {
        Ray {
            o,
            d,
            t_max,
            time: 0.0,
        }
    }

    /// The same ray at another time.
    #[inline(always)]
    pub fn at_time(mut self, time: f32) -> Ray {
        self.time = time;
        self
    }
    /// The point at parameter t.
    #[inline(always)]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    /// lower corner
    pub min: Vec3,
    /// upper corner
    pub max: Vec3,
}

impl Default for Bounds3 {
    fn default() -> Self {
        Bounds3::EMPTY
    }
}

impl Bounds3 {
    /// The empty box (union identity).
    pub const EMPTY: Bounds3 = Bounds3 {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    /// The box of one point.
    #[inline(always)]
    pub fn point(p: Vec3) -> Bounds3 {
        Bounds3 { min: p, max: p }
    }
    /// The box of two corner points in any order.
    #[inline(always)]
    pub fn new(a: Vec3, b: Vec3) -> Bounds3 {
        Bounds3 {
            min: a.min(b),
            max: a.max(b),
        }
    }
    /// Union with a point.
    #[inline(always)]
    pub fn union_point(self, p: Vec3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }
    /// Union with a box.
    #[inline(always)]
    pub fn union(self, b: Bounds3) -> Bounds3 {
        Bounds3 {
            min: self.min.min(b.min),
            max: self.max.max(b.max),
        }
    }
    /// True when it contains nothing.
    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }
    /// max − min.
    #[inline(always)]
    pub fn diagonal(&self) -> Vec3 {
        self.max - self.min
    }
    /// Centre.
    #[inline(always)]
    pub fn centroid(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    /// Surface area (0 for an empty box).
    #[inline(always)]
    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let d = self.diagonal();
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
    /// Axis of greatest extent.
    #[inline(always)]
    pub fn max_extent(&self) -> usize {
        self.diagonal().max_dimension()
    }
    /// Position of `p` relative to the box: 0 at min, 1 at max, per axis.
    #[inline(always)]
    pub fn offset(&self, p: Vec3) -> Vec3 {
        let mut o = p - self.min;
        let d = self.diagonal();
        if d.x > 0.0 {
            o.x /= d.x;
        }
        if d.y > 0.0 {
            o.y /= d.y;
        }
        if d.z > 0.0 {
            o.z /= d.z;
        }
        o
    }
    /// Whether `p` lies inside (inclusive).
    #[inline(always)]
    pub fn inside(&self, p: Vec3) -> bool {
        p.x >= self.min.x
            && p.x <= self.max.x
            && p.y >= self.min.y
            && p.y <= self.max.y
            && p.z >= self.min.z
            && p.z <= self.max.z
    }
    /// The bounding sphere (centre, radius).
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        if self.is_empty() {
            return (Vec3::ZERO, 0.0);
        }
        let c = self.centroid();
        (c, c.distance(self.max))
    }
}

/// An orthonormal frame (shading frame): `x`, `y`, `z` unit and mutually perpendicular.
#[derive(Clone, Copy, Debug, Default)]
pub struct Frame {
    /// tangent
    pub x: Vec3,
    /// bitangent
    pub y: Vec3,
    /// normal
    pub z: Vec3,
}

impl Frame {
    /// A frame around `z` (unit) with an arbitrary tangent.
    pub fn from_z(z: Vec3) -> Frame {
        let (x, y) = coordinate_system(z);
        Frame { x, y, z }
    }
    /// A frame with normal `n` (unit) and tangent as close as possible to `s`.
    pub fn from_normal_tangent(n: Vec3, s: Vec3) -> Frame {
        let s = s - n * n.dot(s);
        let l = s.length();
        if l > 1e-12 && l.is_finite() {
            let x = s / l;
            Frame {
                x,
                y: n.cross_fast(x),
                z: n,
            }
        } else {
            Frame::from_z(n)
        }
    }
    /// World to local.
    #[inline(always)]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        vec3(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }
    /// Local to world.
    #[inline(always)]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.x * v.x + self.y * v.y + self.z * v.z
    }
}

/// Offsets a ray origin `p` (with absolute error bound `p_err`) along the geometric normal
/// `n` to the side of `w`, far enough that a ray leaving it cannot re-hit the surface it
/// was computed on (pbrt-v3 §3.9.5), then rounds away from the surface.
#[inline]
pub fn offset_ray_origin(p: Vec3, p_err: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_err);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    round_away3(p + offset, offset)
}

/// [`round_away`] of the three components at once, in SIMD lanes (the same bits: the same
/// integer steps and selections, written with lane masks; tested against [`round_away`]).
/// Every spawned ray rounds its origin, and a shadow ray its end too: the scalar form was
/// about a hundred instructions a point.
#[inline(always)]
fn round_away3(v: Vec3, dir: Vec3) -> Vec3 {
    use wide::{f32x4, u32x4};
    const SIGN: u32 = 0x8000_0000;
    let bits = f32x4::from_array([v.x, v.y, v.z, 0.0]).to_bits();
    let dir = f32x4::from_array([dir.x, dir.y, dir.z, 0.0]);
    let mag = bits & u32x4::splat(!SIGN);
    let v_neg = (bits & u32x4::splat(SIGN)).simd_eq(u32x4::splat(SIGN));
    let down = dir.simd_lt(f32x4::ZERO).to_bits();
    // Towards the side of v's own sign the magnitude grows (bits + 1), otherwise it shrinks.
    let same = !(v_neg ^ down);
    let one = u32x4::splat(1);
    let stepped = same.select(bits + one, bits - one);
    // ±0 steps to the smallest subnormal of the direction's sign; an infinity in the
    // direction of the step stays.
    let tiny = one | (down & u32x4::splat(SIGN));
    let stepped = mag.simd_eq(u32x4::ZERO).select(tiny, stepped);
    let inf = mag.simd_eq(u32x4::splat(0x7f80_0000)) & same;
    let stepped = inf.select(bits, stepped);
    let moved = dir.simd_ne(f32x4::ZERO).to_bits();
    let out = f32x4::from_bits(moved.select(stepped, bits)).to_array();
    vec3(out[0], out[1], out[2])
}

/// `next_float_up(v)` when `dir > 0`, `next_float_down(v)` when `dir < 0`, else `v`; without
/// data-dependent branches (the sign of an offset is as good as random, and mispredicted
/// branches cost more than the arithmetic).
#[cfg_attr(not(test), allow(dead_code))]
#[inline(always)]
fn round_away(v: f32, dir: f32) -> f32 {
    let bits = v.to_bits();
    let mag = bits & 0x7fff_ffff;
    let v_neg = bits >> 31;
    let down = (dir < 0.0) as u32;
    // Towards the side of v's own sign the magnitude grows (bits + 1), otherwise it shrinks.
    let stepped = if v_neg == down {
        bits.wrapping_add(1)
    } else {
        bits.wrapping_sub(1)
    };
    // ±0 steps to the smallest subnormal of the direction's sign; an infinity in the
    // direction of the step stays.
    let stepped = if mag == 0 { 1 | (down << 31) } else { stepped };
    let stepped = if mag == 0x7f80_0000 && v_neg == down {
        bits
    } else {
        stepped
    };
    if dir != 0.0 {
        f32::from_bits(stepped)
    } else {
        v
    }
}

/// The smallest relative scale of the shadow-ray end shortening.
pub const SHADOW_EPSILON: f32 = 1e-4;

/// Spherical direction from sin/cos θ and φ.
#[inline]
pub fn spherical_direction(sin_theta: f32, cos_theta: f32, phi: f32) -> Vec3 {
    let (sp, cp) = phi.sin_cos();
    vec3(sin_theta * cp, sin_theta * sp, cos_theta)
}

/// θ of a unit vector (angle from +z).
#[inline]
pub fn spherical_theta(v: Vec3) -> f32 {
    v.z.clamp(-1.0, 1.0).acos()
}

/// φ of a vector, in [0, 2π).
#[inline]
pub fn spherical_phi(v: Vec3) -> f32 {
    let p = v.y.atan2(v.x);
    if p < 0.0 {
        p + 2.0 * PI
    } else {
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_away_matches_next_float_up_and_down() {
        let mut rng = crate::sampling::Rng::new(17);
        let mut values = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::from_bits(1),
            f32::from_bits(0x8000_0001),
            f32::MAX,
            -f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for _ in 0..10000 {
            let e = (rng.uniform() * 80.0 - 40.0) as i32;
            let s = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            values.push(s * rng.uniform() * 2f32.powi(e));
        }
        for &v in &values {
            for dir in [1.0, -1.0, 0.0, -0.0, 1e-30, -1e-30] {
                let want = if dir > 0.0 {
                    next_float_up(v)
                } else if dir < 0.0 {
                    next_float_down(v)
                } else {
                    v
                };
                let got = round_away(v, dir);
                assert_eq!(got.to_bits(), want.to_bits(), "v {v:e} dir {dir}");
            }
        }
        // The three-lane form gives the scalar bits in every lane, whatever its neighbours.
        let dirs = [1.0, -1.0, 0.0, -0.0, 1e-30, -1e-30, f32::NAN, f32::INFINITY];
        for (k, w) in values.windows(3).enumerate() {
            let d = [dirs[k % 8], dirs[(k / 8) % 8], dirs[(k / 64) % 8]];
            let got = round_away3(vec3(w[0], w[1], w[2]), vec3(d[0], d[1], d[2]));
            for (j, g) in [got.x, got.y, got.z].into_iter().enumerate() {
                let want = round_away(w[j], d[j]);
                assert_eq!(g.to_bits(), want.to_bits(), "v {:e} dir {}", w[j], d[j]);
            }
        }
    }

    #[test]
    fn next_float() {
        assert!(next_float_up(1.0) > 1.0);
        assert!(next_float_down(1.0) < 1.0);
        assert!(next_float_up(0.0) > 0.0);
        assert!(next_float_down(0.0) < 0.0);
        assert!(next_float_up(-1.0) > -1.0);
        assert_eq!(next_float_up(f32::INFINITY), f32::INFINITY);
    }

    #[test]
    fn frame_round_trip() {
        let n = vec3(0.3, -0.5, 0.8).normalize();
        let f = Frame::from_normal_tangent(n, vec3(1.0, 0.0, 0.0));
        let v = vec3(0.2, 0.7, -0.1);
        let r = f.to_world(f.to_local(v));
        assert!((r - v).length() < 1e-5);
        assert!(f.x.dot(f.y).abs() < 1e-5 && f.x.dot(f.z).abs() < 1e-5);
        assert!((f.x.cross(f.y) - f.z).length() < 1e-5);
        for z in [
            vec3(0.0, 0.0, 1.0),
            vec3(0.0, 0.0, -1.0),
            vec3(1.0, 0.0, 0.0),
        ] {
            let f = Frame::from_z(z);
            assert!((f.x.cross(f.y) - f.z).length() < 1e-5);
        }
    }

    #[test]
    fn bounds_basics() {
        let b = Bounds3::new(vec3(0.0, 0.0, 0.0), vec3(1.0, 2.0, 3.0));
        assert_eq!(b.max_extent(), 2);
        assert_eq!(b.surface_area(), 2.0 * (2.0 + 6.0 + 3.0));
        assert!(Bounds3::EMPTY.is_empty());
        assert_eq!(Bounds3::EMPTY.union(b), b);
    }
}
