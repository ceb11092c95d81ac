//! `quadtune study` (docs/design.md §12): every space × optimiser × seed at the same
//! budget; the same study.json on the CPU and the GPU, and after kill -9 and
//! `--resume`; held-out statistics with an ensemble; bad input refused.

mod common;
use common::{assert_bad_input, assert_ok, quadtune, read, stderr, write_config};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SMALL: &str = "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[pso]\nparticles = 12\n\
                     [study]\nseeds = 3\nflights = 48\n";

fn study(cfg: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "study",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    quadtune(&args)
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(p)).unwrap()
}

#[test]
fn a_study_spends_the_same_budget_everywhere_and_summarises_over_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("cpu");
    assert_ok(&study(&cfg, &out, &["--device", "cpu"]));
    let s = json(&out.join("study.json"));
    let combos = s["combinations"].as_array().unwrap();
    assert_eq!(combos.len(), 6, "3 spaces × 2 optimisers");
    for c in combos {
        let runs = c["runs"].as_array().unwrap();
        assert_eq!(runs.len(), 3);
        let per = runs[0]["points_per_iteration"].as_u64().unwrap();
        let mut costs: Vec<f64> = Vec::new();
        for r in runs {
            let f = r["flights"].as_u64().unwrap();
            // At most the budget, short of it by less than one iteration.
            assert!(
                f <= 48 && f + per > 48,
                "{c}: {f} flights, {per} per iteration"
            );
            let conv: Vec<f64> = r["convergence"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert!(
                conv.windows(2).all(|w| w[1] <= w[0]),
                "best so far never rises"
            );
            assert_eq!(*conv.last().unwrap(), r["best_cost"].as_f64().unwrap());
            costs.push(r["best_cost"].as_f64().unwrap());
        }
        costs.sort_by(f64::total_cmp);
        assert_eq!(c["best_cost"]["median"].as_f64().unwrap(), costs[1]);
        assert_eq!(c["best_cost"]["iqr"].as_f64().unwrap(), costs[2] - costs[0]);
        let seeds: Vec<u64> = runs.iter().map(|r| r["seed"].as_u64().unwrap()).collect();
        assert_eq!(seeds, [2020, 2021, 2022]);
    }
    assert_eq!(combos[4]["dimensions"], 172);
    assert!(out.join("study_convergence.png").exists());
    let md = String::from_utf8(read(&out.join("study.md"))).unwrap();
    assert!(md.contains("| PSO-PID | pid | cmaes | 12 | 3 |"), "{md}");

    // The GPU path writes the same study.json, bit for bit.
    let gpu = dir.path().join("gpu");
    let o = study(&cfg, &gpu, &["--device", "gpu", "--fallback-adapter"]);
    if o.status.success() {
        assert!(
            read(&gpu.join("study.json")) == read(&out.join("study.json")),
            "GPU study differs"
        );
    } else if std::env::var_os("QUADTUNE_REQUIRE_GPU").is_some_and(|v| v == "1") {
        panic!(
            "QUADTUNE_REQUIRE_GPU=1 but the GPU study failed: {}",
            stderr(&o)
        );
    }
}

#[test]
fn a_robust_study_reports_held_out_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(
        dir.path(),
        "robust.toml",
        &format!("{SMALL}spaces = [\"pid\"]\noptimizers = [\"pso\"]\n[ensemble]\ntraining = 2\nholdout = 3\nmass = [0.8, 1.3]\nmotor_tau = [0.0, 0.04]\n"),
    );
    let out = dir.path().join("out");
    assert_ok(&study(&cfg, &out, &["--device", "cpu"]));
    let s = json(&out.join("study.json"));
    assert_eq!(s["robust"], true);
    assert_eq!(s["scenarios"], 2);
    let c = &s["combinations"][0];
    for r in c["runs"].as_array().unwrap() {
        assert_eq!(
            r["flights"],
            48 * 2,
            "every point flies both training scenarios"
        );
        assert_eq!(r["holdout"]["scenarios"], 3);
    }
    assert!(c["holdout_median"]["median"].as_f64().unwrap() > 0.0);
}

