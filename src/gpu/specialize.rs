//! Specialization constants applied to SPIR-V before the driver sees it.
//!
//! lightsum's big compute shaders (`shade.comp`, `farfield.comp`) hold every
//! reflection model, light kind and culling mode, and a frame's pipeline picks its
//! share with specialization constants. A driver handed the whole module with a
//! `VkSpecializationInfo` still translates and lowers all of it before it folds the
//! branches the constants decide: on lavapipe 22.3 that is most of a pipeline's
//! creation, and the validation layer specializes and validates the whole module a
//! second time. Measured on the default scene's tiled frame under synchronization
//! validation, the shade pipeline took 0.91–1.00 s and the far-field one 1.55–1.64 s
//! from the whole module, and 0.13 s and 0.19 s from a specialized one.
//!
//! [`specialize`] does the part of that work that needs no compiler: the spec
//! constants become plain constants, the integer and boolean operations over them
//! are evaluated, and a selection (`OpSelectionMerge` + `OpBranchConditional`)
//! whose condition is now known loses its dead side. It never changes an
//! instruction that stays reachable except to retarget the dead edge of a folded
//! selection to its merge block (and give that block's `OpPhi`s an `OpUndef` for the
//! new edge). A selection is folded only where doing so keeps the SSA form valid:
//! both of its sides reach the merge block, or the live side is the merge block.
//! Anything else it does not understand (a spec-constant composite, an operation it
//! cannot evaluate) and it returns `None`: the caller then passes the constants to
//! the driver as before.

use std::collections::{HashMap, HashSet};

/// SPIR-V opcodes and operands this pass reads or writes.
mod op {
    pub const UNDEF: u32 = 1;
    pub const TYPE_BOOL: u32 = 20;
    pub const TYPE_INT: u32 = 21;
    pub const CONSTANT_TRUE: u32 = 41;
    pub const CONSTANT_FALSE: u32 = 42;
    pub const CONSTANT: u32 = 43;
    pub const CONSTANT_COMPOSITE: u32 = 44;
    pub const SPEC_CONSTANT_TRUE: u32 = 48;
    pub const SPEC_CONSTANT_FALSE: u32 = 49;
    pub const SPEC_CONSTANT: u32 = 50;
    pub const SPEC_CONSTANT_COMPOSITE: u32 = 51;
    pub const SPEC_CONSTANT_OP: u32 = 52;
    pub const FUNCTION: u32 = 54;
    pub const FUNCTION_END: u32 = 56;
    pub const DECORATE: u32 = 71;
    pub const DECORATION_SPEC_ID: u32 = 1;
    pub const PHI: u32 = 245;
    pub const LOOP_MERGE: u32 = 246;
    pub const SELECTION_MERGE: u32 = 247;
    pub const LABEL: u32 = 248;
    pub const BRANCH: u32 = 249;
    pub const BRANCH_CONDITIONAL: u32 = 250;
    pub const SWITCH: u32 = 251;
    pub const GROUP_DECORATE: u32 = 74;
    /// Annotations naming their target in their first operand.
    pub const ANNOTATIONS: [u32; 7] = [5, 6, 71, 72, 332, 5632, 5633];
    /// Instructions of a function body without a result id; every other one has a
    /// result type and id first (`OpLabel`, the one exception, is handled apart).
    pub const NO_RESULT: [u32; 40] = [
        0, 8, 317, 62, 63, 64, 99, 218, 219, 220, 221, 224, 225, 228, 246, 247, 249, 250, 251, 252,
        253, 254, 255, 256, 257, 318, 4416, 5380, 5364, 5365, 5294, 5295, 4445, 4446, 4473, 4474,
        4475, 4476, 4448, 4449,
    ];
}

/// One instruction's words, the first being `word count << 16 | opcode`.
type Inst = Vec<u32>;

fn opcode(inst: &[u32]) -> u32 {
    inst[0] & 0xffff
}

fn instruction(opcode: u32, operands: &[u32]) -> Inst {
    let mut inst = Vec::with_capacity(operands.len() + 1);
    inst.push(((operands.len() as u32 + 1) << 16) | opcode);
    inst.extend_from_slice(operands);
    inst
}

/// What [`specialize`] did to a module.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Specialized {
    /// Spec constants given a value.
    pub constants: usize,
    /// Selections folded.
    pub folded: usize,
    /// Blocks removed.
    pub removed_blocks: usize,
}

