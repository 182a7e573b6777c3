//! Subsurface scattering: pbrt-v3's tabulated BSSRDF.
//!
//! Light that enters a translucent object at one point leaves it at another. As in pbrt-v3
//! the BSSRDF is *separable*: S(po, ωo, pi, ωi) ≈ (1 − Fr(cos θo)) · Sp(|po − pi|) · Sw(ωi),
//! with a radial profile Sp of the distance alone (the surface is treated as locally flat)
//! and a directional term Sw(ω) = (1 − Fr(cos θ)) / (c π), c = 1 − 2 FM1(1/η) normalising it.
//! The radial profile of a homogeneous medium with unit extinction is tabulated once per
//! (g, η) by photon beam diffusion (Habel, Christensen and Jarosz, "Photon Beam Diffusion: A
//! Hybrid Monte Carlo Method for Subsurface Scattering", EGSR 2013): single scattering
//! exactly, multiple scattering as a sum of dipoles along the refracted beam — over 100
//! albedos and 64 radii; a medium with extinction σt scales it as Sr(r) = σt² Sr₁(σt r).
//!
//! The exit point is found by *probe rays*: a radius is sampled from the profile (per colour
//! channel, by inverting the tabulated profile's integral), an angle uniformly, and a segment
//! through the disk of that radius around po, along the normal or one of the two tangents
//! (probability ½, ¼, ¼), is intersected with the object; one of its hits on the same
//! material is chosen uniformly. [`TabulatedBssrdf::pdf_sp`] is the density of all three axis
//! choices and all channels together (one-sample MIS over them).

pub mod measured;

use crate::geometry::{Vec3, PI};
use crate::sampling::spline::{
    catmull_rom_weights, integrate_catmull_rom, invert_catmull_rom, sample_catmull_rom_2d,
};
use crate::spectrum::Rgb;

/// The first moment ∫₀¹ Fr(μ) μ dμ of the Fresnel reflectance Fr of light meeting an
/// interface from a medium of index η towards index 1 (polynomial fits of d'Eon and Irving,
/// "A Quantized-Diffusion Model for Rendering Translucent Materials", 2011).
pub fn fresnel_moment1(eta: f32) -> f32 {
    let e = eta as f64;
    let (e2, e3, e4, e5) = (e * e, e * e * e, e * e * e * e, e * e * e * e * e);
    let v = if e < 1.0 {
        0.45966 - 1.73965 * e + 3.37668 * e2 - 3.904945 * e3 + 2.49277 * e4 - 0.68441 * e5
    } else {
        -4.61686 + 11.1136 * e - 10.4646 * e2 + 5.11455 * e3 - 1.27198 * e4 + 0.12746 * e5
    };
    v as f32
}

/// The second moment ∫₀¹ Fr(μ) μ² dμ (same source).
pub fn fresnel_moment2(eta: f32) -> f32 {
    let e = eta as f64;
    let (e2, e3, e4, e5) = (e * e, e * e * e, e * e * e * e, e * e * e * e * e);
    let v = if e < 1.0 {
        0.27614 - 0.87350 * e + 1.12077 * e2 - 0.65095 * e3 + 0.07883 * e4 + 0.04860 * e5
    } else {
        let (r, r2, r3) = (1.0 / e, 1.0 / e2, 1.0 / e3);
        -547.033 + 45.3087 * r3 - 218.725 * r2 + 458.843 * r + 404.557 * e - 189.519 * e2
            + 54.9327 * e3
            - 9.00603 * e4
            + 0.63942 * e5
    };
    v as f32
}

/// Henyey–Greenstein phase function value for the cosine between the directions.
fn phase_hg(cos_theta: f64, g: f64) -> f64 {
    let denom = 1.0 + g * g + 2.0 * g * cos_theta;
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * denom * denom.max(1e-12).sqrt())
}

