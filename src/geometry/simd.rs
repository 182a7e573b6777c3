//! Four f32 lanes for the wide box and triangle tests.
//!
//! On x86_64 the lanes are an SSE register (SSE and SSE2 are part of the x86_64 baseline, so
//! the instructions always exist); elsewhere a plain array with the same semantics. Every
//! operation is the IEEE single-precision operation of each lane, so code written with [`F4`]
//! gives bit for bit what the same formulas give in scalar code. `min`/`max` follow the SSE
//! rule — `max(a, b)` is `if a > b { a } else { b }` — which is also what the scalar
//! reference code uses.

/// Four f32 lanes.
#[derive(Clone, Copy, Debug)]
pub struct F4(imp::V);

/// Four lane masks (all bits set or clear per lane).
#[derive(Clone, Copy, Debug)]
pub struct M4(imp::V);

impl F4 {
    /// Loads four lanes.
    #[inline(always)]
    pub fn load(a: &[f32; 4]) -> F4 {
        F4(imp::load(a))
    }

    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(v: f32) -> F4 {
        F4(imp::splat(v))
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f32; 4] {
        imp::store(self.0)
    }

    /// `if self > o { self } else { o }` per lane.
    #[inline(always)]
    pub fn max(self, o: F4) -> F4 {
        F4(imp::max(self.0, o.0))
    }

    /// `if self < o { self } else { o }` per lane.
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        F4(imp::min(self.0, o.0))
    }

    /// The lanes rotated: `[y, z, x, w]` of `[x, y, z, w]`.
    #[inline(always)]
    pub fn yzx(self) -> F4 {
        F4(imp::yzx(self.0))
    }

    /// Each lane truncated toward zero to an `i32`; a lane that is NaN or out of `i32`'s range
    /// gives an unspecified value (`i32::MIN` on x86_64).
    #[inline(always)]
    pub fn trunc_i32(self) -> [i32; 4] {
        imp::trunc_i32(self.0)
    }

    /// Absolute value per lane (clears the sign bit).
    #[inline(always)]
    pub fn abs(self) -> F4 {
        F4(imp::abs(self.0))
    }

    /// `self <= o` per lane (false for NaN).
    #[inline(always)]
    pub fn le(self, o: F4) -> M4 {
        M4(imp::cmple(self.0, o.0))
    }

    /// `self < o` per lane.
    #[inline(always)]
    pub fn lt(self, o: F4) -> M4 {
        M4(imp::cmplt(self.0, o.0))
    }

    /// `self == o` per lane.
    #[inline(always)]
    pub fn eq(self, o: F4) -> M4 {
        M4(imp::cmpeq(self.0, o.0))
    }
}

impl M4 {
    /// Lane `j`'s truth in bit `j`.
    #[inline(always)]
    pub fn bits(self) -> u32 {
        imp::movemask(self.0)
    }
}

impl std::ops::Not for M4 {
    type Output = M4;
    /// Lanes where `self` is false.
    #[inline(always)]
    fn not(self) -> M4 {
        M4(imp::not(self.0))
    }
}

impl std::ops::BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        M4(imp::and(self.0, o.0))
    }
}

impl std::ops::BitOr for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitor(self, o: M4) -> M4 {
        M4(imp::or(self.0, o.0))
    }
}

macro_rules! arith {
    ($tr:ident, $f:ident, $imp:ident) => {
        impl std::ops::$tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(imp::$imp(self.0, o.0))
            }
        }
    };
}
arith!(Add, add, add);
arith!(Sub, sub, sub);
arith!(Mul, mul, mul);
arith!(Div, div, div);

/// Eight f32 lanes in an AVX register, for the 8-wide BVH nodes.
///
/// AVX is not part of the x86_64 baseline, so every operation is a
/// `#[target_feature(enable = "avx")]` function: code compiled with AVX calls them safely, and
/// other code only behind a check of [`avx::available`]. Like [`F4`], each operation is the
/// IEEE single-precision operation of each lane (`min`/`max` with the SSE operand rule).
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
pub(crate) mod avx {
    use std::arch::x86_64::*;

    /// True when this processor (and its operating system) runs AVX instructions.
    pub fn available() -> bool {
        std::is_x86_feature_detected!("avx")
    }

    /// Eight f32 lanes.
    #[derive(Clone, Copy, Debug)]
    pub struct F8(__m256);

    impl F8 {
        /// Loads eight lanes.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn load(a: &[f32; 8]) -> F8 {
            // SAFETY: an unaligned load of exactly the 32 bytes of the referenced array.
            F8(unsafe { _mm256_loadu_ps(a.as_ptr()) })
        }

