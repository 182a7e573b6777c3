//! Ray intersection with the whole scene: one BVH over all primitives, with object
//! instances as transformed sub-BVHs.
//!
//! Everything a renderer asks of geometry goes through [`Geometry::intersect`],
//! [`Geometry::occluded`] and [`Geometry::interaction`]; a different backend (Embree, a wide
//! BVH) would replace this module behind the same three calls.

mod bvh;
mod stack;

pub use bvh::{Bvh, RayBoxes, Width};

use crate::geometry::{Bounds3, Ray, Transform, Vec3};
use crate::shapes::{
    intersect_triangle, tri4_intersect, Quadric, RayShear, SurfaceInteraction, Tri4, TriSource,
    TriangleMesh, NONE,
};

/// Set in a leaf's count when the leaf is a run of [`Tri4`] packets (`child` then indexes
/// [`PrimSet::tri4`] and the low bits count packets).
const PACKET_LEAF: u32 = 1 << 31;

/// Which shape a primitive is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeRef {
    /// triangle `tri` of mesh `mesh`
    Triangle {
        /// mesh index
        mesh: u32,
        /// triangle index in the mesh
        tri: u32,
    },
    /// quadric index
    Quadric(u32),
    /// curve segment index
    Curve(u32),
    /// instance index
    Instance(u32),
}

/// What a primitive is made of.
#[derive(Clone, Copy, Debug)]
pub struct PrimInfo {
    /// shape
    pub shape: ShapeRef,
    /// material index, or [`NONE`] for an interface
    pub material: u32,
    /// area light index, or [`NONE`]
    pub area_light: u32,
    /// float texture of an alpha mask, or [`NONE`]
    pub alpha: u32,
    /// medium interface (index into the scene's `medium_interfaces`; 0: the surface does
    /// not change the medium)
    pub medium: u32,
}

/// True when a triangle of the packet lies along the ray within (0, t_max) (the exact scalar
/// test decides the lanes the packet test leaves open).
#[inline(always)]
fn packet_occludes(o: Vec3, sh: &RayShear, t_max: f32, pk: &Tri4) -> bool {
    let h = tri4_intersect(o, sh, t_max, pk);
    if h.hit != 0 {
        return true;
    }
    let mut m = h.fallback;
    while m != 0 {
        let j = m.trailing_zeros() as usize;
        m &= m - 1;
        let [p0, p1, p2] = pk.triangle(j);
        if intersect_triangle(o, sh, t_max, p0, p1, p2).is_some() {
            return true;
        }
    }
    false
}

/// A set of primitives with its hierarchy (the scene's top level, or an object definition).
#[derive(Clone, Debug, Default)]
pub struct PrimSet {
    bvh: Bvh,
    /// the primitives in leaf order (traversal reads triangles of packet leaves from `tri4`,
    /// the few others from their meshes)
    info: Vec<PrimInfo>,
    /// leaves of two or more plain triangles, four to a packet
    tri4: Vec<Tri4>,
}

/// A curve segment with its placement.
#[derive(Clone, Debug)]
pub struct Curve {
    /// the segment, in object space
    pub seg: crate::shapes::curve::CurveSegment,
    /// object to world
    pub object_to_world: Transform,
    /// world to object
    pub world_to_object: Transform,
}

impl Curve {
    fn intersect(&self, ray: &Ray) -> Option<crate::shapes::curve::CurveHit> {
        let r = self.world_to_object.ray(ray);
        self.seg
            .intersect(r.o.to_array(), r.d.to_array(), ray.t_max)
    }

    fn interaction(&self, ray: &Ray, t: f32) -> Option<SurfaceInteraction> {
        let mut r = *ray;
        r.t_max = crate::geometry::next_float_up(t) * (1.0 + 4.0 * f32::EPSILON);
        let h = self.intersect(&r)?;
        let n = Vec3::from_array(h.n);
        let p = Vec3::from_array(h.p);
        let dpdu = Vec3::from_array(h.dpdu);
        let dpdv = Vec3::from_array(h.dpdv);
        let ss = dpdu.normalize();
        // pbrt-v3's error bound for curve hits: twice the width at the hit. A flat or
        // cylinder curve is intersected as a ribbon turned towards each ray, so a ray leaving
        // the hit in another direction sees the curve again right where it starts; only an
        // offset of the order of the width gets it out (with less, curves shadow themselves).
        let width = dpdv.length();
        let local = SurfaceInteraction {
            p,
            p_error: p.abs() * crate::geometry::gamma(7) + Vec3::splat(2.0 * width),
            t: h.t,
            n,
            uv: crate::geometry::vec2(h.u, h.v),
            dpdu,
            dpdv,
            ns: n,
            ss: if ss.length_squared() > 0.0 {
                ss
            } else {
                crate::geometry::coordinate_system(n).0
            },
            shading_dpdu: dpdu,
            shading_dpdv: dpdv,
            wo: -r.d.normalize(),
            material: NONE,
            area_light: NONE,
            ..Default::default()
        };
        Some(transform_interaction(&self.object_to_world, &local))
    }
}

