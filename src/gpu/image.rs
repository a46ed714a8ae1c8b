//! 2D images with one view, and their device memory.

use super::recorder::Use;
use super::{BufferDesc, Context};
use crate::error::{Error, Result, VkResultExt};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::atomic::{AtomicI32, Ordering};

/// A 2D image: one layer, or an array of layers; one mip level, or a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageDesc {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Texel format.
    pub format: vk::Format,
    /// Usage flags.
    pub usage: vk::ImageUsageFlags,
    /// Array layers (1 for plain 2D images).
    pub layers: u32,
    /// Viewed as a 2D array (sampler2DArray) rather than a 2D image.
    pub array: bool,
    /// Mip levels (1: level 0 only).
    pub mip_levels: u32,
}

impl ImageDesc {
    /// A 2D image of `format`.
    pub fn new_2d(width: u32, height: u32, format: vk::Format) -> Self {
        Self {
            width,
            height,
            format,
            usage: vk::ImageUsageFlags::empty(),
            layers: 1,
            array: false,
            mip_levels: 1,
        }
    }

    /// The same image with a full mip chain, down to 1×1.
    pub fn with_mips(mut self) -> Self {
        self.mip_levels = 32 - self.width.max(self.height).max(1).leading_zeros();
        self
    }

    /// Bytes of all its levels and layers, where each texel is `texel_bytes`.
    pub fn bytes(&self, texel_bytes: u64) -> u64 {
        (0..self.mip_levels)
            .map(|l| u64::from((self.width >> l).max(1)) * u64::from((self.height >> l).max(1)))
            .sum::<u64>()
            * u64::from(self.layers)
            * texel_bytes
    }

    /// Adds usage flags.
    pub fn usage(mut self, usage: vk::ImageUsageFlags) -> Self {
        self.usage |= usage;
        self
    }

    /// Depth or colour, from the format.
    pub fn aspect(&self) -> vk::ImageAspectFlags {
        match self.format {
            vk::Format::D32_SFLOAT | vk::Format::D16_UNORM => vk::ImageAspectFlags::DEPTH,
            _ => vk::ImageAspectFlags::COLOR,
        }
    }
}

/// An image, its view and its allocation. Destroy with [`Context::destroy_image`].
pub struct Image {
    /// The image handle.
    pub raw: vk::Image,
    /// A view of the whole image.
    pub view: vk::ImageView,
    /// The description it was created from.
    pub desc: ImageDesc,
    allocation: Option<Allocation>,
    /// Its layout after the submissions recorded so far ([`super::recorder`]).
    layout: AtomicI32,
}

impl Image {
    /// The layout the last finished submission left it in.
    pub fn layout(&self) -> vk::ImageLayout {
        vk::ImageLayout::from_raw(self.layout.load(Ordering::Relaxed))
    }

    pub(crate) fn set_layout(&self, layout: vk::ImageLayout) {
        self.layout.store(layout.as_raw(), Ordering::Relaxed);
    }
}

impl Context {
    /// Creates an image with device-local memory and a view of all of it.
    pub fn create_image(&self, desc: ImageDesc, name: &str) -> Result<Image> {
        if desc.width == 0 || desc.height == 0 {
            return Err(Error::invalid(name, "image size must be at least 1x1"));
        }
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.width,
                height: desc.height,
                depth: 1,
            })
            .mip_levels(desc.mip_levels)
            .array_layers(desc.layers)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let raw = unsafe { self.device.create_image(&info, None) }.vk("vkCreateImage")?;
        let requirements = unsafe { self.device.get_image_memory_requirements(raw) };
        if self.faults.strikes(super::Fault::OutOfMemory) {
            unsafe { self.device.destroy_image(raw, None) };
            return Err(Error::OutOfMemory(format!(
                "no device memory left for {name} ({} bytes) (injected)",
                requirements.size
            )));
        }
        let allocation = self.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                unsafe { self.device.destroy_image(raw, None) };
                return Err(Error::from_allocation(name, requirements.size, source));
            }
        };
        let mut image = Image {
            raw,
            view: vk::ImageView::null(),
            desc,
            allocation: Some(allocation),
            layout: AtomicI32::new(vk::ImageLayout::UNDEFINED.as_raw()),
        };
        let a = image.allocation.as_ref().unwrap();
        if let Err(e) = unsafe { self.device.bind_image_memory(raw, a.memory(), a.offset()) }
            .vk("vkBindImageMemory")
        {
            self.destroy_image(image);
            return Err(e);
        }
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(if desc.array {
                vk::ImageViewType::TYPE_2D_ARRAY
            } else {
                vk::ImageViewType::TYPE_2D
            })
            .format(desc.format)
            .subresource_range(
                subresource_range(desc.aspect())
                    .layer_count(desc.layers)
                    .level_count(desc.mip_levels),
            );
        match unsafe { self.device.create_image_view(&view_info, None) }.vk("vkCreateImageView") {
            Ok(v) => image.view = v,
            Err(e) => {
                self.destroy_image(image);
                return Err(e);
            }
        }
        self.set_name(raw, name);
        self.set_name(image.view, &format!("{name}.view"));
        Ok(image)
    }

    /// Destroys the view, the image and frees its memory.
    pub fn destroy_image(&self, mut image: Image) {
        unsafe {
            if image.view != vk::ImageView::null() {
                self.device.destroy_image_view(image.view, None);
            }
            self.device.destroy_image(image.raw, None);
        }
        if let Some(a) = image.allocation.take() {
            let _ = self.allocator().free(a);
        }
    }
}

