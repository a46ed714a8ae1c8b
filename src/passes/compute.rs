//! What the compute passes share: one pipeline (and its specialized variants) over
//! one descriptor set whose bindings come from the shader, push constants, and a
//! dispatch that declares what it reads and writes from those bindings.

use crate::error::Result;
use crate::gpu::bind::{Bindings, BoundSet};
use crate::gpu::pipeline::group_count;
use crate::gpu::recorder::{Recorder, Use};
use crate::gpu::shaders::Shader;
use crate::gpu::{Buffer, Context};
use ash::vk;
use std::collections::HashMap;

/// Workgroup edge of the image passes (`local_size_x/y` in the shaders).
pub const TILE: u32 = 8;

/// Workgroup size of the passes that run one invocation per item of a list
/// (`local_size_x` of `bin.comp`, `refine.comp`, `tree.comp`).
pub const LINE: u32 = 64;

// Tiles are made of whole workgroups of the image passes.
const _: () = assert!(crate::gpu_types::TILE_SIZE % TILE == 0);

/// How a dispatch reads its workgroup counts from a buffer.
const INDIRECT_READ: Use = Use::new(
    vk::PipelineStageFlags::DRAW_INDIRECT,
    vk::AccessFlags::INDIRECT_COMMAND_READ,
    vk::ImageLayout::GENERAL,
);

/// A dispatch's workgroup counts: given, or in a buffer at an offset.
enum Groups {
    Direct([u32; 3]),
    Indirect(vk::Buffer, u64),
}

/// Specialized pipelines kept at most; beyond, the cache starts again.
const MAX_VARIANTS: usize = 64;

/// A compute pipeline over one descriptor set, and the specialized variants of it
/// built so far.
pub struct ComputePass {
    set: BoundSet,
    /// Null for a pass made by [`ComputePass::specialized`].
    pipeline: vk::Pipeline,
    shader: &'static Shader,
    name: String,
    variants: HashMap<Vec<u32>, vk::Pipeline>,
}

impl ComputePass {
    /// Builds the pipeline of `shader` with default specialization constants, binding
    /// the resources of `B` (checked against the shader's bindings).
    pub fn new<'a, B: Bindings<'a>>(
        ctx: &Context,
        shader: &'static Shader,
        name: &str,
    ) -> Result<Self> {
        let mut pass = Self::specialized::<B>(ctx, shader, name)?;
        match ctx.create_compute_pipeline(shader, pass.set.layout.layout, name, &[]) {
            Ok(pipeline) => {
                pass.pipeline = pipeline;
                Ok(pass)
            }
            Err(e) => {
                pass.destroy(ctx);
                Err(e)
            }
        }
    }

    /// The descriptor set of `shader` for the resources of `B`, without a pipeline
    /// yet: for passes that only ever dispatch [`ComputePass::variant`]s. Creating a
    /// pipeline is most of a renderer's start on lavapipe (spirv_to_nir and NIR's
    /// passes over the whole shader before specialization removes most of it): the
    /// default pipelines of `shade.comp` and `farfield.comp`, which no frame
    /// dispatched, took 0.7-0.9 s and 2.1-2.3 s of every `Renderer::new`.
    pub fn specialized<'a, B: Bindings<'a>>(
        ctx: &Context,
        shader: &'static Shader,
        name: &str,
    ) -> Result<Self> {
        let set = BoundSet::new::<B>(ctx, name, &[shader], vk::ShaderStageFlags::COMPUTE)?;
        Ok(Self {
            set,
            pipeline: vk::Pipeline::null(),
            shader,
            name: name.to_string(),
            variants: HashMap::new(),
        })
    }

    /// The pipeline with default specialization constants (not for a pass made by
    /// [`ComputePass::specialized`]).
    pub fn pipeline(&self) -> vk::Pipeline {
        assert!(
            self.pipeline != vk::Pipeline::null(),
            "{}: a specialized pass has no default pipeline",
            self.name
        );
        self.pipeline
    }

    /// The pipeline with specialization constants `constants`, built on first use.
    /// The GPU must be idle (lightsum waits for every submission): a full cache is
    /// emptied.
    pub fn variant(&mut self, ctx: &Context, constants: &[u32]) -> Result<vk::Pipeline> {
        if let Some(&p) = self.variants.get(constants) {
            return Ok(p);
        }
        self.make_room(ctx, 1);
        let name = format!("{}{constants:x?}", self.name);
        let p =
            ctx.create_compute_pipeline(self.shader, self.set.layout.layout, &name, constants)?;
        self.variants.insert(constants.to_vec(), p);
        Ok(p)
    }