/// A placed object instance.
#[derive(Clone, Debug)]
pub struct Instance {
    /// index into [`Geometry::object_sets`]
    pub set: u32,
    /// world to instance space (at the start of the motion, for a moving instance)
    pub world_to_instance: Transform,
    /// instance to world space (likewise)
    pub instance_to_world: Transform,
    /// instance to world space over time, for an instance that moves during the shutter
    pub motion: Option<Box<crate::geometry::animated::AnimatedTransform>>,
}

impl Instance {
    /// A ray in instance space.
    #[inline]
    fn to_instance(&self, ray: &Ray) -> Ray {
        match &self.motion {
            None => self.world_to_instance.ray(ray),
            Some(m) => m.at(ray.time).inverse().ray(ray),
        }
    }

    /// Instance to world space at `time`.
    #[inline]
    fn to_world_at(&self, time: f32) -> Transform {
        match &self.motion {
            None => self.instance_to_world,
            Some(m) => m.at(time),
        }
    }
}

/// All the scene's geometry.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// triangle meshes (world space, or definition space inside objects)
    pub meshes: Vec<TriangleMesh>,
    /// quadrics
    pub quadrics: Vec<Quadric>,
    /// curve segments
    pub curves: Vec<Curve>,
    /// placed instances
    pub instances: Vec<Instance>,
    /// object definitions
    pub object_sets: Vec<PrimSet>,
    top: PrimSet,
    bounds: Bounds3,
    /// float textures of alpha masks (a copy of the scene's table, when any mask exists)
    pub alpha_textures: Option<Box<crate::textures::Textures>>,
    /// for every mesh: the material and medium interface that all its top-level triangles
    /// share, when they do and none emits light (the interaction of a hit on one then
    /// needs no primitive info, whose fetch would stall it)
    mesh_surface: Vec<Option<[u32; 2]>>,
    /// children per BVH traversal node for the sets built from now on (None: the widest
    /// this processor traverses; benchmarks and tests set it to compare the widths)
    pub node_width: Option<Width>,
    /// true where nothing reads a hit's normal derivatives (dndu, dndv: only bump maps do),
    /// so that top-level triangle hits leave them zero (the builder decides; false computes
    /// them)
    pub skip_normal_derivatives: bool,
}

/// A hit found by traversal: enough to build the full interaction afterwards.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// ray parameter
    pub t: f32,
    /// barycentrics (triangles)
    pub b: [f32; 3],
    /// primitive index within its set
    pub prim: u32,
    /// instance index, or [`NONE`] for the top level
    pub instance: u32,
    /// triangles: the mesh and vertex indices ([`TriSource::NONE`] for other shapes)
    pub source: TriSource,
    /// triangles: the vertex positions (in the space of the set that was hit)
    pub p: [Vec3; 3],
}

impl Hit {
    /// No hit yet.
    const NONE: Hit = Hit {
        t: 0.0,
        b: [0.0; 3],
        prim: 0,
        instance: NONE,
        source: TriSource::NONE,
        p: [Vec3::ZERO; 3],
    };
}

/// Statistics of the built acceleration structure.
#[derive(Clone, Copy, Debug, Default)]
pub struct AccelStats {
    /// top-level primitives
    pub primitives: usize,
    /// BVH nodes over all sets
    pub nodes: usize,
    /// triangles over all meshes
    pub triangles: usize,
}

