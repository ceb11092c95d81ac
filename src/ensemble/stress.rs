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

/// One stress case: its name (results.json `stress` key) and its change;
/// on an airframe (docs/design.md §19), where it differs, its name and
/// change there.
pub struct StressCase {
    pub name: &'static str,
    change: fn(&mut Scenario),
    pub on_airframe: Option<(&'static str, fn(&mut Scenario))>,
}

impl StressCase {
    /// Every name the case may have in results.json.
    pub fn names(&self) -> impl Iterator<Item = &'static str> {
        std::iter::once(self.name).chain(self.on_airframe.map(|a| a.0))
    }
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
        on_airframe: None,
    },
    StressCase {
        name: "3 m step",
        change: |s| steps(s, 3.0),
        on_airframe: None,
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
        on_airframe: None,
    },
    StressCase {
        name: "+30 % mass",
        change: |s| s.truth.mass_scale *= 1.3,
        on_airframe: None,
    },
    StressCase {
        name: "50 ms motor lag",
        change: |s| s.motor_tau = 0.05,
        // An airframe's lag is its own (tau_up, tau_down): doubled.
        on_airframe: Some(("doubled motor lag", |s| s.truth.motor_tau_scale *= 2.0)),
    },
    StressCase {
        name: "sensor noise",
        change: |s| s.noise.sigma = STRESS_NOISE,
        on_airframe: None,
    },
];

/// The stress scenarios over `cfg`'s own.
pub fn stress_set(cfg: &Config) -> Vec<Scenario> {
    STRESS_CASES
        .iter()
        .map(|case| {
            let (name, change) = match (cfg.airframe.is_some(), case.on_airframe) {
                (true, Some(other)) => other,
                _ => (case.name, case.change),
            };
            let mut s = Scenario::of(cfg, name, Split::Stress);
            change(&mut s);
            s
        })
        .collect()
}
