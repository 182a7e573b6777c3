//! Every scene of the shared corpus (`../shared/corpus`, beside the repository) parses and
//! builds. The corpus is not part of a user's clone: the test says so and skips without it.

use std::path::{Path, PathBuf};

fn corpus_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus");
    d.is_dir().then_some(d)
}

/// The main scene files listed in every scene folder's MAIN.txt.
fn main_files(corpus: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut dirs: Vec<_> = std::fs::read_dir(corpus)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    for d in dirs {
        if let Ok(list) = std::fs::read_to_string(d.join("MAIN.txt")) {
            for line in list.lines().map(str::trim).filter(|l| !l.is_empty()) {
                out.push(d.join(line));
            }
        }
    }
    out
}

#[test]
fn every_corpus_scene_parses_and_builds() {
    let Some(corpus) = corpus_dir() else {
        eprintln!("skipping: ../shared/corpus is not present (it is not part of the repository)");
        return;
    };
    let files = main_files(&corpus);
    assert!(
        files.len() >= 20,
        "expected the corpus's main files, found {}",
        files.len()
    );
    let mut failures = Vec::new();
    let mut missing = 0;
    for f in &files {
        match caustica::scene::load_file(f) {
            Ok(scene) => {
                assert!(
                    scene.geometry.bounds().min.is_finite()
                        || scene.geometry.stats().primitives == 0
                );
            }
            Err(e) => {
                if e.is_file_not_found() && e.loc.is_some() {
                    missing += 1;
                    eprintln!("missing file (allowed): {e}");
                } else {
                    failures.push(format!("{}:\n{e}", f.display()));
                }
            }
        }
    }
    eprintln!(
        "{} scenes, {} with a missing referenced file",
        files.len(),
        missing
    );
    assert!(
        failures.is_empty(),
        "scenes that failed:\n{}",
        failures.join("\n\n")
    );
}

/// Every corpus scene renders with SPPM at a tiny resolution: no pixel is NaN or infinite, and
/// no warning says a scene type is not supported (integrators other than sppm/path fall back to
/// sppm by design, and animated transforms use their start transform: those warnings are allowed).
#[test]
fn every_corpus_scene_renders_at_tiny_resolution() {
    use caustica::integrators::sppm::{self, RenderOptions};
    use caustica::integrators::{IntegratorSettings, SppmSettings};
    let Some(corpus) = corpus_dir() else {
        eprintln!("skipping: ../shared/corpus is not present (it is not part of the repository)");
        return;
    };
    let mut failures = Vec::new();
    for f in main_files(&corpus) {
        // Keep the film's aspect ratio with the longer side 24 pixels.
        let full = match caustica::scene::load_file(&f) {
            Ok(s) => s.film.resolution,
            Err(_) => continue, // a file the corpus lacks (checked by the test above)
        };
        let k = full[0].max(full[1]) as f64 / 24.0;
        let res = [
            ((full[0] as f64 / k).round() as usize).max(1),
            ((full[1] as f64 / k).round() as usize).max(1),
        ];
        let scene = caustica::scene::load_file_at_resolution(&f, res).unwrap();
        for w in &scene.warnings {
            let m = &w.message;
            let allowed = m.starts_with("integrator") || m.starts_with("animated transforms");
            if m.contains("not supported") && !allowed {
                failures.push(format!("{}: {w}", f.display()));
            }
        }
        if scene.lights.is_empty() {
            continue;
        }
        let max_depth = match &scene.integrator {
            IntegratorSettings::Sppm(s) => s.max_depth,
            IntegratorSettings::Path(p) => p.max_depth,
        };
        let settings = SppmSettings {
            iterations: 2,
            max_depth: max_depth.min(8),
            photons_per_iteration: 4000,
            radius: 1.0,
            ..Default::default()
        };
        let opts = RenderOptions {
            auto_radius: true,
            ..Default::default()
        };
        match sppm::render(&scene, &settings, &opts, None, None) {
            Ok(r) => {
                if let Some(p) = r.image.iter().find(|p| !p.is_finite()) {
                    failures.push(format!("{}: a pixel is {p:?}", f.display()));
                }
            }
            Err(e) => failures.push(format!("{}: {e}", f.display())),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
