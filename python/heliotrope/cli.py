"""The heliotrope command line: mission runs, Monte Carlo campaigns, examples and benchmarks.

Results go to stdout, progress and diagnostics to stderr. Exit status: 0 success, 2 bad input
or arguments, 3 a diverged simulation, 130 interrupted (Ctrl-C), 1 an internal error.
"""

from __future__ import annotations

import math
import pathlib
import threading
import time
from typing import Optional

import typer

import heliotrope
from heliotrope import cli_conventions as conv
from heliotrope.cli_conventions import EXIT_DIVERGED, EXIT_INTERRUPTED, InputError, guarded

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__, rich_markup_mode=None,
                  pretty_exceptions_enable=False, context_settings={"help_option_names": ["-h", "--help"]})

#: The longest torque-free demo [h] (RK4 at 0.1 s: about half a minute on one core).
DEMO_MAX_HOURS = 240.0


def _version(value: bool) -> None:
    if value:
        conv.out_console().print(f"heliotrope {heliotrope.__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    pass


HOURS = typer.Option(None, "--hours", metavar="H", callback=conv.check_hours,
                     help="Simulated duration in hours (default: the scenario's mission.duration_h).")
OUT = typer.Option(..., "--out", metavar="DIR", help="Output directory (must be empty, or see --force).")
FORCE = typer.Option(False, "--force", help="Use a non-empty --out: first remove the previous heliotrope "
                                            "outputs there (other files are kept).")
FIGURES = typer.Option(True, "--figures/--no-figures", help="Render the figures into report.html "
                                                            "(--no-figures: faster, for batch use).")


class _CaseBars:
    """The cases' progress bars on stderr. rich.progress takes 0.05 s to import, a twentieth of a
    1 h run: a thread imports it while the first case runs (the loop releases the GIL), and the
    bars appear at the first report after that import; a case that ends sooner waits for it."""

    def __init__(self) -> None:
        self._imported = threading.Event()
        self._progress = None
        self._fractions: dict[str, float] = {}    # of each case reported so far, in flight order
        self._tasks: dict[str, int] = {}
        threading.Thread(target=self._import, name="heliotrope-progress-import", daemon=True).start()

    def _import(self) -> None:
        try:
            import rich.progress  # noqa: F401
        finally:                  # a failed import is raised again by the main thread's own import
            self._imported.set()

    def update(self, case: str, fraction: float, *, wait: bool = False) -> None:
        """Shows ``case`` at ``fraction`` done (0-1); with ``wait``, even before the import ends."""
        self._fractions[case] = fraction
        if self._progress is None:
            if not (self._imported.wait() if wait else self._imported.is_set()):
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

            self._progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                      TextColumn("{task.percentage:>5.1f}%"), TimeElapsedColumn(),
                                      TimeRemainingColumn(), console=conv.err_console(), transient=False)
            self._progress.start()
        for name, done in self._fractions.items():
            if name not in self._tasks:
                self._tasks[name] = self._progress.add_task(f"{name:>9}", total=1.0)
            self._progress.update(self._tasks[name], completed=done)

    def print(self, case: str, message: str) -> None:
        """``message`` (rich markup) above the bars, ``case``'s among them."""
        self.update(case, self._fractions.get(case, 0.0), wait=True)
        self._progress.console.print(message)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()


def _run_cases(scenario: dict, cases, hours: Optional[float], stream_to: pathlib.Path,
               seed: Optional[int] = None) -> dict:
    """Flies each case with a progress bar on stderr; a diverged case is kept as a failure and the
    next case still runs, Ctrl-C stops after the case it interrupted. Each case's telemetry is
    streamed to ``stream_to/telemetry_CASE.parquet`` as it is recorded (none stays in memory)."""
    from heliotrope import mission, run_outputs

    results = {}
    bars = _CaseBars()
    try:
        for case in cases:
            try:
                r = mission.run(scenario, hours=hours, case=case, seed=seed,
                                progress=lambda f, c=case: bars.update(c, f),
                                telemetry_path=stream_to / f"telemetry_{case}.parquet")
            except heliotrope.DivergenceError as e:
                kept = getattr(e, "result", None)
                results[case] = kept if isinstance(kept, mission.MissionResult) else \
                    run_outputs.failed_case(case, str(e))
                bars.print(case, f"[bold red]diverged[/]: {conv.escape(case)}: {conv.escape(e)}")
                continue
            results[r.case] = r
            if r.interrupted:
                bars.print(case, f"[yellow]interrupted[/]: keeping {r.summary['sim_duration_s']:.0f} s of {case}")
                break
            bars.update(case, 1.0, wait=True)
    finally:
        bars.stop()
    return results


