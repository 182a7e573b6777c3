//! The `Shape` directive: one function per shape type, dispatched from [`Builder::shape`],
//! and what shapes share (area lights, meshes, moving shapes).

use super::{err, Builder};
use crate::accel::{Instance, PrimInfo, PrimSet, ShapeRef};
use crate::geometry::animated::AnimatedTransform;
use crate::geometry::{vec2, vec3, Bounds3, Transform, Vec3};
use crate::lights::{AreaShape, Light};
use crate::scene::error::{Loc, SceneError};
use crate::scene::params::ParamSet;
use crate::shapes::{loopsubdiv, ply, Quadric, QuadricKind, TriangleMesh, NONE};
use crate::spectrum::Rgb;
use std::path::Path;

/// Builds the kind of one quadric from its parameters.
type QuadricParams = fn(&ParamSet) -> Result<QuadricKind, SceneError>;

impl Builder {
    // ---- shapes ---------------------------------------------------------------------

    /// The current transform's motion over `TransformTimes`, when its start and end differ.
    pub(super) fn ctm_motion(&self) -> Option<AnimatedTransform> {
        let [a, b] = self.gs.ctm;
        (a != b)
            .then(|| AnimatedTransform::new(a, self.transform_times.0, b, self.transform_times.1))
    }

    /// A shape whose transform moves during the shutter (pbrt-v3's animated shapes): built in
    /// its own object space as a one-shape object and placed by a moving instance. As in
    /// pbrt-v3 it cannot be an area light; inside an object definition (where instances
    /// cannot nest) the start transform is used.
    pub(super) fn moving_shape(
        &mut self,
        ty: &str,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        if self.current_object.is_some() {
            self.warn_once(
                "motion-object",
                loc,
                "moving shapes inside an object definition are not supported; the start transform is used",
            );
            return self.shape(ty, ps, loc, dir);
        }
        let motion = self.ctm_motion().expect("the transform moves");
        let saved = (self.gs.ctm, self.gs.area_light.take());
        if saved.1.is_some() {
            self.warn_once(
                "motion-arealight",
                loc,
                "a moving shape cannot be an area light (as in pbrt-v3); it does not emit",
            );
        }
        self.gs.ctm = [Transform::IDENTITY; 2];
        self.current_object = Some((String::new(), Vec::new()));
        let built = self.shape(ty, ps, loc, dir);
        let (_, prims) = self.current_object.take().expect("object open");
        self.gs.ctm = saved.0;
        self.gs.area_light = saved.1;
        built?;
        let with_bounds: Vec<(PrimInfo, Bounds3)> = prims
            .into_iter()
            .map(|p| {
                let b =
                    crate::accel::prim_bounds(&self.geometry, p.shape, &self.geometry.object_sets);
                (p, b)
            })
            .collect();
        if with_bounds.is_empty() {
            return Ok(());
        }
        let set = PrimSet::build(with_bounds, &self.geometry);
        if set.is_empty() {
            return Ok(());
        }
        self.geometry.object_sets.push(set);
        let set = (self.geometry.object_sets.len() - 1) as u32;
        let t = self.gs.ctm[0];
        self.geometry.instances.push(Instance {
            set,
            world_to_instance: t.inverse(),
            instance_to_world: t,
            motion: Some(Box::new(motion)),
        });
        let k = (self.geometry.instances.len() - 1) as u32;
        self.add_prim(ShapeRef::Instance(k), NONE, NONE);
        Ok(())
    }

    pub(super) fn add_prim(&mut self, shape: ShapeRef, material: u32, area_light: u32) {
        let info = PrimInfo {
            shape,
            material,
            area_light,
            alpha: NONE,
            medium: self.shape_interface(),
        };
        match &mut self.current_object {
            Some((_, prims)) => prims.push(info),
            None => self.prims.push(info),
        }
    }

