//! lightsum's own scene format: TOML, for what glTF and OBJ cannot say — every
//! material model, every light type and attenuation form, and light generators.
//! The schema is documented in `docs/scene-format.md`; `examples/scenes/` has
//! complete files.

use super::{bad, load_nested, Ctx, LoadOptions};
use crate::error::{Error, Result};
use crate::scene::*;
use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    ambient: Option<[f32; 3]>,
    background: Option<[f32; 3]>,
    camera: Option<CameraSpec>,
    #[serde(default)]
    materials: Vec<MaterialSpec>,
    #[serde(default)]
    objects: Vec<ObjectSpec>,
    #[serde(default)]
    lights: Vec<LightSpec>,
    #[serde(default)]
    generators: Vec<GeneratorSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraSpec {
    position: [f32; 3],
    target: [f32; 3],
    up: Option<[f32; 3]>,
    fov: Option<f32>,
    near: Option<f32>,
    far: Option<f32>,
    orthographic: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialSpec {
    name: String,
    model: Option<String>,
    preset: Option<String>,
    ambient: Option<[f32; 3]>,
    diffuse: Option<[f32; 3]>,
    specular: Option<[f32; 3]>,
    emission: Option<[f32; 3]>,
    shininess: Option<f32>,
    roughness: Option<f32>,
    roughness_y: Option<f32>,
    metallic: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectSpec {
    mesh: toml::Spanned<String>,
    material: Option<String>,
    translate: Option<[f32; 3]>,
    rotate: Option<[f32; 3]>,
    scale: Option<Scale>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Scale {
    Uniform(f32),
    Axes([f32; 3]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightSpec {
    #[serde(rename = "type")]
    kind: String,
    position: Option<[f32; 3]>,
    direction: Option<[f32; 3]>,
    intensity: [f32; 3],
    cutoff: Option<f32>,
    exponent: Option<f32>,
    inner: Option<f32>,
    outer: Option<f32>,
    attenuation: Option<String>,
    r_min: Option<f32>,
    a: Option<[f32; 3]>,
    range: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GeneratorSpec {
    count: u64,
    seed: Option<u64>,
    shape: Option<String>,
    min: Option<[f32; 3]>,
    max: Option<[f32; 3]>,
    center: Option<[f32; 3]>,
    radius: Option<f32>,
    intensity: Option<[f32; 2]>,
    color: Option<ColorSpec>,
    attenuation: Option<String>,
    r_min: Option<f32>,
    a: Option<[f32; 3]>,
    range: Option<f32>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ColorSpec {
    Named(String),
    Rgb([f32; 3]),
}

/// The keys each table accepts, for "did you mean" suggestions.
const KEYS: &[&str] = &[
    "ambient",
    "background",
    "camera",
    "materials",
    "objects",
    "lights",
    "generators",
    "position",
    "target",
    "up",
    "fov",
    "near",
    "far",
    "orthographic",
    "name",
    "model",
    "preset",
    "diffuse",
    "specular",
    "emission",
    "shininess",
    "roughness",
    "roughness_y",
    "metallic",
    "mesh",
    "material",
    "translate",
    "rotate",
    "scale",
    "type",
    "direction",
    "intensity",
    "cutoff",
    "exponent",
    "inner",
    "outer",
    "attenuation",
    "r_min",
    "a",
    "range",
    "count",
    "seed",
    "shape",
    "min",
    "max",
    "center",
    "radius",
    "color",
];

/// "line L, column C" of the byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("line {line}, column {column}")
}

/// A TOML error with the line and column, and for an unknown key the nearest valid
/// one among those the table accepts.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let location = match e.span() {
        Some(span) => line_column(text, span.start),
        None => "file".into(),
    };
    let message = e.message().to_string();
    let mut reason = message.clone();
    if let Some(rest) = message.strip_prefix("unknown field `") {
        let unknown = rest.split('`').next().unwrap_or("");
        // serde lists the table's own keys after "expected one of"; fall back to all.
        let listed: Vec<&str> = message
            .split("expected")
            .nth(1)
            .map_or(Vec::new(), |l| l.split('`').skip(1).step_by(2).collect());
        let pool: &[&str] = if listed.is_empty() { KEYS } else { &listed };
        if let Some(best) = pool
            .iter()
            .min_by_key(|k| strsim::damerau_levenshtein(unknown, k))
        {
            reason = format!("unknown key `{unknown}`; did you mean `{best}`? ({message})");
        }
    }
    bad(path, location, reason)
}

pub(super) fn load(path: &Path, bytes: &[u8], options: &LoadOptions, ctx: &Ctx) -> Result<Scene> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| bad(path, "file", format!("cannot read: not UTF-8 ({e})")))?;
    let file: File = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
    let mut scene = Scene {
        meshes: vec![
            Mesh::uv_sphere(64, 32),
            Mesh::plane(1.0),
            Mesh::cuboid(Vec3::splat(0.5)),
        ],
        objects: Vec::new(),
        materials: Vec::new(),
        lights: Vec::new(),
        camera: Camera::look_at(Vec3::new(0.0, 2.0, 6.0), Vec3::ZERO),
        ambient: Vec3::from(file.ambient.unwrap_or([0.03; 3])),
        background: Vec3::from(file.background.unwrap_or([0.0; 3])),
        textures: Vec::new(),
    };
    let names = materials(path, &file.materials, &mut scene.materials)?;
    let source = Source {
        path,
        text,
        options,
        ctx,
    };
    for (i, o) in file.objects.iter().enumerate() {
        object(&source, i, o, &names, &mut scene)?;
    }
    for (i, l) in file.lights.iter().enumerate() {
        scene.lights.push(light(path, i, l)?);
    }
    for (i, g) in file.generators.iter().enumerate() {
        generate(path, i, g, &mut scene.lights)?;
    }
    match &file.camera {
        Some(c) => scene.camera = camera(c),
        None if !scene.objects.is_empty() => scene.frame_camera(),
        None => {}
    }
    if scene.objects.is_empty() {
        return Err(bad(path, "objects", "the scene has no objects"));
    }
    // Unused built-ins cost nothing to keep: validation checks only used geometry.
    Ok(scene)
}

/// The file being loaded and how: what an object needs to load a mesh file.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
    options: &'a LoadOptions,
    ctx: &'a Ctx<'a>,
}

/// Appends the file's materials; their indices by name (each defined once).
fn materials(
    path: &Path,
    specs: &[MaterialSpec],
    out: &mut Vec<Material>,
) -> Result<HashMap<String, usize>> {
    let mut names = HashMap::new();
    for (i, m) in specs.iter().enumerate() {
        if names.insert(m.name.clone(), i).is_some() {
            return Err(bad(
                path,
                format!("materials[{i}].name"),
                format!("`{}` is defined twice", m.name),
            ));
        }
        out.push(material(path, i, m)?);
    }
    Ok(names)
}

/// Adds object `i`: a built-in mesh with its material, or a mesh file's scene.
fn object(
    src: &Source,
    i: usize,
    o: &ObjectSpec,
    names: &HashMap<String, usize>,
    scene: &mut Scene,
) -> Result<()> {
    let at = |f: &str| format!("objects[{i}].{f}");
    let transform = transform(src.path, i, o)?;
    let builtin = match o.mesh.get_ref().as_str() {
        "sphere" => Some(0),
        "plane" => Some(1),
        "box" => Some(2),
        _ => None,
    };
    let Some(mesh) = builtin else {
        let sub = mesh_file(src, i, &o.mesh)?;
        scene.append(sub, transform);
        return Ok(());
    };
    let name = o
        .material
        .as_ref()
        .ok_or_else(|| bad(src.path, at("material"), "a built-in mesh needs a material"))?;
    let material = *names.get(name).ok_or_else(|| {
        let known: Vec<&String> = names.keys().collect();
        let hint = known
            .iter()
            .min_by_key(|k| strsim::damerau_levenshtein(name, k))
            .map_or(String::new(), |k| format!("; did you mean `{k}`?"));
        bad(
            src.path,
            at("material"),
            format!("no material named `{name}`{hint}"),
        )
    })?;
    scene.objects.push(Object {
        mesh,
        transform,
        material,
    });
    Ok(())
}

/// Object `i`'s scale, rotation (degrees about x, then y, then z) and translation.
fn transform(path: &Path, i: usize, o: &ObjectSpec) -> Result<Mat4> {
    let at = |f: &str| format!("objects[{i}].{f}");
    let s = match &o.scale {
        None => Vec3::ONE,
        Some(Scale::Uniform(s)) => Vec3::splat(*s),
        Some(Scale::Axes(a)) => Vec3::from(*a),
    };
    if !s.is_finite() || s.min_element().abs() < 1e-12 || s.min_element() <= 0.0 {
        return Err(bad(
            path,
            at("scale"),
            format!("{s} must be finite and > 0"),
        ));
    }
    let r = Vec3::from(o.rotate.unwrap_or([0.0; 3]));
    let t = Vec3::from(o.translate.unwrap_or([0.0; 3]));
    if !r.is_finite() || !t.is_finite() {
        return Err(bad(
            path,
            at("translate"),
            "translate and rotate must be finite",
        ));
    }
    let rotation = Quat::from_euler(
        EulerRot::ZYX,
        r.z.to_radians(),
        r.y.to_radians(),
        r.x.to_radians(),
    );
    Ok(Mat4::from_scale_rotation_translation(s, rotation, t))
}

/// The scene of the mesh file object `i` names, found through the sandbox and
/// loaded one level deeper; its errors are prefixed with where the file names it.
fn mesh_file(src: &Source, i: usize, mesh: &toml::Spanned<String>) -> Result<Scene> {
    let (path, ctx) = (src.path, src.ctx);
    let name = mesh.get_ref();
    let at_mesh = format!(
        "{} (objects[{i}].mesh)",
        line_column(src.text, mesh.span().start)
    );
    if ctx.depth >= ctx.sandbox.limits.max_nesting {
        return Err(bad(
            path,
            at_mesh,
            format!(
                "`{name}` would nest scene files deeper than {} (a cycle?)",
                ctx.sandbox.limits.max_nesting
            ),
        ));
    }
    let file = ctx
        .sandbox
        .resolve(path, name, name)
        .map_err(|u| bad(path, &at_mesh, u.reason))?;
    load_nested(
        &file,
        // A mesh file's own cameras are not the scene's, nor its ambient.
        &LoadOptions {
            camera: None,
            ambient: None,
            ..src.options.clone()
        },
        &Ctx {
            sandbox: ctx.sandbox,
            depth: ctx.depth + 1,
        },
    )
    .map_err(|e| match e {
        Error::InvalidInput { field, reason } => bad(path, &at_mesh, format!("{field}: {reason}")),
        other => other,
    })
}

/// The file's camera, defaults filled in.
fn camera(c: &CameraSpec) -> Camera {
    Camera {
        up: Vec3::from(c.up.unwrap_or([0.0, 1.0, 0.0])),
        fov_y_degrees: c.fov.unwrap_or(45.0),
        near: c.near.unwrap_or(0.05),
        far: c.far.unwrap_or(500.0),
        orthographic: c.orthographic,
        ..Camera::look_at(Vec3::from(c.position), Vec3::from(c.target))
    }
}

fn material(path: &Path, i: usize, m: &MaterialSpec) -> Result<Material> {
    let at = |f: &str| format!("materials[{i}] ({}).{f}", m.name);
    let mut out = match m.preset.as_deref() {
        None => Material::base(&m.name),
        Some("copper") => Material::copper(),
        Some("gold") => Material::gold(),
        Some("silver") => Material::silver(),
        Some("aluminium") | Some("aluminum") => Material::aluminium(),
        Some("brass") => Material::brass(),
        Some(other) => {
            return Err(bad(
                path,
                at("preset"),
                format!("`{other}` is not one of copper, gold, silver, aluminium, brass"),
            ))
        }
    };
    out.name = m.name.clone();
    out.model = match m.model.as_deref() {
        None => out.model,
        Some("phong") => ShadingModel::Phong,
        Some("blinn-phong") => ShadingModel::BlinnPhong,
        Some("lambert") => ShadingModel::Lambert,
        Some("cook-torrance-ggx") => ShadingModel::CookTorranceGgx,
        Some("cook-torrance-beckmann") => ShadingModel::CookTorranceBeckmann,
        Some("ward") => ShadingModel::Ward,
        Some("gltf") => ShadingModel::Gltf,
        Some(other) => {
            return Err(bad(
                path,
                at("model"),
                format!("`{other}` is not one of phong, blinn-phong, lambert, cook-torrance-ggx, cook-torrance-beckmann, ward, gltf"),
            ))
        }
    };
    if let Some(d) = m.diffuse {
        out.diffuse = Vec3::from(d);
        if m.ambient.is_none() && m.preset.is_none() {
            out.ambient = out.diffuse;
        }
    }
    if let Some(a) = m.ambient {
        out.ambient = Vec3::from(a);
    }
    if let Some(s) = m.specular {
        out.specular = Vec3::from(s);
    }
    if let Some(e) = m.emission {
        out.emission = Vec3::from(e);
    }
    out.shininess = m.shininess.unwrap_or(out.shininess);
    out.roughness = m.roughness.unwrap_or(out.roughness);
    out.roughness_y = m.roughness_y.or(m.roughness).unwrap_or(out.roughness_y);
    out.metallic = m.metallic.unwrap_or(out.metallic);
    Ok(out)
}

fn attenuation(
    path: &Path,
    at: &str,
    kind: Option<&str>,
    r_min: Option<f32>,
    a: Option<[f32; 3]>,
    range: Option<f32>,
) -> Result<Attenuation> {
    Ok(match kind.unwrap_or("inverse-square") {
        "none" => Attenuation::None,
        "inverse-square" => Attenuation::InverseSquare {
            r_min: r_min.unwrap_or(0.1),
        },
        "polynomial" => {
            let [a1, a2, a3] = a.ok_or_else(|| {
                bad(
                    path,
                    format!("{at}.a"),
                    "polynomial attenuation needs a = [a1, a2, a3]",
                )
            })?;
            Attenuation::Polynomial { a1, a2, a3 }
        }
        "windowed" => Attenuation::Windowed {
            r_min: r_min.unwrap_or(0.1),
            range: range.ok_or_else(|| {
                bad(
                    path,
                    format!("{at}.range"),
                    "windowed attenuation needs a range",
                )
            })?,
        },
        other => {
            return Err(bad(
                path,
                format!("{at}.attenuation"),
                format!("`{other}` is not one of none, inverse-square, polynomial, windowed"),
            ))
        }
    })
}

fn light(path: &Path, i: usize, l: &LightSpec) -> Result<Light> {
    let at = format!("lights[{i}]");
    let need = |v: Option<[f32; 3]>, f: &str| {
        v.map(Vec3::from).ok_or_else(|| {
            bad(
                path,
                format!("{at}.{f}"),
                format!("a {} light needs `{f}`", l.kind),
            )
        })
    };
    let att = attenuation(path, &at, l.attenuation.as_deref(), l.r_min, l.a, l.range)?;
    let intensity = Vec3::from(l.intensity);
    Ok(match l.kind.as_str() {
        "point" => Light::point(need(l.position, "position")?, intensity, att),
        "directional" => Light::directional(need(l.direction, "direction")?, intensity),
        "spot" => Light::spot(
            need(l.position, "position")?,
            need(l.direction, "direction")?,
            l.cutoff.unwrap_or(30.0),
            l.exponent.unwrap_or(1.0),
            intensity,
            att,
        ),
        "spot-smooth" => Light::spot_smooth(
            need(l.position, "position")?,
            need(l.direction, "direction")?,
            l.inner.unwrap_or(0.0),
            l.outer.unwrap_or(45.0),
            intensity,
            att,
        ),
        other => {
            return Err(bad(
                path,
                format!("{at}.type"),
                format!("`{other}` is not one of point, directional, spot, spot-smooth"),
            ))
        }
    })
}

fn generate(path: &Path, i: usize, g: &GeneratorSpec, lights: &mut Vec<Light>) -> Result<()> {
    let at = format!("generators[{i}]");
    if g.count as usize > limits::MAX_LIGHTS || lights.len() + g.count as usize > limits::MAX_LIGHTS
    {
        return Err(bad(
            path,
            format!("{at}.count"),
            format!(
                "{} lights would exceed the limit of {}",
                g.count,
                limits::MAX_LIGHTS
            ),
        ));
    }
    let att = attenuation(path, &at, g.attenuation.as_deref(), g.r_min, g.a, g.range)?;
    let [lo, hi] = g.intensity.unwrap_or([1.0, 1.0]);
    if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi >= lo) {
        return Err(bad(
            path,
            format!("{at}.intensity"),
            format!("[{lo}, {hi}] must satisfy 0 ≤ lo ≤ hi"),
        ));
    }
    let color = generator_color(path, &at, g)?;
    let mut rng = SplitMix64::new(g.seed.unwrap_or(0));
    let mut sample = position_sampler(path, &at, g)?;
    lights.reserve(g.count as usize);
    for _ in 0..g.count {
        let p = sample(&mut rng);
        let c = color.unwrap_or_else(|| hue(rng.next_f32()).lerp(Vec3::ONE, 0.2));
        lights.push(Light::point(p, c * rng.range(lo, hi), att));
    }
    Ok(())
}

