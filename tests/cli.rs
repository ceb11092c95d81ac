//! The command line: outputs, determinism, and every bad input's message and exit status.

mod common;
use common::{assert_bad_input, assert_ok, quadtune, read, stderr, stdout, write_config};

/// Runs `simulate` with `body` as the config file; expects exit 2 and `needle` in one stderr line.
fn rejects(body: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "bad.toml", body);
    let out = dir.path().join("out");
    let o = quadtune(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad_input(&o, needle);
    assert!(!out.exists(), "nothing may be written for bad input");
}

#[test]
fn malformed_configs_are_rejected_with_the_field_named() {
    rejects("[plant]\nbogus = 1\n", "unknown field `plant.bogus`");
    rejects(
        "[plant]\nmass = \"heavy\"\n",
        "plant.mass must be a number, got a string",
    );
    rejects(
        "[plant]\nmass = nan\n",
        "plant.mass must be a finite positive number, got NaN",
    );
    rejects(
        "[plant]\njx = inf\n",
        "plant.jx must be a finite positive number",
    );
    rejects(
        "[sim]\ndt = -0.001\n",
        "sim.dt must be a finite positive number, got -0.001",
    );
    rejects(
        "[sim]\nhorizon = -3.0\n",
        "sim.horizon must be a finite positive number, got -3",
    );
    rejects(
        "[sim]\nhorizon = 0.0001\n",
        "sim.horizon (0.0001) must be at least one step",
    );
    rejects(
        "[reference]\ninitial = [0.0, 0.0]\n",
        "reference.initial must have 4 elements, got 2",
    );
    rejects(
        "[reference.x]\nstep = nan\n",
        "reference.x.step must be a finite number",
    );
    rejects(
        "[cost]\naggregate = \"median\"\n",
        "cost.aggregate \"median\": expected \"mean\", \"max\"",
    );
    rejects(
        "[cost.weights]\nx = -1.0\n",
        "cost.weights.x must be a finite number ≥ 0",
    );
    rejects(
        "[pid]\nderivative_filter = 5000.0\n",
        "pid.derivative_filter × sim.dt",
    );
    rejects("[plant\nmass = 1\n", "line 1");
    rejects(
        "[payload]\ndelta = -1.5\n",
        "payload.delta must be greater than -1",
    );
}

#[test]
fn missing_config_file_is_a_clear_error() {
    let o = quadtune(&["simulate", "--config", "/nonexistent/quadtune.toml"]);
    assert_bad_input(&o, "cannot read config file /nonexistent/quadtune.toml");
}

#[test]
fn bad_flags_are_rejected() {
    let o = quadtune(&[
        "simulate",
        "--payload",
        "-2",
        "--out",
        "/tmp/quadtune-never",
    ]);
    assert_bad_input(&o, "payload.delta must be greater than -1");
    let o = quadtune(&["simulate", "--controller", "lqr"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("invalid value 'lqr'"));
    // Budget-like numbers: refused in one line, before anything is written.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o_str = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["tune", "--threads", "100000"],
            "at most 1024 CPU threads",
        ),
        (
            vec!["tune", "--particles", "0"],
            "pso.particles must be at least 1",
        ),
        (
            vec!["tune", "--iterations", "0"],
            "pso.iterations must be at least 1",
        ),
        (
            vec!["study", "--seeds", "0"],
            "study.seeds must be at least 1",
        ),
        (
            vec!["study", "--flights", "0"],
            "study.flights must be at least 1",
        ),
        (
            vec!["simulate", "--csv-every", "0"],
            "--csv-every must be at least 1",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["--out", o_str]);
        assert_bad_input(&quadtune(&a), needle);
        assert!(!out.exists(), "{args:?} wrote {o_str}");
    }
    for (args, needle) in [
        (
            vec!["--evals", "0"],
            "--evals 0 is less than one CMA-ES batch",
        ),
        (
            vec!["--optimizer", "pso", "--particles", "0"],
            "pso.particles must be at least 1",
        ),
        (vec!["--target", "nan"], "--target must be a finite number"),
        (vec!["--target", "inf"], "--target must be a finite number"),
        (vec!["--tol=-1"], "--tol must be a finite number ≥ 0"),
        (
            vec!["--tol", "1e-9", "--tol-window", "0"],
            "--tol-window must be at least 1",
        ),
        (vec!["--dim", "0"], "--dim must be in 1..=10000"),
    ] {
        let mut a = vec!["optimize", "--function", "sphere"];
        a.extend(args);
        assert_bad_input(&quadtune(&a), needle);
    }
    for args in [
        vec!["bench", "--steps", "0"],
        vec!["bench", "--particles", "0"],
        vec!["bench", "--ensemble", "0"],
        vec!["verify", "--ensemble", "0"],
    ] {
        assert_bad_input(&quadtune(&args), "must be at least 1");
    }
}

