//! Host mirrors of the structs in `shaders/types.glsl`, laid out for std430.
//!
//! Each struct is `#[repr(C)]` + [`bytemuck::Pod`] with its padding spelled out, and
//! the asserts below pin every size and offset. `tests/struct_layout.rs` runs
//! `shaders/layout_probe.comp`, which writes back what the shader reads of each field,
//! so a mismatch between this file and the GLSL fails a test rather than a render.

use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

/// `LIGHT_*` in `types.glsl`.
pub const LIGHT_POINT: u32 = 0;
/// Directional light kind.
pub const LIGHT_DIRECTIONAL: u32 = 1;
/// Spot light kind.
pub const LIGHT_SPOT: u32 = 2;
/// `ATTENUATION_*` in `types.glsl`.
pub const ATTENUATION_NONE: u32 = 0;
/// 1 / max(r, r_min)², with r_min in `a1`.
pub const ATTENUATION_INVERSE_SQUARE: u32 = 1;
/// 1 / (a1 + a2·r + a3·r²).
pub const ATTENUATION_POLYNOMIAL: u32 = 2;
/// `MODEL_*` in `types.glsl`.
pub const MODEL_PHONG: u32 = 0;
/// Blinn-Phong with exponent 4k.
pub const MODEL_BLINN_PHONG: u32 = 1;
/// `TONEMAP_*` in `types.glsl`.
pub const TONEMAP_CLAMP: u32 = 0;
/// x / (1 + x) per channel.
pub const TONEMAP_REINHARD: u32 = 1;
/// Material attachment value where no geometry covers the pixel.
pub const NO_MATERIAL: u32 = u32::MAX;

/// `struct Light` (std430, 64 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    pub position: [f32; 3],
    pub kind: u32,
    pub direction: [f32; 3],
    pub attenuation: u32,
    pub intensity: [f32; 3],
    pub spot_exponent: f32,
    pub cos_cutoff: f32,
    pub a1: f32,
    pub a2: f32,
    pub a3: f32,
}

/// `struct Material` (std430, 64 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    pub emission: [f32; 3],
    pub model: u32,
    pub ambient: [f32; 3],
    pub shininess: f32,
    pub diffuse: [f32; 3],
    pub _pad0: f32,
    pub specular: [f32; 3],
    pub _pad1: f32,
}

/// `struct Object` (std430, 144 bytes): one mesh instance.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuObject {
    pub model: [[f32; 4]; 4],
    pub normal_matrix: [[f32; 4]; 4],
    pub material: u32,
    pub _pad: [u32; 3],
}

/// `struct GbufferPush` (push constants of the G-buffer pass, 80 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GbufferPush {
    pub view_proj: [[f32; 4]; 4],
    pub object: u32,
    pub _pad: [u32; 3],
}

/// `struct ShadePush` (push constants of the shade pass, 64 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct ShadePush {
    pub camera_position: [f32; 3],
    pub light_count: u32,
    pub ambient: [f32; 3],
    pub material_count: u32,
    pub background: [f32; 3],
    pub width: u32,
    pub height: u32,
    pub _pad: [u32; 3],
}

/// `struct TonemapPush` (push constants of the tonemap pass, 16 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TonemapPush {
    pub exposure: f32,
    pub mode: u32,
    pub width: u32,
    pub height: u32,
}

/// 1-vertex layout of every mesh: position then normal, 24 bytes, tightly packed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

const _: () = {
    assert!(size_of::<GpuLight>() == 64);
    assert!(offset_of!(GpuLight, kind) == 12);
    assert!(offset_of!(GpuLight, direction) == 16);
    assert!(offset_of!(GpuLight, attenuation) == 28);
    assert!(offset_of!(GpuLight, intensity) == 32);
    assert!(offset_of!(GpuLight, spot_exponent) == 44);
    assert!(offset_of!(GpuLight, cos_cutoff) == 48);
    assert!(offset_of!(GpuLight, a1) == 52);
    assert!(offset_of!(GpuLight, a2) == 56);
    assert!(offset_of!(GpuLight, a3) == 60);

    assert!(size_of::<GpuMaterial>() == 64);
    assert!(offset_of!(GpuMaterial, model) == 12);
    assert!(offset_of!(GpuMaterial, ambient) == 16);
    assert!(offset_of!(GpuMaterial, shininess) == 28);
    assert!(offset_of!(GpuMaterial, diffuse) == 32);
    assert!(offset_of!(GpuMaterial, specular) == 48);

    assert!(size_of::<GpuObject>() == 144);
    assert!(offset_of!(GpuObject, normal_matrix) == 64);
    assert!(offset_of!(GpuObject, material) == 128);

    assert!(size_of::<GbufferPush>() == 80);
    assert!(offset_of!(GbufferPush, object) == 64);

    assert!(size_of::<ShadePush>() == 64);
    assert!(offset_of!(ShadePush, light_count) == 12);
    assert!(offset_of!(ShadePush, ambient) == 16);
    assert!(offset_of!(ShadePush, material_count) == 28);
    assert!(offset_of!(ShadePush, background) == 32);
    assert!(offset_of!(ShadePush, width) == 44);
    assert!(offset_of!(ShadePush, height) == 48);

    assert!(size_of::<TonemapPush>() == 16);
    assert!(size_of::<GpuVertex>() == 24);
    assert!(offset_of!(GpuVertex, normal) == 12);
};
