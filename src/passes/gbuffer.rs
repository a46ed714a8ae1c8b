//! G-buffer pass: rasterises every object into the packed G-buffer of
//! `docs/gbuffer.md`: world-space position with the material index, octahedral
//! normal and tangent frame, sRGB albedo, plus depth (32 bytes a pixel; 24 lean).
//!
//! Reads: vertex/index buffers, the object storage buffer, the base-colour textures.
//! Writes: the G-buffer images and depth.
//!
//! Surfaces are two-sided (the fragment shader flips the normal of back faces), but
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
//! quarter of it.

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
/// Base-colour texture array: sRGB, so sampling returns linear values.
pub const TEXTURE_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
/// Depth.
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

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
    /// Whether the object samples a base-colour texture.
    pub textured: bool,
    /// The object's world-space bounding box where its back faces may be culled: the
    /// mesh is closed and wound outward ([`crate::scene::Mesh::is_closed_outward`]) and
    /// the transform is affine and keeps orientation. `None`: always two-sided.
    pub closed_bounds: Option<(Vec3, Vec3)>,
}

impl Draw {
    /// Whether this draw culls back faces seen from `camera`: its mesh is closed and
    /// its box lies wholly beyond the near plane (with a margin for rounding), so no
    /// view ray starts inside it and the near plane cuts nothing open.
    pub fn culls_back_faces(&self, camera: &Camera) -> bool {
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

/// Bytes per pixel of the G-buffer, depth included: every attachment, and a lean
/// frame's (position, normal, depth).
pub const BYTES_PER_PIXEL: [u32; 2] = [16 + 4 + 4 + 4 + 4, 16 + 4 + 4];

/// The pass's framebuffers over one set of attachments.
#[derive(Clone, Copy, Debug, Default)]
pub struct Framebuffers {
    /// Every attachment.
    pub full: vk::Framebuffer,
    /// Position, normal and depth: a lean frame's.
    pub lean: vk::Framebuffer,
}

impl Framebuffers {
    /// Destroys both (either may be null).
    pub fn destroy(self, ctx: &Context) {
        for fb in [self.full, self.lean] {
            if fb != vk::Framebuffer::null() {
                unsafe { ctx.device.destroy_framebuffer(fb, None) };
            }
        }
    }
}

bindings! {
    /// What the G-buffer shaders read: the object buffer (vertex stage) and the
    /// base-colour texture array (fragment stage).
    pub struct GbufferBindings {
        objects: buffer,
        textures: sampled,
    }
}

bindings! {
    /// The G-buffer as the shade-side passes read it (`shaders/surface.glsl`), a
    /// group of their bindings: storage images but the sRGB albedo (sampled, read
    /// with `texelFetch`).
    pub struct GbufferReads {
        g_position: image,
        g_normal: image,
        g_tangent: image,
        g_albedo: texture,
    }
}

/// The images the pass draws into.
#[derive(Clone, Copy)]
pub struct GbufferTargets<'a> {
    /// Position, normal, tangent, albedo.
    pub colors: [&'a Image; 4],
    /// Depth.
    pub depth: &'a Image,
    /// Framebuffers over them.
    pub framebuffers: Framebuffers,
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

/// The pass's pipelines and render passes.
pub struct GbufferPass {
    render_pass: vk::RenderPass,
    /// Position, normal and depth only.
    lean_render_pass: vk::RenderPass,
    set: BoundSet,
    /// Indexed by [`pipeline_index`]: without and with the base-colour texture lookup
    /// (`gbuffer.frag`'s `TEXTURED`: llvmpipe runs both sides of a branch, so untextured
    /// objects would pay for the sample otherwise), two-sided and culling back faces,
    /// writing every attachment or (lean, untextured only) not the tangent and albedo.
    pipelines: [vk::Pipeline; 8],
}

/// Colour attachments are written in this layout, in which the render pass begins
/// and ends (the recorder makes every transition around it).
const COLOR_LAYOUT: vk::ImageLayout = vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL;
const DEPTH_LAYOUT: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL;

impl GbufferPass {
    /// Creates the render passes and graphics pipelines.
    pub fn new(ctx: &Context) -> Result<Self> {
        let render_pass = create_render_pass(ctx, false)?;
        let lean_render_pass = match create_render_pass(ctx, true) {
            Ok(r) => r,
            Err(e) => {
                unsafe { ctx.device.destroy_render_pass(render_pass, None) };
                return Err(e);
            }
        };
        let shaders = [
            &shaders::GBUFFER_VERT,
            &shaders::GBUFFER_FRAG,
            &shaders::GBUFFER_LEAN_VERT,
            &shaders::GBUFFER_LEAN_FRAG,
        ];
        let set = match BoundSet::new::<GbufferBindings>(
            ctx,
            "gbuffer",
            &shaders,
            vk::ShaderStageFlags::VERTEX,
        ) {
            Ok(l) => l,
            Err(e) => {
                unsafe {
                    ctx.device.destroy_render_pass(render_pass, None);
                    ctx.device.destroy_render_pass(lean_render_pass, None);
                }
                return Err(e);
            }
        };
        let mut pass = Self {
            render_pass,
            lean_render_pass,
            set,
            pipelines: [vk::Pipeline::null(); 8],
        };
        for i in 0..8 {
            let (textured, cull, lean) = (i & 1 != 0, i & 2 != 0, i & 4 != 0);
            if textured && lean {
                continue; // a textured object needs the albedo attachment
            }
            let rp = if lean { lean_render_pass } else { render_pass };
            match create_pipeline(ctx, rp, pass.set.layout.layout, textured, cull, lean) {
                Ok(p) => pass.pipelines[pipeline_index(textured, cull, lean)] = p,
                Err(e) => {
                    pass.destroy(ctx);
                    return Err(e);
                }
            }
        }
        Ok(pass)
    }

    /// The framebuffers over the attachments, in the order position, normal,
    /// tangent, albedo, depth.
    pub fn create_framebuffers(
        &self,
        ctx: &Context,
        attachments: [&Image; 5],
    ) -> Result<Framebuffers> {
        let create = |render_pass, views: &[vk::ImageView], name| {
            let info = vk::FramebufferCreateInfo::default()
                .render_pass(render_pass)
                .attachments(views)
                .width(attachments[0].desc.width)
                .height(attachments[0].desc.height)
                .layers(1);
            let fb =
                unsafe { ctx.device.create_framebuffer(&info, None) }.vk("vkCreateFramebuffer")?;
            ctx.set_name(fb, name);
            Ok(fb)
        };
        let views = attachments.map(|i| i.view);
        let full = create(self.render_pass, &views, "gbuffer.framebuffer")?;
        let lean = [views[0], views[1], views[4]];
        match create(self.lean_render_pass, &lean, "gbuffer.framebuffer.lean") {
            Ok(lean) => Ok(Framebuffers { full, lean }),
            Err(e) => {
                unsafe { ctx.device.destroy_framebuffer(full, None) };
                Err(e)
            }
        }
    }

    /// Records the pass; `lean`: without the tangent and albedo attachments, which
    /// are then left as they were (no draw may be textured).
    pub fn record<'a>(
        &self,
        rec: &mut Recorder<'a>,
        targets: &GbufferTargets<'a>,
        scene: &GbufferScene<'a>,
        aspect: f32,
        lean: bool,
    ) -> Result<()> {
        debug_assert!(!lean || scene.draws.iter().all(|d| !d.textured));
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
        let colors = if lean { 2 } else { 4 };
        for image in &targets.colors[..colors] {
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
        self.draw(rec, targets, scene, aspect, lean);
        Ok(())
    }

    /// The render pass and its draws.
    fn draw(
        &self,
        rec: &Recorder<'_>,
        targets: &GbufferTargets<'_>,
        scene: &GbufferScene<'_>,
        aspect: f32,
        lean: bool,
    ) {
        let (d, cmd) = (&rec.ctx().device, rec.cmd());
        let extent = vk::Extent2D {
            width: targets.depth.desc.width,
            height: targets.depth.desc.height,
        };
        let (render_pass, framebuffer) = if lean {
            (self.lean_render_pass, targets.framebuffers.lean)
        } else {
            (self.render_pass, targets.framebuffers.full)
        };
        let clear = clear_values(lean);
        let area = vk::Rect2D {
            offset: vk::Offset2D { x: 0, y: 0 },
            extent,
        };
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(render_pass)
            .framebuffer(framebuffer)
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
                let index =
                    pipeline_index(draw.textured, draw.culls_back_faces(scene.camera), lean);
                if bound != Some(index) {
                    d.cmd_bind_pipeline(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        self.pipelines[index],
                    );
                    bound = Some(index);
                }
                let push = GbufferPush {
                    view_proj: view_proj.to_cols_array_2d(),
                    object: draw.object,
                    _pad: [0; 3],
                };
                let stages = vk::ShaderStageFlags::VERTEX;
                d.cmd_push_constants(cmd, layout, stages, 0, bytemuck::bytes_of(&push));
                let (count, first) = (draw.index_count, draw.first_index);
                d.cmd_draw_indexed(cmd, count, 1, first, draw.vertex_offset, 0);
            }
            d.cmd_end_render_pass(cmd);
        }
    }

    /// Destroys the pipelines, layout and render pass.
    pub fn destroy(self, ctx: &Context) {
        for pipeline in self.pipelines {
            if pipeline != vk::Pipeline::null() {
                ctx.destroy_pipeline(pipeline);
            }
        }
        self.set.destroy(ctx);
        unsafe {
            ctx.device.destroy_render_pass(self.render_pass, None);
            ctx.device.destroy_render_pass(self.lean_render_pass, None);
        }
    }
}

/// Clear values in attachment order (lean: position, normal, depth): zero, which
/// in position.w means that nothing is drawn.
fn clear_values(lean: bool) -> Vec<vk::ClearValue> {
    let zero = vk::ClearValue {
        color: vk::ClearColorValue { uint32: [0; 4] },
    };
    let depth = vk::ClearValue {
        depth_stencil: vk::ClearDepthStencilValue {
            depth: 1.0,
            stencil: 0,
        },
    };
    if lean {
        vec![zero, zero, depth]
    } else {
        vec![zero, zero, zero, zero, depth]
    }
}

/// `lean`: without the tangent and albedo attachments. Attachments begin and end in
/// their attachment layouts, so the render pass needs no dependency of its own: the
/// recorder orders it after earlier uses and before later ones.
fn create_render_pass(ctx: &Context, lean: bool) -> Result<vk::RenderPass> {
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
    let mut attachments = vec![color(POSITION_FORMAT), color(NORMAL_FORMAT)];
    if !lean {
        attachments.extend([color(TANGENT_FORMAT), color(ALBEDO_FORMAT)]);
    }
    let colors = attachments.len() as u32;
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
    let color_refs: Vec<_> = (0..colors)
        .map(|i| {
            vk::AttachmentReference::default()
                .attachment(i)
                .layout(COLOR_LAYOUT)
        })
        .collect();
    let depth_ref = vk::AttachmentReference::default()
        .attachment(colors)
        .layout(DEPTH_LAYOUT);
    let subpasses = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_refs)
        .depth_stencil_attachment(&depth_ref)];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses);
    let rp = unsafe { ctx.device.create_render_pass(&info, None) }.vk("vkCreateRenderPass")?;
    ctx.set_name(
        rp,
        if lean {
            "gbuffer.render_pass.lean"
        } else {
            "gbuffer.render_pass"
        },
    );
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

