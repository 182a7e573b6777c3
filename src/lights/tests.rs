use super::*;
use crate::accel::Geometry;
use crate::geometry::{vec3, Transform};
use crate::sampling::Rng;
use crate::shapes::{Quadric, QuadricKind, TriangleMesh, NONE};
use crate::spectrum::rgb;
use crate::testutil::{assert_chi_square, chi_square};

fn geometry() -> Geometry {
    let mut g = Geometry::default();
    // A tilted quad (two triangles) and three quadrics.
    g.meshes.push(TriangleMesh {
        p: vec![
            vec3(-1.0, -1.0, 2.0),
            vec3(1.0, -1.0, 2.5),
            vec3(1.0, 1.0, 2.5),
            vec3(-1.0, 1.0, 2.0),
        ],
        indices: vec![0, 1, 2, 0, 2, 3],
        alpha: NONE,
        ..Default::default()
    });
    g.quadrics.push(Quadric::new(
        QuadricKind::sphere(0.5, -0.5, 0.5, 360.0),
        Transform::translate(vec3(0.3, -0.2, 3.0)),
        false,
        NONE,
    ));
    g.quadrics.push(Quadric::new(
        QuadricKind::disk(0.0, 1.0, 0.3, 360.0),
        Transform::translate(vec3(0.0, 0.0, -2.0)),
        false,
        NONE,
    ));
    g.quadrics.push(Quadric::new(
        QuadricKind::cylinder(0.4, -0.5, 0.5, 270.0),
        Transform::translate(vec3(0.0, 2.0, 0.5))
            * Transform::rotate(70.0, [1.0, 0.0, 0.0]).unwrap(),
        false,
        NONE,
    ));
    g
}

fn env_map() -> EnvMap {
    let (w, h) = (16, 8);
    let texels = (0..w * h)
        .map(|i| {
            let (u, v) = (i % w, i / w);
            rgb(
                1.0 + (u as f32 * 0.7).sin().abs() * 3.0,
                0.5 + v as f32 * 0.2,
                1.0,
            )
        })
        .collect();
    EnvMap::new(w, h, texels)
}

fn lights(g: &Geometry) -> Vec<(&'static str, Light)> {
    let bounds = Bounds3::new(vec3(-3.0, -3.0, -3.0), vec3(3.0, 3.0, 4.0));
    let area = |shape, two_sided, area| Light::Area {
        shape,
        l: rgb(2.0, 1.0, 0.5),
        two_sided,
        area,
    };
    let mut v = vec![
        (
            "point",
            Light::Point {
                p: vec3(0.1, 0.2, 0.3),
                i: rgb(3.0, 2.0, 1.0),
            },
        ),
        (
            "spot",
            Light::spot(
                &Transform::IDENTITY,
                vec3(0.0, 0.0, 0.0),
                vec3(1.0, 1.0, 1.0),
                Rgb::WHITE,
                40.0,
                10.0,
            ),
        ),
        (
            "distant",
            Light::Distant {
                w: vec3(0.3, 0.4, 1.0).normalize(),
                l: rgb(1.0, 2.0, 3.0),
                center: Vec3::ZERO,
                radius: 1.0,
            },
        ),
        (
            "triangle",
            area(
                AreaShape::Triangle {
                    mesh: 0,
                    tri: 1,
                    normal: g.meshes[0].constant_oriented_normal(1),
                },
                false,
                g.meshes[0].area(1),
            ),
        ),
        (
            "triangle two-sided",
            area(
                AreaShape::Triangle {
                    mesh: 0,
                    tri: 0,
                    normal: None,
                },
                true,
                g.meshes[0].area(0),
            ),
        ),
        (
            "sphere",
            area(AreaShape::Quadric(0), false, g.quadrics[0].area()),
        ),
        (
            "disk",
            area(AreaShape::Quadric(1), false, g.quadrics[1].area()),
        ),
        (
            "cylinder",
            area(AreaShape::Quadric(2), true, g.quadrics[2].area()),
        ),
        (
            "constant infinite",
            Light::infinite(
                Transform::IDENTITY,
                EnvMap::new(1, 1, vec![rgb(0.5, 0.5, 0.5)]),
            ),
        ),
        (
            "env map infinite",
            Light::infinite(Transform::rotate(30.0, [1.0, 0.0, 0.0]).unwrap(), env_map()),
        ),
        (
            "goniometric",
            point_map_light(
                Transform::translate(vec3(0.2, 0.1, 0.0))
                    * Transform::rotate(40.0, [0.0, 1.0, 0.0]).unwrap(),
                rgb(2.0, 1.0, 1.0),
                PointMapKind::Goniometric,
                Some(env_map()),
            ),
        ),
        (
            "projection",
            point_map_light(
                Transform::rotate(-20.0, [1.0, 0.0, 0.0]).unwrap(),
                rgb(1.0, 1.0, 3.0),
                PointMapKind::Projection {
                    tan_half: 0.4,
                    screen: [-2.0, 2.0, -1.0, 1.0],
                    cos_total: (0.4f32 * 5.0f32.sqrt()).atan().cos(),
                },
                Some(env_map()),
            ),
        ),
    ];
    for (_, l) in &mut v {
        l.preprocess(&bounds);
    }
    v
}

