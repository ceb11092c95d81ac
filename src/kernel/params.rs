//! The constants one flight reads, laid out for the GPU.
//!
//! `FlightParams` is declared once, here; the shader's struct is generated
//! from it (shaders/generated.wgsl; `tests/gpu.rs` checks every offset
//! against naga's). Everything a step needs that can be computed once
//! is computed here in f64 and rounded to f32 once, so the CPU and GPU
//! kernels start from the same bits. Units are SI (m, s, rad, kg, N); the
//! defaults are `config/default.toml`'s (paper Tables 3 and 4).

use super::anfis_layout::{AnfisBlock, NO_ANFIS};
use crate::config::crazyflie::{lpf2p, PIDS};
use crate::config::{AxisReference, Cascade, Config, MotorModel, PlantConfig, Vehicle};
use bytemuck::{Pod, Zeroable};

/// Steps per ITAE block: the running integral is summed per block and blocks
/// are summed, which keeps the f32 sum of 30,000 terms accurate to ~1e-6.
pub const ITAE_BLOCK: u32 = 1000;
/// Scale of the divergence penalty: a diverged flight costs
/// `PENALTY·(2 − k/N)` (k = step it diverged at), above every flight that
/// survives (a survivor whose cost reaches PENALTY counts as diverged at N).
pub const PENALTY: f32 = 1.0e30;
/// A flight handed a pruning threshold compares its running weighted ITAE
/// with it after every this many steps (and stops, `Pruned`, once it is
/// reached): often enough that a hopeless flight stops within 0.1 s of
/// flight time at the default 1 ms step, rarely enough that the check (a
/// dozen operations) costs nothing next to a step.
pub const PRUNE_EVERY: u32 = 100;

/// How a channel turns (e, ė, ∫e) into its command (docs/design.md §3). Stored in
/// [`FlightParams::mode`] as its `u32` code (the shader compares the codes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Mode {
    /// kp·e + ki·∫e + kd·ė (Table 4).
    Pid = 0,
    /// s·Gu·A(Ge·e, Gd·ė).
    Anfis = 1,
    /// s·Gu·A(Ge·e, Gd·ė) + ki·∫e.
    AnfisI = 2,
}

impl PartialEq<Mode> for u32 {
    fn eq(&self, m: &Mode) -> bool {
        *self == *m as u32
    }
}

