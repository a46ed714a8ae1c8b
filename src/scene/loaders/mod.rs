//! Scenes from files: glTF 2.0 (`.gltf`, `.glb`), Wavefront OBJ + MTL (`.obj`), and
//! lightsum's own TOML format (`.toml`).
//!
//! Bad input is an [`Error::InvalidInput`] whose field names the file and the place
//! in it (JSON path, object, line and column), never a panic.
//!
//! Scene files are untrusted input: every file one names (and those name in turn) is
//! found and read through one sandbox (`sandbox.rs`) that keeps it inside the scene's
//! folder (`docs/security.md` says what that promises), under the limits of
//! [`ReadLimits`].

mod gltf;
pub use gltf::mikktspace_corner_tangents;
mod native;
mod obj;
mod sandbox;

pub use sandbox::{ReadLimits, MAX_IMAGE_DECODE_BYTES};

use crate::error::{Error, Result};
use crate::scene::{Attenuation, Camera, Light, Scene, SplitMix64};
use glam::{Mat3, Mat4, Vec3};
use sandbox::Sandbox;
use std::path::{Path, PathBuf};

/// Choices the file formats leave open.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Which of the file's cameras to use (glTF); the first by default.
    pub camera: Option<usize>,
    /// Folders besides the scene file's own inside which the files it names (and
    /// those name in turn) may lie (the CLI's `--allow-path`). Empty by default: a
    /// scene reads only its own folder and the folders below it.
    pub allow_paths: Vec<PathBuf>,
    /// I_a, the global ambient intensity, overriding the file's (the CLI's
    /// `--ambient`). `None` keeps the file's: TOML's `ambient` (0.03 when it has
    /// none), 0.1 for OBJ, and none (0) for glTF, which has no ambient light.
    pub ambient: Option<Vec3>,
    /// What the files may make lightsum read; the documented limits by default.
    pub limits: ReadLimits,
}

pub(crate) fn bad(
    path: &Path,
    location: impl std::fmt::Display,
    reason: impl Into<String>,
) -> Error {
    Error::invalid(format!("{}: {location}", path.display()), reason)
}

pub(crate) fn warn(path: &Path, location: &str, message: &str) {
    eprintln!(
        "lightsum: warning: {}: {location}: {message}",
        path.display()
    );
}

/// Largest scene file lightsum reads, and largest file one names, in bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 31;
/// Largest encoded image (file, data: URI or buffer view), in bytes.
pub const MAX_IMAGE_BYTES: u64 = 1 << 28;
/// Longest `data:` URI, in bytes of its text.
pub const MAX_DATA_URI_BYTES: u64 = 1 << 29;
/// Most bytes read for one scene, over all its files.
pub const MAX_TOTAL_BYTES: u64 = 1 << 32;
/// Most levels of scene files naming scene files.
pub const MAX_NESTING: usize = 8;

/// One load: the sandbox every read goes through, and how deep in nested files it is.
pub(crate) struct Ctx<'a> {
    pub(crate) sandbox: &'a Sandbox,
    pub(crate) depth: usize,
}

/// Loads a scene file; the extension picks the format. Every file it names must lie
/// inside its folder (or one of `options.allow_paths`); see [`LoadOptions`].
pub fn load_file(path: &Path, options: &LoadOptions) -> Result<Scene> {
    if let Some(a) = options.ambient {
        if !a.is_finite() || a.min_element() < 0.0 {
            return Err(Error::invalid(
                "ambient",
                format!("{a} must be finite and ≥ 0"),
            ));
        }
    }
    let sandbox = Sandbox::new(path, &options.allow_paths, options.limits)?;
    load_nested(
        path,
        options,
        &Ctx {
            sandbox: &sandbox,
            depth: 0,
        },
    )
}

