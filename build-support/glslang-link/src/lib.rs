//! Build support for lightsum, with no code of its own: its build script adds the
//! system's glslang and SPIRV-Tools static libraries to the link of whatever depends
//! on it (lightsum's `build.rs`), because Debian's and Ubuntu's `libshaderc_combined.a`
//! (package `libshaderc-dev`) leaves them out and `glslang-dev` and `spirv-tools`
//! ship them separately. See `build.rs`.
