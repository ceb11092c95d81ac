//! The tuned controller on its own, as firmware runs it: the paper's
//! cascade (docs/design.md §2–3) in absolute coordinates, one f32 step per call.
//! Input: the measured state (x, y, z in m; φ, θ, ψ in rad; vx, vy, vz in
//! m/s; p, q, r in rad/s — the kernel's state order), the raw reference
//! x, y, z (m), ψ (rad), and the step dt (s). Output: U = (T in N; τφ, τθ,
//! τψ in N·m) as commanded, and the four rotor-speed commands ω₁…ω₄ (rad/s)
//! after the ω² clamp.
//!
//! The control law is the kernel's own (`kernel::flight::channel_command`,
//! `omega_sq_demand`, `fmath::sqrt`); the kernel flies in error coordinates
//! (the state relative to the reference), this flies the absolute state, so
//! a flight with it matches the tuned flight's ITAE closely, not bit for bit
//! (see `closed_loop`). The exported C (`c_source`) is written to compute
//! exactly what this computes, and is tested to.

use super::layout::*;
use crate::kernel::anfis_layout::NO_ANFIS;
use crate::kernel::flight::{channel_command, omega_sq_demand};
use crate::kernel::fmath::{o, sqrt};
use crate::kernel::params::{FlightParams, Gains, Mode};
use anyhow::{bail, Result};
use bytemuck::Zeroable;

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// T (N), τφ, τθ, τψ (N·m) as the cascade commands them.
    pub u: [f32; 4],
    /// ω₁ … ω₄ (rad/s): √ of Ma⁻¹U clamped to [0, ω_max²].
    pub omega: [f32; 4],
}

/// A controller's parameter block (layout in [`super::layout`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Params(pub [f32; PARAMS_LEN]);

impl Params {
    /// The controller a flight with `fp` and scaling gains `g` flies: its
    /// modes, PID gains, ANFIS and scaling, the derivative filter, the
    /// nominal plant's feed-forward and mixing. `prefilter_tau` (s) is the
    /// config's (`fp` holds it only as 1 − dt/τ for the kernel's dt).
    pub fn from_flight(fp: &FlightParams, g: &Gains, prefilter_tau: f32) -> Params {
        let mut p = [0.0f32; PARAMS_LEN];
        for ch in 0..6 {
            p[MODE + ch] = fp.mode[ch] as f32;
            p[PID + 3 * ch..PID + 3 * ch + 3].copy_from_slice(&fp.pid[ch][..3]);
        }
        p[SCALING..SCALING + 12].copy_from_slice(g);
        for f in 0..4 {
            let at = ANFIS + f * ANFIS_LEN;
            p[at..at + ANFIS_LEN].copy_from_slice(&fp.anfis[f][..ANFIS_LEN]);
        }
        p[N_FILTER] = fp.n_filter;
        p[PREFILTER_TAU] = prefilter_tau;
        p[MASS] = fp.mass_ctrl;
        p[GRAVITY] = fp.g;
        p[INV_4K] = fp.inv_4k;
        p[INV_2KL] = fp.inv_2kl;
        p[INV_4D] = fp.inv_4d;
        p[OMEGA_MAX_SQ] = fp.omega_max_sq;
        Params(p)
    }

    /// Checks what `qt_load` checks: finite numbers, known modes, a
    /// non-negative τ and ω_max², positive N and m.
    pub fn check(&self) -> Result<()> {
        let p = &self.0;
        if let Some(i) = p.iter().position(|v| !v.is_finite()) {
            bail!("controller parameter {i} is not finite ({})", p[i]);
        }
        for ch in 0..6 {
            if ![0.0, 1.0, 2.0].contains(&p[MODE + ch]) {
                bail!(
                    "controller mode of channel {ch} is {} (0 PID, 1 ANFIS, 2 ANFIS+I)",
                    p[MODE + ch]
                );
            }
        }
        if p[PREFILTER_TAU] < 0.0 || p[OMEGA_MAX_SQ] < 0.0 || p[N_FILTER] <= 0.0 || p[MASS] <= 0.0 {
            bail!("controller parameters out of range: prefilter τ and ω_max² must be ≥ 0, N and m > 0");
        }
        Ok(())
    }

