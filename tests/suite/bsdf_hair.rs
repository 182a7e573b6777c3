//! Tests of the hair BSDF: chi-square fit of sampling, sample/eval
//! consistency, white furnace (energy conservation for σa = 0), albedo
//! bound, absorption helpers, robustness.
#![allow(clippy::needless_range_loop)] // RGB loops read better indexed
use crate::common::*;
use caustica::bsdf::ext::common::{GLOSSY, REFLECTION, TRANSMISSION};
use caustica::bsdf::ext::hair::{sigma_a_from_concentration, sigma_a_from_reflectance, HairBsdf};

const N_CHI2: usize = 1_000_000;

struct Set {
    name: &'static str,
    h: f32,
    eta: f32,
    sigma_a: [f32; 3],
    beta_m: f32,
    beta_n: f32,
    alpha: f32,
}

impl Set {
    fn bsdf(&self) -> HairBsdf {
        HairBsdf::new(
            self.h,
            self.eta,
            self.sigma_a,
            self.beta_m,
            self.beta_n,
            self.alpha,
        )
    }
}

fn chi2_sets() -> Vec<Set> {
    vec![
        Set {
            name: "brown-default",
            h: 0.0,
            eta: 1.55,
            sigma_a: sigma_a_from_concentration(1.3, 0.0),
            beta_m: 0.3,
            beta_n: 0.3,
            alpha: 2.0,
        },
        Set {
            name: "clear-offset",
            h: 0.7,
            eta: 1.55,
            sigma_a: [0.0; 3],
            beta_m: 0.2,
            beta_n: 0.5,
            alpha: 2.0,
        },
        Set {
            name: "tinted-tilted",
            h: -0.4,
            eta: 1.4,
            sigma_a: [0.2, 0.5, 1.0],
            beta_m: 0.5,
            beta_n: 0.2,
            alpha: 5.0,
        },
        Set {
            name: "grazing-smooth",
            h: 0.95,
            eta: 1.6,
            sigma_a: sigma_a_from_reflectance([0.8, 0.6, 0.3], 0.8),
            beta_m: 0.15,
            beta_n: 0.8,
            alpha: 3.0,
        },
        Set {
            name: "fine-fibre",
            h: -0.2,
            eta: 1.55,
            sigma_a: sigma_a_from_concentration(0.3, 0.2),
            beta_m: 0.08,
            beta_n: 0.15,
            alpha: 2.0,
        },
    ]
}

/// Outgoing directions in the hair frame (x along the fibre).
fn wos() -> Vec<[f32; 3]> {
    let mk = |sin_t: f32, phi: f32| {
        let c = (1.0 - sin_t * sin_t).sqrt();
        [sin_t, c * phi.cos(), c * phi.sin()]
    };
    vec![mk(0.0, 0.3), mk(0.45, 1.9), mk(-0.85, -2.4)]
}

fn run_chi2_set(index: usize) {
    let sets = chi2_sets();
    let set = &sets[index];
    let n_tests = sets.len() * wos().len();
    let alpha = 0.01 / n_tests as f64;
    let bsdf = set.bsdf();
    for (k, wo) in wos().into_iter().enumerate() {
        let label = format!("{} wo#{k} {wo:?}", set.name);
        assert_chi2(
            &label,
            &mut |u| bsdf.sample(wo, u).map(|s| s.wi),
            &|wi| bsdf.pdf(wo, wi) as f64,
            N_CHI2,
            2000 + 31 * index as u64 + k as u64,
            alpha,
        );
    }
}

#[test]
fn chi2_brown_default() {
    run_chi2_set(0);
}
#[test]
fn chi2_clear_offset() {
    run_chi2_set(1);
}
#[test]
fn chi2_tinted_tilted() {
    run_chi2_set(2);
}
#[test]
fn chi2_grazing_smooth() {
    run_chi2_set(3);
}
#[test]
fn chi2_fine_fibre() {
    run_chi2_set(4);
}

