//! Shared test helpers: a validated renderer, reference comparison with failure
//! images, and scene builders.
#![allow(dead_code)]

pub mod opens;

use glam::{Mat4, Vec3};
use lightsum::reference::{self, ReferenceImage};
use lightsum::scene::{Attenuation, Light, Material, SplitMix64};
use lightsum::{ContextOptions, Validation, ValidationLog};
use lightsum::{Frame, RenderSettings, Renderer, Scene};
use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::Arc;

/// `lightsum args` (the binary under test) with the validation layer and its
/// synchronization validation on.
pub fn lightsum(args: &[&str]) -> Output {
    lightsum_with(args, &[])
}

/// [`lightsum`] with extra environment variables.
pub fn lightsum_with(args: &[&str], env: &[(&str, &str)]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lightsum"))
        .args(args)
        .env("LIGHTSUM_VALIDATION", "sync")
        .envs(env.iter().copied())
        .output()
        .expect("run lightsum")
}

/// A renderer on the test device (LIGHTSUM_DEVICE, lavapipe in CI) with the
/// validation layer and synchronization validation on.
pub fn renderer() -> Renderer {
    let mut options = ContextOptions::from_env().expect("LIGHTSUM_* environment");
    options.validation = Validation::Synchronization;
    Renderer::new(&options).expect("a Vulkan device with validation layers")
}

/// Fails the test if the validation layer said anything.
pub fn assert_no_validation_messages(log: &ValidationLog) {
    let messages = log.messages();
    assert!(
        messages.is_empty(),
        "validation messages:\n{}",
        messages.join("\n")
    );
}

/// Runs `f` with a validated renderer, then drops the renderer (destroying every
/// object) and checks that validation stayed silent throughout, teardown included.
pub fn with_renderer<T>(f: impl FnOnce(&mut Renderer) -> T) -> T {
    let mut r = renderer();
    let log: Arc<ValidationLog> = r.validation_log();
    let out = f(&mut r);
    drop(r);
    assert_no_validation_messages(&log);
    out
}

/// Where failing tests write their images.
pub fn output_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("test-output")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn to_png(
    width: u32,
    height: u32,
    rgb: impl Iterator<Item = [f32; 3]>,
    scale: f32,
) -> image::RgbImage {
    let data: Vec<u8> = rgb
        .flat_map(|c| c.map(|x| lightsum::reference::srgb_byte(x * scale)))
        .collect();
    image::RgbImage::from_raw(width, height, data).unwrap()
}

/// Statistics of a GPU-versus-reference comparison.
#[derive(Debug)]
pub struct Comparison {
    /// Channels outside their tolerance.
    pub failures: usize,
    /// Largest |gpu − reference| / tolerance over channels with non-zero tolerance.
    pub worst_ratio: f64,
    /// Largest absolute difference.
    pub max_abs: f32,
    /// Pixels covered by geometry.
    pub covered: usize,
}

/// Compares the HDR frame with the reference per pixel and channel; on failure writes
/// actual, expected and difference images (difference scaled so the worst is white)
/// to `target/tmp/test-output/NAME/` and panics.
pub fn assert_matches_reference(
    name: &str,
    frame: &Frame,
    reference: &ReferenceImage,
) -> Comparison {
    assert_eq!(frame.hdr.len(), reference.value.len());
    let mut cmp = Comparison {
        failures: 0,
        worst_ratio: 0.0,
        max_abs: 0.0,
        covered: 0,
    };
    let mut first = None;
    let gb = frame.gbuffer.as_ref().expect("render with read_gbuffer");
    for (i, (g, (e, tol))) in frame
        .hdr
        .iter()
        .zip(reference.value.iter().zip(&reference.tolerance))
        .enumerate()
    {
        if gb.position[i][3] != 0.0 {
            cmp.covered += 1;
        }
        for c in 0..3 {
            let d = (g[c] - e[c]).abs();
            cmp.max_abs = cmp.max_abs.max(d);
            if tol[c] > 0.0 {
                cmp.worst_ratio = cmp.worst_ratio.max(f64::from(d / tol[c]));
            }
            // NaN on the GPU side fails too.
            if d.is_nan() || d > tol[c] {
                cmp.failures += 1;
                first.get_or_insert((i, c, g[c], e[c], tol[c]));
            }
        }
    }
    if let Some((i, c, g, e, tol)) = first {
        let dir = output_dir(name);
        let (w, h) = (frame.width, frame.height);
        to_png(w, h, frame.hdr.iter().map(|p| [p[0], p[1], p[2]]), 1.0)
            .save(dir.join("actual.png"))
            .unwrap();
        to_png(w, h, reference.value.iter().copied(), 1.0)
            .save(dir.join("expected.png"))
            .unwrap();
        let diffs: Vec<[f32; 3]> = frame
            .hdr
            .iter()
            .zip(&reference.value)
            .map(|(g, e)| [0, 1, 2].map(|c| (g[c] - e[c]).abs()))
            .collect();
        let scale = 1.0 / cmp.max_abs.max(f32::MIN_POSITIVE);
        to_png(w, h, diffs.into_iter(), scale)
            .save(dir.join("difference.png"))
            .unwrap();
        panic!(
            "{name}: {} channels outside tolerance; first at pixel ({}, {}) channel {c}: gpu {g} vs reference {e} (tolerance {tol}); images in {}",
            cmp.failures,
            i as u32 % w,
            i as u32 / w,
            dir.display()
        );
    }
    cmp
}

