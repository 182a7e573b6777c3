//! SPPM benchmark: the scenes of the performance table, each rendered by the `caustica`
//! binary in a child process (so that its CPU time and peak memory are its own): the demo
//! Cornell box (400×400, maxdepth 8, radius 0.05), killeroo-simple as SPPM (700×700), the
//! caustic-glass scene (`f16-9b`, 350×500, radius 0.075) and the coffee maker (400×500,
//! maxdepth 8, radius 0.005), 8 iterations of 200,000 photons (killeroo: 16), the media
//! scene volume-caustic (400×400, fog, spot light and glass sphere, 16 iterations, radius
//! 0.05), and the same scenes with the path tracer (volpath for the media scene) at 16
//! samples per pixel. It prints each pass's time, photons per second, CPU seconds and peak
//! memory. The corpus scenes need `../shared/corpus` (skipped
//! without it). Each case renders a rewritten copy of the scene file (Film resolution,
//! Integrator and Sampler replaced) in a temporary directory that links the scene's own
//! directory entries, so that includes and meshes resolve as before.
//!
//! With `CAUSTICA_BENCH_PBRT=/path/to/pbrt` (a pbrt-v3 build) each case is rendered by pbrt-v3
//! too, alternating with Caustica, from the same file, and the ratios of CPU time and peak
//! memory are printed: the figures of the README's performance table.
//! `CAUSTICA_BENCH_REPEAT=N` renders each case N times and reports the medians.
//!
//! Then light selection: for the scenes of `scenes/` with several lights (and the corpus's
//! caustic-glass at 350×500 when present), the relative MSE of 8 iterations of 200,000
//! photons against a 512-iteration reference (rendered once and kept in
//! `target/bench-reference/`, keyed by the scene's text), and the time per iteration, for
//! three ways of choosing lights: by power for direct light and photons (Caustica before the
//! light BVH), uniformly for direct light and by power for photons (pbrt-v3's SPPM), and the
//! light BVH with adaptive photon selection (the default). `CAUSTICA_BENCH_SELECTION=0` skips
//! it; `CAUSTICA_BENCH_TABLE=0` skips the table.
//!
//! `CAUSTICA_BENCH_INSTRUCTIONS=1` instead counts instructions (valgrind's callgrind, one
//! thread) of short frames of the scenes without media: SPPM with 2 iterations and the path
//! tracer with 2 samples per pixel. Unlike times on a shared machine, the counts repeat to
//! the last digits, so they show the effect of a change of a percent or less, an inlining
//! decision the compiler changed among them. With `CAUSTICA_BENCH_BASELINE=/path/to/caustica`
//! (another build) the same frames are counted for it too and the ratios printed.

use caustica::integrators::sppm::{self, RenderOptions};
use caustica::integrators::{IntegratorSettings, SppmSettings};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// One case of the performance table.
#[derive(Clone)]
struct Case {
    name: &'static str,
    /// the scene file, relative to the crate
    file: &'static str,
    res: [usize; 2],
    /// SPPM: (iterations, radius); the path tracer uses 16 samples per pixel
    iterations: u32,
    radius: Option<f32>,
    max_depth: Option<u32>,
    /// a scene with participating media: the path tracer is `volpath`
    media: bool,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "cornell box",
            file: "scenes/cornell-box.pbrt",
            res: [400, 400],
            iterations: 8,
            radius: Some(0.05),
            max_depth: Some(8),
            media: false,
        },
        Case {
            name: "killeroo-simple",
            file: "../shared/corpus/killeroo-simple/killeroo-simple.pbrt",
            res: [700, 700],
            iterations: 16,
            radius: None,
            max_depth: None,
            media: false,
        },
        Case {
            name: "caustic-glass",
            file: "../shared/corpus/caustic-glass/f16-9b.pbrt",
            res: [350, 500],
            iterations: 8,
            radius: Some(0.075),
            max_depth: None,
            media: false,
        },
        Case {
            name: "coffee",
            file: "../shared/corpus/coffee/scene.pbrt",
            res: [400, 500],
            iterations: 8,
            radius: Some(0.005),
            max_depth: Some(8),
            media: false,
        },
        Case {
            name: "volume-caustic",
            file: "../shared/corpus/volume-caustic/caustic.pbrt",
            res: [400, 400],
            iterations: 16,
            radius: Some(0.05),
            max_depth: Some(5),
            media: true,
        },
    ]
}

