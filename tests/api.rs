//! The backend API: a scene uploaded once and updated in place renders what a fresh
//! upload of the same scene renders; updates validate their input; a renderer on
//! the caller's own Vulkan device renders the same image and leaves the device
//! working.

use crate::common;

#[path = "../examples/support/ash_device.rs"]
mod ash_device;

use common::*;
use glam::Vec3;
use lightsum::scene::{Attenuation, Camera, Light, Material};
use lightsum::{ContextOptions, CullMode, Culling, RenderSettings, Renderer, Scene};

fn lights(n: usize, seed: u64) -> Vec<Light> {
    point_lights(
        n,
        seed,
        in_box(Vec3::new(-3.0, 0.3, -3.0), Vec3::new(3.0, 3.0, 3.0)),
        1.0,
        Attenuation::InverseSquare { r_min: 0.1 },
    )
}

fn scene() -> Scene {
    let mut s = stage(
        Material::plastic("ground", Vec3::splat(0.6), 0.3, 16.0),
        Material::plastic("ball", Vec3::new(0.8, 0.3, 0.2), 0.5, 32.0),
    );
    s.lights = lights(40, 1);
    s
}

fn tiled(w: u32, h: u32) -> RenderSettings {
    RenderSettings {
        culling: Culling {
            mode: CullMode::Tiled,
            ..Culling::default()
        },
        ..RenderSettings::new(w, h)
    }
}

/// Equal within float rounding: culled lists are filled with atomics, so the order
/// of a pixel's sum, and its last bits, can differ between two frames.
fn assert_close(a: &[[f32; 4]], b: &[[f32; 4]], what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        for c in 0..4 {
            let tol = 1e-5 * x[c].abs().max(y[c].abs()) + 1e-7;
            assert!(
                (x[c] - y[c]).abs() <= tol,
                "{what}: pixel {i}: {x:?} vs {y:?}"
            );
        }
    }
}

#[test]
fn updates_render_what_a_fresh_upload_renders() {
    with_renderer(|r| {
        let mut s = scene();
        r.set_scene(&s).unwrap();
        let first = r.draw(&tiled(40, 30)).unwrap();
        let allocations = r.live_allocations();
        // Fewer lights, other materials, another camera: updated in place.
        s.lights = lights(25, 2);
        s.materials[1] = Material::copper();
        s.camera = Camera::look_at(Vec3::new(3.0, 2.0, 4.0), Vec3::new(0.0, 0.8, 0.0));
        r.update_lights(&s.lights).unwrap();
        r.update_materials(&s.materials).unwrap();
        r.set_camera(s.camera).unwrap();
        let updated = r.draw(&tiled(40, 30)).unwrap();
        assert_eq!(r.live_allocations(), allocations, "an update allocated");
        assert_eq!(r.scene(), Some(&s));
        assert_ne!(updated.hdr, first.hdr, "the update changed nothing");
        let fresh = r.render(&s, &tiled(40, 30)).unwrap();
        assert_close(&updated.hdr, &fresh.hdr, "updated");
        // More lights than ever: the light buffer grows, the image is still right.
        s.lights = lights(3000, 3);
        r.update_lights(&s.lights).unwrap();
        let grown = r.draw(&tiled(40, 30)).unwrap();
        assert_eq!(r.live_allocations(), allocations);
        let fresh = r.render(&s, &tiled(40, 30)).unwrap();
        assert_close(&grown.hdr, &fresh.hdr, "grown");
        // The culling mode changes the light buffer's layout; naive still matches the
        // reference after all the updates.
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(40, 30)
        };
        r.set_scene(&s).unwrap();
        r.update_lights(&lights(60, 4)).unwrap();
        let f = r.draw(&settings).unwrap();
        let current = r.scene().unwrap().clone();
        let reference =
            lightsum::reference::shade_gbuffer(&current, f.gbuffer.as_ref().unwrap(), 40, 30);
        assert_matches_reference("api_updates", &f, &reference);
        // Zero lights is a valid update too.
        r.update_lights(&[]).unwrap();
        let dark = r.draw(&tiled(40, 30)).unwrap();
        assert!(dark.lights_per_pixel().all(|n| n == 0));
        // A resize keeps the scene.
        r.resize(20, 10).unwrap();
        assert_eq!(r.draw(&tiled(20, 10)).unwrap().hdr.len(), 200);
    });
}

