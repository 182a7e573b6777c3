//! Comparing two images, for a `caustica diff A B` command.
//!
//! [`diff_stats`] computes per-channel error statistics, [`false_colour`]
//! builds a signed false-colour difference image and [`format_report`] turns
//! the statistics into a human-readable report. Image `B` is treated as the
//! reference wherever it matters (the relative MSE denominator).
//!
//! Only `std` is used.

/// A linear-RGB image, pixels stored row-major (`pixels[y * width + x]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` linear RGB pixels, row-major.
    pub pixels: Vec<[f32; 3]>,
}

/// Per-channel (R, G, B) statistics of the difference between images A and B.
///
/// A pixel is *non-finite* if any of its channels is NaN or infinite. A pixel
/// position is left out of every sum, mean and maximum below if it is
/// non-finite in A or in B. If no pixel is left, every statistic is 0.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffStats {
    /// Mean of A over the compared pixels.
    pub mean_a: [f64; 3],
    /// Mean of B over the compared pixels.
    pub mean_b: [f64; 3],
    /// Root-mean-square error `sqrt(mean((a − b)²))`.
    pub rmse: [f64; 3],
    /// Relative MSE `mean((a − b)² / (b² + 0.01))`: the denominator uses the
    /// reference B only, and the `0.01` keeps dark pixels from dominating.
    pub rel_mse: [f64; 3],
    /// Largest `|a − b|`.
    pub max_abs: [f64; 3],
    /// Number of pixel positions that entered the statistics (finite in both
    /// images).
    pub pixels: usize,
    /// Number of non-finite pixels in A.
    pub non_finite_a: usize,
    /// Number of non-finite pixels in B.
    pub non_finite_b: usize,
}

/// Offset added to `b²` in the relative MSE denominator.
const REL_MSE_EPSILON: f64 = 1e-2;

/// Colour given to pixels that are non-finite in either image by
/// [`false_colour`] (yellow, which the blue–black–red ramp never produces).
const NON_FINITE_COLOUR: [f32; 3] = [1.0, 1.0, 0.0];

/// Percentile of `|Y_a − Y_b|` mapped to full intensity when no scale is given.
const AUTO_SCALE_PERCENTILE: f64 = 0.99;

