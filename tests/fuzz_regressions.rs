//! Inputs the `cargo fuzz` targets in `fuzz/` found crashing a loader, replayed
//! through the same entry points (`lightsum::scene::loaders::fuzz`). Each must now be
//! a clear error; none may reach a parser panic (the loaders turn a third-party
//! panic into "the parser failed", which these inputs must not need).

use lightsum::scene::loaders::fuzz;
use std::path::Path;

type Target = fn(&[u8]) -> lightsum::Result<lightsum::Scene>;

/// Every file under `tests/data/fuzz/TARGET/`, with the error it must give.
fn replay(target: &str, load: Target, expected: &[(&str, &str)]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(target);
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let data = std::fs::read(&path).unwrap();
        let e = load(&data).expect_err(&name).to_string();
        assert!(!e.contains("parser failed"), "{target}/{name}: {e}");
        let (_, needle) = expected
            .iter()
            .find(|(file, _)| *file == name)
            .unwrap_or_else(|| panic!("{target}/{name} has no expected error listed"));
        assert!(
            e.contains(needle),
            "{target}/{name}: `{e}` lacks `{needle}`"
        );
        seen += 1;
    }
    assert_eq!(
        seen,
        expected.len(),
        "{target}: files and expectations differ"
    );
}

#[test]
fn obj_findings() {
    replay(
        "load_obj",
        fuzz::obj,
        &[
            (
                "mtl-colour-with-two-values.bin",
                "scene.mtl: line 18: `Ks` needs three values (r g b), got 2",
            ),
            (
                "mtl-colour-in-a-non-utf8-obj.bin",
                "`Kd` needs three values (r g b), got 2",
            ),
        ],
    );
}

#[test]
fn gltf_findings() {
    replay(
        "load_gltf",
        fuzz::gltf,
        &[
            (
                "position-accessor-out-of-range.bin",
                "meshes[0].primitives[0].attributes.POSITION: accessor 1 is out of range",
            ),
            (
                "position-accessor-in-a-non-utf8-file.bin",
                "attributes.POSITION: accessor 2 is out of range",
            ),
            (
                "normal-accessor-of-the-wrong-type.bin",
                "attributes.NORMAL: accessor 0 holds Scalar of U16; glTF allows [Vec3] of [F32] here",
            ),
            (
                "glb-length-shorter-than-its-header.bin",
                "GLB header: length",
            ),
            (
                "image-without-uri-or-view.bin",
                "has neither a uri nor a bufferView",
            ),
        ],
    );
}
