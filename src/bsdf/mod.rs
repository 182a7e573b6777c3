//! BSDFs: a small fixed set of lobes (an `enum`, evaluated with a `match`) in a shading frame.
//!
//! A [`Bsdf`] is a value built on the stack for each hit: the shading frame, the geometric
//! normal and up to [`MAX_LOBES`] lobes. Evaluation follows pbrt-v3's `BSDF` semantics:
//! `f` sums the lobes whose reflection/transmission flag matches the side of the *geometric*
//! normal that the two directions are on, and `sample_f` chooses one matching lobe uniformly,
//! then (for non-specular lobes) averages the pdfs and sums the values of all matching lobes.

pub mod ext;
mod fresnel;
pub mod local;
mod microfacet;

pub use fresnel::{fr_conductor, fr_dielectric, Fresnel};
pub use microfacet::{roughness_to_alpha, TrowbridgeReitz};

use crate::geometry::{vec3, Frame, Vec3, INV_PI};
use crate::sampling::{cosine_hemisphere_pdf, cosine_sample_hemisphere, ONE_MINUS_EPSILON};
use crate::spectrum::Rgb;
use local::*;

/// Lobe flag: reflects.
pub const REFLECTION: u8 = 1;
/// Lobe flag: transmits.
pub const TRANSMISSION: u8 = 2;
/// Lobe flag: diffuse.
pub const DIFFUSE: u8 = 4;
/// Lobe flag: glossy.
pub const GLOSSY: u8 = 8;
/// Lobe flag: specular (a Dirac delta).
pub const SPECULAR: u8 = 16;
/// All lobes.
pub const ALL: u8 = REFLECTION | TRANSMISSION | DIFFUSE | GLOSSY | SPECULAR;
/// Marks, in [`Lobe::kind_flags`], the kinds that [`Lobe::is_composite`] names (never in a
/// lobe's flags).
const COMPOSITE: u8 = 0x80;

/// Most lobes one BSDF holds (pbrt-v3's limit).
pub const MAX_LOBES: usize = 8;

/// Which quantity a path carries: radiance (camera paths) or importance (photons).
/// Refraction scales radiance by η² but not importance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TransportMode {
    /// camera paths
    #[default]
    Radiance,
    /// light paths
    Importance,
}

/// One scattering lobe, in the local shading frame.
///
/// With a tag byte of its own (`repr(u8)`): in the default layout the variant was encoded in
/// a niche of one variant's fields, which took several instructions to decode at every
/// `kind_flags` look-up of the loops over a BSDF's lobes; the byte makes a lobe 72
/// bytes instead of 64 and the Cornell box's 2-spp path-traced frame 0.6 % fewer
/// instructions (coffee's SPPM frame 0.35 %).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(u8)]
pub enum Lobe {
    /// ideal diffuse reflection
    Lambertian {
        /// reflectance
        r: Rgb,
    },
    /// ideal diffuse transmission
    LambertianTransmission {
        /// transmittance
        t: Rgb,
    },
    /// Oren–Nayar rough diffuse reflection
    OrenNayar {
        /// reflectance
        r: Rgb,
        /// A coefficient
        a: f32,
        /// B coefficient
        b: f32,
    },
    /// mirror reflection
    SpecularReflection {
        /// scale
        r: Rgb,
        /// Fresnel term
        fresnel: Fresnel,
    },
    /// ideal refraction
    SpecularTransmission {
        /// scale
        t: Rgb,
        /// η above the surface (the side the normal points to)
        eta_a: f32,
        /// η below
        eta_b: f32,
    },
    /// reflection and refraction of a smooth dielectric, chosen by Fresnel
    FresnelSpecular {
        /// reflection scale
        r: Rgb,
        /// transmission scale
        t: Rgb,
        /// η above
        eta_a: f32,
        /// η below
        eta_b: f32,
    },
    /// Torrance–Sparrow reflection with a Trowbridge–Reitz distribution
    MicrofacetReflection {
        /// scale
        r: Rgb,
        /// distribution
        distrib: TrowbridgeReitz,
        /// Fresnel term
        fresnel: Fresnel,
    },
    /// Ashikhmin–Shirley diffuse substrate under a glossy coat (pbrt's `substrate`)
    FresnelBlend {
        /// diffuse reflectance
        rd: Rgb,
        /// specular reflectance at normal incidence
        rs: Rgb,
        /// distribution
        distrib: TrowbridgeReitz,
    },
    /// pbrt-v3's Disney BSDF (several weighted lobes, evaluated together)
    Disney(DisneyLobe),
    /// pbrt-v3's hair BSDF (d'Eon / Chiang et al.)
    Hair {
        /// offset across the fibre, in [−1, 1]
        h: f32,
        /// index of refraction of the fibre
        eta: f32,
        /// absorption coefficient
        sigma_a: Rgb,
        /// longitudinal roughness
        beta_m: f32,
        /// azimuthal roughness
        beta_n: f32,
        /// scale tilt (degrees)
        alpha: f32,
    },
    /// a measured Fourier BSDF (pbrt-v3 `.bsdf` file)
    Fourier {
        /// the table (loaded once per scene, alive for the program)
        table: &'static ext::fourier::FourierTable,
    },
    /// where subsurface light leaves a translucent object: (1 − Fr(cos θi)) / (c π) times
    /// `scale` (η² for radiance), sampled like a Lambertian lobe
    SubsurfaceExit {
        /// relative index of refraction of the object
        eta: f32,
        /// 1 / (c π), c = 1 − 2 FM1(1/η)
        inv_c_pi: f32,
        /// η² for radiance, 1 for importance (and a `mix` weight)
        scale: Rgb,
    },
    /// rough dielectric transmission (Walter et al. 2007)
    MicrofacetTransmission {
        /// scale
        t: Rgb,
        /// distribution
        distrib: TrowbridgeReitz,
        /// η above
        eta_a: f32,
        /// η below
        eta_b: f32,
    },
}

/// The parameters of a [`Lobe::Disney`], evaluated from the material's textures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisneyLobe {
    /// base colour
    pub color: Rgb,
    /// metallic, η, roughness, specular tint, anisotropic, sheen, sheen tint, clearcoat,
    /// clearcoat gloss, specular transmission, flatness, diffuse transmission
    pub v: [f32; 12],
    /// thin surface
    pub thin: bool,
}

