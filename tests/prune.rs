//! Exact pruning (`tune.prune`): with it on, every swarm's whole trajectory
//! — positions, velocities, personal bests and their costs, the global best
//! — is bit for bit the run without it, on the CPU and the GPU, for every
//! aggregate, with diverging flights and failing particles; fewer steps are
//! flown; and the kernel's `Pruned` flights are the same on every path.

mod common;
use common::{assert_ok, quadtune, read, small_config, tune_cmd, write_config};

use quadtune::backend::cpu::{CpuBackend, Width};
use quadtune::backend::{Backend, Batch};
use quadtune::config::{Aggregate, Config, SpaceKind};
use quadtune::controllers::Families;
use quadtune::kernel::flight::Status;
use quadtune::kernel::params::PRUNE_EVERY;
use quadtune::swarm::pso::{Pso, Topology};
use quadtune::swarm::solver::Solver;
use quadtune::swarm::state::PsoState;
use quadtune::tune::problem::{scenario_params, TuneProblem};
use quadtune::tune::space::Space;

const ROBUST: &str = include_str!("../config/robust.toml");

/// The robust preset's distributions on short flights: many flights
/// diverge (unfiltered steps, motor lag) and many particles fail.
fn robust_small(training: usize) -> Config {
    let mut cfg = Config::from_toml_str(ROBUST, "robust").unwrap();
    let horizon = 2.5;
    cfg.sim.horizon = horizon;
    cfg.payload.at = horizon / 2.0;
    cfg.ensemble.training = training;
    cfg.ensemble.holdout = 0;
    cfg.ensemble.stress = false;
    cfg.ensemble.payload_at = [0.0, horizon];
    cfg.ensemble.gust_start = [0.0, horizon];
    cfg.pso.particles = 21;
    cfg.pso.iterations = 5;
    cfg.tune.prune_round = 3;
    cfg
}

fn cpu() -> Box<dyn Backend> {
    Box::new(CpuBackend::new(2).unwrap())
}

fn gpu() -> Option<Box<dyn Backend>> {
    common::software_gpu().map(|g| Box::new(g) as Box<dyn Backend>)
}

/// The bits of everything the swarm carries from one iteration to the next.
fn bits(st: &PsoState) -> Vec<u64> {
    let mut v = vec![st.iteration as u64, st.best_cost.to_bits()];
    v.extend(st.best.iter().map(|x| x.to_bits()));
    v.extend(st.pbest_cost.iter().map(|x| x.to_bits()));
    for set in [&st.positions, &st.velocities, &st.pbest] {
        for p in set {
            v.extend(p.iter().map(|x| x.to_bits()));
        }
    }
    v
}

struct Flown {
    /// The state after every iteration.
    trajectory: Vec<Vec<u64>>,
    steps: u64,
    pruned: usize,
    diverged: usize,
    last: PsoState,
}

/// The swarm of `cfg` in `space` on its training ensemble, iteration by
/// iteration.
fn fly(cfg: &Config, fam: &Families, space: SpaceKind, backend: &mut dyn Backend) -> Flown {
    let ens = quadtune::ensemble::sample::ensemble(cfg).unwrap();
    let training = ens.of_split(quadtune::ensemble::Split::Training);
    let sp = Space::new(space, cfg, fam).unwrap();
    let params = scenario_params(cfg, Some(fam), sp.controller, &training).unwrap();
    let mut problem = TuneProblem::in_space(sp, params, cfg, backend);
    let solver = Pso::new(cfg.pso.clone()).unwrap();
    let mut st = solver.init(&problem).unwrap();
    let mut trajectory = vec![bits(&st)];
    while !solver.done(&st) {
        solver.step(&mut problem, &mut st).unwrap();
        trajectory.push(bits(&st));
    }
    Flown {
        trajectory,
        steps: problem.steps_flown,
        pruned: problem.pruned,
        diverged: st.history.iter().map(|h| h.diverged).sum(),
        last: st,
    }
}

