"""quadtune over Ray: one optimiser iteration's batch fanned out over actors.

- ``RayProblem(n_workers, *, worker_resources=None, **problem_kwargs)``: the
  attributes and ``evaluate`` of ``quadtune.Problem``. The ANFIS are trained
  once, on the driver; each worker is an actor that rebuilds that Problem
  once (its own device) and flies a contiguous share of the rows — or, when
  rows are fewer than workers and scenarios many, a (rows × scenarios)
  block, the driver then aggregating every point's flights with quadtune's
  own aggregation. Shares are put in flight at once and gathered in order:
  the result is bit-identical to one local Problem.
- ``tune(config=None, out=None, *, n_workers, worker_resources=None, **overrides)``:
  ``quadtune.tune`` (the CLI's pipeline) whose every backend batch (each
  PSO iteration, each CMA-ES generation, the validation flights) is split
  by particle over actors: the CLI's results.json byte for byte.
- Scheduling: both wait at most ``start_timeout`` seconds (default
  ``START_TIMEOUT``, 120) for their actors, then raise ``ActorsUnavailable``
  (a ``TimeoutError``) naming what each actor asks for and what the cluster
  has free — an actor Ray cannot place would otherwise wait forever.
- Faults: actors restart (``max_restarts``) and a share whose actor died is
  flown again (``max_task_retries``); flights are deterministic, so the
  call returns the identical result.
- GPUs: Ray hands an actor GPUs through ``CUDA_VISIBLE_DEVICES``, which
  Vulkan ignores. ``gpu_adapter_index`` maps them to a wgpu adapter by PCI
  bus id (never by index or name alone): see its docstring.

Start clusters with ``RAY_AUTH_MODE=token`` on a private network: a Ray
cluster runs whatever a client that reaches its ports sends.
"""

from __future__ import annotations

import os
import subprocess
from typing import Any, Callable, Optional, Sequence

import numpy as np
import ray

from . import ConfigError, Problem, _quadtune

__all__ = ["RayProblem", "tune", "ActorsUnavailable", "START_TIMEOUT", "gpu_adapter_index", "cuda_visible_bus_ids", "normalize_bus_id"]

RESTARTS = 4


# --- GPUs: CUDA_VISIBLE_DEVICES -> PCI bus id -> wgpu adapter ---------------


def normalize_bus_id(bus_id: str) -> tuple:
    """'00000000:3B:00.0' (nvidia-smi) and '0000:3b:00.0' (Vulkan) -> (0, 0x3b, 0, 0)."""
    s = bus_id.strip().lower()
    dom, bus, rest = s.split(":") if s.count(":") == 2 else ("0", *s.split(":"))
    dev, fn = rest.split(".")
    return (int(dom, 16), int(bus, 16), int(dev, 16), int(fn, 16))


def cuda_visible_bus_ids(cuda_visible: Optional[str], smi_rows: Sequence[tuple], cuda_order: Optional[str]) -> list:
    """The PCI bus ids of the GPUs ``CUDA_VISIBLE_DEVICES`` names.

    ``smi_rows``: (index, name, pci.bus_id, uuid) per GPU, as
    ``nvidia-smi --query-gpu=index,name,pci.bus_id,uuid --format=csv,noheader``
    lists them (nvidia-smi's index is PCI order). An entry of
    CUDA_VISIBLE_DEVICES is a UUID (``GPU-…``: matched exactly) or a CUDA
    index. CUDA numbers devices fastest first unless
    ``CUDA_DEVICE_ORDER=PCI_BUS_ID``, so an index is PCI order only then —
    or when every GPU is the same model (ties keep PCI order); otherwise
    the mapping is refused rather than guessed.
    """
    if cuda_visible is None or cuda_visible.strip() == "":
        return []
    rows = sorted(smi_rows, key=lambda r: normalize_bus_id(r[2]))
    out = []
    for entry in (e.strip() for e in cuda_visible.split(",")):
        if entry.startswith("GPU-") or entry.startswith("MIG-"):
            match = [r for r in rows if r[3].strip() == entry]
            if not match:
                raise ValueError(f"CUDA_VISIBLE_DEVICES names {entry}, which nvidia-smi does not list")
            out.append(match[0][2])
            continue
        i = int(entry)
        same_model = len({r[1].strip() for r in rows}) <= 1
        if cuda_order != "PCI_BUS_ID" and not same_model:
            raise ValueError(
                "CUDA_VISIBLE_DEVICES holds CUDA indices, and with GPUs of different models CUDA numbers them "
                "fastest first: set CUDA_DEVICE_ORDER=PCI_BUS_ID (e.g. in the actors' runtime_env) or use UUIDs"
            )
        if not 0 <= i < len(rows):
            raise ValueError(f"CUDA_VISIBLE_DEVICES index {i} is not one of the {len(rows)} GPUs")
        out.append(rows[i][2])
    return out


