//! Light culling, all on the device: per-tile depth bounds and per-block bounding
//! boxes, cluster occupancy, then binning each culled light into the cells its
//! bounding sphere touches — count, prefix-sum, fill — and, tiled, refining each
//! tile's list per block, so building the lists costs O(lights + cells + entries)
//! and no list has a fixed capacity.
//!
//! Reads: the G-buffer position image, the light buffer. Writes: per-(cell, kind)
//! counts and offsets, the light-index list, per-block refined lists, and the frame's
//! statistics (depth range, total entries, longest segment), which the host reads to
//! size the lists between [`CullPasses::count`] and [`CullPasses::fill`].

use super::compute::{ComputePass, LINE};
use crate::error::Result;
use crate::gpu::bind::{bindings, Texels};
use crate::gpu::buffer::TEXEL_BYTES;
use crate::gpu::recorder::Recorder;
use crate::gpu::{shaders, Buffer, BufferDesc, Context, Image};
use crate::gpu_types::{
    GpuCullFrame, GpuCullStats, BLOCKS_PER_TILE, BLOCK_SIZE, CULL_CLUSTERED, CULL_TILED, TILE_SIZE,
};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Exponential depth slices of clustered culling.
pub const CLUSTER_SLICES: u32 = 24;
/// Cells of one light that one binning invocation visits (`CELLS_PER_INVOCATION`).
pub const CELLS_PER_INVOCATION: u32 = 32768;
/// Culled kinds per cell (point, spot, smooth spot).
pub const CULLED_KINDS: u32 = 3;

bindings! {
    /// Tile depth bounds and block boxes.
    pub struct TileBoundsBindings {
        g_position: image,
        tiles: buffer,
        stats: buffer,
        frame: buffer,
        boxes: buffer,
        g_normal: image,
    }
}

bindings! {
    /// Cluster occupancy.
    pub struct OccupancyBindings {
        g_position: image,
        occupied: buffer,
        stats: buffer,
        frame: buffer,
    }
}

bindings! {
    /// Binning: candidates, count and fill.
    pub struct BinBindings {
        light_texels: texels,
        tile_box_texels: texels,
        occupied_texels: texels,
        counts: buffer,
        offset_texels: texels,
        list: buffer,
        stats: buffer,
        frame: buffer,
        survivors: buffer,
        survivor_texels: texels,
        candidates: buffer,
        candidate_texels: texels,
        candidate_args: buffer,
    }
}

bindings! {
    /// The prefix sum of the counts.
    pub struct ScanBindings {
        counts: buffer,
        offsets: buffer,
        stats: buffer,
        frame: buffer,
    }
}

bindings! {
    /// Tiled: each block's share of its tile's list.
    pub struct RefineBindings {
        light_texels: texels,
        boxes: buffer,
        counts: buffer,
        offsets: buffer,
        list_texels: texels,
        refined: buffer,
        refined_counts: buffer,
        frame: buffer,
    }
}

/// `buffers` (replacements being made) and a view of each, made by `make` with
/// `names`; where a view cannot be made, the buffers and the views already made are
/// destroyed and the error returned, so the buffers being replaced stay as they were.
fn views_or_destroy<const N: usize>(
    ctx: &Context,
    buffers: [Buffer; N],
    names: [&str; N],
    make: impl Fn(&Buffer, &str) -> Result<vk::BufferView>,
) -> Result<([Buffer; N], [vk::BufferView; N])> {
    let views = crate::gpu::buffer::make_all(
        std::array::from_fn(|i| (&buffers[i], names[i])),
        |(b, name)| make(b, name),
        |v| unsafe { ctx.device.destroy_buffer_view(v, None) },
    );
    match views {
        Ok(views) => Ok((buffers, views)),
        Err(e) => {
            buffers.into_iter().for_each(|b| ctx.destroy_buffer(b));
            Err(e)
        }
    }
}

/// Destroys the view in `slot` and puts `view` there.
fn replace_view(ctx: &Context, slot: &mut vk::BufferView, view: vk::BufferView) {
    unsafe {
        ctx.device
            .destroy_buffer_view(std::mem::replace(slot, view), None)
    };
}

