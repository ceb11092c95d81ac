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

/// PX4's cascade on the x500 at a reference level ("velocity", "attitude",
/// "rate") with steps on rows x, y, z, ψ at 0.1 s.
fn x500_level(level: &str, step: [f64; 4], horizon: f64) -> Config {
    let mut cfg = x500([0.0; 3], 0.0, horizon);
    cfg.reference.level = quadtune::config::Level::from_key(level).unwrap();
    let r = &mut cfg.reference;
    for (a, v) in [&mut r.x, &mut r.y, &mut r.z, &mut r.psi]
        .into_iter()
        .zip(step)
    {
        // The x500 hovers at z offset 2 m: below position that would be
        // a 2 m/s climb setpoint.
        *a = Default::default();
        a.step = v;
        // Between two ticks, so f32 and f64 time agree on the step's tick.
        a.step_at = 0.1005;
    }
    cfg.validate().unwrap();
    cfg
}

/// PX4's own flights (Offboard-style setpoints below the position loop)
/// with PX4's defaults: each level's tracked quantity reaches its
/// setpoint; the rate loop rises within PX4's tuning guide's tens of
/// milliseconds.
#[test]
fn px4_s_own_flights_reach_their_setpoints_at_every_level() {
    // (level, steps, horizon, state index per row, tolerance at the end)
    let cases: [(&str, [f64; 4], f64, [usize; 4], f32); 3] = [
        // The rate I term overshoots and settles slowly (no FF on the x500).
        ("rate", [1.0, -0.8, 0.0, 0.6], 0.8, [9, 10, 8, 11], 0.1),
        // Yaw, weighted 0.4 against tilt (MC_YAW_WEIGHT), is the slow axis.
        ("attitude", [0.2, -0.15, 0.0, 0.3], 2.5, [3, 4, 8, 5], 0.01),
        // The velocity I term's overshoot too decays over seconds.
        ("velocity", [1.0, -0.5, 0.3, 0.2], 5.0, [6, 7, 8, 5], 0.1),
    ];
    for (level, step, horizon, at, tol) in cases {
        let cfg = x500_level(level, step, horizon);
        let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
        assert_eq!(f.last.status().unwrap().name(), "finished", "{level}");
        let end = f.samples.last().unwrap().state;
        for row in 0..4 {
            if level != "velocity" && row == 2 {
                continue; // z: the climb rate under the held hover thrust
            }
            let got = end[at[row]];
            assert!(
                (got - step[row] as f32).abs() < tol,
                "{level} row {row}: {got} toward {}",
                step[row]
            );
        }
        let m: std::collections::BTreeMap<_, _> = f.metrics(&cfg).into_iter().collect();
        let rise = m["x"].rise_time_s.unwrap();
        eprintln!(
            "{level}: rise x {rise:.4} s, overshoot {:?} %",
            m["x"].overshoot_pct
        );
        if level == "rate" {
            assert!(
                rise < 0.12,
                "PX4's default roll rate loop rises in {rise} s"
            );
        }
    }
}

