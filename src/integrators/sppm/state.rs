//! Checkpoints: the whole state of an SPPM render in one self-describing OpenEXR file, and the
//! exact sums that let the global radius schedule's shards merge bit for bit.
//!
//! A checkpoint is a one-layer EXR (ZIP-compressed) whose header attribute `caustica` holds
//! the scalar state as JSON (format version, scene hash, settings, shard, iterations done,
//! photons and per-light tallies) and whose channels hold the per-pixel state, row-major over
//! the crop window, with a half-float `R`, `G`, `B` preview of the image so that any EXR viewer
//! shows what the render has reached:
//!
//! - per-pixel schedule: `ld.R ld.G ld.B` (Σ direct light), `radius`, `N`, `tau.R tau.G tau.B`,
//!   all 32-bit float — the values themselves, so a resume continues bit-identically;
//!   38 bytes per pixel (315 MB uncompressed at 3840 × 2160);
//! - global schedule: `sum.R.0 sum.R.1 sum.R.2` (and G, B), three 32-bit words per channel of a
//!   96-bit fixed-point sum of the iterations' estimates; 42 bytes per pixel (348 MB).
//!
//! Why fixed point: floating-point addition is not associative, so shards summed in another
//! grouping than one process's loop would differ in the last bits. Each iteration's estimate
//! is rounded once to a multiple of 2⁻⁴⁸ and summed as an integer, which is exact in any
//! order. The range is ±2⁴⁷ (1.4 · 10¹⁴) per pixel over the whole render; a sum beyond it is
//! clamped and counted with the non-finite samples.

use super::update::PixelStats;
use super::PixelState;
use crate::spectrum::Rgb;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One unit of the fixed-point sums is 2⁻⁴⁸.
pub const FIXED_ONE: f64 = (1u64 << 48) as f64;
/// The largest magnitude of a fixed-point sum (it fits in 96 bits, two's complement).
pub const FIXED_MAX: i128 = (1i128 << 95) - 1;

/// `v` in fixed point (round to nearest; NaN as 0; clamped to the range).
#[inline]
pub fn to_fixed(v: f32) -> i128 {
    if v.is_nan() {
        return 0;
    }
    ((v as f64 * FIXED_ONE).round() as i128).clamp(-FIXED_MAX, FIXED_MAX)
}

/// `a + b` clamped to the range, and whether it had to be clamped.
#[inline]
pub fn add_fixed(a: i128, b: i128) -> (i128, bool) {
    let s = a + b; // |a|, |b| ≤ 2⁹⁵: no i128 overflow
    (s.clamp(-FIXED_MAX, FIXED_MAX), s.abs() > FIXED_MAX)
}

/// The global schedule's pixel value: the mean of `n` iterations' estimates, times `scale`.
/// The one place this is computed, so that a single process and a merge agree to the bit.
#[inline]
pub fn global_pixel(sum: &[i128; 3], n: u64, scale: f32) -> Rgb {
    let n = n.max(1) as f64;
    let c = |s: i128| ((s as f64 / FIXED_ONE) / n) as f32;
    Rgb::from_array([c(sum[0]), c(sum[1]), c(sum[2])]) * scale
}

/// The radius of iteration `i` (0-based) under the global schedule from the initial `r0`:
/// r²ⱼ₊₁ = r²ⱼ (j + α)/(j + 1) with 1-based j and α = 2/3 (Knaus and Zwicker 2011).
pub fn global_radius(r0: f32, i: u32) -> f32 {
    let mut r2 = r0 as f64 * r0 as f64;
    for j in 1..=i as u64 {
        r2 *= (j as f64 + super::update::GAMMA as f64) / (j as f64 + 1.0);
    }
    r2.sqrt() as f32
}

