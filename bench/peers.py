"""``make bench-peers``: heliotrope against Basilisk on one configuration, loop against loop and
process against process, from one invocation.

    .venv/bin/python bench/peers.py [--scenario FILE] [--hours H] [--repeats N] [--basilisk-python PY]

The configuration is a heliotrope scenario (default: the sample mission). This script derives the
Basilisk side's inputs from it (bench/basilisk_peer.py builds the Basilisk simulation from them):
the truth craft (hub, two single-axis arrays, four wheels with their limits), the FSW's nominal
inertia, the orbit's initial GCRF state (heliotrope's own TLE at the epoch), heliotrope's Sun and
Earth orientation at the epoch, the rates, the power parameters. Then it runs, interleaved,
``repeats`` times each:

- heliotrope: the mission loop in a child process (``mission.run``: its ``wall_time_s`` and the
  CPU time of the call), then ``heliotrope run FILE --out DIR --hours H --no-figures`` as a whole
  process (start-up, the loop, summary.json and Parquet);
- Basilisk: ``basilisk_peer.py SPEC`` (the loop's time is ``ExecuteSimulation()``; the process
  time includes importing Basilisk and building the simulation),

and prints the medians and their ratios. See bench/README.md for what each side computes.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import sys
import tempfile
from dataclasses import dataclass

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

import heliotrope
from heliotrope import bench, env, mission, model, orbit

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_SCENARIO = ROOT / "examples" / "scenarios" / "sample_mission.toml"
BASILISK_SCRIPT = ROOT / "bench" / "basilisk_peer.py"
DEFAULT_BASILISK_PYTHON = ROOT / ".venv-peers" / "bin" / "python"
# The one ground site Basilisk's locationPointing tracks all day (Boulder, CO); heliotrope schedules
# its scenario's targets instead (see bench/README.md).
PEER_SITE = {"lat_deg": 40.015, "lon_deg": -105.27, "alt_m": 1655.0}
SUN_RATE_STEP_S = 600.0                  # central difference for the Sun's geocentric velocity


class PeerSpecError(ValueError):
    """The scenario lacks something the Basilisk side needs; names the key."""


def _need(table: dict, path: str):
    node = table
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise PeerSpecError(f"bench-peers needs {path} in the scenario (the Basilisk side is built from it)")
        node = node[key]
    return node


def _initial_orbit(scenario: dict) -> orbit.Tle:
    o = _need(scenario, "orbit")
    if "tle" in o:
        return orbit.Tle(*o["tle"])
    return orbit.sso_orbit(_need(scenario, "orbit.alt_km"), _need(scenario, "orbit.ltan_h"),
                           _need(scenario, "mission.epoch"))


def _shift(inertia: np.ndarray, mass: float, d: np.ndarray) -> np.ndarray:
    """Parallel-axis term: ``inertia`` about a CoM moved to a point ``d`` away from it [kg m^2]."""
    return inertia + mass * (d @ d * np.eye(3) - np.outer(d, d))


def _rigid_array(array: dict, bodies: list[dict]) -> dict:
    """One array as Basilisk's single spinning body: the body on the bus joint with every body hinged
    below it frozen at angle 0 (a flexible panel becomes rigid). Mass [kg], CoM from the joint point
    and inertia about that CoM, both in the array's frame; inertia about the joint axis [kg m^2]."""
    parts = [(array["mass_kg"], np.asarray(array["joint"]["child_com_m"], float), np.asarray(array["inertia_kg_m2"]))]
    frames = {array["name"]: np.zeros(3)}            # frame origins (joint points) in the array's frame
    for b in bodies:                                 # parents come before their children
        parent = b.get("joint", {}).get("parent")
        if parent in frames:
            frames[b["name"]] = frames[parent] + np.asarray(b["joint"]["position_m"], float)
            parts.append((b["mass_kg"], frames[b["name"]] + b["joint"]["child_com_m"], np.asarray(b["inertia_kg_m2"])))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(_shift(i, m, c - com) for m, c, i in parts)
    e = np.asarray(array["joint"]["axis"], float)
    e /= np.linalg.norm(e)
    return {"name": array["name"], "mass_kg": mass, "inertia_kg_m2": inertia.tolist(), "axis": e.tolist(),
            "position_m": array["joint"]["position_m"], "child_com_m": com.tolist(),
            "power_face_normal_s": [0.0, 0.0, 1.0], "axis_inertia_kg_m2": float(e @ _shift(inertia, mass, com) @ e),
            "lumped_bodies": list(frames)}


