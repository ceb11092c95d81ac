"""A particle swarm in ten lines of numpy: the batch shape quadtune wants.

    python numpy_pso.py [FLIGHTS]
"""

import sys

import numpy as np

import quadtune


def main(budget=2500, n=50, seed=1, device="auto"):
    with quadtune.Problem(device=device) as p:
        rng, lo, hi = np.random.default_rng(seed), p.lower, p.upper
        x = lo + rng.random((n, p.dim)) * (hi - lo)
        v = np.zeros_like(x)
        pbest, pcost = x.copy(), p.evaluate(x)  # (n, dim) in, (n,) out: one batch
        for _ in range(budget // n - 1):
            g = pbest[pcost.argmin()]
            r1, r2 = rng.random((2, n, p.dim))
            v = 0.72 * v + 1.19 * r1 * (pbest - x) + 1.19 * r2 * (g - x)
            x = np.clip(x + v, lo, hi)
            cost = p.evaluate(x)
            better = cost < pcost
            pbest[better], pcost[better] = x[better], cost[better]
        return float(pcost.min()), pbest[pcost.argmin()]


if __name__ == "__main__":
    cost, best = main(int(sys.argv[1]) if len(sys.argv) > 1 else 2500)
    print(f"numpy PSO: best weighted ITAE {cost:.4f}; gains {np.round(best, 3)}")
