"""The Crazyflie export read back by cflib's own parameter-file reader."""

import json

import numpy as np
from cflib.localization.param_io import ParamFileManager


def test_cflib_reads_the_tuned_parameters_bit_for_bit(cli, tmp_path):
    cfg = tmp_path / "cf.toml"
    cfg.write_text(
        '[controller]\ncascade = "crazyflie"\n[sim]\nhorizon = 2.0\n'
        "[pso]\nparticles = 8\niterations = 2\n"
    )
    out = tmp_path / "out"
    cli("tune", "--config", cfg, "--airframe", "crazyflie21", "--out", out, "--quiet", "--device", "cpu")
    results = json.loads((out / "results.json").read_text())
    tuned = results["swarms"]["PSO-Crazyflie (nominal)"]["firmware"]
    assert len(tuned) == 49  # every gain of the 12 PIDs and thrustBase (tied pairs both)
    exp = tmp_path / "export"
    cli("export", "--from", out, "--controller", "pso-crazyflie", "--format", "crazyflie", "--out", exp)
    params = ParamFileManager().read(str(exp / "crazyflie_params.yaml"))
    assert set(params) == set(tuned)
    for name, value in tuned.items():
        state = params[name]
        assert state.is_stored is True
        if name == "posCtlPid.thrustBase":
            assert isinstance(state.stored_value, int) and state.stored_value == value
            assert state.default_value == 36000
        else:
            assert isinstance(state.stored_value, float), name
            assert np.float32(state.stored_value).tobytes() == np.float32(value).tobytes(), name
    assert params["pid_rate.roll_kp"].default_value == 250.0
    assert params["pid_rate.roll_kp"].stored_value == params["pid_rate.pitch_kp"].stored_value
    script = (exp / "store_params.py").read_text()
    compile(script, "store_params.py", "exec")
    assert "store_params_from_file(\"crazyflie_params.yaml\")" in script


def test_python_tunes_the_crazyflie_cascade_as_the_cli_does(cli, tmp_path):
    """quadtune.tune on crazyflie21 tunes the firmware's own cascade (the
    airframe's default), its results.json byte for byte the CLI's; a
    Problem of the crazyflie space flies the firmware defaults at x0 with
    the cost the tune records for them."""
    import quadtune

    cfg = '[sim]\nhorizon = 2.0\n[pso]\nparticles = 6\niterations = 2\n'
    (tmp_path / "cf.toml").write_text(cfg)
    out_cli, out_py = tmp_path / "cli", tmp_path / "py"
    cli("tune", "--config", tmp_path / "cf.toml", "--airframe", "crazyflie21", "--out", out_cli, "--quiet", "--device", "cpu")
    results = quadtune.tune(cfg, out_py, airframe="crazyflie21", device="cpu")
    assert results["cascade"] == "crazyflie"
    assert (out_py / "results.json").read_bytes() == (out_cli / "results.json").read_bytes()
    with quadtune.Problem(cfg, space="crazyflie", airframe="crazyflie21", device="cpu") as p:
        assert p.dim == 33
        assert "pid_rate.roll_kp" in p.names
        cost = p.evaluate(p.x0[None, :])
        assert np.float32(cost[0]).tobytes() == np.float32(results["defaults_cost"]).tobytes()
    # The paper's cascade on the Crazyflie, asked for by name.
    with quadtune.Problem(cfg, space="pid", airframe="crazyflie21", cascade="paper", device="cpu") as p:
        assert p.dim == 12