/// Multiple scattering of photon beam diffusion: radiant exitance at distance r from where a
/// unit beam enters a medium with σs, σa (g, η), from 100 dipoles along the beam.
fn beam_diffusion_ms(sigma_s: f64, sigma_a: f64, g: f64, eta: f64, r: f64) -> f64 {
    const N: usize = 100;
    let sigmap_s = sigma_s * (1.0 - g);
    let sigmap_t = sigma_a + sigmap_s;
    let rhop = sigmap_s / sigmap_t;
    // Grosjean's non-classical diffusion coefficient and the effective transport coefficient.
    let d_g = (2.0 * sigma_a + sigmap_t) / (3.0 * sigmap_t * sigmap_t);
    let sigma_tr = (sigma_a / d_g).max(0.0).sqrt();
    let fm1 = fresnel_moment1(eta as f32) as f64;
    let fm2 = fresnel_moment2(eta as f32) as f64;
    // Extrapolated boundary and the fluence/flux exitance weights.
    let ze = -2.0 * d_g * (1.0 + 3.0 * fm2) / (1.0 - 2.0 * fm1);
    let c_phi = 0.25 * (1.0 - 2.0 * fm1);
    let c_e = 0.5 * (1.0 - 3.0 * fm2);
    let inv_4pi = 1.0 / (4.0 * std::f64::consts::PI);
    let mut ed = 0.0;
    for i in 0..N {
        // Depth of the real point source, sampled along the beam by its attenuation.
        let zr = -(1.0 - (i as f64 + 0.5) / N as f64).ln() / sigmap_t;
        let zv = -zr + 2.0 * ze;
        let dr = (r * r + zr * zr).sqrt();
        let dv = (r * r + zv * zv).sqrt();
        let phi_d = inv_4pi / d_g * ((-sigma_tr * dr).exp() / dr - (-sigma_tr * dv).exp() / dv);
        let ed_n = inv_4pi
            * (zr * (1.0 + sigma_tr * dr) * (-sigma_tr * dr).exp() / (dr * dr * dr)
                - zv * (1.0 + sigma_tr * dv) * (-sigma_tr * dv).exp() / (dv * dv * dv));
        let e = phi_d * c_phi + ed_n * c_e;
        // Single scattering is handled exactly; remove its share from the dipoles.
        let kappa = 1.0 - (-2.0 * sigmap_t * (dr + zr)).exp();
        ed += kappa * rhop * rhop * e;
    }
    ed / N as f64
}

/// Single scattering of photon beam diffusion at distance r (100 points along the refracted
/// beam, from the depth where total internal reflection stops).
fn beam_diffusion_ss(sigma_s: f64, sigma_a: f64, g: f64, eta: f64, r: f64) -> f64 {
    const N: usize = 100;
    let sigma_t = sigma_a + sigma_s;
    let rho = sigma_s / sigma_t;
    let t_crit = r * (eta * eta - 1.0).max(0.0).sqrt();
    let mut ess = 0.0;
    for i in 0..N {
        let ti = t_crit - (1.0 - (i as f64 + 0.5) / N as f64).ln() / sigma_t;
        let d = (r * r + ti * ti).sqrt();
        let cos_o = ti / d;
        let fr = crate::bsdf::fr_dielectric(-cos_o as f32, 1.0, eta as f32) as f64;
        ess += rho * (-sigma_t * (d + t_crit)).exp() / (d * d)
            * phase_hg(cos_o, g)
            * (1.0 - fr)
            * cos_o.abs();
    }
    ess / N as f64
}

/// The radial profile of a medium with unit extinction, tabulated over albedo ρ and optical
/// radius, with each albedo's running integral (for sampling) and effective albedo.
#[derive(Clone, Debug, PartialEq)]
pub struct BssrdfTable {
    /// albedo nodes ρ
    pub rho: Vec<f32>,
    /// optical radius nodes
    pub radius: Vec<f32>,
    /// 2π r Sr(r), `[rho][radius]`
    pub profile: Vec<f32>,
    /// running integrals of `profile` along the radius
    pub profile_cdf: Vec<f32>,
    /// the effective albedo of each ρ: the profile's whole integral
    pub rho_eff: Vec<f32>,
}

