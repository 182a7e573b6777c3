//! A mutational fuzzer for the readers of untrusted input: the scene parser, and the PLY,
//! EXR, PFM, PNG and `.spd` decoders. `examples/fuzz.rs` runs it for as long as one likes
//! (`cargo run --release --example fuzz -- --target ply --seconds 3600`); the test suite runs
//! every target for a few thousand inputs.
//!
//! Hand-written rather than `cargo fuzz`: that needs a nightly compiler and libFuzzer, and the
//! CI and users' machines have stable Rust. The mutations are the classic ones (bit flips,
//! byte and block insertion, deletion and duplication, interesting integers, splices of the
//! seed inputs) over seeds that the targets accept.

use crate::sampling::Rng;
use std::path::Path;

/// What is fuzzed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// `scene::load_str` (tokeniser, parser and scene builder)
    Parser,
    /// `shapes::ply::parse_ply`
    Ply,
    /// `imageio::decode_image` with ".exr"
    Exr,
    /// `imageio::decode_image` with ".pfm"
    Pfm,
    /// `imageio::decode_image` with ".png"
    Png,
    /// `spectral::parse_spd`
    Spd,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 6] = [
        Target::Parser,
        Target::Ply,
        Target::Exr,
        Target::Pfm,
        Target::Png,
        Target::Spd,
    ];

    /// The target of a name (`parser`, `ply`, `exr`, `pfm`, `png`, `spd`).
    pub fn from_name(s: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == s)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Target::Parser => "parser",
            Target::Ply => "ply",
            Target::Exr => "exr",
            Target::Pfm => "pfm",
            Target::Png => "png",
            Target::Spd => "spd",
        }
    }

    /// Runs the reader on `data`. Errors are fine; only a panic (or an abort) is a finding.
    /// Returns whether the input was accepted.
    pub fn run(self, data: &[u8]) -> bool {
        match self {
            Target::Parser => {
                let text = String::from_utf8_lossy(data);
                crate::scene::load_str(&text, "fuzz.pbrt", Path::new("/nonexistent")).is_ok()
            }
            Target::Ply => crate::shapes::ply::parse_ply(data).is_ok(),
            Target::Exr => crate::imageio::decode_image(data, "exr").is_ok(),
            Target::Pfm => crate::imageio::decode_image(data, "pfm").is_ok(),
            Target::Png => crate::imageio::decode_image(data, "png").is_ok(),
            Target::Spd => crate::spectral::parse_spd(&String::from_utf8_lossy(data)).is_ok(),
        }
    }

    /// Valid inputs to start from.
    pub fn seeds(self) -> Vec<Vec<u8>> {
        match self {
            Target::Parser => vec![
                include_bytes!("../scenes/cornell-box.pbrt").to_vec(),
                include_bytes!("../scenes/materials.pbrt").to_vec(),
                include_bytes!("../scenes/mixed-lights.pbrt").to_vec(),
            ],
            Target::Ply => vec![ply_seed(false), ply_seed(true)],
            Target::Exr | Target::Pfm | Target::Png => {
                let img = crate::imageio::RgbImage {
                    width: 3,
                    height: 2,
                    pixels: (0..6).map(|i| [i as f32 * 0.2, 0.5, 1.5]).collect(),
                };
                let format = match self {
                    Target::Exr => crate::imageio::ImageFormat::Exr,
                    Target::Pfm => crate::imageio::ImageFormat::Pfm,
                    _ => crate::imageio::ImageFormat::Png,
                };
                vec![crate::imageio::encode_image(format, &img).expect("the seed image encodes")]
            }
            Target::Spd => {
                vec![b"# wavelength value\n400 0.5\n500 0.75\n600 1.0\n700 0.25\n".to_vec()]
            }
        }
    }
}