/// Where the pipeline for a draw that is (or is not) textured, culls (or does not
/// cull) back faces and is lean (or not) sits in [`GbufferPass::pipelines`].
fn pipeline_index(textured: bool, cull: bool, lean: bool) -> usize {
    usize::from(textured) | usize::from(cull) << 1 | usize::from(lean) << 2
}

fn create_pipeline(
    ctx: &Context,
    render_pass: vk::RenderPass,
    layout: vk::PipelineLayout,
    textured: bool,
    cull: bool,
    lean: bool,
) -> Result<vk::Pipeline> {
    let (vert, frag) = if lean {
        (&shaders::GBUFFER_LEAN_VERT, &shaders::GBUFFER_LEAN_FRAG)
    } else {
        (&shaders::GBUFFER_VERT, &shaders::GBUFFER_FRAG)
    };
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
    let result = create_graphics_pipeline(ctx, &stages, render_pass, layout, cull, lean);
    unsafe {
        ctx.device.destroy_shader_module(vert, None);
        ctx.device.destroy_shader_module(frag, None);
    }
    let pipeline = result?;
    let name = format!(
        "gbuffer.pipeline{}{}{}",
        if textured != 0 { ".textured" } else { "" },
        if cull { ".cull" } else { "" },
        if lean { ".lean" } else { "" }
    );
    ctx.set_name(pipeline, &name);
    Ok(pipeline)
}

