//! Triangle meshes (`trianglemesh`, `plymesh`, `loopsubdiv`): vertices are stored in world
//! space, as in pbrt-v3, and rays are intersected with a watertight test (Woop, Benthin and
//! Wald 2013) so that rays never slip between triangles sharing an edge.

use super::{SurfaceInteraction, NONE};
use crate::geometry::simd::F4;
use crate::geometry::{coordinate_system, gamma, vec2, Ray, Vec2, Vec3};
use crate::sampling::uniform_sample_triangle;

/// A triangle mesh in world space.
#[derive(Clone, Debug)]
pub struct TriangleMesh {
    /// vertex positions (world space)
    pub p: Vec<Vec3>,
    /// per-vertex shading normals (world space), if given
    pub n: Option<Vec<Vec3>>,
    /// per-vertex shading tangents (world space), if given
    pub s: Option<Vec<Vec3>>,
    /// per-vertex texture coordinates, if given
    pub uv: Option<Vec<Vec2>>,
    /// three vertex indices per triangle
    pub indices: Vec<u32>,
    /// `ReverseOrientation` was in effect, XOR the transform swapped handedness
    pub flip_normals: bool,
    /// index of the alpha texture (float), or [`NONE`]: where it is 0 the surface is cut away
    pub alpha: u32,
    /// the alpha texture for shadow rays (pbrt's `shadowalpha`; usually the same)
    pub shadow_alpha: u32,
}

impl Default for TriangleMesh {
    fn default() -> Self {
        TriangleMesh {
            p: Vec::new(),
            n: None,
            s: None,
            uv: None,
            indices: Vec::new(),
            flip_normals: false,
            alpha: NONE,
            shadow_alpha: NONE,
        }
    }
}

