//! Checkpoints, resume, shards and merge, as child processes: a resumed render equals one
//! that ran straight through, bit for bit, whatever the stop points and thread counts; the
//! global schedule's shards merge, in any order, into exactly the single-process image; and
//! every wrong part or checkpoint is refused with a message, changing nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use crate::common::child::{exe, TempDir};

/// A diffuse room with a glossy sphere and two lights (so the adaptive light choice has
/// state to carry over).
fn write_scene(dir: &TempDir, name: &str, intensity: f32) -> PathBuf {
    let text = format!(
        r#"
LookAt 0 2 5  0 0.5 0  0 1 0
Camera "perspective" "float fov" [ 45 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 32 ]
Integrator "sppm" "integer numiterations" [ 16 ] "integer photonsperiteration" [ 400000 ]
    "float radius" [ 0.15 ]
WorldBegin
LightSource "point" "point from" [ 1 3 1 ] "rgb I" [ {intensity} {intensity} {intensity} ]
LightSource "spot" "point from" [ -2 3 2 ] "point to" [ 0 0 0 ] "rgb I" [ 20 20 20 ]
Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -5 0 -5  -5 0 5  5 0 5  5 0 -5 ]
Material "plastic" "rgb Kd" [ 0.2 0.3 0.6 ] "float roughness" 0.05
Shape "sphere" "float radius" [ 0.6 ]
WorldEnd
"#
    );
    let p = dir.path(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&str]) -> Output {
    Command::new(exe())
        .args(args)
        .stdout(Stdio::null())
        .output()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn fails_with(o: &Output, needle: &str) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains(needle), "{needle:?} not in: {e}");
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

fn stats_iterations(p: &Path) -> (u64, bool) {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    (
        v["iterations_completed"].as_u64().unwrap(),
        v["stopped_early"].as_bool().unwrap(),
    )
}

/// Resumes `checkpoint` with a short time limit until the render is complete; returns the
/// number of segments. Threads alternate between 1 and 2. A segment that completes no
/// iteration (a loaded machine: every test of the suite runs beside others) doubles the
/// limit for the next, so the loop ends however slow the host is, and the stops still fall
/// inside iterations (a segment that finds no iteration done before it and completes none
/// exits with an error, as the first run may).
fn resume_until_done(dir: &TempDir, checkpoint: &str, limit: f64) -> usize {
    let stats = dir.arg("seg.json");
    let mut limit = limit;
    let mut done = 0;
    for segment in 1..40 {
        let threads = if segment % 2 == 0 { "1" } else { "2" };
        let o = run(&[
            "--quiet",
            "--resume",
            checkpoint,
            "--time-limit",
            &format!("{limit}"),
            "--nthreads",
            threads,
            "--stats",
            &stats,
        ]);
        if o.status.code() == Some(1)
            && String::from_utf8_lossy(&o.stderr).contains("before the first iteration completed")
        {
            // No iteration yet, in the first run nor in this segment: no image and no
            // statistics, only the checkpoint's state (the CLI's exit code 1).
            limit *= 2.0;
            continue;
        }
        ok(&o);
        let (iterations, stopped) = stats_iterations(Path::new(&stats));
        if !stopped {
            return segment;
        }
        if iterations <= done {
            limit *= 2.0;
        }
        done = done.max(iterations);
    }
    panic!("the render never completed");
}

#[test]
fn a_resumed_render_equals_one_run_straight_through() {
    let dir = TempDir::new("ckpt-resume");
    let scene = write_scene(&dir, "scene.pbrt", 10.0);
    let s = scene.to_str().unwrap();
    for schedule in ["perpixel", "global"] {
        let straight = dir.arg(&format!("straight-{schedule}.pfm"));
        ok(&run(&[
            s,
            "--quiet",
            "--radius-schedule",
            schedule,
            "--outfile",
            &straight,
        ]));
        // Stopped by a time limit inside iterations, several times, then resumed.
        let resumed = dir.arg(&format!("resumed-{schedule}.pfm"));
        let ck = dir.arg(&format!("{schedule}.ckpt.exr"));
        let o = run(&[
            s,
            "--quiet",
            "--radius-schedule",
            schedule,
            "--outfile",
            &resumed,
            "--checkpoint",
            &ck,
            "--time-limit",
            "0.25",
            "--nthreads",
            "1",
        ]);
        // Not one iteration may have completed: then there is no image yet, only the state.
        assert!(matches!(o.status.code(), Some(0 | 1)), "{o:?}");
        assert!(Path::new(&ck).exists());
        let segments = resume_until_done(&dir, &ck, 0.3);
        assert!(
            segments >= 2,
            "{schedule}: the stops did not interrupt the render"
        );
        assert!(
            bytes(Path::new(&straight)) == bytes(Path::new(&resumed)),
            "{schedule}: the resumed image differs from the straight one"
        );
    }
}