crate::kernel::wgsl::wgsl_struct! {
    /// Per-scenario flight constants, declared here for both sides
    /// (`wgsl_struct!`: the shader's copy is generated). "Nominal" is what the controller believes (the
    /// config's `[plant]`); the payload changes only the simulated plant.
    #[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
    pub struct FlightParams {
        /// Gravitational acceleration, m/s² (default 9.81).
        pub g: f32,
        /// Nominal mass, kg: the controller's z feed-forward m·g (it never knows
        /// the payload). Default 0.65 (Table 3).
        pub mass_ctrl: f32,
        /// 1/m of the plant before the payload, 1/kg.
        pub inv_m: f32,
        /// 1/m after the payload is added, 1/kg.
        pub inv_m_pay: f32,
        /// 1/Jx, 1/Jy, 1/Jz before the payload, 1/(kg·m²) (Table 3: 7.5e-3,
        /// 7.5e-3, 1.3e-2 kg·m²).
        pub inv_jx: f32,
        /// 1/Jy before the payload, 1/(kg·m²).
        pub inv_jy: f32,
        /// 1/Jz before the payload, 1/(kg·m²).
        pub inv_jz: f32,
        /// 1/J after the payload (scaled with the mass when
        /// `payload.scale_inertia`), 1/(kg·m²).
        pub inv_jx_pay: f32,
        /// 1/Jy after the payload, 1/(kg·m²).
        pub inv_jy_pay: f32,
        /// 1/Jz after the payload, 1/(kg·m²).
        pub inv_jz_pay: f32,
        /// Gyroscopic coefficients (Jy−Jz)/Jx, (Jz−Jx)/Jy, (Jx−Jy)/Jz,
        /// dimensionless: unchanged by a uniform inertia scale.
        pub ax: f32,
        /// (Jz−Jx)/Jy, dimensionless.
        pub ay: f32,
        /// (Jx−Jy)/Jz, dimensionless.
        pub az: f32,
        /// True thrust coefficient k, N·s² (rotor thrust k·ω²; default 3.13e-5).
        pub k: f32,
        /// k·l, N·m·s² (l = arm length, default 0.23 m).
        pub kl: f32,
        /// Drag-torque coefficient d, N·m·s² (default 7.5e-7).
        pub d: f32,
        /// 1/(4k), 1/(2kl), 1/(4d) of the *nominal* plant: the controller's
        /// mixing inverse Ma⁻¹ (eq. 13–14).
        pub inv_4k: f32,
        /// 1/(2kl), 1/(N·m·s²).
        pub inv_2kl: f32,
        /// 1/(4d), 1/(N·m·s²).
        pub inv_4d: f32,
        /// ω_max², rad²/s² (default 400² : thrust/weight ≈ 3.1).
        pub omega_max_sq: f32,
        /// RK4 step, s (default 0.001), and dt/2, dt/6.
        pub dt: f32,
        /// dt/2, s (RK4's half step).
        pub half_dt: f32,
        /// dt/6, s (RK4's final weights).
        pub sixth_dt: f32,
        /// Steps in the flight: horizon/dt (default 30,000; at most 2²⁴).
        pub n_steps: u32,
        /// Time the payload is added, s; f32::MAX when there is none.
        pub t_payload: f32,
        /// 1 − dt/τ of the reference prefilter 1/(τs+1) (0 when there is none;
        /// default τ = 1 s).
        pub prefilter_keep: f32,
        /// N of the derivative filter kd·N·s/(s+N), rad/s (default 100; the
        /// filter state is updated as f + dt·ė).
        pub n_filter: f32,
        /// 1/τ_m of the motor lag, 1/s; 0 = instantaneous rotors (default).
        pub inv_motor_tau: f32,
        /// |φ|, |θ| must stay below this, rad (π/2 − envelope.tilt_margin).
        pub tilt_bound: f32,
        /// |x − x_r|, |y − y_r|, |z − z_r| bound, m (default 10).
        pub pos_bound: f32,
        /// |ψ − ψ_r| bound, rad (default 3.14).
        pub yaw_bound: f32,
        /// Hover speed of the true plant's rotors, √(m·g/(4k)), rad/s: where
        /// they start with motor lag.
        pub omega_hover: f32,
        /// Per reference axis x, y, z, ψ (m or rad): offset, step, step_at (s),
        /// ramp (per s), ramp_at (s), amplitude, omega (rad/s), phase (rad), then
        /// 2·amplitude·sin(omega·dt/2) (the sine's exact increment over one step
        /// is that times cos(omega·t_mid + phase)), 3 pads.
        pub reference: [[f32; 12]; 4],
        /// Start x, y, z (m) and ψ (rad), hovering at rest.
        pub initial: [f32; 4],
        /// Per channel x, y, z, φ, θ, ψ: kp, ki, kd (Table 4), pad.
        pub pid: [[f32; 4]; 6],
        /// ITAE weight per channel (eq. 23; default 1, 1, 1, 0, 0, 1), then 2 pads.
        pub weights: [f32; 8],
        /// [`Mode`] code per channel, then 2 pads.
        pub mode: [u32; 8],
        /// Per family xy, z, att, yaw: see `anfis_layout`.
        pub anfis: [AnfisBlock; 4],
        /// Start φ, θ (rad), vx, vy, vz (m/s), p, q, r (rad/s).
        pub initial_motion: [f32; 8],
        /// Translational drag c_d, N·s/m: m·v̇ += c_d·(w − v) (default 0).
        pub drag_translational: f32,
        /// 1 when drag or wind is on (the kernel then adds the air terms), else 0.
        pub air: u32,
        /// Seed of the sensor noise (32 bits: the kernel hashes u32s).
        pub noise_seed: u32,
        /// 1 when any sensor noise σ is non-zero, else 0.
        pub noise: u32,
        /// Wind, m/s per earth axis x, y, z (`[WIND_*]` rows, each x, y, z, pad):
        /// the mean w₀; the gust's amplitude·direction A·n̂; the gust's start t_g
        /// (s), length L (s) and 2π/L (rad/s); then three (a, Ω, φ) sines per
        /// axis, row `WIND_SINES + 3·axis + k` holding a (m/s), Ω (rad/s), φ (rad).
        pub wind: [[f32; 4]; 12],
        /// Sensor noise σ per `noise::NOISE_CHANNELS` (m, rad, m/s), then a pad.
        pub noise_sigma: [f32; 8],
        /// 1 when the flight takes the airframe path (docs/design.md §19: any
        /// rotor layout, the firmware's motor command, the rotors' up/down
        /// lag, loops at their own rates), 0 on the paper's plant. The
        /// fields below are read on that path only (zeros otherwise).
        pub airframe: u32,
        /// `config::MotorModel` code: 0 ω², 1 linear thrust command, 2 normalised.
        pub motor_model: u32,
        /// Period of the cascade's position and attitude loops, base ticks
        /// (a loop runs on ticks k with k mod period = 0).
        pub every_pos: u32,
        pub every_att: u32,
        /// The loops' own steps, period·dt, s.
        pub dt_pos: f32,
        pub dt_att: f32,
        /// The firmware's command per newton of demanded rotor thrust
        /// (1/k; 65535/THRUST_MAX; 1/CT).
        pub command_per_newton: f32,
        /// The top command: ω_max² (rad²/s²), 65535, or 1.
        pub command_max: f32,
        /// Thrust-curve inverse u = (√((1 − f)² + 4f·t) − (1 − f))/(2f):
        /// 1 − f, (1 − f)², 4f and 1/(2f) (all 0 for f = 0: u = t).
        pub curve_a: f32,
        pub curve_a2: f32,
        pub curve_4f: f32,
        pub curve_inv_2f: f32,
        /// ESC range: rotor speed at u = 0 and its span to u = 1, rad/s.
        pub rotor_min: f32,
        pub rotor_span: f32,
        /// True thrust per rotor output: k (thrust k·ω²) or N per command.
        pub thrust_gain: f32,
        /// Share of the way to its target a rotor moves in one step,
        /// 1 − e^(−dt/τ), speeding up and slowing down (1 with no lag).
        pub lag_up: f32,
        pub lag_down: f32,
        /// 1 when thrust is gain·r² (ω models), 0 when gain·r (linear command).
        pub thrust_square: u32,
        /// Two pads.
        pub pad_airframe: [u32; 2],
        /// The firmware's allocation inverse, one row per rotor: its thrust
        /// demand (N) from T (N), τφ, τθ, τψ (N·m).
        pub mix: [[f32; 4]; 4],
        /// The true allocation, rows T, τφ, τθ, τψ, one column per rotor.
        pub effect: [[f32; 4]; 4],
        /// Rotor outputs at which the true vehicle hovers: where they start.
        pub rotor_hover: [f32; 4],
        /// The cascade the step flies: [`PAPER`], [`CRAZYFLIE`] or [`PX4`]
        /// (`config::Cascade`), uniform over a scenario.
        pub cascade: u32,
        /// Period of PX4's rate loop, base ticks (the third of its loops).
        pub every_rate: u32,
        /// Where the setpoints enter ([`POSITION`], [`VELOCITY`],
        /// [`ATTITUDE`], [`RATE`]: `config::Level`); below `POSITION` the
        /// position is flown absolutely (its reference rows are setpoints).
        pub level: u32,
        pub pad_cascade: u32,
        /// The Crazyflie cascade's block (docs/design.md §20; zeros on the
        /// paper's): per PID in `config::crazyflie::PIDS` order kp, ki, kd,
        /// kff in the firmware's units; row 12 thrustBase, thrustMin,
        /// idleThrust (16-bit thrust unit), pad. A particle of the
        /// `crazyflie` space brings its own (`ParticleController::firmware`).
        pub firmware: [[f32; 4]; 13],
        /// Per PID: its integral limit, its output limit (0: none), 1 when
        /// its D is low-passed (else 0), pad.
        pub firmware_limits: [[f32; 4]; 12],
        /// The D low-pass (lpf2p) of each of the six position and velocity
        /// PIDs: b0, b1, a1, a2 (b2 = b0).
        pub firmware_lpf: [[f32; 4]; 6],
        /// rLimit, pLimit (degrees), and the PIDs' 1/dt of the position and
        /// attitude loops, 1/s.
        pub firmware_misc: [f32; 4],
        /// σ of what only a firmware cascade measures (`NoiseSigma::motion`):
        /// vx, vy (m/s), p, q, r (rad/s), 3 pads; read when `noise` is 1.
        pub noise_motion: [f32; 8],
        /// The rate disturbance (`[impulse]`): τx, τy, τz (N·m, body), its
        /// start and end (s), 3 pads; read when `impulse_on` is 1.
        pub impulse: [f32; 8],
        /// The cost penalties (`[cost.penalties]`), per reference axis x,
        /// y, z, ψ: the sign of its step (−1, 0 or 1; 0: no overshoot to
        /// count), its allowance overshoot_limit·|step| (m or rad; also
        /// the oscillation band), and where its signed progress
        /// sign·(measured − setpoint) has covered 10 % and 90 % of the
        /// step: −0.9·|step|, −0.1·|step| (the step's time is the axis's
        /// `reference` row's).
        pub overshoot: [[f32; 4]; 4],
        /// The overshoot weight (per m or rad), the saturation and tilt
        /// weights times dt (per step), the tilt limit (rad).
        pub penalty: [f32; 4],
        /// The rise-time weight (per s), the oscillation weight (per
        /// swing), 2 pads; both 0 leave the cost as it was without them.
        pub penalty_step: [f32; 4],
        /// 1 when an impulse torque acts, else 0.
        pub impulse_on: u32,
        /// 1 when any penalty weight is non-zero, else 0 (a firmware cascade).
        pub penalties: u32,
        pub pad_penalty: [u32; 2],
        /// PX4's cascade's constants (`kernel::px4_layout`'s rows: limits,
        /// filters, the reference model, the allocation; zeros on the
        /// other cascades). Its gains are the `firmware` block's first
        /// cells (`config::px4::PARAMS` order).
        pub px4: [[f32; 4]; 20],
    }
}