fn is_finite_pixel(p: &[f32; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Rec. 709 / sRGB luminance of a linear RGB pixel.
fn luminance(p: &[f32; 3]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

/// Checks that both images have the same size and consistent pixel buffers.
fn check_pair(a: &Image, b: &Image) -> Result<(), String> {
    if a.width != b.width || a.height != b.height {
        return Err(format!(
            "image sizes differ: A is {}x{}, B is {}x{}",
            a.width, a.height, b.width, b.height
        ));
    }
    for (name, img) in [("A", a), ("B", b)] {
        match img.width.checked_mul(img.height) {
            Some(n) if n == img.pixels.len() => {}
            Some(n) => {
                return Err(format!(
                    "image {name} is {}x{} ({n} pixels) but holds {} pixels",
                    img.width,
                    img.height,
                    img.pixels.len()
                ))
            }
            None => {
                return Err(format!(
                    "image {name} size {}x{} overflows",
                    img.width, img.height
                ))
            }
        }
    }
    Ok(())
}

/// Computes difference statistics between `a` and `b` (`b` is the
/// reference for [`DiffStats::rel_mse`]).
///
/// Errors if the sizes differ (the message gives both sizes) or if an image's
/// pixel buffer does not hold `width * height` pixels. Non-finite pixels are
/// counted and excluded, see [`DiffStats`]. Sums are accumulated in `f64`.
pub fn diff_stats(a: &Image, b: &Image) -> Result<DiffStats, String> {
    check_pair(a, b)?;
    let mut sum_a = [0.0f64; 3];
    let mut sum_b = [0.0f64; 3];
    let mut sum_sq = [0.0f64; 3];
    let mut sum_rel = [0.0f64; 3];
    let mut max_abs = [0.0f64; 3];
    let (mut n, mut non_finite_a, mut non_finite_b) = (0usize, 0usize, 0usize);
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        let (fa, fb) = (is_finite_pixel(pa), is_finite_pixel(pb));
        non_finite_a += usize::from(!fa);
        non_finite_b += usize::from(!fb);
        if !(fa && fb) {
            continue;
        }
        n += 1;
        for (c, (&va, &vb)) in pa.iter().zip(pb).enumerate() {
            let (va, vb) = (va as f64, vb as f64);
            let d = va - vb;
            sum_a[c] += va;
            sum_b[c] += vb;
            sum_sq[c] += d * d;
            sum_rel[c] += d * d / (vb * vb + REL_MSE_EPSILON);
            max_abs[c] = max_abs[c].max(d.abs());
        }
    }
    let mean = |s: [f64; 3]| {
        if n == 0 {
            [0.0; 3]
        } else {
            s.map(|v| v / n as f64)
        }
    };
    Ok(DiffStats {
        mean_a: mean(sum_a),
        mean_b: mean(sum_b),
        rmse: mean(sum_sq).map(f64::sqrt),
        rel_mse: mean(sum_rel),
        max_abs,
        pixels: n,
        non_finite_a,
        non_finite_b,
    })
}

/// False-colour difference image.
///
/// Per pixel the signed luminance difference `d = Y(a) − Y(b)` (Rec. 709
/// luminance of the linear RGB values) is mapped to blue (`b` larger) …
/// black (equal) … red (`a` larger): the output is `[t, 0, 0]` for `d > 0`
/// and `[0, 0, t]` for `d < 0`, with `t = min(1, |d| / scale)`.
///
/// `scale` is the `|d|` mapped to full intensity. When it is `None` (or not
/// finite and positive) it is the 99th percentile (nearest rank) of `|d|`
/// over the pixels finite in both images; if that is 0 the maximum `|d|` is
/// used, and if that is 0 too every compared pixel is black. Pixels that are
/// non-finite in either image are yellow `[1, 1, 0]`.
///
/// Returns linear RGB in `[0, 1]`, suitable for writing as PNG after the
/// usual sRGB encoding. Errors as [`diff_stats`] does.
pub fn false_colour(a: &Image, b: &Image, scale: Option<f32>) -> Result<Image, String> {
    check_pair(a, b)?;
    let diff: Vec<Option<f64>> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(pa, pb)| {
            (is_finite_pixel(pa) && is_finite_pixel(pb)).then(|| luminance(pa) - luminance(pb))
        })
        .collect();
    let scale = match scale {
        Some(s) if s.is_finite() && s > 0.0 => s as f64,
        _ => auto_scale(&diff),
    };
    let pixels = diff
        .iter()
        .map(|d| match *d {
            None => NON_FINITE_COLOUR,
            Some(d) => {
                let t = if scale > 0.0 {
                    (d.abs() / scale).min(1.0) as f32
                } else {
                    0.0
                };
                if d > 0.0 {
                    [t, 0.0, 0.0]
                } else if d < 0.0 {
                    [0.0, 0.0, t]
                } else {
                    [0.0; 3]
                }
            }
        })
        .collect();
    Ok(Image {
        width: a.width,
        height: a.height,
        pixels,
    })
}

/// The 99th percentile of `|d|`, falling back to the maximum, then to 0.
fn auto_scale(diff: &[Option<f64>]) -> f64 {
    let mut mags: Vec<f64> = diff.iter().flatten().map(|d| d.abs()).collect();
    if mags.is_empty() {
        return 0.0;
    }
    let rank =
        ((AUTO_SCALE_PERCENTILE * mags.len() as f64).ceil() as usize).clamp(1, mags.len()) - 1;
    let (_, &mut p, _) = mags.select_nth_unstable_by(rank, f64::total_cmp);
    if p > 0.0 {
        p
    } else {
        mags.iter().copied().fold(0.0, f64::max)
    }
}

/// Mean luminance of A and B over one block of a [`block_means`] grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockMean {
    /// Block column (0 is the left edge).
    pub bx: usize,
    /// Block row (0 is the top edge).
    pub by: usize,
    /// Mean luminance of A over the block's finite pixels.
    pub mean_a: f64,
    /// Mean luminance of B over the block's finite pixels.
    pub mean_b: f64,
}