/// Splits scene text into (start, end) byte ranges of its tokens (strings, brackets, words),
/// skipping comments: enough to find and replace whole directives.
fn tokens(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            c if c.is_ascii_whitespace() => i += 1,
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                let s = i;
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += 1;
                }
                i += 1;
                out.push((s, i.min(b.len())));
            }
            b'[' | b']' => {
                out.push((i, i + 1));
                i += 1;
            }
            _ => {
                let s = i;
                while i < b.len() && !b[i].is_ascii_whitespace() && !b"[]\"#".contains(&b[i]) {
                    i += 1;
                }
                out.push((s, i));
            }
        }
    }
    out
}

/// A directive keyword: a bare word starting with a capital letter.
fn is_keyword(t: &str) -> bool {
    t.chars().next().is_some_and(|c| c.is_ascii_uppercase())
}

/// The scene text with the directives named in `drop` removed, the Film's resolution
/// replaced, and `extra` inserted before `WorldBegin`.
fn rewrite(text: &str, drop: &[&str], res: [usize; 2], extra: &str) -> String {
    let toks = tokens(text);
    let mut out = String::new();
    let mut last = 0;
    let mut k = 0;
    while k < toks.len() {
        let (s, e) = toks[k];
        let t = &text[s..e];
        let dropped = drop.contains(&t);
        let resolution = t == "\"integer xresolution\"" || t == "\"integer yresolution\"";
        if t == "WorldBegin" {
            out.push_str(&text[last..s]);
            out.push_str(extra);
            out.push('\n');
            last = s;
            k += 1;
        } else if dropped || resolution {
            out.push_str(&text[last..s]);
            // A directive runs to the next keyword; a parameter to its value's end.
            let mut j = k + 1;
            if dropped {
                while j < toks.len() && !is_keyword(&text[toks[j].0..toks[j].1]) {
                    j += 1;
                }
            } else if j < toks.len() && &text[toks[j].0..toks[j].1] == "[" {
                while j < toks.len() && &text[toks[j].0..toks[j].1] != "]" {
                    j += 1;
                }
                j += 1;
            } else {
                j += 1;
            }
            if t == "Film" {
                // Keep the Film's type string, then the new resolution.
                let ty_end = toks.get(k + 1).map_or(e, |t| t.1);
                out.push_str(&text[s..ty_end]);
                out.push_str(&format!(
                    " \"integer xresolution\" [{}] \"integer yresolution\" [{}]",
                    res[0], res[1]
                ));
                last = ty_end;
                k += 2;
                continue;
            }
            last = toks.get(j - 1).map_or(text.len(), |t| t.1);
            k = j;
        } else {
            k += 1;
        }
    }
    out.push_str(&text[last..]);
    out
}

/// Writes the case's scene for `integrator` into a fresh directory that links every entry
/// of the scene's own directory; returns the new scene file.
fn variant(case: &Case, path_tracer: bool, spp: u32, dir: &Path) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join(case.file);
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    for e in std::fs::read_dir(src.parent().unwrap()).unwrap().flatten() {
        std::os::unix::fs::symlink(e.path(), dir.join(e.file_name())).unwrap();
    }
    let text = std::fs::read_to_string(&src).unwrap();
    let depth = case
        .max_depth
        .map(|d| format!(" \"integer maxdepth\" [{d}]"))
        .unwrap_or_default();
    let extra = if path_tracer {
        format!("Integrator \"path\"{depth}\nSampler \"halton\" \"integer pixelsamples\" [{spp}]")
    } else {
        let radius = case
            .radius
            .map(|r| format!(" \"float radius\" [{r}]"))
            .unwrap_or_default();
        format!(
            "Integrator \"sppm\" \"integer numiterations\" [{}] \"integer photonsperiteration\" [200000]{radius}{depth}",
            case.iterations
        )
    };
    // Film's own resolution is replaced; "Film" itself stays (it is not in `drop`, but its
    // parameters are rewritten by the resolution rule).
    let out = rewrite(&text, &["Integrator", "Sampler", "Film"], case.res, &extra);
    let file = dir.join("bench-scene.pbrt");
    std::fs::write(&file, out).unwrap();
    file
}

