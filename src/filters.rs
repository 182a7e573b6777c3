//! Pixel reconstruction filters as used by pbrt-v3 scene files
//! (`PixelFilter "box" | "triangle" | "gaussian" | "mitchell" | "sinc"`),
//! plus filter importance sampling for the film.
//!
//! The filter formulas follow the published description in *Physically Based
//! Rendering*, 3rd edition, section 7.8, and Mitchell & Netravali,
//! "Reconstruction Filters in Computer Graphics" (SIGGRAPH 1988). All filters
//! are separable: `f(x, y) = f_x(x) · f_y(y)`.
//!
//! Filter importance sampling (as in pbrt-v4) replaces splatting a sample into
//! all pixels within the filter radius: the film sample position is offset by
//! a random vector drawn with density proportional to `|f|`, and the sample is
//! weighted by `f / pdf`. [`FilterSampler`] implements this:
//!
//! * box, triangle: analytic inversion of the 1D CDFs;
//! * gaussian: exact inversion of the 1D CDF (which involves `erf`) by
//!   safeguarded Newton iteration, started from a small precomputed table;
//! * mitchell, sinc: a precomputed separable piecewise-constant table of `|f|`
//!   (32 cells per unit of radius along each axis).
//!
//! For box, triangle and gaussian the density is exactly proportional to `f`,
//! so the weight is the constant `∫f`. For mitchell and sinc the weight
//! `f / pdf` varies and is negative where `f` is negative.
//!
//! Only `std` is used. The per-sample functions ([`Filter::evaluate`],
//! [`FilterSampler::sample`], [`FilterSampler::pdf`]) never allocate and never
//! panic, whatever their input.

use std::f64::consts::{FRAC_2_SQRT_PI, PI};

/// Smallest accepted filter radius (pixels); smaller values are clamped up.
const MIN_RADIUS: f32 = 1e-3;
/// Largest accepted filter radius (pixels); larger values are clamped down.
const MAX_RADIUS: f32 = 256.0;
/// Accepted range of the gaussian falloff `alpha`.
const ALPHA_RANGE: (f32, f32) = (1e-4, 1e4);
/// Accepted range of the Mitchell–Netravali `B` and `C` parameters.
const BC_RANGE: (f32, f32) = (-1e3, 1e3);
/// Accepted range of the Lanczos `tau` parameter.
const TAU_RANGE: (f32, f32) = (1e-2, 1e3);

/// Cells per unit of radius (per axis) of the tabulated |f| distribution.
const TABLE_CELLS_PER_UNIT: f32 = 32.0;
/// Minimum number of cells per axis of the tabulated distribution.
const TABLE_MIN_CELLS: usize = 16;
/// Sub-samples per cell used to average |f| when building the table.
const TABLE_SUBSAMPLES: usize = 8;
/// Number of intervals of the gaussian half-CDF bracketing table.
const GAUSS_NODES: usize = 64;
/// Largest `u` accepted by the sampling routines (the largest `f32` below 1).
const ONE_MINUS_EPSILON: f64 = 1.0 - f32::EPSILON as f64 / 2.0;

/// A pbrt-v3 pixel reconstruction filter.
///
/// All radii are *half*-widths in pixels, one per image axis. The support of
/// every filter is the rectangle `[-radius[0], radius[0]] × [-radius[1],
/// radius[1]]`.
///
/// Prefer [`Filter::new`], which applies pbrt-v3 defaults, sanitises the
/// parameters and fills in the derived fields (`exp`, `inv_radius`). Variants
/// built by hand are evaluated as given (never panicking, but possibly
/// returning NaN for nonsensical fields); [`FilterSampler::new`] sanitises
/// them.
#[derive(Clone, Debug, PartialEq)]
pub enum Filter {
    /// Box filter: 1 inside the support, 0 outside.
    Box {
        /// Half-width along x and y.
        radius: [f32; 2],
    },
    /// Triangle (tent) filter: `max(0, r_x − |x|) · max(0, r_y − |y|)`.
    Triangle {
        /// Half-width along x and y.
        radius: [f32; 2],
    },
    /// Truncated gaussian: `max(0, e^{-αx²} − e^{-αr_x²}) · (same for y)`.
    Gaussian {
        /// Half-width along x and y.
        radius: [f32; 2],
        /// Falloff rate α.
        alpha: f32,
        /// Precomputed `e^{-α r²}` per axis (the value subtracted so that the
        /// filter reaches zero at the radius).
        exp: [f32; 2],
    },
    /// Mitchell–Netravali cubic, separable, evaluated on `2|x| / r` so that
    /// the cubic's support `[-2, 2]` maps onto the filter radius.
    Mitchell {
        /// Half-width along x and y.
        radius: [f32; 2],
        /// Precomputed `1 / radius` per axis.
        inv_radius: [f32; 2],
        /// The `B` parameter of the Mitchell–Netravali family.
        b: f32,
        /// The `C` parameter of the Mitchell–Netravali family.
        c: f32,
    },
    /// Lanczos-windowed sinc, separable: `sinc(x) · sinc(x / τ)` for
    /// `|x| ≤ r`, 0 beyond, with `sinc(x) = sin(πx) / (πx)`.
    LanczosSinc {
        /// Half-width along x and y.
        radius: [f32; 2],
        /// Number of sinc cycles covered by the window (τ).
        tau: f32,
    },
}

/// `Some(finite value)` clamped into `[lo, hi]`; `None`/NaN/±∞ → `default`.
fn sanitise(v: Option<f32>, default: f32, lo: f32, hi: f32) -> f32 {
    match v {
        Some(x) if x.is_finite() => x.clamp(lo, hi),
        _ => default,
    }
}

fn sanitise_radius(r: [f32; 2], default: f32) -> [f32; 2] {
    r.map(|v| sanitise(Some(v), default, MIN_RADIUS, MAX_RADIUS))
}

/// `sin(πx) / (πx)`, 1 at 0.
fn sinc(x: f64) -> f64 {
    let px = PI * x;
    if px.abs() < 1e-5 {
        1.0 - px * px / 6.0
    } else {
        px.sin() / px
    }
}

/// The 1D Mitchell–Netravali cubic `k(t)`, `t ≥ 0`, support `[0, 2]`.
fn mitchell_1d(t: f64, b: f64, c: f64) -> f64 {
    // `t >= 2` or NaN → 0.
    if t.partial_cmp(&2.0) != Some(std::cmp::Ordering::Less) {
        0.0
    } else if t > 1.0 {
        ((-b - 6.0 * c) * t * t * t
            + (6.0 * b + 30.0 * c) * t * t
            + (-12.0 * b - 48.0 * c) * t
            + (8.0 * b + 24.0 * c))
            / 6.0
    } else {
        ((12.0 - 9.0 * b - 6.0 * c) * t * t * t
            + (-18.0 + 12.0 * b + 6.0 * c) * t * t
            + (6.0 - 2.0 * b))
            / 6.0
    }
}

