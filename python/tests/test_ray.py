"""quadtune.ray on a real local Ray instance and a real two-node
ray.cluster_utils.Cluster. tests/python.rs runs this file inside a network
namespace of its own (loopback only); it refuses to run outside one."""

import json
import os
import signal
import socket
import threading
import time

import numpy as np
import pytest

ray = pytest.importorskip("ray")
import quadtune  # noqa: E402
import quadtune.ray as qray  # noqa: E402

pytestmark = pytest.mark.skipif(
    os.environ.get("QUADTUNE_RAY_NETNS") != "1",
    reason="Ray tests run only inside the loopback-only network namespace tests/python.rs makes",
)

CFG = {"sim": {"horizon": 4.0}, "ensemble": {"motor_tau": [0.0, 0.04], "mass": [0.8, 1.2]}}
KW = dict(config=CFG, device="cpu", threads=1)


def init(**kw):
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False, **kw)


@pytest.fixture(scope="module")
def local_ray():
    init()
    yield
    ray.shutdown()


def points(p, n, seed):
    rng = np.random.default_rng(seed)
    X = p.lower + rng.random((n, p.dim)) * (p.upper - p.lower)
    X[0] = p.x0
    X[1] = p.upper  # diverges
    return X


def test_only_loopback_is_here():
    assert socket.gethostbyname("localhost") == "127.0.0.1"


@pytest.mark.parametrize("aggregate", ["mean", "cvar:0.5", "max"])
def test_ray_problem_equals_one_problem_bit_for_bit(local_ray, aggregate):
    kw = dict(KW, ensemble=5, aggregate=aggregate)
    with quadtune.Problem(**kw) as p, qray.RayProblem(2, **kw) as rp:
        assert (rp.dim, rp.names, rp.n_scenarios) == (p.dim, p.names, 5)
        X = points(p, 9, 1)
        a, b = p.evaluate_status(X), rp.evaluate_status(X)
        assert a["diverged"].any() and not a["diverged"].all()
        for k in ("cost", "flight_cost", "diverged", "steps_flown"):
            assert a[k].tobytes() == b[k].tobytes(), k
        assert p.evaluate(X, diverged=np.inf).tobytes() == rp.evaluate(X, diverged=np.inf).tobytes()
        assert p.evaluate(X, per_scenario=True).tobytes() == rp.evaluate(X, per_scenario=True).tobytes()
        # One row, five scenarios, two workers: (row × scenario) blocks
        # aggregated on the driver.
        assert p.evaluate(X[1]) == rp.evaluate(X[1]) and p.evaluate(X[0]) == rp.evaluate(X[0])
        with pytest.raises(ValueError, match="X row 3, dimension 2"):
            bad = X.copy()
            bad[3, 2] = np.nan
            rp.evaluate(bad)


def test_a_worker_that_cannot_start_raises_on_the_driver(local_ray):
    with pytest.raises(ValueError, match="unknown device 'tpu'"):
        qray.RayProblem(2, config=CFG, device="tpu")
    with pytest.raises(quadtune.ConfigError, match="sim.dt"):
        qray.RayProblem(2, config={"sim": {"dt": -1.0}})


def test_an_actor_killed_mid_call_is_restarted_and_the_result_is_the_same(local_ray):
    kw = dict(KW, config={"sim": {"horizon": 30.0}})
    with quadtune.Problem(**kw) as p, qray.RayProblem(2, **kw) as rp:
        rng = np.random.default_rng(2)
        X = 0.5 + rng.random((1600, p.dim))  # flights that survive: long shares
        expected = p.evaluate(X)
        got = {}
        t = threading.Thread(target=lambda: got.setdefault("r", rp.evaluate(X)))
        t0 = time.time()
        t.start()
        time.sleep(1.0)
        os.kill(rp.worker_pids[0], signal.SIGKILL)
        t.join(timeout=600)
        assert not t.is_alive() and time.time() - t0 > 1.0
        assert got["r"].tobytes() == expected.tobytes()
        # The killed actor is another process now: it was restarted.
        assert ray.get(rp._workers[0].info.remote())["pid"] != rp.worker_pids[0]


def test_ray_tune_writes_the_clis_results_json(local_ray, cli, tmp_path):
    args = dict(particles=12, iterations=2, space=["scaling", "pid"])
    qray.tune(CFG_TOML(tmp_path), tmp_path / "ray", n_workers=2, device="cpu", threads=1, **args)
    cli("tune", "--config", tmp_path / "c.toml", "--particles", 12, "--iterations", 2, "--space", "scaling,pid",
        "--device", "cpu", "--out", tmp_path / "cli", "--quiet")
    for f in ("results.json", "beyond.json"):
        assert (tmp_path / "ray" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f
    assert json.loads((tmp_path / "ray" / "run.json").read_text())["device"].startswith("ray (2 workers")


def CFG_TOML(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[sim]\nhorizon = 4.0\n[payload]\nat = 2.0\n")
    return p


def test_more_actors_than_the_instance_has_cpus_raise_within_the_timeout(local_ray):
    """Three one-CPU actors on a two-CPU instance: the third cannot be placed.
    The error comes within the timeout (plus the driver's own Problem, built
    first), names what each actor asks for and what is free, and leaves the
    instance usable."""
    t0 = time.monotonic()
    with pytest.raises(qray.ActorsUnavailable,
                       match=r"^\d of 3 Ray actors did not start within 5 s: each asks for CPU 1; "
                             r"the cluster has CPU 0 free of CPU 2 "):
        qray.RayProblem(3, start_timeout=5, **KW)
    assert time.monotonic() - t0 < 5 + 30
    with pytest.raises(qray.ActorsUnavailable, match="did not start within 5 s"):
        qray.tune(CFG, None, n_workers=3, start_timeout=5, particles=4, iterations=1, device="cpu", threads=1)
    with pytest.raises(ValueError, match="start_timeout must be a positive number of seconds"):
        qray.RayProblem(1, start_timeout=0, **KW)
    # The killed actors' CPUs come back: two workers start again.
    with qray.RayProblem(2, **KW) as rp:
        assert len(rp.worker_pids) == 2


def test_two_nodes():
    """A real two-node cluster (ray.cluster_utils.Cluster): one actor per node."""
    from ray.cluster_utils import Cluster

    if ray.is_initialized():
        ray.shutdown()
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False,
                                                      "node_ip_address": "127.0.0.1"})
    c.add_node(num_cpus=1, node_ip_address="127.0.0.1")
    try:
        ray.init(address=c.address, log_to_driver=False)
        kw = dict(KW, ensemble=3)
        with quadtune.Problem(**kw) as p, qray.RayProblem(2, **kw) as rp:
            nodes = {n["NodeID"] for n in ray.nodes() if n["Alive"]}
            assert len(nodes) == 2
            X = points(p, 6, 3)
            assert p.evaluate(X).tobytes() == rp.evaluate(X).tobytes()
    finally:
        ray.shutdown()
        c.shutdown()

