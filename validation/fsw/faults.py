"""The fault table of validation/fsw/README.md: each scenario of examples/scenarios/faults/ flown for
its 6 h (articulating arrays) against the sample mission without faults over the same 6 h.

    .venv/bin/python validation/fsw/faults.py            # about 3 min on one core

Prints a Markdown table (and writes it to validation/fsw/faults_table.md): per fault its scenario,
injection and detection times, the latency (for a drive also from the first move its healthy twin
made after the injection, test moves included), the pointing 2-sigma over payload operations after
the detection against the fault-free run's over the same window, the largest body rate from the
injection on, the DoD maximum and the estimator's 3-sigma containment over the run. Then the
power-safe scenario's mode: its entries, the time in it, the payload operations inside it (none),
the power coefficient and the stuck arrays' Sun angle inside and outside it, and the DoD maximum
against the same scenario flown with ``power_safe = false``.
"""

from __future__ import annotations

import copy
import pathlib
import sys

import numpy as np

from heliotrope import fault_metrics, mission

ROOT = pathlib.Path(__file__).resolve().parents[2]
FAULTS = ROOT / "examples" / "scenarios" / "faults"
sys.path.insert(0, str(pathlib.Path(__file__).parent))
from make_fault_scenarios import scenarios  # noqa: E402

COLUMNS = ("scenario", "kind", "target", "injected_s", "detected_s", "latency_s", "latency_from_move_s", "pointing_2sigma_deg",
           "pointing_2sigma_baseline_deg", "pointing_ratio", "max_body_rate_deg_s", "dod_max", "containment")


def cell(v) -> str:
    """A table cell: text as is, a missing value as a dash, a number to four figures."""
    if isinstance(v, str):
        return v
    if v is None or v != v:
        return "—"
    return f"{v:.4g}"


def power_safe_lines(scenario: dict, result) -> list[str]:
    """The power-safe scenario's mode, and its DoD flown without the mode."""
    tm = result.telemetry
    inside, lit = tm.power_safe_est == 1, tm.illumination > 0.5
    after = tm.t_s > min(f["detected_s"] for f in result.faults if f["injected_s"] is not None)
    pointed = inside & lit & (tm["mode"] == 1)
    entries = [f["detected_s"] for f in result.faults if f["kind"] == "power_safe_entered"]
    off = copy.deepcopy(scenario)
    off["fsw"].setdefault("fdir", {})["power_safe"] = False
    without = mission.run(off, case="sun_track").summary
    angle = np.nanmedian(np.r_[tm.array_sun_angle_deg_0[pointed], tm.array_sun_angle_deg_1[pointed]])
    limit = scenario["power"]["battery"]["dod_limit"]
    return [
        f"Power-safe scenario (both drives stuck at 1 h): {len(entries)} entries (first at {entries[0]:.0f} s), "
        f"{inside.mean() * 100:.1f} % of the run in the mode; payload operation samples inside it: "
        f"{int(tm.payload_op[inside].sum())}; sunlit power coefficient inside {tm.power_coeff[inside & lit].mean():.3f} "
        f"(Sun-pointed, slews over: {tm.power_coeff[pointed].mean():.3f}, stuck arrays' Sun angle median {angle:.2f} deg) "
        f"against {tm.power_coeff[~inside & lit & after].mean():.3f} outside it after the detection; "
        f"payload duty {result.summary['payload_duty_cycle']:.3f}; DoD max {result.summary['dod_max']:.3f} "
        f"(limit {limit:.2f}); with power_safe = false: DoD max {without['dod_max']:.3f}, "
        f"payload duty {without['payload_duty_cycle']:.3f}.",
    ]


def main() -> None:
    baseline_scenario = mission.load_scenario(ROOT / "examples" / "scenarios" / "sample_mission.toml")
    baseline = mission.run(baseline_scenario, hours=6.0, case="sun_track")
    false_alarms = [f for f in baseline.faults]
    rows, power_safe = [], None
    for name, _, _ in scenarios():
        scenario = mission.load_scenario(FAULTS / f"{name}.toml")
        result = mission.run(scenario, case="sun_track")
        table = fault_metrics.recovery(result, baseline, scenario)
        rows += [{"scenario": name, **r} for r in table.to_dict("records")]
        extra = [f for f in result.faults if f["injected_s"] is None]
        print(f"{name}: {len(extra)} other FDIR events: {extra}", file=sys.stderr)
        if name == "power_safe":
            power_safe = (scenario, result)
    lines = [
        f"Fault-free 6 h run: pointing 2-sigma {baseline.summary['pointing_error_2sigma_deg']:.4f} deg, "
        f"max body rate {baseline.summary['max_body_rate_deg_s']:.3f} deg/s, DoD max {baseline.summary['dod_max']:.3f}, "
        f"containment {baseline.summary['estimator_3sigma_containment']:.4f}, FDIR events {len(false_alarms)}.",
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    lines += ["| " + " | ".join(cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    lines += ["", *power_safe_lines(*power_safe)]
    text = "\n".join(lines) + "\n"
    (pathlib.Path(__file__).parent / "faults_table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
