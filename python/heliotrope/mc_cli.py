"""The ``heliotrope mc`` and ``heliotrope mc-report`` commands (added to the CLI by :func:`register`).

Also runnable alone: ``python -m heliotrope.mc_cli mc ...``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table


def _print_config_error(console: Console, e: Exception) -> None:
    console.print(f"[bold red]error:[/] {len(getattr(e, 'problems', []) or [1])} problem(s) in the scenario")
    for path, message in getattr(e, "problems", None) or [("", str(e))]:
        console.print(f"  [bold]{escape(path)}[/]: {escape(message)}" if path else f"  {escape(message)}")


def _fmt_s(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else (f"{m}m{s:02d}s" if m else f"{seconds:.1f}s")


def _print_report(console: Console, out: Path, report: Path) -> None:
    from heliotrope import mc

    stats = json.loads((report.parent / "stats.json").read_text())
    table = Table(title=f"{out}: {stats['ok']} ok, {stats['failed']} failed "
                        "(2/3-sigma: 95.45 %/99.73 % quantiles on the worse side, 95 % CI)")
    for col in ("metric", "worse", "mean", "2-sigma [CI]", "3-sigma [CI]", "worst run (seed)"):
        table.add_column(col)
    for key in mc.KEY_METRICS:
        s = stats["stats"].get(key)
        if not s or not s["n"]:
            continue
        cells = [f"{mc._fmt(s[n]['value'])} [{mc._fmt(s[n]['ci_low'])}, {mc._fmt(s[n]['ci_high'])}]"
                 for n in ("2sigma", "3sigma")]
        w = stats["worst"].get(key) or [{}]
        table.add_row(key, s["worse"], mc._fmt(s["mean"]), *map(escape, cells),
                      f"{w[0].get('run_id')} ({w[0].get('seed')})" if w[0] else "")
    console.print(table)
    for f in stats["failed_runs"][:10]:
        console.print(f"[red]failed[/] run {f['run_id']} (seed {f['seed']}): {escape(str(f['error']))}")
    if len(stats["failed_runs"]) > 10:
        console.print(f"... and {len(stats['failed_runs']) - 10} more failed runs (see {report})")
    console.print(f"report: {report}  (replay a run: heliotrope run --mc-run {out} ID)")


def mc_command(
    scenario: Path = typer.Argument(..., help="Scenario TOML with [[dispersion]] tables.", exists=True,
                                    dir_okay=False),
    runs: int = typer.Option(..., "--runs", min=1, help="Number of runs (run ids 0 .. N-1)."),
    out: Path = typer.Option(..., "--out", help="Campaign directory: campaign.json, runs/*.parquet, report/."),
    hours: Optional[float] = typer.Option(None, "--hours", help="Simulated duration of each run [h] "
                                          "(default: the scenario's)."),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, help="Local worker processes "
                                          "(default: one per core)."),
    dask: Optional[str] = typer.Option(None, "--dask", help="Run on Dask: tcp://HOST:PORT of a scheduler, "
                                       "a scheduler file, or local:N for a LocalCluster on 127.0.0.1."),
    resume: bool = typer.Option(False, "--resume", help="Continue the campaign in --out: compute only "
                                "the runs it lacks."),
    seed: int = typer.Option(0, "--seed", min=0, help="Campaign seed; run i's seed is a pure function "
                             "of (seed, i)."),
    batch_size: Optional[int] = typer.Option(None, "--batch-size", min=1, help="Runs per Parquet file "
                                             "and per Dask task (default: up to 8)."),
    report: bool = typer.Option(True, "--report/--no-report", help="Write OUT/report/ at the end."),
    runner: str = typer.Option("heliotrope.mission:run_summary", "--runner", hidden=True,
                               help="module:function computing one case's summary (testing)."),
) -> None:
    """Monte Carlo campaign: N dispersed runs of SCENARIO, results in OUT/runs/ (Parquet)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    import heliotrope
    from heliotrope import mc

    console = Console()
    err_console = Console(stderr=True)
    if workers is not None and dask:
        err_console.print("[bold red]error:[/] give --workers (local processes) or --dask (a cluster), not both")
        raise typer.Exit(2)
    try:
        scen = mc.load_scenario(scenario)
        executor = mc.make_executor(workers=workers, dask=dask)
    except heliotrope.ConfigError as e:
        _print_config_error(err_console, e)
        raise typer.Exit(2) from None
    except (OSError, ValueError) as e:
        err_console.print(f"[bold red]error:[/] {escape(str(e))}")
        raise typer.Exit(2) from None

    columns = (TextColumn("[bold]runs"), BarColumn(), MofNCompleteColumn(),
               TextColumn("[red]{task.fields[failed]} failed[/] {task.fields[retries]} retried"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=err_console, transient=False, refresh_per_second=2) as bar:
        task_id = bar.add_task("runs", total=runs, failed=0, retries=0)
        first: dict[str, int] = {}

        def on_progress(p: mc.CampaignProgress) -> None:
            if not first:      # runs found on --resume do not count towards the speed (ETA)
                first["done"] = p.done
                bar.reset(task_id, total=runs, completed=p.done, failed=p.failed, retries=p.retries)
                return
            bar.update(task_id, completed=p.done, failed=p.failed, retries=p.retries)

        try:
            try:
                df = mc.run_campaign(scen, runs, executor=executor, out=out, seed=seed, hours=hours,
                                     resume=resume, runner=runner, batch_size=batch_size, progress=on_progress)
            finally:
                executor.close()
        except heliotrope.ConfigError as e:
            bar.stop()
            _print_config_error(err_console, e)
            raise typer.Exit(2) from None
        except mc.CampaignMismatch as e:
            bar.stop()
            err_console.print(f"[bold red]error:[/] {escape(str(e))}")
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            bar.stop()
            err_console.print(f"interrupted: finished runs are saved in {out / 'runs'}; continue with --resume")
            raise typer.Exit(130) from None
    c = df.attrs["campaign"]
    n_ok = int((df["status"] == "ok").sum())
    console.print(f"{len(df)} runs recorded in {out / 'runs'} ({n_ok} ok, {len(df) - n_ok} failed; "
                  f"{c['computed']} computed now, {c['found']} found, {c['retries']} retries)")
    if c["computed"]:
        per_run = c["per_run_overhead_fraction"]
        console.print(f"throughput {c['runs_per_minute']:.2f} runs/min on {c['workers']} workers in "
                      f"{_fmt_s(c['elapsed_s'])}; overhead beyond the runner {100 * c['overhead_fraction']:.1f} % "
                      f"of worker time" + (f" ({100 * per_run:.1f} % per run after {c['startup_s']:.1f} "
                                           "worker-s of start-up)" if c["startup_s"] and per_run == per_run else ""))
    if report:
        _print_report(console, out, mc.write_report(out))


def mc_report_command(
    out: Path = typer.Argument(..., help="Campaign directory written by `heliotrope mc`.", exists=True,
                               file_okay=False),
) -> None:
    """Histograms, empirical CDFs and 2/3-sigma values (with confidence intervals) of a campaign."""
    from heliotrope import mc

    console = Console()
    try:
        report = mc.write_report(out)
    except FileNotFoundError as e:
        Console(stderr=True).print(f"[bold red]error:[/] {escape(str(e))}")
        raise typer.Exit(2) from None
    _print_report(console, out, report)


def register(app: typer.Typer) -> None:
    """Adds ``mc`` and ``mc-report`` to ``app``."""
    app.command("mc")(mc_command)
    app.command("mc-report")(mc_report_command)


def main() -> None:
    app = typer.Typer(add_completion=False, no_args_is_help=True, help="Monte Carlo campaigns.")
    register(app)
    app()


if __name__ == "__main__":
    sys.exit(main())
