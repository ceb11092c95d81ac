//! Scenario ensembles (docs/design.md §11): the draw is portable and independent of
//! the counts, ensemble.json replays, a robust run is deterministic and
//! resumable, one divergence in N scenarios makes a failure.

mod common;
use common::{assert_bad_input, assert_ok, quadtune, read, stdout, tune_cmd, write_config};

use quadtune::backend::cpu::CpuBackend;
use quadtune::backend::Backend;
use quadtune::config::Config;
use quadtune::controllers::{Controller, Families};
use quadtune::ensemble::sample::{draw, ensemble};
use quadtune::ensemble::{Ensemble, Scenario, Split};
use quadtune::kernel::params::PENALTY;
use quadtune::swarm::problem::BatchProblem;
use quadtune::tune::problem::{scenario_params, TuneProblem};
use quadtune::tune::{self, results, RunOptions};

const ROBUST: &str = include_str!("../config/robust.toml");

/// The robust preset's distributions, cut to a small run.
fn robust_small(horizon: f64, training: usize, holdout: usize) -> Config {
    let mut cfg = Config::from_toml_str(ROBUST, "robust").unwrap();
    cfg.sim.horizon = horizon;
    cfg.payload.at = horizon / 2.0;
    cfg.ensemble.training = training;
    cfg.ensemble.holdout = holdout;
    cfg.ensemble.payload_at = [0.0, horizon];
    cfg.ensemble.gust_start = [0.0, horizon];
    cfg.pso.particles = 12;
    cfg.pso.iterations = 2;
    cfg
}

/// The TOML a small robust run's config file holds (the same numbers).
fn robust_small_toml(horizon: f64, training: usize, holdout: usize, iterations: usize) -> String {
    format!(
        "{ROBUST}\n[sim]\nhorizon = {horizon:?}\n[payload]\nat = {:?}\n",
        horizon / 2.0
    )
    .replace("training = 64", &format!("training = {training}"))
    .replace("holdout = 256", &format!("holdout = {holdout}"))
    .replace("particles = 500", "particles = 12")
    .replace("iterations = 10", &format!("iterations = {iterations}"))
    .replace(
        "payload_at = [5.0, 25.0]",
        &format!("payload_at = [0.0, {horizon:?}]"),
    )
    .replace(
        "gust_start = [2.0, 25.0]",
        &format!("gust_start = [0.0, {horizon:?}]"),
    )
}

#[test]
fn the_draw_is_pinned_portable_and_independent_of_the_counts() {
    let cfg = Config::from_toml_str(ROBUST, "robust").unwrap();
    let s = draw(&cfg, Split::Training, 0);
    // Pinned: ChaCha8 keyed by (seed, set, K) and 53-bit uniforms built here.
    // A change of generator, key or draw order changes these bits.
    assert_eq!(
        (
            s.truth.mass_scale.to_bits(),
            s.reference.x.step.to_bits(),
            s.noise.seed
        ),
        PINNED_TRAINING_0,
        "training-0000 drew mass {} x step {} noise seed {}",
        s.truth.mass_scale,
        s.reference.x.step,
        s.noise.seed
    );
    // Scenario K does not depend on how many are drawn, nor on the held-out count.
    let mut more = cfg.clone();
    more.ensemble.training = 80;
    more.ensemble.holdout = 3;
    assert_eq!(
        draw(&more, Split::Training, 17),
        draw(&cfg, Split::Training, 17)
    );
    // The held-out set is another stream: no scenario repeats a training one.
    let train: Vec<Scenario> = (0..32).map(|k| draw(&cfg, Split::Training, k)).collect();
    for k in 0..32 {
        let h = draw(&cfg, Split::Holdout, k);
        assert!(train
            .iter()
            .all(|t| t.truth.mass_scale != h.truth.mass_scale));
    }
    // Every drawn quantity stays in its range.
    for t in &train {
        let e = &cfg.ensemble;
        assert!((e.mass[0]..=e.mass[1]).contains(&t.truth.mass_scale));
        assert!(t.motor_tau == 0.0 || t.motor_tau >= cfg.sim.dt);
        assert!(t.motor_tau <= e.motor_tau[1]);
        let w = t.wind.mean;
        assert!((w[0] * w[0] + w[1] * w[1]).sqrt() <= e.wind_speed[1] + 1e-12 && w[2] == 0.0);
        assert!((e.step_x[0]..=e.step_x[1]).contains(&t.reference.x.step));
        assert!(
            t.reference.prefilter_tau == 0.0 || t.reference.prefilter_tau >= e.prefilter_tau[0]
        );
    }
    let unfiltered = train
        .iter()
        .filter(|t| t.reference.prefilter_tau == 0.0)
        .count();
    assert!(
        (2..=16).contains(&unfiltered),
        "{unfiltered} of 32 unfiltered at p = 0.25"
    );
}

