"""Spacecraft loading: the contract file loads, and every kind of bad input
raises heliotrope.ConfigError listing each problem with its path."""

import copy
import tomllib

import numpy as np
import pytest

import heliotrope
from conftest import ROOT, SPACECRAFT

ISSUE_SNIPPET = '''
[[body]]
name = "bus"                      # the first body is the floating base
mass_kg = 60.0
inertia_kg_m2 = [[6.0, 0.1, -0.05], [0.1, 7.0, 0.08], [-0.05, 0.08, 5.0]]  # tensor about own CoM, own frame

[[body]]
name = "array_py"
mass_kg = 4.0
inertia_kg_m2 = [[0.35, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.43]]
[body.joint]
parent = "bus"
kind = "revolute"
axis = [1.0, 0.0, 0.0]            # same components in parent and child frames
position_m = [0.0, 0.30, 0.10]    # joint point in the parent frame, from the parent frame's origin
child_com_m = [0.0, 0.55, 0.0]    # child CoM from the joint point, in the child frame

[[body]]
name = "array_my"
mass_kg = 4.0
inertia_kg_m2 = [[0.35, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.43]]
[body.joint]
parent = "bus"
kind = "revolute"
axis = [1.0, 0.0, 0.0]
position_m = [0.0, -0.30, 0.10]
child_com_m = [0.0, -0.55, 0.0]

[[wheel]]
name = "rw1"
axis = [1.0, 1.0, 1.0]           # spin axis in the bus frame, normalised on load
spin_inertia_kg_m2 = 2.0e-4
# rw2..rw4 likewise, axes [-1, 1, 1], [-1, -1, 1], [1, -1, 1]: a pyramid of four
'''


@pytest.fixture
def ref_dict():
    return tomllib.loads((SPACECRAFT / "reference.toml").read_text())


def test_contract_file_and_issue_snippet_load(tmp_path, reference):
    p = tmp_path / "snippet.toml"
    p.write_text(ISSUE_SNIPPET)
    sc = heliotrope.Spacecraft.from_toml(p)
    assert sc.body_names == ["bus", "array_py", "array_my"]
    assert sc.wheel_names == ["rw1"]
    assert reference.n_wheels == 4 and reference.n_dof == 12
    np.testing.assert_allclose(np.linalg.norm(reference.wheel_axes_b, axis=1), 1.0, rtol=1e-15)
    assert reference.total_mass_kg == 68.0


def test_from_dict_round_trips(ref_dict, reference):
    sc = heliotrope.Spacecraft.from_dict(ref_dict)
    again = heliotrope.Spacecraft.from_dict(sc.to_dict())
    assert again.to_dict() == sc.to_dict() == reference.to_dict()
    # numpy arrays are accepted wherever lists are
    d = copy.deepcopy(ref_dict)
    d["body"][0]["inertia_kg_m2"] = np.array(d["body"][0]["inertia_kg_m2"])
    heliotrope.Spacecraft.from_dict(d)


def test_to_dict_keeps_flexible_hinges():
    # The flexible example's hinges: springs, dampers and rest angles survive the round trip.
    path = SPACECRAFT / "flexible.toml"
    given = {b["name"]: b.get("joint") for b in tomllib.loads(path.read_text())["body"]}
    d = heliotrope.Spacecraft.from_toml(path).to_dict()
    flexible = [b for b in d["body"] if "stiffness_nm_rad" in b.get("joint", {})]
    assert len(flexible) == 2
    for b in flexible:
        for key in ("stiffness_nm_rad", "damping_nm_s_rad", "rest_angle_deg"):
            assert b["joint"][key] == pytest.approx(given[b["name"]].get(key, 0.0), rel=1e-15), (b["name"], key)
    again = heliotrope.Spacecraft.from_dict(d).to_dict()
    assert [b.get("joint", {}).get("stiffness_nm_rad") for b in again["body"]] == \
        [b.get("joint", {}).get("stiffness_nm_rad") for b in d["body"]]


