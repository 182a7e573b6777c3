use super::*;
use crate::geometry::{vec3, Frame, Transform};
use crate::lights::{AreaShape, Light};
use crate::sampling::{uniform_sample_sphere, Rng};
use crate::shapes::{Quadric, QuadricKind, TriangleMesh, NONE};
use crate::spectrum::{rgb, Rgb};
use crate::testutil::gamma_q;

/// A scene of many lights of every bounded kind, with random placement, plus a distant
/// light and a few zero-power ones.
fn many_lights(seed: u64) -> (Geometry, Vec<Light>) {
    let mut rng = Rng::new(seed);
    let mut r = move || rng.uniform();
    let mut g = Geometry::default();
    let mut lights = Vec::new();
    let mut p = Vec::new();
    let mut idx = Vec::new();
    for t in 0..24u32 {
        let c = vec3(r() * 10.0 - 5.0, r() * 10.0 - 5.0, r() * 4.0);
        for _ in 0..3 {
            p.push(c + vec3(r() - 0.5, r() - 0.5, r() - 0.5));
        }
        idx.extend_from_slice(&[3 * t, 3 * t + 1, 3 * t + 2]);
    }
    g.meshes.push(TriangleMesh {
        p,
        indices: idx,
        alpha: NONE,
        ..Default::default()
    });
    for t in 0..24u32 {
        lights.push(Light::Area {
            shape: AreaShape::Triangle {
                mesh: 0,
                tri: t,
                normal: g.meshes[0].constant_oriented_normal(t as usize),
            },
            l: rgb(1.0 + 5.0 * r(), 1.0, 0.5),
            two_sided: t % 3 == 0,
            area: g.meshes[0].area(t as usize),
        });
    }
    for q in 0..6u32 {
        let kind = match q % 3 {
            0 => QuadricKind::sphere(0.3, -0.3, 0.3, 360.0),
            1 => QuadricKind::disk(0.0, 0.5, 0.0, 360.0),
            _ => QuadricKind::cylinder(0.3, -0.4, 0.4, 360.0),
        };
        let t = Transform::translate(vec3(r() * 8.0 - 4.0, r() * 8.0 - 4.0, r() * 3.0))
            * Transform::rotate((r() * 180.0) as f64, [r() as f64, r() as f64, 1.0]).unwrap();
        g.quadrics.push(Quadric::new(kind, t, false, NONE));
        lights.push(Light::Area {
            shape: AreaShape::Quadric(q),
            l: Rgb::splat(3.0 * r()),
            two_sided: false,
            area: g.quadrics[q as usize].area(),
        });
    }
    for k in 0..12 {
        let pos = vec3(r() * 10.0 - 5.0, r() * 10.0 - 5.0, r() * 4.0);
        if k % 2 == 0 {
            lights.push(Light::Point {
                p: pos,
                i: Rgb::splat(10.0 * r()),
            });
        } else {
            let to = pos + vec3(r() - 0.5, r() - 0.5, -1.0);
            lights.push(Light::spot(
                &Transform::IDENTITY,
                pos,
                to,
                Rgb::splat(20.0),
                10.0 + 50.0 * r(),
                5.0,
            ));
        }
    }
    lights.push(Light::Distant {
        w: vec3(0.2, 0.1, 1.0).normalize(),
        l: Rgb::WHITE,
        center: Vec3::ZERO,
        radius: 10.0,
    });
    lights.push(Light::Point {
        p: Vec3::ZERO,
        i: Rgb::BLACK,
    });
    (g, lights)
}

/// The light BVH alone (no power floor).
fn tree_only(lights: &[Light], g: &Geometry) -> LightSampler {
    let LightSampler::Bvh { mix, groups } = LightSampler::bvh(lights, g) else {
        unreachable!()
    };
    LightSampler::Bvh {
        mix: TreeMix {
            w: 1.0,
            single: None,
            ..mix
        },
        groups,
    }
}

