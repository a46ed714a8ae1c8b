//! Resources bound to a shader's descriptors by the names the GLSL gives them.
//!
//! A pass declares its resources once, as a struct made by [`bindings!`] whose field
//! names are the GLSL names (in snake case: a field matches a binding whose name is
//! the same ignoring case and underscores, so `refined_counts` binds the block
//! `RefinedCounts`). When the pass's pipeline is made, [`check`] compares the fields
//! with the bindings `build.rs` read from the SPIR-V: a field without a binding, a
//! binding without a field, or a resource of the wrong kind is an [`Error::Binding`]
//! naming the pass, the binding and what it expected. Binding numbers and descriptor
//! types come from the shader alone, and what each binding is read or written for
//! (its `readonly`/`writeonly`) tells the [`super::recorder`] which barriers a
//! dispatch needs.

use super::pipeline::PipelineLayout;
use super::recorder::{Recorder, Use};
use super::shaders::{BindingKind, Shader, ShaderBinding};
use super::{Buffer, Context, Image};
use crate::error::{Error, Result};
use ash::vk;
use std::cell::RefCell;

/// A buffer read through a texel view.
#[derive(Clone, Copy)]
pub struct Texels<'a> {
    /// The buffer (what barriers are about).
    pub buffer: &'a Buffer,
    /// Its view.
    pub view: vk::BufferView,
}

/// An image read through a sampler.
#[derive(Clone, Copy)]
pub struct Sampled<'a> {
    /// The image, in `SHADER_READ_ONLY_OPTIMAL` layout.
    pub image: &'a Image,
    /// The sampler.
    pub sampler: vk::Sampler,
}

/// One resource as a descriptor takes it.
#[derive(Clone, Copy)]
pub enum Resource<'a> {
    /// A storage image (`GENERAL` layout).
    StorageImage(&'a Image),
    /// A sampled image without a sampler (`texture2D`, read with `texelFetch`;
    /// `SHADER_READ_ONLY_OPTIMAL` layout).
    Texture(&'a Image),
    /// A sampled image and its sampler.
    #[allow(dead_code)] // no pass binds a single sampled image today
    Sampled(Sampled<'a>),
    /// A uniform texel buffer.
    Texels(Texels<'a>),
    /// A storage texel buffer.
    StorageTexels(Texels<'a>),
    /// A storage buffer.
    Buffer(&'a Buffer),
    /// An array of sampled images with their samplers, as long as the binding.
    SampledArray(&'a [Sampled<'a>]),
}

impl Resource<'_> {
    /// The handles a descriptor write takes, to tell whether a set must be rewritten.
    pub fn key(&self) -> [u64; 2] {
        use vk::Handle;
        match self {
            Resource::StorageImage(i) => [i.view.as_raw(), 0],
            Resource::Texture(i) => [i.view.as_raw(), 1],
            Resource::Sampled(s) => [s.image.view.as_raw(), s.sampler.as_raw()],
            Resource::Texels(t) => [t.view.as_raw(), 0],
            Resource::StorageTexels(t) => [t.view.as_raw(), 1],
            Resource::Buffer(b) => [b.raw.as_raw(), 0],
            Resource::SampledArray(a) => hash_key(
                a.iter()
                    .map(|s| s.image.view.as_raw() ^ s.sampler.as_raw().rotate_left(32)),
            ),
        }
    }
}

/// FNV-1a over an array's handles, and its length: a different array is a
/// different key.
fn hash_key(handles: impl ExactSizeIterator<Item = u64>) -> [u64; 2] {
    let len = handles.len() as u64;
    let hash = handles.fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
        (h ^ x).wrapping_mul(0x100_0000_01b3)
    });
    [hash, len]
}

/// What a field of a [`bindings!`] struct holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// `&Image`, a storage image.
    Image,
    /// `&Image`, a sampled image without a sampler.
    Texture,
    /// [`Sampled`].
    #[allow(dead_code)] // no pass binds a single sampled image today
    Sampled,
    /// [`Texels`], read through a uniform texel view.
    Texels,
    /// [`Texels`], read or written through a storage texel view.
    StorageTexels,
    /// `&Buffer`, a storage buffer.
    Buffer,
    /// Another [`bindings!`] struct's fields, in its order: resources that several
    /// passes bind together (the G-buffer), declared once.
    Group(&'static [(&'static str, FieldKind)]),
    /// `&[Sampled]`, an array of sampled images with their samplers (one per
    /// descriptor of the binding).
    SampledArray,
}

