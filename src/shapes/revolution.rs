//! pbrt-v3's surfaces of revolution (quadrics) `Shape "cone"`, `"paraboloid"` and
//! `"hyperboloid"`, in object space.
//!
//! Each shape offers ray intersection ([`Cone::intersect`], ...), the local differential
//! geometry of pbrt's parameterisation (`uv`, ∂p/∂u, ∂p/∂v and ∂n/∂u, ∂n/∂v from the
//! Weingarten equations), the exact area, bounds, and uniform-area sampling for area lights
//! (which pbrt-v3 does not implement for these shapes).
//!
//! Precision: rays, hit points and all internal arithmetic use `f64` (`[f64; 3]`);
//! the shape parameters and the differential-geometry outputs are `f32` like the rest of the
//! renderer. Hit points are refined onto the implicit surface with a Newton step along its
//! gradient. Nothing here allocates.
//!
//! Parameterisations (`u = φ/φmax`, `v ∈ [0, 1]`):
//! * cone: `p = (r (1-v) cos φ, r (1-v) sin φ, v h)`;
//! * paraboloid: `z = zmin + v (zmax - zmin)`, `ρ = r √(z / zmax)`, `p = (ρ cos φ, ρ sin φ, z)`;
//! * hyperboloid: the segment `p1 + v (p2 - p1)` rotated by `φ` about the z axis.
//!
//! Differences from pbrt-v3:
//! * the hyperboloid is pbrt-v3's surface `a (x² + y²) − c z² = 1`, fitted through p2 and a
//!   point further along the line as pbrt-v3 does (the scenes were made with it, although it
//!   is the surface swept by the segment only when the segment's closest approach to the axis
//!   is at `z = 0`), except where pbrt-v3's fitting loop never ends (cones such as the default
//!   `p1 = (0,0,0), p2 = (1,1,1)`) or degenerates (horizontal segments): there the exact
//!   surface swept by the segment, `x² + y² = k2 z² + k1 z + k0`, is used
//!   ([`Hyperboloid::implicit_coefficients`]), and horizontal segments give flat annuli;
//! * the hyperboloid's area is the surface's true area (in closed form for the swept
//!   surface, by quadrature for pbrt-v3's fit; pbrt-v3's formula is wrong in general);
//! * rays parallel to the paraboloid's axis (a linear equation) and points at the cone apex
//!   or paraboloid apex give finite results (pbrt-v3 divides by zero);
//! * `sample_area` exists (pbrt-v3 has none): `u[0]` gives `φ` uniformly, and `v` solves
//!   `A(v) / A(1) = u[1]`, where `A(v)` is the area between 0 and `v`, in closed form for all
//!   three shapes, inverted by Newton's method safeguarded by bisection. The pdf is exactly
//!   `1 / area`.

// Negated comparisons such as `!(x > 0.0)` are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::geometry::dvec::{
    add, cross, dot, finite3, length, normalize, scale, sub, to32, to64, V3,
};
use std::f64::consts::{PI, TAU};

/// A ray–quadric intersection in object space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadricHit {
    /// Ray parameter of the hit.
    pub t: f64,
    /// Hit point, refined onto the surface.
    pub p: [f64; 3],
    /// Azimuth of the hit in `[0, φmax]` (relative to the generating segment for hyperboloids).
    pub phi: f64,
}

/// The local geometry returned by the `geometry` methods: `(uv, dpdu, dpdv, dndu, dndv)`.
pub type Geometry = ([f32; 2], [f32; 3], [f32; 3], [f32; 3], [f32; 3]);

/// pbrt-v3 `Shape "cone"`: apex at `(0, 0, height)`, base circle of `radius` at `z = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// Height (`float height`, default 1).
    pub height: f32,
    /// Base radius (`float radius`, default 1).
    pub radius: f32,
    /// Maximum azimuth in radians (`float phimax`, given in degrees, default 360).
    pub phi_max: f32,
}

/// pbrt-v3 `Shape "paraboloid"`: `z = zmax (x² + y²) / r²`, clipped to `[zmin, zmax]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Paraboloid {
    /// Radius at `z_max` (`float radius`, default 1).
    pub radius: f32,
    /// Lower clipping height (`float zmin`, default 0; negative values act as 0).
    pub z_min: f32,
    /// Upper clipping height and the height at which the radius is reached (`float zmax`,
    /// default 1).
    pub z_max: f32,
    /// Maximum azimuth in radians (`float phimax`, given in degrees, default 360).
    pub phi_max: f32,
}

/// pbrt-v3 `Shape "hyperboloid"`: the surface swept by the segment `p1`–`p2` rotating about
/// the z axis by up to `phi_max` (a hyperboloid of one sheet, or a cone, cylinder or flat
/// annulus in special cases).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hyperboloid {
    /// First end point of the generating segment (`point p1`, default (0,0,0)).
    pub p1: [f32; 3],
    /// Second end point of the generating segment (`point p2`, default (1,1,1)).
    pub p2: [f32; 3],
    /// Maximum azimuth in radians (`float phimax`, given in degrees, default 360).
    pub phi_max: f32,
    /// Largest distance from the axis (derived, as pbrt computes it).
    pub r_max: f32,
    /// Lowest z (derived).
    pub z_min: f32,
    /// Highest z (derived).
    pub z_max: f32,
    /// pbrt-v3's surface `x² + y² = k2 z² + k0`, as `(k2, k0)`, when its construction from
    /// p1 and p2 succeeds and differs from the surface swept by the segment.
    fit: Option<(f64, f64)>,
}

/// pbrt-v3's fit of `a (x² + y²) − c z² = 1` to the segment, as `(k2, k0)` of
/// `x² + y² = k2 z² + k0`: through p2 and a point found by stepping from p1 along the line,
/// `pp = p1 + 2k (p2 − p1)`, until `a` is finite (in single precision, as pbrt-v3 computes
/// it). None where pbrt-v3 would never finish, or finds a = 0.
fn pbrt_hyperboloid_fit(p1: [f32; 3], p2: [f32; 3]) -> Option<(f64, f64)> {
    let (mut a, mut b) = (p1, p2);
    if b[2] == 0.0 {
        std::mem::swap(&mut a, &mut b);
    }
    let mut pp = a;
    for _ in 0..64 {
        for k in 0..3 {
            pp[k] += 2.0 * (b[k] - a[k]);
        }
        let xy1 = pp[0] * pp[0] + pp[1] * pp[1];
        let xy2 = b[0] * b[0] + b[1] * b[1];
        let z2 = b[2] * b[2];
        let ah =
            (1.0 / xy1 - (pp[2] * pp[2]) / (xy1 * z2)) / (1.0 - (xy2 * pp[2] * pp[2]) / (xy1 * z2));
        let ch = (ah * xy2 - 1.0) / z2;
        if ah.is_finite() && ch.is_finite() {
            return (ah != 0.0).then(|| ((ch / ah) as f64, (1.0 / ah) as f64));
        }
    }
    None
}

fn radians_clamped(deg: f32) -> f32 {
    (clamp(deg as f64, 0.0, 360.0) * PI / 180.0) as f32
}

fn eff_phi_max(phi_max: f32) -> f64 {
    clamp(phi_max as f64, 0.0, TAU)
}

// =============================================================================================
// Cone

impl Cone {
    /// A cone from pbrt parameters (`phimax` in degrees, clamped to [0, 360]).
    pub fn new(height: f32, radius: f32, phimax_deg: f32) -> Cone {
        Cone {
            height,
            radius,
            phi_max: radians_clamped(phimax_deg),
        }
    }

    fn params(&self) -> Option<(f64, f64, f64)> {
        let (h, r, pm) = (
            self.height as f64,
            self.radius as f64,
            eff_phi_max(self.phi_max),
        );
        (h > 0.0 && r > 0.0 && pm > 0.0 && h.is_finite() && r.is_finite()).then_some((h, r, pm))
    }

    /// Nearest intersection with `0 < t < t_max` (both roots of the quadratic are tried against
    /// the `z ∈ [0, h]` and `φ ≤ φmax` clipping).
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<QuadricHit> {
        let (h, r, pm) = self.params()?;
        let k = (r / h) * (r / h);
        let f = |p: V3| p[0] * p[0] + p[1] * p[1] - k * (p[2] - h) * (p[2] - h);
        let grad = |p: V3| [2.0 * p[0], 2.0 * p[1], -2.0 * k * (p[2] - h)];
        let ozh = o[2] - h;
        let a = d[0] * d[0] + d[1] * d[1] - k * d[2] * d[2];
        let b = 2.0 * (d[0] * o[0] + d[1] * o[1] - k * d[2] * ozh);
        let c = o[0] * o[0] + o[1] * o[1] - k * ozh * ozh;
        let roots = solve_quadratic(a, b, c)?;
        for t in roots {
            if !(t > 0.0 && t < t_max) {
                continue;
            }
            let p = add(o, scale(d, t));
            if !(p[2] >= 0.0 && p[2] <= h) {
                continue;
            }
            let phi = phi_of(p[0], p[1]);
            if !(phi <= pm) {
                continue;
            }
            let p = refine(p, f, grad);
            return Some(QuadricHit {
                t,
                p,
                phi: clamp(phi_of(p[0], p[1]), 0.0, pm),
            });
        }
        None
    }

    /// `(uv, dpdu, dpdv, dndu, dndv)` at the surface point `p` with azimuth `phi`.
    pub fn geometry(&self, p: [f64; 3], phi: f64) -> Geometry {
        self.derivs(p, phi).map(finish_geometry).unwrap_or_default()
    }

