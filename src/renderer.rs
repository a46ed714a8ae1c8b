//! Runs the passes of one frame and returns the images and the GPU time of each pass.
//!
//! ```text
//! upload → gbuffer (raster) → shade (compute) → tonemap (compute) → readback (copy)
//! ```

use crate::error::{Error, Result};
use crate::gpu::barrier::{image_barrier, memory_barrier, pipeline_barrier, Access};
use crate::gpu::timestamps::Timestamps;
use crate::gpu::{
    Buffer, BufferDesc, Context, ContextOptions, DeviceInfo, Image, ImageDesc, ValidationLog,
};
use crate::gpu_types::{
    GpuCullFrame, GpuCullStats, GpuVertex, ShadePush, TonemapPush, CULL_CLUSTERED, CULL_NONE,
    CULL_TILED, TONEMAP_CLAMP, TONEMAP_REINHARD,
};
use crate::passes::compute::ComputePass;
use crate::passes::cull::{self as cull_pass, CullBuffers, CullPasses};
use crate::passes::gbuffer::{self, Draw, GbufferPass};
use crate::passes::{shade, tonemap};
use crate::scene::Scene;
use ash::vk;
use std::sync::Arc;

/// How HDR becomes display-referred.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ToneOperator {
    /// clamp(x·exposure, 0, 1).
    #[default]
    Clamp,
    /// y / (1 + y) with y = x·exposure, per channel.
    Reinhard,
}

/// Tonemapping settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tonemap {
    /// The operator.
    pub operator: ToneOperator,
    /// Linear factor applied before the operator (> 0).
    pub exposure: f32,
}

impl Default for Tonemap {
    fn default() -> Self {
        Self {
            operator: ToneOperator::Clamp,
            exposure: 1.0,
        }
    }
}

/// How the shade pass finds the lights of a pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum CullMode {
    /// Every pixel sums every light (the reference).
    #[default]
    Naive,
    /// Screen tiles of 16×16 pixels with per-tile depth bounds.
    Tiled,
    /// Tiles × 24 exponential depth slices, binned only where there is geometry.
    Clustered,
}

impl CullMode {
    /// The mode's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CullMode::Naive => "naive",
            CullMode::Tiled => "tiled",
            CullMode::Clustered => "clustered",
        }
    }
}

/// Culling settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Culling {
    /// The mode.
    pub mode: CullMode,
    /// The cut-off ε: a light is dropped where its incident radiance I·spot·att is
    /// below ε in every channel (see [`crate::scene::Light::cull_range`]).
    pub epsilon: f32,
}

impl Default for Culling {
    fn default() -> Self {
        Self {
            mode: CullMode::Naive,
            epsilon: 1e-3,
        }
    }
}

/// What to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// HDR → LDR mapping.
    pub tonemap: Tonemap,
    /// Also read the G-buffer back (for the CPU reference and G-buffer views).
    pub read_gbuffer: bool,
    /// Light culling.
    pub culling: Culling,
}

impl RenderSettings {
    /// `width`×`height`, default tonemap, no G-buffer readback.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            tonemap: Tonemap::default(),
            read_gbuffer: false,
            culling: Culling::default(),
        }
    }

    fn validate(&self, info: &DeviceInfo) -> Result<()> {
        let max = info.max_image_dimension_2d;
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > max {
                return Err(Error::invalid(
                    name,
                    format!("{v} is not in 1..={max} (the device's largest image)"),
                ));
            }
        }
        let eps = self.culling.epsilon;
        if !(eps.is_finite() && eps > 0.0) {
            return Err(Error::invalid(
                "epsilon",
                format!("{eps} is not a finite number > 0"),
            ));
        }
        let e = self.tonemap.exposure;
        if !(e.is_finite() && e > 0.0) {
            return Err(Error::invalid(
                "exposure",
                format!("{e} is not a finite number > 0"),
            ));
        }
        Ok(())
    }
}

