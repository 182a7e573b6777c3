//! Hostile input, run as a child process: values too large to render, resources the input
//! asks for and the machine cannot give, flags out of range, devices where files belong,
//! outputs that cannot be written, and a stop in the middle of a huge iteration. Each must
//! end with a clear message and the right exit status — never a panic, an abort, a
//! non-finite pixel or endless work — and a failed render writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::child::{exe, TempDir};

/// A scene of `world` under a small camera, written to `dir`/scene.pbrt; its image goes to
/// `dir`/out.pfm.
fn scene(dir: &TempDir, res: &str, integrator: &str, world: &str) -> PathBuf {
    let out = dir.path("out.pfm");
    let text = format!(
        r#"LookAt 0 0 5  0 0 0  0 1 0
Camera "perspective" "float fov" 40
Film "image" {res} "string filename" "{}"
Sampler "halton" "integer pixelsamples" 4
Integrator "{integrator}" "integer maxdepth" 5
WorldBegin
{world}
WorldEnd
"#,
        out.display()
    );
    let p = dir.path("scene.pbrt");
    std::fs::write(&p, text).unwrap();
    p
}

const SMALL: &str = r#""integer xresolution" 24 "integer yresolution" 24"#;
const LIGHT: &str = r#"LightSource "point" "rgb I" [10 10 10] "point from" [0 0 3]"#;

