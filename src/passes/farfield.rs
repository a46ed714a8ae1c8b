//! The far field (`farfield.comp`): every pixel sums a cut of the light trees and
//! writes the cut's certified error bound. In lightcuts mode the cut holds every
//! attenuated light; tiled and clustered take from it only the lights their lists
//! leave out (those beyond their culling range), or, dropping those, bound them.
//!
//! Reads: the G-buffer, materials, lights, tree nodes and layout, and the HDR image
//! the shade pass wrote. Writes: the HDR image (adding the cut's estimates) and the
//! error-bound image (RGB bound, alpha the cut's node count, negative where the cap
//! stopped refinement).

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::bind::bindings;
use crate::gpu::pipeline::group_count;
use crate::gpu::recorder::Recorder;
use crate::gpu::{shaders, Context};
use crate::gpu_types::{FarfieldPush, BLOCK_SIZE};
use crate::passes::gbuffer::GbufferReads;
use ash::vk;

/// Error-bound image format: RGB bound, alpha node count.
pub const BOUND_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// Loop iterations a far-field invocation may spend on its walks in all: llvmpipe
/// ends a shader's loops after 65535 iterations per invocation (one limiter for every
/// loop, `LP_MAX_TGSI_LOOP_ITERATIONS`), and 1023 are left for the loops outside the
/// walks.
pub const WALK_BUDGET: u32 = 64512;

/// The iterations a tree's walks may take beyond their caps: the depth (below 32,
/// node indices being 32-bit) once for the estimate pass and twice for the cut.
pub const WALK_TAIL: u32 = 3 * 32;

/// Nodes the estimate pass (`farfield.comp`'s `ESTIMATE_CAP`) visits in one tree at
/// most.
pub const ESTIMATE_CAP: u32 = 256;

/// Subgroups of at least this many invocations can run block cuts (`farfield.comp`
/// reduces a workgroup's per-subgroup values with one subgroup operation).
pub const BLOCK_CUT_MIN_LANES: u32 = 8;

/// Loop iterations one tree's block cuts take at most (`farfield.comp`, subgroups of
/// at least [`BLOCK_CUT_MIN_LANES`]): two cuts (the coarse one for the estimate, and
/// the one it resumes), each of at most 33 rounds (one per tree level) whose loops
/// over their frontiers, which hold at most twice [`BLOCK_CAP`] nodes in all
/// (every node evaluated is kept or has two children evaluated), take them 8 at a
/// time with one iteration more per round; the loops over a cut's nodes for the
/// first frontier and for the curvature; and one pixel's loops over the cut
/// ([`BLOCK_SUM_LOOPS`]).
pub const BLOCK_CUT_LOOPS: u32 =
    2 * (33 + (2 * BLOCK_CAP / 8 + 33) + 2 * (BLOCK_CAP / 8 + 1)) + BLOCK_SUM_LOOPS;

/// Loop iterations a pixel's sum of a block cut takes at most: the two loops over
/// its listed nodes (the exact ones, and the others), 8 at a time.
const BLOCK_SUM_LOOPS: u32 = BLOCK_CAP / 8 + 2;

/// Nodes a block cut holds at most (`farfield.comp`'s BLOCK_CAP).
pub const BLOCK_CAP: u32 = 2048;

/// The groups a fallback block's Lambert pixels fall into: by their normal's
/// largest component and its sign (`farfield.comp`'s `normal_group`).
pub const NORMAL_GROUPS: u32 = 6;

/// The trees' block cuts a fallback block's groups take at most, in all
/// (`farfield.comp`'s GROUP_TREE_CUTS): every group present with one tree in use,
/// three with two, two with three.
pub const GROUP_TREE_CUTS: u32 = 6;

// The fallback pass's group cuts leave the pixels' walks a cap of at least 1,024
// nodes with every model and kind in use; the block pass's cuts of three trees fit.
const _: () = assert!(
    (WALK_BUDGET - GROUP_TREE_CUTS * BLOCK_CUT_LOOPS) / 21 >= 1024 + ESTIMATE_CAP + WALK_TAIL
);
const _: () = assert!(3 * BLOCK_CUT_LOOPS <= WALK_BUDGET);
// The subgroup block pass (one subgroup per block) sums each cut at its eight rows,
// and may take the fallback's group cuts after the whole block's three trees failed.
const _: () = assert!(
    (3 + GROUP_TREE_CUTS) * (BLOCK_CUT_LOOPS + (BLOCK_SIZE - 1) * BLOCK_SUM_LOOPS) + 4 * BLOCK_SIZE
        <= WALK_BUDGET
);
// With one tree every group present can share a cut.
const _: () = assert!(GROUP_TREE_CUTS >= NORMAL_GROUPS);

bindings! {
    /// What the far-field pass reads and writes.
    pub struct FarfieldBindings {
        gbuffer: group GbufferReads,
        hdr: buffer,
        bound: image,
        material_texels: texels,
        node_texels: texels,
        tree: buffer,
        ldr: buffer,
        fallback: buffer,
    }
}

/// Bytes of the fallback list for an image of `width` × `height` pixels: the
/// `VkDispatchIndirectCommand` (padded to 16 bytes) and a block ID per block.
pub fn fallback_bytes(width: u32, height: u32) -> u64 {
    let blocks =
        u64::from(group_count(width, BLOCK_SIZE)) * u64::from(group_count(height, BLOCK_SIZE));
    16 + 4 * blocks
}

