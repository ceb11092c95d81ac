"""Ctrl-C: a long call raises KeyboardInterrupt within about a second (the
waiting thread looks at Python's signals every 100 ms), the flights in
flight are stopped, and the object stays usable."""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

# Each child prints "ready" just before its long call, then one line for how
# it ended, then what it did after.
LONG_EVALUATE = """
import numpy as np
import quadtune
cfg = {"sim": {"horizon": 30.0}, "ensemble": {"mass": [0.8, 1.2], "motor_tau": [0.0, 0.04]}}
p = quadtune.Problem(config=cfg, ensemble=64, device="cpu", threads=2)
X = np.tile(p.x0, (2000, 1))  # 2000 x 64 flights of 30,000 steps: minutes
print("ready", flush=True)
try:
    p.%s(X)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
print("after", float(np.ravel(p.evaluate(np.array([p.x0, p.x0])))[0]), flush=True)
"""

# log=True: a line per iteration, so the parent interrupts inside the swarm
# (after its first checkpoint), not in the ANFIS training before it.
LONG_TUNE = """
import quadtune
print("ready", flush=True)
try:
    quadtune.tune({"sim": {"horizon": 30.0}}, %r, particles=400, iterations=500, device="cpu", threads=2,
                  log=True)
    print("finished", flush=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
print("after", flush=True)
"""


ANSWERS = ("interrupted", "finished")


def interrupt(script: str, settle: float, after_lines: int = 0):
    """Runs `script`, sends SIGINT `settle` s after it says ready (and after
    `after_lines` more lines); returns (seconds from SIGINT to its answer,
    its answer, what came after)."""
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    # A call that never answers would otherwise block the test for minutes.
    watchdog = threading.Timer(120, p.kill)
    watchdog.start()
    try:
        assert p.stdout.readline().strip() == "ready", p.stderr.read()
        for _ in range(after_lines):
            assert p.stdout.readline(), p.stderr.read()
        time.sleep(settle)
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        answer = p.stdout.readline().strip()
        while answer and answer not in ANSWERS:  # the tune's log lines
            answer = p.stdout.readline().strip()
        waited = time.monotonic() - t0
        after = p.stdout.readline().strip()
        assert p.wait(timeout=120) == 0, p.stderr.read()
        return waited, answer, after
    finally:
        watchdog.cancel()
        if p.poll() is None:
            p.kill()
            p.wait()


@pytest.mark.parametrize("method", ["evaluate", "evaluate_status"])
def test_ctrl_c_inside_a_long_evaluate_raises_keyboard_interrupt_and_the_problem_still_works(method):
    waited, answer, after = interrupt(LONG_EVALUATE % method, settle=1.5)
    assert answer == "interrupted", answer
    assert waited < 2.0, f"KeyboardInterrupt came {waited:.2f} s after SIGINT"
    # The same Problem flies again, and flies right (the x0 of the default cascade).
    name, value = after.split()
    assert name == "after" and 0.0 < float(value) < 1e6


def test_ctrl_c_inside_a_long_tune_raises_keyboard_interrupt_at_a_checkpoint(tmp_path):
    out = tmp_path / "out"
    waited, answer, after = interrupt(LONG_TUNE % str(out), settle=0.3, after_lines=1)
    assert answer == "interrupted", answer
    assert waited < 2.0, f"KeyboardInterrupt came {waited:.2f} s after SIGINT"
    assert after == "after"
    # It stopped at its checkpoint (written after the first iteration), and
    # wrote no results.
    assert (out / "checkpoints" / "checkpoint.json").exists()
    assert not (out / "results.json").exists()
