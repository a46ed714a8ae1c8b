//! What is rendered: meshes placed as objects, materials, lights, camera, ambient.

mod camera;
mod light;
pub mod loaders;
mod material;
mod mesh;

pub use camera::Camera;
pub use light::{Attenuation, Light, LightKind};
pub use material::{
    metal_f0, AlphaMode, Filter, Map, Material, Sampler, Sampling, ShadingModel, UvTransform, Wrap,
};
pub use mesh::{Mesh, Vertex};

use crate::error::{Error, Result};
use crate::gpu_types::*;
use glam::{Mat3, Mat4, Vec3};

/// A mesh placed in the world with a material.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Index into [`Scene::meshes`].
    pub mesh: usize,
    /// Object → world.
    pub transform: Mat4,
    /// Index into [`Scene::materials`].
    pub material: usize,
}

/// Limits that keep one scene within what one device buffer and one `u32` index hold.
pub mod limits {
    /// Most lights in one scene (64 bytes each: 1 GiB of light buffer).
    pub const MAX_LIGHTS: usize = 1 << 24;
    /// Most materials.
    pub const MAX_MATERIALS: usize = 1 << 20;
    /// Most triangles over all meshes.
    pub const MAX_TRIANGLES: usize = 1 << 26;
}

/// The sizes [`Scene::validate_with`] accepts; the defaults are [`limits`]'s.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most lights.
    pub max_lights: usize,
    /// Most materials.
    pub max_materials: usize,
    /// Most triangles over all meshes.
    pub max_triangles: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_lights: limits::MAX_LIGHTS,
            max_materials: limits::MAX_MATERIALS,
            max_triangles: limits::MAX_TRIANGLES,
        }
    }
}

/// A complete scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Shared geometry.
    pub meshes: Vec<Mesh>,
    /// Placed meshes.
    pub objects: Vec<Object>,
    /// Materials referenced by objects.
    pub materials: Vec<Material>,
    /// The lights summed at each pixel.
    pub lights: Vec<Light>,
    /// The camera.
    pub camera: Camera,
    /// I_a, the global ambient intensity (RGB, ≥ 0).
    pub ambient: Vec3,
    /// Linear HDR colour of pixels no geometry covers.
    pub background: Vec3,
    /// Base-colour textures referenced by materials.
    pub textures: Vec<Texture>,
}

/// The images, samplers and texture-array slots through which the G-buffer pass
/// samples a scene's materials: one image per texture and encoding (sRGB for base
/// colour and emission, linear for the rest) at its own size with a full mip chain,
/// one sampler per distinct [`Sampler`], one slot per (image, sampler) in use.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct TextureSlots {
    /// (index into [`Scene::textures`], sRGB) of each image, in first-use order.
    pub images: Vec<(usize, bool)>,
    /// The distinct samplers.
    pub samplers: Vec<Sampler>,
    /// (image, sampler) of each slot.
    pub slots: Vec<(usize, usize)>,
}

impl TextureSlots {
    /// Adds the images, samplers and slots `materials` need that are not yet there.
    pub fn add(&mut self, materials: &[Material]) {
        for m in materials {
            for (map, srgb) in m.maps().into_iter().flatten() {
                let image = index_or_push(&mut self.images, (map.texture, srgb));
                let sampler = index_or_push(&mut self.samplers, map.sampling.sampler);
                index_or_push(&mut self.slots, (image, sampler));
            }
        }
    }

    /// The slot of `map` sampled as `srgb` (or linear), where there is one.
    pub fn slot(&self, map: &Map, srgb: bool) -> Option<u32> {
        let image = self.images.iter().position(|&i| i == (map.texture, srgb))?;
        let sampler = self
            .samplers
            .iter()
            .position(|&s| s == map.sampling.sampler)?;
        let slot = self.slots.iter().position(|&s| s == (image, sampler))?;
        Some(slot as u32)
    }
}

fn index_or_push<T: PartialEq>(list: &mut Vec<T>, value: T) -> usize {
    match list.iter().position(|v| *v == value) {
        Some(i) => i,
        None => {
            list.push(value);
            list.len() - 1
        }
    }
}

