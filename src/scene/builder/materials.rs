//! Materials: one function per material type (or small family), dispatched from
//! [`Builder::make_material`], and the material a shape uses.

use super::{err, Builder};
use crate::materials::{Material, MaterialKind};
use crate::scene::error::{Loc, SceneError};
use crate::scene::params::ParamSet;
use crate::shapes::NONE;
use crate::spectral;
use crate::spectrum::Rgb;
use std::path::Path;
use std::sync::Arc;

/// Whether roughness values are remapped to α (`remaproughness`), the shape's overriding the
/// material's.
fn remap(geom: Option<&ParamSet>, ps: &ParamSet) -> Result<bool, SceneError> {
    match geom {
        Some(g) if g.has("remaproughness") => g.bool_or("remaproughness", true),
        _ => ps.bool_or("remaproughness", true),
    }
}

impl Builder {
    // ---- materials ------------------------------------------------------------------

    /// Build material `ty` from its parameters `mp`, overridden by the shape's `geom`.
    pub(super) fn make_material(
        &mut self,
        ty: &str,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<u32, SceneError> {
        let kind = match ty {
            "matte" => self.matte(geom, mp, dir)?,
            "plastic" => self.plastic(geom, mp, dir)?,
            "mirror" => self.mirror(geom, mp, dir)?,
            "glass" => self.glass(geom, mp, dir)?,
            "metal" => self.metal(geom, mp, dir)?,
            "uber" => self.uber(geom, mp, dir)?,
            "substrate" => self.substrate(geom, mp, dir)?,
            "translucent" => self.translucent(geom, mp, dir)?,
            "mix" => self.mix_material(geom, mp, loc, dir)?,
            "disney" => self.disney(geom, mp, dir)?,
            "hair" => self.hair(geom, mp, dir)?,
            "fourier" => self.fourier(mp, loc, dir)?,
            "subsurface" | "kdsubsurface" => self.subsurface_material(ty, geom, mp, loc, dir)?,
            "" | "none" | "interface" => MaterialKind::Interface,
            other => self.unknown_material(other, mp, loc, dir)?,
        };
        self.check_material_values(&kind, geom, mp, loc)?;
        let bump = self.float_tex_opt(geom, mp, "bumpmap")?.unwrap_or(NONE);
        mp.mark_used("type");
        self.materials
            .push(Material::new(kind, bump, &self.textures));
        Ok((self.materials.len() - 1) as u32)
    }

    /// Values that cannot be rendered: an index of refraction that is not positive is an
    /// error (pbrt-v3 renders NaN); negative roughness and negative reflectances are warned
    /// about and treated as 0 (as pbrt-v3 clamps them). Only constant parameters can be
    /// checked here; textures are clamped where they are evaluated.
    fn check_material_values(
        &mut self,
        kind: &MaterialKind,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        loc: &Loc,
    ) -> Result<(), SceneError> {
        use MaterialKind as K;
        let at = |names: &[&str]| -> Loc {
            names
                .iter()
                .find_map(|n| geom.and_then(|g| g.loc_of(n)).or(mp.loc_of(n)))
                .unwrap_or(loc)
                .clone()
        };
        let etas: Vec<u32> = match kind {
            K::Glass(m) => vec![m.eta],
            K::Uber(m) => vec![m.eta],
            K::Disney(m) => vec![m.v[1]],
            K::Hair(m) => vec![m.eta],
            _ => vec![],
        };
        for id in etas {
            if let Some(v) = self.textures.float_constant(id) {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(err(
                        &at(&["index", "eta"]),
                        format!("the index of refraction must be positive, found {v}"),
                    ));
                }
            }
        }
        let rough: Vec<(u32, &str)> = match kind {
            K::Plastic(m) => vec![(m.roughness, "roughness")],
            K::Glass(m) => vec![(m.urough, "uroughness"), (m.vrough, "vroughness")],
            K::Metal(m) => vec![(m.urough, "uroughness"), (m.vrough, "vroughness")],
            K::Uber(m) => vec![(m.urough, "uroughness"), (m.vrough, "vroughness")],
            K::Substrate(m) => vec![(m.urough, "uroughness"), (m.vrough, "vroughness")],
            K::Translucent(m) => vec![(m.roughness, "roughness")],
            _ => vec![],
        };
        for (id, name) in rough {
            if let Some(v) = self.textures.float_constant(id) {
                if v < 0.0 {
                    let l = at(&[name, "roughness"]);
                    self.warn(&l, format!("negative roughness {v} is treated as 0"));
                }
            }
        }
        let spectra: Vec<(u32, &str)> = match kind {
            K::Matte(m) => vec![(m.kd, "Kd")],
            K::Plastic(m) => vec![(m.kd, "Kd"), (m.ks, "Ks")],
            K::Mirror(m) => vec![(m.kr, "Kr")],
            K::Glass(m) => vec![(m.kr, "Kr"), (m.kt, "Kt")],
            K::Uber(m) => vec![(m.kd, "Kd"), (m.ks, "Ks"), (m.kr, "Kr"), (m.kt, "Kt")],
            K::Substrate(m) => vec![(m.kd, "Kd"), (m.ks, "Ks")],
            K::Translucent(m) => vec![
                (m.kd, "Kd"),
                (m.ks, "Ks"),
                (m.reflect, "reflect"),
                (m.transmit, "transmit"),
            ],
            K::Disney(m) => vec![(m.color, "color")],
            _ => vec![],
        };
        for (id, name) in spectra {
            if let Some(v) = self.textures.spectrum_constant(id) {
                if v.to_array().iter().any(|c| !(c.abs() <= 1e30)) {
                    return Err(err(
                        &at(&[name]),
                        format!("\"{name}\" is [{:e} {:e} {:e}]: values beyond ±1e30 cannot be rendered (single-precision transport overflows)", v.r, v.g, v.b),
                    ));
                }
                if v.to_array().iter().any(|c| *c < 0.0) {
                    let l = at(&[name]);
                    self.warn(
                        &l,
                        format!("negative values of \"{name}\" are treated as 0"),
                    );
                }
            }
        }
        Ok(())
    }

