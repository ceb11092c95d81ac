//! Airframes as files (docs/design.md §19): the paper's is the paper's
//! plant bit for bit; every shipped one hovers on the thrust its numbers
//! say, turns the way its frame says, and flies as the f64 model flies it;
//! bad ones are refused in one line.

mod common;

use quadtune::config::Config;
use quadtune::kernel::airframe::{
    applied, motor_command, rotor_demand, rotor_target, rotor_thrust,
};
use quadtune::kernel::flight::{forces, omega_sq_command, rk4, Air};
use quadtune::kernel::params::{FlightParams, UNIT_GAINS};
use quadtune::model::fly_pid;
use quadtune::sim::record::fly_recorded;

const SHIPPED: [&str; 4] = ["paper", "crazyflie21", "x500", "iris"];

fn on(name: &str) -> Config {
    Config::default()
        .with_airframe(name)
        .unwrap_or_else(|e| panic!("{name}: {e:#}"))
}

/// What the true rotors apply for the commands (T, τφ, τθ, τψ), at once
/// (no lag): the airframe path's allocation and motor model, or the paper's.
fn at_command(fp: &FlightParams, u: [f32; 4]) -> [f32; 4] {
    if fp.airframe != 0 {
        let cmd = motor_command(fp, &rotor_demand(fp, &u));
        applied(fp, &rotor_thrust(fp, &rotor_target(fp, &cmd)))
    } else {
        forces(fp, &omega_sq_command(fp, u[0], u[1], u[2], u[3]))
    }
}

/// Holds `u` over `steps` RK4 steps from rest.
fn fly_open(fp: &FlightParams, u: [f32; 4], steps: usize) -> [f32; 12] {
    let mut s = [0.0f32; 12];
    let inv_j = [fp.inv_jx, fp.inv_jy, fp.inv_jz];
    for _ in 0..steps {
        s = rk4(fp, &s, &u, fp.inv_m, &inv_j, &Air::NONE);
    }
    s
}

#[test]
fn the_paper_airframe_is_the_paper_plant_bit_for_bit() {
    let plain = Config::default();
    let paper = on("paper");
    assert!(paper.airframe.is_some());
    assert_eq!(FlightParams::pid(&paper), FlightParams::pid(&plain));
    assert_eq!(FlightParams::pid(&paper).airframe, 0);
    // The same with a true plant off nominal and motor lag: [truth] acts
    // on the airframe's numbers exactly as on [plant]'s.
    let mut a = plain.clone();
    let mut b = paper.clone();
    for c in [&mut a, &mut b] {
        c.truth.mass_scale = 1.2;
        c.truth.thrust_coeff_scale = 0.95;
        c.truth.arm_length_scale = 1.1;
    }
    assert_eq!(FlightParams::pid(&a), FlightParams::pid(&b));
    // The other airframes fly the airframe path.
    for name in ["crazyflie21", "x500", "iris"] {
        assert_eq!(FlightParams::pid(&on(name)).airframe, 1, "{name}");
    }
}

/// Open loop at the hover the airframe's numbers give (rotor outputs from
/// the true allocation's inverse, thrust = m·g): altitude held to 1 mm for 5 s.
#[test]
fn every_airframe_hovers_on_its_hover_thrust() {
    for name in SHIPPED {
        let fp = FlightParams::pid(&on(name));
        let u = if fp.airframe != 0 {
            applied(&fp, &rotor_thrust(&fp, &fp.rotor_hover))
        } else {
            let w2 = fp.omega_hover * fp.omega_hover;
            forces(&fp, &[w2; 4])
        };
        let steps = (5.0 / fp.dt).round() as usize;
        let s = fly_open(&fp, u, steps);
        assert!(s[2].abs() < 1e-3, "{name}: z drifted {} m in 5 s", s[2]);
        assert!(s[8].abs() < 1e-3, "{name}: vz {} m/s after 5 s", s[8]);
    }
}