/// `words` with spec constant `i` (`constant_id = i`) set to `values[i]` (bools: 0 is
/// false) and the selections they decide folded, or `None` where the module uses
/// something this pass does not handle. Spec constants without a value keep their
/// defaults, as they would in the driver.
pub fn specialize(words: &[u32], values: &[u32]) -> Option<(Vec<u32>, Specialized)> {
    if words.len() < 5 || words[0] != 0x0723_0203 {
        return None;
    }
    let mut insts = Vec::new();
    let mut at = 5;
    while at < words.len() {
        let count = (words[at] >> 16) as usize;
        if count == 0 || at + count > words.len() {
            return None;
        }
        insts.push(words[at..at + count].to_vec());
        at += count;
    }
    let mut bound = words[3];
    let first_function = insts
        .iter()
        .position(|i| opcode(i) == op::FUNCTION)
        .unwrap_or(insts.len());
    let (globals, body) = insts.split_at(first_function);

    // Types, spec ids and the known values of scalar constants.
    let mut bools = HashSet::new();
    let mut ints = HashSet::new();
    let mut spec_ids = HashMap::new();
    for i in globals {
        match opcode(i) {
            op::TYPE_BOOL => {
                bools.insert(i[1]);
            }
            // 64-bit switch literals and constants are not parsed here.
            op::TYPE_INT if i[2] != 32 => return None,
            op::TYPE_INT => {
                ints.insert(i[1]);
            }
            op::DECORATE if i.len() >= 4 && i[2] == op::DECORATION_SPEC_ID => {
                spec_ids.insert(i[1], i[3]);
            }
            _ => {}
        }
    }
    let mut stats = Specialized::default();
    let mut known: HashMap<u32, u32> = HashMap::new();
    // Every constant's result (a composite of them can be frozen too).
    let mut constants: HashSet<u32> = HashSet::new();
    let mut new_globals: Vec<Inst> = Vec::with_capacity(globals.len());
    for i in globals {
        let code = opcode(i);
        if (op::CONSTANT_TRUE..=op::SPEC_CONSTANT_OP).contains(&code) && i.len() >= 3 {
            constants.insert(i[2]);
        }
        match code {
            op::DECORATE if i.len() >= 4 && i[2] == op::DECORATION_SPEC_ID => continue,
            op::CONSTANT_TRUE | op::CONSTANT_FALSE if bools.contains(&i[1]) => {
                known.insert(i[2], (code == op::CONSTANT_TRUE) as u32);
            }
            op::CONSTANT if ints.contains(&i[1]) && i.len() == 4 => {
                known.insert(i[2], i[3]);
            }
            op::SPEC_CONSTANT_TRUE | op::SPEC_CONSTANT_FALSE => {
                let default = (code == op::SPEC_CONSTANT_TRUE) as u32;
                let value = given(&spec_ids, values, i[2]).map_or(default, |v| (v != 0) as u32);
                stats.constants += 1;
                known.insert(i[2], value);
                new_globals.push(bool_constant(i[1], i[2], value));
                continue;
            }
            op::SPEC_CONSTANT => {
                if !ints.contains(&i[1]) || i.len() != 4 {
                    return None;
                }
                let value = given(&spec_ids, values, i[2]).unwrap_or(i[3]);
                stats.constants += 1;
                known.insert(i[2], value);
                new_globals.push(instruction(op::CONSTANT, &[i[1], i[2], value]));
                continue;
            }
            op::SPEC_CONSTANT_OP => {
                let operands: Option<Vec<u32>> =
                    i[4..].iter().map(|id| known.get(id).copied()).collect();
                let value = evaluate(i[3], &operands?)?;
                known.insert(i[2], value);
                new_globals.push(if bools.contains(&i[1]) {
                    bool_constant(i[1], i[2], value)
                } else if ints.contains(&i[1]) {
                    instruction(op::CONSTANT, &[i[1], i[2], value])
                } else {
                    return None;
                });
                continue;
            }
            // A composite of constants (the workgroup size with a spec constant in it):
            // a constant composite once they are frozen.
            op::SPEC_CONSTANT_COMPOSITE => {
                if i.len() < 4 || !i[3..].iter().all(|c| constants.contains(c)) {
                    return None;
                }
                new_globals.push(instruction(op::CONSTANT_COMPOSITE, &i[1..]));
                continue;
            }
            op::GROUP_DECORATE => return None,
            _ => {}
        }
        new_globals.push(i.clone());
    }

    // Functions, folded one by one; OpUndefs for the phis of new edges, by type.
    let mut undefs: Vec<(u32, u32)> = Vec::new();
    let mut removed: HashSet<u32> = HashSet::new();
    let mut new_body: Vec<Inst> = Vec::with_capacity(body.len());
    let mut at = 0;
    while at < body.len() {
        let end = at
            + body[at..]
                .iter()
                .position(|i| opcode(i) == op::FUNCTION_END)?;
        let function = &body[at..=end];
        let folded = fold_function(
            function,
            known.clone(),
            &mut undefs,
            &mut bound,
            &mut stats,
            &mut removed,
        )?;
        new_body.extend(folded);
        at = end + 1;
    }

    // Names and decorations of results that went with their blocks go too (a
    // result defined again elsewhere keeps its annotations).
    if !removed.is_empty() {
        for i in new_globals.iter().chain(&new_body) {
            if !op::ANNOTATIONS.contains(&opcode(i)) {
                for w in i.iter().skip(1).take(2) {
                    removed.remove(w);
                }
            }
        }
        new_globals.retain(|i| !(op::ANNOTATIONS.contains(&opcode(i)) && removed.contains(&i[1])));
    }

    let mut out = Vec::with_capacity(words.len());
    out.extend_from_slice(&words[..5]);
    for i in &new_globals {
        out.extend_from_slice(i);
    }
    for &(ty, id) in &undefs {
        out.extend(instruction(op::UNDEF, &[ty, id]));
    }
    for i in &new_body {
        out.extend_from_slice(i);
    }
    out[3] = bound;
    Some((out, stats))
}

