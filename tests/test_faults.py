"""Fault injection and FDIR: the `[[fault]]` tables are checked with the rest of the scenario, the
fault scenarios follow the sample mission, Monte Carlo can disperse a fault, and the flight software
notices each kind of fault from its measurements and recovers (short windows around each fault;
the full 6 h table is validation/fsw/faults.py)."""

import copy
import importlib.util
import math

import pytest

from conftest import ROOT

from heliotrope import ConfigError, fault_metrics, mc, mission

SPEC = importlib.util.spec_from_file_location("make_fault_scenarios", ROOT / "validation" / "fsw" / "make_fault_scenarios.py")
make_fault_scenarios = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(make_fault_scenarios)


def _with(faults, duration_h=6.0) -> dict:
    s = mission.default_scenario()
    s["mission"]["duration_h"] = duration_h
    s["fault"] = faults
    return s


def _problems(s) -> list:
    with pytest.raises(ConfigError) as e:
        mission.validate(s)
    return e.value.problems


def test_committed_fault_scenarios_are_the_generators():
    expected = make_fault_scenarios.expected()
    folder = ROOT / "examples" / "scenarios" / "faults"
    assert sorted(p.name for p in folder.glob("*.toml")) == sorted(expected)
    for name, text in expected.items():
        assert (folder / name).read_text() == text, f"{name}: rerun validation/fsw/make_fault_scenarios.py"
    kinds = {k for k, _, _ in make_fault_scenarios.FAULTS}
    assert kinds == {"wheel_failure", "star_tracker_outage", "drive_stuck", "gyro_bias_step", "magnetometer_failure",
                     "gps_outage", "drive_missed_steps"}
    for name in expected:
        mission.load_scenario(folder / name)


def test_bad_faults_are_named_by_field_each_once():
    s = _with([
        {"kind": "wheel_melt", "target": "rw1", "start_s": 10.0},
        {"kind": "wheel_failure", "target": "rw9", "start_s": 10.0},
        {"kind": "star_tracker_outage", "target": "st_a", "start_s": 30000.0},
        {"kind": "gps_outage", "target": "gps", "start_s": 100.0, "end_s": 50.0},
        {"kind": "drive_stuck", "target": "array_py", "start_s": 100.0, "end_s": 200.0},
        {"kind": "drive_missed_steps", "target": "array_my", "start_s": 100.0},
        {"kind": "gyro_bias_step", "target": "gyro", "start_s": -1.0, "bias_deg_h": [1.0, 0.0, 0.0], "colour": 1},
        {"kind": "magnetometer_failure", "target": "magnetometer", "start_s": 100.0, "end_s": 1e6},
    ])
    problems = _problems(s)
    paths = [p for p, _ in problems]
    assert len(paths) == len(set(paths)), problems           # each problem once
    assert set(paths) == {"fault[0].kind", "fault[1].target", "fault[2].start_s", "fault[3].end_s", "fault[4].end_s",
                          "fault[5].steps", "fault[6].start_s", "fault[6].colour", "fault[7].end_s"}, problems
    msg = dict(problems)
    assert "wheel_failure" in msg["fault[0].kind"] and "'rw1'" not in msg["fault[0].kind"]
    assert '"rw1"' in msg["fault[1].target"]                  # the candidates are listed
    # Other sections' problems come in the same pass.
    s["orbit"]["alt_km"] = 10.0
    assert "orbit.alt_km" in [p for p, _ in _problems(s)]


def test_a_fault_after_a_shorter_run_is_named_against_the_hours():
    s = _with([{"kind": "wheel_failure", "target": "rw2", "start_s": 3600.0}])
    with pytest.raises(ConfigError) as e:
        mission.run(s, hours=0.5, case="sun_track")
    assert [p for p, _ in e.value.problems] == ["fault[0].start_s"]


