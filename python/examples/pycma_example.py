"""pycma's ask/tell on quadtune's batch evaluator: one evaluate per generation.

    python pycma_example.py [FLIGHTS]     # default 2,500 flights (the paper's budget)
"""

import sys

import cma
import numpy as np

import quadtune


def main(budget=2500, seed=1, device="auto"):
    with quadtune.Problem(space="scaling", device=device) as p:
        # Search the unit box (pycma's BoundTransform on [0, 1], as quadtune's CMA-ES).
        es = cma.CMAEvolutionStrategy(0.5 * np.ones(p.dim), 0.3, quadtune.cma_options(p, seed=seed))
        flights = 0
        while flights + es.popsize <= budget and not es.stop():
            U = np.array(es.ask())
            costs = p.evaluate(quadtune.from_unit(p, U))  # (popsize,) in one batch
            es.tell(list(U), costs.tolist())
            flights += len(U)
        best = quadtune.from_unit(p, es.result.xbest)
        return float(es.result.fbest), best, flights


if __name__ == "__main__":
    cost, best, flights = main(int(sys.argv[1]) if len(sys.argv) > 1 else 2500)
    print(f"pycma: best weighted ITAE {cost:.4f} after {flights} flights; gains {np.round(best, 3)}")
