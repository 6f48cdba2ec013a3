"""Spacecraft mass properties (paper Eq. 26)."""

from __future__ import annotations

import numpy as np

from heliotrope._native import Spacecraft
from heliotrope._native import model as _model


def lumped_inertia(sc: Spacecraft, theta) -> tuple[np.ndarray, np.ndarray, float]:
    """The craft lumped into one rigid body at joint angles ``theta`` [rad].

    Returns ``(I_sys, c_sys, mass_kg)``: the inertia about the system CoM in the
    bus frame [kg m^2], the system CoM from the bus CoM in the bus frame [m],
    and the total mass [kg].
    """
    return _model.lumped_inertia(sc, theta)


__all__ = ["lumped_inertia"]
