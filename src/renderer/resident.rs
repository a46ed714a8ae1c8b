//! The scene on the device: geometry, objects, textures, materials and lights, the
//! host copy they were made from, and the updates that rewrite them in place.

use super::settings::{CullMode, Culling};
use crate::error::{Error, Result};
use crate::gpu::bind::{Sampled, Texels};
use crate::gpu::buffer::DynamicBuffer;
use crate::gpu::{Buffer, Context, Image, ImageDesc};
use crate::gpu_types::{GpuLight, GpuTreeInfo, GpuVertex, MAX_TEXTURES};
use crate::passes::gbuffer::{self, Draw, GbufferBindings, GbufferLayout, GbufferScene};
use crate::passes::tree::{self, TreeBuffers};
use crate::scene::{Material, Scene, TextureSlots};
use ash::vk;

/// The scene on the device, and the host copy it was made from.
pub struct Resident {
    pub scene: Scene,
    vertices: Buffer,
    indices: Buffer,
    objects: Buffer,
    materials: DynamicBuffer,
    lights: DynamicBuffer,
    /// The materials' textures (`slots.images`), a white texel first (what unused
    /// entries of the image array hold).
    textures: Vec<Image>,
    /// The samplers of `slots.samplers`, one for the white texel first.
    samplers: Vec<vk::Sampler>,
    /// Which textures and samplers the arrays' entries hold.
    slots: TextureSlots,
    /// The materials' maps as the G-buffer fragment shader reads them.
    surface_materials: Buffer,
    draws: Vec<Draw>,
    /// `scene.materials` changed since they were written.
    materials_stale: bool,
    /// The (culling, ε, ε of the lights that reach everywhere) the light buffer was
    /// written for; `None` once `scene.lights` changed.
    lights_written: Option<(bool, u32, u32)>,
    /// One past the last global light of each kind in `lights` (sorted by kind).
    pub kind_end: [u32; 4],
    /// One past the last culled point, spot and smooth-spot light.
    pub culled_end: [u32; 3],
    /// Every drawn vertex's colour is white.
    white_vertices: bool,
    /// No culled light reaches past its culling range (see `GpuLights`).
    pub far_field_zero: bool,
    /// The light trees, once a frame needed them.
    tree: Option<TreeBuffers>,
    /// The trees were built from the lights as written.
    tree_built: bool,
}

/// The scene's geometry as the G-buffer pass draws it.
struct Geometry {
    vertices: Vec<GpuVertex>,
    indices: Vec<u32>,
    draws: Vec<Draw>,
    white: bool,
}

impl Geometry {
    /// Every mesh in one vertex and one index buffer, and a draw per object.
    fn of(scene: &Scene) -> Self {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        // Per mesh: its index range, its box where closed and wound outward, and
        // whether its vertices are all white.
        let mut meshes = Vec::with_capacity(scene.meshes.len());
        for mesh in &scene.meshes {
            meshes.push((
                (
                    indices.len() as u32,
                    mesh.indices.len() as u32,
                    vertices.len() as i32,
                ),
                mesh.bounds().filter(|_| mesh.is_closed_outward()),
                mesh.is_white(),
            ));
            vertices.extend(mesh.vertices.iter().map(|v| GpuVertex {
                position: v.position.to_array(),
                normal: v.normal.to_array(),
                tangent: v.tangent.to_array(),
                uv: v.uv.to_array(),
                color: v.color.to_array(),
                uv1: v.uv1.to_array(),
            }));
            indices.extend_from_slice(&mesh.indices);
        }
        let draws = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let ((first_index, index_count, vertex_offset), closed, _) = meshes[o.mesh];
                let material = &scene.materials[o.material];
                Draw {
                    first_index,
                    index_count,
                    vertex_offset,
                    object: i as u32,
                    textured: material.samples_textures(),
                    single_sided: single_sided(material, o.transform),
                    closed_bounds: closed.and_then(|b| gbuffer::world_box(b, o.transform)),
                }
            })
            .filter(|d| d.index_count > 0)
            .collect();
        let white = scene.objects.iter().all(|o| meshes[o.mesh].2);
        Self {
            vertices,
            indices,
            draws,
            white,
        }
    }
}

