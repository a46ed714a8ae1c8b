//! Scenes from files: the real assets load and render; KHR_lights_punctual lights sit
//! where the file puts them and fall off as the specification says; bad files exit
//! with code 2 and a message naming the file and the place.

use crate::common;

use common::*;
use glam::{DVec3, Vec3};
use lightsum::reference::{brdf, shading_frame};
use lightsum::scene::loaders::{load_file, LoadOptions};
use lightsum::scene::{Attenuation, LightKind, Limits, Scene};
use lightsum::RenderSettings;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn load(name: &str) -> Scene {
    let mut s =
        load_file(&data(name), &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    if s.lights.is_empty() {
        s.add_random_lights(64, 3).unwrap();
    }
    s
}

fn mean_rgb(frame: &lightsum::Frame) -> Vec3 {
    let gb = frame.gbuffer.as_ref().unwrap();
    let (mut sum, mut n) = (Vec3::ZERO, 0.0);
    for (i, p) in frame.hdr.iter().enumerate() {
        if gb.position[i][3] != 0.0 {
            sum += Vec3::new(p[0], p[1], p[2]);
            n += 1.0;
        }
    }
    sum / n
}

#[test]
fn every_real_asset_loads_renders_and_matches_the_reference() {
    with_renderer(|r| {
        for name in [
            "Box.gltf",
            "BoxTextured.gltf",
            "BoxVertexColors.gltf",
            "Cameras.gltf",
            "CornellBox-Original.obj",
            "cornell_box.obj",
            "cube_usemtl.obj",
        ] {
            let scene = load(name);
            let (frame, cmp) = render_and_compare(r, name, &scene, 64, 48);
            assert!(
                cmp.covered > 100,
                "{name}: only {} pixels covered",
                cmp.covered
            );
            let m = mean_rgb(&frame);
            // glTF scenes have no ambient light: the random lights are all there is
            // (the glTF boxes' brightest channel averages 0.01 to 0.04).
            assert!(m.max_element() > 0.005, "{name}: too dark ({m})");
        }
    });
}

#[test]
fn gltf_materials_textures_and_vertex_colours() {
    let box_ = load_file(&data("Box.gltf"), &LoadOptions::default()).unwrap();
    assert_eq!(box_.materials.len(), 1);
    let m = &box_.materials[0];
    assert_eq!(m.model, lightsum::scene::ShadingModel::Gltf);
    assert!(
        (m.diffuse - Vec3::new(0.8, 0.0, 0.0)).length() < 1e-6,
        "baseColorFactor: {}",
        m.diffuse
    );
    // Box.gltf's node matrix turns the mesh: the object transform is not identity.
    assert_ne!(box_.objects[0].transform, glam::Mat4::IDENTITY);

    let textured = load_file(&data("BoxTextured.gltf"), &LoadOptions::default()).unwrap();
    assert_eq!(textured.textures.len(), 1);
    assert_eq!(
        (textured.textures[0].width, textured.textures[0].height),
        (211, 211)
    );
    assert_eq!(textured.materials[0].texture, Some(0));

    let colours = load_file(&data("BoxVertexColors.gltf"), &LoadOptions::default()).unwrap();
    let distinct: std::collections::HashSet<[u32; 4]> = colours
        .meshes
        .iter()
        .flat_map(|m| {
            m.vertices
                .iter()
                .map(|v| v.color.to_array().map(f32::to_bits))
        })
        .collect();
    assert!(
        distinct.len() > 4,
        "COLOR_0 is read: {} distinct colours",
        distinct.len()
    );

    with_renderer(|r| {
        let mut s = textured.clone();
        s.add_random_lights(32, 1).unwrap();
        let frame = r
            .render(
                &s,
                &RenderSettings {
                    read_gbuffer: true,
                    ..RenderSettings::new(64, 64)
                },
            )
            .unwrap();
        let gb = frame.gbuffer.unwrap();
        // The texture varies the G-buffer's albedo across the box.
        let albedos: std::collections::HashSet<u32> = gb
            .albedo
            .iter()
            .filter(|a| a[3] > 0.0)
            .map(|a| (a[2] * 100.0) as u32)
            .collect();
        assert!(
            albedos.len() > 5,
            "texture sampled: {} distinct blue levels",
            albedos.len()
        );
    });
}

#[test]
fn gltf_cameras_first_by_default_and_chosen_by_index() {
    let first = load_file(&data("Cameras.gltf"), &LoadOptions::default()).unwrap();
    assert!(
        first.camera.orthographic.is_none(),
        "the first camera is the perspective one"
    );
    let second = load_file(
        &data("Cameras.gltf"),
        &LoadOptions {
            camera: Some(1),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert!(
        second.camera.orthographic.is_some(),
        "camera 1 is orthographic"
    );
    let e = load_file(
        &data("Cameras.gltf"),
        &LoadOptions {
            camera: Some(7),
            ..LoadOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("--camera 7"), "{e}");
    with_renderer(|r| {
        let mut s = second;
        s.add_random_lights(16, 2).unwrap();
        render_and_compare(r, "orthographic", &s, 48, 48);
    });
}

#[test]
fn obj_materials_map_onto_phong() {
    let s = load_file(&data("CornellBox-Original.obj"), &LoadOptions::default()).unwrap();
    let by_name = |n: &str| {
        s.materials
            .iter()
            .find(|m| m.name == n)
            .unwrap_or_else(|| panic!("{n}"))
    };
    let light = by_name("light");
    assert_eq!(light.emission, Vec3::new(17.0, 12.0, 4.0), "Ke → I_e");
    let left = by_name("leftWall");
    assert!(
        left.diffuse.x > 0.5 && left.diffuse.y < 0.1,
        "Kd → ρ_d: {}",
        left.diffuse
    );
    // illum 2 keeps Ks; the tobj box's `illum 2` red has Ks 0 0 0.
    let tobj = load_file(&data("cornell_box.obj"), &LoadOptions::default()).unwrap();
    assert_eq!(
        tobj.materials
            .iter()
            .find(|m| m.name == "red")
            .unwrap()
            .specular,
        Vec3::ZERO
    );
    // Ka 20 20 20 is clamped to 1 (with a warning), not rejected.
    assert_eq!(
        tobj.materials
            .iter()
            .find(|m| m.name == "light")
            .unwrap()
            .ambient,
        Vec3::ONE
    );
    // The front wall's face is commented out: it is skipped, not an error.
    assert!(tobj.meshes.iter().all(|m| m.name != "front_wall"));
    // `usemtl mtl3` is undefined: a default material, not an error.
    let cube = load_file(&data("cube_usemtl.obj"), &LoadOptions::default()).unwrap();
    assert!(cube.materials.iter().any(|m| m.name == "default"));
}

/// KHR_lights_punctual: the point light sits at its node's translation, and its
/// contribution at every lit ground point is f_r·⟨n,l⟩·I·clamp(1 − (d/range)⁴, 0, 1)/d²,
/// the extension's recommended falloff, written out here rather than taken from
/// lightsum's attenuation code.
#[test]
fn gltf_punctual_lights_where_the_file_puts_them_with_the_specified_falloff() {
    let scene = load_file(&data("punctual.gltf"), &LoadOptions::default()).unwrap();
    assert_eq!(scene.lights.len(), 2);
    let point = scene
        .lights
        .iter()
        .find(|l| matches!(l.kind, LightKind::Point { .. }))
        .unwrap();
    let LightKind::Point { position } = point.kind else {
        unreachable!()
    };
    assert!(
        (position - Vec3::new(0.5, 2.0, -0.25)).length() < 1e-6,
        "{position}"
    );
    assert_eq!(point.intensity, Vec3::new(1.0, 0.9, 0.8) * 3.0);
    assert!(matches!(point.attenuation, Attenuation::Windowed { range, .. } if range == 3.5));
    let spot = scene
        .lights
        .iter()
        .find(|l| matches!(l.kind, LightKind::SpotSmooth { .. }))
        .unwrap();
    let LightKind::SpotSmooth {
        direction,
        inner_degrees,
        outer_degrees,
        ..
    } = spot.kind
    else {
        unreachable!()
    };
    assert!(
        (direction.normalize() - -Vec3::Y).length() < 1e-5,
        "the spot's node turns -z to -y: {direction}"
    );
    assert!(
        (inner_degrees - 0.2f32.to_degrees()).abs() < 1e-4
            && (outer_degrees - 0.4f32.to_degrees()).abs() < 1e-4
    );

    with_renderer(|r| {
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(96, 96)
        };
        let only_point = Scene {
            lights: vec![*point],
            ..scene.clone()
        };
        let none = Scene {
            lights: vec![],
            ..scene.clone()
        };
        let with = r.render(&only_point, &settings).unwrap();
        let without = r.render(&none, &settings).unwrap();
        let gb = with.gbuffer.as_ref().unwrap();
        let m = &scene.materials[0];
        let (mut checked, mut brightest) = (0, (0.0f32, Vec3::ZERO));
        for i in 0..with.hdr.len() {
            if gb.material[i] != 0 {
                continue;
            }
            let p = Vec3::from_slice(&gb.position[i][..3]);
            let contribution = with.hdr[i][1] - without.hdr[i][1];
            let d = (position - p).length() as f64;
            let l = ((position - p).as_dvec3() / d).normalize();
            let v = (scene.camera.position - p).as_dvec3().normalize();
            let frame = shading_frame(DVec3::Y, [0.0; 4]);
            let f = brdf::eval(m, &frame, l, v).f.y;
            let window = (1.0 - (d / 3.5).powi(4)).clamp(0.0, 1.0);
            let expected = f * l.y * 0.9 * 3.0 * window / (d * d);
            let tol = 2e-5 * expected.max(1e-3) + 1e-6;
            assert!(
                (contribution as f64 - expected).abs() <= tol,
                "at {p}: {contribution} vs {expected}"
            );
            if contribution > brightest.0 {
                brightest = (contribution, p);
            }
            checked += 1;
        }
        assert!(checked > 1000);
        let foot = Vec3::new(0.5, 0.0, -0.25);
        assert!(
            (brightest.1 - foot).length() < 0.3,
            "brightest at {}, the light's foot is {foot}",
            brightest.1
        );
    });
}

#[test]
fn size_limits_are_enforced() {
    let s = Scene::default_scene();
    let e = s
        .validate_with(&Limits {
            max_triangles: 100,
            ..Limits::default()
        })
        .unwrap_err();
    assert!(
        e.to_string().contains("triangles exceed the limit of 100"),
        "{e}"
    );
    let e = s
        .validate_with(&Limits {
            max_lights: 10,
            ..Limits::default()
        })
        .unwrap_err();
    assert!(
        e.to_string().contains("lights exceed the limit of 10"),
        "{e}"
    );
}

fn lightsum(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lightsum"))
        .args(args)
        .output()
        .unwrap()
}

/// Writes `content` to a fresh file `name` under the test's temporary folder.
fn scratch(name: &str, content: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad-input");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

fn expect_input_error(path: &Path, needles: &[&str]) {
    let out = path.with_extension("out.png");
    let _ = std::fs::remove_file(&out);
    let o = lightsum(&[
        "render",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "16",
        "--height",
        "16",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{}: {err}", path.display());
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(
        err.contains(&*name),
        "the message names the file {name}: {err}"
    );
    for n in needles {
        assert!(
            err.contains(n),
            "{}: message should contain `{n}`: {err}",
            path.display()
        );
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no output file after an input error");
}

fn punctual() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data("punctual.gltf")).unwrap()).unwrap()
}

#[test]
fn bad_files_exit_2_naming_file_and_field() {
    expect_input_error(&data("no-such-file.gltf"), &["cannot read"]);
    expect_input_error(
        &scratch("scene.txt", b"hello"),
        &[".txt is not a scene format"],
    );
    let box_text = std::fs::read(data("Box.gltf")).unwrap();
    expect_input_error(
        &scratch("truncated.gltf", &box_text[..box_text.len() / 2]),
        &["not valid glTF JSON"],
    );
    expect_input_error(
        &scratch("corrupt.glb", b"glTF\x02\x00\x00\x00garbage-not-a-glb"),
        &["GLB"],
    );

    let mut bad_index = punctual();
    // A uint16 index of 9 in a 4-vertex primitive: rewrite the index buffer view's bytes.
    let uri = bad_index["buffers"][0]["uri"].as_str().unwrap().to_string();
    let mut bytes = base64_decode(uri.split(',').nth(1).unwrap());
    bytes[96..98].copy_from_slice(&9u16.to_le_bytes());
    bad_index["buffers"][0]["uri"] = format!(
        "data:application/octet-stream;base64,{}",
        base64_encode(&bytes)
    )
    .into();
    expect_input_error(
        &scratch("bad_index.gltf", bad_index.to_string().as_bytes()),
        &[
            "meshes[0].primitives[0].indices[0]",
            "index 9 is out of range for 4 vertices",
        ],
    );

    let mut lines = punctual();
    lines["meshes"][0]["primitives"][0]["mode"] = 1.into();
    expect_input_error(
        &scratch("lines.gltf", lines.to_string().as_bytes()),
        &["meshes[0].primitives[0].mode", "not triangles"],
    );

    let mut negative = punctual();
    negative["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] = (-1.0).into();
    expect_input_error(
        &scratch("negative_range.gltf", negative.to_string().as_bytes()),
        &["lights[0].range"],
    );

    expect_input_error(
        &scratch(
            "missing_mtl.obj",
            b"mtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        ),
        &["nowhere.mtl"],
    );
    expect_input_error(
        &scratch("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        &["vertex 0", "not finite"],
    );

    let toml = |name: &str, body: &str| scratch(name, body.as_bytes());
    let base = "[[materials]]\nname = \"m\"\ndiffuse = [0.5, 0.5, 0.5]\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"m\"\n";
    expect_input_error(
        &toml(
            "typo.toml",
            &format!(
                "{base}[[lights]]\ntype = \"point\"\nposition = [0, 2, 0]\nintensty = [1, 1, 1]\n"
            ),
        ),
        &[
            "line 10",
            "unknown key `intensty`",
            "did you mean `intensity`",
        ],
    );
    expect_input_error(
        &toml(
            "typo2.toml",
            "[[materials]]\nname = \"m\"\ndifuse = [0.5, 0.5, 0.5]\n",
        ),
        &["did you mean `diffuse`", "line 3"],
    );
    expect_input_error(&toml("nan.toml", &format!("{base}[[lights]]\ntype = \"point\"\nposition = [0, 2, 0]\nintensity = [nan, 1, 1]\n")), &["lights[0].intensity", "not finite"]);
    expect_input_error(
        &toml(
            "inf.toml",
            &format!("{base}[camera]\nposition = [0, inf, 5]\ntarget = [0, 0, 0]\n"),
        ),
        &["camera.position", "not finite"],
    );
    expect_input_error(&toml("zero_scale.toml", "[[materials]]\nname = \"m\"\n[[objects]]\nmesh = \"box\"\nmaterial = \"m\"\nscale = 0\n"), &["objects[0].scale"]);
    expect_input_error(&toml("negative_cutoff.toml", &format!("{base}[[lights]]\ntype = \"spot\"\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nintensity = [1, 1, 1]\ncutoff = -5\n")), &["lights[0].cutoff_degrees", "-5"]);
    expect_input_error(&toml("zero_roughness.toml", "[[materials]]\nname = \"m\"\nmodel = \"cook-torrance-ggx\"\nroughness = 0\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"m\"\n"), &["roughness", "(0, 1]"]);
    expect_input_error(
        &toml(
            "too_many.toml",
            &format!("{base}[[generators]]\ncount = 100000000\n"),
        ),
        &["generators[0].count", "exceed the limit"],
    );
    expect_input_error(
        &toml(
            "unknown_material.toml",
            "[[materials]]\nname = \"red\"\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"rde\"\n",
        ),
        &["objects[0].material", "did you mean `red`"],
    );

    // A texture over the size limit, referenced by an OBJ's map_Kd.
    let big = image::RgbaImage::new(lightsum::scene::MAX_TEXTURE_SIZE + 1, 1);
    big.save(Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad-input/huge.png"))
        .unwrap();
    scratch("huge.mtl", b"newmtl m\nKd 1 1 1\nmap_Kd huge.png\n");
    expect_input_error(
        &scratch(
            "huge.obj",
            b"mtllib huge.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n",
        ),
        &["map_Kd", "4097x1"],
    );
}

#[test]
fn cli_options_on_scene_files() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("loaders-cli.png");
    let o = lightsum(&[
        "render",
        data("Box.gltf").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "32",
        "--height",
        "32",
        "--lights",
        "50",
        "--seed",
        "4",
        "--look-from",
        "2,2,3",
        "--look-at",
        "0,0,0",
        "--fov",
        "50",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("(50 lights"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for (args, needle) in [
        (vec!["--look-from", "1,2"], "X,Y,Z"),
        (vec!["--look-from", "1,nan,2"], "not finite"),
        (vec!["--fov", "0"], "--fov"),
        (vec!["--camera", "9"], "--camera 9"),
    ] {
        let mut all = vec![
            "render",
            data("Cameras.gltf").to_str().unwrap().to_string().leak(),
            "-o",
            "/tmp/x.png",
            "--width",
            "8",
            "--height",
            "8",
        ];
        all.extend(args.iter().copied());
        let o = lightsum(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(needle),
            "{all:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn example_scenes_load_and_render() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes");
    let mut n = 0;
    with_renderer(|r| {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let mut s =
                    load_file(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
                // Keep the test quick: a sample of a generated million.
                s.lights.truncate(2000);
                let frame = r
                    .render(
                        &s,
                        &RenderSettings {
                            read_gbuffer: true,
                            ..RenderSettings::new(48, 32)
                        },
                    )
                    .unwrap();
                assert!(
                    mean_rgb(&frame).max_element() > 0.01,
                    "{}: dark",
                    path.display()
                );
                n += 1;
            }
        }
    });
    assert!(n >= 3, "examples/scenes holds {n} scenes");
}

fn base64_decode(s: &str) -> Vec<u8> {
    let table = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let clean: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    let mut out = Vec::new();
    for chunk in clean.chunks(4) {
        let v: u32 = chunk
            .iter()
            .enumerate()
            .map(|(i, &c)| (table(c) as u32) << (18 - 6 * i))
            .sum();
        let bytes = [(v >> 16) as u8, (v >> 8) as u8, v as u8];
        out.extend_from_slice(&bytes[..chunk.len() - 1]);
    }
    out
}

fn base64_encode(b: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for chunk in b.chunks(3) {
        let v = chunk
            .iter()
            .enumerate()
            .map(|(i, &x)| (x as u32) << (16 - 8 * i))
            .sum::<u32>();
        for i in 0..4 {
            if i <= chunk.len() {
                s.push(T[((v >> (18 - 6 * i)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The same scene as embedded `.gltf`, as `.gltf` with an external `.bin`, and as
/// `.glb` loads to the same geometry and lights.
#[test]
fn gltf_external_buffers_and_glb() {
    let embedded = load_file(&data("punctual.gltf"), &LoadOptions::default()).unwrap();
    let mut doc = punctual();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let bin = base64_decode(uri.split(',').nth(1).unwrap());
    scratch("external.bin", &bin);
    doc["buffers"][0]["uri"] = "external.bin".into();
    let external = load_file(
        &scratch("external.gltf", doc.to_string().as_bytes()),
        &LoadOptions::default(),
    )
    .unwrap();

    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    let mut json = doc.to_string().into_bytes();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut chunk = bin.clone();
    while chunk.len() % 4 != 0 {
        chunk.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + chunk.len();
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    glb.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"BIN\0");
    glb.extend_from_slice(&chunk);
    let binary = load_file(&scratch("binary.glb", &glb), &LoadOptions::default()).unwrap();
    for other in [&external, &binary] {
        assert_eq!(other.meshes, embedded.meshes);
        assert_eq!(other.lights, embedded.lights);
        assert_eq!(other.camera, embedded.camera);
    }
    // A GLB cut short is an error naming the file, not a panic.
    let cut = scratch("cut.glb", &glb[..glb.len() - 10]);
    let e = load_file(&cut, &LoadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("cut.glb"), "{e}");
}

/// glTF renders as glTF: a sphere under one KHR_lights_punctual point light gets no
/// ambient term. Every covered pixel is f_r(l, v)·⟨n,l⟩⁺·I/d² of the glTF BRDF (the
/// CPU reference's, in f64) within float tolerance, and the side the light does not
/// see is exactly black. With `LoadOptions::ambient` it is ρ_a·I_a (the base colour
/// times the asked-for ambient), and the lit side gains the same.
#[test]
fn gltf_sphere_is_its_brdf_times_the_light_with_no_ambient() {
    let light = Vec3::new(3.0, 1.0, 1.5);
    let intensity = 20.0;
    let doc = sphere_gltf([0.8, 0.5, 0.3], 0.2, 0.45, light.to_array(), intensity);
    let path = scratch("sphere.gltf", doc.to_string().as_bytes());
    let scene = load_file(&path, &LoadOptions::default()).unwrap();
    assert_eq!(scene.ambient, Vec3::ZERO, "glTF has no ambient light");
    assert_eq!(scene.lights.len(), 1);
    let ambient = Vec3::new(0.25, 0.5, 1.0);
    let with_ambient = load_file(
        &path,
        &LoadOptions {
            ambient: Some(ambient),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(with_ambient.ambient, ambient);
    with_renderer(|r| {
        let settings = RenderSettings {
            read_gbuffer: true,
            ..RenderSettings::new(96, 96)
        };
        for (scene, i_a) in [(&scene, DVec3::ZERO), (&with_ambient, ambient.as_dvec3())] {
            let frame = r.render(scene, &settings).unwrap();
            let gb = frame.gbuffer.as_ref().unwrap();
            let m = &scene.materials[0];
            let ambient_term = m.ambient.as_dvec3() * i_a;
            let (mut lit, mut dark) = (0, 0);
            for i in 0..frame.hdr.len() {
                if gb.position[i][3] == 0.0 {
                    continue;
                }
                let p = Vec3::from_slice(&gb.position[i][..3]).as_dvec3();
                let n = Vec3::from_slice(&gb.normal[i][..3]).as_dvec3().normalize();
                let to_light = light.as_dvec3() - p;
                let d = to_light.length();
                let l = to_light / d;
                let v = (scene.camera.position.as_dvec3() - p).normalize();
                let cos = n.dot(l);
                let direct = if cos > 0.0 {
                    let f = brdf::eval(m, &shading_frame(n, gb.tangent[i]), l, v).f;
                    f * cos * intensity as f64 / (d * d)
                } else {
                    DVec3::ZERO
                };
                let expected = ambient_term + direct;
                for c in 0..3 {
                    let got = frame.hdr[i][c] as f64;
                    let tol = 2e-5 * expected[c].max(1e-3) + 1e-6;
                    assert!(
                        (got - expected[c]).abs() <= tol,
                        "pixel {i} channel {c} (⟨n,l⟩ = {cos:.4}, I_a = {i_a}): {got} vs {}",
                        expected[c]
                    );
                }
                if cos > 0.05 {
                    lit += 1;
                } else if cos < -0.05 {
                    dark += 1;
                    if i_a == DVec3::ZERO {
                        assert_eq!(
                            &frame.hdr[i][..3],
                            &[0.0; 3],
                            "no ambient: the side the light does not see is black"
                        );
                    }
                }
            }
            assert!(lit > 1000 && dark > 500, "lit {lit}, dark {dark}");
        }
    });
}
