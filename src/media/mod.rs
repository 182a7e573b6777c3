//! Participating media: pbrt-v3's `"homogeneous"` and `"heterogeneous"` media
//! (`MakeNamedMedium "name" "string type" "homogeneous" ...`).
//!
//! A medium answers two questions about the segment `ray(t)`, `0 ≤ t < t_end`, of a ray
//! (whose direction need not be unit: distances are always measured in world units, so the
//! segment's length is `|d| · t_end`):
//! - [`Medium::tr`]: the transmittance `exp(−∫ σt ds)` along it (per RGB channel), and
//! - [`Medium::sample`]: a free-flight sample, either a real scattering event inside the
//!   segment or a pass to its end, with the Rgb weight that makes the estimate unbiased
//!   (see [`MediumSample`]).
//!
//! Coefficients are per world unit of length. Both media scatter with the Henyey–Greenstein
//! phase function ([`phase`]). Differences from pbrt-v3: the spectrally varying σt is sampled
//! without bias (pbrt-v3 does the same for homogeneous media, but its heterogeneous medium
//! uses the first channel of σt only and so requires a grey σt); the heterogeneous medium
//! uses a majorant grid instead of one global maximum density, and spectral tracking.

pub mod grid;
pub mod homogeneous;
pub mod phase;

pub use grid::{DensityGrid, GridMedium};
pub use homogeneous::Homogeneous;
pub use phase::HenyeyGreenstein;

use crate::geometry::{Ray, Vec3};
use crate::sampling::Rng;
use crate::spectrum::Rgb;

/// The outcome of free-flight sampling along a ray segment.
///
/// The weights are the estimator's factors so that, for any function `f` of the event,
/// `E[weight · f]` is the exact transport integral: `Scatter` weights stand for
/// `σs(x) · Tr(0, t) / pdf(t)` (the in-scattering coefficient is included; the phase function
/// is not), `Pass` weights for `Tr(0, t_end) / P(pass)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MediumSample {
    /// A real scattering event at ray parameter `t` (point `p = ray.at(t)`).
    Scatter {
        /// ray parameter of the event
        t: f32,
        /// the event's world-space point
        p: Vec3,
        /// σs(p) · Tr(0, t) / pdf(t), per channel
        weight: Rgb,
    },
    /// No event before `t_end`: the path goes on to whatever ends the segment.
    Pass {
        /// Tr(0, t_end) / P(pass), per channel
        weight: Rgb,
    },
    /// The path was absorbed (only the grid medium's spectral tracking produces this):
    /// the path ends and contributes nothing further.
    Absorbed,
}

impl MediumSample {
    /// The weight of the event (black for `Absorbed`).
    pub fn weight(&self) -> Rgb {
        match self {
            MediumSample::Scatter { weight, .. } | MediumSample::Pass { weight } => *weight,
            MediumSample::Absorbed => Rgb::BLACK,
        }
    }
}

/// A participating medium (the closed set of pbrt-v3's medium types).
#[derive(Clone, Debug)]
pub enum Medium {
    /// constant coefficients
    Homogeneous(Homogeneous),
    /// coefficients scaled by a density grid (boxed: it owns the grid and its majorants)
    Grid(Box<GridMedium>),
}

impl Medium {
    /// Transmittance over `ray(t)`, `0 ≤ t < t_end` (exact for a homogeneous medium, an
    /// unbiased estimate from ratio tracking for a grid).
    #[inline]
    pub fn tr(&self, ray: &Ray, t_end: f32, rng: &mut Rng) -> Rgb {
        match self {
            Medium::Homogeneous(h) => h.tr(ray, t_end),
            Medium::Grid(m) => m.tr(ray, t_end, rng),
        }
    }

    /// Free-flight sample over `ray(t)`, `0 ≤ t < t_end` (see [`MediumSample`]).
    #[inline]
    pub fn sample(&self, ray: &Ray, t_end: f32, rng: &mut Rng) -> MediumSample {
        match self {
            Medium::Homogeneous(h) => h.sample(ray, t_end, rng),
            Medium::Grid(m) => m.sample(ray, t_end, rng),
        }
    }

    /// The medium's phase function.
    #[inline]
    pub fn phase(&self) -> HenyeyGreenstein {
        match self {
            Medium::Homogeneous(h) => HenyeyGreenstein::new(h.g),
            Medium::Grid(m) => HenyeyGreenstein::new(m.g()),
        }
    }

    /// The scattering coefficient σs at world point `p`.
    #[inline]
    pub fn sigma_s_at(&self, p: Vec3) -> Rgb {
        match self {
            Medium::Homogeneous(h) => h.sigma_s,
            Medium::Grid(m) => m.sigma_s() * m.density_at(p),
        }
    }