impl Resident {
    /// Uploads all of `scene`; the lights are written on the first draw, when the
    /// culling settings are known. On failure frees what it made.
    pub fn upload(ctx: &Context, scene: Scene) -> Result<Self> {
        let geometry = Geometry::of(&scene);
        let objects = scene.gpu_objects();
        let [vertices, indices, objects] = ctx.create_buffers_with_data([
            (
                "scene.vertices",
                bytemuck::cast_slice(&geometry.vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            ),
            (
                "scene.indices",
                bytemuck::cast_slice(&geometry.indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
            ),
            (
                "scene.objects",
                bytemuck::cast_slice(&objects),
                vk::BufferUsageFlags::STORAGE_BUFFER,
            ),
        ])?;
        let rest = Self::upload_dynamic(ctx, &scene).and_then(|(lights, materials)| {
            let mut t = Textures::default();
            match t
                .white(ctx)
                .and_then(|()| t.add(ctx, &scene, &scene.materials))
            {
                Ok(surface_materials) => Ok((lights, materials, t, surface_materials)),
                Err(e) => {
                    t.destroy(ctx);
                    ctx.destroy_dynamic_buffer(lights);
                    ctx.destroy_dynamic_buffer(materials);
                    Err(e)
                }
            }
        });
        let (lights, materials, textures, surface_materials) = match rest {
            Ok(r) => r,
            Err(e) => {
                for b in [vertices, indices, objects] {
                    ctx.destroy_buffer(b);
                }
                return Err(e);
            }
        };
        Ok(Self {
            scene,
            vertices,
            indices,
            objects,
            materials,
            lights,
            textures: textures.images,
            samplers: textures.samplers,
            slots: textures.slots,
            surface_materials,
            draws: geometry.draws,
            materials_stale: false,
            lights_written: None,
            kind_end: [0; 4],
            culled_end: [0; 3],
            white_vertices: geometry.white,
            far_field_zero: true,
            tree: None,
            tree_built: false,
        })
    }

    /// The light buffer (zeroed) and the material buffer, read as storage buffers and
    /// as texel buffers where lanes read different ones.
    fn upload_dynamic(ctx: &Context, scene: &Scene) -> Result<(DynamicBuffer, DynamicBuffer)> {
        let texels =
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let light_bytes = scene.lights.len() * std::mem::size_of::<GpuLight>();
        let lights = ctx.create_dynamic_buffer(&vec![0; light_bytes], texels, "scene.lights")?;
        match ctx.create_dynamic_buffer(&material_bytes(scene), texels, "scene.materials") {
            Ok(m) => Ok((lights, m)),
            Err(e) => {
                ctx.destroy_dynamic_buffer(lights);
                Err(e)
            }
        }
    }

    /// The texture array as the G-buffer pass binds it: every slot's image and
    /// sampler, the rest of the [`MAX_TEXTURES`] entries the white texel.
    pub fn texture_array(&self) -> Vec<Sampled<'_>> {
        let mut out: Vec<Sampled<'_>> = self
            .slots
            .slots
            .iter()
            .map(|&(image, sampler)| Sampled {
                image: &self.textures[image + 1],
                sampler: self.samplers[sampler + 1],
            })
            .collect();
        let white = Sampled {
            image: &self.textures[0],
            sampler: self.samplers[0],
        };
        out.resize(MAX_TEXTURES, white);
        out
    }

    /// Bytes of device memory the materials' textures take, mip chains included.
    pub fn texture_bytes(&self) -> u64 {
        self.textures[1..].iter().map(|t| t.desc.bytes(4)).sum()
    }

    /// Whether a frame that does not read the G-buffer back may draw it lean
    /// (`gbuffer.rs`): [`Scene::needs_tangent_or_albedo`] is false (the vertex
    /// colours checked once, at upload).
    pub fn lean(&self) -> bool {
        self.white_vertices && !self.scene.materials_need_tangent_or_albedo()
    }

    /// The G-buffer layout of a frame (`docs/gbuffer.md`): lean where it may be
    /// ([`Resident::lean`]) and `read_gbuffer` is false; else full, with the pbr
    /// (emissive) attachment where an object's material has a metallic-roughness
    /// (emissive) map.
    pub fn gbuffer_layout(&self, read_gbuffer: bool) -> GbufferLayout {
        if !read_gbuffer && self.lean() {
            return GbufferLayout::LEAN;
        }
        let any = |f: fn(&Material) -> bool| {
            let s = &self.scene;
            s.objects.iter().any(|o| f(&s.materials[o.material]))
        };
        GbufferLayout {
            lean: false,
            pbr: any(|m| m.metallic_roughness_map.is_some()),
            emissive: any(|m| m.emissive_map.is_some()),
        }
    }

    /// The lights, as texels.
    pub fn light_texels(&self) -> Texels<'_> {
        texels(&self.lights)
    }

