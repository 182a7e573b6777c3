//! Tests of the Fourier BSDF: synthetic tables serialised in pbrt-v3's
//! `.bsdf` format, parsing (and rejection of bad files), reconstructed
//! values, chi-square fit of sampling, sample/eval consistency, albedo,
//! reciprocity, robustness.
#![allow(clippy::needless_range_loop)] // RGB loops read better indexed
use crate::common::*;
use caustica::bsdf::ext::common::{TransportMode, GLOSSY, REFLECTION, TRANSMISSION};
use caustica::bsdf::ext::fourier::{parse_bsdf, read_bsdf_file, FourierBsdf, FourierTable};
use std::f64::consts::PI;

const N_CHI2: usize = 1_000_000;
const LUM: [f64; 3] = [0.212671, 0.715160, 0.072169];

// ---------------------------------------------------------------------------
// Writing synthetic tables.

/// ∫ of the Catmull-Rom spline through (x, f) from x[0] to each node, with
/// the same tangent rule the sampler uses (central differences, one-sided at
/// the ends).
fn integrate_catmull_rom(x: &[f32], f: &[f32]) -> Vec<f32> {
    let n = x.len();
    let mut cdf = vec![0.0f32; n];
    let mut sum = 0.0f64;
    for i in 0..n - 1 {
        let (x0, x1) = (x[i] as f64, x[i + 1] as f64);
        let (f0, f1) = (f[i] as f64, f[i + 1] as f64);
        let w = x1 - x0;
        let d0 = if i > 0 {
            w * (f1 - f[i - 1] as f64) / (x1 - x[i - 1] as f64)
        } else {
            f1 - f0
        };
        let d1 = if i + 2 < n {
            w * (f[i + 2] as f64 - f0) / (x[i + 2] as f64 - x0)
        } else {
            f1 - f0
        };
        sum += ((d0 - d1) / 12.0 + 0.5 * (f0 + f1)) * w;
        cdf[i + 1] = sum as f32;
    }
    cdf
}

