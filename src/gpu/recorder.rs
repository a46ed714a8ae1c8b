//! Records a submission from what each command declares it reads and writes, and
//! derives every barrier and layout transition from those declarations.
//!
//! Each command first states its uses of buffers and images ([`Recorder::use_buffer`],
//! [`Recorder::use_image`]: a pipeline stage, an access, an image layout); compute
//! dispatches state theirs through their shaders' reflected bindings
//! (`passes::compute`). The recorder keeps, per resource, the last write that later
//! accesses have not yet been made to see, the stages that read it since, what has
//! been made visible, and an image's layout, and before the command it records one
//! `vkCmdPipelineBarrier` holding every dependency the uses imply: read after write
//! (a memory dependency), write after read (an execution dependency), write after
//! write, and layout transitions. Nothing is synchronised that the declarations do
//! not ask for.
//!
//! A submission starts knowing nothing of what earlier ones did: a resource's first
//! use in it waits for every earlier command and write (`ALL_COMMANDS`,
//! `MEMORY_WRITE`), which also orders frames after uploads and after each other.
//! Images carry their layout from one submission to the next; a submission that
//! fails leaves its images' layouts `UNDEFINED`, which every next use may
//! transition from (render targets are rewritten every frame).

use super::image::subresource_range;
use super::timestamps::Timestamps;
use super::{Buffer, Context, Image};
use ash::vk;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};

/// How a command uses a resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Use {
    /// The stages that access it.
    pub stage: vk::PipelineStageFlags,
    /// The accesses.
    pub access: vk::AccessFlags,
    /// The layout an image must be in (ignored for buffers).
    pub layout: vk::ImageLayout,
    /// The command overwrites all of the image, so its contents may be discarded.
    pub discard: bool,
}

impl Use {
    /// Source of a copy.
    pub const TRANSFER_READ: Use = Use::new(
        vk::PipelineStageFlags::TRANSFER,
        vk::AccessFlags::TRANSFER_READ,
        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    );
    /// Destination of a copy, fill or update.
    pub const TRANSFER_WRITE: Use = Use::new(
        vk::PipelineStageFlags::TRANSFER,
        vk::AccessFlags::TRANSFER_WRITE,
        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    );
    /// Read by the host once the submission has finished.
    pub const HOST_READ: Use = Use::new(
        vk::PipelineStageFlags::HOST,
        vk::AccessFlags::HOST_READ,
        vk::ImageLayout::GENERAL,
    );

    /// A use that keeps the image's contents.
    pub const fn new(
        stage: vk::PipelineStageFlags,
        access: vk::AccessFlags,
        layout: vk::ImageLayout,
    ) -> Self {
        Self {
            stage,
            access,
            layout,
            discard: false,
        }
    }

    /// The same use, overwriting all of the image.
    pub const fn discarding(self) -> Self {
        Self {
            discard: true,
            ..self
        }
    }

    /// The write accesses among this use's.
    fn write_access(&self) -> vk::AccessFlags {
        self.access
            & (vk::AccessFlags::SHADER_WRITE
                | vk::AccessFlags::TRANSFER_WRITE
                | vk::AccessFlags::HOST_WRITE
                | vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE
                | vk::AccessFlags::MEMORY_WRITE)
    }

    fn writes(&self) -> bool {
        !self.write_access().is_empty()
    }
}

/// What the recorder knows of one resource.
#[derive(Clone, Copy, Debug)]
struct State {
    layout: vk::ImageLayout,
    /// The last write, until every later access has been made to see it.
    write: Option<(vk::PipelineStageFlags, vk::AccessFlags)>,
    /// Stages and accesses the last write has been made visible to.
    visible: (vk::PipelineStageFlags, vk::AccessFlags),
    /// Stages that read since the last write.
    readers: vk::PipelineStageFlags,
}

impl State {
    /// A resource whose earlier uses (in earlier submissions) are unknown.
    fn unknown(layout: vk::ImageLayout) -> Self {
        Self {
            layout,
            write: Some((
                vk::PipelineStageFlags::ALL_COMMANDS,
                vk::AccessFlags::MEMORY_WRITE,
            )),
            visible: (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty()),
            readers: vk::PipelineStageFlags::ALL_COMMANDS,
        }
    }
}

/// Handle of a buffer or image (the kinds kept apart).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Key {
    Buffer(vk::Buffer),
    Image(vk::Image),
}

