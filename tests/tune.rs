//! The whole pipeline on small swarms: determinism across thread counts,
//! resume after a kill, the paper's claim, and the command line.

mod common;
use common::{
    assert_bad_input, assert_ok, quadtune, read, small_config, stderr, stdout, tune_cmd,
    write_config,
};

use quadtune::backend::cpu::CpuBackend;
use quadtune::backend::{Backend, Batch};
use quadtune::config::Config;
use quadtune::kernel::flight::FlightState;
use quadtune::tune::{self, results, RunOptions};

fn small(horizon: f64, particles: usize, iterations: usize) -> Config {
    let mut cfg = Config::default();
    cfg.sim.horizon = horizon;
    cfg.payload.at = horizon / 2.0;
    cfg.pso.particles = particles;
    cfg.pso.iterations = iterations;
    cfg
}

fn no_checkpoint() -> RunOptions {
    RunOptions {
        checkpoint: None,
        resume: false,
        stop: None,
        deadline: None,
        flown: None,
    }
}

/// A whole run on the CPU backend with `threads` threads, no checkpoint.
fn tune_on_cpu(cfg: &Config, threads: usize) -> tune::TuneRun {
    tune::run(
        cfg,
        &mut CpuBackend::new(threads).unwrap(),
        &no_checkpoint(),
        &mut [],
    )
    .unwrap()
}

fn results_text(cfg: &Config, backend: &mut dyn Backend, opts: &RunOptions) -> String {
    let o = tune::run(cfg, backend, opts, &mut []).unwrap();
    results::Results::new(cfg, &o).to_json().unwrap()
}

#[test]
fn results_are_bit_identical_with_one_and_two_threads() {
    let mut cfg = small(8.0, 16, 3);
    cfg.tune.scenarios.push(quadtune::config::ScenarioConfig {
        payload: 0.15,
        at: 4.0,
    });
    let a = results_text(&cfg, &mut CpuBackend::new(1).unwrap(), &no_checkpoint());
    let b = results_text(&cfg, &mut CpuBackend::new(2).unwrap(), &no_checkpoint());
    assert!(a == b, "results.json differs between 1 and 2 threads");
    let v: serde_json::Value = serde_json::from_str(&a).unwrap();
    for key in ["table", "gains", "best_cost", "history"] {
        assert!(v.get(key).is_some(), "results.json lacks {key}");
    }
    assert_eq!(v["history"].as_array().unwrap().len(), 3);
    assert_eq!(v["swarm"]["flights"], 16 * 3 * 2);
    assert!(v["table"]["PSO-ANFIS+I"]["x"]["itae"].as_f64().is_some());
    assert!(v["gains"]["att"]["gd"].as_f64().is_some());
}

/// The paper's claim on the full 30 s flight with a small swarm: PSO-ANFIS+I
/// has the lowest ITAE of the four controllers on x, y and z.
#[test]
fn pso_anfis_i_has_the_lowest_itae() {
    let cfg = small(30.0, 24, 3);
    let o = tune_on_cpu(&cfg, 0);
    for ch in 0..3 {
        let itae: Vec<f64> = o.flights.iter().map(|f| f.flight.itae()[ch]).collect();
        let pso = itae[3];
        assert!(itae[..3].iter().all(|&v| pso < v), "channel {ch}: {itae:?}");
    }
}

/// A backend that fails on its n-th batch, like a run killed mid-iteration.
struct DiesAt {
    inner: CpuBackend,
    calls: usize,
    die_at: usize,
}

impl Backend for DiesAt {
    fn describe(&self) -> String {
        "dying cpu".into()
    }
    fn run(&mut self, b: &Batch) -> anyhow::Result<Vec<FlightState>> {
        self.calls += 1;
        if self.calls == self.die_at {
            anyhow::bail!("killed during iteration {}", self.calls);
        }
        self.inner.run(b)
    }
}