impl DisneyLobe {
    fn params(&self) -> ext::disney::DisneyParams {
        let v = &self.v;
        ext::disney::DisneyParams {
            color: self.color.to_array(),
            metallic: v[0],
            eta: v[1],
            roughness: v[2],
            specular_tint: v[3],
            anisotropic: v[4],
            sheen: v[5],
            sheen_tint: v[6],
            clearcoat: v[7],
            clearcoat_gloss: v[8],
            spec_trans: v[9],
            scatter_distance: [0.0; 3],
            thin: self.thin,
            flatness: v[10],
            diff_trans: v[11],
        }
    }
}

fn ext_mode(m: TransportMode) -> ext::common::TransportMode {
    match m {
        TransportMode::Radiance => ext::common::TransportMode::Radiance,
        TransportMode::Importance => ext::common::TransportMode::Importance,
    }
}

/// The models of [`ext`] behind one interface.
enum ExtModel {
    Disney(ext::disney::DisneyBsdf),
    Hair(ext::hair::HairBsdf),
    Fourier(ext::fourier::FourierBsdf<'static>),
}

impl ExtModel {
    fn f(&self, wo: Vec3, wi: Vec3) -> Rgb {
        let (o, i) = (wo.to_array(), wi.to_array());
        Rgb::from_array(match self {
            ExtModel::Disney(b) => b.f(o, i),
            ExtModel::Hair(b) => b.f(o, i),
            ExtModel::Fourier(b) => b.f(o, i),
        })
    }
    fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (o, i) = (wo.to_array(), wi.to_array());
        match self {
            ExtModel::Disney(b) => b.pdf(o, i),
            ExtModel::Hair(b) => b.pdf(o, i),
            ExtModel::Fourier(b) => b.pdf(o, i),
        }
    }
    fn sample(&self, wo: Vec3, u: [f32; 2]) -> Option<LocalSample> {
        let o = wo.to_array();
        let s = match self {
            ExtModel::Disney(b) => b.sample(o, u),
            ExtModel::Hair(b) => b.sample(o, u),
            ExtModel::Fourier(b) => b.sample(o, u),
        }?;
        Some(LocalSample {
            f: Rgb::from_array(s.f),
            wi: Vec3::from_array(s.wi),
            pdf: s.pdf,
            flags: s.flags,
        })
    }
}

/// A sampled direction whose value and density may still be pending (see [`BsdfRef::draw`]).
#[derive(Clone, Copy, Debug)]
pub struct DrawnSample {
    /// world-space incident direction (that of the finished sample)
    pub wi: Vec3,
    /// flags of the lobe that was sampled
    pub flags: u8,
    wo: Vec3,
    ci: u32,
    matching: u32,
    draw: Draw,
}

impl DrawnSample {
    /// True when the sampled lobe is a delta.
    pub fn is_specular(&self) -> bool {
        self.flags & SPECULAR != 0
    }
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// BSDF value (already including Fresnel, no cosine)
    pub f: Rgb,
    /// world-space incident direction
    pub wi: Vec3,
    /// density (solid angle; 1-ish for specular lobes, meaning a discrete choice)
    pub pdf: f32,
    /// flags of the lobe that was sampled
    pub flags: u8,
}

impl BsdfSample {
    /// True when the sampled lobe is a delta.
    pub fn is_specular(&self) -> bool {
        self.flags & SPECULAR != 0
    }
}

#[derive(Clone, Copy, Debug)]
struct LocalSample {
    f: Rgb,
    wi: Vec3,
    pdf: f32,
    flags: u8,
}

/// A lobe's sampled direction (see [`Lobe::draw`]): with its value and density, or with them
/// still to be computed (`wh`: the microfacet normal, for lobes whose density needs it).
#[derive(Clone, Copy, Debug)]
enum Draw {
    Done(LocalSample),
    Pending { wi: Vec3, wh: Vec3 },
}

impl Draw {
    fn wi(&self) -> Vec3 {
        match self {
            Draw::Done(s) => s.wi,
            Draw::Pending { wi, .. } => *wi,
        }
    }
}

impl Lobe {
    /// The lobe's flags.
    #[inline]
    pub fn flags(&self) -> u8 {
        match self.kind_flags() {
            0 => self.disney_flags(),
            k => k & ALL,
        }
    }

    /// The flags every lobe of this kind has, with [`COMPOSITE`] set for the kinds that
    /// [`Self::matches`] treats as composite; 0 for a Disney lobe, whose parameters decide
    /// its flags. Constants only, so that the match compiles to a table look-up: the hot
    /// loops over a BSDF's lobes ask every lobe for its flags, and a jump per lobe (or a
    /// call, which the Disney arm had in every `flags`) was 2–3 % of a path tracer's
    /// instructions.
    #[inline(always)]
    fn kind_flags(&self) -> u8 {
        match self {
            Lobe::Lambertian { .. } | Lobe::OrenNayar { .. } | Lobe::SubsurfaceExit { .. } => {
                REFLECTION | DIFFUSE
            }
            Lobe::LambertianTransmission { .. } => TRANSMISSION | DIFFUSE,
            Lobe::SpecularReflection { .. } => REFLECTION | SPECULAR,
            Lobe::SpecularTransmission { .. } => TRANSMISSION | SPECULAR,
            Lobe::FresnelSpecular { .. } => REFLECTION | TRANSMISSION | SPECULAR,
            Lobe::MicrofacetReflection { .. } | Lobe::FresnelBlend { .. } => REFLECTION | GLOSSY,
            Lobe::MicrofacetTransmission { .. } => TRANSMISSION | GLOSSY,
            Lobe::Disney(_) => 0,
            Lobe::Hair { .. } | Lobe::Fourier { .. } => {
                REFLECTION | TRANSMISSION | GLOSSY | COMPOSITE
            }
        }
    }

    /// A Disney lobe's flags (0 for any other lobe).
    #[cold]
    fn disney_flags(&self) -> u8 {
        match self {
            Lobe::Disney(d) => disney_flags(d),
            _ => 0,
        }
    }

    /// A reflection lobe whose dielectric Fresnel factor is zero at every angle (the same η
    /// on both sides, e.g. `uber` or rough `glass` of index 1, up to rounding): it adds
    /// nothing, but it would take its share of the BSDF samples (and, in SPPM, end the
    /// photons that chose it), so a BSDF leaves it out; the image is the same, with less
    /// noise.
    #[inline]
    pub fn reflects_nothing(&self) -> bool {
        match self {
            Lobe::SpecularReflection { fresnel, .. }
            | Lobe::MicrofacetReflection { fresnel, .. } => {
                matches!(fresnel, Fresnel::Dielectric { eta_i, eta_t } if eta_i == eta_t)
            }
            _ => false,
        }
    }

