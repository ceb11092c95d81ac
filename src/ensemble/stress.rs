//! The stress set (docs/design.md §11): a fixed, named list of hard cases, each one
//! change to the config's own scenario (the paper's nominal flight by
//! default), flown by every controller after tuning.

use super::{Scenario, Split};
use crate::config::{Config, NoiseSigma};

/// c_d the gust case flies with when the config has no translational drag,
/// N·s/m (a small quadrotor's order of magnitude; without drag wind does nothing).
pub const GUST_DRAG: f64 = 0.25;

/// Sensor noise of the noise case: 1 cm on position, 0.002 rad (0.11°) on
/// attitude, 2 cm/s on ż — the default `ensemble.noise_sigma`, i.e. the
/// worst noise the robust preset's ensemble draws. (The D terms see it
/// through the N = 100 rad/s derivative filter, which is what makes it hard.)
pub const STRESS_NOISE: NoiseSigma = NoiseSigma {
    x: 0.01,
    y: 0.01,
    z: 0.01,
    phi: 0.002,
    theta: 0.002,
    psi: 0.002,
    vz: 0.02,
};

/// One stress case: its name (results.json `stress` key) and its change.
pub struct StressCase {
    pub name: &'static str,
    change: fn(&mut Scenario),
}

fn steps(s: &mut Scenario, height: f64) {
    let r = &mut s.reference;
    for a in [&mut r.x, &mut r.y, &mut r.z] {
        a.step = height;
    }
}

/// The cases, in order.
pub const STRESS_CASES: [StressCase; 6] = [
    StressCase {
        name: "unfiltered 1 m step",
        change: |s| {
            steps(s, 1.0);
            s.reference.prefilter_tau = 0.0;
        },
    },
    StressCase {
        name: "3 m step",
        change: |s| steps(s, 3.0),
    },
    StressCase {
        name: "5 m/s gust",
        change: |s| {
            if s.drag_coeff_translational == 0.0 {
                s.drag_coeff_translational = GUST_DRAG;
            }
            s.wind.gust_amplitude = 5.0;
            s.wind.gust_direction = [1.0, 1.0, 0.0];
            s.wind.gust_start = 10.0;
            s.wind.gust_length = 2.0;
        },
    },
    StressCase {
        name: "+30 % mass",
        change: |s| s.truth.mass_scale *= 1.3,
    },
    StressCase {
        name: "50 ms motor lag",
        change: |s| s.motor_tau = 0.05,
    },
    StressCase {
        name: "sensor noise",
        change: |s| s.noise.sigma = STRESS_NOISE,
    },
];

/// The stress scenarios over `cfg`'s own.
pub fn stress_set(cfg: &Config) -> Vec<Scenario> {
    STRESS_CASES
        .iter()
        .map(|case| {
            let mut s = Scenario::of(cfg, case.name, Split::Stress);
            (case.change)(&mut s);
            s
        })
        .collect()
}
