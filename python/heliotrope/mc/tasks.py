"""Units of work of a campaign (a job shared by every run, one task per run attempt, its outcome)
and what a worker does with them."""

from __future__ import annotations

import dataclasses
import importlib
import os
import time
import traceback
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from heliotrope.mc.dispersions import apply_sample

#: The case runner of campaigns: ``run_summary(scenario, *, hours, seed) -> dict`` of metrics.
DEFAULT_RUNNER = "heliotrope.mission:run_summary"

#: Environment of worker processes: native code single-threaded (one run per core).
SINGLE_THREAD_ENV = {
    "RAYON_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1", "VECLIB_MAXIMUM_THREADS": "1",
}

ERROR_MAX_CHARS = 4000


@dataclasses.dataclass(frozen=True)
class Job:
    """What every run of a campaign shares (shipped to the workers with each batch).

    ``validate``: check each dispersed scenario with the mission's validator before running it
    (the default runner's campaigns); an invalid one is a failed run that is not retried."""

    runner: str
    scenario: Mapping[str, Any]
    hours: float | None
    validate: bool = False


@dataclasses.dataclass(frozen=True)
class Task:
    """One attempt of one run: its id, seed and sampled dispersion values."""

    run_id: int
    seed: int
    attempt: int                     # 0 for the first try
    sample: Mapping[str, Any]


@dataclasses.dataclass(frozen=True)
class Outcome:
    """What one attempt gave: metrics, or an error (``retry``: worth another attempt)."""

    run_id: int
    attempt: int
    ok: bool
    metrics: Mapping[str, Any] | None = None
    error: str | None = None
    wall_s: float = 0.0              # time inside the runner
    retry: bool = True


_RUNNERS: dict[str, Callable] = {}


def resolve_runner(path: str) -> Callable:
    """The function named ``"package.module:function"`` (imported once per process)."""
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


def runner_path(runner: str | Callable) -> str:
    """The dotted path of ``runner`` (a path or a module-level function), checked to import here."""
    path = runner if isinstance(runner, str) else f"{runner.__module__}:{runner.__qualname__}"
    try:
        fn = resolve_runner(path)
    except Exception as e:  # noqa: BLE001 -- any import problem is the caller's input error
        raise ValueError(f"runner {path!r} cannot be loaded ({type(e).__name__}: {e}); give "
                         "'package.module:function' of a module-level function") from None
    if not isinstance(runner, str) and fn is not runner:
        raise ValueError(f"runner {runner!r} must be a module-level function (importable as {path!r}) "
                         "so that worker processes can load it")
    return path


def mission_validator() -> Callable[[Mapping[str, Any]], None]:
    """The mission's scenario check (``heliotrope.mission.validate``, else the native one)."""
    from heliotrope import mission

    validate = getattr(mission, "validate", None)
    if validate is None:
        from heliotrope._native import mission as native_mission

        validate = native_mission.validate
    return validate


def describe_exception(e: BaseException) -> str:
    """``Type: message (at file:line in function)``, bounded in length."""
    text = f"{type(e).__name__}: {e}"
    tb = traceback.extract_tb(e.__traceback__)
    if tb:
        f = tb[-1]
        text += f" (at {Path(f.filename).name}:{f.lineno} in {f.name})"
    return text[:ERROR_MAX_CHARS]


def single_threaded() -> None:
    """Makes native code started from this process single-threaded."""
    os.environ.update(SINGLE_THREAD_ENV)


def run_task(job: Job, task: Task) -> Outcome:
    """One attempt of one run, in a worker. Exceptions become failed outcomes; an invalid dispersed
    scenario or a diverged run fails without a retry (the same seed would fail again)."""
    from heliotrope import ConfigError, DivergenceError

    try:
        scenario = apply_sample(job.scenario, task.sample)
        if job.validate:
            try:
                mission_validator()(scenario)
            except ConfigError as e:
                problems = "; ".join(f"{p}: {m}" for p, m in getattr(e, "problems", None) or [("", str(e))])
                return Outcome(task.run_id, task.attempt, False, error=f"invalid dispersed scenario: {problems}"
                               [:ERROR_MAX_CHARS], retry=False)
        runner = resolve_runner(job.runner)
        t0 = time.perf_counter()
        try:
            metrics = runner(scenario, hours=job.hours, seed=task.seed)
        except (ConfigError, DivergenceError) as e:
            return Outcome(task.run_id, task.attempt, False, error=describe_exception(e),
                           wall_s=time.perf_counter() - t0, retry=False)
        wall = time.perf_counter() - t0
        if not isinstance(metrics, Mapping) or not all(isinstance(k, str) for k in metrics):
            raise TypeError(f"runner returned {type(metrics).__name__}, expected a dict of metrics")
        return Outcome(task.run_id, task.attempt, True, metrics=dict(metrics), wall_s=wall)
    except Exception as e:  # noqa: BLE001 -- any failure of a run is recorded, never raised
        return Outcome(task.run_id, task.attempt, False, error=describe_exception(e))


def run_batch(job: Job, batch: list[Task]) -> list[Outcome]:
    """A batch of runs in a Dask worker."""
    single_threaded()
    return [run_task(job, t) for t in batch]


__all__ = ["DEFAULT_RUNNER", "ERROR_MAX_CHARS", "SINGLE_THREAD_ENV", "Job", "Outcome", "Task", "describe_exception",
           "mission_validator", "resolve_runner", "run_batch", "run_task", "runner_path", "single_threaded"]
