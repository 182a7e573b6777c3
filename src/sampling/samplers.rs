//! Stateless pixel samplers in the style of pbrt-v4.
//!
//! Every value is a pure function of (pixel, sample index, dimension, seed) — plus the sampler's
//! construction parameters — so a render is identical for any number of threads and any order in
//! which pixels or samples are visited. All values lie in `[0, 1)`.
//!
//! Usage per camera sample: [`Sampler::start_pixel_sample`], then [`Sampler::get_pixel_2d`] for
//! the film position, then any sequence of [`Sampler::get_1d`] / [`Sampler::get_2d`]. `get_1d`
//! consumes one dimension and `get_2d` two; `get_pixel_2d` always returns the 2-D sample of
//! dimensions 0 and 1 (the same value `get_2d` returns as the first call) and moves the dimension
//! counter to at least 2. The counter saturates at `u32::MAX`.
//!
//! Depends only on `std` and the sibling module `lowdiscrepancy` (referred to as
//! `super::lowdiscrepancy`).

use std::sync::Arc;

use super::lowdiscrepancy::{
    fixed_point_to_f32, inverse_radical_inverse, radical_inverse, sample_02, sobol_bits,
    DigitPermutations, ONE_MINUS_EPSILON, PRIME_TABLE_SIZE, SOBOL_DIMENSIONS,
};

// ---------------------------------------------------------------------------------------------
// Hashing and permutations
// ---------------------------------------------------------------------------------------------

/// 64-bit finaliser of SplitMix64 (Stafford's "Mix13" variant of the MurmurHash3 finaliser): a
/// bijection of `u64` with good avalanche.
#[inline(always)]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hash of a fixed number of words under a seed (no allocation).
#[inline(always)]
fn hash_words<const N: usize>(seed: u64, words: [u64; N]) -> u64 {
    mix64(hash_prefix(seed, words))
}

/// The state of [`hash_words`] after `words`, before its final mix: a sampler hashes each
/// pixel sample's leading words once (in `start_pixel_sample`) and continues from there with
/// [`hash_continue`] for each dimension, to the same value bit for bit.
#[inline(always)]
fn hash_prefix<const N: usize>(seed: u64, words: [u64; N]) -> u64 {
    let mut h = mix64(seed ^ 0x6a09_e667_f3bc_c909);
    for w in words {
        h = hash_step(h, w);
    }
    h
}

#[inline(always)]
fn hash_step(h: u64, w: u64) -> u64 {
    mix64(h ^ w).wrapping_add(0x9e37_79b9_7f4a_7c15)
}

/// [`hash_words`] of the words of `prefix` (from [`hash_prefix`]) followed by `last`.
#[inline(always)]
fn hash_continue(prefix: u64, last: u64) -> u64 {
    mix64(hash_step(prefix, last))
}

/// Packs a pixel into one word (two's-complement coordinates, so negative pixels are distinct).
#[inline(always)]
fn pack_pixel(p: [i32; 2]) -> u64 {
    u64::from(p[0] as u32) | (u64::from(p[1] as u32) << 32)
}

/// Uniform `f32` in `[0, 1)` from the top 24 bits of a hash.
#[inline(always)]
fn unit_from_hash(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / 16_777_216.0)
}

/// Domain-separation tags, so that different uses of the hash are independent.
const TAG_PERMUTATION: u64 = 0x7065_726d_7574_6531;
const TAG_JITTER: u64 = 0x6a69_7474_6572_3131;
const TAG_1D: u64 = 0x3144_5f73_616d_706c;
const TAG_2D: u64 = 0x3244_5f73_616d_706c;
const TAG_SCRAMBLE: u64 = 0x7363_7261_6d62_6c65;

/// Element `i` of a pseudo-random permutation of `0..n` selected by `seed`, with no storage.
///
/// This is the `permute` function of A. Kensler, "Correlated Multi-Jittered Sampling" (Pixar
/// Technical Memo 13-01, 2013): a hash that is a bijection on the smallest power-of-two range
/// `0..2^k >= n`, iterated ("cycle walking") until the value falls in `0..n`, then rotated by the
/// seed. `i` is reduced modulo `n`; `n <= 1` yields 0.
pub fn permutation_element(i: u32, n: u32, seed: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let p = seed;
    let mut x = i % n;
    loop {
        x ^= p;
        x = x.wrapping_mul(0xe170_893d);
        x ^= p >> 16;
        x ^= (x & w) >> 4;
        x ^= p >> 8;
        x = x.wrapping_mul(0x0929_eb3f);
        x ^= p >> 23;
        x ^= (x & w) >> 1;
        x = x.wrapping_mul(1 | (p >> 27));
        x = x.wrapping_mul(0x6935_fa69);
        x ^= (x & w) >> 11;
        x = x.wrapping_mul(0x74dc_b303);
        x ^= (x & w) >> 2;
        x = x.wrapping_mul(0x9e50_1cc3);
        x ^= (x & w) >> 2;
        x = x.wrapping_mul(0xc860_a3df);
        x &= w;
        x ^= x >> 5;
        if x < n {
            break;
        }
    }
    ((u64::from(x) + u64::from(p)) % u64::from(n)) as u32
}

/// Shuffles a sample index within its aligned block of `n` (a power of two) consecutive indices,
/// with a different permutation for every block.
#[inline]
fn shuffle_index(index: u32, n: u32, seed: u32) -> u32 {
    let mask = n.wrapping_sub(1);
    let block = index & !mask;
    let block_seed = seed ^ (mix64(u64::from(block)) as u32);
    block | permutation_element(index & mask, n, block_seed)
}

/// Nested uniform (Owen) scrambling of a 0.32 fixed-point value, approximated by a hash in the
/// manner of S. Laine and T. Karras ("Stratified sampling for stochastic transparency", 2011) with
/// the constants of N. Vegdahl ("Building a Better LK Hash", 2021). The hash is applied to the
/// bit-reversed value; each of its steps changes an output bit only as a function of the bits
/// below it, i.e. of the more significant digits of the original value, so the result is a
/// nested digit scramble and preserves (t, m, s)-net properties.
#[inline]
pub fn owen_scramble(v: u32, seed: u32) -> u32 {
    let mut x = v.reverse_bits();
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x.reverse_bits()
}

/// `(stratum + offset) / n` as `f32`, nudged by an ulp where rounding would leave the stratum
/// `[stratum / n, (stratum + 1) / n)`, and clamped to `[0, ONE_MINUS_EPSILON]`.
#[inline]
fn stratum_value(stratum: u32, offset: f32, n: u32) -> f32 {
    let n = f64::from(n.max(1));
    let s = f64::from(stratum);
    let mut v = ((s + f64::from(offset)) / n) as f32;
    if v > 0.0 && f64::from(v) * n >= s + 1.0 {
        v = f32::from_bits(v.to_bits() - 1);
    } else if f64::from(v) * n < s {
        v = f32::from_bits(v.to_bits() + 1);
    }
    v.clamp(0.0, ONE_MINUS_EPSILON)
}

