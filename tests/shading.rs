//! The lighting compute pass against the CPU reference and closed forms, on the test
//! device with validation on. Each test checks the image is not trivially dark.

use crate::common;

use common::*;
use glam::Vec3;
use lightsum::scene::{Attenuation, Light, Material, ShadingModel, SplitMix64};
use lightsum::{ContextOptions, CullMode, Culling, RenderSettings, Renderer, Scene, Validation};

const W: u32 = 96;
const H: u32 = 72;

fn plastic() -> Material {
    Material::plastic("orange plastic", Vec3::new(0.9, 0.4, 0.1), 0.7, 24.0)
}

fn ground() -> Material {
    Material::plastic("ground", Vec3::splat(0.5), 0.3, 8.0)
}

#[test]
fn point_lights_each_attenuation_form() {
    with_renderer(|r| {
        for (label, attenuation) in [
            ("none", Attenuation::None),
            ("inverse_square", Attenuation::InverseSquare { r_min: 0.3 }),
            (
                "polynomial",
                Attenuation::Polynomial {
                    a1: 0.5,
                    a2: 0.3,
                    a3: 0.2,
                },
            ),
            // KHR_lights_punctual's window: the light fades out within the view.
            (
                "windowed",
                Attenuation::Windowed {
                    r_min: 0.3,
                    range: 4.0,
                },
            ),
        ] {
            let mut scene = stage(ground(), plastic());
            let intensity = if attenuation == Attenuation::None {
                0.4
            } else {
                3.0
            };
            scene.lights = vec![
                Light::point(
                    Vec3::new(2.0, 2.5, 2.0),
                    Vec3::new(1.0, 0.9, 0.8) * intensity,
                    attenuation,
                ),
                Light::point(
                    Vec3::new(-2.0, 1.0, 1.0),
                    Vec3::new(0.2, 0.4, 1.0) * intensity,
                    attenuation,
                ),
            ];
            let (frame, cmp) = render_and_compare(r, &format!("point_{label}"), &scene, W, H);
            assert!(
                cmp.covered > (W * H / 2) as usize,
                "{label}: the stage should fill the view"
            );
            assert!(
                lit_fraction(&frame, 0.3) > 0.3,
                "{label}: too dark to test anything"
            );
        }
    });
}

#[test]
fn directional_light_phong_and_blinn_phong() {
    with_renderer(|r| {
        for model in [ShadingModel::Phong, ShadingModel::BlinnPhong] {
            let mut scene = stage(ground().with_model(model), plastic().with_model(model));
            scene.lights = vec![Light::directional(
                Vec3::new(-0.5, -1.0, -0.7),
                Vec3::new(0.9, 0.85, 0.8),
            )];
            let (frame, _) = render_and_compare(r, &format!("directional_{model:?}"), &scene, W, H);
            assert!(lit_fraction(&frame, 0.4) > 0.5);
        }
    });
}

#[test]
fn spot_light_cone_each_attenuation_form() {
    with_renderer(|r| {
        for (label, attenuation) in [
            ("none", Attenuation::None),
            ("inverse_square", Attenuation::InverseSquare { r_min: 0.5 }),
            (
                "polynomial",
                Attenuation::Polynomial {
                    a1: 1.0,
                    a2: 0.0,
                    a3: 0.1,
                },
            ),
        ] {
            let mut scene = stage(ground(), plastic());
            scene.ambient = Vec3::ZERO;
            scene.lights = vec![Light::spot(
                Vec3::new(1.5, 4.0, 1.0),
                Vec3::new(-1.5, -4.0, -1.0),
                25.0,
                4.0,
                Vec3::splat(if attenuation == Attenuation::None {
                    1.0
                } else {
                    8.0
                }),
                attenuation,
            )];
            let (frame, _) = render_and_compare(r, &format!("spot_{label}"), &scene, W, H);
            // The cone lights part of the stage and leaves the rest black.
            let lit = lit_fraction(&frame, 0.05);
            assert!(
                lit > 0.15 && lit < 0.85,
                "{label}: lit fraction {lit}: no visible cone"
            );
        }
    });
}

