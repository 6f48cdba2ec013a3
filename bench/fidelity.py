"""What the truth's fidelity costs: the mission loop of a scenario as flown and with its compliant
drive chains and flexible panels turned off, in CPU seconds per simulated day.

    .venv/bin/python bench/fidelity.py [--scenario FILE] [--hours H] [--repeats N]

Variants, each the scenario with one more simplification (interleaved, ``repeats`` runs each):

- ``as flown``: the scenario unchanged;
- ``kinematic drives``: every ``[[hw.array_drive]]`` with ``drive_model = "kinematic"`` (the joints
  on the drives' smooth profiles: no drive chain to sub-step);
- ``+ rigid panels``: also every flexible hinge (a joint with a spring, ``stiffness_nm_rad > 0``)
  locked at its rest angle, its body merged into its parent (mass, centre of mass, inertia and
  plates), so no joint is sub-stepped at all.

The flight software, sensors, environment and recorder are the same in all three, so the last
row is about what the loop costs without the truth-fidelity models of the drive and the panels.
Prints the median CPU time of ``mission.run_summary`` and its wall time, per simulated day.
"""

from __future__ import annotations

import argparse
import copy
import pathlib
import resource
import statistics
import time

import numpy as np

from heliotrope import mission


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _shifted_inertia(inertia, mass: float, offset) -> np.ndarray:
    """Inertia about a point `offset` away from the CoM (parallel axes) [kg m^2]."""
    d = np.asarray(offset, dtype=float)
    return np.asarray(inertia, dtype=float) + mass * (d @ d * np.eye(3) - np.outer(d, d))


def rigid_panels(scenario: dict) -> dict:
    """The scenario with every sprung joint's body merged into its parent at zero hinge angle."""
    sc = copy.deepcopy(scenario)
    bodies = sc["spacecraft"]["body"]
    by_name = {b["name"]: b for b in bodies}
    for b in [b for b in bodies if b.get("joint", {}).get("stiffness_nm_rad", 0.0) > 0.0]:
        joint = b["joint"]
        if joint.get("rest_angle_deg", 0.0) != 0.0 or joint.get("rest_angle_rad", 0.0) != 0.0:
            raise ValueError(f"body {b['name']!r}: only hinges at rest at zero angle are merged")
        parent = by_name[joint["parent"]]
        if "joint" not in parent or any(c.get("joint", {}).get("parent") == b["name"] for c in bodies):
            raise ValueError(f"body {b['name']!r}: only a leaf on an appendage is merged")
        # Both in the parent's frame, from its joint point (the child frame is the parent's at zero angle).
        m1, m2 = parent["mass_kg"], b["mass_kg"]
        origin2 = np.asarray(joint["position_m"], dtype=float)
        c1 = np.asarray(parent["joint"]["child_com_m"], dtype=float)
        c2 = origin2 + np.asarray(joint["child_com_m"], dtype=float)
        c = (m1 * c1 + m2 * c2) / (m1 + m2)
        parent["inertia_kg_m2"] = (_shifted_inertia(parent["inertia_kg_m2"], m1, c1 - c)
                                   + _shifted_inertia(b["inertia_kg_m2"], m2, c2 - c)).tolist()
        parent["mass_kg"] = m1 + m2
        parent["joint"]["child_com_m"] = c.tolist()
        for plate in b.get("plate", []):
            moved = dict(plate, center_m=(origin2 + np.asarray(plate["center_m"], dtype=float)).tolist())
            parent.setdefault("plate", []).append(moved)
        bodies.remove(b)
    return sc


def variants(scenario: dict) -> dict[str, dict]:
    kinematic = copy.deepcopy(scenario)
    for drive in kinematic.get("hw", {}).get("array_drive", []):
        drive["drive_model"] = "kinematic"
    return {"as flown": scenario, "kinematic drives": kinematic, "+ rigid panels": rigid_panels(kinematic)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=pathlib.Path, help="scenario file (default: the sample mission)")
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    scenario = mission.load_scenario(a.scenario) if a.scenario else mission.default_scenario()
    runs = variants(scenario)
    cpu = {name: [] for name in runs}
    wall = {name: [] for name in runs}
    substeps = {}
    for _ in range(a.repeats):
        for name, sc in runs.items():
            c0, t0 = _cpu_s(), time.perf_counter()
            s = mission.run_summary(sc, hours=a.hours)
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(_cpu_s() - c0)
            case = next(iter(s["cases"].values())) if "cases" in s else s
            substeps[name] = case.get("joint_substeps_mean")
    per_day = 24.0 / a.hours
    print(f"mission loop per simulated day ({a.hours:g} h runs, median of {a.repeats})")
    print(f"{'variant':<18} {'CPU s/day':>10} {'wall s/day':>11} {'sub-steps/step':>15}")
    for name in runs:
        print(f"{name:<18} {statistics.median(cpu[name]) * per_day:>10.2f} "
              f"{statistics.median(wall[name]) * per_day:>11.2f} {substeps[name]:>15.2f}")


if __name__ == "__main__":
    main()