/// The truncated gaussian `max(0, e^{-αx²} − e_r)` with `e_r ≈ e^{-αr²}`,
/// evaluated without cancellation near the radius.
fn gaussian_1d(ax: f64, r: f64, alpha: f64, e_r: f64) -> f64 {
    let s = alpha * (r - ax) * (r + ax);
    let v = if s < 1.0 {
        // e^{-αx²} − e^{-αr²} = e^{-αr²} (e^{α(r²−x²)} − 1)
        e_r * s.exp_m1()
    } else {
        (-alpha * ax * ax).exp() - e_r
    };
    v.max(0.0)
}

/// `RECIP_ODD[i] = 1 / (2i + 3)`, so the series below multiply instead of
/// divide (keeps the division latency out of their dependency chains).
const RECIP_ODD: [f64; 64] = {
    let mut t = [0.0; 64];
    let mut i = 0;
    while i < 64 {
        t[i] = 1.0 / (2 * i + 3) as f64;
        i += 1;
    }
    t
};

/// `erf(z)` for `z ≥ 0` (NaN → 0), absolute error about 1e-16.
fn erf_nonneg(z: f64) -> f64 {
    if z.is_nan() || z <= 0.0 {
        0.0
    } else if z < 2.5 {
        // erf z = 2/√π e^{-z²} Σ_{n≥0} 2ⁿ z^{2n+1} / (1·3·…·(2n+1)):
        // all terms positive, so no cancellation; ≤ 40 terms for z < 2.5.
        let two_z2 = 2.0 * z * z;
        let mut term = z;
        let mut sum = z;
        for &r in RECIP_ODD.iter() {
            term *= two_z2 * r;
            sum += term;
            if term <= sum * 1e-17 {
                break;
            }
        }
        FRAC_2_SQRT_PI * (-z * z).exp() * sum
    } else if z < 6.0 {
        1.0 - erfc_large(z)
    } else {
        // erfc(6) ≈ 2e-17: erf rounds to 1.
        1.0
    }
}

/// `erfc(z)` for `z ≥ 2.5` by the continued fraction
/// `erfc z = e^{-z²}/√π · 1/(z + (1/2)/(z + (2/2)/(z + (3/2)/(z + …))))`,
/// truncated after 24 partial fractions (relative error < 1e-12 at 2.5,
/// far smaller beyond) and evaluated by the forward continuant recurrence.
fn erfc_large(z: f64) -> f64 {
    // T = A_n / B_n with A_k = z A_{k−1} + (k/2) A_{k−2}, likewise B.
    let (mut a_prev, mut a) = (1.0, z);
    let (mut b_prev, mut b) = (0.0, 1.0);
    for k in 1..=24 {
        let c = k as f64 * 0.5;
        let a_next = z * a + c * a_prev;
        let b_next = z * b + c * b_prev;
        (a_prev, a, b_prev, b) = (a, a_next, b, b_next);
    }
    (-z * z).exp() * b / (PI.sqrt() * a)
}

impl Filter {
    /// Builds a filter from a pbrt-v3 `PixelFilter` name and its parameters.
    ///
    /// Names and defaults follow pbrt-v3: `"box"` (xwidth, ywidth 0.5),
    /// `"triangle"` (2), `"gaussian"` (2, alpha 2), `"mitchell"` (2, B 1/3,
    /// C 1/3), `"sinc"` (4, tau 3). Names are matched exactly (case
    /// sensitive, as pbrt-v3 does). Returns `None` for an unknown name.
    ///
    /// As in pbrt-v3, `xwidth`/`ywidth` are the filter **radius** (half-width)
    /// along x/y, not the full width. Parameters that do not apply to the
    /// named filter are ignored.
    ///
    /// Sanitising: a parameter that is `None`, NaN or infinite takes its
    /// default; finite values are clamped into a valid range: widths into
    /// `[0.001, 256]`, alpha into `[1e-4, 1e4]`, B and C into `[-1000, 1000]`,
    /// tau into `[0.01, 1000]`.
    pub fn new(
        name: &str,
        xwidth: Option<f32>,
        ywidth: Option<f32>,
        alpha: Option<f32>,
        b: Option<f32>,
        c: Option<f32>,
        tau: Option<f32>,
    ) -> Option<Filter> {
        let default_radius = match name {
            "box" => 0.5,
            "triangle" | "gaussian" | "mitchell" => 2.0,
            "sinc" => 4.0,
            _ => return None,
        };
        let radius = [
            sanitise(xwidth, default_radius, MIN_RADIUS, MAX_RADIUS),
            sanitise(ywidth, default_radius, MIN_RADIUS, MAX_RADIUS),
        ];
        let filter = match name {
            "box" => Filter::Box { radius },
            "triangle" => Filter::Triangle { radius },
            "gaussian" => {
                Self::gaussian(radius, sanitise(alpha, 2.0, ALPHA_RANGE.0, ALPHA_RANGE.1))
            }
            "mitchell" => Self::mitchell(
                radius,
                sanitise(b, 1.0 / 3.0, BC_RANGE.0, BC_RANGE.1),
                sanitise(c, 1.0 / 3.0, BC_RANGE.0, BC_RANGE.1),
            ),
            _ => Filter::LanczosSinc {
                radius,
                tau: sanitise(tau, 3.0, TAU_RANGE.0, TAU_RANGE.1),
            },
        };
        Some(filter)
    }

    fn gaussian(radius: [f32; 2], alpha: f32) -> Filter {
        let exp = radius.map(|r| (-(alpha as f64) * (r as f64) * (r as f64)).exp() as f32);
        Filter::Gaussian { radius, alpha, exp }
    }

    fn mitchell(radius: [f32; 2], b: f32, c: f32) -> Filter {
        let inv_radius = radius.map(|r| 1.0 / r);
        Filter::Mitchell {
            radius,
            inv_radius,
            b,
            c,
        }
    }