#[test]
fn mean_photon_weight_is_power() {
    let g = geometry();
    for (name, light) in lights(&g) {
        let mut rng = Rng::new(7);
        let n = 400_000;
        let mut sum = [0.0f64; 3];
        let mut sum2 = [0.0f64; 3];
        for _ in 0..n {
            if let Some(s) = light.sample_le(&g, rng.uniform2(), rng.uniform2()) {
                if s.pdf_pos > 0.0 && s.pdf_dir > 0.0 {
                    let b = s.le * (s.n.abs_dot(s.ray.d) / (s.pdf_pos * s.pdf_dir));
                    for c in 0..3 {
                        sum[c] += b[c] as f64;
                        sum2[c] += (b[c] as f64).powi(2);
                    }
                }
            }
        }
        let p = light.power();
        for c in 0..3 {
            let mean = sum[c] / n as f64;
            let se = ((sum2[c] / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
            let want = p[c] as f64;
            assert!(
                (mean - want).abs() <= 5.0 * se + 2e-3 * want,
                "{name}: channel {c}: mean photon weight {mean} ± {se}, power {want}"
            );
        }
    }
}

#[test]
fn sample_li_matches_pdf_chi_square() {
    let g = geometry();
    let refs = [vec3(0.0, 0.0, 0.0), vec3(0.8, -0.5, 1.2)];
    let all = lights(&g);
    let tests = all.len() * refs.len();
    for (name, light) in &all {
        if light.is_delta() {
            continue;
        }
        for (k, &p) in refs.iter().enumerate() {
            // From ref #1 the cylinder is seen nearly edge-on: area sampling's solid-angle
            // density d²/cos diverges at the silhouette, which the cell integration cannot
            // resolve; ref #0 covers it.
            if *name == "cylinder" && k == 1 {
                continue;
            }
            let mut rng = Rng::new(3 + k as u64);
            let r = chi_square(
                300_000,
                |_| {
                    light
                        .sample_li(&g, p, rng.uniform2())
                        .filter(|s| s.pdf > 0.0)
                        .map(|s| s.wi)
                },
                &|w| {
                    let ray = Ray::new(p, w, f32::INFINITY);
                    match light {
                        Light::Infinite { .. } => light.pdf_li_dir(w) as f64,
                        // Area sampling of the (non-convex) cylinder can land on either of
                        // its surfaces along ω: the density of ω is the sum over both. (The
                        // full sphere is sampled by the cone it subtends.)
                        _ => {
                            let mut total = 0.0;
                            let mut r = ray;
                            let hits = if *name == "cylinder" { 4 } else { 1 };
                            for _ in 0..hits {
                                let Some(si) = light.intersect_shape(&g, &r) else {
                                    break;
                                };
                                total += light.pdf_li_area(&g, p, &si) as f64;
                                r = si.spawn_ray(w);
                            }
                            total
                        }
                    }
                },
            );
            assert_chi_square(&format!("{name} from ref #{k}"), &r, tests);
        }
    }
}

#[test]
fn sample_li_radiance_matches_le() {
    // Along a sampled direction, the returned radiance is what a ray would see.
    let g = geometry();
    for (name, light) in lights(&g) {
        let mut rng = Rng::new(1);
        for _ in 0..200 {
            let p = vec3(0.1, 0.1, 0.0);
            let Some(s) = light.sample_li(&g, p, rng.uniform2()) else {
                continue;
            };
            let ray = Ray::new(p, s.wi, f32::INFINITY);
            let want = match &light {
                Light::Infinite { .. } => light.le(&ray),
                Light::Area { .. } => match light.intersect_shape(&g, &ray) {
                    Some(si) => light.l(si.n, -s.wi),
                    None => continue,
                },
                _ => continue,
            };
            for c in 0..3 {
                assert!(
                    (want[c] - s.li[c]).abs() <= 1e-3 * want[c].abs().max(1.0),
                    "{name}: {want:?} vs {:?}",
                    s.li
                );
            }
        }
    }
}

#[test]
fn emission_directions_match_their_density() {
    // Spot: the emitted direction density is uniform over the cone; area lights: cosine.
    let g = geometry();
    let spot = Light::spot(
        &Transform::IDENTITY,
        Vec3::ZERO,
        vec3(0.0, 0.0, 1.0),
        Rgb::WHITE,
        50.0,
        10.0,
    );
    let mut rng = Rng::new(2);
    let cos_total = 50.0f32.to_radians().cos();
    let r = chi_square(
        300_000,
        |_| {
            spot.sample_le(&g, rng.uniform2(), rng.uniform2())
                .map(|s| s.ray.d)
        },
        &|w| {
            if w.z >= cos_total {
                crate::sampling::uniform_cone_pdf(cos_total) as f64
            } else {
                0.0
            }
        },
    );
    assert_chi_square("spot emission", &r, 2);
    // A disk light facing +z: cosine-distributed directions.
    let disk = Light::Area {
        shape: AreaShape::Quadric(1),
        l: Rgb::WHITE,
        two_sided: false,
        area: g.quadrics[1].area(),
    };
    let mut rng = Rng::new(5);
    let r = chi_square(
        300_000,
        |_| {
            disk.sample_le(&g, rng.uniform2(), rng.uniform2())
                .map(|s| s.ray.d)
        },
        &|w| (w.z.max(0.0) * crate::geometry::INV_PI) as f64,
    );
    assert_chi_square("disk emission", &r, 2);
}

#[test]
fn spot_falloff_shape() {
    let spot = Light::spot(
        &Transform::IDENTITY,
        Vec3::ZERO,
        vec3(0.0, 0.0, 1.0),
        rgb(2.0, 2.0, 2.0),
        30.0,
        10.0,
    );
    let g = Geometry::default();
    let at = |deg: f32| {
        let d = vec3(deg.to_radians().sin(), 0.0, deg.to_radians().cos());
        spot.sample_li(&g, d * 10.0, [0.5, 0.5]).unwrap().li.r * 100.0
    };
    assert!((at(0.0) - 2.0).abs() < 1e-4);
    assert!((at(19.0) - 2.0).abs() < 1e-4);
    assert!(at(31.0) == 0.0);
    let mid = at(25.0);
    assert!(mid > 0.0 && mid < 2.0);
}

#[test]
fn a_constant_environment_is_sampled_uniformly_over_the_sphere() {
    // Any map whose texels are all equal is constant, whatever its size.
    let c = rgb(0.3, 0.4, 0.5);
    let to_world = Transform::rotate(25.0, [0.0, 1.0, 1.0]).unwrap();
    let g = geometry();
    for (w, h) in [(1, 1), (8, 4)] {
        let light = Light::infinite(to_world, EnvMap::new(w, h, vec![c; w * h]));
        let mut rng = Rng::new(5);
        let (n, mut caps, mut sum) = (200_000, 0u32, Vec3::ZERO);
        for _ in 0..n {
            let s = light.sample_li(&g, Vec3::ZERO, rng.uniform2()).unwrap();
            assert_eq!(s.pdf, INV_4PI);
            assert_eq!(light.pdf_li_dir(s.wi), INV_4PI);
            assert_eq!(s.li, c);
            assert_eq!(light.le(&Ray::new(Vec3::ZERO, s.wi, f32::INFINITY)), c);
            // The caps |cos θ| > 0.9 (in the light's frame) hold 10% of the sphere's area.
            let local = to_world.inverse().vector(s.wi);
            caps += u32::from(local.z.abs() > 0.9);
            sum += s.wi;
        }
        let share = caps as f64 / n as f64;
        // Binomial standard error sqrt(0.1 · 0.9 / n) ≈ 0.00067.
        assert!((share - 0.1).abs() < 0.004, "{w}x{h}: cap share {share}");
        assert!(
            (sum / n as f32).length() < 0.01,
            "{w}x{h}: mean direction {sum:?}"
        );
    }
}

#[test]
fn pdf_li_lower_bound_holds_for_every_sample() {
    let g = geometry();
    let mut rng = Rng::new(31);
    let mut bounded = std::collections::BTreeMap::new();
    for (name, light) in lights(&g) {
        for _ in 0..300 {
            let p = vec3(
                rng.uniform() * 8.0 - 4.0,
                rng.uniform() * 8.0 - 4.0,
                rng.uniform() * 10.0 - 4.0,
            );
            let bound = light.pdf_li_lower_bound(&g, p);
            assert!(bound >= 0.0 && bound.is_finite(), "{name}: {bound}");
            if bound == 0.0 {
                continue;
            }
            *bounded.entry(name).or_insert(0) += 1;
            for _ in 0..200 {
                let Some(ls) = light.sample_li(&g, p, rng.uniform2()) else {
                    continue;
                };
                assert!(
                    ls.pdf >= bound * (1.0 - 1e-5),
                    "{name} at {p:?}: pdf {} below the bound {bound}",
                    ls.pdf
                );
                if name == "sphere" {
                    // Sampled by its cone: every sample has the bound's density.
                    assert_eq!(ls.pdf, bound, "{name} at {p:?}");
                }
            }
        }
    }
    // The triangles and the sphere have bounds from most points; the others none.
    let names: Vec<_> = bounded.keys().copied().collect();
    assert_eq!(names, ["sphere", "triangle", "triangle two-sided"]);
    assert!(bounded.values().all(|&n| n > 150), "{bounded:?}");
}
