"""Reference SGP4 states (TEME, km, km/s) from the Python `sgp4` package in
AFSPC mode with WGS-72 (the pure-Python implementation, opsmode 'a'), every
minute for 24 h, plus skyfield's GCRS position of the same satellite.
Run: .venv/bin/python validation/env/gen_sgp4.py
"""
import numpy as np
import sgp4
import skyfield
from sgp4.earth_gravity import wgs72
from sgp4.io import twoline2rv
from sgp4.propagation import sgp4 as propagate
from skyfield.api import EarthSatellite

from common import header, timescale, tles, write

ts = timescale()
rows = []
for k, (l1, l2) in enumerate(tles()):
    sat = twoline2rv(l1, l2, wgs72, opsmode="a")
    es = EarthSatellite(l1, l2, ts=ts)
    for minute in range(0, 1441, 5 if k else 1):
        r, v = propagate(sat, float(minute))
        t = ts.tt_jd(es.epoch.tt + minute / 1440.0)
        g = es.at(t)
        rows.append([str(k), str(minute)] + [f"{x:.9f}" for x in (*r, *v, *g.position.km, *g.velocity.km_per_s)] + [f"{float(t.dut1):.7f}"])
cols = ["tle", "minutes", "teme_x_km", "teme_y_km", "teme_z_km", "teme_vx_km_s", "teme_vy_km_s", "teme_vz_km_s", "gcrs_x_km", "gcrs_y_km", "gcrs_z_km", "gcrs_vx_km_s", "gcrs_vy_km_s", "gcrs_vz_km_s", "dut1_s"]
write("sgp4_reference.csv", header("gen_sgp4.py", {"sgp4": sgp4.__version__, "skyfield": skyfield.__version__}), cols, rows)
