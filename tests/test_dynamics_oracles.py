"""heliotrope's multibody dynamics against two independent engines.

Issue 2, "Must show" 1: on >= 20 random states of the reference craft and of
the deep tree, nudot, H and C nu agree with Pinocchio and with MuJoCo to 1e-10
relative to the largest entry of each block (bus, joints, wheels). Issue 10
adds the flexible craft (the sample mission's truth craft, panels on
spring-damper hinges) with the same cases and tolerances, and a free-decay
trajectory of it against MuJoCo (validation/dynamics/free_decay.py).

The engine outputs are stored, already converted to heliotrope's
nu = [omega_b, v_i (inertial), theta_dot, wheel_speed], in
validation/dynamics/reference_data.json by validation/dynamics/generate.py
(conventions, conversions and the reason for every tolerance are in
validation/dynamics/README.md).  CI needs neither engine; when both import,
a few cases are also recomputed live.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import pathlib
import sys

import numpy as np
import pytest

import heliotrope

ROOT = pathlib.Path(__file__).resolve().parents[1]
VALIDATION = ROOT / "validation" / "dynamics"
DATA = json.loads((VALIDATION / "reference_data.json").read_text())


def _load_generator():
    spec = importlib.util.spec_from_file_location("heliotrope_dynamics_oracles_generate", VALIDATION / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)  # imports numpy only; pin/mujoco are imported lazily
    return mod


GEN = _load_generator()

# heliotrope vs each engine, block-relative (README: "Tolerances").
TOL = 1e-10
# Pinocchio vs MuJoCo on the stored oracle values: they must agree far better
# than TOL or the reference itself is in doubt.
TOL_ENGINES = 1e-12
# heliotrope vs the engines evaluated *directly* at 7.5 km/s: bounded by the
# engines' own round-off eps * m |v|^2 / scale (measured <= 1e-6), see README.
TOL_DIRECT_ORBITAL = 1e-5
# a live re-run of the generator vs the stored file (same algorithms; allows
# for a different BLAS / library build).
TOL_REGEN = 1e-12

CRAFT_NAMES = list(DATA["crafts"])
CASES = DATA["cases"]


def _blocks(craft: str) -> dict[str, slice]:
    return {k: slice(a, b) for k, (a, b) in DATA["crafts"][craft]["blocks"].items()}


@pytest.fixture(scope="module")
def crafts():
    return {name: heliotrope.Spacecraft.from_toml(ROOT / c["toml"]) for name, c in DATA["crafts"].items()}


def _inputs(case: dict) -> dict:
    return {k: np.array(v, dtype=float) for k, v in case["inputs"].items()}


def heliotrope_eval(sc, x: dict) -> dict:
    """nudot (with the case's loads), H and C nu (zero loads) from heliotrope."""
    acc = heliotrope.dynamics.forward_dynamics(
        sc,
        x["q_bi"],
        x["omega_b"],
        x["v_i"],
        x["theta"],
        x["theta_dot"],
        torque_b=x["torque_b"],
        force_b=x["force_b"],
        joint_torque=x["joint_torque"],
        wheel_speed=x["wheel_speed"],
        wheel_torque=x["wheel_torque"],
    )
    nudot = np.concatenate(
        [
            np.asarray(acc.omega_dot_b, dtype=float).reshape(3),
            np.asarray(acc.a_i, dtype=float).reshape(3),
            np.asarray(acc.theta_ddot, dtype=float).reshape(-1),
            np.asarray(acc.wheel_accel, dtype=float).reshape(-1),
        ]
    )
    H = np.asarray(heliotrope.dynamics.mass_matrix(sc, x["q_bi"], x["theta"]), dtype=float)
    cnu = np.asarray(
        heliotrope.dynamics.bias_forces(
            sc, x["q_bi"], x["omega_b"], x["v_i"], x["theta"], x["theta_dot"], wheel_speed=x["wheel_speed"]
        ),
        dtype=float,
    )
    return {"nudot": nudot, "H": H, "cnu": cnu}


def _failures(blocks, got: dict, ref: dict, tol: float, quantities=("nudot", "H", "cnu")) -> list[str]:
    bad = []
    for q in quantities:
        for b, e in GEN.block_errors(blocks, got[q], np.asarray(ref[q], dtype=float)).items():
            if not e <= tol:  # also catches NaN
                bad.append(f"{q}[{b}]: {e:.3e} > {tol:g}")
    return bad


def _case_id(c: dict) -> str:
    return f"{c['craft']}-{c['kind']}-{c['index']:02d}"


# ---------------------------------------------------------------------------
# The stored reference itself
# ---------------------------------------------------------------------------


def test_reference_data_is_current():
    """The TOML files are the ones the data were generated from, and there are
    at least 20 orbital-speed cases per craft."""
    assert set(CRAFT_NAMES) == {"reference", "deep_tree", "flexible"}
    for name, c in DATA["crafts"].items():
        digest = hashlib.sha256((ROOT / c["toml"]).read_bytes()).hexdigest()
        assert digest == c["sha256"], (
            f"{c['toml']} changed since the reference data were generated; "
            f"re-run `{DATA['command']}`"
        )
        n = sum(1 for k in CASES if k["craft"] == name and k["kind"] == "orbital")
        assert n >= 20, (name, n)
    for key in ("pin", "mujoco", "numpy", "python"):
        assert DATA["versions"][key]


def test_deep_tree_shape():
    """deep_tree: >= 5 appendages, one carried by another, non-X axes, 4 wheels."""
    import tomllib

    doc = tomllib.loads((ROOT / DATA["crafts"]["deep_tree"]["toml"]).read_text())
    bus = doc["body"][0]["name"]
    apps = doc["body"][1:]
    assert len(apps) >= 5
    assert any(a["joint"]["parent"] != bus for a in apps)
    assert any(np.linalg.norm(np.cross(a["joint"]["axis"], [1.0, 0.0, 0.0])) > 0.1 for a in apps)
    assert len(doc["wheel"]) == 4


def _mass_properties(body: dict) -> dict:
    """A body's dynamics fields (no plates), with the hinge's rest angle left out."""
    out = {k: body[k] for k in ("name", "mass_kg", "inertia_kg_m2")}
    if "joint" in body:
        out["joint"] = {k: v for k, v in body["joint"].items() if k != "rest_angle_deg"}
    return out


def test_flexible_craft_is_the_sample_missions_truth_craft():
    """examples/spacecraft/flexible.toml is the sample mission's [spacecraft]
    (bodies, joints with their spring-dampers, wheels), plates and the hinges'
    rest angles aside; its hinges are flexible with non-zero rest angles, so
    the rest-angle sign is part of what the engines check."""
    import tomllib

    flex = tomllib.loads((ROOT / DATA["crafts"]["flexible"]["toml"]).read_text())
    truth = tomllib.loads((ROOT / "examples/scenarios/sample_mission.toml").read_text())["spacecraft"]
    assert [_mass_properties(b) for b in flex["body"]] == [_mass_properties(b) for b in truth["body"]]
    assert flex["wheel"] == truth["wheel"]
    hinges = [b["joint"] for b in flex["body"][1:] if b["joint"].get("stiffness_nm_rad", 0.0) > 0.0]
    assert len(hinges) == 2
    assert all(h["damping_nm_s_rad"] > 0.0 and h["rest_angle_deg"] != 0.0 for h in hinges)
    assert hinges[0]["rest_angle_deg"] != -hinges[1]["rest_angle_deg"]  # a mirrored sign error would show


def test_mujoco_spring_damper_matches_the_joint_law():
    """MuJoCo's own hinge forces (qfrc_spring + qfrc_damper, from the MJCF
    stiffness / damping / springref) equal -k (theta - rest) - c theta_dot on
    every stored flexible case (generator self-check, absolute N m)."""
    checks = DATA["summary"]["flexible"]["engine_self_checks"]
    assert checks["mujoco_spring_damper_vs_formula"] <= 1e-12


def _flexible_variant(change) -> "heliotrope.Spacecraft":
    import tomllib

    doc = tomllib.loads((ROOT / DATA["crafts"]["flexible"]["toml"]).read_text())
    for body in doc["body"][1:]:
        if body["joint"].get("stiffness_nm_rad", 0.0) > 0.0:
            change(body["joint"])
    return heliotrope.Spacecraft.from_dict(doc)


@pytest.mark.parametrize(
    "label, change",
    [
        ("no spring", lambda j: j.update(stiffness_nm_rad=0.0)),
        ("rest angle negated", lambda j: j.update(rest_angle_deg=-j["rest_angle_deg"])),
        ("rest angle ignored", lambda j: j.update(rest_angle_deg=0.0)),
        ("no damper", lambda j: j.update(damping_nm_s_rad=0.0)),
        ("damper 10 % low", lambda j: j.update(damping_nm_s_rad=0.9 * j["damping_nm_s_rad"])),
    ],
)
def test_flexible_cases_detect_spring_damper_errors(label, change):
    """The comparison is not blind to the spring-damper: heliotrope with the
    hinge law altered fails the engines' nudot by far more than TOL."""
    sc = _flexible_variant(change)
    blocks = _blocks("flexible")
    worst = 0.0
    for case in (c for c in CASES if c["craft"] == "flexible"):
        got = heliotrope_eval(sc, _inputs(case))
        worst = max(worst, max(GEN.block_errors(blocks, got["nudot"], np.asarray(case["pinocchio"]["nudot"])).values()))
    assert worst > 1e3 * TOL, f"{label}: worst nudot error only {worst:.2e}"


@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_engines_agree(case):
    """Pinocchio and MuJoCo agree with each other on the stored oracle values."""
    blocks = _blocks(case["craft"])
    got = {q: np.asarray(v) for q, v in case["mujoco"].items()}
    bad = _failures(blocks, got, case["pinocchio"], TOL_ENGINES)
    assert not bad, "mujoco vs pinocchio: " + "; ".join(bad)


def test_comparison_detects_small_errors():
    """The metric is not vacuous: a 1e-9 relative perturbation of any one
    entry of any block (structurally-zero blocks included) is caught."""
    case = next(c for c in CASES if c["craft"] == "deep_tree")
    blocks = _blocks("deep_tree")
    for q in ("nudot", "H", "cnu"):
        ref = np.asarray(case["pinocchio"][q], dtype=float)
        errs = GEN.block_errors(blocks, ref, ref)
        assert max(errs.values()) == 0.0
        for b in errs:
            rows = blocks[b.split(",")[0]]
            cols = blocks[b.split(",")[1]] if "," in b else None
            got = ref.copy()
            idx = (rows.start,) if cols is None else (rows.start, cols.start)
            block = ref[rows] if cols is None else ref[rows, cols]
            whole = np.max(np.abs(ref))
            scale = np.max(np.abs(block))
            if scale < GEN.ZERO_BLOCK_FRACTION * whole:  # structurally zero: whole scale
                scale = whole
            got[idx] += 1e-9 * scale
            assert GEN.block_errors(blocks, got, ref)[b] > TOL, (q, b)
        nan = ref.copy()
        nan.flat[0] = np.nan
        assert max(GEN.block_errors(blocks, nan, ref).values()) == float("inf")


# ---------------------------------------------------------------------------
# heliotrope vs the stored engine outputs
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_heliotrope_matches_engine(crafts, case, engine):
    """nudot, H, C nu to 1e-10 of each block's largest entry.  Orbital cases
    (|v_i| ~ 7.5 km/s) are compared with the engines evaluated in the
    co-moving inertial frame (README), slow cases (|v_i| ~ 1 m/s) with the
    engines evaluated at the state as given."""
    got = heliotrope_eval(crafts[case["craft"]], _inputs(case))
    bad = _failures(_blocks(case["craft"]), got, case[engine], TOL)
    assert not bad, f"heliotrope vs {engine}: " + "; ".join(bad)


@pytest.mark.parametrize("case", [c for c in CASES if "direct" in c], ids=_case_id)
def test_heliotrope_matches_engines_direct_at_orbital_speed(crafts, case):
    """The same orbital cases against the engines run at 7.5 km/s as given:
    only as tight as the engines' round-off there (TOL_DIRECT_ORBITAL); it
    shows the inertial-v_i conversion, d/dt(C_BI) term included, is right
    without invoking Galilean invariance (a missing term would be O(1e5))."""
    got = heliotrope_eval(crafts[case["craft"]], _inputs(case))
    for engine in ("pinocchio", "mujoco"):
        bad = _failures(
            _blocks(case["craft"]), got, case["direct"][engine], TOL_DIRECT_ORBITAL, ("nudot", "cnu")
        )
        assert not bad, f"heliotrope vs {engine} (direct @ 7.5 km/s): " + "; ".join(bad)


@pytest.mark.parametrize("case", CASES[:: max(1, len(CASES) // 12)], ids=_case_id)
def test_heliotrope_equation_of_motion(crafts, case):
    """heliotrope's own H nudot + C nu equals the generalized force of the
    applied loads, T = [torque_b, C_IB force_b, joint_torque, wheel_torque]."""
    got = heliotrope_eval(crafts[case["craft"]], _inputs(case))
    lhs = got["H"] @ got["nudot"] + got["cnu"]
    errs = GEN.block_errors(_blocks(case["craft"]), lhs, np.asarray(case["gen_force"]))
    assert max(errs.values()) <= TOL, errs


# ---------------------------------------------------------------------------
# Live: only when both engines are installed
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def oracles():
    pytest.importorskip("pinocchio")
    pytest.importorskip("mujoco")
    return {name: GEN.Oracles(GEN.load_craft(name, c["toml"])) for name, c in DATA["crafts"].items()}


@pytest.mark.parametrize("craft", CRAFT_NAMES)
def test_live_regeneration_matches_stored(oracles, craft):
    """Re-running the engines on stored inputs reproduces the stored outputs."""
    picked = [c for c in CASES if c["craft"] == craft][:2] + [
        c for c in CASES if c["craft"] == craft and c["kind"] == "slow"
    ][:1]
    for case in picked:
        res = oracles[craft].evaluate(GEN.case_from_json(case), case["oracle_frame"])
        for engine in ("pinocchio", "mujoco"):
            bad = _failures(_blocks(craft), res[engine], case[engine], TOL_REGEN)
            assert not bad, f"{_case_id(case)} {engine} regenerated: " + "; ".join(bad)


@pytest.mark.parametrize("craft", CRAFT_NAMES)
def test_live_fresh_cases(crafts, oracles, craft):
    """New random states (a seed not in the file) against both engines live."""
    rng = np.random.default_rng([DATA["seed"] + 1, CRAFT_NAMES.index(craft), 7])
    gcraft = oracles[craft].craft
    blocks = gcraft.blocks()
    for k, (speed, frame) in enumerate([(7500.0, "comoving"), (7500.0, "comoving"), (1.0, "direct")]):
        case = GEN.sample_case(gcraft, rng, speed)
        res = oracles[craft].evaluate(case, frame)
        bad = _failures(blocks, res["mujoco"], res["pinocchio"], TOL_ENGINES)
        assert not bad, f"live case {k}: mujoco vs pinocchio: " + "; ".join(bad)
        got = heliotrope_eval(crafts[craft], case)
        for engine in ("pinocchio", "mujoco"):
            bad = _failures(blocks, got, res[engine], TOL)
            assert not bad, f"live case {k} ({frame}): heliotrope vs {engine}: " + "; ".join(bad)


# ---------------------------------------------------------------------------
# Free decay of the flexible craft against a MuJoCo trajectory
# ---------------------------------------------------------------------------

FREE_DECAY = json.loads((VALIDATION / "free_decay_reference.json").read_text())

# heliotrope DOP853 vs MuJoCo RK4 (README "Free decay"): per quantity, the
# largest absolute difference over the 10 s (rad, rad/s, m, m/s; the
# quaternion up to sign), against this bound. MuJoCo's own error is
# <= 1.5e-12 (stored estimate from its dt / 2 dt runs), heliotrope's at
# rtol = atol = 1e-12 of the same order; measured worst 2.3e-12 (the wheel
# speeds, 150 rad/s). 1e-9 leaves > 400x margin, while a 1e-6 relative error
# of the hinge stiffness moves the joint angles by 1.2e-6 rad (measured).
TOL_FREE_DECAY = 1e-9


def _heliotrope_free_decay(sc) -> dict:
    init = {k: np.asarray(v, dtype=float) for k, v in FREE_DECAY["initial"].items()}
    t_ref = np.asarray(FREE_DECAY["trajectory"]["t_s"])
    _, traj = heliotrope.dynamics.propagate(
        sc, heliotrope.dynamics.State(**init), FREE_DECAY["duration_s"], method="dop853", rtol=1e-12, atol=1e-12,
        samples=len(t_ref),
    )
    assert np.allclose(traj.t_s, t_ref, rtol=0.0, atol=1e-12)
    return {k: getattr(traj, k) for k in ("q_bi", "omega_b", "r_i", "v_i", "theta", "theta_dot", "wheel_speed")}


def _free_decay_module():
    spec = importlib.util.spec_from_file_location("heliotrope_dynamics_free_decay", VALIDATION / "free_decay.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)  # imports generate.py itself; mujoco only when a trajectory is run
    return mod


FD = _free_decay_module()


def test_free_decay_reference_is_current():
    digest = hashlib.sha256((ROOT / FREE_DECAY["toml"]).read_bytes()).hexdigest()
    assert digest == FREE_DECAY["sha256"], f"{FREE_DECAY['toml']} changed; re-run `{FREE_DECAY['command']}`"
    assert max(FREE_DECAY["mujoco_error_estimate"].values()) <= 1e-2 * TOL_FREE_DECAY
    # the panels really ring: many cycles about their rest angles
    craft = GEN.load_craft(FD.CRAFT, GEN.CRAFTS[FD.CRAFT])
    theta = np.asarray(FREE_DECAY["trajectory"]["theta"])
    for j, a in enumerate(craft.appendages):
        if a.stiffness > 0.0:
            assert np.count_nonzero(np.diff(np.sign(theta[:, j] - a.rest))) >= 20, a.name


def test_free_decay_matches_mujoco():
    """heliotrope.dynamics.propagate (DOP853) reproduces MuJoCo's ringing of
    both panels, with the drives, the bus attitude and rates and the wheels."""
    got = _heliotrope_free_decay(heliotrope.Spacecraft.from_toml(ROOT / FREE_DECAY["toml"]))
    diff = FD.max_differences(got, FREE_DECAY["trajectory"])
    bad = {k: v for k, v in diff.items() if not v <= TOL_FREE_DECAY}
    assert not bad, f"heliotrope vs MuJoCo free decay: {bad}"


def test_free_decay_detects_a_small_stiffness_error():
    """The trajectory comparison sees a 1e-6 relative stiffness error."""
    sc = _flexible_variant(lambda j: j.update(stiffness_nm_rad=j["stiffness_nm_rad"] * (1.0 + 1e-6)))
    diff = FD.max_differences(_heliotrope_free_decay(sc), FREE_DECAY["trajectory"])
    assert diff["theta"] > 100.0 * TOL_FREE_DECAY, diff


def test_live_free_decay_regeneration_matches_stored():
    pytest.importorskip("mujoco")
    assert FD.generate is GEN
    craft = GEN.load_craft(FD.CRAFT, GEN.CRAFTS[FD.CRAFT])
    state = FD.initial_state(craft)
    for k, v in FREE_DECAY["initial"].items():
        assert np.array_equal(state[k], np.asarray(v)), k
    fresh = FD.mujoco_trajectory(craft, state, FREE_DECAY["mujoco_dt_s"])
    assert max(FD.max_differences(fresh, FREE_DECAY["trajectory"]).values()) <= 1e-12
