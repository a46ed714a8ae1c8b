//! Buffers and their device memory.

use super::Context;
use crate::error::{Error, Result, VkResultExt};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

/// What a buffer is for and where its memory lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BufferDesc {
    /// Size in bytes (> 0).
    pub size: u64,
    /// Vulkan usage flags.
    pub usage: vk::BufferUsageFlags,
    /// Memory location.
    pub location: MemoryLocation,
}

impl BufferDesc {
    /// Device-local memory, written by uploads or the GPU.
    pub fn gpu_only(size: u64, usage: vk::BufferUsageFlags) -> Self {
        Self {
            size,
            usage,
            location: MemoryLocation::GpuOnly,
        }
    }

    /// Host-visible memory the GPU reads (staging, small per-frame data).
    pub fn upload(size: u64, usage: vk::BufferUsageFlags) -> Self {
        Self {
            size,
            usage,
            location: MemoryLocation::CpuToGpu,
        }
    }

    /// Host-visible, cached memory the GPU writes for the host to read.
    pub fn readback(size: u64) -> Self {
        Self {
            size,
            usage: vk::BufferUsageFlags::TRANSFER_DST,
            location: MemoryLocation::GpuToCpu,
        }
    }
}

/// A buffer with its allocation. Destroy with [`Context::destroy_buffer`].
pub struct Buffer {
    /// The Vulkan handle.
    pub raw: vk::Buffer,
    /// The description it was created from.
    pub desc: BufferDesc,
    allocation: Option<Allocation>,
}

impl Buffer {
    /// The mapped bytes, for host-visible buffers.
    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| &s[..self.desc.size as usize])
    }

    /// The mapped bytes, writable, for host-visible buffers.
    pub fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        let size = self.desc.size as usize;
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .map(|s| &mut s[..size])
    }
}

impl Context {
    /// Creates a buffer and binds fresh memory to it.
    pub fn create_buffer(&self, desc: BufferDesc, name: &str) -> Result<Buffer> {
        if desc.size == 0 {
            return Err(Error::invalid(name, "a buffer cannot be empty"));
        }
        let info = vk::BufferCreateInfo::default()
            .size(desc.size)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let raw = unsafe { self.device.create_buffer(&info, None) }.vk("vkCreateBuffer")?;
        let requirements = unsafe { self.device.get_buffer_memory_requirements(raw) };
        if self.faults.strikes(super::Fault::OutOfMemory) {
            unsafe { self.device.destroy_buffer(raw, None) };
            return Err(Error::OutOfMemory(format!(
                "no device memory left for {name} ({} bytes) (injected)",
                desc.size
            )));
        }
        let allocation = self.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: desc.location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(source) => {
                unsafe { self.device.destroy_buffer(raw, None) };
                return Err(Error::from_allocation(name, desc.size, source));
            }
        };
        let bound = unsafe {
            self.device
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        };
        let buffer = Buffer {
            raw,
            desc,
            allocation: Some(allocation),
        };
        if let Err(e) = bound.vk("vkBindBufferMemory") {
            self.destroy_buffer(buffer);
            return Err(e);
        }
        self.set_name(raw, name);
        Ok(buffer)
    }

    /// Creates a device-local buffer holding `data`, through a staging copy unless the
    /// memory is host-visible (lavapipe, integrated GPUs).
    pub fn create_buffer_with_data(
        &self,
        data: &[u8],
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<Buffer> {
        let size = data.len().max(4) as u64;
        let mut buffer = self.create_buffer(
            BufferDesc::gpu_only(size, usage | vk::BufferUsageFlags::TRANSFER_DST),
            name,
        )?;
        if let Some(dst) = buffer.mapped_mut() {
            dst[..data.len()].copy_from_slice(data);
            return Ok(buffer);
        }
        let staging = self.create_buffer(
            BufferDesc::upload(size, vk::BufferUsageFlags::TRANSFER_SRC),
            &format!("{name}.staging"),
        );
        let mut staging = match staging {
            Ok(s) => s,
            Err(e) => {
                self.destroy_buffer(buffer);
                return Err(e);
            }
        };
        staging.mapped_mut().expect("upload memory is mapped")[..data.len()].copy_from_slice(data);
        // Later submissions wait for the copy at their first use of the buffer.
        let copied = self.record_and_wait("upload", |rec| rec.copy_buffer(&staging, &buffer, size));
        self.destroy_buffer(staging);
        if let Err(e) = copied {
            self.destroy_buffer(buffer);
            return Err(e);
        }
        Ok(buffer)
    }

    /// Destroys a buffer and frees its memory.
    pub fn destroy_buffer(&self, mut buffer: Buffer) {
        unsafe { self.device.destroy_buffer(buffer.raw, None) };
        if let Some(a) = buffer.allocation.take() {
            // Freeing only fails for allocations of another allocator.
            let _ = self.allocator().free(a);
        }
    }
}