    /// A model of several lobes evaluated together (their flags are a union).
    #[inline]
    fn is_composite(&self) -> bool {
        matches!(
            self,
            Lobe::Disney(_) | Lobe::Hair { .. } | Lobe::Fourier { .. }
        )
    }

    #[inline]
    fn ext_model(&self, mode: TransportMode) -> Option<ExtModel> {
        if !self.is_composite() {
            return None;
        }
        self.build_ext_model(mode)
    }

    #[cold]
    #[inline(never)]
    fn build_ext_model(&self, mode: TransportMode) -> Option<ExtModel> {
        match *self {
            Lobe::Disney(d) => Some(ExtModel::Disney(ext::disney::DisneyBsdf::with_mode(
                &d.params(),
                ext_mode(mode),
            ))),
            Lobe::Hair {
                h,
                eta,
                sigma_a,
                beta_m,
                beta_n,
                alpha,
            } => Some(ExtModel::Hair(ext::hair::HairBsdf::new(
                h,
                eta,
                sigma_a.to_array(),
                beta_m,
                beta_n,
                alpha,
            ))),
            Lobe::Fourier { table } => {
                let mut b = ext::fourier::FourierBsdf::new(table);
                b.mode = ext_mode(mode);
                Some(ExtModel::Fourier(b))
            }
            _ => None,
        }
    }

    /// True when all of this lobe's flags are in `flags` (for a composite model: when it has
    /// a part of a requested type, on a requested side).
    #[inline]
    pub fn matches(&self, flags: u8) -> bool {
        let k = self.kind_flags();
        if k != 0 && k & COMPOSITE == 0 {
            return k & flags == k;
        }
        let f = self.flags();
        let types = DIFFUSE | GLOSSY | SPECULAR;
        let sides = REFLECTION | TRANSMISSION;
        f & flags & types != 0 && f & flags & sides != 0 && f & SPECULAR & !flags == 0
    }

    /// Scale the lobe's colour by `s` (how `mix` materials weight their parts).
    pub fn scaled(mut self, s: Rgb) -> Lobe {
        match &mut self {
            Lobe::Lambertian { r }
            | Lobe::OrenNayar { r, .. }
            | Lobe::SubsurfaceExit { scale: r, .. }
            | Lobe::SpecularReflection { r, .. }
            | Lobe::MicrofacetReflection { r, .. } => *r *= s,
            Lobe::LambertianTransmission { t }
            | Lobe::SpecularTransmission { t, .. }
            | Lobe::MicrofacetTransmission { t, .. } => *t *= s,
            Lobe::FresnelSpecular { r, t, .. } => {
                *r *= s;
                *t *= s;
            }
            Lobe::FresnelBlend { rd, rs, .. } => {
                *rd *= s;
                *rs *= s;
            }
            // Composite models have no single scale factor; a mix keeps them unscaled.
            Lobe::Disney(_) | Lobe::Hair { .. } | Lobe::Fourier { .. } => {}
        }
        self
    }

    /// BSDF value for local directions.
    pub fn f(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        if let Some(m) = self.ext_model(mode) {
            return m.f(wo, wi);
        }
        match *self {
            Lobe::Disney(_) | Lobe::Hair { .. } | Lobe::Fourier { .. } => Rgb::BLACK,
            Lobe::Lambertian { r } => r * INV_PI,
            Lobe::SubsurfaceExit {
                eta,
                inv_c_pi,
                scale,
            } => scale * ((1.0 - fr_dielectric(cos_theta(wi), 1.0, eta)) * inv_c_pi),
            Lobe::LambertianTransmission { t } => t * INV_PI,
            Lobe::OrenNayar { r, a, b } => {
                let sin_i = sin_theta(wi);
                let sin_o = sin_theta(wo);
                let mut max_cos = 0.0;
                if sin_i > 1e-4 && sin_o > 1e-4 {
                    let d_cos = cos_phi(wi) * cos_phi(wo) + sin_phi(wi) * sin_phi(wo);
                    max_cos = d_cos.max(0.0);
                }
                let (sin_alpha, tan_beta) = if abs_cos_theta(wi) > abs_cos_theta(wo) {
                    (sin_o, sin_i / abs_cos_theta(wi))
                } else {
                    (sin_i, sin_o / abs_cos_theta(wo))
                };
                r * (INV_PI * (a + b * max_cos * sin_alpha * tan_beta))
            }
            Lobe::SpecularReflection { .. }
            | Lobe::SpecularTransmission { .. }
            | Lobe::FresnelSpecular { .. } => Rgb::BLACK,
            Lobe::MicrofacetReflection {
                r,
                distrib,
                fresnel,
            } => {
                let cos_o = abs_cos_theta(wo);
                let cos_i = abs_cos_theta(wi);
                let wh = wi + wo;
                if cos_i == 0.0 || cos_o == 0.0 || wh.length_squared() == 0.0 {
                    return Rgb::BLACK;
                }
                let wh = wh.normalize();
                let f = fresnel.evaluate(wi.dot(wh.face_forward(NZ)));
                r * f * (distrib.d(wh) * distrib.g(wo, wi) / (4.0 * cos_i * cos_o))
            }
            Lobe::FresnelBlend { rd, rs, distrib } => {
                let wh = (wi + wo).normalize();
                fresnel_blend_f(rd, rs, wo, wi, wh, || distrib.d(wh))
            }
            Lobe::MicrofacetTransmission {
                t,
                distrib,
                eta_a,
                eta_b,
            } => {
                if same_hemisphere(wo, wi) {
                    return Rgb::BLACK;
                }
                let cos_o = cos_theta(wo);
                let cos_i = cos_theta(wi);
                if cos_i == 0.0 || cos_o == 0.0 {
                    return Rgb::BLACK;
                }
                let eta = if cos_o > 0.0 {
                    eta_b / eta_a
                } else {
                    eta_a / eta_b
                };
                let Some(wh) = refraction_half_vector(wo, wi, eta) else {
                    return Rgb::BLACK;
                };
                let fr = fr_dielectric(wo.dot(wh), eta_a, eta_b);
                let sqrt_denom = wo.dot(wh) + eta * wi.dot(wh);
                let factor = if mode == TransportMode::Radiance {
                    1.0 / eta
                } else {
                    1.0
                };
                let v = distrib.d(wh)
                    * distrib.g(wo, wi)
                    * eta
                    * eta
                    * wi.abs_dot(wh)
                    * wo.abs_dot(wh)
                    * factor
                    * factor
                    / (cos_i * cos_o * sqrt_denom * sqrt_denom);
                t * (1.0 - fr) * v.abs()
            }
        }
    }

