//! The GPU backend against the CPU reference (docs/design.md §8). The shader checks
//! (naga parse + validate, struct layouts) need no GPU. The flights need an
//! adapter: CI installs lavapipe (llvmpipe's Vulkan driver); where none is
//! found these tests fail when QUADTUNE_REQUIRE_GPU=1 (.ci/run sets it) and
//! print a one-line skip note elsewhere.

use quadtune::backend::compare::{compare, random_swarm};
use quadtune::backend::cpu::CpuBackend;
use quadtune::backend::gpu::{GpuBackend, GpuOptions, FLIGHT_WGSL};
use quadtune::backend::wgsl_prelude;
use quadtune::backend::{Backend, Batch};
use quadtune::config::Config;
use quadtune::controllers::Families;
use quadtune::kernel::flight::FlightState;
use quadtune::kernel::params::FlightParams;
use quadtune::tune::{self, problem::tuning_scenarios, results, RunOptions};

fn module() -> naga::Module {
    naga::front::wgsl::parse_str(FLIGHT_WGSL)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string(FLIGHT_WGSL)))
}

/// The shader's declarations are Rust's: the checked-in prelude is what the
/// Rust declarations emit today (QUADTUNE_BLESS=1 rewrites it), and the
/// shader is compiled from it.
#[test]
fn the_generated_prelude_is_the_rust_declarations() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(wgsl_prelude::PATH);
    let now = wgsl_prelude::prelude();
    if std::env::var_os("QUADTUNE_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &now).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap();
    assert!(
        committed == now,
        "{} differs from the Rust declarations: rerun with QUADTUNE_BLESS=1 and commit it",
        wgsl_prelude::PATH
    );
    assert!(
        FLIGHT_WGSL.starts_with(&committed),
        "the shader is not compiled after the prelude"
    );
    for decl in [
        "struct FlightParams {",
        "struct FlightState {",
        "struct ParticleController {",
        "struct Dispatch {",
        "fn family(c: u32) -> u32",
        "fn channel_sign(c: u32) -> f32",
        "override WORKGROUP_SIZE: u32 = 64u;",
        "const GAINS_STRIDE: u32 = 12u;",
    ] {
        assert!(committed.contains(decl), "{decl} not generated");
        let hand = FLIGHT_WGSL[committed.len()..].to_string();
        assert!(
            !hand.contains(decl),
            "{decl} is also written by hand in flight.wgsl"
        );
    }
}

#[test]
fn every_shader_parses_and_validates() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("wgsl") {
            continue;
        }
        // A kernel file is compiled after the generated prelude; the prelude
        // stands alone.
        let mut src = std::fs::read_to_string(&path).unwrap();
        if path.ends_with("replay.wgsl") {
            // The replay kernel calls flight.wgsl's airframe and RK4.
            src = quadtune::backend::gpu::replay::REPLAY_WGSL.to_string();
        } else if !path.ends_with("generated.wgsl") {
            src = wgsl_prelude::prelude() + &src;
        }
        let m = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&m)
        .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    }
}

/// (member name, byte offset) of a WGSL struct, and its size.
fn wgsl_layout(m: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    for (_, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, span } = &ty.inner {
                return (
                    members
                        .iter()
                        .map(|mb| (mb.name.clone().unwrap(), mb.offset))
                        .collect(),
                    *span,
                );
            }
        }
    }
    panic!("struct {name} not in the shader");
}

macro_rules! rust_layout {
    ($t:ty; $($f:ident),* $(,)?) => {
        (vec![$((stringify!($f).to_string(), std::mem::offset_of!($t, $f) as u32)),*], std::mem::size_of::<$t>() as u32)
    };
}