impl PrimSet {
    /// Build the hierarchy over primitives.
    pub fn build(prims: Vec<(PrimInfo, Bounds3)>, geometry: &Geometry) -> PrimSet {
        let bounds: Vec<Bounds3> = prims.iter().map(|p| p.1).collect();
        let packable: Vec<bool> = prims
            .iter()
            .map(|(pi, _)| match pi.shape {
                ShapeRef::Triangle { mesh, .. } => packable_mesh(geometry, mesh),
                _ => false,
            })
            .collect();
        let width = geometry.node_width.unwrap_or_else(Width::best);
        let (bvh, order) = Bvh::build_wide(&bounds, &packable, width);
        let info: Vec<PrimInfo> = order.iter().map(|&i| prims[i as usize].0).collect();
        drop(prims);
        let mut bvh = bvh;
        let packs = |first: u32, count: u32| {
            let all = (first..first + count).all(|i| match info[i as usize].shape {
                ShapeRef::Triangle { mesh, .. } => packable_mesh(geometry, mesh),
                _ => false,
            });
            (count >= 2 && all).then_some(count.div_ceil(4) as usize)
        };
        // Counted first, so that the packets are reserved exactly (on huge pages).
        let n_packets: usize = bvh.leaves_mut().filter_map(|(c, n)| packs(*c, *n)).sum();
        let mut tri4 = crate::memory::with_capacity_on_huge_pages(n_packets);
        let mut tris: Vec<([Vec3; 3], u32)> = Vec::with_capacity(8);
        for (child, count) in bvh.leaves_mut() {
            let Some(n) = packs(*child, *count) else {
                continue;
            };
            tris.clear();
            for i in *child..*child + *count {
                if let ShapeRef::Triangle { mesh, tri } = info[i as usize].shape {
                    tris.push((geometry.meshes[mesh as usize].positions(tri as usize), i));
                }
            }
            *child = tri4.len() as u32;
            *count = PACKET_LEAF | n as u32;
            tri4.extend(tris.chunks(4).map(|lanes| {
                let mut pk = Tri4::pack(lanes);
                for (source, (_, i)) in pk.source.iter_mut().zip(lanes) {
                    *source = tri_source(geometry, &info[*i as usize]);
                }
                pk
            }));
        }
        debug_assert_eq!(tri4.len(), n_packets);
        PrimSet { bvh, info, tri4 }
    }

    /// Bounds.
    pub fn bounds(&self) -> Bounds3 {
        self.bvh.bounds()
    }

    /// Primitive info by index.
    pub fn info(&self, i: u32) -> &PrimInfo {
        &self.info[i as usize]
    }

    /// Prefetches the first triangle packet of a packet leaf (other leaves read their
    /// primitives from the shapes, and are few).
    #[inline(always)]
    fn warm_leaf(&self, first: u32, count: u32) {
        if count & PACKET_LEAF != 0 {
            stack::prefetch(self.tri4.as_ptr().wrapping_add(first as usize));
        }
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.info.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.info.is_empty()
    }
}

/// For every mesh, the material and medium interface shared by all its triangles among
/// `info`, when they share them and none is an area light.
fn mesh_surfaces(meshes: usize, info: &[PrimInfo]) -> Vec<Option<[u32; 2]>> {
    // None: no triangle seen yet; Some(None): they differ, or one emits.
    let mut seen: Vec<Option<Option<[u32; 2]>>> = vec![None; meshes];
    for pi in info {
        let ShapeRef::Triangle { mesh, .. } = pi.shape else {
            continue;
        };
        let this = (pi.area_light == NONE).then_some([pi.material, pi.medium]);
        let e = &mut seen[mesh as usize];
        *e = match *e {
            None => Some(this),
            Some(prev) if prev == this => Some(prev),
            Some(_) => Some(None),
        };
    }
    seen.into_iter().map(Option::flatten).collect()
}

/// The mesh and vertex indices of a triangle primitive (zero for others).
fn tri_source(g: &Geometry, info: &PrimInfo) -> TriSource {
    match info.shape {
        ShapeRef::Triangle { mesh, tri } => TriSource::of(mesh, &g.meshes[mesh as usize], tri),
        _ => TriSource::NONE,
    }
}

/// Whether the triangles of mesh `mesh` may go into four-wide packets (no alpha mask, which
/// the packet test cannot apply).
fn packable_mesh(g: &Geometry, mesh: u32) -> bool {
    let m = &g.meshes[mesh as usize];
    m.alpha == NONE && m.shadow_alpha == NONE
}

/// Bounds of a primitive.
pub fn prim_bounds(g: &Geometry, s: ShapeRef, object_sets: &[PrimSet]) -> Bounds3 {
    match s {
        ShapeRef::Triangle { mesh, tri } => {
            let [a, b, c] = g.meshes[mesh as usize].positions(tri as usize);
            Bounds3::point(a).union_point(b).union_point(c)
        }
        ShapeRef::Quadric(q) => g.quadrics[q as usize].world_bounds(),
        ShapeRef::Curve(c) => {
            let cv = &g.curves[c as usize];
            let (lo, hi) = cv.seg.bounds();
            cv.object_to_world
                .bounds(&Bounds3::new(Vec3::from_array(lo), Vec3::from_array(hi)))
        }
        ShapeRef::Instance(k) => {
            let inst = &g.instances[k as usize];
            let b = object_sets[inst.set as usize].bounds();
            match &inst.motion {
                None => inst.instance_to_world.bounds(&b),
                Some(m) => m.motion_bounds(&b),
            }
        }
    }
}