/// From hover, a small positive torque command on one axis turns the body
/// positively about that axis in the FLU frame every airframe is written
/// in (roll about +x: the left side rises; pitch about +y: the nose drops;
/// yaw about +z: counter-clockwise seen from above), the rotors on that
/// side asked for more thrust.
#[test]
fn a_positive_torque_turns_each_airframe_the_positive_way() {
    for name in SHIPPED {
        let cfg = on(name);
        let fp = FlightParams::pid(&cfg);
        let v = cfg.vehicle();
        let hover = fp.mass_ctrl * fp.g;
        let reach = v
            .rotors
            .iter()
            .map(|r| r[0].hypot(r[1]))
            .fold(0.0, f64::max);
        let weight = v.mass * cfg.plant.g;
        let size = [
            0.05 * weight * reach / 2.0,
            0.05 * weight * reach / 2.0,
            0.05 * weight * v.yaw_moment / 2.0,
        ];
        let still = at_command(&fp, [hover, 0.0, 0.0, 0.0]);
        for axis in 0..3 {
            let mut u = [hover, 0.0, 0.0, 0.0];
            u[1 + axis] = size[axis] as f32;
            let got = at_command(&fp, u);
            let made = got[1 + axis] - still[1 + axis];
            assert!(made > 0.0, "{name}: axis {axis} torque {made}");
            if fp.airframe != 0 {
                // The rotors that make it: y > 0 for roll, x < 0 for pitch,
                // the clockwise ones for yaw, are asked for more thrust.
                let d = rotor_demand(&fp, &u);
                let d0 = rotor_demand(&fp, &[hover, 0.0, 0.0, 0.0]);
                for (i, r) in v.nominal_rotors.iter().enumerate() {
                    let side = [r[1], -r[0], r[2]][axis];
                    let more = d[i] - d0[i];
                    assert!(
                        side * more as f64 > 0.0,
                        "{name}: axis {axis} rotor {i} at {r:?} asked for {more} more"
                    );
                }
            }
            // Flown 50 ms: the body rate on that axis is positive and leads.
            let s = fly_open(&fp, got, 50);
            let rates = [s[9], s[10], s[11]];
            assert!(rates[axis] > 0.0, "{name}: axis {axis} rates {rates:?}");
            // Where the firmware's geometry is the vehicle's, the torque is
            // clean; where it is not (PX4's CA_ROTORn_P* against Gazebo's
            // poses on x500 and iris), its allocation leaks into the other
            // axes: the gap itself, not checked here.
            let clean = v.nominal_rotors == v.rotors;
            for (other, r) in rates.iter().enumerate() {
                if clean && other != axis {
                    assert!(
                        r.abs() < 0.25 * rates[axis],
                        "{name}: axis {axis} also turns axis {other}: {rates:?}"
                    );
                }
            }
        }
    }
}

/// The PID cascade on every airframe, 10 s, f32 kernel against the f64
/// model of the airframe path (loops at their rates, motor models, lag):
/// positions to 1e-4 m, attitudes to 1e-4 rad, ITAE to 1e-3 relative.
/// Measured: see docs/design.md §19.
#[test]
fn every_airframe_agrees_with_the_f64_model() {
    let mut cases: Vec<(String, Config)> = SHIPPED.iter().map(|n| (n.to_string(), on(n))).collect();
    // The paper's vehicle on the airframe path: loops at 100 and 500 Hz.
    let mut rated = Config::default();
    rated.controller.rates.insert("position".into(), 100.0);
    rated.controller.rates.insert("attitude".into(), 500.0);
    cases.push(("paper at 100/500 Hz".into(), rated));
    for (name, mut cfg) in cases {
        cfg.sim.horizon = 10.0;
        // PX4's own cascade on x500 and iris is checked against its f64
        // model in tests/px4.rs; here the paper's cascade flies them.
        if cfg.controller.cascade == quadtune::config::Cascade::Px4 {
            cfg.controller.cascade = quadtune::config::Cascade::Paper;
        }
        let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
        let f64_flight = fly_pid(&cfg);
        assert_eq!(f32_flight.samples.len() + 1, f64_flight.states.len());
        let (mut pos, mut ang) = (0.0f64, 0.0f64);
        for (s, a) in f32_flight.samples.iter().zip(&f64_flight.states) {
            for i in 0..3 {
                pos = pos.max((s.state[i] as f64 - a[i]).abs());
                ang = ang.max((s.state[3 + i] as f64 - a[3 + i]).abs());
            }
        }
        eprintln!("{name}: f32 vs f64 worst position {pos:e} m, attitude {ang:e} rad");
        assert!(pos < 1e-4, "{name}: position differs by {pos:e} m");
        assert!(ang < 1e-4, "{name}: attitude differs by {ang:e} rad");
        let it32 = f32_flight.itae();
        for c in [0, 1, 2, 5] {
            let want = f64_flight.itae[c];
            if want > 1e-3 {
                let rel = (it32[c] - want).abs() / want;
                assert!(
                    rel < 1e-3,
                    "{name} channel {c}: ITAE {} vs {want} ({rel:e})",
                    it32[c]
                );
            }
        }
    }
}

fn refused(toml: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = common::write_config(dir.path(), "bad.toml", toml);
    let e = Config::default()
        .with_airframe(path.to_str().unwrap())
        .map(|_| ())
        .expect_err("refused");
    let msg = format!("{e:#}");
    assert!(!msg.contains('\n'), "one line: {msg}");
    msg
}

fn crazyflie_with(from: &str, to: &str) -> String {
    let text = quadtune::config::airframe::SHIPPED
        .iter()
        .find(|(n, _)| *n == "crazyflie21")
        .unwrap()
        .1;
    assert!(text.contains(from), "{from}");
    text.replace(from, to)
}

