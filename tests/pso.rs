//! The swarm on standard test functions, its bounds, determinism, checkpoints
//! and bad settings.

use quadtune::swarm::checkpoint::{self, Checkpointer};
use quadtune::swarm::executor::Executor;
use quadtune::swarm::observer::Observer;
use quadtune::swarm::problem::{BatchProblem, FnProblem};
use quadtune::swarm::pso::{Boundary, Pso, PsoSettings, Topology};
use quadtune::swarm::solver::Solver;
use quadtune::swarm::state::PsoState;

/// The checkpoint identity these tests write and expect.
fn id(fingerprint: &str) -> checkpoint::CheckpointId {
    checkpoint::CheckpointId {
        producer: "test".into(),
        space: "box".into(),
        fingerprint: fingerprint.into(),
    }
}

fn settings(particles: usize, iterations: usize, seed: u64) -> PsoSettings {
    PsoSettings {
        particles,
        iterations,
        seed,
        ..Default::default()
    }
}

/// Runs `pso` on `problem` from scratch with no observers.
fn run_fresh(pso: &Pso, problem: &mut dyn BatchProblem) -> anyhow::Result<PsoState> {
    Executor::new(pso, problem).run(None)
}

fn minimise(s: PsoSettings, lo: f64, hi: f64, dim: usize, f: fn(&[f64]) -> f64) -> PsoState {
    let pso = Pso::new(s).unwrap();
    let mut p = FnProblem::new(vec![lo; dim], vec![hi; dim], f);
    run_fresh(&pso, &mut p).unwrap()
}

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
            .sum::<f64>()
}

#[test]
fn sphere_converges() {
    let st = minimise(settings(40, 200, 1), -5.0, 5.0, 10, sphere);
    assert!(st.best_cost < 1e-8, "sphere 10-D: {}", st.best_cost);
    // The best cost never increases.
    assert!(st
        .history
        .windows(2)
        .all(|w| w[1].best_cost <= w[0].best_cost));
}

#[test]
fn rosenbrock_converges() {
    let st = minimise(settings(40, 1000, 2), -2.048, 2.048, 2, rosenbrock);
    assert!(st.best_cost < 1e-6, "rosenbrock 2-D: {}", st.best_cost);
    assert!(
        (st.best[0] - 1.0).abs() < 1e-2 && (st.best[1] - 1.0).abs() < 2e-2,
        "{:?}",
        st.best
    );
}

#[test]
fn rastrigin_finds_a_deep_basin() {
    // Many local minima (one per integer point); a 5-D swarm of 60 should get
    // within the global basin or the ring of nearest local minima (cost ≤ 2).
    let mut s = settings(60, 400, 3);
    s.topology = Topology::Ring;
    let st = minimise(s, -5.12, 5.12, 5, rastrigin);
    assert!(st.best_cost < 2.0, "rastrigin 5-D: {}", st.best_cost);
}

#[test]
fn bounded_problems_never_leave_their_bounds() {
    for boundary in [Boundary::Clamp, Boundary::Reflect] {
        let mut s = settings(30, 60, 4);
        s.boundary = boundary;
        s.velocity_clamp = 0.0; // no velocity clamp: the boundary rule alone must hold
        s.c1 = 2.5;
        s.c2 = 2.5;
        let (lo, hi) = (vec![0.1, -3.0, 2.0], vec![5.0, -1.0, 2.5]);
        let pso = Pso::new(s).unwrap();
        // Minimum outside the box: particles press against the bounds.
        let mut outside = 0usize;
        let mut p = FnProblem::new(lo.clone(), hi.clone(), |x: &[f64]| {
            if x.iter()
                .zip(lo.iter().zip(&hi))
                .any(|(v, (l, h))| v < l || v > h)
            {
                outside += 1;
            }
            (x[0] + 10.0).powi(2) + (x[1] - 10.0).powi(2) + x[2]
        });
        let st = run_fresh(&pso, &mut p).unwrap();
        assert_eq!(outside, 0, "{boundary:?}: a particle left the box");
        // Clamping lands exactly on the corner; reflection bounces near it.
        let tol = if boundary == Boundary::Clamp {
            1e-9
        } else {
            0.05
        };
        assert!(
            (st.best[0] - 0.1).abs() < tol && (st.best[1] + 1.0).abs() < tol,
            "{boundary:?} {:?}",
            st.best
        );
    }
}

