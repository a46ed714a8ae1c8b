//! Embedding lightsum into an application that owns its Vulkan instance, device
//! and queue: the application creates them with `ash`, hands the handles to
//! `Renderer::from_vulkan`, renders, drops the renderer and keeps using (then
//! destroys) its own device.
//!
//! cargo run --release --example embed_ash -- [OUTPUT.png]

#[path = "support/ash_device.rs"]
mod ash_device;

use lightsum::interop::ash::vk;
use lightsum::{ContextOptions, RenderSettings, Renderer, Scene};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let output = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "embedded.png".into()),
    );
    let filter = std::env::var("LIGHTSUM_DEVICE").ok();
    let app = ash_device::AppDevice::new(filter.as_deref(), true)?;

    // Safety: the handles are the application's, valid until `app` is dropped,
    // which happens after the renderer; nothing else uses the queue meanwhile.
    let mut renderer = unsafe { Renderer::from_vulkan(app.handles(), &ContextOptions::default()) }?;
    let frame = renderer.render(&Scene::default_scene(), &RenderSettings::new(320, 180))?;
    lightsum::output::write_frame(&frame, &output)?;
    drop(renderer);

    // The application's device is untouched and still works.
    let fence = unsafe {
        app.device
            .create_fence(&vk::FenceCreateInfo::default(), None)
    }?;
    unsafe { app.device.destroy_fence(fence, None) };
    let messages = app.messages.lock().unwrap().clone();
    for m in &messages {
        eprintln!("validation: {m}");
    }
    println!(
        "{} rendered on the application's {} device; {} validation messages",
        output.display(),
        app.name,
        messages.len()
    );
    if messages.is_empty() {
        Ok(())
    } else {
        Err("validation reported problems".into())
    }
}
