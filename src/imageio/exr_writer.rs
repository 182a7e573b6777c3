//! The OpenEXR encoder: one part, scanlines in increasing order, 32-bit float `B`, `G`, `R`
//! channels (the format's alphabetical order), ZIP compression over blocks of 16 lines.
//!
//! Written here rather than through the `exr` crate (which still reads every OpenEXR file):
//! that crate deflates each block with `miniz_oxide` at a fixed level 4, which took about
//! 2,000 instructions a pixel (1.0 G for a 700×700 render, 1.6 % of a 16-iteration SPPM
//! render of killeroo-simple), on one thread without its `rayon` feature. This encoder
//! deflates with `zlib-rs` at level 1 (zlib-ng's quick strategy) on all threads: about 600
//! instructions a pixel in all, for files 7 % larger (the low bytes of rendered floats are
//! noise that no level compresses). The layout and the predictor are the format's, and the
//! OpenEXR library reads the files (checked with pbrt-v3's `imgtool diff` against the same
//! render written as PFM: identical).

use std::io::{Seek, SeekFrom, Write};

use rayon::prelude::*;

use super::ImageView;

/// Scanlines per ZIP block (the format fixes 16 for `ZIP_COMPRESSION`).
const LINES_PER_BLOCK: usize = 16;

/// The format's code for ZIP compression of 16 scanlines.
const ZIP_COMPRESSION: u8 = 3;

/// The format's code for 32-bit float samples.
const FLOAT: i32 = 2;

/// zlib level of the blocks: 1, the fastest (see the module documentation).
const DEFLATE_LEVEL: i32 = 1;

/// The complete file for `img`, whose dimensions the caller has checked (non-zero, matching
/// its pixels).
pub(super) fn encode(img: ImageView<'_>) -> Result<Vec<u8>, String> {
    let mut out = std::io::Cursor::new(Vec::new());
    write(img, &mut out)?;
    Ok(out.into_inner())
}

/// Blocks compressed at once by [`write`], per thread: enough to keep every thread busy,
/// few enough that the blocks in flight are a small part of the image (on 2 threads, 8
/// blocks of a 700-pixel-wide image: 1.1 MB raw, against 5.9 MB for all of a 700×700 one).
const BLOCKS_PER_THREAD: usize = 4;

/// Writes the file for `img` (dimensions checked by the caller) to `out`, which must be
/// positioned at its start: the header, a zeroed offset table, then the blocks as they are
/// compressed, [`BLOCKS_PER_THREAD`] per thread at a time on all threads, and last the offset
/// table filled in (by seeking back). Only the group in flight is held in memory, not the
/// whole compressed file beside the image.
pub(super) fn write<W: Write + Seek>(img: ImageView<'_>, out: &mut W) -> Result<(), String> {
    let (width, height) = (img.width, img.height);
    let max = i32::MAX as usize;
    if width > max || height > max {
        return Err(format!(
            "image dimensions {width}x{height} exceed OpenEXR's limit of {max} per side"
        ));
    }
    let io = |e: std::io::Error| e.to_string();
    let count = height.div_ceil(LINES_PER_BLOCK);
    let head = header(width as i32, height as i32);
    out.write_all(&head).map_err(io)?;
    out.write_all(&vec![0u8; 8 * count]).map_err(io)?;
    // The offset table, filled in as the blocks go out: each is its first line, its size
    // and its bytes.
    let mut table = Vec::with_capacity(8 * count);
    let mut offset = (head.len() + 8 * count) as u64;
    let in_flight = BLOCKS_PER_THREAD * rayon::current_num_threads().max(1);
    let mut first = 0;
    while first < count {
        let last = (first + in_flight).min(count);
        let blocks: Vec<Vec<u8>> = (first..last)
            .into_par_iter()
            .map(|b| block(img, b * LINES_PER_BLOCK))
            .collect();
        for (i, b) in (first..last).zip(&blocks) {
            table.extend_from_slice(&offset.to_le_bytes());
            offset += 8 + b.len() as u64;
            out.write_all(&((i * LINES_PER_BLOCK) as i32).to_le_bytes())
                .and_then(|()| out.write_all(&(b.len() as i32).to_le_bytes()))
                .and_then(|()| out.write_all(b))
                .map_err(io)?;
        }
        first = last;
    }
    out.seek(SeekFrom::Start(head.len() as u64))
        .and_then(|_| out.write_all(&table))
        .map_err(io)
}

