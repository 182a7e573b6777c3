//! The render driver: load the scene, apply the command line, render, report.

use super::args::{DepositChoice, IntegratorChoice, OnOff, RadiusArg, RenderArgs, ScheduleChoice};
use super::convergence::Convergence;
use super::display::Display;
use super::progress::Progress;
use super::stats::{Settings, Stats};
use super::{summary, DEMO_SCENE, EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK};
use crate::integrators::sppm::{self, ImageHook, RenderOptions, RenderReport};
use crate::integrators::IntegratorSettings;
use crate::scene::{self, Scene};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Load the scenes named on the command line (or the demo scene).
pub fn load(scenes: &[PathBuf]) -> Result<Scene, scene::SceneError> {
    if scenes.is_empty() {
        return scene::load_str(DEMO_SCENE, "cornell-box.pbrt (built in)", Path::new("."));
    }
    if scenes.len() == 1 {
        return scene::load_file(&scenes[0]);
    }
    let dir = scenes[0].parent().unwrap_or(Path::new(".")).to_path_buf();
    let mut b = scene::Builder::new(&dir);
    for s in scenes {
        scene::parser::parse_file(s, &mut b)?;
    }
    b.finish()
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

/// The files to write: --outfile, the Film's filename, or the demo scene's two files.
fn outputs(args: &RenderArgs, scene: &Scene) -> Vec<PathBuf> {
    match &args.outfile {
        Some(f) => vec![f.clone()],
        None if args.scenes.is_empty() => {
            vec![PathBuf::from("caustica.exr"), PathBuf::from("caustica.png")]
        }
        None => vec![scene.film.filename.clone()],
    }
}

/// What watches the images during the render (`--display-server`, `--reference`).
#[derive(Clone, Default)]
struct Watchers {
    display: Option<Arc<Display>>,
    convergence: Option<Arc<Convergence>>,
}

impl Watchers {
    /// Loads the reference (an error if it is missing or of the wrong size) and connects
    /// to the viewer (a warning if that fails).
    fn new(
        args: &RenderArgs,
        scene: &Scene,
        outputs: &[PathBuf],
        progress: &Arc<Progress>,
    ) -> Result<Watchers, String> {
        let b = scene.film.pixel_bounds();
        let (w, h) = (b.width(), b.height());
        let convergence = match &args.reference {
            Some(r) => Some(Arc::new(Convergence::load(r, w, h)?)),
            None => None,
        };
        let display = args.display_server.as_ref().and_then(|addr| {
            let name = outputs[0].display().to_string();
            Display::connect(addr, &name, w, h, progress.clone()).map(Arc::new)
        });
        Ok(Watchers {
            display,
            convergence,
        })
    }

    fn hook(&self) -> Option<ImageHook> {
        if self.display.is_none() && self.convergence.is_none() {
            return None;
        }
        let w = self.clone();
        Some(ImageHook(Arc::new(move |img| {
            if let Some(d) = &w.display {
                d.show(img);
            }
            if let Some(c) = &w.convergence {
                c.record(img);
            }
        })))
    }
}

/// Loads the scene and applies the crop window; prints the warnings; checks the outputs.
fn prepare(args: &RenderArgs) -> Result<(Scene, Vec<PathBuf>), String> {
    let mut scene = load(&args.scenes).map_err(|e| e.to_string())?;
    if !args.quiet {
        for w in &scene.warnings {
            eprintln!("{w}");
        }
    }
    if let Some(c) = args.crop() {
        scene.film.crop = c;
    }
    let outputs = outputs(args, &scene);
    let error = |e: String| format!("error: {e}");
    for o in &outputs {
        crate::imageio::format_for_path(o).map_err(|e| error(e.message))?;
        check_writable(o, "the image").map_err(error)?;
    }
    let others = [
        (&args.stats, "--stats"),
        (&args.convergence_plot, "--convergence-plot"),
        (&args.checkpoint, "--checkpoint"),
    ];
    for (path, what) in others {
        if let Some(p) = path {
            check_writable(p, what).map_err(error)?;
        }
    }
    Ok((scene, outputs))
}

/// Checks before rendering that `path` can be written (its directory exists and takes a
/// new file, and it is not a directory itself), so that a render never ends with only
/// some of its outputs written.
pub fn check_writable(path: &Path, what: &str) -> Result<(), String> {
    let fail = |why: String| Err(format!("{what}: cannot write {}: {why}", path.display()));
    if path.is_dir() {
        return fail("it is a directory".into());
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return fail(format!("the directory {} does not exist", dir.display()));
    }
    let probe = dir.join(format!(".caustica-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => fail(format!(
            "the directory {} takes no new file ({e})",
            dir.display()
        )),
    }
}