/// The leaf test of [`Geometry::intersect_set`]: packets of four triangles (their lanes in
/// order, as a scalar loop over the leaf would take them), then any other primitive; forced
/// inline into the walk (see [`bvh::ClosestLeaf`]).
struct HitLeaf<'a> {
    geometry: &'a Geometry,
    set: &'a PrimSet,
    ray: &'a Ray,
    sh: RayShear,
    hit: &'a mut Hit,
    instance: u32,
}

impl bvh::ClosestLeaf for HitLeaf<'_> {
    #[inline(always)]
    fn hits(&mut self, first: u32, count: u32, t_max: &mut f32) -> bool {
        let (set, ray, sh, instance) = (self.set, self.ray, &self.sh, self.instance);
        if count & PACKET_LEAF != 0 {
            let packets = first as usize..(first + (count & !PACKET_LEAF)) as usize;
            let mut found = false;
            for pk in &set.tri4[packets] {
                let h = tri4_intersect(ray.o, sh, *t_max, pk);
                let mut m = h.hit | h.fallback;
                while m != 0 {
                    let j = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let res = if h.hit & (1 << j) != 0 {
                        h.within(j, *t_max)
                            .then(|| (h.t[j], h.b[0][j], h.b[1][j], h.b[2][j]))
                    } else {
                        let [p0, p1, p2] = pk.triangle(j);
                        intersect_triangle(ray.o, sh, *t_max, p0, p1, p2)
                    };
                    if let Some((t, b0, b1, b2)) = res {
                        // The interaction reads the hit's vertex data (and info, unless its
                        // mesh's surface is known) next: their fetch can overlap the rest
                        // of the traversal.
                        if self
                            .geometry
                            .surface_of(pk.source[j].mesh, instance)
                            .is_none()
                        {
                            stack::prefetch(set.info.as_ptr().wrapping_add(pk.prim[j] as usize));
                        }
                        self.geometry.prefetch_shading(pk.source[j]);
                        *t_max = t;
                        *self.hit = Hit {
                            t,
                            b: [b0, b1, b2],
                            prim: pk.prim[j],
                            instance,
                            source: pk.source[j],
                            p: pk.triangle(j),
                        };
                        found = true;
                    }
                }
            }
            return found;
        }
        let mut found = false;
        for i in first..first + count {
            if self
                .geometry
                .hit_prim(set, i, ray, sh, t_max, self.hit, instance)
            {
                found = true;
            }
        }
        found
    }
}

/// The leaf test of [`Geometry::occluded_set`]: packets of four triangles, then any other
/// primitive; forced inline into the walk (see [`bvh::AnyLeaf`]).
struct OccludedLeaf<'a> {
    geometry: &'a Geometry,
    set: &'a PrimSet,
    ray: &'a Ray,
    sh: RayShear,
    /// a quadric not to test ([`NONE`]: test everything)
    skip: u32,
}

impl bvh::AnyLeaf for OccludedLeaf<'_> {
    #[inline(always)]
    fn blocks(&mut self, first: u32, count: u32, t_max: f32) -> bool {
        let (set, ray, sh) = (self.set, self.ray, &self.sh);
        if count & PACKET_LEAF != 0 {
            let packets = first as usize..(first + (count & !PACKET_LEAF)) as usize;
            // A plain loop over a helper forced inline: as an iterator adaptor the packet
            // test was left out of line (2 % more instructions on killeroo).
            for pk in &set.tri4[packets] {
                if packet_occludes(ray.o, sh, t_max, pk) {
                    return true;
                }
            }
            return false;
        }
        // A plain loop as well: the `any` closure was left out of line in some builds
        // (6 % more instructions in killeroo-simple's shadow rays).
        for i in first..first + count {
            if self
                .geometry
                .occludes_prim(set, i, ray, sh, t_max, self.skip)
            {
                return true;
            }
        }
        false
    }
}

impl Geometry {
    /// Build the top-level hierarchy over the given primitives (object sets must be built).
    pub fn finish(&mut self, prims: Vec<PrimInfo>) {
        let with_bounds: Vec<(PrimInfo, Bounds3)> = prims
            .into_iter()
            .map(|p| (p, prim_bounds(self, p.shape, &self.object_sets)))
            .filter(|(_, b)| !b.is_empty() && b.min.is_finite() && b.max.is_finite())
            .collect();
        self.top = PrimSet::build(with_bounds, self);
        self.bounds = self.top.bounds();
        self.mesh_surface = mesh_surfaces(self.meshes.len(), &self.top.info);
    }

