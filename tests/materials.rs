//! glTF materials (issue 19): generated glTF files with procedural textures, rendered
//! on the device and checked against the CPU reference, which casts each pixel's ray
//! and samples the same textures with Vulkan's filter, wrap and mip rules
//! (`lightsum::reference::surface`); and Khronos' Flight Helmet.

use crate::common;

use common::*;
use glam::{DVec3, Vec3};
use lightsum::reference::surface::{self, SurfaceSample};
use lightsum::scene::loaders::{load_file, LoadOptions};
use lightsum::scene::{Camera, Light};
use lightsum::{Frame, GBuffer, RenderSettings, Scene};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A quad: corners (counter-clockwise seen from +z when `normal` is +z), their uv.
struct Quad {
    positions: [[f32; 3]; 4],
    uv: [[f32; 2]; 4],
    normal: [f32; 3],
    /// Tangent per corner, or none (MikkTSpace then makes them where normal-mapped).
    tangent: Option<[f32; 4]>,
    material: usize,
}

impl Quad {
    /// The square [-h, h]² in the plane z = `z`, facing +z, uv (0, 0) at the top left
    /// (−h, +h) to (`u1`, `v1`) at the bottom right.
    fn facing(h: f32, z: f32, uv0: [f32; 2], uv1: [f32; 2], material: usize) -> Self {
        Self {
            positions: [[-h, -h, z], [h, -h, z], [h, h, z], [-h, h, z]],
            uv: [
                [uv0[0], uv1[1]],
                [uv1[0], uv1[1]],
                [uv1[0], uv0[1]],
                [uv0[0], uv0[1]],
            ],
            normal: [0.0, 0.0, 1.0],
            tangent: Some([1.0, 0.0, 0.0, 1.0]),
            material,
        }
    }

    fn at_x(mut self, dx: f32) -> Self {
        for p in &mut self.positions {
            p[0] += dx;
        }
        self
    }
}

fn png(img: &image::RgbaImage) -> String {
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .unwrap();
    format!("data:image/png;base64,{}", base64::encode(&bytes))
}

/// Writes a glTF file of `quads` with `materials` (JSON), `images`, `textures`
/// (source, sampler) and `samplers` (JSON) to the test's output folder; returns its
/// path.
fn write_gltf(
    name: &str,
    quads: &[Quad],
    materials: Value,
    images: &[image::RgbaImage],
    textures: &[(usize, usize)],
    samplers: Value,
) -> PathBuf {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push = |bin: &mut Vec<u8>, data: &[f32], kind: &str, count: usize, bounds: bool| {
        let offset = bin.len();
        for x in data {
            bin.extend_from_slice(&x.to_le_bytes());
        }
        views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4}));
        let mut a = json!({"bufferView": views.len() - 1, "componentType": 5126, "count": count, "type": kind});
        if bounds {
            let (lo, hi) = data
                .chunks(3)
                .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
                    (
                        std::array::from_fn(|i| lo[i].min(p[i])),
                        std::array::from_fn(|i| hi[i].max(p[i])),
                    )
                });
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        accessors.push(a);
        accessors.len() - 1
    };
    let mut meshes = Vec::new();
    for q in quads {
        let pos = push(&mut bin, q.positions.as_flattened(), "VEC3", 4, true);
        let nrm = push(&mut bin, &[q.normal; 4].concat(), "VEC3", 4, false);
        let uv = push(&mut bin, q.uv.as_flattened(), "VEC2", 4, false);
        let mut attributes = json!({"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv});
        if let Some(t) = q.tangent {
            attributes["TANGENT"] = json!(push(&mut bin, &[t; 4].concat(), "VEC4", 4, false));
        }
        // Indices as floats would be wrong: u16 indices after the floats.
        meshes.push((attributes, q.material));
    }
    let index_offset = bin.len();
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    views.push(json!({"buffer": 0, "byteOffset": index_offset, "byteLength": 12}));
    accessors.push(
        json!({"bufferView": views.len() - 1, "componentType": 5123, "count": 6, "type": "SCALAR"}),
    );
    let indices = accessors.len() - 1;
    let meshes: Vec<Value> = meshes
        .into_iter()
        .map(|(attributes, material)| {
            json!({"primitives": [{"attributes": attributes, "indices": indices, "material": material}]})
        })
        .collect();
    let nodes: Vec<Value> = (0..meshes.len()).map(|i| json!({"mesh": i})).collect();
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_texture_transform"],
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "images": images.iter().map(|i| json!({"uri": png(i)})).collect::<Vec<_>>(),
        "textures": textures.iter().map(|&(s, p)| json!({"source": s, "sampler": p})).collect::<Vec<_>>(),
        "samplers": samplers,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::encode(&bin))}],
    });
    let path = output_dir("materials").join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    path
}

