//! The single-layer materials: matte, plastic, mirror, glass and metal.

use super::Eval;
use crate::bsdf::{Bsdf, Fresnel, Lobe, TrowbridgeReitz};
use crate::spectrum::Rgb;

/// `Material "matte"`: `Kd` (spectrum), `sigma` (float, degrees; 0 is Lambertian, more is
/// Oren–Nayar).
#[derive(Clone, Debug)]
pub struct Matte {
    /// spectrum
    pub kd: u32,
    /// float, degrees
    pub sigma: u32,
}

impl Matte {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let r = e.rgb(self.kd);
        let sig = e.float(self.sigma).clamp(0.0, 90.0);
        if r.is_black() {
            return;
        }
        if sig == 0.0 {
            b.add(Lobe::Lambertian { r });
        } else {
            let s2 = sig.to_radians() * sig.to_radians();
            b.add(Lobe::OrenNayar {
                r,
                a: 1.0 - s2 / (2.0 * (s2 + 0.33)),
                b: 0.45 * s2 / (s2 + 0.09),
            });
        }
    }
}

/// `Material "plastic"`: `Kd`, `Ks` (spectra), `roughness` (float), `remaproughness`.
#[derive(Clone, Debug)]
pub struct Plastic {
    /// spectrum
    pub kd: u32,
    /// spectrum
    pub ks: u32,
    /// float
    pub roughness: u32,
    /// map roughness to α
    pub remap: bool,
}

impl Plastic {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let kd = e.rgb(self.kd);
        if !kd.is_black() {
            b.add(Lobe::Lambertian { r: kd });
        }
        let ks = e.rgb(self.ks);
        if !ks.is_black() {
            let a = e.alpha(self.roughness, self.remap);
            // pbrt-v3 builds this Fresnel term with ηi = 1.5, ηt = 1.
            b.add(Lobe::MicrofacetReflection {
                r: ks,
                distrib: TrowbridgeReitz::new(a, a),
                fresnel: Fresnel::Dielectric {
                    eta_i: 1.5,
                    eta_t: 1.0,
                },
            });
        }
    }
}

/// `Material "mirror"`: `Kr` (spectrum).
#[derive(Clone, Debug)]
pub struct Mirror {
    /// spectrum
    pub kr: u32,
}

impl Mirror {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let r = e.rgb(self.kr);
        if !r.is_black() {
            b.add(Lobe::SpecularReflection {
                r,
                fresnel: Fresnel::NoOp,
            });
        }
    }
}

/// `Material "glass"`: `Kr`, `Kt` (spectra), `eta` (float), `uroughness`, `vroughness`
/// (floats; both 0 is smooth glass), `remaproughness`.
#[derive(Clone, Debug)]
pub struct Glass {
    /// spectrum
    pub kr: u32,
    /// spectrum
    pub kt: u32,
    /// float
    pub eta: u32,
    /// float
    pub urough: u32,
    /// float
    pub vrough: u32,
    /// map roughness to α
    pub remap: bool,
}

impl Glass {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let eta = e.float(self.eta);
        b.eta = eta;
        dielectric_lobes(
            e.rgb(self.kr),
            e.rgb(self.kt),
            eta,
            e.float(self.urough),
            e.float(self.vrough),
            self.remap,
            b,
        );
    }
}

/// A dielectric boundary from outside (η = 1) into η: Fresnel-weighted specular reflection
/// and refraction when both roughnesses are 0, microfacet lobes otherwise (glass, and the
/// surface of the subsurface materials).
pub(super) fn dielectric_lobes(
    r: Rgb,
    t: Rgb,
    eta: f32,
    ur: f32,
    vr: f32,
    remap: bool,
    b: &mut Bsdf,
) {
    if r.is_black() && t.is_black() {
        return;
    }
    if ur == 0.0 && vr == 0.0 {
        b.add(Lobe::FresnelSpecular {
            r,
            t,
            eta_a: 1.0,
            eta_b: eta,
        });
        return;
    }
    let (ax, ay) = if remap {
        (
            crate::bsdf::roughness_to_alpha(ur),
            crate::bsdf::roughness_to_alpha(vr),
        )
    } else {
        (ur, vr)
    };
    let distrib = TrowbridgeReitz::new(ax, ay);
    if !r.is_black() {
        b.add(Lobe::MicrofacetReflection {
            r,
            distrib,
            fresnel: Fresnel::Dielectric {
                eta_i: 1.0,
                eta_t: eta,
            },
        });
    }
    if !t.is_black() {
        b.add(Lobe::MicrofacetTransmission {
            t,
            distrib,
            eta_a: 1.0,
            eta_b: eta,
        });
    }
}

/// `Material "metal"`: `eta`, `k` (spectra; copper by default), `uroughness`, `vroughness`
/// (or `roughness`), `remaproughness`.
#[derive(Clone, Debug)]
pub struct Metal {
    /// spectrum
    pub eta: u32,
    /// spectrum
    pub k: u32,
    /// float
    pub urough: u32,
    /// float
    pub vrough: u32,
    /// map roughness to α
    pub remap: bool,
}

impl Metal {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let ax = e.alpha(self.urough, self.remap);
        let ay = e.alpha(self.vrough, self.remap);
        b.add(Lobe::MicrofacetReflection {
            r: Rgb::WHITE,
            distrib: TrowbridgeReitz::new(ax, ay),
            fresnel: Fresnel::Conductor {
                eta_i: Rgb::WHITE,
                eta_t: e.rgb_raw(self.eta),
                k: e.rgb_raw(self.k),
            },
        });
    }
}
