"""Type stubs of the quadtune package, with shapes and units.

Coordinates are the search space's own:

- ``"scaling"`` (12): the ANFIS+I scaling gains (Ge, Gd, Gu) per family
  xy, z, att, yaw, dimensionless, each in ``[tune] lower..upper``
  (paper: [0.1, 5]). ``x0`` = all ones = the unscaled ANFIS+I.
- ``"pid"`` (12): ln(k/k0) of kp, ki, kd per family around Table 4's k0
  (``x0`` = zeros = Table 4), each in [-ln F, ln F], F = ``space.pid_factor``.
- ``"anfis"`` (172): the 12 scaling gains, then per family the offsets of
  6 MF centres, 6 MF widths (log) and 27 consequents from the trained FIS
  in units of their scale ([-1, 1]), then ln(ki/ki0) per family. ``x0`` =
  twelve ones then zeros = the trained ANFIS+I.

Costs are the weighted ITAE (paper eq. 23; s²·m for position channels,
s²·rad for angles) of a 30 s flight by default, aggregated over scenarios by
``[cost] aggregate``. A diverged flight costs the kernel's ranked penalty
(finite, >= 1e30, higher the earlier it diverged); a point that diverged in
any scenario costs 2e30·(F-1) plus the mean of its F penalties.
"""

from os import PathLike
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

ConfigLike = Union[None, str, "PathLike[str]", Mapping[str, Any]]
"""None (the embedded defaults), a path to a TOML file, TOML text (a str
holding '=' or a newline) or a dict of sections, merged over the embedded
defaults exactly like ``quadtune --config``."""

class ConfigError(ValueError):
    """A configuration quadtune refuses; the message is the CLI's, naming the field."""

class OutOfTime(TimeoutError):
    """A tune stopped by its ``max_time`` at an iteration boundary, its
    checkpoints complete; ``tune(..., resume=True)`` continues it."""

