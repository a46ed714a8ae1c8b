//! Wavefront OBJ + MTL through `tobj`, onto the seed's Phong model: Ka → ρ_a,
//! Kd → ρ_d, Ks → ρ_s, Ns → k, Ke → I_e; `illum 0` and `1` have no specular term,
//! `illum 2` (and anything else) has. `map_Kd` textures are used where the file
//! exists and skipped with a warning where it does not.
//!
//! tobj never touches the file system here: the OBJ's bytes come from the caller,
//! and its material libraries from [`read_material_libraries`], through the sandbox.

use super::sandbox::{decode_texture, TextureError};
use super::{bad, warn, Ctx};
use crate::error::Result;
use crate::scene::*;
use glam::{Mat4, Vec2, Vec3, Vec4};
use std::io::Cursor;
use std::path::Path;

/// A material library an OBJ names, read.
struct Library {
    /// The OBJ's `mtllib` line that names it.
    line: usize,
    /// The name as the `mtllib` line gives it (what tobj asks for).
    name: String,
    text: Vec<u8>,
}

pub(super) fn load(path: &Path, bytes: &[u8], ctx: &Ctx) -> Result<Scene> {
    let libraries = read_material_libraries(path, bytes, ctx)?;
    check_material_libraries(path, &libraries)?;
    let (models, mtl) = parse(path, bytes, &libraries)?;
    let mut scene = Scene {
        meshes: Vec::new(),
        objects: Vec::new(),
        materials: Vec::new(),
        lights: Vec::new(),
        camera: Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO),
        ambient: Vec3::splat(0.1),
        background: Vec3::ZERO,
        textures: Vec::new(),
    };
    for (i, m) in mtl.iter().enumerate() {
        scene
            .materials
            .push(material(path, &libraries, i, m, &mut scene.textures, ctx)?);
    }
    let mut default_material = None;
    for model in &models {
        let Some(mesh) = mesh(path, model)? else {
            continue; // e.g. an object whose faces are all commented out
        };
        let material = object_material(
            path,
            model,
            !mtl.is_empty(),
            &mut scene,
            &mut default_material,
        );
        scene.meshes.push(mesh);
        scene.objects.push(Object {
            mesh: scene.meshes.len() - 1,
            transform: Mat4::IDENTITY,
            material,
        });
    }
    if scene.objects.is_empty() {
        return Err(bad(path, "faces", "the file has no faces to render"));
    }
    scene.frame_camera();
    Ok(scene)
}

/// The OBJ's models and materials, as tobj reads them from `bytes` and the
/// libraries already read.
fn parse(
    path: &Path,
    bytes: &[u8],
    libraries: &[Library],
) -> Result<(Vec<tobj::Model>, Vec<tobj::Material>)> {
    // Which fields LoadOptions has depends on tobj's features; keep the defaults for the rest.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, mtl) =
        tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |name| {
            match libraries.iter().find(|l| Path::new(&l.name) == name) {
                Some(l) => tobj::load_mtl_buf(&mut Cursor::new(&l.text)),
                None => Err(tobj::LoadError::OpenFileFailed),
            }
        })
        .map_err(|e| bad(path, "file", format!("cannot parse OBJ: {e}")))?;
    let mtl = mtl.map_err(|e| {
        let names: Vec<&str> = libraries.iter().map(|l| l.name.as_str()).collect();
        bad(
            path,
            "mtllib",
            format!("cannot load the material library {}: {e}", names.join(", ")),
        )
    })?;
    Ok((models, mtl))
}

