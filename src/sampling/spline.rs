//! Catmull–Rom splines over non-uniform nodes: weights for interpolation, and sampling,
//! integration and inversion of the 1-D and tabulated 2-D functions they define (the
//! Fourier BSDF and the tabulated BSSRDF use them). Tangents are central differences over
//! the neighbouring nodes, one-sided at the ends.

/// Returns the index i in [0, size-2] of the last node with `pred(i)` true
/// (bisection; `pred` must be true then false along the indices).
pub fn find_interval(size: usize, pred: impl Fn(usize) -> bool) -> usize {
    let mut first = 0usize;
    let mut len = size;
    while len > 0 {
        let half = len / 2;
        let middle = first + half;
        if pred(middle) {
            first = middle + 1;
            len -= half + 1;
        } else {
            len = half;
        }
    }
    first.saturating_sub(1).min(size.saturating_sub(2))
}

/// Catmull-Rom spline weights: the spline through `(nodes[j], f_j)` at `x` is
/// `Σ_{k<4} w[k] f_{offset + k}`. Tangents are central differences over the
/// neighbouring nodes (one-sided at the ends). `None` if `x` is outside.
pub fn catmull_rom_weights(nodes: &[f32], x: f32) -> Option<(isize, [f32; 4])> {
    let n = nodes.len();
    let first = *nodes.first()?;
    let last = *nodes.last()?;
    if n < 2 || !(x >= first && x <= last) {
        return None;
    }
    let idx = find_interval(n, |i| nodes.get(i).is_some_and(|&v| v <= x));
    let x0 = *nodes.get(idx)?;
    let x1 = *nodes.get(idx + 1)?;
    let width = x1 - x0;
    if !(width > 0.0) {
        return None;
    }
    let t = ((x - x0) / width).clamp(0.0, 1.0);
    let t2 = t * t;
    let t3 = t2 * t;
    let h10 = t3 - 2.0 * t2 + t;
    let h11 = t3 - t2;
    let mut w = [0.0, 2.0 * t3 - 3.0 * t2 + 1.0, -2.0 * t3 + 3.0 * t2, 0.0];
    if idx > 0 {
        let s = width / (x1 - *nodes.get(idx - 1)?);
        w[0] -= h10 * s;
        w[2] += h10 * s;
    } else {
        w[1] -= h10;
        w[2] += h10;
    }
    if idx + 2 < n {
        let s = width / (*nodes.get(idx + 2)? - x0);
        w[1] -= h11 * s;
        w[3] += h11 * s;
    } else {
        w[1] -= h11;
        w[2] += h11;
    }
    Some((idx as isize - 1, w))
}

/// The Hermite tangents (scaled by the interval width) of the spline through `f` (values at
/// `x`) on interval `i`.
fn tangents(x: &[f32], f: &dyn Fn(usize) -> f32, i: usize) -> (f32, f32) {
    let n = x.len();
    let (x0, x1) = (x[i], x[i + 1]);
    let (f0, f1) = (f(i), f(i + 1));
    let width = x1 - x0;
    let d0 = if i > 0 {
        width * (f1 - f(i - 1)) / (x1 - x[i - 1])
    } else {
        f1 - f0
    };
    let d1 = if i + 2 < n {
        width * (f(i + 2) - f0) / (x[i + 2] - x0)
    } else {
        f1 - f0
    };
    (d0, d1)
}

/// ∫ of the spline through `(x[i], values[i])` from `x[0]` to each node, written to `cdf`;
/// returns the whole integral.
pub fn integrate_catmull_rom(x: &[f32], values: &[f32], cdf: &mut [f32]) -> f32 {
    let n = x.len();
    let mut sum = 0.0f64;
    if n == 0 {
        return 0.0;
    }
    cdf[0] = 0.0;
    for i in 0..n - 1 {
        let (f0, f1) = (values[i], values[i + 1]);
        let width = (x[i + 1] - x[i]) as f64;
        let (d0, d1) = tangents(x, &|k| values[k], i);
        sum += (((d0 - d1) / 12.0 + (f0 + f1) * 0.5) as f64) * width;
        cdf[i + 1] = sum as f32;
    }
    sum as f32
}

