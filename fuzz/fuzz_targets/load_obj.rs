//! The OBJ scene loader on arbitrary bytes (see `lightsum::scene::loaders::fuzz::obj`
//! for how they become files): a scene or an error, never a panic, hang or runaway
//! memory.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lightsum::scene::loaders::fuzz::obj(data);
});