        /// The same value in every lane.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn splat(v: f32) -> F8 {
            F8(_mm256_set1_ps(v))
        }

        /// The lanes as an array.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn to_array(self) -> [f32; 8] {
            let mut out = [0.0f32; 8];
            // SAFETY: an unaligned store of exactly the 32 bytes of `out`.
            unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) };
            out
        }

        /// `self - o` per lane.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn sub(self, o: F8) -> F8 {
            F8(_mm256_sub_ps(self.0, o.0))
        }

        /// `self * o` per lane.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn mul(self, o: F8) -> F8 {
            F8(_mm256_mul_ps(self.0, o.0))
        }

        /// `if self > o { self } else { o }` per lane.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn max(self, o: F8) -> F8 {
            F8(_mm256_max_ps(self.0, o.0))
        }

        /// `if self < o { self } else { o }` per lane.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn min(self, o: F8) -> F8 {
            F8(_mm256_min_ps(self.0, o.0))
        }

        /// Lane `j`'s `self <= o` (false for NaN) in bit `j`.
        #[target_feature(enable = "avx")]
        #[inline]
        pub fn le_bits(self, o: F8) -> u32 {
            _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(self.0, o.0)) as u32
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod imp {
    // SAFETY (for every `unsafe` block below): the intrinsics need SSE or SSE2, which every
    // x86_64 processor has and the x86_64 targets enable; the only memory accesses are
    // unaligned loads and stores of exactly 16 bytes through references to `[f32; 4]` (and one
    // `[i32; 4]`).
    use std::arch::x86_64::*;

    pub type V = __m128;

    #[inline(always)]
    pub fn load(a: &[f32; 4]) -> V {
        unsafe { _mm_loadu_ps(a.as_ptr()) }
    }
    #[inline(always)]
    pub fn splat(v: f32) -> V {
        unsafe { _mm_set1_ps(v) }
    }
    #[inline(always)]
    pub fn store(v: V) -> [f32; 4] {
        let mut out = [0.0f32; 4];
        unsafe { _mm_storeu_ps(out.as_mut_ptr(), v) };
        out
    }
    #[inline(always)]
    pub fn add(a: V, b: V) -> V {
        unsafe { _mm_add_ps(a, b) }
    }
    #[inline(always)]
    pub fn sub(a: V, b: V) -> V {
        unsafe { _mm_sub_ps(a, b) }
    }
    #[inline(always)]
    pub fn mul(a: V, b: V) -> V {
        unsafe { _mm_mul_ps(a, b) }
    }
    #[inline(always)]
    pub fn div(a: V, b: V) -> V {
        unsafe { _mm_div_ps(a, b) }
    }
    #[inline(always)]
    pub fn max(a: V, b: V) -> V {
        // maxps returns the second operand unless a > b, as the scalar reference does.
        unsafe { _mm_max_ps(a, b) }
    }
    #[inline(always)]
    pub fn min(a: V, b: V) -> V {
        unsafe { _mm_min_ps(a, b) }
    }
    #[inline(always)]
    pub fn abs(a: V) -> V {
        unsafe { _mm_andnot_ps(_mm_set1_ps(-0.0), a) }
    }
    #[inline(always)]
    pub fn cmple(a: V, b: V) -> V {
        unsafe { _mm_cmple_ps(a, b) }
    }
    #[inline(always)]
    pub fn cmplt(a: V, b: V) -> V {
        unsafe { _mm_cmplt_ps(a, b) }
    }
    #[inline(always)]
    pub fn cmpeq(a: V, b: V) -> V {
        unsafe { _mm_cmpeq_ps(a, b) }
    }
    #[inline(always)]
    pub fn and(a: V, b: V) -> V {
        unsafe { _mm_and_ps(a, b) }
    }
    #[inline(always)]
    pub fn or(a: V, b: V) -> V {
        unsafe { _mm_or_ps(a, b) }
    }
    #[inline(always)]
    pub fn not(a: V) -> V {
        unsafe { _mm_xor_ps(a, _mm_castsi128_ps(_mm_set1_epi32(-1))) }
    }
    #[inline(always)]
    pub fn movemask(a: V) -> u32 {
        unsafe { _mm_movemask_ps(a) as u32 }
    }
    #[inline(always)]
    pub fn yzx(a: V) -> V {
        unsafe { _mm_shuffle_ps::<0b11_00_10_01>(a, a) }
    }
    #[inline(always)]
    pub fn trunc_i32(a: V) -> [i32; 4] {
        let mut out = [0i32; 4];
        unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_cvttps_epi32(a)) };
        out
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    pub type V = [f32; 4];

    #[inline(always)]
    fn map2(a: V, b: V, f: impl Fn(f32, f32) -> f32) -> V {
        [f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])]
    }
    #[inline(always)]
    fn mask(c: bool) -> f32 {
        f32::from_bits(if c { u32::MAX } else { 0 })
    }
    #[inline(always)]
    fn bitwise(a: V, b: V, f: impl Fn(u32, u32) -> u32) -> V {
        map2(a, b, |x, y| f32::from_bits(f(x.to_bits(), y.to_bits())))
    }
    #[inline(always)]
    pub fn load(a: &[f32; 4]) -> V {
        *a
    }
    #[inline(always)]
    pub fn splat(v: f32) -> V {
        [v; 4]
    }
    #[inline(always)]
    pub fn store(v: V) -> [f32; 4] {
        v
    }
    #[inline(always)]
    pub fn add(a: V, b: V) -> V {
        map2(a, b, |x, y| x + y)
    }
    #[inline(always)]
    pub fn sub(a: V, b: V) -> V {
        map2(a, b, |x, y| x - y)
    }
    #[inline(always)]
    pub fn mul(a: V, b: V) -> V {
        map2(a, b, |x, y| x * y)
    }
    #[inline(always)]
    pub fn div(a: V, b: V) -> V {
        map2(a, b, |x, y| x / y)
    }
    #[inline(always)]
    pub fn max(a: V, b: V) -> V {
        map2(a, b, |x, y| if x > y { x } else { y })
    }
    #[inline(always)]
    pub fn min(a: V, b: V) -> V {
        map2(a, b, |x, y| if x < y { x } else { y })
    }
    #[inline(always)]
    pub fn abs(a: V) -> V {
        a.map(f32::abs)
    }
    #[inline(always)]
    pub fn cmple(a: V, b: V) -> V {
        map2(a, b, |x, y| mask(x <= y))
    }
    #[inline(always)]
    pub fn cmplt(a: V, b: V) -> V {
        map2(a, b, |x, y| mask(x < y))
    }
    #[inline(always)]
    pub fn cmpeq(a: V, b: V) -> V {
        map2(a, b, |x, y| mask(x == y))
    }
    #[inline(always)]
    pub fn and(a: V, b: V) -> V {
        bitwise(a, b, |x, y| x & y)
    }
    #[inline(always)]
    pub fn or(a: V, b: V) -> V {
        bitwise(a, b, |x, y| x | y)
    }
    #[inline(always)]
    pub fn not(a: V) -> V {
        a.map(|x| f32::from_bits(!x.to_bits()))
    }
    #[inline(always)]
    pub fn movemask(a: V) -> u32 {
        let mut m = 0;
        for (j, x) in a.iter().enumerate() {
            m |= (x.to_bits() >> 31) << j;
        }
        m
    }
    #[inline(always)]
    pub fn yzx(a: V) -> V {
        [a[1], a[2], a[0], a[3]]
    }
    #[inline(always)]
    pub fn trunc_i32(a: V) -> [i32; 4] {
        a.map(|x| x as i32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_match_scalar_operations() {
        let specials = [
            0.0f32,
            -0.0,
            1.5,
            -2.25,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            1e-30,
        ];
        let mut rng = crate::sampling::Rng::new(9);
        let mut vals: Vec<f32> = specials.to_vec();
        for _ in 0..200 {
            vals.push((rng.uniform() - 0.5) * 10f32.powi((rng.uniform() * 10.0) as i32 - 5));
        }
        for w in vals.windows(8) {
            let a = [w[0], w[1], w[2], w[3]];
            let b = [w[4], w[5], w[6], w[7]];
            let (fa, fb) = (F4::load(&a), F4::load(&b));
            let same = |got: F4, f: &dyn Fn(f32, f32) -> f32| {
                for j in 0..4 {
                    let want = f(a[j], b[j]);
                    let g = got.to_array()[j];
                    assert!(
                        g.to_bits() == want.to_bits() || (g.is_nan() && want.is_nan()),
                        "{} vs {} for {} {}",
                        g,
                        want,
                        a[j],
                        b[j]
                    );
                }
            };
            same(fa + fb, &|x, y| x + y);
            same(fa - fb, &|x, y| x - y);
            same(fa * fb, &|x, y| x * y);
            same(fa / fb, &|x, y| x / y);
            same(fa.max(fb), &|x, y| if x > y { x } else { y });
            same(fa.min(fb), &|x, y| if x < y { x } else { y });
            same(fa.abs(), &|x, _| x.abs());
            let bits = |f: &dyn Fn(f32, f32) -> bool| {
                (0..4).fold(0u32, |m, j| m | ((f(a[j], b[j]) as u32) << j))
            };
            assert_eq!(fa.le(fb).bits(), bits(&|x, y| x <= y));
            assert_eq!(fa.lt(fb).bits(), bits(&|x, y| x < y));
            assert_eq!(fa.eq(fb).bits(), bits(&|x, y| x == y));
            assert_eq!((!fa.le(fb)).bits(), bits(&|x, y| !(x <= y)));
            assert_eq!(
                (fa.lt(fb) & fb.lt(fa)).bits() | (fa.eq(fb) | fa.lt(fb)).bits(),
                bits(&|x, y| x <= y)
            );
        }
        assert_eq!(F4::splat(3.0).to_array(), [3.0; 4]);
    }

    #[test]
    fn truncation_to_integers_matches_as_in_range() {
        let mut rng = crate::sampling::Rng::new(4);
        for _ in 0..500 {
            let a: [f32; 4] = std::array::from_fn(|_| (rng.uniform() - 0.3) * 40.0);
            let want = a.map(|x| x as i32);
            assert_eq!(F4::load(&a).trunc_i32(), want, "{a:?}");
        }
        assert_eq!(
            F4::load(&[-0.0, 0.999, 16.0, -1.5]).trunc_i32(),
            [0, 0, 16, -1]
        );
    }
}