fn receivers(n: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|i| {
            let p = vec3(
                rng.uniform() * 14.0 - 7.0,
                rng.uniform() * 14.0 - 7.0,
                rng.uniform() * 6.0 - 1.0,
            );
            let n = if i % 5 == 0 {
                Vec3::ZERO
            } else {
                uniform_sample_sphere(rng.uniform2())
            };
            (p, n)
        })
        .collect()
}

#[test]
fn pmf_sums_to_one_and_matches_sampling() {
    let (g, lights) = many_lights(7);
    let s = tree_only(&lights, &g);
    let LightSampler::Bvh { mix, .. } = &s else {
        unreachable!()
    };
    let bvh = &mix.tree;
    // Every light but the zero-power one is in the tree or beside it.
    assert_eq!(bvh.bounded_lights(), lights.len() - 2);
    let mut rng = Rng::new(3);
    let mut lost = 0.0;
    for (p, n) in receivers(200, 11) {
        // The pmf sums to the probability that sampling finds a light: 1, unless the walk
        // can reach a node whose children both have zero importance there.
        let sum: f64 = (0..lights.len()).map(|i| s.pmf(p, n, i) as f64).sum();
        assert!(sum <= 1.0 + 1e-4, "pmf sums to {sum} at {p:?}");
        assert_eq!(s.pmf(p, n, lights.len() - 1), 0.0, "a dark light is chosen");
        let trials = 2000;
        let mut found = 0;
        for _ in 0..trials {
            let Some((i, pmf)) = s.sample(p, n, rng.uniform()) else {
                continue;
            };
            found += 1;
            let want = s.pmf(p, n, i);
            assert!(
                (pmf - want).abs() <= 1e-5 * want.max(1e-3),
                "sample says {pmf}, pmf says {want}"
            );
        }
        let rate = found as f64 / trials as f64;
        let sd = (sum * (1.0 - sum)).max(0.0).sqrt() / (trials as f64).sqrt();
        assert!(
            (rate - sum).abs() <= 5.0 * sd + 1e-3,
            "sampling finds a light {rate} of the time, the pmf sums to {sum}"
        );
        lost += 1.0 - sum;
    }
    // A walk ends without a light only in a node whose lights cannot reach the point (a
    // sample that light sampling would waste anyway); little is lost on average.
    assert!(
        lost / 200.0 < 0.1,
        "{} of the probability is lost",
        lost / 200.0
    );
}

#[test]
fn chosen_lights_follow_the_pmf() {
    let (g, lights) = many_lights(19);
    for s in [tree_only(&lights, &g), LightSampler::bvh(&lights, &g)] {
        chosen_lights_follow(&s, &lights);
    }
    // A set small enough to have no tree, with the distant light beside it.
    let few: Vec<Light> = lights[..10]
        .iter()
        .chain(lights.iter().filter(|l| l.bounds(&g).is_none()))
        .cloned()
        .collect();
    assert_eq!(few.len(), 11);
    for s in [tree_only(&few, &g), LightSampler::bvh(&few, &g)] {
        let LightSampler::Bvh { mix, .. } = &s else {
            unreachable!()
        };
        assert!(mix.tree.flat.is_some());
        chosen_lights_follow(&s, &few);
    }
}

fn chosen_lights_follow(s: &LightSampler, lights: &[Light]) {
    let points = receivers(6, 5);
    let mut rng = Rng::new(99);
    let n_samples = 200_000;
    for (p, nrm) in &points {
        let mut obs = vec![0.0f64; lights.len()];
        for _ in 0..n_samples {
            if let Some((i, _)) = s.sample(*p, *nrm, rng.uniform()) {
                obs[i] += 1.0;
            }
        }
        let exp: Vec<f64> = (0..lights.len())
            .map(|i| s.pmf(*p, *nrm, i) as f64 * n_samples as f64)
            .collect();
        // Pool lights expecting fewer than 5 choices; a choice of a zero-pmf light fails.
        let (mut chi2, mut dof, mut po, mut pe) = (0.0, 0usize, 0.0, 0.0);
        for i in 0..lights.len() {
            if exp[i] == 0.0 {
                assert_eq!(obs[i], 0.0, "light {i} chosen with pmf 0");
            } else if exp[i] < 5.0 {
                po += obs[i];
                pe += exp[i];
            } else {
                chi2 += (obs[i] - exp[i]).powi(2) / exp[i];
                dof += 1;
            }
        }
        if pe > 0.0 {
            chi2 += (po - pe) * (po - pe) / pe.max(1.0);
            dof += 1;
        }
        let dof = dof.saturating_sub(1).max(1);
        let pv = gamma_q(dof as f64 / 2.0, chi2 / 2.0);
        let corrected = 1.0 - (1.0f64 - 0.01).powf(1.0 / points.len() as f64);
        assert!(
            pv > corrected,
            "chi-square p = {pv:.3e} at {p:?} (dof {dof})"
        );
    }
}