/// Largest texture edge in pixels.
pub const MAX_TEXTURE_SIZE: u32 = 4096;

/// An 8-bit sRGB RGBA texture, row 0 at the top (v = 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// For messages.
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// sRGB-encoded RGBA, row-major.
    pub rgba: Vec<u8>,
}

fn check_finite(field: impl Fn() -> String, v: &[f32]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::invalid(field(), format!("{v:?} is not finite")))
    }
}

fn check_range(field: impl Fn() -> String, v: Vec3, lo: f32, hi: f32) -> Result<()> {
    check_finite(&field, &v.to_array())?;
    if v.min_element() < lo || v.max_element() > hi {
        return Err(Error::invalid(
            field(),
            format!("{v} has a channel outside [{lo}, {hi}]"),
        ));
    }
    Ok(())
}

/// `value` of `name` satisfies `ok`, else an error saying it is not in `range`.
fn check_in(
    field: &impl Fn(&str) -> String,
    name: &str,
    value: f32,
    ok: bool,
    range: &str,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::invalid(
            field(name),
            format!("{value} is not in {range}"),
        ))
    }
}

/// A spot light's position and axis.
fn check_cone(field: &impl Fn(&str) -> String, position: Vec3, direction: Vec3) -> Result<()> {
    check_finite(|| field("position"), &position.to_array())?;
    check_direction(|| field("direction"), direction)
}

fn check_direction(field: impl Fn() -> String, v: Vec3) -> Result<()> {
    check_finite(&field, &v.to_array())?;
    if v.length_squared() < 1e-12 {
        return Err(Error::invalid(field(), "a direction cannot be zero"));
    }
    Ok(())
}

/// Checks every material's parameters and texture index (against `texture_count`
/// textures), naming the first offending field.
pub(crate) fn check_materials(materials: &[Material], texture_count: usize) -> Result<()> {
    for (i, m) in materials.iter().enumerate() {
        let f = |name: &str| format!("materials[{i}] ({}).{name}", m.name);
        check_maps(&f, m, texture_count)?;
        check_range(|| f("ambient"), m.ambient, 0.0, 1.0)?;
        check_range(|| f("diffuse"), m.diffuse, 0.0, 1.0)?;
        check_range(|| f("specular"), m.specular, 0.0, 1.0)?;
        check_range(|| f("emission"), m.emission, 0.0, f32::MAX)?;
        if !(m.shininess.is_finite() && m.shininess >= 1.0) {
            return Err(Error::invalid(
                f("shininess"),
                format!("{} is not ≥ 1", m.shininess),
            ));
        }
        let unit_range = |name: &str, v: f32, lo_open: bool| {
            let ok = v.is_finite() && v <= 1.0 && if lo_open { v > 0.0 } else { v >= 0.0 };
            if ok {
                Ok(())
            } else {
                let range = if lo_open { "(0, 1]" } else { "[0, 1]" };
                Err(Error::invalid(f(name), format!("{v} is not in {range}")))
            }
        };
        match m.model {
            ShadingModel::CookTorranceGgx | ShadingModel::CookTorranceBeckmann => {
                unit_range("roughness", m.roughness, true)?
            }
            ShadingModel::Ward => {
                unit_range("roughness", m.roughness, true)?;
                unit_range("roughness_y", m.roughness_y, true)?;
            }
            ShadingModel::Gltf => {
                unit_range("roughness", m.roughness, false)?;
                unit_range("metallic", m.metallic, false)?;
            }
            ShadingModel::Phong | ShadingModel::BlinnPhong | ShadingModel::Lambert => {}
        }
    }
    Ok(())
}

