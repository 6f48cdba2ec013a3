"""Whole-run benchmarks: mission-loop wall time, start-up, whole-process time, peak memory and
Monte Carlo throughput (``heliotrope bench``; ``make bench`` prints them after the criterion
micro-benchmarks).

Each figure is measured in child processes, the median of ``repeats`` runs; runs of figures that
are compared (the baseline against this build) are interleaved, and every ratio is taken between
figures of one invocation, so a busy moment on a shared machine moves both sides alike.

Figures (``--only NAME``, repeatable; ``long`` runs only when named):

- ``loop``: the mission loop of the 24 h default (``wall_time_s``, and the CPU time of the
  ``mission.run`` call), per run and per simulated day;
  with ``baseline`` (the ``site-packages`` folder of another build, see ``make bench-baseline``)
  that build's loop too, interleaved, and the speed-up.
- ``import``: ``python -c "import heliotrope"``.
- ``process``: ``heliotrope run SCENARIO --out DIR --hours 1 --no-figures`` as a whole process.
- ``memory``: peak RSS of 24 h and 72 h ``heliotrope run`` processes and their ratio.
- ``mc``: Monte Carlo throughput, 24 h dispersed runs per minute on 2 local workers.
- ``propagate``: 24 h torque-free RK4 propagation of the reference craft from Python.
- ``peers``: ``bench/peers.py`` (``make bench-peers``, which installs Basilisk into ``.venv-peers``):
  Basilisk's loop and whole process over heliotrope's on the equivalent configuration.
- ``long``: a 30-day ``heliotrope run``: whether it completes, its wall time and peak RSS.

``peers`` and ``long`` run only when named (minutes each); :func:`main` lists every issue-13 figure
it did not measure with the command that does.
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

FIGURES = ("loop", "import", "process", "memory", "mc", "propagate", "peers", "long")
DEFAULT_FIGURES = tuple(f for f in FIGURES if f not in ("peers", "long"))
FAILED = "FAILED"
_ROOT = pathlib.Path(__file__).resolve().parents[2]
MC_SCENARIO = _ROOT / "examples" / "scenarios" / "monte_carlo.toml"
PEERS_SCRIPT = _ROOT / "bench" / "peers.py"
PEERS_PYTHON = _ROOT / ".venv-peers" / "bin" / "python"
#: The issue-13 figures a run may leave out, and the command that measures each.
NOT_MEASURED = {
    "baseline": ("mission loop speed-up over 5bad8bf", "make bench-baseline (builds 5bad8bf once; make bench then includes it)"),
    "peers": ("Basilisk / heliotrope, loop and whole process", "make bench-peers (installs Basilisk; make bench then includes it)"),
    "long": ("30-day heliotrope run, peak RSS over 24 h", "make bench-long"),
}

# The child that times one mission loop: `python -c _LOOP_CHILD [SCENARIO [HOURS]]` (default: the
# embedded default as configured). Prints the package it ran, the CPU time of the `mission.run` call
# and the run's summary (its `wall_time_s` is the loop's wall time).
_LOOP_CHILD = """
import json, sys, time
import heliotrope
from heliotrope import mission
scenario = mission.load_scenario(sys.argv[1]) if len(sys.argv) > 1 else mission.default_scenario()
hours = float(sys.argv[2]) if len(sys.argv) > 2 else None
t0 = time.process_time()
r = mission.run(scenario, hours=hours)
cpu_s = time.process_time() - t0
print(json.dumps({"package": heliotrope.__file__, "cpu_s": cpu_s, "summary": r.summary}))
"""


class BenchError(RuntimeError):
    """A benchmarked command failed; the message holds the command and the end of its stderr."""


@dataclass(frozen=True)
class Process:
    """One finished child process: wall and CPU (user + system) time [s], peak resident set [MiB], stdout."""

    wall_s: float
    cpu_s: float
    max_rss_mib: float
    stdout: str


# Runs a command in a grandchild and writes its wall time and rusage to STATS: a child forked from a
# large process starts with that process's resident set as its own peak (Linux carries the peak of
# the memory map it had before exec), so the command is forked from this small helper instead.
_MEASURED_CHILD = """
import json, os, sys, time
t0 = time.perf_counter()
pid = os.fork()
if pid == 0:
    os.execvp(sys.argv[2], sys.argv[2:])
_, status, u = os.wait4(pid, 0)
with open(sys.argv[1], "w") as f:
    json.dump({"wall_s": time.perf_counter() - t0, "cpu_s": u.ru_utime + u.ru_stime, "max_rss_kib": u.ru_maxrss}, f)
