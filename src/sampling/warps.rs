//! Warps from the unit square to disks, hemispheres, spheres, cones and triangles, with
//! their densities.

use crate::geometry::{vec2, vec3, Vec2, Vec3, INV_2PI, INV_4PI, INV_PI, PI};

/// Shirley–Chiu concentric map of [0,1)² to the unit disk.
///
/// Both wedges need the sine and cosine of an angle within ±π/4 (the second wedge's
/// π/2 − t swaps them), which [`sin_cos_quarter`] gives without libm's range reduction.
#[inline]
pub fn concentric_sample_disk(u: [f32; 2]) -> Vec2 {
    let ox = 2.0 * u[0] - 1.0;
    let oy = 2.0 * u[1] - 1.0;
    if ox == 0.0 && oy == 0.0 {
        return vec2(0.0, 0.0);
    }
    if ox.abs() > oy.abs() {
        let (s, c) = sin_cos_quarter((PI / 4.0) * (oy / ox));
        vec2(ox * c, ox * s)
    } else {
        let (s, c) = sin_cos_quarter((PI / 4.0) * (ox / oy));
        vec2(oy * s, oy * c)
    }
}

/// sin and cos of `a ∈ [−π/4, π/4]` by their Taylor polynomials in `a²` (to a⁹ and a¹²:
/// the first omitted terms are below 2·10⁻⁹ there, under half an `f32` ulp of the
/// results). A libm call with its range reduction cost the Cornell box's path tracer
/// 1.8 % of its time.
#[inline(always)]
pub fn sin_cos_quarter(a: f32) -> (f32, f32) {
    let x2 = a * a;
    let s = a
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0
                + x2 * (-1.0 / 720.0
                    + x2 * (1.0 / 40_320.0
                        + x2 * (-1.0 / 3_628_800.0 + x2 * (1.0 / 479_001_600.0))))));
    (s, c)
}

/// Cosine-weighted direction on the +z hemisphere (Malley's method).
#[inline]
pub fn cosine_sample_hemisphere(u: [f32; 2]) -> Vec3 {
    let d = concentric_sample_disk(u);
    let z = (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt();
    vec3(d.x, d.y, z)
}

/// Density of [`cosine_sample_hemisphere`].
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta * INV_PI
}

/// Uniform direction on the +z hemisphere.
#[inline]
pub fn uniform_sample_hemisphere(u: [f32; 2]) -> Vec3 {
    let z = u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    vec3(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`uniform_sample_hemisphere`].
#[inline]
pub fn uniform_hemisphere_pdf() -> f32 {
    INV_2PI
}

/// Uniform direction on the unit sphere.
#[inline]
pub fn uniform_sample_sphere(u: [f32; 2]) -> Vec3 {
    let z = 1.0 - 2.0 * u[0];
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u[1];
    vec3(r * phi.cos(), r * phi.sin(), z)
}

/// Density of [`uniform_sample_sphere`].
#[inline]
pub fn uniform_sphere_pdf() -> f32 {
    INV_4PI
}

/// Uniform direction in the cone of half-angle acos(cos_max) around +z.
#[inline]
pub fn uniform_sample_cone(u: [f32; 2], cos_max: f32) -> Vec3 {
    let cos_theta = (1.0 - u[0]) + u[0] * cos_max;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = u[1] * 2.0 * PI;
    vec3(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta)
}

/// Density of [`uniform_sample_cone`].
#[inline]
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

/// Uniform barycentric coordinates (b0, b1) on a triangle.
#[inline]
pub fn uniform_sample_triangle(u: [f32; 2]) -> [f32; 2] {
    let su0 = u[0].sqrt();
    [1.0 - su0, u[1] * su0]
}

/// The power heuristic with β = 2 for one sample of each strategy.
#[inline]
pub fn power_heuristic(f_pdf: f32, g_pdf: f32) -> f32 {
    let f = f_pdf * f_pdf;
    let g = g_pdf * g_pdf;
    if f.is_infinite() {
        return 1.0;
    }
    if f + g == 0.0 {
        0.0
    } else {
        f / (f + g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_and_hemisphere_are_in_range() {
        let n = 64;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                let d = concentric_sample_disk(u);
                assert!(d.x * d.x + d.y * d.y <= 1.0 + 1e-5);
                let h = cosine_sample_hemisphere(u);
                assert!(h.z >= 0.0 && (h.length() - 1.0).abs() < 1e-4);
                let s = uniform_sample_sphere(u);
                assert!((s.length() - 1.0).abs() < 1e-4);
                let c = uniform_sample_cone(u, 0.8);
                assert!(c.z >= 0.8 - 1e-5);
                let b = uniform_sample_triangle(u);
                assert!(b[0] >= 0.0 && b[1] >= 0.0 && b[0] + b[1] <= 1.0 + 1e-6);
            }
        }
    }

    #[test]
    fn cosine_hemisphere_mean_cos() {
        // E[cos θ] under a cosine-weighted density is 2/3.
        let n = 256;
        let mut s = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                s += cosine_sample_hemisphere(u).z as f64;
            }
        }
        let mean = s / (n * n) as f64;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "{mean}");
    }

    #[test]
    fn quarter_sine_and_cosine_are_within_an_ulp() {
        let n = 100_000;
        for k in 0..=n {
            let a = (k as f32 / n as f32 * 2.0 - 1.0) * (PI / 4.0);
            let (s, c) = sin_cos_quarter(a);
            let (ws, wc) = (a as f64).sin_cos();
            // An ulp of the result (cos is near 1, sin up to 0.71), plus its rounding.
            assert!(
                (s as f64 - ws).abs() <= 1.2e-7 * ws.abs().max(1e-30) + 1e-9,
                "sin {a}"
            );
            assert!((c as f64 - wc).abs() <= 1.2e-7, "cos {a}");
        }
    }

    #[test]
    fn concentric_map_is_the_polar_one() {
        // The disk point at radius r = max(|ox|, |oy|) and the angle of the Shirley–Chiu
        // wedge, against f64 trigonometry.
        let n = 301;
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.25) / n as f32, (j as f32 + 0.75) / n as f32];
                let (ox, oy) = (2.0 * u[0] as f64 - 1.0, 2.0 * u[1] as f64 - 1.0);
                let (r, theta) = if ox.abs() > oy.abs() {
                    (ox, std::f64::consts::FRAC_PI_4 * (oy / ox))
                } else {
                    (
                        oy,
                        std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (ox / oy),
                    )
                };
                let d = concentric_sample_disk(u);
                assert!((d.x as f64 - r * theta.cos()).abs() < 3e-7, "{u:?}");
                assert!((d.y as f64 - r * theta.sin()).abs() < 3e-7, "{u:?}");
            }
        }
    }
}