    /// A copy with every field clamped into its valid range (non-finite
    /// values take the pbrt-v3 default) and derived fields recomputed.
    fn sanitised(&self) -> Filter {
        match *self {
            Filter::Box { radius } => Filter::Box {
                radius: sanitise_radius(radius, 0.5),
            },
            Filter::Triangle { radius } => Filter::Triangle {
                radius: sanitise_radius(radius, 2.0),
            },
            Filter::Gaussian { radius, alpha, .. } => Self::gaussian(
                sanitise_radius(radius, 2.0),
                sanitise(Some(alpha), 2.0, ALPHA_RANGE.0, ALPHA_RANGE.1),
            ),
            Filter::Mitchell { radius, b, c, .. } => Self::mitchell(
                sanitise_radius(radius, 2.0),
                sanitise(Some(b), 1.0 / 3.0, BC_RANGE.0, BC_RANGE.1),
                sanitise(Some(c), 1.0 / 3.0, BC_RANGE.0, BC_RANGE.1),
            ),
            Filter::LanczosSinc { radius, tau } => Filter::LanczosSinc {
                radius: sanitise_radius(radius, 4.0),
                tau: sanitise(Some(tau), 3.0, TAU_RANGE.0, TAU_RANGE.1),
            },
        }
    }

    /// The filter radius (half-width in pixels) along x and y.
    pub fn radius(&self) -> [f32; 2] {
        match *self {
            Filter::Box { radius }
            | Filter::Triangle { radius }
            | Filter::Gaussian { radius, .. }
            | Filter::Mitchell { radius, .. }
            | Filter::LanczosSinc { radius, .. } => radius,
        }
    }

    /// The 1D factor of the separable filter along `axis` (0 = x, 1 = y) at
    /// offset `x`; 0 outside `[-r, r]` and for NaN.
    fn eval_1d(&self, axis: usize, x: f64) -> f64 {
        let axis = axis.min(1);
        let r = self.radius()[axis] as f64;
        let ax = x.abs();
        if ax.is_nan() || ax > r || r.is_nan() {
            return 0.0;
        }
        match *self {
            Filter::Box { .. } => 1.0,
            Filter::Triangle { .. } => (r - ax).max(0.0),
            Filter::Gaussian { alpha, exp, .. } => {
                gaussian_1d(ax, r, alpha as f64, exp[axis] as f64)
            }
            Filter::Mitchell {
                inv_radius, b, c, ..
            } => mitchell_1d(2.0 * ax * inv_radius[axis] as f64, b as f64, c as f64),
            Filter::LanczosSinc { tau, .. } => sinc(x) * sinc(x / tau as f64),
        }
    }

    /// Filter value at offset `p` from the pixel sample centre.
    ///
    /// pbrt-v3 formulas, all separable (`f(p) = f_x(p.x) · f_y(p.y)`):
    /// * box: 1 inside the support;
    /// * triangle: `max(0, r − |x|)`;
    /// * gaussian: `max(0, e^{-αx²} − e^{-αr²})` (evaluated in a form that
    ///   avoids cancellation near the radius);
    /// * mitchell: the 1D Mitchell–Netravali cubic on `2|x| / r`;
    /// * sinc: `sinc(x) · sinc(x / τ)` (Lanczos window).
    ///
    /// Every filter returns 0 outside `[-r_x, r_x] × [-r_y, r_y]` (pbrt-v3
    /// leaves this to the caller) and for non-finite `p`. Computed in `f64`
    /// internally; never panics and never allocates.
    pub fn evaluate(&self, p: [f32; 2]) -> f32 {
        (self.eval_1d(0, p[0] as f64) * self.eval_1d(1, p[1] as f64)) as f32
    }
}

/// Exact sampler for one axis of the truncated gaussian.
///
/// The density is proportional to `g(x) = e^{-αx²} − e^{-αr²}` on `[-r, r]`.
/// With `H(s) = ∫₀ˢ g = √π/(2√α) erf(√α s) − e^{-αr²} s`, a sample solves
/// `H(|x|) = w H(r)` by safeguarded Newton iteration, bracketed by a small
/// table of `H`.
#[derive(Clone, Debug)]
struct GaussianAxis {
    radius: f64,
    alpha: f64,
    exp_r: f64,
    /// Table abscissae, increasing from 0 to `radius`.
    node_s: Vec<f64>,
    /// `H` at `node_s`; the last entry is `H(r)`.
    node_h: Vec<f64>,
}

impl GaussianAxis {
    fn new(radius: f32, alpha: f32) -> GaussianAxis {
        let radius = radius as f64;
        let alpha = alpha as f64;
        let mut axis = GaussianAxis {
            radius,
            alpha,
            exp_r: (-alpha * radius * radius).exp(),
            node_s: Vec::new(),
            node_h: Vec::new(),
        };
        // Nodes cover [0, s_max] uniformly, s_max = min(r, 7/√α): beyond
        // 7/√α the remaining mass (≈ erfc(7) ≈ 4e-23) is below f64
        // resolution, so targets essentially never land there.
        let s_max = radius.min(7.0 / alpha.sqrt());
        let mut node_s: Vec<f64> = (0..=GAUSS_NODES)
            .map(|k| s_max * k as f64 / GAUSS_NODES as f64)
            .collect();
        if s_max < radius {
            node_s.push(radius);
        }
        if let Some(last) = node_s.last_mut() {
            *last = radius;
        }
        axis.node_h = node_s.iter().map(|&s| axis.h(s)).collect();
        axis.node_s = node_s;
        axis
    }

    /// `H(s) = ∫₀ˢ g`, `0 ≤ s ≤ r`.
    fn h(&self, s: f64) -> f64 {
        let a = self.alpha;
        let r2 = self.radius * self.radius;
        if a * r2 <= 1.0 {
            // Small αr²: the erf form cancels badly, so integrate the power
            // series g(t) = Σ_{k≥1} (−α)^k/k! (t^{2k} − r^{2k}) term by term:
            // H(s) = Σ_{k≥1} (−α)^k/k! (s^{2k+1}/(2k+1) − r^{2k} s).
            let s2 = s * s;
            let (mut c, mut ps, mut rs) = (1.0, s, s);
            let mut sum = 0.0;
            for (k, &recip) in (1..=40).zip(RECIP_ODD.iter()) {
                c *= -a / k as f64;
                ps *= s2;
                rs *= r2;
                let term = c * (ps * recip - rs);
                sum += term;
                if term.abs() <= sum.abs() * 1e-17 {
                    break;
                }
            }
            sum
        } else {
            let sa = a.sqrt();
            0.5 * PI.sqrt() / sa * erf_nonneg(sa * s) - self.exp_r * s
        }
    }

    /// `∫_{-r}^{r} g`.
    fn integral(&self) -> f64 {
        2.0 * self.node_h.last().copied().unwrap_or(0.0)
    }