class Problem:
    """A batch evaluator: points of a search space flown in every scenario.

    ``Problem(config=None, *, preset=None, space="scaling", device="auto",
    threads=None, adapter=None, ensemble=None, holdout=None,
    scenarios="training", aggregate=None, fis_dir=None, airframe=None)``

    - ``preset="robust"`` instead of a config (both together: ConfigError).
    - ``device``: "cpu", "gpu" or "auto" (the GPU when an adapter opens);
      ``threads``: CPU threads (None = every core); ``adapter``: part of the
      GPU adapter's name.
    - ``ensemble=N`` / ``holdout=M``: ``tune --ensemble N --holdout M``
      (drawn with the config's ``[ensemble] seed``).
    - ``scenarios``: "training" (the ensemble's training set, or ``[tune]
      scenarios`` without one), "holdout" or "stress".
    - ``aggregate``: overrides ``[cost] aggregate`` ("mean", "max",
      "cvar:0.25", "quantile:0.9").
    - ``fis_dir``: read the four ANFIS (xy, z, att, yaw .fis/.json) from a
      directory instead of training them on the PID flight.
    - ``airframe``: ``--airframe``: a shipped vehicle ("crazyflie21",
      "x500", "iris", "paper") or an airframe TOML file, laid under the config (its keys win).

    The ANFIS are trained once, here. The object owns its backend (device,
    pipelines, buffers): ``close()`` or ``with Problem(...) as p:`` frees it.
    It may be shared by Python threads (calls are serialised; the GIL is
    released while flights fly) and pickled (its settings and trained ANFIS;
    the rebuilt Problem opens its own device and flies the same bits).
    """

    def __init__(
        self,
        config: ConfigLike = None,
        *,
        preset: Optional[str] = None,
        space: str = "scaling",
        device: str = "auto",
        threads: Optional[int] = None,
        adapter: Optional[str] = None,
        ensemble: Optional[int] = None,
        holdout: Optional[int] = None,
        scenarios: str = "training",
        aggregate: Optional[str] = None,
        fis_dir: Union[None, str, "PathLike[str]"] = None,
        airframe: Optional[str] = None,
        cascade: Optional[str] = None,
    ) -> None: ...
    @property
    def dim(self) -> int:
        """Dimensions of the space (12, 12 or 172; the Crazyflie's 33 with
        roll/pitch and x/y tied, 49 apart)."""
    @property
    def names(self) -> list[str]:
        """One name per coordinate, ``"<family>.<name>"``: "xy.ge", "xy.gd",
        ..., "yaw.gu" (scaling); "xy.kp", "xy.ki", "xy.kd", ... (pid);
        anfis: the gains, then "xy.e.mf1.c", "xy.e.mf1.sigma", ...,
        "xy.rule1.p", ".q", ".r", ..., then "xy.ki", ..., "yaw.ki"."""
    @property
    def lower(self) -> npt.NDArray[np.float64]:
        """(dim,) lower bounds of the box."""
    @property
    def upper(self) -> npt.NDArray[np.float64]:
        """(dim,) upper bounds of the box."""
    @property
    def x0(self) -> npt.NDArray[np.float64]:
        """(dim,) the paper's controller in this space (the firmware's
        defaults in the ``crazyflie`` and ``px4`` spaces)."""
    @property
    def inert(self) -> npt.NDArray[np.bool_]:
        """(dim,) True where the coordinate cannot change a flight (pid's
        "xy.ki": Table 4's x/y ki is 0)."""
    @property
    def n_scenarios(self) -> int:
        """Scenarios every point flies (S)."""
    @property
    def scenario_names(self) -> list[str]:
        """(S,) "tune-0", "training-0003", "holdout-0012" or a stress case."""
    @property
    def device(self) -> str:
        """The backend as the CLI prints it, e.g. "cpu (2 threads, 8 lanes, avx2)"."""
    @property
    def space(self) -> str: ...
    @property
    def aggregate(self) -> str: ...
    @property
    def config(self) -> str:
        """The effective configuration as TOML (what ``tune`` writes as config.toml)."""
    @property
    def closed(self) -> bool: ...
    def evaluate(
        self,
        X: npt.ArrayLike,
        *,
        per_scenario: bool = False,
        diverged: Optional[float] = None,
        clip: bool = False,
    ) -> Union[float, npt.NDArray[np.float64]]:
        """Costs of the points X, float64 or float32 of shape (n, dim) or (dim,).

        Returns (n,) float64 — a float for a (dim,) X — aggregated exactly
        as the swarm aggregates; ``per_scenario=True``: (n, S) per-flight
        costs ((S,) for a (dim,) X). One call = one backend batch of n × S
        flights. ``diverged=v`` (e.g. ``np.inf``) replaces the cost of a
        diverged point (per_scenario: of a diverged flight). A coordinate
        outside the box raises ValueError naming the row and the dimension,
        unless ``clip=True`` clamps it onto the box. Bit-identical to the
        CLI's swarm, on the CPU and the GPU path.
        """
    def evaluate_status(
        self,
        X: npt.ArrayLike,
        *,
        channels: bool = False,
        diverged: Optional[float] = None,
        clip: bool = False,
    ) -> dict[str, npt.NDArray[Any]]:
        """``cost`` (n,) as ``evaluate``; per flight ``flight_cost`` (n, S)
        float64, ``diverged`` (n, S) bool, ``steps_flown`` (n, S) uint32
        (a diverged flight counts the steps up to its divergence); with
        ``channels=True`` (reads back the whole flight state) ``itae``
        (n, S, 6) float64: ITAE of x, y, z (s²·m), φ, θ, ψ (s²·rad)."""
    def close(self) -> None:
        """Frees the backend; later calls raise ValueError."""
    def __enter__(self) -> "Problem": ...
    def __exit__(self, *args: object) -> bool: ...

def simulate(
    config: ConfigLike = None,
    controller: Optional[str] = None,
    point: Optional[npt.ArrayLike] = None,
    space: str = "scaling",
    scenario: Optional[str] = None,
    *,
    preset: Optional[str] = None,
    tune_dir: Union[None, str, "PathLike[str]"] = None,
    fis_dir: Union[None, str, "PathLike[str]"] = None,
    payload: Optional[float] = None,
    payload_at: Optional[float] = None,
    airframe: Optional[str] = None,
) -> dict[str, Any]:
    """One recorded flight (``quadtune simulate``), every step (dt = sim.dt).

    ``controller``: "pid" (default), "anfis" or "anfis-i" (scaled by the
    config's [scaling]); or ``point``, a (dim,) point of ``space``, flying
    that space's tuned controller ("pso-anfis-i", "pso-pid", "pso-anfis");
    or, with ``tune_dir`` (``--from``: a ``tune`` output), the controller it
    tuned, checked against its results, on its config.toml unless
    ``config`` or ``preset`` names another. ``fis_dir``: the trained ANFIS
    read from a directory (``train-controllers --out``) instead of trained.
    ``payload``, ``payload_at``: relative payload mass and the time it is
    added, s (``--payload``, ``--payload-at``).
    ``scenario``: "OUT:K" or "FILE:K", scenario K of a tune output's
    ``data/ensemble.json`` or of an ensemble.json file.
    ``airframe``: a shipped vehicle or an airframe file over the config
    (``--airframe``).

    Returns float64 columns ``t`` (s), ``x y z`` (m), ``phi theta psi``
    (rad), ``vx vy vz`` (m/s), ``p q r`` (rad/s), ``omega1..omega4``
    (rad/s), ``x_ref y_ref z_ref psi_ref`` and ``x_filt ... psi_filt`` (m,
    rad); ``metrics`` (channel -> overshoot_pct, rise_time_s,
    settling_time_s, itae), ``cost`` (weighted ITAE or the penalty),
    ``status`` ("finished" or "diverged"), ``controller``, ``scenario``.
    """

