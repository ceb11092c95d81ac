"""Small, dependency-free helpers that hand a ``Problem``'s box to the
optimisers people use. Each imports its optimiser only when called."""

from __future__ import annotations

import numpy as np


def to_unit(problem, x):
    """Points in the space's coordinates -> the unit box [0, 1]^dim."""
    lo, hi = problem.lower, problem.upper
    return (np.asarray(x, dtype=np.float64) - lo) / (hi - lo)


def from_unit(problem, u):
    """Points of the unit box -> the space's coordinates (exactly ``lower``
    at 0 and ``upper`` at 1)."""
    lo, hi = problem.lower, problem.upper
    u = np.asarray(u, dtype=np.float64)
    return np.where(u >= 1.0, hi, lo + u * (hi - lo))


def cma_options(problem, **extra):
    """pycma options for a search in the unit box: ``bounds`` [0, 1] (pycma's
    BoundTransform, as quadtune's own CMA-ES), anything else passed through.
    Start from ``to_unit(problem, problem.x0)`` or the box's centre, with
    sigma0 a fraction of the box (quadtune's default: 0.3)."""
    opts = {"bounds": [0.0, 1.0], "verbose": -9}
    opts.update(extra)
    return opts


def nevergrad_parametrization(problem):
    """A bounded ``nevergrad.p.Array`` starting at ``problem.x0``."""
    import nevergrad as ng

    return ng.p.Array(init=problem.x0.copy()).set_bounds(problem.lower, problem.upper)


def optuna_distributions(problem):
    """``{name: FloatDistribution(lower, upper)}`` for ``study.ask(...)``."""
    import optuna

    return {
        name: optuna.distributions.FloatDistribution(float(lo), float(hi))
        for name, lo, hi in zip(problem.names, problem.lower, problem.upper)
    }


def optuna_points(problem, trials):
    """The (n, dim) block of the asked trials' parameters, in ``names`` order."""
    return np.array([[t.params[name] for name in problem.names] for t in trials], dtype=np.float64)
