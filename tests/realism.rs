//! Plant realism (docs/design.md §10): a true plant the controller does not
//! know and a disturbed start — in the f32 kernel against the independent
//! f64 model, and in the direction physics says.

mod common;
use common::{assert_bad_input, quadtune, write_config};

use quadtune::config::Config;
use quadtune::kernel::flight::Status;
use quadtune::kernel::noise::irwin_hall;
use quadtune::kernel::params::{FlightParams, UNIT_GAINS};
use quadtune::model::cascade_f64::{fly_pid64, fly_pid64_with_noise, Flight64};
use quadtune::sim::record::{fly_recorded, Recorded};

/// True mass +20 %, inertia +30 %, rotors 5 % weaker, arms 2 % longer,
/// yaw drag 10 % higher — none known to the controller — and a tilted,
/// moving, spinning start.
fn realistic() -> Config {
    let mut cfg = Config::default();
    cfg.truth.mass_scale = 1.2;
    cfg.truth.inertia_scale = [1.3, 1.3, 1.3];
    cfg.truth.thrust_coeff_scale = 0.95;
    cfg.truth.arm_length_scale = 1.02;
    cfg.truth.drag_coeff_scale = 1.1;
    cfg.reference.initial_attitude = [0.1, -0.05];
    cfg.reference.initial_velocity = [0.2, -0.1, 0.1];
    cfg.reference.initial_body_rates = [0.3, 0.0, -0.2];
    cfg
}

/// Largest |f32 − f64| of positions and of angles over the flight, the
/// largest relative ITAE difference of x, y, z, and ψ's.
fn distance(a: &Recorded, b: &Flight64) -> (f64, f64, f64, f64) {
    let (mut pos, mut ang) = (0.0f64, 0.0f64);
    for (s, t) in a.samples.iter().zip(&b.states) {
        for i in 0..3 {
            pos = pos.max((s.state[i] as f64 - t[i]).abs());
            ang = ang.max((s.state[3 + i] as f64 - t[3 + i]).abs());
        }
    }
    let itae = a.itae();
    let rel = |c: usize| (itae[c] - b.itae[c]).abs() / b.itae[c].abs().max(1e-9);
    (pos, ang, rel(0).max(rel(1)).max(rel(2)), rel(5))
}

#[test]
fn true_plant_and_disturbed_start_agree_with_the_f64_model() {
    let cfg = realistic();
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    assert_eq!(f32_flight.last.status(), Some(Status::Finished));
    let f64_flight = fly_pid64(&cfg);
    let (pos, ang, rel, rel_psi) = distance(&f32_flight, &f64_flight);
    eprintln!("true plant: position {pos:e} m, angle {ang:e} rad, ITAE xyz {rel:e}, ψ {rel_psi:e}");
    // Measured: 1.3e-5 m (z, late: the z integral carries the 20 % weight
    // deficit, ≈ 0.85, where an f32 ulp is 6e-8 and the increments dt·e fall
    // below it — the f32 integrator stalls ~1e-5 m off), 4.2e-7 rad, ITAE
    // 4.1e-5 on x, y, z and 6.3e-4 on ψ (whose ITAE is only 5e-4).
    assert!(pos < 3e-5, "position differs by {pos:e} m");
    assert!(ang < 1e-5, "attitude differs by {ang:e} rad");
    assert!(rel < 1e-4, "ITAE x, y, z differs by {rel:e}");
    assert!(rel_psi < 2e-3, "ITAE ψ differs by {rel_psi:e}");
    // The start really is the configured one.
    let s0 = &f32_flight.samples[0].state;
    assert_eq!([s0[3], s0[4]], [0.1f32, -0.05]);
    assert_eq!([s0[6], s0[9], s0[11]], [0.2f32, 0.3, -0.2]);

    // The comparison sees the terms: an f64 model that ignored the true
    // plant (or the start) would be far outside the bounds.
    let mut blind = cfg.clone();
    blind.truth = Config::default().truth;
    let (pos, _, rel, _) = distance(&f32_flight, &fly_pid64(&blind));
    assert!(
        pos > 1e-3 && rel > 1e-2,
        "ignoring the true plant must show: {pos:e} {rel:e}"
    );
    let mut still = cfg.clone();
    still.reference.initial_attitude = [0.0, 0.0];
    let (_, ang, _, _) = distance(&f32_flight, &fly_pid64(&still));
    assert!(ang > 1e-2, "ignoring the tilted start must show: {ang:e}");
}

