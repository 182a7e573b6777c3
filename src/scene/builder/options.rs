//! Finishing: the rendering options recorded before `WorldBegin` turned into the film,
//! camera, sampler, pixel filter and integrator, and the final [`Scene`].

use super::{err, Block, Builder, OptionDesc};
use crate::camera::{Camera, Projection};
use crate::film::FilmSettings;
use crate::geometry::{Bounds3, Transform, Vec3};
use crate::integrators::RadiusSchedule;
use crate::integrators::{IntegratorSettings, SppmSettings};
use crate::scene::error::SceneError;
use crate::scene::params::ParamSet;
use crate::scene::{SamplerSettings, Scene};
use crate::shapes::NONE;
use std::path::PathBuf;

/// The largest emitted power (any channel) a light may have.
const MAX_LIGHT_POWER: f32 = 1e30;

impl Builder {
    // ---- finishing ------------------------------------------------------------------

    /// Build the scene after the last directive.
    pub fn finish(mut self) -> Result<Scene, SceneError> {
        if !self.world_begun {
            return Err(SceneError::new(
                "the scene has no WorldBegin: nothing to render",
            ));
        }
        self.finish_geometry();
        let infinite_lights = self.prepare_lights();
        self.check_light_power()?;
        let film = self.film_settings()?;
        let camera = self.make_camera(&film)?;
        let sampler = self.sampler_settings()?;
        let filter = self.pixel_filter()?;
        let integrator = self.integrator_settings()?;
        self.warn_unclosed_block();

        let needs_differentials = self.textures.needs_differentials();
        self.mark_lean_interactions();
        let has_motion =
            camera.motion.is_some() || self.geometry.instances.iter().any(|i| i.motion.is_some());
        Ok(Scene {
            geometry: self.geometry,
            materials: self.materials,
            textures: self.textures,
            lights: self.lights,
            infinite_lights,
            camera,
            film,
            integrator,
            sampler,
            filter,
            needs_differentials,
            // The texts (a scene given as a string has no file) and every file read.
            source_hash: crate::integrators::sppm::state::fnv1a(
                self.source_hash,
                &self.reads.value().to_le_bytes(),
            ),
            has_motion,
            warnings: self.warnings,
            media: self.media,
            medium_interfaces: self.interfaces,
            light_media: self.light_media,
            camera_medium: self.camera_medium,
        })
    }

    /// Marks the quadrics whose hits no shading reads (u, v) or the normal's derivatives
    /// from ([`crate::shapes::quadric::Quadric::lean`]): where every material's lobes are
    /// fixed (constant parameters, no bump map: they read nothing of the hit but its frame)
    /// or it is an interface, and the quadric's alpha texture is absent or constant.
    /// The same test decides whether triangle hits need their normal derivatives
    /// ([`crate::accel::Geometry::skip_normal_derivatives`]): only a material whose lobes
    /// are not fixed (a bump map) reads them.
    fn mark_lean_interactions(&mut self) {
        let read = self
            .materials
            .iter()
            .any(|m| !m.has_fixed_lobes() && !m.is_interface());
        self.geometry.skip_normal_derivatives = !read;
        for q in &mut self.geometry.quadrics {
            q.lean = !read
                && (q.alpha == crate::shapes::NONE
                    || self.textures.float_constant(q.alpha).is_some());
        }
    }

    /// The alpha textures (when some mesh has a mask) and the acceleration structure.
    fn finish_geometry(&mut self) {
        if self
            .geometry
            .meshes
            .iter()
            .any(|m| m.alpha != NONE || m.shadow_alpha != NONE)
        {
            self.geometry.alpha_textures = Some(Box::new(self.textures.clone()));
        }
        let prims = std::mem::take(&mut self.prims);
        self.geometry.finish(prims);
    }

    /// Every light's power must be finite and within what single-precision transport can
    /// carry (photon weights are its power over a probability): else a located error.
    fn check_light_power(&self) -> Result<(), SceneError> {
        for (l, loc) in self.lights.iter().zip(&self.light_locs) {
            let p = l.power().max_component();
            if !(p.is_finite() && p <= MAX_LIGHT_POWER) {
                let what = if l.is_infinite() {
                    "its radiance (L or the map, times scale) over the scene's bounding sphere"
                } else if matches!(l, crate::lights::Light::Area { .. }) {
                    "its L times scale times the shape's area"
                } else {
                    "its intensity or radiance times scale"
                };
                return Err(err(
                    loc,
                    format!("the light's power is {p:e}, more than can be rendered (at most {MAX_LIGHT_POWER:e}): {what} is too large"),
                ));
            }
        }
        Ok(())
    }