/// The f64 model (docs/design.md §16) flies PX4's own flights as the
/// kernel does: rates within 1 mrad/s (10 through the velocity steps'
/// transients), attitude within 1 mrad, velocity within 1 mm/s.
#[test]
fn the_f64_model_flies_px4_s_own_flights() {
    for (level, step, horizon) in [
        ("rate", [1.0, -0.8, 0.0, 0.6], 0.8),
        ("attitude", [0.2, -0.15, 0.0, 0.3], 2.0),
        ("velocity", [1.0, -0.5, 0.3, 0.2], 4.0),
    ] {
        let cfg = x500_level(level, step, horizon);
        let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
        let m = quadtune::model::fly_pid(&cfg);
        let mut worst = [0.0f64; 3];
        for (s, r) in f.samples.iter().zip(&m.states) {
            for i in 0..3 {
                worst[0] = worst[0].max((s.state[6 + i] as f64 - r[6 + i]).abs());
                worst[1] = worst[1].max((s.state[3 + i] as f64 - r[3 + i]).abs());
                worst[2] = worst[2].max((s.state[9 + i] as f64 - r[9 + i]).abs());
            }
        }
        eprintln!(
            "{level}: worst velocity {:.2e} m/s, attitude {:.2e} rad, rate {:.2e} rad/s",
            worst[0], worst[1], worst[2]
        );
        assert!(worst[0] < 1e-3, "{level}: velocity {:.3e}", worst[0]);
        assert!(worst[1] < 1e-3, "{level}: attitude {:.3e}", worst[1]);
        // The velocity steps' tilting transients carry f32's rounding into
        // the rates at the few-mrad/s level (of rates near 1 rad/s).
        let rate_tol = if level == "velocity" { 1e-2 } else { 1e-3 };
        assert!(worst[2] < rate_tol, "{level}: rate {:.3e}", worst[2]);
    }
}

/// The cost's rise-time and oscillation terms count what the recorded
/// flight shows: the 10 → 90 % rise within a step of the step metrics',
/// the swings past the band as counted here from the samples, and the
/// cost grows by exactly their weighted sum.
#[test]
fn the_rise_and_oscillation_terms_count_what_the_record_shows() {
    let mut cfg = x500_level("rate", [1.0, 0.0, 0.0, 0.0], 0.8);
    // A roll rate P five times PX4's makes it ring.
    cfg.px4.values.insert("MC_ROLLRATE_P".into(), 0.5);
    cfg.px4.values.insert("MC_ROLLRATE_K".into(), 2.0);
    cfg.cost.penalties.overshoot_limit = 0.02;
    cfg.cost.penalties.saturation = 1e-9; // on, so the slots are kept
    cfg.validate().unwrap();
    let plain = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    cfg.cost.penalties.rise_time = 3.0;
    cfg.cost.penalties.oscillation = 0.25;
    let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let (rise_slot, cross_slot) = (
        quadtune::kernel::state::RISE,
        quadtune::kernel::state::CROSSINGS,
    );
    let rise = f.last.firmware[rise_slot] as f64;
    let m: std::collections::BTreeMap<_, _> = f.metrics(&cfg).into_iter().collect();
    let want = m["x"].rise_time_s.unwrap();
    assert!(
        (rise - want).abs() <= 2.0 * cfg.sim.dt,
        "kernel {rise} s, metrics {want} s"
    );
    // Swings of the roll rate error past ±2 % of the step, alternating.
    let (band, mut side, mut swings) = (0.02f32, -1, 0u32);
    for s in f.samples.iter().filter(|s| s.t >= 0.1) {
        let v = s.state[9] - 1.0;
        if v > band && side < 0 {
            side = 1;
            swings += 1;
        } else if v < -band && side > 0 {
            side = -1;
            swings += 1;
        }
    }
    let n = f.last.firmware[cross_slot];
    assert_eq!(n.abs() as u32, swings, "the kernel's signed count {n}");
    assert!(swings >= 3, "P·K = 1.0 rings: {swings} swings");
    let extra = 3.0 * rise as f32 + 0.25 * (swings - 1) as f32;
    let grown = f.last.cost - plain.last.cost;
    assert!(
        (grown - extra).abs() < 1e-4 * extra.max(1.0),
        "cost grew by {grown}, terms {extra}"
    );
    assert_eq!(
        plain.last.firmware[rise_slot], f.last.firmware[rise_slot],
        "the slots do not depend on the weights"
    );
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
    let cfg =
        Config::from_toml_str("[reference]\nlevel = \"rate\"\nz = { step = 0.0 }\n", "t").unwrap();
    let e = cfg.check_cascade().unwrap_err().to_string();
    assert!(
        e.contains("reference.level = \"rate\" feeds a setpoint into PX4's cascade below its position loop; the paper cascade flies position setpoints"),
        "{e}"
    );
    // Over the x500 (the file's keys over the airframe's, as --airframe
    // with --config lays them) PX4's cascade flies it.
    let cfg = Config::default()
        .with_airframe("x500")
        .unwrap()
        .overlaid_toml("[reference]\nlevel = \"rate\"\nz = { step = 0.0 }\n", "t")
        .unwrap();
    cfg.check_cascade().unwrap();
    let e = refusal(
        "[sim]\ndt = 0.00125\n[controller]\ncascade = \"px4\"\n[reference]\nlevel = \"attitude\"\n",
    );
    assert!(e.contains("reference.z: at the attitude level the thrust is held at hover, so reference.z must not step, ramp or oscillate"), "{e}");
    let e = refusal("[reference]\nlevel = \"yaw\"\n");
    assert!(
        e.contains("unknown reference level 'yaw' (expected: position, velocity, attitude, rate)"),
        "{e}"
    );
    let e = refusal("[space]\npx4_loops = [\"rates\"]\n");
    assert!(
        e.contains(
            "space.px4_loops: unknown loop 'rates' (expected: position, velocity, attitude, rate)"
        ),
        "{e}"
    );
    let e = refusal("[px4]\nMC_ROLRATE_P = 0.1\n");
    assert!(
        e.contains("px4.MC_ROLRATE_P: not a parameter of PX4's multicopter cascade"),
        "{e}"
    );
}