/// The whole of a single-mip, single-layer image.
pub fn subresource_range(aspect: vk::ImageAspectFlags) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(aspect)
        .level_count(1)
        .layer_count(1)
}

impl Context {
    /// Creates several images; on failure destroys the ones already made.
    pub fn create_images<const N: usize>(
        &self,
        descs: [(&str, ImageDesc); N],
    ) -> Result<[Image; N]> {
        super::buffer::make_all(
            descs,
            |(name, desc)| self.create_image(desc, name),
            |i| self.destroy_image(i),
        )
    }
}

impl Context {
    /// A sampled 2D image of `desc.format` (4 bytes a texel) whose level 0 is `rgba`
    /// and whose other levels (`desc.mip_levels`) the device makes from it, each from
    /// the one above by a linear-filtered blit (for sRGB formats, filtered in linear
    /// and encoded again), left in `SHADER_READ_ONLY_OPTIMAL` for fragment shaders.
    pub fn create_texture(&self, desc: ImageDesc, rgba: &[u8], name: &str) -> Result<Image> {
        let bytes = desc.width as usize * desc.height as usize * 4;
        if rgba.len() != bytes {
            return Err(Error::invalid(
                name,
                format!(
                    "{} bytes for {}x{} texels of 4 bytes",
                    rgba.len(),
                    desc.width,
                    desc.height
                ),
            ));
        }
        let mut usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        if desc.mip_levels > 1 {
            usage |= vk::ImageUsageFlags::TRANSFER_SRC;
        }
        let image = self.create_image(desc.usage(usage), name)?;
        let mut staging = match self.create_buffer(
            BufferDesc::upload(bytes as u64, vk::BufferUsageFlags::TRANSFER_SRC),
            &format!("{name}.staging"),
        ) {
            Ok(b) => b,
            Err(e) => {
                self.destroy_image(image);
                return Err(e);
            }
        };
        staging
            .mapped_mut()
            .expect("upload memory is mapped")
            .copy_from_slice(rgba);
        let region = vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .layer_count(1),
            )
            .image_extent(vk::Extent3D {
                width: desc.width,
                height: desc.height,
                depth: 1,
            });
        let sampled = Use::new(
            vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::AccessFlags::SHADER_READ,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        );
        let copied = self.record_and_wait("texture upload", |rec| {
            rec.copy_buffer_to_image(&staging, &image, &[region]);
            rec.generate_mips(&image, sampled);
        });
        self.destroy_buffer(staging);
        if let Err(e) = copied {
            self.destroy_image(image);
            return Err(e);
        }
        Ok(image)
    }

    /// A sampler that filters and wraps as `s` says. Without mipmaps, level 0 only
    /// with the minification filter still chosen where λ > 0 (max LOD 0.25, the
    /// Vulkan specification's recipe for GL's non-mipmapped filters).
    pub fn create_sampler(&self, s: &crate::scene::Sampler, name: &str) -> Result<vk::Sampler> {
        use crate::scene::{Filter, Wrap};
        let filter = |f: Filter| match f {
            Filter::Nearest => vk::Filter::NEAREST,
            Filter::Linear => vk::Filter::LINEAR,
        };
        let wrap = |w: Wrap| match w {
            Wrap::Repeat => vk::SamplerAddressMode::REPEAT,
            Wrap::MirroredRepeat => vk::SamplerAddressMode::MIRRORED_REPEAT,
            Wrap::ClampToEdge => vk::SamplerAddressMode::CLAMP_TO_EDGE,
        };
        let (mipmap_mode, max_lod) = match s.mipmap {
            None => (vk::SamplerMipmapMode::NEAREST, 0.25),
            Some(Filter::Nearest) => (vk::SamplerMipmapMode::NEAREST, vk::LOD_CLAMP_NONE),
            Some(Filter::Linear) => (vk::SamplerMipmapMode::LINEAR, vk::LOD_CLAMP_NONE),
        };
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter(s.mag))
            .min_filter(filter(s.min))
            .mipmap_mode(mipmap_mode)
            .address_mode_u(wrap(s.wrap_u))
            .address_mode_v(wrap(s.wrap_v))
            .address_mode_w(vk::SamplerAddressMode::REPEAT)
            .min_lod(0.0)
            .max_lod(max_lod);
        let sampler = unsafe { self.device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
        self.set_name(sampler, name);
        Ok(sampler)
    }

    /// Destroys a sampler.
    pub fn destroy_sampler(&self, sampler: vk::Sampler) {
        unsafe { self.device.destroy_sampler(sampler, None) };
    }
}
