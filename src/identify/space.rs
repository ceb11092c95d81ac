//! The airframe's parameters as a search space (docs/identify.md): a point
//! is a hypothesis about the vehicle, as factors on the base airframe and
//! absolute nuisance terms. Motion alone cannot separate everything: thrust
//! and mass enter as their ratio, so the mass is weighed and given (it is
//! not a dimension); yaw motion measures κ/Jz only, so Jz stays the base's
//! and κ is fitted; the motor lag and the input delay separate only under
//! excitation faster than the lag (doublets or chirps).

use crate::config::airframe::MotorCommand;
use crate::config::identify::IdentifyConfig;
use crate::config::{AirframeConfig, Config, TruthConfig};
use crate::kernel::params::FlightParams;
use crate::kernel::replay::ReplayHypothesis;
use anyhow::{bail, Result};

/// The dimensions, in order: name, unit of the point's coordinate, what it is.
pub const DIMENSIONS: [(&str, &str, &str); 10] = [
    ("thrust", "× base", "thrust per motor command"),
    ("jx", "× base", "roll inertia Jx"),
    ("jy", "× base", "pitch inertia Jy"),
    (
        "yaw_moment",
        "× base",
        "rotor drag torque per thrust κ (Jz held)",
    ),
    ("motor_tau", "× base", "motor time constants (up and down)"),
    ("drag", "1/s", "translational drag c_d/m"),
    ("delay", "s", "input delay"),
    ("bias_p", "rad/s", "gyro bias p"),
    ("bias_q", "rad/s", "gyro bias q"),
    ("bias_r", "rad/s", "gyro bias r"),
];

/// A decoded point.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    pub thrust: f64,
    pub jx: f64,
    pub jy: f64,
    pub yaw_moment: f64,
    pub motor_tau: f64,
    /// c_d/m, 1/s.
    pub drag: f64,
    /// Samples (whole and a fraction).
    pub delay: f64,
    pub bias: [f64; 3],
}

/// The space over one base airframe, mass and replay grid.
#[derive(Debug, Clone)]
pub struct IdSpace {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// The base config: the base airframe laid over the defaults.
    pub base: Config,
    pub airframe: AirframeConfig,
    /// The given mass, kg.
    pub mass: f64,
    /// The replay grid's step, s.
    pub dt: f64,
    pub max_delay: u32,
    /// The base airframe as a point (every factor 1, no drag, delay or
    /// bias), clamped into the bounds.
    pub x0: Vec<f64>,
}