    /// Lights preprocessed with the scene's bounds; returns the indices of the infinite ones.
    fn prepare_lights(&mut self) -> Vec<u32> {
        let bounds = self.geometry.bounds();
        let bounds = if bounds.is_empty() {
            Bounds3::new(Vec3::splat(-1.0), Vec3::splat(1.0))
        } else {
            bounds
        };
        for l in &mut self.lights {
            l.preprocess(&bounds);
        }
        self.lights
            .iter()
            .enumerate()
            .filter(|(_, l)| l.is_infinite())
            .map(|(i, _)| i as u32)
            .collect()
    }

    /// The `Film` (and the resolution override).
    fn film_settings(&mut self) -> Result<FilmSettings, SceneError> {
        let mut film = FilmSettings::default();
        if let Some(f) = self.film.take() {
            if f.ty != "image" && f.ty != "rgb" {
                self.warn_once(
                    "film",
                    &f.loc,
                    format!("film \"{}\" is not supported; using \"image\"", f.ty),
                );
            }
            let ps = &f.params;
            film.resolution = [
                ps.int_or("xresolution", 1280)?.clamp(1, 1 << 16) as usize,
                ps.int_or("yresolution", 720)?.clamp(1, 1 << 16) as usize,
            ];
            if let Some((c, l)) = ps.floats("cropwindow")? {
                if c.len() != 4 {
                    return Err(err(
                        l,
                        format!("\"cropwindow\" needs 4 values but has {}", c.len()),
                    ));
                }
                film.crop = [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32];
            }
            film.filename = PathBuf::from(ps.string_or("filename", "pbrt.exr")?);
            film.scale = ps.float_or("scale", 1.0)?;
            film.max_sample_luminance = ps.float_or("maxsampleluminance", f32::INFINITY)?;
            film.diagonal = ps.float_or("diagonal", 35.0)?;
            let ps = f.params;
            self.check_unused(&ps, "the film");
        }

        if let Some(r) = self.resolution_override {
            film.resolution = [r[0].max(1), r[1].max(1)];
        }
        Ok(film)
    }