#[test]
fn importance_is_zero_only_where_a_light_cannot_contribute() {
    // For every light and receiver: if some point of the light sends light that arrives
    // from the receiver's side of its normal, the light must have a non-zero pmf there.
    let (g, lights) = many_lights(23);
    let s = tree_only(&lights, &g);
    let mut rng = Rng::new(1);
    for (p, n) in receivers(300, 77) {
        for (i, light) in lights.iter().enumerate() {
            if light.power().max_component() <= 0.0 {
                continue;
            }
            for _ in 0..8 {
                let u = [rng.uniform(), rng.uniform()];
                let Some(ls) = light.sample_li(&g, p, u) else {
                    continue;
                };
                let cos = if n == Vec3::ZERO {
                    1.0
                } else {
                    ls.wi.abs_dot(n)
                };
                if ls.li.max_component() > 0.0 && ls.pdf > 0.0 && cos > 1e-3 {
                    assert!(
                        s.pmf(p, n, i) > 0.0,
                        "light {i} ({light:?}) lights {p:?} but has pmf 0"
                    );
                }
            }
        }
    }
}

#[test]
fn cone_unions_contain_both_cones() {
    let mut rng = Rng::new(5);
    for _ in 0..2000 {
        let cone = |rng: &mut Rng| {
            let w = uniform_sample_sphere(rng.uniform2());
            let theta = rng.uniform() * PI * if rng.uniform() < 0.3 { 0.1 } else { 1.0 };
            (w, theta.cos(), rng.uniform())
        };
        let (a, b) = (cone(&mut rng), cone(&mut rng));
        let (w, cos_o, cos_e) = union_cones(a, b);
        assert!((w.length() - 1.0).abs() < 1e-4);
        assert_eq!(cos_e, a.2.min(b.2));
        for c in [a, b] {
            // Directions on the rim of c must lie inside the union.
            let f = Frame::from_z(c.0);
            let st = (1.0 - c.1 * c.1).max(0.0).sqrt();
            for k in 0..16 {
                let phi = k as f32 / 16.0 * 2.0 * PI;
                let d = f.to_world(vec3(st * phi.cos(), st * phi.sin(), c.1));
                assert!(
                    d.dot(w) >= cos_o - 1e-4,
                    "{a:?} ∪ {b:?} = ({w:?}, {cos_o}) misses {d:?}"
                );
            }
        }
    }
}

#[test]
fn fixed_distributions_and_unbounded_lights() {
    let (g, lights) = many_lights(2);
    for s in [LightSampler::uniform(&lights), LightSampler::power(&lights)] {
        let sum: f32 = (0..lights.len())
            .map(|i| s.pmf(Vec3::ZERO, Vec3::ZERO, i))
            .sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }
    // Only unbounded lights: each is chosen with probability 1/n.
    let only = vec![lights[lights.len() - 2].clone(); 3];
    let s = tree_only(&only, &g);
    for i in 0..3 {
        assert!((s.pmf(Vec3::ZERO, Vec3::ZERO, i) - 1.0 / 3.0).abs() < 1e-6);
    }
    let (i, pmf) = s.sample(Vec3::ZERO, Vec3::ZERO, 0.9).unwrap();
    assert_eq!(i, 2);
    assert!((pmf - 1.0 / 3.0).abs() < 1e-6);
    // One light: always it.
    let one = vec![lights[0].clone()];
    let s = LightSampler::bvh(&one, &g);
    assert_eq!(
        s.sample(vec3(0.0, 0.0, 10.0), Vec3::ZERO, 0.5).map(|x| x.0),
        Some(0)
    );
    assert_eq!(s.pmf(vec3(0.0, 0.0, 10.0), Vec3::ZERO, 0), 1.0);
}

