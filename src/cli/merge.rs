//! `caustica merge PART... --outfile F`: the shards' checkpoints combined into the image one
//! process would have made (bit for bit: the global schedule's sums are exact).

use super::args::MergeArgs;
use super::{EXIT_ERROR, EXIT_OK};
use crate::film::PixelBounds;
use crate::integrators::sppm::state;

/// Runs the subcommand; returns the exit status.
pub fn run(args: &MergeArgs) -> i32 {
    match merge(args) {
        Ok(()) => EXIT_OK,
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_ERROR
        }
    }
}

fn merge(args: &MergeArgs) -> Result<(), String> {
    crate::imageio::format_for_path(&args.outfile).map_err(|e| e.message)?;
    super::render::check_writable(&args.outfile, "--outfile")?;
    let mut parts = Vec::with_capacity(args.parts.len());
    for p in &args.parts {
        parts.push((p.display().to_string(), state::read(p)?));
    }
    let merged = state::merge(&parts)?;
    let image = state::global_image(&merged).expect("a merge is of the global schedule");
    let b = merged.meta.bounds;
    let bounds = PixelBounds {
        x0: b[0],
        x1: b[1],
        y0: b[2],
        y1: b[3],
    };
    if let Some(c) = &args.checkpoint {
        state::write(c, &merged, &image)?;
    }
    crate::film::write_pixels(&args.outfile, bounds, &image, 1.0).map_err(|e| e.message)?;
    eprintln!(
        "  merged {} shards: {} iterations, {} photons; wrote {}",
        parts.len(),
        merged.meta.iterations,
        merged.meta.photons_emitted,
        args.outfile.display()
    );
    Ok(())
}
