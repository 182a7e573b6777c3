//! The end-of-render summary on stderr.

use super::convergence::ConvergencePoint;
use crate::integrators::sppm::{LightReport, RenderReport};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// One line per light (at most 16, then a count): photons shot, the share that reached a
/// visible point, and the final selection probability.
fn print_light_summary(lights: &[LightReport]) {
    if lights.len() < 2 {
        return;
    }
    eprintln!("  photons by light (shot, reaching visible points, final probability):");
    for (i, l) in lights.iter().enumerate().take(16) {
        let share = if l.shot > 0 {
            100.0 * l.reached as f64 / l.shot as f64
        } else {
            0.0
        };
        eprintln!(
            "    light {i}: {} shot, {share:.1}% reached, p = {:.4}",
            l.shot, l.probability
        );
    }
    if lights.len() > 16 {
        eprintln!("    ... and {} more lights", lights.len() - 16);
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// Photons per second of photon-pass time, or "no time" when the pass took under a
/// millisecond in all (no visible point to trace photons for), where a rate means nothing.
fn photon_rate(photons: u64, t: Duration) -> String {
    if t.as_secs_f64() < 1e-3 {
        "no time".into()
    } else {
        format!("{:.2} M/s", photons as f64 / t.as_secs_f64() / 1e6)
    }
}

fn print_sppm(r: &RenderReport) {
    let t = &r.times;
    eprintln!(
        "  {} iterations in {:.2} s: camera {:.2} s, grid {:.2} s, photons {:.2} s, update {:.2} s, write {:.2} s",
        r.iterations,
        secs(r.total),
        secs(t.camera),
        secs(t.grid),
        secs(t.photons),
        secs(t.update),
        secs(t.write)
    );
    eprintln!(
        "  {} photons traced ({} in the photon pass), {} visible points, {:.2} grid cells per visible point",
        r.photons_emitted,
        photon_rate(r.photons_emitted, t.photons),
        r.visible_points,
        r.cells_per_visible_point,
    );
    eprintln!(
        "  {:.2} photon-to-visible-point checks per photon hit, {:.2} within the radius",
        r.checks_per_lookup, r.deposits_per_lookup
    );
    eprintln!(
        "  radius: initial {:.4e}, final min {:.4e}, median {:.4e}, max {:.4e}",
        r.initial_radius, r.radius.min, r.radius.median, r.radius.max
    );
    print_light_summary(&r.lights);
}

/// The summary: times, photons, radii, lights (SPPM) or samples (path tracer), memory and
/// the files written.
pub fn print_summary(r: &RenderReport, outputs: &[PathBuf], path: bool) {
    if path {
        eprintln!(
            "  path tracing: {} samples per pixel, {}x{} pixels in {:.2} s",
            r.iterations,
            r.width,
            r.height,
            secs(r.total)
        );
    } else {
        print_sppm(r);
    }
    if let Some(m) = super::peak_memory_bytes() {
        eprintln!("  peak memory {:.1} MiB", m as f64 / (1024.0 * 1024.0));
    }
    if r.non_finite_samples > 0 {
        eprintln!(
            "  {} non-finite samples (NaN or infinite) were dropped",
            r.non_finite_samples
        );
    }
    if r.writes == 0 {
        eprintln!("  no image written: the render stopped before its first iteration completed");
        return;
    }
    for o in outputs {
        eprintln!("  wrote {}", o.display());
    }
}

/// The final error against the `--reference` image.
pub fn print_convergence(reference: &Path, points: &[ConvergencePoint]) {
    if let Some(p) = points.last() {
        eprintln!(
            "  against {}: relMSE {:.6e}, MSE {:.6e} after {} iterations ({:.2} s)",
            reference.display(),
            p.rel_mse,
            p.mse,
            p.iteration,
            p.seconds
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photon_rate_needs_time_to_mean_something() {
        assert_eq!(photon_rate(2_000_000, Duration::from_secs(2)), "1.00 M/s");
        assert_eq!(photon_rate(64_000, Duration::from_micros(10)), "no time");
    }
}