    /// Maps `u ∈ [0, 1)` to an offset in `[-r, r]` with density `g / ∫g`.
    fn sample(&self, u: f64) -> f64 {
        let (sign, w) = if u < 0.5 {
            (-1.0, 1.0 - 2.0 * u)
        } else {
            (1.0, 2.0 * u - 1.0)
        };
        let n = self.node_h.len();
        let total = self.node_h.last().copied().unwrap_or(0.0);
        if n < 2 || self.node_s.len() != n || total.is_nan() || total <= 0.0 {
            return sign * w * self.radius;
        }
        let target = w.clamp(0.0, 1.0) * total;
        // Bracket from the table: node_h[k] <= target <= node_h[k + 1].
        let k = self
            .node_h
            .partition_point(|&v| v <= target)
            .saturating_sub(1)
            .min(n - 2);
        let (mut lo, mut hi) = (self.node_s[k], self.node_s[k + 1]);
        let (h_lo, h_hi) = (self.node_h[k], self.node_h[k + 1]);
        let mut s = if h_hi > h_lo {
            lo + (hi - lo) * ((target - h_lo) / (h_hi - h_lo)).clamp(0.0, 1.0)
        } else {
            0.5 * (lo + hi)
        };
        // Safeguarded Newton iteration on H(s) − target (H is increasing).
        // Newton converges quadratically, so once a Newton step moves less
        // than `step_tol` (relative to the gaussian's length scale) the
        // remaining error is far below f32 resolution and we stop.
        let scale = self.radius.min(1.0 / self.alpha.sqrt());
        let step_tol = 1e-7 * scale;
        let bracket_tol = 1e-12 * scale;
        for _ in 0..64 {
            let f = self.h(s) - target;
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo = s;
            } else {
                hi = s;
            }
            if hi - lo <= bracket_tol {
                break;
            }
            let d = gaussian_1d(s, self.radius, self.alpha, self.exp_r);
            let newton = s - f / d;
            if d > 0.0 && newton > lo && newton < hi {
                let moved = (newton - s).abs();
                s = newton;
                if moved <= step_tol {
                    break;
                }
            } else {
                s = 0.5 * (lo + hi);
            }
        }
        sign * s.clamp(0.0, self.radius)
    }
}

/// Piecewise-constant distribution over `[-r, r]` with `n` equal cells.
#[derive(Clone, Debug)]
struct Tabulated1D {
    radius: f64,
    /// Non-negative cell values (average |f| over each cell).
    values: Vec<f64>,
    /// Normalised CDF, `n + 1` entries from 0 to 1.
    cdf: Vec<f64>,
    /// `Σ values · cell width`, so that the density in cell `i` is
    /// `values[i] / norm`.
    norm: f64,
}