    /// [`Self::f`] and [`Self::pdf`] together: Ashikhmin–Shirley's lobe finds the half vector
    /// and its density D once for both, by the same operations in the same order, so the two
    /// values are those of the separate calls bit for bit (tested). The other lobes evaluate
    /// the two apart (for the microfacet reflection, the compiler already shares the half
    /// vector when both are inlined: fusing it by hand took more instructions, not fewer).
    #[inline]
    pub fn f_pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> (Rgb, f32) {
        match *self {
            Lobe::FresnelBlend { rd, rs, distrib } => {
                let wh = (wi + wo).normalize();
                let d = distrib.d(wh);
                let f = fresnel_blend_f(rd, rs, wo, wi, wh, || d);
                let pdf = fresnel_blend_pdf(wo, wi, wh, || distrib.pdf_of_d(wo, wh, d));
                (f, pdf)
            }
            // The most common lobe, here rather than through the calls of `f` and `pdf`
            // (whose matches over every lobe are not inlined): the same values.
            Lobe::Lambertian { r } => (r * INV_PI, lambertian_pdf(wo, wi)),
            _ => (self.f(wo, wi, mode), self.pdf(wo, wi)),
        }
    }

    /// Density of [`Self::sample`] for local directions.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if let Some(m) = self.ext_model(TransportMode::Radiance) {
            return m.pdf(wo, wi);
        }
        match *self {
            Lobe::Disney(_) | Lobe::Hair { .. } | Lobe::Fourier { .. } => 0.0,
            Lobe::Lambertian { .. } | Lobe::OrenNayar { .. } | Lobe::SubsurfaceExit { .. } => {
                lambertian_pdf(wo, wi)
            }
            Lobe::LambertianTransmission { .. } => {
                if same_hemisphere(wo, wi) {
                    0.0
                } else {
                    abs_cos_theta(wi) * INV_PI
                }
            }
            Lobe::SpecularReflection { .. }
            | Lobe::SpecularTransmission { .. }
            | Lobe::FresnelSpecular { .. } => 0.0,
            Lobe::FresnelBlend { distrib, .. } => {
                let wh = (wo + wi).normalize();
                fresnel_blend_pdf(wo, wi, wh, || distrib.pdf(wo, wh))
            }
            Lobe::MicrofacetReflection { distrib, .. } => {
                if !same_hemisphere(wo, wi) {
                    return 0.0;
                }
                let wh = (wo + wi).normalize();
                if wh.length_squared() == 0.0 {
                    return 0.0;
                }
                let d = 4.0 * wo.dot(wh);
                if d == 0.0 {
                    return 0.0;
                }
                (distrib.pdf(wo, wh) / d).abs()
            }
            Lobe::MicrofacetTransmission {
                distrib,
                eta_a,
                eta_b,
                ..
            } => {
                if same_hemisphere(wo, wi) {
                    return 0.0;
                }
                let eta = if cos_theta(wo) > 0.0 {
                    eta_b / eta_a
                } else {
                    eta_a / eta_b
                };
                let Some(wh) = refraction_half_vector(wo, wi, eta) else {
                    return 0.0;
                };
                let sqrt_denom = wo.dot(wh) + eta * wi.dot(wh);
                let dwh_dwi = ((eta * eta * wi.dot(wh)) / (sqrt_denom * sqrt_denom)).abs();
                distrib.pdf(wo, wh) * dwh_dwi
            }
        }
    }

    /// An upper bound of [`Self::pdf`]`(wo, wi)` over every `wi`, for a local `wo` with
    /// `|cos θo| = abs_cos_o`, all of `wo` it depends on (infinite for the lobes
    /// without one: transmission through a rough interface, where refraction concentrates
    /// the density, and the composite models). A glossy lobe samples visible normals, whose
    /// density is `D(ωh) G1(ωo) / (4 |cos θo|)` (see [`TrowbridgeReitz::pdf_of_d`]), at most
    /// `D_max / (4 |cos θo|)`.
    pub fn pdf_bound(&self, abs_cos_o: f32) -> f32 {
        let glossy = |distrib: &TrowbridgeReitz| distrib.d_max() / (4.0 * abs_cos_o);
        match self {
            Lobe::Lambertian { .. }
            | Lobe::OrenNayar { .. }
            | Lobe::SubsurfaceExit { .. }
            | Lobe::LambertianTransmission { .. } => INV_PI,
            Lobe::SpecularReflection { .. }
            | Lobe::SpecularTransmission { .. }
            | Lobe::FresnelSpecular { .. } => 0.0,
            Lobe::MicrofacetReflection { distrib, .. } => glossy(distrib),
            Lobe::FresnelBlend { distrib, .. } => 0.5 * (INV_PI + glossy(distrib)),
            Lobe::MicrofacetTransmission { .. }
            | Lobe::Disney(_)
            | Lobe::Hair { .. }
            | Lobe::Fourier { .. } => f32::INFINITY,
        }
    }

    /// The value and density of a drawn direction (what [`Self::draw`] left pending).
    #[inline]
    fn settle(&self, wo: Vec3, d: Draw, mode: TransportMode) -> LocalSample {
        let (wi, wh) = match d {
            Draw::Done(s) => return s,
            Draw::Pending { wi, wh } => (wi, wh),
        };
        let (f, pdf) = match *self {
            // As in `f_pdf`: the most common lobe without the call of `f`.
            Lobe::Lambertian { r } => (r * INV_PI, cosine_hemisphere_pdf(wi.z.abs())),
            Lobe::OrenNayar { .. }
            | Lobe::SubsurfaceExit { .. }
            | Lobe::LambertianTransmission { .. } => {
                (self.f(wo, wi, mode), cosine_hemisphere_pdf(wi.z.abs()))
            }
            Lobe::MicrofacetReflection { distrib, .. } => (
                self.f(wo, wi, mode),
                distrib.pdf(wo, wh) / (4.0 * wo.dot(wh)),
            ),
            _ => self.f_pdf(wo, wi, mode),
        };
        LocalSample {
            f,
            wi,
            pdf,
            flags: self.flags(),
        }
    }

    /// A sampled direction: complete for specular lobes and composite models, whose value
    /// comes with the direction; pending for the others, whose value and density
    /// [`Self::settle`] computes (so that a caller can first see whether the direction
    /// matters at all).
    ///
    /// Forced inline (into [`BsdfRef::draw`]): returned through memory, the caller's copy of
    /// the draw read back in wider pieces than this wrote it, a store-forwarding stall per
    /// sample (an eighth of the path tracer's own samples on the Cornell box).
    #[inline(always)]
    fn draw(&self, wo: Vec3, u: [f32; 2], mode: TransportMode) -> Option<Draw> {
        if let Some(m) = self.ext_model(mode) {
            return m.sample(wo, u).map(Draw::Done);
        }
        let pending = |wi: Vec3| Some(Draw::Pending { wi, wh: Vec3::ZERO });
        let done = |s: LocalSample| Some(Draw::Done(s));
        match *self {
            Lobe::Disney(_) | Lobe::Hair { .. } | Lobe::Fourier { .. } => None,
            Lobe::Lambertian { .. } | Lobe::OrenNayar { .. } | Lobe::SubsurfaceExit { .. } => {
                let mut wi = cosine_sample_hemisphere(u);
                if wo.z < 0.0 {
                    wi.z = -wi.z;
                }
                pending(wi)
            }
            Lobe::LambertianTransmission { .. } => {
                let mut wi = cosine_sample_hemisphere(u);
                if wo.z > 0.0 {
                    wi.z = -wi.z;
                }
                pending(wi)
            }
            Lobe::SpecularReflection { r, fresnel } => {
                let wi = vec3(-wo.x, -wo.y, wo.z);
                let c = abs_cos_theta(wi);
                if c == 0.0 {
                    return None;
                }
                done(LocalSample {
                    f: fresnel.evaluate(cos_theta(wi)) * r / c,
                    wi,
                    pdf: 1.0,
                    flags: self.flags(),
                })
            }
            Lobe::SpecularTransmission { t, eta_a, eta_b } => {
                let (wi, ft) = specular_refract(wo, t, eta_a, eta_b, mode)?;
                done(LocalSample {
                    f: ft,
                    wi,
                    pdf: 1.0,
                    flags: self.flags(),
                })
            }
            Lobe::FresnelSpecular { r, t, eta_a, eta_b } => {
                let f = fr_dielectric(cos_theta(wo), eta_a, eta_b);
                if u[0] < f {
                    let wi = vec3(-wo.x, -wo.y, wo.z);
                    let c = abs_cos_theta(wi);
                    if c == 0.0 {
                        return None;
                    }
                    done(LocalSample {
                        f: r * (f / c),
                        wi,
                        pdf: f,
                        flags: REFLECTION | SPECULAR,
                    })
                } else {
                    // specular_refract includes (1 − F); the pdf of this branch is 1 − F too.
                    let (wi, ft) = specular_refract(wo, t, eta_a, eta_b, mode)?;
                    done(LocalSample {
                        f: ft,
                        wi,
                        pdf: 1.0 - f,
                        flags: TRANSMISSION | SPECULAR,
                    })
                }
            }
            Lobe::MicrofacetReflection { distrib, .. } => {
                if wo.z == 0.0 {
                    return None;
                }
                let wh = distrib.sample_wh(wo, u);
                if wo.dot(wh) < 0.0 {
                    return None;
                }
                let wi = reflect(wo, wh);
                if !same_hemisphere(wo, wi) {
                    return None;
                }
                Some(Draw::Pending { wi, wh })
            }
            Lobe::FresnelBlend { distrib, .. } => {
                let wi = if u[0] < 0.5 {
                    let u = [(2.0 * u[0]).min(ONE_MINUS_EPSILON), u[1]];
                    let mut wi = cosine_sample_hemisphere(u);
                    if wo.z < 0.0 {
                        wi.z = -wi.z;
                    }
                    wi
                } else {
                    let u = [(2.0 * (u[0] - 0.5)).min(ONE_MINUS_EPSILON), u[1]];
                    let wh = distrib.sample_wh(wo, u);
                    let wi = reflect(wo, wh);
                    if !same_hemisphere(wo, wi) {
                        return None;
                    }
                    wi
                };
                pending(wi)
            }
            Lobe::MicrofacetTransmission {
                distrib,
                eta_a,
                eta_b,
                ..
            } => {
                if wo.z == 0.0 {
                    return None;
                }
                let wh = distrib.sample_wh(wo, u);
                if wo.dot(wh) < 0.0 {
                    return None;
                }
                let eta = if cos_theta(wo) > 0.0 {
                    eta_a / eta_b
                } else {
                    eta_b / eta_a
                };
                let wi = refract(wo, wh, eta)?;
                pending(wi)
            }
        }
    }
}