/// The barrier the next command needs, gathered from its uses.
#[derive(Default)]
struct Pending {
    src: vk::PipelineStageFlags,
    dst: vk::PipelineStageFlags,
    src_access: vk::AccessFlags,
    dst_access: vk::AccessFlags,
    images: Vec<vk::ImageMemoryBarrier<'static>>,
}

/// One command buffer being recorded, and what its commands have declared so far.
pub struct Recorder<'a> {
    ctx: &'a Context,
    id: u64,
    cmd: vk::CommandBuffer,
    states: HashMap<Key, State>,
    /// The images used, for their layouts at the end.
    images: HashMap<vk::Image, &'a Image>,
    pending: Pending,
    stamps: Option<&'a Timestamps>,
}

impl<'a> Recorder<'a> {
    /// A recorder over `cmd`, which is recording.
    pub(crate) fn new(ctx: &'a Context, cmd: vk::CommandBuffer) -> Self {
        static RECORDINGS: AtomicU64 = AtomicU64::new(1);
        Self {
            ctx,
            id: RECORDINGS.fetch_add(1, Ordering::Relaxed),
            cmd,
            states: HashMap::new(),
            images: HashMap::new(),
            pending: Pending::default(),
            stamps: None,
        }
    }

    /// This recording's number, unique in the process.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The context.
    pub fn ctx(&self) -> &'a Context {
        self.ctx
    }

    /// The command buffer, for a command whose uses were declared and flushed.
    pub fn cmd(&self) -> vk::CommandBuffer {
        self.cmd
    }

    /// Resets `stamps` and writes timestamps into them from now on.
    pub fn time_with(&mut self, stamps: Option<&'a Timestamps>) {
        self.stamps = stamps;
        if let Some(s) = stamps {
            s.reset(self.ctx, self.cmd);
        }
    }

    /// Writes timestamps into `stamps`, reset by an earlier submission, from now on.
    pub fn continue_timing(&mut self, stamps: Option<&'a Timestamps>) {
        self.stamps = stamps;
    }

    /// Timestamp `index` once the work recorded so far reaches `stage` (a no-op
    /// without timestamps).
    pub fn stamp(&mut self, stage: vk::PipelineStageFlags, index: u32) {
        if let Some(s) = self.stamps {
            s.write(self.ctx, self.cmd, stage, index);
        }
    }

    /// Declares that the next command uses `buffer` so.
    pub fn use_buffer(&mut self, buffer: &Buffer, u: Use) {
        let state = self
            .states
            .entry(Key::Buffer(buffer.raw))
            .or_insert_with(|| State::unknown(vk::ImageLayout::UNDEFINED));
        let (src, src_access) = dependency(state, &u, false);
        if !src.is_empty() {
            self.pending.src |= src;
            self.pending.dst |= u.stage;
            self.pending.src_access |= src_access;
            self.pending.dst_access |= u.access;
        }
        update(state, &u);
    }

    /// Declares that the next command uses `image` so.
    pub fn use_image(&mut self, image: &'a Image, u: Use) {
        let state = self.states.entry(Key::Image(image.raw)).or_insert_with(|| {
            let layout = image.layout();
            if layout == vk::ImageLayout::UNDEFINED {
                // Never used: nothing to wait for.
                State {
                    layout,
                    write: None,
                    visible: (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty()),
                    readers: vk::PipelineStageFlags::empty(),
                }
            } else {
                State::unknown(layout)
            }
        });
        self.images.insert(image.raw, image);
        let transition = state.layout != u.layout;
        let (src, src_access) = dependency(state, &u, transition);
        if transition || !src.is_empty() {
            let old = if u.discard {
                vk::ImageLayout::UNDEFINED
            } else {
                state.layout
            };
            self.pending.images.push(
                vk::ImageMemoryBarrier::default()
                    .src_access_mask(src_access)
                    .dst_access_mask(u.access)
                    .old_layout(old)
                    .new_layout(u.layout)
                    .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                    .image(image.raw)
                    .subresource_range(
                        subresource_range(image.desc.aspect())
                            .layer_count(image.desc.layers)
                            .level_count(image.desc.mip_levels),
                    ),
            );
            // A transition with nothing before it still needs a source stage.
            self.pending.src |= if src.is_empty() {
                vk::PipelineStageFlags::TOP_OF_PIPE
            } else {
                src
            };
            self.pending.dst |= u.stage;
        }
        update(state, &u);
    }

    /// Records the barrier the declared uses need, if any.
    pub fn flush(&mut self) {
        let p = std::mem::take(&mut self.pending);
        if p.src.is_empty() && p.images.is_empty() {
            return;
        }
        let memory = [vk::MemoryBarrier::default()
            .src_access_mask(p.src_access)
            .dst_access_mask(p.dst_access)];
        let memory: &[vk::MemoryBarrier] = if p.src_access.is_empty() && p.dst_access.is_empty() {
            &[]
        } else {
            &memory
        };
        unsafe {
            self.ctx.device.cmd_pipeline_barrier(
                self.cmd,
                p.src,
                p.dst,
                vk::DependencyFlags::empty(),
                memory,
                &[],
                &p.images,
            )
        };
    }

    /// Fills `bytes` bytes of `buffer` from its start with the word `value`.
    pub fn fill_buffer(&mut self, buffer: &Buffer, bytes: u64, value: u32) {
        self.use_buffer(buffer, Use::TRANSFER_WRITE);
        self.flush();
        unsafe {
            self.ctx
                .device
                .cmd_fill_buffer(self.cmd, buffer.raw, 0, bytes, value)
        };
    }

    /// Writes `data` (at most 65,536 bytes) to the start of `buffer`.
    pub fn update_buffer(&mut self, buffer: &Buffer, data: &[u8]) {
        self.use_buffer(buffer, Use::TRANSFER_WRITE);
        self.flush();
        unsafe {
            self.ctx
                .device
                .cmd_update_buffer(self.cmd, buffer.raw, 0, data)
        };
    }

    /// Copies the first `bytes` bytes of `src` to `dst`.
    pub fn copy_buffer(&mut self, src: &Buffer, dst: &Buffer, bytes: u64) {
        self.copy_buffers(&[(src, dst, bytes)]);
    }

    /// Copies the first `bytes` of each source to its destination, behind one set of
    /// barriers for all of them.
    pub fn copy_buffers(&mut self, copies: &[(&Buffer, &Buffer, u64)]) {
        for &(src, dst, _) in copies {
            self.use_buffer(src, Use::TRANSFER_READ);
            self.use_buffer(dst, Use::TRANSFER_WRITE);
        }
        self.flush();
        for &(src, dst, bytes) in copies {
            let region = vk::BufferCopy::default().size(bytes);
            unsafe {
                self.ctx
                    .device
                    .cmd_copy_buffer(self.cmd, src.raw, dst.raw, &[region])
            };
        }
    }

    /// Copies each image (all of its first layer) to the start of its buffer,
    /// tightly packed.
    pub fn copy_images_to_buffers(&mut self, copies: &[(&'a Image, &Buffer)]) {
        for &(image, buffer) in copies {
            self.use_image(image, Use::TRANSFER_READ);
            self.use_buffer(buffer, Use::TRANSFER_WRITE);
        }
        self.flush();
        for &(image, buffer) in copies {
            let region = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default()
                        .aspect_mask(image.desc.aspect())
                        .layer_count(1),
                )
                .image_extent(vk::Extent3D {
                    width: image.desc.width,
                    height: image.desc.height,
                    depth: 1,
                });
            unsafe {
                self.ctx.device.cmd_copy_image_to_buffer(
                    self.cmd,
                    image.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    buffer.raw,
                    &[region],
                )
            };
        }
    }

    /// Copies `buffer` into all of `image` with `regions`.
    pub fn copy_buffer_to_image(
        &mut self,
        buffer: &Buffer,
        image: &'a Image,
        regions: &[vk::BufferImageCopy],
    ) {
        self.use_buffer(buffer, Use::TRANSFER_READ);
        self.use_image(image, Use::TRANSFER_WRITE.discarding());
        self.flush();
        unsafe {
            self.ctx.device.cmd_copy_buffer_to_image(
                self.cmd,
                buffer.raw,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                regions,
            )
        };
    }

    /// Clears all of `image` (a colour image) to `value`.
    pub fn clear_image(&mut self, image: &'a Image, value: [f32; 4]) {
        self.use_image(image, Use::TRANSFER_WRITE.discarding());
        self.flush();
        let range = subresource_range(image.desc.aspect()).layer_count(image.desc.layers);
        let color = vk::ClearColorValue { float32: value };
        unsafe {
            self.ctx.device.cmd_clear_color_image(
                self.cmd,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &color,
                &[range],
            )
        };
    }

    /// Fills mip levels 1.. of `image`, whose level 0 was written (in
    /// `TRANSFER_DST_OPTIMAL`, by the previous command), each from the one above by
    /// a linear-filtered blit, and leaves every level ready for `u`. The levels
    /// change layout one by one here (the recorder tracks whole images), so the
    /// barriers between them are made here, by [`mip_barrier`].
    pub fn generate_mips(&mut self, image: &'a Image, u: Use) {
        let levels = image.desc.mip_levels;
        if levels <= 1 {
            self.prepare(image, u);
            return;
        }
        self.use_image(image, Use::TRANSFER_WRITE);
        self.flush();
        let d = &self.ctx.device;
        let transfer = vk::PipelineStageFlags::TRANSFER;
        let (src, dst) = (
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        );
        for level in 1..levels {
            // Level − 1, just written, becomes the blit's source.
            let written = (vk::AccessFlags::TRANSFER_WRITE, dst);
            let to_src = mip_barrier(
                image,
                level - 1,
                written,
                (vk::AccessFlags::TRANSFER_READ, src),
            );
            let blit = mip_blit(image, level);
            unsafe {
                let flags = vk::DependencyFlags::empty();
                d.cmd_pipeline_barrier(self.cmd, transfer, transfer, flags, &[], &[], &[to_src]);
                let raw = image.raw;
                d.cmd_blit_image(self.cmd, raw, src, raw, dst, &[blit], vk::Filter::LINEAR);
            }
        }
        // Every level to `u`'s layout: the sources from TRANSFER_SRC, the last from
        // TRANSFER_DST.
        let done: Vec<_> = (0..levels)
            .map(|level| {
                let before = if level == levels - 1 {
                    (vk::AccessFlags::TRANSFER_WRITE, dst)
                } else {
                    (vk::AccessFlags::TRANSFER_READ, src)
                };
                mip_barrier(image, level, before, (u.access, u.layout))
            })
            .collect();
        unsafe {
            let flags = vk::DependencyFlags::empty();
            d.cmd_pipeline_barrier(self.cmd, transfer, u.stage, flags, &[], &[], &done)
        };
        let state = self
            .states
            .get_mut(&Key::Image(image.raw))
            .expect("used above");
        // As if `u` had been declared after the blits' write and made it visible.
        state.layout = u.layout;
        state.write = Some((transfer, vk::AccessFlags::TRANSFER_WRITE));
        state.visible = (u.stage, u.access);
        state.readers = vk::PipelineStageFlags::empty();
    }

    /// Makes what the commands wrote to `buffers` visible to the host once the
    /// submission has finished.
    pub fn host_reads(&mut self, buffers: &[&Buffer]) {
        for b in buffers {
            self.use_buffer(b, Use::HOST_READ);
        }
        self.flush();
    }

    /// Leaves `image` ready for `u` (a transition where the layout differs).
    pub fn prepare(&mut self, image: &'a Image, u: Use) {
        self.use_image(image, u);
        self.flush();
    }

    /// The layouts the images are left in, to keep with them once the submission
    /// has finished (`ok`), or `UNDEFINED` where it failed.
    pub(crate) fn finish(self, ok: bool) {
        for (raw, image) in &self.images {
            let layout = match self.states.get(&Key::Image(*raw)) {
                Some(s) if ok => s.layout,
                _ => vk::ImageLayout::UNDEFINED,
            };
            image.set_layout(layout);
        }
    }
}