#[test]
fn killed_during_iteration_3_then_resumed_gives_the_same_gains() {
    let cfg = small(6.0, 12, 5);
    let whole = tune_on_cpu(&cfg, 2);
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("checkpoint.json");
    let mut dying = DiesAt {
        inner: CpuBackend::new(2).unwrap(),
        calls: 0,
        die_at: 3,
    };
    let first = RunOptions {
        checkpoint: Some(ck.clone()),
        resume: false,
        stop: None,
        deadline: None,
        flown: None,
    };
    let err = tune::run(&cfg, &mut dying, &first, &mut []).err().unwrap();
    assert!(format!("{err:#}").contains("killed during iteration 3"));
    let again = RunOptions {
        checkpoint: Some(ck),
        resume: true,
        stop: None,
        deadline: None,
        flown: None,
    };
    let resumed = tune::run(&cfg, &mut CpuBackend::new(1).unwrap(), &again, &mut []).unwrap();
    assert_eq!(
        resumed.best_gains().map(f32::to_bits),
        whole.best_gains().map(f32::to_bits)
    );
    assert_eq!(resumed.paper().state, whole.paper().state);
    let (r, w) = (
        results::Results::new(&cfg, &resumed).to_json().unwrap(),
        results::Results::new(&cfg, &whole).to_json().unwrap(),
    );
    assert!(r == w, "results differ after resume");
}

#[test]
fn tune_command_writes_the_whole_report() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path(), 4.0, 6, 2);
    let out = dir.path().join("out");
    let o = tune_cmd(&cfg, &out, &["--device", "cpu"]);
    assert_ok(&o);
    let text = stdout(&o);
    assert!(
        text.contains("| x | ITAE |") && text.contains("PSO-ANFIS+I"),
        "{text}"
    );
    for f in [
        "results.json",
        "table.md",
        "run.json",
        "report.html",
        "checkpoints/checkpoint.json",
        "figures/convergence.png",
        "figures/response_x.png",
        "figures/response_psi.png",
        "figures/payload_z_10.png",
        "figures/payload_z_15.png",
        "controllers/xy.fis",
        "controllers/tuned_xy.fis",
        "controllers/tuned_yaw.json",
        "controllers/training.json",
        "data/att_data.csv",
        "data/convergence.csv",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let tuned = quadtune::anfis::fis_file::load(&out.join("controllers/tuned_z.fis")).unwrap();
    assert_eq!(tuned.n_rules(), 9);
    // Resuming a finished run reproduces its results.
    let first = std::fs::read(out.join("results.json")).unwrap();
    let o = tune_cmd(&cfg, &out, &["--device", "cpu", "--resume"]);
    assert_ok(&o);
    assert!(
        std::fs::read(out.join("results.json")).unwrap() == first,
        "resumed results.json differs"
    );
}

/// A particle diverging in one of its scenarios counts as diverged in the
/// swarm's history, whatever the aggregate.
/// Every file under `from`, copied to the top of `to`: the layout of an
/// output directory before it had folders.
fn flatten(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            flatten(&p, to);
        } else {
            std::fs::copy(&p, to.join(p.file_name().unwrap())).unwrap();
        }
    }
}

/// Every file of `dir` (a flat directory) by name.
fn files(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect()
}

/// An output written in the layout before folders (every file at the top) is
/// still read: `export` gives byte for byte what it gives from today's layout,
/// `simulate --from` and `--controllers`-style readers find the ANFIS, and
/// `--resume` refuses it in one line that says how to go on.
#[test]
fn an_output_in_the_flat_layout_of_older_versions_is_still_read() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path(), 4.0, 6, 2);
    let out = dir.path().join("out");
    assert_ok(&tune_cmd(&cfg, &out, &["--device", "cpu"]));
    let flat = dir.path().join("flat");
    flatten(&out, &flat);
    assert!(flat.join("checkpoint.json").is_file() && flat.join("xy.fis").is_file());
    for (format, controller) in [
        ("c", "pso-anfis-i"),
        ("json", "pso-anfis-i"),
        ("fis", "anfis"),
    ] {
        let export = |from: &std::path::Path, to: &str| {
            let to = dir.path().join(to);
            assert_ok(&quadtune(&[
                "export",
                "--from",
                from.to_str().unwrap(),
                "--controller",
                controller,
                "--format",
                format,
                "--out",
                to.to_str().unwrap(),
            ]));
            files(&to)
        };
        let (new, old) = (
            export(&out, &format!("new-{format}")),
            export(&flat, &format!("old-{format}")),
        );
        assert!(!new.is_empty(), "{format}: nothing exported");
        assert!(new == old, "{format}: the flat layout exports differently");
    }
    for from in [&out, &flat] {
        let sim = dir.path().join("sim");
        let o = quadtune(&[
            "simulate",
            "--from",
            from.to_str().unwrap(),
            "--controller",
            "pso-anfis-i",
            "--out",
            sim.to_str().unwrap(),
        ]);
        assert_ok(&o);
    }
    let o = tune_cmd(&cfg, &flat, &["--device", "cpu", "--resume"]);
    assert_bad_input(&o, "is the output of an older quadtune");
    assert!(stderr(&o).contains("--checkpoint"), "{}", stderr(&o));
    // Said how, it resumes there to the same results.
    let ck = flat.join("checkpoint.json");
    let o = tune_cmd(
        &cfg,
        &flat,
        &[
            "--device",
            "cpu",
            "--resume",
            "--checkpoint",
            ck.to_str().unwrap(),
        ],
    );
    assert_ok(&o);
    assert!(read(&flat.join("results.json")) == read(&out.join("results.json")));
}

