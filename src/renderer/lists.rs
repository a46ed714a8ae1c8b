//! Test-only: the light lists of a tiled or clustered frame, read back from the
//! culling buffers and named by the scene's light indices, so that tests can check
//! on the host that every light reaching a pixel is in the list its shade pass sums
//! (`tests/culling.rs`).

use super::frame;
use super::resident::Resident;
use super::settings::{CullMode, Culling};
use super::targets::Targets;
use crate::error::{Error, Result};
use crate::gpu::{BufferDesc, Context};
use crate::gpu_types::{GpuCullFrame, BLOCKS_PER_TILE, BLOCK_SIZE, TILE_SIZE};
use crate::passes::cull::CULLED_KINDS;
use glam::Vec3;

/// How close (in slices) a depth's host-computed slice coordinate may lie to a slice
/// boundary before [`LightLists::slices_at`] also names the neighbouring slice: the
/// device's `log` need not round as the host's does.
pub const SLICE_MARGIN: f64 = 1e-3;

/// The light lists a tiled or clustered frame's shade pass read, as scene light
/// indices (the light buffer's order, by kind and Morton code, mapped back).
///
/// Tiled: a pixel sums [`LightLists::global`] and its 8×8 block's list (chosen from
/// its 16×16 tile's); clustered: the global lights and its cluster's list. Each list
/// holds its kinds' segments (point, spot, smooth spot) in the order the shade pass
/// reads them; within range or not, the shade pass sums the listed lights that pass
/// `within_range` (`lighting.glsl`). Where [`LightLists::facing`], a block's list
/// leaves out the lights that face none of its surface points.
#[doc(hidden)]
#[derive(Clone, Debug)]
pub struct LightLists {
    /// Tiled or clustered.
    pub mode: CullMode,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Tiles across and down.
    pub tiles: [u32; 2],
    /// Depth slices (1 when tiled).
    pub slices: u32,
    /// The view-depth range of the frame's surface points, which the slices divide.
    pub depth_range: [f32; 2],
    /// The camera position and unit view direction the culling passes used.
    pub eye: Vec3,
    /// See `eye`.
    pub forward: Vec3,
    /// The global lights (directional, or of infinite range), summed at every pixel.
    pub global: Vec<u32>,
    /// Per cell (`tile + tiles × slice`, tiles row-major), its list.
    pub cells: Vec<Vec<u32>>,
    /// Tiled: per block (row-major, `2 × tiles[0]` across), its refined list, all
    /// shade dispatches' chunks in order; empty when clustered.
    pub blocks: Vec<Vec<u32>>,
    /// Tiled: the refinement also dropped the lights that face away from every
    /// surface point of a block (`may_face` in `cull.glsl`), whose terms are zero.
    pub facing: bool,
}

impl LightLists {
    /// The tile of pixel (x, y).
    pub fn tile_of(&self, x: u32, y: u32) -> usize {
        ((y / TILE_SIZE) * self.tiles[0] + x / TILE_SIZE) as usize
    }

    /// The block of pixel (x, y) (tiled).
    pub fn block_of(&self, x: u32, y: u32) -> usize {
        let across = self.tiles[0] * (TILE_SIZE / BLOCK_SIZE);
        ((y / BLOCK_SIZE) * across + x / BLOCK_SIZE) as usize
    }

    /// The depth slices the shade pass may have put a surface point at `p` in:
    /// `depth_slice` of `cull.glsl` computed on the host, and the neighbouring slice
    /// where the point lies within [`SLICE_MARGIN`] of the boundary between them.
    pub fn slices_at(&self, p: Vec3) -> Vec<u32> {
        let [zmin, zmax] = self.depth_range.map(f64::from);
        if self.slices <= 1 || zmax <= zmin {
            return vec![0];
        }
        let z = f64::from((p - self.eye).dot(self.forward).max(1e-6));
        let t = (z.max(zmin) / zmin).ln() / (zmax / zmin).ln() * f64::from(self.slices);
        let slice = |t: f64| (t.max(0.0) as u32).min(self.slices - 1);
        let mut found = vec![slice(t)];
        for near in [slice(t - SLICE_MARGIN), slice(t + SLICE_MARGIN)] {
            if !found.contains(&near) {
                found.push(near);
            }
        }
        found
    }

    /// The lists the shade pass may have summed at pixel (x, y), whose surface point
    /// is `p`: tiled, its block's; clustered, its cluster's (two where `p` lies at a
    /// slice boundary, see [`LightLists::slices_at`]).
    pub fn lists_at(&self, x: u32, y: u32, p: Vec3) -> Vec<&[u32]> {
        if self.mode == CullMode::Tiled {
            return vec![&self.blocks[self.block_of(x, y)]];
        }
        let tiles = (self.tiles[0] * self.tiles[1]) as usize;
        let tile = self.tile_of(x, y);
        self.slices_at(p)
            .into_iter()
            .map(|s| self.cells[s as usize * tiles + tile].as_slice())
            .collect()
    }
}

