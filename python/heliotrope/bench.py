"""Whole-run benchmarks: mission-loop wall time, start-up, whole-process time, peak memory and
Monte Carlo throughput (``heliotrope bench``; ``make bench`` prints them after the criterion
micro-benchmarks).

Each figure is measured in child processes, the median of ``repeats`` runs; runs of figures that
are compared (the baseline against this build) are interleaved, and every ratio is taken between
figures of one invocation, so a busy moment on a shared machine moves both sides alike.

Figures (``--only NAME``, repeatable; ``long`` runs only when named):

- ``loop``: the mission loop (``wall_time_s``) of the 24 h default, per run and per simulated day;
  with ``baseline`` (the ``site-packages`` folder of another build, see ``make bench-baseline``)
  that build's loop too, interleaved, and the speed-up.
- ``import``: ``python -c "import heliotrope"``.
- ``process``: ``heliotrope run SCENARIO --out DIR --hours 1 --no-figures`` as a whole process.
- ``memory``: peak RSS of 24 h and 72 h ``heliotrope run`` processes and their ratio.
- ``mc``: Monte Carlo throughput, 24 h dispersed runs per minute on 2 local workers.
- ``propagate``: 24 h torque-free RK4 propagation of the reference craft from Python.
- ``long``: a 30-day ``heliotrope run``: whether it completes, its wall time and peak RSS.
"""

from __future__ import annotations

import functools
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

FIGURES = ("loop", "import", "process", "memory", "mc", "propagate", "long")
DEFAULT_FIGURES = tuple(f for f in FIGURES if f != "long")
MC_SCENARIO = pathlib.Path(__file__).resolve().parents[2] / "examples" / "scenarios" / "monte_carlo.toml"

# The child that times the mission loop: the 24 h default, Sun-tracking, as `mission.run` reports it.
_LOOP_CHILD = ("import json; import heliotrope; from heliotrope import mission; "
               "r = mission.run(mission.default_scenario(), case='sun_track'); "
               "print(json.dumps({'package': heliotrope.__file__, 'summary': r.summary}))")


class BenchError(RuntimeError):
    """A benchmarked command failed; the message holds the command and the end of its stderr."""


@dataclass(frozen=True)
class Process:
    """One finished child process: wall and CPU (user + system) time [s], peak resident set [MiB], stdout."""

    wall_s: float
    cpu_s: float
    max_rss_mib: float
    stdout: str


def run_process(cmd: Sequence[str], env: dict | None = None) -> Process:
    """Runs ``cmd`` to completion and measures it alone (``wait4``: the rusage of that child only)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        child = subprocess.Popen(list(cmd), stdout=out, stderr=err, env=env)
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - t0
        child.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        if child.returncode != 0:
            raise BenchError(f"`{' '.join(map(str, cmd))}` exited with {child.returncode}:\n{err.read()[-3000:]}")
        return Process(wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0, out.read())


def median(values: Iterable[float]) -> float:
    return float(statistics.median(values))


def heliotrope_command(*args: str) -> list[str]:
    """The ``heliotrope`` CLI of this interpreter."""
    return [sys.executable, "-m", "heliotrope", *args]


@functools.cache
def _run_has_no_figures() -> bool:
    import typer

    from heliotrope.cli import app

    run = typer.main.get_command(app).commands["run"]
    return any("--no-figures" in p.opts for p in run.params)


def run_command(scenario: pathlib.Path, out: pathlib.Path, hours: float | None = None) -> list[str]:
    """``heliotrope run SCENARIO --out OUT [--hours H]``, with ``--no-figures`` where the CLI has it."""
    cmd = heliotrope_command("run", str(scenario), "--out", str(out))
    if hours is not None:
        cmd += ["--hours", f"{hours:g}"]
    return cmd + (["--no-figures"] if _run_has_no_figures() else [])


def run_summary(out: pathlib.Path) -> dict:
    """The metrics of the one case in ``out/summary.json``."""
    cases = json.loads((out / "summary.json").read_text())["cases"]
    return next(iter(cases.values()))


def sample_mission_file(folder: pathlib.Path) -> pathlib.Path:
    """The embedded sample mission written to ``folder`` (what ``heliotrope run`` is timed on)."""
    from heliotrope._native import mission as _mission

    path = folder / "sample_mission.toml"
    path.write_text(_mission.sample_mission_toml())
    return path


@dataclass(frozen=True)
class Figure:
    """One printed line: what was measured, its value, the runs behind it and the issue's target."""

    name: str
    value: str
    runs: str = ""
    target: str = ""


