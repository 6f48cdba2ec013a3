#!/usr/bin/env python3
"""Independent-engine reference data for heliotrope's multibody dynamics.

Builds each spacecraft of ``CRAFTS`` twice -- in Pinocchio (``pin``) and in
MuJoCo (``mujoco``) -- straight from its TOML file (parsed here with
``tomllib``; heliotrope is *not* used to read the geometry), samples seeded
random states and loads, evaluates in both engines

* forward dynamics (Pinocchio ``aba`` with external forces; MuJoCo
  ``mj_forward`` -> ``qacc``), flexible hinges' spring-dampers included
  (Pinocchio: added to the joint torques; MuJoCo: the hinge's own
  ``stiffness``, ``damping``, ``springref``),
* the joint-space mass matrix (Pinocchio ``crba``; MuJoCo ``mj_fullM``),
* the bias generalized forces C(q,nu) nu with zero loads and no gravity
  (Pinocchio ``nonLinearEffects`` and ``rnea``; MuJoCo ``qfrc_bias``),

converts every result into heliotrope's generalized speeds

    nu = [omega_b (B), v_i (bus CoM velocity, INERTIAL frame),
          theta_dot (body order, bus skipped), wheel_speed (wheel order)]

and writes them, with the inputs and the library versions, to
``reference_data.json`` next to this file.  See README.md for the
conventions, the conversions, the rotor modelling and the tolerances.

Run from the repository root:

    .venv/bin/python validation/dynamics/generate.py

The module is also imported by ``tests/test_dynamics_oracles.py`` to
recompute a few cases live, so keep its public functions stable:
``load_craft``, ``PinocchioOracle``, ``MujocoOracle``, ``sample_case``,
``block_errors``.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import platform
import sys
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DATA_FILE = HERE / "reference_data.json"
MJCF_DIR = HERE / "mjcf"

# craft name -> TOML path relative to the repository root
CRAFTS = {
    "reference": "examples/spacecraft/reference.toml",
    "deep_tree": "examples/spacecraft/deep_tree.toml",
    "flexible": "examples/spacecraft/flexible.toml",
}
SEED = 20240602
N_CASES = 25  # orbital-speed cases per craft; issue 2 asks for >= 20
N_SLOW_CASES = 5  # |v_i| ~ 1 m/s cases per craft, engines evaluated directly
PIN_VS_MUJOCO_TOL = 1e-12  # the generator refuses to write data the engines disagree on

# MuJoCo refuses moving bodies without mass/inertia, so each rotor gets this
# small mass and an isotropic inertia J*1 (transverse inertia J_t = J >= J/2,
# so the triangle inequality holds); exactly the same is subtracted from the
# bus so the assembled (locked) spacecraft is unchanged.  Pinocchio uses the
# exact massless rotor J e e^T instead: the two engines thus also check that
# the rotor modelling does not matter.
MUJOCO_ROTOR_MASS_KG = 1.0e-6
MUJOCO_ROTOR_TRANSVERSE_FACTOR = 1.0  # J_t = factor * J


# --------------------------------------------------------------------------
# Spacecraft description (independent reader of the TOML contract)
# --------------------------------------------------------------------------


@dataclasses.dataclass
class Appendage:
    name: str
    parent: int  # index into Craft.bodies (0 = bus)
    mass: float
    inertia: np.ndarray  # about own CoM, own frame
    axis: np.ndarray  # unit, same components in parent and child frames
    position: np.ndarray  # joint point in the parent frame from the parent origin
    com: np.ndarray  # child CoM from the joint point, child frame
    # torsional spring-damper across the joint (a flexible hinge); zero for a free joint:
    # torque on the child about +axis = -stiffness (theta - rest) - damping theta_dot
    stiffness: float = 0.0  # N m/rad
    damping: float = 0.0  # N m s/rad
    rest: float = 0.0  # rad


@dataclasses.dataclass
class Wheel:
    name: str
    axis: np.ndarray  # unit, bus frame
    spin_inertia: float


@dataclasses.dataclass
class Craft:
    name: str
    toml_path: str  # relative to the repository root
    sha256: str
    bus_name: str
    bus_mass: float  # includes the rotors as installed
    bus_inertia: np.ndarray  # about the bus CoM, includes the rotors
    appendages: list[Appendage]
    wheels: list[Wheel]

    @property
    def n_joints(self) -> int:
        return len(self.appendages)

    @property
    def n_wheels(self) -> int:
        return len(self.wheels)

    @property
    def ndof(self) -> int:
        return 6 + self.n_joints + self.n_wheels

    def blocks(self) -> dict[str, slice]:
        nj = self.n_joints
        return {
            "bus": slice(0, 6),
            "joints": slice(6, 6 + nj),
            "wheels": slice(6 + nj, self.ndof),
        }


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"bad axis {v}")
    return v / n


def load_craft(name: str, toml_rel: str) -> Craft:
    path = ROOT / toml_rel
    raw = path.read_bytes()
    doc = tomllib.loads(raw.decode())
    bodies = doc["body"]
    bus = bodies[0]
    if "joint" in bus:
        raise ValueError("first body must be the floating bus (no joint)")
    index = {bus["name"]: 0}
    apps = []
    for k, b in enumerate(bodies[1:], start=1):
        j = b["joint"]
        if j.get("kind", "revolute") != "revolute":
            raise ValueError(f"body {b['name']}: only revolute joints are modelled")
        apps.append(
            Appendage(
                name=b["name"],
                parent=index[j["parent"]],  # KeyError if a child precedes its parent
                mass=float(b["mass_kg"]),
                inertia=np.array(b["inertia_kg_m2"], dtype=float),
                axis=_unit(j["axis"]),
                position=np.array(j["position_m"], dtype=float),
                com=np.array(j["child_com_m"], dtype=float),
                stiffness=float(j.get("stiffness_nm_rad", 0.0)),
                damping=float(j.get("damping_nm_s_rad", 0.0)),
                rest=float(np.deg2rad(j.get("rest_angle_deg", 0.0))),
            )
        )
        index[b["name"]] = k
    wheels = [
        Wheel(w["name"], _unit(w["axis"]), float(w["spin_inertia_kg_m2"]))
        for w in doc.get("wheel", [])
    ]
    return Craft(
        name=name,
        toml_path=toml_rel,
        sha256=hashlib.sha256(raw).hexdigest(),
        bus_name=bus["name"],
        bus_mass=float(bus["mass_kg"]),
        bus_inertia=np.array(bus["inertia_kg_m2"], dtype=float),
        appendages=apps,
        wheels=wheels,
    )


def load_all() -> dict[str, Craft]:
    return {n: load_craft(n, p) for n, p in CRAFTS.items()}


# --------------------------------------------------------------------------
# Small rotation helpers (numpy only)
# --------------------------------------------------------------------------


def skew(v) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def c_bi_from_q(q_bi) -> np.ndarray:
    """heliotrope Eq. 7: q = [e1, e2, e3, eta], maps inertial -> body."""
    e = np.asarray(q_bi[:3], dtype=float)
    eta = float(q_bi[3])
    return (eta * eta - e @ e) * np.eye(3) + 2.0 * np.outer(e, e) - 2.0 * eta * skew(e)


def rot_axis_angle(axis, theta) -> np.ndarray:
    """Active rotation by +theta about unit ``axis`` (Rodrigues).

    For a joint this is R_parent_child: it maps child components to parent
    components, i.e. C_child,parent = rot_axis_angle(e, theta).T (C_1(theta)
    for the X axis)."""
    k = skew(axis)
    return np.eye(3) + np.sin(theta) * k + (1.0 - np.cos(theta)) * (k @ k)


# --------------------------------------------------------------------------
# Random cases
# --------------------------------------------------------------------------


def sample_case(craft: Craft, rng: np.random.Generator, speed: float = 7500.0) -> dict:
    """One random state + load set, in heliotrope's convention; |v_i| is
    ``speed`` (m/s) within +-5 %."""
    nj, nw = craft.n_joints, craft.n_wheels
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    vdir = rng.normal(size=3)
    vdir /= np.linalg.norm(vdir)
    return {
        "q_bi": q,
        "omega_b": 0.3 * rng.normal(size=3),
        "v_i": speed * rng.uniform(0.95, 1.05) * vdir,
        "theta": rng.uniform(-np.pi, np.pi, size=nj),
        "theta_dot": 0.5 * rng.normal(size=nj),
        "wheel_speed": 400.0 * rng.normal(size=nw),
        "torque_b": 0.05 * rng.normal(size=3),
        "force_b": 1.0 * rng.normal(size=3),
        "joint_torque": 0.1 * rng.normal(size=nj),
        "wheel_torque": 0.01 * rng.normal(size=nw),
        # engine-only: rotor spin angles (heliotrope has none; axisymmetric
        # rotors make the dynamics independent of them, which this checks)
        "rotor_angle": rng.uniform(-np.pi, np.pi, size=nw),
    }


INPUT_KEYS = (
    "q_bi",
    "omega_b",
    "v_i",
    "theta",
    "theta_dot",
    "wheel_speed",
    "torque_b",
    "force_b",
    "joint_torque",
    "wheel_torque",
    "rotor_angle",
)


def nu_of(case) -> np.ndarray:
    return np.concatenate(
        [case["omega_b"], case["v_i"], case["theta_dot"], case["wheel_speed"]]
    )


def spring_torque(craft: Craft, case) -> np.ndarray:
    """The joints' own spring-damper torques, -k (theta - rest) - c theta_dot
    on each child about +axis (reaction on the parent), appendage order."""
    return np.array(
        [-a.stiffness * (th - a.rest) - a.damping * thd
         for a, th, thd in zip(craft.appendages, case["theta"], case["theta_dot"])]
    )


def gen_force(craft: Craft, case) -> np.ndarray:
    """T in heliotrope's nu: power T . nu of the applied loads gives
    [torque_b, C_IB force_b, joint_torque + spring-damper, wheel_torque].
    Not fed to the engines (they get the loads as external wrench / joint
    torques, MuJoCo the spring-dampers as joint attributes); checked against
    H nudot + C nu of both."""
    c = c_bi_from_q(case["q_bi"])
    u = case["joint_torque"] + spring_torque(craft, case)
    return np.concatenate([case["torque_b"], c.T @ case["force_b"], u, case["wheel_torque"]])


def solve_longdouble(A, b) -> np.ndarray:
    """Gaussian elimination with partial pivoting in numpy.longdouble (80-bit
    on x86-64): a diagnostic for the engines' own forward-dynamics round-off."""
    A = np.array(A, dtype=np.longdouble)
    x = np.array(b, dtype=np.longdouble)
    n = len(x)
    for i in range(n):
        p = i + int(np.argmax(np.abs(A[i:, i])))
        A[[i, p]] = A[[p, i]]
        x[[i, p]] = x[[p, i]]
        f = A[i + 1 :, i] / A[i, i]
        A[i + 1 :, i:] -= np.outer(f, A[i, i:])
        x[i + 1 :] -= f * x[i]
    for i in reversed(range(n)):
        x[i] = (x[i] - A[i, i + 1 :] @ x[i + 1 :]) / A[i, i]
    return x.astype(float)


