//! What the compute passes share: one pipeline, one descriptor set, push constants,
//! and a 2D dispatch over the image in 8×8 workgroups.

use crate::error::Result;
use crate::gpu::pipeline::{group_count, Binding, PipelineLayout};
use crate::gpu::Context;
use ash::vk;

/// Workgroup edge of the image passes (`local_size_x/y` in the shaders).
pub const TILE: u32 = 8;

/// A compute pipeline over one descriptor set.
pub struct ComputePass {
    layout: PipelineLayout,
    pipeline: vk::Pipeline,
    push_size: u32,
}

impl ComputePass {
    /// Builds the pipeline of `spirv` with the given bindings and push-constant size.
    pub fn new(
        ctx: &Context,
        spirv: &[u8],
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
            }),
            Err(e) => {
                ctx.destroy_pipeline_layout(layout);
                Err(e)
            }
        }
    }

    /// Points the bindings at resources, storage images and buffers each in binding order.
    pub fn bind(&self, ctx: &Context, images: &[vk::ImageView], buffers: &[vk::Buffer]) {
        ctx.write_descriptors(&self.layout, images, buffers, &[]);
    }

    /// Records a dispatch of `groups` workgroups with `push` as push constants.
    pub fn dispatch(&self, ctx: &Context, cmd: vk::CommandBuffer, push: &[u8], groups: [u32; 3]) {
        debug_assert_eq!(push.len() as u32, self.push_size);
        let d = &ctx.device;
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.pipeline);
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

    /// Destroys the pipeline and its layout.
    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline(self.pipeline);
        ctx.destroy_pipeline_layout(self.layout);
    }
}
