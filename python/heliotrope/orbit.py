"""Orbits: SGP4 from two-line elements, two-body + J2 propagation, and
circular Sun-synchronous orbit design. GCRF ("eci") and TEME, km and km/s.

- ``Tle(line1, line2)``: SGP4 in AFSPC mode with WGS-72 constants;
  ``.state_teme(minutes)`` and ``.state_eci(minutes, dut1_s=0)`` -> (r_km, v_km_s),
  ``minutes`` a number or an array (then arrays of shape (N, 3));
  ``.eclipse_events(duration_s)``; ``.visibility_windows(lat_deg, lon_deg, alt_km,
  duration_s, mask_deg=0)``; ``.epoch``.
- ``J2Orbit(epoch, r_eci_km, v_eci_km_s)``: ``.state_eci(minutes)`` likewise.
- ``sso_inclination_deg(alt_km)``, ``sso_raan_deg(ltan_h, epoch)``,
  ``sso_tle(alt_km, ltan_h, epoch)`` -> (line1, line2).
"""

from __future__ import annotations

from heliotrope._native import orbit as _orbit

Tle = _orbit.Tle
J2Orbit = _orbit.J2Orbit
sso_inclination_deg = _orbit.sso_inclination_deg
sso_raan_deg = _orbit.sso_raan_deg
sso_tle = _orbit.sso_tle


def sso_orbit(alt_km: float, ltan_h: float, epoch) -> Tle:
    """The :class:`Tle` of :func:`sso_tle`, ready to propagate."""
    return Tle(*sso_tle(alt_km, ltan_h, epoch))


__all__ = ["J2Orbit", "Tle", "sso_inclination_deg", "sso_orbit", "sso_raan_deg", "sso_tle"]
