//! Where the system's shaderc is the split Debian/Ubuntu layout (`libshaderc_combined.a`
//! beside glslang's own static libraries in one directory), links glslang and
//! SPIRV-Tools statically so that the `shaderc` crate's `prefer-static-linking` build
//! resolves. Anywhere else it links nothing, and the `shaderc` crate finds its library
//! or builds it from source as it always does.

use std::env;
use std::path::{Path, PathBuf};

/// glslang 11+ and SPIRV-Tools, in link order (dependents first).
const LIBS: &[&str] = &[
    "glslang",
    "SPIRV",
    "MachineIndependent",
    "GenericCodeGen",
    "OSDependent",
    "OGLCompiler",
    "HLSL",
    "SPIRV-Tools-opt",
    "SPIRV-Tools",
];

fn main() {
    println!("cargo:rerun-if-env-changed=SHADERC_LIB_DIR");
    println!("cargo:rerun-if-changed=build.rs");
    if env::var_os("CARGO_FEATURE_FROM_SOURCE").is_some() {
        return;
    }
    let Some(dir) = library_dir() else {
        return;
    };
    let has = |name: &str| dir.join(format!("lib{name}.a")).is_file();
    // The split layout: shaderc's archive and glslang's beside it.
    if !(has("shaderc_combined") && has("glslang") && has("MachineIndependent")) {
        return;
    }
    println!("cargo:rustc-link-search=native={}", dir.display());
    for lib in LIBS.iter().filter(|l| has(l)) {
        println!("cargo:rustc-link-lib=static={lib}");
    }
    println!("cargo:rustc-link-lib=dylib=stdc++");
}

/// `SHADERC_LIB_DIR`, as the `shaderc` crate reads it, else the multiarch directory.
fn library_dir() -> Option<PathBuf> {
    if let Some(dir) = env::var_os("SHADERC_LIB_DIR") {
        return Some(PathBuf::from(dir));
    }
    if env::var("CARGO_CFG_TARGET_OS").ok()? != "linux" {
        return None;
    }
    let arch = match env::var("CARGO_CFG_TARGET_ARCH").ok()?.as_str() {
        "x86" => "i386".to_string(),
        a => a.to_string(),
    };
    let dir = format!("/usr/lib/{arch}-linux-gnu");
    Path::new(&dir).is_dir().then(|| PathBuf::from(dir))
}
