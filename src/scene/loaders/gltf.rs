//! glTF 2.0 (`.gltf` with embedded or external buffers, `.glb`) through the `gltf` crate.
//!
//! Nodes with their transforms, triangle meshes (positions, normals — flat ones where
//! a primitive has none —, tangents, texture coordinates, vertex colours, indices),
//! `pbrMetallicRoughness` mapped onto the glTF BRDF with every core texture (base
//! colour, metallic-roughness, normal — tangents from the file, else MikkTSpace's —,
//! occlusion, emissive), their samplers, `TEXCOORD_0`/`TEXCOORD_1` and
//! `KHR_texture_transform`, `alphaMode` and `doubleSided`, emission (with
//! `KHR_materials_emissive_strength`), cameras, and
//! `KHR_lights_punctual` lights (point and spot in candela, directional in lux, with
//! range and cone angles).

use super::sandbox::{decode_texture, percent_decode, uri_scheme};
use super::{bad, Ctx, LoadOptions};
use crate::error::Result;
use crate::scene::*;
use glam::{Mat4, Vec2, Vec3, Vec4};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where glTF puts a light's distance floor: 1/d² is singular at d = 0.
const GLTF_R_MIN: f32 = 1e-3;

/// The glTF version lightsum implements: files must be 2.x, and need no more than 2.0.
const VERSION: (u64, u64) = (2, 0);

pub(super) fn load(path: &Path, bytes: &[u8], options: &LoadOptions, ctx: &Ctx) -> Result<Scene> {
    check_before_parsing(path, bytes)?;
    let gltf::Gltf {
        document: doc,
        blob,
    } = gltf::Gltf::from_slice(bytes).map_err(|e| bad(path, "file", describe(&e)))?;
    // Every image's reference is checked now, used or not; only used ones are read.
    let images = doc
        .images()
        .map(|image| match image.source() {
            gltf::image::Source::Uri { uri, .. } => {
                locate(path, &format!("images[{}].uri", image.index()), uri, ctx).map(Some)
            }
            gltf::image::Source::View { .. } => Ok(None),
        })
        .collect::<Result<Vec<_>>>()?;
    let buffers = read_buffers(path, &doc, blob, ctx)?;
    let mut loader = Loader {
        path,
        ctx,
        doc: &doc,
        buffers: &buffers,
        images,
        scene: Scene {
            meshes: Vec::new(),
            objects: Vec::new(),
            materials: Vec::new(),
            lights: Vec::new(),
            camera: Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO),
            // glTF has no ambient light: the lights and emission are all there is.
            ambient: Vec3::ZERO,
            background: Vec3::ZERO,
            textures: Vec::new(),
        },
        materials: HashMap::new(),
        textures: HashMap::new(),
        cameras: Vec::new(),
    };
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    if let Some(s) = scene {
        for node in s.nodes() {
            loader.visit(&node, Mat4::IDENTITY, 0)?;
        }
    }
    if loader.scene.objects.is_empty() {
        return Err(bad(path, "scenes", "no scene holds a mesh to render"));
    }
    let mut out = loader.scene;
    match options.camera {
        Some(i) => {
            let count = loader.cameras.len();
            out.camera = *loader.cameras.get(i).ok_or_else(|| {
                bad(
                    path,
                    "cameras",
                    format!("--camera {i} is out of range: the file places {count} camera(s)"),
                )
            })?;
        }
        None => match loader.cameras.first() {
            Some(c) => out.camera = *c,
            None => out.frame_camera(),
        },
    }
    Ok(out)
}

/// Where a URI's bytes come from, checked but not yet read.
enum Location<'u> {
    /// The base64 text of a `data:` URI.
    Data(&'u str),
    /// A file inside the sandbox (its real path).
    File(PathBuf),
}

