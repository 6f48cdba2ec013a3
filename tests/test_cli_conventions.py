"""The command line's conventions, as a newcomer meets them (issue 14) and as a reliability engineer
attacks them (the CLI side of issue 12): output directories checked before any simulation,
results on stdout and diagnostics on stderr, exit statuses 0/2/3/130, help that keeps its
brackets, tables that fit the terminal, and campaign settings refused up front."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT

if str(ROOT) not in sys.path:          # `tests.mc_fake` is imported by its dotted path, here and in workers
    sys.path.insert(0, str(ROOT))

import heliotrope  # noqa: E402
from heliotrope import mc, mission  # noqa: E402
from tests import mc_fake  # noqa: E402

SAMPLE = ROOT / "examples" / "scenarios" / "sample_mission.toml"
MONTE_CARLO = ROOT / "examples" / "scenarios" / "monte_carlo.toml"
DISPERSION = '\n[[dispersion]]\npath = "spacecraft.body[0].mass_kg"\nkind = "scale_normal"\nsigma = 0.05\n'


@pytest.fixture
def campaign_file(tmp_path):
    """The sample mission with one dispersion (a campaign scenario whatever monte_carlo.toml holds)."""
    path = tmp_path / "campaign.toml"
    path.write_text(SAMPLE.read_text() + DISPERSION)
    return path


def cli(*args, columns=120, timeout=600, **kw):
    env = {**os.environ, "COLUMNS": str(columns), "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "heliotrope", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, env=env, timeout=timeout, **kw)


def clean_error(res, code=2, *needles):
    """Exit ``code``, the message on stderr, nothing on stdout, no traceback."""
    assert res.returncode == code, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr + res.stdout
    assert res.stdout == ""
    for n in needles:
        assert n in res.stderr, (n, res.stderr)


# ------------------------------------------------------------------ --out (issue 14 item 1)

def test_a_reused_out_is_refused_then_force_removes_only_heliotrope_outputs(tmp_path):
    out = tmp_path / "o"
    assert cli("compare", "--out", out, "--hours", "0.05", "--no-figures").returncode == 0
    assert (out / "telemetry_fixed.parquet").exists()
    (out / "notes.txt").write_text("mine")
    clean_error(cli("run", SAMPLE, "--out", out, "--hours", "0.05"), 2, "not empty", "--force")
    res = cli("run", SAMPLE, "--out", out, "--hours", "0.05", "--force", "--no-figures")
    assert res.returncode == 0, res.stderr
    assert not (out / "telemetry_fixed.parquet").exists() and not (out / "passes_fixed.parquet").exists()
    assert (out / "notes.txt").read_text() == "mine"                       # not ours: kept
    assert set(json.loads((out / "summary.json").read_text())["cases"]) == {"sun_track"}


@pytest.mark.parametrize("make_out", [
    lambda tmp: (tmp / "a_file").write_text("x") and tmp / "a_file",      # a file
    lambda tmp: (tmp / "f").write_text("x") and tmp / "f" / "sub",        # under a file
    lambda tmp: "/proc/heliotrope-out",                                   # a read-only file system
], ids=["file", "under-a-file", "unwritable"])
def test_an_unusable_out_is_an_error_before_any_simulation(tmp_path, make_out):
    out = make_out(tmp_path)
    t0 = time.perf_counter()
    res = cli("compare", "--out", out)                                   # 24 h if it ever started
    clean_error(res, 2, "--out")
    assert time.perf_counter() - t0 < 60, "the check must come before the simulation"
    assert "fixed" not in res.stderr                                      # no progress bar: nothing ran


def test_mc_out_needs_resume_or_force(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text(mc_fake.SCENARIO_TOML)
    out = tmp_path / "c"
    args = ("mc", scen, "--runs", 3, "--out", out, "--runner", mc_fake.RUNNER, "--workers", 1, "--no-report")
    assert cli(*args).returncode == 0
    clean_error(cli(*args), 2, "not empty", "--resume", "--force")
    res = cli(*args, "--resume")
    assert res.returncode == 0 and "0 computed now, 3 found" in res.stdout, res.stderr
    res = cli(*args, "--force", "--seed", 5)
    assert res.returncode == 0 and "3 computed now, 0 found" in res.stdout, res.stderr
    clean_error(cli(*args, "--force", "--resume"), 2, "not both")


# ------------------------------------------------------------------ streams, help, version (items 5, 6)

def test_results_on_stdout_progress_and_diagnostics_on_stderr(tmp_path):
    res = cli("run", SAMPLE, "--out", tmp_path / "o", "--hours", "0.05", "--no-figures")
    assert res.returncode == 0, res.stderr
    assert "Mission summary" in res.stdout and "Simulated duration" in res.stdout
    assert "sun_track" in res.stderr and "wrote" in res.stderr and "wrote" not in res.stdout
    assert "%" not in res.stdout.split("Mission summary")[0]               # no progress bar before the table


def test_help_keeps_brackets_and_shows_no_markup_or_type_tags():
    top = cli("-h")
    assert top.returncode == 0 and "``" not in top.stdout and "bench" in top.stdout
    for command in ("run", "compare", "mc", "mc-report", "demo", "bench", "examples"):
        text = cli(command, "--help").stdout
        assert "{" not in text.splitlines()[0], text                     # usage: SCENARIO.toml, not {SCENARIO.toml}
        assert "[[" not in text.splitlines()[0] and "<bool>" not in text
    assert "[[dispersion]] tables" in cli("mc", "-h").stdout
    assert "wall [s]" in cli("demo", "--hours", "0.01").stdout
    assert cli("--version").stdout.strip() == f"heliotrope {heliotrope.__version__}"


def test_the_readme_lists_every_command():
    text = (ROOT / "README.md").read_text()
    for command in ("run", "compare", "mc", "mc-report", "demo", "bench", "examples"):
        assert f"heliotrope {command}" in text, command
    assert "Spacecraft.reference()" in text


# ------------------------------------------------------------------ tables and numbers (items 7, 9)

def test_the_summary_table_formats_each_metric_with_its_unit(tmp_path):
    res = cli("run", SAMPLE, "--out", tmp_path / "o", "--hours", "0.05", "--no-figures")
    assert "0.05 h" in res.stdout and "e+0" not in res.stdout            # sim_duration_s as hours, not 1.8e+02
    assert "Star tracker valid" in res.stdout and "star_tracker_valid_fraction" not in res.stdout


def test_a_campaign_table_loses_nothing_on_a_narrow_terminal(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text(mc_fake.SCENARIO_TOML)
    res = cli("mc", scen, "--runs", 4, "--out", tmp_path / "c", "--runner", mc_fake.RUNNER, "--workers", 2,
              columns=80)
    assert res.returncode == 0, res.stderr
    df = mc.read_results(tmp_path / "c")
    for key in ("pointing_error_2sigma_deg", "pointing_error_max_deg", "attitude_knowledge_error_2sigma_deg"):
        assert key in res.stdout, key                                      # whole names, not 'pointing_er…'
    assert "…" not in res.stdout
    assert any(str(s) in res.stdout for s in df["seed"])                  # a whole 19-digit seed
    table = [line for line in res.stdout.splitlines() if any(c in line for c in "│┃┏┡└")]
    assert all(len(line) <= 80 for line in table)                          # a table only where it fits


def test_a_small_campaign_starts_no_more_workers_than_runs(tmp_path):
    scen = tmp_path / "s.toml"
    scen.write_text(mc_fake.SCENARIO_TOML)
    res = cli("mc", scen, "--runs", 2, "--out", tmp_path / "c", "--runner", mc_fake.RUNNER, "--workers", 500,
              "--no-report")
    assert res.returncode == 0, res.stderr
    assert "on 2 workers" in res.stdout


def test_bench_needs_at_least_one_repeat():
    clean_error(cli("bench", "--repeats", "0"), 2, "--repeats")


# ------------------------------------------------------------------ short and failed runs (items 2, 9)

def test_a_short_run_is_not_judged_against_the_paper_24_h(tmp_path):
    res = cli("run", SAMPLE, "--out", tmp_path / "o", "--hours", "0.25")
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "o" / "report.html").read_text()
    assert "0.25 h simulated" in text and "A run of 0.25 h" in text
    assert "FAIL" not in text and "Acceptance checks" not in text and "0.55°" not in text


def test_a_diverged_case_exits_3_and_its_report_says_so_first(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from heliotrope.cli import app

    real_run = mission.run

    def diverging(scenario=None, *, case=None, **kw):
        if case == "sun_track":
            raise heliotrope.DivergenceError("non-finite body rate at t = 12.3 s (wheel friction time constant "
                                             "below the step?)")
        return real_run(scenario, case=case, **kw)

    monkeypatch.setattr(mission, "run", diverging)
    res = CliRunner().invoke(app, ["compare", "--out", str(tmp_path / "o"), "--hours", "0.05", "--no-figures"])
    assert res.exit_code == 3, res.output
    doc = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert doc["cases"]["sun_track"]["status"] == "diverged"
    assert doc["cases"]["sun_track"]["max_body_rate_deg_s"] is None        # undefined, not 0.000
    assert doc["cases"]["fixed"]["sim_duration_s"] == 180.0                 # the other case still flew
    text = (tmp_path / "o" / "report.html").read_text()
    main = text[text.index("<main>"):]
    assert main.index("DIVERGED") < main.index("<h2>Summary") and "non-finite body rate" in main


# ------------------------------------------------------------------ examples and lazy imports (items 3, 4)

def test_examples_are_written_out_with_their_tree(tmp_path):
    res = cli("examples", tmp_path / "ex")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "ex" / "scenarios" / "monte_carlo.toml").read_text() == MONTE_CARLO.read_text()
    assert str(tmp_path / "ex" / "scenarios" / "sample_mission.toml") in res.stdout
    clean_error(cli("examples", tmp_path / "ex"), 2, "already holds", "--force")
    assert cli("examples", tmp_path / "ex", "--force").returncode == 0


def test_import_heliotrope_loads_submodules_lazily_and_no_heavy_library():
    code = ("import sys, heliotrope\n"
            "heavy = [m for m in ('pandas', 'matplotlib', 'pyarrow', 'dask', 'rich', 'typer') if m in sys.modules]\n"
            "assert not heavy, heavy\n"
            "assert 'heliotrope.mission' not in sys.modules\n"
            "for name in heliotrope.SUBMODULES:\n"
            "    getattr(heliotrope, name)\n"
            "assert callable(heliotrope.mc.run_campaign) and callable(heliotrope.mission.run)\n"
            "assert heliotrope.fsw.sun_tracking_angle and heliotrope.report.write_report\n"
            "assert set(heliotrope.SUBMODULES) <= set(dir(heliotrope))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_results_display_as_html_tables_in_a_notebook():
    r = mission.run(hours=0.05, case="fixed")
    html = r._repr_html_()
    assert html.startswith("<table>") and "Payload pointing error" in html and "fixed" in html
    df = mc.run_campaign(mc_fake.scenario(), 3, executor=mc.InlineExecutor(), runner=mc_fake.RUNNER)
    html = df._repr_html_()
    assert "3 runs, 3 ok, 0 failed" in html and "2-sigma" in html and "pointing_error" not in html.split("<tbody>")[0]


# ------------------------------------------------------------------ issue 12: demo, mc, run --mc-run

@pytest.mark.parametrize("hours", ["-1", "nan", "inf", "0", "1e9"])
def test_demo_refuses_durations_it_cannot_or_should_not_run(hours):
    clean_error(cli("demo", "--hours", hours), 2, "--hours")


def _interruptible() -> None:
    """In the child: Ctrl-C as in a terminal, even when the test runner was started with SIGINT
    ignored (a background job of a non-interactive shell)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_demo_stops_at_once_on_ctrl_c():
    env = {**os.environ, "COLUMNS": "120"}
    proc = subprocess.Popen([sys.executable, "-m", "heliotrope", "demo", "--hours", "200"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=_interruptible)
    time.sleep(3.0)
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stdout + stderr
    assert time.perf_counter() - t0 < 10 and "Traceback" not in stderr and "interrupted" in stderr


_ENDING_APP = """
import atexit, sys, threading, time, typer
from heliotrope import cli_conventions as conv
app = typer.Typer()
@app.command()
def main(how: str) -> None:
    def late() -> None:
        time.sleep(0.3)
        print("thread done", flush=True)
    threading.Thread(target=late).start()
    atexit.register(lambda: print("atexit ran"))
    print("buffered output", end="")
    if how == "exit3": raise typer.Exit(3)
    if how == "message": sys.exit("stopped: a message")
    if how == "bug": raise RuntimeError("a bug")
conv.run_app(app)
"""


@pytest.mark.parametrize("how, status", [("ok", 0), ("exit3", 3), ("message", 1), ("bug", 1)])
def test_the_process_ends_with_its_status_after_its_threads_atexit_and_output(how, status):
    """run_app ends the process with os._exit (no interpreter teardown): the status, the waits and
    the flushes the interpreter's own exit would give must all still be there."""
    res = subprocess.run([sys.executable, "-c", _ENDING_APP, how], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT / "python")}, timeout=60)
    assert res.returncode == status, res.stderr
    assert res.stdout.startswith("buffered output") and "thread done" in res.stdout and "atexit ran" in res.stdout
    assert ("stopped: a message" in res.stderr) == (how == "message")
    assert ("RuntimeError: a bug" in res.stderr) == (how == "bug")