/// `path` loaded, seen from (0, 0, `distance`) looking at the origin, lit by a
/// directional light along −z (so that a face towards +z is lit head-on).
fn load(path: &Path, distance: f32) -> Scene {
    let mut s = load_file(path, &LoadOptions::default()).expect("the generated file loads");
    s.camera = Camera {
        fov_y_degrees: 40.0,
        near: 0.05,
        far: 100.0,
        ..Camera::look_at(Vec3::new(0.0, 0.0, distance), Vec3::ZERO)
    };
    s.lights = vec![Light::directional(
        Vec3::new(0.3, -0.2, -1.0),
        Vec3::splat(2.0),
    )];
    s.ambient = Vec3::splat(0.1);
    s.background = Vec3::ZERO;
    s
}

fn render(scene: &Scene, w: u32, h: u32) -> Frame {
    let settings = RenderSettings {
        read_gbuffer: true,
        ..RenderSettings::new(w, h)
    };
    with_renderer(|r| r.render(scene, &settings).expect("render"))
}

fn solid(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> image::RgbaImage {
    image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(f(x, y)))
}

fn normal_of(g: &GBuffer, i: usize) -> DVec3 {
    let n = g.normal[i];
    DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize()
}

/// The interior pixels both the device and the reference cover (not at an edge).
fn interior<'a>(
    g: &'a GBuffer,
    reference: &'a [Option<SurfaceSample>],
) -> impl Iterator<Item = (usize, SurfaceSample)> + 'a {
    reference.iter().enumerate().filter_map(move |(i, s)| {
        let s = (*s)?;
        (!s.edge && g.position[i][3] != 0.0).then_some((i, s))
    })
}

/// A normal map of one texel tilting the normal by 30° towards +x (the tangent)
/// tilts the G-buffer's normal by that angle, with `scale` 0.5 by atan(0.5·tan 30°);
/// MikkTSpace's tangents (the file gives none) do the same; and the lighting of the
/// tilted normal matches the reference.
#[test]
fn a_normal_map_tilts_the_normal_by_its_angle() {
    let tilt = 30f64.to_radians();
    let code = |x: f64| ((x * 0.5 + 0.5) * 255.0).round() as u8;
    let map = solid(4, 4, |_, _| {
        [code(tilt.sin()), code(0.0), code(tilt.cos()), 255]
    });
    for (scale, tangents) in [(1.0, true), (0.5, true), (1.0, false)] {
        let mut quad = Quad::facing(1.0, 0.0, [0.0, 0.0], [1.0, 1.0], 0);
        if !tangents {
            quad.tangent = None;
        }
        let path = write_gltf(
            &format!("normal-map-{scale}-{tangents}"),
            &[quad],
            json!([{"normalTexture": {"index": 0, "scale": scale}, "pbrMetallicRoughness": {"metallicFactor": 0.0}}]),
            std::slice::from_ref(&map),
            &[(0, 0)],
            json!([{}]),
        );
        let scene = load(&path, 3.0);
        let frame = render(&scene, 48, 48);
        let g = frame.gbuffer.as_ref().unwrap();
        let reference = surface::surfaces(&scene, 48, 48);
        // The texel's own direction, quantised to 8 bits, then scaled.
        let texel = DVec3::new(
            code(tilt.sin()) as f64 / 255.0 * 2.0 - 1.0,
            code(0.0) as f64 / 255.0 * 2.0 - 1.0,
            code(tilt.cos()) as f64 / 255.0 * 2.0 - 1.0,
        );
        let expected = (texel * DVec3::new(scale, scale, 1.0)).normalize();
        let angle = expected.x.atan2(expected.z).to_degrees();
        let mut count = 0;
        for (i, s) in interior(g, &reference) {
            let n = normal_of(g, i);
            let off = n.angle_between(expected).to_degrees();
            assert!(
                off < 0.1,
                "scale {scale}: normal {n} is {off}° from {expected} ({angle}°)"
            );
            assert!(s.normal.angle_between(expected).to_degrees() < 1e-6);
            count += 1;
        }
        assert!(count > 500, "{count} interior pixels");
        render_and_compare_frame(&format!("normal-map-{scale}-{tangents}"), &scene, &frame);
    }
}