/// [`FlightParams::level`] codes (`config::Level::code`).
pub const POSITION: u32 = 0;
pub const VELOCITY: u32 = 1;
pub const ATTITUDE: u32 = 2;
pub const RATE: u32 = 3;

/// [`FlightParams::cascade`] codes.
pub const PAPER: u32 = 0;
pub const CRAZYFLIE: u32 = 1;
pub const PX4: u32 = 2;

/// Rows of [`FlightParams::wind`].
pub const WIND_MEAN: usize = 0;
pub const WIND_GUST: usize = 1;
pub const WIND_GUST_TIMING: usize = 2;
pub const WIND_SINES: usize = 3;

const _: () = assert!(
    std::mem::size_of::<FlightParams>()
        == 4 * (32
            + 48
            + 4
            + 24
            + 8
            + 8
            + 160
            + 8
            + 4
            + 48
            + 8
            + 20
            + 16
            + 16
            + 4
            + 4
            + 52
            + 48
            + 24
            + 4
            + 8
            + 8
            + 16
            + 4
            + 4
            + 4
            + 80)
);

/// Per-particle scaling gains: (Ge, Gd, Gu) for families xy, z, att, yaw
/// (dimensionless; the paper tunes them in [0.1, 5]).
pub type Gains = [f32; 12];
/// Unit scaling: the unscaled ANFIS and ANFIS+I.
pub const UNIT_GAINS: Gains = [1.0; 12];