#[test]
fn shader_structs_match_the_rust_structs() {
    let m = module();
    let params = rust_layout!(FlightParams; g, mass_ctrl, inv_m, inv_m_pay, inv_jx, inv_jy, inv_jz, inv_jx_pay,
        inv_jy_pay, inv_jz_pay, ax, ay, az, k, kl, d, inv_4k, inv_2kl, inv_4d, omega_max_sq, dt, half_dt, sixth_dt,
        n_steps, t_payload, prefilter_keep, n_filter, inv_motor_tau, tilt_bound, pos_bound, yaw_bound, omega_hover, reference,
        initial, pid, weights, mode, anfis, initial_motion, drag_translational, air, noise_seed, noise, wind, noise_sigma,
        airframe, motor_model, every_pos, every_att, dt_pos, dt_att, command_per_newton, command_max, curve_a, curve_a2,
        curve_4f, curve_inv_2f, rotor_min, rotor_span, thrust_gain, lag_up, lag_down, thrust_square, pad_airframe, mix,
        effect, rotor_hover, cascade, every_rate, level, pad_cascade, firmware, firmware_limits, firmware_lpf, firmware_misc, noise_motion, impulse, overshoot, penalty, penalty_step,
        impulse_on, penalties, pad_penalty, px4);
    assert_eq!(wgsl_layout(&m, "FlightParams"), params);
    let state = rust_layout!(FlightState; rel_state, integ, filt, pref, itae, block, step, status, diverged_at, cost, hold, firmware, rotor);
    assert_eq!(wgsl_layout(&m, "FlightState"), state);
    let ctl = rust_layout!(quadtune::kernel::controller::ParticleController; pid, anfis, firmware);
    assert_eq!(wgsl_layout(&m, "ParticleController"), ctl);
    let dispatch =
        rust_layout!(quadtune::backend::gpu::Dispatch; first_slot, count, particles, steps);
    assert_eq!(wgsl_layout(&m, "Dispatch"), dispatch);
}

/// The value of a WGSL `const NAME: u32 = …u;` or `f32` constant.
fn wgsl_const(m: &naga::Module, name: &str) -> naga::Literal {
    for (_, c) in m.constants.iter() {
        if c.name.as_deref() == Some(name) {
            if let naga::Expression::Literal(l) = m.global_expressions[c.init] {
                return l;
            }
            panic!("shader constant {name} is not a literal");
        }
    }
    panic!("constant {name} not in the shader");
}

/// Every code and offset the shader spells as a constant equals the Rust
/// one it mirrors: status and mode codes, the ANFIS layout, ITAE blocks,
/// the penalty.
#[test]
fn shader_constants_match_the_rust_constants() {
    use naga::Literal::{F32, U32};
    use quadtune::kernel::anfis_layout as layout;
    use quadtune::kernel::flight::Status;
    use quadtune::kernel::params::{Mode, ITAE_BLOCK, PENALTY, PRUNE_EVERY};
    let m = module();
    let u = |v: usize| U32(v as u32);
    for (name, want) in [
        ("FLYING", U32(Status::Flying as u32)),
        ("FINISHED", U32(Status::Finished as u32)),
        ("DIVERGED", U32(Status::Diverged as u32)),
        ("PRUNED", U32(Status::Pruned as u32)),
        ("PRUNE_EVERY", U32(PRUNE_EVERY)),
        ("MODE_PID", U32(Mode::Pid as u32)),
        ("MODE_ANFIS", U32(Mode::Anfis as u32)),
        ("MODE_ANFIS_I", U32(Mode::AnfisI as u32)),
        ("ITAE_BLOCK", U32(ITAE_BLOCK)),
        ("PENALTY", F32(PENALTY)),
        ("ANFIS_E_CENTRES", u(layout::E_CENTRES)),
        ("ANFIS_E_WIDTHS", u(layout::E_WIDTHS)),
        ("ANFIS_DE_CENTRES", u(layout::DE_CENTRES)),
        ("ANFIS_DE_WIDTHS", u(layout::DE_WIDTHS)),
        ("ANFIS_CONSEQUENTS", u(layout::CONSEQUENTS)),
        ("ANFIS_FLOATS", u(layout::ANFIS_FLOATS)),
        ("WIND_MEAN", u(quadtune::kernel::params::WIND_MEAN)),
        ("WIND_GUST", u(quadtune::kernel::params::WIND_GUST)),
        (
            "WIND_GUST_TIMING",
            u(quadtune::kernel::params::WIND_GUST_TIMING),
        ),
        ("WIND_SINES", u(quadtune::kernel::params::WIND_SINES)),
    ] {
        assert_eq!(wgsl_const(&m, name), want, "shader constant {name}");
    }
}

/// The software adapter, or None (then the caller skips, except under CI).
fn gpu(opts: GpuOptions) -> Option<GpuBackend> {
    match GpuBackend::new(&GpuOptions {
        fallback: true,
        ..opts
    }) {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var_os("QUADTUNE_REQUIRE_GPU").is_some_and(|v| v == "1") {
                panic!("QUADTUNE_REQUIRE_GPU=1 but no GPU adapter: {e:#}");
            }
            eprintln!("skipping GPU test (no adapter; QUADTUNE_REQUIRE_GPU=1 makes this a failure): {e:#}");
            None
        }
    }
}

fn swarm_batch(cfg: &Config, n: usize) -> (Vec<FlightParams>, Vec<[f32; 12]>) {
    let fam = Families::train(cfg).unwrap();
    (
        tuning_scenarios(cfg, &fam).unwrap(),
        random_swarm(n, 1, cfg.tune.lower, cfg.tune.upper),
    )
}

