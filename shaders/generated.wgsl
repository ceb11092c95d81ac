// GENERATED from quadtune's Rust declarations by src/backend/wgsl_prelude.rs:
// do not edit. The flight shader is compiled as this file followed by
// flight.wgsl. tests/gpu.rs regenerates it and fails on a difference;
// QUADTUNE_BLESS=1 cargo test --release --test gpu rewrites it.

// Per-scenario flight constants (src/kernel/params.rs).
struct FlightParams {
    g: f32,
    mass_ctrl: f32,
    inv_m: f32,
    inv_m_pay: f32,
    inv_jx: f32,
    inv_jy: f32,
    inv_jz: f32,
    inv_jx_pay: f32,
    inv_jy_pay: f32,
    inv_jz_pay: f32,
    ax: f32,
    ay: f32,
    az: f32,
    k: f32,
    kl: f32,
    d: f32,
    inv_4k: f32,
    inv_2kl: f32,
    inv_4d: f32,
    omega_max_sq: f32,
    dt: f32,
    half_dt: f32,
    sixth_dt: f32,
    n_steps: u32,
    t_payload: f32,
    prefilter_keep: f32,
    n_filter: f32,
    inv_motor_tau: f32,
    tilt_bound: f32,
    pos_bound: f32,
    yaw_bound: f32,
    omega_hover: f32,
    reference: array<array<f32, 12>, 4>,
    initial: array<f32, 4>,
    pid: array<array<f32, 4>, 6>,
    weights: array<f32, 8>,
    mode: array<u32, 8>,
    anfis: array<array<f32, 40>, 4>,
    initial_motion: array<f32, 8>,
    drag_translational: f32,
    air: u32,
    noise_seed: u32,
    noise: u32,
    wind: array<array<f32, 4>, 12>,
    noise_sigma: array<f32, 8>,
    airframe: u32,
    motor_model: u32,
    every_pos: u32,
    every_att: u32,
    dt_pos: f32,
    dt_att: f32,
    command_per_newton: f32,
    command_max: f32,
    curve_a: f32,
    curve_a2: f32,
    curve_4f: f32,
    curve_inv_2f: f32,
    rotor_min: f32,
    rotor_span: f32,
    thrust_gain: f32,
    lag_up: f32,
    lag_down: f32,
    thrust_square: u32,
    pad_airframe: array<u32, 2>,
    mix: array<array<f32, 4>, 4>,
    effect: array<array<f32, 4>, 4>,
    rotor_hover: array<f32, 4>,
    cascade: u32,
    every_rate: u32,
    level: u32,
    pad_cascade: u32,
    firmware: array<array<f32, 4>, 13>,
    firmware_limits: array<array<f32, 4>, 12>,
    firmware_lpf: array<array<f32, 4>, 6>,
    firmware_misc: array<f32, 4>,
    noise_motion: array<f32, 8>,
    impulse: array<f32, 8>,
    overshoot: array<array<f32, 4>, 4>,
    penalty: array<f32, 4>,
    penalty_step: array<f32, 4>,
    impulse_on: u32,
    penalties: u32,
    pad_penalty: array<u32, 2>,
    px4: array<array<f32, 4>, 20>,
}

// One particle's PID gains and ANFIS (src/kernel/controller.rs).
struct ParticleController {
    pid: array<array<f32, 4>, 6>,
    anfis: array<array<f32, 40>, 4>,
    firmware: array<array<f32, 4>, 13>,
}

// One flight between chunks; rel_state in error coordinates (src/kernel/state.rs).
struct FlightState {
    rel_state: array<f32, 12>,
    integ: array<f32, 6>,
    filt: array<f32, 6>,
    pref: array<f32, 4>,
    itae: array<f32, 6>,
    block: array<f32, 6>,
    step: u32,
    status: u32,
    diverged_at: u32,
    cost: f32,
    hold: array<f32, 8>,
    firmware: array<f32, 72>,
    rotor: vec4<f32>,
}

// The per-dispatch uniform (src/backend/gpu.rs).
struct Dispatch {
    first_slot: u32,
    count: u32,
    particles: u32,
    steps: u32,
}

// The replay kernel's sample, window and hypothesis (src/kernel/replay.rs).
struct ReplaySample {
    cmd: array<f32, 4>,
    meas: array<f32, 12>,
}
struct ReplayWindow {
    first: u32,
    len: u32,
    kind: u32,
    warm: u32,
}
struct ReplayHypothesis {
    delay: u32,
    delay_frac: f32,
    pad: array<u32, 2>,
    bias: array<f32, 4>,
    inv_scale: array<f32, 4>,
}
const REPLAY_VERTICAL: u32 = 1u;