#[test]
fn updates_validate_their_input() {
    with_renderer(|r| {
        let no_scene = r.draw(&RenderSettings::new(8, 8)).unwrap_err();
        assert!(no_scene.to_string().contains("set_scene"), "{no_scene}");
        assert!(r.update_lights(&[]).is_err());
        assert!(r
            .set_camera(Camera::look_at(Vec3::ONE, Vec3::ZERO))
            .is_err());
        let s = scene();
        r.set_scene(&s).unwrap();
        let mut bad = s.lights.clone();
        bad[3].intensity.y = f32::INFINITY;
        let e = r.update_lights(&bad).unwrap_err();
        assert!(e.to_string().contains("lights[3].intensity"), "{e}");
        let e = r
            .update_materials(&s.materials[..1])
            .unwrap_err()
            .to_string();
        assert!(e.contains("objects[1].material"), "{e}");
        let mut m = s.materials.clone();
        m[0].shininess = f32::NAN;
        let e = r.update_materials(&m).unwrap_err().to_string();
        assert!(e.contains("materials[0] (ground).shininess"), "{e}");
        let mut c = s.camera;
        c.fov_y_degrees = 0.0;
        let e = r.set_camera(c).unwrap_err().to_string();
        assert!(e.contains("camera.fov_y_degrees"), "{e}");
        for (w, h) in [(0, 8), (8, 0), (u32::MAX, 8)] {
            let e = r.resize(w, h).unwrap_err();
            assert!(e.is_input_error(), "{w}×{h}: {e}");
        }
        // A failed update changed nothing.
        assert_eq!(r.scene(), Some(&s));
        let f = r.draw(&RenderSettings::new(16, 12)).unwrap();
        assert_eq!(
            f.hdr,
            r.render(&s, &RenderSettings::new(16, 12)).unwrap().hdr
        );
    });
}

/// A renderer on the caller's device renders exactly what a renderer on its own
/// device renders, validation on the caller's instance stays silent, and the
/// caller's device works after the renderer is gone.
#[test]
fn interop_renders_on_the_callers_device() {
    let filter = std::env::var("LIGHTSUM_DEVICE").ok();
    let app = ash_device::AppDevice::new(filter.as_deref(), true).expect("a Vulkan device");
    let s = scene();
    let settings = tiled(32, 24);
    let embedded = {
        let mut r =
            unsafe { Renderer::from_vulkan(app.handles(), &ContextOptions::default()) }.unwrap();
        assert_eq!(r.device_info().name, app.name);
        let f = r.render(&s, &settings).unwrap();
        assert!(r.live_allocations() > 0);
        f
    };
    let own = with_renderer(|r| r.render(&s, &settings).unwrap());
    assert_close(&embedded.hdr, &own.hdr, "embedded");
    unsafe {
        use lightsum::interop::ash::vk;
        let fence = app
            .device
            .create_fence(&vk::FenceCreateInfo::default(), None)
            .unwrap();
        app.device.destroy_fence(fence, None);
        app.device.device_wait_idle().unwrap();
    }
    // Objects the renderer failed to destroy would be reported here, when the
    // application destroys its device.
    let log = app.messages.clone();
    drop(app);
    let messages = log.lock().unwrap().clone();
    assert!(messages.is_empty(), "validation: {messages:#?}");
}

#[test]
fn interop_rejects_a_queue_family_without_graphics_and_compute() {
    let filter = std::env::var("LIGHTSUM_DEVICE").ok();
    let app = ash_device::AppDevice::new(filter.as_deref(), false).expect("a Vulkan device");
    let mut handles = app.handles();
    handles.queue_family_index = 99;
    let e = unsafe { Renderer::from_vulkan(handles, &ContextOptions::default()) }
        .err()
        .expect("family 99 does not exist");
    assert!(e.to_string().contains("queue_family_index"), "{e}");
}

#[test]
fn other_entry_points_validate_their_input() {
    let mut options = ContextOptions::from_env().unwrap();
    options.fence_timeout = std::time::Duration::ZERO;
    let e = Renderer::new(&options).err().expect("a zero fence timeout");
    assert!(e.to_string().contains("fence_timeout"), "{e}");
    with_renderer(|r| {
        let figure = &lightsum::gallery::figures()[0];
        for panel in [0, 15, 2049] {
            let e = lightsum::gallery::render_figure(r, figure, panel).unwrap_err();
            assert!(e.to_string().contains("panel"), "{panel}: {e}");
        }
        let mut s = Scene::single_sphere();
        let e = s.add_random_lights(usize::MAX, 1).unwrap_err();
        assert!(e.is_input_error(), "{e}");
        assert_eq!(s.lights.len(), 1);
        let settings = RenderSettings {
            tonemap: lightsum::Tonemap {
                exposure: f32::NAN,
                ..Default::default()
            },
            ..RenderSettings::new(8, 8)
        };
        let e = settings.validate_for(r.device_info()).unwrap_err();
        assert!(e.to_string().contains("exposure"), "{e}");
    });
}