    fn derivs(&self, p: V3, phi: f64) -> Option<Derivs> {
        let (h, r, pm) = self.params()?;
        let (s, c) = phi.sin_cos();
        Some(Derivs {
            u: clamp01(phi / pm),
            v: clamp01(p[2] / h),
            dpdu: [-pm * p[1], pm * p[0], 0.0],
            dpdv: [-r * c, -r * s, h],
            d2uu: [-pm * pm * p[0], -pm * pm * p[1], 0.0],
            d2uv: [pm * r * s, -pm * r * c, 0.0],
            d2vv: [0.0; 3],
        })
    }

    /// Surface area `φmax r √(r² + h²) / 2`.
    pub fn area(&self) -> f32 {
        self.area64() as f32
    }

    fn area64(&self) -> f64 {
        match self.params() {
            Some((h, r, pm)) => pm * r * (r * r + h * h).sqrt() / 2.0,
            None => 0.0,
        }
    }

    /// Object-space bounds (pbrt's: the full cone's box, regardless of φmax).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let r = self.radius.abs();
        ([-r, -r, self.height.min(0.0)], [r, r, self.height.max(0.0)])
    }

    fn point(&self, u: f64, v: f64) -> Option<(V3, f64)> {
        let (h, r, pm) = self.params()?;
        let phi = u * pm;
        let rho = r * (1.0 - v);
        Some(([rho * phi.cos(), rho * phi.sin(), v * h], phi))
    }

    /// Uniform-area sample: `(point, unit normal along dpdu × dpdv, pdf per unit area)`.
    /// `u[0]` picks the azimuth, `u[1]` inverts the area CDF along `v`.
    pub fn sample_area(&self, u: [f32; 2]) -> Option<([f32; 3], [f32; 3], f32)> {
        self.params()?;
        // Area density along v is proportional to (1 - v): CDF 2v - v².
        let v = invert_cdf(clamp01(u[1] as f64), |v| v * (2.0 - v), |v| 2.0 * (1.0 - v));
        let (p, phi) = self.point(clamp01(u[0] as f64), v)?;
        sample_result(p, self.derivs(p, phi), self.area64())
    }
}

// =============================================================================================
// Paraboloid

impl Paraboloid {
    /// A paraboloid from pbrt parameters (`zmin`/`zmax` may be given in either order and the
    /// lower one is clamped to 0; `phimax` in degrees, clamped to [0, 360]).
    pub fn new(radius: f32, z_min: f32, z_max: f32, phimax_deg: f32) -> Paraboloid {
        Paraboloid {
            radius,
            z_min: z_min.min(z_max).max(0.0),
            z_max: z_min.max(z_max),
            phi_max: radians_clamped(phimax_deg),
        }
    }

    /// (radius, zmin, zmax, φmax) when the shape is non-degenerate.
    fn params(&self) -> Option<(f64, f64, f64, f64)> {
        let r = self.radius as f64;
        let z0 = (self.z_min as f64).max(0.0);
        let z1 = self.z_max as f64;
        let pm = eff_phi_max(self.phi_max);
        (r > 0.0 && r.is_finite() && z1 > z0 && z1.is_finite() && pm > 0.0)
            .then_some((r, z0, z1, pm))
    }

    /// Nearest intersection with `0 < t < t_max` inside `z ∈ [zmin, zmax]`, `φ ≤ φmax`.
    /// Rays parallel to the axis (a linear equation) are handled.
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<QuadricHit> {
        let (r, z0, z1, pm) = self.params()?;
        let k = z1 / (r * r);
        let f = |p: V3| k * (p[0] * p[0] + p[1] * p[1]) - p[2];
        let grad = |p: V3| [2.0 * k * p[0], 2.0 * k * p[1], -1.0];
        let a = k * (d[0] * d[0] + d[1] * d[1]);
        let b = 2.0 * k * (d[0] * o[0] + d[1] * o[1]) - d[2];
        let c = k * (o[0] * o[0] + o[1] * o[1]) - o[2];
        let roots = solve_quadratic(a, b, c)?;
        for t in roots {
            if !(t > 0.0 && t < t_max) {
                continue;
            }
            let p = add(o, scale(d, t));
            if !(p[2] >= z0 && p[2] <= z1) {
                continue;
            }
            let phi = phi_of(p[0], p[1]);
            if !(phi <= pm) {
                continue;
            }
            let p = refine(p, f, grad);
            return Some(QuadricHit {
                t,
                p,
                phi: clamp(phi_of(p[0], p[1]), 0.0, pm),
            });
        }
        None
    }

    /// `(uv, dpdu, dpdv, dndu, dndv)` at the surface point `p` with azimuth `phi`. At the apex
    /// (`z = 0`) ∂p/∂v is unbounded; z is clamped to a tiny positive value there.
    pub fn geometry(&self, p: [f64; 3], phi: f64) -> Geometry {
        self.derivs(p, phi).map(finish_geometry).unwrap_or_default()
    }

    fn derivs(&self, p: V3, phi: f64) -> Option<Derivs> {
        let (r, z0, z1, pm) = self.params()?;
        let dz = z1 - z0;
        let z = p[2].max(z1 * 1e-12);
        let (s, c) = phi.sin_cos();
        // x / (2z) and y / (2z) written without the 0/0 at the apex.
        let g = r / (2.0 * (z * z1).sqrt());
        let g2 = g / (2.0 * z);
        Some(Derivs {
            u: clamp01(phi / pm),
            v: clamp01((p[2] - z0) / dz),
            dpdu: [-pm * p[1], pm * p[0], 0.0],
            dpdv: [dz * g * c, dz * g * s, dz],
            d2uu: [-pm * pm * p[0], -pm * pm * p[1], 0.0],
            d2uv: [-dz * pm * g * s, dz * pm * g * c, 0.0],
            d2vv: [-dz * dz * g2 * c, -dz * dz * g2 * s, 0.0],
        })
    }

    /// Normalised area CDF along v.
    fn cdf(&self) -> Option<ParaboloidCdf> {
        let (r, z0, z1, _) = self.params()?;
        let c = ParaboloidCdf {
            k: 4.0 * z1 / (r * r),
            z0,
            dz: z1 - z0,
            p0: 0.0,
            total: 1.0,
        };
        let p0 = c.big(0.0);
        let total = c.big(1.0) - p0;
        (total > 0.0 && total.is_finite()).then_some(ParaboloidCdf { p0, total, ..c })
    }

    /// Exact surface area `φmax r⁴ / (12 zmax²) · ((k zmax + 1)^{3/2} − (k zmin + 1)^{3/2})`,
    /// `k = 4 zmax / r²`.
    pub fn area(&self) -> f32 {
        self.area64() as f32
    }

    fn area64(&self) -> f64 {
        match (self.params(), self.cdf()) {
            (Some((r, _, z1, pm)), Some(c)) => pm * r.powi(4) / (12.0 * z1 * z1) * c.total,
            _ => 0.0,
        }
    }

    /// Object-space bounds (pbrt's).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let r = self.radius.abs();
        ([-r, -r, self.z_min], [r, r, self.z_max])
    }

    fn point(&self, u: f64, v: f64) -> Option<(V3, f64)> {
        let (r, z0, z1, pm) = self.params()?;
        let phi = u * pm;
        let z = z0 + v * (z1 - z0);
        let rho = r * (z / z1).max(0.0).sqrt();
        Some(([rho * phi.cos(), rho * phi.sin(), z], phi))
    }

    /// Uniform-area sample: `(point, unit normal along dpdu × dpdv, pdf per unit area)`.
    /// `u[0]` picks the azimuth, `u[1]` inverts the area CDF along `v`.
    pub fn sample_area(&self, u: [f32; 2]) -> Option<([f32; 3], [f32; 3], f32)> {
        let c = self.cdf()?;
        let v = invert_cdf(clamp01(u[1] as f64), |v| c.cdf(v), |v| c.pdf(v));
        let (p, phi) = self.point(clamp01(u[0] as f64), v)?;
        sample_result(p, self.derivs(p, phi), self.area64())
    }
}

/// The paraboloid's area along v: `∝ (k z(v) + 1)^{3/2}`, `z(v) = zmin + v (zmax − zmin)`.
struct ParaboloidCdf {
    k: f64,
    z0: f64,
    dz: f64,
    p0: f64,
    total: f64,
}

impl ParaboloidCdf {
    fn big(&self, v: f64) -> f64 {
        let x = self.k * (self.z0 + v * self.dz) + 1.0;
        x * x.sqrt()
    }
    fn cdf(&self, v: f64) -> f64 {
        (self.big(v) - self.p0) / self.total
    }
    fn pdf(&self, v: f64) -> f64 {
        1.5 * self.k * self.dz * (self.k * (self.z0 + v * self.dz) + 1.0).sqrt() / self.total
    }
}

// =============================================================================================
// Hyperboloid

/// Derived quantities of the generating segment, in f64.
struct Seg {
    q1: [f64; 2],
    z1: f64,
    /// p2 - p1.
    dl: V3,
    pm: f64,
    /// Segment (almost) horizontal: the surface is a flat annulus in the plane `z = z1`.
    flat: bool,
}