def peer_spec(scenario: dict, hours: float) -> dict:
    """The Basilisk side's inputs, all taken from ``scenario`` (SI units, GCRF)."""
    epoch = _need(scenario, "mission.epoch")
    r_km, v_km_s = _initial_orbit(scenario).state_eci(0.0)
    sun = [np.asarray(env.sun_position_eci_km(env.Epoch(epoch) + dt)) * 1e3
           for dt in (-SUN_RATE_STEP_S, 0.0, SUN_RATE_STEP_S)]
    truth = heliotrope.Spacecraft.from_dict(_need(scenario, "spacecraft")).to_dict()
    fsw = scenario.get("fsw_spacecraft", "truth")
    nominal = heliotrope.Spacecraft.from_dict(scenario["spacecraft"] if fsw == "truth" else fsw)
    bus = truth["body"][0]
    arrays = [b for b in truth["body"][1:] if b["joint"]["parent"] == bus["name"]]
    if len(arrays) != 2 or len(truth["wheel"]) != 4:
        raise PeerSpecError("bench-peers compares a bus with two arrays on it and four wheels; "
                            f"the scenario has {len(arrays)} arrays on the bus and {len(truth['wheel'])} wheels")
    hw_wheels = {w["name"]: w for w in _need(scenario, "hw.reaction_wheel")}
    speeds_rpm = _need(scenario, "initial.wheel_speed_rpm")
    array_power = _need(scenario, "power.array")
    battery = _need(scenario, "power.battery")
    rates = _need(scenario, "rates")
    capacity_j = battery["capacity_wh"] * 3600.0
    return {
        "duration_s": hours * 3600.0,
        "dynamics_hz": rates["dynamics_hz"], "fsw_hz": rates["fsw_hz"], "environment_hz": rates["environment_hz"],
        "r_eci_m": (np.asarray(r_km) * 1e3).tolist(), "v_eci_m_s": (np.asarray(v_km_s) * 1e3).tolist(),
        "omega_b_rad_s": np.radians(_need(scenario, "initial.omega_b_deg_s")).tolist(),
        "sun_eci_m": sun[1].tolist(), "sun_velocity_eci_m_s": ((sun[2] - sun[0]) / (2 * SUN_RATE_STEP_S)).tolist(),
        "c_itrf_eci": np.asarray(env.c_itrf_eci(epoch)).tolist(),
        "hub": {"mass_kg": bus["mass_kg"], "inertia_kg_m2": bus["inertia_kg_m2"]},
        "arrays": [_rigid_array(a, truth["body"]) for a in arrays],
        "wheels": [{"axis": w["axis"], "spin_inertia_kg_m2": w["spin_inertia_kg_m2"], "initial_speed_rpm": rpm,
                    "max_speed_rpm": _need(hw_wheels, f"{w['name']}.max_speed_rpm"),
                    "max_torque_nm": _need(hw_wheels, f"{w['name']}.max_torque_nm")}
                   for w, rpm in zip(truth["wheel"], speeds_rpm)],
        "system_inertia_kg_m2": np.asarray(model.lumped_inertia(nominal, [0.0] * nominal.n_joints)[0]).tolist(),
        "target": PEER_SITE | {"mask_deg": _need(scenario, "targets.mask_deg")},
        "power": {"panel_area_m2": (array_power["strings"] * array_power["cells_per_string"]
                                    * array_power["cell_area_m2"]),
                  "cell_efficiency": array_power["cell_efficiency"], "load_w": battery["load_w"],
                  "capacity_j": capacity_j, "initial_charge_j": (1.0 - battery["initial_dod"]) * capacity_j},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", type=pathlib.Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--hours", type=float, default=None, help="simulated duration (default: the scenario's)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--basilisk-python", type=pathlib.Path, default=DEFAULT_BASILISK_PYTHON)
    parser.add_argument("--summary-json", type=pathlib.Path, default=None,
                        help="also write the medians there (what `heliotrope bench --with peers` prints)")
    args = parser.parse_args(argv)
    console = Console(width=None if sys.stdout.isatty() else 130)
    if args.repeats < 1 or (args.hours is not None and not args.hours > 0):
        console.print("[bold red]error[/]: --repeats must be >= 1 and --hours > 0")
        return 2
    if not args.basilisk_python.exists():
        console.print(f"[bold red]error[/]: {args.basilisk_python} not found (make bench-peers installs it)")
        return 2
    try:
        scenario = mission.load_scenario(args.scenario)
        hours = args.hours if args.hours is not None else _need(scenario, "mission.duration_h")
        spec = peer_spec(scenario, hours)
    except (heliotrope.ConfigError, PeerSpecError) as e:
        console.print(f"[bold red]error[/]: {escape(str(e))}")
        return 2

    with tempfile.TemporaryDirectory(prefix="heliotrope-peers-") as tmp:
        work = pathlib.Path(tmp)
        spec_path = work / "basilisk_spec.json"
        spec_path.write_text(json.dumps(spec, indent=1))
        sides = {
            "heliotrope": lambda: _heliotrope_once(args.scenario, work / "heliotrope", hours),
            "Basilisk": lambda: _basilisk_once(args.basilisk_python, spec_path),
        }
        runs: dict[str, list[Run]] = {name: [] for name in sides}
        console.print(f"bench-peers: {args.scenario.name}, {hours:g} h, RK4 at {spec['dynamics_hz']:g} Hz, "
                      f"FSW {spec['fsw_hz']:g} Hz, environment {spec['environment_hz']:g} Hz; "
                      f"{args.repeats} interleaved runs per side (load average {os.getloadavg()[0]:.1f} "
                      f"on {os.cpu_count()} cores)")
        for i in range(args.repeats):
            for name in (list(sides) if i % 2 == 0 else list(sides)[::-1]):
                try:
                    run = sides[name]()
                except bench.BenchError as e:
                    console.print(f"[bold red]error[/]: {name} run failed: {escape(str(e))}")
                    return 1
                runs[name].append(run)
                line = (f"  run {i + 1} {name}: loop {run.loop_wall_s:.2f} s ({run.loop_cpu_s:.2f} s CPU), "
                        f"process {run.process.wall_s:.2f} s ({run.process.cpu_s:.2f} s CPU)  {run.note}")
                console.print(escape(line))

    rows = {"mission loop, wall (s)": lambda r: r.loop_wall_s, "mission loop, CPU (s)": lambda r: r.loop_cpu_s,
            "whole process, wall (s)": lambda r: r.process.wall_s, "whole process, CPU (s)": lambda r: r.process.cpu_s}
    table = Table(title=f"heliotrope vs Basilisk, {hours:g} h simulated (medians of {args.repeats})")
    for col in ("", "heliotrope", "Basilisk", "Basilisk / heliotrope"):
        table.add_column(col, justify="right")
    medians = {}
    for row, value in rows.items():
        m = medians[row] = {n: bench.median(value(r) for r in v) for n, v in runs.items()}
        table.add_row(row, f"{m['heliotrope']:.2f}", f"{m['Basilisk']:.2f}", f"{m['Basilisk'] / m['heliotrope']:.1f}x")
    console.print(table)
    if args.summary_json is not None:
        args.summary_json.write_text(json.dumps({"hours": hours, "repeats": args.repeats, "medians": medians}))
    console.print(f"load average at the end: {os.getloadavg()[0]:.1f}")
    console.print("loop: heliotrope's wall_time_s (and the CPU time of its mission.run call) vs Basilisk's "
                  "ExecuteSimulation(); process: each command from start to exit (imports, set-up, heliotrope's "
                  "outputs). On a loaded machine wall times stretch with the load; the CPU rows much less.")
    return 0


