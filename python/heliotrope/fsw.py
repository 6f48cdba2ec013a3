"""Flight algorithms of heliotrope (the ``heliotrope-fsw`` Rust crate), for
use on their own: the align-constrain attitude, the corrected Sun-tracking
law (paper Eq. 24 with ERRATA E4), validation of an ``[fsw]`` table, and the
whole flight software with simple analytic onboard models.

Conventions: SI units; ``q_bi`` is the scalar-last inertial-to-body
quaternion; ``_b`` body-frame and ``_i`` inertial components.
"""

from __future__ import annotations

import numpy as np

from heliotrope._native import fsw as _fsw

FlightSoftware = _fsw.FlightSoftware


def align_constrain(primary_b, primary_target_i, secondary_b, secondary_target_i) -> np.ndarray:
    """The attitude ``q_bi`` that puts the body vector ``primary_b`` exactly on
    the inertial direction ``primary_target_i`` and ``secondary_b`` as close as
    possible to ``secondary_target_i`` (the angle left is the geometric
    minimum, ``|angle(p_i, s_i) - angle(p_b, s_b)|``).

    With the payload axis ``[0, 0, 1]`` on the line of sight and ``[0, 1, 0]``
    toward the Sun, the Sun lies in the arrays' joint-normal plane. Parallel
    targets give a valid attitude with the roll taken from a fixed inertial
    axis; parallel body vectors raise ``ValueError``.
    """
    return _fsw.align_constrain(primary_b, primary_target_i, secondary_b, secondary_target_i)


def sun_tracking_angle(sun_b, theta_est_rad: float) -> float:
    """Desired angle [rad] of an X-axis array joint whose power face is +Z at
    theta = 0: corrected Eq. 24 in incremental form, within pi of
    ``theta_est_rad``; returns ``theta_est_rad`` (hold) when the Sun lies
    along the joint axis. ``sun_b`` is the Sun direction in the bus frame
    (any length but zero: a zero vector raises ``ValueError``)."""
    return _fsw.sun_tracking_angle(sun_b, theta_est_rad)


def sun_tracking_angle_printed_eq24(sun_b, theta_est_rad: float) -> float:
    """Eq. 24 exactly as printed in the paper. It is wrong (``arccos >= 0``
    always turns +theta) in half of all geometries; for comparison only."""
    return _fsw.sun_tracking_angle_printed_eq24(sun_b, theta_est_rad)


def check_config(config: dict | None = None) -> None:
    """Validates an ``[fsw]`` table given as a dict; raises
    ``heliotrope.ConfigError`` listing every problem with its path."""
    _fsw.check_config(config)


__all__ = ["FlightSoftware", "align_constrain", "check_config", "sun_tracking_angle", "sun_tracking_angle_printed_eq24"]
