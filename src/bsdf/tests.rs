use super::*;
use crate::geometry::vec3;
use crate::sampling::Rng;
use crate::testutil::{assert_chi_square, chi_square};

fn frame_bsdf(lobes: &[Lobe], mode: TransportMode) -> Bsdf {
    let ns = vec3(0.0, 0.0, 1.0);
    let mut b = Bsdf::new(ns, vec3(1.0, 0.0, 0.0), ns, mode);
    for l in lobes {
        b.add(*l);
    }
    b
}

fn cases() -> Vec<(&'static str, Vec<Lobe>)> {
    let tr = |a, b| TrowbridgeReitz::new(a, b);
    let cond = Fresnel::Conductor {
        eta_i: Rgb::WHITE,
        eta_t: Rgb::splat(0.2),
        k: Rgb::splat(3.9),
    };
    vec![
        ("lambertian", vec![Lobe::Lambertian { r: Rgb::splat(0.8) }]),
        (
            "lambertian transmission",
            vec![Lobe::LambertianTransmission { t: Rgb::splat(0.5) }],
        ),
        (
            "oren-nayar",
            vec![Lobe::OrenNayar {
                r: Rgb::splat(0.7),
                a: 0.8,
                b: 0.35,
            }],
        ),
        (
            "microfacet conductor rough",
            vec![Lobe::MicrofacetReflection {
                r: Rgb::WHITE,
                distrib: tr(0.5, 0.5),
                fresnel: cond,
            }],
        ),
        (
            "microfacet anisotropic",
            vec![Lobe::MicrofacetReflection {
                r: Rgb::WHITE,
                distrib: tr(0.15, 0.6),
                fresnel: Fresnel::NoOp,
            }],
        ),
        (
            "microfacet transmission",
            vec![Lobe::MicrofacetTransmission {
                t: Rgb::WHITE,
                distrib: tr(0.4, 0.4),
                eta_a: 1.0,
                eta_b: 1.5,
            }],
        ),
        (
            "plastic",
            vec![
                Lobe::Lambertian { r: Rgb::splat(0.5) },
                Lobe::MicrofacetReflection {
                    r: Rgb::splat(0.5),
                    distrib: tr(0.3, 0.3),
                    fresnel: Fresnel::Dielectric {
                        eta_i: 1.5,
                        eta_t: 1.0,
                    },
                },
            ],
        ),
        (
            "substrate",
            vec![Lobe::FresnelBlend {
                rd: Rgb::splat(0.6),
                rs: Rgb::splat(0.2),
                distrib: tr(0.3, 0.2),
            }],
        ),
        (
            // pbrt-v3's Disney model is not energy conserving for bright colours with
            // retro-reflection and sheen; this darker set stays below 1.
            "disney plastic-like",
            vec![Lobe::Disney(DisneyLobe {
                color: Rgb::splat(0.4),
                v: [0.0, 1.5, 0.4, 0.0, 0.0, 0.2, 0.5, 0.3, 0.8, 0.0, 0.0, 1.0],
                thin: false,
            })],
        ),
        (
            "disney metal anisotropic",
            vec![Lobe::Disney(DisneyLobe {
                color: Rgb::splat(0.9),
                v: [1.0, 1.5, 0.5, 0.0, 0.6, 0.0, 0.5, 0.0, 1.0, 0.0, 0.0, 1.0],
                thin: false,
            })],
        ),
        (
            "hair",
            vec![Lobe::Hair {
                h: 0.3,
                eta: 1.55,
                sigma_a: Rgb::splat(0.2),
                beta_m: 0.3,
                beta_n: 0.3,
                alpha: 2.0,
            }],
        ),
        (
            "rough glass",
            vec![
                Lobe::MicrofacetReflection {
                    r: Rgb::WHITE,
                    distrib: tr(0.3, 0.3),
                    fresnel: Fresnel::Dielectric {
                        eta_i: 1.0,
                        eta_t: 1.5,
                    },
                },
                Lobe::MicrofacetTransmission {
                    t: Rgb::WHITE,
                    distrib: tr(0.3, 0.3),
                    eta_a: 1.0,
                    eta_b: 1.5,
                },
            ],
        ),
    ]
}