    fn area_light_params(
        &mut self,
        loc: &Loc,
        dir: &Path,
    ) -> Result<Option<(Rgb, bool)>, SceneError> {
        let Some(al) = self.gs.area_light.clone() else {
            return Ok(None);
        };
        if self.current_object.is_some() {
            self.warn_once(
                "arealight-instance",
                loc,
                "area lights are not supported inside object instances (as in pbrt-v3); the shape does not emit",
            );
            return Ok(None);
        }
        match al.ty.as_str() {
            "diffuse" | "area" => {
                let l = al
                    .params
                    .spectrum("L", &self.dirs(dir))?
                    .unwrap_or(Rgb::WHITE);
                let scale = al
                    .params
                    .spectrum("scale", &self.dirs(dir))?
                    .unwrap_or(Rgb::WHITE);
                let two_sided = al.params.bool_or("twosided", false)?;
                al.params.mark_used("nsamples");
                al.params.mark_used("samples");
                if !al.reported.replace(true) {
                    self.check_unused(&al.params, &format!("area light \"{}\"", al.ty));
                }
                Ok(Some((l * scale, two_sided)))
            }
            other => {
                self.warn_once(
                    &format!("arealight:{other}"),
                    &al.loc,
                    format!("area light \"{other}\" is not supported; the shape does not emit"),
                );
                Ok(None)
            }
        }
    }

    /// Where the current area light was declared.
    fn area_light_loc(&self) -> Loc {
        self.gs
            .area_light
            .as_ref()
            .map(|a| a.loc.clone())
            .expect("an area light is set")
    }

    fn add_mesh(&mut self, mesh: TriangleMesh, material: u32, emit: Option<(Rgb, bool)>) {
        let mesh_id = self.geometry.meshes.len() as u32;
        let n = mesh.len();
        self.geometry.meshes.push(mesh);
        for tri in 0..n as u32 {
            let light = match emit {
                Some((l, two_sided)) => {
                    let m = &self.geometry.meshes[mesh_id as usize];
                    let area = m.area(tri as usize);
                    let normal = m.constant_oriented_normal(tri as usize);
                    self.lights.push(Light::Area {
                        shape: AreaShape::Triangle {
                            mesh: mesh_id,
                            tri,
                            normal,
                        },
                        l,
                        two_sided,
                        area,
                    });
                    self.light_locs.push(self.area_light_loc());
                    self.light_media.push(self.light_medium());
                    (self.lights.len() - 1) as u32
                }
                None => NONE,
            };
            self.add_prim(ShapeRef::Triangle { mesh: mesh_id, tri }, material, light);
        }
    }

    fn build_mesh(
        &self,
        positions: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
        tangents: Option<Vec<Vec3>>,
        uvs: Option<Vec<crate::geometry::Vec2>>,
        indices: Vec<u32>,
    ) -> TriangleMesh {
        let t = self.ctm();
        TriangleMesh {
            p: positions.iter().map(|p| t.point(*p)).collect(),
            n: normals.map(|v| v.iter().map(|n| t.normal(*n).normalize()).collect()),
            s: tangents.map(|v| v.iter().map(|s| t.vector(*s)).collect()),
            uv: uvs,
            indices,
            flip_normals: self.gs.reverse_orientation ^ t.swaps_handedness(),
            alpha: self.current_alpha.0,
            shadow_alpha: self.current_alpha.1,
        }
    }

    /// The `Shape` directive: the material and alpha masks, then the shape by type.
    pub(super) fn shape(
        &mut self,
        ty: &str,
        ps: &ParamSet,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let material = self.material_for_shape(ps, dir, loc)?;
        self.shape_alpha(ty, ps, loc)?;
        let m = material;
        match ty {
            "trianglemesh" => self.triangle_mesh(ps, m, loc, dir)?,
            "plymesh" => self.ply_mesh(ps, m, loc, dir)?,
            "loopsubdiv" => self.loop_subdiv(ps, m, loc, dir)?,
            "sphere" => self.quadric(ty, sphere, ps, m, loc, dir)?,
            "disk" => self.quadric(ty, disk, ps, m, loc, dir)?,
            "cylinder" => self.quadric(ty, cylinder, ps, m, loc, dir)?,
            "cone" => self.quadric(ty, cone, ps, m, loc, dir)?,
            "paraboloid" => self.quadric(ty, paraboloid, ps, m, loc, dir)?,
            "hyperboloid" => self.quadric(ty, hyperboloid, ps, m, loc, dir)?,
            "nurbs" => {
                let mesh = nurbs(ps, loc)?;
                self.add_tessellated(mesh, m, loc, dir)?
            }
            "heightfield" => {
                let mesh = heightfield(ps, loc)?;
                self.add_tessellated(mesh, m, loc, dir)?
            }
            "curve" => self.curve(ps, m, loc)?,
            other => {
                ps.mark_all_used();
                self.warn_once(
                    &format!("shape:{other}"),
                    loc,
                    format!("shape \"{other}\" is not supported yet; skipped"),
                );
                return Ok(());
            }
        }
        self.check_unused(ps, &format!("shape \"{ty}\""));
        Ok(())
    }

