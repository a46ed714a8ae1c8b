//! Scene files are untrusted input (issue 16, docs/security.md): every file a scene
//! names, and every file those name, resolves inside the scene file's folder (or a
//! folder of `--allow-path`) or the load exits 2 naming the file, the field and the
//! reference; and the file outside is never opened. Limits are checked before the
//! bytes are read or decoded; glTF must be version 2.x needing at most 2.0.
//!
//! "Never opened" is watched with inotify (`common::opens`): the kernel reports any
//! open of the watched files by any process, so a loader that opened one and then
//! refused it would fail these tests too. Each watch also proves it works, by
//! seeing its own opens after the run.

use crate::common;

use common::opens::OpenWatch;
use common::{lightsum, sphere_gltf};
use lightsum::scene::loaders::{load_file, LoadOptions, ReadLimits, MAX_FILE_BYTES};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A scene folder and, beside it, a folder outside it holding files a scene could
/// use if it were let out: a buffer, an MTL, a PNG and a glTF scene.
struct Folders {
    scene: PathBuf,
    outside: PathBuf,
}

impl Folders {
    fn new(test: &str) -> Self {
        let root = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("untrusted")
            .join(test);
        let _ = std::fs::remove_dir_all(&root);
        let (scene, outside) = (root.join("scene"), root.join("outside"));
        std::fs::create_dir_all(&scene).unwrap();
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::write(outside.join("secret.bin"), punctual_buffer()).unwrap();
        std::fs::write(outside.join("outside.mtl"), b"newmtl m\nKd 1 0 0\n").unwrap();
        image::RgbaImage::from_pixel(4, 4, image::Rgba([255, 0, 0, 255]))
            .save(outside.join("tex.png"))
            .unwrap();
        std::fs::copy(data("punctual.gltf"), outside.join("scene.gltf")).unwrap();
        Self { scene, outside }
    }

    /// Writes `content` to `name` in the scene folder.
    fn write(&self, name: &str, content: impl AsRef<[u8]>) -> PathBuf {
        let p = self.scene.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, content).unwrap();
        p
    }

    fn out(&self, name: &str) -> PathBuf {
        self.outside.join(name)
    }

    /// Watches the outside folder and each of its files.
    fn watch(&self) -> OpenWatch {
        let files: Vec<PathBuf> = ["secret.bin", "outside.mtl", "tex.png", "scene.gltf"]
            .iter()
            .map(|f| self.out(f))
            .collect();
        let mut paths: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
        paths.push(&self.outside);
        OpenWatch::new(&paths)
    }
}

fn punctual() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data("punctual.gltf")).unwrap()).unwrap()
}

/// The bytes of punctual.gltf's embedded buffer.
fn punctual_buffer() -> Vec<u8> {
    let doc = punctual();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap();
    base64::decode(uri.split(',').nth(1).unwrap()).unwrap()
}

/// punctual.gltf with its buffer at `uri`.
fn with_buffer(uri: &str) -> String {
    let mut doc = punctual();
    doc["buffers"][0]["uri"] = uri.into();
    doc.to_string()
}

/// BoxTextured.gltf (its base colour is textured) with its image at `uri`.
fn with_image(uri: &str) -> String {
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("BoxTextured.gltf")).unwrap()).unwrap();
    doc["images"][0]["uri"] = uri.into();
    doc.to_string()
}

/// A textured triangle whose material library is `mtllib`.
fn obj(mtllib: &str) -> String {
    format!("mtllib {mtllib}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n")
}

/// `lightsum render FILE` (plus `extra`) exits 2, its one-line message names the
/// file and every needle, and no output file is left.
fn expect_refused(file: &Path, extra: &[&str], needles: &[&str]) -> String {
    let out = file.with_extension("out.png");
    let _ = std::fs::remove_file(&out);
    let mut args = vec![
        "render",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "16",
        "--height",
        "16",
    ];
    args.extend_from_slice(extra);
    let o = lightsum(&args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(&*file.display().to_string()),
        "the message names the file {}: {err}",
        file.display()
    );
    for n in needles {
        assert!(
            err.contains(n),
            "{args:?}: message should contain `{n}`: {err}"
        );
    }
    assert_eq!(
        err.lines().filter(|l| l.contains("error")).count(),
        1,
        "one message: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no output file after an input error");
    err
}

const OUTSIDE: &str = "outside the scene's folder";
const ABSOLUTE: &str = "is an absolute path";

