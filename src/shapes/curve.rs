//! pbrt-v3 `Shape "curve"`: cubic Bézier curves rendered as flat ribbons facing the ray,
//! oriented ribbons, or flat ribbons shaded to look like cylinders.
//!
//! The parameter expansion ([`curve_segments`]) follows pbrt-v3's `"curve"` shape: `point P`,
//! `string basis` (`"bezier"` or `"bspline"`), `integer degree` (2 or 3), `string type`,
//! `normal N`, `float width`/`width0`/`width1` (resolved by the caller into `widths`) and
//! `integer splitdepth` (stored in [`CurveSegment::split_depth`]).
//!
//! Intersection follows the algorithm of *Physically Based Rendering* (3rd ed.), §3.7: the
//! control points are projected into a coordinate system in which the ray starts at the origin
//! and runs along +z, the curve is subdivided recursively (culling every piece whose bounding
//! box, grown by half the width, misses the ray) and each leaf is treated as a line segment
//! whose closest point to the ray is tested against the curve's width.
//!
//! Differences from pbrt-v3 (each removes an artefact; none changes what a well-behaved scene
//! looks like):
//! * the nearest hit over all sub-curves is returned (pbrt-v3 can return a farther one when a
//!   ray crosses one segment twice);
//! * at a leaf, the chord parameter pbrt uses as the curve parameter is improved by a few
//!   safeguarded Newton steps towards the curve point closest to the ray (pbrt's estimate is
//!   off when the piece's speed is not uniform and could miss rays through the centre line);
//! * pieces whose projection across the ray still turns by more than 60° at an end are split
//!   further (up to [`MAX_EXTRA_DEPTH`] levels): pbrt's flatness depth is computed in 3D and
//!   is not enough where the curve runs nearly along the ray;
//! * ribbon normals are interpolated as pbrt-v3 does (the angle clamped to 90°, the slerp
//!   weights not normalised, so a ribbon whose end normals are more than 90° apart narrows in
//!   between), except that equal end normals, where pbrt-v3 divides by zero, interpolate
//!   linearly;
//! * `u` is the parameter of the whole curve (pbrt-v3 reports the segment's own `[0, 1]`), and
//!   `dpdu` is the derivative with respect to it.
//!
//! Precision: the public interface uses `f32` (as pbrt does); all intersection and
//! conversion arithmetic is carried out internally in `f64`, so the ray-space projection of
//! control points far from the ray origin keeps its accuracy.
//!
//! Intersection allocates nothing on the heap: the recursion works on stack arrays and its
//! depth is bounded by [`MAX_SPLIT_DEPTH`] + [`MAX_REFINE_DEPTH`] + [`MAX_EXTRA_DEPTH`].

// Negated comparisons such as `!(x > 0.0)` are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::geometry::dvec::{add, cross, dot, length, normalize, scale, sub, to32, to64, V3};
use std::f64::consts::PI;

/// Default value of pbrt-v3's `integer splitdepth` parameter.
pub const DEFAULT_SPLIT_DEPTH: u32 = 3;
/// Largest `splitdepth` honoured by [`CurveSegment::intersect`]; larger values are clamped.
pub const MAX_SPLIT_DEPTH: u32 = 12;
/// Largest flatness-driven refinement depth (pbrt-v3 clamps it to 10 as well).
pub const MAX_REFINE_DEPTH: u32 = 10;
/// Extra subdivision levels allowed for pieces whose projection turns sharply (see
/// [`CurveSegment::intersect`]).
pub const MAX_EXTRA_DEPTH: u32 = 6;

/// How a curve is turned into a surface (pbrt-v3's `string type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurveType {
    /// A flat ribbon that always faces the ray (`"flat"`, the default).
    Flat,
    /// A flat ribbon facing the ray whose shading normal is bent across its width so that it
    /// looks like a tube (`"cylinder"`).
    Cylinder,
    /// A ribbon oriented by normals interpolated along the curve (`"ribbon"`).
    Ribbon,
}

impl CurveType {
    /// Parses pbrt-v3's `string type` value (`"flat"`, `"ribbon"` or `"cylinder"`).
    pub fn from_pbrt(name: &str) -> Result<CurveType, String> {
        match name {
            "flat" => Ok(CurveType::Flat),
            "ribbon" => Ok(CurveType::Ribbon),
            "cylinder" => Ok(CurveType::Cylinder),
            other => Err(format!(
                "curve: unknown type \"{other}\" (expected \"flat\", \"ribbon\" or \"cylinder\")"
            )),
        }
    }
}

/// One cubic Bézier segment of a pbrt curve, in object space.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSegment {
    /// The four cubic Bézier control points.
    pub cp: [[f32; 3]; 4],
    /// The range `[u_min, u_max]` of the whole curve's parameter `u` covered by this segment.
    pub u_range: [f32; 2],
    /// Widths at the start and the end of the segment.
    pub widths: [f32; 2],
    /// How the curve is turned into a surface.
    pub ty: CurveType,
    /// Unit normals at the start and end of the segment (ribbons only; `None` otherwise).
    pub normals: Option<[[f32; 3]; 2]>,
    /// pbrt-v3's `splitdepth`: the segment is split into `2^split_depth` pieces before the
    /// flatness-driven refinement starts (clamped to [`MAX_SPLIT_DEPTH`]).
    pub split_depth: u32,
}

/// The nearest intersection of a ray with a [`CurveSegment`], in object space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveHit {
    /// Ray parameter of the hit (`p = o + t d`).
    pub t: f32,
    /// Curve parameter along the whole curve.
    pub u: f32,
    /// Parameter across the curve, in `[0, 1]` (0.5 on the curve's centre line).
    pub v: f32,
    /// Hit point on the ray.
    pub p: [f32; 3],
    /// Derivative of the position with respect to `u` (the whole curve's parameter).
    pub dpdu: [f32; 3],
    /// Derivative of the position across the curve; its length is the curve's width.
    pub dpdv: [f32; 3],
    /// Unit geometric normal, the direction of `dpdu × dpdv` (pbrt-v3's). For flat curves it
    /// points along the ray (away from its origin); for cylinder curves it is bent across the
    /// width, sideways at the edges; for ribbons it follows the interpolated normal.
    pub n: [f32; 3],
}

