//! Caustica against pbrt-v3's own renders of the corpus's `*.check.pbrt` scenes
//! (`../shared/corpus-checks/NAME.exr`, made by pbrt-v3 from exactly those files).
//!
//! Each scene is rendered with the CLI at the file's settings and compared on a 4 × 4 grid of
//! blocks: the channel means of the whole image within 3 %, and the mean luminance of every
//! block that holds at least 1 % of the image's mean within 8 %. The 1024-sample veach-mis
//! variant is rendered at 256 samples for that (its block means are well converged there),
//! and once more at 64 samples, whose relative MSE against pbrt-v3's 1024-sample image must
//! be within twice pbrt-v3's own at 64 samples (0.022).
//!
//! Neither the corpus nor pbrt-v3's images are part of a user's clone: the test says so and
//! skips without them.

use caustica::diff::{block_means, diff_stats, Image};
use std::path::{Path, PathBuf};
use std::process::Command;

fn shared() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared");
    (d.join("corpus").is_dir() && d.join("corpus-checks").is_dir()).then_some(d)
}

/// `figures/f3-18.check.pbrt` → `figures__f3-18`; deeper folders join with `_`
/// (`hackmad-tests/lights/goniometric.check.pbrt` → `hackmad-tests__lights_goniometric`).
fn check_name(rel: &Path) -> String {
    let parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().to_string())
        .collect();
    let (last, dirs) = parts.split_last().unwrap();
    let stem = last.trim_end_matches(".check.pbrt");
    match dirs.split_first() {
        Some((first, [])) => format!("{first}__{stem}"),
        Some((first, rest)) => format!("{first}__{}_{stem}", rest.join("_")),
        None => stem.to_string(),
    }
}

fn find_checks(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            find_checks(&p, out);
        } else if p.to_string_lossy().ends_with(".check.pbrt") {
            out.push(p);
        }
    }
}

fn read(path: &Path) -> Image {
    let img = caustica::imageio::read_image(path)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.message));
    Image {
        width: img.image.width,
        height: img.image.height,
        pixels: img.image.pixels,
    }
}

fn render(scene: &Path, out: &Path, extra: &[&str]) {
    let st = Command::new(env!("CARGO_BIN_EXE_caustica"))
        .arg(scene)
        .arg("--outfile")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .status()
        .unwrap();
    assert!(st.success(), "{} failed to render", scene.display());
}

fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Problems with `a` against pbrt-v3's `b` (empty: they agree).
fn compare(a: &Image, b: &Image) -> Vec<String> {
    let mut problems = Vec::new();
    let s = diff_stats(a, b).unwrap();
    for c in 0..3 {
        let r = s.mean_a[c] / s.mean_b[c];
        if (r - 1.0).abs() > 0.03 || !r.is_finite() {
            problems.push(format!(
                "channel {c} mean {:.4} vs {:.4} (ratio {r:.3})",
                s.mean_a[c], s.mean_b[c]
            ));
        }
    }
    let mean = luminance(s.mean_b);
    for bl in block_means(a, b, 4).unwrap() {
        if bl.mean_b < 0.01 * mean {
            continue;
        }
        let r = bl.mean_a / bl.mean_b;
        if (r - 1.0).abs() > 0.08 || !r.is_finite() {
            problems.push(format!(
                "block ({}, {}) mean {:.4} vs {:.4} (ratio {r:.3})",
                bl.bx, bl.by, bl.mean_a, bl.mean_b
            ));
        }
    }
    problems
}

#[test]
fn check_scenes_match_pbrt_v3() {
    let Some(shared) = shared() else {
        eprintln!("skipping: ../shared/corpus and ../shared/corpus-checks are not present");
        return;
    };
    let corpus = shared.join("corpus");
    let mut scenes = Vec::new();
    find_checks(&corpus, &mut scenes);
    assert!(scenes.len() >= 8, "found {} check scenes", scenes.len());
    let tmp = std::env::temp_dir().join(format!("caustica-checks-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let mut failures = Vec::new();
    let mut compared = 0;
    for scene in &scenes {
        let name = check_name(scene.strip_prefix(&corpus).unwrap());
        let reference = shared.join("corpus-checks").join(format!("{name}.exr"));
        if !reference.exists() {
            continue;
        }
        let out = tmp.join(format!("{name}.exr"));
        let extra: &[&str] = if name == "veach-mis__mis" {
            &["--spp", "256"]
        } else {
            &[]
        };
        render(scene, &out, extra);
        let problems = compare(&read(&out), &read(&reference));
        compared += 1;
        if !problems.is_empty() {
            failures.push(format!("{name}:\n  {}", problems.join("\n  ")));
        }
    }
    assert!(compared >= 8, "only {compared} scenes had a pbrt-v3 image");
    let _ = std::fs::remove_dir_all(&tmp);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn veach_mis_noise_at_64_samples() {
    let Some(shared) = shared() else {
        eprintln!("skipping: ../shared/corpus and ../shared/corpus-checks are not present");
        return;
    };
    let tmp = std::env::temp_dir().join(format!("caustica-mis64-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let out = tmp.join("mis64.exr");
    render(
        &shared.join("corpus/veach-mis/mis.check.pbrt"),
        &out,
        &["--spp", "64"],
    );
    let s = diff_stats(
        &read(&out),
        &read(&shared.join("corpus-checks/veach-mis__mis.exr")),
    )
    .unwrap();
    let rel = (s.rel_mse[0] + s.rel_mse[1] + s.rel_mse[2]) / 3.0;
    let _ = std::fs::remove_dir_all(&tmp);
    // pbrt-v3 itself reaches 0.022 at 64 samples per pixel.
    assert!(rel <= 2.0 * 0.022, "relative MSE {rel:.4} at 64 spp");
}
