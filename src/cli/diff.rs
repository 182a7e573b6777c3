//! `caustica diff A B [--out DIFF.png] [--scale S] [--blocks N]`.

use super::args::DiffArgs;
use super::convergence::read_linear;
use super::{EXIT_ERROR, EXIT_OK};
use crate::diff::{self, Image};

/// Runs the subcommand; returns the exit status.
pub fn run(args: &DiffArgs) -> i32 {
    match compare(args) {
        Ok(()) => EXIT_OK,
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_ERROR
        }
    }
}

fn compare(args: &DiffArgs) -> Result<(), String> {
    let a = read_linear(&args.a)?;
    let b = read_linear(&args.b)?;
    let stats = diff::diff_stats(&a, &b)?;
    print!(
        "{}",
        diff::format_report(
            &stats,
            &args.a.display().to_string(),
            &args.b.display().to_string()
        )
    );
    if let Some(n) = args.blocks {
        let blocks = diff::block_means(&a, &b, n as usize)?;
        print!("{}", diff::format_blocks(&blocks, n as usize));
    }
    if let Some(out) = &args.out {
        write_false_colour(&a, &b, args.scale, out)?;
    }
    Ok(())
}

fn write_false_colour(
    a: &Image,
    b: &Image,
    scale: Option<f32>,
    out: &std::path::Path,
) -> Result<(), String> {
    let img = diff::false_colour(a, b, scale)?;
    let rgb = crate::imageio::RgbImage {
        width: img.width,
        height: img.height,
        pixels: img.pixels,
    };
    crate::imageio::write_image(out, &rgb).map_err(|e| e.message)
}
