//! The optimisers on standard test functions (`quadtune optimize`): CMA-ES
//! must show its known behaviour — a wrong step-size rule or covariance
//! update misses these bounds by orders of magnitude — and PSO must solve
//! the easy case. Numbers measured 2026-12-15 (they are deterministic).

mod common;
use common::{assert_bad_input, assert_ok, quadtune, stdout};

use quadtune::swarm::cmaes::{bound_transform, Cmaes, CmaesSettings};
use quadtune::swarm::functions::TestFunction;
use quadtune::swarm::problem::FnProblem;
use quadtune::swarm::solver::Solver;

fn optimize(args: &[&str]) -> serde_json::Value {
    let mut a = vec!["optimize", "--json"];
    a.extend_from_slice(args);
    let o = quadtune(&a);
    assert_ok(&o);
    serde_json::from_str(&stdout(&o)).unwrap()
}

fn evals_to_target(v: &serde_json::Value) -> u64 {
    v["evals_to_target"]
        .as_u64()
        .unwrap_or_else(|| panic!("target not reached: {v}"))
}

#[test]
fn cmaes_solves_sphere_ellipsoid_and_rosenbrock_at_its_known_cost() {
    // 10-D, target 1e-8. Measured: sphere 1,285, ellipsoid (condition 1e6)
    // 5,800, Rosenbrock from x = 0.1·1 with σ = 0.5: 5,568 evaluations.
    // Without covariance adaptation the ellipsoid needs ~10⁵ or more;
    // without step-size adaptation the sphere never reaches 1e-8.
    let sphere = optimize(&[
        "--function",
        "sphere",
        "--evals",
        "20000",
        "--target",
        "1e-8",
    ]);
    assert!(
        (800..=2_500).contains(&evals_to_target(&sphere)),
        "{sphere}"
    );
    let elli = optimize(&[
        "--function",
        "ellipsoid",
        "--evals",
        "20000",
        "--target",
        "1e-8",
    ]);
    assert!((3_000..=10_000).contains(&evals_to_target(&elli)), "{elli}");
    let rosen = optimize(&[
        "--function",
        "rosenbrock",
        "--x0",
        "0.1",
        "--sigma0",
        "0.5",
        "--evals",
        "20000",
        "--target",
        "1e-8",
    ]);
    assert!(
        (3_000..=10_000).contains(&evals_to_target(&rosen)),
        "{rosen}"
    );
    for x in rosen["best_x"].as_array().unwrap() {
        assert!((x.as_f64().unwrap() - 1.0).abs() < 1e-3, "{rosen}");
    }
}

#[test]
fn ipop_restarts_solve_rastrigin_where_one_run_does_not() {
    let one = optimize(&[
        "--function",
        "rastrigin",
        "--evals",
        "20000",
        "--target",
        "1e-8",
    ]);
    assert!(
        one["evals_to_target"].is_null() && one["best_f"].as_f64().unwrap() > 1.0,
        "{one}"
    );
    // Measured: 54,205 evaluations with λ doubling from 10.
    let ipop = optimize(&[
        "--function",
        "rastrigin",
        "--evals",
        "200000",
        "--restarts",
        "9",
        "--target",
        "1e-8",
    ]);
    assert!(evals_to_target(&ipop) <= 150_000, "{ipop}");
}

#[test]
fn pso_solves_the_sphere() {
    let v = optimize(&[
        "--function",
        "sphere",
        "--optimizer",
        "pso",
        "--evals",
        "20000",
        "--target",
        "1e-8",
    ]);
    assert!(evals_to_target(&v) <= 10_000, "{v}");
}