/// Evaluates the swarm back to front, as a GPU may: the run must not depend
/// on the order in which particles are evaluated.
struct Reversed(FnProblem<fn(&[f64]) -> f64>);

impl BatchProblem for Reversed {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.0.bounds()
    }
    fn evaluate(&mut self, x: &[Vec<f64>]) -> anyhow::Result<Vec<f64>> {
        let mut out: Vec<f64> = x.iter().rev().map(|p| (self.0.f)(p)).collect();
        out.reverse();
        Ok(out)
    }
}

#[test]
fn the_run_depends_on_the_seed_not_on_the_evaluation_order() {
    let a = minimise(settings(20, 30, 7), -5.0, 5.0, 4, rastrigin);
    let pso = Pso::new(settings(20, 30, 7)).unwrap();
    let f: fn(&[f64]) -> f64 = rastrigin;
    let b = run_fresh(
        &pso,
        &mut Reversed(FnProblem::new(vec![-5.0; 4], vec![5.0; 4], f)),
    )
    .unwrap();
    assert_eq!(a, b);
    let c = minimise(settings(20, 30, 8), -5.0, 5.0, 4, rastrigin);
    assert_ne!(a.best, c.best);
}

/// A problem that "dies" (errors) on its n-th evaluation, like a killed run.
struct Killed<P: BatchProblem> {
    inner: P,
    calls: usize,
    die_at: usize,
}

impl<P: BatchProblem> BatchProblem for Killed<P> {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.inner.bounds()
    }
    fn evaluate(&mut self, x: &[Vec<f64>]) -> anyhow::Result<Vec<f64>> {
        self.calls += 1;
        if self.calls == self.die_at {
            anyhow::bail!("killed");
        }
        self.inner.evaluate(x)
    }
}

#[test]
fn killed_during_iteration_3_and_resumed_gives_identical_result() {
    let dir = tempfile::tempdir().unwrap();
    let ck = dir.path().join("ck.json");
    let s = settings(25, 8, 11);
    let (lo, hi) = (vec![-5.0; 6], vec![5.0; 6]);
    let pso = Pso::new(s.clone()).unwrap();
    let whole = run_fresh(&pso, &mut FnProblem::new(lo.clone(), hi.clone(), rastrigin)).unwrap();

    let mut saver = Checkpointer {
        path: ck.clone(),
        id: id("fp"),
        settings: s.clone(),
    };
    let mut dying = Killed {
        inner: FnProblem::new(lo.clone(), hi.clone(), rastrigin),
        calls: 0,
        die_at: 3,
    };
    let err = Executor::new(&pso, &mut dying)
        .observe(&mut saver)
        .run(None)
        .unwrap_err();
    assert_eq!(err.to_string(), "killed");
    let st: PsoState = checkpoint::load(&ck, &id("fp"), &s).unwrap();
    assert_eq!(
        st.iteration, 2,
        "the checkpoint holds the last completed iteration"
    );
    let mut problem = FnProblem::new(lo, hi, rastrigin);
    let resumed = Executor::new(&pso, &mut problem)
        .observe(&mut saver)
        .run(Some(st))
        .unwrap();
    assert_eq!(
        resumed.best.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        whole.best.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(resumed, whole);
}

/// Records what it is shown; fails at a given iteration.
struct Recorder {
    seen: Vec<usize>,
    finished: bool,
    fail_at: Option<usize>,
}

impl Observer<PsoState> for Recorder {
    fn observe(&mut self, s: &PsoState) -> anyhow::Result<()> {
        self.seen.push(s.iteration);
        match self.fail_at {
            Some(k) if k == s.iteration => anyhow::bail!("disk full at {k}"),
            _ => Ok(()),
        }
    }
    fn finish(&mut self, _: &PsoState) -> anyhow::Result<()> {
        self.finished = true;
        Ok(())
    }
}

#[test]
fn observers_see_every_iteration_and_their_errors_stop_the_run() {
    let pso = Pso::new(settings(6, 4, 1)).unwrap();
    let mut rec = Recorder {
        seen: vec![],
        finished: false,
        fail_at: None,
    };
    let mut p = FnProblem::new(vec![-1.0; 2], vec![1.0; 2], sphere);
    Executor::new(&pso, &mut p)
        .observe(&mut rec)
        .run(None)
        .unwrap();
    assert_eq!(rec.seen, [1, 2, 3, 4]);
    assert!(rec.finished);

    let mut failing = Recorder {
        seen: vec![],
        finished: false,
        fail_at: Some(2),
    };
    let mut p = FnProblem::new(vec![-1.0; 2], vec![1.0; 2], sphere);
    let err = Executor::new(&pso, &mut p)
        .observe(&mut failing)
        .run(None)
        .unwrap_err();
    assert_eq!(err.to_string(), "disk full at 2");
    assert_eq!(failing.seen, [1, 2]);
    assert!(!failing.finished);
    assert_eq!(
        p.evaluations,
        2 * 6,
        "the run stopped at the failing observer"
    );
}

/// Raises a "signal" (stores 15 in the flag) when it sees iteration `at`.
struct Raiser<'a> {
    flag: &'a std::sync::atomic::AtomicUsize,
    at: usize,
    seen: usize,
}

