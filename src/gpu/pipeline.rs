//! Shader modules, descriptor set layouts and pools, compute pipelines.

use super::Context;
use crate::error::{Error, Result, VkResultExt};
use ash::vk;

/// One descriptor binding of a set: its type, visible to the given stages.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    /// Descriptor type.
    pub ty: vk::DescriptorType,
    /// Shader stages.
    pub stages: vk::ShaderStageFlags,
}

impl Binding {
    /// A storage image read or written by compute.
    pub const COMPUTE_STORAGE_IMAGE: Binding = Binding {
        ty: vk::DescriptorType::STORAGE_IMAGE,
        stages: vk::ShaderStageFlags::COMPUTE,
    };
    /// A storage buffer read or written by compute.
    pub const COMPUTE_STORAGE_BUFFER: Binding = Binding {
        ty: vk::DescriptorType::STORAGE_BUFFER,
        stages: vk::ShaderStageFlags::COMPUTE,
    };
    /// A storage buffer read by the vertex stage.
    pub const VERTEX_STORAGE_BUFFER: Binding = Binding {
        ty: vk::DescriptorType::STORAGE_BUFFER,
        stages: vk::ShaderStageFlags::VERTEX,
    };
    /// A uniform texel buffer read by compute: a buffer read through a format, which
    /// llvmpipe loads for all lanes at once rather than lane by lane.
    pub const COMPUTE_TEXEL_BUFFER: Binding = Binding {
        ty: vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        stages: vk::ShaderStageFlags::COMPUTE,
    };
    /// A sampled image with its sampler, read by the fragment stage.
    pub const FRAGMENT_SAMPLER: Binding = Binding {
        ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        stages: vk::ShaderStageFlags::FRAGMENT,
    };
}

/// A pipeline layout with one descriptor set, its pool and the set itself: what every
/// pass of lightsum needs, since each pass binds one set.
pub struct PipelineLayout {
    /// The set layout (bindings 0..n in order).
    pub set_layout: vk::DescriptorSetLayout,
    /// The pipeline layout: that set plus one push-constant range.
    pub layout: vk::PipelineLayout,
    /// The pool the set comes from.
    pub pool: vk::DescriptorPool,
    /// The one descriptor set.
    pub set: vk::DescriptorSet,
    bindings: Vec<Binding>,
}

