//! Float and spectrum textures. Every texturable material parameter is a texture index, so
//! a constant and an image map plug into a material the same way.
//!
//! Scene syntax: `Texture "name" "float"|"spectrum"|"color"|"rgb" "<class>" <params>`.
//!
//! | class | parameters (pbrt-v3 defaults) |
//! |---|---|
//! | `constant` | `value` (1) |
//! | `scale` | `tex1` (1), `tex2` (1) |
//! | `mix` | `tex1` (0), `tex2` (1), `amount` (0.5, float) |
//! | `imagemap` | `filename`, `wrap` (repeat), `trilinear` (false: EWA), `maxanisotropy` (8), `scale` (1), `gamma` (true for 8-bit PNG/TGA/JPEG) |
//! | `checkerboard` | `dimension` (2), `tex1` (1), `tex2` (0), `aamode` (closedform) |
//! | `dots` | `inside` (1), `outside` (0) |
//! | `fbm`, `wrinkled` | `octaves` (8), `roughness` (0.5) |
//! | `windy` | — |
//! | `marble` (spectrum) | `octaves` (8), `roughness` (0.5), `scale` (1), `variation` (0.2) |
//! | `bilerp` | `v00` (0), `v01` (1), `v10` (0), `v11` (1) |
//! | `uv` (spectrum) | — |
//!
//! 2-D textures take a mapping: `mapping` "uv" (`uscale`, `vscale`, `udelta`, `vdelta`),
//! "spherical", "cylindrical" (both in texture space: the CTM at the `Texture` directive) or
//! "planar" (`v1`, `v2`, `udelta`, `vdelta`). 3-D textures use the texture-space point.

pub mod mipmap;
pub mod procedural;

use crate::geometry::{spherical_phi, spherical_theta, Transform, Vec2, Vec3, INV_2PI, INV_PI, PI};
use crate::spectrum::{rgb, Rgb};
use mipmap::MipMap;
use std::sync::Arc;

/// What a texture lookup knows about the point being shaded.
#[derive(Clone, Copy, Debug, Default)]
pub struct TexCtx {
    /// world-space point
    pub p: Vec3,
    /// surface parameterisation
    pub uv: Vec2,
    /// ∂p/∂u
    pub dpdu: Vec3,
    /// ∂p/∂v
    pub dpdv: Vec3,
    /// shading normal
    pub n: Vec3,
    /// screen-space derivatives of p, u and v (zero when unknown)
    pub dpdx: Vec3,
    /// see `dpdx`
    pub dpdy: Vec3,
    /// see `dpdx`
    pub dudx: f32,
    /// see `dpdx`
    pub dudy: f32,
    /// see `dpdx`
    pub dvdx: f32,
    /// see `dpdx`
    pub dvdy: f32,
}

/// How a 2-D texture finds its (s, t) coordinates.
#[derive(Clone, Debug)]
pub enum Mapping2D {
    /// s = su·u + du, t = sv·v + dv
    Uv {
        /// u scale
        su: f32,
        /// v scale
        sv: f32,
        /// u offset
        du: f32,
        /// v offset
        dv: f32,
    },
    /// spherical angles of the texture-space point
    Spherical(Transform),
    /// angle around and height along the texture-space z axis
    Cylindrical(Transform),
    /// projections on two vectors
    Planar {
        /// s axis
        vs: Vec3,
        /// t axis
        vt: Vec3,
        /// s offset
        ds: f32,
        /// t offset
        dt: f32,
    },
}

/// (s, t) and their screen-space derivatives.
#[derive(Clone, Copy, Debug, Default)]
pub struct St {
    /// coordinates
    pub st: [f32; 2],
    /// ∂(s,t)/∂x
    pub dstdx: [f32; 2],
    /// ∂(s,t)/∂y
    pub dstdy: [f32; 2],
}