#[test]
fn an_unknown_heavier_plant_sags_and_the_z_integral_recovers() {
    let nominal = Config::default();
    let mut heavy = nominal.clone();
    heavy.truth.mass_scale = 1.2;
    let fly = |c: &Config| fly_recorded(&FlightParams::pid(c), &UNIT_GAINS);
    let (n, h) = (fly(&nominal), fly(&heavy));
    // The feed-forward m·g is 20 % short: z lags its step, so ITAE z grows…
    assert!(
        h.itae()[2] > 1.5 * n.itae()[2],
        "{} vs {}",
        h.itae()[2],
        n.itae()[2]
    );
    let z = |f: &Recorded, t: f64| f.samples[(t / 1e-3) as usize].state[2];
    assert!(
        z(&h, 2.0) < z(&n, 2.0) - 0.01,
        "the heavier plant must rise slower"
    );
    // …and the integral (z has ki = 1.5) brings it back to the reference.
    assert!((z(&h, 29.9) - 0.1).abs() < 1e-3, "final z {}", z(&h, 29.9));
    // x and y have no integral but need none: the attitude loops compensate
    // the inertia, and x still settles on its step.
    let x = |f: &Recorded| f.samples.last().unwrap().state[0];
    assert!((x(&h) - 0.1).abs() < 1e-3);
}

#[test]
fn a_tilted_start_is_levelled() {
    let mut cfg = Config::default();
    cfg.reference.initial_attitude = [0.3, -0.2];
    let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    assert_eq!(f.last.status(), Some(Status::Finished));
    let last = f.samples.last().unwrap().state;
    assert!(last[3].abs() < 1e-3 && last[4].abs() < 1e-3, "{last:?}");
    // The tilt throws the drone sideways first: +φ accelerates it towards −y.
    let y_early = f.samples[500].state[1];
    let nominal = fly_recorded(&FlightParams::pid(&Config::default()), &UNIT_GAINS);
    assert!(y_early < nominal.samples[500].state[1] - 1e-3, "{y_early}");
}

/// Drag 0.1 N·s/m in a 1.5 m/s wind along (x, y) with a 2 m/s gust at
/// 8–11 s and a sine on z.
fn windy() -> Config {
    use quadtune::config::{WindAxis, WindSine};
    let mut cfg = Config::default();
    cfg.plant.drag_coeff_translational = 0.1;
    cfg.wind.mean = [1.2, -0.9, 0.0];
    cfg.wind.gust_amplitude = 2.0;
    cfg.wind.gust_direction = [0.0, 1.0, 0.3];
    cfg.wind.gust_start = 8.0;
    cfg.wind.gust_length = 3.0;
    cfg.wind.sines = vec![WindSine {
        axis: WindAxis::Z,
        amplitude: 0.4,
        omega: 1.3,
        phase: 0.2,
    }];
    cfg
}

#[test]
fn wind_and_drag_agree_with_the_f64_model_and_a_flipped_drag_shows() {
    let cfg = windy();
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    assert_eq!(f32_flight.last.status(), Some(Status::Finished));
    let (pos, ang, rel, _) = distance(&f32_flight, &fly_pid64(&cfg));
    eprintln!("wind: position {pos:e} m, angle {ang:e} rad, ITAE xyz {rel:e}");
    // Measured: 3.4e-4 m (x, at the end), 6.5e-6 rad, ITAE 1.4e-4. Not
    // round-off of the new terms but of the f32 derivative filters: held
    // ~1.5 m off its step by the wind, x's filter state f has an ulp of
    // 1.2e-7, the per-step increments dt·ė of a slow drift fall below it, ė
    // is off by up to N·ulp ≈ 1e-5 m/s, and the weak position loop (kp =
    // 0.011) turns that bias into ~1e-4 m (consistent: N = 30 gives 2.1e-4
    // m, N = 10 7.8e-5 m). The nominal flight, whose errors go to zero,
    // agrees to 3e-7 m.
    assert!(pos < 1e-3, "position differs by {pos:e} m");
    assert!(ang < 2e-5, "attitude differs by {ang:e} rad");
    assert!(rel < 5e-4, "ITAE x, y, z differs by {rel:e}");
    // Drag with the wrong sign, or the wind forgotten, is far outside.
    let mut flipped = cfg.clone();
    flipped.plant.drag_coeff_translational = -0.1;
    let (pos, _, _, _) = distance(&f32_flight, &fly_pid64(&flipped));
    assert!(pos > 0.1, "a flipped drag must show: {pos:e}");
    let mut calm = cfg.clone();
    calm.wind = Config::default().wind;
    let (pos, _, _, _) = distance(&f32_flight, &fly_pid64(&calm));
    assert!(pos > 0.1, "a forgotten wind must show: {pos:e}");
}

