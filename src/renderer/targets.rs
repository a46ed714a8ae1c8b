//! The render targets of one image size: the G-buffer and depth images, the HDR and
//! 8-bit outputs (storage buffers in row order: cheaper to store to than images on
//! llvmpipe, and read back as they are), the
//! G-buffer pass's framebuffers, the culling buffers, and the host-visible buffers
//! the results are read back into (each made on the first frame that reads it). The
//! G-buffer's optional attachments (pbr, emissive) and the framebuffers of the
//! layouts beyond lean and full are made on the first frame whose layout has them.

use super::settings::Outputs;
use crate::error::Result;
use crate::gpu::{Buffer, BufferDesc, Context, Image, ImageDesc};
use crate::passes::cull::CullBuffers;
use crate::passes::gbuffer::{self, GbufferLayout, GbufferPass, GbufferTargets};
use crate::passes::{farfield, shade, tonemap};
use ash::vk;

/// Index of each G-buffer colour attachment in [`Targets::gbuffer`]
/// (`docs/gbuffer.md`).
pub const POSITION: usize = 0;
/// The normal attachment.
pub const NORMAL: usize = 1;
/// The tangent attachment.
pub const TANGENT: usize = 2;
/// The albedo attachment.
pub const ALBEDO: usize = 3;
/// The optional attachments' indices in [`Targets::optional`] (locations 4, 5).
pub const PBR: usize = 0;
/// The emissive attachment.
pub const EMISSIVE: usize = 1;
/// Bytes per pixel of each attachment, in location order (position, normal,
/// tangent, albedo, pbr, emissive).
pub const GBUFFER_TEXEL_BYTES: [u64; 6] = [16, 4, 4, 4, 4, 4];

/// Images and buffers for `width`×`height` frames.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    /// Position, normal, tangent, albedo: the colour attachments in order.
    pub gbuffer: [Image; 4],
    /// The optional pbr and emissive attachments, made on the first frame that has
    /// them.
    pub optional: [Option<Image>; 2],
    /// A 1×1 image bound where a frame has no optional attachment (never read).
    pub placeholder: Image,
    pub depth: Image,
    /// RGBA32F per pixel, row by row ([`shade::HDR_TEXEL_BYTES`]).
    pub hdr: Buffer,
    /// RGBA8 per pixel, row by row ([`tonemap::LDR_TEXEL_BYTES`]).
    pub ldr: Buffer,
    /// Per [`GbufferLayout::index`] (null until made).
    pub framebuffers: [vk::Framebuffer; GbufferLayout::COUNT],
    pub cull: CullBuffers,
    pub readback: Readback,
    /// The error-bound image and its readback buffer, made on the first frame of a
    /// mode other than naive.
    pub bound: Option<(Image, Buffer)>,
    /// The far field's fallback list ([`farfield::fallback_bytes`]), made with the
    /// error-bound image.
    pub fallback: Option<Buffer>,
}

/// Host-visible copies of the results, each made on the first frame that reads it.
#[derive(Default)]
pub struct Readback {
    pub hdr: Option<Buffer>,
    pub ldr: Option<Buffer>,
    pub gbuffer: Option<[Buffer; 4]>,
    /// The optional attachments' (pbr, emissive), made on the first frame that reads
    /// the G-buffer back and has them.
    pub optional: [Option<Buffer>; 2],
}