/// Makes one resource per item with `make`; if one fails, destroys those already made
/// with `destroy` and returns the error. All or nothing.
pub(crate) fn make_all<T, R, const N: usize>(
    items: [T; N],
    mut make: impl FnMut(T) -> Result<R>,
    mut destroy: impl FnMut(R),
) -> Result<[R; N]> {
    let mut made = Vec::with_capacity(N);
    for item in items {
        match make(item) {
            Ok(r) => made.push(r),
            Err(e) => {
                made.into_iter().for_each(&mut destroy);
                return Err(e);
            }
        }
    }
    Ok(made
        .try_into()
        .unwrap_or_else(|_| unreachable!("N resources were made")))
}

impl Context {
    /// Creates several buffers; on failure destroys the ones already made.
    pub fn create_buffers<const N: usize>(
        &self,
        descs: [(&str, BufferDesc); N],
    ) -> Result<[Buffer; N]> {
        make_all(
            descs,
            |(name, desc)| self.create_buffer(desc, name),
            |b| self.destroy_buffer(b),
        )
    }

    /// Creates several buffers holding data (see [`Context::create_buffer_with_data`]);
    /// on failure destroys the ones already made.
    pub fn create_buffers_with_data<const N: usize>(
        &self,
        uploads: [(&str, &[u8], vk::BufferUsageFlags); N],
    ) -> Result<[Buffer; N]> {
        make_all(
            uploads,
            |(name, data, usage)| self.create_buffer_with_data(data, usage, name),
            |b| self.destroy_buffer(b),
        )
    }
}

/// The format of a [`DynamicBuffer`]'s texel view: four 32-bit words, read as
/// `uvec4` and reinterpreted, so that every bit pattern survives (a float format may
/// flush denormals, which integer fields stored in float slots are).
pub const TEXEL_FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;
/// Bytes per texel of [`TEXEL_FORMAT`].
pub const TEXEL_BYTES: u64 = 16;

/// A device buffer rewritten between frames: its contents change in place and it
/// is reallocated only when the data outgrows its capacity (then to twice the
/// size). Where device memory is not host-visible, a staging buffer of the same
/// capacity lives beside it. With `UNIFORM_TEXEL_BUFFER` usage, a view of it as
/// [`TEXEL_FORMAT`] texels comes with it.
pub struct DynamicBuffer {
    /// The buffer the shaders read.
    pub buffer: Buffer,
    /// The texel buffer view, where the usage asks for one.
    pub view: Option<vk::BufferView>,
    staging: Option<Buffer>,
    usage: vk::BufferUsageFlags,
    name: String,
}

