//! One frame, as a list of passes: G-buffer → culling (count, then fill) → shade →
//! tonemap → readback, in two submissions (the host sizes the light lists between
//! them). Each pass declares what it reads and writes; the recorder derives the
//! barriers.

use super::gbuffer_codec as codec;
use super::resident::Resident;
use super::settings::Outputs;
use super::settings::{CullMode, RenderSettings, ToneOperator};
use super::targets::{Targets, ALBEDO, EMISSIVE, NORMAL, PBR, POSITION, TANGENT};
use crate::error::{Error, Result};
use crate::gpu::bind::Sampled;
use crate::gpu::recorder::Recorder;
use crate::gpu::timestamps::Timestamps;
use crate::gpu::{Buffer, Context};
use crate::gpu_types::{
    FarfieldPush, GpuCullFrame, GpuCullStats, ShadePush, TonemapPush, BLOCKS_PER_TILE,
    TONEMAP_CLAMP, TONEMAP_NONE, TONEMAP_REINHARD,
};
use crate::passes::cull::{self, CullBuffers, CullFrame, CullPasses};
use crate::passes::farfield::{FarfieldBindings, FarfieldPass};
use crate::passes::gbuffer::{GbufferLayout, GbufferPass, GbufferReads};
use crate::passes::shade::{self, ShadeBindings, ShadePass};
use crate::passes::tonemap::TonemapPass;
use crate::passes::tree::{TreeBindings, TreePass};
use ash::vk;

/// The G-buffer as read back and decoded from its packed layout
/// (`docs/gbuffer.md`): row-major, row 0 at the top. These are the values the
/// shade pass decodes too, so the CPU reference shades what the GPU shaded.
#[derive(Clone, Debug)]
pub struct GBuffer {
    /// World-space position (exact); w = 1 where geometry covers the pixel, else 0.
    pub position: Vec<[f32; 4]>,
    /// World-space unit normal (xyz), as decoded from its octahedral 32 bits.
    pub normal: Vec<[f32; 4]>,
    /// Material index, [`crate::NO_MATERIAL`] where nothing is drawn.
    pub material: Vec<u32>,
    /// The shading frame's unit tangent (xyz, made orthogonal to the exact normal
    /// before it was encoded: the mesh's tangent, or where it has none the basis of
    /// Duff et al.) as decoded from its octahedral 30 bits, and the bitangent's sign
    /// (w = ±1).
    pub tangent: Vec<[f32; 4]>,
    /// Linear multiplier of ρ_a and ρ_d (rgb: vertex colour × base-colour texture,
    /// stored as 8-bit sRGB) and the ambient occlusion, which multiplies ρ_a only (a).
    pub albedo: Vec<[f32; 4]>,
    /// Where the material has a metallic-roughness map: glTF perceptual roughness
    /// (r) and metallic (g), factors × texture, from 8-bit unorm, and a = 1; zero
    /// elsewhere and where the frame had no pbr attachment (the material's own
    /// values hold).
    pub pbr: Vec<[f32; 4]>,
    /// Where the material has an emissive map: its sample (linear rgb, stored as
    /// 8-bit sRGB), which multiplies I_e, and a = 1; zero elsewhere and where the
    /// frame had no emissive attachment (I_e as it is).
    pub emissive: Vec<[f32; 4]>,
}

/// GPU time of each pass, in milliseconds, from timestamp queries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimings {
    /// Building the light trees (0 unless the lights changed and the frame cuts them).
    pub tree_ms: f64,
    /// Raster G-buffer pass.
    pub gbuffer_ms: f64,
    /// Light culling (depth bounds, binning, prefix sum, fill; 0 unless tiled or
    /// clustered).
    pub cull_ms: f64,
    /// Lighting compute pass: every light, or the global and listed ones.
    pub shade_ms: f64,
    /// The far field: the cut of the light trees (0 when naive or when there is no
    /// far field).
    pub far_field_ms: f64,
    /// Tonemap compute pass: 0 where the frame's last HDR pass tonemaps as it
    /// stores (every frame that reads the 8-bit image, unless a test forces the
    /// separate pass), or where the frame did not ask for the 8-bit image.
    pub tonemap_ms: f64,
    /// Copies of the results into host-visible memory.
    pub readback_ms: f64,
}