/// Serialises a table: `entry(mu_i, mu_o)` returns the coefficient series of
/// each channel (all of one length; empty for no scattering).
fn write_table(
    mu: &[f32],
    n_channels: usize,
    eta: f32,
    metadata: &str,
    entry: &dyn Fn(f32, f32) -> Vec<Vec<f32>>,
) -> Vec<u8> {
    let n = mu.len();
    let mut coeffs: Vec<f32> = Vec::new();
    let mut offset_length: Vec<i32> = Vec::new();
    let mut a0 = vec![0.0f32; n * n];
    let mut m_max = 0usize;
    for o in 0..n {
        for i in 0..n {
            let ch = entry(mu[i], mu[o]);
            assert_eq!(ch.len(), n_channels);
            let m = ch[0].len();
            assert!(ch.iter().all(|c| c.len() == m));
            m_max = m_max.max(m);
            offset_length.push(coeffs.len() as i32);
            offset_length.push(m as i32);
            if m > 0 {
                a0[o * n + i] = ch[0][0];
            }
            for c in &ch {
                coeffs.extend_from_slice(c);
            }
        }
    }
    let mut cdf = Vec::with_capacity(n * n);
    for o in 0..n {
        cdf.extend(integrate_catmull_rom(mu, &a0[o * n..(o + 1) * n]));
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"SCATFUN\x01");
    let ints = [
        1i32,
        n as i32,
        coeffs.len() as i32,
        m_max as i32,
        n_channels as i32,
        1,
        metadata.len() as i32,
        0,
        0,
    ];
    for v in ints {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&eta.to_le_bytes());
    for _ in 0..4 {
        out.extend_from_slice(&0i32.to_le_bytes());
    }
    assert_eq!(out.len(), 64);
    for v in mu.iter().chain(cdf.iter()) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in &offset_length {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in &coeffs {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(metadata.as_bytes());
    out
}

/// Symmetric nodes on [-1, 1], including 0, denser toward ±1.
fn sine_nodes(half: usize) -> Vec<f32> {
    let pos: Vec<f32> = (0..=half)
        .map(|j| (std::f64::consts::FRAC_PI_2 * j as f64 / half as f64).sin() as f32)
        .collect();
    let mut v: Vec<f32> = pos.iter().rev().map(|x| -x).collect();
    v.pop(); // -0
    v.extend(pos);
    v
}

/// Symmetric uniform nodes on [-1, 1] (2·half + 1 of them).
fn uniform_nodes(half: usize) -> Vec<f32> {
    let pos: Vec<f32> = (0..=half)
        .map(|j| (j as f64 / half as f64) as f32)
        .collect();
    let mut v: Vec<f32> = pos.iter().rev().map(|x| -x).collect();
    v.pop();
    v.extend(pos);
    v
}

const LAMBERT_RGB: [f32; 3] = [0.8, 0.5, 0.2];

/// A Lambertian reflector: Y = R |μi| / π for μi μo < 0 (reflection), order 0
/// only, exactly representable by the splines away from the horizon.
fn lambert_table(n_channels: usize) -> (Vec<f32>, Vec<u8>) {
    let mu = sine_nodes(12);
    let y = (0..3).map(|c| LUM[c] * LAMBERT_RGB[c] as f64).sum::<f64>() as f32;
    let refl = if n_channels == 1 {
        vec![y]
    } else {
        vec![y, LAMBERT_RGB[0], LAMBERT_RGB[2]]
    };
    let bytes = write_table(&mu, n_channels, 1.5, "synthetic lambertian\0", &|mi, mo| {
        if mo == 0.0 || mi * mo > 0.0 {
            vec![vec![]; n_channels]
        } else {
            refl.iter()
                .map(|r| vec![r * mi.abs() / std::f32::consts::PI])
                .collect()
        }
    });
    (mu, bytes)
}

/// Azimuthal profile: 1 + Σ c_k cos kφ, a mix of a uniform and a wrapped
/// normal centred at φ = π (mirror direction); positive everywhere.
fn glossy_ck(m: usize) -> Vec<f32> {
    let s = 0.5f64;
    (0..m)
        .map(|k| {
            if k == 0 {
                1.0
            } else {
                let sign = if k % 2 == 1 { -1.0 } else { 1.0 };
                (2.0 * 0.8 * sign * (-((k * k) as f64) * s * s / 2.0).exp()) as f32
            }
        })
        .collect()
}

fn glossy_a(mi: f32, mo: f32) -> f32 {
    let d = (mi + mo) as f64;
    (0.01 + 0.1 * (-d * d / 0.1).exp()) as f32
}

/// A smooth glossy table over the whole sphere (reflection ridge at
/// μi = -μo plus a weak diffuse floor in both hemispheres), with
/// `a_k = |μi| A(μi, μo) c_k`, reciprocal at the nodes.
fn glossy_table(n_channels: usize, eta: f32) -> (Vec<f32>, Vec<u8>) {
    let mu = uniform_nodes(15);
    let ck = glossy_ck(8);
    let bytes = write_table(&mu, n_channels, eta, "", &|mi, mo| {
        let base = mi.abs() * glossy_a(mi, mo);
        let y: Vec<f32> = ck.iter().map(|c| c * base).collect();
        if n_channels == 1 {
            vec![y]
        } else {
            vec![
                y.clone(),
                y.iter().map(|v| 0.9 * v).collect(),
                y.iter().map(|v| 0.4 * v).collect(),
            ]
        }
    });
    (mu, bytes)
}

fn parse(bytes: &[u8]) -> FourierTable {
    parse_bsdf(bytes).expect("synthetic table parses")
}

// ---------------------------------------------------------------------------
// Parsing.

#[test]
fn parses_synthetic_tables() {
    for ch in [1, 3] {
        let (mu, bytes) = lambert_table(ch);
        let t = parse(&bytes);
        assert_eq!(t.n_channels(), ch);
        assert_eq!(t.mu(), &mu[..]);
        assert_eq!(t.m_max(), 1);
        assert_eq!(t.eta(), 1.5);
        assert_eq!(t.metadata(), "synthetic lambertian");
        // Entry (μi node 3, μo node 20): reflection.
        let c = t.coefficients(3, 20, 0);
        assert_eq!(c.len(), 1);
        assert!((c[0] as f64 - 0.0).abs() > 0.0);
        assert!(t.coefficients(20, 20, 0).is_empty());
        assert!(t.coefficients(99, 0, 0).is_empty());
        assert!(t.coefficients(0, 0, 7).is_empty());
    }
    let (_, bytes) = glossy_table(3, 1.33);
    let t = parse(&bytes);
    assert_eq!(t.m_max(), 8);
    assert_eq!(t.metadata(), "");
    assert_eq!(t.coefficients(2, 5, 1).len(), 8);
}

#[test]
fn reads_file_from_disk() {
    let (_, bytes) = glossy_table(1, 1.5);
    let path = std::env::temp_dir().join(format!("bxdfs-test-{}.bsdf", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    let t = read_bsdf_file(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(t, parse(&bytes));
    let missing = read_bsdf_file(std::path::Path::new("/nonexistent/dir/x.bsdf"));
    assert!(missing.is_err());
}

fn set_i32(bytes: &mut [u8], pos: usize, v: i32) {
    bytes[pos..pos + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn rejects_bad_files() {
    let (mu, good) = glossy_table(3, 1.5);
    let n = mu.len();
    // Every truncation fails cleanly.
    let cut_off = 64 + 4 * (n + n * n + 2 * n * n);
    for len in (0..good.len())
        .step_by(7)
        .chain([63, 64, cut_off, good.len() - 1])
    {
        assert!(
            parse_bsdf(&good[..len]).is_err(),
            "prefix of {len} bytes accepted"
        );
    }
    let expect_err = |mutate: &dyn Fn(&mut Vec<u8>), what: &str| {
        let mut b = good.clone();
        mutate(&mut b);
        let r = parse_bsdf(&b);
        assert!(r.is_err(), "{what} accepted");
        eprintln!("{what}: {}", r.unwrap_err());
    };
    expect_err(&|b| b[0] = b'X', "bad magic");
    expect_err(&|b| b[7] = 2, "bad version");
    expect_err(&|b| set_i32(b, 8, 0), "flags 0");
    expect_err(&|b| set_i32(b, 12, 1), "nMu 1");
    expect_err(&|b| set_i32(b, 12, -4), "negative nMu");
    expect_err(&|b| set_i32(b, 12, 1 << 30), "huge nMu");
    expect_err(&|b| set_i32(b, 16, 5), "nCoeffs too small");
    expect_err(&|b| set_i32(b, 20, 3), "mMax below entry length");
    expect_err(&|b| set_i32(b, 24, 2), "2 channels");
    expect_err(&|b| set_i32(b, 28, 2), "2 bases");
    expect_err(
        &|b| b[44..48].copy_from_slice(&f32::NAN.to_le_bytes()),
        "NaN eta",
    );
    expect_err(
        &|b| b[44..48].copy_from_slice(&(-1.0f32).to_le_bytes()),
        "negative eta",
    );
    // mu not increasing: swap two nodes.
    expect_err(
        &|b| {
            let p = 64 + 4 * 3;
            let q = 64 + 4 * 4;
            let tmp: Vec<u8> = b[p..p + 4].to_vec();
            b.copy_within(q..q + 4, p);
            b[q..q + 4].copy_from_slice(&tmp);
        },
        "unsorted mu",
    );
    let ol = 64 + 4 * (n + n * n);
    expect_err(&|b| set_i32(b, ol, 1 << 29), "offset past coefficients");
    expect_err(&|b| set_i32(b, ol + 4, -1), "negative length");
    expect_err(&|b| set_i32(b, ol + 4, 9), "length above mMax");
    expect_err(
        &|b| {
            let p = cut_off + 8;
            b[p..p + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        },
        "infinite coefficient",
    );
    // Declared metadata longer than the file: tolerated (metadata is optional).
    let mut b = good.clone();
    set_i32(&mut b, 32, 1000);
    assert!(parse_bsdf(&b).is_ok());
}

#[test]
fn corrupted_files_never_panic() {
    let (_, good) = glossy_table(3, 1.5);
    let mut rng = Rng::new(41);
    let mut accepted = 0;
    for _ in 0..3_000 {
        let mut b = good.clone();
        for _ in 0..1 + rng.next_u32() % 4 {
            let pos = (rng.next_u32() as usize) % b.len();
            b[pos] = rng.next_u32() as u8;
        }
        if rng.next_u32().is_multiple_of(4) {
            let len = (rng.next_u32() as usize) % b.len();
            b.truncate(len);
        }
        if let Ok(t) = parse_bsdf(&b) {
            accepted += 1;
            let bsdf = FourierBsdf::new(&t);
            for _ in 0..20 {
                let wo = rng.sphere();
                let wi = rng.sphere();
                assert!(bsdf.f(wo, wi).iter().all(|x| x.is_finite()));
                assert!(bsdf.pdf(wo, wi).is_finite());
                if let Some(s) = bsdf.sample(wo, rng.u2()) {
                    assert!(s.pdf.is_finite() && s.f.iter().all(|x| x.is_finite()));
                }
            }
        }
    }
    assert!(accepted > 100, "{accepted}");
}

// ---------------------------------------------------------------------------
// Values.

#[test]
fn lambertian_table_reconstructs_r_over_pi() {
    for ch in [1usize, 3] {
        let (mu, bytes) = lambert_table(ch);
        let t = parse(&bytes);
        let bsdf = FourierBsdf::new(&t);
        // Away from the horizon the splines reproduce |μ| exactly.
        let min_mu = mu[14];
        let mut rng = Rng::new(43);
        let mut tested = 0;
        while tested < 20_000 {
            let wo = rng.sphere();
            let wi = rng.sphere();
            if wo[2].abs() < min_mu || wi[2].abs() < min_mu {
                continue;
            }
            tested += 1;
            let f = bsdf.f(wo, wi);
            if wo[2] * wi[2] > 0.0 {
                let want: [f32; 3] = if ch == 1 {
                    let y = (0..3).map(|c| LUM[c] * LAMBERT_RGB[c] as f64).sum::<f64>();
                    [(y / PI) as f32; 3]
                } else {
                    LAMBERT_RGB.map(|r| r / std::f32::consts::PI)
                };
                assert!(
                    close3(f, want, 2e-4, 1e-7),
                    "{wo:?} {wi:?}: {f:?} vs {want:?}"
                );
            } else {
                assert_eq!(f, [0.0; 3], "transmission of an opaque table");
            }
        }
    }
}

#[test]
fn radiance_scaling_of_transmission() {
    let (_, bytes) = glossy_table(1, 1.5);
    let t = parse(&bytes);
    let rad = FourierBsdf::new(&t);
    let imp = FourierBsdf {
        mode: TransportMode::Importance,
        ..rad
    };
    assert_eq!(rad.eta, 1.5);
    let wo = dir_deg(30.0, 0.0);
    // wi below: μi = -wi.z > 0 → radiance scaled by 1/eta².
    let wi = dir_deg(140.0, 200.0);
    let (a, b) = (rad.f(wo, wi)[0], imp.f(wo, wi)[0]);
    assert!(b > 0.0 && close(a, b / 2.25, 1e-5, 0.0), "{a} {b}");
    // wo below, wi above: μi < 0 → scaled by eta².
    let (a, b) = (rad.f(wi, wo)[0], imp.f(wi, wo)[0]);
    assert!(b > 0.0 && close(a, b * 2.25, 1e-5, 0.0), "{a} {b}");
    // Reflection is not scaled.
    let wr = dir_deg(40.0, 170.0);
    assert_eq!(rad.f(wo, wr), imp.f(wo, wr));
    // pdf does not depend on the mode.
    assert_eq!(rad.pdf(wo, wi), imp.pdf(wo, wi));
}

#[test]
fn three_channel_green_from_luminance() {
    let (_, b1) = glossy_table(1, 1.0);
    let (_, b3) = glossy_table(3, 1.0);
    let (t1, t3) = (parse(&b1), parse(&b3));
    let (m, c) = (FourierBsdf::new(&t1), FourierBsdf::new(&t3));
    let mut rng = Rng::new(47);
    for _ in 0..5_000 {
        let wo = rng.sphere();
        let wi = rng.sphere();
        let y = m.f(wo, wi)[0];
        let rgb = c.f(wo, wi);
        assert!(rgb.iter().all(|v| *v >= 0.0));
        if y == 0.0 {
            // Negative (clamped) luminance: pbrt-v3 still derives green from
            // the clamped Y and the raw red/blue series; nothing to compare.
            continue;
        }
        let g = (y as f64 - LUM[0] * 0.9 * y as f64 - LUM[2] * 0.4 * y as f64) / LUM[1];
        assert!(
            close3(rgb, [0.9 * y, g as f32, 0.4 * y], 1e-4, 1e-9),
            "{rgb:?} {y}"
        );
        let lum: f64 = (0..3).map(|k| LUM[k] * rgb[k] as f64).sum();
        assert!((lum - y as f64).abs() <= 1e-4 * y as f64 + 1e-9);
    }
}

// ---------------------------------------------------------------------------
// Sampling.

fn chi2_cases() -> Vec<(&'static str, FourierTable, Vec<[f32; 3]>)> {
    let wos = vec![
        dir_deg(5.0, 0.0),
        dir_deg(40.0, 70.0),
        dir_deg(75.0, 200.0),
        dir_deg(120.0, 300.0),
    ];
    vec![
        ("glossy-1ch", parse(&glossy_table(1, 1.5).1), wos.clone()),
        ("glossy-3ch", parse(&glossy_table(3, 1.2).1), wos),
    ]
}

#[test]
fn chi2_sampling_matches_pdf() {
    let cases = chi2_cases();
    let n_tests: usize = cases.iter().map(|c| c.2.len()).sum();
    let alpha = 0.01 / n_tests as f64;
    for (ci, (name, table, wos)) in cases.iter().enumerate() {
        let bsdf = FourierBsdf::new(table);
        for (k, &wo) in wos.iter().enumerate() {
            assert_chi2(
                &format!("{name} wo#{k} {wo:?}"),
                &mut |u| bsdf.sample(wo, u).map(|s| s.wi),
                &|wi| bsdf.pdf(wo, wi) as f64,
                N_CHI2,
                3000 + 13 * ci as u64 + k as u64,
                alpha,
            );
        }
    }
}

#[test]
fn sample_value_and_pdf_match_evaluation() {
    let tables = [
        parse(&glossy_table(1, 1.5).1),
        parse(&glossy_table(3, 1.2).1),
        parse(&lambert_table(3).1),
    ];
    let mut rng = Rng::new(53);
    for t in &tables {
        let bsdf = FourierBsdf::new(t);
        let mut got = 0;
        for _ in 0..20_000 {
            let wo = rng.sphere();
            let Some(s) = bsdf.sample(wo, rng.u2()) else {
                continue;
            };
            got += 1;
            assert!(s.pdf > 0.0);
            let f = bsdf.f(wo, s.wi);
            assert!(close3(s.f, f, 1e-6, 0.0));
            assert!(close(s.pdf, bsdf.pdf(wo, s.wi), 1e-6, 0.0));
            let expected = if wo[2] * s.wi[2] > 0.0 {
                REFLECTION | GLOSSY
            } else {
                TRANSMISSION | GLOSSY
            };
            assert_eq!(s.flags, expected);
        }
        assert!(got > 15_000, "{got}");
    }
}

fn albedo(bsdf: &FourierBsdf, wo: [f32; 3], n: usize, rng: &mut Rng) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    for _ in 0..n {
        if let Some(s) = bsdf.sample(wo, rng.u2()) {
            for c in 0..3 {
                sum[c] += s.f[c] as f64 * s.wi[2].abs() as f64 / s.pdf as f64;
            }
        }
    }
    sum.map(|s| s / n as f64)
}

#[test]
fn albedo_bounds() {
    let mut rng = Rng::new(59);
    // Lambertian table: albedo ≈ R (splines are exact away from the horizon).
    let t = parse(&lambert_table(3).1);
    let bsdf = FourierBsdf::new(&t);
    for theta in [0.0, 30.0, 60.0] {
        let a = albedo(&bsdf, dir_deg(theta, 10.0), 200_000, &mut rng);
        for c in 0..3 {
            assert!(
                (a[c] - LAMBERT_RGB[c] as f64).abs() < 0.01,
                "theta {theta}: {a:?}"
            );
        }
    }
    // Glossy table (eta = 1, no radiance scaling): albedo below one, and the
    // importance-sampled estimate agrees with a uniform-sampling estimate.
    let t = parse(&glossy_table(3, 1.0).1);
    let bsdf = FourierBsdf::new(&t);
    for theta in [10.0, 50.0, 85.0, 130.0] {
        let wo = dir_deg(theta, 33.0);
        let a = albedo(&bsdf, wo, 200_000, &mut rng);
        let n = 400_000;
        let mut u = [0.0f64; 3];
        for _ in 0..n {
            let wi = rng.sphere();
            let f = bsdf.f(wo, wi);
            for c in 0..3 {
                u[c] += f[c] as f64 * wi[2].abs() as f64 * 4.0 * PI / n as f64;
            }
        }
        eprintln!("theta {theta}: sampled {a:?} uniform {u:?}");
        for c in 0..3 {
            assert!(a[c] <= 1.0 && a[c] > 0.0);
            assert!((a[c] - u[c]).abs() < 0.02 * u[c] + 1e-3, "{a:?} vs {u:?}");
        }
    }
}

#[test]
fn reciprocity() {
    // Lambertian table: exactly reciprocal away from the horizon.
    let (mu, bytes) = lambert_table(3);
    let t = parse(&bytes);
    let bsdf = FourierBsdf::new(&t);
    let mut rng = Rng::new(61);
    let mut n = 0;
    while n < 20_000 {
        let wo = rng.sphere();
        let wi = rng.sphere();
        if wo[2].abs() < mu[14] || wi[2].abs() < mu[14] {
            continue;
        }
        n += 1;
        let (a, b) = (bsdf.f(wo, wi), bsdf.f(wi, wo));
        assert!(close3(a, b, 2e-4, 1e-7), "{a:?} vs {b:?}");
    }
    // Glossy table (eta = 1): reciprocal at the nodes of the μ grid, for any
    // azimuth, in both hemispheres.
    let (mu, bytes) = glossy_table(3, 1.0);
    let t = parse(&bytes);
    let bsdf = FourierBsdf::new(&t);
    let mk = |z: f32, phi: f32| {
        let r = (1.0 - z * z).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    };
    for i in 1..mu.len() - 1 {
        for o in 1..mu.len() - 1 {
            if mu[i] == 0.0 || mu[o] == 0.0 {
                continue;
            }
            let wo = mk(mu[o], 6.0 * rng.f32());
            let wi = mk(-mu[i], 6.0 * rng.f32());
            let (a, b) = (bsdf.f(wo, wi), bsdf.f(wi, wo));
            assert!(close3(a, b, 1e-4, 1e-8), "nodes {i} {o}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn degenerate_inputs() {
    let t = parse(&glossy_table(3, 1.5).1);
    let bsdf = FourierBsdf::new(&t);
    let good = dir_deg(30.0, 10.0);
    for b in [
        [f32::NAN, 0.0, 1.0],
        [0.0, 0.0, f32::INFINITY],
        [0.0, 0.0, 2.0],
        [0.0, 0.0, 0.0],
    ] {
        assert!(bsdf.f(b, good).iter().all(|x| x.is_finite()));
        assert!(bsdf.f(good, b).iter().all(|x| x.is_finite()));
        assert!(bsdf.pdf(b, good).is_finite());
        assert!(bsdf.pdf(good, b).is_finite());
        if let Some(s) = bsdf.sample(b, [0.4, 0.6]) {
            assert!(s.pdf.is_finite() && s.f.iter().all(|x| x.is_finite()));
        }
    }
    assert_eq!(bsdf.f([f32::NAN, 0.0, 1.0], good), [0.0; 3]);
    assert!(bsdf.sample([0.0, 0.0, 2.0], [0.4, 0.6]).is_none());
    // Normal incidence and grazing directions sample fine.
    for wo in [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]] {
        for u in [[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [f32::NAN, 0.3]] {
            if let Some(s) = bsdf.sample(wo, u) {
                assert!(s.pdf > 0.0 && s.pdf.is_finite());
                assert!(close3(s.f, bsdf.f(wo, s.wi), 1e-6, 0.0));
            }
        }
    }
}
