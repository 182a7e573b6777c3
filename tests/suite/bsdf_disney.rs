//! Tests of the Disney BSDF: chi-square fit of sampling, sample/eval
//! consistency, albedo bounds, reciprocity, robustness, reference values.
#![allow(clippy::needless_range_loop)] // RGB loops read better indexed
use crate::common::*;
use caustica::bsdf::ext::common::{DIFFUSE, GLOSSY, REFLECTION, TRANSMISSION};
use caustica::bsdf::ext::disney::{DisneyBsdf, DisneyParams};

const N_CHI2: usize = 1_000_000;

fn p(f: impl FnOnce(&mut DisneyParams)) -> DisneyParams {
    let mut d = DisneyParams::default();
    f(&mut d);
    d
}

/// (name, parameters, test wo from below too)
fn chi2_sets() -> Vec<(&'static str, DisneyParams, bool)> {
    vec![
        ("default", DisneyParams::default(), false),
        (
            "rough-plastic-sheen",
            p(|d| {
                d.color = [0.8, 0.3, 0.2];
                d.roughness = 0.8;
                d.sheen = 1.0;
                d.sheen_tint = 0.3;
                d.specular_tint = 0.5;
            }),
            false,
        ),
        (
            "aniso-metal",
            p(|d| {
                d.color = [0.9, 0.6, 0.3];
                d.metallic = 1.0;
                d.roughness = 0.4;
                d.anisotropic = 0.8;
            }),
            true,
        ),
        (
            "clearcoat",
            p(|d| {
                d.color = [0.2, 0.4, 0.7];
                d.roughness = 0.35;
                d.clearcoat = 1.0;
                d.clearcoat_gloss = 0.3;
            }),
            false,
        ),
        (
            "rough-glass",
            p(|d| {
                d.color = [1.0, 1.0, 1.0];
                d.spec_trans = 1.0;
                d.roughness = 0.35;
                d.eta = 1.5;
            }),
            true,
        ),
        (
            "thin-everything",
            p(|d| {
                d.color = [0.7, 0.5, 0.3];
                d.thin = true;
                d.roughness = 0.5;
                d.spec_trans = 0.4;
                d.flatness = 0.6;
                d.diff_trans = 1.2;
                d.sheen = 0.5;
                d.clearcoat = 0.5;
                d.clearcoat_gloss = 0.2;
                d.metallic = 0.2;
                d.anisotropic = 0.5;
            }),
            true,
        ),
    ]
}

fn wos(below: bool) -> Vec<[f32; 3]> {
    let mut v = vec![
        dir_deg(8.0, 20.0),
        dir_deg(47.0, 110.0),
        dir_deg(78.0, 250.0),
    ];
    if below {
        v.push(dir_deg(180.0 - 35.0, 300.0));
    }
    v
}

fn n_chi2_tests() -> usize {
    chi2_sets().iter().map(|s| wos(s.2).len()).sum()
}

fn run_chi2_set(index: usize) {
    let sets = chi2_sets();
    let (name, params, below) = &sets[index];
    let alpha = 0.01 / n_chi2_tests() as f64;
    let bsdf = DisneyBsdf::new(params);
    for (k, wo) in wos(*below).into_iter().enumerate() {
        let label = format!("{name} wo#{k} {wo:?}");
        assert_chi2(
            &label,
            &mut |u| bsdf.sample(wo, u).map(|s| s.wi),
            &|wi| bsdf.pdf(wo, wi) as f64,
            N_CHI2,
            1000 + 17 * index as u64 + k as u64,
            alpha,
        );
    }
}

#[test]
fn chi2_default() {
    run_chi2_set(0);
}
#[test]
fn chi2_rough_plastic_sheen() {
    run_chi2_set(1);
}
#[test]
fn chi2_aniso_metal() {
    run_chi2_set(2);
}
#[test]
fn chi2_clearcoat() {
    run_chi2_set(3);
}
#[test]
fn chi2_rough_glass() {
    run_chi2_set(4);
}
#[test]
fn chi2_thin_everything() {
    run_chi2_set(5);
}

fn all_sets() -> Vec<DisneyParams> {
    let mut v: Vec<DisneyParams> = chi2_sets().into_iter().map(|s| s.1).collect();
    v.push(p(|d| {
        d.roughness = 0.0; // alpha clamps to 0.001
        d.clearcoat = 1.0; // default gloss 1: alpha 0.001
    }));
    v.push(p(|d| {
        d.thin = true;
        d.spec_trans = 1.0;
        d.roughness = 0.05;
    }));
    v.push(p(|d| {
        d.metallic = 0.5;
        d.spec_trans = 0.5;
        d.eta = 1.0; // degenerate refraction
    }));
    v
}

