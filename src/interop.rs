//! Embedding lightsum in a program that already has a Vulkan device.
//!
//! This is the only module whose API names `ash` types. The renderer records its own
//! command buffer, submits it to the queue it is given and waits for each submission
//! with a fence, so it leaves nothing in flight between calls.
//!
//! The device needs Vulkan 1.2 and a queue family with graphics and compute; no
//! extension or feature has to be enabled. Validation, if wanted, is the caller's to
//! enable on their instance; the renderer's own validation log stays empty.
//!
//! ```
//! use lightsum::interop::VulkanDevice;
//! use lightsum::{ContextOptions, Frame, RenderSettings, Renderer, Scene};
//!
//! fn render_into(device: VulkanDevice) -> lightsum::Result<Frame> {
//!     // Safety: `device` holds the application's live handles, which outlive the
//!     // renderer, and the application does not use the queue meanwhile.
//!     let mut renderer = unsafe { Renderer::from_vulkan(device, &ContextOptions::default()) }?;
//!     renderer.render(&Scene::default_scene(), &RenderSettings::new(64, 64))
//! }
//! ```
//!
//! `examples/embed_ash.rs` creates an instance and device with `ash`, renders into
//! it, and destroys them after the renderer.

pub use ash;
use ash::vk;

/// The caller's Vulkan objects, handed to [`crate::Renderer::from_vulkan`].
///
/// The renderer keeps clones of the function tables and the raw handles; it never
/// destroys the instance or the device.
#[derive(Clone)]
pub struct VulkanDevice {
    /// The loader the instance was created with.
    pub entry: ash::Entry,
    /// The instance (Vulkan 1.2 or later).
    pub instance: ash::Instance,
    /// The physical device `device` was created on.
    pub physical_device: vk::PhysicalDevice,
    /// The logical device.
    pub device: ash::Device,
    /// The family of `queue`; it must support graphics and compute.
    pub queue_family_index: u32,
    /// The queue the renderer submits to.
    pub queue: vk::Queue,
    /// Whether the instance enabled `VK_EXT_debug_utils`: the renderer then names its
    /// objects for validation messages and debuggers.
    pub debug_utils: bool,
}

impl std::fmt::Debug for VulkanDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VulkanDevice")
            .field("physical_device", &self.physical_device)
            .field("device", &self.device.handle())
            .field("queue_family_index", &self.queue_family_index)
            .field("queue", &self.queue)
            .field("debug_utils", &self.debug_utils)
            .finish_non_exhaustive()
    }
}
