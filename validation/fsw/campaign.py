"""The dispersed campaign of issue 11: N runs of examples/scenarios/monte_carlo.toml
(initial attitude errors of several degrees and one fault per run among its dispersions), checked against
the limits the flight software must never break, with the worst runs and their seeds.

    .venv/bin/python validation/fsw/campaign.py --runs 200 --hours 1 --workers 2
    .venv/bin/python validation/fsw/campaign.py --report-only --out out/campaign-limits

Checks (each run):
  * max_body_rate_deg_s <= 1.6: slews are planned at up to 1.5 deg/s, and the feedback
    flies an attitude or estimate error out within that limit (0.1 deg/s for the rate
    loop's overshoot and the flexible panels);
  * dod_max <= power.battery.dod_limit of the scenario;
  * estimator_3sigma_containment >= 0.98.
Exit status 1 when a run fails a check or does not complete; the table is printed
(markdown) and written to OUT/limits.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "examples" / "scenarios" / "monte_carlo.toml"
RATE_LIMIT_DEG_S = 1.6
CONTAINMENT_MIN = 0.98
WORST_SHOWN = 5


def run_campaign(out: Path, runs: int, hours: float, workers: int, seed: int) -> None:
    cmd = [sys.executable, "-m", "heliotrope", "mc", str(SCENARIO), "--runs", str(runs), "--hours", str(hours),
           "--workers", str(workers), "--seed", str(seed), "--out", str(out), "--force", "--no-report"]
    subprocess.run(cmd, check=True)


def attitude_error_deg(row) -> float | None:
    """|initial.attitude_error_deg| of a run, when the campaign dispersed it."""
    cols = [c for c in row.index if "attitude_error_deg" in c]
    if not cols:
        return None
    values = []
    for c in cols:
        v = row[c]
        values.extend(list(v) if hasattr(v, "__len__") else [v])
    return float(sum(float(x) ** 2 for x in values) ** 0.5)


def fault_of(row) -> str:
    """The run's injected fault as `kind target @ start_s` ('-' when the campaign disperses none)."""
    raw = row.get("fault")
    if not isinstance(raw, str):
        return "-"
    faults = json.loads(raw)
    return ", ".join(f"{f['kind']} {f['target']} @ {float(f['start_s']):.0f} s" for f in faults) or "-"


def checks(dod_limit: float) -> list[tuple[str, str, float, bool]]:
    """(metric, label, bound, higher_is_worse)."""
    return [
        ("max_body_rate_deg_s", f"body rate <= {RATE_LIMIT_DEG_S} deg/s", RATE_LIMIT_DEG_S, True),
        ("dod_max", f"DoD <= {dod_limit:g}", dod_limit, True),
        ("estimator_3sigma_containment", f"3-sigma containment >= {CONTAINMENT_MIN}", CONTAINMENT_MIN, False),
    ]


def report(out: Path) -> tuple[str, bool]:
    from heliotrope.mc.store import read_results

    df = read_results(out)
    dod_limit = tomllib.loads(SCENARIO.read_text())["power"]["battery"]["dod_limit"]
    ok_runs = df[df["status"] == "ok"]
    failed = df[df["status"] != "ok"]
    lines = [f"{len(df)} runs, {len(ok_runs)} completed, {len(failed)} failed"]
    if "fault" in df:
        kinds = df["fault"].map(lambda raw: ",".join(f["kind"] for f in json.loads(raw)) if isinstance(raw, str) else "-")
        lines.append("faults: " + ", ".join(f"{k} {n}" for k, n in kinds.value_counts().sort_index().items()))
    summary = {"runs": int(len(df)), "completed": int(len(ok_runs)), "failed": failed["run_id"].tolist(), "checks": {}}
    passed = len(failed) == 0 and len(df) > 0
    for key, label, bound, higher_worse in checks(dod_limit):
        v = ok_runs[key].astype(float)
        bad = ok_runs[(v > bound) if higher_worse else (v < bound)]
        worst = ok_runs.assign(_v=v).sort_values("_v", ascending=not higher_worse).head(WORST_SHOWN)
        passed &= bad.empty
        lines.append("")
        lines.append(f"### {label}: {len(bad)} of {len(ok_runs)} runs outside; worst {v.max() if higher_worse else v.min():.4g}")
        lines.append("")
        lines.append(f"| run | seed | {key} | initial attitude error [deg] | max_slew_rate_deg_s | fault |")
        lines.append("|---|---|---|---|---|---|")
        for _, r in worst.iterrows():
            a = attitude_error_deg(r)
            lines.append(f"| {int(r['run_id'])} | {int(r['seed'])} | {float(r[key]):.4g} | "
                         f"{'-' if a is None else f'{a:.2f}'} | {float(r['max_slew_rate_deg_s']):.3f} | {fault_of(r)} |")
        summary["checks"][key] = {"bound": bound, "outside": bad["run_id"].tolist(),
                                  "worst": [{"run_id": int(r["run_id"]), "seed": int(r["seed"]), "value": float(r[key]),
                                             "fault": fault_of(r)} for _, r in worst.iterrows()]}
    for _, r in failed.iterrows():
        lines.append(f"\nrun {int(r['run_id'])} (seed {int(r['seed'])}) did not complete: {r['error']}")
    (out / "limits.json").write_text(json.dumps(summary, indent=2))
    return "\n".join(lines), passed


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "out" / "campaign-limits")
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--hours", type=float, default=1.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--report-only", action="store_true", help="check the campaign already in --out")
    a = p.parse_args()
    if not a.report_only:
        run_campaign(a.out, a.runs, a.hours, a.workers, a.seed)
    text, passed = report(a.out)
    print(text)
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