/// Solves `F(t) = u` on [0, 1] for a monotone cubic by Newton's method safeguarded by
/// bisection; `F` returns (value, derivative).
fn solve_monotone(u: f32, t0: f32, f: impl Fn(f32) -> (f32, f32)) -> f32 {
    let (mut a, mut b, mut t) = (0.0f32, 1.0f32, t0);
    for _ in 0..64 {
        if !(t >= a && t <= b) {
            t = 0.5 * (a + b);
        }
        let (fv, dv) = f(t);
        let r = fv - u;
        if r.abs() < 1e-6 || b - a < 1e-6 {
            break;
        }
        if r < 0.0 {
            a = t;
        } else {
            b = t;
        }
        t -= r / dv;
    }
    t
}

/// The `x` at which the (monotone increasing) spline through `(x[i], values[i])` takes the
/// value `u`, clamped to the end nodes.
pub fn invert_catmull_rom(x: &[f32], values: &[f32], u: f32) -> f32 {
    let n = x.len();
    if !(u > values[0]) {
        return x[0];
    }
    if !(u < values[n - 1]) {
        return x[n - 1];
    }
    let i = find_interval(n, |k| values[k] <= u);
    let (x0, x1) = (x[i], x[i + 1]);
    let (f0, f1) = (values[i], values[i + 1]);
    let (d0, d1) = tangents(x, &|k| values[k], i);
    let t0 = if f1 != f0 { (u - f0) / (f1 - f0) } else { 0.5 };
    let t = solve_monotone(u, t0, |t| {
        let (t2, t3) = (t * t, t * t * t);
        let v = (2.0 * t3 - 3.0 * t2 + 1.0) * f0
            + (-2.0 * t3 + 3.0 * t2) * f1
            + (t3 - 2.0 * t2 + t) * d0
            + (t3 - t2) * d1;
        let dv = (6.0 * t2 - 6.0 * t) * f0
            + (-6.0 * t2 + 6.0 * t) * f1
            + (3.0 * t2 - 4.0 * t + 1.0) * d0
            + (3.0 * t2 - 2.0 * t) * d1;
        (v, dv)
    });
    x0 + t * (x1 - x0)
}