def problems_of(d):
    with pytest.raises(heliotrope.ConfigError) as info:
        heliotrope.Spacecraft.from_dict(d)
    assert isinstance(info.value, ValueError)
    msg = str(info.value)
    for path, message in info.value.problems:
        assert f"{path}: {message}" in msg
    return [f"{p}: {m}" for p, m in info.value.problems]


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d["body"][0].update(mass_kg=0.0), "body[0].mass_kg: must be positive"),
        (lambda d: d["body"][1].update(mass_kg=-4.0), "body[1].mass_kg: must be positive"),
        (lambda d: d["body"][0]["inertia_kg_m2"][0].__setitem__(1, 0.5), "body[0].inertia_kg_m2: not symmetric"),
        (lambda d: d["body"][1].update(inertia_kg_m2=[[1, 0, 0], [0, 1, 0], [0, 0, -1]]), "body[1].inertia_kg_m2: not positive definite"),
        (lambda d: d["body"][1].update(inertia_kg_m2=[[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.5]]),
         "body[1].inertia_kg_m2: principal moments (0.1, 0.2, 0.5) violate the triangle inequality"),
        (lambda d: d["body"][1]["joint"].update(axis=[0, 0, 0]), "body[1].joint.axis: must be a non-zero vector"),
        (lambda d: d["body"][1]["joint"].update(axis=[float("nan"), 0, 0]), "body[1].joint.axis[0]: must be finite"),
        (lambda d: d["body"][1]["joint"].update(parent="nobody"), "body[1].joint.parent: unknown parent 'nobody'"),
        (lambda d: (d["body"][1]["joint"].update(parent="array_my"), d["body"][2]["joint"].update(parent="array_py")),
         "joints form a cycle"),
        (lambda d: d["body"][2].update(name="array_py"), "body[2].name: duplicate name 'array_py'"),
        (lambda d: d["wheel"][1].update(name="rw1"), "wheel[1].name: duplicate name 'rw1'"),
        (lambda d: d["body"][0].update(colour="red"), "body[0].colour: unknown field"),
        (lambda d: d.update(extra={}), "extra: unknown field"),
        (lambda d: d["body"][0].update(mass_kg="60"), "body[0].mass_kg: expected a number, found a string"),
        (lambda d: d["body"][0].update(mass_kg=[60.0]), "body[0].mass_kg: expected a number, found an array"),
        (lambda d: d["body"][1]["joint"].pop("position_m"), "body[1].joint.position_m: missing field"),
        (lambda d: d["body"][1].pop("joint"), "body[1].joint: missing field"),
        (lambda d: d["wheel"][0].update(spin_inertia_kg_m2=0.0), "wheel[0].spin_inertia_kg_m2: must be positive"),
        # The rotors are part of the bus: no rotor may spin more inertia than the bus has about its axis,
        # nor all of them together more than it has (fuzz seeds 1001 and 1004: a mass-matrix ValueError before).
        (lambda d: d["wheel"][2].update(spin_inertia_kg_m2=200.0),
         "wheel[2].spin_inertia_kg_m2: 200 kg m^2 is not below the bus's inertia about the wheel's axis, 6.0467 kg m^2"),
        (lambda d: [w.update(spin_inertia_kg_m2=4.0) for w in d["wheel"]], "wheel: the rotors' spin inertias together exceed the bus's inertia"),
        (lambda d: d["body"][0].update(mass_kg=object()), "body[0].mass_kg: unsupported type object"),
    ],
)
def test_each_invalid_spacecraft_is_named(ref_dict, mutate, expected):
    d = copy.deepcopy(ref_dict)
    mutate(d)
    assert any(expected in p for p in problems_of(d)), problems_of(d)


def test_all_problems_reported_together(ref_dict):
    d = copy.deepcopy(ref_dict)
    d["body"][0]["mass_kg"] = -1
    d["body"][1]["joint"]["axis"] = [0, 0, 0]
    d["body"][2]["joint"]["parent"] = "ghost"
    d["wheel"][3]["typo"] = 1
    paths = {p.split(":")[0] for p in problems_of(d)}
    assert {"body[0].mass_kg", "body[1].joint.axis", "body[2].joint.parent", "wheel[3].typo"} <= paths


def test_file_errors_are_config_errors(tmp_path):
    with pytest.raises(heliotrope.ConfigError, match="cannot read"):
        heliotrope.Spacecraft.from_toml(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[body]\nname=")
    with pytest.raises(heliotrope.ConfigError, match="invalid TOML"):
        heliotrope.Spacecraft.from_toml(bad)


def test_bad_arguments_raise_value_errors_naming_the_argument(reference):
    dyn = heliotrope.dynamics
    q, w = [0, 0, 0, 1], [0, 0, 0]
    with pytest.raises(ValueError, match="omega_b: expected 3 values, found 2"):
        dyn.forward_dynamics(reference, q, [0, 0], [0, 0, 0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="theta: expected 2 values, found 3"):
        dyn.forward_dynamics(reference, q, w, [0, 0, 0], [0, 0, 0], [0, 0])
    with pytest.raises(ValueError, match=r"theta_dot\[1\]: must be finite"):
        dyn.forward_dynamics(reference, q, w, [0, 0, 0], [0, 0], [0, float("inf")])
    with pytest.raises(ValueError, match="q_bi: quaternion must be non-zero"):
        dyn.mass_matrix(reference, [0, 0, 0, 0], [0, 0])
    with pytest.raises(ValueError, match="wheel_torque: expected 4 values"):
        dyn.forward_dynamics(reference, q, w, [0, 0, 0], [0, 0], [0, 0], wheel_torque=[1.0])
    with pytest.raises(ValueError, match="method"):
        dyn.propagate(reference, dyn.State(), 1.0, method="euler")
    with pytest.raises(ValueError, match="duration_s"):
        dyn.propagate(reference, dyn.State(), -1.0)
    with pytest.raises(ValueError, match="dt_s"):
        dyn.propagate(reference, dyn.State(), 1.0, dt_s=0.0)
    with pytest.raises(ValueError, match="samples"):
        dyn.propagate(reference, dyn.State(), 1.0, samples=1)


def test_embedded_reference_is_the_example_file(reference):
    assert heliotrope.Spacecraft.reference().to_dict() == reference.to_dict()