impl TriangleMesh {
    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.indices.len() / 3
    }
    /// True when there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
    /// Vertex indices of triangle `i`.
    #[inline(always)]
    pub fn tri(&self, i: usize) -> [usize; 3] {
        [
            self.indices[3 * i] as usize,
            self.indices[3 * i + 1] as usize,
            self.indices[3 * i + 2] as usize,
        ]
    }
    /// Vertex positions of triangle `i`.
    #[inline(always)]
    pub fn positions(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.tri(i);
        [self.p[a], self.p[b], self.p[c]]
    }
    /// Area of triangle `i`.
    pub fn area(&self, i: usize) -> f32 {
        let [p0, p1, p2] = self.positions(i);
        0.5 * (p1 - p0).cross(p2 - p0).length()
    }
    /// Texture coordinates of the triangle with vertex indices `[a, b, c]`.
    #[inline(always)]
    fn uvs_at(&self, [a, b, c]: [usize; 3]) -> [Vec2; 3] {
        match &self.uv {
            Some(uv) => [uv[a], uv[b], uv[c]],
            None => [vec2(0.0, 0.0), vec2(1.0, 0.0), vec2(1.0, 1.0)],
        }
    }

    /// The oriented geometric normal at barycentrics `b` (used by hits and by samples).
    pub fn oriented_normal(&self, i: usize, b: [f32; 3]) -> Vec3 {
        self.orient(self.winding_normal(i), i, b)
    }

    /// The unit normal of triangle `i` by its vertex order, before [`Self::orient`].
    fn winding_normal(&self, i: usize) -> Vec3 {
        let [p0, p1, p2] = self.positions(i);
        (p0 - p2).cross(p1 - p2).normalize()
    }

    /// Orients the unit winding normal `n` of triangle `i`: towards the interpolated shading
    /// normal when the mesh has normals, else flipped by reverse orientation / handedness.
    #[inline]
    fn orient(&self, n: Vec3, i: usize, b: [f32; 3]) -> Vec3 {
        self.orient_by(n, self.interpolated_normal(i, b))
    }

    /// The vertex normals of triangle `i` interpolated at barycentrics `b` (not normalised),
    /// if the mesh has normals.
    #[inline(always)]
    fn interpolated_normal(&self, i: usize, b: [f32; 3]) -> Option<Vec3> {
        self.interpolated_normal_at(self.tri(i), b)
    }

    /// [`Self::interpolated_normal`] of the triangle with vertex indices `[a, bb, c]`.
    #[inline(always)]
    fn interpolated_normal_at(&self, [a, bb, c]: [usize; 3], b: [f32; 3]) -> Option<Vec3> {
        let ns = self.n.as_ref()?;
        Some(ns[a] * b[0] + ns[bb] * b[1] + ns[c] * b[2])
    }

    /// [`Self::orient`] given the interpolated vertex normal.
    #[inline(always)]
    fn orient_by(&self, n: Vec3, interpolated: Option<Vec3>) -> Vec3 {
        match interpolated {
            Some(nsi) if nsi.length_squared() > 0.0 => n.face_forward(nsi),
            _ if self.flip_normals => -n,
            _ => n,
        }
    }

    /// Full surface interaction for a hit on triangle `i` at barycentrics (b0, b1, b2).
    pub fn interaction(&self, i: usize, ray: &Ray, t: f32, b: [f32; 3]) -> SurfaceInteraction {
        self.interaction_of(i, ray, t, b, [NONE, NONE, 0])
    }

    /// [`Self::interaction`] with the primitive's material, area light and medium interface
    /// (`prim`, in that order) filled in: built in place, where setting them afterwards had
    /// the interaction copied (a 180-byte memory copy per hit).
    #[inline]
    pub fn interaction_of(
        &self,
        i: usize,
        ray: &Ray,
        t: f32,
        b: [f32; 3],
        prim: [u32; 3],
    ) -> SurfaceInteraction {
        self.interaction_at(self.tri(i), self.positions(i), ray, t, b, prim, true)
    }

    /// [`Self::interaction_of`] given the triangle's vertex indices and positions (a packet
    /// of the hierarchy holds both, in cache after the hit test). Without
    /// `normal_derivatives` the interaction's dndu and dndv stay zero: for scenes where
    /// nothing reads them ([`crate::accel::Geometry::skip_normal_derivatives`]). (The hit's
    /// t and barycentrics as one tuple argument made coffee's frame 0.13 % more instructions:
    /// hence the eight arguments.)
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn interaction_at(
        &self,
        tri: [usize; 3],
        [p0, p1, p2]: [Vec3; 3],
        ray: &Ray,
        t: f32,
        b: [f32; 3],
        prim: [u32; 3],
        normal_derivatives: bool,
    ) -> SurfaceInteraction {
        let [uv0, uv1, uv2] = self.uvs_at(tri);
        let duv02 = uv0 - uv2;
        let duv12 = uv1 - uv2;
        let dp02 = p0 - p2;
        let dp12 = p1 - p2;
        let det = duv02.x * duv12.y - duv02.y * duv12.x;
        let ng_raw = dp02.cross(dp12).normalize();
        let (mut dpdu, mut dpdv) = (Vec3::ZERO, Vec3::ZERO);
        let degenerate = det.abs() < 1e-8;
        if !degenerate {
            let inv = 1.0 / det;
            dpdu = (dp02 * duv12.y - dp12 * duv02.y) * inv;
            dpdv = (dp02 * -duv12.x + dp12 * duv02.x) * inv;
        }
        if degenerate || dpdu.cross(dpdv).length_squared() == 0.0 {
            let (a, c) = coordinate_system(ng_raw);
            dpdu = a;
            dpdv = c;
        }
        let p = p0 * b[0] + p1 * b[1] + p2 * b[2];
        let p_abs = (p0 * b[0]).abs() + (p1 * b[1]).abs() + (p2 * b[2]).abs();
        let p_error = p_abs * gamma(7);
        let uv = vec2(
            uv0.x * b[0] + uv1.x * b[1] + uv2.x * b[2],
            uv0.y * b[0] + uv1.y * b[1] + uv2.y * b[2],
        );
        let interpolated = self.interpolated_normal_at(tri, b);
        let n = self.orient_by(ng_raw, interpolated);

        // Shading geometry.
        let [ia, ib, ic] = tri;
        let mut ns = n;
        let mut dndu = Vec3::ZERO;
        let mut dndv = Vec3::ZERO;
        if let (Some(nn), Some(v)) = (&self.n, interpolated) {
            if v.length_squared() > 0.0 {
                ns = v.normalize();
            }
            if normal_derivatives && !degenerate {
                let dn1 = nn[ia] - nn[ic];
                let dn2 = nn[ib] - nn[ic];
                let inv = 1.0 / det;
                dndu = (dn1 * duv12.y - dn2 * duv02.y) * inv;
                dndv = (dn1 * -duv12.x + dn2 * duv02.x) * inv;
            }
        }
        // The first shading tangent's direction, not yet unit: `ts` below is normalised
        // anyway and `ss` rebuilt from it, so normalising it here would only lengthen the
        // chain of dependent square roots and divisions that the hit waits on.
        let mut ss = match &self.s {
            Some(s) => {
                let v = s[ia] * b[0] + s[ib] * b[1] + s[ic] * b[2];
                if v.length_squared() > 0.0 {
                    v
                } else {
                    dpdu
                }
            }
            None => dpdu,
        };
        let ts = ss.cross_fast(ns);
        let ts = if ts.length_squared() > 0.0 {
            let ts = ts.normalize();
            ss = ts.cross_fast(ns);
            ts
        } else {
            let (a, b) = coordinate_system(ns);
            ss = a;
            b
        };
        let (shading_dpdu, shading_dpdv) = if self.n.is_some() || self.s.is_some() {
            (ss, ts)
        } else {
            (dpdu, dpdv)
        };
        SurfaceInteraction {
            p,
            p_error,
            t,
            n,
            uv,
            dpdu,
            dpdv,
            ns,
            // Unit already: the cross product of orthogonal unit vectors (or a
            // coordinate-system axis).
            ss,
            shading_dpdu,
            shading_dpdv,
            dndu,
            dndv,
            wo: -ray.d.normalize_near_unit(),
            material: prim[0],
            area_light: prim[1],
            medium_interface: prim[2],
            time: ray.time,
        }
    }

    /// Uniform area sample on triangle `i`: (point, error bound, oriented normal, 1/area).
    pub fn sample(&self, i: usize, u: [f32; 2]) -> (Vec3, Vec3, Vec3, f32) {
        self.sample_with(i, u, None, self.area(i))
    }

    /// [`Self::sample`] given the triangle's area ([`Self::area`]) and its constant oriented
    /// normal when it has one ([`Self::constant_oriented_normal`]): the same values, without
    /// deriving them again.
    #[inline]
    pub fn sample_with(
        &self,
        i: usize,
        u: [f32; 2],
        normal: Option<Vec3>,
        area: f32,
    ) -> (Vec3, Vec3, Vec3, f32) {
        let [p0, p1, p2] = self.positions(i);
        let [b0, b1] = uniform_sample_triangle(u);
        let b2 = 1.0 - b0 - b1;
        let p = p0 * b0 + p1 * b1 + p2 * b2;
        let p_abs = (p0 * b0).abs() + (p1 * b1).abs() + (p2 * b2).abs();
        let n = normal.unwrap_or_else(|| self.oriented_normal(i, [b0, b1, b2]));
        (
            p,
            p_abs * gamma(6),
            n,
            if area > 0.0 { 1.0 / area } else { 0.0 },
        )
    }

    /// The oriented normal of triangle `i` if [`Self::oriented_normal`] gives the same vector
    /// at every point of it: always without shading normals; with them, when every vertex
    /// normal lies clearly on one side of the winding normal (cosine above 10⁻³, far beyond
    /// what rounding the interpolation can change) and is not tiny.
    pub fn constant_oriented_normal(&self, i: usize) -> Option<Vec3> {
        let ng = self.winding_normal(i);
        let Some(ns) = &self.n else {
            return Some(if self.flip_normals { -ng } else { ng });
        };
        let [a, b, c] = self.tri(i);
        let cosines = [ns[a], ns[b], ns[c]].map(|v| {
            let len = v.length();
            if len >= 1e-6 && len.is_finite() {
                ng.dot(v) / len
            } else {
                0.0
            }
        });
        if !ng.is_finite() {
            None
        } else if cosines.iter().all(|&c| c > 1e-3) {
            Some(ng)
        } else if cosines.iter().all(|&c| c < -1e-3) {
            Some(-ng)
        } else {
            None
        }
    }
}

