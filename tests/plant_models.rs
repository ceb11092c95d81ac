//! The f32 kernel against the independent f64 model (docs/design.md §8).

use nalgebra::Vector4;
use quadtune::config::Config;
use quadtune::kernel::params::{FlightParams, UNIT_GAINS};
use quadtune::model::cascade_f64::fly_pid64;
use quadtune::model::plant_f64::{Plant64, State64};
use quadtune::sim::record::fly_recorded;

/// Open loop, tumbling: large body rates and unequal torques excite every
/// kinematic and gyroscopic term, so a wrong sign in either model shows at once.
#[test]
fn open_loop_tumble_agrees_with_f64_model() {
    let cfg = Config::default();
    let p = FlightParams::pid(&cfg);
    let plant = Plant64::new(&cfg.plant);
    let init = [
        0.0, 0.0, 0.0, 0.2, -0.3, 0.4, 0.5, -0.2, 0.1, 3.0, -2.0, 4.0,
    ];
    let mut s32 = init.map(|v| v as f32);
    let mut s64 = State64::from_array(&init);
    let u = [6.5f32, 0.01, -0.02, 0.003];
    let u64 = Vector4::new(6.5, 0.01f32 as f64, -0.02f32 as f64, 0.003f32 as f64);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        s32 = quadtune::kernel::flight::rk4(
            &p,
            &s32,
            &u,
            p.inv_m,
            &[p.inv_jx, p.inv_jy, p.inv_jz],
            &quadtune::kernel::flight::Air::NONE,
        );
        s64 = plant.rk4(&s64, &u64, &nalgebra::Vector3::zeros(), cfg.sim.dt);
        let a = s64.to_array();
        for i in 0..12 {
            worst = worst.max((s32[i] as f64 - a[i]).abs() / (1.0 + a[i].abs()));
        }
    }
    // f32 round-off over 200 steps of a fast tumble: measured ~1e-6.
    // A flipped gyroscopic or kinematic sign gives errors of order 1e-2.
    assert!(
        worst < 2e-5,
        "f32 vs f64 tumble, worst scaled error {worst:e}"
    );
    // And the motion is not trivial: the rates really changed the attitude.
    assert!((s64.eta[2] - 0.4).abs() > 0.1);
}

/// The paper's PID flight, 30 s: trajectories and ITAE of both models.
#[test]
fn pid_flight_agrees_with_f64_model() {
    let cfg = Config::default();
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let f64_flight = fly_pid64(&cfg);
    assert_eq!(f32_flight.samples.len() + 1, f64_flight.states.len());
    let mut worst_pos = 0.0f64;
    let mut worst_ang = 0.0f64;
    for (s, a) in f32_flight.samples.iter().zip(&f64_flight.states) {
        for i in 0..3 {
            worst_pos = worst_pos.max((s.state[i] as f64 - a[i]).abs());
            worst_ang = worst_ang.max((s.state[3 + i] as f64 - a[3 + i]).abs());
        }
    }
    // Bound: 1e-5 m on a 0.1–0.15 m step (measured ~1e-7), 1e-5 rad on attitude.
    assert!(worst_pos < 1e-5, "position differs by {worst_pos:e} m");
    assert!(worst_ang < 1e-5, "attitude differs by {worst_ang:e} rad");
    let it32 = f32_flight.itae();
    for c in [0, 1, 2] {
        let rel = (it32[c] - f64_flight.itae[c]).abs() / f64_flight.itae[c];
        assert!(
            rel < 1e-4,
            "channel {c}: ITAE f32 {} vs f64 {} (rel {rel:e})",
            it32[c],
            f64_flight.itae[c]
        );
    }
}

/// A payload flight exercises the mass/inertia switch in both models.
#[test]
fn payload_flight_agrees_with_f64_model() {
    let mut cfg = Config::default();
    cfg.payload.delta = 0.15;
    cfg.payload.at = 10.0;
    cfg.sim.horizon = 20.0;
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let f64_flight = fly_pid64(&cfg);
    // Both flights are whole (no early divergence): the f32 one records the
    // state at the start of each of its steps, the f64 one that and the
    // final state, so the comparison below is step by step over all 20 s.
    assert_eq!(
        f32_flight.last.status(),
        Some(quadtune::kernel::flight::Status::Finished),
        "the f32 payload flight did not finish"
    );
    assert_eq!(
        f32_flight.samples.len(),
        cfg.steps() as usize,
        "the f32 flight stopped early"
    );
    assert_eq!(
        f64_flight.states.len(),
        f32_flight.samples.len() + 1,
        "the f64 flight stopped early"
    );
    let mut worst = 0.0f64;
    for (s, a) in f32_flight.samples.iter().zip(&f64_flight.states) {
        worst = worst.max((s.state[2] as f64 - a[2]).abs());
    }
    assert!(worst < 1e-5, "z differs by {worst:e} m");
    // The payload visibly pulls z down right after it is added (the z loop then recovers).
    let z_at = |t: f64| f64_flight.states[(t / cfg.sim.dt) as usize][2];
    assert!(
        z_at(10.5) < z_at(10.0) - 1e-3,
        "{} {}",
        z_at(10.0),
        z_at(10.5)
    );
}