    /// Sets the alpha and shadow-alpha textures of the shape being built.
    fn shape_alpha(&mut self, ty: &str, ps: &ParamSet, loc: &Loc) -> Result<(), SceneError> {
        // Alpha masks (meshes): a float texture or value; where it is 0 the surface is cut away.
        let alpha = match self.float_tex_opt(Some(ps), &ParamSet::default(), "alpha")? {
            Some(id) if self.textures.float_constant(id) == Some(1.0) => NONE,
            Some(id) => id,
            None => NONE,
        };
        let shadow_alpha =
            match self.float_tex_opt(Some(ps), &ParamSet::default(), "shadowalpha")? {
                Some(id) if self.textures.float_constant(id) == Some(1.0) => NONE,
                Some(id) => id,
                None => alpha,
            };
        if (alpha != NONE || shadow_alpha != NONE)
            && !matches!(ty, "trianglemesh" | "plymesh" | "loopsubdiv")
        {
            self.warn_once(
                "alpha-quadric",
                loc,
                format!("alpha masks are supported on triangle meshes; ignored on \"{ty}\""),
            );
        }
        self.current_alpha = (alpha, shadow_alpha);
        Ok(())
    }

    /// `trianglemesh`: `P`, `indices` and optional per-vertex `N`, `S` and `uv` (or `st`).
    fn triangle_mesh(
        &mut self,
        ps: &ParamSet,
        material: u32,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let p = match ps.point3s("P")? {
            Some((v, _)) => to_vec3s(v),
            None => return Err(err(loc, "trianglemesh needs \"point3 P\"")),
        };
        let indices = match ps.ints("indices")? {
            Some((v, l)) => {
                let l = l.clone();
                check_indices(v, p.len(), &l)?
            }
            None if p.len() == 3 => vec![0, 1, 2],
            None => return Err(err(loc, "trianglemesh needs \"integer indices\"")),
        };
        let n = match ps.normals("N")? {
            Some((v, l)) => Some(per_point("N", "normals", to_vec3s(v), p.len(), l)?),
            None => None,
        };
        let s = match ps.point3s("S")? {
            Some((v, l)) => Some(per_point("S", "tangents", to_vec3s(v), p.len(), l)?),
            None => None,
        };
        let uv_name = if ps.has("uv") { "uv" } else { "st" };
        let uv = match ps.point2s(uv_name)? {
            Some((v, l)) => {
                if v.len() / 2 != p.len() {
                    return Err(err(
                        l,
                        format!(
                            "\"{uv_name}\" has {} pairs but \"P\" has {} points",
                            v.len() / 2,
                            p.len()
                        ),
                    ));
                }
                Some(
                    v.chunks(2)
                        .map(|c| vec2(c[0] as f32, c[1] as f32))
                        .collect(),
                )
            }
            None => None,
        };
        let emit = self.area_light_params(loc, dir)?;
        let mesh = self.build_mesh(p, n, s, uv, indices);
        self.add_mesh(mesh, material, emit);
        Ok(())
    }

    /// `plymesh`: a PLY file (displacement maps are not supported).
    fn ply_mesh(
        &mut self,
        ps: &ParamSet,
        material: u32,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let file = ps
            .string("filename")?
            .ok_or_else(|| err(loc, "plymesh needs \"string filename\""))?;
        let floc = ps
            .loc_of("filename")
            .cloned()
            .unwrap_or_else(|| loc.clone());
        let path = self.resolve(dir, &file);
        let m = ply::read_ply(&path).map_err(|e| {
            let msg = if !path.exists() {
                format!("PLY file '{}': file not found", path.display())
            } else {
                e.message
            };
            err(&floc, msg)
        })?;
        for d in ["displacement.edgelength", "edgelength"] {
            ps.mark_used(d);
        }
        if ps.has("displacementmap") {
            ps.mark_used("displacementmap");
            self.warn_once(
                "displacement",
                loc,
                "PLY displacement maps are not supported; ignored",
            );
        }
        let emit = self.area_light_params(loc, dir)?;
        let mesh = self.build_mesh(
            m.positions.iter().map(|p| Vec3::from_array(*p)).collect(),
            m.normals
                .map(|v| v.iter().map(|n| Vec3::from_array(*n)).collect()),
            None,
            m.uvs.map(|v| v.iter().map(|t| vec2(t[0], t[1])).collect()),
            m.indices,
        );
        self.add_mesh(mesh, material, emit);
        Ok(())
    }

