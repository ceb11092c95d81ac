//! docs/design.md §13: no operation whose result WGSL leaves to the implementation
//! (min/max/clamp of NaN, float→int of NaN or out of range) reaches a
//! flight's outcome. Flights driven into ∞ and NaN on purpose freeze at
//! their last finite state, diverged, identically on the CPU (scalar and
//! eight lanes) and the GPU.

use quadtune::backend::compare::compare;
use quadtune::backend::cpu::{CpuBackend, Width};
use quadtune::backend::gpu::{GpuBackend, GpuOptions};
use quadtune::backend::{Backend, Batch};
use quadtune::config::Config;
use quadtune::controllers::{flight_params, Controller, Families};
use quadtune::kernel::flight::{FlightState, Status};
use quadtune::kernel::params::FlightParams;

/// (name, flight constants, the step it must diverge at, if known).
fn cases() -> Vec<(&'static str, FlightParams, Option<u32>)> {
    let mut cfg = Config::default();
    cfg.sim.horizon = 2.0;
    let fam = Families::train(&Config::default()).unwrap();
    let pid = flight_params(&cfg, Controller::Pid, Some(&fam)).unwrap();
    let anfis = flight_params(&cfg, Controller::AnfisI, Some(&fam)).unwrap();
    let with = |base: &FlightParams, i: usize, v: f32| {
        let mut p = *base;
        p.initial_motion[i] = v;
        p
    };
    vec![
        // p = 1e30 rad/s: q·r and p·q overflow inside the first RK4 step.
        ("roll rate 1e30, PID", with(&pid, 5, 1e30), Some(1)),
        ("roll rate 1e30, ANFIS+I", with(&anfis, 5, 1e30), Some(1)),
        // vz = 3e38 m/s: the z command kd·(−vz) overflows to −∞ before the clamp.
        ("climb 3e38, PID", with(&pid, 4, 3e38), Some(0)),
        // … and through Gd·ė the ANFIS memberships become NaN (exp of NaN).
        ("climb 3e38, ANFIS+I", with(&anfis, 4, 3e38), Some(0)),
        // p = 1e25: RK4's stage angles reach ~1e21 rad (a sin/cos of a huge
        // argument, whose quadrant must not be a float→int out of range); the
        // step stays finite and the envelope ends the flight next step.
        ("roll rate 1e25, PID", with(&pid, 5, 1e25), None),
        ("an ordinary flight", pid, None),
    ]
}

fn finite(s: &FlightState) -> bool {
    s.rel_state
        .iter()
        .chain(&s.integ)
        .chain(&s.filt)
        .chain(&s.pref)
        .chain(&s.itae)
        .chain(&s.block)
        .chain(&s.rotor)
        .all(|v| v.is_finite())
        && s.cost.is_finite()
}

#[test]
fn flights_driven_into_inf_and_nan_freeze_identically_on_every_backend() {
    let cases = cases();
    let scenarios: Vec<FlightParams> = cases.iter().map(|c| c.1).collect();
    // Nine particles (unit gains): one group of eight and a padded one.
    let gains = vec![[1.0f32; 12]; 9];
    let batch = Batch::new(&scenarios, &gains);
    let scalar = CpuBackend::with_width(1, Width::Scalar)
        .unwrap()
        .run(&batch)
        .unwrap();
    let lanes = CpuBackend::with_width(2, Width::Lanes8)
        .unwrap()
        .run(&batch)
        .unwrap();
    let c = compare(&scalar, &lanes, 9, scenarios.len());
    assert_eq!(c.bit_identical, c.pairs, "lanes vs scalar: {c:?}");
    for (k, (name, _, at)) in cases.iter().enumerate() {
        let s = &scalar[k];
        if *name == "an ordinary flight" {
            assert_eq!(s.status, Status::Finished as u32, "{name}");
            continue;
        }
        assert_eq!(s.status, Status::Diverged as u32, "{name}");
        if let Some(at) = at {
            assert_eq!(s.diverged_at, *at, "{name}");
            assert!(
                finite(s),
                "{name}: the frozen state holds a non-finite value: {s:?}"
            );
        }
    }
    match GpuBackend::new(&GpuOptions {
        fallback: true,
        ..Default::default()
    }) {
        Ok(mut g) => {
            let gpu = g.run(&batch).unwrap();
            let c = compare(&scalar, &gpu, 9, scenarios.len());
            assert_eq!(c.bit_identical, c.pairs, "GPU vs CPU: {c:?}");
        }
        Err(e) => {
            if std::env::var_os("QUADTUNE_REQUIRE_GPU").is_some_and(|v| v == "1") {
                panic!("QUADTUNE_REQUIRE_GPU=1 but no GPU adapter: {e:#}");
            }
            eprintln!("skipping the GPU half (no adapter): {e:#}");
        }
    }
}
