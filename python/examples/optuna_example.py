"""Optuna's ask/tell with a batch: ask n trials, evaluate them in one call, tell each.

    python optuna_example.py [FLIGHTS]
"""

import sys

import optuna

import quadtune


def main(budget=500, batch=50, seed=1, device="auto"):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with quadtune.Problem(space="scaling", device=device) as p:
        study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
        space = quadtune.optuna_distributions(p)
        for _ in range(budget // batch):
            trials = [study.ask(space) for _ in range(batch)]
            costs = p.evaluate(quadtune.optuna_points(p, trials))
            for t, f in zip(trials, costs):
                study.tell(t, float(f))
        return study.best_value, study.best_params


if __name__ == "__main__":
    cost, params = main(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
    print(f"optuna TPE: best weighted ITAE {cost:.4f}; {params}")