impl Mapping2D {
    /// Map a shading point.
    pub fn map(&self, c: &TexCtx) -> St {
        match self {
            Mapping2D::Uv { su, sv, du, dv } => St {
                st: [su * c.uv.x + du, sv * c.uv.y + dv],
                dstdx: [su * c.dudx, sv * c.dvdx],
                dstdy: [su * c.dudy, sv * c.dvdy],
            },
            Mapping2D::Spherical(w2t) => {
                let f = |p: Vec3| {
                    let v = (w2t.point(p) - Vec3::ZERO).normalize();
                    [spherical_theta(v) * INV_PI, spherical_phi(v) * INV_2PI]
                };
                forward_differences(c, f)
            }
            Mapping2D::Cylindrical(w2t) => {
                let f = |p: Vec3| {
                    let v = (w2t.point(p) - Vec3::ZERO).normalize();
                    [(PI + v.y.atan2(v.x)) * INV_2PI, v.z]
                };
                forward_differences(c, f)
            }
            Mapping2D::Planar { vs, vt, ds, dt } => St {
                st: [ds + c.p.dot(*vs), dt + c.p.dot(*vt)],
                dstdx: [c.dpdx.dot(*vs), c.dpdx.dot(*vt)],
                dstdy: [c.dpdy.dot(*vs), c.dpdy.dot(*vt)],
            },
        }
    }
}

/// (s, t) of a non-linear mapping with derivatives by forward differences (as pbrt-v3 does,
/// with a step of 0.1 of the screen-space derivative).
fn forward_differences(c: &TexCtx, f: impl Fn(Vec3) -> [f32; 2]) -> St {
    let delta = 0.1f32;
    let st = f(c.p);
    let sx = f(c.p + c.dpdx * delta);
    let sy = f(c.p + c.dpdy * delta);
    let mut dstdx = [(sx[0] - st[0]) / delta, (sx[1] - st[1]) / delta];
    let mut dstdy = [(sy[0] - st[0]) / delta, (sy[1] - st[1]) / delta];
    // The seam of a periodic coordinate: take the short way round.
    for d in [&mut dstdx, &mut dstdy] {
        for v in d.iter_mut() {
            if *v > 0.5 {
                *v = 1.0 - *v;
            } else if *v < -0.5 {
                *v = -(*v + 1.0);
            }
        }
    }
    St { st, dstdx, dstdy }
}

/// The texture-space point of a 3-D texture and its derivatives.
fn map3(w2t: &Transform, c: &TexCtx) -> ([f32; 3], [f32; 3], [f32; 3]) {
    (
        w2t.point(c.p).to_array(),
        w2t.vector(c.dpdx).to_array(),
        w2t.vector(c.dpdy).to_array(),
    )
}

/// Antialiasing of 2-D checkerboards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AaMode {
    /// point sampled
    None,
    /// box-filtered closed form
    ClosedForm,
}

/// A texture whose value type is `f32` (float textures) or [`Rgb`] (spectrum textures);
/// children are indices into the same table.
#[derive(Clone, Debug)]
pub enum Texture<T> {
    /// a constant
    Constant(T),
    /// tex1 · tex2
    Scale(u32, u32),
    /// (1 − amount)·tex1 + amount·tex2 (amount: a float texture)
    Mix {
        /// first
        tex1: u32,
        /// second
        tex2: u32,
        /// float texture
        amount: u32,
    },
    /// an image, MIP-mapped
    Image {
        /// mapping
        mapping: Mapping2D,
        /// the pyramid (shared by textures of the same file and settings)
        map: Arc<MipMap>,
    },
    /// 2-D checkerboard of two textures
    Checkerboard2D {
        /// mapping
        mapping: Mapping2D,
        /// first
        tex1: u32,
        /// second
        tex2: u32,
        /// antialiasing
        aa: AaMode,
    },
    /// 3-D checkerboard
    Checkerboard3D {
        /// world to texture
        w2t: Transform,
        /// first
        tex1: u32,
        /// second
        tex2: u32,
    },
    /// polka dots
    Dots {
        /// mapping
        mapping: Mapping2D,
        /// inside the dots
        inside: u32,
        /// outside
        outside: u32,
    },
    /// fractional Brownian motion
    Fbm {
        /// world to texture
        w2t: Transform,
        /// roughness ω
        omega: f32,
        /// octaves
        octaves: i32,
    },
    /// turbulence
    Wrinkled {
        /// world to texture
        w2t: Transform,
        /// roughness ω
        omega: f32,
        /// octaves
        octaves: i32,
    },
    /// pbrt's "windy" waves
    Windy {
        /// world to texture
        w2t: Transform,
    },
    /// pbrt's marble (spectrum only)
    Marble {
        /// world to texture
        w2t: Transform,
        /// octaves
        octaves: i32,
        /// roughness ω
        omega: f32,
        /// scale
        scale: f32,
        /// variation
        variation: f32,
    },
    /// bilinear interpolation of four values over (s, t)
    Bilerp {
        /// mapping
        mapping: Mapping2D,
        /// values at (0,0), (0,1), (1,0), (1,1)
        v: [T; 4],
    },
    /// (s, t) as a colour (spectrum only)
    Uv {
        /// mapping
        mapping: Mapping2D,
    },
}

