//! Reads a SPIR-V module's descriptor bindings and push-constant size, for `build.rs`,
//! and writes them as a `Shader` constant (the types are `src/gpu/shaders.rs`'s).

use rspirv_reflect::rspirv::dr::{Instruction, Module, Operand};
use rspirv_reflect::rspirv::spirv::{Decoration, Dim, Op, StorageClass};
use rspirv_reflect::Reflection;
use std::collections::HashMap;
use std::fmt::Write;

/// One descriptor binding as the shader declares it.
struct Binding {
    name: String,
    set: u32,
    binding: u32,
    kind: &'static str,
    access: &'static str,
    /// Descriptors in the binding (an array's length; 1 otherwise).
    count: u32,
}

/// The Rust source of the `Shader` constant for the SPIR-V of `file`.
pub fn shader_constant(file: &str, spirv: &[u8]) -> Result<String, String> {
    let reflection =
        Reflection::new_from_spirv(&without_source(spirv)?).map_err(|e| format!("{e:?}"))?;
    let push = reflection
        .get_push_constant_range()
        .map_err(|e| e.to_string())?
        .map_or(0, |p| p.offset + p.size);
    let mut bindings = bindings(&reflection.0)?;
    bindings.sort_by_key(|b| (b.set, b.binding));
    let constant = file.replace('.', "_").to_uppercase();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "/// `shaders/{file}`, as compiled and reflected by `build.rs`."
    );
    let _ = writeln!(out, "#[allow(dead_code)]");
    let _ = writeln!(out, "pub const {constant}: Shader = Shader {{");
    let _ = writeln!(out, "    file: {file:?},");
    let _ = writeln!(
        out,
        "    spirv: include_bytes!(concat!(env!(\"OUT_DIR\"), \"/{file}.spv\")),"
    );
    let _ = writeln!(out, "    push_constant_bytes: {push},");
    let _ = writeln!(out, "    bindings: &[");
    for b in &bindings {
        let _ = writeln!(
            out,
            "        ShaderBinding {{ name: {:?}, set: {}, binding: {}, kind: BindingKind::{}, access: ShaderAccess::{}, count: {} }},",
            b.name, b.set, b.binding, b.kind, b.access, b.count
        );
    }
    let _ = writeln!(out, "    ],\n}};\n");
    Ok(out)
}

/// `spirv` without its embedded GLSL source (OpSource, OpSourceContinued): glslang
/// splits long sources into strings at byte boundaries, which may cut a UTF-8
/// character that the SPIR-V parser then refuses.
fn without_source(spirv: &[u8]) -> Result<Vec<u8>, String> {
    const OP_SOURCE_CONTINUED: u32 = 2;
    const OP_SOURCE: u32 = 3;
    if spirv.len() % 4 != 0 || spirv.len() < 20 {
        return Err("not a SPIR-V module".into());
    }
    let words: Vec<u32> = spirv
        .chunks_exact(4)
        .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .collect();
    let mut out = words[..5].to_vec();
    let mut at = 5;
    while at < words.len() {
        let count = (words[at] >> 16) as usize;
        let opcode = words[at] & 0xffff;
        if count == 0 || at + count > words.len() {
            return Err("a truncated SPIR-V instruction".into());
        }
        if opcode != OP_SOURCE && opcode != OP_SOURCE_CONTINUED {
            out.extend_from_slice(&words[at..at + count]);
        }
        at += count;
    }
    Ok(out.iter().flat_map(|w| w.to_le_bytes()).collect())
}

/// An array of descriptors (`sampler2D textures[N]`): its element type and length;
/// any other type, itself and 1.
fn array_element<'m>(
    by_id: &HashMap<u32, &'m Instruction>,
    ty: &'m Instruction,
) -> Result<(&'m Instruction, u32), String> {
    if ty.class.opcode != Op::TypeArray {
        return Ok((ty, 1));
    }
    let (Some(Operand::IdRef(element)), Some(Operand::IdRef(length))) =
        (ty.operands.first(), ty.operands.get(1))
    else {
        return Err("an array type without element or length".into());
    };
    let count = match by_id
        .get(length)
        .map(|c| (c.class.opcode, c.operands.first()))
    {
        Some((Op::Constant, Some(Operand::LiteralBit32(n)))) => *n,
        _ => return Err("a descriptor array whose length is not a constant".into()),
    };
    let element = by_id.get(element).ok_or("an unknown array element type")?;
    Ok((element, count))
}

