//! Issue 16: the tuned controller on its own and exported to C99 — the
//! Rust controller flies the tuned flight's ITAE on the f64 plant, the
//! exported C computes the same bits over a 30 s noisy flight, flies the
//! same closed loop, loads JSON parameters with their checksum, and bad
//! `--from` directories get one-line errors.

mod common;

use common::{assert_bad_input, assert_ok, quadtune, read, small_config, tune_cmd};
use quadtune::config::Config;
use quadtune::controllers::Controller;
use quadtune::export::closed_loop::{fly, Exchange};
use quadtune::export::layout::{checksum, LAYOUT_VERSION, PARAMS_LEN};
use quadtune::export::{from_tune_output, params_file, Command, Onboard, Params};
use quadtune::sim::record::fly_recorded;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::OnceLock;

/// One small `tune` (30 s flights, every search space) shared by the tests.
fn tuned() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let cfg = small_config(&dir, 30.0, 8, 2);
        let out = dir.join("out");
        assert_ok(&tune_cmd(&cfg, &out, &["--device", "cpu"]));
        out
    })
}

fn str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The same flight with sensor noise on every measured channel.
fn noisy(cfg: &Config) -> Config {
    let mut c = cfg.clone();
    let s = &mut c.noise.sigma;
    (s.x, s.y, s.z, s.phi, s.theta, s.psi, s.vz) = (0.005, 0.005, 0.005, 0.002, 0.002, 0.002, 0.01);
    c.noise.seed = 7;
    c
}

fn rust_loop(cfg: &Config, params: &Params) -> quadtune::export::closed_loop::LoopFlight {
    let mut c = Onboard::new(params).unwrap();
    fly(cfg, &mut |m, r, dt| Ok(c.step(m, r, dt))).unwrap()
}

