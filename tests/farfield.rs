//! The far field: lightcuts, and tiled and clustered with the lights beyond their
//! range taken from the light trees. Every pixel's certified bound must hold against
//! naive summation, |mode − naive| ≤ bound + the images' float tolerance, for every
//! distribution of lights, light kind, attenuation form and reflection model; and on
//! the far-field scene the measured error meets the targets.

use crate::common;

use common::*;
use glam::Vec3;
use lightsum::reference;
use lightsum::scene::loaders::{load_file, LoadOptions};
use lightsum::scene::{Attenuation, Light, Material, SplitMix64};
use lightsum::{CullMode, Culling, FarField, Frame, RenderSettings, Renderer, Scene};
use std::path::Path;

fn settings(mode: CullMode, w: u32, h: u32) -> RenderSettings {
    RenderSettings {
        culling: Culling {
            mode,
            ..Culling::default()
        },
        ..RenderSettings::new(w, h)
    }
}

/// What a comparison of a mode with naive found.
#[derive(Debug, Default)]
struct Measured {
    /// Largest |mode − naive| / (bound + tolerance) over channels.
    worst_use_of_bound: f64,
    /// Per-pixel relative error (largest channel of the difference over the largest
    /// of naive), sorted.
    errors: Vec<f64>,
    /// Per-pixel certified bound relative to the pixel, sorted.
    bounds: Vec<f64>,
    /// Pixels whose cut stopped at the cap.
    capped: usize,
    /// The largest cut, in nodes.
    largest_cut: f32,
    /// The mode's list entries (tiled, clustered).
    list_entries: u64,
    /// Blocks of 8×8 pixels all covered, and those of them whose pixels all report
    /// one cut size (a shared block cut; a walk per subgroup of 8 pixels gives each
    /// row its own).
    full_blocks: usize,
    shared_blocks: usize,
    /// Full blocks without one cut size whose pixels, grouped by their normal's
    /// largest component and its sign (farfield.comp's fallback pass), report one
    /// cut size per group of more than one row, in at least one such group.
    grouped_blocks: usize,
    /// Largest |mode − naive| / (bound + tolerance) in the blocks with one cut size.
    worst_use_in_shared_blocks: f64,
}

/// farfield.comp's normal_group: the normal's largest component and its sign.
fn normal_group(n: [f32; 4]) -> usize {
    let a = [n[0].abs(), n[1].abs(), n[2].abs()];
    let axis = if a[0] >= a[1] && a[0] >= a[2] {
        0
    } else if a[1] >= a[2] {
        1
    } else {
        2
    };
    2 * axis + usize::from(n[axis] < 0.0)
}