def _fmt_runs(values: Sequence[float], unit: str = "s", digits: int = 2) -> str:
    return ", ".join(f"{v:.{digits}f}" for v in values) + f" {unit}"


def loop_figures(repeats: int, baseline: pathlib.Path | None) -> list[Figure]:
    """The 24 h default's mission loop; with ``baseline``, that build's loop interleaved with this one's."""
    builds: dict[str, dict | None] = {"this build": None}
    if baseline is not None:
        if not (baseline / "heliotrope").is_dir():
            raise BenchError(f"--baseline {baseline}: no heliotrope package there "
                             "(build it with `make bench-baseline`)")
        builds["baseline"] = os.environ | {"PYTHONPATH": str(baseline.resolve())}
    walls: dict[str, list[float]] = {name: [] for name in builds}
    days = 1.0
    for _ in range(repeats):
        for name, env in builds.items():
            child = json.loads(run_process([sys.executable, "-c", _LOOP_CHILD], env=env).stdout.splitlines()[-1])
            if env is not None and not child["package"].startswith(str(baseline.resolve())):
                raise BenchError(f"--baseline {baseline}: the child imported {child['package']} instead")
            summary = child["summary"]
            walls[name].append(summary["wall_time_s"])
            days = summary["sim_duration_s"] / 86400.0
    this = median(walls["this build"])
    figures = [Figure("mission loop, 24 h default (wall_time_s)", f"{this:.2f} s", _fmt_runs(walls["this build"])),
               Figure("mission loop per simulated day", f"{this / days:.2f} s/day", "", "<= 1.5 s/day")]
    if baseline is not None:
        base = median(walls["baseline"])
        figures += [Figure(f"mission loop of the baseline ({baseline})", f"{base:.2f} s", _fmt_runs(walls["baseline"])),
                    Figure("loop speed-up over the baseline", f"{base / this:.2f}x", "", ">= 4x over 5bad8bf")]
    return figures


def import_figures(repeats: int) -> list[Figure]:
    walls = [run_process([sys.executable, "-c", "import heliotrope"]).wall_s for _ in range(max(repeats, 5))]
    return [Figure('python -c "import heliotrope"', f"{median(walls):.3f} s", _fmt_runs(walls, digits=3), "<= 0.3 s")]


def process_figures(repeats: int, work: pathlib.Path) -> list[Figure]:
    cmd = run_command(sample_mission_file(work), work / "run-1h", hours=1.0)
    walls = [run_process(cmd).wall_s for _ in range(repeats)]
    flag = "--no-figures" if _run_has_no_figures() else "(figures: this CLI has no --no-figures)"
    return [Figure(f"heliotrope run SCENARIO --out DIR --hours 1 {flag}, whole process", f"{median(walls):.2f} s",
                   _fmt_runs(walls), "<= 1.0 s")]


def _peak_rss(work: pathlib.Path, hours: float) -> Process:
    return run_process(run_command(sample_mission_file(work), work / f"run-{hours:g}h", hours=hours))


def memory_figures(work: pathlib.Path) -> list[Figure]:
    day, three = _peak_rss(work, 24.0), _peak_rss(work, 72.0)
    return [Figure("peak RSS, heliotrope run 24 h", f"{day.max_rss_mib:.0f} MiB", f"{day.wall_s:.1f} s wall"),
            Figure("peak RSS, heliotrope run 72 h", f"{three.max_rss_mib:.0f} MiB", f"{three.wall_s:.1f} s wall"),
            Figure("peak RSS ratio 72 h / 24 h", f"{three.max_rss_mib / day.max_rss_mib:.2f}", "", "<= 1.2")]


