//! The `LightSource` directive: one function per light type (or small family).

use super::{err, Builder};
use crate::geometry::{Transform, Vec3};
use crate::lights::{EnvMap, Light};
use crate::scene::error::{Loc, SceneError};
use crate::scene::params::ParamSet;
use crate::spectrum::Rgb;
use std::path::Path;

/// A point parameter of a light, `d` when absent.
fn p3(ps: &ParamSet, name: &str, d: [f32; 3]) -> Result<Vec3, SceneError> {
    Ok(Vec3::from_array(ps.point3(name)?.unwrap_or(d)))
}

impl Builder {
    /// A light's image map (infinite, goniometric, projection) as pbrt-v3 reads it: float
    /// files as stored, 8-bit files as value / 255 with no sRGB decoding (pbrt-v3's image
    /// reader decodes nothing; only image *textures* apply their `gamma` parameter).
    fn load_light_image(
        &self,
        path: &Path,
        floc: &Loc,
        what: &str,
    ) -> Result<(usize, usize, Vec<Rgb>), SceneError> {
        if !path.exists() {
            return Err(err(
                floc,
                format!("{what} '{}': file not found", path.display()),
            ));
        }
        let img = crate::imageio::read_image(path).map_err(|e| err(floc, e.message))?;
        let texels = img
            .image
            .pixels
            .iter()
            .map(|p| Rgb::from_array(*p))
            .collect();
        Ok((img.image.width, img.image.height, texels))
    }

    // ---- lights ---------------------------------------------------------------------

    /// The `LightSource` directive.
    pub(super) fn light(
        &mut self,
        ty: &str,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let t = self.ctm();
        let dirs = self.dirs(dir);
        let scale = ps.spectrum("scale", &dirs)?.unwrap_or(Rgb::WHITE);
        let light = match ty {
            "point" => Some(point_light(ps, &t, scale, &dirs)?),
            "spot" => Some(spot_light(ps, &t, scale, &dirs)?),
            "distant" => Some(distant_light(ps, &t, scale, &dirs, loc)?),
            "infinite" | "exinfinite" => Some(self.infinite_light(ps, t, scale, loc, dir)?),
            "goniometric" | "projection" => Some(self.point_map_light(ty, ps, t, scale, loc, dir)?),
            other => {
                ps.mark_all_used();
                self.warn_once(
                    &format!("light:{other}"),
                    loc,
                    format!("light \"{other}\" is not supported yet; skipped"),
                );
                None
            }
        };
        if let Some(l) = light {
            self.lights.push(l);
            self.light_locs.push(loc.clone());
            self.light_media.push(self.light_medium());
            self.check_unused(ps, &format!("light \"{ty}\""));
        }
        Ok(())
    }

    /// `infinite` (and `exinfinite`): constant `L`, or an environment map scaled by it.
    fn infinite_light(
        &self,
        ps: &ParamSet,
        t: Transform,
        scale: Rgb,
        loc: &Loc,
        dir: &Path,
    ) -> Result<Light, SceneError> {
        let l = ps.spectrum("L", &self.dirs(dir))?.unwrap_or(Rgb::WHITE) * scale;
        ps.mark_used("samples");
        ps.mark_used("nsamples");
        let map = match ps.string("mapname")? {
            Some(file) => {
                let floc = ps.loc_of("mapname").cloned().unwrap_or_else(|| loc.clone());
                let path = self.resolve(dir, &file);
                let (w, h, texels) = self.load_light_image(&path, &floc, "environment map")?;
                let texels = texels.into_iter().map(|c| c * l).collect();
                EnvMap::new(w, h, texels)
            }
            None => EnvMap::new(1, 1, vec![l]),
        };
        Ok(Light::infinite(t, map))
    }

    /// `goniometric` and `projection`: point lights whose intensity an image modulates.
    fn point_map_light(
        &self,
        ty: &str,
        ps: &ParamSet,
        t: Transform,
        scale: Rgb,
        loc: &Loc,
        dir: &Path,
    ) -> Result<Light, SceneError> {
        let i = ps.spectrum("I", &self.dirs(dir))?.unwrap_or(Rgb::WHITE) * scale;
        let map = match ps.string("mapname")? {
            Some(file) => {
                let floc = ps.loc_of("mapname").cloned().unwrap_or_else(|| loc.clone());
                let path = self.resolve(dir, &file);
                Some(self.load_light_image(&path, &floc, "light image")?)
            }
            None => None,
        };
        let kind = if ty == "goniometric" {
            crate::lights::PointMapKind::Goniometric
        } else {
            projection_kind(ps, &map)?
        };
        let map = map.map(|(w, h, t)| EnvMap::new(w, h, t));
        Ok(crate::lights::point_map_light(t, i, kind, map))
    }
}

/// `point`.
fn point_light(
    ps: &ParamSet,
    t: &Transform,
    scale: Rgb,
    dirs: &[&Path],
) -> Result<Light, SceneError> {
    let i = ps.spectrum("I", dirs)?.unwrap_or(Rgb::WHITE) * scale;
    let from = p3(ps, "from", [0.0; 3])?;
    Ok(Light::Point {
        p: t.point(from),
        i,
    })
}

/// `spot`.
fn spot_light(
    ps: &ParamSet,
    t: &Transform,
    scale: Rgb,
    dirs: &[&Path],
) -> Result<Light, SceneError> {
    let i = ps.spectrum("I", dirs)?.unwrap_or(Rgb::WHITE) * scale;
    let from = p3(ps, "from", [0.0; 3])?;
    let to = p3(ps, "to", [0.0, 0.0, 1.0])?;
    let cone = ps.float_or("coneangle", 30.0)?;
    let delta = ps.float_or("conedeltaangle", 5.0)?;
    Ok(Light::spot(t, from, to, i, cone, delta))
}

/// `distant`: light arriving from `from` towards `to`.
fn distant_light(
    ps: &ParamSet,
    t: &Transform,
    scale: Rgb,
    dirs: &[&Path],
    loc: &Loc,
) -> Result<Light, SceneError> {
    let l = ps.spectrum("L", dirs)?.unwrap_or(Rgb::WHITE) * scale;
    let from = p3(ps, "from", [0.0; 3])?;
    let to = p3(ps, "to", [0.0, 0.0, 1.0])?;
    let w = t.vector(from - to).normalize();
    if w.length_squared() == 0.0 {
        return Err(err(
            loc,
            "distant light: \"from\" and \"to\" are the same point",
        ));
    }
    Ok(Light::Distant {
        w,
        l,
        center: Vec3::ZERO,
        radius: 1.0,
    })
}

/// The projection of a `projection` light: `fov` over the image's aspect ratio.
fn projection_kind(
    ps: &ParamSet,
    map: &Option<(usize, usize, Vec<Rgb>)>,
) -> Result<crate::lights::PointMapKind, SceneError> {
    let fov = ps.float_or("fov", 45.0)?;
    let aspect = match map {
        Some((w, h, _)) => *w as f32 / *h as f32,
        None => 1.0,
    };
    let screen = if aspect > 1.0 {
        [-aspect, aspect, -1.0, 1.0]
    } else {
        [-1.0, 1.0, -1.0 / aspect, 1.0 / aspect]
    };
    let tan_half = (fov.to_radians() / 2.0).tan();
    let corner = (screen[1] * screen[1] + screen[3] * screen[3]).sqrt() * tan_half;
    Ok(crate::lights::PointMapKind::Projection {
        tan_half,
        screen,
        cos_total: corner.atan().cos(),
    })
}
