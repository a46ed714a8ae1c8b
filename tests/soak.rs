//! Soak: one renderer draws 10,000 frames, with lights, materials and the camera
//! changing every frame, under synchronization validation. Host memory (the C heap in
//! use) and device memory stay flat, and the images stay right.
//!
//! `LIGHTSUM_SOAK_FRAMES` changes the number of frames.

mod common;

use common::*;
use glam::Vec3;
use lightsum::scene::{Attenuation, Camera, Light, SplitMix64};
use lightsum::{reference, CullMode, Culling, RenderSettings};

/// Bytes of the C heap in use (every arena, and malloc's own mappings), which is where
/// lightsum's, the driver's and the validation layer's host allocations live.
/// glibc gives threads arenas of their own, which grow in 1 MiB steps as llvmpipe's
/// threads come and go until each holds its working set (measured: the resident set
/// grew 1 MiB per 1,000 frames up to about frame 6,000, then stayed flat; with one
/// arena it was flat from the start), so the resident set says little about leaks;
/// the bytes in use say what is live.
fn heap_bytes_in_use() -> u64 {
    // SAFETY: mallinfo2 only reads the allocator's counters.
    let info = unsafe { libc::mallinfo2() };
    (info.uordblks + info.hblkhd) as u64
}

/// Resident set size of this process in bytes, from /proc.
fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("/proc/self/statm");
    let pages: u64 = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4096
}

fn lights_at(frame: u32, count: usize) -> Vec<Light> {
    let t = frame as f32 * 0.01;
    let mut rng = SplitMix64::new(5);
    (0..count)
        .map(|i| {
            let phase = rng.range(0.0, std::f32::consts::TAU);
            let radius = rng.range(0.5, 4.0);
            let a = phase + t * (1.0 + i as f32 * 0.01);
            let p = Vec3::new(
                radius * a.cos(),
                0.3 + rng.range(0.0, 2.5),
                radius * a.sin(),
            );
            let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            Light::point(p, c * 0.5, Attenuation::InverseSquare { r_min: 0.1 })
        })
        .collect()
}

#[test]
fn ten_thousand_frames_with_flat_memory() {
    let frames: u32 = std::env::var("LIGHTSUM_SOAK_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let (w, h) = (24, 16);
    with_renderer(|r| {
        let mut scene = stage(
            lightsum::scene::Material::plastic("ground", Vec3::splat(0.6), 0.3, 16.0),
            lightsum::scene::Material::plastic("ball", Vec3::new(0.8, 0.3, 0.2), 0.5, 32.0),
        );
        scene.lights = lights_at(0, 48);
        r.set_scene(&scene).unwrap();
        // Memory is measured after the first checked frame, which also makes the
        // G-buffer readback buffers.
        let warm = frames.min(1000);
        let mut at_warm = None;
        let started = std::time::Instant::now();
        for frame in 0..frames {
            // Lights move, their number changes, a material's colour cycles and the
            // camera orbits; the culling mode changes every frame.
            let count = 32 + (frame % 17) as usize;
            r.update_lights(&lights_at(frame, count)).unwrap();
            let mut materials = scene.materials.clone();
            materials[1].diffuse = Vec3::new(0.8, 0.3 + 0.2 * (frame as f32 * 0.1).sin(), 0.2);
            r.update_materials(&materials).unwrap();
            let a = frame as f32 * 0.002;
            r.set_camera(Camera::look_at(
                Vec3::new(5.0 * a.sin(), 3.0, 5.0 * a.cos()),
                Vec3::new(0.0, 0.6, 0.0),
            ))
            .unwrap();
            let check = frame % 1000 == 999;
            let mode = match frame % 3 {
                _ if check => CullMode::Naive,
                0 => CullMode::Naive,
                1 => CullMode::Tiled,
                _ => CullMode::Clustered,
            };
            let settings = RenderSettings {
                read_gbuffer: check,
                culling: Culling {
                    mode,
                    ..Culling::default()
                },
                ..RenderSettings::new(w, h)
            };
            let f = r.draw(&settings).unwrap();
            if check {
                let current = r.scene().unwrap();
                let expected = reference::shade_gbuffer(current, f.gbuffer.as_ref().unwrap(), w, h);
                assert_matches_reference(&format!("soak_{frame}"), &f, &expected);
                assert!(lit_fraction(&f, 0.05) > 0.3);
                eprintln!(
                    "soak: frame {}: resident {:.1} MiB",
                    frame + 1,
                    resident_bytes() as f64 / f64::from(1 << 20)
                );
            }
            if frame + 1 == warm {
                at_warm = Some((resident_bytes(), heap_bytes_in_use(), r.memory_usage()));
            }
        }
        let (rss_warm, heap_warm, mem_warm) = at_warm.unwrap();
        let (rss_end, heap_end, mem_end) =
            (resident_bytes(), heap_bytes_in_use(), r.memory_usage());
        let mib = |b: u64| b as f64 / f64::from(1 << 20);
        eprintln!(
            "soak: {frames} frames in {:.1} s; resident {:.1} MiB after {warm} frames, {:.1} MiB \
             at the end; device memory {} allocations / {} bytes allocated / {} bytes reserved \
             after {warm}, {} / {} / {} at the end",
            started.elapsed().as_secs_f64(),
            mib(rss_warm),
            mib(rss_end),
            mem_warm.allocations,
            mem_warm.allocated_bytes,
            mem_warm.reserved_bytes,
            mem_end.allocations,
            mem_end.allocated_bytes,
            mem_end.reserved_bytes,
        );
        assert_eq!(mem_end, mem_warm, "device memory changed");
        eprintln!(
            "soak: heap in use {:.2} MiB after {warm} frames, {:.2} MiB at the end; resident {:.1} / {:.1} MiB",
            mib(heap_warm),
            mib(heap_end),
            mib(rss_warm),
            mib(rss_end)
        );
        // A leak of 1 KiB per frame would be 9 MiB here. Measured without one: 1.07 MiB
        // over 9,000 frames, about 120 bytes a frame, all of it the validation layer's
        // (the same frames without validation: 105.48 → 105.45 MiB over 3,000).
        assert!(
            heap_end <= heap_warm + (4 << 20),
            "the heap in use grew from {:.2} to {:.2} MiB",
            mib(heap_warm),
            mib(heap_end)
        );
    });
}
