//! Light culling, all on the device: per-tile depth bounds and per-block bounding
//! boxes, cluster occupancy, then binning each culled light into the cells its
//! bounding sphere touches — count, prefix-sum, fill — and, tiled, refining each
//! tile's list per block, so building the lists costs O(lights + cells + entries)
//! and no list has a fixed capacity.
//!
//! Reads: the G-buffer position image, the light buffer. Writes: per-(cell, kind)
//! counts and offsets, the light-index list, per-block refined lists, and the frame's
//! statistics (depth range, total entries, longest segment), which the host reads to
//! size the lists.

use super::compute::ComputePass;
use crate::error::Result;
use crate::gpu::buffer::TEXEL_BYTES;
use crate::gpu::pipeline::Binding;
use crate::gpu::{shaders, Buffer, BufferDesc, Context};
use crate::gpu_types::{
    GpuCullFrame, GpuCullStats, BLOCKS_PER_TILE, CULL_CLUSTERED, CULL_TILED, TILE_SIZE,
};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Exponential depth slices of clustered culling.
pub const CLUSTER_SLICES: u32 = 24;
/// Cells of one light that one binning invocation visits (`CELLS_PER_INVOCATION`).
pub const CELLS_PER_INVOCATION: u32 = 32768;
/// Culled kinds per cell (point, spot, smooth spot).
pub const CULLED_KINDS: u32 = 3;

/// The culling pipelines.
pub struct CullPasses {
    /// Tile depth bounds.
    pub tile_bounds: ComputePass,
    /// Cluster occupancy.
    pub occupancy: ComputePass,
    /// Count and fill.
    pub bin: ComputePass,
    /// `bin` specialised per mode (tiled, clustered) and pass (count, fill).
    pub bin_variants: [[vk::Pipeline; 2]; 2],
    /// Prefix sum.
    pub scan: ComputePass,
    /// Tiled: each block's share of its tile's list.
    pub refine: ComputePass,
}

impl CullPasses {
    /// Builds the five pipelines.
    pub fn new(ctx: &Context) -> Result<Self> {
        let sb = Binding::COMPUTE_STORAGE_BUFFER;
        let img = Binding::COMPUTE_STORAGE_IMAGE;
        let tile_bounds = ComputePass::new(
            ctx,
            shaders::TILE_BOUNDS_COMP,
            &[img, sb, sb, sb, sb],
            0,
            "cull.tile_bounds",
        )?;
        let occupancy = match ComputePass::new(
            ctx,
            shaders::OCCUPANCY_COMP,
            &[img, sb, sb, sb],
            0,
            "cull.occupancy",
        ) {
            Ok(p) => p,
            Err(e) => {
                tile_bounds.destroy(ctx);
                return Err(e);
            }
        };
        // Binding 0: the lights, as a texel buffer.
        let texels = Binding::COMPUTE_TEXEL_BUFFER;
        // Refine: the lights, and the list (binding 4).
        let refine_bindings = [texels, sb, sb, sb, texels, sb, sb, sb];
        // Binding 1 too: the tile boxes; 4, the offsets; 9, the survivors.
        let bin_bindings = [texels, texels, sb, sb, texels, sb, sb, sb, sb, texels];
        let mut bin = match ComputePass::new(ctx, shaders::BIN_COMP, &bin_bindings, 0, "cull.bin") {
            Ok(p) => p,
            Err(e) => {
                tile_bounds.destroy(ctx);
                occupancy.destroy(ctx);
                return Err(e);
            }
        };
        let scan = match ComputePass::new(ctx, shaders::SCAN_COMP, &[sb; 4], 0, "cull.scan") {
            Ok(p) => p,
            Err(e) => {
                tile_bounds.destroy(ctx);
                occupancy.destroy(ctx);
                bin.destroy(ctx);
                return Err(e);
            }
        };
        let mut bin_variants = [[vk::Pipeline::null(); 2]; 2];
        for (m, mode) in [CULL_TILED, CULL_CLUSTERED].into_iter().enumerate() {
            for pass in 0..2 {
                match bin.variant(ctx, &[mode, pass]) {
                    Ok(p) => bin_variants[m][pass as usize] = p,
                    Err(e) => {
                        for p in [tile_bounds, occupancy, bin, scan] {
                            p.destroy(ctx);
                        }
                        return Err(e);
                    }
                }
            }
        }
        let refine = match ComputePass::new(
            ctx,
            shaders::REFINE_COMP,
            &refine_bindings,
            4,
            "cull.refine",
        ) {
            Ok(p) => p,
            Err(e) => {
                for p in [tile_bounds, occupancy, bin, scan] {
                    p.destroy(ctx);
                }
                return Err(e);
            }
        };
        Ok(Self {
            tile_bounds,
            occupancy,
            bin,
            bin_variants,
            scan,
            refine,
        })
    }