# --------------------------------------------------------------------------
# Pinocchio
# --------------------------------------------------------------------------


class PinocchioOracle:
    """Floating bus (free-flyer at the bus CoM) + revolute appendages +
    massless rotors with inertia J e e^T on revolute joints at the bus CoM.

    Pinocchio velocity v_p = [v_local, omega_local, theta_dot, wheel] where
    v_local = C_BI v_i; ddq_p is the derivative of those components, so
    v_p = P nu and vdot_p = P nudot + Pdot nu with (Pdot nu)_lin = -omega x v_local.
    Then H = P^T M_p P, C nu = P^T (M_p Pdot nu + b_p), nudot = P^-1(ddq - Pdot nu).
    """

    def __init__(self, craft: Craft):
        import pinocchio as pin

        self.pin = pin
        self.craft = craft
        model = pin.Model()
        model.gravity = pin.Motion.Zero()
        i_rotors = sum(
            (w.spin_inertia * np.outer(w.axis, w.axis) for w in craft.wheels),
            np.zeros((3, 3)),
        )
        bus_jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), craft.bus_name)
        model.appendBodyToJoint(
            bus_jid,
            pin.Inertia(craft.bus_mass, np.zeros(3), craft.bus_inertia - i_rotors),
            pin.SE3.Identity(),
        )
        # Pinocchio's algorithms (crba's nvSubtree blocks, ...) assume every
        # subtree occupies a contiguous range of velocity indices, so joints are
        # added depth-first, whatever order the TOML lists them in.
        jids = [bus_jid] + [None] * craft.n_joints
        children: dict[int, list[int]] = {}
        for k, a in enumerate(craft.appendages, start=1):
            children.setdefault(a.parent, []).append(k)
        stack = list(reversed(children.get(0, [])))
        while stack:
            k = stack.pop()
            a = craft.appendages[k - 1]
            jid = model.addJoint(
                jids[a.parent],
                pin.JointModelRevoluteUnaligned(a.axis),
                pin.SE3(np.eye(3), a.position),
                a.name,
            )
            model.appendBodyToJoint(jid, pin.Inertia(a.mass, a.com, a.inertia), pin.SE3.Identity())
            jids[k] = jid
            stack.extend(reversed(children.get(k, [])))
        wjids = []
        for w in craft.wheels:
            jid = model.addJoint(
                bus_jid, pin.JointModelRevoluteUnaligned(w.axis), pin.SE3.Identity(), w.name
            )
            model.appendBodyToJoint(
                jid,
                pin.Inertia(0.0, np.zeros(3), w.spin_inertia * np.outer(w.axis, w.axis)),
                pin.SE3.Identity(),
            )
            wjids.append(jid)
        self.model = model
        self.data = model.createData()
        self.bus_jid = bus_jid
        self.jids = jids
        self.wjids = wjids
        nv = model.nv
        assert nv == craft.ndof, (nv, craft.ndof)
        # heliotrope index -> pinocchio velocity index (for the 1-dof joints)
        self.v_index = [model.joints[j].idx_v for j in jids[1:] + wjids]
        self.q_index = [model.joints[j].idx_q for j in jids[1:] + wjids]
        self.bus_v = model.joints[bus_jid].idx_v
        self.bus_q = model.joints[bus_jid].idx_q

    # -- configuration / velocity
    def q_p(self, case) -> np.ndarray:
        m = self.model
        q = np.zeros(m.nq)
        # free-flyer: position (irrelevant, no gravity: kept at 0 for conditioning),
        # quaternion [x, y, z, w] of R_WB = C_BI^T.  With heliotrope's Eq. 7 this
        # is numerically q_bi itself (checked in frame_checks()).
        q[self.bus_q + 3 : self.bus_q + 7] = case["q_bi"]
        ang = np.concatenate([case["theta"], case["rotor_angle"]])
        for k, iq in enumerate(self.q_index):
            q[iq] = ang[k]
        return q

    def P(self, case) -> np.ndarray:
        n = self.craft.ndof
        c = c_bi_from_q(case["q_bi"])
        P = np.zeros((n, n))
        b = self.bus_v
        P[b : b + 3, 3:6] = c  # v_local = C_BI v_i
        P[b + 3 : b + 6, 0:3] = np.eye(3)  # omega_local = omega_b
        for k, iv in enumerate(self.v_index):
            P[iv, 6 + k] = 1.0
        return P

    def pdot_nu(self, case) -> np.ndarray:
        c = c_bi_from_q(case["q_bi"])
        out = np.zeros(self.craft.ndof)
        out[self.bus_v : self.bus_v + 3] = -np.cross(case["omega_b"], c @ case["v_i"])
        return out

    def _tau_fext(self, case, loads: bool):
        pin = self.pin
        tau = np.zeros(self.model.nv)
        fext = pin.StdVec_Force()
        for _ in range(self.model.njoints):
            fext.append(pin.Force.Zero())
        if loads:
            # Pinocchio has no joint springs: the spring-dampers are added
            # generalized forces on the hinges, like the motor torques.
            u = np.concatenate([case["joint_torque"] + spring_torque(self.craft, case), case["wheel_torque"]])
            for k, iv in enumerate(self.v_index):
                tau[iv] = u[k]
            # bus force and torque about the bus CoM (= free-flyer origin), B frame
            fext[self.bus_jid] = pin.Force(case["force_b"], case["torque_b"])
        return tau, fext

    def evaluate(self, case) -> dict:
        pin, m, d = self.pin, self.model, self.data
        q = self.q_p(case)
        P = self.P(case)
        nu = nu_of(case)
        v = P @ nu
        pdn = self.pdot_nu(case)

        M = pin.crba(m, d, q).copy()
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        b_nle = pin.nonLinearEffects(m, d, q, v).copy()
        b_rnea = pin.rnea(m, d, q, v, np.zeros(m.nv)).copy()
        tau, fext = self._tau_fext(case, loads=True)
        ddq = pin.aba(m, d, q, v, tau, fext).copy()
        # C nu straight from RNEA at the acceleration Pdot nu (no separate M @ ...)
        cnu_rnea = P.T @ pin.rnea(m, d, q, v, pdn)

        H = P.T @ M @ P
        cnu = P.T @ (M @ pdn + b_nle)
        nudot = np.linalg.solve(P, ddq - pdn)
        return {
            "nudot": nudot,
            "H": H,
            "cnu": cnu,
            "_internal": {
                "nle_vs_rnea": float(np.max(np.abs(b_nle - b_rnea)) / max(np.max(np.abs(b_nle)), 1e-300)),
                "cnu_rnea": cnu_rnea,
            },
        }

    def frame_checks(self, case) -> dict:
        """World rotation/position of every body vs the contract formula."""
        pin = self.pin
        q = self.q_p(case)
        pin.forwardKinematics(self.model, self.data, q)
        R, p = contract_frames(self.craft, case)
        err_r = err_p = 0.0
        for k, jid in enumerate(self.jids):
            oMi = self.data.oMi[jid]
            err_r = max(err_r, np.max(np.abs(oMi.rotation - R[k])))
            err_p = max(err_p, np.max(np.abs(oMi.translation - p[k])))
        return {"rotation": err_r, "position": err_p}


