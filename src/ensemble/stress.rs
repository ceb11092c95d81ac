//! The stress set (docs/design.md §11): a fixed, named list of hard cases, each one
//! change to the config's own scenario (the paper's nominal flight by
//! default), flown by every controller after tuning.

use super::{Scenario, Split};
use crate::config::{Cascade, Config, NoiseSigma};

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
    ..NoiseSigma::ZERO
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

/// A gust of `amplitude` m/s along (1, 1, 0) from `start` for `length`
/// seconds, through c_d `drag` N·s/m where the scenario has none (without
/// drag, wind does nothing).
fn gust(s: &mut Scenario, drag: f64, amplitude: f64, start: f64, length: f64) {
    if s.drag_coeff_translational == 0.0 {
        s.drag_coeff_translational = drag;
    }
    s.wind.gust_amplitude = amplitude;
    s.wind.gust_direction = [1.0, 1.0, 0.0];
    s.wind.gust_start = start;
    s.wind.gust_length = length;
}

/// The scenario's knock three times as hard; without one, a knock of
/// `torque` N·m (from `at` for `length` s where given).
fn knock_x3(s: &mut Scenario, torque: [f64; 3], timing: Option<(f64, f64)>) {
    if s.impulse.is_on() {
        s.impulse.torque = s.impulse.torque.map(|t| 3.0 * t);
    } else {
        s.impulse.torque = torque;
        if let Some((at, length)) = timing {
            s.impulse.at = at;
            s.impulse.length = length;
        }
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
        change: |s| gust(s, GUST_DRAG, 5.0, 10.0, 2.0),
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

/// c_d of the Crazyflie's gust case when its config has no drag, N·s/m:
/// the top of the crazyflie-robust preset's draw (c_d/m 0.34 /s at 29 g).
pub const CRAZYFLIE_GUST_DRAG: f64 = 0.01;

/// Sensor noise of the Crazyflie's noise case: twice the crazyflie-robust
/// preset's deck-scale σ (a flow deck's order), on every channel the
/// firmware measures.
pub const CRAZYFLIE_STRESS_NOISE: NoiseSigma = NoiseSigma {
    x: 0.004,
    y: 0.004,
    z: 0.004,
    phi: 0.004,
    theta: 0.004,
    psi: 0.01,
    vz: 0.02,
    vx: 0.02,
    vy: 0.02,
    p: 0.02,
    q: 0.02,
    r: 0.02,
};

/// The stress set at the Crazyflie's scale (a 29 g vehicle indoors, a
/// 10 s flight of half-metre steps), flown when the Crazyflie's cascade
/// is: each is harder than anything the crazyflie-robust preset draws.
pub const CRAZYFLIE_STRESS_CASES: [StressCase; 6] = [
    StressCase {
        name: "1 m steps",
        change: |s| steps(s, 1.0),
        on_airframe: None,
    },
    StressCase {
        name: "1.5 m/s gust",
        change: |s| gust(s, CRAZYFLIE_GUST_DRAG, 1.5, 4.0, 1.0),
        on_airframe: None,
    },
    StressCase {
        name: "+40 % mass",
        change: |s| s.truth.mass_scale *= 1.4,
        on_airframe: None,
    },
    StressCase {
        name: "worn propellers (thrust x0.8)",
        change: |s| s.truth.thrust_coeff_scale *= 0.8,
        on_airframe: None,
    },
    StressCase {
        name: "hard knock (x3)",
        change: |s| knock_x3(s, [9.0e-3, 9.0e-3, 0.0], None),
        on_airframe: None,
    },
    StressCase {
        name: "deck noise x2",
        change: |s| s.noise.sigma = CRAZYFLIE_STRESS_NOISE,
        on_airframe: None,
    },
];

/// c_d of the PX4 gust case when its config has no drag, N·s/m: an X500's
/// order (frontal area ~0.1 m², c_d·A·ρ·v/2 linearised at 5 m/s).
pub const PX4_GUST_DRAG: f64 = 0.3;

/// The stress set at a PX4 vehicle's scale (a 2 kg quadrotor outdoors,
/// metre steps), flown when PX4's cascade is: each is harder than what
/// the px4-robust preset draws, and each leaves the x500 a thrust-to-weight
/// above 1.1 (it has 1.69) so that it can still hover.
pub const PX4_STRESS_CASES: [StressCase; 6] = [
    StressCase {
        name: "3 m steps",
        change: |s| steps(s, 3.0),
        on_airframe: None,
    },
    StressCase {
        name: "6 m/s gust",
        change: |s| gust(s, PX4_GUST_DRAG, 6.0, 4.0, 2.0),
        on_airframe: None,
    },
    StressCase {
        name: "+30 % mass",
        change: |s| s.truth.mass_scale *= 1.3,
        on_airframe: None,
    },
    StressCase {
        name: "low battery (thrust x0.85)",
        change: |s| s.truth.thrust_coeff_scale *= 0.85,
        on_airframe: None,
    },
    StressCase {
        name: "motor lag x2",
        change: |s| s.truth.motor_tau_scale *= 2.0,
        on_airframe: None,
    },
    StressCase {
        name: "knock x3",
        change: |s| knock_x3(s, [1.5, 1.5, 0.0], Some((5.0, 0.02))),
        on_airframe: None,
    },
];

/// The cases `cfg` is stressed with: the Crazyflie's when its cascade
/// flies, else the paper's (with their airframe variants).
pub fn stress_cases(cfg: &Config) -> &'static [StressCase] {
    match cfg.controller.cascade {
        Cascade::Crazyflie => &CRAZYFLIE_STRESS_CASES,
        Cascade::Px4 => &PX4_STRESS_CASES,
        Cascade::Paper => &STRESS_CASES,
    }
}

/// Every name a stress case may have in results.json, in report order.
pub fn stress_names() -> impl Iterator<Item = &'static str> {
    STRESS_CASES
        .iter()
        .chain(CRAZYFLIE_STRESS_CASES.iter())
        .chain(PX4_STRESS_CASES.iter())
        .flat_map(|c| c.names())
}

/// The stress scenarios over `cfg`'s own.
pub fn stress_set(cfg: &Config) -> Vec<Scenario> {
    stress_cases(cfg)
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