/// The G-buffer as read back: row-major, row 0 at the top.
#[derive(Clone, Debug)]
pub struct GBuffer {
    /// World-space position; w = 1 where geometry covers the pixel, else 0.
    pub position: Vec<[f32; 4]>,
    /// World-space unit normal (xyz).
    pub normal: Vec<[f32; 4]>,
    /// Material index, [`crate::gpu_types::NO_MATERIAL`] where nothing is drawn.
    pub material: Vec<u32>,
    /// World-space tangent as interpolated (xyz, not normalised; zero where the mesh
    /// has none) and handedness (w).
    pub tangent: Vec<[f32; 4]>,
    /// Linear RGBA multiplier of ρ_a and ρ_d: vertex colour × base-colour texture.
    pub albedo: Vec<[f32; 4]>,
}

/// GPU time of each pass, in milliseconds, from timestamp queries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimings {
    /// Raster G-buffer pass.
    pub gbuffer_ms: f64,
    /// Light culling (depth bounds, binning, prefix sum, fill; 0 when naive).
    pub cull_ms: f64,
    /// Lighting compute pass.
    pub shade_ms: f64,
    /// Tonemap compute pass.
    pub tonemap_ms: f64,
    /// Copies of the results into host-visible memory.
    pub readback_ms: f64,
}

impl PassTimings {
    /// Sum of all passes: the GPU time of the frame.
    pub fn total_ms(&self) -> f64 {
        self.gbuffer_ms + self.cull_ms + self.shade_ms + self.tonemap_ms + self.readback_ms
    }
}

/// One rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear HDR RGBA, row-major, row 0 at the top.
    pub hdr: Vec<[f32; 4]>,
    /// sRGB-encoded 8-bit RGBA after tonemapping.
    pub ldr: Vec<[u8; 4]>,
    /// The G-buffer, when [`RenderSettings::read_gbuffer`] was set.
    pub gbuffer: Option<GBuffer>,
    /// Per-pass GPU times, where the device has timestamps.
    pub timings: Option<PassTimings>,
    /// Entries in all the cells' light lists (0 when naive).
    pub list_entries: u64,
}

impl Frame {
    /// Lights the shade pass summed at each pixel (0 where no geometry), row-major:
    /// every light when naive, the global lights plus the pixel's cell list when
    /// culling.
    pub fn lights_per_pixel(&self) -> impl Iterator<Item = u32> + '_ {
        self.hdr.iter().map(|p| p[3] as u32)
    }
}

/// Index of each G-buffer colour attachment in [`Targets::gbuffer`].
const POSITION: usize = 0;
const NORMAL: usize = 1;
const MATERIAL: usize = 2;
const TANGENT: usize = 3;
const ALBEDO: usize = 4;

struct Targets {
    width: u32,
    height: u32,
    /// Position, normal, material, tangent, albedo: the colour attachments in order.
    gbuffer: [Image; 5],
    depth: Image,
    hdr: Image,
    ldr: Image,
    framebuffer: vk::Framebuffer,
    cull: Option<CullBuffers>,
}

struct SceneBuffers {
    vertices: Buffer,
    indices: Buffer,
    objects: Buffer,
    materials: Buffer,
    lights: Buffer,
    /// Base-colour textures, one layer each (a white texel when the scene has none).
    textures: Image,
    /// One past the last global light of each kind in `lights` (sorted by kind).
    kind_end: [u32; 4],
    /// One past the last culled point, spot and smooth-spot light.
    culled_end: [u32; 3],
    draws: Vec<Draw>,
}

struct Readback {
    hdr: Buffer,
    ldr: Buffer,
    gbuffer: Option<[Buffer; 5]>,
}

/// Renders scenes on one device. Create once; each [`Renderer::render`] uploads the
/// scene, runs the passes and reads the images back.
pub struct Renderer {
    gbuffer: Option<GbufferPass>,
    shade: Option<ComputePass>,
    tonemap: Option<ComputePass>,
    cull: Option<CullPasses>,
    timestamps: Option<Timestamps>,
    sampler: vk::Sampler,
    targets: Option<Targets>,
    ctx: Context,
}

const STAMPS: u32 = 8;