    /// Destroys the pipelines.
    pub fn destroy(self, ctx: &Context) {
        for p in [
            self.tile_bounds,
            self.occupancy,
            self.bin,
            self.scan,
            self.refine,
        ] {
            p.destroy(ctx);
        }
    }
}

/// R32_UINT views of the culling buffers read at indices that differ across lanes.
pub struct IndexViews {
    /// Of `offsets`.
    pub offsets: vk::BufferView,
    /// Of `list`.
    pub list: vk::BufferView,
    /// Of `refined`.
    pub refined: vk::BufferView,
}

impl IndexViews {
    fn new(ctx: &Context, offsets: &Buffer, list: &Buffer, refined: &Buffer) -> Result<Self> {
        let [offsets, list, refined] = crate::gpu::buffer::make_all(
            [
                (offsets, "cull.offsets.view"),
                (list, "cull.list.view"),
                (refined, "cull.refined.view"),
            ],
            |(b, name)| ctx.create_index_view(b, name),
            |v| unsafe { ctx.device.destroy_buffer_view(v, None) },
        )?;
        Ok(Self {
            offsets,
            list,
            refined,
        })
    }

    fn destroy(&self, ctx: &Context) {
        for v in [self.offsets, self.list, self.refined] {
            unsafe { ctx.device.destroy_buffer_view(v, None) };
        }
    }
}

/// The per-resolution culling buffers.
pub struct CullBuffers {
    /// Tiles across and down.
    pub tiles: [u32; 2],
    /// Per tile: the bounding box of its surface points (`struct BlockBox`).
    pub tile_boxes: Buffer,
    /// `tile_boxes` as a texel buffer (two texels per box), which the bin pass reads.
    pub tile_boxes_view: vk::BufferView,
    /// Per cluster: occupied flag.
    pub occupied: Buffer,
    /// Per (cell, kind): count.
    pub counts: Buffer,
    /// Per (cell, kind): offset into `list`.
    pub offsets: Buffer,
    /// Light indices; grown when a frame needs more.
    pub list: Buffer,
    /// Per block: the bounding box of its surface points (`struct BlockBox`).
    pub boxes: Buffer,
    /// Tiled: each block's refined lists, [`BLOCKS_PER_TILE`] × the list's size.
    pub refined: Buffer,
    /// `offsets`, `list` and `refined` as index texel buffers, which the passes that
    /// read them lane by lane use.
    pub index_views: IndexViews,
    /// Tiled: per (chunk, kind, block), the length of a refined list chunk.
    pub refined_counts: Buffer,
    /// Blocks across the tiles (`BLOCKS_PER_TILE` × tiles).
    pub blocks: u64,
    /// Count's survivor list (`uvec4` per light; see `bin.comp`), which fill reads.
    pub survivors: Buffer,
    /// `survivors` as a texel buffer.
    pub survivors_view: vk::BufferView,
    /// [`GpuCullStats`], read back by the host.
    pub stats: Buffer,
    /// [`GpuCullFrame`], written by the host each frame.
    pub frame: Buffer,
}