    /// The materials, as texels.
    pub fn material_texels(&self) -> Texels<'_> {
        texels(&self.materials)
    }

    /// What the G-buffer pass draws, with the texture array `textures`
    /// ([`Resident::texture_array`]).
    pub fn gbuffer_scene<'a>(&'a self, textures: &'a [Sampled<'a>]) -> GbufferScene<'a> {
        GbufferScene {
            vertices: &self.vertices,
            indices: &self.indices,
            bindings: GbufferBindings {
                objects: &self.objects,
                textures,
                surface_materials: &self.surface_materials,
            },
            draws: &self.draws,
            camera: &self.scene.camera,
        }
    }

    /// Marks the lights as changed (written again on the next draw).
    pub fn lights_changed(&mut self) {
        self.lights_written = None;
    }

    /// Writes lights and materials that changed (or whose layout culling, `cull`,
    /// and the cut-offs of `culling` change) into their buffers.
    pub fn write_updates(&mut self, ctx: &Context, cull: bool, culling: &Culling) -> Result<()> {
        // What the ranges depend on (Culling::epsilon_for).
        let key = (
            cull,
            culling.epsilon.to_bits(),
            culling.unbounded_epsilon().to_bits(),
        );
        if self.lights_written != Some(key) {
            let gpu = self.scene.gpu_lights(cull, |l| culling.cull_range(l));
            ctx.write_dynamic_buffer(&mut self.lights, bytemuck::cast_slice(&gpu.lights))?;
            self.kind_end = gpu.kind_end;
            self.culled_end = gpu.culled_end;
            self.far_field_zero = gpu.far_field_zero;
            self.lights_written = Some(key);
            self.tree_built = false;
        }
        if self.materials_stale {
            ctx.write_dynamic_buffer(&mut self.materials, &material_bytes(&self.scene))?;
            self.materials_stale = false;
        }
        Ok(())
    }

    /// The shade pass's specialization constants for the scene: the models its
    /// materials use, the kinds of global lights and of culled lists it has, whether
    /// it culls (see `shade.comp`), whether a light's term returns early where it is
    /// zero (`early_out`: on GPUs, not on CPU devices, `lighting.glsl`'s `EARLY_OUT`),
    /// and the G-buffer's layout (lean; the pbr and emissive attachments).
    pub fn shade_constants(
        &self,
        mode: CullMode,
        layout: GbufferLayout,
        early_out: bool,
    ) -> [u32; 8] {
        let e = self.kind_end;
        let global = nonzero_bits(&[e[0], e[1] - e[0], e[2] - e[1], e[3] - e[2]]);
        let lists = if mode.lists() { self.culled_kinds() } else { 0 };
        [
            self.scene.used_models_mask(),
            global,
            lists,
            mode.constant(),
            u32::from(early_out),
            u32::from(layout.lean),
            u32::from(layout.pbr),
            u32::from(layout.emissive),
        ]
    }

    /// Replaces the materials; every object's material index must stay in range and
    /// every texture index must name an uploaded texture. The object buffer holds
    /// each object's texture layer and the draws choose their pipeline by it: a
    /// change of texture rewrites both, allocated before anything changes so that a
    /// failure leaves the scene as it was.
    pub fn update_materials(&mut self, ctx: &Context, materials: &[Material]) -> Result<()> {
        crate::scene::check_material_count(materials.len())?;
        crate::scene::check_materials(materials, self.scene.textures.len())?;
        if let Some((i, o)) = self
            .scene
            .objects
            .iter()
            .enumerate()
            .find(|(_, o)| o.material >= materials.len())
        {
            return Err(Error::invalid(
                format!("objects[{i}].material"),
                format!(
                    "{} is out of range for the {} new materials",
                    o.material,
                    materials.len()
                ),
            ));
        }
        let retextured = self
            .scene
            .objects
            .iter()
            .any(|o| materials[o.material].texture != self.scene.materials[o.material].texture);
        let rewritten = if retextured {
            let objects = self.scene.gpu_objects_with(materials);
            let [buffer] = ctx.create_buffers_with_data([(
                "scene.objects",
                bytemuck::cast_slice(&objects),
                vk::BufferUsageFlags::STORAGE_BUFFER,
            )])?;
            Some(buffer)
        } else {
            None
        };
        // The maps: images and samplers not yet on the device, then the buffer.
        let mut t = Textures {
            images: Vec::new(),
            samplers: Vec::new(),
            slots: self.slots.clone(),
        };
        let surface_materials = match t.add(ctx, &self.scene, materials) {
            Ok(b) => b,
            Err(e) => {
                t.destroy(ctx);
                if let Some(b) = rewritten {
                    ctx.destroy_buffer(b);
                }
                return Err(e);
            }
        };
        self.textures.append(&mut t.images);
        self.samplers.append(&mut t.samplers);
        self.slots = t.slots;
        ctx.destroy_buffer(std::mem::replace(
            &mut self.surface_materials,
            surface_materials,
        ));
        self.scene.materials.clear();
        self.scene.materials.extend_from_slice(materials);
        self.materials_stale = true;
        if let Some(buffer) = rewritten {
            ctx.destroy_buffer(std::mem::replace(&mut self.objects, buffer));
        }
        for d in &mut self.draws {
            let o = &self.scene.objects[d.object as usize];
            let m = &self.scene.materials[o.material];
            d.textured = m.samples_textures();
            d.single_sided = single_sided(m, o.transform);
        }
        Ok(())
    }

    /// Lights that culling lists (points, spots, smooth spots after the global ones).
    pub fn culled_lights(&self) -> u32 {
        self.culled_end[2] - self.kind_end[3]
    }

    /// Bit k set where culled kind k (point, spot, smooth spot) has lights: the kinds
    /// with a light tree, and the list segments a culled frame fills.
    pub fn culled_kinds(&self) -> u32 {
        let (e, c) = (self.kind_end, self.culled_end);
        nonzero_bits(&[c[0] - e[3], c[1] - c[0], c[2] - c[1]])
    }

    /// Where each culled kind's lights and tree nodes are.
    pub fn tree_info(&self) -> GpuTreeInfo {
        let (e, c) = (self.kind_end, self.culled_end);
        tree::tree_info([e[3], c[0], c[1], c[2]])
    }

    /// Makes the tree buffers hold the trees of the lights as written; true when the
    /// trees must be built (again) before the next cut.
    pub fn prepare_tree(&mut self, ctx: &Context) -> Result<bool> {
        let info = self.tree_info();
        let nodes = tree::node_count(&info);
        if !self.tree.as_ref().is_some_and(|t| t.holds(nodes)) {
            let fresh = TreeBuffers::new(ctx, nodes + nodes / 2)?;
            if let Some(old) = self.tree.replace(fresh) {
                old.destroy(ctx);
            }
            self.tree_built = false;
        }
        let t = self.tree.as_mut().expect("made above");
        t.write_info(&info);
        Ok(!self.tree_built)
    }

    /// Records that a frame built the trees of the lights as written.
    pub fn tree_is_built(&mut self) {
        self.tree_built = true;
    }

    /// The tree buffers ([`Resident::prepare_tree`] made them).
    pub fn tree(&self) -> &TreeBuffers {
        self.tree.as_ref().expect("prepared")
    }

    /// Frees everything.
    pub fn destroy(self, ctx: &Context) {
        if let Some(t) = self.tree {
            t.destroy(ctx);
        }
        for buffer in [self.vertices, self.indices, self.objects] {
            ctx.destroy_buffer(buffer);
        }
        ctx.destroy_dynamic_buffer(self.materials);
        ctx.destroy_dynamic_buffer(self.lights);
        ctx.destroy_buffer(self.surface_materials);
        Textures {
            images: self.textures,
            samplers: self.samplers,
            slots: TextureSlots::default(),
        }
        .destroy(ctx);
    }
}

