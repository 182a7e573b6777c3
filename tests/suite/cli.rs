//! The command line, run as a child process: flags, exit statuses, time limits, interruption
//! and the statistics file.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::child::{exe, TempDir};

/// A small scene: a diffuse floor and sphere under a point light.
fn write_scene(dir: &TempDir, iterations: u32, res: u32) -> PathBuf {
    let text = format!(
        r#"
LookAt 0 2 5  0 0.5 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ {res} ] "integer yresolution" [ {res} ]
    "string filename" "scene-out.pfm"
Integrator "sppm" "integer numiterations" [ {iterations} ] "integer photonsperiteration" [ 5000 ]
    "float radius" [ 0.1 ]
WorldBegin
LightSource "point" "point from" [ 1 3 1 ] "rgb I" [ 10 10 10 ]
Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -5 0 -5  -5 0 5  5 0 5  5 0 -5 ]
Shape "sphere" "float radius" [ 0.5 ]
WorldEnd
"#
    );
    let p = dir.path("scene.pbrt");
    std::fs::write(&p, text).unwrap();
    p
}

fn read(p: &Path) -> caustica::imageio::RgbImage {
    caustica::imageio::read_image(p)
        .expect("a valid image")
        .image
}

#[test]
fn help_documents_every_flag_with_defaults_and_exit_codes() {
    let out = Command::new(exe()).arg("--help").output().unwrap();
    assert!(out.status.success());
    let h = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--outfile",
        "--nthreads",
        "--quick",
        "--quiet",
        "-v",
        "--cropwindow",
        "--iterations",
        "--photons",
        "--radius",
        "--time-limit",
        "--write-every",
        "--stats",
        "--integrator",
    ] {
        assert!(h.contains(flag), "--help does not mention {flag}");
    }
    assert!(h.contains("default"), "--help gives no defaults");
    assert!(
        h.contains("130") && h.contains("2 usage"),
        "--help lacks the exit statuses"
    );
}

#[test]
fn usage_errors_exit_2() {
    for args in [
        vec!["--iterations"],
        vec!["--iterations", "zero"],
        vec!["--iterations", "0"],
        vec!["--radius", "-1"],
        vec!["--cropwindow", "0.5", "0.2", "0", "1"],
        vec!["--no-such-flag"],
        vec!["--integrator", "bdpt"],
        vec!["--nthreads", "0"],
    ] {
        let out = Command::new(exe()).args(&args).output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stderr.is_empty());
    }
}