    /// The `Camera` (perspective by default) for `film`.
    fn make_camera(&mut self, film: &FilmSettings) -> Result<Camera, SceneError> {
        let (desc, camera_to_world) = match self.camera.take() {
            Some((d, t)) => (Some(d), t),
            None => (None, Transform::IDENTITY),
        };
        let empty = ParamSet::default();
        let ps = desc.as_ref().map(|d| &d.params).unwrap_or(&empty);
        let projection = self.camera_projection(desc.as_ref(), ps);
        let [xr, yr] = film.resolution;
        let aspect = ps.float_or("frameaspectratio", xr as f32 / yr as f32)?;
        let screen = match ps.floats("screenwindow")? {
            Some((s, l)) => {
                if s.len() != 4 {
                    return Err(err(
                        l,
                        format!("\"screenwindow\" needs 4 values but has {}", s.len()),
                    ));
                }
                [s[0] as f32, s[1] as f32, s[2] as f32, s[3] as f32]
            }
            None => Camera::default_screen(aspect),
        };
        let mut fov = ps.float_or("fov", 90.0)?;
        if let Some(h) = ps.float("halffov")? {
            if h > 0.0 {
                fov = 2.0 * h;
            }
        }
        let in_range = fov > 0.0 && fov < 180.0;
        let declared_perspective = desc.as_ref().is_none_or(|d| d.ty == "perspective");
        if !declared_perspective && !in_range {
            // An unknown camera type's parameters are not perspective's (the fallback was
            // warned about): keep the default field of view.
            fov = 90.0;
        }
        if matches!(projection, Projection::Perspective) && !(fov > 0.0 && fov < 180.0) {
            let l = ps
                .loc_of("fov")
                .or(ps.loc_of("halffov"))
                .or(desc.as_ref().map(|d| &d.loc));
            return Err(SceneError {
                loc: l.cloned(),
                message: format!(
                    "camera \"perspective\": \"fov\" must lie strictly between 0 and 180 degrees, found {fov}"
                ),
            });
        }
        let lens = ps.float_or("lensradius", 0.0)?;
        let focal = ps.float_or("focaldistance", 1e6)?;
        let shutter = [
            ps.float_or("shutteropen", 0.0)?,
            ps.float_or("shutterclose", 1.0)?,
        ];
        if !(shutter[0].is_finite() && shutter[1].is_finite() && shutter[0] <= shutter[1]) {
            let l = ps.loc_of("shutterclose").or(ps.loc_of("shutteropen"));
            return Err(SceneError {
                loc: l.or(desc.as_ref().map(|d| &d.loc)).cloned(),
                message: format!(
                    "the camera's shutter must open before it closes, found {} and {}",
                    shutter[0], shutter[1]
                ),
            });
        }
        let mut cam = Camera::new(
            projection,
            camera_to_world,
            film.resolution,
            screen,
            fov,
            lens,
            focal,
        )
        .ok_or_else(|| SceneError {
            loc: desc.as_ref().map(|d| d.loc.clone()),
            message: "the camera's parameters give a degenerate projection".into(),
        })?;
        cam.shutter = shutter;
        cam.motion = self.camera_motion.take().map(Box::new);
        if projection == Projection::Realistic {
            let d = desc.as_ref().expect("realistic needs a Camera directive");
            let lens_system = self.realistic_lens(d, film)?;
            cam.lens_system = Some(Box::new(lens_system));
        }
        if let Some(d) = desc {
            self.check_unused(&d.params, &format!("camera \"{}\"", d.ty));
        }
        Ok(cam)
    }

    /// The camera's projection by type; unknown types are warned about and perspective.
    fn camera_projection(&mut self, desc: Option<&OptionDesc>, ps: &ParamSet) -> Projection {
        let ty = desc.map(|d| d.ty.as_str()).unwrap_or("perspective");
        match ty {
            "perspective" => Projection::Perspective,
            "orthographic" => Projection::Orthographic,
            "environment" => Projection::Environment,
            "realistic" => Projection::Realistic,
            other => {
                let l = desc.map(|d| d.loc.clone());
                if let Some(l) = l {
                    self.warn_once(
                        "camera",
                        &l,
                        format!("camera \"{other}\" is not supported yet; using \"perspective\""),
                    );
                }
                ps.mark_all_used();
                Projection::Perspective
            }
        }
    }

    /// The lens system of a `realistic` camera, from its lens file.
    fn realistic_lens(
        &self,
        d: &OptionDesc,
        film: &FilmSettings,
    ) -> Result<crate::camera::realistic::RealisticCamera, SceneError> {
        let ps = &d.params;
        let file = ps
            .string("lensfile")?
            .ok_or_else(|| err(&d.loc, "camera \"realistic\" needs \"string lensfile\""))?;
        let floc = ps
            .loc_of("lensfile")
            .cloned()
            .unwrap_or_else(|| d.loc.clone());
        let cdir = self.camera_dir.clone();
        let path = self.resolve(&cdir, &file);
        let text = crate::fileio::read_regular_text(&path).map_err(|e| {
            err(
                &floc,
                format!(
                    "lens file '{}': {}",
                    path.display(),
                    crate::scene::parser::io_reason(&e)
                ),
            )
        })?;
        let elements = crate::camera::realistic::parse_lens_file(&text)
            .map_err(|e| err(&floc, format!("lens file '{}': {e}", path.display())))?;
        let aperture = ps.float_or("aperturediameter", 1.0)?;
        let focus = ps.float_or("focusdistance", 10.0)?;
        let simple = ps.bool_or("simpleweighting", true)?;
        crate::camera::realistic::RealisticCamera::new(
            elements,
            aperture,
            focus,
            film.diagonal,
            film.resolution,
            simple,
        )
        .map_err(|e| err(&d.loc, format!("realistic camera: {e}")))
    }

