//! `quadtune identify` on logs whose truth is known (docs/identify.md):
//! `synth-log` flies the f64 model of the firmware's cascade on a hidden
//! vehicle (+20 % mass, 0.9× thrust, 1.5× motor lag, Jx 1.15×, Jy 0.9×)
//! with sensor noise, a gyro bias, a one-sample input delay, jittered time
//! stamps and a dropout, and writes it as a ULog (PX4, x500) or a CSV
//! (Crazyflie). identify must recover thrust/mass within 3 %, Jx and Jy
//! within 10 %, the motor time constant within 20 % and the delay within
//! one sample, and its held-out windows must fit at least twice as well as
//! the base airframe's. The ULog writer is read back by pyulog, PX4's own
//! parser, and so is quadtune's reader.

mod common;
use common::{assert_bad_input, assert_ok, quadtune};
use std::path::Path;

const TRUTH: &str = "[truth]\nmass_scale = 1.2\nthrust_coeff_scale = 0.9\nmotor_tau_scale = 1.5\ninertia_scale = [1.15, 0.9, 1.0]\ndrag_coeff_scale = 1.0\narm_length_scale = 1.0\n";
/// A smaller bootstrap than the default, for CI's two cores.
const QUICK: &str = "[identify]\nbootstrap = 4\nbootstrap_iterations = 20\n";

fn param(v: &serde_json::Value, name: &str) -> (f64, f64) {
    let p = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no parameter {name}"));
    (
        p["base"].as_f64().unwrap(),
        p["identified"].as_f64().unwrap(),
    )
}

/// Synthesises, identifies, and checks the truth's tolerances.
fn recovers(airframe: &str, file: &str, base_mass: f64, sample: f64) {
    let dir = tempfile::tempdir().unwrap();
    let truth = common::write_config(dir.path(), "truth.toml", TRUTH);
    let quick = common::write_config(dir.path(), "quick.toml", QUICK);
    let log = dir.path().join(file);
    assert_ok(&quadtune(&[
        "synth-log",
        "--airframe",
        airframe,
        "--config",
        truth.to_str().unwrap(),
        "--out",
        log.to_str().unwrap(),
    ]));
    let out = dir.path().join("id");
    let mass = format!("{}", base_mass * 1.2);
    let o = quadtune(&[
        "identify",
        "--log",
        log.to_str().unwrap(),
        "--airframe",
        airframe,
        "--mass",
        &mass,
        "--config",
        quick.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    for f in [
        "airframe.toml",
        "ensemble.toml",
        "report.html",
        "identify.json",
    ] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("identify.json")).unwrap()).unwrap();
    let rel = |name: &str, truth_factor: f64| {
        let (base, id) = param(&v, name);
        ((id / (base * truth_factor)) - 1.0).abs()
    };
    let tm = rel("thrust/mass", 0.9 / 1.2);
    assert!(tm < 0.03, "{airframe}: thrust/mass off by {tm}");
    for (n, f) in [("Jx", 1.15), ("Jy", 0.9)] {
        let e = rel(n, f);
        assert!(e < 0.10, "{airframe}: {n} off by {e}");
    }
    let tau = rel("tau_up", 1.5);
    assert!(tau < 0.20, "{airframe}: motor time constant off by {tau}");
    let (_, delay) = param(&v, "delay");
    assert!(
        (delay - sample).abs() <= sample,
        "{airframe}: delay {delay} s, truth one sample of {sample} s"
    );
    let held = &v["cost"]["held_out"];
    let ratio = held["ratio"].as_f64().unwrap();
    assert!(
        ratio <= 0.5,
        "{airframe}: held-out identified/base = {ratio}"
    );
    // The identified airframe flies as --airframe, its ensemble as --config.
    let sim = dir.path().join("sim");
    assert_ok(&quadtune(&[
        "simulate",
        "--airframe",
        out.join("airframe.toml").to_str().unwrap(),
        "--config",
        out.join("ensemble.toml").to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
    ]));
}

#[test]
fn identifies_an_x500_from_a_ulog() {
    // PX4's rate loop (400 Hz) is the log's motor rate.
    recovers("x500", "x500.ulg", 2.0643077, 1.0 / 400.0);
}

#[test]
fn identifies_a_crazyflie_from_a_csv() {
    // The Crazyflie's attitude loop (500 Hz) is the log's motor rate.
    recovers("crazyflie21", "cf.csv", 0.029, 1.0 / 500.0);
}

