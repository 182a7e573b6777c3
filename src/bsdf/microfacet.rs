//! The Trowbridge–Reitz (GGX) microfacet distribution with visible-normal sampling.

use super::local::cos_theta;
use crate::geometry::{vec3, Vec3, PI};

/// Anisotropic Trowbridge–Reitz distribution with roughness αx, αy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrowbridgeReitz {
    /// α along the shading tangent
    pub alpha_x: f32,
    /// α along the bitangent
    pub alpha_y: f32,
}

/// pbrt's mapping of a perceptual roughness in (0, 1] to α (`remaproughness`).
pub fn roughness_to_alpha(roughness: f32) -> f32 {
    let r = roughness.max(1e-3);
    let x = r.ln();
    1.62142 + 0.819955 * x + 0.1734 * x * x + 0.0171201 * x * x * x + 0.000640711 * x * x * x * x
}

impl TrowbridgeReitz {
    /// New distribution; α is clamped away from zero so the density stays finite.
    pub fn new(alpha_x: f32, alpha_y: f32) -> TrowbridgeReitz {
        TrowbridgeReitz {
            alpha_x: alpha_x.max(1e-4),
            alpha_y: alpha_y.max(1e-4),
        }
    }

    /// Microfacet density D(ωh) = 1 / (π αx αy cos⁴θ (1 + e)²) with
    /// e = tan²θ (cos²φ / αx² + sin²φ / αy²). For a unit ωh = (x, y, z), sin²θ cos²φ = x²,
    /// sin²θ sin²φ = y² and cos²θ = z², so cos⁴θ (1 + e)² = (z² + x²/αx² + y²/αy²)²: the same
    /// density without the root and the divisions that θ and φ take (to rounding).
    pub fn d(&self, wh: Vec3) -> f32 {
        let z2 = wh.z * wh.z;
        // Grazing: tan²θ is infinite and the density zero.
        if z2 == 0.0 || z2.is_nan() {
            return 0.0;
        }
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let s = z2 + (wh.x * wh.x) / (ax * ax) + (wh.y * wh.y) / (ay * ay);
        let d = 1.0 / (PI * ax * ay * s * s);
        if d.is_finite() {
            d
        } else {
            0.0
        }
    }

    /// Smith's Λ(ω) = (√(1 + α² tan²θ) − 1) / 2 with α² = cos²φ αx² + sin²φ αy²; as in
    /// [`Self::d`], α² tan²θ = (x² αx² + y² αy²) / z².
    pub fn lambda(&self, w: Vec3) -> f32 {
        let z2 = w.z * w.z;
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let a2t2 = (w.x * w.x * (ax * ax) + w.y * w.y * (ay * ay)) / z2;
        if !a2t2.is_finite() {
            return 0.0;
        }
        (-1.0 + (1.0 + a2t2).sqrt()) / 2.0
    }

    /// Masking G1(ω).
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Masking-shadowing G(ωo, ωi).
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Sample a microfacet normal visible from `wo` (Heitz 2018), in wo's hemisphere.
    pub fn sample_wh(&self, wo: Vec3, u: [f32; 2]) -> Vec3 {
        let flip = wo.z < 0.0;
        let v = if flip { -wo } else { wo };
        let vh = vec3(self.alpha_x * v.x, self.alpha_y * v.y, v.z).normalize();
        let lensq = vh.x * vh.x + vh.y * vh.y;
        let t1 = if lensq > 0.0 {
            vec3(-vh.y, vh.x, 0.0) / lensq.sqrt()
        } else {
            vec3(1.0, 0.0, 0.0)
        };
        let t2 = vh.cross(t1);
        let r = u[0].sqrt();
        let phi = 2.0 * PI * u[1];
        let p1 = r * phi.cos();
        let mut p2 = r * phi.sin();
        let s = 0.5 * (1.0 + vh.z);
        p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        let ne = vec3(self.alpha_x * nh.x, self.alpha_y * nh.y, nh.z.max(1e-6)).normalize();
        if flip {
            -ne
        } else {
            ne
        }
    }