impl PassTimings {
    /// Sum of all passes: the GPU time of the frame.
    pub fn total_ms(&self) -> f64 {
        self.tree_ms
            + self.gbuffer_ms
            + self.cull_ms
            + self.shade_ms
            + self.far_field_ms
            + self.tonemap_ms
            + self.readback_ms
    }
}

/// One rendered frame.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear HDR RGBA, row-major, row 0 at the top; empty unless
    /// [`RenderSettings::read_hdr`].
    pub hdr: Vec<[f32; 4]>,
    /// sRGB-encoded 8-bit RGBA after tonemapping; empty unless
    /// [`RenderSettings::read_ldr`].
    pub ldr: Vec<[u8; 4]>,
    /// The G-buffer, when [`RenderSettings::read_gbuffer`] was set.
    pub gbuffer: Option<GBuffer>,
    /// Every mode but naive, when [`RenderSettings::read_error_bound`]: per pixel, the
    /// certified bound on |this image − the exact
    /// sum| in each of R, G, B (linear, the HDR image's units), and in alpha the
    /// number of nodes in the pixel's cut of the light trees, negative where the cut
    /// reached its cap.
    pub error_bound: Option<Vec<[f32; 4]>>,
    /// The culling mode the frame used (what [`CullMode::Auto`] chose).
    pub culling: CullMode,
    /// Per-pass GPU times, where the device has timestamps.
    pub timings: Option<PassTimings>,
    /// Entries in all the cells' light lists (0 when naive).
    pub list_entries: u64,
    /// Bytes per pixel of the G-buffer the frame drew, depth included
    /// (`docs/gbuffer.md`): 24 lean, 32 full, 4 more for each of the optional pbr
    /// and emissive attachments.
    pub gbuffer_bytes_per_pixel: u32,
}

impl Frame {
    /// Terms summed at each pixel (0 where no geometry), row-major: every light when
    /// naive, the global lights plus the pixel's cell list when culling, plus the
    /// nodes and lights of its cut of the far field. Empty unless the frame read
    /// the HDR image back, whose alpha holds them.
    pub fn lights_per_pixel(&self) -> impl Iterator<Item = u32> + '_ {
        self.hdr.iter().map(|p| p[3] as u32)
    }
}

/// Timestamps of a frame: first submission: its start, after the tree build, after
/// the G-buffer, after the count pass; second: its start, after the fill pass, after
/// shading, after the far field, after tonemapping, after readback.
pub(crate) const STAMPS: u32 = 10;

/// What a frame is drawn with, borrowed from the renderer.
pub(super) struct FramePasses<'a> {
    pub tree: &'a TreePass,
    pub gbuffer: &'a GbufferPass,
    pub cull: &'a CullPasses,
    pub shade: &'a ShadePass,
    pub farfield: &'a FarfieldPass,
    pub tonemap: &'a TonemapPass,
    pub timestamps: Option<&'a Timestamps>,
}

/// What this frame does, decided by the renderer.
pub(super) struct FramePlan {
    /// The mode (never `Auto`).
    pub mode: CullMode,
    /// The G-buffer's attachments (lean, or full with the optional ones the scene
    /// needs).
    pub layout: GbufferLayout,
    /// The shade pipeline's variant.
    pub shade: vk::Pipeline,
    /// Its variant with the shared loops' batches unrolled, where the count pass
    /// decides between the two ([`ShadeLoops::ByLists`]).
    pub shade_unrolled: Option<vk::Pipeline>,
    /// The light trees must be built first.
    pub build_tree: bool,
    /// The far-field cut, where the frame cuts the trees.
    pub farfield: Option<FarfieldPlan>,
    /// The far field's error target.
    pub error: f32,
}

