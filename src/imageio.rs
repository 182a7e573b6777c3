//! Image file input and output for the renderer.
//!
//! Everything in memory is an [`RgbImage`]: linear RGB `f32` triples, row-major, top row
//! first.
//!
//! # Writing
//!
//! [`write_image`] picks the format from the file extension ([`format_for_path`]):
//!
//! * `.exr`: OpenEXR, one part, 32-bit float `R`, `G`, `B` channels, no alpha, scanlines,
//!   ZIP compression (16 lines per block). Values are stored bit for bit, NaN and infinity
//!   included.
//! * `.pfm`: Portable Float Map, `PF\n<w> <h>\n-1.0\n`, then little-endian `f32` RGB with rows
//!   stored bottom to top, as the format requires. Values are stored bit for bit.
//! * `.png`: 8-bit RGB, sRGB-encoded with [`linear_to_srgb`] after clamping to `[0, 1]`, then
//!   rounded as `floor(v * 255 + 0.5)`. NaN becomes 0, `+inf` 255. The file carries an `sRGB`
//!   chunk.
//!
//! Writing is atomic: the file is written to a temporary file in the target's directory (an
//! OpenEXR file block by block as it is compressed, the others encoded in memory first), then
//! renamed over the target.
//!
//! # Reading
//!
//! [`read_image`] picks the decoder from the file extension and returns a [`LoadedImage`]:
//!
//! * `.exr`: half, float or uint channels. `R`, `G`, `B` (alpha and other channels ignored),
//!   else a `Y` luminance channel, else a lone channel of any name, replicated to RGB. Channel
//!   names match case-insensitively but must be unprefixed (`R`, not `diffuse.R`). With several
//!   parts the first one holding RGB is used, else the first holding `Y`, else the first with
//!   a single channel. The image returned is the data window, whatever its origin. Only the
//!   largest mip or rip level is read. uint samples are converted with `as f32` and not
//!   normalised. Deep data is not supported.
//! * `.pfm`: `PF` (RGB) and `Pf` (greyscale, replicated to RGB). Any run of whitespace, and
//!   `#` comments running to the end of a line, may separate the header tokens. After the
//!   scale token comes exactly one whitespace byte (or `\r\n`), then the raster. A negative
//!   scale means little-endian data, a positive one big-endian. If `|scale|` is not exactly 1,
//!   every sample is multiplied by `|scale|`; a scale that is zero or not finite is an error.
//!   A short raster is an error; bytes after the raster are ignored.
//! * `.png`: 1/2/4/8/16-bit grey, grey+alpha, RGB, RGBA and palette (expanded). Alpha is
//!   dropped. 8-bit and lower samples come back as `v / 255` (lower bit depths are first
//!   scaled to 8 bits) with `eight_bit = true`; 16-bit ones as `v / 65535` with
//!   `eight_bit = false`. The transfer function is **not** decoded (gAMA, iCCP and sRGB chunks
//!   are ignored): the caller decides, for example with [`srgb_to_linear`].
//! * `.jpg`/`.jpeg`, `.tga`: decoded by the `image` crate to 8-bit RGB, stored as `v / 255`
//!   with `eight_bit = true`, not decoded from sRGB.
//! * `.hdr`: Radiance RGBE, decoded by the `image` crate to linear float, `eight_bit = false`.
//!
//! Decoding never panics on bad input: every failure is an [`ImageError`] whose message names
//! the file ([`read_image`]) or the format ([`decode_image`]). Images over 2^28 pixels are
//! refused so that a forged header cannot ask for an enormous allocation. As a last line of
//! defence, a panic inside a third-party decoder is caught and turned into an error. That
//! needs `panic = "unwind"`, the default.

mod exr_writer;

use std::ffi::OsString;
use std::fmt;
use std::fs;
use std::io::{Cursor, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Linear RGB float image, row-major, top row first.
///
/// `pixels.len()` must equal `width * height`. The encoders check this and refuse
/// inconsistent images.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` pixels, row-major, top row first, each `[r, g, b]` in linear light.
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    /// The image as the encoders read it.
    pub fn view(&self) -> ImageView<'_> {
        ImageView {
            width: self.width,
            height: self.height,
            pixels: ViewPixels::Arrays(&self.pixels),
        }
    }
}

/// Borrowed pixels for the encoders, row-major, top row first: an [`RgbImage`]'s, or a
/// renderer's `Rgb` buffer with a scale, so that writing a render's image needs no copy of it.
#[derive(Clone, Copy, Debug)]
pub struct ImageView<'a> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    pixels: ViewPixels<'a>,
}

#[derive(Clone, Copy, Debug)]
enum ViewPixels<'a> {
    Arrays(&'a [[f32; 3]]),
    Scaled(&'a [crate::spectrum::Rgb], f32),
}

impl<'a> ImageView<'a> {
    /// `pixels` (`width * height` of them, row-major) each multiplied by `scale`.
    pub fn scaled(
        width: usize,
        height: usize,
        pixels: &'a [crate::spectrum::Rgb],
        scale: f32,
    ) -> Self {
        ImageView {
            width,
            height,
            pixels: ViewPixels::Scaled(pixels, scale),
        }
    }

    /// The number of pixels held.
    pub fn len(&self) -> usize {
        match self.pixels {
            ViewPixels::Arrays(p) => p.len(),
            ViewPixels::Scaled(p, _) => p.len(),
        }
    }

    /// True if no pixels are held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pixel `i` (row-major); black past the end.
    #[inline]
    pub fn get(&self, i: usize) -> [f32; 3] {
        match self.pixels {
            ViewPixels::Arrays(p) => p.get(i).copied().unwrap_or([0.0; 3]),
            ViewPixels::Scaled(p, s) => p.get(i).map_or([0.0; 3], |c| (*c * s).to_array()),
        }
    }
}

/// An image I/O failure, with a message for people to read.
#[derive(Debug)]
pub struct ImageError {
    /// What went wrong. Names the file where one is known.
    pub message: String,
}

impl ImageError {
    fn new(message: impl Into<String>) -> Self {
        ImageError {
            message: message.into(),
        }
    }
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ImageError {}

/// Formats that [`write_image`] and [`encode_image`] can produce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageFormat {
    /// OpenEXR, 32-bit float RGB, ZIP compression.
    Exr,
    /// Portable Float Map, little-endian 32-bit float RGB.
    Pfm,
    /// PNG, 8-bit sRGB-encoded RGB.
    Png,
}

/// Extensions accepted by [`format_for_path`], for error messages.
const WRITE_EXTENSIONS: &str = ".exr, .pfm, .png";

/// Extensions accepted by [`read_image`] and [`decode_image`], for error messages.
const READ_EXTENSIONS: &str = ".exr, .pfm, .png, .jpg, .jpeg, .tga, .hdr";

/// Largest image, in pixels, that a decoder will allocate for (16384 × 16384).
const MAX_PIXELS: usize = 1 << 28;

/// Largest total number of samples (pixels × channels, summed over all parts) that the
/// OpenEXR decoder will allocate for.
const MAX_EXR_SAMPLES: usize = 1 << 30;

/// Text of the error returned when a third-party decoder panics.
const PANIC_MESSAGE: &str = "the decoder panicked on this data (malformed or unsupported file)";

/// Chooses the output format from the extension of `path`, ignoring case.
///
/// `.exr` gives [`ImageFormat::Exr`], `.pfm` gives [`ImageFormat::Pfm`] and `.png` gives
/// [`ImageFormat::Png`]. Anything else, or no extension, is an error that lists the
/// supported extensions.
pub fn format_for_path(path: &Path) -> Result<ImageFormat, ImageError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("exr") => Ok(ImageFormat::Exr),
        Some("pfm") => Ok(ImageFormat::Pfm),
        Some("png") => Ok(ImageFormat::Png),
        Some(other) => Err(ImageError::new(format!(
            "cannot write image '{}': unsupported extension '.{other}' (supported: {WRITE_EXTENSIONS})",
            path.display()
        ))),
        None => Err(ImageError::new(format!(
            "cannot write image '{}': no file extension to choose a format (supported: {WRITE_EXTENSIONS})",
            path.display()
        ))),
    }
}

/// Counter that makes temporary file names unique within this process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `img` to `path` in the format its extension names (see [`format_for_path`]).
///
/// Writes atomically: the image is encoded (OpenEXR blocks streamed as they are compressed,
/// other formats fully in memory) into a temporary file
/// `.<name>.tmp-<pid>-<counter>` in the target's directory, flushed to disk with `fsync`,
/// then renamed over the target. On any error the target is left untouched and the temporary
/// file is removed. A target that already exists is replaced, so its permissions and any
/// hard links to it are not kept; a symbolic link at the target is itself replaced.
pub fn write_image(path: &Path, img: &RgbImage) -> Result<(), ImageError> {
    write_view(path, img.view())
}

/// [`write_image`] of borrowed pixels.
pub fn write_view(path: &Path, img: ImageView<'_>) -> Result<(), ImageError> {
    let format = format_for_path(path)?;
    let failed = |message: String| {
        ImageError::new(format!(
            "cannot write image '{}': {message}",
            path.display()
        ))
    };
    if format == ImageFormat::Exr {
        // Streamed into the temporary file as its blocks are compressed: the compressed
        // file is never held in memory beside the image.
        check_dimensions(img).map_err(failed)?;
        return write_atomically_with(path, |file| {
            let mut out = std::io::BufWriter::new(file);
            exr_writer::write(img, &mut out)?;
            out.flush().map_err(|e| e.to_string())
        })
        .map_err(failed);
    }
    let bytes = encode_view(format, img).map_err(|e| failed(e.message))?;
    write_atomically(path, &bytes).map_err(failed)
}

