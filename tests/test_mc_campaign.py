"""Campaigns with the fake runner: determinism across executors, retries, resume, CLI and report."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT

if str(ROOT) not in sys.path:          # `tests.mc_fake` is imported by its dotted path, here and in workers
    sys.path.insert(0, str(ROOT))

from heliotrope import mc  # noqa: E402
from tests import mc_fake  # noqa: E402

SEED = 11


@pytest.fixture(scope="module")
def dask_local():
    """One LocalCluster (2 single-threaded worker processes on 127.0.0.1) for the module."""
    ex = mc.DaskExecutor("local:2")
    ex.open()
    yield ex
    ex.close()


def _same(a: pd.DataFrame, b: pd.DataFrame, skip=("wall_time_s",)) -> None:
    """Identical rows: floats bit for bit (wall_time_s aside, a measured time)."""
    assert list(a.columns) == list(b.columns)
    assert list(a["run_id"]) == list(b["run_id"])
    for c in a.columns:
        if c in skip:
            continue
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype == np.float64:
            assert y.dtype == np.float64, c
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), c
        else:
            assert [None if v is None or v is pd.NA else v for v in x] == \
                   [None if v is None or v is pd.NA else v for v in y], c


def test_same_metrics_on_1_worker_2_workers_and_dask(tmp_path, dask_local):
    s = mc_fake.scenario(sleep_s=0.005)
    n = 16
    one = mc.run_campaign(s, n, executor=mc.LocalExecutor(1), seed=SEED, runner=mc_fake.RUNNER, batch_size=1)
    two = mc.run_campaign(s, n, executor=mc.LocalExecutor(2, batch=3), seed=SEED, runner=mc_fake.RUNNER, batch_size=3,
                          out=tmp_path / "two")
    dsk = mc.run_campaign(s, n, executor=dask_local, seed=SEED, runner=mc_fake.RUNNER, batch_size=2)
    assert len(one) == n and (one["status"] == "ok").all()
    assert list(one["seed"]) == [mc.run_seed(SEED, i) for i in range(n)]
    _same(one, two)
    _same(one, dsk)
    _same(two, mc.read_results(tmp_path / "two"))            # what is on disk is what was returned
    for k in mc.SUMMARY_KEYS:
        assert k in one.columns and one[k].notna().all()
    assert one["pointing_error_2sigma_deg"].nunique() == n   # the dispersions do reach the runner
    # a recorded run replays exactly: its dispersed scenario and seed re-derived from campaign.json
    case = mc.replay_case(tmp_path / "two", 7)
    again = mc_fake.run_summary(case.scenario, hours=case.hours, seed=case.seed)
    row = two.set_index("run_id").loc[7]
    assert case.seed == row["seed"]
    assert all(again[k] == row[k] for k in mc.SUMMARY_KEYS if k != "wall_time_s")


def _kill_scenario(markers, kill, fail, fail_once):
    return mc_fake.scenario(sleep_s=0.01, marker_dir=str(markers), kill_seeds=[mc.run_seed(SEED, kill)],
                            fail_seeds=[mc.run_seed(SEED, fail)], fail_once_seeds=[mc.run_seed(SEED, fail_once)])


def test_killed_worker_costs_only_a_retry_local(tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    n = 12
    s = _kill_scenario(markers, kill=3, fail=2, fail_once=8)
    ex = mc.LocalExecutor(2, batch=3)     # run 3 opens the batch [3, 4, 5]: 4 and 5 go back to the queue
    seen = []
    df = mc.run_campaign(s, n, executor=ex, seed=SEED, runner=mc_fake.RUNNER, batch_size=3, out=tmp_path / "c",
                         progress=seen.append)
    ex.close()
    by = df.set_index("run_id")
    assert sorted(df["run_id"]) == list(range(n))
    assert (markers / f"killed-{mc.run_seed(SEED, 3)}").exists()       # the worker process did die
    assert by.loc[3, "status"] == "ok" and by.loc[3, "attempts"] == 2
    assert by.loc[8, "status"] == "ok" and by.loc[8, "attempts"] == 2  # a transient exception: retried
    assert by.loc[2, "status"] == "failed" and by.loc[2, "attempts"] == 2
    assert "deterministic failure" in by.loc[2, "error"] and np.isnan(by.loc[2, "dod_max"])
    others = by.drop(index=[2, 3, 8])
    assert (others["status"] == "ok").all() and (others["attempts"] == 1).all()
    c = mc_fake.calls(markers)
    assert len(c[mc.run_seed(SEED, 3)]) == 2
    assert all(len(c[mc.run_seed(SEED, i)]) == 1 for i in others.index)   # nobody else recomputed
    assert seen[-1].done == n and seen[-1].failed == 1 and seen[-1].retries == 3
    assert df.attrs["campaign"]["retries"] == 3


def test_killed_worker_costs_only_a_retry_dask(tmp_path, dask_local):
    markers = tmp_path / "markers"
    markers.mkdir()
    n = 8
    s = _kill_scenario(markers, kill=5, fail=2, fail_once=6)
    df = mc.run_campaign(s, n, executor=dask_local, seed=SEED, runner=mc_fake.RUNNER, batch_size=2)
    by = df.set_index("run_id")
    assert sorted(df["run_id"]) == list(range(n))
    assert (markers / f"killed-{mc.run_seed(SEED, 5)}").exists()
    assert by.loc[5, "status"] == "ok" and by.loc[5, "attempts"] == 2
    assert by.loc[2, "status"] == "failed" and "deterministic failure" in by.loc[2, "error"]
    assert (by.drop(index=[2])["status"] == "ok").all()
    # the batch that died with the worker is retried run by run; only its runs are computed again
    c = mc_fake.calls(markers)
    assert len(c[mc.run_seed(SEED, 5)]) == 2
    assert all(len(c[mc.run_seed(SEED, i)]) == 1 for i in (0, 1, 3, 7))
    assert all(by.loc[i, "attempts"] == 1 for i in (0, 1, 3, 7))


def _cli(*args, **kw):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "160"}
    return subprocess.Popen([sys.executable, "-m", "heliotrope.mc_cli", *map(str, args)], cwd=ROOT, env=env, **kw)


def test_resume_after_the_campaign_is_killed(tmp_path):
    markers = tmp_path / "markers"
    markers.mkdir()
    scen = tmp_path / "scenario.toml"
    scen.write_text(mc_fake.SCENARIO_TOML + mc_fake.fake_table_toml(sleep_s=0.12, marker_dir=str(markers)))
    out = tmp_path / "campaign"
    n = 30
    proc = _cli("mc", scen, "--runs", n, "--out", out, "--workers", "1", "--batch-size", "2", "--seed", SEED,
                "--no-report", "--runner", mc_fake.RUNNER, start_new_session=True,
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while len(list((out / "runs").glob("*.parquet"))) < 4:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the campaign wrote nothing"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)            # the CLI and its worker: the whole process group
        proc.wait()
        proc.stderr.close()
    before = mc.read_results(out)
    assert 8 <= len(before) < n                          # killed partway
    assert before["run_id"].is_unique
    calls_before = {p.name for p in markers.glob("call-*")}

    ex = mc.LocalExecutor(2)
    df = mc.run_campaign(mc.load_scenario(scen), n, executor=ex, out=out, seed=SEED, resume=True,
                         runner=mc_fake.RUNNER, batch_size=2)
    ex.close()
    assert len(df) == n and sorted(df["run_id"]) == list(range(n))
    on_disk = mc.read_results(out)
    assert len(on_disk) == n and on_disk["run_id"].is_unique
    assert df.attrs["campaign"]["found"] == len(before) and df.attrs["campaign"]["computed"] == n - len(before)
    new_calls = {p.name for p in markers.glob("call-*")} - calls_before
    recomputed = {int(name.split("-")[1]) for name in new_calls} & set(before["seed"])
    assert not recomputed, f"finished runs computed again: {recomputed}"
    _same(before, on_disk[on_disk["run_id"].isin(before["run_id"])].reset_index(drop=True))
    assert not list((out / "runs").glob(".*"))        # no temporaries left behind

    # a finished campaign resumed again computes nothing; a different campaign in the same place is refused
    again = mc.run_campaign(mc.load_scenario(scen), n, executor=mc.InlineExecutor(), out=out, seed=SEED,
                            resume=True, runner=mc_fake.RUNNER)
    assert again.attrs["campaign"]["computed"] == 0 and len(again) == n
    with pytest.raises(mc.CampaignMismatch, match="campaign_seed"):
        mc.run_campaign(mc.load_scenario(scen), n, executor=mc.InlineExecutor(), out=out, seed=SEED + 1,
                        resume=True, runner=mc_fake.RUNNER)
    with pytest.raises(mc.CampaignMismatch, match="--resume"):
        mc.run_campaign(mc.load_scenario(scen), n, executor=mc.InlineExecutor(), out=out, seed=SEED,
                        runner=mc_fake.RUNNER)


def test_cli_campaign_and_report(tmp_path):
    scen = tmp_path / "scenario.toml"
    scen.write_text(mc_fake.SCENARIO_TOML + mc_fake.fake_table_toml(sleep_s=0.005))
    out = tmp_path / "campaign"
    p = _cli("mc", scen, "--runs", 40, "--out", out, "--workers", 2, "--hours", 1.5, "--runner", mc_fake.RUNNER,
             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = p.communicate(timeout=300)   # a hang guard, not a timing: the machine may be loaded
    assert p.returncode == 0, stderr
    assert "40 runs recorded" in stdout and "runs/min" in stdout and "Traceback" not in stderr
    df = mc.read_results(out)
    assert len(df) == 40 and (df["sim_duration_s"] == 5400.0).all()
    meta = json.loads((out / "campaign.json").read_text())
    assert meta["runs"] == 40 and meta["hours"] == 1.5 and meta["campaign_seed"] == 0
    report = out / "report"
    for key in mc.KEY_METRICS:
        assert (report / f"{key}.png").stat().st_size > 5000
    text = (report / "report.md").read_text()
    assert "pointing_error_2sigma_deg" in text and "heliotrope run --mc-run" in text
    stats = json.loads((report / "stats.json").read_text())
    s2 = stats["stats"]["dod_max"]["2sigma"]
    x = np.sort(df["dod_max"].to_numpy())
    assert s2["value"] == pytest.approx(np.quantile(x, 0.9545), rel=1e-3)
    assert s2["ci_low"] <= s2["value"] and s2["ci_high"] is None          # 40 runs bound it from below only
    assert stats["worst"]["dod_max"][0]["value"] == x[-1]
    worst = df.loc[df["dod_max"].idxmax()]
    assert stats["worst"]["dod_max"][0]["seed"] == worst["seed"]

    p = _cli("mc-report", out, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = p.communicate(timeout=300)   # a hang guard, not a timing: the machine may be loaded
    assert p.returncode == 0, stderr
    assert "2-sigma" in stdout and "dod_max" in stdout

    bad = tmp_path / "bad.toml"
    bad.write_text(mc_fake.SCENARIO_TOML + '\n[[dispersion]]\npath = "hw.gyro.bias_deg_hh"\nkind = "normal"\n'
                   'sigma = 1.0\n')
    p = _cli("mc", bad, "--runs", 2, "--out", tmp_path / "bad", "--runner", mc_fake.RUNNER,
             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = p.communicate(timeout=300)   # a hang guard, not a timing: the machine may be loaded
    assert p.returncode == 2 and "dispersion[8].path" in stderr and "bias_deg_hh" in stderr
    assert "Traceback" not in stderr


def test_quantile_confidence_intervals_cover():
    """The order-statistic interval of the 95.45 % quantile covers the true value ~95 % of the time."""
    rng = np.random.default_rng(0)
    true = 1.6901461375274707          # N(0, 1) quantile at 0.9545
    hits = 0
    trials = 300
    for _ in range(trials):
        q, lo, hi = mc.quantile_ci(rng.standard_normal(400), 0.9545)
        assert lo is not None and hi is not None and lo <= q <= hi
        hits += lo <= true <= hi
    assert 0.92 <= hits / trials <= 0.995
    assert mc.quantile_ci(np.arange(200.0), 0.9973)[2] is None     # 3-sigma upper bound needs ~1100 runs