#[test]
fn a_steady_wind_leaves_an_offset_only_the_z_integral_removes() {
    let mut cfg = Config::default();
    cfg.plant.drag_coeff_translational = 0.1;
    cfg.wind.mean = [1.0, 0.0, 0.5];
    let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    let last = f.samples.last().unwrap().state;
    // x has no integral (Table 4: ki = 0): the drone settles downwind, where
    // the tilt that holds it against c_d·w is kp·e: e ≈ c_d·w/(m·g·kp) ≈ 1.4 m.
    let expected = 0.1 * 1.0 / (0.65 * 9.81 * 0.011);
    assert!(
        (last[0] as f64 - 0.1 - expected).abs() < 0.1 * expected,
        "x offset {} (expected ≈ {expected})",
        last[0] - 0.1
    );
    // z's integral removes the updraught's offset.
    assert!((last[2] - 0.1).abs() < 1e-3, "z {}", last[2]);
    // Drag alone (no wind) only damps: the paper's x step still settles.
    let mut still = Config::default();
    still.plant.drag_coeff_translational = 0.1;
    let f = fly_recorded(&FlightParams::pid(&still), &UNIT_GAINS);
    assert!((f.samples.last().unwrap().state[0] - 0.1).abs() < 1e-3);
}

/// Noise on every measured channel.
fn noisy(seed: u64) -> Config {
    let mut cfg = Config::default();
    let s = &mut cfg.noise.sigma;
    (s.x, s.y, s.z) = (0.01, 0.01, 0.01);
    (s.phi, s.theta, s.psi) = (0.002, 0.002, 0.002);
    s.vz = 0.02;
    cfg.noise.seed = seed;
    cfg
}

#[test]
fn sensor_noise_agrees_with_the_f64_model_fed_the_same_samples() {
    let cfg = noisy(5);
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    assert_eq!(f32_flight.last.status(), Some(Status::Finished));
    let seed = cfg.noise.seed as u32;
    let same = |k: u32, ch: usize| irwin_hall(seed, k, ch as u32) as f64;
    let (pos, ang, rel, rel_psi) = distance(&f32_flight, &fly_pid64_with_noise(&cfg, &same));
    eprintln!("noise: position {pos:e} m, angle {ang:e} rad, ITAE xyz {rel:e}, ψ {rel_psi:e}");
    // Measured: 3.2e-6 m, 1.2e-6 rad, ITAE 9.6e-6 (x, y, z) and 3.6e-7 (ψ).
    assert!(pos < 3e-5, "position differs by {pos:e} m");
    assert!(ang < 2e-5, "attitude differs by {ang:e} rad");
    assert!(rel < 1e-4, "ITAE x, y, z differs by {rel:e}");
    assert!(rel_psi < 1e-3, "ITAE ψ differs by {rel_psi:e}");
    // Other samples, or none, are far outside.
    let other = |k: u32, ch: usize| irwin_hall(seed + 1, k, ch as u32) as f64;
    let (pos, _, _, _) = distance(&f32_flight, &fly_pid64_with_noise(&cfg, &other));
    assert!(pos > 1e-4, "other noise must show: {pos:e}");
    let (pos, _, _, _) = distance(&f32_flight, &fly_pid64(&cfg));
    assert!(pos > 1e-4, "no noise must show: {pos:e}");
}

#[test]
fn noise_raises_the_itae_and_spreads_it_over_seeds() {
    let fly = |c: &Config| fly_recorded(&FlightParams::pid(c), &UNIT_GAINS).itae();
    let clean = fly(&Config::default());
    let runs: Vec<[f64; 6]> = (1..=5).map(|s| fly(&noisy(s))).collect();
    for ch in [0, 1, 2, 5] {
        let v: Vec<f64> = runs.iter().map(|r| r[ch]).collect();
        assert!(
            v.iter().all(|&x| x > clean[ch]),
            "channel {ch}: {v:?} vs {}",
            clean[ch]
        );
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        assert!(
            var > 0.0 && var.sqrt() > 1e-6 * mean,
            "channel {ch}: no spread over seeds {v:?}"
        );
    }
    // The same seed gives the same noise: a scenario's particles share it.
    assert_eq!(fly(&noisy(3)), runs[2]);
}

/// The "every term on": motor lag 30 ms, drag 0.1 N·s/m, a 3 m/s
/// wind with a 5 m/s gust, noise on every channel, true mass +20 % and
/// inertia +30 % unknown to the controller, a tilted start.
fn everything() -> Config {
    let mut cfg = realistic();
    cfg.truth.thrust_coeff_scale = 1.0;
    cfg.truth.arm_length_scale = 1.0;
    cfg.truth.drag_coeff_scale = 1.0;
    cfg.plant.motor_tau = 0.03;
    cfg.plant.drag_coeff_translational = 0.1;
    cfg.wind.mean = [2.4, -1.8, 0.0];
    cfg.wind.gust_amplitude = 5.0;
    cfg.wind.gust_direction = [1.0, 1.0, 0.0];
    cfg.wind.gust_start = 10.0;
    cfg.wind.gust_length = 4.0;
    cfg.noise = noisy(9).noise;
    cfg
}