/// Writes any file atomically (temporary file beside it, then rename), as [`write_image`] does.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    write_atomically(path, bytes).map_err(|m| format!("'{}': {m}", path.display()))
}

/// Writes `bytes` to a fresh temporary file beside `path`, then renames it over `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    write_atomically_with(path, |file| {
        file.write_all(bytes).map_err(|e| e.to_string())
    })
}

/// Creates a fresh temporary file beside `path`, lets `write` fill it, flushes it to disk
/// and renames it over `path`; on any error the temporary file is removed and `path` left
/// as it was.
fn write_atomically_with(
    path: &Path,
    write: impl FnOnce(&mut fs::File) -> Result<(), String>,
) -> Result<(), String> {
    let file_name = path
        .file_name()
        .ok_or_else(|| "the path does not name a file".to_string())?;
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let counter = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut temp_name = OsString::from(".");
    temp_name.push(file_name);
    temp_name.push(format!(".tmp-{}-{counter}", std::process::id()));
    let temp_path = dir.join(temp_name);

    // `create_new` never opens a file that someone else made, so everything that fails after
    // this point may safely remove `temp_path`.
    let mut file = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temp_path)
        .map_err(|e| {
            format!(
                "cannot create temporary file '{}': {e}",
                temp_path.display()
            )
        })?;
    let written = write(&mut file)
        .and_then(|()| file.sync_all().map_err(|e| e.to_string()))
        .map_err(|e| format!("cannot write temporary file '{}': {e}", temp_path.display()));
    drop(file);
    let result = written.and_then(|()| {
        fs::rename(&temp_path, path).map_err(|e| {
            format!(
                "cannot rename temporary file '{}' over the target: {e}",
                temp_path.display()
            )
        })
    });
    if result.is_err() {
        let _ = fs::remove_file(&temp_path);
    }
    result
}

/// Encodes `img` in memory as a complete file in `format`. See the module documentation for
/// exactly what each format stores.
///
/// Errors if `img` has zero width or height, or if `pixels.len() != width * height`.
pub fn encode_image(format: ImageFormat, img: &RgbImage) -> Result<Vec<u8>, ImageError> {
    encode_view(format, img.view())
}

/// [`encode_image`] of borrowed pixels.
pub fn encode_view(format: ImageFormat, img: ImageView<'_>) -> Result<Vec<u8>, ImageError> {
    check_dimensions(img).map_err(ImageError::new)?;
    let result = match format {
        ImageFormat::Exr => exr_writer::encode(img),
        ImageFormat::Pfm => Ok(encode_pfm(img)),
        ImageFormat::Png => encode_png(img),
    };
    result.map_err(ImageError::new)
}

/// Checks that the image is non-empty and its pixel buffer matches its dimensions.
fn check_dimensions(img: ImageView<'_>) -> Result<(), String> {
    if img.width == 0 || img.height == 0 {
        return Err(format!(
            "image has zero width or height ({}x{})",
            img.width, img.height
        ));
    }
    match img.width.checked_mul(img.height) {
        Some(n) if n == img.len() => Ok(()),
        Some(n) => Err(format!(
            "image dimensions {}x{} need {n} pixels but the pixel buffer holds {}",
            img.width,
            img.height,
            img.len()
        )),
        None => Err(format!(
            "image dimensions {}x{} overflow the pixel count",
            img.width, img.height
        )),
    }
}

fn encode_pfm(img: ImageView<'_>) -> Vec<u8> {
    let header = format!("PF\n{} {}\n-1.0\n", img.width, img.height);
    let mut out = Vec::with_capacity(header.len() + img.len() * 12);
    out.extend_from_slice(header.as_bytes());
    // PFM stores the bottom row first.
    for y in (0..img.height).rev() {
        for x in 0..img.width {
            for v in img.get(y * img.width + x) {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

/// Converts one linear value to an sRGB-encoded byte: NaN to 0, clamp, encode, round.
fn linear_to_srgb_byte(v: f32) -> u8 {
    if v.is_nan() {
        return 0;
    }
    let encoded = linear_to_srgb(v.clamp(0.0, 1.0));
    // `encoded` is within [0, 1] up to rounding, so this lies in [0.5, 255.5]; `as` saturates.
    (encoded * 255.0 + 0.5).floor() as u8
}

fn encode_png(img: ImageView<'_>) -> Result<Vec<u8>, String> {
    let width = u32::try_from(img.width)
        .map_err(|_| format!("image width {} is too large for PNG", img.width))?;
    let height = u32::try_from(img.height)
        .map_err(|_| format!("image height {} is too large for PNG", img.height))?;
    let data: Vec<u8> = (0..img.len())
        .flat_map(|i| img.get(i).map(linear_to_srgb_byte))
        .collect();
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    encoder.set_compression(png::Compression::Fast);
    let png_error = |e: png::EncodingError| format!("PNG encoding failed: {e}");
    let mut writer = encoder.write_header().map_err(png_error)?;
    writer.write_image_data(&data).map_err(png_error)?;
    writer.finish().map_err(png_error)?;
    Ok(out)
}

/// What an image file held before conversion to linear float.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedImage {
    /// The pixels. For `eight_bit` files these are the stored integers divided by 255, with no
    /// transfer function decoded; otherwise the values as stored (16-bit PNG divided by 65535).
    pub image: RgbImage,
    /// True if the values were 8-bit integers (PNG at 8 bits or less, JPEG, TGA), stored here
    /// as `v / 255` with no decoding. The caller decides whether they are sRGB-encoded.
    pub eight_bit: bool,
}

/// Reads the image file at `path`, choosing the decoder from its extension (case-insensitive):
/// `.exr`, `.pfm`, `.png`, `.jpg`, `.jpeg`, `.tga`, `.hdr`. See the module documentation for
/// what each decoder accepts and returns.
///
/// Every failure, including a missing file or an unsupported extension, is an error whose
/// message names the file.
pub fn read_image(path: &Path) -> Result<LoadedImage, ImageError> {
    let with_path = |message: &str| {
        ImageError::new(format!("cannot read image '{}': {message}", path.display()))
    };
    let ext = path.extension().and_then(|e| e.to_str()).ok_or_else(|| {
        with_path(&format!(
            "no file extension to choose a format (supported: {READ_EXTENSIONS})"
        ))
    })?;
    // Refuse unsupported extensions before reading what may be a large file.
    read_kind(ext).map_err(|m| with_path(&m))?;
    let bytes = crate::fileio::read_regular_file(path).map_err(|e| with_path(&e.to_string()))?;
    decode_image(&bytes, ext).map_err(|e| with_path(&e.message))
}

/// Decoders, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ReadKind {
    Exr,
    Pfm,
    Png,
    Jpeg,
    Tga,
    Hdr,
}

impl ReadKind {
    fn name(self) -> &'static str {
        match self {
            ReadKind::Exr => "OpenEXR",
            ReadKind::Pfm => "PFM",
            ReadKind::Png => "PNG",
            ReadKind::Jpeg => "JPEG",
            ReadKind::Tga => "TGA",
            ReadKind::Hdr => "Radiance HDR",
        }
    }
}

/// Maps an extension, with or without its leading dot, in any case, to a decoder.
fn read_kind(extension: &str) -> Result<ReadKind, String> {
    let ext = extension.strip_prefix('.').unwrap_or(extension);
    match ext.to_ascii_lowercase().as_str() {
        "exr" => Ok(ReadKind::Exr),
        "pfm" => Ok(ReadKind::Pfm),
        "png" => Ok(ReadKind::Png),
        "jpg" | "jpeg" => Ok(ReadKind::Jpeg),
        "tga" => Ok(ReadKind::Tga),
        "hdr" => Ok(ReadKind::Hdr),
        _ => Err(format!(
            "unsupported extension '.{ext}' (supported: {READ_EXTENSIONS})"
        )),
    }
}

/// Decodes a complete image file held in memory. `extension` names the format, as a file
/// extension with or without its leading dot, in any case (`"exr"`, `".PNG"`, `"jpeg"`, ...).
///
/// Malformed data of any kind gives an error, never a panic. Messages name the format but not
/// a file; [`read_image`] adds the file name.
pub fn decode_image(bytes: &[u8], extension: &str) -> Result<LoadedImage, ImageError> {
    let kind = read_kind(extension).map_err(ImageError::new)?;
    let describe =
        |message: String| ImageError::new(format!("invalid {} data: {message}", kind.name()));
    if bytes.is_empty() {
        return Err(describe("the file is empty".to_string()));
    }
    let decoded = std::panic::catch_unwind(|| match kind {
        ReadKind::Exr => decode_exr(bytes),
        ReadKind::Pfm => decode_pfm(bytes),
        ReadKind::Png => decode_png(bytes),
        ReadKind::Jpeg => decode_with_image_crate(bytes, image::ImageFormat::Jpeg),
        ReadKind::Tga => decode_with_image_crate(bytes, image::ImageFormat::Tga),
        ReadKind::Hdr => decode_with_image_crate(bytes, image::ImageFormat::Hdr),
    });
    match decoded {
        Ok(result) => result.map_err(describe),
        Err(_) => Err(describe(PANIC_MESSAGE.to_string())),
    }
}

/// Checks decoded dimensions against [`MAX_PIXELS`] and returns the pixel count.
fn checked_pixel_count(width: usize, height: usize) -> Result<usize, String> {
    if width == 0 || height == 0 {
        return Err(format!("image has zero width or height ({width}x{height})"));
    }
    match width.checked_mul(height) {
        Some(n) if n <= MAX_PIXELS => Ok(n),
        _ => Err(format!(
            "image of {width}x{height} pixels is larger than the supported maximum of {MAX_PIXELS} pixels"
        )),
    }
}

fn decode_exr(bytes: &[u8]) -> Result<LoadedImage, String> {
    use exr::prelude::{FlatSamples, ReadChannels, ReadLayers};

    // Check the claimed sizes before the decoder allocates for them.
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| e.to_string())?;
    let mut total_samples: usize = 0;
    for header in &meta.headers {
        let size = header.layer_size;
        let pixels = checked_pixel_count(size.width(), size.height())?;
        total_samples = pixels
            .checked_mul(header.channels.list.len())
            .and_then(|n| n.checked_add(total_samples))
            .filter(|&n| n <= MAX_EXR_SAMPLES)
            .ok_or_else(|| {
                format!(
                    "the file holds more than the supported maximum of {MAX_EXR_SAMPLES} samples"
                )
            })?;
    }
    if meta.headers.iter().any(|h| h.deep) {
        return Err("deep data is not supported".to_string());
    }

    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| e.to_string())?;

    let find = |channels: &[exr::prelude::AnyChannel<FlatSamples>], name: &str| {
        channels
            .iter()
            .position(|c| c.name.to_string().eq_ignore_ascii_case(name))
    };
    // Pick the part and, for each output component, the channel that feeds it: the first
    // part with R, G and B, else the first with Y, else the first with a single channel.
    let pick = |rank: u8| {
        image.layer_data.iter().enumerate().find_map(|(i, layer)| {
            let list = layer.channel_data.list.as_slice();
            let channels = match rank {
                0 => [find(list, "R")?, find(list, "G")?, find(list, "B")?],
                1 => [find(list, "Y")?; 3],
                _ if list.len() == 1 => [0; 3],
                _ => return None,
            };
            Some((i, channels))
        })
    };
    let choice = pick(0).or_else(|| pick(1)).or_else(|| pick(2));
    let Some((layer_index, channel_indices)) = choice else {
        let names: Vec<String> = image
            .layer_data
            .iter()
            .flat_map(|l| l.channel_data.list.iter().map(|c| c.name.to_string()))
            .collect();
        return Err(format!(
            "no R, G, B channels, Y channel or single channel found (channels: {})",
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        ));
    };
    let layer = &image.layer_data[layer_index];
    let (width, height) = (layer.size.width(), layer.size.height());
    let count = checked_pixel_count(width, height)?;
    let mut pixels = vec![[0.0f32; 3]; count];
    for (component, &channel_index) in channel_indices.iter().enumerate() {
        let channel = &layer.channel_data.list[channel_index];
        let samples = &channel.sample_data;
        if samples.len() != count {
            return Err(format!(
                "channel '{}' holds {} samples for {count} pixels",
                channel.name,
                samples.len()
            ));
        }
        match samples {
            FlatSamples::F16(v) => {
                for (p, s) in pixels.iter_mut().zip(v) {
                    p[component] = s.to_f32();
                }
            }
            FlatSamples::F32(v) => {
                for (p, s) in pixels.iter_mut().zip(v) {
                    p[component] = *s;
                }
            }
            FlatSamples::U32(v) => {
                for (p, s) in pixels.iter_mut().zip(v) {
                    p[component] = *s as f32;
                }
            }
        }
    }
    Ok(LoadedImage {
        image: RgbImage {
            width,
            height,
            pixels,
        },
        eight_bit: false,
    })
}

