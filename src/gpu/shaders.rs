//! SPIR-V compiled by `build.rs` from `shaders/`.

macro_rules! spirv {
    ($file:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/", $file, ".spv"))
    };
}

/// G-buffer vertex shader.
pub const GBUFFER_VERT: &[u8] = spirv!("gbuffer.vert");
/// `gbuffer.vert` passing on position, normal and material only.
pub const GBUFFER_LEAN_VERT: &[u8] = spirv!("gbuffer_lean.vert");
/// G-buffer fragment shader.
pub const GBUFFER_FRAG: &[u8] = spirv!("gbuffer.frag");
/// `gbuffer.frag` without the tangent and albedo outputs.
pub const GBUFFER_LEAN_FRAG: &[u8] = spirv!("gbuffer_lean.frag");
/// Brute-force lighting sum.
pub const SHADE_COMP: &[u8] = spirv!("shade.comp");
/// Culling: tile depth bounds.
pub const TILE_BOUNDS_COMP: &[u8] = spirv!("tile_bounds.comp");
/// Culling: cluster occupancy.
pub const OCCUPANCY_COMP: &[u8] = spirv!("occupancy.comp");
/// Culling: count and fill.
pub const BIN_COMP: &[u8] = spirv!("bin.comp");
/// Culling: each block's share of its tile's list.
pub const REFINE_COMP: &[u8] = spirv!("refine.comp");
/// Culling: prefix sum.
pub const SCAN_COMP: &[u8] = spirv!("scan.comp");
/// Roofline reference: an FMA-bound kernel.
pub const ROOFLINE_COMP: &[u8] = spirv!("roofline.comp");
/// HDR to sRGB 8-bit.
pub const TONEMAP_COMP: &[u8] = spirv!("tonemap.comp");
/// Test-only struct layout probe.
#[cfg(test)]
pub const LAYOUT_PROBE_COMP: &[u8] = spirv!("layout_probe.comp");
