//! G-buffer pass: rasterises every object into the packed G-buffer of
//! `docs/gbuffer.md`: world-space position with the material index, octahedral
//! normal and tangent frame, sRGB albedo with the ambient occlusion, and where the
//! scene's materials need them the optional pbr (roughness, metallic) and emissive
//! attachments, plus depth (32 bytes a pixel; 24 lean; 36 or 40 with the optional
//! ones).
//!
//! Reads: vertex/index buffers, the object storage buffer, the materials' maps and
//! their textures (one descriptor array, each texture with its own sampler).
//! Writes: the G-buffer images and depth.
//!
//! Single-sided materials (glTF's default) have their back faces culled. Other
//! surfaces are two-sided (the fragment shader flips the normal of back faces), but
//! an object whose mesh is closed and wound outward is drawn with back faces culled
//! while its bounding box lies wholly beyond the near plane: every view ray then
//! starts outside the mesh and meets a front face before any back face, so culling
//! changes no pixel and saves llvmpipe the setup and binning of half the triangles
//! (a third of the pass at 960×540 on the default scene).
//!
//! A frame whose surfaces need neither the tangent frame nor an albedo (no material
//! reads the tangent, no object is textured or has vertex colours other than white)
//! and whose G-buffer is not read back is drawn lean: a render pass without the
//! tangent and albedo attachments (neither cleared nor written), and the shade pass
//! uses the values they would hold (no tangent, white). On llvmpipe the pass is
//! bound by the bytes it writes as well as by triangle setup, so this saves about a
//! quarter of it. The optional attachments follow the same rule the other way: a
//! frame has them only where an object's material has a metallic-roughness
//! (emissive) map, each layout with a render pass and pipelines of its own, made on
//! the first frame that uses it ([`GbufferPass::prepare`]).

use crate::error::{Result, VkResultExt};
use crate::gpu::bind::{bindings, BoundSet};
use crate::gpu::recorder::{Recorder, Use};
use crate::gpu::{shaders, Buffer, Context, Image};
use crate::gpu_types::{GbufferPush, GpuVertex};
use crate::scene::Camera;
use ash::vk;
use glam::Vec3;
use std::mem::{offset_of, size_of};

/// World-space position, exact (xyz), and the material index + 1 (w; 0 where nothing
/// is drawn).
pub const POSITION_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
/// World-space unit normal, octahedral, two 16-bit snorms.
pub const NORMAL_FORMAT: vk::Format = vk::Format::R32_UINT;
/// The shading frame's unit tangent, octahedral, two 15-bit snorms, and in bit 31
/// the bitangent's sign.
pub const TANGENT_FORMAT: vk::Format = vk::Format::R32_UINT;
/// Base-colour multiplier (vertex colour × texture; rgb, sRGB-encoded bytes in UNORM,
/// decoded exactly by `srgb_table.glsl` as the host decodes them) and ambient
/// occlusion (a, linear).
pub const ALBEDO_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// Optional: glTF perceptual roughness (r) and metallic (g) where the material has a
/// metallic-roughness map (a = 1; 0 elsewhere: the material's own values hold).
pub const PBR_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// Optional: the emissive map's sample (rgb, sRGB-encoded bytes in UNORM, as the
/// albedo) where the material has one (a = 1; 0 elsewhere).
pub const EMISSIVE_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// Base-colour and emissive textures: sRGB, so sampling returns linear values.
pub const SRGB_TEXTURE_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
/// Metallic-roughness, normal and occlusion textures: linear.
pub const LINEAR_TEXTURE_FORMAT: vk::Format = vk::Format::R8G8B8A8_UNORM;
/// Depth.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// The colour attachments' formats, in location order: position, normal, tangent,
/// albedo, pbr, emissive.
pub const COLOR_FORMATS: [vk::Format; 6] = [
    POSITION_FORMAT,
    NORMAL_FORMAT,
    TANGENT_FORMAT,
    ALBEDO_FORMAT,
    PBR_FORMAT,
    EMISSIVE_FORMAT,
];

