//! `verify --all-adapters --json` (docs/design.md §13): one entry per adapter wgpu
//! finds, with its shader path and the comparison; `bench --kernel
//! exact,fast` measures both variants in one run.

mod common;
use common::{assert_ok, quadtune, stdout};

fn require_gpu() -> bool {
    std::env::var_os("QUADTUNE_REQUIRE_GPU").is_some_and(|v| v == "1")
}

/// Whether a failed GPU command failed only for want of an adapter (then
/// the test may skip, unless QUADTUNE_REQUIRE_GPU=1); anything else — a
/// panic, a signal, another error — fails the test, with or without it.
fn skipped_for_no_adapter(o: &std::process::Output) -> bool {
    if o.status.success() {
        return false;
    }
    let err = common::stderr(o);
    let no_adapter = matches!(o.status.code(), Some(1) | Some(2))
        && err.trim_end().lines().count() == 1
        && err.contains("adapter");
    assert!(
        no_adapter,
        "the GPU command crashed rather than finding no adapter: {:?}\n{err}",
        o.status
    );
    assert!(!require_gpu(), "QUADTUNE_REQUIRE_GPU=1 but: {err}");
    eprintln!("skipped: {}", err.trim_end());
    true
}

#[test]
fn verify_all_adapters_reports_every_adapter_with_its_shader_path() {
    let o = quadtune(&[
        "verify",
        "--all-adapters",
        "--json",
        "--particles",
        "40",
        "--seed",
        "3",
    ]);
    if skipped_for_no_adapter(&o) {
        return;
    }
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    let listed = quadtune(&["adapters", "--json"]);
    let adapters: serde_json::Value = serde_json::from_str(&stdout(&listed)).unwrap();
    assert_eq!(
        rows.len(),
        adapters.as_array().unwrap().len(),
        "one entry per adapter"
    );
    for r in rows {
        assert_eq!(r["kernel"], "exact");
        let c = &r["comparison"];
        assert!(c.is_object(), "{r}");
        assert_eq!(c["pairs"], 40);
        // The exact kernel is exact on every adapter here (Mesa's software ones).
        assert_eq!(c["bit_identical"], 40, "{r}");
        let shader = r["shader"].as_str().unwrap();
        if r["adapter"]["backend"] == "vulkan" {
            assert_eq!(shader, "SPIR-V passthrough with NoContraction and o()");
        } else {
            assert_eq!(shader, "WGSL and o()");
        }
    }
}

#[test]
fn bench_measures_each_kernel_variant_in_one_run() {
    let o = quadtune(&[
        "bench",
        "--device",
        "gpu",
        "--fallback-adapter",
        "--kernel",
        "exact,fast",
        "--particles",
        "16",
        "--steps",
        "50",
        "--json",
    ]);
    if skipped_for_no_adapter(&o) {
        return;
    }
    assert_ok(&o);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let devices: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["device"].as_str().unwrap())
        .collect();
    assert_eq!(devices.len(), 2, "{devices:?}");
    assert!(
        devices[0].contains("exact kernel") && devices[1].contains("fast kernel"),
        "{devices:?}"
    );
}

/// `bench --tune`: the default swarm phase timed per path, counting the
/// flights the optimiser flies and the steps actually flown, with pruning
/// off and then on: the same best cost, no more steps with pruning.
#[test]
fn bench_tune_times_the_swarm_phase_on_each_path() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = common::small_config(dir.path(), 1.0, 24, 3);
    let o = quadtune(&[
        "bench",
        "--tune",
        "--device",
        "cpu",
        "--json",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert_ok(&o);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(
        (rows[0]["prune"].as_str(), rows[1]["prune"].as_str()),
        (Some("off"), Some("on"))
    );
    assert_eq!(rows[0]["flights"], 72, "24 particles × 3 iterations");
    assert!(rows[1]["flights"].as_u64().unwrap() >= 72);
    let steps: Vec<u64> = rows
        .iter()
        .map(|r| r["particle_steps"].as_u64().unwrap())
        .collect();
    assert!(steps[0] > 0 && steps[0] <= 72 * 1000, "{steps:?}");
    assert!(steps[1] <= steps[0], "pruning flew more: {steps:?}");
    assert_eq!(rows[0]["best_cost"], rows[1]["best_cost"]);
}

/// On crazyflie21 (its own cascade) `verify` draws the `crazyflie` space's
/// particles unasked, and `bench` times the firmware cascade's flight (no
/// ANFIS to train); `bench --tune` says where that cascade's swarm rate is.
#[test]
fn verify_and_bench_fly_the_crazyflie_cascade_on_crazyflie21() {
    let o = quadtune(&[
        "verify",
        "--airframe",
        "crazyflie21",
        "--json",
        "--particles",
        "16",
    ]);
    if skipped_for_no_adapter(&o) {
        return;
    }
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["bit_identical"], 16, "{v}");
    let text = quadtune(&["verify", "--airframe", "crazyflie21", "--particles", "16"]);
    assert_ok(&text);
    assert!(
        stdout(&text).contains("16 crazyflie particles"),
        "{}",
        stdout(&text)
    );
    let b = quadtune(&[
        "bench",
        "--airframe",
        "crazyflie21",
        "--particles",
        "64",
        "--steps",
        "500",
        "--json",
    ]);
    assert_ok(&b);
    let rows: serde_json::Value = serde_json::from_str(&stdout(&b)).unwrap();
    let rows = rows.as_array().unwrap();
    assert!(!rows.is_empty());
    for r in rows {
        // The firmware defaults hover: every flight flies every step.
        assert_eq!(r["particle_steps"], 64 * 500, "{r}");
    }
    let t = quadtune(&["bench", "--airframe", "crazyflie21", "--tune"]);
    common::assert_bad_input(&t, "run.json");
}