/// Flies `batch` on the CPU reference and on `g`; asserts every flight's bits agree.
fn fly_both(g: &mut GpuBackend, batch: &Batch, what: &str) -> Vec<FlightState> {
    let cpu = CpuBackend::new(0).unwrap().run(batch).unwrap();
    let gpu = g.run(batch).unwrap();
    assert_identical(&cpu, &gpu, what);
    cpu
}

fn assert_identical(a: &[FlightState], b: &[FlightState], what: &str) {
    let c = compare(a, b, a.len(), 1);
    assert_eq!(c.bit_identical, c.pairs, "{what}: {c:?}");
    assert!(c.divergence_agree);
}

#[test]
fn five_hundred_particles_are_bit_identical_over_the_full_flight() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let cfg = Config::default();
    let (sc, gains) = swarm_batch(&cfg, 500);
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &sc,
        gains: &gains,
    };
    let cpu = fly_both(&mut g, &batch, "500 particles × 30,000 steps");
    // The compact read-back the swarm uses carries the same cost, status and steps.
    let outcomes = g.run_results(&batch).unwrap();
    let want: Vec<quadtune::backend::FlightResult> = cpu.iter().map(Into::into).collect();
    assert!(outcomes == want, "outcomes differ from the full states");
    let diverged = cpu
        .iter()
        .filter(|s| s.status == quadtune::kernel::flight::Status::Diverged)
        .count();
    assert!(
        diverged > 20 && diverged < 480,
        "the swarm must hold both diverging and surviving flights: {diverged}"
    );
    assert!(cpu.iter().all(|s| s.step > 0));
}

/// The realism terms (docs/design.md §10) flown on both sides: a true plant unknown
/// to the controller (mass +20 %, inertia +30 %, rotors −5 %), 30 ms of
/// motor lag, a tilted,
/// moving start, drag in a 1 m/s wind with a 2 m/s gust and a sine, noise
/// on every measured channel, and the payload scenario on top; diverging
/// flights included.
#[test]
fn a_true_plant_and_a_disturbed_start_are_bit_identical() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let mut cfg = Config::default();
    cfg.sim.horizon = 10.0;
    cfg.truth.mass_scale = 1.2;
    cfg.truth.inertia_scale = [1.3, 1.3, 1.3];
    cfg.truth.thrust_coeff_scale = 0.95;
    cfg.reference.initial_attitude = [0.1, -0.05];
    cfg.reference.initial_velocity = [0.2, -0.1, 0.1];
    cfg.reference.initial_body_rates = [0.3, 0.0, -0.2];
    cfg.plant.motor_tau = 0.03;
    cfg.plant.drag_coeff_translational = 0.1;
    cfg.wind.mean = [1.0, -0.5, 0.2];
    cfg.wind.gust_amplitude = 2.0;
    cfg.wind.gust_direction = [0.3, 1.0, 0.0];
    cfg.wind.gust_start = 2.0;
    cfg.wind.gust_length = 4.0;
    cfg.wind.sines = vec![quadtune::config::WindSine {
        axis: quadtune::config::WindAxis::X,
        amplitude: 0.5,
        omega: 2.0,
        phase: 0.3,
    }];
    let s = &mut cfg.noise.sigma;
    (s.x, s.y, s.z, s.phi, s.theta, s.psi, s.vz) = (0.01, 0.01, 0.01, 0.002, 0.002, 0.002, 0.02);
    cfg.noise.seed = 77;
    cfg.tune.scenarios.push(quadtune::config::ScenarioConfig {
        payload: 0.15,
        at: 5.0,
    });
    // The controllers are trained on the paper's flight, then flown in this one.
    let fam = Families::train(&Config::default()).unwrap();
    let sc = tuning_scenarios(&cfg, &fam).unwrap();
    let gains = random_swarm(200, 1, cfg.tune.lower, cfg.tune.upper);
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &sc,
        gains: &gains,
    };
    let cpu = fly_both(
        &mut g,
        &batch,
        "true plant, disturbed start, motor lag, wind, drag, noise",
    );
    let diverged = cpu
        .iter()
        .filter(|s| s.status == quadtune::kernel::flight::Status::Diverged)
        .count();
    assert!(
        diverged > 0 && diverged < cpu.len(),
        "{diverged} of {}",
        cpu.len()
    );
}

