"""Dynamics through the Python API: lumped inertia against a brute-force sum,
propagation shapes and invariants, joint wrenches."""

import numpy as np
from hypothesis import given, settings, strategies as st

import heliotrope
from heliotrope.dynamics import State


def rot_frame(axis, angle):
    """C_child,parent for a frame rotated by +angle about unit axis."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    ax = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.cos(angle) * np.eye(3) + (1 - np.cos(angle)) * np.outer(a, a) - np.sin(angle) * ax


def brute_force_lumped(d, theta):
    """Independent Eq. 26 from the raw description: place every body, then
    parallel-axis each inertia to the system CoM."""
    bodies = d["body"]
    names = [b["name"] for b in bodies]
    c_b = [np.eye(3)]        # body frame -> bus frame
    origin = [np.zeros(3)]   # frame origin from the bus CoM, bus frame
    com = [np.zeros(3)]
    for k, b in enumerate(bodies[1:], start=1):
        j = b["joint"]
        p = names.index(j["parent"])
        c_bk = c_b[p] @ rot_frame(j["axis"], theta[k - 1]).T
        o = origin[p] + c_b[p] @ np.asarray(j["position_m"], float)
        c_b.append(c_bk)
        origin.append(o)
        com.append(o + c_bk @ np.asarray(j["child_com_m"], float))
    m = np.array([b["mass_kg"] for b in bodies])
    c_sys = (m[:, None] * np.array(com)).sum(0) / m.sum()
    inertia = np.zeros((3, 3))
    for k, b in enumerate(bodies):
        r = com[k] - c_sys
        inertia += c_b[k] @ np.asarray(b["inertia_kg_m2"], float) @ c_b[k].T + m[k] * (r @ r * np.eye(3) - np.outer(r, r))
    return inertia, c_sys, m.sum()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-7, 7), min_size=6, max_size=6))
def test_lumped_inertia_matches_brute_force(deep_tree, reference, angles):
    for sc in (reference, deep_tree):
        theta = np.array(angles[: sc.n_joints])
        i_sys, c_sys, mass = heliotrope.model.lumped_inertia(sc, theta)
        i_ref, c_ref, m_ref = brute_force_lumped(sc.to_dict(), theta)
        np.testing.assert_allclose(i_sys, i_ref, rtol=0, atol=1e-13 * np.abs(i_ref).max())
        np.testing.assert_allclose(c_sys, c_ref, rtol=0, atol=1e-15)
        assert mass == m_ref


def test_lumped_inertia_reference_at_zero(reference):
    # Arrays symmetric about the XZ plane: c_sys only along Z, Eq. 26 by hand.
    i_sys, c_sys, mass = heliotrope.model.lumped_inertia(reference, [0.0, 0.0])
    assert mass == 68.0
    np.testing.assert_allclose(c_sys, [0, 0, 8 * 0.10 / 68], atol=1e-15)
    zc = c_sys[2]
    ixx = 6.0 + 60 * zc**2 + 2 * (0.35 + 4 * (0.85**2 + (0.10 - zc) ** 2))
    assert abs(i_sys[0, 0] - ixx) < 1e-12


def test_propagate_returns_states_and_samples(reference):
    s0 = State(omega_b=[0.01, 0.0, 0.02], theta=[0.1, -0.1], wheel_speed=[300, -300, 300, -300])
    s1, traj = heliotrope.dynamics.propagate(reference, s0, 10.0, dt_s=0.05, samples=11)
    assert isinstance(s1, State)
    assert traj.t_s.shape == (11,) and traj.q_bi.shape == (11, 4) and traj.theta.shape == (11, 2)
    np.testing.assert_allclose(traj.t_s, np.linspace(0, 10, 11))
    np.testing.assert_allclose(traj.q_bi[-1], s1.q_bi)
    np.testing.assert_allclose(np.linalg.norm(traj.q_bi, axis=1), 1.0, atol=1e-14)
    s2 = heliotrope.dynamics.propagate(reference, s0, 10.0, method="dop853", rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s2.q_bi, s1.q_bi, atol=1e-9)
    np.testing.assert_allclose(s2.theta, s1.theta, atol=1e-9)


def test_momentum_constant_in_torque_free_python_run(reference):
    s0 = State(q_bi=[0.1, 0.2, 0.3, 0.9], omega_b=[0.02, -0.01, 0.03], v_i=[1.0, 2.0, 0.0],
               theta=[0.3, -0.2], theta_dot=[0.02, 0.01], wheel_speed=[300, -300, 250, -310])
    s1 = heliotrope.dynamics.propagate(reference, s0, 600.0, method="dop853", rtol=1e-12, atol=1e-12)
    m0 = heliotrope.dynamics.momentum(reference, s0.q_bi / np.linalg.norm(s0.q_bi), s0.omega_b, s0.v_i,
                                      s0.theta, s0.theta_dot, s0.wheel_speed)
    m1 = heliotrope.dynamics.momentum(reference, s1.q_bi, s1.omega_b, s1.v_i, s1.theta, s1.theta_dot, s1.wheel_speed)
    assert np.linalg.norm(m1.h_sys_i - m0.h_sys_i) < 1e-10 * np.linalg.norm(m0.h_sys_i)
    assert abs(m1.kinetic_energy - m0.kinetic_energy) < 1e-10 * m0.kinetic_energy


def test_joint_wrench_reacts_on_the_bus(reference):
    # Torque about the joint axis shows up in the joint moment; the bus feels the
    # opposite moment about its CoM, so the bus angular acceleration is predicted by it.
    acc = heliotrope.dynamics.forward_dynamics(reference, [0, 0, 0, 1], [0, 0, 0], [0, 0, 0], [0.0, 0.0], [0.0, 0.0],
                                               joint_torque=[0.01, 0.0])
    assert abs(acc.joint_moment_b[0, 0] - 0.01) < 1e-15
    assert acc.theta_ddot[0] > 0 and acc.omega_dot_b[0] < 0
    sc_dict = reference.to_dict()
    # With zero wheel torque the rotors keep their inertial spin, so the bus
    # moves without their axial inertia: I0 - sum J e e^T.
    i_bus = np.array(sc_dict["body"][0]["inertia_kg_m2"])
    for w in sc_dict["wheel"]:
        e = np.array(w["axis"])
        i_bus = i_bus - w["spin_inertia_kg_m2"] * np.outer(e, e)
    joints = [np.array(b["joint"]["position_m"]) for b in sc_dict["body"][1:]]
    # bus: I0 wdot = -sum (M_j + p_j x F_j) (about the bus CoM), m0 a0 = -sum F_j
    torque_on_bus = -sum(acc.joint_moment_b[j] + np.cross(joints[j], acc.joint_force_b[j]) for j in range(2))
    np.testing.assert_allclose(i_bus @ acc.omega_dot_b, torque_on_bus, atol=1e-17)
    np.testing.assert_allclose(60.0 * acc.a_i, -acc.joint_force_b.sum(0), atol=1e-15)
