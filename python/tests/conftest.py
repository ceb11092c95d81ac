"""Shared fixtures: the CLI binary the Rust test harness built, and the GPU
path (Mesa's software Vulkan driver in CI). With QUADTUNE_REQUIRE_GPU=1 a
missing adapter fails the GPU tests instead of skipping them."""

import json
import os
import shutil
import subprocess

import pytest

import quadtune


def _require_gpu():
    return os.environ.get("QUADTUNE_REQUIRE_GPU") == "1"


@pytest.fixture(scope="session")
def cli():
    """Runs the `quadtune` binary; returns the CompletedProcess."""
    exe = os.environ.get("QUADTUNE_BIN") or shutil.which("quadtune")
    if not exe:
        if os.environ.get("CI"):
            pytest.fail("QUADTUNE_BIN is not set: the CLI is needed to compare against")
        pytest.skip("no quadtune binary (set QUADTUNE_BIN)")

    def run(*args, check=True):
        p = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"quadtune {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def gpu_ok():
    """True when device='gpu' opens; skips (or fails under QUADTUNE_REQUIRE_GPU=1) otherwise."""
    try:
        with quadtune.Problem(device="gpu") as p:
            assert "cpu (" not in p.device
    except ValueError as e:
        if _require_gpu():
            pytest.fail(f"QUADTUNE_REQUIRE_GPU=1 but no GPU adapter: {e}")
        pytest.skip(f"no GPU adapter: {e}")
    return True


@pytest.fixture(scope="session")
def small_tune(cli, tmp_path_factory):
    """A small CLI tune of the paper's and the pid space (16 particles, 2
    iterations, CPU): its directory and results."""
    out = tmp_path_factory.mktemp("tune")
    cli("tune", "--device", "cpu", "--particles", 16, "--iterations", 2,
        "--space", "scaling,pid", "--out", out, "--quiet")
    return out, json.loads((out / "results.json").read_text()), json.loads((out / "beyond.json").read_text())


GAIN_ORDER = [(f, g) for f in ("xy", "z", "att", "yaw") for g in ("ge", "gd", "gu")]


def gains_point(results):
    """results.json's gains as a point of the scaling space."""
    import numpy as np

    return np.array([results["gains"][f][g] for f, g in GAIN_ORDER])