#[test]
fn sample_value_and_pdf_match_evaluation() {
    let mut rng = Rng::new(5);
    for _ in 0..40 {
        let bsdf = HairBsdf::new(
            -1.0 + 2.0 * rng.f32(),
            1.3 + 0.5 * rng.f32(),
            [3.0 * rng.f32(), 3.0 * rng.f32(), 3.0 * rng.f32()],
            0.05 + 0.95 * rng.f32(),
            0.05 + 0.95 * rng.f32(),
            10.0 * rng.f32(),
        );
        for _ in 0..2_000 {
            let wo = rng.sphere();
            let Some(s) = bsdf.sample(wo, rng.u2()) else {
                continue;
            };
            assert!(s.pdf > 0.0 && s.pdf.is_finite());
            assert_eq!(s.flags, REFLECTION | TRANSMISSION | GLOSSY);
            let f = bsdf.f(wo, s.wi);
            let pdf = bsdf.pdf(wo, s.wi);
            assert!(close3(s.f, f, 1e-5, 0.0), "{s:?} vs {f:?}");
            assert!(close(s.pdf, pdf, 1e-5, 0.0), "{s:?} vs {pdf}");
            assert!(s.f.iter().all(|x| x.is_finite() && *x >= 0.0));
        }
    }
}

#[test]
fn white_furnace_importance_sampled() {
    // For σa = 0 the attenuations sum to one and the sampling pdf is exactly
    // proportional to f |cos θ|, so every sample weight equals one.
    let mut rng = Rng::new(17);
    for _ in 0..30 {
        let bsdf = HairBsdf::new(
            -1.0 + 2.0 * rng.f32(),
            1.55,
            [0.0; 3],
            0.1 + 0.9 * rng.f32(),
            0.1 + 0.9 * rng.f32(),
            2.0,
        );
        let wo = rng.sphere();
        let mut sum = 0.0f64;
        let n = 20_000;
        for _ in 0..n {
            let s = bsdf
                .sample(wo, rng.u2())
                .expect("hair sampling never fails");
            let w = s.f[1] as f64 * s.wi[2].abs() as f64 / s.pdf as f64;
            assert!(
                (w - 1.0).abs() < 2e-3,
                "sample weight {w} ({s:?}, wo {wo:?})"
            );
            sum += w;
        }
        let mean = sum / n as f64;
        assert!((mean - 1.0).abs() < 1e-3, "{mean}");
    }
}

#[test]
fn white_furnace_uniform_sampled() {
    // Independent of the sampling code: ∫ f |cos θ| dω over uniformly
    // distributed directions reaches 1 for σa = 0.
    let mut rng = Rng::new(23);
    for (h, bm, bn) in [
        (0.0f32, 0.3f32, 0.3f32),
        (0.8, 0.5, 0.2),
        (-0.6, 0.25, 0.9),
        (0.3, 1.0, 1.0),
    ] {
        let bsdf = HairBsdf::new(h, 1.55, [0.0; 3], bm, bn, 2.0);
        for wo in wos() {
            let n = 1_000_000;
            let mut sum = 0.0f64;
            let mut sum2 = 0.0f64;
            for _ in 0..n {
                let wi = rng.sphere();
                let v = bsdf.f(wo, wi)[0] as f64 * wi[2].abs() as f64 * 4.0 * std::f64::consts::PI;
                sum += v;
                sum2 += v * v;
            }
            let mean = sum / n as f64;
            let err = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            eprintln!("h {h} bm {bm} bn {bn} wo {wo:?}: {mean} ± {err}");
            assert!(
                (mean - 1.0).abs() < 4.0 * err + 2e-3,
                "white furnace: {mean} ± {err}"
            );
        }
    }
}

#[test]
fn absorbing_hair_albedo_below_one() {
    let mut rng = Rng::new(29);
    for set in chi2_sets() {
        let bsdf = set.bsdf();
        for wo in wos() {
            let n = 100_000;
            let mut sum = [0.0f64; 3];
            for _ in 0..n {
                if let Some(s) = bsdf.sample(wo, rng.u2()) {
                    for c in 0..3 {
                        sum[c] += s.f[c] as f64 * s.wi[2].abs() as f64 / s.pdf as f64;
                    }
                }
            }
            for c in 0..3 {
                let a = sum[c] / n as f64;
                assert!(a <= 1.0 + 1e-3, "{}: albedo {a}", set.name);
                if set.sigma_a[c] == 0.0 {
                    assert!((a - 1.0).abs() < 1e-3, "{}: {a}", set.name);
                }
            }
        }
    }
}

