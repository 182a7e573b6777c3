//! Caustica: a physically based renderer built around stochastic progressive photon
//! mapping (SPPM), reading pbrt-v3 scene files.
#![warn(missing_docs)]
// Unsafe code is allowed in exactly two small modules, each with its SAFETY argument:
// `geometry::simd` (SSE intrinsics for the four-wide box and triangle tests) and
// `integrators::fpenv` (reading and setting the MXCSR denormal modes).
#![deny(unsafe_code)]
// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod bsdf;
pub mod bssrdf;
pub mod camera;
pub mod cli;
pub mod diff;
pub mod fileio;
pub mod film;
pub mod filters;
pub mod fuzzing;
pub mod geometry;
pub mod imageio;
pub mod integrators;
pub mod lights;
pub mod materials;
pub mod media;
pub mod memory;
pub mod sampling;
pub mod scene;
pub mod shapes;
pub mod spectral;
pub mod spectrum;
pub mod textures;

#[cfg(test)]
pub(crate) mod testutil;

#[cfg(test)]
pub(crate) mod alloc_count;

#[cfg(test)]
#[global_allocator]
static TEST_ALLOCATOR: alloc_count::Counting = alloc_count::Counting;
