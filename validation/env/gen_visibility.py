"""Reference visibility windows of the mission satellite above a 10 deg mask
from 3 ground sites over 24 h: skyfield's EarthSatellite.find_events (rise and
set events; satellite via skyfield's SGP4 and TEME->GCRS, sites via wgs84).
Run: .venv/bin/python validation/env/gen_visibility.py
"""
import skyfield
from skyfield.api import EarthSatellite, wgs84

from common import header, timescale, tles, write

MASK_DEG = 10.0
SITES = [("svalbard", 78.23, 15.39, 500.0), ("toulouse", 43.56, 1.48, 150.0), ("hartebeesthoek", -25.89, 27.69, 1400.0)]
ts = timescale()
l1, l2 = tles()[1]
sat = EarthSatellite(l1, l2, ts=ts)
t0 = sat.epoch
t1 = ts.tt_jd(t0.tt + 1.0)
rows = []
for name, lat, lon, alt in SITES:
    times, kinds = sat.find_events(wgs84.latlon(lat, lon, elevation_m=alt), t0, t1, altitude_degrees=MASK_DEG)
    rise = None
    for t, k in zip(times, kinds):
        s = (t.tt - t0.tt) * 86400.0
        if k == 0:
            rise = s
        elif k == 2 and rise is not None:
            rows.append([name, f"{lat}", f"{lon}", f"{alt}", f"{MASK_DEG}", f"{rise:.3f}", f"{s:.3f}"])
            rise = None
write("visibility_skyfield.csv", header("gen_visibility.py", {"skyfield": skyfield.__version__}), ["site", "lat_deg", "lon_deg", "alt_m", "mask_deg", "rise_s", "set_s"], rows)