/// Which attachments a frame's G-buffer has (`docs/gbuffer.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct GbufferLayout {
    /// Position, normal and depth only (then neither optional attachment).
    pub lean: bool,
    /// The optional pbr attachment (roughness, metallic).
    pub pbr: bool,
    /// The optional emissive attachment.
    pub emissive: bool,
}

impl GbufferLayout {
    /// Position, normal, depth.
    pub const LEAN: Self = Self {
        lean: true,
        pbr: false,
        emissive: false,
    };
    /// Position, normal, tangent, albedo, depth.
    pub const FULL: Self = Self {
        lean: false,
        pbr: false,
        emissive: false,
    };
    /// The layouts there are, indexed by [`GbufferLayout::index`].
    pub const COUNT: usize = 5;

    /// Its place among the [`GbufferLayout::COUNT`]: lean 0, full 1 + pbr + 2·emissive.
    pub fn index(self) -> usize {
        if self.lean {
            0
        } else {
            1 + usize::from(self.pbr) + 2 * usize::from(self.emissive)
        }
    }

    /// Whether it has colour attachment `location` (position, normal, tangent,
    /// albedo, pbr, emissive).
    pub fn has(self, location: usize) -> bool {
        match location {
            0 | 1 => true,
            2 | 3 => !self.lean,
            4 => !self.lean && self.pbr,
            5 => !self.lean && self.emissive,
            _ => false,
        }
    }

    /// The colour locations the render pass's subpass lists: up to the last
    /// attachment it has (an absent one before it is `VK_ATTACHMENT_UNUSED`).
    pub fn locations(self) -> usize {
        (0..COLOR_FORMATS.len())
            .rev()
            .find(|&l| self.has(l))
            .map_or(0, |l| l + 1)
    }

    /// Bytes per pixel, depth included: 24 lean, 32 full, 4 more per optional
    /// attachment.
    pub fn bytes_per_pixel(self) -> u32 {
        let colors: u32 = (0..COLOR_FORMATS.len())
            .filter(|&l| self.has(l))
            .map(|l| if l == 0 { 16 } else { 4 })
            .sum();
        colors + 4
    }

    fn name(self) -> &'static str {
        [
            "lean",
            "full",
            "full.pbr",
            "full.emissive",
            "full.pbr.emissive",
        ][self.index()]
    }
}

/// One draw: an object's index range in the shared index buffer.
#[derive(Clone, Copy, Debug)]
pub struct Draw {
    /// First index.
    pub first_index: u32,
    /// Index count.
    pub index_count: u32,
    /// Added to each index.
    pub vertex_offset: i32,
    /// Index into the object buffer.
    pub object: u32,
    /// Whether the object's material samples a texture or reads its alpha.
    pub textured: bool,
    /// Whether its material is single-sided (back faces culled) and its transform
    /// keeps the winding (mirrored single-sided objects are drawn two-sided).
    pub single_sided: bool,
    /// The object's world-space bounding box where its back faces may be culled: the
    /// mesh is closed and wound outward ([`crate::scene::Mesh::is_closed_outward`]) and
    /// the transform is affine and keeps orientation. `None`: always two-sided.
    pub closed_bounds: Option<(Vec3, Vec3)>,
}

impl Draw {
    /// Whether this draw culls back faces seen from `camera`: its material is
    /// single-sided, or its mesh is closed and its box lies wholly beyond the near
    /// plane (with a margin for rounding), so no view ray starts inside it and the
    /// near plane cuts nothing open.
    pub fn culls_back_faces(&self, camera: &Camera) -> bool {
        if self.single_sided {
            return true;
        }
        let Some((lo, hi)) = self.closed_bounds else {
            return false;
        };
        let eye = camera.position.as_dvec3();
        let forward = (camera.target - camera.position).as_dvec3().normalize();
        let near = f64::from(camera.near);
        let nearest = box_corners(lo, hi)
            .map(|c| (c.as_dvec3() - eye).dot(forward))
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        nearest.is_finite() && nearest > near * (1.0 + 1e-4) + 1e-6 * (hi - lo).max_element() as f64
    }
}