/// The vertex attributes of [`GpuVertex`]: position, normal, tangent, uv, colour.
fn vertex_attributes() -> [vk::VertexInputAttributeDescription; 5] {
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
    ]
}

/// The fixed-function state around `stages`: two-sided, or culling back faces.
fn create_graphics_pipeline(
    ctx: &Context,
    stages: &[vk::PipelineShaderStageCreateInfo<'_>],
    render_pass: vk::RenderPass,
    layout: vk::PipelineLayout,
    cull: bool,
    lean: bool,
) -> Result<vk::Pipeline> {
    let bindings = [vk::VertexInputBindingDescription::default()
        .binding(0)
        .stride(size_of::<GpuVertex>() as u32)
        .input_rate(vk::VertexInputRate::VERTEX)];
    let attributes = vertex_attributes();
    // Lean: position and normal only.
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
        .vertex_binding_descriptions(&bindings)
        .vertex_attribute_descriptions(&attributes[..if lean { 2 } else { 5 }]);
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
    // Lean: no tangent and albedo attachments.
    let blend_attachments = [vk::PipelineColorBlendAttachmentState::default()
        .color_write_mask(vk::ColorComponentFlags::RGBA); 4];
    let colors = if lean { 2 } else { 4 };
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
            closed_bounds,
        }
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
