"""The main job through its public surfaces: the Python API, `heliotrope run`
and `heliotrope compare`, bad scenarios, and a clean Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import time
import tomllib

import pytest

import heliotrope
from heliotrope import mission
from conftest import ROOT

SAMPLE = ROOT / "examples" / "scenarios" / "sample_mission.toml"
ENV = {**os.environ, "COLUMNS": "120"}


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "heliotrope", *args], cwd=ROOT, capture_output=True, text=True,
                          env=ENV, **kw)


def test_embedded_default_is_the_example_file():
    assert mission.default_scenario() == tomllib.loads(SAMPLE.read_text())


def test_one_case_through_the_api():
    r = mission.run(hours=0.5, case="sun_track")
    assert r.case == "sun_track" and not r.interrupted
    assert set(mission.SUMMARY_KEYS) <= set(r.summary)
    assert len(r.telemetry) == 1801 and r.telemetry["t_s"].iloc[-1] == 1800.0
    for col in ("body_rate_deg_s", "pointing_error_deg", "payload_op", "slewing", "theta_deg_0", "theta_des_deg_0",
                "artic_error_deg_0", "array_sun_angle_deg_0", "power_coeff", "dod", "lat_deg", "lon_deg"):
        assert col in r.telemetry
    assert len(r.targets) == 120 and len(r.passes) >= 1
    assert 0.0 <= r.summary["dod_min"] <= r.summary["dod_max"] <= 1.0
    assert r.summary["array_steps"] > 0
    # Same seed, same run: bit-identical telemetry.
    again = mission.run(hours=0.5, case="sun_track")
    assert again.telemetry.drop(columns=[]).equals(r.telemetry)


def test_fixed_case_never_steps():
    r = mission.run(hours=0.25, case="fixed")
    assert r.summary["array_steps"] == 0
    # Locked at the drive's nearest microstep to the configured angle.
    theta = r.telemetry["theta_deg_0"]
    # The compliant drive chain deflects by microradians under the harness and the bus's motion.
    assert theta.max() - theta.min() < 0.005 and abs(theta.iloc[-1] + 90.0) < 0.01


def test_compare_writes_every_output(tmp_path):
    out = tmp_path / "demo"
    res = cli("compare", "--out", str(out), "--hours", "0.5")
    assert res.returncode == 0, res.stdout + res.stderr
    doc = json.loads((out / "summary.json").read_text())
    assert set(doc) == {"cases", "scenario"}
    assert set(doc["cases"]) == {"fixed", "sun_track"}
    for case in doc["cases"].values():
        assert set(mission.SUMMARY_KEYS) <= set(case)
    assert doc["scenario"]["orbit"]["alt_km"] == 525.0
    for name in ("telemetry_fixed.parquet", "telemetry_sun_track.parquet", "report.html", "fig7_power_dod.png",
                 "fig6_articulation.png", "ground_track.png"):
        assert (out / name).stat().st_size > 0, name
    assert "Traceback" not in res.stderr


def test_run_one_case_from_a_file(tmp_path):
    text = SAMPLE.read_text().replace('arrays = "sun_track"', 'arrays = "fixed"')
    path = tmp_path / "fixed.toml"
    path.write_text(text)
    res = cli("run", str(path), "--out", str(tmp_path / "o"), "--hours", "0.2")
    assert res.returncode == 0, res.stdout + res.stderr
    assert set(json.loads((tmp_path / "o" / "summary.json").read_text())["cases"]) == {"fixed"}


@pytest.mark.parametrize("edit, fields", [
    (lambda s: s.replace("alt_km = 525.0", "alt_km = 20.0").replace("telemetry_hz = 1.0", "telemetry_hz = 3.0"),
     ["orbit.alt_km", "rates.telemetry_hz"]),
    (lambda s: s.replace("[orbit]", "[orbit]\nperiapsis_km = 500").replace('arrays = "sun_track"', 'arrays = 3'),
     ["orbit.periapsis_km", "mission.arrays"]),
    (lambda s: s.replace("count = 120", "count = 0"), ["targets.count"]),
    (lambda s: s.replace("capacity_wh = 200.0", 'capacity_wh = "200 Wh"'), ["power.battery.capacity_wh"]),
    (lambda s: s + "\n[hw.gyro_2]\nrate_hz = 10\n", ["hw.gyro_2"]),
    (lambda s: s.replace("[mission]", "[mission\n"), ["invalid TOML"]),
])
def test_bad_scenarios_exit_with_every_field_named(tmp_path, edit, fields):
    path = tmp_path / "bad.toml"
    path.write_text(edit(SAMPLE.read_text()))
    res = cli("run", str(path), "--out", str(tmp_path / "o"), "--hours", "0.1")
    assert res.returncode == 2
    assert "Traceback" not in res.stdout + res.stderr
    for f in fields:
        assert f in res.stderr, res.stderr          # diagnostics on stderr, nothing half-written on stdout
    assert res.stdout == ""
    with pytest.raises(heliotrope.ConfigError):
        mission.load_scenario(path)


def test_missing_file_is_a_clear_error(tmp_path):
    res = cli("run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "cannot read" in res.stderr and "Traceback" not in res.stderr


def test_ctrl_c_stops_cleanly_and_keeps_what_was_recorded(tmp_path):
    # Interrupt once the loop runs: after the start-up (imports, pass planning, build), timed on a
    # run of a few seconds' duration on this machine now (it is shared: a fixed delay is not enough).
    t0 = time.perf_counter()
    assert cli("run", str(SAMPLE), "--hours", "0.001", "--no-figures", "--out", str(tmp_path / "short")).returncode == 0
    startup_s = time.perf_counter() - t0
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "heliotrope", "compare", "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as in a terminal
    time.sleep(1.5 * startup_s + 2.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr
    doc = json.loads((out / "summary.json").read_text())
    case = next(iter(doc["cases"].values()))
    assert case["interrupted"] and 0 < case["sim_duration_s"] < 86400


def test_monte_carlo_scenario_is_the_sample_mission_plus_dispersions():
    mc_doc = tomllib.loads((ROOT / "examples" / "scenarios" / "monte_carlo.toml").read_text())
    dispersions = mc_doc.pop("dispersion")
    assert mc_doc == tomllib.loads(SAMPLE.read_text())
    assert len(dispersions) >= 20
    mission.load_scenario(ROOT / "examples" / "scenarios" / "monte_carlo.toml")


def test_a_monte_carlo_run_replays_with_run_mc_run(tmp_path):
    from heliotrope import mc

    from conftest import monte_carlo_within

    scenario = monte_carlo_within(0.05)
    df = mc.run_campaign(scenario, 2, hours=0.05, executor=mc.LocalExecutor(1), out=tmp_path / "mc")
    res = cli("run", "--mc-run", str(tmp_path / "mc"), "1", "--out", str(tmp_path / "replay"))
    assert res.returncode == 0, res.stdout + res.stderr
    replayed = json.loads((tmp_path / "replay" / "summary.json").read_text())["cases"]
    (summary,) = replayed.values()
    row = df[df["run_id"] == 1].iloc[0]
    for key in ("energy_generated_wh", "dod_max", "array_steps"):
        assert summary[key] == row[key], key


def test_filter_initialises_when_the_star_tracker_starts_blinded():
    # A dispersed case found by a Monte Carlo campaign: the first attitude puts
    # the star tracker in its Sun keep-out; the filter must start from the
    # coarse Sun sensors and the magnetometer, then Sun-track and generate power.
    s = mission.default_scenario()
    s["mission"]["epoch"] = "2026-02-28T13:53:42.405491Z"
    s["targets"]["seed"] = 1688083731
    r = mission.run(s, hours=1.0)
    assert r.telemetry["nav_mode"].iloc[10] != 0          # initialised within seconds
    assert r.summary["energy_generated_wh"] > 30.0
    assert r.summary["power_coefficient_mean_sunlit"] > 0.9


def test_a_blind_star_tracker_head_costs_nothing_beside_a_working_one():
    """Redundancy: the two heads with the first blinded throughout (a Sun keep-out of 180 deg) know the
    attitude as well as the second head alone (within 10 %). Each head's noise stream is seeded by its
    name, so the second head's samples are the same in both runs; what differs is only that the filter
    carries a head that never delivers."""
    hours = 1.5
    blind = mission.default_scenario()
    blind["hw"]["star_tracker"][0]["sun_keepout_deg"] = 180.0
    blind["hw"]["star_tracker"][0]["earth_limb_keepout_deg"] = 180.0      # in eclipse too
    alone = mission.default_scenario()
    del alone["hw"]["star_tracker"][0]
    del alone["fsw"]["nav"]["star_tracker"][0]
    a = mission.run(blind, hours=hours, case="sun_track")
    b = mission.run(alone, hours=hours, case="sun_track")
    assert a.telemetry["star_tracker_valid_st_a"].max() == 0                # blind from start to end
    assert a.telemetry["star_tracker_valid_st_b"].mean() > 0.5
    ka, kb = a.summary["attitude_knowledge_error_2sigma_deg"], b.summary["attitude_knowledge_error_2sigma_deg"]
    assert abs(ka / kb - 1.0) <= 0.10, (ka, kb)
    assert a.summary["estimator_3sigma_containment"] >= 0.97
    # and both heads working know it better than the second alone
    both = mission.run(mission.default_scenario(), hours=hours, case="sun_track")
    assert both.summary["attitude_knowledge_error_2sigma_deg"] < kb
