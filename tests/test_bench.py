"""The benchmark harness: heliotrope.bench (make bench) and bench/peers.py (make bench-peers).

These check what the harness measures and how it fails, not how fast anything is (timings are
benchmarks, never tests).
"""

import copy
import importlib.util
import subprocess
import sys

import numpy as np
import pytest

import heliotrope
from heliotrope import bench, mission, model
from conftest import ROOT


def _peers():
    spec = importlib.util.spec_from_file_location("peers", ROOT / "bench" / "peers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["peers"] = module        # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


peers = _peers()


def test_run_process_measures_the_child_alone():
    big = bench.run_process([sys.executable, "-c", "b = bytearray(300 * 2**20); b[::4096] = b'x' * len(b[::4096])"])
    small = bench.run_process([sys.executable, "-c", "print('hello')"])
    assert big.max_rss_mib > 300
    assert small.max_rss_mib < 150          # not the maximum over all children so far
    assert small.stdout == "hello\n"
    assert small.wall_s > 0 and small.cpu_s >= 0


def test_run_process_reports_a_failing_command_with_its_stderr():
    with pytest.raises(bench.BenchError, match="(?s)exited with 3.*boom"):
        bench.run_process([sys.executable, "-c", "import sys; sys.stderr.write('boom'); sys.exit(3)"])


def test_run_command_is_the_cli_run_of_this_interpreter(tmp_path):
    cmd = bench.run_command(tmp_path / "s.toml", tmp_path / "out", hours=1.0)
    assert cmd[:4] == [sys.executable, "-m", "heliotrope", "run"]
    assert cmd[4:9] == [str(tmp_path / "s.toml"), "--out", str(tmp_path / "out"), "--hours", "1"]
    assert cmd[9:] == ["--no-figures"]          # this CLI has it (a --figures/--no-figures flag)


def test_sample_mission_file_is_the_embedded_default(tmp_path):
    path = bench.sample_mission_file(tmp_path)
    assert mission.load_scenario(path) == mission.default_scenario()


@pytest.mark.parametrize("kwargs, message", [
    (dict(only=["loop", "speed"]), "unknown figure.*speed"),
    (dict(only=["import"], repeats=0), "repeats: must be at least 1"),
])
def test_measure_rejects_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        bench.measure(**kwargs)


def test_a_failing_figure_is_reported_and_the_others_still_run(tmp_path):
    figures = bench.measure(only=["loop", "import"], repeats=1, baseline=tmp_path)
    assert figures[0].value == bench.FAILED and "no heliotrope package" in figures[0].runs
    assert figures[1].name == 'python -c "import heliotrope"' and figures[1].value.endswith(" s")


def test_cli_bench_prints_a_figure_and_errors_cleanly():
    ok = subprocess.run([sys.executable, "-m", "heliotrope", "bench", "--only", "import", "--repeats", "1"],
                        cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    assert 'python -c "import heliotrope"' in ok.stdout and "target (issue 13)" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "heliotrope", "bench", "--only", "speed"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2          # bad arguments (the CLI's exit statuses)
    assert "unknown figure" in bad.stderr and "Traceback" not in bad.stdout + bad.stderr


def test_peer_spec_is_the_scenarios_craft_orbit_rates_and_power():
    scenario = mission.load_scenario(peers.DEFAULT_SCENARIO)
    spec = peers.peer_spec(scenario, 24.0)
    assert spec["duration_s"] == 86400.0
    assert [spec[k] for k in ("dynamics_hz", "fsw_hz", "environment_hz")] == \
        [scenario["rates"][k] for k in ("dynamics_hz", "fsw_hz", "environment_hz")]
    bodies = scenario["spacecraft"]["body"]
    assert spec["hub"]["mass_kg"] == bodies[0]["mass_kg"]
    on_bus = [b for b in bodies[1:] if b["joint"]["parent"] == bodies[0]["name"]]
    assert [a["name"] for a in spec["arrays"]] == [b["name"] for b in on_bus]
    assert [a["position_m"] for a in spec["arrays"]] == [b["joint"]["position_m"] for b in on_bus]
    # Hub + the arrays as rigid bodies at zero angles: the truth craft's mass properties at zero angles.
    truth = heliotrope.Spacecraft.from_dict(scenario["spacecraft"])
    i_sys, c_sys, m_sys = model.lumped_inertia(truth, [0.0] * truth.n_joints)
    parts = [(spec["hub"]["mass_kg"], np.zeros(3), np.asarray(spec["hub"]["inertia_kg_m2"]))]
    parts += [(a["mass_kg"], np.add(a["position_m"], a["child_com_m"]), np.asarray(a["inertia_kg_m2"]))
              for a in spec["arrays"]]
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(i + m * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com)) for m, c, i in parts)
    assert mass == pytest.approx(m_sys, rel=1e-12)
    assert com == pytest.approx(np.asarray(c_sys), abs=1e-12)
    assert inertia == pytest.approx(np.asarray(i_sys), rel=1e-10, abs=1e-12)
    assert [w["initial_speed_rpm"] for w in spec["wheels"]] == scenario["initial"]["wheel_speed_rpm"]
    assert all(np.linalg.norm(w["axis"]) == pytest.approx(1.0) for w in spec["wheels"])
    hw_wheels = scenario["hw"]["reaction_wheel"]
    assert [w["max_torque_nm"] for w in spec["wheels"]] == [w["max_torque_nm"] for w in hw_wheels]
    a = scenario["power"]["array"]
    assert spec["power"]["panel_area_m2"] == pytest.approx(a["strings"] * a["cells_per_string"] * a["cell_area_m2"])
    battery = scenario["power"]["battery"]
    charge_j = (1 - battery["initial_dod"]) * battery["capacity_wh"] * 3600
    assert spec["power"]["initial_charge_j"] == pytest.approx(charge_j)
    # The orbit: a circular 525 km orbit at the epoch (SGP4 mean elements: within 15 km), Sun at 1 AU.
    altitude_km = np.linalg.norm(spec["r_eci_m"]) / 1e3 - 6378.137
    assert abs(altitude_km - scenario["orbit"]["alt_km"]) < 15.0
    assert np.linalg.norm(spec["sun_eci_m"]) == pytest.approx(1.496e11, rel=0.02)
    assert np.linalg.norm(spec["sun_velocity_eci_m_s"]) == pytest.approx(29.8e3, rel=0.05)
    c = np.asarray(spec["c_itrf_eci"])
    assert c @ c.T == pytest.approx(np.eye(3), abs=1e-12)


