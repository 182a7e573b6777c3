//! Piecewise-constant 1-D and 2-D distributions, sampled by inversion.

/// A piecewise-constant density over [0, 1) with `n` equal bins (or a discrete
/// distribution over `n` items).
#[derive(Clone, Debug)]
pub struct Distribution1D {
    func: Vec<f32>,
    cdf: Vec<f32>,
    func_int: f32,
    /// `guide[j]`: the bin of `u = j / G` for `G + 1` evenly spaced values (none for small
    /// distributions), so that a search starts among a few dozen entries of the CDF instead
    /// of the whole of it: an environment map's rows are thousands of bins, and a binary
    /// search over them missed the cache at almost every step.
    guide: Vec<u32>,
}

/// Distributions of at least this many bins get a guide table.
const GUIDE_MIN_BINS: usize = 64;
/// Bins per guide cell (the guide costs half a byte per bin).
const BINS_PER_GUIDE_CELL: usize = 8;

impl Distribution1D {
    /// From non-negative bin values (negative and non-finite values count as zero).
    /// An all-zero function samples uniformly.
    pub fn new(f: &[f32]) -> Distribution1D {
        let mut d = Distribution1D {
            func: Vec::new(),
            cdf: Vec::new(),
            func_int: 0.0,
            guide: Vec::new(),
        };
        d.rebuild(f);
        d
    }

    /// Makes this the distribution [`Self::new`] builds from `f`, in the memory it has
    /// (nothing is allocated when it had as many bins before).
    pub fn rebuild(&mut self, f: &[f32]) {
        let n = f.len().max(1);
        self.func.clear();
        if f.is_empty() {
            self.func.push(0.0);
        } else {
            self.func.extend(
                f.iter()
                    .map(|v| if v.is_finite() && *v > 0.0 { *v } else { 0.0 }),
            );
        }
        self.cdf.clear();
        self.cdf.resize(n + 1, 0.0);
        let mut acc = 0.0f64;
        for i in 0..n {
            acc += self.func[i] as f64 / n as f64;
            self.cdf[i + 1] = acc as f32;
        }
        self.func_int = acc as f32;
        if self.func_int == 0.0 {
            for (i, c) in self.cdf.iter_mut().enumerate().skip(1) {
                *c = i as f32 / n as f32;
            }
        } else {
            let func_int = self.func_int;
            for c in self.cdf.iter_mut().skip(1) {
                *c /= func_int;
            }
        }
        self.cdf[n] = 1.0;
        self.guide.clear();
        if n >= GUIDE_MIN_BINS {
            let cells = n.div_ceil(BINS_PER_GUIDE_CELL);
            for j in 0..=cells {
                let bin = self.search(0, n, j as f32 / cells as f32) as u32;
                self.guide.push(bin);
            }
        }
    }

    /// Makes this a copy of `o`, in the memory it has.
    pub fn copy_from(&mut self, o: &Distribution1D) {
        self.func.clone_from(&o.func);
        self.cdf.clone_from(&o.cdf);
        self.func_int = o.func_int;
        self.guide.clone_from(&o.guide);
    }

    /// Number of bins.
    pub fn count(&self) -> usize {
        self.func.len()
    }

    /// Integral of the function over [0, 1).
    pub fn integral(&self) -> f32 {
        self.func_int
    }

    /// Bin value.
    pub fn func(&self, i: usize) -> f32 {
        self.func[i]
    }

    /// Largest i with cdf[i] <= u, clamped to [0, n-1].
    fn find_interval(&self, u: f32) -> usize {
        let n = self.func.len();
        if self.guide.len() > 1 && (0.0..1.0).contains(&u) {
            // The CDF never decreases, so the answer grows with u: for u in guide cell k it
            // lies between the answers at the cell's neighbours' bounds (one cell of margin
            // on each side for the rounding of u·G), and the search there finds the same
            // index as over the whole CDF (tested).
            let cells = self.guide.len() - 1;
            let k = ((u * cells as f32) as usize).min(cells - 1);
            let lo = if k == 0 {
                0
            } else {
                self.guide[k - 1] as usize
            };
            let hi = if k + 2 > cells {
                n
            } else {
                self.guide[k + 2] as usize
            };
            return self.search(lo, hi, u);
        }
        self.search(0, n, u)
    }

    /// Largest i in lo..=hi with cdf[i] <= u (lo when none is, which `cdf[lo] <= u` rules
    /// out except below the CDF), clamped to [0, n-1].
    #[inline]
    fn search(&self, mut lo: usize, mut hi: usize, u: f32) -> usize {
        let n = self.func.len();
        while lo < hi {
            let mid = (lo + hi).div_ceil(2);
            if self.cdf[mid] <= u {
                lo = mid;
            } else {
                hi = mid - 1;
            }
        }
        lo.min(n - 1)
    }

    /// Sample a continuous value in [0,1); returns (x, pdf, bin).
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let o = self.find_interval(u);
        let mut du = u - self.cdf[o];
        let w = self.cdf[o + 1] - self.cdf[o];
        if w > 0.0 {
            du /= w;
        }
        let pdf = if self.func_int > 0.0 {
            self.func[o] / self.func_int
        } else {
            1.0
        };
        let x = ((o as f32 + du) / self.count() as f32).min(1.0 - f32::EPSILON / 2.0);
        (x, pdf, o)
    }

    /// Sample a bin; returns (bin, probability of that bin, the remapped u in [0,1)).
    pub fn sample_discrete(&self, u: f32) -> (usize, f32, f32) {
        let o = self.find_interval(u);
        let w = self.cdf[o + 1] - self.cdf[o];
        let rem = if w > 0.0 {
            ((u - self.cdf[o]) / w).clamp(0.0, 1.0 - f32::EPSILON / 2.0)
        } else {
            0.0
        };
        (o, self.discrete_pdf(o), rem)
    }

    /// Probability of bin `i` under [`Self::sample_discrete`].
    pub fn discrete_pdf(&self, i: usize) -> f32 {
        if i >= self.func.len() {
            return 0.0;
        }
        if self.func_int > 0.0 {
            self.func[i] / (self.func_int * self.count() as f32)
        } else {
            1.0 / self.count() as f32
        }
    }
}