#[test]
fn the_bounds_hold_and_are_reachable() {
    // Sphere on [1, 2]^5: the optimum is the corner (1, …, 1), value 5.
    let v = optimize(&[
        "--function",
        "sphere",
        "--dim",
        "5",
        "--lower",
        "1",
        "--upper",
        "2",
        "--evals",
        "5000",
    ]);
    assert!((v["best_f"].as_f64().unwrap() - 5.0).abs() < 1e-8, "{v}");
    for x in v["best_x"].as_array().unwrap() {
        let x = x.as_f64().unwrap();
        assert!((1.0..=2.0).contains(&x), "{v}");
    }
    // pycma's transform: identity inside the margins, continuous, inside the box.
    for i in -4000..4000 {
        let x = i as f64 * 0.001;
        let t = bound_transform(x, 0.0, 1.0);
        assert!((0.0..=1.0).contains(&t), "T({x}) = {t}");
        assert!(
            (bound_transform(x + 1e-7, 0.0, 1.0) - t).abs() < 1e-6,
            "jump at {x}"
        );
        if (0.05..=0.9).contains(&x) {
            assert_eq!(t, x);
        }
    }
}

#[test]
fn cmaes_resumes_bit_for_bit_from_a_serialised_state() {
    let settings = CmaesSettings {
        iterations: 40,
        restarts: 2,
        seed: 9,
        ..CmaesSettings::default()
    };
    let solver = Cmaes::new(settings).unwrap();
    let mut problem = FnProblem::new(vec![-5.0; 6], vec![5.0; 6], |x: &[f64]| {
        TestFunction::Rosenbrock.eval(x)
    });
    let mut whole = solver.init(&problem).unwrap();
    while !solver.done(&whole) {
        solver.step(&mut problem, &mut whole).unwrap();
    }
    let mut half = solver.init(&problem).unwrap();
    for _ in 0..17 {
        solver.step(&mut problem, &mut half).unwrap();
    }
    let text = serde_json::to_string(&half).unwrap();
    let mut resumed: quadtune::swarm::cmaes::CmaesState = serde_json::from_str(&text).unwrap();
    solver.check_state(&problem, &resumed).unwrap();
    while !solver.done(&resumed) {
        solver.step(&mut problem, &mut resumed).unwrap();
    }
    assert_eq!(resumed, whole);
    // And it made progress: the best is far below the first generation's.
    assert!(
        whole.best_cost < 0.1 * whole.history[0].best_cost,
        "{:?}",
        whole.history
    );
}

#[test]
fn bad_optimize_input_is_one_line_and_exit_2() {
    assert_bad_input(
        &quadtune(&["optimize", "--function", "sphere", "--dim", "0"]),
        "--dim must be in 1..=10000",
    );
    assert_bad_input(
        &quadtune(&[
            "optimize",
            "--function",
            "sphere",
            "--lower",
            "3",
            "--upper",
            "1",
        ]),
        "--lower (3) must be below --upper (1)",
    );
    assert_bad_input(
        &quadtune(&["optimize", "--function", "sphere", "--lambda", "1"]),
        "cmaes.lambda must be 0",
    );
    // A budget that cannot pay for one batch is refused, not run to `inf`.
    for (opt, batch) in [("cmaes", "CMA-ES batch of 10"), ("pso", "PSO batch of 40")] {
        assert_bad_input(
            &quadtune(&[
                "optimize",
                "--function",
                "sphere",
                "--optimizer",
                opt,
                "--evals",
                "0",
            ]),
            &format!("--evals 0 is less than one {batch} evaluations"),
        );
    }
}

/// The run says why it stopped, and names the optimiser as people do.
#[test]
fn optimize_says_why_it_stopped() {
    let v = optimize(&["--function", "sphere", "--dim", "4", "--evals", "100"]);
    assert_eq!(v["stop"], "budget", "{v}");
    assert!(v["evals"].as_u64().unwrap() <= 100);
    let v = optimize(&[
        "--function",
        "sphere",
        "--dim",
        "4",
        "--target",
        "1e-3",
        "--evals",
        "100000",
    ]);
    assert_eq!(v["stop"], "target", "{v}");
    assert!(v["best_f"].as_f64().unwrap() <= 1e-3);
    let o = quadtune(&[
        "optimize",
        "--function",
        "sphere",
        "--optimizer",
        "pso",
        "--evals",
        "80",
    ]);
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        line.starts_with("sphere 10-D, PSO: ")
            && line.contains("stopped because the evaluation budget was spent"),
        "{line}"
    );
}
