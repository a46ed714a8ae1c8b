//! Runs the passes of one frame and returns the images and the GPU time of each pass.
//!
//! ```text
//! upload → gbuffer (raster) → shade (compute) → tonemap (compute) → readback (copy)
//! ```

use crate::error::{Error, Result};
use crate::gpu::barrier::{image_barrier, memory_barrier, pipeline_barrier, Access};
use crate::gpu::buffer::{DynamicBuffer, TEXEL_BYTES};
use crate::gpu::pipeline::group_count;
use crate::gpu::timestamps::Timestamps;
use crate::gpu::{
    Buffer, BufferDesc, Context, ContextOptions, DeviceInfo, Image, ImageDesc, ValidationLog,
};
use crate::gpu_types::{
    GpuCullFrame, GpuCullStats, GpuVertex, ShadePush, TonemapPush, BLOCKS_PER_TILE, BLOCK_SIZE,
    CULL_CLUSTERED, CULL_NONE, CULL_TILED, NO_TEXTURE, TONEMAP_CLAMP, TONEMAP_REINHARD,
};
use crate::passes::compute::ComputePass;
use crate::passes::cull::{self as cull_pass, CullBuffers, CullPasses};
use crate::passes::gbuffer::{self, Draw, GbufferPass};
use crate::passes::{shade, tonemap};
use crate::scene::{Camera, Light, Material, Scene};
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

    /// Checks the settings against `info`'s device: image size (its largest image
    /// and its memory), ε and exposure. [`Renderer::draw`] does this first.
    pub fn validate_for(&self, info: &DeviceInfo) -> Result<()> {
        check_size(info, self.width, self.height, self.read_gbuffer)?;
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

/// Bytes of device memory per pixel: the G-buffer's five colour attachments
/// (4 × RGBA32F + R32UI), depth (D32), HDR (RGBA32F), LDR (RGBA8) and the HDR + LDR
/// readback buffers.
const BYTES_PER_PIXEL: u64 = 4 * 16 + 4 + 4 + 16 + 4 + 16 + 4;
/// More bytes per pixel when the G-buffer is read back too.
const GBUFFER_READBACK_BYTES_PER_PIXEL: u64 = 4 * 16 + 4;

/// Checks an image size against the device's largest image and its memory.
fn check_size(info: &DeviceInfo, width: u32, height: u32, read_gbuffer: bool) -> Result<()> {
    let max = info.max_image_dimension_2d;
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > max {
            return Err(Error::invalid(
                name,
                format!("{v} is not in 1..={max} (the device's largest image)"),
            ));
        }
    }
    let per_pixel = BYTES_PER_PIXEL
        + if read_gbuffer {
            GBUFFER_READBACK_BYTES_PER_PIXEL
        } else {
            0
        };
    let bytes = u64::from(width) * u64::from(height) * per_pixel;
    if bytes > info.device_local_bytes {
        let gib = |b: u64| b as f64 / f64::from(1u32 << 30);
        return Err(Error::OutOfMemory(format!(
            "{width}×{height} needs {:.2} GiB of render targets and readback buffers \
             ({per_pixel} bytes per pixel); the device's memory is {:.2} GiB",
            gib(bytes),
            gib(info.device_local_bytes)
        )));
    }
    Ok(())
}

/// The G-buffer as read back: row-major, row 0 at the top.
#[derive(Clone, Debug)]
pub struct GBuffer {
    /// World-space position; w = 1 where geometry covers the pixel, else 0.
    pub position: Vec<[f32; 4]>,
    /// World-space unit normal (xyz).
    pub normal: Vec<[f32; 4]>,
    /// Material index, [`crate::NO_MATERIAL`] where nothing is drawn.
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
    framebuffers: gbuffer::Framebuffers,
    cull: Option<CullBuffers>,
    readback: Option<Readback>,
}

/// The scene on the device, and the host copy it was made from.
struct Resident {
    scene: Scene,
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
    kind_end: [u32; 4],
    /// One past the last culled point, spot and smooth-spot light.
    culled_end: [u32; 3],
    /// Every drawn vertex's colour is white.
    white_vertices: bool,
}