impl FieldKind {
    /// The binding kind a field of this kind fills (a group fills none itself).
    fn expects(self) -> BindingKind {
        match self {
            FieldKind::Image => BindingKind::StorageImage,
            FieldKind::Texture => BindingKind::SampledImage,
            FieldKind::Sampled => BindingKind::CombinedImageSampler,
            FieldKind::Texels => BindingKind::UniformTexelBuffer,
            FieldKind::StorageTexels => BindingKind::StorageTexelBuffer,
            FieldKind::Buffer => BindingKind::StorageBuffer,
            FieldKind::Group(_) => unreachable!("groups are flattened before matching"),
            FieldKind::SampledArray => BindingKind::CombinedImageSampler,
        }
    }
}

/// `fields` with every group replaced by its fields: one entry per resource, in the
/// order of [`Bindings::resources`].
pub fn flatten(fields: &[(&'static str, FieldKind)]) -> Vec<(&'static str, FieldKind)> {
    let mut out = Vec::new();
    for &(name, kind) in fields {
        match kind {
            FieldKind::Group(inner) => out.extend(flatten(inner)),
            _ => out.push((name, kind)),
        }
    }
    out
}

/// A pass's resources, one field per binding of its shaders (or a group of them);
/// made by [`bindings!`].
pub trait Bindings<'a> {
    /// The fields, in declaration order, and what each holds.
    const FIELDS: &'static [(&'static str, FieldKind)];
    /// The resources, in the order of [`flatten`]ed [`Bindings::FIELDS`].
    fn resources(&self) -> Vec<Resource<'a>>;
}

