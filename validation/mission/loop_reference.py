"""Summary metrics of the default mission stored before issue 13's loop optimisations, and the
tolerances today's runs must meet against them (README.md in this folder says why each).

Write the reference with the build to be taken as the reference (``make develop`` at that commit):

    .venv/bin/python validation/mission/loop_reference.py --write [--hours 6 24]

Check today's build against it (what ``tests/test_loop_reference.py`` does for 6 h):

    .venv/bin/python validation/mission/loop_reference.py --hours 24

Both run the embedded sample mission (both array cases, the scenario's own seed: runs are
deterministic). ``loop_reference.json`` holds every ``summary.json`` metric but the wall time, with
the commit and library versions that produced them.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import platform
import subprocess
import sys

HERE = pathlib.Path(__file__).resolve().parent
REFERENCE = HERE / "loop_reference.json"

#: metric -> (kind, bound): "rel" |now - ref| <= bound |ref|, "abs" |now - ref| <= bound,
#: "max" now <= (1 + bound) ref (a cost figure: it may fall freely). Reasons in README.md.
TOLERANCES: dict[str, tuple[str, float]] = {
    "pointing_error_2sigma_deg": ("rel", 0.02),
    "pointing_error_max_deg": ("rel", 0.02),
    "pointing_knowledge_error_2sigma_deg": ("rel", 0.02),
    "pointing_control_error_2sigma_deg": ("rel", 0.02),
    "pointing_error_2sigma_sunlit_deg": ("rel", 0.02),
    "pointing_error_2sigma_eclipse_deg": ("rel", 0.02),
    "attitude_knowledge_error_2sigma_deg": ("rel", 0.02),
    "estimator_3sigma_containment": ("abs", 0.002),
    "star_tracker_valid_fraction": ("abs", 0.001),
    "payload_duty_cycle": ("abs", 0.001),
    "array_sun_angle_mean_deg": ("rel", 0.001),
    "power_coefficient_mean_sunlit": ("rel", 0.001),
    "energy_generated_wh": ("rel", 0.001),
    "dod_max": ("rel", 0.001),
    "dod_min": ("abs", 1e-6),
    "dod_max_after_first_orbit": ("rel", 0.001),
    "max_body_rate_deg_s": ("rel", 0.01),
    "max_slew_rate_deg_s": ("rel", 0.01),
    "wheel_momentum_max_nms": ("rel", 0.01),
    "drive_torque_max_nm": ("rel", 0.01),
    "slew_count": ("abs", 0.0),
    "array_steps": ("rel", 0.01),
    "drive_missed_steps": ("abs", 0.0),
    "sim_duration_s": ("abs", 0.0),
    "joint_substeps_mean": ("max", 0.01),
}


def compare(reference: dict, summary: dict) -> list[str]:
    """Every metric of ``reference`` outside its tolerance in ``summary``, as readable lines."""
    bad = []
    for key, ref in reference.items():
        kind, bound = TOLERANCES[key]
        now = summary[key]
        if ref is None or now is None:
            if ref is not now:
                bad.append(f"{key}: reference {ref}, now {now}")
            continue
        err = now - ref
        ok = {"rel": abs(err) <= bound * abs(ref), "abs": abs(err) <= bound, "max": now <= ref * (1 + bound)}[kind]
        if not ok or not math.isfinite(now):
            bad.append(f"{key}: reference {ref!r}, now {now!r} ({kind} tolerance {bound})")
    return bad


def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ":/crates"], cwd=HERE,
                           capture_output=True, text=True).stdout.strip()
    return out.stdout.strip() + ("-dirty" if dirty else "")


def _run(hours: float, case: str) -> dict:
    from heliotrope import mission

    summary = mission.run(hours=hours, case=case).summary
    print(f"{hours:g} h {case}: loop {summary['wall_time_s']:.1f} s", file=sys.stderr)
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, nargs="+", default=[6.0])
    ap.add_argument("--write", action="store_true", help="write the reference instead of checking against it")
    args = ap.parse_args()
    import numpy as np

    import heliotrope
    from heliotrope import mission

    if args.write:
        runs = {f"{h:g}h_{c}": {"hours": h, "case": c, "summary": _run(h, c)} for h in args.hours for c in mission.CASES}
        doc = {"generator": "validation/mission/loop_reference.py --write", "commit": _commit(),
               "heliotrope": heliotrope.__version__, "numpy": np.__version__, "python": platform.python_version(),
               "scenario": "embedded sample mission (examples/scenarios/sample_mission.toml), its own seed",
               "runs": runs}
        REFERENCE.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {REFERENCE}")
        return 0
    ref = json.loads(REFERENCE.read_text())
    failed = False
    for h in args.hours:
        for c in mission.CASES:
            key = f"{h:g}h_{c}"
            bad = compare(ref["runs"][key]["summary"], _run(h, c))
            print(f"{key}: " + ("within tolerance" if not bad else "OUT OF TOLERANCE\n  " + "\n  ".join(bad)))
            failed |= bool(bad)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
