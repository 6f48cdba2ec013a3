"""Monte Carlo campaigns: reproducible dispersions over the mission runner.

A campaign runs one scenario ``runs`` times, each time with the truth
dispersed by the scenario's ``[[dispersion]]`` tables, and collects one row
per run (``run_id``, ``seed``, ``status``, ``error``, ``attempts``, the sampled
dispersion values, and every ``summary.json`` metric) in a Parquet dataset
``OUT/runs/``::

    [[dispersion]]
    path = "spacecraft.body[0].inertia_kg_m2"   # a key path into the scenario
    kind = "scale_normal"                       # value * (1 + sigma z), element-wise
    sigma = 0.05
    symmetric = true                            # one draw per (i, j) = (j, i) pair

Kinds (parameters may be scalars or arrays of the value's shape):

* ``normal``: ``mean + sigma z`` (``mean`` defaults to the nominal value);
* ``offset_normal``: ``nominal + mean + sigma z`` (``mean`` defaults to 0);
* ``scale_normal``: ``nominal * (mean + sigma z)`` (``mean`` defaults to 1);
* ``uniform``: uniform on ``[low, high)``; ``offset_uniform``: ``nominal + U[low, high)``;
* ``integer``: an integer uniform on ``[low, high]`` (inclusive), e.g. a seed;
* ``choice``: one of ``values`` (optionally ``weights``), taken whole.

Numeric kinds act element-wise on arrays (``elementwise = false``: one draw
for the whole array); ``symmetric = true`` keeps a square matrix symmetric.
A datetime (``mission.epoch``, a TOML datetime or an ISO 8601 string) takes
``offset_normal``/``offset_uniform`` in seconds, or ``choice``. A key missing
from the scenario (its parent table must exist) may be dispersed when the
table gives its ``nominal`` value. Unknown paths, unknown fields and invalid
distributions raise :class:`heliotrope.ConfigError` naming
``dispersion[i].field``.

Reproducibility: run ``i``'s seed is ``run_seed(campaign_seed, i)``, a pure
function (numpy ``SeedSequence(campaign_seed, spawn_key=(i,))``); each
dispersion draws from its own stream of that seed, keyed by its path (so
adding a dispersion does not change the others' draws). Results therefore
do not depend on the executor, the worker count or the order of completion.
The run seed is also passed to the runner (``seed=``) for its noise.

Executors (one small interface, :class:`Executor`): :class:`LocalExecutor`
(a pool of worker processes, the default, one per core),
:class:`DaskExecutor` (an existing ``dask.distributed`` scheduler, a
scheduler file, or ``local:N`` for a loopback ``LocalCluster``) and
:class:`InlineExecutor` (in the calling process, for debugging). Workers run
single-threaded native code (``RAYON_NUM_THREADS=1`` and friends).

A run that raises, or whose worker process dies, is retried once and then
recorded with ``status = "failed"`` and its error; it never aborts the
campaign. Rows are written as runs finish, one Parquet file per batch,
atomically (temporary file + rename), so a killed campaign resumed with
``resume=True`` recomputes nothing that was saved and duplicates nothing.

The runner is ``heliotrope.mission:run_summary(scenario, *, hours, seed) ->
dict`` by default; ``runner=`` takes another module-level function or its
dotted path ``"package.module:function"`` (it must import in the workers).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import datetime as _dt
import hashlib
import importlib
import json
import math
import os
import re
import signal
import time
import traceback
import uuid
import zlib
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_RUNNER", "SUMMARY_KEYS", "KEY_METRICS", "Dispersion", "Executor", "LocalExecutor",
    "DaskExecutor", "InlineExecutor", "CampaignProgress", "make_executor", "parse_dispersions",
    "run_seed", "sample_run", "apply_sample", "run_campaign", "read_results", "replay_case",
    "campaign_stats", "write_report", "load_scenario",
]

DEFAULT_RUNNER = "heliotrope.mission:run_summary"

#: The metric keys of ``summary.json``; every one is a column of the results (float64).
SUMMARY_KEYS = (
    "pointing_error_2sigma_deg", "pointing_error_max_deg", "array_sun_angle_mean_deg",
    "power_coefficient_mean_sunlit", "energy_generated_wh", "dod_max", "dod_min", "payload_duty_cycle",
    "slew_count", "max_body_rate_deg_s", "max_slew_rate_deg_s", "attitude_knowledge_error_2sigma_deg",
    "estimator_3sigma_containment", "array_steps", "wheel_momentum_max_nms", "sim_duration_s", "wall_time_s",
)

#: Metrics plotted and tabulated by the report, with the direction that is worse.
KEY_METRICS = {
    "pointing_error_2sigma_deg": "high",
    "pointing_error_max_deg": "high",
    "attitude_knowledge_error_2sigma_deg": "high",
    "estimator_3sigma_containment": "low",
    "array_sun_angle_mean_deg": "high",
    "power_coefficient_mean_sunlit": "low",
    "energy_generated_wh": "low",
    "dod_max": "high",
    "payload_duty_cycle": "low",
    "max_body_rate_deg_s": "high",
    "wheel_momentum_max_nms": "high",
}
_WORSE = {**KEY_METRICS, "dod_min": "high", "max_slew_rate_deg_s": "high", "slew_count": "low",
          "array_steps": "high", "wall_time_s": "high"}

#: Environment of worker processes: native code single-threaded (one run per core).
SINGLE_THREAD_ENV = {
    "RAYON_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1", "VECLIB_MAXIMUM_THREADS": "1",
}

MAX_ATTEMPTS = 2            # a failed run is retried once
_BASE_COLUMNS = ("run_id", "seed", "status", "error", "attempts")
_ERROR_MAX_CHARS = 4000


# --------------------------------------------------------------------------------------------
# Errors


def _config_error(problems: list[tuple[str, str]]) -> Exception:
    """A ``heliotrope.ConfigError`` listing ``problems`` (same form as the Rust readers')."""
    from heliotrope import ConfigError

    n = len(problems)
    msg = f"{n} problem{'' if n == 1 else 's'} in configuration:" + "".join(f"\n  {p}: {m}" for p, m in problems)
    err = ConfigError(msg)
    err.problems = list(problems)
    return err


class CampaignMismatch(ValueError):
    """``resume`` was asked for an output directory holding a different campaign."""


# --------------------------------------------------------------------------------------------
# Paths into the scenario

_PATH_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_\-]*(\[\d+\])*)*")
_TOKEN_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)|\[(\d+)\]")


def parse_path(path: str) -> tuple[str | int, ...]:
    """``"spacecraft.body[0].inertia_kg_m2"`` -> ``("spacecraft", "body", 0, "inertia_kg_m2")``."""
    if not isinstance(path, str) or not _PATH_RE.fullmatch(path):
        raise ValueError(f"not a key path like 'hw.gyro.bias_deg_h' or 'spacecraft.body[0].mass_kg': {path!r}")
    return tuple(m.group(1) if m.group(1) is not None else int(m.group(2)) for m in _TOKEN_RE.finditer(path))


def _fmt_keys(keys: tuple) -> str:
    out = ""
    for k in keys:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else k)
    return out


_MISSING = object()


def _resolve(doc: Any, keys: tuple) -> tuple[Any, str | None]:
    """The value at ``keys`` (``_MISSING`` when only the last key is absent from an existing table),
    or an error message."""
    node = doc
    for depth, k in enumerate(keys):
        where = _fmt_keys(keys[:depth]) or "the scenario"
        last = depth == len(keys) - 1
        if isinstance(k, int):
            if not isinstance(node, list):
                return None, f"{where} is not an array (cannot take [{k}])"
            if k >= len(node):
                return None, f"{where} has {len(node)} entries, no [{k}]"
            node = node[k]
        else:
            if not isinstance(node, Mapping):
                return None, f"{where} is not a table (cannot take .{k})"
            if k not in node:
                if last:
                    return _MISSING, None
                have = ", ".join(sorted(map(str, node))) or "nothing"
                return None, f"no key '{k}' in {where} (it has: {have})"
            node = node[k]
    return node, None


def _set(doc: Any, keys: tuple, value: Any) -> None:
    node = doc
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value


