//! pbrt-v3's `fourier` material: tabulated BSDFs in the layered Fourier
//! representation of Jakob et al. 2014 ("A comprehensive framework for
//! rendering layered materials"), read from pbrt-v3's binary `.bsdf` files.
//!
//! The table stores, for every pair of nodes (μi, μo) of a shared grid of
//! elevation cosines, Fourier coefficients a_k such that
//!
//! `f(μi, μo, φ) |μi| = Σ_k a_k(μi, μo) cos(k φ)`
//!
//! with `μi = cos θ(-wi)`, `μo = cos θ(wo)` and φ the azimuth between `-wi`
//! and `wo`. Values between nodes come from Catmull-Rom spline weights in both
//! μi and μo. Three-channel tables store luminance Y, red and blue series;
//! green is recovered from the luminance.
//!
//! # File layout (little-endian)
//!
//! | bytes | content |
//! | --- | --- |
//! | 8 | `"SCATFUN"` followed by the version byte `0x01` |
//! | 4 × 9 | i32: flags (must be 1), nMu, nCoeffs, mMax, nChannels (1 or 3), nBases (must be 1), nMetadataBytes, nParameters, nParameterValues |
//! | 4 | f32: eta (relative IOR, bottom / top) |
//! | 4 × 4 | unused (roughness hints and padding) |
//! | 4 × nMu | f32: μ nodes, strictly increasing |
//! | 4 × nMu² | f32: CDF table, `cdf[o·nMu + i] = ∫_{μ_0}^{μ_i} a_0(μ, μ_o) dμ` |
//! | 4 × 2·nMu² | i32: (offset, length) of the coefficients of entry `o·nMu + i` |
//! | 4 × nCoeffs | f32: coefficients; an entry of length m holds nChannels·m values, channel-major |
//! | nMetadataBytes | optional descriptive text |
//!
//! Depends on `super::common` (sample record, flags, transport mode) and `std`.

// `!(x > 0.0)` style guards are deliberate: they are also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::common::{Sample, TransportMode, GLOSSY, REFLECTION, TRANSMISSION};
use crate::sampling::spline::{catmull_rom_weights, find_interval};
use std::f64::consts::PI as PI64;
use std::path::Path;

const MAGIC: &[u8; 8] = b"SCATFUN\x01";
const HEADER_BYTES: usize = 64;
const LUM_R: f64 = 0.212671;
const LUM_G: f64 = 0.715160;
const LUM_B: f64 = 0.072169;
const MAX_ITERATIONS: usize = 100;

/// A Fourier BSDF table as stored in a pbrt-v3 `.bsdf` file.
#[derive(Clone, Debug, PartialEq)]
pub struct FourierTable {
    eta: f32,
    m_max: usize,
    n_channels: usize,
    mu: Vec<f32>,
    m: Vec<u32>,
    a_offset: Vec<u32>,
    a: Vec<f32>,
    a0: Vec<f32>,
    cdf: Vec<f32>,
    metadata: String,
}

struct Reader<'b> {
    bytes: &'b [u8],
    pos: usize,
}