/// Bytes per pixel of the G-buffer, depth included: a full frame's and a lean
/// frame's ([`GbufferLayout::bytes_per_pixel`] with the optional attachments).
pub const BYTES_PER_PIXEL: [u32; 2] = [16 + 4 + 4 + 4 + 4, 16 + 4 + 4];
/// Bytes per pixel of the largest layout: full, with both optional attachments (pbr,
/// emissive); what a frame's memory check must allow for.
pub const MAX_BYTES_PER_PIXEL: u32 = BYTES_PER_PIXEL[0] + 4 + 4;

bindings! {
    /// What the G-buffer shaders read: the object buffer (vertex and fragment
    /// stages), the textures and the materials' maps (fragment stage).
    pub struct GbufferBindings {
        objects: buffer,
        textures: sampled_array,
        surface_materials: buffer,
    }
}

bindings! {
    /// The G-buffer as the shade-side passes read it (`shaders/surface.glsl`), a
    /// group of their bindings: storage images but the sRGB albedo (sampled, read
    /// with `texelFetch`). Where the frame has no pbr attachment, a placeholder is
    /// bound that the shaders do not read. (The emissive attachment, which only the
    /// shade pass reads, is a binding of its own: `ShadeBindings::g_emissive`.)
    pub struct GbufferReads {
        g_position: image,
        g_normal: image,
        g_pbr: image,
        g_tangent: image,
        g_albedo: texture,
    }
}

/// The images the pass draws into.
#[derive(Clone, Copy)]
pub struct GbufferTargets<'a> {
    /// The frame's layout.
    pub layout: GbufferLayout,
    /// Position, normal, tangent, albedo, pbr, emissive: those the layout has.
    pub colors: [Option<&'a Image>; 6],
    /// Depth.
    pub depth: &'a Image,
    /// The framebuffer over them ([`GbufferPass::create_framebuffer`]).
    pub framebuffer: vk::Framebuffer,
}

/// The scene the pass draws.
pub struct GbufferScene<'a> {
    /// The shared vertex buffer.
    pub vertices: &'a Buffer,
    /// The shared index buffer.
    pub indices: &'a Buffer,
    /// Object and texture bindings.
    pub bindings: GbufferBindings<'a>,
    /// One draw per object.
    pub draws: &'a [Draw],
    /// The camera.
    pub camera: &'a Camera,
}

/// One layout's render pass and pipelines.
#[derive(Clone, Copy)]
struct Variant {
    render_pass: vk::RenderPass,
    /// Indexed by `textured | cull << 1`: without and with the maps (`TEXTURED`:
    /// llvmpipe runs both sides of a branch, so untextured objects would pay for the
    /// samples otherwise), two-sided and culling back faces. The lean layout has no
    /// textured pipelines (null).
    pipelines: [vk::Pipeline; 4],
}

/// The pass's pipelines and render passes.
pub struct GbufferPass {
    set: BoundSet,
    /// Per [`GbufferLayout::index`]; the lean and full ones made with the pass, the
    /// others by [`GbufferPass::prepare`].
    variants: [Option<Variant>; GbufferLayout::COUNT],
}

/// Colour attachments are written in this layout, in which the render pass begins
/// and ends (the recorder makes every transition around it).
const COLOR_LAYOUT: vk::ImageLayout = vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL;
const DEPTH_LAYOUT: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL;

/// The stages that read the push constants (the fragment stage for the object).
const PUSH_STAGES: vk::ShaderStageFlags = vk::ShaderStageFlags::from_raw(
    vk::ShaderStageFlags::VERTEX.as_raw() | vk::ShaderStageFlags::FRAGMENT.as_raw(),
);

