//! Shared test machinery: a small deterministic RNG, the regularised
//! incomplete gamma function and a chi-square goodness-of-fit test of a
//! direction sampler against its claimed density.
#![allow(dead_code)]

pub mod child;

use std::f64::consts::PI;

/// PCG32 (O'Neill), enough for reproducible tests.
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        let mut r = Rng {
            state: 0,
            inc: (seed << 1) | 1,
        };
        r.next_u32();
        r.state = r.state.wrapping_add(0x853c_49e6_748f_ea9b ^ seed);
        r.next_u32();
        r
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1) with 24 random bits.
    pub fn f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    pub fn u2(&mut self) -> [f32; 2] {
        [self.f32(), self.f32()]
    }

    /// Uniform direction on the sphere.
    pub fn sphere(&mut self) -> [f32; 3] {
        let z = 1.0 - 2.0 * self.f32();
        let phi = 2.0 * std::f32::consts::PI * self.f32();
        let r = (1.0 - z * z).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    }
}

/// Direction from elevation cosine and azimuth.
pub fn dir(z: f64, phi: f64) -> [f32; 3] {
    let r = (1.0 - z * z).max(0.0).sqrt();
    [(r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32]
}

/// Direction with polar angle `theta_deg` from +z and azimuth `phi_deg`.
pub fn dir_deg(theta_deg: f64, phi_deg: f64) -> [f32; 3] {
    let t = theta_deg.to_radians();
    dir(t.cos(), phi_deg.to_radians())
}

// ---------------------------------------------------------------------------
// Special functions.

/// ln Γ(x) for x > 0 (Lanczos, g = 7, n = 9).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection formula.
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised lower incomplete gamma P(a, x).
pub fn gamma_p(a: f64, x: f64) -> f64 {
    1.0 - gamma_q(a, x)
}

/// Regularised upper incomplete gamma Q(a, x) = Γ(a, x) / Γ(a): series for
/// x < a + 1, Lentz continued fraction otherwise.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    assert!(a > 0.0, "gamma_q needs a > 0");
    if x <= 0.0 {
        return 1.0;
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let mut ap = a;
        let mut del = 1.0 / a;
        let mut sum = del;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        1.0 - sum * ln_pre.exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        ln_pre.exp() * h
    }
}

/// p-value of a chi-square statistic with `dof` degrees of freedom.
pub fn chi2_p_value(chi2: f64, dof: usize) -> f64 {
    gamma_q(dof as f64 / 2.0, chi2 / 2.0)
}

// ---------------------------------------------------------------------------
// Chi-square test of a sampler over the sphere.

pub const PHI_BINS: usize = 15;
pub const Z_BINS: usize = 31;

fn cell_index(w: [f32; 3]) -> usize {
    let z = (w[2] as f64).clamp(-1.0, 1.0);
    let mut phi = (w[1] as f64).atan2(w[0] as f64);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    let zi = (((z + 1.0) * 0.5 * Z_BINS as f64) as usize).min(Z_BINS - 1);
    let pi = ((phi / (2.0 * PI) * PHI_BINS as f64) as usize).min(PHI_BINS - 1);
    zi * PHI_BINS + pi
}

/// Midpoint rule with n×n points over [z0,z1]×[p0,p1] (dω = dz dφ).
fn midpoint(pdf: &dyn Fn([f32; 3]) -> f64, z0: f64, z1: f64, p0: f64, p1: f64, n: usize) -> f64 {
    let dz = (z1 - z0) / n as f64;
    let dp = (p1 - p0) / n as f64;
    let mut s = 0.0;
    for i in 0..n {
        let z = z0 + (i as f64 + 0.5) * dz;
        for j in 0..n {
            let p = p0 + (j as f64 + 0.5) * dp;
            let v = pdf(dir(z, p));
            s += v;
        }
    }
    s * dz * dp
}

/// Adaptive midpoint integration: compare a rule with its 2×2-refined
/// version, subdivide where they disagree.
#[allow(clippy::too_many_arguments)]
fn adapt(
    pdf: &dyn Fn([f32; 3]) -> f64,
    z0: f64,
    z1: f64,
    p0: f64,
    p1: f64,
    coarse: f64,
    tol: f64,
    depth: u32,
    n: usize,
) -> f64 {
    let zm = 0.5 * (z0 + z1);
    let pm = 0.5 * (p0 + p1);
    let q = [
        midpoint(pdf, z0, zm, p0, pm, n),
        midpoint(pdf, z0, zm, pm, p1, n),
        midpoint(pdf, zm, z1, p0, pm, n),
        midpoint(pdf, zm, z1, pm, p1, n),
    ];
    let fine: f64 = q.iter().sum();
    let err = (fine - coarse).abs();
    if depth == 0 || err <= tol.max(1e-5 * fine.abs()) {
        return fine;
    }
    let t = tol * 0.5;
    adapt(pdf, z0, zm, p0, pm, q[0], t, depth - 1, n)
        + adapt(pdf, z0, zm, pm, p1, q[1], t, depth - 1, n)
        + adapt(pdf, zm, z1, p0, pm, q[2], t, depth - 1, n)
        + adapt(pdf, zm, z1, pm, p1, q[3], t, depth - 1, n)
}

fn cell_bounds(c: usize) -> (f64, f64, f64, f64) {
    let zi = c / PHI_BINS;
    let pi = c % PHI_BINS;
    let dz = 2.0 / Z_BINS as f64;
    let dp = 2.0 * PI / PHI_BINS as f64;
    (
        -1.0 + zi as f64 * dz,
        -1.0 + (zi + 1) as f64 * dz,
        pi as f64 * dp,
        (pi + 1) as f64 * dp,
    )
}

