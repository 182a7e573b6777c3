//! pbrt-v3 `Shape "nurbs"` and `Shape "heightfield"`, both turned into triangle meshes as
//! pbrt-v3 does.
//!
//! NURBS surfaces are evaluated exactly (rational tensor-product B-splines, Cox–de Boor
//! recursion) on a regular grid of parameter values and triangulated, with vertex normals from
//! the cross product of the analytic partial derivatives and uvs equal to the parameter values.
//! Evaluation is done in `f64`; the mesh is stored in `f32`.

// Negated comparisons such as `!(x > 0.0)` are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::geometry::dvec::{cross, dot, sub, to64};

/// A triangle mesh in object space.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, one per position, or empty when the shape has none (the renderer
    /// then uses the triangles' geometric normals).
    pub normals: Vec<[f32; 3]>,
    /// Vertex texture coordinates, one per position.
    pub uvs: Vec<[f32; 2]>,
    /// Triangle vertex indices, three per triangle, counter-clockwise around the normal.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// The number of evaluation points per parametric direction pbrt-v3 uses for NURBS.
pub const PBRT_NURBS_DICE: usize = 30;
/// Largest `dice` accepted by [`tessellate_nurbs`] (16.7 million vertices).
pub const MAX_DICE: usize = 4096;

/// Tessellates a pbrt-v3 NURBS surface into a `dice × dice` grid of vertices.
///
/// * `nu`, `nv`: number of control points in u and v; `uorder`, `vorder`: orders
///   (degree + 1, at least 2 and at most `nu` / `nv`).
/// * `uknots` (`nu + uorder` values) and `vknots` (`nv + vorder` values): non-decreasing knot
///   vectors.
/// * `[u0, u1]`, `[v0, v1]`: the parameter range to tessellate, inside the valid domain
///   `[uknots[uorder-1], uknots[nu]]` (pbrt's defaults are these bounds).
/// * `p`: `nu · nv` homogeneous control points `[x·w, y·w, z·w, w]`, u varying fastest
///   (`P` gives `w = 1`; `Pw` values are taken as given, as in pbrt / RenderMan). Weights must
///   be positive.
/// * `dice`: points per parametric direction (pbrt uses [`PBRT_NURBS_DICE`]), from 2 to
///   [`MAX_DICE`].
///
/// Vertex `i + j·dice` is the surface at `(u_i, v_j)`, `u_i = lerp(i/(dice-1), u0, u1)`, with
/// `uv = (u_i, v_j)` and normal `normalize(∂S/∂u × ∂S/∂v)` (where that cross product vanishes,
/// e.g. at a pole, the average of the adjacent triangles' normals is used).
#[allow(clippy::too_many_arguments)] // the signature mirrors pbrt's parameter list
pub fn tessellate_nurbs(
    nu: usize,
    nv: usize,
    uorder: usize,
    vorder: usize,
    uknots: &[f32],
    vknots: &[f32],
    u0: f32,
    u1: f32,
    v0: f32,
    v1: f32,
    p: &[[f32; 4]],
    dice: usize,
) -> Result<Mesh, String> {
    let ubasis = Basis::new("u", nu, uorder, uknots)?;
    let vbasis = Basis::new("v", nv, vorder, vknots)?;
    let npts = nu
        .checked_mul(nv)
        .ok_or_else(|| "nurbs: nu * nv overflows".to_string())?;
    if p.len() != npts {
        return Err(format!(
            "nurbs: expected nu * nv = {nu} * {nv} = {npts} control points, got {}",
            p.len()
        ));
    }
    for (i, c) in p.iter().enumerate() {
        if c.iter().any(|x| !x.is_finite()) {
            return Err(format!("nurbs: control point {i} is not finite"));
        }
        if !(c[3] > 0.0) {
            return Err(format!(
                "nurbs: control point {i} has weight {}; weights must be positive",
                c[3]
            ));
        }
    }
    let (u0, u1) = ubasis.check_range("u", u0, u1)?;
    let (v0, v1) = vbasis.check_range("v", v0, v1)?;
    if !(2..=MAX_DICE).contains(&dice) {
        return Err(format!(
            "nurbs: dice must be between 2 and {MAX_DICE} (got {dice})"
        ));
    }
    let nverts = dice * dice;

    let pw: Vec<[f64; 4]> = p
        .iter()
        .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64, c[3] as f64])
        .collect();
    let params = |i: usize, a: f64, b: f64| {
        let f = i as f64 / (dice - 1) as f64;
        if i == dice - 1 {
            b
        } else {
            (1.0 - f) * a + f * b
        }
    };
    let ueval: Vec<Eval> = (0..dice).map(|i| ubasis.eval(params(i, u0, u1))).collect();
    let veval: Vec<Eval> = (0..dice).map(|j| vbasis.eval(params(j, v0, v1))).collect();

    let mut positions = Vec::with_capacity(nverts);
    let mut normals = Vec::with_capacity(nverts);
    let mut uvs = Vec::with_capacity(nverts);
    let mut degenerate = Vec::new();
    for ve in &veval {
        for ue in &ueval {
            let mut h = [0.0f64; 4];
            let mut hu = [0.0f64; 4];
            let mut hv = [0.0f64; 4];
            for (b, (nvb, dvb)) in ve.n.iter().zip(ve.d.iter()).enumerate() {
                let row = (ve.first + b) * nu;
                for (a, (nua, dua)) in ue.n.iter().zip(ue.d.iter()).enumerate() {
                    let c = &pw[row + ue.first + a];
                    for k in 0..4 {
                        h[k] += nua * nvb * c[k];
                        hu[k] += dua * nvb * c[k];
                        hv[k] += nua * dvb * c[k];
                    }
                }
            }
            let w = h[3];
            let s = [h[0] / w, h[1] / w, h[2] / w];
            let mut su = [0.0; 3];
            let mut sv = [0.0; 3];
            for k in 0..3 {
                su[k] = (hu[k] - s[k] * hu[3]) / w;
                sv[k] = (hv[k] - s[k] * hv[3]) / w;
            }
            let n = cross(su, sv);
            let scale_ref = (dot(su, su) * dot(sv, sv)).sqrt();
            let nl = dot(n, n).sqrt();
            if nl > 1e-12 * scale_ref && nl.is_finite() {
                normals.push([(n[0] / nl) as f32, (n[1] / nl) as f32, (n[2] / nl) as f32]);
            } else {
                degenerate.push(positions.len());
                normals.push([0.0; 3]);
            }
            positions.push([s[0] as f32, s[1] as f32, s[2] as f32]);
            uvs.push([ue.t as f32, ve.t as f32]);
        }
    }
    let indices = grid_indices(dice, dice);
    if !degenerate.is_empty() {
        fix_normals_from_faces(&positions, &indices, &degenerate, &mut normals);
    }
    Ok(Mesh {
        positions,
        normals,
        uvs,
        indices,
    })
}

