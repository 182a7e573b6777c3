//! The command line: `caustica [SCENE...] [options]`.

use crate::integrators::sppm::{self, RenderOptions, RenderReport};
use crate::integrators::IntegratorSettings;
use crate::scene::{self, Scene};
use std::ffi::OsString;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// The built-in demo scene (a Cornell box with a mirror and a glass sphere).
pub const DEMO_SCENE: &str = include_str!("../scenes/cornell-box.pbrt");

/// Exit status: success.
pub const EXIT_OK: i32 = 0;
/// Exit status: the scene could not be loaded or rendered.
pub const EXIT_ERROR: i32 = 1;
/// Exit status: bad command line.
pub const EXIT_USAGE: i32 = 2;
/// Exit status: interrupted (SIGINT/SIGTERM) after writing the image.
pub const EXIT_INTERRUPTED: i32 = 130;

/// Usage text.
pub const HELP: &str = "\
caustica: a physically based renderer (stochastic progressive photon mapping) for pbrt-v3 scenes

USAGE:
    caustica [SCENE...] [OPTIONS]
    caustica diff A B [--out DIFF.png] [--scale S] [--blocks N]

    With no SCENE, renders the built-in demo scene (a Cornell box with a mirror sphere and a
    glass sphere) to caustica.exr and caustica.png. Several SCENE files are read in order as
    one scene, as pbrt does. Values given here override the scene's.

