//! The light trees of the far field, built on the device (`tree.comp`, `tree.glsl`):
//! per culled kind, a complete binary tree over the kind's lights, which the upload
//! sorts in Morton order of their position, so that a node's lights lie close
//! together. One dispatch per level, from the deepest to the root: O(lights) work, in
//! log2(lights) dispatches. Rebuilt whenever the lights are written.
//!
//! Reads: the light buffer, the tree layout ([`GpuTreeInfo`]). Writes: the nodes, as
//! RGBA32UI texels of a storage texel buffer (read back as a uniform texel buffer).

use super::compute::ComputePass;
use crate::error::{Error, Result};
use crate::gpu::bind::{bindings, Texels};
use crate::gpu::recorder::Recorder;
use crate::gpu::{shaders, Buffer, BufferDesc, Context};
use crate::gpu_types::{GpuTreeInfo, GpuTreeKind, NODE_BYTES, NODE_TEXELS};
use ash::vk;

bindings! {
    /// What the build reads and writes.
    pub struct TreeBindings {
        light_texels: texels,
        nodes: storage_texels,
        tree: buffer,
    }
}

/// The tree-building pipeline.
pub struct TreePass(ComputePass);

impl TreePass {
    /// Builds the pipeline.
    pub fn new(ctx: &Context) -> Result<Self> {
        ComputePass::new::<TreeBindings>(ctx, &shaders::TREE_COMP, "tree").map(Self)
    }

    /// Records the build of every kind's tree of `info`, level by level.
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        bindings: &TreeBindings<'a>,
        info: &GpuTreeInfo,
    ) -> Result<()> {
        let depth = info
            .kinds
            .iter()
            .map(|k| k.leaves.max(1).ilog2())
            .max()
            .unwrap_or(0);
        let pass = &self.0;
        for level in (0..depth).rev() {
            let groups = [(1u32 << level).div_ceil(super::compute::LINE), 3, 1];
            pass.dispatch(
                rec,
                pass.pipeline(),
                bindings,
                bytemuck::bytes_of(&level),
                groups,
            )?;
        }
        Ok(())
    }

    /// Destroys the pipeline.
    pub fn destroy(self, ctx: &Context) {
        self.0.destroy(ctx);
    }
}

/// Where each culled kind's lights and nodes are: kind k's lights are
/// `[ends[k], ends[k + 1])` of the light buffer.
pub fn tree_info(ends: [u32; 4]) -> GpuTreeInfo {
    let mut base = 0;
    let kinds = std::array::from_fn(|k| {
        let count = ends[k + 1] - ends[k];
        // A root needs two leaf slots: one light still gets node 1.
        let leaves = if count == 0 {
            0
        } else {
            count.next_power_of_two().max(2)
        };
        let kind = GpuTreeKind {
            first_light: ends[k],
            count,
            leaves,
            node_base: base,
        };
        base += leaves;
        kind
    });
    GpuTreeInfo { kinds }
}

/// Nodes `info` needs (each kind's `leaves` slots: nodes 1 .. leaves, and 0 unused).
pub fn node_count(info: &GpuTreeInfo) -> u64 {
    info.kinds.iter().map(|k| u64::from(k.leaves)).sum()
}

/// The nodes and the tree layout on the device.
pub struct TreeBuffers {
    /// [`NODE_BYTES`] per node; grown when a scene needs more.
    pub nodes: Buffer,
    /// `nodes` as RGBA32UI texels.
    pub view: vk::BufferView,
    /// [`GpuTreeInfo`], written by the host.
    pub info: Buffer,
}

impl TreeBuffers {
    /// Buffers for `nodes` nodes.
    pub fn new(ctx: &Context, nodes: u64) -> Result<Self> {
        // Written and read as texels: a texel view may be far larger than a storage
        // buffer's range (lavapipe: 128 M texels, 2 GiB, against 128 MiB).
        let texels =
            vk::BufferUsageFlags::STORAGE_TEXEL_BUFFER | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let bytes = nodes.max(1) * NODE_BYTES;
        check_limits(ctx, nodes)?;
        let [nodes, info] = ctx.create_buffers([
            ("tree.nodes", BufferDesc::gpu_only(bytes, texels)),
            (
                "tree.info",
                BufferDesc::upload(
                    std::mem::size_of::<GpuTreeInfo>() as u64,
                    vk::BufferUsageFlags::STORAGE_BUFFER,
                ),
            ),
        ])?;
        match ctx.create_texel_view(&nodes, "tree.nodes.view") {
            Ok(view) => Ok(Self { nodes, view, info }),
            Err(e) => {
                ctx.destroy_buffer(nodes);
                ctx.destroy_buffer(info);
                Err(e)
            }
        }
    }

    /// Whether the buffers hold `nodes` nodes.
    pub fn holds(&self, nodes: u64) -> bool {
        self.nodes.desc.size >= nodes.max(1) * NODE_BYTES
    }

    /// Writes the layout the next build and cuts use.
    pub fn write_info(&mut self, info: &GpuTreeInfo) {
        self.info.mapped_mut().expect("upload memory is mapped")
            [..std::mem::size_of::<GpuTreeInfo>()]
            .copy_from_slice(bytemuck::bytes_of(info));
    }

    /// The nodes, as texels.
    pub fn node_texels(&self) -> Texels<'_> {
        Texels {
            buffer: &self.nodes,
            view: self.view,
        }
    }

    /// Destroys the buffers.
    pub fn destroy(self, ctx: &Context) {
        unsafe { ctx.device.destroy_buffer_view(self.view, None) };
        ctx.destroy_buffer(self.nodes);
        ctx.destroy_buffer(self.info);
    }
}

/// The node buffer must fit the device's texel-buffer size.
fn check_limits(ctx: &Context, nodes: u64) -> Result<()> {
    let max = ctx.info().max_texel_buffer_elements;
    let texels = nodes * u64::from(NODE_TEXELS);
    if texels > u64::from(max) {
        return Err(Error::Unsupported(format!(
            "the light trees need {nodes} nodes ({texels} texels of 16 bytes); this device's texel buffers hold at most {max}",
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_gets_a_power_of_two_of_leaves_after_the_one_before() {
        // 3 lights before the culled ones; 5 points, no spots, 1 smooth spot (which
        // gets two leaf slots, so that its tree has a root).
        let info = tree_info([3, 8, 8, 9]);
        let k = info.kinds;
        assert_eq!(
            (k[0].first_light, k[0].count, k[0].leaves, k[0].node_base),
            (3, 5, 8, 0)
        );
        assert_eq!((k[1].count, k[1].leaves), (0, 0));
        assert_eq!(
            (k[2].first_light, k[2].count, k[2].leaves, k[2].node_base),
            (8, 1, 2, 8)
        );
        assert_eq!(node_count(&info), 10);
    }
}