#[test]
fn sample_value_and_pdf_match_evaluation() {
    let mut rng = Rng::new(7);
    for params in all_sets() {
        let bsdf = DisneyBsdf::new(&params);
        for _ in 0..20_000 {
            let wo = rng.sphere();
            let Some(s) = bsdf.sample(wo, rng.u2()) else {
                continue;
            };
            assert!(s.pdf > 0.0 && s.pdf.is_finite());
            assert!(s.f.iter().all(|x| x.is_finite() && *x >= 0.0), "{s:?}");
            let f = bsdf.f(wo, s.wi);
            let pdf = bsdf.pdf(wo, s.wi);
            assert!(close3(s.f, f, 1e-5, 0.0), "{params:?} {wo:?} {s:?} f={f:?}");
            assert!(
                close(s.pdf, pdf, 1e-5, 0.0),
                "{params:?} {wo:?} {s:?} pdf={pdf}"
            );
            let reflect = wo[2] * s.wi[2] > 0.0;
            if reflect {
                assert!(s.flags & REFLECTION != 0, "{s:?}");
            } else {
                assert!(s.flags & TRANSMISSION != 0, "{s:?}");
            }
            assert!(s.flags & (DIFFUSE | GLOSSY) != 0);
        }
    }
}

/// ∫ f |cos θi| dωi by importance sampling (mean, standard error).
fn albedo(bsdf: &DisneyBsdf, wo: [f32; 3], n: usize, seed: u64) -> ([f64; 3], [f64; 3]) {
    let mut rng = Rng::new(seed);
    let mut sum = [0.0f64; 3];
    let mut sum2 = [0.0f64; 3];
    for _ in 0..n {
        if let Some(s) = bsdf.sample(wo, rng.u2()) {
            for c in 0..3 {
                let v = s.f[c] as f64 * s.wi[2].abs() as f64 / s.pdf as f64;
                sum[c] += v;
                sum2[c] += v * v;
            }
        }
    }
    let nf = n as f64;
    let mean = sum.map(|s| s / nf);
    let mut err = [0.0; 3];
    for c in 0..3 {
        err[c] = ((sum2[c] / nf - mean[c] * mean[c]).max(0.0) / nf).sqrt();
    }
    (mean, err)
}

#[test]
fn albedo_at_most_one_for_energy_conserving_sets() {
    // Sets that conserve energy in pbrt-v3's model: metals (single microfacet
    // lobe, separable masking), dielectric glass seen from outside
    // (F + (1 - F)/eta² scaled transmission), thin diffuse transmitters, and
    // a dark rough plastic.
    let sets = [
        p(|d| {
            d.metallic = 1.0;
            d.color = [1.0, 1.0, 1.0];
            d.roughness = 0.3;
        }),
        p(|d| {
            d.metallic = 1.0;
            d.color = [1.0, 0.8, 0.5];
            d.roughness = 0.9;
            d.anisotropic = 1.0;
        }),
        p(|d| {
            d.color = [1.0, 1.0, 1.0];
            d.spec_trans = 1.0;
            d.roughness = 0.4;
        }),
        p(|d| {
            // pbrt-v3 does not scale the retro-reflection lobe by (1 - dt), so
            // bright thin surfaces exceed 1 at grazing angles; keep it dim.
            d.thin = true;
            d.color = [0.5, 0.5, 0.5];
            d.roughness = 0.5;
            d.diff_trans = 1.0;
        }),
        p(|d| {
            d.color = [0.5, 0.5, 0.5];
            d.roughness = 0.5;
        }),
    ];
    for (i, params) in sets.iter().enumerate() {
        let bsdf = DisneyBsdf::new(params);
        for (k, theta) in [0.0f64, 30.0, 60.0, 80.0].iter().enumerate() {
            let wo = dir_deg(*theta, 40.0);
            let (a, e) = albedo(&bsdf, wo, 400_000, 99 + (i * 10 + k) as u64);
            eprintln!("set {i} theta {theta}: albedo {a:?} ± {e:?}");
            for c in 0..3 {
                assert!(
                    a[c] <= 1.0 + 4.0 * e[c] + 2e-3,
                    "set {i} theta {theta}: {a:?}"
                );
                assert!(a[c] >= 0.0);
            }
        }
    }
    // A white metal at moderate roughness loses little energy.
    let bsdf = DisneyBsdf::new(&sets[0]);
    let (a, _) = albedo(&bsdf, dir_deg(10.0, 0.0), 200_000, 5);
    assert!(a[0] > 0.9, "{a:?}");
}