/// Renders `scene` with the G-buffer read back, shades it with the reference and
/// asserts they agree; also checks the tonemapped image against the CPU tonemap
/// within one 8-bit step. Returns the frame.
pub fn render_and_compare(
    r: &mut Renderer,
    name: &str,
    scene: &Scene,
    width: u32,
    height: u32,
) -> (Frame, Comparison) {
    let settings = RenderSettings {
        read_gbuffer: true,
        ..RenderSettings::new(width, height)
    };
    let frame = r.render(scene, &settings).expect("render");
    let gbuffer = frame.gbuffer.as_ref().unwrap();
    let reference = reference::shade_gbuffer(scene, gbuffer, width, height);
    let cmp = assert_matches_reference(name, &frame, &reference);
    for (i, (hdr, ldr)) in frame.hdr.iter().zip(&frame.ldr).enumerate() {
        let expected = reference::tonemap([hdr[0], hdr[1], hdr[2]], &settings.tonemap);
        for c in 0..3 {
            assert!(
                (i32::from(ldr[c]) - i32::from(expected[c])).abs() <= 1,
                "{name}: tonemap at pixel {i} channel {c}: gpu {} vs cpu {}",
                ldr[c],
                expected[c]
            );
        }
        assert_eq!(ldr[3], 255);
    }
    (frame, cmp)
}

/// A ground plane (material 0) and a unit sphere resting on it (material 1), seen
/// from the front and above.
pub fn stage(ground: Material, sphere: Material) -> Scene {
    Scene {
        ambient: Vec3::splat(0.05),
        background: Vec3::new(0.1, 0.2, 0.3),
        ..Scene::sphere_on_plane(ground, sphere, 8.0, 32, Mat4::from_translation(Vec3::Y))
    }
}

/// `n` point lights at `place(rng)`, each of a random colour × `intensity`, from
/// `seed`.
pub fn point_lights(
    n: usize,
    seed: u64,
    place: impl Fn(&mut SplitMix64) -> Vec3,
    intensity: f32,
    attenuation: Attenuation,
) -> Vec<Light> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let p = place(&mut rng);
            let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            Light::point(p, c * intensity, attenuation)
        })
        .collect()
}

/// A uniform random point in the box [lo, hi].
pub fn in_box(lo: Vec3, hi: Vec3) -> impl Fn(&mut SplitMix64) -> Vec3 {
    move |rng| {
        Vec3::new(
            rng.range(lo.x, hi.x),
            rng.range(lo.y, hi.y),
            rng.range(lo.z, hi.z),
        )
    }
}

/// Fraction of covered pixels whose HDR red+green+blue exceeds `threshold`.
pub fn lit_fraction(frame: &Frame, threshold: f32) -> f64 {
    let gb = frame.gbuffer.as_ref().unwrap();
    let covered: Vec<usize> = (0..frame.hdr.len())
        .filter(|&i| gb.position[i][3] != 0.0)
        .collect();
    let lit = covered
        .iter()
        .filter(|&&i| frame.hdr[i][..3].iter().sum::<f32>() > threshold)
        .count();
    lit as f64 / covered.len().max(1) as f64
}

/// A glTF 2.0 document (buffer embedded as a data: URI): a unit UV sphere at the
/// origin with a metallic-roughness material of `base_color`, `metallic` and
/// `roughness`, one KHR_lights_punctual point light of `intensity` candela (white,
/// no range) at `light`, and a perspective camera at (0, 0, 4) looking at the sphere.
pub fn sphere_gltf(
    base_color: [f32; 3],
    metallic: f32,
    roughness: f32,
    light: [f32; 3],
    intensity: f32,
) -> serde_json::Value {
    use serde_json::json;
    let mesh = lightsum::scene::Mesh::uv_sphere(48, 24);
    let mut bin = Vec::new();
    for v in &mesh.vertices {
        bin.extend(v.position.to_array().iter().flat_map(|x| x.to_le_bytes()));
    }
    for v in &mesh.vertices {
        bin.extend(v.normal.to_array().iter().flat_map(|x| x.to_le_bytes()));
    }
    let n = mesh.vertices.len();
    for i in &mesh.indices {
        bin.extend(i.to_le_bytes());
    }
    let (lo, hi) = mesh.vertices.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), v| (lo.min(v.position), hi.max(v.position)),
    );
    json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "color": [1.0, 1.0, 1.0], "intensity": intensity}
        ]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"mesh": 0},
            {"translation": light, "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"translation": [0.0, 0.0, 4.0], "camera": 0}
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1, "zfar": 100.0}}],
        "materials": [{"pbrMetallicRoughness": {
            "baseColorFactor": [base_color[0], base_color[1], base_color[2], 1.0],
            "metallicFactor": metallic,
            "roughnessFactor": roughness
        }}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0
        }]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": lo.to_array(), "max": hi.to_array()},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5125, "count": mesh.indices.len(), "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 12 * n},
            {"buffer": 0, "byteOffset": 12 * n, "byteLength": 12 * n},
            {"buffer": 0, "byteOffset": 24 * n, "byteLength": 4 * mesh.indices.len()}
        ],
        "buffers": [{
            "byteLength": bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", base64::encode(&bin))
        }]
    })
}