/// The source stages and accesses `u` must wait for, given `state` (empty: none);
/// `transition`: the image changes layout, which is a write.
fn dependency(
    state: &State,
    u: &Use,
    transition: bool,
) -> (vk::PipelineStageFlags, vk::AccessFlags) {
    let writes = u.writes() || transition;
    match state.write {
        Some((stage, access)) => {
            let (seen_stages, seen_access) = state.visible;
            let seen = seen_stages.contains(u.stage) && seen_access.contains(u.access);
            if !writes && seen {
                (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty())
            } else if writes && !state.readers.is_empty() {
                // After both the write and the reads since.
                (stage | state.readers, access)
            } else {
                (stage, access)
            }
        }
        // Write after read: wait for the readers (no memory to make visible).
        None if writes => (state.readers, vk::AccessFlags::empty()),
        None => (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty()),
    }
}

/// `state` after a use `u` (whose dependency has been recorded).
fn update(state: &mut State, u: &Use) {
    if u.writes() {
        state.write = Some((u.stage, u.write_access()));
        state.visible = (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty());
        state.readers = vk::PipelineStageFlags::empty();
    } else {
        if state.write.is_some() {
            state.visible.0 |= u.stage;
            state.visible.1 |= u.access;
        }
        state.readers |= u.stage;
    }
    state.layout = u.layout;
}