/// Checks a material's maps (texture index, coordinate set, transform) and their
/// factors (normal scale, occlusion strength, opacity, alpha cutoff); `f` names a
/// field.
fn check_maps(f: &dyn Fn(&str) -> String, m: &Material, texture_count: usize) -> Result<()> {
    let names = [
        "texture",
        "metallic_roughness_map",
        "normal_map",
        "occlusion_map",
        "emissive_map",
    ];
    for (name, map) in names.into_iter().zip(m.maps()) {
        let Some((map, _)) = map else { continue };
        if map.texture >= texture_count {
            return Err(Error::invalid(
                f(name),
                format!(
                    "{} is out of range for {} textures",
                    map.texture, texture_count
                ),
            ));
        }
        if map.sampling.tex_coord > 1 {
            return Err(Error::invalid(
                f(name),
                format!(
                    "texture coordinate set {} is not 0 or 1",
                    map.sampling.tex_coord
                ),
            ));
        }
        let t = map.sampling.transform;
        let values = [t.offset[0], t.offset[1], t.rotation, t.scale[0], t.scale[1]];
        check_finite(|| f(&format!("{name}.transform")), &values)?;
    }
    let factors = [m.normal_scale, m.occlusion_strength, m.opacity];
    check_finite(|| f("normal_scale"), &factors)?;
    check_in(
        &f,
        "occlusion_strength",
        m.occlusion_strength,
        (0.0..=1.0).contains(&m.occlusion_strength),
        "[0, 1]",
    )?;
    check_in(
        &f,
        "opacity",
        m.opacity,
        (0.0..=1.0).contains(&m.opacity),
        "[0, 1]",
    )?;
    if let AlphaMode::Mask { cutoff } = m.alpha_mode {
        check_in(
            &f,
            "alpha_mode.cutoff",
            cutoff,
            cutoff.is_finite() && cutoff >= 0.0,
            "[0, ∞)",
        )?;
    }
    Ok(())
}

/// The shader's `MODEL_*` constant of a model.
fn gpu_model(model: ShadingModel) -> u32 {
    match model {
        ShadingModel::Phong => MODEL_PHONG,
        ShadingModel::BlinnPhong => MODEL_BLINN_PHONG,
        ShadingModel::Lambert => MODEL_LAMBERT,
        ShadingModel::CookTorranceGgx => MODEL_COOK_TORRANCE_GGX,
        ShadingModel::CookTorranceBeckmann => MODEL_COOK_TORRANCE_BECKMANN,
        ShadingModel::Ward => MODEL_WARD,
        ShadingModel::Gltf => MODEL_GLTF,
    }
}

/// Checks a light count against [`limits::MAX_LIGHTS`].
pub(crate) fn check_lights_count(count: usize) -> Result<()> {
    if count > limits::MAX_LIGHTS {
        return Err(Error::invalid(
            "lights",
            format!("{count} lights exceed the limit of {}", limits::MAX_LIGHTS),
        ));
    }
    Ok(())
}

/// Checks a material count: at least one, at most [`limits::MAX_MATERIALS`].
pub(crate) fn check_material_count(count: usize) -> Result<()> {
    if count == 0 || count > limits::MAX_MATERIALS {
        return Err(Error::invalid(
            "materials",
            format!("need 1..={} materials, got {count}", limits::MAX_MATERIALS),
        ));
    }
    Ok(())
}

/// Checks every light's parameters, naming the first offending field.
pub(crate) fn check_lights(lights: &[Light]) -> Result<()> {
    for (i, l) in lights.iter().enumerate() {
        let f = |name: &str| format!("lights[{i}].{name}");
        check_range(|| f("intensity"), l.intensity, 0.0, f32::MAX)?;
        check_light_kind(&f, &l.kind)?;
        check_attenuation(&f, &l.attenuation)?;
    }
    Ok(())
}