/// `optimize --tol`: stops once the best value stalls, and says so.
#[test]
fn optimize_stops_on_tolerance_and_says_why() {
    let o = quadtune(&[
        "optimize",
        "--function",
        "rastrigin",
        "--optimizer",
        "pso",
        "--tol",
        "1e-9",
        "--tol-window",
        "5",
        "--evals",
        "100000",
        "--json",
    ]);
    assert_ok(&o);
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["stop"], "tolerance", "{r}");
    assert!(r["evals"].as_u64().unwrap() < 100_000, "{r}");
}

#[test]
fn config_prints_the_defaults_and_reads_them_back() {
    let o = quadtune(&["config"]);
    assert!(o.status.success());
    let text = stdout(&o);
    assert_eq!(text, quadtune::config::DEFAULT_TOML);
    let dir = tempfile::tempdir().unwrap();
    let p = write_config(
        dir.path(),
        "c.toml",
        &text.replace("mass = 0.65", "mass = 0.70"),
    );
    let o = quadtune(&["config", "--config", p.to_str().unwrap()]);
    assert_ok(&o);
    assert!(stdout(&o).contains("mass = 0.7"));
}

/// `simulate` with a payload: the files are complete and say what the
/// flight did — the PID's x overshoot as the README states it (5.12 %), x
/// settled on its 0.1 m reference, z knocked down by the payload at 15 s.
#[test]
fn simulate_writes_metrics_trajectory_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let o = quadtune(&[
        "simulate",
        "--payload",
        "0.15",
        "--payload-at",
        "15",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let m: serde_json::Value = serde_json::from_slice(&read(&a.join("metrics.json"))).unwrap();
    for ch in ["x", "y", "z", "phi", "theta", "psi"] {
        let c = &m["channels"][ch];
        for key in ["overshoot_pct", "rise_time_s", "settling_time_s", "itae"] {
            assert!(c.get(key).is_some(), "{ch}.{key} missing");
        }
    }
    let mp = m["channels"]["x"]["overshoot_pct"].as_f64().unwrap();
    assert!((mp - 5.12).abs() < 0.01, "x overshoot {mp}");
    assert_eq!(m["status"], "finished");
    let csv = String::from_utf8(read(&a.join("trajectory.csv"))).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 34);
    assert_eq!((header[27], header[33]), ("omega1[rad/s]", "wind_z[m/s]"));
    assert_eq!((header[0], header[1], header[3]), ("t[s]", "x[m]", "z[m]"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3000);
    let at = |t: f64| &rows[(t * 100.0) as usize];
    assert!(
        (at(29.99)[1] - 0.1).abs() < 1e-3,
        "x at the end {}",
        at(29.99)[1]
    );
    assert!(
        at(15.5)[3] < at(14.9)[3] - 1e-3,
        "the payload must pull z down"
    );
    assert!(read(&a.join("figures/response_x.png")).starts_with(b"\x89PNG"));
    assert!(read(&a.join("figures/rotors.png")).starts_with(b"\x89PNG"));
    assert!(read(&a.join("figures/wind.png")).starts_with(b"\x89PNG"));
    // Without lag the rotors are at their command: near hover, within ω_max.
    let hover = (0.65f64 * 9.81 / (4.0 * 3.13e-5)).sqrt();
    assert!(
        (rows[3][27] - hover).abs() < 5.0,
        "ω1 {} vs hover {hover}",
        rows[3][27]
    );
    // No temporary files are left behind.
    assert!(std::fs::read_dir(&a).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with('.')));
}
