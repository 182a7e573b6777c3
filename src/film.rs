//! The film: resolution, crop window, output file and image writing.
//!
//! Scene syntax: `Film "image" "integer xresolution" [640] "integer yresolution" [480]
//! "float cropwindow" [x0 x1 y0 y1] "string filename" "out.exr" "float scale" [1]`.
//! The output format follows the extension: `.exr` (32-bit float RGB), `.pfm`, `.png`
//! (sRGB, clamped). Images are written to a temporary file and renamed into place.

use crate::imageio::ImageError;
use crate::spectrum::Rgb;
use std::path::{Path, PathBuf};

/// Film parameters.
#[derive(Clone, Debug)]
pub struct FilmSettings {
    /// full resolution
    pub resolution: [usize; 2],
    /// crop window [x0, x1, y0, y1] in [0,1]
    pub crop: [f32; 4],
    /// output file
    pub filename: PathBuf,
    /// scale applied to pixel values on output
    pub scale: f32,
    /// maximum sample luminance (path tracer clamp); infinity disables
    pub max_sample_luminance: f32,
    /// film diagonal in mm (realistic camera)
    pub diagonal: f32,
}

impl Default for FilmSettings {
    fn default() -> Self {
        FilmSettings {
            resolution: [1280, 720],
            crop: [0.0, 1.0, 0.0, 1.0],
            filename: PathBuf::from("pbrt.exr"),
            scale: 1.0,
            max_sample_luminance: f32::INFINITY,
            diagonal: 35.0,
        }
    }
}

/// Integer pixel bounds [x0, x1) × [y0, y1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelBounds {
    /// first column
    pub x0: usize,
    /// past the last column
    pub x1: usize,
    /// first row
    pub y0: usize,
    /// past the last row
    pub y1: usize,
}

impl PixelBounds {
    /// Width.
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }
    /// Height.
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }
    /// Pixel count.
    pub fn area(&self) -> usize {
        self.width() * self.height()
    }
}

impl FilmSettings {
    /// The pixels that get rendered: pbrt-v3 rounds the crop window up on both ends.
    pub fn pixel_bounds(&self) -> PixelBounds {
        let [w, h] = self.resolution;
        let c = |v: f32, n: usize| ((n as f32 * v.clamp(0.0, 1.0)).ceil() as usize).min(n);
        let x0 = c(self.crop[0].min(self.crop[1]), w);
        let x1 = c(self.crop[0].max(self.crop[1]), w);
        let y0 = c(self.crop[2].min(self.crop[3]), h);
        let y1 = c(self.crop[2].max(self.crop[3]), h);
        PixelBounds {
            x0,
            x1: x1.max(x0 + 1).min(w.max(1)),
            y0,
            y1: y1.max(y0 + 1).min(h.max(1)),
        }
        .fix()
    }
}

impl PixelBounds {
    fn fix(mut self) -> PixelBounds {
        if self.x0 >= self.x1 {
            self.x0 = self.x1.saturating_sub(1);
        }
        if self.y0 >= self.y1 {
            self.y0 = self.y1.saturating_sub(1);
        }
        self
    }
}

/// Write the pixels of `bounds` (row-major values) to `path`, scaled by `scale`.
pub fn write_pixels(
    path: &Path,
    bounds: PixelBounds,
    pixels: &[Rgb],
    scale: f32,
) -> Result<(), ImageError> {
    let img = crate::imageio::ImageView::scaled(bounds.width(), bounds.height(), pixels, scale);
    crate::imageio::write_view(path, img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_window_rounds_up() {
        let f = FilmSettings {
            resolution: [100, 50],
            crop: [0.25, 0.755, 0.0, 0.5],
            ..Default::default()
        };
        let b = f.pixel_bounds();
        assert_eq!((b.x0, b.x1, b.y0, b.y1), (25, 76, 0, 25));
        let full = FilmSettings {
            resolution: [7, 3],
            ..Default::default()
        };
        assert_eq!(full.pixel_bounds().area(), 21);
        // A degenerate window still renders one pixel.
        let thin = FilmSettings {
            resolution: [10, 10],
            crop: [0.5, 0.5, 0.5, 0.5],
            ..Default::default()
        };
        assert_eq!(thin.pixel_bounds().area(), 1);
    }
}