/// Expands pbrt-v3 `"curve"` parameters into cubic Bézier segments.
///
/// * `points`: `point P`. With `basis == "bezier"` a curve of `n` segments needs
///   `degree · n + 1` points (consecutive segments share their end point); with
///   `basis == "bspline"` it needs `n + degree` points (uniform B-spline).
/// * `degree`: 3, or 2 (quadratic segments are degree-elevated to cubic).
/// * `ty`: `"flat"`, `"ribbon"` or `"cylinder"`.
/// * `widths`: `[width0, width1]`, the widths at the start and end of the whole curve (the caller
///   resolves pbrt's `width` default); they are interpolated linearly over the segments.
/// * `normals`: `normal N`, required for ribbons: either one normal per segment boundary
///   (`n + 1`, pbrt-v3's layout) or a separate pair per segment (`2 n`). Ignored (as pbrt-v3
///   does, with a warning) for other types.
///
/// Every segment gets `split_depth` = [`DEFAULT_SPLIT_DEPTH`]; set the field to honour a
/// `splitdepth` parameter.
pub fn curve_segments(
    points: &[[f32; 3]],
    basis: &str,
    degree: u32,
    ty: &str,
    widths: [f32; 2],
    normals: &[[f32; 3]],
) -> Result<Vec<CurveSegment>, String> {
    let ty = CurveType::from_pbrt(ty)?;
    if degree != 2 && degree != 3 {
        return Err(format!(
            "curve: degree {degree} is not supported (only 2 and 3 are)"
        ));
    }
    let deg = degree as usize;
    let ncp = points.len();
    let nseg = match basis {
        "bezier" => {
            if ncp < deg + 1 || !(ncp - 1).is_multiple_of(deg) {
                return Err(format!(
                    "curve: {ncp} control points given; the degree-{deg} Bézier basis needs \
                     {} + {deg} n points (n >= 0)",
                    deg + 1
                ));
            }
            (ncp - 1) / deg
        }
        "bspline" => {
            if ncp < deg + 1 {
                return Err(format!(
                    "curve: {ncp} control points given; the degree-{deg} B-spline basis needs \
                     at least {}",
                    deg + 1
                ));
            }
            ncp - deg
        }
        other => {
            return Err(format!(
                "curve: unknown basis \"{other}\" (expected \"bezier\" or \"bspline\")"
            ))
        }
    };
    if points.iter().flatten().any(|c| !c.is_finite()) {
        return Err("curve: control points must be finite".to_string());
    }
    if widths.iter().any(|w| !w.is_finite() || *w < 0.0) {
        return Err(format!(
            "curve: widths must be finite and non-negative (got {} and {})",
            widths[0], widths[1]
        ));
    }

    // Ribbon normals.
    let unit_normals: Vec<V3> = if ty == CurveType::Ribbon {
        if normals.is_empty() {
            return Err("curve: ribbon curves need normals \"N\"".to_string());
        }
        if normals.len() != nseg + 1 && normals.len() != 2 * nseg {
            return Err(format!(
                "curve: {} normals given for a ribbon curve of {nseg} segment(s); expected {} \
                 (one per segment end point) or {} (a pair per segment)",
                normals.len(),
                nseg + 1,
                2 * nseg
            ));
        }
        let mut out = Vec::with_capacity(normals.len());
        for (i, n) in normals.iter().enumerate() {
            match normalize(to64(*n)) {
                Some(u) if n.iter().all(|c| c.is_finite()) => out.push(u),
                _ => return Err(format!("curve: normal {i} is zero or not finite")),
            }
        }
        out
    } else {
        Vec::new()
    };
    let shared_normals = unit_normals.len() == nseg + 1;

    let pts: Vec<V3> = points.iter().map(|p| to64(*p)).collect();
    let mut segments = Vec::with_capacity(nseg);
    for s in 0..nseg {
        let bez: [V3; 4] = match (basis, deg) {
            ("bezier", 3) => [pts[3 * s], pts[3 * s + 1], pts[3 * s + 2], pts[3 * s + 3]],
            ("bezier", _) => elevate([pts[2 * s], pts[2 * s + 1], pts[2 * s + 2]]),
            (_, 3) => bspline3_to_bezier([pts[s], pts[s + 1], pts[s + 2], pts[s + 3]]),
            (_, _) => bspline2_to_bezier([pts[s], pts[s + 1], pts[s + 2]]),
        };
        let f0 = s as f64 / nseg as f64;
        let f1 = (s + 1) as f64 / nseg as f64;
        let w0 = lerp(f0, widths[0] as f64, widths[1] as f64);
        let w1 = lerp(f1, widths[0] as f64, widths[1] as f64);
        let normals = if ty == CurveType::Ribbon {
            let (a, b) = if shared_normals {
                (unit_normals[s], unit_normals[s + 1])
            } else {
                (unit_normals[2 * s], unit_normals[2 * s + 1])
            };
            Some([to32(a), to32(b)])
        } else {
            None
        };
        segments.push(CurveSegment {
            cp: [to32(bez[0]), to32(bez[1]), to32(bez[2]), to32(bez[3])],
            u_range: [f0 as f32, f1 as f32],
            widths: [w0 as f32, w1 as f32],
            ty,
            normals,
            split_depth: DEFAULT_SPLIT_DEPTH,
        });
    }
    Ok(segments)
}

/// Degree elevation of a quadratic Bézier segment to a cubic one.
fn elevate(q: [V3; 3]) -> [V3; 4] {
    [
        q[0],
        lerp3(2.0 / 3.0, q[0], q[1]),
        lerp3(1.0 / 3.0, q[1], q[2]),
        q[2],
    ]
}

/// Bézier control points of one span of a uniform cubic B-spline.
fn bspline3_to_bezier(p: [V3; 4]) -> [V3; 4] {
    let comb = |a: f64, b: f64, c: f64, d: f64| -> V3 {
        let mut r = [0.0; 3];
        for (k, rk) in r.iter_mut().enumerate() {
            *rk = a * p[0][k] + b * p[1][k] + c * p[2][k] + d * p[3][k];
        }
        r
    };
    [
        comb(1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0, 0.0),
        comb(0.0, 2.0 / 3.0, 1.0 / 3.0, 0.0),
        comb(0.0, 1.0 / 3.0, 2.0 / 3.0, 0.0),
        comb(0.0, 1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0),
    ]
}

/// Cubic Bézier control points of one span of a uniform quadratic B-spline.
fn bspline2_to_bezier(p: [V3; 3]) -> [V3; 4] {
    elevate([lerp3(0.5, p[0], p[1]), p[1], lerp3(0.5, p[1], p[2])])
}

/// Everything the recursive intersection needs, precomputed once per ray.
struct Ctx {
    /// Unit ray direction (the ray-space z axis in object space).
    ez: V3,
    widths: [f64; 2],
    /// Tolerance driving the flatness-based refinement depth.
    eps: f64,
    ribbon: Option<Ribbon>,
    /// Ray-space z of the nearest hit found so far (starts at `t_max · |d|`).
    best_z: f64,
    best: Option<Leaf>,
}

/// Spherical interpolation data for ribbon normals.
#[derive(Clone, Copy)]
struct Ribbon {
    n0: V3,
    n1: V3,
    angle: f64,
    inv_sin: f64,
}

impl Ribbon {
    /// pbrt-v3's interpolation: the angle between the unit end normals is clamped to
    /// [0°, 90°] (acos of the dot product clamped to [0, 1]) and the slerp weights are applied
    /// without normalising, so normals more than 90° apart give a normal that shrinks, and
    /// a ribbon that narrows, in between. Equal normals (where pbrt-v3 divides by zero) give
    /// the linear limit.
    fn new(n0: V3, n1: V3) -> Ribbon {
        let n0 = normalize(n0).unwrap_or([0.0, 0.0, 1.0]);
        let n1 = normalize(n1).unwrap_or(n0);
        let angle = clamp(dot(n0, n1), 0.0, 1.0).acos();
        let s = angle.sin();
        Ribbon {
            n0,
            n1,
            angle,
            inv_sin: if s > 1e-6 { 1.0 / s } else { 0.0 },
        }
    }

    /// The (not normalised) normal at segment-local parameter `u`.
    fn at(&self, u: f64) -> V3 {
        if self.inv_sin > 0.0 {
            let a = ((1.0 - u) * self.angle).sin() * self.inv_sin;
            let b = (u * self.angle).sin() * self.inv_sin;
            add(scale(self.n0, a), scale(self.n1, b))
        } else {
            lerp3(u, self.n0, self.n1)
        }
    }
}