# --------------------------------------------------------------------------------------------
# Dispersions

_NUMERIC_KINDS = {"normal", "offset_normal", "scale_normal", "uniform", "offset_uniform"}
_KIND_FIELDS = {
    "normal": ({"sigma"}, {"mean"}),
    "offset_normal": ({"sigma"}, {"mean"}),
    "scale_normal": ({"sigma"}, {"mean"}),
    "uniform": ({"low", "high"}, set()),
    "offset_uniform": ({"low", "high"}, set()),
    "integer": ({"low", "high"}, set()),
    "choice": ({"values"}, {"weights"}),
}
_COMMON_FIELDS = {"path", "kind", "nominal", "elementwise", "symmetric", "note"}


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _numeric_shape(x: Any) -> tuple[int, ...] | None:
    """Shape of a number or a rectangular nested list of numbers, else None."""
    if _is_number(x):
        return ()
    if isinstance(x, (list, tuple)) and x:
        shapes = {_numeric_shape(e) for e in x}
        if len(shapes) == 1 and None not in shapes:
            return (len(x), *shapes.pop())
    return None


def _as_datetime(x: Any) -> _dt.datetime | None:
    if isinstance(x, _dt.datetime):
        return x
    if isinstance(x, str):
        try:
            return _dt.datetime.fromisoformat(x)
        except ValueError:
            return None
    return None


@dataclasses.dataclass(frozen=True)
class Dispersion:
    """One ``[[dispersion]]`` table, checked against the scenario."""

    index: int
    path: str
    keys: tuple
    kind: str
    nominal: Any
    params: Mapping[str, Any]
    elementwise: bool = True
    symmetric: bool = False

    @property
    def stream(self) -> int:
        """The key of this dispersion's random stream within a run's seed."""
        return zlib.crc32(self.path.encode())

    def sample(self, seed: int) -> Any:
        """The dispersed value for a run with this seed (a plain Python value like the nominal)."""
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(self.stream,))))
        p = self.params
        if self.kind == "choice":
            values = p["values"]
            return copy.deepcopy(values[int(rng.choice(len(values), p=p.get("weights")))])
        if self.kind == "integer":
            return int(rng.integers(p["low"], p["high"], endpoint=True))
        nominal_dt = _as_datetime(self.nominal) if not _is_number(self.nominal) else None
        if nominal_dt is not None:
            x0, shape = 0.0, ()
        else:
            x0 = np.asarray(self.nominal, dtype=float)
            shape = x0.shape
        draw_shape = shape if self.elementwise else ()
        if self.kind in ("normal", "offset_normal", "scale_normal"):
            u = rng.standard_normal(draw_shape)
        else:
            u = rng.random(draw_shape)
        if self.symmetric and self.elementwise:
            u = np.triu(u) + np.triu(u, 1).T
        u = np.broadcast_to(u, shape) if shape else u
        if self.kind == "normal":
            x = np.asarray(p.get("mean", x0), float) + p["sigma"] * u
        elif self.kind == "offset_normal":
            x = x0 + p.get("mean", 0.0) + p["sigma"] * u
        elif self.kind == "scale_normal":
            x = x0 * (p.get("mean", 1.0) + p["sigma"] * u)
        elif self.kind == "uniform":
            x = p["low"] + (p["high"] - p["low"]) * u
        else:  # offset_uniform
            x = x0 + p["low"] + (p["high"] - p["low"]) * u
        if nominal_dt is not None:
            t = nominal_dt + _dt.timedelta(seconds=float(x))
            if isinstance(self.nominal, str):
                s = t.isoformat()
                return s[:-6] + "Z" if self.nominal.endswith("Z") and s.endswith("+00:00") else s
            return t
        return np.asarray(x, float).tolist()


def _check_param(name: str, value: Any, shape: tuple[int, ...], where: str, problems: list, *,
                 nonneg: bool = False) -> np.ndarray | None:
    vshape = _numeric_shape(value)
    if vshape is None:
        problems.append((where, f"{name} must be a number or an array of numbers"))
        return None
    arr = np.asarray(value, dtype=float)
    try:
        np.broadcast_shapes(arr.shape, shape)
        if len(arr.shape) > len(shape) or np.broadcast_shapes(arr.shape, shape) != shape:
            raise ValueError
    except ValueError:
        problems.append((where, f"{name} has shape {list(arr.shape)}, the value has shape {list(shape)}"))
        return None
    if not np.all(np.isfinite(arr)):
        problems.append((where, f"{name} must be finite"))
        return None
    if nonneg and np.any(arr < 0):
        problems.append((where, f"{name} must be >= 0"))
        return None
    return arr


def parse_dispersions(scenario: Mapping[str, Any]) -> list[Dispersion]:
    """The scenario's ``[[dispersion]]`` tables, checked; raises ``ConfigError`` listing every problem."""
    raw = scenario.get("dispersion", [])
    if isinstance(raw, Mapping):
        raw = [raw]
    if not isinstance(raw, list):
        raise _config_error([("dispersion", "expected an array of tables ([[dispersion]])")])
    problems: list[tuple[str, str]] = []
    out: list[Dispersion] = []
    seen: dict[tuple, int] = {}
    for i, spec in enumerate(raw):
        at = f"dispersion[{i}]"
        if not isinstance(spec, Mapping):
            problems.append((at, "expected a table"))
            continue
        n_before = len(problems)
        path = spec.get("path")
        kind = spec.get("kind")
        keys: tuple | None = None
        nominal: Any = None
        if path is None:
            problems.append((f"{at}.path", "missing (a key path such as 'hw.gyro.bias_deg_h')"))
        else:
            try:
                keys = parse_path(path)
            except ValueError as e:
                problems.append((f"{at}.path", str(e)))
        if keys is not None:
            value, err = _resolve(scenario, keys)
            if keys[0] == "dispersion":
                problems.append((f"{at}.path", "cannot disperse the dispersions"))
                keys = None
            elif err:
                problems.append((f"{at}.path", f"unknown path '{path}': {err}"))
                keys = None
            elif value is _MISSING:
                if "nominal" not in spec:
                    problems.append((f"{at}.path", f"unknown path '{path}': the scenario has no "
                                     f"'{keys[-1]}' there (give `nominal` to disperse a default value)"))
                    keys = None
                else:
                    nominal = spec["nominal"]
            else:
                nominal = value
            if keys is not None:
                for other, j in seen.items():
                    n = min(len(other), len(keys))
                    if other[:n] == keys[:n]:
                        problems.append((f"{at}.path", f"'{path}' overlaps dispersion[{j}].path "
                                         f"'{_fmt_keys(other)}'"))
                        keys = None
                        break
            if keys is not None:
                seen[keys] = i
        if kind not in _KIND_FIELDS:
            problems.append((f"{at}.kind", f"unknown kind {kind!r} (expected one of "
                             f"{', '.join(sorted(_KIND_FIELDS))})" if kind is not None else
                             f"missing (one of {', '.join(sorted(_KIND_FIELDS))})"))
            kind = None
        else:
            required, optional = _KIND_FIELDS[kind]
            for f in sorted(set(spec) - _COMMON_FIELDS - required - optional):
                problems.append((f"{at}.{f}", f"unknown field for kind '{kind}' (it takes "
                                 f"{', '.join(sorted(required | optional))})"))
            for f in sorted(required - set(spec)):
                problems.append((f"{at}.{f}", f"missing (kind '{kind}' needs {', '.join(sorted(required))})"))
        flags = {}
        for flag, default in (("elementwise", True), ("symmetric", False)):
            v = spec.get(flag, default)
            if not isinstance(v, bool):
                problems.append((f"{at}.{flag}", "must be true or false"))
            flags[flag] = v is True
        if kind is None or keys is None or len(problems) > n_before:
            continue
        params: dict[str, Any] = {}
        if kind == "choice":
            values = spec["values"]
            if not isinstance(values, list) or not values:
                problems.append((f"{at}.values", "must be a non-empty array"))
            else:
                params["values"] = values
            if "weights" in spec:
                w = spec["weights"]
                if (_numeric_shape(w) is None or np.ndim(w) != 1 or not isinstance(values, list)
                        or len(w) != len(values)):
                    problems.append((f"{at}.weights", "must be an array of numbers, one per value"))
                elif not np.all(np.isfinite(w)) or np.any(np.asarray(w, float) < 0) or sum(w) <= 0:
                    problems.append((f"{at}.weights", "must be finite, >= 0, with a positive sum"))
                else:
                    params["weights"] = (np.asarray(w, float) / float(np.sum(w))).tolist()
        elif kind == "integer":
            lo, hi = spec["low"], spec["high"]
            for name, v in (("low", lo), ("high", hi)):
                if not isinstance(v, int) or isinstance(v, bool):
                    problems.append((f"{at}.{name}", "must be an integer"))
            if isinstance(lo, int) and isinstance(hi, int) and not isinstance(lo, bool) and lo > hi:
                problems.append((f"{at}.high", f"must be >= low ({lo})"))
            params.update(low=lo, high=hi)
        else:
            dt = _as_datetime(nominal) if not _is_number(nominal) else None
            if dt is not None:
                shape: tuple[int, ...] | None = ()
                if kind not in ("offset_normal", "offset_uniform"):
                    problems.append((f"{at}.kind", f"'{path}' is a datetime: use offset_normal or "
                                     "offset_uniform (seconds), or choice"))
            else:
                shape = _numeric_shape(nominal)
                if shape is None:
                    problems.append((f"{at}.path", f"'{path}' is {type(nominal).__name__} {nominal!r}, not a "
                                     f"number or an array of numbers: kind '{kind}' needs one (use choice)"))
            if shape is not None and len(problems) == n_before:
                if flags["symmetric"] and (len(shape) != 2 or shape[0] != shape[1]):
                    problems.append((f"{at}.symmetric", f"needs a square matrix, '{path}' has shape {list(shape)}"))
                if "sigma" in spec:
                    params["sigma"] = _check_param("sigma", spec["sigma"], shape, f"{at}.sigma", problems,
                                                   nonneg=True)
                if "mean" in spec:
                    params["mean"] = _check_param("mean", spec["mean"], shape, f"{at}.mean", problems)
                if "low" in spec:
                    params["low"] = _check_param("low", spec["low"], shape, f"{at}.low", problems)
                    params["high"] = _check_param("high", spec["high"], shape, f"{at}.high", problems)
                    if params["low"] is not None and params["high"] is not None and np.any(
                            params["low"] > params["high"]):
                        problems.append((f"{at}.high", "must be >= low"))
        if len(problems) == n_before:
            out.append(Dispersion(index=i, path=path, keys=keys, kind=kind, nominal=copy.deepcopy(nominal),
                                  params=params, elementwise=flags["elementwise"], symmetric=flags["symmetric"]))
    if problems:
        raise _config_error(problems)
    return out