impl Resident {
    /// Whether a frame that does not read the G-buffer back may draw it lean
    /// (`gbuffer.rs`): [`Scene::needs_tangent_or_albedo`] is false (the vertex
    /// colours checked once, at upload).
    fn lean(&self) -> bool {
        self.white_vertices && !self.scene.materials_need_tangent_or_albedo()
    }
}

/// Host-visible copies of the results, kept with the targets.
struct Readback {
    hdr: Buffer,
    ldr: Buffer,
    /// Made on the first frame that reads the G-buffer back.
    gbuffer: Option<[Buffer; 5]>,
}

/// Device memory in use, from the allocator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MemoryUsage {
    /// Live allocations.
    pub allocations: usize,
    /// Bytes in live allocations.
    pub allocated_bytes: u64,
    /// Bytes of device memory blocks the allocator holds.
    pub reserved_bytes: u64,
}

/// Renders scenes on one device.
///
/// Create it once. [`Renderer::set_scene`] uploads a scene (geometry, textures,
/// materials, lights); then, frame after frame, [`Renderer::update_lights`],
/// [`Renderer::update_materials`] and [`Renderer::set_camera`] change it in place
/// and [`Renderer::draw`] renders it. Buffers are reallocated only when lights or
/// materials outnumber every earlier count, and render targets only when the size
/// changes ([`Renderer::resize`]). [`Renderer::render`] does both steps for one
/// scene.
///
/// ```no_run
/// use lightsum::{ContextOptions, RenderSettings, Renderer, Scene};
/// let mut renderer = Renderer::new(&ContextOptions::default())?;
/// let mut scene = Scene::default_scene();
/// renderer.set_scene(&scene)?;
/// for frame in 0..100 {
///     for light in &mut scene.lights {
///         light.intensity *= 0.99;
///     }
///     renderer.update_lights(&scene.lights)?;
///     let image = renderer.draw(&RenderSettings::new(320, 180))?;
///     println!("frame {frame}: {:?}", image.timings);
/// }
/// # Ok::<(), lightsum::Error>(())
/// ```
pub struct Renderer {
    gbuffer: Option<GbufferPass>,
    shade: Option<ComputePass>,
    tonemap: Option<ComputePass>,
    cull: Option<CullPasses>,
    timestamps: Option<Timestamps>,
    sampler: vk::Sampler,
    targets: Option<Targets>,
    resident: Option<Resident>,
    ctx: Context,
}

const STAMPS: u32 = 8;

/// The shaders' `CULL_*` constant of a mode.
fn cull_mode_constant(mode: CullMode) -> u32 {
    match mode {
        CullMode::Naive => CULL_NONE,
        CullMode::Tiled => CULL_TILED,
        CullMode::Clustered => CULL_CLUSTERED,
    }
}

/// The pipelines a frame uses, borrowed from the renderer.
struct Passes<'a> {
    gbuffer: &'a GbufferPass,
    shade: &'a ComputePass,
    /// The variant of `shade` for this frame.
    shade_pipeline: vk::Pipeline,
    /// Whether this frame draws the G-buffer lean (and `shade_pipeline` reads it so).
    lean: bool,
    tonemap: &'a ComputePass,
    cull: &'a CullPasses,
    timestamps: Option<&'a Timestamps>,
    sampler: vk::Sampler,
}

impl Renderer {
    /// Opens a device (see [`ContextOptions`]) and builds every pipeline.
    pub fn new(options: &ContextOptions) -> Result<Self> {
        Self::with_context(Context::new(options)?)
    }

    /// A renderer on the caller's Vulkan device (see [`crate::interop`]).
    ///
    /// # Safety
    /// The handles in `device` must be valid and belong together (the device made
    /// from the physical device of the instance, the queue from that device and
    /// family), must outlive the renderer, and the caller must not use the queue from
    /// another thread while a renderer method runs. The renderer destroys only what
    /// it created.
    pub unsafe fn from_vulkan(
        device: crate::interop::VulkanDevice,
        options: &ContextOptions,
    ) -> Result<Self> {
        Self::with_context(unsafe { Context::from_external(device, options) }?)
    }

