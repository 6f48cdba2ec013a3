#!/usr/bin/env python3
"""Print the agreement table of heliotrope vs the stored engine outputs.

    .venv/bin/python validation/dynamics/compare.py

For every craft and block: the max over cases of
max|x - ref| / max|ref block| (the metric of tests/test_dynamics_oracles.py),
for heliotrope vs Pinocchio, heliotrope vs MuJoCo and Pinocchio vs MuJoCo.
Needs the heliotrope extension (``make develop``), not the engines.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def main() -> int:
    spec = importlib.util.spec_from_file_location("_gen", HERE / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = gen
    spec.loader.exec_module(gen)
    sys.path.insert(0, str(ROOT / "tests"))
    import heliotrope
    from test_dynamics_oracles import heliotrope_eval  # the exact calls the test makes

    data = json.loads((HERE / "reference_data.json").read_text())
    print(f"engines: pin {data['versions']['pin']}, mujoco {data['versions']['mujoco']}, "
          f"numpy {data['versions']['numpy']}, python {data['versions']['python']}")
    worst_all = 0.0
    for name, meta in data["crafts"].items():
        sc = heliotrope.Spacecraft.from_toml(ROOT / meta["toml"])
        blocks = {k: slice(a, b) for k, (a, b) in meta["blocks"].items()}
        for kind in ("orbital", "slow"):
            cases = [c for c in data["cases"] if c["craft"] == name and c["kind"] == kind]
            table: dict[str, dict[str, float]] = {}
            for c in cases:
                x = {k: np.array(v, dtype=float) for k, v in c["inputs"].items()}
                h = heliotrope_eval(sc, x)
                pairs = {
                    "helio-pin": (h, c["pinocchio"]),
                    "helio-mujoco": (h, c["mujoco"]),
                    "pin-mujoco": (c["mujoco"], c["pinocchio"]),
                }
                for label, (got, ref) in pairs.items():
                    for q in ("nudot", "H", "cnu"):
                        for b, e in gen.block_errors(blocks, got[q], ref[q]).items():
                            key = f"{q}[{b}]"
                            row = table.setdefault(key, {})
                            row[label] = max(row.get(label, 0.0), e)
                            if label.startswith("helio"):
                                worst_all = max(worst_all, e)
            print(f"\n{name}: {len(cases)} {kind} cases ({cases[0]['oracle_frame']} oracle)")
            print(f"  {'quantity[block]':24s} {'helio-pin':>10s} {'helio-mujoco':>13s} {'pin-mujoco':>11s}")
            for key, row in table.items():
                print(f"  {key:24s} {row['helio-pin']:10.1e} {row['helio-mujoco']:13.1e} {row['pin-mujoco']:11.1e}")
    print(f"\nworst heliotrope block-relative error: {worst_all:.2e} (tolerance 1e-10)")
    return 0 if worst_all <= 1e-10 else 1


if __name__ == "__main__":
    sys.exit(main())
