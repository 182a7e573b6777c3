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

mod basic;
mod composite;
mod layered;
mod subsurface;

pub use basic::{Glass, Matte, Metal, Mirror, Plastic};
pub use composite::{Disney, Fourier, Hair, Mix};
pub use layered::{Substrate, Translucent, Uber};
pub use subsurface::{Boundary, KdSubsurface, Subsurface};

use crate::bsdf::{roughness_to_alpha, Bsdf, FixedLobes, TransportMode};
use crate::geometry::vec2;
use crate::shapes::{SurfaceInteraction, NONE};
use crate::spectrum::Rgb;
use crate::textures::{TexCtx, Textures};

/// A material: one variant per material type, each holding its parameters (texture
/// indices; float or spectrum as each type documents).
#[derive(Clone, Debug)]
pub enum MaterialKind {
    /// Lambertian / Oren–Nayar
    Matte(Matte),
    /// diffuse plus a glossy dielectric coat
    Plastic(Plastic),
    /// perfect mirror
    Mirror(Mirror),
    /// dielectric, smooth or rough
    Glass(Glass),
    /// conductor with microfacets
    Metal(Metal),
    /// pbrt's general-purpose material
    Uber(Uber),
    /// diffuse substrate under a glossy coat
    Substrate(Substrate),
    /// diffuse and glossy reflection and transmission
    Translucent(Translucent),
    /// a weighted blend of two materials
    Mix(Mix),
    /// pbrt-v3's Disney principled BSDF
    Disney(Disney),
    /// pbrt-v3's hair
    Hair(Hair),
    /// a measured BSDF from a `.bsdf` file
    Fourier(Fourier),
    /// a scattering medium under a dielectric surface, by its coefficients
    Subsurface(Subsurface),
    /// a scattering medium under a dielectric surface, by its diffuse colour
    KdSubsurface(KdSubsurface),
    /// no surface: a boundary between media
    Interface,
}

impl MaterialKind {
    /// True when the lobes depend on nothing but parameters that are all constant textures
    /// of `tex`: the kinds whose lobes read their parameters alone (not the hit, as hair
    /// does, nor other materials, as `mix` does). Each kind is taken apart field by field, so
    /// that a new parameter cannot be missed here.
    fn lobes_are_constant(&self, tex: &Textures) -> bool {
        let floats = |ids: &[u32]| ids.iter().all(|&i| tex.float_constant(i).is_some());
        let spectra = |ids: &[u32]| ids.iter().all(|&i| tex.spectrum_constant(i).is_some());
        match self {
            MaterialKind::Matte(Matte { kd, sigma }) => spectra(&[*kd]) && floats(&[*sigma]),
            MaterialKind::Plastic(Plastic {
                kd,
                ks,
                roughness,
                remap: _,
            }) => spectra(&[*kd, *ks]) && floats(&[*roughness]),
            MaterialKind::Mirror(Mirror { kr }) => spectra(&[*kr]),
            MaterialKind::Glass(Glass {
                kr,
                kt,
                eta,
                urough,
                vrough,
                remap: _,
            }) => spectra(&[*kr, *kt]) && floats(&[*eta, *urough, *vrough]),
            MaterialKind::Metal(Metal {
                eta,
                k,
                urough,
                vrough,
                remap: _,
            }) => spectra(&[*eta, *k]) && floats(&[*urough, *vrough]),
            MaterialKind::Uber(Uber {
                kd,
                ks,
                kr,
                kt,
                urough,
                vrough,
                eta,
                opacity,
                remap: _,
            }) => spectra(&[*kd, *ks, *kr, *kt, *opacity]) && floats(&[*urough, *vrough, *eta]),
            MaterialKind::Substrate(Substrate {
                kd,
                ks,
                urough,
                vrough,
                remap: _,
            }) => spectra(&[*kd, *ks]) && floats(&[*urough, *vrough]),
            MaterialKind::Translucent(Translucent {
                kd,
                ks,
                reflect,
                transmit,
                roughness,
                remap: _,
            }) => spectra(&[*kd, *ks, *reflect, *transmit]) && floats(&[*roughness]),
            MaterialKind::Mix(_)
            | MaterialKind::Disney(_)
            | MaterialKind::Hair(_)
            | MaterialKind::Fourier(_)
            | MaterialKind::Subsurface(_)
            | MaterialKind::KdSubsurface(_)
            | MaterialKind::Interface => false,
        }
    }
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
    /// The lobes at every hit, when they cannot vary (see [`Material::new`]).
    fixed: Option<Box<FixedLobes>>,
}