/// Checks `uri`, named at `field` of `path`: a base64 `data:` URI within the length
/// limit, or a relative reference (percent-decoded first) that resolves inside the
/// sandbox. Other schemes, `file:` among them, and absolute paths are refused.
fn locate<'u>(path: &Path, field: &str, uri: &'u str, ctx: &Ctx) -> Result<Location<'u>> {
    let limits = &ctx.sandbox.limits;
    match uri_scheme(uri).as_deref() {
        Some("data") => {
            if uri.len() as u64 > limits.max_data_uri_bytes {
                return Err(bad(
                    path,
                    field,
                    format!(
                        "a data: URI of {} bytes exceeds the limit of {}",
                        uri.len(),
                        limits.max_data_uri_bytes
                    ),
                ));
            }
            let (header, payload) = uri["data:".len()..]
                .split_once(',')
                .ok_or_else(|| bad(path, field, "the data: URI has no `,` before its data"))?;
            if !header.ends_with(";base64") {
                return Err(bad(
                    path,
                    field,
                    format!("`data:{header},…`: only base64 data: URIs are supported"),
                ));
            }
            Ok(Location::Data(payload))
        }
        Some("file") => Err(bad(
            path,
            field,
            format!(
                "`{uri}`: file: URIs are refused; a scene file may name files only by a \
                 path relative to itself"
            ),
        )),
        Some(scheme) => Err(bad(
            path,
            field,
            format!(
                "`{uri}`: the URI scheme `{scheme}:` is not supported (only relative paths \
                 and data: URIs)"
            ),
        )),
        None => {
            let decoded = percent_decode(uri).ok_or_else(|| {
                bad(
                    path,
                    field,
                    format!("`{uri}`: its percent-encoding does not decode to UTF-8"),
                )
            })?;
            ctx.sandbox
                .resolve(path, uri, &decoded)
                .map(Location::File)
                .map_err(|u| bad(path, field, u.reason))
        }
    }
}

/// The bytes at `location`, at most `limit` of them (counted in the load's total).
fn read_location(
    path: &Path,
    field: &str,
    location: &Location,
    limit: u64,
    ctx: &Ctx,
) -> Result<Vec<u8>> {
    match location {
        Location::Data(payload) => {
            // Base64 holds 3 bytes in 4 characters: the size is known before decoding.
            let size = payload.len() as u64 / 4 * 3;
            if size > limit {
                return Err(bad(
                    path,
                    field,
                    format!("the data: URI holds about {size} bytes, over the limit of {limit}"),
                ));
            }
            ctx.sandbox
                .count(size)
                .map_err(|reason| bad(path, field, reason))?;
            base64::decode(payload.trim_end())
                .map_err(|e| bad(path, field, format!("the data: URI is not base64: {e}")))
        }
        Location::File(file) => ctx
            .sandbox
            .read(file, limit)
            .map_err(|reason| bad(path, field, format!("{}: {reason}", file.display()))),
    }
}