impl Measured {
    fn percentile(v: &[f64], q: f64) -> f64 {
        v.get(((v.len() as f64 * q) as usize).min(v.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
    }
}

/// Renders `scene` naively and in `mode` and asserts, at every covered pixel and
/// channel, |mode − naive| ≤ bound + 2 × the reference's float tolerance (of naive's
/// sum, which also covers the exactly summed part of the mode) + 10⁻⁵ of the pixel
/// (the rounding of a cut's few hundred estimates) + 10⁻⁷.
fn assert_certified(
    r: &mut Renderer,
    name: &str,
    scene: &Scene,
    mode: CullMode,
    w: u32,
    h: u32,
) -> Measured {
    assert_certified_at(r, name, scene, settings(mode, w, h))
}

/// [`assert_certified`] for the mode and error target of `mode`.
fn assert_certified_at(
    r: &mut Renderer,
    name: &str,
    scene: &Scene,
    mode: RenderSettings,
) -> Measured {
    let naive = Naive::render(r, scene, mode.width, mode.height);
    assert_certified_against(r, name, &naive, mode)
}

/// A naive frame of a scene (with its G-buffer) and the float tolerance of each of
/// its pixels from the CPU reference: what the modes are compared with.
struct Naive {
    frame: Frame,
    tolerance: Vec<[f32; 3]>,
}

impl Naive {
    /// Uploads `scene` and renders it naively at `w`×`h`.
    fn render(r: &mut Renderer, scene: &Scene, w: u32, h: u32) -> Self {
        let frame = r
            .render(
                scene,
                &RenderSettings {
                    read_gbuffer: true,
                    ..settings(CullMode::Naive, w, h)
                },
            )
            .expect("naive");
        let gb = frame.gbuffer.as_ref().unwrap();
        let tolerance = reference::shade_gbuffer(scene, gb, w, h).tolerance;
        Self { frame, tolerance }
    }
}

/// [`assert_certified_at`] against a naive frame of the scene the renderer holds, at
/// the size of `mode`.
fn assert_certified_against(
    r: &mut Renderer,
    name: &str,
    naive: &Naive,
    mode: RenderSettings,
) -> Measured {
    assert_eq!(
        (naive.frame.width, naive.frame.height),
        (mode.width, mode.height)
    );
    let frame = r.draw(&mode).expect("mode");
    assert_eq!(frame.culling, mode.culling.mode);
    Measured {
        list_entries: frame.list_entries,
        ..compare(name, &naive.frame, &frame, &naive.tolerance)
    }
}

fn compare(name: &str, naive: &Frame, frame: &Frame, tolerance: &[[f32; 3]]) -> Measured {
    let bound = frame.error_bound.as_ref().expect("an error bound");
    let gb = naive.gbuffer.as_ref().unwrap();
    let mut m = Measured {
        capped: bound.iter().filter(|b| b[3] < 0.0).count(),
        largest_cut: bound.iter().map(|b| b[3].abs()).fold(0.0, f32::max),
        ..Measured::default()
    };
    let mut uses = vec![0.0f64; naive.hdr.len()];
    for i in 0..naive.hdr.len() {
        if gb.position[i][3] == 0.0 {
            assert_eq!(
                bound[i][0..3],
                [0.0; 3],
                "{name}: background pixel {i} has a bound"
            );
            continue;
        }
        let (a, b) = (frame.hdr[i], naive.hdr[i]);
        let mut diff = 0.0f64;
        let mut use_of_bound = 0.0f64;
        for c in 0..3 {
            let d = f64::from((a[c] - b[c]).abs());
            let allowed = f64::from(bound[i][c])
                + 2.0 * f64::from(tolerance[i][c])
                + 1e-5 * f64::from(b[c].abs())
                + 1e-7;
            assert!(
                d <= allowed,
                "{name}: pixel ({}, {}) channel {c}: |{} − naive {}| = {d} > bound {} + tolerance",
                i as u32 % naive.width,
                i as u32 / naive.width,
                a[c],
                b[c],
                bound[i][c]
            );
            use_of_bound = use_of_bound.max(d / allowed);
            diff = diff.max(d);
        }
        uses[i] = use_of_bound;
        let value = f64::from(b[0].max(b[1]).max(b[2]));
        if value > 1e-6 {
            m.errors.push(diff / value);
            let bmax = bound[i][0].max(bound[i][1]).max(bound[i][2]);
            m.bounds.push(f64::from(bmax) / value);
        }
    }
    m.worst_use_of_bound = uses.iter().copied().fold(0.0, f64::max);
    let (w, h) = (naive.width as usize, naive.height as usize);
    for (bx, by) in (0..h / 8).flat_map(|by| (0..w / 8).map(move |bx| (bx, by))) {
        let pixels: Vec<usize> = (0..64)
            .map(|k| (by * 8 + k / 8) * w + bx * 8 + k % 8)
            .collect();
        if pixels.iter().any(|&i| gb.position[i][3] == 0.0) {
            continue;
        }
        m.full_blocks += 1;
        if pixels.iter().all(|&i| bound[i][3] == bound[pixels[0]][3]) {
            m.shared_blocks += 1;
            let worst = pixels.iter().map(|&i| uses[i]).fold(0.0, f64::max);
            m.worst_use_in_shared_blocks = m.worst_use_in_shared_blocks.max(worst);
        } else if (0..6).any(|g| {
            let members: Vec<usize> = pixels
                .iter()
                .copied()
                .filter(|&i| normal_group(gb.normal[i]) == g)
                .collect();
            let rows = |k: &usize| k / w;
            members.len() > 1
                && members.iter().any(|k| rows(k) != rows(&members[0]))
                && members.iter().all(|&i| bound[i][3] == bound[members[0]][3])
        }) {
            m.grouped_blocks += 1;
        }
    }
    if std::env::var_os("LIGHTSUM_TEST_WORST").is_some() {
        let mut worst: Vec<(f64, usize)> = (0..naive.hdr.len())
            .filter(|&i| gb.position[i][3] != 0.0)
            .map(|i| {
                let v = naive.hdr[i][0].max(naive.hdr[i][1]).max(naive.hdr[i][2]);
                let d = (frame.hdr[i][0] - naive.hdr[i][0]).abs();
                (f64::from(d / v.max(1e-9)), i)
            })
            .collect();
        worst.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(e, i) in worst.iter().take(8) {
            println!(
                "  ({}, {}): error {e:.4} naive {:?} mode {:?} bound {:?} p {:?} n {:?}",
                i as u32 % naive.width,
                i as u32 / naive.width,
                naive.hdr[i],
                frame.hdr[i],
                bound[i],
                gb.position[i],
                gb.normal[i]
            );
        }
    }
    m.errors.sort_by(f64::total_cmp);
    m.bounds.sort_by(f64::total_cmp);
    println!(
        "{name}: error p99 {:.4} max {:.4}; bound p99 {:.3}; |error| ≤ {:.2} of bound + tolerance",
        Measured::percentile(&m.errors, 0.99),
        m.errors.last().copied().unwrap_or(0.0),
        Measured::percentile(&m.bounds, 0.99),
        m.worst_use_of_bound
    );
    m
}

/// The common stage with Lambert ground and ball and no ambient: every pixel's value
/// is the far field's.
fn lambert_stage() -> Scene {
    let mut scene = stage(
        Material::lambert("ground", Vec3::splat(0.6)),
        Material::lambert("ball", Vec3::new(0.8, 0.4, 0.2)),
    );
    scene.ambient = Vec3::ZERO;
    scene
}

/// Three lights whose tree's root estimates them poorly: a bright one just above the
/// ground, a dim one far above it and a faint one higher still.
fn lights_the_root_misses(attenuation: Attenuation) -> Vec<Light> {
    let at = |y: f32, i: f32| Light::point(Vec3::new(2.0, y, 1.5), Vec3::splat(i), attenuation);
    vec![at(0.3, 1.0), at(60.0, 0.05), at(80.0, 1e-3)]
}

fn far_field_scene() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/far_field.toml");
    load_file(&path, &LoadOptions::default()).expect("the far-field scene")
}

#[test]
fn lightcuts_meets_the_error_targets_on_the_far_field_scene() {
    with_renderer(|r| {
        let scene = far_field_scene();
        let m = assert_certified(r, "far_field", &scene, CullMode::Lightcuts, 96, 54);
        let p99 = Measured::percentile(&m.errors, 0.99);
        let max = m.errors.last().copied().unwrap_or(1.0);
        // The targets are p99 ≤ 2 % and max ≤ 5 %. With block cuts this frame
        // measures p99 0.50 %, max 0.65 % (0.72 %, 1.45 % before far nodes were shaded
        // by their field and near ones refined further; per-pixel walks with the summaries' spread,
        // the unscented estimate of four sigma points: 0.49 %, 0.65 %; six points:
        // 0.80 %, 1.44 %); shaded at their means alone, p99 1.71 %, max 3.40 %, which
        // the tighter limits catch.
        assert!(p99 <= 0.012, "p99 relative error {p99}");
        assert!(max <= 0.025, "max relative error {max}");
        // The scene is all Lambert: its blocks share a cut but where the sphere's
        // and the pillar's outlines spread the normals or the depths (12 of the 72
        // full blocks cut per pixel when written); there the fallback pass gives
        // the pixels of each of the blocks' faces a cut of their own.
        assert!(
            m.shared_blocks * 4 >= m.full_blocks * 3,
            "{} of {} blocks shared a cut",
            m.shared_blocks,
            m.full_blocks
        );
        assert!(
            m.grouped_blocks > 0,
            "none of the {} other full blocks shared a cut per normal group",
            m.full_blocks - m.shared_blocks
        );
    });
}

/// A block cut's bounds hold over the block's surface points and normals, so they
/// hold at each pixel: on a Lambert stage with the cut held at the root of three
/// lights (one just above the ground, where the root's summaries miss most of it),
/// the ground's blocks share the one-node cut and their pixels use most of its
/// bound (halving the upper end of farfield.glsl's block_factor fails it); on the
/// ball's blocks too, where leaving out the normals' spread fails it.
#[test]
fn lambert_blocks_share_a_certified_cut() {
    with_renderer(|r| {
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let scene = with_lights(lambert_stage(), lights_the_root_misses(inverse));
        // E = 10¹² holds each block's cut at the root (T is at most about the
        // block's value, and every node's half-width is far below 10¹² of it).
        let mut root_only = |name: &str, scene: &Scene, w: u32, h: u32| {
            let mut at_root = settings(CullMode::Lightcuts, w, h);
            at_root.culling.error = 1e12;
            let m = assert_certified_at(r, name, scene, at_root);
            assert!(
                m.shared_blocks > 0,
                "{name}: no block of {} shared a cut",
                m.full_blocks
            );
            m
        };
        let m = root_only("block root only", &scene, 64, 48);
        assert!(
            m.worst_use_in_shared_blocks > 0.6,
            "the block cuts' error uses only {:.3} of their bound",
            m.worst_use_in_shared_blocks
        );
        // On the ball, whose normals turn across a block: three lights on a line
        // along the normal of the ball's point facing the camera, the nearest bright,
        // so that the root's box is narrow in direction and its estimate poor.
        let (centre, n) = (Vec3::Y, Vec3::new(0.0, 0.5, 0.87).normalize());
        let on_line =
            |d: f32, i: f32| Light::point(centre + n * (1.0 + d), Vec3::splat(i), inverse);
        let scene = with_lights(
            scene,
            vec![on_line(0.3, 1.0), on_line(3.0, 0.05), on_line(4.0, 0.05)],
        );
        root_only("ball root only", &scene, 128, 96);
        // A bright light beside the ball, which its blocks see at a slant: pixels whose
        // normals turn towards it get more of it than the block's axis does, so the
        // normals' spread must widen ⟨n,l⟩ (bounded over the axis alone, this fails:
        // found among 24 random placements, 3 of which failed so).
        let scene = with_lights(
            scene,
            vec![
                Light::point(Vec3::new(0.91, 1.45, 1.01), Vec3::ONE, inverse),
                Light::point(Vec3::new(17.0, 48.8, -13.1), Vec3::splat(0.05), inverse),
                Light::point(Vec3::new(22.0, 58.8, -13.1), Vec3::splat(1e-3), inverse),
            ],
        );
        root_only("ball beside", &scene, 128, 96);
    });
}

/// Far nodes that light every point and normal of a block are shaded by their field,
/// interpolated across the block from four points (farfield.comp's block_sum): on a
/// Lambert stage lit by a sky of coloured lights high above, where the ground's
/// cuts are mostly such nodes, the image is as close to naive as with every node
/// shaded per pixel (p99 0.54 %, max 0.65 % when written; per pixel 0.54 %, 0.62 %);
/// the field's gradient taken the wrong way round measures p99 1.69 %, max 3.34 %.
#[test]
fn far_nodes_shade_by_their_field_across_the_block() {
    with_renderer(|r| {
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let sky = in_box(Vec3::new(-30.0, 6.0, -30.0), Vec3::new(30.0, 12.0, 30.0));
        let scene = with_lights(lambert_stage(), point_lights(4000, 11, &sky, 1.0, inverse));
        let m = assert_certified(r, "sky", &scene, CullMode::Lightcuts, 128, 96);
        let p99 = Measured::percentile(&m.errors, 0.99);
        let max = m.errors.last().copied().unwrap_or(1.0);
        assert!(
            m.shared_blocks * 2 >= m.full_blocks,
            "{} of {} blocks shared a cut",
            m.shared_blocks,
            m.full_blocks
        );
        assert!(p99 <= 0.008, "p99 relative error {p99}");
        assert!(max <= 0.012, "max relative error {max}");
    });
}

/// Tiled and clustered list the lights that never fall to zero to the near field's ε
/// and take the rest from the trees' cut: at the default split they meet lightcuts'
/// error targets on the far-field scene; a finer split lists far more and is still
/// certified (the split sets the work, not the sum); with the far field dropped, the
/// near field's ε plays no part (ε alone is what is dropped).
#[test]
fn the_near_field_split_sets_the_work_not_the_sum() {
    with_renderer(|r| {
        let scene = far_field_scene();
        let at = |mode, near_epsilon, far_field, (w, h)| RenderSettings {
            culling: Culling {
                mode,
                near_epsilon,
                far_field,
                ..Culling::default()
            },
            ..RenderSettings::new(w, h)
        };
        let split = Culling::default().near_epsilon;
        let naive = r
            .render(
                &scene,
                &RenderSettings {
                    read_gbuffer: true,
                    ..settings(CullMode::Naive, 96, 54)
                },
            )
            .unwrap();
        let gb = naive.gbuffer.as_ref().unwrap();
        let tolerance = reference::shade_gbuffer(&scene, gb, 96, 54).tolerance;
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            let name = mode.name();
            let frame = r.draw(&at(mode, split, FarField::Tree, (96, 54))).unwrap();
            let m = compare(name, &naive, &frame, &tolerance);
            let p99 = Measured::percentile(&m.errors, 0.99);
            let max = m.errors.last().copied().unwrap_or(1.0);
            assert!(p99 <= 0.012, "{name}: p99 relative error {p99}");
            assert!(max <= 0.025, "{name}: max relative error {max}");
        }
        let small = (48, 27);
        let tiled = |near| at(CullMode::Tiled, near, FarField::Tree, small);
        let small_naive = Naive::render(r, &scene, small.0, small.1);
        let default = assert_certified_against(r, "tiled", &small_naive, tiled(split));
        let fine = assert_certified_against(r, "tiled at 1e-3", &small_naive, tiled(1e-3));
        // ε = 10⁻³ lists each light √20 ≈ 4.5 times as far as 0.02 does, over ~20
        // times the area of ground.
        assert!(
            4 * default.list_entries < fine.list_entries,
            "{} list entries at the default split, {} at 1e-3",
            default.list_entries,
            fine.list_entries
        );
        // Dropping lists to ε (10⁻³) whatever the near field's ε: as the fine split does.
        let dropped = r.draw(&at(CullMode::Tiled, split, FarField::Drop, small));
        assert_eq!(dropped.unwrap().list_entries, fine.list_entries, "dropping");
    });
}