fn given(spec_ids: &HashMap<u32, u32>, values: &[u32], id: u32) -> Option<u32> {
    spec_ids
        .get(&id)
        .and_then(|&s| values.get(s as usize).copied())
}

fn bool_constant(ty: u32, id: u32, value: u32) -> Inst {
    let code = if value != 0 {
        op::CONSTANT_TRUE
    } else {
        op::CONSTANT_FALSE
    };
    instruction(code, &[ty, id])
}

/// The value of integer or boolean operation `code` over known 32-bit `args`, or
/// `None` where it is not one of these or its result is undefined.
fn evaluate(code: u32, args: &[u32]) -> Option<u32> {
    let b = |v: bool| v as u32;
    let (x, y) = (args.first().copied()?, args.get(1).copied());
    let shift = |s: u32| (s < 32).then_some(s);
    Some(match (code, y) {
        (126, None) => (x as i32).wrapping_neg() as u32, // OpSNegate
        (128, Some(y)) => x.wrapping_add(y),             // OpIAdd
        (130, Some(y)) => x.wrapping_sub(y),             // OpISub
        (132, Some(y)) => x.wrapping_mul(y),             // OpIMul
        (164, Some(y)) => b((x != 0) == (y != 0)),       // OpLogicalEqual
        (165, Some(y)) => b((x != 0) != (y != 0)),       // OpLogicalNotEqual
        (166, Some(y)) => b(x != 0 || y != 0),           // OpLogicalOr
        (167, Some(y)) => b(x != 0 && y != 0),           // OpLogicalAnd
        (168, None) => b(x == 0),                        // OpLogicalNot
        (169, Some(y)) => {
            // OpSelect
            let z = *args.get(2)?;
            if x != 0 {
                y
            } else {
                z
            }
        }
        (170, Some(y)) => b(x == y),                        // OpIEqual
        (171, Some(y)) => b(x != y),                        // OpINotEqual
        (172, Some(y)) => b(x > y),                         // OpUGreaterThan
        (173, Some(y)) => b((x as i32) > (y as i32)),       // OpSGreaterThan
        (174, Some(y)) => b(x >= y),                        // OpUGreaterThanEqual
        (175, Some(y)) => b((x as i32) >= (y as i32)),      // OpSGreaterThanEqual
        (176, Some(y)) => b(x < y),                         // OpULessThan
        (177, Some(y)) => b((x as i32) < (y as i32)),       // OpSLessThan
        (178, Some(y)) => b(x <= y),                        // OpULessThanEqual
        (179, Some(y)) => b((x as i32) <= (y as i32)),      // OpSLessThanEqual
        (194, Some(y)) => x >> shift(y)?,                   // OpShiftRightLogical
        (195, Some(y)) => ((x as i32) >> shift(y)?) as u32, // OpShiftRightArithmetic
        (196, Some(y)) => x << shift(y)?,                   // OpShiftLeftLogical
        (197, Some(y)) => x | y,                            // OpBitwiseOr
        (198, Some(y)) => x ^ y,                            // OpBitwiseXor
        (199, Some(y)) => x & y,                            // OpBitwiseAnd
        (200, None) => !x,                                  // OpNot
        _ => return None,
    })
}

