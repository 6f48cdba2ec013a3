"""The Monte Carlo scenario's fault dispersion (issue 11): a fault of any kind and unit per run, its
start time inside the first hour, every value a valid scenario the mission flies."""

import collections

import pytest

from conftest import ROOT

from heliotrope import mc, mission
from heliotrope import ConfigError

SCENARIO = ROOT / "examples" / "scenarios" / "monte_carlo.toml"
KINDS = {"wheel_failure", "star_tracker_outage", "drive_stuck", "gyro_bias_step", "magnetometer_failure",
         "gps_outage", "drive_missed_steps"}


def _fault_dispersions(s):
    disp = mc.parse_dispersions(s)
    choice = next(d for d in disp if d.path == "fault")
    start = next(d for d in disp if d.path == "fault[0].start_s")
    return disp, choice, start


def test_each_run_draws_one_fault_of_any_kind_inside_the_first_hour():
    s = mc.load_scenario(SCENARIO)
    disp, choice, start = _fault_dispersions(s)
    assert choice.kind == "choice" and start.within == "fault" and start.sub_keys == (0, "start_s")
    kinds, starts = collections.Counter(), []
    for i in range(400):
        sample = mc.sample_run(disp, mc.run_seed(3, i))
        assert sample["fault"][0]["start_s"] == sample["fault[0].start_s"]      # the record shows the drawn start
        case = mc.apply_sample(s, sample)
        (f,) = case["fault"]
        kinds[f["kind"]] += 1
        starts.append(f["start_s"])
    assert set(kinds) == KINDS and min(kinds.values()) > 400 / 7 / 2, kinds     # every kind, about equally
    assert 60.0 <= min(starts) and max(starts) < 3540.0 and len(set(starts)) == 400
    targets = {(v[0]["kind"], v[0]["target"]) for v in choice.params["values"]}
    assert {t for k, t in targets if k == "wheel_failure"} == {"rw1", "rw2", "rw3", "rw4"}
    assert {t for k, t in targets if k == "drive_stuck"} == {"array_py", "array_my"}


@pytest.mark.parametrize("n", range(14))
def test_every_fault_of_the_choice_is_flown(n):
    # Each value with its start moved into a 2 min run: valid, and the mission flies it
    # (a wheel beyond the drives' count once indexed the drives: a panic, not a run).
    s = mc.load_scenario(SCENARIO)
    _, choice, _ = _fault_dispersions(s)
    values = choice.params["values"]
    if n >= len(values):
        pytest.skip("fewer fault values")
    case = mc.apply_sample(s, {})
    case["fault"] = [{**values[n][0], "start_s": 30.0}]
    r = mission.run(case, hours=2 / 60, case="sun_track")
    assert r.summary["sim_duration_s"] == pytest.approx(120.0)


def test_a_part_of_a_choice_every_value_must_hold():
    s = mc.load_scenario(SCENARIO)
    s["dispersion"] = [
        {"path": "fault", "kind": "choice", "nominal": [], "values": [
            [{"kind": "wheel_failure", "target": "rw1", "start_s": 10.0}],
            [{"kind": "gps_outage", "target": "gps"}]]},
        {"path": "fault[0].start_s", "kind": "uniform", "low": 0.0, "high": 60.0}]
    with pytest.raises(ConfigError) as e:
        mc.parse_dispersions(s)
    (path, msg), = e.value.problems
    assert path == "dispersion[1].path" and "value 1 of dispersion[0] ('fault')" in msg and "start_s" in msg
