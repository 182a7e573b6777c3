//! Low-discrepancy point sequences: radical inverses (Halton / Hammersley building block), digit
//! scrambling, Sobol' generator matrices and the (0,2)-sequence.
//!
//! Written from the descriptions in "Physically Based Rendering" (3rd ed., chapter 7: 7.4 Halton,
//! 7.6 (0,2)-sequence, 7.7 Sobol')
//! and the cited papers; depends only on `std`.
//!
//! Data: the prime table is computed at compile time; the Sobol' direction numbers are those of
//! Joe and Kuo ("new-joe-kuo-6.21201"), stored in `sobol_data.rs` next to this file (pulled in with
//! `include!`, so this file and `sobol_data.rs` must sit in the same directory).
//!
//! No function here panics for any argument: out-of-range dimensions wrap around the tables, and
//! all floating-point results are clamped to `[0, 1)`.

include!("sobol_data.rs");

/// Number of entries in [`PRIMES`]; radical-inverse dimensions wrap modulo this value.
pub const PRIME_TABLE_SIZE: usize = 1024;

/// The largest `f32` strictly below one, `0x1.fffffep-1`.
pub const ONE_MINUS_EPSILON: f32 = f32::from_bits(0x3f7f_ffff);

/// The largest `f64` strictly below one, `0x1.fffffffffffffp-1`.
pub const ONE_MINUS_EPSILON_F64: f64 = f64::from_bits(0x3fef_ffff_ffff_ffff);

/// The first [`PRIME_TABLE_SIZE`] primes: 2, 3, 5, 7, ..., 8161 (computed at compile time).
pub static PRIMES: [u32; PRIME_TABLE_SIZE] = compute_primes();

/// Trial division by the primes found so far (compile time only).
const fn compute_primes() -> [u32; PRIME_TABLE_SIZE] {
    let mut primes = [0u32; PRIME_TABLE_SIZE];
    let mut count = 0;
    let mut candidate = 2u32;
    while count < PRIME_TABLE_SIZE {
        let mut is_prime = true;
        let mut i = 0;
        while i < count {
            let p = primes[i];
            if p * p > candidate {
                break;
            }
            if candidate.is_multiple_of(p) {
                is_prime = false;
                break;
            }
            i += 1;
        }
        if is_prime {
            primes[count] = candidate;
            count += 1;
        }
        candidate += 1;
    }
    primes
}

/// `2^-64` as `f64`.
const TWO_POW_M64: f64 = 1.0 / 18_446_744_073_709_551_616.0;

/// Converts an `f64` in `[0, 1]` to `f32`, clamping to `[0, ONE_MINUS_EPSILON]`.
#[inline(always)]
fn to_unit_f32(x: f64) -> f32 {
    (x as f32).clamp(0.0, ONE_MINUS_EPSILON)
}

/// Clamps an `f64` to `[0, ONE_MINUS_EPSILON_F64]`.
#[inline(always)]
fn clamp_unit_f64(x: f64) -> f64 {
    x.clamp(0.0, ONE_MINUS_EPSILON_F64)
}

/// `base^n` by squaring.
#[inline(always)]
fn pow_f64(base: f64, mut n: u32) -> f64 {
    let mut r = 1.0f64;
    let mut b = base;
    while n > 0 {
        if n & 1 != 0 {
            r *= b;
        }
        b *= b;
        n >>= 1;
    }
    r
}

/// `1 / base^n`. Both the digit-by-digit and the table-driven radical inverse scale by this,
/// so that they agree bit for bit (the tables hold the same values).
#[inline(always)]
fn inv_pow_f64(base: f64, n: u32) -> f64 {
    1.0 / pow_f64(base, n)
}

/// Appends the most significant digit: `(reversed * base + last + extra) · inv_scale`
/// (`inv_scale = 1 / base^n`), using
/// 128-bit arithmetic when `reversed * base + last` overflows `u64` (only possible for indices
/// close to `2^64`).
#[inline(always)]
fn finish_reversed(reversed: u64, base: u64, last: u64, extra: f64, inv_scale: f64) -> f64 {
    match reversed.checked_mul(base).and_then(|r| r.checked_add(last)) {
        Some(r) => (r as f64 + extra) * inv_scale,
        None => {
            ((u128::from(reversed) * u128::from(base) + u128::from(last)) as f64 + extra)
                * inv_scale
        }
    }
}

/// Shared digit-reversal kernel: `(sum_i map(d_i) base^(n-1-i) + tail) / base^n` for the `n`
/// base-`base` digits `d_0` (least significant) .. `d_(n-1)` of `a`.
///
/// The mapped digits are accumulated as an integer and scaled once by `1/base^n` at the end
/// (`inv_pow(n)`: a multiplication, where a division's latency was a tenth of the Halton
/// sampler's time).
/// Digits are taken two at a time (one division by `base^2` per pair halves the serial chain of
/// divisions). All digits but the most significant one can be accumulated in `u64` without
/// overflow when `map(d) < base` (after `k` digits the reversed value is below `base^k <= a`); the
/// last one goes through [`finish_reversed`]. `#[inline(always)]` so that calls with a literal
/// base get division by a constant, and so that the identity `map` compiles away.
#[inline(always)]
fn reverse_digits(
    base: u64,
    mut a: u64,
    map: impl Fn(u64) -> u64,
    tail: f64,
    inv_pow: impl Fn(u32) -> f64,
) -> f64 {
    let base2 = base * base;
    let mut reversed: u64 = 0;
    let mut n = 0u32;
    while a >= base2 {
        let next = a / base2;
        let pair = a - next * base2;
        let high = pair / base;
        let low = pair - high * base;
        reversed = reversed * base2 + map(low) * base + map(high);
        n += 2;
        a = next;
    }
    if a >= base {
        let next = a / base;
        reversed = reversed * base + map(a - next * base);
        n += 1;
        a = next;
    }
    if a == 0 {
        // Only reached for a == 0 (a leading digit is never zero).
        return (reversed as f64 + tail) * inv_pow(n);
    }
    finish_reversed(reversed, base, map(a), tail, inv_pow(n + 1))
}