def gpu_adapter_index(bus_id: str, adapters: Sequence[dict]) -> int:
    """The index (``quadtune adapters``' order) of the wgpu adapter on the
    GPU at ``bus_id``, preferring Vulkan (the exact kernel's path) when the
    GPU is listed by several APIs. No adapter with that bus id: ValueError."""
    want = normalize_bus_id(bus_id)
    hits = [a for a in adapters if a.get("pci_bus_id") and normalize_bus_id(a["pci_bus_id"]) == want]
    if not hits:
        raise ValueError(f"no wgpu adapter on PCI bus {bus_id} (adapters: {[(a['name'], a['pci_bus_id']) for a in adapters]})")
    hits.sort(key=lambda a: (a["backend"].lower() != "vulkan", a["index"]))
    return hits[0]["index"]


def _smi_rows() -> list:
    out = subprocess.run(
        ["nvidia-smi", "--query-gpu=index,name,pci.bus_id,uuid", "--format=csv,noheader"],
        capture_output=True, text=True, check=True).stdout
    return [tuple(c.strip() for c in line.split(",")) for line in out.strip().splitlines()]


def _worker_adapter_index(device: str) -> Optional[int]:
    """The adapter of the GPU Ray gave this actor; None without one."""
    if device == "cpu" or not ray.get_gpu_ids():
        return None
    bus = cuda_visible_bus_ids(os.environ.get("CUDA_VISIBLE_DEVICES"), _smi_rows(), os.environ.get("CUDA_DEVICE_ORDER"))
    if not bus:
        return None
    return gpu_adapter_index(bus[0], _quadtune._adapters())


# --- Actors -----------------------------------------------------------------


def _failure(e: BaseException) -> tuple:
    kind = "config" if isinstance(e, ConfigError) else "value" if isinstance(e, ValueError) else "runtime"
    return (kind, str(e))


def _raise(err: Optional[tuple]):
    if err is None:
        return
    kind, msg = err
    raise {"config": ConfigError, "value": ValueError}.get(kind, RuntimeError)(msg)


@ray.remote(max_restarts=RESTARTS, max_task_retries=RESTARTS)
class _ProblemWorker:
    """Holds one Problem (rebuilt from the driver's spec) and its device."""

    def __init__(self, spec: str, device: str, threads: Optional[int]):
        self.error, self.p = None, None
        try:
            self.p = _quadtune._rebuild_problem(spec, device=device, threads=threads,
                                                adapter_index=_worker_adapter_index(device))
        except Exception as e:  # reported by info(): a config error is not a hang
            self.error = _failure(e)

    def info(self) -> dict:
        return {"pid": os.getpid(), "device": self.p.device if self.p else None, "error": self.error}

    def fly(self, X: np.ndarray, start: int, stop: int):
        return self.p._fly_block(X, start, stop)


@ray.remote(max_restarts=RESTARTS, max_task_retries=RESTARTS)
class _BackendWorker:
    """Holds one bare backend: flies encoded shares of any batch."""

    def __init__(self, device: str, threads: Optional[int]):
        self.error, self.b = None, None
        try:
            self.b = _quadtune.Backend(device, threads, None, _worker_adapter_index(device))
        except Exception as e:
            self.error = _failure(e)

    def info(self) -> dict:
        return {"pid": os.getpid(), "device": self.b.device if self.b else None, "error": self.error}

    def fly(self, scenarios: bytes, gains: bytes, controllers: bytes, full: bool) -> bytes:
        return self.b.fly(scenarios, gains, controllers, full)