/// The mesh of one OBJ object, checked (finite positions, indices in range), with
/// its normals where every vertex has a usable one and flat normals otherwise; `None`
/// for an object without faces.
fn mesh(path: &Path, model: &tobj::Model) -> Result<Option<Mesh>> {
    let mesh = &model.mesh;
    let at = |what: &str| format!("object `{}`: {what}", model.name);
    let n = mesh.positions.len() / 3;
    if n == 0 || mesh.indices.is_empty() {
        return Ok(None);
    }
    let positions: Vec<Vec3> = mesh
        .positions
        .chunks_exact(3)
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect();
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(bad(
            path,
            at(&format!("vertex {i}")),
            format!("{} is not finite", positions[i]),
        ));
    }
    if let Some(&ix) = mesh.indices.iter().find(|&&ix| ix as usize >= n) {
        return Err(bad(
            path,
            at("faces"),
            format!("index {ix} is out of range for {n} vertices"),
        ));
    }
    let normals: Vec<Vec3> = mesh
        .normals
        .chunks_exact(3)
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect();
    let uvs: Vec<Vec2> = mesh
        .texcoords
        .chunks_exact(2)
        .map(|t| Vec2::new(t[0], 1.0 - t[1]))
        .collect();
    let colors: Vec<Vec4> = mesh
        .vertex_color
        .chunks_exact(3)
        .map(|c| Vec4::new(c[0], c[1], c[2], 1.0))
        .collect();
    let vertex = |i: usize, normal: Vec3| Vertex {
        position: positions[i],
        normal,
        tangent: Vec4::ZERO,
        uv: uvs.get(i).copied().unwrap_or(Vec2::ZERO),
        uv1: Vec2::ZERO,
        color: colors.get(i).copied().unwrap_or(Vec4::ONE),
    };
    let good_normals =
        normals.len() == n && normals.iter().all(|v| v.is_finite() && v.length() > 1e-6);
    let (vertices, indices) = if good_normals {
        (
            (0..n)
                .map(|i| vertex(i, normals[i].normalize()))
                .collect::<Vec<_>>(),
            mesh.indices.clone(),
        )
    } else {
        // No usable `vn`: flat normals, one per face.
        let mut vertices = Vec::with_capacity(mesh.indices.len());
        for tri in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| positions[tri[k] as usize]);
            let face = (b - a).cross(c - a).normalize_or(Vec3::Y);
            vertices.extend(tri.iter().map(|&ix| vertex(ix as usize, face)));
        }
        let count = vertices.len() as u32;
        (vertices, (0..count).collect())
    };
    Ok(Some(Mesh {
        name: model.name.clone(),
        vertices,
        indices,
    }))
}

/// The index of an object's material: its `usemtl`'s, or (with a warning where the
/// file has materials) a grey default added to the scene once.
fn object_material(
    path: &Path,
    model: &tobj::Model,
    has_materials: bool,
    scene: &mut Scene,
    default_material: &mut Option<usize>,
) -> usize {
    let at = format!("object `{}`: usemtl", model.name);
    match model.mesh.material_id {
        Some(id) if id < scene.materials.len() => id,
        other => {
            if let Some(id) = other {
                warn(
                    path,
                    &at,
                    &format!("material {id} is not in the MTL; using a grey default"),
                );
            } else if has_materials {
                warn(
                    path,
                    &at,
                    "no (or an undefined) material; using a grey default",
                );
            }
            *default_material.get_or_insert_with(|| {
                scene
                    .materials
                    .push(Material::plastic("default", Vec3::splat(0.7), 0.2, 16.0));
                scene.materials.len() - 1
            })
        }
    }
}

/// The lines of `text` as tobj reads them (`BufRead::lines`: split at `\n`, a
/// trailing `\r` dropped), numbered from 1, up to the first that is not UTF-8 (where
/// tobj stops with an error).
fn lines(text: &[u8]) -> impl Iterator<Item = (usize, &str)> {
    text.split(|&b| b == b'\n')
        .map(std::str::from_utf8)
        .map_while(|l| l.ok())
        .map(|l| l.strip_suffix('\r').unwrap_or(l))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
}

/// Every material library the OBJ names, found inside the sandbox and read, in the
/// order of its `mtllib` lines (parsed as tobj parses them: the rest of the line
/// after the first space, trimmed). A library that is refused or missing is an error
/// naming the OBJ's line.
fn read_material_libraries(path: &Path, obj: &[u8], ctx: &Ctx) -> Result<Vec<Library>> {
    let mut out: Vec<Library> = Vec::new();
    for (n, line) in lines(obj) {
        if line.split_whitespace().next() != Some("mtllib") {
            continue;
        }
        let name = line.split_once(' ').unwrap_or_default().1.trim();
        if out.iter().any(|l| l.name == name) {
            continue;
        }
        let at = format!("line {n}: mtllib");
        let file = ctx
            .sandbox
            .resolve(path, name, name)
            .map_err(|u| bad(path, &at, u.reason))?;
        let text = ctx
            .sandbox
            .read(&file, ctx.sandbox.limits.max_file_bytes)
            .map_err(|reason| bad(path, &at, format!("`{name}`: {reason}")))?;
        out.push(Library {
            line: n,
            name: name.to_string(),
            text,
        });
    }
    Ok(out)
}

/// tobj 4.0 panics on a colour line (`Ka`, `Kd`, `Ks`, `Ke`) with fewer than three
/// values (found by `fuzz/load_obj`), so the material libraries are checked for
/// those here first.
fn check_material_libraries(path: &Path, libraries: &[Library]) -> Result<()> {
    for library in libraries {
        for (n, line) in String::from_utf8_lossy(&library.text).lines().enumerate() {
            let mut words = line.split_whitespace();
            if let Some(key @ ("Ka" | "Kd" | "Ks" | "Ke")) = words.next() {
                let values = words.count();
                if values < 3 {
                    return Err(bad(
                        path,
                        library.at(n + 1),
                        format!("`{key}` needs three values (r g b), got {values}"),
                    ));
                }
            }
        }
    }
    Ok(())
}