    /// `loopsubdiv`: a control mesh refined `nlevels` times by Loop subdivision.
    fn loop_subdiv(
        &mut self,
        ps: &ParamSet,
        material: u32,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let levels = ps.int_or("nlevels", ps.int_or("levels", 3)?)?;
        let (p, _) = ps
            .point3s("P")?
            .ok_or_else(|| err(loc, "loopsubdiv needs \"point3 P\""))?;
        let p: Vec<[f32; 3]> = to_vec3s(p).iter().map(|v| v.to_array()).collect();
        let (idx, iloc) = ps
            .ints("indices")?
            .ok_or_else(|| err(loc, "loopsubdiv needs \"integer indices\""))?;
        let iloc = iloc.clone();
        let idx = check_indices(idx, p.len(), &iloc)?;
        let levels = levels.clamp(0, 8) as u32;
        // Each level quadruples the triangles; a mesh triangle with its vertex costs about
        // 100 bytes in the scene and the BVH.
        let tris = (idx.len() / 3) as u128 * 4u128.pow(levels);
        let what = format!(
            "loopsubdiv with {} triangles at {levels} levels (\"nlevels\")",
            idx.len() / 3
        );
        crate::memory::check(tris, 100, &what).map_err(|e| err(loc, e))?;
        let m = loopsubdiv::loop_subdivide(levels, &idx, &p)
            .map_err(|e| err(&iloc, format!("loop subdivision failed: {e}")))?;
        let emit = self.area_light_params(loc, dir)?;
        // pbrt-v3 takes a vertex's limit tangents around its one-ring in clockwise
        // order, so its limit normals point away from the side on which the control
        // triangles wind counter-clockwise. Those normals orient the triangles (the
        // geometric normal is turned towards them), which decides the side that a
        // one-sided area light emits from and the side that plastic's Fresnel term
        // (η = 1.5 on the normal's side) treats as outside: use pbrt-v3's.
        let mesh = self.build_mesh(
            m.positions.iter().map(|p| Vec3::from_array(*p)).collect(),
            Some(m.normals.iter().map(|n| -Vec3::from_array(*n)).collect()),
            None,
            None,
            m.indices,
        );
        self.add_mesh(mesh, material, emit);
        Ok(())
    }

    /// A quadric (`sphere`, `disk`, `cylinder`) or surface of revolution (`cone`,
    /// `paraboloid`, `hyperboloid`) whose kind `kind` builds, possibly an area light.
    fn quadric(
        &mut self,
        ty: &str,
        kind: QuadricParams,
        ps: &ParamSet,
        material: u32,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        if ty != "hyperboloid" {
            let r = ps.float_or("radius", 1.0)?;
            if !(r > 0.0) {
                let l = ps.loc_of("radius").unwrap_or(loc);
                return Err(err(
                    l,
                    format!("{ty}: \"radius\" must be positive, found {r}"),
                ));
            }
        }
        let kind = kind(ps)?;
        let q = Quadric::new(kind, self.ctm(), self.gs.reverse_orientation, NONE);
        let qid = self.geometry.quadrics.len() as u32;
        let area = q.area();
        self.geometry.quadrics.push(q);
        let light = match self.area_light_params(loc, dir)? {
            Some((l, two_sided)) => {
                self.lights.push(Light::Area {
                    shape: AreaShape::Quadric(qid),
                    l,
                    two_sided,
                    area,
                });
                self.light_locs.push(self.area_light_loc());
                self.light_media.push(self.light_medium());
                (self.lights.len() - 1) as u32
            }
            None => NONE,
        };
        self.add_prim(ShapeRef::Quadric(qid), material, light);
        Ok(())
    }

    /// The triangles of a tessellated `nurbs` or `heightfield`.
    fn add_tessellated(
        &mut self,
        m: crate::shapes::nurbs::Mesh,
        material: u32,
        loc: &Loc,
        dir: &Path,
    ) -> Result<(), SceneError> {
        let emit = self.area_light_params(loc, dir)?;
        let normals = if m.normals.len() == m.positions.len() && !m.normals.is_empty() {
            Some(m.normals.iter().map(|n| Vec3::from_array(*n)).collect())
        } else {
            None
        };
        let uvs = if m.uvs.len() == m.positions.len() {
            Some(m.uvs.iter().map(|t| vec2(t[0], t[1])).collect())
        } else {
            None
        };
        let mesh = self.build_mesh(
            m.positions.iter().map(|p| Vec3::from_array(*p)).collect(),
            normals,
            None,
            uvs,
            m.indices,
        );
        self.add_mesh(mesh, material, emit);
        Ok(())
    }