fn bindings(module: &Module) -> Result<Vec<Binding>, String> {
    let by_id: HashMap<u32, &Instruction> = module
        .types_global_values
        .iter()
        .filter_map(|i| i.result_id.map(|id| (id, i)))
        .collect();
    let name_of = |id: u32| {
        module
            .debug_names
            .iter()
            .find_map(|i| match (&i.operands[..], i.class.opcode) {
                ([Operand::IdRef(t), Operand::LiteralString(s)], Op::Name) if *t == id => {
                    Some(s.clone())
                }
                _ => None,
            })
    };
    let decorated = |id: u32, decoration: Decoration| {
        module
            .annotations
            .iter()
            .find_map(|a| match &a.operands[..] {
                [Operand::IdRef(t), Operand::Decoration(d), rest @ ..]
                    if a.class.opcode == Op::Decorate && *t == id && *d == decoration =>
                {
                    Some(match rest.first() {
                        Some(Operand::LiteralBit32(v)) => *v,
                        _ => 0,
                    })
                }
                _ => None,
            })
    };
    // Whether every member of struct `id` carries `decoration` (readonly/writeonly blocks).
    let all_members = |id: u32, members: usize, decoration: Decoration| {
        (0..members as u32).all(|m| {
            module.annotations.iter().any(|a| {
                a.class.opcode == Op::MemberDecorate
                    && matches!(&a.operands[..], [Operand::IdRef(t), Operand::LiteralBit32(i), Operand::Decoration(d), ..]
                        if *t == id && *i == m && *d == decoration)
            })
        })
    };
    let mut out = Vec::new();
    for var in &module.types_global_values {
        let Some(Operand::StorageClass(class)) = var.operands.first() else {
            continue;
        };
        if var.class.opcode != Op::Variable
            || !matches!(
                class,
                StorageClass::UniformConstant | StorageClass::Uniform | StorageClass::StorageBuffer
            )
        {
            continue;
        }
        let id = var.result_id.ok_or("a variable without an id")?;
        let (Some(set), Some(binding)) = (
            decorated(id, Decoration::DescriptorSet),
            decorated(id, Decoration::Binding),
        ) else {
            continue;
        };
        let pointer = by_id
            .get(&var.result_type.ok_or("a variable without a type")?)
            .ok_or("a variable of an unknown type")?;
        let pointee_id = match pointer.operands.get(1) {
            Some(Operand::IdRef(t)) => *t,
            _ => return Err("a variable whose type is not a pointer".into()),
        };
        let pointee = *by_id.get(&pointee_id).ok_or("an unknown pointee type")?;
        let (pointee, count) = array_element(&by_id, pointee)?;
        let var_name = name_of(id).unwrap_or_default();
        let read_only = decorated(id, Decoration::NonWritable).is_some();
        let write_only = decorated(id, Decoration::NonReadable).is_some();
        let (kind, name, read_only, write_only) = match pointee.class.opcode {
            Op::TypeImage => {
                let dim = pointee.operands.get(1);
                let sampled = pointee.operands.get(5);
                match (dim, sampled) {
                    (Some(Operand::Dim(Dim::DimBuffer)), Some(Operand::LiteralBit32(1))) => {
                        ("UniformTexelBuffer", var_name, true, false)
                    }
                    (Some(Operand::Dim(Dim::DimBuffer)), _) => {
                        ("StorageTexelBuffer", var_name, read_only, write_only)
                    }
                    (_, Some(Operand::LiteralBit32(2))) => {
                        ("StorageImage", var_name, read_only, write_only)
                    }
                    _ => ("SampledImage", var_name, true, false),
                }
            }
            Op::TypeSampledImage => ("CombinedImageSampler", var_name, true, false),
            Op::TypeSampler => ("Sampler", var_name, true, false),
            Op::TypeStruct => {
                let members = pointee.operands.len();
                let name = if var_name.is_empty() {
                    name_of(pointee_id).unwrap_or_default()
                } else {
                    var_name
                };
                let block = decorated(pointee_id, Decoration::BufferBlock).is_some();
                let kind = if *class == StorageClass::StorageBuffer || block {
                    "StorageBuffer"
                } else {
                    "UniformBuffer"
                };
                let ro = kind == "UniformBuffer"
                    || all_members(pointee_id, members, Decoration::NonWritable);
                let wo = all_members(pointee_id, members, Decoration::NonReadable);
                (kind, name, ro, wo)
            }
            other => {
                return Err(format!(
                    "{var_name}: descriptors of {other:?} are not supported"
                ))
            }
        };
        if name.is_empty() {
            return Err(format!("set {set} binding {binding} has no name"));
        }
        let access = match (read_only, write_only) {
            (true, _) => "Read",
            (false, true) => "Write",
            (false, false) => "ReadWrite",
        };
        out.push(Binding {
            name,
            set,
            binding,
            kind,
            access,
            count,
        });
    }
    Ok(out)
}