/// Shades the frame's G-buffer with the reference and compares.
fn render_and_compare_frame(name: &str, scene: &Scene, frame: &Frame) {
    let g = frame.gbuffer.as_ref().unwrap();
    let reference = lightsum::reference::shade_gbuffer(scene, g, frame.width, frame.height);
    assert_matches_reference(name, frame, &reference);
}

/// A metallic-roughness texture whose G (roughness) rises along u and B (metallic)
/// along v, times factors 0.8 and 0.5: the G-buffer's pbr attachment holds the
/// reference's values to within 8-bit rounding, and the shading of them matches.
#[test]
fn a_roughness_metallic_gradient_reaches_the_g_buffer() {
    let texture = solid(64, 64, |x, y| [0, (x * 4) as u8, (y * 4) as u8, 255]);
    let path = write_gltf(
        "roughness-metallic",
        &[Quad::facing(1.0, 0.0, [0.0, 0.0], [1.0, 1.0], 0)],
        json!([{"pbrMetallicRoughness": {"metallicRoughnessTexture": {"index": 0}, "roughnessFactor": 0.8, "metallicFactor": 0.5}}]),
        &[texture],
        &[(0, 0)],
        json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}]),
    );
    let scene = load(&path, 3.0);
    let frame = render(&scene, 64, 64);
    assert_eq!(frame.gbuffer_bytes_per_pixel, 36, "full + pbr");
    let g = frame.gbuffer.as_ref().unwrap();
    let reference = surface::surfaces(&scene, 64, 64);
    let (mut count, mut lo, mut hi) = (0, f64::MAX, f64::MIN);
    for (i, s) in interior(g, &reference) {
        let [rough, metal] = s.pbr.expect("a metallic-roughness map");
        let p = g.pbr[i];
        assert_eq!(p[3], 1.0, "pixel {i}: no pbr written");
        for (got, want, what) in [(p[0], rough, "roughness"), (p[1], metal, "metallic")] {
            let got = got as f64;
            assert!(
                (got - want).abs() <= 2.5 / 255.0,
                "pixel {i}: {what} {got} vs {want}"
            );
        }
        lo = lo.min(rough);
        hi = hi.max(rough);
        count += 1;
    }
    assert!(
        count > 1000 && hi - lo > 0.5,
        "{count} pixels, roughness {lo}..{hi}"
    );
    render_and_compare_frame("roughness-metallic", &scene, &frame);
}