/// Checks what each kind of light has of its own: position, direction, cone.
fn check_light_kind(f: &impl Fn(&str) -> String, kind: &LightKind) -> Result<()> {
    match *kind {
        LightKind::Point { position } => {
            check_finite(|| f("position"), &position.to_array())?;
        }
        LightKind::Directional { direction } => check_direction(|| f("direction"), direction)?,
        LightKind::Spot {
            position,
            direction,
            cutoff_degrees,
            exponent,
        } => {
            check_cone(f, position, direction)?;
            check_in(
                f,
                "cutoff_degrees",
                cutoff_degrees,
                cutoff_degrees > 0.0 && cutoff_degrees <= 90.0,
                "(0, 90]",
            )?;
            check_in(
                f,
                "exponent",
                exponent,
                exponent.is_finite() && exponent >= 0.0,
                "[0, ∞)",
            )?;
        }
        LightKind::SpotSmooth {
            position,
            direction,
            inner_degrees,
            outer_degrees,
        } => {
            check_cone(f, position, direction)?;
            check_in(
                f,
                "outer_degrees",
                outer_degrees,
                outer_degrees > 0.0 && outer_degrees <= 90.0,
                "(0, 90]",
            )?;
            let inner_ok = inner_degrees >= 0.0 && inner_degrees < outer_degrees;
            check_in(
                f,
                "inner_degrees",
                inner_degrees,
                inner_ok,
                &format!("[0, outer_degrees = {outer_degrees})"),
            )?;
        }
    }
    Ok(())
}

/// Checks a light's attenuation: positive radii, and a finite att at r = 0.
fn check_attenuation(f: &impl Fn(&str) -> String, attenuation: &Attenuation) -> Result<()> {
    match *attenuation {
        Attenuation::None => {}
        Attenuation::InverseSquare { r_min } => {
            if !(r_min.is_finite() && r_min > 0.0) {
                return Err(Error::invalid(
                    f("attenuation.r_min"),
                    format!("{r_min} is not > 0"),
                ));
            }
        }
        Attenuation::Windowed { r_min, range } => {
            for (name, v) in [("r_min", r_min), ("range", range)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::invalid(
                        f(&format!("attenuation.{name}")),
                        format!("{v} is not > 0"),
                    ));
                }
            }
        }
        Attenuation::Polynomial { a1, a2, a3 } => {
            check_range(|| f("attenuation"), Vec3::new(a1, a2, a3), 0.0, f32::MAX)?;
            if a1 <= 0.0 {
                return Err(Error::invalid(
                    f("attenuation.a1"),
                    format!("{a1} is not > 0 (att would be infinite at r = 0)"),
                ));
            }
        }
    }
    Ok(())
}

/// Checks the camera: finite placement, a non-degenerate view, fov and clip planes.
pub(crate) fn check_camera(camera: &Camera) -> Result<()> {
    let c = camera;
    let f = |name: &str| format!("camera.{name}");
    check_finite(|| f("position"), &c.position.to_array())?;
    check_finite(|| f("target"), &c.target.to_array())?;
    check_direction(|| f("up"), c.up)?;
    let forward = c.target - c.position;
    check_direction(|| f("target"), forward)?;
    if forward.normalize().cross(c.up.normalize()).length() < 1e-4 {
        return Err(Error::invalid(f("up"), "parallel to the view direction"));
    }
    if !(c.fov_y_degrees > 0.0 && c.fov_y_degrees < 180.0) {
        return Err(Error::invalid(
            f("fov_y_degrees"),
            format!("{} is not in (0, 180)", c.fov_y_degrees),
        ));
    }
    if let Some(h) = c.orthographic {
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::invalid(
                f("orthographic"),
                format!("half-height {h} is not > 0"),
            ));
        }
    }
    if !(c.near > 0.0 && c.far > c.near && c.far.is_finite()) {
        return Err(Error::invalid(
            f("near"),
            format!("need 0 < near ({}) < far ({})", c.near, c.far),
        ));
    }
    Ok(())
}

impl Scene {
    /// Checks every value against the ranges the lighting model gives it meaning in,
    /// naming the first offending field.
    ///
    /// ```
    /// use lightsum::Scene;
    /// let mut scene = Scene::single_sphere();
    /// assert!(scene.validate().is_ok());
    /// scene.lights[0].intensity.x = f32::NAN;
    /// let e = scene.validate().unwrap_err();
    /// assert!(e.is_input_error());
    /// assert!(e.to_string().contains("lights[0].intensity"), "{e}");
    /// ```
    pub fn validate(&self) -> Result<()> {
        self.validate_with(&Limits::default())
    }

