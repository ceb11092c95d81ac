//! PX4's multicopter cascade (docs/design.md §21): PX4's defaults hover the
//! x500 and follow its steps; every axis turns the way PX4's frames say;
//! the f64 model flies the kernel's flights; the allocation and the space
//! follow PX4's metadata; the QGroundControl export reads back as QGC
//! reads it; what the cascade cannot fly is refused in one line.

mod common;

#[allow(unused_imports)]
use common::{assert_bad_input, assert_ok, quadtune, stdout};
use quadtune::config::{Cascade, Config};
use quadtune::kernel::params::{FlightParams, UNIT_GAINS};
use quadtune::sim::record::fly_recorded;

/// PX4's cascade on the x500 (its airframe file's defaults), hovering at
/// 2 m, with steps of `step` m in x, y, z and `yaw` rad in ψ at t = 0.
fn x500(step: [f64; 3], yaw: f64, horizon: f64) -> Config {
    let mut cfg = Config::default().with_airframe("x500").unwrap();
    assert_eq!(cfg.controller.cascade, Cascade::Px4);
    cfg.reference.x.step = step[0];
    cfg.reference.y.step = step[1];
    cfg.reference.z.step = step[2];
    cfg.reference.psi.step = yaw;
    cfg.impulse = Default::default();
    cfg.sim.horizon = horizon;
    cfg.validate().unwrap();
    cfg
}

#[test]
fn px4_s_defaults_hover_the_x500_and_follow_its_steps() {
    let cfg = x500([1.0, 1.0, 0.5], 0.5, 15.0);
    let fp = FlightParams::pid(&cfg);
    assert_eq!(
        (fp.every_pos, fp.every_att, fp.every_rate),
        (8, 4, 2),
        "100, 200 and 400 Hz on 800 Hz"
    );
    let f = fly_recorded(&fp, &UNIT_GAINS);
    assert_eq!(f.last.status().unwrap().name(), "finished");
    let end = f.samples.last().unwrap().state;
    for (axis, target) in [(0, 1.0), (1, 1.0), (2, 2.5), (5, 0.5)] {
        assert!(
            (end[axis] - target).abs() < 0.02,
            "axis {axis} ends at {} (target {target})",
            end[axis]
        );
    }
    // The tilt stays within MPC_TILTMAX_AIR (45°) and the steps do tilt it.
    let tilt = f
        .samples
        .iter()
        .map(|s| s.state[3].abs().max(s.state[4].abs()))
        .fold(0.0f32, f32::max);
    assert!(tilt < 45.0f32.to_radians(), "{tilt}");
    assert!(tilt > 5.0f32.to_radians(), "the steps tilt it: {tilt}");
    // Hover holds with no step: the vehicle stays within a millimetre.
    let cfg = x500([0.0; 3], 0.0, 5.0);
    let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let drift = f
        .samples
        .iter()
        .map(|s| {
            (s.state[0].abs())
                .max(s.state[1].abs())
                .max((s.state[2] - 2.0).abs())
        })
        .fold(0.0f32, f32::max);
    assert!(drift < 1e-3, "hover drifts {drift} m");
}

/// Early in a step the vehicle moves toward it with quadtune's signs (FLU):
/// +x by nose down (θ > 0), +y by rolling left (φ < 0), +z up, +ψ by
/// turning left — PX4 computing in NED/FRD in between.
#[test]
fn each_axis_moves_toward_its_step_through_ned_and_frd() {
    let at = |f: &quadtune::sim::record::Recorded, t: f32| {
        f.samples.iter().find(|s| s.t >= t).unwrap().state
    };
    for (i, step, yaw) in [
        (0, [1.0, 0.0, 0.0], 0.0),
        (1, [0.0, 1.0, 0.0], 0.0),
        (2, [0.0, 0.0, 1.0], 0.0),
        (5, [0.0; 3], 0.5),
    ] {
        let cfg = x500(step, yaw, 2.0);
        let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
        let start = at(&f, 0.0);
        let s = at(&f, 1.0);
        assert!(
            s[i] > start[i] + 0.01,
            "axis {i} moves toward its step: {s:?}"
        );
        let early = at(&f, 0.2);
        match i {
            0 => assert!(early[4] > 0.0, "+x: nose down, θ = {}", early[4]),
            1 => assert!(early[3] < 0.0, "+y: roll left, φ = {}", early[3]),
            5 => assert!(early[11] > 0.0, "+ψ: r = {}", early[11]),
            _ => assert!(early[8] > 0.0, "+z: vz = {}", early[8]),
        }
    }
}

