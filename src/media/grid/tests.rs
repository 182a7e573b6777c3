use super::*;
use crate::media::homogeneous::tests::{assert_close, mean_and_error, slab_expectations};
use crate::media::Homogeneous;
use crate::spectrum::rgb;

fn grid(n: [usize; 3], p0: Vec3, p1: Vec3, f: impl Fn(usize, usize, usize) -> f32) -> DensityGrid {
    let mut values = Vec::with_capacity(n[0] * n[1] * n[2]);
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                values.push(f(x, y, z));
            }
        }
    }
    DensityGrid {
        nx: n[0],
        ny: n[1],
        nz: n[2],
        values,
        p0,
        p1,
    }
}

fn cube() -> (Vec3, Vec3) {
    (Vec3::splat(-1.0), Vec3::splat(1.0))
}

fn ramp_grid() -> DensityGrid {
    let (p0, p1) = cube();
    grid([10, 7, 5], p0, p1, |x, y, z| {
        0.1 + 0.3 * x as f32 + 0.2 * y as f32 + 0.1 * (z % 2) as f32
    })
}

fn chromatic_sigma() -> (Rgb, Rgb) {
    (rgb(0.2, 0.05, 0.0), rgb(0.3, 0.9, 0.0))
}

fn medium(grid: DensityGrid, w2m: Transform) -> GridMedium {
    let (sa, ss) = chromatic_sigma();
    GridMedium::new(sa, ss, 0.2, grid, w2m).unwrap()
}

/// Numerically integrated (Tr(t_end), ∫ σs(t) Tr(t) ds) along the segment, per channel.
fn reference(m: &GridMedium, ray: &Ray, t_end: f32) -> ([f64; 3], [f64; 3]) {
    let steps = 20_000;
    let dt = t_end as f64 / steps as f64;
    let ds = dt * ray.d.length() as f64;
    let (mut tau, mut sc) = (0.0f64, [0.0f64; 3]);
    for i in 0..steps {
        let t = (i as f64 + 0.5) * dt;
        let d = m.density_at(ray.at(t as f32)) as f64;
        for (c, s) in sc.iter_mut().enumerate() {
            let st = m.sigma_t[c] as f64;
            *s += m.sigma_s[c] as f64 * d * (-st * (tau + 0.5 * d * ds)).exp() * ds;
        }
        tau += d * ds;
    }
    let tr = [0, 1, 2].map(|c| (-(m.sigma_t[c] as f64) * tau).exp());
    (tr, sc)
}

/// Checks tr, the pass weights and the scatter weights of `m` against `(tr, scatter)`.
fn check_transport(what: &str, m: &GridMedium, ray: &Ray, t_end: f32, want: ([f64; 3], [f64; 3])) {
    let n = 100_000;
    let mut rng = Rng::new(77);
    let tr = mean_and_error(n, || m.tr(ray, t_end, &mut rng));
    assert_close(&format!("{what}: ratio tracking"), tr, want.0);
    let mut rng = Rng::new(78);
    let pass = mean_and_error(n, || match m.sample(ray, t_end, &mut rng) {
        MediumSample::Pass { weight } => weight,
        _ => Rgb::BLACK,
    });
    assert_close(&format!("{what}: pass weight"), pass, want.0);
    let mut rng = Rng::new(79);
    let scatter = mean_and_error(n, || match m.sample(ray, t_end, &mut rng) {
        MediumSample::Scatter { t, p, weight } => {
            assert!(
                t >= 0.0 && t < t_end && weight.is_finite(),
                "{t} {weight:?}"
            );
            assert!(p.distance(ray.at(t)) < 1e-5);
            weight
        }
        _ => Rgb::BLACK,
    });
    assert_close(&format!("{what}: scatter weight"), scatter, want.1);
}

#[test]
fn lookup_follows_the_cell_centre_convention() {
    let g = grid([2, 3, 4], Vec3::ZERO, Vec3::splat(1.0), |x, y, z| {
        (x + 10 * y + 100 * z) as f32
    });
    let centre = |x: usize, y: usize, z: usize| {
        vec3(
            (x as f32 + 0.5) / 2.0,
            (y as f32 + 0.5) / 3.0,
            (z as f32 + 0.5) / 4.0,
        )
    };
    for (x, y, z) in [(0, 0, 0), (1, 2, 3), (1, 0, 2), (0, 1, 1)] {
        let v = g.lookup(centre(x, y, z));
        assert!((v - (x + 10 * y + 100 * z) as f32).abs() < 1e-3, "{v}");
    }
    // Halfway between the centres of (0, 1, 2) and (1, 1, 2).
    let mid = vec3(0.5, centre(0, 1, 2).y, centre(0, 1, 2).z);
    assert!((g.lookup(mid) - 210.5).abs() < 1e-3);
    // On the face x = 0 the value is half the first voxel's (the outside counts as 0).
    let face = vec3(0.0, centre(0, 1, 2).y, centre(0, 1, 2).z);
    assert!((g.lookup(face) - 105.0).abs() < 1e-3);
    // Outside the box the density is 0, although the interpolation would reach there.
    assert_eq!(g.lookup(vec3(-0.01, 0.5, 0.5)), 0.0);
    assert_eq!(g.lookup(vec3(-0.3, 0.5, 0.5)), 0.0);
    assert_eq!(g.lookup(vec3(0.5, 0.5, 1.2)), 0.0);
}