impl BssrdfTable {
    /// Photon beam diffusion for Henyey–Greenstein asymmetry `g` and relative index `eta`.
    pub fn new(g: f32, eta: f32) -> BssrdfTable {
        use rayon::prelude::*;
        let (n_rho, n_radius) = (100usize, 64usize);
        let mut radius = vec![0.0f32; n_radius];
        radius[1] = 2.5e-3;
        for i in 2..n_radius {
            radius[i] = radius[i - 1] * 1.2;
        }
        let rho: Vec<f32> = (0..n_rho)
            .map(|i| {
                ((1.0 - (-8.0 * i as f64 / (n_rho - 1) as f64).exp()) / (1.0 - (-8.0f64).exp()))
                    as f32
            })
            .collect();
        let rows: Vec<(Vec<f32>, Vec<f32>, f32)> = rho
            .par_iter()
            .map(|&p| {
                let (s, a) = (p as f64, 1.0 - p as f64);
                let profile: Vec<f32> = radius
                    .iter()
                    .map(|&r| {
                        let r = r as f64;
                        let v = beam_diffusion_ss(s, a, g as f64, eta as f64, r)
                            + beam_diffusion_ms(s, a, g as f64, eta as f64, r);
                        (2.0 * std::f64::consts::PI * r * v) as f32
                    })
                    .collect();
                let mut cdf = vec![0.0f32; n_radius];
                let total = integrate_catmull_rom(&radius, &profile, &mut cdf);
                (profile, cdf, total)
            })
            .collect();
        let mut t = BssrdfTable {
            rho,
            radius,
            profile: Vec::with_capacity(n_rho * n_radius),
            profile_cdf: Vec::with_capacity(n_rho * n_radius),
            rho_eff: Vec::with_capacity(n_rho),
        };
        for (p, c, e) in rows {
            t.profile.extend(p);
            t.profile_cdf.extend(c);
            t.rho_eff.push(e);
        }
        t
    }

    /// The effective albedo (the fraction of light entering a half-space that leaves it) of a
    /// medium of single-scattering albedo `rho`.
    pub fn effective_albedo(&self, rho: f32) -> f32 {
        self.eval(rho, 0.0).1
    }

    /// The single-scattering albedo whose effective albedo is `rho_eff` (inverting the
    /// table), for materials given by their diffuse colour.
    pub fn albedo_for(&self, rho_eff: f32) -> f32 {
        invert_catmull_rom(&self.rho, &self.rho_eff, rho_eff)
    }

    /// Spline interpolation of the profile at (albedo, optical radius): (2π r Sr₁, the
    /// effective albedo).
    fn eval(&self, rho: f32, r_optical: f32) -> (f32, f32) {
        let (Some((ro, rw)), Some((so, sw))) = (
            catmull_rom_weights(&self.rho, rho),
            catmull_rom_weights(&self.radius, r_optical),
        ) else {
            return (0.0, 0.0);
        };
        let n_r = self.radius.len();
        let (mut sr, mut eff) = (0.0f32, 0.0f32);
        for (i, wi) in rw.iter().enumerate() {
            let ri = ro + i as isize;
            if *wi == 0.0 || ri < 0 || ri as usize >= self.rho.len() {
                continue;
            }
            eff += wi * self.rho_eff[ri as usize];
            for (j, wj) in sw.iter().enumerate() {
                let rj = so + j as isize;
                if *wj == 0.0 || rj < 0 || rj as usize >= n_r {
                    continue;
                }
                sr += wi * wj * self.profile[ri as usize * n_r + rj as usize];
            }
        }
        (sr, eff)
    }
}

/// The BSSRDF at one hit: the medium's extinction and albedo per channel, and η.
#[derive(Clone, Copy, Debug)]
pub struct TabulatedBssrdf<'a> {
    /// the profile table
    pub table: &'a BssrdfTable,
    /// σt = σa + σs per channel
    pub sigma_t: [f32; 3],
    /// σs / σt per channel
    pub rho: [f32; 3],
    /// relative index of refraction
    pub eta: f32,
}

