//! `shaders/generated.wgsl`: everything the flight shader shares with the
//! Rust kernel, emitted from the Rust declarations — the structs (declared
//! with `wgsl_struct!`), status and mode codes, layout offsets, the
//! channel family and sign tables, the workgroup size, the gains stride and
//! the fmath and noise constants. The shader is compiled as this prelude
//! followed by `shaders/flight.wgsl`, whose hand-written part is only the
//! function bodies. `tests/gpu.rs` regenerates the file and fails if the
//! checked-in copy differs.

use crate::channels::{CHANNEL_FAMILY, CHANNEL_SIGN};
use crate::kernel::anfis_layout::{
    ANFIS_FLOATS, CONSEQUENTS, DE_CENTRES, DE_WIDTHS, E_CENTRES, E_WIDTHS,
};
use crate::kernel::controller::ParticleController;
use crate::kernel::flight::{FlightState, Status};
use crate::kernel::fmath::{LN2_HI, LN2_LO, LOG2E, PIO2_HI, PIO2_LO, TWO_OVER_PI};
use crate::kernel::noise::{SQRT3, TWO_M24};
use crate::kernel::params::{
    FlightParams, Gains, Mode, CRAZYFLIE, ITAE_BLOCK, PAPER, PENALTY, PRUNE_EVERY, WIND_GUST,
    WIND_GUST_TIMING, WIND_MEAN, WIND_SINES,
};
use crate::kernel::wgsl::WgslStruct;

/// The checked-in file's path, relative to the repository root.
pub const PATH: &str = "shaders/generated.wgsl";

fn u(name: &str, v: usize) -> String {
    format!("const {name}: u32 = {v}u;\n")
}

/// An f32 constant in the shortest form that reads back as the same f32
/// (Rust's `Debug`), with WGSL's `f` suffix.
fn f(name: &str, v: f32) -> String {
    format!("const {name}: f32 = {v:?}f;\n")
}

/// `fn name(c: u32) -> ty` returning `table[c]` for c in 0..6, as nested
/// selects (no runtime-indexed array): the last entry is the default, and
/// only entries that differ from it get a select.
fn table_fn<T: Copy + PartialEq>(
    name: &str,
    ty: &str,
    table: &[T],
    lit: impl Fn(T) -> String,
) -> String {
    let last = table.len() - 1;
    let mut e = lit(table[last]);
    for (c, &v) in table.iter().enumerate().take(last).rev() {
        if v != table[last] {
            e = format!("select({e}, {}, c == {c}u)", lit(v));
        }
    }
    format!("fn {name}(c: u32) -> {ty} {{\n    return {e};\n}}\n")
}