/// One reference axis in kernel layout (see [`FlightParams::reference`]).
fn axis_block(a: &AxisReference, dt: f64) -> [f32; 12] {
    let inc = 2.0 * a.amplitude * (a.omega * dt / 2.0).sin();
    [
        a.offset,
        a.step,
        a.step_at,
        a.ramp,
        a.ramp_at,
        a.amplitude,
        a.omega,
        a.phase,
        inc,
        0.0,
        0.0,
        0.0,
    ]
    .map(|v| v as f32)
}

/// The wind in kernel layout (see [`FlightParams::wind`]).
fn wind_rows(w: &crate::config::WindConfig) -> [[f32; 4]; 12] {
    let mut rows = [[0.0f64; 4]; 12];
    rows[WIND_MEAN][..3].copy_from_slice(&w.mean);
    let n = w.gust_direction;
    let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    for i in 0..3 {
        rows[WIND_GUST][i] = if norm > 0.0 {
            w.gust_amplitude * n[i] / norm
        } else {
            0.0
        };
    }
    rows[WIND_GUST_TIMING][..3].copy_from_slice(&[
        w.gust_start,
        w.gust_length,
        2.0 * std::f64::consts::PI / w.gust_length,
    ]);
    let mut used = [0usize; 3];
    for s in &w.sines {
        let axis = s.axis.index();
        rows[WIND_SINES + 3 * axis + used[axis]][..3].copy_from_slice(&[
            s.amplitude,
            s.omega,
            s.phase,
        ]);
        used[axis] += 1;
    }
    rows.map(|r| r.map(|v| v as f32))
}