impl GbufferPass {
    /// Creates the descriptor set and the lean and full layouts' render passes and
    /// pipelines.
    pub fn new(ctx: &Context) -> Result<Self> {
        let shaders = [
            &shaders::GBUFFER_VERT,
            &shaders::GBUFFER_FRAG,
            &shaders::GBUFFER_PBR_FRAG,
            &shaders::GBUFFER_EMISSIVE_FRAG,
            &shaders::GBUFFER_PBR_EMISSIVE_FRAG,
            &shaders::GBUFFER_LEAN_VERT,
            &shaders::GBUFFER_LEAN_FRAG,
        ];
        let set = BoundSet::new::<GbufferBindings>(ctx, "gbuffer", &shaders, PUSH_STAGES)?;
        let mut pass = Self {
            set,
            variants: [None; GbufferLayout::COUNT],
        };
        for layout in [GbufferLayout::LEAN, GbufferLayout::FULL] {
            if let Err(e) = pass.prepare(ctx, layout) {
                pass.destroy(ctx);
                return Err(e);
            }
        }
        Ok(pass)
    }

    /// Makes `layout`'s render pass and pipelines, once.
    pub fn prepare(&mut self, ctx: &Context, layout: GbufferLayout) -> Result<()> {
        if self.variants[layout.index()].is_some() {
            return Ok(());
        }
        let render_pass = create_render_pass(ctx, layout)?;
        let mut variant = Variant {
            render_pass,
            pipelines: [vk::Pipeline::null(); 4],
        };
        for (i, pipeline) in variant.pipelines.iter_mut().enumerate() {
            let (textured, cull) = (i & 1 != 0, i & 2 != 0);
            if textured && layout.lean {
                continue; // a textured object needs the albedo attachment
            }
            let config = (textured, cull, layout);
            match create_pipeline(ctx, render_pass, self.set.layout.layout, config) {
                Ok(p) => *pipeline = p,
                Err(e) => {
                    destroy_variant(ctx, variant);
                    return Err(e);
                }
            }
        }
        self.variants[layout.index()] = Some(variant);
        Ok(())
    }

    /// The framebuffer of `layout` (prepared) over `colors` (position, normal,
    /// tangent, albedo, pbr, emissive: those it has) and `depth`.
    pub fn create_framebuffer(
        &self,
        ctx: &Context,
        layout: GbufferLayout,
        colors: [Option<&Image>; 6],
        depth: &Image,
    ) -> Result<vk::Framebuffer> {
        let variant = self.variants[layout.index()].expect("prepared");
        let views: Vec<vk::ImageView> = (0..colors.len())
            .filter(|&l| layout.has(l))
            .map(|l| colors[l].expect("the layout's attachment").view)
            .chain([depth.view])
            .collect();
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(variant.render_pass)
            .attachments(&views)
            .width(depth.desc.width)
            .height(depth.desc.height)
            .layers(1);
        let fb = unsafe { ctx.device.create_framebuffer(&info, None) }.vk("vkCreateFramebuffer")?;
        ctx.set_name(fb, &format!("gbuffer.framebuffer.{}", layout.name()));
        Ok(fb)
    }