/// Which iterations a process renders: those `i` with `i % count == index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// K, from 0
    pub index: u32,
    /// N
    pub count: u32,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl Shard {
    /// The shard's iterations of a render of `n`.
    pub fn iterations(self, n: u32) -> impl Iterator<Item = u32> {
        (self.index..n).step_by(self.count.max(1) as usize)
    }
    /// How many there are.
    pub fn len(self, n: u32) -> u32 {
        if self.index >= n {
            0
        } else {
            (n - self.index).div_ceil(self.count.max(1))
        }
    }
    /// Whether there are none.
    pub fn is_empty(self, n: u32) -> bool {
        self.len(n) == 0
    }
}

/// What identifies a render: a checkpoint is resumed or merged only with the same.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// FNV-1a 64 of the scene files' contents (the named files and what they include), hex
    pub scene_hash: String,
    /// the scene files as named on the command line
    pub scenes: Vec<String>,
    /// the settings that decide the image, in the `Debug` form of the resolved settings
    pub settings: String,
    /// the command line that started the render (a resume replays it; not compared)
    #[serde(default)]
    pub command_line: Vec<String>,
}

/// The settings that decide a render's image, as text (the iteration count and the image
/// write frequency excepted: a per-pixel render may be resumed to more iterations).
pub fn settings_identity(
    settings: &crate::integrators::SppmSettings,
    opts: &super::RenderOptions,
) -> String {
    let s = crate::integrators::SppmSettings {
        iterations: 0,
        write_frequency: 0,
        ..settings.clone()
    };
    format!(
        "{s:?}, deposit {:?}, auto radius {}",
        opts.deposit, opts.auto_radius
    )
}

/// The scalar state (the `caustica` header attribute).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Meta {
    /// "caustica-sppm-checkpoint"
    pub format: String,
    /// [`VERSION`]
    pub version: u32,
    /// scene and settings
    pub identity: Identity,
    /// "perpixel" or "global"
    pub schedule: String,
    /// iterations of the whole render
    pub iterations: u32,
    /// this part's shard
    pub shard: Shard,
    /// iterations of the shard completed
    pub done: u32,
    /// photons per iteration
    pub photons_per_iteration: u64,
    /// the initial radius (after `--radius auto`)
    pub initial_radius: f32,
    /// the film scale (applied to the image)
    pub film_scale: f32,
    /// the crop window in pixels: x0, x1, y0, y1
    pub bounds: [usize; 4],
    /// photons emitted so far
    pub photons_emitted: u64,
    /// samples dropped as non-finite (or clamped) so far
    pub non_finite_samples: u64,
    /// per light: photons shot, photons that reached a visible point
    pub light_shot: Vec<u64>,
    /// (same order)
    pub light_reached: Vec<u64>,
    /// per light: emitted and useful flux (luminance) tallied
    pub light_emitted: Vec<f64>,
    /// (same order)
    pub light_useful: Vec<f64>,
}

/// The format's name in [`Meta::format`].
pub const FORMAT: &str = "caustica-sppm-checkpoint";
/// The format's version.
pub const VERSION: u32 = 1;

/// Per-pixel state, row-major over the crop window.
#[derive(Clone, Debug, PartialEq)]
pub enum Pixels {
    /// the per-pixel schedule's state
    PerPixel(Vec<PixelState>),
    /// the global schedule's fixed-point sums
    Global(Vec<[i128; 3]>),
}

/// A checkpoint: scalars, per-pixel state and the preview image.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    /// the scalars
    pub meta: Meta,
    /// the pixels' state
    pub pixels: Pixels,
}

impl Checkpoint {
    /// Width and height of the crop window.
    pub fn size(&self) -> (usize, usize) {
        let b = self.meta.bounds;
        (b[1] - b[0], b[3] - b[2])
    }

    /// The shard is complete.
    pub fn complete(&self) -> bool {
        self.meta.done >= self.meta.shard.len(self.meta.iterations)
    }
}