    /// The variants for several sets of constants at once, none of which a later one
    /// evicts from the cache (as [`variant`](Self::variant) may, once it is full).
    pub fn variants<const N: usize>(
        &mut self,
        ctx: &Context,
        constants: [&[u32]; N],
    ) -> Result<[vk::Pipeline; N]> {
        let missing = constants
            .iter()
            .filter(|c| !self.variants.contains_key(**c))
            .count();
        self.make_room(ctx, missing);
        let mut out = [vk::Pipeline::null(); N];
        for (o, c) in out.iter_mut().zip(constants) {
            *o = self.variant(ctx, c)?;
        }
        Ok(out)
    }

    /// Empties a cache that cannot take `new` more variants.
    fn make_room(&mut self, ctx: &Context, new: usize) {
        if new > 0 && self.variants.len() + new > MAX_VARIANTS {
            for (_, p) in self.variants.drain() {
                ctx.destroy_pipeline(p);
            }
        }
    }

    /// Records a dispatch of `groups` workgroups of `pipeline` (this pass's own or a
    /// variant) with `push` as push constants, reading and writing `bindings` as the
    /// shader declares: the recorder adds the barriers that implies.
    pub fn dispatch<'a, B: Bindings<'a>>(
        &self,
        rec: &mut Recorder<'a>,
        pipeline: vk::Pipeline,
        bindings: &B,
        push: &[u8],
        groups: [u32; 3],
    ) -> Result<()> {
        self.record(rec, pipeline, bindings, push, Groups::Direct(groups))
    }

    /// [`ComputePass::dispatch`] with the workgroup counts that an earlier command
    /// wrote to `args` at byte `offset` (a `VkDispatchIndirectCommand`).
    pub fn dispatch_indirect<'a, B: Bindings<'a>>(
        &self,
        rec: &mut Recorder<'a>,
        pipeline: vk::Pipeline,
        bindings: &B,
        push: &[u8],
        args: &Buffer,
        offset: u64,
    ) -> Result<()> {
        rec.use_buffer(args, INDIRECT_READ);
        let groups = Groups::Indirect(args.raw, offset);
        self.record(rec, pipeline, bindings, push, groups)
    }

    fn record<'a, B: Bindings<'a>>(
        &self,
        rec: &mut Recorder<'a>,
        pipeline: vk::Pipeline,
        bindings: &B,
        push: &[u8],
        groups: Groups,
    ) -> Result<()> {
        debug_assert_eq!(push.len() as u32, self.shader.push_constant_bytes);
        self.set.bind(rec, bindings)?;
        rec.flush();
        let (d, cmd, layout) = (&rec.ctx().device, rec.cmd(), self.set.layout.layout);
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                layout,
                0,
                &[self.set.layout.set],
                &[],
            );
            if !push.is_empty() {
                d.cmd_push_constants(cmd, layout, vk::ShaderStageFlags::COMPUTE, 0, push);
            }
            match groups {
                Groups::Direct([x, y, z]) => d.cmd_dispatch(cmd, x, y, z),
                Groups::Indirect(buffer, offset) => d.cmd_dispatch_indirect(cmd, buffer, offset),
            }
        }
        Ok(())
    }

    /// [`ComputePass::dispatch`] of this pass's own pipeline covering a
    /// `width`×`height` image in [`TILE`]² groups.
    pub fn dispatch_image<'a, B: Bindings<'a>>(
        &self,
        rec: &mut Recorder<'a>,
        bindings: &B,
        push: &[u8],
        width: u32,
        height: u32,
    ) -> Result<()> {
        let groups = [group_count(width, TILE), group_count(height, TILE), 1];
        self.dispatch(rec, self.pipeline(), bindings, push, groups)
    }

    /// Destroys the pipeline, its variants and its layout.
    pub fn destroy(self, ctx: &Context) {
        for (_, p) in self.variants {
            ctx.destroy_pipeline(p);
        }
        if self.pipeline != vk::Pipeline::null() {
            ctx.destroy_pipeline(self.pipeline);
        }
        self.set.destroy(ctx);
    }
}