/// CPU seconds (user + system) of this process's waited-for children (Linux /proc).
fn children_cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // After the command name: cutime is the 14th field, cstime the 15th (0-based 13, 14).
    (ticks(13) + ticks(14)) / 100.0
}

/// Runs a command; returns (CPU seconds, peak resident memory in bytes as last seen in
/// /proc/PID/status's VmHWM, polled every 10 ms).
fn measure(cmd: &mut Command) -> (f64, u64) {
    let cpu0 = children_cpu_seconds();
    let mut child = cmd.spawn().expect("start renderer");
    let status = format!("/proc/{}/status", child.id());
    let mut peak = 0u64;
    loop {
        if let Ok(s) = std::fs::read_to_string(&status) {
            if let Some(kb) = s
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            {
                peak = peak.max(kb * 1024);
            }
        }
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "renderer failed: {cmd:?}");
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    (children_cpu_seconds() - cpu0, peak)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Renders one case with Caustica (and pbrt-v3 when given), prints its figures and returns
/// the (CPU, memory) ratios against pbrt-v3.
fn run_case(
    case: &Case,
    path_tracer: bool,
    pbrt: Option<&str>,
    repeat: usize,
) -> Option<(f64, f64)> {
    let tmp = std::env::temp_dir().join(format!("caustica-bench-{}", std::process::id()));
    let file = variant(case, path_tracer, 16, &tmp);
    let stats_file = tmp.join("stats.json");
    let (mut cpu, mut mem, mut pcpu, mut pmem) = (vec![], vec![], vec![], vec![]);
    let mut stats = serde_json::Value::Null;
    for _ in 0..repeat {
        if let Some(pbrt) = pbrt {
            let (c, m) = measure(
                Command::new(pbrt)
                    .arg("--quiet")
                    .arg("--outfile")
                    .arg(tmp.join("pbrt.exr"))
                    .arg(&file)
                    .stdout(std::process::Stdio::null()),
            );
            pcpu.push(c);
            pmem.push(m as f64);
        }
        let (c, m) = measure(
            Command::new(env!("CARGO_BIN_EXE_caustica"))
                .arg(&file)
                .arg("--quiet")
                .arg("--outfile")
                .arg(tmp.join("caustica.exr"))
                .arg("--stats")
                .arg(&stats_file),
        );
        cpu.push(c);
        mem.push(m as f64);
        stats = serde_json::from_str(&std::fs::read_to_string(&stats_file).unwrap()).unwrap();
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let t = |k: &str| stats["times"][k].as_f64().unwrap_or(0.0);
    let what = if path_tracer {
        format!(
            "{}, 16 spp",
            if case.media { "volpath" } else { "path tracer" }
        )
    } else {
        format!("sppm, {} × 200k photons", case.iterations)
    };
    println!(
        "{} ({}×{}, {what}): {:.2} s wall, {:.2} CPU s, peak {:.0} MiB",
        case.name,
        case.res[0],
        case.res[1],
        t("total"),
        median(cpu.clone()),
        median(mem.clone()) / 1048576.0
    );
    if !path_tracer {
        let photons = stats["photons_traced"].as_f64().unwrap_or(0.0);
        println!(
            "    camera {:.2} s, grid {:.3} s, photons {:.2} s ({:.2} M photons/s), update {:.3} s, write {:.2} s",
            t("camera_pass"),
            t("grid"),
            t("photon_pass"),
            photons / t("photon_pass").max(1e-9) / 1e6,
            t("update"),
            t("write")
        );
    }
    pbrt?;
    let (rc, rm) = (
        median(cpu) / median(pcpu.clone()),
        median(mem) / median(pmem.clone()),
    );
    println!(
        "    pbrt-v3: {:.2} CPU s, peak {:.0} MiB  ->  Caustica / pbrt-v3: CPU {rc:.2}, memory {rm:.2}",
        median(pcpu),
        median(pmem) / 1048576.0
    );
    Some((rc, rm))
}

/// The performance table: every case, SPPM and path tracer.
fn table() {
    let pbrt = std::env::var("CAUSTICA_BENCH_PBRT").ok();
    let repeat: usize = std::env::var("CAUSTICA_BENCH_REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
        .max(1);
    println!(
        "performance ({} threads{}):",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        if pbrt.is_some() {
            ", against pbrt-v3"
        } else {
            ""
        }
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut rows = Vec::new();
    for case in cases() {
        if !root.join(case.file).exists() {
            println!("({} not found: {} skipped)", case.file, case.name);
            continue;
        }
        for path_tracer in [false, true] {
            if let Some(r) = run_case(&case, path_tracer, pbrt.as_deref(), repeat) {
                rows.push((case.name, path_tracer, r));
            }
        }
    }
    if !rows.is_empty() {
        println!("\n| scene | integrator | CPU time / pbrt-v3 | peak memory / pbrt-v3 |");
        println!("|---|---|---|---|");
        for (name, pt, (c, m)) in rows {
            let i = match (pt, name == "volume-caustic") {
                (false, _) => "sppm",
                (true, false) => "path, 16 spp",
                (true, true) => "volpath, 16 spp",
            };
            println!("| {name} | {i} | {c:.2} | {m:.2} |");
        }
    }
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

/// Instructions that callgrind counts for `exe` rendering `file` on one thread.
fn instructions(exe: &Path, file: &Path, out: &Path) -> Option<u64> {
    let run = Command::new("valgrind")
        .args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
        .arg(exe)
        .arg(file)
        .args(["--quiet", "--nthreads", "1", "--outfile"])
        .arg(out)
        .output()
        .ok()?;
    let log = String::from_utf8_lossy(&run.stderr);
    let refs = log.lines().find_map(|l| l.split("refs:").nth(1))?;
    refs.trim().replace(',', "").parse().ok()
}

/// The instruction counts of short frames (see the module documentation).
fn instruction_table() {
    if Command::new("valgrind").arg("--version").output().is_err() {
        println!("valgrind not found: no instruction counts");
        return;
    }
    let exe = Path::new(env!("CARGO_BIN_EXE_caustica"));
    let baseline = std::env::var("CAUSTICA_BENCH_BASELINE")
        .ok()
        .map(PathBuf::from);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = std::env::temp_dir().join(format!("caustica-instr-{}", std::process::id()));
    println!("instructions (callgrind, 1 thread; SPPM 2 iterations, path tracer 2 spp):");
    for case in cases().into_iter().filter(|c| !c.media) {
        if !root.join(case.file).exists() {
            println!("({} not found: {} skipped)", case.file, case.name);
            continue;
        }
        let short = Case {
            iterations: 2,
            ..case.clone()
        };
        for path_tracer in [false, true] {
            let file = variant(&short, path_tracer, 2, &tmp);
            let count = |exe: &Path| instructions(exe, &file, &tmp.join("out.exr"));
            let what = if path_tracer { "path" } else { "sppm" };
            let Some(n) = count(exe) else {
                println!("  {} {what}: callgrind failed", case.name);
                continue;
            };
            match baseline.as_deref().map(count) {
                Some(Some(b)) => println!(
                    "  {} {what}: {:.3} G, baseline {:.3} G, ratio {:.4}",
                    case.name,
                    n as f64 * 1e-9,
                    b as f64 * 1e-9,
                    n as f64 / b as f64
                ),
                _ => println!("  {} {what}: {:.3} G", case.name, n as f64 * 1e-9),
            }
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

fn main() {
    if let Ok(name) = std::env::var("CAUSTICA_BENCH_CHILD") {
        if let Some(n) = name.strip_prefix("select:") {
            run_selection(n);
        }
        return;
    }
    if std::env::var("CAUSTICA_BENCH_INSTRUCTIONS").as_deref() == Ok("1") {
        instruction_table();
        return;
    }
    if std::env::var("CAUSTICA_BENCH_TABLE").as_deref() != Ok("0") {
        table();
    }
    if std::env::var("CAUSTICA_BENCH_SELECTION").as_deref() == Ok("0") {
        return;
    }
    let exe = std::env::current_exe().unwrap();
    println!(
        "\nlight selection (relative MSE against a 512-iteration reference; lower is better):"
    );
    for (name, _, _) in selection_scenes() {
        let status = Command::new(&exe)
            .env("CAUSTICA_BENCH_CHILD", format!("select:{name}"))
            .status()
            .expect("run child");
        assert!(status.success());
    }
}