def contract_frames(craft: Craft, case):
    """Body-to-world rotation and world position of every body-frame origin
    (bus CoM, joint points) from the TOML contract, bus CoM at the origin."""
    R = [c_bi_from_q(case["q_bi"]).T]
    p = [np.zeros(3)]
    for k, a in enumerate(craft.appendages):
        Rp, pp = R[a.parent], p[a.parent]
        p.append(pp + Rp @ a.position)
        R.append(Rp @ rot_axis_angle(a.axis, case["theta"][k]))
    return R, p


# --------------------------------------------------------------------------
# MuJoCo
# --------------------------------------------------------------------------


def _f(x: float) -> str:
    return repr(float(x))  # shortest round-trip decimal: XML carries exact doubles


def _vec(v) -> str:
    return " ".join(_f(x) for x in v)


def _fullinertia(I) -> str:
    # MuJoCo order: ixx iyy izz ixy ixz iyz
    return _vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def mjcf(craft: Craft) -> str:
    """MJCF of the craft. Bus body frame = bus CoM; appendage body frame =
    its joint point (hinge at the body origin); rotors at the bus CoM."""
    m_r = MUJOCO_ROTOR_MASS_KG
    rotor_I = [
        MUJOCO_ROTOR_TRANSVERSE_FACTOR * w.spin_inertia * (np.eye(3) - np.outer(w.axis, w.axis))
        + w.spin_inertia * np.outer(w.axis, w.axis)
        for w in craft.wheels
    ]
    bus_mass = craft.bus_mass - m_r * craft.n_wheels
    bus_I = craft.bus_inertia - sum(rotor_I, np.zeros((3, 3)))

    children: dict[int, list[int]] = {}
    for k, a in enumerate(craft.appendages, start=1):
        children.setdefault(a.parent, []).append(k)

    lines = []

    def emit_app(k: int, indent: str):
        a = craft.appendages[k - 1]
        lines.append(f'{indent}<body name="{a.name}" pos="{_vec(a.position)}">')
        # MuJoCo's own joint spring-damper: qfrc_spring = -stiffness (qpos - springref),
        # qfrc_damper = -damping qvel (radians: compiler angle="radian")
        spring = (
            f' stiffness="{_f(a.stiffness)}" damping="{_f(a.damping)}" springref="{_f(a.rest)}"'
            if a.stiffness or a.damping
            else ""
        )
        lines.append(f'{indent}  <joint name="{a.name}" type="hinge" pos="0 0 0" axis="{_vec(a.axis)}"{spring}/>')
        lines.append(
            f'{indent}  <inertial pos="{_vec(a.com)}" mass="{_f(a.mass)}" fullinertia="{_fullinertia(a.inertia)}"/>'
        )
        for c in children.get(k, []):
            emit_app(c, indent + "  ")
        lines.append(f"{indent}</body>")

    lines.append(f'<mujoco model="{craft.name}">')
    lines.append('  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false" boundmass="0" boundinertia="0"/>')
    lines.append('  <option gravity="0 0 0" timestep="0.001"/>')
    lines.append("  <worldbody>")
    lines.append(f'    <body name="{craft.bus_name}" pos="0 0 0">')
    lines.append(f'      <freejoint name="{craft.bus_name}"/>')
    lines.append(f'      <inertial pos="0 0 0" mass="{_f(bus_mass)}" fullinertia="{_fullinertia(bus_I)}"/>')
    for c in children.get(0, []):
        emit_app(c, "      ")
    for w, I in zip(craft.wheels, rotor_I):
        lines.append(f'      <body name="rotor_{w.name}" pos="0 0 0">')
        lines.append(f'        <joint name="{w.name}" type="hinge" pos="0 0 0" axis="{_vec(w.axis)}"/>')
        lines.append(f'        <inertial pos="0 0 0" mass="{_f(m_r)}" fullinertia="{_fullinertia(I)}"/>')
        lines.append("      </body>")
    lines.append("    </body>")
    lines.append("  </worldbody>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


class MujocoOracle:
    """MuJoCo free joint qvel = [v_world, omega_local] of the bus body origin
    (= bus CoM), qacc its time derivative, quaternion [w, x, y, z] of R_WB.
    So qvel = Q nu with a permutation Q: H = Q^T M Q, C nu = Q^T qfrc_bias,
    nudot = Q^T qacc."""

    def __init__(self, craft: Craft):
        import mujoco

        self.mj = mujoco
        self.craft = craft
        self.xml = mjcf(craft)
        m = mujoco.MjModel.from_xml_string(self.xml)
        self.model = m
        self.data = mujoco.MjData(m)
        assert m.nv == craft.ndof, (m.nv, craft.ndof)
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        bid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)
        fj = jid(craft.bus_name)
        assert m.jnt_type[fj] == mujoco.mjtJoint.mjJNT_FREE
        self.free_q = int(m.jnt_qposadr[fj])
        self.free_v = int(m.jnt_dofadr[fj])
        names = [a.name for a in craft.appendages] + [w.name for w in craft.wheels]
        self.v_index = [int(m.jnt_dofadr[jid(n)]) for n in names]
        self.q_index = [int(m.jnt_qposadr[jid(n)]) for n in names]
        self.bus_body = bid(craft.bus_name)
        self.app_bodies = [bid(a.name) for a in craft.appendages]

    def Q(self) -> np.ndarray:
        n = self.craft.ndof
        Q = np.zeros((n, n))
        b = self.free_v
        Q[b : b + 3, 3:6] = np.eye(3)  # v_world = v_i
        Q[b + 3 : b + 6, 0:3] = np.eye(3)  # omega_local = omega_b
        for k, iv in enumerate(self.v_index):
            Q[iv, 6 + k] = 1.0
        return Q

    def _set(self, case, loads: bool):
        mj, m, d = self.mj, self.model, self.data
        mj.mj_resetData(m, d)
        q_bi = case["q_bi"]
        d.qpos[self.free_q : self.free_q + 3] = 0.0
        d.qpos[self.free_q + 3 : self.free_q + 7] = [q_bi[3], q_bi[0], q_bi[1], q_bi[2]]
        ang = np.concatenate([case["theta"], case["rotor_angle"]])
        for k, iq in enumerate(self.q_index):
            d.qpos[iq] = ang[k]
        d.qvel[:] = self.Q() @ nu_of(case)
        if loads:
            u = np.concatenate([case["joint_torque"], case["wheel_torque"]])
            for k, iv in enumerate(self.v_index):
                d.qfrc_applied[iv] = u[k]
            # Cartesian wrench at the bus CoM (xipos = bus origin), world frame
            R_wb = c_bi_from_q(q_bi).T
            d.xfrc_applied[self.bus_body, 0:3] = R_wb @ case["force_b"]
            d.xfrc_applied[self.bus_body, 3:6] = R_wb @ case["torque_b"]

    def evaluate(self, case) -> dict:
        mj, m, d = self.mj, self.model, self.data
        Q = self.Q()
        # zero loads: mass matrix and bias
        self._set(case, loads=False)
        mj.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mj.mj_fullM(m, d, M)  # MuJoCo >= 4 signature (m, d, dst)
        bias = d.qfrc_bias.copy()
        # with loads: forward dynamics
        self._set(case, loads=True)
        mj.mj_forward(m, d)
        qacc = d.qacc.copy()
        passive = Q.T @ (d.qfrc_spring + d.qfrc_damper)
        return {"nudot": Q.T @ qacc, "H": Q.T @ M @ Q, "cnu": Q.T @ bias, "_passive": passive}

    def frame_checks(self, case) -> dict:
        mj = self.mj
        self._set(case, loads=False)
        mj.mj_kinematics(self.model, self.data)
        R, p = contract_frames(self.craft, case)
        bodies = [self.bus_body] + self.app_bodies
        err_r = err_p = 0.0
        for k, b in enumerate(bodies):
            err_r = max(err_r, np.max(np.abs(self.data.xmat[b].reshape(3, 3) - R[k])))
            err_p = max(err_p, np.max(np.abs(self.data.xpos[b] - p[k])))
        return {"rotation": err_r, "position": err_p}