/// What a render needs beyond its arguments: the command line as given (recorded in
/// checkpoints) and the checkpoint to resume from.
#[derive(Clone, Default)]
pub struct Context {
    /// the arguments as given (without the program name)
    pub command_line: Vec<String>,
    /// `--resume`'s checkpoint, read and checked for format
    pub resume: Option<Arc<sppm::state::Checkpoint>>,
    /// also told of every SPPM iteration: (done, total, photons, elapsed)
    pub on_progress: Option<ProgressHook>,
}

/// A callback for the progress of SPPM iterations.
pub type ProgressHook = Arc<dyn Fn(u32, u32, u64, std::time::Duration) + Send + Sync>;

/// A render's result: the report, the settings in use and whether the path tracer ran.
pub type Rendered = (RenderReport, Settings, bool);

/// Renders `scene` as `args` say with the CLI's settings and writes nothing (`outfile`,
/// `stats` and the preview flags are ignored): the entry of the Python module, so that its
/// images are the CLI's, bit for bit.
pub fn render_in_memory(
    scene: &Scene,
    args: &RenderArgs,
    context: &Context,
    stop: &AtomicBool,
) -> Result<Rendered, sppm::RenderError> {
    let progress = Progress::new(true);
    render(
        scene,
        args,
        context,
        &[],
        &Watchers::default(),
        &progress,
        stop,
    )
}

/// Renders as the command line says; returns the exit status.
pub fn run(args: &RenderArgs, context: &Context) -> i32 {
    if let Some(n) = args.nthreads {
        // Fails if the threads cannot be started (or a pool exists already, which is not
        // the case in the binary): an error, not a panic.
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: cannot start {n} worker threads: {e}");
            return EXIT_ERROR;
        }
    }
    let stop = install_signal_handlers();
    let progress = Arc::new(Progress::new(args.quiet));
    let prepared = prepare(args).and_then(|(scene, outputs)| {
        let w =
            Watchers::new(args, &scene, &outputs, &progress).map_err(|e| format!("error: {e}"))?;
        Ok((scene, outputs, w))
    });
    let (scene, outputs, watchers) = match prepared {
        Ok(p) => p,
        Err(e) => {
            // Scene errors print like a compiler's (they carry their own "error:").
            eprintln!("{e}");
            return EXIT_ERROR;
        }
    };
    let result = render(&scene, args, context, &outputs, &watchers, &progress, &stop);
    progress.finish();
    if let Some(d) = &watchers.display {
        d.finish();
    }
    match result {
        Ok((report, settings, path)) => Finished {
            args,
            report: &report,
            settings,
            path,
            outputs: &outputs,
            convergence: watchers.convergence.as_deref(),
        }
        .report(stop.load(Ordering::Relaxed)),
        Err(e) => {
            eprintln!("\n{e}");
            EXIT_ERROR
        }
    }
}

type RunResult = Result<Rendered, sppm::RenderError>;