#[test]
fn emission_ambient_and_background_without_lights() {
    with_renderer(|r| {
        let glowing = plastic().with_emission(Vec3::new(0.3, 0.1, 0.6));
        let scene = stage(ground(), glowing);
        let (frame, _) = render_and_compare(r, "no_lights", &scene, W, H);
        let gb = frame.gbuffer.as_ref().unwrap();
        for (i, px) in frame.hdr.iter().enumerate() {
            let expected = match gb.material[i] {
                0 => Vec3::splat(0.5 * 0.05),
                1 => Vec3::new(0.3, 0.1, 0.6) + Vec3::new(0.9, 0.4, 0.1) * 0.05,
                _ => scene.background,
            };
            for c in 0..3 {
                assert!(
                    (px[c] - expected[c]).abs() <= 1e-6,
                    "pixel {i}: {px:?} vs {expected}"
                );
            }
        }
    });
}

/// `n` lights of every kind (directional, spot, point) and attenuation form, at random
/// over the stage.
fn lights_of_every_kind(n: usize, seed: u64) -> Vec<Light> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|i| {
            let p = Vec3::new(
                rng.range(-4.0, 4.0),
                rng.range(0.1, 4.0),
                rng.range(-4.0, 4.0),
            );
            let color = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.2;
            let attenuation = match i % 3 {
                0 => Attenuation::None,
                1 => Attenuation::InverseSquare { r_min: 0.2 },
                _ => Attenuation::Polynomial {
                    a1: 1.0,
                    a2: 0.5,
                    a3: 0.5,
                },
            };
            match i % 5 {
                0 => Light::directional(-p, color * 0.05),
                1 => Light::spot(
                    p,
                    Vec3::new(0.0, 0.6, 0.0) - p,
                    rng.range(5.0, 90.0),
                    rng.range(0.0, 20.0),
                    color * 4.0,
                    attenuation,
                ),
                _ => Light::point(p, color, attenuation),
            }
        })
        .collect()
}

#[test]
fn many_random_lights_of_every_kind() {
    with_renderer(|r| {
        let mut scene = stage(ground(), plastic().with_model(ShadingModel::BlinnPhong));
        scene.lights = lights_of_every_kind(300, 7);
        let (frame, cmp) = render_and_compare(r, "many_lights", &scene, W, H);
        assert!(lit_fraction(&frame, 0.3) > 0.5);
        eprintln!(
            "many_lights: worst |gpu-ref|/tolerance = {:.3}, max abs {:.2e}",
            cmp.worst_ratio, cmp.max_abs
        );
    });
}

/// The specialization constants applied to the SPIR-V by lightsum (the default,
/// `ContextOptions::specialize_spirv`) draw what the driver draws from the whole module
/// and the constants: in every culling mode, on a scene of two reflection models and
/// every kind of light. Naive frames are equal bit for bit; the culled modes' light
/// lists are built with atomics, whose order changes the sums' last bits from run to
/// run, so they are compared to 10⁻⁵.
#[test]
fn specialized_spirv_draws_what_the_driver_specializes() {
    let mut scene = stage(
        Material::ward("brushed", Vec3::splat(0.3), Vec3::splat(0.5), 0.15, 0.4),
        Material::cook_torrance(
            "copper",
            Vec3::splat(0.1),
            Vec3::new(0.95, 0.64, 0.54),
            0.3,
            true,
        ),
    );
    scene.lights = lights_of_every_kind(200, 11);
    let modes = [
        CullMode::Naive,
        CullMode::Tiled,
        CullMode::Clustered,
        CullMode::Lightcuts,
    ];
    let frames = |specialize_spirv: bool| {
        let mut options = ContextOptions::from_env().expect("LIGHTSUM_* environment");
        options.validation = Validation::Synchronization;
        options.specialize_spirv = specialize_spirv;
        let mut r = Renderer::new(&options).expect("a renderer");
        let log = r.validation_log();
        let frames: Vec<_> = modes
            .iter()
            .map(|&mode| {
                let settings = RenderSettings {
                    culling: Culling {
                        mode,
                        ..Culling::default()
                    },
                    read_gbuffer: true,
                    ..RenderSettings::new(48, 36)
                };
                r.render(&scene, &settings).expect("a frame")
            })
            .collect();
        drop(r);
        assert_no_validation_messages(&log);
        frames
    };
    let (ours, drivers) = (frames(true), frames(false));
    for ((mode, a), b) in modes.iter().zip(&ours).zip(&drivers) {
        assert!(lit_fraction(a, 0.1) > 0.5, "{}: too dark", mode.name());
        for (i, (p, q)) in a.hdr.iter().zip(&b.hdr).enumerate() {
            for c in 0..3 {
                let close = if *mode == CullMode::Naive {
                    p[c].to_bits() == q[c].to_bits()
                } else {
                    (p[c] - q[c]).abs() <= 1e-5 * p[c].abs().max(q[c].abs()) + 1e-9
                };
                assert!(
                    close,
                    "{}: pixel {i} channel {c}: {} specialized by lightsum, {} by the driver",
                    mode.name(),
                    p[c],
                    q[c]
                );
            }
        }
    }
}