impl Hyperboloid {
    /// A hyperboloid from pbrt parameters (`phimax` in degrees, clamped to [0, 360]); derives
    /// `r_max`, `z_min`, `z_max` as pbrt does.
    pub fn new(p1: [f32; 3], p2: [f32; 3], phimax_deg: f32) -> Hyperboloid {
        let r1 = (p1[0] as f64).hypot(p1[1] as f64);
        let r2 = (p2[0] as f64).hypot(p2[1] as f64);
        let mut h = Hyperboloid {
            p1,
            p2,
            phi_max: radians_clamped(phimax_deg),
            r_max: r1.max(r2) as f32,
            z_min: p1[2].min(p2[2]),
            z_max: p1[2].max(p2[2]),
            fit: None,
        };
        h.fit = h.make_fit();
        h
    }

    /// pbrt-v3's surface, when its construction succeeds, the segment is not horizontal and
    /// the result is not already the swept surface (a waist at z = 0).
    fn make_fit(&self) -> Option<(f64, f64)> {
        let s = self.seg()?;
        if s.flat {
            return None;
        }
        let (k2, k0) = pbrt_hyperboloid_fit(self.p1, self.p2)?;
        let [e2, e1, e0] = self.swept_coefficients()?;
        let tol = 1e-6 * (e2.abs() + e0.abs() + e1.abs());
        if (k2 - e2).abs() <= tol && e1.abs() <= tol && (k0 - e0).abs() <= tol {
            return None;
        }
        let fit = (k2, k0);
        let total = Self::fit_area_to(&s, fit, 1.0);
        (total > 0.0 && total.is_finite()).then_some(fit)
    }

    /// Area of pbrt-v3's surface per unit v (whole azimuth range): with `ρ² = k2 z² + k0`,
    /// `|∂p/∂φ × ∂p/∂v| = ρ √(ρ'² + Δz²) = |Δz| √(k2 (1 + k2) z² + k0)` where the surface
    /// exists (ρ² > 0).
    fn fit_density(s: &Seg, (k2, k0): (f64, f64), v: f64) -> f64 {
        let z = s.z1 + v * s.dl[2];
        if k2 * z * z + k0 <= 0.0 {
            return 0.0;
        }
        s.pm * s.dl[2].abs() * (k2 * (1.0 + k2) * z * z + k0).max(0.0).sqrt()
    }

    /// Area of pbrt-v3's surface between v = 0 and `v`: Gauss–Legendre (16 panels × 4 nodes)
    /// on each piece where the surface exists. The density is smooth there but jumps to zero
    /// where ρ² = k2 z² + k0 changes sign (a hyperboloid of two sheets), so the pieces end at
    /// those heights.
    fn fit_area_to(s: &Seg, fit: (f64, f64), v: f64) -> f64 {
        const X: [f64; 4] = [
            -0.861_136_311_594_053,
            -0.339_981_043_584_856,
            0.339_981_043_584_856,
            0.861_136_311_594_053,
        ];
        const W: [f64; 4] = [
            0.347_854_845_137_454,
            0.652_145_154_862_546,
            0.652_145_154_862_546,
            0.347_854_845_137_454,
        ];
        let (k2, k0) = fit;
        let mut cuts = [0.0, v, v, v];
        if k2 != 0.0 && -k0 / k2 > 0.0 {
            let zr = (-k0 / k2).sqrt();
            for (i, z) in [-zr, zr].into_iter().enumerate() {
                let vc = (z - s.z1) / s.dl[2];
                cuts[i + 1] = if vc > 0.0 && vc < v { vc } else { v };
            }
        }
        cuts[1..3].sort_by(f64::total_cmp);
        let mut sum = 0.0;
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let panels = 16;
            let h = (b - a) / panels as f64;
            for k in 0..panels {
                let mid = a + (k as f64 + 0.5) * h;
                for (x, wt) in X.iter().zip(W) {
                    sum += wt * Self::fit_density(s, fit, mid + 0.5 * h * x) * 0.5 * h;
                }
            }
        }
        sum
    }

    /// True when the surface is pbrt-v3's fit rather than the one swept by the segment.
    pub fn uses_pbrt_fit(&self) -> bool {
        self.fit.is_some()
    }

    fn seg(&self) -> Option<Seg> {
        let p1 = to64(self.p1);
        let p2 = to64(self.p2);
        if p1.iter().chain(p2.iter()).any(|c| !c.is_finite()) {
            return None;
        }
        let dl = sub(p2, p1);
        let len = length(dl);
        let pm = eff_phi_max(self.phi_max);
        if !(len > 0.0 && pm > 0.0) {
            return None;
        }
        if p1[0] == 0.0 && p1[1] == 0.0 && p2[0] == 0.0 && p2[1] == 0.0 {
            // The segment lies on the axis: no area.
            return None;
        }
        let flat = dl[2].abs() <= 1e-9 * len;
        if flat && dl[0] == 0.0 && dl[1] == 0.0 {
            return None;
        }
        Some(Seg {
            q1: [p1[0], p1[1]],
            z1: p1[2],
            dl,
            pm,
            flat,
        })
    }

    /// Coefficients `[k2, k1, k0]` of the implicit surface `x² + y² = k2 z² + k1 z + k0`
    /// that is intersected (`None` when the segment is horizontal or degenerate): pbrt-v3's
    /// fit `a (x² + y²) − c z² = 1` when it exists (k1 = 0), else the surface swept by the
    /// segment.
    ///
    /// pbrt-v3's fit passes through p2 and another point of the line, and is the swept
    /// surface only when the line's closest approach to the axis is at `z = 0`; scenes were
    /// made with it, so it is used. Its loop never ends for cones such as the default
    /// `p1 = (0,0,0)`, `p2 = (1,1,1)` (and it degenerates for horizontal segments): there the
    /// swept surface is used.
    pub fn implicit_coefficients(&self) -> Option<[f64; 3]> {
        match self.fit {
            Some((k2, k0)) => Some([k2, 0.0, k0]),
            None => self.swept_coefficients(),
        }
    }

    /// Coefficients of the exact surface swept by the segment.
    pub fn swept_coefficients(&self) -> Option<[f64; 3]> {
        let s = self.seg()?;
        if s.flat {
            return None;
        }
        let dz = s.dl[2];
        let dq2 = s.dl[0] * s.dl[0] + s.dl[1] * s.dl[1];
        let q1dq = s.q1[0] * s.dl[0] + s.q1[1] * s.dl[1];
        let q12 = s.q1[0] * s.q1[0] + s.q1[1] * s.q1[1];
        let k2 = dq2 / (dz * dz);
        let m = q1dq / dz;
        let k1 = 2.0 * (m - k2 * s.z1);
        let k0 = k2 * s.z1 * s.z1 - 2.0 * m * s.z1 + q12;
        Some([k2, k1, k0])
    }

    /// pbrt-v3's implicit coefficients `(a, c)` of `a (x² + y²) − c z² = 1`, when the swept
    /// surface can be written that way (waist at `z = 0`, not a cone).
    pub fn pbrt_implicit_ac(&self) -> Option<(f64, f64)> {
        let [k2, k1, k0] = self.implicit_coefficients()?;
        let scale_ref = k2.abs() + k0.abs();
        (k1.abs() <= 1e-9 * scale_ref && k0 > 0.0).then(|| (1.0 / k0, k2 / k0))
    }

    /// Azimuth from the generating point `q` (xy) to `p` (xy), in `[0, 2π)`.
    fn phi_rel(q: [f64; 2], p: V3) -> f64 {
        if q[0] == 0.0 && q[1] == 0.0 {
            return 0.0;
        }
        let a = (q[0] * p[1] - p[0] * q[1]).atan2(p[0] * q[0] + p[1] * q[1]);
        if a < 0.0 {
            a + TAU
        } else {
            a
        }
    }

    fn q_at(s: &Seg, v: f64) -> [f64; 2] {
        [s.q1[0] + v * s.dl[0], s.q1[1] + v * s.dl[1]]
    }

    /// Candidate `v` values of a point of a flat (horizontal-segment) hyperboloid: solutions of
    /// `|q(v)|² = x² + y²` in [0, 1].
    fn flat_vs(s: &Seg, p: V3) -> [Option<f64>; 2] {
        let a = s.dl[0] * s.dl[0] + s.dl[1] * s.dl[1];
        let b = 2.0 * (s.q1[0] * s.dl[0] + s.q1[1] * s.dl[1]);
        let c = s.q1[0] * s.q1[0] + s.q1[1] * s.q1[1] - (p[0] * p[0] + p[1] * p[1]);
        let tol = 1e-9;
        let mut out = [None, None];
        let disc = b * b - 4.0 * a * c;
        let roots = if disc >= 0.0 {
            let sq = disc.sqrt();
            [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)]
        } else if disc >= -1e-12 * (b * b + (4.0 * a * c).abs()) {
            // Tangent to the inner circle (rounding): the double root.
            [-b / (2.0 * a); 2]
        } else {
            return out;
        };
        for (o, v) in out.iter_mut().zip(roots) {
            if v >= -tol && v <= 1.0 + tol {
                *o = Some(clamp01(v));
            }
        }
        out
    }

    /// Nearest intersection with `0 < t < t_max` inside the swept segment (`v ∈ [0, 1]`) and
    /// `φ ≤ φmax`; both roots are tried.
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_max: f64) -> Option<QuadricHit> {
        let s = self.seg()?;
        if s.flat {
            // The annulus lies in the plane z = z1.
            let t = (s.z1 - o[2]) / d[2];
            if !(t > 0.0 && t < t_max) {
                return None;
            }
            let mut p = add(o, scale(d, t));
            p[2] = s.z1;
            for v in Self::flat_vs(&s, p).into_iter().flatten() {
                let phi = Self::phi_rel(Self::q_at(&s, v), p);
                if phi <= s.pm {
                    return Some(QuadricHit { t, p, phi });
                }
            }
            return None;
        }
        let [k2, k1, k0] = self.implicit_coefficients()?;
        let f = |p: V3| p[0] * p[0] + p[1] * p[1] - (k2 * p[2] + k1) * p[2] - k0;
        let grad = |p: V3| [2.0 * p[0], 2.0 * p[1], -2.0 * k2 * p[2] - k1];
        let a = d[0] * d[0] + d[1] * d[1] - k2 * d[2] * d[2];
        let b = 2.0 * (d[0] * o[0] + d[1] * o[1] - k2 * d[2] * o[2]) - k1 * d[2];
        let c = f(o);
        let roots = solve_quadratic(a, b, c)?;
        let dz = s.dl[2];
        for t in roots {
            if !(t > 0.0 && t < t_max) {
                continue;
            }
            let p = add(o, scale(d, t));
            let v = (p[2] - s.z1) / dz;
            if !((0.0..=1.0).contains(&v)) {
                continue;
            }
            let phi = Self::phi_rel(Self::q_at(&s, v), p);
            if !(phi <= s.pm) {
                continue;
            }
            let p = refine(p, f, grad);
            let v = clamp01((p[2] - s.z1) / dz);
            let phi = clamp(Self::phi_rel(Self::q_at(&s, v), p), 0.0, s.pm);
            return Some(QuadricHit { t, p, phi });
        }
        None
    }

    /// `(uv, dpdu, dpdv, dndu, dndv)` at the surface point `p` with azimuth `phi`.
    pub fn geometry(&self, p: [f64; 3], phi: f64) -> Geometry {
        self.derivs(p, phi).map(finish_geometry).unwrap_or_default()
    }

    fn derivs(&self, p: V3, phi: f64) -> Option<Derivs> {
        let s = self.seg()?;
        let v = if s.flat {
            // Pick the candidate whose azimuth matches phi best.
            let mut best = (f64::INFINITY, 0.0);
            for v in Self::flat_vs(&s, p).into_iter().flatten() {
                let e = (Self::phi_rel(Self::q_at(&s, v), p) - phi).abs();
                let e = e.min(TAU - e);
                if e < best.0 {
                    best = (e, v);
                }
            }
            best.1
        } else {
            clamp01((p[2] - s.z1) / s.dl[2])
        };
        let pm = s.pm;
        let (sn, cs) = phi.sin_cos();
        let dpdv = [
            s.dl[0] * cs - s.dl[1] * sn,
            s.dl[0] * sn + s.dl[1] * cs,
            s.dl[2],
        ];
        Some(Derivs {
            u: clamp01(phi / pm),
            v,
            dpdu: [-pm * p[1], pm * p[0], 0.0],
            dpdv,
            d2uu: [-pm * pm * p[0], -pm * pm * p[1], 0.0],
            d2uv: [-pm * dpdv[1], pm * dpdv[0], 0.0],
            d2vv: [0.0; 3],
        })
    }

    /// The area along v, `A(v) = ∫₀ᵛ |dpdu × dpdv| dv'` (whole azimuth range), in closed form.
    fn area_cdf(s: &Seg) -> HyperboloidArea {
        HyperboloidArea::new(s)
    }

    /// Exact surface area (closed-form integral of `|dpdu × dpdv|`). pbrt-v3's hyperboloid area
    /// formula is not used: it is only correct for special configurations.
    pub fn area(&self) -> f32 {
        if let (Some(fit), Some(s)) = (self.fit, self.seg()) {
            return Self::fit_area_to(&s, fit, 1.0) as f32;
        }
        match self.seg() {
            Some(s) => Self::area_cdf(&s).total as f32,
            None => 0.0,
        }
    }

    /// Object-space bounds (pbrt's: `±r_max` in x and y, `[z_min, z_max]` in z).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let r = self.r_max.abs();
        ([-r, -r, self.z_min], [r, r, self.z_max])
    }

    fn point(s: &Seg, u: f64, v: f64) -> (V3, f64) {
        let phi = u * s.pm;
        let (sn, cs) = phi.sin_cos();
        let q = Self::q_at(s, v);
        (
            [
                q[0] * cs - q[1] * sn,
                q[0] * sn + q[1] * cs,
                s.z1 + v * s.dl[2],
            ],
            phi,
        )
    }

    /// Uniform-area sample: `(point, unit normal along dpdu × dpdv, pdf per unit area)`.
    /// `u[0]` picks the azimuth, `u[1]` inverts the area CDF along `v`.
    pub fn sample_area(&self, u: [f32; 2]) -> Option<([f32; 3], [f32; 3], f32)> {
        let s = self.seg()?;
        if let Some(fit) = self.fit {
            return self.sample_fit(&s, fit, u);
        }
        let a = Self::area_cdf(&s);
        if !(a.total > 0.0 && a.total.is_finite()) {
            return None;
        }
        let inv = 1.0 / a.total;
        let v = invert_cdf(
            clamp01(u[1] as f64),
            |v| a.area_to(v) * inv,
            |v| a.density(v) * inv,
        );
        let (p, phi) = Self::point(&s, clamp01(u[0] as f64), v);
        sample_result(p, self.derivs(p, phi), a.total)
    }
}

