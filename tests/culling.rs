//! Light culling against naive summation: no light is ever dropped, and the culled
//! image differs from the naive one by no more than the cut-off ε implies.

mod common;

use common::*;
use glam::{DVec3, Mat4, Vec3};
use lightsum::reference;
use lightsum::scene::{Attenuation, Camera, Light, LightKind, Material, Mesh, Object, SplitMix64};
use lightsum::{CullMode, Culling, FarField, Frame, RenderSettings, Renderer, Scene};

const W: u32 = 80;
const H: u32 = 60;

fn render(r: &mut Renderer, scene: &Scene, mode: CullMode, epsilon: f32) -> Frame {
    let settings = RenderSettings {
        read_gbuffer: true,
        // Dropping the lights beyond their range: what the ε bound is about (the far
        // field's own tests are in tests/farfield.rs).
        culling: Culling {
            mode,
            epsilon,
            far_field: FarField::Drop,
            ..Culling::default()
        },
        ..RenderSettings::new(W, H)
    };
    r.render(scene, &settings).unwrap()
}

fn matte_stage() -> Scene {
    let mut s = stage(
        Material::plastic("ground", Vec3::splat(0.5), 0.3, 8.0),
        Material::plastic("ball", Vec3::new(0.8, 0.4, 0.2), 0.5, 24.0),
    );
    s.ambient = Vec3::ZERO;
    s
}

/// |culled − naive| ≤ Σ over lights beyond their range of (ρ_d + ρ_s)·I·att(d) (each
/// below ε·(ρ_d + ρ_s) by construction of the range), plus both images' float
/// tolerance from the reference.
fn assert_within_epsilon_bound(
    name: &str,
    scene: &Scene,
    naive: &Frame,
    culled: &Frame,
    epsilon: f32,
) {
    let gb = naive.gbuffer.as_ref().unwrap();
    let reference = reference::shade_gbuffer(scene, gb, W, H);
    let ranges: Vec<f32> = scene.lights.iter().map(|l| l.cull_range(epsilon)).collect();
    let mut worst = 0.0f64;
    for i in 0..naive.hdr.len() {
        let m = gb.material[i];
        if gb.position[i][3] == 0.0 {
            continue;
        }
        let mat = &scene.materials[m as usize];
        let reflect = (mat.diffuse + mat.specular).max_element() as f64;
        let p = DVec3::new(
            gb.position[i][0] as f64,
            gb.position[i][1] as f64,
            gb.position[i][2] as f64,
        );
        let mut dropped = 0.0;
        for (l, &range) in scene.lights.iter().zip(&ranges) {
            let pos = match l.kind {
                LightKind::Point { position }
                | LightKind::Spot { position, .. }
                | LightKind::SpotSmooth { position, .. } => position,
                LightKind::Directional { .. } => continue,
            };
            let d = (pos.as_dvec3() - p).length();
            if d > range as f64 {
                dropped += reflect
                    * l.intensity.max_element() as f64
                    * reference::attenuation(&l.attenuation, d);
            }
        }
        for c in 0..3 {
            let diff = (culled.hdr[i][c] - naive.hdr[i][c]).abs() as f64;
            let bound = dropped + 2.0 * reference.tolerance[i][c] as f64 + 1e-7;
            assert!(
                diff <= bound,
                "{name}: pixel {i} channel {c}: |culled − naive| = {diff} > bound {bound}"
            );
            worst = worst.max(diff / bound);
        }
    }
    eprintln!("{name}: worst |culled − naive| / bound = {worst:.3}");
}

/// Inverse-square point lights for these tests (see `common::point_lights`).
fn point_lights(
    n: usize,
    seed: u64,
    place: impl Fn(&mut SplitMix64) -> Vec3,
    intensity: f32,
) -> Vec<Light> {
    common::point_lights(
        n,
        seed,
        place,
        intensity,
        Attenuation::InverseSquare { r_min: 0.05 },
    )
}