@pytest.mark.parametrize("args, needle", [
    (("--hours", "0"), "--hours"), (("--hours", "-1"), "--hours"), (("--hours", "nan"), "--hours"),
    (("--dask", "foo"), "foo"), (("--dask", "local:0"), "local:0"), (("--dask", "tcp://127.0.0.1:9"), "127.0.0.1:9"),
    (("--runner", "nosuchmod:fn"), "nosuchmod"),
])
def test_bad_campaign_settings_are_refused_up_front(tmp_path, campaign_file, args, needle):
    t0 = time.perf_counter()
    res = cli("mc", campaign_file, "--runs", 2, "--out", tmp_path / "c", *args)
    clean_error(res, 2, needle)
    assert time.perf_counter() - t0 < 60
    assert not (tmp_path / "c" / "runs").exists()


@pytest.mark.parametrize("kwargs, needle", [
    (dict(hours=0), "hours"), (dict(hours=float("nan")), "hours"), (dict(runner="nosuchmod:fn"), "nosuchmod"),
    (dict(runs=2.7), "runs"), (dict(executor=0), "executor"), (dict(batch_size=0), "batch_size"),
    (dict(runs=-1), "runs"), (dict(seed=-3), "seed"),
])
def test_run_campaign_checks_its_settings_before_any_run(kwargs, needle):
    kwargs = {"runs": 2, **kwargs}
    with pytest.raises(ValueError, match=needle):
        mc.run_campaign(mc_fake.scenario(), executor=kwargs.pop("executor", mc.InlineExecutor()),
                        runner=kwargs.pop("runner", mc_fake.RUNNER), **kwargs)


