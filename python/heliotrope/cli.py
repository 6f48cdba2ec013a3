"""The ``heliotrope`` command line."""

from __future__ import annotations

import pathlib
import sys
import time
from contextlib import contextmanager
from typing import Optional

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

import heliotrope
from heliotrope import mission
from heliotrope.dynamics import State

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
console = Console()

from heliotrope.mc_cli import register as _register_mc  # noqa: E402  (the mc and mc-report commands)

_register_mc(app)

def _reference() -> heliotrope.Spacecraft:
    return heliotrope.Spacecraft.reference()


def _tumbling_state() -> State:
    """The reference craft tumbling slowly, arrays swinging freely, wheels near 300 rad/s."""
    return State(q_bi=[0.1, -0.3, 0.2, 0.9], omega_b=[0.02, -0.015, 0.03], theta=[0.3, -0.7],
                 theta_dot=[0.01, -0.02], wheel_speed=[300.0, -280.0, 310.0, -295.0])


def _drift(sc, s0: State, s1: State) -> tuple[float, float]:
    m0 = heliotrope.dynamics.momentum(sc, s0.q_bi / np.linalg.norm(s0.q_bi), s0.omega_b, s0.v_i, s0.theta,
                                      s0.theta_dot, s0.wheel_speed)
    m1 = heliotrope.dynamics.momentum(sc, s1.q_bi, s1.omega_b, s1.v_i, s1.theta, s1.theta_dot, s1.wheel_speed)
    return (float(np.linalg.norm(m1.h_sys_i - m0.h_sys_i) / np.linalg.norm(m0.h_sys_i)),
            float(abs(m1.kinetic_energy - m0.kinetic_energy) / m0.kinetic_energy))


@contextmanager
def _config_errors():
    """Bad scenarios print every problem and exit 2, without a traceback."""
    try:
        yield
    except heliotrope.ConfigError as e:
        console.print(f"[bold red]invalid scenario[/]: {len(e.problems)} problem(s)")
        for path, message in e.problems:
            console.print(f"  [yellow]{path or '(document)'}[/]: {message}")
        raise typer.Exit(2) from None
    except ValueError as e:
        console.print(f"[bold red]error[/]: {e}")
        raise typer.Exit(2) from None


def _run_cases(scenario: dict, cases, hours: Optional[float], seed: Optional[int] = None) -> dict:
    results = {}
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        for case in cases:
            task = bar.add_task(f"{case:>9}", total=1.0)
            r = mission.run(scenario, hours=hours, case=case, seed=seed,
                            progress=lambda f, t=task: bar.update(t, completed=f))
            bar.update(task, completed=1.0)
            results[r.case] = r
            if r.interrupted:
                console.print(f"[yellow]interrupted[/]: keeping {r.summary['sim_duration_s']:.0f} s of {case}")
                break
    return results


def _summary_table(results: dict) -> Table:
    table = Table(title="Mission summary")
    table.add_column("metric")
    for name in results:
        table.add_column(name, justify="right")
    for key in mission.SUMMARY_KEYS:
        table.add_row(key, *[("—" if r.summary.get(key) is None else f"{r.summary[key]:.4g}") for r in results.values()])
    return table


def _finish(out: pathlib.Path, results: dict, scenario: dict) -> None:
    """Writes the outputs, prints the summary; exit status 130 if the run was interrupted."""
    _write_outputs(out, results, scenario)
    console.print(_summary_table(results))
    console.print(f"wrote {out}/summary.json, {out}/report.html and {out}/replay.html")
    if any(r.interrupted for r in results.values()):
        raise typer.Exit(130)


def _write_outputs(out: pathlib.Path, results: dict, scenario: dict) -> None:
    from heliotrope import report

    out.mkdir(parents=True, exist_ok=True)
    for r in results.values():
        mission.write_case(r, out)
    mission.write_summary(out, results, scenario)
    first = next(iter(results.values()))
    figs = report.figures({n: r.telemetry for n, r in results.items()}, first.targets,
                          {n: r.passes for n, r in results.items()}, out)
    report.write_report(out, {n: r.summary for n, r in results.items()}, figs, scenario)
    _write_replay_and_interchange(out, {n: r.telemetry for n, r in results.items()}, first.targets, scenario)


def _write_replay_and_interchange(out: pathlib.Path, telemetry: dict, targets, scenario: dict) -> None:
    """replay.html and, per case, orbit_<case>.oem, attitude_<case>.aem and <case>.czml."""
    from heliotrope import interchange, replay

    replay.write_replay(out, telemetry, targets, scenario)
    interchange.write_case_files(out, telemetry, scenario, targets)