# --------------------------------------------------------------------------
# Comparison metric (shared with the test)
# --------------------------------------------------------------------------

# A reference block whose largest entry is below ZERO_BLOCK_FRACTION times
# the largest entry of the whole vector/matrix is structurally zero (e.g. the
# wheel rows of C nu, or the joint-wheel coupling of H): its "largest entry"
# is round-off, so the whole quantity's largest entry is the scale instead.
ZERO_BLOCK_FRACTION = 1e-12


def block_errors(craft_blocks: dict[str, slice], got, ref) -> dict[str, float]:
    """Max |got - ref| / max|ref| per block.

    Vectors: blocks bus / joints / wheels.  Matrices: the 3x3 grid of
    (row block, column block), named "bus,joints" etc."""
    got = np.asarray(got, dtype=float)
    ref = np.asarray(ref, dtype=float)
    if got.shape != ref.shape:
        raise ValueError(f"shape {got.shape} != reference {ref.shape}")
    whole = float(np.max(np.abs(ref))) if ref.size else 0.0
    out = {}
    names = [(n, s) for n, s in craft_blocks.items() if s.stop > s.start]
    if ref.ndim == 1:
        items = [(n, (s,)) for n, s in names]
    else:
        items = [(f"{rn},{cn}", (rs, cs)) for rn, rs in names for cn, cs in names]
    for key, idx in items:
        r, g = ref[idx], got[idx]
        scale = float(np.max(np.abs(r)))
        if scale < ZERO_BLOCK_FRACTION * whole:
            scale = whole
        err = float(np.max(np.abs(g - r)))
        if not np.all(np.isfinite(g)):
            out[key] = float("inf")
        elif scale == 0.0:
            out[key] = 0.0 if err == 0.0 else float("inf")
        else:
            out[key] = err / scale
    return out


