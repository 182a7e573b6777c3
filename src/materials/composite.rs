//! Materials built from others or from whole scattering models: mix, Disney, hair, Fourier.

use super::{Eval, HairAbsorption, Material};
use crate::bsdf::{Bsdf, Lobe, TransportMode};
use crate::spectrum::Rgb;

/// `Material "mix"`: `namedmaterial1`, `namedmaterial2`, `amount` (spectrum): the first
/// material's lobes weighted by `amount`, the second's by 1 − `amount` (as pbrt-v3).
#[derive(Clone, Debug)]
pub struct Mix {
    /// first material
    pub m1: u32,
    /// second material
    pub m2: u32,
    /// spectrum texture: weight of the first
    pub amount: u32,
}

impl Mix {
    pub(super) fn lobes(
        &self,
        all: &[Material],
        e: &Eval<'_>,
        mode: TransportMode,
        depth: u32,
        b: &mut Bsdf,
    ) -> bool {
        if depth > 16 {
            return true;
        }
        let (si, ctx, tex) = (e.si, e.ctx, e.tex);
        let w = e.rgb(self.amount);
        if all[self.m1 as usize].bsdf_depth(all, si, ctx, tex, mode, depth + 1, b) {
            b.scale_lobes(w);
        } else {
            b.reset(si.ns, si.ss, si.n, mode);
        }
        let mut other = Bsdf::new(si.ns, si.ss, si.n, mode);
        if all[self.m2 as usize].bsdf_depth(all, si, ctx, tex, mode, depth + 1, &mut other) {
            let w2 = super::clamp0(Rgb::WHITE - w);
            for l in other.lobes() {
                b.add(l.scaled(w2));
            }
        }
        true
    }
}

/// `Material "disney"`: pbrt-v3's Disney principled BSDF.
#[derive(Clone, Debug)]
pub struct Disney {
    /// spectrum
    pub color: u32,
    /// float textures: metallic, eta, roughness, speculartint, anisotropic, sheen,
    /// sheentint, clearcoat, clearcoatgloss, spectrans, flatness, difftrans
    pub v: [u32; 12],
    /// thin surface
    pub thin: bool,
}

impl Disney {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        let mut vals = [0.0f32; 12];
        for (o, id) in vals.iter_mut().zip(self.v.iter()) {
            *o = e.float(*id);
        }
        b.eta = vals[1];
        b.add(Lobe::Disney(crate::bsdf::DisneyLobe {
            color: e.rgb(self.color),
            v: vals,
            thin: self.thin,
        }));
    }
}

/// `Material "hair"`: pbrt-v3's hair BSDF.
#[derive(Clone, Debug)]
pub struct Hair {
    /// where the absorption comes from
    pub sigma_a: HairAbsorption,
    /// float
    pub eta: u32,
    /// float
    pub beta_m: u32,
    /// float
    pub beta_n: u32,
    /// float (degrees)
    pub alpha: u32,
}

impl Hair {
    pub(super) fn lobes(&self, e: &Eval<'_>, b: &mut Bsdf) {
        use crate::bsdf::ext::hair;
        let bn = e.float(self.beta_n);
        let sa = match self.sigma_a {
            HairAbsorption::SigmaA(t) => e.rgb(t),
            HairAbsorption::Color(t) => {
                Rgb::from_array(hair::sigma_a_from_reflectance(e.rgb(t).to_array(), bn))
            }
            HairAbsorption::Melanin(eu, ph) => Rgb::from_array(hair::sigma_a_from_concentration(
                e.float(eu).max(0.0),
                e.float(ph).max(0.0),
            )),
        };
        let eta = e.float(self.eta);
        b.eta = eta;
        b.add(Lobe::Hair {
            h: -1.0 + 2.0 * e.si.uv.y,
            eta,
            sigma_a: sa,
            beta_m: e.float(self.beta_m),
            beta_n: bn,
            alpha: e.float(self.alpha),
        });
    }
}

/// `Material "fourier"`: a measured BSDF from a `.bsdf` file.
#[derive(Clone, Debug)]
pub struct Fourier {
    /// the table
    pub table: &'static crate::bsdf::ext::fourier::FourierTable,
}

impl Fourier {
    pub(super) fn lobes(&self, b: &mut Bsdf) {
        b.eta = self.table.eta();
        b.add(Lobe::Fourier { table: self.table });
    }
}