#[test]
fn the_default_scene_matches_the_reference() {
    with_renderer(|r| {
        let scene = Scene::default_scene();
        let (frame, cmp) = render_and_compare(r, "default_scene", &scene, 128, 72);
        assert!(lit_fraction(&frame, 0.2) > 0.5);
        eprintln!(
            "default scene: worst |gpu-ref|/tolerance = {:.3}",
            cmp.worst_ratio
        );
    });
}

/// Closed form: a plane facing up under a directional light straight down is lit
/// ρ_a·I_a + ρ_d·I everywhere; under a point light at height h with 1/r²
/// attenuation it is ρ_d·I·h/d³ (cos φ = h/d, att = 1/d²) at distance d.
#[test]
fn plane_closed_forms() {
    with_renderer(|r| {
        let mut matte = Material::plastic("matte", Vec3::new(0.6, 0.5, 0.4), 0.0, 1.0);
        matte.specular = Vec3::ZERO;
        let mut scene = stage(matte.clone(), matte);
        scene.objects.truncate(1);
        scene.lights = vec![Light::directional(-Vec3::Y, Vec3::new(1.0, 2.0, 0.5))];
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(W, H)
        };
        let frame = r.render(&scene, &settings).unwrap();
        let gb = frame.gbuffer.as_ref().unwrap();
        let expected =
            Vec3::new(0.6, 0.5, 0.4) * 0.05 + Vec3::new(0.6, 0.5, 0.4) * Vec3::new(1.0, 2.0, 0.5);
        let mut checked = 0;
        for (i, px) in frame.hdr.iter().enumerate() {
            if gb.material[i] == 0 {
                checked += 1;
                for c in 0..3 {
                    assert!(
                        (px[c] - expected[c]).abs() <= 4e-6 * expected[c],
                        "{px:?} vs {expected}"
                    );
                }
            }
        }
        assert!(checked > (W * H / 2) as usize);

        let h = 1.5f32;
        scene.ambient = Vec3::ZERO;
        scene.lights = vec![Light::point(
            Vec3::new(0.3, h, 0.2),
            Vec3::splat(2.0),
            Attenuation::InverseSquare { r_min: 0.01 },
        )];
        let frame = r.render(&scene, &settings).unwrap();
        let gb = frame.gbuffer.as_ref().unwrap();
        for (i, px) in frame.hdr.iter().enumerate() {
            if gb.material[i] == 0 {
                let p = Vec3::from_slice(&gb.position[i][..3]);
                let d = (Vec3::new(0.3, h, 0.2) - p).length();
                let e = 0.6 * 2.0 * h / (d * d * d);
                assert!((px[0] - e).abs() <= 1e-5 * e, "at {p}: {} vs {e}", px[0]);
            }
        }
    });
}