/// pbrt-v3 `Shape "heightfield"`: an `nu × nv` grid of heights `z[u + v·nu]` over the unit
/// square.
///
/// Vertex `u + v·nu` is `(u/(nu-1), v/(nv-1), z[u + v·nu])` with `uv = (x, y)`; each grid cell
/// becomes two triangles, counter-clockwise seen from +z. As in pbrt-v3 no vertex normals are
/// produced (`normals` is empty).
pub fn heightfield(nu: usize, nv: usize, z: &[f32]) -> Result<Mesh, String> {
    if nu < 2 || nv < 2 {
        return Err(format!(
            "heightfield: nu and nv must both be at least 2 (got {nu} and {nv})"
        ));
    }
    let n = nu
        .checked_mul(nv)
        .filter(|n| *n <= u32::MAX as usize)
        .ok_or_else(|| format!("heightfield: {nu} x {nv} grid is too large"))?;
    if z.len() != n {
        return Err(format!(
            "heightfield: expected nu * nv = {nu} * {nv} = {n} heights \"Pz\", got {}",
            z.len()
        ));
    }
    if let Some(i) = z.iter().position(|h| !h.is_finite()) {
        return Err(format!("heightfield: height {i} is not finite"));
    }
    let mut positions = Vec::with_capacity(n);
    let mut uvs = Vec::with_capacity(n);
    for v in 0..nv {
        let y = v as f32 / (nv - 1) as f32;
        for u in 0..nu {
            let x = u as f32 / (nu - 1) as f32;
            positions.push([x, y, z[v * nu + u]]);
            uvs.push([x, y]);
        }
    }
    Ok(Mesh {
        positions,
        normals: Vec::new(),
        uvs,
        indices: grid_indices(nu, nv),
    })
}