@app.command()
def run(scenario_path: Optional[pathlib.Path] = typer.Argument(None, metavar="SCENARIO.toml", help="Scenario file."),
        out: pathlib.Path = typer.Option(..., "--out", help="Output directory."),
        hours: Optional[float] = typer.Option(None, "--hours", help="Simulated duration [h] (default: the scenario's)."),
        mc_run: Optional[tuple[pathlib.Path, int]] = typer.Option(
            None, "--mc-run", metavar="DIR ID", help="Replay run ID of the Monte Carlo campaign in DIR.")) -> None:
    """Runs one case of a scenario: summary.json, Parquet telemetry, figures and report.html in OUT."""
    seed = None
    with _config_errors():
        if mc_run is not None:
            from heliotrope import mc

            case = mc.replay_case(*mc_run)
            scenario, seed = case.scenario, case.seed
            hours = hours if hours is not None else case.hours
        elif scenario_path is None:
            raise typer.BadParameter("give SCENARIO.toml or --mc-run DIR ID")
        else:
            scenario = mission.load_scenario(scenario_path)
        results = _run_cases(scenario, [scenario.get("mission", {}).get("arrays", "sun_track")], hours, seed)
    _finish(out, results, scenario)


@app.command()
def compare(scenario_path: Optional[pathlib.Path] = typer.Argument(None, metavar="[SCENARIO.toml]",
                                                                      help="Scenario file (default: the embedded sample mission)."),
            out: pathlib.Path = typer.Option(..., "--out", help="Output directory."),
            hours: Optional[float] = typer.Option(None, "--hours", help="Simulated duration [h] (default: the scenario's).")) -> None:
    """The fixed and the articulating case of one scenario, side by side."""
    with _config_errors():
        scenario = mission.load_scenario(scenario_path)
        results = _run_cases(scenario, mission.CASES, hours)
    _finish(out, results, scenario)


@app.command("replay")
def replay_command(out_dir: pathlib.Path = typer.Argument(..., metavar="DIR", help="Output directory of a run or compare.")) -> None:
    """Writes replay.html and the OEM/AEM/CZML files for an existing output directory."""
    from heliotrope import replay

    try:
        paths = replay.replay_directory(out_dir)
    except ValueError as e:
        console.print(f"[bold red]error[/]: {e}")
        raise typer.Exit(2) from None
    console.print("wrote " + ", ".join(str(p) for p in paths))


@app.command()
def demo(hours: float = typer.Option(1.0, help="Simulated duration [h].")) -> None:
    """Torque-free motion of the reference craft: momentum and energy drift."""
    sc = _reference()
    s0 = _tumbling_state()
    table = Table(title=f"Torque-free reference craft, {hours:g} h (joints free, wheels ~300 rad/s)")
    for col in ("integrator", "wall [s]", "|dh|/|h|", "|dT|/T"):
        table.add_column(col)
    for label, kwargs in (("RK4, dt = 0.1 s", dict(method="rk4", dt_s=0.1)),
                          ("DOP853, rtol = atol = 1e-13", dict(method="dop853", rtol=1e-13, atol=1e-13))):
        t0 = time.perf_counter()
        s1 = heliotrope.dynamics.propagate(sc, s0, hours * 3600.0, **kwargs)
        wall = time.perf_counter() - t0
        dh, de = _drift(sc, s0, s1)
        table.add_row(label, f"{wall:.3f}", f"{dh:.2e}", f"{de:.2e}")
    console.print(table)


@app.command()
def bench(repeats: int = typer.Option(3, min=1, help="Runs per figure (the median is printed)."),
          only: Optional[list[str]] = typer.Option(None, "--only", help="Figure to measure (repeatable): "
                                                   "loop, import, process, memory, mc, propagate, long."),
          baseline: Optional[pathlib.Path] = typer.Option(None, "--baseline", help="site-packages folder of "
                                                          "another build: its mission loop against this one's.")) -> None:
    """Whole-run benchmarks: mission loop, import, whole process, peak memory, Monte Carlo throughput."""
    from heliotrope import bench as _bench

    try:
        _bench.main(only or _bench.DEFAULT_FIGURES, repeats, baseline)
    except (_bench.BenchError, ValueError) as e:
        console.print(f"[bold red]error[/]: {e}")
        raise typer.Exit(1) from None


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        console.print("[yellow]interrupted[/]")
        sys.exit(130)