#[test]
fn every_term_on_agrees_with_the_f64_model_and_the_lag_shows() {
    let cfg = everything();
    let f32_flight = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
    assert_eq!(f32_flight.last.status(), Some(Status::Finished));
    let seed = cfg.noise.seed as u32;
    let same = |k: u32, ch: usize| irwin_hall(seed, k, ch as u32) as f64;
    let f64_flight = fly_pid64_with_noise(&cfg, &same);
    let (pos, ang, rel, rel_psi) = distance(&f32_flight, &f64_flight);
    eprintln!("everything: position {pos:e} m, angle {ang:e} rad, ITAE xyz {rel:e}, ψ {rel_psi:e}");
    // Measured: 3.6e-5 m, 1.4e-5 rad, ITAE 3.6e-6 (x, y, z), 2.0e-6 (ψ).
    assert!(pos < 3e-4, "position differs by {pos:e} m");
    assert!(ang < 5e-5, "attitude differs by {ang:e} rad");
    assert!(rel < 1e-4, "ITAE x, y, z differs by {rel:e}");
    assert!(rel_psi < 1e-3, "ITAE ψ differs by {rel_psi:e}");
    // The lag is seen: an f64 model with none, or with twice it, is far off.
    for tau in [0.0, 0.06] {
        let mut other = cfg.clone();
        other.plant.motor_tau = tau;
        let (_, ang, _, _) = distance(&f32_flight, &fly_pid64_with_noise(&other, &same));
        assert!(ang > 1e-3, "motor_tau {tau} must show: {ang:e}");
    }
    // The rotors start at hover and stay within their limit.
    let r0 = f32_flight.samples[0].rotor;
    let hover = (0.65f64 * 1.2 * 9.81 / (4.0 * 3.13e-5)).sqrt() as f32;
    assert!(
        r0.iter().all(|w| (w - hover).abs() < 1e-2),
        "{r0:?} vs {hover}"
    );
    assert!(f32_flight
        .samples
        .iter()
        .all(|s| s.rotor.iter().all(|w| (0.0..=400.01).contains(w))));
}

#[test]
fn motor_lag_erodes_the_attitude_loops_and_too_much_of_it_diverges() {
    let fly = |tau: f64| {
        let mut cfg = Config::default();
        cfg.plant.motor_tau = tau;
        let f = fly_recorded(&FlightParams::pid(&cfg), &UNIT_GAINS);
        let m = f.metrics(&cfg);
        (
            f.last.status(),
            f.itae(),
            m[0].1.overshoot_pct.unwrap_or(0.0),
        )
    };
    let runs: Vec<_> = [0.0, 0.01, 0.03, 0.05].iter().map(|&t| fly(t)).collect();
    for w in runs.windows(2) {
        let ((_, a, mp_a), (_, b, mp_b)) = (&w[0], &w[1]);
        // The lag delays the torques: φ and θ track their commands worse…
        assert!(b[3] > a[3] && b[4] > a[4], "attitude ITAE {a:?} → {b:?}");
        // …and x overshoots no less (measured 5.12 → 5.13 % at 30–50 ms).
        assert!(mp_b >= &(mp_a - 1e-3), "x overshoot {mp_a} → {mp_b}");
    }
    assert!(runs.iter().all(|r| r.0 == Some(Status::Finished)));
    // 150 ms of lag is more than Table 4's gains can carry (100 ms still
    // flies, its cost ×9 from the yaw loop).
    assert_eq!(fly(0.1).0, Some(Status::Finished));
    assert_eq!(fly(0.15).0, Some(Status::Diverged));
}

#[test]
fn bad_realism_values_are_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (body, needle) in [
        (
            "[truth]\nmass_scale = -1.0\n",
            "truth.mass_scale must be a finite positive number, got -1",
        ),
        (
            "[truth]\nmass_scale = nan\n",
            "truth.mass_scale must be a finite positive number, got NaN",
        ),
        (
            "[truth]\ninertia_scale = [1.0, 0.0, 1.0]\n",
            "truth.inertia_scale[1] must be a finite positive number, got 0",
        ),
        (
            "[truth]\ninertia_scale = [1.0, 1.0]\n",
            "truth.inertia_scale must have 3 elements, got 2",
        ),
        (
            "[reference]\ninitial_attitude = [2.0, 0.0]\n",
            "reference.initial_attitude: 2 rad is outside the flight envelope",
        ),
        (
            "[reference]\ninitial_velocity = [0.0, inf, 0.0]\n",
            "reference.initial_velocity[1] must be a finite number, got inf",
        ),
    ] {
        let cfg = write_config(dir.path(), "bad.toml", body);
        assert_bad_input(
            &quadtune(&["simulate", "--config", cfg.to_str().unwrap()]),
            needle,
        );
    }
}