impl Tabulated1D {
    fn new(radius: f32, f: impl Fn(f64) -> f64) -> Tabulated1D {
        let radius = radius as f64;
        let n = ((TABLE_CELLS_PER_UNIT as f64 * radius).ceil() as usize).max(TABLE_MIN_CELLS);
        let dx = 2.0 * radius / n as f64;
        let mut values: Vec<f64> = (0..n)
            .map(|i| {
                let x0 = -radius + i as f64 * dx;
                let sum: f64 = (0..TABLE_SUBSAMPLES)
                    .map(|j| f(x0 + (j as f64 + 0.5) * dx / TABLE_SUBSAMPLES as f64).abs())
                    .sum();
                let avg = sum / TABLE_SUBSAMPLES as f64;
                if avg.is_finite() {
                    avg
                } else {
                    0.0
                }
            })
            .collect();
        let mut total: f64 = values.iter().sum::<f64>() * dx;
        if !(total > 0.0 && total.is_finite()) {
            // Degenerate filter: fall back to a uniform distribution.
            values.iter_mut().for_each(|v| *v = 1.0);
            total = 2.0 * radius;
        }
        let mut cdf = Vec::with_capacity(n + 1);
        let mut acc = 0.0;
        cdf.push(0.0);
        for v in &values {
            acc += v * dx;
            cdf.push((acc / total).min(1.0));
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        Tabulated1D {
            radius,
            values,
            cdf,
            norm: total,
        }
    }

    /// Maps `u ∈ [0, 1)` to `(offset, pdf)`.
    fn sample(&self, u: f64) -> (f64, f64) {
        let n = self.values.len();
        if n == 0 || self.cdf.len() != n + 1 {
            return (self.radius * (2.0 * u - 1.0), 0.0);
        }
        let i = self
            .cdf
            .partition_point(|&c| c <= u)
            .saturating_sub(1)
            .min(n - 1);
        let (c0, c1) = (self.cdf[i], self.cdf[i + 1]);
        let t = if c1 > c0 {
            ((u - c0) / (c1 - c0)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let dx = 2.0 * self.radius / n as f64;
        let x = (-self.radius + (i as f64 + t) * dx).clamp(-self.radius, self.radius);
        (x, self.values[i] / self.norm)
    }

    fn pdf(&self, x: f64) -> f64 {
        let n = self.values.len();
        if n == 0 || x.is_nan() || x.abs() > self.radius {
            return 0.0;
        }
        let dx = 2.0 * self.radius / n as f64;
        let i = (((x + self.radius) / dx) as usize).min(n - 1);
        self.values[i] / self.norm
    }
}

#[derive(Clone, Debug)]
enum Method {
    Box,
    Triangle,
    Gaussian([GaussianAxis; 2]),
    Tabulated([Tabulated1D; 2]),
}

/// Filter importance sampler: draws film-sample offsets with density
/// proportional to `|f|` and returns the matching weight `f / pdf`.
///
/// Construction precomputes the tables (allocating); [`sample`](Self::sample)
/// and [`pdf`](Self::pdf) do not allocate.
#[derive(Clone, Debug)]
pub struct FilterSampler {
    filter: Filter,
    integral: f64,
    method: Method,
}

/// Clamps `u` into `[0, 1)`; NaN → 0.
fn clamp_u(u: f32) -> f64 {
    let u = u as f64;
    if u > 0.0 {
        u.min(ONE_MINUS_EPSILON)
    } else {
        0.0
    }
}

/// Inverse CDF of the tent density `(r − |x|) / r²` on `[-r, r]`.
fn sample_tent(u: f64, r: f64) -> f64 {
    if u < 0.5 {
        -r + r * (2.0 * u).sqrt()
    } else {
        r - r * (2.0 - 2.0 * u).sqrt()
    }
}

impl FilterSampler {
    /// Builds the sampler for `filter`.
    ///
    /// The filter is first sanitised exactly as [`Filter::new`] would (fields
    /// clamped into range, non-finite fields replaced by pbrt-v3 defaults,
    /// derived fields `exp` / `inv_radius` recomputed); [`filter`](Self::filter)
    /// returns the sanitised copy. For mitchell and sinc a separable table of
    /// `|f|` with 32 cells per unit of radius (at least 16) along each axis is
    /// built.
    pub fn new(filter: Filter) -> FilterSampler {
        let filter = filter.sanitised();
        let [rx, ry] = filter.radius();
        let (method, integral) = match filter {
            Filter::Box { .. } => (Method::Box, 4.0 * rx as f64 * ry as f64),
            Filter::Triangle { .. } => (
                Method::Triangle,
                (rx as f64 * rx as f64) * (ry as f64 * ry as f64),
            ),
            Filter::Gaussian { alpha, .. } => {
                let axes = [GaussianAxis::new(rx, alpha), GaussianAxis::new(ry, alpha)];
                let integral = axes[0].integral() * axes[1].integral();
                (Method::Gaussian(axes), integral)
            }
            Filter::Mitchell { .. } | Filter::LanczosSinc { .. } => {
                let axes = [
                    Tabulated1D::new(rx, |x| filter.eval_1d(0, x)),
                    Tabulated1D::new(ry, |y| filter.eval_1d(1, y)),
                ];
                let integral = match filter {
                    // ∫_{-2}^{2} k(t) dt = 1 for every B, C, so each axis
                    // contributes r / 2.
                    Filter::Mitchell { .. } => rx as f64 * ry as f64 / 4.0,
                    _ => integrate_1d(&filter, 0) * integrate_1d(&filter, 1),
                };
                (Method::Tabulated(axes), integral)
            }
        };
        FilterSampler {
            filter,
            integral,
            method,
        }
    }

    /// The (sanitised) filter being sampled.
    pub fn filter(&self) -> &Filter {
        &self.filter
    }

    /// Samples an offset from the pixel sample centre, returning
    /// `(offset, weight)` with `weight = f(offset) / pdf(offset)`.
    ///
    /// `u` should be uniform in `[0, 1)²`; components are clamped into that
    /// range (NaN → 0). The offset always lies inside the support. For box,
    /// triangle and gaussian the density is exactly proportional to `f`, so
    /// the weight is the constant [`integral`](Self::integral). For mitchell
    /// and sinc the weight varies, has the sign of `f(offset)`, and its
    /// expectation is the integral. Never allocates or panics.
    pub fn sample(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (u0, u1) = (clamp_u(u[0]), clamp_u(u[1]));
        let [rx, ry] = self.filter.radius().map(|r| r as f64);
        match &self.method {
            Method::Box => (
                [
                    (rx * (2.0 * u0 - 1.0)) as f32,
                    (ry * (2.0 * u1 - 1.0)) as f32,
                ],
                self.integral as f32,
            ),
            Method::Triangle => (
                [sample_tent(u0, rx) as f32, sample_tent(u1, ry) as f32],
                self.integral as f32,
            ),
            Method::Gaussian(axes) => (
                [axes[0].sample(u0) as f32, axes[1].sample(u1) as f32],
                self.integral as f32,
            ),
            Method::Tabulated(axes) => {
                let (x, px) = axes[0].sample(u0);
                let (y, py) = axes[1].sample(u1);
                let p = [x as f32, y as f32];
                let pdf = px * py;
                let w = if pdf > 0.0 {
                    self.filter.evaluate(p) as f64 / pdf
                } else {
                    0.0
                };
                (p, w as f32)
            }
        }
    }

    /// Probability density (with respect to area) of [`sample`](Self::sample)
    /// producing offset `p`; 0 outside the support and for non-finite `p`.
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        let [rx, ry] = self.filter.radius().map(|r| r as f64);
        let (x, y) = (p[0] as f64, p[1] as f64);
        if !(x.abs() <= rx && y.abs() <= ry) {
            return 0.0;
        }
        let pdf = match &self.method {
            Method::Box => 1.0 / (4.0 * rx * ry),
            Method::Triangle => ((rx - x.abs()) / (rx * rx)) * ((ry - y.abs()) / (ry * ry)),
            Method::Gaussian(_) => {
                if self.integral > 0.0 {
                    self.filter.eval_1d(0, x) * self.filter.eval_1d(1, y) / self.integral
                } else {
                    0.0
                }
            }
            Method::Tabulated(axes) => axes[0].pdf(x) * axes[1].pdf(y),
        };
        pdf as f32
    }

    /// `∫ f` over the support (exact for box, triangle and mitchell, via
    /// `erf` (or a power series) for gaussian, by high-order Gauss–Legendre
    /// quadrature for sinc).
    pub fn integral(&self) -> f32 {
        self.integral as f32
    }
}

/// `∫_{-r}^{r}` of the 1D factor along `axis`, composite 4-point
/// Gauss–Legendre on `[0, r]` (the factor is even).
fn integrate_1d(filter: &Filter, axis: usize) -> f64 {
    const NODES: [f64; 2] = [0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
    const WEIGHTS: [f64; 2] = [0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
    let r = filter.radius()[axis.min(1)] as f64;
    let panels = ((64.0 * r).ceil() as usize).max(256);
    let h = r / panels as f64;
    let mut sum = 0.0;
    for i in 0..panels {
        let mid = (i as f64 + 0.5) * h;
        for (n, w) in NODES.iter().zip(WEIGHTS.iter()) {
            let d = 0.5 * h * n;
            sum += w * (filter.eval_1d(axis, mid - d) + filter.eval_1d(axis, mid + d));
        }
    }
    2.0 * sum * 0.5 * h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64, for reproducible test randomness.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }

        fn uniform(&mut self) -> f32 {
            (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
        }

        fn u2(&mut self) -> [f32; 2] {
            [self.uniform(), self.uniform()]
        }
    }

    fn defaults() -> Vec<Filter> {
        ["box", "triangle", "gaussian", "mitchell", "sinc"]
            .iter()
            .map(|n| Filter::new(n, None, None, None, None, None, None).unwrap())
            .collect()
    }

    /// Defaults plus anisotropic / non-default parameter sets.
    fn all_filters() -> Vec<Filter> {
        let mut v = defaults();
        let f = |n, x, y, a, b, c, t| Filter::new(n, x, y, a, b, c, t).unwrap();
        v.push(f("box", Some(1.5), Some(0.75), None, None, None, None));
        v.push(f("triangle", Some(1.0), Some(2.5), None, None, None, None));
        v.push(f(
            "gaussian",
            Some(1.5),
            Some(3.0),
            Some(4.0),
            None,
            None,
            None,
        ));
        v.push(f(
            "gaussian",
            Some(1.0),
            Some(1.0),
            Some(0.1),
            None,
            None,
            None,
        ));
        // Catmull-Rom (B = 0, C = 1/2), anisotropic.
        v.push(f(
            "mitchell",
            Some(1.5),
            Some(2.5),
            None,
            Some(0.0),
            Some(0.5),
            None,
        ));
        v.push(f("sinc", Some(3.0), Some(2.0), None, None, None, Some(2.0)));
        // Narrow gaussian: the bracketing table stops short of the radius.
        v.push(f(
            "gaussian",
            Some(2.0),
            Some(2.0),
            Some(25.0),
            None,
            None,
            None,
        ));
        v
    }

    use crate::testutil::{gamma_q, ln_gamma};

    /// Upper tail probability of the chi-square distribution.
    fn chi_square_p_value(chi2: f64, dof: usize) -> f64 {
        gamma_q(0.5 * dof as f64, 0.5 * chi2)
    }

    #[test]
    fn special_functions() {
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs().max(1e-300);
        // erf reference values.
        assert!(close(erf_nonneg(0.5), 0.520_499_877_813_046_5, 1e-14));
        assert!(close(erf_nonneg(1.0), 0.842_700_792_949_714_9, 1e-14));
        assert!(close(erf_nonneg(2.0), 0.995_322_265_018_952_7, 1e-14));
        assert!(close(
            1.0 - erf_nonneg(2.9999),
            2.210_442_648_220_567_5e-5,
            1e-9
        ));
        assert!(close(erfc_large(3.0), 2.209_049_699_858_544e-5, 1e-12));
        assert!(close(erfc_large(5.0), 1.537_459_794_428_035e-12, 1e-12));
        assert_eq!(erf_nonneg(0.0), 0.0);
        assert_eq!(erf_nonneg(f64::NAN), 0.0);
        assert_eq!(erf_nonneg(50.0), 1.0);
        assert!(close(erfc_large(2.5), 4.069_520_174_449_59e-4, 1e-11));
        // Continuity across the series / continued-fraction switch.
        let jump =
            erf_nonneg(2.5) - erf_nonneg(2.5 - 1e-12) - 1e-12 * FRAC_2_SQRT_PI * (-6.25f64).exp();
        assert!(jump.abs() < 1e-15, "{jump}");
        // Gaussian half-CDF: the small-αr² series agrees with the erf form.
        for &(r, alpha) in &[(1.0f32, 1.0f32), (2.0, 0.25), (0.5, 3.9)] {
            let g = GaussianAxis::new(r, alpha);
            let (r, a) = (r as f64, alpha as f64);
            for &t in &[0.1, 0.5, 0.9, 1.0] {
                let s = t * r;
                let erf_form = 0.5 * PI.sqrt() / a.sqrt() * erf_nonneg(a.sqrt() * s) - g.exp_r * s;
                assert!(close(g.h(s), erf_form, 1e-12), "{r} {a} {s}");
            }
        }
        // ln Γ.
        assert!(close(ln_gamma(0.5), 0.5 * PI.ln(), 1e-13));
        assert!(close(ln_gamma(5.0), 24f64.ln(), 1e-13));
        assert!(close(ln_gamma(100.5), 361.435_540_467_777_6, 1e-13));
        // Q(1, x) = e^{-x}; Q(1/2, x) = erfc(√x).
        for &x in &[0.1, 1.0, 2.5, 10.0] {
            assert!(close(gamma_q(1.0, x), (-x).exp(), 1e-12));
        }
        assert!(close(gamma_q(0.5, 1.0), 0.157_299_207_050_285_1, 1e-12));
        assert!(close(gamma_q(0.5, 9.0), erfc_large(3.0), 1e-11));
        // Chi-square critical values.
        assert!(close(chi_square_p_value(18.307_038, 10), 0.05, 1e-6));
        // Integer a: Q(k, x) = e^{-x} Σ_{i<k} x^i / i!, on both branches.
        for &(k, x) in &[(5usize, 3.0), (5, 8.0), (200, 190.0), (200, 215.0)] {
            let (mut term, mut sum) = (1.0f64, 0.0f64);
            for i in 0..k {
                if i > 0 {
                    term *= x / i as f64;
                }
                sum += term;
            }
            assert!(close(gamma_q(k as f64, x), (-x).exp() * sum, 1e-10));
        }
        assert!(close(chi_square_p_value(3.940_299, 10), 0.95, 1e-6));
    }

    // ---- filter definitions ----

    #[test]
    fn defaults_match_pbrt_v3() {
        let n = |s| Filter::new(s, None, None, None, None, None, None);
        assert_eq!(n("box"), Some(Filter::Box { radius: [0.5, 0.5] }));
        assert_eq!(n("triangle"), Some(Filter::Triangle { radius: [2.0, 2.0] }));
        let e = (-8.0f64).exp() as f32;
        assert_eq!(
            n("gaussian"),
            Some(Filter::Gaussian {
                radius: [2.0, 2.0],
                alpha: 2.0,
                exp: [e, e]
            })
        );
        assert_eq!(
            n("mitchell"),
            Some(Filter::Mitchell {
                radius: [2.0, 2.0],
                inv_radius: [0.5, 0.5],
                b: 1.0 / 3.0,
                c: 1.0 / 3.0
            })
        );
        assert_eq!(
            n("sinc"),
            Some(Filter::LanczosSinc {
                radius: [4.0, 4.0],
                tau: 3.0
            })
        );
        assert_eq!(n("lanczos"), None);
        assert_eq!(n("Gaussian"), None);
        assert_eq!(n(""), None);
        // Widths are radii, per axis.
        let g = Filter::new(
            "gaussian",
            Some(1.5),
            Some(3.0),
            Some(4.0),
            None,
            None,
            None,
        );
        assert_eq!(g.unwrap().radius(), [1.5, 3.0]);
        // Reference values at the centre.
        let centre = |f: &Filter| f.evaluate([0.0, 0.0]);
        let d = defaults();
        assert_eq!(centre(&d[0]), 1.0);
        assert_eq!(centre(&d[1]), 4.0);
        let g0 = 1.0 - (-8.0f64).exp();
        assert!((centre(&d[2]) as f64 - g0 * g0).abs() < 1e-6);
        // Mitchell k(0) = (6 − 2B) / 6 = 8/9 for B = 1/3.
        assert!((centre(&d[3]) - 64.0 / 81.0).abs() < 1e-6);
        assert_eq!(centre(&d[4]), 1.0);
        // 1D Mitchell: k(1) = B / 6, k(2) = 0 (continuity of the cubic).
        assert!((mitchell_1d(1.0, 1.0 / 3.0, 1.0 / 3.0) - 1.0 / 18.0).abs() < 1e-12);
        assert!(mitchell_1d(2.0 - 1e-9, 1.0 / 3.0, 1.0 / 3.0).abs() < 1e-8);
    }

    #[test]
    fn parameters_are_sanitised() {
        let f = Filter::new(
            "mitchell",
            Some(f32::NAN),
            Some(-3.0),
            None,
            Some(f32::INFINITY),
            Some(1e30),
            None,
        )
        .unwrap();
        assert_eq!(
            f,
            Filter::Mitchell {
                radius: [2.0, MIN_RADIUS],
                inv_radius: [0.5, 1.0 / MIN_RADIUS],
                b: 1.0 / 3.0,
                c: BC_RANGE.1
            }
        );
        let g = Filter::new("gaussian", Some(1e9), None, Some(0.0), None, None, None).unwrap();
        assert_eq!(g.radius(), [MAX_RADIUS, 2.0]);
        assert!(matches!(g, Filter::Gaussian { alpha, .. } if alpha == ALPHA_RANGE.0));
        let s = Filter::new("sinc", None, None, None, None, None, Some(-1.0)).unwrap();
        assert!(matches!(s, Filter::LanczosSinc { tau, .. } if tau == TAU_RANGE.0));
    }

    #[test]
    fn evaluate_symmetric_and_compact() {
        let mut rng = Rng(1);
        for f in all_filters() {
            let [rx, ry] = f.radius();
            for _ in 0..2000 {
                let [a, b] = rng.u2();
                let (x, y) = ((2.0 * a - 1.0) * rx, (2.0 * b - 1.0) * ry);
                let v = f.evaluate([x, y]);
                assert!(v.is_finite());
                assert_eq!(v, f.evaluate([-x, y]), "{f:?}");
                assert_eq!(v, f.evaluate([x, -y]), "{f:?}");
                assert_eq!(v, f.evaluate([-x, -y]), "{f:?}");
                // Beyond the radius along either axis: zero.
                let out = [rx * (1.0 + 1e-3 + a), ry * (1.0 + 1e-3 + b)];
                assert_eq!(f.evaluate([out[0], y]), 0.0, "{f:?}");
                assert_eq!(f.evaluate([x, -out[1]]), 0.0, "{f:?}");
                if let Filter::Box { .. } = f {
                    assert_eq!(v, 1.0);
                }
            }
            assert_eq!(f.evaluate([f32::NAN, 0.0]), 0.0);
            assert_eq!(f.evaluate([0.0, f32::INFINITY]), 0.0);
            // Continuous filters vanish at the radius.
            if !matches!(f, Filter::Box { .. }) {
                assert!(f.evaluate([rx, 0.0]).abs() < 1e-6, "{f:?}");
            }
        }
    }

    #[test]
    fn integral_matches_quadrature() {
        for f in all_filters() {
            let s = FilterSampler::new(f.clone());
            assert_eq!(s.filter(), &f, "sanitising must not alter valid filters");
            let [rx, ry] = f.radius();
            let n = 600;
            let (hx, hy) = (2.0 * rx as f64 / n as f64, 2.0 * ry as f64 / n as f64);
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let x = -rx as f64 + (i as f64 + 0.5) * hx;
                    let y = -ry as f64 + (j as f64 + 0.5) * hy;
                    sum += f.evaluate([x as f32, y as f32]) as f64;
                }
            }
            let numeric = sum * hx * hy;
            let exact = s.integral() as f64;
            assert!(
                (numeric - exact).abs() <= 1e-4 * exact.abs(),
                "{f:?}: numeric {numeric} vs integral() {exact}"
            );
        }
        // Known closed forms.
        let d = defaults();
        assert_eq!(FilterSampler::new(d[0].clone()).integral(), 1.0);
        assert_eq!(FilterSampler::new(d[1].clone()).integral(), 16.0);
        assert_eq!(FilterSampler::new(d[3].clone()).integral(), 1.0);
    }

    /// Bins `n` samples on a 20×20 grid and compares with `pdf` integrated
    /// over each cell; returns the chi-square p-value.
    fn chi_square(s: &FilterSampler, n: usize, seed: u64) -> f64 {
        const BINS: usize = 20;
        const SUB: usize = 32;
        let [rx, ry] = s.filter().radius().map(|r| r as f64);
        let mut rng = Rng(seed);
        let mut observed = vec![0.0f64; BINS * BINS];
        for _ in 0..n {
            let (p, _) = s.sample(rng.u2());
            let (x, y) = (p[0] as f64, p[1] as f64);
            assert!(
                x.abs() <= rx && y.abs() <= ry,
                "sample {p:?} outside support"
            );
            let ix = (((x + rx) / (2.0 * rx) * BINS as f64) as usize).min(BINS - 1);
            let iy = (((y + ry) / (2.0 * ry) * BINS as f64) as usize).min(BINS - 1);
            observed[iy * BINS + ix] += 1.0;
        }
        // Expected counts: fine midpoint rule of the pdf over each cell.
        let (cx, cy) = (2.0 * rx / BINS as f64, 2.0 * ry / BINS as f64);
        let (hx, hy) = (cx / SUB as f64, cy / SUB as f64);
        let mut expected = vec![0.0f64; BINS * BINS];
        for (k, e) in expected.iter_mut().enumerate() {
            let (bx, by) = ((k % BINS) as f64, (k / BINS) as f64);
            let mut sum = 0.0;
            for i in 0..SUB {
                for j in 0..SUB {
                    let x = -rx + bx * cx + (i as f64 + 0.5) * hx;
                    let y = -ry + by * cy + (j as f64 + 0.5) * hy;
                    sum += s.pdf([x as f32, y as f32]) as f64;
                }
            }
            *e = sum * hx * hy * n as f64;
        }
        let total: f64 = expected.iter().sum();
        assert!(
            (total / n as f64 - 1.0).abs() < 1e-3,
            "pdf integrates to {}",
            total / n as f64
        );
        // Pool cells expecting fewer than 5 samples.
        let mut cells: Vec<(f64, f64)> = expected.into_iter().zip(observed).collect();
        for &(e, o) in &cells {
            assert!(!(e == 0.0 && o > 0.0), "samples in a zero-pdf cell");
        }
        cells.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut pool_e, mut pool_o) = (0.0, 0.0);
        let mut kept: Vec<(f64, f64)> = Vec::new();
        for (e, o) in cells {
            if e < 5.0 {
                pool_e += e;
                pool_o += o;
            } else {
                kept.push((e, o));
            }
        }
        if pool_e >= 5.0 || (pool_e > 0.0 && kept.is_empty()) {
            kept.push((pool_e, pool_o));
        } else if pool_e > 0.0 {
            // Too small to stand alone: merge with the smallest kept cell.
            kept[0].0 += pool_e;
            kept[0].1 += pool_o;
        }
        let chi2: f64 = kept.iter().map(|&(e, o)| (o - e) * (o - e) / e).sum();
        chi_square_p_value(chi2, kept.len() - 1)
    }

