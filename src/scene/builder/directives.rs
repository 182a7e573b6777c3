//! Directive dispatch: [`ParserTarget::directive`] hands each directive to the helper of its
//! group (transforms, coordinate systems and motion, blocks, options, world, materials,
//! lights and shapes, objects, media).

use super::{err, AreaLightDesc, Block, Builder, MaterialDesc, OptionDesc};
use crate::accel::{Instance, PrimInfo, PrimSet, ShapeRef};
use crate::geometry::animated::AnimatedTransform;
use crate::geometry::{matrix_from_pbrt, vec3, Bounds3, Transform};
use crate::scene::error::{Loc, SceneError};
use crate::scene::parser::{ActiveKind, Directive, ParserTarget};
use crate::shapes::NONE;
use std::path::Path;
use std::rc::Rc;

impl ParserTarget for Builder {
    fn sources(&mut self, texts: &[&str]) {
        for t in texts {
            self.source_hash =
                crate::integrators::sppm::state::fnv1a(self.source_hash, t.as_bytes());
        }
    }

    fn directive(&mut self, d: Directive, loc: &Loc, dir: &Path) -> Result<(), SceneError> {
        if self.world_ended {
            return Err(err(loc, "directive after WorldEnd"));
        }
        use Directive as D;
        match d {
            d @ (D::Identity
            | D::Translate(_)
            | D::Scale(_)
            | D::Rotate(..)
            | D::LookAt(_)
            | D::Transform(_)
            | D::ConcatTransform(_)) => self.transform_directive(d, loc),
            d @ (D::CoordinateSystem(_)
            | D::CoordSysTransform(_)
            | D::ActiveTransform(_)
            | D::TransformTimes(..)) => self.coordinate_directive(d, loc),
            d @ (D::TransformBegin
            | D::TransformEnd
            | D::AttributeBegin
            | D::AttributeEnd
            | D::ReverseOrientation) => self.block_directive(d, loc),
            D::Camera(ty, params) => self.camera_directive(ty, params, loc, dir),
            d @ (D::Film(..)
            | D::Sampler(..)
            | D::PixelFilter(..)
            | D::Integrator(..)
            | D::Accelerator(..)) => self.option_directive(d, loc),
            d @ (D::WorldBegin | D::WorldEnd) => self.world_directive(d, loc),
            d @ (D::Material(..)
            | D::MakeNamedMaterial(..)
            | D::NamedMaterial(_)
            | D::Texture { .. }) => self.material_directive(d, loc, dir),
            d @ (D::LightSource(..) | D::AreaLightSource(..) | D::Shape(..)) => {
                self.light_shape_directive(d, loc, dir)
            }
            D::ObjectBegin(name) => self.object_begin(name, loc),
            D::ObjectEnd => self.object_end(loc),
            D::ObjectInstance(name) => self.object_instance(name, loc),
            D::MakeNamedMedium(name, params) => self.make_named_medium(name, &params, loc, dir),
            D::MediumInterface(inside, outside) => self.medium_interface(&inside, &outside, loc),
        }
    }
}