impl Library {
    /// Where line `n` of this library is, from the OBJ: "line 1: mtllib a.mtl: line n".
    fn at(&self, n: usize) -> String {
        format!("line {}: mtllib {}: line {n}", self.line, self.name)
    }
}

/// Where `map_Kd` names `texture` (as [`Library::at`] says), for messages.
fn map_kd_line(libraries: &[Library], texture: &str) -> Option<String> {
    libraries.iter().find_map(|l| {
        lines(&l.text).find_map(|(n, line)| {
            let rest = line.trim_start().strip_prefix("map_Kd")?;
            (rest.trim() == texture).then(|| format!("{}: map_Kd", l.at(n)))
        })
    })
}

fn material(
    path: &Path,
    libraries: &[Library],
    i: usize,
    m: &tobj::Material,
    textures: &mut Vec<Texture>,
    ctx: &Ctx,
) -> Result<Material> {
    let at = |field: &str| format!("material `{}` ({i}).{field}", m.name);
    let color = |field: &str, v: Option<[f32; 3]>, max: f32| -> Result<Vec3> {
        let v = Vec3::from(v.unwrap_or([0.0; 3]));
        if !v.is_finite() || v.min_element() < 0.0 {
            return Err(bad(
                path,
                at(field),
                format!("{v} is negative or not finite"),
            ));
        }
        if v.max_element() > max {
            // Files in the wild put light colours in Ka or Kd; the model's ρ is ≤ 1.
            warn(
                path,
                &at(field),
                &format!("{v} clamped to [0, {max}]: a reflectance cannot exceed 1"),
            );
        }
        Ok(v.min(Vec3::splat(max)))
    };
    let diffuse = color("Kd", m.diffuse.or(Some([0.8; 3])), 1.0)?;
    let mut out = Material::base(&m.name);
    out.diffuse = diffuse;
    out.ambient = color("Ka", m.ambient, 1.0)?;
    out.emission = color("Ke", m.emissive, f32::MAX)?;
    let illum = m.illumination_model.unwrap_or(2);
    out.specular = if illum >= 2 {
        color("Ks", m.specular, 1.0)?
    } else {
        Vec3::ZERO
    };
    let ns = m.shininess.unwrap_or(1.0);
    if !ns.is_finite() || ns < 0.0 {
        return Err(bad(path, at("Ns"), format!("{ns} is not ≥ 0")));
    }
    out.shininess = ns.max(1.0);
    if let Some(name) = &m.diffuse_texture {
        let name = name.trim();
        // Messages name the MTL's line; the texture is found beside the OBJ.
        let at_line = map_kd_line(libraries, name).unwrap_or_else(|| at("map_Kd"));
        out.texture = diffuse_texture(path, &at_line, name, textures, ctx)?;
    }
    Ok(out)
}

/// The `map_Kd` texture `name`, read through the sandbox, decoded and added to
/// `textures`: its index, or `None` (with a warning) where it is missing or does not
/// decode. A refused reference or one over a limit is an error at `at_line`.
fn diffuse_texture(
    path: &Path,
    at_line: &str,
    name: &str,
    textures: &mut Vec<Texture>,
    ctx: &Ctx,
) -> Result<Option<usize>> {
    let fail = |reason: String| bad(path, at_line, reason);
    let skip = |reason: String| {
        warn(
            path,
            at_line,
            &format!("texture `{name}` skipped: {reason}"),
        );
        Ok(None)
    };
    let real = match ctx.sandbox.resolve(path, name, name) {
        Ok(real) => real,
        // A missing texture is skipped, as before; a refused one is an error.
        Err(u) if u.missing => return skip(u.reason),
        Err(u) => return Err(fail(u.reason)),
    };
    let limit = ctx.sandbox.limits.max_image_bytes;
    let bytes = ctx
        .sandbox
        .read(&real, limit)
        .map_err(|reason| fail(format!("`{name}`: {reason}")))?;
    use image::ImageFormat::{Jpeg, OpenExr, Png};
    match decode_texture(&bytes, &[Png, Jpeg, OpenExr]) {
        Ok(img) => {
            let (w, h) = img.dimensions();
            textures.push(Texture {
                name: name.to_string(),
                width: w,
                height: h,
                rgba: img.into_raw(),
            });
            Ok(Some(textures.len() - 1))
        }
        Err(TextureError::Limit(reason)) => Err(fail(format!("`{name}`: {reason}"))),
        Err(TextureError::Undecodable(reason)) => skip(reason),
    }
}