    #[test]
    fn chi_square_sample_matches_pdf() {
        let filters = all_filters();
        let threshold = 0.01 / filters.len() as f64;
        for (k, f) in filters.into_iter().enumerate() {
            let s = FilterSampler::new(f);
            let p = chi_square(&s, 400_000, 1000 + k as u64);
            eprintln!("chi-square p = {p:.4} for {:?}", s.filter());
            assert!(p > threshold, "{:?}: chi-square p-value {p}", s.filter());
        }
    }

    #[test]
    fn chi_square_detects_wrong_pdf() {
        // Sanity check of the test itself: tent-distributed samples do not
        // fit the box filter's uniform pdf.
        let tri = FilterSampler::new(Filter::Triangle { radius: [0.5, 0.5] });
        let bx = FilterSampler::new(Filter::Box { radius: [0.5, 0.5] });
        let mut rng = Rng(7);
        let n = 100_000;
        let mut counts = [0.0f64; 20];
        for _ in 0..n {
            let (p, _) = tri.sample(rng.u2());
            counts[(((p[0] + 0.5) * 20.0) as usize).min(19)] += 1.0;
        }
        let mut chi2 = 0.0;
        for (i, c) in counts.iter().enumerate() {
            let x = -0.5 + (i as f32 + 0.5) / 20.0;
            let e = bx.pdf([x, 0.0]) as f64 * (1.0 / 20.0) * n as f64;
            chi2 += (c - e) * (c - e) / e;
        }
        assert!(chi_square_p_value(chi2, 19) < 1e-6);
    }

