"""Reference eclipse entry/exit times over 24 h of the mission orbit (525 km
SSO, LTAN 15:00, tle_inputs.txt), from skyfield geometry: the satellite's GCRS
position from skyfield's SGP4/TEME->GCRS chain, the Sun from DE421
(astrometric), and the conical shadow (Sun radius 696 000 km, spherical Earth
6378.137 km) written here independently with numpy; crossings by brentq.
Run: .venv/bin/python validation/env/gen_eclipse.py
"""
import numpy as np
import scipy
import skyfield
from scipy.optimize import brentq
from skyfield.api import EarthSatellite

from common import ephemeris, header, timescale, tles, write

R_SUN, R_EARTH = 696000.0, 6378.137
eph, ts = ephemeris(), timescale()
l1, l2 = tles()[1]
sat = EarthSatellite(l1, l2, ts=ts)
earth, sun = eph["earth"], eph["sun"]
jd0 = sat.epoch.tt


def boundaries(seconds):
    t = ts.tt_jd(jd0 + np.atleast_1d(seconds) / 86400.0)
    r = sat.at(t).position.km
    s = earth.at(t).observe(sun).position.km
    to_sun = s - r
    d_sun, d_earth = np.linalg.norm(to_sun, axis=0), np.linalg.norm(r, axis=0)
    a = np.arcsin(R_SUN / d_sun)
    b = np.arcsin(R_EARTH / d_earth)
    c = np.arccos(np.clip(-(r * to_sun).sum(axis=0) / (d_sun * d_earth), -1.0, 1.0))
    return np.array([c - (a + b), c - (b - a)])  # penumbra, umbra; negative inside


grid = np.arange(0.0, 86400.0 + 1e-9, 5.0)
g = boundaries(grid)
rows = []
events = []
for k, name in enumerate(["penumbra", "umbra"]):
    for i in np.nonzero(np.sign(g[k, :-1]) != np.sign(g[k, 1:]))[0]:
        t = brentq(lambda x: boundaries(x)[k, 0], grid[i], grid[i + 1], xtol=1e-6)
        kind = ("entry" if g[k, i + 1] < 0 else "exit")
        events.append((t, f"{name}_{kind}"))
events.sort()
for t, kind in events:
    rows.append([kind, f"{t:.6f}"])
# Time in umbra: each entry to the next exit (or the end of the day).
umbra_s, entered = 0.0, None
for t, kind in events:
    if kind == "umbra_entry":
        entered = t
    elif kind == "umbra_exit" and entered is not None:
        umbra_s, entered = umbra_s + t - entered, None
if entered is not None:
    umbra_s += 86400.0 - entered
print(f"umbra fraction of the day: {umbra_s / 86400.0:.6f}")
write("eclipse_skyfield.csv", header("gen_eclipse.py", {"skyfield": skyfield.__version__, "scipy": scipy.__version__, "ephemeris": "DE421"}), ["kind", "t_s"], rows)