fn run(scene: &Path, extra: &[&str]) -> Output {
    Command::new(exe())
        .arg(scene)
        .args(["--quiet", "--iterations", "2", "--photons", "2000"])
        .args(extra)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 1 with a message containing every one of `needles`, no panic, and no image.
fn assert_error(o: &Output, image: &Path, needles: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for n in needles {
        assert!(e.contains(n), "{n:?} not in: {e}");
    }
    assert!(!image.exists(), "an image was written: {e}");
}

/// Exit 0 with an image whose pixels are all finite and some lit.
fn assert_finite_image(o: &Output, image: &Path) -> caustica::imageio::RgbImage {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    let img = caustica::imageio::read_image(image).expect(&e).image;
    assert!(
        img.pixels.iter().flatten().all(|v| v.is_finite()),
        "non-finite pixels"
    );
    assert!(img.pixels.iter().flatten().any(|v| *v > 0.0), "black image");
    img
}

#[test]
fn a_film_too_large_for_memory_is_an_error_naming_the_resolution() {
    for integrator in ["sppm", "path"] {
        let dir = TempDir::new("hostile-film");
        let res = r#""integer xresolution" 60000 "integer yresolution" 60000"#;
        let s = scene(&dir, res, integrator, &format!("{LIGHT}\nShape \"sphere\""));
        let o = run(&s, &[]);
        assert_error(
            &o,
            &dir.path("out.pfm"),
            &["60000 x 60000", "xresolution", "GiB"],
        );
    }
}

#[test]
fn subdivision_beyond_memory_is_a_located_error() {
    let dir = TempDir::new("hostile-subdiv");
    // 20 000 control triangles at 8 levels: 1.3 billion triangles.
    let mut idx = String::new();
    for _ in 0..20_000 {
        idx.push_str("0 1 2 ");
    }
    let world = format!(
        "{LIGHT}\nShape \"loopsubdiv\" \"integer levels\" 8 \"point P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [{idx}]"
    );
    let s = scene(&dir, SMALL, "sppm", &world);
    let o = run(&s, &[]);
    assert_error(
        &o,
        &dir.path("out.pfm"),
        &["scene.pbrt:8:", "loopsubdiv", "nlevels"],
    );
}

#[test]
fn huge_values_are_errors_at_their_place_or_render_finite() {
    let cases: [(&str, &[&str]); 5] = [
        (
            r#"LightSource "point" "rgb I" [1e38 1e38 1e38]"#,
            &["scene.pbrt:7:1", "power", "intensity"],
        ),
        (
            "AttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1e37 1e37 1e37]\nShape \"sphere\" \"float radius\" 1000\nAttributeEnd",
            &["scene.pbrt:8:1", "power", "area"],
        ),
        (
            "LightSource \"infinite\" \"rgb L\" [1e36 1e36 1e36]\nShape \"sphere\" \"float radius\" 1000",
            &["scene.pbrt:7:1", "power"],
        ),
        (
            "Scale 1e38 1 1\nShape \"sphere\"",
            &["scene.pbrt:7:1", "transform"],
        ),
        (
            "Material \"matte\" \"rgb Kd\" [3e38 1 1]\nShape \"sphere\"",
            &["scene.pbrt:7:", "Kd", "1e30"],
        ),
    ];
    for (world, needles) in cases {
        let dir = TempDir::new("hostile-values");
        let s = scene(&dir, SMALL, "sppm", world);
        assert_error(&run(&s, &[]), &dir.path("out.pfm"), needles);
    }
    // Large but renderable: a reflectance of 1e30 and an image texture at f32::MAX.
    for integrator in ["sppm", "path"] {
        let dir = TempDir::new("hostile-finite");
        let tex = dir.path("big.pfm");
        let mut bytes = b"PF\n2 2\n-1.0\n".to_vec();
        for _ in 0..12 {
            bytes.extend_from_slice(&3.0e38f32.to_le_bytes());
        }
        std::fs::write(&tex, bytes).unwrap();
        let world = format!(
            "{LIGHT}\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"{}\"\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\"\nMaterial \"matte\" \"rgb Kd\" [1e30 1e30 1e30]\nShape \"disk\" \"float height\" -1 \"float radius\" 3",
            tex.display()
        );
        let s = scene(&dir, SMALL, integrator, &world);
        let o = Command::new(exe())
            .arg(&s)
            .args(["--iterations", "2", "--photons", "2000", "--spp", "2"])
            .output()
            .unwrap();
        assert_finite_image(&o, &dir.path("out.pfm"));
        assert!(stderr(&o).contains("big.pfm"), "no warning: {}", stderr(&o));
    }
}

#[test]
fn unphysical_material_and_camera_values_are_located() {
    let errors: [(&str, &str, &[&str]); 3] = [
        (
            "Material \"glass\" \"float index\" 0",
            "",
            &["index of refraction"],
        ),
        (
            "Material \"glass\" \"float index\" -1.5",
            "",
            &["index of refraction"],
        ),
        ("", "180", &["fov", "between 0 and 180"]),
    ];
    for (material, fov, needles) in errors {
        let dir = TempDir::new("hostile-unphysical");
        let s = scene(
            &dir,
            SMALL,
            "sppm",
            &format!("{LIGHT}\n{material}\nShape \"sphere\""),
        );
        if !fov.is_empty() {
            let t = std::fs::read_to_string(&s)
                .unwrap()
                .replace("fov\" 40", &format!("fov\" {fov}"));
            std::fs::write(&s, t).unwrap();
        }
        assert_error(&run(&s, &[]), &dir.path("out.pfm"), needles);
    }
    for material in [
        "Material \"matte\" \"rgb Kd\" [-1 0.5 0.5]",
        "Material \"plastic\" \"float roughness\" -0.1",
    ] {
        let dir = TempDir::new("hostile-warned");
        let s = scene(
            &dir,
            SMALL,
            "sppm",
            &format!("{LIGHT}\n{material}\nShape \"sphere\""),
        );
        let o = Command::new(exe())
            .arg(&s)
            .args(["--iterations", "2", "--photons", "2000"])
            .output()
            .unwrap();
        assert_finite_image(&o, &dir.path("out.pfm"));
        assert!(
            stderr(&o).contains("scene.pbrt:8:") && stderr(&o).contains("warning"),
            "{}",
            stderr(&o)
        );
    }
}

#[test]
fn flags_out_of_range_exit_2_with_the_allowed_range() {
    for (flag, value, range) in [
        ("--time-limit", "1e20", "1e15"),
        ("--nthreads", "100000", "1024"),
        ("--photons", "4294967296", "4294967295"),
        ("--photons", "0", "4294967295"),
    ] {
        let t = Instant::now();
        let o = Command::new(exe()).args([flag, value]).output().unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {e}");
        assert!(e.contains(range) && !e.contains("panicked"), "{e}");
        assert!(t.elapsed() < Duration::from_secs(5));
    }
}

#[test]
fn devices_and_pipes_are_refused_where_files_belong() {
    let dir = TempDir::new("hostile-devices");
    let fifo = dir.path("pipe.ply");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let zero_png = dir.path("zero.png");
    std::os::unix::fs::symlink("/dev/zero", &zero_png).unwrap();
    let cases = [
        "Include \"/dev/zero\"".to_string(),
        format!("{LIGHT}\nShape \"plymesh\" \"string filename\" \"{}\"", fifo.display()),
        format!(
            "{LIGHT}\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"{}\"\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\"",
            zero_png.display()
        ),
    ];
    for world in cases {
        let s = scene(&dir, SMALL, "sppm", &world);
        let t = Instant::now();
        let o = run(&s, &[]);
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "took {:?}",
            t.elapsed()
        );
        assert_error(
            &o,
            &dir.path("out.pfm"),
            &["scene.pbrt:", "not a regular file"],
        );
    }
}