#[test]
fn majorants_bound_the_density_everywhere() {
    let g = grid([7, 5, 9], Vec3::ZERO, Vec3::splat(1.0), |x, y, z| {
        ((x * 7 + y * 13 + z * 29) % 11) as f32 * if x == 3 { 0.0 } else { 1.0 }
    });
    for res in [[3, 2, 4], [7, 5, 9], [1, 1, 1]] {
        let maj = MajorantGrid::build(&g, res);
        let mut rng = Rng::new(2);
        for _ in 0..20_000 {
            let u = vec3(rng.uniform(), rng.uniform(), rng.uniform());
            let c = [0, 1, 2].map(|a| ((u[a] * res[a] as f32) as usize).min(res[a] - 1));
            let m = maj.max[(c[2] * res[1] + c[1]) * res[0] + c[0]];
            assert!(g.lookup(u) <= m + 1e-5, "{res:?} at {u:?}");
        }
    }
}

#[test]
fn dda_visits_the_cells_in_order_and_covers_the_range() {
    let o = vec3(0.05, 0.9, 0.5);
    let d = vec3(1.0, -0.8, 0.1);
    let range = clip_to_unit_cube(o, d, f32::INFINITY).unwrap();
    let segs: Vec<_> = Dda::new(o, d, range, [4, 4, 4]).collect();
    assert!((segs[0].0 - range.0).abs() < 1e-6);
    assert!((segs.last().unwrap().1 - range.1).abs() < 1e-5);
    for w in segs.windows(2) {
        assert_eq!(w[0].1, w[1].0);
        assert_ne!(w[0].2, w[1].2);
    }
    for (a, b, cell) in &segs {
        let p = o + d * (0.5 * (a + b));
        let c = [0, 1, 2].map(|i| (p[i] * 4.0) as usize);
        assert_eq!(*cell, (c[2] * 4 + c[1]) * 4 + c[0]);
    }
    assert!(clip_to_unit_cube(vec3(2.0, 0.5, 0.5), vec3(0.0, 1.0, 0.0), 10.0).is_none());
}

#[test]
fn constant_grid_matches_the_homogeneous_medium() {
    // Density 2 on an 8³ grid over [−1, 1]³; the segment keeps clear of the outer half voxel
    // (|x| > 0.875), where the density fades to 0.
    let (p0, p1) = cube();
    let (sa, ss) = (rgb(0.4, 0.1, 0.0), rgb(0.6, 1.8, 2.4));
    let m = GridMedium::new(
        sa,
        ss,
        0.0,
        grid([8, 8, 8], p0, p1, |_, _, _| 2.0),
        Transform::IDENTITY,
    )
    .unwrap();
    let h = Homogeneous {
        sigma_a: sa * 2.0,
        sigma_s: ss * 2.0,
        g: 0.0,
    };
    let ray = Ray::new(vec3(-0.8, -0.7, 0.6), vec3(0.5, 0.45, -0.4), f32::INFINITY);
    let t_end = 3.0; // ends at (0.7, 0.65, −0.6)
    let l = ray.d.length() as f64 * t_end as f64;
    let want = slab_expectations(h.sigma_a, h.sigma_s, l);
    let exact = h.tr(&ray, t_end);
    for c in 0..3 {
        assert!((exact[c] as f64 - want.0[c]).abs() < 1e-5);
    }
    check_transport("constant grid", &m, &ray, t_end, want);
}

#[test]
fn ramp_grid_matches_the_integrated_optical_depth() {
    let m = medium(ramp_grid(), Transform::IDENTITY);
    // Enters the box from outside, crosses it (through the fading faces) and leaves.
    let ray = Ray::new(vec3(-1.5, -1.2, 0.9), vec3(1.0, 0.9, -0.6), f32::INFINITY);
    let t_end = 3.5;
    let want = reference(&m, &ray, t_end);
    assert!(want.0[0] < 0.5 && want.0[2] == 1.0, "{want:?}");
    check_transport("ramp", &m, &ray, t_end, want);
    // A segment ending inside the box.
    check_transport("ramp, inside", &m, &ray, 1.4, reference(&m, &ray, 1.4));
}