    /// `curve`: Bézier or B-spline segments (never area lights, as in pbrt-v3).
    fn curve(&mut self, ps: &ParamSet, material: u32, loc: &Loc) -> Result<(), SceneError> {
        let (p, _) = ps
            .point3s("P")?
            .ok_or_else(|| err(loc, "curve needs \"point3 P\""))?;
        let p: Vec<[f32; 3]> = p
            .chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
            .collect();
        let basis = ps.string_or("basis", "bezier")?;
        let degree = ps.int_or("degree", 3)?;
        let cty = ps.string_or("type", "flat")?;
        let width = ps.float_or("width", 1.0)?;
        let w0 = ps.float_or("width0", width)?;
        let w1 = ps.float_or("width1", width)?;
        let normals: Vec<[f32; 3]> = match ps.normals("N")? {
            Some((n, _)) => n
                .chunks_exact(3)
                .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32])
                .collect(),
            None => Vec::new(),
        };
        let split = ps.int_or("splitdepth", 3)?.clamp(0, 12) as u32;
        let segs = crate::shapes::curve::curve_segments(
            &p,
            &basis,
            degree.clamp(0, 16) as u32,
            &cty,
            [w0, w1],
            &normals,
        )
        .map_err(|e| err(loc, e))?;
        if self.gs.area_light.is_some() {
            self.warn_once(
                "arealight-curve",
                loc,
                "curves cannot be area lights (as in pbrt-v3); the curve does not emit",
            );
        }
        let t = self.ctm();
        for mut seg in segs {
            seg.split_depth = split;
            self.geometry.curves.push(crate::accel::Curve {
                seg,
                object_to_world: t,
                world_to_object: t.inverse(),
            });
            let id = (self.geometry.curves.len() - 1) as u32;
            self.add_prim(ShapeRef::Curve(id), material, NONE);
        }
        Ok(())
    }
}

/// `sphere`.
fn sphere(ps: &ParamSet) -> Result<QuadricKind, SceneError> {
    let r = ps.float_or("radius", 1.0)?;
    Ok(QuadricKind::sphere(
        r,
        ps.float_or("zmin", -r)?,
        ps.float_or("zmax", r)?,
        ps.float_or("phimax", 360.0)?,
    ))
}

/// `disk`.
fn disk(ps: &ParamSet) -> Result<QuadricKind, SceneError> {
    Ok(QuadricKind::disk(
        ps.float_or("height", 0.0)?,
        ps.float_or("radius", 1.0)?,
        ps.float_or("innerradius", 0.0)?,
        ps.float_or("phimax", 360.0)?,
    ))
}

/// `cylinder`.
fn cylinder(ps: &ParamSet) -> Result<QuadricKind, SceneError> {
    Ok(QuadricKind::cylinder(
        ps.float_or("radius", 1.0)?,
        ps.float_or("zmin", -1.0)?,
        ps.float_or("zmax", 1.0)?,
        ps.float_or("phimax", 360.0)?,
    ))
}

/// `cone`.
fn cone(ps: &ParamSet) -> Result<QuadricKind, SceneError> {
    Ok(QuadricKind::Cone(crate::shapes::revolution::Cone::new(
        ps.float_or("height", 1.0)?,
        ps.float_or("radius", 1.0)?,
        ps.float_or("phimax", 360.0)?,
    )))
}

/// `paraboloid`.
fn paraboloid(ps: &ParamSet) -> Result<QuadricKind, SceneError> {
    Ok(QuadricKind::Paraboloid(
        crate::shapes::revolution::Paraboloid::new(
            ps.float_or("radius", 1.0)?,
            ps.float_or("zmin", 0.0)?,
            ps.float_or("zmax", 1.0)?,
            ps.float_or("phimax", 360.0)?,
        ),
    ))
}

/// `hyperboloid`: the segment from `p1` to `p2` swept about the z axis.
fn hyperboloid(ps: &ParamSet) -> Result<QuadricKind, SceneError> {
    Ok(QuadricKind::Hyperboloid(
        crate::shapes::revolution::Hyperboloid::new(
            ps.point3("p1")?.unwrap_or([0.0, 0.0, 0.0]),
            ps.point3("p2")?.unwrap_or([1.0, 1.0, 1.0]),
            ps.float_or("phimax", 360.0)?,
        ),
    ))
}

