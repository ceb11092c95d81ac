"""RayProblem(2) against one Problem on the same batch, alternately, in one
run (a local Ray instance: on one machine this measures the per-call cost,
not a speed-up — the actors share its cores).

    python python/benches/ray_overhead.py [--rounds 3]
"""

import argparse
import statistics
import time

import numpy as np
import ray

import quadtune
import quadtune.ray as qray


def timed(f):
    t = time.perf_counter()
    r = f()
    return time.perf_counter() - t, r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    for n, steps in [(500, 30000), (50000, 1000)]:
        cfg = {"sim": {"horizon": steps * 0.001}}
        with quadtune.Problem(cfg, device="cpu") as p, qray.RayProblem(2, config=cfg, device="cpu", threads=1) as rp:
            X = quadtune._quadtune._bench_points(n)
            p.evaluate(X[:64]); rp.evaluate(X[:64])
            rs = []
            for _ in range(a.rounds):
                tl, cl = timed(lambda: p.evaluate(X))
                tr, cr = timed(lambda: rp.evaluate(X))
                assert cl.tobytes() == cr.tobytes()
                rs.append((tl, tr))
            print(f"{n} x {steps}: Problem (2 threads) {statistics.median(t for t, _ in rs):.3f} s, "
                  f"RayProblem(2) (1 thread each) {statistics.median(t for _, t in rs):.3f} s, "
                  f"ray/local per round {' '.join(f'{r / l:.3f}' for l, r in rs)}")
    ray.shutdown()


if __name__ == "__main__":
    main()