impl<'b> Reader<'b> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'b [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .ok_or_else(|| format!("size overflow reading {what}"))?;
        let s = self
            .bytes
            .get(self.pos..end)
            .ok_or_else(|| format!("file truncated while reading {what}"))?;
        self.pos = end;
        Ok(s)
    }

    fn i32(&mut self, what: &str) -> Result<i32, String> {
        let b = self.take(4, what)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f32(&mut self, what: &str) -> Result<f32, String> {
        let b = self.take(4, what)?;
        Ok(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn f32s(&mut self, n: usize, what: &str) -> Result<Vec<f32>, String> {
        let bytes = n
            .checked_mul(4)
            .ok_or_else(|| format!("size overflow reading {what}"))?;
        let raw = self.take(bytes, what)?;
        let v: Vec<f32> = raw
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!("non-finite value in {what}"));
        }
        Ok(v)
    }

    fn i32s(&mut self, n: usize, what: &str) -> Result<Vec<i32>, String> {
        let bytes = n
            .checked_mul(4)
            .ok_or_else(|| format!("size overflow reading {what}"))?;
        let raw = self.take(bytes, what)?;
        Ok(raw
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }
}

fn count(v: i32, what: &str) -> Result<usize, String> {
    usize::try_from(v).map_err(|_| format!("negative {what} ({v})"))
}

/// Reads a pbrt-v3 `.bsdf` Fourier BSDF file.
pub fn read_bsdf_file(path: &Path) -> Result<FourierTable, String> {
    let bytes = crate::fileio::read_regular_file(path)
        .map_err(|e| format!("cannot read \"{}\": {e}", path.display()))?;
    parse_bsdf(&bytes).map_err(|e| format!("\"{}\": {e}", path.display()))
}

/// Parses the bytes of a pbrt-v3 `.bsdf` Fourier BSDF file.
///
/// Accepts what pbrt-v3 accepts (flags = 1, one or three channels, one basis)
/// and additionally rejects anything that would make lookups ill-defined:
/// fewer than two or non-increasing μ nodes, non-finite numbers, entries whose
/// coefficients lie outside the coefficient array or exceed mMax.
pub fn parse_bsdf(bytes: &[u8]) -> Result<FourierTable, String> {
    if bytes.len() < HEADER_BYTES {
        return Err(format!(
            "file too short for a Fourier BSDF header ({} bytes)",
            bytes.len()
        ));
    }
    let mut r = Reader { bytes, pos: 0 };
    let magic = r.take(8, "header")?;
    if magic.get(..7) != Some(&MAGIC[..7]) {
        return Err("not a Fourier BSDF file (missing \"SCATFUN\" header)".into());
    }
    if magic.get(7) != Some(&MAGIC[7]) {
        return Err(format!(
            "unsupported Fourier BSDF file version {}",
            magic.get(7).copied().unwrap_or(0)
        ));
    }
    let flags = r.i32("flags")?;
    let n_mu = count(r.i32("nMu")?, "nMu")?;
    let n_coeffs = count(r.i32("nCoeffs")?, "nCoeffs")?;
    let m_max = count(r.i32("mMax")?, "mMax")?;
    let n_channels = count(r.i32("nChannels")?, "nChannels")?;
    let n_bases = r.i32("nBases")?;
    let n_metadata = count(r.i32("nMetadataBytes")?, "nMetadataBytes")?;
    let _n_parameters = count(r.i32("nParameters")?, "nParameters")?;
    let _n_parameter_values = count(r.i32("nParameterValues")?, "nParameterValues")?;
    let eta = r.f32("eta")?;
    let _unused = r.take(16, "header padding")?;

    if flags != 1 {
        return Err(format!(
            "unsupported flags {flags} (only 1 = BSDF is supported)"
        ));
    }
    if n_channels != 1 && n_channels != 3 {
        return Err(format!("unsupported channel count {n_channels} (1 or 3)"));
    }
    if n_bases != 1 {
        return Err(format!(
            "unsupported basis count {n_bases} (textured tables are not supported)"
        ));
    }
    if n_mu < 2 {
        return Err(format!("need at least 2 elevation nodes, got {n_mu}"));
    }
    if !(eta.is_finite() && eta > 0.0) {
        return Err(format!("invalid eta {eta}"));
    }
    let n2 = n_mu
        .checked_mul(n_mu)
        .ok_or_else(|| "nMu too large".to_string())?;
    let n2x2 = n2
        .checked_mul(2)
        .ok_or_else(|| "nMu too large".to_string())?;

    let mu = r.f32s(n_mu, "mu nodes")?;
    if mu.windows(2).any(|w| !(w[0] < w[1])) {
        return Err("mu nodes are not strictly increasing".into());
    }
    let cdf = r.f32s(n2, "cdf table")?;
    let offset_length = r.i32s(n2x2, "offset/length table")?;
    let a = r.f32s(n_coeffs, "coefficients")?;

    let mut m = Vec::with_capacity(n2);
    let mut a_offset = Vec::with_capacity(n2);
    let mut a0 = Vec::with_capacity(n2);
    for (idx, pair) in offset_length.chunks_exact(2).enumerate() {
        let off = count(pair[0], "coefficient offset")?;
        let len = count(pair[1], "coefficient count")?;
        if len > m_max {
            return Err(format!(
                "entry {idx} has {len} Fourier orders, more than mMax = {m_max}"
            ));
        }
        let end = len
            .checked_mul(n_channels)
            .and_then(|l| l.checked_add(off))
            .ok_or_else(|| format!("entry {idx}: coefficient range overflows"))?;
        if end > n_coeffs {
            return Err(format!(
                "entry {idx}: coefficients {off}..{end} exceed nCoeffs = {n_coeffs}"
            ));
        }
        let off32 = u32::try_from(off).map_err(|_| format!("entry {idx}: offset too large"))?;
        let len32 = u32::try_from(len).map_err(|_| format!("entry {idx}: length too large"))?;
        m.push(len32);
        a_offset.push(off32);
        a0.push(if len > 0 {
            a.get(off).copied().unwrap_or(0.0)
        } else {
            0.0
        });
    }

    // Optional descriptive metadata right after the coefficients.
    let metadata = match r.take(n_metadata, "metadata") {
        Ok(b) => String::from_utf8_lossy(b)
            .trim_end_matches('\0')
            .to_string(),
        Err(_) => String::new(),
    };

    Ok(FourierTable {
        eta,
        m_max,
        n_channels,
        mu,
        m,
        a_offset,
        a,
        a0,
        cdf,
        metadata,
    })
}

/// Σ a_k cos(kφ) by the Chebyshev recurrence, in double precision.
fn fourier(a: &[f32], cos_phi: f64) -> f64 {
    let mut c_prev = cos_phi; // cos(-φ)
    let mut c_cur = 1.0f64; // cos(0)
    let mut sum = 0.0f64;
    for &ak in a {
        sum += ak as f64 * c_cur;
        let c_next = 2.0 * cos_phi * c_cur - c_prev;
        c_prev = c_cur;
        c_cur = c_next;
    }
    sum
}

/// (a_0 φ + Σ_{k≥1} a_k sin(kφ)/k, Σ a_k cos(kφ)): the integral from 0 and
/// the value of a cosine series.
fn fourier_integral(a: &[f32], phi: f64) -> (f64, f64) {
    let cos_phi = phi.cos();
    let sin_phi = phi.sin();
    let (mut c_prev, mut c_cur) = (cos_phi, 1.0f64);
    let (mut s_prev, mut s_cur) = (-sin_phi, 0.0f64);
    let mut big_f = 0.0f64;
    let mut f = 0.0f64;
    for (k, &ak) in a.iter().enumerate() {
        let ak = ak as f64;
        if k == 0 {
            big_f += ak * phi;
        } else {
            big_f += ak * s_cur / k as f64;
        }
        f += ak * c_cur;
        let c_next = 2.0 * cos_phi * c_cur - c_prev;
        let s_next = 2.0 * cos_phi * s_cur - s_prev;
        c_prev = c_cur;
        c_cur = c_next;
        s_prev = s_cur;
        s_cur = s_next;
    }
    (big_f, f)
}

/// Node weights for a μ value: offset of the first of four nodes and weights.
type Weights = (isize, [f32; 4]);

impl FourierTable {
    /// Relative index of refraction (bottom / top) stored in the file.
    pub fn eta(&self) -> f32 {
        self.eta
    }

    /// Maximum Fourier order of any entry.
    pub fn m_max(&self) -> usize {
        self.m_max
    }

    /// 1 (monochrome) or 3 (luminance, red, blue).
    pub fn n_channels(&self) -> usize {
        self.n_channels
    }

    /// Elevation-cosine nodes (strictly increasing).
    pub fn mu(&self) -> &[f32] {
        &self.mu
    }

    /// Descriptive metadata text stored after the coefficients (may be empty).
    pub fn metadata(&self) -> &str {
        &self.metadata
    }

    /// Coefficients of channel `channel` of the entry at nodes (`i`, `o`) =
    /// (μi node, μo node); empty if out of range.
    pub fn coefficients(&self, i: usize, o: usize, channel: usize) -> &[f32] {
        self.entry(i as isize, o as isize, channel)
    }

    fn entry(&self, i: isize, o: isize, channel: usize) -> &[f32] {
        let n = self.mu.len() as isize;
        if i < 0 || o < 0 || i >= n || o >= n || channel >= self.n_channels {
            return &[];
        }
        let idx = (o * n + i) as usize;
        let (Some(&off), Some(&len)) = (self.a_offset.get(idx), self.m.get(idx)) else {
            return &[];
        };
        let len = len as usize;
        let Some(start) = channel
            .checked_mul(len)
            .and_then(|x| x.checked_add(off as usize))
        else {
            return &[];
        };
        let Some(end) = start.checked_add(len) else {
            return &[];
        };
        self.a.get(start..end).unwrap_or(&[])
    }

    fn row_value(arr: &[f32], n: usize, row: isize, col: usize) -> f32 {
        if row < 0 {
            return 0.0;
        }
        arr.get(row as usize * n + col).copied().unwrap_or(0.0)
    }

    fn weights(&self, mu: f32) -> Option<Weights> {
        catmull_rom_weights(&self.mu, mu)
    }

    /// Spline-interpolated value of a per-(μo node, μi node) array along the μo
    /// weights `wo`, at μi node `col`.
    fn interp_rows(&self, arr: &[f32], wo: &Weights, col: usize) -> f64 {
        let n = self.mu.len();
        let mut v = 0.0f64;
        for (k, &w) in wo.1.iter().enumerate() {
            if w != 0.0 {
                v += w as f64 * Self::row_value(arr, n, wo.0 + k as isize, col) as f64;
            }
        }
        v
    }

    /// Samples μi from the spline-interpolated marginal a_0(·, μo) using the
    /// stored CDF; returns (μi, density in μi).
    fn sample_mu(&self, wo: &Weights, u: f64) -> Option<(f32, f64)> {
        let n = self.mu.len();
        let maximum = self.interp_rows(&self.cdf, wo, n - 1);
        if !(maximum > 0.0) {
            return None;
        }
        let target = u * maximum;
        let idx = find_interval(n, |i| self.interp_rows(&self.cdf, wo, i) <= target);
        let value = |j: usize| self.interp_rows(&self.a0, wo, j);
        let f0 = value(idx);
        let f1 = value(idx + 1);
        let x0 = *self.mu.get(idx)? as f64;
        let x1 = *self.mu.get(idx + 1)? as f64;
        let width = x1 - x0;
        let d0 = if idx > 0 {
            width * (f1 - value(idx - 1)) / (x1 - *self.mu.get(idx - 1)? as f64)
        } else {
            f1 - f0
        };
        let d1 = if idx + 2 < n {
            width * (value(idx + 2) - f0) / (*self.mu.get(idx + 2)? as f64 - x0)
        } else {
            f1 - f0
        };
        let uu = ((target - self.interp_rows(&self.cdf, wo, idx)) / width).max(0.0);

        // Invert the integral of the cubic Hermite segment (Newton-bisection).
        let mut t = if f0 != f1 {
            (f0 - (f0 * f0 + 2.0 * uu * (f1 - f0)).max(0.0).sqrt()) / (f0 - f1)
        } else if f0 != 0.0 {
            uu / f0
        } else {
            0.5
        };
        let (mut a, mut b) = (0.0f64, 1.0f64);
        let seg_integral = ((f0 + f1) * 0.5 + (d0 - d1) / 12.0).abs().max(1e-300);
        let mut fhat;
        let mut iterations = 0;
        loop {
            if !(t >= a && t <= b) {
                t = 0.5 * (a + b);
            }
            let big_f = t
                * (f0
                    + t * (0.5 * d0
                        + t * ((-2.0 * d0 - d1) / 3.0 + f1 - f0
                            + t * (0.25 * (d0 + d1) + 0.5 * (f0 - f1)))));
            fhat = f0
                + t * (d0
                    + t * (-2.0 * d0 - d1 + 3.0 * (f1 - f0) + t * (d0 + d1 + 2.0 * (f0 - f1))));
            let err = big_f - uu;
            iterations += 1;
            if err.abs() < 1e-10 * seg_integral || b - a < 1e-12 || iterations >= MAX_ITERATIONS {
                break;
            }
            if err < 0.0 {
                a = t;
            } else {
                b = t;
            }
            t -= err / fhat;
        }
        let mu_i = (x0 + width * t) as f32;
        Some((mu_i, fhat / maximum))
    }

    /// Combined luminance series (integral, value) at φ over the 4×4 entries.
    fn lum_series(&self, wi: &Weights, wo: &Weights, phi: f64) -> (f64, f64) {
        let mut big_f = 0.0;
        let mut f = 0.0;
        for (b, &w_o) in wo.1.iter().enumerate() {
            for (a, &w_i) in wi.1.iter().enumerate() {
                let w = (w_i * w_o) as f64;
                if w == 0.0 {
                    continue;
                }
                let c = self.entry(wi.0 + a as isize, wo.0 + b as isize, 0);
                let (fi, fv) = fourier_integral(c, phi);
                big_f += w * fi;
                f += w * fv;
            }
        }
        (big_f, f)
    }

    /// Combined zeroth-order luminance coefficient over the 4×4 entries.
    fn lum_a0(&self, wi: &Weights, wo: &Weights) -> f64 {
        let mut s = 0.0;
        for (b, &w_o) in wo.1.iter().enumerate() {
            for (a, &w_i) in wi.1.iter().enumerate() {
                let w = (w_i * w_o) as f64;
                if w != 0.0 {
                    let c = self.entry(wi.0 + a as isize, wo.0 + b as isize, 0);
                    s += w * c.first().copied().unwrap_or(0.0) as f64;
                }
            }
        }
        s
    }

    /// Samples φ ∈ [0, 2π) proportionally to the combined luminance series
    /// (which is even in φ, so [0, π] is inverted and mirrored).
    fn sample_phi(&self, wi: &Weights, wo: &Weights, u: f64) -> Option<f64> {
        let a0 = self.lum_a0(wi, wo);
        if !(a0 > 0.0) {
            return None;
        }
        let flip = u >= 0.5;
        let u = if flip { 1.0 - 2.0 * (u - 0.5) } else { 2.0 * u };
        let target = u * a0 * PI64;
        let (mut a, mut b) = (0.0f64, PI64);
        let mut phi = 0.5 * PI64;
        for _ in 0..MAX_ITERATIONS {
            let (big_f, f) = self.lum_series(wi, wo, phi);
            let err = big_f - target;
            if err > 0.0 {
                b = phi;
            } else {
                a = phi;
            }
            if err.abs() < 1e-10 * a0 || b - a < 1e-12 {
                break;
            }
            phi -= err / f;
            if !(phi > a && phi < b) {
                phi = 0.5 * (a + b);
            }
        }
        Some(if flip { 2.0 * PI64 - phi } else { phi })
    }
}

/// pbrt-v3's `FourierBSDF`: a BSDF evaluated from a [`FourierTable`].
#[derive(Clone, Copy, Debug)]
pub struct FourierBsdf<'a> {
    /// The tabulated data.
    pub table: &'a FourierTable,
    /// Relative index of refraction used for the radiance scaling of
    /// transmitted light (initialised from the table).
    pub eta: f32,
    /// Transport mode (radiance by default).
    pub mode: TransportMode,
}