/// GPU timestamps bracket the work between them also after a frame has been drawn:
/// llvmpipe takes a timestamp when the raster batch holding it is flushed, and a
/// compute-only submission after a frame used to read back as a few microseconds
/// (a roofline of 10⁵–10⁶ GFLOP/s).
#[test]
fn the_roofline_measured_after_a_frame_matches_the_one_before() {
    with_renderer(|r| {
        let before = r.measure_roofline(3).expect("roofline");
        r.render(&scene(), &tiled(64, 48)).expect("render");
        let after = r.measure_roofline(3).expect("roofline");
        assert!(
            after < 4.0 * before && after > before / 4.0,
            "roofline {before:.1} GFLOP/s before a frame, {after:.1} after"
        );
    });
}

/// A 4×4 checker of two colours (sRGB bytes).
fn checker() -> lightsum::scene::Texture {
    let rgba = (0..16)
        .flat_map(|i| {
            if (i % 4 + i / 4) % 2 == 0 {
                [230, 40, 40, 255]
            } else {
                [40, 200, 60, 255]
            }
        })
        .collect();
    lightsum::scene::Texture {
        name: "checker".into(),
        width: 4,
        height: 4,
        rgba,
    }
}

/// A material update that gives an object a texture, or takes it away, draws what a
/// fresh upload of the updated scene draws (the object buffer holds the texture and
/// the draws pick their pipeline by it).
#[test]
fn a_material_given_or_losing_a_texture_draws_what_a_fresh_upload_draws() {
    with_renderer(|r| {
        let mut s = scene();
        s.textures = vec![checker()];
        r.set_scene(&s).unwrap();
        let plain = r.draw(&tiled(40, 30)).unwrap();
        s.materials[1].texture = Some(0);
        r.update_materials(&s.materials).unwrap();
        let textured = r.draw(&tiled(40, 30)).unwrap();
        assert_ne!(textured.hdr, plain.hdr, "the texture changed nothing");
        let fresh = r.render(&s, &tiled(40, 30)).unwrap();
        assert_close(&textured.hdr, &fresh.hdr, "textured");
        r.set_scene(&s).unwrap();
        s.materials[1].texture = None;
        r.update_materials(&s.materials).unwrap();
        let untextured = r.draw(&tiled(40, 30)).unwrap();
        assert_close(&untextured.hdr, &plain.hdr, "texture taken away");
    });
}

/// A frame that does not read the G-buffer back leaves the tangent and albedo
/// attachments out where no surface needs them (the default scene), and keeps them
/// where one does (a texture, vertex colours, Ward's anisotropic lobe): either way,
/// and in every culling mode (the culling passes read the lean G-buffer too), the
/// image is the one a frame that reads the G-buffer back renders.
#[test]
fn frames_without_g_buffer_readback_render_the_same_image() {
    let default = Scene::default_scene();
    assert!(!default.needs_tangent_or_albedo());
    let mut textured = scene();
    textured.textures = vec![checker()];
    textured.materials[1].texture = Some(0);
    let mut coloured = scene();
    for (i, v) in coloured.meshes[1].vertices.iter_mut().enumerate() {
        v.color = glam::Vec4::new(1.0, 0.5 + 0.5 * (i % 2) as f32, 0.3, 1.0);
    }
    let mut ward = scene();
    ward.materials[1] = Material::ward("brushed", Vec3::splat(0.2), Vec3::splat(0.6), 0.1, 0.5);
    for s in [&textured, &coloured, &ward] {
        assert!(s.needs_tangent_or_albedo());
    }
    with_renderer(|r| {
        for (name, s) in [
            ("default", &default),
            ("textured", &textured),
            ("vertex colours", &coloured),
            ("ward", &ward),
        ] {
            for mode in [CullMode::Naive, CullMode::Tiled, CullMode::Clustered] {
                let settings = RenderSettings {
                    culling: Culling {
                        mode,
                        ..Culling::default()
                    },
                    ..RenderSettings::new(64, 48)
                };
                let without = r.render(s, &settings).unwrap();
                assert!(without.gbuffer.is_none());
                let with = r
                    .render(
                        s,
                        &RenderSettings {
                            read_gbuffer: true,
                            ..settings
                        },
                    )
                    .unwrap();
                assert!(
                    with.hdr
                        .iter()
                        .filter(|p| p[0] + p[1] + p[2] > 0.05)
                        .count()
                        > 500,
                    "{name}: too little is lit"
                );
                assert_close(&without.hdr, &with.hdr, name);
                assert_eq!(without.ldr, with.ldr, "{name}");
            }
        }
    });
}

