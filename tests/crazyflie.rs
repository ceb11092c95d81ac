//! The Crazyflie firmware's cascade (docs/design.md §20): the firmware
//! defaults hold hover and follow half-metre steps on the Crazyflie; every
//! axis turns the way the firmware's signs say; the f64 model flies the
//! kernel's flights; what it cannot fly is refused in one line.

mod common;

use common::{assert_bad_input, assert_ok, quadtune, stdout};
use quadtune::config::{Cascade, Config};
use quadtune::kernel::airframe::{applied, rotor_thrust};
use quadtune::kernel::cascades::crazyflie::power_distribution;
use quadtune::kernel::params::{FlightParams, UNIT_GAINS};
use quadtune::sim::record::fly_recorded;

/// The Crazyflie cascade on the Crazyflie, hovering at 0.5 m, with steps
/// of `step` m in x, y and z and `yaw` rad in ψ at t = 0.
fn crazyflie(step: [f64; 3], yaw: f64, horizon: f64) -> Config {
    let mut cfg = Config::default().with_airframe("crazyflie21").unwrap();
    cfg.controller.cascade = Cascade::Crazyflie;
    cfg.reference.x.step = step[0];
    cfg.reference.y.step = step[1];
    cfg.reference.z.step = step[2];
    cfg.reference.psi.step = yaw;
    cfg.sim.horizon = horizon;
    cfg.validate().unwrap();
    cfg
}

#[test]
fn the_firmware_defaults_hover_and_follow_half_metre_steps() {
    let cfg = crazyflie([0.5, 0.5, 0.5], 0.5, 20.0);
    let fp = FlightParams::pid(&cfg);
    assert_eq!(
        (fp.every_pos, fp.every_att),
        (10, 2),
        "100 Hz and 500 Hz on 1 kHz"
    );
    let f = fly_recorded(&fp, &UNIT_GAINS);
    assert_eq!(f.last.status().unwrap().name(), "finished");
    let end = f.samples.last().unwrap().state;
    for (axis, target) in [(0, 0.5), (1, 0.5), (2, 1.0), (5, 0.5)] {
        assert!(
            (end[axis] - target).abs() < 0.01,
            "axis {axis} ends at {} (target {target})",
            end[axis]
        );
    }
    // The attitude setpoints stay within the firmware's ±20°.
    let max_tilt = f
        .samples
        .iter()
        .map(|s| s.phi_d.abs().max(s.theta_d.abs()))
        .fold(0.0f32, f32::max);
    assert!(max_tilt <= 20.0f32.to_radians() + 1e-6, "{max_tilt}");
    assert!(
        max_tilt > 5.0f32.to_radians(),
        "the steps tilt it: {max_tilt}"
    );
}

/// Early in a step the vehicle moves toward it, tilting the way the
/// firmware's conventions say: +x by nose down (θ > 0 in FLU), +y by rolling
/// left (φ < 0), +z up, +ψ by turning left.
#[test]
fn each_axis_moves_toward_its_step_with_the_firmware_s_signs() {
    let at = |f: &quadtune::sim::record::Recorded, t: f32| {
        f.samples.iter().find(|s| s.t >= t).unwrap().state
    };
    for (i, step, yaw) in [
        (0, [0.5, 0.0, 0.0], 0.0),
        (1, [0.0, 0.5, 0.0], 0.0),
        (2, [0.0, 0.0, 0.5], 0.0),
        (5, [0.0; 3], 0.5),
    ] {
        let cfg = crazyflie(step, yaw, 2.0);
        let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
        let start = at(&f, 0.0);
        let s = at(&f, 0.3);
        assert!(
            s[i] > start[i] + 0.01,
            "axis {i} moves toward its step: {s:?}"
        );
        let early = at(&f, 0.1);
        match i {
            0 => assert!(early[4] > 0.0, "+x: nose down, θ = {}", early[4]),
            1 => assert!(early[3] < 0.0, "+y: roll left, φ = {}", early[3]),
            5 => assert!(early[11] > 0.0, "+ψ: r = {}", early[11]),
            _ => assert!(early[8] > 0.0, "+z: vz = {}", early[8]),
        }
    }
}

