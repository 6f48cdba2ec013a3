"""The campaign loop: ``run_campaign`` checks every setting and the scenario up front, then
hands dispersed runs to an executor, retries a failed run once and records every run as it
finishes."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from heliotrope.mc.dispersions import Dispersion, apply_sample, flatten, parse_dispersions, run_seed, sample_run
from heliotrope.mc.errors import config_error
from heliotrope.mc.executor import Executor
from heliotrope.mc.local_executor import LocalExecutor
from heliotrope.mc.report import write_report
from heliotrope.mc.stats import SUMMARY_KEYS
from heliotrope.mc.store import Store, encode, read_results, rows_table, scenario_hash
from heliotrope.mc.tasks import DEFAULT_RUNNER, Job, Outcome, Task, mission_validator, runner_path as _runner_path

MAX_ATTEMPTS = 2            # a failed run is retried once
#: Most runs in one campaign (run ids are written with 7 digits in the Parquet file names).
MAX_RUNS = 10_000_000


@dataclasses.dataclass(frozen=True)
class CampaignProgress:
    """Where a campaign stands, passed to ``run_campaign(progress=...)`` as runs finish."""

    total: int
    done: int          # rows recorded (ok + failed), including those found on resume
    failed: int
    retries: int
    elapsed_s: float


def load_scenario(path: str | os.PathLike) -> dict[str, Any]:
    """A campaign's scenario file (TOML, with its ``[[dispersion]]`` tables) as a dict.

    Checked by ``run_campaign`` (the dispersions always; the scenario itself with the
    mission's validator when the runner is the default one)."""
    import tomllib

    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except OSError as e:
        raise config_error([(str(p), f"cannot read: {e.strerror or e}")]) from None
    except UnicodeDecodeError as e:
        raise config_error([(str(p), f"not a text file ({e.reason} at byte {e.start})")]) from None
    except tomllib.TOMLDecodeError as e:
        raise config_error([(str(p), f"invalid TOML: {e}")]) from None


def _mission_validator(runner_path: str) -> Callable[[Mapping[str, Any]], None] | None:
    """The mission's scenario check, for the default runner (None for other runners)."""
    return mission_validator() if runner_path == DEFAULT_RUNNER else None


def _with_duration(scenario: Mapping[str, Any], hours: float | None) -> dict[str, Any]:
    """The scenario as a run of ``hours`` sees it (the duration is checked with the rest)."""
    out = dict(scenario)
    if hours is not None:
        out["mission"] = {**(out.get("mission") or {}), "duration_h": hours}
    return out


def _check_cases(scenario: Mapping[str, Any], dispersions: list[Dispersion], campaign_seed: int,
                 hours: float | None, validate: Callable[[Mapping[str, Any]], None]) -> None:
    """Validates the nominal scenario and the dispersed case of run 0 before any run starts; a
    problem under a dispersed path is reported against that dispersion."""
    from heliotrope import ConfigError

    validate(_with_duration({k: v for k, v in scenario.items() if k != "dispersion"}, hours))
    case = apply_sample(scenario, sample_run(dispersions, run_seed(campaign_seed, 0)))
    try:
        validate(_with_duration(case, hours))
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
        raise config_error(problems) from None


def _whole(name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]``; ``ValueError`` naming the argument otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a whole number, found {value!r}")
    if value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be {bound}, found {value}")
    return int(value)


def _positive(name: str, value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a finite number of {unit} > 0, found {value!r}")
    return float(value)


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
    ``executor``: an ``Executor``, an int (a
    ``LocalExecutor`` with that many workers) or None
    (a local pool, one worker per core). An executor that is not open yet is opened and
    closed again here; to keep workers or a cluster for several campaigns, open it first
    (``with mc.DaskExecutor("local:4") as ex: ...``).
    ``out``: the campaign directory (``campaign.json``, ``runs/*.parquet``); None keeps
    the rows in memory only. ``resume``: continue the campaign in ``out``, computing only
    the runs it lacks. ``seed``: the campaign seed. ``hours``: passed to the runner
    (None: the scenario's duration). ``runner``: the case runner, a module-level function
    ``runner(scenario, *, hours, seed) -> dict`` or its path ``"package.module:function"``
    (default: ``heliotrope.mission:run_summary``); it must import here and in the workers.
    ``batch_size``: runs per Parquet file and per Dask task (default: up to 8, smaller
    for small campaigns; the local pool hands out runs one by one); rows are also
    written every ``flush_s`` seconds.
    ``progress``: called with a ``CampaignProgress`` as runs finish.
    ``report``: write ``out/report/`` at the end (``write_report``).

    Every setting is checked before any run starts (``ValueError`` naming the argument),
    and with the default runner so is the scenario, with ``hours`` as its duration, and
    the dispersed case of run 0 (``heliotrope.ConfigError``). Each later run's dispersed
    scenario is validated before it runs: an invalid one is recorded as failed with the
    problems, and not retried; nor is a run that raises ``heliotrope.DivergenceError``.

    The frame (a ``CampaignResults``, which Jupyter shows as
    a summary table) has ``attrs["campaign"]``: the wall time, the runs computed, the time
    spent inside the runner, and the executor overhead as a fraction of the workers' time,
    all in (``overhead_fraction``) and beyond the workers' one-off start-up
    (``per_run_overhead_fraction``, local pool).
    """
    from heliotrope.mc.results import CampaignResults

    if isinstance(scenario, (str, os.PathLike)):
        scenario = load_scenario(scenario)
    if not isinstance(scenario, Mapping):
        raise ValueError(f"scenario must be a dict or a scenario file, found {type(scenario).__name__}")
    runs = _whole("runs", runs, 0, MAX_RUNS)
    seed = _whole("the campaign seed", seed, 0, 2**64 - 1)
    if hours is not None:
        hours = _positive("hours", hours, "hours")
    if batch_size is not None:
        batch_size = _whole("batch_size", batch_size, 1)
    flush_s = _positive("flush_s", flush_s, "seconds")
    if executor is not None and not isinstance(executor, Executor):
        executor = _whole("executor (a number of local workers)", executor, 1)
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be callable, found {type(progress).__name__}")
    if resume and out is None:
        raise ValueError("resume needs the campaign directory (out=)")
    dispersions = parse_dispersions(scenario)
    runner_path = _runner_path(runner)
    validate = _mission_validator(runner_path)
    if validate is not None:
        _check_cases(scenario, dispersions, seed, hours, validate)
    base = {k: v for k, v in scenario.items() if k != "dispersion"}
    job = Job(runner=runner_path, scenario=base, hours=hours, validate=validate is not None)
    disp_cols: list[str] = []
    for d in dispersions:
        cols: dict[str, Any] = {}
        flatten(d.path, d.sample(0), cols)
        disp_cols.extend(cols)
    metric_keys = list(SUMMARY_KEYS)

    store = None
    done_ids: set[int] = set()
    failed_before = 0
    if out is not None:
        from heliotrope import __version__

        store = Store(Path(out), disp_cols)
        meta = {
            "format": 1, "campaign_seed": seed, "runs": runs, "hours": hours, "runner": runner_path,
            "scenario_sha256": scenario_hash(scenario), "heliotrope_version": __version__,
            "seed_rule": "run_seed(campaign_seed, i) = SeedSequence(campaign_seed, spawn_key=(i,))"
                         ".generate_state(1, uint64)[0] >> 1",
            "scenario": encode(scenario),
        }
        store.check(meta, resume)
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
            flatten(path, value, row_disp)
        row = {"run_id": task.run_id, "seed": task.seed, "status": "ok" if outcome.ok else "failed",
               "error": outcome.error, "attempts": task.attempt + 1, "_disp": row_disp,
               "_metrics": outcome.metrics}
        buffer.append(row)
        new_rows.append(row)
        done += 1
        failed += not outcome.ok

    try:
        if todo:
            ex.open()                    # before anything is written: no cluster, no campaign directory
        if store is not None:
            store.prepare(meta)
        emit()
        if todo:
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
                            try:
                                t = Task(rid, s, 0, sample_run(dispersions, s))
                            except (OverflowError, ValueError) as e:     # e.g. a date out of range
                                record(Task(rid, s, 0, {}), Outcome(rid, 0, False, retry=False,
                                                                    error=f"sampling the dispersions failed: {e}"))
                                continue
                            tasks[rid] = t
                            batch.append(t)
                    if batch:
                        ex.submit(job, batch)
                outcomes = ex.wait(timeout=max(0.05, flush_s - (time.monotonic() - last_flush)))
                for o in outcomes:
                    task = tasks[o.run_id]
                    if o.attempt != task.attempt:
                        continue                         # a stale report; cannot happen, but never double-count
                    sim_wall += o.wall_s
                    if o.ok or not o.retry or task.attempt + 1 >= MAX_ATTEMPTS:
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
        df = rows_table(new_rows, disp_cols, metric_keys).to_pandas() if new_rows else \
            read_results(Path("/nonexistent"))
        df = df.sort_values("run_id", kind="stable").reset_index(drop=True)
    computed = len(new_rows)
    workers = max(1, ex.workers_used)
    capacity = elapsed * workers
    startup = float(getattr(ex, "startup_s", 0.0) or 0.0) if computed else 0.0
    df.attrs["campaign"] = {
        "runs": runs, "computed": computed, "found": len(done_ids), "failed": failed, "retries": retries,
        "elapsed_s": elapsed, "workers": workers, "runner_wall_s": sim_wall,
        "runs_per_minute": computed / elapsed * 60.0 if elapsed > 0 and computed else float("nan"),
        "overhead_fraction": 1.0 - sim_wall / capacity if computed and capacity > 0 else float("nan"),
        "startup_s": startup,
        "per_run_overhead_fraction": (1.0 - sim_wall / (capacity - startup)
                                      if computed and capacity - startup > 0 else float("nan")),
    }
    if report and out is not None:
        write_report(out)
    results = CampaignResults(df)
    results.attrs = df.attrs
    return results


__all__ = ["MAX_ATTEMPTS", "MAX_RUNS", "CampaignProgress", "load_scenario", "run_campaign"]
