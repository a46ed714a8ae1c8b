//! Stress: degenerate light sets, degenerate image sizes and the device's limits.
//! Every case checks the image, against the CPU reference, naive summation or a
//! closed form, in every culling mode, with synchronization validation on.

use crate::common;

use common::*;
use glam::Vec3;
use lightsum::scene::{Attenuation, Light, Material, SplitMix64};
use lightsum::{reference, CullMode, Culling, Error, Frame, RenderSettings, Renderer, Scene};

const EPSILON: f32 = 1e-4;
const MODES: [CullMode; 3] = [CullMode::Naive, CullMode::Tiled, CullMode::Clustered];

fn render(r: &mut Renderer, scene: &Scene, w: u32, h: u32, mode: CullMode) -> Frame {
    let settings = RenderSettings {
        read_gbuffer: true,
        // Every light listed to ε (also those that reach everywhere), so that what
        // the lists leave out stays below the ε bound that the checks use.
        culling: Culling {
            mode,
            epsilon: EPSILON,
            near_epsilon: EPSILON,
            ..Culling::default()
        },
        ..RenderSettings::new(w, h)
    };
    r.render(scene, &settings)
        .unwrap_or_else(|e| panic!("{} render: {e}", mode.name()))
}

/// Naive matches the reference; tiled and clustered match naive within what the
/// cut-off can drop (each dropped light contributes less than ε·(ρ_d + ρ_s) ≤ 2ε)
/// plus both images' float tolerance. Returns the naive frame.
fn check_every_mode(r: &mut Renderer, name: &str, scene: &Scene, w: u32, h: u32) -> Frame {
    let naive = render(r, scene, w, h, CullMode::Naive);
    let reference = reference::shade_gbuffer(scene, naive.gbuffer.as_ref().unwrap(), w, h);
    let cmp = assert_matches_reference(name, &naive, &reference);
    eprintln!(
        "{name}: naive worst |gpu − ref| / tolerance = {:.3}",
        cmp.worst_ratio
    );
    let dropped = 2.0 * EPSILON * scene.lights.len() as f32;
    for mode in [CullMode::Tiled, CullMode::Clustered] {
        let culled = render(r, scene, w, h, mode);
        for (i, (c, n)) in culled.hdr.iter().zip(&naive.hdr).enumerate() {
            for ch in 0..3 {
                let bound = dropped + 2.0 * reference.tolerance[i][ch] + 1e-6;
                let diff = (c[ch] - n[ch]).abs();
                assert!(
                    diff <= bound,
                    "{name} {}: pixel {i} channel {ch}: |culled − naive| = {diff} > {bound}",
                    mode.name()
                );
            }
        }
    }
    naive
}

fn lit_stage() -> Scene {
    let mut s = stage(
        Material::plastic("ground", Vec3::splat(0.6), 0.3, 16.0),
        Material::plastic("ball", Vec3::new(0.8, 0.3, 0.2), 0.5, 32.0),
    );
    s.ambient = Vec3::splat(0.02);
    s
}

/// 4,096 lights at one point sum to one light of 4,096 times the intensity.
#[test]
fn every_light_at_one_point() {
    with_renderer(|r| {
        let mut scene = lit_stage();
        let at = Vec3::new(0.7, 2.5, 1.0);
        let total = Vec3::new(6.0, 5.0, 4.0);
        let n = 4096;
        let att = Attenuation::InverseSquare { r_min: 0.1 };
        scene.lights = vec![Light::point(at, total / n as f32, att); n];
        let many = check_every_mode(r, "one_point", &scene, 48, 32);
        scene.lights = vec![Light::point(at, total, att)];
        let one = render(r, &scene, 48, 32, CullMode::Naive);
        let mut lit = 0;
        for (m, o) in many.hdr.iter().zip(&one.hdr) {
            for c in 0..3 {
                // 4,096 float additions of equal terms: relative error below n·2⁻²⁴.
                let tol = 1e-6 + o[c].abs() * (n as f32) * f32::EPSILON;
                assert!((m[c] - o[c]).abs() <= tol, "{} vs {}", m[c], o[c]);
            }
            lit += usize::from(o[0] > 0.1);
        }
        assert!(lit > 48 * 32 / 4, "only {lit} pixels lit");
    });
}