/// Exports `which` as C into a fresh directory and compiles it with the
/// test harness: `cc -std=c99 -O2 -ffp-contract=off`, no libm.
fn compiled(which: &str) -> PathBuf {
    let dir = tempfile::tempdir().unwrap().keep();
    let src = dir.join("src");
    assert_ok(&quadtune(&[
        "export",
        "--from",
        str(tuned()),
        "--controller",
        which,
        "--format",
        "c",
        "--out",
        str(&src),
    ]));
    let header = std::fs::read_to_string(src.join("quadtune_controller.h")).unwrap();
    assert!(
        header.contains("QT_STATE_LEN 17") && header.contains("rad/s"),
        "{header}"
    );
    let exe = dir.join("harness");
    let harness = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/harness.c");
    let out = std::process::Command::new("cc")
        .args([
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
        ])
        .arg("-I")
        .arg(&src)
        .arg(&harness)
        .arg(src.join("quadtune_controller.c"))
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("a C compiler (cc) is installed: .ci/run installs gcc");
    assert!(
        out.status.success(),
        "cc: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

fn record(e: &Exchange) -> Vec<u8> {
    let mut v: Vec<f32> = e.meas.to_vec();
    v.extend_from_slice(&e.reference);
    v.push(e.dt);
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn words(bytes: &[u8]) -> Vec<u32> {
    bytes
        .chunks(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

fn out_words(c: &Command) -> Vec<u32> {
    c.u.iter().chain(&c.omega).map(|v| v.to_bits()).collect()
}

/// Feeds every recorded step to the C harness at once; returns its words.
fn run_c(exe: &Path, args: &[&str], steps: &[Exchange]) -> (Vec<u32>, String) {
    let mut child = std::process::Command::new(exe)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let input: Vec<u8> = steps.iter().flat_map(record).collect();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || stdin.write_all(&input).unwrap());
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        words(&out.stdout),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn exported_c_is_bit_identical_to_the_rust_controller_over_a_noisy_30_s_flight() {
    for which in [
        Controller::Pid,
        Controller::AnfisI,
        Controller::PsoAnfisI,
        Controller::PsoPid,
        Controller::PsoAnfis,
    ] {
        let sel = from_tune_output(tuned(), which, None).unwrap();
        let flight = rust_loop(&noisy(&sel.cfg), &sel.params);
        assert_eq!(flight.steps.len(), 30_000);
        let key = which.key();
        let (got, _) = run_c(&compiled(key), &[], &flight.steps);
        let want: Vec<u32> = flight
            .steps
            .iter()
            .flat_map(|s| out_words(&s.out))
            .collect();
        assert_eq!(got.len(), want.len(), "{key}: one answer per step");
        if let Some(i) = (0..want.len()).find(|&i| got[i] != want[i]) {
            panic!(
                "{key}: step {} word {}: C {:e}, Rust {:e}",
                i / 8,
                i % 8,
                f32::from_bits(got[i]),
                f32::from_bits(want[i])
            );
        }
    }
}

/// A C controller in lockstep with the plant, one step per exchange.
struct Lockstep {
    child: Child,
    out: std::io::BufReader<std::process::ChildStdout>,
}

impl Lockstep {
    fn step(&mut self, m: &[f32; 12], r: &[f32; 4], dt: f32) -> Command {
        let e = Exchange {
            meas: *m,
            reference: *r,
            dt,
            out: Command {
                u: [0.0; 4],
                omega: [0.0; 4],
            },
        };
        self.child
            .stdin
            .as_mut()
            .unwrap()
            .write_all(&record(&e))
            .unwrap();
        self.child.stdin.as_mut().unwrap().flush().unwrap();
        let mut b = [0u8; 32];
        self.out.read_exact(&mut b).unwrap();
        let w = words(&b);
        let f = |i: usize| f32::from_bits(w[i]);
        Command {
            u: [f(0), f(1), f(2), f(3)],
            omega: [f(4), f(5), f(6), f(7)],
        }
    }
}

#[test]
fn the_rust_and_c_controllers_fly_the_tuned_itae_on_the_f64_plant() {
    for which in [
        Controller::Pid,
        Controller::PsoAnfisI,
        Controller::PsoPid,
        Controller::PsoAnfis,
    ] {
        let sel = from_tune_output(tuned(), which, None).unwrap();
        let kernel = fly_recorded(&sel.fp, &sel.gains).itae();
        let rust = rust_loop(&sel.cfg, &sel.params);
        // The Rust controller sees absolute f32 positions (ulp 7e-9 m at
        // 0.1 m) where the kernel flies errors relative to the reference, so
        // its loops carry that quantisation through two derivative filters
        // (N = 100/s), more so at the tuned controllers' high gains: x, y, z
        // within 2 % (measured 0.05–0.2 % for the PID, up to 1.1 % tuned);
        // ψ, whose ITAE is near that noise level, within 1e-5 s²·rad.
        for (i, ch) in [0, 1, 2, 5].into_iter().enumerate() {
            let (k, r) = (kernel[ch], rust.itae[i]);
            eprintln!(
                "{} channel {ch}: kernel {k:e}, closed loop {r:e}, rel {:e}",
                which.name(),
                (r - k) / k
            );
            let ok = if ch == 5 {
                (r - k).abs() < 1e-5
            } else {
                ((r - k) / k).abs() < 0.02
            };
            assert!(
                ok,
                "{}: channel {ch}: kernel ITAE {k} vs closed loop {r}",
                which.name()
            );
        }
        if which == Controller::PsoAnfisI {
            // The C controller in lockstep with the plant flies the same loop, bit for bit.
            let exe = compiled("pso-anfis-i");
            let mut child = std::process::Command::new(&exe)
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .spawn()
                .unwrap();
            let out = std::io::BufReader::new(child.stdout.take().unwrap());
            let mut c = Lockstep { child, out };
            let flight = fly(&sel.cfg, &mut |m, r, dt| Ok(c.step(m, r, dt))).unwrap();
            assert_eq!(flight.itae.map(f64::to_bits), rust.itae.map(f64::to_bits));
            drop(c.child.stdin.take());
            assert!(c.child.wait().unwrap().success());
        }
    }
}

fn load_file(p: &Params, version: u32, sum: u32) -> PathBuf {
    let path = tempfile::tempdir().unwrap().keep().join("params.bin");
    let mut b: Vec<u8> = p.0.iter().flat_map(|v| v.to_le_bytes()).collect();
    b.extend_from_slice(&version.to_le_bytes());
    b.extend_from_slice(&sum.to_le_bytes());
    std::fs::write(&path, b).unwrap();
    path
}

#[test]
fn json_parameters_round_trip_and_load_into_the_c_controller() {
    let dir = tempfile::tempdir().unwrap();
    assert_ok(&quadtune(&[
        "export",
        "--from",
        str(tuned()),
        "--controller",
        "pid",
        "--format",
        "json",
        "--out",
        str(dir.path()),
    ]));
    let text = std::fs::read_to_string(dir.path().join("quadtune_controller.json")).unwrap();
    let pid = params_file::from_json(&text).unwrap();
    let sel = from_tune_output(tuned(), Controller::Pid, None).unwrap();
    assert_eq!(pid.0.map(f32::to_bits), sel.params.0.map(f32::to_bits));
    // A changed number no longer matches the checksum.
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut bad = v.clone();
    let kp = quadtune::export::layout::PID; // x's kp: never zero
    bad["params"][kp] = serde_json::json!(v["params"][kp].as_f64().unwrap() * 1.5);
    let err = params_file::from_json(&bad.to_string())
        .unwrap_err()
        .to_string();
    assert!(err.contains("checksum"), "{err}");
    // The PSO-ANFIS+I firmware loads the PID's parameters and then flies
    // exactly the PID; a bad checksum or version is refused and the
    // compiled-in controller stays.
    let exe = compiled("pso-anfis-i");
    let flight = rust_loop(&noisy(&sel.cfg), &pid);
    let steps = &flight.steps[..3000];
    let want: Vec<u32> = steps.iter().flat_map(|s| out_words(&s.out)).collect();
    let ok = load_file(&pid, LAYOUT_VERSION, checksum(&pid.0));
    let (got, log) = run_c(&exe, &[str(&ok)], steps);
    assert!(log.contains("qt_load 0"), "{log}");
    assert_eq!(got, want);
    let tuned_sel = from_tune_output(tuned(), Controller::PsoAnfisI, None).unwrap();
    let mut c = Onboard::new(&tuned_sel.params).unwrap();
    let kept: Vec<u32> = steps
        .iter()
        .flat_map(|s| out_words(&c.step(&s.meas, &s.reference, s.dt)))
        .collect();
    for (args, code) in [
        (
            load_file(&pid, LAYOUT_VERSION, checksum(&pid.0) ^ 1),
            "qt_load -3",
        ),
        (
            load_file(&pid, LAYOUT_VERSION + 1, checksum(&pid.0)),
            "qt_load -2",
        ),
    ] {
        let (got, log) = run_c(&exe, &[str(&args)], steps);
        assert!(log.contains(code), "{log}");
        assert_eq!(got, kept, "{code}: the compiled-in controller stays");
    }
    assert_eq!(PARAMS_LEN, pid.0.len());
}

#[test]
fn export_writes_fis_files_and_refuses_bad_directories_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = str(dir.path());
    assert_ok(&quadtune(&[
        "export",
        "--from",
        str(tuned()),
        "--format",
        "fis",
        "--out",
        d,
    ]));
    for fam in ["xy", "z", "att", "yaw"] {
        let fis = quadtune::anfis::fis_file::load(&dir.path().join(format!("{fam}.fis"))).unwrap();
        assert_eq!(fis.inputs.len(), 2);
    }
    let o = |from: &str, extra: &[&str]| {
        let mut a = vec!["export", "--from", from, "--out", d];
        a.extend_from_slice(extra);
        quadtune(&a)
    };
    assert_bad_input(&o("/nonexistent/quadtune", &[]), "no such directory");
    // A directory that is not a tune output.
    let foreign = tempfile::tempdir().unwrap();
    assert_bad_input(&o(str(foreign.path()), &[]), "not a quadtune tune output");
    std::fs::write(foreign.path().join("results.json"), "{\"hello\": 1}").unwrap();
    assert_bad_input(&o(str(foreign.path()), &[]), "not a quadtune tune result");
    std::fs::write(foreign.path().join("results.json"), "not json").unwrap();
    assert_bad_input(
        &o(str(foreign.path()), &[]),
        "results.json is not quadtune's",
    );
    // A tune output whose config is not the one it was tuned with.
    let other = tempfile::tempdir().unwrap();
    common::copy_dir(tuned(), other.path());
    let cfg = std::fs::read_to_string(other.path().join("config.toml")).unwrap();
    let changed = cfg.replacen("derivative_filter = 100.0", "derivative_filter = 90.0", 1);
    assert_ne!(cfg, changed, "the config names the derivative filter");
    std::fs::write(other.path().join("config.toml"), changed).unwrap();
    assert_bad_input(&o(str(other.path()), &[]), "not the ones it was tuned with");
    std::fs::remove_file(other.path().join("config.toml")).unwrap();
    assert_bad_input(&o(str(other.path()), &[]), "no config.toml");
    // The PID has no ANFIS to write as .fis.
    assert_bad_input(
        &o(str(tuned()), &["--controller", "pid", "--format", "fis"]),
        "no ANFIS",
    );
}

/// Exports are reproducible: the same tune, read from two directories,
/// exports the same C bytes, and the header names the tune by its
/// results' checksum and config, not by the path it was read from.
#[test]
fn two_exports_of_one_tune_from_different_directories_are_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("elsewhere/copy-of-the-tune");
    common::copy_dir(tuned(), &copy);
    let export = |from: &Path, to: &str| {
        let out = dir.path().join(to);
        assert_ok(&quadtune(&[
            "export",
            "--from",
            str(from),
            "--format",
            "c",
            "--out",
            str(&out),
        ]));
        out
    };
    let (a, b) = (export(tuned(), "a"), export(&copy, "b"));
    for f in ["quadtune_controller.h", "quadtune_controller.c"] {
        let (x, y) = (read(&a.join(f)), read(&b.join(f)));
        assert!(x == y, "{f} differs between the two directories");
    }
    let header = String::from_utf8(read(&a.join("quadtune_controller.h"))).unwrap();
    assert!(header.contains("results.json FNV-1a "), "{header}");
    assert!(!header.contains(str(tuned())) && !header.contains("copy-of-the-tune"));
}

/// `simulate --from OUT --controller …` flies what the tune tuned, without
/// copying gains by hand: on the tune's own flight, the costs it recorded,
/// bit for bit; with a payload, another flight; a tuned controller without
/// `--from`, or a directory that is not a tune, is one line, exit 2.
#[test]
fn simulate_from_a_tune_output_flies_the_tuned_controllers() {
    let dir = tempfile::tempdir().unwrap();
    let results: serde_json::Value =
        serde_json::from_slice(&read(&tuned().join("results.json"))).unwrap();
    let beyond: serde_json::Value =
        serde_json::from_slice(&read(&tuned().join("beyond.json"))).unwrap();
    for (which, recorded) in [
        ("pso-anfis-i", &results["best_cost"]),
        ("pso-pid", &beyond["spaces"]["pid"]["best_cost"]),
        ("pso-anfis", &beyond["spaces"]["anfis"]["best_cost"]),
    ] {
        let sim = |extra: &[&str]| {
            let out = dir.path().join(format!("{which}{}", extra.len()));
            let mut a = vec![
                "simulate",
                "--from",
                str(tuned()),
                "--controller",
                which,
                "--out",
                str(&out),
            ];
            a.extend_from_slice(extra);
            assert_ok(&quadtune(&a));
            let m: serde_json::Value =
                serde_json::from_slice(&read(&out.join("metrics.json"))).unwrap();
            m
        };
        let m = sim(&[]);
        assert_eq!(m["status"], "finished", "{which}: {m}");
        assert_eq!(
            (m["cost"].as_f64().unwrap() as f32).to_bits(),
            (recorded.as_f64().unwrap() as f32).to_bits(),
            "{which} does not fly the cost the tune recorded"
        );
        let heavy = sim(&["--payload", "0.15", "--payload-at", "10"]);
        assert_ne!(
            heavy["cost"], m["cost"],
            "{which}: the payload changed nothing"
        );
    }
    let pso = |x: &serde_json::Value| x["PSO-ANFIS+I"]["x"]["itae"].as_f64().unwrap();
    let m: serde_json::Value =
        serde_json::from_slice(&read(&dir.path().join("pso-anfis-i0/metrics.json"))).unwrap();
    assert_eq!(
        m["channels"]["x"]["itae"].as_f64().unwrap(),
        pso(&results["table"])
    );
    assert_bad_input(
        &quadtune(&[
            "simulate",
            "--controller",
            "pso-pid",
            "--out",
            str(dir.path()),
        ]),
        "is a tuned controller: name the tune output with --from OUT",
    );
    assert_bad_input(
        &quadtune(&[
            "simulate",
            "--from",
            str(dir.path()),
            "--controller",
            "pso-pid",
        ]),
        "not a tune output",
    );
}