impl IdSpace {
    pub fn new(base: &Config, cfg: &IdentifyConfig, dt: f64) -> Result<IdSpace> {
        let Some(airframe) = base.airframe.clone() else {
            bail!("identify needs an airframe with the firmware's motor commands: name one with --airframe (e.g. crazyflie21, x500, or a file)");
        };
        if base.paper_plant().is_some() {
            bail!(
                "identify flies the airframe path; airframe {} is the paper's plant at one rate, whose motors have no logged command",
                airframe.name
            );
        }
        let b = &cfg.bounds;
        let bias = b.gyro_bias;
        let lo = vec![
            b.thrust[0],
            b.inertia[0],
            b.inertia[0],
            b.yaw_moment[0],
            b.motor_tau[0],
            b.drag[0],
            b.delay[0],
            -bias,
            -bias,
            -bias,
        ];
        let hi = vec![
            b.thrust[1],
            b.inertia[1],
            b.inertia[1],
            b.yaw_moment[1],
            b.motor_tau[1],
            b.drag[1],
            b.delay[1],
            bias,
            bias,
            bias,
        ];
        let unit: [f64; 10] = [1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let x0 = (0..10).map(|i| unit[i].clamp(lo[i], hi[i])).collect();
        // Replays fly in calm air without a payload.
        let mut base = base.clone();
        let defaults = Config::default();
        base.wind = defaults.wind;
        base.impulse = defaults.impulse;
        base.payload.delta = 0.0;
        Ok(IdSpace {
            lo,
            hi,
            base,
            mass: cfg.mass.unwrap_or(airframe.mass),
            airframe,
            dt,
            max_delay: (b.delay[1] / dt).ceil() as u32,
            x0,
        })
    }

    pub fn decode(&self, x: &[f64]) -> Hypothesis {
        Hypothesis {
            thrust: x[0],
            jx: x[1],
            jy: x[2],
            yaw_moment: x[3],
            motor_tau: x[4],
            drag: x[5],
            delay: (x[6] / self.dt).clamp(0.0, self.max_delay as f64),
            bias: [x[7], x[8], x[9]],
        }
    }

    /// The config a hypothesis flies: the base with its factors as
    /// `[truth]`, its drag, the given mass, the replay grid's step, calm
    /// air and no payload.
    pub fn config(&self, h: &Hypothesis, mass: f64) -> Config {
        let mut cfg = self.base.clone();
        cfg.truth = TruthConfig {
            mass_scale: mass / self.airframe.mass,
            inertia_scale: [h.jx, h.jy, 1.0],
            thrust_coeff_scale: h.thrust,
            drag_coeff_scale: h.yaw_moment,
            arm_length_scale: 1.0,
            motor_tau_scale: h.motor_tau,
        };
        cfg.plant.drag_coeff_translational = h.drag * mass;
        cfg.sim.dt = self.dt;
        cfg
    }

    /// The kernel's view of a hypothesis.
    pub fn kernel(
        &self,
        h: &Hypothesis,
        mass: f64,
        inv_scale: [f32; 3],
    ) -> (FlightParams, ReplayHypothesis) {
        let fp = FlightParams::pid(&self.config(h, mass));
        let hyp = ReplayHypothesis {
            delay: h.delay.floor() as u32,
            delay_frac: (h.delay - h.delay.floor()) as f32,
            pad: [0; 2],
            bias: [h.bias[0] as f32, h.bias[1] as f32, h.bias[2] as f32, 0.0],
            inv_scale: [inv_scale[0], inv_scale[1], inv_scale[2], 0.0],
        };
        (fp, hyp)
    }

    /// The identified airframe: the base with the factors and the given
    /// mass written into its numbers (the firmware's view, `nominal`, kept).
    pub fn airframe_of(&self, h: &Hypothesis) -> AirframeConfig {
        let mut a = self.airframe.clone();
        let fixed_nominal = a.nominal.mass.is_none();
        if fixed_nominal {
            // The firmware keeps believing the mass it was set up with.
            a.nominal.mass = Some(a.mass);
        }
        a.name = format!("{} (identified)", a.name);
        a.mass = self.mass;
        a.inertia = [a.inertia[0] * h.jx, a.inertia[1] * h.jy, a.inertia[2]];
        a.yaw_moment *= h.yaw_moment;
        if a.nominal.yaw_moment.is_none() {
            a.nominal.yaw_moment = Some(self.airframe.yaw_moment);
        }
        let m = &mut a.motor;
        match m.command {
            MotorCommand::ThrustLinear => {
                let t = m.thrust_max.unwrap_or(0.0);
                if a.nominal.thrust_max.is_none() {
                    a.nominal.thrust_max = Some(t);
                }
                m.thrust_max = Some(t * h.thrust);
            }
            MotorCommand::OmegaSquared => {
                let k = m.thrust_coeff.unwrap_or(0.0);
                if a.nominal.thrust_coeff.is_none() {
                    a.nominal.thrust_coeff = Some(k);
                }
                m.thrust_coeff = Some(k * h.thrust);
            }
            MotorCommand::Normalised => {
                let k = m.thrust_coeff.unwrap_or(0.0);
                if a.nominal.thrust_max.is_none() {
                    let top = m.rotor_max.unwrap_or(0.0);
                    a.nominal.thrust_max = Some(k * top * top);
                }
                m.thrust_coeff = Some(k * h.thrust);
            }
        }
        m.tau_up *= h.motor_tau;
        m.tau_down *= h.motor_tau;
        a
    }
}