def max_block_error(craft_blocks, got, ref) -> float:
    return max(block_errors(craft_blocks, got, ref).values())


# --------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------

QUANTITIES = ("nudot", "H", "cnu")


def versions() -> dict:
    import mujoco
    import pinocchio

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pin": pinocchio.__version__,
        "mujoco": mujoco.__version__,
        "platform": platform.platform(),
    }


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.floating):
        return float(x)
    return x


def case_from_json(c: dict) -> dict:
    return {k: np.array(c["inputs"][k], dtype=float) for k in INPUT_KEYS}


def comoving(case: dict) -> dict:
    """The same instant seen from the inertial frame that moves with the bus
    CoM's current velocity: identical except v_i = 0.  Every output in
    heliotrope's convention (omega_dot_b, a_i, theta_ddot, wheel_accel, H,
    C nu, T) is invariant under this Galilean change of inertial frame (no
    gravity, no position- or velocity-dependent load), and it removes the
    eps * m |v|^2 round-off both engines suffer at orbital speed."""
    c = dict(case)
    c["v_i"] = np.zeros(3)
    return c


class Oracles:
    """Both engines for one craft."""

    def __init__(self, craft: Craft):
        self.craft = craft
        self.pin = PinocchioOracle(craft)
        self.mujoco = MujocoOracle(craft)

    def evaluate(self, case: dict, frame: str) -> dict:
        """frame: "comoving" (engines see v_i = 0, see ``comoving``) or
        "direct" (engines see the actual v_i)."""
        c = comoving(case) if frame == "comoving" else case
        rp, rm = self.pin.evaluate(c), self.mujoco.evaluate(c)
        return {
            "pinocchio": {q: rp[q] for q in QUANTITIES},
            "mujoco": {q: rm[q] for q in QUANTITIES},
            "_pin_internal": rp["_internal"],
            "_mujoco_passive": rm["_passive"],
        }