#[test]
fn chunked_pairs_and_payload_scenarios_are_bit_identical() {
    // 64 pairs per dispatch: 200 particles × 3 scenarios need 10 pair chunks,
    // the last one partly filled; 777-step dispatches end mid-block.
    let Some(mut g) = gpu(GpuOptions {
        max_pairs_per_dispatch: Some(64),
        chunk_steps: 777,
        ..Default::default()
    }) else {
        return;
    };
    let mut cfg = Config::default();
    cfg.sim.horizon = 12.0;
    cfg.tune.scenarios = vec![
        quadtune::config::ScenarioConfig {
            payload: 0.0,
            at: 0.0,
        },
        quadtune::config::ScenarioConfig {
            payload: 0.10,
            at: 5.0,
        },
        quadtune::config::ScenarioConfig {
            payload: 0.15,
            at: 5.0,
        },
    ];
    let (sc, gains) = swarm_batch(&cfg, 200);
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &sc,
        gains: &gains,
    };
    let cpu = fly_both(&mut g, &batch, "chunked");
    assert_eq!(cpu.len(), 600);
}

#[test]
fn a_two_dimensional_grid_flies_every_pair_once() {
    // 500 pairs = 8 workgroups of 64; 3 per dimension gives a 3 × 3 grid
    // whose last invocations must stay idle.
    let Some(mut g) = gpu(GpuOptions {
        max_workgroups_per_dimension: Some(3),
        workgroup: Some(64),
        ..Default::default()
    }) else {
        return;
    };
    let mut cfg = Config::default();
    cfg.sim.horizon = 3.0;
    let (sc, gains) = swarm_batch(&cfg, 500);
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &sc,
        gains: &gains,
    };
    fly_both(&mut g, &batch, "2-D grid");
}

#[test]
fn a_seeded_pso_run_is_identical_on_both_backends() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let mut cfg = Config::default();
    cfg.sim.horizon = 10.0;
    cfg.payload.at = 5.0;
    cfg.pso.particles = 24;
    cfg.pso.iterations = 3;
    let none = RunOptions {
        checkpoint: None,
        resume: false,
        stop: None,
        deadline: None,
        flown: None,
    };
    let a = tune::run(&cfg, &mut CpuBackend::new(2).unwrap(), &none, &mut []).unwrap();
    let b = tune::run(&cfg, &mut g, &none, &mut []).unwrap();
    assert_eq!(
        a.best_gains().map(f32::to_bits),
        b.best_gains().map(f32::to_bits)
    );
    assert_eq!(
        a.paper().state.best_cost.to_bits(),
        b.paper().state.best_cost.to_bits()
    );
    assert!(
        results::Results::new(&cfg, &a).to_json().unwrap()
            == results::Results::new(&cfg, &b).to_json().unwrap(),
        "results.json differs"
    );
}

/// llvmpipe stops an invocation after ~65,535 loop iterations. One dispatch of
/// 80,000 steps is cut short there, and the backend must say so rather than
/// return half-flown flights; in chunks of 2,000 the same flights complete.
#[test]
fn a_truncated_dispatch_is_an_error_not_a_result() {
    let Some(probe) = gpu(GpuOptions::default()) else {
        return;
    };
    if !probe.info.name.to_lowercase().contains("llvmpipe") {
        eprintln!(
            "not llvmpipe ({}): no loop limit to provoke",
            probe.info.name
        );
        return;
    }
    drop(probe);
    let mut cfg = Config::default();
    cfg.sim.horizon = 80.0;
    let (sc, gains) = swarm_batch(&cfg, 3);
    let batch = Batch {
        controllers: &[],
        thresholds: &[],
        scenarios: &sc,
        gains: &gains[..1],
    };
    let mut long = gpu(GpuOptions {
        chunk_steps: 80_000,
        ..Default::default()
    })
    .unwrap();
    let err = long
        .run(&batch)
        .err()
        .expect("an 80,000-step dispatch must be reported as cut short");
    assert!(
        format!("{err:#}").contains("GPU dispatch was cut short"),
        "{err:#}"
    );
    let mut chunked = gpu(GpuOptions {
        chunk_steps: 2000,
        ..Default::default()
    })
    .unwrap();
    let ok = chunked.run(&batch).unwrap();
    let cpu = CpuBackend::new(1).unwrap().run(&batch).unwrap();
    assert_identical(&cpu, &ok, "80 s flight in chunks");
}

