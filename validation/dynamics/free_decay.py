#!/usr/bin/env python3
"""MuJoCo reference trajectory of the flexible craft ringing (free decay).

The sample mission's truth craft (``examples/spacecraft/flexible.toml``):
both panels released from finite deflections about their hinges' rest angles
(100 and -50 mrad), a drive swinging freely, the bus tumbling, the wheels
spinning, no loads. MuJoCo integrates it with its RK4 integrator at a small
step (the hinge spring-dampers as MuJoCo's own joint ``stiffness``,
``damping``, ``springref``; the model is ``generate.mjcf``, the same as for
the forward-dynamics cases); the trajectory is stored in heliotrope's state
convention in ``free_decay_reference.json``, and
``tests/test_dynamics_oracles.py`` integrates the same initial state with
``heliotrope.dynamics.propagate(..., method="dop853")`` against it.

The run is repeated at twice the step; RK4's error scales as dt^4, so the
difference between the two runs is ~15 times the error of the stored one.
That estimate is stored with the data (``mujoco_error_estimate``).

    .venv/bin/python validation/dynamics/free_decay.py           # writes free_decay_reference.json
    .venv/bin/python validation/dynamics/free_decay.py --check   # recomputes, compares with the file
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _load_generate():
    """generate.py (the craft reader, the MJCF and the conventions), under the
    module name tests/test_dynamics_oracles.py gives it, so both share one copy."""
    name = "heliotrope_dynamics_oracles_generate"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, HERE / "generate.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod  # dataclasses look their module up there
        spec.loader.exec_module(mod)
    return sys.modules[name]


generate = _load_generate()

DATA_FILE = HERE / "free_decay_reference.json"
CRAFT = "flexible"
DURATION_S = 10.0
OUTPUT_EVERY_S = 0.01
MUJOCO_DT_S = 1.0e-4
QUANTITIES = ("q_bi", "omega_b", "r_i", "v_i", "theta", "theta_dot", "wheel_speed")


def initial_state(craft: generate.Craft) -> dict:
    """Heliotrope-convention initial state (r_i = 0: the bus CoM at the origin)."""
    theta, theta_dot = [], []
    for a in craft.appendages:
        flexible = a.stiffness > 0.0
        deflection = {"array_py_panel": 0.10, "array_my_panel": -0.05}.get(a.name, 0.0)
        theta.append(a.rest + deflection if flexible else {"array_py": 0.4, "array_my": -1.0}[a.name])
        theta_dot.append(0.02 if a.name == "array_py" else 0.0)
    q = np.array([0.1, -0.2, 0.3, 0.93])
    return {
        "q_bi": q / np.linalg.norm(q),
        "omega_b": np.array([0.01, -0.02, 0.015]),
        "r_i": np.zeros(3),
        "v_i": np.array([0.002, -0.001, 0.003]),
        "theta": np.array(theta),
        "theta_dot": np.array(theta_dot),
        "wheel_speed": np.array([150.0, -120.0, 90.0, -60.0]),
    }


def mujoco_trajectory(craft: generate.Craft, state: dict, dt_s: float) -> dict:
    """MuJoCo RK4 from ``state``; samples every OUTPUT_EVERY_S, heliotrope convention."""
    import mujoco

    orc = generate.MujocoOracle(craft)
    m, d = orc.model, orc.data
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.timestep = dt_s
    mujoco.mj_resetData(m, d)
    d.qpos[orc.free_q : orc.free_q + 3] = state["r_i"]
    q = state["q_bi"]
    d.qpos[orc.free_q + 3 : orc.free_q + 7] = [q[3], q[0], q[1], q[2]]
    nj = craft.n_joints
    for k, iq in enumerate(orc.q_index[:nj]):
        d.qpos[iq] = state["theta"][k]
    d.qvel[:] = orc.Q() @ np.concatenate([state["omega_b"], state["v_i"], state["theta_dot"], state["wheel_speed"]])
    steps = round(OUTPUT_EVERY_S / dt_s)
    n_out = round(DURATION_S / OUTPUT_EVERY_S) + 1
    out = {k: [] for k in QUANTITIES}
    for i in range(n_out):
        if i:
            mujoco.mj_step(m, d, nstep=steps)
        nu = orc.Q().T @ d.qvel
        w, x, y, z = d.qpos[orc.free_q + 3 : orc.free_q + 7]
        out["q_bi"].append([x, y, z, w])
        out["omega_b"].append(nu[0:3])
        out["r_i"].append(d.qpos[orc.free_q : orc.free_q + 3].copy())
        out["v_i"].append(nu[3:6])
        out["theta"].append([d.qpos[iq] for iq in orc.q_index[:nj]])
        out["theta_dot"].append(nu[6 : 6 + nj])
        out["wheel_speed"].append(nu[6 + nj :])
    out = {k: np.array(v, dtype=float) for k, v in out.items()}
    out["t_s"] = OUTPUT_EVERY_S * np.arange(n_out)
    return out


def quat_distance(a, b) -> np.ndarray:
    """|a - b| up to the sign of the quaternion, per row."""
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def max_differences(got: dict, ref: dict) -> dict:
    """Largest absolute difference over time of each quantity (quaternion up to sign)."""
    out = {}
    for k in QUANTITIES:
        g, r = np.asarray(got[k], dtype=float), np.asarray(ref[k], dtype=float)
        out[k] = float(np.max(quat_distance(g, r) if k == "q_bi" else np.abs(g - r)))
    return out


def generate_data() -> dict:
    craft = generate.load_craft(CRAFT, generate.CRAFTS[CRAFT])
    state = initial_state(craft)
    fine = mujoco_trajectory(craft, state, MUJOCO_DT_S)
    coarse = mujoco_trajectory(craft, state, 2.0 * MUJOCO_DT_S)
    half = max_differences(coarse, fine)
    return generate._jsonable(
        {
            "description": (
                "MuJoCo RK4 free decay of the flexible craft (both panels ringing, drives free, bus "
                "tumbling, wheels spinning), heliotrope's state convention. See validation/dynamics/README.md."
            ),
            "command": ".venv/bin/python validation/dynamics/free_decay.py",
            "versions": generate.versions(),
            "craft": CRAFT,
            "toml": craft.toml_path,
            "sha256": craft.sha256,
            "mujoco_integrator": "RK4",
            "mujoco_dt_s": MUJOCO_DT_S,
            "duration_s": DURATION_S,
            "initial": state,
            # RK4: |x(2 dt) - x(dt)| ~ 15 |x(dt) - x|
            "mujoco_error_estimate": {k: v / 15.0 for k, v in half.items()},
            "mujoco_dt_vs_2dt": half,
            "trajectory": fine,
        }
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="recompute and compare with the stored file; write nothing")
    args = ap.parse_args(argv)
    data = generate_data()
    for k, v in data["mujoco_error_estimate"].items():
        print(f"  MuJoCo RK4 dt={MUJOCO_DT_S:g} s error estimate {k:12s} {v:.1e}")
    if args.check:
        old = json.loads(DATA_FILE.read_text())
        d = max_differences(data["trajectory"], old["trajectory"])
        worst = max(d.values())
        print(f"max difference vs stored {DATA_FILE.name}: {worst:.2e}")
        return 0 if worst <= 1e-12 else 1
    DATA_FILE.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    print(f"wrote {DATA_FILE.relative_to(generate.ROOT)} ({DATA_FILE.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