impl CullBuffers {
    /// Buffers for a `width`×`height` image.
    pub fn new(ctx: &Context, width: u32, height: u32) -> Result<Self> {
        let tiles = [width.div_ceil(TILE_SIZE), height.div_ceil(TILE_SIZE)];
        let tile_count = u64::from(tiles[0]) * u64::from(tiles[1]);
        let clusters = tile_count * u64::from(CLUSTER_SLICES);
        let slots = clusters * u64::from(CULLED_KINDS);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST
            | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let blocks = tile_count * u64::from(BLOCKS_PER_TILE);
        let [tile_boxes, occupied, counts, offsets, list, boxes, refined, refined_counts, survivors] =
            ctx.create_buffers([
                (
                    "cull.tile_boxes",
                    BufferDesc::gpu_only(tile_count * 32, storage),
                ),
                ("cull.occupied", BufferDesc::gpu_only(clusters * 4, storage)),
                ("cull.counts", BufferDesc::gpu_only(slots * 4, storage)),
                ("cull.offsets", BufferDesc::gpu_only(slots * 4, storage)),
                ("cull.list", BufferDesc::gpu_only(4096, storage)),
                ("cull.boxes", BufferDesc::gpu_only(blocks * 32, storage)),
                (
                    "cull.refined",
                    BufferDesc::gpu_only(4096 * u64::from(BLOCKS_PER_TILE), storage),
                ),
                (
                    "cull.refined_counts",
                    BufferDesc::gpu_only(blocks * u64::from(CULLED_KINDS) * 4, storage),
                ),
                ("cull.survivors", BufferDesc::gpu_only(4096, storage)),
            ])?;
        let extra = ctx.create_buffers([
            (
                "cull.stats",
                BufferDesc {
                    size: std::mem::size_of::<GpuCullStats>() as u64,
                    usage: storage,
                    location: MemoryLocation::GpuToCpu,
                },
            ),
            (
                "cull.frame",
                BufferDesc::upload(std::mem::size_of::<GpuCullFrame>() as u64, storage),
            ),
        ]);
        let made = extra.and_then(|[stats, frame]| {
            let views = ctx
                .create_texel_view(&tile_boxes, "cull.tile_boxes.view")
                .and_then(|v| match IndexViews::new(ctx, &offsets, &list, &refined) {
                    Ok(i) => Ok((v, i)),
                    Err(e) => {
                        unsafe { ctx.device.destroy_buffer_view(v, None) };
                        Err(e)
                    }
                });
            match views {
                Ok((view, index_views)) => Ok((stats, frame, view, index_views)),
                Err(e) => {
                    ctx.destroy_buffer(stats);
                    ctx.destroy_buffer(frame);
                    Err(e)
                }
            }
        });
        let (stats, frame, tile_boxes_view, index_views) = match made {
            Ok(b) => b,
            Err(e) => {
                for b in [
                    tile_boxes,
                    occupied,
                    counts,
                    offsets,
                    list,
                    boxes,
                    refined,
                    refined_counts,
                    survivors,
                ] {
                    ctx.destroy_buffer(b);
                }
                return Err(e);
            }
        };
        let mut buffers = Self {
            tiles,
            tile_boxes,
            tile_boxes_view,
            occupied,
            counts,
            offsets,
            list,
            boxes,
            refined,
            index_views,
            refined_counts,
            blocks,
            survivors,
            survivors_view: vk::BufferView::null(),
            stats,
            frame,
        };
        match ctx.create_texel_view(&buffers.survivors, "cull.survivors.view") {
            Ok(v) => buffers.survivors_view = v,
            Err(e) => {
                buffers.destroy(ctx);
                return Err(e);
            }
        }
        Ok(buffers)
    }