def _print_summary(results: dict) -> None:
    from heliotrope import metrics

    summaries = {name: r.summary for name, r in results.items()}
    rows = [[metrics.label(key), *(metrics.format_value(key, s.get(key)) for s in summaries.values())]
            for key in metrics.ordered_keys(summaries.values()) if key not in metrics.STATUS_KEYS]
    conv.print_rows(conv.out_console(), "Mission summary", ["metric", *summaries], rows)


def _fly(scenario: dict, cases, out: pathlib.Path, hours: Optional[float], force: bool, figures: bool,
         seed: Optional[int] = None) -> None:
    """The shared body of ``run`` and ``compare``: checks --out, flies the cases, writes every
    output, prints the summary; exit status 130 if interrupted, 3 if a case diverged."""
    from heliotrope import outdir, run_outputs

    outdir.check(out, force=force)
    outdir.prepare(out, force=force, patterns=outdir.MISSION_OUTPUTS)
    run_outputs.warm_up(figures)                   # overlaps the simulation, which releases the GIL
    results = _run_cases(scenario, cases, hours, out, seed)
    report = run_outputs.write(out, results, scenario, figures)
    _print_summary(results)
    conv.err_console().print(f"wrote {conv.escape(out)}: summary.json, Parquet telemetry, "
                             f"{'figures, ' if figures else ''}{conv.escape(report.name)}, replay.html, OEM/AEM/CZML")
    if any(r.interrupted for r in results.values()):
        raise typer.Exit(EXIT_INTERRUPTED)
    if any(run_outputs.status(r) == "diverged" for r in results.values()):
        raise typer.Exit(EXIT_DIVERGED)


@app.command(cls=conv.Command)
@guarded
def run(scenario_path: Optional[pathlib.Path] = typer.Argument(
            None, metavar="SCENARIO.toml", show_default=False,
            help="Scenario file (or give --mc-run instead)."),
        out: pathlib.Path = OUT, hours: Optional[float] = HOURS, force: bool = FORCE, figures: bool = FIGURES,
        mc_run: Optional[tuple[pathlib.Path, int]] = typer.Option(
            None, "--mc-run", metavar="DIR ID", show_default=False,
            help="Replay run ID of the Monte Carlo campaign in DIR, bit for bit.")) -> None:
    """One case of a scenario (its mission.arrays): summary.json, Parquet telemetry, figures and
    report.html in --out."""
    from heliotrope import mission

    seed = None
    if mc_run is not None:
        if scenario_path is not None:
            raise InputError("give SCENARIO.toml or --mc-run DIR ID, not both (a campaign run brings its "
                             "own scenario)")
        from heliotrope import mc

        try:
            case = mc.replay_case(*mc_run)
        except (OSError, ValueError) as e:
            raise InputError(str(e)) from None
        scenario, seed = case.scenario, case.seed
        hours = hours if hours is not None else case.hours
    elif scenario_path is None:
        raise InputError("give SCENARIO.toml or --mc-run DIR ID")
    else:
        scenario = mission.load_scenario(scenario_path)
    _fly(scenario, [scenario.get("mission", {}).get("arrays", "sun_track")], out, hours, force, figures, seed)


@app.command(cls=conv.Command)
@guarded
def compare(scenario_path: Optional[pathlib.Path] = typer.Argument(
                None, metavar="SCENARIO.toml", show_default=False,
                help="Scenario file (default: the embedded sample mission)."),
            out: pathlib.Path = OUT, hours: Optional[float] = HOURS, force: bool = FORCE,
            figures: bool = FIGURES) -> None:
    """The fixed and the articulating case of one scenario, side by side."""
    from heliotrope import mission

    scenario = mission.load_scenario(scenario_path)
    _fly(scenario, mission.CASES, out, hours, force, figures)


def _demo_hours(value: float) -> float:
    if not (math.isfinite(value) and 0 < value <= DEMO_MAX_HOURS):
        raise typer.BadParameter(f"must be a number of hours in (0, {DEMO_MAX_HOURS:g}], found {value}")
    return value


def _tumbling_state():
    """The reference craft tumbling slowly, arrays swinging freely, wheels near 300 rad/s."""
    from heliotrope.dynamics import State

    return State(q_bi=[0.1, -0.3, 0.2, 0.9], omega_b=[0.02, -0.015, 0.03], theta=[0.3, -0.7],
                 theta_dot=[0.01, -0.02], wheel_speed=[300.0, -280.0, 310.0, -295.0])


def _in_background(fn, *args, **kwargs):
    """Calls ``fn`` (native code that releases the GIL) in a thread, so that Ctrl-C reaches this
    one at once; returns its result or raises its exception."""
    box: dict = {}

    def target() -> None:
        try:
            box["value"] = fn(*args, **kwargs)
        except BaseException as e:  # noqa: BLE001 -- handed back to the caller
            box["error"] = e

    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.1)
    if "error" in box:
        raise box["error"]
    return box["value"]