fn render(
    scene: &Scene,
    args: &RenderArgs,
    context: &Context,
    outputs: &[PathBuf],
    watchers: &Watchers,
    progress: &Progress,
    stop: &AtomicBool,
) -> RunResult {
    // `..Default::default()` keeps this building when RenderOptions gains a field.
    #[allow(clippy::needless_update)]
    let opts = RenderOptions {
        deposit: match args.deposit.unwrap_or_default() {
            DepositChoice::Gather => sppm::DepositMode::Gather,
            DepositChoice::Atomic => sppm::DepositMode::Atomic,
        },
        outputs: outputs.to_vec(),
        quiet: args.quiet,
        time_limit: args.time_limit,
        auto_radius: args.radius == Some(RadiusArg::Auto),
        on_image: watchers.hook(),
        shard: match args.shard {
            Some(s) => s
                .resolve(|k| std::env::var(k).ok())
                .map_err(sppm::RenderError::Scene)?,
            None => Default::default(),
        },
        checkpoint: args.checkpoint.as_ref().map(|p| sppm::CheckpointSpec {
            path: p.clone(),
            every: args.checkpoint_every.unwrap_or(0),
        }),
        resume: context.resume.clone(),
        identity: sppm::state::Identity {
            scene_hash: format!("{:016x}", scene.source_hash),
            scenes: args
                .scenes
                .iter()
                .map(|p| {
                    std::fs::canonicalize(p)
                        .unwrap_or(p.clone())
                        .display()
                        .to_string()
                })
                .collect(),
            settings: String::new(),
            command_line: context.command_line.clone(),
        },
        ..Default::default()
    };
    if use_path_tracer(scene, args)
        && (opts.checkpoint.is_some() || opts.resume.is_some() || args.shard.is_some())
    {
        return Err(sppm::RenderError::Scene(
            "checkpoints and shards are for SPPM renders, not the path tracer".into(),
        ));
    }
    let use_path = use_path_tracer(scene, args);
    if !use_path && scene.materials.iter().any(|m| m.has_bssrdf()) {
        progress.warn(
            "warning: SPPM renders the surface of subsurface materials only (a dielectric boundary, as pbrt-v3's SPPM does); light scattering inside them needs --integrator path",
        );
    }
    if use_path {
        run_path(scene, args, &opts, stop).map(|(r, s)| (r, s, true))
    } else {
        run_sppm(scene, args, context, &opts, stop, progress).map(|(r, s)| (r, s, false))
    }
}

fn use_path_tracer(scene: &Scene, args: &RenderArgs) -> bool {
    match args.integrator {
        Some(i) => i != IntegratorChoice::Sppm,
        None => matches!(scene.integrator, IntegratorSettings::Path(_)),
    }
}

fn sppm_settings(scene: &Scene, args: &RenderArgs) -> crate::integrators::SppmSettings {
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
    if let Some(RadiusArg::World(r)) = args.radius {
        settings.radius = r;
    }
    if let Some(r) = args.volume_radius {
        settings.volume_radius = r;
    }
    if let Some(n) = args.write_every {
        settings.write_frequency = n;
    }
    if let Some(a) = args.adaptive_lights {
        settings.adaptive_lights = a == OnOff::On;
    }
    settings.seed = args.seed.unwrap_or(0);
    if let Some(r) = args.radius_schedule {
        settings.radius_schedule = match r {
            ScheduleChoice::Perpixel => crate::integrators::RadiusSchedule::PerPixel,
            ScheduleChoice::Global => crate::integrators::RadiusSchedule::Global,
        };
    }
    settings
}

fn run_sppm(
    scene: &Scene,
    args: &RenderArgs,
    context: &Context,
    opts: &RenderOptions,
    stop: &AtomicBool,
    progress: &Progress,
) -> Result<(RenderReport, Settings), sppm::RenderError> {
    let settings = sppm_settings(scene, args);
    if args.verbose && !args.quiet {
        eprintln!("  sppm: {settings:?}");
    }
    let show = |done: u32, total: u32, photons: u64, elapsed: std::time::Duration| {
        if let Some(hook) = &context.on_progress {
            hook(done, total, photons, elapsed);
        }
        progress.update(done, total, photons, elapsed)
    };
    let report = sppm::render(scene, &settings, opts, Some(stop), Some(&show))?;
    let s = Settings::Sppm {
        iterations: settings.iterations,
        max_depth: settings.max_depth,
        photons_per_iteration: report.photons_per_iteration,
        initial_radius: report.initial_radius,
        image_write_frequency: settings.write_frequency,
        adaptive_lights: settings.adaptive_lights,
    };
    Ok((report, s))
}