/// Every buffer's bytes: the GLB's binary chunk, a data: URI, or a file inside the
/// sandbox; each at least as long as the file declares, padded to 4 bytes.
fn read_buffers(
    path: &Path,
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    ctx: &Ctx,
) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let mut data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                bad(
                    path,
                    format!("buffers[{i}]"),
                    "has no uri, and the file has no GLB binary chunk",
                )
            })?,
            gltf::buffer::Source::Uri(uri) => {
                let field = format!("buffers[{i}].uri");
                let location = locate(path, &field, uri, ctx)?;
                let limit = ctx.sandbox.limits.max_file_bytes;
                read_location(path, &field, &location, limit, ctx)?
            }
        };
        if data.len() < buffer.length() {
            return Err(bad(
                path,
                format!("buffers[{i}]"),
                format!(
                    "holds {} bytes, the file declares {} (truncated?)",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        while data.len() % 4 != 0 {
            data.push(0);
        }
        out.push(data);
    }
    Ok(out)
}

/// What the gltf crate (1.4) panics on instead of reporting, found by
/// `fuzz/load_gltf`, checked here first: its validation indexes the accessors with
/// each primitive's POSITION before checking the index; an image with neither a URI
/// nor a buffer view; its GLB reader subtracts the header size from the header's
/// length (an overflow where debug assertions are on). And the version: `asset.version`
/// must be 2.x and `asset.minVersion` at most 2.0, checked before the crate reads the
/// rest (a glTF 1.0 file would fail on its other fields first). Anything else wrong
/// with the file is left to its own errors.
fn check_before_parsing(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(length) = bytes.get(8..12).filter(|_| bytes.starts_with(b"glTF")) {
        // gltf subtracts the header's size from this length unchecked.
        let length = u32::from_le_bytes(length.try_into().expect("four bytes"));
        if length < 12 {
            return Err(bad(
                path,
                "GLB header",
                format!("length {length} is shorter than the 12-byte header"),
            ));
        }
    }
    let json: std::borrow::Cow<'_, [u8]> = if bytes.starts_with(b"glTF") {
        match gltf::binary::Glb::from_slice(bytes) {
            Ok(glb) => glb.json,
            Err(_) => return Ok(()),
        }
    } else {
        bytes.into()
    };
    // The gltf crate skips unknown fields without decoding them, so a file with
    // bytes that are not UTF-8 there still loads: read it the same way.
    let parsed = serde_json::from_slice::<serde_json::Value>(&json)
        .or_else(|_| serde_json::from_str(&String::from_utf8_lossy(&json)));
    let Ok(root) = parsed else {
        return Ok(());
    };
    check_version(path, &root["asset"])?;
    let accessors = root["accessors"].as_array().map_or(0, Vec::len);
    let meshes = root["meshes"].as_array().map(Vec::as_slice).unwrap_or(&[]);
    for (i, mesh) in meshes.iter().enumerate() {
        let primitives = mesh["primitives"]
            .as_array()
            .map(Vec::as_slice)
            .unwrap_or(&[]);
        for (j, primitive) in primitives.iter().enumerate() {
            if let Some(index) = primitive["attributes"]["POSITION"].as_u64() {
                if index as usize >= accessors {
                    return Err(bad(
                        path,
                        format!("meshes[{i}].primitives[{j}].attributes.POSITION"),
                        format!("accessor {index} is out of range for {accessors} accessors"),
                    ));
                }
            }
        }
    }
    let images = root["images"].as_array().map(Vec::as_slice).unwrap_or(&[]);
    for (i, image) in images.iter().enumerate() {
        if !image["uri"].is_string() && !image["bufferView"].is_u64() {
            return Err(bad(
                path,
                format!("images[{i}]"),
                "has neither a uri nor a bufferView",
            ));
        }
    }
    Ok(())
}

/// glTF 2.0 §3.2: `version` is MAJOR.MINOR and a reader of 2.0 loads any 2.x;
/// `minVersion`, where given, is the least version a reader must implement.
fn check_version(path: &Path, asset: &serde_json::Value) -> Result<()> {
    let parse = |field: &str| -> Result<Option<(u64, u64)>> {
        let Some(v) = asset[field].as_str() else {
            return Ok(None); // missing or not a string: the gltf crate's error
        };
        let parsed = v
            .split_once('.')
            .filter(|(a, b)| {
                [a, b]
                    .iter()
                    .all(|s| !s.is_empty() && s.bytes().all(|c| c.is_ascii_digit()))
            })
            .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)));
        match parsed {
            Some(v) => Ok(Some(v)),
            None => Err(bad(
                path,
                format!("asset.{field}"),
                format!("`{v}` is not a glTF version (MAJOR.MINOR, e.g. 2.0)"),
            )),
        }
    };
    let text = |field: &str| asset[field].as_str().unwrap_or_default().to_string();
    if let Some((major, _)) = parse("version")? {
        if major != VERSION.0 {
            return Err(bad(
                path,
                "asset.version",
                format!(
                    "`{}` is not glTF {}.x; lightsum reads glTF {}.{}",
                    text("version"),
                    VERSION.0,
                    VERSION.0,
                    VERSION.1
                ),
            ));
        }
    }
    if let Some(min) = parse("minVersion")? {
        if min > VERSION {
            return Err(bad(
                path,
                "asset.minVersion",
                format!(
                    "`{}`: the file needs a reader of glTF {}.{} or newer; lightsum \
                     implements {}.{}",
                    text("minVersion"),
                    min.0,
                    min.1,
                    VERSION.0,
                    VERSION.1
                ),
            ));
        }
    }
    Ok(())
}

/// The element types glTF 2.0 (§3.7.2.1, §3.7.2.2) allows for the attributes
/// lightsum reads, and for indices. The gltf crate's readers assume them (with
/// debug assertions only; found by `fuzz/load_gltf`), so a file that breaks them is
/// an error here rather than misread data.
fn check_accessor_types(path: &Path, at: &str, prim: &gltf::Primitive) -> Result<()> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::Semantic as S;
    // `integer_normalised`: integer elements must be normalised (colours, texture
    // coordinates); indices are plain integers.
    let check =
        |what: String, a: &gltf::Accessor, dims: &[D], types: &[T], integer_normalised: bool| {
            let (d, t) = (a.dimensions(), a.data_type());
            let normalisation_ok = t == T::F32 || !integer_normalised || a.normalized();
            if dims.contains(&d) && types.contains(&t) && normalisation_ok {
                Ok(())
            } else {
                Err(bad(
                    path,
                    what,
                    format!(
                    "accessor {} holds {d:?} of {t:?}{}; glTF allows {dims:?} of {types:?} here",
                    a.index(),
                    if a.normalized() { " (normalized)" } else { "" }
                ),
                ))
            }
        };
    for (semantic, a) in prim.attributes() {
        let what = format!("{at}.attributes.{}", semantic.to_string());
        match semantic {
            S::Positions | S::Normals => check(what, &a, &[D::Vec3], &[T::F32], false)?,
            S::Tangents => check(what, &a, &[D::Vec4], &[T::F32], false)?,
            S::TexCoords(0 | 1) => check(what, &a, &[D::Vec2], &[T::F32, T::U8, T::U16], true)?,
            S::Colors(0) => check(
                what,
                &a,
                &[D::Vec3, D::Vec4],
                &[T::F32, T::U8, T::U16],
                true,
            )?,
            _ => {}
        }
    }
    if let Some(a) = prim.indices() {
        check(
            format!("{at}.indices"),
            &a,
            &[D::Scalar],
            &[T::U8, T::U16, T::U32],
            false,
        )?;
    }
    Ok(())
}

