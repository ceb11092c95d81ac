//! Faults during a run: a real SIGINT or SIGTERM, a second run into the same
//! output directory, a full disk, an unwritable output, a foreign checkpoint.
//! Each leaves a clear message and exit status, and loses nothing.

mod common;
use common::{assert_bad_input, assert_ok, read, small_config, stderr, tune_cmd, write_config};

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Many short iterations: long enough to be interrupted mid-swarm, short
/// enough to run whole in a test (~2 s on two cores).
fn slow(dir: &Path) -> PathBuf {
    small_config(dir, 1.0, 40, 300)
}

/// The paper swarm's checkpoint in `out`, as JSON.
fn paper_checkpoint(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(&out.join("checkpoints/checkpoint.json"))).unwrap()
}

fn spawn_tune(cfg: &Path, out: &Path, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_quadtune"))
        .args([
            "tune",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--device", "cpu", "--quiet"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("quadtune starts")
}

/// `tune` on the CPU (the faults are the same on any backend).
fn tune(cfg: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    tune_cmd(cfg, out, &[&["--device", "cpu"], extra].concat())
}

/// Waits (at most 60 s) until `path` exists.
fn wait_for(path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill runs")
        .success();
    assert!(ok, "kill -{name} failed");
}

#[cfg(unix)]
#[test]
fn sigint_leaves_a_complete_checkpoint_and_resume_gives_the_identical_result() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = slow(dir.path());
    let whole = dir.path().join("whole");
    assert_ok(&tune(&cfg, &whole, &[]));

    let out = dir.path().join("out");
    let child = spawn_tune(&cfg, &out, &[]);
    wait_for(&out.join("checkpoints/checkpoint.json"));
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted by SIGINT")
            && err.contains("complete: run the same command with --resume"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.join("results.json").exists(), "stopped mid-swarm");
    // The checkpoint on disk is whole JSON of a completed iteration.
    let ck = paper_checkpoint(&out);
    let done = ck["state"]["iteration"].as_u64().unwrap();
    assert!(done >= 1 && done < 300, "iteration {done}");

    assert_ok(&tune(&cfg, &out, &["--resume"]));
    assert!(
        read(&out.join("results.json")) == read(&whole.join("results.json")),
        "resumed results.json differs from the uninterrupted run's"
    );
}

/// A whole run of `cfg` into `dir/whole`, then the same run into `dir/out`
/// killed with SIGKILL (no handler runs) `settle` after `checkpoint` first
/// appears there. Returns both directories and the checkpoint left on disk.
fn killed_run(
    dir: &Path,
    cfg: &Path,
    checkpoint: &str,
    settle: Duration,
) -> (PathBuf, PathBuf, serde_json::Value) {
    let whole = dir.join("whole");
    assert_ok(&tune(cfg, &whole, &[]));
    let out = dir.join("out");
    let child = spawn_tune(cfg, &out, &[]);
    wait_for(&out.join(checkpoint));
    std::thread::sleep(settle);
    signal(&child, "KILL");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), None, "killed by a signal");
    let ck = serde_json::from_slice(&read(&out.join(checkpoint))).unwrap();
    (whole, out, ck)
}

