use super::*;
use crate::sampling::Rng;

#[test]
fn fresnel_moments_match_their_integrals() {
    for &eta in &[0.7f32, 1.0, 1.2, 1.33, 1.5, 2.0] {
        let n = 20_000;
        let (mut m1, mut m2) = (0.0f64, 0.0f64);
        for i in 0..n {
            let mu = (i as f64 + 0.5) / n as f64;
            // Reflectance at an interface from index η into 1.
            let fr = crate::bsdf::fr_dielectric(mu as f32, eta, 1.0) as f64;
            m1 += fr * mu / n as f64;
            m2 += fr * mu * mu / n as f64;
        }
        assert!(
            (fresnel_moment1(eta) as f64 - m1).abs() < 0.01,
            "FM1({eta}) {} vs {m1}",
            fresnel_moment1(eta)
        );
        assert!(
            (fresnel_moment2(eta) as f64 - m2).abs() < 0.01,
            "FM2({eta}) {} vs {m2}",
            fresnel_moment2(eta)
        );
    }
}

fn table() -> BssrdfTable {
    BssrdfTable::new(0.0, 1.33)
}

#[test]
fn effective_albedo_grows_with_albedo_and_stays_below_one() {
    let t = table();
    assert_eq!(t.rho_eff[0], 0.0);
    for w in t.rho_eff.windows(2) {
        assert!(w[1] >= w[0] - 1e-6, "{w:?}");
    }
    // Albedo 1 (no absorption) sends everything back out: 1, up to the diffusion
    // approximation and the spline.
    assert!(
        *t.rho_eff.last().unwrap() <= 1.02,
        "{}",
        t.rho_eff.last().unwrap()
    );
    assert!(*t.rho_eff.last().unwrap() > 0.5);
    // albedo_for inverts it.
    for &want in &[0.1f32, 0.4, 0.8] {
        let rho = t.albedo_for(want);
        let (_, eff) = t.eval(rho, 0.1);
        assert!((eff - want).abs() < 1e-3, "{want}: rho {rho}, eff {eff}");
    }
}

/// Total diffuse reflectance of a half-space of unit extinction and albedo `rho` (isotropic
/// scattering, index-matched boundary) for a beam at normal incidence, by a random walk.
fn random_walk_reflectance(rho: f64, n: usize, rng: &mut Rng) -> f64 {
    let mut total = 0.0;
    for _ in 0..n {
        let (mut z, mut dz, mut w) = (0.0f64, 1.0f64, 1.0f64);
        loop {
            let s = -(1.0 - rng.uniform_f64()).ln();
            z += dz * s;
            if z < 0.0 {
                total += w;
                break;
            }
            w *= rho;
            if w < 1e-3 {
                if rng.uniform_f64() < 0.5 {
                    break;
                }
                w *= 2.0;
            }
            dz = 1.0 - 2.0 * rng.uniform_f64();
        }
    }
    total / n as f64
}

#[test]
fn effective_albedo_agrees_with_a_random_walk() {
    // Photon beam diffusion is an approximation (exact single scattering, diffusion for the
    // rest); with η = 1 (no boundary reflection) it overestimates the exact transport by
    // 12% at albedo 0.5 and 16% at 0.8 here, so 20% is the bound.
    let t = BssrdfTable::new(0.0, 1.0);
    let mut rng = Rng::new(3);
    for &rho in &[0.5f32, 0.8, 0.95] {
        let mc = random_walk_reflectance(rho as f64, 60_000, &mut rng);
        let (_, eff) = t.eval(rho, 0.0);
        assert!(
            (eff as f64 - mc).abs() <= 0.2 * mc,
            "albedo {rho}: table {eff}, random walk {mc}"
        );
    }
}

#[test]
fn radius_sampling_matches_its_density() {
    let t = table();
    let b = TabulatedBssrdf::new(
        &t,
        crate::spectrum::rgb(0.2, 0.05, 0.5),
        crate::spectrum::rgb(1.0, 2.0, 0.8),
        1.33,
    );
    for ch in 0..3 {
        // The density integrates to one over the disk.
        let r_max = t.radius.last().unwrap() / b.sigma_t[ch];
        let n = 200_000;
        let mut integral = 0.0f64;
        for i in 0..n {
            let r = r_max * (i as f32 + 0.5) / n as f32;
            integral += (b.pdf_sr(ch, r) * 2.0 * PI * r) as f64 * (r_max / n as f32) as f64;
        }
        assert!(
            (integral - 1.0).abs() < 0.01,
            "channel {ch}: ∫ pdf = {integral}"
        );
        // Samples follow it: chi-square over radius bins of equal expected mass.
        let bins = 20;
        let mut edges = vec![0.0f32];
        let mut acc = 0.0f64;
        for i in 0..n {
            let r = r_max * (i as f32 + 0.5) / n as f32;
            acc += (b.pdf_sr(ch, r) * 2.0 * PI * r) as f64 * (r_max / n as f32) as f64;
            if acc >= edges.len() as f64 / bins as f64 * integral && edges.len() < bins {
                edges.push(r);
            }
        }
        edges.push(f32::INFINITY);
        let mut rng = Rng::new(ch as u64 + 7);
        let m = 50_000;
        let mut counts = vec![0usize; bins];
        for _ in 0..m {
            let r = b.sample_sr(ch, rng.uniform()).unwrap();
            let k = edges.partition_point(|&e| e <= r).clamp(1, bins) - 1;
            counts[k] += 1;
        }
        let e = m as f64 / bins as f64;
        let chi2: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
        // 19 degrees of freedom: P(χ² > 43.8) = 0.001.
        assert!(chi2 < 43.8, "channel {ch}: chi² {chi2}, {counts:?}");
    }
}

#[test]
fn profile_integrates_to_the_effective_albedo() {
    let t = table();
    let b = TabulatedBssrdf::new(&t, Rgb::splat(0.1), Rgb::splat(0.9), 1.33);
    let r_max = t.radius.last().unwrap() / b.sigma_t[0];
    let n = 200_000;
    let mut integral = 0.0f64;
    for i in 0..n {
        let r = r_max * (i as f32 + 0.5) / n as f32;
        integral += (b.sr(r)[0] * 2.0 * PI * r) as f64 * (r_max / n as f32) as f64;
    }
    let (_, eff) = t.eval(0.9, 0.0);
    assert!(
        (integral - eff as f64).abs() < 0.01 * eff as f64,
        "{integral} vs {eff}"
    );
}

#[test]
fn sw_is_normalised() {
    // ∫ Sw(ω) cos θ dω over the hemisphere = 1 − (1 − c)… the normalisation c makes the
    // directional term integrate (with the cosine) to one.
    let t = table();
    let b = TabulatedBssrdf::new(&t, Rgb::splat(0.1), Rgb::splat(0.9), 1.33);
    let n = 100_000;
    let mut s = 0.0f64;
    for i in 0..n {
        let mu = (i as f64 + 0.5) / n as f64;
        s += b.sw(mu as f32) as f64 * mu * 2.0 * std::f64::consts::PI / n as f64;
    }
    assert!((s - 1.0).abs() < 0.02, "∫ Sw cos = {s}");
}
