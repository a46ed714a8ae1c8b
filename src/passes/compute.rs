//! What the compute passes share: one pipeline, one descriptor set, push constants,
//! and a 2D dispatch over the image in 8×8 workgroups.

use crate::error::Result;
use crate::gpu::pipeline::{group_count, Binding, PipelineLayout};
use crate::gpu::Context;
use ash::vk;
use std::collections::HashMap;

/// Workgroup edge of the image passes (`local_size_x/y` in the shaders).
pub const TILE: u32 = 8;

// Tiles are made of whole workgroups of the image passes.
const _: () = assert!(crate::gpu_types::TILE_SIZE % TILE == 0);

/// Specialized pipelines kept at most; beyond, the cache starts again.
const MAX_VARIANTS: usize = 64;

/// A compute pipeline over one descriptor set, and the specialized variants of it
/// built so far.
pub struct ComputePass {
    layout: PipelineLayout,
    pipeline: vk::Pipeline,
    push_size: u32,
    spirv: &'static [u8],
    name: String,
    variants: HashMap<Vec<u32>, vk::Pipeline>,
}

impl ComputePass {
    /// Builds the pipeline of `spirv` with the given bindings and push-constant size.
    pub fn new(
        ctx: &Context,
        spirv: &'static [u8],
        bindings: &[Binding],
        push_size: u32,
        name: &str,
    ) -> Result<Self> {
        let layout =
            ctx.create_pipeline_layout(bindings, push_size, vk::ShaderStageFlags::COMPUTE, name)?;
        match ctx.create_compute_pipeline(spirv, layout.layout, name) {
            Ok(pipeline) => Ok(Self {
                layout,
                pipeline,
                push_size,
                spirv,
                name: name.to_string(),
                variants: HashMap::new(),
            }),
            Err(e) => {
                ctx.destroy_pipeline_layout(layout);
                Err(e)
            }
        }
    }

    /// The pipeline with specialization constants `constants`, built on first use.
    /// The GPU must be idle (lightsum waits for every submission): a full cache is
    /// emptied.
    pub fn variant(&mut self, ctx: &Context, constants: &[u32]) -> Result<vk::Pipeline> {
        if let Some(&p) = self.variants.get(constants) {
            return Ok(p);
        }
        if self.variants.len() >= MAX_VARIANTS {
            for (_, p) in self.variants.drain() {
                ctx.destroy_pipeline(p);
            }
        }
        let name = format!("{}{constants:x?}", self.name);
        let p = ctx.create_specialized_compute_pipeline(
            self.spirv,
            self.layout.layout,
            &name,
            constants,
        )?;
        self.variants.insert(constants.to_vec(), p);
        Ok(p)
    }

    /// Points the bindings at resources, storage images and buffers each in binding order.
    pub fn bind(&self, ctx: &Context, images: &[vk::ImageView], buffers: &[vk::Buffer]) {
        self.bind_with_views(ctx, images, buffers, &[]);
    }

    /// [`ComputePass::bind`], with texel buffer views (in binding order) as well.
    pub fn bind_with_views(
        &self,
        ctx: &Context,
        images: &[vk::ImageView],
        buffers: &[vk::Buffer],
        views: &[vk::BufferView],
    ) {
        ctx.write_descriptors(&self.layout, images, buffers, &[], views);
    }

    /// Records a dispatch of `groups` workgroups with `push` as push constants.
    pub fn dispatch(&self, ctx: &Context, cmd: vk::CommandBuffer, push: &[u8], groups: [u32; 3]) {
        self.dispatch_with(ctx, cmd, self.pipeline, push, groups);
    }

    /// [`ComputePass::dispatch`] with `pipeline`, this pass's own or a variant of it.
    pub fn dispatch_with(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        pipeline: vk::Pipeline,
        push: &[u8],
        groups: [u32; 3],
    ) {
        debug_assert_eq!(push.len() as u32, self.push_size);
        let d = &ctx.device;
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.layout.layout,
                0,
                &[self.layout.set],
                &[],
            );
            if !push.is_empty() {
                d.cmd_push_constants(
                    cmd,
                    self.layout.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    push,
                );
            }
            d.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }

    /// Records a dispatch covering a `width`×`height` image in [`TILE`]² groups.
    pub fn dispatch_image(
        &self,
        ctx: &Context,
        cmd: vk::CommandBuffer,
        push: &[u8],
        width: u32,
        height: u32,
    ) {
        self.dispatch(
            ctx,
            cmd,
            push,
            [group_count(width, TILE), group_count(height, TILE), 1],
        );
    }

    /// Destroys the pipeline, its variants and its layout.
    pub fn destroy(self, ctx: &Context) {
        for (_, p) in self.variants {
            ctx.destroy_pipeline(p);
        }
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_pipeline_layout(self.layout);
    }
}
