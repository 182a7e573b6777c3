//! Fuzz one of Caustica's input readers for as long as you like:
//!
//! ```text
//! cargo run --release --example fuzz -- --target ply --seconds 3600 [--seed N]
//! ```
//!
//! Targets: parser, ply, exr, pfm, png, spd. Each input is saved to
//! `fuzz-<target>-current.bin` before it runs (so that an abort leaves it behind), and every
//! input that panics to `fuzz-<target>-panic-<n>.bin`. Exit status 1 if anything was found.

use caustica::fuzzing::{fuzz, Target};
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let get = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let Some(target) = get("--target").as_deref().and_then(Target::from_name) else {
        eprintln!("usage: fuzz --target parser|ply|exr|pfm|png|spd [--seconds S] [--seed N]");
        std::process::exit(2);
    };
    let seconds: f64 = get("--seconds")
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let seed: u64 = get("--seed").and_then(|s| s.parse().ok()).unwrap_or(1);
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let current = format!("fuzz-{}-current.bin", target.name());
    std::panic::set_hook(Box::new(|_| {}));
    let mut last_report = Instant::now();
    let f = fuzz(
        target,
        seed,
        |runs| {
            if last_report.elapsed() > Duration::from_secs(10) {
                eprintln!("{runs} inputs");
                last_report = Instant::now();
            }
            Instant::now() < end
        },
        |input| {
            let _ = std::fs::write(&current, input);
        },
    );
    let _ = std::fs::remove_file(&current);
    for (i, (input, msg)) in f.panics.iter().enumerate() {
        let name = format!("fuzz-{}-panic-{i}.bin", target.name());
        let _ = std::fs::write(&name, input);
        eprintln!("panic ({msg}): saved {name}");
    }
    eprintln!(
        "{}: {} inputs, {} accepted, {} panics",
        target.name(),
        f.runs,
        f.accepted,
        f.panics.len()
    );
    std::process::exit(i32::from(!f.panics.is_empty()));
}
