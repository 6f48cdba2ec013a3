"""Space environment: epochs, Sun and Moon, Earth shadow, IGRF-14, Earth-fixed
targets, atmosphere.

The inertial frame ("eci") is GCRF; positions are in km and angles in degrees
at this boundary (SI inside). An ``epoch`` is an ISO-8601 UTC string
(``"2025-03-20T12:00:00"``) or a :class:`Epoch`; functions marked
*vectorised* also take sequences of epochs / arrays of points and return arrays.
``dut1_s`` (UT1 - UTC, default 0) matters only for Earth-fixed quantities:
0.9 s of it moves a ground point by up to 420 m.

- ``sun_position_eci_km(epoch)`` (vectorised): geocentric Sun, <= 0.01 deg vs DE421.
- ``moon_position_eci_km(epoch)`` (vectorised): geocentric Moon, ~0.05 deg.
- ``illumination(r_sat_eci_km, r_sun_eci_km, model="conical")`` (vectorised): visible
  fraction of the solar disk in [0, 1]; ``model="cylindrical"`` gives 0 or 1.
- ``igrf_ned_nt(epoch, lat_deg, lon_deg, alt_km, dipole=False)`` (vectorised):
  (north, east, down) nT at a geodetic point (height above WGS-84).
- ``igrf_eci_nt(epoch, r_eci_km, dut1_s=0)`` (vectorised): the field in GCRF, nT, on
  or above the Earth's surface (a point inside it raises ``ValueError``).
- ``elevation_deg(epoch, r_sat_eci_km, lat_deg, lon_deg, alt_km, dut1_s=0)`` and
  ``look_angles(...)`` -> (elevation_deg, azimuth_deg, range_km) (vectorised in
  epoch and position).
- ``c_itrf_eci(epoch, dut1_s=0)``: the GCRF -> ITRF rotation matrix.
- ``density_kg_m3(alt_km)`` (vectorised): exponential atmosphere.
"""

from __future__ import annotations

import math

import numpy as np

from heliotrope._native import env as _env

Epoch = _env.Epoch
sun_position_eci_km = _env.sun_position_eci_km
moon_position_eci_km = _env.moon_position_eci_km
illumination = _env.illumination
igrf_ned_nt = _env.igrf_ned_nt
igrf_eci_nt = _env.igrf_eci_nt
look_angles = _env.look_angles
elevation_deg = _env.elevation_deg
c_itrf_eci = _env.c_itrf_eci
density_kg_m3 = _env.density_kg_m3

#: Most epochs ``epochs_between`` builds (a year at 3 s).
MAX_EPOCHS = 10_000_000


def epochs_between(start, stop_s: float, step_s: float) -> list:
    """Epochs from ``start`` every ``step_s`` seconds up to ``stop_s`` seconds
    later (inclusive when it falls on the grid), for the vectorised functions."""
    if not (step_s > 0 and np.isfinite(step_s)):
        raise ValueError(f"step_s: must be positive, found {step_s}")
    if not (stop_s >= 0 and np.isfinite(stop_s)):
        raise ValueError(f"stop_s: must be non-negative, found {stop_s}")
    count = math.floor(stop_s / step_s + 1e-9) + 1
    if count > MAX_EPOCHS:
        raise ValueError(f"stop_s / step_s: {count} epochs is more than {MAX_EPOCHS} (each is a Python object: take a longer step or a shorter span)")
    e0 = start if isinstance(start, Epoch) else Epoch(start)
    return [e0 + float(s) for s in np.arange(0.0, stop_s + 1e-9, step_s)]


__all__ = [
    "Epoch",
    "c_itrf_eci",
    "density_kg_m3",
    "elevation_deg",
    "epochs_between",
    "igrf_eci_nt",
    "igrf_ned_nt",
    "illumination",
    "look_angles",
    "moon_position_eci_km",
    "sun_position_eci_km",
]