#[test]
fn gltf_references_outside_the_folder_exit_2_and_are_never_opened() {
    let f = Folders::new("gltf");
    let secret = f.out("secret.bin");
    let abs = secret.to_str().unwrap().to_string();
    std::os::unix::fs::symlink(&secret, f.scene.join("link.bin")).unwrap();
    std::os::unix::fs::symlink(&f.outside, f.scene.join("assets")).unwrap();
    std::os::unix::fs::symlink(f.out("tex.png"), f.scene.join("link.png")).unwrap();
    let mut watch = f.watch();
    let buffer_cases: Vec<(String, &str)> = vec![
        ("../outside/secret.bin".into(), OUTSIDE),
        ("./../outside/secret.bin".into(), OUTSIDE),
        ("../scene/../outside/secret.bin".into(), OUTSIDE),
        // `nowhere` does not exist: the text is resolved where the file system cannot be.
        ("nowhere/../../outside/secret.bin".into(), OUTSIDE),
        (abs.clone(), ABSOLUTE),
        (format!("file://{abs}"), "file: URIs are refused"),
        (format!("file:{abs}"), "file: URIs are refused"),
        (format!("FILE://{abs}"), "file: URIs are refused"),
        (
            "%2e%2e/outside/secret.bin".into(),
            "(decoded `../outside/secret.bin`) resolves to",
        ),
        (
            "%2E%2E%2Foutside%2Fsecret.bin".into(),
            "(decoded `../outside/secret.bin`) resolves to",
        ),
        (
            "..%2foutside%2fsecret.bin".into(),
            "(decoded `../outside/secret.bin`) resolves to",
        ),
        (abs.replacen('/', "%2F", 1), ABSOLUTE),
        // A symbolic link inside the folder to a file outside, and to the folder.
        ("link.bin".into(), OUTSIDE),
        ("assets/secret.bin".into(), OUTSIDE),
        (
            "http://example.com/secret.bin".into(),
            "the URI scheme `http:` is not supported",
        ),
    ];
    for (i, (uri, why)) in buffer_cases.iter().enumerate() {
        let file = f.write(&format!("buffer{i}.gltf"), with_buffer(uri));
        expect_refused(&file, &[], &["buffers[0].uri", &format!("`{uri}`"), why]);
        watch.assert_never_opened(uri);
    }
    for (i, (uri, why)) in [("../outside/tex.png", OUTSIDE), ("link.png", OUTSIDE)]
        .iter()
        .enumerate()
    {
        let file = f.write(&format!("image{i}.gltf"), with_image(uri));
        expect_refused(&file, &[], &["images[0].uri", &format!("`{uri}`"), why]);
        watch.assert_never_opened(uri);
    }
    // The issue's own example; /etc/passwd is not watched (other programs read it).
    let uri = "../../../../../../../../../../etc/passwd";
    let file = f.write("passwd.gltf", with_buffer(uri));
    expect_refused(
        &file,
        &[],
        &[&format!("`{uri}`"), "resolves to /etc/passwd"],
    );
}

#[test]
fn obj_and_mtl_references_outside_the_folder_exit_2_and_are_never_opened() {
    let f = Folders::new("obj");
    let mtl = f.out("outside.mtl");
    let tex = f.out("tex.png");
    std::os::unix::fs::symlink(&mtl, f.scene.join("link.mtl")).unwrap();
    let mut watch = f.watch();
    let abs_mtl = mtl.to_str().unwrap();
    for (i, (mtllib, why)) in [
        ("../outside/outside.mtl", OUTSIDE),
        (abs_mtl, ABSOLUTE),
        ("link.mtl", OUTSIDE),
    ]
    .iter()
    .enumerate()
    {
        let file = f.write(&format!("lib{i}.obj"), obj(mtllib));
        expect_refused(&file, &[], &["line 1: mtllib", &format!("`{mtllib}`"), why]);
        watch.assert_never_opened(mtllib);
    }
    for (i, (map, why)) in [
        ("../outside/tex.png", OUTSIDE),
        (tex.to_str().unwrap(), ABSOLUTE),
    ]
    .iter()
    .enumerate()
    {
        f.write(
            &format!("tex{i}.mtl"),
            format!("newmtl m\nKd 1 1 1\nmap_Kd {map}\n"),
        );
        let file = f.write(&format!("tex{i}.obj"), obj(&format!("tex{i}.mtl")));
        expect_refused(
            &file,
            &[],
            &[
                &format!("line 1: mtllib tex{i}.mtl: line 3: map_Kd"),
                &format!("`{map}`"),
                why,
            ],
        );
        watch.assert_never_opened(map);
    }
}

