//! The render targets of one image size: the G-buffer, depth, HDR and LDR images, the
//! G-buffer pass's framebuffers, the culling buffers, and the host-visible buffers
//! the results are read back into.

use crate::error::Result;
use crate::gpu::{Buffer, BufferDesc, Context, Image, ImageDesc};
use crate::passes::cull::CullBuffers;
use crate::passes::gbuffer::{self, Framebuffers, GbufferPass, GbufferTargets};
use crate::passes::{farfield, shade, tonemap};
use ash::vk;

/// Index of each G-buffer colour attachment in [`Targets::gbuffer`].
pub const POSITION: usize = 0;
/// The normal attachment.
pub const NORMAL: usize = 1;
/// The material attachment.
pub const MATERIAL: usize = 2;
/// The tangent attachment.
pub const TANGENT: usize = 3;
/// The albedo attachment.
pub const ALBEDO: usize = 4;

/// Images and buffers for `width`×`height` frames.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    /// Position, normal, material, tangent, albedo: the colour attachments in order.
    pub gbuffer: [Image; 5],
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

/// Host-visible copies of the results.
pub struct Readback {
    pub hdr: Buffer,
    pub ldr: Buffer,
    /// Made on the first frame that reads the G-buffer back.
    pub gbuffer: Option<[Buffer; 5]>,
}

impl Targets {
    /// Makes every target; on failure destroys what was made.
    pub fn new(ctx: &Context, pass: &GbufferPass, width: u32, height: u32) -> Result<Self> {
        let storage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC;
        let attachment = storage | vk::ImageUsageFlags::COLOR_ATTACHMENT;
        let desc = |format| ImageDesc::new_2d(width, height, format);
        let [position, normal, material, tangent, albedo, depth, hdr, ldr] =
            ctx.create_images([
                (
                    "gbuffer.position",
                    desc(gbuffer::POSITION_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.normal",
                    desc(gbuffer::NORMAL_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.material",
                    desc(gbuffer::MATERIAL_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.tangent",
                    desc(gbuffer::TANGENT_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.albedo",
                    desc(gbuffer::ALBEDO_FORMAT).usage(attachment),
                ),
                (
                    "gbuffer.depth",
                    desc(gbuffer::DEPTH_FORMAT)
                        .usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
                ),
                ("hdr", desc(shade::HDR_FORMAT).usage(storage)),
                ("ldr", desc(tonemap::LDR_FORMAT).usage(storage)),
            ])?;
        let images = [position, normal, material, tangent, albedo, depth, hdr, ldr];
        let destroy_images = |images: [Image; 8]| images.map(|i| ctx.destroy_image(i));
        let framebuffers = match pass.create_framebuffers(
            ctx,
            [
                &images[0], &images[1], &images[2], &images[3], &images[4], &images[5],
            ],
        ) {
            Ok(f) => f,
            Err(e) => {
                destroy_images(images);
                return Err(e);
            }
        };
        let rest = CullBuffers::new(ctx, width, height).and_then(|cull| {
            let pixels = u64::from(width) * u64::from(height);
            match ctx.create_buffers([
                ("readback.hdr", BufferDesc::readback(pixels * 16)),
                ("readback.ldr", BufferDesc::readback(pixels * 4)),
            ]) {
                Ok([hdr, ldr]) => Ok((
                    cull,
                    Readback {
                        hdr,
                        ldr,
                        gbuffer: None,
                    },
                )),
                Err(e) => {
                    cull.destroy(ctx);
                    Err(e)
                }
            }
        });
        let (cull, readback) = match rest {
            Ok(r) => r,
            Err(e) => {
                framebuffers.destroy(ctx);
                destroy_images(images);
                return Err(e);
            }
        };
        let [position, normal, material, tangent, albedo, depth, hdr, ldr] = images;
        Ok(Self {
            width,
            height,
            gbuffer: [position, normal, material, tangent, albedo],
            depth,
            hdr,
            ldr,
            framebuffers,
            cull,
            readback,
            bound: None,
        })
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
                &self.gbuffer[MATERIAL],
                &self.gbuffer[TANGENT],
                &self.gbuffer[ALBEDO],
            ],
            depth: &self.depth,
            framebuffers: self.framebuffers,
        }
    }

    /// Makes the G-buffer's readback buffers, once.
    pub fn ensure_gbuffer_readback(&mut self, ctx: &Context) -> Result<()> {
        if self.readback.gbuffer.is_some() {
            return Ok(());
        }
        let pixels = u64::from(self.width) * u64::from(self.height);
        let desc = |bytes_per_pixel: u64| BufferDesc::readback(pixels * bytes_per_pixel);
        self.readback.gbuffer = Some(ctx.create_buffers([
            ("readback.position", desc(16)),
            ("readback.normal", desc(16)),
            ("readback.material", desc(4)),
            ("readback.tangent", desc(16)),
            ("readback.albedo", desc(16)),
        ])?);
        Ok(())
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
            .chain(r.gbuffer.into_iter().flatten())
        {
            ctx.destroy_buffer(b);
        }
    }
}