/// training-0000 of the robust preset (mass scale bits, x step bits, noise seed).
const PINNED_TRAINING_0: (u64, u64, u64) = (4607241724608000384, 13829388937212937538, 2387215665);

#[test]
fn ensemble_json_round_trips_exactly_and_picks_by_index() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = robust_small(4.0, 3, 2);
    let e = ensemble(&cfg).unwrap();
    assert_eq!(e.scenarios.len(), 3 + 2 + 6, "training, held-out, stress");
    let path = dir.path().join("ensemble.json");
    std::fs::write(&path, e.to_json().unwrap()).unwrap();
    assert_eq!(Ensemble::load(&path).unwrap(), e);
    let spec = format!("{}:4", path.display());
    assert_eq!(Ensemble::pick(&spec).unwrap(), e.scenarios[4]);
    assert_eq!(e.scenarios[4].name, "holdout-0001");
    assert_eq!(e.scenarios[5].split, Split::Stress);
    let err = |s: &str| format!("{:#}", Ensemble::pick(s).unwrap_err());
    assert!(err(&format!("{}:11", path.display())).contains("holds 11 scenarios (K = 0..10)"));
    assert!(err(&format!("{}:x", path.display())).contains("K must be a whole number"));
    assert!(err("no-colon").contains("expected OUT:K or FILE:K"));
}

#[test]
fn a_particle_diverging_in_one_of_n_scenarios_is_a_failure() {
    let cfg = robust_small(3.0, 0, 0);
    let fam = Families::train(&cfg).unwrap();
    // Three calm scenarios; the third's envelope is so tight every flight leaves it.
    let calm = Scenario::of(&cfg, "calm", Split::Training);
    let params =
        scenario_params(&cfg, Some(&fam), Controller::AnfisI, &[&calm, &calm, &calm]).unwrap();
    let mut tight = params.clone();
    tight[2].pos_bound = 1e-6;
    let mut backend = CpuBackend::new(1).unwrap();
    let unit = vec![vec![1.0; 12]];
    let ok = TuneProblem::on(params, &cfg, &mut backend)
        .evaluate(&unit)
        .unwrap()[0];
    let mut p = TuneProblem::on(tight, &cfg, &mut backend);
    let failed = p.evaluate(&unit).unwrap()[0];
    assert!(ok < PENALTY as f64, "{ok}");
    assert!(
        failed >= PENALTY as f64 && p.is_failure(failed),
        "{failed:e}"
    );
}

fn run_results(cfg: &Config, backend: &mut dyn Backend) -> (String, String) {
    let none = RunOptions::default();
    let run = tune::run(cfg, backend, &none, &mut []).unwrap();
    let r = results::Results::new(cfg, &run);
    let e = run.robust.as_ref().unwrap().ensemble.to_json().unwrap();
    (r.to_json().unwrap(), e)
}