    /// The `Sampler` (used by the path tracer).
    fn sampler_settings(&mut self) -> Result<SamplerSettings, SceneError> {
        let mut sampler = SamplerSettings::default();
        if let Some(s) = self.sampler.take() {
            sampler.name = s.ty.clone();
            match s.ty.as_str() {
                "halton" | "random" | "stratified" | "sobol" | "02sequence" | "lowdiscrepancy" => {}
                "maxmindist" => self.warn_once(
                    "sampler",
                    &s.loc,
                    "sampler \"maxmindist\" is not implemented; the (0,2)-sequence sampler is used",
                ),
                other => {
                    self.warn_once(
                        "sampler",
                        &s.loc,
                        format!("sampler \"{other}\" is not supported; \"halton\" is used"),
                    );
                    sampler.name = "halton".into();
                }
            }
            sampler.pixel_samples = s.params.int_or("pixelsamples", 16)?.clamp(1, 1 << 24) as u32;
            sampler.x_samples = s.params.int_or("xsamples", 4)?.clamp(1, 1 << 12) as u32;
            sampler.y_samples = s.params.int_or("ysamples", 4)?.clamp(1, 1 << 12) as u32;
            sampler.jitter = s.params.bool_or("jitter", true)?;
            s.params.mark_used("dimensions");
            self.check_unused(&s.params, &format!("sampler \"{}\"", s.ty));
        }
        Ok(sampler)
    }

    /// The `PixelFilter` (box by default and for unknown types).
    fn pixel_filter(&mut self) -> Result<crate::filters::Filter, SceneError> {
        let Some(f) = self.filter.take() else {
            return Ok(
                crate::filters::Filter::new("box", None, None, None, None, None, None)
                    .expect("box"),
            );
        };
        let ps = &f.params;
        let made = crate::filters::Filter::new(
            &f.ty,
            ps.float("xwidth")?,
            ps.float("ywidth")?,
            ps.float("alpha")?,
            ps.float("B")?,
            ps.float("C")?,
            ps.float("tau")?,
        );
        Ok(match made {
            Some(filt) => {
                self.check_unused(&f.params, &format!("pixel filter \"{}\"", f.ty));
                filt
            }
            None => {
                f.params.mark_all_used();
                self.warn_once(
                    "filter",
                    &f.loc,
                    format!(
                        "pixel filter \"{}\" is not supported; \"box\" is used",
                        f.ty
                    ),
                );
                crate::filters::Filter::new("box", None, None, None, None, None, None).expect("box")
            }
        })
    }

    /// The `Integrator` (SPPM by default and for types Caustica does not have).
    fn integrator_settings(&mut self) -> Result<IntegratorSettings, SceneError> {
        Ok(match self.integrator.take() {
            None => IntegratorSettings::Sppm(SppmSettings::default()),
            Some(i) => match i.ty.as_str() {
                "sppm" => self.sppm_settings(&i)?,
                "path" => self.path_settings(&i, false)?,
                "volpath" => self.path_settings(&i, true)?,
                other => {
                    i.params.mark_all_used();
                    self.warn_once(
                        "integrator",
                        &i.loc,
                        format!("integrator \"{other}\" is not supported; rendering with \"sppm\" and its default settings"),
                    );
                    IntegratorSettings::Sppm(SppmSettings::default())
                }
            },
        })
    }

