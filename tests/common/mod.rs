//! Helpers shared by the integration tests: run the binary, write a scratch
//! config, read its output, check a bad-input answer.
#![allow(dead_code)] // each test binary uses a subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the built `quadtune` binary with `args`.
pub fn quadtune(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadtune"))
        .args(args)
        .output()
        .expect("the quadtune binary runs")
}

/// What the command printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// What the command printed on stdout.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Writes `body` as `dir/name` (a config merged over the defaults) and returns its path.
pub fn write_config(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    p
}

/// The file's bytes, naming the file when it is missing.
pub fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The command succeeded (else: its stderr).
pub fn assert_ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Bad input: exit status 2, one stderr line containing `needle`, no panic.
pub fn assert_bad_input(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "expected exit 2, got: {err}");
    assert!(err.contains(needle), "expected {needle:?} in {err:?}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `quadtune tune --config CFG --out OUT --quiet` followed by `extra`.
pub fn tune_cmd(cfg: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "tune",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    quadtune(&args)
}

/// A small tuning config in `dir`: `horizon` s flights, `particles` × `iterations`.
pub fn small_config(dir: &Path, horizon: f64, particles: usize, iterations: usize) -> PathBuf {
    write_config(
        dir,
        "small.toml",
        &format!(
            "[sim]\nhorizon = {horizon:?}\n[payload]\nat = {:?}\n[pso]\nparticles = {particles}\niterations = {iterations}\n",
            horizon / 2.0
        ),
    )
}

/// The software GPU adapter as a backend, or `None` with a one-line skip
/// note; with QUADTUNE_REQUIRE_GPU=1 (CI) a missing adapter is a failure.
pub fn software_gpu() -> Option<quadtune::backend::gpu::GpuBackend> {
    use quadtune::backend::gpu::{GpuBackend, GpuOptions};
    match GpuBackend::new(&GpuOptions {
        fallback: true,
        ..GpuOptions::default()
    }) {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var_os("QUADTUNE_REQUIRE_GPU").is_some_and(|v| v == "1") {
                panic!("QUADTUNE_REQUIRE_GPU=1 but no GPU adapter: {e:#}");
            }
            eprintln!("skipping the GPU half (no adapter; QUADTUNE_REQUIRE_GPU=1 makes this a failure): {e:#}");
            None
        }
    }
}

/// A copy of directory `from` (files and folders) at `to`.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let target = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &target);
        } else {
            std::fs::copy(&p, target).unwrap();
        }
    }
}
