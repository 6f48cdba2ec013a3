"""How a run flew through its faults: detection latency, and pointing, body rate and depth of
discharge after the flight software recovered, against the same window of a run without them.

``recovery(result, baseline)`` takes two :class:`heliotrope.mission.MissionResult` of the same
scenario (``baseline`` without its ``[[fault]]`` tables) and returns one row per injected fault.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

#: Two-sided 2-sigma percentile, as ``summary.json``'s ``*_2sigma_*`` metrics.
P2SIGMA = 95.45
#: A drive has been commanded once its healthy twin (the baseline run) moved this far [deg].
MOVED_DEG = 0.05


def _p2(x: pd.Series) -> float:
    x = x.dropna()
    return float(np.percentile(x, P2SIGMA)) if len(x) else math.nan


def first_move_s(baseline: pd.DataFrame, joint_index: int, after_s: float) -> float:
    """When the healthy drive of array ``joint_index`` first moved after ``after_s`` (baseline
    telemetry): the earliest a stuck or slipping drive can show, NaN if it never moved."""
    t = baseline[baseline.t_s >= after_s]
    theta = t[f"theta_deg_{joint_index}"].to_numpy()
    if not len(theta):
        return math.nan
    moved = np.nonzero(np.abs(theta - theta[0]) > MOVED_DEG)[0]
    return float(t.t_s.iloc[moved[0]]) if len(moved) else math.nan


def array_names(scenario: dict) -> list[str]:
    """The flight software's arrays in order (the telemetry's ``_j`` suffix): the appendages of
    ``[fsw_spacecraft]``, or with ``fsw_spacecraft = "truth"`` the driven joints of ``[hw]``."""
    fsw = scenario.get("fsw_spacecraft")
    if isinstance(fsw, dict):
        return [b["name"] for b in fsw.get("body", [])[1:]]
    drives = scenario.get("hw", {}).get("array_drive", [])
    return [d["joint"] for d in (drives if isinstance(drives, list) else [drives])]


def recovery(result, baseline, scenario: dict) -> pd.DataFrame:
    """One row per injected fault of ``result``: ``kind``, ``target``, ``injected_s``,
    ``detected_s``, ``latency_s``; for a drive, ``first_move_s`` (see :func:`first_move_s`) and
    ``latency_from_move_s``; then over payload operations after the detection (after the
    injection when undetected) ``pointing_2sigma_deg`` and the baseline's
    ``pointing_2sigma_baseline_deg`` over the same window, their ``pointing_ratio``, the largest
    body rate from the injection on ``max_body_rate_deg_s``, the run's ``dod_max``, and
    ``containment`` (the estimator's 3-sigma containment over the run)."""
    tm, tb = result.telemetry, baseline.telemetry
    arrays = array_names(scenario)
    rows = []
    for f in result.faults:
        if f["injected_s"] is None:
            continue
        t0 = f["injected_s"]
        det = f["detected_s"]
        after = det if det is not None else t0
        ops = tm[(tm.t_s >= after) & tm.payload_op]
        ops_b = tb[(tb.t_s >= after) & tb.payload_op]
        p, pb = _p2(ops.pointing_error_deg), _p2(ops_b.pointing_error_deg)
        row = {
            "kind": f["kind"], "target": f["target"], "injected_s": t0, "detected_s": det,
            "latency_s": det - t0 if det is not None else math.nan,
            "first_move_s": math.nan, "latency_from_move_s": math.nan,
            "pointing_2sigma_deg": p, "pointing_2sigma_baseline_deg": pb,
            "pointing_ratio": p / pb if pb > 0 else math.nan,
            "max_body_rate_deg_s": float(tm[tm.t_s >= t0].body_rate_deg_s.max()),
            "dod_max": result.summary["dod_max"],
            "containment": result.summary["estimator_3sigma_containment"],
        }
        if f["kind"].startswith("drive_") and f["target"] in arrays:
            move = first_move_s(tb, arrays.index(f["target"]), t0)
            row["first_move_s"] = move
            if det is not None:
                row["latency_from_move_s"] = det - move
        rows.append(row)
    return pd.DataFrame(rows)


__all__ = ["MOVED_DEG", "P2SIGMA", "array_names", "first_move_s", "recovery"]
