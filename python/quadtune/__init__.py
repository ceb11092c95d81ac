"""quadtune from Python: the batch flight engine as a fitness function.

``Problem`` evaluates a whole batch of points of a search space — every
point's closed-loop quadrotor flight in every scenario, in one backend batch
(GPU or CPU, bit-identical) — in the shape every ask/tell optimiser takes.
``simulate``, ``tune``, ``identify``, ``synth_log`` and ``default_config``
are the command line's ``simulate``, ``tune``, ``identify``, ``synth-log``
and ``config`` as functions. See ``__init__.pyi`` for
shapes and units, and the README's "From Python".
"""

from ._quadtune import (
    ConfigError,
    OutOfTime,
    Problem,
    __version__,
    default_config,
    identify,
    simulate,
    synth_log,
    tune,
)
from ._adapters import (
    cma_options,
    from_unit,
    nevergrad_parametrization,
    optuna_distributions,
    optuna_points,
    to_unit,
)

__all__ = [
    "ConfigError",
    "OutOfTime",
    "Problem",
    "__version__",
    "cma_options",
    "default_config",
    "from_unit",
    "identify",
    "nevergrad_parametrization",
    "optuna_distributions",
    "optuna_points",
    "simulate",
    "synth_log",
    "to_unit",
    "tune",
]
