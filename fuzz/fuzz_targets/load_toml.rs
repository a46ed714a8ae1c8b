//! The TOML scene loader on arbitrary bytes: it must return a scene or an error,
//! never panic, hang or exhaust memory.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lightsum::scene::loaders::fuzz_load(&[("scene.toml", data)]);
});