    /// `matte`.
    fn matte(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        Ok(MaterialKind::Matte(crate::materials::Matte {
            kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.5))?,
            sigma: self.float_tex(geom, mp, "sigma", 0.0)?,
        }))
    }

    /// `plastic`.
    fn plastic(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        Ok(MaterialKind::Plastic(crate::materials::Plastic {
            kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.25))?,
            ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.25))?,
            roughness: self.float_tex(geom, mp, "roughness", 0.1)?,
            remap: remap(geom, mp)?,
        }))
    }

    /// `mirror`.
    fn mirror(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        Ok(MaterialKind::Mirror(crate::materials::Mirror {
            kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::splat(0.9))?,
        }))
    }

    /// `glass` (`eta`, or the older `index`).
    fn glass(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let eta = match self.float_tex_opt(geom, mp, "eta")? {
            Some(e) => e,
            None => self.float_tex(geom, mp, "index", 1.5)?,
        };
        Ok(MaterialKind::Glass(crate::materials::Glass {
            kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::WHITE)?,
            kt: self.spectrum_tex(geom, mp, dir, "Kt", Rgb::WHITE)?,
            eta,
            urough: self.float_tex(geom, mp, "uroughness", 0.0)?,
            vrough: self.float_tex(geom, mp, "vroughness", 0.0)?,
            remap: remap(geom, mp)?,
        }))
    }

    /// `metal` (copper by default).
    fn metal(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let (ceta, ck) = spectral::copper_eta_k();
        let eta = self.spectrum_tex(geom, mp, dir, "eta", Rgb::from_array(ceta))?;
        let k = self.spectrum_tex(geom, mp, dir, "k", Rgb::from_array(ck))?;
        let rough = self.float_tex(geom, mp, "roughness", 0.01)?;
        let urough = self.float_tex_opt(geom, mp, "uroughness")?.unwrap_or(rough);
        let vrough = self.float_tex_opt(geom, mp, "vroughness")?.unwrap_or(rough);
        Ok(MaterialKind::Metal(crate::materials::Metal {
            eta,
            k,
            urough,
            vrough,
            remap: remap(geom, mp)?,
        }))
    }

    /// `uber`.
    fn uber(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let rough = self.float_tex(geom, mp, "roughness", 0.1)?;
        let urough = self.float_tex_opt(geom, mp, "uroughness")?.unwrap_or(rough);
        let vrough = self.float_tex_opt(geom, mp, "vroughness")?.unwrap_or(rough);
        let eta = match self.float_tex_opt(geom, mp, "eta")? {
            Some(e) => e,
            None => self.float_tex(geom, mp, "index", 1.5)?,
        };
        Ok(MaterialKind::Uber(crate::materials::Uber {
            kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.25))?,
            ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.25))?,
            kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::BLACK)?,
            kt: self.spectrum_tex(geom, mp, dir, "Kt", Rgb::BLACK)?,
            urough,
            vrough,
            eta,
            opacity: self.spectrum_tex(geom, mp, dir, "opacity", Rgb::WHITE)?,
            remap: remap(geom, mp)?,
        }))
    }

    /// `substrate`.
    fn substrate(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        Ok(MaterialKind::Substrate(crate::materials::Substrate {
            kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.5))?,
            ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.5))?,
            urough: self.float_tex(geom, mp, "uroughness", 0.1)?,
            vrough: self.float_tex(geom, mp, "vroughness", 0.1)?,
            remap: remap(geom, mp)?,
        }))
    }

    /// `translucent`.
    fn translucent(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        Ok(MaterialKind::Translucent(crate::materials::Translucent {
            kd: self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.25))?,
            ks: self.spectrum_tex(geom, mp, dir, "Ks", Rgb::splat(0.25))?,
            reflect: self.spectrum_tex(geom, mp, dir, "reflect", Rgb::splat(0.5))?,
            transmit: self.spectrum_tex(geom, mp, dir, "transmit", Rgb::splat(0.5))?,
            roughness: self.float_tex(geom, mp, "roughness", 0.1)?,
            remap: remap(geom, mp)?,
        }))
    }

    /// `mix`: two named materials blended by `amount`.
    fn mix_material(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let pick = |which: &str| -> Result<u32, SceneError> {
            let name = mp
                .string(which)?
                .ok_or_else(|| err(loc, format!("mix material needs \"string {which}\"")))?;
            match self.gs.named_materials.get(&name) {
                Some(d) => Ok(d.id),
                None => Err(err(
                    mp.loc_of(which).unwrap_or(loc),
                    format!("undefined named material \"{name}\""),
                )),
            }
        };
        let m1 = pick("namedmaterial1")?;
        let m2 = pick("namedmaterial2")?;
        Ok(MaterialKind::Mix(crate::materials::Mix {
            m1,
            m2,
            amount: self.spectrum_tex(geom, mp, dir, "amount", Rgb::splat(0.5))?,
        }))
    }

    /// `disney`.
    fn disney(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let names = [
            ("metallic", 0.0),
            ("eta", 1.5),
            ("roughness", 0.5),
            ("speculartint", 0.0),
            ("anisotropic", 0.0),
            ("sheen", 0.0),
            ("sheentint", 0.5),
            ("clearcoat", 0.0),
            ("clearcoatgloss", 1.0),
            ("spectrans", 0.0),
            ("flatness", 0.0),
            ("difftrans", 1.0),
        ];
        let mut v = [0u32; 12];
        for (o, (n, d)) in v.iter_mut().zip(names) {
            *o = self.float_tex(geom, mp, n, d)?;
        }
        mp.mark_used("scatterdistance");
        Ok(MaterialKind::Disney(crate::materials::Disney {
            color: self.spectrum_tex(geom, mp, dir, "color", Rgb::splat(0.5))?,
            v,
            thin: mp.bool_or("thin", false)?,
        }))
    }

    /// `hair`: absorption from `sigma_a`, `color` or the melanin concentrations.
    fn hair(
        &mut self,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let sigma_a = if mp.has("sigma_a") {
            crate::materials::HairAbsorption::SigmaA(self.spectrum_tex(
                geom,
                mp,
                dir,
                "sigma_a",
                Rgb::BLACK,
            )?)
        } else if mp.has("color") {
            crate::materials::HairAbsorption::Color(self.spectrum_tex(
                geom,
                mp,
                dir,
                "color",
                Rgb::WHITE,
            )?)
        } else {
            let eu = self.float_tex(
                geom,
                mp,
                "eumelanin",
                if mp.has("pheomelanin") { 0.0 } else { 1.3 },
            )?;
            let ph = self.float_tex(geom, mp, "pheomelanin", 0.0)?;
            crate::materials::HairAbsorption::Melanin(eu, ph)
        };
        Ok(MaterialKind::Hair(crate::materials::Hair {
            sigma_a,
            eta: self.float_tex(geom, mp, "eta", 1.55)?,
            beta_m: self.float_tex(geom, mp, "beta_m", 0.3)?,
            beta_n: self.float_tex(geom, mp, "beta_n", 0.3)?,
            alpha: self.float_tex(geom, mp, "alpha", 2.0)?,
        }))
    }

    /// `fourier`: a measured BSDF file, read once per scene.
    fn fourier(
        &mut self,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let file = mp
            .string("bsdffile")?
            .ok_or_else(|| err(loc, "fourier material needs \"string bsdffile\""))?;
        let floc = mp
            .loc_of("bsdffile")
            .cloned()
            .unwrap_or_else(|| loc.clone());
        let path = self.resolve(dir, &file);
        let key = path.display().to_string();
        let table = match self.fourier_cache.get(&key) {
            Some(t) => *t,
            None => {
                if !path.exists() {
                    return Err(err(
                        &floc,
                        format!("BSDF file '{}': file not found", path.display()),
                    ));
                }
                let t = crate::bsdf::ext::fourier::read_bsdf_file(&path)
                    .map_err(|e| err(&floc, format!("BSDF file '{}': {e}", path.display())))?;
                // Tables live as long as the program (lobes are plain values).
                let t: &'static crate::bsdf::ext::fourier::FourierTable = Box::leak(Box::new(t));
                self.fourier_cache.insert(key, t);
                t
            }
        };
        Ok(MaterialKind::Fourier(crate::materials::Fourier { table }))
    }

    /// A material type Caustica does not have: warned about once, `matte` used instead.
    fn unknown_material(
        &mut self,
        other: &str,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        self.warn_once(
            &format!("material:{other}"),
            loc,
            format!("material \"{other}\" is not supported yet; using \"matte\" instead"),
        );
        mp.mark_all_used();
        Ok(MaterialKind::Matte(crate::materials::Matte {
            kd: self.spectrum_tex(None, &ParamSet::default(), dir, "Kd", Rgb::splat(0.5))?,
            sigma: self.textures.float_const(0.0),
        }))
    }

    /// A constant float parameter, the shape's overriding the material's (as pbrt-v3).
    fn float_param(
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        name: &str,
        default: f32,
    ) -> Result<f32, SceneError> {
        match geom {
            Some(g) if g.has(name) => g.float_or(name, default),
            _ => mp.float_or(name, default),
        }
    }

    /// The profile table for (g, η), computed once per scene.
    fn bssrdf_table(&mut self, g: f32, eta: f32) -> Arc<crate::bssrdf::BssrdfTable> {
        let key = (g.to_bits(), eta.to_bits());
        self.bssrdf_tables
            .entry(key)
            .or_insert_with(|| Arc::new(crate::bssrdf::BssrdfTable::new(g, eta)))
            .clone()
    }

    /// `subsurface` and `kdsubsurface` (pbrt-v3's parameters and defaults).
    fn subsurface_material(
        &mut self,
        ty: &str,
        geom: Option<&ParamSet>,
        mp: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<MaterialKind, SceneError> {
        let located = |name: &str| mp.loc_of(name).cloned().unwrap_or_else(|| loc.clone());
        let eta = Self::float_param(geom, mp, "eta", 1.33)?;
        if !(eta > 0.0 && eta.is_finite()) {
            return Err(err(
                &located("eta"),
                format!("{ty}: \"eta\" must be positive, found {eta}"),
            ));
        }
        let scale = Self::float_param(geom, mp, "scale", 1.0)?;
        let mut g = Self::float_param(geom, mp, "g", 0.0)?;
        if !(g > -1.0 && g < 1.0) {
            return Err(err(
                &located("g"),
                format!("{ty}: \"g\" must lie in (-1, 1), found {g}"),
            ));
        }
        let remap = remap(geom, mp)?;
        let boundary = crate::materials::Boundary {
            kr: self.spectrum_tex(geom, mp, dir, "Kr", Rgb::WHITE)?,
            kt: self.spectrum_tex(geom, mp, dir, "Kt", Rgb::WHITE)?,
            urough: self.float_tex(geom, mp, "uroughness", 0.0)?,
            vrough: self.float_tex(geom, mp, "vroughness", 0.0)?,
            remap,
            eta,
        };
        if ty == "kdsubsurface" {
            let kd = self.spectrum_tex(geom, mp, dir, "Kd", Rgb::splat(0.5))?;
            let mfp = self.spectrum_tex(geom, mp, dir, "mfp", Rgb::WHITE)?;
            return Ok(MaterialKind::KdSubsurface(crate::materials::KdSubsurface {
                boundary,
                kd,
                mfp,
                scale,
                table: self.bssrdf_table(g, eta),
            }));
        }
        let (sa, ss) = Self::subsurface_medium(mp, &located, &mut g)?;
        let sigma_a = self.spectrum_tex(geom, mp, dir, "sigma_a", sa)?;
        let sigma_s = self.spectrum_tex(geom, mp, dir, "sigma_s", ss)?;
        Ok(MaterialKind::Subsurface(crate::materials::Subsurface {
            boundary,
            sigma_a,
            sigma_s,
            scale,
            table: self.bssrdf_table(g, eta),
        }))
    }

    /// `subsurface`'s default σa and σs: a measured medium's (`name`, which sets `g` to 0) or
    /// whole milk's.
    fn subsurface_medium(
        mp: &ParamSet,
        located: &dyn Fn(&str) -> Loc,
        g: &mut f32,
    ) -> Result<(Rgb, Rgb), SceneError> {
        // pbrt-v3's default medium is whole milk's, in mm⁻¹.
        let (mut sa, mut ss) = (
            crate::spectrum::rgb(0.0011, 0.0024, 0.014),
            crate::spectrum::rgb(2.55, 3.21, 3.77),
        );
        if let Some(name) = mp.string("name")? {
            match crate::bssrdf::measured::lookup(&name) {
                Some((a, s)) => {
                    sa = Rgb::from_array(a);
                    ss = Rgb::from_array(s);
                    // The table holds reduced scattering coefficients: g must be 0.
                    *g = 0.0;
                }
                None => {
                    return Err(err(
                        &located("name"),
                        format!(
                            "subsurface: unknown measured medium \"{name}\" (known: {})",
                            crate::bssrdf::measured::names()
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    ))
                }
            }
        }
        Ok((sa, ss))
    }

    pub(super) fn default_material(&mut self, dir: &Path, loc: &Loc) -> Result<u32, SceneError> {
        if let Some(id) = self.default_material {
            return Ok(id);
        }
        let id = self.make_material("matte", None, &ParamSet::default(), loc, dir)?;
        self.default_material = Some(id);
        Ok(id)
    }

    /// The material for a shape: the current one, rebuilt if the shape overrides any of
    /// its parameters (pbrt-v3 lets shape parameters override material parameters).
    pub(super) fn material_for_shape(
        &mut self,
        shape_params: &ParamSet,
        dir: &Path,
        loc: &Loc,
    ) -> Result<u32, SceneError> {
        let Some(desc) = self.gs.material.clone() else {
            return self.default_material(dir, loc);
        };
        let overrides = shape_params
            .iter()
            .any(|p| !p.name.is_empty() && desc_uses(&desc.ty, &p.name));
        if overrides {
            self.make_material(&desc.ty, Some(shape_params), &desc.params, &desc.loc, dir)
        } else {
            Ok(desc.id)
        }
    }
}

/// Material parameter names by material type (for shape overrides).
fn desc_uses(ty: &str, name: &str) -> bool {
    let common = ["bumpmap"];
    let names: &[&str] = match ty {
        "matte" => &["Kd", "sigma"],
        "plastic" => &["Kd", "Ks", "roughness", "remaproughness"],
        "mirror" => &["Kr"],
        "glass" => &[
            "Kr",
            "Kt",
            "eta",
            "index",
            "uroughness",
            "vroughness",
            "remaproughness",
        ],
        "metal" => &[
            "eta",
            "k",
            "roughness",
            "uroughness",
            "vroughness",
            "remaproughness",
        ],
        "uber" => &[
            "Kd",
            "Ks",
            "Kr",
            "Kt",
            "roughness",
            "uroughness",
            "vroughness",
            "eta",
            "index",
            "opacity",
            "remaproughness",
        ],
        _ => &[],
    };
    names.contains(&name) || common.contains(&name)
}