#[test]
fn a_particle_diverging_in_one_of_two_scenarios_counts_as_diverged() {
    use quadtune::config::{Aggregate, ScenarioConfig};
    use quadtune::swarm::problem::BatchProblem;
    let mut cfg = small(6.0, 4, 1);
    // Ten times the mass at 1 s: the drone falls out of the envelope.
    cfg.tune.scenarios = vec![
        ScenarioConfig {
            payload: 0.0,
            at: 0.0,
        },
        ScenarioConfig {
            payload: 10.0,
            at: 1.0,
        },
    ];
    let fam = quadtune::controllers::Families::train(&cfg).unwrap();
    let mut backend = CpuBackend::new(2).unwrap();
    for agg in [
        Aggregate::Mean,
        Aggregate::Max,
        Aggregate::Cvar(0.5),
        Aggregate::Quantile(0.5),
    ] {
        cfg.cost.aggregate = agg;
        let mut p = quadtune::tune::problem::TuneProblem::new(&cfg, &fam, &mut backend).unwrap();
        let costs = p.evaluate(&[vec![1.0; 12]]).unwrap();
        assert!(p.is_failure(costs[0]), "{agg}: {:e}", costs[0]);
    }
    let o = tune::run(&cfg, &mut backend, &no_checkpoint(), &mut []).unwrap();
    assert_eq!(
        o.paper().state.history[0].diverged,
        4,
        "every particle fails the heavy scenario"
    );
}

#[test]
fn tune_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o_str = out.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &["tune", "--particles", "0", "--out", o_str],
            "pso.particles must be at least 1",
        ),
        (
            &["tune", "--iterations", "0", "--out", o_str],
            "pso.iterations must be at least 1",
        ),
        (
            &[
                "tune",
                "--device",
                "gpu",
                "--adapter",
                "no-such-adapter-xyz",
                "--out",
                o_str,
            ],
            "--device gpu: ",
        ),
        (
            &["tune", "--resume", "--out", o_str],
            "--resume: no checkpoint",
        ),
    ];
    for (args, needle) in cases {
        assert_bad_input(&quadtune(args), needle);
    }
    for (body, needle) in [
        (
            "[cost]\naggregate = \"cvar:0\"\n",
            "cost.aggregate \"cvar:0\": α must be in (0, 1]",
        ),
        (
            "[cost]\naggregate = \"quantile:1.5\"\n",
            "cost.aggregate \"quantile:1.5\": q must be in [0, 1]",
        ),
        (
            "[cost]\naggregate = \"median\"\n",
            "expected \"mean\", \"max\", \"cvar:α\"",
        ),
    ] {
        let cfg = write_config(dir.path(), "agg.toml", body);
        assert_bad_input(
            &quadtune(&["tune", "--config", cfg.to_str().unwrap(), "--out", o_str]),
            needle,
        );
    }
    let bad = write_config(dir.path(), "bad.toml", "[tune]\nlower = 5.0\nupper = 1.0\n");
    let o = quadtune(&["tune", "--config", bad.to_str().unwrap(), "--out", o_str]);
    assert_bad_input(&o, "tune.lower (5) must be below tune.upper (1)");
    std::fs::create_dir_all(out.join("checkpoints")).unwrap();
    std::fs::write(out.join("checkpoints/checkpoint.json"), "garbage").unwrap();
    let o = quadtune(&[
        "tune",
        "--resume",
        "--out",
        o_str,
        "--particles",
        "4",
        "--iterations",
        "2",
    ]);
    assert_bad_input(&o, "is not readable");
}