    /// Bounds of the scene.
    pub fn bounds(&self) -> Bounds3 {
        self.bounds
    }

    /// Counts.
    pub fn stats(&self) -> AccelStats {
        AccelStats {
            primitives: self.top.len(),
            nodes: self.top.bvh.node_count()
                + self
                    .object_sets
                    .iter()
                    .map(|s| s.bvh.node_count())
                    .sum::<usize>(),
            triangles: self.meshes.iter().map(|m| m.len()).sum(),
        }
    }

    /// Prefetches the normals and texture coordinates of a triangle's vertices (which its
    /// interaction reads), where its mesh has them.
    #[inline(always)]
    fn prefetch_shading(&self, s: TriSource) {
        let Some(m) = self.meshes.get(s.mesh as usize) else {
            return;
        };
        if let Some(n) = &m.n {
            for v in s.vtx {
                stack::prefetch(n.as_ptr().wrapping_add(v as usize));
            }
        }
        if let Some(uv) = &m.uv {
            for v in s.vtx {
                stack::prefetch(uv.as_ptr().wrapping_add(v as usize));
            }
        }
    }

    /// The material and medium interface of every triangle of mesh `mesh` at the top level
    /// (`instance` [`NONE`]), when [`Geometry::mesh_surface`] knows them.
    #[inline(always)]
    fn surface_of(&self, mesh: u32, instance: u32) -> Option<[u32; 2]> {
        if instance != NONE {
            return None;
        }
        *self.mesh_surface.get(mesh as usize)?
    }

    /// Primitive info of a hit.
    #[inline]
    pub fn hit_info(&self, hit: &Hit) -> &PrimInfo {
        if hit.instance == NONE {
            self.top.info(hit.prim)
        } else {
            let set = self.instances[hit.instance as usize].set;
            self.object_sets[set as usize].info(hit.prim)
        }
    }

    #[inline(always)]
    fn intersect_set(
        &self,
        set: &PrimSet,
        ray: &Ray,
        t_max: &mut f32,
        hit: &mut Hit,
        instance: u32,
    ) -> bool {
        let rb = RayBoxes::new(ray.o, ray.d);
        let warm = |first: u32, count: u32| set.warm_leaf(first, count);
        let leaf = HitLeaf {
            geometry: self,
            set,
            ray,
            sh: RayShear::new(ray.d),
            hit,
            instance,
        };
        set.bvh.traverse_leaves_warm(&rb, t_max, warm, leaf)
    }

