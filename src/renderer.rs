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
use crate::gpu_types::{GpuVertex, ShadePush, TonemapPush, TONEMAP_CLAMP, TONEMAP_REINHARD};
use crate::passes::compute::ComputePass;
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
}

impl RenderSettings {
    /// `width`×`height`, default tonemap, no G-buffer readback.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            tonemap: Tonemap::default(),
            read_gbuffer: false,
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
}

/// GPU time of each pass, in milliseconds, from timestamp queries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimings {
    /// Raster G-buffer pass.
    pub gbuffer_ms: f64,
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
        self.gbuffer_ms + self.shade_ms + self.tonemap_ms + self.readback_ms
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
}

struct Targets {
    width: u32,
    height: u32,
    position: Image,
    normal: Image,
    material: Image,
    depth: Image,
    hdr: Image,
    ldr: Image,
    framebuffer: vk::Framebuffer,
}

struct SceneBuffers {
    vertices: Buffer,
    indices: Buffer,
    objects: Buffer,
    materials: Buffer,
    lights: Buffer,
    draws: Vec<Draw>,
}

struct Readback {
    hdr: Buffer,
    ldr: Buffer,
    gbuffer: Option<[Buffer; 3]>,
}

/// Renders scenes on one device. Create once; each [`Renderer::render`] uploads the
/// scene, runs the passes and reads the images back.
pub struct Renderer {
    gbuffer: Option<GbufferPass>,
    shade: Option<ComputePass>,
    tonemap: Option<ComputePass>,
    timestamps: Option<Timestamps>,
    targets: Option<Targets>,
    ctx: Context,
}

const STAMPS: u32 = 5;