/// `--device auto` without a usable adapter says so in one line and runs on
/// the CPU; `--device gpu` without one is an error (Metal never exists on Linux).
#[cfg(target_os = "linux")]
#[test]
fn auto_falls_back_to_the_cpu_in_one_line_and_gpu_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path(), 2.0, 4, 1);
    let out = dir.path().join("out");
    let o = tune_cmd(&cfg, &out, &["--device", "auto", "--backend", "metal"]);
    let err = stderr(&o);
    assert_ok(&o);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("no usable GPU"))
        .collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].ends_with("running on the CPU"), "{err}");
    assert!(stdout(&o).contains("device: cpu"));
    let o = tune_cmd(&cfg, &out, &["--device", "gpu", "--backend", "metal"]);
    assert_bad_input(&o, "--device gpu: no GPU adapter found");
}

/// Robust tuning: each particle's cost is the mean or the max of its
/// scenarios' costs, all flown in one batch. Checked by properties, not by
/// recomputing the formula: max is one of the scenario costs and bounds them
/// all; mean lies between the cheapest and the dearest scenario; scenarios
/// listed three times aggregate to the single scenario's cost exactly.
#[test]
fn robust_cost_aggregates_the_scenarios() {
    use quadtune::config::{Aggregate, ScenarioConfig};
    use quadtune::swarm::problem::BatchProblem;
    let mut cfg = small(6.0, 4, 1);
    let nominal = ScenarioConfig {
        payload: 0.0,
        at: 0.0,
    };
    let payload = |p: f64| ScenarioConfig {
        payload: p,
        at: 3.0,
    };
    cfg.tune.scenarios = vec![nominal, payload(0.10), payload(0.15)];
    let fam = quadtune::controllers::Families::train(&cfg).unwrap();
    let positions: Vec<Vec<f64>> = (0..5).map(|i| vec![0.5 + 0.3 * i as f64; 12]).collect();
    let mut backend = CpuBackend::new(2).unwrap();
    let per_scenario: Vec<Vec<f64>> = {
        let sc = quadtune::tune::problem::tuning_scenarios(&cfg, &fam).unwrap();
        let gains: Vec<[f32; 12]> = positions
            .iter()
            .map(|p| std::array::from_fn(|i| p[i] as f32))
            .collect();
        let st = backend
            .run(&Batch {
                controllers: &[],
                thresholds: &[],
                scenarios: &sc,
                gains: &gains,
            })
            .unwrap();
        st.chunks(3)
            .map(|c| c.iter().map(|s| s.cost as f64).collect())
            .collect()
    };
    let aggregate = |cfg: &Config, backend: &mut CpuBackend| {
        let mut p = quadtune::tune::problem::TuneProblem::new(cfg, &fam, backend).unwrap();
        let costs = p.evaluate(&positions).unwrap();
        (costs, p.evaluations)
    };
    cfg.cost.aggregate = Aggregate::Max;
    let (max, flights) = aggregate(&cfg, &mut backend);
    assert_eq!(flights, 15, "5 particles × 3 scenarios in one batch");
    cfg.cost.aggregate = Aggregate::Mean;
    let (mean, _) = aggregate(&cfg, &mut backend);
    for ((mx, mn), s) in max.iter().zip(&mean).zip(&per_scenario) {
        assert!(
            s.iter().any(|c| c.to_bits() == mx.to_bits()),
            "max {mx} not in {s:?}"
        );
        assert!(s.iter().all(|c| c <= mx));
        let lo = s.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(lo <= *mn && mn <= mx, "mean {mn} outside [{lo}, {mx}]");
    }
    // The payload scenarios cost more than the nominal flight.
    assert!(per_scenario.iter().all(|s| s[2] > s[0]), "{per_scenario:?}");
    // The same scenario three times: mean and max are its cost, bit for bit.
    cfg.tune.scenarios = vec![nominal; 3];
    for agg in [Aggregate::Mean, Aggregate::Max] {
        cfg.cost.aggregate = agg;
        let (costs, _) = aggregate(&cfg, &mut backend);
        for (c, s) in costs.iter().zip(&per_scenario) {
            assert_eq!(c.to_bits(), s[0].to_bits(), "{agg:?}");
        }
    }
}
