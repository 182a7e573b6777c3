//! SPPM benchmark: renders fixed scenes for a fixed number of iterations and prints the time
//! of each pass, photons per second and peak memory (each scene in a child process, so the
//! memory figure is its own).
//!
//! `cargo bench --bench sppm`. Scenes: the demo Cornell box (400×400, maxdepth 8, radius
//! 0.05, 8 iterations of 200,000 photons) and, when `../shared/corpus` is present,
//! killeroo-simple (700×700, sppm, 16 iterations of 200,000 photons).
//!
//! Then light selection: for the scenes of `scenes/` with several lights (and the corpus's
//! caustic-glass at 350×500 when present), the relative MSE of 8 iterations of 200,000
//! photons against a 512-iteration reference (rendered once and kept in
//! `target/bench-reference/`, keyed by the scene's text), and the time per iteration, for
//! three ways of choosing lights: by power for direct light and photons (Caustica before the
//! light BVH), uniformly for direct light and by power for photons (pbrt-v3's SPPM), and the
//! light BVH with adaptive photon selection (the default). `CAUSTICA_BENCH_SELECTION=0` skips
//! it.

use caustica::integrators::sppm::{self, RenderOptions};
use caustica::integrators::{IntegratorSettings, SppmSettings};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn killeroo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/corpus/killeroo-simple/killeroo-simple.pbrt")
}

fn run(name: &str) {
    let t = Instant::now();
    let (scene, settings) = match name {
        "cornell" => {
            let s = caustica::scene::load_str(
                caustica::cli::DEMO_SCENE,
                "cornell-box.pbrt",
                Path::new("."),
            )
            .unwrap();
            let set = SppmSettings {
                iterations: 8,
                max_depth: 8,
                photons_per_iteration: 200_000,
                radius: 0.05,
                ..Default::default()
            };
            (s, set)
        }
        _ => {
            let s = caustica::scene::load_file(&killeroo()).unwrap();
            let max_depth = match &s.integrator {
                IntegratorSettings::Sppm(p) => p.max_depth,
                IntegratorSettings::Path(p) => p.max_depth,
            };
            let set = SppmSettings {
                iterations: 16,
                max_depth,
                photons_per_iteration: 200_000,
                ..Default::default()
            };
            (s, set)
        }
    };
    let load = t.elapsed();
    let cpu0 = cpu_seconds();
    let r = sppm::render(&scene, &settings, &RenderOptions::default(), None, None).unwrap();
    let cpu = cpu_seconds() - cpu0;
    let t = &r.times;
    println!(
        "{name}: {}x{}, {} iterations of {} photons, maxdepth {}",
        r.width, r.height, r.iterations, r.photons_per_iteration, settings.max_depth
    );
    println!(
        "  load {:.2} s; render {:.2} s wall, {:.2} s CPU ({} threads)",
        load.as_secs_f64(),
        r.total.as_secs_f64(),
        cpu,
        rayon::current_num_threads()
    );
    println!(
        "  passes: camera {:.2} s, grid {:.2} s, photons {:.2} s, update {:.2} s",
        t.camera.as_secs_f64(),
        t.grid.as_secs_f64(),
        t.photons.as_secs_f64(),
        t.update.as_secs_f64()
    );
    println!(
        "  {:.2} Mphotons/s in the photon pass, {:.2} checks and {:.2} deposits per photon hit",
        r.photons_emitted as f64 / t.photons.as_secs_f64() / 1e6,
        r.checks_per_lookup,
        r.deposits_per_lookup
    );
    println!(
        "  peak memory {:.1} MiB",
        caustica::cli::peak_memory_bytes().unwrap_or(0) as f64 / (1024.0 * 1024.0)
    );
}

/// User + system CPU time of this process (Linux /proc), in seconds.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = s
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // Fields after the command name: utime is the 12th, stime the 13th (0-based 11, 12).
    (ticks(11) + ticks(12)) / 100.0
}

/// A scene of the light-selection comparison: (name, file, a resolution override).
fn selection_scenes() -> Vec<(&'static str, PathBuf, Option<[usize; 2]>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = vec![
        ("cornell-box", root.join("scenes/cornell-box.pbrt"), None),
        ("spot-point", root.join("scenes/spot-point.pbrt"), None),
        ("mixed-lights", root.join("scenes/mixed-lights.pbrt"), None),
        ("many-lights", root.join("scenes/many-lights.pbrt"), None),
    ];
    let caustic = root.join("../shared/corpus/caustic-glass/f16-9b.pbrt");
    if caustic.exists() {
        v.push(("caustic-glass", caustic, Some([350, 500])));
    }
    v
}