/// Merges the checkpoints of a complete set of shards of one global-schedule render into one
/// checkpoint of the whole render (shard 0/1). `parts` are (name, checkpoint) in any order;
/// parts that are incomplete, missing, duplicated or of another render are refused, naming
/// them.
pub fn merge(parts: &[(String, Checkpoint)]) -> Result<Checkpoint, String> {
    let (first_name, first) = parts.first().ok_or("no parts to merge")?;
    let m0 = &first.meta;
    let count = m0.shard.count;
    let mut owner: Vec<Option<&str>> = vec![None; count as usize];
    let same = |a: &Meta, b: &Meta| {
        a.identity.scene_hash == b.identity.scene_hash
            && a.identity.settings == b.identity.settings
            && a.iterations == b.iterations
            && a.photons_per_iteration == b.photons_per_iteration
            && a.initial_radius.to_bits() == b.initial_radius.to_bits()
            && a.film_scale.to_bits() == b.film_scale.to_bits()
            && a.bounds == b.bounds
            && a.shard.count == b.shard.count
            && a.light_shot.len() == b.light_shot.len()
    };
    for (name, ck) in parts {
        let m = &ck.meta;
        if m.schedule != "global" {
            return Err(format!("{name}: a checkpoint of the per-pixel schedule, which cannot be merged (render the shards with --radius-schedule global)"));
        }
        if !same(m, m0) {
            return Err(format!("{name} and {first_name} are parts of different renders (scene, settings, film or shard count differ)"));
        }
        if !ck.complete() {
            return Err(format!(
                "{name}: shard {}/{} is incomplete ({} of its {} iterations done; resume it with --resume)",
                m.shard.index,
                m.shard.count,
                m.done,
                m.shard.len(m.iterations)
            ));
        }
        let slot = &mut owner[m.shard.index as usize];
        if let Some(other) = slot {
            return Err(format!(
                "{name} and {other} are both shard {}/{count}",
                m.shard.index
            ));
        }
        *slot = Some(name.as_str());
    }
    let missing: Vec<String> = (0..count)
        .filter(|&k| owner[k as usize].is_none())
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(format!("missing shards: {}", missing.join(", ")));
    }
    let (w, h) = first.size();
    let mut sums = vec![[0i128; 3]; w * h];
    let mut meta = m0.clone();
    meta.shard = Shard::default();
    meta.done = meta.iterations;
    meta.photons_emitted = 0;
    meta.non_finite_samples = 0;
    let nl = m0.light_shot.len();
    meta.light_shot = vec![0; nl];
    meta.light_reached = vec![0; nl];
    meta.light_emitted = vec![0.0; nl];
    meta.light_useful = vec![0.0; nl];
    // Summed in shard order, so the per-light floating-point tallies are the same whatever
    // order the parts came in (the pixel sums are exact in any order).
    let mut ordered: Vec<&Checkpoint> = parts.iter().map(|(_, c)| c).collect();
    ordered.sort_by_key(|c| c.meta.shard.index);
    for ck in ordered {
        let Pixels::Global(part) = &ck.pixels else {
            unreachable!("checked: a global checkpoint")
        };
        for (s, p) in sums.iter_mut().zip(part) {
            for c in 0..3 {
                let (v, clamped) = add_fixed(s[c], p[c]);
                s[c] = v;
                meta.non_finite_samples += clamped as u64;
            }
        }
        let m = &ck.meta;
        meta.photons_emitted += m.photons_emitted;
        meta.non_finite_samples += m.non_finite_samples;
        for l in 0..nl {
            meta.light_shot[l] += m.light_shot[l];
            meta.light_reached[l] += m.light_reached[l];
            meta.light_emitted[l] += m.light_emitted[l];
            meta.light_useful[l] += m.light_useful[l];
        }
    }
    Ok(Checkpoint {
        meta,
        pixels: Pixels::Global(sums),
    })
}

/// The image of a global-schedule checkpoint (row-major, film scale applied).
pub fn global_image(ck: &Checkpoint) -> Option<Vec<Rgb>> {
    match &ck.pixels {
        Pixels::Global(s) => Some(
            s.iter()
                .map(|p| global_pixel(p, ck.meta.done as u64, ck.meta.film_scale))
                .collect(),
        ),
        Pixels::PerPixel(_) => None,
    }
}

/// FNV-1a 64 of `bytes`, continuing from `h` (start with [`FNV_START`]). Stable across
/// Rust versions and machines, unlike `std`'s hasher.
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