    #[test]
    fn mean_weight_is_integral_and_signs_match() {
        let n = 200_000;
        for (k, f) in all_filters().into_iter().enumerate() {
            let s = FilterSampler::new(f.clone());
            let tabulated = matches!(f, Filter::Mitchell { .. } | Filter::LanczosSinc { .. });
            let mut rng = Rng(99 + k as u64);
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            let mut negatives = 0;
            for _ in 0..n {
                let (p, w) = s.sample(rng.u2());
                assert!(w.is_finite());
                let fv = f.evaluate(p);
                if tabulated {
                    assert_eq!(w > 0.0, fv > 0.0, "{f:?} at {p:?}: w {w}, f {fv}");
                    assert_eq!(w < 0.0, fv < 0.0, "{f:?} at {p:?}: w {w}, f {fv}");
                    // The weight is exactly f / pdf.
                    let expect = fv as f64 / s.pdf(p) as f64;
                    assert!((w as f64 - expect).abs() <= 1e-4 * expect.abs() + 1e-12);
                } else {
                    assert_eq!(w, s.integral());
                }
                negatives += (w < 0.0) as usize;
                sum += w as f64;
                sum2 += w as f64 * w as f64;
            }
            let mean = sum / n as f64;
            let var = (sum2 / n as f64 - mean * mean).max(0.0);
            let se = (var / n as f64).sqrt();
            let integral = s.integral() as f64;
            assert!(
                (mean - integral).abs() <= 5.0 * se + 1e-6 * integral.abs(),
                "{f:?}: mean weight {mean} ± {se} vs integral {integral}"
            );
            if tabulated {
                assert!(negatives > 0, "{f:?} should have negative lobes");
            }
        }
    }