/// Per-ray constants of the watertight test: the axis permutation and shear.
#[derive(Clone, Copy, Debug)]
pub struct RayShear {
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl RayShear {
    /// Precompute for a direction.
    #[inline]
    pub fn new(d: Vec3) -> RayShear {
        let kz = d.abs().max_dimension();
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let dz = d[kz];
        RayShear {
            kx,
            ky,
            kz,
            sx: -d[kx] / dz,
            sy: -d[ky] / dz,
            sz: 1.0 / dz,
        }
    }
}

/// Watertight ray–triangle test. Returns (t, b0, b1, b2) for a hit with 0 < t < t_max.
#[inline(always)]
pub fn intersect_triangle(
    o: Vec3,
    sh: &RayShear,
    t_max: f32,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
) -> Option<(f32, f32, f32, f32)> {
    let a = p0 - o;
    let b = p1 - o;
    let c = p2 - o;
    let (ax, ay, az) = (a[sh.kx], a[sh.ky], a[sh.kz]);
    let (bx, by, bz) = (b[sh.kx], b[sh.ky], b[sh.kz]);
    let (cx, cy, cz) = (c[sh.kx], c[sh.ky], c[sh.kz]);
    let ax = ax + sh.sx * az;
    let ay = ay + sh.sy * az;
    let bx = bx + sh.sx * bz;
    let by = by + sh.sy * bz;
    let cx = cx + sh.sx * cz;
    let cy = cy + sh.sy * cz;
    let mut e0 = bx * cy - by * cx;
    let mut e1 = cx * ay - cy * ax;
    let mut e2 = ax * by - ay * bx;
    if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
        e0 = (bx as f64 * cy as f64 - by as f64 * cx as f64) as f32;
        e1 = (cx as f64 * ay as f64 - cy as f64 * ax as f64) as f32;
        e2 = (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32;
    }
    if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
        return None;
    }
    let det = e0 + e1 + e2;
    if det == 0.0 {
        return None;
    }
    let az = az * sh.sz;
    let bz = bz * sh.sz;
    let cz = cz * sh.sz;
    let t_scaled = e0 * az + e1 * bz + e2 * cz;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let t = t_scaled * inv_det;
    // Conservative check that t is positive despite rounding (pbrt-v3 §3.9.6).
    let max_zt = az.abs().max(bz.abs()).max(cz.abs());
    let delta_z = gamma(3) * max_zt;
    let max_xt = ax.abs().max(bx.abs()).max(cx.abs());
    let max_yt = ay.abs().max(by.abs()).max(cy.abs());
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().max(e1.abs()).max(e2.abs());
    let delta_t =
        3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    if t <= delta_t {
        return None;
    }
    Some((t, e0 * inv_det, e1 * inv_det, e2 * inv_det))
}

