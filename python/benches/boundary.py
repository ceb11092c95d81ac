"""The cost of the Python boundary: `Problem.evaluate` against `quadtune
bench` flying the same batch (bench's gains, the default ANFIS+I flight,
30,000 steps), alternately, in one run. Both time the batch alone after a
warm-up; the rate is particle-steps actually flown per second.

    python python/benches/boundary.py QUADTUNE_BIN [cpu|gpu ...] [--particles 500,5000] [--rounds 3]
"""

import argparse
import json
import statistics
import subprocess
import time

import numpy as np

import quadtune
from quadtune import _quadtune


def bench_cli(exe, device, n, steps):
    out = subprocess.run(
        [exe, "bench", "--device", device, "--particles", str(n), "--steps", str(steps),
         "--single-thread-max", "0", "--json"],
        capture_output=True, text=True, check=True).stdout
    recs = json.loads(out)
    recs = recs["records"] if isinstance(recs, dict) else recs
    (rec,) = [r for r in recs if r["particles"] == n and (device == "gpu") == ("cpu (" not in r["device"])]
    return rec["seconds"], rec["particle_steps"]


def bench_python(problem, X):
    problem.evaluate(X[: min(64, len(X))])  # warm-up, as bench does
    t = time.perf_counter()
    st = problem.evaluate_status(X)
    return time.perf_counter() - t, int(st["steps_flown"].sum())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("exe")
    ap.add_argument("devices", nargs="*", default=["cpu", "gpu"])
    ap.add_argument("--particles", default="500,5000")
    ap.add_argument("--steps", type=int, default=30000)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    cfg = {"sim": {"horizon": a.steps * 0.001}}
    for device in a.devices:
        with quadtune.Problem(cfg, device=device) as p:
            for n in map(int, a.particles.split(",")):
                X = _quadtune._bench_points(n)
                ratios, py_s, cli_s = [], [], []
                for _ in range(a.rounds):
                    ps, psteps = bench_python(p, X)
                    cs, csteps = bench_cli(a.exe, device, n, a.steps)
                    assert psteps == csteps, (psteps, csteps)
                    py_s.append(ps)
                    cli_s.append(cs)
                    ratios.append(ps / cs)
                print(f"{p.device:40s} {n:6d} x {a.steps}: python {statistics.median(py_s):7.3f} s, "
                      f"cli bench {statistics.median(cli_s):7.3f} s, python/cli per round "
                      f"{' '.join(f'{r:.3f}' for r in ratios)} (median {statistics.median(ratios):.3f}), "
                      f"{psteps / statistics.median(py_s) / 1e6:.2f} M particle-steps/s from Python")


if __name__ == "__main__":
    main()
