//! Caustica's integration tests, one module per subject, in one test binary: one binary links
//! the renderer's library once where a binary per file linked it twenty-two times (about four
//! minutes of every clean build on two cores). `cargo test --release --test suite cli::` runs
//! one module's tests; `common` is the machinery they share.

mod common;

mod bsdf_disney;
mod bsdf_fourier;
mod bsdf_hair;
mod cameras;
mod checkpoint;
mod cli;
mod corpus;
mod corpus_checks;
mod display;
mod fuzz_scenes;
mod geometry;
mod hostile;
mod light_selection;
mod media;
mod mis;
mod motion;
mod parser;
mod path;
mod pbrt_semantics;
mod slurm;
mod sppm;
mod subsurface;