#[test]
fn paired_importance_equals_the_scalar_one_bit_for_bit() {
    let mut rng = Rng::new(31);
    let bounds = |rng: &mut Rng| {
        let lo = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - vec3(2.0, 2.0, 2.0);
        // Some boxes are points, some are flat.
        let size = match (rng.uniform() * 3.0) as u32 {
            0 => Vec3::ZERO,
            1 => vec3(rng.uniform(), 0.0, rng.uniform()),
            _ => vec3(rng.uniform(), rng.uniform(), rng.uniform()),
        };
        LightBounds {
            bounds: Bounds3::new(lo, lo + size),
            phi: rng.uniform() * 10.0,
            w: uniform_sample_sphere(rng.uniform2()),
            cos_theta_o: rng.uniform() * 2.0 - 1.0,
            cos_theta_e: if rng.uniform() < 0.3 {
                1.0
            } else {
                rng.uniform() * 2.0 - 1.0
            },
            two_sided: rng.uniform() < 0.5,
        }
    };
    let mut zeros = 0;
    for _ in 0..20_000 {
        let (a, b) = (bounds(&mut rng), bounds(&mut rng));
        let (ia, ib) = (Importance::new(&a), Importance::new(&b));
        // Receivers anywhere, inside the boxes and at their centres.
        let p = match (rng.uniform() * 3.0) as u32 {
            0 => ia.centre,
            1 => a.bounds.min + (a.bounds.max - a.bounds.min) * rng.uniform(),
            _ => vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 8.0 - vec3(4.0, 4.0, 4.0),
        };
        let n = if rng.uniform() < 0.2 {
            Vec3::ZERO
        } else {
            uniform_sample_sphere(rng.uniform2())
        };
        // Both slots, the pair swapped in the second: every lane is its own.
        let mut q = Quad::default();
        q.set(0, &ia, &ib);
        q.set(1, &ib, &ia);
        let v = q.at(p, n);
        let (sa, sb) = (ia.at(p, n), ib.at(p, n));
        assert!(
            v == [sa, sb, sb, sa],
            "{a:?} {b:?} at {p:?} {n:?}: quad {v:?} scalar ({sa}, {sb})"
        );
        zeros += usize::from(sa == 0.0);
    }
    // Both branches of the cutoff were exercised.
    assert!(zeros > 1000 && zeros < 19_000, "{zeros} zero importances");
}

#[test]
fn one_light_is_chosen_as_the_general_walk_chooses_it() {
    let (g, lights) = many_lights(5);
    // One area light (bounded: the tree is a leaf), and one light that is unbounded.
    let infinite = lights
        .iter()
        .position(|l| l.bounds(&g).is_none() && l.power().luminance() > 0.0)
        .expect("many_lights has an unbounded light");
    for one in [&lights[..1], &lights[infinite..infinite + 1]] {
        let fast = LightSampler::bvh(one, &g);
        let LightSampler::Bvh { mix, groups } = fast.clone() else {
            unreachable!()
        };
        assert!(mix.single.is_some());
        let general = LightSampler::Bvh {
            mix: TreeMix {
                single: None,
                ..mix
            },
            groups,
        };
        let mut rng = Rng::new(9);
        for (p, n) in receivers(300, 13) {
            let u = rng.uniform();
            assert_eq!(fast.sample(p, n, u), general.sample(p, n, u));
            let (a, b) = (fast.pmf(p, n, 0), general.pmf(p, n, 0));
            assert_eq!(a.to_bits(), b.to_bits());
        }
    }
}