def test_peer_spec_names_what_the_scenario_lacks():
    scenario = copy.deepcopy(mission.default_scenario())
    del scenario["power"]["battery"]
    with pytest.raises(peers.PeerSpecError, match="power.battery"):
        peers.peer_spec(scenario, 1.0)
    scenario = copy.deepcopy(mission.default_scenario())
    scenario["spacecraft"]["wheel"] = scenario["spacecraft"]["wheel"][:3]
    with pytest.raises(peers.PeerSpecError, match="four wheels.*3 wheels"):
        peers.peer_spec(scenario, 1.0)


def _fidelity():
    spec = importlib.util.spec_from_file_location("fidelity", ROOT / "bench" / "fidelity.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_fidelity_rigid_panels_keep_the_craft_mass_properties():
    """bench/fidelity.py's rigid variant merges each flexible panel into its drive output: the craft
    lumped at zero angles (mass, CoM, inertia) is the as-flown craft's, and no sprung joint is left."""
    fidelity = _fidelity()
    scenario = mission.default_scenario()
    runs = fidelity.variants(scenario)
    flown = heliotrope.Spacecraft.from_dict(scenario["spacecraft"])
    rigid = heliotrope.Spacecraft.from_dict(runs["+ rigid panels"]["spacecraft"])
    assert rigid.n_joints == flown.n_joints - 2
    for a, b in zip(model.lumped_inertia(flown, [0.0] * flown.n_joints), model.lumped_inertia(rigid, [0.0] * rigid.n_joints)):
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
    bodies = runs["+ rigid panels"]["spacecraft"]["body"]
    assert not any(b.get("joint", {}).get("stiffness_nm_rad", 0.0) > 0.0 for b in bodies)
    plates = lambda sc: sum(len(b.get("plate", [])) for b in sc["spacecraft"]["body"])
    assert plates(runs["+ rigid panels"]) == plates(scenario)
    assert all(d["drive_model"] == "kinematic" for d in runs["kinematic drives"]["hw"]["array_drive"])
    assert "drive_model" not in scenario["hw"]["array_drive"][0]          # the scenario is left as it was