def test_an_epoch_dispersion_beyond_the_calendar_is_a_config_error():
    s = mc_fake.scenario()
    s["dispersion"][-1] = {"path": "mission.epoch", "kind": "offset_normal", "sigma": 1e12}
    with pytest.raises(heliotrope.ConfigError) as info:
        mc.parse_dispersions(s)
    assert any(p.startswith("dispersion[7].sigma") for p, _ in info.value.problems), info.value.problems


def test_each_dispersed_scenario_is_validated_and_an_absurd_one_recorded_as_failed():
    s = mission.default_scenario()
    s["dispersion"] = [{"path": "spacecraft.body[0].mass_kg", "kind": "scale_normal", "sigma": 1e3}]
    disp = mc.parse_dispersions(s)
    masses = lambda seed: [mc.sample_run(disp, mc.run_seed(seed, i))["spacecraft.body[0].mass_kg"] for i in range(6)]
    valid = lambda m: 0 < m <= 1e6                                       # the bus mass's bounds
    seed = next(k for k in range(100) if valid(masses(k)[0]) and min(masses(k)) < 0)   # run 0 valid, another not
    df = mc.run_campaign(s, 6, seed=seed, hours=0.05, executor=mc.InlineExecutor())
    bad = df[[not valid(m) for m in masses(seed)]]
    assert len(bad) and (bad["status"] == "failed").all() and (bad["attempts"] == 1).all()   # not retried
    assert bad["error"].str.contains("invalid dispersed scenario: spacecraft.body\\[0\\].mass_kg").all()
    assert (df.loc[~df.index.isin(bad.index), "status"] == "ok").all()