/// The microfacet normal (facing +z) that refracts `wo` into `wi` for relative index
/// `eta` = η(wi side)/η(wo side); `None` when that microfacet would face away from either
/// direction (a configuration no microfacet can produce).
#[inline]
fn refraction_half_vector(wo: Vec3, wi: Vec3, eta: f32) -> Option<Vec3> {
    let wh = (wo + wi * eta).normalize();
    if wh.length_squared() == 0.0 {
        return None;
    }
    let wh = wh.face_forward(NZ);
    if wh.dot(wo) * cos_theta(wo) <= 0.0 || wh.dot(wi) * cos_theta(wi) <= 0.0 {
        return None;
    }
    Some(wh)
}

/// Ideal refraction of `wo` with transmission scale `t`: (wi, f).
fn specular_refract(
    wo: Vec3,
    t: Rgb,
    eta_a: f32,
    eta_b: f32,
    mode: TransportMode,
) -> Option<(Vec3, Rgb)> {
    let entering = cos_theta(wo) > 0.0;
    let (eta_i, eta_t) = if entering {
        (eta_a, eta_b)
    } else {
        (eta_b, eta_a)
    };
    let wi = refract(wo, NZ.face_forward(wo), eta_i / eta_t)?;
    let c = abs_cos_theta(wi);
    if c == 0.0 {
        return None;
    }
    let mut ft = t * (1.0 - fr_dielectric(cos_theta(wi), eta_a, eta_b));
    if mode == TransportMode::Radiance {
        ft *= (eta_i * eta_i) / (eta_t * eta_t);
    }
    Some((wi, ft / c))
}