#[inline]
fn finite3(a: [f32; 3]) -> bool {
    a[0].is_finite() && a[1].is_finite() && a[2].is_finite()
}

/// Cosine of the azimuth between `a` and `b` (1 if `a` has no azimuth; a
/// vertical `b` is taken to have azimuth 0, matching `sample`).
fn cos_dphi(a: [f32; 3], b: [f32; 3]) -> f64 {
    let (ax, ay) = (a[0] as f64, a[1] as f64);
    let (mut bx, mut by) = (b[0] as f64, b[1] as f64);
    let la = ax * ax + ay * ay;
    let mut lb = bx * bx + by * by;
    if !(la > 0.0) {
        return 1.0;
    }
    if !(lb > 0.0) {
        bx = 1.0;
        by = 0.0;
        lb = 1.0;
    }
    ((ax * bx + ay * by) / (la * lb).sqrt()).clamp(-1.0, 1.0)
}

impl<'a> FourierBsdf<'a> {
    /// A Fourier BSDF for radiance transport, with `eta` taken from the table.
    pub fn new(table: &'a FourierTable) -> Self {
        FourierBsdf {
            table,
            eta: table.eta,
            mode: TransportMode::Radiance,
        }
    }

    fn weights_pair(&self, mu_i: f32, mu_o: f32) -> Option<(Weights, Weights)> {
        Some((self.table.weights(mu_i)?, self.table.weights(mu_o)?))
    }

