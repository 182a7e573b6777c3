//! Materials: what lobes a surface has, from its textured parameters (pbrt-v3 semantics
//! and defaults).
//!
//! | scene syntax | parameters (defaults) |
//! |---|---|
//! | `Material "matte"` | `Kd` (0.5), `sigma` (0, degrees: Oren–Nayar when > 0) |
//! | `Material "plastic"` | `Kd` (0.25), `Ks` (0.25), `roughness` (0.1), `remaproughness` (true) |
//! | `Material "mirror"` | `Kr` (0.9) |
//! | `Material "glass"` | `Kr` (1), `Kt` (1), `index`/`eta` (1.5), `uroughness`, `vroughness` (0), `remaproughness` |
//! | `Material "metal"` | `eta`, `k` (copper), `roughness` (0.01), `uroughness`, `vroughness`, `remaproughness` |
//! | `Material "uber"` | `Kd` (0.25), `Ks` (0.25), `Kr` (0), `Kt` (0), `roughness` (0.1), `uroughness`, `vroughness`, `index`/`eta` (1.5), `opacity` (1), `remaproughness` |
//! | `Material "substrate"` | `Kd` (0.5), `Ks` (0.5), `uroughness`, `vroughness` (0.1), `remaproughness` |
//! | `Material "translucent"` | `Kd` (0.25), `Ks` (0.25), `reflect` (0.5), `transmit` (0.5), `roughness` (0.1), `remaproughness` |
//! | `Material "mix"` | `namedmaterial1`, `namedmaterial2`, `amount` (0.5): lobes of the first weighted by amount, of the second by 1 − amount (as pbrt-v3) |
//! | `Material "kdsubsurface"`, `"subsurface"` | their surface: a dielectric boundary (`Kr`, `Kt` (1), `eta` (1.33), roughness); subsurface transport is not simulated |
//! | `Material "disney"` | `color` (0.5), `metallic`, `eta` (1.5), `roughness` (0.5), `speculartint`, `anisotropic`, `sheen`, `sheentint` (0.5), `clearcoat`, `clearcoatgloss` (1), `spectrans`, `thin`, `flatness`, `difftrans` (1) |
//! | `Material "hair"` | `sigma_a` or `color` or `eumelanin`/`pheomelanin` (1.3), `eta` (1.55), `beta_m`, `beta_n` (0.3), `alpha` (2) |
//! | `Material "fourier"` | `bsdffile` (a pbrt-v3 `.bsdf` file) |
//! | every material | `bumpmap` (a float texture displacing the surface along the shading normal) |
//! | `Material ""` / `"none"` | an interface: rays pass through |

use crate::bsdf::{roughness_to_alpha, Bsdf, Fresnel, Lobe, TransportMode, TrowbridgeReitz};
use crate::geometry::vec2;
use crate::shapes::{SurfaceInteraction, NONE};
use crate::spectrum::Rgb;
use crate::textures::{TexCtx, Textures};