const W: u32 = 48;
const H: u32 = 32;

fn matte_stage() -> Scene {
    let mut s = stage(
        Material::lambert("ground", Vec3::splat(0.6)),
        Material::plastic("ball", Vec3::new(0.8, 0.4, 0.2), 0.5, 24.0),
    );
    s.ambient = Vec3::ZERO;
    s
}

/// Mixed light kinds and attenuation forms, `n` of them, placed by `place`.
fn mixed_lights(n: usize, seed: u64, place: impl Fn(&mut SplitMix64) -> Vec3) -> Vec<Light> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|i| {
            let p = place(&mut rng);
            let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.3;
            let att = match i % 4 {
                0 => Attenuation::InverseSquare { r_min: 0.05 },
                1 => Attenuation::Polynomial {
                    a1: 1.0,
                    a2: 0.2,
                    a3: 0.5,
                },
                2 => Attenuation::Windowed {
                    r_min: 0.05,
                    range: 4.0,
                },
                _ => Attenuation::InverseSquare { r_min: 0.5 },
            };
            let down = Vec3::new(rng.range(-0.5, 0.5), -1.0, rng.range(-0.5, 0.5));
            match i % 3 {
                0 => Light::point(p, c, att),
                1 => Light::spot(p, down, rng.range(20.0, 80.0), rng.range(0.0, 8.0), c, att),
                _ => Light::spot_smooth(p, down, 10.0, rng.range(20.0, 70.0), c, att),
            }
        })
        .collect()
}

