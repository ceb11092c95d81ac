//! The 8-lane CPU backend against the scalar reference: every flight of a
//! random swarm (diverging ones included) bit-identical, whatever the group
//! padding and the thread count.

use quadtune::backend::compare::{compare, random_swarm};
use quadtune::backend::cpu::{CpuBackend, Width};
use quadtune::backend::{Backend, Batch};
use quadtune::config::{Config, ScenarioConfig};
use quadtune::controllers::Families;
use quadtune::tune::problem::tuning_scenarios;

#[test]
fn eight_lanes_equal_the_scalar_reference_bit_for_bit() {
    let mut cfg = Config::default();
    cfg.sim.horizon = 20.0;
    cfg.tune.scenarios = vec![
        ScenarioConfig {
            payload: 0.0,
            at: 0.0,
        },
        ScenarioConfig {
            payload: 0.15,
            at: 8.0,
        },
    ];
    let fam = Families::train(&cfg).unwrap();
    let sc = tuning_scenarios(&cfg, &fam).unwrap();
    // 203 particles: the last group of each scenario is padded.
    let gains = random_swarm(203, 5, cfg.tune.lower, cfg.tune.upper);
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &sc,
        gains: &gains,
    };
    let scalar = CpuBackend::with_width(2, Width::Scalar)
        .unwrap()
        .run(&batch)
        .unwrap();
    let lanes1 = CpuBackend::with_width(1, Width::Lanes8)
        .unwrap()
        .run(&batch)
        .unwrap();
    let lanes2 = CpuBackend::with_width(2, Width::Lanes8)
        .unwrap()
        .run(&batch)
        .unwrap();
    for (name, other) in [
        ("8 lanes, 1 thread", &lanes1),
        ("8 lanes, 2 threads", &lanes2),
    ] {
        let c = compare(&scalar, other, 203, 2);
        assert_eq!(c.bit_identical, c.pairs, "{name}: {c:?}");
        assert!(c.divergence_agree);
    }
    let diverged = scalar
        .iter()
        .filter(|s| s.status == quadtune::kernel::flight::Status::Diverged)
        .count();
    assert!(
        diverged > 10 && diverged < 396,
        "mixed swarm expected, {diverged} diverged"
    );
}

/// Per-particle controllers (the `pid` and `anfis` spaces): eight lanes, each
/// its own PID gains and ANFIS, equal the one-flight path that flies the
/// scenario with the particle's controller patched in.
#[test]
fn per_particle_controllers_in_lanes_equal_the_scalar_reference() {
    use quadtune::config::SpaceKind;
    use quadtune::tune::space::Space;
    let mut cfg = Config::default();
    cfg.sim.horizon = 8.0;
    let fam = Families::train(&cfg).unwrap();
    for kind in [SpaceKind::Pid, SpaceKind::Anfis] {
        let space = Space::new(kind, &cfg, &fam).unwrap();
        let sc = quadtune::tune::problem::tuning_scenarios_of(&cfg, Some(&fam), space.controller)
            .unwrap();
        // 21 particles: groups of 8, the last padded.
        let (gains, ctl) = space.flown(&space.random_points(21, 4)).unwrap();
        assert_eq!(ctl.len(), 21);
        let batch = Batch::new(&sc, &gains).with_controllers(&ctl);
        let scalar = CpuBackend::with_width(1, Width::Scalar)
            .unwrap()
            .run(&batch)
            .unwrap();
        let lanes = CpuBackend::with_width(2, Width::Lanes8)
            .unwrap()
            .run(&batch)
            .unwrap();
        let c = compare(&scalar, &lanes, 21, 1);
        assert_eq!(c.bit_identical, c.pairs, "{kind}: {c:?}");
        // The controllers matter: the same gains with the scenario's own
        // controller fly differently.
        let shared = CpuBackend::new(1)
            .unwrap()
            .run(&Batch::new(&sc, &gains))
            .unwrap();
        let same = compare(&shared, &lanes, 21, 1).bit_identical;
        assert!(same < 21, "{kind}: per-particle controllers were ignored");
    }
}
