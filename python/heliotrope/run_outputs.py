"""A mission run's outputs in one directory, as ``heliotrope run`` and ``compare`` write them:
Parquet telemetry, ``summary.json``, the figures and ``report.html``.

Figures are rendered only when asked, by a ``FigurePool``: worker processes started before
the simulation, so that their imports (matplotlib, pandas) overlap it, which then render the
figures in parallel while this process writes the Parquet files.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from heliotrope import mission


@dataclasses.dataclass(frozen=True)
class FailedCase:
    """A case that stopped without a result (a divergence): its summary holds ``status`` and
    ``error`` and its metrics are undefined (None)."""

    case: str
    summary: dict
    interrupted: bool = False


def failed_case(case: str, status: str, error: str) -> FailedCase:
    """The stand-in of a case that raised instead of returning a result."""
    return FailedCase(case, {**{k: None for k in mission.SUMMARY_KEYS}, "status": status, "error": error})


def _warm_up() -> None:
    """Worker initializer: the imports and the font cache of the first figure, done once."""
    import io

    from matplotlib.figure import Figure

    import heliotrope.report  # noqa: F401  (the figure functions)

    fig = Figure(figsize=(1, 1))
    fig.subplots().set_title("warm-up")
    fig.savefig(io.BytesIO(), format="png")


def _ready() -> bool:
    return True


class FigurePool:
    """Worker processes that render figures (``workers`` of them, started at once)."""

    def __init__(self, workers: int = 2) -> None:
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_warm_up)
        self._started = [self._pool.submit(_ready) for _ in range(workers)]   # one start per worker

    @property
    def executor(self) -> ProcessPoolExecutor:
        return self._pool

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> FigurePool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write(out: Path, results: dict[str, Any], scenario: dict, pool: FigurePool | None,
          notes: tuple[str, ...] = ()) -> Path:
    """Writes every output of ``results`` (``MissionResult`` or ``FailedCase`` by case name)
    into ``out`` and returns the path of ``report.html``. Figures only with a ``pool``."""
    from heliotrope import report

    out.mkdir(parents=True, exist_ok=True)
    flown = {n: r for n, r in results.items() if isinstance(r, mission.MissionResult) and len(r.telemetry)}
    figures: dict[str, Future] = {}
    if pool is not None and flown:
        first = next(iter(flown.values()))
        jobs = report.figure_jobs({n: r.telemetry for n, r in flown.items()}, first.targets,
                                  {n: r.passes for n, r in flown.items()}, out)
        figures = {key: pool.executor.submit(fn, *args) for key, (fn, args) in jobs.items()}
    for r in results.values():
        if isinstance(r, mission.MissionResult):
            mission.write_case(r, out)
    mission.write_summary(out, results, scenario)
    paths = {key: f.result() for key, f in figures.items()}
    note = "Figures not rendered (--no-figures)." if pool is None else "No figures: no case recorded telemetry."
    return report.write_report(out, {n: r.summary for n, r in results.items()}, paths, scenario,
                               notes=notes, figures_note=note)


__all__ = ["FailedCase", "FigurePool", "failed_case", "write"]
