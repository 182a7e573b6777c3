//! RGB spectra: Caustica, like pbrt-v3's default build, renders in linear sRGB.
//! Sampled spectra and blackbodies from scene files are converted to RGB on input
//! (see [`crate::spectral`]).

use std::ops::{Add, AddAssign, Div, DivAssign, Index, IndexMut, Mul, MulAssign, Sub};

/// A linear RGB triple.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rgb {
    /// red
    pub r: f32,
    /// green
    pub g: f32,
    /// blue
    pub b: f32,
}

/// Shorthand constructor.
#[inline(always)]
pub const fn rgb(r: f32, g: f32, b: f32) -> Rgb {
    Rgb { r, g, b }
}

impl Rgb {
    /// Black.
    pub const BLACK: Rgb = rgb(0.0, 0.0, 0.0);
    /// White (1, 1, 1).
    pub const WHITE: Rgb = rgb(1.0, 1.0, 1.0);

    /// All channels `v`.
    #[inline(always)]
    pub const fn splat(v: f32) -> Rgb {
        rgb(v, v, v)
    }
    /// From an array.
    #[inline(always)]
    pub const fn from_array(a: [f32; 3]) -> Rgb {
        rgb(a[0], a[1], a[2])
    }
    /// To an array.
    #[inline(always)]
    pub const fn to_array(self) -> [f32; 3] {
        [self.r, self.g, self.b]
    }
    /// True when every channel is zero: the three comparisons combined without branches
    /// (short-circuited, each float `==` was two conditional jumps, the second for NaN:
    /// the Cornell box's path-traced frame took 0.2 % more instructions, coffee's SPPM
    /// frame 0.4 %).
    #[inline(always)]
    pub fn is_black(&self) -> bool {
        (self.r == 0.0) & (self.g == 0.0) & (self.b == 0.0)
    }
    /// Luminance (the Y of XYZ for linear sRGB primaries).
    #[inline(always)]
    pub fn luminance(&self) -> f32 {
        0.212671 * self.r + 0.715160 * self.g + 0.072169 * self.b
    }
    /// Largest channel.
    #[inline(always)]
    pub fn max_component(&self) -> f32 {
        self.r.max(self.g).max(self.b)
    }
    /// Mean of the channels.
    #[inline(always)]
    pub fn average(&self) -> f32 {
        (self.r + self.g + self.b) / 3.0
    }
    /// True when every channel is finite.
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        self.r.is_finite() && self.g.is_finite() && self.b.is_finite()
    }
    /// True when any channel is NaN.
    #[inline(always)]
    pub fn has_nan(&self) -> bool {
        self.r.is_nan() || self.g.is_nan() || self.b.is_nan()
    }
    /// Channel-wise map.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f32) -> f32) -> Rgb {
        rgb(f(self.r), f(self.g), f(self.b))
    }
    /// Channel-wise clamp.
    #[inline(always)]
    pub fn clamp(self, lo: f32, hi: f32) -> Rgb {
        self.map(|v| v.clamp(lo, hi))
    }
    /// Channel-wise square root.
    #[inline(always)]
    pub fn sqrt(self) -> Rgb {
        self.map(f32::sqrt)
    }
    /// Channel-wise division that yields 0 where the divisor is 0.
    #[inline(always)]
    pub fn safe_div(self, o: Rgb) -> Rgb {
        let d = |a: f32, b: f32| if b != 0.0 { a / b } else { 0.0 };
        rgb(d(self.r, o.r), d(self.g, o.g), d(self.b, o.b))
    }
    /// Channel-wise exponential.
    #[inline(always)]
    pub fn exp(self) -> Rgb {
        self.map(f32::exp)
    }
}

impl Add for Rgb {
    type Output = Rgb;
    #[inline(always)]
    fn add(self, o: Rgb) -> Rgb {
        rgb(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}
impl Sub for Rgb {
    type Output = Rgb;
    #[inline(always)]
    fn sub(self, o: Rgb) -> Rgb {
        rgb(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}
impl Mul for Rgb {
    type Output = Rgb;
    #[inline(always)]
    fn mul(self, o: Rgb) -> Rgb {
        rgb(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}
impl Mul<f32> for Rgb {
    type Output = Rgb;
    #[inline(always)]
    fn mul(self, s: f32) -> Rgb {
        rgb(self.r * s, self.g * s, self.b * s)
    }
}
impl Mul<Rgb> for f32 {
    type Output = Rgb;
    #[inline(always)]
    fn mul(self, c: Rgb) -> Rgb {
        c * self
    }
}
impl Div<f32> for Rgb {
    type Output = Rgb;
    #[inline(always)]
    fn div(self, s: f32) -> Rgb {
        let inv = 1.0 / s;
        rgb(self.r * inv, self.g * inv, self.b * inv)
    }
}
impl Div for Rgb {
    type Output = Rgb;
    #[inline(always)]
    fn div(self, o: Rgb) -> Rgb {
        rgb(self.r / o.r, self.g / o.g, self.b / o.b)
    }
}
impl AddAssign for Rgb {
    #[inline(always)]
    fn add_assign(&mut self, o: Rgb) {
        *self = *self + o;
    }
}
impl MulAssign for Rgb {
    #[inline(always)]
    fn mul_assign(&mut self, o: Rgb) {
        *self = *self * o;
    }
}
impl MulAssign<f32> for Rgb {
    #[inline(always)]
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl DivAssign<f32> for Rgb {
    #[inline(always)]
    fn div_assign(&mut self, s: f32) {
        *self = *self / s;
    }
}
impl Index<usize> for Rgb {
    type Output = f32;
    #[inline(always)]
    fn index(&self, i: usize) -> &f32 {
        match i {
            0 => &self.r,
            1 => &self.g,
            _ => &self.b,
        }
    }
}
impl IndexMut<usize> for Rgb {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut f32 {
        match i {
            0 => &mut self.r,
            1 => &mut self.g,
            _ => &mut self.b,
        }
    }
}
