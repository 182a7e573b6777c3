//! §4.4 of SPPM.md: the per-pixel statistics update with γ = 2/3, and §4.5: the pixel
//! estimate.

use crate::geometry::PI;
use crate::spectrum::Rgb;

/// The fraction of new photons kept each iteration.
pub const GAMMA: f32 = 2.0 / 3.0;

/// Accumulated photon statistics of one pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelStats {
    /// current gather radius r
    pub radius: f32,
    /// accumulated (fractional) photon count N
    pub n: f32,
    /// accumulated radius-corrected flux τ
    pub tau: Rgb,
}

/// One iteration's update (§4.4). `phi` is this iteration's Σ f·β of photons within r,
/// `m` their count and `beta` the visible point's throughput. With m = 0 nothing changes.
#[inline]
pub fn update(s: PixelStats, phi: Rgb, m: u32, beta: Rgb) -> PixelStats {
    if m == 0 {
        return s;
    }
    let m = m as f32;
    let n_new = s.n + GAMMA * m;
    let r_new = s.radius * (n_new / (s.n + m)).sqrt();
    let tau = (s.tau + beta * phi) * ((r_new * r_new) / (s.radius * s.radius));
    PixelStats {
        radius: r_new,
        n: n_new,
        tau,
    }
}

/// The pixel value after `iterations` iterations (§4.5):
/// Ld / iterations + τ / (N_p π r²) with N_p = iterations · photons_per_iteration.
#[inline]
pub fn estimate(ld_sum: Rgb, s: &PixelStats, iterations: u64, photons_per_iteration: u64) -> Rgb {
    let it = iterations.max(1) as f64;
    let np = it * photons_per_iteration.max(1) as f64;
    let direct = ld_sum / it as f32;
    let denom = (np * PI as f64 * s.radius as f64 * s.radius as f64) as f32;
    if denom > 0.0 && denom.is_finite() {
        direct + s.tau / denom
    } else {
        direct
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::rgb;

    #[test]
    fn hand_computed_update() {
        // N = 0, r = 1, M = 3: N' = 2, r' = sqrt(2/3), τ' = β·Φ · (2/3).
        let s = PixelStats {
            radius: 1.0,
            n: 0.0,
            tau: Rgb::BLACK,
        };
        let s1 = update(s, rgb(3.0, 6.0, 9.0), 3, rgb(0.5, 1.0, 2.0));
        assert!((s1.n - 2.0).abs() < 1e-6);
        assert!((s1.radius - (2.0f32 / 3.0).sqrt()).abs() < 1e-6);
        assert!((s1.tau.r - 1.5 * 2.0 / 3.0).abs() < 1e-5);
        assert!((s1.tau.g - 6.0 * 2.0 / 3.0).abs() < 1e-5);
        assert!((s1.tau.b - 18.0 * 2.0 / 3.0).abs() < 1e-5);
        // Second step: N = 2, M = 6: N' = 6, r'² = r² · 6/8, τ' = (τ + βΦ)·(6/8).
        let s2 = update(s1, rgb(1.0, 1.0, 1.0), 6, rgb(1.0, 1.0, 1.0));
        assert!((s2.n - 6.0).abs() < 1e-5);
        assert!((s2.radius * s2.radius - (2.0 / 3.0) * 0.75).abs() < 1e-6);
        assert!((s2.tau.r - (1.0 + 1.0) * 0.75).abs() < 1e-5);
    }

    #[test]
    fn no_photons_no_change() {
        let s = PixelStats {
            radius: 0.3,
            n: 4.0,
            tau: rgb(1.0, 2.0, 3.0),
        };
        assert_eq!(update(s, rgb(5.0, 5.0, 5.0), 0, Rgb::WHITE), s);
    }

    #[test]
    fn radius_shrinks_and_density_is_preserved() {
        // With a constant photon density ρ per area, M = ρ π r² each iteration; the estimate
        // τ / (N_p π r²) must converge to the flux density Φ_per_photon · ρ / photons.
        let mut s = PixelStats {
            radius: 1.0,
            n: 0.0,
            tau: Rgb::BLACK,
        };
        let rho = 1000.0f32; // photons per unit area per iteration
        let flux = 0.01f32; // β·f of each photon
        let mut prev_r = s.radius;
        for it in 1..=50u64 {
            let m = (rho * PI * s.radius * s.radius).round() as u32;
            s = update(s, Rgb::splat(flux * m as f32), m, Rgb::WHITE);
            assert!(s.radius < prev_r);
            prev_r = s.radius;
            let l = estimate(Rgb::BLACK, &s, it, 1);
            // Exact value: flux · ρ (per iteration, photons_per_iteration = 1 photon "unit").
            assert!(
                (l.r - flux * rho).abs() / (flux * rho) < 0.05,
                "it {it}: {}",
                l.r
            );
        }
    }

    #[test]
    fn estimate_divides_direct_by_iterations() {
        let s = PixelStats {
            radius: 1.0,
            n: 0.0,
            tau: Rgb::BLACK,
        };
        assert_eq!(estimate(rgb(4.0, 8.0, 2.0), &s, 4, 100), rgb(1.0, 2.0, 0.5));
    }
}
