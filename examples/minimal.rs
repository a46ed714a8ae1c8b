//! The smallest use of lightsum: render the built-in default scene and write a PNG.
//!
//! cargo run --release --example minimal -- [OUTPUT.png] [WIDTH] [HEIGHT]

use lightsum::{ContextOptions, RenderSettings, Renderer, Scene};
use std::path::PathBuf;

fn main() -> Result<(), lightsum::Error> {
    let mut args = std::env::args().skip(1);
    let output = PathBuf::from(args.next().unwrap_or_else(|| "minimal.png".into()));
    let mut size = args.map(|a| a.parse::<u32>().expect("WIDTH and HEIGHT are numbers"));
    let (width, height) = (size.next().unwrap_or(640), size.next().unwrap_or(360));

    // LIGHTSUM_DEVICE picks a device by name; LIGHTSUM_VALIDATION=sync validates.
    let mut renderer = Renderer::new(&ContextOptions::from_env()?)?;
    let frame = renderer.render(&Scene::default_scene(), &RenderSettings::new(width, height))?;
    lightsum::output::write_frame(&frame, &output)?;
    let gpu_ms = frame.timings.map_or(0.0, |t| t.total_ms());
    println!(
        "{} ({width}×{height}, {gpu_ms:.1} ms on {})",
        output.display(),
        renderer.device_info().name
    );
    Ok(())
}