fn wos() -> Vec<Vec3> {
    vec![
        vec3(0.0, 0.0, 1.0),
        vec3(0.5, 0.2, 0.7).normalize(),
        vec3(-0.8, 0.3, 0.2).normalize(),
        vec3(0.3, -0.4, -0.6).normalize(),
    ]
}

#[test]
fn sampling_matches_pdf_chi_square() {
    let cases = cases();
    let tests = cases.len() * wos().len();
    for (name, lobes) in &cases {
        for mode in [TransportMode::Radiance] {
            let b = frame_bsdf(lobes, mode);
            for (k, wo) in wos().into_iter().enumerate() {
                let mut rng = Rng::new(17 + k as u64);
                let r = chi_square(
                    400_000,
                    |_| b.sample_f(wo, rng.uniform2()).map(|s| s.wi),
                    &|wi| b.pdf(wo, wi) as f64,
                );
                assert_chi_square(&format!("{name}, wo #{k}"), &r, tests);
            }
        }
    }
}

#[test]
fn sample_f_agrees_with_f_and_pdf() {
    for (name, lobes) in cases() {
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            let b = frame_bsdf(&lobes, mode);
            let mut rng = Rng::new(5);
            for wo in wos() {
                for _ in 0..2000 {
                    let Some(s) = b.sample_f(wo, rng.uniform2()) else {
                        continue;
                    };
                    let f = b.f(wo, s.wi);
                    let pdf = b.pdf(wo, s.wi);
                    let tol = |a: f32, c: f32| (a - c).abs() <= 1e-3 * a.abs().max(c.abs()) + 1e-5;
                    assert!(tol(s.pdf, pdf), "{name}: pdf {} vs {}", s.pdf, pdf);
                    for c in 0..3 {
                        assert!(tol(s.f[c], f[c]), "{name}: f {:?} vs {:?}", s.f, f);
                    }
                }
            }
        }
    }
}

#[test]
fn albedo_never_exceeds_one() {
    // Importance mode has no η² radiance scaling, so a lossless dielectric conserves energy.
    let mut all = cases();
    all.push((
        "smooth glass",
        vec![Lobe::FresnelSpecular {
            r: Rgb::WHITE,
            t: Rgb::WHITE,
            eta_a: 1.0,
            eta_b: 1.5,
        }],
    ));
    all.push((
        "mirror",
        vec![Lobe::SpecularReflection {
            r: Rgb::WHITE,
            fresnel: Fresnel::NoOp,
        }],
    ));
    for (name, lobes) in all {
        let b = frame_bsdf(&lobes, TransportMode::Importance);
        for wo in wos() {
            let mut rng = Rng::new(9);
            let n = 100_000;
            let mut sum = 0.0f64;
            let mut sum2 = 0.0f64;
            for _ in 0..n {
                if let Some(s) = b.sample_f(wo, rng.uniform2()) {
                    let v = (s.f.max_component() * s.wi.z.abs() / s.pdf) as f64;
                    sum += v;
                    sum2 += v * v;
                }
            }
            let mean = sum / n as f64;
            let se = ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
            assert!(
                mean <= 1.0 + 4.0 * se + 1e-3,
                "{name}: albedo {mean} ± {se} for wo {wo:?}"
            );
        }
    }
}

#[test]
fn lambertian_albedo_is_reflectance() {
    let b = frame_bsdf(
        &[Lobe::Lambertian { r: Rgb::splat(0.6) }],
        TransportMode::Radiance,
    );
    let mut rng = Rng::new(3);
    let n = 50_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let s = b.sample_f(vec3(0.0, 0.6, 0.8), rng.uniform2()).unwrap();
        sum += s.f.g * s.wi.z.abs() / s.pdf;
    }
    assert!((sum / n as f32 - 0.6).abs() < 1e-3);
}