@app.command(cls=conv.Command)
@guarded
def demo(hours: float = typer.Option(1.0, "--hours", metavar="H", callback=_demo_hours,
                                     help=f"Simulated duration in hours, at most {DEMO_MAX_HOURS:g}.")) -> None:
    """Torque-free motion of the reference craft: momentum and energy drift of RK4 and DOP853."""
    import numpy as np

    sc = heliotrope.Spacecraft.reference()
    s0 = _tumbling_state()

    def drift(s1) -> tuple[float, float]:
        m0 = heliotrope.dynamics.momentum(sc, s0.q_bi / np.linalg.norm(s0.q_bi), s0.omega_b, s0.v_i, s0.theta,
                                          s0.theta_dot, s0.wheel_speed)
        m1 = heliotrope.dynamics.momentum(sc, s1.q_bi, s1.omega_b, s1.v_i, s1.theta, s1.theta_dot, s1.wheel_speed)
        return (float(np.linalg.norm(m1.h_sys_i - m0.h_sys_i) / np.linalg.norm(m0.h_sys_i)),
                float(abs(m1.kinetic_energy - m0.kinetic_energy) / m0.kinetic_energy))

    rows = []
    for label, kwargs in (("RK4, dt = 0.1 s", dict(method="rk4", dt_s=0.1)),
                          ("DOP853, rtol = atol = 1e-13", dict(method="dop853", rtol=1e-13, atol=1e-13))):
        t0 = time.perf_counter()
        s1 = _in_background(heliotrope.dynamics.propagate, sc, s0, hours * 3600.0, **kwargs)
        wall = time.perf_counter() - t0
        dh, de = drift(s1)
        rows.append([label, f"{wall:.3f}", f"{dh:.2e}", f"{de:.2e}"])
    conv.print_rows(conv.out_console(), f"Torque-free reference craft, {hours:g} h (joints free, wheels ~300 rad/s)",
                    ["integrator", "wall [s]", "|dh|/|h|", "|dT|/T"], rows)


@app.command(cls=conv.Command)
@guarded
def examples(out: pathlib.Path = typer.Argument(..., metavar="DIR", help="Directory to write them into."),
             force: bool = typer.Option(False, "--force", help="Overwrite example files already there.")) -> None:
    """Writes the example files shipped with heliotrope (scenarios/: the sample mission, the Monte
    Carlo scenario and any others; spacecraft/) into DIR, keeping their tree."""
    from heliotrope import examples as shipped
    from heliotrope import outdir

    outdir.check(out, force=True, what="DIR")
    try:
        written = shipped.write(out, overwrite=force)
    except FileExistsError as e:
        raise InputError(f"{e} (--force overwrites them)") from None
    for path in written:
        conv.out_console().print(conv.escape(path))


@app.command(cls=conv.Command)
@guarded
def bench(repeats: int = typer.Option(3, "--repeats", min=1, metavar="N", help="Runs per figure (the median is printed)."),
          only: Optional[list[str]] = typer.Option(None, "--only", metavar="FIGURE", show_default=False,
                                                   help="Figure to measure (repeatable): loop, import, process, memory, "
                                                        "mc, propagate, peers, long."),
          also: Optional[list[str]] = typer.Option(None, "--with", metavar="FIGURE", show_default=False,
                                                   help="Figure to measure besides the default ones (repeatable): "
                                                        "peers, long."),
          baseline: Optional[pathlib.Path] = typer.Option(None, "--baseline", metavar="DIR", show_default=False,
                                                          help="site-packages folder of another build: its mission "
                                                               "loop against this one's.")) -> None:
    """Whole-run benchmarks: mission loop, import, whole process, peak memory, Monte Carlo throughput."""
    from heliotrope import bench as _bench

    try:
        _bench.main([*(only or _bench.DEFAULT_FIGURES), *(also or ())], repeats, baseline)
    except _bench.BenchError as e:
        conv.err_console().print(f"error: {conv.escape(e)}")
        raise typer.Exit(1) from None
    except ValueError as e:
        raise InputError(str(e)) from None


@app.command("replay", cls=conv.Command)
@guarded
def replay_command(out_dir: pathlib.Path = typer.Argument(..., metavar="DIR", help="Output directory of a run or compare.")) -> None:
    """Writes replay.html and the OEM/AEM/CZML files for an existing output directory."""
    from heliotrope import replay

    try:
        paths = replay.replay_directory(out_dir)
    except ValueError as e:
        raise InputError(str(e)) from None
    for path in paths:
        conv.out_console().print(conv.escape(path))


from heliotrope.mc_cli import register as _register_mc  # noqa: E402  (the mc and mc-report commands)

_register_mc(app)


def main() -> None:
    """Entry point of the heliotrope command."""
    conv.run_app(app)