/// How a frame cuts the light trees.
#[derive(Clone, Copy)]
pub(super) struct FarfieldPlan {
    /// The far-field pipeline's variant (a block pass where `fallback` is given).
    pub pipeline: vk::Pipeline,
    /// The block pass's fallback pass over the blocks it lists (group cuts, then
    /// per-pixel cuts).
    pub fallback: Option<vk::Pipeline>,
    /// Nodes a subgroup visits per tree before it stops refining
    /// ([`FarfieldVariant::cut_cap`](crate::passes::farfield::FarfieldVariant::cut_cap)).
    pub cut_cap: u32,
}

/// Renders one frame of the resident scene into `t` and reads it back: (the light
/// trees,) the G-buffer, then (tiled, clustered) the first half of the culling, whose
/// statistics size the lists; then the rest of the culling, shading, the far field,
/// tonemapping and the copies to the host.
pub(super) fn draw(
    ctx: &Context,
    p: &FramePasses<'_>,
    t: &mut Targets,
    r: &Resident,
    settings: &RenderSettings,
    plan: &FramePlan,
) -> Result<Frame> {
    let lists = plan.mode.lists();
    let outputs = settings.outputs();
    let culled = r.culled_lights();
    t.cull
        .write_frame(&cull_frame(&t.cull, r, plan.mode, t.width, t.height));
    if lists {
        t.cull.ensure_survivors(ctx, culled)?;
    }
    let textures = r.texture_array();
    ctx.record_and_wait("frame.gbuffer_and_count", |rec| {
        gbuffer_and_count(rec, p, t, r, plan, &textures)
    })??;

    let stats = if lists {
        t.cull.read_stats()
    } else {
        GpuCullStats::default()
    };
    let dispatches = shade_dispatches(r, &stats);
    if lists {
        size_lists(ctx, t, &stats, plan.mode, dispatches)?;
    }
    ctx.record_and_wait("frame.shade", |rec| {
        rec.continue_timing(p.timestamps);
        rec.stamp(TOP, 4);
        if lists {
            let inputs = CullFrame {
                facing: facing(plan.mode, &stats, t),
                ..cull_inputs(t, r, plan.mode, culled)
            };
            p.cull.fill(rec, &inputs, stats.survivors, dispatches)?;
        }
        rec.stamp(BOTTOM, 5);
        // The 8-bit image: tonemapped by the last pass that writes the HDR image as it
        // stores it (one pass and one read of the HDR image fewer), or by the pass.
        let fold = outputs.ldr && !crate::test_hooks::pass_forced("tonemap");
        let by_far_field = plan.farfield.is_some() && t.bound.is_some();
        let tonemap = tonemap_push(settings, t.width, t.height);
        let none = TonemapPush {
            mode: TONEMAP_NONE,
            ..tonemap
        };
        // The HDR image is read after the last dispatch by the far field, the
        // readback or the tonemap pass only: where none follows, that dispatch
        // writes the 8-bit image alone.
        let hdr_read = plan.farfield.is_some() || outputs.hdr || (outputs.ldr && !fold);
        let push = |k| {
            let last = k + 1 == dispatches;
            ShadePush {
                tonemap: if fold && !by_far_field && last {
                    tonemap
                } else {
                    none
                },
                store_hdr: u32::from(!last || hdr_read),
                ..shade_push(r, t.width, t.height, k)
            }
        };
        let bindings = shade_bindings(t, r, plan.layout);
        p.shade.record(
            rec,
            shade_pipeline(plan, &stats, t),
            &bindings,
            dispatches,
            push,
        )?;
        rec.stamp(BOTTOM, 6);
        far_field(
            rec,
            p,
            t,
            r,
            plan,
            outputs,
            if fold { tonemap } else { none },
        )?;
        rec.stamp(BOTTOM, 7);
        if outputs.ldr && !fold {
            // Test-only (crate::test_hooks, LIGHTSUM_TEST_SLOW_PASS=tonemap:N): the same
            // idempotent pass N times in all, so the bench tests see a slower pass.
            let table_at = super::resident::srgb_encode_at(r.scene.materials.len());
            for _ in 0..crate::test_hooks::slow_pass_repeats("tonemap") {
                p.tonemap
                    .record(rec, &t.hdr, &t.ldr, r.material_texels(), &tonemap, table_at)?;
            }
        }
        rec.stamp(BOTTOM, 8);
        read_back(rec, t, outputs, plan.layout);
        rec.stamp(BOTTOM, 9);
        Ok::<(), Error>(())
    })??;
    let timings = match p.timestamps {
        Some(s) => Some(timings(&s.read_intervals_ms(ctx)?)),
        None => None,
    };
    Ok(frame(t, outputs, plan, timings, stats.total))
}

