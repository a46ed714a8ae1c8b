//! Shader modules, descriptor set layouts (from the shaders' reflected bindings),
//! pools and sets, and compute pipelines.

use super::bind::{Resource, Slot};
use super::shaders::Shader;
use super::Context;
use crate::error::{Error, Result, VkResultExt};
use ash::vk;

/// A pipeline layout with one descriptor set, its pool and the set itself: what every
/// pass of lightsum needs, since each pass binds one set.
pub struct PipelineLayout {
    /// The set layout.
    pub set_layout: vk::DescriptorSetLayout,
    /// The pipeline layout: that set plus one push-constant range.
    pub layout: vk::PipelineLayout,
    /// The pool the set comes from.
    pub pool: vk::DescriptorPool,
    /// The one descriptor set.
    pub set: vk::DescriptorSet,
}

impl Context {
    /// Creates a shader module from a compiled shader.
    pub fn create_shader_module(&self, shader: &Shader) -> Result<vk::ShaderModule> {
        self.create_module_from_words(shader.file, &spirv_words(shader)?)
    }

    /// A shader module of `shader` with its specialization constants set to
    /// `constants` in the SPIR-V itself ([`super::specialize`]), and whether they
    /// were: where they were not (the option is off, or the module uses what that
    /// pass leaves alone), the caller passes them to the driver.
    fn create_specialized_module(
        &self,
        shader: &Shader,
        constants: &[u32],
    ) -> Result<(vk::ShaderModule, bool)> {
        let words = spirv_words(shader)?;
        if self.specialize_spirv && !constants.is_empty() {
            if let Some((specialized, _)) = super::specialize::specialize(&words, constants) {
                let module = self.create_module_from_words(shader.file, &specialized)?;
                return Ok((module, true));
            }
        }
        Ok((self.create_module_from_words(shader.file, &words)?, false))
    }