/// Smallest power of two `>= spp`, with `spp` clamped to `1..=2^31`.
fn round_up_pow2(spp: u32) -> u32 {
    spp.clamp(1, 1 << 31).next_power_of_two()
}

// ---------------------------------------------------------------------------------------------
// Shared per-sample state
// ---------------------------------------------------------------------------------------------

/// Current pixel, sample index and dimension counter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct SampleState {
    pixel: [i32; 2],
    index: u32,
    dim: u32,
    /// the sampler's per-sample hash prefix (see [`hash_prefix`]; unused by some samplers)
    key: u64,
}

impl SampleState {
    #[inline]
    fn start(&mut self, pixel: [i32; 2], index: u32, key: u64) {
        self.pixel = pixel;
        self.index = index;
        self.dim = 0;
        self.key = key;
    }

    /// Returns the current dimension and advances the counter by `n`.
    #[inline]
    fn take(&mut self, n: u32) -> u32 {
        let d = self.dim;
        self.dim = self.dim.saturating_add(n);
        d
    }

    /// Marks dimensions 0 and 1 (the pixel sample) as used.
    #[inline]
    fn take_pixel(&mut self) {
        self.dim = self.dim.max(2);
    }
}

/// Implements the common public methods on a sampler type given its `value_1d(dim)`,
/// `value_2d(dim)` and `key(pixel, index)` methods.
macro_rules! sampler_methods {
    ($t:ty) => {
        impl $t {
            /// Begins sample `index` of `pixel` and resets the dimension counter to 0.
            #[inline]
            pub fn start_pixel_sample(&mut self, pixel: [i32; 2], index: u32) {
                let key = self.key(pixel, index);
                self.state.start(pixel, index, key);
            }

            /// Next 1-D sample value in `[0, 1)`; consumes one dimension.
            #[inline]
            pub fn get_1d(&mut self) -> f32 {
                let d = self.state.take(1);
                self.value_1d(d)
            }

            /// Next 2-D sample in `[0, 1)^2`; consumes two dimensions.
            #[inline]
            pub fn get_2d(&mut self) -> [f32; 2] {
                let d = self.state.take(2);
                self.value_2d(d)
            }

            /// Consumes `n` dimensions without computing them: what follows gets the values
            /// it would get had they been drawn.
            #[inline]
            pub fn skip(&mut self, n: u32) {
                self.state.take(n);
            }

            /// The film-position sample: the 2-D sample of dimensions 0 and 1, whatever the
            /// dimension counter; afterwards the counter is at least 2.
            #[inline]
            pub fn get_pixel_2d(&mut self) -> [f32; 2] {
                self.state.take_pixel();
                self.value_2d(0)
            }
        }
    };
}

// ---------------------------------------------------------------------------------------------
// Independent
// ---------------------------------------------------------------------------------------------

/// Uniform random samples: each value is a hash of (pixel, index, dimension, seed).
#[derive(Clone, Debug)]
pub struct IndependentSampler {
    spp: u32,
    seed: u64,
    state: SampleState,
}

impl IndependentSampler {
    /// `spp` is only reported (clamped to at least 1); any sample index may be used.
    pub fn new(spp: u32, seed: u64) -> Self {
        Self {
            spp: spp.max(1),
            seed,
            state: SampleState::default(),
        }
    }

    /// Samples per pixel.
    pub fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    /// The hash prefix of (pixel, index).
    #[inline]
    fn key(&self, pixel: [i32; 2], index: u32) -> u64 {
        hash_prefix(self.seed, [pack_pixel(pixel), u64::from(index)])
    }

    /// `hash_words(seed, [pixel, index, dim])`, from the sample's prefix.
    #[inline]
    fn value_1d(&self, dim: u32) -> f32 {
        unit_from_hash(hash_continue(self.state.key, u64::from(dim)))
    }

    #[inline]
    fn value_2d(&self, dim: u32) -> [f32; 2] {
        [self.value_1d(dim), self.value_1d(dim.wrapping_add(1))]
    }
}

sampler_methods!(IndependentSampler);

// ---------------------------------------------------------------------------------------------
// Stratified
// ---------------------------------------------------------------------------------------------

/// Stratified (jittered) samples: for every dimension the sample index is mapped through a
/// pseudo-random permutation of `0..spp` (depending on pixel, dimension and seed), which selects
/// one of `spp` strata in 1-D or one cell of the `x_samples × y_samples` grid in 2-D; the
/// position in the stratum is random (jittered) or its centre.
///
/// Sample indices `>= spp` wrap modulo `spp` for the stratum choice (fresh jitter, same strata).
#[derive(Clone, Debug)]
pub struct StratifiedSampler {
    x_samples: u32,
    y_samples: u32,
    jitter: bool,
    seed: u64,
    state: SampleState,
}

impl StratifiedSampler {
    /// `x_samples × y_samples` samples per pixel; each count is clamped to `1..=65535`.
    pub fn new(x_samples: u32, y_samples: u32, jitter: bool, seed: u64) -> Self {
        Self {
            x_samples: x_samples.clamp(1, 65535),
            y_samples: y_samples.clamp(1, 65535),
            jitter,
            seed,
            state: SampleState::default(),
        }
    }

    /// Samples per pixel, `x_samples · y_samples`.
    pub fn samples_per_pixel(&self) -> u32 {
        self.x_samples * self.y_samples
    }

    /// Stratum of the current sample for dimension `dim`.
    #[inline]
    fn stratum(&self, dim: u32) -> u32 {
        let s = &self.state;
        let spp = self.samples_per_pixel();
        let h = hash_words(
            self.seed ^ TAG_PERMUTATION,
            [pack_pixel(s.pixel), u64::from(dim)],
        );
        permutation_element(s.index % spp, spp, h as u32)
    }

    /// The jitter's hash prefix of (pixel, index).
    #[inline]
    fn key(&self, pixel: [i32; 2], index: u32) -> u64 {
        hash_prefix(
            self.seed ^ TAG_JITTER,
            [pack_pixel(pixel), u64::from(index)],
        )
    }

    /// Offset inside the stratum for dimension `dim`: `hash_words(seed ^ TAG_JITTER, [pixel,
    /// index, dim])`, from the sample's prefix.
    #[inline]
    fn offset(&self, dim: u32) -> f32 {
        if self.jitter {
            unit_from_hash(hash_continue(self.state.key, u64::from(dim)))
        } else {
            0.5
        }
    }

    #[inline]
    fn value_1d(&self, dim: u32) -> f32 {
        stratum_value(
            self.stratum(dim),
            self.offset(dim),
            self.samples_per_pixel(),
        )
    }

    #[inline]
    fn value_2d(&self, dim: u32) -> [f32; 2] {
        let stratum = self.stratum(dim);
        let (sx, sy) = (stratum % self.x_samples, stratum / self.x_samples);
        [
            stratum_value(sx, self.offset(dim), self.x_samples),
            stratum_value(sy, self.offset(dim.wrapping_add(1)), self.y_samples),
        ]
    }
}

