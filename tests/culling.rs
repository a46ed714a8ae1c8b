//! Light culling against naive summation: no light is ever dropped, and the culled
//! image differs from the naive one by no more than the cut-off ε implies.

use crate::common;

use common::*;
use glam::{DVec3, Mat4, Vec2, Vec3};
use lightsum::reference;
use lightsum::renderer::LightLists;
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
/// tolerance from `reference` (the CPU reference of naive's G-buffer).
fn assert_within_epsilon_bound(
    name: &str,
    scene: &Scene,
    naive: &Frame,
    reference: &reference::ReferenceImage,
    culled: &Frame,
    epsilon: f32,
) {
    let gb = naive.gbuffer.as_ref().unwrap();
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
            let reference = reference::shade_gbuffer(&scene, naive.gbuffer.as_ref().unwrap(), W, H);
            for mode in [CullMode::Tiled, CullMode::Clustered] {
                let culled = render(r, &scene, mode, epsilon);
                assert_within_epsilon_bound(
                    &format!("{name}/{}", mode.name()),
                    &scene,
                    &naive,
                    &reference,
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

/// A tiled frame refines only the list segments of kinds that have culled lights, so
/// a frame whose kinds are not the first ones (spots alone; points and smooth spots)
/// must still find each kind's segment.
#[test]
fn tiled_frames_of_some_light_kinds_list_each_kind() {
    with_renderer(|r| {
        // Above the stage, pointing down and a little aside.
        let aim = |g: &mut SplitMix64| {
            let at = Vec3::new(g.range(-3.0, 3.0), g.range(1.0, 2.5), g.range(-3.0, 3.0));
            (at, Vec3::new(g.range(-0.5, 0.5), -1.0, g.range(-0.5, 0.5)))
        };
        let (intensity, falloff) = (Vec3::splat(0.05), Attenuation::InverseSquare { r_min: 0.1 });
        let spot = |g: &mut SplitMix64| {
            let (at, dir) = aim(g);
            Light::spot(at, dir, 40.0, 2.0, intensity, falloff)
        };
        let smooth = |g: &mut SplitMix64| {
            let (at, dir) = aim(g);
            Light::spot_smooth(at, dir, 20.0, 40.0, intensity, falloff)
        };
        let mut g = SplitMix64::new(11);
        let spots: Vec<Light> = (0..400).map(|_| spot(&mut g)).collect();
        let mut points_and_smooth = point_lights(
            300,
            12,
            |g| Vec3::new(g.range(-4.0, 4.0), g.range(0.05, 2.5), g.range(-4.0, 4.0)),
            0.01,
        );
        points_and_smooth.extend((0..300).map(|_| smooth(&mut g)));
        for (name, lights) in [
            ("spots", spots),
            ("points_and_smooth_spots", points_and_smooth),
        ] {
            let mut scene = matte_stage();
            scene.lights = lights;
            let epsilon = 1e-3;
            let naive = render(r, &scene, CullMode::Naive, epsilon);
            assert!(lit_fraction(&naive, 0.02) > 0.3, "{name}: too dark");
            let reference = reference::shade_gbuffer(&scene, naive.gbuffer.as_ref().unwrap(), W, H);
            let tiled = render(r, &scene, CullMode::Tiled, epsilon);
            assert_within_epsilon_bound(name, &scene, &naive, &reference, &tiled, epsilon);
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
        let gb = naive.gbuffer.as_ref().unwrap();
        let reference = reference::shade_gbuffer(&scene, gb, W, H);
        // Per pixel, the lights that face its surface point: a tiled frame's lists
        // with lists this long leave out the lights facing away from a whole block
        // (their terms are zero), and hold at least these.
        let facing: Vec<usize> = (0..gb.position.len())
            .map(|i| {
                let p = Vec3::from_slice(&gb.position[i][..3]).as_dvec3();
                let n = Vec3::from_slice(&gb.normal[i][..3]).as_dvec3();
                scene
                    .lights
                    .iter()
                    .filter(|l| faces(n, p, light_position(l).unwrap()))
                    .count()
            })
            .collect();
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            let culled = render(r, &scene, mode, 1e-12);
            for (i, (a, b)) in naive.hdr.iter().zip(&culled.hdr).enumerate() {
                if gb.position[i][3] == 0.0 {
                    continue;
                }
                let least = if mode == CullMode::Tiled {
                    facing[i]
                } else {
                    scene.lights.len()
                };
                let summed = b[3] as usize;
                assert!(
                    (least..=scene.lights.len()).contains(&summed),
                    "{}: pixel {i} sums {summed} lights, fewer than the {least} that face it",
                    mode.name(),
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

/// A light counts as reaching a surface point where the point lies within
/// (1 − REACH_MARGIN) × its culling range. The margin covers the float rounding of the
/// device's sphere tests against boxes, planes and depths (≈ 1e-6 of the range) many
/// times over, and is 300 times finer than a test that shrank the range by 3 %.
const REACH_MARGIN: f64 = 1e-4;

/// Where the lists leave out the lights facing away from a block (`LightLists::facing`),
/// a light that reaches a surface point must be listed only where it faces it: where
/// <n, l> > -FACING_MARGIN, n the G-buffer's normal and l the unit vector to the
/// light. The device keeps every light within 1e-4 of its range (and more) of facing
/// a block's points, so a light this test asks for is never one it may drop, and the
/// terms of the lights it may drop are zero.
const FACING_MARGIN: f64 = 1e-6;

/// Whether a light at `at` faces the surface point `p` of normal `n`, within
/// [`FACING_MARGIN`].
fn faces(n: DVec3, p: DVec3, at: Vec3) -> bool {
    n.dot((at.as_dvec3() - p).normalize_or_zero()) > -FACING_MARGIN
}

/// What [`assert_lists_hold_every_light_in_range`] checked.
#[derive(Default)]
struct ListCheck {
    /// (pixel, light) pairs within reach (and facing, where the lists leave out the
    /// lights facing away): the pairs whose light the lists must hold.
    pairs: u64,
    /// Pairs within reach (facing or not) at more than 97 % of the light's range.
    edge_pairs: u64,
    /// And at more than 99.9 %.
    rim_pairs: u64,
    /// Of the pairs the lists must hold, those at more than 99.9 %.
    rim_checked: u64,
    /// Pairs within reach whose light faces away from the point, which the lists
    /// did not have to hold (`LightLists::facing`).
    behind_pairs: u64,
    /// Of those, the pairs whose light the pixel's list left out.
    left_out: u64,
}

/// The light's position, for the kinds that have one.
fn light_position(l: &Light) -> Option<Vec3> {
    match l.kind {
        LightKind::Point { position }
        | LightKind::Spot { position, .. }
        | LightKind::SpotSmooth { position, .. } => Some(position),
        LightKind::Directional { .. } => None,
    }
}

/// The no-drop guarantee as a set: at every covered pixel, every culled light whose
/// culling range reaches the pixel's surface point (the G-buffer position, within
/// [`REACH_MARGIN`]) is in the list the pixel's shade pass summed (tiled: its block's,
/// which must also be in its tile's list; clustered: its cluster's); where the lists
/// leave out lights facing away, every such light that faces the point (within
/// [`FACING_MARGIN`]). Also: no list
/// names a light twice, every light the lists name is one of the scene's culled
/// lights, and the pixel's count of summed terms (the HDR image's alpha) is the global
/// lights plus that list plus the far field's nodes, so that the lists read back are
/// the ones shaded.
fn assert_lists_hold_every_light_in_range(
    name: &str,
    scene: &Scene,
    frame: &Frame,
    lists: &LightLists,
    epsilon: f32,
) -> ListCheck {
    let gb = frame.gbuffer.as_ref().expect("read_gbuffer");
    let bound = frame
        .error_bound
        .as_ref()
        .expect("a culled frame has a bound");
    let mut global = vec![false; scene.lights.len()];
    for &j in &lists.global {
        global[j as usize] = true;
    }
    // The culled lights: position and range.
    let culled: Vec<(u32, Vec3, f32)> = scene
        .lights
        .iter()
        .enumerate()
        .filter(|(j, _)| !global[*j])
        .map(|(j, l)| {
            let p = light_position(l).expect("directional lights are global");
            (j as u32, p, l.cull_range(epsilon))
        })
        .collect();
    assert!(
        culled.iter().all(|c| c.2.is_finite()),
        "{name}: a light of infinite range is culled"
    );
    // Sorted copies, for membership tests.
    let mut sorted = lists.clone();
    for l in sorted.cells.iter_mut().chain(sorted.blocks.iter_mut()) {
        l.sort_unstable();
        let n = l.len();
        l.dedup();
        assert_eq!(l.len(), n, "{name}: a list names a light twice");
        assert!(
            l.iter()
                .all(|&j| (j as usize) < global.len() && !global[j as usize]),
            "{name}: a list names a light that is not culled"
        );
    }
    let tiled = lists.mode == CullMode::Tiled;
    if tiled {
        let across = lists.tiles[0] * 2;
        for (b, block) in sorted.blocks.iter().enumerate() {
            let (x, y) = ((b as u32 % across) * 8, (b as u32 / across) * 8);
            let tile = &sorted.cells[lists.tile_of(x, y)];
            assert!(
                block.iter().all(|j| tile.binary_search(j).is_ok()),
                "{name}: block {b} lists a light its tile does not"
            );
        }
    }
    let mut check = ListCheck::default();
    let pixels = gb.position.iter().zip(frame.hdr.iter().zip(bound));
    for (i, (position, (hdr, bound))) in pixels.enumerate() {
        if position[3] == 0.0 {
            continue;
        }
        let (x, y) = (i as u32 % frame.width, i as u32 / frame.width);
        let p = Vec3::from_slice(&position[..3]);
        let n = Vec3::from_slice(&gb.normal[i][..3]).as_dvec3();
        let must_list = |at: Vec3| !lists.facing || faces(n, p.as_dvec3(), at);
        let in_reach: Vec<(u32, f64, bool)> = culled
            .iter()
            .filter_map(|&(j, at, range)| {
                let ratio = at.as_dvec3().distance(p.as_dvec3()) / f64::from(range);
                (ratio <= 1.0 - REACH_MARGIN).then(|| (j, ratio, must_list(at)))
            })
            .collect();
        check.edge_pairs += in_reach.iter().filter(|r| r.1 > 0.97).count() as u64;
        check.rim_pairs += in_reach.iter().filter(|r| r.1 > 0.999).count() as u64;
        let behind: Vec<u32> = in_reach.iter().filter(|r| !r.2).map(|r| r.0).collect();
        check.behind_pairs += behind.len() as u64;
        let reaching: Vec<(u32, f64)> = in_reach
            .into_iter()
            .filter_map(|(j, ratio, faces)| faces.then_some((j, ratio)))
            .collect();
        check.pairs += reaching.len() as u64;
        check.rim_checked += reaching.iter().filter(|r| r.1 > 0.999).count() as u64;
        let summed = hdr[3] as u64;
        let nodes = bound[3].abs() as u64;
        let candidates = sorted.lists_at(x, y, p);
        check.left_out += behind
            .iter()
            .filter(|j| candidates.iter().all(|l| l.binary_search(j).is_err()))
            .count() as u64;
        let holds = |l: &[u32]| reaching.iter().all(|(j, _)| l.binary_search(j).is_ok());
        let counted = |l: &[u32]| summed == lists.global.len() as u64 + l.len() as u64 + nodes;
        // (Tiled: the tile's list then holds them too, since it holds its blocks'.)
        if candidates.iter().any(|l| holds(l) && counted(l)) {
            continue;
        }
        let list = candidates[0];
        let missing: Vec<String> = reaching
            .iter()
            .filter(|(j, _)| list.binary_search(j).is_err())
            .take(8)
            .map(|(j, ratio)| format!("light {j} at {ratio:.6} of its range"))
            .collect();
        panic!(
            "{name}: pixel ({x}, {y}) (of {} candidate lists): {} lights reach it; its list holds {} and misses {} ({}); it summed {summed} terms for {} global, {} listed and {nodes} far-field nodes",
            candidates.len(),
            reaching.len(),
            list.len(),
            reaching.iter().filter(|(j, _)| list.binary_search(j).is_err()).count(),
            missing.join(", "),
            lists.global.len(),
            list.len(),
        );
    }
    eprintln!(
        "{name}: {} (pixel, light) pairs within reach and facing ({} beyond 99.9 % of the range); within reach, {} beyond 97 %, {} beyond 99.9 %; {} facing away, {} of them left out (facing test: {})",
        check.pairs, check.rim_checked, check.edge_pairs, check.rim_pairs, check.behind_pairs, check.left_out, lists.facing
    );
    check
}

/// The modes that list lights, each with the far field dropped and with it summed
/// from the light trees (whose cut then skips the lights the lists hold: the lists
/// are the far field's near lists).
const LISTING_MODES: [(CullMode, FarField); 4] = [
    (CullMode::Tiled, FarField::Drop),
    (CullMode::Tiled, FarField::Tree),
    (CullMode::Clustered, FarField::Drop),
    (CullMode::Clustered, FarField::Tree),
];

/// Renders the renderer's scene in `mode` with `far_field` and reads back the lists
/// it shaded.
fn render_reading_lists(
    r: &mut Renderer,
    (mode, far_field): (CullMode, FarField),
    epsilon: f32,
) -> (Frame, LightLists) {
    let settings = RenderSettings {
        read_gbuffer: true,
        // The lists of every light at ε, also the lights that reach everywhere (which
        // the far field's near ε would list less far: tests/farfield.rs).
        culling: Culling {
            mode,
            epsilon,
            near_epsilon: epsilon,
            far_field,
            ..Culling::default()
        },
        ..RenderSettings::new(W, H)
    };
    r.draw_reading_lists(&settings).unwrap()
}

/// Every light whose range reaches a pixel's surface point is in the pixel's list
/// (checked as a set, light by light), tiled and clustered, each with the far field
/// dropped and summed, for lights spread uniformly, gathered in hot spots, and of every
/// culled kind and attenuation with global lights beside them.
#[test]
fn every_light_that_reaches_a_pixel_is_in_its_list() {
    with_renderer(|r| {
        let epsilon = 2e-3;
        let uniform = point_lights(
            5000,
            9,
            |g| Vec3::new(g.range(-5.0, 5.0), g.range(-1.0, 3.0), g.range(-5.0, 6.0)),
            0.01,
        );
        let hot_spots = point_lights(
            3000,
            2,
            |g| {
                let centre = [
                    Vec3::new(-1.5, 0.3, 0.5),
                    Vec3::new(1.2, 1.5, -0.5),
                    Vec3::new(0.0, 1.0, 0.0),
                ][(g.next_u64() % 3) as usize];
                centre + Vec3::new(g.range(-0.4, 0.4), g.range(-0.3, 0.4), g.range(-0.4, 0.4))
            },
            0.02,
        );
        let mut g = SplitMix64::new(4);
        let mut mixed: Vec<Light> = (0..1500)
            .map(|k| {
                let at = Vec3::new(g.range(-4.0, 4.0), g.range(-0.5, 2.5), g.range(-4.0, 5.0));
                let down = Vec3::new(g.range(-1.0, 1.0), -1.0, g.range(-1.0, 1.0));
                let i = Vec3::new(g.next_f32(), g.next_f32(), g.next_f32()) * 0.05;
                let att = match k % 3 {
                    0 => Attenuation::InverseSquare { r_min: 0.05 },
                    1 => Attenuation::Polynomial {
                        a1: 1.0,
                        a2: 0.5,
                        a3: 2.0,
                    },
                    _ => Attenuation::Windowed {
                        r_min: 0.05,
                        range: g.range(0.3, 3.0),
                    },
                };
                match k % 4 {
                    0 | 1 => Light::point(at, i, att),
                    2 => Light::spot(at, down, g.range(10.0, 80.0), 2.0, i, att),
                    _ => Light::spot_smooth(at, down, 10.0, g.range(20.0, 80.0), i, att),
                }
            })
            .collect();
        mixed.push(Light::directional(
            Vec3::new(-0.3, -1.0, -0.2),
            Vec3::splat(0.2),
        ));
        mixed.push(Light::point(
            Vec3::new(0.0, 3.0, 0.0),
            Vec3::splat(0.1),
            Attenuation::None,
        ));
        // The uniform lights again around a bowl: the ball turned inside out, so that
        // its blocks are concave (their box's centre lies in front of their points,
        // where the facing bound's reach over the box matters).
        let bowl = uniform.clone();
        for (name, lights, inside_out) in [
            ("uniform", uniform, false),
            ("hot_spots", hot_spots, false),
            ("mixed", mixed, false),
            ("bowl", bowl, true),
        ] {
            let mut scene = matte_stage();
            if inside_out {
                turn_ball_inside_out(&mut scene);
            }
            scene.lights = lights;
            r.set_scene(&scene).unwrap();
            for modes in LISTING_MODES {
                let (frame, lists) = render_reading_lists(r, modes, epsilon);
                let check = assert_lists_hold_every_light_in_range(
                    &format!("{name}/{}/{:?}", modes.0.name(), modes.1),
                    &scene,
                    &frame,
                    &lists,
                    epsilon,
                );
                assert!(check.pairs > 10_000, "{name}: only {} pairs", check.pairs);
                // The uniform lights' tile lists are long enough for the facing test,
                // and lights below the floor face none of its points.
                if (name == "uniform" || inside_out) && modes.0 == CullMode::Tiled {
                    assert!(lists.facing, "{name}: the lists were not refined by facing");
                    assert!(
                        check.left_out > check.behind_pairs / 2,
                        "{name}: {} of {} pairs facing away left out",
                        check.left_out,
                        check.behind_pairs
                    );
                }
            }
        }
    });
}

/// `matte_stage`'s ball (mesh 1) with its normals and winding reversed and its
/// material single-sided: its near half is culled, and the camera sees the inside of
/// its far half, a concave bowl lit from the inside.
fn turn_ball_inside_out(scene: &mut Scene) {
    let ball = &mut scene.meshes[1];
    for v in &mut ball.vertices {
        v.normal = -v.normal;
    }
    for t in ball.indices.chunks_exact_mut(3) {
        t.swap(1, 2);
    }
    scene.materials[1].double_sided = false;
}

/// A light placed so that its range ends just past one surface point, 3 × 10⁻⁴ of the
/// range short of it: the range sphere reaches that pixel and barely touches its
/// block's (and, at a tile's extreme point, its tile's) bounding box, its tile
/// frustum's side plane or its depth slice.
fn grazing_light(k: usize, at: Vec3, outward: Vec3, range: f32, epsilon: f32) -> Light {
    let position = at + outward.normalize() * (range * (1.0 - 3e-4));
    // Intensity ε·range²: an inverse-square light's culling range is `range`, and a
    // windowed one's is its window.
    let intensity = Vec3::splat(epsilon * range * range);
    let att = if k % 2 == 0 {
        Attenuation::InverseSquare { r_min: 0.01 }
    } else {
        Attenuation::Windowed { r_min: 0.01, range }
    };
    let towards = at - position;
    match k % 3 {
        0 => Light::point(position, intensity, att),
        1 => Light::spot(position, towards, 60.0, 1.0, intensity, att),
        _ => Light::spot_smooth(position, towards, 20.0, 60.0, intensity, att),
    }
}

/// Lights that only just reach a pixel, placed on purpose where a culling test is
/// tightest: at each 8×8 block's extreme surface points along ±x, ±z and +y, beyond
/// the box by all but 3 × 10⁻⁴ of their range (the block's and, at the tile's
/// extremes, the tile's bounding box barely meets the sphere); in front of its
/// nearest point and behind its farthest along the view (the depth interval); and,
/// per tile, outside each side plane of the tile's frustum from a surface point on
/// that edge. Every such light must be in the lists of the pixel it reaches.
#[test]
fn lights_that_barely_reach_a_block_are_listed() {
    with_renderer(|r| {
        let epsilon = 1e-3;
        let mut scene = matte_stage();
        scene.lights = vec![Light::directional(-Vec3::Y, Vec3::splat(0.5))];
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(W, H)
        };
        let gb = r.render(&scene, &settings).unwrap().gbuffer.unwrap();
        let camera = scene.camera;
        let forward = (camera.target - camera.position).normalize();
        let covered = |x: u32, y: u32| {
            let p = gb.position[(y * W + x) as usize];
            (p[3] != 0.0).then(|| Vec3::from_slice(&p[..3]))
        };
        let mut g = SplitMix64::new(11);
        let mut lights = Vec::new();
        // Block extremes.
        for by in 0..H.div_ceil(8) {
            for bx in 0..W.div_ceil(8) {
                let points: Vec<Vec3> = (0..64)
                    .map(|k| (bx * 8 + k % 8, by * 8 + k / 8))
                    .filter(|&(x, y)| x < W && y < H)
                    .filter_map(|(x, y)| covered(x, y))
                    .collect();
                if points.is_empty() {
                    continue;
                }
                let extreme = |key: &dyn Fn(Vec3) -> f32| {
                    *points
                        .iter()
                        .max_by(|a, b| key(**a).total_cmp(&key(**b)))
                        .unwrap()
                };
                let directions = [
                    -Vec3::X,
                    Vec3::X,
                    -Vec3::Z,
                    Vec3::Z,
                    Vec3::Y,
                    -forward,
                    forward,
                ];
                for d in directions {
                    let at = extreme(&|p: Vec3| p.dot(d));
                    let range = g.range(0.2, 1.2);
                    lights.push(grazing_light(lights.len(), at, d, range, epsilon));
                }
            }
        }
        // Tile frustums' side planes, as bin.comp writes them: inside where
        // dot(plane, (p, 1)) ≥ 0.
        let m = camera.view_proj(W as f32 / H as f32);
        let row = |k: usize| m.row(k);
        for ty in 0..H.div_ceil(16) {
            for tx in 0..W.div_ceil(16) {
                let (x0, y0) = (tx * 16, ty * 16);
                let (x1, y1) = ((x0 + 16).min(W), (y0 + 16).min(H));
                let n0 = Vec2::new(
                    x0 as f32 * 2.0 / W as f32 - 1.0,
                    y0 as f32 * 2.0 / H as f32 - 1.0,
                );
                let n1 = Vec2::new(
                    x1 as f32 * 2.0 / W as f32 - 1.0,
                    y1 as f32 * 2.0 / H as f32 - 1.0,
                );
                let sides = [
                    (
                        row(0) - n0.x * row(3),
                        (x0..x1).map(|_| x0).zip(y0..y1).collect::<Vec<_>>(),
                    ),
                    (
                        n1.x * row(3) - row(0),
                        (x0..x1).map(|_| x1 - 1).zip(y0..y1).collect(),
                    ),
                    (
                        row(1) - n0.y * row(3),
                        (x0..x1).zip((y0..y1).map(|_| y0)).collect(),
                    ),
                    (
                        n1.y * row(3) - row(1),
                        (x0..x1).zip((y0..y1).map(|_| y1 - 1)).collect(),
                    ),
                ];
                for (plane, edge) in sides {
                    let points: Vec<Vec3> = edge
                        .into_iter()
                        .filter_map(|(x, y)| covered(x, y))
                        .collect();
                    let Some(&at) = points.get(points.len() / 2) else {
                        continue;
                    };
                    let range = g.range(1.5, 3.0);
                    let outward = -plane.truncate();
                    lights.push(grazing_light(lights.len(), at, outward, range, epsilon));
                }
            }
        }
        scene.lights.extend(lights);
        r.set_scene(&scene).unwrap();
        for modes in LISTING_MODES {
            let (frame, lists) = render_reading_lists(r, modes, epsilon);
            let name = format!("grazing/{}/{:?}", modes.0.name(), modes.1);
            let check =
                assert_lists_hold_every_light_in_range(&name, &scene, &frame, &lists, epsilon);
            // Every placed light reaches its pixel at 0.9997 of its range, and most
            // of them face it (the lists must hold those).
            let placed = scene.lights.len() - 1;
            assert!(
                check.rim_pairs as usize >= placed,
                "{name}: only {} pairs at the rim of a range for {placed} placed lights",
                check.rim_pairs,
            );
            assert!(
                check.rim_checked as usize * 10 >= placed * 9,
                "{name}: only {} pairs at the rim checked for {placed} placed lights",
                check.rim_checked,
            );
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
                &reference,
                &culled,
                epsilon,
            );
        }
    });
}
