"""Nevergrad's NGOpt with num_workers = batch size: ask a batch, evaluate it
in one call, tell every candidate.

    python nevergrad_example.py [FLIGHTS]
"""

import sys

import nevergrad as ng
import numpy as np

import quadtune


def main(budget=2500, batch=50, seed=1, device="auto"):
    with quadtune.Problem(space="scaling", device=device) as p:
        param = quadtune.nevergrad_parametrization(p)
        param.random_state = np.random.RandomState(seed)
        opt = ng.optimizers.NGOpt(parametrization=param, budget=budget, num_workers=batch)
        for _ in range(budget // batch):
            cands = [opt.ask() for _ in range(batch)]
            costs = p.evaluate(np.array([c.value for c in cands]), clip=True)
            for c, f in zip(cands, costs):
                opt.tell(c, float(f))
        rec = opt.provide_recommendation()
        return float(p.evaluate(rec.value, clip=True)), rec.value


if __name__ == "__main__":
    cost, best = main(int(sys.argv[1]) if len(sys.argv) > 1 else 2500)
    print(f"nevergrad NGOpt: recommended point costs {cost:.4f}; gains {np.round(best, 3)}")
