//! The scene on the device: geometry, objects, textures, materials and lights, the
//! host copy they were made from, and the updates that rewrite them in place.

use super::settings::CullMode;
use crate::error::{Error, Result};
use crate::gpu::bind::{Sampled, Texels};
use crate::gpu::buffer::DynamicBuffer;
use crate::gpu::{Buffer, Context, Image, ImageDesc};
use crate::gpu_types::{GpuLight, GpuTreeInfo, GpuVertex, NO_TEXTURE};
use crate::passes::gbuffer::{self, Draw, GbufferBindings, GbufferScene};
use crate::passes::tree::{self, TreeBuffers};
use crate::scene::{Material, Scene};
use ash::vk;

/// The scene on the device, and the host copy it was made from.
pub struct Resident {
    pub scene: Scene,
    vertices: Buffer,
    indices: Buffer,
    objects: Buffer,
    materials: DynamicBuffer,
    lights: DynamicBuffer,
    /// Base-colour textures, one layer each (a white texel when the scene has none).
    textures: Image,
    draws: Vec<Draw>,
    /// `scene.materials` changed since they were written.
    materials_stale: bool,
    /// The (culling, ε) the light buffer was written for; `None` once
    /// `scene.lights` changed.
    lights_written: Option<(bool, u32)>,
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
            }));
            indices.extend_from_slice(&mesh.indices);
        }
        let objects = scene.gpu_objects();
        let draws = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let ((first_index, index_count, vertex_offset), closed, _) = meshes[o.mesh];
                Draw {
                    first_index,
                    index_count,
                    vertex_offset,
                    object: i as u32,
                    textured: objects[i].texture != NO_TEXTURE,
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
            match Self::upload_textures(ctx, &scene) {
                Ok(t) => Ok((lights, materials, t)),
                Err(e) => {
                    ctx.destroy_dynamic_buffer(lights);
                    ctx.destroy_dynamic_buffer(materials);
                    Err(e)
                }
            }
        });
        let (lights, materials, textures) = match rest {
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
            textures,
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
        let materials = scene.gpu_materials();
        match ctx.create_dynamic_buffer(bytemuck::cast_slice(&materials), texels, "scene.materials")
        {
            Ok(m) => Ok((lights, m)),
            Err(e) => {
                ctx.destroy_dynamic_buffer(lights);
                Err(e)
            }
        }
    }

    fn upload_textures(ctx: &Context, scene: &Scene) -> Result<Image> {
        let (width, height, layers) = scene.texture_layers();
        let layer_refs: Vec<&[u8]> = layers.iter().map(Vec::as_slice).collect();
        ctx.create_sampled_array(
            ImageDesc::new_2d(width, height, gbuffer::TEXTURE_FORMAT),
            &layer_refs,
            "scene.textures",
        )
    }

    /// Whether a frame that does not read the G-buffer back may draw it lean
    /// (`gbuffer.rs`): [`Scene::needs_tangent_or_albedo`] is false (the vertex
    /// colours checked once, at upload).
    pub fn lean(&self) -> bool {
        self.white_vertices && !self.scene.materials_need_tangent_or_albedo()
    }

    /// The lights, as texels.
    pub fn light_texels(&self) -> Texels<'_> {
        texels(&self.lights)
    }

    /// The materials, as texels.
    pub fn material_texels(&self) -> Texels<'_> {
        texels(&self.materials)
    }

    /// What the G-buffer pass draws, with `sampler` for the textures.
    pub fn gbuffer_scene(&self, sampler: vk::Sampler) -> GbufferScene<'_> {
        GbufferScene {
            vertices: &self.vertices,
            indices: &self.indices,
            bindings: GbufferBindings {
                objects: &self.objects,
                textures: Sampled {
                    image: &self.textures,
                    sampler,
                },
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
    /// and the cut-off `epsilon` change) into their buffers.
    pub fn write_updates(&mut self, ctx: &Context, cull: bool, epsilon: f32) -> Result<()> {
        let key = (cull, epsilon.to_bits());
        if self.lights_written != Some(key) {
            let gpu = self.scene.gpu_lights(cull, epsilon);
            ctx.write_dynamic_buffer(&mut self.lights, bytemuck::cast_slice(&gpu.lights))?;
            self.kind_end = gpu.kind_end;
            self.culled_end = gpu.culled_end;
            self.far_field_zero = gpu.far_field_zero;
            self.lights_written = Some(key);
            self.tree_built = false;
        }
        if self.materials_stale {
            let gpu = self.scene.gpu_materials();
            ctx.write_dynamic_buffer(&mut self.materials, bytemuck::cast_slice(&gpu))?;
            self.materials_stale = false;
        }
        Ok(())
    }

    /// The shade pass's specialization constants for the scene: the models its
    /// materials use, the kinds of global lights and of culled lists it has, whether
    /// it culls (see `shade.comp`), whether a light's term returns early where it is
    /// zero (`early_out`: on GPUs, not on CPU devices, `lighting.glsl`'s `EARLY_OUT`),
    /// and whether the G-buffer is drawn lean.
    pub fn shade_constants(&self, mode: CullMode, lean: bool, early_out: bool) -> [u32; 6] {
        let (e, c) = (self.kind_end, self.culled_end);
        let bits = |counts: &[u32]| {
            counts
                .iter()
                .enumerate()
                .fold(0, |mask, (i, &n)| mask | (u32::from(n > 0) << i))
        };
        let global = bits(&[e[0], e[1] - e[0], e[2] - e[1], e[3] - e[2]]);
        let lists = if mode.lists() {
            bits(&[c[0] - e[3], c[1] - c[0], c[2] - c[1]])
        } else {
            0
        };
        [
            self.scene.used_models_mask(),
            global,
            lists,
            mode.constant(),
            u32::from(early_out),
            u32::from(lean),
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
            Some((buffer, objects))
        } else {
            None
        };
        self.scene.materials.clear();
        self.scene.materials.extend_from_slice(materials);
        self.materials_stale = true;
        if let Some((buffer, objects)) = rewritten {
            ctx.destroy_buffer(std::mem::replace(&mut self.objects, buffer));
            for d in &mut self.draws {
                d.textured = objects[d.object as usize].texture != NO_TEXTURE;
            }
        }
        Ok(())
    }

    /// Bit k set where culled kind k (point, spot, smooth spot) has lights.
    pub fn tree_kinds(&self) -> u32 {
        let info = self.tree_info();
        (0..3).fold(0, |bits, k| {
            bits | (u32::from(info.kinds[k].count > 0) << k)
        })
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
        ctx.destroy_image(self.textures);
    }
}

fn texels(d: &DynamicBuffer) -> Texels<'_> {
    Texels {
        buffer: &d.buffer,
        view: d.view.expect("made with texel usage"),
    }
}