/// A robust run (the robust preset's ensemble, every realism term on, cut
/// small): the same results.json and ensemble.json on both backends.
#[test]
fn a_robust_ensemble_run_is_identical_on_both_backends() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let mut cfg = Config::from_toml_str(include_str!("../config/robust.toml"), "robust").unwrap();
    cfg.sim.horizon = 4.0;
    cfg.payload.at = 2.0;
    cfg.ensemble.training = 3;
    cfg.ensemble.holdout = 4;
    cfg.ensemble.payload_at = [0.0, 4.0];
    cfg.ensemble.gust_start = [0.0, 4.0];
    cfg.pso.particles = 12;
    cfg.pso.iterations = 2;
    let none = RunOptions::default();
    let texts = |run: &tune::TuneRun| {
        (
            results::Results::new(&cfg, run).to_json().unwrap(),
            run.robust.as_ref().unwrap().ensemble.to_json().unwrap(),
        )
    };
    let a = tune::run(&cfg, &mut CpuBackend::new(2).unwrap(), &none, &mut []).unwrap();
    let b = tune::run(&cfg, &mut g, &none, &mut []).unwrap();
    let (ra, ea) = texts(&a);
    let (rb, eb) = texts(&b);
    assert!(ea == eb, "ensemble.json differs");
    assert!(ra == rb, "results.json differs between CPU and GPU");
    assert!(ra.contains("\"holdout\"") && ra.contains("\"stress\""));
}

/// `verify --ensemble N`: drawn scenarios with every realism term on.
#[test]
fn verify_on_drawn_ensemble_scenarios_is_bit_identical() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let mut cfg = Config::from_toml_str(include_str!("../config/robust.toml"), "robust").unwrap();
    cfg.sim.horizon = 6.0;
    cfg.ensemble.payload_at = [0.0, 6.0];
    cfg.ensemble.gust_start = [0.0, 6.0];
    let c = quadtune::tune::verify::verify(
        &cfg,
        quadtune::config::SpaceKind::Scaling,
        40,
        3,
        Some(4),
        &mut CpuBackend::new(2).unwrap(),
        &mut g,
    )
    .unwrap();
    assert_eq!(c.scenarios, 4);
    assert_eq!(c.bit_identical, c.pairs, "{c:?}");
}

/// A CMA-ES tune gives the same results.json on both backends.
#[test]
fn a_cmaes_tune_is_identical_on_both_backends() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let mut cfg = Config::default();
    cfg.sim.horizon = 4.0;
    cfg.payload.at = 2.0;
    cfg.tune.optimizer = quadtune::config::OptimizerKind::Cmaes;
    cfg.cmaes.iterations = 12;
    let none = RunOptions::default();
    let a = tune::run(&cfg, &mut CpuBackend::new(2).unwrap(), &none, &mut []).unwrap();
    let b = tune::run(&cfg, &mut g, &none, &mut []).unwrap();
    let ra = results::Results::new(&cfg, &a).to_json().unwrap();
    assert!(
        ra == results::Results::new(&cfg, &b).to_json().unwrap(),
        "results.json differs"
    );
    assert!(ra.contains("\"optimizer\": \"cmaes\""));
}

/// docs/design.md §12's spaces on the GPU: every `pid` and `anfis` particle flies its
/// own controller (the shader copies it over the scenario's), bit for bit
/// the CPU's eight-lane twin — on the paper's flight and on drawn scenarios
/// with every realism term on.
#[test]
fn pid_and_anfis_particles_fly_their_own_controllers_bit_identically() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    let mut paper = Config::default();
    paper.sim.horizon = 8.0;
    let mut robust =
        Config::from_toml_str(include_str!("../config/robust.toml"), "robust").unwrap();
    robust.sim.horizon = 6.0;
    robust.ensemble.payload_at = [0.0, 6.0];
    robust.ensemble.gust_start = [0.0, 6.0];
    for space in [
        quadtune::config::SpaceKind::Pid,
        quadtune::config::SpaceKind::Anfis,
    ] {
        for (cfg, ensemble) in [(&paper, None), (&robust, Some(3))] {
            let c = quadtune::tune::verify::verify(
                cfg,
                space,
                61,
                9,
                ensemble,
                &mut CpuBackend::new(2).unwrap(),
                &mut g,
            )
            .unwrap();
            assert_eq!(c.bit_identical, c.pairs, "{space} {ensemble:?}: {c:?}");
            assert!(c.diverged > 0 && c.diverged < c.pairs, "{space}: {c:?}");
        }
    }
}