    /// `Integrator "sppm"`.
    fn sppm_settings(&mut self, i: &OptionDesc) -> Result<IntegratorSettings, SceneError> {
        let ps = &i.params;
        let mut s = SppmSettings::default();
        let iters = ps.int_or("numiterations", 64)?;
        let iters = ps.int_or("iterations", iters)?;
        if iters < 1 {
            return Err(err(
                ps.loc_of("numiterations")
                    .or(ps.loc_of("iterations"))
                    .unwrap_or(&i.loc),
                "sppm: the number of iterations must be at least 1",
            ));
        }
        s.iterations = iters.min(u32::MAX as i64) as u32;
        let md = ps.int_or("maxdepth", 5)?;
        s.max_depth = md.clamp(0, 1 << 16) as u32;
        s.photons_per_iteration = ps.int_or("photonsperiteration", -1)?;
        if s.photons_per_iteration == 0 || s.photons_per_iteration < -1 {
            return Err(err(
                ps.loc_of("photonsperiteration").unwrap_or(&i.loc),
                "sppm: photonsperiteration must be positive (or -1 for one photon per pixel)",
            ));
        }
        let wf = ps.int_or("imagewritefrequency", 0)?;
        s.write_frequency = if wf <= 0 || wf >= 1 << 31 {
            0
        } else {
            wf as u32
        };
        s.adaptive_lights = ps.bool_or("adaptivelights", true)?;
        s.light_strategy = light_strategy(i)?;
        s.radius_schedule = match ps.string_or("radiusschedule", "perpixel")?.as_str() {
            "perpixel" => RadiusSchedule::PerPixel,
            "global" => RadiusSchedule::Global,
            other => {
                return Err(err(
                    ps.loc_of("radiusschedule").unwrap_or(&i.loc),
                    format!("unknown radiusschedule \"{other}\": expected perpixel or global"),
                ))
            }
        };
        s.radius = ps.float_or("radius", 1.0)?;
        if !(s.radius > 0.0) || !s.radius.is_finite() {
            return Err(err(
                ps.loc_of("radius").unwrap_or(&i.loc),
                "sppm: radius must be a positive number",
            ));
        }
        s.volume_radius = ps.float_or("volumeradius", 0.0)?;
        if !(s.volume_radius >= 0.0) || !s.volume_radius.is_finite() {
            return Err(err(
                ps.loc_of("volumeradius").unwrap_or(&i.loc),
                "sppm: volumeradius must be a positive number (or 0: four times radius)",
            ));
        }
        self.check_unused(&i.params, "integrator \"sppm\"");
        Ok(IntegratorSettings::Sppm(s))
    }

    /// `Integrator "path"`.
    fn path_settings(
        &mut self,
        i: &OptionDesc,
        volumetric: bool,
    ) -> Result<IntegratorSettings, SceneError> {
        let ps = &i.params;
        let md = ps.int_or("maxdepth", 5)?;
        let rr = ps.float_or("rrthreshold", 1.0)?;
        let light_strategy = light_strategy(i)?;
        let direct = match ps.string_or("directstrategy", "mis")?.as_str() {
            "mis" => crate::integrators::direct::DirectStrategy::Mis,
            "light" => crate::integrators::direct::DirectStrategy::Light,
            "bsdf" => crate::integrators::direct::DirectStrategy::Bsdf,
            other => {
                return Err(err(
                    ps.loc_of("directstrategy").unwrap_or(&i.loc),
                    format!("unknown directstrategy \"{other}\": expected mis, light or bsdf"),
                ))
            }
        };
        ps.mark_used("pixelbounds");
        let settings = crate::integrators::path::PathSettings {
            max_depth: md.clamp(0, 1 << 16) as u32,
            rr_threshold: rr,
            light_strategy,
            direct,
            volumetric,
        };
        self.check_unused(&i.params, &format!("integrator \"{}\"", i.ty));
        Ok(IntegratorSettings::Path(settings))
    }

    /// A warning for the innermost block left open at the end of the scene.
    fn warn_unclosed_block(&mut self) {
        if !self.stack.is_empty() {
            let (_, kind, l) = self.stack.last().expect("non-empty").clone();
            let what = match kind {
                Block::Attribute => "AttributeBegin",
                Block::Transform => "TransformBegin",
                Block::Object => "ObjectBegin",
            };
            self.warn(&l, format!("{what} without a matching end"));
        }
    }
}

/// An integrator's `lightsamplestrategy`: `spatial` (the light BVH, the default), `uniform`
/// or `power`.
fn light_strategy(i: &OptionDesc) -> Result<crate::integrators::path::LightStrategy, SceneError> {
    let ps = &i.params;
    match ps.string_or("lightsamplestrategy", "spatial")?.as_str() {
        "uniform" => Ok(crate::integrators::path::LightStrategy::Uniform),
        "power" => Ok(crate::integrators::path::LightStrategy::Power),
        "spatial" => Ok(crate::integrators::path::LightStrategy::Bvh),
        other => Err(err(
            ps.loc_of("lightsamplestrategy").unwrap_or(&i.loc),
            format!("unknown lightsamplestrategy \"{other}\": expected uniform, power or spatial"),
        )),
    }
}