def test_monte_carlo_disperses_a_fault_time():
    s = _with([{"kind": "wheel_failure", "target": "rw2", "start_s": 1800.0}])
    s["dispersion"] = [{"path": "fault[0].start_s", "kind": "uniform", "low": 600.0, "high": 3000.0}]
    disp = mc.parse_dispersions(s)
    starts = {mc.apply_sample(s, mc.sample_run(disp, mc.run_seed(0, i)))["fault"][0]["start_s"] for i in range(8)}
    assert len(starts) == 8 and all(600.0 <= x < 3000.0 for x in starts)
    mission.validate(mc.apply_sample(s, mc.sample_run(disp, mc.run_seed(0, 0))))


# --- The flight software against each fault (short windows; the 6 h table: validation/fsw/faults.py).

HOURS = 1.5


@pytest.fixture(scope="module")
def baseline():
    s = mission.default_scenario()
    return mission.run(s, hours=HOURS, case="sun_track")


def _fly(faults, hours=HOURS):
    s = _with(faults)
    r = mission.run(s, hours=hours, case="sun_track")
    return s, r


def test_a_fault_free_run_raises_no_alarm(baseline):
    assert baseline.faults == []
    assert not baseline.telemetry.power_safe_est.any() and (baseline.telemetry.fdir_events_est == 0).all()


def test_a_failed_wheel_is_found_and_flown_around(baseline):
    s, r = _fly([{"kind": "wheel_failure", "target": "rw2", "start_s": 1500.0}])
    row = fault_metrics.recovery(r, baseline, s).iloc[0]
    assert row.detected_s is not None and row.latency_s <= 60.0, row
    assert row.pointing_ratio <= 2.0, row                      # 3 wheels: within 2x the no-fault pointing
    assert r.summary["max_body_rate_deg_s"] <= 1.6
    tm = r.telemetry
    assert tm.wheel_failed_est_rw2.iloc[-1] == 1 and tm.wheel_failed_est_rw1.iloc[-1] == 0
    assert abs(tm.wheel_torque_nm_rw2[tm.t_s > row.detected_s]).max() < 1e-3    # friction only