#[test]
fn reciprocity_without_transmission() {
    let sets = [
        DisneyParams::default(),
        p(|d| {
            d.color = [0.3, 0.6, 0.9];
            d.metallic = 0.4;
            d.roughness = 0.7;
            d.anisotropic = 0.6;
            d.sheen = 1.0;
            d.clearcoat = 1.0;
            d.clearcoat_gloss = 0.7;
            d.specular_tint = 0.3;
        }),
        p(|d| {
            // thin, diffuse transmission only (reciprocal), fake subsurface
            d.thin = true;
            d.flatness = 0.7;
            d.diff_trans = 0.8;
        }),
    ];
    let mut rng = Rng::new(3);
    for params in sets {
        let bsdf = DisneyBsdf::new(&params);
        for _ in 0..50_000 {
            let wo = rng.sphere();
            let wi = rng.sphere();
            let a = bsdf.f(wo, wi);
            let b = bsdf.f(wi, wo);
            assert!(
                close3(a, b, 2e-4, 1e-6),
                "{params:?} {wo:?} {wi:?}: {a:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn reference_value_at_normal_incidence() {
    // wo = wi = +z, default parameters: diffuse c/π, retro 0 (Schlick weights
    // vanish), specular D(z) F / 4 with alpha = 0.25 and F = 0.04.
    let bsdf = DisneyBsdf::new(&DisneyParams::default());
    let f = bsdf.f([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]);
    let alpha = 0.25f64;
    let d = 1.0 / (std::f64::consts::PI * alpha * alpha);
    let want = 0.5 / std::f64::consts::PI + d * 0.04 / 4.0;
    for c in f {
        assert!((c as f64 - want).abs() < 1e-5, "{f:?} vs {want}");
    }
    assert_eq!(bsdf.num_lobes(), 3);
    let thin = DisneyBsdf::new(&p(|d| d.thin = true));
    assert_eq!(thin.num_lobes(), 5);
    let all = DisneyBsdf::new(&p(|d| {
        d.thin = true;
        d.sheen = 1.0;
        d.clearcoat = 1.0;
        d.spec_trans = 0.5;
    }));
    assert_eq!(all.num_lobes(), 8);
    assert_eq!(all.flags(), REFLECTION | TRANSMISSION | DIFFUSE | GLOSSY);
    let metal = DisneyBsdf::new(&p(|d| d.metallic = 1.0));
    assert_eq!(metal.num_lobes(), 1);
}

#[test]
fn degenerate_inputs_give_zero() {
    let sets = all_sets();
    let bad_dirs = [
        [f32::NAN, 0.0, 1.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [f32::INFINITY, 0.0, 1.0],
    ];
    let good = dir_deg(30.0, 10.0);
    for params in sets {
        let bsdf = DisneyBsdf::new(&params);
        for b in bad_dirs {
            assert_eq!(bsdf.f(b, good), [0.0; 3]);
            assert_eq!(bsdf.f(good, b), [0.0; 3]);
            assert_eq!(bsdf.pdf(b, good), 0.0);
            assert!(bsdf.sample(b, [0.3, 0.6]).is_none());
            let p = bsdf.pdf(good, b);
            assert!(p.is_finite() && p >= 0.0);
        }
        for u in [[f32::NAN, 0.5], [1.0, 1.0], [-1.0, 2.0], [0.0, 0.0]] {
            if let Some(s) = bsdf.sample(good, u) {
                assert!(s.pdf.is_finite() && s.f.iter().all(|x| x.is_finite()));
            }
        }
    }
    // Absurd parameters are sanitised, never produce NaN.
    let crazy = DisneyParams {
        color: [f32::NAN, -1.0, f32::INFINITY],
        metallic: f32::NAN,
        eta: -3.0,
        roughness: 7.0,
        specular_tint: f32::NAN,
        anisotropic: -2.0,
        sheen: f32::INFINITY,
        sheen_tint: 2.0,
        clearcoat: f32::NAN,
        clearcoat_gloss: -1.0,
        spec_trans: 0.5,
        scatter_distance: [1.0; 3],
        thin: true,
        flatness: f32::NAN,
        diff_trans: 9.0,
    };
    let bsdf = DisneyBsdf::new(&crazy);
    let mut rng = Rng::new(11);
    for _ in 0..10_000 {
        let wo = rng.sphere();
        let wi = rng.sphere();
        assert!(bsdf.f(wo, wi).iter().all(|x| x.is_finite()));
        assert!(bsdf.pdf(wo, wi).is_finite());
        if let Some(s) = bsdf.sample(wo, rng.u2()) {
            assert!(s.pdf.is_finite() && s.f.iter().all(|x| x.is_finite()));
        }
    }
}