#[test]
fn culled_modes_match_naive_within_the_epsilon_bound() {
    with_renderer(|r| {
        let distributions: Vec<(&str, Vec<Light>)> = vec![
            (
                "uniform",
                point_lights(
                    3000,
                    1,
                    |g| Vec3::new(g.range(-4.0, 4.0), g.range(0.05, 2.5), g.range(-4.0, 4.0)),
                    0.003,
                ),
            ),
            (
                "hot_spots",
                point_lights(
                    3000,
                    2,
                    |g| {
                        let centre = [
                            Vec3::new(-1.5, 0.3, 0.5),
                            Vec3::new(1.2, 1.5, -0.5),
                            Vec3::new(0.0, 0.2, 2.0),
                        ][(g.next_u64() % 3) as usize];
                        centre
                            + Vec3::new(g.range(-0.3, 0.3), g.range(-0.2, 0.3), g.range(-0.3, 0.3))
                    },
                    0.01,
                ),
            ),
            (
                "behind_camera_and_inside_geometry",
                point_lights(
                    2000,
                    3,
                    |g| {
                        if g.next_u64() % 2 == 0 {
                            Vec3::new(g.range(-3.0, 3.0), g.range(2.0, 4.0), g.range(5.5, 9.0))
                        } else {
                            Vec3::new(g.range(-0.5, 0.5), g.range(0.6, 1.4), g.range(-0.5, 0.5))
                        }
                    },
                    0.05,
                ),
            ),
        ];
        for (name, lights) in distributions {
            let mut scene = matte_stage();
            scene.lights = lights;
            // A few lights of the other kinds, culled and not.
            scene.lights.push(Light::directional(
                Vec3::new(-0.3, -1.0, -0.2),
                Vec3::splat(0.2),
            ));
            scene.lights.push(Light::spot(
                Vec3::new(1.0, 3.0, 1.0),
                Vec3::new(-1.0, -3.0, -1.0),
                25.0,
                4.0,
                Vec3::splat(2.0),
                Attenuation::InverseSquare { r_min: 0.1 },
            ));
            scene.lights.push(Light::spot_smooth(
                Vec3::new(-1.0, 3.0, 0.0),
                Vec3::new(1.0, -3.0, 0.0),
                10.0,
                20.0,
                Vec3::splat(2.0),
                Attenuation::Polynomial {
                    a1: 1.0,
                    a2: 0.0,
                    a3: 1.0,
                },
            ));
            scene.lights.push(Light::point(
                Vec3::new(0.0, 3.0, 0.0),
                Vec3::splat(0.1),
                Attenuation::None,
            ));
            let epsilon = 1e-3;
            let naive = render(r, &scene, CullMode::Naive, epsilon);
            assert!(lit_fraction(&naive, 0.05) > 0.3, "{name}: too dark");
            for mode in [CullMode::Tiled, CullMode::Clustered] {
                let culled = render(r, &scene, mode, epsilon);
                assert_within_epsilon_bound(
                    &format!("{name}/{}", mode.name()),
                    &scene,
                    &naive,
                    &culled,
                    epsilon,
                );
                let naive_pairs: u64 = naive.lights_per_pixel().map(u64::from).sum();
                let culled_pairs: u64 = culled.lights_per_pixel().map(u64::from).sum();
                // Uniform small lights: culling must evaluate far fewer pairs (the others
                // are about correctness under overlap, not savings).
                if name == "uniform" {
                    assert!(
                        culled_pairs < naive_pairs / 2,
                        "{name}/{}: {culled_pairs} pairs vs naive {naive_pairs}",
                        mode.name()
                    );
                }
            }
        }
    });
}

/// More lights reach every pixel than any fixed list would hold (and than one shade
/// loop may run on llvmpipe): the culled image equals the naive one.
#[test]
fn no_light_is_dropped_when_every_light_covers_every_pixel() {
    with_renderer(|r| {
        let mut scene = matte_stage();
        scene.lights = point_lights(
            40_000,
            5,
            |g| Vec3::new(g.range(-2.0, 2.0), g.range(2.0, 3.0), g.range(-2.0, 2.0)),
            2e-4,
        );
        for l in &mut scene.lights {
            l.attenuation = Attenuation::Windowed {
                r_min: 0.1,
                range: 50.0,
            };
        }
        // ε so small that every light reaches every pixel.
        let naive = render(r, &scene, CullMode::Naive, 1e-12);
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            let culled = render(r, &scene, mode, 1e-12);
            let gb = naive.gbuffer.as_ref().unwrap();
            let reference = reference::shade_gbuffer(&scene, gb, W, H);
            for (i, (a, b)) in naive.hdr.iter().zip(&culled.hdr).enumerate() {
                if gb.position[i][3] == 0.0 {
                    continue;
                }
                assert_eq!(
                    b[3] as usize,
                    scene.lights.len(),
                    "{}: pixel {i} sums {} lights",
                    mode.name(),
                    b[3]
                );
                for c in 0..3 {
                    // Same lights, summed in another order.
                    assert!(
                        (a[c] - b[c]).abs() <= 2.0 * reference.tolerance[i][c],
                        "{}: pixel {i}: {} vs {}",
                        mode.name(),
                        a[c],
                        b[c]
                    );
                }
            }
            assert!(
                culled.list_entries >= scene.lights.len() as u64 * 10,
                "every occupied cell lists every light"
            );
        }
    });
}