/// Declares a pass's resources as a struct whose field names are the GLSL names:
///
/// ```ignore
/// bindings! {
///     /// What the tonemap pass reads and writes.
///     pub struct TonemapBindings {
///         hdr: image,
///         ldr: image,
///     }
/// }
/// ```
///
/// Kinds: `image` (`&Image`, storage), `texture` (`&Image`, sampled without a
/// sampler), `sampled` ([`Sampled`]), `texels` ([`Texels`], uniform), `storage_texels`
/// ([`Texels`], storage), `buffer` (`&Buffer`, storage), `group T` (a field of the
/// [`bindings!`] struct `T`, in scope, whose fields bind as if written out here:
/// `gbuffer: group GbufferReads`), and `sampled_array` (`&[Sampled]`, an array
/// binding, filled whole).
macro_rules! bindings {
    ($(#[$meta:meta])* $vis:vis struct $name:ident { $($(#[$fmeta:meta])* $field:ident : $kind:ident $($group:ident)?),* $(,)? }) => {
        $(#[$meta])*
        $vis struct $name<'a> {
            $($(#[$fmeta])* pub $field: $crate::gpu::bind::bindings!(@type $kind $($group)?),)*
        }
        impl<'a> $crate::gpu::bind::Bindings<'a> for $name<'a> {
            const FIELDS: &'static [(&'static str, $crate::gpu::bind::FieldKind)] =
                &[$((stringify!($field), $crate::gpu::bind::bindings!(@kind $kind $($group)?))),*];
            #[allow(clippy::vec_init_then_push)] // a group extends it
            fn resources(&self) -> Vec<$crate::gpu::bind::Resource<'a>> {
                let mut out = Vec::new();
                $($crate::gpu::bind::bindings!(@push out, $kind, self.$field);)*
                out
            }
        }
    };
    (@type image) => { &'a $crate::gpu::Image };
    (@type texture) => { &'a $crate::gpu::Image };
    (@type sampled) => { $crate::gpu::bind::Sampled<'a> };
    (@type texels) => { $crate::gpu::bind::Texels<'a> };
    (@type storage_texels) => { $crate::gpu::bind::Texels<'a> };
    (@type buffer) => { &'a $crate::gpu::Buffer };
    (@type group $g:ident) => { $g<'a> };
    (@type sampled_array) => { &'a [$crate::gpu::bind::Sampled<'a>] };
    (@kind image) => { $crate::gpu::bind::FieldKind::Image };
    (@kind texture) => { $crate::gpu::bind::FieldKind::Texture };
    (@kind sampled) => { $crate::gpu::bind::FieldKind::Sampled };
    (@kind texels) => { $crate::gpu::bind::FieldKind::Texels };
    (@kind storage_texels) => { $crate::gpu::bind::FieldKind::StorageTexels };
    (@kind buffer) => { $crate::gpu::bind::FieldKind::Buffer };
    (@kind sampled_array) => { $crate::gpu::bind::FieldKind::SampledArray };
    (@kind group $g:ident) => {
        $crate::gpu::bind::FieldKind::Group(<$g<'static> as $crate::gpu::bind::Bindings<'static>>::FIELDS)
    };
    (@push $out:ident, image, $e:expr) => { $out.push($crate::gpu::bind::Resource::StorageImage($e)) };
    (@push $out:ident, texture, $e:expr) => { $out.push($crate::gpu::bind::Resource::Texture($e)) };
    (@push $out:ident, sampled, $e:expr) => { $out.push($crate::gpu::bind::Resource::Sampled($e)) };
    (@push $out:ident, texels, $e:expr) => { $out.push($crate::gpu::bind::Resource::Texels($e)) };
    (@push $out:ident, storage_texels, $e:expr) => { $out.push($crate::gpu::bind::Resource::StorageTexels($e)) };
    (@push $out:ident, buffer, $e:expr) => { $out.push($crate::gpu::bind::Resource::Buffer($e)) };
    (@push $out:ident, group, $e:expr) => {
        $out.extend($crate::gpu::bind::Bindings::resources(&$e))
    };
    (@push $out:ident, sampled_array, $e:expr) => { $out.push($crate::gpu::bind::Resource::SampledArray($e)) };
}
pub(crate) use bindings;

/// A GLSL name and a field name match ignoring case and underscores.
fn same_name(glsl: &str, field: &str) -> bool {
    let normal = |s: &str| {
        s.chars()
            .filter(|&c| c != '_')
            .map(|c| c.to_ascii_lowercase())
            .collect::<String>()
    };
    normal(glsl) == normal(field)
}

/// One binding of a pass's pipeline layout, and the field that fills it.
#[derive(Clone, Copy, Debug)]
pub struct Slot {
    /// The binding as the shaders declare it (the stages' accesses merged).
    pub binding: ShaderBinding,
    /// The shader stages that use it.
    pub stages: vk::ShaderStageFlags,
    /// Its field's index in [`Bindings::FIELDS`].
    pub field: usize,
}

/// Matches `fields` (groups [`flatten`]ed) with the bindings of `shaders` (one set,
/// 0): every binding must have a field of its kind and every field a binding. The
/// slots are in binding order; a slot's field indexes the flattened fields.
pub fn check(
    pass: &str,
    shaders: &[&Shader],
    fields: &[(&'static str, FieldKind)],
) -> Result<Vec<Slot>> {
    let fail = |binding: &str, reason: String| Error::Binding {
        pass: pass.to_string(),
        binding: binding.to_string(),
        reason,
    };
    let fields = &flatten(fields)[..];
    let mut slots: Vec<Slot> = Vec::new();
    for shader in shaders {
        for b in shader.bindings {
            if b.set != 0 {
                return Err(fail(
                    b.name,
                    format!("is in set {}; passes bind set 0 only", b.set),
                ));
            }
            let field = fields
                .iter()
                .position(|(f, _)| same_name(b.name, f))
                .ok_or_else(|| {
                    fail(
                        b.name,
                        format!(
                            "{} binding {} of {} has no field (the pass declares {})",
                            kind_name(b.kind),
                            b.binding,
                            shader.file,
                            fields.iter().map(|f| f.0).collect::<Vec<_>>().join(", ")
                        ),
                    )
                })?;
            check_kind(shader, b, fields[field]).map_err(|reason| fail(b.name, reason))?;
            match slots.iter_mut().find(|s| s.binding.binding == b.binding) {
                Some(s) if s.field != field => {
                    return Err(fail(
                        b.name,
                        format!(
                            "binding {} is {} in another stage",
                            b.binding, s.binding.name
                        ),
                    ))
                }
                Some(s) => {
                    s.stages |= shader.stage();
                    s.binding.access = merge(s.binding.access, b.access);
                }
                None => slots.push(Slot {
                    binding: *b,
                    stages: shader.stage(),
                    field,
                }),
            }
        }
    }
    if let Some((name, kind)) = fields
        .iter()
        .enumerate()
        .find(|(i, _)| !slots.iter().any(|s| s.field == *i))
        .map(|(_, f)| *f)
    {
        let files: Vec<_> = shaders.iter().map(|s| s.file).collect();
        return Err(fail(
            name,
            format!(
                "the pass binds a {} here, but {} declares no such binding",
                kind_name(kind.expects()),
                files.join(" and ")
            ),
        ));
    }
    slots.sort_by_key(|s| s.binding.binding);
    Ok(slots)
}

/// Whether `field` (name, kind) fills binding `b` of `shader`: the same kind, and
/// an array field exactly for an array binding.
fn check_kind(
    shader: &Shader,
    b: &ShaderBinding,
    (fname, fkind): (&str, FieldKind),
) -> std::result::Result<(), String> {
    let array = fkind == FieldKind::SampledArray;
    if array != (b.count != 1) {
        return Err(format!(
            "{} declares {} descriptor(s) but field {fname} is {}an array",
            shader.file,
            b.count,
            if array { "" } else { "not " }
        ));
    }
    if fkind.expects() != b.kind {
        return Err(format!(
            "{} expects {} but field {fname} holds {}",
            shader.file,
            kind_name(b.kind),
            kind_name(fkind.expects())
        ));
    }
    Ok(())
}

fn merge(
    a: super::shaders::ShaderAccess,
    b: super::shaders::ShaderAccess,
) -> super::shaders::ShaderAccess {
    use super::shaders::ShaderAccess::*;
    match (a.reads() || b.reads(), a.writes() || b.writes()) {
        (true, true) => ReadWrite,
        (false, _) => Write,
        (true, false) => Read,
    }
}

fn kind_name(kind: BindingKind) -> &'static str {
    match kind {
        BindingKind::StorageImage => "storage image",
        BindingKind::SampledImage => "sampled image",
        BindingKind::CombinedImageSampler => "sampled image with its sampler",
        BindingKind::Sampler => "sampler",
        BindingKind::UniformTexelBuffer => "texel buffer",
        BindingKind::StorageTexelBuffer => "storage texel buffer",
        BindingKind::StorageBuffer => "storage buffer",
        BindingKind::UniformBuffer => "uniform buffer",
    }
}

/// A pass's descriptor set: its layout (from the shaders' bindings), the fields that
/// fill it, and what it was last pointed at.
pub struct BoundSet {
    /// The pipeline layout and the set.
    pub layout: PipelineLayout,
    slots: Vec<Slot>,
    fields: &'static [(&'static str, FieldKind)],
    name: String,
    /// The recording that last wrote the set, and the resources it points at.
    written: RefCell<(u64, Vec<[u64; 2]>)>,
}

impl BoundSet {
    /// The set of `shaders` (the stages of one pipeline, or of several pipelines
    /// sharing a layout), filled by `B`'s fields; checked as [`check`] does.
    pub fn new<'a, B: Bindings<'a>>(
        ctx: &Context,
        name: &str,
        shaders: &[&Shader],
        push_stages: vk::ShaderStageFlags,
    ) -> Result<Self> {
        let slots = check(name, shaders, B::FIELDS)?;
        let push = shaders
            .iter()
            .map(|s| s.push_constant_bytes)
            .max()
            .unwrap_or(0);
        let layout = ctx.create_pipeline_layout(&slots, push, push_stages, name)?;
        Ok(Self {
            layout,
            slots,
            fields: B::FIELDS,
            name: name.to_string(),
            written: RefCell::new((0, Vec::new())),
        })
    }

    /// Points the set at `bindings` (once per recording: lightsum waits for each
    /// submission, so no earlier one still reads it; a set bound in a recording
    /// cannot change in it) and declares to `rec` how the shaders use each of them.
    pub fn bind<'a, B: Bindings<'a>>(&self, rec: &mut Recorder<'a>, bindings: &B) -> Result<()> {
        let fail = |reason: &str| Error::Binding {
            pass: self.name.clone(),
            binding: String::new(),
            reason: reason.into(),
        };
        if B::FIELDS != self.fields {
            return Err(fail("bound to the resources of another pass"));
        }
        let resources = bindings.resources();
        let keys: Vec<[u64; 2]> = resources.iter().map(Resource::key).collect();
        {
            let mut written = self.written.borrow_mut();
            if written.0 != rec.id() {
                rec.ctx()
                    .write_descriptors(&self.layout, &self.slots, &resources);
                *written = (rec.id(), keys);
            } else if written.1 != keys {
                return Err(fail("bound to other resources twice in one submission"));
            }
        }
        for slot in &self.slots {
            let u = slot_use(slot);
            match resources[slot.field] {
                Resource::StorageImage(i) | Resource::Texture(i) => rec.use_image(i, u),
                Resource::Sampled(s) => rec.use_image(s.image, u),
                Resource::Texels(t) | Resource::StorageTexels(t) => rec.use_buffer(t.buffer, u),
                Resource::Buffer(b) => rec.use_buffer(b, u),
                Resource::SampledArray(a) => {
                    if a.len() != slot.binding.count as usize {
                        return Err(fail("an array of the wrong length"));
                    }
                    for s in a {
                        rec.use_image(s.image, u);
                    }
                }
            }
        }
        Ok(())
    }

    /// Destroys the layout, pool and set.
    pub fn destroy(self, ctx: &Context) {
        ctx.destroy_pipeline_layout(self.layout);
    }
}

/// How the shaders use a slot's resource: their stages, reads and writes, layout.
fn slot_use(slot: &Slot) -> Use {
    let mut stage = vk::PipelineStageFlags::empty();
    for (shader, pipeline) in [
        (
            vk::ShaderStageFlags::VERTEX,
            vk::PipelineStageFlags::VERTEX_SHADER,
        ),
        (
            vk::ShaderStageFlags::FRAGMENT,
            vk::PipelineStageFlags::FRAGMENT_SHADER,
        ),
        (
            vk::ShaderStageFlags::COMPUTE,
            vk::PipelineStageFlags::COMPUTE_SHADER,
        ),
    ] {
        if slot.stages.contains(shader) {
            stage |= pipeline;
        }
    }
    let mut access = vk::AccessFlags::empty();
    if slot.binding.access.reads() {
        access |= vk::AccessFlags::SHADER_READ;
    }
    if slot.binding.access.writes() {
        access |= vk::AccessFlags::SHADER_WRITE;
    }
    let layout = match slot.binding.kind {
        BindingKind::CombinedImageSampler | BindingKind::SampledImage => {
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL
        }
        _ => vk::ImageLayout::GENERAL,
    };
    Use::new(stage, access, layout)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders;

    bindings! {
        /// The tonemap pass's resources, as its module declares them.
        struct Tonemap {
            hdr: buffer,
            ldr: buffer,
            material_texels: texels,
        }
    }

    bindings! {
        /// A misspelt field.
        struct Misspelt {
            hdr: buffer,
            ldrr: buffer,
            material_texels: texels,
        }
    }

    bindings! {
        /// The wrong kind.
        struct WrongKind {
            hdr: image,
            ldr: buffer,
            material_texels: texels,
        }
    }

    #[test]
    fn fields_match_the_reflected_bindings_by_name() {
        let slots = check("tonemap", &[&shaders::TONEMAP_COMP], Tonemap::FIELDS).unwrap();
        assert_eq!(slots.len(), 3);
        // The blocks' names (the instances are unnamed).
        assert_eq!((slots[0].binding.name, slots[0].field), ("Hdr", 0));
        assert_eq!((slots[1].binding.name, slots[1].field), ("Ldr", 1));
        assert_eq!(
            (slots[2].binding.name, slots[2].field),
            ("material_texels", 2)
        );
        assert!(!slots[0].binding.access.writes());
        assert!(!slots[1].binding.access.reads());
        // Block names match snake-case fields.
        assert!(same_name("RefinedCounts", "refined_counts"));
        assert!(!same_name("RefinedCounts", "refined"));
    }

    #[test]
    fn a_wrong_or_missing_name_or_kind_is_an_error_naming_pass_and_binding() {
        let e = check("tonemap", &[&shaders::TONEMAP_COMP], Misspelt::FIELDS).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("tonemap") && text.contains("ldr") && text.contains("no field"),
            "{text}"
        );
        let e = check("tonemap", &[&shaders::TONEMAP_COMP], WrongKind::FIELDS).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("hdr")
                && text.contains("storage buffer")
                && text.contains("storage image"),
            "{text}"
        );
        // A field the shader lacks.
        let fields = [
            ("hdr", FieldKind::Buffer),
            ("ldr", FieldKind::Buffer),
            ("material_texels", FieldKind::Texels),
            ("extra", FieldKind::Image),
        ];
        let text = check("tonemap", &[&shaders::TONEMAP_COMP], &fields)
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("extra") && text.contains("declares no such binding"),
            "{text}"
        );
    }
}
