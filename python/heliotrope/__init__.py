"""heliotrope: fast, validated simulation and GNC for agile small spacecraft
with articulating solar arrays.

SI units throughout; frames and units are in every public name (``omega_b``
is rad/s in the bus frame, ``v_i`` m/s inertial, ``q_bi`` the scalar-last
inertial-to-body quaternion).
"""

from heliotrope._native import ConfigError, DivergenceError, Spacecraft
from heliotrope import dynamics, env, hw, model, orbit
from heliotrope.env import Epoch

__all__ = ["ConfigError", "DivergenceError", "Epoch", "Spacecraft", "dynamics", "env", "hw", "model", "orbit"]
__version__ = "0.1.0"