/// A surface point's cell holds every light whose range reaches it (the binning is
/// conservative): checked on the CPU against the lights-per-pixel the GPU reports.
#[test]
fn cells_hold_every_light_in_range() {
    with_renderer(|r| {
        let mut scene = matte_stage();
        scene.lights = point_lights(
            5000,
            9,
            |g| Vec3::new(g.range(-5.0, 5.0), g.range(-1.0, 3.0), g.range(-5.0, 6.0)),
            0.01,
        );
        let epsilon = 2e-3;
        let ranges: Vec<f32> = scene.lights.iter().map(|l| l.cull_range(epsilon)).collect();
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            let frame = render(r, &scene, mode, epsilon);
            let gb = frame.gbuffer.as_ref().unwrap();
            for (i, count) in frame.lights_per_pixel().enumerate() {
                if gb.position[i][3] == 0.0 {
                    continue;
                }
                let p = Vec3::from_slice(&gb.position[i][..3]);
                let in_range = scene
                    .lights
                    .iter()
                    .zip(&ranges)
                    .filter(|(l, &rg)| matches!(l.kind, LightKind::Point { position } if position.distance(p) <= rg * 0.999))
                    .count() as u32;
                assert!(
                    count >= in_range,
                    "{}: pixel {i} lists {count} lights, {in_range} reach it",
                    mode.name()
                );
            }
        }
    });
}

/// A light whose bound covers more cells than one binning invocation visits (and than
/// llvmpipe lets one invocation loop over) is still listed in every cell.
#[test]
fn lights_covering_more_cells_than_one_invocation_visits() {
    with_renderer(|r| {
        let mut scene = matte_stage();
        scene.lights = vec![
            Light::point(
                Vec3::new(0.0, 3.0, 1.0),
                Vec3::splat(1.0),
                Attenuation::Windowed {
                    r_min: 0.1,
                    range: 100.0,
                },
            ),
            Light::spot(
                Vec3::new(0.0, 5.0, 0.0),
                -Vec3::Y,
                80.0,
                1.0,
                Vec3::splat(1.0),
                Attenuation::Windowed {
                    r_min: 0.1,
                    range: 100.0,
                },
            ),
        ];
        // 1024×640: 64 × 40 tiles × 24 slices = 61,440 clusters, 2 lights each.
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            let settings = RenderSettings {
                culling: Culling {
                    mode,
                    epsilon: 1e-9,
                    ..Culling::default()
                },
                ..RenderSettings::new(1024, 640)
            };
            let frame = r.render(&scene, &settings).unwrap();
            let covered: Vec<u32> = frame.lights_per_pixel().filter(|&c| c > 0).collect();
            assert!(covered.len() > 300_000);
            assert!(
                covered.iter().all(|&c| c == 2),
                "{}: some pixel lost a light",
                mode.name()
            );
        }
    });
}

