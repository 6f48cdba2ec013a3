"""The heliotrope mc and heliotrope mc-report commands (added to the command line by register).

Also runnable alone: python -m heliotrope.mc_cli mc ...
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from heliotrope import cli_conventions as conv
from heliotrope.cli_conventions import EXIT_INTERRUPTED, InputError, guarded


def _fmt_s(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else (f"{m}m{s:02d}s" if m else f"{seconds:.1f}s")


def _print_report(out: Path, report: Path) -> None:
    """The campaign's statistics as a table on stdout (cells wrap to fit the terminal), the failed
    runs on stderr."""
    from heliotrope import mc

    stats = json.loads((report.parent / "stats.json").read_text())
    rows = []
    for key in mc.KEY_METRICS:
        s = stats["stats"].get(key)
        if not s or not s["n"]:
            continue
        cells = [f"{mc._fmt(s[n]['value'])} [{mc._fmt(s[n]['ci_low'])}, {mc._fmt(s[n]['ci_high'])}]"
                 for n in ("2sigma", "3sigma")]
        w = stats["worst"].get(key) or [{}]
        rows.append([key, s["worse"], mc._fmt(s["mean"]), *cells,
                     f"{w[0].get('run_id')} (seed {w[0].get('seed')})" if w[0] else ""])
    conv.print_rows(conv.out_console(), f"{out}: {stats['ok']} ok, {stats['failed']} failed (2/3-sigma: 95.45 %/"
                    "99.73 % quantiles on the worse side, 95 % CI)",
                    ["metric", "worse", "mean", "2-sigma [CI]", "3-sigma [CI]", "worst run"], rows)
    err = conv.err_console()
    for f in stats["failed_runs"][:10]:
        err.print(f"[red]failed[/] run {f['run_id']} (seed {f['seed']}): {conv.escape(f['error'])}")
    if len(stats["failed_runs"]) > 10:
        err.print(f"... and {len(stats['failed_runs']) - 10} more failed runs (see {conv.escape(report)})")
    err.print(f"report: {conv.escape(report)}  (replay a run: heliotrope run --mc-run {conv.escape(out)} ID "
              "--out DIR)")


@guarded
def mc_command(
    scenario: Path = typer.Argument(..., metavar="SCENARIO.toml", help="Scenario TOML with [[dispersion]] tables.",
                                    exists=True, dir_okay=False, show_default=False),
    runs: int = typer.Option(..., "--runs", min=1, metavar="N", help="Number of runs (run ids 0 .. N-1)."),
    out: Path = typer.Option(..., "--out", metavar="DIR", help="Campaign directory: campaign.json, "
                             "runs/*.parquet, report/ (must be empty unless --resume or --force)."),
    hours: Optional[float] = typer.Option(None, "--hours", metavar="H", callback=conv.check_hours,
                                          help="Simulated duration of each run in hours (default: the "
                                          "scenario's mission.duration_h)."),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, metavar="N", help="Local worker "
                                          "processes, at most (default: one per core; never more than runs)."),
    dask: Optional[str] = typer.Option(None, "--dask", metavar="ADDRESS", help="Run on Dask: tcp://HOST:PORT "
                                       "of a scheduler, a scheduler file, or local:N for a LocalCluster of "
                                       "N workers on 127.0.0.1."),
    resume: bool = typer.Option(False, "--resume", help="Continue the campaign in --out: compute only the "
                                "runs it lacks."),
    force: bool = typer.Option(False, "--force", help="Use a non-empty --out: first remove a previous "
                               "campaign's outputs there (other files are kept)."),
    seed: int = typer.Option(0, "--seed", min=0, metavar="S", help="Campaign seed; run i's seed is a pure "
                             "function of (seed, i)."),
    batch_size: Optional[int] = typer.Option(None, "--batch-size", min=1, metavar="N", help="Runs per "
                                             "Parquet file and per Dask task (default: up to 8)."),
    report: bool = typer.Option(True, "--report/--no-report", help="Write --out/report/ at the end."),
    runner: str = typer.Option("heliotrope.mission:run_summary", "--runner", hidden=True,
                               help="module:function computing one case's summary (testing)."),
) -> None:
    """Monte Carlo campaign: N dispersed runs of SCENARIO, results in --out/runs/ (Parquet)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    from heliotrope import mc, outdir

    if workers is not None and dask:
        raise InputError("give --workers (local processes) or --dask (a cluster), not both")
    if resume and force:
        raise InputError("give --resume (continue the campaign in --out) or --force (replace it), not both")
    if runs > mc.MAX_RUNS:
        raise InputError(f"--runs must be at most {mc.MAX_RUNS:,}, found {runs:,}")
    outdir.check(out, force=force or resume, hint="--resume continues the campaign there, --force removes it")
    scen = mc.load_scenario(scenario)
    try:
        mc.tasks.runner_path(runner)
        executor = mc.make_executor(workers=workers, dask=dask)
    except (TypeError, ValueError) as e:
        raise InputError(str(e)) from None
    outdir.prepare(out, force=force, patterns=outdir.CAMPAIGN_OUTPUTS, existing_ok=resume)

    err = conv.err_console()
    columns = (TextColumn("[bold]runs"), BarColumn(), MofNCompleteColumn(),
               TextColumn("[red]{task.fields[failed]} failed[/] {task.fields[retries]} retried"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=err, transient=False, refresh_per_second=2) as bar:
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
        except (mc.CampaignMismatch, OSError, TimeoutError) as e:    # a different campaign in --out,
            bar.stop()                                                # no cluster, a full disk
            raise InputError(str(e) or type(e).__name__) from None
        except KeyboardInterrupt:
            bar.stop()
            err.print(f"interrupted: finished runs are saved in {conv.escape(out / 'runs')}; continue with "
                      "--resume")
            raise typer.Exit(EXIT_INTERRUPTED) from None
    c = df.attrs["campaign"]
    n_ok = int((df["status"] == "ok").sum())
    stdout = conv.out_console()
    stdout.print(f"{len(df)} runs recorded in {conv.escape(out / 'runs')} ({n_ok} ok, {len(df) - n_ok} failed; "
                 f"{c['computed']} computed now, {c['found']} found, {c['retries']} retries)")
    if c["computed"]:
        per_run = c["per_run_overhead_fraction"]
        stdout.print(f"throughput {c['runs_per_minute']:.2f} runs/min on {c['workers']} workers in "
                     f"{_fmt_s(c['elapsed_s'])}; overhead beyond the runner {100 * c['overhead_fraction']:.1f} % "
                     f"of worker time" + (f" ({100 * per_run:.1f} % per run after {c['startup_s']:.1f} "
                                          "worker-s of start-up)" if c["startup_s"] and per_run == per_run else ""))
    if report:
        _print_report(out, mc.write_report(out))


@guarded
def mc_report_command(
    out: Path = typer.Argument(..., metavar="DIR", help="Campaign directory written by heliotrope mc.",
                               exists=True, file_okay=False, show_default=False),
) -> None:
    """Histograms, empirical CDFs and 2/3-sigma values (with confidence intervals) of a campaign."""
    from heliotrope import mc

    try:
        report = mc.write_report(out)
    except FileNotFoundError as e:
        raise InputError(str(e)) from None
    _print_report(out, report)


def register(app: typer.Typer) -> None:
    """Adds mc and mc-report to app."""
    app.command("mc", cls=conv.Command)(mc_command)
    app.command("mc-report", cls=conv.Command)(mc_report_command)


def main() -> None:
    app = typer.Typer(add_completion=False, no_args_is_help=True, help="Monte Carlo campaigns.",
                      rich_markup_mode=None, pretty_exceptions_enable=False,
                      context_settings={"help_option_names": ["-h", "--help"]})
    register(app)
    conv.run_app(app)


if __name__ == "__main__":
    main()