fn with_lights(mut scene: Scene, lights: Vec<Light>) -> Scene {
    scene.lights = lights;
    scene
}

#[test]
fn the_bound_holds_for_every_distribution_of_lights() {
    with_renderer(|r| {
        let base = matte_stage();
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let cases: Vec<(&str, Vec<Light>)> = vec![
            (
                "uniform in a box much larger than the view",
                point_lights(
                    3000,
                    1,
                    in_box(Vec3::new(-60.0, 0.2, -60.0), Vec3::new(60.0, 6.0, 60.0)),
                    1.0,
                    inverse,
                ),
            ),
            (
                "on a shell around the scene",
                point_lights(
                    2000,
                    2,
                    |rng| {
                        let d = Vec3::new(
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                            rng.range(-1.0, 1.0),
                        );
                        d.normalize_or(Vec3::Y) * 12.0
                    },
                    2.0,
                    inverse,
                ),
            ),
            ("clustered hot spots", {
                let mut v = Vec::new();
                for (k, c) in [
                    Vec3::new(-2.0, 1.5, 0.0),
                    Vec3::new(2.0, 0.5, 1.0),
                    Vec3::new(0.0, 3.0, -3.0),
                ]
                .into_iter()
                .enumerate()
                {
                    v.extend(point_lights(
                        800,
                        10 + k as u64,
                        in_box(c - 0.3, c + 0.3),
                        0.05,
                        inverse,
                    ));
                }
                v
            }),
            (
                "behind the camera and inside the geometry",
                point_lights(
                    1500,
                    3,
                    in_box(Vec3::new(-3.0, -1.0, -1.0), Vec3::new(3.0, 3.0, 12.0)),
                    0.5,
                    inverse,
                ),
            ),
            (
                "mixed kinds and attenuation forms",
                mixed_lights(
                    2400,
                    4,
                    in_box(Vec3::new(-8.0, 0.3, -8.0), Vec3::new(8.0, 5.0, 8.0)),
                ),
            ),
        ];
        for (name, lights) in cases {
            let scene = with_lights(base.clone(), lights);
            assert_certified(r, name, &scene, CullMode::Lightcuts, W, H);
        }
    });
}