impl Context {
    /// A dynamic buffer holding `data`.
    pub fn create_dynamic_buffer(
        &self,
        data: &[u8],
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<DynamicBuffer> {
        let mut d = self.allocate_dynamic(data.len() as u64, usage, name)?;
        if let Err(e) = self.write_dynamic_buffer(&mut d, data) {
            self.destroy_dynamic_buffer(d);
            return Err(e);
        }
        Ok(d)
    }

    fn allocate_dynamic(
        &self,
        capacity: u64,
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<DynamicBuffer> {
        // Whole texels, so that a view covers all of it.
        let size = capacity.max(TEXEL_BYTES).next_multiple_of(TEXEL_BYTES);
        let buffer = self.create_buffer(
            BufferDesc::gpu_only(size, usage | vk::BufferUsageFlags::TRANSFER_DST),
            name,
        )?;
        let staging = if buffer.mapped().is_some() {
            None
        } else {
            match self.create_buffer(
                BufferDesc::upload(size, vk::BufferUsageFlags::TRANSFER_SRC),
                &format!("{name}.staging"),
            ) {
                Ok(s) => Some(s),
                Err(e) => {
                    self.destroy_buffer(buffer);
                    return Err(e);
                }
            }
        };
        let mut d = DynamicBuffer {
            buffer,
            view: None,
            staging,
            usage,
            name: name.to_string(),
        };
        if usage.contains(vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER) {
            match self.create_texel_view(&d.buffer, &format!("{name}.view")) {
                Ok(v) => d.view = Some(v),
                Err(e) => {
                    self.destroy_dynamic_buffer(d);
                    return Err(e);
                }
            }
        }
        Ok(d)
    }

    /// A [`TEXEL_FORMAT`] view of as much of `buffer` (made with `UNIFORM_TEXEL_BUFFER`
    /// usage) as whole texels and the device's texel-buffer limit allow. Destroy with
    /// `vkDestroyBufferView` before the buffer.
    pub fn create_texel_view(&self, buffer: &Buffer, name: &str) -> Result<vk::BufferView> {
        self.create_view(buffer, TEXEL_FORMAT, TEXEL_BYTES, name)
    }

    /// [`Context::create_texel_view`] with `R32_UINT` texels: a list of indices.
    pub fn create_index_view(&self, buffer: &Buffer, name: &str) -> Result<vk::BufferView> {
        self.create_view(buffer, vk::Format::R32_UINT, 4, name)
    }

    fn create_view(
        &self,
        buffer: &Buffer,
        format: vk::Format,
        texel_bytes: u64,
        name: &str,
    ) -> Result<vk::BufferView> {
        let texels = (buffer.desc.size / texel_bytes)
            .clamp(1, u64::from(self.info().max_texel_buffer_elements));
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw)
            .format(format)
            .offset(0)
            .range(texels * texel_bytes);
        let view =
            unsafe { self.device.create_buffer_view(&info, None) }.vk("vkCreateBufferView")?;
        self.set_name(view, name);
        Ok(view)
    }

    /// Replaces the contents with `data`, growing the buffer if it must. Returns
    /// whether the buffer was reallocated (its handle changed). The GPU must not be
    /// using the buffer (lightsum waits for every submission).
    pub fn write_dynamic_buffer(&self, d: &mut DynamicBuffer, data: &[u8]) -> Result<bool> {
        let len = data.len() as u64;
        let mut grown = false;
        if len > d.buffer.desc.size {
            let capacity = len.max(d.buffer.desc.size.saturating_mul(2));
            let fresh = self.allocate_dynamic(capacity, d.usage, &d.name)?;
            let old = std::mem::replace(d, fresh);
            self.destroy_dynamic_buffer(old);
            grown = true;
        }
        if data.is_empty() {
            return Ok(grown);
        }
        if let Some(dst) = d.buffer.mapped_mut() {
            dst[..data.len()].copy_from_slice(data);
            return Ok(grown);
        }
        let staging = d.staging.as_mut().expect("made when memory is not mapped");
        staging.mapped_mut().expect("upload memory is mapped")[..data.len()].copy_from_slice(data);
        let (src, dst) = (&*staging, &d.buffer);
        self.record_and_wait("upload", |rec| rec.copy_buffer(src, dst, len))?;
        Ok(grown)
    }

    /// Destroys a dynamic buffer, its view and its staging buffer.
    pub fn destroy_dynamic_buffer(&self, d: DynamicBuffer) {
        if let Some(v) = d.view {
            unsafe { self.device.destroy_buffer_view(v, None) };
        }
        self.destroy_buffer(d.buffer);
        if let Some(s) = d.staging {
            self.destroy_buffer(s);
        }
    }
}