impl<St: quadtune::swarm::state::SolverState> Observer<St> for Raiser<'_> {
    fn observe(&mut self, s: &St) -> anyhow::Result<()> {
        self.seen = s.iteration();
        if s.iteration() == self.at {
            self.flag.store(15, std::sync::atomic::Ordering::SeqCst);
        }
        Ok(())
    }
}

/// The executor says why it stopped: a signal stops it after the iteration
/// its observers saw (not before, not in the middle), a stalled best value
/// stops it after the window, and either way the state is whole.
#[test]
fn the_executor_stops_on_a_signal_and_on_tolerance_and_says_so() {
    use quadtune::swarm::solver::Stop;
    use quadtune::swarm::state::SolverState;
    let pso = Pso::new(settings(6, 50, 1)).unwrap();
    let flag = std::sync::atomic::AtomicUsize::new(0);
    let mut raiser = Raiser {
        flag: &flag,
        at: 3,
        seen: 0,
    };
    let mut p = FnProblem::new(vec![-1.0; 2], vec![1.0; 2], sphere);
    let (st, why) = Executor::new(&pso, &mut p)
        .observe(&mut raiser)
        .stop_on(&flag)
        .run_to_stop(None)
        .unwrap();
    assert_eq!((why, st.iteration(), raiser.seen), (Stop::Signal(15), 3, 3));
    assert_eq!(st.history().len(), 3);
    assert_eq!(why.to_string(), "SIGTERM asked it to stop");
    // A flat function: the best never improves, so the run stops after the
    // window (5) plus the first iteration.
    let mut flat = FnProblem::new(vec![-1.0; 2], vec![1.0; 2], |_: &[f64]| 1.0);
    let (st, why) = Executor::new(&pso, &mut flat)
        .tolerance(0.0, 5)
        .run_to_stop(None)
        .unwrap();
    assert_eq!((why, st.iteration()), (Stop::Tolerance, 6));
    // Without either, its iterations.
    let mut p = FnProblem::new(vec![-1.0; 2], vec![1.0; 2], sphere);
    let (st, why) = Executor::new(&pso, &mut p).run_to_stop(None).unwrap();
    assert_eq!((why, st.iteration()), (Stop::Iterations, 50));
}

/// Costs above 10 are failures: they are counted and left out of the mean.
struct Failing;

impl BatchProblem for Failing {
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0], vec![20.0])
    }
    fn evaluate(&mut self, x: &[Vec<f64>]) -> anyhow::Result<Vec<f64>> {
        Ok(x.iter().map(|v| v[0]).collect())
    }
    fn is_failure(&self, cost: f64) -> bool {
        cost > 10.0
    }
}