OPTIONS:
    --outfile F          write the image to F instead of the scene's Film filename; the format
                         follows the extension: .exr (32-bit float), .pfm, .png (sRGB, 8-bit)
                         [default: the Film's \"filename\", or pbrt.exr]
    --nthreads N         worker threads [default: one per core]
    --quick              divide the iteration count by 16 (at least 1), as pbrt's --quick
    --quiet              no progress bar, summary or warnings
    -v, --verbose        also print the parameters in use
    --cropwindow X0 X1 Y0 Y1
                         render only this part of the image (fractions in [0,1], X0 < X1,
                         Y0 < Y1) [default: the Film's cropwindow, or all of it]
    --integrator sppm|path
                         the integrator [default: the scene's; integrators Caustica does not
                         have (bdpt, mlt, ...) fall back to sppm]
    --iterations N       SPPM iterations [default: the scene's numiterations, or 64]
    --photons N          photons per iteration [default: the scene's photonsperiteration, or
                         one per pixel]
    --radius R|auto      initial gather radius in world units [default: the scene's radius,
                         or 1, as in pbrt-v3]. 'auto' measures, at the first iteration's
                         visible points, how wide one pixel is on the surface (the path length
                         from the camera times the angle a pixel subtends; for orthographic
                         cameras the pixel width) and starts with twice the median of that
    --write-every N      also write the image every N iterations [default: the scene's
                         imagewritefrequency, or only at the end]
    --time-limit SECONDS stop after the iteration during which this much time has passed and
                         write the image of the iterations done [default: no limit]
    --stats FILE.json    write the scene, settings, per-pass times, photons traced, visible
                         points, peak memory and final radius statistics as JSON
    --spp N              samples per pixel for the path tracer [default: the Sampler's
                         pixelsamples, or 16]
    --adaptive-lights on|off
                         photons choose their light by where its photons were useful in
                         earlier iterations (on), or by power alone [default: the scene's
                         \"bool adaptivelights\", or on]
    --deposit gather|atomic
                         how photons reach visible points: gather (default; no atomics,
                         identical images for any thread count) or atomic (the reference
                         design: a grid of visible points and atomic adds)
    -h, --help           this text
    -V, --version        the version

INTERRUPTING:
    The first Ctrl-C (SIGINT or SIGTERM) finishes the running iteration, writes the image and
    exits with status 130; a second one exits at once, leaving the last written image intact.

EXIT STATUS:
    0 done, 1 scene or render error, 2 usage error, 130 interrupted
";

/// Parsed command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Args {
    /// scene files (empty: the demo scene)
    pub scenes: Vec<PathBuf>,
    /// output override
    pub outfile: Option<PathBuf>,
    /// thread count
    pub nthreads: Option<usize>,
    /// --quick
    pub quick: bool,
    /// --quiet
    pub quiet: bool,
    /// -v
    pub verbose: bool,
    /// --cropwindow
    pub cropwindow: Option<[f32; 4]>,
    /// --iterations
    pub iterations: Option<u32>,
    /// --photons
    pub photons: Option<u64>,
    /// --radius (a value)
    pub radius: Option<f32>,
    /// --radius auto
    pub radius_auto: bool,
    /// --stats
    pub stats: Option<PathBuf>,
    /// --integrator
    pub integrator: Option<String>,
    /// --spp (path tracer)
    pub spp: Option<u32>,
    /// --write-every
    pub write_every: Option<u32>,
    /// --time-limit
    pub time_limit: Option<Duration>,
    /// --deposit
    pub deposit: sppm::DepositMode,
    /// --adaptive-lights on|off
    pub adaptive_lights: Option<bool>,
    /// --help
    pub help: bool,
    /// --version
    pub version: bool,
}

fn value<T: std::str::FromStr>(
    it: &mut impl Iterator<Item = OsString>,
    flag: &str,
    what: &str,
) -> Result<T, String> {
    let v = it
        .next()
        .ok_or_else(|| format!("{flag} needs {what}"))?
        .into_string()
        .map_err(|_| format!("{flag}: the value is not valid UTF-8"))?;
    v.parse::<T>()
        .map_err(|_| format!("{flag}: expected {what}, found '{v}'"))
}

/// Parse arguments (without the program name).
pub fn parse_args(args: impl IntoIterator<Item = OsString>) -> Result<Args, String> {
    let mut a = Args::default();
    let mut it = args.into_iter();
    while let Some(arg) = it.next() {
        let s = arg.to_string_lossy().to_string();
        match s.as_str() {
            "-h" | "--help" => a.help = true,
            "-V" | "--version" => a.version = true,
            "--quick" => a.quick = true,
            "--quiet" => a.quiet = true,
            "-v" | "--verbose" => a.verbose = true,
            "--outfile" => {
                a.outfile = Some(PathBuf::from(value::<String>(&mut it, &s, "a file name")?))
            }
            "--nthreads" => {
                let n: usize = value(&mut it, &s, "a positive integer")?;
                if n == 0 {
                    return Err("--nthreads: expected a positive integer, found '0'".into());
                }
                a.nthreads = Some(n);
            }
            "--iterations" => {
                let n: u32 = value(&mut it, &s, "a positive integer")?;
                if n == 0 {
                    return Err("--iterations: expected a positive integer, found '0'".into());
                }
                a.iterations = Some(n);
            }
            "--photons" => {
                let n: u64 = value(&mut it, &s, "a positive integer")?;
                if n == 0 {
                    return Err("--photons: expected a positive integer, found '0'".into());
                }
                a.photons = Some(n);
            }
            "--radius" => {
                let v: String = value(&mut it, &s, "a positive number or 'auto'")?;
                if v == "auto" {
                    a.radius_auto = true;
                } else {
                    let r: f32 = v.parse().map_err(|_| {
                        format!("--radius: expected a positive number or 'auto', found '{v}'")
                    })?;
                    if !(r > 0.0 && r.is_finite()) {
                        return Err(format!(
                            "--radius: expected a positive number or 'auto', found '{v}'"
                        ));
                    }
                    a.radius = Some(r);
                }
            }
            "--stats" => {
                a.stats = Some(PathBuf::from(value::<String>(&mut it, &s, "a file name")?))
            }
            "--integrator" => {
                let v: String = value(&mut it, &s, "sppm or path")?;
                if v != "sppm" && v != "path" {
                    return Err(format!("--integrator: expected sppm or path, found '{v}'"));
                }
                a.integrator = Some(v);
            }
            "--spp" => {
                let n: u32 = value(&mut it, &s, "a positive integer")?;
                if n == 0 {
                    return Err("--spp: expected a positive integer, found '0'".into());
                }
                a.spp = Some(n);
            }
            "--write-every" => {
                let n: u32 = value(&mut it, &s, "a positive integer")?;
                if n == 0 {
                    return Err("--write-every: expected a positive integer, found '0'".into());
                }
                a.write_every = Some(n);
            }
            "--time-limit" => {
                let t: f64 = value(&mut it, &s, "a number of seconds")?;
                if !(t >= 0.0 && t.is_finite()) {
                    return Err(format!(
                        "--time-limit: expected a non-negative number of seconds, found '{t}'"
                    ));
                }
                a.time_limit = Some(Duration::from_secs_f64(t));
            }
            "--adaptive-lights" => {
                let v: String = value(&mut it, &s, "on or off")?;
                a.adaptive_lights = Some(match v.as_str() {
                    "on" => true,
                    "off" => false,
                    _ => {
                        return Err(format!(
                            "--adaptive-lights: expected on or off, found '{v}'"
                        ))
                    }
                });
            }
            "--deposit" => {
                let v: String = value(&mut it, &s, "gather or atomic")?;
                a.deposit = match v.as_str() {
                    "gather" => sppm::DepositMode::Gather,
                    "atomic" => sppm::DepositMode::Atomic,
                    _ => return Err(format!("--deposit: expected gather or atomic, found '{v}'")),
                };
            }
            "--cropwindow" => {
                let mut c = [0.0f32; 4];
                for v in &mut c {
                    *v = value(&mut it, &s, "four numbers in [0,1]")?;
                    if !(0.0..=1.0).contains(v) {
                        return Err(format!("--cropwindow: values must lie in [0,1], found {v}"));
                    }
                }
                if c[0] >= c[1] || c[2] >= c[3] {
                    return Err("--cropwindow: expected X0 < X1 and Y0 < Y1".into());
                }
                a.cropwindow = Some(c);
            }
            other if other.starts_with('-') && other.len() > 1 => {
                return Err(format!("unknown option '{other}' (see --help)"));
            }
            _ => a.scenes.push(PathBuf::from(arg)),
        }
    }
    Ok(a)
}

/// Load the scenes named on the command line (or the demo scene).
pub fn load(args: &Args) -> Result<Scene, scene::SceneError> {
    if args.scenes.is_empty() {
        return scene::load_str(DEMO_SCENE, "cornell-box.pbrt (built in)", Path::new("."));
    }
    if args.scenes.len() == 1 {
        return scene::load_file(&args.scenes[0]);
    }
    let dir = args.scenes[0]
        .parent()
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let mut b = scene::Builder::new(&dir);
    for s in &args.scenes {
        scene::parser::parse_file(s, &mut b)?;
    }
    b.finish()
}

fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
    } else {
        format!("{}:{:02}", s / 60, s % 60)
    }
}

/// Install SIGINT/SIGTERM handlers: the first sets the flag, a second exits with 130.
fn install_signal_handlers() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registered first, so it sees the flag before the second handler sets it.
        let _ =
            signal_hook::flag::register_conditional_shutdown(sig, EXIT_INTERRUPTED, flag.clone());
        let _ = signal_hook::flag::register(sig, flag.clone());
    }
    flag
}

