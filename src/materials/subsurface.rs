//! Translucent materials: a dielectric surface over a scattering medium, whose light the path
//! tracer carries from where it enters to where it leaves ([`crate::bssrdf`]).

use super::basic::dielectric_lobes;
use super::Eval;
use crate::bsdf::Bsdf;
use crate::bssrdf::{BssrdfTable, TabulatedBssrdf};
use crate::spectrum::Rgb;
use std::sync::Arc;

/// The dielectric boundary shared by both kinds: `Kr`, `Kt` (spectra), `uroughness`,
/// `vroughness` (floats), `remaproughness`, and the constant `eta`.
#[derive(Clone, Debug)]
pub struct Boundary {
    /// spectrum
    pub kr: u32,
    /// spectrum
    pub kt: u32,
    /// float
    pub urough: u32,
    /// float
    pub vrough: u32,
    /// map roughness to α
    pub remap: bool,
    /// relative index of refraction (a constant in pbrt-v3)
    pub eta: f32,
}

impl Boundary {
    fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        b.eta = self.eta;
        dielectric_lobes(
            e.rgb(self.kr),
            e.rgb(self.kt),
            self.eta,
            e.float(self.urough),
            e.float(self.vrough),
            self.remap,
            b,
        );
    }
}

/// `Material "subsurface"`: a medium given by its coefficients — `sigma_a`, `sigma_s`
/// (spectra, per unit length; or `name`, one of [`crate::bssrdf::measured`]'s media, in
/// mm⁻¹), `scale` (multiplies both), `g` (Henyey–Greenstein asymmetry of the table; 0 for
/// named media, whose σs are already reduced) — under its [`Boundary`].
#[derive(Clone, Debug)]
pub struct Subsurface {
    /// the surface
    pub boundary: Boundary,
    /// spectrum
    pub sigma_a: u32,
    /// spectrum
    pub sigma_s: u32,
    /// factor on both coefficients
    pub scale: f32,
    /// the radial profile for (g, η)
    pub table: Arc<BssrdfTable>,
}

impl Subsurface {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        self.boundary.lobes(e, b);
    }

    pub(super) fn bssrdf(&self, e: &Eval<'_>) -> TabulatedBssrdf<'_> {
        let sa = e.rgb(self.sigma_a) * self.scale;
        let ss = e.rgb(self.sigma_s) * self.scale;
        TabulatedBssrdf::new(&self.table, sa, ss, self.boundary.eta)
    }
}

/// `Material "kdsubsurface"`: a medium given by the diffuse colour it shows, `Kd`
/// (spectrum), and its mean free path, `mfp` (spectrum, times `scale`): the albedo whose
/// effective albedo is Kd, σs = ρ / mfp and σa = (1 − ρ) / mfp, under its [`Boundary`].
#[derive(Clone, Debug)]
pub struct KdSubsurface {
    /// the surface
    pub boundary: Boundary,
    /// spectrum
    pub kd: u32,
    /// spectrum
    pub mfp: u32,
    /// factor on the mean free path
    pub scale: f32,
    /// the radial profile for (g, η)
    pub table: Arc<BssrdfTable>,
}

impl KdSubsurface {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        self.boundary.lobes(e, b);
    }

    pub(super) fn bssrdf(&self, e: &Eval<'_>) -> TabulatedBssrdf<'_> {
        let kd = e.rgb(self.kd);
        let mfp = e.rgb(self.mfp) * self.scale;
        let (mut sa, mut ss) = (Rgb::BLACK, Rgb::BLACK);
        for c in 0..3 {
            let rho = self.table.albedo_for(kd[c].min(1.0));
            if mfp[c] > 0.0 {
                ss[c] = rho / mfp[c];
                sa[c] = (1.0 - rho) / mfp[c];
            }
        }
        TabulatedBssrdf::new(&self.table, sa, ss, self.boundary.eta)
    }
}