/// A piecewise-constant density over [0,1)², sampled as a marginal in v then a conditional in u.
#[derive(Clone, Debug)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// From `nv` rows of `nu` values (row-major, v = row).
    pub fn new(f: &[f32], nu: usize, nv: usize) -> Distribution2D {
        let nu = nu.max(1);
        let nv = nv.max(1);
        let conditional: Vec<Distribution1D> = (0..nv)
            .map(|v| {
                let start = (v * nu).min(f.len());
                let end = ((v + 1) * nu).min(f.len());
                let mut row = f[start..end].to_vec();
                row.resize(nu, 0.0);
                Distribution1D::new(&row)
            })
            .collect();
        let marg: Vec<f32> = conditional.iter().map(|c| c.integral()).collect();
        Distribution2D {
            conditional,
            marginal: Distribution1D::new(&marg),
        }
    }

    /// Sample (u, v) in [0,1)² with its density.
    pub fn sample_continuous(&self, u: [f32; 2]) -> ([f32; 2], f32) {
        let (d1, pdf1, v) = self.marginal.sample_continuous(u[1]);
        let (d0, pdf0, _) = self.conditional[v].sample_continuous(u[0]);
        ([d0, d1], pdf0 * pdf1)
    }

    /// Density at (u, v).
    pub fn pdf(&self, p: [f32; 2]) -> f32 {
        let nu = self.conditional[0].count();
        let nv = self.marginal.count();
        let iu = ((p[0] * nu as f32) as usize).min(nu - 1);
        let iv = ((p[1] * nv as f32) as usize).min(nv - 1);
        if self.marginal.integral() == 0.0 {
            return 1.0;
        }
        self.conditional[iv].func(iu) / self.marginal.integral()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guided_search_finds_the_bin_of_the_full_search() {
        let mut rng = crate::sampling::Rng::new(8);
        for case in 0..40 {
            let n = 64 + case * 37;
            // Peaked, flat and zero-run functions (zero runs make equal CDF values).
            let f: Vec<f32> = (0..n)
                .map(|i| match case % 3 {
                    0 => (rng.uniform() * 8.0).exp(),
                    1 if i % 7 < 4 => 0.0,
                    _ => rng.uniform(),
                })
                .collect();
            let d = Distribution1D::new(&f);
            assert!(!d.guide.is_empty());
            let mut us: Vec<f32> = (0..2000).map(|_| rng.uniform()).collect();
            // Every CDF value itself, its neighbours, and the ends.
            for &c in &d.cdf {
                us.extend([
                    c,
                    f32::from_bits(c.to_bits().saturating_sub(1)),
                    f32::from_bits(c.to_bits() + 1),
                ]);
            }
            us.extend([0.0, crate::sampling::ONE_MINUS_EPSILON, 1.0, -0.5, 2.0]);
            for u in us {
                assert_eq!(d.find_interval(u), d.search(0, n, u), "case {case} u {u}");
            }
        }
    }

    #[test]
    fn discrete_matches_weights() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert!((d.discrete_pdf(0) - 0.25).abs() < 1e-6);
        assert_eq!(d.discrete_pdf(1), 0.0);
        let mut counts = [0usize; 3];
        let n = 10000;
        for i in 0..n {
            let (k, p, r) = d.sample_discrete((i as f32 + 0.5) / n as f32);
            assert!(p > 0.0 && (0.0..1.0).contains(&r));
            counts[k] += 1;
        }
        assert_eq!(counts[1], 0);
        assert!((counts[0] as f32 / n as f32 - 0.25).abs() < 1e-3);
    }

    #[test]
    fn continuous_pdf_consistent() {
        let d = Distribution1D::new(&[1.0, 2.0, 1.0, 0.0]);
        for i in 0..100 {
            let (x, pdf, bin) = d.sample_continuous(i as f32 / 100.0);
            assert!((0.0..1.0).contains(&x));
            assert_eq!((x * 4.0) as usize, bin);
            assert!((pdf - d.func(bin) / d.integral()).abs() < 1e-5);
        }
        let z = Distribution1D::new(&[0.0, 0.0]);
        assert_eq!(z.discrete_pdf(0), 0.5);
    }

    #[test]
    fn two_d_pdf_integrates_to_one() {
        let f: Vec<f32> = (0..12).map(|i| (i % 5) as f32).collect();
        let d = Distribution2D::new(&f, 4, 3);
        let mut s = 0.0;
        for v in 0..3 {
            for u in 0..4 {
                s += d.pdf([(u as f32 + 0.5) / 4.0, (v as f32 + 0.5) / 3.0]) / 12.0;
            }
        }
        assert!((s - 1.0).abs() < 1e-5);
        let (p, pdf) = d.sample_continuous([0.3, 0.6]);
        assert!((pdf - d.pdf(p)).abs() < 1e-4);
    }
}