/// Peak resident memory of this process in bytes (Linux), if known.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Run the program; returns the exit status.
pub fn run(argv: impl IntoIterator<Item = OsString>) -> i32 {
    let argv: Vec<OsString> = argv.into_iter().collect();
    if argv.first().map(|a| a == "diff").unwrap_or(false) {
        return run_diff(&argv[1..]);
    }
    let args = match parse_args(argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("caustica: {e}");
            eprintln!("(caustica --help lists the options)");
            return EXIT_USAGE;
        }
    };
    if args.help {
        print!("{HELP}");
        return EXIT_OK;
    }
    if args.version {
        println!("caustica {}", env!("CARGO_PKG_VERSION"));
        return EXIT_OK;
    }
    if let Some(n) = args.nthreads {
        // Only fails if a pool exists already (not the case in the binary).
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    let stop = install_signal_handlers();
    let mut scene = match load(&args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_ERROR;
        }
    };
    if !args.quiet {
        for w in &scene.warnings {
            eprintln!("{w}");
        }
    }
    if let Some(c) = args.cropwindow {
        scene.film.crop = c;
    }
    let outputs: Vec<PathBuf> = match &args.outfile {
        Some(f) => vec![f.clone()],
        None if args.scenes.is_empty() => {
            vec![PathBuf::from("caustica.exr"), PathBuf::from("caustica.png")]
        }
        None => vec![scene.film.filename.clone()],
    };
    for o in &outputs {
        if let Err(e) = crate::imageio::format_for_path(o) {
            eprintln!("error: {}", e.message);
            return EXIT_ERROR;
        }
    }
    let opts = RenderOptions {
        deposit: args.deposit,
        outputs: outputs.clone(),
        quiet: args.quiet,
        time_limit: args.time_limit,
        auto_radius: args.radius_auto,
        on_image: None,
    };
    let use_path = match args.integrator.as_deref() {
        Some("path") => true,
        Some(_) => false,
        None => matches!(scene.integrator, IntegratorSettings::Path(_)),
    };
    if !use_path && !args.quiet && scene.materials.iter().any(|m| m.has_bssrdf()) {
        eprintln!(
            "warning: SPPM renders the surface of subsurface materials only (a dielectric boundary, as pbrt-v3's SPPM does); light scattering inside them needs --integrator path"
        );
    }
    let result = if use_path {
        run_path(&scene, &args, &opts, &stop)
    } else {
        run_sppm(&scene, &args, &opts, &stop)
    };
    match result {
        Ok((report, settings_json)) => {
            if !args.quiet {
                print_summary(&report, &outputs, use_path);
            }
            if let Some(path) = &args.stats {
                let json = stats_json(&args, &report, &settings_json, use_path);
                if let Err(e) = crate::imageio::write_bytes_atomic(path, json.as_bytes()) {
                    eprintln!("error: cannot write the statistics file: {e}");
                    return EXIT_ERROR;
                }
            }
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                if !args.quiet {
                    eprintln!(
                        "  interrupted: the image holds the {} iterations done",
                        report.iterations
                    );
                }
                return EXIT_INTERRUPTED;
            }
            EXIT_OK
        }
        Err(e) => {
            eprintln!("\n{e}");
            EXIT_ERROR
        }
    }
}