impl FlightParams {
    /// Builds the constants of a flight from the config, with every channel in `mode`
    /// and the four family ANFIS in kernel layout (zeros when none is used).
    pub fn new(cfg: &Config, modes: [Mode; 6], anfis: [AnfisBlock; 4]) -> FlightParams {
        match cfg.paper_plant() {
            Some(nominal) => FlightParams::paper_path(cfg, &nominal, modes, anfis),
            None => FlightParams::airframe_path(cfg, modes, anfis),
        }
    }

    /// The paper's plant (`[plant]`, or an airframe of exactly its form).
    fn paper_path(
        cfg: &Config,
        nominal: &PlantConfig,
        modes: [Mode; 6],
        anfis: [AnfisBlock; 4],
    ) -> FlightParams {
        // The controller's side (feed-forward, mixing inverse) is nominal;
        // the rigid body and rotors are the true plant.
        let p = &nominal.true_plant(&cfg.truth);
        let pay = 1.0 + cfg.payload.delta;
        let jpay = if cfg.payload.scale_inertia { pay } else { 1.0 };
        let dt = cfg.sim.dt;
        let r = &cfg.reference;
        let pid = cfg
            .pid
            .channels()
            .map(|g| [g.kp as f32, g.ki as f32, g.kd as f32, 0.0]);
        let w = cfg.cost.weights.as_array();
        let mut weights = [0.0f32; 8];
        let mut mode = [0u32; 8];
        for c in 0..6 {
            weights[c] = w[c] as f32;
            mode[c] = modes[c] as u32;
        }
        FlightParams {
            g: p.g as f32,
            mass_ctrl: nominal.mass as f32,
            inv_m: (1.0 / p.mass) as f32,
            inv_m_pay: (1.0 / (p.mass * pay)) as f32,
            inv_jx: (1.0 / p.jx) as f32,
            inv_jy: (1.0 / p.jy) as f32,
            inv_jz: (1.0 / p.jz) as f32,
            inv_jx_pay: (1.0 / (p.jx * jpay)) as f32,
            inv_jy_pay: (1.0 / (p.jy * jpay)) as f32,
            inv_jz_pay: (1.0 / (p.jz * jpay)) as f32,
            ax: ((p.jy - p.jz) / p.jx) as f32,
            ay: ((p.jz - p.jx) / p.jy) as f32,
            az: ((p.jx - p.jy) / p.jz) as f32,
            k: p.thrust_coeff as f32,
            kl: (p.thrust_coeff * p.arm_length) as f32,
            d: p.drag_coeff as f32,
            inv_4k: (1.0 / (4.0 * nominal.thrust_coeff)) as f32,
            inv_2kl: (1.0 / (2.0 * nominal.thrust_coeff * nominal.arm_length)) as f32,
            inv_4d: (1.0 / (4.0 * nominal.drag_coeff)) as f32,
            omega_max_sq: (p.omega_max * p.omega_max) as f32,
            dt: dt as f32,
            half_dt: (0.5 * dt) as f32,
            sixth_dt: (dt / 6.0) as f32,
            n_steps: cfg.steps(),
            t_payload: if cfg.payload.delta == 0.0 {
                f32::MAX
            } else {
                cfg.payload.at as f32
            },
            prefilter_keep: if r.prefilter_tau > 0.0 {
                (1.0 - (dt / r.prefilter_tau).min(1.0)) as f32
            } else {
                0.0
            },
            n_filter: cfg.pid.derivative_filter as f32,
            inv_motor_tau: if p.motor_tau > 0.0 {
                (1.0 / p.motor_tau) as f32
            } else {
                0.0
            },
            tilt_bound: (std::f64::consts::FRAC_PI_2 - cfg.envelope.tilt_margin) as f32,
            pos_bound: cfg.envelope.max_position_error as f32,
            yaw_bound: cfg.envelope.max_yaw_error as f32,
            omega_hover: (p.mass * p.g / (4.0 * p.thrust_coeff)).sqrt() as f32,
            reference: r.axes().map(|a| axis_block(a, dt)),
            initial: r.initial.map(|v| v as f32),
            pid,
            weights,
            mode,
            anfis,
            drag_translational: p.drag_coeff_translational as f32,
            air: (p.drag_coeff_translational != 0.0 || !cfg.wind.is_calm()) as u32,
            noise_seed: cfg.noise.seed as u32,
            noise: cfg
                .noise
                .sigma
                .as_array()
                .iter()
                .chain(cfg.noise.sigma.motion().iter())
                .any(|s| *s != 0.0) as u32,
            wind: wind_rows(&cfg.wind),
            noise_sigma: {
                let mut s = [0.0f32; 8];
                for (d, v) in s.iter_mut().zip(cfg.noise.sigma.as_array()) {
                    *d = v as f32;
                }
                s
            },
            initial_motion: [
                r.initial_attitude[0],
                r.initial_attitude[1],
                r.initial_velocity[0],
                r.initial_velocity[1],
                r.initial_velocity[2],
                r.initial_body_rates[0],
                r.initial_body_rates[1],
                r.initial_body_rates[2],
            ]
            .map(|v| v as f32),
            ..FlightParams::zeroed()
        }
        .with_disturbances(cfg)
    }