#[test]
fn fresnel_specular_splits_by_fresnel() {
    let lobe = Lobe::FresnelSpecular {
        r: Rgb::WHITE,
        t: Rgb::WHITE,
        eta_a: 1.0,
        eta_b: 1.5,
    };
    let b = frame_bsdf(&[lobe], TransportMode::Radiance);
    let wo = vec3(0.6, 0.0, 0.8);
    let f = fr_dielectric(0.8, 1.0, 1.5);
    let n = 100_000;
    let mut rng = Rng::new(1);
    let mut refl = 0;
    for _ in 0..n {
        let s = b.sample_f(wo, rng.uniform2()).unwrap();
        if s.wi.z > 0.0 {
            refl += 1;
            assert!((s.wi - vec3(-0.6, 0.0, 0.8)).length() < 1e-5);
        } else {
            // Snell: sin θt = sin θi / 1.5
            let sin_t = (s.wi.x * s.wi.x + s.wi.y * s.wi.y).sqrt();
            assert!((sin_t - 0.6 / 1.5).abs() < 1e-5);
            // Radiance mode scales by (ηi/ηt)² and the cosine is divided out.
            let want = (1.0 - f) / (1.5 * 1.5) / s.wi.z.abs();
            assert!((s.f.r / s.pdf - want / (1.0 - f)).abs() < 1e-4);
        }
    }
    assert!((refl as f32 / n as f32 - f).abs() < 0.005);
    // Importance mode: no η² scaling.
    let b = frame_bsdf(&[lobe], TransportMode::Importance);
    let mut rng = Rng::new(2);
    loop {
        let s = b.sample_f(wo, rng.uniform2()).unwrap();
        if s.wi.z < 0.0 {
            assert!((s.f.r * s.wi.z.abs() / s.pdf - 1.0).abs() < 1e-4);
            break;
        }
    }
}

#[test]
fn reflection_uses_the_geometric_normal_side() {
    // Shading normal tilted away from the geometric one: a pair of directions on opposite
    // sides of ng gets transmission lobes only.
    let ng = vec3(0.0, 0.0, 1.0);
    let ns = vec3(0.3, 0.0, 1.0).normalize();
    let mut b = Bsdf::new(ns, Frame::from_z(ns).x, ng, TransportMode::Radiance);
    b.add(Lobe::Lambertian { r: Rgb::WHITE });
    let wo = vec3(0.0, 0.0, 1.0);
    let wi = vec3(-0.99, 0.0, -0.05).normalize();
    // wi is above the shading plane's horizon? No matter: reflect is decided by ng.
    assert_eq!(b.f(wo, wi), Rgb::BLACK);
}

#[test]
fn reflection_lobes_of_equal_indices_are_left_out() {
    // Rough glass of index 1: its reflection lobe reflects nothing, its transmission stays.
    let same = Fresnel::Dielectric {
        eta_i: 1.0,
        eta_t: 1.0,
    };
    let distrib = TrowbridgeReitz::new(0.3, 0.3);
    let lobes = [
        Lobe::MicrofacetReflection {
            r: Rgb::WHITE,
            distrib,
            fresnel: same,
        },
        Lobe::SpecularReflection {
            r: Rgb::WHITE,
            fresnel: same,
        },
        Lobe::MicrofacetTransmission {
            t: Rgb::WHITE,
            distrib,
            eta_a: 1.0,
            eta_b: 1.0,
        },
    ];
    assert!(lobes[0].reflects_nothing() && lobes[1].reflects_nothing());
    assert!(!lobes[2].reflects_nothing());
    let b = frame_bsdf(&lobes, TransportMode::Radiance);
    assert_eq!(b.num_components(ALL), 1);
    assert_eq!(b.num_components(TRANSMISSION | GLOSSY), 1);
    // Any other index keeps the lobe.
    let other = Lobe::MicrofacetReflection {
        r: Rgb::WHITE,
        distrib,
        fresnel: Fresnel::Dielectric {
            eta_i: 1.0,
            eta_t: 1.5,
        },
    };
    assert!(!other.reflects_nothing());
}