/// The first submission: (the light trees,) the G-buffer in `plan`'s layout with the
/// texture array `textures` ([`Resident::texture_array`]), and (tiled, clustered)
/// the count pass.
fn gbuffer_and_count<'a>(
    rec: &mut Recorder<'a>,
    p: &FramePasses<'a>,
    t: &'a Targets,
    r: &'a Resident,
    plan: &FramePlan,
    textures: &'a [Sampled<'a>],
) -> Result<()> {
    rec.time_with(p.timestamps);
    rec.stamp(TOP, 0);
    if plan.build_tree {
        let tree = r.tree();
        let bindings = TreeBindings {
            light_texels: r.light_texels(),
            nodes: tree.node_texels(),
            tree: &tree.info,
        };
        p.tree.record(rec, &bindings, &r.tree_info())?;
    }
    rec.stamp(BOTTOM, 1);
    let aspect = t.width as f32 / t.height as f32;
    let scene = r.gbuffer_scene(textures);
    p.gbuffer
        .record(rec, &t.gbuffer_targets(plan.layout), &scene, aspect)?;
    rec.stamp(BOTTOM, 2);
    if plan.mode.lists() {
        p.cull
            .count(rec, &cull_inputs(t, r, plan.mode, r.culled_lights()))?;
    }
    rec.stamp(BOTTOM, 3);
    Ok(())
}

/// The cut of the light trees, or (a mode whose far field is zero) a cleared bound
/// where the frame reads it.
fn far_field<'a>(
    rec: &mut Recorder<'a>,
    p: &FramePasses<'_>,
    t: &'a Targets,
    r: &'a Resident,
    plan: &FramePlan,
    read: Outputs,
    tonemap: TonemapPush,
) -> Result<()> {
    let Some((bound, _)) = t.bound.as_ref() else {
        return Ok(()); // naive: exact, no bound
    };
    let Some(cut) = plan.farfield else {
        if read.error_bound {
            rec.clear_image(bound, [0.0; 4]);
        }
        return Ok(());
    };
    let tree = r.tree();
    let bindings = FarfieldBindings {
        gbuffer: gbuffer_reads(t, plan.layout),
        hdr: &t.hdr,
        bound,
        material_texels: r.material_texels(),
        node_texels: tree.node_texels(),
        tree: &tree.info,
        ldr: &t.ldr,
        fallback: t.fallback.as_ref().expect("made with the bound"),
    };
    let camera = &r.scene.camera;
    let push = FarfieldPush {
        camera_position: camera.position.to_array(),
        width: t.width,
        view_direction: (camera.target - camera.position).normalize().to_array(),
        height: t.height,
        material_count: r.scene.materials.len() as u32,
        orthographic: u32::from(camera.orthographic.is_some()),
        error: plan.error,
        cap: cut.cut_cap,
        tonemap,
    };
    p.farfield
        .record(rec, cut.pipeline, cut.fallback, &bindings, &push)
}

const TOP: vk::PipelineStageFlags = vk::PipelineStageFlags::TOP_OF_PIPE;
const BOTTOM: vk::PipelineStageFlags = vk::PipelineStageFlags::BOTTOM_OF_PIPE;