/// kill -9 (no handler runs) during the robust swarm of an ensemble run:
/// `--resume` picks up both swarms' checkpoints and ends where a whole run ends.
#[cfg(unix)]
#[test]
fn kill_9_during_a_robust_run_and_resume_gives_the_identical_result() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(
        dir.path(),
        "robust.toml",
        "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[pso]\nparticles = 16\niterations = 120\n\
         [tune]\nprune = true\n\
         [ensemble]\ntraining = 3\nholdout = 2\nstress = true\nmass = [0.8, 1.3]\nmotor_tau = [0.0, 0.05]\n\
         drag_translational = [0.1, 0.3]\nwind_speed = [0.0, 3.0]\nnoise = [0.0, 1.0]\nstep_x = [-1.0, 1.0]\n\
         mining = { pool = 24, add = 1, every = 7, cap = 5 }\n",
    );
    let (whole, out, ck) = killed_run(
        dir.path(),
        &cfg,
        "checkpoints/checkpoint_robust.json",
        Duration::ZERO,
    );
    assert!(whole.join("data/ensemble.json").exists());
    assert!(!out.join("results.json").exists(), "killed mid-swarm");
    let done = ck["state"]["iteration"].as_u64().unwrap();
    assert!((1..120).contains(&done), "robust iteration {done}");

    assert_ok(&tune(&cfg, &out, &["--resume"]));
    for f in [
        "results.json",
        "data/ensemble.json",
        "table.md",
        "beyond.json",
    ] {
        assert!(
            read(&out.join(f)) == read(&whole.join(f)),
            "resumed {f} differs from the uninterrupted run's"
        );
    }
    // With pruning and mining on: 17 minings (before iterations 7, 14, …,
    // 119) of one pool scenario each, recorded in results.json and, per
    // scenario, in ensemble.json.
    let r: serde_json::Value = serde_json::from_slice(&read(&whole.join("results.json"))).unwrap();
    let mined = r["robust"]["mined"].as_array().unwrap();
    assert_eq!(mined.len(), 17, "{mined:?}");
    assert_eq!(mined[0]["iteration"], 7);
    let e: serde_json::Value =
        serde_json::from_slice(&read(&whole.join("data/ensemble.json"))).unwrap();
    let pool: Vec<&serde_json::Value> = e["scenarios"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["split"] == "pool")
        .collect();
    assert!(pool.len() >= 17, "every scaling mining is in ensemble.json");
    assert!(pool
        .iter()
        .all(|s| !s["mined"].as_array().unwrap().is_empty()));
}

/// kill -9 during a CMA-ES tune (`--optimizer cmaes`): `--resume` continues
/// its checkpointed state (mean, σ, C, paths) to the same result.
#[cfg(unix)]
#[test]
fn kill_9_during_a_cmaes_tune_and_resume_gives_the_identical_result() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_config(
        dir.path(),
        "cmaes.toml",
        "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[tune]\noptimizer = \"cmaes\"\n[cmaes]\niterations = 400\nrestarts = 1\n",
    );
    let (whole, out, ck) = killed_run(
        dir.path(),
        &cfg,
        "checkpoints/checkpoint.json",
        Duration::from_millis(50),
    );
    assert!(
        ck["space"].as_str().unwrap().ends_with("with cmaes"),
        "{}",
        ck["space"]
    );
    let done = ck["state"]["iteration"].as_u64().unwrap();
    assert!((1..400).contains(&done), "generation {done}");
    assert_ok(&tune(&cfg, &out, &["--resume"]));
    assert!(
        read(&out.join("results.json")) == read(&whole.join("results.json")),
        "resumed results.json differs from the uninterrupted run's"
    );
    let v: serde_json::Value = serde_json::from_slice(&read(&out.join("results.json"))).unwrap();
    assert_eq!(v["swarm"]["optimizer"], "cmaes");
    assert_eq!(v["history"].as_array().unwrap().len(), 400);
}

/// Long iterations (~1 s each): a signal during one stops the CPU backend
/// mid-batch; the checkpoint on disk is the previous iteration's.
#[cfg(unix)]
#[test]
fn a_signal_mid_iteration_stops_the_batch_and_resume_is_identical() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path(), 20.0, 400, 3);
    let out = dir.path().join("out");
    let child = spawn_tune(&cfg, &out, &[]);
    wait_for(&out.join("checkpoints/checkpoint.json"));
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let ck = paper_checkpoint(&out);
    assert_eq!(
        ck["state"]["iteration"], 1,
        "stopped inside iteration 2: {err}"
    );
    assert!(
        err.contains("interrupted by SIGINT during an iteration"),
        "{err}"
    );
    let whole = dir.path().join("whole");
    assert_ok(&tune(&cfg, &whole, &[]));
    assert_ok(&tune(&cfg, &out, &["--resume"]));
    assert!(read(&out.join("results.json")) == read(&whole.join("results.json")));
}