/// A material; every parameter is a texture index (float or spectrum as noted).
#[derive(Clone, Debug)]
pub enum MaterialKind {
    /// Lambertian / Oren–Nayar
    Matte {
        /// spectrum
        kd: u32,
        /// float, degrees
        sigma: u32,
    },
    /// diffuse plus a glossy dielectric coat
    Plastic {
        /// spectrum
        kd: u32,
        /// spectrum
        ks: u32,
        /// float
        roughness: u32,
        /// map roughness to α
        remap: bool,
    },
    /// perfect mirror
    Mirror {
        /// spectrum
        kr: u32,
    },
    /// dielectric, smooth or rough
    Glass {
        /// spectrum
        kr: u32,
        /// spectrum
        kt: u32,
        /// float
        eta: u32,
        /// float
        urough: u32,
        /// float
        vrough: u32,
        /// map roughness to α
        remap: bool,
    },
    /// conductor with microfacets
    Metal {
        /// spectrum
        eta: u32,
        /// spectrum
        k: u32,
        /// float
        urough: u32,
        /// float
        vrough: u32,
        /// map roughness to α
        remap: bool,
    },
    /// pbrt's general-purpose material
    Uber {
        /// spectrum
        kd: u32,
        /// spectrum
        ks: u32,
        /// spectrum
        kr: u32,
        /// spectrum
        kt: u32,
        /// float
        urough: u32,
        /// float
        vrough: u32,
        /// float
        eta: u32,
        /// spectrum
        opacity: u32,
        /// map roughness to α
        remap: bool,
    },
    /// diffuse substrate under a glossy coat
    Substrate {
        /// spectrum
        kd: u32,
        /// spectrum
        ks: u32,
        /// float
        urough: u32,
        /// float
        vrough: u32,
        /// map roughness to α
        remap: bool,
    },
    /// diffuse and glossy reflection and transmission
    Translucent {
        /// spectrum
        kd: u32,
        /// spectrum
        ks: u32,
        /// spectrum
        reflect: u32,
        /// spectrum
        transmit: u32,
        /// float
        roughness: u32,
        /// map roughness to α
        remap: bool,
    },
    /// a weighted blend of two materials
    Mix {
        /// first material
        m1: u32,
        /// second material
        m2: u32,
        /// spectrum texture: weight of the second
        amount: u32,
    },
    /// pbrt-v3's Disney principled BSDF; float textures in [`DisneyLobe::v`] order
    Disney {
        /// spectrum
        color: u32,
        /// float textures: metallic, eta, roughness, speculartint, anisotropic, sheen,
        /// sheentint, clearcoat, clearcoatgloss, spectrans, flatness, difftrans
        v: [u32; 12],
        /// thin surface
        thin: bool,
    },
    /// pbrt-v3's hair
    Hair {
        /// where the absorption comes from
        sigma_a: HairAbsorption,
        /// float
        eta: u32,
        /// float
        beta_m: u32,
        /// float
        beta_n: u32,
        /// float (degrees)
        alpha: u32,
    },
    /// a measured BSDF from a `.bsdf` file
    Fourier {
        /// the table
        table: &'static crate::bsdf::ext::fourier::FourierTable,
    },
    /// no surface: a boundary between media
    Interface,
}

/// The absorption of a hair fibre: given, from a colour, or from melanin concentrations.
#[derive(Clone, Copy, Debug)]
pub enum HairAbsorption {
    /// σa directly (spectrum texture)
    SigmaA(u32),
    /// from the reflectance colour (spectrum texture)
    Color(u32),
    /// from eumelanin and pheomelanin concentrations (float textures)
    Melanin(u32, u32),
}

/// A material with its optional bump map.
#[derive(Clone, Debug)]
pub struct Material {
    /// kind and parameters
    pub kind: MaterialKind,
    /// float texture displacing the surface, or [`NONE`]
    pub bump: u32,
}

fn alpha(tex: &Textures, id: u32, ctx: &TexCtx, remap: bool) -> f32 {
    let r = tex.eval_float(id, ctx);
    if remap {
        roughness_to_alpha(r)
    } else {
        r
    }
}

fn clamp0(c: Rgb) -> Rgb {
    c.map(|v| if v > 0.0 { v } else { 0.0 })
}

impl Material {
    /// True for the interface material.
    pub fn is_interface(&self) -> bool {
        matches!(self.kind, MaterialKind::Interface)
    }

    /// The BSDF at a hit, or `None` for an interface. `ctx` is the texture context of `si`;
    /// `all` is the scene's material table (for `mix`).
    pub fn bsdf(
        &self,
        all: &[Material],
        si: &SurfaceInteraction,
        ctx: &TexCtx,
        tex: &Textures,
        mode: TransportMode,
    ) -> Option<Bsdf> {
        let mut b = Bsdf::new(si.ns, si.ss, si.n, mode);
        self.bsdf_into(all, si, ctx, tex, mode, &mut b).then_some(b)
    }

    /// As [`Self::bsdf`], building into `out` (no copies of the lobe array on the hot path);
    /// false for an interface.
    #[inline]
    pub fn bsdf_into(
        &self,
        all: &[Material],
        si: &SurfaceInteraction,
        ctx: &TexCtx,
        tex: &Textures,
        mode: TransportMode,
        out: &mut Bsdf,
    ) -> bool {
        self.bsdf_depth(all, si, ctx, tex, mode, 0, out)
    }