    fn scale(&self, mu_i: f64, mu_o: f64) -> f64 {
        let mut scale = if mu_i != 0.0 { 1.0 / mu_i.abs() } else { 0.0 };
        if self.mode == TransportMode::Radiance && mu_i * mu_o > 0.0 {
            let e = if mu_i > 0.0 {
                1.0 / self.eta as f64
            } else {
                self.eta as f64
            };
            scale *= e * e;
        }
        scale
    }

    /// BSDF value (no cosine factor). Zero for non-finite input or elevations
    /// outside the table's μ range.
    pub fn f(&self, wo: [f32; 3], wi: [f32; 3]) -> [f32; 3] {
        if !finite3(wo) || !finite3(wi) {
            return [0.0; 3];
        }
        let mu_i = -wi[2];
        let mu_o = wo[2];
        let cos_phi = cos_dphi([-wi[0], -wi[1], -wi[2]], wo);
        let Some((w_i, w_o)) = self.weights_pair(mu_i, mu_o) else {
            return [0.0; 3];
        };
        let t = self.table;
        let mut ch = [0.0f64; 3];
        for (b, &wob) in w_o.1.iter().enumerate() {
            for (a, &wia) in w_i.1.iter().enumerate() {
                let w = (wia * wob) as f64;
                if w == 0.0 {
                    continue;
                }
                for (c, acc) in ch.iter_mut().enumerate().take(t.n_channels) {
                    *acc +=
                        w * fourier(t.entry(w_i.0 + a as isize, w_o.0 + b as isize, c), cos_phi);
                }
            }
        }
        let y = ch[0].max(0.0);
        let scale = self.scale(mu_i as f64, mu_o as f64);
        let out = if t.n_channels == 1 {
            [(y * scale) as f32; 3]
        } else {
            let (r, bl) = (ch[1], ch[2]);
            let g = (y - LUM_R * r - LUM_B * bl) / LUM_G;
            [
                (r.max(0.0) * scale) as f32,
                (g.max(0.0) * scale) as f32,
                (bl.max(0.0) * scale) as f32,
            ]
        };
        if finite3(out) {
            out
        } else {
            [0.0; 3]
        }
    }

