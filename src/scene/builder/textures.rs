//! The `Texture` directive: texture parameters of materials, one function per texture class,
//! 2-D mappings and image maps.

use super::{err, Builder, UNKNOWN_TEXTURE};
use crate::geometry::Vec3;
use crate::scene::error::{Loc, SceneError};
use crate::scene::params::ParamSet;
use crate::spectrum::Rgb;
use crate::textures::mipmap::{FilterMode, MipMap, WrapMode};
use crate::textures::{AaMode, Mapping2D, Texture};
use std::path::Path;
use std::rc::Rc;
use std::sync::Arc;

/// The largest magnitude of an image texture's value that is rendered as is (beyond it,
/// single-precision transport overflows after a bounce or two).
const MAX_TEXEL: f32 = 1e30;

impl Builder {
    // ---- textures -------------------------------------------------------------------

    pub(super) fn float_tex(
        &mut self,
        geom: Option<&ParamSet>,
        mat: &ParamSet,
        name: &str,
        default: f32,
    ) -> Result<u32, SceneError> {
        for ps in geom.into_iter().chain(std::iter::once(mat)) {
            if let Some((tname, loc)) = ps.texture(name)? {
                return match self.gs.float_textures.get(&tname) {
                    Some(&UNKNOWN_TEXTURE) => Ok(self.textures.float_const(default)),
                    Some(&id) => Ok(id),
                    None => Err(err(&loc, format!("undefined float texture \"{tname}\""))),
                };
            }
            if let Some(v) = ps.float(name)? {
                return Ok(self.textures.float_const(v));
            }
        }
        Ok(self.textures.float_const(default))
    }

    pub(super) fn float_tex_opt(
        &mut self,
        geom: Option<&ParamSet>,
        mat: &ParamSet,
        name: &str,
    ) -> Result<Option<u32>, SceneError> {
        let present = geom.map(|g| g.has(name)).unwrap_or(false) || mat.has(name);
        if present {
            Ok(Some(self.float_tex(geom, mat, name, 0.0)?))
        } else {
            Ok(None)
        }
    }

    pub(super) fn spectrum_tex(
        &mut self,
        geom: Option<&ParamSet>,
        mat: &ParamSet,
        dir: &Path,
        name: &str,
        default: Rgb,
    ) -> Result<u32, SceneError> {
        for ps in geom.into_iter().chain(std::iter::once(mat)) {
            if let Some((tname, loc)) = ps.texture(name)? {
                return match self.gs.spectrum_textures.get(&tname) {
                    Some(&UNKNOWN_TEXTURE) => Ok(self.textures.spectrum_const(default)),
                    Some(&id) => Ok(id),
                    None => Err(err(&loc, format!("undefined spectrum texture \"{tname}\""))),
                };
            }
            if let Some(v) = ps.spectrum(name, &self.dirs(dir))? {
                return Ok(self.textures.spectrum_const(v));
            }
        }
        Ok(self.textures.spectrum_const(default))
    }

    /// The `Texture` directive: builds texture `class` of type `ty` and names it `name`.
    pub(super) fn make_texture(
        &mut self,
        name: String,
        ty: &str,
        class: &str,
        params: ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let is_float = match ty {
            "float" => true,
            "spectrum" | "color" | "rgb" => false,
            other => {
                return Err(err(
                    loc,
                    format!("unknown texture type \"{other}\": expected \"float\" or \"spectrum\""),
                ))
            }
        };
        let ps = &params;
        let id = match (is_float, class) {
            (_, "constant") => Some(self.constant_texture(is_float, ps, dir)?),
            (_, "scale") => Some(self.scale_texture(is_float, ps, dir)?),
            (_, "mix") => Some(self.mix_texture(is_float, ps, dir)?),
            (_, "imagemap") => Some(self.image_texture(is_float, ps, loc, dir)?),
            (_, "checkerboard") => Some(self.checkerboard_texture(is_float, ps, loc, dir)?),
            (_, "dots") => Some(self.dots_texture(is_float, ps, dir)?),
            (_, "fbm") | (_, "wrinkled") | (_, "windy") => {
                Some(self.noise_texture(is_float, class, ps)?)
            }
            (false, "marble") => Some(self.marble_texture(ps)?),
            (_, "bilerp") => Some(self.bilerp_texture(is_float, ps, dir)?),
            (false, "uv") => Some(self.uv_texture(ps)?),
            _ => None,
        };
        let id = match id {
            Some(id) => {
                self.check_unused(&params, &format!("texture \"{class}\""));
                id
            }
            None => {
                params.mark_all_used();
                self.warn_once(
                    &format!("texture:{class}"),
                    loc,
                    format!("texture class \"{class}\" is not supported yet; parameters using it get their default value"),
                );
                UNKNOWN_TEXTURE
            }
        };
        if is_float {
            Rc::make_mut(&mut self.gs.float_textures).insert(name, id);
        } else {
            Rc::make_mut(&mut self.gs.spectrum_textures).insert(name, id);
        }
        Ok(())
    }