/// The culling pipelines.
pub struct CullPasses {
    tile_bounds: ComputePass,
    /// `tile_bounds` specialised per stage: the blocks' boxes, the tiles', the
    /// blocks' normal bounds.
    bounds_stages: [vk::Pipeline; 3],
    /// Blocks per workgroup of the block stages (`tile_bounds.comp`'s GROUP_BLOCKS).
    group_blocks: u32,
    occupancy: ComputePass,
    bin: ComputePass,
    /// `bin` specialised per mode (tiled, clustered) and pass (count, fill,
    /// candidates: `bin.comp`'s PASS).
    bin_variants: [[vk::Pipeline; 3]; 2],
    scan: ComputePass,
    refine: ComputePass,
    /// `refine` without and with the facing test.
    refine_variants: [vk::Pipeline; 2],
}

/// What one frame's culling works on.
pub struct CullFrame<'a> {
    /// The buffers of the frame's size.
    pub buffers: &'a CullBuffers,
    /// The G-buffer's positions.
    pub position: &'a Image,
    /// The G-buffer's normals (the blocks' normal bounds, which refinement uses).
    pub normal: &'a Image,
    /// The lights, as texels.
    pub lights: Texels<'a>,
    /// Clustered rather than tiled.
    pub clustered: bool,
    /// Culled lights.
    pub culled: u32,
    /// Bit k set where culled kind k (point, spot, smooth spot) has lights.
    pub kinds: u32,
    /// Tiled: [`CullPasses::fill`] makes the blocks' normal bounds, and refinement
    /// also drops the lights that face away from every point of a block (`may_face`
    /// in `cull.glsl`).
    pub facing: bool,
}

impl CullPasses {
    /// Builds the five pipelines and the bin pass's six variants.
    pub fn new(ctx: &Context) -> Result<Self> {
        let mut made: Vec<ComputePass> = Vec::new();
        let result = Self::build(ctx, &mut made);
        if result.is_err() {
            for p in made {
                p.destroy(ctx);
            }
        }
        result
    }

    fn build(ctx: &Context, made: &mut Vec<ComputePass>) -> Result<Self> {
        made.push(ComputePass::new::<TileBoundsBindings>(
            ctx,
            &shaders::TILE_BOUNDS_COMP,
            "cull.tile_bounds",
        )?);
        made.push(ComputePass::new::<OccupancyBindings>(
            ctx,
            &shaders::OCCUPANCY_COMP,
            "cull.occupancy",
        )?);
        made.push(ComputePass::new::<BinBindings>(
            ctx,
            &shaders::BIN_COMP,
            "cull.bin",
        )?);
        made.push(ComputePass::new::<ScanBindings>(
            ctx,
            &shaders::SCAN_COMP,
            "cull.scan",
        )?);
        made.push(ComputePass::new::<RefineBindings>(
            ctx,
            &shaders::REFINE_COMP,
            "cull.refine",
        )?);
        let mut bin_variants = [[vk::Pipeline::null(); 3]; 2];
        for (m, mode) in [CULL_TILED, CULL_CLUSTERED].into_iter().enumerate() {
            for pass in [BIN_COUNT, BIN_FILL, BIN_CANDIDATES] {
                // Variants belong to the pass and are destroyed with it.
                bin_variants[m][pass as usize] = made[2].variant(ctx, &[mode, pass])?;
            }
        }
        // Whether a subgroup holds a block's row of invocations (tile_bounds.comp).
        let holds_block =
            ctx.info().subgroup_size >= BLOCK_SIZE && !crate::test_hooks::shared_tile_bounds();
        // On CPU devices whose subgroups are a block's width, the block stages take
        // GROUP_BLOCKS blocks a workgroup, one subgroup each.
        let group_blocks =
            if holds_block && ctx.info().is_cpu() && ctx.info().subgroup_size == BLOCK_SIZE {
                GROUP_BLOCKS
            } else {
                1
            };
        let holds_block = u32::from(holds_block);
        let bounds_stages = [
            made[0].variant(ctx, &[0, holds_block, group_blocks])?,
            made[0].variant(ctx, &[1, holds_block, 1])?,
            made[0].variant(ctx, &[2, holds_block, group_blocks])?,
        ];
        let refine_variants = [made[4].variant(ctx, &[0])?, made[4].variant(ctx, &[1])?];
        let [tile_bounds, occupancy, bin, scan, refine] = std::mem::take(made)
            .try_into()
            .unwrap_or_else(|_| unreachable!("five passes"));
        Ok(Self {
            tile_bounds,
            bounds_stages,
            group_blocks,
            occupancy,
            bin,
            bin_variants,
            scan,
            refine,
            refine_variants,
        })
    }