fn alpha(tex: &Textures, id: u32, ctx: &TexCtx, remap: bool) -> f32 {
    let r = tex.eval_float(id, ctx);
    if remap {
        roughness_to_alpha(r)
    } else {
        r
    }
}

pub(crate) fn clamp0(c: Rgb) -> Rgb {
    c.map(|v| if v > 0.0 { v } else { 0.0 })
}

impl Material {
    /// A material of `kind` with bump map `bump` ([`NONE`] for none), whose texture indices
    /// refer to `tex`. When its lobes are the same at every hit (no bump map, a kind whose
    /// lobes depend on its parameters alone, every parameter a constant texture), they are
    /// built here once, and each hit copies them instead of evaluating the parameters again:
    /// the same lobes bit for bit, for a copy instead of several hundred instructions (an
    /// `uber` material's roughness remapping takes logarithms).
    pub fn new(kind: MaterialKind, bump: u32, tex: &Textures) -> Material {
        let mut m = Material {
            kind,
            bump,
            fixed: None,
        };
        if bump == NONE && m.kind.lobes_are_constant(tex) {
            let si = SurfaceInteraction::default();
            let ctx = TexCtx::default();
            let mut b = Bsdf::empty(TransportMode::Radiance);
            if m.kind_lobes(
                &Eval {
                    si: &si,
                    ctx: &ctx,
                    tex,
                },
                &mut b,
            ) {
                m.fixed = Some(Box::new(b.fixed_lobes()));
            }
        }
        m
    }

    /// True when the lobes were built once by [`Material::new`].
    pub fn has_fixed_lobes(&self) -> bool {
        self.fixed.is_some()
    }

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
        if let Some(f) = &self.fixed {
            b.set_lobes(f);
            return true;
        }
        let e = Eval { si, ctx, tex };
        match &self.kind {
            MaterialKind::Mix(m) => m.lobes(all, &e, mode, depth, b),
            _ => self.kind_lobes(&e, b),
        }
    }

    /// The lobes of every kind but `mix` (false for an interface and for `mix`).
    #[inline(always)]
    fn kind_lobes(&self, e: &Eval<'_>, b: &mut Bsdf) -> bool {
        match &self.kind {
            MaterialKind::Interface | MaterialKind::Mix(_) => return false,
            MaterialKind::Matte(m) => m.lobes(e, b),
            MaterialKind::Plastic(m) => m.lobes(e, b),
            MaterialKind::Mirror(m) => m.lobes(e, b),
            MaterialKind::Glass(m) => m.lobes(e, b),
            MaterialKind::Metal(m) => m.lobes(e, b),
            MaterialKind::Uber(m) => m.lobes(e, b),
            MaterialKind::Substrate(m) => m.lobes(e, b),
            MaterialKind::Translucent(m) => m.lobes(e, b),
            MaterialKind::Disney(m) => m.lobes(e, b),
            MaterialKind::Hair(m) => m.lobes(e, b),
            MaterialKind::Fourier(m) => m.lobes(b),
            MaterialKind::Subsurface(m) => m.lobes(e, b),
            MaterialKind::KdSubsurface(m) => m.lobes(e, b),
        }
        true
    }

    /// True for materials whose light scatters below the surface.
    pub fn has_bssrdf(&self) -> bool {
        matches!(
            self.kind,
            MaterialKind::Subsurface(_) | MaterialKind::KdSubsurface(_)
        )
    }

    /// The material whose BSSRDF a hit on this one has: itself for the subsurface
    /// materials, and for `mix` its first material's (pbrt-v3's mix keeps the BSSRDF that its
    /// first material sets and drops the second's; the light reaches it through the first
    /// material's transmission, scaled by the mix's weight). `all` is the scene's materials.
    pub fn bssrdf_source<'a>(&'a self, all: &'a [Material]) -> Option<&'a Material> {
        let mut m = self;
        // As deep as a mix's lobes go.
        for _ in 0..=16 {
            match &m.kind {
                MaterialKind::Subsurface(_) | MaterialKind::KdSubsurface(_) => return Some(m),
                MaterialKind::Mix(mix) => m = all.get(mix.m1 as usize)?,
                _ => return None,
            }
        }
        None
    }

    /// The BSSRDF at a hit, for materials that have one (`si` as given to
    /// [`Self::bsdf_into`]; the bump map does not change the medium).
    pub fn bssrdf<'a>(
        &'a self,
        si: &SurfaceInteraction,
        ctx: &TexCtx,
        tex: &Textures,
    ) -> Option<crate::bssrdf::TabulatedBssrdf<'a>> {
        let e = Eval { si, ctx, tex };
        match &self.kind {
            MaterialKind::Subsurface(m) => Some(m.bssrdf(&e)),
            MaterialKind::KdSubsurface(m) => Some(m.bssrdf(&e)),
            _ => None,
        }
    }
}