/// A light with more cells than one binning invocation visits, none of whose first
/// invocation's cells holds geometry, is still listed where its later cells do: the
/// fill pass visits only the lights the count pass kept, and it must keep this one.
/// A small ball near the camera sets the nearest depth, a wall 80 away the farthest;
/// the big light's depth interval starts at about 9.6 (slice 11 of 24), so its first
/// 32,768 cells (96 × 60 tiles × 5.7 slices) lie in empty space in front of the wall.
#[test]
fn a_light_whose_first_cells_are_empty_is_listed_in_its_later_ones() {
    with_renderer(|r| {
        let matte = Material::plastic("matte", Vec3::splat(0.5), 0.0, 8.0);
        let scene = Scene {
            meshes: vec![Mesh::uv_sphere(16, 8), Mesh::plane(200.0)],
            objects: vec![
                Object {
                    mesh: 0,
                    transform: Mat4::from_translation(Vec3::new(0.0, 0.0, -2.0))
                        * Mat4::from_scale(Vec3::splat(0.3)),
                    material: 0,
                },
                Object {
                    mesh: 1,
                    transform: Mat4::from_translation(Vec3::new(0.0, 0.0, -80.0))
                        * Mat4::from_rotation_x(std::f32::consts::FRAC_PI_2),
                    material: 0,
                },
            ],
            materials: vec![matte],
            lights: vec![
                // Index 0, so that a list entry left unwritten (zero) names a light
                // that does not reach the wall.
                Light::point(
                    Vec3::new(0.4, 0.4, -1.4),
                    Vec3::splat(0.5),
                    Attenuation::Windowed {
                        r_min: 0.05,
                        range: 1.0,
                    },
                ),
                Light::point(
                    Vec3::new(0.0, 0.0, -60.0),
                    Vec3::splat(400.0),
                    Attenuation::Windowed {
                        r_min: 0.1,
                        range: 50.4,
                    },
                ),
            ],
            camera: Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0)),
            ambient: Vec3::ZERO,
            background: Vec3::ZERO,
            textures: Vec::new(),
        };
        let (w, h) = (1536, 960);
        let mut frame = |mode| {
            let settings = RenderSettings {
                culling: Culling {
                    mode,
                    epsilon: 1e-9,
                    ..Culling::default()
                },
                ..RenderSettings::new(w, h)
            };
            r.render(&scene, &settings).unwrap()
        };
        let naive = frame(CullMode::Naive);
        let clustered = frame(CullMode::Clustered);
        let mut lit = 0;
        for (i, (a, b)) in naive.hdr.iter().zip(&clustered.hdr).enumerate() {
            for c in 0..3 {
                assert!(
                    (a[c] - b[c]).abs() <= 1e-5 * a[c].abs().max(1.0),
                    "pixel ({}, {}) channel {c}: naive {} clustered {}",
                    i % w as usize,
                    i / w as usize,
                    a[c],
                    b[c]
                );
            }
            lit += usize::from(a[0] > 0.02);
        }
        // Most of the wall is in the big light's range.
        assert!(lit > (w * h / 2) as usize, "only {lit} pixels lit");
    });
}

/// Pixels of two reflection models in one subgroup (the ball's silhouette against the
/// ground, both models in most blocks along it): the shade pass runs each model's
/// loop for the whole subgroup and keeps, per pixel, its own model's sum. The naive
/// image matches the CPU reference, culled images stay within the bound of naive,
/// and pixels of both models are lit.
#[test]
fn two_models_in_one_frame_match_the_reference_and_naive() {
    with_renderer(|r| {
        let mut scene = matte_stage();
        scene.materials[1].model = lightsum::scene::ShadingModel::BlinnPhong;
        scene.lights = point_lights(
            2000,
            7,
            |g| Vec3::new(g.range(-3.0, 3.0), g.range(0.05, 2.5), g.range(-3.0, 3.0)),
            0.01,
        );
        let epsilon = 1e-3;
        let naive = render(r, &scene, CullMode::Naive, epsilon);
        let gb = naive.gbuffer.as_ref().unwrap();
        for material in [0, 1] {
            let lit = (0..naive.hdr.len())
                .filter(|&i| gb.position[i][3] != 0.0 && gb.material[i] == material)
                .filter(|&i| naive.hdr[i][..3].iter().sum::<f32>() > 0.01)
                .count();
            assert!(lit > 200, "material {material}: {lit} lit pixels");
        }
        let reference = reference::shade_gbuffer(&scene, gb, W, H);
        assert_matches_reference("two_models/naive", &naive, &reference);
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            let culled = render(r, &scene, mode, epsilon);
            assert_within_epsilon_bound(
                &format!("two_models/{}", mode.name()),
                &scene,
                &naive,
                &culled,
                epsilon,
            );
        }
    });
}