    /// [`Scene::validate`] with other size limits.
    pub fn validate_with(&self, limits: &Limits) -> Result<()> {
        self.check_sizes(limits)?;
        self.check_meshes()?;
        self.check_objects()?;
        self.check_textures()?;
        check_materials(&self.materials, self.textures.len())?;
        check_lights(&self.lights)?;
        check_camera(&self.camera)?;
        check_range(|| "ambient".into(), self.ambient, 0.0, f32::MAX)?;
        check_range(|| "background".into(), self.background, 0.0, f32::MAX)?;
        Ok(())
    }

    /// The light, material and triangle counts against `limits`.
    fn check_sizes(&self, limits: &Limits) -> Result<()> {
        if self.lights.len() > limits.max_lights {
            return Err(Error::invalid(
                "lights",
                format!(
                    "{} lights exceed the limit of {}",
                    self.lights.len(),
                    limits.max_lights
                ),
            ));
        }
        if self.materials.is_empty() || self.materials.len() > limits.max_materials {
            return Err(Error::invalid(
                "materials",
                format!(
                    "need 1..={} materials, got {}",
                    limits.max_materials,
                    self.materials.len()
                ),
            ));
        }
        let triangles: usize = self.meshes.iter().map(Mesh::triangle_count).sum();
        if triangles > limits.max_triangles {
            return Err(Error::invalid(
                "meshes",
                format!(
                    "{triangles} triangles exceed the limit of {}",
                    limits.max_triangles
                ),
            ));
        }
        Ok(())
    }

    /// Every mesh's indices (whole triangles, in range) and vertices (finite, with
    /// non-zero normals).
    fn check_meshes(&self) -> Result<()> {
        for (i, m) in self.meshes.iter().enumerate() {
            if m.indices.len() % 3 != 0 {
                return Err(Error::invalid(
                    format!("meshes[{i}] ({}).indices", m.name),
                    format!("{} indices is not a multiple of 3", m.indices.len()),
                ));
            }
            if let Some(bad) = m
                .indices
                .iter()
                .find(|&&ix| ix as usize >= m.vertices.len())
            {
                return Err(Error::invalid(
                    format!("meshes[{i}] ({}).indices", m.name),
                    format!(
                        "index {bad} is out of range for {} vertices",
                        m.vertices.len()
                    ),
                ));
            }
            for (j, v) in m.vertices.iter().enumerate() {
                check_finite(
                    || format!("meshes[{i}].vertices[{j}].position"),
                    &v.position.to_array(),
                )?;
                check_direction(|| format!("meshes[{i}].vertices[{j}].normal"), v.normal)?;
                check_finite(
                    || format!("meshes[{i}].vertices[{j}].tangent"),
                    &v.tangent.to_array(),
                )?;
            }
        }
        Ok(())
    }

    /// Every object's mesh and material index, and its transform (finite, not
    /// singular).
    fn check_objects(&self) -> Result<()> {
        for (i, o) in self.objects.iter().enumerate() {
            if o.mesh >= self.meshes.len() {
                return Err(Error::invalid(
                    format!("objects[{i}].mesh"),
                    format!(
                        "{} is out of range for {} meshes",
                        o.mesh,
                        self.meshes.len()
                    ),
                ));
            }
            if o.material >= self.materials.len() {
                return Err(Error::invalid(
                    format!("objects[{i}].material"),
                    format!(
                        "{} is out of range for {} materials",
                        o.material,
                        self.materials.len()
                    ),
                ));
            }
            check_finite(
                || format!("objects[{i}].transform"),
                &o.transform.to_cols_array(),
            )?;
            if Mat3::from_mat4(o.transform).determinant().abs() < 1e-12 {
                return Err(Error::invalid(
                    format!("objects[{i}].transform"),
                    "the transform is singular (zero scale)",
                ));
            }
        }
        Ok(())
    }

