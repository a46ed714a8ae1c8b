//! SPIR-V compiled by `build.rs` from `shaders/`, with the bindings it reads back from
//! each module: one [`Shader`] constant per file (`shade.comp` → `SHADE_COMP`). Rust
//! never restates a binding number or type; passes bind by the names the GLSL uses
//! ([`super::bind`]).

/// What a descriptor binding holds (every kind `build.rs` recognises, whether or not
/// a shader of lightsum uses it today).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(dead_code)]
pub enum BindingKind {
    /// `image2D` and kin, read or written with `imageLoad`/`imageStore`.
    StorageImage,
    /// `texture2D` without a sampler.
    SampledImage,
    /// `sampler2D`, `sampler2DArray`: an image and its sampler.
    CombinedImageSampler,
    /// `sampler`: a sampler alone.
    Sampler,
    /// `textureBuffer`, `utextureBuffer`: a buffer read through a format.
    UniformTexelBuffer,
    /// `imageBuffer`, `uimageBuffer`: a buffer read or written through a format.
    StorageTexelBuffer,
    /// `buffer` blocks.
    StorageBuffer,
    /// `uniform` blocks.
    UniformBuffer,
}

impl BindingKind {
    /// The Vulkan descriptor type.
    pub fn descriptor_type(self) -> ash::vk::DescriptorType {
        use ash::vk::DescriptorType as T;
        match self {
            BindingKind::StorageImage => T::STORAGE_IMAGE,
            BindingKind::SampledImage => T::SAMPLED_IMAGE,
            BindingKind::CombinedImageSampler => T::COMBINED_IMAGE_SAMPLER,
            BindingKind::Sampler => T::SAMPLER,
            BindingKind::UniformTexelBuffer => T::UNIFORM_TEXEL_BUFFER,
            BindingKind::StorageTexelBuffer => T::STORAGE_TEXEL_BUFFER,
            BindingKind::StorageBuffer => T::STORAGE_BUFFER,
            BindingKind::UniformBuffer => T::UNIFORM_BUFFER,
        }
    }
}

/// How the shader uses a binding, from its `readonly`/`writeonly` qualifiers (texel
/// buffers, sampled images and uniform blocks are read-only by type).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShaderAccess {
    /// Only read.
    Read,
    /// Only written.
    Write,
    /// Read and written (or atomics).
    ReadWrite,
}

impl ShaderAccess {
    /// Whether the shader may read the binding.
    pub fn reads(self) -> bool {
        self != ShaderAccess::Write
    }

    /// Whether the shader may write the binding.
    pub fn writes(self) -> bool {
        self != ShaderAccess::Read
    }
}

/// One descriptor binding of a shader module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShaderBinding {
    /// The GLSL name: the variable's, or the block's where the instance is unnamed.
    pub name: &'static str,
    /// `set = ...`.
    pub set: u32,
    /// `binding = ...`.
    pub binding: u32,
    /// What it holds.
    pub kind: BindingKind,
    /// How the shader uses it.
    pub access: ShaderAccess,
    /// Descriptors in it: an array's length, else 1.
    pub count: u32,
}

/// A compiled shader module and what `build.rs` read back from it.
#[derive(Clone, Copy, Debug)]
pub struct Shader {
    /// The file under `shaders/`.
    pub file: &'static str,
    /// The SPIR-V.
    pub spirv: &'static [u8],
    /// Bytes of push constants the module declares (0: none).
    pub push_constant_bytes: u32,
    /// Its descriptor bindings, by set and binding.
    pub bindings: &'static [ShaderBinding],
}

impl Shader {
    /// The stage, from the file's extension.
    pub fn stage(&self) -> ash::vk::ShaderStageFlags {
        use ash::vk::ShaderStageFlags as S;
        match self.file.rsplit('.').next() {
            Some("vert") => S::VERTEX,
            Some("frag") => S::FRAGMENT,
            _ => S::COMPUTE,
        }
    }
}

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
