"""Reference look angles of the mission satellite from 5 Earth-fixed targets at
10 epochs each (skyfield wgs84 topos, geometric, no refraction, no polar
motion). Targets sit under the ground track at offsets 0-8 deg, so the set
includes a pass within 0.1 deg of the zenith. The satellite's GCRS position is
written too, so the Rust test evaluates the same geometry.
Run: .venv/bin/python validation/env/gen_targets.py
"""
import datetime as dt

import numpy as np
import skyfield
from skyfield.api import EarthSatellite, wgs84

from common import header, iso, timescale, tles, write

ts = timescale()
l1, l2 = tles()[1]
sat = EarthSatellite(l1, l2, ts=ts)
epoch0 = sat.epoch.utc_datetime().replace(microsecond=0)
rows = []
for k, (offset_deg, alt_m) in enumerate([(0.0, 0.0), (0.3, 120.0), (1.5, 2500.0), (4.0, 0.0), (8.0, 40.0)]):
    t_k = ts.from_datetime(epoch0 + dt.timedelta(seconds=1000 + 4000 * k))
    sub = wgs84.subpoint_of(sat.at(t_k))
    lat, lon = sub.latitude.degrees, sub.longitude.degrees + offset_deg
    site = wgs84.latlon(lat, lon, elevation_m=alt_m)
    for s in np.linspace(-240.0, 240.0, 11):
        d = epoch0 + dt.timedelta(seconds=1000 + 4000 * k + float(s))
        t = ts.from_datetime(d)
        el, az, rng = (sat - site).at(t).altaz()
        r = sat.at(t).position.km
        rows.append([iso(d), f"{float(t.dut1):.7f}", f"{lat:.12f}", f"{lon:.12f}", f"{alt_m:.3f}"] + [f"{x:.9f}" for x in r] + [f"{el.degrees:.9f}", f"{az.degrees:.9f}", f"{rng.km:.9f}"])
cols = ["epoch_utc", "dut1_s", "lat_deg", "lon_deg", "alt_m", "sat_x_km", "sat_y_km", "sat_z_km", "elevation_deg", "azimuth_deg", "range_km"]
write("targets_skyfield.csv", header("gen_targets.py", {"skyfield": skyfield.__version__}), cols, rows)
print("max elevation", max(float(r[-3]) for r in rows))