/// A glTF sampler as lightsum's; what the file leaves undefined is
/// [`Sampler::default`]'s.
fn sampler(s: &gltf::texture::Sampler) -> Sampler {
    use gltf::texture::{MagFilter, MinFilter, WrappingMode};
    let d = Sampler::default();
    let wrap = |w: WrappingMode| match w {
        WrappingMode::Repeat => Wrap::Repeat,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
    };
    let (min, mipmap) = match s.min_filter() {
        None => (d.min, d.mipmap),
        Some(MinFilter::Nearest) => (Filter::Nearest, None),
        Some(MinFilter::Linear) => (Filter::Linear, None),
        Some(MinFilter::NearestMipmapNearest) => (Filter::Nearest, Some(Filter::Nearest)),
        Some(MinFilter::LinearMipmapNearest) => (Filter::Linear, Some(Filter::Nearest)),
        Some(MinFilter::NearestMipmapLinear) => (Filter::Nearest, Some(Filter::Linear)),
        Some(MinFilter::LinearMipmapLinear) => (Filter::Linear, Some(Filter::Linear)),
    };
    Sampler {
        mag: match s.mag_filter() {
            None => d.mag,
            Some(MagFilter::Nearest) => Filter::Nearest,
            Some(MagFilter::Linear) => Filter::Linear,
        },
        min,
        mipmap,
        wrap_u: wrap(s.wrap_s()),
        wrap_v: wrap(s.wrap_t()),
    }
}

/// `mesh` with MikkTSpace's tangents from texture coordinate set `set`, one vertex
/// per triangle corner (MikkTSpace gives each corner its own); `None` where it fails.
fn mikktspace_tangents(mesh: &Mesh, set: u32) -> Option<Mesh> {
    struct Corners {
        vertices: Vec<Vertex>,
        set: u32,
    }
    impl mikktspace::Geometry for Corners {
        fn num_faces(&self) -> usize {
            self.vertices.len() / 3
        }
        fn num_vertices_of_face(&self, _: usize) -> usize {
            3
        }
        fn position(&self, face: usize, vert: usize) -> [f32; 3] {
            self.vertices[face * 3 + vert].position.to_array()
        }
        fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
            self.vertices[face * 3 + vert].normal.to_array()
        }
        fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
            let v = &self.vertices[face * 3 + vert];
            // MikkTSpace's bitangent follows v up the image (OpenGL's convention);
            // glTF's v runs down, and its bitangent (w · n × t) points up.
            let uv = if self.set == 1 { v.uv1 } else { v.uv };
            [uv.x, 1.0 - uv.y]
        }
        fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
            self.vertices[face * 3 + vert].tangent = Vec4::from(tangent);
        }
    }
    let mut corners = Corners {
        vertices: mesh
            .indices
            .iter()
            .map(|&i| mesh.vertices[i as usize])
            .collect(),
        set,
    };
    if corners.vertices.is_empty() {
        return Some(mesh.clone());
    }
    if !mikktspace::generate_tangents(&mut corners) {
        return None;
    }
    // A corner MikkTSpace could give no tangent keeps none (the shade pass then
    // builds a frame of its own).
    for v in &mut corners.vertices {
        if !v.tangent.is_finite() {
            v.tangent = Vec4::ZERO;
        }
    }
    Some(Mesh {
        name: mesh.name.clone(),
        indices: (0..corners.vertices.len() as u32).collect(),
        vertices: corners.vertices,
    })
}

/// The tangents MikkTSpace gives `mesh` from `TEXCOORD_0` (one per corner, in index
/// order), to compare with a file's own; `None` where it fails.
pub fn mikktspace_corner_tangents(mesh: &Mesh) -> Option<Vec<Vec4>> {
    mikktspace_tangents(mesh, 0).map(|m| m.vertices.iter().map(|v| v.tangent).collect())
}

