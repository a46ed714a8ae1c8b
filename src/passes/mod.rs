//! One module per pass; each owns its pipeline and declares what it reads and writes.
//!
//! - [`gbuffer`]: raster → position, normal, material, depth.
//! - [`cull`]: compute, lights → per-tile or per-cluster light lists.
//! - [`shade`]: compute, Σ over the lights per pixel → linear HDR.
//! - [`tonemap`]: compute, HDR → sRGB 8-bit.

pub mod compute;
pub mod cull;
pub mod gbuffer;
pub mod shade;
pub mod tonemap;