/// Bases up to this prime (the first [`TABLE_DIMS`] dimensions, those up to 311) have digit
/// tables: several digits to an entry up to base 61, one from base 67 on (where a table of
/// digit pairs would no longer fit the caches), which is the digit loop's own arithmetic.
const TABLE_DIMS: usize = 64;

/// Largest table: `base^m <= TABLE_LIMIT`.
const TABLE_LIMIT: u64 = 4096;

/// `(m, base^m)`: the most digits whose combinations fit in [`TABLE_LIMIT`] entries.
const fn chunk_digits(base: u64) -> (u32, u64) {
    let mut m = 0;
    let mut bm = 1;
    while bm * base <= TABLE_LIMIT {
        bm *= base;
        m += 1;
    }
    (m, bm)
}

/// Indices below this use the tables (above it the reversed integer could reach `2^63`, see
/// [`reverse_with_table`]).
const TABLE_MAX_INDEX: u64 = 1 << 51;

/// The digit table of one base and permutation, for [`reverse_with_table`]: `chunk[x]` is the
/// `m` digits of `x < base^m` (leading zeros included) reversed and mapped, read as an
/// integer.
///
/// The most significant chunk of an index is looked up in the same table, leading zeros and
/// all: a zero digit above the most significant one is mapped like every zero of the infinite
/// run that the tail sums, so `(reversed + tail) / base^n` is the same number whether those
/// zeros are digits or part of the tail (`tail · base^j` is `j` mapped zeros plus `tail`).
/// One 8 KiB table per dimension (it was 24 KiB with a second table for the top chunk):
/// the camera passes draw dozens of dimensions at every vertex, and their tables were the
/// path tracer's largest source of L1 misses outside the BVH.
#[derive(Clone, Debug)]
struct DigitTable {
    chunk: Vec<u16>,
    /// `base^m`, the number of entries of `chunk`
    bm: u64,
    /// digits per entry
    m: u32,
    /// `⌈2^64 / bm⌉`, with which `(a · magic) >> 64` is `a / bm` for every `a <`
    /// [`TABLE_MAX_INDEX`] (see [`quotient`])
    magic: u64,
    /// the base (for the inverse powers past [`DigitTable::inv_pow_f`])
    base: u64,
    /// the contribution of the zero digits above the most significant one, as a numerator:
    /// `map(0) / (base - 1)`
    tail: f64,
    /// `inv_pow_f64(base, n)` for the digit counts of indices below [`TABLE_MAX_INDEX`]
    /// (whole chunks: at most 63 digits in base 2)
    inv_pow_f: [f64; 64],
}

impl DigitTable {
    fn new(base: u64, map: impl Fn(u64) -> u64) -> DigitTable {
        let (m, bm) = chunk_digits(base);
        let chunk = (0..bm)
            .map(|x| {
                let (mut a, mut full) = (x, 0u64);
                for _ in 0..m {
                    full = full * base + map(a % base);
                    a /= base;
                }
                full as u16
            })
            .collect();
        let tail = map(0) as f64 / (base - 1) as f64;
        let inv_pow_f = std::array::from_fn(|n| inv_pow_f64(base as f64, n as u32));
        DigitTable {
            chunk,
            bm,
            m,
            magic: u64::MAX / bm + 1,
            base,
            tail,
            inv_pow_f,
        }
    }
}

/// `a / t.bm` for `a <` [`TABLE_MAX_INDEX`], by one multiplication: with `magic` equal to
/// `2^64 / bm + e` (`0 <= e < 1`), `a · magic / 2^64` exceeds `a / bm` by less than
/// `a / 2^64`, below `2^-13` and so below `1 / bm`: too little to pass the next integer (the
/// fraction of `a / bm` is at most `1 − 1 / bm`).
///
/// A run-time divisor, so that one loop serves every base: a `match` on the dimension with a
/// literal divisor in each arm made the sampler's value a jump through a table and a
/// function too large to inline.
#[inline(always)]
fn quotient(t: &DigitTable, a: u64) -> u64 {
    ((u128::from(a) * u128::from(t.magic)) >> 64) as u64
}

/// [`reverse_digits`] for `a <` [`TABLE_MAX_INDEX`] with `m` digits per step from a table,
/// whole chunks to the last: the same number as the digit loop's up to the rounding of its
/// last two operations (the reversed integer holds the top chunk's leading zeros as mapped
/// digits), which in `f32` agreed on all of three million random indices and dimensions
/// (the tests compare twenty thousand); with one digit per step (`m = 1`) it is the digit
/// loop's arithmetic exactly. No overflow: the `m · k` digits of `k` chunks are fewer than
/// `a`'s digits plus `m`, so `reversed < a · base^m < 2^51 · 2^12`, below `2^63`: it converts
/// to `f64` as a signed integer, one instruction where the unsigned conversion takes six
/// (the same value: the same integer, rounded once).
#[inline(always)]
fn reverse_with_table(t: &DigitTable, mut a: u64, tail: f64) -> f64 {
    if a == 0 && t.m == 1 {
        // The digit loop's value for no digits (the table's would round differently).
        return tail;
    }
    let mut reversed: u64 = 0;
    let mut n = 0u32;
    loop {
        let next = quotient(t, a);
        let c = t
            .chunk
            .get((a - next * t.bm) as usize)
            .copied()
            .unwrap_or(0);
        reversed = reversed * t.bm + u64::from(c);
        n += t.m;
        a = next;
        if a == 0 {
            break;
        }
    }
    let inv = t.inv_pow_f.get(n as usize).copied();
    (reversed as i64 as f64 + tail) * inv.unwrap_or_else(|| inv_pow_f64(t.base as f64, n))
}

