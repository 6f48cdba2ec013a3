"""How the articulating case's pointing cost holds up when the truth departs
further from the flight software's nominal model (issue 10), and what each
piece of the flight software buys (ablations).

Each row flies a compare (fixed and articulating arrays) of the sample
mission for --hours (default 6) with one change to the truth (or to the
flight software, for the ablations), and prints the payload pointing error
2-sigma of both cases, their ratio, the articulating case's peak body rate,
its sunlit power coefficient and the drive steps missed. The flight software
keeps its nominal model ([fsw_spacecraft], [fsw.articulation]) in every row
but the ablations that say otherwise.

    .venv/bin/python validation/mission/robustness.py [--hours 6] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import time

from heliotrope import mission

#: Truth bodies of each array (drive output, then its panel on the flexible hinge), and the panel bodies.
ARRAY_BODIES = (1, 2, 3, 4)
PANEL_BODIES = (2, 4)


def _nominal_array_inertia(s: dict) -> float:
    """The nominal (FSW) array's inertia about its drive axis (X) [kg m^2]."""
    b = s["fsw_spacecraft"]["body"][1]
    return b["inertia_kg_m2"][0][0] + b["mass_kg"] * sum(x * x for x in b["joint"]["child_com_m"][1:])


def _truth_array_inertia(s: dict) -> float:
    """The truth array's inertia about its drive axis (X), both bodies, flexible hinge at rest [kg m^2]."""
    root, panel = s["spacecraft"]["body"][1], s["spacecraft"]["body"][2]
    y_root = root["joint"]["child_com_m"][1]
    y_panel = panel["joint"]["position_m"][1] + panel["joint"]["child_com_m"][1]
    return root["inertia_kg_m2"][0][0] + root["mass_kg"] * y_root ** 2 + panel["inertia_kg_m2"][0][0] + panel["mass_kg"] * y_panel ** 2


def array_inertia(factor: float):
    """The truth arrays at `factor` times the nominal inertia about the drive axis (mass and inertia scaled together)."""
    def apply(s: dict) -> None:
        k = factor * _nominal_array_inertia(s) / _truth_array_inertia(s)
        for i in ARRAY_BODIES:
            body = s["spacecraft"]["body"][i]
            body["mass_kg"] *= k
            body["inertia_kg_m2"] = [[x * k for x in row] for row in body["inertia_kg_m2"]]
            if i in PANEL_BODIES:      # keep the panel's mode frequency: stiffness and damping with the inertia
                body["joint"]["stiffness_nm_rad"] *= k
                body["joint"]["damping_nm_s_rad"] *= k
    return apply


def drive(key: str, factor: float):
    """Every truth drive's `key` at `factor` times the flight software's nominal value."""
    nominal = {"max_rate_deg_s": "drive_rate_deg_s", "accel_deg_s2": "drive_accel_deg_s2"}[key]

    def apply(s: dict) -> None:
        for d in s["hw"]["array_drive"]:
            d[key] = factor * s["fsw"]["articulation"][nominal]
    return apply


def panel_frequency(factor: float):
    """The panels' first mode at `factor` times the sample's (stiffness by factor^2, damping ratio kept)."""
    def apply(s: dict) -> None:
        for i in PANEL_BODIES:
            joint = s["spacecraft"]["body"][i]["joint"]
            joint["stiffness_nm_rad"] *= factor ** 2
            joint["damping_nm_s_rad"] *= factor
    return apply


def fsw(section: str, key: str, value):
    def apply(s: dict) -> None:
        s["fsw"].setdefault(section, {})[key] = value
    return apply


def fsw_truth(s: dict) -> None:
    s["fsw_spacecraft"] = "truth"


def kinematic(s: dict) -> None:
    for d in s["hw"]["array_drive"]:
        d["drive_model"] = "kinematic"


#: (name, what it changes, changes) — the robustness variants, then the ablations.
VARIANTS = [
    ("sample", "the sample mission as it is (truth arrays +10.6 % inertia, drives +8.5 % rate, +10 % accel)", []),
    ("inertia +20 %", "truth arrays at 1.2x the nominal inertia", [array_inertia(1.2)]),
    ("inertia -20 %", "truth arrays at 0.8x the nominal inertia", [array_inertia(0.8)]),
    ("rate +25 %", "truth drives at 1.25x the nominal rate", [drive("max_rate_deg_s", 1.25)]),
    ("rate -25 %", "truth drives at 0.75x the nominal rate", [drive("max_rate_deg_s", 0.75)]),
    ("accel x2", "truth drives at 2x the nominal acceleration", [drive("accel_deg_s2", 2.0)]),
    ("accel x0.5", "truth drives at half the nominal acceleration", [drive("accel_deg_s2", 0.5)]),
    ("mode +30 %", "panel first mode 1.3x (1.95 Hz cantilevered)", [panel_frequency(1.3)]),
    ("mode -30 %", "panel first mode 0.7x (1.05 Hz cantilevered)", [panel_frequency(0.7)]),
    ("rate +25 %, accel x2", "truth drives at 1.25x the nominal rate and 2x its acceleration", [drive("max_rate_deg_s", 1.25), drive("accel_deg_s2", 2.0)]),
    ("worst corner", "inertia +20 %, rate +25 %, accel x2, mode -30 %", [array_inertia(1.2), drive("max_rate_deg_s", 1.25), drive("accel_deg_s2", 2.0), panel_frequency(0.7)]),
    ("ablation: feedforward off", "[fsw.control] coupling_compensation = false", [fsw("control", "coupling_compensation", False)]),
    ("ablation: no learning", "the FSW neither identifies the drives nor learns the coupling", [fsw("articulation", "identify_drive", False), fsw("control", "adapt_coupling", False)]),
    ("ablation: FSW nominal = truth", "fsw_spacecraft = \"truth\" (its mass properties, hinges frozen)", [fsw_truth]),
    ("ablation: kinematic drives", "drive_model = \"kinematic\" (joints on the smooth profile)", [kinematic]),
]


def fly(scenario: dict, hours: float) -> dict:
    out = {}
    for case in ("fixed", "sun_track"):
        out[case] = mission.run(scenario, hours=hours, case=case).summary
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--only", nargs="*", help="row names to run (default: all)")
    args = ap.parse_args(argv)
    base = mission.default_scenario()
    print(f"Sample mission, {args.hours:g} h compares (heliotrope {mission.__name__}):\n")
    print("| variant | change | fixed 2σ [deg] | articulating 2σ [deg] | ratio | articulating max rate [deg/s] | power coefficient (sunlit) | missed steps |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, what, changes in VARIANTS:
        if args.only and name not in args.only:
            continue
        s = copy.deepcopy(base)
        for change in changes:
            change(s)
        t0 = time.perf_counter()
        r = fly(s, args.hours)
        f, a = r["fixed"], r["sun_track"]
        ratio = a["pointing_error_2sigma_deg"] / f["pointing_error_2sigma_deg"]
        print(f"| {name} | {what} | {f['pointing_error_2sigma_deg']:.4f} | {a['pointing_error_2sigma_deg']:.4f} | {ratio:.3f} | "
              f"{a['max_body_rate_deg_s']:.3f} | {a['power_coefficient_mean_sunlit']:.3f} | {int(a['drive_missed_steps'])} |", flush=True)
        print(f"  ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
