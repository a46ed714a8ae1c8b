//! 2D images with one view, and their device memory.

use super::recorder::Use;
use super::{BufferDesc, Context};
use crate::error::{Error, Result, VkResultExt};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::atomic::{AtomicI32, Ordering};

/// A 2D, single-mip, single-layer image.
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
        }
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
            .mip_levels(1)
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
            .subresource_range(subresource_range(desc.aspect()).layer_count(desc.layers));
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
    /// A sampled 2D array image holding `layers` (tightly packed texels of
    /// `desc.format`, one slice per layer), left in `SHADER_READ_ONLY_OPTIMAL` for
    /// fragment shaders.
    pub fn create_sampled_array(
        &self,
        desc: ImageDesc,
        layers: &[&[u8]],
        name: &str,
    ) -> Result<Image> {
        let layer_bytes = layers.first().map_or(0, |l| l.len());
        if layers.is_empty() || layers.iter().any(|l| l.len() != layer_bytes) || layer_bytes == 0 {
            return Err(Error::invalid(
                name,
                "every layer must hold the same, non-zero number of bytes",
            ));
        }
        let desc = ImageDesc {
            layers: layers.len() as u32,
            array: true,
            ..desc.usage(vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST)
        };
        let image = self.create_image(desc, name)?;
        let mut staging = match self.create_buffer(
            BufferDesc::upload(
                (layer_bytes * layers.len()) as u64,
                vk::BufferUsageFlags::TRANSFER_SRC,
            ),
            &format!("{name}.staging"),
        ) {
            Ok(b) => b,
            Err(e) => {
                self.destroy_image(image);
                return Err(e);
            }
        };
        let mapped = staging.mapped_mut().expect("upload memory is mapped");
        for (dst, src) in mapped.chunks_exact_mut(layer_bytes).zip(layers) {
            dst.copy_from_slice(src);
        }
        let regions: Vec<vk::BufferImageCopy> = (0..desc.layers)
            .map(|layer| {
                vk::BufferImageCopy::default()
                    .buffer_offset(layer as u64 * layer_bytes as u64)
                    .image_subresource(
                        vk::ImageSubresourceLayers::default()
                            .aspect_mask(vk::ImageAspectFlags::COLOR)
                            .base_array_layer(layer)
                            .layer_count(1),
                    )
                    .image_extent(vk::Extent3D {
                        width: desc.width,
                        height: desc.height,
                        depth: 1,
                    })
            })
            .collect();
        let copied = self.record_and_wait("texture upload", |rec| {
            rec.copy_buffer_to_image(&staging, &image, &regions);
            // Left ready for the fragment shaders that sample it.
            let sampled = Use::new(
                vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            );
            rec.prepare(&image, sampled);
        });
        self.destroy_buffer(staging);
        if let Err(e) = copied {
            self.destroy_image(image);
            return Err(e);
        }
        Ok(image)
    }

    /// A linear-filtering, repeating sampler.
    pub fn create_linear_repeat_sampler(&self, name: &str) -> Result<vk::Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::REPEAT)
            .address_mode_v(vk::SamplerAddressMode::REPEAT)
            .address_mode_w(vk::SamplerAddressMode::REPEAT)
            .max_lod(0.0);
        let sampler = unsafe { self.device.create_sampler(&info, None) }.vk("vkCreateSampler")?;
        self.set_name(sampler, name);
        Ok(sampler)
    }

    /// Destroys a sampler.
    pub fn destroy_sampler(&self, sampler: vk::Sampler) {
        unsafe { self.device.destroy_sampler(sampler, None) };
    }
}
