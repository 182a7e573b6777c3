//! `--reference`: the error of the image after every iteration against a reference image.

use crate::diff::{diff_stats, Image};
use crate::integrators::sppm::IterationImage;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Mutex;

/// One measurement: the image after `iteration` iterations, `seconds` after the render
/// started, against the reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvergencePoint {
    /// iterations done (the path tracer: its samples per pixel, measured once at the end)
    pub iteration: u32,
    /// wall time since the render started
    pub seconds: f64,
    /// mean over the channels of the mean squared error
    pub mse: f64,
    /// mean over the channels of [`crate::diff::DiffStats::rel_mse`]
    pub rel_mse: f64,
}

/// Reads an image as linear RGB (8-bit files are sRGB-decoded), as `caustica diff` does.
pub fn read_linear(path: &Path) -> Result<Image, String> {
    let img = crate::imageio::read_image(path).map_err(|e| e.message)?;
    let pixels = if img.eight_bit {
        img.image
            .pixels
            .iter()
            .map(|c| c.map(crate::imageio::srgb_to_linear))
            .collect()
    } else {
        img.image.pixels
    };
    Ok(Image {
        width: img.image.width,
        height: img.image.height,
        pixels,
    })
}

/// The error of `image` against `reference` (same size).
pub fn measure(image: &Image, reference: &Image) -> Result<(f64, f64), String> {
    let s = diff_stats(image, reference)?;
    let mse = s.rmse.iter().map(|r| r * r).sum::<f64>() / 3.0;
    let rel = s.rel_mse.iter().sum::<f64>() / 3.0;
    Ok((mse, rel))
}

/// Records a [`ConvergencePoint`] for every image it is shown.
pub struct Convergence {
    reference: Image,
    points: Mutex<Vec<ConvergencePoint>>,
}

impl Convergence {
    /// Loads the reference and checks that it has the render's size (`width` x `height`).
    pub fn load(path: &Path, width: usize, height: usize) -> Result<Convergence, String> {
        let reference =
            read_linear(path).map_err(|e| format!("cannot read the reference image: {e}"))?;
        if (reference.width, reference.height) != (width, height) {
            return Err(format!(
                "the reference image {} is {}x{} but the render is {width}x{height} (the crop window's size)",
                path.display(),
                reference.width,
                reference.height
            ));
        }
        Ok(Convergence {
            reference,
            points: Mutex::new(Vec::new()),
        })
    }

    /// Measures one iteration's image.
    pub fn record(&self, img: &IterationImage<'_>) {
        let image = Image {
            width: img.width,
            height: img.height,
            pixels: img.pixels.iter().map(|p| p.to_array()).collect(),
        };
        // The sizes were checked at load, so this cannot fail.
        if let Ok((mse, rel_mse)) = measure(&image, &self.reference) {
            let point = ConvergencePoint {
                iteration: img.iteration,
                seconds: img.elapsed.as_secs_f64(),
                mse,
                rel_mse,
            };
            self.points
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .push(point);
        }
    }

    /// The measurements so far.
    pub fn points(&self) -> Vec<ConvergencePoint> {
        self.points
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
}
