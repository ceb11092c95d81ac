//! Exactness by declaration (docs/design.md §13): the flight shader translated by naga
//! to SPIR-V with every floating-point arithmetic result decorated
//! `NoContraction`, for wgpu's SPIR-V passthrough on Vulkan.
//!
//! `NoContraction` is how SPIR-V tells a driver not to fuse a·b + c or
//! otherwise rewrite an operation's rounding; Mesa maps it to NIR `exact`,
//! which its inexact algebraic rewrites respect. naga does not emit it, so
//! the words are decorated here: one `OpDecorate id NoContraction` per result
//! of OpFNegate, OpFAdd, OpFSub, OpFMul, OpFDiv, OpFRem, OpFMod and the
//! vector/matrix products, placed with the other annotations. The pipeline
//! overrides are substituted by naga first (the passthrough path has no
//! specialisation), so there is one module per pipeline.

use anyhow::{anyhow, Result};

/// SPIR-V opcodes whose result is a floating-point arithmetic value.
const FLOAT_ARITHMETIC: [u32; 13] = [
    127, // OpFNegate
    129, // OpFAdd
    131, // OpFSub
    133, // OpFMul
    136, // OpFDiv
    140, // OpFRem
    141, // OpFMod
    142, // OpVectorTimesScalar
    143, // OpMatrixTimesScalar
    144, // OpVectorTimesMatrix
    145, // OpMatrixTimesVector
    146, // OpMatrixTimesMatrix
    148, // OpDot
];
const OP_DECORATE: u32 = 71;
const OP_MEMBER_DECORATE: u32 = 72;
const DECORATION_NO_CONTRACTION: u32 = 42;
/// The first word of a SPIR-V module.
const MAGIC: u32 = 0x0723_0203;

/// Adds `NoContraction` to every floating-point arithmetic result of a
/// SPIR-V module (in place, before its first decoration); returns how many.
pub fn decorate_no_contraction(words: &mut Vec<u32>) -> Result<usize> {
    if words.len() < 5 || words[0] != MAGIC {
        return Err(anyhow!("not a SPIR-V module"));
    }
    let mut ids = Vec::new();
    let mut first_decoration = None;
    let mut first_function = None;
    let mut at = 5;
    while at < words.len() {
        let count = (words[at] >> 16) as usize;
        let op = words[at] & 0xffff;
        if count == 0 || at + count > words.len() {
            return Err(anyhow!("malformed SPIR-V instruction at word {at}"));
        }
        if (op == OP_DECORATE || op == OP_MEMBER_DECORATE) && first_decoration.is_none() {
            first_decoration = Some(at);
        }
        if op == 54 && first_function.is_none() {
            // OpFunction: annotations must come before any function.
            first_function = Some(at);
        }
        if FLOAT_ARITHMETIC.contains(&op) && count >= 3 {
            ids.push(words[at + 2]);
        }
        at += count;
    }
    let insert = first_decoration
        .or(first_function)
        .ok_or_else(|| anyhow!("SPIR-V module without decorations or functions"))?;
    let decorations: Vec<u32> = ids
        .iter()
        .flat_map(|id| [(3 << 16) | OP_DECORATE, *id, DECORATION_NO_CONTRACTION])
        .collect();
    words.splice(insert..insert, decorations);
    Ok(ids.len())
}

/// The flight shader as SPIR-V for one pipeline: `constants` substituted
/// (name → value, as wgpu's pipeline constants), then, when `declare`,
/// every floating-point result decorated `NoContraction`. Returns the words
/// and the number of decorated results.
pub fn flight_spirv(
    wgsl: &str,
    constants: &[(&str, f64)],
    declare: bool,
) -> Result<(Vec<u32>, usize)> {
    let module = naga::front::wgsl::parse_str(wgsl).map_err(|e| anyhow!("flight.wgsl: {e}"))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| anyhow!("flight.wgsl does not validate: {e:?}"))?;
    let mut pc = naga::back::PipelineConstants::default();
    for (name, v) in constants {
        pc.insert(name.to_string(), *v);
    }
    let (module, info) = naga::back::pipeline_constants::process_overrides(
        &module,
        &info,
        Some((naga::ShaderStage::Compute, "main")),
        &pc,
    )
    .map_err(|e| anyhow!("flight.wgsl overrides: {e}"))?;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        flags: naga::back::spv::WriterFlags::empty(),
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: naga::ShaderStage::Compute,
        entry_point: "main".into(),
    };
    let mut words = naga::back::spv::write_vec(&module, &info, &options, Some(&pipeline))
        .map_err(|e| anyhow!("flight.wgsl to SPIR-V: {e}"))?;
    let n = if declare {
        decorate_no_contraction(&mut words)?
    } else {
        0
    };
    Ok((words, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn instructions(words: &[u32]) -> Vec<(u32, Vec<u32>)> {
        let mut out = Vec::new();
        let mut at = 5;
        while at < words.len() {
            let count = (words[at] >> 16) as usize;
            out.push((words[at] & 0xffff, words[at + 1..at + count].to_vec()));
            at += count;
        }
        out
    }

    #[test]
    fn every_float_result_of_the_flight_shader_is_declared_exact() {
        let wgsl = crate::backend::gpu::FLIGHT_WGSL;
        let consts = [
            ("AIR", 1.0),
            ("NOISE", 1.0),
            ("LAG", 1.0),
            ("PER_PARTICLE", 1.0),
            ("AIRFRAME", 1.0),
        ];
        let (plain, none) = flight_spirv(wgsl, &consts, false).unwrap();
        let (words, n) = flight_spirv(wgsl, &consts, true).unwrap();
        assert_eq!(none, 0);
        assert!(
            n > 300,
            "the kernel has hundreds of float operations (functions are not inlined), got {n}"
        );
        let ins = instructions(&words);
        let float_results: Vec<u32> = ins
            .iter()
            .filter(|(op, _)| FLOAT_ARITHMETIC.contains(op))
            .map(|(_, a)| a[1])
            .collect();
        let declared: Vec<u32> = ins
            .iter()
            .filter(|(op, a)| *op == OP_DECORATE && a[1] == DECORATION_NO_CONTRACTION)
            .map(|(_, a)| a[0])
            .collect();
        assert_eq!(float_results.len(), n);
        assert_eq!(
            declared, float_results,
            "one NoContraction per float result, in order"
        );
        // Nothing else moved: the module is the plain one plus 3 words per decoration.
        assert_eq!(words.len(), plain.len() + 3 * n);
        let mut rest = ins.clone();
        rest.retain(|(op, a)| !(*op == OP_DECORATE && a[1] == DECORATION_NO_CONTRACTION));
        assert_eq!(rest, instructions(&plain));
        // Annotations precede every function.
        let last_decoration = ins.iter().rposition(|(op, _)| *op == OP_DECORATE).unwrap();
        let first_function = ins.iter().position(|(op, _)| *op == 54).unwrap();
        assert!(last_decoration < first_function);
    }

    #[test]
    fn a_non_spirv_input_is_an_error() {
        assert!(decorate_no_contraction(&mut vec![1, 2, 3]).is_err());
        assert!(decorate_no_contraction(&mut vec![MAGIC, 0, 0, 1, 0, 0x0005_0000]).is_err());
    }
}