#[test]
fn pure_absorber_grid_never_scatters() {
    let g = ramp_grid();
    let m = GridMedium::new(rgb(0.5, 1.0, 0.0), Rgb::BLACK, 0.0, g, Transform::IDENTITY).unwrap();
    let ray = Ray::new(vec3(-1.5, 0.1, 0.2), vec3(1.0, 0.0, 0.1), f32::INFINITY);
    let want = reference(&m, &ray, 4.0);
    check_transport("absorber", &m, &ray, 4.0, want);
}

#[test]
fn majorant_grid_skips_empty_space() {
    // A 64³ grid, empty but for a 4³ block of dense smoke in one corner.
    let (p0, p1) = cube();
    let g = grid([64, 64, 64], p0, p1, |x, y, z| {
        if x < 4 && y < 4 && z < 4 {
            5.0
        } else {
            0.0
        }
    });
    let fine = medium(g, Transform::IDENTITY);
    let coarse = fine.clone().with_majorant_resolution([1, 1, 1]);
    let rays = [
        // Through the empty part only.
        Ray::new(vec3(-1.5, 0.2, 0.3), vec3(1.0, 0.1, -0.05), f32::INFINITY),
        // Through the block, then through empty space.
        Ray::new(vec3(-0.9, -0.9, -0.9), vec3(1.0, 1.0, 1.0), f32::INFINITY),
    ];
    let count = |m: &GridMedium, ray: &Ray| {
        LOOKUPS.with(|c| c.set(0));
        let mut rng = Rng::new(3);
        let est = mean_and_error(2000, || m.tr(ray, 4.0, &mut rng));
        (LOOKUPS.with(|c| c.get()), est)
    };
    let (n_empty, est) = count(&fine, &rays[0]);
    assert_eq!(n_empty, 0);
    assert_eq!(est.0, [1.0; 3]);
    let (n_coarse_empty, _) = count(&coarse, &rays[0]);
    assert!(n_coarse_empty > 10_000, "{n_coarse_empty}");
    let (n_fine, est_fine) = count(&fine, &rays[1]);
    let (n_coarse, est_coarse) = count(&coarse, &rays[1]);
    // The dense majorants cover two coarse cells (8 voxels) of the 64 along the ray.
    assert!(5 * n_fine < n_coarse, "fine {n_fine}, coarse {n_coarse}");
    let want = reference(&fine, &rays[1], 4.0).0;
    assert_close("fine majorants", est_fine, want);
    assert_close("one majorant", est_coarse, want);
}

#[test]
fn transformed_medium_and_non_unit_rays_agree_with_the_plain_setup() {
    // World box [−1, 1]³ mapped into medium space by a scale and a translation.
    let w2m =
        Transform::translate(vec3(3.0, 0.0, -1.0)) * Transform::scale(0.5, 0.25, 2.0).unwrap();
    let mut g = ramp_grid();
    g.p0 = w2m.point(g.p0);
    g.p1 = w2m.point(g.p1);
    let plain = medium(ramp_grid(), Transform::IDENTITY);
    let moved = medium(g, w2m);
    let mut rng = Rng::new(8);
    for _ in 0..1000 {
        let p = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 2.4 - Vec3::splat(1.2);
        assert!((plain.density_at(p) - moved.density_at(p)).abs() < 1e-4);
    }
    let ray = Ray::new(vec3(-1.5, -1.2, 0.9), vec3(1.0, 0.9, -0.6), f32::INFINITY);
    let want = reference(&plain, &ray, 3.5);
    check_transport("transformed", &moved, &ray, 3.5, want);
    let k = 0.37;
    let slow = Ray::new(ray.o, ray.d * k, f32::INFINITY);
    check_transport("transformed, non-unit d", &moved, &slow, 3.5 / k, want);
}

#[test]
fn grid_validation_reports_each_problem() {
    let ok = ramp_grid();
    assert!(ok.validate().is_ok());
    let mut g = ok.clone();
    g.values.pop();
    let e = g.validate().unwrap_err();
    assert!(e.contains("349 values") && e.contains("350"), "{e}");
    let mut g = ok.clone();
    g.values[17] = -1.0;
    assert!(g.validate().unwrap_err().contains("value 17"));
    let mut g = ok.clone();
    g.values[3] = f32::INFINITY;
    assert!(g.validate().unwrap_err().contains("value 3"));
    let mut g = ok.clone();
    g.p1.y = g.p0.y;
    assert!(g.validate().unwrap_err().contains("\"p0\""));
    let mut g = ok.clone();
    g.nz = 0;
    assert!(g.validate().unwrap_err().contains("\"nz\""));
    let e =
        GridMedium::new(Rgb::BLACK, Rgb::splat(-1.0), 0.0, ok, Transform::IDENTITY).unwrap_err();
    assert!(e.contains("sigma_s"), "{e}");
}