/// The culling parameters of the frame.
fn cull_frame(cb: &CullBuffers, r: &Resident, mode: CullMode, w: u32, h: u32) -> GpuCullFrame {
    let camera = &r.scene.camera;
    let forward = (camera.target - camera.position).normalize();
    let slices = if mode == CullMode::Clustered {
        cull::CLUSTER_SLICES
    } else {
        1
    };
    let tiles = cb.tiles[0] * cb.tiles[1];
    GpuCullFrame {
        view_proj: camera.view_proj(w as f32 / h as f32).to_cols_array_2d(),
        eye: camera.position.to_array(),
        width: w,
        forward: forward.to_array(),
        height: h,
        tiles_x: cb.tiles[0],
        tiles_y: cb.tiles[1],
        slices,
        mode: mode.constant(),
        culled_begin: r.kind_end[3],
        slots: tiles * slices * cull::CULLED_KINDS,
        _pad: [0; 2],
        culled_end: [r.culled_end[0], r.culled_end[1], r.culled_end[2], 0],
    }
}

fn cull_inputs<'a>(t: &'a Targets, r: &'a Resident, mode: CullMode, culled: u32) -> CullFrame<'a> {
    CullFrame {
        buffers: &t.cull,
        position: &t.gbuffer[POSITION],
        normal: &t.gbuffer[NORMAL],
        lights: r.light_texels(),
        clustered: mode == CullMode::Clustered,
        culled,
        kinds: r.culled_kinds(),
        facing: false,
    }
}

/// The mean tile list length from which tiled refinement also tests whether each
/// light faces the block (`may_face` in `cull.glsl`), after the pass that bounds the
/// blocks' normals. That pass costs about as much as one listed light per pixel
/// (1–1.5 ms at 960×540 on llvmpipe, reading only the normal image; 2–3 ms when it
/// read the positions too, in one-block workgroups); the test drops about a third of
/// the listed lights in the bench's scenes, but shorter lists (a short rolled loop,
/// or one or two unrolled batches) gain little. Measured on llvmpipe, facing test
/// forced off and on, alternating, before batches of 4 and the bound from the box:
/// 4,096 lights at 960×540 (16.4 entries a tile; 15.6 listed lights a pixel, 10.8
/// with the test) shade 38.3–49.0 → 33.3–34.0 ms, frame 56.4–69.7 → 50.5–54.7; 4,096
/// at 1920×1080 (13.0 a tile; 14.0 and 9.0 a pixel) frame 193.6–204.9 → 187.9–193.8;
/// a million at 1920×1080 (45.6 a tile; 33.2 and 22.1 a pixel) shade 8–19 % faster.
/// With both (10.4 a pixel at 4,096 lights): frame 57.7 / 53.3 / 55.8 → 48.2 / 50.7 /
/// 48.4 ms.
const FACING_MIN_ENTRIES: u32 = UNROLL_MIN_LIGHTS;

/// Whether a tiled frame's refinement tests facing, once the count pass has sized
/// its lists (`LIGHTSUM_TEST_FACING` forces it).
pub(super) fn facing(mode: CullMode, stats: &GpuCullStats, t: &Targets) -> bool {
    mode == CullMode::Tiled
        && crate::test_hooks::forced_facing()
            .unwrap_or_else(|| lists_average(stats, t, FACING_MIN_ENTRIES))
}

/// Whether the count pass found at least `entries` list entries a tile on average.
fn lists_average(stats: &GpuCullStats, t: &Targets, entries: u32) -> bool {
    let tiles = t.cull.tiles[0] * t.cull.tiles[1];
    u64::from(stats.total) >= u64::from(entries) * u64::from(tiles)
}

/// The most lanes a subgroup may have for the unrolled variants of the shade pass
/// and the far field's block pass.
pub(super) const MAX_UNROLL_LANES: u32 = 8;

/// The shade pass's unrolled batch, in lights (at most the subgroup's size): each
/// batch is that many light terms, zeros past a list's end. Batches of 4 pay less
/// padding than batches of 8 at the same cost a term (a list's last batch pads 1.5
/// terms on average instead of 3.5). On llvmpipe, alternating against batches of 8
/// (`lightsum bench --culling tiled`, shade pass medians): 4,096 lights at 960×540
/// 39.9 / 36.0 / 39.3 → 31.4 / 34.0 / 30.3 ms; a million at 1920×1080 213.5 / 216.7
/// → 198.2 / 180.5 ms; naive at 512 lights 650.7 / 616.4 → 636.0 / 633.4 ms (the same).
/// Batches of 2 were no faster than 4.
pub(super) const UNROLL_BATCH: u32 = 4;