def run_seed(campaign_seed: int, run_id: int) -> int:
    """Run ``run_id``'s seed: a pure function of (campaign seed, run id), in [0, 2**63)."""
    if int(campaign_seed) < 0 or int(run_id) < 0:
        raise ValueError("campaign seed and run id must be >= 0")
    ss = np.random.SeedSequence(int(campaign_seed), spawn_key=(int(run_id),))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


def sample_run(dispersions: Iterable[Dispersion], seed: int) -> dict[str, Any]:
    """Every dispersed value ``{path: value}`` of the run with this seed."""
    return {d.path: d.sample(seed) for d in dispersions}


def apply_sample(scenario: Mapping[str, Any], sample: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``scenario`` (without its ``dispersion`` tables) with the sampled values set.

    Truth is dispersed; the flight software keeps its nominal model: unless the
    scenario gives its own ``fsw_spacecraft``, the undispersed ``spacecraft``
    is copied there first (disperse ``fsw_spacecraft.*`` paths to change it).
    """
    out = copy.deepcopy({k: v for k, v in scenario.items() if k != "dispersion"})
    if "spacecraft" in out and "fsw_spacecraft" not in out:
        out["fsw_spacecraft"] = copy.deepcopy(out["spacecraft"])
    for path, value in sample.items():
        _set(out, parse_path(path), copy.deepcopy(value))
    return out


def _flatten(path: str, value: Any, out: dict[str, Any]) -> None:
    """The sampled value as scalar columns: ``path``, or ``path[i]``/``path[i][j]`` for arrays."""
    if isinstance(value, list) and _numeric_shape(value) is not None:
        for i, v in enumerate(value):
            _flatten(f"{path}[{i}]", v, out)
    elif isinstance(value, (_dt.datetime, _dt.date, _dt.time)):
        out[path] = value.isoformat()
    elif isinstance(value, (list, dict)):
        out[path] = json.dumps(value, sort_keys=True, default=str)
    else:
        out[path] = value


# --------------------------------------------------------------------------------------------
# Units of work


@dataclasses.dataclass(frozen=True)
class Job:
    """What every run of a campaign shares (shipped to the workers with each batch)."""

    runner: str
    scenario: Mapping[str, Any]
    hours: float | None


@dataclasses.dataclass(frozen=True)
class Task:
    run_id: int
    seed: int
    attempt: int                     # 0 for the first try
    sample: Mapping[str, Any]


@dataclasses.dataclass(frozen=True)
class Outcome:
    run_id: int
    attempt: int
    ok: bool
    metrics: Mapping[str, Any] | None = None
    error: str | None = None
    wall_s: float = 0.0              # time inside the runner


_RUNNERS: dict[str, Callable] = {}


def _resolve_runner(path: str) -> Callable:
    fn = _RUNNERS.get(path)
    if fn is None:
        mod, sep, attr = path.partition(":")
        if not sep:
            mod, _, attr = path.rpartition(".")
        obj: Any = importlib.import_module(mod)
        for part in attr.split("."):
            obj = getattr(obj, part)
        if not callable(obj):
            raise TypeError(f"runner {path!r} is not callable")
        fn = _RUNNERS[path] = obj
    return fn


def _runner_path(runner: str | Callable) -> str:
    if isinstance(runner, str):
        return runner
    path = f"{runner.__module__}:{runner.__qualname__}"
    try:
        ok = _resolve_runner(path) is runner
    except Exception:  # noqa: BLE001
        ok = False
    if not ok:
        raise ValueError(f"runner {runner!r} must be a module-level function (importable as {path!r}) "
                         "so that worker processes can load it")
    return path


def _describe_exception(e: BaseException) -> str:
    text = f"{type(e).__name__}: {e}"
    tb = traceback.extract_tb(e.__traceback__)
    if tb:
        f = tb[-1]
        text += f" (at {Path(f.filename).name}:{f.lineno} in {f.name})"
    return text[:_ERROR_MAX_CHARS]


def _single_threaded() -> None:
    os.environ.update(SINGLE_THREAD_ENV)


def _run_task(job: Job, task: Task) -> Outcome:
    """One attempt of one run, in a worker. Exceptions become failed outcomes."""
    try:
        scenario = apply_sample(job.scenario, task.sample)
        runner = _resolve_runner(job.runner)
        t0 = time.perf_counter()
        metrics = runner(scenario, hours=job.hours, seed=task.seed)
        wall = time.perf_counter() - t0
        if not isinstance(metrics, Mapping) or not all(isinstance(k, str) for k in metrics):
            raise TypeError(f"runner returned {type(metrics).__name__}, expected a dict of metrics")
        return Outcome(task.run_id, task.attempt, True, metrics=dict(metrics), wall_s=wall)
    except Exception as e:  # noqa: BLE001 -- any failure of a run is recorded, never raised
        return Outcome(task.run_id, task.attempt, False, error=_describe_exception(e))


def _run_batch(job: Job, batch: list[Task]) -> list[Outcome]:
    """A batch of runs in a Dask worker."""
    _single_threaded()
    return [_run_task(job, t) for t in batch]


# --------------------------------------------------------------------------------------------
# Executors


class Executor(ABC):
    """Runs batches of tasks; every submitted task yields exactly one :class:`Outcome`.

    ``open`` starts or connects (idempotent), ``submit`` queues a batch,
    ``wait`` blocks up to ``timeout`` seconds and returns the outcomes that
    finished (possibly none), ``in_flight`` counts the batches not yet fully
    reported, ``close`` releases what ``open`` acquired. Executors are
    context managers.
    """

    workers: int = 1

    @property
    def max_in_flight(self) -> int:
        """How many batches the campaign keeps submitted (default: two per worker)."""
        return 2 * max(1, self.workers)

    #: Most runs per submitted batch (None: the campaign's batch size).
    max_batch: int | None = None

    @property
    def is_open(self) -> bool:
        """Whether ``open`` holds resources (processes, a client) that ``close`` would release."""
        return False

    @abstractmethod
    def open(self) -> None: ...

    @abstractmethod
    def submit(self, job: Job, batch: list[Task]) -> None: ...

    @abstractmethod
    def wait(self, timeout: float | None) -> list[Outcome]: ...

    @abstractmethod
    def in_flight(self) -> int: ...

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Executor:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineExecutor(Executor):
    """Runs each batch in the calling process (debugging; a run that kills its process kills the campaign)."""

    workers = 1

    def __init__(self) -> None:
        self._queue: deque[tuple[Job, list[Task]]] = deque()

    def open(self) -> None:
        pass

    def submit(self, job: Job, batch: list[Task]) -> None:
        self._queue.append((job, batch))

    def wait(self, timeout: float | None) -> list[Outcome]:
        if not self._queue:
            return []
        job, batch = self._queue.popleft()
        return [_run_task(job, t) for t in batch]

    def in_flight(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        self._queue.clear()


def _local_worker_entry(fd: int) -> None:  # pragma: no cover - runs in the worker processes
    """Main loop of a :class:`LocalExecutor` worker: batches in, one report per run out."""
    from multiprocessing.connection import Connection

    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent handles Ctrl-C and stops us
    _single_threaded()
    conn = Connection(fd)
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            job, batch = msg
            with contextlib.suppress(Exception):     # import the runner before the first run's clock starts
                _resolve_runner(job.runner)          # (a failure is reported by the run itself)
            for task in batch:
                conn.send(("start", task.run_id))
                conn.send(("done", _run_task(job, task)))
    except (EOFError, OSError):
        pass


_WORKER_CODE = "import sys; from heliotrope.mc import _local_worker_entry; _local_worker_entry(int(sys.argv[1]))"


@dataclasses.dataclass
class _Slot:
    proc: Any                        # subprocess.Popen
    conn: Any                        # multiprocessing.connection.Connection
    assigned: deque = dataclasses.field(default_factory=deque)   # (job, batch) sent, in order
    reported: int = 0                # outcomes received for the first assigned batch
    current: int | None = None       # index in that batch of the run being computed
    started: float = 0.0
    timed_out: bool = False
    ever_started: bool = False       # this process began at least one run
    dead: bool = False


def _exit_description(code: int | None) -> str:
    if code is None:
        return "unknown exit status"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class LocalExecutor(Executor):
    """A pool of ``workers`` processes on this machine (default: one per core).

    Each worker is a fresh ``python`` process (the parent's ``sys.path`` and
    environment, plus a single-threaded native environment) computing one run
    at a time and reporting each run as it finishes; no ``__main__`` guard is
    needed in scripts, but the runner must be importable. A worker that dies
    (killed, crashed) costs only the run it was computing one attempt; the
    rest of its batch is requeued and a fresh worker takes its place.
    ``run_timeout_s`` kills a worker whose run takes longer (that run is
    recorded as a failed attempt). Runs are handed out ``batch`` at a time
    (default 1: the pool streams, so workers finish together at the end of
    a campaign); the campaign's batch size still sets the Parquet files.
    """

    def __init__(self, workers: int | None = None, *, run_timeout_s: float | None = None,
                 batch: int | None = 1) -> None:
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ValueError("workers must be >= 1")
        self.run_timeout_s = run_timeout_s
        self.max_batch = batch
        self._slots: list[_Slot] = []
        self._queue: deque[tuple[Job, list[Task]]] = deque()
        self._startup_deaths = 0         # workers dead before beginning any run, since the last run began

    def open(self) -> None:
        if not self._slots:
            self._opened = time.monotonic()
            self._first_starts: list[float] = []
            self._slots = [self._spawn() for _ in range(self.workers)]

    @property
    def startup_s(self) -> float:
        """Worker-seconds from ``open`` to each worker's first run (process start, imports)."""
        return sum(t - self._opened for t in getattr(self, "_first_starts", []))

    @property
    def is_open(self) -> bool:
        return bool(self._slots)

    def pids(self) -> list[int]:
        """Process ids of the current workers."""
        return [s.proc.pid for s in self._slots]

    def _spawn(self) -> _Slot:
        import socket
        import subprocess
        import sys
        from multiprocessing.connection import Connection

        ours, theirs = socket.socketpair()
        path = [p if p else os.getcwd() for p in sys.path]
        env = {**os.environ, **SINGLE_THREAD_ENV, "PYTHONPATH": os.pathsep.join(path)}
        try:
            proc = subprocess.Popen([sys.executable, "-c", _WORKER_CODE, str(theirs.fileno())],
                                    pass_fds=(theirs.fileno(),), env=env, stdin=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL)
        finally:
            theirs.close()
        return _Slot(proc=proc, conn=Connection(ours.detach()))

    def submit(self, job: Job, batch: list[Task]) -> None:
        self.open()
        self._queue.append((job, list(batch)))
        self._dispatch()

    #: Batches sent ahead to a busy worker, so it never waits for this process between runs.
    _PREFETCH = 2

    def _dispatch(self) -> None:
        for depth in range(self._PREFETCH):          # idle workers first, then one batch ahead
            for slot in self._slots:
                if len(slot.assigned) == depth and not slot.dead and self._queue:
                    job, batch = self._queue.popleft()
                    slot.assigned.append((job, batch))
                    try:
                        slot.conn.send((job, batch))
                    except OSError:
                        slot.dead = True

    def in_flight(self) -> int:
        return len(self._queue) + sum(len(s.assigned) for s in self._slots)

    def _drain(self, slot: _Slot, outcomes: list[Outcome]) -> None:
        try:
            while slot.conn.poll():
                kind, value = slot.conn.recv()
                if kind == "start":
                    slot.current, slot.started = slot.reported, time.monotonic()
                    if not slot.ever_started and len(self._first_starts) < self.workers:
                        self._first_starts.append(slot.started)
                    slot.ever_started = True
                    self._startup_deaths = 0
                else:
                    outcomes.append(value)
                    slot.reported += 1
                    slot.current = None
                    if slot.reported == len(slot.assigned[0][1]):
                        slot.assigned.popleft()
                        slot.reported = 0
        except (EOFError, OSError):
            slot.dead = True

    def _bury(self, i: int, outcomes: list[Outcome]) -> None:
        slot = self._slots[i]
        try:
            code = slot.proc.wait(timeout=5)
        except Exception:  # noqa: BLE001
            slot.proc.kill()
            code = slot.proc.wait()
        if not slot.ever_started and slot.current is None:
            self._startup_deaths += 1
            if self._startup_deaths > 2 * self.workers + 2:
                raise RuntimeError(f"campaign worker processes keep dying before running anything "
                                   f"({_exit_description(code)}): does `python -c 'import heliotrope.mc'` "
                                   "work in this environment?")
        requeue = []
        for k, (job, batch) in enumerate(slot.assigned):
            rest = batch[slot.reported:] if k == 0 else batch
            if k == 0 and slot.current is not None and rest:
                task, rest = rest[0], rest[1:]
                why = (f"run exceeded run_timeout_s = {self.run_timeout_s:g} s" if slot.timed_out else
                       f"worker process died ({_exit_description(code)})")
                outcomes.append(Outcome(task.run_id, task.attempt, False, error=why))
            if rest:
                requeue.append((job, rest))
        self._queue.extendleft(reversed(requeue))
        slot.conn.close()
        self._slots[i] = self._spawn()

    def wait(self, timeout: float | None) -> list[Outcome]:
        from multiprocessing.connection import wait as mp_wait

        if not self.in_flight():
            return []
        self._dispatch()
        if self.run_timeout_s is not None:
            now = time.monotonic()
            for s in self._slots:
                if s.current is not None:
                    left = s.started + self.run_timeout_s - now
                    timeout = left if timeout is None else min(timeout, left)
            timeout = None if timeout is None else max(timeout, 0.0)
        outcomes: list[Outcome] = []
        if not any(s.dead for s in self._slots):
            ready = mp_wait([s.conn for s in self._slots], timeout)
            for s in self._slots:
                if s.conn in ready:
                    self._drain(s, outcomes)
        if self.run_timeout_s is not None:
            now = time.monotonic()
            for s in self._slots:
                if s.current is not None and not s.dead and now - s.started > self.run_timeout_s:
                    s.timed_out = s.dead = True
                    s.proc.kill()
        for i, s in enumerate(self._slots):
            if s.dead or s.proc.poll() is not None:
                self._drain(s, outcomes)
                self._bury(i, outcomes)
        self._dispatch()
        return outcomes

    def close(self) -> None:
        for s in self._slots:
            with contextlib.suppress(Exception):
                s.conn.send(None)
        deadline = time.monotonic() + 2.0
        for s in self._slots:
            try:
                s.proc.wait(timeout=max(0.01, deadline - time.monotonic()))
            except Exception:  # noqa: BLE001
                s.proc.kill()
                with contextlib.suppress(Exception):
                    s.proc.wait(timeout=5)
            with contextlib.suppress(Exception):
                s.conn.close()
        self._slots = []
        self._queue.clear()


class DaskExecutor(Executor):
    """Batches as tasks on a ``dask.distributed`` cluster.

    ``address``: ``"tcp://host:port"`` of a running scheduler, the path of a
    scheduler file (``dask scheduler --scheduler-file``, dask-jobqueue,
    dask-mpi), ``"local:N"`` to start a ``LocalCluster`` of N single-threaded
    worker processes on 127.0.0.1 (closed again by ``close``), or a
    ``distributed.Client``. Tasks are submitted with ``pure=False`` and
    unique keys, so Dask never merges two runs. A batch whose worker dies
    reports each of its runs as a failed attempt (the campaign retries them
    one by one). On a ``LocalCluster`` Dask's own rescheduling is off
    (``allowed-failures = 0``); an external scheduler applies its own
    ``distributed.scheduler.allowed-failures`` first. One batch per worker
    thread is in flight at a time, so a dying worker loses only the batch it
    was computing. The workers need ``heliotrope`` and the runner's module
    importable. (``local:N`` starts processes the way ``multiprocessing``
    does: a script using it needs the ``if __name__ == "__main__":`` guard.)
    """

    def __init__(self, address: Any, *, min_workers: int = 1, connect_timeout_s: float = 60.0) -> None:
        self.address = address
        self.min_workers = min_workers
        self.connect_timeout_s = connect_timeout_s
        self._client = None
        self._cluster = None
        self._own_client = False
        self._futures: dict[Any, list[Task]] = {}
        self._token = uuid.uuid4().hex[:12]
        self._count = 0

    def open(self) -> None:
        if self._client is not None:
            return
        import dask
        import distributed

        addr = self.address
        if isinstance(addr, distributed.Client):
            self._client = addr
        elif isinstance(addr, str) and addr.startswith("local:"):
            n = int(addr.split(":", 1)[1] or os.cpu_count() or 1)
            import logging

            env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **SINGLE_THREAD_ENV}
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.scheduler.worker-saturation": 1.0,
                                  "distributed.nanny.pre-spawn-environ": env}):
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=None, silence_logs=logging.ERROR, env=dict(SINGLE_THREAD_ENV))
            self._client = distributed.Client(self._cluster)
            self._own_client = True
        elif isinstance(addr, (str, os.PathLike)) and not str(addr).startswith(("tcp://", "tls://", "ucx://",
                                                                                "inproc://", "ws://", "wss://")):
            self._client = distributed.Client(scheduler_file=str(addr), timeout=self.connect_timeout_s)
            self._own_client = True
        else:
            self._client = distributed.Client(addr, timeout=self.connect_timeout_s)
            self._own_client = True
        self._client.wait_for_workers(self.min_workers, timeout=self.connect_timeout_s)
        with contextlib.suppress(Exception):
            self._client.run(_single_threaded)
        info = self._client.scheduler_info(n_workers=-1) if _accepts_n_workers(self._client) else \
            self._client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        self._workers_checked = time.monotonic()

    @property
    def max_in_flight(self) -> int:
        """One batch per worker thread (re-counted every few seconds, for clusters that scale): a
        worker then holds only the batch it computes, and a worker that dies takes no queued batch with it."""
        if self._client is not None and time.monotonic() - self._workers_checked > 5.0:
            with contextlib.suppress(Exception):
                self.workers = max(1, sum(self._client.nthreads().values()))
            self._workers_checked = time.monotonic()
        return max(1, self.workers)

    @property
    def is_open(self) -> bool:
        return self._client is not None

    def submit(self, job: Job, batch: list[Task]) -> None:
        self.open()
        self._count += 1
        key = f"heliotrope-mc-{self._token}-{self._count}-run{batch[0].run_id}x{len(batch)}-try{batch[0].attempt}"
        fut = self._client.submit(_run_batch, job, list(batch), key=key, pure=False, retries=0)
        self._futures[fut] = list(batch)

    def in_flight(self) -> int:
        return len(self._futures)

    def wait(self, timeout: float | None) -> list[Outcome]:
        import distributed

        if not self._futures:
            return []
        try:
            done, _ = distributed.wait(list(self._futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        outcomes: list[Outcome] = []
        for fut in done:
            batch = self._futures.pop(fut)
            if fut.status == "finished":
                outcomes.extend(fut.result())
            else:
                try:
                    exc = fut.exception()
                    why = f"batch lost on the Dask cluster ({type(exc).__name__}: {exc})"
                except Exception as e:  # noqa: BLE001
                    why = f"batch lost on the Dask cluster ({type(e).__name__}: {e})"
                outcomes.extend(Outcome(t.run_id, t.attempt, False, error=why[:_ERROR_MAX_CHARS]) for t in batch)
            fut.release()
        return outcomes

    def close(self) -> None:
        for fut in list(self._futures):
            with contextlib.suppress(Exception):
                fut.cancel()
        self._futures.clear()
        if self._client is not None and self._own_client:
            with contextlib.suppress(Exception):
                self._client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
        self._client = self._cluster = None


def _accepts_n_workers(client: Any) -> bool:
    import inspect

    try:
        return "n_workers" in inspect.signature(client.scheduler_info).parameters
    except (TypeError, ValueError):
        return False


def make_executor(workers: int | None = None, dask: Any = None) -> Executor:
    """The CLI's choice: ``dask`` (an address, a scheduler file or ``local:N``) or a local pool."""
    if dask:
        return DaskExecutor(dask)
    return LocalExecutor(workers)


# --------------------------------------------------------------------------------------------
# Results store


def _encode(obj: Any) -> Any:
    """Scenario values as JSON (datetimes tagged) for ``campaign.json``."""
    if isinstance(obj, Mapping):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_encode(v) for v in obj]
    if isinstance(obj, _dt.datetime):
        return {"$datetime": obj.isoformat()}
    if isinstance(obj, _dt.date):
        return {"$date": obj.isoformat()}
    if isinstance(obj, _dt.time):
        return {"$time": obj.isoformat()}
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _decode(obj: Any) -> Any:
    if isinstance(obj, dict):
        if len(obj) == 1:
            (k, v), = obj.items()
            if k == "$datetime":
                return _dt.datetime.fromisoformat(v)
            if k == "$date":
                return _dt.date.fromisoformat(v)
            if k == "$time":
                return _dt.time.fromisoformat(v)
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


def _scenario_hash(scenario: Mapping[str, Any]) -> str:
    text = json.dumps(_encode(scenario), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class _Store:
    """``OUT/campaign.json`` and the Parquet dataset ``OUT/runs/``."""

    def __init__(self, out: Path, dispersion_columns: list[str]) -> None:
        self.out = Path(out)
        self.runs_dir = self.out / "runs"
        self.dispersion_columns = dispersion_columns

    def files(self) -> list[Path]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p for p in self.runs_dir.glob("*.parquet") if not p.name.startswith((".", "_")))

    def prepare(self, meta: dict[str, Any], resume: bool) -> None:
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        for stale in self.runs_dir.glob(".*.tmp"):      # temporaries of a killed campaign
            stale.unlink(missing_ok=True)
        meta_path = self.out / "campaign.json"
        if self.files():
            if not resume:
                raise CampaignMismatch(f"{self.runs_dir} already holds results: pass resume=True (--resume) "
                                       "to continue that campaign, or choose another output directory")
            if meta_path.exists():
                old = json.loads(meta_path.read_text())
                diffs = [k for k in ("campaign_seed", "scenario_sha256", "hours", "runner") if old.get(k) != meta[k]]
                if diffs:
                    raise CampaignMismatch(
                        f"{self.out} holds a different campaign (differs in: {', '.join(diffs)}); "
                        "resume needs the same scenario, seed, hours and runner")
        _atomic_write_bytes(meta_path, json.dumps(meta, indent=1, allow_nan=True).encode())

    def write(self, rows: list[dict[str, Any]], metric_keys: list[str]) -> Path:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = _rows_table(rows, self.dispersion_columns, metric_keys)
        ids = table.column("run_id").to_numpy()
        name = f"runs-{int(ids.min()):07d}-{int(ids.max()):07d}-{uuid.uuid4().hex[:8]}.parquet"
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink, compression="zstd")
        path = self.runs_dir / name
        _atomic_write_bytes(path, sink.getvalue().to_pybytes())
        return path

    def read(self):
        return read_results(self.out)


