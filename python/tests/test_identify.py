"""quadtune.identify: the command line's `identify` as a function — the same
numbers as the CLI, the same files, and its refusals as exceptions with the
CLI's one-line messages, nothing written."""

import json

import pytest

import quadtune

# A short search: the property under test is "the CLI's numbers", not the
# recovery (tests/identify.rs measures that with the defaults).
FAST = {"identify": {"iterations": 40, "bootstrap": 4, "bootstrap_iterations": 6}}
FAST_TOML = "[identify]\niterations = 40\nbootstrap = 4\nbootstrap_iterations = 6\n"


@pytest.fixture(scope="module")
def crazyflie_log(cli, tmp_path_factory):
    """A synthetic Crazyflie log whose truth is 20 % heavier with 0.9x thrust, written by the CLI."""
    d = tmp_path_factory.mktemp("identify")
    truth = d / "truth.toml"
    truth.write_text("[truth]\nmass_scale = 1.2\nthrust_coeff_scale = 0.9\n")
    log = d / "flight.csv"
    cli("synth-log", "--airframe", "crazyflie21", "--config", truth,
        "--out", log, "--seconds", 8)
    return log


def _without_timing(j):
    j = json.loads(json.dumps(j))
    del j["search"]["wall_s"]
    return j


def test_python_identifies_as_the_cli_does(cli, crazyflie_log, tmp_path):
    cfg = tmp_path / "fast.toml"
    cfg.write_text(FAST_TOML)
    cli("identify", "--log", crazyflie_log, "--airframe", "crazyflie21",
        "--mass", 0.0348, "--config", cfg, "--out", tmp_path / "cli")
    from_cli = json.loads((tmp_path / "cli" / "identify.json").read_text())

    got = quadtune.identify(crazyflie_log, "crazyflie21", mass=0.0348,
                            config=FAST, out=tmp_path / "py")
    assert _without_timing(got) == _without_timing(from_cli)
    # The same files, the identified airframe byte for byte.
    for name in ("airframe.toml", "ensemble.toml", "report.html", "identify.json"):
        assert (tmp_path / "py" / name).is_file(), name
    assert (tmp_path / "py" / "airframe.toml").read_bytes() == \
        (tmp_path / "cli" / "airframe.toml").read_bytes()
    # TOML text and a path give the same point as the dict.
    assert quadtune.identify(crazyflie_log, "crazyflie21", mass=0.0348,
                             config=FAST_TOML)["point"] == got["point"]
    assert quadtune.identify(crazyflie_log, "crazyflie21", mass=0.0348,
                             config=cfg)["point"] == got["point"]
    # The truth's motors give 0.9x the thrust, and its mass is given: even
    # this short search finds that within 5 % (1.5 % off when written).
    thrust = {r["name"]: r for r in got["parameters"]}["thrust_max"]
    assert abs(thrust["identified"] / thrust["base"] / 0.9 - 1.0) < 0.05, thrust


def test_identify_refuses_with_the_clis_messages(cli, crazyflie_log, tmp_path):
    out = tmp_path / "nothing"
    with pytest.raises(quadtune.ConfigError, match="unknown airframe"):
        quadtune.identify(crazyflie_log, "no-such-frame", out=out)
    with pytest.raises(quadtune.ConfigError, match="iterations"):
        quadtune.identify(crazyflie_log, "crazyflie21", config={"identify": {"iterations": "many"}}, out=out)
    with pytest.raises(quadtune.ConfigError, match="not identify's"):
        quadtune.identify(crazyflie_log, "crazyflie21", config="[tune]\nx = 1\n", out=out)
    with pytest.raises(ValueError, match="no flight log"):
        quadtune.identify(tmp_path / "missing.csv", "crazyflie21", out=out)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,m1,m2\n0,1,2\n")
    with pytest.raises(ValueError) as e:
        quadtune.identify(bad, "crazyflie21", out=out)
    p = cli("identify", "--log", bad, "--airframe", "crazyflie21", "--out", out, check=False)
    assert p.returncode == 2
    assert str(e.value) in p.stderr, (str(e.value), p.stderr)
    assert "\n" not in str(e.value)
    assert not out.exists()
    with pytest.raises(ValueError, match="unknown device"):
        quadtune.identify(crazyflie_log, "crazyflie21", device="tpu")