/// The mean length of the shade pass's shared loops from which their batches are
/// unrolled: unrolled batches cost all their terms whatever they hold, but each term
/// less than a light of the rolled loop (on llvmpipe, naive shading with 256 lights at
/// 960×540, batches of 8: 573 and 543 ms unrolled against 876 and 845 ms,
/// alternating). With batches of 4, naive at 960×540, shade pass medians rolled
/// against unrolled: 4 lights 31.3 / 19.9 / 29.7 / 30.6 against 20.9 / 19.1 / 36.1 /
/// 31.6 ms (the same), 8 lights 24.7 / 28.1 against 24.6 / 25.2.
const UNROLL_MIN_LIGHTS: u32 = 8;

/// Which variant of the shade pass's shared loops (the global lights' and, tiled, the
/// blocks' lists; clustered lists are not shared) a frame takes, on a device that has
/// the unrolled one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ShadeLoops {
    Rolled,
    Unrolled,
    /// Tiled, with too few global lights to decide: unrolled where the count pass
    /// finds at least [`UNROLL_MIN_LIGHTS`] list entries per tile on average.
    ByLists,
}

/// The choice before the frame: from its global lights and, tiled, whether its
/// culled lights could fill the lists (`LIGHTSUM_TEST_SHADE_LOOPS` forces one).
pub(super) fn shade_loops(r: &Resident, mode: CullMode) -> ShadeLoops {
    if let Some(unrolled) = crate::test_hooks::forced_shade_loops() {
        return if unrolled {
            ShadeLoops::Unrolled
        } else {
            ShadeLoops::Rolled
        };
    }
    if longest_global(r) >= UNROLL_MIN_LIGHTS {
        ShadeLoops::Unrolled
    } else if mode == CullMode::Tiled && r.culled_lights() >= UNROLL_MIN_LIGHTS {
        ShadeLoops::ByLists
    } else {
        ShadeLoops::Rolled
    }
}

/// The shade variant for this frame, once the count pass has sized the lists.
fn shade_pipeline(plan: &FramePlan, stats: &GpuCullStats, t: &Targets) -> vk::Pipeline {
    match plan.shade_unrolled {
        Some(p) if lists_average(stats, t, UNROLL_MIN_LIGHTS) => p,
        _ => plan.shade,
    }
}

fn longest_global(r: &Resident) -> u32 {
    let e = r.kind_end;
    [e[0], e[1] - e[0], e[2] - e[1], e[3] - e[2]]
        .into_iter()
        .max()
        .unwrap_or(0)
}

/// The shade dispatches the longest of the shade pass's loops needs.
pub(super) fn shade_dispatches(r: &Resident, stats: &GpuCullStats) -> u32 {
    let longest = longest_global(r).max(stats.max_count);
    longest.div_ceil(shade::LIGHTS_PER_DISPATCH).max(1)
}

/// Grows the lists to what the count pass found (read as texel buffers, each must
/// fit the device's limit).
fn size_lists(
    ctx: &Context,
    t: &mut Targets,
    stats: &GpuCullStats,
    mode: CullMode,
    dispatches: u32,
) -> Result<()> {
    let refined = u64::from(stats.total) * u64::from(BLOCKS_PER_TILE);
    let max_texels = u64::from(ctx.info().max_texel_buffer_elements);
    if refined > max_texels {
        return Err(Error::Unsupported(format!(
            "this frame's light lists need {refined} entries; this device's texel buffers hold at most {max_texels} (use fewer or smaller lights, or a lower resolution)"
        )));
    }
    t.cull.ensure_list(ctx, u64::from(stats.total))?;
    if mode == CullMode::Tiled {
        t.cull.ensure_refined_chunks(ctx, dispatches)?;
    }
    Ok(())
}