    /// Closest-hit test of primitive `i` of `set` (see [`Self::intersect_set`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn hit_prim(
        &self,
        set: &PrimSet,
        i: u32,
        ray: &Ray,
        sh: &RayShear,
        t_max: &mut f32,
        hit: &mut Hit,
        instance: u32,
    ) -> bool {
        match set.info[i as usize].shape {
            ShapeRef::Triangle { mesh, tri } => {
                let m = &self.meshes[mesh as usize];
                let [p0, p1, p2] = m.positions(tri as usize);
                let Some((t, b0, b1, b2)) = intersect_triangle(ray.o, sh, *t_max, p0, p1, p2)
                else {
                    return false;
                };
                if m.alpha != NONE && self.alpha_cut(set.info(i), ray, t, [b0, b1, b2], false) {
                    return false;
                }
                *t_max = t;
                *hit = Hit {
                    t,
                    b: [b0, b1, b2],
                    prim: i,
                    instance,
                    source: TriSource::of(mesh, m, tri),
                    p: [p0, p1, p2],
                };
                true
            }
            ShapeRef::Quadric(q) => {
                let r = Ray::new(ray.o, ray.d, *t_max);
                if let Some(t) = self.quadrics[q as usize].intersect_t(&r) {
                    *t_max = t;
                    *hit = Hit {
                        t,
                        prim: i,
                        instance,
                        ..Hit::NONE
                    };
                    true
                } else {
                    false
                }
            }
            ShapeRef::Curve(c) => {
                let r = Ray::new(ray.o, ray.d, *t_max);
                if let Some(h) = self.curves[c as usize].intersect(&r) {
                    *t_max = h.t;
                    *hit = Hit {
                        t: h.t,
                        prim: i,
                        instance,
                        ..Hit::NONE
                    };
                    true
                } else {
                    false
                }
            }
            ShapeRef::Instance(k) => {
                let inst = &self.instances[k as usize];
                let r = inst.to_instance(ray);
                let set = &self.object_sets[inst.set as usize];
                self.intersect_set(set, &r, t_max, hit, k)
            }
        }
    }

    /// True when an alpha mask cuts the surface away at this triangle hit.
    #[cold]
    fn alpha_cut(&self, info: &PrimInfo, ray: &Ray, t: f32, b: [f32; 3], shadow: bool) -> bool {
        let ShapeRef::Triangle { mesh, tri } = info.shape else {
            return false;
        };
        let m = &self.meshes[mesh as usize];
        let tex_id = if shadow { m.shadow_alpha } else { m.alpha };
        let Some(tex) = &self.alpha_textures else {
            return false;
        };
        if tex_id == NONE {
            return false;
        }
        let si = m.interaction(tri as usize, ray, t, b);
        let ctx = crate::materials::tex_ctx(&si, None);
        tex.eval_float(tex_id, &ctx) == 0.0
    }

    /// Closest hit along the ray within (0, ray.t_max).
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let mut t_max = ray.t_max;
        let mut hit = Hit::NONE;
        if self.intersect_set(&self.top, ray, &mut t_max, &mut hit, NONE) {
            Some(hit)
        } else {
            None
        }
    }

    /// [`Self::occluded`] without testing quadric `skip` ([`NONE`]: test everything).
    fn occluded_set(&self, set: &PrimSet, ray: &Ray, skip: u32) -> bool {
        let rb = RayBoxes::new(ray.o, ray.d);
        let leaf = OccludedLeaf {
            geometry: self,
            set,
            ray,
            sh: RayShear::new(ray.d),
            skip,
        };
        set.bvh.any_hit_leaves(&rb, ray.t_max, leaf)
    }

    /// Any-hit test of primitive `i` of `set` within (0, t_max).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn occludes_prim(
        &self,
        set: &PrimSet,
        i: u32,
        ray: &Ray,
        sh: &RayShear,
        t_max: f32,
        skip: u32,
    ) -> bool {
        match set.info[i as usize].shape {
            ShapeRef::Triangle { mesh, tri } => {
                let m = &self.meshes[mesh as usize];
                let [p0, p1, p2] = m.positions(tri as usize);
                match intersect_triangle(ray.o, sh, t_max, p0, p1, p2) {
                    Some((t, b0, b1, b2)) => {
                        m.shadow_alpha == NONE
                            || !self.alpha_cut(set.info(i), ray, t, [b0, b1, b2], true)
                    }
                    None => false,
                }
            }
            ShapeRef::Quadric(q) => {
                q != skip && self.quadrics[q as usize].intersect_t(ray).is_some()
            }
            ShapeRef::Curve(c) => self.curves[c as usize].intersect(ray).is_some(),
            ShapeRef::Instance(k) => {
                let inst = &self.instances[k as usize];
                let r = inst.to_instance(ray);
                self.occluded_set(&self.object_sets[inst.set as usize], &r, NONE)
            }
        }
    }

    /// True when anything lies along the ray within (0, ray.t_max).
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_set(&self.top, ray, NONE)
    }

    /// [`Self::occluded`] for a shadow ray that ends on quadric `q` of the top level, where
    /// [`Quadric::cannot_shadow_samples_from`] holds for the ray's origin: `q` is not tested
    /// (an exact shortcut; testing it costs a quadric intersection per shadow ray).
    #[inline]
    pub fn occluded_before_quadric(&self, ray: &Ray, q: u32) -> bool {
        self.occluded_set(&self.top, ray, q)
    }

    /// The full surface interaction of a hit (material and light indices filled in).
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        if hit.instance == NONE && hit.source.mesh != NONE {
            // A top-level triangle, the common case, returned as built (see
            // `TriangleMesh::interaction_of`); its primitive info is read only where its
            // mesh's surface is not known.
            let prim = match self.surface_of(hit.source.mesh, NONE) {
                Some([material, medium]) => [material, NONE, medium],
                None => {
                    let info = self.hit_info(hit);
                    [info.material, info.area_light, info.medium]
                }
            };
            let m = &self.meshes[hit.source.mesh as usize];
            let tri = hit.source.vtx.map(|v| v as usize);
            let derivatives = !self.skip_normal_derivatives;
            return m.interaction_at(tri, hit.p, ray, hit.t, hit.b, prim, derivatives);
        }
        let info = *self.hit_info(hit);
        let (local_ray, inst) = if hit.instance == NONE {
            (*ray, None)
        } else {
            let inst = &self.instances[hit.instance as usize];
            (inst.to_instance(ray), Some(inst))
        };
        let mut si = match info.shape {
            ShapeRef::Triangle { mesh, tri } => {
                self.meshes[mesh as usize].interaction(tri as usize, &local_ray, hit.t, hit.b)
            }
            ShapeRef::Quadric(q) => {
                let qd = &self.quadrics[q as usize];
                qd.interaction(&local_ray, hit.t)
                    .unwrap_or_else(|| ray_point_interaction(&local_ray, hit.t))
            }
            ShapeRef::Curve(c) => self.curves[c as usize]
                .interaction(&local_ray, hit.t)
                .unwrap_or_else(|| ray_point_interaction(&local_ray, hit.t)),
            ShapeRef::Instance(_) => unreachable!("instances are resolved during traversal"),
        };
        if let Some(inst) = inst {
            si = transform_interaction(&inst.to_world_at(ray.time), &si);
            si.wo = -ray.d.normalize_near_unit();
        }
        si.material = info.material;
        si.area_light = info.area_light;
        si.medium_interface = info.medium;
        si.t = hit.t;
        si.time = ray.time;
        si
    }
}