#[test]
fn the_bound_holds_for_every_reflection_model() {
    with_renderer(|r| {
        let lights = mixed_lights(
            1800,
            5,
            in_box(Vec3::new(-10.0, 0.3, -10.0), Vec3::new(10.0, 6.0, 10.0)),
        );
        let models = [
            Material::plastic("phong", Vec3::new(0.7, 0.3, 0.2), 0.6, 16.0),
            Material {
                model: lightsum::scene::ShadingModel::BlinnPhong,
                ..Material::plastic("blinn", Vec3::new(0.3, 0.6, 0.2), 0.6, 12.0)
            },
            Material::lambert("lambert", Vec3::new(0.8, 0.8, 0.5)),
            Material::cook_torrance(
                "ggx",
                Vec3::new(0.5, 0.2, 0.2),
                Vec3::splat(0.04),
                0.3,
                true,
            ),
            Material::cook_torrance(
                "beckmann",
                Vec3::new(0.2, 0.5, 0.2),
                Vec3::splat(0.5),
                0.4,
                false,
            ),
            Material::ward(
                "ward",
                Vec3::new(0.3, 0.3, 0.6),
                Vec3::splat(0.3),
                0.15,
                0.45,
            ),
            Material::gltf("gltf", Vec3::new(0.9, 0.6, 0.3), 0.7, 0.35),
        ];
        for m in models {
            let name = m.name.clone();
            let ground =
                Material::cook_torrance("ground", Vec3::splat(0.4), Vec3::splat(0.04), 0.2, true);
            let mut scene = stage(ground, m);
            scene.ambient = Vec3::ZERO;
            let scene = with_lights(scene, lights.clone());
            assert_certified(r, &name, &scene, CullMode::Lightcuts, W, H);
        }
    });
}