/// docs/design.md §13 on the software adapter: the SPIR-V passthrough path (every
/// float result NoContraction, with `o()`), the WGSL path (`o()` alone) and
/// the declared kernel (NoContraction alone, no `o()`) all give the CPU's
/// bits, with every realism term on and diverging flights included — the
/// measured answer to "is NoContraction enough on Mesa" (yes, here).
#[test]
fn both_shader_paths_and_the_declared_kernel_are_bit_identical() {
    use quadtune::backend::gpu::{Kernel, ShaderChoice, ShaderPath};
    let mut cfg = Config::from_toml_str(include_str!("../config/robust.toml"), "robust").unwrap();
    cfg.sim.horizon = 6.0;
    cfg.ensemble.payload_at = [0.0, 6.0];
    cfg.ensemble.gust_start = [0.0, 6.0];
    for (kernel, shader, want) in [
        (
            Kernel::Exact,
            ShaderChoice::Auto,
            ShaderPath::SpirvNoContraction,
        ),
        (Kernel::Exact, ShaderChoice::Wgsl, ShaderPath::Wgsl),
        (
            Kernel::Declared,
            ShaderChoice::Auto,
            ShaderPath::SpirvNoContraction,
        ),
    ] {
        let Some(mut g) = gpu(GpuOptions {
            kernel,
            shader,
            api: Some(quadtune::backend::gpu::GpuApi::Vulkan),
            ..Default::default()
        }) else {
            return;
        };
        assert_eq!(g.shader_path(), want, "{kernel:?} {shader:?}");
        let c = quadtune::tune::verify::verify(
            &cfg,
            quadtune::config::SpaceKind::Scaling,
            60,
            5,
            Some(3),
            &mut CpuBackend::new(2).unwrap(),
            &mut g,
        )
        .unwrap();
        assert_eq!(c.bit_identical, c.pairs, "{kernel:?} {shader:?}: {c:?}");
        assert!(c.diverged > 0 && c.diverged < c.pairs);
    }
}

/// The declared kernel needs the passthrough: on GL it is refused in one line.
#[test]
fn the_declared_kernel_is_refused_where_there_is_no_spirv_passthrough() {
    let gl = GpuBackend::new(&GpuOptions {
        kernel: quadtune::backend::gpu::Kernel::Declared,
        api: Some(quadtune::backend::gpu::GpuApi::Gl),
        fallback: true,
        ..Default::default()
    });
    match gl {
        Err(e) => {
            let m = format!("{e:#}");
            assert!(
                m.contains("--kernel declared needs Vulkan with SPIR-V passthrough")
                    || m.contains("no GPU adapter found")
                    || m.contains("no software"),
                "{m}"
            );
        }
        Ok(_) => panic!("a GL adapter has no SPIR-V passthrough"),
    }
}

/// The airframe path (docs/design.md §19) on both sides, 500 flights per
/// case over 10 s: the Crazyflie's X frame, linear 16-bit command with its
/// cap and loops at 100/500 Hz; x500's and iris' normalised command through
/// an ESC range with up/down lag and nominal ≠ true geometry; and a
/// rate-limited PD cascade fixture (the paper's vehicle, ki = 0, loops at
/// 100/500 Hz) with 50 gain sets × 10 — plus, on each airframe, the swarm's
/// 500 ANFIS+I particles.
#[test]
fn every_airframe_path_is_bit_identical() {
    let Some(mut g) = gpu(GpuOptions::default()) else {
        return;
    };
    for name in ["crazyflie21", "x500", "iris"] {
        let mut cfg = Config::default().with_airframe(name).unwrap();
        // The paper's cascade on every airframe (crazyflie21's own is the
        // next test's); on crazyflie21 with its knock at 5 s.
        cfg.controller.cascade = quadtune::config::Cascade::Paper;
        cfg.sim.horizon = 10.0;
        let (sc, gains) = swarm_batch(&cfg, 500);
        let batch = Batch::new(&sc, &gains);
        fly_both(&mut g, &batch, &format!("{name}: 500 ANFIS+I particles"));
        let pid: Vec<FlightParams> = (0..50).map(|k| pd_fixture(&cfg, k)).collect();
        let ten = random_swarm(10, 2, cfg.tune.lower, cfg.tune.upper);
        let batch = Batch::new(&pid, &ten);
        let cpu = fly_both(&mut g, &batch, &format!("{name}: 50 PD gain sets × 10"));
        assert!(
            cpu.iter().all(|s| s.step > 100),
            "{name}: the PD flights fly"
        );
    }
    let mut rated = Config::default();
    rated.sim.horizon = 10.0;
    rated.controller.rates.insert("position".into(), 100.0);
    rated.controller.rates.insert("attitude".into(), 500.0);
    let pid: Vec<FlightParams> = (0..50).map(|k| pd_fixture(&rated, k)).collect();
    assert!(pid
        .iter()
        .all(|p| p.airframe == 1 && p.every_pos == 10 && p.every_att == 2));
    let ten = random_swarm(10, 3, rated.tune.lower, rated.tune.upper);
    let batch = Batch::new(&pid, &ten);
    let cpu = fly_both(&mut g, &batch, "the rate-limited PD fixture");
    let finished = cpu
        .iter()
        .filter(|s| s.status == quadtune::kernel::flight::Status::Finished)
        .count();
    assert!(finished > 100, "most PD flights finish: {finished}/500");
}