/// The interaction at the ray point of a hit whose shape's refit missed by rounding (quadrics
/// and curves re-derive the hit from the ray): facing the ray, with a loose error bound.
fn ray_point_interaction(ray: &Ray, t: f32) -> SurfaceInteraction {
    let p = ray.at(t);
    let n = (-ray.d).normalize();
    SurfaceInteraction {
        p,
        p_error: p.abs() * 1e-5,
        t,
        n,
        ns: n,
        ss: crate::geometry::coordinate_system(n).0,
        wo: n,
        material: NONE,
        area_light: NONE,
        ..Default::default()
    }
}

/// Moves an interaction to another space.
pub fn transform_interaction(t: &Transform, si: &SurfaceInteraction) -> SurfaceInteraction {
    let (p, p_error) = t.point_with_error_in(si.p, si.p_error);
    let n = t.normal(si.n).normalize();
    let mut ns = t.normal(si.ns).normalize().face_forward(n);
    if ns.length_squared() == 0.0 {
        ns = n;
    }
    let ss = t.vector(si.ss);
    let ss = (ss - ns * ns.dot(ss)).normalize();
    let ss = if ss.length_squared() == 0.0 {
        crate::geometry::coordinate_system(ns).0
    } else {
        ss
    };
    SurfaceInteraction {
        p,
        p_error,
        n,
        ns,
        ss,
        dpdu: t.vector(si.dpdu),
        dpdv: t.vector(si.dpdv),
        shading_dpdu: t.vector(si.shading_dpdu),
        shading_dpdv: t.vector(si.shading_dpdv),
        dndu: t.normal(si.dndu),
        dndv: t.normal(si.dndv),
        wo: t.vector(si.wo).normalize(),
        ..*si
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::sampling::{uniform_sample_sphere, Rng};

    /// A soup of random triangles (many packed four to a leaf) and a large floor, all of one
    /// material.
    fn soup(width: Width) -> Geometry {
        soup_with(width, |tri| PrimInfo {
            shape: ShapeRef::Triangle { mesh: 0, tri },
            material: 0,
            area_light: NONE,
            alpha: NONE,
            medium: 0,
        })
    }

    /// [`soup`] with each triangle's primitive info given by `info`.
    fn soup_with(width: Width, info: impl Fn(u32) -> PrimInfo) -> Geometry {
        let mut rng = Rng::new(5);
        let mut p = Vec::new();
        let mut indices = Vec::new();
        for k in 0..3000u32 {
            let c = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0;
            for _ in 0..3 {
                p.push(c + vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 0.6);
            }
            indices.extend([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        let base = p.len() as u32;
        p.extend([
            vec3(-50.0, -50.0, 0.0),
            vec3(50.0, -50.0, 0.0),
            vec3(50.0, 50.0, 0.0),
            vec3(-50.0, 50.0, 0.0),
        ]);
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        let n = indices.len() / 3;
        let mut geo = Geometry {
            node_width: Some(width),
            ..Default::default()
        };
        // Vertex normals and texture coordinates, so that the interactions read them.
        let nv = (0..p.len())
            .map(|_| uniform_sample_sphere(rng.uniform2()))
            .collect();
        let uv = (0..p.len())
            .map(|_| crate::geometry::vec2(rng.uniform(), rng.uniform()))
            .collect();
        geo.meshes.push(TriangleMesh {
            p,
            indices,
            n: Some(nv),
            uv: Some(uv),
            ..Default::default()
        });
        geo.finish((0..n as u32).map(info).collect());
        geo
    }

    #[test]
    fn a_mesh_surface_is_known_only_when_all_its_triangles_share_it() {
        let tri = |mesh, material, area_light, medium| PrimInfo {
            shape: ShapeRef::Triangle { mesh, tri: 0 },
            material,
            area_light,
            alpha: NONE,
            medium,
        };
        let quadric = PrimInfo {
            shape: ShapeRef::Quadric(0),
            ..tri(0, 9, NONE, 9)
        };
        let info = [
            tri(0, 1, NONE, 2),
            quadric,
            tri(0, 1, NONE, 2),
            tri(1, 1, NONE, 2),
            tri(1, 3, NONE, 2),
            tri(2, 1, NONE, 2),
            tri(2, 1, NONE, 5),
            tri(3, 1, 7, 2),
        ];
        assert_eq!(
            mesh_surfaces(5, &info),
            vec![Some([1, 2]), None, None, None, None]
        );
    }

    #[test]
    fn interactions_take_material_and_light_from_each_primitive_where_they_differ() {
        // Three materials, two media and some emitters among one mesh's triangles: the
        // interaction must read every hit's own primitive info.
        let info = |tri: u32| PrimInfo {
            shape: ShapeRef::Triangle { mesh: 0, tri },
            material: tri % 3,
            area_light: if tri.is_multiple_of(5) { tri } else { NONE },
            alpha: NONE,
            medium: tri % 2,
        };
        let geo = soup_with(Width::best(), info);
        assert_eq!(geo.mesh_surface, vec![None]);
        let mut rng = Rng::new(3);
        let mut hits = 0;
        for _ in 0..2000 {
            let o = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - vec3(1.0, 1.0, 1.0);
            let ray = Ray::new(o, uniform_sample_sphere(rng.uniform2()), f32::INFINITY);
            let Some(h) = geo.intersect(&ray) else {
                continue;
            };
            let pi = *geo.hit_info(&h);
            let si = geo.interaction(&ray, &h);
            assert_eq!(
                [si.material, si.area_light, si.medium_interface],
                [pi.material, pi.area_light, pi.medium]
            );
            hits += 1;
        }
        assert!(hits > 500, "{hits}");
    }

    #[test]
    fn packets_are_used_and_hits_match_brute_force() {
        // Both node widths (eight only where this processor has AVX).
        for width in [Width::Four, Width::best()] {
            let geo = soup(width);
            assert_eq!(geo.top.bvh.width(), width);
            assert_eq!(geo.mesh_surface, vec![Some([0, 0])]);
            hits_match_brute_force(&geo);
        }
    }

    fn hits_match_brute_force(geo: &Geometry) {
        assert!(geo.top.tri4.len() > 300, "{} packets", geo.top.tri4.len());
        let mesh = &geo.meshes[0];
        let mut rng = Rng::new(17);
        let (mut hits, mut occluded) = (0, 0);
        for _ in 0..4000 {
            let o = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - vec3(1.0, 1.0, 1.0);
            let d = uniform_sample_sphere(rng.uniform2());
            let t_max = if rng.uniform() < 0.5 {
                f32::INFINITY
            } else {
                3.0
            };
            let ray = Ray::new(o, d, t_max);
            let sh = RayShear::new(d);
            let brute = (0..mesh.len())
                .filter_map(|i| {
                    let [p0, p1, p2] = mesh.positions(i);
                    intersect_triangle(o, &sh, t_max, p0, p1, p2).map(|h| (h.0, i))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let got = geo.intersect(&ray);
            assert_eq!(got.map(|h| h.t), brute.map(|b| b.0));
            if let (Some(h), Some((_, i))) = (got, brute) {
                let ShapeRef::Triangle { tri, .. } = geo.top.info(h.prim).shape else {
                    panic!("not a triangle");
                };
                assert_eq!(tri as usize, i);
                // The interaction built from the set's vertex indices is the mesh's own.
                let from_mesh = mesh.interaction_of(i, &ray, h.t, h.b, [0, NONE, 0]);
                let si = geo.interaction(&ray, &h);
                assert_eq!(format!("{si:?}"), format!("{from_mesh:?}"));
                hits += 1;
            }
            assert_eq!(geo.occluded(&ray), brute.is_some());
            occluded += usize::from(brute.is_some());
        }
        assert!(hits > 1000 && occluded < 3900, "{hits} {occluded}");
    }
}
