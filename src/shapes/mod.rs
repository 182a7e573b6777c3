//! Shapes: triangle meshes and quadrics, their intersection, surface interactions and
//! area sampling.

pub mod curve;
mod interaction;
pub mod loopsubdiv;
pub mod nurbs;
pub mod ply;
mod quadric;
pub mod revolution;
mod triangle;

pub use interaction::{SurfaceInteraction, NONE};
pub use quadric::{Quadric, QuadricKind, ShapeSample};
pub use triangle::{
    intersect_triangle, tri4_intersect, RayShear, Tri4, Tri4Hits, TriSource, TriangleMesh,
};