    /// The largest value of [`Self::d`]: at the pole for α ≤ 1, where every other direction
    /// has a larger denominator; for α > 1 the denominator `(cos² + sin² k)²` is still at
    /// least `min(1, 1/α_max²)²`.
    pub fn d_max(&self) -> f32 {
        let (ax, ay) = (self.alpha_x, self.alpha_y);
        let k = (1.0 / (ax.max(ay) * ax.max(ay))).min(1.0);
        1.0 / (PI * ax * ay * k * k)
    }

    /// Density of [`Self::sample_wh`]: D_ωo(ωh) = G1(ωo) |ωo·ωh| D(ωh) / |cos θo|.
    pub fn pdf(&self, wo: Vec3, wh: Vec3) -> f32 {
        self.pdf_of_d(wo, wh, self.d(wh))
    }

    /// [`Self::pdf`] given `d = D(wh)` (for a caller that has it already): the same value.
    pub fn pdf_of_d(&self, wo: Vec3, wh: Vec3, d: f32) -> f32 {
        let c = cos_theta(wo).abs();
        if c == 0.0 {
            return 0.0;
        }
        d * self.g1(wo) * wo.abs_dot(wh) / c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::spherical_direction;

    #[test]
    fn d_and_lambda_match_their_trigonometric_forms() {
        use crate::bsdf::local::{cos2_phi, cos2_theta, sin2_phi, tan2_theta};
        let mut rng = crate::sampling::Rng::new(9);
        for _ in 0..20_000 {
            let tr = TrowbridgeReitz::new(rng.uniform().powi(3) + 1e-3, rng.uniform() + 1e-3);
            let w = crate::sampling::uniform_sample_sphere(rng.uniform2());
            let (ax, ay) = (tr.alpha_x, tr.alpha_y);
            let tan2 = tan2_theta(w);
            let e = (cos2_phi(w) / (ax * ax) + sin2_phi(w) / (ay * ay)) * tan2;
            let c4 = cos2_theta(w) * cos2_theta(w);
            let d = 1.0 / (PI * ax * ay * c4 * (1.0 + e) * (1.0 + e));
            let a2 = cos2_phi(w) * ax * ax + sin2_phi(w) * ay * ay;
            let lambda = (-1.0 + (1.0 + a2 * tan2).sqrt()) / 2.0;
            if !d.is_finite() || !lambda.is_finite() {
                continue;
            }
            let close = |a: f32, b: f32| (a - b).abs() <= 2e-4 * b.abs().max(1e-6);
            assert!(close(tr.d(w), d), "D {w:?} {tr:?}: {} vs {d}", tr.d(w));
            assert!(
                close(tr.lambda(w), lambda),
                "Λ {w:?} {tr:?}: {} vs {lambda}",
                tr.lambda(w)
            );
        }
        // Grazing directions have no density and no masking.
        let tr = TrowbridgeReitz::new(0.3, 0.2);
        assert_eq!(tr.d(vec3(1.0, 0.0, 0.0)), 0.0);
        assert_eq!(tr.lambda(vec3(0.0, 1.0, 0.0)), 0.0);
    }

    #[test]
    fn d_is_normalised() {
        // ∫ D(ωh) cos θh dωh = 1 over the hemisphere.
        for &(ax, ay) in &[(0.5, 0.5), (0.2, 0.6), (0.9, 0.9)] {
            let tr = TrowbridgeReitz::new(ax, ay);
            let (nt, np) = (800, 200);
            let mut s = 0.0f64;
            for i in 0..nt {
                let theta = (i as f32 + 0.5) / nt as f32 * PI / 2.0;
                for j in 0..np {
                    let phi = (j as f32 + 0.5) / np as f32 * 2.0 * PI;
                    let w = spherical_direction(theta.sin(), theta.cos(), phi);
                    s += (tr.d(w) * w.z * theta.sin()) as f64
                        * (PI as f64 / 2.0 / nt as f64)
                        * (2.0 * PI as f64 / np as f64);
                }
            }
            assert!((s - 1.0).abs() < 0.01, "{ax} {ay}: {s}");
        }
    }

    #[test]
    fn remap_matches_reference_points() {
        // α at roughness 1 is the constant term of the fit.
        assert!((roughness_to_alpha(1.0) - 1.62142).abs() < 1e-5);
        assert!(roughness_to_alpha(0.1) < roughness_to_alpha(0.5));
    }
}