/// The kernel's f32 flight against the f64 model's (model::px4_f64, on
/// nalgebra's quaternions), written from PX4's modules, not the kernel's
/// lines: the same flight within 1 mm and 1 mrad over 10 s of steps.
#[test]
fn the_f64_model_flies_the_kernel_s_flight() {
    let cfg = x500([1.0, 1.0, 0.5], 0.5, 10.0);
    let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let m = quadtune::model::fly_pid(&cfg);
    let mut worst = [0.0f64; 2];
    for (s, r) in f.samples.iter().zip(&m.states) {
        for i in 0..3 {
            worst[0] = worst[0].max((s.state[i] as f64 - r[i]).abs());
            worst[1] = worst[1].max((s.state[3 + i] as f64 - r[3 + i]).abs());
        }
    }
    eprintln!(
        "worst position {:.2e} m, attitude {:.2e} rad",
        worst[0], worst[1]
    );
    assert!(worst[0] < 1e-3, "position {:.3e} m", worst[0]);
    assert!(worst[1] < 1e-3, "attitude {:.3e} rad", worst[1]);
}

/// PX4's allocation of the x500's CA_ROTORn geometry: the normalised mix
/// turns each axis its way (a unit of roll torque raises the left motors
/// in FRD), the thrust column is −1 on average, and the effectiveness
/// times the mix is the identity in normalised units.
#[test]
fn the_allocation_is_px4_s_for_the_x500() {
    let cfg = x500([0.0; 3], 0.0, 1.0);
    let a = quadtune::config::px4::allocation(&cfg.vehicle());
    for j in 0..4 {
        for k in 0..4 {
            let v: f64 = (0..4).map(|i| a.effect[j][i] * a.mix[i][k]).sum::<f64>() * a.scale[j];
            let want = if j == k { 1.0 } else { 0.0 };
            assert!((v - want).abs() < 1e-9, "B·mix[{j}][{k}] = {v}");
        }
    }
    let tz: f64 = a.mix.iter().map(|m| m[3]).sum::<f64>() / 4.0;
    assert!((tz + 1.0).abs() < 1e-9, "mean thrust column {tz}");
    // Roll (FRD x, right side down) raises motors on the left (py < 0):
    // rotors 1 and 2 of 4001_gz_x500 (PY −0.20, −0.22).
    assert!(a.mix[1][0] > 0.0 && a.mix[2][0] > 0.0);
    assert!(a.mix[0][0] < 0.0 && a.mix[3][0] < 0.0);
    // The converged hover thrust is the x500's, within PX4's range.
    let fp = FlightParams::pid(&cfg);
    let hover = fp.px4[quadtune::kernel::px4_layout::THRUST][2];
    assert!(hover > 0.6 && hover <= 0.8, "{hover}");
}

/// The one-line refusal of a config file's text.
fn refusal(toml: &str) -> String {
    Config::from_toml_str(toml, "t").unwrap_err().to_string()
}

#[test]
fn what_the_cascade_cannot_fly_is_refused_in_one_line() {
    let mut cfg = Config::default().with_airframe("crazyflie21").unwrap();
    cfg.controller.cascade = Cascade::Px4;
    let e = cfg.check_cascade().unwrap_err().to_string();
    assert!(
        e.contains("the px4 cascade commands PX4's normalised motor outputs"),
        "{e}"
    );
    // PX4's default loop rates need a base tick they divide.
    let e = refusal("[controller]\ncascade = \"px4\"\n");
    assert!(
        e.contains("controller.rates.rate = 400 Hz does not divide the base tick of 1000 Hz"),
        "{e}"
    );
    let e = refusal(
        "[sim]\ndt = 0.00125\n[controller]\ncascade = \"px4\"\nrates = { position = 160.0 }\n",
    );
    assert!(e.contains("PX4's loops must nest"), "{e}");
    let e = refusal("[px4]\nMC_ROLLRATE_P = 0.9\n");
    assert!(
        e.contains("px4.MC_ROLLRATE_P = 0.9 is outside PX4's range for it ([0.01, 0.5])"),
        "{e}"
    );
    let e = refusal("[px4]\nMC_ROLRATE_P = 0.1\n");
    assert!(
        e.contains("px4.MC_ROLRATE_P: not a parameter of PX4's multicopter cascade"),
        "{e}"
    );
}