/// Outcome of a chi-square test.
#[derive(Debug)]
pub struct Chi2Result {
    pub chi2: f64,
    pub dof: usize,
    pub p_value: f64,
    pub failures: usize,
    pub expected_failures: f64,
}

/// Draws `n` samples from `sample` and tests their distribution over a 15×31
/// equal-area (φ, cos θ) grid against the integral of `pdf` over each cell.
/// A "no sample" category (expected `n (1 - ∫ pdf)`) accounts for failed
/// samples. Returns `Err` if any sample lands in a cell whose expected count
/// is zero even after brute-force refinement.
pub fn chi2_test(
    sample: &mut dyn FnMut([f32; 2]) -> Option<[f32; 3]>,
    pdf: &dyn Fn([f32; 3]) -> f64,
    n: usize,
    seed: u64,
) -> Result<Chi2Result, String> {
    let cells = PHI_BINS * Z_BINS;
    let mut observed = vec![0u64; cells];
    let mut failures = 0usize;
    let mut rng = Rng::new(seed);
    for _ in 0..n {
        match sample(rng.u2()) {
            Some(w) => {
                let l = (w[0] as f64).hypot(w[1] as f64).hypot(w[2] as f64);
                if !(l > 0.999 && l < 1.001) {
                    return Err(format!("sampled direction {w:?} is not unit"));
                }
                observed[cell_index(w)] += 1;
            }
            None => failures += 1,
        }
    }

    let nf = n as f64;
    let tol = 0.05 / nf;
    let mut expected = vec![0.0f64; cells];
    for (c, e) in expected.iter_mut().enumerate() {
        let (z0, z1, p0, p1) = cell_bounds(c);
        let coarse = midpoint(pdf, z0, z1, p0, p1, 8);
        let mut v = adapt(pdf, z0, z1, p0, p1, coarse, tol, 7, 8);
        if v <= 0.0 && observed[c] > 0 {
            // Refine by brute force before declaring a zero-probability cell.
            v = midpoint(pdf, z0, z1, p0, p1, 512);
        }
        if v <= 0.0 && observed[c] > 0 {
            return Err(format!(
                "{} samples in cell {c} (z {z0:.3}..{z1:.3}, phi {p0:.3}..{p1:.3}) whose \
                 integrated pdf is zero",
                observed[c]
            ));
        }
        *e = v * nf;
    }
    let total_expected: f64 = expected.iter().sum();
    let expected_failures = (nf - total_expected).max(0.0);

    // Categories: cells plus the failure category.
    let mut cats: Vec<(f64, f64)> = expected
        .iter()
        .zip(observed.iter())
        .map(|(&e, &o)| (o as f64, e))
        .collect();
    cats.push((failures as f64, expected_failures));

    // Pool categories expecting fewer than 5 samples.
    let mut pooled = (0.0f64, 0.0f64);
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for &(o, e) in &cats {
        if e < 5.0 {
            pooled.0 += o;
            pooled.1 += e;
        } else {
            kept.push((o, e));
        }
    }
    if pooled.1 >= 5.0 {
        kept.push(pooled);
    } else if pooled.1 > 0.0 || pooled.0 > 0.0 {
        // Merge the small pool into the smallest regular category.
        if let Some(k) = kept
            .iter_mut()
            .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
        {
            k.0 += pooled.0;
            k.1 += pooled.1;
        } else {
            return Err("no category with enough expected samples".into());
        }
    }
    if kept.len() < 2 {
        return Err("fewer than two categories".into());
    }
    if std::env::var("CHI2_DEBUG").is_ok() {
        let mut v: Vec<(f64, usize, f64, f64)> = (0..cells)
            .filter(|&c| expected[c] >= 5.0)
            .map(|c| {
                let o = observed[c] as f64;
                let e = expected[c];
                ((o - e) * (o - e) / e, c, o, e)
            })
            .collect();
        v.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
        for &(d, c, o, e) in v.iter().take(12) {
            let (z0, z1, p0, p1) = cell_bounds(c);
            let brute = midpoint(pdf, z0, z1, p0, p1, 400) * nf;
            eprintln!(
                "  cell {c} z {z0:.3}..{z1:.3} phi {p0:.2}..{p1:.2}: obs {o} exp {e:.1} brute {brute:.1} contrib {d:.1}"
            );
        }
    }
    let chi2: f64 = kept.iter().map(|&(o, e)| (o - e) * (o - e) / e).sum();
    let dof = kept.len() - 1;
    Ok(Chi2Result {
        chi2,
        dof,
        p_value: chi2_p_value(chi2, dof),
        failures,
        expected_failures,
    })
}

/// Runs `chi2_test` and panics with a description unless p > `alpha`.
pub fn assert_chi2(
    name: &str,
    sample: &mut dyn FnMut([f32; 2]) -> Option<[f32; 3]>,
    pdf: &dyn Fn([f32; 3]) -> f64,
    n: usize,
    seed: u64,
    alpha: f64,
) {
    match chi2_test(sample, pdf, n, seed) {
        Ok(r) => {
            eprintln!(
                "{name}: chi2 = {:.1}, dof = {}, p = {:.4}, failures = {} (expected {:.1})",
                r.chi2, r.dof, r.p_value, r.failures, r.expected_failures
            );
            assert!(
                r.p_value > alpha,
                "{name}: chi-square test rejected the sampler: {r:?} (alpha {alpha})"
            );
        }
        Err(e) => panic!("{name}: {e}"),
    }
}

/// Relative closeness of two colours.
pub fn close3(a: [f32; 3], b: [f32; 3], rel: f32, abs: f32) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= abs + rel * a[i].abs().max(b[i].abs()))
}

pub fn close(a: f32, b: f32, rel: f32, abs: f32) -> bool {
    (a - b).abs() <= abs + rel * a.abs().max(b.abs())
}