    /// The impulse, the firmware-measured noise and the cost penalties
    /// (each all zeros when off, as the paper's flights have them).
    fn with_disturbances(mut self, cfg: &Config) -> FlightParams {
        let f = |x: f64| x as f32;
        for (d, v) in self.noise_motion.iter_mut().zip(cfg.noise.sigma.motion()) {
            *d = f(v);
        }
        let imp = &cfg.impulse;
        if imp.is_on() {
            self.impulse_on = 1;
            self.impulse = [
                f(imp.torque[0]),
                f(imp.torque[1]),
                f(imp.torque[2]),
                f(imp.at),
                f(imp.at + imp.length),
                0.0,
                0.0,
                0.0,
            ];
        }
        let p = &cfg.cost.penalties;
        if !p.is_off() {
            self.penalties = 1;
            for (row, a) in self.overshoot.iter_mut().zip(cfg.reference.axes()) {
                let sign = if a.step > 0.0 {
                    1.0
                } else if a.step < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                *row = [
                    sign,
                    f(p.overshoot_limit * a.step.abs()),
                    f(-0.9 * a.step.abs()),
                    f(-0.1 * a.step.abs()),
                ];
            }
            self.penalty_step = [f(p.rise_time), f(p.oscillation), 0.0, 0.0];
            let dt = cfg.sim.dt;
            self.penalty = [
                f(p.overshoot),
                f(p.saturation * dt),
                f(p.tilt * dt),
                f(p.tilt_limit),
            ];
        }
        self
    }