impl Targets {
    /// Makes every target and the lean and full framebuffers; on failure destroys
    /// what was made.
    pub fn new(ctx: &Context, pass: &GbufferPass, width: u32, height: u32) -> Result<Self> {
        use vk::ImageUsageFlags as U;
        let desc = |format| ImageDesc::new_2d(width, height, format);
        let [position, normal, tangent, albedo, depth, placeholder] = ctx.create_images([
            ("gbuffer.position", attachment_desc(width, height, 0)),
            ("gbuffer.normal", attachment_desc(width, height, 1)),
            ("gbuffer.tangent", attachment_desc(width, height, 2)),
            ("gbuffer.albedo", attachment_desc(width, height, 3)),
            (
                "gbuffer.depth",
                desc(gbuffer::DEPTH_FORMAT).usage(U::DEPTH_STENCIL_ATTACHMENT),
            ),
            (
                "gbuffer.placeholder",
                ImageDesc::new_2d(1, 1, gbuffer::PBR_FORMAT).usage(U::STORAGE),
            ),
        ])?;
        let images = [position, normal, tangent, albedo, depth, placeholder];
        let pixels = u64::from(width) * u64::from(height);
        let output = |bytes| {
            let usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC;
            BufferDesc::gpu_only(pixels * bytes, usage)
        };
        let made = ctx
            .create_buffers([
                ("hdr", output(shade::HDR_TEXEL_BYTES)),
                ("ldr", output(tonemap::LDR_TEXEL_BYTES)),
            ])
            .and_then(|outputs| match CullBuffers::new(ctx, width, height) {
                Ok(cull) => Ok((outputs, cull)),
                Err(e) => {
                    outputs.into_iter().for_each(|b| ctx.destroy_buffer(b));
                    Err(e)
                }
            });
        let ([hdr, ldr], cull) = match made {
            Ok(m) => m,
            Err(e) => {
                images.into_iter().for_each(|i| ctx.destroy_image(i));
                return Err(e);
            }
        };
        let [position, normal, tangent, albedo, depth, placeholder] = images;
        let mut t = Self {
            width,
            height,
            gbuffer: [position, normal, tangent, albedo],
            optional: [None, None],
            placeholder,
            depth,
            hdr,
            ldr,
            framebuffers: [vk::Framebuffer::null(); GbufferLayout::COUNT],
            cull,
            readback: Readback::default(),
            bound: None,
            fallback: None,
        };
        for layout in [GbufferLayout::LEAN, GbufferLayout::FULL] {
            if let Err(e) = t.ensure_layout(ctx, pass, layout) {
                t.destroy(ctx);
                return Err(e);
            }
        }
        Ok(t)
    }

    /// Makes the optional attachments and the framebuffer `layout` (prepared in
    /// `pass`) needs, once each.
    pub fn ensure_layout(
        &mut self,
        ctx: &Context,
        pass: &GbufferPass,
        layout: GbufferLayout,
    ) -> Result<()> {
        for (k, name) in [(PBR, "gbuffer.pbr"), (EMISSIVE, "gbuffer.emissive")] {
            if layout.has(4 + k) && self.optional[k].is_none() {
                let desc = attachment_desc(self.width, self.height, 4 + k);
                self.optional[k] = Some(ctx.create_image(desc, name)?);
            }
        }
        if self.framebuffers[layout.index()] == vk::Framebuffer::null() {
            let t = self.gbuffer_targets(layout);
            let fb = pass.create_framebuffer(ctx, layout, t.colors, &self.depth)?;
            self.framebuffers[layout.index()] = fb;
        }
        Ok(())
    }

    /// Makes the readback buffers `what` needs, once each.
    pub fn ensure_readback(&mut self, ctx: &Context, what: Outputs) -> Result<()> {
        let pixels = u64::from(self.width) * u64::from(self.height);
        let rb = &mut self.readback;
        if what.hdr && rb.hdr.is_none() {
            let bytes = pixels * shade::HDR_TEXEL_BYTES;
            rb.hdr = Some(ctx.create_buffer(BufferDesc::readback(bytes), "readback.hdr")?);
        }
        if what.ldr && rb.ldr.is_none() {
            let bytes = pixels * tonemap::LDR_TEXEL_BYTES;
            rb.ldr = Some(ctx.create_buffer(BufferDesc::readback(bytes), "readback.ldr")?);
        }
        if what.gbuffer && rb.gbuffer.is_none() {
            let desc = |i: usize| BufferDesc::readback(pixels * GBUFFER_TEXEL_BYTES[i]);
            rb.gbuffer = Some(ctx.create_buffers([
                ("readback.position", desc(POSITION)),
                ("readback.normal", desc(NORMAL)),
                ("readback.tangent", desc(TANGENT)),
                ("readback.albedo", desc(ALBEDO)),
            ])?);
        }
        Ok(())
    }

    /// Makes the readback buffers of `layout`'s optional attachments, once each.
    pub fn ensure_optional_readback(&mut self, ctx: &Context, layout: GbufferLayout) -> Result<()> {
        let pixels = u64::from(self.width) * u64::from(self.height);
        for (k, name) in [(PBR, "readback.pbr"), (EMISSIVE, "readback.emissive")] {
            if layout.has(4 + k) && self.readback.optional[k].is_none() {
                let desc = BufferDesc::readback(pixels * GBUFFER_TEXEL_BYTES[4 + k]);
                self.readback.optional[k] = Some(ctx.create_buffer(desc, name)?);
            }
        }
        Ok(())
    }