/// A primitive's indices (`raw`, of `n` vertices) as a triangle list: checked in
/// range, strips and fans unrolled.
fn triangle_indices(
    path: &Path,
    at: &str,
    mode: gltf::mesh::Mode,
    raw: Vec<u32>,
    n: usize,
) -> Result<Vec<u32>> {
    use gltf::mesh::Mode;
    if let Some((i, &bad_index)) = raw.iter().enumerate().find(|(_, &ix)| ix as usize >= n) {
        return Err(bad(
            path,
            format!("{at}.indices[{i}]"),
            format!("index {bad_index} is out of range for {n} vertices"),
        ));
    }
    Ok(match mode {
        Mode::Triangles => {
            if raw.len() % 3 != 0 {
                return Err(bad(
                    path,
                    format!("{at}.indices"),
                    format!("{} indices is not a multiple of 3", raw.len()),
                ));
            }
            raw
        }
        Mode::TriangleStrip => (2..raw.len())
            .flat_map(|i| {
                if i % 2 == 0 {
                    [raw[i - 2], raw[i - 1], raw[i]]
                } else {
                    [raw[i - 1], raw[i - 2], raw[i]]
                }
            })
            .collect(),
        _ => (2..raw.len())
            .flat_map(|i| [raw[0], raw[i - 1], raw[i]])
            .collect(),
    })
}

fn describe(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Io(e) => format!("cannot read: {e}"),
        gltf::Error::Deserialize(e) => format!("not valid glTF JSON: {e}"),
        gltf::Error::Validation(list) => {
            let items: Vec<String> = list
                .iter()
                .take(5)
                .map(|(p, e)| format!("{}: {e}", p.as_str()))
                .collect();
            format!("invalid glTF: {}", items.join("; "))
        }
        gltf::Error::Binary(e) => format!("corrupt or truncated GLB: {e:?}"),
    }
}

struct Loader<'a> {
    path: &'a Path,
    ctx: &'a Ctx<'a>,
    doc: &'a gltf::Document,
    buffers: &'a [Vec<u8>],
    /// Each image's checked URI (`None`: it lies in a buffer view).
    images: Vec<Option<Location<'a>>>,
    scene: Scene,
    /// glTF material index (None = the default material) → scene material.
    materials: HashMap<Option<usize>, usize>,
    /// glTF image index → scene texture.
    textures: HashMap<usize, usize>,
    cameras: Vec<Camera>,
}

