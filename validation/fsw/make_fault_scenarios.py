"""Writes examples/scenarios/faults/<kind>.toml: the sample mission cut to 6 h with one fault.

Each file is examples/scenarios/sample_mission.toml verbatim except ``duration_h = 6.0`` and a
``[[fault]]`` table appended, so they follow the sample mission (tests/test_faults.py checks the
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

DURATION = "duration_h = 24.0\n"


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def scenario_text(kind: str, what: str, fields: dict) -> str:
    """The sample mission, 6 h, with the one ``[[fault]]``."""
    text = SAMPLE.read_text()
    if text.count(DURATION) != 1:
        raise SystemExit(f"{SAMPLE}: expected one line {DURATION.strip()!r} to edit")
    head = (f"# Fault scenario {kind!r} (written by validation/fsw/make_fault_scenarios.py; do not edit):\n"
            f"# the sample mission for 6 h, and {what}.\n\n")
    body = text.replace(DURATION, "duration_h = 6.0\n")
    fault = "\n[[fault]]\n" + f'kind = "{kind}"\n' + "".join(f"{k} = {_toml_value(v)}\n" for k, v in fields.items())
    return head + body + fault


def expected() -> dict[str, str]:
    """File name -> text of every fault scenario."""
    return {f"{kind}.toml": scenario_text(kind, what, fields) for kind, what, fields in FAULTS}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, text in expected().items():
        (OUT / name).write_text(text)
        print(OUT / name)


if __name__ == "__main__":
    main()