    /// Makes the error-bound image and its readback buffer, and the far field's
    /// fallback list, once.
    pub fn ensure_bound(&mut self, ctx: &Context) -> Result<()> {
        if self.fallback.is_none() {
            let usage = vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::INDIRECT_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST;
            let bytes = farfield::fallback_bytes(self.width, self.height);
            let desc = BufferDesc::gpu_only(bytes, usage);
            self.fallback = Some(ctx.create_buffer(desc, "farfield.fallback")?);
        }
        if self.bound.is_some() {
            return Ok(());
        }
        let usage = vk::ImageUsageFlags::STORAGE
            | vk::ImageUsageFlags::TRANSFER_SRC
            | vk::ImageUsageFlags::TRANSFER_DST;
        let desc = ImageDesc::new_2d(self.width, self.height, farfield::BOUND_FORMAT).usage(usage);
        let image = ctx.create_image(desc, "bound")?;
        let pixels = u64::from(self.width) * u64::from(self.height);
        match ctx.create_buffer(BufferDesc::readback(pixels * 16), "readback.bound") {
            Ok(buffer) => {
                self.bound = Some((image, buffer));
                Ok(())
            }
            Err(e) => {
                ctx.destroy_image(image);
                Err(e)
            }
        }
    }

    /// The G-buffer pass's view of the targets in `layout` (ensured).
    pub fn gbuffer_targets(&self, layout: GbufferLayout) -> GbufferTargets<'_> {
        let g = &self.gbuffer;
        let optional = |k: usize| self.optional[k].as_ref().filter(|_| layout.has(4 + k));
        let full = |i: usize| Some(&g[i]).filter(|_| !layout.lean);
        GbufferTargets {
            layout,
            colors: [
                Some(&g[POSITION]),
                Some(&g[NORMAL]),
                full(TANGENT),
                full(ALBEDO),
                optional(PBR),
                optional(EMISSIVE),
            ],
            depth: &self.depth,
            framebuffer: self.framebuffers[layout.index()],
        }
    }

    /// The optional attachment `k` ([`PBR`], [`EMISSIVE`]) where `layout` has it,
    /// else the placeholder.
    pub fn optional_or_placeholder(&self, layout: GbufferLayout, k: usize) -> &Image {
        match &self.optional[k] {
            Some(i) if layout.has(4 + k) => i,
            _ => &self.placeholder,
        }
    }

    /// Destroys everything.
    pub fn destroy(self, ctx: &Context) {
        gbuffer::destroy_framebuffers(ctx, &self.framebuffers);
        for i in self
            .gbuffer
            .into_iter()
            .chain(self.optional.into_iter().flatten())
            .chain([self.placeholder, self.depth])
        {
            ctx.destroy_image(i);
        }
        ctx.destroy_buffer(self.hdr);
        ctx.destroy_buffer(self.ldr);
        self.cull.destroy(ctx);
        if let Some((image, buffer)) = self.bound {
            ctx.destroy_image(image);
            ctx.destroy_buffer(buffer);
        }
        if let Some(buffer) = self.fallback {
            ctx.destroy_buffer(buffer);
        }
        let r = self.readback;
        for b in [r.hdr, r.ldr]
            .into_iter()
            .flatten()
            .chain(r.gbuffer.into_iter().flatten())
            .chain(r.optional.into_iter().flatten())
        {
            ctx.destroy_buffer(b);
        }
    }
}

/// Colour attachment `location`'s image: read by the shade passes (surface.glsl) as
/// a storage image, but the albedo, sampled (an sRGB-bytes image read with
/// `texelFetch`), and read back.
fn attachment_desc(width: u32, height: u32, location: usize) -> ImageDesc {
    use vk::ImageUsageFlags as U;
    let mut usage = U::COLOR_ATTACHMENT | U::SAMPLED | U::TRANSFER_SRC;
    if location != ALBEDO {
        usage |= U::STORAGE;
    }
    ImageDesc::new_2d(width, height, gbuffer::COLOR_FORMATS[location]).usage(usage)
}
