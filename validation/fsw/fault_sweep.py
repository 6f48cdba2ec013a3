"""Detection latency wherever a fault falls: the sample mission with one fault injected at points
spread over one orbit, and the fault-free drive variants, for the table of validation/fsw/README.md.

    .venv/bin/python validation/fsw/fault_sweep.py          # about 15 min on one core

Injection times: eight evenly spread over the orbit from 1 h, plus one in the middle of the first
slew after 1 h and one 20 s before the first sunrise after 1 h (arrays pre-positioning). At each,
in separate runs: ``drive_stuck`` on each array, ``drive_missed_steps`` (100 steps, 1.8 deg) on each
array, and ``wheel_failure`` (the wheels in turn). Each run lasts until ``WINDOW_S`` after its
injection; the pointing ratio is over payload operations after the detection against the fault-free
run's over the same window (NaN when that window holds none). The phase column is the fault-free
run's state at the injection (sunlit, eclipse, eclipse within 2 min of sunrise, each with ", slew"
when a slew is under way). Then every drive variant of validation/mission/robustness.py flies the 6 h sample mission
without faults: a healthy drive must never be flagged (the FDIR events of each run are listed).

Writes validation/fsw/fault_sweep_table.md and prints it.

    .venv/bin/python validation/fsw/fault_sweep.py --random 12 --seed 3   # other fault times

draws the injection times uniformly over the same orbit instead (the faults as above, no drive
variants) and writes validation/fsw/fault_sweep_random_table.md.
"""

from __future__ import annotations

import argparse
import copy
import math
import pathlib
import sys

import numpy as np

from heliotrope import fault_metrics, mission

HERE = pathlib.Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "mission")]
import robustness  # noqa: E402
from faults import cell  # noqa: E402

#: Each run goes on this long after its injection [s] (pointing after the recovery).
WINDOW_S = 2700.0
#: The first injection [s] (the filter and the drive identification settled).
FIRST_S = 3600.0
#: Points spread evenly over the orbit.
SPREAD = 8
ARRAYS = ("array_py", "array_my")
WHEELS = ("rw1", "rw2", "rw3", "rw4")
#: The drive variants of the robustness table (fault-free runs for false alarms).
DRIVE_VARIANTS = ("sample", "rate +25 %", "rate -25 %", "accel x2", "accel x0.5", "worst corner")
COLUMNS = ("kind", "target", "phase", "injected_s", "detected_s", "latency_s", "pointing_ratio", "max_body_rate_deg_s", "dod_max")


def orbit_period_s(scenario: dict) -> float:
    r = 6378137.0 + scenario["orbit"]["alt_km"] * 1e3
    return 2.0 * math.pi * math.sqrt(r ** 3 / 3.986004418e14)


def phase(tb, t_s: float) -> str:
    """The fault-free run's state at ``t_s``: sunlit or eclipse (``before sunrise`` within 2 min
    of it), and whether a slew is under way."""
    i = int(np.searchsorted(tb.t_s.to_numpy(), t_s))
    lit = tb.illumination.to_numpy() > 0.5
    if lit[i]:
        where = "sunlit"
    else:
        rise = i + int(np.argmax(lit[i:]))
        where = "eclipse, before sunrise" if tb.t_s.iloc[rise] - t_s <= 120.0 else "eclipse"
    return where + (", slew" if tb.slewing.iloc[i] else "")