#[test]
fn toml_meshes_outside_the_folder_exit_2_and_are_never_opened() {
    let f = Folders::new("toml");
    let mut watch = f.watch();
    let abs = f.out("scene.gltf").to_str().unwrap().to_string();
    for (i, (mesh, why)) in [
        ("../outside/scene.gltf".to_string(), OUTSIDE),
        (abs, ABSOLUTE),
    ]
    .iter()
    .enumerate()
    {
        let file = f.write(
            &format!("mesh{i}.toml"),
            format!("# a mesh from elsewhere\n[[objects]]\nmesh = \"{mesh}\"\n"),
        );
        expect_refused(
            &file,
            &[],
            &[
                "line 3, column 8 (objects[0].mesh)",
                &format!("`{mesh}`"),
                why,
            ],
        );
        watch.assert_never_opened(mesh);
    }
}

/// TOML → glTF → buffer and TOML → OBJ → MTL: the nested file's references resolve
/// from the nested file, and are checked against the folder of the scene the user
/// gave (a file below it may reach up to it, not past it).
#[test]
fn nested_references_are_checked_against_the_scene_folder() {
    let f = Folders::new("nested");
    let mut watch = f.watch();
    f.write("models/box.gltf", with_buffer("../../outside/secret.bin"));
    let file = f.write("scene.toml", "[[objects]]\nmesh = \"models/box.gltf\"\n");
    expect_refused(
        &file,
        &[],
        &[
            "line 2, column 8 (objects[0].mesh)",
            "models/box.gltf: buffers[0].uri",
            "`../../outside/secret.bin`",
            OUTSIDE,
        ],
    );
    watch.assert_never_opened("TOML → glTF → buffer");

    f.write("models/tri.obj", obj("../../outside/outside.mtl"));
    let file = f.write("obj.toml", "[[objects]]\nmesh = \"models/tri.obj\"\n");
    expect_refused(
        &file,
        &[],
        &[
            "models/tri.obj: line 1: mtllib",
            "`../../outside/outside.mtl`",
            OUTSIDE,
        ],
    );
    watch.assert_never_opened("TOML → OBJ → MTL");

    // Up from a subfolder to the scene's folder is inside.
    f.write("data/buffer.bin", punctual_buffer());
    f.write("models/ok.gltf", with_buffer("../data/buffer.bin"));
    let file = f.write("ok.toml", "[[objects]]\nmesh = \"models/ok.gltf\"\n");
    let scene = load_file(&file, &LoadOptions::default()).unwrap();
    assert_eq!(scene.lights.len(), 2, "the glTF's lights came along");
    watch.assert_never_opened("inside");
}