impl<'a> TabulatedBssrdf<'a> {
    /// From the medium's coefficients.
    pub fn new(table: &'a BssrdfTable, sigma_a: Rgb, sigma_s: Rgb, eta: f32) -> Self {
        let mut sigma_t = [0.0; 3];
        let mut rho = [0.0; 3];
        for c in 0..3 {
            sigma_t[c] = sigma_a[c] + sigma_s[c];
            rho[c] = if sigma_t[c] > 0.0 {
                sigma_s[c] / sigma_t[c]
            } else {
                0.0
            };
        }
        TabulatedBssrdf {
            table,
            sigma_t,
            rho,
            eta,
        }
    }

    /// The radial profile Sr(r) per channel.
    pub fn sr(&self, r: f32) -> Rgb {
        let mut out = Rgb::BLACK;
        for c in 0..3 {
            let st = self.sigma_t[c];
            let r_opt = r * st;
            let (mut sr, _) = self.table.eval(self.rho[c], r_opt);
            if r_opt != 0.0 {
                sr /= 2.0 * PI * r_opt;
            }
            out[c] = (sr * st * st).max(0.0);
        }
        out
    }

    /// A radius sampled from channel `ch`'s profile, or None (no extinction in it).
    pub fn sample_sr(&self, ch: usize, u: f32) -> Option<f32> {
        let st = self.sigma_t[ch];
        if !(st > 0.0) {
            return None;
        }
        let t = self.table;
        let (x, _, _) = sample_catmull_rom_2d(
            &t.rho,
            &t.radius,
            &t.profile,
            &t.profile_cdf,
            self.rho[ch],
            u,
        )?;
        Some(x / st)
    }

    /// The density (per unit area of the sampling disk) of [`Self::sample_sr`]'s radius `r`
    /// in channel `ch`.
    pub fn pdf_sr(&self, ch: usize, r: f32) -> f32 {
        let st = self.sigma_t[ch];
        let r_opt = r * st;
        let (mut sr, eff) = self.table.eval(self.rho[ch], r_opt);
        if !(eff > 0.0) {
            return 0.0;
        }
        if r_opt != 0.0 {
            sr /= 2.0 * PI * r_opt;
        }
        (sr * st * st / eff).max(0.0)
    }

    /// Density (per unit area) of finding the exit point `pi` (normal `ni`) from `po` with the
    /// local frame (`ss`, `ts`, `ns`): all three projection axes and all channels.
    pub fn pdf_sp(&self, po: Vec3, frame: [Vec3; 3], pi: Vec3, ni: Vec3) -> f32 {
        let d = pi - po;
        let [ss, ts, ns] = frame;
        let dl = [ss.dot(d), ts.dot(d), ns.dot(d)];
        let nl = [ss.dot(ni), ts.dot(ni), ns.dot(ni)];
        let r_proj = [
            (dl[1] * dl[1] + dl[2] * dl[2]).sqrt(),
            (dl[2] * dl[2] + dl[0] * dl[0]).sqrt(),
            (dl[0] * dl[0] + dl[1] * dl[1]).sqrt(),
        ];
        const AXIS_PROB: [f32; 3] = [0.25, 0.25, 0.5];
        let mut pdf = 0.0;
        for axis in 0..3 {
            for ch in 0..3 {
                pdf += self.pdf_sr(ch, r_proj[axis]) * nl[axis].abs() * AXIS_PROB[axis] / 3.0;
            }
        }
        pdf
    }

    /// Sw(ω) for a direction with cosine `cos_theta` to the exit point's normal:
    /// (1 − Fr(cos θ)) / (c π).
    pub fn sw(&self, cos_theta: f32) -> f32 {
        let c = 1.0 - 2.0 * fresnel_moment1(1.0 / self.eta);
        (1.0 - crate::bsdf::fr_dielectric(cos_theta, 1.0, self.eta)) / (c * PI)
    }
}

#[cfg(test)]
mod tests;