// `Status` codes.
const FLYING: u32 = 0u;
const FINISHED: u32 = 1u;
const DIVERGED: u32 = 2u;
const PRUNED: u32 = 3u;
// `Mode` codes.
const MODE_PID: u32 = 0u;
const MODE_ANFIS: u32 = 1u;
const MODE_ANFIS_I: u32 = 2u;
// Steps per ITAE block, the divergence penalty, steps between pruning checks.
const ITAE_BLOCK: u32 = 1000u;
const PENALTY: f32 = 1e30f;
const PRUNE_EVERY: u32 = 100u;
// The ANFIS block of one family (src/kernel/anfis_layout.rs).
const ANFIS_E_CENTRES: u32 = 0u;
const ANFIS_E_WIDTHS: u32 = 3u;
const ANFIS_DE_CENTRES: u32 = 6u;
const ANFIS_DE_WIDTHS: u32 = 9u;
const ANFIS_CONSEQUENTS: u32 = 12u;
const ANFIS_FLOATS: u32 = 40u;
// Rows of FlightParams.wind.
const WIND_MEAN: u32 = 0u;
const WIND_GUST: u32 = 1u;
const WIND_GUST_TIMING: u32 = 2u;
const WIND_SINES: u32 = 3u;
// `FlightParams::cascade` codes; the Crazyflie cascade's state slots and
// units (src/kernel/cascades/crazyflie.rs).
const CASCADE_PAPER: u32 = 0u;
const CASCADE_CRAZYFLIE: u32 = 1u;
const CASCADE_PX4: u32 = 2u;
// `FlightParams::level` codes.
const LEVEL_POSITION: u32 = 0u;
const LEVEL_VELOCITY: u32 = 1u;
const LEVEL_ATTITUDE: u32 = 2u;
const LEVEL_RATE: u32 = 3u;
const FIRMWARE_SLOTS: u32 = 72u;
const FW_OVERSHOOT: u32 = 59u;
const FW_PENALTY_TIME: u32 = 63u;
const FW_RISE: u32 = 64u;
const FW_CROSSINGS: u32 = 68u;
const FW_PEAK_START: f32 = 1e30f;
const CF_INTEG: u32 = 0u;
const CF_PREV: u32 = 12u;
const CF_LPF: u32 = 24u;
const CF_ATT_D: u32 = 36u;
const CF_THRUST: u32 = 39u;
const CF_CONTROL: u32 = 40u;
const CF_DEG: f32 = 57.29578f;
const CF_RAD: f32 = 0.017453292f;
// PX4's cascade: its constant block's rows (src/kernel/px4_layout.rs), its
// state slots and gain cells (src/kernel/cascades/px4.rs).
const PX4_LIMITS: u32 = 0u;
const PX4_THRUST: u32 = 1u;
const PX4_VELD: u32 = 2u;
const PX4_RATE_MAX: u32 = 3u;
const PX4_REF: u32 = 4u;
const PX4_REF_FF: u32 = 5u;
const PX4_INT_LIM: u32 = 6u;
const PX4_GYRO: u32 = 7u;
const PX4_DGYRO: u32 = 8u;
const PX4_MIX: u32 = 9u;
const PX4_EFFECT: u32 = 13u;
const PX4_SCALE: u32 = 17u;
const P4_VEL_INT: u32 = 0u;
const P4_VEL_PREV: u32 = 3u;
const P4_VEL_DOT: u32 = 6u;
const P4_Q_SP: u32 = 9u;
const P4_THRUST_SP: u32 = 13u;
const P4_Q_REF: u32 = 14u;
const P4_OMEGA_REF: u32 = 18u;
const P4_RATE_SP: u32 = 21u;
const P4_RATE_INT: u32 = 24u;
const P4_YAW_TQ: u32 = 27u;
const P4_SAT: u32 = 28u;
const P4_MOTORS: u32 = 31u;
const P4_GYRO_LPF: u32 = 35u;
const P4_DGYRO_LPF: u32 = 41u;
const P4_GYRO_PREV: u32 = 44u;
const P4_TILT_SP: u32 = 47u;
const P4_SATURATED: u32 = 49u;
const P4_TORQUE: u32 = 50u;
const P4_XY_P: u32 = 0u;
const P4_Z_P: u32 = 1u;
const P4_XY_VEL_P: u32 = 2u;
const P4_Z_VEL_P: u32 = 5u;
const P4_ROLL_P: u32 = 8u;
const P4_ROLLRATE_P: u32 = 11u;
const P4_ROLLRATE_K: u32 = 23u;
const I_FACTOR_RATE: f32 = 6.981317f;
const FLT_EPSILON: f32 = 1.1920929e-7f;
const MINIMUM_YAW_MARGIN: f32 = 0.15f;
const FRAC_PI_2: f32 = 1.5707964f;
const PI: f32 = 3.1415927f;
// Invocations per workgroup (a pipeline override: the host picks it per
// adapter); gains per particle (Ge, Gd, Gu × 4 families).
override WORKGROUP_SIZE: u32 = 64u;
const GAINS_STRIDE: u32 = 12u;
// fmath (src/kernel/fmath.rs) and noise (src/kernel/noise.rs) constants.
const LOG2E: f32 = 1.442695f;
const LN2_HI: f32 = 0.69314575f;
const LN2_LO: f32 = 1.4286068e-6f;
const TWO_OVER_PI: f32 = 0.6366198f;
const PIO2_HI: f32 = 1.5707855f;
const PIO2_LO: f32 = 1.0804334e-5f;
const TWO_M24: f32 = 5.9604645e-8f;
const SQRT3: f32 = 1.7320508f;

// Family (xy, z, att, yaw) and sign of each channel x, y, z, φ, θ, ψ
// (src/channels.rs: CHANNEL_FAMILY, CHANNEL_SIGN).
fn family(c: u32) -> u32 {
    return select(select(select(select(select(3u, 2u, c == 4u), 2u, c == 3u), 1u, c == 2u), 0u, c == 1u), 0u, c == 0u);
}
fn channel_sign(c: u32) -> f32 {
    return select(1.0f, -1.0f, c == 1u);
}