    /// `constant`: `value`.
    fn constant_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        if is_float {
            self.float_tex(None, params, "value", 1.0)
        } else {
            self.spectrum_tex(None, params, dir, "value", Rgb::WHITE)
        }
    }

    /// `scale`: the product of `tex1` and `tex2`.
    fn scale_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        if is_float {
            let a = self.float_tex(None, params, "tex1", 1.0)?;
            let b = self.float_tex(None, params, "tex2", 1.0)?;
            Ok(self.textures.add_float(Texture::Scale(a, b)))
        } else {
            let a = self.spectrum_tex(None, params, dir, "tex1", Rgb::WHITE)?;
            let b = self.spectrum_tex(None, params, dir, "tex2", Rgb::WHITE)?;
            Ok(self.textures.add_spectrum(Texture::Scale(a, b)))
        }
    }

    /// `mix`: `tex1` and `tex2` blended by `amount`.
    fn mix_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        if is_float {
            let tex1 = self.float_tex(None, params, "tex1", 0.0)?;
            let tex2 = self.float_tex(None, params, "tex2", 1.0)?;
            let amount = self.float_tex(None, params, "amount", 0.5)?;
            Ok(self.textures.add_float(Texture::Mix { tex1, tex2, amount }))
        } else {
            let tex1 = self.spectrum_tex(None, params, dir, "tex1", Rgb::BLACK)?;
            let tex2 = self.spectrum_tex(None, params, dir, "tex2", Rgb::WHITE)?;
            let amount = self.float_tex(None, params, "amount", 0.5)?;
            Ok(self
                .textures
                .add_spectrum(Texture::Mix { tex1, tex2, amount }))
        }
    }

    /// `imagemap`: an image file through a 2-D mapping.
    fn image_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        let mapping = self.mapping(params)?;
        let map = self.image_map(params, loc, dir)?;
        Ok(if is_float {
            self.textures.add_float(Texture::Image { mapping, map })
        } else {
            self.textures.add_spectrum(Texture::Image { mapping, map })
        })
    }

    /// `checkerboard`: 2-D (through a mapping, with an antialiasing mode) or 3-D.
    fn checkerboard_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        let dim = params.int_or("dimension", 2)?;
        let aa = match params.string_or("aamode", "closedform")?.as_str() {
            "none" => AaMode::None,
            "closedform" => AaMode::ClosedForm,
            other => {
                let l = params.loc_of("aamode").unwrap_or(loc).clone();
                self.warn(
                    &l,
                    format!("checkerboard aamode \"{other}\" is unknown; using closedform"),
                );
                AaMode::ClosedForm
            }
        };
        if dim != 2 && dim != 3 {
            let l = params.loc_of("dimension").unwrap_or(loc);
            return Err(err(
                l,
                format!("checkerboard dimension must be 2 or 3, found {dim}"),
            ));
        }
        let mapping = if dim == 2 {
            Some(self.mapping(params)?)
        } else {
            None
        };
        let w2t = self.ctm().inverse();
        if is_float {
            let tex1 = self.float_tex(None, params, "tex1", 1.0)?;
            let tex2 = self.float_tex(None, params, "tex2", 0.0)?;
            Ok(self.textures.add_float(match mapping {
                Some(mapping) => Texture::Checkerboard2D {
                    mapping,
                    tex1,
                    tex2,
                    aa,
                },
                None => Texture::Checkerboard3D { w2t, tex1, tex2 },
            }))
        } else {
            let tex1 = self.spectrum_tex(None, params, dir, "tex1", Rgb::WHITE)?;
            let tex2 = self.spectrum_tex(None, params, dir, "tex2", Rgb::BLACK)?;
            Ok(self.textures.add_spectrum(match mapping {
                Some(mapping) => Texture::Checkerboard2D {
                    mapping,
                    tex1,
                    tex2,
                    aa,
                },
                None => Texture::Checkerboard3D { w2t, tex1, tex2 },
            }))
        }
    }

    /// `dots`: polka dots of `inside` on `outside`.
    fn dots_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        let mapping = self.mapping(params)?;
        if is_float {
            let inside = self.float_tex(None, params, "inside", 1.0)?;
            let outside = self.float_tex(None, params, "outside", 0.0)?;
            Ok(self.textures.add_float(Texture::Dots {
                mapping,
                inside,
                outside,
            }))
        } else {
            let inside = self.spectrum_tex(None, params, dir, "inside", Rgb::WHITE)?;
            let outside = self.spectrum_tex(None, params, dir, "outside", Rgb::BLACK)?;
            Ok(self.textures.add_spectrum(Texture::Dots {
                mapping,
                inside,
                outside,
            }))
        }
    }

    /// `fbm`, `wrinkled` and `windy`: the noise textures.
    fn noise_texture(
        &mut self,
        is_float: bool,
        class: &str,
        params: &ParamSet,
    ) -> Result<u32, SceneError> {
        let w2t = self.ctm().inverse();
        let octaves = params.int_or("octaves", 8)?.clamp(0, 64) as i32;
        let omega = params.float_or("roughness", 0.5)?;
        let make = |c: &str| -> (Texture<f32>, Texture<Rgb>) {
            match c {
                "fbm" => (
                    Texture::Fbm {
                        w2t,
                        omega,
                        octaves,
                    },
                    Texture::Fbm {
                        w2t,
                        omega,
                        octaves,
                    },
                ),
                "wrinkled" => (
                    Texture::Wrinkled {
                        w2t,
                        omega,
                        octaves,
                    },
                    Texture::Wrinkled {
                        w2t,
                        omega,
                        octaves,
                    },
                ),
                _ => (Texture::Windy { w2t }, Texture::Windy { w2t }),
            }
        };
        let (f, sp) = make(class);
        Ok(if is_float {
            self.textures.add_float(f)
        } else {
            self.textures.add_spectrum(sp)
        })
    }

    /// `marble` (spectrum only).
    fn marble_texture(&mut self, params: &ParamSet) -> Result<u32, SceneError> {
        let w2t = self.ctm().inverse();
        Ok(self.textures.add_spectrum(Texture::Marble {
            w2t,
            octaves: params.int_or("octaves", 8)?.clamp(0, 64) as i32,
            omega: params.float_or("roughness", 0.5)?,
            scale: params.float_or("scale", 1.0)?,
            variation: params.float_or("variation", 0.2)?,
        }))
    }

    /// `bilerp`: bilinear interpolation of the four corner values.
    fn bilerp_texture(
        &mut self,
        is_float: bool,
        params: &ParamSet,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        let mapping = self.mapping(params)?;
        if is_float {
            let v = [
                params.float_or("v00", 0.0)?,
                params.float_or("v01", 1.0)?,
                params.float_or("v10", 0.0)?,
                params.float_or("v11", 1.0)?,
            ];
            Ok(self.textures.add_float(Texture::Bilerp { mapping, v }))
        } else {
            let d = self.dirs(dir);
            let v = [
                params.spectrum("v00", &d)?.unwrap_or(Rgb::BLACK),
                params.spectrum("v01", &d)?.unwrap_or(Rgb::WHITE),
                params.spectrum("v10", &d)?.unwrap_or(Rgb::BLACK),
                params.spectrum("v11", &d)?.unwrap_or(Rgb::WHITE),
            ];
            Ok(self.textures.add_spectrum(Texture::Bilerp { mapping, v }))
        }
    }

    /// `uv` (spectrum only): the mapped (s, t) as red and green.
    fn uv_texture(&mut self, params: &ParamSet) -> Result<u32, SceneError> {
        let mapping = self.mapping(params)?;
        Ok(self.textures.add_spectrum(Texture::Uv { mapping }))
    }

    /// A 2-D texture mapping from pbrt parameters (`mapping` and its parameters).
    fn mapping(&mut self, ps: &ParamSet) -> Result<Mapping2D, SceneError> {
        let w2t = self.ctm().inverse();
        let kind = ps.string_or("mapping", "uv")?;
        Ok(match kind.as_str() {
            "uv" => Mapping2D::Uv {
                su: ps.float_or("uscale", 1.0)?,
                sv: ps.float_or("vscale", 1.0)?,
                du: ps.float_or("udelta", 0.0)?,
                dv: ps.float_or("vdelta", 0.0)?,
            },
            "spherical" => Mapping2D::Spherical(w2t),
            "cylindrical" => Mapping2D::Cylindrical(w2t),
            "planar" => Mapping2D::Planar {
                vs: Vec3::from_array(ps.vector3("v1")?.unwrap_or([1.0, 0.0, 0.0])),
                vt: Vec3::from_array(ps.vector3("v2")?.unwrap_or([0.0, 1.0, 0.0])),
                ds: ps.float_or("udelta", 0.0)?,
                dt: ps.float_or("vdelta", 0.0)?,
            },
            other => {
                let l = ps.loc_of("mapping").cloned();
                return Err(SceneError {
                    loc: l,
                    message: format!(
                        "unknown texture mapping \"{other}\": expected uv, spherical, cylindrical or planar"
                    ),
                });
            }
        })
    }

    /// Load (or reuse) the MIP map of an `imagemap` texture.
    fn image_map(
        &mut self,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<Arc<MipMap>, SceneError> {
        let file = ps
            .string("filename")?
            .ok_or_else(|| err(loc, "imagemap needs \"string filename\""))?;
        let floc = ps
            .loc_of("filename")
            .cloned()
            .unwrap_or_else(|| loc.clone());
        let path = self.resolve(dir, &file);
        let lower = file.to_ascii_lowercase();
        let eight_bit_ext = [".png", ".tga", ".jpg", ".jpeg"]
            .iter()
            .any(|e| lower.ends_with(e));
        let gamma = ps.bool_or("gamma", eight_bit_ext)?;
        let scale = ps.float_or("scale", 1.0)?;
        let trilinear = ps.bool_or("trilinear", false)?;
        let max_aniso = ps.float_or("maxanisotropy", 8.0)?;
        let wrap = match ps.string_or("wrap", "repeat")?.as_str() {
            "repeat" => WrapMode::Repeat,
            "black" => WrapMode::Black,
            "clamp" => WrapMode::Clamp,
            other => {
                let l = ps.loc_of("wrap").unwrap_or(loc);
                return Err(err(
                    l,
                    format!("unknown wrap mode \"{other}\": expected repeat, black or clamp"),
                ));
            }
        };
        let key = format!(
            "{}|{gamma}|{}|{trilinear}|{}|{wrap:?}",
            path.display(),
            scale.to_bits(),
            max_aniso.to_bits()
        );
        if let Some(m) = self.image_cache.get(&key) {
            return Ok(m.clone());
        }
        if !path.exists() {
            return Err(err(
                &floc,
                format!("image texture '{}': file not found", path.display()),
            ));
        }
        let img = crate::imageio::read_image(&path).map_err(|e| err(&floc, e.message))?;
        let mut out_of_range = 0usize;
        let pixels: Vec<[f32; 3]> = img
            .image
            .pixels
            .iter()
            .map(|p| {
                let c = if gamma {
                    p.map(crate::imageio::srgb_to_linear)
                } else {
                    *p
                };
                c.map(|v| {
                    let v = v * scale;
                    if v.is_nan() || v.abs() > MAX_TEXEL {
                        out_of_range += 1;
                    }
                    if v.is_nan() {
                        0.0
                    } else {
                        v.clamp(-MAX_TEXEL, MAX_TEXEL)
                    }
                })
            })
            .collect();
        if out_of_range > 0 {
            self.warn(
                &floc,
                format!(
                    "image texture '{}': {out_of_range} values (times \"scale\") are NaN or beyond ±{MAX_TEXEL:e}; they are brought into that range (NaN to 0)",
                    path.display()
                ),
            );
        }
        let filter = if trilinear {
            FilterMode::Trilinear
        } else {
            FilterMode::Ewa
        };
        let map = Arc::new(MipMap::new(
            img.image.width,
            img.image.height,
            pixels,
            wrap,
            filter,
            max_aniso,
        ));
        self.image_cache.insert(key, map.clone());
        Ok(map)
    }
}