def _rows_table(rows: list[dict[str, Any]], dispersion_columns: list[str], metric_keys: list[str]):
    """The rows as an Arrow table (what a Parquet file of the dataset holds)."""
    import pandas as pd
    import pyarrow as pa

    extra_disp = sorted({k for r in rows for k in r.get("_disp", {})} - set(dispersion_columns))
    extra_metrics = sorted({k for r in rows for k in (r.get("_metrics") or {})} - set(metric_keys))
    data: dict[str, Any] = {
        "run_id": pd.array([r["run_id"] for r in rows], dtype="int64"),
        "seed": pd.array([r["seed"] for r in rows], dtype="int64"),
        "status": [r["status"] for r in rows],
        "error": [r["error"] for r in rows],
        "attempts": pd.array([r["attempts"] for r in rows], dtype="int64"),
    }
    for c in [*dispersion_columns, *extra_disp]:
        data[c] = [r["_disp"].get(c) for r in rows]
    for k in [*metric_keys, *extra_metrics]:
        vals = [(r.get("_metrics") or {}).get(k) for r in rows]
        if all(v is None or _is_number(v) or isinstance(v, bool) for v in vals):
            data[k] = np.array([np.nan if v is None else float(v) for v in vals], dtype=float)
        else:
            data[k] = [None if v is None else (v if isinstance(v, str) else json.dumps(v, default=str)) for v in vals]
    table = pa.Table.from_pandas(pd.DataFrame(data), preserve_index=False)
    for col in ("status", "error"):
        i = table.schema.get_field_index(col)
        if table.schema.field(i).type != pa.string():
            table = table.set_column(i, col, pa.array(data[col], type=pa.string()))
    return table


