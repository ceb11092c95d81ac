"""The examples in python/examples run, at a small budget, and improve on
the paper's unscaled ANFIS+I (x0)."""

import importlib.util
import json
import os
import pathlib
import statistics

import numpy as np
import pytest

import quadtune

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def example(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def x0_cost():
    with quadtune.Problem(device="cpu") as p:
        return p.evaluate(p.x0)


def test_pycma(x0_cost):
    cost, best, flights = example("pycma_example").main(budget=110, device="cpu")
    assert flights == 110 and best.shape == (12,) and cost < x0_cost


def test_nevergrad(x0_cost):
    cost, best = example("nevergrad_example").main(budget=100, batch=20, device="cpu")
    assert best.shape == (12,) and cost < x0_cost


def test_optuna(x0_cost):
    cost, params = example("optuna_example").main(budget=60, batch=20, device="cpu")
    assert len(params) == 12 and cost < x0_cost


def test_numpy_pso(x0_cost):
    cost, best = example("numpy_pso").main(budget=100, n=20, device="cpu")
    assert best.shape == (12,) and cost < x0_cost


def test_pycma_matches_quadtunes_own_cmaes_at_the_papers_budget(cli, tmp_path):
    """pycma on Problem(space="scaling") for 2,500 flights against `tune
    --optimizer cmaes --space scaling` on the same scenario, 3 seeds each
    (both rank failures by the same penalty): pycma's median within 10 % of
    the CLI's, or better."""
    seeds = [1, 2, 3]
    ours = []
    for s in seeds:
        out = tmp_path / f"cli{s}"
        cli("tune", "--optimizer", "cmaes", "--space", "scaling", "--seed", s, "--device", "cpu",
            "--out", out, "--quiet")
        ours.append(json.loads((out / "results.json").read_text())["best_cost"])
    theirs = [example("pycma_example").main(budget=2500, seed=s, device="cpu")[0] for s in seeds]
    report = {"cli_cmaes": ours, "pycma": theirs,
              "median_cli": statistics.median(ours), "median_pycma": statistics.median(theirs)}
    where = os.environ.get("QUADTUNE_REPORT_DIR")
    if where:
        pathlib.Path(where).mkdir(parents=True, exist_ok=True)
        (pathlib.Path(where) / "pycma_vs_cli.json").write_text(json.dumps(report, indent=2))
    print("pycma vs tune --optimizer cmaes:", report)
    assert report["median_pycma"] <= 1.10 * report["median_cli"], report
    assert np.all(np.isfinite(theirs))


def test_sim_to_real(tmp_path):
    """The loop closed at a tiny budget: a log of a heavier x500 →
    identify → the preset tuned on the datasheet and on the identified
    airframe (its ensemble.toml over the preset) → all flown on the truth."""
    fast = {"identify": {"iterations": 30, "bootstrap": 4, "bootstrap_iterations": 5}}
    out = example("sim_to_real").main(tmp_path, particles=8, iterations=1, ensemble=2,
                                      holdout=8, identify_config=fast)
    assert out["draws"] == 8
    assert set(out["on_the_truth"]) == {"PX4 defaults", "datasheet, robust", "identified, robust",
                                        "the truth itself, robust"}
    for row in out["on_the_truth"].values():
        assert np.isfinite(row["median"]) and row["p90"] >= row["median"] and 0 <= row["diverged"] <= 8
    assert out["paired"]["identified better"] + out["paired"]["datasheet better"] <= 8
    # The identified tune flew the identified vehicle, under the preset.
    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((tmp_path / "identified" / "config.toml").read_text())
    assert abs(cfg["airframe"]["mass"] - 1.2 * 2.0643077) < 1e-6, cfg["airframe"]
    assert cfg["controller"]["cascade"] == "px4" and cfg["cost"]["aggregate"] == "cvar:0.25"
    # ... with the ensemble identify wrote laid over the preset's.
    ens = tomllib.loads((tmp_path / "id" / "ensemble.toml").read_text())["ensemble"]
    assert cfg["ensemble"]["thrust_coeff"] == ens["thrust_coeff"]
    assert cfg["ensemble"]["wind_speed"] == [0.0, 3.0]
    assert (tmp_path / "sim_to_real.json").is_file()