#[test]
fn outgoing_bsdf_is_bsdf_f_bit_for_bit() {
    // Every case, with the shading normal tilted off the geometric one (so that the two
    // sides disagree for some pairs), for lobe subsets and random ωo, ωi on both sides.
    let ng = vec3(0.0, 0.0, 1.0);
    let ns = vec3(0.35, -0.2, 1.0).normalize();
    let mut all = cases();
    let mixed: Vec<Lobe> = all
        .iter()
        .flat_map(|(_, l)| l.iter().copied())
        .take(MAX_LOBES)
        .collect();
    all.push(("mixed", mixed));
    let mut rng = Rng::new(23);
    let mut admitted = 0;
    for (name, lobes) in &all {
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            let mut b = Bsdf::new(ns, Frame::from_z(ns).x, ng, mode);
            for l in lobes {
                b.add(*l);
            }
            let v = b.view();
            for flags in [
                ALL,
                REFLECTION | GLOSSY | DIFFUSE,
                TRANSMISSION | GLOSSY | DIFFUSE,
            ] {
                for _ in 0..40 {
                    let wo = crate::sampling::uniform_sample_sphere(rng.uniform2());
                    let o = v.outgoing(wo, flags).unwrap();
                    for _ in 0..40 {
                        let wi = crate::sampling::uniform_sample_sphere(rng.uniform2());
                        let (a, e) = (o.f(wi), v.f(wo, wi, flags));
                        let bits = |c: Rgb| [c[0].to_bits(), c[1].to_bits(), c[2].to_bits()];
                        assert_eq!(bits(a), bits(e), "{name}: {wo:?} {wi:?} flags {flags}");
                        admitted += usize::from(!e.is_black());
                    }
                }
            }
        }
    }
    // The comparison is not vacuous: most pairs have a value.
    assert!(admitted > 20_000, "{admitted}");
}

#[test]
fn flags_and_matching_follow_their_definitions_for_every_kind() {
    // The table-driven `kind_flags` against the rules spelt out: a simple lobe matches
    // flags that contain all of its own; a composite one (Disney, hair, Fourier) matches
    // when it shares a type and a side and the flags allow specular if it has it.
    let mut lobes: Vec<Lobe> = cases().into_iter().flat_map(|(_, l)| l).collect();
    lobes.push(Lobe::SpecularReflection {
        r: Rgb::WHITE,
        fresnel: Fresnel::NoOp,
    });
    lobes.push(Lobe::FresnelSpecular {
        r: Rgb::WHITE,
        t: Rgb::WHITE,
        eta_a: 1.0,
        eta_b: 1.5,
    });
    for l in &lobes {
        let f = l.flags();
        assert_eq!(f & !ALL, 0, "{l:?}");
        assert_ne!(f, 0, "{l:?}");
        for flags in 0..=ALL {
            let want = if l.is_composite() {
                let types = DIFFUSE | GLOSSY | SPECULAR;
                let sides = REFLECTION | TRANSMISSION;
                f & flags & types != 0 && f & flags & sides != 0 && f & SPECULAR & !flags == 0
            } else {
                f & flags == f
            };
            assert_eq!(l.matches(flags), want, "{l:?} {flags}");
        }
    }
}