/// A block: its label and its instructions after the label.
struct Block {
    label: u32,
    insts: Vec<Inst>,
}

impl Block {
    fn terminator(&self) -> &Inst {
        self.insts.last().expect("a block ends in a terminator")
    }

    fn successors(&self) -> Vec<u32> {
        let t = self.terminator();
        match opcode(t) {
            op::BRANCH => vec![t[1]],
            op::BRANCH_CONDITIONAL => vec![t[2], t[3]],
            // OpSwitch selector default (literal label)*; 32-bit selectors only.
            op::SWITCH => std::iter::once(t[2])
                .chain(t[3..].chunks(2).filter_map(|c| c.get(1).copied()))
                .collect(),
            _ => Vec::new(),
        }
    }

    /// Merge and continue targets this block declares.
    fn structural(&self) -> Vec<u32> {
        let n = self.insts.len();
        if n < 2 {
            return Vec::new();
        }
        let m = &self.insts[n - 2];
        match opcode(m) {
            op::SELECTION_MERGE => vec![m[1]],
            op::LOOP_MERGE => vec![m[1], m[2]],
            _ => Vec::new(),
        }
    }
}

/// Labels reachable from `from` along branches, never entering `avoid`.
fn reaches(blocks: &HashMap<u32, &Block>, from: u32, to: u32, avoid: u32) -> bool {
    let mut seen = HashSet::new();
    let mut stack = vec![from];
    while let Some(b) = stack.pop() {
        if b == to {
            return true;
        }
        if b == avoid || !seen.insert(b) {
            continue;
        }
        if let Some(block) = blocks.get(&b) {
            stack.extend(block.successors());
        }
    }
    false
}

fn reachable(blocks: &[Block], with_structural: bool) -> HashSet<u32> {
    let by_label: HashMap<u32, &Block> = blocks.iter().map(|b| (b.label, b)).collect();
    let mut seen = HashSet::new();
    let mut stack = vec![blocks[0].label];
    while let Some(b) = stack.pop() {
        if !seen.insert(b) {
            continue;
        }
        if let Some(block) = by_label.get(&b) {
            stack.extend(block.successors());
            if with_structural {
                stack.extend(block.structural());
            }
        }
    }
    seen
}

