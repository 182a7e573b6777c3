//! Sampling: low-discrepancy sequences, pixel samplers, warps and distributions.

mod distribution;
pub mod lowdiscrepancy;
mod rng;
pub mod samplers;
pub mod spline;
mod warps;

pub use distribution::{Distribution1D, Distribution2D};
pub use lowdiscrepancy::{radical_inverse, ONE_MINUS_EPSILON};
pub use rng::Rng;
pub use warps::*;