/// The picture is upright and not mirrored: light from above and the right lights
/// the top and right of a sphere, and the G-buffer's centre pixel faces the camera.
#[test]
fn image_orientation() {
    with_renderer(|r| {
        let mut scene = Scene::single_sphere();
        scene.ambient = Vec3::ZERO;
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(64, 64)
        };
        let brightness = |frame: &lightsum::Frame,
                          rows: std::ops::Range<u32>,
                          cols: std::ops::Range<u32>|
         -> f32 {
            let mut sum = 0.0;
            for y in rows {
                for x in cols.clone() {
                    sum += frame.hdr[(y * 64 + x) as usize][..3].iter().sum::<f32>();
                }
            }
            sum
        };
        scene.lights = vec![Light::directional(-Vec3::Y, Vec3::ONE)];
        let top_lit = r.render(&scene, &settings).unwrap();
        assert!(
            brightness(&top_lit, 0..32, 0..64)
                > 10.0 * brightness(&top_lit, 32..64, 0..64).max(1e-3)
        );
        scene.lights = vec![Light::directional(-Vec3::X, Vec3::ONE)];
        let right_lit = r.render(&scene, &settings).unwrap();
        assert!(
            brightness(&right_lit, 0..64, 32..64)
                > 10.0 * brightness(&right_lit, 0..64, 0..32).max(1e-3)
        );

        let gb = right_lit.gbuffer.as_ref().unwrap();
        let centre = (32 * 64 + 32) as usize;
        let n = Vec3::from_slice(&gb.normal[centre][..3]);
        let p = Vec3::from_slice(&gb.position[centre][..3]);
        assert!(n.dot(Vec3::Z) > 0.99, "centre normal {n}");
        assert!((p - Vec3::Z).length() < 0.05, "centre position {p}");
        assert_eq!(gb.position[0][3], 0.0, "corner is background");
    });
}

/// Only the images that persist between frames stay allocated; teardown destroys
/// everything (a leaked object is a validation error when the device is destroyed).
#[test]
fn resources_are_released() {
    with_renderer(|r| {
        let scene = Scene::single_sphere();
        let before = r.live_allocations();
        for size in [(32, 32), (48, 16), (48, 16)] {
            r.render(
                &scene,
                &RenderSettings {
                    read_gbuffer: true,
                    ..RenderSettings::new(size.0, size.1)
                },
            )
            .unwrap();
        }
        // Eight render targets persist (four G-buffer colour images, depth, HDR, LDR,
        // the placeholder of the optional attachments, which this scene does not
        // need), the thirteen culling buffers made with them (tile bounds, occupancy,
        // counts, offsets, list, block boxes, refined lists and their lengths,
        // survivors, candidates and the count pass's dispatch, statistics, frame),
        // the HDR and LDR readback buffers and the
        // four G-buffer readback buffers; and the scene's vertices, indices, objects,
        // materials, lights, white texel and surface materials (its maps). A resize
        // or a new scene replaces its set; nothing accumulates.
        assert_eq!(r.live_allocations(), before + 8 + 13 + 2 + 4 + 7);
        r.render(&scene, &RenderSettings::new(48, 16)).unwrap();
        assert_eq!(r.live_allocations(), before + 8 + 13 + 2 + 4 + 7);
    });
}

#[test]
fn invalid_input_is_an_error_not_a_panic() {
    with_renderer(|r| {
        let mut scene = Scene::single_sphere();
        scene.lights[0].intensity = Vec3::new(f32::NAN, 1.0, 1.0);
        let e = r.render(&scene, &RenderSettings::new(8, 8)).unwrap_err();
        assert!(e.to_string().contains("lights[0].intensity"), "{e}");
        let scene = Scene::single_sphere();
        let e = r.render(&scene, &RenderSettings::new(0, 8)).unwrap_err();
        assert!(e.to_string().contains("width"), "{e}");
        let mut bad = scene.clone();
        bad.materials[0].shininess = 0.5;
        assert!(r
            .render(&bad, &RenderSettings::new(8, 8))
            .unwrap_err()
            .to_string()
            .contains("shininess"));
        let mut bad = scene.clone();
        bad.objects[0].material = 3;
        assert!(r
            .render(&bad, &RenderSettings::new(8, 8))
            .unwrap_err()
            .to_string()
            .contains("objects[0].material"));
        // The renderer still works afterwards.
        r.render(&scene, &RenderSettings::new(8, 8)).unwrap();
    });
}

/// The light buffer has no fixed maximum: a million lights are summed at every pixel
/// and agree with the reference.
#[test]
fn a_million_lights() {
    with_renderer(|r| {
        let mut scene = stage(ground(), plastic());
        scene.lights = point_lights(
            1_000_000,
            1_000_000,
            in_box(Vec3::new(-6.0, 0.2, -6.0), Vec3::new(6.0, 5.0, 6.0)),
            2e-5,
            Attenuation::InverseSquare { r_min: 0.1 },
        );
        let (frame, cmp) = render_and_compare(r, "million_lights", &scene, 16, 12);
        assert!(lit_fraction(&frame, 0.05) > 0.5);
        eprintln!(
            "million lights: worst |gpu-ref|/tolerance = {:.3}",
            cmp.worst_ratio
        );
    });
}