def read_results(out: str | Path):
    """The results of the campaign in ``out`` (``out/runs/*.parquet``), one row per run, by run id."""
    import pandas as pd
    import pyarrow.parquet as pq

    runs_dir = Path(out) / "runs"
    files = sorted(p for p in runs_dir.glob("*.parquet") if not p.name.startswith((".", "_"))) \
        if runs_dir.is_dir() else []
    if not files:
        return pd.DataFrame({c: pd.Series(dtype="int64" if c in ("run_id", "seed", "attempts") else object)
                             for c in _BASE_COLUMNS})
    frames = [pq.read_table(f).to_pandas() for f in files]
    df = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    return df.sort_values("run_id", kind="stable").reset_index(drop=True)


def _campaign_meta(out: str | Path) -> dict[str, Any]:
    path = Path(out) / "campaign.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: not a campaign directory")
    return json.loads(path.read_text())


@dataclasses.dataclass(frozen=True)
class ReplayCase:
    """One run of a campaign, ready to run again: ``run_summary(case.scenario, hours=case.hours, seed=case.seed)``."""

    run_id: int
    seed: int
    hours: float | None
    scenario: dict[str, Any]
    runner: str


def replay_case(out: str | Path, run_id: int) -> ReplayCase:
    """The dispersed scenario, seed and hours of run ``run_id`` of the campaign in ``out``
    (re-derived from ``campaign.json``: the campaign seed, the scenario and its dispersions)."""
    meta = _campaign_meta(out)
    scenario = _decode(meta["scenario"])
    disp = parse_dispersions(scenario)
    seed = run_seed(meta["campaign_seed"], int(run_id))
    return ReplayCase(int(run_id), seed, meta.get("hours"), apply_sample(scenario, sample_run(disp, seed)),
                      meta.get("runner", DEFAULT_RUNNER))