#: How long, by default, RayProblem and tune wait for their actors to start.
START_TIMEOUT = 120.0


class ActorsUnavailable(TimeoutError):
    """Ray could not start the actors asked for within ``start_timeout``: the
    message names what each asks for and what the cluster has free."""


def _resources(d: dict, keys=None) -> str:
    """"CPU 2, GPU 1": Ray's resources without its per-node and memory
    entries; with `keys`, those (Ray leaves out what is all taken: 0)."""
    if keys is None:
        keys = sorted(k for k in d if not k.startswith("node:") and k not in ("memory", "object_store_memory"))
    return ", ".join(f"{k} {d.get(k, 0):g}" for k in keys) or "nothing"


def _asked(opts: dict) -> dict:
    """What one actor with Ray options `opts` asks for."""
    asked = {"CPU": opts.get("num_cpus", 1)}
    if opts.get("num_gpus"):
        asked["GPU"] = opts["num_gpus"]
    asked.update(opts.get("resources") or {})
    return asked


def _start(actor_cls, n_workers: int, worker_resources: Optional[dict], start_timeout: float, *args) -> tuple:
    if n_workers < 1:
        raise ValueError(f"n_workers must be at least 1, not {n_workers}")
    if not (start_timeout > 0):
        raise ValueError(f"start_timeout must be a positive number of seconds, not {start_timeout}")
    opts = dict(worker_resources or {})
    opts.setdefault("num_cpus", 1)
    workers = [actor_cls.options(**opts).remote(*args) for _ in range(n_workers)]
    refs = [w.info.remote() for w in workers]
    # An actor Ray cannot place waits forever: wait a bounded time, then
    # say what was asked for and what is free.
    ready, pending = ray.wait(refs, num_returns=len(refs), timeout=start_timeout)
    if pending:
        free, total = ray.available_resources(), ray.cluster_resources()
        for w in workers:
            ray.kill(w)
        asked = _asked(opts)
        shown = sorted(set(asked) | {k for k in total if k in ("CPU", "GPU")})
        raise ActorsUnavailable(
            f"{len(pending)} of {n_workers} Ray actors did not start within {start_timeout:g} s: "
            f"each asks for {_resources(asked)}; the cluster has {_resources(free, shown)} free "
            f"of {_resources(total, shown)} (fewer n_workers, smaller worker_resources, or a larger cluster)")
    infos = ray.get(refs)
    for info in infos:
        if info["error"] is not None:
            for w in workers:
                ray.kill(w)
            _raise(info["error"])
    return workers, infos


# --- RayProblem -------------------------------------------------------------