/// Loads `path`, the scene file the caller gave (depth 0) or one a scene file
/// named, already resolved inside the sandbox.
pub(crate) fn load_nested(path: &Path, options: &LoadOptions, ctx: &Ctx) -> Result<Scene> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if let (Some(n), Some("obj" | "toml")) = (options.camera, ext.as_deref()) {
        return Err(bad(
            path,
            "camera",
            format!("camera {n} was asked for, but only glTF files hold cameras"),
        ));
    }
    if !matches!(ext.as_deref(), Some("gltf" | "glb" | "obj" | "toml")) {
        return Err(bad(
            path,
            "extension",
            format!(
                "{} is not a scene format; use .gltf, .glb, .obj or .toml",
                ext.map_or("no extension".to_string(), |e| format!(".{e}"))
            ),
        ));
    }
    let bytes = ctx
        .sandbox
        .read(path, ctx.sandbox.limits.max_file_bytes)
        .map_err(|reason| bad(path, "file", reason))?;
    // The parsers are third-party code: a panic on malformed input becomes an error.
    // (The sandbox's byte count is all it holds that a panic could leave half-made.)
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match ext.as_deref() {
        Some("gltf") | Some("glb") => gltf::load(path, &bytes, options, ctx),
        Some("obj") => obj::load(path, &bytes, ctx),
        _ => native::load(path, &bytes, options, ctx),
    }));
    let scene = result.unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(bad(
            path,
            "file",
            format!("malformed file (the parser failed: {what})"),
        ))
    })?;
    let mut scene = scene;
    // The caller's choice; a nested file's ambient is not the scene's anyway.
    if ctx.depth == 0 {
        if let Some(ambient) = options.ambient {
            scene.ambient = ambient;
        }
    }
    scene.validate().map_err(|e| match e {
        Error::InvalidInput { field, reason } => bad(path, field, reason),
        other => other,
    })?;
    Ok(scene)
}

impl Scene {
    /// World-space bounds of every object's vertices, `None` without objects.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for o in &self.objects {
            for v in &self.meshes[o.mesh].vertices {
                let p = o.transform.transform_point3(v.position);
                min = min.min(p);
                max = max.max(p);
            }
        }
        (min.cmple(max).all()).then_some((min, max))
    }

    /// Points the camera at the scene's bounds from the front and a little above, far
    /// enough that the bounding sphere fits the vertical field of view.
    pub fn frame_camera(&mut self) {
        let Some((min, max)) = self.bounds() else {
            return;
        };
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-3);
        let fov = 45.0f32;
        let distance = radius / (fov.to_radians() * 0.5).sin() * 1.05;
        let dir = Vec3::new(0.0, 0.35, 1.0).normalize();
        self.camera = Camera {
            fov_y_degrees: fov,
            near: (distance - radius).max(distance * 1e-3),
            far: distance + radius * 2.0,
            ..Camera::look_at(center + dir * distance, center)
        };
    }

    /// Adds the objects, materials, textures and lights of `other`, placed by
    /// `transform`.
    pub fn append(&mut self, other: Scene, transform: Mat4) {
        let (m0, t0, g0) = (self.meshes.len(), self.materials.len(), self.textures.len());
        self.meshes.extend(other.meshes);
        self.textures.extend(other.textures);
        self.materials
            .extend(other.materials.into_iter().map(|mut m| {
                m.texture = m.texture.map(|t| t + g0);
                for map in [
                    &mut m.metallic_roughness_map,
                    &mut m.normal_map,
                    &mut m.occlusion_map,
                    &mut m.emissive_map,
                ]
                .into_iter()
                .flatten()
                {
                    map.texture += g0;
                }
                m
            }));
        self.objects
            .extend(other.objects.into_iter().map(|o| crate::scene::Object {
                mesh: o.mesh + m0,
                transform: transform * o.transform,
                material: o.material + t0,
            }));
        let rotate = Mat3::from_mat4(transform);
        self.lights.extend(other.lights.into_iter().map(|mut l| {
            use crate::scene::LightKind::*;
            match &mut l.kind {
                Point { position } => *position = transform.transform_point3(*position),
                Directional { direction } => *direction = rotate * *direction,
                Spot {
                    position,
                    direction,
                    ..
                }
                | SpotSmooth {
                    position,
                    direction,
                    ..
                } => {
                    *position = transform.transform_point3(*position);
                    *direction = rotate * *direction;
                }
            }
            l
        }));
    }

    /// Adds `count` point lights at random in the scene's bounds (grown by half),
    /// from `seed`, sized so that a point sees about 16 of them: each fades out at a
    /// range r with 16·(4/3)πr³ = the box's volume / count (KHR's windowed falloff),
    /// and is bright enough that such an overlap lights a white surface to about 1.
    pub fn add_random_lights(&mut self, count: usize, seed: u64) -> Result<()> {
        if count > crate::scene::limits::MAX_LIGHTS.saturating_sub(self.lights.len()) {
            return Err(Error::invalid(
                "--lights",
                format!(
                    "{count} more lights exceed the limit of {}",
                    crate::scene::limits::MAX_LIGHTS
                ),
            ));
        }
        let (min, max) = self
            .bounds()
            .unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        // Grown by half its size on every side, so lights also surround closed objects.
        let pad = (max - min).max(Vec3::splat(1e-3)) * 0.5;
        let (min, max) = (min - pad, max + pad);
        let volume = (max - min).x * (max - min).y.max(1e-3 * (max - min).x) * (max - min).z;
        let range =
            (16.0 * 3.0 * volume / (4.0 * std::f32::consts::PI * count.max(1) as f32)).cbrt();
        let physical = self.materials.iter().any(|m| m.model.is_physically_based());
        // Half the range away, the window is ~0.94 and att ≈ 3.8/r²: 16 such lights ≈ 1.
        let mut intensity = range * range / 60.0;
        if physical {
            intensity *= std::f32::consts::PI;
        }
        let mut rng = SplitMix64::new(seed);
        self.lights.reserve(count);
        for _ in 0..count {
            let p = Vec3::new(
                rng.range(min.x, max.x),
                rng.range(min.y, max.y),
                rng.range(min.z, max.z),
            );
            let c = crate::scene::hue(rng.next_f32()).lerp(Vec3::ONE, 0.3);
            self.lights.push(Light::point(
                p,
                c * intensity,
                Attenuation::Windowed {
                    r_min: range * 0.05,
                    range,
                },
            ));
        }
        Ok(())
    }
}

