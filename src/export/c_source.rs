//! `quadtune export --format c`: the controller as two C99 files,
//! `quadtune_controller.h` and `.c`, from the templates beside this file.
//! The templates hold the code (the kernel's control law written out in C,
//! keep in sync with src/kernel/fmath.rs and flight.rs); this fills in the
//! parameter block, the layout's offsets and the header comment.

use super::layout::{checksum, LAYOUT_VERSION, NAMED, STATE_LEN};
use super::onboard::Params;
use crate::kernel::fmath::{LN2_HI, LN2_LO, LOG2E};
use anyhow::{bail, Result};

const HEADER: &str = include_str!("quadtune_controller.h.in");
const SOURCE: &str = include_str!("quadtune_controller.c.in");

/// An f32 as a C literal that reads back as the same bits: Rust's shortest
/// round-trip digits (C's strtof rounds correctly), with an `f` suffix.
pub fn c_float(v: f32) -> Result<String> {
    if !v.is_finite() {
        bail!("cannot export a non-finite constant ({v})");
    }
    let s = format!("{v:?}");
    Ok(if s.contains(['.', 'e']) {
        format!("{s}f")
    } else {
        format!("{s}.0f")
    })
}

/// What the files say about themselves: a title line and a comment block
/// (the source run, the gains, the units), one line per entry.
pub struct About {
    pub title: String,
    pub lines: Vec<String>,
}

/// The header and the source, in that order.
pub fn render(params: &Params, about: &About) -> Result<(String, String)> {
    params.check()?;
    let comment: String = about
        .lines
        .iter()
        .map(|l| format!(" * {l}").trim_end().to_string())
        .collect::<Vec<_>>()
        .join("\n");
    if comment.contains("*/") {
        bail!("the export's description may not contain */");
    }
    let defines: String = NAMED
        .iter()
        .map(|(name, at)| format!("#define QT_{name} {at}\n"))
        .collect();
    let mut rows = Vec::new();
    for chunk in params.0.chunks(6) {
        let cells: Result<Vec<String>> = chunk.iter().map(|v| c_float(*v)).collect();
        rows.push(format!("    {},", cells?.join(", ")));
    }
    let fill = |t: &str| {
        t.replace("@TITLE@", &about.title)
            .replace("@VERSION@", env!("CARGO_PKG_VERSION"))
            .replace("@COMMENT@", &comment)
    };
    let header = fill(HEADER)
        .replace("@STATE_LEN@", &STATE_LEN.to_string())
        .replace("@LAYOUT_VERSION@", &LAYOUT_VERSION.to_string())
        .replace("@DEFINES@", defines.trim_end())
        .replace("@CHECKSUM@", &format!("0x{:08x}", checksum(&params.0)));
    let source = fill(SOURCE)
        .replace("@PARAMS@", &rows.join("\n"))
        .replace("@LOG2E@", &c_float(LOG2E)?)
        .replace("@LN2_HI@", &c_float(LN2_HI)?)
        .replace("@LN2_LO@", &c_float(LN2_LO)?);
    Ok((header, source))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn c_literals_round_trip_to_the_same_bits() {
        for v in [
            1.0f32, 0.1, -3.0e-7, LOG2E, LN2_LO, 3.4e38, 1e-30, 160000.0, -0.0,
        ] {
            let s = c_float(v).unwrap();
            let back: f32 = s.trim_end_matches('f').parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{v} → {s}");
            assert!(s.ends_with('f') && s.contains(['.', 'e']), "{s}");
        }
        assert!(c_float(f32::NAN).is_err());
    }
}