fn progress_printer(quiet: bool) -> impl Fn(u32, u32, u64, Duration) + Sync {
    move |done: u32, total: u32, photons: u64, elapsed: Duration| {
        if quiet {
            return;
        }
        let frac = done as f64 / total.max(1) as f64;
        let width = 30;
        let filled = ((frac * width as f64).round() as usize).min(width);
        let rate = photons as f64 / elapsed.as_secs_f64().max(1e-9);
        let eta = if done > 0 {
            Duration::from_secs_f64(
                elapsed.as_secs_f64() / done as f64 * total.saturating_sub(done) as f64,
            )
        } else {
            Duration::ZERO
        };
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r  iteration {done}/{total} [{}{}] {:.2} Mphotons/s  elapsed {}  ETA {}   ",
            "#".repeat(filled),
            ".".repeat(width - filled),
            rate / 1e6,
            fmt_duration(elapsed),
            fmt_duration(eta)
        );
        let _ = err.flush();
    }
}

type RunResult = Result<(RenderReport, String), sppm::RenderError>;

fn run_sppm(scene: &Scene, args: &Args, opts: &RenderOptions, stop: &AtomicBool) -> RunResult {
    let mut settings = match &scene.integrator {
        IntegratorSettings::Sppm(s) => s.clone(),
        IntegratorSettings::Path(p) => crate::integrators::SppmSettings {
            max_depth: p.max_depth,
            ..Default::default()
        },
    };
    if let Some(n) = args.iterations {
        settings.iterations = n;
    }
    if args.quick {
        settings.iterations = (settings.iterations / 16).max(1);
    }
    if let Some(n) = args.photons {
        settings.photons_per_iteration = n.min(i64::MAX as u64) as i64;
    }
    if let Some(r) = args.radius {
        settings.radius = r;
    }
    if let Some(n) = args.write_every {
        settings.write_frequency = n;
    }
    if let Some(a) = args.adaptive_lights {
        settings.adaptive_lights = a;
    }
    if args.verbose && !args.quiet {
        eprintln!("  sppm: {settings:?}");
    }
    let progress = progress_printer(args.quiet);
    let report = sppm::render(scene, &settings, opts, Some(stop), Some(&progress))?;
    if !args.quiet {
        eprintln!();
    }
    let json = format!(
        "{{\"integrator\": \"sppm\", \"iterations\": {}, \"max_depth\": {}, \"photons_per_iteration\": {}, \"initial_radius\": {}, \"image_write_frequency\": {}, \"adaptive_lights\": {}}}",
        settings.iterations,
        settings.max_depth,
        report.photons_per_iteration,
        json_num(report.initial_radius as f64),
        settings.write_frequency,
        settings.adaptive_lights
    );
    Ok((report, json))
}