/// FNV-1a's offset basis.
pub const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a's 64-bit prime.
pub const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

// ---- the EXR file ----------------------------------------------------------------------

use exr::prelude::{
    f16, AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer,
    LayerAttributes, ReadChannels, ReadLayers, Text, WritableImage,
};

const ATTRIBUTE: &str = "caustica";
const PER_PIXEL_CHANNELS: [&str; 8] = [
    "ld.R", "ld.G", "ld.B", "radius", "N", "tau.R", "tau.G", "tau.B",
];

fn sum_channel(c: usize, word: usize) -> String {
    format!("sum.{}.{word}", ["R", "G", "B"][c])
}

/// Encodes `ck` with `preview` (row-major, film scale applied) as EXR bytes.
pub fn encode(ck: &Checkpoint, preview: &[Rgb]) -> Result<Vec<u8>, String> {
    let (w, h) = ck.size();
    let json = serde_json::to_string(&ck.meta).map_err(|e| e.to_string())?;
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    for c in 0..3 {
        let v: Vec<f16> = preview
            .iter()
            .map(|p| f16::from_f32(p.to_array()[c]))
            .collect();
        channels.push(AnyChannel::new(["R", "G", "B"][c], FlatSamples::F16(v)));
    }
    match &ck.pixels {
        Pixels::PerPixel(px) => {
            let field = |k: usize| -> Vec<f32> {
                px.iter()
                    .map(|p| match k {
                        0..=2 => p.ld.to_array()[k],
                        3 => p.stats.radius,
                        4 => p.stats.n,
                        _ => p.stats.tau.to_array()[k - 5],
                    })
                    .collect()
            };
            for (k, name) in PER_PIXEL_CHANNELS.iter().enumerate() {
                channels.push(AnyChannel::new(*name, FlatSamples::F32(field(k))));
            }
        }
        Pixels::Global(sums) => {
            for c in 0..3 {
                for word in 0..3 {
                    let v: Vec<u32> = sums
                        .iter()
                        .map(|s| ((s[c] as u128) >> (32 * word)) as u32)
                        .collect();
                    channels.push(AnyChannel::new(
                        sum_channel(c, word).as_str(),
                        FlatSamples::U32(v),
                    ));
                }
            }
        }
    }
    let mut attributes = LayerAttributes::named("caustica-checkpoint");
    attributes.other.insert(
        Text::from(ATTRIBUTE),
        AttributeValue::Text(Text::from(json.as_str())),
    );
    let layer = Layer::new(
        (w, h),
        attributes,
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let mut out = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// Decodes a checkpoint; every inconsistency is an error saying what is wrong.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, String> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| format!("not a readable EXR file ({e})"))?;
    let layer = &image.layer_data;
    let json = match layer.attributes.other.get(&Text::from(ATTRIBUTE)) {
        Some(AttributeValue::Text(t)) => t.to_string(),
        _ => {
            return Err(
                "an EXR image, but not a Caustica checkpoint (no \"caustica\" attribute)".into(),
            )
        }
    };
    let meta: Meta =
        serde_json::from_str(&json).map_err(|e| format!("damaged checkpoint header ({e})"))?;
    if meta.format != FORMAT || meta.version != VERSION {
        return Err(format!(
            "a checkpoint of format {} version {}, not {FORMAT} version {VERSION}",
            meta.format, meta.version
        ));
    }
    let b = meta.bounds;
    let (w, h) = (b[1].saturating_sub(b[0]), b[3].saturating_sub(b[2]));
    if layer.size.width() != w || layer.size.height() != h {
        return Err(format!(
            "damaged checkpoint: the pixels are {}x{}, the header says {w}x{h}",
            layer.size.width(),
            layer.size.height()
        ));
    }
    let n = w * h;
    let channel = |name: &str| -> Result<&FlatSamples, String> {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .ok_or_else(|| format!("damaged checkpoint: no channel {name}"))?;
        if c.sample_data.len() != n {
            return Err(format!(
                "damaged checkpoint: channel {name} has the wrong size"
            ));
        }
        Ok(&c.sample_data)
    };
    let pixels = match meta.schedule.as_str() {
        "perpixel" => {
            let mut f = Vec::new();
            for name in PER_PIXEL_CHANNELS {
                match channel(name)? {
                    FlatSamples::F32(v) => f.push(v),
                    _ => {
                        return Err(format!(
                            "damaged checkpoint: channel {name} is not 32-bit float"
                        ))
                    }
                }
            }
            Pixels::PerPixel(
                (0..n)
                    .map(|i| PixelState {
                        ld: Rgb::from_array([f[0][i], f[1][i], f[2][i]]),
                        stats: PixelStats {
                            radius: f[3][i],
                            n: f[4][i],
                            tau: Rgb::from_array([f[5][i], f[6][i], f[7][i]]),
                        },
                    })
                    .collect(),
            )
        }
        "global" => {
            let mut words = Vec::new();
            for c in 0..3 {
                for word in 0..3 {
                    let name = sum_channel(c, word);
                    match channel(&name)? {
                        FlatSamples::U32(v) => words.push(v),
                        _ => {
                            return Err(format!(
                                "damaged checkpoint: channel {name} is not 32-bit unsigned"
                            ))
                        }
                    }
                }
            }
            let sum = |i: usize, c: usize| -> i128 {
                let raw = (words[3 * c][i] as u128)
                    | ((words[3 * c + 1][i] as u128) << 32)
                    | ((words[3 * c + 2][i] as u128) << 64);
                // sign-extend from 96 bits
                ((raw << 32) as i128) >> 32
            };
            Pixels::Global((0..n).map(|i| [sum(i, 0), sum(i, 1), sum(i, 2)]).collect())
        }
        other => return Err(format!("damaged checkpoint: unknown schedule \"{other}\"")),
    };
    Ok(Checkpoint { meta, pixels })
}

/// Reads a checkpoint file (a regular file, read up to its size).
pub fn read(path: &Path) -> Result<Checkpoint, String> {
    let bytes = crate::fileio::read_regular_file(path)
        .map_err(|e| format!("cannot read checkpoint '{}': {e}", path.display()))?;
    decode(&bytes).map_err(|e| format!("checkpoint '{}': {e}", path.display()))
}

/// Writes a checkpoint atomically (a temporary file renamed over `path`).
pub fn write(path: &Path, ck: &Checkpoint, preview: &[Rgb]) -> Result<(), String> {
    let bytes = encode(ck, preview)?;
    crate::imageio::write_bytes_atomic(path, &bytes)
        .map_err(|e| format!("cannot write the checkpoint {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_sums_are_exact_in_any_order() {
        let vals = [0.1f32, 1e-7, 3.5e6, -2.25, 7.0e-3, 123.456, 1e-20, 0.333];
        let fwd = vals.iter().fold(0i128, |a, v| add_fixed(a, to_fixed(*v)).0);
        let rev = vals
            .iter()
            .rev()
            .fold(0i128, |a, v| add_fixed(a, to_fixed(*v)).0);
        assert_eq!(fwd, rev);
        let halves = add_fixed(
            vals[..4]
                .iter()
                .fold(0, |a, v| add_fixed(a, to_fixed(*v)).0),
            vals[4..]
                .iter()
                .fold(0, |a, v| add_fixed(a, to_fixed(*v)).0),
        )
        .0;
        assert_eq!(fwd, halves);
        let exact: f64 = vals.iter().map(|v| *v as f64).sum();
        assert!((fwd as f64 / FIXED_ONE - exact).abs() < 1e-9 * exact.abs());
        assert_eq!(add_fixed(FIXED_MAX, 5), (FIXED_MAX, true));
        assert_eq!(to_fixed(f32::NAN), 0);
        assert_eq!(to_fixed(f32::MAX), FIXED_MAX);
    }

    #[test]
    fn the_global_radius_follows_knaus_and_zwicker() {
        assert_eq!(global_radius(2.0, 0), 2.0);
        let r1 = global_radius(2.0, 1);
        assert!((r1 * r1 - 4.0 * (1.0 + 2.0 / 3.0) / 2.0).abs() < 1e-6);
        // r²ᵢ ~ i^(α−1): after 10⁴ iterations, about 10^(−4/3) of the start, up to the
        // constant Γ(2)/Γ(1+α) ≈ 1.109.
        let r = global_radius(1.0, 10_000);
        let ratio = (r * r) as f64 / 10_000f64.powf(-1.0 / 3.0);
        assert!((ratio - 1.109).abs() < 0.02, "{ratio}");
    }

    #[test]
    fn shards_partition_the_iterations() {
        for (n, count) in [(10u32, 3u32), (7, 7), (5, 8), (64, 4)] {
            let mut seen = vec![0; n as usize];
            for index in 0..count {
                let s = Shard { index, count };
                let its: Vec<u32> = s.iterations(n).collect();
                assert_eq!(its.len() as u32, s.len(n));
                for i in its {
                    seen[i as usize] += 1;
                }
            }
            assert!(seen.iter().all(|c| *c == 1), "{n} {count}");
        }
    }

    fn meta(schedule: &str) -> Meta {
        Meta {
            format: FORMAT.into(),
            version: VERSION,
            identity: Identity {
                scene_hash: "abc".into(),
                scenes: vec!["s.pbrt".into()],
                settings: "x".into(),
                command_line: vec!["--iterations".into(), "8".into()],
            },
            schedule: schedule.into(),
            iterations: 8,
            shard: Shard { index: 1, count: 2 },
            done: 2,
            photons_per_iteration: 100,
            initial_radius: 0.25,
            film_scale: 1.0,
            bounds: [2, 5, 1, 3],
            photons_emitted: 200,
            non_finite_samples: 0,
            light_shot: vec![150, 50],
            light_reached: vec![10, 0],
            light_emitted: vec![0.1 + 0.2, 1e300],
            light_useful: vec![1.0 / 3.0, 0.0],
        }
    }

    #[test]
    fn checkpoints_round_trip_exactly() {
        let px: Vec<PixelState> = (0..6)
            .map(|i| PixelState {
                ld: Rgb::from_array([i as f32 * 0.1, f32::MIN_POSITIVE, 1e30]),
                stats: PixelStats {
                    radius: 0.01 * (i + 1) as f32,
                    n: 3.0 + i as f32,
                    tau: Rgb::from_array([1.0 / 3.0, 2.5, 7e-9]),
                },
            })
            .collect();
        let preview = vec![Rgb::splat(0.5); 6];
        for pixels in [
            Pixels::PerPixel(px),
            Pixels::Global(
                (0..6)
                    .map(|i| [i * 12345678901234567, -(i << 90), FIXED_MAX - i])
                    .collect(),
            ),
        ] {
            let schedule = if matches!(pixels, Pixels::Global(_)) {
                "global"
            } else {
                "perpixel"
            };
            let ck = Checkpoint {
                meta: meta(schedule),
                pixels,
            };
            let bytes = encode(&ck, &preview).unwrap();
            let back = decode(&bytes).unwrap();
            assert_eq!(back.meta, ck.meta);
            assert_eq!(back.pixels, ck.pixels);
            // Damaged: truncated, or a byte changed in the header.
            assert!(decode(&bytes[..bytes.len() / 2]).is_err());
            let mut bad = bytes.clone();
            let at = bytes.windows(8).position(|w| w == b"\"format\"").unwrap();
            bad[at + 1] = b'X';
            assert!(decode(&bad).is_err());
        }
        // A plain EXR image is not a checkpoint.
        let img = crate::imageio::RgbImage {
            width: 2,
            height: 1,
            pixels: vec![[1.0; 3]; 2],
        };
        let plain = crate::imageio::encode_image(crate::imageio::ImageFormat::Exr, &img).unwrap();
        assert!(decode(&plain)
            .unwrap_err()
            .contains("not a Caustica checkpoint"));
    }
}