fn shade_bindings<'a>(t: &'a Targets, r: &'a Resident, layout: GbufferLayout) -> ShadeBindings<'a> {
    let cb = &t.cull;
    ShadeBindings {
        gbuffer: gbuffer_reads(t, layout),
        g_emissive: t.optional_or_placeholder(layout, EMISSIVE),
        hdr: &t.hdr,
        material_texels: r.material_texels(),
        light_texels: r.light_texels(),
        list_texels: cb.list_texels(),
        offset_texels: cb.offset_texels(),
        count_texels: cb.count_texels(),
        stats: &cb.stats,
        frame: &cb.frame,
        refined_texels: cb.refined_texels(),
        refined_count_texels: cb.refined_count_texels(),
        ldr: &t.ldr,
    }
}

/// The G-buffer as the shade passes read it: a placeholder where `layout` lacks the
/// pbr attachment (the shaders' PBR keeps them from reading it).
fn gbuffer_reads(t: &Targets, layout: GbufferLayout) -> GbufferReads<'_> {
    GbufferReads {
        g_position: &t.gbuffer[POSITION],
        g_normal: &t.gbuffer[NORMAL],
        g_pbr: t.optional_or_placeholder(layout, PBR),
        g_tangent: &t.gbuffer[TANGENT],
        g_albedo: &t.gbuffer[ALBEDO],
    }
}

fn shade_push(r: &Resident, width: u32, height: u32, k: u32) -> ShadePush {
    let scene = &r.scene;
    let camera = &scene.camera;
    ShadePush {
        camera_position: camera.position.to_array(),
        chunk_end: (k + 1) * shade::LIGHTS_PER_DISPATCH,
        ambient: scene.ambient.to_array(),
        material_count: scene.materials.len() as u32,
        background: scene.background.to_array(),
        width,
        height,
        chunk_begin: k * shade::LIGHTS_PER_DISPATCH,
        chunk: k,
        store_hdr: 1,
        kind_end: r.kind_end,
        view_direction: (camera.target - camera.position).normalize().to_array(),
        orthographic: u32::from(camera.orthographic.is_some()),
        tonemap: TonemapPush {
            mode: TONEMAP_NONE,
            ..TonemapPush::default()
        },
    }
}

fn tonemap_push(settings: &RenderSettings, width: u32, height: u32) -> TonemapPush {
    TonemapPush {
        exposure: settings.tonemap.exposure,
        mode: match settings.tonemap.operator {
            ToneOperator::Clamp => TONEMAP_CLAMP,
            ToneOperator::Reinhard => TONEMAP_REINHARD,
        },
        width,
        height,
    }
}

/// Copies what was asked for of the HDR and 8-bit outputs, the G-buffer (the
/// attachments `layout` has) and the error bound (where there is one) to the host.
fn read_back<'a>(rec: &mut Recorder<'a>, t: &'a Targets, read: Outputs, layout: GbufferLayout) {
    let rb = &t.readback;
    let mut outputs = Vec::new();
    if let Some(b) = rb.hdr.as_ref().filter(|_| read.hdr) {
        outputs.push((&t.hdr, b));
    }
    if let Some(b) = rb.ldr.as_ref().filter(|_| read.ldr) {
        outputs.push((&t.ldr, b));
    }
    let sized: Vec<_> = outputs
        .iter()
        .map(|&(output, buffer)| (output, buffer, buffer.desc.size))
        .collect();
    rec.copy_buffers(&sized);
    let mut copies = Vec::new();
    if let Some((image, buffer)) = t.bound.as_ref().filter(|_| read.error_bound) {
        copies.push((image, buffer));
    }
    if let Some(buffers) = rb.gbuffer.as_ref().filter(|_| read.gbuffer) {
        copies.extend(t.gbuffer.iter().zip(buffers));
        for k in [PBR, EMISSIVE] {
            if let (Some(image), Some(buffer)) = (&t.optional[k], &rb.optional[k]) {
                if layout.has(4 + k) {
                    copies.push((image, buffer));
                }
            }
        }
    }
    rec.copy_images_to_buffers(&copies);
    let buffers: Vec<&Buffer> = outputs
        .iter()
        .map(|c| c.1)
        .chain(copies.iter().map(|c| c.1))
        .collect();
    rec.host_reads(&buffers);
}