#[test]
fn absorption_helpers() {
    let s = sigma_a_from_concentration(1.3, 0.0);
    let want = [0.419 * 1.3, 0.697 * 1.3, 1.37 * 1.3];
    assert!(close3(s, want, 1e-6, 0.0), "{s:?}");
    let s = sigma_a_from_concentration(0.5, 2.0);
    assert!(close3(
        s,
        [
            0.5 * 0.419 + 2.0 * 0.187,
            0.5 * 0.697 + 0.8,
            0.5 * 1.37 + 2.1
        ],
        1e-6,
        0.0
    ));
    assert_eq!(sigma_a_from_concentration(f32::NAN, -1.0), [0.0; 3]);

    // White hair has no absorption; darker colours absorb more.
    assert_eq!(sigma_a_from_reflectance([1.0; 3], 0.3), [0.0; 3]);
    let a = sigma_a_from_reflectance([0.9, 0.5, 0.1], 0.3);
    assert!(a[0] < a[1] && a[1] < a[2], "{a:?}");
    // Chiang et al.'s formula at beta_n = 0.3.
    let b: f32 = 0.3;
    let d = 5.969 - 0.215 * b + 2.532 * b * b - 10.73 * b.powi(3)
        + 5.574 * b.powi(4)
        + 0.245 * b.powi(5);
    let want = (0.5f32.ln() / d).powi(2);
    assert!(close(a[1], want, 1e-5, 0.0), "{} vs {want}", a[1]);
    let black = sigma_a_from_reflectance([0.0, f32::NAN, -1.0], 0.3);
    assert!(black.iter().all(|x| x.is_finite() && *x > 0.0), "{black:?}");

    // The reflectance inversion roughly reproduces the colour: the hair's
    // multiple-scattering albedo is not the colour, but a darker target must
    // give a darker single-scattering albedo.
    let mut rng = Rng::new(31);
    let mut albedo = |c: f32| {
        let sa = sigma_a_from_reflectance([c; 3], 0.3);
        let mut sum = 0.0f64;
        let n = 50_000;
        for _ in 0..n {
            let h = -1.0 + 2.0 * rng.f32();
            let bsdf = HairBsdf::new(h, 1.55, sa, 0.3, 0.3, 2.0);
            let wo = rng.sphere();
            if let Some(s) = bsdf.sample(wo, rng.u2()) {
                sum += s.f[0] as f64 * s.wi[2].abs() as f64 / s.pdf as f64;
            }
        }
        sum / n as f64
    };
    let a1 = albedo(0.9);
    let a2 = albedo(0.4);
    let a3 = albedo(0.1);
    assert!(a1 > a2 && a2 > a3, "{a1} {a2} {a3}");
}

#[test]
fn degenerate_inputs() {
    let bsdf = HairBsdf::new(0.2, 1.55, [0.5; 3], 0.3, 0.3, 2.0);
    let good = [0.3, 0.5, (1.0f32 - 0.09 - 0.25).sqrt()];
    for b in [
        [f32::NAN, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, f32::INFINITY, 0.0],
    ] {
        assert_eq!(bsdf.f(b, good), [0.0; 3]);
        assert_eq!(bsdf.pdf(b, good), 0.0);
        assert!(bsdf.sample(b, [0.5, 0.5]).is_none());
        assert!(bsdf.f(good, b).iter().all(|x| x.is_finite()));
        assert!(bsdf.pdf(good, b).is_finite());
    }
    for u in [[f32::NAN, f32::NAN], [1.0, 1.0], [0.0, 0.0], [-5.0, 7.0]] {
        let s = bsdf.sample(good, u).expect("valid wo always samples");
        assert!(s.pdf.is_finite() && s.f.iter().all(|x| x.is_finite()));
    }
    // Absurd parameters are sanitised.
    let mut rng = Rng::new(37);
    for params in [
        (
            f32::NAN,
            f32::NAN,
            [f32::NAN; 3],
            f32::NAN,
            f32::NAN,
            f32::NAN,
        ),
        (5.0, 0.2, [f32::INFINITY, -1.0, 1e38], 0.0, 0.0, 1e9),
        (-1.0, 1.0, [0.0; 3], 1.0, 1.0, -90.0),
        (1.0, 1e9, [1e-30; 3], 1e-9, 2.0, 45.0),
    ] {
        let b = HairBsdf::new(params.0, params.1, params.2, params.3, params.4, params.5);
        for _ in 0..5_000 {
            let wo = rng.sphere();
            let wi = rng.sphere();
            assert!(b.f(wo, wi).iter().all(|x| x.is_finite() && *x >= 0.0));
            assert!(b.pdf(wo, wi).is_finite());
            if let Some(s) = b.sample(wo, rng.u2()) {
                assert!(s.pdf.is_finite() && s.f.iter().all(|x| x.is_finite()));
            }
        }
    }
}