    /// Records the pass into `targets` (whose layout is prepared; a lean one has no
    /// textured draw), leaving the attachments it lacks as they were.
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        targets: &GbufferTargets<'a>,
        scene: &GbufferScene<'a>,
        aspect: f32,
    ) -> Result<()> {
        let layout = targets.layout;
        debug_assert!(!layout.lean || scene.draws.iter().all(|d| !d.textured));
        self.set.bind(rec, &scene.bindings)?;
        let input = vk::PipelineStageFlags::VERTEX_INPUT;
        rec.use_buffer(
            scene.vertices,
            Use::new(
                input,
                vk::AccessFlags::VERTEX_ATTRIBUTE_READ,
                vk::ImageLayout::UNDEFINED,
            ),
        );
        rec.use_buffer(
            scene.indices,
            Use::new(
                input,
                vk::AccessFlags::INDEX_READ,
                vk::ImageLayout::UNDEFINED,
            ),
        );
        for image in targets.colors.iter().flatten() {
            let u = Use::new(
                vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags::COLOR_ATTACHMENT_WRITE,
                COLOR_LAYOUT,
            );
            rec.use_image(image, u.discarding());
        }
        let tests = vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS
            | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
        let depth_access = vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
            | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE;
        rec.use_image(
            targets.depth,
            Use::new(tests, depth_access, DEPTH_LAYOUT).discarding(),
        );
        rec.flush();
        let variant = self.variants[layout.index()].expect("prepared");
        self.draw(rec, targets, scene, aspect, variant);
        Ok(())
    }

    /// The render pass and its draws.
    fn draw(
        &self,
        rec: &Recorder<'_>,
        targets: &GbufferTargets<'_>,
        scene: &GbufferScene<'_>,
        aspect: f32,
        variant: Variant,
    ) {
        let (d, cmd) = (&rec.ctx().device, rec.cmd());
        let extent = vk::Extent2D {
            width: targets.depth.desc.width,
            height: targets.depth.desc.height,
        };
        let clear = clear_values(targets.layout);
        let area = vk::Rect2D {
            offset: vk::Offset2D { x: 0, y: 0 },
            extent,
        };
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(variant.render_pass)
            .framebuffer(targets.framebuffer)
            .render_area(area)
            .clear_values(&clear);
        let view_proj = scene.camera.view_proj(aspect);
        unsafe {
            d.cmd_begin_render_pass(cmd, &begin, vk::SubpassContents::INLINE);
            let viewport = vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: extent.width as f32,
                height: extent.height as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            };
            d.cmd_set_viewport(cmd, 0, &[viewport]);
            d.cmd_set_scissor(cmd, 0, &[area]);
            let layout = self.set.layout.layout;
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                layout,
                0,
                &[self.set.layout.set],
                &[],
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[scene.vertices.raw], &[0]);
            d.cmd_bind_index_buffer(cmd, scene.indices.raw, 0, vk::IndexType::UINT32);
            let mut bound = None;
            for draw in scene.draws {
                let cull = draw.culls_back_faces(scene.camera);
                let index = usize::from(draw.textured) | usize::from(cull) << 1;
                if bound != Some(index) {
                    let pipeline = variant.pipelines[index];
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
                    bound = Some(index);
                }
                let push = GbufferPush {
                    view_proj: view_proj.to_cols_array_2d(),
                    object: draw.object,
                    _pad: [0; 3],
                };
                d.cmd_push_constants(cmd, layout, PUSH_STAGES, 0, bytemuck::bytes_of(&push));
                let (count, first) = (draw.index_count, draw.first_index);
                d.cmd_draw_indexed(cmd, count, 1, first, draw.vertex_offset, 0);
            }
            d.cmd_end_render_pass(cmd);
        }
    }

    /// Destroys the pipelines, layout and render passes.
    pub fn destroy(self, ctx: &Context) {
        for v in self.variants.into_iter().flatten() {
            destroy_variant(ctx, v);
        }
        self.set.destroy(ctx);
    }
}

/// Destroys the framebuffers of [`GbufferPass::create_framebuffer`] (null ones
/// skipped).
pub fn destroy_framebuffers(ctx: &Context, framebuffers: &[vk::Framebuffer]) {
    for &fb in framebuffers {
        if fb != vk::Framebuffer::null() {
            unsafe { ctx.device.destroy_framebuffer(fb, None) };
        }
    }
}

fn destroy_variant(ctx: &Context, v: Variant) {
    for pipeline in v.pipelines {
        if pipeline != vk::Pipeline::null() {
            ctx.destroy_pipeline(pipeline);
        }
    }
    unsafe { ctx.device.destroy_render_pass(v.render_pass, None) };
}

/// Clear values in attachment order (the layout's colour attachments, then depth):
/// zero, which in position.w means that nothing is drawn and in the optional
/// attachments' alpha that the material's own values hold.
fn clear_values(layout: GbufferLayout) -> Vec<vk::ClearValue> {
    let zero = vk::ClearValue {
        color: vk::ClearColorValue { uint32: [0; 4] },
    };
    let depth = vk::ClearValue {
        depth_stencil: vk::ClearDepthStencilValue {
            depth: 1.0,
            stencil: 0,
        },
    };
    (0..COLOR_FORMATS.len())
        .filter(|&l| layout.has(l))
        .map(|_| zero)
        .chain([depth])
        .collect()
}