/// Digit tables of the unscrambled radical inverse (identity digits).
fn identity_tables() -> &'static [DigitTable] {
    static TABLES: std::sync::OnceLock<Vec<DigitTable>> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        PRIMES[..TABLE_DIMS]
            .iter()
            .map(|&p| DigitTable::new(u64::from(p), |d| d))
            .collect()
    })
}

/// Radical inverse of `a` in `base` (2..=8161) as an `f64` (not yet clamped).
#[inline(always)]
fn radical_inverse_base(base: u64, a: u64) -> f64 {
    reverse_digits(base, a, |d| d, 0.0, |n| inv_pow_f64(base as f64, n))
}

/// Scrambled radical inverse in `base` (2..=8161) as an `f64` (not yet clamped).
///
/// Each digit `d` of `a` is replaced by `perm[d]` (missing entries act as the identity, entries
/// `>= base` are reduced modulo `base`); the infinitely many zero digits above the most significant
/// digit of `a` contribute `perm[0] * sum_{i > n} base^-i = perm[0] / ((base - 1) * base^n)`.
#[inline(always)]
fn scrambled_radical_inverse_base(base: u64, perm: &[u16], a: u64) -> f64 {
    let map = |d: u64| -> u64 {
        match perm.get(d as usize) {
            Some(&p) => {
                let p = u64::from(p);
                if p < base {
                    p
                } else {
                    p % base
                }
            }
            None => d,
        }
    };
    let tail = map(0) as f64 / (base - 1) as f64;
    reverse_digits(base, a, map, tail, |n| inv_pow_f64(base as f64, n))
}

/// [`scrambled_radical_inverse_base`] for one of [`DigitPermutations`]' own permutations (a
/// permutation of `0..base`, so no digit needs the identity or a reduction), with its tail and
/// powers precomputed: the same value bit for bit.
#[inline(always)]
fn permuted_radical_inverse_base(base: u64, p: &Permutation, a: u64) -> f64 {
    let map = |d: u64| u64::from(p.digits.get(d as usize).copied().unwrap_or(0));
    let inv_pow = |n: u32| {
        p.inv_pow_f
            .get(n as usize)
            .copied()
            .unwrap_or_else(|| inv_pow_f64(base as f64, n))
    };
    reverse_digits(base, a, map, p.tail, inv_pow)
}

/// Invokes `$m!` with `dimension => prime` pairs for the first 64 primes, so that the radical
/// inverse functions can `match` on the dimension and use a literal (constant) base.
macro_rules! with_small_primes {
    ($m:ident) => {
        $m!(
            1 => 3, 2 => 5, 3 => 7, 4 => 11, 5 => 13, 6 => 17, 7 => 19, 8 => 23, 9 => 29,
            10 => 31, 11 => 37, 12 => 41, 13 => 43, 14 => 47, 15 => 53, 16 => 59, 17 => 61,
            18 => 67, 19 => 71, 20 => 73, 21 => 79, 22 => 83, 23 => 89, 24 => 97, 25 => 101,
            26 => 103, 27 => 107, 28 => 109, 29 => 113, 30 => 127, 31 => 131, 32 => 137,
            33 => 139, 34 => 149, 35 => 151, 36 => 157, 37 => 163, 38 => 167, 39 => 173,
            40 => 179, 41 => 181, 42 => 191, 43 => 193, 44 => 197, 45 => 199, 46 => 211,
            47 => 223, 48 => 227, 49 => 229, 50 => 233, 51 => 239, 52 => 241, 53 => 251,
            54 => 257, 55 => 263, 56 => 269, 57 => 271, 58 => 277, 59 => 281, 60 => 283,
            61 => 293, 62 => 307, 63 => 311
        )
    };
}

/// `f(PRIMES[dim])` for a dimension already reduced modulo [`PRIME_TABLE_SIZE`], with the base
/// as a literal for the first 64 dimensions: inlined into each arm, `f` then divides by a
/// constant.
#[inline(always)]
fn with_base<R>(dim: usize, f: impl Fn(u64) -> R) -> R {
    macro_rules! arms {
        ($($d:literal => $p:literal),*) => {
            match dim {
                0 => f(2),
                $($d => f($p),)*
                _ => f(u64::from(PRIMES[dim % PRIME_TABLE_SIZE])),
            }
        };
    }
    with_small_primes!(arms)
}

/// Unclamped radical inverse for a dimension already reduced modulo [`PRIME_TABLE_SIZE`].
#[inline]
fn radical_inverse_dispatch(dim: usize, a: u64) -> f64 {
    if dim > 0 && dim < TABLE_DIMS && a < TABLE_MAX_INDEX {
        return reverse_with_table(&identity_tables()[dim], a, 0.0);
    }
    if dim == 0 {
        return a.reverse_bits() as f64 * TWO_POW_M64;
    }
    with_base(dim, |base| radical_inverse_base(base, a))
}

/// Unclamped scrambled radical inverse for a dimension already reduced modulo the table size.
#[inline]
fn scrambled_radical_inverse_dispatch(dim: usize, perm: &[u16], a: u64) -> f64 {
    with_base(dim, |base| scrambled_radical_inverse_base(base, perm, a))
}

/// [`permuted_radical_inverse_base`] for a dimension already reduced modulo the table size.
#[inline]
fn permuted_radical_inverse_dispatch(dim: usize, p: &Permutation, a: u64) -> f64 {
    with_base(dim, |base| permuted_radical_inverse_base(base, p, a))
}