#[test]
fn a_robust_run_is_identical_with_one_and_two_threads_and_reports_every_controller() {
    let cfg = robust_small(4.0, 3, 5);
    let a = run_results(&cfg, &mut CpuBackend::new(1).unwrap());
    let b = run_results(&cfg, &mut CpuBackend::new(2).unwrap());
    assert!(
        a == b,
        "results.json or ensemble.json differs between 1 and 2 threads"
    );
    let v: serde_json::Value = serde_json::from_str(&a.0).unwrap();
    let h = &v["holdout"];
    // Every space of tune.spaces is tuned nominally and robustly, and all
    // nine controllers are validated.
    let names = quadtune::tune::validate::contender_names();
    assert_eq!(
        names,
        [
            "PID",
            "ANFIS",
            "ANFIS+I",
            "PSO-ANFIS+I (nominal)",
            "PSO-ANFIS+I (robust)",
            "PSO-PID (nominal)",
            "PSO-PID (robust)",
            "PSO-ANFIS (nominal)",
            "PSO-ANFIS (robust)"
        ]
    );
    assert_eq!(h.as_object().unwrap().len(), names.len());
    for c in &names {
        let c = c.as_str();
        for ch in ["x", "y", "z", "psi", "cost"] {
            let s = &h[c][ch];
            let (m, p, x) = (s["median"].as_f64(), s["p90"].as_f64(), s["max"].as_f64());
            let (m, p, x) = (m.unwrap(), p.unwrap(), x.unwrap());
            assert!(0.0 <= m && m <= p && p <= x, "{c} {ch}: {s}");
        }
        assert_eq!(h[c]["scenarios"], 5);
        assert!(h[c]["diverged"].as_u64().unwrap() <= 5);
        for case in quadtune::ensemble::stress::STRESS_CASES {
            let st = &v["stress"][case.name][c];
            assert!(
                st["diverged"].is_boolean(),
                "{case:?} {c}",
                case = case.name
            );
        }
    }
    assert_eq!(v["robust"]["scenarios"], 3);
    assert_eq!(v["robust"]["history"].as_array().unwrap().len(), 2);
    // The paper's sections are untouched by the ensemble.
    for key in ["table", "gains", "best_cost", "payload"] {
        assert!(v.get(key).is_some(), "{key}");
    }
}

#[test]
fn the_default_run_has_no_ensemble_keys() {
    let mut cfg = Config::default();
    cfg.sim.horizon = 2.0;
    cfg.pso.particles = 8;
    cfg.pso.iterations = 1;
    let run = tune::run(
        &cfg,
        &mut CpuBackend::new(2).unwrap(),
        &RunOptions::default(),
        &mut [],
    )
    .unwrap();
    assert!(run.robust.is_none());
    let v: serde_json::Value =
        serde_json::from_str(&results::Results::new(&cfg, &run).to_json().unwrap()).unwrap();
    for key in ["robust", "holdout", "stress"] {
        assert!(v.get(key).is_none(), "{key}");
    }
}

#[test]
fn simulate_replays_a_held_out_scenario_to_the_same_cost() {
    let dir = tempfile::tempdir().unwrap();
    let cfg_path = write_config(dir.path(), "robust.toml", &robust_small_toml(4.0, 2, 1, 1));
    let out = dir.path().join("out");
    assert_ok(&tune_cmd(&cfg_path, &out, &["--device", "cpu"]));
    let v: serde_json::Value = serde_json::from_slice(&read(&out.join("results.json"))).unwrap();
    // One held-out scenario: its median is that flight's cost.
    let held = v["holdout"]["PID"]["cost"]["median"].as_f64().unwrap();
    let e = Ensemble::load(&out.join("data/ensemble.json")).unwrap();
    let k = e
        .scenarios
        .iter()
        .position(|s| s.split == Split::Holdout)
        .unwrap();
    // The output directory (OUT:K) and the file itself (FILE:K) name the same scenario.
    let file = out.join("data/ensemble.json");
    for spec in [
        format!("{}:{k}", out.display()),
        format!("{}:{k}", file.display()),
    ] {
        let sim = dir.path().join("sim");
        let o = quadtune(&[
            "simulate",
            "--config",
            cfg_path.to_str().unwrap(),
            "--scenario",
            &spec,
            "--out",
            sim.to_str().unwrap(),
        ]);
        assert_ok(&o);
        assert!(
            stdout(&o).contains("scenario holdout-0000"),
            "{}",
            stdout(&o)
        );
        let m: serde_json::Value =
            serde_json::from_slice(&read(&sim.join("metrics.json"))).unwrap();
        // metrics.json prints the f32 cost shortest: the same f32.
        assert_eq!(
            (m["cost"].as_f64().unwrap() as f32).to_bits(),
            (held as f32).to_bits(),
            "{spec}: replayed cost differs"
        );
    }
    assert_eq!(
        held as f32 as f64, held,
        "results.json holds the flight's f32 cost"
    );
}