fn is_pfm_whitespace(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

/// Skips whitespace and `#` comments from `*pos`, then returns the next token (a run of
/// non-whitespace bytes), leaving `*pos` on the byte that ended it.
fn pfm_token<'a>(bytes: &'a [u8], pos: &mut usize, what: &str) -> Result<&'a [u8], String> {
    loop {
        match bytes.get(*pos) {
            Some(&b) if is_pfm_whitespace(b) => *pos += 1,
            Some(b'#') => {
                while bytes.get(*pos).is_some_and(|&b| b != b'\n' && b != b'\r') {
                    *pos += 1;
                }
            }
            Some(_) => break,
            None => return Err(format!("header ends before the {what}")),
        }
    }
    let start = *pos;
    while bytes.get(*pos).is_some_and(|&b| !is_pfm_whitespace(b)) {
        *pos += 1;
    }
    Ok(&bytes[start..*pos])
}

/// Parses a header dimension: plain decimal digits, not zero.
fn pfm_dimension(token: &[u8], what: &str) -> Result<usize, String> {
    let text = String::from_utf8_lossy(token);
    if token.is_empty() || !token.iter().all(u8::is_ascii_digit) {
        return Err(format!("invalid {what} '{text}' in header"));
    }
    match text.parse::<usize>() {
        Ok(0) => Err(format!("{what} is zero")),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("{what} '{text}' is too large")),
    }
}

fn decode_pfm(bytes: &[u8]) -> Result<LoadedImage, String> {
    let mut pos = 0;
    let magic = pfm_token(bytes, &mut pos, "magic number")?;
    let channels = match magic {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err("not a PFM file (it does not start with 'PF' or 'Pf')".to_string()),
    };
    let width = pfm_dimension(pfm_token(bytes, &mut pos, "width")?, "width")?;
    let height = pfm_dimension(pfm_token(bytes, &mut pos, "height")?, "height")?;
    let scale_token = pfm_token(bytes, &mut pos, "scale")?;
    let scale_text = String::from_utf8_lossy(scale_token);
    let scale: f32 = scale_text
        .parse()
        .map_err(|_| format!("invalid scale '{scale_text}' in header"))?;
    if !scale.is_finite() || scale == 0.0 {
        return Err(format!("scale '{scale_text}' must be finite and non-zero"));
    }
    // Exactly one whitespace byte (or CR LF) ends the header.
    match (bytes.get(pos), bytes.get(pos + 1)) {
        (Some(b'\r'), Some(b'\n')) => pos += 2,
        (Some(_), _) => pos += 1,
        (None, _) => return Err("header ends before the pixel data".to_string()),
    }
    let little_endian = scale < 0.0;
    let factor = scale.abs();

    let count = checked_pixel_count(width, height)?;
    let too_large = || format!("image of {width}x{height} pixels is too large");
    let row_bytes = (width * channels).checked_mul(4).ok_or_else(too_large)?;
    let expected = row_bytes.checked_mul(height).ok_or_else(too_large)?;
    let data = &bytes[pos..];
    if data.len() < expected {
        return Err(format!(
            "truncated pixel data: {width}x{height} needs {expected} bytes after the header, found {}",
            data.len()
        ));
    }

    let mut pixels = Vec::with_capacity(count);
    // Rows are stored bottom to top.
    for row in data[..expected].chunks_exact(row_bytes).rev() {
        let mut values = row.chunks_exact(4).map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            let v = if little_endian {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
            if factor == 1.0 {
                v
            } else {
                v * factor
            }
        });
        for _ in 0..width {
            let pixel = if channels == 3 {
                let r = values.next().unwrap_or(0.0);
                let g = values.next().unwrap_or(0.0);
                let b = values.next().unwrap_or(0.0);
                [r, g, b]
            } else {
                [values.next().unwrap_or(0.0); 3]
            };
            pixels.push(pixel);
        }
    }
    Ok(LoadedImage {
        image: RgbImage {
            width,
            height,
            pixels,
        },
        eight_bit: false,
    })
}

fn decode_png(bytes: &[u8]) -> Result<LoadedImage, String> {
    // Room for the largest accepted image at 16-bit RGBA, plus decoder overheads.
    let limits = png::Limits {
        bytes: (MAX_PIXELS * 8).saturating_add(1 << 26),
    };
    let mut decoder = png::Decoder::new_with_limits(Cursor::new(bytes), limits);
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let (w, h) = reader.info().size();
    let (width, height) = (w as usize, h as usize);
    let count = checked_pixel_count(width, height)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| "image is too large for memory".to_string())?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;

    let samples = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err("palette was not expanded".to_string()),
    };
    let (bytes_per_sample, eight_bit) = match info.bit_depth {
        png::BitDepth::Eight => (1, true),
        png::BitDepth::Sixteen => (2, false),
        other => return Err(format!("unexpected bit depth {other:?} after expansion")),
    };
    let pixel_bytes = samples * bytes_per_sample;
    let row_bytes = width * pixel_bytes;
    if info.width as usize != width
        || info.height as usize != height
        || info.line_size < row_bytes
        || buf.len() < info.line_size * height
    {
        return Err("decoded frame does not match the header".to_string());
    }

    let sample = |b: &[u8], i: usize| -> f32 {
        if eight_bit {
            f32::from(b[i]) / 255.0
        } else {
            f32::from(u16::from_be_bytes([b[2 * i], b[2 * i + 1]])) / 65535.0
        }
    };
    let mut pixels = Vec::with_capacity(count);
    for row in buf.chunks_exact(info.line_size).take(height) {
        for px in row[..row_bytes].chunks_exact(pixel_bytes) {
            pixels.push(if samples >= 3 {
                [sample(px, 0), sample(px, 1), sample(px, 2)]
            } else {
                [sample(px, 0); 3]
            });
        }
    }
    Ok(LoadedImage {
        image: RgbImage {
            width,
            height,
            pixels,
        },
        eight_bit,
    })
}