/// How a frame's far field is cut (`farfield.comp`'s specialization constants).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FarfieldVariant {
    /// Models in use (bit per model).
    pub models: u32,
    /// Culled kinds with lights (bit per kind: point, spot, smooth spot).
    pub kinds: u32,
    /// The lists hold the lights within range: cut only the others.
    pub near_field: bool,
    /// Add nothing; bound what is left out.
    pub bound_only: bool,
    /// Light terms return early where zero (GPUs).
    pub early_out: bool,
    /// The G-buffer was drawn lean.
    pub lean: bool,
    /// The G-buffer has the optional pbr attachment.
    pub pbr: bool,
    /// The block pass: Lambert blocks share a cut (lightcuts, where subgroups have
    /// at least [`BLOCK_CUT_MIN_LANES`] invocations), the other blocks are listed
    /// for the [`fallback`](Self::fallback) pass.
    pub block_cuts: bool,
    /// The block pass with one subgroup per block, each invocation a column of it
    /// (CPU devices with subgroups of a block's width): the other subgroups of an
    /// 8×8 workgroup would run its cut masked, which costs llvmpipe a third of the
    /// far field.
    pub subgroup_blocks: bool,
    /// The fallback pass: the blocks the block pass listed, their Lambert pixels
    /// grouped by their normals' main axis ([`NORMAL_GROUPS`]), each group sharing
    /// a cut where it can, the other pixels cut on their own.
    pub fallback: bool,
    /// 0, or the subgroup's size (at most 8): the block cuts' batches unrolled, as
    /// the shade pass's.
    pub unroll_lanes: u32,
}

impl FarfieldVariant {
    /// Loop iterations a subgroup spends on one tree's certified walk before it
    /// stops refining: the cap on a pixel's cut. The walk's two loops (the descent on
    /// the bound alone, and the estimated nodes) both count; beyond the cap, at most
    /// the tree's depth more nodes are accepted unrefined, two iterations each, and
    /// the estimate pass's walk likewise takes at most the depth beyond
    /// [`ESTIMATE_CAP`]: [`WALK_TAIL`] for both. Each model in use and each tree has a
    /// walk of its own, so the walk budget is shared among them: from 2,720 with all
    /// seven models and three kinds (7 · 3 · (2720 + 256 + 96) = 64512) up to 64,160
    /// with one of each.
    /// In the fallback pass, the groups' block cuts may first take
    /// [`GROUP_TREE_CUTS`] · [`BLOCK_CUT_LOOPS`] iterations. (The block pass walks no
    /// pixel's cut.)
    pub fn cut_cap(&self) -> u32 {
        let trees = self.kinds.count_ones().max(1);
        let walks = self.models.count_ones().max(1) * trees;
        let blocks = if self.fallback {
            GROUP_TREE_CUTS * BLOCK_CUT_LOOPS
        } else {
            0
        };
        (WALK_BUDGET - blocks) / walks - ESTIMATE_CAP - WALK_TAIL
    }

    fn constants(&self) -> [u32; 12] {
        [
            self.models,
            self.kinds,
            u32::from(self.near_field),
            u32::from(self.bound_only),
            u32::from(self.early_out),
            u32::from(self.lean),
            u32::from(self.pbr),
            ESTIMATE_CAP,
            u32::from(self.block_cuts),
            self.unroll_lanes,
            u32::from(self.fallback),
            if self.subgroup_blocks { 1 } else { BLOCK_SIZE },
        ]
    }
}

/// The far-field pipeline and its specialized variants.
pub struct FarfieldPass(ComputePass);

impl FarfieldPass {
    /// The pass's descriptor set; its variants are built on first use.
    pub fn new(ctx: &Context) -> Result<Self> {
        ComputePass::specialized::<FarfieldBindings>(ctx, &shaders::FARFIELD_COMP, "farfield")
            .map(Self)
    }

    /// The pipeline of `variant`, built on first use.
    pub fn variant(&mut self, ctx: &Context, variant: &FarfieldVariant) -> Result<vk::Pipeline> {
        self.0.variant(ctx, &variant.constants())
    }

    /// The pipelines of two variants (a block pass and its fallback pass), neither
    /// evicting the other from the cache.
    pub fn variants(
        &mut self,
        ctx: &Context,
        variants: [&FarfieldVariant; 2],
    ) -> Result<[vk::Pipeline; 2]> {
        let [a, b] = variants.map(FarfieldVariant::constants);
        self.0.variants(ctx, [&a, &b])
    }

    /// Records the pass over the whole image: `pipeline`, a workgroup per block,
    /// then, where it is a block pass, `fallback` over the blocks it listed.
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        pipeline: vk::Pipeline,
        fallback: Option<vk::Pipeline>,
        bindings: &FarfieldBindings<'a>,
        push: &FarfieldPush,
    ) -> Result<()> {
        let groups = [
            group_count(push.width, BLOCK_SIZE),
            group_count(push.height, BLOCK_SIZE),
            1,
        ];
        let push = bytemuck::bytes_of(push);
        if fallback.is_some() {
            rec.update_buffer(bindings.fallback, bytemuck::bytes_of(&[0u32, 1, 1, 0]));
        }
        self.0.dispatch(rec, pipeline, bindings, push, groups)?;
        if let Some(fallback) = fallback {
            self.0
                .dispatch_indirect(rec, fallback, bindings, push, bindings.fallback, 0)?;
        }
        Ok(())
    }

    /// Destroys the pipelines.
    pub fn destroy(self, ctx: &Context) {
        self.0.destroy(ctx);
    }
}