/// The packed G-buffer holds each pixel's normal and tangent within the stated
/// worst angular error of the exact ones (planes in 48 orientations, whose
/// interpolated normal and tangent are the rotated +y and +x, bitangent sign
/// included), so the GPU's encoder is checked, not only the host's decoder.
#[test]
fn packed_normals_and_tangents_are_within_the_stated_error() {
    use glam::{Mat4, Quat};
    use lightsum::renderer::gbuffer_codec::{NORMAL_MAX_ERROR_DEG, TANGENT_MAX_ERROR_DEG};
    use lightsum::scene::{Camera, Mesh, Object};
    with_renderer(|r| {
        let mut rng = SplitMix64::new(18);
        // Small enough that every point lies nearer its own plane's centre.
        let mut mirrored = Mesh::plane(0.4);
        for v in &mut mirrored.vertices {
            v.tangent.w = -1.0;
        }
        let mut scene = Scene::single_sphere();
        scene.meshes = vec![Mesh::plane(0.4), mirrored];
        let mut rotations = Vec::new();
        scene.objects = (0..48)
            .map(|i| {
                let axis = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 1.0).normalize();
                let q = Quat::from_axis_angle(axis, rng.range(0.2, 1.3));
                rotations.push(q);
                let at = Vec3::new((i % 8) as f32 - 3.5, (i / 8) as f32 - 2.5, 0.0) * 0.6;
                Object {
                    mesh: i % 2,
                    // Stood up to face the camera (+z), then turned.
                    transform: Mat4::from_translation(at)
                        * Mat4::from_quat(q * Quat::from_rotation_x(std::f32::consts::FRAC_PI_2)),
                    material: 0,
                }
            })
            .collect();
        scene.camera = Camera::look_at(Vec3::new(0.0, 0.0, 6.0), Vec3::ZERO);
        let (w, h) = (256, 192);
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(w, h)
        };
        let frame = r.render(&scene, &settings).unwrap();
        let gb = frame.gbuffer.as_ref().unwrap();
        let angle = |a: Vec3, b: Vec3| a.as_dvec3().angle_between(b.as_dvec3()).to_degrees();
        // Rounding of the interpolated f32 vectors themselves.
        let slack = 1e-4;
        let (mut worst_n, mut worst_t, mut covered) = (0.0f64, 0.0f64, 0);
        let stood = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        for i in 0..gb.material.len() {
            if gb.position[i][3] == 0.0 {
                continue;
            }
            let p = Vec3::from_slice(&gb.position[i][..3]);
            // The plane it lies on: the nearest centre.
            let (cx, cy) = (((p.x / 0.6) + 3.5).round(), ((p.y / 0.6) + 2.5).round());
            let k = (cy as usize) * 8 + cx as usize;
            let q = rotations[k] * stood;
            let mut n = q * Vec3::Y;
            if n.dot(scene.camera.position - p) < 0.0 {
                n = -n; // seen from behind: two-sided, the normal flips
            }
            let t = q * Vec3::X;
            covered += 1;
            let got_n = Vec3::from_slice(&gb.normal[i][..3]);
            let got_t = Vec3::from_slice(&gb.tangent[i][..3]);
            worst_n = worst_n.max(angle(got_n, n));
            worst_t = worst_t.max(angle(got_t, t));
            // The bitangent's sign is the mesh's handedness (y = w (n × x) with the
            // normal as drawn).
            let expected_w = if k % 2 == 1 { -1.0 } else { 1.0 };
            assert_eq!(gb.tangent[i][3], expected_w, "pixel {i}: bitangent sign");
        }
        eprintln!("{covered} pixels: normal within {worst_n:.5}°, tangent within {worst_t:.5}°");
        assert!(covered > 5000, "{covered} pixels covered");
        assert!(
            worst_n <= NORMAL_MAX_ERROR_DEG + slack,
            "normal off by {worst_n}°"
        );
        assert!(
            worst_t <= TANGENT_MAX_ERROR_DEG + slack,
            "tangent off by {worst_t}°"
        );
    });
}