#[test]
fn few_lights_are_chosen_by_their_own_importance() {
    // Up to FLAT_MAX bounded lights have no tree: each light's pmf is its own importance over
    // the sum of all of them (added as the set adds them), bit for bit, and a sample returns
    // that pmf; one light more builds the tree.
    let (g, lights) = many_lights(17);
    let bounded: Vec<Light> = lights
        .into_iter()
        .filter(|l| l.bounds(&g).is_some_and(|b| b.phi > 0.0))
        .collect();
    let mut rng = Rng::new(4);
    for count in 1..=FLAT_MAX + 1 {
        let bounds: Vec<Option<LightBounds>> =
            bounded[..count].iter().map(|l| l.bounds(&g)).collect();
        let set = LightBvh::new(&bounds);
        assert_eq!(set.flat.is_some(), count <= FLAT_MAX, "{count} lights");
        assert_eq!(set.nodes.is_empty(), count <= FLAT_MAX, "{count} lights");
        assert_eq!(set.bounded_lights(), count);
        if count > FLAT_MAX {
            continue;
        }
        for _ in 0..300 {
            let p = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0 - vec3(5.0, 5.0, 1.0);
            let n = if rng.uniform() < 0.2 {
                Vec3::ZERO
            } else {
                uniform_sample_sphere(rng.uniform2())
            };
            let imp: Vec<f32> = bounds.iter().map(|b| b.unwrap().importance(p, n)).collect();
            // Summed as the flat set sums: lane by lane over the quads, then the four lanes
            // pairwise.
            let mut lane = [0.0f32; 4];
            for (k, &x) in imp.iter().enumerate() {
                lane[k % 4] += x;
            }
            let total = (lane[0] + lane[1]) + (lane[2] + lane[3]);
            let mut sum = 0.0f64;
            for (light, &i) in imp.iter().enumerate() {
                let want = if total > 0.0 { i / total } else { 0.0 };
                let got = set.pmf(p, n, light);
                assert!(
                    got == want && (want == 0.0 || got.to_bits() == want.to_bits()),
                    "{count} lights at {p:?}: pmf {got}, importance share {want}"
                );
                sum += f64::from(got);
            }
            assert!(
                total == 0.0 || (sum - 1.0).abs() < 1e-5,
                "pmf sums to {sum}"
            );
            match set.sample(p, n, rng.uniform()) {
                Some((light, pmf)) => {
                    assert!(imp[light] > 0.0, "a light without importance chosen");
                    assert_eq!(pmf.to_bits(), set.pmf(p, n, light).to_bits());
                }
                None => assert_eq!(total, 0.0, "nothing chosen where lights can reach"),
            }
        }
    }
}

/// Flat emitters and others, one light per triangle: a trapezoid in z = 1 (two triangles
/// of areas 1.5 and 1), a fan of six triangles in z = 3, a point light, a tetrahedron (no
/// two faces coplanar), and a quad whose two triangles emit differently.
fn flat_emitters() -> (Geometry, Vec<Light>) {
    let mut g = Geometry::default();
    let mut mesh = |p: Vec<Vec3>, indices: Vec<u32>| {
        g.meshes.push(TriangleMesh {
            p,
            indices,
            alpha: NONE,
            ..Default::default()
        });
        g.meshes.len() as u32 - 1
    };
    let trapezoid = mesh(
        vec![
            vec3(0.0, 0.0, 1.0),
            vec3(3.0, 0.0, 1.0),
            vec3(2.0, 1.0, 1.0),
            vec3(0.0, 1.0, 1.0),
        ],
        vec![0, 1, 2, 0, 2, 3],
    );
    let mut rim = vec![vec3(0.0, 0.0, 3.0)];
    let mut fan = Vec::new();
    for k in 0..6u32 {
        let a = k as f32 * std::f32::consts::PI / 3.0;
        rim.push(vec3(a.cos(), a.sin(), 3.0));
        fan.extend_from_slice(&[0, 1 + k, 1 + (k + 1) % 6]);
    }
    let fan = mesh(rim, fan);
    let tetrahedron = mesh(
        vec![
            vec3(5.0, 5.0, 0.0),
            vec3(6.0, 5.0, 0.0),
            vec3(5.0, 6.0, 0.0),
            vec3(5.0, 5.0, 1.0),
        ],
        vec![0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3],
    );
    let quad = mesh(
        vec![
            vec3(-3.0, -3.0, 2.0),
            vec3(-2.0, -3.0, 2.0),
            vec3(-2.0, -2.0, 2.0),
            vec3(-3.0, -2.0, 2.0),
        ],
        vec![0, 1, 2, 0, 2, 3],
    );
    let mut lights = Vec::new();
    let area_lights = |lights: &mut Vec<Light>, mesh: u32, l: &[f32]| {
        let m = &g.meshes[mesh as usize];
        for t in 0..m.indices.len() as u32 / 3 {
            lights.push(Light::Area {
                shape: AreaShape::Triangle {
                    mesh,
                    tri: t,
                    normal: m.constant_oriented_normal(t as usize),
                },
                l: Rgb::splat(l[t as usize % l.len()]),
                two_sided: false,
                area: m.area(t as usize),
            });
        }
    };
    area_lights(&mut lights, trapezoid, &[2.0]);
    area_lights(&mut lights, fan, &[1.0]);
    lights.push(Light::Point {
        p: vec3(1.0, 1.0, 1.0),
        i: Rgb::splat(3.0),
    });
    area_lights(&mut lights, tetrahedron, &[1.0]);
    area_lights(&mut lights, quad, &[1.0, 2.0]);
    (g, lights)
}

