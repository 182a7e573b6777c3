//! The Slurm example for real: `examples/slurm/render.sbatch` submitted as an array job to
//! the Slurm cluster on this machine (`.ci/slurm-up` starts a one-node cluster; CI runs it),
//! its dependent merge job awaited, and the merged image compared, byte for byte, with the
//! image of one process. Skips (passing, with a message) where `sbatch` is not on PATH or no
//! cluster answers, so a user's plain `cargo test` passes.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::common::child::exe;

fn cluster_is_up() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%t"])
        .output()
        .is_ok_and(|o| {
            o.status.success() && {
                let s = String::from_utf8_lossy(&o.stdout);
                s.lines()
                    .any(|l| ["idle", "mix", "alloc"].contains(&l.trim()))
            }
        })
}

const SCENE: &str = r#"
LookAt 0 2 5  0 0.5 0  0 1 0
Camera "perspective" "float fov" [ 45 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 32 ]
Integrator "sppm" "integer numiterations" [ 9 ] "integer photonsperiteration" [ 50000 ]
    "float radius" [ 0.15 ]
WorldBegin
LightSource "point" "point from" [ 1 3 1 ] "rgb I" [ 10 10 10 ]
Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -5 0 -5  -5 0 5  5 0 5  5 0 -5 ]
Material "plastic" "rgb Kd" [ 0.2 0.3 0.6 ] "float roughness" 0.05
Shape "sphere" "float radius" [ 0.6 ]
WorldEnd
"#;

#[test]
fn the_slurm_example_renders_and_merges_to_the_single_process_image() {
    let sbatch_on_path = Command::new("sbatch").arg("--version").output().is_ok();
    if !sbatch_on_path || !cluster_is_up() {
        eprintln!("no Slurm cluster here (sbatch on PATH: {sbatch_on_path}): skipped");
        return;
    }
    let dir = std::env::temp_dir().join(format!("caustica-slurm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.pbrt");
    std::fs::write(&scene, SCENE).unwrap();
    let out = dir.join("out");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/slurm/render.sbatch");
    let submit = Command::new("sbatch")
        .args(["--parsable", "--array=0-2", "--chdir"])
        .arg(&dir)
        .arg(&script)
        .arg(&scene)
        .arg(&out)
        .env("CAUSTICA", exe())
        .output()
        .unwrap();
    assert!(
        submit.status.success(),
        "sbatch: {}",
        String::from_utf8_lossy(&submit.stderr)
    );
    let job = String::from_utf8_lossy(&submit.stdout).trim().to_string();
    let merged = out.join("image.exr");
    let start = Instant::now();
    while !merged.exists() || jobs_pending(&job) {
        if start.elapsed() > Duration::from_secs(300) {
            let logs = logs(&dir);
            let _ = Command::new("scancel").arg(&job).status();
            panic!("the Slurm jobs did not finish in 5 minutes:\n{logs}");
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let single: PathBuf = dir.join("single.exr");
    let o = Command::new(exe())
        .arg(&scene)
        .args(["--quiet", "--radius-schedule", "global", "--outfile"])
        .arg(&single)
        .output()
        .unwrap();
    assert!(o.status.success());
    let same = std::fs::read(&single).unwrap() == std::fs::read(&merged).unwrap();
    let logs = logs(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        same,
        "the merged image differs from the single-process one:\n{logs}"
    );
}

/// Whether any job of the array or its merge job is still queued or running.
fn jobs_pending(array_job: &str) -> bool {
    let o = Command::new("squeue")
        .args(["-h", "-o", "%i %j"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    s.lines()
        .any(|l| l.starts_with(array_job) || l.contains("caustica-merge"))
}

fn logs(dir: &Path) -> String {
    let mut s = String::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        if e.path().extension().is_some_and(|x| x == "log") {
            s += &format!(
                "--- {}\n{}\n",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    s
}