def _worst(acc: dict, prefix: str, blocks, got: dict, ref: dict, quantities=QUANTITIES) -> float:
    m = 0.0
    for q in quantities:
        for b, e in block_errors(blocks, got[q], ref[q]).items():
            key = f"{prefix}{q}[{b}]"
            acc[key] = max(acc.get(key, 0.0), e)
            m = max(m, e)
    return m


def generate(
    n_cases: int = N_CASES,
    n_slow: int = N_SLOW_CASES,
    seed: int = SEED,
    verbose: bool = True,
    write_mjcf: bool = False,
) -> dict:
    crafts = load_all()
    out = {
        "description": (
            "Pinocchio and MuJoCo reference dynamics for heliotrope, converted to "
            "heliotrope's nu = [omega_b, v_i (inertial), theta_dot, wheel_speed]. "
            "See validation/dynamics/README.md."
        ),
        "command": ".venv/bin/python validation/dynamics/generate.py",
        "generator": "validation/dynamics/generate.py",
        "versions": versions(),
        "seed": seed,
        "n_orbital_cases_per_craft": n_cases,
        "n_slow_cases_per_craft": n_slow,
        "mujoco_rotor": {
            "mass_kg": MUJOCO_ROTOR_MASS_KG,
            "transverse_inertia_factor": MUJOCO_ROTOR_TRANSVERSE_FACTOR,
        },
        "zero_block_fraction": ZERO_BLOCK_FRACTION,
        "crafts": {},
        "cases": [],
        "summary": {},
    }
    if write_mjcf:
        MJCF_DIR.mkdir(exist_ok=True)
    for ci, (name, craft) in enumerate(crafts.items()):
        orc = Oracles(craft)
        if write_mjcf:
            (MJCF_DIR / f"{name}.xml").write_text(orc.mujoco.xml)
        blocks = craft.blocks()
        out["crafts"][name] = {
            "toml": craft.toml_path,
            "sha256": craft.sha256,
            "ndof": craft.ndof,
            "n_joints": craft.n_joints,
            "n_wheels": craft.n_wheels,
            "dof_names": ["wx_b", "wy_b", "wz_b", "vx_i", "vy_i", "vz_i"]
            + [a.name for a in craft.appendages]
            + [w.name for w in craft.wheels],
            "blocks": {k: [s.start, s.stop] for k, s in blocks.items()},
            "mjcf": f"validation/dynamics/mjcf/{name}.xml",
        }
        rng = np.random.default_rng([seed, ci])
        agree: dict[str, float] = {}  # pin vs mujoco, oracle frame
        agree_slow: dict[str, float] = {}
        direct_dev = {"pinocchio": {}, "mujoco": {}}  # direct vs comoving at 7.5 km/s
        diag = {
            "frames_pin": 0.0,
            "frames_mujoco": 0.0,
            "pin_nle_vs_rnea": 0.0,
            "pin_cnu_rnea_vs_nle": 0.0,
            "T_residual_pin": 0.0,
            "T_residual_mujoco": 0.0,
            "nudot_vs_longdouble_pin": 0.0,
            "nudot_vs_longdouble_mujoco": 0.0,
            "mujoco_spring_damper_vs_formula": 0.0,
        }
        kinds = [("orbital", 7500.0, "comoving")] * n_cases + [("slow", 1.0, "direct")] * n_slow
        for k, (kind, speed, frame) in enumerate(kinds):
            case = sample_case(craft, rng, speed)
            res = orc.evaluate(case, frame)
            fp, fm = orc.pin.frame_checks(case), orc.mujoco.frame_checks(case)
            diag["frames_pin"] = max(diag["frames_pin"], fp["rotation"], fp["position"])
            diag["frames_mujoco"] = max(diag["frames_mujoco"], fm["rotation"], fm["position"])
            diag["pin_nle_vs_rnea"] = max(diag["pin_nle_vs_rnea"], res["_pin_internal"]["nle_vs_rnea"])
            diag["pin_cnu_rnea_vs_nle"] = max(
                diag["pin_cnu_rnea_vs_nle"],
                max_block_error(blocks, res["_pin_internal"]["cnu_rnea"], res["pinocchio"]["cnu"]),
            )
            T = gen_force(craft, case)
            # MuJoCo's own joint spring-damper forces (qfrc_spring + qfrc_damper) against
            # -k (theta - rest) - c theta_dot on the hinges and 0 elsewhere [N m]
            formula = np.zeros(craft.ndof)
            formula[blocks["joints"]] = spring_torque(craft, case)
            diag["mujoco_spring_damper_vs_formula"] = max(
                diag["mujoco_spring_damper_vs_formula"], float(np.max(np.abs(res["_mujoco_passive"] - formula)))
            )
            # long-double solve of H nudot = T - C nu with Pinocchio's H, C nu
            nd_ld = solve_longdouble(res["pinocchio"]["H"], T - res["pinocchio"]["cnu"])
            for e, tag in (("pinocchio", "pin"), ("mujoco", "mujoco")):
                r = res[e]
                diag[f"T_residual_{tag}"] = max(
                    diag[f"T_residual_{tag}"], max_block_error(blocks, r["H"] @ r["nudot"] + r["cnu"], T)
                )
                diag[f"nudot_vs_longdouble_{tag}"] = max(
                    diag[f"nudot_vs_longdouble_{tag}"], max_block_error(blocks, r["nudot"], nd_ld)
                )
            pvm = _worst(agree if kind == "orbital" else agree_slow, "", blocks, res["mujoco"], res["pinocchio"])
            entry = {
                "craft": name,
                "index": k,
                "kind": kind,
                "oracle_frame": frame,
                "inputs": {kk: case[kk] for kk in INPUT_KEYS},
                "gen_force": T,
                "pinocchio": res["pinocchio"],
                "mujoco": res["mujoco"],
                "pin_vs_mujoco_max": pvm,
            }
            if frame == "comoving":
                # The engines evaluated at the actual 7.5 km/s: kept to show the
                # conversion (incl. the d/dt(C_BI) term) is right to within
                # the engines' own round-off.  H does not depend on v_i.
                d = orc.evaluate(case, "direct")
                entry["direct"] = {e: {q: d[e][q] for q in ("nudot", "cnu")} for e in ("pinocchio", "mujoco")}
                for e in ("pinocchio", "mujoco"):
                    _worst(direct_dev[e], "", blocks, d[e], res[e], ("nudot", "cnu"))
            out["cases"].append(entry)
        out["summary"][name] = {
            "pin_vs_mujoco_orbital_comoving": agree,
            "pin_vs_mujoco_slow_direct": agree_slow,
            "direct_vs_comoving_at_7500_m_s": direct_dev,
            "engine_self_checks": diag,
        }
        if verbose:
            print(f"[{name}] ndof={craft.ndof}  orbital cases={n_cases}  slow cases={n_slow}")
            print(
                f"  body frames vs contract formula: pin {diag['frames_pin']:.1e}  mujoco {diag['frames_mujoco']:.1e}"
            )
            print(
                f"  pin nonLinearEffects vs rnea(a=0): {diag['pin_nle_vs_rnea']:.1e};  "
                f"C nu via rnea(a=Pdot nu) vs M Pdot nu + nle: {diag['pin_cnu_rnea_vs_nle']:.1e}"
            )
            print(f"  MuJoCo joint spring-damper forces vs -k (theta - rest) - c theta_dot: {diag['mujoco_spring_damper_vs_formula']:.1e} N m")
            print(
                "  H nudot + C nu vs T(loads): pin {:.1e}  mujoco {:.1e};  nudot vs long-double solve: pin {:.1e}  mujoco {:.1e}".format(
                    diag["T_residual_pin"],
                    diag["T_residual_mujoco"],
                    diag["nudot_vs_longdouble_pin"],
                    diag["nudot_vs_longdouble_mujoco"],
                )
            )
            for label, table in (
                ("pin vs mujoco (orbital, co-moving)", agree),
                ("pin vs mujoco (slow, direct)      ", agree_slow),
                ("pin direct vs co-moving @7.5km/s  ", direct_dev["pinocchio"]),
                ("mujoco direct vs co-moving        ", direct_dev["mujoco"]),
            ):
                for q in QUANTITIES:
                    row = {b: e for b, e in table.items() if b.startswith(q + "[")}
                    if row:
                        print(
                            f"  {label} {q:5s} "
                            + " ".join(f"{b[len(q)+1:-1]}={e:.1e}" for b, e in row.items())
                        )
    return _jsonable(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=N_CASES, help="orbital-speed cases per craft")
    ap.add_argument("--slow-cases", type=int, default=N_SLOW_CASES, help="|v_i| ~ 1 m/s cases per craft")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--out", type=Path, default=DATA_FILE)
    ap.add_argument(
        "--check", action="store_true", help="regenerate and compare with the stored file; write nothing"
    )
    args = ap.parse_args(argv)
    data = generate(args.cases, args.slow_cases, args.seed, write_mjcf=not args.check)
    worst = max(c["pin_vs_mujoco_max"] for c in data["cases"])
    print(f"pin vs mujoco, worst block-relative difference over all stored oracle values: {worst:.2e}")
    if worst > PIN_VS_MUJOCO_TOL:
        print(f"ERROR: the two engines disagree by more than {PIN_VS_MUJOCO_TOL:g}", file=sys.stderr)
        return 1
    if args.check:
        old = json.loads(args.out.read_text())
        d = 0.0
        if len(old["cases"]) != len(data["cases"]):
            print("different number of cases", file=sys.stderr)
            return 1
        for a, b in zip(old["cases"], data["cases"]):
            for eng in ("pinocchio", "mujoco"):
                for q in QUANTITIES:
                    x, y = np.array(a[eng][q]), np.array(b[eng][q])
                    d = max(d, float(np.max(np.abs(x - y)) / max(np.max(np.abs(x)), 1e-300)))
        print(f"max difference vs stored {args.out.name}: {d:.2e}")
        return 0 if d < 1e-12 else 1
    args.out.write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")
    shown = args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out
    print(f"wrote {shown} ({args.out.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