/// Two triangles per cell of an `nx × ny` vertex grid (x fastest), wound so that the normal is
/// along (∂/∂x × ∂/∂y).
fn grid_indices(nx: usize, ny: usize) -> Vec<u32> {
    let mut idx = Vec::with_capacity(6 * (nx - 1) * (ny - 1));
    for y in 0..ny - 1 {
        for x in 0..nx - 1 {
            let a = (y * nx + x) as u32;
            let b = a + 1;
            let c = ((y + 1) * nx + x + 1) as u32;
            let d = ((y + 1) * nx + x) as u32;
            idx.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    idx
}

/// Replaces the normals of the listed vertices by the area-weighted average of the normals of
/// the triangles around them.
fn fix_normals_from_faces(
    positions: &[[f32; 3]],
    indices: &[u32],
    which: &[usize],
    normals: &mut [[f32; 3]],
) {
    let mut acc = vec![[0.0f64; 3]; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        let pa = to64(positions[a]);
        let e1 = sub(to64(positions[b]), pa);
        let e2 = sub(to64(positions[c]), pa);
        let n = cross(e1, e2);
        for &i in &[a, b, c] {
            for k in 0..3 {
                acc[i][k] += n[k];
            }
        }
    }
    for &i in which {
        let n = acc[i];
        let l = dot(n, n).sqrt();
        normals[i] = if l > 0.0 && l.is_finite() {
            [(n[0] / l) as f32, (n[1] / l) as f32, (n[2] / l) as f32]
        } else {
            [0.0, 0.0, 1.0]
        };
    }
}

/// A validated knot vector.
struct Basis {
    n: usize,
    order: usize,
    knots: Vec<f64>,
}

/// Non-zero basis functions (and first derivatives) at one parameter value.
struct Eval {
    t: f64,
    /// Index of the first control point with a non-zero basis function.
    first: usize,
    n: Vec<f64>,
    d: Vec<f64>,
}

impl Basis {
    fn new(dir: &str, n: usize, order: usize, knots: &[f32]) -> Result<Basis, String> {
        if order < 2 {
            return Err(format!(
                "nurbs: {dir}order must be at least 2 (got {order})"
            ));
        }
        if n < order {
            return Err(format!(
                "nurbs: n{dir} ({n}) must be at least {dir}order ({order})"
            ));
        }
        let expected = n
            .checked_add(order)
            .ok_or_else(|| format!("nurbs: n{dir} + {dir}order overflows"))?;
        if knots.len() != expected {
            return Err(format!(
                "nurbs: expected n{dir} + {dir}order = {n} + {order} = {expected} {dir}knots, got {}",
                knots.len()
            ));
        }
        if let Some(i) = knots.iter().position(|k| !k.is_finite()) {
            return Err(format!("nurbs: {dir}knots[{i}] is not finite"));
        }
        if let Some(i) = knots.windows(2).position(|w| w[1] < w[0]) {
            return Err(format!(
                "nurbs: {dir}knots must be non-decreasing ({dir}knots[{}] = {} < {dir}knots[{i}] = {})",
                i + 1,
                knots[i + 1],
                knots[i]
            ));
        }
        if !(knots[order - 1] < knots[n]) {
            return Err(format!(
                "nurbs: empty {dir} domain: {dir}knots[{}] = {} must be less than {dir}knots[{n}] = {}",
                order - 1,
                knots[order - 1],
                knots[n]
            ));
        }
        Ok(Basis {
            n,
            order,
            knots: knots.iter().map(|&k| k as f64).collect(),
        })
    }

    fn domain(&self) -> (f64, f64) {
        (self.knots[self.order - 1], self.knots[self.n])
    }

    fn check_range(&self, dir: &str, a: f32, b: f32) -> Result<(f64, f64), String> {
        let (lo, hi) = self.domain();
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(format!(
                "nurbs: {dir}0 = {a} must be finite and less than {dir}1 = {b}"
            ));
        }
        let tol = 1e-6 * (hi - lo).max(lo.abs()).max(hi.abs());
        let (a, b) = (a as f64, b as f64);
        if a < lo - tol || b > hi + tol {
            return Err(format!(
                "nurbs: parameter range [{a}, {b}] in {dir} is outside the valid domain [{lo}, {hi}]"
            ));
        }
        Ok((a.max(lo), b.min(hi)))
    }

    /// The knot span `k` (`knots[k] <= t < knots[k+1]`, non-empty, `order-1 <= k <= n-1`).
    fn span(&self, t: f64) -> usize {
        let (lo, hi) = (self.order - 1, self.n - 1);
        let k = &self.knots;
        if t >= k[self.n] {
            // Last non-empty span.
            return (lo..=hi).rev().find(|&i| k[i] < k[i + 1]).unwrap_or(hi);
        }
        if t <= k[lo] {
            return (lo..=hi).find(|&i| k[i] < k[i + 1]).unwrap_or(lo);
        }
        // Binary search for knots[s] <= t < knots[s+1].
        let (mut a, mut b) = (lo, hi + 1);
        while b - a > 1 {
            let m = (a + b) / 2;
            if k[m] <= t {
                a = m;
            } else {
                b = m;
            }
        }
        a
    }

    /// Basis functions of degree `order-1` that are non-zero at `t`, and their derivatives.
    fn eval(&self, t: f64) -> Eval {
        let deg = self.order - 1;
        let span = self.span(t);
        let k = &self.knots;
        let mut left = vec![0.0; deg + 1];
        let mut right = vec![0.0; deg + 1];
        let mut n = vec![0.0; deg + 1];
        let mut lower = vec![0.0; deg];
        n[0] = 1.0;
        for j in 1..=deg {
            if j == deg {
                lower.copy_from_slice(&n[..deg]);
            }
            left[j] = t - k[span + 1 - j];
            right[j] = k[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                let den = right[r + 1] + left[j - r];
                let tmp = if den != 0.0 { n[r] / den } else { 0.0 };
                n[r] = saved + right[r + 1] * tmp;
                saved = left[j - r] * tmp;
            }
            n[j] = saved;
        }
        // N'_{i,p} = p (N_{i,p-1} / (k[i+p] - k[i]) - N_{i+1,p-1} / (k[i+p+1] - k[i+1])),
        // where the degree p-1 functions non-zero at t are N_{span-p+1 .. span}.
        let first = span - deg;
        let mut d = vec![0.0; deg + 1];
        let p = deg as f64;
        for (r, dr) in d.iter_mut().enumerate() {
            let i = first + r;
            let a = if r >= 1 {
                let den = k[i + deg] - k[i];
                if den > 0.0 {
                    lower[r - 1] / den
                } else {
                    0.0
                }
            } else {
                0.0
            };
            let b = if r < deg {
                let den = k[i + deg + 1] - k[i + 1];
                if den > 0.0 {
                    lower[r] / den
                } else {
                    0.0
                }
            } else {
                0.0
            };
            *dr = p * (a - b);
        }
        Eval { t, first, n, d }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.next()
        }
    }

    fn len(a: [f64; 3]) -> f64 {
        dot(a, a).sqrt()
    }

    fn check_topology(m: &Mesh, dice: usize) {
        assert_eq!(m.positions.len(), dice * dice);
        assert_eq!(m.uvs.len(), dice * dice);
        assert_eq!(m.triangle_count(), 2 * (dice - 1) * (dice - 1));
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
    }

    /// Triangle winding agrees with the vertex normals.
    fn check_winding(m: &Mesh) {
        for tri in m.indices.chunks_exact(3) {
            let p: Vec<[f64; 3]> = tri.iter().map(|&i| to64(m.positions[i as usize])).collect();
            let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            if len(n) < 1e-9 {
                continue;
            }
            for &i in tri {
                assert!(dot(n, to64(m.normals[i as usize])) > 0.0);
            }
        }
    }

    #[test]
    fn bilinear_patch_is_planar() {
        let plane = |x: f32, y: f32| 0.3 * x - 0.2 * y + 1.0;
        let xy = [[0.0f32, 0.0], [2.0, 0.5], [-0.3, 1.5], [1.8, 2.2]];
        let p: Vec<[f32; 4]> = xy
            .iter()
            .map(|q| [q[0], q[1], plane(q[0], q[1]), 1.0])
            .collect();
        let k = [0.0, 0.0, 1.0, 1.0];
        let m = tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 7).unwrap();
        check_topology(&m, 7);
        check_winding(&m);
        let pn = {
            let n = [-0.3f64, 0.2, 1.0];
            let l = len(n);
            [n[0] / l, n[1] / l, n[2] / l]
        };
        for (i, (q, uv)) in m.positions.iter().zip(&m.uvs).enumerate() {
            assert!((q[2] - plane(q[0], q[1])).abs() < 1e-5);
            assert!(dot(to64(m.normals[i]), pn).abs() > 1.0 - 1e-6);
            // Bilinear interpolation of the corners.
            let (u, v) = (uv[0], uv[1]);
            let e = |k: usize| {
                (1.0 - u) * (1.0 - v) * p[0][k]
                    + u * (1.0 - v) * p[1][k]
                    + (1.0 - u) * v * p[2][k]
                    + u * v * p[3][k]
            };
            for (k, qk) in q.iter().enumerate() {
                assert!((qk - e(k)).abs() < 1e-5);
            }
            let (iu, iv) = (i % 7, i / 7);
            assert!((u - iu as f32 / 6.0).abs() < 1e-6 && (v - iv as f32 / 6.0).abs() < 1e-6);
        }
        // A sub-range of the parameters.
        let m = tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.25, 0.75, 0.5, 1.0, &p, 3).unwrap();
        assert_eq!(m.uvs[0], [0.25, 0.5]);
        assert_eq!(m.uvs[8], [0.75, 1.0]);
    }

    #[test]
    fn rational_circle_extruded_to_a_cylinder() {
        let w = std::f32::consts::FRAC_1_SQRT_2;
        let ring = [
            ([1.0f32, 0.0], 1.0),
            ([1.0, 1.0], w),
            ([0.0, 1.0], 1.0),
            ([-1.0, 1.0], w),
            ([-1.0, 0.0], 1.0),
            ([-1.0, -1.0], w),
            ([0.0, -1.0], 1.0),
            ([1.0, -1.0], w),
            ([1.0, 0.0], 1.0),
        ];
        let mut p = Vec::new();
        for z in [0.0f32, 2.0] {
            for (q, wt) in ring {
                p.push([q[0] * wt, q[1] * wt, z * wt, wt]);
            }
        }
        let uk = [
            0.0, 0.0, 0.0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1.0, 1.0, 1.0,
        ];
        let vk = [0.0, 0.0, 1.0, 1.0];
        let m = tessellate_nurbs(9, 2, 3, 2, &uk, &vk, 0.0, 1.0, 0.0, 1.0, &p, 30).unwrap();
        check_topology(&m, 30);
        check_winding(&m);
        for (q, n) in m.positions.iter().zip(&m.normals) {
            let r = (q[0] as f64).hypot(q[1] as f64);
            assert!((r - 1.0).abs() < 1e-6, "r = {r}");
            assert!(q[2] >= -1e-6 && q[2] <= 2.0 + 1e-6);
            // Normals are radial.
            let radial = dot(to64(*n), [q[0] as f64 / r, q[1] as f64 / r, 0.0]);
            assert!(radial.abs() > 1.0 - 1e-6);
        }
        // The quarter-circle knots land exactly on the axis points.
        let m = tessellate_nurbs(9, 2, 3, 2, &uk, &vk, 0.0, 1.0, 0.0, 1.0, &p, 5).unwrap();
        let expect = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]];
        for (i, e) in expect.iter().enumerate() {
            assert!((m.positions[i][0] - e[0]).abs() < 1e-6);
            assert!((m.positions[i][1] - e[1]).abs() < 1e-6);
        }
    }

    fn bezier(c: &[[f64; 3]], t: f64) -> [f64; 3] {
        let mut pts = c.to_vec();
        while pts.len() > 1 {
            pts = pts
                .windows(2)
                .map(|w| {
                    [
                        (1.0 - t) * w[0][0] + t * w[1][0],
                        (1.0 - t) * w[0][1] + t * w[1][1],
                        (1.0 - t) * w[0][2] + t * w[1][2],
                    ]
                })
                .collect();
        }
        pts[0]
    }

    #[test]
    fn cubic_bezier_patch_matches_de_casteljau() {
        let mut rng = Rng(4);
        let p: Vec<[f32; 4]> = (0..16)
            .map(|_| {
                [
                    rng.range(-1.0, 1.0) as f32,
                    rng.range(-1.0, 1.0) as f32,
                    rng.range(-1.0, 1.0) as f32,
                    1.0,
                ]
            })
            .collect();
        let k = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0];
        let m = tessellate_nurbs(4, 4, 4, 4, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 9).unwrap();
        for (q, uv) in m.positions.iter().zip(&m.uvs) {
            let rows: Vec<[f64; 3]> = (0..4)
                .map(|j| {
                    let row: Vec<[f64; 3]> = (0..4)
                        .map(|i| {
                            let c = p[j * 4 + i];
                            [c[0] as f64, c[1] as f64, c[2] as f64]
                        })
                        .collect();
                    bezier(&row, uv[0] as f64)
                })
                .collect();
            let e = bezier(&rows, uv[1] as f64);
            assert!(len(sub(to64(*q), e)) < 1e-5);
        }
    }

    #[test]
    fn bspline_normals_match_finite_differences() {
        // Rational, non-uniform, with interior knots in both directions.
        let mut rng = Rng(8);
        let (nu, nv) = (6, 5);
        let p: Vec<[f32; 4]> = (0..nu * nv)
            .map(|i| {
                let (u, v) = ((i % nu) as f64, (i / nu) as f64);
                let w = rng.range(0.5, 2.0);
                [
                    ((u + rng.range(-0.2, 0.2)) * w) as f32,
                    ((v + rng.range(-0.2, 0.2)) * w) as f32,
                    (rng.range(-0.5, 0.5) * w) as f32,
                    w as f32,
                ]
            })
            .collect();
        let uk = [0.0, 0.0, 0.0, 0.0, 0.3, 0.5, 1.0, 1.0, 1.0, 1.0];
        let vk = [0.0, 0.0, 0.0, 0.2, 0.7, 1.0, 1.0, 1.0];
        let dice = 201;
        let m = tessellate_nurbs(nu, nv, 4, 3, &uk, &vk, 0.0, 1.0, 0.0, 1.0, &p, dice).unwrap();
        check_winding(&m);
        // Central differences straddling a knot are only first-order accurate (the surface is
        // just C¹ there), so grid lines next to interior knots are skipped.
        let near_knot = |t: f32, knots: &[f32]| knots.iter().any(|&k| (t - k).abs() < 0.0075);
        for j in 1..dice - 1 {
            for i in 1..dice - 1 {
                let uv = m.uvs[j * dice + i];
                if near_knot(uv[0], &uk[4..6]) || near_knot(uv[1], &vk[3..5]) {
                    continue;
                }
                let at = |i: usize, j: usize| to64(m.positions[j * dice + i]);
                let du = sub(at(i + 1, j), at(i - 1, j));
                let dv = sub(at(i, j + 1), at(i, j - 1));
                let n = cross(du, dv);
                let n = [n[0] / len(n), n[1] / len(n), n[2] / len(n)];
                let a = dot(n, to64(m.normals[j * dice + i]));
                assert!(a > 1.0 - 1e-6, "normal mismatch at {i},{j}: {a}");
            }
        }
        // Affine invariance: constant z stays constant.
        let flat: Vec<[f32; 4]> = p.iter().map(|c| [c[0], c[1], 0.7 * c[3], c[3]]).collect();
        let m = tessellate_nurbs(nu, nv, 4, 3, &uk, &vk, 0.0, 1.0, 0.0, 1.0, &flat, 20).unwrap();
        assert!(m.positions.iter().all(|q| (q[2] - 0.7).abs() < 1e-6));
    }

    #[test]
    fn collapsed_edge_gets_finite_normals() {
        // One edge of the patch collapsed to a point (a cone apex): the analytic normal
        // vanishes there and is replaced by the neighbouring faces' normals.
        let p = [
            [0.0f32, 0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0, 1.0],
            [0.0, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        ];
        let k = [0.0, 0.0, 1.0, 1.0];
        let m = tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 4).unwrap();
        for n in &m.normals {
            let l = len(to64(*n));
            assert!((l - 1.0).abs() < 1e-5, "{n:?}");
        }
        // Fully degenerate (all points equal): still unit normals, no NaN.
        let p = [[0.5f32, 0.5, 0.5, 1.0]; 4];
        let m = tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 3).unwrap();
        assert!(m.normals.iter().all(|n| (len(to64(*n)) - 1.0).abs() < 1e-5));
    }

    #[test]
    fn nurbs_errors() {
        let k = [0.0f32, 0.0, 1.0, 1.0];
        let p = [[0.0f32, 0.0, 0.0, 1.0]; 4];
        let ok = |r: Result<Mesh, String>| r.is_ok();
        assert!(ok(tessellate_nurbs(
            2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 2
        )));
        let err = |r: Result<Mesh, String>, needle: &str| {
            let e = r.unwrap_err();
            assert!(e.contains(needle), "message {e:?} lacks {needle:?}");
        };
        err(
            tessellate_nurbs(2, 2, 2, 2, &k[..3], &k, 0.0, 1.0, 0.0, 1.0, &p, 5),
            "uknots",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k[..3], 0.0, 1.0, 0.0, 1.0, &p, 5),
            "vknots",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p[..3], 5),
            "control points",
        );
        err(
            tessellate_nurbs(2, 2, 1, 2, &k[..3], &k, 0.0, 1.0, 0.0, 1.0, &p, 5),
            "uorder",
        );
        err(
            tessellate_nurbs(2, 2, 3, 2, &[0.0; 5], &k, 0.0, 1.0, 0.0, 1.0, &p, 5),
            "uorder",
        );
        err(
            tessellate_nurbs(0, 2, 2, 2, &k[..2], &k, 0.0, 1.0, 0.0, 1.0, &[], 5),
            "uorder",
        );
        let dec = [0.0f32, 1.0, 0.5, 1.0];
        err(
            tessellate_nurbs(2, 2, 2, 2, &dec, &k, 0.0, 1.0, 0.0, 1.0, &p, 5),
            "non-decreasing",
        );
        let empty = [0.0f32, 0.0, 0.0, 0.0];
        err(
            tessellate_nurbs(2, 2, 2, 2, &empty, &k, 0.0, 0.0, 0.0, 1.0, &p, 5),
            "empty",
        );
        let nank = [0.0f32, f32::NAN, 1.0, 1.0];
        err(
            tessellate_nurbs(2, 2, 2, 2, &nank, &k, 0.0, 1.0, 0.0, 1.0, &p, 5),
            "finite",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.5, 0.5, 0.0, 1.0, &p, 5),
            "u0",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.8, 0.2, &p, 5),
            "v0",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, -0.5, 1.0, 0.0, 1.0, &p, 5),
            "domain",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.5, &p, 5),
            "domain",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, f32::NAN, 0.0, 1.0, &p, 5),
            "u0",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 1),
            "dice",
        );
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 1 << 20),
            "dice",
        );
        let mut zero_w = p;
        zero_w[2][3] = 0.0;
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &zero_w, 5),
            "weight",
        );
        let mut nan_p = p;
        nan_p[1][0] = f32::INFINITY;
        err(
            tessellate_nurbs(2, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &nan_p, 5),
            "finite",
        );
        err(
            tessellate_nurbs(usize::MAX, 2, 2, 2, &k, &k, 0.0, 1.0, 0.0, 1.0, &p, 5),
            "overflow",
        );
    }

    #[test]
    fn heightfield_grid() {
        let z = [0.0f32, 1.0, 2.0, 3.0, 4.0, 5.0];
        let m = heightfield(3, 2, &z).unwrap();
        assert_eq!(
            m.positions,
            vec![
                [0.0, 0.0, 0.0],
                [0.5, 0.0, 1.0],
                [1.0, 0.0, 2.0],
                [0.0, 1.0, 3.0],
                [0.5, 1.0, 4.0],
                [1.0, 1.0, 5.0]
            ]
        );
        assert_eq!(m.uvs[4], [0.5, 1.0]);
        assert_eq!(m.triangle_count(), 4);
        assert_eq!(m.indices, vec![0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4]);
        assert!(m.normals.is_empty());
        // Counter-clockwise seen from +z for a flat field.
        let m = heightfield(5, 4, &[0.0; 20]).unwrap();
        assert_eq!(m.triangle_count(), 2 * 4 * 3);
        for tri in m.indices.chunks_exact(3) {
            let p: Vec<[f64; 3]> = tri.iter().map(|&i| to64(m.positions[i as usize])).collect();
            assert!(cross(sub(p[1], p[0]), sub(p[2], p[0]))[2] > 0.0);
        }
        for (p, uv) in m.positions.iter().zip(&m.uvs) {
            assert_eq!([p[0], p[1]], *uv);
        }
    }

    #[test]
    fn heightfield_errors() {
        assert!(heightfield(1, 2, &[0.0, 0.0])
            .unwrap_err()
            .contains("at least 2"));
        assert!(heightfield(2, 0, &[]).is_err());
        assert!(heightfield(2, 2, &[0.0; 3])
            .unwrap_err()
            .contains("4 heights"));
        assert!(heightfield(2, 2, &[0.0, f32::NAN, 0.0, 0.0])
            .unwrap_err()
            .contains("not finite"));
        assert!(heightfield(usize::MAX, 3, &[])
            .unwrap_err()
            .contains("too large"));
    }
}