/// The Crazyflie cascade: random firmware gains of the `crazyflie` space,
/// each particle its own, on the nominal Crazyflie and on drawn scenarios
/// with every realism term (wind, drag, sensor noise on every channel the
/// firmware measures, motor lag, mass, inertia, payload), with the knock
/// and every cost penalty, on both shader paths.
#[test]
fn the_crazyflie_cascade_is_bit_identical() {
    use quadtune::backend::gpu::ShaderChoice;
    use quadtune::config::SpaceKind;
    let pilot = |cfg: &mut Config| {
        cfg.sim.horizon = 4.0;
        cfg.impulse.at = 2.0;
        cfg.cost.penalties = quadtune::config::Penalties {
            overshoot: 2.0,
            saturation: 1.0,
            tilt: 3.0,
            tilt_limit: 0.1,
            ..Default::default()
        };
    };
    let mut nominal = Config::default().with_airframe("crazyflie21").unwrap();
    pilot(&mut nominal);
    let mut robust = Config::from_toml_str(quadtune::config::preset("robust").unwrap().1, "robust")
        .unwrap()
        .with_airframe("crazyflie21")
        .unwrap();
    pilot(&mut robust);
    let n = &mut robust.ensemble.noise_sigma;
    (n.vx, n.vy, n.p, n.q, n.r) = (0.02, 0.02, 0.05, 0.05, 0.05);
    for path in [ShaderChoice::Auto, ShaderChoice::Wgsl] {
        let Some(mut g) = gpu(GpuOptions {
            shader: path,
            ..GpuOptions::default()
        }) else {
            return;
        };
        for (cfg, ensemble, what) in [(&nominal, None, "nominal"), (&robust, Some(3), "drawn")] {
            let mut cpu = quadtune::backend::cpu::CpuBackend::new(0).unwrap();
            let c = quadtune::tune::verify::verify(
                cfg,
                SpaceKind::Crazyflie,
                64,
                7,
                ensemble,
                &mut cpu,
                &mut g,
            )
            .unwrap();
            assert_eq!(c.bit_identical, c.pairs, "{path:?} {what}: {c:?}");
            assert!(c.diverged < c.pairs, "{path:?} {what}: some flights finish");
        }
    }
}

/// PX4's cascade on both shader paths: random points of the px4 space on
/// the x500's own flight (its knock, every penalty) and on drawn x500s with
/// every realism term on (wind, drag, noise on every channel PX4 reads,
/// mass, inertia, thrust and lag draws), every pair bit-identical.
#[test]
fn px4_s_cascade_is_bit_identical() {
    use quadtune::backend::gpu::ShaderChoice;
    use quadtune::config::SpaceKind;
    let pilot = |cfg: &mut Config| {
        cfg.sim.horizon = 7.0;
        cfg.cost.penalties = quadtune::config::Penalties {
            overshoot: 2.0,
            saturation: 1.0,
            tilt: 3.0,
            tilt_limit: 0.3,
            ..Default::default()
        };
    };
    let mut nominal = Config::default().with_airframe("x500").unwrap();
    pilot(&mut nominal);
    let mut robust = Config::from_toml_str(
        quadtune::config::preset("px4-robust").unwrap().1,
        "px4-robust",
    )
    .unwrap()
    .with_airframe("x500")
    .unwrap();
    pilot(&mut robust);
    for path in [ShaderChoice::Auto, ShaderChoice::Wgsl] {
        let Some(mut g) = gpu(GpuOptions {
            shader: path,
            ..GpuOptions::default()
        }) else {
            return;
        };
        // PX4's own flights below the position level, with the rise and
        // oscillation penalties on.
        let levels: Vec<(Config, &str)> = [
            ("velocity", [1.0, -0.5, 0.3, 0.2], 3.0),
            ("attitude", [0.2, -0.15, 0.0, 0.3], 1.5),
            ("rate", [1.0, -0.8, 0.0, 0.6], 0.8),
        ]
        .into_iter()
        .map(|(level, step, horizon)| {
            let mut c = nominal.clone();
            c.reference.level = quadtune::config::Level::from_key(level).unwrap();
            for (a, s) in [
                &mut c.reference.x,
                &mut c.reference.y,
                &mut c.reference.z,
                &mut c.reference.psi,
            ]
            .into_iter()
            .zip(step)
            {
                *a = Default::default();
                a.step = s;
                a.step_at = 0.1;
            }
            c.sim.horizon = horizon;
            c.cost.penalties.rise_time = 2.0;
            c.cost.penalties.oscillation = 0.5;
            c.validate().unwrap();
            (c, level)
        })
        .collect();
        let mut flights = vec![(&nominal, None, "nominal"), (&robust, Some(3), "drawn")];
        flights.extend(levels.iter().map(|(c, l)| (c, None, *l)));
        for (cfg, ensemble, what) in flights {
            let mut cpu = quadtune::backend::cpu::CpuBackend::new(0).unwrap();
            let c = quadtune::tune::verify::verify(
                cfg,
                SpaceKind::Px4,
                48,
                11,
                ensemble,
                &mut cpu,
                &mut g,
            )
            .unwrap();
            assert_eq!(c.bit_identical, c.pairs, "{path:?} {what}: {c:?}");
            assert!(c.diverged < c.pairs, "{path:?} {what}: some flights finish");
        }
    }
}