impl Hyperboloid {
    /// Area sampling of pbrt-v3's surface: v by inverting its area along v, φ uniform from
    /// the segment's azimuth at that height.
    fn sample_fit(
        &self,
        s: &Seg,
        fit: (f64, f64),
        u: [f32; 2],
    ) -> Option<([f32; 3], [f32; 3], f32)> {
        let total = Self::fit_area_to(s, fit, 1.0);
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let inv = 1.0 / total;
        let v = invert_cdf(
            clamp01(u[1] as f64),
            |v| Self::fit_area_to(s, fit, v) * inv,
            |v| Self::fit_density(s, fit, v) * inv,
        );
        let z = s.z1 + v * s.dl[2];
        let rho = (fit.0 * z * z + fit.1).max(0.0).sqrt();
        let q = Self::q_at(s, v);
        let base = if q == [0.0, 0.0] {
            0.0
        } else {
            q[1].atan2(q[0])
        };
        let phi = clamp01(u[0] as f64) * s.pm;
        let a = base + phi;
        let p = [rho * a.cos(), rho * a.sin(), z];
        sample_result(p, self.derivs(p, phi), total)
    }
}

/// Closed-form area of a hyperboloid along v. With `q(v)` the segment's xy part,
/// `|dpdu × dpdv| = φmax √(|q(v)|² |Δ|² − (q1 × Δq)²) = φmax √(α (v − v0)² + m)`, `m ≥ 0`,
/// whose integral is elementary.
struct HyperboloidArea {
    pm: f64,
    alpha: f64,
    v0: f64,
    m: f64,
    /// √α, √(α/m) and m/√α (precomputed for the antiderivative).
    ra: f64,
    ra_over_rm: f64,
    m_over_ra: f64,
    prim0: f64,
    total: f64,
}

impl HyperboloidArea {
    fn new(s: &Seg) -> HyperboloidArea {
        let l2 = dot(s.dl, s.dl);
        let dq2 = s.dl[0] * s.dl[0] + s.dl[1] * s.dl[1];
        let cr = s.q1[0] * s.dl[1] - s.q1[1] * s.dl[0];
        let (alpha, v0, m) = if dq2 > 0.0 {
            let v0 = -(s.q1[0] * s.dl[0] + s.q1[1] * s.dl[1]) / dq2;
            // The minimum of α (v − v0)² + m written without cancellation.
            (dq2 * l2, v0, cr * cr * s.dl[2] * s.dl[2] / dq2)
        } else {
            // Vertical segment: a cylinder of radius |q1|.
            let q12 = s.q1[0] * s.q1[0] + s.q1[1] * s.q1[1];
            (0.0, 0.0, q12 * l2)
        };
        let ra = alpha.sqrt();
        let mut a = HyperboloidArea {
            pm: s.pm,
            alpha,
            v0,
            m,
            ra,
            ra_over_rm: ra / m.sqrt(),
            m_over_ra: m / ra,
            prim0: 0.0,
            total: 0.0,
        };
        a.prim0 = a.prim(-v0);
        a.total = a.area_to(1.0);
        a
    }

    /// Antiderivative of `√(α x² + m)`.
    fn prim(&self, x: f64) -> f64 {
        let (alpha, m) = (self.alpha, self.m);
        if alpha == 0.0 {
            return m.sqrt() * x;
        }
        if m <= 1e-30 * alpha {
            0.5 * self.ra * x * x.abs()
        } else {
            let r = (alpha * x * x + m).sqrt();
            0.5 * (x * r + self.m_over_ra * fast_asinh(x * self.ra_over_rm))
        }
    }

    fn area_to(&self, v: f64) -> f64 {
        self.pm * (self.prim(v - self.v0) - self.prim0)
    }

    fn density(&self, v: f64) -> f64 {
        let x = v - self.v0;
        self.pm * (self.alpha * x * x + self.m).sqrt()
    }
}

// =============================================================================================
// Shared helpers

