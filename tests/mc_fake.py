"""A deterministic stand-in for ``heliotrope.mission.run_summary`` in the campaign tests.

It computes every summary metric from the (dispersed) scenario and the seed
with numpy, taking a little time, and is steered by the scenario's ``[fake]``
table (shipped to every worker with the scenario, whatever the executor):

* ``sleep_s``: time to sleep per run (default 0.01); ``busy_s``: CPU time to burn;
* ``marker_dir``: a directory where each call leaves a file ``call-<seed>-<pid>-<uuid>``
  (tests count calls per seed: recomputation shows as a second file);
* ``kill_seeds``: seeds whose first attempt SIGKILLs its own process
  (``killed-<seed>`` in ``marker_dir`` records that it happened);
* ``fail_seeds``: seeds that always raise; ``fail_once_seeds``: raise on the first attempt only.
"""

from __future__ import annotations

import os
import signal
import time
import uuid
from pathlib import Path

import numpy as np


def _get(d, *keys, default=0.0):
    for k in keys:
        if not isinstance(d, (dict, list)):
            return default
        try:
            d = d[k]
        except (KeyError, IndexError, TypeError):
            return default
    return d


def _mark(marker_dir: Path, name: str) -> bool:
    """Creates ``marker_dir/name``; False when it existed already."""
    try:
        fd = os.open(marker_dir / name, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return False
    os.close(fd)
    return True


def run_summary(scenario: dict, *, hours: float | None, seed: int) -> dict:
    t0 = time.perf_counter()
    fake = scenario.get("fake", {})
    marker_dir = Path(fake["marker_dir"]) if "marker_dir" in fake else None
    if marker_dir is not None:
        _mark(marker_dir, f"call-{seed}-{os.getpid()}-{uuid.uuid4().hex}")
        if seed in fake.get("kill_seeds", []) and _mark(marker_dir, f"killed-{seed}"):
            os.kill(os.getpid(), signal.SIGKILL)
        if seed in fake.get("fail_once_seeds", []) and _mark(marker_dir, f"failed-{seed}"):
            raise RuntimeError(f"transient failure of seed {seed}")
    if seed in fake.get("fail_seeds", []):
        raise RuntimeError(f"deterministic failure of seed {seed}")

    rng = np.random.default_rng(seed)
    inertia = np.asarray(_get(scenario, "spacecraft", "body", 0, "inertia_kg_m2", default=[[6.0]]), float)
    bias = np.asarray(_get(scenario, "hw", "gyro", "bias_deg_h", default=[0.0]), float)
    omega = np.asarray(_get(scenario, "initial", "omega_b_deg_s", default=[0.0]), float)
    st_noise = float(_get(scenario, "hw", "star_tracker", 0, "cross_boresight_arcsec", default=6.0))
    offset = float(_get(scenario, "hw", "encoder", 0, "offset_rad", default=0.0))
    target_seed = int(_get(scenario, "targets", "seed", default=0))
    duration_s = 3600.0 * (hours if hours is not None else float(_get(scenario, "mission", "duration_h",
                                                                        default=24.0)))
    n = 256
    err = np.abs(rng.standard_normal(n)) * (0.002 * st_noise + 0.01 * np.linalg.norm(bias)) \
        + 1e-3 * np.trace(inertia) + 1e-4 * (target_seed % 97)
    sun = np.degrees(np.arccos(np.clip(np.cos(rng.normal(offset, 0.05, n)), -1.0, 1.0)))
    dod = 0.2 + 0.01 * np.sin(np.sum(inertia)) + 0.02 * rng.random()
    busy = float(fake.get("busy_s", 0.0))
    while time.perf_counter() - t0 < busy:
        pass
    time.sleep(float(fake.get("sleep_s", 0.01)))
    return {
        "pointing_error_2sigma_deg": float(np.quantile(err, 0.9545)),
        "pointing_error_max_deg": float(err.max()),
        "array_sun_angle_mean_deg": float(sun.mean()),
        "power_coefficient_mean_sunlit": float(np.cos(np.radians(sun)).mean()),
        "energy_generated_wh": float(120.0 * duration_s / 86400.0 * np.cos(np.radians(sun)).mean()),
        "dod_max": float(dod),
        "dod_min": float(dod * 0.1),
        "payload_duty_cycle": float(0.3 + 0.1 * np.tanh(np.linalg.norm(omega))),
        "slew_count": int(10 + target_seed % 7),
        "max_body_rate_deg_s": float(np.abs(omega).max() + rng.exponential(0.5)),
        "max_slew_rate_deg_s": float(1.5 + rng.random()),
        "attitude_knowledge_error_2sigma_deg": float(np.quantile(err, 0.9545) * 0.1),
        "estimator_3sigma_containment": float(0.99 + 0.01 * rng.random()),
        "array_steps": int(rng.integers(1000, 2000)),
        "wheel_momentum_max_nms": float(0.01 * np.trace(inertia) * (1.0 + 0.1 * rng.random())),
        "sim_duration_s": duration_s,
        "wall_time_s": time.perf_counter() - t0,
        "pointing_knowledge_error_2sigma_deg": float(np.quantile(err, 0.9545) * 0.3),
        "pointing_control_error_2sigma_deg": float(np.quantile(err, 0.9545) * 0.9),
        "pointing_error_2sigma_sunlit_deg": float(np.quantile(err[: n // 2], 0.9545)),
        "pointing_error_2sigma_eclipse_deg": float(np.quantile(err[n // 2:], 0.9545)),
        "dod_max_after_first_orbit": float(dod * 0.8),
        "drive_missed_steps": int(rng.integers(0, 3)),
        "drive_torque_max_nm": float(0.05 + 0.01 * rng.random()),
        "joint_substeps_mean": float(4.0 + rng.random()),
    }


# ------------------------------------------------------------------------------------------
# Scenarios for the campaign tests

RUNNER = "tests.mc_fake:run_summary"

SCENARIO_TOML = """\
[mission]
epoch = 2026-06-21T00:00:00Z
duration_h = 24.0

[[spacecraft.body]]
name = "bus"
mass_kg = 60.0
inertia_kg_m2 = [[6.0, 0.1, -0.05], [0.1, 7.0, 0.08], [-0.05, 0.08, 5.0]]

[[spacecraft.body]]
name = "array_py"
mass_kg = 4.0
inertia_kg_m2 = [[0.35, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.43]]

[hw.gyro]
bias_deg_h = [1.0, -0.8, 0.5]
arw_deg_rt_h = 0.15

[hw.star_tracker]
cross_boresight_arcsec = 6.0

[[hw.encoder]]
joint = "array_py"
offset_rad = 0.0

[initial]
omega_b_deg_s = [0.1, -0.05, 0.2]

[targets]
seed = 7

[[dispersion]]
path = "spacecraft.body[0].inertia_kg_m2"
kind = "scale_normal"
sigma = 0.05
symmetric = true

[[dispersion]]
path = "spacecraft.body[0].mass_kg"
kind = "scale_normal"
sigma = 0.05

[[dispersion]]
path = "hw.gyro.bias_deg_h"
kind = "offset_normal"
sigma = 0.3

[[dispersion]]
path = "hw.star_tracker.cross_boresight_arcsec"
kind = "choice"
values = [4.0, 6.0, 8.0]

[[dispersion]]
path = "hw.encoder[0].offset_rad"
kind = "normal"
mean = 0.0
sigma = 0.002

[[dispersion]]
path = "initial.omega_b_deg_s"
kind = "uniform"
low = -0.5
high = 0.5

[[dispersion]]
path = "targets.seed"
kind = "integer"
low = 0
high = 2147483647

[[dispersion]]
path = "mission.epoch"
kind = "offset_uniform"
low = 0.0
high = 86400.0
"""


def fake_table_toml(**fake) -> str:
    """A ``[fake]`` table in TOML."""
    import json

    return "\n[fake]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in fake.items())


def scenario(**fake) -> dict:
    """The test scenario as a dict, with ``[fake]`` settings."""
    import tomllib

    return tomllib.loads(SCENARIO_TOML + fake_table_toml(**fake))


def calls(marker_dir) -> dict[int, list[int]]:
    """{seed: [pid of each call]} from the call markers."""
    out: dict[int, list[int]] = {}
    for p in Path(marker_dir).glob("call-*"):
        _, seed, pid, _ = p.name.split("-")
        out.setdefault(int(seed), []).append(int(pid))
    return out