impl Context {
    /// Creates a shader module from SPIR-V bytes.
    pub fn create_shader_module(&self, spirv: &[u8], name: &str) -> Result<vk::ShaderModule> {
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv))
            .map_err(|e| Error::Unsupported(format!("shader {name}: bad SPIR-V: {e}")))?;
        let info = vk::ShaderModuleCreateInfo::default().code(&words);
        if self.faults.strikes(super::Fault::Pipeline) {
            return Err(Error::Vulkan {
                call: "vkCreateShaderModule (injected)",
                code: vk::Result::ERROR_INVALID_SHADER_NV.as_raw(),
            });
        }
        let module =
            unsafe { self.device.create_shader_module(&info, None) }.vk("vkCreateShaderModule")?;
        self.set_name(module, name);
        Ok(module)
    }

    /// A set layout of `bindings` (binding i = `bindings[i]`), a pool holding exactly one
    /// such set, the set, and a pipeline layout with `push_size` bytes of push
    /// constants visible to `push_stages`.
    pub fn create_pipeline_layout(
        &self,
        bindings: &[Binding],
        push_size: u32,
        push_stages: vk::ShaderStageFlags,
        name: &str,
    ) -> Result<PipelineLayout> {
        let d = &self.device;
        let vk_bindings: Vec<_> = bindings
            .iter()
            .enumerate()
            .map(|(i, b)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(b.ty)
                    .descriptor_count(1)
                    .stage_flags(b.stages)
            })
            .collect();
        let set_layout = unsafe {
            d.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&vk_bindings),
                None,
            )
        }
        .vk("vkCreateDescriptorSetLayout")?;
        let mut out = PipelineLayout {
            set_layout,
            layout: vk::PipelineLayout::null(),
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            bindings: bindings.to_vec(),
        };
        self.set_name(set_layout, &format!("{name}.set_layout"));

        let ranges = [vk::PushConstantRange::default()
            .stage_flags(push_stages)
            .size(push_size)];
        let set_layouts = [set_layout];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_size > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        match unsafe { d.create_pipeline_layout(&info, None) }.vk("vkCreatePipelineLayout") {
            Ok(l) => out.layout = l,
            Err(e) => {
                self.destroy_pipeline_layout(out);
                return Err(e);
            }
        }
        self.set_name(out.layout, &format!("{name}.layout"));

        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for b in bindings {
            match sizes.iter_mut().find(|s| s.ty == b.ty) {
                Some(s) => s.descriptor_count += 1,
                None => sizes.push(vk::DescriptorPoolSize {
                    ty: b.ty,
                    descriptor_count: 1,
                }),
            }
        }
        let pool_info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(1)
            .pool_sizes(&sizes);
        match unsafe { d.create_descriptor_pool(&pool_info, None) }.vk("vkCreateDescriptorPool") {
            Ok(p) => out.pool = p,
            Err(e) => {
                self.destroy_pipeline_layout(out);
                return Err(e);
            }
        }
        self.set_name(out.pool, &format!("{name}.descriptor_pool"));
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(out.pool)
            .set_layouts(&set_layouts);
        match unsafe { d.allocate_descriptor_sets(&alloc) }.vk("vkAllocateDescriptorSets") {
            Ok(s) => out.set = s[0],
            Err(e) => {
                self.destroy_pipeline_layout(out);
                return Err(e);
            }
        }
        self.set_name(out.set, &format!("{name}.set"));
        Ok(out)
    }

    /// Points the set's bindings at resources: each binding, in order, takes the next
    /// storage image from `images`, the next sampled image and sampler from
    /// `samplers`, or the next buffer from `buffers`, by its type.
    pub fn write_descriptors(
        &self,
        layout: &PipelineLayout,
        images: &[vk::ImageView],
        buffers: &[vk::Buffer],
        samplers: &[(vk::ImageView, vk::Sampler)],
        views: &[vk::BufferView],
    ) {
        let mut image_infos = Vec::new();
        let mut buffer_infos = Vec::new();
        let (mut next_image, mut next_buffer, mut next_sampler) = (0, 0, 0);
        let mut next_view = 0;
        let mut view_targets = Vec::new();
        let mut targets = Vec::new();
        for (i, b) in layout.bindings.iter().enumerate() {
            match b.ty {
                vk::DescriptorType::STORAGE_IMAGE => {
                    image_infos.push([vk::DescriptorImageInfo::default()
                        .image_view(images[next_image])
                        .image_layout(vk::ImageLayout::GENERAL)]);
                    targets.push((i, true, image_infos.len() - 1));
                    next_image += 1;
                }
                vk::DescriptorType::COMBINED_IMAGE_SAMPLER => {
                    let (view, sampler) = samplers[next_sampler];
                    image_infos.push([vk::DescriptorImageInfo::default()
                        .image_view(view)
                        .sampler(sampler)
                        .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]);
                    targets.push((i, true, image_infos.len() - 1));
                    next_sampler += 1;
                }
                vk::DescriptorType::UNIFORM_TEXEL_BUFFER => {
                    view_targets.push((i, next_view));
                    next_view += 1;
                }
                _ => {
                    buffer_infos.push([vk::DescriptorBufferInfo::default()
                        .buffer(buffers[next_buffer])
                        .range(vk::WHOLE_SIZE)]);
                    targets.push((i, false, buffer_infos.len() - 1));
                    next_buffer += 1;
                }
            }
        }
        let writes: Vec<_> = targets
            .iter()
            .map(|&(i, is_image, k)| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(layout.set)
                    .dst_binding(i as u32)
                    .descriptor_type(layout.bindings[i].ty);
                if is_image {
                    w.image_info(&image_infos[k])
                } else {
                    w.buffer_info(&buffer_infos[k])
                }
            })
            .chain(view_targets.iter().map(|&(i, k)| {
                vk::WriteDescriptorSet::default()
                    .dst_set(layout.set)
                    .dst_binding(i as u32)
                    .descriptor_type(vk::DescriptorType::UNIFORM_TEXEL_BUFFER)
                    .texel_buffer_view(std::slice::from_ref(&views[k]))
            }))
            .collect();
        unsafe { self.device.update_descriptor_sets(&writes, &[]) };
    }

    /// Destroys what [`Context::create_pipeline_layout`] made.
    pub fn destroy_pipeline_layout(&self, layout: PipelineLayout) {
        unsafe {
            self.device.destroy_descriptor_pool(layout.pool, None);
            self.device.destroy_pipeline_layout(layout.layout, None);
            self.device
                .destroy_descriptor_set_layout(layout.set_layout, None);
        }
    }

    /// A compute pipeline running `main` of the given SPIR-V.
    pub fn create_compute_pipeline(
        &self,
        spirv: &[u8],
        layout: vk::PipelineLayout,
        name: &str,
    ) -> Result<vk::Pipeline> {
        self.create_specialized_compute_pipeline(spirv, layout, name, &[])
    }

    /// A compute pipeline with specialization constant `i` (`constant_id = i`, a
    /// 32-bit value) set to `constants[i]`.
    pub fn create_specialized_compute_pipeline(
        &self,
        spirv: &[u8],
        layout: vk::PipelineLayout,
        name: &str,
        constants: &[u32],
    ) -> Result<vk::Pipeline> {
        let module = self.create_shader_module(spirv, name)?;
        let entries: Vec<vk::SpecializationMapEntry> = (0..constants.len() as u32)
            .map(|i| vk::SpecializationMapEntry {
                constant_id: i,
                offset: i * 4,
                size: 4,
            })
            .collect();
        let specialization = vk::SpecializationInfo::default()
            .map_entries(&entries)
            .data(bytemuck::cast_slice(constants));
        let mut stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main");
        if !constants.is_empty() {
            stage = stage.specialization_info(&specialization);
        }
        let info = [vk::ComputePipelineCreateInfo::default()
            .stage(stage)
            .layout(layout)];
        let result = unsafe {
            self.device
                .create_compute_pipelines(vk::PipelineCache::null(), &info, None)
        };
        unsafe { self.device.destroy_shader_module(module, None) };
        let pipeline = result.map_err(|(_, r)| r).vk("vkCreateComputePipelines")?[0];
        self.set_name(pipeline, name);
        Ok(pipeline)
    }

    /// Destroys a pipeline.
    pub fn destroy_pipeline(&self, pipeline: vk::Pipeline) {
        unsafe { self.device.destroy_pipeline(pipeline, None) };
    }
}

/// Workgroups of `local` invocations needed to cover `n` items.
pub fn group_count(n: u32, local: u32) -> u32 {
    n.div_ceil(local)
}
