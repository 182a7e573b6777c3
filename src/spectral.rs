//! Spectral utilities for an RGB renderer that must match pbrt-v3's colours.
//!
//! This module converts tabulated spectra (as they appear in pbrt-v3 scene
//! files: `"spectrum"` parameters, `.spd` files, `"blackbody"` parameters and
//! the default copper of the `metal` material) to linear sRGB, following the
//! same numerical recipe as pbrt-v3's default RGB build:
//!
//! 1. the spectrum's sample pairs are sorted by wavelength;
//! 2. the piecewise-linear interpolant (clamped to the end values outside the
//!    sampled range) is evaluated at the 471 CIE wavelengths 360, 361, …,
//!    830 nm and weighted by the CIE 1931 2° colour matching functions;
//! 3. the sums are scaled by `(830 − 360) / (CIE_Y_INTEGRAL · 471)`;
//! 4. XYZ is converted to linear sRGB (Rec. 709 primaries, D65 white) with
//!    the usual 3×3 matrix.
//!
//! Note that step 3 means that a constant spectrum of value 1 has
//! `Y = 470 / 471 ≈ 0.99788`, not exactly 1; this is what pbrt-v3 computes.
//!
//! The module depends only on `std`, contains no `unsafe` code, and does not
//! panic on any input.
//!
//! # Data sources
//!
//! * CIE 1931 2° standard observer colour matching functions, 360–830 nm at
//!   1 nm: CIE 15:2004 / CIE 018:2019 data as distributed by the Colour &
//!   Vision Research Laboratory (CVRL, UCL, <http://cvrl.ioo.ucl.ac.uk>,
//!   file `ciexyz31_1`); transcribed from the JSON copy in the public
//!   `coloria-dev/color-data` repository (`observers/cie-1931-2.json`).
//! * Complex refractive indices of metals, from the public-domain (CC0)
//!   refractiveindex.info database (`polyanskiy/refractiveindex.info-database`,
//!   `database/data-nk/main/<metal>/<author>.yml`):
//!   - Cu: H.-J. Hagemann, W. Gudat, C. Kunz, "Optical constants from the far
//!     infrared to the x-ray region: Mg, Al, Cu, Ag, Au, Bi, C, and Al2O3",
//!     J. Opt. Soc. Am. 65, 742–744 (1975) / DESY report SR-74/7 (1974).
//!     These are the copper values reproduced in Palik's *Handbook of
//!     Optical Constants of Solids* over the visible range.
//!   - Au, Ag: P. B. Johnson and R. W. Christy, "Optical constants of the
//!     noble metals", Phys. Rev. B 6, 4370–4379 (1972).
//!   - Al: K. M. McPeak et al., "Plasmonic films can easily be better: Rules
//!     and recipes", ACS Photonics 2, 326–333 (2015) (thermally evaporated
//!     Al); the 5 nm table subsampled here every 10 nm between 350 and
//!     850 nm.

use std::path::Path;

/// Integral of the CIE 1931 ȳ colour matching function over wavelength
/// (in nm), as used by pbrt-v3 to normalise spectrum → XYZ conversions.
#[allow(clippy::excessive_precision)]
pub const CIE_Y_INTEGRAL: f32 = 106.856895;

/// Number of CIE samples (360..=830 nm at 1 nm).
const N_CIE: usize = 471;
/// First CIE wavelength, in nm.
const CIE_LAMBDA_START: f64 = 360.0;
/// Last CIE wavelength, in nm.
const CIE_LAMBDA_END: f64 = 830.0;

/// Wavelength of the `i`-th CIE sample, in nm.
fn cie_lambda(i: usize) -> f64 {
    CIE_LAMBDA_START + i as f64
}

/// Converts a sampled spectrum to linear sRGB exactly as pbrt-v3's
/// `RGBSpectrum::FromSampled` does.
///
/// `lambdas` are wavelengths in nanometres and `values` the corresponding
/// spectral values; the pairs may be given in any order (they are sorted by
/// wavelength first). Between samples the spectrum is interpolated
/// linearly, and outside the sampled range it is held constant at the first
/// or last value. If the slices have different lengths only the first
/// `min(lambdas.len(), values.len())` pairs are used. Pairs whose
/// wavelength is not finite are ignored. An empty spectrum gives black.
///
/// The conversion is linear in `values`.
pub fn spd_to_rgb(lambdas: &[f32], values: &[f32]) -> [f32; 3] {
    let pairs: Vec<(f64, f64)> = lambdas
        .iter()
        .zip(values.iter())
        .map(|(&l, &v)| (f64::from(l), f64::from(v)))
        .collect();
    to_f32(pairs_to_rgb(pairs))
}

/// Filters out non-finite wavelengths, sorts by wavelength and converts to
/// linear sRGB in double precision. An empty spectrum gives black.
fn pairs_to_rgb(mut pairs: Vec<(f64, f64)>) -> [f64; 3] {
    pairs.retain(|p| p.0.is_finite());
    if pairs.is_empty() {
        return [0.0; 3];
    }
    // Stable sort, so that duplicated wavelengths keep their file order.
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    xyz_to_rgb_f64(xyz_from_sorted(&pairs))
}

/// Piecewise-linear interpolation of sorted `(wavelength, value)` pairs at
/// `lambda`, clamped to the end values (pbrt-v3's
/// `InterpolateSpectrumSamples`). `pairs` must be non-empty.
fn interpolate_sorted(pairs: &[(f64, f64)], lambda: f64) -> f64 {
    let (first, last) = match (pairs.first(), pairs.last()) {
        (Some(f), Some(l)) => (*f, *l),
        _ => return 0.0,
    };
    if lambda <= first.0 {
        return first.1;
    }
    if lambda >= last.0 {
        return last.1;
    }
    // Here first.0 < lambda < last.0, so there are at least two pairs and
    // the index of the first sample strictly above `lambda` is in 1..len.
    let hi = pairs.partition_point(|p| p.0 <= lambda);
    match (pairs.get(hi.wrapping_sub(1)), pairs.get(hi)) {
        (Some(&(l0, v0)), Some(&(l1, v1))) => {
            // l0 <= lambda < l1, hence l1 - l0 > 0.
            let t = (lambda - l0) / (l1 - l0);
            (1.0 - t) * v0 + t * v1
        }
        _ => last.1,
    }
}

/// The XYZ tristimulus values of a non-empty, sorted sampled spectrum,
/// computed with pbrt-v3's Riemann sum and normalisation.
fn xyz_from_sorted(pairs: &[(f64, f64)]) -> [f64; 3] {
    let mut xyz = [0.0f64; 3];
    let cmfs = CIE_X.iter().zip(CIE_Y.iter()).zip(CIE_Z.iter());
    for (i, ((x, y), z)) in cmfs.enumerate() {
        let v = interpolate_sorted(pairs, cie_lambda(i));
        xyz[0] += v * x;
        xyz[1] += v * y;
        xyz[2] += v * z;
    }
    let scale = (CIE_LAMBDA_END - CIE_LAMBDA_START) / (f64::from(CIE_Y_INTEGRAL) * N_CIE as f64);
    [xyz[0] * scale, xyz[1] * scale, xyz[2] * scale]
}

/// XYZ → linear sRGB, in double precision.
fn xyz_to_rgb_f64(xyz: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = xyz;
    [
        3.240479 * x - 1.537150 * y - 0.498535 * z,
        -0.969256 * x + 1.875991 * y + 0.041556 * z,
        0.055648 * x - 0.204043 * y + 1.057311 * z,
    ]
}