    /// The airframe path: the scenario's flight as on the paper's path,
    /// the vehicle's mass and inertia in place of the paper's, its
    /// actuation and loop rates in the airframe fields.
    fn airframe_path(cfg: &Config, modes: [Mode; 6], anfis: [AnfisBlock; 4]) -> FlightParams {
        let v = cfg.vehicle();
        let dt = cfg.sim.dt;
        let pay = 1.0 + cfg.payload.delta;
        let jpay = if cfg.payload.scale_inertia { pay } else { 1.0 };
        let [jx, jy, jz] = v.inertia;
        let fp = FlightParams::paper_path(cfg, &cfg.plant, modes, anfis);
        let f = |x: f64| x as f32;
        let every = cfg.controller.every(dt);
        let fac = v.thrust_curve;
        let (curve_a, curve_a2, curve_4f, curve_inv_2f) = if fac > 0.0 {
            (
                1.0 - fac,
                (1.0 - fac) * (1.0 - fac),
                4.0 * fac,
                1.0 / (2.0 * fac),
            )
        } else {
            (0.0, 0.0, 0.0, 0.0)
        };
        let mix = v.mix();
        let effect = v.effect();
        FlightParams {
            mass_ctrl: f(v.nominal_mass),
            inv_m: f(1.0 / v.mass),
            inv_m_pay: f(1.0 / (v.mass * pay)),
            inv_jx: f(1.0 / jx),
            inv_jy: f(1.0 / jy),
            inv_jz: f(1.0 / jz),
            inv_jx_pay: f(1.0 / (jx * jpay)),
            inv_jy_pay: f(1.0 / (jy * jpay)),
            inv_jz_pay: f(1.0 / (jz * jpay)),
            ax: f((jy - jz) / jx),
            ay: f((jz - jx) / jy),
            az: f((jx - jy) / jz),
            // The paper path's actuation is not read on this one.
            k: 0.0,
            kl: 0.0,
            d: 0.0,
            inv_4k: 0.0,
            inv_2kl: 0.0,
            inv_4d: 0.0,
            omega_max_sq: 0.0,
            inv_motor_tau: 0.0,
            omega_hover: 0.0,
            airframe: 1,
            motor_model: v.model as u32,
            every_pos: every[0],
            every_att: every[1],
            dt_pos: f(every[0] as f64 * dt),
            dt_att: f(every[1] as f64 * dt),
            command_per_newton: f(v.command_per_newton),
            command_max: f(v.command_max),
            curve_a: f(curve_a),
            curve_a2: f(curve_a2),
            curve_4f: f(curve_4f),
            curve_inv_2f: f(curve_inv_2f),
            rotor_min: f(v.rotor_min),
            rotor_span: f(v.rotor_span),
            thrust_gain: f(v.thrust_gain),
            lag_up: f(Vehicle::lag_share(v.tau_up, dt)),
            lag_down: f(Vehicle::lag_share(v.tau_down, dt)),
            thrust_square: (v.model != MotorModel::ThrustLinear) as u32,
            pad_airframe: [0; 2],
            mix: mix.map(|r| r.map(f)),
            effect: effect.map(|r| r.map(f)),
            rotor_hover: v.hover_rotors(cfg.plant.g).map(f),
            ..fp
        }
        .with_cascade(cfg)
    }

    /// The cascade's code and, for the Crazyflie's, its block from
    /// `[crazyflie]` (the paper's block stays as the config has it).
    fn with_cascade(mut self, cfg: &Config) -> FlightParams {
        if cfg.controller.cascade == Cascade::Px4 {
            let b = super::px4_layout::block(cfg);
            self.cascade = PX4;
            self.px4 = b.rows;
            self.firmware = b.firmware;
            self.every_rate = b.every_rate;
            self.level = cfg.reference.level.code();
            return self;
        }
        if cfg.controller.cascade != Cascade::Crazyflie {
            return self;
        }
        let cf = &cfg.crazyflie;
        let f = |x: f64| x as f32;
        self.cascade = CRAZYFLIE;
        for (i, pid) in PIDS.iter().enumerate() {
            self.firmware[i] = cf.gains(i).map(f);
            let i_limit = cf.get("build", pid.i_limit);
            self.firmware_limits[i] = [f(i_limit), f(cf.output_limit(i)), 0.0, 0.0];
            if let Some(cutoff) = pid.cutoff {
                let rate = 1.0 / (self.every_pos as f64 * cfg.sim.dt);
                self.firmware_limits[i][2] = 1.0;
                self.firmware_lpf[i] = lpf2p(rate, cf.get("build", cutoff)).map(f);
            }
        }
        self.firmware[12] = [
            f(cf.get("posCtlPid", "thrustBase")),
            f(cf.get("posCtlPid", "thrustMin")),
            f(cf.get("powerDist", "idleThrust")),
            0.0,
        ];
        self.firmware_misc = [
            f(cf.get("posCtlPid", "rLimit")),
            f(cf.get("posCtlPid", "pLimit")),
            f(1.0 / (self.every_pos as f64 * cfg.sim.dt)),
            f(1.0 / (self.every_att as f64 * cfg.sim.dt)),
        ];
        self
    }

    /// The paper's PID cascade on every channel.
    pub fn pid(cfg: &Config) -> FlightParams {
        FlightParams::new(cfg, [Mode::Pid; 6], [NO_ANFIS; 4])
    }
}