#[test]
fn adjacent_coplanar_triangles_of_one_emitter_form_groups() {
    let (g, lights) = flat_emitters();
    let groups = Groups::find(&lights, &g).expect("the trapezoid and the fan form groups");
    let all: Vec<Vec<u32>> = (0..groups.len())
        .map(|k| groups.members(k).to_vec())
        .collect();
    // The fan's six pieces: four, then two; the tetrahedron's faces and the quad's
    // differently emitting halves stay alone.
    let want: Vec<Vec<u32>> = vec![
        vec![0, 1],
        vec![2, 3, 4, 5],
        vec![6, 7],
        vec![8],
        vec![9],
        vec![10],
        vec![11],
        vec![12],
        vec![13],
        vec![14],
    ];
    assert_eq!(all, want);
    // Shares are shares of area.
    assert!((groups.of(0).unwrap().1 - 0.6).abs() < 1e-6);
    assert!((groups.of(1).unwrap().1 - 0.4).abs() < 1e-6);
    assert_eq!(groups.of(9), Some((4, 1.0)));
    // Lights that are all alone make no groups.
    let (g2, scattered) = many_lights(3);
    assert!(Groups::find(&scattered, &g2).is_none());
}

#[test]
fn grouped_lights_are_chosen_by_their_group_and_area() {
    let (g, lights) = flat_emitters();
    for s in [tree_only(&lights, &g), LightSampler::bvh(&lights, &g)] {
        let LightSampler::Bvh { groups, .. } = &s else {
            unreachable!()
        };
        assert!(groups.is_some());
        chosen_lights_follow(&s, &lights);
        for (p, n) in receivers(300, 17) {
            let sum: f32 = (0..lights.len()).map(|i| s.pmf(p, n, i)).sum();
            assert!(sum <= 1.0 + 1e-5, "pmf sums to {sum}");
            // Within a group the probabilities are in proportion to area.
            let (a, b) = (s.pmf(p, n, 0), s.pmf(p, n, 1));
            assert!(
                (a - 1.5 * b).abs() <= 1e-5 * a,
                "the trapezoid's halves: {a} and {b}"
            );
        }
    }
    // One flat emitter alone: one group, the same choice everywhere.
    let one = &lights[..2];
    let s = LightSampler::bvh(one, &g);
    let LightSampler::Bvh { mix, .. } = &s else {
        unreachable!()
    };
    assert_eq!(mix.single, Some((0, 1.0)));
    chosen_lights_follow(&s, one);
    for (p, n) in receivers(20, 3) {
        assert!((s.pmf(p, n, 0) - 0.6).abs() < 1e-6);
        assert!((s.pmf(p, n, 1) - 0.4).abs() < 1e-6);
    }
}