    /// Checks the medium's parameters (see [`validate_coefficients`] and
    /// [`DensityGrid::validate`]); the message names the offending parameter.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            Medium::Homogeneous(h) => h.validate(),
            Medium::Grid(m) => m.validate(),
        }
    }
}

/// Checks scattering coefficients as a scene gives them: σa and σs finite and non-negative,
/// `g` finite and strictly inside (−1, 1). The message uses pbrt-v3's parameter names.
pub fn validate_coefficients(sigma_a: Rgb, sigma_s: Rgb, g: f32) -> Result<(), String> {
    for (name, v) in [("sigma_a", sigma_a), ("sigma_s", sigma_s)] {
        if !v.is_finite() || v.r < 0.0 || v.g < 0.0 || v.b < 0.0 {
            return Err(format!(
                "\"{name}\" must be finite and non-negative, found ({}, {}, {})",
                v.r, v.g, v.b
            ));
        }
    }
    if !(g > -1.0 && g < 1.0) {
        return Err(format!(
            "\"g\" must lie strictly between -1 and 1, found {g}"
        ));
    }
    Ok(())
}

/// The coefficients (σa, σs) of a measured medium, as pbrt-v3's `"string preset"` gives them:
/// the table's σa and reduced scattering σ′s (used as σs, so `g` should be 0), in mm⁻¹, both
/// multiplied by `scale`. `None` for an unknown name.
pub fn preset_coefficients(name: &str, scale: f32) -> Option<(Rgb, Rgb)> {
    let (a, s) = crate::bssrdf::measured::lookup(name)?;
    Some((Rgb::from_array(a) * scale, Rgb::from_array(s) * scale))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::rgb;

    #[test]
    fn coefficient_validation_names_the_parameter() {
        let ok = Rgb::splat(0.5);
        assert!(validate_coefficients(ok, ok, 0.3).is_ok());
        let e = validate_coefficients(rgb(0.1, -0.2, 0.0), ok, 0.0).unwrap_err();
        assert!(e.contains("sigma_a") && e.contains("-0.2"), "{e}");
        let e = validate_coefficients(ok, rgb(f32::NAN, 0.0, 0.0), 0.0).unwrap_err();
        assert!(e.contains("sigma_s"), "{e}");
        for g in [1.0, -1.0, 1.5, f32::NAN] {
            let e = validate_coefficients(ok, ok, g).unwrap_err();
            assert!(e.contains("\"g\""), "{e}");
        }
        let h = Medium::Homogeneous(Homogeneous {
            sigma_a: ok,
            sigma_s: ok,
            g: 1.0,
        });
        assert!(h.validate().is_err());
    }

    #[test]
    fn presets_are_scaled_table_entries() {
        let (a, s) = preset_coefficients("Ketchup", 2.0).unwrap();
        assert_eq!(a, rgb(0.122, 1.94, 2.9));
        assert_eq!(s, rgb(0.36, 0.14, 0.06));
        assert!(preset_coefficients("ketchup", 1.0).is_none());
    }

    #[test]
    fn enum_dispatch_reaches_the_variant() {
        let h = Homogeneous {
            sigma_a: rgb(0.1, 0.2, 0.3),
            sigma_s: rgb(0.3, 0.2, 0.1),
            g: 0.4,
        };
        let m = Medium::Homogeneous(h.clone());
        let ray = Ray::new(Vec3::ZERO, crate::geometry::vec3(0.0, 2.0, 0.0), 10.0);
        let mut rng = Rng::new(1);
        assert_eq!(m.tr(&ray, 1.5, &mut rng), h.tr(&ray, 1.5));
        assert_eq!(m.phase().g, 0.4);
        let (mut r1, mut r2) = (Rng::new(5), Rng::new(5));
        assert_eq!(m.sample(&ray, 1.5, &mut r1), h.sample(&ray, 1.5, &mut r2));
        let grid = DensityGrid {
            nx: 1,
            ny: 1,
            nz: 1,
            values: vec![0.0],
            p0: Vec3::ZERO,
            p1: Vec3::splat(1.0),
        };
        let t = crate::geometry::Transform::IDENTITY;
        let g = Medium::Grid(Box::new(
            GridMedium::new(h.sigma_a, h.sigma_s, -0.5, grid, t).unwrap(),
        ));
        assert!(g.validate().is_ok());
        assert_eq!(g.phase().g, -0.5);
        assert_eq!(g.tr(&ray, 1.5, &mut r1), Rgb::WHITE);
        assert_eq!(
            g.sample(&ray, 1.5, &mut r1),
            MediumSample::Pass { weight: Rgb::WHITE }
        );
    }
}