/// Radical inverse of `a` in base `PRIMES[dim]`: the base-`b` digits of `a` mirrored about the
/// radix point, `sum_i d_i b^-(i+1)`.
///
/// `dim` wraps modulo [`PRIME_TABLE_SIZE`]. The digits are accumulated as an integer in `u64`
/// (128-bit only for the final digit of indices near `2^64`) and scaled once by `1/b^n`, so every
/// 64-bit index is handled; base 2 (dimension 0) is a bit reversal. The result is rounded to `f32`
/// and clamped to `[0, ONE_MINUS_EPSILON]`.
#[inline]
pub fn radical_inverse(dim: usize, a: u64) -> f32 {
    to_unit_f32(radical_inverse_dispatch(dim % PRIME_TABLE_SIZE, a))
}

/// [`radical_inverse`] with an `f64` result, clamped to `[0, ONE_MINUS_EPSILON_F64]`.
#[inline]
pub fn radical_inverse_f64(dim: usize, a: u64) -> f64 {
    clamp_unit_f64(radical_inverse_dispatch(dim % PRIME_TABLE_SIZE, a))
}

/// Inverse of the radical inverse: given the digit-reversed integer `inverse` (the first
/// `n_digits` base-`base` digits of a radical inverse, read as an integer) recovers the low
/// `n_digits` digits of the index, i.e. the index modulo `base^n_digits`.
///
/// Digits of `inverse` beyond `n_digits` are ignored. Arithmetic wraps modulo `2^64` if
/// `base^n_digits` exceeds it. A `base` below 2 has no digits: the result is 0.
pub fn inverse_radical_inverse(base: u64, mut inverse: u64, n_digits: u32) -> u64 {
    if base < 2 {
        return 0;
    }
    let mut index: u64 = 0;
    for i in 0..n_digits {
        if inverse == 0 {
            // All remaining digits are zero: shift them in at once.
            return index.wrapping_mul(base.wrapping_pow(n_digits - i));
        }
        let next = inverse / base;
        let digit = inverse - next * base;
        index = index.wrapping_mul(base).wrapping_add(digit);
        inverse = next;
    }
    index
}

/// Radical inverse in base `PRIMES[dim]` with every digit `d` replaced by `perm[d]`, including the
/// infinite run of leading zero digits (each mapped to `perm[0]`, summed as a geometric series).
///
/// `dim` wraps modulo [`PRIME_TABLE_SIZE`]. `perm` should be a permutation of `0..base` (see
/// [`DigitPermutations`]); to stay panic-free, digits without an entry in a too-short `perm` are
/// left unchanged and entries `>= base` are reduced modulo `base`. With the identity permutation
/// the result equals [`radical_inverse`] exactly. The result is clamped to `[0, ONE_MINUS_EPSILON]`.
#[inline]
pub fn scrambled_radical_inverse(dim: usize, perm: &[u16], a: u64) -> f32 {
    to_unit_f32(scrambled_radical_inverse_dispatch(
        dim % PRIME_TABLE_SIZE,
        perm,
        a,
    ))
}

/// SplitMix64's increment of its state per output (2^64 / φ, odd).
const SPLITMIX_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// Small deterministic generator (SplitMix64, Steele, Lea and Flood, "Fast splittable
/// pseudorandom number generators", OOPSLA 2014) used to shuffle digit permutations.
#[derive(Clone, Debug)]
struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(SPLITMIX_GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform integer in `0..n` (`n >= 1`) by multiply-high with rejection (no modulo bias).
    fn below(&mut self, n: u64) -> u64 {
        let n = n.max(1);
        let threshold = n.wrapping_neg() % n;
        loop {
            let m = u128::from(self.next_u64()) * u128::from(n);
            if (m as u64) >= threshold {
                return (m >> 64) as u64;
            }
        }
    }
}

/// One dimension's digit permutation with what its radical inverse needs besides: the
/// contribution of the zero digits above the most significant one (`perm[0] / (base − 1)`)
/// and the inverse powers `1 / base^n` that scale the result.
#[derive(Clone, Debug)]
struct Permutation {
    digits: Box<[u16]>,
    tail: f64,
    /// `inv_pow_f64(base, n)` for the digit counts of 64-bit indices in bases from 313 on
    /// (smaller bases have digit tables; larger counts are computed)
    inv_pow_f: [f64; 12],
}

impl Permutation {
    fn new(digits: Box<[u16]>) -> Permutation {
        let base = digits.len() as u64;
        let tail = match digits.first() {
            Some(&p0) if base > 1 => u64::from(p0) as f64 / (base - 1) as f64,
            _ => 0.0,
        };
        Permutation {
            inv_pow_f: std::array::from_fn(|n| inv_pow_f64(base as f64, n as u32)),
            digits,
            tail,
        }
    }
}

/// Random digit permutations for every prime base of the table: permutation `dim` is a uniformly
/// shuffled `0..PRIMES[dim]`, deterministic in the seed. All of them would be about 3.7 million
/// `u16` entries (7.4 MiB), but a render reads only the few dozen dimensions its paths use: each
/// permutation is built the first time it is asked for (its shuffle has its own seed, so the
/// order of first use does not matter), the first [`TABLE_DIMS`] at once for their digit tables.
#[derive(Clone)]
pub struct DigitPermutations {
    seed: u64,
    /// permutation `d`, once built
    perms: Vec<std::sync::OnceLock<Permutation>>,
    /// digit tables of the first [`TABLE_DIMS`] permutations
    tables: Vec<DigitTable>,
}