#[test]
fn unwritable_outputs_fail_before_anything_is_written() {
    let dir = TempDir::new("hostile-outputs");
    let s = scene(&dir, SMALL, "sppm", &format!("{LIGHT}\nShape \"sphere\""));
    let missing = dir.path("no-such-dir/stats.json");
    let o = run(&s, &["--stats", missing.to_str().unwrap()]);
    assert_error(&o, &dir.path("out.pfm"), &["--stats", "does not exist"]);
    let o = run(&s, &["--outfile", dir.0.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let plot = dir.path("nowhere/plot.png");
    let o = run(
        &s,
        &[
            "--reference",
            "missing.exr",
            "--convergence-plot",
            plot.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(!dir.path("out.pfm").exists());
}

/// A scene whose single iteration takes minutes (4 billion photons).
fn endless(dir: &TempDir) -> PathBuf {
    scene(
        dir,
        SMALL,
        "sppm",
        &format!(
            "{LIGHT}\nShape \"sphere\"\nShape \"disk\" \"float height\" -1 \"float radius\" 3"
        ),
    )
}

#[test]
fn a_signal_during_a_huge_iteration_exits_130_at_once_without_an_image() {
    let dir = TempDir::new("hostile-sigterm");
    let s = endless(&dir);
    let child = Command::new(exe())
        .arg(&s)
        .args(["--quiet", "--iterations", "4", "--photons", "4000000000"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let t = Instant::now();
    assert!(Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success());
    let o = child.wait_with_output().unwrap();
    assert!(
        t.elapsed() < Duration::from_secs(1),
        "took {:?}",
        t.elapsed()
    );
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(!dir.path("out.pfm").exists());
}

#[test]
fn the_time_limit_holds_inside_a_huge_iteration() {
    let dir = TempDir::new("hostile-limit");
    let s = endless(&dir);
    let t = Instant::now();
    let o = run(&s, &["--photons", "4000000000", "--time-limit", "1"]);
    assert!(
        t.elapsed() < Duration::from_secs(4),
        "took {:?}",
        t.elapsed()
    );
    // Not one iteration completed: an error, and no image.
    assert_error(&o, &dir.path("out.pfm"), &["time limit", "first iteration"]);
}

#[test]
fn a_stop_mid_iteration_gives_exactly_the_image_of_the_completed_iterations() {
    // Iterations of ~0.3 s each, stopped by the time limit inside one of them: the image
    // must equal (bit for bit) a render of that many iterations run to completion.
    let dir = TempDir::new("hostile-partial");
    let s = endless(&dir);
    let stats = dir.path("s.json");
    let o = run(
        &s,
        &[
            "--iterations",
            "1000",
            "--photons",
            "300000",
            "--time-limit",
            "1.5",
            "--stats",
            stats.to_str().unwrap(),
        ],
    );
    let img = assert_finite_image(&o, &dir.path("out.pfm"));
    let json = std::fs::read_to_string(&stats).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let done = v["iterations_completed"].as_u64().unwrap();
    assert!(done >= 1 && v["stopped_early"] == true, "{json}");
    let full = dir.path("full.pfm");
    let o = Command::new(exe())
        .arg(&s)
        .args(["--quiet", "--photons", "300000", "--iterations"])
        .arg(done.to_string())
        .arg("--outfile")
        .arg(&full)
        .output()
        .unwrap();
    let reference = assert_finite_image(&o, &full);
    assert!(img.pixels == reference.pixels, "the stopped render differs");
}

#[test]
fn a_stopped_path_tracer_gives_exactly_the_image_of_its_completed_passes() {
    // Progressive passes of 1, 1, 2, 4, … samples: the time limit abandons the running
    // pass, and the image must equal a render with the samples of the passes completed.
    let dir = TempDir::new("hostile-path-partial");
    let world =
        format!("{LIGHT}\nShape \"sphere\"\nShape \"disk\" \"float height\" -1 \"float radius\" 3");
    let s = scene(
        &dir,
        r#""integer xresolution" 64 "integer yresolution" 64"#,
        "path",
        &world,
    );
    let stats = dir.path("s.json");
    let o = Command::new(exe())
        .arg(&s)
        .args(["--quiet", "--spp", "100000", "--time-limit", "1", "--stats"])
        .arg(&stats)
        .output()
        .unwrap();
    let img = assert_finite_image(&o, &dir.path("out.pfm"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let done = v["iterations_completed"].as_u64().unwrap();
    assert!(
        v["stopped_early"] == true && (1..100000).contains(&done),
        "{v}"
    );
    let full = dir.path("full.pfm");
    let o = Command::new(exe())
        .arg(&s)
        .args(["--quiet", "--spp"])
        .arg(done.to_string())
        .arg("--outfile")
        .arg(&full)
        .output()
        .unwrap();
    let reference = assert_finite_image(&o, &full);
    assert!(
        img.pixels == reference.pixels,
        "the stopped path-traced image differs"
    );
}