/// Whether an object's back faces are culled: its material is single-sided and its
/// transform keeps the winding (a mirrored one is drawn two-sided, since the
/// pipelines take counter-clockwise triangles as front faces).
fn single_sided(m: &Material, transform: glam::Mat4) -> bool {
    !m.double_sided && glam::Mat3::from_mat4(transform).determinant() > 0.0
}

/// Images and samplers being added to a resident scene's (the first of each, when
/// it had none, the white texel and a sampler for it), with the slots they fill.
#[derive(Default)]
struct Textures {
    images: Vec<Image>,
    samplers: Vec<vk::Sampler>,
    slots: TextureSlots,
}

impl Textures {
    /// Uploads the images and makes the samplers that `materials` need beyond
    /// `self.slots`' (whose images and samplers are on the device already); returns
    /// the materials' maps as a buffer. On failure the caller destroys what `self`
    /// holds.
    fn add(&mut self, ctx: &Context, scene: &Scene, materials: &[Material]) -> Result<Buffer> {
        let before = (self.slots.images.len(), self.slots.samplers.len());
        self.slots.add(materials);
        if self.slots.slots.len() > MAX_TEXTURES {
            return Err(Error::Unsupported(format!(
                "the materials sample {} distinct pairs of texture (counted once per \
                 encoding, sRGB or linear) and sampler; the G-buffer pass binds at most \
                 {MAX_TEXTURES}",
                self.slots.slots.len()
            )));
        }
        for &(texture, srgb) in &self.slots.images[before.0..] {
            let t = scene.textures.get(texture).ok_or_else(|| {
                Error::invalid("textures", format!("texture {texture} is out of range"))
            })?;
            let format = if srgb {
                gbuffer::SRGB_TEXTURE_FORMAT
            } else {
                gbuffer::LINEAR_TEXTURE_FORMAT
            };
            let desc = ImageDesc::new_2d(t.width, t.height, format).with_mips();
            let name = format!(
                "textures[{texture}] ({}, {})",
                t.name,
                if srgb { "sRGB" } else { "linear" }
            );
            self.images.push(ctx.create_texture(desc, &t.rgba, &name)?);
        }
        for (i, s) in self.slots.samplers[before.1..].iter().enumerate() {
            let name = format!("textures.sampler[{}]", before.1 + i);
            self.samplers.push(ctx.create_sampler(s, &name)?);
        }
        let gpu = Scene::gpu_surface_materials(materials, &self.slots);
        let [buffer] = ctx.create_buffers_with_data([(
            "scene.surface_materials",
            bytemuck::cast_slice(&gpu),
            vk::BufferUsageFlags::STORAGE_BUFFER,
        )])?;
        Ok(buffer)
    }