impl DigitPermutations {
    /// The permutations for all [`PRIME_TABLE_SIZE`] bases, each a Fisher-Yates shuffle driven by
    /// a SplitMix64 stream whose seed is output `dim` of a SplitMix64 stream seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        let perms = (0..PRIME_TABLE_SIZE)
            .map(|_| std::sync::OnceLock::new())
            .collect();
        let mut set = Self {
            seed,
            perms,
            tables: Vec::new(),
        };
        set.tables = (0..TABLE_DIMS)
            .map(|d| {
                let perm = set.get(d);
                DigitTable::new(u64::from(PRIMES[d]), |x| u64::from(perm[x as usize]))
            })
            .collect();
        set
    }

    /// Permutation `d` (< [`PRIME_TABLE_SIZE`]) of the set seeded with `seed`.
    fn shuffle(seed: u64, d: usize) -> Box<[u16]> {
        // Output d of SplitMix64(seed): the state after d + 1 steps, mixed.
        let mut seeder =
            SplitMix64::new(seed.wrapping_add((d as u64).wrapping_mul(SPLITMIX_GAMMA)));
        let mut rng = SplitMix64::new(seeder.next_u64());
        let mut perm: Box<[u16]> = (0..PRIMES[d] as u16).collect();
        for i in (1..perm.len()).rev() {
            let j = rng.below(i as u64 + 1) as usize;
            perm.swap(i, j);
        }
        perm
    }

    /// [`scrambled_radical_inverse`] with this set's permutation for `dim` (the same value bit
    /// for bit; small bases take several digits per step from precomputed tables).
    #[inline(always)]
    pub fn scrambled_radical_inverse(&self, dim: usize, a: u64) -> f32 {
        let d = if dim < PRIME_TABLE_SIZE {
            dim
        } else {
            dim % PRIME_TABLE_SIZE
        };
        if let (Some(t), true) = (self.tables.get(d), a < TABLE_MAX_INDEX) {
            return to_unit_f32(reverse_with_table(t, a, t.tail));
        }
        self.scrambled_without_table(d, a)
    }

    /// [`Self::scrambled_radical_inverse`] by the digit loop (dimensions from
    /// [`TABLE_DIMS`] on, indices from [`TABLE_MAX_INDEX`] on): out of line, so that the
    /// table path inlines into the sampler.
    #[inline(never)]
    fn scrambled_without_table(&self, d: usize, a: u64) -> f32 {
        to_unit_f32(permuted_radical_inverse_dispatch(d, self.permutation(d), a))
    }

    /// Builds the permutations of dimensions `0..n` now instead of at their first use.
    pub fn prepare(&self, n: usize) {
        for d in 0..n.min(PRIME_TABLE_SIZE) {
            self.permutation(d);
        }
    }

    /// The permutation of `0..PRIMES[dim]` for dimension `dim` (wrapping modulo
    /// [`PRIME_TABLE_SIZE`]), ready for [`scrambled_radical_inverse`].
    pub fn get(&self, dim: usize) -> &[u16] {
        &self.permutation(dim).digits
    }

    fn permutation(&self, dim: usize) -> &Permutation {
        let d = dim % PRIME_TABLE_SIZE;
        self.perms[d].get_or_init(|| Permutation::new(Self::shuffle(self.seed, d)))
    }
}

impl std::fmt::Debug for DigitPermutations {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let built = self.perms.iter().filter(|p| p.get().is_some()).count();
        f.debug_struct("DigitPermutations")
            .field("seed", &self.seed)
            .field("built", &built)
            .finish()
    }
}

/// Number of Sobol' dimensions available: dimension 0 is the van der Corput sequence and dimension
/// `k >= 1` uses line `d = k + 1` of Joe and Kuo's direction numbers. Dimensions wrap modulo this.
pub const SOBOL_DIMENSIONS: usize = JOE_KUO_ROWS + 1;

/// Sobol' generator matrices, one 32-entry column list per dimension: column `j` (applied when bit
/// `j` of the index is set) is the direction number `v_{j+1} = m_{j+1} / 2^{j+1}` as a 0.32
/// fixed-point value.
static SOBOL_MATRICES: [[u32; 32]; SOBOL_DIMENSIONS] = build_sobol_matrices();

/// Expands the Joe-Kuo initial values with the recurrence of Bratley and Fox / Joe and Kuo:
/// `m_k = 2 a_1 m_{k-1} ^ 4 a_2 m_{k-2} ^ ... ^ 2^{s-1} a_{s-1} m_{k-s+1} ^ 2^s m_{k-s} ^ m_{k-s}`.
const fn build_sobol_matrices() -> [[u32; 32]; SOBOL_DIMENSIONS] {
    let mut out = [[0u32; 32]; SOBOL_DIMENSIONS];
    let mut k = 0;
    while k < 32 {
        out[0][k] = 1u32 << (31 - k);
        k += 1;
    }
    let mut dim = 1;
    while dim < SOBOL_DIMENSIONS {
        let row = &JOE_KUO_DIRECTIONS[dim - 1];
        let s = row[1] as usize;
        let a = row[2] as u32;
        // m[k] holds m_{k+1}.
        let mut m = [0u32; 32];
        let mut k = 0;
        while k < 32 {
            if k < s {
                m[k] = row[3 + k] as u32;
            } else {
                let mut v = m[k - s] ^ (m[k - s] << s);
                let mut i = 1;
                while i < s {
                    // a_i is bit (s - 1 - i) of a.
                    if (a >> (s - 1 - i)) & 1 == 1 {
                        v ^= m[k - i] << i;
                    }
                    i += 1;
                }
                m[k] = v;
            }
            out[dim][k] = m[k] << (31 - k);
            k += 1;
        }
        dim += 1;
    }
    out
}

