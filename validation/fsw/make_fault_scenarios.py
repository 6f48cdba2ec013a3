"""Writes examples/scenarios/faults/<kind>.toml: the sample mission cut to 6 h with one fault.

Each file is examples/scenarios/sample_mission.toml verbatim except ``duration_h = 6.0`` and its
``[[fault]]`` tables appended, so they follow the sample mission (tests/test_faults.py checks the
committed files equal this script's output). Run from the repository root:

    .venv/bin/python validation/fsw/make_fault_scenarios.py
"""

from __future__ import annotations

import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "examples" / "scenarios" / "sample_mission.toml"
OUT = ROOT / "examples" / "scenarios" / "faults"

#: One fault per kind: (kind, what it does, the [[fault]] fields after ``kind``).
FAULTS = (
    ("wheel_failure", "reaction wheel rw2's motor dies at 1 h (it spins down by friction)",
     {"target": "rw2", "start_s": 3600.0}),
    ("star_tracker_outage", "both star-tracker heads give no valid output for 2 h from 0.5 h",
     {"target": "star_tracker", "start_s": 1800.0, "end_s": 9000.0}),
    ("drive_stuck", "the +Y array's drive stops where it is at 1 h and refuses every later command",
     {"target": "array_py", "start_s": 3600.0}),
    ("gyro_bias_step", "the gyro's bias steps by (10, -5, 3) deg/h at 1 h",
     {"target": "gyro", "start_s": 3600.0, "bias_deg_h": [10.0, -5.0, 3.0]}),
    ("magnetometer_failure", "the magnetometer gives no valid output from 1 h on",
     {"target": "magnetometer", "start_s": 3600.0}),
    ("gps_outage", "the GPS receiver gives no fix for 1 h from 1 h",
     {"target": "gps", "start_s": 3600.0, "end_s": 7200.0}),
    ("drive_missed_steps", "the -Y array's drive loses the next 100 full steps (1.8 deg) it counts from 1 h",
     {"target": "array_my", "start_s": 3600.0, "steps": 100}),
)

#: Scenarios of several faults: (file name, what happens, the [[fault]] tables).
COMBINED = (
    # Power-safe mode: with both drives stuck the arrays stay where they stopped while the bus
    # points its payload at the targets; their faces see the Sun at whatever angle the attitude
    # gives: the battery no longer recharges over an orbit (DoD 0.34 in 6 h with
    # power_safe = false, limit 0.20; validation/fsw/faults.py).
    ("power_safe", "both arrays' drives stop where they are at 1 h (a common-cause fault of the drive electronics): "
     "the flight software must turn the stuck arrays' faces to the Sun to keep the battery within its limit",
     [{"kind": "drive_stuck", "target": "array_py", "start_s": 3600.0},
      {"kind": "drive_stuck", "target": "array_my", "start_s": 3600.0}]),
)

DURATION = "duration_h = 24.0\n"


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _fault_table(fault: dict) -> str:
    return "\n[[fault]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in fault.items())


def scenario_text(name: str, what: str, faults: list[dict]) -> str:
    """The sample mission, 6 h, with its ``[[fault]]`` tables."""
    text = SAMPLE.read_text()
    if text.count(DURATION) != 1:
        raise SystemExit(f"{SAMPLE}: expected one line {DURATION.strip()!r} to edit")
    head = (f"# Fault scenario {name!r} (written by validation/fsw/make_fault_scenarios.py; do not edit):\n"
            f"# the sample mission for 6 h, and {what}.\n\n")
    body = text.replace(DURATION, "duration_h = 6.0\n")
    return head + body + "".join(_fault_table(f) for f in faults)


def scenarios() -> list[tuple[str, str, list[dict]]]:
    """(name, what, faults) of every fault scenario: one per kind, then the combined ones."""
    return [(kind, what, [{"kind": kind, **fields}]) for kind, what, fields in FAULTS] + [tuple(c) for c in COMBINED]


def expected() -> dict[str, str]:
    """File name -> text of every fault scenario."""
    return {f"{name}.toml": scenario_text(name, what, faults) for name, what, faults in scenarios()}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, text in expected().items():
        (OUT / name).write_text(text)
        print(OUT / name)


if __name__ == "__main__":
    main()