def _phase_time(baseline, phase: str) -> float:
    """A time in the fault-free run from 1200 s with 15 min left after it: the middle of the
    first eclipse (``eclipse``), or a sunlit time with no slew for the next minute (``sunlit``)."""
    tm = baseline.telemetry
    tm = tm[(tm.t_s >= 1200.0) & (tm.t_s <= tm.t_s.iloc[-1] - 900.0)]
    lit = tm.illumination > 0.5
    if phase == "eclipse":
        dark = tm[~lit]
        first = dark[dark.t_s.diff().fillna(1.0) <= 1.0 + 1e-6]
        return round(float(first.t_s.iloc[len(first) // 2]), 1)
    quiet = lit & ~tm.slewing.astype(bool).rolling(60).max().shift(-59).fillna(1).astype(bool)
    return round(float(tm.t_s[quiet].iloc[0]), 1)


@pytest.mark.parametrize("phase, target", [("eclipse", "array_py"), ("sunlit", "array_my")])
def test_a_stuck_drive_is_flagged_within_a_minute_and_its_array_given_up(baseline, phase, target):
    # The drive health check: an idle drive (held in eclipse, or between tracking steps) gets a
    # test move every drive_check_interval_s (30 s), so the fault shows wherever it falls.
    t0 = _phase_time(baseline, phase)
    s, r = _fly([{"kind": "drive_stuck", "target": target, "start_s": t0}])
    row = fault_metrics.recovery(r, baseline, s).iloc[0]
    assert row.latency_s <= 60.0, row
    assert row.pointing_ratio <= 1.5, row
    assert r.summary["dod_max"] <= s["power"]["battery"]["dod_limit"]
    j = fault_metrics.array_names(s).index(target)
    tm = r.telemetry
    after = tm[tm.t_s > row.detected_s + 1.0]
    assert (after[f"array_failed_est_{j}"] == 1).all() and (after[f"array_failed_est_{1 - j}"] == 0).all()
    assert after[f"theta_des_deg_{j}"].nunique() == 1          # no more steps commanded
    rec = r.faults[0]
    assert rec["kind"] == "drive_stuck" and rec["target"] == target and "feedforward" in rec["response"]
    assert [f for f in r.faults if f["injected_s"] is None] == []


def test_both_drives_stuck_bring_power_safe_mode_in_and_out():
    # examples/scenarios/faults/power_safe.toml: both drives stop at 1 h; the stuck arrays' faces
    # see the Sun at whatever angle the target pointing gives, the battery would not recharge
    # (DoD 0.34 in 6 h with power_safe = false): the bus turns the faces to the Sun instead.
    s = mission.load_scenario(ROOT / "examples" / "scenarios" / "faults" / "power_safe.toml")
    r = mission.run(s, hours=2.5, case="sun_track")
    kinds = [f["kind"] for f in r.faults]
    assert kinds[:2] == ["drive_stuck", "drive_stuck"] and all(f["detected_s"] - 3600.0 <= 60.0 for f in r.faults[:2])
    assert "power_safe_entered" in kinds and "power_safe_left" in kinds, r.faults
    entered = next(f["detected_s"] for f in r.faults if f["kind"] == "power_safe_entered")
    left = next(f["detected_s"] for f in r.faults if f["kind"] == "power_safe_left")
    tm = r.telemetry
    inside = tm[(tm.power_safe_est == 1)]
    assert len(inside) and not inside.payload_op.any()                      # payload off
    # Once the slew is over the stuck arrays' power faces are on the Sun (within the pointing
    # and the step threshold the arrays stopped at), well above their output on the targets.
    # (The episodes are short, 2-3 min each, the slew to the Sun included: the leave rule lets the
    # mode go once the faces see the Sun; issue 11's note.)
    pointed = inside[(inside["mode"] == 1) & (inside.illumination > 0.5)]
    assert len(pointed) >= 30
    assert pointed.array_sun_angle_deg_0.max() < 5.0 and pointed.array_sun_angle_deg_1.max() < 5.0
    on_targets = tm[(tm.t_s > 3700.0) & (tm.power_safe_est == 0) & (tm.illumination > 0.5)]
    assert pointed.power_coeff.mean() > 0.95 > on_targets.power_coeff.mean()
    # Left once recharged: from the DoD at the exit a whole eclipse fits below the limit with its margin.
    battery = s["power"]["battery"]
    dark = (tm.illumination < 0.5).astype(int)
    eclipse_s = float(dark.groupby((dark.diff() != 0).cumsum()).sum().max())     # the longest shadow, 1 s samples
    eclipse_dod = battery["load_w"] * eclipse_s / 3600.0 / battery["discharge_efficiency"] / battery["capacity_wh"]
    dod_left = float(tm.dod[tm.t_s >= left].iloc[0])
    assert left > entered and dod_left + eclipse_dod <= battery["dod_limit"] - 0.01 + 1e-3, (dod_left, eclipse_dod)
    assert r.summary["dod_max"] <= battery["dod_limit"]


@pytest.mark.parametrize("wheel", ["rw3", "rw4"])
def test_any_wheel_can_fail(wheel):
    # A wheel's index is not a drive's: the sample craft has four wheels and two drives.
    s, r = _fly([{"kind": "wheel_failure", "target": wheel, "start_s": 60.0}], hours=0.05)
    assert r.faults[0]["target"] == wheel and r.faults[0]["detected_s"] - 60.0 <= 60.0, r.faults


def test_two_hours_without_star_tracker_keep_an_honest_covariance():
    s, r = _fly([{"kind": "star_tracker_outage", "target": "star_tracker", "start_s": 1800.0, "end_s": 9000.0}], hours=2.6)
    tm = r.telemetry
    outage = tm[(tm.t_s >= 1800.0) & (tm.t_s < 9000.0)]
    assert (outage.star_tracker_valid_st_a == 0).all() and (outage.star_tracker_valid_st_b == 0).all()
    assert (outage[outage.t_s > 1810.0].nav_mode == 2).mean() > 0.95      # the Sun + magnetometer fallback
    assert r.summary["estimator_3sigma_containment"] >= 0.99
    assert outage.est_3sigma_ok.mean() >= 0.99
    assert r.faults[0]["detected_s"] is not None


@pytest.mark.parametrize("lead_s", [5.0, 20.0])
def test_a_bias_step_just_before_both_heads_go_blind_keeps_the_fallback_honest(lead_s):
    # The bias-step monitor needs the tracker: a step it has not flagged yet when both heads go
    # blind is covered by the bias uncertainty re-opened on falling back ([fsw.nav]
    # fallback_bias_sigma_deg_h; dispersed campaign seed 1, run 103: 0.975 before).
    faults = [{"kind": "gyro_bias_step", "target": "gyro", "start_s": 1200.0, "bias_deg_h": [10.0, -5.0, 3.0]},
              {"kind": "star_tracker_outage", "target": "star_tracker", "start_s": 1200.0 + lead_s, "end_s": 1500.0}]
    contained = {}
    for sigma in (10.0, 0.0):
        s = _with(faults)
        s["fsw"]["nav"]["fallback_bias_sigma_deg_h"] = sigma
        tm = mission.run(s, hours=0.45, case="sun_track").telemetry
        contained[sigma] = tm[(tm.t_s >= 1200.0) & (tm.t_s < 1560.0)].est_3sigma_ok.mean()
    assert contained[10.0] >= 0.99, contained
    assert contained[0.0] < 0.9, f"the test must be able to fail: {contained}"


def test_sensor_faults_and_a_slipping_drive_are_each_detected(baseline):
    faults = [
        {"kind": "drive_missed_steps", "target": "array_my", "start_s": 600.0, "steps": 100},
        {"kind": "magnetometer_failure", "target": "magnetometer", "start_s": 1200.0},
        {"kind": "gps_outage", "target": "gps", "start_s": 1500.0, "end_s": 3000.0},
        {"kind": "gyro_bias_step", "target": "gyro", "start_s": 1800.0, "bias_deg_h": [10.0, -5.0, 3.0]},
    ]
    s, r = _fly(faults, hours=1.0)
    table = fault_metrics.recovery(r, baseline, s).set_index("kind")
    assert list(table.index) == [f["kind"] for f in faults]
    assert table.loc["drive_missed_steps", "latency_from_move_s"] <= 60.0
    assert table.loc["magnetometer_failure", "latency_s"] <= 15.0          # magnetometer_timeout_s 10 s
    assert table.loc["gps_outage", "latency_s"] <= 65.0                    # gps_timeout_s 60 s
    assert table.loc["gyro_bias_step", "latency_s"] <= 600.0               # gyro_bias_window_s
    assert r.summary["max_body_rate_deg_s"] <= 1.6
    assert [f for f in r.faults if f["injected_s"] is None] == []         # no false alarm beside them


def test_summary_json_lists_the_faults(tmp_path):
    s, r = _fly([{"kind": "magnetometer_failure", "target": "magnetometer", "start_s": 60.0}], hours=0.05)
    path = mission.write_summary(tmp_path, {"sun_track": r}, s)
    import json

    case = json.loads(path.read_text())["cases"]["sun_track"]
    assert set(mission.SUMMARY_KEYS) - {"wall_time_s"} <= set(case)         # every existing key kept
    (f,) = case["faults"]
    assert set(f) == {"kind", "target", "injected_s", "detected_s", "response"}
    assert f["kind"] == "magnetometer_failure" and f["injected_s"] == 60.0 and f["detected_s"] >= 70.0
    undetected = copy.deepcopy(s)
    undetected["fsw"]["fdir"] = {"enabled": False}
    r2 = mission.run(undetected, hours=0.05, case="sun_track")
    assert r2.faults[0]["detected_s"] is None and r2.faults[0]["response"] == "not detected"