/// The input of a `cargo fuzz` target in `fuzz/` (and of the regression tests that
/// replay what the fuzzers found), turned into files and loaded.
#[doc(hidden)]
pub mod fuzz {
    use super::*;

    /// Arbitrary bytes as a TOML scene.
    pub fn toml(data: &[u8]) -> Result<Scene> {
        files(&[("scene.toml", data)])
    }

    /// Arbitrary bytes as glTF: `.glb` when they start with the binary container's
    /// magic, else `.gltf` JSON whose bytes after the first NUL become `buffer.bin`
    /// beside it (so external buffers are reached too).
    pub fn gltf(data: &[u8]) -> Result<Scene> {
        if data.starts_with(b"glTF") {
            files(&[("scene.glb", data)])
        } else {
            let (json, bin) = split_at_nul(data);
            files(&[("scene.gltf", json), ("buffer.bin", bin)])
        }
    }

    /// Arbitrary bytes as OBJ; those after the first NUL become `scene.mtl` beside
    /// it (reached by `mtllib scene.mtl`), so the MTL parser is fuzzed too.
    pub fn obj(data: &[u8]) -> Result<Scene> {
        let (obj, mtl) = split_at_nul(data);
        files(&[("scene.obj", obj), ("scene.mtl", mtl)])
    }

    fn split_at_nul(data: &[u8]) -> (&[u8], &[u8]) {
        match data.iter().position(|&b| b == 0) {
            Some(i) => (&data[..i], &data[i + 1..]),
            None => (data, &[]),
        }
    }

    /// Writes `files` (name, contents) into a private temporary folder and loads the
    /// first one with [`load_file`]. The folder is reused by later calls from the
    /// same thread and removed when the thread ends.
    pub fn files(files: &[(&str, &[u8])]) -> Result<Scene> {
        super::fuzz_files(files)
    }
}

fn fuzz_files(files: &[(&str, &[u8])]) -> Result<Scene> {
    use std::cell::RefCell;
    struct Dir(std::path::PathBuf);
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
    thread_local! {
        static DIR: RefCell<Option<Dir>> = const { RefCell::new(None) };
    }
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    DIR.with(|dir| {
        let mut dir = dir.borrow_mut();
        let dir = dir.get_or_insert_with(|| {
            let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            Dir(std::env::temp_dir().join(format!("lightsum-fuzz-{}-{n}", std::process::id())))
        });
        let _ = std::fs::remove_dir_all(&dir.0);
        std::fs::create_dir_all(&dir.0)
            .map_err(|e| Error::invalid(dir.0.display().to_string(), e.to_string()))?;
        for (name, data) in files {
            std::fs::write(dir.0.join(name), data)
                .map_err(|e| Error::invalid(name.to_string(), e.to_string()))?;
        }
        let first = files.first().map_or("scene.toml", |f| f.0);
        load_file(&dir.0.join(first), &LoadOptions::default())
    })
}