#[test]
fn an_interrupted_render_resumes_exactly() {
    let dir = TempDir::new("ckpt-sigint");
    let scene = write_scene(&dir, "scene.pbrt", 10.0);
    let s = scene.to_str().unwrap();
    let straight = dir.arg("straight.exr");
    ok(&run(&[
        s,
        "--quiet",
        "--iterations",
        "100",
        "--photons",
        "60000",
        "--outfile",
        &straight,
    ]));
    let out = dir.arg("out.exr");
    let ck = dir.arg("state.exr");
    let child = Command::new(exe())
        .args([
            s,
            "--quiet",
            "--iterations",
            "100",
            "--photons",
            "60000",
            "--outfile",
            &out,
            "--checkpoint",
            &ck,
        ])
        .args(["--checkpoint-every", "4"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    ok(&run(&["--quiet", "--resume", &ck]));
    assert!(bytes(Path::new(&straight)) == bytes(Path::new(&out)));
    // The checkpoint is an EXR any viewer opens: its R, G, B preview is the image.
    let preview = caustica::imageio::read_image(Path::new(&ck)).unwrap().image;
    let image = caustica::imageio::read_image(Path::new(&out))
        .unwrap()
        .image;
    assert_eq!((preview.width, preview.height), (image.width, image.height));
    for (p, q) in preview.pixels.iter().zip(&image.pixels) {
        for c in 0..3 {
            assert!(
                (p[c] - q[c]).abs() <= 1e-3 * q[c].abs() + 1e-4,
                "{p:?} {q:?}"
            );
        }
    }
}

fn render_shards(dir: &TempDir, scene: &str, n: u32, tag: &str) -> Vec<String> {
    (0..n)
        .map(|k| {
            let part = dir.arg(&format!("{tag}-part{k}.exr"));
            let threads = if k % 2 == 0 { "1" } else { "2" };
            ok(&run(&[
                scene,
                "--quiet",
                "--radius-schedule",
                "global",
                "--shard",
                &format!("{k}/{n}"),
                "--checkpoint",
                &part,
                "--nthreads",
                threads,
                "--outfile",
                &dir.arg(&format!("{tag}-shard{k}.pfm")),
            ]));
            part
        })
        .collect()
}

#[test]
fn shards_merge_in_any_order_into_the_single_process_image() {
    let dir = TempDir::new("ckpt-shards");
    let scene = write_scene(&dir, "scene.pbrt", 10.0);
    let s = scene.to_str().unwrap();
    let single = dir.arg("single.pfm");
    ok(&run(&[
        s,
        "--quiet",
        "--radius-schedule",
        "global",
        "--outfile",
        &single,
    ]));
    let parts = render_shards(&dir, s, 3, "a");
    for (i, order) in [[0usize, 1, 2], [2, 0, 1], [1, 2, 0]].iter().enumerate() {
        let merged = dir.arg(&format!("merged{i}.pfm"));
        let mut args = vec!["merge"];
        args.extend(order.iter().map(|&k| parts[k].as_str()));
        args.extend(["--outfile", &merged]);
        ok(&run(&args));
        assert!(
            bytes(Path::new(&single)) == bytes(Path::new(&merged)),
            "merge in order {order:?} differs from the single-process image"
        );
    }
    // A shard's own image is an unbiased estimate too: same mean, within its noise.
    let whole = caustica::imageio::read_image(Path::new(&single))
        .unwrap()
        .image;
    let one = caustica::imageio::read_image(&dir.path("a-shard1.pfm"))
        .unwrap()
        .image;
    let mean = |im: &caustica::imageio::RgbImage| {
        im.pixels.iter().map(|p| p[1] as f64).sum::<f64>() / im.pixels.len() as f64
    };
    assert!((mean(&one) - mean(&whole)).abs() < 0.05 * mean(&whole));
}

#[test]
fn wrong_parts_and_checkpoints_are_refused_and_change_nothing() {
    let dir = TempDir::new("ckpt-refuse");
    let scene = write_scene(&dir, "scene.pbrt", 10.0);
    let s = scene.to_str().unwrap();
    let parts = render_shards(&dir, s, 3, "a");
    let out = dir.path("out.pfm");
    std::fs::write(&out, b"keep me").unwrap();
    let o = out.to_str().unwrap();
    fails_with(
        &run(&["merge", &parts[0], &parts[2], "--outfile", o]),
        "missing shards: 1/3",
    );
    fails_with(
        &run(&[
            "merge",
            &parts[0],
            &parts[1],
            &parts[1],
            &parts[2],
            "--outfile",
            o,
        ]),
        "both shard 1/3",
    );
    // A part of another scene (a brighter light), and of another shard count.
    let other_scene = write_scene(&dir, "other.pbrt", 11.0);
    let other = render_shards(&dir, other_scene.to_str().unwrap(), 3, "b");
    fails_with(
        &run(&["merge", &parts[0], &other[1], &parts[2], "--outfile", o]),
        "different renders",
    );
    let two = render_shards(&dir, s, 2, "c");
    fails_with(
        &run(&["merge", &parts[0], &two[1], "--outfile", o]),
        "different renders",
    );
    // An incomplete part: stopped at once by its time limit.
    let partial = dir.arg("partial.exr");
    let r = run(&[
        s,
        "--quiet",
        "--radius-schedule",
        "global",
        "--shard",
        "1/3",
        "--checkpoint",
        &partial,
        "--time-limit",
        "0",
        "--outfile",
        &dir.arg("p.pfm"),
    ]);
    assert_eq!(r.status.code(), Some(1));
    fails_with(
        &run(&["merge", &parts[0], &partial, &parts[2], "--outfile", o]),
        "incomplete",
    );
    // Damaged and foreign files.
    let truncated = dir.path("truncated.exr");
    let b = bytes(Path::new(&parts[0]));
    std::fs::write(&truncated, &b[..b.len() / 2]).unwrap();
    let t = truncated.to_str().unwrap();
    fails_with(
        &run(&["merge", t, &parts[1], &parts[2], "--outfile", o]),
        "truncated.exr",
    );
    let plain = dir.arg("plain.exr");
    ok(&run(&[
        s,
        "--quiet",
        "--iterations",
        "1",
        "--outfile",
        &plain,
    ]));
    fails_with(&run(&["--resume", &plain]), "not a Caustica checkpoint");
    fails_with(&run(&["--resume", t]), "truncated.exr");
    // Per-pixel state cannot be sharded, nor merged.
    fails_with(
        &run(&[s, "--quiet", "--shard", "0/2", "--outfile", o]),
        "global radius schedule",
    );
    assert_eq!(
        bytes(&out),
        b"keep me",
        "a refused merge or render touched the output"
    );
    // A resume after the scene changed.
    let ck = dir.arg("state.exr");
    let img = dir.arg("img.pfm");
    ok(&run(&[
        s,
        "--quiet",
        "--iterations",
        "2",
        "--checkpoint",
        &ck,
        "--outfile",
        &img,
    ]));
    let before = bytes(Path::new(&img));
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace("0.6 0.6 0.6", "0.5 0.6 0.6");
    std::fs::write(&scene, text).unwrap();
    fails_with(
        &run(&["--quiet", "--resume", &ck, "--iterations", "4"]),
        "other scene files",
    );
    assert_eq!(bytes(Path::new(&img)), before);
}

#[test]
fn a_resume_after_a_mesh_or_image_the_scene_reads_changed_is_refused() {
    let dir = TempDir::new("ckpt-aux-files");
    let ply = |z: f32| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
             property float z\nelement face 2\nproperty list uchar int vertex_indices\n\
             end_header\n-5 0 -5\n-5 0 {z}\n5 0 {z}\n5 0 -5\n3 0 1 2\n3 0 2 3\n"
        )
    };
    // A 2 × 1 PFM texture.
    let pfm = |v: f32| {
        let mut b = b"PF\n2 1\n-1.0\n".to_vec();
        for x in [v, v, v, 0.2, 0.2, 0.2] {
            b.extend_from_slice(&x.to_le_bytes());
        }
        b
    };
    std::fs::write(dir.path("floor.ply"), ply(5.0)).unwrap();
    std::fs::write(dir.path("tex.pfm"), pfm(0.7)).unwrap();
    let scene = dir.path("scene.pbrt");
    std::fs::write(
        &scene,
        r#"
LookAt 0 2 5  0 0.5 0  0 1 0
Camera "perspective" "float fov" [ 45 ]
Film "image" "integer xresolution" [ 24 ] "integer yresolution" [ 16 ]
Integrator "sppm" "integer numiterations" [ 4 ] "integer photonsperiteration" [ 20000 ]
WorldBegin
LightSource "point" "point from" [ 1 3 1 ] "rgb I" [ 10 10 10 ]
Texture "t" "spectrum" "imagemap" "string filename" "tex.pfm"
Material "matte" "texture Kd" "t"
Shape "plymesh" "string filename" "floor.ply"
WorldEnd
"#,
    )
    .unwrap();
    let s = scene.to_str().unwrap();
    let ck = dir.arg("state.exr");
    let img = dir.arg("img.pfm");
    let first = || {
        ok(&run(&[
            s,
            "--quiet",
            "--iterations",
            "2",
            "--checkpoint",
            &ck,
            "--outfile",
            &img,
        ]))
    };
    let resume = || run(&["--quiet", "--resume", &ck, "--iterations", "4"]);
    // Unchanged files: the resume goes on.
    first();
    ok(&resume());
    // A changed mesh, then a changed texture: refused, the image untouched.
    for (file, changed, original) in [
        ("floor.ply", ply(4.0).into_bytes(), ply(5.0).into_bytes()),
        ("tex.pfm", pfm(0.6), pfm(0.7)),
    ] {
        first();
        let before = bytes(Path::new(&img));
        std::fs::write(dir.path(file), &changed).unwrap();
        fails_with(&resume(), "other scene files");
        assert_eq!(bytes(Path::new(&img)), before, "{file}");
        std::fs::write(dir.path(file), &original).unwrap();
    }
}