#[test]
fn scene_errors_exit_1_with_a_located_message_and_no_image() {
    let dir = TempDir::new("cli-err");
    let p = dir.path("bad.pbrt");
    std::fs::write(
        &p,
        "WorldBegin\nShape \"sphere\" \"float radius\" [ 1\nWorldEnd\n",
    )
    .unwrap();
    let out_img = dir.path("out.exr");
    let out = Command::new(exe())
        .arg(&p)
        .arg("--outfile")
        .arg(&out_img)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.pbrt:2:"), "{err}");
    assert!(err.contains('^'), "no caret line: {err}");
    assert!(!out_img.exists());
    // A missing scene file.
    let out = Command::new(exe())
        .arg(dir.path("missing.pbrt"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn flags_override_the_scene() {
    let dir = TempDir::new("cli-flags");
    let scene = write_scene(&dir, 6, 24);
    let stats = dir.path("stats.json");
    let out_img = dir.path("img.pfm");
    let out = Command::new(exe())
        .current_dir(&dir.0)
        .arg(&scene)
        .args([
            "--iterations",
            "3",
            "--photons",
            "2000",
            "--radius",
            "0.2",
            "--quiet",
        ])
        .arg("--outfile")
        .arg(&out_img)
        .arg("--stats")
        .arg(&stats)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "--quiet printed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // --outfile replaces the scene's filename.
    assert!(out_img.exists() && !dir.path("scene-out.pfm").exists());
    let json = std::fs::read_to_string(&stats).unwrap();
    for key in [
        "\"scene\"",
        "\"settings\"",
        "\"times\"",
        "\"camera_pass\"",
        "\"photon_pass\"",
        "\"photons_traced\"",
        "\"visible_points\"",
        "\"peak_memory_bytes\"",
        "\"radius\"",
        "\"min\"",
        "\"median\"",
        "\"max\"",
    ] {
        assert!(json.contains(key), "stats lack {key}: {json}");
    }
    assert!(json.contains("\"iterations\": 3"), "{json}");
    assert!(json.contains("\"photons_per_iteration\": 2000"), "{json}");
    assert!(json.contains("\"initial_radius\": 0.2"), "{json}");
    assert!(json.contains("\"photons_traced\": 6000"), "{json}");
    assert!(json.trim_start().starts_with('{') && json.trim_end().ends_with('}'));

    // --cropwindow renders part of the image.
    let crop = dir.path("crop.pfm");
    let out = Command::new(exe())
        .arg(&scene)
        .args([
            "--iterations",
            "1",
            "--quiet",
            "--cropwindow",
            "0",
            "0.5",
            "0.25",
            "0.75",
        ])
        .arg("--outfile")
        .arg(&crop)
        .output()
        .unwrap();
    assert!(out.status.success());
    let img = read(&crop);
    assert_eq!((img.width, img.height), (12, 12));

    // --quick divides the iterations by 16 (at least 1).
    let q = dir.path("q.json");
    let out = Command::new(exe())
        .arg(&scene)
        .args(["--quick", "--quiet", "--stats"])
        .arg(&q)
        .arg("--outfile")
        .arg(dir.path("q.pfm"))
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(std::fs::read_to_string(&q)
        .unwrap()
        .contains("\"iterations_completed\": 1"));

    // --radius auto picks a radius from the pixel footprint (a few pixels wide here).
    let a = dir.path("a.json");
    let out = Command::new(exe())
        .arg(&scene)
        .args([
            "--iterations",
            "1",
            "--quiet",
            "--radius",
            "auto",
            "--stats",
        ])
        .arg(&a)
        .arg("--outfile")
        .arg(dir.path("a.pfm"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let json = std::fs::read_to_string(&a).unwrap();
    let r0: f64 = json
        .split("\"initial_radius\": ")
        .nth(1)
        .and_then(|s| s.split([',', '}']).next())
        .and_then(|s| s.trim().parse().ok())
        .expect("initial radius in stats");
    // One pixel at distance ~5 with a 40° field over 24 pixels is ~0.15 wide.
    assert!(r0 > 0.05 && r0 < 1.0, "auto radius {r0}");

    // --write-every writes during the render (observable as the same final file); -v works.
    let out = Command::new(exe())
        .arg(&scene)
        .args(["--iterations", "2", "--write-every", "1", "-v"])
        .arg("--outfile")
        .arg(dir.path("w.png"))
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("wrote"));
    assert_eq!(read(&dir.path("w.png")).width, 24);
}

#[test]
fn nthreads_does_not_change_the_image() {
    let dir = TempDir::new("cli-threads");
    let scene = write_scene(&dir, 2, 20);
    let mut imgs = Vec::new();
    for n in ["1", "2"] {
        let f = dir.path(&format!("t{n}.pfm"));
        let out = Command::new(exe())
            .arg(&scene)
            .args(["--quiet", "--nthreads", n, "--outfile"])
            .arg(&f)
            .output()
            .unwrap();
        assert!(out.status.success());
        imgs.push(read(&f));
    }
    assert!(imgs[0] == imgs[1], "images differ between 1 and 2 threads");
}

#[test]
fn time_limit_stops_in_time_with_a_valid_image() {
    let dir = TempDir::new("cli-time");
    let scene = write_scene(&dir, 100_000, 48);
    let img = dir.path("t.pfm");
    let stats = dir.path("t.json");
    let t = Instant::now();
    let out = Command::new(exe())
        .arg(&scene)
        .args(["--quiet", "--time-limit", "1", "--outfile"])
        .arg(&img)
        .arg("--stats")
        .arg(&stats)
        .output()
        .unwrap();
    let elapsed = t.elapsed();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(elapsed < Duration::from_secs(20), "took {elapsed:?}");
    let json = std::fs::read_to_string(&stats).unwrap();
    assert!(json.contains("\"stopped_early\": true"), "{json}");
    let im = read(&img);
    assert_eq!(im.width, 48);
    assert!(im.pixels.iter().all(|p| p.iter().all(|v| v.is_finite())));
    assert!(im.pixels.iter().any(|p| p[1] > 0.0));
}

#[test]
fn sigint_finishes_the_iteration_writes_and_exits_130() {
    let dir = TempDir::new("cli-sigint");
    let scene = write_scene(&dir, 100_000, 48);
    let img = dir.path("i.pfm");
    let child = Command::new(exe())
        .arg(&scene)
        .args(["--quiet", "--outfile"])
        .arg(&img)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let im = read(&img);
    assert_eq!(im.width, 48);
    assert!(im.pixels.iter().any(|p| p[1] > 0.0));
    // No temporary files remain.
    let names: Vec<_> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(
        names.iter().all(|n| !n.to_string_lossy().contains(".tmp-")),
        "{names:?}"
    );
}

#[test]
fn integrator_flag_selects_the_path_tracer_and_spp() {
    let dir = TempDir::new("cli-path");
    let scene = write_scene(&dir, 4, 16);
    let stats = dir.path("p.json");
    let out = Command::new(exe())
        .arg(&scene)
        .args(["--integrator", "path", "--spp", "4", "--quiet", "--stats"])
        .arg(&stats)
        .arg("--outfile")
        .arg(dir.path("p.pfm"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = std::fs::read_to_string(&stats).unwrap();
    assert!(json.contains("\"integrator\": \"path\""), "{json}");
    assert!(json.contains("\"samples_per_pixel\": 4"), "{json}");
    let img = read(&dir.path("p.pfm"));
    assert!(img.pixels.iter().any(|p| p[1] > 0.0));
}

#[test]
fn diff_reports_statistics_and_writes_a_false_colour_image() {
    let dir = TempDir::new("cli-diff");
    let a = dir.path("a.pfm");
    let b = dir.path("b.pfm");
    let mk = |v: f32| caustica::imageio::RgbImage {
        width: 4,
        height: 3,
        pixels: vec![[v, v, v]; 12],
    };
    caustica::imageio::write_image(&a, &mk(0.5)).unwrap();
    caustica::imageio::write_image(&b, &mk(0.25)).unwrap();
    let d = dir.path("d.png");
    let out = Command::new(exe())
        .arg("diff")
        .arg(&a)
        .arg(&b)
        .arg("--out")
        .arg(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(report.to_lowercase().contains("rmse"), "{report}");
    let rmse_line = report
        .lines()
        .find(|l| l.trim_start().starts_with("RMSE"))
        .unwrap_or("");
    assert!(
        rmse_line.contains("2.500000e-1"),
        "the RMSE of a constant 0.25 offset: {report}"
    );
    let img = read(&d);
    // A brighter than B everywhere: red.
    assert!(
        img.pixels.iter().all(|p| p[0] > 0.5 && p[2] < 0.1),
        "{:?}",
        img.pixels[0]
    );
    // Mismatched sizes are an error, a missing argument a usage error.
    caustica::imageio::write_image(
        &b,
        &caustica::imageio::RgbImage {
            width: 2,
            height: 2,
            pixels: vec![[0.0; 3]; 4],
        },
    )
    .unwrap();
    let out = Command::new(exe())
        .arg("diff")
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let out = Command::new(exe()).arg("diff").arg(&a).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn memory_stays_flat_over_iterations() {
    let dir = TempDir::new("cli-mem");
    let scene = write_scene(&dir, 1, 64);
    let peak = |iters: &str| -> f64 {
        let stats = dir.path(&format!("m{iters}.json"));
        let out = Command::new(exe())
            .arg(&scene)
            .args([
                "--quiet",
                "--photons",
                "20000",
                "--iterations",
                iters,
                "--stats",
            ])
            .arg(&stats)
            .arg("--outfile")
            .arg(dir.path("m.pfm"))
            .output()
            .unwrap();
        assert!(out.status.success());
        let json = std::fs::read_to_string(&stats).unwrap();
        json.split("\"peak_memory_bytes\": ")
            .nth(1)
            .and_then(|s| s.split(',').next())
            .and_then(|s| s.trim().parse().ok())
            .expect("peak memory in the stats")
    };
    let (few, many) = (peak("2"), peak("24"));
    assert!(
        many <= few * 1.1 + 4e6,
        "peak memory grew from {few} to {many} bytes"
    );
}

fn run_ok(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn help_lists_the_new_flags_and_subcommands() {
    let out = run_ok(Command::new(exe()).arg("--help"));
    let h = String::from_utf8_lossy(&out.stdout);
    for word in [
        "--spp",
        "--adaptive-lights",
        "--deposit",
        "--display-server",
        "--reference",
        "--convergence-plot",
        "--seed",
        "--checkpoint",
        "--checkpoint-every",
        "--resume",
        "--shard",
        "--radius-schedule",
        "diff",
        "plot",
        "info",
        "merge",
        "completions",
        "--version",
    ] {
        assert!(h.contains(word), "--help does not mention {word}: {h}");
    }
    for sub in ["diff", "plot", "info", "merge", "completions"] {
        let out = run_ok(Command::new(exe()).args([sub, "--help"]));
        assert!(!out.stdout.is_empty(), "{sub} --help printed nothing");
    }
    let out = run_ok(Command::new(exe()).arg("--version"));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("caustica "));
}

#[test]
fn mistyped_flags_get_a_suggestion_and_exit_2() {
    let out = Command::new(exe())
        .args(["--iteratons", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("'--iterations'"), "no suggestion: {err}");
    // Values are checked with meaningful messages, all usage errors.
    for (args, msg) in [
        (vec!["--time-limit", "-1"], "from 0 to"),
        (vec!["--cropwindow", "0", "1.5", "0", "1"], "[0,1]"),
        (vec!["--display-server", "nowhere"], "HOST:PORT"),
        (vec!["--adaptive-lights", "maybe"], "on, off"),
        (vec!["--deposit", "scatter"], "gather, atomic"),
        (vec!["--convergence-plot", "c.png"], "--reference"),
        (
            vec!["--reference", "r.exr", "--convergence-plot", "c.jpg"],
            ".png",
        ),
        (vec!["diff", "a.exr", "b.exr", "--blocks", "65"], "1..=64"),
        (vec!["plot", "a.json"], "--out"),
        (vec!["completions", "tcsh"], "bash"),
    ] {
        let out = Command::new(exe()).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(msg), "{args:?}: {err}");
    }
}

#[test]
fn completions_are_generated_for_bash_zsh_and_fish() {
    for shell in ["bash", "zsh", "fish"] {
        let out = run_ok(Command::new(exe()).args(["completions", shell]));
        let script = String::from_utf8_lossy(&out.stdout);
        assert!(
            script.contains("caustica") && script.contains("display-server"),
            "{shell}: {script}"
        );
    }
}

#[test]
fn progress_without_a_terminal_is_plain_lines() {
    let dir = TempDir::new("cli-plain");
    let scene = write_scene(&dir, 3, 16);
    let out = run_ok(
        Command::new(exe())
            .arg(&scene)
            .arg("--outfile")
            .arg(dir.path("p.pfm"))
            .stderr(Stdio::piped()),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains('\r'), "carriage returns in a log: {err:?}");
    assert!(
        err.contains("iteration 1/3") && err.contains("iteration 3/3"),
        "{err}"
    );
    assert!(err.contains("Mphotons/s") && err.contains("ETA"), "{err}");
}

#[test]
fn stats_hold_the_settings_lights_and_are_valid_json() {
    let dir = TempDir::new("cli-statsjson");
    let scene = write_scene(&dir, 2, 16);
    let stats = dir.path("s.json");
    run_ok(
        Command::new(exe())
            .arg(&scene)
            .args(["--quiet", "--adaptive-lights", "off", "--deposit", "atomic"])
            .arg("--stats")
            .arg(&stats)
            .arg("--outfile")
            .arg(dir.path("s.pfm")),
    );
    let text = std::fs::read_to_string(&stats).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    assert_eq!(v["settings"]["integrator"], "sppm");
    assert_eq!(v["settings"]["adaptive_lights"], false);
    assert_eq!(v["iterations_completed"], 2);
    assert_eq!(v["image"]["width"], 16);
    let lights = v["lights"].as_array().expect("a per-light array");
    assert_eq!(lights.len(), 1);
    assert_eq!(lights[0]["photons_shot"], 10000);
    assert!(lights[0]["selection_probability"].as_f64().unwrap() > 0.99);
    assert!(v["times"]["photon_pass"].as_f64().unwrap() >= 0.0);
    // No reference: no convergence entries.
    assert!(v.get("convergence").is_none());
}

/// Renders the reference (more iterations) and a shorter render measured against it.
fn reference_render(dir: &TempDir, iterations: &str) -> (PathBuf, PathBuf, PathBuf) {
    let scene = write_scene(dir, 6, 20);
    let reference = dir.path("ref.exr");
    run_ok(
        Command::new(exe())
            .arg(&scene)
            .args(["--quiet", "--iterations", "24", "--outfile"])
            .arg(&reference),
    );
    let img = dir.path(&format!("r{iterations}.exr"));
    let stats = dir.path(&format!("r{iterations}.json"));
    let out = run_ok(
        Command::new(exe())
            .arg(&scene)
            .args(["--iterations", iterations, "--outfile"])
            .arg(&img)
            .arg("--reference")
            .arg(&reference)
            .arg("--stats")
            .arg(&stats)
            .arg("--convergence-plot")
            .arg(dir.path(&format!("r{iterations}.png"))),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("relMSE"),
        "no final figures in the summary: {err}"
    );
    (reference, img, stats)
}

#[test]
fn reference_records_every_iteration_and_matches_diff() {
    let dir = TempDir::new("cli-reference");
    let (reference, img, stats) = reference_render(&dir, "5");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let conv = v["convergence"].as_array().expect("a convergence array");
    assert_eq!(conv.len(), 5, "one entry per iteration: {conv:?}");
    let mut last_t = 0.0;
    for (i, c) in conv.iter().enumerate() {
        assert_eq!(c["iteration"], i as u64 + 1);
        let t = c["seconds"].as_f64().unwrap();
        assert!(t >= last_t, "times go backwards: {conv:?}");
        last_t = t;
        assert!(c["mse"].as_f64().unwrap() > 0.0 && c["rel_mse"].as_f64().unwrap() > 0.0);
    }
    // The final relMSE equals `caustica diff` of the output against the reference.
    let out = run_ok(Command::new(exe()).arg("diff").arg(&img).arg(&reference));
    let report = String::from_utf8_lossy(&out.stdout);
    let line = report
        .lines()
        .find(|l| l.trim_start().starts_with("relMSE"))
        .expect("a relMSE line");
    let from_diff: f64 = line.split_whitespace().nth(4).unwrap().parse().unwrap();
    let recorded = conv[4]["rel_mse"].as_f64().unwrap();
    assert!(
        (recorded - from_diff).abs() <= 1e-6 * from_diff,
        "stats {recorded} vs diff {from_diff}"
    );
    // RMSE² per channel averaged gives the MSE.
    let rmse_line = report
        .lines()
        .find(|l| l.trim_start().starts_with("RMSE"))
        .unwrap();
    let rmse: Vec<f64> = rmse_line
        .split_whitespace()
        .skip(1)
        .take(3)
        .map(|s| s.parse().unwrap())
        .collect();
    let mse = rmse.iter().map(|r| r * r).sum::<f64>() / 3.0;
    let recorded_mse = conv[4]["mse"].as_f64().unwrap();
    assert!(
        (recorded_mse - mse).abs() <= 1e-5 * mse,
        "{recorded_mse} vs {mse}"
    );
}

fn png_size(p: &Path) -> (usize, usize) {
    let bytes = std::fs::read(p).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is no PNG",
        p.display()
    );
    let img = read(p);
    (img.width, img.height)
}

#[test]
fn convergence_plots_are_pngs_of_the_expected_size() {
    let dir = TempDir::new("cli-plots");
    let (_, _, stats_a) = reference_render(&dir, "3");
    let (_, _, stats_b) = reference_render(&dir, "6");
    assert_eq!(png_size(&dir.path("r3.png")), (800, 600));
    let plot = dir.path("both.png");
    run_ok(
        Command::new(exe())
            .arg("plot")
            .arg(&stats_a)
            .arg(&stats_b)
            .arg("--out")
            .arg(&plot),
    );
    let (w, h) = png_size(&plot);
    assert_eq!((w, h), (800, 600));
    // Two coloured lines on a white page: some pixels are neither white nor grey.
    let img = read(&plot);
    let coloured = img
        .pixels
        .iter()
        .filter(|p| (p[0] - p[1]).abs() > 0.2 || (p[1] - p[2]).abs() > 0.2)
        .count();
    assert!(coloured > 100, "{coloured} coloured pixels");
    // A stats file without measurements is an error.
    let plain = dir.path("plain.json");
    run_ok(
        Command::new(exe())
            .arg(write_scene(&dir, 1, 8))
            .args(["--quiet", "--stats"])
            .arg(&plain)
            .arg("--outfile")
            .arg(dir.path("plain.pfm")),
    );
    let out = Command::new(exe())
        .arg("plot")
        .arg(&plain)
        .arg("--out")
        .arg(dir.path("no.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("convergence"));
    assert!(!dir.path("no.png").exists());
}

#[test]
fn a_missing_or_odd_sized_reference_is_an_error_before_rendering() {
    let dir = TempDir::new("cli-badref");
    let scene = write_scene(&dir, 2, 16);
    let odd = dir.path("odd.pfm");
    caustica::imageio::write_image(
        &odd,
        &caustica::imageio::RgbImage {
            width: 8,
            height: 16,
            pixels: vec![[0.5; 3]; 128],
        },
    )
    .unwrap();
    for reference in [odd, dir.path("missing.exr")] {
        let img = dir.path("x.pfm");
        let out = Command::new(exe())
            .arg(&scene)
            .arg("--outfile")
            .arg(&img)
            .arg("--reference")
            .arg(&reference)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains("reference"), "{err}");
        assert!(!err.contains("iteration"), "rendered anyway: {err}");
        assert!(!img.exists());
    }
    let out = Command::new(exe())
        .arg(&scene)
        .arg("--reference")
        .arg(dir.path("odd.pfm"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("8x16"));
}

#[test]
fn info_describes_the_cornell_box_without_rendering() {
    let dir = TempDir::new("cli-info");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.pbrt");
    let out = run_ok(
        Command::new(exe())
            .current_dir(&dir.0)
            .arg("info")
            .arg(&scene),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for word in [
        "cornell-box.pbrt",
        "camera: perspective",
        "film: 400x400 pixels",
        "caustica.exr",
        "integrator: sppm, 64 iterations, max depth 8, 200000 photons per iteration",
        "triangles",
        "sphere",
        "lights: 2",
        "direct lighting chooses among 1 group (",
        "area",
        "power",
        "materials:",
        "matte",
        "glass",
        "mirror",
        "textures:",
        "warnings:",
    ] {
        assert!(text.contains(word), "info lacks {word:?}:\n{text}");
    }
    // Nothing was rendered or written.
    assert_eq!(std::fs::read_dir(&dir.0).unwrap().count(), 0);
    // A bad scene is a located error with status 1.
    let bad = dir.path("bad.pbrt");
    std::fs::write(
        &bad,
        "WorldBegin\nShape \"sphere\" \"float radius\" [ 1\nWorldEnd\n",
    )
    .unwrap();
    let out = Command::new(exe()).arg("info").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.pbrt:2:"));
}

#[test]
fn diff_blocks_and_scale() {
    let dir = TempDir::new("cli-blocks");
    let a = dir.path("a.pfm");
    let b = dir.path("b.pfm");
    let mk = |v: f32| caustica::imageio::RgbImage {
        width: 8,
        height: 8,
        pixels: vec![[v, v, v]; 64],
    };
    caustica::imageio::write_image(&a, &mk(0.5)).unwrap();
    caustica::imageio::write_image(&b, &mk(0.25)).unwrap();
    let out = run_ok(
        Command::new(exe())
            .arg("diff")
            .arg(&a)
            .arg(&b)
            .args(["--blocks", "2", "--scale", "0.5", "--out"])
            .arg(dir.path("d.pfm")),
    );
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(
        report.contains("2.000"),
        "the A/B luminance ratio of 2: {report}"
    );
    // |d| = 0.25 at scale 0.5: half intensity.
    let d = read(&dir.path("d.pfm"));
    assert!((d.pixels[0][0] - 0.5).abs() < 1e-6, "{:?}", d.pixels[0]);
}

/// Mean over pixels and channels, and the standard error of that mean estimated from a
/// 4 x 4 grid of blocks (neighbouring pixels share photons, blocks hardly do).
fn mean_and_block_error(d: &caustica::imageio::RgbImage) -> (f64, f64) {
    let (w, h) = (d.width, d.height);
    let mut blocks = [0.0f64; 16];
    let mut counts = [0usize; 16];
    for y in 0..h {
        for x in 0..w {
            let b = (y * 4 / h) * 4 + x * 4 / w;
            blocks[b] += d.pixels[y * w + x].iter().map(|v| *v as f64).sum::<f64>() / 3.0;
            counts[b] += 1;
        }
    }
    let means: Vec<f64> = blocks
        .iter()
        .zip(counts)
        .map(|(s, c)| s / c as f64)
        .collect();
    let m = means.iter().sum::<f64>() / 16.0;
    let var = means.iter().map(|b| (b - m) * (b - m)).sum::<f64>() / 15.0;
    (m, (var / 16.0).sqrt())
}

#[test]
fn seeds_give_independent_noise_with_the_same_mean() {
    let dir = TempDir::new("cli-seed");
    let scene = write_scene(&dir, 8, 48);
    let render = |extra: &[&str], name: &str| {
        let f = dir.path(name);
        run_ok(
            Command::new(exe())
                .arg(&scene)
                .args(["--quiet", "--outfile"])
                .arg(&f)
                .args(extra),
        );
        read(&f)
    };
    for integrator in ["sppm", "path"] {
        let base = ["--integrator", integrator, "--spp", "16"];
        let plain = render(&base, &format!("{integrator}-plain.pfm"));
        let zero = render(
            &[&base[..], &["--seed", "0"]].concat(),
            &format!("{integrator}-0.pfm"),
        );
        assert!(
            plain.pixels == zero.pixels,
            "{integrator}: --seed 0 changed the image"
        );
        let a = render(
            &[&base[..], &["--seed", "1"]].concat(),
            &format!("{integrator}-1.pfm"),
        );
        let b = render(
            &[&base[..], &["--seed", "2"]].concat(),
            &format!("{integrator}-2.pfm"),
        );
        assert!(
            a.pixels != b.pixels && a.pixels != plain.pixels,
            "{integrator}: same noise"
        );
        // The difference of two independent renders has mean zero.
        let diff = caustica::imageio::RgbImage {
            width: a.width,
            height: a.height,
            pixels: a
                .pixels
                .iter()
                .zip(&b.pixels)
                .map(|(p, q)| [p[0] - q[0], p[1] - q[1], p[2] - q[2]])
                .collect(),
        };
        let (d, se) = mean_and_block_error(&diff);
        let (m, _) = mean_and_block_error(&a);
        assert!(m > 0.0);
        assert!(
            d.abs() <= 4.0 * se + 1e-4 * m,
            "{integrator}: means differ by {d} (standard error {se}, mean {m})"
        );
        eprintln!("{integrator}: mean {m:.5}, seed difference {d:.2e} ± {se:.2e}");
    }
}