code = os.waitstatus_to_exitcode(status)
sys.exit(code if code >= 0 else 128 - code)
"""


def run_process(cmd: Sequence[str], env: dict | None = None) -> Process:
    """Runs ``cmd`` to completion and measures it alone: wall time, CPU time and peak RSS of that
    process only (``wait4`` in a small helper that forks it)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err, \
            tempfile.NamedTemporaryFile("r", suffix=".json") as stats:
        code = subprocess.call([sys.executable, "-c", _MEASURED_CHILD, stats.name, *map(str, cmd)],
                               stdout=out, stderr=err, env=env)
        out.seek(0)
        err.seek(0)
        if code != 0:
            raise BenchError(f"`{' '.join(map(str, cmd))}` exited with {code}:\n{err.read()[-3000:]}")
        s = json.load(stats)
        return Process(s["wall_s"], s["cpu_s"], s["max_rss_kib"] / 1024.0, out.read())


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
    return any("--no-figures" in [*p.opts, *getattr(p, "secondary_opts", ())] for p in run.params)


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
class Loop:
    """One mission loop: its wall time (``wall_time_s``) and the CPU time of its ``mission.run`` call [s]."""

    wall_s: float
    cpu_s: float
    summary: dict


def mission_loop(scenario: pathlib.Path | None = None, hours: float | None = None,
                 package: pathlib.Path | None = None) -> Loop:
    """Runs one mission loop in a child process (the 24 h default when ``scenario`` is None), with the
    heliotrope package found in ``package`` (a ``site-packages`` folder) when given."""
    if scenario is None and hours is not None:
        raise ValueError("hours: give the scenario too (the default runs as configured)")
    args = [] if scenario is None else [str(scenario)] + ([] if hours is None else [f"{hours:g}"])
    env = None if package is None else os.environ | {"PYTHONPATH": str(package.resolve())}
    child = json.loads(run_process([sys.executable, "-c", _LOOP_CHILD, *args], env=env).stdout.splitlines()[-1])
    if package is not None and not child["package"].startswith(str(package.resolve())):
        raise BenchError(f"{package}: the child imported {child['package']} instead")
    return Loop(child["summary"]["wall_time_s"], child["cpu_s"], child["summary"])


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
    builds: dict[str, pathlib.Path | None] = {"this build": None}
    if baseline is not None:
        if not (baseline / "heliotrope").is_dir():
            raise BenchError(f"--baseline {baseline}: no heliotrope package there "
                             "(build it with `make bench-baseline`)")
        builds["baseline"] = baseline
    loops: dict[str, list[Loop]] = {name: [] for name in builds}
    for _ in range(repeats):
        for name, package in builds.items():
            loops[name].append(mission_loop(package=package))
    wall = {n: median(x.wall_s for x in v) for n, v in loops.items()}
    cpu = {n: median(x.cpu_s for x in v) for n, v in loops.items()}
    days = loops["this build"][0].summary["sim_duration_s"] / 86400.0
    figures = [Figure("mission loop, 24 h default: wall_time_s", f"{wall['this build']:.2f} s",
                      _fmt_runs([x.wall_s for x in loops["this build"]])),
               Figure("  the same, CPU time", f"{cpu['this build']:.2f} s",
                      _fmt_runs([x.cpu_s for x in loops["this build"]])),
               Figure("mission loop per simulated day (wall)", f"{wall['this build'] / days:.2f} s/day", "",
                      "<= 1.5 s/day")]
    if baseline is not None:
        figures += [Figure(f"baseline ({baseline}) loop: wall_time_s", f"{wall['baseline']:.2f} s",
                           _fmt_runs([x.wall_s for x in loops["baseline"]])),
                    Figure("  the same, CPU time", f"{cpu['baseline']:.2f} s",
                           _fmt_runs([x.cpu_s for x in loops["baseline"]])),
                    Figure("loop speed-up over the baseline, wall (CPU)",
                           f"{wall['baseline'] / wall['this build']:.2f}x ({cpu['baseline'] / cpu['this build']:.2f}x)",
                           "", ">= 4x over 5bad8bf")]
    return figures


def _wall_and_cpu(name: str, runs: Sequence[Process], target: str, digits: int) -> list[Figure]:
    """A process figure's wall time and, on the next line, its CPU time (which a loaded machine
    stretches much less)."""
    walls, cpus = [r.wall_s for r in runs], [r.cpu_s for r in runs]
    return [Figure(name, f"{median(walls):.{digits}f} s", _fmt_runs(walls, digits=digits), target),
            Figure("  the same, CPU time", f"{median(cpus):.{digits}f} s", _fmt_runs(cpus, digits=digits))]


def import_figures(repeats: int) -> list[Figure]:
    runs = [run_process([sys.executable, "-c", "import heliotrope"]) for _ in range(max(repeats, 5))]
    return _wall_and_cpu('python -c "import heliotrope"', runs, "<= 0.3 s", 3)


def process_figures(repeats: int, work: pathlib.Path) -> list[Figure]:
    scenario = sample_mission_file(work)
    runs = [run_process(run_command(scenario, work / f"run-1h-{i}", hours=1.0)) for i in range(repeats)]
    flag = "--no-figures" if _run_has_no_figures() else "(figures: this CLI has no --no-figures)"
    return _wall_and_cpu(f"heliotrope run SCENARIO --out DIR --hours 1 {flag}, whole process", runs, "<= 1.0 s", 2)