    #[allow(clippy::too_many_arguments)]
    fn bsdf_depth(
        &self,
        all: &[Material],
        si: &SurfaceInteraction,
        ctx: &TexCtx,
        tex: &Textures,
        mode: TransportMode,
        depth: u32,
        b: &mut Bsdf,
    ) -> bool {
        let bumped;
        let si = if self.bump != NONE {
            bumped = bump(self.bump, si, ctx, tex);
            &bumped
        } else {
            si
        };
        b.reset(si.ns, si.ss, si.n, mode);
        match self.kind {
            MaterialKind::Interface => return false,
            MaterialKind::Mix { m1, m2, amount } => {
                if depth > 16 {
                    return true;
                }
                // pbrt-v3: `amount` weights the first material, 1 − amount the second.
                let w = clamp0(tex.eval_rgb(amount, ctx));
                if all[m1 as usize].bsdf_depth(all, si, ctx, tex, mode, depth + 1, b) {
                    b.scale_lobes(w);
                } else {
                    b.reset(si.ns, si.ss, si.n, mode);
                }
                let mut other = Bsdf::new(si.ns, si.ss, si.n, mode);
                if all[m2 as usize].bsdf_depth(all, si, ctx, tex, mode, depth + 1, &mut other) {
                    let w2 = clamp0(Rgb::WHITE - w);
                    for l in other.lobes() {
                        b.add(l.scaled(w2));
                    }
                }
                return true;
            }
            MaterialKind::Disney { color, v, thin } => {
                let mut vals = [0.0f32; 12];
                for (o, id) in vals.iter_mut().zip(v.iter()) {
                    *o = tex.eval_float(*id, ctx);
                }
                b.eta = vals[1];
                b.add(Lobe::Disney(crate::bsdf::DisneyLobe {
                    color: clamp0(tex.eval_rgb(color, ctx)),
                    v: vals,
                    thin,
                }));
            }
            MaterialKind::Hair {
                sigma_a,
                eta,
                beta_m,
                beta_n,
                alpha,
            } => {
                use crate::bsdf::ext::hair;
                let bn = tex.eval_float(beta_n, ctx);
                let sa = match sigma_a {
                    HairAbsorption::SigmaA(t) => clamp0(tex.eval_rgb(t, ctx)),
                    HairAbsorption::Color(t) => Rgb::from_array(hair::sigma_a_from_reflectance(
                        clamp0(tex.eval_rgb(t, ctx)).to_array(),
                        bn,
                    )),
                    HairAbsorption::Melanin(e, p) => {
                        Rgb::from_array(hair::sigma_a_from_concentration(
                            tex.eval_float(e, ctx).max(0.0),
                            tex.eval_float(p, ctx).max(0.0),
                        ))
                    }
                };
                let e = tex.eval_float(eta, ctx);
                b.eta = e;
                b.add(Lobe::Hair {
                    h: -1.0 + 2.0 * si.uv.y,
                    eta: e,
                    sigma_a: sa,
                    beta_m: tex.eval_float(beta_m, ctx),
                    beta_n: bn,
                    alpha: tex.eval_float(alpha, ctx),
                });
            }
            MaterialKind::Fourier { table } => {
                b.eta = table.eta();
                b.add(Lobe::Fourier { table });
            }
            MaterialKind::Substrate {
                kd,
                ks,
                urough,
                vrough,
                remap,
            } => {
                let d = clamp0(tex.eval_rgb(kd, ctx));
                let sp = clamp0(tex.eval_rgb(ks, ctx));
                let ax = alpha(tex, urough, ctx, remap);
                let ay = alpha(tex, vrough, ctx, remap);
                if !d.is_black() || !sp.is_black() {
                    b.add(Lobe::FresnelBlend {
                        rd: d,
                        rs: sp,
                        distrib: TrowbridgeReitz::new(ax, ay),
                    });
                }
            }
            MaterialKind::Translucent {
                kd,
                ks,
                reflect,
                transmit,
                roughness,
                remap,
            } => {
                let eta = 1.5;
                b.eta = eta;
                let r = clamp0(tex.eval_rgb(reflect, ctx));
                let t = clamp0(tex.eval_rgb(transmit, ctx));
                if r.is_black() && t.is_black() {
                    return true;
                }
                let d = clamp0(tex.eval_rgb(kd, ctx));
                if !d.is_black() {
                    if !r.is_black() {
                        b.add(Lobe::Lambertian { r: r * d });
                    }
                    if !t.is_black() {
                        b.add(Lobe::LambertianTransmission { t: t * d });
                    }
                }
                let sp = clamp0(tex.eval_rgb(ks, ctx));
                if !sp.is_black() {
                    let a = alpha(tex, roughness, ctx, remap);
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
            MaterialKind::Matte { kd, sigma } => {
                let r = clamp0(tex.eval_rgb(kd, ctx));
                let sig = tex.eval_float(sigma, ctx).clamp(0.0, 90.0);
                if !r.is_black() {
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
            MaterialKind::Plastic {
                kd,
                ks,
                roughness,
                remap,
            } => {
                let kd = clamp0(tex.eval_rgb(kd, ctx));
                if !kd.is_black() {
                    b.add(Lobe::Lambertian { r: kd });
                }
                let ks = clamp0(tex.eval_rgb(ks, ctx));
                if !ks.is_black() {
                    let a = alpha(tex, roughness, ctx, remap);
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
            MaterialKind::Mirror { kr } => {
                let r = clamp0(tex.eval_rgb(kr, ctx));
                if !r.is_black() {
                    b.add(Lobe::SpecularReflection {
                        r,
                        fresnel: Fresnel::NoOp,
                    });
                }
            }
            MaterialKind::Glass {
                kr,
                kt,
                eta,
                urough,
                vrough,
                remap,
            } => {
                let eta = tex.eval_float(eta, ctx);
                b.eta = eta;
                let r = clamp0(tex.eval_rgb(kr, ctx));
                let t = clamp0(tex.eval_rgb(kt, ctx));
                if r.is_black() && t.is_black() {
                    return true;
                }
                let ur = tex.eval_float(urough, ctx);
                let vr = tex.eval_float(vrough, ctx);
                if ur == 0.0 && vr == 0.0 {
                    b.add(Lobe::FresnelSpecular {
                        r,
                        t,
                        eta_a: 1.0,
                        eta_b: eta,
                    });
                } else {
                    let (ax, ay) = if remap {
                        (roughness_to_alpha(ur), roughness_to_alpha(vr))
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
            }
            MaterialKind::Metal {
                eta,
                k,
                urough,
                vrough,
                remap,
            } => {
                let ax = alpha(tex, urough, ctx, remap);
                let ay = alpha(tex, vrough, ctx, remap);
                b.add(Lobe::MicrofacetReflection {
                    r: Rgb::WHITE,
                    distrib: TrowbridgeReitz::new(ax, ay),
                    fresnel: Fresnel::Conductor {
                        eta_i: Rgb::WHITE,
                        eta_t: tex.eval_rgb(eta, ctx),
                        k: tex.eval_rgb(k, ctx),
                    },
                });
            }
            MaterialKind::Uber {
                kd,
                ks,
                kr,
                kt,
                urough,
                vrough,
                eta,
                opacity,
                remap,
            } => {
                let e = tex.eval_float(eta, ctx);
                b.eta = e;
                let op = clamp0(tex.eval_rgb(opacity, ctx));
                let t = clamp0(Rgb::WHITE - op);
                if !t.is_black() {
                    b.add(Lobe::SpecularTransmission {
                        t,
                        eta_a: 1.0,
                        eta_b: 1.0,
                    });
                }
                let kd = op * clamp0(tex.eval_rgb(kd, ctx));
                if !kd.is_black() {
                    b.add(Lobe::Lambertian { r: kd });
                }
                let ks = op * clamp0(tex.eval_rgb(ks, ctx));
                if !ks.is_black() {
                    let ax = alpha(tex, urough, ctx, remap);
                    let ay = alpha(tex, vrough, ctx, remap);
                    b.add(Lobe::MicrofacetReflection {
                        r: ks,
                        distrib: TrowbridgeReitz::new(ax, ay),
                        fresnel: Fresnel::Dielectric {
                            eta_i: 1.0,
                            eta_t: e,
                        },
                    });
                }
                let kr = op * clamp0(tex.eval_rgb(kr, ctx));
                if !kr.is_black() {
                    b.add(Lobe::SpecularReflection {
                        r: kr,
                        fresnel: Fresnel::Dielectric {
                            eta_i: 1.0,
                            eta_t: e,
                        },
                    });
                }
                let kt = op * clamp0(tex.eval_rgb(kt, ctx));
                if !kt.is_black() {
                    b.add(Lobe::SpecularTransmission {
                        t: kt,
                        eta_a: 1.0,
                        eta_b: e,
                    });
                }
            }
        }
        true
    }
}

/// pbrt-v3's bump mapping: displace the surface by the float texture `d` along the shading
/// normal, measure the displaced tangents by forward differences in (u, v), and return the
/// interaction with the perturbed shading frame (its normal facing the geometric normal).
pub fn bump(d: u32, si: &SurfaceInteraction, ctx: &TexCtx, tex: &Textures) -> SurfaceInteraction {
    let mut du = 0.5 * (ctx.dudx.abs() + ctx.dudy.abs());
    if du == 0.0 {
        du = 0.0005;
    }
    let mut dv = 0.5 * (ctx.dvdx.abs() + ctx.dvdy.abs());
    if dv == 0.0 {
        dv = 0.0005;
    }
    let (sdpdu, sdpdv) = (si.shading_dpdu, si.shading_dpdv);
    let n0 = sdpdu.cross(sdpdv).normalize();
    let mut cu = *ctx;
    cu.p = si.p + sdpdu * du;
    cu.uv = si.uv + vec2(du, 0.0);
    cu.n = (n0 + si.dndu * du).normalize();
    let u_displace = tex.eval_float(d, &cu);
    let mut cv = *ctx;
    cv.p = si.p + sdpdv * dv;
    cv.uv = si.uv + vec2(0.0, dv);
    cv.n = (n0 + si.dndv * dv).normalize();
    let v_displace = tex.eval_float(d, &cv);
    let displace = tex.eval_float(d, ctx);
    let ns = si.ns;
    let dpdu = sdpdu + ns * ((u_displace - displace) / du) + si.dndu * displace;
    let dpdv = sdpdv + ns * ((v_displace - displace) / dv) + si.dndv * displace;
    let n_new = dpdu.cross(dpdv).normalize();
    let mut out = *si;
    if n_new.length_squared() > 0.0 && n_new.is_finite() {
        let n_new = n_new.face_forward(si.n);
        out.ns = n_new;
        let ss = (dpdu - n_new * n_new.dot(dpdu)).normalize();
        out.ss = if ss.length_squared() > 0.0 && ss.is_finite() {
            ss
        } else {
            crate::geometry::coordinate_system(n_new).0
        };
        out.shading_dpdu = dpdu;
        out.shading_dpdv = dpdv;
    }
    out
}

/// Screen-space derivatives at a hit, for texture filtering.
#[derive(Clone, Copy, Debug, Default)]
pub struct TexDiffs {
    /// ∂p/∂x
    pub dpdx: crate::geometry::Vec3,
    /// ∂p/∂y
    pub dpdy: crate::geometry::Vec3,
    /// [∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]
    pub duv: [f32; 4],
}

impl TexDiffs {
    /// From a hit and the camera's offset rays, each offset scaled by `scale` (pbrt scales
    /// differentials by 1/√(samples per pixel)).
    pub fn at(
        si: &SurfaceInteraction,
        cr: &crate::camera::CameraRay,
        scale: f32,
    ) -> Option<TexDiffs> {
        let shrink = |r: &crate::geometry::Ray| {
            crate::geometry::Ray::new(
                cr.ray.o + (r.o - cr.ray.o) * scale,
                cr.ray.d + (r.d - cr.ray.d) * scale,
                f32::INFINITY,
            )
        };
        let (dpdx, dpdy, duv) = crate::textures::differentials(
            si.p,
            si.n,
            si.dpdu,
            si.dpdv,
            &shrink(&cr.rx),
            &shrink(&cr.ry),
        )?;
        Some(TexDiffs { dpdx, dpdy, duv })
    }
}

/// The texture context of a hit, with screen-space derivatives when known.
pub fn tex_ctx(si: &SurfaceInteraction, diffs: Option<&TexDiffs>) -> TexCtx {
    let d = diffs.copied().unwrap_or_default();
    TexCtx {
        p: si.p,
        uv: si.uv,
        dpdu: si.dpdu,
        dpdv: si.dpdv,
        n: si.ns,
        dpdx: d.dpdx,
        dpdy: d.dpdy,
        dudx: d.duv[0],
        dvdx: d.duv[1],
        dudy: d.duv[2],
        dvdy: d.duv[3],
    }
}

/// Unused-material marker re-exported for builders.
pub const NO_MATERIAL: u32 = NONE;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{DIFFUSE, GLOSSY, REFLECTION, SPECULAR, TRANSMISSION};
    use crate::geometry::vec3;

    fn si() -> SurfaceInteraction {
        SurfaceInteraction {
            n: vec3(0.0, 0.0, 1.0),
            ns: vec3(0.0, 0.0, 1.0),
            ss: vec3(1.0, 0.0, 0.0),
            ..Default::default()
        }
    }

    #[test]
    fn lobes_per_material() {
        let mut t = Textures::default();
        let half = t.spectrum_const(Rgb::splat(0.5));
        let zero = t.spectrum_const(Rgb::BLACK);
        let one = t.spectrum_const(Rgb::WHITE);
        let f0 = t.float_const(0.0);
        let f1 = t.float_const(0.1);
        let eta = t.float_const(1.5);
        let s = si();
        let ctx = tex_ctx(&s, None);
        let count = |m: MaterialKind, flags: u8| {
            Material {
                kind: m,
                bump: NONE,
            }
            .bsdf(&[], &s, &ctx, &t, TransportMode::Radiance)
            .map(|b| b.num_components(flags))
        };
        let all = REFLECTION | TRANSMISSION;
        assert_eq!(
            count(
                MaterialKind::Matte {
                    kd: half,
                    sigma: f0
                },
                DIFFUSE | all
            ),
            Some(1)
        );
        assert_eq!(
            count(
                MaterialKind::Matte {
                    kd: zero,
                    sigma: f0
                },
                DIFFUSE | all
            ),
            Some(0)
        );
        assert_eq!(
            count(
                MaterialKind::Plastic {
                    kd: half,
                    ks: half,
                    roughness: f1,
                    remap: true
                },
                GLOSSY | all
            ),
            Some(1)
        );
        assert_eq!(
            count(MaterialKind::Mirror { kr: one }, SPECULAR | all),
            Some(1)
        );
        assert_eq!(
            count(
                MaterialKind::Glass {
                    kr: one,
                    kt: one,
                    eta,
                    urough: f0,
                    vrough: f0,
                    remap: true
                },
                SPECULAR | all
            ),
            Some(1)
        );
        assert_eq!(
            count(
                MaterialKind::Glass {
                    kr: one,
                    kt: one,
                    eta,
                    urough: f1,
                    vrough: f1,
                    remap: true
                },
                GLOSSY | all
            ),
            Some(2)
        );
        assert_eq!(count(MaterialKind::Interface, all), None);
        // Uber with opacity 0.5 gets a pass-through transmission lobe.
        let u = MaterialKind::Uber {
            kd: half,
            ks: zero,
            kr: zero,
            kt: zero,
            urough: f1,
            vrough: f1,
            eta,
            opacity: half,
            remap: true,
        };
        assert_eq!(count(u.clone(), SPECULAR | all), Some(1));
        assert_eq!(count(u, DIFFUSE | all), Some(1));
    }

    #[test]
    fn mix_weights_the_lobes() {
        let mut t = Textures::default();
        let a = t.spectrum_const(Rgb::splat(0.8));
        let b = t.spectrum_const(Rgb::splat(0.4));
        let z = t.float_const(0.0);
        let w = t.spectrum_const(Rgb::splat(0.25));
        let mats = vec![
            Material {
                kind: MaterialKind::Matte { kd: a, sigma: z },
                bump: NONE,
            },
            Material {
                kind: MaterialKind::Matte { kd: b, sigma: z },
                bump: NONE,
            },
            Material {
                kind: MaterialKind::Mix {
                    m1: 0,
                    m2: 1,
                    amount: w,
                },
                bump: NONE,
            },
        ];
        let s = si();
        let ctx = tex_ctx(&s, None);
        let bsdf = mats[2]
            .bsdf(&mats, &s, &ctx, &t, TransportMode::Radiance)
            .unwrap();
        let f = bsdf.f(
            vec3(0.0, 0.3, 1.0).normalize(),
            vec3(0.5, 0.0, 1.0).normalize(),
        );
        // `amount` (0.25) weights the first material, as in pbrt-v3.
        let want = (0.25 * 0.8 + 0.75 * 0.4) / std::f32::consts::PI;
        assert!((f.g - want).abs() < 1e-6, "{f:?} vs {want}");
    }

    #[test]
    fn bump_tilts_the_shading_normal_by_the_displacement_slope() {
        // Displacement d(u, v) = k·u on a plane with ∂p/∂u = x, ∂p/∂v = y, n = z gives
        // ∂p/∂u' = x + k z, hence n' ∝ (−k, 0, 1).
        let k = 0.5;
        let mut t = Textures::default();
        let ramp = t.add_float(crate::textures::Texture::Bilerp {
            mapping: crate::textures::Mapping2D::Uv {
                su: 1.0,
                sv: 1.0,
                du: 0.0,
                dv: 0.0,
            },
            v: [0.0, 0.0, k, k],
        });
        let mut s = si();
        s.dpdu = vec3(1.0, 0.0, 0.0);
        s.dpdv = vec3(0.0, 1.0, 0.0);
        s.shading_dpdu = s.dpdu;
        s.shading_dpdv = s.dpdv;
        s.uv = vec2(0.3, 0.6);
        let ctx = tex_ctx(&s, None);
        let b = bump(ramp, &s, &ctx, &t);
        let want = vec3(-k, 0.0, 1.0).normalize();
        assert!((b.ns - want).length() < 1e-3, "{:?} vs {want:?}", b.ns);
        // A constant displacement leaves the normal alone.
        let c = t.float_const(0.2);
        let b = bump(c, &s, &ctx, &t);
        assert!((b.ns - s.ns).length() < 1e-5);
    }

    #[test]
    fn substrate_and_translucent_lobes() {
        let mut t = Textures::default();
        let half = t.spectrum_const(Rgb::splat(0.5));
        let r = t.float_const(0.1);
        let s = si();
        let ctx = tex_ctx(&s, None);
        let sub = Material {
            kind: MaterialKind::Substrate {
                kd: half,
                ks: half,
                urough: r,
                vrough: r,
                remap: true,
            },
            bump: NONE,
        }
        .bsdf(&[], &s, &ctx, &t, TransportMode::Radiance)
        .unwrap();
        assert_eq!(sub.num_components(GLOSSY | REFLECTION), 1);
        let tr = Material {
            kind: MaterialKind::Translucent {
                kd: half,
                ks: half,
                reflect: half,
                transmit: half,
                roughness: r,
                remap: true,
            },
            bump: NONE,
        }
        .bsdf(&[], &s, &ctx, &t, TransportMode::Radiance)
        .unwrap();
        assert_eq!(tr.num_components(DIFFUSE | REFLECTION | TRANSMISSION), 2);
        assert_eq!(tr.num_components(GLOSSY | REFLECTION | TRANSMISSION), 2);
    }
}