# --------------------------------------------------------------------------------------------
# The campaign


@dataclasses.dataclass(frozen=True)
class CampaignProgress:
    total: int
    done: int          # rows recorded (ok + failed), including those found on resume
    failed: int
    retries: int
    elapsed_s: float


def load_scenario(path: str | os.PathLike) -> dict[str, Any]:
    """A campaign's scenario file (TOML, with its ``[[dispersion]]`` tables) as a dict.

    Checked by :func:`run_campaign` (the dispersions always; the scenario itself with the
    mission's validator when the runner is the default one)."""
    import tomllib

    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except OSError as e:
        raise _config_error([(str(p), f"cannot read: {e.strerror or e}")]) from None
    except tomllib.TOMLDecodeError as e:
        raise _config_error([(str(p), f"invalid TOML: {e}")]) from None


def _mission_validator(runner_path: str) -> Callable[[Mapping[str, Any]], None] | None:
    """The mission's scenario check, for the default runner (None for other runners)."""
    if runner_path != DEFAULT_RUNNER:
        return None
    try:
        from heliotrope.mission import validate  # type: ignore[attr-defined]
        return validate
    except ImportError:
        pass
    try:
        from heliotrope._native import mission as native_mission  # type: ignore[attr-defined]
    except ImportError:
        return None
    return getattr(native_mission, "validate", None)


def _check_cases(scenario: Mapping[str, Any], dispersions: list[Dispersion], campaign_seed: int,
                 validate: Callable[[Mapping[str, Any]], None]) -> None:
    """Validates the nominal scenario and the dispersed case of run 0 before any run starts; a
    problem under a dispersed path is reported against that dispersion."""
    from heliotrope import ConfigError

    validate({k: v for k, v in scenario.items() if k != "dispersion"})
    case = apply_sample(scenario, sample_run(dispersions, run_seed(campaign_seed, 0)))
    try:
        validate(case)
    except ConfigError as e:
        problems = []
        for path, message in getattr(e, "problems", None) or [("", str(e))]:
            owner = next((d for d in dispersions if path == d.path or path.startswith((d.path + ".", d.path + "["))),
                         None)
            if owner is not None:
                problems.append((f"dispersion[{owner.index}].path", f"the dispersed value is invalid (run 0): "
                                 f"{path}: {message}"))
            else:
                problems.append((path, f"{message} (in the dispersed case of run 0)"))
        raise _config_error(problems) from None


