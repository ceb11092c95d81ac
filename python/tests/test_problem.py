"""Problem's attributes, shapes and the promises of evaluate."""

import json
import threading

import numpy as np
import pytest

import quadtune


@pytest.fixture(scope="module")
def p():
    with quadtune.Problem(device="cpu") as p:
        yield p


def test_attributes_of_the_paper_space(p):
    assert p.dim == 12 and p.space == "scaling" and p.n_scenarios == 1
    assert p.names[:4] == ["xy.ge", "xy.gd", "xy.gu", "z.ge"] and p.names[-1] == "yaw.gu"
    assert np.all(p.lower == 0.1) and np.all(p.upper == 5.0)
    assert np.all(p.x0 == 1.0) and not p.inert.any()
    assert p.device.startswith("cpu (") and p.aggregate == "mean"
    assert p.lower.dtype == np.float64 and p.x0.shape == (12,)


def test_pid_and_anfis_spaces_name_and_mark_their_coordinates():
    with quadtune.Problem(space="pid", device="cpu") as p:
        assert p.dim == 12 and np.all(p.x0 == 0.0)
        assert p.names[:3] == ["xy.kp", "xy.ki", "xy.kd"]
        # Table 4's x/y ki is 0: ln(ki/0) cannot change a flight.
        assert [n for n, i in zip(p.names, p.inert) if i] == ["xy.ki"]
        assert np.all(p.lower == -p.upper)
    with quadtune.Problem(space="anfis", device="cpu") as p:
        assert p.dim == 172 and len(set(p.names)) == 172
        assert np.all(p.x0[:12] == 1.0) and np.all(p.x0[12:] == 0.0)
        assert p.names[12:15] == ["xy.e.mf1.c", "xy.e.mf1.sigma", "xy.e.mf2.c"]
        assert p.names[-4:] == ["xy.ki", "z.ki", "att.ki", "yaw.ki"]
        assert "xy.ki" in [n for n, i in zip(p.names, p.inert) if i]


def test_x0_costs_what_the_cli_says_anfis_i_costs(p, cli, tmp_path):
    cli("simulate", "--controller", "anfis-i", "--out", tmp_path)
    cost = json.loads((tmp_path / "metrics.json").read_text())["cost"]
    # The kernel's f32 cost widened: equal as f32, and exactly the float
    # the CLI's f32 prints back to.
    got = p.evaluate(p.x0)
    assert isinstance(got, float)
    assert np.float32(got) == np.float32(cost) and got == float(np.float32(cost))


def test_shapes(p):
    rng = np.random.default_rng(1)
    X = p.lower + rng.random((5, p.dim)) * (p.upper - p.lower)
    assert p.evaluate(X).shape == (5,)
    assert p.evaluate(X, per_scenario=True).shape == (5, 1)
    assert p.evaluate(X[0], per_scenario=True).shape == (1,)
    assert p.evaluate(np.empty((0, p.dim))).shape == (0,)
    st = p.evaluate_status(X, channels=True)
    assert st["cost"].shape == (5,) and st["diverged"].dtype == np.bool_
    assert st["steps_flown"].shape == (5, 1) and st["itae"].shape == (5, 1, 6)
    assert "itae" not in p.evaluate_status(X)
    # The weighted ITAE is the weights (x, y, z, psi = 1) times the channels' ITAE.
    ok = ~st["diverged"][:, 0]
    w = np.array([1, 1, 1, 0, 0, 1], dtype=np.float32)
    recombined = (st["itae"][ok, 0].astype(np.float32) * w).sum(axis=1)
    np.testing.assert_allclose(recombined, st["flight_cost"][ok, 0], rtol=1e-5)


def test_same_point_same_bits_in_any_batch_and_dtype(p):
    rng = np.random.default_rng(2)
    X = (p.lower + rng.random((7, p.dim)) * (p.upper - p.lower)).astype(np.float32)
    a = p.evaluate(X)
    b = p.evaluate(X.astype(np.float64))  # float32 numbers are exact in float64
    c = np.array([p.evaluate(x) for x in X])
    d = p.evaluate(np.asfortranarray(X))  # not C-contiguous
    assert a.tobytes() == b.tobytes() == c.tobytes() == d.tobytes()
    assert p.evaluate(X.tolist()).tobytes() == b.tobytes()


def test_diverged_flights_keep_the_ranked_penalty_unless_replaced(p):
    # A box corner of huge gains leaves the envelope.
    X = np.array([p.x0, p.upper, np.where(np.arange(12) % 3 == 2, 5.0, 0.1)])
    st = p.evaluate_status(X)
    assert not st["diverged"][0, 0] and st["diverged"][1:].any()
    costs = p.evaluate(X)
    div = st["diverged"][:, 0]
    assert np.all(costs[div] >= 1e30) and np.all(np.isfinite(costs))
    assert np.all(costs[~div] < 1e30)
    inf = p.evaluate(X, diverged=np.inf)
    assert np.all(np.isinf(inf[div])) and inf[~div].tobytes() == costs[~div].tobytes()
    # Diverged flights stop early: they fly fewer steps.
    assert np.all(st["steps_flown"][div] < st["steps_flown"][0, 0])


def test_threads_share_one_problem(p):
    rng = np.random.default_rng(3)
    blocks = [p.lower + rng.random((6, p.dim)) * (p.upper - p.lower) for _ in range(4)]
    expected = [p.evaluate(b) for b in blocks]
    got = [None] * 4

    def work(i):
        got[i] = p.evaluate(blocks[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(g.tobytes() == e.tobytes() for g, e in zip(got, expected))


def test_ensemble_sets_and_aggregates():
    kw = dict(device="cpu", ensemble=3, holdout=2, config={"sim": {"horizon": 5.0}})
    with quadtune.Problem(**kw) as tr, quadtune.Problem(scenarios="holdout", **kw) as ho:
        assert tr.n_scenarios == 3 and ho.n_scenarios == 2
        assert tr.scenario_names == ["training-0000", "training-0001", "training-0002"]
        assert ho.scenario_names[0].startswith("holdout-")
        per = tr.evaluate(tr.x0, per_scenario=True)
        if per.max() < 1e30:
            assert tr.evaluate(tr.x0) == per.sum() / 3
    with quadtune.Problem(aggregate="max", **kw) as mx:
        per = mx.evaluate(mx.x0, per_scenario=True)
        if per.max() < 1e30:
            assert mx.evaluate(mx.x0) == per.max()
    with quadtune.Problem(scenarios="stress", device="cpu", config={"sim": {"horizon": 5.0}}) as st:
        assert st.n_scenarios >= 6 and "unfiltered" in " ".join(st.scenario_names)