/// `layout`'s render pass: its colour attachments at their locations (an absent
/// optional one before a present one is `VK_ATTACHMENT_UNUSED`), then depth.
/// Attachments begin and end in their attachment layouts, so the render pass needs
/// no dependency of its own: the recorder orders it after earlier uses and before
/// later ones.
fn create_render_pass(ctx: &Context, layout: GbufferLayout) -> Result<vk::RenderPass> {
    let color = |format| {
        vk::AttachmentDescription::default()
            .format(format)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(COLOR_LAYOUT)
            .final_layout(COLOR_LAYOUT)
    };
    let mut attachments = Vec::new();
    let mut color_refs = Vec::new();
    for (location, &format) in COLOR_FORMATS.iter().enumerate().take(layout.locations()) {
        let index = if layout.has(location) {
            attachments.push(color(format));
            attachments.len() as u32 - 1
        } else {
            vk::ATTACHMENT_UNUSED
        };
        color_refs.push(
            vk::AttachmentReference::default()
                .attachment(index)
                .layout(COLOR_LAYOUT),
        );
    }
    let depth_ref = vk::AttachmentReference::default()
        .attachment(attachments.len() as u32)
        .layout(DEPTH_LAYOUT);
    attachments.push(
        vk::AttachmentDescription::default()
            .format(DEPTH_FORMAT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::DONT_CARE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(DEPTH_LAYOUT)
            .final_layout(DEPTH_LAYOUT),
    );
    let subpasses = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_refs)
        .depth_stencil_attachment(&depth_ref)];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses);
    let rp = unsafe { ctx.device.create_render_pass(&info, None) }.vk("vkCreateRenderPass")?;
    ctx.set_name(rp, &format!("gbuffer.render_pass.{}", layout.name()));
    Ok(rp)
}

/// The world-space box of a mesh's object-space box `(lo, hi)` under `transform`, where
/// the transform is affine and keeps orientation (a mirror swaps the winding of front
/// and back faces): `None` otherwise.
pub fn world_box((lo, hi): (Vec3, Vec3), transform: glam::Mat4) -> Option<(Vec3, Vec3)> {
    let affine = transform.row(3) == glam::Vec4::W;
    let det = transform.determinant();
    if !affine || det.is_nan() || det <= 0.0 {
        return None;
    }
    let corners = box_corners(lo, hi).map(|c| transform.transform_point3(c));
    let (lo, hi) = corners
        .into_iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p), hi.max(p))
        });
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

/// The eight corners of the box `[lo, hi]`.
fn box_corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|i| {
        Vec3::select(glam::BVec3::new(i & 1 != 0, i & 2 != 0, i & 4 != 0), hi, lo)
    })
}

/// The shaders of `layout`: the lean pair, or the full vertex shader and the
/// fragment shader with the layout's optional outputs.
fn shaders_of(layout: GbufferLayout) -> (&'static shaders::Shader, &'static shaders::Shader) {
    if layout.lean {
        return (&shaders::GBUFFER_LEAN_VERT, &shaders::GBUFFER_LEAN_FRAG);
    }
    let frag = match (layout.pbr, layout.emissive) {
        (false, false) => &shaders::GBUFFER_FRAG,
        (true, false) => &shaders::GBUFFER_PBR_FRAG,
        (false, true) => &shaders::GBUFFER_EMISSIVE_FRAG,
        (true, true) => &shaders::GBUFFER_PBR_EMISSIVE_FRAG,
    };
    (&shaders::GBUFFER_VERT, frag)
}

