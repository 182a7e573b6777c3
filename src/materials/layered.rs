//! The materials that combine several kinds of scattering: uber, substrate and translucent.

use super::Eval;
use crate::bsdf::{Bsdf, Fresnel, Lobe, TrowbridgeReitz};
use crate::spectrum::Rgb;

/// `Material "uber"`: `Kd`, `Ks`, `Kr`, `Kt`, `opacity` (spectra), `uroughness`,
/// `vroughness` (or `roughness`), `eta` (floats), `remaproughness`.
#[derive(Clone, Debug)]
pub struct Uber {
    /// spectrum
    pub kd: u32,
    /// spectrum
    pub ks: u32,
    /// spectrum
    pub kr: u32,
    /// spectrum
    pub kt: u32,
    /// float
    pub urough: u32,
    /// float
    pub vrough: u32,
    /// float
    pub eta: u32,
    /// spectrum
    pub opacity: u32,
    /// map roughness to α
    pub remap: bool,
}

impl Uber {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let eta = e.float(self.eta);
        b.eta = eta;
        let op = e.rgb(self.opacity);
        let t = super::clamp0(Rgb::WHITE - op);
        if !t.is_black() {
            b.add(Lobe::SpecularTransmission {
                t,
                eta_a: 1.0,
                eta_b: 1.0,
            });
        }
        let kd = op * e.rgb(self.kd);
        if !kd.is_black() {
            b.add(Lobe::Lambertian { r: kd });
        }
        // Of index 1 (common in exported scenes) the reflection lobes reflect nothing and
        // `Bsdf::add` leaves them out.
        let dielectric = Fresnel::Dielectric {
            eta_i: 1.0,
            eta_t: eta,
        };
        let ks = op * e.rgb(self.ks);
        if !ks.is_black() {
            let ax = e.alpha(self.urough, self.remap);
            let ay = e.alpha(self.vrough, self.remap);
            b.add(Lobe::MicrofacetReflection {
                r: ks,
                distrib: TrowbridgeReitz::new(ax, ay),
                fresnel: dielectric,
            });
        }
        let kr = op * e.rgb(self.kr);
        if !kr.is_black() {
            b.add(Lobe::SpecularReflection {
                r: kr,
                fresnel: dielectric,
            });
        }
        let kt = op * e.rgb(self.kt);
        if !kt.is_black() {
            b.add(Lobe::SpecularTransmission {
                t: kt,
                eta_a: 1.0,
                eta_b: eta,
            });
        }
    }
}

/// `Material "substrate"`: `Kd`, `Ks` (spectra), `uroughness`, `vroughness` (floats),
/// `remaproughness`.
#[derive(Clone, Debug)]
pub struct Substrate {
    /// spectrum
    pub kd: u32,
    /// spectrum
    pub ks: u32,
    /// float
    pub urough: u32,
    /// float
    pub vrough: u32,
    /// map roughness to α
    pub remap: bool,
}

impl Substrate {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let d = e.rgb(self.kd);
        let sp = e.rgb(self.ks);
        let ax = e.alpha(self.urough, self.remap);
        let ay = e.alpha(self.vrough, self.remap);
        if !d.is_black() || !sp.is_black() {
            b.add(Lobe::FresnelBlend {
                rd: d,
                rs: sp,
                distrib: TrowbridgeReitz::new(ax, ay),
            });
        }
    }
}

/// `Material "translucent"`: `Kd`, `Ks`, `reflect`, `transmit` (spectra), `roughness`
/// (float), `remaproughness`.
#[derive(Clone, Debug)]
pub struct Translucent {
    /// spectrum
    pub kd: u32,
    /// spectrum
    pub ks: u32,
    /// spectrum
    pub reflect: u32,
    /// spectrum
    pub transmit: u32,
    /// float
    pub roughness: u32,
    /// map roughness to α
    pub remap: bool,
}

impl Translucent {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let eta = 1.5;
        b.eta = eta;
        let r = e.rgb(self.reflect);
        let t = e.rgb(self.transmit);
        if r.is_black() && t.is_black() {
            return;
        }
        let d = e.rgb(self.kd);
        if !d.is_black() {
            if !r.is_black() {
                b.add(Lobe::Lambertian { r: r * d });
            }
            if !t.is_black() {
                b.add(Lobe::LambertianTransmission { t: t * d });
            }
        }
        let sp = e.rgb(self.ks);
        if sp.is_black() {
            return;
        }
        let a = e.alpha(self.roughness, self.remap);
        let distrib = TrowbridgeReitz::new(a, a);
        if !r.is_black() {
            b.add(Lobe::MicrofacetReflection {
                r: r * sp,
                distrib,
                fresnel: Fresnel::Dielectric {
                    eta_i: 1.0,
                    eta_t: eta,
                },
            });
        }
        if !t.is_black() {
            b.add(Lobe::MicrofacetTransmission {
                t: t * sp,
                distrib,
                eta_a: 1.0,
                eta_b: eta,
            });
        }
    }
}