@dataclass(frozen=True)
class Run:
    """One run of one side: its loop's wall and CPU time [s], the whole process, a line on the result."""

    loop_wall_s: float
    loop_cpu_s: float
    process: bench.Process
    note: str


def _heliotrope_once(scenario: pathlib.Path, out: pathlib.Path, hours: float) -> Run:
    """The loop timed in a child of its own (mission.run), then the CLI run as a whole process."""
    loop = bench.mission_loop(scenario, hours)
    shutil.rmtree(out, ignore_errors=True)  # each repeat writes afresh (the CLI refuses a used --out)
    process = bench.run_process(bench.run_command(scenario, out, hours))
    s = loop.summary
    return Run(loop.wall_s, loop.cpu_s, process, f"(pointing 2-sigma {s['pointing_error_2sigma_deg']:.3f} deg, "
                                                 f"{s['slew_count']:.0f} slews, {s['array_steps']:.0f} array steps)")


def _basilisk_once(python: pathlib.Path, spec_path: pathlib.Path) -> Run:
    process = bench.run_process([str(python), str(BASILISK_SCRIPT), str(spec_path)])
    r = json.loads(process.stdout.splitlines()[-1])
    return Run(r["execute_s"], r["execute_cpu_s"], process,
               f"(pointing error at the end {r['pointing_error_end_deg']:.3f} deg, "
               f"battery {r['battery_wh_end']:.0f} Wh, altitude {r['altitude_end_km']:.0f} km)")


if __name__ == "__main__":
    sys.exit(main())