/// The pipeline of `layout` for draws that are (or not) textured and cull (or not)
/// back faces.
fn create_pipeline(
    ctx: &Context,
    render_pass: vk::RenderPass,
    layout: vk::PipelineLayout,
    (textured, cull, gbuffer): (bool, bool, GbufferLayout),
) -> Result<vk::Pipeline> {
    let (vert, frag) = shaders_of(gbuffer);
    let vert = ctx.create_shader_module(vert)?;
    let frag = match ctx.create_shader_module(frag) {
        Ok(f) => f,
        Err(e) => {
            unsafe { ctx.device.destroy_shader_module(vert, None) };
            return Err(e);
        }
    };
    // constant_id 0: TEXTURED (a 32-bit bool).
    let textured = u32::from(textured);
    let entries = [vk::SpecializationMapEntry {
        constant_id: 0,
        offset: 0,
        size: 4,
    }];
    let specialization = vk::SpecializationInfo::default()
        .map_entries(&entries)
        .data(bytemuck::bytes_of(&textured));
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vert)
            .name(c"main"),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(frag)
            .name(c"main")
            .specialization_info(&specialization),
    ];
    let result = create_graphics_pipeline(ctx, &stages, render_pass, layout, cull, gbuffer);
    unsafe {
        ctx.device.destroy_shader_module(vert, None);
        ctx.device.destroy_shader_module(frag, None);
    }
    let pipeline = result?;
    let name = format!(
        "gbuffer.pipeline.{}{}{}",
        gbuffer.name(),
        if textured != 0 { ".textured" } else { "" },
        if cull { ".cull" } else { "" },
    );
    ctx.set_name(pipeline, &name);
    Ok(pipeline)
}

/// The vertex attributes of [`GpuVertex`]: position, normal, tangent, uv, colour, uv1.
fn vertex_attributes() -> [vk::VertexInputAttributeDescription; 6] {
    let attribute = |location, format, offset: usize| {
        vk::VertexInputAttributeDescription::default()
            .location(location)
            .binding(0)
            .format(format)
            .offset(offset as u32)
    };
    [
        attribute(
            0,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(GpuVertex, position),
        ),
        attribute(
            1,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(GpuVertex, normal),
        ),
        attribute(
            2,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(GpuVertex, tangent),
        ),
        attribute(3, vk::Format::R32G32_SFLOAT, offset_of!(GpuVertex, uv)),
        attribute(
            4,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(GpuVertex, color),
        ),
        attribute(5, vk::Format::R32G32_SFLOAT, offset_of!(GpuVertex, uv1)),
    ]
}