/// Off vs on on one backend: the same trajectory, iteration by iteration;
/// something pruned; fewer steps.
fn same_swarm(
    cfg: &Config,
    fam: &Families,
    space: SpaceKind,
    backend: &mut dyn Backend,
    what: &str,
) -> (Flown, Flown) {
    let mut off = cfg.clone();
    off.tune.prune = false;
    let mut on = cfg.clone();
    on.tune.prune = true;
    let a = fly(&off, fam, space, backend);
    let b = fly(&on, fam, space, backend);
    assert_eq!(a.trajectory.len(), b.trajectory.len());
    for (k, (x, y)) in a.trajectory.iter().zip(&b.trajectory).enumerate() {
        assert!(
            x == y,
            "{what}: pruning changed the swarm after iteration {k}"
        );
    }
    assert!(b.pruned > 0, "{what}: nothing was pruned");
    assert!(
        b.steps < a.steps,
        "{what}: {} steps pruned vs {} not",
        b.steps,
        a.steps
    );
    assert_eq!(a.pruned, 0);
    assert!(a.last.history.iter().all(|h| h.pruned.is_none()));
    assert_eq!(
        b.last
            .history
            .iter()
            .map(|h| h.pruned.unwrap())
            .sum::<usize>(),
        b.pruned,
        "{what}: history counts the pruned particles"
    );
    (a, b)
}

#[test]
fn every_aggregate_gives_the_same_swarm_with_pruning_on_the_cpu() {
    let cfg = robust_small(7);
    let fam = Families::train(&cfg).unwrap();
    let mut failures = 0;
    for agg in [
        Aggregate::Mean,
        Aggregate::Max,
        Aggregate::Cvar(0.25),
        Aggregate::Quantile(0.5),
        Aggregate::Quantile(0.9),
    ] {
        let mut c = cfg.clone();
        c.cost.aggregate = agg;
        let (off, on) = same_swarm(&c, &fam, SpaceKind::Scaling, &mut *cpu(), &format!("{agg}"));
        failures += off.diverged;
        eprintln!(
            "{agg}: steps {} → {} ({:.2}×), {} particles pruned, {} failures",
            off.steps,
            on.steps,
            off.steps as f64 / on.steps as f64,
            on.pruned,
            off.diverged
        );
    }
    assert!(failures > 0, "the test needs failing particles");
}

#[test]
fn the_pid_space_a_ring_and_one_scenario_give_the_same_swarm_with_pruning() {
    let mut cfg = robust_small(5);
    cfg.pso.topology = Topology::Ring;
    let fam = Families::train(&cfg).unwrap();
    same_swarm(&cfg, &fam, SpaceKind::Pid, &mut *cpu(), "pid, ring");
    // One scenario: pruning inside the flight only.
    let one = robust_small(1);
    same_swarm(&one, &fam, SpaceKind::Scaling, &mut *cpu(), "one scenario");
}

#[test]
fn the_gpu_gives_the_cpu_s_pruned_swarm() {
    let Some(mut g) = gpu() else { return };
    let cfg = robust_small(6);
    let fam = Families::train(&cfg).unwrap();
    let (_, on_gpu) = same_swarm(&cfg, &fam, SpaceKind::Scaling, &mut *g, "gpu");
    let mut on = cfg.clone();
    on.tune.prune = true;
    let on_cpu = fly(&on, &fam, SpaceKind::Scaling, &mut *cpu());
    assert_eq!(on_gpu.trajectory, on_cpu.trajectory, "pruned: GPU ≠ CPU");
    assert_eq!(
        on_gpu.steps, on_cpu.steps,
        "the same flights stop at the same steps"
    );
    assert_eq!(on_gpu.last.history, on_cpu.last.history);
}