    /// Every texture's size, and that its pixels fill it.
    fn check_textures(&self) -> Result<()> {
        for (i, t) in self.textures.iter().enumerate() {
            let f = format!("textures[{i}] ({})", t.name);
            if t.width == 0
                || t.height == 0
                || t.width > MAX_TEXTURE_SIZE
                || t.height > MAX_TEXTURE_SIZE
            {
                return Err(Error::invalid(
                    f,
                    format!(
                        "{}x{} is outside 1..={MAX_TEXTURE_SIZE} per side",
                        t.width, t.height
                    ),
                ));
            }
            if t.rgba.len() != (t.width as usize) * (t.height as usize) * 4 {
                return Err(Error::invalid(
                    f,
                    format!("{} bytes for {}x{} RGBA", t.rgba.len(), t.width, t.height),
                ));
            }
        }
        Ok(())
    }

    /// Lights as the shader reads them (unit directions, cos θ_L, culling ranges from
    /// `range`). Without culling, all lights are "global" and sorted by kind. With
    /// culling, the global lights (directional, and those whose range is infinite) come
    /// first, sorted by kind, then the culled point, spot and smooth-spot lights.
    pub(crate) fn gpu_lights(&self, cull: bool, range: impl Fn(&Light) -> f32) -> GpuLights {
        let lights: Vec<GpuLight> = self
            .lights
            .iter()
            .map(|l| GpuLight {
                range: range(l),
                ..gpu_light(l)
            })
            .collect();
        let culled = |l: &GpuLight| cull && l.kind != LIGHT_DIRECTIONAL && l.range.is_finite();
        // Global lights keep their order within a kind. Culled kinds are 0 (point),
        // 2 (spot), 3 (smooth spot), their order that of the list segments; within a
        // kind, culled lights go in Morton order of their position, so that lights
        // near each other in space are near each other in memory and in a culling
        // pass's SIMD batch: neighbouring lanes then bin into similar cells, and the
        // cells' lists read the light buffer with fewer cache misses; and the far
        // field's trees are built over this order.
        let (lo, hi) = lights.iter().filter(|l| culled(l)).fold(
            (Vec3::INFINITY, Vec3::NEG_INFINITY),
            |(lo, hi), l| {
                let p = Vec3::from_array(l.position);
                (lo.min(p), hi.max(p))
            },
        );
        // One scale for all three axes, so that a Morton cell is a cube: the light
        // trees (tree.glsl) group consecutive lights, and flat scenes would give
        // clusters as wide as the scene otherwise.
        let scale = Vec3::splat(1023.0 / (hi - lo).max_element().max(1e-30));
        // Sorted as indices (a stable sort), so that the order is known too.
        let mut order: Vec<u32> = (0..lights.len() as u32).collect();
        order.sort_by_cached_key(|&i| {
            let l = &lights[i as usize];
            let key = if culled(l) {
                let q = ((Vec3::from_array(l.position) - lo) * scale)
                    .clamp(Vec3::ZERO, Vec3::splat(1023.0));
                morton3(q.x as u32, q.y as u32, q.z as u32)
            } else {
                0
            };
            (culled(l), l.kind, key)
        });
        let lights: Vec<GpuLight> = order.iter().map(|&i| lights[i as usize]).collect();
        let global = lights.partition_point(|l| !culled(l));
        let (head, tail) = lights.split_at(global);
        let mut kind_end = [0u32; 4];
        for (k, end) in kind_end.iter_mut().enumerate() {
            *end = head.partition_point(|l| l.kind <= k as u32) as u32;
        }
        let g = global as u32;
        let culled_end = [
            g + tail.partition_point(|l| l.kind == LIGHT_POINT) as u32,
            g + tail.partition_point(|l| l.kind <= LIGHT_SPOT) as u32,
            g + tail.len() as u32,
        ];
        // A windowed light whose culling range reaches its window's end adds nothing
        // beyond it.
        let far_field_zero = tail
            .iter()
            .all(|l| l.inv_range > 0.0 && l.range * l.inv_range >= 1.0);
        GpuLights {
            lights,
            order,
            kind_end,
            culled_end,
            far_field_zero,
        }
    }

    /// Whether some object's surface needs the G-buffer's tangent or albedo: its
    /// material reads the tangent frame or has a base-colour texture, or its mesh has
    /// a vertex colour other than white. Frames of a scene that needs neither, and
    /// that do not read the G-buffer back, leave both attachments out (drawn "lean",
    /// see [`crate::Renderer::draw`]).
    pub fn needs_tangent_or_albedo(&self) -> bool {
        self.materials_need_tangent_or_albedo()
            || self.objects.iter().any(|o| !self.meshes[o.mesh].is_white())
    }