/// The barrier that moves mip `level` of `image` (every layer) from `before`'s
/// access and layout to `after`'s.
fn mip_barrier(
    image: &Image,
    level: u32,
    before: (vk::AccessFlags, vk::ImageLayout),
    after: (vk::AccessFlags, vk::ImageLayout),
) -> vk::ImageMemoryBarrier<'static> {
    vk::ImageMemoryBarrier::default()
        .src_access_mask(before.0)
        .dst_access_mask(after.0)
        .old_layout(before.1)
        .new_layout(after.1)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image.raw)
        .subresource_range(
            subresource_range(image.desc.aspect())
                .base_mip_level(level)
                .layer_count(image.desc.layers),
        )
}

/// The blit of mip `level − 1` of `image` onto the whole of mip `level`.
fn mip_blit(image: &Image, level: u32) -> vk::ImageBlit {
    let size = |level: u32| vk::Offset3D {
        x: (image.desc.width >> level).max(1) as i32,
        y: (image.desc.height >> level).max(1) as i32,
        z: 1,
    };
    let layers = vk::ImageSubresourceLayers::default()
        .aspect_mask(image.desc.aspect())
        .layer_count(image.desc.layers);
    vk::ImageBlit::default()
        .src_subresource(layers.mip_level(level - 1))
        .src_offsets([vk::Offset3D::default(), size(level - 1)])
        .dst_subresource(layers.mip_level(level))
        .dst_offsets([vk::Offset3D::default(), size(level)])
}