def tune(
    config: ConfigLike = None,
    out: Union[None, str, "PathLike[str]"] = None,
    *,
    preset: Optional[str] = None,
    device: str = "auto",
    threads: Optional[int] = None,
    adapter: Optional[str] = None,
    log: bool = False,
    particles: Optional[int] = None,
    iterations: Optional[int] = None,
    seed: Optional[int] = None,
    optimizer: Optional[str] = None,
    space: Optional[Sequence[str]] = None,
    ensemble: Optional[int] = None,
    holdout: Optional[int] = None,
    airframe: Optional[str] = None,
    cascade: Optional[str] = None,
    max_time: Optional[float] = None,
    resume: bool = False,
) -> dict[str, Any]:
    """The whole paper (``quadtune tune``) with the CLI's overrides, or a
    firmware cascade's tune when the config (or ``airframe="crazyflie21"``,
    ``"x500"``, ``"iris"``, or ``cascade``) flies one; returns results.json's contents. With ``out``
    the CLI's whole output directory is written (results.json
    byte-identical to the CLI's). ``max_time`` (seconds, needs ``out``):
    ``--max-time``, raising ``OutOfTime`` at the first iteration boundary
    past it; ``resume=True`` continues from ``out``'s checkpoints to the
    identical result."""

def identify(
    log: Union[str, "PathLike[str]"],
    airframe: str,
    *,
    out: Union[None, str, "PathLike[str]"] = None,
    config: ConfigLike = None,
    mass: Optional[float] = None,
    device: str = "cpu",
    adapter: Optional[str] = None,
) -> dict[str, Any]:
    """``quadtune identify``: the airframe's parameters from a flight log
    (a PX4 ULog ``.ulg`` or a CSV in quadtune's schema) around the base
    ``airframe`` (a shipped name or a file); ``config`` is an identify
    config (a path, TOML text with an ``[identify]`` table, or a dict of
    that table's document, e.g. ``{"identify": {"iterations": 60}}``);
    ``mass`` the weighed mass in kg. Returns identify.json's contents; with
    ``out`` writes airframe.toml, ensemble.toml, report.html and
    identify.json there, as the command does. Raises ``ConfigError`` for a
    bad airframe or identify config, ``ValueError`` for a log it refuses
    (too slow, a topic or column missing, too little flight)."""

def synth_log(
    out: Union[str, "PathLike[str]"],
    config: ConfigLike = None,
    *,
    preset: Optional[str] = None,
    airframe: Optional[str] = None,
    seconds: float = 16.0,
    rate: Optional[float] = None,
    state_rate: float = 50.0,
    delay: int = 1,
    clean: bool = False,
) -> int:
    """``quadtune synth-log``: flies the configured vehicle (its ``[truth]``
    factors applied, e.g. ``{"truth": {"mass_scale": 1.2}}``) through an
    exciting flight under its firmware cascade and writes the log to
    ``out`` (``.ulg``: PX4's topics; ``.csv``: quadtune's schema), with
    sensor noise, gyro bias, a ``delay``-sample input delay, jitter and a
    dropout unless ``clean``. Motors and gyro at ``rate`` Hz (default: the
    cascade's fastest loop), states at ``state_rate`` Hz. Returns the motor
    samples written."""

def default_config() -> str:
    """The embedded defaults, commented (``quadtune config``)."""

def to_unit(problem: Problem, x: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
def from_unit(problem: Problem, u: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
def cma_options(problem: Problem, **extra: Any) -> dict[str, Any]: ...
def nevergrad_parametrization(problem: Problem) -> Any: ...
def optuna_distributions(problem: Problem) -> dict[str, Any]: ...
def optuna_points(problem: Problem, trials: Sequence[Any]) -> npt.NDArray[np.float64]: ...