/// A float texture.
pub type FloatTexture = Texture<f32>;
/// A spectrum texture.
pub type SpectrumTexture = Texture<Rgb>;

/// All textures of a scene.
#[derive(Clone, Debug, Default)]
pub struct Textures {
    /// float textures
    pub floats: Vec<FloatTexture>,
    /// spectrum textures
    pub spectra: Vec<SpectrumTexture>,
}

/// Values a texture can produce.
trait TexValue: Copy {
    fn from_rgb_texel(c: [f32; 3]) -> Self;
    fn scale(self, s: f32) -> Self;
    fn add(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn zero() -> Self;
    fn noise_value(v: f32) -> Self;
}

impl TexValue for f32 {
    fn from_rgb_texel(c: [f32; 3]) -> f32 {
        // Float image textures read the luminance of each texel (pbrt-v3).
        Rgb::from_array(c).luminance()
    }
    fn scale(self, s: f32) -> f32 {
        self * s
    }
    fn add(self, o: f32) -> f32 {
        self + o
    }
    fn mul(self, o: f32) -> f32 {
        self * o
    }
    fn zero() -> f32 {
        0.0
    }
    fn noise_value(v: f32) -> f32 {
        v
    }
}

impl TexValue for Rgb {
    fn from_rgb_texel(c: [f32; 3]) -> Rgb {
        Rgb::from_array(c)
    }
    fn scale(self, s: f32) -> Rgb {
        self * s
    }
    fn add(self, o: Rgb) -> Rgb {
        self + o
    }
    fn mul(self, o: Rgb) -> Rgb {
        self * o
    }
    fn zero() -> Rgb {
        Rgb::BLACK
    }
    fn noise_value(v: f32) -> Rgb {
        Rgb::splat(v)
    }
}

impl Textures {
    /// Add a float texture; returns its index.
    pub fn add_float(&mut self, t: FloatTexture) -> u32 {
        self.floats.push(t);
        (self.floats.len() - 1) as u32
    }
    /// Add a spectrum texture; returns its index.
    pub fn add_spectrum(&mut self, t: SpectrumTexture) -> u32 {
        self.spectra.push(t);
        (self.spectra.len() - 1) as u32
    }
    /// Constant float texture.
    pub fn float_const(&mut self, v: f32) -> u32 {
        self.add_float(Texture::Constant(v))
    }
    /// Constant spectrum texture.
    pub fn spectrum_const(&mut self, v: Rgb) -> u32 {
        self.add_spectrum(Texture::Constant(v))
    }

    /// The constant value of a float texture, if it is one.
    pub fn float_constant(&self, id: u32) -> Option<f32> {
        match self.floats.get(id as usize)? {
            Texture::Constant(v) => Some(*v),
            _ => None,
        }
    }

    /// The constant value of a spectrum texture, if it is one.
    pub fn spectrum_constant(&self, id: u32) -> Option<Rgb> {
        match self.spectra.get(id as usize)? {
            Texture::Constant(v) => Some(*v),
            _ => None,
        }
    }

    /// True when any texture needs screen-space derivatives (images and procedural ones).
    pub fn needs_differentials(&self) -> bool {
        fn varying<T>(t: &Texture<T>) -> bool {
            !matches!(
                t,
                Texture::Constant(_) | Texture::Scale(..) | Texture::Mix { .. }
            )
        }
        self.floats.iter().any(varying) || self.spectra.iter().any(varying)
    }