#[cfg(unix)]
#[test]
fn sigterm_exits_143_and_a_second_run_into_the_same_directory_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = slow(dir.path());
    let out = dir.path().join("out");
    let first = spawn_tune(&cfg, &out, &[]);
    wait_for(&out.join("checkpoints/checkpoint.json"));
    let second = tune(&cfg, &out, &[]);
    assert_bad_input(
        &second,
        &format!(
            "output directory {} is in use by quadtune tune (pid {})",
            out.display(),
            first.id()
        ),
    );
    signal(&first, "TERM");
    let o = first.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted by SIGTERM"));
    // The lock went with the process: the directory can be resumed into.
    assert_ok(&tune(&cfg, &out, &["--resume"]));
}

/// A checkpoint from another config, program version, search space or
/// format is refused, saying which.
#[test]
fn foreign_checkpoints_are_refused_saying_which_way_they_differ() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = small_config(dir.path(), 1.0, 4, 2);
    let out = dir.path().join("out");
    assert_ok(&tune(&cfg, &out, &[]));
    let ck = out.join("checkpoints/checkpoint.json");
    let good = String::from_utf8(read(&ck)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&good).unwrap();
    let edit = |key: &str, value: serde_json::Value| {
        let mut w = v.clone();
        w[key] = value;
        std::fs::write(&ck, w.to_string()).unwrap();
        tune(&cfg, &out, &["--resume"])
    };
    assert_bad_input(
        &edit("producer", "quadtune 0.0.1".into()),
        "was written by quadtune 0.0.1, this is quadtune",
    );
    assert_bad_input(
        &edit("space", "pid (18 dimensions)".into()),
        "searches the pid (18 dimensions) space, this run the scaling (12 dimensions) space",
    );
    assert_bad_input(
        &edit("version", 1.into()),
        "format quadtune-pso-checkpoint v1 is not quadtune-pso-checkpoint v2",
    );
    std::fs::write(&ck, &good).unwrap();
    let other = write_config(
        dir.path(),
        "other.toml",
        "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[pso]\nparticles = 4\niterations = 2\n[plant]\nmass = 0.7\n",
    );
    assert_bad_input(
        &tune(&other, &out, &["--resume"]),
        "belongs to another run (different config or data)",
    );
    assert_bad_input(
        &edit("state", serde_json::json!({"iteration": 1})),
        "is not readable",
    );
}

#[test]
fn an_unwritable_output_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_config(dir.path(), "a-file", "x");
    let cfg = small_config(dir.path(), 1.0, 4, 1);
    let o = tune(&cfg, &file.join("out"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot create output directory"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"));
}

/// A small tmpfs, unmounted when dropped.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(at: &Path, size: &str) -> Option<Tmpfs> {
        std::fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount")
            .args([
                "-t",
                "tmpfs",
                "-o",
                &format!("size={size}"),
                "tmpfs",
                at.to_str().unwrap(),
            ])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Tmpfs(at.to_path_buf()))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// A full disk: the run fails with a clear error, and the previous