impl Renderer {
    /// Opens a device (see [`ContextOptions`]) and builds every pipeline.
    pub fn new(options: &ContextOptions) -> Result<Self> {
        let ctx = Context::new(options)?;
        let mut r = Self {
            gbuffer: None,
            shade: None,
            tonemap: None,
            cull: None,
            timestamps: None,
            sampler: vk::Sampler::null(),
            targets: None,
            ctx,
        };
        // On error, Drop destroys whatever was built so far.
        r.gbuffer = Some(GbufferPass::new(&r.ctx)?);
        r.shade = Some(shade::new(&r.ctx)?);
        r.tonemap = Some(tonemap::new(&r.ctx)?);
        r.cull = Some(CullPasses::new(&r.ctx)?);
        r.timestamps = Timestamps::new(&r.ctx, STAMPS, "frame.timestamps")?;
        r.sampler = r.ctx.create_linear_repeat_sampler("textures.sampler")?;
        Ok(r)
    }

    /// The device in use.
    pub fn device_info(&self) -> &DeviceInfo {
        self.ctx.info()
    }

    /// Validation messages so far; the handle outlives the renderer.
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.ctx.validation_log()
    }

    /// Live device-memory allocations (the render targets that persist between frames).
    pub fn live_allocations(&self) -> usize {
        self.ctx.live_allocations()
    }

    /// Renders `scene` and reads the result back.
    pub fn render(&mut self, scene: &Scene, settings: &RenderSettings) -> Result<Frame> {
        scene.validate()?;
        settings.validate(self.ctx.info())?;
        let light_bytes =
            (scene.lights.len() * std::mem::size_of::<crate::gpu_types::GpuLight>()) as u64;
        let max_range = u64::from(self.ctx.info().max_storage_buffer_range);
        if light_bytes > max_range {
            return Err(Error::Unsupported(format!(
                "{} lights need {light_bytes} bytes of light buffer; this device binds at most {max_range}",
                scene.lights.len()
            )));
        }
        self.ensure_targets(settings.width, settings.height)?;
        let buffers = self.upload(scene, &settings.culling)?;
        let result = self.create_readback(settings).and_then(|readback| {
            let frame = self.run_frame(scene, settings, &buffers, &readback);
            self.destroy_readback(readback);
            frame
        });
        self.destroy_scene_buffers(buffers);
        result
    }

    fn ensure_targets(&mut self, width: u32, height: u32) -> Result<()> {
        if let Some(t) = &self.targets {
            if t.width == width && t.height == height {
                return Ok(());
            }
        }
        if let Some(t) = self.targets.take() {
            self.destroy_targets(t);
        }
        let ctx = &self.ctx;
        let storage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC;
        let attachment = storage | vk::ImageUsageFlags::COLOR_ATTACHMENT;
        let desc = |format| ImageDesc::new_2d(width, height, format);
        let [position, normal, material, tangent, albedo, depth, hdr, ldr] =
            ctx.create_images([
                (
                    "gbuffer.position",
                    desc(gbuffer::POSITION_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.normal",
                    desc(gbuffer::NORMAL_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.material",
                    desc(gbuffer::MATERIAL_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.tangent",
                    desc(gbuffer::TANGENT_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.albedo",
                    desc(gbuffer::ALBEDO_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.depth",
                    desc(gbuffer::DEPTH_FORMAT)
                        .usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
                ),
                ("hdr", desc(shade::HDR_FORMAT).usage(storage)),
                ("ldr", desc(tonemap::LDR_FORMAT).usage(storage)),
            ])?;
        let pass = self.gbuffer.as_ref().expect("built in new");
        let framebuffer = pass.create_framebuffer(
            ctx,
            [&position, &normal, &material, &tangent, &albedo, &depth],
        );
        let targets = Targets {
            width,
            height,
            gbuffer: [position, normal, material, tangent, albedo],
            depth,
            hdr,
            ldr,
            framebuffer: vk::Framebuffer::null(),
            cull: None,
        };
        let framebuffer = match framebuffer {
            Ok(f) => f,
            Err(e) => {
                self.destroy_targets(targets);
                return Err(e);
            }
        };
        let targets = Targets {
            framebuffer,
            ..targets
        };
        match CullBuffers::new(ctx, width, height) {
            Ok(c) => {
                self.targets = Some(Targets {
                    cull: Some(c),
                    ..targets
                });
                Ok(())
            }
            Err(e) => {
                self.destroy_targets(targets);
                Err(e)
            }
        }
    }

    fn upload(&self, scene: &Scene, culling: &Culling) -> Result<SceneBuffers> {
        let ctx = &self.ctx;
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut ranges = Vec::with_capacity(scene.meshes.len());
        for mesh in &scene.meshes {
            ranges.push((
                indices.len() as u32,
                mesh.indices.len() as u32,
                vertices.len() as i32,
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
        let draws = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let (first_index, index_count, vertex_offset) = ranges[o.mesh];
                Draw {
                    first_index,
                    index_count,
                    vertex_offset,
                    object: i as u32,
                }
            })
            .filter(|d| d.index_count > 0)
            .collect();
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let (objects, materials, gpu_lights) = (
            scene.gpu_objects(),
            scene.gpu_materials(),
            scene.gpu_lights(culling.mode != CullMode::Naive, culling.epsilon),
        );
        let [vertices, indices, objects, materials, lights] = ctx.create_buffers_with_data([
            (
                "scene.vertices",
                bytemuck::cast_slice(&vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER,
            ),
            (
                "scene.indices",
                bytemuck::cast_slice(&indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
            ),
            ("scene.objects", bytemuck::cast_slice(&objects), storage),
            ("scene.materials", bytemuck::cast_slice(&materials), storage),
            (
                "scene.lights",
                bytemuck::cast_slice(&gpu_lights.lights),
                storage,
            ),
        ])?;
        let (width, height, layers) = scene.texture_layers();
        let layer_refs: Vec<&[u8]> = layers.iter().map(Vec::as_slice).collect();
        let textures = match ctx.create_sampled_array(
            ImageDesc::new_2d(width, height, gbuffer::TEXTURE_FORMAT),
            &layer_refs,
            "scene.textures",
        ) {
            Ok(t) => t,
            Err(e) => {
                for b in [vertices, indices, objects, materials, lights] {
                    ctx.destroy_buffer(b);
                }
                return Err(e);
            }
        };
        Ok(SceneBuffers {
            textures,
            vertices,
            indices,
            objects,
            materials,
            lights,
            kind_end: gpu_lights.kind_end,
            culled_end: gpu_lights.culled_end,
            draws,
        })
    }

    fn create_readback(&self, settings: &RenderSettings) -> Result<Readback> {
        let ctx = &self.ctx;
        let pixels = u64::from(settings.width) * u64::from(settings.height);
        let desc = |bytes_per_pixel: u64| BufferDesc::readback(pixels * bytes_per_pixel);
        let [hdr, ldr] =
            ctx.create_buffers([("readback.hdr", desc(16)), ("readback.ldr", desc(4))])?;
        let mut readback = Readback {
            hdr,
            ldr,
            gbuffer: None,
        };
        if settings.read_gbuffer {
            match ctx.create_buffers([
                ("readback.position", desc(16)),
                ("readback.normal", desc(16)),
                ("readback.material", desc(4)),
                ("readback.tangent", desc(16)),
                ("readback.albedo", desc(16)),
            ]) {
                Ok(b) => readback.gbuffer = Some(b),
                Err(e) => {
                    self.destroy_readback(readback);
                    return Err(e);
                }
            }
        }
        Ok(readback)
    }

    fn run_frame(
        &mut self,
        scene: &Scene,
        settings: &RenderSettings,
        buffers: &SceneBuffers,
        readback: &Readback,
    ) -> Result<Frame> {
        let ctx = &self.ctx;
        let t = self.targets.as_mut().expect("ensured");
        let (gbuffer_pass, shade_pass, tonemap_pass, cull_passes) = (
            self.gbuffer.as_ref().expect("built"),
            self.shade.as_ref().expect("built"),
            self.tonemap.as_ref().expect("built"),
            self.cull.as_ref().expect("built"),
        );
        let cb = t.cull.as_mut().expect("made with the targets");
        let (w, h) = (t.width, t.height);
        let aspect = w as f32 / h as f32;
        let camera = &scene.camera;
        let forward = (camera.target - camera.position).normalize();
        let mode = settings.culling.mode;
        let culling = mode != CullMode::Naive;
        let slices = if mode == CullMode::Clustered {
            cull_pass::CLUSTER_SLICES
        } else {
            1
        };
        let tiles = cb.tiles[0] * cb.tiles[1];
        let slots = tiles * slices * cull_pass::CULLED_KINDS;
        let culled_begin = buffers.kind_end[3];
        let culled_count = buffers.culled_end[2] - culled_begin;
        cb.write_frame(&GpuCullFrame {
            view_proj: camera.view_proj(aspect).to_cols_array_2d(),
            eye: camera.position.to_array(),
            width: w,
            forward: forward.to_array(),
            height: h,
            tiles_x: cb.tiles[0],
            tiles_y: cb.tiles[1],
            slices,
            mode: match mode {
                CullMode::Naive => CULL_NONE,
                CullMode::Tiled => CULL_TILED,
                CullMode::Clustered => CULL_CLUSTERED,
            },
            culled_begin,
            slots,
            _pad: [0; 2],
            culled_end: [
                buffers.culled_end[0],
                buffers.culled_end[1],
                buffers.culled_end[2],
                0,
            ],
        });

        gbuffer_pass.bind(
            ctx,
            buffers.objects.raw,
            buffers.textures.view,
            self.sampler,
        );
        let position = t.gbuffer[POSITION].view;
        cull_passes.tile_bounds.bind(
            ctx,
            &[position],
            &[cb.tile_bounds.raw, cb.stats.raw, cb.frame.raw],
        );
        cull_passes.occupancy.bind(
            ctx,
            &[position],
            &[cb.occupied.raw, cb.stats.raw, cb.frame.raw],
        );
        cull_passes.scan.bind(
            ctx,
            &[],
            &[cb.counts.raw, cb.offsets.raw, cb.stats.raw, cb.frame.raw],
        );
        let bind_bin = |cb: &CullBuffers| {
            cull_passes.bin.bind(
                ctx,
                &[],
                &[
                    buffers.lights.raw,
                    cb.tile_bounds.raw,
                    cb.occupied.raw,
                    cb.counts.raw,
                    cb.offsets.raw,
                    cb.list.raw,
                    cb.stats.raw,
                    cb.frame.raw,
                ],
            )
        };
        bind_bin(cb);

        let stamps = self.timestamps.as_ref();
        let d = &ctx.device;
        let color = vk::ImageAspectFlags::COLOR;
        let compute = vk::PipelineStageFlags::COMPUTE_SHADER;
        let transfer = vk::PipelineStageFlags::TRANSFER;
        let stamp = |cmd, stage, i| {
            if let Some(s) = stamps {
                s.write(ctx, cmd, stage, i);
            }
        };
        // Compute writes → compute reads and writes, and transfers → compute.
        let rw = vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE;
        let after_compute = |cmd| {
            let b = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                .dst_access_mask(rw);
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    compute,
                    compute,
                    vk::DependencyFlags::empty(),
                    &[b],
                    &[],
                    &[],
                )
            };
        };
        let after_fill = |cmd| {
            let b = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(rw);
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    transfer,
                    compute,
                    vk::DependencyFlags::empty(),
                    &[b],
                    &[],
                    &[],
                )
            };
        };
        let bin_groups = |cells: u32| {
            [
                culled_count.div_ceil(64).max(1),
                cells.div_ceil(cull_pass::CELLS_PER_INVOCATION).max(1),
                1,
            ]
        };
        // A light's cells are at most all of them.
        let bin_y = tiles * slices;

        // Submission 1: G-buffer, then counting the lists.
        ctx.submit_and_wait("frame.gbuffer_and_count", |cmd| {
            if let Some(s) = stamps {
                s.reset(ctx, cmd);
            }
            stamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, 0);
            gbuffer_pass.record(
                ctx,
                cmd,
                t.framebuffer,
                vk::Extent2D {
                    width: w,
                    height: h,
                },
                buffers.vertices.raw,
                buffers.indices.raw,
                &buffers.draws,
                camera.view_proj(aspect),
            );
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);
            if culling {
                unsafe {
                    // Previous frames' reads of these buffers come first (fences order
                    // whole submissions; the fills need no more).
                    // depth_min = +inf, depth_max = total = max_count = 0.
                    let reset = GpuCullStats {
                        depth_min: 0x7f80_0000,
                        ..Default::default()
                    };
                    d.cmd_update_buffer(cmd, cb.stats.raw, 0, bytemuck::bytes_of(&reset));
                    d.cmd_fill_buffer(cmd, cb.counts.raw, 0, u64::from(slots) * 4, 0);
                    d.cmd_fill_buffer(cmd, cb.occupied.raw, 0, u64::from(tiles * slices) * 4, 0);
                }
                after_fill(cmd);
                cull_passes
                    .tile_bounds
                    .dispatch(ctx, cmd, &[], [cb.tiles[0], cb.tiles[1], 1]);
                after_compute(cmd);
                if mode == CullMode::Clustered {
                    cull_passes.occupancy.dispatch_image(ctx, cmd, &[], w, h);
                    after_compute(cmd);
                }
                cull_passes
                    .bin
                    .dispatch(ctx, cmd, bytemuck::bytes_of(&0u32), bin_groups(bin_y));
                after_compute(cmd);
                cull_passes.scan.dispatch(ctx, cmd, &[], [1, 1, 1]);
                let b = vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                    .dst_access_mask(vk::AccessFlags::HOST_READ);
                unsafe {
                    d.cmd_pipeline_barrier(
                        cmd,
                        compute,
                        vk::PipelineStageFlags::HOST,
                        vk::DependencyFlags::empty(),
                        &[b],
                        &[],
                        &[],
                    )
                };
            }
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 2);
        })?;

        let stats = if culling {
            cb.read_stats()
        } else {
            GpuCullStats::default()
        };
        if culling {
            let before = cb.list.raw;
            cb.ensure_list(ctx, u64::from(stats.total))?;
            if cb.list.raw != before {
                bind_bin(cb);
            }
        }
        shade_pass.bind(
            ctx,
            &[
                t.gbuffer[POSITION].view,
                t.gbuffer[NORMAL].view,
                t.gbuffer[MATERIAL].view,
                t.gbuffer[TANGENT].view,
                t.gbuffer[ALBEDO].view,
                t.hdr.view,
            ],
            &[
                buffers.materials.raw,
                buffers.lights.raw,
                cb.list.raw,
                cb.offsets.raw,
                cb.counts.raw,
                cb.stats.raw,
                cb.frame.raw,
            ],
        );
        tonemap_pass.bind(ctx, &[t.hdr.view, t.ldr.view], &[]);

        // The longest of the shade pass's loops decides how many dispatches it takes.
        let e = buffers.kind_end;
        let longest_global = [e[0], e[1] - e[0], e[2] - e[1], e[3] - e[2]]
            .into_iter()
            .max()
            .unwrap_or(0);
        let longest = longest_global.max(stats.max_count);
        let dispatches = longest.div_ceil(shade::LIGHTS_PER_DISPATCH).max(1);
        let shade_push = |k: u32| ShadePush {
            camera_position: camera.position.to_array(),
            chunk_end: (k + 1) * shade::LIGHTS_PER_DISPATCH,
            ambient: scene.ambient.to_array(),
            material_count: scene.materials.len() as u32,
            background: scene.background.to_array(),
            width: w,
            height: h,
            chunk_begin: k * shade::LIGHTS_PER_DISPATCH,
            _pad: [0; 2],
            kind_end: buffers.kind_end,
            view_direction: forward.to_array(),
            orthographic: u32::from(camera.orthographic.is_some()),
        };
        let tonemap_push = TonemapPush {
            exposure: settings.tonemap.exposure,
            mode: match settings.tonemap.operator {
                ToneOperator::Clamp => TONEMAP_CLAMP,
                ToneOperator::Reinhard => TONEMAP_REINHARD,
            },
            width: w,
            height: h,
        };
        // The previous frame's copies and compute reads of these images come first.
        let previous = Access {
            stage: transfer | compute,
            ..Access::NONE
        };

        // Submission 2: filling the lists, shading, tonemapping, readback.
        ctx.submit_and_wait("frame.shade", |cmd| {
            stamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, 3);
            if culling {
                unsafe { d.cmd_fill_buffer(cmd, cb.counts.raw, 0, u64::from(slots) * 4, 0) };
                after_fill(cmd);
                cull_passes
                    .bin
                    .dispatch(ctx, cmd, bytemuck::bytes_of(&1u32), bin_groups(bin_y));
                after_compute(cmd);
            }
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 4);
            pipeline_barrier(
                d,
                cmd,
                previous.stage,
                compute,
                &[],
                &[
                    image_barrier(t.hdr.raw, color, previous, Access::COMPUTE_WRITE),
                    image_barrier(t.ldr.raw, color, previous, Access::COMPUTE_WRITE),
                ],
            );
            // The HDR image after a shade dispatch, for the next compute pass.
            let hdr_after_shade = |to: Access| {
                let b = image_barrier(t.hdr.raw, color, Access::COMPUTE_WRITE, to);
                pipeline_barrier(d, cmd, compute, compute, &[], &[b]);
            };
            for k in 0..dispatches {
                if k > 0 {
                    // The next dispatch reads and adds to what this one wrote.
                    hdr_after_shade(Access {
                        access: rw,
                        ..Access::COMPUTE_WRITE
                    });
                }
                shade_pass.dispatch_image(ctx, cmd, bytemuck::bytes_of(&shade_push(k)), w, h);
            }
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 5);

            hdr_after_shade(Access::COMPUTE_READ);
            tonemap_pass.dispatch_image(ctx, cmd, bytemuck::bytes_of(&tonemap_push), w, h);
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 6);

            // The G-buffer was last read by the shade pass (its writes are ordered
            // before transfers by the render pass dependency).
            let mut to_copy = vec![
                image_barrier(
                    t.hdr.raw,
                    color,
                    Access::COMPUTE_READ,
                    Access::TRANSFER_READ,
                ),
                image_barrier(
                    t.ldr.raw,
                    color,
                    Access::COMPUTE_WRITE,
                    Access::TRANSFER_READ,
                ),
            ];
            if readback.gbuffer.is_some() {
                for image in &t.gbuffer {
                    to_copy.push(image_barrier(
                        image.raw,
                        color,
                        Access::COMPUTE_READ,
                        Access::TRANSFER_READ,
                    ));
                }
            }
            pipeline_barrier(d, cmd, compute, transfer, &[], &to_copy);
            let region = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default()
                        .aspect_mask(color)
                        .layer_count(1),
                )
                .image_extent(vk::Extent3D {
                    width: w,
                    height: h,
                    depth: 1,
                });
            let copy = |image: &Image, buffer: &Buffer| unsafe {
                d.cmd_copy_image_to_buffer(
                    cmd,
                    image.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    buffer.raw,
                    &[region],
                );
            };
            copy(&t.hdr, &readback.hdr);
            copy(&t.ldr, &readback.ldr);
            if let Some(buffers) = &readback.gbuffer {
                for (image, buffer) in t.gbuffer.iter().zip(buffers) {
                    copy(image, buffer);
                }
            }
            pipeline_barrier(
                d,
                cmd,
                transfer,
                vk::PipelineStageFlags::HOST,
                &[memory_barrier(Access::TRANSFER_WRITE, Access::HOST_READ)],
                &[],
            );
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 7);
        })?;

        let timings = match stamps {
            Some(s) => {
                let ms = s.read_intervals_ms(ctx)?;
                Some(PassTimings {
                    gbuffer_ms: ms[0],
                    cull_ms: ms[1] + ms[3],
                    shade_ms: ms[4],
                    tonemap_ms: ms[5],
                    readback_ms: ms[6],
                })
            }
            None => None,
        };
        fn read(b: &Buffer) -> &[u8] {
            b.mapped().expect("readback memory is mapped")
        }
        let gbuffer = readback.gbuffer.as_ref().map(|b| GBuffer {
            position: bytemuck::pod_collect_to_vec(read(&b[POSITION])),
            normal: bytemuck::pod_collect_to_vec(read(&b[NORMAL])),
            material: bytemuck::pod_collect_to_vec(read(&b[MATERIAL])),
            tangent: bytemuck::pod_collect_to_vec(read(&b[TANGENT])),
            albedo: bytemuck::pod_collect_to_vec(read(&b[ALBEDO])),
        });
        Ok(Frame {
            width: w,
            height: h,
            hdr: bytemuck::pod_collect_to_vec(read(&readback.hdr)),
            ldr: bytemuck::pod_collect_to_vec(read(&readback.ldr)),
            gbuffer,
            timings,
            list_entries: u64::from(stats.total),
        })
    }

    fn destroy_scene_buffers(&self, b: SceneBuffers) {
        for buffer in [b.vertices, b.indices, b.objects, b.materials, b.lights] {
            self.ctx.destroy_buffer(buffer);
        }
        self.ctx.destroy_image(b.textures);
    }

    fn destroy_readback(&self, r: Readback) {
        self.ctx.destroy_buffer(r.hdr);
        self.ctx.destroy_buffer(r.ldr);
        for b in r.gbuffer.into_iter().flatten() {
            self.ctx.destroy_buffer(b);
        }
    }

    fn destroy_targets(&self, t: Targets) {
        if t.framebuffer != vk::Framebuffer::null() {
            unsafe { self.ctx.device.destroy_framebuffer(t.framebuffer, None) };
        }
        for i in t.gbuffer.into_iter().chain([t.depth, t.hdr, t.ldr]) {
            self.ctx.destroy_image(i);
        }
        if let Some(c) = t.cull {
            c.destroy(&self.ctx);
        }
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
        }
        if let Some(t) = self.targets.take() {
            self.destroy_targets(t);
        }
        if let Some(t) = self.timestamps.take() {
            t.destroy(&self.ctx);
        }
        if self.sampler != vk::Sampler::null() {
            self.ctx.destroy_sampler(self.sampler);
        }
        if let Some(p) = self.tonemap.take() {
            p.destroy(&self.ctx);
        }
        if let Some(p) = self.cull.take() {
            p.destroy(&self.ctx);
        }
        if let Some(p) = self.shade.take() {
            p.destroy(&self.ctx);
        }
        if let Some(p) = self.gbuffer.take() {
            p.destroy(&self.ctx);
        }
        let leaked = self.ctx.live_allocations();
        if leaked != 0 {
            eprintln!("lightsum: {leaked} device allocations were not freed");
        }
        // self.ctx drops last (field order would drop it after the Options anyway).
    }
}