    /// The first half of the culling, before the host sizes the lists: resets, tile
    /// bounds, occupancy (clustered), the candidates and the count pass over them, and
    /// the prefix sum; the host may read [`CullBuffers::read_stats`] once the
    /// submission has finished.
    pub fn count<'a>(&self, rec: &mut Recorder<'a>, f: &CullFrame<'a>) -> Result<()> {
        let cb = f.buffers;
        let slices = f.slices();
        let tiles = cb.tiles[0] * cb.tiles[1];
        let slots = tiles * slices * CULLED_KINDS;
        // depth_min = +inf, depth_max = total = max_count = 0.
        let reset = GpuCullStats {
            depth_min: 0x7f80_0000,
            ..Default::default()
        };
        rec.update_buffer(&cb.stats, bytemuck::bytes_of(&reset));
        rec.fill_buffer(&cb.counts, u64::from(slots) * 4, 0);
        rec.fill_buffer(&cb.occupied, u64::from(tiles * slices) * 4, 0);
        // A workgroup per block, then an invocation per tile.
        let tb = &self.tile_bounds;
        let bounds = f.bounds_bindings();
        let block_groups = cb.block_groups(self.group_blocks);
        tb.dispatch(rec, self.bounds_stages[0], &bounds, &[], block_groups)?;
        let groups = [tiles.div_ceil(BLOCK_SIZE), 1, 1];
        tb.dispatch(rec, self.bounds_stages[1], &bounds, &[], groups)?;
        if f.clustered {
            let occupancy = OccupancyBindings {
                g_position: f.position,
                occupied: &cb.occupied,
                stats: &cb.stats,
                frame: &cb.frame,
            };
            let (w, h) = (f.position.desc.width, f.position.desc.height);
            self.occupancy.dispatch_image(rec, &occupancy, &[], w, h)?;
        }
        // The candidates (an invocation per light), then the count pass over them,
        // its workgroups counted by the candidates pass (y: the chunks of cells).
        let variants = &self.bin_variants[usize::from(f.clustered)];
        let [lights_x, chunks, _] = bin_groups(f.culled, tiles * slices);
        rec.update_buffer(
            &cb.candidate_args,
            bytemuck::bytes_of(&[0u32, chunks, 1, 0]),
        );
        let bindings = f.bin_bindings();
        let candidates = variants[BIN_CANDIDATES as usize];
        self.bin
            .dispatch(rec, candidates, &bindings, &[], [lights_x, 1, 1])?;
        let count = variants[BIN_COUNT as usize];
        self.bin
            .dispatch_indirect(rec, count, &bindings, &[], &cb.candidate_args, 0)?;
        let scan = ScanBindings {
            counts: &cb.counts,
            offsets: &cb.offsets,
            stats: &cb.stats,
            frame: &cb.frame,
        };
        self.scan
            .dispatch(rec, self.scan.pipeline(), &scan, &[], [1, 1, 1])?;
        rec.host_reads(&[&cb.stats]);
        Ok(())
    }

    /// The second half, once the lists are sized: the fill pass over `survivors` and,
    /// tiled, the refinement of each tile's list per block in `chunks` chunks (one per
    /// shade dispatch).
    pub fn fill<'a>(
        &self,
        rec: &mut Recorder<'a>,
        f: &CullFrame<'a>,
        survivors: u32,
        chunks: u32,
    ) -> Result<()> {
        let cb = f.buffers;
        let tiles = cb.tiles[0] * cb.tiles[1];
        let slots = tiles * f.slices() * CULLED_KINDS;
        rec.fill_buffer(&cb.counts, u64::from(slots) * 4, 0);
        let pipeline = self.bin_variants[usize::from(f.clustered)][BIN_FILL as usize];
        let groups = bin_groups(survivors, tiles * f.slices());
        self.bin
            .dispatch(rec, pipeline, &f.bin_bindings(), &[], groups)?;
        if !f.clustered {
            if f.facing {
                let (tb, bounds) = (&self.tile_bounds, f.bounds_bindings());
                let groups = cb.block_groups(self.group_blocks);
                tb.dispatch(rec, self.bounds_stages[2], &bounds, &[], groups)?;
            }
            let refine = RefineBindings {
                light_texels: f.lights,
                boxes: &cb.boxes,
                counts: &cb.counts,
                offsets: &cb.offsets,
                list_texels: cb.list_texels(),
                refined: &cb.refined,
                refined_counts: &cb.refined_counts,
                frame: &cb.frame,
            };
            // One invocation per (kind with lights, block) and chunk of the shade
            // dispatches.
            let x = (cb.blocks * u64::from(f.kinds.count_ones())).div_ceil(u64::from(LINE)) as u32;
            let push = [super::shade::LIGHTS_PER_DISPATCH, f.kinds];
            let r = &self.refine;
            r.dispatch(
                rec,
                self.refine_variants[usize::from(f.facing)],
                &refine,
                bytemuck::bytes_of(&push),
                [x, chunks, 1],
            )?;
        }
        Ok(())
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

impl<'a> CullFrame<'a> {
    fn bounds_bindings(&self) -> TileBoundsBindings<'a> {
        let cb = self.buffers;
        TileBoundsBindings {
            g_position: self.position,
            tiles: &cb.tile_boxes,
            stats: &cb.stats,
            frame: &cb.frame,
            boxes: &cb.boxes,
            g_normal: self.normal,
        }
    }

    fn slices(&self) -> u32 {
        if self.clustered {
            CLUSTER_SLICES
        } else {
            1
        }
    }

    fn bin_bindings(&self) -> BinBindings<'a> {
        let cb = self.buffers;
        BinBindings {
            light_texels: self.lights,
            tile_box_texels: Texels {
                buffer: &cb.tile_boxes,
                view: cb.tile_boxes_view,
            },
            occupied_texels: Texels {
                buffer: &cb.occupied,
                view: cb.occupied_view,
            },
            counts: &cb.counts,
            offset_texels: cb.offset_texels(),
            list: &cb.list,
            stats: &cb.stats,
            frame: &cb.frame,
            survivors: &cb.survivors,
            survivor_texels: Texels {
                buffer: &cb.survivors,
                view: cb.survivors_view,
            },
            candidates: &cb.candidates,
            candidate_texels: Texels {
                buffer: &cb.candidates,
                view: cb.candidates_view,
            },
            candidate_args: &cb.candidate_args,
        }
    }
}