/// Four triangles side by side for [`tri4_intersect`]: `v[vertex][axis][lane]`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct Tri4 {
    /// vertex coordinates, one lane per triangle
    pub v: [[[f32; 4]; 3]; 3],
    /// lanes in use (bit `j` for lane `j`)
    pub lanes: u32,
    /// the caller's index of each lane's triangle
    pub prim: [u32; 4],
    /// each lane's mesh and vertex indices in it (set by the caller; [`Tri4::pack`] leaves
    /// them zero): a hit takes them from here, so that its interaction waits for no index
    /// lookup, and can prefetch the vertices' normals and texture coordinates at once
    pub source: [TriSource; 4],
}

/// Where a packed triangle's vertex data lives: its mesh and its vertex indices there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TriSource {
    /// mesh index ([`NONE`]: not a triangle)
    pub mesh: u32,
    /// vertex indices in the mesh
    pub vtx: [u32; 3],
}

impl TriSource {
    /// Not a triangle.
    pub const NONE: TriSource = TriSource {
        mesh: NONE,
        vtx: [0; 3],
    };

    /// Triangle `tri` of `m`, which is mesh number `mesh`.
    #[inline(always)]
    pub fn of(mesh: u32, m: &TriangleMesh, tri: u32) -> TriSource {
        TriSource {
            mesh,
            vtx: m.tri(tri as usize).map(|v| v as u32),
        }
    }
}

impl Tri4 {
    /// Packs up to four triangles `(vertices, index)`; unused lanes are masked off.
    pub fn pack(tris: &[([Vec3; 3], u32)]) -> Tri4 {
        debug_assert!(!tris.is_empty() && tris.len() <= 4);
        let mut t = Tri4 {
            v: [[[0.0; 4]; 3]; 3],
            lanes: 0,
            prim: [0; 4],
            source: [TriSource::NONE; 4],
        };
        for (j, (p, i)) in tris.iter().enumerate().take(4) {
            for (k, pk) in p.iter().enumerate() {
                t.v[k][0][j] = pk.x;
                t.v[k][1][j] = pk.y;
                t.v[k][2][j] = pk.z;
            }
            t.prim[j] = *i;
            t.lanes |= 1 << j;
        }
        t
    }

    /// The vertices of lane `j`.
    #[inline(always)]
    pub fn triangle(&self, j: usize) -> [Vec3; 3] {
        let v = &self.v;
        [0, 1, 2].map(|k| Vec3::new(v[k][0][j], v[k][1][j], v[k][2][j]))
    }
}

