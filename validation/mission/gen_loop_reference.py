"""Summary metrics of the default mission, stored before issue 13's loop optimisations.

Run with the build to be taken as the reference (``make develop`` at that commit):

    .venv/bin/python validation/mission/gen_loop_reference.py [--hours 6 24]

It runs the embedded sample mission (both array cases, the scenario's seed: runs are
deterministic) for each duration and writes ``loop_reference.json`` beside this file: every
``summary.json`` metric but the wall time, with the commit and the library versions that produced
them. ``tests/test_loop_reference.py`` compares today's runs against it at the tolerances of
``README.md`` in this folder.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import platform
import subprocess

import numpy as np

import heliotrope
from heliotrope import mission

HERE = pathlib.Path(__file__).resolve().parent


def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "crates"], cwd=HERE,
                           capture_output=True, text=True).stdout.strip()
    return out.stdout.strip() + ("-dirty" if dirty else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, nargs="+", default=[6.0])
    ap.add_argument("--out", type=pathlib.Path, default=HERE / "loop_reference.json")
    args = ap.parse_args()
    runs = {}
    for hours in args.hours:
        for case in mission.CASES:
            summary = mission.run(hours=hours, case=case).summary
            runs[f"{hours:g}h_{case}"] = {"hours": hours, "case": case,
                                          "summary": {k: v for k, v in summary.items() if k != "wall_time_s"}}
            print(f"{hours:g} h {case}: {summary['wall_time_s']:.1f} s")
    doc = {
        "generator": "validation/mission/gen_loop_reference.py",
        "commit": _commit(),
        "heliotrope": heliotrope.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "scenario": "embedded sample mission (examples/scenarios/sample_mission.toml), its own seed",
        "runs": runs,
    }
    args.out.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
