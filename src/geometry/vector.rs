//! Three- and two-component vectors. Points, vectors and normals share one type: the
//! distinction matters only under transforms, where [`crate::geometry::Transform`] has a
//! method for each.

use std::ops::{
    Add, AddAssign, Div, DivAssign, Index, IndexMut, Mul, MulAssign, Neg, Sub, SubAssign,
};

/// A 3-vector of `f32` used for points, directions and normals.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3 {
    /// x component
    pub x: f32,
    /// y component
    pub y: f32,
    /// z component
    pub z: f32,
}

/// Shorthand constructor.
#[inline(always)]
pub const fn vec3(x: f32, y: f32, z: f32) -> Vec3 {
    Vec3 { x, y, z }
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = vec3(0.0, 0.0, 0.0);

    /// Construct from components.
    #[inline(always)]
    pub const fn new(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3 { x, y, z }
    }
    /// All components equal to `v`.
    #[inline(always)]
    pub const fn splat(v: f32) -> Vec3 {
        Vec3 { x: v, y: v, z: v }
    }
    /// From an array.
    #[inline(always)]
    pub const fn from_array(a: [f32; 3]) -> Vec3 {
        Vec3 {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
    /// To an array.
    #[inline(always)]
    pub const fn to_array(self) -> [f32; 3] {
        [self.x, self.y, self.z]
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Vec3) -> f32 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// |dot product|.
    #[inline(always)]
    pub fn abs_dot(self, o: Vec3) -> f32 {
        self.dot(o).abs()
    }
    /// Cross product, computed in f64 to avoid catastrophic cancellation (as geometric
    /// normals of thin triangles need).
    #[inline(always)]
    pub fn cross(self, o: Vec3) -> Vec3 {
        let (ax, ay, az) = (self.x as f64, self.y as f64, self.z as f64);
        let (bx, by, bz) = (o.x as f64, o.y as f64, o.z as f64);
        vec3(
            (ay * bz - az * by) as f32,
            (az * bx - ax * bz) as f32,
            (ax * by - ay * bx) as f32,
        )
    }
    /// Cross product in single precision, for vectors that are unit or nearly orthogonal
    /// (shading frames), where cancellation cannot bite.
    #[inline(always)]
    pub fn cross_fast(self, o: Vec3) -> Vec3 {
        vec3(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Squared length.
    #[inline(always)]
    pub fn length_squared(self) -> f32 {
        self.dot(self)
    }
    /// Length.
    #[inline(always)]
    pub fn length(self) -> f32 {
        self.length_squared().sqrt()
    }
    /// [`Self::normalize`], skipping the square root and division for vectors whose length
    /// is 1 to within float rounding (ray directions mostly are).
    #[inline(always)]
    pub fn normalize_near_unit(self) -> Vec3 {
        let l2 = self.length_squared();
        if (l2 - 1.0).abs() <= 4.0 * f32::EPSILON {
            self
        } else {
            self.normalize()
        }
    }

    /// Unit vector in the same direction (the zero vector stays zero).
    #[inline(always)]
    pub fn normalize(self) -> Vec3 {
        let l = self.length();
        if l > 0.0 {
            self * (1.0 / l)
        } else {
            self
        }
    }
    /// Component-wise absolute value.
    #[inline(always)]
    pub fn abs(self) -> Vec3 {
        vec3(self.x.abs(), self.y.abs(), self.z.abs())
    }
    /// Component-wise minimum.
    #[inline(always)]
    pub fn min(self, o: Vec3) -> Vec3 {
        vec3(self.x.min(o.x), self.y.min(o.y), self.z.min(o.z))
    }
    /// Component-wise maximum.
    #[inline(always)]
    pub fn max(self, o: Vec3) -> Vec3 {
        vec3(self.x.max(o.x), self.y.max(o.y), self.z.max(o.z))
    }
    /// Largest component.
    #[inline(always)]
    pub fn max_component(self) -> f32 {
        self.x.max(self.y).max(self.z)
    }
    /// Smallest component.
    #[inline(always)]
    pub fn min_component(self) -> f32 {
        self.x.min(self.y).min(self.z)
    }
    /// Index of the largest component.
    #[inline(always)]
    pub fn max_dimension(self) -> usize {
        if self.x > self.y {
            if self.x > self.z {
                0
            } else {
                2
            }
        } else if self.y > self.z {
            1
        } else {
            2
        }
    }
    /// Reorder components.
    #[inline(always)]
    pub fn permute(self, x: usize, y: usize, z: usize) -> Vec3 {
        vec3(self[x], self[y], self[z])
    }
    /// `self` flipped to lie in the hemisphere of `v`.
    #[inline(always)]
    pub fn face_forward(self, v: Vec3) -> Vec3 {
        if self.dot(v) < 0.0 {
            -self
        } else {
            self
        }
    }
    /// Component-wise product.
    #[inline(always)]
    pub fn mul_elem(self, o: Vec3) -> Vec3 {
        vec3(self.x * o.x, self.y * o.y, self.z * o.z)
    }
    /// True when every component is finite.
    #[inline(always)]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    /// Squared distance between two points.
    #[inline(always)]
    pub fn distance_squared(self, o: Vec3) -> f32 {
        (self - o).length_squared()
    }
    /// Distance between two points.
    #[inline(always)]
    pub fn distance(self, o: Vec3) -> f32 {
        (self - o).length()
    }
    /// Linear interpolation.
    #[inline(always)]
    pub fn lerp(t: f32, a: Vec3, b: Vec3) -> Vec3 {
        a * (1.0 - t) + b * t
    }
}

/// Builds two unit vectors that, with `v` (unit), form an orthonormal basis
/// (Duff et al. 2017, "Building an orthonormal basis, revisited").
#[inline]
pub fn coordinate_system(v: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(v.z);
    let a = -1.0 / (sign + v.z);
    let b = v.x * v.y * a;
    (
        vec3(1.0 + sign * v.x * v.x * a, sign * b, -sign * v.x),
        vec3(b, sign + v.y * v.y * a, -v.y),
    )
}

impl Add for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn add(self, o: Vec3) -> Vec3 {
        vec3(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn sub(self, o: Vec3) -> Vec3 {
        vec3(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Mul<f32> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, s: f32) -> Vec3 {
        vec3(self.x * s, self.y * s, self.z * s)
    }
}
impl Mul<Vec3> for f32 {
    type Output = Vec3;
    #[inline(always)]
    fn mul(self, v: Vec3) -> Vec3 {
        v * self
    }
}
impl Div<f32> for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn div(self, s: f32) -> Vec3 {
        let inv = 1.0 / s;
        vec3(self.x * inv, self.y * inv, self.z * inv)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    #[inline(always)]
    fn neg(self) -> Vec3 {
        vec3(-self.x, -self.y, -self.z)
    }
}
impl AddAssign for Vec3 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl SubAssign for Vec3 {
    #[inline(always)]
    fn sub_assign(&mut self, o: Vec3) {
        *self = *self - o;
    }
}
impl MulAssign<f32> for Vec3 {
    #[inline(always)]
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl DivAssign<f32> for Vec3 {
    #[inline(always)]
    fn div_assign(&mut self, s: f32) {
        *self = *self / s;
    }
}
impl Index<usize> for Vec3 {
    type Output = f32;
    #[inline(always)]
    fn index(&self, i: usize) -> &f32 {
        match i {
            0 => &self.x,
            1 => &self.y,
            _ => &self.z,
        }
    }
}
impl IndexMut<usize> for Vec3 {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut f32 {
        match i {
            0 => &mut self.x,
            1 => &mut self.y,
            _ => &mut self.z,
        }
    }
}

/// A 2-vector of `f32` (texture coordinates, samples, raster positions).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec2 {
    /// x (or u) component
    pub x: f32,
    /// y (or v) component
    pub y: f32,
}

/// Shorthand constructor.
#[inline(always)]
pub const fn vec2(x: f32, y: f32) -> Vec2 {
    Vec2 { x, y }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn add(self, o: Vec2) -> Vec2 {
        vec2(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn sub(self, o: Vec2) -> Vec2 {
        vec2(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f32> for Vec2 {
    type Output = Vec2;
    #[inline(always)]
    fn mul(self, s: f32) -> Vec2 {
        vec2(self.x * s, self.y * s)
    }
}