    fn with_context(ctx: Context) -> Result<Self> {
        let mut r = Self {
            gbuffer: None,
            shade: None,
            tonemap: None,
            cull: None,
            timestamps: None,
            sampler: vk::Sampler::null(),
            targets: None,
            resident: None,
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

    /// Arms a fault for the next matching call, replacing any armed one (`None`
    /// disarms); for tests of the error paths. See [`FaultInjection`].
    ///
    /// [`FaultInjection`]: crate::FaultInjection
    #[doc(hidden)]
    pub fn inject_fault(&self, fault: Option<crate::FaultInjection>) {
        self.ctx.faults.arm(fault);
    }

    /// Device memory in use now.
    pub fn memory_usage(&self) -> MemoryUsage {
        let report = self.ctx.allocator().generate_report();
        MemoryUsage {
            allocations: report.allocations.len(),
            allocated_bytes: report.total_allocated_bytes,
            reserved_bytes: report.total_capacity_bytes,
        }
    }

    /// Uploads `scene` and renders it: [`Renderer::set_scene`] then [`Renderer::draw`].
    pub fn render(&mut self, scene: &Scene, settings: &RenderSettings) -> Result<Frame> {
        settings.validate_for(self.ctx.info())?;
        self.set_scene(scene)?;
        self.draw(settings)
    }

    /// Validates `scene` and uploads all of it, replacing the previous scene.
    pub fn set_scene(&mut self, scene: &Scene) -> Result<()> {
        scene.validate()?;
        self.check_light_buffer(scene.lights.len())?;
        let resident = self.upload(scene.clone())?;
        if let Some(old) = self.resident.replace(resident) {
            self.destroy_resident(old);
        }
        Ok(())
    }

    /// The scene as uploaded and updated, if one was set.
    pub fn scene(&self) -> Option<&Scene> {
        self.resident.as_ref().map(|r| &r.scene)
    }

    fn resident_mut(&mut self) -> Result<&mut Resident> {
        self.resident.as_mut().ok_or_else(|| {
            Error::invalid(
                "scene",
                "no scene was uploaded; call Renderer::set_scene first",
            )
        })
    }

    /// Replaces every light of the uploaded scene. The light buffer is rewritten in
    /// place on the next draw; it grows only when there are more lights than ever.
    pub fn update_lights(&mut self, lights: &[Light]) -> Result<()> {
        crate::scene::check_lights_count(lights.len())?;
        crate::scene::check_lights(lights)?;
        self.check_light_buffer(lights.len())?;
        let r = self.resident_mut()?;
        r.scene.lights.clear();
        r.scene.lights.extend_from_slice(lights);
        r.lights_written = None;
        Ok(())
    }

    /// Replaces the uploaded scene's materials; every object's material index must
    /// stay in range and every texture index must name an uploaded texture.
    pub fn update_materials(&mut self, materials: &[Material]) -> Result<()> {
        self.resident_mut()?;
        let (ctx, r) = (&self.ctx, self.resident.as_mut().expect("checked"));
        crate::scene::check_material_count(materials.len())?;
        crate::scene::check_materials(materials, r.scene.textures.len())?;
        if let Some((i, o)) = r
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
        // The object buffer holds each object's texture layer, and the draws choose
        // their pipeline by it: a change of texture rewrites both, allocated before
        // anything changes so that a failure leaves the scene as it was.
        let retextured = r
            .scene
            .objects
            .iter()
            .any(|o| materials[o.material].texture != r.scene.materials[o.material].texture);
        let rewritten = if retextured {
            let objects = r.scene.gpu_objects_with(materials);
            let [buffer] = ctx.create_buffers_with_data([(
                "scene.objects",
                bytemuck::cast_slice(&objects),
                vk::BufferUsageFlags::STORAGE_BUFFER,
            )])?;
            Some((buffer, objects))
        } else {
            None
        };
        r.scene.materials.clear();
        r.scene.materials.extend_from_slice(materials);
        r.materials_stale = true;
        if let Some((buffer, objects)) = rewritten {
            ctx.destroy_buffer(std::mem::replace(&mut r.objects, buffer));
            for d in &mut r.draws {
                d.textured = objects[d.object as usize].texture != NO_TEXTURE;
            }
        }
        Ok(())
    }

    /// Moves the uploaded scene's camera.
    pub fn set_camera(&mut self, camera: Camera) -> Result<()> {
        crate::scene::check_camera(&camera)?;
        self.resident_mut()?.scene.camera = camera;
        Ok(())
    }

    /// Makes the render targets `width`×`height` now (a draw of another size does
    /// it too). Fails with [`Error::OutOfMemory`] when the targets cannot fit in the
    /// device's memory.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        check_size(self.ctx.info(), width, height, false)?;
        self.ensure_targets(width, height)
    }

    /// Renders the uploaded scene and reads the result back.
    ///
    /// Where no surface needs the tangent or albedo attachment
    /// ([`Scene::needs_tangent_or_albedo`]) and `settings.read_gbuffer` is false, the
    /// frame leaves both out of the G-buffer pass (about a quarter of that pass on
    /// llvmpipe, which is memory bound); the image is the same.
    pub fn draw(&mut self, settings: &RenderSettings) -> Result<Frame> {
        settings.validate_for(self.ctx.info())?;
        self.resident_mut()?;
        self.ensure_targets(settings.width, settings.height)?;
        if settings.read_gbuffer {
            self.ensure_gbuffer_readback()?;
        }
        self.write_scene_updates(&settings.culling)?;
        let lean = !settings.read_gbuffer && self.resident.as_ref().is_some_and(Resident::lean);
        let constants = self.shade_constants(settings.culling.mode, lean);
        let shade_pipeline = self
            .shade
            .as_mut()
            .expect("built")
            .variant(&self.ctx, &constants)?;
        self.run_frame(settings, shade_pipeline, lean)
    }

    /// The shade pass's specialization constants for the uploaded scene: the models
    /// its materials use, the kinds of global lights and of culled lists it has,
    /// whether it culls (see `shade.comp`), whether a light's term returns early
    /// where it is zero (on GPUs, not on CPU devices: `lighting.glsl`'s `EARLY_OUT`),
    /// and whether the G-buffer is drawn lean.
    fn shade_constants(&self, mode: CullMode, lean: bool) -> [u32; 6] {
        let culling = mode != CullMode::Naive;
        let r = self.resident.as_ref().expect("checked by draw");
        let e = r.kind_end;
        let c = r.culled_end;
        let bits = |counts: &[u32]| {
            counts
                .iter()
                .enumerate()
                .fold(0, |mask, (i, &n)| mask | (u32::from(n > 0) << i))
        };
        let global = bits(&[e[0], e[1] - e[0], e[2] - e[1], e[3] - e[2]]);
        let lists = if culling {
            bits(&[c[0] - e[3], c[1] - c[0], c[2] - c[1]])
        } else {
            0
        };
        [
            r.scene.used_models_mask(),
            global,
            lists,
            cull_mode_constant(mode),
            u32::from(!self.ctx.info().is_cpu()),
            u32::from(lean),
        ]
    }

    fn check_light_buffer(&self, count: usize) -> Result<()> {
        let light_bytes = (count * std::mem::size_of::<crate::gpu_types::GpuLight>()) as u64;
        let max_range = u64::from(self.ctx.info().max_storage_buffer_range);
        if light_bytes > max_range {
            return Err(Error::Unsupported(format!(
                "{count} lights need {light_bytes} bytes of light buffer; this device binds at most {max_range}"
            )));
        }
        let texels = light_bytes.div_ceil(TEXEL_BYTES);
        let max_texels = u64::from(self.ctx.info().max_texel_buffer_elements);
        if texels > max_texels {
            return Err(Error::Unsupported(format!(
                "{count} lights need {texels} texels of light buffer; this device's texel buffers hold at most {max_texels}"
            )));
        }
        Ok(())
    }

    /// Writes lights and materials that changed (or whose layout the culling
    /// settings change) into their buffers.
    fn write_scene_updates(&mut self, culling: &Culling) -> Result<()> {
        let ctx = &self.ctx;
        let r = self.resident.as_mut().expect("checked by the caller");
        let cull = culling.mode != CullMode::Naive;
        let key = (cull, culling.epsilon.to_bits());
        if r.lights_written != Some(key) {
            let gpu = r.scene.gpu_lights(cull, culling.epsilon);
            ctx.write_dynamic_buffer(&mut r.lights, bytemuck::cast_slice(&gpu.lights))?;
            r.kind_end = gpu.kind_end;
            r.culled_end = gpu.culled_end;
            r.lights_written = Some(key);
        }
        if r.materials_stale {
            let gpu = r.scene.gpu_materials();
            ctx.write_dynamic_buffer(&mut r.materials, bytemuck::cast_slice(&gpu))?;
            r.materials_stale = false;
        }
        Ok(())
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
        let framebuffers = pass.create_framebuffers(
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
            framebuffers: gbuffer::Framebuffers::default(),
            cull: None,
            readback: None,
        };
        let framebuffers = match framebuffers {
            Ok(f) => f,
            Err(e) => {
                self.destroy_targets(targets);
                return Err(e);
            }
        };
        let targets = Targets {
            framebuffers,
            ..targets
        };
        let cull = match CullBuffers::new(ctx, width, height) {
            Ok(c) => c,
            Err(e) => {
                self.destroy_targets(targets);
                return Err(e);
            }
        };
        let targets = Targets {
            cull: Some(cull),
            ..targets
        };
        let pixels = u64::from(width) * u64::from(height);
        match ctx.create_buffers([
            ("readback.hdr", BufferDesc::readback(pixels * 16)),
            ("readback.ldr", BufferDesc::readback(pixels * 4)),
        ]) {
            Ok([hdr, ldr]) => {
                self.targets = Some(Targets {
                    readback: Some(Readback {
                        hdr,
                        ldr,
                        gbuffer: None,
                    }),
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

    fn ensure_gbuffer_readback(&mut self) -> Result<()> {
        let t = self.targets.as_mut().expect("ensured");
        let readback = t.readback.as_mut().expect("made with the targets");
        if readback.gbuffer.is_some() {
            return Ok(());
        }
        let pixels = u64::from(t.width) * u64::from(t.height);
        let desc = |bytes_per_pixel: u64| BufferDesc::readback(pixels * bytes_per_pixel);
        readback.gbuffer = Some(self.ctx.create_buffers([
            ("readback.position", desc(16)),
            ("readback.normal", desc(16)),
            ("readback.material", desc(4)),
            ("readback.tangent", desc(16)),
            ("readback.albedo", desc(16)),
        ])?);
        Ok(())
    }

    fn upload(&self, scene: Scene) -> Result<Resident> {
        let ctx = &self.ctx;
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut ranges = Vec::with_capacity(scene.meshes.len());
        // Per mesh: its index range and, where closed and wound outward, its box.
        let mut closed = Vec::with_capacity(scene.meshes.len());
        // Per mesh: whether its vertices are all white.
        let mut white = Vec::with_capacity(scene.meshes.len());
        for mesh in &scene.meshes {
            ranges.push((
                indices.len() as u32,
                mesh.indices.len() as u32,
                vertices.len() as i32,
            ));
            closed.push(mesh.bounds().filter(|_| mesh.is_closed_outward()));
            white.push(mesh.is_white());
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
                let (first_index, index_count, vertex_offset) = ranges[o.mesh];
                Draw {
                    first_index,
                    index_count,
                    vertex_offset,
                    object: i as u32,
                    textured: objects[i].texture != NO_TEXTURE,
                    closed_bounds: closed[o.mesh].and_then(|b| gbuffer::world_box(b, o.transform)),
                }
            })
            .filter(|d| d.index_count > 0)
            .collect();
        let white_vertices = scene.objects.iter().all(|o| white[o.mesh]);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let [vertices, indices, objects] = ctx.create_buffers_with_data([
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
        ])?;
        let destroy_static = |buffers: [Buffer; 3]| buffers.map(|b| ctx.destroy_buffer(b));
        // Written on the first draw, when the culling settings are known.
        let light_bytes =
            (scene.lights.len() * std::mem::size_of::<crate::gpu_types::GpuLight>()) as u64;
        // Read as storage buffers, and as texel buffers where lanes read different ones.
        let texels = storage | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let dynamic = ctx
            .create_dynamic_buffer(&vec![0; light_bytes as usize], texels, "scene.lights")
            .and_then(|lights| {
                let materials = scene.gpu_materials();
                match ctx.create_dynamic_buffer(
                    bytemuck::cast_slice(&materials),
                    texels,
                    "scene.materials",
                ) {
                    Ok(m) => Ok((lights, m)),
                    Err(e) => {
                        ctx.destroy_dynamic_buffer(lights);
                        Err(e)
                    }
                }
            });
        let (lights, materials) = match dynamic {
            Ok(d) => d,
            Err(e) => {
                destroy_static([vertices, indices, objects]);
                return Err(e);
            }
        };
        let (width, height, layers) = scene.texture_layers();
        let layer_refs: Vec<&[u8]> = layers.iter().map(Vec::as_slice).collect();
        let textures = match ctx.create_sampled_array(
            ImageDesc::new_2d(width, height, gbuffer::TEXTURE_FORMAT),
            &layer_refs,
            "scene.textures",
        ) {
            Ok(t) => t,
            Err(e) => {
                destroy_static([vertices, indices, objects]);
                ctx.destroy_dynamic_buffer(lights);
                ctx.destroy_dynamic_buffer(materials);
                return Err(e);
            }
        };
        Ok(Resident {
            scene,
            textures,
            vertices,
            indices,
            objects,
            materials,
            lights,
            draws,
            materials_stale: false,
            lights_written: None,
            kind_end: [0; 4],
            culled_end: [0; 3],
            white_vertices,
        })
    }

    fn run_frame(
        &mut self,
        settings: &RenderSettings,
        shade_pipeline: vk::Pipeline,
        lean: bool,
    ) -> Result<Frame> {
        let ctx = &self.ctx;
        let t = self.targets.as_mut().expect("ensured");
        let buffers = self.resident.as_ref().expect("checked by draw");
        let scene = &buffers.scene;
        let readback = t.readback.take().expect("made with the targets");
        let frame = Self::record_and_submit(
            ctx,
            Passes {
                gbuffer: self.gbuffer.as_ref().expect("built"),
                shade: self.shade.as_ref().expect("built"),
                shade_pipeline,
                lean,
                tonemap: self.tonemap.as_ref().expect("built"),
                cull: self.cull.as_ref().expect("built"),
                timestamps: self.timestamps.as_ref(),
                sampler: self.sampler,
            },
            t,
            scene,
            settings,
            buffers,
            &readback,
        );
        t.readback = Some(readback);
        frame
    }

    #[allow(clippy::too_many_arguments)]
    fn record_and_submit(
        ctx: &Context,
        passes: Passes<'_>,
        t: &mut Targets,
        scene: &Scene,
        settings: &RenderSettings,
        buffers: &Resident,
        readback: &Readback,
    ) -> Result<Frame> {
        let (gbuffer_pass, shade_pass, tonemap_pass, cull_passes) =
            (passes.gbuffer, passes.shade, passes.tonemap, passes.cull);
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
            mode: cull_mode_constant(mode),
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
            passes.sampler,
        );
        let position = t.gbuffer[POSITION].view;
        cull_passes.tile_bounds.bind(
            ctx,
            &[position],
            &[cb.tile_boxes.raw, cb.stats.raw, cb.frame.raw, cb.boxes.raw],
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
        let light_view = buffers.lights.view.expect("made with texel usage");
        let material_view = buffers.materials.view.expect("made with texel usage");
        let bind_bin = |cb: &CullBuffers| {
            cull_passes.bin.bind_with_views(
                ctx,
                &[],
                &[
                    cb.occupied.raw,
                    cb.counts.raw,
                    cb.list.raw,
                    cb.stats.raw,
                    cb.frame.raw,
                    cb.survivors.raw,
                ],
                &[
                    light_view,
                    cb.tile_boxes_view,
                    cb.index_views.offsets,
                    cb.survivors_view,
                ],
            )
        };
        if culling {
            cb.ensure_survivors(ctx, culled_count)?;
        }
        bind_bin(cb);

        let stamps = passes.timestamps;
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
        // Count: one invocation per (culled light, chunk of cells); fill: per
        // (survivor, chunk).
        let bin_groups = |lights: u32, cells: u32| {
            [
                lights.div_ceil(64).max(1),
                cells.div_ceil(cull_pass::CELLS_PER_INVOCATION).max(1),
                1,
            ]
        };
        // A light's cells are at most all of them.
        let bin_y = tiles * slices;
        // Count, then fill.
        let bin_pipelines = cull_passes.bin_variants[usize::from(mode == CullMode::Clustered)];

        // Submission 1: G-buffer, then counting the lists.
        ctx.submit_and_wait("frame.gbuffer_and_count", |cmd| {
            if let Some(s) = stamps {
                s.reset(ctx, cmd);
            }
            stamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, 0);
            gbuffer_pass.record(
                ctx,
                cmd,
                t.framebuffers,
                vk::Extent2D {
                    width: w,
                    height: h,
                },
                buffers.vertices.raw,
                buffers.indices.raw,
                &buffers.draws,
                camera,
                aspect,
                passes.lean,
            );
            if passes.lean {
                // The shade pass's bindings include the two attachments a lean frame
                // leaves out; it does not read them, but they must be in its layout.
                let unused = [TANGENT, ALBEDO].map(|i| {
                    let after = Access {
                        stage: vk::PipelineStageFlags::TRANSFER | compute,
                        ..Access::NONE
                    };
                    image_barrier(t.gbuffer[i].raw, color, after, Access::COMPUTE_READ)
                });
                pipeline_barrier(d, cmd, transfer | compute, compute, &[], &unused);
            }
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
                // One invocation per tile.
                let groups = (cb.tiles[0] * cb.tiles[1]).div_ceil(64);
                cull_passes
                    .tile_bounds
                    .dispatch(ctx, cmd, &[], [groups, 1, 1]);
                after_compute(cmd);
                if mode == CullMode::Clustered {
                    cull_passes.occupancy.dispatch_image(ctx, cmd, &[], w, h);
                    after_compute(cmd);
                }
                cull_passes.bin.dispatch_with(
                    ctx,
                    cmd,
                    bin_pipelines[0],
                    &[],
                    bin_groups(culled_count, bin_y),
                );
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
        // The longest of the shade pass's loops decides how many dispatches it takes.
        let e = buffers.kind_end;
        let longest_global = [e[0], e[1] - e[0], e[2] - e[1], e[3] - e[2]]
            .into_iter()
            .max()
            .unwrap_or(0);
        let longest = longest_global.max(stats.max_count);
        let dispatches = longest.div_ceil(shade::LIGHTS_PER_DISPATCH).max(1);
        if culling {
            // The lists are read as texel buffers: each must fit the device's limit.
            let refined = u64::from(stats.total) * u64::from(BLOCKS_PER_TILE);
            let max_texels = u64::from(ctx.info().max_texel_buffer_elements);
            if refined > max_texels {
                return Err(Error::Unsupported(format!(
                    "this frame's light lists need {refined} entries; this device's texel buffers hold at most {max_texels} (use fewer or smaller lights, or a lower resolution)"
                )));
            }
            let before = cb.list.raw;
            cb.ensure_list(ctx, u64::from(stats.total))?;
            if cb.list.raw != before {
                bind_bin(cb);
            }
        }
        if mode == CullMode::Tiled {
            cb.ensure_refined_chunks(ctx, dispatches)?;
        }
        shade_pass.bind_with_views(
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
                cb.offsets.raw,
                cb.counts.raw,
                cb.stats.raw,
                cb.frame.raw,
                cb.refined_counts.raw,
            ],
            &[
                material_view,
                light_view,
                cb.index_views.list,
                cb.index_views.refined,
            ],
        );
        if mode == CullMode::Tiled {
            cull_passes.refine.bind_with_views(
                ctx,
                &[],
                &[
                    cb.boxes.raw,
                    cb.counts.raw,
                    cb.offsets.raw,
                    cb.refined.raw,
                    cb.refined_counts.raw,
                    cb.frame.raw,
                ],
                &[light_view, cb.index_views.list],
            );
        }
        tonemap_pass.bind(ctx, &[t.hdr.view, t.ldr.view], &[]);

        let shade_push = |k: u32| ShadePush {
            camera_position: camera.position.to_array(),
            chunk_end: (k + 1) * shade::LIGHTS_PER_DISPATCH,
            ambient: scene.ambient.to_array(),
            material_count: scene.materials.len() as u32,
            background: scene.background.to_array(),
            width: w,
            height: h,
            chunk_begin: k * shade::LIGHTS_PER_DISPATCH,
            chunk: k,
            _pad: 0,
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
                cull_passes.bin.dispatch_with(
                    ctx,
                    cmd,
                    bin_pipelines[1],
                    &[],
                    bin_groups(stats.survivors, bin_y),
                );
                after_compute(cmd);
                if mode == CullMode::Tiled {
                    // One invocation per (kind, block) and chunk of the shade dispatches.
                    let x = (cb.blocks * u64::from(cull_pass::CULLED_KINDS)).div_ceil(64);
                    cull_passes.refine.dispatch(
                        ctx,
                        cmd,
                        bytemuck::bytes_of(&shade::LIGHTS_PER_DISPATCH),
                        [x as u32, dispatches, 1],
                    );
                    after_compute(cmd);
                }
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
                shade_pass.dispatch_with(
                    ctx,
                    cmd,
                    passes.shade_pipeline,
                    bytemuck::bytes_of(&shade_push(k)),
                    [group_count(w, BLOCK_SIZE), group_count(h, BLOCK_SIZE), 1],
                );
            }
            stamp(cmd, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 5);

            hdr_after_shade(Access::COMPUTE_READ);
            tonemap_pass.dispatch_image(ctx, cmd, bytemuck::bytes_of(&tonemap_push), w, h);
            // Test-only (crate::test_hooks, LIGHTSUM_TEST_SLOW_PASS=tonemap:N): the same
            // idempotent dispatch N times in all, each after a barrier on the LDR image it
            // rewrites, so the bench tests see a slower pass.
            for _ in 1..crate::test_hooks::slow_pass_repeats("tonemap") {
                let b = image_barrier(
                    t.ldr.raw,
                    color,
                    Access::COMPUTE_WRITE,
                    Access::COMPUTE_WRITE,
                );
                pipeline_barrier(d, cmd, compute, compute, &[], &[b]);
                tonemap_pass.dispatch_image(ctx, cmd, bytemuck::bytes_of(&tonemap_push), w, h);
            }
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
            // Copied only when asked for (a lean frame leaves two attachments as
            // they were).
            let gbuffer_readback = readback.gbuffer.as_ref().filter(|_| settings.read_gbuffer);
            if gbuffer_readback.is_some() {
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
            if let Some(buffers) = gbuffer_readback {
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
        let gbuffer = readback
            .gbuffer
            .as_ref()
            .filter(|_| settings.read_gbuffer)
            .map(|b| GBuffer {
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

    fn destroy_resident(&self, r: Resident) {
        for buffer in [r.vertices, r.indices, r.objects] {
            self.ctx.destroy_buffer(buffer);
        }
        self.ctx.destroy_dynamic_buffer(r.materials);
        self.ctx.destroy_dynamic_buffer(r.lights);
        self.ctx.destroy_image(r.textures);
    }

    fn destroy_targets(&self, t: Targets) {
        t.framebuffers.destroy(&self.ctx);
        for i in t.gbuffer.into_iter().chain([t.depth, t.hdr, t.ldr]) {
            self.ctx.destroy_image(i);
        }
        if let Some(c) = t.cull {
            c.destroy(&self.ctx);
        }
        if let Some(r) = t.readback {
            self.ctx.destroy_buffer(r.hdr);
            self.ctx.destroy_buffer(r.ldr);
            for b in r.gbuffer.into_iter().flatten() {
                self.ctx.destroy_buffer(b);
            }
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
        if let Some(r) = self.resident.take() {
            self.destroy_resident(r);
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