/// A PD cascade (every ki = 0) with the config's gains scaled per channel
/// by a factor in [0.5, 2) drawn from `k`.
fn pd_fixture(cfg: &Config, k: u64) -> FlightParams {
    let mut c = cfg.clone();
    let mut x = k.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut draw = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        0.5 + 1.5 * ((x >> 11) as f64 / (1u64 << 53) as f64)
    };
    for ch in [
        &mut c.pid.x,
        &mut c.pid.y,
        &mut c.pid.z,
        &mut c.pid.phi,
        &mut c.pid.theta,
        &mut c.pid.psi,
    ] {
        ch.ki = 0.0;
        ch.kp *= draw();
        ch.kd *= draw();
    }
    FlightParams::pid(&c)
}

/// Identification's replay kernel (shaders/replay.wgsl) gives the CPU
/// twin's bits: a synthetic x500 log with noise, jitter, a dropout and a
/// fractional delay, attitude and vertical windows, random airframe
/// hypotheses across the whole box (some far enough to diverge).
#[test]
fn replay_is_bit_identical() {
    use quadtune::backend::gpu::replay::GpuReplayer;
    use quadtune::backend::replay::{CpuReplayer, ReplayBatch, Replayer};
    use quadtune::config::identify::IdentifyConfig;
    use quadtune::identify::{space::IdSpace, synth, track, windows};
    let mut g = match GpuReplayer::new(&GpuOptions {
        fallback: true,
        ..GpuOptions::default()
    }) {
        Ok(g) => g,
        Err(e) => {
            if std::env::var_os("QUADTUNE_REQUIRE_GPU").is_some_and(|v| v == "1") {
                panic!("QUADTUNE_REQUIRE_GPU=1 but no GPU adapter: {e:#}");
            }
            eprintln!("skipping GPU test (no adapter): {e:#}");
            return;
        }
    };
    for name in ["x500", "crazyflie21"] {
        let base = Config::default().with_airframe(name).unwrap();
        let log = synth::synthesize(&base, &synth::SynthOptions::default()).unwrap();
        let cfg = IdentifyConfig::default();
        let tr = track::prepare(&log, &cfg).unwrap();
        let space = IdSpace::new(&base, &cfg, tr.dt).unwrap();
        let w = windows::cut(&tr, &cfg, space.max_delay as usize + 1).unwrap();
        let points: Vec<_> = (0..24)
            .map(|p| {
                let x: Vec<f64> = (0..space.lo.len())
                    .map(|i| {
                        let u = quadtune::rng::uniform(35, 1, p, i as u64, 0);
                        space.lo[i] + u * (space.hi[i] - space.lo[i])
                    })
                    .collect();
                space.kernel(&space.decode(&x), space.mass, [20.0, 50.0, 20.0])
            })
            .collect();
        let (params, hyps): (Vec<_>, Vec<_>) = points.into_iter().unzip();
        let batch = ReplayBatch {
            params: &params,
            hypotheses: &hyps,
            windows: &w.list,
            samples: &tr.samples,
        };
        let cpu = CpuReplayer.replay(&batch).unwrap();
        let gpu = g.replay(&batch).unwrap();
        assert_eq!(cpu.len(), params.len() * w.list.len());
        for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{name}: pair {i}: cpu {a} gpu {b}"
            );
        }
        assert!(cpu.iter().any(|c| *c < 1e3), "{name}: some hypothesis fits");
    }
}
