"""The main job: a mission run of a scenario, one case or the fixed-vs-articulating comparison.

A scenario is a TOML file (see ``examples/scenarios/sample_mission.toml``, the
embedded default) or the equivalent nested dict. Every problem in it is
reported at once as :class:`heliotrope.ConfigError`.
"""

from __future__ import annotations

import json
import math
import pathlib
import time
import tomllib
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from heliotrope._native import ConfigError
from heliotrope._native import mission as _mission

CASES = ("fixed", "sun_track")

SUMMARY_KEYS = (
    "pointing_error_2sigma_deg", "pointing_error_max_deg", "array_sun_angle_mean_deg",
    "power_coefficient_mean_sunlit", "energy_generated_wh", "dod_max", "dod_min", "payload_duty_cycle",
    "slew_count", "max_body_rate_deg_s", "max_slew_rate_deg_s", "attitude_knowledge_error_2sigma_deg",
    "estimator_3sigma_containment", "array_steps", "wheel_momentum_max_nms", "sim_duration_s", "wall_time_s",
    "pointing_knowledge_error_2sigma_deg", "pointing_control_error_2sigma_deg", "pointing_error_2sigma_sunlit_deg",
    "pointing_error_2sigma_eclipse_deg", "dod_max_after_first_orbit", "drive_missed_steps", "drive_torque_max_nm",
    "joint_substeps_mean",
)


@dataclass(frozen=True)
class MissionResult:
    """One case: the ``summary.json`` metrics, telemetry and the target schedule."""

    case: str
    summary: dict
    telemetry: pd.DataFrame
    targets: pd.DataFrame
    passes: pd.DataFrame
    interrupted: bool

    def _repr_html_(self) -> str:
        from heliotrope.metrics import result_html

        return result_html(self)


def default_scenario() -> dict:
    """The embedded sample mission as a dict."""
    return tomllib.loads(_mission.sample_mission_toml())


def load_scenario(path: str | pathlib.Path | None = None) -> dict:
    """Reads and validates a scenario file (the embedded default when ``path`` is None)."""
    if path is None:
        scenario = default_scenario()
    else:
        p = pathlib.Path(path)
        try:
            scenario = tomllib.loads(p.read_text())
        except OSError as e:
            raise _config_error(str(p), f"cannot read: {e.strerror or e}") from None
        except tomllib.TOMLDecodeError as e:
            raise _config_error(str(p), f"invalid TOML: {e}") from None
    _mission.validate(scenario)
    return scenario


def _config_error(path: str, message: str) -> ConfigError:
    err = ConfigError(f"1 problem in configuration:\n  {path}: {message}")
    err.problems = [(path, message)]
    return err


def run(scenario: dict | None = None, *, hours: float | None = None, case: str | None = None,
        seed: int | None = None, progress: Callable[[float], object] | None = None) -> MissionResult:
    """Runs one case of ``scenario`` (default: the sample mission as configured).

    ``case`` overrides ``mission.arrays``; ``hours`` the duration; ``seed`` the
    master seed. ``progress(fraction)`` is called about every simulated minute.
    Ctrl-C stops the run cleanly: the result holds what was recorded and
    ``interrupted`` is True.
    """
    scenario = default_scenario() if scenario is None else scenario
    t0 = time.perf_counter()
    out = _mission.run_case(scenario, hours=hours, case=case, seed=seed, progress=progress)
    wall = time.perf_counter() - t0
    summary = {k: _plain(v) for k, v in out["summary"].items()}
    summary["wall_time_s"] = wall
    telemetry = pd.DataFrame(out["telemetry"])
    for col in ("payload_op", "slewing", "est_3sigma_ok", "target_visible_est"):
        telemetry[col] = telemetry[col].astype(bool)
    telemetry["target_id"] = telemetry["target_id"].astype(int)
    return MissionResult(out["case"], summary, telemetry, pd.DataFrame(out["targets"]), pd.DataFrame(out["passes"]),
                         bool(out["interrupted"]))


def run_summary(scenario: dict, *, hours: float | None = None, seed: int | None = None) -> dict:
    """The ``summary.json`` metrics of one run (the Monte Carlo worker's job)."""
    return run(scenario, hours=hours, seed=seed).summary


def _plain(v: float) -> float | None:
    v = float(v)
    return None if math.isnan(v) else v


def write_case(result: MissionResult, out_dir: pathlib.Path) -> None:
    """Telemetry, targets and passes of one case as Parquet in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result.telemetry.to_parquet(out_dir / f"telemetry_{result.case}.parquet", index=False)
    result.targets.to_parquet(out_dir / "targets.parquet", index=False)
    result.passes.to_parquet(out_dir / f"passes_{result.case}.parquet", index=False)


def write_summary(out_dir: pathlib.Path, results: dict[str, MissionResult], scenario: dict) -> pathlib.Path:
    """``summary.json``: ``cases`` (metrics by case name) and ``scenario`` (the resolved scenario)."""
    doc = {"cases": {name: r.summary | {"interrupted": r.interrupted} for name, r in results.items()},
           "scenario": scenario}
    path = out_dir / "summary.json"
    path.write_text(json.dumps(doc, indent=2, default=_json_default))
    return path


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


__all__ = ["CASES", "MissionResult", "SUMMARY_KEYS", "default_scenario", "load_scenario", "run", "run_summary",
           "write_case", "write_summary"]