/// An emissive texture times the emissive factor: on its quad the G-buffer's
/// emissive attachment holds the texture's (sRGB-decoded) sample and the pixel
/// emits factor × sample; on a quad of the same scene whose material has only the
/// factor, the attachment says "none" and the pixel emits the factor. The frame's
/// G-buffer has the emissive attachment but not the pbr one (36 bytes a pixel).
#[test]
fn an_emissive_texture_multiplies_the_emission() {
    let texture = solid(8, 8, |x, _| {
        if x < 4 {
            [200, 100, 50, 255]
        } else {
            [40, 220, 120, 255]
        }
    });
    let path = write_gltf(
        "emissive",
        &[
            Quad::facing(0.9, 0.0, [0.0, 0.0], [1.0, 1.0], 0).at_x(-1.0),
            Quad::facing(0.9, 0.0, [0.0, 0.0], [1.0, 1.0], 1).at_x(1.0),
        ],
        json!([
            {"emissiveTexture": {"index": 0}, "emissiveFactor": [1.0, 0.5, 0.25], "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]}},
            {"emissiveFactor": [0.3, 0.6, 0.9], "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0]}},
        ]),
        &[texture],
        &[(0, 0)],
        json!([{"magFilter": 9728, "minFilter": 9728}]),
    );
    let mut scene = load(&path, 4.0);
    scene.lights.clear();
    scene.ambient = Vec3::ZERO;
    let (w, h) = (96, 48);
    let frame = render(&scene, w, h);
    assert_eq!(frame.gbuffer_bytes_per_pixel, 36);
    let g = frame.gbuffer.as_ref().unwrap();
    let reference = surface::surfaces(&scene, w, h);
    let mut checked = [0; 2];
    for (i, s) in interior(g, &reference) {
        let e = g.emissive[i];
        let hdr = frame.hdr[i];
        let factor = scene.materials[s.material].emission;
        if s.object == 0 {
            let want = s.emissive.expect("an emissive map");
            assert_eq!(e[3], 1.0, "pixel {i}: no emissive written");
            for c in 0..3 {
                assert!(
                    (e[c] as f64 - want[c]).abs() < 4e-3,
                    "pixel {i}: emissive {e:?} vs reference {want:?}"
                );
                let emitted = factor[c] * e[c];
                assert!(
                    (hdr[c] - emitted).abs() <= 1e-5 + 1e-5 * emitted,
                    "pixel {i}: HDR {hdr:?} vs emission {emitted} in channel {c}"
                );
            }
        } else {
            assert_eq!(e, [0.0; 4], "pixel {i}: an emissive sample where none");
            for c in 0..3 {
                assert!((hdr[c] - factor[c]).abs() < 1e-6, "pixel {i}: {hdr:?}");
            }
        }
        checked[s.object] += 1;
    }
    assert!(checked.iter().all(|&c| c > 200), "{checked:?}");
    render_and_compare_frame("emissive", &scene, &frame);
}

/// The G-buffer has what the scene needs (docs/gbuffer.md): the default scene is
/// drawn lean (24 bytes a pixel) unless the G-buffer is read back (32); a material
/// with a metallic-roughness and an emissive map adds both optional attachments
/// (40), and the image is the same with and without the read-back.
#[test]
fn g_buffer_layouts_follow_the_materials() {
    let settings = |read_gbuffer| RenderSettings {
        read_gbuffer,
        ..RenderSettings::new(48, 32)
    };
    let default = Scene::default_scene();
    let texture = solid(4, 4, |x, y| [(x * 60) as u8, (y * 60) as u8, 90, 255]);
    let path = write_gltf(
        "layouts",
        &[Quad::facing(1.0, 0.0, [0.0, 0.0], [1.0, 1.0], 0)],
        json!([{"emissiveTexture": {"index": 0}, "emissiveFactor": [0.2, 0.2, 0.2], "pbrMetallicRoughness": {"metallicRoughnessTexture": {"index": 0}}}]),
        &[texture],
        &[(0, 0)],
        json!([{}]),
    );
    let both = load(&path, 3.0);
    with_renderer(|r| {
        let lean = r.render(&default, &settings(false)).unwrap();
        let full = r.render(&default, &settings(true)).unwrap();
        assert_eq!(
            (lean.gbuffer_bytes_per_pixel, full.gbuffer_bytes_per_pixel),
            (24, 32)
        );
        let without = r.render(&both, &settings(false)).unwrap();
        let with = r.render(&both, &settings(true)).unwrap();
        assert_eq!(without.gbuffer_bytes_per_pixel, 40);
        assert_eq!(with.gbuffer_bytes_per_pixel, 40);
        assert_eq!(without.hdr, with.hdr);
        let g = with.gbuffer.unwrap();
        let written = |v: &[[f32; 4]]| v.iter().filter(|p| p[3] == 1.0).count();
        assert!(written(&g.pbr) > 200 && written(&g.emissive) == written(&g.pbr));
    });
}

/// UVs from −1 to 2 on three quads whose samplers repeat, mirror and clamp a 4×4
/// texture of distinct nearest-filtered texels: every interior pixel has the
/// reference's texel (pixels within a hair of a texel boundary are skipped).
#[test]
fn wrap_modes_apply_outside_0_to_1() {
    let texture = solid(4, 4, |x, y| [(x * 80) as u8, (y * 80) as u8, 200, 255]);
    let quads = [
        Quad::facing(0.45, 0.0, [-1.0, -1.0], [2.0, 2.0], 0).at_x(-1.0),
        Quad::facing(0.45, 0.0, [-1.0, -1.0], [2.0, 2.0], 1),
        Quad::facing(0.45, 0.0, [-1.0, -1.0], [2.0, 2.0], 2).at_x(1.0),
    ];
    let materials = json!([0, 1, 2]
        .iter()
        .map(|t| json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": t}, "metallicFactor": 0.0}}))
        .collect::<Vec<_>>());
    let nearest =
        |wrap: u32| json!({"magFilter": 9728, "minFilter": 9728, "wrapS": wrap, "wrapT": wrap});
    let path = write_gltf(
        "wrap-modes",
        &quads,
        materials,
        &[texture],
        &[(0, 0), (0, 1), (0, 2)],
        json!([nearest(10497), nearest(33648), nearest(33071)]),
    );
    let scene = load(&path, 3.2);
    let (w, h) = (300, 120);
    let frame = render(&scene, w, h);
    let g = frame.gbuffer.as_ref().unwrap();
    let reference = surface::surfaces(&scene, w, h);
    let mut checked = [0; 3];
    let mut distinct = std::collections::HashSet::new();
    for (i, s) in interior(g, &reference) {
        // A nearest texel is ambiguous at its boundary: skip pixels whose
        // reference differs from a neighbour's.
        let (x, y) = (i as u32 % w, i as u32 / w);
        let same = |dx: i32, dy: i32| {
            let j = ((y as i32 + dy) as u32 * w + (x as i32 + dx) as u32) as usize;
            reference[j].is_some_and(|r| r.albedo == s.albedo)
        };
        if ![(1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .all(|&(dx, dy)| same(dx, dy))
        {
            continue;
        }
        let a = g.albedo[i];
        for c in 0..3 {
            assert!(
                (a[c] as f64 - s.albedo[c]).abs() < 4e-3, // llvmpipe decodes sRGB to within a few 10⁻⁴
                "object {} pixel ({x}, {y}): albedo {a:?} vs reference {:?}",
                s.object,
                s.albedo
            );
        }
        distinct.insert((s.object, (a[0] * 255.0) as u32, (a[1] * 255.0) as u32));
        checked[s.object] += 1;
    }
    assert!(checked.iter().all(|&c| c > 100), "{checked:?}");
    assert!(
        distinct.len() > 30,
        "{} distinct texels seen",
        distinct.len()
    );
}

/// A floor receding to the horizon with a one-texel checker repeated 64 times:
/// with mipmaps (trilinear, the file's sampler), far pixels approach the texture's
/// mean instead of aliasing to black and white; with a nearest sampler without
/// mipmaps they alias (so the check can fail). The device's albedo follows the
/// reference's mip chain row by row.
#[test]
fn far_high_frequency_textures_approach_their_mean() {
    let checker = solid(256, 256, |x, y| {
        let v = if (x + y) % 2 == 0 { 255 } else { 0 };
        [v, v, v, 255]
    });
    let floor = |material| Quad {
        positions: [
            [-40.0, -1.0, 5.0],
            [40.0, -1.0, 5.0],
            [40.0, -1.0, -200.0],
            [-40.0, -1.0, -200.0],
        ],
        uv: [[0.0, 64.0], [64.0, 64.0], [64.0, 0.0], [0.0, 0.0]],
        normal: [0.0, 1.0, 0.0],
        tangent: Some([1.0, 0.0, 0.0, 1.0]),
        material,
    };
    let spread = |sampler: Value, name: &str| {
        let path = write_gltf(
            name,
            &[floor(0)],
            json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}}]),
            std::slice::from_ref(&checker),
            &[(0, 0)],
            json!([sampler]),
        );
        let mut scene = load(&path, 3.0);
        scene.camera = Camera {
            far: 500.0,
            ..Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::new(0.0, -0.4, -10.0))
        };
        let (w, h) = (96, 64);
        let frame = render(&scene, w, h);
        let g = frame.gbuffer.clone().unwrap();
        let reference = surface::surfaces(&scene, w, h);
        // The far half of the floor's rows: their mean distance from the mean (0.5).
        let rows: Vec<u32> = (0..h)
            .filter(|&y| (0..w).all(|x| reference[(y * w + x) as usize].is_some()))
            .collect();
        let far = &rows[..rows.len() / 2];
        let mut dev = 0.0;
        let mut n = 0;
        for &y in far {
            for x in 0..w {
                let i = (y * w + x) as usize;
                dev += (g.albedo[i][0] as f64 - 0.5).abs();
                n += 1;
            }
        }
        (dev / n as f64, g, reference, far.to_vec(), w)
    };
    let (mip_dev, g, reference, far, w) = spread(
        json!({"magFilter": 9729, "minFilter": 9987}),
        "far-checker-mipmapped",
    );
    let (alias_dev, ..) = spread(
        json!({"magFilter": 9728, "minFilter": 9728}),
        "far-checker-nearest",
    );
    assert!(
        mip_dev < 0.05,
        "mipmapped far pixels lie {mip_dev} from the mean"
    );
    assert!(
        alias_dev > 0.3,
        "nearest far pixels lie only {alias_dev} from the mean"
    );
    // Row means against the reference (LOD rounding differs per pixel; rows average it).
    for y in far {
        let (mut gpu, mut cpu) = (0.0, 0.0);
        for x in 0..w {
            let i = (y * w + x) as usize;
            gpu += g.albedo[i][0] as f64;
            cpu += reference[i].unwrap().albedo[0];
        }
        let (gpu, cpu) = (gpu / w as f64, cpu / w as f64);
        assert!(
            (gpu - cpu).abs() < 0.03,
            "row {y}: device {gpu} vs reference {cpu}"
        );
    }
}