/// `--allow-path DIR` (and `LoadOptions::allow_paths`) lets a scene name files in
/// DIR on purpose: the same scene then renders, and the watch sees the open.
#[test]
fn allow_path_lets_one_folder_through() {
    let f = Folders::new("allow");
    let mut watch = f.watch();
    let file = f.write("scene.gltf", with_buffer("../outside/secret.bin"));
    let out = f.scene.join("allowed.png");
    let o = lightsum(&[
        "render",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "16",
        "--height",
        "16",
        "--allow-path",
        f.outside.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.exists());
    let seen = watch.events();
    assert!(
        seen.contains(&f.out("secret.bin")),
        "the allowed file was read, and the watch saw it: {seen:?}"
    );

    let options = LoadOptions {
        allow_paths: vec![f.outside.clone()],
        ..LoadOptions::default()
    };
    let allowed = load_file(&file, &options).unwrap();
    let embedded = load_file(&data("punctual.gltf"), &LoadOptions::default()).unwrap();
    assert_eq!(allowed.meshes, embedded.meshes);
    // The API's default is the CLI's: without the option, refused.
    let e = load_file(&file, &LoadOptions::default()).unwrap_err();
    assert!(e.is_input_error() && e.to_string().contains(OUTSIDE), "{e}");
    // Allowing one folder does not allow another, nor absolute paths.
    let other = f.write("other.gltf", with_buffer("../elsewhere/x.bin"));
    let e = load_file(&other, &options).unwrap_err();
    assert!(e.to_string().contains(OUTSIDE), "{e}");
    let abs = f.write(
        "abs.gltf",
        with_buffer(f.out("secret.bin").to_str().unwrap()),
    );
    let e = load_file(&abs, &options).unwrap_err();
    assert!(e.to_string().contains(ABSOLUTE), "{e}");
    watch.events();

    let o = lightsum(&[
        "render",
        file.to_str().unwrap(),
        "--allow-path",
        "/no/such/folder",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--allow-path /no/such/folder: cannot resolve"),
        "{err}"
    );
    watch.assert_never_opened("a bad --allow-path");
}

/// A named pipe inside the folder is not a file: refused before it is opened (an
/// open would block until a writer came).
#[test]
fn a_named_pipe_inside_the_folder_is_refused_without_opening_it() {
    let f = Folders::new("fifo");
    let pipe = f.scene.join("pipe.bin");
    let c = std::ffi::CString::new(pipe.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-ended path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let file = f.write("pipe.gltf", with_buffer("pipe.bin"));
    let (tx, rx) = std::sync::mpsc::channel();
    let path = file.clone();
    std::thread::spawn(move || {
        let _ = tx.send(load_file(&path, &LoadOptions::default()));
    });
    let e = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("the load blocked on the pipe")
        .unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
}

/// A sparse file one byte over a limit costs no disk, and its size is all the
/// loader may look at: the watch shows it was never opened.
fn sparse(path: &Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

#[test]
fn files_over_the_size_limits_are_refused_unread() {
    let f = Folders::new("sizes");
    let big = f.scene.join("big.bin");
    sparse(&big, MAX_FILE_BYTES + 1);
    let big_png = f.scene.join("big.png");
    sparse(&big_png, lightsum::scene::loaders::MAX_IMAGE_BYTES + 1);
    let big_gltf = f.scene.join("big.gltf");
    sparse(&big_gltf, MAX_FILE_BYTES + 1);
    let mut watch = OpenWatch::new(&[&big, &big_png, &big_gltf]);
    let file = f.write("buffer.gltf", with_buffer("big.bin"));
    expect_refused(
        &file,
        &[],
        &[
            "buffers[0].uri",
            "big.bin: 2147483649 bytes exceed the limit of 2147483648",
        ],
    );
    let file = f.write("image.gltf", with_image("big.png"));
    expect_refused(
        &file,
        &[],
        &[
            "images[0].uri",
            "268435457 bytes exceed the limit of 268435456",
        ],
    );
    f.write("big.mtl", "newmtl m\nmap_Kd big.png\n");
    let file = f.write("big.obj", obj("big.mtl"));
    expect_refused(
        &file,
        &[],
        &[
            "line 1: mtllib big.mtl: line 2: map_Kd",
            "268435457 bytes exceed",
        ],
    );
    expect_refused(&big_gltf, &[], &["file: 2147483649 bytes exceed the limit"]);
    let events = watch.events();
    assert!(
        events.is_empty(),
        "over-limit files were opened: {events:?}"
    );
}

/// A 66-byte PNG whose header claims 60,000 × 60,000 pixels (14 GB of RGBA) is
/// refused from its header, as a glTF image and as an OBJ's map_Kd.
#[test]
fn a_png_header_claiming_60000_squared_is_refused_before_decoding() {
    let f = Folders::new("png");
    let png = png_header(60_000, 60_000);
    assert_eq!(png.len(), 66);
    assert_eq!(
        image::ImageReader::new(std::io::Cursor::new(&png))
            .with_guessed_format()
            .unwrap()
            .into_dimensions()
            .unwrap(),
        (60_000, 60_000),
        "the header is well-formed"
    );
    f.write("huge.png", &png);
    let file = f.write("huge.gltf", with_image("huge.png"));
    expect_refused(
        &file,
        &[],
        &["images[0]", "60000x60000 (its header) is outside 1..=4096"],
    );
    f.write("huge.mtl", "newmtl m\nmap_Kd huge.png\n");
    let file = f.write("huge.obj", obj("huge.mtl"));
    expect_refused(
        &file,
        &[],
        &["map_Kd", "`huge.png`: 60000x60000 (its header) is outside"],
    );
    // The same claim in a data: URI and in a GLB-style buffer view.
    let data_uri = format!("data:image/png;base64,{}", base64::encode(&png));
    let file = f.write("huge_data.gltf", with_image(&data_uri));
    expect_refused(&file, &[], &["images[0]", "60000x60000"]);
}

/// A PNG that is all header: signature, IHDR of `w`×`h` RGBA8, the start of an IDAT, IEND.
fn png_header(w: u32, h: u32) -> Vec<u8> {
    fn crc32(data: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in data {
            crc ^= b as u32;
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    // The first pixel row's start (zlib of one zero byte): readers stop at IDAT.
    let idat = b"IDAT\x78\x9c\x63\x00\x00\x00\x01\x00\x01";
    png.extend_from_slice(&9u32.to_be_bytes());
    png.extend_from_slice(idat);
    png.extend_from_slice(&crc32(idat).to_be_bytes());
    png.extend_from_slice(&0u32.to_be_bytes());
    png.extend_from_slice(b"IEND");
    png.extend_from_slice(&crc32(b"IEND").to_be_bytes());
    png
}

/// Data URIs: the length limit is checked before decoding (an over-long URI of
/// characters that are not base64 fails on its length, not its decoding), and an
/// image's decoded size before decoding too.
#[test]
fn data_uris_over_the_limits_are_refused_before_decoding() {
    let f = Folders::new("data");
    let not_base64 = format!("data:application/octet-stream;base64,{}", "!".repeat(2000));
    let file = f.write("junk.gltf", with_buffer(&not_base64));
    let small = LoadOptions {
        limits: ReadLimits {
            max_data_uri_bytes: 1000,
            max_image_bytes: 1000,
            ..ReadLimits::default()
        },
        ..LoadOptions::default()
    };
    let e = load_file(&file, &small).unwrap_err().to_string();
    assert!(
        e.contains("buffers[0].uri: a data: URI of 2037 bytes exceeds the limit of 1000"),
        "{e}"
    );
    let e = load_file(&file, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("the data: URI is not base64"), "{e}");

    // BoxTextured's PNG is 3,000-odd bytes: over a 1,000-byte image limit (with a
    // long enough URI limit), known from the base64 length before decoding.
    let textured = data("BoxTextured.gltf");
    let e = load_file(
        &textured,
        &LoadOptions {
            limits: ReadLimits {
                max_image_bytes: 1000,
                ..ReadLimits::default()
            },
            ..LoadOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("images[0].uri: the data: URI holds about")
            && e.contains("over the limit of 1000"),
        "{e}"
    );
    assert!(load_file(&textured, &LoadOptions::default()).is_ok());
}

/// A TOML scene naming itself, and scenes that together read too much.
#[test]
fn nesting_and_total_bytes_are_limited() {
    let f = Folders::new("nesting");
    let file = f.write("self.toml", "[[objects]]\nmesh = \"self.toml\"\n");
    expect_refused(
        &file,
        &[],
        &["would nest scene files deeper than 8 (a cycle?)"],
    );

    let buffer = punctual_buffer();
    f.write("buffer.bin", &buffer);
    f.write("lamp.gltf", with_buffer("buffer.bin"));
    let file = f.write(
        "three.toml",
        "[[objects]]\nmesh = \"lamp.gltf\"\n".repeat(3),
    );
    let total = std::fs::metadata(&file).unwrap().len()
        + 3 * (std::fs::metadata(f.scene.join("lamp.gltf")).unwrap().len() + buffer.len() as u64);
    let limited = |max_total_bytes| LoadOptions {
        limits: ReadLimits {
            max_total_bytes,
            ..ReadLimits::default()
        },
        ..LoadOptions::default()
    };
    assert!(load_file(&file, &limited(total)).is_ok());
    let e = load_file(&file, &limited(total - 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!(
            "would add up to {total} bytes, over the limit of {} for one scene",
            total - 1
        )),
        "{e}"
    );
}

#[test]
fn gltf_versions_other_than_2_are_refused() {
    let f = Folders::new("versions");
    let with_asset = |version: &str, min: Option<&str>| {
        let mut doc = punctual();
        doc["asset"]["version"] = version.into();
        if let Some(m) = min {
            doc["asset"]["minVersion"] = m.into();
        }
        doc.to_string()
    };
    for (i, (version, min, field, needle)) in [
        ("7.0", None, "asset.version", "`7.0` is not glTF 2.x"),
        ("1.0", None, "asset.version", "`1.0` is not glTF 2.x"),
        ("3.1", None, "asset.version", "`3.1` is not glTF 2.x"),
        ("two", None, "asset.version", "`two` is not a glTF version"),
        ("2", None, "asset.version", "`2` is not a glTF version"),
        (
            "2.0",
            Some("2.1"),
            "asset.minVersion",
            "`2.1`: the file needs a reader of glTF 2.1",
        ),
        (
            "2.5",
            Some("2.1"),
            "asset.minVersion",
            "needs a reader of glTF 2.1 or newer",
        ),
        (
            "2.0",
            Some("3.0"),
            "asset.minVersion",
            "needs a reader of glTF 3.0",
        ),
    ]
    .iter()
    .enumerate()
    {
        let file = f.write(&format!("v{i}.gltf"), with_asset(version, *min));
        expect_refused(&file, &[], &[field, needle]);
    }
    // A later 2.x needing no more than 2.0 is what 2.0 readers load.
    for (i, (version, min)) in [("2.1", None), ("2.0", Some("2.0")), ("2.7", Some("1.0"))]
        .iter()
        .enumerate()
    {
        let file = f.write(&format!("ok{i}.gltf"), with_asset(version, *min));
        load_file(&file, &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{version} / {min:?}: {e}"));
    }
}

/// `--ambient R,G,B` gives a glTF scene the ambient term it has not (and overrides
/// other formats'): the side of the sphere its light does not see is black without
/// it and ρ_a·I_a with it; the background is not lit.
#[test]
fn ambient_is_the_users_choice() {
    let f = Folders::new("ambient");
    let doc = sphere_gltf([0.8, 0.5, 0.3], 0.0, 0.5, [3.0, 1.0, 1.5], 20.0);
    let file = f.write("sphere.gltf", doc.to_string());
    let render = |extra: &[&str]| {
        let out = f.scene.join(format!("sphere{}.exr", extra.len()));
        let mut args = vec![
            "render",
            file.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "32",
        ];
        args.extend_from_slice(extra);
        let o = lightsum(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        image::open(&out).unwrap().to_rgba32f()
    };
    let plain = render(&[]);
    let lit = render(&["--ambient", "0.5,0.5,0.5"]);
    // (7, 16): on the sphere's left, facing away from the light at +x.
    let dark = |img: &image::Rgba32FImage| img.get_pixel(7, 16).0;
    assert_eq!(dark(&plain)[..3], [0.0; 3], "glTF: no ambient by default");
    for (c, expected) in [0.4f32, 0.25, 0.15].iter().enumerate() {
        assert!(
            (dark(&lit)[c] - expected).abs() < 1e-5,
            "--ambient 0.5: ρ_a·I_a = {expected}, got {:?}",
            dark(&lit)
        );
    }
    assert_eq!(plain.get_pixel(0, 0).0[..3], [0.0; 3]);
    assert_eq!(
        lit.get_pixel(0, 0).0[..3],
        [0.0; 3],
        "the background is not lit"
    );

    for (value, needle) in [
        ("-1,0,0", "--ambient"),
        ("1,2", "1,2"),
        ("nan,0,0", "not finite"),
    ] {
        let o = lightsum(&["render", file.to_str().unwrap(), "--ambient", value]);
        assert_eq!(o.status.code(), Some(2), "--ambient {value}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(needle),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    // The API's way, on the other formats too: it overrides the file's ambient.
    let ambient = glam::Vec3::new(0.1, 0.2, 0.3);
    let options = LoadOptions {
        ambient: Some(ambient),
        ..LoadOptions::default()
    };
    for name in ["cube_usemtl.obj", "punctual.gltf"] {
        assert_eq!(load_file(&data(name), &options).unwrap().ambient, ambient);
    }
    let toml = f.write(
        "scene.toml",
        "ambient = [0.9, 0.9, 0.9]\n[[materials]]\nname = \"m\"\n[[objects]]\nmesh = \"sphere\"\nmaterial = \"m\"\n",
    );
    assert_eq!(load_file(&toml, &options).unwrap().ambient, ambient);
    assert_eq!(
        load_file(&toml, &LoadOptions::default()).unwrap().ambient,
        glam::Vec3::splat(0.9)
    );
    let e = load_file(
        &toml,
        &LoadOptions {
            ambient: Some(glam::Vec3::new(-1.0, 0.0, 0.0)),
            ..LoadOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("ambient"), "{e}");
}