sampler_methods!(StratifiedSampler);

// ---------------------------------------------------------------------------------------------
// Halton
// ---------------------------------------------------------------------------------------------

/// Largest pixel-tile extent used for the Halton pixel mapping (pbrt's `kMaxResolution`).
const HALTON_MAX_RESOLUTION: i64 = 128;

/// Multiplicative inverse of `a` modulo `m` (0 if `m <= 1` or no inverse exists).
fn multiplicative_inverse(a: u64, m: u64) -> u64 {
    if m <= 1 {
        return 0;
    }
    // Extended Euclid on (a mod m, m).
    let (mut old_r, mut r) = (i128::from(a % m), i128::from(m));
    let (mut old_s, mut s) = (1i128, 0i128);
    while r != 0 {
        let q = old_r / r;
        (old_r, r) = (r, old_r - q * r);
        (old_s, s) = (s, old_s - q * s);
    }
    if old_r != 1 {
        return 0;
    }
    old_s.rem_euclid(i128::from(m)) as u64
}

/// The Halton sequence shared by the whole image, with the pixel mapping of pbrt (3rd ed.,
/// section 7.4): the first two dimensions are scaled by `2^j >= min(res_x, 128)` and
/// `3^k >= min(res_y, 128)`, so that a pixel (taken modulo those scales) owns every
/// `(2^j · 3^k)`-th index of the sequence. Its first index is found from the inverse radical
/// inverses of the pixel coordinates combined with the Chinese remainder theorem, and sample `i`
/// of the pixel is global index `offset + i · 2^j · 3^k`.
///
/// Dimensions 0 and 1 are the position inside the pixel: `radical_inverse · scale − pixel`,
/// computed exactly as the radical inverse of the index with its first `j` (resp. `k`) digits
/// dropped. Dimensions `>= 2` use [`scrambled_radical_inverse`] with random digit permutations
/// from the seed; past the last prime they wrap back to dimension 2.
///
/// `spp` is only reported: every `u32` sample index is valid (e.g. SPPM iterations).
#[derive(Clone, Debug)]
pub struct HaltonSampler {
    spp: u32,
    permutations: Arc<DigitPermutations>,
    /// `j` and `k`.
    base_exponents: [u32; 2],
    /// `2^j` and `3^k`.
    base_scales: [u64; 2],
    /// `2^j · 3^k`.
    stride: u64,
    /// The two terms of the pixel offset's Chinese remainder sum, reduced modulo `stride`:
    /// for every `x < 2^j` then every `y < 3^k` (see [`Self::pixel_offset`]).
    offset_terms: Arc<[u64]>,
    state: SampleState,
    /// Pixel whose first global index is cached in `pixel_offset`.
    offset_pixel: Option<[i32; 2]>,
    pixel_offset: u64,
    /// `pixel_offset / 3^k`, with it
    offset_over_s3: u64,
    /// Global index of the current sample.
    global: u64,
    /// `global / 3^k`, the index whose radical inverse is dimension 1: the pixel's
    /// `offset / 3^k` plus `index · 2^j`, exactly (the sample's step `index · 2^j · 3^k` is a
    /// multiple of `3^k`), so that no sample divides at run time.
    global_over_s3: u64,
}

impl HaltonSampler {
    /// Builds the sampler; `resolution` components below 1 are treated as 1. Building the digit
    /// permutations takes a few tens of milliseconds; clones share them.
    pub fn new(spp: u32, resolution: [i32; 2], seed: u64) -> Self {
        let mut base_exponents = [0u32; 2];
        let mut base_scales = [1u64; 2];
        for (i, base) in [2u64, 3].into_iter().enumerate() {
            let target = i64::from(resolution[i]).clamp(1, HALTON_MAX_RESOLUTION) as u64;
            while base_scales[i] < target {
                base_scales[i] *= base;
                base_exponents[i] += 1;
            }
        }
        // The inverses of `3^k` modulo `2^j` and of `2^j` modulo `3^k`.
        let mult_inverse = [
            multiplicative_inverse(base_scales[1], base_scales[0]),
            multiplicative_inverse(base_scales[0], base_scales[1]),
        ];
        let [s2, s3] = base_scales;
        let stride = s2 * s3;
        // CRT: g ≡ r2 (mod 2^j), g ≡ r3 (mod 3^k). All factors are below 2^8.
        let offset_terms =
            (0..s2)
                .map(|x| inverse_radical_inverse(2, x, base_exponents[0]) * s3 * mult_inverse[0])
                .chain((0..s3).map(|y| {
                    inverse_radical_inverse(3, y, base_exponents[1]) * s2 * mult_inverse[1]
                }))
                .map(|t| t % stride)
                .collect();
        Self {
            spp: spp.max(1),
            permutations: Arc::new(DigitPermutations::new(seed)),
            base_exponents,
            base_scales,
            stride,
            offset_terms,
            state: SampleState::default(),
            offset_pixel: None,
            pixel_offset: 0,
            offset_over_s3: 0,
            global: 0,
            global_over_s3: 0,
        }
    }

    /// Samples per pixel (reported only).
    pub fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    /// Builds the digit permutations of dimensions `0..n` now (they are otherwise built at
    /// their first use, which allocates), for all clones of this sampler.
    pub fn prepare_dimensions(&self, n: usize) {
        self.permutations.prepare(n);
    }

    /// First global index owned by `pixel`: the solution modulo `2^j · 3^k` of g ≡ r2 (mod 2^j),
    /// g ≡ r3 (mod 3^k), where r2 and r3 are the inverse radical inverses of the pixel
    /// coordinates (modulo the scales), as the sum of the two tabulated Chinese remainder terms.
    fn pixel_offset(&self, pixel: [i32; 2]) -> u64 {
        let [s2, s3] = self.base_scales;
        let x = i64::from(pixel[0]).rem_euclid(s2 as i64) as usize;
        let y = i64::from(pixel[1]).rem_euclid(s3 as i64) as usize;
        let sum = self.offset_terms[x] + self.offset_terms[s2 as usize + y];
        if sum >= self.stride {
            sum - self.stride
        } else {
            sum
        }
    }

    /// Global Halton index of sample `index` of `pixel` (wrapping modulo `2^64` for indices
    /// beyond about `2^49`).
    pub fn global_index(&self, pixel: [i32; 2], index: u64) -> u64 {
        self.pixel_offset(pixel)
            .wrapping_add(index.wrapping_mul(self.stride))
    }