/// The legacy power distribution on the Crazyflie's rotors: a positive
/// roll command rolls right-side down (τφ > 0), a positive pitch command
/// pitches nose up (the legacy sign: τθ < 0), a positive yaw command (the
/// firmware's negated yaw output) turns clockwise (τψ < 0); over the top
/// every motor drops by the excess; idle is the floor.
#[test]
fn the_power_distribution_turns_each_axis_its_way_and_caps() {
    let cfg = crazyflie([0.0; 3], 0.0, 1.0);
    let fp = FlightParams::pid(&cfg);
    let torque = |control: [f32; 3]| {
        let (m, saturated) = power_distribution(38000.0f32, control, 0.0);
        assert!(!saturated);
        applied(&fp, &rotor_thrust(&fp, &m))
    };
    let none = torque([0.0; 3]);
    assert!(torque([2000.0, 0.0, 0.0])[1] > none[1] + 1e-6);
    assert!(torque([0.0, 2000.0, 0.0])[2] < none[2] - 1e-6);
    assert!(torque([0.0, 0.0, 2000.0])[3] < none[3] - 1e-8);
    // Over the top and at the floor, the mixer says it saturated.
    let m = power_distribution(65000.0f32, [4000.0, 0.0, 0.0], 0.0);
    assert_eq!(m, ([61535.0, 61535.0, 65535.0, 65535.0], true));
    let m = power_distribution(100.0f32, [4000.0, 0.0, 0.0], 500.0);
    assert_eq!(m, ([500.0, 500.0, 2100.0, 2100.0], true));
}

/// The kernel's f32 flight against the f64 model's (model::crazyflie_f64),
/// written from the firmware's structure, not the kernel's lines.
#[test]
fn the_f64_model_flies_the_kernel_s_flight() {
    let cfg = crazyflie([0.5, 0.5, 0.5], 0.5, 10.0);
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
    assert!(worst[0] < 1e-4, "position {:.3e} m", worst[0]);
    assert!(worst[1] < 3e-4, "attitude {:.3e} rad", worst[1]);
}

/// The one-line refusal of a config file's text.
fn refusal(toml: &str) -> String {
    Config::from_toml_str(toml, "t").unwrap_err().to_string()
}

#[test]
fn what_the_cascade_cannot_fly_is_refused_in_one_line() {
    let mut cfg = Config::default();
    cfg.controller.cascade = Cascade::Crazyflie;
    let e = cfg.check_cascade().unwrap_err().to_string();
    assert!(
        e.contains("needs an airframe whose [airframe.motor] command is \"thrust_linear\""),
        "{e}"
    );
    let mut cfg = Config::default().with_airframe("x500").unwrap();
    cfg.controller.cascade = Cascade::Crazyflie;
    assert!(cfg.check_cascade().is_err());
    let e = refusal("[crazyflie.pid_rate]\nroll_kq = 1.0\n");
    assert!(
        e.contains("crazyflie.pid_rate.roll_kq: no such parameter (expected one of: roll_kp"),
        "{e}"
    );
    let e = refusal("[crazyflie.posCtlPid]\nthrustBase = 70000\n");
    assert!(e.contains("0 to 65535"), "{e}");
    let o = quadtune(&[
        "simulate",
        "--controller",
        "crazyflie",
        "--out",
        "/nonexistent/never",
    ]);
    assert_bad_input(&o, "thrust_linear");
    // The paper's pipeline is not asked to tune the Crazyflie's space;
    // nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = quadtune(&[
        "tune",
        "--space",
        "crazyflie",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "set [controller] cascade = \"crazyflie\" to tune it");
    assert!(!out.exists(), "nothing written");
    // The pilot's penalties speak of a firmware mixer; the paper's cost is eq. 23.
    let e = refusal("[cost.penalties]\ntilt = 1.0\n");
    assert!(
        e.contains("cost.penalties are read by the firmware cascades"),
        "{e}"
    );
    let e = refusal("[impulse]\ntorque = [1e-3, 0, 0]\nlength = 0\n");
    assert!(e.contains("impulse.length"), "{e}");
    let e = refusal(
        "[noise.sigma]\nx = 0\ny = 0\nz = 0\nphi = 0\ntheta = 0\npsi = 0\nvz = 0\np = -1\n",
    );
    assert!(e.contains("noise.sigma.p"), "{e}");
}