impl Renderer {
    /// Opens a device (see [`ContextOptions`]) and builds every pipeline.
    pub fn new(options: &ContextOptions) -> Result<Self> {
        let ctx = Context::new(options)?;
        let mut r = Self {
            gbuffer: None,
            shade: None,
            tonemap: None,
            timestamps: None,
            targets: None,
            ctx,
        };
        // On error, Drop destroys whatever was built so far.
        r.gbuffer = Some(GbufferPass::new(&r.ctx)?);
        r.shade = Some(shade::new(&r.ctx)?);
        r.tonemap = Some(tonemap::new(&r.ctx)?);
        r.timestamps = Timestamps::new(&r.ctx, STAMPS, "frame.timestamps")?;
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

    /// Live device-memory allocations (images and buffers that persist between frames).
    pub fn live_allocations(&self) -> usize {
        self.ctx.live_allocations()
    }

    /// Renders `scene` and reads the result back.
    pub fn render(&mut self, scene: &Scene, settings: &RenderSettings) -> Result<Frame> {
        scene.validate()?;
        settings.validate(self.ctx.info())?;
        let light_bytes = (scene.lights.len() as u64) * 64;
        let max_range = u64::from(self.ctx.info().max_storage_buffer_range);
        if light_bytes > max_range {
            return Err(Error::Unsupported(format!(
                "{} lights need {light_bytes} bytes of light buffer; this device binds at most {max_range}",
                scene.lights.len()
            )));
        }
        self.ensure_targets(settings.width, settings.height)?;
        let buffers = self.upload(scene)?;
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
        let mut made: Vec<Image> = Vec::new();
        let descs = [
            (
                "gbuffer.position",
                ImageDesc::new_2d(width, height, gbuffer::POSITION_FORMAT).usage(attachment),
            ),
            (
                "gbuffer.normal",
                ImageDesc::new_2d(width, height, gbuffer::NORMAL_FORMAT).usage(attachment),
            ),
            (
                "gbuffer.material",
                ImageDesc::new_2d(width, height, gbuffer::MATERIAL_FORMAT).usage(attachment),
            ),
            (
                "gbuffer.depth",
                ImageDesc::new_2d(width, height, gbuffer::DEPTH_FORMAT)
                    .usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
            ),
            (
                "hdr",
                ImageDesc::new_2d(width, height, shade::HDR_FORMAT).usage(storage),
            ),
            (
                "ldr",
                ImageDesc::new_2d(width, height, tonemap::LDR_FORMAT).usage(storage),
            ),
        ];
        for (name, desc) in descs {
            match ctx.create_image(desc, name) {
                Ok(i) => made.push(i),
                Err(e) => {
                    made.into_iter().for_each(|i| ctx.destroy_image(i));
                    return Err(e);
                }
            }
        }
        let mut it = made.into_iter();
        let mut next = || it.next().expect("six images");
        let (position, normal, material, depth, hdr, ldr) =
            (next(), next(), next(), next(), next(), next());
        let pass = self.gbuffer.as_ref().expect("built in new");
        let framebuffer = match pass.create_framebuffer(ctx, &position, &normal, &material, &depth)
        {
            Ok(f) => f,
            Err(e) => {
                for i in [position, normal, material, depth, hdr, ldr] {
                    ctx.destroy_image(i);
                }
                return Err(e);
            }
        };
        self.targets = Some(Targets {
            width,
            height,
            position,
            normal,
            material,
            depth,
            hdr,
            ldr,
            framebuffer,
        });
        Ok(())
    }

    fn upload(&self, scene: &Scene) -> Result<SceneBuffers> {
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
        let (objects, materials, lights) = (
            scene.gpu_objects(),
            scene.gpu_materials(),
            scene.gpu_lights(),
        );
        let mut made: Vec<Buffer> = Vec::new();
        let uploads: [(&[u8], vk::BufferUsageFlags, &str); 5] = [
            (
                bytemuck::cast_slice(&vertices),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                "scene.vertices",
            ),
            (
                bytemuck::cast_slice(&indices),
                vk::BufferUsageFlags::INDEX_BUFFER,
                "scene.indices",
            ),
            (bytemuck::cast_slice(&objects), storage, "scene.objects"),
            (bytemuck::cast_slice(&materials), storage, "scene.materials"),
            (bytemuck::cast_slice(&lights), storage, "scene.lights"),
        ];
        for (data, usage, name) in uploads {
            match ctx.create_buffer_with_data(data, usage, name) {
                Ok(b) => made.push(b),
                Err(e) => {
                    made.into_iter().for_each(|b| ctx.destroy_buffer(b));
                    return Err(e);
                }
            }
        }
        let mut it = made.into_iter();
        let mut next = || it.next().expect("five buffers");
        Ok(SceneBuffers {
            vertices: next(),
            indices: next(),
            objects: next(),
            materials: next(),
            lights: next(),
            draws,
        })
    }

    fn create_readback(&self, settings: &RenderSettings) -> Result<Readback> {
        let ctx = &self.ctx;
        let pixels = u64::from(settings.width) * u64::from(settings.height);
        let hdr = ctx.create_buffer(BufferDesc::readback(pixels * 16), "readback.hdr")?;
        let ldr = match ctx.create_buffer(BufferDesc::readback(pixels * 4), "readback.ldr") {
            Ok(b) => b,
            Err(e) => {
                ctx.destroy_buffer(hdr);
                return Err(e);
            }
        };
        let mut readback = Readback {
            hdr,
            ldr,
            gbuffer: None,
        };
        if settings.read_gbuffer {
            let sizes = [
                ("readback.position", 16),
                ("readback.normal", 16),
                ("readback.material", 4),
            ];
            let mut made = Vec::new();
            for (name, bpp) in sizes {
                match ctx.create_buffer(BufferDesc::readback(pixels * bpp), name) {
                    Ok(b) => made.push(b),
                    Err(e) => {
                        made.into_iter().for_each(|b| ctx.destroy_buffer(b));
                        self.destroy_readback(readback);
                        return Err(e);
                    }
                }
            }
            let mut it = made.into_iter();
            readback.gbuffer = Some([it.next().unwrap(), it.next().unwrap(), it.next().unwrap()]);
        }
        Ok(readback)
    }

    fn run_frame(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        buffers: &SceneBuffers,
        readback: &Readback,
    ) -> Result<Frame> {
        let ctx = &self.ctx;
        let t = self.targets.as_ref().expect("ensured");
        let (gbuffer_pass, shade_pass, tonemap_pass) = (
            self.gbuffer.as_ref().expect("built"),
            self.shade.as_ref().expect("built"),
            self.tonemap.as_ref().expect("built"),
        );
        let (w, h) = (t.width, t.height);
        let aspect = w as f32 / h as f32;

        gbuffer_pass.bind_objects(ctx, buffers.objects.raw);
        shade_pass.bind(
            ctx,
            &[t.position.view, t.normal.view, t.material.view, t.hdr.view],
            &[buffers.materials.raw, buffers.lights.raw],
        );
        tonemap_pass.bind(ctx, &[t.hdr.view, t.ldr.view], &[]);

        let light_count = scene.lights.len() as u32;
        let shade_push = |first_light: u32| ShadePush {
            camera_position: scene.camera.position.to_array(),
            light_count: light_count.min(first_light.saturating_add(shade::LIGHTS_PER_DISPATCH)),
            ambient: scene.ambient.to_array(),
            material_count: scene.materials.len() as u32,
            background: scene.background.to_array(),
            width: w,
            height: h,
            first_light,
            _pad: [0; 2],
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

        let stamps = self.timestamps.as_ref();
        let d = &ctx.device;
        let color = vk::ImageAspectFlags::COLOR;
        // The previous frame's copies and compute reads of these images come first.
        let previous = Access {
            stage: vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::COMPUTE_SHADER,
            ..Access::NONE
        };
        ctx.submit_and_wait("frame", |cmd| {
            let stamp = |stage, i| {
                if let Some(s) = stamps {
                    s.write(ctx, cmd, stage, i);
                }
            };
            if let Some(s) = stamps {
                s.reset(ctx, cmd);
            }
            stamp(vk::PipelineStageFlags::TOP_OF_PIPE, 0);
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
                scene.camera.view_proj(aspect),
            );
            stamp(vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);

            // The render pass's external dependency already orders the G-buffer writes
            // before compute; the HDR and LDR images need their layout.
            pipeline_barrier(
                d,
                cmd,
                previous.stage,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                &[],
                &[
                    image_barrier(t.hdr.raw, color, previous, Access::COMPUTE_WRITE),
                    image_barrier(t.ldr.raw, color, previous, Access::COMPUTE_WRITE),
                ],
            );
            let mut first = 0;
            loop {
                let push = shade_push(first);
                shade_pass.dispatch_image(ctx, cmd, bytemuck::bytes_of(&push), w, h);
                if push.light_count >= light_count {
                    break;
                }
                first = push.light_count;
                // The next dispatch reads and adds to what this one wrote.
                let rw = Access {
                    access: vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                    ..Access::COMPUTE_WRITE
                };
                pipeline_barrier(
                    d,
                    cmd,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    &[],
                    &[image_barrier(t.hdr.raw, color, Access::COMPUTE_WRITE, rw)],
                );
            }
            stamp(vk::PipelineStageFlags::BOTTOM_OF_PIPE, 2);

            pipeline_barrier(
                d,
                cmd,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                &[],
                &[image_barrier(
                    t.hdr.raw,
                    color,
                    Access::COMPUTE_WRITE,
                    Access::COMPUTE_READ,
                )],
            );
            tonemap_pass.dispatch_image(ctx, cmd, bytemuck::bytes_of(&tonemap_push), w, h);
            stamp(vk::PipelineStageFlags::BOTTOM_OF_PIPE, 3);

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
                for image in [&t.position, &t.normal, &t.material] {
                    to_copy.push(image_barrier(
                        image.raw,
                        color,
                        Access::COMPUTE_READ,
                        Access::TRANSFER_READ,
                    ));
                }
            }
            pipeline_barrier(
                d,
                cmd,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::TRANSFER,
                &[],
                &to_copy,
            );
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
            if let Some([p, n, m]) = &readback.gbuffer {
                copy(&t.position, p);
                copy(&t.normal, n);
                copy(&t.material, m);
            }
            pipeline_barrier(
                d,
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::HOST,
                &[memory_barrier(Access::TRANSFER_WRITE, Access::HOST_READ)],
                &[],
            );
            stamp(vk::PipelineStageFlags::BOTTOM_OF_PIPE, 4);
        })?;

        let timings = match stamps {
            Some(s) => {
                let ms = s.read_intervals_ms(ctx)?;
                Some(PassTimings {
                    gbuffer_ms: ms[0],
                    shade_ms: ms[1],
                    tonemap_ms: ms[2],
                    readback_ms: ms[3],
                })
            }
            None => None,
        };
        fn read(b: &Buffer) -> &[u8] {
            b.mapped().expect("readback memory is mapped")
        }
        let gbuffer = readback.gbuffer.as_ref().map(|[p, n, m]| GBuffer {
            position: bytemuck::pod_collect_to_vec(read(p)),
            normal: bytemuck::pod_collect_to_vec(read(n)),
            material: bytemuck::pod_collect_to_vec(read(m)),
        });
        Ok(Frame {
            width: w,
            height: h,
            hdr: bytemuck::pod_collect_to_vec(read(&readback.hdr)),
            ldr: bytemuck::pod_collect_to_vec(read(&readback.ldr)),
            gbuffer,
            timings,
        })
    }

    fn destroy_scene_buffers(&self, b: SceneBuffers) {
        for buffer in [b.vertices, b.indices, b.objects, b.materials, b.lights] {
            self.ctx.destroy_buffer(buffer);
        }
    }

    fn destroy_readback(&self, r: Readback) {
        self.ctx.destroy_buffer(r.hdr);
        self.ctx.destroy_buffer(r.ldr);
        for b in r.gbuffer.into_iter().flatten() {
            self.ctx.destroy_buffer(b);
        }
    }

    fn destroy_targets(&self, t: Targets) {
        unsafe { self.ctx.device.destroy_framebuffer(t.framebuffer, None) };
        for i in [t.position, t.normal, t.material, t.depth, t.hdr, t.ldr] {
            self.ctx.destroy_image(i);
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
        if let Some(p) = self.tonemap.take() {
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
