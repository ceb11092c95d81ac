"""The device belongs to the object: close, context manager, pickling, and
an interpreter that exits without close()."""

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest

import quadtune

EXIT_WITHOUT_CLOSE = """
import quadtune, numpy as np
p = quadtune.Problem(device="{device}")
print(p.evaluate(np.array([p.x0, p.x0])))
q = quadtune.Problem(device="{device}", space="pid")
print(q.evaluate(q.x0))
"""


@pytest.mark.parametrize("device", ["cpu", "gpu"])
def test_an_interpreter_that_exits_without_close_exits_cleanly(device, request):
    if device == "gpu":
        request.getfixturevalue("gpu_ok")
    r = subprocess.run([sys.executable, "-c", EXIT_WITHOUT_CLOSE.format(device=device)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "3.2437" in r.stdout


def test_pickle_rebuilds_the_same_problem():
    with quadtune.Problem(device="cpu", space="pid") as p:
        q = pickle.loads(pickle.dumps(p))
        assert (q.dim, q.names, q.space, q.config) == (p.dim, p.names, p.space, p.config)
        rng = np.random.default_rng(5)
        X = p.lower + rng.random((8, p.dim)) * (p.upper - p.lower)
        assert q.evaluate(X).tobytes() == p.evaluate(X).tobytes()
        q.close()


def test_pickle_carries_the_trained_anfis_not_the_recipe(cli, tmp_path):
    """A Problem built on other ANFIS (a fis_dir) is rebuilt on those ANFIS,
    never retrained from the config."""
    # ANFIS trained for 2 epochs: other controllers than the default 20 give.
    cfg = tmp_path / "short.toml"
    cfg.write_text("[anfis]\nepochs = 2\n")
    cli("train-controllers", "--config", cfg, "--out", tmp_path)
    with quadtune.Problem(device="cpu", fis_dir=tmp_path) as p, quadtune.Problem(device="cpu") as trained:
        x = p.x0
        assert p.evaluate(x) != trained.evaluate(x)
        q = pickle.loads(pickle.dumps(p))
        assert q.evaluate(x) == p.evaluate(x)


def test_a_foreign_pickle_is_refused():
    with pytest.raises(ValueError, match="not a pickled quadtune Problem"):
        quadtune._quadtune._rebuild_problem('{"format": "other"}')