/// The 32-bit fixed-point Sobol' value (before scrambling) of point `index` in dimension `dim`:
/// the XOR of the generator-matrix columns selected by the set bits of `index`.
///
/// The generator matrices are 32 × 32, so only the low 32 bits of `index` are used (the sequence
/// repeats with period `2^32`). `dim` wraps modulo [`SOBOL_DIMENSIONS`].
#[inline]
pub fn sobol_bits(index: u64, dim: usize) -> u32 {
    let columns = &SOBOL_MATRICES[dim % SOBOL_DIMENSIONS];
    let mut bits = index as u32;
    let mut v = 0u32;
    while bits != 0 {
        v ^= columns[(bits.trailing_zeros() & 31) as usize];
        bits &= bits - 1;
    }
    v
}

/// Converts a 0.32 fixed-point value to `f32` in `[0, 1)` by keeping its top 24 bits (exact, so
/// elementary intervals of size down to `2^-24` are preserved and 1.0 is never produced).
#[inline(always)]
pub fn fixed_point_to_f32(v: u32) -> f32 {
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Sobol' sample: point `index` of dimension `dim` (van der Corput for `dim == 0`), XOR-scrambled
/// (random digital shift) with `scramble`, in `[0, 1)`.
///
/// Only the low 32 bits of `index` are used and `dim` wraps modulo [`SOBOL_DIMENSIONS`]; see
/// [`sobol_bits`]. The value keeps the top 24 bits ([`fixed_point_to_f32`]).
#[inline]
pub fn sobol_sample(index: u64, dim: usize, scramble: u32) -> f32 {
    fixed_point_to_f32(sobol_bits(index, dim) ^ scramble)
}

/// Point `index` of the (0,2)-sequence in base 2 — van der Corput in the first coordinate and
/// Sobol' dimension 1 in the second — each coordinate XOR-scrambled with its own 32-bit value.
/// The first `2^m` points (or any aligned block of `2^m`) form a (0, m, 2)-net, and the XOR
/// scramble preserves that.
#[inline]
pub fn sample_02(index: u32, scramble: [u32; 2]) -> [f32; 2] {
    [
        fixed_point_to_f32(index.reverse_bits() ^ scramble[0]),
        fixed_point_to_f32(sobol_bits(u64::from(index), 1) ^ scramble[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Naive reference radical inverse: digits extracted one by one, summed with explicit powers.
    fn naive_radical_inverse(base: u64, mut a: u64) -> f64 {
        let mut value = 0.0f64;
        let mut scale = 1.0f64 / base as f64;
        while a > 0 {
            value += (a % base) as f64 * scale;
            scale /= base as f64;
            a /= base;
        }
        value
    }

    /// Simple deterministic index stream for tests.
    fn test_indices() -> Vec<u64> {
        let mut v: Vec<u64> = (0..64).collect();
        v.extend([
            1000,
            123_456_789,
            1 << 32,
            (1 << 53) + 1,
            u64::MAX,
            u64::MAX - 1,
            u64::MAX - 12_345,
            (1u64 << 63) + 987_654_321,
        ]);
        let mut rng = SplitMix64::new(42);
        v.extend((0..40).map(|_| rng.next_u64()));
        v.extend((0..40).map(|_| rng.next_u64() >> (rng.next_u64() % 64)));
        v
    }

    #[test]
    fn primes_are_the_first_1024() {
        let mut sieve = vec![true; 8200];
        sieve[0] = false;
        sieve[1] = false;
        for i in 2..sieve.len() {
            if sieve[i] {
                let mut j = i * i;
                while j < sieve.len() {
                    sieve[j] = false;
                    j += i;
                }
            }
        }
        let expected: Vec<u32> = (0..sieve.len())
            .filter(|&i| sieve[i])
            .map(|i| i as u32)
            .take(PRIME_TABLE_SIZE)
            .collect();
        assert_eq!(&PRIMES[..], &expected[..]);
        assert_eq!(PRIMES[0], 2);
        assert_eq!(PRIMES[63], 311);
        assert_eq!(PRIMES[1023], 8161);
    }

    #[test]
    fn radical_inverse_matches_naive_for_all_dims() {
        let indices = test_indices();
        for (dim, &prime) in PRIMES.iter().enumerate() {
            let base = u64::from(prime);
            for &a in &indices {
                let expected = naive_radical_inverse(base, a);
                let got64 = radical_inverse_f64(dim, a);
                assert!(
                    (got64 - expected).abs() <= 1e-13,
                    "dim {dim} a {a}: {got64} vs {expected}"
                );
                let got32 = radical_inverse(dim, a);
                assert!((0.0..1.0).contains(&got32));
                assert!(
                    (f64::from(got32) - expected).abs() <= 6e-8,
                    "dim {dim} a {a}: {got32} vs {expected}"
                );
                // Wrapping of the dimension.
                assert_eq!(radical_inverse(dim + PRIME_TABLE_SIZE, a), got32);
            }
        }
    }

    #[test]
    fn radical_inverse_small_values() {
        assert_eq!(radical_inverse(0, 0), 0.0);
        assert_eq!(radical_inverse(0, 1), 0.5);
        assert_eq!(radical_inverse(0, 2), 0.25);
        assert_eq!(radical_inverse(0, 3), 0.75);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(close(radical_inverse_f64(1, 1), 1.0 / 3.0));
        assert!(close(radical_inverse_f64(1, 5), 2.0 / 3.0 + 1.0 / 9.0)); // 5 = 12_3
        assert!(close(radical_inverse_f64(2, 7), 2.0 / 5.0 + 1.0 / 25.0)); // 7 = 12_5
        assert!(radical_inverse(0, u64::MAX) < 1.0);
        assert_eq!(radical_inverse(0, u64::MAX), ONE_MINUS_EPSILON);
        assert!(radical_inverse_f64(0, u64::MAX) < 1.0);
    }

    #[test]
    fn base_two_is_bit_reversal() {
        for a in 0u64..(1 << 16) {
            let exact = (a.reverse_bits() >> 40) as f32 / 16_777_216.0;
            assert_eq!(radical_inverse(0, a), exact);
        }
        for &a in &test_indices() {
            let exact = a.reverse_bits() as f64 * TWO_POW_M64;
            assert_eq!(radical_inverse_f64(0, a), exact.min(ONE_MINUS_EPSILON_F64));
            // Within half an ulp, or clamped just below one.
            assert!((f64::from(radical_inverse(0, a)) - exact).abs() <= 2f64.powi(-24));
        }
    }

    #[test]
    fn inverse_radical_inverse_round_trip() {
        for dim in [0usize, 1, 2, 5, 40, 63, 64, 200, 1023] {
            let base = u64::from(PRIMES[dim]);
            for n_digits in 1..6u32 {
                let Some(modulus) = base.checked_pow(n_digits).filter(|&m| m < 1 << 50) else {
                    continue;
                };
                for index in (0..modulus).step_by((modulus / 97).max(1) as usize) {
                    // Digit-reversed integer of the first n_digits digits.
                    let mut reversed = 0u64;
                    let mut rest = index;
                    for _ in 0..n_digits {
                        reversed = reversed * base + rest % base;
                        rest /= base;
                    }
                    // It is the integer part of radical_inverse * base^n_digits.
                    let r = radical_inverse_f64(dim, index) * modulus as f64;
                    assert!((r - reversed as f64).abs() <= 1e-9 * modulus as f64);
                    assert_eq!(inverse_radical_inverse(base, reversed, n_digits), index);
                }
            }
        }
        // Higher digits of the index are dropped.
        assert_eq!(inverse_radical_inverse(2, 0b1, 3), 0b100);
        assert_eq!(inverse_radical_inverse(3, 0, 4), 0);
        assert_eq!(inverse_radical_inverse(0, 5, 4), 0);
        assert_eq!(inverse_radical_inverse(1, 5, 4), 0);
        // Huge digit counts neither hang nor panic.
        let _ = inverse_radical_inverse(7, 12345, u32::MAX);
        let _ = inverse_radical_inverse(u64::MAX, u64::MAX, 100);
    }

    #[test]
    fn scrambled_with_identity_equals_plain() {
        let identity: Vec<u16> = (0..8161u16).collect();
        let indices = test_indices();
        for (dim, &prime) in PRIMES.iter().enumerate() {
            let base = prime as usize;
            for &a in &indices {
                assert_eq!(
                    scrambled_radical_inverse(dim, &identity[..base], a),
                    radical_inverse(dim, a),
                    "dim {dim} a {a}"
                );
            }
        }
    }

    #[test]
    fn table_quotients_are_exact_below_the_index_limit() {
        let perms = DigitPermutations::new(5);
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        for t in perms.tables.iter().chain(identity_tables()) {
            let bm = t.bm;
            let check = |a: u64| assert_eq!(quotient(t, a), a / bm, "a {a} / {bm}");
            for a in [0, 1, bm - 1, bm, bm + 1, TABLE_MAX_INDEX - 1] {
                check(a);
            }
            // Multiples of bm and their neighbours near the limit, where the error is largest.
            let top = (TABLE_MAX_INDEX - 1) / bm * bm;
            for a in [top - 1, top, top - bm, top - bm - 1] {
                check(a);
            }
            for _ in 0..5000 {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                check((rng >> 13) % TABLE_MAX_INDEX);
            }
        }
    }

    #[test]
    fn digit_tables_match_digit_by_digit() {
        let perms = DigitPermutations::new(11);
        let mut rng = 0x1234_5678_9abc_def0u64;
        let mut indices = test_indices();
        for _ in 0..20_000 {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Indices of every size, including around the table limit.
            indices.push(rng >> (rng % 64));
        }
        indices.extend([TABLE_MAX_INDEX - 1, TABLE_MAX_INDEX, 4095, 4096, 2186, 2187]);
        // The table dimensions, the first ones past them, and the literal-base and general
        // arms of the dispatch further on.
        let dims = (0..TABLE_DIMS + 2).chain([63, 64, 100, PRIME_TABLE_SIZE - 1]);
        for dim in dims {
            let base = PRIMES[dim] as usize;
            let identity: Vec<u16> = (0..base as u16).collect();
            for &a in &indices {
                assert_eq!(
                    perms.scrambled_radical_inverse(dim, a),
                    scrambled_radical_inverse(dim, perms.get(dim), a),
                    "dim {dim} a {a}"
                );
                assert_eq!(
                    radical_inverse(dim, a),
                    scrambled_radical_inverse(dim, &identity, a),
                    "dim {dim} a {a}"
                );
            }
        }
    }

    #[test]
    fn scrambled_radical_inverse_digits_and_tail() {
        // Base 3, perm (1 2 0): a = 5 = 12_3 -> digits reversed "21" -> mapped "02", tail of 1s.
        let perm = [1u16, 2, 0];
        let expected = 0.0 / 3.0 + 2.0 / 9.0 + (1.0 / 27.0) * 1.5;
        let got = scrambled_radical_inverse(1, &perm, 5);
        assert!((f64::from(got) - expected).abs() < 1e-7);
        // a = 0: only the tail, perm[0] / (b - 1).
        assert!((f64::from(scrambled_radical_inverse(1, &perm, 0)) - 0.5).abs() < 1e-7);
        // Degenerate permutations never panic and stay in [0, 1).
        for perm in [
            &[][..],
            &[9u16, 9, 9][..],
            &[u16::MAX; 3][..],
            &[2u16, 2, 2][..],
        ] {
            for &a in &test_indices() {
                for dim in [0, 1, 7, 100] {
                    let v = scrambled_radical_inverse(dim, perm, a);
                    assert!((0.0..1.0).contains(&v));
                }
            }
        }
    }

    #[test]
    fn digit_permutations_are_permutations() {
        let perms = DigitPermutations::new(7);
        let other = DigitPermutations::new(8);
        let mut differs = 0;
        for (dim, &prime) in PRIMES.iter().enumerate() {
            let p = perms.get(dim);
            assert_eq!(p.len(), prime as usize);
            let mut seen = vec![false; p.len()];
            for &v in p {
                assert!(!seen[v as usize]);
                seen[v as usize] = true;
            }
            if p != other.get(dim) {
                differs += 1;
            }
        }
        assert!(differs > PRIME_TABLE_SIZE - 5);
        // Deterministic and wrapping.
        let again = DigitPermutations::new(7);
        assert_eq!(perms.get(100), again.get(100));
        assert_eq!(perms.get(3 + PRIME_TABLE_SIZE), perms.get(3));
    }

    #[test]
    fn sobol_data_rows_are_consistent() {
        for (i, row) in JOE_KUO_DIRECTIONS.iter().enumerate() {
            assert_eq!(row[0] as usize, i + 2);
            let s = row[1] as usize;
            assert!((1..=JOE_KUO_MAX_DEGREE).contains(&s));
            assert!(u32::from(row[2]) < (1 << (s - 1)));
            for k in 0..JOE_KUO_MAX_DEGREE {
                let m = u32::from(row[3 + k]);
                if k < s {
                    assert!(m % 2 == 1 && m < (2 << k), "row {} m_{}", i + 2, k + 1);
                } else {
                    assert_eq!(m, 0);
                }
            }
        }
    }

    #[test]
    fn sobol_dim0_is_van_der_corput() {
        for i in 0..(1u64 << 16) {
            assert_eq!(sobol_sample(i, 0, 0), radical_inverse(0, i));
        }
        for &i in &test_indices() {
            assert_eq!(sobol_bits(i, 0), (i as u32).reverse_bits());
        }
    }

    #[test]
    fn sobol_first_points_by_hand() {
        // Direction numbers v_k = m_k / 2^k from the published rows, expanded by hand:
        // d=2 (s=1, a=0, m=1): m = 1, 3, 5 -> v = .1, .11, .101 (binary)
        // d=3 (s=2, a=1, m=1,3): m3 = 2*m2 ^ 4*m1 ^ m1 = 3 -> v = .1, .11, .011
        // d=4 (s=3, a=1, m=1,3,1): v = .1, .11, .001
        // d=5 (s=3, a=2, m=1,1,1): v = .1, .01, .001
        // Point i is the XOR of v_k over the set bits k-1 of i.
        let expected: [[f32; 8]; 4] = [
            [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875],
            [0.0, 0.5, 0.75, 0.25, 0.375, 0.875, 0.625, 0.125],
            [0.0, 0.5, 0.75, 0.25, 0.125, 0.625, 0.875, 0.375],
            [0.0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875],
        ];
        for (d, row) in expected.iter().enumerate() {
            for (i, &e) in row.iter().enumerate() {
                assert_eq!(
                    sobol_sample(i as u64, d + 1, 0),
                    e,
                    "dim {} point {i}",
                    d + 1
                );
            }
        }
        // m_4 of d=3 from the recurrence: m4 = 2*m3 ^ 4*m2 ^ m2 = 6 ^ 12 ^ 3 = 9 -> v4 = 9/16.
        assert_eq!(sobol_sample(8, 2, 0), 9.0 / 16.0);
        // d=2 continues with m4 = 15 (Pascal matrix mod 2): v4 = 15/16.
        assert_eq!(sobol_sample(8, 1, 0), 15.0 / 16.0);
    }

    #[test]
    fn sobol_scramble_and_range() {
        for &i in &test_indices() {
            for dim in [0usize, 1, 17, 1023, 5000] {
                let a = sobol_sample(i, dim, 0xdead_beef);
                assert!((0.0..1.0).contains(&a));
                assert_eq!(
                    a,
                    fixed_point_to_f32(sobol_bits(i, dim % SOBOL_DIMENSIONS) ^ 0xdead_beef)
                );
            }
        }
        assert_eq!(fixed_point_to_f32(u32::MAX), ONE_MINUS_EPSILON);
    }

    /// Each of the 2^m elementary intervals of every shape 2^-a x 2^-(m-a) holds exactly one of
    /// the given 2^m points.
    fn is_02_net(points: &[[f32; 2]], m: u32) -> bool {
        let n = 1usize << m;
        for a in 0..=m {
            let (nx, ny) = (1usize << a, 1usize << (m - a));
            let mut count = vec![0u32; n];
            for p in points {
                let cx = (p[0] * nx as f32) as usize;
                let cy = (p[1] * ny as f32) as usize;
                count[cy * nx + cx] += 1;
            }
            if count.iter().any(|&c| c != 1) {
                return false;
            }
        }
        true
    }

    #[test]
    fn sample_02_is_a_02_sequence() {
        let pts: Vec<[f32; 2]> = (0..16).map(|i| sample_02(i, [0, 0])).collect();
        assert!(is_02_net(&pts, 4));
        // Every aligned block of 2^m points is a (0,m,2)-net, also when scrambled.
        for m in 0..9u32 {
            for block in 0..4u32 {
                for scramble in [[0, 0], [0x1234_5678, 0x9abc_def0]] {
                    let n = 1u32 << m;
                    let pts: Vec<[f32; 2]> = (block * n..(block + 1) * n)
                        .map(|i| sample_02(i, scramble))
                        .collect();
                    assert!(is_02_net(&pts, m), "m {m} block {block}");
                }
            }
        }
    }
}