/// Lights without attenuation reach every pixel: culling keeps all of them
/// (they are global) and every covered pixel sums every light.
#[test]
fn every_light_covering_the_whole_screen() {
    with_renderer(|r| {
        let mut scene = lit_stage();
        let mut rng = SplitMix64::new(7);
        let n = 1500;
        scene.lights = (0..n)
            .map(|_| {
                let p = Vec3::new(
                    rng.range(-8.0, 8.0),
                    rng.range(3.0, 9.0),
                    rng.range(-8.0, 8.0),
                );
                Light::point(p, Vec3::splat(1.0 / n as f32), Attenuation::None)
            })
            .collect();
        check_every_mode(r, "whole_screen", &scene, 40, 30);
        for mode in MODES {
            let f = render(r, &scene, 40, 30, mode);
            let gb = f.gbuffer.as_ref().unwrap();
            for (i, count) in f.lights_per_pixel().enumerate() {
                if gb.position[i][3] != 0.0 {
                    assert_eq!(count, n as u32, "{}: pixel {i}", mode.name());
                }
            }
        }
    });
}

/// Without lights a pixel is ambient·ρ_a + emission where there is geometry and the
/// background colour elsewhere, exactly.
#[test]
fn zero_lights() {
    with_renderer(|r| {
        let mut scene = lit_stage();
        scene.lights.clear();
        scene.ambient = Vec3::new(0.2, 0.3, 0.4);
        scene.materials[1].emission = Vec3::new(0.05, 0.0, 0.1);
        for mode in MODES {
            let f = render(r, &scene, 32, 24, mode);
            let gb = f.gbuffer.as_ref().unwrap();
            let (mut covered, mut background) = (0, 0);
            for (i, px) in f.hdr.iter().enumerate() {
                let expected = if gb.position[i][3] == 0.0 {
                    background += 1;
                    scene.background
                } else {
                    covered += 1;
                    let m = &scene.materials[gb.material[i] as usize];
                    let albedo = Vec3::from_slice(&gb.albedo[i][..3]);
                    scene.ambient * m.ambient * albedo + m.emission
                };
                for c in 0..3 {
                    assert!(
                        (px[c] - expected[c]).abs() <= 1e-6,
                        "{}: pixel {i}: {px:?} vs {expected}",
                        mode.name()
                    );
                }
            }
            assert!(
                covered > 0 && background > 0,
                "{covered} covered, {background} not"
            );
            assert_eq!(f.list_entries, 0, "{}", mode.name());
        }
    });
}

/// Lights behind the camera, inside the sphere and under the ground plane.
#[test]
fn lights_behind_the_camera_and_inside_geometry() {
    with_renderer(|r| {
        let mut scene = lit_stage();
        let mut rng = SplitMix64::new(11);
        let att = Attenuation::InverseSquare { r_min: 0.05 };
        let mut lights = Vec::new();
        for _ in 0..400 {
            // The camera is at z = 5 looking towards −z: these are behind it.
            let p = Vec3::new(
                rng.range(-4.0, 4.0),
                rng.range(0.5, 5.0),
                rng.range(5.5, 9.0),
            );
            lights.push(Light::point(p, Vec3::splat(0.02), att));
            // Inside the unit sphere centred at y = 1.
            let q = Vec3::new(
                rng.range(-0.5, 0.5),
                1.0 + rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
            );
            lights.push(Light::point(q, Vec3::splat(0.01), att));
            // Under the ground.
            let u = Vec3::new(
                rng.range(-4.0, 4.0),
                rng.range(-3.0, -0.1),
                rng.range(-4.0, 4.0),
            );
            lights.push(Light::point(u, Vec3::splat(0.02), att));
        }
        scene.lights = lights;
        let f = check_every_mode(r, "behind_and_inside", &scene, 48, 36);
        assert!(
            lit_fraction(&f, 0.05) > 0.3,
            "the lights behind the camera light the ground"
        );
    });
}