/// The best leaf hit (ray-space data).
#[derive(Clone, Copy)]
struct Leaf {
    /// Segment-local curve parameter in `[0, 1]`.
    u: f64,
    /// Width used for the test (projected width for ribbons).
    hit_width: f64,
    /// Ray-space x and y of the closest curve point (the ray is the z axis).
    pc: [f64; 2],
}

impl Ctx {
    fn width_at(&self, u: f64) -> f64 {
        lerp(u, self.widths[0], self.widths[1])
    }

    /// Does the box of `cp`, grown by half the width over `[u0, u1]`, overlap the ray's
    /// remaining extent?
    fn overlaps(&self, cp: &[V3; 4], u0: f64, u1: f64) -> bool {
        let hw = 0.5 * self.width_at(u0).max(self.width_at(u1));
        let mut lo = cp[0];
        let mut hi = cp[0];
        for c in &cp[1..] {
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        lo[0] - hw <= 0.0
            && hi[0] + hw >= 0.0
            && lo[1] - hw <= 0.0
            && hi[1] + hw >= 0.0
            && hi[2] + hw >= 0.0
            && lo[2] - hw <= self.best_z
    }

    /// Splits unconditionally `levels` times (pbrt-v3's `splitdepth`), then refines each piece
    /// to the depth its flatness asks for.
    fn presplit(&mut self, cp: &[V3; 4], u0: f64, u1: f64, levels: u32) {
        if !self.overlaps(cp, u0, u1) {
            return;
        }
        if levels == 0 {
            let depth = refine_depth(cp, self.eps);
            self.refine(cp, u0, u1, depth, MAX_EXTRA_DEPTH);
            return;
        }
        let (a, b) = split_half(cp);
        let um = 0.5 * (u0 + u1);
        self.presplit(&a, u0, um, levels - 1);
        self.presplit(&b, um, u1, levels - 1);
    }

    /// Refines to `depth` more levels; then, while `extra` allows, keeps splitting pieces whose
    /// projection onto the plane across the ray still turns too much for the leaf test.
    fn refine(&mut self, cp: &[V3; 4], u0: f64, u1: f64, depth: u32, extra: u32) {
        if !self.overlaps(cp, u0, u1) {
            return;
        }
        if depth == 0 && (extra == 0 || projected_straight(cp)) {
            self.leaf(cp, u0, u1);
            return;
        }
        let (depth, extra) = if depth > 0 {
            (depth - 1, extra)
        } else {
            (0, extra - 1)
        };
        let (a, b) = split_half(cp);
        let um = 0.5 * (u0 + u1);
        self.refine(&a, u0, um, depth, extra);
        self.refine(&b, um, u1, depth, extra);
    }

    /// Treats the (flat enough) piece as the segment `cp[0]`–`cp[3]` and tests the ray's
    /// distance to its closest point.
    fn leaf(&mut self, cp: &[V3; 4], u0: f64, u1: f64) {
        // The ray (the ray-space origin) must lie between the planes through the end points
        // perpendicular to the end tangents, so that neighbouring pieces do not both claim it.
        let t0 = [cp[1][0] - cp[0][0], cp[1][1] - cp[0][1]];
        if -cp[0][0] * t0[0] - cp[0][1] * t0[1] < 0.0 {
            return;
        }
        let t3 = [cp[3][0] - cp[2][0], cp[3][1] - cp[2][1]];
        if -cp[3][0] * t3[0] - cp[3][1] * t3[1] > 0.0 {
            return;
        }
        let seg = [cp[3][0] - cp[0][0], cp[3][1] - cp[0][1]];
        let denom = seg[0] * seg[0] + seg[1] * seg[1];
        if !(denom > 0.0) {
            return;
        }
        // pbrt takes the chord parameter as the curve parameter; a few safeguarded Newton
        // steps then move it towards the curve point whose projection is closest to the ray,
        // which removes the error pbrt makes when the piece's speed is not uniform. A step is
        // only accepted if it brings the point closer, so this never does worse than pbrt.
        let d2 = |w: f64| {
            let p = bezier_point(cp, w);
            p[0] * p[0] + p[1] * p[1]
        };
        let mut w = clamp01((-cp[0][0] * seg[0] - cp[0][1] * seg[1]) / denom);
        let mut best = d2(w);
        for _ in 0..4 {
            let p = bezier_point(cp, w);
            let dp = bezier_derivative(cp, w);
            let ddp = bezier_second_derivative(cp, w);
            let g = p[0] * dp[0] + p[1] * dp[1];
            let gn = dp[0] * dp[0] + dp[1] * dp[1];
            let h = gn + p[0] * ddp[0] + p[1] * ddp[1];
            let mut step = if h > 0.0 { -g / h } else { -g / gn };
            if !step.is_finite() || step == 0.0 {
                break;
            }
            let mut improved = false;
            for _ in 0..4 {
                let wn = clamp01(w + step);
                let dn = d2(wn);
                if dn < best {
                    w = wn;
                    best = dn;
                    improved = true;
                    break;
                }
                step *= 0.5;
            }
            if !improved {
                break;
            }
        }
        let pc = bezier_point(cp, w);
        let u = lerp(w, u0, u1);
        let mut hit_width = self.width_at(u);
        if let Some(r) = &self.ribbon {
            hit_width *= dot(r.at(u), self.ez).abs();
        }
        if !(hit_width > 0.0) {
            return;
        }
        let dist2 = pc[0] * pc[0] + pc[1] * pc[1];
        if !(dist2 <= 0.25 * hit_width * hit_width) {
            return;
        }
        if !(pc[2] > 0.0 && pc[2] < self.best_z) {
            return;
        }
        self.best_z = pc[2];
        self.best = Some(Leaf {
            u,
            hit_width,
            pc: [pc[0], pc[1]],
        });
    }
}

/// Whether the piece's projection (ray-space x, y) is close enough to its chord for the leaf
/// test: both end tangents within 60° of the chord. pbrt's flatness depth is computed in 3D,
/// which is not enough where the curve runs nearly along the ray and its projection turns
/// sharply.
fn projected_straight(cp: &[V3; 4]) -> bool {
    let chord = [cp[3][0] - cp[0][0], cp[3][1] - cp[0][1]];
    let ok = |a: &V3, b: &V3| {
        let t = [b[0] - a[0], b[1] - a[1]];
        let d = t[0] * chord[0] + t[1] * chord[1];
        let n2 = (t[0] * t[0] + t[1] * t[1]) * (chord[0] * chord[0] + chord[1] * chord[1]);
        // cos >= 1/2, or a degenerate tangent (nothing to gain by splitting).
        n2 == 0.0 || (d > 0.0 && 4.0 * d * d >= n2)
    };
    ok(&cp[0], &cp[1]) && ok(&cp[2], &cp[3])
}

/// pbrt-v3's refinement depth: enough halvings for the control polygon to approximate the
/// curve to within 5% of its width.
fn refine_depth(cp: &[V3; 4], eps: f64) -> u32 {
    let mut l0: f64 = 0.0;
    for w in cp.windows(3) {
        let dd = sub(add(w[0], w[2]), scale(w[1], 2.0));
        l0 = l0.max(dd[0].abs()).max(dd[1].abs()).max(dd[2].abs());
    }
    if !(l0 > 0.0) {
        return 0;
    }
    let r0 = (std::f64::consts::SQRT_2 * 6.0 * l0 / (8.0 * eps)).log2() / 2.0;
    if r0.is_nan() {
        return MAX_REFINE_DEPTH;
    }
    clamp(r0, 0.0, MAX_REFINE_DEPTH as f64) as u32
}

impl CurveSegment {
    fn cp64(&self) -> [V3; 4] {
        [
            to64(self.cp[0]),
            to64(self.cp[1]),
            to64(self.cp[2]),
            to64(self.cp[3]),
        ]
    }