    /// The white texel and its sampler, which a resident scene's lists start with.
    fn white(&mut self, ctx: &Context) -> Result<()> {
        let desc = ImageDesc::new_2d(1, 1, gbuffer::LINEAR_TEXTURE_FORMAT);
        self.images
            .push(ctx.create_texture(desc, &[255; 4], "textures.white")?);
        let sampler = crate::scene::Sampler::default();
        self.samplers
            .push(ctx.create_sampler(&sampler, "textures.white.sampler")?);
        Ok(())
    }

    fn destroy(self, ctx: &Context) {
        for i in self.images {
            ctx.destroy_image(i);
        }
        for s in self.samplers {
            ctx.destroy_sampler(s);
        }
    }
}

/// The sRGB decode table at the end of the material buffer, code value → linear,
/// exactly as the host decodes a read-back albedo (`SRGB_TABLE_TEXELS` in
/// `shaders/srgb_table.glsl`: 256 `f32`s, 64 texels).
fn srgb_table() -> [f32; 256] {
    std::array::from_fn(|c| super::gbuffer_codec::srgb_to_linear(c as u8))
}

/// Bytes of [`srgb_table`] (`SRGB_TABLE_TEXELS` texels).
const SRGB_DECODE_BYTES: u64 = std::mem::size_of::<[f32; 256]>() as u64;
const _: () = assert!(
    SRGB_DECODE_BYTES
        == crate::gpu_types::SRGB_TABLE_TEXELS as u64 * crate::gpu::buffer::TEXEL_BYTES
);