/// Mean luminances of A and B over an `n` × `n` grid of blocks (row-major), for comparing
/// noisy renders region by region: block edges split the image as evenly as integer pixels
/// allow. Pixel positions that are non-finite in either image are left out.
pub fn block_means(a: &Image, b: &Image, n: usize) -> Result<Vec<BlockMean>, String> {
    check_pair(a, b)?;
    if n == 0 || n > a.width || n > a.height {
        return Err(format!(
            "cannot split a {}x{} image into {n} x {n} blocks",
            a.width, a.height
        ));
    }
    let mut out = Vec::with_capacity(n * n);
    for by in 0..n {
        let (y0, y1) = (by * a.height / n, (by + 1) * a.height / n);
        for bx in 0..n {
            let (x0, x1) = (bx * a.width / n, (bx + 1) * a.width / n);
            let (mut sa, mut sb, mut count) = (0.0f64, 0.0f64, 0usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    let (pa, pb) = (&a.pixels[y * a.width + x], &b.pixels[y * b.width + x]);
                    if is_finite_pixel(pa) && is_finite_pixel(pb) {
                        sa += luminance(pa);
                        sb += luminance(pb);
                        count += 1;
                    }
                }
            }
            let c = count.max(1) as f64;
            out.push(BlockMean {
                bx,
                by,
                mean_a: sa / c,
                mean_b: sb / c,
            });
        }
    }
    Ok(out)
}

/// The block grid as a table of A/B ratios (one row of blocks per line).
pub fn format_blocks(blocks: &[BlockMean], n: usize) -> String {
    let mut out = format!("  block mean luminance ratio A/B ({n} x {n}, top row first):\n");
    for row in blocks.chunks(n) {
        out += " ";
        for b in row {
            if b.mean_b > 0.0 {
                out += &format!(" {:>7.3}", b.mean_a / b.mean_b);
            } else {
                out += &format!(" {:>7}", if b.mean_a > 0.0 { "inf" } else { "-" });
            }
        }
        out += "\n";
    }
    out
}