    /// Conservative object-space bounds: the box of the control points grown by half the
    /// larger width.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let hw = 0.5 * self.widths[0].abs().max(self.widths[1].abs());
        let mut lo = self.cp[0];
        let mut hi = self.cp[0];
        for c in &self.cp[1..] {
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        for k in 0..3 {
            lo[k] -= hw;
            hi[k] += hw;
        }
        (lo, hi)
    }

    /// pbrt's approximate area: length of the control polygon times the average width.
    pub fn area(&self) -> f32 {
        let cp = self.cp64();
        let len: f64 = (0..3).map(|i| length(sub(cp[i + 1], cp[i]))).sum();
        (len * 0.5 * (self.widths[0] as f64 + self.widths[1] as f64)) as f32
    }

    /// Nearest intersection of the object-space ray `o + t d` with `0 < t < t_max`.
    ///
    /// The curve is projected into ray space, split `2^split_depth` times and then refined
    /// recursively to the depth its flatness requires (pbrt-v3's L0 criterion, at most
    /// [`MAX_REFINE_DEPTH`] more levels, plus up to [`MAX_EXTRA_DEPTH`] where the projection
    /// turns sharply); each leaf is tested against the width at its closest point to the ray.
    /// Flat and cylinder curves face the ray; ribbons use the normal interpolated along the
    /// curve, so their apparent width is scaled by `|n · d̂|` and they vanish edge-on. Returns
    /// `None` for degenerate input (zero direction, non-finite values, zero width, ...).
    ///
    /// The hit's `v` is 0.5 on the centre line and grows along `dpdv`; for cylinder curves
    /// the normal is rotated about the tangent by `(v − ½)·180°` from the ray-facing normal.
    pub fn intersect(&self, o: [f32; 3], d: [f32; 3], t_max: f32) -> Option<CurveHit> {
        let o = to64(o);
        let d = to64(d);
        let t_max = t_max as f64;
        if !(t_max > 0.0) {
            return None;
        }
        let len = length(d);
        if !(len > 0.0 && len.is_finite()) || o.iter().any(|c| !c.is_finite()) {
            return None;
        }
        let w = [self.widths[0] as f64, self.widths[1] as f64];
        let w_max = w[0].max(w[1]);
        if !(w_max > 0.0 && w_max.is_finite()) || w[0] < 0.0 || w[1] < 0.0 {
            return None;
        }
        let cp = self.cp64();
        if cp.iter().flatten().any(|c| !c.is_finite()) {
            return None;
        }
        let ribbon = match (self.ty, self.normals) {
            (CurveType::Ribbon, Some([n0, n1])) => Some(Ribbon::new(to64(n0), to64(n1))),
            (CurveType::Ribbon, None) => return None,
            _ => None,
        };

        // Ray space: origin at o, +z along d, +x along the chord's component across the ray
        // (this keeps the projected boxes thin).
        let ez = scale(d, 1.0 / len);
        let chord = sub(cp[3], cp[0]);
        let across = sub(chord, scale(ez, dot(chord, ez)));
        let ex = match normalize(across) {
            Some(x) if length(across) > 1e-9 * length(chord) => x,
            _ => any_perpendicular(ez),
        };
        let ey = cross(ez, ex);
        let mut rcp = [[0.0; 3]; 4];
        for (r, c) in rcp.iter_mut().zip(cp.iter()) {
            let q = sub(*c, o);
            *r = [dot(q, ex), dot(q, ey), dot(q, ez)];
        }

        let mut ctx = Ctx {
            ez,
            widths: w,
            eps: 0.05 * w_max,
            ribbon,
            best_z: t_max * len,
            best: None,
        };
        ctx.presplit(&rcp, 0.0, 1.0, self.split_depth.min(MAX_SPLIT_DEPTH));
        let leaf = ctx.best?;
        let z = ctx.best_z;

        // Surface quantities at the hit.
        let t = z / len;
        let p = add(o, scale(d, t));
        let u0 = self.u_range[0] as f64;
        let u1 = self.u_range[1] as f64;
        let du = u1 - u0;
        let u_global = u0 + leaf.u * du;
        let mut tangent = bezier_derivative(&cp, leaf.u);
        if !(length(tangent) > 0.0) {
            tangent = chord;
        }
        let t_unit = normalize(tangent).unwrap_or(ex);
        let dpdu = if du > 0.0 && du.is_finite() {
            scale(tangent, 1.0 / du)
        } else {
            tangent
        };
        // pbrt-v3's frame: `left` is the tangent turned a quarter turn about the ray (to the
        // left seen along it); v grows towards the left edge.
        let left = {
            let l = cross(ez, t_unit);
            if length(l) > 1e-9 {
                normalize(l).unwrap_or(ey)
            } else {
                any_perpendicular(t_unit)
            }
        };
        let offset = add(scale(ex, -leaf.pc[0]), scale(ey, -leaf.pc[1]));
        let dist = (leaf.pc[0] * leaf.pc[0] + leaf.pc[1] * leaf.pc[1]).sqrt();
        let signed = if dot(offset, left) >= 0.0 {
            dist
        } else {
            -dist
        };
        let v = clamp01(0.5 + signed / leaf.hit_width);
        let normal_of = |dpdv: V3| normalize(cross(t_unit, dpdv)).unwrap_or(ez);

        let (dpdv, n) = match self.ty {
            CurveType::Flat => {
                let dpdv = scale(left, leaf.hit_width);
                (dpdv, normal_of(dpdv))
            }
            CurveType::Cylinder => {
                // pbrt-v3 turns dpdv about the tangent by −θ, θ = (v − ½)·180°.
                let theta = (v - 0.5) * PI;
                let (st, ct) = theta.sin_cos();
                let dpdv = scale(
                    sub(scale(left, ct), scale(cross(t_unit, left), st)),
                    leaf.hit_width,
                );
                (dpdv, normal_of(dpdv))
            }
            CurveType::Ribbon => {
                // dpdv across the ribbon, as long as the (projected) width of the hit test.
                let r = ctx.ribbon.as_ref().map(|r| r.at(leaf.u)).unwrap_or(ez);
                let across = normalize(cross(r, t_unit)).unwrap_or(left);
                let dpdv = scale(across, leaf.hit_width);
                (dpdv, normal_of(dpdv))
            }
        };
        let hit = CurveHit {
            t: t as f32,
            u: u_global as f32,
            v: v as f32,
            p: to32(p),
            dpdu: to32(dpdu),
            dpdv: to32(dpdv),
            n: to32(n),
        };
        if hit.t > 0.0 && (hit.t as f64) < t_max {
            Some(hit)
        } else {
            None
        }
    }