def _peak_rss(work: pathlib.Path, hours: float) -> Process:
    return run_process(run_command(sample_mission_file(work), work / f"run-{hours:g}h", hours=hours))


def memory_figures(work: pathlib.Path) -> list[Figure]:
    day, three = _peak_rss(work, 24.0), _peak_rss(work, 72.0)
    return [Figure("peak RSS, heliotrope run 24 h", f"{day.max_rss_mib:.0f} MiB", f"{day.wall_s:.1f} s wall"),
            Figure("peak RSS, heliotrope run 72 h", f"{three.max_rss_mib:.0f} MiB", f"{three.wall_s:.1f} s wall"),
            Figure("peak RSS ratio 72 h / 24 h", f"{three.max_rss_mib / day.max_rss_mib:.2f}", "", "<= 1.2")]


def long_figures(work: pathlib.Path) -> list[Figure]:
    day = _peak_rss(work, 24.0)
    month = _peak_rss(work, 720.0)
    loop = run_summary(work / "run-720h")["wall_time_s"]
    return [Figure("30-day heliotrope run", "completes", f"{month.wall_s:.0f} s wall, loop {loop:.0f} s", "completes"),
            Figure("peak RSS, 30 days / 24 h", f"{month.max_rss_mib / day.max_rss_mib:.2f}",
                   f"{month.max_rss_mib:.0f} / {day.max_rss_mib:.0f} MiB")]


def peers_figures(repeats: int, work: pathlib.Path) -> list[Figure]:
    """``bench/peers.py`` on the sample mission: Basilisk's times over heliotrope's."""
    if not PEERS_SCRIPT.is_file():
        raise BenchError(f"{PEERS_SCRIPT} not found (peers run from a checkout)")
    if not PEERS_PYTHON.exists():
        raise BenchError(f"{PEERS_PYTHON} not found: make bench-peers installs Basilisk there")
    summary = work / "peers.json"
    run_process([sys.executable, str(PEERS_SCRIPT), "--repeats", str(repeats), "--summary-json", str(summary)])
    doc = json.loads(summary.read_text())
    figures = []
    for row, target in (("mission loop, wall (s)", ">= 20x"), ("whole process, wall (s)", "printed")):
        m = doc["medians"][row]
        figures.append(Figure(f"Basilisk / heliotrope, {row.split(',')[0]} ({doc['hours']:g} h)",
                              f"{m['Basilisk'] / m['heliotrope']:.1f}x",
                              f"{m['Basilisk']:.2f} / {m['heliotrope']:.2f} s", target))
    return figures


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

    ``on_figure`` is called with each figure as soon as it is known. A figure whose runs fail is
    returned with the value ``FAILED`` and the error; the others are still measured.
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
            "peers": lambda: peers_figures(repeats, work),
            "long": lambda: long_figures(work),
        }
        figures = []
        for name in FIGURES:
            if name in only:
                try:
                    made = makers[name]()
                except (BenchError, ValueError) as e:   # a failed figure is reported; the others still run
                    made = [Figure(name, FAILED, " ".join(str(e).split())[:300])]
                for fig in made:
                    figures.append(fig)
                    if on_figure is not None:
                        on_figure(fig)
        return figures


def main(only: Sequence[str] = DEFAULT_FIGURES, repeats: int = 3, baseline: pathlib.Path | None = None) -> None:
    """Prints the figures as they come, then as one table (the CLI's ``bench`` command)."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console(width=None if sys.stdout.isatty() else 130)
    console.print(f"whole-run benchmarks: medians of {repeats} runs in child processes "
                  f"(machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f})")
    figures = measure(only, repeats, baseline,
                      on_figure=lambda f: console.print(escape(f"  {f.name}: {f.value}  {f.runs}")))
    table = Table(title="heliotrope bench")
    for col in ("figure", "median", "runs", "target (issue 13)"):
        table.add_column(col)
    for f in figures:
        table.add_row(*map(escape, (f.name, f.value, f.runs, f.target)))
    left_out = {"baseline": baseline is None or "loop" not in only, "peers": "peers" not in only, "long": "long" not in only}
    for key, (name, command) in NOT_MEASURED.items():
        if left_out[key]:
            table.add_row(*map(escape, (name, "not measured here", command, "")))
    console.print(table)
    failed = [f.name for f in figures if f.value == FAILED]
    if failed:
        raise BenchError(f"{len(failed)} figure(s) failed: {', '.join(failed)}")


__all__ = ["BenchError", "DEFAULT_FIGURES", "FAILED", "FIGURES", "NOT_MEASURED", "Figure", "Loop", "Process", "heliotrope_command",
           "main", "measure", "median", "mission_loop", "run_command", "run_process", "run_summary",
           "sample_mission_file"]