impl Renderer {
    /// The roofline reference: GFLOP/s of an FMA-bound compute kernel on this device,
    /// from GPU timestamps (fastest of `repeats` runs).
    pub fn measure_roofline(&self, repeats: u32) -> Result<f64> {
        const GROUPS: u32 = 1024;
        const ITERATIONS: u32 = 2048;
        let ctx = &self.ctx;
        let invocations = u64::from(GROUPS) * 64;
        let sink = ctx.create_buffer(
            BufferDesc::gpu_only(invocations * 16, vk::BufferUsageFlags::STORAGE_BUFFER),
            "roofline.sink",
        )?;
        let pass = match ComputePass::new(
            ctx,
            crate::gpu::shaders::ROOFLINE_COMP,
            &[crate::gpu::pipeline::Binding::COMPUTE_STORAGE_BUFFER],
            8,
            "roofline",
        ) {
            Ok(p) => p,
            Err(e) => {
                ctx.destroy_buffer(sink);
                return Err(e);
            }
        };
        let stamps = Timestamps::new(ctx, 2, "roofline.timestamps");
        let result = (|| {
            let stamps =
                stamps?.ok_or_else(|| Error::Unsupported("the queue has no timestamps".into()))?;
            pass.bind(ctx, &[], &[sink.raw]);
            let mut best = f64::INFINITY;
            let mut outcome = Ok(());
            for _ in 0..repeats.max(1) {
                let push = [ITERATIONS.to_ne_bytes(), 1.0f32.to_ne_bytes()].concat();
                outcome = ctx
                    .submit_and_wait("roofline", |cmd| {
                        stamps.reset(ctx, cmd);
                        stamps.write(ctx, cmd, vk::PipelineStageFlags::TOP_OF_PIPE, 0);
                        pass.dispatch(ctx, cmd, &push, [GROUPS, 1, 1]);
                        stamps.write(ctx, cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);
                    })
                    .and_then(|()| stamps.read_intervals_ms(ctx))
                    .map(|ms| best = best.min(ms[0]));
                if outcome.is_err() {
                    break;
                }
            }
            // Destroyed whatever happened above.
            stamps.destroy(ctx);
            outcome?;
            let flops = invocations as f64 * f64::from(ITERATIONS) * 64.0;
            Ok(flops / (best * 1e-3) * 1e-9)
        })();
        pass.destroy(ctx);
        ctx.destroy_buffer(sink);
        result
    }
}