/// The committed metadata table (tests/data/px4_params.tsv, typed from
/// PX4's *_params.yaml at the commits it names): name → (MAV type, default,
/// min, max).
fn metadata() -> std::collections::BTreeMap<String, (u32, f64, Option<f64>, Option<f64>)> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/px4_params.tsv"
    ))
    .unwrap();
    let num = |s: &str| (s != "-").then(|| s.parse::<f64>().unwrap());
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            let ty = match f[1] {
                "float" => 9,
                "int32" | "boolean" => 6,
                t => panic!("yaml type {t}"),
            };
            (
                f[0].to_string(),
                (ty, f[2].parse().unwrap(), num(f[3]), num(f[4])),
            )
        })
        .collect()
}

/// Every catalogued parameter is in PX4's metadata with its type, default
/// and range, and the `px4` space searches each gain in that range, log
/// scale only where it starts above 0, from the airframe's defaults.
#[test]
fn the_catalogue_and_the_space_are_px4_s_metadata() {
    let table = metadata();
    for p in quadtune::config::px4::PARAMS {
        let (ty, default, min, max) = table[p.name];
        assert_eq!(p.ty.mav_type(), ty, "{}", p.name);
        assert_eq!(p.default, default, "{}", p.name);
        if p.name != "MPC_ACC_DECOUPLE" {
            assert_eq!((p.min, p.max), (min, max), "{}", p.name);
        }
    }
    let cfg = x500([0.0; 3], 0.0, 1.0);
    let sp = quadtune::tune::space::Space::px4(&cfg).unwrap();
    assert_eq!(sp.dim(), 20, "26 gains, the six pitch gains tied to roll");
    let names = sp.names();
    let x0 = sp.x0();
    for (d, name) in names.iter().enumerate() {
        let (_, default, min, max) = table[name.as_str()];
        let min = min.unwrap();
        if min > 0.0 {
            assert_eq!(
                (sp.lower[d], sp.upper[d]),
                (min.ln(), max.unwrap().ln()),
                "{name}"
            );
            assert!((x0[d].exp() - default).abs() < 1e-12, "{name}");
        } else {
            assert_eq!(sp.lower[d], min, "{name}");
            assert_eq!(x0[d], default, "{name}");
        }
    }
    let mut untied = cfg.clone();
    untied.space.px4_tied = false;
    assert_eq!(
        quadtune::tune::space::Space::px4(&untied).unwrap().dim(),
        26
    );
    // x0 flies PX4's defaults for the airframe bit for bit.
    let (_, ctl) = sp.flown(&[x0]).unwrap();
    assert_eq!(ctl[0].firmware, FlightParams::pid(&cfg).firmware);
}