    /// The kernel's view of these parameters (only the controller's fields
    /// are set): what `channel_command` reads.
    fn flight(&self) -> (FlightParams, Gains) {
        let p = &self.0;
        let mut fp = FlightParams::zeroed();
        for ch in 0..6 {
            fp.mode[ch] = match p[MODE + ch] {
                0.0 => Mode::Pid as u32,
                1.0 => Mode::Anfis as u32,
                _ => Mode::AnfisI as u32,
            };
            fp.pid[ch] = [
                p[PID + 3 * ch],
                p[PID + 3 * ch + 1],
                p[PID + 3 * ch + 2],
                0.0,
            ];
        }
        for f in 0..4 {
            let mut block = NO_ANFIS;
            let at = ANFIS + f * ANFIS_LEN;
            block[..ANFIS_LEN].copy_from_slice(&p[at..at + ANFIS_LEN]);
            fp.anfis[f] = block;
        }
        fp.n_filter = p[N_FILTER];
        fp.mass_ctrl = p[MASS];
        fp.g = p[GRAVITY];
        fp.inv_4k = p[INV_4K];
        fp.inv_2kl = p[INV_2KL];
        fp.inv_4d = p[INV_4D];
        fp.omega_max_sq = p[OMEGA_MAX_SQ];
        let g: Gains = std::array::from_fn(|i| p[SCALING + i]);
        (fp, g)
    }
}

/// The controller with its state (prefilters, derivative filters, integrals).
#[derive(Debug, Clone)]
pub struct Onboard {
    fp: FlightParams,
    gains: Gains,
    prefilter_tau: f32,
    state: [f32; STATE_LEN],
}

impl Onboard {
    /// A controller at rest (`qt_init`): the first step sets the prefilters
    /// to the measured x, y, z, ψ, as the kernel's flight starts them.
    pub fn new(params: &Params) -> Result<Onboard> {
        params.check()?;
        let (fp, gains) = params.flight();
        Ok(Onboard {
            fp,
            gains,
            prefilter_tau: params.0[PREFILTER_TAU],
            state: [0.0; STATE_LEN],
        })
    }

    /// The state vector (`qt_state.v`).
    pub fn state(&self) -> &[f32; STATE_LEN] {
        &self.state
    }

    /// One control step (`qt_step`). Every operation is f32 and in the
    /// order the C export performs it.
    pub fn step(&mut self, meas: &[f32; 12], reference: &[f32; 4], dt: f32) -> Command {
        let (fp, g, s) = (&self.fp, &self.gains, &mut self.state);
        if s[S_STARTED] == 0.0 {
            s[S_REF] = meas[0];
            s[S_REF + 1] = meas[1];
            s[S_REF + 2] = meas[2];
            s[S_REF + 3] = meas[5];
            s[S_STARTED] = 1.0;
        }
        // The prefilter 1/(τs + 1), forward Euler as the kernel's: r_f ← r + (1 − dt/τ)(r_f − r).
        let tau = self.prefilter_tau;
        let keep = if tau > 0.0 {
            let a = dt / tau;
            1.0 - if a < 1.0 { a } else { 1.0 }
        } else {
            0.0
        };
        for i in 0..4 {
            s[S_REF + i] = reference[i] + keep * (s[S_REF + i] - reference[i]);
        }
        let n = fp.n_filter;
        let mut e = [0.0f32; 6];
        let mut de = [0.0f32; 6];
        let mut cmd = |ch: usize, err: f32, d: Option<f32>, s: &[f32; STATE_LEN]| {
            e[ch] = err;
            de[ch] = d.unwrap_or(n * (err - s[S_FILT + ch]));
            channel_command(fp, g, ch, err, de[ch], s[S_INTEG + ch])
        };
        let theta_d = cmd(0, s[S_REF] - meas[0], None, s);
        let phi_d = cmd(1, s[S_REF + 1] - meas[1], None, s);
        let uz = cmd(2, s[S_REF + 2] - meas[2], Some(-meas[8]), s);
        let tau_phi = cmd(3, phi_d - meas[3], None, s);
        let tau_theta = cmd(4, theta_d - meas[4], None, s);
        let tau_psi = cmd(5, s[S_REF + 3] - meas[5], None, s);
        let thrust = o(fp.mass_ctrl * fp.g) + uz;
        let top = fp.omega_max_sq;
        // The clamp by comparisons (NaN → 0, −0 → +0): defined the same in C.
        let omega = omega_sq_demand(fp, thrust, tau_phi, tau_theta, tau_psi).map(|w| {
            let w = if w > 0.0 { w } else { 0.0 };
            sqrt(if w < top { w } else { top })
        });
        for ch in 0..6 {
            s[S_INTEG + ch] += dt * e[ch];
            if ch != 2 {
                s[S_FILT + ch] += dt * de[ch];
            }
        }
        Command {
            u: [thrust, tau_phi, tau_theta, tau_psi],
            omega,
        }
    }
}