fn decode_with_image_crate(
    bytes: &[u8],
    format: image::ImageFormat,
) -> Result<LoadedImage, String> {
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(1 << 20);
    limits.max_image_height = Some(1 << 20);
    limits.max_alloc = Some((MAX_PIXELS as u64) * 16);
    let mut reader = image::ImageReader::with_format(Cursor::new(bytes), format);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| e.to_string())?;
    let (width, height) = (decoded.width() as usize, decoded.height() as usize);
    let count = checked_pixel_count(width, height)?;
    let eight_bit = matches!(
        decoded,
        image::DynamicImage::ImageLuma8(_)
            | image::DynamicImage::ImageLumaA8(_)
            | image::DynamicImage::ImageRgb8(_)
            | image::DynamicImage::ImageRgba8(_)
    );
    let pixels: Vec<[f32; 3]> = if eight_bit {
        decoded
            .to_rgb8()
            .pixels()
            .map(|p| p.0.map(|v| f32::from(v) / 255.0))
            .collect()
    } else {
        decoded.to_rgb32f().pixels().map(|p| p.0).collect()
    };
    if pixels.len() != count {
        return Err("decoded pixel count does not match the dimensions".to_string());
    }
    Ok(LoadedImage {
        image: RgbImage {
            width,
            height,
            pixels,
        },
        eight_bit,
    })
}

