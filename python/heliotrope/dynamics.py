"""Multibody dynamics of the floating bus with revolute appendages and wheels.

Generalized speeds ``nu = [omega_b (B), v_i (inertial), theta_dot, wheel_speed]``;
accelerations ``[omega_dot_b, a_i, theta_ddot, wheel_accel]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from heliotrope._native import Spacecraft
from heliotrope._native import dynamics as _dyn


def _arr(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


@dataclass(frozen=True)
class Accelerations:
    """Forward-dynamics result, plus the wrench the parent applies to each
    appendage through its joint (force, and moment about the joint point, in B)."""

    omega_dot_b: np.ndarray
    a_i: np.ndarray
    theta_ddot: np.ndarray
    wheel_accel: np.ndarray
    joint_force_b: np.ndarray
    joint_moment_b: np.ndarray


@dataclass(frozen=True)
class Momentum:
    """Angular momentum about the system CoM (inertial) [N m s], linear momentum
    (inertial) [kg m/s] and kinetic energy [J]."""

    h_sys_i: np.ndarray
    p_sys_i: np.ndarray
    kinetic_energy: float


@dataclass
class State:
    """Multibody state. Omitted joint and wheel arrays are zero-filled to the
    craft's sizes by :func:`propagate`."""

    q_bi: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    omega_b: np.ndarray = field(default_factory=lambda: np.zeros(3))
    r_i: np.ndarray = field(default_factory=lambda: np.zeros(3))
    v_i: np.ndarray = field(default_factory=lambda: np.zeros(3))
    theta: np.ndarray | None = None
    theta_dot: np.ndarray | None = None
    wheel_speed: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("q_bi", "omega_b", "r_i", "v_i", "theta", "theta_dot", "wheel_speed"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, _arr(value))

    def _as_dict(self) -> dict:
        return {k: v for k, v in vars(self).items() if v is not None}


@dataclass(frozen=True)
class Trajectory:
    """Samples of a propagation: ``t_s`` (N,) and one (N, k) array per state field."""

    t_s: np.ndarray
    q_bi: np.ndarray
    omega_b: np.ndarray
    r_i: np.ndarray
    v_i: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    wheel_speed: np.ndarray


def forward_dynamics(sc: Spacecraft, q_bi, omega_b, v_i, theta, theta_dot, *, torque_b=None,
                     force_b=None, joint_torque=None, wheel_speed=None, wheel_torque=None) -> Accelerations:
    """Solves ``H(q) nudot + C(q, nu) nu = T`` for the generalized accelerations."""
    out = _dyn.forward_dynamics(sc, q_bi, omega_b, v_i, theta, theta_dot, torque_b=torque_b,
                                force_b=force_b, joint_torque=joint_torque,
                                wheel_speed=wheel_speed, wheel_torque=wheel_torque)
    return Accelerations(**out)


def mass_matrix(sc: Spacecraft, q_bi, theta) -> np.ndarray:
    """The mass matrix H in nu order, shape (n_dof, n_dof)."""
    return _dyn.mass_matrix(sc, q_bi, theta)


def bias_forces(sc: Spacecraft, q_bi, omega_b, v_i, theta, theta_dot, wheel_speed=None) -> np.ndarray:
    """``C(q, nu) nu`` in nu order: generalized forces of the velocity products."""
    return _dyn.bias_forces(sc, q_bi, omega_b, v_i, theta, theta_dot, wheel_speed)


def momentum(sc: Spacecraft, q_bi, omega_b, v_i, theta, theta_dot, wheel_speed=None) -> Momentum:
    """System angular momentum about the system CoM, linear momentum and kinetic energy."""
    return Momentum(**_dyn.momentum(sc, q_bi, omega_b, v_i, theta, theta_dot, wheel_speed))


def propagate(sc: Spacecraft, state: State, duration_s: float, *, method: str = "rk4",
              dt_s: float | None = None, rtol: float | None = None, atol: float | None = None,
              samples: int | None = None, torque_b=None, force_b=None, joint_torque=None,
              wheel_torque=None):
    """Integrates ``state`` for ``duration_s`` under constant applied loads.

    ``method="rk4"`` uses a fixed step ``dt_s`` [s] (default 0.1 s);
    ``method="dop853"`` is adaptive with ``rtol`` (default 1e-10) and ``atol``
    (default 1e-12). The quaternion is kept unit; joint angles are not wrapped.
    Returns the final :class:`State`, or ``(State, Trajectory)`` when
    ``samples`` (>= 2, both ends included) is given.
    """
    if method == "rk4" and dt_s is None:
        dt_s = 0.1
    final, traj = _dyn.propagate(sc, state._as_dict(), float(duration_s), method=method, dt_s=dt_s,
                                 rtol=rtol, atol=atol, samples=samples, torque_b=torque_b,
                                 force_b=force_b, joint_torque=joint_torque, wheel_torque=wheel_torque)
    final = State(**final)
    return final if traj is None else (final, Trajectory(**traj))


__all__ = ["Accelerations", "Momentum", "State", "Trajectory", "forward_dynamics", "mass_matrix",
           "bias_forces", "momentum", "propagate"]
