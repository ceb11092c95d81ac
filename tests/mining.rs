//! Hard-scenario mining (`[ensemble] mining`): the worst pool scenarios of
//! the current best join the training set, at most `cap` at once (the
//! earliest leave), the personal bests are re-scored on the new set, and
//! the swarm is the same on the CPU and the GPU. Resume with mining is in
//! tests/faults.rs (kill -9 during a robust run).

mod common;

use quadtune::backend::cpu::CpuBackend;
use quadtune::backend::Backend;
use quadtune::config::Config;
use quadtune::controllers::{Controller, Families};
use quadtune::ensemble::{sample, Split};
use quadtune::swarm::problem::{BatchProblem, Mined};
use quadtune::swarm::pso::Pso;
use quadtune::swarm::solver::Solver;
use quadtune::tune::problem::{fly_points, scenario_params, TuneProblem};
use quadtune::tune::space::Space;

const ROBUST: &str = include_str!("../config/robust.toml");

fn small() -> (Config, Families) {
    let mut cfg = Config::from_toml_str(ROBUST, "robust").unwrap();
    cfg.sim.horizon = 2.5;
    cfg.payload.at = 1.25;
    cfg.ensemble.training = 4;
    cfg.ensemble.holdout = 0;
    cfg.ensemble.payload_at = [0.0, 2.5];
    cfg.ensemble.gust_start = [0.0, 2.5];
    cfg.ensemble.mining.pool = 20;
    cfg.ensemble.mining.add = 3;
    cfg.ensemble.mining.every = 2;
    cfg.ensemble.mining.cap = 5;
    cfg.pso.particles = 16;
    cfg.pso.iterations = 7;
    let fam = Families::train(&cfg).unwrap();
    (cfg, fam)
}

fn problem<'a>(cfg: &Config, fam: &Families, backend: &'a mut dyn Backend) -> TuneProblem<'a> {
    let ens = sample::ensemble(cfg).unwrap();
    let training = ens.of_split(Split::Training);
    let params = scenario_params(cfg, Some(fam), Controller::AnfisI, &training).unwrap();
    TuneProblem::on(params, cfg, backend)
        .with_mining(cfg, Some(fam), Controller::AnfisI)
        .unwrap()
}

#[test]
fn mining_picks_the_worst_pool_scenarios_and_keeps_at_most_cap() {
    let (cfg, fam) = small();
    let mut cpu = CpuBackend::new(2).unwrap();
    let mut p = problem(&cfg, &fam, &mut cpu);
    let base = p.scenarios.clone();
    let x = Space::scaling(&cfg).x0();
    // Not every iteration: every 2nd.
    assert_eq!(p.mine(1, &x).unwrap(), None);
    let picked = p.mine(2, &x).unwrap().unwrap();
    // The same point flown on the pool by hand: the three costliest, in
    // descending cost, ties by index.
    let pool = sample::first(&cfg, Split::Pool, 20);
    let refs: Vec<_> = pool.iter().collect();
    let pool_params = scenario_params(&cfg, Some(&fam), Controller::AnfisI, &refs).unwrap();
    let mut cpu2 = CpuBackend::new(2).unwrap();
    let r = fly_points(&mut cpu2, &Space::scaling(&cfg), &pool_params, &[x.clone()]).unwrap();
    let mut order: Vec<usize> = (0..20).collect();
    order.sort_by(|&a, &b| r[b].cost.total_cmp(&r[a].cost).then(a.cmp(&b)));
    assert_eq!(picked, order[..3].to_vec());
    // Two minings of 3 with a cap of 5: the drawn set, then the last 5.
    let first = Mined {
        iteration: 2,
        scenarios: picked.clone(),
    };
    p.set_mined(std::slice::from_ref(&first)).unwrap();
    let again = p.mine(4, &x).unwrap().unwrap();
    assert!(
        again.iter().all(|i| !picked.contains(i)),
        "a scenario is mined once"
    );
    let second = Mined {
        iteration: 4,
        scenarios: again.clone(),
    };
    p.set_mined(&[first, second]).unwrap();
    let all: Vec<usize> = picked.iter().chain(&again).copied().collect();
    let mut want = base.clone();
    want.extend(all[1..].iter().map(|&i| pool_params[i]));
    assert_eq!(p.scenarios.len(), 4 + 5);
    assert!(p.scenarios == want, "the drawn set, then the 5 last mined");
    // The pool is its own stream: no pool scenario is a training or held-out one.
    let mut held = cfg.clone();
    held.ensemble.holdout = 50;
    let e = sample::ensemble(&held).unwrap();
    for s in &pool {
        assert!(e
            .scenarios
            .iter()
            .all(|t| t.truth != s.truth || t.reference != s.reference));
    }
}

/// The swarm with mining: the personal bests are re-scored after each
/// mining (every cost the swarm holds is of the current set), and the run
/// is the same on every backend.
#[test]
fn a_mining_swarm_rescores_its_bests_and_is_the_same_on_cpu_and_gpu() {
    let (cfg, fam) = small();
    let fly = |backend: &mut dyn Backend| {
        let mut p = problem(&cfg, &fam, backend);
        let solver = Pso::new(cfg.pso.clone()).unwrap();
        let mut st = solver.init(&p).unwrap();
        let mut states = Vec::new();
        while !solver.done(&st) {
            solver.step(&mut p, &mut st).unwrap();
            states.push(serde_json::to_string(&st).unwrap());
        }
        // Every personal best's cost is its cost on the final set.
        let again = p.evaluate(&st.pbest).unwrap();
        assert_eq!(again, st.pbest_cost, "personal bests scored on another set");
        (st, states)
    };
    let (st, cpu_states) = fly(&mut CpuBackend::new(2).unwrap());
    let iterations: Vec<usize> = st.mined.iter().map(|m| m.iteration).collect();
    assert_eq!(iterations, [2, 4, 6]);
    if let Some(mut g) = common::software_gpu() {
        let (_, gpu_states) = fly(&mut g);
        assert!(gpu_states == cpu_states, "mining: GPU ≠ CPU");
    }
}

/// The mining memory: after a mining the personal bests fly only the new
/// scenarios (their other flights are remembered), and the swarm is the one
/// that flies them all again, state for state, in fewer particle-steps.
#[test]
fn remembered_flights_give_the_same_swarm_in_fewer_steps() {
    let (mut cfg, fam) = small();
    cfg.tune.prune = true;
    let fly = |remembers: bool| {
        let mut cpu = CpuBackend::new(2).unwrap();
        let mut p = problem(&cfg, &fam, &mut cpu);
        p.mining.as_mut().unwrap().remembers = remembers;
        let solver = Pso::new(cfg.pso.clone()).unwrap();
        let mut st = solver.init(&p).unwrap();
        let mut states = Vec::new();
        while !solver.done(&st) {
            solver.step(&mut p, &mut st).unwrap();
            states.push(
                serde_json::to_string(&st.pbest_cost).unwrap()
                    + &serde_json::to_string(&st.positions).unwrap(),
            );
        }
        (states, p.steps_flown)
    };
    let (with, fewer) = fly(true);
    let (without, all) = fly(false);
    assert!(with == without, "remembering changed the swarm");
    assert!(
        fewer < all,
        "{fewer} particle-steps remembered, {all} without"
    );
}