    /// Solid-angle density with which [`FourierBsdf::sample`] returns `wi`:
    /// the interpolated luminance `Y(μi, μo, φ)` divided by its integral.
    pub fn pdf(&self, wo: [f32; 3], wi: [f32; 3]) -> f32 {
        if !finite3(wo) || !finite3(wi) {
            return 0.0;
        }
        let mu_i = -wi[2];
        let mu_o = wo[2];
        let cos_phi = cos_dphi([-wi[0], -wi[1], -wi[2]], wo);
        let Some((w_i, w_o)) = self.weights_pair(mu_i, mu_o) else {
            return 0.0;
        };
        let t = self.table;
        let mut y = 0.0f64;
        for (b, &wob) in w_o.1.iter().enumerate() {
            for (a, &wia) in w_i.1.iter().enumerate() {
                let w = (wia * wob) as f64;
                if w != 0.0 {
                    y += w * fourier(t.entry(w_i.0 + a as isize, w_o.0 + b as isize, 0), cos_phi);
                }
            }
        }
        let n = t.mu.len();
        let rho = t.interp_rows(&t.cdf, &w_o, n - 1) * 2.0 * PI64;
        if rho > 0.0 && y > 0.0 {
            let p = (y / rho) as f32;
            if p.is_finite() {
                p
            } else {
                0.0
            }
        } else {
            0.0
        }
    }