/// Narrows a double-precision triple to `f32`.
fn to_f32(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

/// Converts CIE XYZ to linear sRGB (Rec. 709 primaries, D65 white), with
/// the matrix used by pbrt-v3.
pub fn xyz_to_rgb(xyz: [f32; 3]) -> [f32; 3] {
    to_f32(xyz_to_rgb_f64([
        f64::from(xyz[0]),
        f64::from(xyz[1]),
        f64::from(xyz[2]),
    ]))
}

/// Converts linear sRGB (Rec. 709 primaries, D65 white) to CIE XYZ, with
/// the matrix used by pbrt-v3.
pub fn rgb_to_xyz(rgb: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = rgb;
    [
        0.412453 * r + 0.357580 * g + 0.180423 * b,
        0.212671 * r + 0.715160 * g + 0.072169 * b,
        0.019334 * r + 0.119193 * g + 0.950227 * b,
    ]
}

/// Luminance (CIE Y) of a linear sRGB colour.
pub fn luminance(rgb: [f32; 3]) -> f32 {
    0.212671 * rgb[0] + 0.715160 * rgb[1] + 0.072169 * rgb[2]
}

/// Speed of light in vacuum, m/s (value used by pbrt-v3).
const SPEED_OF_LIGHT: f64 = 299_792_458.0;
/// Planck constant, J·s (CODATA 2010, as in pbrt-v3).
const PLANCK: f64 = 6.62606957e-34;
/// Boltzmann constant, J/K (CODATA 2010, as in pbrt-v3).
const BOLTZMANN: f64 = 1.3806488e-23;
/// Wien's displacement constant, m·K (as in pbrt-v3).
const WIEN: f64 = 2.8977721e-3;

/// Planck's law: spectral radiance of a black body at `lambda_m` metres and
/// `t` kelvin.
fn planck(lambda_m: f64, t: f64) -> f64 {
    let c = SPEED_OF_LIGHT;
    let l5 = lambda_m.powi(5);
    let denom = l5 * ((PLANCK * c) / (lambda_m * BOLTZMANN * t)).exp_m1();
    (2.0 * PLANCK * c * c) / denom
}

/// Linear sRGB of a black body at `temperature_k` kelvin, as pbrt-v3
/// computes for a `"blackbody"` parameter with scale 1.
///
/// Planck's law is sampled at the 471 CIE wavelengths, divided by its value
/// at the peak wavelength given by Wien's displacement law (so the spectrum
/// has maximum 1), and converted with [`spd_to_rgb`]'s method. Multiply the
/// result by the parameter's scale. Non-positive or non-finite temperatures
/// give black.
pub fn blackbody_rgb(temperature_k: f32) -> [f32; 3] {
    let t = f64::from(temperature_k);
    if !(t.is_finite() && t > 0.0) {
        return [0.0; 3];
    }
    let peak = planck(WIEN / t, t);
    if !(peak.is_finite() && peak > 0.0) {
        // Temperatures so low that the radiance underflows.
        return [0.0; 3];
    }
    let pairs: Vec<(f64, f64)> = (0..N_CIE)
        .map(|i| {
            let l = cie_lambda(i);
            let v = planck(l * 1e-9, t) / peak;
            (l, if v.is_finite() { v } else { 0.0 })
        })
        .collect();
    to_f32(xyz_to_rgb_f64(xyz_from_sorted(&pairs)))
}

/// Parses the text of a pbrt `.spd` file into `(wavelengths, values)`.
///
/// The file is a sequence of numbers separated by any whitespace
/// (including newlines), read as `wavelength value` pairs; `#` starts a
/// comment that runs to the end of the line. Errors (returned as a message
/// that names the 1-based line number) are: a token that is not a finite
/// number, an odd number of values, and a file with no values at all. A
/// single pair is accepted (a constant spectrum). The pairs are returned in
/// file order; [`spd_to_rgb`] sorts them.
///
/// pbrt-v3 itself only warns about (and drops) a trailing unpaired value;
/// this function treats it as an error.
pub fn parse_spd(text: &str) -> Result<(Vec<f32>, Vec<f32>), String> {
    let mut lambdas = Vec::new();
    let mut values = Vec::new();
    let mut pending: Option<f32> = None;
    let mut last_line = 0usize;
    for (idx, raw_line) in text.lines().enumerate() {
        let line_no = idx + 1;
        let content = match raw_line.find('#') {
            Some(pos) => raw_line.get(..pos).unwrap_or(""),
            None => raw_line,
        };
        for token in content.split_whitespace() {
            let x: f32 = token
                .parse()
                .map_err(|_| format!("line {line_no}: expected a number, found \"{token}\""))?;
            if !x.is_finite() {
                return Err(format!(
                    "line {line_no}: value \"{token}\" is not a finite number"
                ));
            }
            last_line = line_no;
            match pending.take() {
                None => pending = Some(x),
                Some(l) => {
                    lambdas.push(l);
                    values.push(x);
                }
            }
        }
    }
    if pending.is_some() {
        return Err(format!(
            "line {last_line}: odd number of values ({}): the last wavelength has no value",
            2 * lambdas.len() + 1
        ));
    }
    if lambdas.is_empty() {
        return Err(format!(
            "line {}: end of input without any wavelength/value pairs",
            text.lines().count().max(1)
        ));
    }
    Ok((lambdas, values))
}

/// Reads and parses a pbrt `.spd` file (see [`parse_spd`]).
///
/// I/O failures and parse errors are returned as messages that include the
/// path. Bytes that are not valid UTF-8 are reported as bad tokens.
pub fn read_spd_file(path: &Path) -> Result<(Vec<f32>, Vec<f32>), String> {
    let bytes = crate::fileio::read_regular_file(path)
        .map_err(|e| format!("{}: cannot read file: {e}", path.display()))?;
    let text = String::from_utf8_lossy(&bytes);
    parse_spd(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Converts a `(wavelength nm, n, k)` table to RGB `(eta, k)`.
fn nk_table_to_rgb(table: &[(f64, f64, f64)]) -> ([f32; 3], [f32; 3]) {
    let n = table.iter().map(|r| (r.0, r.1)).collect();
    let k = table.iter().map(|r| (r.0, r.2)).collect();
    (to_f32(pairs_to_rgb(n)), to_f32(pairs_to_rgb(k)))
}

/// RGB `(eta, k)` of copper: the default of pbrt-v3's `metal` material.
///
/// Computed from measured copper optical constants (Hagemann, Gudat & Kunz
/// 1974/75, the data reproduced in Palik's handbook; 282–1240 nm) with the
/// same conversion as [`spd_to_rgb`].
pub fn copper_eta_k() -> ([f32; 3], [f32; 3]) {
    nk_table_to_rgb(&CU_HAGEMANN)
}

/// RGB `(eta, k)` of a named metal, converted from measured optical
/// constants with the same method as [`spd_to_rgb`].
///
/// Recognised names (ASCII case-insensitive): `"Cu"` (Hagemann et al.,
/// identical to [`copper_eta_k`]), `"Au"` and `"Ag"` (Johnson & Christy
/// 1972), `"Al"` (McPeak et al. 2015). Other names give `None`.
pub fn named_metal(name: &str) -> Option<([f32; 3], [f32; 3])> {
    let table: &[(f64, f64, f64)] = if name.eq_ignore_ascii_case("cu") {
        &CU_HAGEMANN
    } else if name.eq_ignore_ascii_case("au") {
        &AU_JOHNSON_CHRISTY
    } else if name.eq_ignore_ascii_case("ag") {
        &AG_JOHNSON_CHRISTY
    } else if name.eq_ignore_ascii_case("al") {
        &AL_MCPEAK
    } else {
        return None;
    };
    Some(nk_table_to_rgb(table))
}
// ---------------------------------------------------------------------------
// Measured optical constants of metals: (wavelength in nm, n, k).
// Source: refractiveindex.info database (CC0), wavelengths converted from um.
// ---------------------------------------------------------------------------

/// Copper, Hagemann, Gudat & Kunz (1974), `data-nk/main/Cu/Hagemann.yml`.
const CU_HAGEMANN: [(f64, f64, f64); 22] = [
    (281.8, 1.487, 1.64),
    (295.2, 1.419, 1.64),
    (310.0, 1.344, 1.72),
    (326.3, 1.336, 1.81),
    (344.4, 1.310, 1.87),
    (364.7, 1.270, 1.95),
    (387.5, 1.232, 2.07),
    (413.3, 1.184, 2.21),
    (442.8, 1.169, 2.36),
    (476.9, 1.152, 2.50),
    (516.6, 1.121, 2.60),
    (539.1, 1.037, 2.59),
    (563.6, 0.826, 2.60),
    (590.4, 0.468, 2.81),
    (619.9, 0.272, 3.24),
    (652.5, 0.214, 3.67),
    (670.2, 0.215, 3.86),
    (688.8, 0.213, 4.05),
    (708.5, 0.214, 4.24),
    (729.3, 0.223, 4.43),
    (826.6, 0.260, 5.26),
    (1240.0, 0.433, 8.46),
];

/// Gold, Johnson & Christy (1972), `data-nk/main/Au/Johnson.yml`.
const AU_JOHNSON_CHRISTY: [(f64, f64, f64); 24] = [
    (292.4, 1.49, 1.878),
    (300.9, 1.53, 1.889),
    (310.7, 1.53, 1.893),
    (320.4, 1.54, 1.898),
    (331.5, 1.48, 1.883),
    (342.5, 1.48, 1.871),
    (354.2, 1.50, 1.866),
    (367.9, 1.48, 1.895),
    (381.5, 1.46, 1.933),
    (397.4, 1.47, 1.952),
    (413.3, 1.46, 1.958),
    (430.5, 1.45, 1.948),
    (450.9, 1.38, 1.914),
    (471.4, 1.31, 1.849),
    (495.9, 1.04, 1.833),
    (520.9, 0.62, 2.081),
    (548.6, 0.43, 2.455),
    (582.1, 0.29, 2.863),
    (616.8, 0.21, 3.272),
    (659.5, 0.14, 3.697),
    (704.5, 0.13, 4.103),
    (756.0, 0.14, 4.542),
    (821.1, 0.16, 5.083),
    (892.0, 0.17, 5.663),
];

/// Silver, Johnson & Christy (1972), `data-nk/main/Ag/Johnson.yml`.
const AG_JOHNSON_CHRISTY: [(f64, f64, f64); 24] = [
    (292.4, 1.39, 1.161),
    (300.9, 1.34, 0.964),
    (310.7, 1.13, 0.616),
    (320.4, 0.81, 0.392),
    (331.5, 0.17, 0.829),
    (342.5, 0.14, 1.142),
    (354.2, 0.10, 1.419),
    (367.9, 0.07, 1.657),
    (381.5, 0.05, 1.864),
    (397.4, 0.05, 2.070),
    (413.3, 0.05, 2.275),
    (430.5, 0.04, 2.462),
    (450.9, 0.04, 2.657),
    (471.4, 0.05, 2.869),
    (495.9, 0.05, 3.093),
    (520.9, 0.05, 3.324),
    (548.6, 0.06, 3.586),
    (582.1, 0.05, 3.858),
    (616.8, 0.06, 4.152),
    (659.5, 0.05, 4.483),
    (704.5, 0.04, 4.838),
    (756.0, 0.03, 5.242),
    (821.1, 0.04, 5.727),
    (892.0, 0.04, 6.312),
];

/// Aluminium, McPeak et al. (2015), `data-nk/main/Al/McPeak.yml`, every
/// second row (10 nm steps) between 350 and 850 nm.
const AL_MCPEAK: [(f64, f64, f64); 51] = [
    (350.0, 0.28349792, 3.663518946),
    (360.0, 0.300125667, 3.776251503),
    (370.0, 0.317597538, 3.889198914),
    (380.0, 0.335956002, 4.002607455),
    (390.0, 0.354901676, 4.114238107),
    (400.0, 0.375150842, 4.226433266),
    (410.0, 0.396086448, 4.336805792),
    (420.0, 0.417647849, 4.447407079),
    (430.0, 0.440996226, 4.559109307),
    (440.0, 0.464232752, 4.669101846),
    (450.0, 0.489220122, 4.778319404),
    (460.0, 0.514817248, 4.887948117),
    (470.0, 0.53987657, 4.997345967),
    (480.0, 0.568005038, 5.105940631),
    (490.0, 0.596705366, 5.212874187),
    (500.0, 0.625686295, 5.320477736),
    (510.0, 0.655709839, 5.428163169),
    (520.0, 0.688336416, 5.535955836),
    (530.0, 0.720793584, 5.641767754),
    (540.0, 0.75446839, 5.746496546),
    (550.0, 0.789405353, 5.851936501),
    (560.0, 0.829205097, 5.958236408),
    (570.0, 0.867376853, 6.060226283),
    (580.0, 0.908569739, 6.165184423),
    (590.0, 0.948955518, 6.267417058),
    (600.0, 0.992465612, 6.368986418),
    (610.0, 1.038145667, 6.46681888),
    (620.0, 1.088160063, 6.566589093),
    (630.0, 1.136328574, 6.66312559),
    (640.0, 1.190265203, 6.759417967),
    (650.0, 1.246364405, 6.852329839),
    (660.0, 1.304382818, 6.942363757),
    (670.0, 1.365410391, 7.031951759),
    (680.0, 1.426024482, 7.116287362),
    (690.0, 1.493230683, 7.197481356),
    (700.0, 1.559751729, 7.27391404),
    (710.0, 1.631621525, 7.34575992),
    (720.0, 1.706780893, 7.414249862),
    (730.0, 1.786398844, 7.475374294),
    (740.0, 1.872189153, 7.528352557),
    (750.0, 1.958355454, 7.571403838),
    (760.0, 2.054224115, 7.599462923),
    (770.0, 2.144528834, 7.61216158),
    (780.0, 2.231500036, 7.603853787),
    (790.0, 2.314643646, 7.572223927),
    (800.0, 2.373653298, 7.522581337),
    (810.0, 2.409296598, 7.449477169),
    (820.0, 2.410049326, 7.369351244),
    (830.0, 2.375277499, 7.288411569),
    (840.0, 2.301774531, 7.225729444),
    (850.0, 2.204898553, 7.188085811),
];

// ---------------------------------------------------------------------------
// CIE 1931 2-degree colour matching functions, 360..=830 nm at 1 nm.
// Source: CVRL (http://cvrl.ioo.ucl.ac.uk) `ciexyz31_1`, via the public
// repository coloria-dev/color-data, file observers/cie-1931-2.json.
// ---------------------------------------------------------------------------

/// CIE 1931 x̄(λ), λ = 360..=830 nm (six values per line, 360 nm first).
#[rustfmt::skip]
const CIE_X: [f64; N_CIE] = [
    0.0001299, 0.000145847, 0.0001638021, 0.0001840037, 0.0002066902, 0.0002321,
    0.000260728, 0.000293075, 0.000329388, 0.000369914, 0.0004149, 0.0004641587,
    0.000518986, 0.000581854, 0.0006552347, 0.0007416, 0.0008450296, 0.0009645268,
    0.001094949, 0.001231154, 0.001368, 0.00150205, 0.001642328, 0.001802382,
    0.001995757, 0.002236, 0.002535385, 0.002892603, 0.003300829, 0.003753236,
    0.004243, 0.004762389, 0.005330048, 0.005978712, 0.006741117, 0.00765,
    0.008751373, 0.01002888, 0.0114217, 0.01286901, 0.01431, 0.01570443,
    0.01714744, 0.01878122, 0.02074801, 0.02319, 0.02620736, 0.02978248,
    0.03388092, 0.03846824, 0.04351, 0.0489956, 0.0550226, 0.0617188,
    0.069212, 0.07763, 0.08695811, 0.09717672, 0.1084063, 0.1207672,
    0.13438, 0.1493582, 0.1653957, 0.1819831, 0.198611, 0.21477,
    0.2301868, 0.2448797, 0.2587773, 0.2718079, 0.2839, 0.2949438,
    0.3048965, 0.3137873, 0.3216454, 0.3285, 0.3343513, 0.3392101,
    0.3431213, 0.3461296, 0.34828, 0.3495999, 0.3501474, 0.350013,
    0.349287, 0.34806, 0.3463733, 0.3442624, 0.3418088, 0.3390941,
    0.3362, 0.3331977, 0.3300411, 0.3266357, 0.3228868, 0.3187,
    0.3140251, 0.308884, 0.3032904, 0.2972579, 0.2908, 0.2839701,
    0.2767214, 0.2689178, 0.2604227, 0.2511, 0.2408475, 0.2298512,
    0.2184072, 0.2068115, 0.19536, 0.1842136, 0.1733273, 0.1626881,
    0.1522833, 0.1421, 0.1321786, 0.1225696, 0.1132752, 0.1042979,
    0.09564, 0.08729955, 0.07930804, 0.07171776, 0.06458099, 0.05795001,
    0.05186211, 0.04628152, 0.04115088, 0.03641283, 0.03201, 0.0279172,
    0.0241444, 0.020687, 0.0175404, 0.0147, 0.01216179, 0.00991996,
    0.00796724, 0.006296346, 0.0049, 0.003777173, 0.00294532, 0.00242488,
    0.002236293, 0.0024, 0.00292552, 0.00383656, 0.00517484, 0.00698208,
    0.0093, 0.01214949, 0.01553588, 0.01947752, 0.02399277, 0.0291,
    0.03481485, 0.04112016, 0.04798504, 0.05537861, 0.06327, 0.07163501,
    0.08046224, 0.08973996, 0.09945645, 0.1096, 0.1201674, 0.1311145,
    0.1423679, 0.1538542, 0.1655, 0.1772571, 0.18914, 0.2011694,
    0.2133658, 0.2257499, 0.2383209, 0.2510668, 0.2639922, 0.2771017,
    0.2904, 0.3038912, 0.3175726, 0.3314384, 0.3454828, 0.3597,
    0.3740839, 0.3886396, 0.4033784, 0.4183115, 0.4334499, 0.4487953,
    0.464336, 0.480064, 0.4959713, 0.5120501, 0.5282959, 0.5446916,
    0.5612094, 0.5778215, 0.5945, 0.6112209, 0.6279758, 0.6447602,
    0.6615697, 0.6784, 0.6952392, 0.7120586, 0.7288284, 0.7455188,
    0.7621, 0.7785432, 0.7948256, 0.8109264, 0.8268248, 0.8425,
    0.8579325, 0.8730816, 0.8878944, 0.9023181, 0.9163, 0.9297995,
    0.9427984, 0.9552776, 0.9672179, 0.9786, 0.9893856, 0.9995488,
    1.0090892, 1.0180064, 1.0263, 1.0339827, 1.040986, 1.047188,
    1.0524667, 1.0567, 1.0597944, 1.0617992, 1.0628068, 1.0629096,
    1.0622, 1.0607352, 1.0584436, 1.0552244, 1.0509768, 1.0456,
    1.0390369, 1.0313608, 1.0226662, 1.0130477, 1.0026, 0.9913675,
    0.9793314, 0.9664916, 0.9528479, 0.9384, 0.923194, 0.907244,
    0.890502, 0.87292, 0.8544499, 0.835084, 0.814946, 0.794186,
    0.772954, 0.7514, 0.7295836, 0.7075888, 0.6856022, 0.6638104,
    0.6424, 0.6215149, 0.6011138, 0.5811052, 0.5613977, 0.5419,
    0.5225995, 0.5035464, 0.4847436, 0.4661939, 0.4479, 0.4298613,
    0.412098, 0.394644, 0.3775333, 0.3608, 0.3444563, 0.3285168,
    0.3130192, 0.2980011, 0.2835, 0.2695448, 0.2561184, 0.2431896,
    0.2307272, 0.2187, 0.2070971, 0.1959232, 0.1851708, 0.1748323,
    0.1649, 0.1553667, 0.14623, 0.13749, 0.1291467, 0.1212,
    0.1136397, 0.106465, 0.09969044, 0.09333061, 0.0874, 0.08190096,
    0.07680428, 0.07207712, 0.06768664, 0.0636, 0.05980685, 0.05628216,
    0.05297104, 0.04981861, 0.04677, 0.04378405, 0.04087536, 0.03807264,
    0.03540461, 0.0329, 0.03056419, 0.02838056, 0.02634484, 0.02445275,
    0.0227, 0.02108429, 0.01959988, 0.01823732, 0.01698717, 0.01584,
    0.01479064, 0.01383132, 0.01294868, 0.0121292, 0.01135916, 0.01062935,
    0.009938846, 0.009288422, 0.008678854, 0.008110916, 0.007582388, 0.007088746,
    0.006627313, 0.006195408, 0.005790346, 0.005409826, 0.005052583, 0.004717512,
    0.004403507, 0.004109457, 0.003833913, 0.003575748, 0.003334342, 0.003109075,
    0.002899327, 0.002704348, 0.00252302, 0.002354168, 0.002196616, 0.00204919,
    0.00191096, 0.001781438, 0.00166011, 0.001546459, 0.001439971, 0.001340042,
    0.001246275, 0.001158471, 0.00107643, 0.0009999493, 0.0009287358, 0.0008624332,
    0.0008007503, 0.000743396, 0.0006900786, 0.0006405156, 0.0005945021, 0.0005518646,
    0.000512429, 0.0004760213, 0.0004424536, 0.0004115117, 0.0003829814, 0.0003566491,
    0.0003323011, 0.0003097586, 0.0002888871, 0.0002695394, 0.0002515682, 0.0002348261,
    0.000219171, 0.0002045258, 0.0001908405, 0.0001780654, 0.0001661505, 0.0001550236,
    0.0001446219, 0.0001349098, 0.000125852, 0.000117413, 0.0001095515, 0.0001022245,
    9.539445e-05, 8.90239e-05, 8.307527e-05, 7.751269e-05, 7.231304e-05, 6.745778e-05,
    6.292844e-05, 5.870652e-05, 5.477028e-05, 5.109918e-05, 4.767654e-05, 4.448567e-05,
    4.150994e-05, 3.873324e-05, 3.614203e-05, 3.372352e-05, 3.146487e-05, 2.935326e-05,
    2.737573e-05, 2.552433e-05, 2.379376e-05, 2.21787e-05, 2.067383e-05, 1.927226e-05,
    1.79664e-05, 1.674991e-05, 1.561648e-05, 1.455977e-05, 1.357387e-05, 1.265436e-05,
    1.179723e-05, 1.099844e-05, 1.025398e-05, 9.559646e-06, 8.912044e-06, 8.308358e-06,
    7.745769e-06, 7.221456e-06, 6.732475e-06, 6.276423e-06, 5.851304e-06, 5.455118e-06,
    5.085868e-06, 4.741466e-06, 4.420236e-06, 4.120783e-06, 3.841716e-06, 3.581652e-06,
    3.339127e-06, 3.112949e-06, 2.902121e-06, 2.705645e-06, 2.522525e-06, 2.351726e-06,
    2.192415e-06, 2.043902e-06, 1.905497e-06, 1.776509e-06, 1.656215e-06, 1.544022e-06,
    1.43944e-06, 1.341977e-06, 1.251141e-06,
];

/// CIE 1931 ȳ(λ), λ = 360..=830 nm (six values per line, 360 nm first).
#[rustfmt::skip]
const CIE_Y: [f64; N_CIE] = [
    3.917e-06, 4.393581e-06, 4.929604e-06, 5.532136e-06, 6.208245e-06, 6.965e-06,
    7.813219e-06, 8.767336e-06, 9.839844e-06, 1.104323e-05, 1.239e-05, 1.388641e-05,
    1.555728e-05, 1.744296e-05, 1.958375e-05, 2.202e-05, 2.483965e-05, 2.804126e-05,
    3.153104e-05, 3.521521e-05, 3.9e-05, 4.28264e-05, 4.69146e-05, 5.15896e-05,
    5.71764e-05, 6.4e-05, 7.234421e-05, 8.221224e-05, 9.350816e-05, 0.0001061361,
    0.00012, 0.000134984, 0.000151492, 0.000170208, 0.000191816, 0.000217,
    0.0002469067, 0.00028124, 0.00031852, 0.0003572667, 0.000396, 0.0004337147,
    0.000473024, 0.000517876, 0.0005722187, 0.00064, 0.00072456, 0.0008255,
    0.00094116, 0.00106988, 0.00121, 0.001362091, 0.001530752, 0.001720368,
    0.001935323, 0.00218, 0.0024548, 0.002764, 0.0031178, 0.0035264,
    0.004, 0.00454624, 0.00515932, 0.00582928, 0.00654616, 0.0073,
    0.008086507, 0.00890872, 0.00976768, 0.01066443, 0.0116, 0.01257317,
    0.01358272, 0.01462968, 0.01571509, 0.01684, 0.01800736, 0.01921448,
    0.02045392, 0.02171824, 0.023, 0.02429461, 0.02561024, 0.02695857,
    0.02835125, 0.0298, 0.03131083, 0.03288368, 0.03452112, 0.03622571,
    0.038, 0.03984667, 0.041768, 0.043766, 0.04584267, 0.048,
    0.05024368, 0.05257304, 0.05498056, 0.05745872, 0.06, 0.06260197,
    0.06527752, 0.06804208, 0.07091109, 0.0739, 0.077016, 0.0802664,
    0.0836668, 0.0872328, 0.09098, 0.09491755, 0.09904584, 0.1033674,
    0.1078846, 0.1126, 0.117532, 0.1226744, 0.1279928, 0.1334528,
    0.13902, 0.1446764, 0.1504693, 0.1564619, 0.1627177, 0.1693,
    0.1762431, 0.1835581, 0.1912735, 0.199418, 0.20802, 0.2171199,
    0.2267345, 0.2368571, 0.2474812, 0.2586, 0.2701849, 0.2822939,
    0.2950505, 0.308578, 0.323, 0.3384021, 0.3546858, 0.3716986,
    0.3892875, 0.4073, 0.4256299, 0.4443096, 0.4633944, 0.4829395,
    0.503, 0.5235693, 0.544512, 0.56569, 0.5869653, 0.6082,
    0.6293456, 0.6503068, 0.6708752, 0.6908424, 0.71, 0.7281852,
    0.7454636, 0.7619694, 0.7778368, 0.7932, 0.8081104, 0.8224962,
    0.8363068, 0.8494916, 0.862, 0.8738108, 0.8849624, 0.8954936,
    0.9054432, 0.9148501, 0.9237348, 0.9320924, 0.9399226, 0.9472252,
    0.954, 0.9602561, 0.9660074, 0.9712606, 0.9760225, 0.9803,
    0.9840924, 0.9874182, 0.9903128, 0.9928116, 0.9949501, 0.9967108,
    0.9980983, 0.999112, 0.9997482, 1.0, 0.9998567, 0.9993046,
    0.9983255, 0.9968987, 0.995, 0.9926005, 0.9897426, 0.9864444,
    0.9827241, 0.9786, 0.9740837, 0.9691712, 0.9638568, 0.9581349,
    0.952, 0.9454504, 0.9384992, 0.9311628, 0.9234576, 0.9154,
    0.9070064, 0.8982772, 0.8892048, 0.8797816, 0.87, 0.8598613,
    0.849392, 0.838622, 0.8275813, 0.8163, 0.8047947, 0.793082,
    0.781192, 0.7691547, 0.757, 0.7447541, 0.7324224, 0.7200036,
    0.7074965, 0.6949, 0.6822192, 0.6694716, 0.6566744, 0.6438448,
    0.631, 0.6181555, 0.6053144, 0.5924756, 0.5796379, 0.5668,
    0.5539611, 0.5411372, 0.5283528, 0.5156323, 0.503, 0.4904688,
    0.4780304, 0.4656776, 0.4534032, 0.4412, 0.42908, 0.417036,
    0.405032, 0.393032, 0.381, 0.3689184, 0.3568272, 0.3447768,
    0.3328176, 0.321, 0.3093381, 0.2978504, 0.2865936, 0.2756245,
    0.265, 0.2547632, 0.2448896, 0.2353344, 0.2260528, 0.217,
    0.2081616, 0.1995488, 0.1911552, 0.1829744, 0.175, 0.1672235,
    0.1596464, 0.1522776, 0.1451259, 0.1382, 0.1315003, 0.1250248,
    0.1187792, 0.1127691, 0.107, 0.1014762, 0.09618864, 0.09112296,
    0.08626485, 0.0816, 0.07712064, 0.07282552, 0.06871008, 0.06476976,
    0.061, 0.05739621, 0.05395504, 0.05067376, 0.04754965, 0.04458,
    0.04175872, 0.03908496, 0.03656384, 0.03420048, 0.032, 0.02996261,
    0.02807664, 0.02632936, 0.02470805, 0.0232, 0.02180077, 0.02050112,
    0.01928108, 0.01812069, 0.017, 0.01590379, 0.01483718, 0.01381068,
    0.01283478, 0.01192, 0.01106831, 0.01027339, 0.009533311, 0.008846157,
    0.00821, 0.007623781, 0.007085424, 0.006591476, 0.006138485, 0.005723,
    0.005343059, 0.004995796, 0.004676404, 0.004380075, 0.004102, 0.003838453,
    0.003589099, 0.003354219, 0.003134093, 0.002929, 0.002738139, 0.002559876,
    0.002393244, 0.002237275, 0.002091, 0.001953587, 0.00182458, 0.00170358,
    0.001590187, 0.001484, 0.001384496, 0.001291268, 0.001204092, 0.001122744,
    0.001047, 0.0009765896, 0.0009111088, 0.0008501332, 0.0007932384, 0.00074,
    0.0006900827, 0.00064331, 0.000599496, 0.0005584547, 0.00052, 0.0004839136,
    0.0004500528, 0.0004183452, 0.0003887184, 0.0003611, 0.0003353835, 0.0003114404,
    0.0002891656, 0.0002684539, 0.0002492, 0.0002313019, 0.0002146856, 0.0001992884,
    0.0001850475, 0.0001719, 0.0001597781, 0.0001486044, 0.0001383016, 0.0001287925,
    0.00012, 0.0001118595, 0.0001043224, 9.73356e-05, 9.084587e-05, 8.48e-05,
    7.914667e-05, 7.3858e-05, 6.8916e-05, 6.430267e-05, 6e-05, 5.598187e-05,
    5.22256e-05, 4.87184e-05, 4.544747e-05, 4.24e-05, 3.956104e-05, 3.691512e-05,
    3.444868e-05, 3.214816e-05, 3e-05, 2.799125e-05, 2.611356e-05, 2.436024e-05,
    2.272461e-05, 2.12e-05, 1.977855e-05, 1.845285e-05, 1.721687e-05, 1.606459e-05,
    1.499e-05, 1.398728e-05, 1.305155e-05, 1.217818e-05, 1.136254e-05, 1.06e-05,
    9.885877e-06, 9.217304e-06, 8.592362e-06, 8.009133e-06, 7.4657e-06, 6.959567e-06,
    6.487995e-06, 6.048699e-06, 5.639396e-06, 5.2578e-06, 4.901771e-06, 4.56972e-06,
    4.260194e-06, 3.971739e-06, 3.7029e-06, 3.452163e-06, 3.218302e-06, 3.0003e-06,
    2.797139e-06, 2.6078e-06, 2.43122e-06, 2.266531e-06, 2.113013e-06, 1.969943e-06,
    1.8366e-06, 1.71223e-06, 1.596228e-06, 1.48809e-06, 1.387314e-06, 1.2934e-06,
    1.20582e-06, 1.124143e-06, 1.048009e-06, 9.770578e-07, 9.1093e-07, 8.492513e-07,
    7.917212e-07, 7.380904e-07, 6.881098e-07, 6.4153e-07, 5.980895e-07, 5.575746e-07,
    5.19808e-07, 4.846123e-07, 4.5181e-07,
];

/// CIE 1931 z̄(λ), λ = 360..=830 nm (six values per line, 360 nm first).
#[rustfmt::skip]
const CIE_Z: [f64; N_CIE] = [
    0.0006061, 0.0006808792, 0.0007651456, 0.0008600124, 0.0009665928, 0.001086,
    0.001220586, 0.001372729, 0.001543579, 0.001734286, 0.001946, 0.002177777,
    0.002435809, 0.002731953, 0.003078064, 0.003486, 0.003975227, 0.00454088,
    0.00515832, 0.005802907, 0.006450001, 0.007083216, 0.007745488, 0.008501152,
    0.009414544, 0.01054999, 0.0119658, 0.01365587, 0.01558805, 0.01773015,
    0.02005001, 0.02251136, 0.02520288, 0.02827972, 0.03189704, 0.03621,
    0.04143771, 0.04750372, 0.05411988, 0.06099803, 0.06785001, 0.07448632,
    0.08136156, 0.08915364, 0.09854048, 0.1102, 0.1246133, 0.1417017,
    0.1613035, 0.1832568, 0.2074, 0.2336921, 0.2626114, 0.2947746,
    0.3307985, 0.3713, 0.4162091, 0.4654642, 0.5196948, 0.5795303,
    0.6456, 0.7184838, 0.7967133, 0.8778459, 0.959439, 1.0390501,
    1.1153673, 1.1884971, 1.2581233, 1.3239296, 1.3856, 1.4426352,
    1.4948035, 1.5421903, 1.5848807, 1.62296, 1.6564048, 1.6852959,
    1.7098745, 1.7303821, 1.74706, 1.7600446, 1.7696233, 1.7762637,
    1.7804334, 1.7826, 1.7829682, 1.7816998, 1.7791982, 1.7758671,
    1.77211, 1.7682589, 1.764039, 1.7589438, 1.7524663, 1.7441,
    1.7335595, 1.7208581, 1.7059369, 1.6887372, 1.6692, 1.6475287,
    1.6234127, 1.5960223, 1.564528, 1.5281, 1.4861114, 1.4395215,
    1.3898799, 1.3387362, 1.28764, 1.2374223, 1.1878243, 1.1387611,
    1.090148, 1.0419, 0.9941976, 0.9473473, 0.9014531, 0.8566193,
    0.8129501, 0.7705173, 0.7294448, 0.6899136, 0.6521049, 0.6162,
    0.5823286, 0.5504162, 0.5203376, 0.4919673, 0.46518, 0.4399246,
    0.4161836, 0.3938822, 0.3729459, 0.3533, 0.3348578, 0.3175521,
    0.3013375, 0.2861686, 0.272, 0.2588171, 0.2464838, 0.2347718,
    0.2234533, 0.2123, 0.2011692, 0.1901196, 0.1792254, 0.1685608,
    0.1582, 0.1481383, 0.1383758, 0.1289942, 0.1200751, 0.1117,
    0.1039048, 0.09666748, 0.08998272, 0.08384531, 0.07824999, 0.07320899,
    0.06867816, 0.06456784, 0.06078835, 0.05725001, 0.05390435, 0.05074664,
    0.04775276, 0.04489859, 0.04216, 0.03950728, 0.03693564, 0.03445836,
    0.03208872, 0.02984, 0.02771181, 0.02569444, 0.02378716, 0.02198925,
    0.0203, 0.01871805, 0.01724036, 0.01586364, 0.01458461, 0.0134,
    0.01230723, 0.01130188, 0.01037792, 0.009529306, 0.008749999, 0.0080352,
    0.0073816, 0.0067854, 0.0062428, 0.005749999, 0.0053036, 0.0048998,
    0.0045342, 0.0042024, 0.0039, 0.0036232, 0.0033706, 0.0031414,
    0.0029348, 0.002749999, 0.0025852, 0.0024386, 0.0023094, 0.0021968,
    0.0021, 0.002017733, 0.0019482, 0.0018898, 0.001840933, 0.0018,
    0.001766267, 0.0017378, 0.0017112, 0.001683067, 0.001650001, 0.001610133,
    0.0015644, 0.0015136, 0.001458533, 0.0014, 0.001336667, 0.00127,
    0.001205, 0.001146667, 0.0011, 0.0010688, 0.0010494, 0.0010356,
    0.0010212, 0.001, 0.00096864, 0.00092992, 0.00088688, 0.00084256,
    0.0008, 0.00076096, 0.00072368, 0.00068592, 0.00064544, 0.0006,
    0.0005478667, 0.0004916, 0.0004354, 0.0003834667, 0.00034, 0.0003072533,
    0.00028316, 0.00026544, 0.0002518133, 0.00024, 0.0002295467, 0.00022064,
    0.00021196, 0.0002021867, 0.00019, 0.0001742133, 0.00015564, 0.00013596,
    0.0001168533, 0.0001, 8.613333e-05, 7.46e-05, 6.5e-05, 5.693333e-05,
    4.999999e-05, 4.416e-05, 3.948e-05, 3.572e-05, 3.264e-05, 3e-05,
    2.765333e-05, 2.556e-05, 2.364e-05, 2.181333e-05, 2e-05, 1.813333e-05,
    1.62e-05, 1.42e-05, 1.213333e-05, 1e-05, 7.733333e-06, 5.4e-06,
    3.2e-06, 1.333333e-06, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 0.0, 0.0,
];

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    fn close3(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
        (0..3).all(|i| close(a[i], b[i], tol))
    }

    /// Expected RGB of a constant spectrum of value 1, computed directly
    /// from the tables and pbrt-v3's normalisation.
    fn equal_energy_rgb() -> [f32; 3] {
        let scale = 470.0 / (f64::from(CIE_Y_INTEGRAL) * 471.0);
        let sx: f64 = CIE_X.iter().sum();
        let sy: f64 = CIE_Y.iter().sum();
        let sz: f64 = CIE_Z.iter().sum();
        to_f32(xyz_to_rgb_f64([sx * scale, sy * scale, sz * scale]))
    }

    #[test]
    fn cie_table_integrates_to_y_integral() {
        assert_eq!(CIE_X.len(), 471);
        let sy: f64 = CIE_Y.iter().sum();
        let rel = (sy - f64::from(CIE_Y_INTEGRAL)).abs() / f64::from(CIE_Y_INTEGRAL);
        assert!(rel < 1e-3, "sum ybar = {sy}");
        // Known anchor values of the CIE 1931 tables.
        assert_eq!(CIE_Y[555 - 360], 1.0);
        assert_eq!(CIE_X[600 - 360], 1.0622);
        assert_eq!(CIE_Z[450 - 360], 1.77211);
        // x̄ and z̄ integrate to (nearly) the same value as ȳ: equal-energy
        // white is at chromaticity (1/3, 1/3).
        let sx: f64 = CIE_X.iter().sum();
        let sz: f64 = CIE_Z.iter().sum();
        assert!((sx / sy - 1.0).abs() < 1e-3);
        assert!((sz / sy - 1.0).abs() < 1e-3);
    }

    #[test]
    fn constant_spectrum() {
        let rgb = spd_to_rgb(&[400.0, 700.0], &[1.0, 1.0]);
        let expected = equal_energy_rgb();
        assert!(close3(rgb, expected, 1e-5), "{rgb:?} vs {expected:?}");
        // pbrt-v3's normalisation gives Y = 470/471 for a constant 1.
        let y = rgb_to_xyz(rgb)[1];
        assert!(close(y, 470.0 / 471.0, 1e-4), "Y = {y}");
        assert!(close(y, 1.0, 3e-3), "Y = {y}");
        assert!(close(luminance(rgb), y, 1e-4));
        // Equal-energy white is pinkish in sRGB (D65 white point).
        assert!(rgb[0] > 1.15 && rgb[0] < 1.25, "{rgb:?}");
        assert!(rgb[1] > 0.9 && rgb[1] < 1.0, "{rgb:?}");
        assert!(rgb[2] > 0.85 && rgb[2] < 0.95, "{rgb:?}");
        // A single sample is a constant spectrum too.
        let single = spd_to_rgb(&[550.0], &[1.0]);
        assert!(close3(single, rgb, 1e-6));
        // Samples outside 360..830 are clamped, so a one-sided range works.
        let outside = spd_to_rgb(&[100.0, 200.0], &[1.0, 1.0]);
        assert!(close3(outside, rgb, 1e-6));
    }

    #[test]
    fn empty_and_mismatched_inputs() {
        assert_eq!(spd_to_rgb(&[], &[]), [0.0; 3]);
        assert_eq!(spd_to_rgb(&[500.0], &[]), [0.0; 3]);
        assert_eq!(spd_to_rgb(&[f32::NAN], &[1.0]), [0.0; 3]);
        let a = spd_to_rgb(&[400.0, 500.0, 600.0], &[0.2, 0.7]);
        let b = spd_to_rgb(&[400.0, 500.0], &[0.2, 0.7]);
        assert_eq!(a, b);
        let c = spd_to_rgb(&[400.0, 500.0], &[0.2, 0.7, 5.0]);
        assert_eq!(a, c);
        // Non-finite values do not panic.
        let _ = spd_to_rgb(&[400.0, 500.0], &[f32::NAN, f32::INFINITY]);
        let _ = spd_to_rgb(&[f32::INFINITY, 500.0, -1.0], &[1.0, 2.0, 3.0]);
    }

    #[test]
    fn linear_in_values() {
        let l = [380.0, 450.0, 520.0, 610.0, 700.0, 780.0];
        let v = [0.1, 0.5, 0.9, 0.3, 0.7, 0.2];
        let v2: Vec<f32> = v.iter().map(|x| x * 2.5).collect();
        let a = spd_to_rgb(&l, &v);
        let b = spd_to_rgb(&l, &v2);
        for i in 0..3 {
            assert!(close(b[i], 2.5 * a[i], 1e-5 * (1.0 + a[i].abs())));
        }
        // Additivity.
        let w = [0.4, 0.0, 0.2, 0.8, 0.1, 0.6];
        let vw: Vec<f32> = v.iter().zip(w.iter()).map(|(x, y)| x + y).collect();
        let s = spd_to_rgb(&l, &vw);
        let sw = spd_to_rgb(&l, &w);
        for i in 0..3 {
            assert!(close(s[i], a[i] + sw[i], 1e-5));
        }
    }

    #[test]
    fn unsorted_equals_sorted() {
        let l = [380.0, 450.0, 520.0, 610.0, 700.0, 780.0];
        let v = [0.1, 0.5, 0.9, 0.3, 0.7, 0.2];
        let lu = [610.0, 380.0, 780.0, 520.0, 450.0, 700.0];
        let vu = [0.3, 0.1, 0.2, 0.9, 0.5, 0.7];
        assert_eq!(spd_to_rgb(&l, &v), spd_to_rgb(&lu, &vu));
    }

    #[test]
    fn interpolation_matches_hand_computation() {
        // A spectrum that is 1 at and below 500 nm and 0 at and above
        // 501 nm: only the CIE samples 360..=500 contribute fully.
        let rgb = spd_to_rgb(&[500.0, 501.0], &[1.0, 0.0]);
        let scale = 470.0 / (f64::from(CIE_Y_INTEGRAL) * 471.0);
        let xyz = [
            CIE_X[..=140].iter().sum::<f64>() * scale,
            CIE_Y[..=140].iter().sum::<f64>() * scale,
            CIE_Z[..=140].iter().sum::<f64>() * scale,
        ];
        assert!(close3(rgb, to_f32(xyz_to_rgb_f64(xyz)), 1e-6));
        // Half way between samples.
        let pairs = [(500.0, 1.0), (510.0, 3.0)];
        assert_eq!(interpolate_sorted(&pairs, 505.0), 2.0);
        assert_eq!(interpolate_sorted(&pairs, 400.0), 1.0);
        assert_eq!(interpolate_sorted(&pairs, 600.0), 3.0);
        // Duplicate wavelengths (a step) do not divide by zero.
        let step = [(500.0, 1.0), (500.0, 2.0), (510.0, 2.0)];
        assert!(interpolate_sorted(&step, 500.0).is_finite());
        assert_eq!(interpolate_sorted(&step, 505.0), 2.0);
    }

    #[test]
    fn blackbody_colours() {
        let w = blackbody_rgb(6500.0);
        let max = w.iter().cloned().fold(f32::MIN, f32::max);
        let min = w.iter().cloned().fold(f32::MAX, f32::min);
        assert!(min > 0.0 && (max - min) / max < 0.25, "{w:?}");
        let red = blackbody_rgb(2000.0);
        assert!(red[0] > red[1] && red[1] > red[2], "{red:?}");
        assert!(red[0] > 2.0 * red[2], "{red:?}");
        let blue = blackbody_rgb(12000.0);
        assert!(blue[2] > blue[0], "{blue:?}");
        for t in [
            500.0, 1000.0, 2000.0, 3000.0, 5500.0, 6500.0, 10000.0, 40000.0,
        ] {
            let c = blackbody_rgb(t);
            assert!(c.iter().all(|x| x.is_finite()), "{t}: {c:?}");
            let y = luminance(c);
            assert!(y > 0.0 && y <= 1.1, "{t}: {y}");
        }
    }

    #[test]
    fn blackbody_degenerate_temperatures() {
        assert_eq!(blackbody_rgb(0.0), [0.0; 3]);
        assert_eq!(blackbody_rgb(-100.0), [0.0; 3]);
        assert_eq!(blackbody_rgb(f32::NAN), [0.0; 3]);
        assert_eq!(blackbody_rgb(f32::INFINITY), [0.0; 3]);
        for t in [1e-30, 1e-3, 1.0, 10.0, 1e9, f32::MAX] {
            let c = blackbody_rgb(t);
            assert!(c.iter().all(|x| x.is_finite()), "{t}: {c:?}");
        }
    }

    #[test]
    fn planck_peak_is_at_wien_wavelength() {
        let t = 5000.0;
        let peak = planck(WIEN / t, t);
        for dl in [-5e-9, 5e-9] {
            assert!(planck(WIEN / t + dl, t) < peak);
        }
    }

    #[test]
    fn rgb_xyz_round_trip() {
        for rgb in [
            [1.0, 1.0, 1.0],
            [0.2, 0.5, 0.9],
            [3.0, 0.0, 0.1],
            [0.0, 0.0, 0.0],
        ] {
            let back = xyz_to_rgb(rgb_to_xyz(rgb));
            assert!(close3(back, rgb, 1e-4), "{rgb:?} -> {back:?}");
        }
        // D65 white maps to sRGB white.
        let d65 = rgb_to_xyz([1.0, 1.0, 1.0]);
        assert!(close(d65[0], 0.950456, 1e-5) && close(d65[2], 1.088754, 1e-5));
        assert!(close(luminance([1.0, 1.0, 1.0]), 1.0, 1e-6));
    }

    #[test]
    fn parse_spd_good() {
        let text = "# copper-ish\n400 1.5  # first\n\n  500\t2.0 600\n3.25\r\n700 4e0\n";
        let (l, v) = parse_spd(text).unwrap();
        assert_eq!(l, vec![400.0, 500.0, 600.0, 700.0]);
        assert_eq!(v, vec![1.5, 2.0, 3.25, 4.0]);
        let (l, v) = parse_spd("550 0.5").unwrap();
        assert_eq!((l, v), (vec![550.0], vec![0.5]));
        let (l, _) = parse_spd("300 -1.5 #comment 1 2 3\n").unwrap();
        assert_eq!(l.len(), 1);
    }

    #[test]
    fn parse_spd_errors() {
        let e = parse_spd("400 1\n500 2\n600\n").unwrap_err();
        assert!(e.contains("line 3") && e.contains("odd"), "{e}");
        let e = parse_spd("400 1\n# ok\n500 x2\n").unwrap_err();
        assert!(e.contains("line 3") && e.contains("x2"), "{e}");
        let e = parse_spd("400 1,500 2").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let e = parse_spd("400 nan\n").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let e = parse_spd("400 1\n500 inf\n").unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        assert!(parse_spd("").is_err());
        assert!(parse_spd("# only a comment\n\n").is_err());
        assert!(parse_spd("1e99999 1").is_err());
    }

    #[test]
    fn read_spd_file_works() {
        let dir = std::env::temp_dir();
        let path = dir.join(format!("spectral_test_{}.spd", std::process::id()));
        std::fs::write(&path, "400 1\n500 2 # two\n").unwrap();
        let r = read_spd_file(&path);
        let _ = std::fs::remove_file(&path);
        assert_eq!(r.unwrap(), (vec![400.0, 500.0], vec![1.0, 2.0]));

        let bad = dir.join(format!("spectral_test_bad_{}.spd", std::process::id()));
        std::fs::write(&bad, b"400 1\n500 \xff\xfe\n").unwrap();
        let r = read_spd_file(&bad);
        let _ = std::fs::remove_file(&bad);
        let e = r.unwrap_err();
        assert!(e.contains("line 2"), "{e}");

        let missing = dir.join("definitely/not/here.spd");
        let e = read_spd_file(&missing).unwrap_err();
        assert!(e.contains("here.spd"), "{e}");
    }

    #[test]
    fn copper_is_plausible() {
        let (eta, k) = copper_eta_k();
        assert!(eta[0] < eta[2], "{eta:?}");
        assert!(k[0] > k[2], "{k:?}");
        assert!(eta
            .iter()
            .chain(k.iter())
            .all(|x| x.is_finite() && *x > 0.0));
        // Red: eta well below 1 and large k (high reflectance); blue: eta
        // above 1.
        assert!(eta[0] < 0.5 && eta[2] > 1.0, "{eta:?}");
        assert!(k[0] > 3.0 && k[2] < 2.6, "{k:?}");
        assert_eq!(named_metal("Cu"), Some((eta, k)));
    }

    #[test]
    fn named_metals() {
        for name in ["Cu", "Au", "Ag", "Al", "au"] {
            let (eta, k) = named_metal(name).unwrap();
            assert!(eta
                .iter()
                .chain(k.iter())
                .all(|x| x.is_finite() && *x > 0.0));
        }
        assert_eq!(named_metal("Fe"), None);
        assert_eq!(named_metal(""), None);
        // Gold: like copper, low eta in red, higher in blue.
        let (au_eta, au_k) = named_metal("Au").unwrap();
        assert!(au_eta[0] < au_eta[2] && au_k[0] > au_k[2]);
        // Silver: low eta throughout.
        let (ag_eta, _) = named_metal("Ag").unwrap();
        assert!(ag_eta.iter().all(|x| *x < 0.3), "{ag_eta:?}");
        // Aluminium: large k everywhere.
        let (_, al_k) = named_metal("Al").unwrap();
        assert!(al_k.iter().all(|x| *x > 4.0), "{al_k:?}");
    }

    #[test]
    fn print_reference_numbers() {
        println!("constant 1      -> {:?}", spd_to_rgb(&[400.0], &[1.0]));
        for t in [5500.0, 6500.0, 3000.0] {
            println!("blackbody {t:5} -> {:?}", blackbody_rgb(t));
        }
        let (eta, k) = copper_eta_k();
        println!("copper eta      -> {eta:?}");
        println!("copper k        -> {k:?}");
        for name in ["Au", "Ag", "Al"] {
            if let Some((eta, k)) = named_metal(name) {
                println!("{name} eta {eta:?} k {k:?}");
            }
        }
    }
}
