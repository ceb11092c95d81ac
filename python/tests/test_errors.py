"""Bad input raises the named exception with the CLI's one-line message."""

import numpy as np
import pytest

import quadtune


@pytest.fixture(scope="module")
def p():
    with quadtune.Problem(device="cpu") as p:
        yield p


def test_wrong_shape_dtype_and_numbers(p):
    with pytest.raises(ValueError, match=r"shape \(n, 12\) or \(12,\), not \[3, 4\]"):
        p.evaluate(np.ones((3, 4)))
    with pytest.raises(ValueError, match="shape"):
        p.evaluate(np.ones((2, 12, 1)))
    with pytest.raises(TypeError, match="X must hold float64 or float32 numbers, not int64"):
        p.evaluate(np.ones((2, 12), dtype=np.int64))
    X = np.ones((3, 12))
    X[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"X row 2, dimension 4 \(z.gd\): NaN is not a finite number"):
        p.evaluate(X)
    X[2, 4] = np.inf
    with pytest.raises(ValueError, match="row 2, dimension 4"):
        p.evaluate(X, clip=True)


def test_outside_the_box_is_refused_unless_clipped(p):
    X = np.ones((2, 12))
    X[1, 11] = 7.5
    with pytest.raises(ValueError, match=r"X row 1, dimension 11 \(yaw.gu\): 7.5 is outside \[0.1, 5\]"):
        p.evaluate(X)
    Y = X.copy()
    Y[1, 11] = 5.0
    assert p.evaluate(X, clip=True).tobytes() == p.evaluate(Y).tobytes()


def test_unknown_names():
    with pytest.raises(ValueError, match="unknown space 'pdi' \\(expected: scaling, pid, anfis, crazyflie, px4\\)"):
        quadtune.Problem(space="pdi")
    with pytest.raises(ValueError, match="unknown scenario set"):
        quadtune.Problem(scenarios="test")
    with pytest.raises(ValueError, match="unknown device 'tpu'"):
        quadtune.Problem(device="tpu")
    with pytest.raises(ValueError, match="needs held-out scenarios"):
        quadtune.Problem(device="cpu", scenarios="holdout")
    with pytest.raises(TypeError, match="config must be"):
        quadtune.Problem(config=3)
    # Every catalogued name is refused with the library's message, listing the keys.
    with pytest.raises(ValueError, match="unknown controller 'pso-pdi' \\(expected: pid, anfis, anfis-i, pso-anfis-i, pso-pid, pso-anfis, crazyflie, pso-crazyflie, px4, pso-px4\\)"):
        quadtune.simulate(controller="pso-pdi")
    with pytest.raises(ValueError, match="unknown optimizer 'adam' \\(expected: pso, cmaes\\)"):
        quadtune.tune(optimizer="adam")
    with pytest.raises(ValueError, match="unknown space 'pdi'"):
        quadtune.tune(space=["scaling", "pdi"])
    with pytest.raises(ValueError, match="a point of the pid space flies pso-pid, not controller 'anfis'"):
        quadtune.simulate(controller="anfis", point=[0.0] * 12, space="pid")
    with pytest.raises(ValueError, match="is a tuned controller"):
        quadtune.simulate(controller="pso-pid")


def test_a_bad_config_field_raises_config_error_with_the_clis_message(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[sim]\ndt = -0.001\n")
    r = cli("tune", "--config", bad, "--out", tmp_path / "o", check=False)
    assert r.returncode == 2
    cli_msg = r.stderr.strip().removeprefix("quadtune: ").removeprefix("error: ")
    with pytest.raises(quadtune.ConfigError) as e:
        quadtune.Problem(bad)
    assert isinstance(e.value, ValueError)
    assert "sim.dt" in str(e.value)
    assert str(e.value).split(": ", 1)[1] in cli_msg, (str(e.value), r.stderr)
    with pytest.raises(quadtune.ConfigError, match="sim.dt"):
        quadtune.Problem("[sim]\ndt = -0.001\n")
    with pytest.raises(quadtune.ConfigError, match="sim.dt"):
        quadtune.Problem({"sim": {"dt": -0.001}})
    with pytest.raises(quadtune.ConfigError, match="unknown"):
        quadtune.Problem({"sim": {"dtt": 0.001}})
    # A config over a preset is validated as one (as --preset with --config).
    with pytest.raises(quadtune.ConfigError, match="sim.dt"):
        quadtune.Problem({"sim": {"dt": -0.001}}, preset="robust")
    with pytest.raises(quadtune.ConfigError, match="aggregate"):
        quadtune.Problem(aggregate="median")
    with pytest.raises(quadtune.ConfigError):
        quadtune.Problem(tmp_path / "missing.toml")


def test_no_panic_crosses_into_python():
    with pytest.raises(RuntimeError, match="internal error.*deliberate"):
        quadtune._quadtune._panic_for_test("deliberate")


def test_a_closed_problem_refuses_work():
    p = quadtune.Problem(device="cpu")
    x0 = p.x0
    p.close()
    assert p.closed
    with pytest.raises(ValueError, match="closed"):
        p.evaluate(x0)
    p.close()  # twice is fine
    assert p.dim == 12  # attributes stay readable