    /// Makes `survivors` hold an entry for each of `lights` culled lights (contents
    /// are not kept).
    pub fn ensure_survivors(&mut self, ctx: &Context, lights: u32) -> Result<()> {
        let bytes = (u64::from(lights) * TEXEL_BYTES).max(4096);
        if self.survivors.desc.size >= bytes {
            return Ok(());
        }
        let desc = BufferDesc::gpu_only(bytes, self.survivors.desc.usage);
        let survivors = ctx.create_buffer(desc, "cull.survivors")?;
        let view = match ctx.create_texel_view(&survivors, "cull.survivors.view") {
            Ok(v) => v,
            Err(e) => {
                ctx.destroy_buffer(survivors);
                return Err(e);
            }
        };
        unsafe { ctx.device.destroy_buffer_view(self.survivors_view, None) };
        self.survivors_view = view;
        ctx.destroy_buffer(std::mem::replace(&mut self.survivors, survivors));
        Ok(())
    }

    /// Makes `list` hold at least `entries` indices and `refined` as many per block of
    /// a tile (contents are not kept).
    pub fn ensure_list(&mut self, ctx: &Context, entries: u64) -> Result<()> {
        let bytes = (entries * 4).max(4096);
        if self.list.desc.size >= bytes {
            return Ok(());
        }
        // Grow by half again, so frames that slowly need more do not reallocate each time.
        let bytes = bytes + bytes / 2;
        let usage = self.list.desc.usage;
        let list = ctx.create_buffer(BufferDesc::gpu_only(bytes, usage), "cull.list")?;
        let refined = match ctx.create_buffer(
            BufferDesc::gpu_only(bytes * u64::from(BLOCKS_PER_TILE), usage),
            "cull.refined",
        ) {
            Ok(b) => b,
            Err(e) => {
                ctx.destroy_buffer(list);
                return Err(e);
            }
        };
        let views = match IndexViews::new(ctx, &self.offsets, &list, &refined) {
            Ok(v) => v,
            Err(e) => {
                ctx.destroy_buffer(list);
                ctx.destroy_buffer(refined);
                return Err(e);
            }
        };
        self.index_views.destroy(ctx);
        self.index_views = views;
        ctx.destroy_buffer(std::mem::replace(&mut self.list, list));
        ctx.destroy_buffer(std::mem::replace(&mut self.refined, refined));
        Ok(())
    }

    /// Makes `refined_counts` hold `chunks` chunks of every (kind, block).
    pub fn ensure_refined_chunks(&mut self, ctx: &Context, chunks: u32) -> Result<()> {
        let bytes = self.blocks * u64::from(CULLED_KINDS) * 4 * u64::from(chunks.max(1));
        if self.refined_counts.desc.size >= bytes {
            return Ok(());
        }
        let desc = BufferDesc::gpu_only(bytes, self.refined_counts.desc.usage);
        let counts = ctx.create_buffer(desc, "cull.refined_counts")?;
        ctx.destroy_buffer(std::mem::replace(&mut self.refined_counts, counts));
        Ok(())
    }

    /// The statistics the last culling passes wrote.
    pub fn read_stats(&self) -> GpuCullStats {
        bytemuck::pod_read_unaligned(
            &self.stats.mapped().expect("readback memory is mapped")
                [..std::mem::size_of::<GpuCullStats>()],
        )
    }

    /// Writes this frame's parameters.
    pub fn write_frame(&mut self, frame: &GpuCullFrame) {
        self.frame.mapped_mut().expect("upload memory is mapped")
            [..std::mem::size_of::<GpuCullFrame>()]
            .copy_from_slice(bytemuck::bytes_of(frame));
    }

    /// Destroys the buffers.
    pub fn destroy(self, ctx: &Context) {
        unsafe {
            ctx.device.destroy_buffer_view(self.tile_boxes_view, None);
            ctx.device.destroy_buffer_view(self.survivors_view, None);
        }
        self.index_views.destroy(ctx);
        for b in [
            self.tile_boxes,
            self.occupied,
            self.counts,
            self.offsets,
            self.list,
            self.boxes,
            self.refined,
            self.refined_counts,
            self.survivors,
            self.stats,
            self.frame,
        ] {
            ctx.destroy_buffer(b);
        }
    }
}