    /// Begins sample `index` of `pixel` and resets the dimension counter to 0.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: [i32; 2], index: u32) {
        self.state.start(pixel, index, 0);
        if self.offset_pixel != Some(pixel) {
            self.pixel_offset = self.pixel_offset(pixel);
            self.offset_over_s3 = self.pixel_offset / self.base_scales[1];
            self.offset_pixel = Some(pixel);
        }
        self.global = self.pixel_offset + u64::from(index) * self.stride;
        self.global_over_s3 = self.offset_over_s3 + u64::from(index) * self.base_scales[0];
    }

    /// Next 1-D sample value in `[0, 1)`; consumes one dimension.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        let d = self.state.take(1);
        self.value_1d(d)
    }

    /// Next 2-D sample in `[0, 1)^2`; consumes two dimensions.
    #[inline]
    pub fn get_2d(&mut self) -> [f32; 2] {
        let d = self.state.take(2);
        [self.value_1d(d), self.value_1d(d.saturating_add(1))]
    }

    /// Consumes `n` dimensions without computing them: what follows gets the values it
    /// would get had they been drawn.
    #[inline]
    pub fn skip(&mut self, n: u32) {
        self.state.take(n);
    }

    /// The position inside the pixel (dimensions 0 and 1), whatever the dimension counter;
    /// afterwards the counter is at least 2.
    #[inline]
    pub fn get_pixel_2d(&mut self) -> [f32; 2] {
        self.state.take_pixel();
        [self.value_1d(0), self.value_1d(1)]
    }

    #[inline(always)]
    fn value_1d(&self, dim: u32) -> f32 {
        let g = self.global;
        match dim {
            0 => radical_inverse(0, g >> self.base_exponents[0]),
            1 => radical_inverse(1, self.global_over_s3),
            _ => {
                // Dimensions past the last prime wrap back to dimension 2 (the test first:
                // a remainder by 1022 is a dozen instructions per value).
                let d = dim as usize;
                let d = if d < PRIME_TABLE_SIZE {
                    d
                } else {
                    2 + (d - 2) % (PRIME_TABLE_SIZE - 2)
                };
                self.permutations.scrambled_radical_inverse(d, g)
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Sobol'
// ---------------------------------------------------------------------------------------------

/// Owen-scrambled Sobol' points per pixel: sample `i` of a pixel is Sobol' point `i` in every
/// dimension (dimension `d` of the sampler is Sobol' dimension `d`), each dimension nested-scrambled
/// with a seed hashed from (pixel, dimension, seed), so pixels are decorrelated while every pixel's
/// first `2^m` samples keep the net structure of the Sobol' sequence (dimensions 0 and 1 form a
/// (0,2)-sequence).
///
/// The sample count is rounded up to a power of two (`spp` clamped to `1..=2^31`), the sizes for
/// which Sobol' points are well distributed; larger indices simply continue the sequence. Beyond
/// [`SOBOL_DIMENSIONS`] dimensions the Sobol' dimension wraps and the index is additionally
/// shuffled within its block of `spp` by a per-(pixel, dimension) permutation, to avoid repeating
/// the low dimensions' correlations.
#[derive(Clone, Debug)]
pub struct SobolSampler {
    spp: u32,
    seed: u64,
    state: SampleState,
}

impl SobolSampler {
    /// `spp` is rounded up to a power of two; `resolution` is accepted for interface symmetry
    /// with [`HaltonSampler`] and unused (the sampler is per-pixel).
    pub fn new(spp: u32, resolution: [i32; 2], seed: u64) -> Self {
        let _ = resolution;
        Self {
            spp: round_up_pow2(spp),
            seed,
            state: SampleState::default(),
        }
    }

    /// Samples per pixel (a power of two).
    pub fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    /// The hash prefix of the pixel.
    #[inline]
    fn key(&self, pixel: [i32; 2], _index: u32) -> u64 {
        hash_prefix(self.seed, [pack_pixel(pixel)])
    }

    /// Dimension `dim`'s scramble is `hash_words(seed, [pixel, dim])`, from the pixel's prefix.
    #[inline]
    fn value_1d(&self, dim: u32) -> f32 {
        let s = &self.state;
        let h = hash_continue(s.key, u64::from(dim));
        let dim = dim as usize;
        let (sobol_dim, index) = if dim < SOBOL_DIMENSIONS {
            (dim, s.index)
        } else {
            (
                dim % SOBOL_DIMENSIONS,
                shuffle_index(s.index, self.spp, (h >> 32) as u32),
            )
        };
        fixed_point_to_f32(owen_scramble(
            sobol_bits(u64::from(index), sobol_dim),
            h as u32,
        ))
    }

    #[inline]
    fn value_2d(&self, dim: u32) -> [f32; 2] {
        [self.value_1d(dim), self.value_1d(dim.saturating_add(1))]
    }
}

sampler_methods!(SobolSampler);

// ---------------------------------------------------------------------------------------------
// (0,2)-sequence
// ---------------------------------------------------------------------------------------------

/// pbrt's (0,2)-sequence sampler, per pixel: every 1-D dimension is the van der Corput sequence
/// and every 2-D dimension the (0,2)-sequence ([`sample_02`]), each XOR-scrambled with values
/// hashed from (pixel, dimension, seed), and with the sample index shuffled by a hashed
/// permutation of `0..spp` per (pixel, dimension) so that dimensions are decorrelated.
///
/// The sample count is rounded up to a power of two (`spp` clamped to `1..=2^31`); indices
/// `>= spp` are shuffled within their own aligned block of `spp` and so continue the sequence.
#[derive(Clone, Debug)]
pub struct ZeroTwoSampler {
    spp: u32,
    seed: u64,
    state: SampleState,
}

impl ZeroTwoSampler {
    /// `spp` is rounded up to a power of two.
    pub fn new(spp: u32, seed: u64) -> Self {
        Self {
            spp: round_up_pow2(spp),
            seed,
            state: SampleState::default(),
        }
    }

    /// Samples per pixel (a power of two).
    pub fn samples_per_pixel(&self) -> u32 {
        self.spp
    }

    /// Unused: the two kinds of value hash under different seeds.
    #[inline]
    fn key(&self, _pixel: [i32; 2], _index: u32) -> u64 {
        0
    }

    #[inline]
    fn value_1d(&self, dim: u32) -> f32 {
        let s = &self.state;
        let h = hash_words(self.seed ^ TAG_1D, [pack_pixel(s.pixel), u64::from(dim)]);
        let index = shuffle_index(s.index, self.spp, h as u32);
        fixed_point_to_f32(index.reverse_bits() ^ (h >> 32) as u32)
    }

    #[inline]
    fn value_2d(&self, dim: u32) -> [f32; 2] {
        let s = &self.state;
        let h = hash_words(self.seed ^ TAG_2D, [pack_pixel(s.pixel), u64::from(dim)]);
        let scramble = mix64(h ^ TAG_SCRAMBLE);
        let index = shuffle_index(s.index, self.spp, h as u32);
        sample_02(index, [(h >> 32) as u32, scramble as u32])
    }
}

sampler_methods!(ZeroTwoSampler);

// ---------------------------------------------------------------------------------------------
// The common interface
// ---------------------------------------------------------------------------------------------

/// The per-sample interface of every sampler (the inherent methods of the same names), and of
/// [`Sampler`], which matches on its variant at each call. An integrator generic over it is
/// compiled once per sampler type and chooses the type once per tile
/// ([`Sampler::with_concrete`]): the path tracer draws about a dozen values per path vertex,
/// and as calls through the enum each was a call of a function too large to inline (its
/// five variants), with its own register saves and the match.
pub trait SampleSource {
    /// Begins sample `index` of `pixel`; resets the dimension counter to 0.
    fn start_pixel_sample(&mut self, pixel: [i32; 2], index: u32);
    /// Next 1-D sample in `[0, 1)`; consumes one dimension.
    fn get_1d(&mut self) -> f32;
    /// Next 2-D sample in `[0, 1)^2`; consumes two dimensions.
    fn get_2d(&mut self) -> [f32; 2];
    /// Consumes `n` dimensions without computing them.
    fn skip(&mut self, n: u32);
    /// The film position sample (dimensions 0 and 1; the counter is then at least 2).
    fn get_pixel_2d(&mut self) -> [f32; 2];
}

/// Forwards [`SampleSource`] to a type's inherent methods.
macro_rules! sample_source {
    ($($t:ty),*) => {$(
        impl SampleSource for $t {
            #[inline(always)]
            fn start_pixel_sample(&mut self, pixel: [i32; 2], index: u32) {
                <$t>::start_pixel_sample(self, pixel, index)
            }
            #[inline(always)]
            fn get_1d(&mut self) -> f32 {
                <$t>::get_1d(self)
            }
            #[inline(always)]
            fn get_2d(&mut self) -> [f32; 2] {
                <$t>::get_2d(self)
            }
            #[inline(always)]
            fn skip(&mut self, n: u32) {
                <$t>::skip(self, n)
            }
            #[inline(always)]
            fn get_pixel_2d(&mut self) -> [f32; 2] {
                <$t>::get_pixel_2d(self)
            }
        }
    )*};
}

sample_source!(
    IndependentSampler,
    StratifiedSampler,
    HaltonSampler,
    SobolSampler,
    ZeroTwoSampler,
    Sampler
);

/// Work to run with a sampler of its concrete type ([`Sampler::with_concrete`]): a generic
/// method cannot be a closure.
pub trait WithSampler {
    /// What the work returns.
    type Output;
    /// Runs the work with `sampler`.
    fn run<S: SampleSource>(self, sampler: &mut S) -> Self::Output;
}

// ---------------------------------------------------------------------------------------------
// The enum
// ---------------------------------------------------------------------------------------------

/// Any of the samplers, with a common interface. A tag byte of its own (`repr(u8)`, as
/// [`crate::bsdf::Lobe`]): every value the path tracer draws matches on it, and the default
/// layout's niche took a decode each time (the Cornell box's path tracer 0.3 % fewer
/// instructions).
#[derive(Clone, Debug)]
#[repr(u8)]
pub enum Sampler {
    /// Hashed uniform random numbers.
    Independent(IndependentSampler),
    /// Jittered or centred strata with per-dimension permutations.
    Stratified(StratifiedSampler),
    /// Global Halton sequence with pbrt's pixel mapping.
    Halton(HaltonSampler),
    /// Owen-scrambled per-pixel Sobol' points.
    Sobol(SobolSampler),
    /// Scrambled, shuffled (0,2)-sequence per pixel.
    ZeroTwo(ZeroTwoSampler),
}

macro_rules! dispatch {
    ($self:ident, $s:ident => $e:expr) => {
        match $self {
            Sampler::Independent($s) => $e,
            Sampler::Stratified($s) => $e,
            Sampler::Halton($s) => $e,
            Sampler::Sobol($s) => $e,
            Sampler::ZeroTwo($s) => $e,
        }
    };
}

impl Sampler {
    /// Samples per pixel (after any rounding the sampler does).
    pub fn samples_per_pixel(&self) -> u32 {
        dispatch!(self, s => s.samples_per_pixel())
    }

    /// Runs `work` with this sampler as its own type (one match, then every value is drawn
    /// without one).
    pub fn with_concrete<W: WithSampler>(&mut self, work: W) -> W::Output {
        dispatch!(self, s => work.run(s))
    }

    /// Begin sample `index` of pixel (x, y); resets the dimension counter to 0.
    #[inline]
    pub fn start_pixel_sample(&mut self, pixel: [i32; 2], index: u32) {
        dispatch!(self, s => s.start_pixel_sample(pixel, index))
    }

    /// Next 1-D sample in `[0, 1)`; consumes one dimension.
    #[inline]
    pub fn get_1d(&mut self) -> f32 {
        dispatch!(self, s => s.get_1d())
    }

    /// Next 2-D sample in `[0, 1)^2`; consumes two dimensions.
    #[inline]
    pub fn get_2d(&mut self) -> [f32; 2] {
        dispatch!(self, s => s.get_2d())
    }

    /// Consumes `n` dimensions without computing them.
    #[inline]
    pub fn skip(&mut self, n: u32) {
        dispatch!(self, s => s.skip(n))
    }

    /// The film position sample for this pixel sample: the 2-D sample of dimensions 0 and 1
    /// (callers call it first; if they do not, it still returns dimensions 0 and 1 and moves the
    /// dimension counter to at least 2).
    #[inline]
    pub fn get_pixel_2d(&mut self) -> [f32; 2] {
        dispatch!(self, s => s.get_pixel_2d())
    }
}

impl From<IndependentSampler> for Sampler {
    fn from(s: IndependentSampler) -> Self {
        Sampler::Independent(s)
    }
}

impl From<StratifiedSampler> for Sampler {
    fn from(s: StratifiedSampler) -> Self {
        Sampler::Stratified(s)
    }
}

impl From<HaltonSampler> for Sampler {
    fn from(s: HaltonSampler) -> Self {
        Sampler::Halton(s)
    }
}

impl From<SobolSampler> for Sampler {
    fn from(s: SobolSampler) -> Self {
        Sampler::Sobol(s)
    }
}

impl From<ZeroTwoSampler> for Sampler {
    fn from(s: ZeroTwoSampler) -> Self {
        Sampler::ZeroTwo(s)
    }
}

#[cfg(test)]
mod tests {
    use super::super::lowdiscrepancy::radical_inverse_f64;
    use super::*;
    use std::collections::HashSet;

    fn all_samplers(spp: u32) -> Vec<(&'static str, Sampler)> {
        let side = (spp as f64).sqrt().round().max(1.0) as u32;
        vec![
            ("independent", IndependentSampler::new(spp, 1).into()),
            (
                "stratified",
                StratifiedSampler::new(side, side, true, 2).into(),
            ),
            (
                "stratified-centred",
                StratifiedSampler::new(side, side, false, 2).into(),
            ),
            ("halton", HaltonSampler::new(spp, [37, 23], 3).into()),
            ("sobol", SobolSampler::new(spp, [37, 23], 4).into()),
            ("zerotwo", ZeroTwoSampler::new(spp, 5).into()),
        ]
    }

    #[test]
    fn skipped_dimensions_leave_later_values_as_if_drawn() {
        for (name, mut s) in all_samplers(16) {
            for skip in [1u32, 2, 3, 5] {
                s.start_pixel_sample([5, 3], 7);
                s.get_pixel_2d();
                for _ in 0..skip {
                    s.get_1d();
                }
                let drawn = (s.get_1d(), s.get_2d());
                s.start_pixel_sample([5, 3], 7);
                s.get_pixel_2d();
                s.skip(skip);
                let skipped = (s.get_1d(), s.get_2d());
                assert_eq!(drawn, skipped, "{name}, {skip} skipped");
                // Not a no-op: without the skip the values differ.
                s.start_pixel_sample([5, 3], 7);
                s.get_pixel_2d();
                assert_ne!((s.get_1d(), s.get_2d()), drawn, "{name}, {skip} skipped");
            }
        }
    }

    /// A fixed mixed sequence of calls for one pixel sample (a skip among them).
    fn trace<S: SampleSource>(s: &mut S, pixel: [i32; 2], index: u32) -> Vec<f32> {
        s.start_pixel_sample(pixel, index);
        let mut out = Vec::new();
        out.extend(s.get_pixel_2d());
        for k in 0..40 {
            if k % 3 == 0 {
                out.extend(s.get_2d());
            } else if k == 20 {
                s.skip(3);
            } else {
                out.push(s.get_1d());
            }
        }
        out
    }

    /// [`trace`] of every pixel sample asked for, with the sampler as its own type, and
    /// that type's name.
    struct TraceConcrete<'a>(&'a [([i32; 2], u32)]);

    impl WithSampler for TraceConcrete<'_> {
        type Output = (Vec<Vec<f32>>, &'static str);

        fn run<S: SampleSource>(self, s: &mut S) -> Self::Output {
            let traces = self.0.iter().map(|&(p, i)| trace(s, p, i)).collect();
            (traces, std::any::type_name::<S>())
        }
    }

    #[test]
    fn a_sampler_as_its_own_type_draws_what_the_enum_draws() {
        let samples: Vec<([i32; 2], u32)> = PIXELS
            .iter()
            .flat_map(|&p| [(p, 0), (p, 5), (p, 15)])
            .collect();
        for (name, s) in all_samplers(16) {
            let through_enum: Vec<Vec<f32>> = samples
                .iter()
                .map(|&(p, i)| trace(&mut s.clone(), p, i))
                .collect();
            let (concrete, type_name) = s.clone().with_concrete(TraceConcrete(&samples));
            assert_eq!(concrete, through_enum, "{name}");
            // The work ran with the variant's type, not the enum.
            assert!(!type_name.ends_with("::Sampler"), "{name}: {type_name}");
            assert!(type_name.ends_with("Sampler"), "{name}: {type_name}");
        }
    }

    const PIXELS: [[i32; 2]; 7] = [
        [0, 0],
        [5, 3],
        [36, 22],
        [200, 131],
        [-1, -7],
        [i32::MAX, i32::MIN],
        [i32::MIN, 12],
    ];

    #[test]
    fn permutation_element_is_a_permutation() {
        for n in (1..70u32).chain([128, 1000, 1024, 4096, 12345]) {
            for seed in [0u32, 1, 0xdead_beef, 0x8000_0000, u32::MAX] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let p = permutation_element(i, n, seed);
                    assert!(p < n);
                    assert!(!seen[p as usize], "n {n} seed {seed}");
                    seen[p as usize] = true;
                }
                // Indices wrap modulo n.
                assert_eq!(
                    permutation_element(n + 3, n, seed),
                    permutation_element(3 % n, n, seed)
                );
            }
        }
        assert_eq!(permutation_element(5, 0, 9), 0);
        // Large n: no overflow, terminates.
        let n = u32::MAX - 4;
        for i in [0, 1, n - 1, u32::MAX] {
            assert!(permutation_element(i, n, 77) < n);
        }
        // Different seeds give different permutations.
        let a: Vec<u32> = (0..64).map(|i| permutation_element(i, 64, 1)).collect();
        let b: Vec<u32> = (0..64).map(|i| permutation_element(i, 64, 2)).collect();
        assert_ne!(a, b);
    }

    #[test]
    fn a_hash_continued_from_its_prefix_is_the_whole_hash() {
        let mut r = 0x1234_5678_9abc_def0u64;
        for _ in 0..1000 {
            let mut next = || {
                r = mix64(r.wrapping_add(1));
                r
            };
            let (seed, a, b, c) = (next(), next(), next(), next());
            assert_eq!(
                hash_continue(hash_prefix(seed, [a, b]), c),
                hash_words(seed, [a, b, c])
            );
            assert_eq!(
                hash_continue(hash_prefix(seed, [a]), b),
                hash_words(seed, [a, b])
            );
        }
    }

    #[test]
    fn owen_scramble_is_a_nested_bijection() {
        // Bijective on 16-bit prefixes: values differing only below bit k map to values that agree
        // above bit k; checked on all 2^16 prefixes.
        for seed in [0u32, 12345, 0xffff_ffff] {
            let mut seen = HashSet::new();
            for v in 0u32..(1 << 16) {
                let x = v << 16;
                let y = owen_scramble(x, seed);
                assert!(seen.insert(y >> 16));
                // Changing low bits never changes the top 16 output bits.
                assert_eq!(owen_scramble(x | 0xabcd, seed) >> 16, y >> 16);
            }
        }
    }

    #[test]
    fn halton_pixel_mapping_37x23() {
        let h = HaltonSampler::new(16, [37, 23], 11);
        assert_eq!(h.base_scales, [64, 27]);
        let mut sampler = Sampler::from(h.clone());
        let mut globals = HashSet::new();
        for y in 0..23 {
            for x in 0..37 {
                for index in [0u32, 1, 2, 7, 15, 16, 100, 4095] {
                    let g = h.global_index([x, y], u64::from(index));
                    assert!(globals.insert(g), "duplicate global index {g}");
                    // The global sequence point, scaled, minus the pixel, is inside the pixel.
                    let fx = radical_inverse_f64(0, g) * 64.0 - f64::from(x);
                    let fy = radical_inverse_f64(1, g) * 27.0 - f64::from(y);
                    assert!(
                        (0.0..1.0).contains(&fx),
                        "pixel {x},{y} index {index}: {fx}"
                    );
                    assert!(
                        (0.0..1.0).contains(&fy),
                        "pixel {x},{y} index {index}: {fy}"
                    );
                    // The sampler's pixel sample is that point.
                    sampler.start_pixel_sample([x, y], index);
                    let p = sampler.get_pixel_2d();
                    assert!((f64::from(p[0]) - fx).abs() < 1e-5);
                    assert!((f64::from(p[1]) - fy).abs() < 1e-5);
                }
            }
        }
        // Pixels beyond the scales (and negative ones) map like their residues.
        for (p, q) in [
            ([70, 5], [6, 5]),
            ([-1, -1], [63, 26]),
            ([3, 27 + 4], [3, 4]),
        ] {
            assert_eq!(h.global_index(p, 9), h.global_index(q, 9));
        }
        // Large indices (SPPM iterations beyond spp) keep working.
        for index in [1000u32, 1 << 20, u32::MAX] {
            let g = h.global_index([10, 20], u64::from(index));
            let fx = radical_inverse_f64(0, g) * 64.0 - 10.0;
            let fy = radical_inverse_f64(1, g) * 27.0 - 20.0;
            assert!((0.0..1.0).contains(&fx) && (0.0..1.0).contains(&fy));
            sampler.start_pixel_sample([10, 20], index);
            let p = sampler.get_pixel_2d();
            assert!((f64::from(p[0]) - fx).abs() < 1e-5);
            assert!((f64::from(p[1]) - fy).abs() < 1e-5);
        }
    }

    #[test]
    fn halton_dimensions_past_the_last_prime_wrap_back_to_dimension_two() {
        let mut s = HaltonSampler::new(16, [64, 64], 3);
        let values = |s: &mut HaltonSampler, dims: &[u32]| -> Vec<f32> {
            dims.iter()
                .map(|&d| {
                    s.start_pixel_sample([5, 7], 9);
                    s.skip(d);
                    s.get_1d()
                })
                .collect()
        };
        let n = PRIME_TABLE_SIZE as u32;
        let wrapped = values(&mut s, &[n, n + 1, 2 * n - 3, n - 1]);
        let own = values(&mut s, &[2, 3, n - 1, n - 1]);
        assert_eq!(wrapped[..3], own[..3]);
        // The last prime's dimension is its own, not a wrapped one.
        assert_ne!(own[3], values(&mut s, &[2])[0]);
    }

    #[test]
    fn halton_small_and_degenerate_resolutions() {
        for res in [[1, 1], [0, -5], [1000, 1000], [2, 3], [129, 127]] {
            let h = HaltonSampler::new(4, res, 0);
            let mut s = Sampler::from(h.clone());
            for &px in &PIXELS {
                for index in 0..20 {
                    let g = h.global_index(px, index);
                    let x = i64::from(px[0]).rem_euclid(h.base_scales[0] as i64) as f64;
                    let y = i64::from(px[1]).rem_euclid(h.base_scales[1] as i64) as f64;
                    let fx = radical_inverse_f64(0, g) * h.base_scales[0] as f64 - x;
                    let fy = radical_inverse_f64(1, g) * h.base_scales[1] as f64 - y;
                    assert!((0.0..1.0).contains(&fx) && (0.0..1.0).contains(&fy));
                    let v = trace(&mut s, px, index as u32);
                    assert!(v.iter().all(|x| (0.0..1.0).contains(x)));
                    // The pixel dimensions are the radical inverses of the global index
                    // with its first j (base 2) and k (base 3) digits dropped.
                    let mut hs = h.clone();
                    hs.start_pixel_sample(px, index as u32);
                    let want = [
                        radical_inverse(0, g >> h.base_exponents[0]),
                        radical_inverse(1, g / h.base_scales[1]),
                    ];
                    assert_eq!(hs.get_pixel_2d(), want, "{res:?} {px:?} {index}");
                }
            }
        }
    }

    #[test]
    fn values_in_range_and_deterministic() {
        let rebuilt_all = all_samplers(16);
        for (name, mut s) in all_samplers(16) {
            let mut fresh = s.clone();
            let mut rebuilt = rebuilt_all
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, s)| s.clone())
                .unwrap_or_else(|| unreachable!());
            for &px in &PIXELS {
                for index in [0u32, 1, 5, 15, 16, 17, 1000, u32::MAX] {
                    let a = trace(&mut s, px, index);
                    assert!(
                        a.iter().all(|v| (0.0..1.0).contains(v)),
                        "{name}: out of range at {px:?} {index}: {a:?}"
                    );
                    // Same inputs, same outputs, regardless of what was sampled before.
                    let b = trace(&mut fresh, px, index);
                    assert_eq!(a, b, "{name}");
                    assert_eq!(trace(&mut rebuilt, px, index), a, "{name}");
                }
            }
            // Deep dimensions wrap without panicking and stay in range.
            s.start_pixel_sample([3, 4], 2);
            for _ in 0..3000 {
                let v = s.get_1d();
                assert!((0.0..1.0).contains(&v), "{name}");
                let w = s.get_2d();
                assert!((0.0..1.0).contains(&w[0]) && (0.0..1.0).contains(&w[1]));
            }
        }
    }

    #[test]
    fn pixel_sample_is_dims_0_and_1() {
        for (name, mut s) in all_samplers(16) {
            s.start_pixel_sample([7, 9], 3);
            let first = s.get_2d();
            let after_first = s.get_1d();
            s.start_pixel_sample([7, 9], 3);
            let _ = s.get_1d();
            assert_eq!(s.get_pixel_2d(), first, "{name}");
            assert_eq!(s.get_1d(), after_first, "{name}");
            s.start_pixel_sample([7, 9], 3);
            assert_eq!(s.get_pixel_2d(), first, "{name}");
            assert_eq!(s.get_1d(), after_first, "{name}");
        }
    }

    #[test]
    fn samples_per_pixel_rounding() {
        assert_eq!(
            Sampler::from(SobolSampler::new(10, [8, 8], 0)).samples_per_pixel(),
            16
        );
        assert_eq!(ZeroTwoSampler::new(0, 0).samples_per_pixel(), 1);
        assert_eq!(ZeroTwoSampler::new(17, 0).samples_per_pixel(), 32);
        assert_eq!(
            ZeroTwoSampler::new(u32::MAX, 0).samples_per_pixel(),
            1 << 31
        );
        assert_eq!(SobolSampler::new(64, [1, 1], 0).samples_per_pixel(), 64);
        assert_eq!(
            StratifiedSampler::new(3, 5, true, 0).samples_per_pixel(),
            15
        );
        assert_eq!(StratifiedSampler::new(0, 0, true, 0).samples_per_pixel(), 1);
        assert_eq!(
            StratifiedSampler::new(u32::MAX, u32::MAX, true, 0).samples_per_pixel(),
            65535 * 65535
        );
        assert_eq!(HaltonSampler::new(7, [4, 4], 0).samples_per_pixel(), 7);
        assert_eq!(IndependentSampler::new(0, 0).samples_per_pixel(), 1);
    }

    /// Counts how many points fall in each cell of an `nx × ny` grid.
    fn cell_counts(points: &[[f32; 2]], nx: usize, ny: usize) -> Vec<u32> {
        let mut counts = vec![0u32; nx * ny];
        for p in points {
            let cx = ((f64::from(p[0]) * nx as f64) as usize).min(nx - 1);
            let cy = ((f64::from(p[1]) * ny as f64) as usize).min(ny - 1);
            counts[cy * nx + cx] += 1;
        }
        counts
    }

    /// Pixel 2-D samples and, for each of a few later get_2d / get_1d dimensions, the samples of
    /// all `spp` indices of one pixel.
    fn per_pixel(s: &mut Sampler, pixel: [i32; 2], spp: u32) -> (Vec<[f32; 2]>, Vec<Vec<f32>>) {
        let mut pix = Vec::new();
        let mut one_d = vec![Vec::new(); 4];
        for i in 0..spp {
            s.start_pixel_sample(pixel, i);
            pix.push(s.get_pixel_2d());
            for v in one_d.iter_mut() {
                v.push(s.get_1d());
            }
        }
        (pix, one_d)
    }

    #[test]
    fn stratified_4x4_cells() {
        for jitter in [true, false] {
            let mut s = Sampler::from(StratifiedSampler::new(4, 4, jitter, 99));
            for &px in &PIXELS {
                let (pix, one_d) = per_pixel(&mut s, px, 16);
                assert!(cell_counts(&pix, 4, 4).iter().all(|&c| c == 1));
                for v in &one_d {
                    let pts: Vec<[f32; 2]> = v.iter().map(|&x| [x, 0.0]).collect();
                    assert!(cell_counts(&pts, 16, 1).iter().all(|&c| c == 1));
                }
                // Later 2-D dimensions too.
                let mut pts = Vec::new();
                for i in 0..16 {
                    s.start_pixel_sample(px, i);
                    let _ = s.get_pixel_2d();
                    let _ = s.get_1d();
                    pts.push(s.get_2d());
                }
                assert!(cell_counts(&pts, 4, 4).iter().all(|&c| c == 1));
            }
        }
        // Non-square grid.
        let mut s = Sampler::from(StratifiedSampler::new(3, 5, true, 1));
        let (pix, _) = per_pixel(&mut s, [2, 2], 15);
        assert!(cell_counts(&pix, 3, 5).iter().all(|&c| c == 1));
    }

    #[test]
    fn sobol_and_zerotwo_16spp_cells() {
        for (name, mut s) in [
            ("sobol", Sampler::from(SobolSampler::new(16, [64, 64], 5))),
            ("zerotwo", Sampler::from(ZeroTwoSampler::new(16, 6))),
        ] {
            for &px in &PIXELS {
                for block in 0..3u32 {
                    let mut pix = Vec::new();
                    let mut one_d = vec![Vec::new(); 4];
                    for i in block * 16..(block + 1) * 16 {
                        s.start_pixel_sample(px, i);
                        pix.push(s.get_pixel_2d());
                        for v in one_d.iter_mut() {
                            v.push(s.get_1d());
                        }
                    }
                    // Every elementary interval of area 1/16, including the 1/4 × 1/4 cells.
                    for (nx, ny) in [(4, 4), (16, 1), (1, 16), (2, 8), (8, 2)] {
                        assert!(
                            cell_counts(&pix, nx, ny).iter().all(|&c| c == 1),
                            "{name} {px:?} block {block} {nx}x{ny}"
                        );
                    }
                    for v in &one_d {
                        let pts: Vec<[f32; 2]> = v.iter().map(|&x| [x, 0.0]).collect();
                        assert!(cell_counts(&pts, 16, 1).iter().all(|&c| c == 1), "{name}");
                    }
                }
            }
        }
        // Later 2-D dimensions of the (0,2) sampler are (0,4,2)-nets too.
        let mut s = Sampler::from(ZeroTwoSampler::new(16, 8));
        let mut pts = Vec::new();
        for i in 0..16 {
            s.start_pixel_sample([1, 2], i);
            let _ = s.get_pixel_2d();
            let _ = s.get_1d();
            pts.push(s.get_2d());
        }
        for (nx, ny) in [(4, 4), (16, 1), (1, 16), (2, 8), (8, 2)] {
            assert!(cell_counts(&pts, nx, ny).iter().all(|&c| c == 1));
        }
    }

    #[test]
    fn halton_pixel_samples_stratified() {
        // 12 = 4 · 3 consecutive samples of a pixel fill each 1/4 × 1/3 cell once, and 16
        // samples fill each 1/16 column once.
        let mut s = Sampler::from(HaltonSampler::new(12, [37, 23], 1));
        for &px in &PIXELS {
            let (pix, _) = per_pixel(&mut s, px, 12);
            assert!(cell_counts(&pix, 4, 3).iter().all(|&c| c == 1), "{px:?}");
            let (pix, _) = per_pixel(&mut s, px, 16);
            assert!(cell_counts(&pix, 16, 1).iter().all(|&c| c == 1), "{px:?}");
        }
    }

    #[test]
    fn mean_of_get_1d_is_one_half() {
        const PIXELS_PER_SIDE: i32 = 16;
        const SPP: u32 = 16;
        const DIMS: usize = 21;
        let n = (PIXELS_PER_SIDE * PIXELS_PER_SIDE) as f64 * f64::from(SPP);
        // Standard error of the mean of n uniform values, with a generous 5-sigma tolerance.
        let tolerance = 5.0 * (1.0 / 12.0 / n).sqrt();
        for (name, mut s) in all_samplers(SPP) {
            let mut sums = [0.0f64; DIMS];
            for y in 0..PIXELS_PER_SIDE {
                for x in 0..PIXELS_PER_SIDE {
                    for i in 0..SPP {
                        s.start_pixel_sample([x, y], i);
                        for sum in sums.iter_mut() {
                            *sum += f64::from(s.get_1d());
                        }
                    }
                }
            }
            for (d, sum) in sums.iter().enumerate() {
                let mean = sum / n;
                assert!(
                    (mean - 0.5).abs() < tolerance,
                    "{name} dim {d}: mean {mean} (tolerance {tolerance})"
                );
            }
        }
    }

    #[test]
    fn dimensions_are_decorrelated() {
        // Sample correlation between consecutive 1-D dimensions over many pixel samples is small.
        for (name, mut s) in all_samplers(16) {
            let mut xs = Vec::new();
            for y in 0..16 {
                for x in 0..16 {
                    for i in 0..16 {
                        s.start_pixel_sample([x, y], i);
                        let _ = s.get_pixel_2d();
                        xs.push([s.get_1d(), s.get_1d(), s.get_1d()]);
                    }
                }
            }
            let n = xs.len() as f64;
            for (a, b) in [(0usize, 1usize), (1, 2), (0, 2)] {
                let cov: f64 = xs
                    .iter()
                    .map(|v| (f64::from(v[a]) - 0.5) * (f64::from(v[b]) - 0.5))
                    .sum::<f64>()
                    / n;
                let corr = cov * 12.0;
                assert!(corr.abs() < 5.0 / n.sqrt(), "{name} dims {a},{b}: {corr}");
            }
        }
    }

    #[test]
    fn pixels_are_decorrelated() {
        // Neighbouring pixels do not get the same values (centred strata repeat by design).
        for (name, mut s) in all_samplers(16) {
            if name == "stratified-centred" {
                continue;
            }
            let a = trace(&mut s, [10, 10], 3);
            let b = trace(&mut s, [11, 10], 3);
            let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
            assert!(same < 4, "{name}: {same} equal values");
        }
    }
}