/// Each penalty adds what the flight did, counted from its recorded
/// steps: the overshoot past 10 % of each 0.5 m (rad) step, the time over
/// a tilt limit; the mixer's saturation is 0 on small steps and counts on
/// a climb the motors cannot give. The knock at 5 s is a rate
/// disturbance the defaults reject.
#[test]
fn each_penalty_adds_what_the_flight_did() {
    use quadtune::config::Penalties;
    let base = crazyflie([0.5, 0.5, 0.5], 0.5, 10.0);
    let cost = |cfg: &Config, p: Penalties| {
        let mut c = cfg.clone();
        c.cost.penalties = p;
        c.validate().unwrap();
        let f = fly_recorded(&FlightParams::pid(&c), &UNIT_GAINS);
        assert_eq!(f.last.status().unwrap().name(), "finished");
        f.last.cost as f64
    };
    let off = Penalties::default();
    let c0 = cost(&base, off);
    let f = fly_recorded(&FlightParams::pid(&base), &UNIT_GAINS);
    let mut peak = [0.0f64; 4];
    let mut tilted = 0usize;
    for s in &f.samples {
        for (i, ax) in [0, 1, 2, 5].into_iter().enumerate() {
            peak[i] = peak[i].max((s.state[ax] - s.raw[i]) as f64);
        }
        if s.state[3].abs().max(s.state[4].abs()) > 0.1 {
            tilted += 1;
        }
    }
    let over: f64 = peak.iter().map(|p| (p - 0.05).max(0.0)).sum();
    assert!(
        over > 0.05,
        "the defaults overshoot x and y by 15-20 %: {peak:?}"
    );
    let c1 = cost(
        &base,
        Penalties {
            overshoot: 2.0,
            ..off
        },
    );
    assert!(
        (c1 - c0 - 2.0 * over).abs() < 1e-4,
        "{c1} - {c0} against 2·{over}"
    );
    let tilt_time = tilted as f64 * base.sim.dt;
    assert!(tilt_time > 0.05, "{tilt_time}");
    let c2 = cost(
        &base,
        Penalties {
            tilt: 1.0,
            tilt_limit: 0.1,
            ..off
        },
    );
    assert!(
        (c2 - c0 - tilt_time).abs() < 1e-4,
        "{c2} - {c0} against {tilt_time}"
    );
    // The knock: roll and pitch rates of about 1.8 rad/s, rejected.
    let kick = f
        .samples
        .iter()
        .filter(|s| s.t >= 5.0 && s.t < 5.2)
        .map(|s| s.state[9].abs().max(s.state[10].abs()))
        .fold(0.0f32, f32::max);
    assert!(kick > 1.0, "the knock turns it: {kick} rad/s");
    let end = f.samples.last().unwrap().state;
    assert!(end[3].abs() < 0.01 && end[4].abs() < 0.01, "{end:?}");
    // Saturation: none on 5 cm steps; some on a 1.5 rad yaw step, whose
    // yaw command drives the highest motor over the top.
    let mut small = crazyflie([0.05, 0.05, 0.05], 0.0, 4.0);
    small.impulse.torque = [0.0; 3];
    let sat = Penalties {
        saturation: 1.0,
        ..off
    };
    assert_eq!(cost(&small, sat), cost(&small, off));
    let turn = crazyflie([0.0, 0.0, 0.0], 1.5, 4.0);
    let extra = cost(&turn, sat) - cost(&turn, off);
    assert!(extra > 0.01 && extra < 4.0, "seconds saturated: {extra}");
}

