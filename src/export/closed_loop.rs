//! The deployable controller flown in closed loop on the f64 plant
//! (`model::plant_f64`, the independent ground truth), whatever implements
//! it: [`super::Onboard`] in Rust, or the exported C through a pipe (the
//! tests). Sensor noise uses the kernel's generator and the config's σ and
//! seed, so a flight here sees the samples a kernel flight sees.

use super::onboard::Command;
use crate::config::Config;
use crate::kernel::noise::irwin_hall;
use crate::model::cascade_f64::{impulse64, initial_state64, reference64, wind64, Plants64};
use anyhow::Result;
use nalgebra::Vector4;

/// One step as the controller saw it and answered.
#[derive(Debug, Clone, Copy)]
pub struct Exchange {
    pub meas: [f32; 12],
    pub reference: [f32; 4],
    pub dt: f32,
    pub out: Command,
}

/// A closed-loop flight.
#[derive(Debug, Clone)]
pub struct LoopFlight {
    /// ITAE of x, y, z (s²·m) and ψ (s²·rad) against the raw reference
    /// (left rule, as the kernel's; φ and θ have only the controller's
    /// internal commands as references, which the loop does not see).
    pub itae: [f64; 4],
    /// Every step's exchange.
    pub steps: Vec<Exchange>,
}

/// The controller's side of the loop: measured state, raw reference, dt → command.
pub type Step<'a> = dyn FnMut(&[f32; 12], &[f32; 4], f32) -> Result<Command> + 'a;

/// Flies `cfg`'s scenario (true plant, payload, wind, sensor noise, motor
/// lag) for its whole horizon under `controller`.
pub fn fly(cfg: &Config, controller: &mut Step) -> Result<LoopFlight> {
    let plants = Plants64::of(cfg);
    let dt = cfg.sim.dt;
    let n = cfg.steps();
    let sigma = cfg.noise.sigma.as_array();
    let seed = cfg.noise.seed as u32;
    let refs = cfg.reference.axes();
    let mut s = initial_state64(cfg);
    let mut rotor = Vector4::from_element(plants.unloaded.hover_speed());
    let mut itae = [0.0f64; 4];
    let mut steps = Vec::with_capacity(n as usize);
    for k in 0..n {
        let t = k as f64 * dt;
        let a = s.to_array();
        let raw: [f64; 4] = std::array::from_fn(|i| reference64(refs[i], t));
        let mut meas: [f32; 12] = a.map(|v| v as f32);
        for (ch, at) in [0, 1, 2, 3, 4, 5, 8].into_iter().enumerate() {
            if sigma[ch] != 0.0 {
                meas[at] = (a[at] + sigma[ch] * irwin_hall(seed, k, ch as u32) as f64) as f32;
            }
        }
        let reference = raw.map(|v| v as f32);
        let out = controller(&meas, &reference, dt as f32)?;
        steps.push(Exchange {
            meas,
            reference,
            dt: dt as f32,
            out,
        });
        let plant = plants.at(cfg, t);
        let wind = wind64(&cfg.wind, t);
        let w_cmd = Vector4::from(out.omega.map(|w| w as f64));
        let kick = impulse64(cfg, t);
        if plant.motor_tau > 0.0 {
            (s, rotor) = plant.rk4_lag(&s, &rotor, &w_cmd, &wind, &kick, dt);
        } else {
            s = plant.rk4(
                &s,
                &(plant.ma * w_cmd.component_mul(&w_cmd) + kick),
                &wind,
                dt,
            );
        }
        for (i, at) in [0, 1, 2, 5].into_iter().enumerate() {
            itae[i] += t * dt * (raw[i] - a[at]).abs();
        }
    }
    Ok(LoopFlight { itae, steps })
}