/// Blocks per workgroup of the tile bounds' block stages on CPU devices
/// (`tile_bounds.comp`'s GROUP_BLOCKS): llvmpipe starts each workgroup at a cost
/// about that of a block's pixels, so one-block workgroups cost twice. On llvmpipe,
/// 4,096 lights tiled at 960×540, alternating: cull 7.2 / 7.2 / 7.3 → 6.5 / 6.3 /
/// 6.3 ms.
const GROUP_BLOCKS: u32 = 8;

/// `bin.comp`'s PASS: one invocation per (candidate, chunk of cells) counts.
const BIN_COUNT: u32 = 0;
/// One invocation per (survivor, chunk of cells) lists.
const BIN_FILL: u32 = 1;
/// One invocation per culled light finds the candidates.
const BIN_CANDIDATES: u32 = 2;

/// Count: one invocation per (candidate, chunk of cells), at most one per culled
/// light; fill: per (survivor, chunk). A light's cells are at most all `cells` of
/// them.
fn bin_groups(lights: u32, cells: u32) -> [u32; 3] {
    [
        lights.div_ceil(LINE).max(1),
        cells.div_ceil(CELLS_PER_INVOCATION).max(1),
        1,
    ]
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
    /// `occupied` as an index texel buffer, which the bin pass reads.
    pub occupied_view: vk::BufferView,
    /// Per (cell, kind): count.
    pub counts: Buffer,
    /// `counts` as an index texel buffer, which the shade pass reads.
    pub counts_view: vk::BufferView,
    /// Per (cell, kind): offset into `list`.
    pub offsets: Buffer,
    /// Light indices; grown when a frame needs more.
    pub list: Buffer,
    /// Per block: the bounding box of its surface points and the bounds of its
    /// normals (`struct BlockSurface` of `cull.glsl`).
    pub boxes: Buffer,
    /// Tiled: each block's refined lists, [`BLOCKS_PER_TILE`] × the list's size.
    pub refined: Buffer,
    /// `offsets`, `list` and `refined` as index texel buffers, which the passes that
    /// read them lane by lane use.
    pub index_views: IndexViews,
    /// Tiled: per (chunk, kind, block), the length of a refined list chunk.
    pub refined_counts: Buffer,
    /// `refined_counts` as index texels, which the shade pass reads (llvmpipe loads a
    /// storage-buffer value lane by lane where its index is not made of constants and
    /// push constants).
    pub refined_counts_view: vk::BufferView,
    /// Blocks across the tiles (`BLOCKS_PER_TILE` × tiles).
    pub blocks: u64,
    /// Count's survivor list (`uvec4` per light; see `bin.comp`), which fill reads.
    pub survivors: Buffer,
    /// `survivors` as a texel buffer.
    pub survivors_view: vk::BufferView,
    /// The lights whose cell range is not empty (`uvec4` per light, as a survivor),
    /// which count reads; as large as `survivors`.
    pub candidates: Buffer,
    /// `candidates` as a texel buffer.
    pub candidates_view: vk::BufferView,
    /// The count pass's `VkDispatchIndirectCommand`, then the number of candidates.
    pub candidate_args: Buffer,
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
        // TRANSFER_SRC: the tests read the lists back (`Renderer::draw_reading_lists`).
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER;
        let blocks = tile_count * u64::from(BLOCKS_PER_TILE);
        let gpu = |bytes| BufferDesc::gpu_only(bytes, storage);
        let indirect = storage | vk::BufferUsageFlags::INDIRECT_BUFFER;
        let [tile_boxes, occupied, counts, offsets, list, boxes, refined, refined_counts, survivors, candidates, candidate_args, stats, frame] =
            ctx.create_buffers([
                ("cull.tile_boxes", gpu(tile_count * 32)),
                ("cull.occupied", gpu(clusters * 4)),
                ("cull.counts", gpu(slots * 4)),
                ("cull.offsets", gpu(slots * 4)),
                ("cull.list", gpu(4096)),
                ("cull.boxes", gpu(blocks * 64)),
                ("cull.refined", gpu(4096 * u64::from(BLOCKS_PER_TILE))),
                (
                    "cull.refined_counts",
                    gpu(blocks * u64::from(CULLED_KINDS) * 4),
                ),
                ("cull.survivors", gpu(4096)),
                ("cull.candidates", gpu(4096)),
                ("cull.candidate_args", BufferDesc::gpu_only(16, indirect)),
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
            ])?;
        let mut buffers = Self {
            tiles,
            tile_boxes,
            tile_boxes_view: vk::BufferView::null(),
            occupied,
            occupied_view: vk::BufferView::null(),
            counts,
            counts_view: vk::BufferView::null(),
            offsets,
            list,
            boxes,
            refined,
            index_views: IndexViews {
                offsets: vk::BufferView::null(),
                list: vk::BufferView::null(),
                refined: vk::BufferView::null(),
            },
            refined_counts,
            refined_counts_view: vk::BufferView::null(),
            blocks,
            survivors,
            survivors_view: vk::BufferView::null(),
            candidates,
            candidates_view: vk::BufferView::null(),
            candidate_args,
            stats,
            frame,
        };
        match buffers.make_views(ctx) {
            Ok(()) => Ok(buffers),
            Err(e) => {
                buffers.destroy(ctx);
                Err(e)
            }
        }
    }

    /// The texel views (each left null if an earlier one fails).
    fn make_views(&mut self, ctx: &Context) -> Result<()> {
        self.tile_boxes_view = ctx.create_texel_view(&self.tile_boxes, "cull.tile_boxes.view")?;
        self.survivors_view = ctx.create_texel_view(&self.survivors, "cull.survivors.view")?;
        self.occupied_view = ctx.create_index_view(&self.occupied, "cull.occupied.view")?;
        self.counts_view = ctx.create_index_view(&self.counts, "cull.counts.view")?;
        self.refined_counts_view =
            ctx.create_index_view(&self.refined_counts, "cull.refined_counts.view")?;
        self.candidates_view = ctx.create_texel_view(&self.candidates, "cull.candidates.view")?;
        self.index_views = IndexViews::new(ctx, &self.offsets, &self.list, &self.refined)?;
        Ok(())
    }

    /// The tile bounds' block stages: a workgroup per `group` blocks side by side.
    fn block_groups(&self, group: u32) -> [u32; 3] {
        let side = TILE_SIZE / BLOCK_SIZE;
        [
            (self.tiles[0] * side).div_ceil(group),
            self.tiles[1] * side,
            1,
        ]
    }

    /// The list as texels.
    pub fn list_texels(&self) -> Texels<'_> {
        Texels {
            buffer: &self.list,
            view: self.index_views.list,
        }
    }

    /// The cells' offsets as index texels.
    pub fn offset_texels(&self) -> Texels<'_> {
        Texels {
            buffer: &self.offsets,
            view: self.index_views.offsets,
        }
    }

    /// The cells' counts as index texels.
    pub fn count_texels(&self) -> Texels<'_> {
        Texels {
            buffer: &self.counts,
            view: self.counts_view,
        }
    }

    /// The refined lists as texels.
    pub fn refined_texels(&self) -> Texels<'_> {
        Texels {
            buffer: &self.refined,
            view: self.index_views.refined,
        }
    }

    /// The refined lists' lengths as index texels.
    pub fn refined_count_texels(&self) -> Texels<'_> {
        Texels {
            buffer: &self.refined_counts,
            view: self.refined_counts_view,
        }
    }

    /// Makes `survivors` hold an entry for each of `lights` culled lights (contents
    /// are not kept).
    pub fn ensure_survivors(&mut self, ctx: &Context, lights: u32) -> Result<()> {
        let bytes = (u64::from(lights) * TEXEL_BYTES).max(4096);
        if self.survivors.desc.size >= bytes {
            return Ok(());
        }
        let usage = self.survivors.desc.usage;
        let [survivors, candidates] = ctx.create_buffers([
            ("cull.survivors", BufferDesc::gpu_only(bytes, usage)),
            ("cull.candidates", BufferDesc::gpu_only(bytes, usage)),
        ])?;
        let ([survivors, candidates], [survivors_view, candidates_view]) = views_or_destroy(
            ctx,
            [survivors, candidates],
            ["cull.survivors.view", "cull.candidates.view"],
            |b, name| ctx.create_texel_view(b, name),
        )?;
        replace_view(ctx, &mut self.survivors_view, survivors_view);
        replace_view(ctx, &mut self.candidates_view, candidates_view);
        ctx.destroy_buffer(std::mem::replace(&mut self.survivors, survivors));
        ctx.destroy_buffer(std::mem::replace(&mut self.candidates, candidates));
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
        let [list, refined] = ctx.create_buffers([
            ("cull.list", BufferDesc::gpu_only(bytes, usage)),
            (
                "cull.refined",
                BufferDesc::gpu_only(bytes * u64::from(BLOCKS_PER_TILE), usage),
            ),
        ])?;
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
        let ([counts], [view]) =
            views_or_destroy(ctx, [counts], ["cull.refined_counts.view"], |b, name| {
                ctx.create_index_view(b, name)
            })?;
        replace_view(ctx, &mut self.refined_counts_view, view);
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

    /// Destroys the buffers and views (null ones are skipped by Vulkan).
    pub fn destroy(self, ctx: &Context) {
        unsafe {
            ctx.device.destroy_buffer_view(self.tile_boxes_view, None);
            ctx.device.destroy_buffer_view(self.survivors_view, None);
            ctx.device.destroy_buffer_view(self.candidates_view, None);
            ctx.device.destroy_buffer_view(self.occupied_view, None);
            ctx.device.destroy_buffer_view(self.counts_view, None);
            ctx.device
                .destroy_buffer_view(self.refined_counts_view, None);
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
            self.candidates,
            self.candidate_args,
            self.stats,
            self.frame,
        ] {
            ctx.destroy_buffer(b);
        }
    }
}