/// A small PX4 tune: the px4 space swarmed, results.json with every tuned
/// gain by its PX4 name; the QGroundControl file exported from it read as
/// QGC reads it (header, TABs, types from PX4's metadata, the f32 values
/// flown); `simulate --from` and `simulate --params FILE.params` fly the
/// swarm's recorded cost bit for bit.
#[test]
fn a_px4_tune_exports_a_qgroundcontrol_file_that_flies_its_cost() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = common::write_config(
        dir.path(),
        "px4.toml",
        "[sim]\nhorizon = 3.0\n[pso]\nparticles = 8\niterations = 2\n",
    );
    let out = dir.path().join("out");
    let o = common::tune_cmd(&cfg, &out, &["--airframe", "x500", "--device", "cpu"]);
    assert_ok(&o);
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(r["cascade"], "px4");
    assert_eq!(r["dimensions"], 20);
    let s = &r["swarms"]["PSO-PX4 (nominal)"];
    let fw = s["firmware"].as_object().unwrap();
    assert_eq!(fw.len(), 26, "every gain, both of a tied pair");
    assert_eq!(
        fw["MC_ROLLRATE_P"], fw["MC_PITCHRATE_P"],
        "roll and pitch tied"
    );
    assert!(s["best_cost"].as_f64().unwrap() <= r["defaults_cost"].as_f64().unwrap());
    // table.md and report.html: every tuned parameter against the x500's
    // default, the tuned value results.json's f32.
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("tuned against its defaults"),
        "report.html has the diff"
    );
    for (name, v) in fw {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("{name} not in table.md"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let default = Config::default()
            .with_airframe("x500")
            .unwrap()
            .px4
            .get(name) as f32;
        assert_eq!(cells[2].parse::<f32>().unwrap(), default, "{row}");
        assert_eq!(
            cells[3].parse::<f32>().unwrap(),
            v.as_f64().unwrap() as f32,
            "{row}"
        );
        let same = cells[2] == cells[3];
        assert_eq!(cells[4] == "=", same, "{row}");
        assert!(
            html.contains(&format!("<td>{name}</td>")),
            "{name} in report.html"
        );
    }
    let exp = dir.path().join("exp");
    let o = quadtune(&[
        "export",
        "--controller",
        "pso-px4",
        "--format",
        "px4",
        "--from",
        out.to_str().unwrap(),
        "--out",
        exp.to_str().unwrap(),
    ]);
    assert_ok(&o);
    // Read as QGroundControl's ParameterManager reads a .params file.
    let text = std::fs::read_to_string(exp.join("px4.params")).unwrap();
    assert!(
        text.starts_with(
            "# Onboard parameters for Vehicle 1\n#\n# Stack: PX4 Pro\n# Vehicle: Multi-Rotor\n"
        ),
        "{text}"
    );
    assert!(text.contains("\n# Vehicle-Id Component-Id Name Value Type\n"));
    let table = metadata();
    let mut rows = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = line.split('\t').collect();
        assert_eq!(f.len(), 5, "{line:?}");
        assert_eq!((f[0], f[1]), ("1", "1"));
        let (ty, ..) = table[f[2]];
        assert_eq!(f[4].parse::<u32>().unwrap(), ty, "{line}");
        let decimals = f[3].split('.').nth(1).unwrap().len();
        assert_eq!(decimals, 18, "QGC writes 18 decimals: {line}");
        let flown = fw[f[2]].as_f64().unwrap() as f32;
        assert_eq!(
            f[3].parse::<f32>().unwrap().to_bits(),
            flown.to_bits(),
            "{line}"
        );
        rows += 1;
    }
    assert_eq!(rows, 26, "only what quadtune tuned");
    let shell = std::fs::read_to_string(exp.join("px4_params.txt")).unwrap();
    let kp = fw["MC_ROLLRATE_P"].as_f64().unwrap() as f32;
    assert!(
        shell.contains(&format!("\nparam set MC_ROLLRATE_P {kp:?}\n")),
        "{shell}"
    );
    assert!(shell.ends_with("param save\n"));
    let sim = dir.path().join("sim");
    let cost_of = |args: &[&str]| {
        let mut v = vec!["simulate", "--out", sim.to_str().unwrap()];
        v.extend_from_slice(args);
        let o = quadtune(&v);
        assert_ok(&o);
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(sim.join("metrics.json")).unwrap()).unwrap();
        (m["cost"].as_f64().unwrap() as f32).to_bits()
    };
    let best = (s["best_cost"].as_f64().unwrap() as f32).to_bits();
    assert_eq!(
        cost_of(&["--from", out.to_str().unwrap(), "--controller", "pso-px4"]),
        best
    );
    let params = exp.join("px4.params");
    assert_eq!(
        cost_of(&[
            "--config",
            cfg.to_str().unwrap(),
            "--airframe",
            "x500",
            "--controller",
            "px4",
            "--params",
            params.to_str().unwrap()
        ]),
        best,
        "the exported file flies the tuned cost"
    );
    let bad = dir.path().join("bad.params");
    std::fs::write(&bad, "# x\n1\t1\tMC_ROLLRATE_P\t0.1\t6\n").unwrap();
    let o = quadtune(&[
        "simulate",
        "--airframe",
        "x500",
        "--params",
        bad.to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert_bad_input(&o, "MC_ROLLRATE_P is MAV_PARAM_TYPE 9, not 6");
}

/// The robust preset, reduced: the nominal and robust swarms, PX4's
/// defaults and both tuned controllers on the held-out set (paired) and
/// the PX4-scale stress set.
#[test]
fn the_px4_robust_preset_tunes_and_validates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = quadtune(&[
        "tune",
        "--preset",
        "px4-robust",
        "--particles",
        "6",
        "--iterations",
        "2",
        "--ensemble",
        "3",
        "--holdout",
        "6",
        "--device",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(r["airframe"], "x500");
    let h = r["holdout"].as_object().unwrap();
    let names: Vec<&str> = h.keys().map(String::as_str).collect();
    assert_eq!(names, ["PSO-PX4 (nominal)", "PSO-PX4 (robust)", "PX4"]);
    assert!(h.values().all(|v| v["scenarios"] == 6));
    let stress = r["stress"].as_object().unwrap();
    assert_eq!(
        stress.len(),
        quadtune::ensemble::stress::PX4_STRESS_CASES.len()
    );
    assert!(stress
        .values()
        .all(|per| per.as_object().unwrap().len() == 3));
}

/// `space.px4_loops = ["rate"]`: the rate loop alone (PX4 autotune's
/// scope): only MC_*RATE_* gains, pitch tied to roll, every other gain
/// at the airframe's default.
#[test]
fn the_rate_loop_alone_is_autotune_s_scope() {
    let mut cfg = Config::default().with_airframe("x500").unwrap();
    cfg.space.px4_loops = vec!["rate".into()];
    cfg.validate().unwrap();
    let sp = quadtune::tune::space::Space::px4(&cfg).unwrap();
    let names = sp.names();
    assert_eq!(
        names.len(),
        10,
        "roll (pitch tied) and yaw P, I, D, FF, K: {names:?}"
    );
    assert!(names.iter().all(|n| n.contains("RATE_")), "{names:?}");
    let values = sp.firmware_values(&sp.x0());
    assert_eq!(values.len(), 15, "both of each tied pair");
    for (name, v) in values {
        assert_eq!(v, cfg.px4.get(&name) as f32, "{name} at x0 is the default");
    }
}