#[test]
fn bad_airframes_and_rates_are_refused_in_one_line() {
    let m = refused(&crazyflie_with("tau_up = 0.072", "tau_up = -0.01"));
    assert!(m.contains("airframe.motor.tau_up"), "{m}");
    let flat = crazyflie_with(
        "y = -0.032526911926, spin = \"ccw\" },\n    { x = -0.032526911926, y = -0.032526911926",
        "y = 0.0, spin = \"ccw\" },\n    { x = -0.032526911926, y = 0.0",
    );
    let flat = flat.replace(
        "{ x = -0.032526911926, y = 0.032526911926, spin = \"ccw\" },\n    { x = 0.032526911926, y = 0.032526911926",
        "{ x = -0.01, y = 0.0, spin = \"ccw\" },\n    { x = 0.01, y = 0.0",
    );
    let m = refused(&flat);
    assert!(m.contains("enclose no area"), "{m}");
    let m = refused(&crazyflie_with("position = 100.0", "position = 300.0"));
    assert!(m.contains("does not divide the base tick"), "{m}");
    let m = refused(&crazyflie_with("attitude = 500.0", "rate = 500.0"));
    assert!(m.contains("no loop 'rate'"), "{m}");
    let m = refused(&crazyflie_with(
        "command_max = 65535.0",
        "omega_max = 65535.0",
    ));
    assert!(m.contains("airframe.motor.omega_max has no meaning"), "{m}");
    let m = refused("[airframe]\nname = \"x\"\n[tune]\nlower = 0.2\n");
    assert!(m.contains("[tune] is not an airframe's"), "{m}");
    // A config with the paper's vehicle changed under an airframe.
    let cfg = Config::from_toml_str("[plant]\nmass = 1.0\n", "test").unwrap();
    let e = cfg.with_airframe("crazyflie21").map(|_| ()).unwrap_err();
    assert!(
        format!("{e:#}").contains("plant.mass describes the paper's vehicle"),
        "{e:#}"
    );
    // And on the command line: one line, the bad-input exit status.
    let o = common::quadtune(&["simulate", "--airframe", "no-such-vehicle"]);
    common::assert_bad_input(&o, "unknown airframe 'no-such-vehicle'");
    // Export writes the paper cascade and mixer: not for another vehicle.
    let dir = tempfile::tempdir().unwrap();
    let cf = common::write_config(dir.path(), "cf.toml", &on("crazyflie21").to_toml());
    let out = dir.path().join("out");
    let o = common::quadtune(&[
        "export",
        "--config",
        cf.to_str().unwrap(),
        "--controller",
        "pid",
        "--format",
        "json",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::assert_bad_input(&o, "this config flies airframe crazyflie21");
    assert!(!out.exists(), "nothing written");
}

/// Ensembles and the stress set act on the airframe's numbers: drawn
/// mass and lag factors reach its FlightParams, and the stress set's lag
/// case doubles the airframe's own lag (its absolute 50 ms is the paper's).
#[test]
fn ensembles_and_the_stress_set_act_on_the_airframes_numbers() {
    use quadtune::ensemble::sample::first;
    use quadtune::ensemble::stress::stress_set;
    use quadtune::ensemble::Split;
    let mut cfg = on("crazyflie21");
    // The paper's cascade and its stress set, on the Crazyflie's numbers
    // (its own cascade flies the Crazyflie-scale set: tests/crazyflie.rs).
    cfg.controller.cascade = quadtune::config::Cascade::Paper;
    cfg.ensemble.mass = [0.8, 1.2];
    cfg.ensemble.motor_tau_scale = [0.5, 2.0];
    cfg.validate().unwrap();
    let nominal = FlightParams::pid(&cfg);
    let drawn: Vec<FlightParams> = first(&cfg, Split::Training, 8)
        .iter()
        .map(|s| FlightParams::pid(&s.apply(&cfg).unwrap()))
        .collect();
    for p in &drawn {
        assert_eq!(p.airframe, 1);
        assert_eq!(
            p.mass_ctrl, nominal.mass_ctrl,
            "the firmware's mass stays nominal"
        );
        let mass = 1.0 / (p.inv_m as f64 * 0.029);
        assert!(
            (0.8..=1.2).contains(&((mass * 1e4).round() / 1e4)),
            "mass factor {mass}"
        );
    }
    assert!(drawn.windows(2).any(|w| w[0].inv_m != w[1].inv_m));
    assert!(drawn.windows(2).any(|w| w[0].lag_up != w[1].lag_up));
    let stress = stress_set(&cfg);
    let lag = stress
        .iter()
        .find(|s| s.name == "doubled motor lag")
        .expect("the airframe's lag case");
    let p = FlightParams::pid(&lag.apply(&cfg).unwrap());
    // 1 − e^(−dt/(2τ)) against 1 − e^(−dt/τ).
    let (share, base) = (p.lag_up as f64, nominal.lag_up as f64);
    let want = 1.0 - (-0.001 / (2.0 * 0.072f64)).exp();
    assert!(
        (share - want).abs() < 1e-7 && share < base,
        "{share} vs {want}"
    );
    assert!(stress.iter().all(|s| s.name != "50 ms motor lag"));
}
