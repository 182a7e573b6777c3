//! Participating media in the scene language (pbrt-v3):
//!
//! ```text
//! MakeNamedMedium "fog" "string type" "homogeneous"
//!     "rgb sigma_a" [.01 .01 .01] "rgb sigma_s" [.1 .1 .1] "float scale" 1 "float g" 0
//! MakeNamedMedium "smoke" "string type" "heterogeneous" "integer nx" 2 "integer ny" 2
//!     "integer nz" 2 "float density" [...] "point p0" [0 0 0] "point p1" [1 1 1]
//! MediumInterface "inside" "outside"      # "" is vacuum; one name means both sides
//! ```
//!
//! Defaults as pbrt-v3: σa = (.0011, .0024, .014), σs = (2.55, 3.21, 3.77) per unit length,
//! `"string preset"` a measured medium of [`crate::bssrdf::measured`] (in mm⁻¹), `scale` 1,
//! `g` 0; grids span `p0`..`p1` of the medium's space, which is the CTM at `MakeNamedMedium`.
//! The `MediumInterface` current at `Camera` gives the camera's medium (its outside one),
//! at a `LightSource` the light's, and at a `Shape` the two sides of its surface: only a shape
//! whose sides differ changes the medium a ray travels in (as pbrt-v3), and a shape without a
//! material (`Material ""`) is only that boundary.

use super::{err, Builder};
use crate::geometry::vec3;
use crate::media::{DensityGrid, GridMedium, Homogeneous, Medium};
use crate::scene::error::Loc;
use crate::scene::error::SceneError;
use crate::scene::params::ParamSet;
use crate::shapes::NONE;
use crate::spectrum::{rgb, Rgb};
use std::path::Path;

impl Builder {
    /// `MakeNamedMedium "name" ...`: a homogeneous or grid medium under that name.
    pub(super) fn make_named_medium(
        &mut self,
        name: String,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let ty = ps.string("type")?.ok_or_else(|| {
            err(
                loc,
                format!("MakeNamedMedium \"{name}\" has no \"string type\" (homogeneous or heterogeneous)"),
            )
        })?;
        let (sigma_a, sigma_s) = self.medium_coefficients(ps, loc, dir)?;
        let g = ps.float_or("g", 0.0)?;
        let bad = |m: String| err(loc, format!("medium \"{name}\": {m}"));
        let medium = match ty.as_str() {
            "homogeneous" => {
                let h = Homogeneous {
                    sigma_a,
                    sigma_s,
                    g,
                };
                h.validate().map_err(bad)?;
                Medium::Homogeneous(h)
            }
            "heterogeneous" => {
                let grid = density_grid(ps, loc)?;
                let world_to_medium = self.ctm().inverse();
                Medium::Grid(Box::new(
                    GridMedium::new(sigma_a, sigma_s, g, grid, world_to_medium).map_err(bad)?,
                ))
            }
            other => {
                return Err(err(
                    loc,
                    format!("unknown medium type \"{other}\" (homogeneous or heterogeneous)"),
                ))
            }
        };
        self.check_unused(ps, &format!("medium \"{name}\""));
        let id = self.media.len() as u32;
        self.media.push(medium);
        self.named_media.insert(name, id);
        Ok(())
    }

    /// σa and σs with pbrt-v3's defaults, preset and scale.
    fn medium_coefficients(
        &mut self,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(Rgb, Rgb), SceneError> {
        let mut a = rgb(0.0011, 0.0024, 0.014);
        let mut s = rgb(2.55, 3.21, 3.77);
        if let Some(preset) = ps.string("preset")? {
            match crate::media::preset_coefficients(&preset, 1.0) {
                Some((pa, psig)) => (a, s) = (pa, psig),
                None => self.warn(
                    loc,
                    format!("medium preset \"{preset}\" is not known; using the defaults"),
                ),
            }
        }
        let dirs = self.dirs(dir);
        let scale = ps.float_or("scale", 1.0)?;
        let a = ps.spectrum("sigma_a", &dirs)?.unwrap_or(a) * scale;
        let s = ps.spectrum("sigma_s", &dirs)?.unwrap_or(s) * scale;
        Ok((a, s))
    }

    /// `MediumInterface "inside" "outside"`: the media of the shapes, lights and camera
    /// declared after it (in this attribute block).
    pub(super) fn medium_interface(
        &mut self,
        inside: &str,
        outside: &str,
        loc: &Loc,
    ) -> Result<(), SceneError> {
        let inside = self.medium_id(inside, loc)?;
        let outside = self.medium_id(outside, loc)?;
        self.gs.medium = [inside, outside];
        Ok(())
    }

    fn medium_id(&self, name: &str, loc: &Loc) -> Result<u32, SceneError> {
        if name.is_empty() {
            return Ok(NONE);
        }
        self.named_media.get(name).copied().ok_or_else(|| {
            let mut known: Vec<&str> = self.named_media.keys().map(|k| k.as_str()).collect();
            known.sort_unstable();
            let known = if known.is_empty() {
                "no medium is defined".to_string()
            } else {
                format!("defined: {}", known.join(", "))
            };
            err(
                loc,
                format!("unknown medium \"{name}\" (MakeNamedMedium must come first; {known})"),
            )
        })
    }

    /// The medium interface of a shape declared now: an index into the scene's interfaces,
    /// or 0 when its two sides are the same medium (no transition).
    pub(super) fn shape_interface(&mut self) -> u32 {
        let [inside, outside] = self.gs.medium;
        if inside == outside {
            return 0;
        }
        if let Some(k) = self.interfaces.iter().position(|m| *m == [inside, outside]) {
            return k as u32;
        }
        self.interfaces.push([inside, outside]);
        (self.interfaces.len() - 1) as u32
    }

    /// The medium a light declared now sits in (the interface's outside).
    pub(super) fn light_medium(&self) -> u32 {
        self.gs.medium[1]
    }
}

/// The density grid of a `"heterogeneous"` medium.
fn density_grid(ps: &ParamSet, loc: &Loc) -> Result<DensityGrid, SceneError> {
    let dim = |name: &str| -> Result<usize, SceneError> {
        let v = ps.int_or(name, 1)?;
        if !(1..=1 << 16).contains(&v) {
            return Err(err(
                ps.loc_of(name).unwrap_or(loc),
                format!("\"{name}\" must be between 1 and 65536, found {v}"),
            ));
        }
        Ok(v as usize)
    };
    let (nx, ny, nz) = (dim("nx")?, dim("ny")?, dim("nz")?);
    let values: Vec<f32> = match ps.floats("density")? {
        Some((v, _)) => v.iter().map(|&x| x as f32).collect(),
        None => Vec::new(),
    };
    let p0 = ps.point3("p0")?.unwrap_or([0.0; 3]);
    let p1 = ps.point3("p1")?.unwrap_or([1.0; 3]);
    let grid = DensityGrid {
        nx,
        ny,
        nz,
        values,
        p0: vec3(p0[0], p0[1], p0[2]),
        p1: vec3(p1[0], p1[1], p1[2]),
    };
    if let Err(m) = grid.validate() {
        return Err(err(ps.loc_of("density").unwrap_or(loc), m));
    }
    Ok(grid)
}