/// checkpoint and results stay intact and loadable.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let Some(fs) = Tmpfs::mount(&dir.path().join("disk"), "16m") else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI runs as root and must be able to mount a tmpfs for this test"
        );
        eprintln!("skipping the full-disk test: cannot mount a tmpfs here (not root?)");
        return;
    };
    let cfg = small_config(dir.path(), 1.0, 8, 3);
    let out = fs.0.join("out");
    assert_ok(&tune(&cfg, &out, &[]));
    let (results, checkpoint) = (
        read(&out.join("results.json")),
        read(&out.join("checkpoints/checkpoint.json")),
    );
    // Fill the disk to the last byte.
    let filler = fs.0.join("filler");
    let _ = Command::new("dd")
        .args([
            "if=/dev/zero",
            &format!("of={}", filler.display()),
            "bs=4096",
        ])
        .stderr(Stdio::null())
        .status();
    let o = tune(&cfg, &out, &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(err.contains("cannot write"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        read(&out.join("results.json")) == results,
        "results.json changed"
    );
    assert!(
        read(&out.join("checkpoints/checkpoint.json")) == checkpoint,
        "checkpoint.json changed"
    );
    let leftovers: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    // With room again, the old checkpoint resumes to the same results.
    std::fs::remove_file(&filler).unwrap();
    assert_ok(&tune(&cfg, &out, &["--resume"]));
    assert!(read(&out.join("results.json")) == results);
}

/// kill -9 during the `pid` and the `anfis` swarms (docs/design.md §12), with either
/// optimiser: `--resume` continues each space's own checkpoint
/// (checkpoint_pid.json, checkpoint_anfis.json) to the same beyond.json,
/// results.json and tuned .fis files as an uninterrupted run.
#[cfg(unix)]
#[test]
fn kill_9_during_the_pid_and_anfis_swarms_and_resume_gives_the_identical_result() {
    for (optimizer, space, length) in [
        ("pso", "pid", "[pso]\nparticles = 16\niterations = 150\n"),
        ("pso", "anfis", "[pso]\nparticles = 16\niterations = 150\n"),
        ("cmaes", "pid", "[cmaes]\niterations = 300\n"),
        ("cmaes", "anfis", "[cmaes]\niterations = 300\n"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let cfg = write_config(
            dir.path(),
            "spaces.toml",
            &format!(
                "[sim]\nhorizon = 1.0\n[payload]\nat = 0.5\n[tune]\noptimizer = \"{optimizer}\"\nspaces = [\"scaling\", \"{space}\"]\n{length}"
            ),
        );
        let file = format!("checkpoints/checkpoint_{space}.json");
        let (whole, out, ck) = killed_run(dir.path(), &cfg, &file, Duration::from_millis(30));
        assert!(
            !out.join("beyond.json").exists(),
            "{optimizer} {space}: killed mid-swarm"
        );
        assert!(
            ck["space"].as_str().unwrap().starts_with(space),
            "{}",
            ck["space"]
        );
        let done = ck["state"]["iteration"].as_u64().unwrap();
        assert!(done >= 1, "{optimizer} {space}: iteration {done}");
        assert_ok(&tune(&cfg, &out, &["--resume"]));
        let mut files = vec!["results.json".to_string(), "beyond.json".to_string()];
        if space == "anfis" {
            files.extend(
                ["xy", "z", "att", "yaw"].map(|f| format!("controllers/pso_anfis_{f}.fis")),
            );
        }
        for f in &files {
            assert!(
                read(&out.join(f)) == read(&whole.join(f)),
                "{optimizer} {space}: resumed {f} differs from the uninterrupted run's"
            );
        }
    }
}

/// `--max-time`: the run stops at the first iteration boundary past the
/// budget with exit status 3, one line naming --resume, its checkpoint
/// complete; `--resume` gives the uninterrupted run's results.json.
#[test]
fn max_time_stops_with_status_3_and_resume_gives_the_identical_result() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = slow(dir.path());
    let whole = dir.path().join("whole");
    // The paper's swarm alone, so the budget falls inside it: the training
    // and half its swarm phase, as the uninterrupted run timed them.
    let one = ["--space", "scaling"];
    assert_ok(&tune(&cfg, &whole, &one));
    let run: serde_json::Value = serde_json::from_slice(&read(&whole.join("run.json"))).unwrap();
    let needs = run["training_s"].as_f64().unwrap() + 0.5 * run["swarm_s"].as_f64().unwrap();

    let out = dir.path().join("out");
    let budget = format!("{:.3}s", needs.max(0.05));
    let o = tune(&cfg, &out, &[&one[..], &["--max-time", &budget]].concat());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("time budget of") && err.contains("run the same command with --resume"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!out.join("results.json").exists(), "stopped before the end");
    let ck = paper_checkpoint(&out);
    let done = ck["state"]["iteration"].as_u64().unwrap();
    assert!((1..300).contains(&done), "iteration {done}");

    assert_ok(&tune(&cfg, &out, &[&one[..], &["--resume"]].concat()));
    assert!(
        read(&out.join("results.json")) == read(&whole.join("results.json")),
        "resumed results.json differs from the uninterrupted run's"
    );
    // A budget that is not one is refused before anything runs.
    let o = tune(&cfg, &dir.path().join("never"), &["--max-time", "soon"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a duration"), "{}", stderr(&o));
    assert!(!dir.path().join("never").exists());
}