fn fold_function(
    function: &[Inst],
    mut known: HashMap<u32, u32>,
    undefs: &mut Vec<(u32, u32)>,
    bound: &mut u32,
    stats: &mut Specialized,
    removed: &mut HashSet<u32>,
) -> Option<Vec<Inst>> {
    let first_label = function.iter().position(|i| opcode(i) == op::LABEL);
    let Some(first_label) = first_label else {
        return Some(function.to_vec()); // a declaration
    };
    let head = &function[..first_label];
    let tail = function.last()?.clone();
    let mut blocks: Vec<Block> = Vec::new();
    for i in &function[first_label..function.len() - 1] {
        if opcode(i) == op::LABEL {
            blocks.push(Block {
                label: i[1],
                insts: Vec::new(),
            });
        } else {
            blocks.last_mut()?.insts.push(i.clone());
        }
    }

    // Values computed from known constants, in block order (definitions precede
    // their uses outside phis).
    for block in &blocks {
        for i in &block.insts {
            let code = opcode(i);
            if i.len() < 4 || code == op::PHI {
                continue;
            }
            let args: Vec<Option<u32>> = i[3..].iter().map(|id| known.get(id).copied()).collect();
            let value = match (code, args.as_slice()) {
                // A known operand can decide a logical and/or alone.
                (167, [Some(0), _] | [_, Some(0)]) => Some(0),
                (166, [Some(a), _] | [_, Some(a)]) if *a != 0 => Some(1),
                _ => args
                    .iter()
                    .copied()
                    .collect::<Option<Vec<u32>>>()
                    .and_then(|a| evaluate(code, &a)),
            };
            if let Some(v) = value {
                known.insert(i[2], v);
            }
        }
    }

    let old_reachable = reachable(&blocks, false);
    let by_label: HashMap<u32, &Block> = blocks.iter().map(|b| (b.label, b)).collect();
    let mut rewrites: Vec<(usize, Option<Inst>, Inst)> = Vec::new();
    for (bi, block) in blocks.iter().enumerate() {
        let n = block.insts.len();
        if n < 2 {
            continue;
        }
        let (merge, branch) = (&block.insts[n - 2], &block.insts[n - 1]);
        if opcode(merge) != op::SELECTION_MERGE || opcode(branch) != op::BRANCH_CONDITIONAL {
            continue;
        }
        let Some(&c) = known.get(&branch[1]) else {
            continue;
        };
        let m = merge[1];
        let (taken, dead) = if c != 0 {
            (branch[2], branch[3])
        } else {
            (branch[3], branch[2])
        };
        if taken == dead || dead == m {
            continue;
        }
        if taken == m {
            rewrites.push((bi, None, instruction(op::BRANCH, &[m])));
        } else if reaches(&by_label, dead, m, block.label)
            && reaches(&by_label, taken, m, block.label)
        {
            let mut b = branch.clone();
            if c != 0 {
                b[3] = m;
            } else {
                b[2] = m;
            }
            rewrites.push((bi, Some(merge.clone()), b));
        }
    }
    if rewrites.is_empty() {
        return Some(function.to_vec());
    }
    stats.folded += rewrites.len();
    for (bi, merge, branch) in rewrites {
        let insts = &mut blocks[bi].insts;
        let n = insts.len();
        insts.truncate(n - 2);
        insts.extend(merge);
        insts.push(branch);
    }

    // Keep what is reachable, and the merge and continue blocks the kept headers
    // name; those must have been unreachable before too, or some value could lose
    // its definition.
    let live = reachable(&blocks, false);
    let kept = reachable(&blocks, true);
    if kept
        .iter()
        .any(|b| !live.contains(b) && old_reachable.contains(b))
    {
        return None;
    }
    for b in blocks.iter().filter(|b| !kept.contains(&b.label)) {
        stats.removed_blocks += 1;
        removed.insert(b.label);
        for i in &b.insts {
            if i.len() >= 3 && !op::NO_RESULT.contains(&opcode(i)) {
                removed.insert(i[2]);
            }
        }
    }
    blocks.retain(|b| kept.contains(&b.label));

    // Phis: an entry per predecessor that remains, an OpUndef for a new one.
    let mut preds: HashMap<u32, Vec<u32>> = HashMap::new();
    for b in &blocks {
        if live.contains(&b.label) {
            let mut succ = b.successors();
            succ.sort_unstable();
            succ.dedup();
            for s in succ {
                preds.entry(s).or_default().push(b.label);
            }
        }
    }
    for b in &mut blocks {
        let p = preds.get(&b.label).cloned().unwrap_or_default();
        for inst in &mut b.insts {
            if opcode(inst) != op::PHI {
                continue;
            }
            let ty = inst[1];
            let mut pairs: Vec<(u32, u32)> = inst[3..]
                .chunks(2)
                .map(|c| (c[0], c[1]))
                .filter(|(_, parent)| p.contains(parent))
                .collect();
            for &parent in &p {
                if !pairs.iter().any(|&(_, q)| q == parent) {
                    let undef = match undefs.iter().find(|(t, _)| *t == ty) {
                        Some(&(_, id)) => id,
                        None => {
                            let id = *bound;
                            *bound += 1;
                            undefs.push((ty, id));
                            id
                        }
                    };
                    pairs.push((undef, parent));
                }
            }
            let mut operands = vec![inst[1], inst[2]];
            operands.extend(pairs.iter().flat_map(|&(v, q)| [v, q]));
            *inst = instruction(op::PHI, &operands);
        }
    }

    let mut out: Vec<Inst> = head.to_vec();
    for b in blocks {
        out.push(instruction(op::LABEL, &[b.label]));
        out.extend(b.insts);
    }
    out.push(tail);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shaders::{FARFIELD_COMP, GBUFFER_FRAG, SHADE_COMP};

    fn words(bytes: &[u8]) -> Vec<u32> {
        ash::util::read_spv(&mut std::io::Cursor::new(bytes)).unwrap()
    }

    /// The module's instructions, checking that their word counts tile it exactly.
    fn instructions(words: &[u32]) -> Vec<&[u32]> {
        let mut out = Vec::new();
        let mut at = 5;
        while at < words.len() {
            let count = (words[at] >> 16) as usize;
            assert!(count > 0 && at + count <= words.len(), "word {at}");
            out.push(&words[at..at + count]);
            at += count;
        }
        out
    }

    fn assert_frozen(out: &[u32]) {
        for i in instructions(out) {
            let code = opcode(i);
            assert!(
                !(op::SPEC_CONSTANT_TRUE..=op::SPEC_CONSTANT_OP).contains(&code),
                "a spec constant is left: opcode {code}"
            );
            assert!(
                !(code == op::DECORATE && i[2] == op::DECORATION_SPEC_ID),
                "a SpecId is left"
            );
        }
    }

    #[test]
    fn the_big_shaders_lose_what_their_constants_rule_out() {
        let shade = words(SHADE_COMP.spirv);
        // One model, point lights in the global loop, every kind in the lists,
        // tiled, lean, loops rolled with direct loads: a default-scene frame on a CPU.
        let (one, stats) = specialize(&shade, &[1, 2, 3, 1, 0, 1, 0, 0, 0, 1]).unwrap();
        assert_frozen(&one);
        assert_eq!(
            specialize(&shade, &[1, 2, 3, 1, 0, 1, 0, 0, 0, 1])
                .unwrap()
                .0,
            one,
            "the same module every time (Mesa's disk cache is keyed by it)"
        );
        assert_eq!(stats.constants, 10);
        assert!(stats.folded > 10 && stats.removed_blocks > 100, "{stats:?}");
        assert!(
            one.len() * 2 < shade.len(),
            "{} of {} words",
            one.len(),
            shade.len()
        );
        // Every model: more stays, still less than the whole.
        let (all, _) = specialize(&shade, &[0x7f, 2, 3, 1, 0, 1, 0, 0, 0, 1]).unwrap();
        assert!(one.len() < all.len() && all.len() < shade.len());
        assert!(all[3] >= shade[3], "the id bound only grows");

        let far = words(FARFIELD_COMP.spirv);
        let (out, stats) = specialize(&far, &[1, 3, 1, 0, 0, 1, 0, 256]).unwrap();
        assert_frozen(&out);
        assert!(stats.folded > 0 && out.len() < far.len(), "{stats:?}");
        // The block pass with one subgroup per block: its workgroup size, a
        // composite with a spec constant in it, is frozen too.
        let blocks = [4, 1, 0, 0, 0, 1, 0, 256, 1, 8, 0, 1];
        let (out, stats) = specialize(&far, &blocks).unwrap();
        assert_frozen(&out);
        assert!(stats.folded > 0 && out.len() < far.len(), "{stats:?}");
    }

    #[test]
    fn constants_without_a_value_keep_their_default() {
        let frag = words(GBUFFER_FRAG.spirv);
        let (default, stats) = specialize(&frag, &[]).unwrap();
        assert_eq!(stats.constants, 1);
        assert_frozen(&default);
        // TEXTURED defaults to true: the same as giving it.
        assert_eq!(default, specialize(&frag, &[1]).unwrap().0);
        assert_ne!(default, specialize(&frag, &[0]).unwrap().0);
    }

    #[test]
    fn evaluation_follows_spirv() {
        assert_eq!(evaluate(199, &[6, 3]), Some(2)); // OpBitwiseAnd
        assert_eq!(evaluate(194, &[8, 2]), Some(2)); // OpShiftRightLogical
        assert_eq!(
            evaluate(194, &[8, 32]),
            None,
            "a shift by the width is undefined"
        );
        assert_eq!(
            evaluate(177, &[u32::MAX, 0]),
            Some(1),
            "OpSLessThan: -1 < 0"
        );
        assert_eq!(evaluate(176, &[u32::MAX, 0]), Some(0), "OpULessThan");
        assert_eq!(evaluate(168, &[0]), Some(1)); // OpLogicalNot
        assert_eq!(evaluate(169, &[0, 4, 5]), Some(5)); // OpSelect
        assert_eq!(evaluate(129, &[1, 2]), None, "OpFAdd is not evaluated");
    }

    #[test]
    fn modules_it_does_not_understand_are_left_to_the_driver() {
        let mut shade = words(SHADE_COMP.spirv);
        assert!(specialize(&shade[..4], &[]).is_none());
        shade[0] = 0;
        assert!(specialize(&shade, &[]).is_none(), "not SPIR-V");
        let mut shade = words(SHADE_COMP.spirv);
        // Turn the first OpSpecConstant into an OpSpecConstantComposite of an id no
        // constant has (the module's bound).
        let mut at = 5;
        loop {
            if shade[at] & 0xffff == op::SPEC_CONSTANT {
                shade[at] = (shade[at] & !0xffff) | op::SPEC_CONSTANT_COMPOSITE;
                shade[at + 3] = shade[3];
                break;
            }
            at += (shade[at] >> 16) as usize;
        }
        assert!(specialize(&shade, &[]).is_none());
    }
}