/// Magic number, version 2 (single-part scanlines) and the header's attributes, in the
/// alphabetical order that the OpenEXR library writes them.
fn header(width: i32, height: i32) -> Vec<u8> {
    let mut h = Vec::with_capacity(400);
    h.extend_from_slice(&[0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0]);
    let mut channels = Vec::new();
    for name in [b'B', b'G', b'R'] {
        channels.extend_from_slice(&[name, 0]);
        channels.extend_from_slice(&FLOAT.to_le_bytes());
        channels.extend_from_slice(&[0, 0, 0, 0]); // pLinear, reserved
        channels.extend_from_slice(&1i32.to_le_bytes()); // x sampling
        channels.extend_from_slice(&1i32.to_le_bytes()); // y sampling
    }
    channels.push(0);
    let window: Vec<u8> = [0, 0, width - 1, height - 1]
        .iter()
        .flat_map(|v: &i32| v.to_le_bytes())
        .collect();
    attribute(&mut h, "channels", "chlist", &channels);
    attribute(&mut h, "compression", "compression", &[ZIP_COMPRESSION]);
    attribute(&mut h, "dataWindow", "box2i", &window);
    attribute(&mut h, "displayWindow", "box2i", &window);
    attribute(&mut h, "lineOrder", "lineOrder", &[0]); // increasing y
    attribute(&mut h, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    let centre: Vec<u8> = [0f32, 0.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    attribute(&mut h, "screenWindowCenter", "v2f", &centre);
    attribute(&mut h, "screenWindowWidth", "float", &1f32.to_le_bytes());
    h.push(0); // end of the header
    h
}

fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
    for text in [name, kind] {
        out.extend_from_slice(text.as_bytes());
        out.push(0);
    }
    out.extend_from_slice(&(value.len() as i32).to_le_bytes());
    out.extend_from_slice(value);
}

/// The stored bytes of the block whose first line is `y0`: ZIP-compressed, or the raw
/// samples when compression would not make them smaller (which readers tell by the size).
fn block(img: ImageView<'_>, y0: usize) -> Vec<u8> {
    let raw = raw_lines(img, y0, (y0 + LINES_PER_BLOCK).min(img.height));
    match zlib_compress(&predicted(&raw)) {
        Some(packed) if packed.len() < raw.len() => packed,
        _ => raw,
    }
}

/// Lines `y0..y1` as the format lays them out: each line holds all of its `B` samples, then
/// its `G`, then its `R`, little-endian.
fn raw_lines(img: ImageView<'_>, y0: usize, y1: usize) -> Vec<u8> {
    let w = img.width;
    let mut raw = vec![0u8; (y1 - y0) * w * 12];
    for (y, line) in (y0..y1).zip(raw.chunks_exact_mut(w * 12)) {
        let (b, gr) = line.split_at_mut(w * 4);
        let (g, r) = gr.split_at_mut(w * 4);
        for (x, ((b, g), r)) in b
            .chunks_exact_mut(4)
            .zip(g.chunks_exact_mut(4))
            .zip(r.chunks_exact_mut(4))
            .enumerate()
        {
            let p = img.get(y * w + x);
            b.copy_from_slice(&p[2].to_le_bytes());
            g.copy_from_slice(&p[1].to_le_bytes());
            r.copy_from_slice(&p[0].to_le_bytes());
        }
    }
    raw
}

/// ZIP's two steps before deflating: the bytes at even positions followed by those at odd
/// positions, then every byte after the first replaced by its difference from the byte
/// before it, plus 128 (modulo 256).
fn predicted(raw: &[u8]) -> Vec<u8> {
    let half = raw.len().div_ceil(2);
    let mut out = vec![0u8; raw.len()];
    let (even, odd) = out.split_at_mut(half);
    for (pair, (e, o)) in raw.chunks(2).zip(even.iter_mut().zip(odd.iter_mut())) {
        *e = pair[0];
        *o = pair[1];
    }
    if raw.len() % 2 == 1 {
        even[half - 1] = raw[raw.len() - 1];
    }
    for i in (1..out.len()).rev() {
        out[i] = out[i].wrapping_sub(out[i - 1]).wrapping_add(128);
    }
    out
}

/// A zlib stream of `bytes` (None if the compressor fails, which it should not with room
/// for its bound).
fn zlib_compress(bytes: &[u8]) -> Option<Vec<u8>> {
    let mut out = vec![0u8; zlib_rs::compress_bound(bytes.len())];
    let config = zlib_rs::DeflateConfig::new(DEFLATE_LEVEL);
    let (packed, rc) = zlib_rs::compress_slice(&mut out, bytes, config);
    let len = packed.len();
    (rc == zlib_rs::ReturnCode::Ok).then(|| {
        out.truncate(len);
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_predictor_and_interleaving_are_openexrs() {
        // OpenEXR: t1 takes bytes 0, 2, 4, …, t2 bytes 1, 3, 5, …; then each byte after the
        // first becomes (b[i] − b[i−1] + 128) mod 256 of the reordered bytes.
        // Reordered: [10, 11, 13, 0, 200, 7, 255].
        let raw = [10u8, 200, 11, 7, 13, 255, 0];
        assert_eq!(predicted(&raw), [10, 129, 130, 115, 72, 191, 120]);
        assert!(predicted(&[]).is_empty());
        assert_eq!(predicted(&[5]), [5]);
    }
}
