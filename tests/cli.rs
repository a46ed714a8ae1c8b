//! The `lightsum` binary: outputs, exit codes and messages.

use crate::common;

use common::lightsum;
use std::path::Path;
use std::process::{Command, Output};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

#[test]
fn render_default_scene_to_png() {
    let out = tmp("default.png");
    let o = lightsum(&[
        "render",
        "-o",
        out.to_str().unwrap(),
        "--width",
        "160",
        "--height",
        "90",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("validation:"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("shade"),
        "per-pass timings are printed: {}",
        stderr(&o)
    );
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (160, 90));
    // Upright: the dark background is at the top, the lit ground at the bottom.
    let row_mean = |y: u32| {
        (0..160)
            .map(|x| img.get_pixel(x, y).0.iter().map(|&c| c as u32).sum::<u32>())
            .sum::<u32>()
            / 160
    };
    // The background (0.015, 0.02, 0.03) encodes to sRGB (31, 39, 48): 118 summed.
    assert!(
        (100..140).contains(&row_mean(2)),
        "top row should be background, mean {}",
        row_mean(2)
    );
    assert!(
        row_mean(85) > 2 * row_mean(2),
        "bottom row should be lit ground, mean {}",
        row_mean(85)
    );
    // Colourful: plastics and coloured lights give saturated pixels.
    let saturated = img.pixels().filter(|p| {
        let (mx, mn) = (p.0.iter().max().unwrap(), p.0.iter().min().unwrap());
        mx - mn > 100
    });
    assert!(saturated.count() > 200);
}

#[test]
fn render_exr_is_linear_hdr() {
    let out = tmp("sphere.exr");
    let o = lightsum(&[
        "render",
        "sphere",
        "-o",
        out.to_str().unwrap(),
        "--width",
        "64",
        "--height",
        "64",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&out).unwrap().to_rgba32f();
    assert_eq!(img.dimensions(), (64, 64));
    let max = img.pixels().map(|p| p.0[0]).fold(0.0f32, f32::max);
    // The sphere's highlight exceeds 1: HDR is not clamped.
    assert!(max > 1.0, "max {max}");
    assert_eq!(
        img.get_pixel(0, 0).0,
        [0.0, 0.0, 0.0, 1.0],
        "background of the sphere scene is black"
    );
}

#[test]
fn tonemap_and_exposure_options() {
    let a = tmp("clamp.png");
    let b = tmp("reinhard.png");
    for (path, extra) in [
        (&a, ["--tonemap", "clamp"]),
        (&b, ["--tonemap", "reinhard"]),
    ] {
        let o = lightsum(&[
            "render",
            "sphere",
            "-o",
            path.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "32",
            "--exposure",
            "2",
            extra[0],
            extra[1],
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (a, b) = (
        image::open(&a).unwrap().to_rgb8(),
        image::open(&b).unwrap().to_rgb8(),
    );
    let saturated = |img: &image::RgbImage| img.pixels().filter(|p| p.0[0] == 255).count();
    assert!(
        saturated(&a) > 10,
        "exposure 2 with clamp saturates the highlight"
    );
    assert_eq!(saturated(&b), 0, "Reinhard never reaches 1");
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let cases: &[(&[&str], &str)] = &[
        (&["render", "no-such-scene"], "no-such-scene"),
        (&["render", "-o", "out.jpg"], ".jpg"),
        (&["render", "-o", "out"], "(none)"),
        (&["render", "--width", "0"], "width"),
        (&["render", "--height", "100000"], "height"),
        (&["render", "--width", "-3"], "-3"),
        (&["render", "--exposure", "nan"], "exposure"),
        (&["render", "--exposure", "-1"], "exposure"),
        (&["render", "--tonemap", "filmic"], "filmic"),
        (&["render", "--exposure", "inf"], "exposure"),
        (&["render", "--epsilon", "0"], "epsilon"),
        (&["render", "--epsilon", "nan"], "epsilon"),
        (&["render", "--fov", "180"], "--fov"),
        (&["render", "--fov", "nan"], "--fov"),
        (&["render", "--fov", "-30"], "--fov"),
        (&["render", "--epsilon", "-1"], "epsilon"),
        (&["render", "--look-from", "nan,0,0"], "nan"),
        (&["render", "--look-at", "1,2"], "1,2"),
        (&["render", "--lights", "20000000"], "--lights"),
        (&["render", "--lights", "-5"], "-5"),
        (&["render", "--seed", "x"], "x"),
        (&["render", "--frames", "0"], "--frames"),
        (&["render", "--culling", "fast"], "fast"),
        (&["render", "--view", "hologram"], "hologram"),
        (&["render", "sphere", "--camera", "5"], "--camera"),
        (
            &["render", "tests/data/cube_usemtl.obj", "--camera", "0"],
            "camera",
        ),
        (&["bench", "--lights", "0"], "--lights"),
        (&["bench", "--lights", "1,,2"], "--lights"),
        (&["bench", "--resolution", "0x10"], "0x10"),
        (&["bench", "--resolution", "10x10x10"], "10x10x10"),
        (&["bench", "--resolution", "99999x10"], "99999"),
        (&["bench", "--frames", "0"], "--frames"),
        (&["bench", "--epsilon", "-1"], "epsilon"),
        (&["bench", "--distribution", "weird"], "weird"),
        (&["gallery", "--panel", "1"], "--panel"),
        (&["frobnicate"], "frobnicate"),
    ];
    for (args, needle) in cases {
        let o = lightsum(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(needle),
            "{args:?}: message should name `{needle}`: {}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn unknown_device_is_a_runtime_error_naming_the_filter() {
    let o = lightsum(&["info", "--device", "no-such-gpu-xyz"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no-such-gpu-xyz"), "{}", stderr(&o));
    assert!(stderr(&o).contains("mesa-vulkan-drivers"), "{}", stderr(&o));
}

#[test]
fn info_prints_device_and_limits() {
    let o = lightsum(&["info"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    for key in [
        "device:",
        "driver:",
        "vulkan:",
        "max image 2D:",
        "max storage range:",
        "timestamps:",
    ] {
        assert!(s.contains(key), "missing {key} in\n{s}");
    }
}

#[test]
fn failed_render_leaves_no_file() {
    let out = tmp("never.png");
    let o = lightsum(&["render", "-o", out.to_str().unwrap(), "--width", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
    // A directory that does not exist: a runtime (I/O) failure after rendering.
    let o = lightsum(&[
        "render",
        "sphere",
        "-o",
        "/nonexistent-dir/x.png",
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("/nonexistent-dir/x.png"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn no_vulkan_driver_names_the_packages() {
    let o = Command::new(env!("CARGO_BIN_EXE_lightsum"))
        .args(["info"])
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env_remove("LIGHTSUM_DEVICE")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("mesa-vulkan-drivers"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

/// Injected device loss and memory exhaustion end a render with exit code 1 and a
/// message, and leave no file (not even the temporary one).
#[test]
fn device_faults_exit_1_and_leave_no_file() {
    for (fault, needle) in [
        ("device-lost", "device was lost"),
        ("out-of-memory:3", "out of memory"),
        ("timeout:1", "did not finish"),
    ] {
        let out = tmp(&format!("fault-{}.png", fault.replace(':', "-")));
        let o = Command::new(env!("CARGO_BIN_EXE_lightsum"))
            .args(["render", "sphere", "--width", "16", "--height", "16", "-o"])
            .arg(&out)
            .env("LIGHTSUM_VALIDATION", "sync")
            .env("LIGHTSUM_FAULT", fault)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{fault}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{fault}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{fault}: {}", stderr(&o));
        assert!(
            !stderr(&o).contains("validation:"),
            "{fault}: {}",
            stderr(&o)
        );
        assert!(!out.exists(), "{fault}: {} was written", out.display());
        let dir = out.parent().unwrap();
        let stem = out.file_stem().unwrap().to_string_lossy().into_owned();
        let leftovers: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(&stem))
            .collect();
        assert!(leftovers.is_empty(), "{fault}: {leftovers:?}");
    }
    let o = Command::new(env!("CARGO_BIN_EXE_lightsum"))
        .args(["info"])
        .env("LIGHTSUM_FAULT", "gremlins")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("LIGHTSUM_FAULT"), "{}", stderr(&o));
}

/// Files in `out`'s folder whose name holds `out`'s stem: the output and any
/// temporary file of it.
fn files_like(out: &Path) -> Vec<std::path::PathBuf> {
    let stem = out.file_stem().unwrap().to_string_lossy().into_owned();
    std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(&stem))
        .map(|e| e.path())
        .collect()
}

/// Starts `lightsum render` of `frames` naive frames of the sphere scene with
/// `lights` lights at 320×320 into `out`, waits until it says it is rendering, and
/// sends it SIGINT `signals` times; its exit status, its stderr and the seconds from
/// the last signal to its exit.
fn interrupt_render(
    lights: u32,
    frames: u32,
    out: &Path,
    signals: usize,
) -> (Option<i32>, String, f64) {
    use std::io::{BufRead, BufReader, Read};
    let mut child = Command::new(env!("CARGO_BIN_EXE_lightsum"))
        .args(["render", "sphere", "--width", "320", "--height", "320"])
        .args(["--culling", "naive", "--lights", &lights.to_string()])
        .args(["--frames", &frames.to_string(), "-o"])
        .arg(out)
        .env("LIGHTSUM_VALIDATION", "sync")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run lightsum");
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        if stderr.read_line(&mut line).unwrap() == 0 {
            panic!("lightsum ended before rendering: {seen}");
        }
        seen.push_str(&line);
        if line.contains("rendering `") {
            break;
        }
    }
    // Into the frames (the first ones take longest: shader compilation).
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let mut last = std::time::Instant::now();
    for _ in 0..signals {
        assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
        last = std::time::Instant::now();
        std::thread::sleep(std::time::Duration::from_millis(300));
    }
    let status = child.wait().unwrap();
    let seconds = last.elapsed().as_secs_f64();
    stderr.read_to_string(&mut seen).unwrap();
    (status.code(), seen, seconds)
}

/// Ctrl-C stops a render between frames: exit code 130, a message, no output file
/// (not even the temporary one), and validation silent (the device was idle when
/// the renderer was destroyed). 1,000 naive frames of 100 lights at 320×320: far
/// more than fit in the 1.5 s before the signal (1,000 frames of one light at 64×64
/// did fit, once, on an idle machine).
#[test]
fn ctrl_c_stops_a_render_with_130_and_no_file() {
    let out = tmp("interrupted.png");
    let (code, stderr, _) = interrupt_render(100, 1000, &out, 1);
    assert_eq!(code, Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(!stderr.contains("validation:"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(files_like(&out), Vec::<std::path::PathBuf>::new());
}

/// A second Ctrl-C quits at once, without waiting for the frame in flight (here a
/// naive frame of 200,000 lights at 320×320, about a minute on lavapipe; the bound
/// leaves room for a busy machine).
#[test]
fn a_second_ctrl_c_quits_at_once() {
    let out = tmp("interrupted-twice.png");
    let (code, stderr, seconds) = interrupt_render(200_000, 3, &out, 2);
    assert_eq!(code, Some(130), "{stderr}");
    assert!(
        seconds < 15.0,
        "{seconds:.1} s after the second Ctrl-C: {stderr}"
    );
    assert_eq!(files_like(&out), Vec::<std::path::PathBuf>::new());
}

/// On a terminal (`script` gives it one), `render` shows its progress on stderr;
/// with --quiet it says nothing there; without a terminal it shows no progress.
#[test]
fn progress_on_a_terminal_and_quiet_otherwise() {
    let out = tmp("progress.png");
    let render = format!(
        "{} render sphere --width 32 --height 32 --frames 3 -o {}",
        env!("CARGO_BIN_EXE_lightsum"),
        out.display()
    );
    let on_tty = |extra: &str| {
        let o = Command::new("script")
            .args(["-qefc", &format!("{render} {extra}"), "/dev/null"])
            .output()
            .expect("script (util-linux) runs a command on a terminal");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let shown = on_tty("");
    assert!(shown.contains("frame 1/3"), "{shown}");
    assert!(shown.contains("rendering `sphere`"), "{shown}");
    let quiet = on_tty("--quiet");
    assert!(!quiet.contains("frame"), "{quiet}");
    assert!(!quiet.contains("lightsum:"), "{quiet}");
    assert!(
        quiet.contains("progress.png"),
        "the output is still named: {quiet}"
    );
    let o = lightsum(&[
        "render",
        "sphere",
        "--width",
        "32",
        "--height",
        "32",
        "--frames",
        "3",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("frame 1/3"), "{}", stderr(&o));
    assert!(stderr(&o).contains("rendering `sphere`"), "{}", stderr(&o));
}

/// `args` rendered at 160×90 into `out` (an EXR) with the test hook `hook` set,
/// without a validation message; the image read back.
fn render_160x90(args: &[&str], out: &Path, hook: (&str, &str)) -> image::Rgba32FImage {
    let out_arg = out.to_str().unwrap();
    let size = ["-o", out_arg, "--width", "160", "--height", "90"];
    let all: Vec<&str> = args.iter().copied().chain(size).collect();
    let o = common::lightsum_with(&all, &[hook]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("validation"), "{}", stderr(&o));
    image::open(out).unwrap().to_rgba32f()
}

/// The shade pass's shared loops have a variant with their batches unrolled, which
/// frames with long loops take on CPU devices; the test hook forces either. Both sum
/// the same terms in the same order: naive and tiled frames of the default scene
/// (128 point lights, a spot, a directional light) are the same image both ways (to
/// the rounding of tiled lists' order).
#[test]
fn unrolled_and_rolled_shade_loops_render_the_same_image() {
    for culling in ["naive", "tiled"] {
        let render = |loops: &str| {
            let out = tmp(&format!("loops-{culling}-{loops}.exr"));
            let args = ["render", "default", "--culling", culling];
            render_160x90(&args, &out, ("LIGHTSUM_TEST_SHADE_LOOPS", loops))
        };
        let (rolled, unrolled) = (render("rolled"), render("unrolled"));
        // Naive bit for bit; tiled lists are filled with atomics, so their order, and
        // the sum's rounding, changes from frame to frame.
        let tolerance = if culling == "naive" { 0.0 } else { 1e-5 };
        assert_lit_and_alike(culling, &rolled, &unrolled, tolerance);
    }
}

/// `a` has a third of its pixels lit, and `b` is the same image to `tolerance` of
/// each channel.
fn assert_lit_and_alike(
    name: &str,
    a: &image::Rgba32FImage,
    b: &image::Rgba32FImage,
    tolerance: f32,
) {
    let lit = a
        .pixels()
        .filter(|p| p.0[0] + p.0[1] + p.0[2] > 0.1)
        .count();
    assert!(lit > 160 * 90 / 3, "{name}: {lit} lit pixels");
    for (i, (a, b)) in a.pixels().zip(b.pixels()).enumerate() {
        for c in 0..4 {
            let d = (a.0[c] - b.0[c]).abs();
            assert!(
                d <= tolerance * a.0[c].abs(),
                "{name}: pixel {i}: {a:?} against {b:?}"
            );
        }
    }
}

/// Tiled refinement may also drop the lights that face away from every surface point
/// of a block (`may_face` in `cull.glsl`), whose terms are zero, after a pass that
/// bounds the blocks' normals; the test hook forces it on or off. The default scene
/// is the same image both ways (to the rounding of tiled lists' order). That the
/// lists then leave such lights out, and only such lights, `tests/culling.rs` checks
/// light by light (`every_light_that_reaches_a_pixel_is_in_its_list`).
#[test]
fn refinement_by_facing_renders_the_same_image() {
    let render = |facing: &str| {
        let out = tmp(&format!("facing-{facing}.exr"));
        let args = ["render", "default", "--culling", "tiled"];
        render_160x90(&args, &out, ("LIGHTSUM_TEST_FACING", facing))
    };
    let (off, on) = (render("off"), render("on"));
    assert_lit_and_alike("facing", &off, &on, 1e-5);
}

/// The 8-bit image comes from the last HDR pass where it tonemaps as it stores, or
/// from the tonemap pass (which the test hook forces); both read the same sRGB
/// encode table: the same PNG, byte for byte, naive (the shade pass's fold) and
/// lightcuts (the far field's), with Reinhard at exposure 1.5.
#[test]
fn the_tonemap_pass_and_the_folded_tonemap_write_the_same_bytes() {
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenes/far_field.toml"
    );
    for (name, culling) in [("default", "naive"), (scene, "lightcuts")] {
        let render = |pass: bool| {
            let out = tmp(&format!("tonemap-{culling}-{pass}.png"));
            let args = [
                "render",
                name,
                "--culling",
                culling,
                "--tonemap",
                "reinhard",
                "--exposure",
                "1.5",
                "--width",
                "160",
                "--height",
                "90",
                "-o",
                out.to_str().unwrap(),
            ];
            let hook = [("LIGHTSUM_TEST_SLOW_PASS", "tonemap:1")];
            let o = common::lightsum_with(&args, if pass { &hook[..] } else { &[] });
            assert!(o.status.success(), "{}", stderr(&o));
            image::open(&out).unwrap().to_rgba8()
        };
        let (folded, pass) = (render(false), render(true));
        let lit = folded
            .pixels()
            .filter(|p| p.0[0] > 40 || p.0[1] > 40)
            .count();
        assert!(lit > 160 * 90 / 3, "{culling}: {lit} lit pixels");
        assert!(folded == pass, "{culling}: the tonemap pass's bytes differ");
    }
}

/// The far field's block pass runs one subgroup per block on CPU devices (each
/// invocation a column of the block) and an 8×8 workgroup per block elsewhere; the
/// test hook forces the workgroup form. Both cut the same block against the same box
/// and centre and sum the same terms at each pixel: the far-field scene's lightcuts
/// frame and its error bound are the same images both ways, bit for bit.
#[test]
fn subgroup_and_workgroup_block_passes_render_the_same_image() {
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenes/far_field.toml"
    );
    let render = |workgroup: &str, view: &str| {
        let out = tmp(&format!("blocks-{workgroup}-{view}.exr"));
        let args = ["render", scene, "--culling", "lightcuts", "--view", view];
        render_160x90(&args, &out, ("LIGHTSUM_TEST_WORKGROUP_BLOCKS", workgroup))
    };
    for view in ["final", "error-bound"] {
        let (subgroup, workgroup) = (render("0", view), render("1", view));
        let lit = subgroup
            .pixels()
            .filter(|p| p.0[0] + p.0[1] + p.0[2] > 0.0)
            .count();
        assert!(lit > 160 * 90 / 2, "{view}: {lit} non-zero pixels");
        for (i, (a, b)) in subgroup.pixels().zip(workgroup.pixels()).enumerate() {
            assert_eq!(a, b, "{view}: pixel {i}");
        }
    }
}