def injection_times(tb, period_s: float) -> list[float]:
    """Eight evenly over one orbit, the middle of the first slew and 20 s before the first sunrise."""
    times = [FIRST_S + k * period_s / SPREAD for k in range(SPREAD)]
    after = tb[tb.t_s >= FIRST_S]
    slewing = after.slewing.to_numpy().astype(bool)
    start = int(np.argmax(slewing))
    end = start + int(np.argmax(~slewing[start:]))
    times.append(round(float(after.t_s.iloc[(start + end) // 2]), 1))
    lit = after.illumination.to_numpy() > 0.5
    dark = int(np.argmax(~lit))
    rise = dark + int(np.argmax(lit[dark:]))
    times.append(round(float(after.t_s.iloc[rise]) - 20.0, 1))
    return sorted(times)


def faults_at(t_s: float, k: int) -> list[dict]:
    out = [{"kind": "drive_stuck", "target": a, "start_s": t_s} for a in ARRAYS]
    out += [{"kind": "drive_missed_steps", "target": a, "start_s": t_s, "steps": 100} for a in ARRAYS]
    out.append({"kind": "wheel_failure", "target": WHEELS[k % len(WHEELS)], "start_s": t_s})
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--random", type=int, metavar="N", help="N injection times drawn uniformly over the orbit")
    p.add_argument("--seed", type=int, default=0, help="the draw's seed (with --random)")
    args = p.parse_args()
    base = mission.default_scenario()
    period = orbit_period_s(base)
    times_hours = (FIRST_S + period + WINDOW_S) / 3600.0 + 0.1
    baseline = mission.run(base, hours=times_hours, case="sun_track")
    tb = baseline.telemetry
    if args.random:
        draw = np.random.default_rng(args.seed).uniform(FIRST_S, FIRST_S + period, args.random)
        times = sorted(round(float(t), 1) for t in draw)
    else:
        times = injection_times(tb, period)
    rows = []
    for k, t in enumerate(times):
        where = phase(tb, t)
        for fault in faults_at(t, k):
            s = copy.deepcopy(base)
            s["fault"] = [fault]
            r = mission.run(s, hours=(t + WINDOW_S) / 3600.0, case="sun_track")
            row = fault_metrics.recovery(r, baseline, s).iloc[0].to_dict()
            row["phase"] = where
            rows.append(row)
            extra = [f for f in r.faults if f["injected_s"] is None]
            print(f"{fault['kind']} {fault['target']} at {t:.0f} s ({where}): latency {row['latency_s']:.1f} s, "
                  f"pointing ratio {row['pointing_ratio']:.3f}, other events {extra}", file=sys.stderr, flush=True)
    lines = [f"Orbit period {period:.0f} s; each run until {WINDOW_S:.0f} s after its injection; "
             f"fault-free pointing 2-sigma {baseline.summary['pointing_error_2sigma_deg']:.4f} deg.", ""]
    for kind in ("drive_stuck", "drive_missed_steps", "wheel_failure"):
        lat = [r["latency_s"] for r in rows if r["kind"] == kind]
        ratio = [r["pointing_ratio"] for r in rows if r["kind"] == kind and r["pointing_ratio"] == r["pointing_ratio"]]
        lines.append(f"- {kind}: {len(lat)} runs, latency max {max(lat):.1f} s, median {float(np.median(lat)):.1f} s, "
                     f"undetected {sum(1 for x in lat if x != x)}; pointing ratio max {max(ratio):.3f}; "
                     f"DoD max {max(r['dod_max'] for r in rows if r['kind'] == kind):.3f}")
    lines += ["", "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    if args.random:
        text = "\n".join([f"Injection times drawn uniformly over one orbit from {FIRST_S:.0f} s (seed {args.seed}).", ""] + lines) + "\n"
        (HERE / "fault_sweep_random_table.md").write_text(text)
        print(text)
        return
    lines += ["", "Fault-free 6 h runs of the drive variants (validation/mission/robustness.py): FDIR events.", "",
              "| variant | change | FDIR events | pointing 2σ [deg] | array steps |", "|---|---|---|---|---|"]
    for name, what, changes in robustness.VARIANTS:
        if name not in DRIVE_VARIANTS:
            continue
        s = copy.deepcopy(base)
        for change in changes:
            change(s)
        r = mission.run(s, hours=6.0, case="sun_track")
        events = ", ".join(f"{f['kind']} {f['target']} at {f['detected_s']:.0f} s" for f in r.faults) or "none"
        lines.append(f"| {name} | {what} | {events} | {r.summary['pointing_error_2sigma_deg']:.4f} | "
                     f"{int(r.summary['array_steps'])} |")
        print(lines[-1], file=sys.stderr, flush=True)
    text = "\n".join(lines) + "\n"
    (HERE / "fault_sweep_table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