/// `draw` reads back only what it is asked for (the HDR image, the 8-bit one, the
/// error bound), and the images it reads are the same whichever it reads; the 8-bit
/// image is the tonemapping of the HDR one whichever pass tonemapped it (the last
/// shade dispatch, of two here, or the far field).
#[test]
fn draw_reads_back_only_what_it_is_asked_for() {
    use lightsum::reference::tonemap;
    use lightsum::{ToneOperator, Tonemap};
    with_renderer(|r| {
        let mut scene = Scene::default_scene();
        // More lights than one shade dispatch sums (shade::LIGHTS_PER_DISPATCH).
        scene.add_random_lights(8000, 7).unwrap();
        r.set_scene(&scene).unwrap();
        let (w, h) = (24, 16);
        for mode in [CullMode::Naive, CullMode::Tiled] {
            let all = RenderSettings {
                culling: Culling {
                    mode,
                    ..Culling::default()
                },
                tonemap: Tonemap {
                    operator: ToneOperator::Reinhard,
                    exposure: 1.5,
                },
                ..RenderSettings::new(w, h)
            };
            let both = r.draw(&all).unwrap();
            assert_eq!((both.hdr.len(), both.ldr.len()), (384, 384));
            assert_eq!(both.error_bound.is_some(), mode != CullMode::Naive);
            // The same bytes as the host's tonemap of the HDR values (the shaders'
            // f32 operations, then the exact curve from a table); on a GPU, whose
            // quotient may differ in its last bit, within one code value.
            let slack = if r.device_info().is_cpu() { 0 } else { 1 };
            for (i, (hdr, ldr)) in both.hdr.iter().zip(&both.ldr).enumerate() {
                let expected = tonemap([hdr[0], hdr[1], hdr[2]], &all.tonemap);
                for c in 0..3 {
                    assert!(
                        expected[c].abs_diff(ldr[c]) <= slack,
                        "{mode:?} pixel {i}: 8-bit {ldr:?}, tonemapped HDR {expected:?}"
                    );
                }
            }
            let ldr_only = RenderSettings {
                read_hdr: false,
                read_error_bound: false,
                ..all
            };
            // Naive sums every pixel's lights in one order: the same bits every frame.
            // The culled lists are filled with atomics, so a pixel may sum its lights
            // in another order from frame to frame: the same image to float rounding.
            let exact = mode == CullMode::Naive;
            let f = r.draw(&ldr_only).unwrap();
            assert!(f.hdr.is_empty() && f.error_bound.is_none());
            for (i, (a, b)) in f.ldr.iter().zip(&both.ldr).enumerate() {
                for c in 0..4 {
                    let allowed = if exact { 0 } else { 1 };
                    assert!(
                        a[c].abs_diff(b[c]) <= allowed,
                        "{mode:?} pixel {i}: 8-bit {a:?}, before {b:?}"
                    );
                }
            }
            let hdr_only = RenderSettings {
                read_ldr: false,
                ..all
            };
            let f = r.draw(&hdr_only).unwrap();
            assert!(f.ldr.is_empty());
            assert_eq!(f.hdr.len(), both.hdr.len());
            for (i, (a, b)) in f.hdr.iter().zip(&both.hdr).enumerate() {
                // Alpha counts the lights summed: exact in every mode.
                assert_eq!(a[3], b[3], "{mode:?} pixel {i}: another light count");
                for c in 0..3 {
                    let allowed = if exact { 0.0 } else { 1e-5 * b[c].abs() + 1e-7 };
                    assert!(
                        (a[c] - b[c]).abs() <= allowed,
                        "{mode:?} pixel {i}: HDR {a:?}, before {b:?}"
                    );
                }
            }
        }
    });
}