/// The prelude's text.
pub fn prelude() -> String {
    let mut s = String::from(
        "// GENERATED from quadtune's Rust declarations by src/backend/wgsl_prelude.rs:\n\
         // do not edit. The flight shader is compiled as this file followed by\n\
         // flight.wgsl. tests/gpu.rs regenerates it and fails on a difference;\n\
         // QUADTUNE_BLESS=1 cargo test --release --test gpu rewrites it.\n\n",
    );
    s += "// Per-scenario flight constants (src/kernel/params.rs).\n";
    s += &FlightParams::declaration();
    s += "\n// One particle's PID gains and ANFIS (src/kernel/controller.rs).\n";
    s += &ParticleController::declaration();
    s += "\n// One flight between chunks; rel_state in error coordinates (src/kernel/state.rs).\n";
    s += &FlightState::declaration();
    s += "\n// The per-dispatch uniform (src/backend/gpu.rs).\n";
    s += &super::gpu::Dispatch::declaration();
    s += "\n// `Status` codes.\n";
    for (name, st) in [
        ("FLYING", Status::Flying),
        ("FINISHED", Status::Finished),
        ("DIVERGED", Status::Diverged),
        ("PRUNED", Status::Pruned),
    ] {
        s += &u(name, st as usize);
    }
    s += "// `Mode` codes.\n";
    for (name, m) in [
        ("MODE_PID", Mode::Pid),
        ("MODE_ANFIS", Mode::Anfis),
        ("MODE_ANFIS_I", Mode::AnfisI),
    ] {
        s += &u(name, m as usize);
    }
    s += "// Steps per ITAE block, the divergence penalty, steps between pruning checks.\n";
    s += &u("ITAE_BLOCK", ITAE_BLOCK as usize);
    s += &f("PENALTY", PENALTY);
    s += &u("PRUNE_EVERY", PRUNE_EVERY as usize);
    s += "// The ANFIS block of one family (src/kernel/anfis_layout.rs).\n";
    for (name, v) in [
        ("ANFIS_E_CENTRES", E_CENTRES),
        ("ANFIS_E_WIDTHS", E_WIDTHS),
        ("ANFIS_DE_CENTRES", DE_CENTRES),
        ("ANFIS_DE_WIDTHS", DE_WIDTHS),
        ("ANFIS_CONSEQUENTS", CONSEQUENTS),
        ("ANFIS_FLOATS", ANFIS_FLOATS),
    ] {
        s += &u(name, v);
    }
    s += "// Rows of FlightParams.wind.\n";
    for (name, v) in [
        ("WIND_MEAN", WIND_MEAN),
        ("WIND_GUST", WIND_GUST),
        ("WIND_GUST_TIMING", WIND_GUST_TIMING),
        ("WIND_SINES", WIND_SINES),
    ] {
        s += &u(name, v);
    }
    s += "// `FlightParams::cascade` codes; the Crazyflie cascade's state slots and\n\
          // units (src/kernel/cascades/crazyflie.rs).\n";
    s += &u("CASCADE_PAPER", PAPER as usize);
    s += &u("CASCADE_CRAZYFLIE", CRAZYFLIE as usize);
    {
        use crate::kernel::cascades::crazyflie as cf;
        for (name, v) in [
            ("CF_INTEG", cf::INTEG),
            ("CF_PREV", cf::PREV),
            ("CF_LPF", cf::LPF),
            ("CF_ATT_D", cf::ATT_D),
            ("CF_THRUST", cf::THRUST),
            ("CF_CONTROL", cf::CONTROL),
            ("CF_OVERSHOOT", cf::OVERSHOOT),
            ("CF_PENALTY_TIME", cf::PENALTY_TIME),
        ] {
            s += &u(name, v);
        }
        s += &f("CF_DEG", cf::DEG);
        s += &f("CF_RAD", cf::RAD);
    }
    s += "// Invocations per workgroup; gains per particle (Ge, Gd, Gu × 4 families).\n";
    s += &u("WORKGROUP_SIZE", super::gpu::WORKGROUP as usize);
    s += &u("GAINS_STRIDE", std::mem::size_of::<Gains>() / 4);
    s += "// fmath (src/kernel/fmath.rs) and noise (src/kernel/noise.rs) constants.\n";
    for (name, v) in [
        ("LOG2E", LOG2E),
        ("LN2_HI", LN2_HI),
        ("LN2_LO", LN2_LO),
        ("TWO_OVER_PI", TWO_OVER_PI),
        ("PIO2_HI", PIO2_HI),
        ("PIO2_LO", PIO2_LO),
        ("TWO_M24", TWO_M24),
        ("SQRT3", SQRT3),
    ] {
        s += &f(name, v);
    }
    s += "\n// Family (xy, z, att, yaw) and sign of each channel x, y, z, φ, θ, ψ\n\
          // (src/channels.rs: CHANNEL_FAMILY, CHANNEL_SIGN).\n";
    s += &table_fn("family", "u32", &CHANNEL_FAMILY, |v| format!("{v}u"));
    s += &table_fn("channel_sign", "f32", &CHANNEL_SIGN, |v| format!("{v:?}f"));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_function_picks_every_entry() {
        let t = table_fn("fam", "u32", &[0usize, 0, 1, 2, 2, 3], |v| format!("{v}u"));
        assert_eq!(
            t,
            "fn fam(c: u32) -> u32 {\n    return select(select(select(select(select(3u, 2u, c == 4u), 2u, c == 3u), 1u, c == 2u), 0u, c == 1u), 0u, c == 0u);\n}\n"
        );
        let s = table_fn("sign", "f32", &[1.0f32, -1.0, 1.0, 1.0, 1.0, 1.0], |v| {
            format!("{v:?}f")
        });
        assert_eq!(
            s,
            "fn sign(c: u32) -> f32 {\n    return select(1.0f, -1.0f, c == 1u);\n}\n"
        );
    }
}
