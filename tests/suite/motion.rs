//! Motion blur against its analytic value: a black square sliding across a white background
//! during the shutter covers each point for a known fraction of the time, so each column of
//! pixels must show 1 − (that fraction averaged over the pixel) — a ramp at both ends of the
//! square's path and a plateau in between. Checked for the path tracer and SPPM, for a moving
//! shape, a moving object instance and a moving camera, and with a shutter that is open for
//! only part of the motion.

use caustica::filters::FilterSampler;
use caustica::integrators::path::{self, PathSettings};
use caustica::integrators::sppm::{self, RenderOptions};
use caustica::integrators::{make_sampler, IntegratorSettings, SppmSettings};
use caustica::scene::{load_str, Scene};
use std::path::Path;

const W: usize = 64;
const H: usize = 8;
/// Half the square's side.
const HALF: f64 = 0.25;

fn scene(text: &str) -> Scene {
    load_str(text, "motion.pbrt", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

/// The fraction of the shutter [s0, s1] (the motion runs over times [0, 1], the square's
/// centre from x = −1 to x = +1) during which the point x is covered.
fn covered(x: f64, s0: f64, s1: f64) -> f64 {
    // |x − (2t − 1)| ≤ HALF  ⇔  t ∈ [(x + 1 − HALF)/2, (x + 1 + HALF)/2].
    let (a, b) = ((x + 1.0 - HALF) / 2.0, (x + 1.0 + HALF) / 2.0);
    let len = (b.min(s1) - a.max(s0)).max(0.0);
    len / (s1 - s0)
}

/// The expected value of column `i`: 1 − coverage averaged over the pixel's width (the film
/// spans x ∈ [−1.6, 1.6]).
fn expected(i: usize, s0: f64, s1: f64) -> f64 {
    let n = 200;
    let mut sum = 0.0;
    for k in 0..n {
        let x = -1.6 + 3.2 * (i as f64 + (k as f64 + 0.5) / n as f64) / W as f64;
        sum += covered(x, s0, s1);
    }
    1.0 - sum / n as f64
}

fn text(camera_motion: bool, shape: &str, shutter: (f64, f64), integrator: &str) -> String {
    let camera = if camera_motion {
        // The camera slides the other way: the static square moves across its image.
        "ActiveTransform StartTime\nTranslate -1 0 0\nActiveTransform EndTime\nTranslate 1 0 0\nActiveTransform All\n"
    } else {
        ""
    };
    format!(
        r#"
{camera}LookAt 0 0 5  0 0 0  0 1 0
Camera "orthographic" "float screenwindow" [ -1.6 1.6 -0.2 0.2 ]
  "float shutteropen" [ {} ] "float shutterclose" [ {} ]
Sampler "halton" "integer pixelsamples" [ 256 ]
PixelFilter "box"
Film "image" "integer xresolution" [ {W} ] "integer yresolution" [ {H} ]
{integrator}
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
Material "matte" "rgb Kd" [ 0 0 0 ]
{shape}
WorldEnd
"#,
        shutter.0, shutter.1
    )
}

const SQUARE: &str = r#"Shape "trianglemesh" "point P" [ -0.25 -0.25 0  0.25 -0.25 0  0.25 0.25 0  -0.25 0.25 0 ]
  "integer indices" [ 0 1 2 0 2 3 ]"#;

fn moving(inner: &str) -> String {
    format!(
        "AttributeBegin\nActiveTransform StartTime\nTranslate -1 0 0\nActiveTransform EndTime\nTranslate 1 0 0\nActiveTransform All\n{inner}\nAttributeEnd"
    )
}

fn render(s: &Scene) -> Vec<f64> {
    let report = match &s.integrator {
        IntegratorSettings::Path(p) => {
            let sampler = make_sampler(s, 256, 0);
            let filter = FilterSampler::new(s.filter.clone());
            path::render(s, p, &sampler, &filter, &RenderOptions::default(), None).unwrap()
        }
        IntegratorSettings::Sppm(p) => {
            sppm::render(s, p, &RenderOptions::default(), None, None).unwrap()
        }
    };
    assert_eq!(report.image.len(), W * H);
    // Column means (the image's columns run along x; world +x is the image's left).
    (0..W)
        .map(|i| {
            (0..H)
                .map(|j| report.image[j * W + (W - 1 - i)][1] as f64)
                .sum::<f64>()
                / H as f64
        })
        .collect()
}

fn assert_ramp(name: &str, cols: &[f64], shutter: (f64, f64)) {
    for (i, c) in cols.iter().enumerate() {
        let e = expected(i, shutter.0, shutter.1);
        // 256 samples × 8 rows of 0/1 values: σ ≤ 0.011; Halton sampling does better.
        assert!(
            (c - e).abs() < 0.04,
            "{name}: column {i}: {c:.3}, expected {e:.3} ({cols:?})"
        );
    }
    // The blur is really there: some columns are neither background nor square.
    assert!(
        cols.iter().any(|c| *c > 0.3 && *c < 0.9),
        "{name}: no blur ({cols:?})"
    );
}

#[test]
fn a_sliding_square_blurs_into_the_analytic_ramp() {
    let path = r#"Integrator "path" "integer maxdepth" [ 1 ]"#;
    for (name, cam, shape) in [
        ("moving shape", false, moving(SQUARE)),
        ("static square, moving camera", true, SQUARE.to_string()),
        (
            "moving instance",
            false,
            format!(
                "ObjectBegin \"sq\"\n{SQUARE}\nObjectEnd\n{}",
                moving("ObjectInstance \"sq\"")
            ),
        ),
    ] {
        for shutter in [(0.0, 1.0), (0.25, 0.75)] {
            let s = scene(&text(cam, &shape, shutter, path));
            assert!(s.has_motion);
            assert_ramp(
                &format!("{name}, shutter {shutter:?}"),
                &render(&s),
                shutter,
            );
        }
    }
}

#[test]
fn sppm_blurs_the_same_way() {
    let sppm = r#"Integrator "sppm" "integer numiterations" [ 256 ] "integer photonsperiteration" [ 100 ] "float radius" [ 0.05 ]"#;
    let s = scene(&text(false, &moving(SQUARE), (0.0, 1.0), sppm));
    assert_ramp("sppm", &render(&s), (0.0, 1.0));
}

#[test]
fn static_scenes_take_no_time_sample() {
    let s = scene(&text(false, SQUARE, (0.0, 1.0), ""));
    assert!(!s.has_motion);
    let _ = SppmSettings::default();
    let _ = PathSettings::default();
}

#[test]
fn bad_shutters_and_transform_times_are_located_errors() {
    let bad_shutter = text(false, SQUARE, (0.8, 0.2), "");
    let Err(e) = load_str(&bad_shutter, "m.pbrt", Path::new(".")) else {
        panic!("a shutter that closes before it opens was accepted")
    };
    assert!(e.to_string().contains("shutter"), "{e}");
    assert!(e.loc.is_some());
    let bad_times = format!(
        "TransformTimes 1 0\n{}",
        text(false, SQUARE, (0.0, 1.0), "")
    );
    let Err(e) = load_str(&bad_times, "m.pbrt", Path::new(".")) else {
        panic!("TransformTimes 1 0 was accepted")
    };
    assert!(e.to_string().contains("TransformTimes"), "{e}");
    assert_eq!(e.loc.as_ref().map(|l| l.line), Some(1));
}
