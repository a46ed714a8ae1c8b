//! One module per pass; each owns its pipeline and declares what it reads and writes.
//!
//! - [`gbuffer`]: raster → position, normal, material, depth.
//! - [`shade`]: compute, Σ over the light buffer per pixel → linear HDR.
//! - [`tonemap`]: compute, HDR → sRGB 8-bit.

pub mod compute;
pub mod gbuffer;
pub mod shade;
pub mod tonemap;