def long_figures(work: pathlib.Path) -> list[Figure]:
    day = _peak_rss(work, 24.0)
    try:
        month = _peak_rss(work, 720.0)
    except BenchError as e:
        return [Figure("30-day heliotrope run", "FAILED", str(e).splitlines()[0], "completes")]
    loop = run_summary(work / "run-720h")["wall_time_s"]
    return [Figure("30-day heliotrope run", "completes", f"{month.wall_s:.0f} s wall, loop {loop:.0f} s", "completes"),
            Figure("peak RSS, 30 days / 24 h", f"{month.max_rss_mib / day.max_rss_mib:.2f}",
                   f"{month.max_rss_mib:.0f} / {day.max_rss_mib:.0f} MiB")]


def mc_figures(work: pathlib.Path, runs: int = 4, workers: int = 2) -> list[Figure]:
    from heliotrope import mc

    if not MC_SCENARIO.is_file():
        return [Figure("Monte Carlo throughput", "skipped", f"{MC_SCENARIO} not found")]
    df = mc.run_campaign(str(MC_SCENARIO), runs, executor=workers, out=work / "mc", hours=24.0)
    c = df.attrs["campaign"]
    return [Figure(f"Monte Carlo, {runs} dispersed 24 h runs on {c['workers']} workers",
                   f"{c['runs_per_minute']:.2f} runs/min", f"{c['elapsed_s']:.1f} s wall, "
                   f"{100 * c['overhead_fraction']:.1f} % overhead")]


def propagate_figures(repeats: int) -> list[Figure]:
    import heliotrope
    from heliotrope.cli import _tumbling_state  # the state `heliotrope demo` propagates

    sc = heliotrope.Spacecraft.reference()

    def once() -> float:
        s0 = _tumbling_state()
        t0 = time.perf_counter()
        heliotrope.dynamics.propagate(sc, s0, 86400.0, method="rk4", dt_s=0.1)
        return time.perf_counter() - t0

    wall = median(once() for _ in range(repeats))
    return [Figure("propagate 24 h torque-free, RK4 dt = 0.1 s, reference craft", f"{wall:.3f} s",
                   f"{wall / 864000 * 1e9:.0f} ns per step")]


def measure(only: Sequence[str] = DEFAULT_FIGURES, repeats: int = 3, baseline: pathlib.Path | None = None,
            on_figure: Callable[[Figure], object] | None = None) -> list[Figure]:
    """Measures the named figures (see the module doc) and returns them in order.

    ``on_figure`` is called with each figure as soon as it is known.
    """
    unknown = [n for n in only if n not in FIGURES]
    if unknown:
        raise ValueError(f"only: unknown figure(s) {', '.join(unknown)}; choose from {', '.join(FIGURES)}")
    if repeats < 1:
        raise ValueError(f"repeats: must be at least 1, found {repeats}")
    with tempfile.TemporaryDirectory(prefix="heliotrope-bench-") as tmp:
        work = pathlib.Path(tmp)
        makers: dict[str, Callable[[], list[Figure]]] = {
            "loop": lambda: loop_figures(repeats, baseline),
            "import": lambda: import_figures(repeats),
            "process": lambda: process_figures(repeats, work),
            "memory": lambda: memory_figures(work),
            "mc": lambda: mc_figures(work),
            "propagate": lambda: propagate_figures(repeats),
            "long": lambda: long_figures(work),
        }
        figures = []
        for name in FIGURES:
            if name in only:
                for fig in makers[name]():
                    figures.append(fig)
                    if on_figure is not None:
                        on_figure(fig)
        return figures


def main(only: Sequence[str] = DEFAULT_FIGURES, repeats: int = 3, baseline: pathlib.Path | None = None) -> None:
    """Prints the figures as they come, then as one table (the CLI's ``bench`` command)."""
    from rich.console import Console
    from rich.table import Table

    console = Console(width=None if sys.stdout.isatty() else 130)
    console.print(f"whole-run benchmarks: medians of {repeats} runs in child processes "
                  f"(machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f})")
    figures = measure(only, repeats, baseline, on_figure=lambda f: console.print(f"  {f.name}: {f.value}  {f.runs}"))
    table = Table(title="heliotrope bench")
    for col in ("figure", "median", "runs", "target (issue 13)"):
        table.add_column(col)
    for f in figures:
        table.add_row(f.name, f.value, f.runs, f.target)
    console.print(table)


__all__ = ["BenchError", "DEFAULT_FIGURES", "FIGURES", "Figure", "Process", "heliotrope_command", "main", "measure",
           "median", "run_command", "run_process", "run_summary", "sample_mission_file"]