/// A small PLY mesh, ASCII or binary little-endian.
fn ply_seed(binary: bool) -> Vec<u8> {
    let format = if binary {
        "binary_little_endian"
    } else {
        "ascii"
    };
    let mut out = format!(
        "ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float u\nproperty float v\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
    )
    .into_bytes();
    let v = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let faces = [[0i32, 1, 2], [0, 2, 3]];
    if binary {
        for p in v {
            for c in [p[0], p[1], p[2], p[0], p[1]] {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        for f in faces {
            out.push(3);
            for i in f {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
    } else {
        for p in v {
            out.extend_from_slice(
                format!("{} {} {} {} {}\n", p[0], p[1], p[2], p[0], p[1]).as_bytes(),
            );
        }
        for f in faces {
            out.extend_from_slice(format!("3 {} {} {}\n", f[0], f[1], f[2]).as_bytes());
        }
    }
    out
}

const INTERESTING: [&[u8]; 14] = [
    b"0",
    b"-1",
    b"1e38",
    b"-1e38",
    b"1e-45",
    b"nan",
    b"inf",
    b"4294967296",
    b"2147483647",
    b"99999999999999999999",
    b"\xff\xff\xff\xff",
    b"\x00\x00\x00\x80",
    b"\"",
    b"[",
];

/// A uniform integer in `0..n` (0 when `n` is 0).
pub fn below(rng: &mut Rng, n: usize) -> usize {
    if n == 0 {
        0
    } else {
        ((rng.next_u32() as u64 * n as u64) >> 32) as usize
    }
}

/// One to four random mutations of `input` (splicing with `others`).
pub fn mutate(rng: &mut Rng, input: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    let mut d = input.to_vec();
    let n = 1 + below(rng, 4);
    for _ in 0..n {
        let len = d.len().max(1);
        let at = below(rng, len);
        match below(rng, 8) {
            0 => {
                if !d.is_empty() {
                    let i = at.min(d.len() - 1);
                    d[i] ^= 1 << below(rng, 8);
                }
            }
            1 => d.insert(at.min(d.len()), below(rng, 256) as u8),
            2 => {
                let end = (at + 1 + below(rng, 16)).min(d.len());
                if at < end {
                    d.drain(at..end);
                }
            }
            3 => {
                let end = (at + 1 + below(rng, 32)).min(d.len());
                if at < end {
                    let block = d[at..end].to_vec();
                    let to = below(rng, d.len() + 1);
                    d.splice(to..to, block);
                }
            }
            4 => {
                let v = INTERESTING[below(rng, INTERESTING.len())];
                let end = (at + below(rng, 8)).min(d.len());
                let start = at.min(end);
                d.splice(start..end, v.iter().copied());
            }
            5 => d.truncate(at),
            6 => {
                if let Some(o) = others.get(below(rng, others.len().max(1))) {
                    let from = below(rng, o.len().max(1));
                    let end = (from + below(rng, 64)).min(o.len());
                    let to = at.min(d.len());
                    d.splice(to..to, o[from..end].iter().copied());
                }
            }
            _ => {
                // Overwrite four bytes with an extreme little-endian number.
                let v: u32 = [0, u32::MAX, 0x7fff_ffff, 0x8000_0000, 0x7f80_0000][below(rng, 5)];
                for (k, b) in v.to_le_bytes().into_iter().enumerate() {
                    if let Some(x) = d.get_mut(at + k) {
                        *x = b;
                    }
                }
            }
        }
    }
    d
}

/// What a fuzzing run found.
#[derive(Debug, Default)]
pub struct Findings {
    /// inputs run
    pub runs: u64,
    /// of those, inputs the reader accepted
    pub accepted: u64,
    /// inputs that panicked, with the panic message
    pub panics: Vec<(Vec<u8>, String)>,
}

/// Runs `target` on mutations of its seeds until `keep_going(runs)` says stop; panics are
/// caught and collected (an abort ends the process: callers that run for long save the
/// input first through `before_run`).
pub fn fuzz(
    target: Target,
    seed: u64,
    mut keep_going: impl FnMut(u64) -> bool,
    mut before_run: impl FnMut(&[u8]),
) -> Findings {
    let seeds = target.seeds();
    let mut corpus = seeds.clone();
    let mut rng = Rng::new(seed);
    let mut f = Findings::default();
    while keep_going(f.runs) {
        let base = &corpus[below(&mut rng, corpus.len())];
        let input = mutate(&mut rng, base, &seeds);
        before_run(&input);
        f.runs += 1;
        match std::panic::catch_unwind(|| target.run(&input)) {
            Ok(true) => {
                f.accepted += 1;
                // Accepted variants become bases: deeper paths get explored.
                if corpus.len() < 256 && input.len() < 1 << 16 {
                    corpus.push(input);
                }
            }
            Ok(false) => {}
            Err(e) => {
                let msg = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                f.panics.push((input, msg));
            }
        }
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seeds_are_accepted() {
        for t in Target::ALL {
            for s in t.seeds() {
                assert!(t.run(&s), "{} rejects its seed", t.name());
            }
        }
    }

    #[test]
    fn no_reader_panics_on_thousands_of_mutations() {
        let quiet = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let mut report = Vec::new();
        for t in Target::ALL {
            let n = if t == Target::Parser { 1500 } else { 3000 };
            let f = fuzz(t, 0x5eed + t as u64, |runs| runs < n, |_| {});
            report.push((t, f));
        }
        std::panic::set_hook(quiet);
        for (t, f) in &report {
            assert!(
                f.panics.is_empty(),
                "{} panicked on {} inputs, e.g. {:?}: {:?}",
                t.name(),
                f.panics.len(),
                f.panics[0].1,
                String::from_utf8_lossy(&f.panics[0].0)
            );
            // The mutations must not be so wild that nothing gets past the first check.
            assert!(f.accepted > 0, "{}: no mutation was accepted", t.name());
        }
    }
}
