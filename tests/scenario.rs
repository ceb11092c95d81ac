//! The paper's scenario (docs/design.md §2) and other trajectories, on the f32 kernel.

use quadtune::config::{AxisReference, Config};
use quadtune::kernel::flight::{reference, reference_increment, Status};
use quadtune::kernel::params::{FlightParams, UNIT_GAINS};
use quadtune::model::cascade_f64::{fly_pid64, reference64, reference_rate64};
use quadtune::sim::record::fly_recorded;

/// Issue 2's acceptance bounds around Table 6's PID row (paper: 5.17 %, 2.9 s, 1.003, 1.49).
#[test]
fn pid_flight_reproduces_table6_x_and_y() {
    let cfg = Config::default();
    let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    assert_eq!(f.last.status(), Some(Status::Finished));
    let m = f.metrics(&cfg);
    let x = m[0].1;
    let y = m[1].1;
    let mp = x.overshoot_pct.unwrap();
    let tr = x.rise_time_s.unwrap();
    assert!((4.6..=5.6).contains(&mp), "x overshoot {mp}");
    assert!((2.3..=2.9).contains(&tr), "x rise {tr}");
    assert!((0.90..=1.10).contains(&x.itae), "x ITAE {}", x.itae);
    let ratio = y.itae / x.itae;
    assert!((1.45..=1.55).contains(&ratio), "ITAE y/x {ratio}");
    // The reconstructed scenario's known departures from the paper (docs/design.md §2):
    // z overshoots ~22 % (paper 6.95 %) and x settles in ~17.6 s (paper 26.5 s).
    let z = m[2].1;
    assert!((20.0..25.0).contains(&z.overshoot_pct.unwrap()), "{z:?}");
    assert!((16.5..18.5).contains(&x.settling_time_s.unwrap()), "{x:?}");
}

/// Recording a flight does not change it: the recorded flight ends in the
/// bits the batch backend's unrecorded flight of the same scenario ends in,
/// on the paper's scenario and with a payload (two independent paths, not
/// one pure function run twice, which would pass trivially).
#[test]
fn a_recorded_flight_is_the_batch_backends_flight_bit_for_bit() {
    use quadtune::backend::{cpu::CpuBackend, Backend, Batch};
    let mut cfg = Config::default();
    for delta in [0.0, 0.15] {
        cfg.payload.delta = delta;
        let p = FlightParams::pid(&cfg);
        let recorded = fly_recorded(&p, &UNIT_GAINS);
        let flown = CpuBackend::new(1)
            .unwrap()
            .run(&Batch::new(std::slice::from_ref(&p), &[UNIT_GAINS]))
            .unwrap();
        assert_eq!(
            bytemuck::bytes_of(&recorded.last),
            bytemuck::bytes_of(&flown[0]),
            "payload {delta}"
        );
        assert_eq!(
            recorded.samples.len(),
            p.n_steps as usize,
            "payload {delta}"
        );
    }
}

fn helix() -> Config {
    let mut cfg = Config::default();
    let circle = |amp: f64, phase: f64, offset: f64| AxisReference {
        offset,
        amplitude: amp,
        omega: 0.4,
        phase,
        ..Default::default()
    };
    cfg.reference.x = circle(0.5, std::f64::consts::FRAC_PI_2, -0.5);
    cfg.reference.y = circle(0.5, 0.0, 0.0);
    cfg.reference.z = AxisReference {
        ramp: 0.05,
        ramp_at: 2.0,
        step: 0.2,
        step_at: 1.0,
        ..Default::default()
    };
    cfg.reference.psi = AxisReference {
        ramp: 0.02,
        ..Default::default()
    };
    cfg.sim.horizon = 20.0;
    cfg
}

/// The kernel's reference, its exact per-step increment and the f64 analytic rate agree.
#[test]
fn reference_increments_match_values_and_rates() {
    let cfg = helix();
    let p = FlightParams::pid(&cfg);
    let refs = cfg.reference.axes();
    let dt = cfg.sim.dt;
    for (i, r) in refs.iter().enumerate() {
        let mut sum = reference(&p, i, 0.0) as f64;
        for k in 0..cfg.steps() {
            sum += reference_increment(&p, i, k) as f64;
            let t1 = (k + 1) as f64 * dt;
            if k % 997 == 0 {
                let exact = reference64(r, t1);
                assert!(
                    (sum - exact).abs() < 1e-5,
                    "channel {i} step {k}: {sum} vs {exact}"
                );
                let fd = (reference64(r, t1 + 1e-6) - reference64(r, t1 - 1e-6)) / 2e-6;
                if (t1 - r.ramp_at).abs() > 1e-3 && (t1 - r.step_at).abs() > 1e-3 {
                    assert!(
                        (fd - reference_rate64(r, t1)).abs() < 1e-5,
                        "rate of {i} at {t1}"
                    );
                }
            }
        }
    }
}

/// A helix (circle in x–y, climbing z, turning ψ): the f32 kernel tracks the f64 model.
#[test]
fn helix_flight_agrees_with_f64_model() {
    let cfg = helix();
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let f64_flight = fly_pid64(&cfg);
    assert_eq!(f32_flight.last.status(), Some(Status::Finished));
    let mut worst = 0.0f64;
    for (s, a) in f32_flight.samples.iter().zip(&f64_flight.states) {
        for i in 0..6 {
            worst = worst.max((s.state[i] as f64 - a[i]).abs());
        }
    }
    assert!(worst < 2e-5, "helix state differs by {worst:e}");
    let it = f32_flight.itae();
    for c in [0, 1, 2, 5] {
        let rel = (it[c] - f64_flight.itae[c]).abs() / f64_flight.itae[c];
        assert!(
            rel < 1e-4,
            "channel {c}: {} vs {} ({rel:e})",
            it[c],
            f64_flight.itae[c]
        );
    }
    // The loops lag a moving reference: tracking error is real, not zero.
    assert!(it[0] > 1.0, "x ITAE {}", it[0]);
}

/// An unstable controller leaves the envelope and pays a ranked penalty.
#[test]
fn diverging_flight_is_penalised_and_ranked() {
    let mut cfg = Config::default();
    cfg.pid.phi.kp = -2.0;
    let a = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    cfg.pid.phi.kp = -0.5;
    let b = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    for f in [&a, &b] {
        assert_eq!(
            f.last.status(),
            Some(quadtune::kernel::flight::Status::Diverged)
        );
        assert!(f.last.cost.is_finite() && f.last.cost >= quadtune::kernel::params::PENALTY);
    }
    assert!(a.last.diverged_at < b.last.diverged_at);
    assert!(
        a.last.cost > b.last.cost,
        "earlier divergence must cost more"
    );
}
