//! Progress on stderr: an `indicatif` bar on a terminal; one plain line every few seconds
//! otherwise (log files get no carriage-return redraws).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How often a plain progress line is printed when stderr is not a terminal.
pub const PLAIN_INTERVAL: Duration = Duration::from_secs(5);

enum Mode {
    Quiet,
    Bar(OnceLock<ProgressBar>),
    /// when the last plain line was printed
    Plain(Mutex<Option<Instant>>),
}

/// The render's progress display; also prints warnings so that they do not break the bar.
pub struct Progress {
    mode: Mode,
}

/// `m:ss`, or `h:mm:ss` from an hour on.
pub fn fmt_duration(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
    } else {
        format!("{}:{:02}", s / 60, s % 60)
    }
}

fn rate_and_times(done: u32, total: u32, photons: u64, elapsed: Duration) -> String {
    let rate = photons as f64 / elapsed.as_secs_f64().max(1e-9);
    let eta = if done > 0 {
        Duration::from_secs_f64(
            elapsed.as_secs_f64() / done as f64 * total.saturating_sub(done) as f64,
        )
    } else {
        Duration::ZERO
    };
    format!(
        "{:.2} Mphotons/s  elapsed {}  ETA {}",
        rate / 1e6,
        fmt_duration(elapsed),
        fmt_duration(eta)
    )
}

impl Progress {
    /// Nothing at all with `quiet`; a bar if stderr is a terminal; plain lines otherwise.
    pub fn new(quiet: bool) -> Progress {
        let mode = if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bar(OnceLock::new())
        } else {
            Mode::Plain(Mutex::new(None))
        };
        Progress { mode }
    }

    fn bar(total: u32) -> ProgressBar {
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("  iteration {pos}/{len} [{bar:30}] {wide_msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("#>.");
        bar.set_style(style);
        bar
    }

    /// After an iteration: (iterations done, total, photons so far, elapsed).
    pub fn update(&self, done: u32, total: u32, photons: u64, elapsed: Duration) {
        match &self.mode {
            Mode::Quiet => {}
            Mode::Bar(cell) => {
                let bar = cell.get_or_init(|| Self::bar(total));
                bar.set_length(total as u64);
                bar.set_message(rate_and_times(done, total, photons, elapsed));
                bar.set_position(done as u64);
            }
            Mode::Plain(last) => {
                let mut last = last.lock().unwrap_or_else(|e| e.into_inner());
                let due = last.is_none_or(|t| t.elapsed() >= PLAIN_INTERVAL) || done >= total;
                if due {
                    eprintln!(
                        "  iteration {done}/{total}  {}",
                        rate_and_times(done, total, photons, elapsed)
                    );
                    *last = Some(Instant::now());
                }
            }
        }
    }

    /// Leaves the bar (if any) drawn in its final state, so what follows starts below it.
    pub fn finish(&self) {
        if let Mode::Bar(cell) = &self.mode {
            if let Some(bar) = cell.get() {
                bar.abandon();
            }
        }
    }

    /// Prints a warning line (nothing with --quiet).
    pub fn warn(&self, msg: &str) {
        match &self.mode {
            Mode::Quiet => {}
            Mode::Bar(cell) => match cell.get() {
                Some(bar) => bar.suspend(|| eprintln!("{msg}")),
                None => eprintln!("{msg}"),
            },
            Mode::Plain(_) => eprintln!("{msg}"),
        }
    }
}