fn run_path(scene: &Scene, args: &Args, opts: &RenderOptions, stop: &AtomicBool) -> RunResult {
    let settings = match &scene.integrator {
        IntegratorSettings::Path(p) => p.clone(),
        IntegratorSettings::Sppm(s) => crate::integrators::path::PathSettings {
            max_depth: s.max_depth,
            ..Default::default()
        },
    };
    let spp = args.spp.unwrap_or(scene.sampler.pixel_samples);
    let sampler = crate::integrators::make_sampler(scene, spp);
    let filter = crate::filters::FilterSampler::new(scene.filter.clone());
    if args.verbose && !args.quiet {
        eprintln!(
            "  path: {settings:?}, {} samples per pixel",
            sampler.samples_per_pixel()
        );
    }
    let report =
        crate::integrators::path::render(scene, &settings, &sampler, &filter, opts, Some(stop))?;
    let json = format!(
        "{{\"integrator\": \"path\", \"samples_per_pixel\": {}, \"max_depth\": {}, \"rr_threshold\": {}}}",
        sampler.samples_per_pixel(),
        settings.max_depth,
        json_num(settings.rr_threshold as f64)
    );
    Ok((report, json))
}

fn json_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".into()
    }
}

fn json_str(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            c if (c as u32) < 0x20 => o.push_str(&format!("\\u{:04x}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// The `--stats` JSON document.
pub fn stats_json(args: &Args, r: &RenderReport, settings_json: &str, path: bool) -> String {
    let scenes: Vec<String> = if args.scenes.is_empty() {
        vec![json_str("(built-in demo scene)")]
    } else {
        args.scenes
            .iter()
            .map(|p| json_str(&p.display().to_string()))
            .collect()
    };
    let t = &r.times;
    let secs = |d: Duration| json_num(d.as_secs_f64());
    format!(
        "{{\n  \"scene\": [{}],\n  \"settings\": {},\n  \"iterations_completed\": {},\n  \"stopped_early\": {},\n  \"times\": {{\"total\": {}, \"camera_pass\": {}, \"grid\": {}, \"photon_pass\": {}, \"update\": {}, \"write\": {}}},\n  \"photons_traced\": {},\n  \"visible_points\": {},\n  \"grid_cells_per_visible_point\": {},\n  \"checks_per_photon_hit\": {},\n  \"peak_memory_bytes\": {},\n  \"radius\": {{\"min\": {}, \"median\": {}, \"max\": {}}},\n  \"lights\": [{}],\n  \"image\": {{\"width\": {}, \"height\": {}}}\n}}\n",
        scenes.join(", "),
        settings_json,
        r.iterations,
        r.stopped_early,
        secs(r.total),
        secs(t.camera),
        secs(t.grid),
        secs(t.photons),
        secs(t.update),
        secs(t.write),
        if path { 0 } else { r.photons_emitted },
        r.visible_points,
        json_num(r.cells_per_visible_point),
        json_num(r.checks_per_lookup),
        peak_memory_bytes().map(|v| v.to_string()).unwrap_or_else(|| "null".into()),
        json_num(r.radius.min as f64),
        json_num(r.radius.median as f64),
        json_num(r.radius.max as f64),
        r.lights
            .iter()
            .map(|l| format!(
                "{{\"photons_shot\": {}, \"photons_reaching_visible_points\": {}, \"selection_probability\": {}}}",
                l.shot,
                l.reached,
                json_num(l.probability)
            ))
            .collect::<Vec<_>>()
            .join(", "),
        r.width,
        r.height
    )
}

fn run_diff(argv: &[OsString]) -> i32 {
    let mut files = Vec::new();
    let mut out = None;
    let mut scale = None;
    let mut blocks = None;
    let mut it = argv.iter().cloned();
    while let Some(a) = it.next() {
        let s = a.to_string_lossy().to_string();
        match s.as_str() {
            "--out" => match it.next() {
                Some(v) => out = Some(PathBuf::from(v)),
                None => {
                    eprintln!("caustica diff: --out needs a file name");
                    return EXIT_USAGE;
                }
            },
            "--scale" => match it
                .next()
                .and_then(|v| v.to_string_lossy().parse::<f32>().ok())
            {
                Some(v) if v > 0.0 => scale = Some(v),
                _ => {
                    eprintln!("caustica diff: --scale needs a positive number");
                    return EXIT_USAGE;
                }
            },
            "--blocks" => match it
                .next()
                .and_then(|v| v.to_string_lossy().parse::<usize>().ok())
            {
                Some(v) if (1..=64).contains(&v) => blocks = Some(v),
                _ => {
                    eprintln!("caustica diff: --blocks needs a whole number from 1 to 64");
                    return EXIT_USAGE;
                }
            },
            "-h" | "--help" => {
                println!("caustica diff A B [--out DIFF.png] [--scale S] [--blocks N]\n\nPrints per-channel means, RMSE and relative MSE of two images (EXR, PFM or PNG) and can\nwrite a false-colour difference image (red: A brighter, blue: B brighter; S maps to full\nintensity, default the 99th percentile of the difference). --blocks N also prints the\nratio of A's to B's mean luminance over an N x N grid of blocks.");
                return EXIT_OK;
            }
            other if other.starts_with('-') => {
                eprintln!("caustica diff: unknown option '{other}'");
                return EXIT_USAGE;
            }
            _ => files.push(PathBuf::from(a)),
        }
    }
    if files.len() != 2 {
        eprintln!(
            "caustica diff: expected two image files, found {}",
            files.len()
        );
        return EXIT_USAGE;
    }
    let read = |p: &Path| -> Result<crate::diff::Image, String> {
        let img = crate::imageio::read_image(p).map_err(|e| e.message)?;
        let pixels = if img.eight_bit {
            img.image
                .pixels
                .iter()
                .map(|c| c.map(crate::imageio::srgb_to_linear))
                .collect()
        } else {
            img.image.pixels
        };
        Ok(crate::diff::Image {
            width: img.image.width,
            height: img.image.height,
            pixels,
        })
    };
    let (a, b) = match (read(&files[0]), read(&files[1])) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: {e}");
            return EXIT_ERROR;
        }
    };
    let stats = match crate::diff::diff_stats(&a, &b) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_ERROR;
        }
    };
    print!(
        "{}",
        crate::diff::format_report(
            &stats,
            &files[0].display().to_string(),
            &files[1].display().to_string()
        )
    );
    if let Some(n) = blocks {
        match crate::diff::block_means(&a, &b, n) {
            Ok(bl) => print!("{}", crate::diff::format_blocks(&bl, n)),
            Err(e) => {
                eprintln!("error: {e}");
                return EXIT_ERROR;
            }
        }
    }
    if let Some(out) = out {
        let img = match crate::diff::false_colour(&a, &b, scale) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("error: {e}");
                return EXIT_ERROR;
            }
        };
        let rgb = crate::imageio::RgbImage {
            width: img.width,
            height: img.height,
            pixels: img.pixels,
        };
        if let Err(e) = crate::imageio::write_image(&out, &rgb) {
            eprintln!("error: {}", e.message);
            return EXIT_ERROR;
        }
    }
    EXIT_OK
}

/// One line per light (at most 16, then a count): photons shot, the share that reached a
/// visible point, and the final selection probability.
fn print_light_summary(lights: &[sppm::LightReport]) {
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

/// The end-of-render summary on stderr.
pub fn print_summary(r: &RenderReport, outputs: &[PathBuf], path: bool) {
    let t = &r.times;
    let secs = |d: Duration| d.as_secs_f64();
    if path {
        eprintln!(
            "  path tracing: {} samples per pixel, {}x{} pixels in {:.2} s",
            r.iterations,
            r.width,
            r.height,
            secs(r.total)
        );
    } else {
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
            "  {} photons traced ({:.2} M/s in the photon pass), {} visible points, {:.2} grid cells per visible point",
            r.photons_emitted,
            r.photons_emitted as f64 / secs(t.photons).max(1e-9) / 1e6,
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
    if let Some(m) = peak_memory_bytes() {
        eprintln!("  peak memory {:.1} MiB", m as f64 / (1024.0 * 1024.0));
    }
    for o in outputs {
        eprintln!("  wrote {}", o.display());
    }
}