#[cfg(test)]
mod tests {
    use super::*;

    impl Use {
        const COMPUTE_READ: Use = Use::new(
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_READ,
            vk::ImageLayout::GENERAL,
        );
        const COMPUTE_WRITE: Use = Use::new(
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_WRITE,
            vk::ImageLayout::GENERAL,
        );
    }

    fn fresh() -> State {
        State {
            layout: vk::ImageLayout::GENERAL,
            write: None,
            visible: (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty()),
            readers: vk::PipelineStageFlags::empty(),
        }
    }

    #[test]
    fn read_after_write_waits_for_the_write_once() {
        let mut s = fresh();
        update(&mut s, &Use::COMPUTE_WRITE);
        let (src, access) = dependency(&s, &Use::COMPUTE_READ, false);
        assert_eq!(src, vk::PipelineStageFlags::COMPUTE_SHADER);
        assert_eq!(access, vk::AccessFlags::SHADER_WRITE);
        update(&mut s, &Use::COMPUTE_READ);
        // A second read of the same kind needs nothing more.
        assert!(dependency(&s, &Use::COMPUTE_READ, false).0.is_empty());
        // A read by another stage does.
        assert_eq!(
            dependency(&s, &Use::TRANSFER_READ, false).0,
            vk::PipelineStageFlags::COMPUTE_SHADER
        );
    }

    #[test]
    fn writes_wait_for_reads_and_writes_before_them() {
        let mut s = fresh();
        update(&mut s, &Use::COMPUTE_READ);
        // Write after read: an execution dependency on the readers.
        let (src, access) = dependency(&s, &Use::TRANSFER_WRITE, false);
        assert_eq!(src, vk::PipelineStageFlags::COMPUTE_SHADER);
        assert!(access.is_empty());
        update(&mut s, &Use::TRANSFER_WRITE);
        // Write after write.
        let (src, access) = dependency(&s, &Use::COMPUTE_WRITE, false);
        assert_eq!(src, vk::PipelineStageFlags::TRANSFER);
        assert_eq!(access, vk::AccessFlags::TRANSFER_WRITE);
        // Read after read needs nothing; a layout change counts as a write.
        let mut r = fresh();
        update(&mut r, &Use::COMPUTE_READ);
        assert!(dependency(&r, &Use::COMPUTE_READ, false).0.is_empty());
        assert_eq!(
            dependency(&r, &Use::TRANSFER_READ, true).0,
            vk::PipelineStageFlags::COMPUTE_SHADER
        );
    }

    #[test]
    fn a_first_use_waits_for_everything_before_the_submission() {
        let s = State::unknown(vk::ImageLayout::GENERAL);
        let (src, access) = dependency(&s, &Use::COMPUTE_READ, false);
        assert_eq!(src, vk::PipelineStageFlags::ALL_COMMANDS);
        assert_eq!(access, vk::AccessFlags::MEMORY_WRITE);
    }
}