impl Builder {
    /// `Identity`, `Translate`, `Scale`, `Rotate`, `LookAt`, `Transform` and
    /// `ConcatTransform`: changes of the current transform.
    fn transform_directive(&mut self, d: Directive, loc: &Loc) -> Result<(), SceneError> {
        match d {
            Directive::Identity => self.set(Transform::IDENTITY),
            Directive::Translate(v) => self.apply(Transform::translate(vec3(
                v[0] as f32,
                v[1] as f32,
                v[2] as f32,
            ))),
            Directive::Scale(v) => {
                let t = Transform::scale(v[0], v[1], v[2])
                    .ok_or_else(|| err(loc, "Scale by zero makes the transform singular"))?;
                self.apply(t)
            }
            Directive::Rotate(a, axis) => {
                let t = Transform::rotate(a, axis)
                    .ok_or_else(|| err(loc, "Rotate needs a non-zero axis"))?;
                self.apply(t)
            }
            Directive::LookAt(v) => {
                let t = Transform::look_at([v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]])
                    .ok_or_else(|| {
                        err(loc, "LookAt: the eye and target coincide, or \"up\" is parallel to the viewing direction")
                    })?;
                self.apply(t)
            }
            Directive::Transform(m) | Directive::ConcatTransform(m) => {
                let concat = matches!(d, Directive::ConcatTransform(_));
                let t = Transform::from_matrix(matrix_from_pbrt(&m))
                    .ok_or_else(|| err(loc, "the transform matrix is singular"))?;
                if concat {
                    self.apply(t)
                } else {
                    self.set(t)
                }
            }
            other => unreachable!("not a transform directive: {other:?}"),
        }
        self.check_ctm(loc)
    }

    /// The current transform (both keyframes) must stay renderable: its entries and those of
    /// its inverse finite and within ±1e30 (beyond that, single-precision points overflow).
    fn check_ctm(&self, loc: &Loc) -> Result<(), SceneError> {
        for t in &self.gs.ctm {
            let ok = |m: &crate::geometry::Mat4| {
                m.iter().flatten().all(|v| v.is_finite() && v.abs() <= 1e30)
            };
            if !ok(&t.m) || !ok(&t.m_inv) {
                return Err(err(
                    loc,
                    "the transform is too large or too small to render (an entry of it or of its inverse exceeds 1e30)",
                ));
            }
        }
        Ok(())
    }

    /// `CoordinateSystem`, `CoordSysTransform`, `ActiveTransform` and `TransformTimes`.
    fn coordinate_directive(&mut self, d: Directive, loc: &Loc) -> Result<(), SceneError> {
        match d {
            Directive::CoordinateSystem(name) => {
                self.named_coords.insert(name, self.gs.ctm);
            }
            Directive::CoordSysTransform(name) => match self.named_coords.get(&name).copied() {
                Some(t) => {
                    for (i, ti) in t.iter().enumerate() {
                        if self.gs.active[i] {
                            self.gs.ctm[i] = *ti;
                        }
                    }
                }
                None => self.warn(
                    loc,
                    format!("coordinate system \"{name}\" is not defined; ignored"),
                ),
            },
            Directive::ActiveTransform(k) => {
                self.gs.active = match k {
                    ActiveKind::Start => [true, false],
                    ActiveKind::End => [false, true],
                    ActiveKind::All => [true, true],
                }
            }
            Directive::TransformTimes(t0, t1) => {
                self.need_options(loc, "TransformTimes")?;
                if !(t0.is_finite() && t1.is_finite() && t0 <= t1) {
                    return Err(err(
                        loc,
                        format!("TransformTimes needs a start time no later than the end time, found {t0} and {t1}"),
                    ));
                }
                self.transform_times = (t0 as f32, t1 as f32);
            }
            other => unreachable!("not a coordinate-system directive: {other:?}"),
        }
        Ok(())
    }

    /// `TransformBegin`/`TransformEnd`, `AttributeBegin`/`AttributeEnd` and
    /// `ReverseOrientation`.
    fn block_directive(&mut self, d: Directive, loc: &Loc) -> Result<(), SceneError> {
        match d {
            Directive::TransformBegin => {
                self.stack
                    .push((self.gs.clone(), Block::Transform, loc.clone()));
            }
            Directive::TransformEnd => match self.stack.pop() {
                Some((gs, Block::Transform, _)) => {
                    self.gs.ctm = gs.ctm;
                    self.gs.active = gs.active;
                }
                Some(other) => {
                    self.stack.push(other);
                    return Err(err(
                        loc,
                        "TransformEnd does not match the open AttributeBegin/ObjectBegin",
                    ));
                }
                None => return Err(err(loc, "TransformEnd without TransformBegin")),
            },
            Directive::AttributeBegin => {
                self.stack
                    .push((self.gs.clone(), Block::Attribute, loc.clone()));
            }
            Directive::AttributeEnd => match self.stack.pop() {
                Some((gs, Block::Attribute, _)) => self.gs = gs,
                Some(other) => {
                    self.stack.push(other);
                    return Err(err(
                        loc,
                        "AttributeEnd does not match the open TransformBegin/ObjectBegin",
                    ));
                }
                None => return Err(err(loc, "AttributeEnd without AttributeBegin")),
            },
            Directive::ReverseOrientation => {
                self.gs.reverse_orientation = !self.gs.reverse_orientation
            }
            other => unreachable!("not a block directive: {other:?}"),
        }
        Ok(())
    }

    /// `Camera`: records the camera, its motion and the named `camera` coordinate system.
    fn camera_directive(
        &mut self,
        ty: String,
        params: crate::scene::params::ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        self.need_options(loc, "Camera")?;
        let camera_to_world = self.ctm().inverse();
        let end_to_world = self.gs.ctm[1].inverse();
        self.camera_motion = (camera_to_world != end_to_world).then(|| {
            AnimatedTransform::new(
                camera_to_world,
                self.transform_times.0,
                end_to_world,
                self.transform_times.1,
            )
        });
        self.named_coords
            .insert("camera".into(), [camera_to_world, end_to_world]);
        self.camera = Some((
            OptionDesc {
                ty,
                params,
                loc: loc.clone(),
            },
            camera_to_world,
        ));
        self.camera_dir = dir.to_path_buf();
        self.camera_medium = self.gs.medium[1];
        Ok(())
    }

    /// `Film`, `Sampler`, `PixelFilter`, `Integrator` and `Accelerator`.
    fn option_directive(&mut self, d: Directive, loc: &Loc) -> Result<(), SceneError> {
        match d {
            Directive::Film(ty, params) => {
                self.film = Some(self.option("Film", ty, params, loc)?);
            }
            Directive::Sampler(ty, params) => {
                self.sampler = Some(self.option("Sampler", ty, params, loc)?);
            }
            Directive::PixelFilter(ty, params) => {
                self.filter = Some(self.option("PixelFilter", ty, params, loc)?);
            }
            Directive::Integrator(ty, params) => {
                self.integrator = Some(self.option("Integrator", ty, params, loc)?);
            }
            Directive::Accelerator(_, params) => {
                self.need_options(loc, "Accelerator")?;
                params.mark_all_used();
            }
            other => unreachable!("not an option directive: {other:?}"),
        }
        Ok(())
    }

    /// `WorldBegin` and `WorldEnd`.
    fn world_directive(&mut self, d: Directive, loc: &Loc) -> Result<(), SceneError> {
        match d {
            Directive::WorldBegin => {
                if self.world_begun {
                    return Err(err(loc, "a second WorldBegin"));
                }
                self.world_begun = true;
                self.gs.ctm = [Transform::IDENTITY; 2];
                self.gs.active = [true, true];
                self.named_coords.insert("world".into(), self.gs.ctm);
            }
            Directive::WorldEnd => {
                self.need_world(loc, "WorldEnd")?;
                self.world_ended = true;
            }
            other => unreachable!("not a world directive: {other:?}"),
        }
        Ok(())
    }

    /// `Material`, `MakeNamedMaterial`, `NamedMaterial` and `Texture`.
    fn material_directive(
        &mut self,
        d: Directive,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        match d {
            Directive::Material(ty, params) => {
                self.need_world(loc, "Material")?;
                let id = self.make_material(&ty, None, &params, loc, dir)?;
                self.check_unused(&params, &format!("material \"{ty}\""));
                self.gs.material = Some(Rc::new(MaterialDesc {
                    ty,
                    params,
                    loc: loc.clone(),
                    id,
                }));
            }
            Directive::MakeNamedMaterial(name, params) => {
                self.need_world(loc, "MakeNamedMaterial")?;
                let ty = params.string("type")?.ok_or_else(|| {
                    err(
                        loc,
                        format!("MakeNamedMaterial \"{name}\" needs a \"string type\" parameter"),
                    )
                })?;
                let id = self.make_material(&ty, None, &params, loc, dir)?;
                self.check_unused(&params, &format!("material \"{ty}\""));
                let desc = Rc::new(MaterialDesc {
                    ty,
                    params,
                    loc: loc.clone(),
                    id,
                });
                Rc::make_mut(&mut self.gs.named_materials).insert(name, desc);
            }
            Directive::NamedMaterial(name) => {
                self.need_world(loc, "NamedMaterial")?;
                match self.gs.named_materials.get(&name) {
                    Some(d) => self.gs.material = Some(d.clone()),
                    None => return Err(err(loc, format!("undefined named material \"{name}\""))),
                }
            }
            Directive::Texture {
                name,
                ty,
                class,
                params,
            } => {
                self.need_world(loc, "Texture")?;
                self.make_texture(name, &ty, &class, params, loc, dir)?;
            }
            other => unreachable!("not a material directive: {other:?}"),
        }
        Ok(())
    }

    /// `LightSource`, `AreaLightSource` and `Shape`.
    fn light_shape_directive(
        &mut self,
        d: Directive,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        match d {
            Directive::LightSource(ty, params) => {
                self.need_world(loc, "LightSource")?;
                self.light(&ty, &params, loc, dir)?;
            }
            Directive::AreaLightSource(ty, params) => {
                self.need_world(loc, "AreaLightSource")?;
                self.gs.area_light = Some(AreaLightDesc {
                    ty,
                    params: Rc::new(params),
                    loc: loc.clone(),
                    reported: Rc::new(std::cell::Cell::new(false)),
                });
            }
            Directive::Shape(ty, params) => {
                self.need_world(loc, "Shape")?;
                if self.gs.ctm[0] != self.gs.ctm[1] {
                    self.moving_shape(&ty, &params, loc, dir)?;
                } else {
                    self.shape(&ty, &params, loc, dir)?;
                }
            }
            other => unreachable!("not a light or shape directive: {other:?}"),
        }
        Ok(())
    }

    /// `ObjectBegin`: opens an object definition.
    fn object_begin(&mut self, name: String, loc: &Loc) -> Result<(), SceneError> {
        self.need_world(loc, "ObjectBegin")?;
        if self.current_object.is_some() {
            return Err(err(loc, "ObjectBegin inside another object definition"));
        }
        self.stack
            .push((self.gs.clone(), Block::Object, loc.clone()));
        self.current_object = Some((name, Vec::new()));
        Ok(())
    }

    /// `ObjectEnd`: closes the object definition and builds its primitives' BVH.
    fn object_end(&mut self, loc: &Loc) -> Result<(), SceneError> {
        match self.stack.pop() {
            Some((gs, Block::Object, _)) => self.gs = gs,
            Some(other) => {
                self.stack.push(other);
                return Err(err(
                    loc,
                    "ObjectEnd does not match the open AttributeBegin/TransformBegin",
                ));
            }
            None => return Err(err(loc, "ObjectEnd without ObjectBegin")),
        }
        let (name, prims) = self.current_object.take().expect("object open");
        let with_bounds: Vec<(PrimInfo, Bounds3)> = prims
            .into_iter()
            .map(|p| {
                (
                    p,
                    crate::accel::prim_bounds(&self.geometry, p.shape, &self.geometry.object_sets),
                )
            })
            .collect();
        let set = PrimSet::build(with_bounds, &self.geometry);
        self.geometry.object_sets.push(set);
        self.objects
            .insert(name, (self.geometry.object_sets.len() - 1) as u32);
        Ok(())
    }

    /// `ObjectInstance`: places the named object with the current (possibly moving) transform.
    fn object_instance(&mut self, name: String, loc: &Loc) -> Result<(), SceneError> {
        self.need_world(loc, "ObjectInstance")?;
        if self.current_object.is_some() {
            return Err(err(loc, "ObjectInstance inside an object definition"));
        }
        let Some(&set) = self.objects.get(&name) else {
            return Err(err(loc, format!("undefined object \"{name}\"")));
        };
        if self.geometry.object_sets[set as usize].is_empty() {
            return Ok(());
        }
        let t = self.ctm();
        let motion = self.ctm_motion().map(Box::new);
        self.geometry.instances.push(Instance {
            set,
            world_to_instance: t.inverse(),
            instance_to_world: t,
            motion,
        });
        let k = (self.geometry.instances.len() - 1) as u32;
        self.add_prim(ShapeRef::Instance(k), NONE, NONE);
        Ok(())
    }
}
