//! The glTF loader on arbitrary bytes: `.glb` when the input starts with the binary
//! container's magic, `.gltf` (JSON) otherwise. Bytes after the first NUL of a JSON
//! input become `buffer.bin` beside it, so external buffers are reached too.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.starts_with(b"glTF") {
        let _ = lightsum::scene::loaders::fuzz_load(&[("scene.glb", data)]);
    } else {
        let (json, bin) = split_at_nul(data);
        let _ = lightsum::scene::loaders::fuzz_load(&[("scene.gltf", json), ("buffer.bin", bin)]);
    }
});

fn split_at_nul(data: &[u8]) -> (&[u8], &[u8]) {
    match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[]),
    }
}