/// A cut that stops at the root, of lights placed so that the root's estimate misses
/// most of its bound: a strong light close above the ground and a twentieth as strong
/// one far above it (one child, whose sigma points put half of its intensity about
/// 16 m up, far from both), and a faint one higher still (the other child). The bound
/// must hold there with little to spare (its error uses 0.90 of it): halving it fails
/// this test. (With the lights of the six-point estimate's day, 0.3 and 20 m up at
/// 1 and 1/3, the four points come close enough to use only 0.50.)
#[test]
fn a_root_only_cut_uses_most_of_its_bound() {
    with_renderer(|r| {
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let scene = with_lights(matte_stage(), lights_the_root_misses(inverse));
        let mut root_only = settings(CullMode::Lightcuts, W, H);
        root_only.culling.error = 1e6;
        let m = assert_certified_at(r, "root only", &scene, root_only);
        assert!(
            m.worst_use_of_bound > 0.6,
            "the root's error uses only {:.3} of its bound",
            m.worst_use_of_bound
        );
    });
}

/// One model and one light kind: the walk may spend almost all of llvmpipe's 65,535
/// loop iterations per invocation on one tree (`FarfieldVariant::cut_cap`). An error
/// target no cut can meet sends every subgroup to the cap; were the budget too large,
/// llvmpipe would end the walk early, silently dropping the rest of the tree, and the
/// bound would not hold (a budget of 66,000 fails here: a pixel of 0.477 came out 0).
#[test]
fn a_capped_cut_spends_the_whole_loop_budget_and_stays_certified() {
    with_renderer(|r| {
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let place = in_box(Vec3::new(-6.0, 0.2, -6.0), Vec3::new(6.0, 4.0, 6.0));
        let scene = with_lights(
            lambert_stage(),
            point_lights(150_000, 5, &place, 1e-3, inverse),
        );
        let mut exacting = settings(CullMode::Lightcuts, 16, 8);
        exacting.culling.error = 1e-6;
        let m = assert_certified_at(r, "capped", &scene, exacting);
        assert!(!m.errors.is_empty(), "nothing was compared");
        let (capped, most) = (m.capped, m.largest_cut);
        assert!(capped > 64, "{capped} of 128 pixels capped");
        // A capped subgroup spends 49,508 loop iterations (the descent's and the
        // estimated nodes', after the reserve of the fallback pass's group cuts, six
        // trees' cuts of up to 2,048 nodes: its blocks are Lambert, but their cuts
        // would pass the block cap); a pixel's cut holds the nodes it accepted, about
        // a third of them (16,508; 21,377 when written without block cuts, with the
        // whole budget).
        assert!(most > 16_000.0, "the largest cut has only {most} nodes");
    });
}