#[test]
fn the_problem_says_which_costs_are_failures() {
    let pso = Pso::new(settings(50, 1, 5)).unwrap();
    let st = run_fresh(&pso, &mut Failing).unwrap();
    let xs: Vec<f64> = st.positions.iter().map(|x| x[0]).collect();
    let ok: Vec<f64> = xs.iter().cloned().filter(|&x| x <= 10.0).collect();
    let h = &st.history[0];
    assert_eq!(h.diverged, 50 - ok.len());
    assert!(h.diverged > 0 && !ok.is_empty(), "{xs:?}");
    let mean = ok.iter().sum::<f64>() / ok.len() as f64;
    assert_eq!(h.mean_cost, mean);
}

#[test]
fn a_resumed_state_of_the_wrong_shape_is_refused() {
    let pso = Pso::new(settings(5, 5, 1)).unwrap();
    let p = FnProblem::new(vec![0.0; 2], vec![1.0; 2], sphere);
    let mut st = pso.init(&p).unwrap();
    pso.check_state(&p, &st).unwrap();
    st.positions.pop();
    let err = pso.check_state(&p, &st).unwrap_err().to_string();
    assert!(err.contains("inconsistent"), "{err}");
    let mut st = pso.init(&p).unwrap();
    st.iteration = 3;
    let mut p2 = FnProblem::new(vec![0.0; 2], vec![1.0; 2], sphere);
    let err = Executor::new(&pso, &mut p2).run(Some(st)).unwrap_err();
    assert!(err.to_string().contains("inconsistent"), "{err}");
    assert_eq!(p2.evaluations, 0);
}

#[test]
fn bad_settings_and_checkpoints_are_clear_errors() {
    let e = |s: PsoSettings| Pso::new(s).err().map(|e| e.to_string()).unwrap_or_default();
    assert_eq!(e(settings(0, 5, 1)), "pso.particles must be at least 1");
    assert_eq!(e(settings(5, 0, 1)), "pso.iterations must be at least 1");
    let bounds_error = |lo: f64, hi: f64| {
        let pso = Pso::new(settings(5, 5, 1)).unwrap();
        let p = FnProblem::new(vec![lo], vec![hi], sphere);
        pso.init(&p).unwrap_err().to_string()
    };
    assert_eq!(
        bounds_error(1.0, 1.0),
        "bound 0: lo (1) must be below hi (1), both finite"
    );
    assert_eq!(
        bounds_error(2.0, 1.0),
        "bound 0: lo (2) must be below hi (1), both finite"
    );
    let mut s = settings(5, 5, 1);
    s.c1 = f64::NAN;
    assert_eq!(e(s), "pso.c1 must be a finite number ≥ 0, got NaN");
    let mut s = settings(5, 5, 1);
    s.inertia_start = -0.5;
    assert_eq!(
        e(s),
        "pso.inertia_start must be a finite number ≥ 0, got -0.5"
    );

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ck.json");
    std::fs::write(&p, "{ not json").unwrap();
    let load = |path: &std::path::Path, fp: &str, s: PsoSettings| {
        checkpoint::load::<PsoSettings, PsoState>(path, &id(fp), &s)
            .unwrap_err()
            .to_string()
    };
    let err = load(&p, "fp", settings(5, 5, 1));
    assert!(
        err.starts_with(&format!("checkpoint {} is not readable", p.display())),
        "{err}"
    );
    let err = load(&dir.path().join("none.json"), "fp", settings(5, 5, 1));
    assert!(err.starts_with("cannot read checkpoint"), "{err}");
    let pso = Pso::new(settings(5, 5, 1)).unwrap();
    let problem = FnProblem::new(vec![0.0], vec![1.0], sphere);
    checkpoint::save(
        &p,
        &id("fp"),
        &settings(5, 5, 1),
        &pso.init(&problem).unwrap(),
    )
    .unwrap();
    let err = load(&p, "other", settings(5, 5, 1));
    assert!(err.contains("belongs to another run"), "{err}");
    let err = load(&p, "fp", settings(5, 6, 1));
    assert!(err.contains("other swarm settings"), "{err}");
}

#[test]
fn nan_costs_are_rejected() {
    let pso = Pso::new(settings(4, 2, 1)).unwrap();
    let mut p = FnProblem::new(vec![0.0], vec![1.0], |_: &[f64]| f64::NAN);
    let err = run_fresh(&pso, &mut p).unwrap_err().to_string();
    assert!(err.contains("costs must be numbers or +∞"), "{err}");
}