/// What a material's parameters are evaluated with: the hit (after bump mapping), its
/// texture context and the scene's textures.
pub struct Eval<'a> {
    /// the hit
    pub si: &'a SurfaceInteraction,
    /// its texture context
    pub ctx: &'a TexCtx,
    /// the textures
    pub tex: &'a Textures,
}

impl Eval<'_> {
    /// A spectrum texture, negative values clamped to zero.
    #[inline]
    pub fn rgb(&self, id: u32) -> Rgb {
        clamp0(self.tex.eval_rgb(id, self.ctx))
    }
    /// A spectrum texture as stored (conductors' η and k).
    #[inline]
    pub fn rgb_raw(&self, id: u32) -> Rgb {
        self.tex.eval_rgb(id, self.ctx)
    }
    /// A float texture.
    #[inline]
    pub fn float(&self, id: u32) -> f32 {
        self.tex.eval_float(id, self.ctx)
    }
    /// A roughness texture as microfacet α (remapped as pbrt-v3 when `remap`).
    #[inline]
    pub fn alpha(&self, id: u32, remap: bool) -> f32 {
        alpha(self.tex, id, self.ctx, remap)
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

    /// The texture mapping (s, t) = (u, v).
    fn unit_uv() -> crate::textures::Mapping2D {
        crate::textures::Mapping2D::Uv {
            su: 1.0,
            sv: 1.0,
            du: 0.0,
            dv: 0.0,
        }
    }

    fn si() -> SurfaceInteraction {
        SurfaceInteraction {
            n: vec3(0.0, 0.0, 1.0),
            ns: vec3(0.0, 0.0, 1.0),
            ss: vec3(1.0, 0.0, 0.0),
            ..Default::default()
        }
    }

    /// A material exactly as given, its lobes evaluated at every hit.
    fn evaluated(kind: MaterialKind, bump: u32) -> Material {
        Material {
            kind,
            bump,
            fixed: None,
        }
    }

    #[test]
    fn fixed_lobes_are_the_evaluated_lobes() {
        let mut t = Textures::default();
        let c = |t: &mut Textures, v: f32| t.spectrum_const(crate::spectrum::rgb(v, 0.5 * v, 0.25));
        let (a, b, k, o) = (
            c(&mut t, 0.6),
            c(&mut t, 0.3),
            c(&mut t, 0.9),
            c(&mut t, 0.7),
        );
        let (r, r2, eta, sigma) = (
            t.float_const(0.2),
            t.float_const(0.05),
            t.float_const(1.33),
            t.float_const(20.0),
        );
        let kinds = [
            MaterialKind::Matte(Matte { kd: a, sigma }),
            MaterialKind::Plastic(Plastic {
                kd: a,
                ks: b,
                roughness: r,
                remap: true,
            }),
            MaterialKind::Mirror(Mirror { kr: k }),
            MaterialKind::Glass(Glass {
                kr: k,
                kt: b,
                eta,
                urough: r,
                vrough: r2,
                remap: false,
            }),
            MaterialKind::Metal(Metal {
                eta: a,
                k: b,
                urough: r,
                vrough: r2,
                remap: true,
            }),
            MaterialKind::Uber(Uber {
                kd: a,
                ks: b,
                kr: k,
                kt: b,
                urough: r,
                vrough: r2,
                eta,
                opacity: o,
                remap: true,
            }),
            MaterialKind::Substrate(Substrate {
                kd: a,
                ks: b,
                urough: r,
                vrough: r2,
                remap: true,
            }),
            MaterialKind::Translucent(Translucent {
                kd: a,
                ks: b,
                reflect: k,
                transmit: o,
                roughness: r,
                remap: false,
            }),
        ];
        // A hit whose frame is not the default one: the fixed lobes take the hit's frame.
        let mut s = si();
        s.ns = vec3(0.3, 0.1, 1.0).normalize();
        s.ss = vec3(1.0, 0.0, -0.3).normalize();
        s.ss = (s.ss - s.ns * s.ss.dot(s.ns)).normalize();
        let ctx = tex_ctx(&s, None);
        for kind in kinds {
            let fixed = Material::new(kind.clone(), NONE, &t);
            assert!(fixed.has_fixed_lobes(), "{kind:?}");
            for mode in [TransportMode::Radiance, TransportMode::Importance] {
                let x = fixed.bsdf(&[], &s, &ctx, &t, mode).unwrap();
                let y = evaluated(kind.clone(), NONE)
                    .bsdf(&[], &s, &ctx, &t, mode)
                    .unwrap();
                assert!(!x.lobes().is_empty(), "{kind:?}");
                assert_eq!(format!("{x:?}"), format!("{y:?}"), "{kind:?}");
            }
        }
    }

    #[test]
    fn lobes_that_can_vary_are_not_fixed() {
        let mut t = Textures::default();
        let half = t.spectrum_const(Rgb::splat(0.5));
        let zero = t.float_const(0.0);
        let uv = t.add_spectrum(crate::textures::Texture::Uv { mapping: unit_uv() });
        let bumps = t.float_const(0.01);
        let scaled = t.add_spectrum(crate::textures::Texture::Scale(half, half));
        let matte = |kd| MaterialKind::Matte(Matte { kd, sigma: zero });
        assert!(Material::new(matte(half), NONE, &t).has_fixed_lobes());
        // A texture that varies over the surface, a bump map, a texture that is not a
        // constant (even of constants), a mix and an interface: evaluated at each hit.
        assert!(!Material::new(matte(uv), NONE, &t).has_fixed_lobes());
        assert!(!Material::new(matte(half), bumps, &t).has_fixed_lobes());
        assert!(!Material::new(matte(scaled), NONE, &t).has_fixed_lobes());
        let mix = MaterialKind::Mix(Mix {
            m1: 0,
            m2: 0,
            amount: half,
        });
        assert!(!Material::new(mix, NONE, &t).has_fixed_lobes());
        assert!(!Material::new(MaterialKind::Interface, NONE, &t).has_fixed_lobes());
        // The varying one follows its texture.
        let ctx_at = |u: f32| TexCtx {
            uv: vec2(u, 0.0),
            ..Default::default()
        };
        let m = Material::new(matte(uv), NONE, &t);
        let s = si();
        let lobe_at = |u: f32| {
            let b = m
                .bsdf(&[], &s, &ctx_at(u), &t, TransportMode::Radiance)
                .unwrap();
            format!("{:?}", b.lobes())
        };
        assert_ne!(lobe_at(0.2), lobe_at(0.8));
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
            Material::new(m, NONE, &t)
                .bsdf(&[], &s, &ctx, &t, TransportMode::Radiance)
                .map(|b| b.num_components(flags))
        };
        let all = REFLECTION | TRANSMISSION;
        assert_eq!(
            count(
                MaterialKind::Matte(Matte {
                    kd: half,
                    sigma: f0
                }),
                DIFFUSE | all
            ),
            Some(1)
        );
        assert_eq!(
            count(
                MaterialKind::Matte(Matte {
                    kd: zero,
                    sigma: f0
                }),
                DIFFUSE | all
            ),
            Some(0)
        );
        assert_eq!(
            count(
                MaterialKind::Plastic(Plastic {
                    kd: half,
                    ks: half,
                    roughness: f1,
                    remap: true
                }),
                GLOSSY | all
            ),
            Some(1)
        );
        assert_eq!(
            count(MaterialKind::Mirror(Mirror { kr: one }), SPECULAR | all),
            Some(1)
        );
        assert_eq!(
            count(
                MaterialKind::Glass(Glass {
                    kr: one,
                    kt: one,
                    eta,
                    urough: f0,
                    vrough: f0,
                    remap: true
                }),
                SPECULAR | all
            ),
            Some(1)
        );
        assert_eq!(
            count(
                MaterialKind::Glass(Glass {
                    kr: one,
                    kt: one,
                    eta,
                    urough: f1,
                    vrough: f1,
                    remap: true
                }),
                GLOSSY | all
            ),
            Some(2)
        );
        assert_eq!(count(MaterialKind::Interface, all), None);
        // Uber with opacity 0.5 gets a pass-through transmission lobe.
        let u = MaterialKind::Uber(Uber {
            kd: half,
            ks: zero,
            kr: zero,
            kt: zero,
            urough: f1,
            vrough: f1,
            eta,
            opacity: half,
            remap: true,
        });
        assert_eq!(count(u.clone(), SPECULAR | all), Some(1));
        assert_eq!(count(u, DIFFUSE | all), Some(1));
    }

    #[test]
    fn uber_of_index_one_has_no_reflection_lobes_and_the_same_value() {
        let mut t = Textures::default();
        let kd = t.spectrum_const(Rgb::splat(0.64));
        let ks = t.spectrum_const(Rgb::splat(0.3));
        let kr = t.spectrum_const(Rgb::splat(0.2));
        let zero = t.spectrum_const(Rgb::BLACK);
        let one = t.spectrum_const(Rgb::WHITE);
        let rough = t.float_const(0.05);
        let s = si();
        let ctx = tex_ctx(&s, None);
        let bsdf_for = |eta: f32, t: &mut Textures| {
            let eta = t.float_const(eta);
            let m = Material::new(
                MaterialKind::Uber(Uber {
                    kd,
                    ks,
                    kr,
                    kt: zero,
                    urough: rough,
                    vrough: rough,
                    eta,
                    opacity: one,
                    remap: false,
                }),
                NONE,
                t,
            );
            m.bsdf(&[], &s, &ctx, t, TransportMode::Radiance).unwrap()
        };
        let exact = bsdf_for(1.0, &mut t);
        let near = bsdf_for(1.0 + 1e-6, &mut t);
        assert_eq!(exact.num_components(crate::bsdf::ALL), 1);
        assert_eq!(near.num_components(crate::bsdf::ALL), 3);
        // The Fresnel factor of the dropped lobes vanishes as η → 1: the values agree.
        for (wo, wi) in [
            (vec3(0.0, 0.3, 1.0), vec3(0.5, 0.0, 1.0)),
            (vec3(0.1, 0.0, 1.0), vec3(-0.1, 0.0, 1.0)),
            (vec3(0.9, 0.2, 0.3), vec3(-0.8, -0.1, 0.4)),
        ] {
            let (wo, wi) = (wo.normalize(), wi.normalize());
            let (a, b) = (exact.f(wo, wi), near.f(wo, wi));
            assert!((a.g - b.g).abs() < 1e-4 * b.g, "{a:?} vs {b:?}");
            assert!((a.g - 0.64 / std::f32::consts::PI).abs() < 1e-6, "{a:?}");
        }
    }

    #[test]
    fn mix_weights_the_lobes() {
        let mut t = Textures::default();
        let a = t.spectrum_const(Rgb::splat(0.8));
        let b = t.spectrum_const(Rgb::splat(0.4));
        let z = t.float_const(0.0);
        let w = t.spectrum_const(Rgb::splat(0.25));
        let mats = vec![
            Material::new(MaterialKind::Matte(Matte { kd: a, sigma: z }), NONE, &t),
            Material::new(MaterialKind::Matte(Matte { kd: b, sigma: z }), NONE, &t),
            Material::new(
                MaterialKind::Mix(Mix {
                    m1: 0,
                    m2: 1,
                    amount: w,
                }),
                NONE,
                &t,
            ),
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
            mapping: unit_uv(),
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
        let sub = Material::new(
            MaterialKind::Substrate(Substrate {
                kd: half,
                ks: half,
                urough: r,
                vrough: r,
                remap: true,
            }),
            NONE,
            &t,
        )
        .bsdf(&[], &s, &ctx, &t, TransportMode::Radiance)
        .unwrap();
        assert_eq!(sub.num_components(GLOSSY | REFLECTION), 1);
        let tr = Material::new(
            MaterialKind::Translucent(Translucent {
                kd: half,
                ks: half,
                reflect: half,
                transmit: half,
                roughness: r,
                remap: true,
            }),
            NONE,
            &t,
        )
        .bsdf(&[], &s, &ctx, &t, TransportMode::Radiance)
        .unwrap();
        assert_eq!(tr.num_components(DIFFUSE | REFLECTION | TRANSMISSION), 2);
        assert_eq!(tr.num_components(GLOSSY | REFLECTION | TRANSMISSION), 2);
    }
}
