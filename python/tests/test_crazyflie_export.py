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
