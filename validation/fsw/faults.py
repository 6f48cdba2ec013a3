"""The fault table of validation/fsw/README.md: each scenario of examples/scenarios/faults/ flown for
its 6 h (articulating arrays) against the sample mission without faults over the same 6 h.

    .venv/bin/python validation/fsw/faults.py            # about 3 min on one core

Prints a Markdown table (and writes it to validation/fsw/faults_table.md): per fault its injection
and detection times, the latency (for a drive also from the first step its healthy twin took after
the injection: a drive at rest shows nothing, so a fault in eclipse, where the arrays hold, waits
for the eclipse exit), the pointing 2-sigma over payload operations after the detection against the
fault-free run's over the same window, the largest body rate from the injection on, the DoD
maximum and the estimator's 3-sigma containment over the run.
"""

from __future__ import annotations

import pathlib
import sys

from heliotrope import fault_metrics, mission

ROOT = pathlib.Path(__file__).resolve().parents[2]
FAULTS = ROOT / "examples" / "scenarios" / "faults"
sys.path.insert(0, str(pathlib.Path(__file__).parent))
from make_fault_scenarios import FAULTS as KINDS  # noqa: E402

COLUMNS = ("kind", "target", "injected_s", "detected_s", "latency_s", "latency_from_move_s", "pointing_2sigma_deg",
           "pointing_2sigma_baseline_deg", "pointing_ratio", "max_body_rate_deg_s", "dod_max", "containment")


def _cell(v) -> str:
    if isinstance(v, str):
        return v
    if v is None or v != v:
        return "—"
    return f"{v:.4g}"


def main() -> None:
    baseline_scenario = mission.load_scenario(ROOT / "examples" / "scenarios" / "sample_mission.toml")
    baseline = mission.run(baseline_scenario, hours=6.0, case="sun_track")
    false_alarms = [f for f in baseline.faults]
    rows = []
    for kind, _, _ in KINDS:
        scenario = mission.load_scenario(FAULTS / f"{kind}.toml")
        result = mission.run(scenario, case="sun_track")
        table = fault_metrics.recovery(result, baseline, scenario)
        rows += table.to_dict("records")
        extra = [f for f in result.faults if f["injected_s"] is None]
        print(f"{kind}: {len(extra)} other FDIR events: {extra}", file=sys.stderr)
    lines = [
        f"Fault-free 6 h run: pointing 2-sigma {baseline.summary['pointing_error_2sigma_deg']:.4f} deg, "
        f"max body rate {baseline.summary['max_body_rate_deg_s']:.3f} deg/s, DoD max {baseline.summary['dod_max']:.3f}, "
        f"containment {baseline.summary['estimator_3sigma_containment']:.4f}, FDIR events {len(false_alarms)}.",
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    lines += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    text = "\n".join(lines) + "\n"
    (pathlib.Path(__file__).parent / "faults_table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
