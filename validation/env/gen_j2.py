"""Reference two-body + J2 trajectory: scipy's DOP853 at rtol 1e-13 (an
independent integrator and force-model implementation), 24 h, hourly states.

Initial state: skyfield's GCRS state of the mission TLE at its epoch. J2 axis:
the true pole of date at the epoch from skyfield (third row of t.M), which is
what heliotrope's J2Orbit uses. Constants as heliotrope: mu = 3.986004418e14,
J2 = 1.08262668e-3, R = 6378137 m. The integration is repeated at rtol 1e-12;
the difference (printed, and in the README) bounds the reference's own error.
Run: .venv/bin/python validation/env/gen_j2.py
"""
import numpy as np
import scipy
import skyfield
from scipy.integrate import solve_ivp
from skyfield.api import EarthSatellite

from common import header, iso, timescale, tles, write

MU, J2, RE = 3.986004418e14, 1.08262668e-3, 6378137.0
ts = timescale()
l1, l2 = tles()[1]
sat = EarthSatellite(l1, l2, ts=ts)
t0 = sat.epoch
g = sat.at(t0)
y0 = np.concatenate([g.position.m, g.velocity.m_per_s])
pole = t0.M[2]


def rhs(_t, y):
    r = y[:3]
    r2 = r @ r
    rn = np.sqrt(r2)
    z = r @ pole
    k = 1.5 * J2 * MU * RE**2 / (r2 * r2 * rn)
    a = -MU / (r2 * rn) * r - k * ((1.0 - 5.0 * z * z / r2) * r + 2.0 * z * pole)
    return np.concatenate([y[3:], a])


times = np.arange(0.0, 86400.0 + 1.0, 3600.0)
fine = solve_ivp(rhs, (0.0, times[-1]), y0, method="DOP853", t_eval=times, rtol=1e-13, atol=1e-9)
coarse = solve_ivp(rhs, (0.0, times[-1]), y0, method="DOP853", t_eval=times, rtol=1e-12, atol=1e-8)
print("self-check: rtol 1e-13 vs 1e-12 differ by", np.abs(fine.y[:3] - coarse.y[:3]).max(), "m")
rows = [[iso(t0.utc_datetime()), f"{t:.1f}"] + [f"{x:.6f}" for x in fine.y[:, i]] + [f"{x:.17f}" for x in pole] for i, t in enumerate(times)]
cols = ["epoch_utc", "dt_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "pole_x", "pole_y", "pole_z"]
write("j2_scipy.csv", header("gen_j2.py", {"scipy": scipy.__version__, "skyfield": skyfield.__version__}), cols, rows)