    /// [`Scene::needs_tangent_or_albedo`] for the materials alone.
    pub(crate) fn materials_need_tangent_or_albedo(&self) -> bool {
        self.objects.iter().any(|o| {
            let m = &self.materials[o.material];
            m.samples_textures() || m.model.reads_tangent_frame()
        })
    }

    /// Bit `MODEL_*` set for every model the scene's materials use.
    pub(crate) fn used_models_mask(&self) -> u32 {
        self.materials
            .iter()
            .fold(0, |mask, m| mask | 1 << gpu_model(m.model))
    }

    /// Materials as the shader reads them.
    pub(crate) fn gpu_materials(&self) -> Vec<GpuMaterial> {
        self.materials
            .iter()
            .map(|m| GpuMaterial {
                emission: m.emission.to_array(),
                model: gpu_model(m.model),
                ambient: m.ambient.to_array(),
                shininess: m.shininess,
                diffuse: m.diffuse.to_array(),
                roughness: m.roughness,
                specular: m.specular.to_array(),
                roughness_y: m.roughness_y,
                metallic: m.metallic,
                _pad: [0; 3],
            })
            .collect()
    }

    /// Materials' maps as the G-buffer fragment shader reads them, with the slots of
    /// `slots` (which must hold every map of the materials, [`TextureSlots::add`]).
    pub(crate) fn gpu_surface_materials(
        materials: &[Material],
        slots: &TextureSlots,
    ) -> Vec<GpuSurfaceMaterial> {
        materials
            .iter()
            .map(|m| {
                // In MAP_BASE_COLOR, …, MAP_EMISSIVE order.
                const _: () = assert!(MAP_BASE_COLOR == 0 && MAP_METALLIC_ROUGHNESS == 1);
                const _: () = assert!(MAP_NORMAL == 2 && MAP_OCCLUSION == 3 && MAP_EMISSIVE == 4);
                let maps = m.maps().map(|map| match map {
                    None => GpuMapRef {
                        slot: NO_TEXTURE,
                        ..Default::default()
                    },
                    Some((map, srgb)) => {
                        let [row0, row1] = map.sampling.transform.rows();
                        GpuMapRef {
                            row0,
                            slot: slots.slot(&map, srgb).expect("every map has a slot"),
                            row1,
                            tex_coord: map.sampling.tex_coord,
                        }
                    }
                });
                let (alpha_mode, alpha_cutoff) = match m.alpha_mode {
                    AlphaMode::Opaque => (ALPHA_OPAQUE, 0.0),
                    AlphaMode::Mask { cutoff } => (ALPHA_MASK, cutoff),
                    AlphaMode::Blend => (ALPHA_BLEND, 0.0),
                };
                GpuSurfaceMaterial {
                    maps,
                    roughness: m.roughness,
                    metallic: m.metallic,
                    normal_scale: m.normal_scale,
                    occlusion_strength: m.occlusion_strength,
                    opacity: m.opacity,
                    alpha_cutoff,
                    alpha_mode,
                    _pad: 0,
                }
            })
            .collect()
    }

    /// Objects as the vertex shader reads them.
    pub(crate) fn gpu_objects(&self) -> Vec<GpuObject> {
        self.gpu_objects_with(&self.materials)
    }

    /// [`Scene::gpu_objects`] with `materials` in place of the scene's (which give
    /// each object its texture layer).
    pub(crate) fn gpu_objects_with(&self, materials: &[Material]) -> Vec<GpuObject> {
        self.objects
            .iter()
            .map(|o| {
                let normal = Mat4::from_mat3(Mat3::from_mat4(o.transform).inverse().transpose());
                GpuObject {
                    model: o.transform.to_cols_array_2d(),
                    normal_matrix: normal.to_cols_array_2d(),
                    material: o.material as u32,
                    texture: materials[o.material]
                        .texture
                        .map_or(NO_TEXTURE, |t| t as u32),
                    _pad: [0; 2],
                }
            })
            .collect()
    }
}

