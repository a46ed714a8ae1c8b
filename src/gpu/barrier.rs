//! The few barriers lightsum needs, so passes declare what they read and write
//! instead of spelling out barrier structs.

use super::image::subresource_range;
use ash::vk;

/// One access: the stage and the kind of access at that stage, plus the image layout
/// where it applies.
#[derive(Clone, Copy, Debug)]
pub struct Access {
    /// Pipeline stage.
    pub stage: vk::PipelineStageFlags,
    /// Memory access.
    pub access: vk::AccessFlags,
    /// Image layout for the access.
    pub layout: vk::ImageLayout,
}

impl Access {
    /// Nothing before (contents may be discarded).
    pub const NONE: Access = Access {
        stage: vk::PipelineStageFlags::TOP_OF_PIPE,
        access: vk::AccessFlags::empty(),
        layout: vk::ImageLayout::UNDEFINED,
    };
    /// Read as a storage image by compute.
    pub const COMPUTE_READ: Access = Access {
        stage: vk::PipelineStageFlags::COMPUTE_SHADER,
        access: vk::AccessFlags::SHADER_READ,
        layout: vk::ImageLayout::GENERAL,
    };
    /// Written as a storage image by compute.
    pub const COMPUTE_WRITE: Access = Access {
        stage: vk::PipelineStageFlags::COMPUTE_SHADER,
        access: vk::AccessFlags::SHADER_WRITE,
        layout: vk::ImageLayout::GENERAL,
    };
    /// Source of a copy to a buffer.
    pub const TRANSFER_READ: Access = Access {
        stage: vk::PipelineStageFlags::TRANSFER,
        access: vk::AccessFlags::TRANSFER_READ,
        layout: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    };
    /// Destination of a transfer.
    pub const TRANSFER_WRITE: Access = Access {
        stage: vk::PipelineStageFlags::TRANSFER,
        access: vk::AccessFlags::TRANSFER_WRITE,
        layout: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    };
    /// Read by the host after the queue finishes.
    pub const HOST_READ: Access = Access {
        stage: vk::PipelineStageFlags::HOST,
        access: vk::AccessFlags::HOST_READ,
        layout: vk::ImageLayout::GENERAL,
    };
}

/// A layout transition and dependency for a whole colour or depth image.
pub fn image_barrier(
    image: vk::Image,
    aspect: vk::ImageAspectFlags,
    from: Access,
    to: Access,
) -> vk::ImageMemoryBarrier<'static> {
    vk::ImageMemoryBarrier::default()
        .src_access_mask(from.access)
        .dst_access_mask(to.access)
        .old_layout(from.layout)
        .new_layout(to.layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(subresource_range(aspect))
}

/// A global memory dependency (buffers).
pub fn memory_barrier(from: Access, to: Access) -> vk::MemoryBarrier<'static> {
    vk::MemoryBarrier::default()
        .src_access_mask(from.access)
        .dst_access_mask(to.access)
}

/// Records one `vkCmdPipelineBarrier` from `from` to `to` (core Vulkan 1.0
/// synchronization, so Vulkan 1.2 devices need no extension).
pub fn pipeline_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    from: vk::PipelineStageFlags,
    to: vk::PipelineStageFlags,
    memory: &[vk::MemoryBarrier<'_>],
    images: &[vk::ImageMemoryBarrier<'_>],
) {
    unsafe {
        device.cmd_pipeline_barrier(
            cmd,
            from,
            to,
            vk::DependencyFlags::empty(),
            memory,
            &[],
            images,
        )
    };
}