/// Ashikhmin–Shirley's value for `wo`, `wi` with half vector `wh = (wi + wo).normalize()`
/// (zero where they cancel), with `d()` the microfacet density of `wh` (called only where
/// the glossy term is needed): [`Lobe::f`] and [`Lobe::f_pdf`] share it.
#[inline(always)]
fn fresnel_blend_f(rd: Rgb, rs: Rgb, wo: Vec3, wi: Vec3, wh: Vec3, d: impl FnOnce() -> f32) -> Rgb {
    let pow5 = |v: f32| (v * v) * (v * v) * v;
    let ci = abs_cos_theta(wi);
    let co = abs_cos_theta(wo);
    let diffuse = rd
        * (Rgb::WHITE - rs)
        * (28.0 / (23.0 * std::f32::consts::PI)
            * (1.0 - pow5(1.0 - 0.5 * ci))
            * (1.0 - pow5(1.0 - 0.5 * co)));
    if wh.length_squared() == 0.0 {
        return Rgb::BLACK;
    }
    let denom = 4.0 * wi.abs_dot(wh) * ci.max(co);
    if denom == 0.0 {
        return diffuse;
    }
    let schlick = rs + (Rgb::WHITE - rs) * pow5(1.0 - wi.dot(wh));
    diffuse + schlick * (d() / denom)
}

/// Ashikhmin–Shirley's sampling density for `wo`, `wi` with half vector `wh` (as for
/// [`fresnel_blend_f`]), with `spec_pdf()` the microfacet density of `wh` seen from `wo`
/// (called only where it is needed): [`Lobe::pdf`] and [`Lobe::f_pdf`] share it.
#[inline(always)]
fn fresnel_blend_pdf(wo: Vec3, wi: Vec3, wh: Vec3, spec_pdf: impl FnOnce() -> f32) -> f32 {
    if !same_hemisphere(wo, wi) || wh.length_squared() == 0.0 {
        return 0.0;
    }
    let spec = spec_pdf() / (4.0 * wo.dot(wh));
    0.5 * (abs_cos_theta(wi) * INV_PI + spec.abs())
}

/// The geometry a BSDF is evaluated in.
#[derive(Clone, Copy, Debug, Default)]
pub struct BsdfFrame {
    /// shading frame (x = ss, y = ts, z = ns)
    pub frame: Frame,
    /// geometric normal
    pub ng: Vec3,
}

/// A BSDF: lobes in a frame.
#[derive(Clone, Copy, Debug)]
pub struct Bsdf {
    /// frame
    pub geo: BsdfFrame,
    /// transport mode the lobes were built for
    pub mode: TransportMode,
    /// relative index of refraction (inside over outside; 1 for opaque surfaces), which the
    /// path tracer's Russian roulette divides out
    pub eta: f32,
    lobes: [Lobe; MAX_LOBES],
    n: u8,
}

const EMPTY_LOBE: Lobe = Lobe::Lambertian { r: Rgb::BLACK };

/// A BSDF's lobes and relative index of refraction without its frame: what a material
/// whose parameters are all constant has at every hit, found once ([`Bsdf::fixed_lobes`])
/// and copied into each hit's BSDF ([`Bsdf::set_lobes`]).
#[derive(Clone, Debug)]
pub struct FixedLobes {
    eta: f32,
    lobes: [Lobe; MAX_LOBES],
    n: u8,
}

impl Bsdf {
    /// An empty BSDF at a surface with shading normal `ns`, tangent `ss` and normal `ng`.
    pub fn new(ns: Vec3, ss: Vec3, ng: Vec3, mode: TransportMode) -> Bsdf {
        let frame = Frame {
            x: ss,
            y: ns.cross_fast(ss),
            z: ns,
        };
        Bsdf {
            geo: BsdfFrame { frame, ng },
            mode,
            eta: 1.0,
            lobes: [EMPTY_LOBE; MAX_LOBES],
            n: 0,
        }
    }

    /// An empty BSDF to build into (see [`Bsdf::reset`]).
    pub fn empty(mode: TransportMode) -> Bsdf {
        Bsdf::new(
            vec3(0.0, 0.0, 1.0),
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 0.0, 1.0),
            mode,
        )
    }

    /// Its lobes and η without its frame (see [`FixedLobes`]).
    pub fn fixed_lobes(&self) -> FixedLobes {
        FixedLobes {
            eta: self.eta,
            lobes: self.lobes,
            n: self.n,
        }
    }

    /// Replace the lobes and η with `f`'s (the frame and the mode stay).
    #[inline]
    pub fn set_lobes(&mut self, f: &FixedLobes) {
        let n = f.n as usize;
        self.lobes[..n].copy_from_slice(&f.lobes[..n]);
        self.n = f.n;
        self.eta = f.eta;
    }

    /// Add a lobe (ignored beyond [`MAX_LOBES`], and when it reflects nothing: see
    /// [`Lobe::reflects_nothing`]).
    pub fn add(&mut self, lobe: Lobe) {
        if lobe.reflects_nothing() {
            return;
        }
        if (self.n as usize) < MAX_LOBES {
            self.lobes[self.n as usize] = lobe;
            self.n += 1;
        }
    }

    /// Remove all lobes (keeping the frame).
    pub fn clear_lobes(&mut self) {
        self.n = 0;
    }

    /// Start over at another surface: new frame, no lobes, η = 1.
    #[inline]
    pub fn reset(&mut self, ns: Vec3, ss: Vec3, ng: Vec3, mode: TransportMode) {
        self.geo = BsdfFrame {
            frame: Frame {
                x: ss,
                y: ns.cross_fast(ss),
                z: ns,
            },
            ng,
        };
        self.mode = mode;
        self.eta = 1.0;
        self.n = 0;
    }

    /// Scale every lobe's colour by `s`.
    pub fn scale_lobes(&mut self, s: Rgb) {
        for l in &mut self.lobes[..self.n as usize] {
            *l = l.scaled(s);
        }
    }

    /// The lobes.
    pub fn lobes(&self) -> &[Lobe] {
        &self.lobes[..self.n as usize]
    }

    /// A borrowed view.
    #[inline]
    pub fn view(&self) -> BsdfRef<'_> {
        BsdfRef {
            geo: &self.geo,
            lobes: self.lobes(),
            mode: self.mode,
        }
    }

    /// See [`BsdfRef::f`].
    #[inline]
    pub fn f(&self, wo: Vec3, wi: Vec3) -> Rgb {
        self.view().f(wo, wi, ALL)
    }
    /// See [`BsdfRef::pdf`].
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.view().pdf(wo, wi, ALL)
    }
    /// See [`BsdfRef::sample_f`].
    #[inline(always)]
    pub fn sample_f(&self, wo: Vec3, u: [f32; 2]) -> Option<BsdfSample> {
        self.view().sample_f(wo, u, ALL)
    }
    /// See [`BsdfRef::num_components`].
    #[inline]
    pub fn num_components(&self, flags: u8) -> usize {
        self.view().num_components(flags)
    }

    /// True when some lobe matches `flags` (`num_components(flags) > 0`, stopping at the
    /// first).
    #[inline]
    pub fn has_component(&self, flags: u8) -> bool {
        self.lobes().iter().any(|l| l.matches(flags))
    }
}