/// The watertight test of [`intersect_triangle`] on the four lanes of a [`Tri4`] at once.
///
/// Every lane computes the same float operations in the same order as the scalar test, so a
/// lane in `hit` is exactly a scalar hit (with the same t and barycentrics) against `t_max`;
/// lanes in `fallback` have an edge function of exactly zero, which the scalar test
/// re-evaluates in double precision, so the caller runs the scalar test on those.
#[inline(always)]
pub fn tri4_intersect(o: Vec3, sh: &RayShear, t_max: f32, tri: &Tri4) -> Tri4Hits {
    let oo = [o.x, o.y, o.z];
    let (kx, ky, kz) = (sh.kx, sh.ky, sh.kz);
    let (ox, oy, oz) = (F4::splat(oo[kx]), F4::splat(oo[ky]), F4::splat(oo[kz]));
    let (sx, sy, sz) = (F4::splat(sh.sx), F4::splat(sh.sy), F4::splat(sh.sz));
    let [v0, v1, v2] = &tri.v;
    let az = F4::load(&v0[kz]) - oz;
    let bz = F4::load(&v1[kz]) - oz;
    let cz = F4::load(&v2[kz]) - oz;
    let ax = (F4::load(&v0[kx]) - ox) + sx * az;
    let ay = (F4::load(&v0[ky]) - oy) + sy * az;
    let bx = (F4::load(&v1[kx]) - ox) + sx * bz;
    let by = (F4::load(&v1[ky]) - oy) + sy * bz;
    let cx = (F4::load(&v2[kx]) - ox) + sx * cz;
    let cy = (F4::load(&v2[ky]) - oy) + sy * cz;
    let e0 = bx * cy - by * cx;
    let e1 = cx * ay - cy * ax;
    let e2 = ax * by - ay * bx;
    let zero = F4::splat(0.0);
    let fallback = e0.eq(zero) | e1.eq(zero) | e2.eq(zero);
    let mixed =
        (e0.lt(zero) | e1.lt(zero) | e2.lt(zero)) & (zero.lt(e0) | zero.lt(e1) | zero.lt(e2));
    let det = e0 + e1 + e2;
    // Most packets a ray meets are missed on the edge signs alone: stop before the error
    // bounds (the lanes skipped here are exactly lanes the full test misses).
    let fallback = fallback.bits() & tri.lanes;
    if fallback == 0 && tri.lanes & !(mixed | det.eq(zero)).bits() == 0 {
        return Tri4Hits::NONE;
    }
    let az = az * sz;
    let bz = bz * sz;
    let cz = cz * sz;
    let t_scaled = e0 * az + e1 * bz + e2 * cz;
    let lim = F4::splat(t_max) * det;
    let neg = det.lt(zero);
    let pos = zero.lt(det);
    // det < 0: reject t_scaled >= 0 or t_scaled < lim; det > 0: reject t_scaled <= 0 or > lim.
    let neg_bad = neg & (zero.le(t_scaled) | t_scaled.lt(lim));
    let pos_bad = pos & (t_scaled.le(zero) | lim.lt(t_scaled));
    let inv_det = F4::splat(1.0) / det;
    let t = t_scaled * inv_det;
    let max_zt = az.abs().max(bz.abs()).max(cz.abs());
    let delta_z = F4::splat(gamma(3)) * max_zt;
    let max_xt = ax.abs().max(bx.abs()).max(cx.abs());
    let max_yt = ay.abs().max(by.abs()).max(cy.abs());
    let g5 = F4::splat(gamma(5));
    let delta_x = g5 * (max_xt + max_zt);
    let delta_y = g5 * (max_yt + max_zt);
    let delta_e = F4::splat(2.0)
        * (F4::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = e0.abs().max(e1.abs()).max(e2.abs());
    let delta_t = F4::splat(3.0)
        * (F4::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
        * inv_det.abs();
    let near = t.le(delta_t);
    let miss = mixed | det.eq(zero) | neg_bad | pos_bad | near;
    Tri4Hits {
        hit: (!miss).bits() & tri.lanes & !fallback,
        fallback,
        t: t.to_array(),
        t_scaled: t_scaled.to_array(),
        det: det.to_array(),
        b: [
            (e0 * inv_det).to_array(),
            (e1 * inv_det).to_array(),
            (e2 * inv_det).to_array(),
        ],
    }
}

/// The result of [`tri4_intersect`].
#[derive(Clone, Copy, Debug)]
pub struct Tri4Hits {
    /// lanes that hit within the t_max given (bit j for lane j)
    pub hit: u32,
    /// lanes to decide with the scalar test
    pub fallback: u32,
    /// ray parameter per lane (meaningful in `hit` lanes)
    pub t: [f32; 4],
    /// t·det per lane, for re-checking a hit against a smaller t_max
    pub t_scaled: [f32; 4],
    /// the edge-function sum per lane
    pub det: [f32; 4],
    /// barycentrics `b[vertex][lane]`
    pub b: [[f32; 4]; 3],
}

impl Tri4Hits {
    /// No lane hit, none to re-test.
    const NONE: Tri4Hits = Tri4Hits {
        hit: 0,
        fallback: 0,
        t: [0.0; 4],
        t_scaled: [0.0; 4],
        det: [0.0; 4],
        b: [[0.0; 4]; 3],
    };

    /// Whether hit lane `j` is still within `t_max` (smaller than the one tested), decided as
    /// the scalar test decides it.
    #[inline(always)]
    pub fn within(&self, j: usize, t_max: f32) -> bool {
        let lim = t_max * self.det[j];
        if self.det[j] > 0.0 {
            !(self.t_scaled[j] > lim)
        } else {
            !(self.t_scaled[j] < lim)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::sampling::Rng;

    fn quad_mesh() -> TriangleMesh {
        TriangleMesh {
            p: vec![
                vec3(0.0, 0.0, 0.0),
                vec3(1.0, 0.0, 0.0),
                vec3(1.0, 1.0, 0.0),
                vec3(0.0, 1.0, 0.0),
            ],
            indices: vec![0, 1, 2, 0, 2, 3],
            alpha: NONE,
            ..Default::default()
        }
    }

    /// Without normal derivatives a hit's interaction is the full one bit for bit, but for
    /// dndu and dndv, which stay zero (and which the full one has, with curved normals).
    #[test]
    fn interactions_without_normal_derivatives_differ_only_in_them() {
        let mut rng = Rng::new(5);
        let mut v = |s: f32| {
            vec3(
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
            ) * s
        };
        let p: Vec<Vec3> = (0..30).map(|_| v(2.0)).collect();
        let n: Vec<Vec3> = (0..30)
            .map(|_| (v(1.0) + vec3(0.0, 0.0, 1.0)).normalize())
            .collect();
        let uv: Vec<Vec2> = (0..30)
            .map(|k| vec2(k as f32 * 0.1, (k * k) as f32 * 0.01))
            .collect();
        let m = TriangleMesh {
            p,
            n: Some(n),
            uv: Some(uv),
            indices: (0..30).collect(),
            ..Default::default()
        };
        let mut compared = 0;
        for i in 0..m.len() {
            for _ in 0..50 {
                let [p0, p1, p2] = m.positions(i);
                let target = (p0 + p1 + p2) * (1.0 / 3.0) + v(0.3);
                let o = target + v(6.0);
                let ray = Ray::new(o, target - o, f32::INFINITY);
                let sh = RayShear::new(ray.d);
                let Some((t, b0, b1, b2)) = intersect_triangle(ray.o, &sh, ray.t_max, p0, p1, p2)
                else {
                    continue;
                };
                let at = |d| {
                    m.interaction_at(m.tri(i), [p0, p1, p2], &ray, t, [b0, b1, b2], [1, 2, 3], d)
                };
                let (mut full, lean) = (at(true), at(false));
                assert_eq!((lean.dndu, lean.dndv), (Vec3::ZERO, Vec3::ZERO));
                assert!(full.dndu != Vec3::ZERO || full.dndv != Vec3::ZERO);
                (full.dndu, full.dndv) = (Vec3::ZERO, Vec3::ZERO);
                assert_eq!(format!("{full:?}"), format!("{lean:?}"));
                compared += 1;
            }
        }
        assert!(compared > 300, "{compared} hits");
    }

    #[test]
    fn hit_matches_analytic() {
        let m = quad_mesh();
        let ray = Ray::new(vec3(0.25, 0.1, 2.0), vec3(0.0, 0.0, -1.0), f32::INFINITY);
        let sh = RayShear::new(ray.d);
        let [p0, p1, p2] = m.positions(0);
        let (t, b0, b1, b2) = intersect_triangle(ray.o, &sh, ray.t_max, p0, p1, p2).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        let p = p0 * b0 + p1 * b1 + p2 * b2;
        assert!((p - vec3(0.25, 0.1, 0.0)).length() < 1e-6);
        // t_max excludes it.
        assert!(intersect_triangle(ray.o, &sh, 1.5, p0, p1, p2).is_none());
        // Behind the origin.
        let back = Ray::new(vec3(0.25, 0.1, 2.0), vec3(0.0, 0.0, 1.0), f32::INFINITY);
        let sh = RayShear::new(back.d);
        assert!(intersect_triangle(back.o, &sh, back.t_max, p0, p1, p2).is_none());
        let si = m.interaction(0, &ray, t, [b0, b1, b2]);
        // cross(p0 - p2, p1 - p2) for counter-clockwise winding seen from +z points to +z.
        assert!((si.n - vec3(0.0, 0.0, 1.0)).length() < 1e-6);
        assert!((si.p - p).length() < 1e-6);
    }

    #[test]
    fn shared_edge_is_watertight() {
        // Rays aimed exactly at the diagonal shared by the two triangles must hit one of them.
        let m = quad_mesh();
        let mut rng = Rng::new(7);
        for _ in 0..20000 {
            let s = rng.uniform();
            let target = vec3(s, s, 0.0);
            let o = vec3(
                rng.uniform() * 4.0 - 2.0,
                rng.uniform() * 4.0 - 2.0,
                1.0 + rng.uniform(),
            );
            let d = target - o;
            let sh = RayShear::new(d);
            let hits = (0..2)
                .filter(|&i| {
                    let [p0, p1, p2] = m.positions(i);
                    intersect_triangle(o, &sh, f32::INFINITY, p0, p1, p2).is_some()
                })
                .count();
            assert!(hits >= 1, "ray through the shared edge slipped through");
        }
    }

    #[test]
    fn tri4_hits_are_the_scalar_hits_bit_for_bit() {
        let mut rng = Rng::new(7);
        let mut v = |s: f32| {
            vec3(
                rng.uniform() * s - s / 2.0,
                rng.uniform() * s - s / 2.0,
                rng.uniform() * s - s / 2.0,
            )
        };
        let (mut exact, mut fallbacks) = (0, 0);
        for k in 0..20000 {
            let a = v(2.0);
            let mut tris: Vec<([Vec3; 3], u32)> =
                (0..4).map(|j| ([a, v(2.0), v(2.0)], j)).collect();
            if k % 7 == 0 {
                // An axis-aligned triangle through the ray origin's plane: edge functions of
                // exactly zero, decided by the scalar double-precision fallback.
                let o = tris[0].0[0];
                tris[1].0 = [o, o + vec3(1.0, 0.0, 0.0), o + vec3(0.0, 1.0, 0.0)];
            }
            let n = 1 + k % 4;
            let pk = Tri4::pack(&tris[..n]);
            let o = if k % 7 == 0 {
                tris[0].0[0] - vec3(0.0, 0.0, 1.0)
            } else {
                v(8.0)
            };
            let d = if k % 7 == 0 {
                vec3(0.0, 0.0, 1.0)
            } else {
                a + v(1.0) - o
            };
            let sh = RayShear::new(d);
            let t_max = if k % 3 == 0 { f32::INFINITY } else { 1.0 };
            let h = tri4_intersect(o, &sh, t_max, &pk);
            assert_eq!((h.hit | h.fallback) & !pk.lanes, 0);
            assert_eq!(h.hit & h.fallback, 0);
            for (j, (p, _)) in tris[..n].iter().enumerate() {
                let scalar = intersect_triangle(o, &sh, t_max, p[0], p[1], p[2]);
                if h.fallback & (1 << j) != 0 {
                    fallbacks += 1;
                    continue;
                }
                match scalar {
                    Some((t, b0, b1, b2)) => {
                        exact += 1;
                        assert!(h.hit & (1 << j) != 0, "lane {j} of case {k} missed");
                        assert_eq!(t.to_bits(), h.t[j].to_bits());
                        assert_eq!(
                            [b0, b1, b2].map(f32::to_bits),
                            [h.b[0][j], h.b[1][j], h.b[2][j]].map(f32::to_bits)
                        );
                        // A smaller t_max decides as the scalar test does.
                        for shrink in [t, t * 0.999, t * 1.001] {
                            let s = intersect_triangle(o, &sh, shrink, p[0], p[1], p[2]);
                            assert_eq!(h.within(j, shrink), s.is_some(), "case {k} lane {j}");
                        }
                    }
                    None => assert!(h.hit & (1 << j) == 0, "lane {j} of case {k} hit"),
                }
            }
        }
        assert!(exact > 1000 && fallbacks > 100, "{exact} {fallbacks}");
    }

    #[test]
    fn tri4_candidates_cover_every_scalar_hit() {
        let mut rng = Rng::new(99);
        let mut v = |s: f32| {
            vec3(
                rng.uniform() * s - s / 2.0,
                rng.uniform() * s - s / 2.0,
                rng.uniform() * s - s / 2.0,
            )
        };
        let (mut hits, mut rejected) = (0, 0);
        for k in 0..20000 {
            // Small triangles around the origin, some sharing vertices, some degenerate.
            let a = v(2.0);
            let mut tris: Vec<([Vec3; 3], u32)> =
                (0..4).map(|j| ([a, v(2.0), v(2.0)], j)).collect();
            tris[3].0[2] = tris[3].0[1];
            let n = 1 + k % 4;
            let pk = Tri4::pack(&tris[..n]);
            let o = v(8.0);
            let d = a + v(1.0) - o;
            let sh = RayShear::new(d);
            let t_max = if k % 3 == 0 { f32::INFINITY } else { 1.0 };
            let h = tri4_intersect(o, &sh, t_max, &pk);
            let mask = h.hit | h.fallback;
            assert_eq!(mask & !pk.lanes, 0);
            for (j, (p, _)) in tris[..n].iter().enumerate() {
                assert_eq!(pk.triangle(j), *p);
                let scalar = intersect_triangle(o, &sh, t_max, p[0], p[1], p[2]).is_some();
                if scalar {
                    hits += 1;
                    assert!(mask & (1 << j) != 0, "lane {j} of case {k} missed");
                } else if mask & (1 << j) == 0 {
                    rejected += 1;
                }
            }
        }
        // Both outcomes occur, and the packet test settles the misses itself.
        assert!(hits > 1000 && rejected > 10000, "{hits} {rejected}");
    }

    #[test]
    fn sample_is_on_triangle_and_normal_flips() {
        let mut m = quad_mesh();
        let (p, _, n, pdf) = m.sample(1, [0.3, 0.6]);
        assert!(p.z == 0.0 && p.x <= p.y + 1e-6);
        assert!((pdf - 2.0).abs() < 1e-5);
        assert!(n.z > 0.99);
        m.flip_normals = true;
        assert!(m.sample(1, [0.3, 0.6]).2.z < -0.99);
        // Shading normals decide the orientation when present.
        m.n = Some(vec![vec3(0.0, 0.0, 1.0); 4]);
        assert!(m.sample(1, [0.3, 0.6]).2.z > 0.99);
    }

    #[test]
    fn constant_normal_is_the_normal_everywhere_or_none() {
        let mut rng = Rng::new(17);
        let (mut constant, mut varying) = (0, 0);
        for k in 0..400 {
            let mut m = quad_mesh();
            m.flip_normals = k % 2 == 0;
            // No shading normals, normals on one side, or some tilted past the triangle's
            // plane (the interpolated orientation then changes across the triangle).
            if k % 4 != 1 {
                let mixed = k % 4 != 0;
                let side = if k % 8 < 4 { 1.0 } else { -1.0 };
                m.n = Some(
                    (0..4)
                        .map(|_| {
                            let t = |r: f32| r - 0.5;
                            let z = if mixed { rng.uniform() - 0.3 } else { 1.0 };
                            vec3(t(rng.uniform()), t(rng.uniform()), side * z)
                                * (0.5 + rng.uniform())
                        })
                        .collect(),
                );
            }
            for tri in 0..2 {
                let fixed = m.constant_oriented_normal(tri);
                match fixed {
                    Some(_) => constant += 1,
                    None => varying += 1,
                }
                for _ in 0..50 {
                    let u = rng.uniform2();
                    let plain = m.sample(tri, u);
                    let with = m.sample_with(tri, u, fixed, m.area(tri));
                    assert_eq!(plain.0.to_array(), with.0.to_array());
                    assert_eq!(plain.2.to_array(), with.2.to_array(), "case {k}");
                    assert_eq!(plain.3.to_bits(), with.3.to_bits());
                }
            }
        }
        assert!(constant > 200 && varying > 20, "{constant} {varying}");
    }
}