/// From the intervals between the stamps ([`STAMPS`]; the fourth is the host's time
/// between the submissions).
fn timings(ms: &[f64]) -> PassTimings {
    PassTimings {
        tree_ms: ms[0],
        gbuffer_ms: ms[1],
        cull_ms: ms[2] + ms[4],
        shade_ms: ms[5],
        far_field_ms: ms[6],
        tonemap_ms: ms[7],
        readback_ms: ms[8],
    }
}

fn frame(
    t: &Targets,
    read: Outputs,
    plan: &FramePlan,
    timings: Option<PassTimings>,
    entries: u32,
) -> Frame {
    let (rb, mode) = (&t.readback, plan.mode);
    let gbuffer = rb.gbuffer.as_ref().filter(|_| read.gbuffer).map(|b| {
        let optional = [PBR, EMISSIVE].map(|k| {
            rb.optional[k]
                .as_ref()
                .filter(|_| plan.layout.has(4 + k))
                .map(mapped)
        });
        decode_gbuffer(b, optional)
    });
    let error_bound = t
        .bound
        .as_ref()
        .filter(|_| read.error_bound && mode != CullMode::Naive)
        .map(|(_, b)| bytemuck::pod_collect_to_vec(mapped(b)));
    Frame {
        width: t.width,
        height: t.height,
        hdr: rb
            .hdr
            .as_ref()
            .filter(|_| read.hdr)
            .map_or_else(Vec::new, |b| bytemuck::pod_collect_to_vec(mapped(b))),
        ldr: rb
            .ldr
            .as_ref()
            .filter(|_| read.ldr)
            .map_or_else(Vec::new, |b| bytemuck::pod_collect_to_vec(mapped(b))),
        gbuffer,
        error_bound,
        culling: mode,
        timings,
        list_entries: u64::from(entries),
        gbuffer_bytes_per_pixel: plan.layout.bytes_per_pixel(),
    }
}

fn mapped(b: &Buffer) -> &[u8] {
    b.mapped().expect("readback memory is mapped")
}

/// The packed G-buffer's readback, decoded (`gbuffer_codec`), with the optional
/// attachments' bytes (pbr, emissive) where the frame had them (zero otherwise).
fn decode_gbuffer(b: &[Buffer; 4], optional: [Option<&[u8]>; 2]) -> GBuffer {
    let position: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(mapped(&b[POSITION]));
    let position_len = position.len();
    let (position, material) = position.into_iter().map(codec::decode_position).unzip();
    let words = |i: usize| -> Vec<u32> { bytemuck::pod_collect_to_vec(mapped(&b[i])) };
    let albedo: Vec<[u8; 4]> = bytemuck::pod_collect_to_vec(mapped(&b[ALBEDO]));
    GBuffer {
        position,
        normal: words(NORMAL)
            .into_iter()
            .map(codec::decode_normal)
            .collect(),
        material,
        tangent: words(TANGENT)
            .into_iter()
            .map(codec::decode_tangent)
            .collect(),
        albedo: albedo.into_iter().map(codec::decode_albedo).collect(),
        pbr: decode_optional(optional[PBR], position_len, codec::decode_pbr),
        emissive: decode_optional(optional[EMISSIVE], position_len, codec::decode_emissive),
    }
}

/// An optional attachment's texels decoded by `decode`, or `pixels` zeros.
fn decode_optional(
    bytes: Option<&[u8]>,
    pixels: usize,
    decode: fn([u8; 4]) -> [f32; 4],
) -> Vec<[f32; 4]> {
    match bytes {
        Some(b) => bytemuck::pod_collect_to_vec::<u8, [u8; 4]>(b)
            .into_iter()
            .map(decode)
            .collect(),
        None => vec![[0.0; 4]; pixels],
    }
}
