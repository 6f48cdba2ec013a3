"""Reference IGRF-14 field from ppigrf (degree 13, geodetic input, returns
East, North, Up in nT) at 40 random points, 400-700 km, 2020-2030.
Written as North, East, Down to match heliotrope's NED output.
Run: .venv/bin/python validation/env/gen_igrf.py
"""
import numpy as np
import pandas
import ppigrf

from common import SEED, header, iso, random_epochs, write

rng = np.random.default_rng(SEED + 2)
rows = []
for d in random_epochs(40, rng):
    lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0)))  # uniform on the sphere
    lon = rng.uniform(-180.0, 180.0)
    alt_km = rng.uniform(400.0, 700.0)
    be, bn, bu = ppigrf.igrf(lon, lat, alt_km, d.replace(tzinfo=None))
    rows.append([iso(d)] + [f"{x:.9f}" for x in (lat, lon, alt_km)] + [f"{float(np.squeeze(x)):.6f}" for x in (bn, be, -bu)])
head = header("gen_igrf.py", {"ppigrf": "2.1.0 (IGRF14.shc)", "pandas": pandas.__version__})
write("igrf_ppigrf.csv", head, ["epoch_utc", "lat_deg", "lon_deg", "alt_km", "north_nt", "east_nt", "down_nt"], rows)
