//! Embedding lightsum in a program that already has a Vulkan device.
//!
//! This is the only module whose API names `ash` types. The renderer records and
//! submits its own command buffers on the queue it is given and waits for each
//! submission with a fence, so it leaves nothing in flight between calls.
//!
//! The device needs Vulkan 1.2 and a queue family with graphics and compute; no
//! extension or feature has to be enabled. Validation, if wanted, is the caller's to
//! enable on their instance; the renderer's own validation log stays empty.
//!
//! ```no_run
//! use lightsum::interop::{ash, VulkanDevice};
//! # fn handles() -> VulkanDevice { unimplemented!() }
//! let device: VulkanDevice = handles(); // the caller's entry, instance, device, queue
//! let mut renderer =
//!     unsafe { lightsum::Renderer::from_vulkan(device, &lightsum::ContextOptions::default()) }?;
//! let frame = renderer.render(&lightsum::Scene::default_scene(), &lightsum::RenderSettings::new(64, 64))?;
//! # Ok::<(), lightsum::Error>(())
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