/// Real roots of `a t² + b t + c = 0`, smaller first, computed stably (one root may be
/// infinite or NaN when `a` vanishes; callers reject those). `None` if there is no real root.
fn solve_quadratic(a: f64, b: f64, c: f64) -> Option<[f64; 2]> {
    // b² − 4ac with one rounding (difference of products).
    let four_a = 4.0 * a;
    let w = four_a * c;
    let err = (-four_a).mul_add(c, w);
    let disc = b.mul_add(b, -w) + err;
    if !(disc >= 0.0) {
        return None;
    }
    let sq = disc.sqrt();
    let q = if b < 0.0 {
        -0.5 * (b - sq)
    } else {
        -0.5 * (b + sq)
    };
    let r0 = q / a;
    let r1 = c / q;
    Some(if r0 <= r1 { [r0, r1] } else { [r1, r0] })
}

/// One or two Newton steps along the gradient of the implicit function `f` (orthogonal
/// projection onto the surface for points already very close to it).
fn refine(p: V3, f: impl Fn(V3) -> f64, grad: impl Fn(V3) -> V3) -> V3 {
    let mut p = p;
    for _ in 0..2 {
        let g = grad(p);
        let g2 = dot(g, g);
        let fv = f(p);
        if !(g2 > 0.0) || fv == 0.0 {
            break;
        }
        let q = sub(p, scale(g, fv / g2));
        if q.iter().any(|c| !c.is_finite()) {
            break;
        }
        p = q;
    }
    p
}

/// Azimuth of `(x, y)` in `[0, 2π)`.
fn phi_of(x: f64, y: f64) -> f64 {
    let a = y.atan2(x);
    if a < 0.0 {
        a + TAU
    } else {
        a
    }
}

/// First and second partial derivatives of the parameterisation at a point.
struct Derivs {
    u: f64,
    v: f64,
    dpdu: V3,
    dpdv: V3,
    d2uu: V3,
    d2uv: V3,
    d2vv: V3,
}

/// The Weingarten equations and f32 conversion (non-finite values become zero).
fn finish_geometry(g: Derivs) -> Geometry {
    let (dndu, dndv) = weingarten(g.dpdu, g.dpdv, g.d2uu, g.d2uv, g.d2vv);
    let sanitize = |a: V3| if finite3(a) { to32(a) } else { [0.0; 3] };
    (
        [g.u as f32, g.v as f32],
        sanitize(g.dpdu),
        sanitize(g.dpdv),
        sanitize(dndu),
        sanitize(dndv),
    )
}

/// ∂n/∂u and ∂n/∂v of the unit normal `normalize(dpdu × dpdv)` from the first and second
/// fundamental forms. Zero when the parameterisation is singular.
fn weingarten(dpdu: V3, dpdv: V3, d2uu: V3, d2uv: V3, d2vv: V3) -> (V3, V3) {
    let Some(n) = normalize(cross(dpdu, dpdv)) else {
        return ([0.0; 3], [0.0; 3]);
    };
    let e1 = dot(dpdu, dpdu);
    let f1 = dot(dpdu, dpdv);
    let g1 = dot(dpdv, dpdv);
    let e2 = dot(n, d2uu);
    let f2 = dot(n, d2uv);
    let g2 = dot(n, d2vv);
    let det = e1 * g1 - f1 * f1;
    if !(det > 1e-300) {
        return ([0.0; 3], [0.0; 3]);
    }
    let inv = 1.0 / det;
    let dndu = add(
        scale(dpdu, (f2 * f1 - e2 * g1) * inv),
        scale(dpdv, (e2 * f1 - f2 * e1) * inv),
    );
    let dndv = add(
        scale(dpdu, (g2 * f1 - f2 * g1) * inv),
        scale(dpdv, (f2 * f1 - g2 * e1) * inv),
    );
    (dndu, dndv)
}