/// Reads back the lists of the frame just drawn into `t` (tiled or clustered, with the
/// light buffer written for the cut-offs of `culling`).
pub(super) fn read(
    ctx: &Context,
    t: &Targets,
    r: &Resident,
    mode: CullMode,
    culling: &Culling,
) -> Result<LightLists> {
    let cb = &t.cull;
    let stats = cb.read_stats();
    let f: GpuCullFrame = bytemuck::pod_read_unaligned(
        &cb.frame.mapped().expect("upload memory is mapped")[..std::mem::size_of::<GpuCullFrame>()],
    );
    let tiled = mode == CullMode::Tiled;
    let tiles = u64::from(f.tiles_x * f.tiles_y);
    let slots = tiles * u64::from(f.slices * CULLED_KINDS);
    let chunks = frame::shade_dispatches(r, &stats);
    let entries = u64::from(stats.total);
    let blocks = cb.blocks;
    // Bytes of counts, offsets, list, refined lists and refined counts (a copy may
    // not be empty).
    let bytes = [
        slots * 4,
        slots * 4,
        (entries * 4).max(4),
        if tiled {
            (entries * u64::from(BLOCKS_PER_TILE) * 4).max(4)
        } else {
            4
        },
        if tiled {
            blocks * u64::from(CULLED_KINDS * chunks) * 4
        } else {
            4
        },
    ];
    let words = copy_back(ctx, cb, &bytes)?;
    let [counts, offsets, list, refined, refined_counts] = [0, 1, 2, 3, 4].map(|i| &words[i]);
    let order = r.scene.gpu_lights(true, |l| culling.cull_range(l)).order;
    let scene_index = |i: u32| order[i as usize];
    let segment = |slot: usize| {
        let (at, n) = (offsets[slot] as usize, counts[slot] as usize);
        list[at..at + n].iter().map(|&i| scene_index(i))
    };
    let cells = (0..slots as usize / CULLED_KINDS as usize)
        .map(|cell| {
            (0..CULLED_KINDS as usize)
                .flat_map(|k| segment(cell * CULLED_KINDS as usize + k))
                .collect()
        })
        .collect();
    let block_lists = if tiled {
        let lists = RefinedLists {
            counts,
            offsets,
            refined,
            refined_counts,
            chunks,
        };
        block_lists(&lists, f.tiles_x, blocks as u32, scene_index)?
    } else {
        Vec::new()
    };
    Ok(LightLists {
        mode,
        width: t.width,
        height: t.height,
        tiles: [f.tiles_x, f.tiles_y],
        slices: f.slices,
        depth_range: [
            f32::from_bits(stats.depth_min),
            f32::from_bits(stats.depth_max),
        ],
        eye: Vec3::from_array(f.eye),
        forward: Vec3::from_array(f.forward),
        global: order[..r.kind_end[3] as usize].to_vec(),
        cells,
        blocks: block_lists,
        facing: frame::facing(mode, &stats, t),
    })
}

/// Copies the culling buffers' first `bytes` (counts, offsets, list, refined lists,
/// refined counts) back to the host, as words.
fn copy_back(
    ctx: &Context,
    cb: &crate::passes::cull::CullBuffers,
    bytes: &[u64; 5],
) -> Result<Vec<Vec<u32>>> {
    let copies = ctx.create_buffers([
        ("lists.counts", BufferDesc::readback(bytes[0])),
        ("lists.offsets", BufferDesc::readback(bytes[1])),
        ("lists.list", BufferDesc::readback(bytes[2])),
        ("lists.refined", BufferDesc::readback(bytes[3])),
        ("lists.refined_counts", BufferDesc::readback(bytes[4])),
    ])?;
    let sources = [
        &cb.counts,
        &cb.offsets,
        &cb.list,
        &cb.refined,
        &cb.refined_counts,
    ];
    let done = ctx.record_and_wait("lists.readback", |rec| {
        for ((src, dst), &n) in sources.iter().zip(&copies).zip(bytes) {
            rec.copy_buffer(src, dst, n);
        }
        rec.host_reads(&copies.iter().collect::<Vec<_>>());
    });
    let words = copies
        .iter()
        .map(|b| bytemuck::pod_collect_to_vec(b.mapped().expect("readback memory is mapped")))
        .collect();
    for b in copies {
        ctx.destroy_buffer(b);
    }
    done?;
    Ok(words)
}

/// A tiled frame's per-tile lists and its blocks' refined lists, as read back.
struct RefinedLists<'a> {
    counts: &'a [u32],
    offsets: &'a [u32],
    refined: &'a [u32],
    refined_counts: &'a [u32],
    /// Shade dispatches: a block's list is refined per chunk of lights.
    chunks: u32,
}

/// Each 8×8 block's refined list, chunk after chunk, as scene light indices.
fn block_lists(
    lists: &RefinedLists,
    tiles_x: u32,
    blocks: u32,
    scene_index: impl Fn(u32) -> u32,
) -> Result<Vec<Vec<u32>>> {
    let RefinedLists {
        counts,
        offsets,
        refined,
        refined_counts,
        chunks,
    } = *lists;
    let per_side = TILE_SIZE / BLOCK_SIZE;
    let across = tiles_x * per_side;
    let mut out = Vec::with_capacity(blocks as usize);
    for block in 0..blocks {
        let (bx, by) = (block % across, block / across);
        let tile = (by / per_side) * tiles_x + bx / per_side;
        let within = (by % per_side) * per_side + bx % per_side;
        let mut l = Vec::new();
        for k in 0..CULLED_KINDS {
            let slot = (tile * CULLED_KINDS + k) as usize;
            if counts[slot] == 0 {
                continue; // a kind without culled lights has no refined counts
            }
            for c in 0..chunks {
                // refined_begin and refined_count_index of cull.glsl.
                let at = offsets[slot] * BLOCKS_PER_TILE
                    + within * counts[slot]
                    + c * crate::passes::shade::LIGHTS_PER_DISPATCH;
                let n = refined_counts[((c * CULLED_KINDS + k) * blocks + block) as usize];
                if n == 0 {
                    continue;
                }
                let chunk = refined.get(at as usize..(at + n) as usize).ok_or_else(|| {
                    Error::invalid(
                        "lists",
                        format!("block {block}'s list ends past the buffer"),
                    )
                })?;
                l.extend(chunk.iter().map(|&i| scene_index(i)));
            }
        }
        out.push(l);
    }
    Ok(out)
}