def _blocks(n: int, s: int, w: int) -> list:
    """(row slice, scenario slice) blocks for n rows × s scenarios over w
    workers: contiguous row shards, and when rows are fewer than workers,
    each row group's scenarios split too."""
    row_groups = max(1, min(n, w))
    scen_groups = max(1, min(s, w // row_groups)) if n < w else 1
    rows = np.array_split(np.arange(n), row_groups)
    scens = np.array_split(np.arange(s), scen_groups)
    return [(slice(r[0], r[-1] + 1), slice(c[0], c[-1] + 1)) for r in rows if len(r) for c in scens if len(c)]


class RayProblem:
    """``quadtune.Problem``'s interface with every batch split over Ray actors.

    ``problem_kwargs`` are Problem's (config, preset, space, device, threads,
    adapter, ensemble, holdout, scenarios, aggregate, fis_dir); ``device``
    and ``threads`` apply on the workers. ``worker_resources`` are the
    actors' Ray options (``{"num_gpus": 1}``, ``{"num_cpus": 4}``; default
    one CPU each). Actors not started within ``start_timeout`` seconds raise
    ``ActorsUnavailable`` naming what they ask for and what is free. Call
    ``ray.init(...)`` first.
    """

    def __init__(self, n_workers: int, *, worker_resources: Optional[dict] = None,
                 start_timeout: float = START_TIMEOUT, **problem_kwargs: Any):
        device = problem_kwargs.pop("device", "auto")
        threads = problem_kwargs.pop("threads", None)
        # Trained and checked once, here: a bad config raises on the driver.
        self._local = Problem(device="cpu", threads=1, **problem_kwargs)
        try:
            self._workers, infos = _start(_ProblemWorker, n_workers, worker_resources, start_timeout,
                                          self._local._spec(), device, threads)
        except BaseException:
            self._local.close()
            raise
        self.worker_devices = [i["device"] for i in infos]
        self.worker_pids = [i["pid"] for i in infos]

    def __getattr__(self, name):
        if name in ("dim", "names", "lower", "upper", "x0", "inert", "n_scenarios", "scenario_names",
                    "space", "aggregate", "config"):
            return getattr(self._local, name)
        raise AttributeError(name)

    @property
    def device(self) -> str:
        return f"ray ({len(self._workers)} workers: {', '.join(sorted(set(self.worker_devices)))})"

    def _fly(self, X, clip: bool):
        single = np.ndim(X) == 1
        X = self._local._check(X, clip=clip)  # errors name the row of the whole X
        n, s = len(X), self.n_scenarios
        cost = np.empty((n, s))
        div = np.empty((n, s), dtype=bool)
        steps = np.empty((n, s), dtype=np.uint32)
        if n:
            blocks = _blocks(n, s, len(self._workers))
            refs = [self._workers[k % len(self._workers)].fly.remote(X[r], c.start, c.stop)
                    for k, (r, c) in enumerate(blocks)]
            for (r, c), (bc, bd, bs) in zip(blocks, ray.get(refs)):
                cost[r, c], div[r, c], steps[r, c] = bc, bd, bs
        return single, cost, div, steps

    def evaluate(self, X, *, per_scenario: bool = False, diverged: Optional[float] = None, clip: bool = False):
        single, cost, div, _ = self._fly(X, clip)
        if per_scenario:
            out = cost if diverged is None else np.where(div, diverged, cost)
            return out[0] if single else out
        agg = _quadtune._aggregate(self.aggregate, cost, div, diverged)
        return float(agg[0]) if single else agg

    def evaluate_status(self, X, *, diverged: Optional[float] = None, clip: bool = False) -> dict:
        _, cost, div, steps = self._fly(X, clip)
        flight = cost if diverged is None else np.where(div, diverged, cost)
        return {"cost": _quadtune._aggregate(self.aggregate, cost, div, diverged),
                "flight_cost": flight, "diverged": div, "steps_flown": steps}

    def close(self):
        for w in self._workers:
            ray.kill(w)
        self._workers = []
        self._local.close()

    def __enter__(self):
        return self

    def __exit__(self, *args):
        self.close()
        return False


# --- tune -------------------------------------------------------------------


class _FanOut:
    """Splits an encoded batch by particle over the actors, in order."""

    def __init__(self, workers: list):
        self.workers = workers
        self.gain_bytes, self.ctl_bytes = _quadtune._record_sizes()

    def __call__(self, scenarios: bytes, gains: bytes, controllers: bytes, full: bool) -> bytes:
        n = len(gains) // self.gain_bytes
        parts = np.array_split(np.arange(n), min(n, len(self.workers)) or 1)
        refs = []
        for k, p in enumerate(p for p in parts if len(p)):
            a, b = int(p[0]), int(p[-1]) + 1
            g = gains[a * self.gain_bytes:b * self.gain_bytes]
            c = controllers[a * self.ctl_bytes:b * self.ctl_bytes] if controllers else b""
            refs.append(self.workers[k].fly.remote(scenarios, g, c, full))
        return b"".join(ray.get(refs))


def tune(config=None, out=None, *, n_workers: int, worker_resources: Optional[dict] = None,
         device: str = "auto", threads: Optional[int] = None, start_timeout: float = START_TIMEOUT,
         **overrides: Any) -> dict:
    """``quadtune.tune`` with every backend batch split by particle over
    ``n_workers`` actors; returns (and with ``out`` writes) the CLI's results.
    Actors not started within ``start_timeout`` seconds raise
    ``ActorsUnavailable``."""
    workers, infos = _start(_BackendWorker, n_workers, worker_resources, start_timeout, device, threads)
    try:
        name = f"ray ({n_workers} workers: {', '.join(sorted({i['device'] for i in infos}))})"
        return _quadtune.tune(config, out, _fan_out=_FanOut(workers), _backend_name=name, **overrides)
    finally:
        for w in workers:
            ray.kill(w)
