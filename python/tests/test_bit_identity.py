"""The promise: Python's cost is the CLI swarm's cost, bit for bit, on the
CPU and the GPU path."""

import numpy as np
import pytest

import quadtune
from conftest import gains_point


def test_tuned_gains_give_the_tunes_best_cost_on_the_cpu(small_tune):
    _, results, _ = small_tune
    with quadtune.Problem(device="cpu") as p:
        assert p.evaluate(gains_point(results)) == results["best_cost"]


def test_tuned_gains_give_the_tunes_best_cost_on_the_gpu(small_tune, gpu_ok):
    _, results, _ = small_tune
    with quadtune.Problem(device="gpu") as p:
        assert "cpu (" not in p.device
        assert p.evaluate(gains_point(results)) == results["best_cost"]


def test_a_pid_space_point_from_beyond_json_gives_its_best_cost(small_tune):
    _, _, beyond = small_tune
    pid = beyond["spaces"]["pid"]
    with quadtune.Problem(space="pid", device="cpu") as p:
        assert p.evaluate(np.array(pid["best"])) == pid["best_cost"]


@pytest.mark.parametrize("space", ["scaling", "pid", "anfis"])
def test_cpu_equals_gpu(space, gpu_ok):
    cfg = {"sim": {"horizon": 8.0}}
    with quadtune.Problem(cfg, space=space, device="cpu") as c, quadtune.Problem(cfg, space=space, device="gpu") as g:
        rng = np.random.default_rng(4)
        X = c.lower + rng.random((40, c.dim)) * (c.upper - c.lower)
        X[0] = c.x0
        a, b = c.evaluate_status(X, channels=True), g.evaluate_status(X, channels=True)
        for k in ("cost", "flight_cost", "diverged", "steps_flown", "itae"):
            assert a[k].tobytes() == b[k].tobytes(), k


def test_a_robust_problem_flies_what_the_robust_swarm_flies(cli, tmp_path):
    """The robust swarm's best cost, from its training scenarios."""
    import json

    cfg = tmp_path / "c.toml"
    cfg.write_text("[sim]\nhorizon = 6.0\n[ensemble]\nmotor_tau = [0.0, 0.03]\nmass = [0.9, 1.1]\n")
    out = tmp_path / "out"
    cli("tune", "--config", cfg, "--device", "cpu", "--particles", 12, "--iterations", 2,
        "--space", "scaling", "--ensemble", 4, "--holdout", 3, "--out", out, "--quiet")
    r = json.loads((out / "results.json").read_text())
    gains = np.array([r["robust"]["gains"][f][g] for f in ("xy", "z", "att", "yaw") for g in ("ge", "gd", "gu")])
    with quadtune.Problem(cfg, device="cpu", ensemble=4, holdout=3) as p:
        assert p.n_scenarios == 4
        assert p.evaluate(gains) == r["robust"]["best_cost"]