/// Bytes of [`srgb_table`] and the sRGB encode table after it
/// ([`super::srgb_encode`]).
const SRGB_TABLE_BYTES: u64 =
    SRGB_DECODE_BYTES + super::srgb_encode::TEXELS * crate::gpu::buffer::TEXEL_BYTES;

/// Whether `count` `things` taking `bytes` fit a texel buffer of at most
/// `max_texels` texels: past its end a fetch reads zeros, without an error.
pub(crate) fn check_texel_buffer(
    count: usize,
    things: &str,
    buffer: &str,
    bytes: u64,
    max_texels: u32,
) -> Result<()> {
    let texels = bytes.div_ceil(crate::gpu::buffer::TEXEL_BYTES);
    if texels > u64::from(max_texels) {
        return Err(Error::Unsupported(format!(
            "{count} {things} need {texels} texels of {buffer} buffer; this device's texel buffers hold at most {max_texels}"
        )));
    }
    Ok(())
}

/// Whether one dispatch of an invocation per culled light (the binning, the tree
/// levels, [`LINE`](crate::passes::compute::LINE) to a workgroup) fits a device that
/// dispatches at most `max_groups_x` workgroups across: beyond, the dispatch would
/// be invalid, not merely slow.
pub(crate) fn check_light_dispatch(culled: u32, max_groups_x: u32) -> Result<()> {
    let groups = culled.div_ceil(crate::passes::compute::LINE);
    if groups > max_groups_x {
        return Err(Error::Unsupported(format!(
            "{culled} culled lights need {groups} workgroups in one dispatch; this device dispatches at most {max_groups_x} (use --culling naive, or fewer lights)"
        )));
    }
    Ok(())
}

/// Whether `count` materials and the sRGB table after them fit a texel buffer of at
/// most `max_texels` texels (beyond it every albedo would turn black).
pub(crate) fn check_material_texels(count: usize, max_texels: u32) -> Result<()> {
    let bytes = count as u64 * std::mem::size_of::<crate::gpu_types::GpuMaterial>() as u64
        + SRGB_TABLE_BYTES;
    check_texel_buffer(count, "materials", "material", bytes, max_texels)
}

/// The material buffer's bytes: the materials (`GpuMaterial`, `MATERIAL_TEXELS` texels
/// each), then [`srgb_table`], then the sRGB encode table (`tonemap.glsl`). A table in
/// the shader itself, a constant array indexed per pixel, cost llvmpipe ~4 s of LLVM
/// per shader variant that reads the albedo (its coroutine frame builder) and halved
/// the textured shade pass; a texel fetch costs neither.
fn material_bytes(scene: &Scene) -> Vec<u8> {
    let materials = scene.gpu_materials();
    let mut bytes = bytemuck::cast_slice::<_, u8>(&materials).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&srgb_table()));
    bytes.extend_from_slice(bytemuck::cast_slice(super::srgb_encode::table()));
    bytes
}