#[test]
fn simulate_flies_the_firmware_defaults_and_a_changed_gain() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = common::write_config(
        dir.path(),
        "cf.toml",
        "[crazyflie.pid_rate]\nroll_kp = 200.0\n",
    );
    let out = dir.path().join("out");
    let o = quadtune(&[
        "simulate",
        "--airframe",
        "crazyflie21",
        "--controller",
        "crazyflie",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let default = stdout(&o);
    assert!(
        default.contains("controller crazyflie: finished"),
        "{default}"
    );
    let o = quadtune(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--airframe",
        "crazyflie21",
        "--controller",
        "crazyflie",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    assert_ne!(stdout(&o), default, "a changed gain changes the flight");
    // crazyflie21 flies its own cascade without being asked; `--cascade
    // paper` flies the paper's (its PID) there instead.
    let fly = |extra: &[&str]| {
        let mut args = vec![
            "simulate",
            "--airframe",
            "crazyflie21",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = quadtune(&args);
        assert_ok(&o);
        stdout(&o)
    };
    assert_eq!(fly(&[]), default);
    let paper = fly(&["--cascade", "paper"]);
    assert!(paper.contains("controller pid: finished"), "{paper}");
}

/// A small firmware tune: the crazyflie space swarmed, results.json with
/// every tuned parameter by name, and the cflib parameter file exported
/// from it (cflib's own reader checks it in python/tests).
#[test]
fn a_firmware_tune_writes_its_parameters_and_exports_them_for_cflib() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = common::write_config(
        dir.path(),
        "cf.toml",
        "[controller]\ncascade = \"crazyflie\"\n[sim]\nhorizon = 2.0\n[pso]\nparticles = 8\niterations = 2\n",
    );
    let out = dir.path().join("out");
    let o = common::tune_cmd(
        &cfg,
        &out,
        &["--airframe", "crazyflie21", "--device", "cpu"],
    );
    assert_ok(&o);
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(r["cascade"], "crazyflie");
    assert_eq!(r["dimensions"], 33);
    let s = &r["swarms"]["PSO-Crazyflie (nominal)"];
    let fw = s["firmware"].as_object().unwrap();
    assert_eq!(
        fw.len(),
        49,
        "12 PIDs × 4 gains (tied pairs both) and thrustBase"
    );
    assert_eq!(
        fw["pid_rate.roll_kp"], fw["pid_rate.pitch_kp"],
        "roll and pitch tied"
    );
    assert!(s["best_cost"].as_f64().unwrap() > 0.0);
    let exp = dir.path().join("exp");
    let args = |from: bool| {
        let mut v = vec![
            "export",
            "--controller",
            "pso-crazyflie",
            "--format",
            "crazyflie",
        ];
        if from {
            v.extend(["--from", out.to_str().unwrap()]);
        }
        v.extend(["--out", exp.to_str().unwrap()]);
        v.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let refs = |v: &[String]| quadtune(&v.iter().map(String::as_str).collect::<Vec<_>>());
    assert_bad_input(&refs(&args(false)), "name the tune output with --from OUT");
    assert!(!exp.exists(), "nothing written");
    assert_ok(&refs(&args(true)));
    let yaml = std::fs::read_to_string(exp.join("crazyflie_params.yaml")).unwrap();
    assert!(
        yaml.contains("\ntype: persistent_param_state\nversion: '1'\nparams:\n"),
        "{yaml}"
    );
    let base = fw["posCtlPid.thrustBase"].as_f64().unwrap();
    assert_eq!(base.fract(), 0.0, "thrustBase is a uint16");
    assert!(yaml.contains(&format!(
        "  posCtlPid.thrustBase:\n    default_value: 36000\n    is_stored: true\n    stored_value: {}\n",
        base as u64
    )));
    // The swarm starts one particle at the firmware defaults: it never
    // ends worse than them on its own flight.
    assert!(s["best_cost"].as_f64().unwrap() <= r["defaults_cost"].as_f64().unwrap());
    // simulate --from flies the swarm's best: its recorded cost, bit for bit.
    let sim = dir.path().join("sim");
    let o = quadtune(&[
        "simulate",
        "--from",
        out.to_str().unwrap(),
        "--controller",
        "pso-crazyflie",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(
        (m["cost"].as_f64().unwrap() as f32).to_bits(),
        (s["best_cost"].as_f64().unwrap() as f32).to_bits()
    );
    let o = quadtune(&[
        "simulate",
        "--from",
        out.to_str().unwrap(),
        "--controller",
        "pso-crazyflie",
        "--robust",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "no robust swarm (tune with an ensemble)");
    // The exported file flown with --params is the swarm's best, bit for bit.
    let flown = |params: &std::path::Path| {
        quadtune(&[
            "simulate",
            "--config",
            cfg.to_str().unwrap(),
            "--airframe",
            "crazyflie21",
            "--controller",
            "crazyflie",
            "--params",
            params.to_str().unwrap(),
            "--out",
            sim.to_str().unwrap(),
        ])
    };
    let yaml_path = exp.join("crazyflie_params.yaml");
    assert_ok(&flown(&yaml_path));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(
        (m["cost"].as_f64().unwrap() as f32).to_bits(),
        (s["best_cost"].as_f64().unwrap() as f32).to_bits(),
        "the exported parameters fly the tuned cost"
    );
    let bad = dir.path().join("bad.yaml");
    std::fs::write(
        &bad,
        "type: persistent_param_state\nversion: '1'\nparams:\n  pid_rate.rol_kp:\n    default_value: 1.0\n    is_stored: true\n    stored_value: 2.0\n",
    )
    .unwrap();
    assert_bad_input(
        &flown(&bad),
        "pid_rate.rol_kp is not a parameter of the Crazyflie PID cascade",
    );
    let kp = fw["pid_rate.roll_kp"].as_f64().unwrap() as f32;
    assert!(yaml.contains(&format!("  pid_rate.roll_kp:\n    default_value: 250.0\n    is_stored: true\n    stored_value: {kp:?}\n")));
}

/// The robust preset, reduced: the nominal and robust swarms, the
/// defaults and both tuned controllers on the held-out set (paired) and
/// the stress set.
#[test]
fn the_crazyflie_robust_preset_tunes_and_validates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = quadtune(&[
        "tune",
        "--preset",
        "crazyflie-robust",
        "--particles",
        "8",
        "--iterations",
        "2",
        "--ensemble",
        "4",
        "--holdout",
        "8",
        "--device",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(r["airframe"], "crazyflie21");
    let h = r["holdout"].as_object().unwrap();
    let names: Vec<&str> = h.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "Crazyflie PID",
            "PSO-Crazyflie (nominal)",
            "PSO-Crazyflie (robust)"
        ]
    );
    assert!(h.values().all(|v| v["scenarios"] == 8));
    for p in r["paired"].as_object().unwrap().values() {
        let n = p["better"].as_u64().unwrap()
            + p["worse"].as_u64().unwrap()
            + p["equal"].as_u64().unwrap();
        assert_eq!(n, 8);
    }
    // The Crazyflie-scale stress set, every contender flown on each case.
    let stress = r["stress"].as_object().unwrap();
    let cases: Vec<&str> = quadtune::ensemble::stress::CRAZYFLIE_STRESS_CASES
        .iter()
        .map(|c| c.name)
        .collect();
    let mut written: Vec<&str> = stress.keys().map(String::as_str).collect();
    written.sort();
    let mut expected = cases.clone();
    expected.sort();
    assert_eq!(written, expected);
    assert!(stress
        .values()
        .all(|per| per.as_object().unwrap().len() == 3));
    assert_eq!(r["swarms"]["PSO-Crazyflie (robust)"]["scenarios"], 4);
    // The pilot's penalties and the knock are the preset's and the
    // airframe's, carried into config.toml and each drawn scenario.
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("[cost.penalties]"), "{config}");
    assert!(config.contains("[impulse]"), "{config}");
    let ensemble = std::fs::read_to_string(out.join("data/ensemble.json")).unwrap();
    assert!(ensemble.contains("\"hard knock (x3)\""));
    assert!(ensemble.contains("\"impulse\""));
}