/// Thresholds differing in every lane: each flight stops at the first check
/// at or past its threshold, with its running cost, and every lane width,
/// the scalar path and the GPU agree bit for bit; a flight whose threshold
/// it never reaches ends exactly as without one.
#[test]
fn the_kernel_prunes_each_flight_at_its_own_threshold_on_every_path() {
    let mut cfg = Config::default();
    cfg.sim.horizon = 3.0;
    cfg.payload.at = 1.5;
    let fam = Families::train(&cfg).unwrap();
    let sc = quadtune::tune::problem::tuning_scenarios(&cfg, &fam).unwrap();
    let gains: Vec<[f32; 12]> = (0..19)
        .map(|i| std::array::from_fn(|d| 0.4 + 0.15 * ((i * 7 + d * 3) % 13) as f32))
        .collect();
    let free = Batch::new(&sc, &gains);
    let unpruned = CpuBackend::new(2).unwrap().run(&free).unwrap();
    // Each flight's threshold: a different fraction of its own final cost
    // (the last ones above it: never reached).
    let thr: Vec<f32> = unpruned
        .iter()
        .enumerate()
        .map(|(i, s)| s.cost * (0.05 + 0.07 * i as f32))
        .collect();
    let batch = Batch::new(&sc, &gains).with_thresholds(&thr);
    let mut outs = Vec::new();
    for w in [Width::Scalar, Width::Lanes8] {
        outs.push((
            format!("{w:?}"),
            CpuBackend::with_width(2, w).unwrap().run(&batch).unwrap(),
        ));
    }
    if let Some(mut g) = gpu() {
        outs.push(("gpu".into(), g.run(&batch).unwrap()));
        let r = g.run_results(&batch).unwrap();
        let from_states: Vec<_> = outs[0]
            .1
            .iter()
            .map(quadtune::backend::FlightResult::from)
            .collect();
        assert_eq!(
            r, from_states,
            "the GPU's compact read-back carries the same outcome"
        );
        // Short dispatches and small pair chunks: the flights still flying
        // are compacted a dozen times per chunk, each stopped one leaving
        // the list at a different dispatch.
        let mut short =
            quadtune::backend::gpu::GpuBackend::new(&quadtune::backend::gpu::GpuOptions {
                fallback: true,
                chunk_steps: 250,
                max_pairs_per_dispatch: Some(7),
                ..Default::default()
            })
            .unwrap();
        outs.push((
            "gpu, compacted every 250 steps".into(),
            short.run(&batch).unwrap(),
        ));
    }
    let reference = &outs[0].1;
    for (name, o) in &outs[1..] {
        for (i, (a, b)) in reference.iter().zip(o).enumerate() {
            assert!(
                bytemuck::bytes_of(a) == bytemuck::bytes_of(b),
                "{name}: flight {i} differs from the scalar path"
            );
        }
    }
    let (mut pruned, mut kept) = (0, 0);
    for (i, (s, free)) in reference.iter().zip(&unpruned).enumerate() {
        if s.status == Status::Pruned {
            pruned += 1;
            assert!(s.cost >= thr[i], "flight {i} stopped below its threshold");
            assert_eq!(s.step % PRUNE_EVERY, 0, "flight {i} stopped between checks");
            assert_eq!(s.step, s.diverged_at);
            assert!(s.step < free.step);
            assert!(
                s.cost <= free.cost,
                "flight {i}: a running cost above the final one"
            );
        } else {
            kept += 1;
            assert!(
                bytemuck::bytes_of(s) == bytemuck::bytes_of(free),
                "flight {i}: an unreached threshold changed the flight"
            );
        }
    }
    assert!(pruned >= 5 && kept >= 3, "{pruned} pruned, {kept} kept");
}

#[test]
fn tune_with_pruning_writes_the_same_results_and_counts_what_it_pruned() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path(), 3.0, 30, 4);
    let extra = write_config(
        dir.path(),
        "scaling.toml",
        &format!(
            "{}\n[tune]\nspaces = [\"scaling\"]\n",
            std::fs::read_to_string(&cfg).unwrap()
        ),
    );
    let (off, on) = (dir.path().join("off"), dir.path().join("on"));
    assert_ok(&tune_cmd(&extra, &off, &[]));
    let o = quadtune(&[
        "tune",
        "--config",
        extra.to_str().unwrap(),
        "--out",
        on.to_str().unwrap(),
        "--device",
        "cpu",
        "--prune",
        "on",
    ]);
    assert_ok(&o);
    let out = common::stdout(&o);
    assert!(
        out.contains("pruned"),
        "the console counts the pruned: {out}"
    );
    let a: serde_json::Value = serde_json::from_slice(&read(&off.join("results.json"))).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&read(&on.join("results.json"))).unwrap();
    for key in ["best_cost", "gains", "table", "payload", "paper"] {
        assert_eq!(a[key], b[key], "{key} moved with pruning");
    }
    let h_on = b["history"].as_array().unwrap();
    assert!(
        a["history"][0].get("pruned").is_none(),
        "off: no pruned field"
    );
    assert_eq!(
        h_on[0]["pruned"], 0,
        "nothing to prune against in the first iteration"
    );
    let total: u64 = h_on.iter().map(|h| h["pruned"].as_u64().unwrap()).sum();
    assert!(total > 0, "nothing pruned: {h_on:?}");
    for (x, y) in a["history"].as_array().unwrap().iter().zip(h_on) {
        assert_eq!(x["best_cost"], y["best_cost"]);
    }
}