    fn create_module_from_words(&self, name: &str, words: &[u32]) -> Result<vk::ShaderModule> {
        let info = vk::ShaderModuleCreateInfo::default().code(words);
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

    /// A set layout of `slots` (each binding where its shaders declare it), a pool
    /// holding exactly one such set, the set, and a pipeline layout with `push_size`
    /// bytes of push constants visible to `push_stages`.
    pub fn create_pipeline_layout(
        &self,
        slots: &[Slot],
        push_size: u32,
        push_stages: vk::ShaderStageFlags,
        name: &str,
    ) -> Result<PipelineLayout> {
        let d = &self.device;
        let vk_bindings: Vec<_> = slots
            .iter()
            .map(|s| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(s.binding.binding)
                    .descriptor_type(s.binding.kind.descriptor_type())
                    .descriptor_count(s.binding.count)
                    .stage_flags(s.stages)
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
        };
        self.set_name(set_layout, &format!("{name}.set_layout"));
        let made = self
            .create_layout_of(&mut out, push_size, push_stages, name)
            .and_then(|()| self.allocate_set(&mut out, slots, name));
        match made {
            Ok(()) => Ok(out),
            Err(e) => {
                self.destroy_pipeline_layout(out);
                Err(e)
            }
        }
    }

    fn create_layout_of(
        &self,
        out: &mut PipelineLayout,
        push_size: u32,
        push_stages: vk::ShaderStageFlags,
        name: &str,
    ) -> Result<()> {
        let ranges = [vk::PushConstantRange::default()
            .stage_flags(push_stages)
            .size(push_size)];
        let set_layouts = [out.set_layout];
        let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
        if push_size > 0 {
            info = info.push_constant_ranges(&ranges);
        }
        out.layout = unsafe { self.device.create_pipeline_layout(&info, None) }
            .vk("vkCreatePipelineLayout")?;
        self.set_name(out.layout, &format!("{name}.layout"));
        Ok(())
    }

    fn allocate_set(&self, out: &mut PipelineLayout, slots: &[Slot], name: &str) -> Result<()> {
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for s in slots {
            let ty = s.binding.kind.descriptor_type();
            match sizes.iter_mut().find(|p| p.ty == ty) {
                Some(p) => p.descriptor_count += s.binding.count,
                None => sizes.push(vk::DescriptorPoolSize {
                    ty,
                    descriptor_count: s.binding.count,
                }),
            }
        }
        let mut pool_info = vk::DescriptorPoolCreateInfo::default().max_sets(1);
        if !sizes.is_empty() {
            pool_info = pool_info.pool_sizes(&sizes);
        }
        out.pool = unsafe { self.device.create_descriptor_pool(&pool_info, None) }
            .vk("vkCreateDescriptorPool")?;
        self.set_name(out.pool, &format!("{name}.descriptor_pool"));
        let set_layouts = [out.set_layout];
        let alloc = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(out.pool)
            .set_layouts(&set_layouts);
        out.set = unsafe { self.device.allocate_descriptor_sets(&alloc) }
            .vk("vkAllocateDescriptorSets")?[0];
        self.set_name(out.set, &format!("{name}.set"));
        Ok(())
    }

    /// Points each slot's binding at its field's resource (`resources` in the order
    /// of the pass's fields).
    pub fn write_descriptors(
        &self,
        layout: &PipelineLayout,
        slots: &[Slot],
        resources: &[Resource<'_>],
    ) {
        let mut images = Vec::new();
        let mut buffers = Vec::new();
        let mut views = Vec::new();
        let mut arrays = Vec::new();
        for s in slots {
            match resources[s.field] {
                Resource::StorageImage(i) => images.push([vk::DescriptorImageInfo::default()
                    .image_view(i.view)
                    .image_layout(vk::ImageLayout::GENERAL)]),
                Resource::Texture(i) => images.push([vk::DescriptorImageInfo::default()
                    .image_view(i.view)
                    .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]),
                Resource::Sampled(t) => images.push([vk::DescriptorImageInfo::default()
                    .image_view(t.image.view)
                    .sampler(t.sampler)
                    .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)]),
                Resource::Texels(t) | Resource::StorageTexels(t) => views.push([t.view]),
                Resource::Buffer(b) => buffers.push([vk::DescriptorBufferInfo::default()
                    .buffer(b.raw)
                    .range(vk::WHOLE_SIZE)]),
                Resource::SampledArray(a) => arrays.push(
                    a.iter()
                        .map(|t| {
                            vk::DescriptorImageInfo::default()
                                .image_view(t.image.view)
                                .sampler(t.sampler)
                                .image_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
                        })
                        .collect::<Vec<_>>(),
                ),
            }
        }
        let (mut image, mut buffer, mut view, mut array) = (0, 0, 0, 0);
        let writes: Vec<_> = slots
            .iter()
            .map(|s| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(layout.set)
                    .dst_binding(s.binding.binding)
                    .descriptor_type(s.binding.kind.descriptor_type());
                match resources[s.field] {
                    Resource::StorageImage(_) | Resource::Texture(_) | Resource::Sampled(_) => {
                        image += 1;
                        w.image_info(&images[image - 1])
                    }
                    Resource::Texels(_) | Resource::StorageTexels(_) => {
                        view += 1;
                        w.texel_buffer_view(&views[view - 1])
                    }
                    Resource::Buffer(_) => {
                        buffer += 1;
                        w.buffer_info(&buffers[buffer - 1])
                    }
                    Resource::SampledArray(_) => {
                        array += 1;
                        w.image_info(&arrays[array - 1])
                    }
                }
            })
            .collect();
        unsafe { self.device.update_descriptor_sets(&writes, &[]) };
    }

    /// Destroys what [`Context::create_pipeline_layout`] made (any part may be null).
    pub fn destroy_pipeline_layout(&self, layout: PipelineLayout) {
        unsafe {
            self.device.destroy_descriptor_pool(layout.pool, None);
            self.device.destroy_pipeline_layout(layout.layout, None);
            self.device
                .destroy_descriptor_set_layout(layout.set_layout, None);
        }
    }

    /// A compute pipeline running `main` of `shader`, with specialization constant
    /// `i` (`constant_id = i`, a 32-bit value) set to `constants[i]`.
    pub fn create_compute_pipeline(
        &self,
        shader: &Shader,
        layout: vk::PipelineLayout,
        name: &str,
        constants: &[u32],
    ) -> Result<vk::Pipeline> {
        let (module, applied) = self.create_specialized_module(shader, constants)?;
        // Constants the SPIR-V did not take go to the driver.
        let constants = if applied { &[][..] } else { constants };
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

/// `shader`'s SPIR-V as words.
fn spirv_words(shader: &Shader) -> Result<Vec<u32>> {
    ash::util::read_spv(&mut std::io::Cursor::new(shader.spirv))
        .map_err(|e| Error::Unsupported(format!("shader {}: bad SPIR-V: {e}", shader.file)))
}

/// Workgroups of `local` invocations needed to cover `n` items.
pub fn group_count(n: u32, local: u32) -> u32 {
    n.div_ceil(local)
}