impl Loader<'_> {
    fn visit(&mut self, node: &gltf::Node, parent: Mat4, depth: usize) -> Result<()> {
        if depth > 256 {
            return Err(bad(
                self.path,
                format!("nodes[{}]", node.index()),
                "the node hierarchy is deeper than 256 (a cycle?)",
            ));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(bad(
                self.path,
                format!("nodes[{}].matrix", node.index()),
                "the transform is not finite",
            ));
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                self.primitive(&mesh, &prim, world)?;
            }
        }
        if let Some(camera) = node.camera() {
            self.cameras.push(self.camera(&camera, world)?);
        }
        if let Some(light) = node.light() {
            self.light(&light, world)?;
        }
        for child in node.children() {
            self.visit(&child, world, depth + 1)?;
        }
        Ok(())
    }

    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        transform: Mat4,
    ) -> Result<()> {
        let at = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
        let path = self.path;
        use gltf::mesh::Mode;
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            return Err(bad(
                path,
                format!("{at}.mode"),
                format!("{mode:?} primitives are not triangles; lightsum renders triangles only"),
            ));
        }
        check_accessor_types(path, &at, prim)?;
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d[..]));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| bad(path, format!("{at}.attributes.POSITION"), "missing"))?
            .map(Vec3::from)
            .collect();
        let n = positions.len();
        let check_len = |name: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(bad(
                    path,
                    format!("{at}.attributes.{name}"),
                    format!("{len} values for {n} positions"),
                ))
            }
        };
        let normals: Option<Vec<Vec3>> =
            reader.read_normals().map(|it| it.map(Vec3::from).collect());
        let tangents: Option<Vec<Vec4>> = reader
            .read_tangents()
            .map(|it| it.map(Vec4::from).collect());
        let uvs: Option<Vec<Vec2>> = reader
            .read_tex_coords(0)
            .map(|it| it.into_f32().map(Vec2::from).collect());
        let uvs1: Option<Vec<Vec2>> = reader
            .read_tex_coords(1)
            .map(|it| it.into_f32().map(Vec2::from).collect());
        let colors: Option<Vec<Vec4>> = reader
            .read_colors(0)
            .map(|it| it.into_rgba_f32().map(Vec4::from).collect());
        for (name, len) in [
            ("NORMAL", normals.as_ref().map(Vec::len)),
            ("TANGENT", tangents.as_ref().map(Vec::len)),
            ("TEXCOORD_0", uvs.as_ref().map(Vec::len)),
            ("TEXCOORD_1", uvs1.as_ref().map(Vec::len)),
            ("COLOR_0", colors.as_ref().map(Vec::len)),
        ] {
            if let Some(len) = len {
                check_len(name, len)?;
            }
        }
        let raw: Vec<u32> = match reader.read_indices() {
            Some(it) => it.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        let indices = triangle_indices(path, &at, mode, raw, n)?;
        for (i, p) in positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(bad(
                    path,
                    format!("{at}.attributes.POSITION[{i}]"),
                    format!("{p} is not finite"),
                ));
            }
        }

        let vertex = |i: usize, normal: Vec3| Vertex {
            position: positions[i],
            normal,
            tangent: tangents.as_ref().map_or(Vec4::ZERO, |t| t[i]),
            uv: uvs.as_ref().map_or(Vec2::ZERO, |t| t[i]),
            uv1: uvs1.as_ref().map_or(Vec2::ZERO, |t| t[i]),
            color: colors.as_ref().map_or(Vec4::ONE, |t| t[i]),
        };
        let mut mesh_out = match &normals {
            Some(normals) => {
                let mut vertices = Vec::with_capacity(n);
                for (i, nrm) in normals.iter().enumerate() {
                    let len = nrm.length();
                    if !(len.is_finite() && len > 1e-6) {
                        return Err(bad(
                            path,
                            format!("{at}.attributes.NORMAL[{i}]"),
                            format!("{nrm} is not a direction"),
                        ));
                    }
                    vertices.push(vertex(i, *nrm / len));
                }
                Mesh {
                    name: format!("{}#{}", mesh.name().unwrap_or("mesh"), prim.index()),
                    vertices,
                    indices,
                }
            }
            None => {
                // No normals: flat shading, one face normal per triangle (glTF 2.0, 3.7.2.1).
                let mut vertices = Vec::with_capacity(indices.len());
                for tri in indices.chunks_exact(3) {
                    let [a, b, c] = [0, 1, 2].map(|k| positions[tri[k] as usize]);
                    let face = (b - a).cross(c - a).normalize_or(Vec3::Y);
                    for &ix in tri {
                        vertices.push(vertex(ix as usize, face));
                    }
                }
                let indices = (0..vertices.len() as u32).collect();
                Mesh {
                    name: format!("{}#{}", mesh.name().unwrap_or("mesh"), prim.index()),
                    vertices,
                    indices,
                }
            }
        };
        let material = self.material(&prim.material())?;
        // glTF 2.0 §3.7.2.1: without tangents, a normal-mapped primitive's are
        // MikkTSpace's (computed per corner over the flat list of triangles).
        if tangents.is_none() {
            if let Some(map) = self.scene.materials[material].normal_map {
                let set = map.sampling.tex_coord;
                mesh_out = mikktspace_tangents(&mesh_out, set).ok_or_else(|| {
                    bad(
                        path,
                        format!("{at}.attributes"),
                        "no tangents, and MikkTSpace cannot make them (degenerate \
                         triangles or texture coordinates?)",
                    )
                })?;
            }
        }
        self.scene.meshes.push(mesh_out);
        self.scene.objects.push(Object {
            mesh: self.scene.meshes.len() - 1,
            transform,
            material,
        });
        Ok(())
    }

    fn material(&mut self, m: &gltf::Material) -> Result<usize> {
        if let Some(&i) = self.materials.get(&m.index()) {
            return Ok(i);
        }
        let at = match m.index() {
            Some(i) => format!("materials[{i}]"),
            None => "default material".to_string(),
        };
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, a] = pbr.base_color_factor();
        let mut out = Material::gltf(
            m.name().unwrap_or("glTF material"),
            Vec3::new(r, g, b),
            pbr.metallic_factor(),
            pbr.roughness_factor(),
        );
        let strength = m.emissive_strength().unwrap_or(1.0);
        out.emission = Vec3::from(m.emissive_factor()) * strength;
        out.opacity = a;
        out.double_sided = m.double_sided();
        out.alpha_mode = self.alpha_mode(m, &at)?;
        self.material_maps(m, &pbr, &at, &mut out)?;
        for (name, v, lo, hi) in [
            ("normalTexture.scale", out.normal_scale, f32::MIN, f32::MAX),
            (
                "occlusionTexture.strength",
                out.occlusion_strength,
                0.0,
                1.0,
            ),
            (
                "pbrMetallicRoughness.baseColorFactor[3]",
                out.opacity,
                0.0,
                1.0,
            ),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(bad(
                    self.path,
                    format!("{at}.{name}"),
                    format!("{v} is not in [{lo}, {hi}]"),
                ));
            }
        }
        for (name, v) in [
            ("baseColorFactor", out.diffuse.to_array().to_vec()),
            ("emissiveFactor", out.emission.to_array().to_vec()),
        ] {
            if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                return Err(bad(
                    self.path,
                    format!("{at}.{name}"),
                    format!("{v:?} has a negative or non-finite value"),
                ));
            }
        }
        self.scene.materials.push(out);
        let index = self.scene.materials.len() - 1;
        self.materials.insert(m.index(), index);
        Ok(index)
    }

    /// A material's `alphaMode` and `alphaCutoff`.
    fn alpha_mode(&self, m: &gltf::Material, at: &str) -> Result<AlphaMode> {
        Ok(match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => {
                let cutoff = m.alpha_cutoff().unwrap_or(0.5);
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(bad(
                        self.path,
                        format!("{at}.alphaCutoff"),
                        format!("{cutoff} is not ≥ 0"),
                    ));
                }
                AlphaMode::Mask { cutoff }
            }
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        })
    }

    /// A material's textures (base colour, metallic-roughness, normal with its
    /// scale, occlusion with its strength, emissive) into `out`.
    fn material_maps(
        &mut self,
        m: &gltf::Material,
        pbr: &gltf::material::PbrMetallicRoughness,
        at: &str,
        out: &mut Material,
    ) -> Result<()> {
        if let Some(info) = pbr.base_color_texture() {
            let field = format!("{at}.pbrMetallicRoughness.baseColorTexture");
            let map = self.map(&info.texture(), info.tex_coord(), info.extensions(), &field)?;
            out.texture = Some(map.texture);
            out.texture_sampling = map.sampling;
        }
        if let Some(info) = pbr.metallic_roughness_texture() {
            let field = format!("{at}.pbrMetallicRoughness.metallicRoughnessTexture");
            out.metallic_roughness_map =
                Some(self.map(&info.texture(), info.tex_coord(), info.extensions(), &field)?);
        }
        if let Some(info) = m.normal_texture() {
            let field = format!("{at}.normalTexture");
            out.normal_map =
                Some(self.map(&info.texture(), info.tex_coord(), info.extensions(), &field)?);
            out.normal_scale = info.scale();
        }
        if let Some(info) = m.occlusion_texture() {
            let field = format!("{at}.occlusionTexture");
            out.occlusion_map =
                Some(self.map(&info.texture(), info.tex_coord(), info.extensions(), &field)?);
            out.occlusion_strength = info.strength();
        }
        if let Some(info) = m.emissive_texture() {
            let field = format!("{at}.emissiveTexture");
            out.emissive_map =
                Some(self.map(&info.texture(), info.tex_coord(), info.extensions(), &field)?);
        }
        Ok(())
    }

    /// A texture reference of a material (`texture`, its `texCoord`, the reference's
    /// extensions, named at `at`): the image, its sampler, and `KHR_texture_transform`.
    fn map(
        &mut self,
        texture: &gltf::Texture,
        tex_coord: u32,
        extensions: Option<&serde_json::Map<String, serde_json::Value>>,
        at: &str,
    ) -> Result<Map> {
        let image = texture.source().index();
        let index = self.texture(image, at)?;
        let mut sampling = Sampling {
            tex_coord,
            transform: UvTransform::default(),
            sampler: sampler(&texture.sampler()),
        };
        if let Some(t) = extensions.and_then(|e| e.get("KHR_texture_transform")) {
            let field = format!("{at}.extensions.KHR_texture_transform");
            let floats = |name: &str, default: &[f32]| -> Result<Vec<f32>> {
                let Some(v) = t.get(name) else {
                    return Ok(default.to_vec());
                };
                let values: Option<Vec<f32>> = match v {
                    serde_json::Value::Array(a) => {
                        a.iter().map(|x| x.as_f64().map(|x| x as f32)).collect()
                    }
                    other => other.as_f64().map(|x| vec![x as f32]),
                };
                match values {
                    Some(v) if v.len() == default.len() && v.iter().all(|x| x.is_finite()) => Ok(v),
                    _ => Err(bad(
                        self.path,
                        format!("{field}.{name}"),
                        format!("`{v}` is not {} finite number(s)", default.len()),
                    )),
                }
            };
            let offset = floats("offset", &[0.0, 0.0])?;
            let scale = floats("scale", &[1.0, 1.0])?;
            sampling.transform = UvTransform {
                offset: [offset[0], offset[1]],
                rotation: floats("rotation", &[0.0])?[0],
                scale: [scale[0], scale[1]],
            };
            if let Some(set) = t.get("texCoord") {
                sampling.tex_coord = set.as_u64().map_or(u32::MAX, |s| s as u32);
            }
        }
        if sampling.tex_coord > 1 {
            return Err(bad(
                self.path,
                format!("{at}.texCoord"),
                format!(
                    "set {}: lightsum reads TEXCOORD_0 and TEXCOORD_1",
                    sampling.tex_coord
                ),
            ));
        }
        Ok(Map {
            texture: index,
            sampling,
        })
    }

    fn texture(&mut self, image: usize, at: &str) -> Result<usize> {
        if let Some(&t) = self.textures.get(&image) {
            return Ok(t);
        }
        let field = format!("images[{image}]");
        let limit = self.ctx.sandbox.limits.max_image_bytes;
        let bytes = match self.images.get(image) {
            None => return Err(bad(self.path, at, format!("image {image} is missing"))),
            Some(Some(location)) => read_location(
                self.path,
                &format!("{field}.uri"),
                location,
                limit,
                self.ctx,
            )?,
            Some(None) => {
                let view = self
                    .doc
                    .images()
                    .nth(image)
                    .and_then(|i| match i.source() {
                        gltf::image::Source::View { view, .. } => Some(view),
                        gltf::image::Source::Uri { .. } => None,
                    })
                    .ok_or_else(|| bad(self.path, &field, "has no bufferView"))?;
                let (start, length) = (view.offset(), view.length());
                if length as u64 > limit {
                    return Err(bad(
                        self.path,
                        format!("{field}.bufferView"),
                        format!("{length} bytes exceed the limit of {limit} for an image"),
                    ));
                }
                self.buffers
                    .get(view.buffer().index())
                    .and_then(|b| b.get(start..start.checked_add(length)?))
                    .ok_or_else(|| {
                        bad(
                            self.path,
                            format!("{field}.bufferView"),
                            "the view lies outside its buffer",
                        )
                    })?
                    .to_vec()
            }
        };
        use image::ImageFormat::{Jpeg, Png};
        let img = decode_texture(&bytes, &[Png, Jpeg])
            .map_err(|e| bad(self.path, &field, e.to_string()))?;
        let (w, h) = img.dimensions();
        let rgba = img.into_raw();
        self.scene.textures.push(Texture {
            name: format!("images[{image}]"),
            width: w,
            height: h,
            rgba,
        });
        let t = self.scene.textures.len() - 1;
        self.textures.insert(image, t);
        Ok(t)
    }

    fn camera(&self, camera: &gltf::Camera, world: Mat4) -> Result<Camera> {
        let at = format!("cameras[{}]", camera.index());
        let position = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        if forward == Vec3::ZERO || up == Vec3::ZERO {
            return Err(bad(
                self.path,
                at,
                "the node transform collapses the camera's axes",
            ));
        }
        let mut c = Camera {
            up,
            ..Camera::look_at(position, position + forward)
        };
        match camera.projection() {
            gltf::camera::Projection::Perspective(p) => {
                c.fov_y_degrees = p.yfov().to_degrees();
                c.near = p.znear();
                c.far = p.zfar().unwrap_or(c.near * 1e5);
            }
            gltf::camera::Projection::Orthographic(o) => {
                c.orthographic = Some(o.ymag());
                c.near = o.znear().max(1e-4);
                c.far = o.zfar();
            }
        }
        Ok(c)
    }

    fn light(&mut self, light: &gltf::khr_lights_punctual::Light, world: Mat4) -> Result<()> {
        use gltf::khr_lights_punctual::Kind;
        let at = format!("KHR_lights_punctual.lights[{}]", light.index());
        let intensity = Vec3::from(light.color()) * light.intensity();
        if !intensity.is_finite() || intensity.min_element() < 0.0 {
            return Err(bad(
                self.path,
                format!("{at}.intensity"),
                format!("{intensity} is negative or not finite"),
            ));
        }
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(-Vec3::Z);
        let attenuation = match light.range() {
            Some(range) if !(range.is_finite() && range > 0.0) => {
                return Err(bad(
                    self.path,
                    format!("{at}.range"),
                    format!("{range} is not > 0"),
                ));
            }
            Some(range) => Attenuation::Windowed {
                r_min: GLTF_R_MIN,
                range,
            },
            None => Attenuation::InverseSquare { r_min: GLTF_R_MIN },
        };
        self.scene.lights.push(match light.kind() {
            Kind::Directional => Light::directional(direction, intensity),
            Kind::Point => Light::point(position, intensity, attenuation),
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let (inner, outer) = (inner_cone_angle.to_degrees(), outer_cone_angle.to_degrees());
                if !((0.0..90.0).contains(&inner) && outer > inner && outer <= 90.0) {
                    return Err(bad(
                        self.path,
                        format!("{at}.spot"),
                        format!(
                            "cone angles {inner}°..{outer}° must satisfy 0 ≤ inner < outer ≤ 90°"
                        ),
                    ));
                }
                Light::spot_smooth(position, direction, inner, outer, intensity, attenuation)
            }
        });
        Ok(())
    }
}