/// A human-readable, multi-line report of `s`, e.g. for the CLI; `name_a`
/// and `name_b` label the two images (B is the reference).
pub fn format_report(s: &DiffStats, name_a: &str, name_b: &str) -> String {
    fn row(label: &str, v: &[f64; 3]) -> String {
        let avg = (v[0] + v[1] + v[2]) / 3.0;
        format!(
            "  {label:<10} {:>13.6e} {:>13.6e} {:>13.6e} {:>13.6e}\n",
            v[0], v[1], v[2], avg
        )
    }
    let mut out = format!("A: {name_a}\nB: {name_b} (reference)\n");
    out += &format!("  pixels compared: {}", s.pixels);
    if s.non_finite_a + s.non_finite_b > 0 {
        out += &format!(
            " (excluded non-finite pixels: {} in A, {} in B)",
            s.non_finite_a, s.non_finite_b
        );
    }
    out += "\n";
    out += &format!(
        "  {:<10} {:>13} {:>13} {:>13} {:>13}\n",
        "", "R", "G", "B", "mean"
    );
    out += &row("mean A", &s.mean_a);
    out += &row("mean B", &s.mean_b);
    out += &row("RMSE", &s.rmse);
    out += &row("relMSE", &s.rel_mse);
    out += &row("max |A-B|", &s.max_abs);
    out += "  (relMSE = mean((A-B)^2 / (B^2 + 0.01)))\n";
    let verdict = if s.pixels == 0 {
        "no comparable pixels"
    } else if s.max_abs == [0.0; 3] {
        "identical over the compared pixels"
    } else {
        "images differ"
    };
    out += &format!("  result: {verdict}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: usize, height: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> Image {
        let pixels = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        Image {
            width,
            height,
            pixels,
        }
    }

    fn gradient() -> Image {
        image(16, 8, |x, y| {
            [x as f32 / 8.0, y as f32 / 8.0, (x + y) as f32 / 16.0]
        })
    }

    #[test]
    fn identical_images_have_zero_error() {
        let a = gradient();
        let s = diff_stats(&a, &a.clone()).unwrap();
        assert_eq!(s.rmse, [0.0; 3]);
        assert_eq!(s.rel_mse, [0.0; 3]);
        assert_eq!(s.max_abs, [0.0; 3]);
        assert_eq!(s.mean_a, s.mean_b);
        assert_eq!((s.pixels, s.non_finite_a, s.non_finite_b), (128, 0, 0));
        let fc = false_colour(&a, &a, None).unwrap();
        assert!(fc.pixels.iter().all(|p| *p == [0.0; 3]));
        assert!(format_report(&s, "a.exr", "b.exr").contains("identical"));
    }

    #[test]
    fn constant_offset_gives_that_rmse() {
        let b = gradient();
        let a = image(16, 8, |x, y| {
            let p = b.pixels[y * 16 + x];
            [p[0] + 0.25, p[1] + 0.25, p[2] + 0.25]
        });
        let s = diff_stats(&a, &b).unwrap();
        assert_eq!(s.rmse, [0.25; 3]);
        assert_eq!(s.max_abs, [0.25; 3]);
        for c in 0..3 {
            assert!((s.mean_a[c] - s.mean_b[c] - 0.25).abs() < 1e-12);
        }
        // Relative MSE with the documented denominator.
        let expect: f64 = b
            .pixels
            .iter()
            .map(|p| 0.0625 / (p[0] as f64 * p[0] as f64 + 0.01))
            .sum::<f64>()
            / 128.0;
        assert!((s.rel_mse[0] - expect).abs() < 1e-12);
        // A non-representable offset: RMSE equals it to f32 rounding.
        let c = image(16, 8, |x, y| b.pixels[y * 16 + x].map(|v| v - 0.1));
        let s = diff_stats(&c, &b).unwrap();
        for v in s.rmse {
            assert!((v - 0.1).abs() < 1e-6);
        }
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let a = gradient();
        let b = image(8, 16, |_, _| [0.0; 3]);
        let e = diff_stats(&a, &b).unwrap_err();
        assert!(e.contains("16x8") && e.contains("8x16"), "{e}");
        assert!(false_colour(&a, &b, None).is_err());
        let mut bad = gradient();
        bad.pixels.pop();
        assert!(diff_stats(&a, &bad).is_err());
        assert!(false_colour(&bad, &a, Some(1.0)).is_err());
        let huge = Image {
            width: usize::MAX,
            height: 2,
            pixels: vec![],
        };
        assert!(diff_stats(&huge, &huge).is_err());
    }

    #[test]
    fn non_finite_pixels_are_counted_and_excluded() {
        let b = image(4, 1, |_, _| [1.0; 3]);
        let mut a = image(4, 1, |_, _| [2.0; 3]);
        let mut b2 = b.clone();
        a.pixels[1] = [f32::NAN, 0.0, 0.0];
        a.pixels[2] = [0.0, f32::INFINITY, 0.0];
        b2.pixels[2] = [f32::NEG_INFINITY, 0.0, 0.0];
        b2.pixels[3] = [0.0, 0.0, f32::NAN];
        let s = diff_stats(&a, &b2).unwrap();
        assert_eq!((s.pixels, s.non_finite_a, s.non_finite_b), (1, 2, 2));
        assert_eq!(s.rmse, [1.0; 3]);
        assert_eq!(s.mean_a, [2.0; 3]);
        assert_eq!(s.mean_b, [1.0; 3]);
        assert!(s.rel_mse.iter().all(|v| v.is_finite()));
        let fc = false_colour(&a, &b2, None).unwrap();
        assert_eq!(fc.pixels[0], [1.0, 0.0, 0.0]);
        assert_eq!(fc.pixels[1], NON_FINITE_COLOUR);
        assert_eq!(fc.pixels[3], NON_FINITE_COLOUR);
        let r = format_report(&s, "a", "b");
        assert!(r.contains("2 in A, 2 in B"), "{r}");
        // Nothing comparable: all zero, no NaN.
        let nan = image(2, 2, |_, _| [f32::NAN; 3]);
        let s = diff_stats(&nan, &nan).unwrap();
        assert_eq!(s.pixels, 0);
        assert_eq!(s.rmse, [0.0; 3]);
        assert!(format_report(&s, "a", "b").contains("no comparable"));
    }

    #[test]
    fn false_colour_signs() {
        // Column 0: a > b; column 1: a < b; column 2: equal.
        let b = image(3, 2, |_, _| [0.5; 3]);
        let a = image(3, 2, |x, _| match x {
            0 => [0.75; 3],
            1 => [0.25; 3],
            _ => [0.5; 3],
        });
        for scale in [None, Some(0.5), Some(0.1), Some(f32::NAN), Some(-1.0)] {
            let fc = false_colour(&a, &b, scale).unwrap();
            assert_eq!((fc.width, fc.height), (3, 2));
            for y in 0..2 {
                let px = |x: usize| fc.pixels[y * 3 + x];
                let (red, blue, black) = (px(0), px(1), px(2));
                assert!(red[0] > 0.0 && red[1] == 0.0 && red[2] == 0.0, "{red:?}");
                assert!(
                    blue[2] > 0.0 && blue[0] == 0.0 && blue[1] == 0.0,
                    "{blue:?}"
                );
                assert_eq!(black, [0.0; 3]);
                assert!(fc.pixels.iter().flatten().all(|v| (0.0..=1.0).contains(v)));
            }
        }
        // Explicit scale: |d| = 0.25 maps to 0.5 at scale 0.5, saturates at 0.1.
        let fc = false_colour(&a, &b, Some(0.5)).unwrap();
        assert!((fc.pixels[0][0] - 0.5).abs() < 1e-6);
        assert!((fc.pixels[1][2] - 0.5).abs() < 1e-6);
        let fc = false_colour(&a, &b, Some(0.1)).unwrap();
        assert_eq!(fc.pixels[0][0], 1.0);
        // Automatic scale: the 99th percentile maps to full intensity.
        let fc = false_colour(&a, &b, None).unwrap();
        assert!((fc.pixels[0][0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn auto_scale_uses_99th_percentile() {
        // 1000 pixels with |d| = i / 1000; one huge outlier.
        let b = image(1000, 1, |_, _| [0.0; 3]);
        let a = image(1000, 1, |x, _| {
            if x == 999 {
                [1000.0; 3]
            } else {
                [(x + 1) as f32 / 1000.0; 3]
            }
        });
        let fc = false_colour(&a, &b, None).unwrap();
        // Nearest rank: the 990th smallest |d| is 0.99.
        assert!((fc.pixels[989][0] - 1.0).abs() < 1e-5);
        assert!((fc.pixels[494][0] - 0.495 / 0.99).abs() < 1e-4);
        assert_eq!(fc.pixels[999][0], 1.0);
    }

    #[test]
    fn block_means_split_the_image_evenly() {
        // A is twice B in the left half only: the left blocks show ratio 2, the right 1.
        let b = image(8, 6, |_, _| [0.5, 0.5, 0.5]);
        let a = image(8, 6, |x, _| if x < 4 { [1.0; 3] } else { [0.5; 3] });
        let blocks = block_means(&a, &b, 2).unwrap();
        assert_eq!(blocks.len(), 4);
        for bl in &blocks {
            let want = if bl.bx == 0 { 2.0 } else { 1.0 };
            assert!((bl.mean_a / bl.mean_b - want).abs() < 1e-9, "{bl:?}");
        }
        assert!(format_blocks(&blocks, 2).contains("2.000"));
        assert!(block_means(&a, &b, 7).is_err());
    }

    #[test]
    fn report_lists_statistics() {
        let s = DiffStats {
            mean_a: [0.5; 3],
            mean_b: [0.25; 3],
            rmse: [0.125, 0.25, 0.5],
            rel_mse: [1.0; 3],
            max_abs: [2.0; 3],
            pixels: 42,
            non_finite_a: 0,
            non_finite_b: 0,
        };
        let r = format_report(&s, "render.exr", "ref.exr");
        for needle in ["render.exr", "ref.exr", "RMSE", "relMSE", "max |A-B|", "42"] {
            assert!(r.contains(needle), "missing {needle}: {r}");
        }
        assert!(r.lines().count() >= 8);
        assert!(r.contains("images differ"));
    }
}
