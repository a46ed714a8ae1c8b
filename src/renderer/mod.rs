//! The renderer: a scene uploaded once and updated in place, drawn frame after frame.
//!
//! ```text
//! scene ──upload──▶ resident (geometry, textures, materials, lights)
//!                     │
//! frame:  G-buffer ─▶ cull (count │ host sizes the lists │ fill) ─▶ shade ─▶ tonemap ─▶ readback
//! ```
//!
//! `settings` holds what a frame is asked for, `resident` the scene on the device,
//! `targets` the images of one size, and `frame` the recording of a frame as a list
//! of passes (`crate::passes`), whose barriers the recorder derives.

mod frame;
pub mod gbuffer_codec;
mod lists;
mod resident;
mod roofline;
mod settings;
mod srgb_encode;
mod targets;

pub use frame::{Frame, GBuffer, PassTimings};
#[doc(hidden)]
pub use lists::{LightLists, SLICE_MARGIN};
pub use settings::{
    CullMode, Culling, FarField, RenderSettings, ToneOperator, Tonemap, AUTO_NAIVE_LIGHTS,
    AUTO_NAIVE_PAIRS,
};

use crate::error::{Error, Result};
use crate::gpu::timestamps::Timestamps;
use crate::gpu::{Context, ContextOptions, DeviceInfo, ValidationLog};
use crate::passes::cull::CullPasses;
use crate::passes::farfield::{FarfieldPass, FarfieldVariant, BLOCK_CUT_MIN_LANES};
use crate::passes::gbuffer::GbufferPass;
use crate::passes::shade::ShadePass;
use crate::passes::tonemap::TonemapPass;
use crate::passes::tree::TreePass;
use crate::scene::{Camera, Light, Material, Scene};
use resident::Resident;
use settings::check_size;
use std::sync::Arc;
use targets::Targets;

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
    tree: Option<TreePass>,
    farfield: Option<FarfieldPass>,
    gbuffer: Option<GbufferPass>,
    shade: Option<ShadePass>,
    tonemap: Option<TonemapPass>,
    cull: Option<CullPasses>,
    timestamps: Option<Timestamps>,
    targets: Option<Targets>,
    resident: Option<Resident>,
    ctx: Context,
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
            tree: None,
            farfield: None,
            gbuffer: None,
            shade: None,
            tonemap: None,
            cull: None,
            timestamps: None,
            targets: None,
            resident: None,
            ctx,
        };
        // On error, Drop destroys whatever was built so far.
        r.gbuffer = Some(GbufferPass::new(&r.ctx)?);
        r.shade = Some(ShadePass::new(&r.ctx)?);
        r.tonemap = Some(TonemapPass::new(&r.ctx)?);
        r.cull = Some(CullPasses::new(&r.ctx)?);
        r.tree = Some(TreePass::new(&r.ctx)?);
        r.farfield = Some(FarfieldPass::new(&r.ctx)?);
        r.timestamps = Timestamps::new(&r.ctx, frame::STAMPS, "frame.timestamps")?;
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
        resident::check_material_texels(
            scene.materials.len(),
            self.ctx.info().max_texel_buffer_elements,
        )?;
        let resident = Resident::upload(&self.ctx, scene.clone())?;
        if let Some(old) = self.resident.replace(resident) {
            old.destroy(&self.ctx);
        }
        Ok(())
    }

    /// Bytes of device memory the resident scene's material textures take (each
    /// at its own size, with its mip chain, once per encoding it is sampled in), if
    /// a scene was set.
    pub fn texture_bytes(&self) -> Option<u64> {
        self.resident.as_ref().map(Resident::texture_bytes)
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
        r.lights_changed();
        Ok(())
    }

    /// Replaces the uploaded scene's materials; every object's material index must
    /// stay in range and every texture index must name an uploaded texture.
    pub fn update_materials(&mut self, materials: &[Material]) -> Result<()> {
        self.resident_mut()?;
        resident::check_material_texels(
            materials.len(),
            self.ctx.info().max_texel_buffer_elements,
        )?;
        let r = self.resident.as_mut().expect("checked");
        r.update_materials(&self.ctx, materials)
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
        check_size(self.ctx.info(), width, height, Default::default(), false)?;
        self.ensure_targets(width, height)
    }

    /// Renders the uploaded scene and reads back what `settings` asks for
    /// ([`RenderSettings::read_hdr`], [`RenderSettings::read_ldr`],
    /// [`RenderSettings::read_gbuffer`]).
    ///
    /// Where no surface needs the tangent or albedo attachment
    /// ([`Scene::needs_tangent_or_albedo`]) and `settings.read_gbuffer` is false, the
    /// frame leaves both out of the G-buffer pass (about a quarter of that pass on
    /// llvmpipe, which is memory bound); the image is the same. The optional pbr
    /// and emissive attachments are in the G-buffer only where an object's material
    /// has a metallic-roughness or emissive map (`docs/gbuffer.md`).
    pub fn draw(&mut self, settings: &RenderSettings) -> Result<Frame> {
        settings.validate_for(self.ctx.info())?;
        self.resident_mut()?;
        self.ensure_targets(settings.width, settings.height)?;
        let t = self.targets.as_mut().expect("ensured");
        t.ensure_readback(&self.ctx, settings.outputs())?;
        let plan = self.plan(settings)?;
        let gbuffer = self.gbuffer.as_mut().expect("built");
        gbuffer.prepare(&self.ctx, plan.layout)?;
        let t = self.targets.as_mut().expect("ensured");
        t.ensure_layout(&self.ctx, gbuffer, plan.layout)?;
        if settings.read_gbuffer {
            t.ensure_optional_readback(&self.ctx, plan.layout)?;
        }
        if plan.mode != CullMode::Naive {
            t.ensure_bound(&self.ctx)?;
        }
        let passes = frame::FramePasses {
            tree: self.tree.as_ref().expect("built"),
            gbuffer: self.gbuffer.as_ref().expect("built"),
            cull: self.cull.as_ref().expect("built"),
            shade: self.shade.as_ref().expect("built"),
            farfield: self.farfield.as_ref().expect("built"),
            tonemap: self.tonemap.as_ref().expect("built"),
            timestamps: self.timestamps.as_ref(),
        };
        let r = self.resident.as_mut().expect("checked");
        let frame = frame::draw(&self.ctx, &passes, t, r, settings, &plan)?;
        if plan.build_tree {
            r.tree_is_built();
        }
        Ok(frame)
    }

    /// Test-only: [`Renderer::draw`] of a tiled or clustered frame, and the light
    /// lists its shade pass summed, read back ([`LightLists`]).
    #[doc(hidden)]
    pub fn draw_reading_lists(&mut self, settings: &RenderSettings) -> Result<(Frame, LightLists)> {
        let frame = self.draw(settings)?;
        if !frame.culling.lists() {
            return Err(Error::invalid(
                "culling",
                format!("a {} frame has no light lists", frame.culling.name()),
            ));
        }
        let t = self.targets.as_ref().expect("drawn");
        let r = self.resident.as_ref().expect("drawn");
        let lists = lists::read(&self.ctx, t, r, frame.culling, &settings.culling)?;
        Ok((frame, lists))
    }

    /// Decides the frame: the mode ([`CullMode::Auto`] resolved), the light buffer's
    /// layout written for it, the G-buffer's layout, the shade and far-field variants, and
    /// whether the light trees must be (re)built.
    fn plan(&mut self, settings: &RenderSettings) -> Result<frame::FramePlan> {
        let culling = &settings.culling;
        let r = self.resident.as_mut().expect("checked by draw");
        let (lights, pixels) = (
            r.scene.lights.len(),
            u64::from(settings.width) * u64::from(settings.height),
        );
        // Naive whatever the far field: then the lights are written for naive shading.
        let cull = culling.mode.resolve(lights, pixels, true) != CullMode::Naive;
        r.write_updates(&self.ctx, cull, culling)?;
        let mode = culling.mode.resolve(lights, pixels, r.far_field_zero);
        if mode != CullMode::Naive {
            let max_groups = self.ctx.info().max_compute_work_group_count[0];
            resident::check_light_dispatch(r.culled_lights(), max_groups)?;
        }
        let layout = r.gbuffer_layout(settings.read_gbuffer);
        let early_out = !self.ctx.info().is_cpu();
        let constants = r.shade_constants(mode, layout, early_out);
        let pass = self.shade.as_mut().expect("built");
        // Rolled loops load their lights directly on CPU devices (DIRECT_ROLLED).
        let direct = u32::from(self.ctx.info().is_cpu());
        let with_lanes = |lanes: u32| [&constants[..], &[lanes, direct]].concat();
        // On a CPU device whose subgroups have at most 8 lanes, the variant with the
        // shared loops' batches unrolled where the loops are long (shade.comp,
        // UNROLL_LANES), in batches of frame::UNROLL_BATCH lights; both where the
        // count pass decides.
        let lanes = self.ctx.info().subgroup_size;
        let can_unroll = self.ctx.info().is_cpu() && lanes <= frame::MAX_UNROLL_LANES;
        let batch = lanes.min(frame::UNROLL_BATCH);
        let loops = if can_unroll {
            frame::shade_loops(r, mode)
        } else {
            frame::ShadeLoops::Rolled
        };
        let (shade, shade_unrolled) = match loops {
            frame::ShadeLoops::Rolled => (pass.variant(&self.ctx, &with_lanes(0))?, None),
            frame::ShadeLoops::Unrolled => (pass.variant(&self.ctx, &with_lanes(batch))?, None),
            frame::ShadeLoops::ByLists => {
                let (rolled, unrolled) = (with_lanes(0), with_lanes(batch));
                let [a, b] = pass.variants(&self.ctx, [&rolled, &unrolled])?;
                (a, Some(b))
            }
        };
        let cuts = match mode {
            CullMode::Lightcuts => r.culled_kinds() != 0,
            CullMode::Tiled | CullMode::Clustered => !r.far_field_zero,
            CullMode::Naive | CullMode::Auto => false,
        };
        let (farfield, build_tree) = if cuts {
            let build = r.prepare_tree(&self.ctx)?;
            let variant = FarfieldVariant {
                models: r.scene.used_models_mask(),
                kinds: r.culled_kinds(),
                near_field: mode.lists(),
                bound_only: mode.lists() && culling.far_field == FarField::Drop,
                early_out,
                lean: layout.lean,
                pbr: layout.pbr,
                block_cuts: false,
                fallback: false,
                subgroup_blocks: false,
                unroll_lanes: if can_unroll { lanes } else { 0 },
            };
            let pass = self.farfield.as_mut().expect("built");
            // Block cuts where the subgroups are wide enough and some surface is
            // Lambert: the block pass, and the per-pixel cuts of the blocks it
            // leaves as the fallback pass.
            let lambert = variant.models & (1 << crate::gpu_types::MODEL_LAMBERT) != 0;
            let cut = if mode == CullMode::Lightcuts && lanes >= BLOCK_CUT_MIN_LANES && lambert {
                let blocks = FarfieldVariant {
                    block_cuts: true,
                    subgroup_blocks: self.ctx.info().is_cpu()
                        && lanes == crate::gpu_types::BLOCK_SIZE
                        && !crate::test_hooks::workgroup_blocks(),
                    ..variant
                };
                let fallback = FarfieldVariant {
                    fallback: true,
                    ..variant
                };
                let [b, f] = pass.variants(&self.ctx, [&blocks, &fallback])?;
                frame::FarfieldPlan {
                    pipeline: b,
                    fallback: Some(f),
                    cut_cap: fallback.cut_cap(),
                }
            } else {
                frame::FarfieldPlan {
                    pipeline: pass.variant(&self.ctx, &variant)?,
                    fallback: None,
                    cut_cap: variant.cut_cap(),
                }
            };
            (Some(cut), build)
        } else {
            (None, false)
        };
        Ok(frame::FramePlan {
            mode,
            layout,
            shade,
            shade_unrolled,
            build_tree,
            farfield,
            error: culling.error,
        })
    }

    fn check_light_buffer(&self, count: usize) -> Result<()> {
        let light_bytes = (count * std::mem::size_of::<crate::gpu_types::GpuLight>()) as u64;
        let max_range = u64::from(self.ctx.info().max_storage_buffer_range);
        if light_bytes > max_range {
            return Err(Error::Unsupported(format!(
                "{count} lights need {light_bytes} bytes of light buffer; this device binds at most {max_range}"
            )));
        }
        resident::check_texel_buffer(
            count,
            "lights",
            "light",
            light_bytes,
            self.ctx.info().max_texel_buffer_elements,
        )
    }

    fn ensure_targets(&mut self, width: u32, height: u32) -> Result<()> {
        if let Some(t) = &self.targets {
            if t.width == width && t.height == height {
                return Ok(());
            }
        }
        if let Some(t) = self.targets.take() {
            t.destroy(&self.ctx);
        }
        let pass = self.gbuffer.as_ref().expect("built in new");
        self.targets = Some(Targets::new(&self.ctx, pass, width, height)?);
        Ok(())
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        unsafe {
            let _ = self.ctx.device.device_wait_idle();
        }
        if let Some(t) = self.targets.take() {
            t.destroy(&self.ctx);
        }
        if let Some(r) = self.resident.take() {
            r.destroy(&self.ctx);
        }
        if let Some(t) = self.timestamps.take() {
            t.destroy(&self.ctx);
        }
        if let Some(p) = self.tonemap.take() {
            p.destroy(&self.ctx);
        }
        if let Some(p) = self.farfield.take() {
            p.destroy(&self.ctx);
        }
        if let Some(p) = self.tree.take() {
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