    /// Point on the segment at segment-local parameter `s ∈ [0, 1]` (used by tests and by
    /// callers that need to sample the centre line).
    pub fn eval(&self, s: f32) -> [f32; 3] {
        to32(bezier_point(&self.cp64(), s as f64))
    }
}

// ---------------------------------------------------------------------------------------------
// Bézier helpers

fn bezier_point(cp: &[V3; 4], s: f64) -> V3 {
    let a = lerp3(s, cp[0], cp[1]);
    let b = lerp3(s, cp[1], cp[2]);
    let c = lerp3(s, cp[2], cp[3]);
    let ab = lerp3(s, a, b);
    let bc = lerp3(s, b, c);
    lerp3(s, ab, bc)
}

fn bezier_second_derivative(cp: &[V3; 4], s: f64) -> V3 {
    let a = add(sub(cp[2], scale(cp[1], 2.0)), cp[0]);
    let b = add(sub(cp[3], scale(cp[2], 2.0)), cp[1]);
    scale(lerp3(s, a, b), 6.0)
}

fn bezier_derivative(cp: &[V3; 4], s: f64) -> V3 {
    let d0 = sub(cp[1], cp[0]);
    let d1 = sub(cp[2], cp[1]);
    let d2 = sub(cp[3], cp[2]);
    let a = lerp3(s, d0, d1);
    let b = lerp3(s, d1, d2);
    scale(lerp3(s, a, b), 3.0)
}

/// de Casteljau subdivision at the middle.
fn split_half(cp: &[V3; 4]) -> ([V3; 4], [V3; 4]) {
    let m01 = lerp3(0.5, cp[0], cp[1]);
    let m12 = lerp3(0.5, cp[1], cp[2]);
    let m23 = lerp3(0.5, cp[2], cp[3]);
    let m012 = lerp3(0.5, m01, m12);
    let m123 = lerp3(0.5, m12, m23);
    let mid = lerp3(0.5, m012, m123);
    ([cp[0], m01, m012, mid], [mid, m123, m23, cp[3]])
}

// ---------------------------------------------------------------------------------------------
// Small helpers (the f64 vector ones are in `geometry::dvec`)

fn lerp(t: f64, a: f64, b: f64) -> f64 {
    (1.0 - t) * a + t * b
}
fn lerp3(t: f64, a: V3, b: V3) -> V3 {
    [
        lerp(t, a[0], b[0]),
        lerp(t, a[1], b[1]),
        lerp(t, a[2], b[2]),
    ]
}
/// NaN-tolerant clamp (never panics; NaN maps to `lo`).
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if x >= hi {
        hi
    } else if x >= lo {
        x
    } else {
        lo
    }
}
fn clamp01(x: f64) -> f64 {
    clamp(x, 0.0, 1.0)
}
/// A unit vector perpendicular to the unit vector `a`.
fn any_perpendicular(a: V3) -> V3 {
    let b = if a[0].abs() > a[1].abs() {
        [-a[2], 0.0, a[0]]
    } else {
        [0.0, a[2], -a[1]]
    };
    normalize(b).unwrap_or([1.0, 0.0, 0.0])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic PRNG (xorshift64*), uniform in [0, 1).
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
        fn point(&mut self, s: f64) -> [f32; 3] {
            [
                self.range(-s, s) as f32,
                self.range(-s, s) as f32,
                self.range(-s, s) as f32,
            ]
        }
        fn unit(&mut self) -> V3 {
            loop {
                let p = [
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                    self.range(-1.0, 1.0),
                ];
                let l = length(p);
                if l > 0.1 && l <= 1.0 {
                    return scale(p, 1.0 / l);
                }
            }
        }
    }

    fn straight(ty: &str, w: f32, normals: &[[f32; 3]]) -> CurveSegment {
        let pts = [
            [-1.0, 0.0, 0.0],
            [-1.0 / 3.0, 0.0, 0.0],
            [1.0 / 3.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
        ];
        let mut s = curve_segments(&pts, "bezier", 3, ty, [w, w], normals).unwrap();
        assert_eq!(s.len(), 1);
        s.pop().unwrap()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn flat_straight_segment_face_on() {
        let w = 0.2f32;
        let seg = straight("flat", w, &[]);
        for i in 0..19 {
            let x = -0.9 + 0.1 * i as f32;
            for &y in &[0.0f32, 0.05, -0.05, 0.099, -0.099] {
                let h = seg
                    .intersect([x, y, -5.0], [0.0, 0.0, 1.0], f32::INFINITY)
                    .unwrap_or_else(|| panic!("no hit at x={x} y={y}"));
                assert!(close(h.t as f64, 5.0, 1e-5), "t = {}", h.t);
                assert!(
                    close(h.u as f64, (x as f64 + 1.0) / 2.0, 1e-5),
                    "u = {}",
                    h.u
                );
                assert!(close((h.v as f64 - 0.5).abs(), (y / w).abs() as f64, 1e-4));
                assert!(close(h.p[0] as f64, x as f64, 1e-6) && close(h.p[2] as f64, 0.0, 1e-5));
                // Along the ray, as pbrt-v3's dpdu × dpdv.
                assert!(close(h.n[2] as f64, 1.0, 1e-6), "n = {:?}", h.n);
                assert!(close(length(to64(h.dpdv)), w as f64, 1e-6));
                // du = 1 over the whole curve: |dpdu| = 2 (chord length).
                assert!(close(length(to64(h.dpdu)), 2.0, 1e-5));
                let c = cross(to64(h.dpdu), to64(h.dpdv));
                assert!(dot(normalize(c).unwrap(), to64(h.n)) > 0.999_999);
            }
            for &y in &[0.101f32, -0.101, 0.2, -1.0] {
                assert!(
                    seg.intersect([x, y, -5.0], [0.0, 0.0, 1.0], f32::INFINITY)
                        .is_none(),
                    "unexpected hit at x={x} y={y}"
                );
            }
        }
        // v is monotone across the curve and dpdv points towards increasing v.
        let a = seg
            .intersect([0.1, 0.05, -5.0], [0.0, 0.0, 1.0], 100.0)
            .unwrap();
        let b = seg
            .intersect([0.1, -0.05, -5.0], [0.0, 0.0, 1.0], 100.0)
            .unwrap();
        let dp = sub(to64(a.p), to64(b.p));
        assert!(
            close(
                (a.v - b.v) as f64 * dot(dp, to64(a.dpdv)) / (w as f64).powi(2),
                0.25,
                1e-3
            ) || close(
                (a.v - b.v) as f64 * dot(dp, to64(a.dpdv)),
                0.5 * 0.1 * 0.2,
                1e-5
            )
        );
        assert!((a.v - b.v) as f64 * dot(dp, to64(a.dpdv)) > 0.0);
        // Beyond the end points: miss.
        assert!(seg
            .intersect([1.02, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_none());
        assert!(seg
            .intersect([-1.02, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_none());
        // t_max and direction.
        assert!(seg
            .intersect([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], 4.99)
            .is_none());
        assert!(seg
            .intersect([0.0, 0.0, -5.0], [0.0, 0.0, -1.0], 100.0)
            .is_none());
        // From the other side the flat curve still turns to the ray (its normal along it).
        let h = seg
            .intersect([0.3, 0.0, 5.0], [0.0, 0.0, -2.0], 100.0)
            .unwrap();
        assert!(close(h.t as f64, 2.5, 1e-5) && close(h.n[2] as f64, -1.0, 1e-6));
        // Oblique view: the flat curve turns to face the ray, width measured across the ray.
        let d = normalize([0.0, 1.0, 1.0]).unwrap();
        let o = sub([0.2, 0.0, 0.0], scale(d, 3.0));
        let h = seg.intersect(to32(o), to32(d), 100.0).unwrap();
        assert!(close(h.t as f64, 3.0, 1e-5));
        assert!(dot(to64(h.n), d) > 0.999);
    }

    #[test]
    fn ribbon_orientation() {
        let w = 0.2f32;
        // Ribbon in the xz plane, seen edge-on along z: never hit.
        let edge = straight("ribbon", w, &[[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
        for &y in &[0.0f32, 0.01, -0.01, 0.05] {
            assert!(edge
                .intersect([0.2, y, -5.0], [0.0, 0.0, 1.0], 100.0)
                .is_none());
        }
        // ...but hit face-on along y.
        let h = edge
            .intersect([0.2, -5.0, 0.05], [0.0, 1.0, 0.0], 100.0)
            .unwrap();
        assert!(close(h.t as f64, 5.0, 1e-5));
        assert!(close(h.n[1].abs() as f64, 1.0, 1e-6));
        // Ribbon facing the ray.
        let face = straight("ribbon", w, &[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]);
        assert!(face
            .intersect([0.2, 0.099, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_some());
        assert!(face
            .intersect([0.2, 0.101, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_none());
        let h = face
            .intersect([0.2, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .unwrap();
        // Ribbon normals are not flipped towards the ray.
        assert!(close(h.n[2] as f64, 1.0, 1e-6));
        assert!(close(length(to64(h.dpdv)), w as f64, 1e-6));
        // Tilted by 60 degrees: the projected width halves.
        let (s, c) = (60f32.to_radians().sin(), 60f32.to_radians().cos());
        let tilt = straight("ribbon", w, &[[0.0, s, c], [0.0, s, c]]);
        assert!(tilt
            .intersect([0.2, 0.049, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_some());
        assert!(tilt
            .intersect([0.2, 0.051, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_none());
        // Twisting ribbon: face-on at the start, edge-on at the end.
        let twist = straight("ribbon", w, &[[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]);
        assert!(twist
            .intersect([-0.9, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_some());
        assert!(twist
            .intersect([0.99, 0.01, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_none());
        assert!(twist
            .intersect([-0.99, 0.01, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_some());
        let h = twist
            .intersect([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .unwrap();
        let half = 45f64.to_radians();
        assert!(close(h.n[1] as f64, half.sin(), 1e-4) && close(h.n[2] as f64, half.cos(), 1e-4));
    }

    #[test]
    fn cylinder_normals_bend_across() {
        let w = 0.2f32;
        let seg = straight("cylinder", w, &[]);
        let d = [0.0f64, 0.0, 1.0];
        let centre = seg.intersect([0.3, 0.0, -5.0], to32(d), 100.0).unwrap();
        assert!(close(centre.n[2] as f64, 1.0, 1e-5));
        let mut prev_v = -1.0;
        for i in 0..=20 {
            let y = -0.099 + 0.0099 * i as f32;
            let h = seg.intersect([0.3, y, -5.0], to32(d), 100.0).unwrap();
            let n = to64(h.n);
            assert!(close(length(n), 1.0, 1e-5));
            assert!(dot(n, to64(h.dpdu)).abs() < 1e-5);
            assert!(dot(n, to64(h.dpdv)).abs() < 1e-5);
            let c = normalize(cross(to64(h.dpdu), to64(h.dpdv))).unwrap();
            assert!(dot(c, n) > 0.99999);
            // Round profile (pbrt-v3's, seen from behind): n·d = cos(θ), θ = (v - 1/2) π.
            let theta = (h.v as f64 - 0.5) * PI;
            assert!(close(n[2], theta.cos(), 1e-4), "v {} n {:?}", h.v, n);
            assert!(dot(n, d) >= -1e-6);
            assert!(h.v as f64 != prev_v);
            prev_v = h.v as f64;
        }
        // Near the edges the normal is almost perpendicular to the ray.
        let e = seg.intersect([0.3, 0.0999, -5.0], to32(d), 100.0).unwrap();
        assert!(e.n[2].abs() < 0.05);
    }

    fn bspline3(p: &[[f32; 3]], seg: usize, t: f64) -> V3 {
        let b = [
            (1.0 - t).powi(3) / 6.0,
            (3.0 * t.powi(3) - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t.powi(3) + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
            t.powi(3) / 6.0,
        ];
        let mut r = [0.0; 3];
        for (i, bi) in b.iter().enumerate() {
            r = add(r, scale(to64(p[seg + i]), *bi));
        }
        r
    }

    fn bspline2(p: &[[f32; 3]], seg: usize, t: f64) -> V3 {
        let b = [
            (1.0 - t).powi(2) / 2.0,
            (-2.0 * t * t + 2.0 * t + 1.0) / 2.0,
            t * t / 2.0,
        ];
        let mut r = [0.0; 3];
        for (i, bi) in b.iter().enumerate() {
            r = add(r, scale(to64(p[seg + i]), *bi));
        }
        r
    }

    #[test]
    fn bspline_to_bezier_reproduces_the_curve() {
        let mut rng = Rng(7);
        let pts: Vec<[f32; 3]> = (0..7).map(|_| rng.point(2.0)).collect();
        let segs = curve_segments(&pts, "bspline", 3, "flat", [0.1, 0.1], &[]).unwrap();
        assert_eq!(segs.len(), 4);
        for (s, seg) in segs.iter().enumerate() {
            for i in 0..=10 {
                let t = i as f64 / 10.0;
                let e = to64(seg.eval(t as f32));
                assert!(length(sub(e, bspline3(&pts, s, t))) < 1e-5);
            }
            assert!(close(seg.u_range[0] as f64, s as f64 / 4.0, 1e-7));
            assert!(close(seg.u_range[1] as f64, (s + 1) as f64 / 4.0, 1e-7));
        }
        // C0 between consecutive segments.
        for w in segs.windows(2) {
            assert!(length(sub(to64(w[0].cp[3]), to64(w[1].cp[0]))) < 1e-6);
        }
        // Quadratic B-spline.
        let segs = curve_segments(&pts, "bspline", 2, "flat", [0.1, 0.1], &[]).unwrap();
        assert_eq!(segs.len(), 5);
        for (s, seg) in segs.iter().enumerate() {
            for i in 0..=10 {
                let t = i as f64 / 10.0;
                assert!(length(sub(to64(seg.eval(t as f32)), bspline2(&pts, s, t))) < 1e-5);
            }
        }
        // Quadratic Bézier elevated to cubic.
        let q = &pts[..5];
        let segs = curve_segments(q, "bezier", 2, "flat", [0.1, 0.1], &[]).unwrap();
        assert_eq!(segs.len(), 2);
        for (s, seg) in segs.iter().enumerate() {
            for i in 0..=10 {
                let t = i as f64 / 10.0;
                let (a, b, c) = (to64(q[2 * s]), to64(q[2 * s + 1]), to64(q[2 * s + 2]));
                let expect = add(
                    add(scale(a, (1.0 - t).powi(2)), scale(b, 2.0 * t * (1.0 - t))),
                    scale(c, t * t),
                );
                assert!(length(sub(to64(seg.eval(t as f32)), expect)) < 1e-5);
            }
        }
    }

    #[test]
    fn segment_layout_and_widths() {
        let mut rng = Rng(3);
        let pts: Vec<[f32; 3]> = (0..7).map(|_| rng.point(1.0)).collect();
        let segs = curve_segments(&pts, "bezier", 3, "flat", [1.0, 3.0], &[]).unwrap();
        assert_eq!(segs.len(), 2);
        assert_eq!(segs[0].cp, [pts[0], pts[1], pts[2], pts[3]]);
        assert_eq!(segs[1].cp, [pts[3], pts[4], pts[5], pts[6]]);
        assert_eq!(segs[0].widths, [1.0, 2.0]);
        assert_eq!(segs[1].widths, [2.0, 3.0]);
        assert_eq!(segs[1].u_range, [0.5, 1.0]);
        assert_eq!(segs[0].split_depth, DEFAULT_SPLIT_DEPTH);
        // Ribbon normals: shared (n + 1) and per-segment pairs (2 n).
        let n3 = [[0.0, 0.0, 2.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]];
        let segs = curve_segments(&pts, "bezier", 3, "ribbon", [1.0, 1.0], &n3).unwrap();
        assert_eq!(segs[0].normals, Some([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]));
        assert_eq!(segs[1].normals, Some([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]));
        let n4 = [
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0],
        ];
        let segs = curve_segments(&pts, "bezier", 3, "ribbon", [1.0, 1.0], &n4).unwrap();
        assert_eq!(segs[1].normals, Some([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]));
        // Normals are ignored for non-ribbon curves.
        let segs = curve_segments(&pts, "bezier", 3, "cylinder", [1.0, 1.0], &n3).unwrap();
        assert_eq!(segs[0].normals, None);
        assert_eq!(segs[0].ty, CurveType::Cylinder);
    }

    #[test]
    fn errors() {
        let p4 = [
            [0.0f32; 3],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        let w = [1.0, 1.0];
        assert!(curve_segments(&p4[..3], "bezier", 3, "flat", w, &[]).is_err());
        let p5 = [p4[0], p4[1], p4[2], p4[3], p4[0]];
        assert!(curve_segments(&p5, "bezier", 3, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4[..2], "bezier", 2, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4, "bezier", 2, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4[..3], "bspline", 3, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4[..2], "bspline", 2, "flat", w, &[]).is_err());
        assert!(curve_segments(&[], "bezier", 3, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4, "bezier", 4, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4, "bezier", 1, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4, "catmull-rom", 3, "flat", w, &[]).is_err());
        assert!(curve_segments(&p4, "bezier", 3, "tube", w, &[]).is_err());
        assert!(curve_segments(&p4, "bezier", 3, "ribbon", w, &[]).is_err());
        let n1 = [[0.0f32, 0.0, 1.0]];
        assert!(curve_segments(&p4, "bezier", 3, "ribbon", w, &n1).is_err());
        let n0 = [[0.0f32, 0.0, 1.0], [0.0, 0.0, 0.0]];
        assert!(curve_segments(&p4, "bezier", 3, "ribbon", w, &n0).is_err());
        let nn = [[0.0f32, 0.0, 1.0], [f32::NAN, 0.0, 1.0]];
        assert!(curve_segments(&p4, "bezier", 3, "ribbon", w, &nn).is_err());
        assert!(curve_segments(&p4, "bezier", 3, "flat", [-1.0, 1.0], &[]).is_err());
        assert!(curve_segments(&p4, "bezier", 3, "flat", [1.0, f32::INFINITY], &[]).is_err());
        let bad = [p4[0], p4[1], [f32::NAN, 0.0, 0.0], p4[3]];
        assert!(curve_segments(&bad, "bezier", 3, "flat", w, &[]).is_err());
        // Messages are informative.
        let e = curve_segments(&p5, "bezier", 3, "flat", w, &[]).unwrap_err();
        assert!(e.contains('5') && e.contains("4 + 3 n"), "{e}");
    }

    #[test]
    fn degenerate_rays_and_curves_do_not_panic() {
        let seg = straight("flat", 0.2, &[]);
        let o = [0.0, 0.0, -5.0];
        assert!(seg.intersect(o, [0.0, 0.0, 0.0], 100.0).is_none());
        assert!(seg.intersect(o, [f32::NAN, 0.0, 1.0], 100.0).is_none());
        assert!(seg
            .intersect([f32::NAN, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .is_none());
        assert!(seg.intersect(o, [0.0, 0.0, 1.0], 0.0).is_none());
        assert!(seg.intersect(o, [0.0, 0.0, 1.0], -1.0).is_none());
        assert!(seg.intersect(o, [0.0, 0.0, 1.0], f32::NAN).is_none());
        assert!(seg.intersect(o, [0.0, 0.0, f32::MAX], f32::MAX).is_some());
        // Ray along the curve itself.
        let _ = seg.intersect([-5.0, 0.0, 0.0], [1.0, 0.0, 0.0], 100.0);
        let mut zero = seg.clone();
        zero.widths = [0.0, 0.0];
        assert!(zero.intersect(o, [0.0, 0.0, 1.0], 100.0).is_none());
        let mut point = seg.clone();
        point.cp = [[0.5, 0.0, 0.0]; 4];
        assert!(point.intersect(o, [0.0, 0.0, 1.0], 100.0).is_none());
        let mut nan = seg.clone();
        nan.widths = [f32::NAN, 1.0];
        let _ = nan.intersect(o, [0.0, 0.0, 1.0], 100.0);
        nan.cp[1] = [f32::INFINITY, 0.0, 0.0];
        assert!(nan.intersect(o, [0.0, 0.0, 1.0], 100.0).is_none());
        let _ = nan.bounds();
        let _ = nan.area();
        let mut ribbon = straight("ribbon", 0.2, &[[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]);
        let _ = ribbon.intersect(o, [0.0, 0.0, 1.0], 100.0);
        ribbon.normals = None;
        assert!(ribbon.intersect(o, [0.0, 0.0, 1.0], 100.0).is_none());
        // Huge split depth is clamped.
        let mut deep = seg.clone();
        deep.split_depth = u32::MAX;
        assert!(deep.intersect(o, [0.0, 0.0, 1.0], 100.0).is_some());
        // Degenerate u range.
        let mut du = seg.clone();
        du.u_range = [0.5, 0.5];
        let h = du.intersect(o, [0.0, 0.0, 1.0], 100.0).unwrap();
        assert!(h.dpdu.iter().all(|c| c.is_finite()));
    }

    #[test]
    fn random_curved_segments() {
        let mut rng = Rng(11);
        let mut hits = 0;
        let (mut offset_tries, mut offset_misses) = (0, 0);
        for _ in 0..1000 {
            let pts: Vec<[f32; 3]> = (0..4).map(|_| rng.point(1.0)).collect();
            let w0 = rng.range(0.01, 0.1) as f32;
            let w1 = rng.range(0.01, 0.1) as f32;
            let ty = ["flat", "cylinder"][(rng.next() * 2.0) as usize];
            let seg = curve_segments(&pts, "bezier", 3, ty, [w0, w1], &[])
                .unwrap()
                .pop()
                .unwrap();
            let (lo, hi) = seg.bounds();
            for _ in 0..20 {
                let s = rng.range(0.02, 0.98);
                let c = to64(seg.eval(s as f32));
                // Bounds contain the swept width.
                let wmax = lerp(s, w0 as f64, w1 as f64);
                let q = add(c, scale(rng.unit(), 0.5 * wmax));
                for k in 0..3 {
                    assert!(q[k] >= lo[k] as f64 - 1e-6 && q[k] <= hi[k] as f64 + 1e-6);
                }
                // A ray through the centre line hits the curve no later than there.
                let tan = normalize(bezier_derivative(&seg.cp64(), s)).unwrap();
                let d = rng.unit();
                if dot(d, tan).abs() > 0.95 {
                    continue;
                }
                let o = sub(c, scale(d, 3.0));
                let h = seg
                    .intersect(to32(o), to32(d), f32::INFINITY)
                    .unwrap_or_else(|| {
                        panic!(
                            "ray through the centre line must hit: {seg:?} s={s} d={d:?} o={o:?}"
                        )
                    });
                hits += 1;
                assert!(
                    h.t as f64 <= 3.0 + wmax,
                    "t = {} {seg:?} s={s} d={d:?} o={o:?}",
                    h.t
                );
                assert!((0.0..=1.0).contains(&h.v));
                assert!(h.u >= 0.0 && h.u <= 1.0);
                let n = to64(h.n);
                assert!(close(length(n), 1.0, 1e-5));
                assert!(dot(n, to64(h.dpdu)).abs() < 1e-4 * length(to64(h.dpdu)));
                if ty == "flat" {
                    assert!(dot(n, d) >= -1e-6);
                }
                // u is consistent with the hit point.
                let cu = to64(seg.eval(h.u));
                let wu = lerp(h.u as f64, w0 as f64, w1 as f64);
                assert!(length(sub(cu, to64(h.p))) <= 0.5 * wu + 1e-5);
                // Offset sideways by 0.45 w: still a hit (flat and cylinder curves face the
                // ray, so the offset is measured across the ray).
                let side = normalize(cross(d, tan)).unwrap();
                let o2 = add(o, scale(side, 0.45 * wmax));
                // (Near the ends of strongly curved projections the offset point can fall
                // beyond the end cap, so this is checked statistically.)
                if dot(d, tan).abs() <= 0.8 {
                    offset_tries += 1;
                    if seg.intersect(to32(o2), to32(d), f32::INFINITY).is_none() {
                        offset_misses += 1;
                    }
                }
                // Shadow-ray style query just short of the hit misses.
                let short = seg.intersect(to32(o), to32(d), h.t * 0.999);
                assert!(short.is_none());
            }
        }
        assert!(hits > 15000, "{hits}");
        assert!(
            offset_misses * 200 <= offset_tries,
            "{offset_misses} of {offset_tries} offset rays missed"
        );
    }

    #[test]
    fn random_ribbons() {
        let mut rng = Rng(17);
        let (mut tries, mut misses) = (0, 0);
        for _ in 0..300 {
            let pts: Vec<[f32; 3]> = (0..4).map(|_| rng.point(1.0)).collect();
            let normals = [to32(rng.unit()), to32(rng.unit())];
            let w = rng.range(0.01, 0.1) as f32;
            let seg = curve_segments(&pts, "bezier", 3, "ribbon", [w, w], &normals)
                .unwrap()
                .pop()
                .unwrap();
            let rib = Ribbon::new(to64(normals[0]), to64(normals[1]));
            for _ in 0..10 {
                let s = rng.range(0.02, 0.98);
                let c = to64(seg.eval(s as f32));
                let tan = normalize(bezier_derivative(&seg.cp64(), s)).unwrap();
                let d = rng.unit();
                let nd = dot(rib.at(s), d).abs();
                if dot(d, tan).abs() > 0.8 {
                    continue;
                }
                let o = sub(c, scale(d, 3.0));
                let h = seg.intersect(to32(o), to32(d), f32::INFINITY);
                if nd > 0.3 {
                    tries += 1;
                    match h {
                        None => misses += 1,
                        Some(h) => {
                            // The normal follows the interpolated ribbon normal.
                            let nh = rib.at(h.u as f64);
                            let t = normalize(to64(h.dpdu)).unwrap();
                            let perp = normalize(sub(nh, scale(t, dot(nh, t)))).unwrap();
                            assert!(dot(to64(h.n), perp) > 0.999);
                            // As long as the hit test's width: w |n · d| (pbrt-v3).
                            let want = w as f64 * dot(nh, d).abs();
                            assert!(close(length(to64(h.dpdv)), want, 1e-4));
                        }
                    }
                }
            }
        }
        assert!(tries > 1000 && misses * 100 <= tries, "{misses} of {tries}");
    }

    #[test]
    fn nearest_of_two_overlapping_parts() {
        // x(s) goes -1 → ~0.5 → -1 while z runs 0 → 3: a ray along +z at x = 0 crosses the
        // projection twice.
        let pts = [
            [-1.0f32, 0.0, 0.0],
            [2.0, 0.0, 1.0],
            [2.0, 0.0, 2.0],
            [-1.0, 0.0, 3.0],
        ];
        let seg = curve_segments(&pts, "bezier", 3, "flat", [0.05, 0.05], &[])
            .unwrap()
            .pop()
            .unwrap();
        let x = |s: f64| {
            -(1.0 - s).powi(3) + 6.0 * s * (1.0 - s).powi(2) + 6.0 * s * s * (1.0 - s) - s.powi(3)
        };
        let root = |mut a: f64, mut b: f64| {
            for _ in 0..100 {
                let m = 0.5 * (a + b);
                if (x(a) < 0.0) == (x(m) < 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        let s1 = root(0.0, 0.5);
        let s2 = root(0.5, 1.0);
        let z1 = to64(seg.eval(s1 as f32))[2];
        let z2 = to64(seg.eval(s2 as f32))[2];
        assert!(z2 > z1 + 1.0);
        let h = seg
            .intersect([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], 100.0)
            .unwrap();
        assert!(
            close(h.t as f64, 5.0 + z1, 0.01),
            "t {} expected {}",
            h.t,
            5.0 + z1
        );
        assert!(close(h.u as f64, s1, 1e-3));
        // From the other side the other crossing is the nearest.
        let h = seg
            .intersect([0.0, 0.0, 8.0], [0.0, 0.0, -1.0], 100.0)
            .unwrap();
        assert!(close(h.t as f64, 8.0 - z2, 0.01));
        // Limiting t_max to between the two crossings still finds the first one only.
        let h = seg.intersect([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], (5.0 + z1 + 0.1) as f32);
        assert!(h.is_some());
        assert!(seg
            .intersect([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], (5.0 + z1 - 0.1) as f32)
            .is_none());
    }

    #[test]
    fn area_and_bounds() {
        let seg = straight("flat", 0.2, &[]);
        assert!(close(seg.area() as f64, 0.4, 1e-6));
        let (lo, hi) = seg.bounds();
        assert_eq!(lo, [-1.1, -0.1, -0.1]);
        assert_eq!(hi, [1.1, 0.1, 0.1]);
        let mut tapered = seg.clone();
        tapered.widths = [0.1, 0.3];
        assert!(close(tapered.area() as f64, 0.4, 1e-6));
        // Refinement depth grows with curvature and shrinks with width.
        let bent = [
            [0.0, 0.0, 0.0],
            [1.0, 2.0, 0.0],
            [2.0, -2.0, 0.0],
            [3.0, 0.0, 0.0],
        ];
        assert!(refine_depth(&bent, 0.05 * 0.01) > refine_depth(&bent, 0.05 * 1.0));
        assert_eq!(refine_depth(&seg.cp64(), 0.01), 0);
        assert!(refine_depth(&bent, 0.0) <= MAX_REFINE_DEPTH);
    }
}
