//! The kernel's ANFIS: 2 inputs (e, ė), 3 Gaussian MFs each, 9 rules, packed
//! as [`ANFIS_FLOATS`] f32 per family. The offsets are named once, here;
//! the shader's `ANFIS_*` constants are generated from them
//! (shaders/generated.wgsl).

use crate::anfis::{Fis, Mf};
use anyhow::{bail, Result};

/// Membership functions per input.
pub const MFS: usize = 3;
/// Rules: every pair of an e MF and an ė MF (genfis1 order, e slowest).
pub const RULES: usize = MFS * MFS;
/// Centres c of e's MFs.
pub const E_CENTRES: usize = 0;
/// 1/(2σ²) of e's MFs (the kernel never divides by σ).
pub const E_WIDTHS: usize = 3;
/// Centres c of ė's MFs.
pub const DE_CENTRES: usize = 6;
/// 1/(2σ²) of ė's MFs.
pub const DE_WIDTHS: usize = 9;
/// Rule r's first-order consequent f = p·e + q·ė + r sits at
/// `CONSEQUENTS + 3r` (p), `+ 1` (q), `+ 2` (r).
pub const CONSEQUENTS: usize = 12;
/// Floats per family: the above, then one pad (a 16-byte multiple for WGSL).
pub const ANFIS_FLOATS: usize = 40;

const _: () = assert!(CONSEQUENTS + 3 * RULES + 1 == ANFIS_FLOATS);
const _: () = assert!(DE_WIDTHS + MFS == CONSEQUENTS);

/// One family's ANFIS in kernel layout.
pub type AnfisBlock = [f32; ANFIS_FLOATS];

/// An all-zero block, for channels that fly PID.
pub const NO_ANFIS: AnfisBlock = [0.0; ANFIS_FLOATS];

/// Packs a trained FIS for the kernel: centres and 1/(2σ²) per input, then
/// (p, q, r) per rule in genfis1 order.
pub fn pack(fis: &Fis) -> Result<AnfisBlock> {
    if fis.n_inputs() != 2 || fis.inputs.iter().any(|i| i.mfs.len() != MFS) {
        bail!("FIS {}: the flight kernel runs 2-input ANFIS with 3 MFs per input (the paper's 9 rules)", fis.name);
    }
    let mut block = NO_ANFIS;
    for (i, (centres, widths)) in [(E_CENTRES, E_WIDTHS), (DE_CENTRES, DE_WIDTHS)]
        .into_iter()
        .enumerate()
    {
        for (j, mf) in fis.inputs[i].mfs.iter().enumerate() {
            let Mf::Gauss { sigma, c } = *mf else {
                bail!(
                    "FIS {}: the flight kernel needs gaussmf inputs (eq. 21)",
                    fis.name
                );
            };
            block[centres + j] = c as f32;
            block[widths + j] = (1.0 / (2.0 * sigma * sigma)) as f32;
        }
    }
    for (r, pqr) in fis.consequents.iter().enumerate() {
        for (k, v) in pqr.iter().take(3).enumerate() {
            block[CONSEQUENTS + 3 * r + k] = *v as f32;
        }
    }
    Ok(block)
}