/// A sample of the second variable of a function tabulated on `nodes1 × nodes2`
/// (`values[i * nodes2.len() + j]`, with per-row running integrals `cdf` from
/// [`integrate_catmull_rom`]), at the first variable `alpha`: (sample, function value,
/// density). None when `alpha` is outside the table or the row integrates to zero.
pub fn sample_catmull_rom_2d(
    nodes1: &[f32],
    nodes2: &[f32],
    values: &[f32],
    cdf: &[f32],
    alpha: f32,
    u: f32,
) -> Option<(f32, f32, f32)> {
    let size2 = nodes2.len();
    let (offset, w) = catmull_rom_weights(nodes1, alpha)?;
    let interp = |array: &[f32], idx: usize| -> f32 {
        let mut v = 0.0;
        for (i, wi) in w.iter().enumerate() {
            let row = offset + i as isize;
            if *wi != 0.0 && row >= 0 && (row as usize) < nodes1.len() {
                v += wi * array[row as usize * size2 + idx];
            }
        }
        v
    };
    let maximum = interp(cdf, size2 - 1);
    if !(maximum > 0.0) {
        return None;
    }
    let u = u * maximum;
    let idx = find_interval(size2, |i| interp(cdf, i) <= u);
    let (f0, f1) = (interp(values, idx), interp(values, idx + 1));
    let (x0, x1) = (nodes2[idx], nodes2[idx + 1]);
    let width = x1 - x0;
    let (d0, d1) = tangents(nodes2, &|k| interp(values, k), idx);
    let u = (u - interp(cdf, idx)) / width;
    // Invert the segment's integral F(t) = ∫₀ᵗ f, f the Hermite cubic through f0, f1.
    let t0 = if f0 != f1 {
        (f0 - (f0 * f0 + 2.0 * u * (f1 - f0)).max(0.0).sqrt()) / (f0 - f1)
    } else if f0 != 0.0 {
        u / f0
    } else {
        0.5
    };
    let fhat = |t: f32| {
        f0 + t * (d0 + t * (-2.0 * d0 - d1 + 3.0 * (f1 - f0) + t * (d0 + d1 + 2.0 * (f0 - f1))))
    };
    let t = solve_monotone(u, t0, |t| {
        let big = t
            * (f0
                + t * (0.5 * d0
                    + t * ((1.0 / 3.0) * (-2.0 * d0 - d1) + f1 - f0
                        + t * (0.25 * (d0 + d1) + 0.5 * (f0 - f1)))));
        (big, fhat(t))
    });
    let fv = fhat(t);
    Some((x0 + width * t, fv, fv / maximum))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nodes() -> Vec<f32> {
        vec![0.0, 0.1, 0.3, 0.35, 0.6, 1.0]
    }

    #[test]
    fn integration_is_exact_for_linear_functions() {
        // Catmull–Rom with these tangents reproduces linear functions exactly; its
        // integral of a linear function is exact too.
        let x = nodes();
        let f: Vec<f32> = x.iter().map(|v| 2.0 * v + 1.0).collect();
        let mut cdf = vec![0.0; x.len()];
        let total = integrate_catmull_rom(&x, &f, &mut cdf);
        assert!((total - 2.0).abs() < 1e-5, "{total}");
        for (xi, ci) in x.iter().zip(&cdf) {
            assert!((ci - (xi * xi + xi)).abs() < 1e-5);
        }
    }

    #[test]
    fn inversion_undoes_evaluation() {
        let x = nodes();
        let f: Vec<f32> = x.iter().map(|v| v * v * 3.0 + v).collect();
        for k in 1..50 {
            let u = 4.0 * k as f32 / 50.0;
            let xi = invert_catmull_rom(&x, &f, u);
            // Evaluate the spline at xi through the weights.
            let (off, w) = catmull_rom_weights(&x, xi).unwrap();
            let v: f32 = (0..4)
                .filter(|&i| w[i] != 0.0)
                .map(|i| w[i] * f[(off + i as isize) as usize])
                .sum();
            assert!((v - u).abs() < 1e-4, "u {u} → x {xi} → {v}");
        }
        assert_eq!(invert_catmull_rom(&x, &f, -1.0), 0.0);
        assert_eq!(invert_catmull_rom(&x, &f, 10.0), 1.0);
    }

    #[test]
    fn sampling_a_table_follows_its_rows() {
        // Two rows: f(x) = 1 + x and f(x) = 3 − 2x; at alpha between them the samples'
        // histogram follows the interpolated row, and the reported density matches it.
        let n1 = vec![0.0f32, 1.0];
        let n2: Vec<f32> = (0..17).map(|i| i as f32 / 16.0).collect();
        let mut values = Vec::new();
        for r in 0..2 {
            for x in &n2 {
                values.push(if r == 0 { 1.0 + x } else { 3.0 - 2.0 * x });
            }
        }
        let mut cdf = vec![0.0; values.len()];
        for r in 0..2 {
            let (v, c) = (
                &values[r * 17..(r + 1) * 17],
                &mut cdf[r * 17..(r + 1) * 17],
            );
            integrate_catmull_rom(&n2, v, c);
        }
        let alpha = 0.25;
        let row = |x: f32| 0.75 * (1.0 + x) + 0.25 * (3.0 - 2.0 * x);
        let total = 0.75 * 1.5 + 0.25 * 2.0;
        let bins = 8;
        let mut hist = vec![0usize; bins];
        let n = 80_000;
        for k in 0..n {
            let u = (k as f32 + 0.5) / n as f32;
            let (x, fv, pdf) = sample_catmull_rom_2d(&n1, &n2, &values, &cdf, alpha, u).unwrap();
            assert!((fv - row(x)).abs() < 1e-4);
            assert!((pdf - row(x) / total).abs() < 1e-4);
            hist[((x * bins as f32) as usize).min(bins - 1)] += 1;
        }
        for (b, &h) in hist.iter().enumerate() {
            let (a, c) = (b as f32 / bins as f32, (b + 1) as f32 / bins as f32);
            let mass = (0.75 * (c + 0.5 * c * c) + 0.25 * (3.0 * c - c * c))
                - (0.75 * (a + 0.5 * a * a) + 0.25 * (3.0 * a - a * a));
            let want = mass / total * n as f32;
            assert!(
                (h as f32 - want).abs() < 0.01 * n as f32,
                "bin {b}: {h} vs {want}"
            );
        }
    }
}