#[test]
fn degenerate_trees() {
    with_renderer(|r| {
        let base = matte_stage();
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let one = point_lights(
            1,
            1,
            in_box(Vec3::new(-1.0, 2.0, -1.0), Vec3::new(1.0, 3.0, 1.0)),
            3.0,
            inverse,
        );
        let two = point_lights(
            2,
            2,
            in_box(Vec3::new(-3.0, 1.0, -3.0), Vec3::new(3.0, 3.0, 3.0)),
            3.0,
            inverse,
        );
        let same = point_lights(700, 3, |_| Vec3::new(0.5, 2.5, 0.5), 0.01, inverse);
        let odd = point_lights(
            1000 + 37,
            4,
            in_box(Vec3::new(-20.0, 0.2, -20.0), Vec3::new(20.0, 4.0, 20.0)),
            1.0,
            inverse,
        );
        let directional = vec![Light::directional(
            Vec3::new(0.3, -1.0, 0.2),
            Vec3::splat(0.8),
        )];
        for (name, lights) in [
            ("one light", one),
            ("two lights", two),
            ("all lights at one point", same),
            ("a count that is not a power of two", odd),
            ("no light in the trees", directional),
        ] {
            let scene = with_lights(base.clone(), lights);
            assert_certified(r, name, &scene, CullMode::Lightcuts, W, H);
        }
    });
}