/// `heightfield`: `nu` × `nv` heights `Pz` over the unit square.
fn heightfield(ps: &ParamSet, loc: &Loc) -> Result<crate::shapes::nurbs::Mesh, SceneError> {
    let nu = ps.int_or("nu", 0)?;
    let nv = ps.int_or("nv", 0)?;
    let (z, zloc) = ps
        .floats("Pz")?
        .ok_or_else(|| err(loc, "heightfield needs \"float Pz\""))?;
    let zloc = zloc.clone();
    let z: Vec<f32> = z.iter().map(|v| *v as f32).collect();
    crate::shapes::nurbs::heightfield(nu.max(0) as usize, nv.max(0) as usize, &z)
        .map_err(|e| err(&zloc, format!("heightfield: {e}")))
}

/// `nurbs`: a NURBS patch (`P` or homogeneous `Pw`), tessellated.
fn nurbs(ps: &ParamSet, loc: &Loc) -> Result<crate::shapes::nurbs::Mesh, SceneError> {
    let gi = |n: &str| -> Result<usize, SceneError> {
        Ok(ps
            .int(n)?
            .ok_or_else(|| err(loc, format!("nurbs needs \"integer {n}\"")))?
            .max(0) as usize)
    };
    let (nu, nv, uo, vo) = (gi("nu")?, gi("nv")?, gi("uorder")?, gi("vorder")?);
    let knots = |n: &str| -> Result<Vec<f32>, SceneError> {
        Ok(ps
            .floats(n)?
            .ok_or_else(|| err(loc, format!("nurbs needs \"float {n}\"")))?
            .0
            .iter()
            .map(|v| *v as f32)
            .collect())
    };
    let uk = knots("uknots")?;
    let vk = knots("vknots")?;
    let u0 = ps.float_or("u0", uk.get(uo.saturating_sub(1)).copied().unwrap_or(0.0))?;
    let u1 = ps.float_or("u1", uk.get(nu).copied().unwrap_or(1.0))?;
    let v0 = ps.float_or("v0", vk.get(vo.saturating_sub(1)).copied().unwrap_or(0.0))?;
    let v1 = ps.float_or("v1", vk.get(nv).copied().unwrap_or(1.0))?;
    let pts: Vec<[f32; 4]> = if let Some((pw, _)) = ps.floats("Pw")? {
        pw.chunks_exact(4)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32])
            .collect()
    } else {
        let (p, _) = ps
            .point3s("P")?
            .ok_or_else(|| err(loc, "nurbs needs \"point3 P\" or \"float Pw\""))?;
        p.chunks_exact(3)
            .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32, 1.0])
            .collect()
    };
    crate::shapes::nurbs::tessellate_nurbs(nu, nv, uo, vo, &uk, &vk, u0, u1, v0, v1, &pts, 30)
        .map_err(|e| err(loc, format!("nurbs: {e}")))
}

/// A per-vertex attribute (`name`, of `noun`), which needs one value per point of `P`.
fn per_point(
    name: &str,
    noun: &str,
    v: Vec<Vec3>,
    n_points: usize,
    loc: &Loc,
) -> Result<Vec<Vec3>, SceneError> {
    if v.len() != n_points {
        return Err(err(
            loc,
            format!(
                "\"{name}\" has {} {noun} but \"P\" has {} points",
                v.len(),
                n_points
            ),
        ));
    }
    Ok(v)
}

fn to_vec3s(v: &[f64]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| vec3(c[0] as f32, c[1] as f32, c[2] as f32))
        .collect()
}

fn check_indices(v: &[f64], n_points: usize, loc: &Loc) -> Result<Vec<u32>, SceneError> {
    if !v.len().is_multiple_of(3) {
        return Err(err(
            loc,
            format!(
                "\"indices\" needs a multiple of 3 values (triangles) but has {}",
                v.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(v.len());
    for (k, &i) in v.iter().enumerate() {
        if i < 0.0 || i as usize >= n_points {
            return Err(err(
                loc,
                format!(
                    "index {} (value {} of \"indices\") is out of range: the mesh has {} points",
                    i,
                    k + 1,
                    n_points
                ),
            ));
        }
        out.push(i as u32);
    }
    Ok(out)
}
