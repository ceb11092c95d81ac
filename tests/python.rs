//! The Python package's tests (python/tests, pytest), run by `cargo test`.
//!
//! Under CI, `.ci/run` builds the abi3 wheel with `maturin build --release`,
//! installs that wheel and python/requirements-dev.txt into a fresh venv and
//! names it in `QUADTUNE_PY_VENV`: the wheel is what is tested. Elsewhere
//! this test makes the venv itself (target/python-venv: the pinned
//! requirements from the package index, then the wheel built from this
//! checkout). Without python3 it is skipped with a message — except under
//! CI, where that is a failure.
//!
//! The Ray tests (python/tests/test_ray.py) talk over loopback only: they
//! run in a network namespace this test makes (`unshare -n`, then `ip link
//! set lo up`), where 127.0.0.1 is the only address, so Ray cannot bind the
//! machine's interfaces. That needs root (CI runs as root); elsewhere they
//! are skipped with a message, and under CI that is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(cmd: &mut Command, what: &str) {
    let status = cmd.status().unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(status.success(), "{what} failed ({status})");
}

fn python3() -> Option<PathBuf> {
    let ok = Command::new("python3")
        .args(["-c", "import venv, sys; assert sys.version_info >= (3, 9)"])
        .status()
        .is_ok_and(|s| s.success());
    ok.then(|| PathBuf::from("python3"))
}

/// A venv with the requirements and the wheel of this checkout.
fn own_venv(python: &Path) -> PathBuf {
    let venv = root().join("target/python-venv");
    let py = venv.join("bin/python");
    if !py.exists() {
        run(
            Command::new(python).args(["-m", "venv"]).arg(&venv),
            "python3 -m venv",
        );
        run(
            Command::new(&py)
                .args(["-m", "pip", "install", "-q", "-r"])
                .arg(root().join("python/requirements-dev.txt")),
            "pip install -r python/requirements-dev.txt",
        );
    }
    // Its own target directory: this cargo holds the main one's lock.
    let wheels = root().join("target/python-wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    run(
        Command::new(venv.join("bin/maturin"))
            .args(["build", "--release", "-q", "-m"])
            .arg(root().join("python/Cargo.toml"))
            .arg("-o")
            .arg(&wheels)
            .env("CARGO_TARGET_DIR", root().join("target/python-build")),
        "maturin build --release",
    );
    let wheel = std::fs::read_dir(&wheels)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .expect("maturin wrote a wheel");
    run(
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "-q",
                "--force-reinstall",
                "--no-deps",
            ])
            .arg(&wheel),
        "pip install the wheel",
    );
    venv
}

#[test]
fn python_package_tests() {
    let ci = std::env::var_os("CI").is_some();
    let venv = match std::env::var_os("QUADTUNE_PY_VENV") {
        Some(v) => PathBuf::from(v),
        None => match python3() {
            Some(py) => own_venv(&py),
            None if ci => panic!("python3 (>= 3.9, with venv) is required under CI"),
            None => {
                eprintln!("skipped: python3 (>= 3.9, with venv) not found; the Python package is untested");
                return;
            }
        },
    };
    let py = venv.join("bin/python");
    assert!(py.exists(), "no interpreter at {}", py.display());
    let pytest = |cmd: &mut Command| {
        cmd.current_dir(root().join("python/tests"))
            .env("QUADTUNE_BIN", env!("CARGO_BIN_EXE_quadtune"))
            .env("PYTHONDONTWRITEBYTECODE", "1");
    };
    let mut c = Command::new(&py);
    c.args([
        "-m",
        "pytest",
        "-q",
        "-p",
        "no:cacheprovider",
        "--ignore=test_ray.py",
    ]);
    pytest(&mut c);
    run(&mut c, "pytest python/tests");

    // Ray, inside a loopback-only network namespace of its own.
    let netns = Command::new("unshare")
        .args(["-n", "sh", "-c", "ip link set lo up"])
        .status()
        .is_ok_and(|s| s.success());
    if !netns {
        assert!(
            !ci,
            "the Ray tests need `unshare -n` and `ip` (root, iproute2) under CI"
        );
        eprintln!(
            "skipped: python/tests/test_ray.py needs a network namespace (unshare -n, as root)"
        );
        return;
    }
    let mut c = Command::new("unshare");
    c.args(["-n", "sh", "-c", "ip link set lo up && exec \"$0\" \"$@\""])
        .arg(&py)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "test_ray.py",
        ])
        .env("QUADTUNE_RAY_NETNS", "1")
        .env("RAY_USAGE_STATS_ENABLED", "0");
    pytest(&mut c);
    run(
        &mut c,
        "pytest python/tests/test_ray.py (in a network namespace)",
    );
}