/// The SPPM settings of a scene file, with the benchmark's photon count.
fn sppm_settings(scene: &caustica::scene::Scene, iterations: u32) -> SppmSettings {
    let mut s = match &scene.integrator {
        IntegratorSettings::Sppm(p) => p.clone(),
        IntegratorSettings::Path(p) => SppmSettings {
            max_depth: p.max_depth,
            ..Default::default()
        },
    };
    s.iterations = iterations;
    s.photons_per_iteration = 200_000;
    s
}

fn load_scene(file: &Path, res: Option<[usize; 2]>) -> caustica::scene::Scene {
    match res {
        Some(r) => caustica::scene::load_file_at_resolution(file, r).unwrap(),
        None => caustica::scene::load_file(file).unwrap(),
    }
}

fn image_of(r: &sppm::RenderReport) -> caustica::diff::Image {
    caustica::diff::Image {
        width: r.width,
        height: r.height,
        pixels: r.image.iter().map(|c| c.to_array()).collect(),
    }
}

/// The reference image of a scene (512 iterations of the default selection), cached.
fn reference(name: &str, file: &Path, res: Option<[usize; 2]>) -> caustica::diff::Image {
    use std::hash::{Hash, Hasher};
    let text = std::fs::read_to_string(file).unwrap();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (text, res).hash(&mut h);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-reference");
    let path = dir.join(format!("{name}-{:016x}.pfm", h.finish()));
    if let Ok(img) = caustica::imageio::read_image(&path) {
        return caustica::diff::Image {
            width: img.image.width,
            height: img.image.height,
            pixels: img.image.pixels,
        };
    }
    println!(
        "  (rendering the 512-iteration reference of {name} once; it is kept in {})",
        dir.display()
    );
    let scene = load_scene(file, res);
    let settings = sppm_settings(&scene, 512);
    let r = sppm::render(&scene, &settings, &RenderOptions::default(), None, None).unwrap();
    let img = image_of(&r);
    std::fs::create_dir_all(&dir).unwrap();
    let rgb = caustica::imageio::RgbImage {
        width: img.width,
        height: img.height,
        pixels: img.pixels.clone(),
    };
    caustica::imageio::write_image(&path, &rgb).unwrap();
    img
}

/// relMSE and time per iteration of the three light selections on one scene.
fn run_selection(name: &str) {
    let (_, file, res) = selection_scenes()
        .into_iter()
        .find(|(n, _, _)| *n == name)
        .unwrap();
    let reference = reference(name, &file, res);
    let scene = load_scene(&file, res);
    println!(
        "{name}: {} lights, {}x{}, 8 iterations of 200,000 photons",
        scene.lights.len(),
        reference.width,
        reference.height
    );
    use caustica::integrators::path::LightStrategy;
    for (label, strategy, adaptive) in [
        (
            "power (direct) + power (photons)",
            LightStrategy::Power,
            false,
        ),
        (
            "uniform + power (pbrt-v3's SPPM)",
            LightStrategy::Uniform,
            false,
        ),
        ("light BVH + adaptive photons", LightStrategy::Bvh, true),
    ] {
        let mut settings = sppm_settings(&scene, 8);
        settings.light_strategy = strategy;
        settings.adaptive_lights = adaptive;
        let r = sppm::render(&scene, &settings, &RenderOptions::default(), None, None).unwrap();
        let st = caustica::diff::diff_stats(&image_of(&r), &reference).unwrap();
        let rel = (st.rel_mse[0] + st.rel_mse[1] + st.rel_mse[2]) / 3.0;
        let per_iter = r.total.as_secs_f64() / r.iterations as f64;
        println!(
            "  {label:<34} relMSE {rel:.4}   {per_iter:.3} s per iteration   relMSE x time {:.4}",
            rel * r.total.as_secs_f64()
        );
    }
}

fn main() {
    if let Ok(name) = std::env::var("CAUSTICA_BENCH_CHILD") {
        match name.strip_prefix("select:") {
            Some(n) => run_selection(n),
            None => run(&name),
        }
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let mut scenes = vec!["cornell"];
    if killeroo().exists() {
        scenes.push("killeroo");
    } else {
        println!("(../shared/corpus not found: killeroo-simple skipped)");
    }
    for s in scenes {
        let status = std::process::Command::new(&exe)
            .env("CAUSTICA_BENCH_CHILD", s)
            .status()
            .expect("run child");
        assert!(status.success());
    }
    if std::env::var("CAUSTICA_BENCH_SELECTION").as_deref() == Ok("0") {
        return;
    }
    println!(
        "\nlight selection (relative MSE against a 512-iteration reference; lower is better):"
    );
    for (name, _, _) in selection_scenes() {
        let status = std::process::Command::new(&exe)
            .env("CAUSTICA_BENCH_CHILD", format!("select:{name}"))
            .status()
            .expect("run child");
        assert!(status.success());
    }
}