/// With pruning a robust study's runs are the same runs (best point, best
/// cost, held-out and stress flights, bit for bit) at fewer particle-steps,
/// and the steps it reports are those flown: at most every flight to the end.
#[test]
fn a_pruned_robust_study_is_the_same_study_at_fewer_particle_steps() {
    let dir = tempfile::tempdir().unwrap();
    let base = format!(
        "{SMALL}spaces = [\"scaling\", \"pid\"]\n[cost]\naggregate = \"cvar:0.5\"\n\
         [ensemble]\ntraining = 4\nholdout = 3\nstress = true\nmass = [0.8, 1.3]\n\
         motor_tau = [0.0, 0.05]\nstep_x = [-1.0, 1.0]\nunfiltered = 0.5\n"
    );
    let runs = |prune: bool| {
        let cfg = write_config(
            dir.path(),
            &format!("prune-{prune}.toml"),
            &format!("[tune]\nprune = {prune}\n{base}"),
        );
        let out = dir.path().join(format!("prune-{prune}"));
        assert_ok(&study(&cfg, &out, &["--device", "cpu"]));
        let s = json(&out.join("study.json"));
        let md = String::from_utf8(read(&out.join("study.md"))).unwrap();
        assert!(md.contains("| held-out p90 |"), "{md}");
        assert!(md.contains("stress diverged"), "{md}");
        s["combinations"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|c| c["runs"].as_array().unwrap().clone())
            .collect::<Vec<_>>()
    };
    let (off, on) = (runs(false), runs(true));
    assert_eq!(off.len(), 12, "2 spaces × 2 optimisers × 3 seeds");
    let steps_per_flight = 1000; // 1 s at dt = 1 ms
    let (mut total_off, mut total_on) = (0, 0);
    for (a, b) in off.iter().zip(&on) {
        for key in [
            "best",
            "best_cost",
            "convergence",
            "flights",
            "holdout",
            "stress",
        ] {
            assert_eq!(a[key], b[key], "{key} differs with pruning: {a} vs {b}");
        }
        assert_eq!(a["stress"]["scenarios"], 6, "the stress set is flown");
        let (s_off, s_on) = (
            a["steps_flown"].as_u64().unwrap(),
            b["steps_flown"].as_u64().unwrap(),
        );
        let flights = a["flights"].as_u64().unwrap();
        assert!(s_off > 0 && s_off <= flights * steps_per_flight, "{a}");
        assert!(s_on <= s_off, "pruning flew more: {s_on} > {s_off}");
        if a["optimizer"] == "cmaes" {
            assert_eq!(s_on, s_off, "CMA-ES is not pruned");
        }
        total_off += s_off;
        total_on += s_on;
    }
    assert!(
        total_on < total_off,
        "pruning saved nothing: {total_on} of {total_off}"
    );
}

/// kill -9 mid-study: `--resume` keeps the finished runs, continues the
/// interrupted one from its checkpoint and writes the same study.json.
#[cfg(unix)]
#[test]
fn kill_9_mid_study_and_resume_gives_the_identical_study() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(
        dir.path(),
        "long.toml",
        "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[pso]\nparticles = 12\n\
         [study]\nseeds = 2\nflights = 1200\nspaces = [\"scaling\", \"anfis\"]\n",
    );
    let whole = dir.path().join("whole");
    assert_ok(&study(&cfg, &whole, &["--device", "cpu"]));
    let out = dir.path().join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadtune"))
        .args([
            "study",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--device",
            "cpu",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the first finished run and a checkpoint of the next one.
    let start = Instant::now();
    let ck = out.join("runs/scaling-pso-2021.checkpoint.json");
    while !(out.join("runs/scaling-pso-2020.json").exists() && ck.exists()) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the study never got going"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(40));
    child.kill().unwrap();
    let _ = child.wait();
    assert!(!out.join("study.json").exists(), "killed mid-study");
    assert_ok(&study(&cfg, &out, &["--device", "cpu", "--resume"]));
    assert!(
        read(&out.join("study.json")) == read(&whole.join("study.json")),
        "resumed study differs"
    );
}

#[test]
fn bad_study_input_is_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("out");
    assert_bad_input(
        &study(&cfg, &out, &["--seeds", "0"]),
        "study.seeds must be at least 1",
    );
    assert_bad_input(
        &study(&cfg, &out, &["--flights", "0"]),
        "study.flights must be at least 1",
    );
    let dup = write_config(
        dir.path(),
        "dup.toml",
        "[study]\noptimizers = [\"pso\", \"pso\"]\n",
    );
    assert_bad_input(&study(&dup, &out, &[]), "must not repeat");
    assert!(!out.join("study.json").exists());
}