    /// Evaluate a float texture.
    #[inline]
    pub fn eval_float(&self, id: u32, ctx: &TexCtx) -> f32 {
        // Constants (most material parameters) inline into the material; the rest is a call.
        match &self.floats[id as usize] {
            Texture::Constant(v) => *v,
            _ => self.eval_float_varying(id, ctx),
        }
    }

    fn eval_float_varying(&self, id: u32, ctx: &TexCtx) -> f32 {
        eval(&self.floats, self, id, ctx, &|t, i, c| t.eval_float(i, c))
    }

    /// Evaluate a spectrum texture.
    #[inline]
    pub fn eval_rgb(&self, id: u32, ctx: &TexCtx) -> Rgb {
        // As in `eval_float`.
        match &self.spectra[id as usize] {
            Texture::Constant(v) => *v,
            _ => self.eval_rgb_varying(id, ctx),
        }
    }

    fn eval_rgb_varying(&self, id: u32, ctx: &TexCtx) -> Rgb {
        match &self.spectra[id as usize] {
            Texture::Marble {
                w2t,
                octaves,
                omega,
                scale,
                variation,
            } => {
                let (p, dx, dy) = map3(w2t, ctx);
                Rgb::from_array(procedural::marble(
                    p, dx, dy, *scale, *variation, *omega, *octaves,
                ))
            }
            Texture::Uv { mapping } => {
                let st = mapping.map(ctx).st;
                rgb(st[0] - st[0].floor(), st[1] - st[1].floor(), 0.0)
            }
            _ => eval(&self.spectra, self, id, ctx, &|t, i, c| t.eval_rgb(i, c)),
        }
    }
}

/// Evaluate texture `id` of `table` (float or spectrum); `sub` evaluates a child of the
/// same table.
fn eval<T: TexValue>(
    table: &[Texture<T>],
    all: &Textures,
    id: u32,
    ctx: &TexCtx,
    sub: &dyn Fn(&Textures, u32, &TexCtx) -> T,
) -> T {
    match &table[id as usize] {
        Texture::Constant(v) => *v,
        Texture::Scale(a, b) => sub(all, *a, ctx).mul(sub(all, *b, ctx)),
        Texture::Mix { tex1, tex2, amount } => {
            let t = all.eval_float(*amount, ctx);
            let a = if t != 1.0 {
                sub(all, *tex1, ctx)
            } else {
                T::zero()
            };
            let b = if t != 0.0 {
                sub(all, *tex2, ctx)
            } else {
                T::zero()
            };
            a.scale(1.0 - t).add(b.scale(t))
        }
        Texture::Image { mapping, map } => {
            let st = mapping.map(ctx);
            T::from_rgb_texel(map.lookup(st.st, st.dstdx, st.dstdy))
        }
        Texture::Checkerboard2D {
            mapping,
            tex1,
            tex2,
            aa,
        } => {
            let st = mapping.map(ctx);
            let mode = match aa {
                AaMode::None => 0,
                AaMode::ClosedForm => 1,
            };
            let w = procedural::checkerboard_2d(
                st.st[0],
                st.st[1],
                st.dstdx[0],
                st.dstdy[0],
                st.dstdx[1],
                st.dstdy[1],
                mode,
            );
            let a = if w != 1.0 {
                sub(all, *tex1, ctx)
            } else {
                T::zero()
            };
            let b = if w != 0.0 {
                sub(all, *tex2, ctx)
            } else {
                T::zero()
            };
            a.scale(1.0 - w).add(b.scale(w))
        }
        Texture::Checkerboard3D { w2t, tex1, tex2 } => {
            let p = w2t.point(ctx.p).to_array();
            if procedural::checkerboard_3d(p) == 0.0 {
                sub(all, *tex1, ctx)
            } else {
                sub(all, *tex2, ctx)
            }
        }
        Texture::Dots {
            mapping,
            inside,
            outside,
        } => {
            let st = mapping.map(ctx).st;
            if procedural::dots(st[0], st[1]) {
                sub(all, *inside, ctx)
            } else {
                sub(all, *outside, ctx)
            }
        }
        Texture::Fbm {
            w2t,
            omega,
            octaves,
        } => {
            let (p, dx, dy) = map3(w2t, ctx);
            T::noise_value(procedural::fbm(p, dx, dy, *omega, *octaves))
        }
        Texture::Wrinkled {
            w2t,
            omega,
            octaves,
        } => {
            let (p, dx, dy) = map3(w2t, ctx);
            T::noise_value(procedural::wrinkled(p, dx, dy, *omega, *octaves))
        }
        Texture::Windy { w2t } => {
            let (p, dx, dy) = map3(w2t, ctx);
            T::noise_value(procedural::windy(p, dx, dy))
        }
        Texture::Bilerp { mapping, v } => {
            let st = mapping.map(ctx).st;
            let (s, t) = (st[0], st[1]);
            v[0].scale((1.0 - s) * (1.0 - t))
                .add(v[1].scale((1.0 - s) * t))
                .add(v[2].scale(s * (1.0 - t)))
                .add(v[3].scale(s * t))
        }
        // Spectrum-only classes are handled by the caller; as floats they are zero.
        Texture::Marble { .. } | Texture::Uv { .. } => T::zero(),
    }
}

/// Screen-space derivatives of a hit from two offset rays (pbrt-v3's
/// `SurfaceInteraction::ComputeDifferentials`): the offset rays meet the tangent plane at
/// p + dpdx and p + dpdy, and (du, dv) follow from dpdu and dpdv.
pub fn differentials(
    p: Vec3,
    n: Vec3,
    dpdu: Vec3,
    dpdv: Vec3,
    rx: &crate::geometry::Ray,
    ry: &crate::geometry::Ray,
) -> Option<(Vec3, Vec3, [f32; 4])> {
    let d = n.dot(p);
    let tx = -(n.dot(rx.o) - d) / n.dot(rx.d);
    let ty = -(n.dot(ry.o) - d) / n.dot(ry.d);
    if !tx.is_finite() || !ty.is_finite() {
        return None;
    }
    let px = rx.at(tx);
    let py = ry.at(ty);
    let dpdx = px - p;
    let dpdy = py - p;
    let an = n.abs();
    let dim = if an.x > an.y && an.x > an.z {
        [1, 2]
    } else if an.y > an.z {
        [0, 2]
    } else {
        [0, 1]
    };
    let a = [[dpdu[dim[0]], dpdv[dim[0]]], [dpdu[dim[1]], dpdv[dim[1]]]];
    let solve = |b: [f32; 2]| -> [f32; 2] {
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det.abs() < 1e-10 {
            return [0.0, 0.0];
        }
        let x0 = (a[1][1] * b[0] - a[0][1] * b[1]) / det;
        let x1 = (a[0][0] * b[1] - a[1][0] * b[0]) / det;
        if x0.is_finite() && x1.is_finite() {
            [x0, x1]
        } else {
            [0.0, 0.0]
        }
    };
    let [dudx, dvdx] = solve([dpdx[dim[0]], dpdx[dim[1]]]);
    let [dudy, dvdy] = solve([dpdy[dim[0]], dpdy[dim[1]]]);
    Some((dpdx, dpdy, [dudx, dvdx, dudy, dvdy]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::rgb;

    #[test]
    fn constant_scale_mix() {
        let mut t = Textures::default();
        let a = t.float_const(0.5);
        let b = t.float_const(4.0);
        let s = t.add_float(FloatTexture::Scale(a, b));
        let ctx = TexCtx::default();
        assert_eq!(t.eval_float(s, &ctx), 2.0);
        let m = t.add_float(FloatTexture::Mix {
            tex1: a,
            tex2: b,
            amount: a,
        });
        assert_eq!(t.eval_float(m, &ctx), 0.5 * 0.5 + 0.5 * 4.0);
        let c1 = t.spectrum_const(rgb(1.0, 0.0, 0.0));
        let c2 = t.spectrum_const(rgb(0.0, 1.0, 0.0));
        let mixed = t.add_spectrum(SpectrumTexture::Mix {
            tex1: c1,
            tex2: c2,
            amount: a,
        });
        assert_eq!(t.eval_rgb(mixed, &ctx), rgb(0.5, 0.5, 0.0));
        let sc = t.add_spectrum(SpectrumTexture::Scale(c1, mixed));
        assert_eq!(t.eval_rgb(sc, &ctx), rgb(0.5, 0.0, 0.0));
        assert_eq!(t.float_constant(a), Some(0.5));
        assert_eq!(t.float_constant(s), None);
    }

    fn ctx_at(u: f32, v: f32, p: Vec3) -> TexCtx {
        TexCtx {
            p,
            uv: Vec2 { x: u, y: v },
            ..Default::default()
        }
    }

    #[test]
    fn uv_mapping_and_uv_texture() {
        let m = Mapping2D::Uv {
            su: 2.0,
            sv: 3.0,
            du: 0.25,
            dv: -0.5,
        };
        let mut c = ctx_at(0.5, 0.5, Vec3::ZERO);
        c.dudx = 0.1;
        c.dvdy = 0.2;
        let st = m.map(&c);
        assert_eq!(st.st, [1.25, 1.0]);
        assert_eq!(st.dstdx, [0.2, 0.0]);
        assert!((st.dstdy[1] - 0.6).abs() < 1e-6);
        let mut t = Textures::default();
        let id = t.add_spectrum(Texture::Uv { mapping: m });
        let v = t.eval_rgb(id, &ctx_at(0.6, 0.9, Vec3::ZERO));
        // s = 1.45 → 0.45, t = 2.2 → 0.2
        assert!(
            (v.r - 0.45).abs() < 1e-5 && (v.g - 0.2).abs() < 1e-5 && v.b == 0.0,
            "{v:?}"
        );
    }

    #[test]
    fn spherical_cylindrical_planar_mappings() {
        let sph = Mapping2D::Spherical(Transform::IDENTITY);
        assert!(
            sph.map(&ctx_at(0.0, 0.0, crate::geometry::vec3(0.0, 0.0, 2.0)))
                .st[0]
                .abs()
                < 1e-6
        );
        let st = sph
            .map(&ctx_at(0.0, 0.0, crate::geometry::vec3(0.0, 3.0, 0.0)))
            .st;
        assert!(
            (st[0] - 0.5).abs() < 1e-6 && (st[1] - 0.25).abs() < 1e-6,
            "{st:?}"
        );
        let cyl = Mapping2D::Cylindrical(Transform::IDENTITY);
        let st = cyl
            .map(&ctx_at(0.0, 0.0, crate::geometry::vec3(-1.0, 0.0, 0.0)))
            .st;
        // atan2(0, −1) = π → (π + π)/2π = 1
        assert!((st[0] - 1.0).abs() < 1e-6 && st[1] == 0.0, "{st:?}");
        let pl = Mapping2D::Planar {
            vs: crate::geometry::vec3(1.0, 0.0, 0.0),
            vt: crate::geometry::vec3(0.0, 0.0, 1.0),
            ds: 0.5,
            dt: 0.0,
        };
        let st = pl
            .map(&ctx_at(0.0, 0.0, crate::geometry::vec3(2.0, 7.0, 3.0)))
            .st;
        assert_eq!(st, [2.5, 3.0]);
    }

    #[test]
    fn checkerboard_bilerp_dots_values() {
        let mut t = Textures::default();
        let a = t.float_const(10.0);
        let b = t.float_const(20.0);
        let uv = Mapping2D::Uv {
            su: 1.0,
            sv: 1.0,
            du: 0.0,
            dv: 0.0,
        };
        let cb = t.add_float(Texture::Checkerboard2D {
            mapping: uv.clone(),
            tex1: a,
            tex2: b,
            aa: AaMode::None,
        });
        assert_eq!(t.eval_float(cb, &ctx_at(0.5, 0.5, Vec3::ZERO)), 10.0);
        assert_eq!(t.eval_float(cb, &ctx_at(1.5, 0.5, Vec3::ZERO)), 20.0);
        assert_eq!(t.eval_float(cb, &ctx_at(1.5, 1.5, Vec3::ZERO)), 10.0);
        let cb3 = t.add_float(Texture::Checkerboard3D {
            w2t: Transform::IDENTITY,
            tex1: a,
            tex2: b,
        });
        assert_eq!(
            t.eval_float(cb3, &ctx_at(0.0, 0.0, crate::geometry::vec3(0.5, 0.5, 1.5))),
            20.0
        );
        let bl = t.add_float(Texture::Bilerp {
            mapping: uv.clone(),
            v: [1.0, 2.0, 3.0, 4.0],
        });
        // (1−s)(1−t)·1 + (1−s)t·2 + s(1−t)·3 + st·4 at s = 0.25, t = 0.5
        let want = 0.75 * 0.5 * 1.0 + 0.75 * 0.5 * 2.0 + 0.25 * 0.5 * 3.0 + 0.25 * 0.5 * 4.0;
        assert!((t.eval_float(bl, &ctx_at(0.25, 0.5, Vec3::ZERO)) - want).abs() < 1e-6);
        let dots = t.add_float(Texture::Dots {
            mapping: uv,
            inside: a,
            outside: b,
        });
        let vals: Vec<f32> = (0..400)
            .map(|i| t.eval_float(dots, &ctx_at(i as f32 * 0.05, 0.3, Vec3::ZERO)))
            .collect();
        assert!(vals.contains(&10.0) && vals.contains(&20.0));
        assert!(vals.iter().all(|v| *v == 10.0 || *v == 20.0));
    }

    #[test]
    fn image_texture_reads_texels_with_t_up() {
        // 2×2 image, top row red / green, bottom row blue / white (file order: top first).
        let px = vec![
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
        ];
        let map = Arc::new(MipMap::new(
            2,
            2,
            px,
            mipmap::WrapMode::Clamp,
            mipmap::FilterMode::Trilinear,
            8.0,
        ));
        let mut t = Textures::default();
        let mapping = Mapping2D::Uv {
            su: 1.0,
            sv: 1.0,
            du: 0.0,
            dv: 0.0,
        };
        let id = t.add_spectrum(Texture::Image {
            mapping: mapping.clone(),
            map: map.clone(),
        });
        let at = |s: f32, tt: f32| t.eval_rgb(id, &ctx_at(s, tt, Vec3::ZERO));
        // (s, t) = (0.25, 0.25) is the bottom-left texel: blue.
        assert_eq!(at(0.25, 0.25), rgb(0.0, 0.0, 1.0));
        assert_eq!(at(0.75, 0.75), rgb(0.0, 1.0, 0.0));
        // Float image textures read luminance.
        let f = t.add_float(Texture::Image { mapping, map });
        let y = t.eval_float(f, &ctx_at(0.25, 0.75, Vec3::ZERO));
        assert!((y - rgb(1.0, 0.0, 0.0).luminance()).abs() < 1e-6);
        // A wide footprint averages everything.
        let mut c = ctx_at(0.5, 0.5, Vec3::ZERO);
        c.dudx = 4.0;
        c.dvdy = 4.0;
        let avg = t.eval_rgb(id, &c);
        assert!(
            (avg.r - 0.5).abs() < 1e-3 && (avg.b - 0.5).abs() < 1e-3,
            "{avg:?}"
        );
    }

    #[test]
    fn differentials_of_a_plane_seen_head_on() {
        use crate::geometry::{vec3, Ray};
        // Plane z = 0 with u = x, v = y; rays from z = 1 one unit apart in x and y.
        let r = |x: f32, y: f32| Ray::new(vec3(x, y, 1.0), vec3(0.0, 0.0, -1.0), f32::INFINITY);
        let (dpdx, dpdy, duv) = differentials(
            vec3(0.0, 0.0, 0.0),
            vec3(0.0, 0.0, 1.0),
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 1.0, 0.0),
            &r(0.5, 0.0),
            &r(0.0, 0.25),
        )
        .unwrap();
        assert!((dpdx - vec3(0.5, 0.0, 0.0)).length() < 1e-6);
        assert!((dpdy - vec3(0.0, 0.25, 0.0)).length() < 1e-6);
        assert_eq!(duv, [0.5, 0.0, 0.0, 0.25]);
    }
}