fn gpu_light(l: &Light) -> GpuLight {
    // att(d) = 1 / (a1 + a2·d + a3·max(d, r_min)²) holds every form.
    let (a1, a2, a3, r_min) = match l.attenuation {
        Attenuation::None => (1.0, 0.0, 0.0, 0.0),
        Attenuation::InverseSquare { r_min } | Attenuation::Windowed { r_min, .. } => {
            (0.0, 0.0, 1.0, r_min)
        }
        Attenuation::Polynomial { a1, a2, a3 } => (a1, a2, a3, 0.0),
    };
    let inv_range = match l.attenuation {
        Attenuation::Windowed { range, .. } => 1.0 / range,
        _ => 0.0,
    };
    let mut g = GpuLight {
        intensity: l.intensity.to_array(),
        inv_range,
        r_min,
        a1,
        a2,
        a3,
        ..Default::default()
    };
    match l.kind {
        LightKind::Point { position } => {
            g.kind = LIGHT_POINT;
            g.position = position.to_array();
        }
        LightKind::Directional { direction } => {
            g.kind = LIGHT_DIRECTIONAL;
            g.direction = direction.normalize().to_array();
        }
        LightKind::Spot {
            position,
            direction,
            cutoff_degrees,
            exponent,
        } => {
            g.kind = LIGHT_SPOT;
            g.position = position.to_array();
            g.direction = direction.normalize().to_array();
            g.cos_cutoff = cutoff_degrees.to_radians().cos();
            g.spot_exponent = exponent;
        }
        LightKind::SpotSmooth {
            position,
            direction,
            inner_degrees,
            outer_degrees,
        } => {
            g.kind = LIGHT_SPOT_SMOOTH;
            g.position = position.to_array();
            g.direction = direction.normalize().to_array();
            g.cos_cutoff = outer_degrees.to_radians().cos();
            g.cos_inner = inner_degrees.to_radians().cos();
        }
    }
    g
}

/// The light buffer as the shade pass reads it: sorted by kind (point, directional,
/// spot, smooth spot), so that each kind has a branch-free loop of its own.
#[derive(Clone, Debug, Default)]
pub(crate) struct GpuLights {
    /// Lights sorted by kind.
    pub lights: Vec<GpuLight>,
    /// The scene's index of each of `lights`.
    pub order: Vec<u32>,
    /// One past the last global light of each kind (`kind_end[3]`: first culled light).
    pub kind_end: [u32; 4],
    /// One past the last culled point, spot and smooth-spot light.
    pub culled_end: [u32; 3],
    /// No culled light reaches past its culling range (each is windowed and its
    /// window ends within it), so the far field of tiled and clustered is zero.
    pub far_field_zero: bool,
}

/// A small, fixed pseudo-random sequence (SplitMix64), so that a seed gives the
/// same scene on every platform and crate version.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A sequence from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
}

/// A fully saturated colour of the given hue in [0, 1), linear RGB.
pub fn hue(h: f32) -> Vec3 {
    let h = h.rem_euclid(1.0) * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    match h as u32 {
        0 => Vec3::new(1.0, x, 0.0),
        1 => Vec3::new(x, 1.0, 0.0),
        2 => Vec3::new(0.0, 1.0, x),
        3 => Vec3::new(0.0, x, 1.0),
        4 => Vec3::new(x, 0.0, 1.0),
        _ => Vec3::new(1.0, 0.0, x),
    }
}

mod default_scene;
pub use default_scene::BUILTIN_SCENES;

/// Interleaves the low 10 bits of x, y and z (x lowest): the Morton code of a cell of
/// a 1024³ grid.
fn morton3(x: u32, y: u32, z: u32) -> u32 {
    fn spread(v: u32) -> u32 {
        let mut v = v & 0x3ff;
        v = (v | (v << 16)) & 0x0300_00ff;
        v = (v | (v << 8)) & 0x0300_f00f;
        v = (v | (v << 4)) & 0x030c_30c3;
        (v | (v << 2)) & 0x0924_9249
    }
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}