/// A million lights (2²⁰ point lights and 2¹⁹ spots): their trees' nodes, ~500 MB,
/// are written and read through texel buffers, far beyond a storage buffer's range
/// (lavapipe binds 128 MiB), and the bound holds there as everywhere.
#[test]
fn a_million_lights_fit_in_the_trees() {
    with_renderer(|r| {
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let place = in_box(Vec3::new(-30.0, 0.2, -30.0), Vec3::new(30.0, 8.0, 30.0));
        let mut lights = point_lights(1 << 20, 11, &place, 2e-4, inverse);
        let mut rng = SplitMix64::new(12);
        lights.extend((0..1 << 19).map(|_| {
            let down = Vec3::new(rng.range(-0.5, 0.5), -1.0, rng.range(-0.5, 0.5));
            Light::spot(place(&mut rng), down, 40.0, 2.0, Vec3::splat(4e-4), inverse)
        }));
        let scene = with_lights(matte_stage(), lights);
        let m = assert_certified(r, "a million lights", &scene, CullMode::Lightcuts, 16, 12);
        assert!(!m.errors.is_empty(), "nothing was compared");
    });
}

#[test]
fn the_trees_follow_lights_updated_every_frame() {
    with_renderer(|r| {
        let inverse = Attenuation::InverseSquare { r_min: 0.05 };
        let mut scene = with_lights(
            matte_stage(),
            point_lights(
                600,
                9,
                in_box(Vec3::new(-6.0, 0.5, -6.0), Vec3::new(6.0, 4.0, 6.0)),
                0.3,
                inverse,
            ),
        );
        r.set_scene(&scene).unwrap();
        let lc = settings(CullMode::Lightcuts, W, H);
        for frame in 0..3 {
            for (k, l) in scene.lights.iter_mut().enumerate() {
                if let lightsum::scene::LightKind::Point { position } = &mut l.kind {
                    position.x += 0.7 * ((k + frame) % 5) as f32 - 1.4;
                }
            }
            r.update_lights(&scene.lights).unwrap();
            let updated = r.draw(&lc).unwrap();
            let naive = r
                .draw(&RenderSettings {
                    read_gbuffer: true,
                    ..settings(CullMode::Naive, W, H)
                })
                .unwrap();
            let gb = naive.gbuffer.as_ref().unwrap();
            let tolerance = reference::shade_gbuffer(&scene, gb, W, H).tolerance;
            compare(&format!("frame {frame}"), &naive, &updated, &tolerance);
        }
    });
}

/// Lists shorter than eight lights a tile, which the shade pass sums in its rolled
/// loops (on CPU devices each light loaded directly), leave the far field what lies
/// beyond their ranges as long lists do: a listed light is summed only where the
/// pixel is within its range.
#[test]
fn short_tiled_lists_leave_the_rest_to_the_far_field() {
    with_renderer(|r| {
        let scene = with_lights(
            matte_stage(),
            mixed_lights(
                40,
                11,
                in_box(Vec3::new(-20.0, 0.3, -20.0), Vec3::new(20.0, 5.0, 20.0)),
            ),
        );
        let naive = Naive::render(r, &scene, W, H);
        let m = assert_certified_against(
            r,
            "tiled, short lists",
            &naive,
            settings(CullMode::Tiled, W, H),
        );
        let tiles = u64::from(W.div_ceil(16) * H.div_ceil(16));
        assert!(
            m.list_entries > 0 && m.list_entries < 8 * tiles,
            "{} list entries in {tiles} tiles: not the rolled loops",
            m.list_entries
        );
    });
}

#[test]
fn tiled_and_clustered_take_what_their_lists_leave_from_the_far_field() {
    with_renderer(|r| {
        let scene = with_lights(
            matte_stage(),
            mixed_lights(
                2400,
                6,
                in_box(Vec3::new(-20.0, 0.3, -20.0), Vec3::new(20.0, 5.0, 20.0)),
            ),
        );
        let naive = Naive::render(r, &scene, W, H);
        for mode in [CullMode::Tiled, CullMode::Clustered] {
            assert_certified_against(r, mode.name(), &naive, settings(mode, W, H));
            // Dropping the far lights: the bound says how much they add.
            let drop = RenderSettings {
                culling: Culling {
                    mode,
                    far_field: FarField::Drop,
                    ..Culling::default()
                },
                ..RenderSettings::new(W, H)
            };
            let dropped = r.draw(&drop).unwrap();
            let m = compare(
                &format!("{} dropping", mode.name()),
                &naive.frame,
                &dropped,
                &naive.tolerance,
            );
            assert!(
                m.errors.last().copied().unwrap_or(0.0) > 0.0,
                "dropping changed nothing"
            );
        }
    });
}