/// The exact sRGB EOTF: decodes an sRGB-encoded value to linear light.
///
/// `v <= 0.04045` gives `v / 12.92`, otherwise `((v + 0.055) / 1.055)^2.4`. Values outside
/// `[0, 1]` follow the same formulas, without clamping.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// The inverse of [`srgb_to_linear`]: encodes a linear value for sRGB.
///
/// `v <= 0.0031308` gives `12.92 * v`, otherwise `1.055 * v^(1/2.4) - 0.055`. Values outside
/// `[0, 1]` follow the same formulas, without clamping.
pub fn linear_to_srgb(v: f32) -> f32 {
    if v <= 0.0031308 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// Per-channel means of the pixels, accumulated in `f64`.
///
/// Averages over `pixels.len()`. An image without pixels gives `[0.0; 3]`. A NaN or infinite
/// value makes its channel's mean NaN or infinite.
pub fn rgb_image_stats(a: &RgbImage) -> [f64; 3] {
    if a.pixels.is_empty() {
        return [0.0; 3];
    }
    let mut sum = [0.0f64; 3];
    for p in &a.pixels {
        for (s, &v) in sum.iter_mut().zip(p) {
            *s += f64::from(v);
        }
    }
    let n = a.pixels.len() as f64;
    sum.map(|s| s / n)
}

/// True if any component of any pixel is NaN or infinite.
pub fn has_non_finite(img: &RgbImage) -> bool {
    img.pixels.iter().flatten().any(|v| !v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A fresh empty directory under the system temporary directory, removed on drop.
    struct TestDir(PathBuf);

    impl TestDir {
        fn new(name: &str) -> TestDir {
            static N: AtomicU64 = AtomicU64::new(0);
            let dir = std::env::temp_dir().join(format!(
                "caustica-imageio-{name}-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let _ = fs::remove_dir_all(&dir);
            fs::create_dir_all(&dir).unwrap();
            TestDir(dir)
        }

        fn path(&self, name: &str) -> PathBuf {
            self.0.join(name)
        }

        fn entries(&self) -> Vec<String> {
            let mut names: Vec<String> = fs::read_dir(&self.0)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            names.sort();
            names
        }
    }

    impl Drop for TestDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    /// Deterministic pseudo-random numbers (xorshift64*).
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }

        fn unit(&mut self) -> f32 {
            (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// An image whose every component is distinct, so that any transposition or flip shows.
    fn distinct_image(width: usize, height: usize) -> RgbImage {
        let pixels = (0..width * height)
            .map(|i| {
                let v = i as f32;
                [v + 0.25, -(v + 0.5), v * 1000.0 + 0.125]
            })
            .collect();
        RgbImage {
            width,
            height,
            pixels,
        }
    }

    fn unit_image(width: usize, height: usize, seed: u64) -> RgbImage {
        let mut rng = Rng(seed);
        let pixels = (0..width * height)
            .map(|_| [rng.unit(), rng.unit(), rng.unit()])
            .collect();
        RgbImage {
            width,
            height,
            pixels,
        }
    }

    fn decode(bytes: &[u8], ext: &str) -> LoadedImage {
        match decode_image(bytes, ext) {
            Ok(img) => img,
            Err(e) => panic!("decoding {ext} failed: {e}"),
        }
    }

    fn assert_bits_equal(a: &RgbImage, b: &RgbImage) {
        assert_eq!((a.width, a.height), (b.width, b.height));
        assert_eq!(a.pixels.len(), b.pixels.len());
        for (i, (p, q)) in a.pixels.iter().zip(&b.pixels).enumerate() {
            assert_eq!(p.map(f32::to_bits), q.map(f32::to_bits), "pixel {i}");
        }
    }

    /// Decoding must fail or succeed, but never through the panic fallback.
    fn assert_no_panic(bytes: &[u8], ext: &str) -> Result<LoadedImage, ImageError> {
        let result = decode_image(bytes, ext);
        if let Err(e) = &result {
            assert!(
                !e.message.contains(PANIC_MESSAGE),
                "{ext} decoder panicked on {} bytes: {e}",
                bytes.len()
            );
            assert!(!e.message.is_empty());
        }
        result
    }

    fn png_bytes(
        width: u32,
        height: u32,
        color: png::ColorType,
        depth: png::BitDepth,
        data: &[u8],
        setup: impl FnOnce(&mut png::Encoder<'_, &mut Vec<u8>>),
    ) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut out, width, height);
            encoder.set_color(color);
            encoder.set_depth(depth);
            setup(&mut encoder);
            let mut writer = encoder.write_header().unwrap();
            writer.write_image_data(data).unwrap();
            writer.finish().unwrap();
        }
        out
    }

    type ExrChannels = exr::prelude::AnyChannels<exr::prelude::FlatSamples>;

    fn exr_channels(list: Vec<(&str, exr::prelude::FlatSamples)>) -> ExrChannels {
        let list = list
            .into_iter()
            .map(|(name, samples)| exr::prelude::AnyChannel::new(name, samples))
            .collect();
        exr::prelude::AnyChannels::sort(list)
    }

    fn exr_layer(
        width: usize,
        height: usize,
        channels: ExrChannels,
        name: Option<&str>,
        position: (i32, i32),
    ) -> exr::prelude::Layer<ExrChannels> {
        let attributes = exr::prelude::LayerAttributes {
            layer_name: name.map(exr::prelude::Text::from),
            layer_position: exr::prelude::Vec2(position.0, position.1),
            ..Default::default()
        };
        exr::prelude::Layer::new(
            (width, height),
            attributes,
            exr::prelude::Encoding::UNCOMPRESSED,
            channels,
        )
    }

    fn exr_bytes_from_layers(layers: Vec<exr::prelude::Layer<ExrChannels>>) -> Vec<u8> {
        use exr::prelude::WritableImage;
        let bounds = exr::prelude::IntegerBounds::from_dimensions(layers[0].size);
        let image = exr::prelude::Image::from_layers(
            exr::prelude::ImageAttributes::new(bounds),
            exr::prelude::SmallVec::<[_; 2]>::from_vec(layers),
        );
        let mut out = Cursor::new(Vec::new());
        image.write().to_buffered(&mut out).unwrap();
        out.into_inner()
    }

    fn exr_bytes(layer: exr::prelude::Layer<ExrChannels>) -> Vec<u8> {
        exr_bytes_from_layers(vec![layer])
    }

    fn halfs(values: &[f32]) -> exr::prelude::FlatSamples {
        exr::prelude::FlatSamples::F16(
            values
                .iter()
                .map(|&v| exr::prelude::f16::from_f32(v))
                .collect(),
        )
    }

    // ---- sRGB transfer functions ----

    #[test]
    fn srgb_transfer_functions() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((linear_to_srgb(1.0) - 1.0).abs() < 1e-6);
        assert_eq!(srgb_to_linear(0.04045), 0.04045 / 12.92);
        assert_eq!(linear_to_srgb(0.0031308), 12.92 * 0.0031308);
        // The two branches meet at the boundary.
        assert!((linear_to_srgb(0.003_130_81) - 0.04045).abs() < 1e-6);
        assert!((srgb_to_linear(0.040_451) - 0.0031308).abs() < 1e-6);
        assert!((linear_to_srgb(0.5) - 0.735_356_6).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.214_041_14).abs() < 1e-6);
        for i in 0..=1000 {
            let v = i as f32 / 1000.0;
            assert!((srgb_to_linear(linear_to_srgb(v)) - v).abs() < 1e-5, "{v}");
            assert!((linear_to_srgb(srgb_to_linear(v)) - v).abs() < 1e-5, "{v}");
        }
    }

    // ---- format_for_path ----

    #[test]
    fn format_for_path_cases() {
        let f = |p: &str| format_for_path(Path::new(p));
        assert_eq!(f("a.exr").unwrap(), ImageFormat::Exr);
        assert_eq!(f("A.EXR").unwrap(), ImageFormat::Exr);
        assert_eq!(f("dir.png/x.Pfm").unwrap(), ImageFormat::Pfm);
        assert_eq!(f("/tmp/render.final.PnG").unwrap(), ImageFormat::Png);
        assert_eq!(f("out.tar.exr").unwrap(), ImageFormat::Exr);
        for bad in ["a.jpg", "a.hdr", "a.exr.bak", "noext", ".exr", "a."] {
            let e = f(bad).unwrap_err();
            assert!(e.message.contains(".exr, .pfm, .png"), "{bad}: {e}");
            assert!(e.message.contains(bad), "{bad}: {e}");
        }
        assert!(f("a.jpg").unwrap_err().message.contains("'.jpg'"));
    }

    // ---- EXR ----

    #[test]
    fn exr_round_trip_is_exact() {
        for (w, h) in [(1, 1), (3, 2), (2, 3), (17, 33)] {
            let mut img = distinct_image(w, h);
            img.pixels[0] = [f32::INFINITY, f32::MIN_POSITIVE / 4.0, f32::MAX];
            let bytes = encode_image(ImageFormat::Exr, &img).unwrap();
            let loaded = decode(&bytes, "exr");
            assert!(!loaded.eight_bit);
            assert_eq!(loaded.image, img);
        }
    }

    #[test]
    fn exr_streamed_to_its_file_in_groups_of_blocks_reads_back_exactly() {
        // On one thread the file goes out 4 blocks at a time: 200 lines are 13 blocks, so
        // four groups, the last of one short block; the offset table is filled in last.
        let dir = TestDir::new("exr-stream");
        let path = dir.path("streamed.exr");
        let (w, h) = (37, 200);
        let mut img = distinct_image(w, h);
        // Smooth rows above, noisy ones below (blocks of very different sizes).
        for (i, p) in img.pixels.iter_mut().enumerate() {
            let n = (i as u32).wrapping_mul(2_654_435_761) >> 8;
            *p = if i / w < 100 {
                [(i % w) as f32, 1.0, 2.0]
            } else {
                [n as f32 * 1.37e-3, n as f32, -(n as f32)]
            };
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| write_image(&path, &img)).unwrap();
        let bytes = fs::read(&path).unwrap();
        assert_eq!(bytes, encode_image(ImageFormat::Exr, &img).unwrap());
        assert_eq!(read_image(&path).unwrap().image, img);
        assert_eq!(dir.entries(), ["streamed.exr"]);
    }

    #[test]
    fn exr_blocks_are_compressed_where_that_is_smaller() {
        // A smooth image compresses far below its raw 12 bytes a pixel; every block,
        // including the short last one (40 = 2 × 16 + 8 lines), reads back exactly.
        let (w, h) = (64, 40);
        let img = RgbImage {
            width: w,
            height: h,
            pixels: (0..w * h)
                .map(|i| [(i % w) as f32 * 0.25, (i / w) as f32, 1.0])
                .collect(),
        };
        let bytes = encode_image(ImageFormat::Exr, &img).unwrap();
        assert!(bytes.len() < w * h * 12 / 4, "{} bytes", bytes.len());
        assert_eq!(decode(&bytes, "exr").image, img);
    }

    #[test]
    fn exr_keeps_nan_bits() {
        let mut img = distinct_image(2, 2);
        img.pixels[3] = [f32::NAN, -f32::NAN, f32::NEG_INFINITY];
        let bytes = encode_image(ImageFormat::Exr, &img).unwrap();
        assert_bits_equal(&decode(&bytes, "exr").image, &img);
    }

    #[test]
    fn exr_written_channels_are_float_rgb_zip() {
        let img = distinct_image(4, 3);
        let bytes = encode_image(ImageFormat::Exr, &img).unwrap();
        let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(&bytes), true).unwrap();
        assert_eq!(meta.headers.len(), 1);
        let header = &meta.headers[0];
        assert_eq!(header.compression, exr::prelude::Compression::ZIP16);
        let names: Vec<String> = header
            .channels
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        assert_eq!(names, ["B", "G", "R"]);
        for c in &header.channels.list {
            assert_eq!(c.sample_type, exr::prelude::SampleType::F32);
        }
    }

    #[test]
    fn exr_reads_half_rgba_dropping_alpha_with_offset_data_window() {
        let (w, h) = (3, 2);
        let r = [0.5, 1.0, 2.0, -1.0, 0.25, 8.0];
        let g = [0.0, 0.125, 4.0, 16.0, 0.75, 1.5];
        let b = [3.0, 5.0, 7.0, 9.0, 11.0, 13.0];
        let a = [1.0; 6];
        let layer = exr_layer(
            w,
            h,
            exr_channels(vec![
                ("R", halfs(&r)),
                ("G", halfs(&g)),
                ("B", halfs(&b)),
                ("A", halfs(&a)),
            ]),
            None,
            (5, -3),
        );
        let loaded = decode(&exr_bytes(layer), "EXR");
        assert!(!loaded.eight_bit);
        assert_eq!((loaded.image.width, loaded.image.height), (w, h));
        for i in 0..w * h {
            assert_eq!(loaded.image.pixels[i], [r[i], g[i], b[i]], "pixel {i}");
        }
    }

    #[test]
    fn exr_reads_uint_rgb() {
        use exr::prelude::FlatSamples;
        let layer = exr_layer(
            2,
            1,
            exr_channels(vec![
                ("R", FlatSamples::U32(vec![1, 2])),
                ("G", FlatSamples::U32(vec![3, 4])),
                ("B", FlatSamples::U32(vec![5, 70000])),
            ]),
            None,
            (0, 0),
        );
        let loaded = decode(&exr_bytes(layer), "exr");
        assert_eq!(
            loaded.image.pixels,
            vec![[1.0, 3.0, 5.0], [2.0, 4.0, 70000.0]]
        );
    }

    #[test]
    fn exr_reads_luminance_and_single_channels() {
        use exr::prelude::FlatSamples;
        let y = [0.5, 0.25, 4.0, 1.0];
        let layer = exr_layer(2, 2, exr_channels(vec![("Y", halfs(&y))]), None, (0, 0));
        let loaded = decode(&exr_bytes(layer), "exr");
        let expected: Vec<[f32; 3]> = y.iter().map(|&v| [v; 3]).collect();
        assert_eq!(loaded.image.pixels, expected);

        // Y wins over other channels when there is no RGB.
        let layer = exr_layer(
            2,
            2,
            exr_channels(vec![
                ("Y", FlatSamples::F32(y.to_vec())),
                ("A", FlatSamples::F32(vec![9.0; 4])),
            ]),
            None,
            (0, 0),
        );
        assert_eq!(decode(&exr_bytes(layer), "exr").image.pixels, expected);

        let layer = exr_layer(
            2,
            2,
            exr_channels(vec![("Z", FlatSamples::F32(y.to_vec()))]),
            None,
            (0, 0),
        );
        assert_eq!(decode(&exr_bytes(layer), "exr").image.pixels, expected);

        let layer = exr_layer(
            1,
            1,
            exr_channels(vec![
                ("U", FlatSamples::F32(vec![1.0])),
                ("V", FlatSamples::F32(vec![2.0])),
            ]),
            None,
            (0, 0),
        );
        let e = decode_image(&exr_bytes(layer), "exr").unwrap_err();
        assert!(e.message.contains("U, V"), "{e}");
    }

    #[test]
    fn exr_multi_part_picks_the_rgb_part() {
        use exr::prelude::FlatSamples;
        let depth = exr_layer(
            2,
            1,
            exr_channels(vec![("Z", FlatSamples::F32(vec![7.0, 8.0]))]),
            Some("depth"),
            (0, 0),
        );
        let beauty = exr_layer(
            2,
            1,
            exr_channels(vec![
                ("R", FlatSamples::F32(vec![1.0, 2.0])),
                ("G", FlatSamples::F32(vec![3.0, 4.0])),
                ("B", FlatSamples::F32(vec![5.0, 6.0])),
            ]),
            Some("beauty"),
            (0, 0),
        );
        let loaded = decode(&exr_bytes_from_layers(vec![depth, beauty]), "exr");
        assert_eq!(loaded.image.pixels, vec![[1.0, 3.0, 5.0], [2.0, 4.0, 6.0]]);
    }

    #[test]
    fn exr_with_forged_huge_data_window_is_refused() {
        use exr::prelude::FlatSamples;
        let layer = exr_layer(
            2,
            2,
            exr_channels(vec![("Y", FlatSamples::F32(vec![1.0; 4]))]),
            None,
            (0, 0),
        );
        let mut bytes = exr_bytes(layer);
        let key = b"dataWindow\0box2i\0";
        let at = bytes
            .windows(key.len())
            .position(|w| w == key)
            .expect("dataWindow attribute")
            + key.len()
            + 4;
        bytes[at + 8..at + 12].copy_from_slice(&200_000i32.to_le_bytes());
        bytes[at + 12..at + 16].copy_from_slice(&200_000i32.to_le_bytes());
        let e = assert_no_panic(&bytes, "exr").unwrap_err();
        assert!(
            e.message.contains("OpenEXR") && e.message.contains("larger than"),
            "{e}"
        );
    }

    // ---- PFM ----

    #[test]
    fn pfm_round_trip_is_exact_and_keeps_orientation() {
        for (w, h) in [(1, 1), (3, 2), (2, 3), (5, 7)] {
            let img = distinct_image(w, h);
            let bytes = encode_image(ImageFormat::Pfm, &img).unwrap();
            let loaded = decode(&bytes, "pfm");
            assert!(!loaded.eight_bit);
            assert_eq!(loaded.image, img);
            assert_eq!(loaded.image.pixels[0], [0.25, -0.5, 0.125]);
        }
    }

    #[test]
    fn pfm_layout_is_bottom_row_first_little_endian() {
        let img = distinct_image(3, 2);
        let bytes = encode_image(ImageFormat::Pfm, &img).unwrap();
        let header = b"PF\n3 2\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), header.len() + 3 * 2 * 12);
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        // The first stored pixel is the bottom-left one: index 3 in top-first order.
        assert_eq!(first, img.pixels[3][0]);
        let last = f32::from_le_bytes(bytes[bytes.len() - 4..].try_into().unwrap());
        assert_eq!(last, img.pixels[2][2]);
    }

    #[test]
    fn pfm_keeps_nan_bits() {
        let mut img = distinct_image(3, 2);
        img.pixels[1] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
        let bytes = encode_image(ImageFormat::Pfm, &img).unwrap();
        assert_bits_equal(&decode(&bytes, "pfm").image, &img);
    }

    fn pfm_file(header: &str, values: &[f32], big_endian: bool) -> Vec<u8> {
        let mut out = header.as_bytes().to_vec();
        for v in values {
            if big_endian {
                out.extend_from_slice(&v.to_be_bytes());
            } else {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    #[test]
    fn pfm_reads_greyscale() {
        // 2x2, bottom row stored first.
        let bytes = pfm_file("Pf\n2 2\n-1.0\n", &[1.0, 2.0, 3.0, 4.0], false);
        let loaded = decode(&bytes, "pfm");
        assert_eq!(
            loaded.image.pixels,
            vec![[3.0; 3], [4.0; 3], [1.0; 3], [2.0; 3]]
        );
    }

    #[test]
    fn pfm_reads_big_endian_and_applies_scale() {
        let values = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let loaded = decode(&pfm_file("PF\n2 1\n1.0\n", &values, true), "pfm");
        assert_eq!(loaded.image.pixels, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        let loaded = decode(&pfm_file("PF\n2 1\n2.5\n", &values, true), "pfm");
        assert_eq!(
            loaded.image.pixels,
            vec![[2.5, 5.0, 7.5], [10.0, 12.5, 15.0]]
        );
        let loaded = decode(&pfm_file("PF\n2 1\n-0.5\n", &values, false), "pfm");
        assert_eq!(loaded.image.pixels, vec![[0.5, 1.0, 1.5], [2.0, 2.5, 3.0]]);
    }

    #[test]
    fn pfm_tolerates_header_whitespace_and_comments() {
        let values = [1.0, 2.0, 3.0];
        for header in [
            "PF 1 1 -1.0\n",
            "  PF\r\n1\t1\r\n-1\r\n",
            "PF\n# made by hand\n1   1\n\n-1.000000 ",
            "PF\n1\n1\n-1e0\t",
        ] {
            let loaded = decode(&pfm_file(header, &values, false), "pfm");
            assert_eq!(loaded.image.pixels, vec![[1.0, 2.0, 3.0]], "{header:?}");
        }
        // Trailing bytes after the raster are ignored.
        let mut bytes = pfm_file("PF\n1 1\n-1.0\n", &values, false);
        bytes.extend_from_slice(b"trailing");
        assert_eq!(decode(&bytes, "pfm").image.pixels, vec![[1.0, 2.0, 3.0]]);
    }

    #[test]
    fn pfm_rejects_bad_headers_and_short_data() {
        let three = [1.0, 2.0, 3.0];
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (pfm_file("PF\n2 1\n-1.0\n", &three, false), "truncated"),
            (b"PF\n1 1\n-1.0\n".to_vec(), "truncated"),
            (b"PF\n1 1\n-1.0".to_vec(), "header ends"),
            (b"PF\n1 1\n".to_vec(), "header ends"),
            (b"PF".to_vec(), "header ends"),
            (pfm_file("P6\n1 1\n-1.0\n", &three, false), "not a PFM"),
            (pfm_file("PF\n0 1\n-1.0\n", &three, false), "zero"),
            (pfm_file("PF\n-1 1\n-1.0\n", &three, false), "width"),
            (pfm_file("PF\n1 x\n-1.0\n", &three, false), "height"),
            (pfm_file("PF\n1 1\nabc\n", &three, false), "scale"),
            (pfm_file("PF\n1 1\n0.0\n", &three, false), "scale"),
            (pfm_file("PF\n1 1\nnan\n", &three, false), "scale"),
            (pfm_file("PF\n1 1\ninf\n", &three, false), "scale"),
            (
                pfm_file("PF\n99999999999999999999999 1\n-1.0\n", &three, false),
                "too large",
            ),
            (
                pfm_file("PF\n4294967296 4294967296\n-1.0\n", &three, false),
                "larger than",
            ),
            (
                pfm_file("PF\n100000 100000\n-1.0\n", &three, false),
                "larger than",
            ),
            (
                pfm_file("PF\n10000 10000\n-1.0\n", &three, false),
                "truncated",
            ),
        ];
        for (bytes, needle) in cases {
            let e = assert_no_panic(&bytes, "pfm").unwrap_err();
            assert!(e.message.contains("PFM"), "{e}");
            assert!(
                e.message.contains(needle),
                "{:?}: {e}",
                String::from_utf8_lossy(&bytes)
            );
        }
    }

    // ---- PNG ----

    #[test]
    fn png_encodes_known_bytes() {
        let values = [
            (0.5, 188),
            (0.0, 0),
            (1.0, 255),
            (2.0, 255),
            (-1.0, 0),
            (f32::NAN, 0),
            (f32::INFINITY, 255),
            (f32::NEG_INFINITY, 0),
            // 12.92 * 0.0031308 * 255 = 10.31, on both sides of the branch point.
            (0.0031308, 10),
            (0.003_130_7, 10),
            (0.003_131, 10),
            (0.002, 7),
            (0.214_041_14, 128),
        ];
        let img = RgbImage {
            width: values.len(),
            height: 1,
            pixels: values.iter().map(|&(v, _)| [v, 0.0, 1.0]).collect(),
        };
        let loaded = decode(&encode_image(ImageFormat::Png, &img).unwrap(), "png");
        assert!(loaded.eight_bit);
        for (p, &(v, byte)) in loaded.image.pixels.iter().zip(&values) {
            assert_eq!((p[0] * 255.0).round() as u8, byte, "linear {v}");
            assert_eq!(p[1], 0.0);
            assert_eq!(p[2], 1.0);
        }
        assert_eq!(linear_to_srgb_byte(0.5), 188);
    }

    #[test]
    fn png_round_trip_within_quantisation() {
        for (w, h) in [(1, 1), (3, 2), (31, 17)] {
            let img = unit_image(w, h, 42 + w as u64);
            let loaded = decode(&encode_image(ImageFormat::Png, &img).unwrap(), "png");
            assert!(loaded.eight_bit);
            assert_eq!((loaded.image.width, loaded.image.height), (w, h));
            for (p, q) in img.pixels.iter().zip(&loaded.image.pixels) {
                for c in 0..3 {
                    // In the encoded domain the error is at most half a step.
                    let encoded = linear_to_srgb(p[c]);
                    assert!((q[c] - encoded).abs() <= 0.5 / 255.0 + 1e-6);
                    // Decoded to linear it is at most about 1.14/255 (just below white, where
                    // the sRGB curve is steepest), and within 1/255 for values up to 0.8.
                    let linear = srgb_to_linear(q[c]);
                    let bound = if p[c] <= 0.8 { 1.0 } else { 1.2 };
                    assert!(
                        (linear - p[c]).abs() <= bound / 255.0,
                        "{} -> {linear}",
                        p[c]
                    );
                }
            }
        }
    }

    #[test]
    fn png_reads_sixteen_bit() {
        let data: Vec<u8> = [0u16, 1, 32768, 65535, 12345, 54321]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let bytes = png_bytes(
            2,
            1,
            png::ColorType::Rgb,
            png::BitDepth::Sixteen,
            &data,
            |_| {},
        );
        let loaded = decode(&bytes, "png");
        assert!(!loaded.eight_bit);
        let s = |v: u16| f32::from(v) / 65535.0;
        assert_eq!(
            loaded.image.pixels,
            vec![[s(0), s(1), s(32768)], [s(65535), s(12345), s(54321)]]
        );

        // 16-bit grey + alpha: alpha dropped, grey replicated.
        let data: Vec<u8> = [1000u16, 7, 60000, 9]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let bytes = png_bytes(
            1,
            2,
            png::ColorType::GrayscaleAlpha,
            png::BitDepth::Sixteen,
            &data,
            |_| {},
        );
        let loaded = decode(&bytes, "png");
        assert!(!loaded.eight_bit);
        assert_eq!(loaded.image.pixels, vec![[s(1000); 3], [s(60000); 3]]);

        // 16-bit RGBA.
        let data: Vec<u8> = [1u16, 2, 3, 4]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        let bytes = png_bytes(
            1,
            1,
            png::ColorType::Rgba,
            png::BitDepth::Sixteen,
            &data,
            |_| {},
        );
        assert_eq!(decode(&bytes, "png").image.pixels, vec![[s(1), s(2), s(3)]]);
    }

    #[test]
    fn png_reads_eight_bit_colour_types() {
        let b = |v: u8| f32::from(v) / 255.0;
        let grey = png_bytes(
            2,
            1,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[10, 200],
            |_| {},
        );
        let loaded = decode(&grey, "png");
        assert!(loaded.eight_bit);
        assert_eq!(loaded.image.pixels, vec![[b(10); 3], [b(200); 3]]);

        let grey_alpha = png_bytes(
            1,
            1,
            png::ColorType::GrayscaleAlpha,
            png::BitDepth::Eight,
            &[77, 0],
            |_| {},
        );
        assert_eq!(decode(&grey_alpha, "png").image.pixels, vec![[b(77); 3]]);

        let rgba = png_bytes(
            2,
            1,
            png::ColorType::Rgba,
            png::BitDepth::Eight,
            &[1, 2, 3, 0, 4, 5, 6, 255],
            |_| {},
        );
        assert_eq!(
            decode(&rgba, "png").image.pixels,
            vec![[b(1), b(2), b(3)], [b(4), b(5), b(6)]]
        );

        let palette = png_bytes(
            3,
            1,
            png::ColorType::Indexed,
            png::BitDepth::Eight,
            &[2, 0, 1],
            |e| {
                e.set_palette(vec![10, 20, 30, 40, 50, 60, 70, 80, 90]);
                e.set_trns(vec![255, 0, 128]);
            },
        );
        let loaded = decode(&palette, "png");
        assert!(loaded.eight_bit);
        assert_eq!(
            loaded.image.pixels,
            vec![
                [b(70), b(80), b(90)],
                [b(10), b(20), b(30)],
                [b(40), b(50), b(60)]
            ]
        );

        // 1-bit grey expands to 0 and 255.
        let one_bit = png_bytes(
            8,
            1,
            png::ColorType::Grayscale,
            png::BitDepth::One,
            &[0b1010_0000],
            |_| {},
        );
        let loaded = decode(&one_bit, "png");
        assert!(loaded.eight_bit);
        let firsts: Vec<f32> = loaded.image.pixels.iter().map(|p| p[0]).collect();
        assert_eq!(firsts, [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn png_reads_interlaced() {
        let img = unit_image(9, 7, 5);
        let data: Vec<u8> = img
            .pixels
            .iter()
            .flat_map(|p| p.map(|v| (v * 255.0) as u8))
            .collect();
        let plain = png_bytes(
            9,
            7,
            png::ColorType::Rgb,
            png::BitDepth::Eight,
            &data,
            |_| {},
        );
        let expected = decode(&plain, "png");
        // The png crate's encoder does not interlace, so build the file by hand.
        let interlaced = interlace_rgb8(9, 7, &data);
        assert_eq!(decode(&interlaced, "png"), expected);
    }

    /// CRC-32 as PNG chunks use it.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    }

    fn ihdr(width: u32, height: u32, depth: u8, color: u8, interlace: u8) -> Vec<u8> {
        let mut d = Vec::new();
        d.extend_from_slice(&width.to_be_bytes());
        d.extend_from_slice(&height.to_be_bytes());
        d.extend_from_slice(&[depth, color, 0, 0, interlace]);
        d
    }

    /// A stored-deflate zlib stream (no compression), enough for tests.
    fn zlib_stored(data: &[u8]) -> Vec<u8> {
        let mut out = vec![0x78, 0x01];
        let mut blocks = data.chunks(65535).peekable();
        if blocks.peek().is_none() {
            out.extend_from_slice(&[1, 0, 0, 0xff, 0xff]);
        }
        while let Some(block) = blocks.next() {
            out.push(u8::from(blocks.peek().is_none()));
            let len = block.len() as u16;
            out.extend_from_slice(&len.to_le_bytes());
            out.extend_from_slice(&(!len).to_le_bytes());
            out.extend_from_slice(block);
        }
        let (mut a, mut b) = (1u32, 0u32);
        for &x in data {
            a = (a + u32::from(x)) % 65521;
            b = (b + a) % 65521;
        }
        out.extend_from_slice(&((b << 16) | a).to_be_bytes());
        out
    }

    /// Encodes 8-bit RGB as an Adam7-interlaced PNG with filter type 0 on every line.
    fn interlace_rgb8(width: usize, height: usize, data: &[u8]) -> Vec<u8> {
        const PASSES: [(usize, usize, usize, usize); 7] = [
            (0, 0, 8, 8),
            (4, 0, 8, 8),
            (0, 4, 4, 8),
            (2, 0, 4, 4),
            (0, 2, 2, 4),
            (1, 0, 2, 2),
            (0, 1, 1, 2),
        ];
        let mut raw = Vec::new();
        for (x0, y0, dx, dy) in PASSES {
            if x0 >= width || y0 >= height {
                continue;
            }
            for y in (y0..height).step_by(dy) {
                raw.push(0);
                for x in (x0..width).step_by(dx) {
                    raw.extend_from_slice(&data[(y * width + x) * 3..][..3]);
                }
            }
        }
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        chunk(
            &mut out,
            b"IHDR",
            &ihdr(width as u32, height as u32, 8, 2, 1),
        );
        chunk(&mut out, b"IDAT", &zlib_stored(&raw));
        chunk(&mut out, b"IEND", &[]);
        out
    }

    #[test]
    fn png_with_forged_huge_header_is_refused() {
        for (w, h) in [
            (0x7fff_ffff, 0x7fff_ffff),
            (100_000, 100_000),
            (20_000, 20_000),
        ] {
            let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
            chunk(&mut bytes, b"IHDR", &ihdr(w, h, 16, 6, 0));
            chunk(&mut bytes, b"IDAT", &zlib_stored(&[0, 1, 2, 3]));
            chunk(&mut bytes, b"IEND", &[]);
            let e = assert_no_panic(&bytes, "png").unwrap_err();
            assert!(e.message.contains("PNG"), "{e}");
        }
    }

    // ---- JPEG, TGA, HDR ----

    #[test]
    fn tga_jpeg_hdr_read_via_image_crate() {
        use image::ImageEncoder;
        let data: Vec<u8> = vec![10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120];
        let mut tga = Vec::new();
        image::codecs::tga::TgaEncoder::new(&mut tga)
            .write_image(&data, 2, 2, image::ExtendedColorType::Rgb8)
            .unwrap();
        let loaded = decode(&tga, "tga");
        assert!(loaded.eight_bit);
        let expected: Vec<[f32; 3]> = data
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]].map(|v| f32::from(v) / 255.0))
            .collect();
        assert_eq!(loaded.image.pixels, expected);

        let flat = vec![128u8; 8 * 8 * 3];
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .write_image(&flat, 8, 8, image::ExtendedColorType::Rgb8)
            .unwrap();
        for ext in ["jpg", "JPEG", ".jpeg"] {
            let loaded = decode(&jpeg, ext);
            assert!(loaded.eight_bit);
            assert_eq!((loaded.image.width, loaded.image.height), (8, 8));
            for p in &loaded.image.pixels {
                for v in p {
                    assert!((v * 255.0 - 128.0).abs() <= 2.0, "{v}");
                }
            }
        }

        let values = [[0.5f32, 1.0, 2.0], [0.25, 4.0, 8.0]];
        let mut hdr = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut hdr)
            .encode(&values.map(image::Rgb), 1, 2)
            .unwrap();
        let loaded = decode(&hdr, "hdr");
        assert!(!loaded.eight_bit);
        assert_eq!(loaded.image.width, 1);
        assert_eq!(loaded.image.height, 2);
        // RGBE shares one exponent per pixel: 8 bits of mantissa relative to the largest.
        for (p, q) in loaded.image.pixels.iter().zip(&values) {
            let max = q.iter().cloned().fold(0.0, f32::max);
            for c in 0..3 {
                assert!((p[c] - q[c]).abs() <= max / 128.0, "{p:?} vs {q:?}");
            }
        }
    }

    // ---- malformed input ----

    fn valid_samples() -> Vec<(&'static str, Vec<u8>)> {
        use image::ImageEncoder;
        let img = unit_image(7, 5, 99);
        let mut samples = vec![
            ("exr", encode_image(ImageFormat::Exr, &img).unwrap()),
            ("pfm", encode_image(ImageFormat::Pfm, &img).unwrap()),
            ("png", encode_image(ImageFormat::Png, &img).unwrap()),
        ];
        let y: Vec<f32> = (0..35).map(|i| i as f32).collect();
        samples.push((
            "exr",
            exr_bytes(exr_layer(
                7,
                5,
                exr_channels(vec![("Y", halfs(&y))]),
                None,
                (2, 3),
            )),
        ));
        let bytes: Vec<u8> = (0..7 * 5 * 3).map(|i| (i * 7) as u8).collect();
        let mut tga = Vec::new();
        image::codecs::tga::TgaEncoder::new(&mut tga)
            .write_image(&bytes, 7, 5, image::ExtendedColorType::Rgb8)
            .unwrap();
        samples.push(("tga", tga));
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new(&mut jpeg)
            .write_image(&bytes, 7, 5, image::ExtendedColorType::Rgb8)
            .unwrap();
        samples.push(("jpg", jpeg));
        let mut hdr = Vec::new();
        let rgb: Vec<image::Rgb<f32>> = img.pixels.iter().map(|&p| image::Rgb(p)).collect();
        image::codecs::hdr::HdrEncoder::new(&mut hdr)
            .encode(&rgb, 7, 5)
            .unwrap();
        samples.push(("hdr", hdr));
        samples
    }

    const ALL_EXTENSIONS: [&str; 7] = ["exr", "pfm", "png", "jpg", "jpeg", "tga", "hdr"];

    #[test]
    fn empty_and_garbage_inputs_are_errors() {
        let mut rng = Rng(7);
        let garbage: Vec<u8> = (0..4096).map(|_| rng.next_u64() as u8).collect();
        for ext in ALL_EXTENSIONS {
            let e = assert_no_panic(&[], ext).unwrap_err();
            assert!(e.message.contains("empty"), "{ext}: {e}");
            for len in [1, 2, 3, 4, 8, 17, 100, 4096] {
                assert!(
                    assert_no_panic(&garbage[..len], ext).is_err(),
                    "{ext} {len}"
                );
            }
            assert!(assert_no_panic(b"hello world\n", ext).is_err(), "{ext}");
            assert!(assert_no_panic(&[0u8; 1000], ext).is_err(), "{ext}");
            assert!(assert_no_panic(&[0xffu8; 1000], ext).is_err(), "{ext}");
        }
    }

    #[test]
    fn inputs_in_the_wrong_format_are_errors() {
        for (ext, bytes) in valid_samples() {
            for other in ALL_EXTENSIONS {
                let same = other == ext || (ext == "jpg" && other == "jpeg");
                let result = assert_no_panic(&bytes, other);
                assert_eq!(result.is_ok(), same, "{ext} data read as {other}");
            }
        }
    }

    #[test]
    fn truncated_inputs_never_panic() {
        for (ext, bytes) in valid_samples() {
            assert!(assert_no_panic(&bytes, ext).is_ok(), "{ext} sample");
            for len in 0..bytes.len() {
                let result = assert_no_panic(&bytes[..len], ext);
                if ext == "pfm" || ext == "exr" {
                    assert!(
                        result.is_err(),
                        "{ext} truncated to {len} bytes was accepted"
                    );
                }
            }
        }
    }

    #[test]
    fn corrupted_inputs_never_panic() {
        let mut rng = Rng(0x1234_5678);
        for (ext, bytes) in valid_samples() {
            for _ in 0..400 {
                let mut corrupt = bytes.clone();
                for _ in 0..1 + rng.below(4) {
                    let i = rng.below(corrupt.len());
                    corrupt[i] = match rng.below(3) {
                        0 => rng.next_u64() as u8,
                        1 => corrupt[i] ^ (1 << rng.below(8)),
                        _ => 0xff,
                    };
                }
                let _ = assert_no_panic(&corrupt, ext);
            }
        }
    }

    #[test]
    fn decode_image_checks_the_extension() {
        let e = decode_image(b"BM....", "bmp").unwrap_err();
        assert!(e.message.contains("'.bmp'"), "{e}");
        assert!(e
            .message
            .contains(".exr, .pfm, .png, .jpg, .jpeg, .tga, .hdr"));
        assert!(decode_image(b"x", "").is_err());
        let img = distinct_image(2, 2);
        let bytes = encode_image(ImageFormat::Pfm, &img).unwrap();
        for ext in ["pfm", "PFM", ".pfm", ".Pfm"] {
            assert_eq!(decode(&bytes, ext).image, img);
        }
    }

    // ---- files ----

    #[test]
    fn write_and_read_files_in_every_format() {
        let dir = TestDir::new("formats");
        let img = distinct_image(3, 2);
        for name in ["a.exr", "b.PFM", "c.png"] {
            let path = dir.path(name);
            write_image(&path, &img).unwrap();
            let loaded = read_image(&path).unwrap();
            assert_eq!((loaded.image.width, loaded.image.height), (3, 2));
            if !name.ends_with("png") {
                assert_eq!(loaded.image, img);
            }
        }
        assert_eq!(dir.entries(), ["a.exr", "b.PFM", "c.png"]);
    }

    #[test]
    fn read_errors_name_the_file() {
        let dir = TestDir::new("read-errors");
        let missing = dir.path("missing.exr");
        let e = read_image(&missing).unwrap_err();
        assert!(e.message.contains(&missing.display().to_string()), "{e}");

        let bad = dir.path("bad.png");
        fs::write(&bad, b"not a png").unwrap();
        let e = read_image(&bad).unwrap_err();
        assert!(e.message.contains(&bad.display().to_string()), "{e}");
        assert!(e.message.contains("PNG"), "{e}");

        let empty = dir.path("empty.pfm");
        fs::write(&empty, b"").unwrap();
        let e = read_image(&empty).unwrap_err();
        assert!(
            e.message.contains("empty.pfm") && e.message.contains("empty"),
            "{e}"
        );

        for name in ["image.bmp", "noext"] {
            let path = dir.path(name);
            fs::write(&path, b"data").unwrap();
            let e = read_image(&path).unwrap_err();
            assert!(e.message.contains(name), "{e}");
            assert!(e.message.contains(".hdr"), "{e}");
        }
    }

    #[test]
    fn write_into_missing_directory_fails_and_leaves_nothing() {
        let dir = TestDir::new("missing-dir");
        let path = dir.path("no/such/dir/out.exr");
        let e = write_image(&path, &distinct_image(2, 2)).unwrap_err();
        assert!(e.message.contains("out.exr"), "{e}");
        assert!(dir.entries().is_empty());
    }

    #[test]
    fn write_replaces_existing_file_without_leftovers() {
        let dir = TestDir::new("replace");
        let path = dir.path("out.pfm");
        fs::write(&path, b"old contents").unwrap();
        let img = distinct_image(3, 2);
        write_image(&path, &img).unwrap();
        assert_eq!(read_image(&path).unwrap().image, img);
        let img2 = distinct_image(2, 3);
        write_image(&path, &img2).unwrap();
        assert_eq!(read_image(&path).unwrap().image, img2);
        assert_eq!(dir.entries(), ["out.pfm"]);
    }

    #[test]
    fn failed_encode_leaves_existing_target_untouched() {
        let dir = TestDir::new("bad-encode");
        for name in ["out.exr", "out.pfm", "out.png"] {
            let path = dir.path(name);
            fs::write(&path, b"precious").unwrap();
            let bad = RgbImage {
                width: 3,
                height: 2,
                pixels: vec![[0.0; 3]; 5],
            };
            let e = write_image(&path, &bad).unwrap_err();
            assert!(e.message.contains(name) && e.message.contains("3x2"), "{e}");
            let empty = RgbImage {
                width: 0,
                height: 0,
                pixels: Vec::new(),
            };
            assert!(write_image(&path, &empty).is_err());
            let overflow = RgbImage {
                width: usize::MAX,
                height: 2,
                pixels: Vec::new(),
            };
            assert!(write_image(&path, &overflow).is_err());
            assert_eq!(fs::read(&path).unwrap(), b"precious");
        }
        assert_eq!(dir.entries(), ["out.exr", "out.pfm", "out.png"]);
    }

    #[test]
    fn failed_rename_removes_the_temporary_file() {
        let dir = TestDir::new("rename");
        // A non-empty directory at the target cannot be replaced by a file.
        let target = dir.path("taken.png");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("inside"), b"x").unwrap();
        assert!(write_image(&target, &distinct_image(2, 2)).is_err());
        assert_eq!(dir.entries(), ["taken.png"]);
        assert_eq!(fs::read(target.join("inside")).unwrap(), b"x");
    }

    #[test]
    fn unsupported_write_extension_creates_nothing() {
        let dir = TestDir::new("bad-ext");
        let e = write_image(&dir.path("out.jpg"), &distinct_image(2, 2)).unwrap_err();
        assert!(e.message.contains(".exr, .pfm, .png"), "{e}");
        assert!(dir.entries().is_empty());
    }

    #[test]
    fn encode_rejects_inconsistent_images() {
        let bad = RgbImage {
            width: 2,
            height: 2,
            pixels: vec![[0.0; 3]; 5],
        };
        for format in [ImageFormat::Exr, ImageFormat::Pfm, ImageFormat::Png] {
            let e = encode_image(format, &bad).unwrap_err();
            assert!(e.message.contains("2x2"), "{e}");
        }
    }

    // ---- statistics ----

    #[test]
    fn stats_and_non_finite() {
        let img = RgbImage {
            width: 2,
            height: 1,
            pixels: vec![[1.0, 2.0, -3.0], [3.0, 4.0, 3.0]],
        };
        assert_eq!(rgb_image_stats(&img), [2.0, 3.0, 0.0]);
        assert!(!has_non_finite(&img));
        let empty = RgbImage {
            width: 0,
            height: 0,
            pixels: Vec::new(),
        };
        assert_eq!(rgb_image_stats(&empty), [0.0; 3]);
        assert!(!has_non_finite(&empty));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut img = img.clone();
            img.pixels[1][2] = bad;
            assert!(has_non_finite(&img));
            let stats = rgb_image_stats(&img);
            assert_eq!(&stats[..2], &[2.0, 3.0]);
            assert!(!stats[2].is_finite());
        }
        // f64 accumulation: many small values do not drift.
        let many = RgbImage {
            width: 1000,
            height: 1000,
            pixels: vec![[0.1, 1e-8, 1e8]; 1_000_000],
        };
        let stats = rgb_image_stats(&many);
        assert!((stats[0] - f64::from(0.1f32)).abs() < 1e-12);
        assert!((stats[1] - f64::from(1e-8f32)).abs() < 1e-18);
        assert!((stats[2] - 1e8).abs() < 1e-4);
    }
}