/// Windowed ranges of a thousandth of a unit and of a hundred thousand units, and an
/// inverse-square light with a tiny r_min right above the ground.
#[test]
fn tiny_and_huge_ranges() {
    with_renderer(|r| {
        let mut scene = lit_stage();
        let mut rng = SplitMix64::new(13);
        let mut lights = Vec::new();
        for i in 0..600 {
            let p = Vec3::new(
                rng.range(-4.0, 4.0),
                rng.range(0.01, 3.0),
                rng.range(-4.0, 4.0),
            );
            let range = if i % 2 == 0 { 1e-3 } else { 1e5 };
            let att = Attenuation::Windowed { r_min: 1e-4, range };
            lights.push(Light::point(p, Vec3::splat(0.01), att));
        }
        lights.push(Light::point(
            Vec3::new(0.5, 1e-3, 2.0),
            Vec3::splat(1e-3),
            Attenuation::InverseSquare { r_min: 1e-6 },
        ));
        scene.lights = lights;
        check_every_mode(r, "ranges", &scene, 40, 30);
    });
}

/// 1×1, 1×7 and 7×1 images.
#[test]
fn single_pixel_and_single_line_images() {
    with_renderer(|r| {
        let mut scene = lit_stage();
        scene.camera.target = Vec3::new(0.0, 1.0, 0.0);
        scene.lights = vec![Light::point(
            Vec3::new(1.0, 3.0, 3.0),
            Vec3::splat(8.0),
            Attenuation::InverseSquare { r_min: 0.1 },
        )];
        for (w, h) in [(1, 1), (1, 7), (7, 1)] {
            let f = check_every_mode(r, &format!("size_{w}x{h}"), &scene, w, h);
            assert_eq!(f.hdr.len(), (w * h) as usize);
            assert_eq!(f.ldr.len(), (w * h) as usize);
        }
        // The single pixel looks at the sphere and is lit.
        let f = render(r, &scene, 1, 1, CullMode::Tiled);
        assert!(f.hdr[0][0] > 0.1, "{:?}", f.hdr[0]);
    });
}

/// The largest image the device allows renders, or fails with a clear error before
/// anything is allocated (out of memory, or an HDR output beyond the device's storage
/// buffer range, which then bounds the image: the largest image within it renders and
/// one row more is refused); one more pixel than the largest image is an input error.
#[test]
fn largest_image_or_a_clear_error() {
    with_renderer(|r| {
        let scene = Scene::single_sphere();
        let max = r.device_info().max_image_dimension_2d;
        let before = r.live_allocations();
        let centre_is_lit = |f: &Frame| {
            let (w, h) = (f.width as usize, f.height as usize);
            let centre = f.hdr[(h / 2) * w + w / 2];
            assert!(centre[0] > 0.0, "the sphere is at the centre: {centre:?}");
        };
        match r.render(&scene, &RenderSettings::new(max, max)) {
            Ok(f) => {
                assert_eq!(f.hdr.len(), max as usize * max as usize);
                centre_is_lit(&f);
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(&format!("{max}×{max}")), "{msg}");
                match e {
                    Error::OutOfMemory(_) => assert!(msg.contains("GiB"), "{msg}"),
                    Error::Unsupported(_) => assert!(msg.contains("storage buffers"), "{msg}"),
                    e => panic!("not a clear size error: {e}"),
                }
                assert_eq!(r.live_allocations(), before, "nothing was allocated");
            }
        }
        let range_pixels = u64::from(r.device_info().max_storage_buffer_range) / 16;
        if range_pixels < u64::from(max) * u64::from(max) {
            let w = max;
            let h = (range_pixels / u64::from(w)) as u32;
            let f = r.render(&scene, &RenderSettings::new(w, h)).unwrap();
            assert_eq!(f.hdr.len(), w as usize * h as usize);
            centre_is_lit(&f);
            // (Unchecked, its binding would exceed the device's range, and lavapipe ran
            // such a frame without a word.)
            let e = match r.render(&scene, &RenderSettings::new(w, h + 1)) {
                Ok(_) => panic!("{w}×{} rendered past the storage buffer range", h + 1),
                Err(e) => e,
            };
            assert!(matches!(e, Error::Unsupported(_)), "{w}×{}: {e}", h + 1);
            assert!(e.to_string().contains("storage buffers"), "{e}");
        }
        for (w, h) in [(max + 1, 1), (1, max + 1), (0, 4), (4, 0)] {
            let e = r.render(&scene, &RenderSettings::new(w, h)).unwrap_err();
            assert!(e.is_input_error(), "{w}×{h}: {e}");
            assert!(e.to_string().contains(&format!("1..={max}")), "{e}");
        }
        // Still usable.
        let f = r.render(&scene, &RenderSettings::new(16, 16)).unwrap();
        assert!(f.hdr[8 * 16 + 8][0] > 0.0);
    });
}