    /// Samples μi from the stored marginal CDF (Catmull-Rom interpolated in μo
    /// and μi), then φ by inverting the combined luminance Fourier series.
    /// `u[1]` drives μi, `u[0]` drives φ (as in pbrt-v3).
    pub fn sample(&self, wo: [f32; 3], u: [f32; 2]) -> Option<Sample> {
        if !finite3(wo) {
            return None;
        }
        let mu_o = wo[2];
        let t = self.table;
        let w_o = t.weights(mu_o)?;
        let u1 = if u[1].is_nan() {
            0.0
        } else {
            u[1].clamp(0.0, 1.0)
        } as f64;
        let u0 = if u[0].is_nan() {
            0.0
        } else {
            u[0].clamp(0.0, 1.0)
        } as f64;
        let (mu_i, _) = t.sample_mu(&w_o, u1)?;
        let w_i = t.weights(mu_i)?;
        let phi = t.sample_phi(&w_i, &w_o, u0)?;

        // -wi has elevation cosine mu_i and azimuth that of wo plus phi.
        let (ox, oy) = (wo[0] as f64, wo[1] as f64);
        let lo = (ox * ox + oy * oy).sqrt();
        let (cx, cy) = if lo > 0.0 {
            (ox / lo, oy / lo)
        } else {
            (1.0, 0.0)
        };
        let mi = mu_i as f64;
        let sin_i = (1.0 - mi * mi).max(0.0).sqrt();
        let (sp, cp) = phi.sin_cos();
        let neg_wi = [sin_i * (cp * cx - sp * cy), sin_i * (sp * cx + cp * cy), mi];
        let l = (neg_wi[0] * neg_wi[0] + neg_wi[1] * neg_wi[1] + neg_wi[2] * neg_wi[2]).sqrt();
        if !(l > 0.0) {
            return None;
        }
        let wi = [
            (-neg_wi[0] / l) as f32,
            (-neg_wi[1] / l) as f32,
            (-neg_wi[2] / l) as f32,
        ];
        if !finite3(wi) {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        if !(pdf > 0.0) {
            return None;
        }
        let flags = if mu_i * mu_o > 0.0 {
            TRANSMISSION | GLOSSY
        } else {
            REFLECTION | GLOSSY
        };
        Some(Sample {
            wi,
            f: self.f(wo, wi),
            pdf,
            flags,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catmull_rom_weights_reproduce_linear_functions() {
        let nodes = [-1.0f32, -0.7, -0.2, 0.0, 0.1, 0.5, 0.9, 1.0];
        let f = |x: f32| 0.3 - 1.7 * x;
        for k in 0..=200 {
            let x = -1.0 + 2.0 * k as f32 / 200.0;
            let (off, w) = catmull_rom_weights(&nodes, x).unwrap();
            let sum: f32 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-5);
            let mut v = 0.0;
            for (j, wj) in w.iter().enumerate() {
                let idx = off + j as isize;
                if *wj != 0.0 {
                    v += wj * f(nodes[idx as usize]);
                }
            }
            assert!((v - f(x)).abs() < 1e-5, "{x}: {v} vs {}", f(x));
        }
        // Exactly a node: unit weight on it.
        let (off, w) = catmull_rom_weights(&nodes, 0.1).unwrap();
        assert_eq!((off, w), (3, [0.0, 1.0, 0.0, 0.0]));
        assert!(catmull_rom_weights(&nodes, 1.0001).is_none());
        assert!(catmull_rom_weights(&nodes, f32::NAN).is_none());
        assert!(catmull_rom_weights(&[0.5], 0.5).is_none());
    }

    #[test]
    fn find_interval_clamps() {
        let v = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(find_interval(4, |i| v[i] <= -1.0), 0);
        assert_eq!(find_interval(4, |i| v[i] <= 0.5), 0);
        assert_eq!(find_interval(4, |i| v[i] <= 2.0), 2);
        assert_eq!(find_interval(4, |i| v[i] <= 9.0), 2);
    }

    #[test]
    fn fourier_series_and_integral() {
        let a = [0.5f32, 0.25, -0.1];
        let phi = 1.1f64;
        let want = 0.5 + 0.25 * phi.cos() - 0.1 * (2.0 * phi).cos();
        assert!((fourier(&a, phi.cos()) - want).abs() < 1e-7);
        let (big_f, f) = fourier_integral(&a, phi);
        let want_int = 0.5 * phi + 0.25 * phi.sin() - 0.05 * (2.0 * phi).sin();
        assert!((big_f - want_int).abs() < 1e-7 && (f - want).abs() < 1e-7);
    }
}
