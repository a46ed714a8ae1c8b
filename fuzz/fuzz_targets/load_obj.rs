//! The OBJ loader on arbitrary bytes. Bytes after the first NUL become `scene.mtl`
//! beside it (reached by `mtllib scene.mtl`), so the MTL parser is fuzzed too.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (obj, mtl) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let _ = lightsum::scene::loaders::fuzz_load(&[("scene.obj", obj), ("scene.mtl", mtl)]);
});
