//! One module per pass; each owns its pipeline and declares what it reads and writes,
//! in the order of a frame:
//!
//! - [`tree`]: compute, lights → the far field's light trees (when the lights change).
//! - [`gbuffer`]: raster → position, normal, material, tangent, albedo, depth.
//! - [`cull`]: compute, lights → per-tile or per-cluster light lists.
//! - [`shade`]: compute, Σ over the listed (or all) lights per pixel → linear HDR.
//! - [`farfield`]: compute, a cut of the light trees per pixel → HDR, error bound.
//! - [`tonemap`]: compute, HDR → sRGB 8-bit.
//!
//! [`compute`] is what the compute passes share.

pub mod compute;
pub mod cull;
pub mod farfield;
pub mod gbuffer;
pub mod shade;
pub mod tonemap;
pub mod tree;