fn synth(dir: &Path, airframe: &str, file: &str, extra: &[&str]) -> std::path::PathBuf {
    let log = dir.join(file);
    let mut args = vec![
        "synth-log",
        "--airframe",
        airframe,
        "--out",
        log.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    assert_ok(&quadtune(&args));
    log
}

fn identify_err(log: &Path, airframe: &str, out: &Path, needle: &str) {
    let o = quadtune(&[
        "identify",
        "--log",
        log.to_str().unwrap(),
        "--airframe",
        airframe,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad_input(&o, needle);
    assert!(!out.exists(), "nothing written on an error");
}

#[test]
fn bad_logs_get_one_line_errors_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("id");
    // A CSV without a required column.
    let cf = synth(dir.path(), "crazyflie21", "cf.csv", &["--seconds", "6"]);
    let text = std::fs::read_to_string(&cf).unwrap();
    let cut: String = text
        .lines()
        .map(|l| l.rsplitn(2, ',').nth(1).unwrap_or("").to_string() + "\n")
        .collect();
    let no_vz = dir.path().join("no_vz.csv");
    std::fs::write(&no_vz, cut).unwrap();
    identify_err(&no_vz, "crazyflie21", &out, "no column vz");
    // A NaN gyro sample in the air.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let row = lines.len() / 2;
    let cells: Vec<&str> = lines[row].split(',').collect();
    let mut cells: Vec<String> = cells.iter().map(|s| s.to_string()).collect();
    cells[5] = "nan".into();
    lines[row] = cells.join(",");
    let nan = dir.path().join("nan.csv");
    std::fs::write(&nan, lines.join("\n")).unwrap();
    identify_err(&nan, "crazyflie21", &out, "column p is nan");
    // Too little airborne time.
    let short = synth(dir.path(), "crazyflie21", "short.csv", &["--seconds", "3"]);
    identify_err(
        &short,
        "crazyflie21",
        &out,
        "identification needs at least 3 s",
    );
    // A ULog logged too slowly: the profile to log with.
    let slow = synth(
        dir.path(),
        "x500",
        "slow.ulg",
        &["--seconds", "6", "--rate", "50"],
    );
    identify_err(&slow, "x500", &out, "SDLOG_PROFILE");
    // A ULog without the attitude topic.
    let x5 = synth(dir.path(), "x500", "x5.ulg", &["--seconds", "6"]);
    let mut bytes = std::fs::read(&x5).unwrap();
    let at = bytes
        .windows(16)
        .position(|w| w == b"vehicle_attitude")
        .unwrap();
    // Rename the topic everywhere it appears: its format and subscription.
    while let Some(p) = bytes.windows(16).position(|w| w == b"vehicle_attitude") {
        bytes[p..p + 16].copy_from_slice(b"vehicle_xttitude");
    }
    assert!(at > 0);
    let no_att = dir.path().join("no_att.ulg");
    std::fs::write(&no_att, bytes).unwrap();
    identify_err(&no_att, "x500", &out, "no vehicle_attitude");
    // Not a log at all.
    let junk = dir.path().join("junk.ulg");
    std::fs::write(&junk, b"not a ulog").unwrap();
    identify_err(&junk, "x500", &out, "no ULog header");
}

/// The python that has pyulog: CI's venv, or this checkout's.
fn pyulog_python() -> Option<std::path::PathBuf> {
    let venv = std::env::var_os("QUADTUNE_PY_VENV")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/python-venv"));
    let py = venv.join("bin/python");
    let ok = std::process::Command::new(&py)
        .args(["-c", "import pyulog"])
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(py)
}

#[test]
fn pyulog_reads_the_writer_and_agrees_with_the_reader() {
    let Some(py) = pyulog_python() else {
        if std::env::var_os("CI").is_some() {
            panic!("CI: no python with pyulog (QUADTUNE_PY_VENV)");
        }
        eprintln!("skipping: no python with pyulog (the Python tests' venv installs it)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let log = synth(dir.path(), "x500", "x5.ulg", &["--seconds", "6"]);
    let script = r#"
import json, sys
from pyulog import ULog
u = ULog(sys.argv[1])
out = {"params": u.initial_parameters, "topics": {}}
for d in u.data_list:
    out["topics"][d.name] = {k: [None if x != x else float(x) for x in v] for k, v in d.data.items()}
print(json.dumps(out))
"#;
    let o = std::process::Command::new(&py)
        .args(["-c", script, log.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let py: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ours = quadtune::identify::log::ulog::Ulog::read(&log, 1 << 30).unwrap();
    assert_eq!(
        py["params"]["THR_MDL_FAC"].as_f64(),
        ours.params.get("THR_MDL_FAC").copied()
    );
    let topics = py["topics"].as_object().unwrap();
    assert_eq!(topics.len(), 4);
    for (name, fields) in topics {
        let fields = fields.as_object().unwrap();
        let names: Vec<&str> = fields
            .keys()
            .filter(|k| *k != "timestamp")
            .map(String::as_str)
            .collect();
        let t = ours.topic(name, 0, &names).unwrap();
        let ts = fields["timestamp"].as_array().unwrap();
        assert_eq!(ts.len(), t.timestamp.len(), "{name}");
        for (i, n) in names.iter().enumerate() {
            for (k, v) in fields[*n].as_array().unwrap().iter().enumerate() {
                let a = v.as_f64();
                let b = t.values[k][i];
                // JSON has no NaN: pyulog's NaN arrives as null.
                match a {
                    Some(a) => assert_eq!(a.to_bits(), b.to_bits(), "{name}.{n}[{k}]"),
                    None => assert!(b.is_nan(), "{name}.{n}[{k}]"),
                }
            }
        }
    }
}