#[test]
fn bad_ensemble_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "bad.toml", "[ensemble]\nmass = [1.2, 0.8]\n");
    assert_bad_input(
        &quadtune(&["config", "--config", cfg.to_str().unwrap()]),
        "ensemble.mass: the lower end 1.2 is above the upper end 0.8",
    );
    let cfg = write_config(dir.path(), "bad2.toml", "[ensemble]\nunfiltered = 1.5\n");
    assert_bad_input(
        &quadtune(&["config", "--config", cfg.to_str().unwrap()]),
        "ensemble.unfiltered is a probability",
    );
    assert_bad_input(
        &quadtune(&["simulate", "--scenario", "missing.json:0"]),
        "missing.json",
    );
    let junk = write_config(dir.path(), "junk.json", "{\"seed\": 1}");
    assert_bad_input(
        &quadtune(&["simulate", "--scenario", &format!("{}:0", junk.display())]),
        "not an ensemble.json",
    );
}

#[test]
fn the_robust_preset_and_the_count_overrides_drive_tune_and_bench() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = quadtune(&[
        "tune",
        "--preset",
        "robust",
        "--ensemble",
        "2",
        "--holdout",
        "1",
        "--particles",
        "4",
        "--iterations",
        "1",
        "--device",
        "cpu",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o);
    assert!(stdout(&o).contains("on 2 training scenarios; 1 held-out scenarios and the stress set"));
    let e = Ensemble::load(&out.join("data/ensemble.json")).unwrap();
    assert_eq!(e.of_split(Split::Training).len(), 2);
    assert_eq!(e.of_split(Split::Holdout).len(), 1);
    assert!(out.join("figures/holdout_cost.png").exists());
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("## Held-out validation (1 scenarios"));
    // PSO-PID and PSO-ANFIS tuned robustly too: in beyond.json and table.md.
    assert!(table.contains("| PSO-PID (robust) |") && table.contains("| PSO-ANFIS (robust) |"));
    assert!(table.contains("Tuned robustly"));
    let b: serde_json::Value = serde_json::from_slice(&read(&out.join("beyond.json"))).unwrap();
    for space in ["pid", "anfis"] {
        let r = &b["spaces"][space]["robust"];
        assert_eq!(r["scenarios"], 2, "{space}: {r}");
        assert!(r["best_cost"].as_f64().is_some(), "{space}: {r}");
    }

    let o = quadtune(&[
        "bench",
        "--preset",
        "robust",
        "--ensemble",
        "3",
        "--particles",
        "16",
        "--steps",
        "200",
        "--device",
        "cpu",
        "--json",
    ]);
    assert_ok(&o);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for r in v.as_array().unwrap() {
        assert_eq!(r["scenarios"], 3);
        let flights = r["flights_per_s"].as_f64().unwrap();
        let steps = r["particle_steps_per_s"].as_f64().unwrap();
        // Every flight of the bench swarm survives its 200 steps.
        assert!((steps / flights - 200.0).abs() < 1e-6 * steps, "{r}");
    }
    // A file over a preset must exist: one line naming it, exit status 2.
    let o = quadtune(&["tune", "--preset", "robust", "--config", "no-such-x.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("no-such-x.toml"),
        "{}",
        common::stderr(&o)
    );
}