/// The fixed-function state around `stages`: two-sided, or culling back faces.
fn create_graphics_pipeline(
    ctx: &Context,
    stages: &[vk::PipelineShaderStageCreateInfo<'_>],
    render_pass: vk::RenderPass,
    layout: vk::PipelineLayout,
    cull: bool,
    gbuffer: GbufferLayout,
) -> Result<vk::Pipeline> {
    let lean = gbuffer.lean;
    let bindings = [vk::VertexInputBindingDescription::default()
        .binding(0)
        .stride(size_of::<GpuVertex>() as u32)
        .input_rate(vk::VertexInputRate::VERTEX)];
    let attributes = vertex_attributes();
    // Lean: position and normal only.
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attributes[..if lean { 2 } else { 6 }]);
    let input_assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
        .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    // Two-sided (the fragment shader flips the normal of back faces), or culling back
    // faces for closed meshes seen from outside.
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(if cull {
            vk::CullModeFlags::BACK
        } else {
            vk::CullModeFlags::NONE
        })
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(vk::CompareOp::LESS);
    // One per location of the subpass (lean: position and normal only).
    let blend_attachments = [vk::PipelineColorBlendAttachmentState::default()
        .color_write_mask(vk::ColorComponentFlags::RGBA);
        COLOR_FORMATS.len()];
    let colors = gbuffer.locations();
    let blend =
        vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachments[..colors]);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let info = [vk::GraphicsPipelineCreateInfo::default()
        .stages(stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&input_assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .render_pass(render_pass)
        .subpass(0)];
    let result = unsafe {
        ctx.device
            .create_graphics_pipelines(vk::PipelineCache::null(), &info, None)
    };
    Ok(result.map_err(|(_, r)| r).vk("vkCreateGraphicsPipelines")?[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat4, Vec3};

    fn draw(closed_bounds: Option<(Vec3, Vec3)>) -> Draw {
        Draw {
            first_index: 0,
            index_count: 3,
            vertex_offset: 0,
            object: 0,
            textured: false,
            single_sided: false,
            closed_bounds,
        }
    }

    #[test]
    fn layouts_have_their_attachments_and_bytes_per_pixel() {
        let layout = |lean, pbr, emissive| GbufferLayout {
            lean,
            pbr,
            emissive,
        };
        let cases = [
            (GbufferLayout::LEAN, 24, 2, 0),
            (GbufferLayout::FULL, 32, 4, 1),
            (layout(false, true, false), 36, 5, 2),
            (layout(false, false, true), 36, 6, 3),
            (layout(false, true, true), 40, 6, 4),
        ];
        for (l, bytes, locations, index) in cases {
            assert_eq!(l.bytes_per_pixel(), bytes, "{l:?}");
            assert_eq!(l.locations(), locations, "{l:?}");
            assert_eq!(l.index(), index, "{l:?}");
        }
        // Emissive without pbr: location 4 is unused, 5 is there.
        let e = layout(false, false, true);
        assert!(!e.has(4) && e.has(5));
        assert_eq!(clear_values(e).len(), 5 + 1);
        assert_eq!(BYTES_PER_PIXEL, [32, 24]);
        assert_eq!(
            layout(false, true, true).bytes_per_pixel(),
            MAX_BYTES_PER_PIXEL
        );
        // A lean layout never has the optional attachments.
        assert_eq!(layout(true, true, true).bytes_per_pixel(), 24);
    }

    #[test]
    fn back_faces_are_culled_only_for_closed_boxes_wholly_beyond_the_near_plane() {
        let unit = (Vec3::splat(-1.0), Vec3::splat(1.0));
        let at = |z: f32| Camera::look_at(Vec3::new(0.0, 0.0, z), Vec3::ZERO);
        // Near plane 0.05 from the eye: the box's nearest face is at z = 1.
        assert!(draw(Some(unit)).culls_back_faces(&at(5.0)));
        assert!(draw(Some(unit)).culls_back_faces(&at(1.06)));
        assert!(
            !draw(Some(unit)).culls_back_faces(&at(1.04)),
            "the near plane cuts it"
        );
        assert!(
            !draw(Some(unit)).culls_back_faces(&at(0.5)),
            "the eye is inside"
        );
        let away = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, 10.0));
        assert!(!draw(Some(unit)).culls_back_faces(&away), "behind the eye");
        assert!(
            !draw(None).culls_back_faces(&at(5.0)),
            "open meshes are two-sided"
        );
        // The default scene's camera sees its spheres from outside.
        let scene = crate::Scene::default_scene();
        let sphere = scene
            .meshes
            .iter()
            .position(|m| m.is_closed_outward())
            .expect("a closed mesh");
        let culled = scene
            .objects
            .iter()
            .filter(|o| o.mesh == sphere)
            .filter(|o| {
                let bounds = world_box(scene.meshes[sphere].bounds().unwrap(), o.transform);
                draw(bounds).culls_back_faces(&scene.camera)
            })
            .count();
        assert_eq!(culled, 15);
    }

    #[test]
    fn world_boxes_follow_the_transform_and_refuse_mirrors_and_projections() {
        let unit = (Vec3::splat(-1.0), Vec3::splat(1.0));
        let moved = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, 1.0, 1.0),
            glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
            Vec3::new(10.0, 0.0, 0.0),
        );
        let (lo, hi) = world_box(unit, moved).unwrap();
        assert!(
            (lo - Vec3::new(9.0, -1.0, -2.0)).abs().max_element() < 1e-5,
            "{lo}"
        );
        assert!(
            (hi - Vec3::new(11.0, 1.0, 2.0)).abs().max_element() < 1e-5,
            "{hi}"
        );
        assert_eq!(
            world_box(unit, Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0))),
            None
        );
        assert_eq!(world_box(unit, Mat4::from_scale(Vec3::ZERO)), None);
        let projective = Mat4::perspective_rh(1.0, 1.0, 0.1, 10.0);
        assert_eq!(world_box(unit, projective), None);
    }
}