/// Whether a pair of directions is a reflection or a transmission, by the geometric normal
/// and by the shading normal.
///
/// pbrt-v3 decides by the geometric normal alone and lets each lobe evaluate whatever the
/// shading frame says, so where the two normals disagree a Lambertian lobe returns R/π for a
/// direction below its shading hemisphere, which its sampling never produces: light sampling
/// (and MIS) then adds energy there that BSDF sampling does not see, and a white diffuse
/// surface with shading normals reflects more than it receives. Here a lobe that reflects
/// (or transmits) contributes only when both normals agree that the pair reflects (or
/// transmits), so every lobe's value vanishes wherever its sampling cannot go. Models that
/// scatter to both sides in their own frame (hair, Fourier, thin Disney) keep the geometric
/// test alone.
#[derive(Clone, Copy, Debug)]
struct Side {
    reflect: bool,
    shading_reflect: bool,
}

impl Side {
    #[inline(always)]
    fn admits(self, l: &Lobe) -> bool {
        self.admits_flags(l.flags())
    }

    /// [`Self::admits`] for a lobe's flags.
    #[inline(always)]
    fn admits_flags(self, lf: u8) -> bool {
        let both = REFLECTION | TRANSMISSION;
        if lf & both != both && self.reflect != self.shading_reflect {
            return false;
        }
        (self.reflect && lf & REFLECTION != 0) || (!self.reflect && lf & TRANSMISSION != 0)
    }
}

/// A BSDF whose lobes live elsewhere (visible points keep theirs in per-tile pools).
#[derive(Clone, Copy, Debug)]
pub struct BsdfRef<'a> {
    /// frame
    pub geo: &'a BsdfFrame,
    /// lobes
    pub lobes: &'a [Lobe],
    /// transport mode
    pub mode: TransportMode,
}

impl BsdfRef<'_> {
    /// Number of lobes matching `flags`.
    pub fn num_components(&self, flags: u8) -> usize {
        self.lobes.iter().filter(|l| l.matches(flags)).count()
    }

    /// Value for world directions `wo_w` (outgoing) and `wi_w` (incident).
    pub fn f(&self, wo_w: Vec3, wi_w: Vec3, flags: u8) -> Rgb {
        let fr = &self.geo.frame;
        let wo = fr.to_local(wo_w);
        let wi = fr.to_local(wi_w);
        if wo.z == 0.0 {
            return Rgb::BLACK;
        }
        let side = self.side(wo_w, wi_w, wo, wi);
        let mut f = Rgb::BLACK;
        for l in self.lobes {
            if l.matches(flags) && side.admits(l) {
                f += l.f(wo, wi, self.mode);
            }
        }
        f
    }

    /// On which side of the surface a pair of directions lies, by the geometric normal and
    /// by the shading normal.
    #[inline(always)]
    fn side(&self, wo_w: Vec3, wi_w: Vec3, wo: Vec3, wi: Vec3) -> Side {
        Side {
            reflect: wi_w.dot(self.geo.ng) * wo_w.dot(self.geo.ng) > 0.0,
            shading_reflect: same_hemisphere(wo, wi),
        }
    }

    /// [`Self::f`] and [`Self::pdf`] together (one change of frame, one pass over the lobes).
    #[inline]
    pub fn f_pdf(&self, wo_w: Vec3, wi_w: Vec3, flags: u8) -> (Rgb, f32) {
        let fr = &self.geo.frame;
        let wo = fr.to_local(wo_w);
        let wi = fr.to_local(wi_w);
        if wo.z == 0.0 {
            return (Rgb::BLACK, 0.0);
        }
        let side = self.side(wo_w, wi_w, wo, wi);
        let mut f = Rgb::BLACK;
        let mut pdf = 0.0;
        let mut n = 0;
        for l in self.lobes {
            if !l.matches(flags) {
                continue;
            }
            n += 1;
            if side.admits(l) {
                let (lf, lp) = l.f_pdf(wo, wi, self.mode);
                pdf += lp;
                f += lf;
            } else {
                pdf += l.pdf(wo, wi);
            }
        }
        (f, if n > 0 { pdf / n as f32 } else { 0.0 })
    }

    /// An upper bound of [`Self::pdf`]`(wo_w, wi, flags)` over every `wi`: the largest of the
    /// matching lobes' bounds ([`Lobe::pdf_bound`]), since the density is their mean; 0
    /// when no lobe matches.
    pub fn pdf_bound(&self, wo_w: Vec3, flags: u8) -> f32 {
        // The local cos θo alone (what `to_local(wo_w).z` is), not the whole change of frame.
        let abs_cos_o = wo_w.dot(self.geo.frame.z).abs();
        self.lobes
            .iter()
            .filter(|l| l.matches(flags))
            .map(|l| l.pdf_bound(abs_cos_o))
            .fold(0.0, f32::max)
    }

    /// Density of [`Self::sample_f`] for world directions.
    pub fn pdf(&self, wo_w: Vec3, wi_w: Vec3, flags: u8) -> f32 {
        let fr = &self.geo.frame;
        let wo = fr.to_local(wo_w);
        let wi = fr.to_local(wi_w);
        if wo.z == 0.0 {
            return 0.0;
        }
        let mut pdf = 0.0;
        let mut n = 0;
        for l in self.lobes {
            if l.matches(flags) {
                n += 1;
                pdf += l.pdf(wo, wi);
            }
        }
        if n > 0 {
            pdf / n as f32
        } else {
            0.0
        }
    }

    /// Sample an incident direction for outgoing `wo_w` with the 2-D sample `u`
    /// (u[0] also chooses the lobe, then is remapped).
    #[inline(always)]
    pub fn sample_f(&self, wo_w: Vec3, u: [f32; 2], flags: u8) -> Option<BsdfSample> {
        let d = self.draw(wo_w, u, flags)?;
        self.settle(wo_w, d, flags)
    }

    /// The first half of [`Self::sample_f`]: the lobe and the direction, with the value and
    /// the density left to [`Self::settle`] where they can be (a caller that only needs them
    /// when the direction reaches something skips them otherwise; the result is the same).
    ///
    /// Forced inline, as is [`Self::settle`]: called, they return their structs through
    /// memory written a field at a time, and the caller's first wide load of them waited for
    /// the stores (a store-forwarding stall: a fifth of the path tracer's loop's own samples
    /// on the Cornell box, where inlined they take 0.3 % fewer instructions and the frame
    /// 2.6 % less time, median of five alternated pairs).
    #[inline(always)]
    pub fn draw(&self, wo_w: Vec3, u: [f32; 2], flags: u8) -> Option<DrawnSample> {
        let matching = self.num_components(flags);
        if matching == 0 {
            return None;
        }
        let comp = ((u[0] * matching as f32) as usize).min(matching - 1);
        let (ci, lobe) = self
            .lobes
            .iter()
            .enumerate()
            .filter(|(_, l)| l.matches(flags))
            .nth(comp)?;
        let u_remapped = [
            (u[0] * matching as f32 - comp as f32).min(ONE_MINUS_EPSILON),
            u[1],
        ];
        let fr = &self.geo.frame;
        let wo = fr.to_local(wo_w);
        if wo.z == 0.0 {
            return None;
        }
        let draw = lobe.draw(wo, u_remapped, self.mode)?;
        let flags_sampled = match &draw {
            Draw::Done(s) => s.flags,
            Draw::Pending { .. } => lobe.flags(),
        };
        Some(DrawnSample {
            wi: fr.to_world(draw.wi()),
            flags: flags_sampled,
            wo,
            ci: ci as u32,
            matching: matching as u32,
            draw,
        })
    }

    /// The second half of [`Self::sample_f`] (see [`Self::draw`]; `wo_w` and `flags` as given
    /// there).
    #[inline(always)]
    pub fn settle(&self, wo_w: Vec3, d: DrawnSample, flags: u8) -> Option<BsdfSample> {
        let (ci, matching, wo) = (d.ci as usize, d.matching as usize, d.wo);
        let lobe = self.lobes.get(ci)?;
        let s = lobe.settle(wo, d.draw, self.mode);
        if s.pdf == 0.0 || !s.pdf.is_finite() {
            return None;
        }
        let wi_w = d.wi;
        let mut pdf = s.pdf;
        let mut f = s.f;
        if s.flags & SPECULAR == 0 && matching > 1 {
            for (i, l) in self.lobes.iter().enumerate() {
                if i != ci && l.matches(flags) {
                    pdf += l.pdf(wo, s.wi);
                }
            }
        }
        if matching > 1 {
            pdf /= matching as f32;
        }
        if s.flags & SPECULAR == 0 {
            let side = self.side(wo_w, wi_w, wo, s.wi);
            // A simple lobe's sample carries its own value at wi already (computed by its
            // `f`); composite models return theirs by another route.
            let reuse = !lobe.is_composite();
            f = Rgb::BLACK;
            for (i, l) in self.lobes.iter().enumerate() {
                if l.matches(flags) && side.admits(l) {
                    f += if i == ci && reuse {
                        s.f
                    } else {
                        l.f(wo, s.wi, self.mode)
                    };
                }
            }
        }
        Some(BsdfSample {
            f,
            wi: wi_w,
            pdf,
            flags: s.flags,
        })
    }
}