def test_run_mc_run_refuses_a_non_campaign_an_unknown_run_and_a_second_scenario(tmp_path):
    clean_error(cli("run", "--mc-run", tmp_path, 0, "--out", tmp_path / "o"), 2, "not a campaign directory")
    mc.run_campaign(mc_fake.scenario(), 3, out=tmp_path / "c", executor=mc.InlineExecutor(), runner=mc_fake.RUNNER)
    clean_error(cli("run", "--mc-run", tmp_path / "c", 99, "--out", tmp_path / "o"), 2, "no run 99", "0 to 2")
    clean_error(cli("run", "--mc-run", tmp_path / "c", -1, "--out", tmp_path / "o"), 2, "no run -1")
    clean_error(cli("run", SAMPLE, "--mc-run", tmp_path / "c", 1, "--out", tmp_path / "o"), 2, "not both")
    assert not (tmp_path / "o").exists()


def test_a_run_that_saw_no_target_says_so_in_its_report(tmp_path):
    # A run that flies without a pass (one too short to see one) must be reported as such.
    import dataclasses

    from heliotrope import run_outputs

    r = mission.run(hours=0.05, case="fixed")
    blind = dataclasses.replace(r, passes=r.passes.iloc[:0])
    path = run_outputs.write(tmp_path, {"fixed": blind}, mission.default_scenario(), figures=False)
    text = path.read_text()
    assert "No target was visible during the run" in text and "--no-figures" in text


def test_a_run_too_short_for_a_pass_flies_towards_the_first_one(tmp_path):
    """--hours 0.01 and shorter: no pass falls in the run, so the flight software gets the first one
    after it to slew towards (the craft starts on it), and the run succeeds."""
    s = mission.default_scenario()
    s["mission"]["epoch"] = "2025-06-21T01:00:00Z"          # no pass within the first minute
    r = mission.run(s, hours=0.01, case="sun_track")
    assert r.summary["sim_duration_s"] == pytest.approx(36.0)
    assert len(r.passes) == 0 and r.summary["payload_duty_cycle"] == 0.0
    assert 0.0 <= r.summary["max_body_rate_deg_s"] < 1.6
    res = cli("run", str(SAMPLE), "--hours", "0.01", "--no-figures", "--out", tmp_path / "o")
    assert res.returncode == 0, res.stderr
