"""heliotrope: fast, validated simulation and GNC for agile small spacecraft
with articulating solar arrays.

SI units throughout; frames and units are in every public name (``omega_b``
is rad/s in the bus frame, ``v_i`` m/s inertial, ``q_bi`` the scalar-last
inertial-to-body quaternion).

Every public submodule is an attribute of the package, imported on first use
(``import heliotrope`` loads no plotting or dataframe library):
``dynamics``, ``env``, ``examples``, ``fsw``, ``hw``, ``mc``, ``metrics``,
``mission``, ``model``, ``orbit`` and ``report``.
"""

import importlib

from heliotrope._native import ConfigError, DivergenceError, Spacecraft

__version__ = "0.1.0"

#: The public submodules, loaded by ``__getattr__`` when first used.
SUBMODULES = ("dynamics", "env", "examples", "fsw", "hw", "mc", "metrics", "mission", "model", "orbit", "report")

__all__ = ["ConfigError", "DivergenceError", "Epoch", "Spacecraft", *SUBMODULES]


def __getattr__(name: str):
    if name in SUBMODULES:
        return importlib.import_module(f"heliotrope.{name}")
    if name == "Epoch":
        from heliotrope.env import Epoch

        return Epoch
    raise AttributeError(f"module 'heliotrope' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
