"""A mission run's outputs in one directory, as ``heliotrope run`` and ``compare`` write them:
Parquet telemetry, ``summary.json``, the figures, ``report.html``, the 3D ``replay.html`` and,
per case, the orbit and attitude as CCSDS OEM/AEM and CZML.

Figures are rendered only when asked, and their fixed cost is overlapped with other work rather
than added to it: ``warm_up`` imports the output writers and, with figures, matplotlib (and warms
its font cache) in a thread while the simulation runs (the native loop releases the GIL), and
``write`` writes the Parquet files in a thread (pyarrow releases the GIL) while this thread
renders the figures.

``heliotrope run`` and ``compare`` stream each case's telemetry to its Parquet file as the case runs
(``mission.run(telemetry_path=...)``), keeping none of it in memory: the replay and the OEM/AEM/CZML
read that file row group by row group, and the figures read only the channels they plot
(:func:`heliotrope.report.figure_channels`), so memory stays nearly flat in the run's duration.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from pathlib import Path
from typing import Any

from heliotrope import mission


@dataclasses.dataclass(frozen=True)
class FailedCase:
    """A case that stopped without a result (a divergence the engine reported with no recording):
    its metrics are undefined (None) and ``divergence`` says why."""

    case: str
    summary: dict
    divergence: str
    interrupted: bool = False
    status: str = "diverged"
    faults: tuple = ()


def failed_case(case: str, divergence: str) -> FailedCase:
    """The stand-in of a diverged case that raised without its recording."""
    summary = {**{k: None for k in mission.SUMMARY_KEYS}, "status": "diverged", "divergence": divergence}
    return FailedCase(case, summary, divergence)


def status(result: Any) -> str:
    """``"ok"``, ``"interrupted"`` or ``"diverged"``: the result's own ``status`` where it has one."""
    return getattr(result, "status", None) or ("interrupted" if result.interrupted else "ok")


def summaries(results: dict[str, Any]) -> dict[str, dict]:
    """Each case's metrics with its ``status`` and, for a diverged case, its ``divergence``."""
    out = {}
    for name, r in results.items():
        out[name] = {**r.summary, "status": status(r), "interrupted": r.interrupted, "faults": list(getattr(r, "faults", ()))}
        if getattr(r, "divergence", None):
            out[name]["divergence"] = r.divergence
    return out


def _warm_up(figures: bool) -> None:
    import numpy  # noqa: F401  (first: the run starts once its import is under way, mission.py)
    import numpy.ma  # noqa: F401  (numpy's first np.unique imports it: 0.02 s of the writers otherwise)
    import heliotrope.interchange  # noqa: F401  (the output writers: 0.05 s of a 1 h run otherwise)
    import heliotrope.replay  # noqa: F401
    import heliotrope.report  # noqa: F401

    if not figures:
        return
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1))
    fig.subplots().set_title("warm-up")
    fig.savefig(io.BytesIO(), format="png")


def warm_up(figures: bool) -> threading.Thread:
    """Starts importing the output writers, and with ``figures`` the plotting stack and drawing a
    first tiny figure, in a daemon thread."""
    thread = threading.Thread(target=_warm_up, args=(figures,), name="heliotrope-outputs-warm-up", daemon=True)
    thread.start()
    # Until numpy's import has begun there (a few ms): the run then leaves it to this thread.
    deadline = time.monotonic() + 0.1
    while "numpy" not in sys.modules and thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.001)
    return thread


def _write_tables(out: Path, results: dict[str, Any], scenario: dict, errors: list) -> None:
    try:
        for r in results.values():
            if isinstance(r, mission.MissionResult):
                mission.write_case(r, out)
        mission.write_summary(out, results, scenario)
    except BaseException as e:  # noqa: BLE001 -- re-raised by the caller's thread
        errors.append(e)


def telemetry_source(result: mission.MissionResult) -> Any:
    """Where the outputs read ``result``'s telemetry: its Parquet file when it was streamed to one,
    else the table in memory."""
    return result.telemetry_path if result.telemetry_path is not None else result.columns("telemetry")


def _figure_telemetry(result: mission.MissionResult) -> Any:
    """The telemetry channels the figures plot, as a DataFrame (read from the file when streamed)."""
    from heliotrope import report, telemetry_file

    if result.telemetry_path is None:
        return result.telemetry
    names = telemetry_file.open_telemetry(result.telemetry_path).columns
    return telemetry_file.read(result.telemetry_path, report.figure_channels(names))


def write(out: Path, results: dict[str, Any], scenario: dict, figures: bool,
          notes: tuple[str, ...] = ()) -> Path:
    """Writes every output of ``results`` (``MissionResult`` or ``FailedCase`` by case name) into
    ``out`` and returns the path of ``report.html``; the figures only when ``figures``."""
    from heliotrope import report, telemetry_file

    out.mkdir(parents=True, exist_ok=True)
    errors: list[BaseException] = []
    tables = threading.Thread(target=_write_tables, args=(out, results, scenario, errors), daemon=True)
    tables.start()
    flown = {n: r for n, r in results.items() if isinstance(r, mission.MissionResult)
             and telemetry_file.open_telemetry(telemetry_source(r)).num_rows}
    paths = {}
    if figures and flown:
        first = next(iter(flown.values()))
        paths = report.figures({n: _figure_telemetry(r) for n, r in flown.items()},
                               first.targets, {n: r.passes for n, r in flown.items()}, out)
    tables.join()
    if errors:
        raise errors[0]
    blind = [n for n, r in flown.items() if not telemetry_file.num_rows(r.columns("passes"))]
    if blind:
        notes = (*notes, f"No target was visible during the run ({', '.join(blind)}): there was no payload "
                         "operation, so the pointing metrics are undefined.")
    note = "Figures not rendered (--no-figures)." if not figures else "No figures: no case recorded telemetry."
    if flown:
        from heliotrope import interchange, replay

        targets = next(iter(flown.values())).columns("targets")
        telemetry = {n: telemetry_source(r) for n, r in flown.items()}
        replay.write_replay(out, telemetry, targets, scenario)
        interchange.write_case_files(out, telemetry, scenario, targets)
    return report.write_report(out, summaries(results), paths, scenario, notes=notes, figures_note=note)


__all__ = ["FailedCase", "failed_case", "status", "summaries", "telemetry_source", "warm_up", "write"]
