"""Issue 13: the optimised mission loop computes what the loop before it computed, within the
tolerances of validation/mission/README.md. The reference (validation/mission/loop_reference.json)
was written by validation/mission/loop_reference.py --write from main (the commit is in the file; a
flight-software change rewrites it); runs are seeded, so both sides fly the same noise."""

from __future__ import annotations

import importlib.util
import json
import pathlib

import pytest

from heliotrope import mission

ROOT = pathlib.Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("loop_reference", ROOT / "validation" / "mission" / "loop_reference.py")
loop_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(loop_reference)
REFERENCE = json.loads(loop_reference.REFERENCE.read_text())


@pytest.mark.parametrize("case", mission.CASES)
def test_six_hours_match_the_reference(case):
    ref = REFERENCE["runs"][f"6h_{case}"]
    summary = mission.run(hours=ref["hours"], case=case).summary
    assert loop_reference.compare(ref["summary"], summary) == []


def test_every_metric_has_a_tolerance_and_the_comparison_can_fail():
    ref = REFERENCE["runs"]["6h_sun_track"]["summary"]
    assert set(ref) == set(loop_reference.TOLERANCES)
    assert set(mission.SUMMARY_KEYS) - {"wall_time_s"} <= set(ref)
    off = dict(ref, pointing_error_2sigma_deg=ref["pointing_error_2sigma_deg"] * 1.03, slew_count=ref["slew_count"] + 1,
               joint_substeps_mean=ref["joint_substeps_mean"] * 1.5)
    assert [line.split(":")[0] for line in loop_reference.compare(ref, off)] == [
        "pointing_error_2sigma_deg", "slew_count", "joint_substeps_mean"]
