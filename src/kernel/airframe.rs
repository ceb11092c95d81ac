//! The airframe path's actuation (docs/design.md §19): the firmware's
//! allocation of thrust and torques to its rotors, the motor command of the
//! airframe's command type, each rotor's first-order lag with separate up
//! and down time constants, and what the rotors apply. Shader section:
//! `airframe`.
//!
//! A rotor's *output* r is the variable its lag acts on: its speed ω
//! (rad/s) for the ω² and normalised commands, its linear command for the
//! Crazyflie's. The lag is discretised exactly over a step with the target
//! held: r ← r + (1 − e^(−dt/τ))·(target − r), τ the up or down constant as
//! the target is above or below r; the rigid body then flies the step with
//! the thrusts of the new outputs held (a first-order hold-free coupling,
//! the way the command itself is held).

use super::fmath::{o, select, sqrt};
use super::lane::{c, each, Lane};
use super::params::FlightParams;

/// `FlightParams::motor_model` codes (config::MotorModel).
pub const OMEGA_SQUARED: u32 = 0;
pub const THRUST_LINEAR: u32 = 1;
pub const NORMALISED: u32 = 2;

/// m·v for a 4×4 matrix of constants, each row's sum in order.
#[inline(always)]
fn mat4_vec<L: Lane>(m: &[[f32; 4]; 4], v: &[L; 4]) -> [L; 4] {
    each(|row| {
        let r = m[row];
        o(
            o(o(c::<L>(r[0]) * v[0] + c::<L>(r[1]) * v[1]) + c::<L>(r[2]) * v[2])
                + c::<L>(r[3]) * v[3],
        )
    })
}

/// Each rotor's thrust demand, N: the firmware's allocation inverse on
/// (T, τφ, τθ, τψ).
#[inline(always)]
pub fn rotor_demand<L: Lane>(fp: &FlightParams, u: &[L; 4]) -> [L; 4] {
    mat4_vec(&fp.mix, u)
}

/// The commands the firmware sends for these demands, by command type:
/// ω² clamped to [0, ω_max²]; the Crazyflie's whole 16-bit ratio, every
/// rotor lowered by the excess of the highest over the top; PX4's
/// normalised u through the thrust-curve inverse, in [0, 1].
#[inline(always)]
pub fn motor_command<L: Lane>(fp: &FlightParams, demand: &[L; 4]) -> [L; 4] {
    let zero = c::<L>(0.0);
    let top = c::<L>(fp.command_max);
    let per_newton = c::<L>(fp.command_per_newton);
    if fp.motor_model == THRUST_LINEAR {
        // max(f, 0)/THRUST_MAX·UINT16_MAX, truncated to a whole number.
        let raw: [L; 4] = each(|i| o(demand[i].max(zero) * per_newton).floor());
        let high = raw[0].max(raw[1]).max(raw[2]).max(raw[3]);
        let excess = (high - top).max(zero);
        return each(|i| (raw[i] - excess).max(zero));
    }
    if fp.motor_model == NORMALISED {
        let one = c::<L>(1.0);
        return each(|i| thrust_model(fp, o(demand[i] * per_newton).max(zero).min(one)));
    }
    each(|i| o(demand[i] * per_newton).max(zero).min(top))
}

/// PX4's thrust model (THR_MDL_FAC f) on a normalised thrust t ∈ [0, 1]:
/// the output u with (1 − f)·u + f·u² = t, in [0, 1] (u = t for f = 0).
#[inline(always)]
pub fn thrust_model<L: Lane>(fp: &FlightParams, t: L) -> L {
    if fp.curve_4f == 0.0 {
        return t;
    }
    let root = sqrt(o(c::<L>(fp.curve_a2) + o(c::<L>(fp.curve_4f) * t)));
    o(o(root - c(fp.curve_a)) * c(fp.curve_inv_2f))
        .max(c(0.0))
        .min(c(1.0))
}

/// The output each rotor settles at under a command: √(ω²), the linear
/// command itself, or the ESC's rotor_min + span·u.
#[inline(always)]
pub fn rotor_target<L: Lane>(fp: &FlightParams, cmd: &[L; 4]) -> [L; 4] {
    if fp.motor_model == THRUST_LINEAR {
        return *cmd;
    }
    if fp.motor_model == NORMALISED {
        return each(|i| o(c::<L>(fp.rotor_min) + o(c::<L>(fp.rotor_span) * cmd[i])));
    }
    each(|i| sqrt(cmd[i]))
}

/// One step of each rotor's lag toward its target (exact for the target
/// held over the step), faster up than down where the airframe says so.
#[inline(always)]
pub fn lag<L: Lane>(fp: &FlightParams, rotor: &[L; 4], target: &[L; 4]) -> [L; 4] {
    each(|i| {
        let share: L = select(c(fp.lag_down), c(fp.lag_up), rotor[i].lt(target[i]));
        rotor[i] + share * o(target[i] - rotor[i])
    })
}

/// Each rotor's true thrust at its output, N.
#[inline(always)]
pub fn rotor_thrust<L: Lane>(fp: &FlightParams, rotor: &[L; 4]) -> [L; 4] {
    let gain = c::<L>(fp.thrust_gain);
    if fp.thrust_square != 0 {
        each(|i| o(gain * o(rotor[i] * rotor[i])))
    } else {
        each(|i| o(gain * rotor[i]))
    }
}

/// T (N), τφ, τθ, τψ (N·m) the true rotors apply: the true allocation on
/// their thrusts.
#[inline(always)]
pub fn applied<L: Lane>(fp: &FlightParams, thrust: &[L; 4]) -> [L; 4] {
    mat4_vec(&fp.effect, thrust)
}

/// The whole actuation of one step: the commands (T, τφ, τθ, τψ) through
/// allocation, motor command and lag from `rotor`; the new outputs and
/// what they apply.
#[inline(always)]
pub fn actuate<L: Lane>(fp: &FlightParams, u: &[L; 4], rotor: &[L; 4]) -> ([L; 4], [L; 4]) {
    let demand = rotor_demand(fp, u);
    actuate_commands(fp, &motor_command(fp, &demand), rotor)
}

/// The actuation from the motor commands on (a firmware cascade mixes its
/// own): the rotors' targets, their lag from `rotor`, the new outputs and
/// what they apply.
#[inline(always)]
pub fn actuate_commands<L: Lane>(
    fp: &FlightParams,
    cmd: &[L; 4],
    rotor: &[L; 4],
) -> ([L; 4], [L; 4]) {
    let target = rotor_target(fp, cmd);
    let next = lag(fp, rotor, &target);
    let forces = applied(fp, &rotor_thrust(fp, &next));
    (next, forces)
}
