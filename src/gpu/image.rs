//! 2D images with one view, and their device memory.

use super::Context;
use crate::error::{Error, Result, VkResultExt};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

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
}

impl ImageDesc {
    /// A 2D image of `format`.
    pub fn new_2d(width: u32, height: u32, format: vk::Format) -> Self {
        Self {
            width,
            height,
            format,
            usage: vk::ImageUsageFlags::empty(),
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

    /// `VkExtent2D` of the image.
    pub fn extent(&self) -> vk::Extent2D {
        vk::Extent2D {
            width: self.width,
            height: self.height,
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
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let raw = unsafe { self.device.create_image(&info, None) }.vk("vkCreateImage")?;
        let requirements = unsafe { self.device.get_image_memory_requirements(raw) };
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
                return Err(Error::Allocation {
                    name: name.into(),
                    bytes: requirements.size,
                    source,
                });
            }
        };
        let mut image = Image {
            raw,
            view: vk::ImageView::null(),
            desc,
            allocation: Some(allocation),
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
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(desc.format)
            .subresource_range(subresource_range(desc.aspect()));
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
        let mut made = Vec::with_capacity(N);
        for (name, desc) in descs {
            match self.create_image(desc, name) {
                Ok(i) => made.push(i),
                Err(e) => {
                    made.into_iter().for_each(|i| self.destroy_image(i));
                    return Err(e);
                }
            }
        }
        Ok(made
            .try_into()
            .unwrap_or_else(|_| unreachable!("N images were made")))
    }
}