fn run_path(
    scene: &Scene,
    args: &RenderArgs,
    opts: &RenderOptions,
    stop: &AtomicBool,
) -> Result<(RenderReport, Settings), sppm::RenderError> {
    let mut settings = match &scene.integrator {
        IntegratorSettings::Path(p) => p.clone(),
        IntegratorSettings::Sppm(s) => crate::integrators::path::PathSettings {
            max_depth: s.max_depth,
            ..Default::default()
        },
    };
    match args.integrator {
        Some(IntegratorChoice::Volpath) => settings.volumetric = true,
        Some(IntegratorChoice::Path) => settings.volumetric = false,
        _ => {}
    }
    let spp = args.spp.unwrap_or(scene.sampler.pixel_samples);
    let sampler = crate::integrators::make_sampler(scene, spp, args.seed.unwrap_or(0));
    let filter = crate::filters::FilterSampler::new(scene.filter.clone());
    if args.verbose && !args.quiet {
        eprintln!(
            "  path: {settings:?}, {} samples per pixel",
            sampler.samples_per_pixel()
        );
    }
    let report =
        crate::integrators::path::render(scene, &settings, &sampler, &filter, opts, Some(stop))?;
    let s = Settings::Path {
        samples_per_pixel: sampler.samples_per_pixel(),
        max_depth: settings.max_depth,
        rr_threshold: settings.rr_threshold,
    };
    Ok((report, s))
}

/// What is left to do after a render: summary, statistics file, convergence plot.
struct Finished<'a> {
    args: &'a RenderArgs,
    report: &'a RenderReport,
    settings: Settings,
    path: bool,
    outputs: &'a [PathBuf],
    convergence: Option<&'a Convergence>,
}

impl Finished<'_> {
    fn report(self, interrupted: bool) -> i32 {
        let args = self.args;
        let points = self.convergence.map(|c| c.points());
        if !args.quiet {
            summary::print_summary(self.report, self.outputs, self.path);
            if let (Some(r), Some(p)) = (&args.reference, &points) {
                summary::print_convergence(r, p);
            }
        }
        if self.report.writes == 0 && !self.outputs.is_empty() {
            // Stopped before the first iteration completed: no image, and no other output.
            if interrupted {
                return EXIT_INTERRUPTED;
            }
            eprintln!("error: the time limit passed before the first iteration completed");
            return EXIT_ERROR;
        }
        if let Some(path) = &args.stats {
            let mut stats = Stats::new(&args.scenes, self.report, self.settings, self.path);
            stats.seed = args.seed.unwrap_or(0);
            stats.reference = args.reference.as_ref().map(|r| r.display().to_string());
            stats.convergence = points.clone();
            let json = stats.to_json();
            if let Err(e) = crate::imageio::write_bytes_atomic(path, json.as_bytes()) {
                eprintln!("error: cannot write the statistics file: {e}");
                return EXIT_ERROR;
            }
        }
        if let (Some(plot), Some(p)) = (&args.convergence_plot, &points) {
            let label = self.outputs[0].display().to_string();
            if let Err(e) = super::plot::write_plot(plot, &[(label, p.clone())]) {
                eprintln!("error: cannot write the convergence plot: {e}");
                return EXIT_ERROR;
            }
            if !args.quiet {
                eprintln!("  wrote {}", plot.display());
            }
        }
        if interrupted {
            if !args.quiet {
                eprintln!(
                    "  interrupted: the image holds the {} iterations done",
                    self.report.iterations
                );
            }
            return EXIT_INTERRUPTED;
        }
        EXIT_OK
    }
}
