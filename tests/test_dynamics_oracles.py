"""heliotrope's multibody dynamics against two independent engines.

Issue 2, "Must show" 1: on >= 20 random states of the reference craft and of
the deep tree, nudot, H and C nu agree with Pinocchio and with MuJoCo to 1e-10
relative to the largest entry of each block (bus, joints, wheels).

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
    assert set(CRAFT_NAMES) == {"reference", "deep_tree"}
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