    #[test]
    fn gaussian_weight_equals_f_over_pdf() {
        let f = Filter::new("gaussian", None, None, None, None, None, None).unwrap();
        let s = FilterSampler::new(f.clone());
        let mut rng = Rng(5);
        for _ in 0..1000 {
            let (p, w) = s.sample(rng.u2());
            let ratio = f.evaluate(p) as f64 / s.pdf(p) as f64;
            if f.evaluate(p) > 1e-6 {
                assert!((ratio / w as f64 - 1.0).abs() < 1e-5, "{p:?}");
            }
        }
    }

    #[test]
    fn garbage_input_never_panics() {
        let weird = [
            Filter::Box {
                radius: [f32::NAN, -1.0],
            },
            Filter::Triangle {
                radius: [0.0, f32::INFINITY],
            },
            Filter::Gaussian {
                radius: [f32::MAX, 1e-30],
                alpha: f32::NAN,
                exp: [f32::NAN; 2],
            },
            Filter::Gaussian {
                radius: [256.0, 256.0],
                alpha: 1e4,
                exp: [0.0; 2],
            },
            Filter::Mitchell {
                radius: [2.0, 2.0],
                inv_radius: [f32::NAN, 0.0],
                b: f32::MAX,
                c: -f32::MAX,
            },
            Filter::LanczosSinc {
                radius: [-4.0, 1e20],
                tau: 0.0,
            },
        ];
        let us = [
            [0.0, 0.0],
            [1.0, 1.0],
            [-5.0, 7.0],
            [f32::NAN, f32::INFINITY],
            [0.5, 0.999_999_9],
        ];
        for f in weird {
            for &p in &[[0.0, 0.0], [f32::NAN, 1.0], [1e30, -1e30], [0.1, 0.2]] {
                let _ = f.evaluate(p);
            }
            let s = FilterSampler::new(f);
            assert!(s.integral().is_finite() && s.integral() > 0.0);
            let r = s.filter().radius();
            for u in us {
                let (p, w) = s.sample(u);
                assert!(p[0].abs() <= r[0] && p[1].abs() <= r[1], "{p:?}");
                assert!(w.is_finite());
                assert!(s.pdf(p).is_finite());
            }
            assert_eq!(s.pdf([f32::NAN, 0.0]), 0.0);
            assert_eq!(s.pdf([r[0] * 2.0, 0.0]), 0.0);
        }
    }
}
