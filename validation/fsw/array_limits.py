"""Articulation figures of a run's telemetry (issue 11): the array-to-Sun angle in
the 120 s after each eclipse exit (pre-positioning), and each array's angle range
against its travel limit (cable wrap).

    .venv/bin/python -m heliotrope run examples/scenarios/sample_mission.toml --hours 72 --out out/limits72 --no-figures
    .venv/bin/python validation/fsw/array_limits.py out/limits72/telemetry_sun_track.parquet

The travel limit is the flown scenario's `[fsw.articulation] travel_limit_deg` (`--scenario`,
default the sample mission; `--travel-limit-deg` overrides it). An eclipse exit is a sample
whose illumination is > 0 after one at 0; the window is the 120 s from there. Exit status 1
when an angle leaves the travel limit.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

WINDOW_S = 120.0
SAMPLE = Path(__file__).resolve().parents[2] / "examples" / "scenarios" / "sample_mission.toml"


FSW_DEFAULT_TRAVEL_LIMIT_DEG = 270.0   # crates/fsw/src/config.rs


def travel_limits_deg(scenario: Path, n: int) -> list[float]:
    """`[fsw.articulation] travel_limit_deg` of a scenario file, one per array (one value or one per
    array; absent: the flight software's default; 0: no limit)."""
    doc = tomllib.loads(scenario.read_text())
    v = doc.get("fsw", {}).get("articulation", {}).get("travel_limit_deg", FSW_DEFAULT_TRAVEL_LIMIT_DEG)
    values = [float(x) for x in v] if isinstance(v, list) else [float(v)] * n
    return [x if x > 0.0 else float("inf") for x in values]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("telemetry", help="telemetry_*.parquet of a run")
    p.add_argument("--scenario", type=Path, default=SAMPLE, help="the scenario flown (its travel limit)")
    p.add_argument("--travel-limit-deg", type=float, default=None, help="instead of the scenario's")
    a = p.parse_args()
    df = pq.read_table(a.telemetry).to_pandas()
    t = df["t_s"].to_numpy()
    lit = df["illumination"].to_numpy() > 0.0
    exits = t[1:][lit[1:] & ~lit[:-1]]
    joints = sorted(int(c.rsplit("_", 1)[1]) for c in df.columns if c.startswith("array_sun_angle_deg_"))
    after = np.zeros(len(t), dtype=bool)
    for te in exits:
        after |= (t >= te) & (t < te + WINDOW_S)
    angles = np.concatenate([df[f"array_sun_angle_deg_{j}"].to_numpy()[after & lit] for j in joints]) if joints else np.array([])
    print(f"{len(exits)} eclipse exits; array-Sun angle in the {WINDOW_S:.0f} s after each ({angles.size} samples, all arrays):")
    if angles.size:
        q = np.percentile(angles, [50, 95, 99, 100])
        print(f"  median {q[0]:.2f} deg, 95 % {q[1]:.2f} deg, 99 % {q[2]:.2f} deg, max {q[3]:.2f} deg; "
              f"{int((angles > 30.0).sum())} samples above 30 deg")
    limits = (travel_limits_deg(a.scenario, len(joints)) if a.travel_limit_deg is None
              else [a.travel_limit_deg] * len(joints))
    within = True
    for j, limit in zip(joints, limits):
        th = df[f"theta_deg_{j}"].to_numpy()
        lo, hi = float(np.nanmin(th)), float(np.nanmax(th))
        ok = max(abs(lo), abs(hi)) <= limit + 1e-6
        within &= ok
        print(f"  array {j}: theta in [{lo:.1f}, {hi:.1f}] deg ({'within' if ok else 'OUTSIDE'} +-{limit:g})")
    return 0 if within else 1


if __name__ == "__main__":
    sys.exit(main())
