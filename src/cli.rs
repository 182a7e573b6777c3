//! The command line: `caustica [SCENE...] [OPTIONS]` and its subcommands (`diff`, `plot`,
//! `info`, `completions`).
//!
//! The arguments are declared with `clap` (derive) in [`args`]; [`render`] drives a render
//! (progress in [`progress`], summary in [`summary`], the `--stats` file in [`stats`], the
//! live preview in [`display`], `--reference` measurements in [`convergence`] and their plots
//! in [`plot`]); [`diff`] and [`info`] are the subcommands of those names.

pub mod args;
pub mod convergence;
pub mod diff;
pub mod display;
pub mod info;
pub mod merge;
pub mod plot;
pub mod progress;
pub mod render;
pub mod stats;
pub mod summary;

pub use args::{Cli, Command, RenderArgs};

use clap::{CommandFactory, Parser};
use std::ffi::OsString;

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

/// Parse arguments (without the program name). Help and version requests come back as the
/// `Err` of kind `DisplayHelp`/`DisplayVersion`, as clap gives them.
pub fn parse_args(argv: impl IntoIterator<Item = OsString>) -> Result<Cli, clap::Error> {
    let full = std::iter::once(OsString::from("caustica")).chain(argv);
    let cli = Cli::try_parse_from(full)?;
    cli.render
        .validate()
        .map_err(|msg| Cli::command().error(clap::error::ErrorKind::ValueValidation, msg))?;
    Ok(cli)
}

/// Run the program (arguments without the program name); returns the exit status.
pub fn run(argv: impl IntoIterator<Item = OsString>) -> i32 {
    let argv: Vec<OsString> = argv.into_iter().collect();
    let cli = match parse_args(argv.clone()) {
        Ok(c) => c,
        Err(e) => {
            // Help and version go to stdout with status 0, usage errors to stderr with 2.
            let _ = e.print();
            return if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
        }
    };
    match cli.command {
        Some(Command::Diff(d)) => diff::run(&d),
        Some(Command::Plot(p)) => plot::run(&p),
        Some(Command::Info(i)) => info::run(&i),
        Some(Command::Merge(m)) => merge::run(&m),
        Some(Command::Completions { shell }) => {
            clap_complete::generate(
                shell,
                &mut Cli::command(),
                "caustica",
                &mut std::io::stdout(),
            );
            EXIT_OK
        }
        None => match resume_context(cli, &argv) {
            Ok((cli, context)) => render::run(&cli.render, &context),
            Err(code) => code,
        },
    }
}

/// The command line and context of a render: with `--resume`, the checkpoint's recorded
/// command line with this one's flags applied over it.
fn resume_context(cli: Cli, argv: &[OsString]) -> Result<(Cli, render::Context), i32> {
    let text: Vec<String> = argv
        .iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let Some(path) = cli.render.resume.clone() else {
        let context = render::Context {
            command_line: text,
            resume: None,
            on_progress: None,
        };
        return Ok((cli, context));
    };
    let ck = crate::integrators::sppm::state::read(&path).map_err(|e| {
        eprintln!("error: {e}");
        EXIT_ERROR
    })?;
    let recorded = ck.meta.identity.command_line.clone();
    // The recorded command line, then this one's flags over it (the last of a repeated flag
    // wins); scenes given again replace the recorded ones.
    let reparse = || -> Result<Cli, clap::Error> {
        let all = recorded
            .iter()
            .map(OsString::from)
            .chain(argv.iter().cloned());
        let mut c = parse_args(all)?;
        if !cli.render.scenes.is_empty() {
            c.render.scenes = cli.render.scenes.clone();
        }
        Ok(c)
    };
    let c = reparse().map_err(|e| {
        let _ = e.print();
        EXIT_USAGE
    })?;
    let context = render::Context {
        command_line: recorded,
        resume: Some(std::sync::Arc::new(ck)),
        on_progress: None,
    };
    Ok((c, context))
}

/// Peak resident memory of this process in bytes (Linux), if known.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