/// The first texel of the sRGB encode table in the material buffer of `materials`
/// materials (`srgb_table.glsl`'s `srgb_encode_at`).
pub(crate) fn srgb_encode_at(materials: usize) -> u32 {
    let bytes = materials as u64 * std::mem::size_of::<crate::gpu_types::GpuMaterial>() as u64
        + SRGB_DECODE_BYTES;
    (bytes / crate::gpu::buffer::TEXEL_BYTES) as u32
}

/// Bit i set where `counts[i]` is not zero.
fn nonzero_bits(counts: &[u32]) -> u32 {
    counts
        .iter()
        .enumerate()
        .fold(0, |mask, (i, &n)| mask | (u32::from(n > 0) << i))
}

fn texels(d: &DynamicBuffer) -> Texels<'_> {
    Texels {
        buffer: &d.buffer,
        view: d.view.expect("made with texel usage"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The materials and the sRGB table (64 texels) must fit the device's texel
    /// buffers; one texel short is refused, with the counts in the message.
    #[test]
    fn materials_and_the_srgb_table_fit_the_texel_buffer() {
        let per_material = (std::mem::size_of::<crate::gpu_types::GpuMaterial>() / 16) as u32;
        assert_eq!(per_material, 5);
        let max = 65_536;
        // The decode table's 64 texels and the encode table's 832.
        let tables = 64 + 832;
        let fits = ((max - tables) / per_material) as usize;
        check_material_texels(fits, max).unwrap();
        let e = check_material_texels(fits + 1, max)
            .unwrap_err()
            .to_string();
        let need = (fits as u32 + 1) * per_material + tables;
        assert!(need > max && need - per_material <= max);
        assert!(
            e.contains(&format!("{} materials need {need} texels", fits + 1)),
            "{e}"
        );
        assert!(e.contains("at most 65536"), "{e}");
        check_material_texels(0, tables).unwrap();
        check_material_texels(1, tables + 4).unwrap_err();
    }

    /// A culled light per invocation, 64 to a workgroup: 65,535 workgroups hold
    /// 4,194,240 lights, one more is refused with both counts.
    #[test]
    fn culled_lights_fit_one_dispatch() {
        check_light_dispatch(65_535 * 64, 65_535).unwrap();
        check_light_dispatch(0, 1).unwrap();
        let e = check_light_dispatch(65_535 * 64 + 1, 65_535)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("4194241 culled lights need 65536 workgroups"),
            "{e}"
        );
        assert!(e.contains("at most 65535"), "{e}");
    }

    /// The buffer holds the materials, then the table as the host decodes, then the
    /// encode table where `srgb_encode_at` says.
    #[test]
    fn material_bytes_end_with_the_srgb_tables() {
        let scene = Scene::single_sphere();
        let bytes = material_bytes(&scene);
        let encode = super::super::srgb_encode::TEXELS as usize * 16;
        let at = srgb_encode_at(scene.materials.len()) as usize * 16;
        assert_eq!(bytes.len() - encode, at);
        let words: &[u32] = bytemuck::cast_slice(&bytes[at..]);
        let expected = super::super::srgb_encode::table();
        assert_eq!(words, bytemuck::cast_slice::<_, u32>(expected));
        let bytes = &bytes[..at];
        let table = &bytes[bytes.len() - 1024..];
        assert_eq!(bytes.len() - 1024, scene.materials.len() * 80);
        for c in [0u8, 1, 10, 11, 128, 254, 255] {
            let at = usize::from(c) * 4;
            let v = f32::from_ne_bytes(table[at..at + 4].try_into().unwrap());
            assert_eq!(
                v,
                super::super::gbuffer_codec::srgb_to_linear(c),
                "code {c}"
            );
        }
        assert_eq!(f32::from_ne_bytes(table[1020..].try_into().unwrap()), 1.0);
    }
}