def _default_batch_size(todo: int, workers: int) -> int:
    return max(1, min(8, todo // (4 * max(1, workers))))


def run_campaign(
    scenario: Mapping[str, Any] | str | os.PathLike,
    runs: int,
    *,
    executor: Executor | int | None = None,
    out: str | os.PathLike | None = None,
    seed: int = 0,
    hours: float | None = None,
    resume: bool = False,
    runner: str | Callable = DEFAULT_RUNNER,
    batch_size: int | None = None,
    flush_s: float = 10.0,
    progress: Callable[[CampaignProgress], None] | None = None,
    report: bool = False,
):
    """Runs ``runs`` dispersed cases of ``scenario`` and returns their rows as a pandas DataFrame.

    ``scenario``: the scenario dict (or a scenario file) with its ``[[dispersion]]`` tables.
    ``executor``: an :class:`Executor`, an int (a :class:`LocalExecutor` with that many
    workers) or None (a local pool, one worker per core). An executor that is not open
    yet is opened and closed again here; to keep workers or a cluster for several
    campaigns, open it first (``with mc.DaskExecutor("local:4") as ex: ...``).
    ``out``: the campaign directory (``campaign.json``, ``runs/*.parquet``); None keeps
    the rows in memory only. ``resume``: continue the campaign in ``out``, computing only
    the runs it lacks. ``seed``: the campaign seed. ``hours``: passed to the runner
    (None: the scenario's duration). ``runner``: the case runner, see the module doc.
    ``batch_size``: runs per Parquet file and per Dask task (default: up to 8, smaller
    for small campaigns; the local pool hands out runs one by one); rows are also
    written every ``flush_s`` seconds.
    ``progress``: called with a :class:`CampaignProgress` as runs finish.
    ``report``: write ``out/report/`` at the end (:func:`write_report`).

    The frame has ``attrs["campaign"]``: the wall time, the runs computed, the time spent
    inside the runner, and the executor overhead as a fraction of the workers' time, all
    in (``overhead_fraction``) and beyond the workers' one-off start-up
    (``per_run_overhead_fraction``, local pool).
    """
    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    runs = int(runs)
    if runs < 0:
        raise ValueError("runs must be >= 0")
    seed = int(seed)
    if seed < 0:
        raise ValueError("the campaign seed must be >= 0")
    if resume and out is None:
        raise ValueError("resume needs the campaign directory (out=)")
    dispersions = parse_dispersions(scenario)
    runner_path = _runner_path(runner)
    validate = _mission_validator(runner_path)
    if validate is not None:
        _check_cases(scenario, dispersions, seed, validate)
    base = {k: v for k, v in scenario.items() if k != "dispersion"}
    job = Job(runner=runner_path, scenario=base, hours=hours)
    disp_cols: list[str] = []
    for d in dispersions:
        cols: dict[str, Any] = {}
        _flatten(d.path, d.sample(0), cols)
        disp_cols.extend(cols)
    metric_keys = list(SUMMARY_KEYS)

    store = None
    done_ids: set[int] = set()
    failed_before = 0
    if out is not None:
        from heliotrope import __version__

        store = _Store(Path(out), disp_cols)
        meta = {
            "format": 1, "campaign_seed": seed, "runs": runs, "hours": hours, "runner": runner_path,
            "scenario_sha256": _scenario_hash(scenario), "heliotrope_version": __version__,
            "seed_rule": "run_seed(campaign_seed, i) = SeedSequence(campaign_seed, spawn_key=(i,))"
                         ".generate_state(1, uint64)[0] >> 1",
            "scenario": _encode(scenario),
        }
        store.prepare(meta, resume)
        if resume:
            existing = store.read()
            if len(existing):
                ids = existing["run_id"].to_numpy()
                done_ids = {int(i) for i in ids if i < runs}
                failed_before = int(((existing["status"] == "failed") & (existing["run_id"] < runs)).sum())

    todo = deque(i for i in range(runs) if i not in done_ids)
    # executors made here, or opened here, are closed here; one the caller opened stays open
    own = not isinstance(executor, Executor) or not executor.is_open
    ex: Executor = executor if isinstance(executor, Executor) else LocalExecutor(executor)
    t_start = time.monotonic()
    new_rows: list[dict[str, Any]] = []
    buffer: list[dict[str, Any]] = []
    retry_queue: deque[Task] = deque()
    done, failed, retries, sim_wall = len(done_ids), failed_before, 0, 0.0
    tasks: dict[int, Task] = {}
    last_flush = time.monotonic()

    def emit() -> None:
        if progress is not None:
            progress(CampaignProgress(runs, done, failed, retries, time.monotonic() - t_start))

    def flush() -> None:
        nonlocal last_flush
        if buffer and store is not None:
            store.write(buffer, metric_keys)
        buffer.clear()
        last_flush = time.monotonic()

    def record(task: Task, outcome: Outcome) -> None:
        nonlocal done, failed
        row_disp: dict[str, Any] = {}
        for path, value in task.sample.items():
            _flatten(path, value, row_disp)
        row = {"run_id": task.run_id, "seed": task.seed, "status": "ok" if outcome.ok else "failed",
               "error": outcome.error, "attempts": task.attempt + 1, "_disp": row_disp,
               "_metrics": outcome.metrics}
        buffer.append(row)
        new_rows.append(row)
        done += 1
        failed += not outcome.ok

    emit()
    try:
        if todo:
            ex.open()
            bs = int(batch_size) if batch_size else _default_batch_size(len(todo), ex.workers)
            task_bs = min(bs, ex.max_batch or bs)
            while todo or retry_queue or ex.in_flight():
                while (todo or retry_queue) and ex.in_flight() < ex.max_in_flight:
                    if retry_queue:                      # retries go alone: a run that kills its
                        batch = [retry_queue.popleft()]  # worker again takes nobody with it
                    else:
                        batch = []
                        while todo and len(batch) < task_bs:
                            rid = todo.popleft()
                            s = run_seed(seed, rid)
                            t = Task(rid, s, 0, sample_run(dispersions, s))
                            tasks[rid] = t
                            batch.append(t)
                    ex.submit(job, batch)
                outcomes = ex.wait(timeout=max(0.05, flush_s - (time.monotonic() - last_flush)))
                for o in outcomes:
                    task = tasks[o.run_id]
                    if o.attempt != task.attempt:
                        continue                         # a stale report; cannot happen, but never double-count
                    sim_wall += o.wall_s
                    if o.ok or task.attempt + 1 >= MAX_ATTEMPTS:
                        record(task, o)
                        del tasks[o.run_id]
                    else:
                        retries += 1
                        tasks[o.run_id] = dataclasses.replace(task, attempt=task.attempt + 1)
                        retry_queue.append(tasks[o.run_id])
                if outcomes:
                    emit()
                if len(buffer) >= bs or (buffer and time.monotonic() - last_flush >= flush_s):
                    flush()
    finally:
        try:
            flush()
        finally:
            if own:
                ex.close()
    elapsed = time.monotonic() - t_start

    if store is not None:
        df = store.read()
        df = df[df["run_id"] < runs].reset_index(drop=True)
    else:
        df = _rows_table(new_rows, disp_cols, metric_keys).to_pandas() if new_rows else \
            read_results(Path("/nonexistent"))
        df = df.sort_values("run_id", kind="stable").reset_index(drop=True)
    computed = len(new_rows)
    capacity = elapsed * max(1, ex.workers)
    startup = float(getattr(ex, "startup_s", 0.0) or 0.0) if computed else 0.0
    df.attrs["campaign"] = {
        "runs": runs, "computed": computed, "found": len(done_ids), "failed": failed, "retries": retries,
        "elapsed_s": elapsed, "workers": ex.workers, "runner_wall_s": sim_wall,
        "runs_per_minute": computed / elapsed * 60.0 if elapsed > 0 and computed else float("nan"),
        "overhead_fraction": 1.0 - sim_wall / capacity if computed and capacity > 0 else float("nan"),
        "startup_s": startup,
        "per_run_overhead_fraction": (1.0 - sim_wall / (capacity - startup)
                                      if computed and capacity - startup > 0 else float("nan")),
    }
    if report and out is not None:
        write_report(out)
    return df


# --------------------------------------------------------------------------------------------
# Statistics and report

_SIGMA_LEVELS = {"2sigma": 0.9544997361036416, "3sigma": 0.9973002039367398}


def _binom_cdf(n: int, p: float) -> np.ndarray:
    k = np.arange(n + 1)
    lg = np.array([math.lgamma(i + 1) for i in range(n + 1)])
    with np.errstate(divide="ignore"):
        logpmf = lg[n] - lg - lg[::-1] + k * math.log(p) + (n - k) * math.log1p(-p)
    return np.cumsum(np.exp(logpmf))


def quantile_ci(x: np.ndarray, p: float, confidence: float = 0.95) -> tuple[float, float | None, float | None]:
    """The p-quantile of ``x`` with a distribution-free (order-statistic) confidence interval.

    The interval is ``[x_(l), x_(u)]`` with ``P(l <= B < u) >= confidence`` for
    ``B ~ Binomial(n, p)``; a bound is None when ``n`` is too small to give it
    (e.g. the upper bound of a 3-sigma value needs about 1100 runs)."""
    xs = np.sort(np.asarray(x, float))
    n = len(xs)
    if n == 0:
        return float("nan"), None, None
    q = float(np.quantile(xs, p))
    a = (1.0 - confidence) / 2.0
    cdf = _binom_cdf(n, p)            # cdf[k] = P(B <= k)
    # lower: the largest l (1-based) with P(B <= l - 1) <= a; upper: the smallest u with P(B <= u - 1) >= 1 - a
    lows = np.nonzero(cdf <= a)[0]
    lo = float(xs[lows[-1]]) if len(lows) else None          # l - 1 = index -> x_(l) = xs[l - 1]
    ups = np.nonzero(cdf >= 1.0 - a)[0]
    u = int(ups[0]) + 1 if len(ups) else n + 1
    hi = float(xs[u - 1]) if u <= n else None
    return q, lo, hi


def campaign_stats(df, confidence: float = 0.95) -> dict[str, dict[str, Any]]:
    """Per metric over the successful runs: n, mean, std, min, max, and the 2-sigma and 3-sigma values
    (the 95.45 % and 99.73 % quantiles on the worse side) with order-statistic confidence intervals."""
    ok = df[df["status"] == "ok"] if len(df) else df
    out: dict[str, dict[str, Any]] = {}
    for key in [k for k in df.columns if k in SUMMARY_KEYS or k in _WORSE]:
        x = ok[key].to_numpy(dtype=float) if len(ok) else np.array([])
        x = x[np.isfinite(x)]
        worse = _WORSE.get(key, "high")
        entry: dict[str, Any] = {"n": int(len(x)), "worse": worse}
        if len(x):
            entry.update(mean=float(np.mean(x)), std=float(np.std(x, ddof=1)) if len(x) > 1 else 0.0,
                         min=float(np.min(x)), max=float(np.max(x)))
            for name, level in _SIGMA_LEVELS.items():
                p = level if worse == "high" else 1.0 - level
                q, lo, hi = quantile_ci(x, p, confidence)
                entry[name] = {"quantile": p, "value": q, "ci_low": lo, "ci_high": hi, "confidence": confidence}
        out[key] = entry
    return out


def worst_runs(df, metric: str, count: int = 5):
    """The ``count`` successful runs worst in ``metric`` (run_id, seed, value)."""
    ok = df[(df["status"] == "ok") & df[metric].notna()]
    asc = _WORSE.get(metric, "high") == "low"
    return ok.sort_values([metric, "run_id"], ascending=[asc, True]).head(count)[["run_id", "seed", metric]]


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_report(out: str | os.PathLike, *, confidence: float = 0.95) -> Path:
    """``out/report/``: ``report.md``, ``stats.json`` and one histogram + empirical CDF PNG per key
    metric; the worst runs with their seeds and the failed runs with their errors. Returns the
    path of ``report.md``."""
    from matplotlib.figure import Figure      # no pyplot: no global state, no GUI backend

    out = Path(out)
    meta = _campaign_meta(out)
    df = read_results(out)
    rdir = out / "report"
    rdir.mkdir(parents=True, exist_ok=True)
    stats = campaign_stats(df, confidence)
    n_ok = int((df["status"] == "ok").sum()) if len(df) else 0
    n_failed = int((df["status"] == "failed").sum()) if len(df) else 0
    plots = []
    for key in KEY_METRICS:
        if key not in df.columns:
            continue
        x = df.loc[df["status"] == "ok", key].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        if not len(x):
            continue
        fig = Figure(figsize=(9, 3.4))
        ax_h, ax_c = fig.subplots(1, 2)
        ax_h.hist(x, bins=max(5, min(50, int(np.sqrt(len(x))) * 2)), color="#4477aa", edgecolor="white")
        ax_h.set_xlabel(key)
        ax_h.set_ylabel("runs")
        xs = np.sort(x)
        ax_c.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", color="#4477aa")
        ax_c.set_xlabel(key)
        ax_c.set_ylabel("empirical CDF")
        for name, style in (("2sigma", "--"), ("3sigma", ":")):
            s = stats[key].get(name)
            if s:
                for ax in (ax_h, ax_c):
                    ax.axvline(s["value"], color="#cc3311", ls=style, lw=1.2,
                               label=f"{name.replace('sigma', '-sigma')} ({s['quantile'] * 100:.2f} %)")
        ax_c.legend(fontsize=7, loc="lower right")
        ax_c.grid(alpha=0.3)
        fig.suptitle(f"{key}: {len(x)} runs (worse: {KEY_METRICS[key]})", fontsize=10)
        fig.tight_layout()
        png = rdir / f"{key}.png"
        fig.savefig(png, dpi=110)
        plots.append(png.name)

    lines = [
        f"# Monte Carlo campaign report: {out.name}", "",
        f"* runs recorded: {len(df)} of {meta.get('runs')} ({n_ok} ok, {n_failed} failed)",
        f"* campaign seed {meta.get('campaign_seed')}, hours {meta.get('hours')}, runner `{meta.get('runner')}`",
        f"* scenario sha256 `{meta.get('scenario_sha256')}`, heliotrope {meta.get('heliotrope_version')}",
        f"* 2-sigma / 3-sigma values: the {100 * _SIGMA_LEVELS['2sigma']:.2f} % / "
        f"{100 * _SIGMA_LEVELS['3sigma']:.2f} % quantiles across runs on the worse side of each metric, "
        f"with {100 * confidence:g} % distribution-free (order-statistic) confidence intervals; "
        "n/a: too few runs for that bound.", "",
        "## Statistics across runs", "",
        "| metric | worse | n | mean | std | min | max | 2-sigma [CI] | 3-sigma [CI] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key, s in stats.items():
        if not s["n"]:
            lines.append(f"| {key} | {s['worse']} | 0 | | | | | | |")
            continue
        cells = [f"{_fmt(s[name]['value'])} [{_fmt(s[name]['ci_low'])}, {_fmt(s[name]['ci_high'])}]"
                 for name in _SIGMA_LEVELS]
        lines.append(f"| {key} | {s['worse']} | {s['n']} | {_fmt(s['mean'])} | {_fmt(s['std'])} | "
                     f"{_fmt(s['min'])} | {_fmt(s['max'])} | {cells[0]} | {cells[1]} |")
    lines += ["", "## Worst runs", "", f"Replay one with `heliotrope run --mc-run {out} ID`.", ""]
    worst_json: dict[str, list] = {}
    for key in KEY_METRICS:
        if key not in df.columns or not stats.get(key, {}).get("n"):
            continue
        w = worst_runs(df, key)
        worst_json[key] = [{"run_id": int(r.run_id), "seed": int(r.seed), "value": float(getattr(r, key))}
                           for r in w.itertuples()]
        lines.append(f"* **{key}** ({KEY_METRICS[key]} is worse): " + ", ".join(
            f"run {e['run_id']} (seed {e['seed']}): {_fmt(e['value'])}" for e in worst_json[key]))
    failed_rows = df[df["status"] == "failed"] if len(df) else df
    lines += ["", f"## Failed runs ({len(failed_rows)})", ""]
    for r in failed_rows.itertuples():
        lines.append(f"* run {r.run_id} (seed {r.seed}, {r.attempts} attempts): {r.error}")
    if plots:
        lines += ["", "## Distributions", ""] + [f"![{p}]({p})" for p in plots]
    report = rdir / "report.md"
    _atomic_write_bytes(report, ("\n".join(lines) + "\n").encode())
    _atomic_write_bytes(rdir / "stats.json", json.dumps(
        {"runs": len(df), "ok": n_ok, "failed": n_failed, "stats": stats, "worst": worst_json,
         "failed_runs": [{"run_id": int(r.run_id), "seed": int(r.seed), "error": r.error}
                         for r in failed_rows.itertuples()]}, indent=1, allow_nan=True).encode())
    return report