/// A BSDF seen from one outgoing direction, evaluated for many incident ones (the photons
/// near a visible point): the local ωo, its side of the geometric normal and which lobes
/// each pair of sides admits are found once, and [`Self::f`] is [`BsdfRef::f`] bit for bit.
#[derive(Clone, Copy, Debug)]
pub struct OutgoingBsdf<'a> {
    bsdf: BsdfRef<'a>,
    /// ωo in the shading frame
    wo: Vec3,
    /// ωo · ng (world)
    wo_ng: f32,
    /// The lobes (bit i: lobe i) that match the flags and that [`Side`] admits, indexed by
    /// `reflect << 1 | shading_reflect`.
    admitted: [u8; 4],
}

impl<'a> BsdfRef<'a> {
    /// This BSDF seen from world direction `wo_w`, restricted to the lobes matching `flags`;
    /// `None` when it has more than [`MAX_LOBES`] lobes (which no [`Bsdf`] has).
    #[inline]
    pub fn outgoing(&self, wo_w: Vec3, flags: u8) -> Option<OutgoingBsdf<'a>> {
        if self.lobes.len() > MAX_LOBES {
            return None;
        }
        let mut admitted = [0u8; 4];
        for (i, l) in self.lobes.iter().enumerate() {
            if !l.matches(flags) {
                continue;
            }
            let lf = l.flags();
            for (k, a) in admitted.iter_mut().enumerate() {
                let side = Side {
                    reflect: k & 2 != 0,
                    shading_reflect: k & 1 != 0,
                };
                if side.admits_flags(lf) {
                    *a |= 1 << i;
                }
            }
        }
        Some(OutgoingBsdf {
            bsdf: *self,
            wo: self.geo.frame.to_local(wo_w),
            wo_ng: wo_w.dot(self.geo.ng),
            admitted,
        })
    }
}

impl OutgoingBsdf<'_> {
    /// [`BsdfRef::f`] for the outgoing direction and flags given to [`BsdfRef::outgoing`].
    #[inline]
    pub fn f(&self, wi_w: Vec3) -> Rgb {
        if self.wo.z == 0.0 {
            return Rgb::BLACK;
        }
        let b = &self.bsdf;
        let wi = b.geo.frame.to_local(wi_w);
        let reflect = wi_w.dot(b.geo.ng) * self.wo_ng > 0.0;
        let k = (reflect as usize) << 1 | same_hemisphere(self.wo, wi) as usize;
        let mut m = self.admitted[k];
        let mut f = Rgb::BLACK;
        // Lobes in order, as BsdfRef::f adds them.
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            f += b.lobes[i].f(self.wo, wi, b.mode);
        }
        f
    }
}

/// Flags of a Disney lobe (its parameters decide which parts it has).
#[cold]
#[inline(never)]
fn disney_flags(d: &DisneyLobe) -> u8 {
    ext::disney::DisneyBsdf::new(&d.params()).flags()
}

#[cfg(test)]
mod tests;
