//! Convergence plots: relMSE against seconds on log-log axes, one line per render, drawn with
//! `plotters` into a pixel buffer and written as PNG.
//!
//! plotters is built without its default features (no fontconfig/freetype): the bitmap
//! backend, line series, and `ab_glyph` for text with an embedded font (DejaVu Sans from the
//! `dejavu` crate), so the plots build and look the same on any machine.

use super::args::PlotArgs;
use super::convergence::ConvergencePoint;
use super::{EXIT_ERROR, EXIT_OK};
use plotters::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (800, 600);

/// The part of a `--stats` file that `caustica plot` reads.
#[derive(Deserialize)]
struct StatsFile {
    #[serde(default)]
    convergence: Option<Vec<ConvergencePoint>>,
}

/// Runs `caustica plot`; returns the exit status.
pub fn run(args: &PlotArgs) -> i32 {
    let series: Result<Vec<_>, String> = args.stats.iter().map(|p| read_series(p)).collect();
    let result = series.and_then(|s| write_plot(&args.out, &s));
    match result {
        Ok(()) => EXIT_OK,
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_ERROR
        }
    }
}

fn read_series(path: &Path) -> Result<(String, Vec<ConvergencePoint>), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let stats: StatsFile = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a statistics file: {e}", path.display()))?;
    let points = stats.convergence.unwrap_or_default();
    if points.is_empty() {
        return Err(format!(
            "{} has no convergence measurements (render with --reference and --stats)",
            path.display()
        ));
    }
    let label = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| path.display().to_string());
    Ok((label, points))
}

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// The points that log axes can show, as (log10 seconds, log10 relMSE). The chart's axes are
/// linear in these logarithms (labelled with the values), which gives evenly spaced, labelled
/// ticks however few decades the data span.
fn log_points(points: &[ConvergencePoint]) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|p| p.seconds > 0.0 && p.rel_mse > 0.0)
        .map(|p| (p.seconds.log10(), p.rel_mse.log10()))
        .filter(|&(t, e)| t.is_finite() && e.is_finite())
        .collect()
}

/// A range of logarithms around [lo, hi] with some room, at least 0.3 (a factor 2) wide.
fn log_range(lo: f64, hi: f64) -> std::ops::Range<f64> {
    if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(0.15);
    (lo - pad)..(hi + pad)
}

/// The label of a tick at logarithm `v`: 10^v with two significant digits, as a plain
/// decimal between 0.001 and 100000, in e-notation otherwise.
fn label(v: &f64) -> String {
    let x = 10f64.powf(*v);
    if (1e-3..1e5).contains(&x) {
        let digits = (1 - x.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.1e}")
    }
}

type Series = (String, Vec<ConvergencePoint>);

fn bounds(series: &[Series]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let all: Vec<(f64, f64)> = series.iter().flat_map(|(_, p)| log_points(p)).collect();
    let min = |f: fn(&(f64, f64)) -> f64| all.iter().map(f).fold(f64::INFINITY, f64::min);
    let max = |f: fn(&(f64, f64)) -> f64| all.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
    (
        log_range(min(|p| p.0), max(|p| p.0)),
        log_range(min(|p| p.1), max(|p| p.1)),
    )
}

fn draw<'a>(buf: &'a mut [u8], series: &[Series]) -> Result<(), Box<dyn std::error::Error + 'a>> {
    register_font();
    let root = BitMapBackend::with_buffer(buf, PLOT_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (xr, yr) = bounds(series);
    let mut chart = ChartBuilder::on(&root)
        .caption("relative MSE against time", ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(xr, yr)?;
    chart
        .configure_mesh()
        .x_desc("seconds (log scale)")
        .y_desc("relMSE (log scale)")
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&label)
        .y_label_formatter(&label)
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, (name, points)) in series.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let pts = log_points(points);
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Draws one line per (label, measurements) and writes the PNG to `path`.
pub fn write_plot(path: &Path, series: &[Series]) -> Result<(), String> {
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(&mut buf, series).map_err(|e| format!("cannot draw the plot: {e}"))?;
    let png = encode_png(&buf, w, h)?;
    crate::imageio::write_bytes_atomic(path, &png)
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| e.to_string())?;
        writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    }
    Ok(out)
}