/// MASK: a texture whose alpha is 0.2 on the left and 0.8 on the right, cutoff 0.5,
/// covers the right half only (as the reference does, pixel by pixel away from the
/// cut); BLEND at alpha 0.25 covers 4 of every 16 pixels of each 4×4 block (the
/// documented screen-door transparency).
#[test]
fn mask_cuts_out_and_blend_dithers() {
    let halves = solid(8, 8, |x, _| [255, 255, 255, if x < 4 { 51 } else { 204 }]);
    let path = write_gltf(
        "alpha",
        &[
            Quad::facing(0.9, 0.0, [0.0, 0.0], [1.0, 1.0], 0).at_x(-1.0),
            Quad::facing(0.9, 0.0, [0.0, 0.0], [1.0, 1.0], 1).at_x(1.0),
        ],
        json!([
            {"alphaMode": "MASK", "alphaCutoff": 0.5, "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
            {"alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 0.25]}},
        ]),
        &[halves],
        &[(0, 0)],
        json!([{"magFilter": 9728, "minFilter": 9728}]),
    );
    let scene = load(&path, 4.0);
    let (w, h) = (96, 48);
    let frame = render(&scene, w, h);
    let g = frame.gbuffer.as_ref().unwrap();
    let reference = surface::surfaces(&scene, w, h);
    let mut masked = [0, 0];
    for (i, &r) in reference.iter().enumerate() {
        let covered = g.position[i][3] != 0.0;
        let x = i as u32 % w;
        if x < w / 2 {
            // The MASK quad: skip the column at the cut (u = 0.5).
            let near_cut = {
                let centre = w as f64 / 4.0;
                ((x as f64 + 0.5) - centre).abs() < 1.0
            };
            if !near_cut && r.is_none_or(|s| !s.edge) {
                assert_eq!(covered, r.is_some(), "MASK pixel ({x}, {})", i as u32 / w);
            }
            masked[usize::from(covered)] += 1;
        }
    }
    assert!(masked[0] > 0 && masked[1] > 200, "{masked:?}");
    // BLEND: every whole 4×4 block inside the quad has 4 covered pixels.
    let mut blocks = 0;
    for by in (0..h).step_by(4) {
        for bx in (w / 2..w).step_by(4) {
            let pixels: Vec<usize> = (0..16)
                .map(|k| ((by + k / 4) * w + bx + k % 4) as usize)
                .collect();
            let inside = pixels
                .iter()
                .all(|&i| reference[i].is_some() || surface_inside_blend(&scene, i, w, h));
            if !inside {
                continue;
            }
            let covered = pixels.iter().filter(|&&i| g.position[i][3] != 0.0).count();
            assert_eq!(covered, 4, "block at ({bx}, {by})");
            blocks += 1;
        }
    }
    assert!(blocks > 10, "{blocks} blocks checked");
}

/// Whether pixel i lies on the BLEND quad (the reference drops dithered-out pixels,
/// so this asks for the quad made opaque).
fn surface_inside_blend(scene: &Scene, i: usize, w: u32, h: u32) -> bool {
    thread_local! {
        static OPAQUE: std::cell::RefCell<Option<Vec<bool>>> = const { std::cell::RefCell::new(None) };
    }
    OPAQUE.with(|o| {
        let mut o = o.borrow_mut();
        let v = o.get_or_insert_with(|| {
            let mut s = scene.clone();
            for m in &mut s.materials {
                m.alpha_mode = lightsum::scene::AlphaMode::Opaque;
            }
            surface::surfaces(&s, w, h)
                .iter()
                .map(|r| r.is_some_and(|s| !s.edge && s.object == 1))
                .collect()
        });
        v[i]
    })
}

/// Seen from behind, a double-sided quad is drawn with the normal flipped towards
/// the viewer (and lit so); a single-sided one is culled, as glTF specifies.
#[test]
fn a_double_sided_quad_seen_from_behind_is_lit_with_the_flipped_normal() {
    for double_sided in [true, false] {
        let path = write_gltf(
            &format!("sides-{double_sided}"),
            &[Quad::facing(1.0, 0.0, [0.0, 0.0], [1.0, 1.0], 0)],
            json!([{"doubleSided": double_sided, "pbrMetallicRoughness": {"metallicFactor": 0.0}}]),
            &[],
            &[],
            json!([]),
        );
        let mut scene = load(&path, -3.0);
        scene.lights = vec![Light::directional(
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::splat(2.0),
        )];
        let frame = render(&scene, 32, 32);
        let g = frame.gbuffer.as_ref().unwrap();
        let covered: Vec<usize> = (0..g.position.len())
            .filter(|&i| g.position[i][3] != 0.0)
            .collect();
        if double_sided {
            assert!(covered.len() > 300, "{} covered", covered.len());
            for &i in &covered {
                let n = normal_of(g, i);
                assert!((n - DVec3::NEG_Z).length() < 1e-4, "normal {n}");
                assert!(frame.hdr[i][0] > 0.1, "the back is lit: {:?}", frame.hdr[i]);
            }
            render_and_compare_frame("sides", &scene, &frame);
        } else {
            assert!(
                covered.is_empty(),
                "a single-sided back face drawn at {} pixels",
                covered.len()
            );
        }
    }
}

fn flight_helmet() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/FlightHelmet/FlightHelmet.gltf")
}

/// MikkTSpace's tangents against Flight Helmet's own (the file has both normals and
/// tangents, exported with MikkTSpace): nearly all corners agree in direction and
/// handedness.
#[test]
fn mikktspace_tangents_agree_with_a_files_own() {
    let scene = load_file(&flight_helmet(), &LoadOptions::default()).unwrap();
    let (mut angles, mut flips, mut total) = (Vec::new(), 0, 0);
    for mesh in &scene.meshes {
        let ours =
            lightsum::scene::loaders::mikktspace_corner_tangents(mesh).expect("MikkTSpace runs");
        for (k, &i) in mesh.indices.iter().enumerate() {
            let file = mesh.vertices[i as usize].tangent;
            let t = ours[k];
            if t.truncate().length() < 0.5 {
                continue;
            }
            angles.push(t.truncate().angle_between(file.truncate()).to_degrees());
            flips += usize::from((t.w < 0.0) != (file.w < 0.0));
            total += 1;
        }
    }
    angles.sort_by(f32::total_cmp);
    let at = |q: f64| angles[((angles.len() - 1) as f64 * q) as usize];
    eprintln!(
        "{total} corners: median {}°, 90% {}°, 99% {}°, flips {flips}",
        at(0.5),
        at(0.9),
        at(0.99)
    );
    assert!(total > 10_000);
    assert!(
        at(0.5) < 1.0 && at(0.9) < 5.0,
        "median {}°, 90% {}°",
        at(0.5),
        at(0.9)
    );
    assert!(
        (flips as f64) < 0.01 * total as f64,
        "{flips} of {total} handedness flips"
    );
}

/// Flight Helmet loads with every texture (15 images: base colour, normal and
/// occlusion-roughness-metallic of 5 materials), renders matching the reference's
/// shading of its G-buffer, and each kind of map changes the picture.
#[test]
fn flight_helmet_renders_with_every_texture() {
    let mut scene = load_file(&flight_helmet(), &LoadOptions::default()).unwrap();
    assert_eq!(scene.textures.len(), 15);
    for m in &scene.materials {
        assert!(m.texture.is_some() && m.normal_map.is_some(), "{}", m.name);
        assert!(
            m.metallic_roughness_map.is_some() && m.occlusion_map.is_some(),
            "{}",
            m.name
        );
    }
    assert!(scene.materials.iter().any(|m| m.double_sided));
    assert!(scene
        .materials
        .iter()
        .any(|m| m.alpha_mode == lightsum::scene::AlphaMode::Blend));
    scene.lights = vec![
        Light::directional(Vec3::new(-0.5, -0.6, -1.0), Vec3::splat(2.5)),
        Light::directional(Vec3::new(0.8, -0.2, 0.3), Vec3::splat(0.8)),
    ];
    scene.ambient = Vec3::splat(0.3);
    let (w, h) = (160, 200);
    let frame = render(&scene, w, h);
    assert_eq!(
        frame.gbuffer_bytes_per_pixel, 36,
        "full + pbr, no emissive map"
    );
    render_and_compare_frame("flight-helmet", &scene, &frame);
    let changed = |edit: &dyn Fn(&mut lightsum::scene::Material)| {
        let mut s = scene.clone();
        s.materials.iter_mut().for_each(edit);
        let other = render(&s, w, h);
        frame
            .hdr
            .iter()
            .zip(&other.hdr)
            .filter(|(a, b)| (0..3).any(|c| (a[c] - b[c]).abs() > 0.01))
            .count()
    };
    let covered = frame
        .gbuffer
        .as_ref()
        .unwrap()
        .position
        .iter()
        .filter(|p| p[3] != 0.0)
        .count();
    for (what, edit) in [
        (
            "normal",
            &(|m: &mut lightsum::scene::Material| m.normal_map = None) as &dyn Fn(&mut _),
        ),
        (
            "metallic-roughness",
            &|m: &mut lightsum::scene::Material| m.metallic_roughness_map = None,
        ),
        ("occlusion", &|m: &mut lightsum::scene::Material| {
            m.occlusion_map = None
        }),
        ("base colour", &|m: &mut lightsum::scene::Material| {
            m.texture = None
        }),
    ] {
        let n = changed(edit);
        eprintln!("without the {what} maps {n} of {covered} pixels change");
        assert!(
            n * 10 > covered,
            "without the {what} maps only {n} of {covered} pixels change"
        );
    }
}
