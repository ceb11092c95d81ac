"""simulate, tune and default_config: the CLI's commands as functions."""

import json

import numpy as np

import quadtune
from conftest import gains_point


def test_default_config_is_what_the_cli_prints(cli):
    assert quadtune.default_config() == cli("config").stdout


def test_simulate_gives_the_clis_flight(cli, tmp_path):
    cli("simulate", "--controller", "pid", "--out", tmp_path, "--csv-every", 1)
    m = json.loads((tmp_path / "metrics.json").read_text())
    s = quadtune.simulate(controller="pid")
    assert s["status"] == m["status"] == "finished" and s["controller"] == "pid"
    assert np.float32(s["cost"]) == np.float32(m["cost"])
    for ch, metrics in m["channels"].items():
        assert s["metrics"][ch] == metrics, ch
    csv = np.genfromtxt(tmp_path / "trajectory.csv", delimiter=",", skip_header=1)
    assert len(s["t"]) == len(csv) == 30000
    np.testing.assert_array_equal(np.float32(s["x"]), np.float32(csv[:, 1]))
    np.testing.assert_array_equal(np.float32(s["omega1"]), np.float32(csv[:, 27]))
    assert s["x_ref"][-1] == np.float32(0.1)


def test_simulate_an_airframe_gives_the_clis_flight(cli, tmp_path):
    # The paper's PID (its cascade) on the Crazyflie, the same from both.
    cli("simulate", "--airframe", "crazyflie21", "--controller", "pid", "--out", tmp_path)
    m = json.loads((tmp_path / "metrics.json").read_text())
    s = quadtune.simulate(controller="pid", airframe="crazyflie21")
    assert np.float32(s["cost"]) == np.float32(m["cost"])
    # Without a controller the airframe's own cascade flies: the firmware's.
    own = quadtune.simulate(airframe="crazyflie21")
    assert own["controller"] == "crazyflie" and own["cost"] != s["cost"]
    for ch, metrics in m["channels"].items():
        assert s["metrics"][ch] == metrics, ch
    # It is another vehicle: hovering at its 0.5 m, not the paper's flight.
    assert s["z"][0] == 0.5 and s["cost"] != quadtune.simulate(controller="pid")["cost"]
    # The paper's space on the x500 (which flies PX4's cascade unless told).
    with quadtune.Problem(device="cpu", airframe="x500", cascade="paper") as p:
        assert p.evaluate(p.x0[None, :])[0] != quadtune.Problem(device="cpu").evaluate(p.x0[None, :])[0]
    # PX4's space there: its x0 is the x500's PX4 defaults, flown as simulate flies them.
    with quadtune.Problem(device="cpu", airframe="x500", space="px4") as p:
        assert len(p.x0) == 20
        px4 = quadtune.simulate(airframe="x500")
        assert px4["controller"] == "px4"
        assert np.float32(p.evaluate(p.x0[None, :])[0]) == np.float32(px4["cost"])
    try:
        quadtune.simulate(airframe="no-such-vehicle")
    except quadtune.ConfigError as e:
        assert "unknown airframe 'no-such-vehicle'" in str(e)
    else:
        raise AssertionError("an unknown airframe must be refused")


def test_simulate_a_point_flies_its_spaces_controller(small_tune):
    _, results, _ = small_tune
    s = quadtune.simulate(point=gains_point(results))
    assert s["controller"] == "pso-anfis-i"
    for ch in ("x", "y", "z", "psi"):
        assert s["metrics"][ch]["itae"] == results["table"]["PSO-ANFIS+I"][ch]["itae"]
    pid = quadtune.simulate(point=np.zeros(12), space="pid")
    assert pid["controller"] == "pso-pid"
    assert pid["metrics"]["x"] == quadtune.simulate(controller="pid")["metrics"]["x"]


def test_simulate_a_tune_output_flies_what_it_tuned_as_the_cli_does(small_tune, cli, tmp_path):
    out, results, beyond = small_tune
    s = quadtune.simulate(controller="pso-pid", tune_dir=out)
    assert s["controller"] == "pso-pid"
    for ch in ("x", "y", "z", "psi"):
        assert s["metrics"][ch]["itae"] == beyond["spaces"]["pid"]["table"][ch]["itae"]
    # With a payload: the CLI's numbers, bit for bit.
    heavy = quadtune.simulate(controller="pso-anfis-i", tune_dir=out, payload=0.15, payload_at=5.0)
    cli("simulate", "--from", out, "--controller", "pso-anfis-i", "--payload", 0.15,
        "--payload-at", 5.0, "--out", tmp_path / "cli")
    m = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert np.float32(heavy["cost"]) == np.float32(m["cost"])
    assert heavy["metrics"] == m["channels"]
    assert heavy["metrics"]["z"] != results["table"]["PSO-ANFIS+I"]["z"]


def test_tune_writes_the_clis_results(cli, tmp_path):
    args = dict(particles=10, iterations=2, space=["scaling"], device="cpu")
    r = quadtune.tune(out=tmp_path / "py", **args)
    cli("tune", "--particles", 10, "--iterations", 2, "--space", "scaling", "--device", "cpu",
        "--out", tmp_path / "cli", "--quiet")
    assert (tmp_path / "py" / "results.json").read_bytes() == (tmp_path / "cli" / "results.json").read_bytes()
    assert r == json.loads((tmp_path / "cli" / "results.json").read_text())
    assert quadtune.tune(**args) == r  # without out: nothing written, same results


def test_tune_keeps_to_max_time_and_resumes_to_the_same_result(tmp_path):
    """max_time: OutOfTime (a TimeoutError) at an iteration boundary, the
    checkpoint complete; resume=True gives the uninterrupted results."""
    import time

    import pytest

    slow = {"sim": {"horizon": 1.0}, "payload": {"at": 0.5},
            "pso": {"particles": 40, "iterations": 300}}
    knobs = dict(space=["scaling"], device="cpu")
    t = time.monotonic()
    whole = quadtune.tune(slow, tmp_path / "whole", **knobs)
    needs = time.monotonic() - t
    with pytest.raises(quadtune.OutOfTime, match="time budget of .*--resume") as e:
        quadtune.tune(slow, tmp_path / "out", max_time=max(0.3 * needs, 0.05), **knobs)
    assert isinstance(e.value, TimeoutError)
    assert not (tmp_path / "out" / "results.json").exists()
    ck = json.loads((tmp_path / "out" / "checkpoints" / "checkpoint.json").read_text())
    assert 1 <= ck["state"]["iteration"] < 300
    resumed = quadtune.tune(slow, tmp_path / "out", resume=True, **knobs)
    assert resumed == whole
    assert (tmp_path / "out" / "results.json").read_bytes() == \
        (tmp_path / "whole" / "results.json").read_bytes()
    with pytest.raises(ValueError, match="need out="):
        quadtune.tune(slow, max_time=1.0, **knobs)
    with pytest.raises(ValueError, match="positive"):
        quadtune.tune(slow, tmp_path / "x", max_time=-1.0, **knobs)
