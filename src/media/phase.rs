//! The Henyey–Greenstein phase function (Henyey and Greenstein 1941).
//!
//! Direction convention (the same as the BSDFs'): `wo` and `wi` are unit vectors that both
//! point **away** from the scattering point; `wo` is where the light goes (toward the camera
//! along a camera path), `wi` where it comes from. The deflection of the light is the angle
//! between its travel directions `−wi` and `wo`, with cosine `μ = −wo·wi`, and
//!
//! ```text
//! p(wo, wi) = (1 / 4π) · (1 − g²) / (1 + g² − 2 g μ)^{3/2}
//! ```
//!
//! so forward scattering (`g > 0`) favours `wi ≈ −wo`, back scattering (`g < 0`) `wi ≈ wo`.
//! `g` is the mean of μ. For `|g| < 1e-3` the function is treated as exactly isotropic
//! (1 / 4π), which also keeps the inversion below away from its 0/0 at `g = 0`.
//!
//! Sampling inverts the cdf of μ in closed form: with `s = (1 − g²) / (1 − g + 2 g u)`,
//! `μ = (1 + g² − s²) / (2 g)` (u = 0 gives μ = −1, u = 1 gives μ = 1), and φ is uniform.
//! The returned pdf is the value of `p` itself.

use crate::geometry::{coordinate_system, Vec3, INV_4PI, PI};

/// Below this |g| the phase function is isotropic.
const ISOTROPIC_G: f32 = 1e-3;

/// The Henyey–Greenstein phase function with asymmetry `g` in (−1, 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HenyeyGreenstein {
    /// Asymmetry: the mean cosine of the deflection angle.
    pub g: f32,
}

impl HenyeyGreenstein {
    /// The phase function with asymmetry `g`.
    pub fn new(g: f32) -> HenyeyGreenstein {
        HenyeyGreenstein { g }
    }

    /// Density over solid angle of scattering light arriving from `wi` into `wo` (both unit,
    /// both pointing away from the scattering point). Symmetric in its arguments.
    #[inline]
    pub fn p(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.p_mu(-wo.dot(wi))
    }

    /// The density as a function of the deflection cosine μ = −wo·wi.
    #[inline]
    fn p_mu(&self, mu: f32) -> f32 {
        let g = self.g;
        if g.abs() < ISOTROPIC_G {
            return INV_4PI;
        }
        let denom = (1.0 + g * g - 2.0 * g * mu).max(0.0);
        INV_4PI * (1.0 - g * g) / (denom * denom.sqrt())
    }

    /// The deflection cosine μ for a uniform `u`, by inverting the cdf of μ.
    #[inline]
    fn sample_mu(&self, u: f32) -> f32 {
        let g = self.g;
        if g.abs() < ISOTROPIC_G {
            return 2.0 * u - 1.0;
        }
        let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        ((1.0 + g * g - s * s) / (2.0 * g)).clamp(-1.0, 1.0)
    }

    /// Samples an incident direction `wi` for the outgoing `wo` (unit) and returns it with
    /// its density, which equals `p(wo, wi)`.
    #[inline]
    pub fn sample_p(&self, wo: Vec3, u: [f32; 2]) -> (Vec3, f32) {
        let mu = self.sample_mu(u[0]);
        let sin_theta = (1.0 - mu * mu).max(0.0).sqrt();
        let phi = 2.0 * PI * u[1];
        // μ is measured from the light's travel direction after scattering: −wi about −wo,
        // that is wi at cosine μ about the axis −wo.
        let axis = -wo;
        let (t1, t2) = coordinate_system(axis);
        let wi = t1 * (sin_theta * phi.cos()) + t2 * (sin_theta * phi.sin()) + axis * mu;
        (wi, self.p_mu(mu))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::sampling::Rng;
    use crate::testutil::{assert_chi_square, chi_square, integrate_pdf};

    const GS: [f32; 6] = [-0.9, -0.7, 0.0, 0.3, 0.6, 0.9];

    fn wo() -> Vec3 {
        vec3(0.3, -0.5, 0.7).normalize()
    }

    #[test]
    fn integrates_to_one_over_the_sphere() {
        for g in GS {
            let hg = HenyeyGreenstein::new(g);
            let total: f64 = integrate_pdf(&|wi| hg.p(wo(), wi) as f64, 16).iter().sum();
            assert!((total - 1.0).abs() < 2e-3, "g = {g}: integral {total}");
        }
    }

    #[test]
    fn is_reciprocal() {
        let mut rng = Rng::new(3);
        for g in GS {
            let hg = HenyeyGreenstein::new(g);
            for _ in 0..1000 {
                let a = crate::sampling::uniform_sample_sphere(rng.uniform2());
                let b = crate::sampling::uniform_sample_sphere(rng.uniform2());
                let (pab, pba) = (hg.p(a, b), hg.p(b, a));
                assert!((pab - pba).abs() <= 1e-5 * pab.max(pba), "g = {g}");
            }
        }
    }

    #[test]
    fn forward_scattering_peaks_opposite_wo() {
        let hg = HenyeyGreenstein::new(0.8);
        assert!(hg.p(wo(), -wo()) > 10.0 * hg.p(wo(), wo()));
        let hg = HenyeyGreenstein::new(-0.8);
        assert!(hg.p(wo(), wo()) > 10.0 * hg.p(wo(), -wo()));
        assert_eq!(HenyeyGreenstein::new(5e-4).p(wo(), wo()), INV_4PI);
    }

    #[test]
    fn sampling_matches_p_chi_square() {
        let gs = [-0.7, 0.0, 0.3, 0.9];
        let wos = [vec3(0.0, 0.0, 1.0), wo()];
        for g in gs {
            let hg = HenyeyGreenstein::new(g);
            for (k, wo) in wos.into_iter().enumerate() {
                let mut rng = Rng::new(11 + k as u64);
                let r = chi_square(
                    400_000,
                    |_| Some(hg.sample_p(wo, rng.uniform2()).0),
                    &|wi| hg.p(wo, wi) as f64,
                );
                assert_chi_square(&format!("HG g = {g}, wo #{k}"), &r, gs.len() * wos.len());
            }
        }
    }

    #[test]
    fn sampled_pdf_equals_p_and_directions_are_unit() {
        let mut rng = Rng::new(4);
        for g in GS {
            let hg = HenyeyGreenstein::new(g);
            for _ in 0..2000 {
                let (wi, pdf) = hg.sample_p(wo(), rng.uniform2());
                assert!((wi.length() - 1.0).abs() < 1e-4);
                let p = hg.p(wo(), wi);
                assert!(
                    (pdf - p).abs() <= 2e-3 * p.max(pdf),
                    "g = {g}: {pdf} vs {p}"
                );
            }
        }
    }

    #[test]
    fn mean_cosine_about_minus_wo_is_g() {
        let n = 200_000;
        for g in GS {
            let hg = HenyeyGreenstein::new(g);
            let mut rng = Rng::new(9);
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let (wi, _) = hg.sample_p(wo(), rng.uniform2());
                let c = wi.dot(-wo()) as f64;
                s += c;
                s2 += c * c;
            }
            let mean = s / n as f64;
            let sd = ((s2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - g as f64).abs() < 5.0 * sd + 1e-4,
                "g = {g}: mean {mean}"
            );
        }
    }
}