/// `Lobe::f_pdf` is `(Lobe::f, Lobe::pdf)` bit for bit for every lobe of every case, on
/// random pairs of directions over the whole sphere (both hemispheres, grazing ones
/// included) and on pairs that cancel (`wi = −wo`, whose half vector is undefined).
#[test]
fn f_pdf_is_f_and_pdf_bit_for_bit() {
    let mut rng = Rng::new(41);
    let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    let rgb_same = |a: Rgb, b: Rgb| same(a.r, b.r) && same(a.g, b.g) && same(a.b, b.b);
    let mut fresnel_blend_nonzero = 0;
    for (name, lobes) in cases() {
        for l in &lobes {
            for k in 0..4000 {
                let wo = crate::sampling::uniform_sample_sphere(rng.uniform2());
                let wi = match k % 8 {
                    0 => -wo,
                    1 => vec3(wo.x, wo.y, 0.0).normalize(),
                    _ => crate::sampling::uniform_sample_sphere(rng.uniform2()),
                };
                for mode in [TransportMode::Radiance, TransportMode::Importance] {
                    let (f, pdf) = l.f_pdf(wo, wi, mode);
                    let (f1, pdf1) = (l.f(wo, wi, mode), l.pdf(wo, wi));
                    assert!(
                        rgb_same(f, f1) && same(pdf, pdf1),
                        "{name}: {wo:?} {wi:?}: {f:?} {pdf} against {f1:?} {pdf1}"
                    );
                    if matches!(l, Lobe::FresnelBlend { .. }) && pdf > 0.0 {
                        fresnel_blend_nonzero += 1;
                    }
                }
            }
        }
    }
    assert!(fresnel_blend_nonzero > 1000, "{fresnel_blend_nonzero}");
}

#[test]
fn pdf_bound_is_never_exceeded() {
    let mut all = cases();
    // Smooth to rough, isotropic and not, α above 1 too.
    for &(ax, ay) in &[(0.01, 0.01), (0.05, 0.3), (1.4, 0.7), (2.5, 2.5)] {
        let distrib = TrowbridgeReitz::new(ax, ay);
        all.push((
            "microfacet",
            vec![Lobe::MicrofacetReflection {
                r: Rgb::WHITE,
                distrib,
                fresnel: Fresnel::NoOp,
            }],
        ));
        all.push((
            "substrate",
            vec![Lobe::FresnelBlend {
                rd: Rgb::splat(0.5),
                rs: Rgb::splat(0.3),
                distrib,
            }],
        ));
    }
    let mut bounded = 0;
    for (name, lobes) in &all {
        let b = frame_bsdf(lobes, TransportMode::Radiance);
        let view = b.view();
        let mut rng = Rng::new(23);
        for _ in 0..200 {
            let wo = crate::sampling::uniform_sample_sphere(rng.uniform2());
            let bound = view.pdf_bound(wo, ALL);
            assert!(bound >= 0.0, "{name}");
            if !bound.is_finite() {
                continue;
            }
            bounded += 1;
            for _ in 0..300 {
                // Sampled directions (where the density is high) and uniform ones.
                let uniform = crate::sampling::uniform_sample_sphere(rng.uniform2());
                let sampled = b.sample_f(wo, rng.uniform2()).map(|s| s.wi);
                for wi in [Some(uniform), sampled].into_iter().flatten() {
                    let pdf = b.pdf(wo, wi);
                    assert!(
                        pdf <= bound * (1.0 + 1e-4),
                        "{name} {lobes:?}: pdf {pdf} above its bound {bound} at {wo:?} {wi:?}"
                    );
                }
            }
        }
    }
    assert!(bounded > 2000, "{bounded}");
    // The bound is attained where it can be: a Lambertian lobe at the pole, and a glossy one
    // of α ≤ 1 seen and sampled along the normal (D and G1 at their largest).
    let n = vec3(0.0, 0.0, 1.0);
    let lambert = frame_bsdf(
        &[Lobe::Lambertian { r: Rgb::WHITE }],
        TransportMode::Radiance,
    );
    assert!((lambert.pdf(n, n) - lambert.view().pdf_bound(n, ALL)).abs() < 1e-6);
    let glossy = frame_bsdf(
        &[Lobe::MicrofacetReflection {
            r: Rgb::WHITE,
            distrib: TrowbridgeReitz::new(0.2, 0.3),
            fresnel: Fresnel::NoOp,
        }],
        TransportMode::Radiance,
    );
    let (p, bound) = (glossy.pdf(n, n), glossy.view().pdf_bound(n, ALL));
    assert!((p - bound).abs() <= 1e-5 * bound, "{p} against {bound}");
}
