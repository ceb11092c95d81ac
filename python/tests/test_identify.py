"""quadtune.identify: the command line's `identify` as a function — the same
numbers as the CLI, the same files, and its refusals as exceptions with the
CLI's one-line messages, nothing written."""

import json
import math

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


def test_a_crazyflie_sd_card_log_converts(cli, tmp_path):
    """quadtune.crazyflie_sdlog: cfusdlog's decoded events (deg/s, ms, two
    events at their own rates) → the CSV schema, the same numbers as the
    log they came from, and identify takes it."""
    import csv

    from quadtune import crazyflie_sdlog

    log = tmp_path / "flight.csv"
    (tmp_path / "truth.toml").write_text("[truth]\nmass_scale = 1.2\nthrust_coeff_scale = 0.9\n")
    quadtune.synth_log(log, tmp_path / "truth.toml", airframe="crazyflie21", seconds=8, clean=True)
    with open(log) as f:
        rows = list(csv.DictReader(f))
    fast = ["m1", "m2", "m3", "m4", "p", "q", "r"]
    slow = ["qw", "qx", "qy", "qz", "x", "y", "z", "vx", "vy", "vz"]

    def event(cols, scale):
        sel = [r for r in rows if r[cols[0]] != ""]
        ev = {"timestamp": [round(float(r["t"]) * 1000) for r in sel]}
        for c in cols:
            name = crazyflie_sdlog.COLUMNS[c][0]
            ev[name] = [float(r[c]) * scale.get(c, 1.0) for r in sel]
        return ev

    deg = {c: 180.0 / math.pi for c in "pqr"}
    decoded = {"fixedFrequency": event(fast, deg), "estimator": event(slow, {})}
    header, out = crazyflie_sdlog.convert(decoded)
    converted = tmp_path / "converted.csv"
    crazyflie_sdlog.write_csv(converted, header, out)
    with open(converted) as f:
        back = list(csv.DictReader(f))
    assert len(back) == len(rows)
    t0 = float(rows[0]["t"])
    for a, b in zip(rows, back):
        assert abs(float(b["t"]) - (float(a["t"]) - t0)) < 1e-9
        for c in fast + slow:
            assert (a[c] == "") == (b[c] == ""), c
            if a[c]:
                assert abs(float(b[c]) - float(a[c])) <= 1e-12 * max(1.0, abs(float(a[c]))), c
    got = quadtune.identify(converted, "crazyflie21", mass=0.0348, config=FAST)
    thrust = {r["name"]: r for r in got["parameters"]}["thrust_max"]
    assert abs(thrust["identified"] / thrust["base"] / 0.9 - 1.0) < 0.05, thrust
    # A log without the motor requests is refused, naming them.
    del decoded["fixedFrequency"]["motor.m3req"]
    with pytest.raises(ValueError, match="motor.m3req"):
        crazyflie_sdlog.convert(decoded)