/// A generator's colour: `None` for a random one per light.
fn generator_color(path: &Path, at: &str, g: &GeneratorSpec) -> Result<Option<Vec3>> {
    match &g.color {
        None => Ok(None),
        Some(ColorSpec::Named(s)) if s == "random" => Ok(None),
        Some(ColorSpec::Named(s)) => Err(bad(
            path,
            format!("{at}.color"),
            format!("`{s}` is neither \"random\" nor [r, g, b]"),
        )),
        Some(ColorSpec::Rgb(c)) => Ok(Some(Vec3::from(*c))),
    }
}

/// Draws a generator's light positions: uniform in its box, or on its sphere.
type Sampler = Box<dyn FnMut(&mut SplitMix64) -> Vec3>;

/// The sampler of a generator's `shape`, checked.
fn position_sampler(path: &Path, at: &str, g: &GeneratorSpec) -> Result<Sampler> {
    match g.shape.as_deref().unwrap_or("box") {
        "box" => {
            let (min, max) = (
                Vec3::from(g.min.unwrap_or([-1.0; 3])),
                Vec3::from(g.max.unwrap_or([1.0; 3])),
            );
            if !(min.is_finite() && max.is_finite()) || min.cmpgt(max).any() {
                return Err(bad(
                    path,
                    format!("{at}.min"),
                    format!("box {min}..{max} must be finite with min ≤ max"),
                ));
            }
            Ok(Box::new(move |r| {
                Vec3::new(
                    r.range(min.x, max.x),
                    r.range(min.y, max.y),
                    r.range(min.z, max.z),
                )
            }))
        }
        "sphere" => {
            let c = Vec3::from(g.center.unwrap_or([0.0; 3]));
            let radius = g.radius.unwrap_or(1.0);
            if !(c.is_finite() && radius.is_finite() && radius > 0.0) {
                return Err(bad(
                    path,
                    format!("{at}.radius"),
                    format!("{radius} must be > 0 (and center finite)"),
                ));
            }
            // Uniform on the sphere's surface (Archimedes: z uniform in [-1, 1]).
            Ok(Box::new(move |r| {
                let z = r.range(-1.0, 1.0);
                let phi = r.range(0.0, std::f32::consts::TAU);
                let s = (1.0 - z * z).max(0.0).sqrt();
                c + Vec3::new(s * phi.cos(), z, s * phi.sin()) * radius
            }))
        }
        other => Err(bad(
            path,
            format!("{at}.shape"),
            format!("`{other}` is not one of box, sphere"),
        )),
    }
}
