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
    FlightParams, Gains, Mode, CRAZYFLIE, ITAE_BLOCK, PAPER, PENALTY, PRUNE_EVERY, PX4, WIND_GUST,
    WIND_GUST_TIMING, WIND_MEAN, WIND_SINES,
};
use crate::kernel::replay::{ReplayHypothesis, ReplaySample, ReplayWindow, VERTICAL_WINDOW};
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
    s += "\n// The replay kernel's sample, window and hypothesis (src/kernel/replay.rs).\n";
    s += &ReplaySample::declaration();
    s += &ReplayWindow::declaration();
    s += &ReplayHypothesis::declaration();
    s += &u("REPLAY_VERTICAL", VERTICAL_WINDOW as usize);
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
    s += &u("CASCADE_PX4", PX4 as usize);
    s += "// `FlightParams::level` codes.\n";
    {
        use crate::kernel::params as p;
        for (name, v) in [
            ("LEVEL_POSITION", p::POSITION),
            ("LEVEL_VELOCITY", p::VELOCITY),
            ("LEVEL_ATTITUDE", p::ATTITUDE),
            ("LEVEL_RATE", p::RATE),
        ] {
            s += &u(name, v as usize);
        }
    }
    {
        use crate::kernel::state as fw;
        for (name, v) in [
            ("FIRMWARE_SLOTS", fw::FIRMWARE_SLOTS),
            ("FW_OVERSHOOT", fw::OVERSHOOT),
            ("FW_PENALTY_TIME", fw::PENALTY_TIME),
            ("FW_RISE", fw::RISE),
            ("FW_CROSSINGS", fw::CROSSINGS),
        ] {
            s += &u(name, v);
        }
        s += &f("FW_PEAK_START", fw::PEAK_START);
    }
    {
        use crate::kernel::cascades::crazyflie as cf;
        for (name, v) in [
            ("CF_INTEG", cf::INTEG),
            ("CF_PREV", cf::PREV),
            ("CF_LPF", cf::LPF),
            ("CF_ATT_D", cf::ATT_D),
            ("CF_THRUST", cf::THRUST),
            ("CF_CONTROL", cf::CONTROL),
        ] {
            s += &u(name, v);
        }
        s += &f("CF_DEG", cf::DEG);
        s += &f("CF_RAD", cf::RAD);
    }
    s += "// PX4's cascade: its constant block's rows (src/kernel/px4_layout.rs), its\n\
          // state slots and gain cells (src/kernel/cascades/px4.rs).\n";
    {
        use crate::config::px4::index;
        use crate::kernel::cascades::px4 as p4;
        use crate::kernel::px4_layout as l;
        for (name, v) in [
            ("PX4_LIMITS", l::LIMITS),
            ("PX4_THRUST", l::THRUST),
            ("PX4_VELD", l::VELD),
            ("PX4_RATE_MAX", l::RATE_MAX),
            ("PX4_REF", l::REF),
            ("PX4_REF_FF", l::REF_FF),
            ("PX4_INT_LIM", l::INT_LIM),
            ("PX4_GYRO", l::GYRO),
            ("PX4_DGYRO", l::DGYRO),
            ("PX4_MIX", l::MIX),
            ("PX4_EFFECT", l::EFFECT),
            ("PX4_SCALE", l::SCALE),
            ("P4_VEL_INT", p4::VEL_INT),
            ("P4_VEL_PREV", p4::VEL_PREV),
            ("P4_VEL_DOT", p4::VEL_DOT),
            ("P4_Q_SP", p4::Q_SP),
            ("P4_THRUST_SP", p4::THRUST_SP),
            ("P4_Q_REF", p4::Q_REF),
            ("P4_OMEGA_REF", p4::OMEGA_REF),
            ("P4_RATE_SP", p4::RATE_SP),
            ("P4_RATE_INT", p4::RATE_INT),
            ("P4_YAW_TQ", p4::YAW_TQ),
            ("P4_SAT", p4::SAT),
            ("P4_MOTORS", p4::MOTORS),
            ("P4_GYRO_LPF", p4::GYRO_LPF),
            ("P4_DGYRO_LPF", p4::DGYRO_LPF),
            ("P4_GYRO_PREV", p4::GYRO_PREV),
            ("P4_TILT_SP", p4::TILT_SP),
            ("P4_SATURATED", p4::SATURATED),
            ("P4_TORQUE", p4::TORQUE),
            ("P4_XY_P", index("MPC_XY_P")),
            ("P4_Z_P", index("MPC_Z_P")),
            ("P4_XY_VEL_P", index("MPC_XY_VEL_P_ACC")),
            ("P4_Z_VEL_P", index("MPC_Z_VEL_P_ACC")),
            ("P4_ROLL_P", index("MC_ROLL_P")),
            ("P4_ROLLRATE_P", index("MC_ROLLRATE_P")),
            ("P4_ROLLRATE_K", index("MC_ROLLRATE_K")),
        ] {
            s += &u(name, v);
        }
        s += &f("I_FACTOR_RATE", l::I_FACTOR_RATE);
        s += &f("FLT_EPSILON", l::FLT_EPSILON);
        s += &f("MINIMUM_YAW_MARGIN", l::MINIMUM_YAW_MARGIN);
        s += &f("FRAC_PI_2", crate::kernel::fmath::FRAC_PI_2);
        s += &f("PI", crate::kernel::fmath::PI);
    }
    s += "// Invocations per workgroup (a pipeline override: the host picks it per\n// adapter); gains per particle (Ge, Gd, Gu × 4 families).\n";
    s += &format!(
        "override WORKGROUP_SIZE: u32 = {}u;\n",
        super::gpu::WORKGROUP
    );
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
