//! The render targets of one image size: the G-buffer, depth, HDR and LDR images, the
//! G-buffer pass's framebuffers, the culling buffers, and the host-visible buffers
//! the results are read back into (each made on the first frame that reads it).

use super::settings::Outputs;
use crate::error::Result;
use crate::gpu::{Buffer, BufferDesc, Context, Image, ImageDesc};
use crate::passes::cull::CullBuffers;
use crate::passes::gbuffer::{self, Framebuffers, GbufferPass, GbufferTargets};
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
/// Bytes per pixel of each, in that order.
pub const GBUFFER_TEXEL_BYTES: [u64; 4] = [16, 4, 4, 4];

/// Images and buffers for `width`×`height` frames.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    /// Position, normal, tangent, albedo: the colour attachments in order.
    pub gbuffer: [Image; 4],
    pub depth: Image,
    pub hdr: Image,
    pub ldr: Image,
    pub framebuffers: Framebuffers,
    pub cull: CullBuffers,
    pub readback: Readback,
    /// The error-bound image and its readback buffer, made on the first frame of a
    /// mode other than naive.
    pub bound: Option<(Image, Buffer)>,
}

/// Host-visible copies of the results, each made on the first frame that reads it.
#[derive(Default)]
pub struct Readback {
    pub hdr: Option<Buffer>,
    pub ldr: Option<Buffer>,
    pub gbuffer: Option<[Buffer; 4]>,
}

impl Targets {
    /// Makes every target; on failure destroys what was made.
    pub fn new(ctx: &Context, pass: &GbufferPass, width: u32, height: u32) -> Result<Self> {
        use vk::ImageUsageFlags as U;
        let storage = U::STORAGE | U::TRANSFER_SRC;
        // Read by the shade passes (surface.glsl): the albedo sampled, the rest as
        // storage images.
        let attachment = U::COLOR_ATTACHMENT | U::SAMPLED | U::TRANSFER_SRC;
        let st = attachment | U::STORAGE;
        let desc = |format| ImageDesc::new_2d(width, height, format);
        let [position, normal, tangent, albedo, depth, hdr, ldr] = ctx.create_images([
            ("gbuffer.position", desc(gbuffer::POSITION_FORMAT).usage(st)),
            ("gbuffer.normal", desc(gbuffer::NORMAL_FORMAT).usage(st)),
            ("gbuffer.tangent", desc(gbuffer::TANGENT_FORMAT).usage(st)),
            (
                "gbuffer.albedo",
                desc(gbuffer::ALBEDO_FORMAT).usage(attachment),
            ),
            (
                "gbuffer.depth",
                desc(gbuffer::DEPTH_FORMAT).usage(U::DEPTH_STENCIL_ATTACHMENT),
            ),
            ("hdr", desc(shade::HDR_FORMAT).usage(storage)),
            ("ldr", desc(tonemap::LDR_FORMAT).usage(storage)),
        ])?;
        let images = [position, normal, tangent, albedo, depth, hdr, ldr];
        let destroy_images = |images: [Image; 7]| images.map(|i| ctx.destroy_image(i));
        let framebuffers = match pass.create_framebuffers(
            ctx,
            [&images[0], &images[1], &images[2], &images[3], &images[4]],
        ) {
            Ok(f) => f,
            Err(e) => {
                destroy_images(images);
                return Err(e);
            }
        };
        let cull = match CullBuffers::new(ctx, width, height) {
            Ok(c) => c,
            Err(e) => {
                framebuffers.destroy(ctx);
                destroy_images(images);
                return Err(e);
            }
        };
        let [position, normal, tangent, albedo, depth, hdr, ldr] = images;
        Ok(Self {
            width,
            height,
            gbuffer: [position, normal, tangent, albedo],
            depth,
            hdr,
            ldr,
            framebuffers,
            cull,
            readback: Readback::default(),
            bound: None,
        })
    }

    /// Makes the readback buffers `what` needs, once each.
    pub fn ensure_readback(&mut self, ctx: &Context, what: Outputs) -> Result<()> {
        let pixels = u64::from(self.width) * u64::from(self.height);
        let rb = &mut self.readback;
        if what.hdr && rb.hdr.is_none() {
            rb.hdr = Some(ctx.create_buffer(BufferDesc::readback(pixels * 16), "readback.hdr")?);
        }
        if what.ldr && rb.ldr.is_none() {
            rb.ldr = Some(ctx.create_buffer(BufferDesc::readback(pixels * 4), "readback.ldr")?);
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

    /// Makes the error-bound image and its readback buffer, once.
    pub fn ensure_bound(&mut self, ctx: &Context) -> Result<()> {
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

    /// The G-buffer pass's view of the targets.
    pub fn gbuffer_targets(&self) -> GbufferTargets<'_> {
        GbufferTargets {
            colors: [
                &self.gbuffer[POSITION],
                &self.gbuffer[NORMAL],
                &self.gbuffer[TANGENT],
                &self.gbuffer[ALBEDO],
            ],
            depth: &self.depth,
            framebuffers: self.framebuffers,
        }
    }

    /// Destroys everything.
    pub fn destroy(self, ctx: &Context) {
        self.framebuffers.destroy(ctx);
        for i in self
            .gbuffer
            .into_iter()
            .chain([self.depth, self.hdr, self.ldr])
        {
            ctx.destroy_image(i);
        }
        self.cull.destroy(ctx);
        if let Some((image, buffer)) = self.bound {
            ctx.destroy_image(image);
            ctx.destroy_buffer(buffer);
        }
        let r = self.readback;
        for b in [r.hdr, r.ldr]
            .into_iter()
            .flatten()
            .chain(r.gbuffer.into_iter().flatten())
        {
            ctx.destroy_buffer(b);
        }
    }
}