/// Solves `cdf(v) = xi` on `[0, 1]` for a monotone CDF with derivative `pdf`
/// (Newton's method safeguarded by bisection).
fn invert_cdf(xi: f64, cdf: impl Fn(f64) -> f64, pdf: impl Fn(f64) -> f64) -> f64 {
    if xi <= 0.0 {
        return 0.0;
    }
    if xi >= 1.0 {
        return 1.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    // Initial guess: invert the CDF of the linear density through pdf(0) and pdf(1), which is
    // exact for cones and close for the other shapes, so Newton needs only a few steps.
    let (g0, g1) = (pdf(0.0), pdf(1.0));
    let c = xi * 0.5 * (g0 + g1);
    let disc = g0 * g0 + 2.0 * (g1 - g0) * c;
    let guess = 2.0 * c / (g0 + disc.max(0.0).sqrt());
    let mut v = if guess > 0.0 && guess < 1.0 {
        guess
    } else {
        xi
    };
    for _ in 0..64 {
        let fv = cdf(v) - xi;
        if fv.abs() <= 1e-14 {
            break;
        }
        if fv > 0.0 {
            hi = v;
        } else {
            lo = v;
        }
        let dv = pdf(v);
        let newton = v - fv / dv;
        if dv > 0.0 && newton > lo && newton < hi {
            let step = (newton - v).abs();
            v = newton;
            // Quadratic convergence: the remaining error is far below the step.
            if step <= 1e-9 {
                break;
            }
        } else {
            v = 0.5 * (lo + hi);
            if hi - lo <= 1e-14 {
                break;
            }
        }
    }
    clamp01(v)
}

fn sample_result(p: V3, d: Option<Derivs>, area: f64) -> Option<([f32; 3], [f32; 3], f32)> {
    if !(area > 0.0 && area.is_finite()) {
        return None;
    }
    let d = d?;
    let n = normalize(cross(d.dpdu, d.dpdv))?;
    Some((to32(p), to32(n), (1.0 / area) as f32))
}

/// `asinh` via `ln_1p` (std's `f64::asinh` goes through `hypot` and is several times slower);
/// accurate to a few ulps for all finite arguments.
fn fast_asinh(x: f64) -> f64 {
    let a = x.abs();
    let r = if a > 1e150 {
        a.ln() + std::f64::consts::LN_2
    } else {
        let a2 = a * a;
        (a + a2 / (1.0 + (1.0 + a2).sqrt())).ln_1p()
    };
    r.copysign(x)
}

/// NaN-tolerant clamp (NaN maps to `lo`; never panics).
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

    #[derive(Debug, Clone, Copy)]
    enum Q {
        C(Cone),
        P(Paraboloid),
        H(Hyperboloid),
    }

    impl Q {
        fn intersect(&self, o: V3, d: V3, t_max: f64) -> Option<QuadricHit> {
            match self {
                Q::C(s) => s.intersect(o, d, t_max),
                Q::P(s) => s.intersect(o, d, t_max),
                Q::H(s) => s.intersect(o, d, t_max),
            }
        }
        fn geometry(&self, p: V3, phi: f64) -> Geometry {
            match self {
                Q::C(s) => s.geometry(p, phi),
                Q::P(s) => s.geometry(p, phi),
                Q::H(s) => s.geometry(p, phi),
            }
        }
        fn area(&self) -> f32 {
            match self {
                Q::C(s) => s.area(),
                Q::P(s) => s.area(),
                Q::H(s) => s.area(),
            }
        }
        fn bounds(&self) -> ([f32; 3], [f32; 3]) {
            match self {
                Q::C(s) => s.bounds(),
                Q::P(s) => s.bounds(),
                Q::H(s) => s.bounds(),
            }
        }
        fn sample_area(&self, u: [f32; 2]) -> Option<([f32; 3], [f32; 3], f32)> {
            match self {
                Q::C(s) => s.sample_area(u),
                Q::P(s) => s.sample_area(u),
                Q::H(s) => s.sample_area(u),
            }
        }
        fn point(&self, u: f64, v: f64) -> (V3, f64) {
            match self {
                Q::C(s) => s.point(u, v).unwrap(),
                Q::P(s) => s.point(u, v).unwrap(),
                Q::H(s) => Hyperboloid::point(&s.seg().unwrap(), u, v),
            }
        }
        /// (u, v, phi) of a surface point (inverse of `point`).
        fn uv_of(&self, p: V3) -> (f64, f64, f64) {
            match self {
                Q::C(s) => {
                    let phi = phi_of(p[0], p[1]);
                    (phi / s.phi_max as f64, p[2] / s.height as f64, phi)
                }
                Q::P(s) => {
                    let phi = phi_of(p[0], p[1]);
                    let v = (p[2] - s.z_min as f64) / (s.z_max - s.z_min) as f64;
                    (phi / s.phi_max as f64, v, phi)
                }
                Q::H(s) => {
                    let g = s.seg().unwrap();
                    let v = if g.flat {
                        // Closest candidate (tests only use single-valued annuli).
                        Hyperboloid::flat_vs(&g, p)
                            .into_iter()
                            .flatten()
                            .next()
                            .unwrap()
                    } else {
                        (p[2] - g.z1) / g.dl[2]
                    };
                    let phi = Hyperboloid::phi_rel(Hyperboloid::q_at(&g, v), p);
                    (phi / g.pm, v, phi)
                }
            }
        }
        /// Unit gradient of the implicit surface and the normalised residual at `p`.
        fn implicit(&self, p: V3) -> (V3, f64) {
            let (f, g) = match self {
                Q::C(s) => {
                    let (h, r) = (s.height as f64, s.radius as f64);
                    let k = (r / h).powi(2);
                    (
                        p[0] * p[0] + p[1] * p[1] - k * (p[2] - h).powi(2),
                        [2.0 * p[0], 2.0 * p[1], -2.0 * k * (p[2] - h)],
                    )
                }
                Q::P(s) => {
                    let k = s.z_max as f64 / (s.radius as f64).powi(2);
                    (
                        k * (p[0] * p[0] + p[1] * p[1]) - p[2],
                        [2.0 * k * p[0], 2.0 * k * p[1], -1.0],
                    )
                }
                Q::H(s) => match s.implicit_coefficients() {
                    Some([k2, k1, k0]) => (
                        p[0] * p[0] + p[1] * p[1] - k2 * p[2] * p[2] - k1 * p[2] - k0,
                        [2.0 * p[0], 2.0 * p[1], -2.0 * k2 * p[2] - k1],
                    ),
                    None => (p[2] - s.p1[2] as f64, [0.0, 0.0, 1.0]),
                },
            };
            let gl = length(g);
            (scale(g, 1.0 / gl), f / gl)
        }
    }

    /// The shapes whose surface is swept by their parameterisation (pbrt-v3's hyperboloid
    /// fit is tested on its own).
    fn swept_shapes() -> Vec<Q> {
        shapes()
            .into_iter()
            .filter(|q| !matches!(q, Q::H(h) if h.uses_pbrt_fit()))
            .collect()
    }

    #[test]
    fn pbrt_fit_hyperboloids() {
        // The hyperboloids of hackmad-tests/shapes/all-shapes.pbrt, and the default cone
        // (where pbrt-v3's construction never ends: the swept surface is used).
        assert!(!Hyperboloid::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 360.0).uses_pbrt_fit());
        let mut rng = Rng(4);
        for (p1, p2) in [
            ([3.0, 1.2, 1.0], [0.65, -0.5, -1.0]),
            ([3.0, 1.2, 1.0], [1.0, -0.5, -1.0]),
            ([1.0, 0.0, 1.0], [1.0, 1.0, 2.0]),
        ] {
            let h = Hyperboloid::new(p1, p2, 270.0);
            assert!(h.uses_pbrt_fit());
            let [k2, _, k0] = h.implicit_coefficients().unwrap();
            let f = |p: V3| p[0] * p[0] + p[1] * p[1] - k2 * p[2] * p[2] - k0;
            // Through p2 (pbrt-v3's construction).
            assert!(f(to64(p2)).abs() < 1e-5 * (1.0 + k0.abs()), "{h:?}");
            // Hits lie on the surface, inside the z range.
            let mut hits = 0;
            for _ in 0..2000 {
                let o = [
                    rng.range(-6.0, 6.0),
                    rng.range(-6.0, 6.0),
                    rng.range(-6.0, 6.0),
                ];
                let t = [
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                ];
                let d = sub(t, o);
                if let Some(hit) = h.intersect(o, d, 1.0) {
                    hits += 1;
                    assert!(f(hit.p).abs() < 1e-6 * (1.0 + dot(hit.p, hit.p)));
                    assert!(hit.p[2] >= h.z_min as f64 - 1e-6 && hit.p[2] <= h.z_max as f64 + 1e-6);
                }
            }
            assert!(hits > 50, "{h:?}: {hits} hits");
            // Area against a fine tessellation of the surface (independent of the closed
            // form): rings at 400 heights, 400 azimuths, of the surface of revolution.
            let s = h.seg().unwrap();
            let (nz, nphi) = (400usize, 400usize);
            let ring = |v: f64, phi: f64| {
                let z = s.z1 + v * s.dl[2];
                let rho = (k2 * z * z + k0).max(0.0).sqrt();
                [rho * phi.cos(), rho * phi.sin(), z]
            };
            let mut band = vec![0.0f64; nz];
            for (i, b) in band.iter_mut().enumerate() {
                for j in 0..nphi {
                    let (v0, v1) = (i as f64 / nz as f64, (i + 1) as f64 / nz as f64);
                    let (a0, a1) = (
                        s.pm * j as f64 / nphi as f64,
                        s.pm * (j + 1) as f64 / nphi as f64,
                    );
                    let (p00, p01, p10, p11) =
                        (ring(v0, a0), ring(v0, a1), ring(v1, a0), ring(v1, a1));
                    *b += 0.5 * length(cross(sub(p01, p00), sub(p10, p00)))
                        + 0.5 * length(cross(sub(p01, p11), sub(p10, p11)));
                }
            }
            let total: f64 = band.iter().sum();
            let a = h.area() as f64;
            assert!(
                close(a, total, 1e-3 * total),
                "{h:?}: area {a}, tessellated {total}"
            );
            // Samples lie on the surface and spread over heights in proportion to area.
            let n = 40_000;
            let bins = 10;
            let mut count = vec![0usize; bins];
            for _ in 0..n {
                let (p, _, pdf) = h
                    .sample_area([rng.next() as f32, rng.next() as f32])
                    .unwrap();
                assert!(close(pdf as f64, 1.0 / a, 1e-5 / a));
                let p = to64(p);
                assert!(f(p).abs() < 1e-4 * (1.0 + dot(p, p)), "{h:?}: {p:?}");
                let v = ((p[2] - s.z1) / s.dl[2]).clamp(0.0, 1.0 - 1e-12);
                count[(v * bins as f64) as usize] += 1;
            }
            let mut chi2 = 0.0;
            for (k, &c) in count.iter().enumerate() {
                let per = nz / bins;
                let e = n as f64 * band[k * per..(k + 1) * per].iter().sum::<f64>() / total;
                if e < 1e-9 {
                    assert_eq!(c, 0, "{h:?}: samples where the surface does not exist");
                    continue;
                }
                chi2 += (c as f64 - e).powi(2) / e;
            }
            // 9 degrees of freedom: P(χ² > 27.9) = 0.001.
            assert!(chi2 < 27.9, "{h:?}: chi² {chi2} ({count:?})");
        }
    }

    fn shapes() -> Vec<Q> {
        vec![
            Q::C(Cone::new(1.0, 1.0, 360.0)),
            Q::C(Cone::new(2.0, 0.5, 270.0)),
            Q::P(Paraboloid::new(1.0, 0.0, 1.0, 360.0)),
            Q::P(Paraboloid::new(1.5, 2.0, 0.3, 200.0)),
            Q::H(Hyperboloid::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 360.0)),
            Q::H(Hyperboloid::new([1.0, 0.0, -1.0], [0.0, 1.0, 1.0], 360.0)),
            Q::H(Hyperboloid::new([1.0, 0.0, 1.0], [1.0, 1.0, 2.0], 300.0)),
            Q::H(Hyperboloid::new([1.0, 0.0, 0.0], [1.0, 0.0, 1.0], 360.0)),
            Q::H(Hyperboloid::new([0.3, 0.2, 1.0], [1.0, -0.5, -0.5], 120.0)),
            Q::H(Hyperboloid::new([0.5, 0.0, 0.0], [2.0, 0.3, 0.0], 250.0)),
        ]
    }

    fn v3(a: [f32; 3]) -> V3 {
        to64(a)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn cone_analytic_hits() {
        let c = Cone::new(1.0, 1.0, 360.0);
        let h = c
            .intersect([2.0, 0.0, 0.5], [-1.0, 0.0, 0.0], f64::INFINITY)
            .unwrap();
        assert!(close(h.t, 1.5, 1e-12) && close(h.p[0], 0.5, 1e-12) && close(h.phi, 0.0, 1e-12));
        let (uv, ..) = c.geometry(h.p, h.phi);
        assert!(close(uv[0] as f64, 0.0, 1e-7) && close(uv[1] as f64, 0.5, 1e-7));
        // Along the axis direction, off-axis.
        let h = c
            .intersect([0.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 1.5, 1e-12));
        // Outside the z clipping: the other nappe only.
        assert!(c
            .intersect([1.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .is_none());
        assert!(c
            .intersect([2.0, 0.0, 1.5], [-1.0, 0.0, 0.0], 10.0)
            .is_none());
        // t_max and rays pointing away.
        assert!(c
            .intersect([2.0, 0.0, 0.5], [-1.0, 0.0, 0.0], 1.4)
            .is_none());
        assert!(c
            .intersect([2.0, 0.0, 0.5], [1.0, 0.0, 0.0], 10.0)
            .is_none());
        // Inside the cone the far wall is hit.
        let h = c.intersect([0.0, 0.0, 0.5], [1.0, 0.0, 0.0], 10.0).unwrap();
        assert!(close(h.t, 0.5, 1e-12));
        // φ clipping: the first root is clipped, the second one is taken.
        let half = Cone::new(1.0, 1.0, 180.0);
        let h = half
            .intersect([0.0, -2.0, 0.5], [0.0, 1.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 2.5, 1e-12) && close(h.phi, PI / 2.0, 1e-12));
        assert!(half
            .intersect([0.0, -2.0, 0.5], [0.0, 1.0, 0.0], 2.4)
            .is_none());
        // Scaled direction: t scales accordingly.
        let h = c
            .intersect([2.0, 0.0, 0.5], [-3.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 0.5, 1e-12));
    }

    #[test]
    fn paraboloid_analytic_hits() {
        let p = Paraboloid::new(1.0, 0.0, 1.0, 360.0);
        // Straight down the axis onto the apex (a linear equation).
        let h = p
            .intersect([0.0, 0.0, 2.0], [0.0, 0.0, -1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 2.0, 1e-12));
        let h = p
            .intersect([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 1.0, 1e-12));
        let h = p
            .intersect([0.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 1.25, 1e-12));
        let (uv, ..) = p.geometry(h.p, h.phi);
        assert!(close(uv[1] as f64, 0.25, 1e-7));
        // Horizontal ray.
        let h = p
            .intersect([-2.0, 0.0, 0.25], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 1.5, 1e-12));
        let quarter = Paraboloid::new(1.0, 0.0, 1.0, 90.0);
        let h = quarter
            .intersect([-2.0, 0.0, 0.25], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 2.5, 1e-12) && close(h.phi, 0.0, 1e-12));
        // z clipping.
        assert!(p
            .intersect([-2.0, 0.0, 2.0], [1.0, 0.0, 0.0], 10.0)
            .is_none());
        let clipped = Paraboloid::new(1.0, 0.5, 1.0, 360.0);
        assert!(clipped
            .intersect([0.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .is_none());
        let h = clipped
            .intersect([0.8, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 1.64, 1e-12));
        // Radius 2, zmax 4: z = (x² + y²).
        let wide = Paraboloid::new(2.0, 0.0, 4.0, 360.0);
        let h = wide
            .intersect([1.0, 1.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 3.0, 1e-12));
    }

    #[test]
    fn hyperboloid_analytic_hits() {
        // pbrt's default: a cone x² + y² = 2 z².
        let cone = Hyperboloid::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 360.0);
        let h = cone
            .intersect([-3.0, 0.0, 0.5], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 3.0 - 0.5 * 2f64.sqrt(), 1e-12));
        assert!(close(h.phi, 0.75 * PI, 1e-12));
        assert!(cone
            .intersect([-3.0, 0.0, 1.5], [1.0, 0.0, 0.0], 10.0)
            .is_none());
        assert!(cone
            .intersect([-3.0, 0.0, -0.5], [1.0, 0.0, 0.0], 10.0)
            .is_none());
        assert!(cone.pbrt_implicit_ac().is_none());
        assert_eq!(cone.r_max, 2f32.sqrt());
        assert_eq!((cone.z_min, cone.z_max), (0.0, 1.0));
        // Waist at z = 0: pbrt's form a(x²+y²) − c z² = 1 with a = c = 1.
        let h1 = Hyperboloid::new([1.0, 0.0, 0.0], [1.0, 1.0, 1.0], 360.0);
        let (a, c) = h1.pbrt_implicit_ac().unwrap();
        assert!(close(a, 1.0, 1e-12) && close(c, 1.0, 1e-12));
        let h = h1
            .intersect([-3.0, 0.0, 0.5], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 3.0 - 1.25f64.sqrt(), 1e-12));
        // Waist off z = 0: pbrt-v3's fit through p2 = (1, 1, 2) and pp = p1 + 2 (p2 − p1)
        // = (1, 2, 3): a = −2.5, c = −1.5 by hand, so x² + y² = 0.6 z² − 0.4 (which misses
        // p1; the swept surface would be x² + y² = 1 + (z − 1)²).
        let off = Hyperboloid::new([1.0, 0.0, 1.0], [1.0, 1.0, 2.0], 360.0);
        assert!(off.uses_pbrt_fit());
        let [k2, k1, k0] = off.implicit_coefficients().unwrap();
        assert!(close(k2, 0.6, 1e-6) && k1 == 0.0 && close(k0, -0.4, 1e-6));
        let h = off
            .intersect([-3.0, 0.0, 1.5], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 3.0 - 0.95f64.sqrt(), 1e-6));
        let h = off
            .intersect([-3.0, 0.0, 1.0], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 3.0 - 0.2f64.sqrt(), 1e-6));
        // Cylinder, both roots with φ clipping.
        let cyl = Hyperboloid::new([1.0, 0.0, 0.0], [1.0, 0.0, 1.0], 180.0);
        let h = cyl
            .intersect([0.0, -3.0, 0.5], [0.0, 1.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 4.0, 1e-12) && close(h.phi, PI / 2.0, 1e-12));
        let h = cyl
            .intersect([-3.0, 0.0, 0.5], [1.0, 0.0, 0.0], 10.0)
            .unwrap();
        assert!(close(h.t, 2.0, 1e-12) && close(h.phi, PI, 1e-9));
        // Flat annulus 1 <= r <= 2 in the plane z = 0.
        let ring = Hyperboloid::new([1.0, 0.0, 0.0], [2.0, 0.0, 0.0], 360.0);
        let h = ring
            .intersect([1.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .unwrap();
        assert!(close(h.t, 1.0, 1e-12));
        let (uv, dpdu, dpdv, _, _) = ring.geometry(h.p, h.phi);
        assert!(close(uv[1] as f64, 0.5, 1e-7));
        let n = normalize(cross(v3(dpdu), v3(dpdv))).unwrap();
        assert!(close(n[2].abs(), 1.0, 1e-7));
        assert!(ring
            .intersect([0.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .is_none());
        assert!(ring
            .intersect([2.5, 0.0, -1.0], [0.0, 0.0, 1.0], 10.0)
            .is_none());
        assert!(ring
            .intersect([1.5, 0.0, -1.0], [1.0, 0.0, 0.0], 10.0)
            .is_none());
        let part = Hyperboloid::new([1.0, 0.0, 0.0], [2.0, 0.0, 0.0], 90.0);
        let a = 80f64.to_radians();
        let h = part
            .intersect([1.5 * a.cos(), 1.5 * a.sin(), 1.0], [0.0, 0.0, -1.0], 10.0)
            .unwrap();
        assert!(close(h.phi, a, 1e-12));
        assert!(part
            .intersect([-1.5, 0.0, 1.0], [0.0, 0.0, -1.0], 10.0)
            .is_none());
        assert!(close(ring.area() as f64, PI * 3.0, 1e-5));
    }

    #[test]
    fn random_rays_through_surface_points() {
        let mut rng = Rng(1);
        for q in swept_shapes() {
            let is_flat = matches!(q, Q::H(h) if h.implicit_coefficients().is_none());
            let mut exact = 0;
            for _ in 0..400 {
                let (u, v) = (rng.range(0.01, 0.99), rng.range(0.01, 0.99));
                let (p, _) = q.point(u, v);
                let d = rng.unit();
                if is_flat && d[2].abs() < 0.05 {
                    continue;
                }
                let dd = scale(d, rng.range(0.5, 2.0));
                let o = sub(p, scale(d, 3.0));
                let t_expect = 3.0 / length(dd);
                let h = q
                    .intersect(o, dd, f64::INFINITY)
                    .unwrap_or_else(|| panic!("{q:?}: missed a ray through {p:?}"));
                assert!(
                    h.t <= t_expect * (1.0 + 1e-9),
                    "{q:?} t {} > {t_expect}",
                    h.t
                );
                let (grad, res) = q.implicit(h.p);
                assert!(res.abs() < 1e-12, "{q:?} residual {res}");
                // Refined point stays on the ray (to rounding).
                assert!(length(sub(h.p, add(o, scale(dd, h.t)))) < 1e-9);
                let (uv, dpdu, dpdv, _, _) = q.geometry(h.p, h.phi);
                assert!((0.0..=1.0).contains(&uv[0]) && (0.0..=1.0).contains(&uv[1]));
                if close(h.t, t_expect, 1e-9 * t_expect) {
                    exact += 1;
                    assert!(length(sub(h.p, p)) < 1e-8);
                    assert!(close(uv[0] as f64, u, 1e-6) && close(uv[1] as f64, v, 1e-6));
                }
                // Normal: perpendicular to dpdu and dpdv, along the implicit gradient.
                let n = normalize(cross(v3(dpdu), v3(dpdv))).unwrap();
                assert!(dot(n, v3(dpdu)).abs() < 1e-5 * length(v3(dpdu)));
                assert!(dot(n, v3(dpdv)).abs() < 1e-5 * length(v3(dpdv)));
                assert!(
                    dot(n, grad).abs() > 1.0 - 1e-6,
                    "{q:?} n {n:?} grad {grad:?}"
                );
                // Nothing before the nearest hit.
                if let Some(e) = q.intersect(o, dd, h.t * (1.0 - 1e-9)) {
                    panic!("{q:?}: earlier hit {e:?} than {h:?}");
                }
            }
            assert!(exact > 100, "{q:?} {exact}");
        }
    }

    #[test]
    fn normals_point_along_dpdu_cross_dpdv_outwards() {
        // For the cone and the paraboloid dpdu × dpdv points away from the axis.
        for q in &shapes()[..4] {
            for &(u, v) in &[(0.1, 0.3), (0.6, 0.7), (0.4, 0.95)] {
                let (p, phi) = q.point(u, v);
                let (_, dpdu, dpdv, _, _) = q.geometry(p, phi);
                let n = cross(v3(dpdu), v3(dpdv));
                assert!(n[0] * p[0] + n[1] * p[1] > 0.0, "{q:?}");
            }
        }
    }

    #[test]
    fn weingarten_matches_finite_differences() {
        let mut rng = Rng(5);
        for q in shapes() {
            let normal = |u: f64, v: f64| {
                let (p, phi) = q.point(u, v);
                let (_, dpdu, dpdv, _, _) = q.geometry(p, phi);
                normalize(cross(v3(dpdu), v3(dpdv))).unwrap()
            };
            for _ in 0..50 {
                let (u, v) = (rng.range(0.05, 0.95), rng.range(0.05, 0.95));
                let (p, phi) = q.point(u, v);
                let (_, _, _, dndu, dndv) = q.geometry(p, phi);
                let h = 1e-3;
                let fu = scale(sub(normal(u + h, v), normal(u - h, v)), 0.5 / h);
                let fv = scale(sub(normal(u, v + h), normal(u, v - h)), 0.5 / h);
                let tol = |a: V3| 2e-3 * (1.0 + length(a));
                assert!(
                    length(sub(fu, v3(dndu))) < tol(fu),
                    "{q:?} dndu {dndu:?} fd {fu:?}"
                );
                assert!(
                    length(sub(fv, v3(dndv))) < tol(fv),
                    "{q:?} dndv {dndv:?} fd {fv:?}"
                );
            }
        }
    }

    /// ∫∫ |dpdu × dpdv| over [u0,u1] × [v0,v1] (midpoint rule).
    fn integrate(q: &Q, u0: f64, u1: f64, v0: f64, v1: f64, nu: usize, nv: usize) -> f64 {
        let mut sum = 0.0;
        for i in 0..nu {
            let u = u0 + (u1 - u0) * (i as f64 + 0.5) / nu as f64;
            for j in 0..nv {
                let v = v0 + (v1 - v0) * (j as f64 + 0.5) / nv as f64;
                let (p, phi) = q.point(u, v);
                let (_, dpdu, dpdv, _, _) = q.geometry(p, phi);
                sum += length(cross(v3(dpdu), v3(dpdv)));
            }
        }
        sum * (u1 - u0) * (v1 - v0) / (nu * nv) as f64
    }

    #[test]
    fn area_matches_numerical_integration() {
        for q in swept_shapes() {
            let num = integrate(&q, 0.0, 1.0, 0.0, 1.0, 16, 4000);
            let a = q.area() as f64;
            assert!(close(a, num, 2e-5 * num), "{q:?} area {a} numeric {num}");
        }
        // Closed forms.
        let c = Cone::new(2.0, 1.0, 360.0);
        assert!(close(c.area() as f64, PI * 5f64.sqrt(), 1e-5));
        let cyl = Hyperboloid::new([1.0, 0.0, 0.0], [1.0, 0.0, 3.0], 180.0);
        assert!(close(cyl.area() as f64, 3.0 * PI, 1e-5));
        // The default hyperboloid is a cone of slant height √3 and radius √2.
        let hc = Hyperboloid::new([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], 360.0);
        assert!(close(
            hc.area() as f64,
            PI * 2f64.sqrt() * 3f64.sqrt(),
            1e-5
        ));
    }

    #[test]
    fn bounds_contain_surface() {
        let mut rng = Rng(9);
        for q in shapes() {
            let (lo, hi) = q.bounds();
            for _ in 0..500 {
                let (p, _) = q.point(rng.next(), rng.next());
                for k in 0..3 {
                    assert!(p[k] >= lo[k] as f64 - 1e-6 && p[k] <= hi[k] as f64 + 1e-6);
                }
            }
        }
    }

    #[test]
    fn area_sampling_is_uniform() {
        let mut rng = Rng(21);
        const NU: usize = 8;
        const NV: usize = 12;
        const N: usize = 60_000;
        for q in swept_shapes() {
            let area = q.area() as f64;
            let mut hist = [[0usize; NV]; NU];
            for _ in 0..N {
                let u = [rng.next() as f32, rng.next() as f32];
                let (p, n, pdf) = q.sample_area(u).unwrap();
                assert!(close(pdf as f64, 1.0 / area, 1e-6 / area));
                let p = v3(p);
                let (grad, res) = q.implicit(p);
                assert!(res.abs() < 1e-6, "{q:?} residual {res}");
                let (su, sv, phi) = q.uv_of(p);
                assert!((-1e-6..=1.0 + 1e-6).contains(&su), "{q:?} u {su}");
                assert!((-1e-6..=1.0 + 1e-6).contains(&sv), "{q:?} v {sv}");
                let (_, dpdu, dpdv, _, _) = q.geometry(p, phi);
                let c = normalize(cross(v3(dpdu), v3(dpdv))).unwrap();
                assert!(dot(c, v3(n)) > 1.0 - 1e-5, "{q:?}");
                assert!(dot(grad, v3(n)).abs() > 1.0 - 1e-5, "{q:?}");
                let i = ((su * NU as f64) as usize).min(NU - 1);
                let j = ((sv * NV as f64) as usize).min(NV - 1);
                hist[i][j] += 1;
            }
            let mut chi2 = 0.0;
            for (i, row) in hist.iter().enumerate() {
                for (j, &count) in row.iter().enumerate() {
                    let (u0, u1) = (i as f64 / NU as f64, (i + 1) as f64 / NU as f64);
                    let (v0, v1) = (j as f64 / NV as f64, (j + 1) as f64 / NV as f64);
                    let expected = N as f64 * integrate(&q, u0, u1, v0, v1, 2, 200) / area;
                    chi2 += (count as f64 - expected).powi(2) / expected;
                }
            }
            // 95 degrees of freedom: mean 95, standard deviation ≈ 13.8.
            assert!(chi2 < 170.0, "{q:?}: chi² = {chi2}");
        }
    }

    #[test]
    fn fast_asinh_is_accurate() {
        for &x in &[
            0.0,
            1e-300,
            1e-10,
            1e-3,
            0.5,
            1.0,
            3.0,
            1e5,
            1e20,
            1e200,
            f64::MAX,
        ] {
            for x in [x, -x] {
                let (a, b) = (fast_asinh(x), x.asinh());
                assert!(
                    (a - b).abs() <= 4.0 * f64::EPSILON * b.abs(),
                    "{x}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn inverse_cdf_is_accurate() {
        for xi in [1e-9, 0.01, 0.3, 0.5, 0.77, 0.999_999] {
            let v = invert_cdf(xi, |v| v * (2.0 - v), |v| 2.0 * (1.0 - v));
            assert!(close(v * (2.0 - v), xi, 1e-13));
        }
        assert_eq!(invert_cdf(0.0, |v| v, |_| 1.0), 0.0);
        assert_eq!(invert_cdf(1.0, |v| v, |_| 1.0), 1.0);
        // A CDF with a zero density somewhere still converges (bisection fallback).
        let v = invert_cdf(0.5, |v| v * v * v, |v| 3.0 * v * v);
        assert!(close(v, 0.5f64.cbrt(), 1e-12));
    }

    #[test]
    fn degenerate_input_never_panics() {
        let nan = f32::NAN;
        let bad = [
            Q::C(Cone::new(0.0, 1.0, 360.0)),
            Q::C(Cone::new(1.0, -1.0, 360.0)),
            Q::C(Cone::new(nan, 1.0, 360.0)),
            Q::C(Cone::new(1.0, 1.0, 0.0)),
            Q::P(Paraboloid::new(1.0, 1.0, 1.0, 360.0)),
            Q::P(Paraboloid::new(0.0, 0.0, 1.0, 360.0)),
            Q::P(Paraboloid::new(1.0, -2.0, -1.0, 360.0)),
            Q::P(Paraboloid::new(1.0, 0.0, nan, nan)),
            Q::H(Hyperboloid::new([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 360.0)),
            Q::H(Hyperboloid::new([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 360.0)),
            Q::H(Hyperboloid::new([nan, 0.0, 0.0], [1.0, 0.0, 1.0], 360.0)),
            Q::H(Hyperboloid::new([1.0, 0.0, 0.0], [1.0, 0.0, 1.0], -10.0)),
        ];
        for q in bad {
            for (o, d) in [
                ([0.0, 0.0, -1.0], [0.0, 0.0, 1.0]),
                ([0.5, 0.0, -1.0], [0.0, 0.0, 1.0]),
                ([-3.0, 0.0, 0.5], [1.0, 0.0, 0.0]),
            ] {
                assert!(q.intersect(o, d, 10.0).is_none(), "{q:?}");
            }
            assert_eq!(q.area(), 0.0, "{q:?}");
            assert!(q.sample_area([0.5, 0.5]).is_none(), "{q:?}");
            let _ = q.geometry([0.0, 0.0, 0.0], 0.0);
            let _ = q.bounds();
        }
        // Degenerate rays against good shapes.
        for q in shapes() {
            for (o, d, t) in [
                ([0.0, 0.0, 0.5], [0.0, 0.0, 0.0], 10.0),
                ([f64::NAN, 0.0, 0.5], [1.0, 0.0, 0.0], 10.0),
                ([-3.0, 0.0, 0.5], [f64::INFINITY, 0.0, 0.0], 10.0),
                ([-3.0, 0.0, 0.5], [1.0, 0.0, 0.0], f64::NAN),
                ([-3.0, 0.0, 0.5], [1.0, 0.0, 0.0], -1.0),
                ([1e300, 1e300, 1e300], [-1.0, -1.0, -1.0], f64::INFINITY),
            ] {
                if let Some(h) = q.intersect(o, d, t) {
                    assert!(h.t.is_finite() && h.p.iter().all(|c| c.is_finite()));
                }
            }
            // Out-of-range samples are clamped.
            for u in [[-1.0, 2.0], [nan, nan], [1.0, 1.0], [0.0, 0.0]] {
                if let Some((p, n, pdf)) = q.sample_area(u) {
                    assert!(p.iter().chain(n.iter()).all(|c| c.is_finite()) && pdf > 0.0);
                }
            }
            // Geometry at the parameterisation's singular points stays finite.
            for v in [0.0, 1.0] {
                let (p, phi) = q.point(0.3, v);
                let (uv, a, b, c, d) = q.geometry(p, phi);
                assert!(uv
                    .iter()
                    .chain(a.iter())
                    .chain(b.iter())
                    .chain(c.iter())
                    .chain(d.iter())
                    .all(|x| x.is_finite()));
            }
        }
    }
}
