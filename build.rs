//! Compiles every `.vert`, `.frag` and `.comp` under `shaders/` to optimised SPIR-V in
//! `OUT_DIR`, resolving `#include "..."` against `shaders/`. A shader error fails the
//! build with glslang's message, which names the file and line.
//!
//! Each module's descriptor bindings are then read back from the SPIR-V (name, set,
//! binding, descriptor type, and whether the shader reads, writes or does both) along
//! with its push-constant size, and written to `OUT_DIR/shaders.rs`, one `Shader`
//! constant per file (`shade.comp` → `SHADE_COMP`), which `src/gpu/shaders.rs`
//! includes: a binding is declared once, in the GLSL.

#[path = "build-support/reflect.rs"]
mod reflect;

// Links the system's glslang where the system's shaderc needs it (its build script).
extern crate lightsum_glslang_link as _;

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

fn main() {
    let shader_dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed={}", shader_dir.display());

    let mut failures = Vec::new();
    let mut reflected = String::new();
    let mut sources: Vec<(PathBuf, shaderc::ShaderKind)> = fs::read_dir(&shader_dir)
        .expect("shaders/ is missing")
        .map(|e| e.expect("read shaders/").path())
        .filter_map(|path| {
            println!("cargo:rerun-if-changed={}", path.display());
            let kind = match path.extension().and_then(|e| e.to_str()) {
                Some("vert") => shaderc::ShaderKind::Vertex,
                Some("frag") => shaderc::ShaderKind::Fragment,
                Some("comp") => shaderc::ShaderKind::Compute,
                _ => return None, // headers are compiled through the files that include them
            };
            Some((path, kind))
        })
        .collect();
    sources.sort_by(|a, b| a.0.cmp(&b.0));

    // glslang and the optimiser take most of the build script's time: the shaders are
    // compiled on every core (a compiler each), and their results taken in file order.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Compiled>>> = Mutex::new(vec![None; sources.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads.min(sources.len()) {
            scope.spawn(|| {
                let compiler = shaderc::Compiler::new().expect("shaderc: cannot create a compiler");
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some((path, kind)) = sources.get(i) else {
                        break;
                    };
                    let result = compile(&compiler, &shader_dir, path, *kind);
                    results.lock().unwrap()[i] = Some(result);
                }
            });
        }
    });

    let results = results.into_inner().unwrap();
    for ((path, _), result) in sources.iter().zip(results) {
        match result.expect("every shader was compiled") {
            Ok((spirv, included)) => {
                for file in included {
                    println!("cargo:rerun-if-changed={}", file.display());
                }
                let name = path.file_name().unwrap().to_string_lossy();
                match reflect::shader_constant(&name, &spirv) {
                    Ok(constant) => reflected.push_str(&constant),
                    Err(e) => failures.push(format!("{}: reflection: {e}", path.display())),
                }
                fs::write(out_dir.join(format!("{name}.spv")), spirv).expect("write SPIR-V");
            }
            Err(message) => failures.push(message),
        }
    }

    fs::write(out_dir.join("shaders.rs"), reflected).expect("write shaders.rs");
    if !failures.is_empty() {
        panic!(
            "{} shader(s) failed to compile:\n{}",
            failures.len(),
            failures.join("\n")
        );
    }
}

/// A shader's SPIR-V and the files it included, or glslang's message.
type Compiled = Result<(Vec<u8>, BTreeSet<PathBuf>), String>;

fn compile(
    compiler: &shaderc::Compiler,
    shader_dir: &Path,
    path: &Path,
    kind: shaderc::ShaderKind,
) -> Compiled {
    let source = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let included = Arc::new(Mutex::new(BTreeSet::new()));

    let mut options = shaderc::CompileOptions::new().expect("shaderc options");
    options.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_2 as u32,
    );
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    options.set_generate_debug_info();
    options.set_warnings_as_errors();
    let dir = shader_dir.to_path_buf();
    let seen = Arc::clone(&included);
    options.set_include_callback(move |name, _ty, requester, _depth| {
        let requester_dir = Path::new(requester)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| dir.clone());
        let candidate = [requester_dir.join(name), dir.join(name)]
            .into_iter()
            .find(|p| p.is_file())
            .ok_or_else(|| format!("#include \"{name}\": no such file in {}", dir.display()))?;
        let content =
            fs::read_to_string(&candidate).map_err(|e| format!("#include \"{name}\": {e}"))?;
        seen.lock().unwrap().insert(candidate.clone());
        Ok(shaderc::ResolvedInclude {
            resolved_name: candidate.display().to_string(),
            content,
        })
    });

    let file_name = path.display().to_string();
    let artifact = compiler
        .compile_into_spirv(&source, kind, &file_name, "main", Some(&options))
        .map_err(|e| e.to_string())?;
    let included = included.lock().unwrap().clone();
    Ok((artifact.as_binary_u8().to_vec(), included))
}