/// Three `--shard I/3` processes, then `--merge`: study.json, study.md and
/// the figure byte for byte those of the unsharded study; a shard re-run
/// rewrites only its own runs; a missing or foreign run is refused by name.
#[test]
fn shards_merge_into_the_unsharded_study_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "small.toml", SMALL);
    let whole = dir.path().join("whole");
    assert_ok(&study(&cfg, &whole, &["--device", "cpu"]));
    let mut shards = Vec::new();
    for i in 0..3 {
        let out = dir.path().join(format!("shard{i}"));
        let o = study(
            &cfg,
            &out,
            &["--device", "cpu", "--shard", &format!("{i}/3")],
        );
        assert_ok(&o);
        assert!(!out.join("study.json").exists(), "a shard writes runs only");
        // 3 spaces × 2 optimisers × 3 seeds = 18 runs: 6 per shard.
        assert_eq!(std::fs::read_dir(out.join("runs")).unwrap().count(), 6);
        shards.push(out);
    }
    let merged = dir.path().join("merged");
    let mut args: Vec<&str> = vec!["--merge"];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    assert_ok(&study(&cfg, &merged, &args));
    for f in ["study.json", "study.md", "study_convergence.png"] {
        assert!(read(&whole.join(f)) == read(&merged.join(f)), "{f} differs");
    }
    // The shards' directories alone: the run files record their study.
    let bare = dir.path().join("bare");
    let mut args: Vec<&str> = vec!["study", "--out", bare.to_str().unwrap(), "--merge"];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    assert_ok(
        &Command::new(env!("CARGO_BIN_EXE_quadtune"))
            .args(&args)
            .output()
            .unwrap(),
    );
    for f in ["study.json", "study.md", "study_convergence.png"] {
        assert!(
            read(&whole.join(f)) == read(&bare.join(f)),
            "{f} differs (merged without --config)"
        );
    }
    // Slurm's array variables pick the same shard as --shard 1/3.
    let auto = dir.path().join("auto");
    let o = Command::new(env!("CARGO_BIN_EXE_quadtune"))
        .args([
            "study",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            auto.to_str().unwrap(),
        ])
        .args(["--device", "cpu", "--shard", "auto"])
        .env("SLURM_ARRAY_TASK_ID", "11")
        .env("SLURM_ARRAY_TASK_MIN", "10")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert_ok(&o);
    let names = |d: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(d.join("runs"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&auto), names(&shards[1]));
    for e in std::fs::read_dir(auto.join("runs")).unwrap() {
        let name = e.unwrap().file_name();
        assert!(read(&auto.join("runs").join(&name)) == read(&shards[1].join("runs").join(&name)));
    }
    // deploy/slurm's scripts, run as Slurm would run them (its array
    // variables set by hand), then its merge script.
    let slurm = dir.path().join("slurm");
    let script = |name: &str, task: Option<&str>| {
        let mut c = Command::new("bash");
        c.arg(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("deploy/slurm")
                .join(name),
        )
        .env("QUADTUNE", env!("CARGO_BIN_EXE_quadtune"))
        .env("QUADTUNE_CONFIG", &cfg)
        .env("QUADTUNE_OUT", &slurm)
        .env("QUADTUNE_DEVICE", "cpu")
        .env("SLURM_CPUS_PER_TASK", "1");
        if let Some(t) = task {
            c.env("SLURM_ARRAY_TASK_ID", t)
                .env("SLURM_ARRAY_TASK_MIN", "0")
                .env("SLURM_ARRAY_TASK_COUNT", "3");
        }
        c.output().unwrap()
    };
    for t in ["0", "1", "2"] {
        assert_ok(&script("study.sbatch", Some(t)));
    }
    assert_ok(&script("merge.sbatch", None));
    assert!(read(&whole.join("study.json")) == read(&slurm.join("study.json")));
    // Shard 2 holds runs 2, 5, 8, …: the third seed of the first combination.
    assert!(shards[2].join("runs/scaling-pso-2022.json").exists());
}

#[test]
fn a_merge_refuses_missing_and_foreign_runs_and_resume_checks_them_too() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(dir.path(), "small.toml", "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[pso]\nparticles = 12\n[study]\nseeds = 2\nflights = 24\nspaces = [\"scaling\"]\noptimizers = [\"pso\"]\n");
    let other = write_config(dir.path(), "other.toml", "[sim]\nhorizon = 1.5\n[payload]\nat = 0.5\n[pso]\nparticles = 12\n[study]\nseeds = 2\nflights = 24\nspaces = [\"scaling\"]\noptimizers = [\"pso\"]\n");
    let a = dir.path().join("a");
    assert_ok(&study(&cfg, &a, &["--device", "cpu", "--shard", "0/2"]));
    let merged = dir.path().join("m");
    let o = study(&cfg, &merged, &["--merge", a.to_str().unwrap()]);
    assert_bad_input(
        &o,
        "run scaling × pso seed 2021 (runs/scaling-pso-2021.json) is missing",
    );
    // The other shard, flown with another config: refused by fingerprint.
    let b = dir.path().join("b");
    assert_ok(&study(&other, &b, &["--device", "cpu", "--shard", "1/2"]));
    let o = study(
        &cfg,
        &merged,
        &["--merge", a.to_str().unwrap(), b.to_str().unwrap()],
    );
    assert_bad_input(&o, "belongs to another study configuration");
    // Without --config the run files say which study they are: two studies
    // are refused, naming a run of each.
    let o = Command::new(env!("CARGO_BIN_EXE_quadtune"))
        .args(["study", "--out", merged.to_str().unwrap(), "--merge"])
        .args([a.to_str().unwrap(), b.to_str().unwrap()])
        .output()
        .unwrap();
    assert_bad_input(&o, "are runs of different studies");
    // --resume does not trust it either.
    for e in std::fs::read_dir(b.join("runs")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, a.join("runs").join(p.file_name().unwrap())).unwrap();
    }
    let o = study(&cfg, &a, &["--device", "cpu", "--resume"]);
    assert_bad_input(&o, "belongs to another study configuration");
    // Bad --shard values.
    for bad in ["3/3", "1", "a/b", "0/0"] {
        let o = study(&cfg, &a, &["--device", "cpu", "--shard", bad]);
        assert_bad_input(&o, "expected I/N");
    }
    let o = Command::new(env!("CARGO_BIN_EXE_quadtune"))
        .args([
            "study",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            a.to_str().unwrap(),
            "--shard",
            "auto",
        ])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert_bad_input(&o, "not in a job array");
}
