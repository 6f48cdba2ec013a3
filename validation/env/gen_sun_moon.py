"""Reference Sun and Moon positions (GCRS, km) from skyfield + DE421.

Astrometric positions (light time, no aberration or deflection), which is what
the analytic models give (geometric direction; the Sun moves ~0.002 arcsec in
its light time relative to the barycentre, far below the tolerance).
Run: .venv/bin/python validation/env/gen_sun_moon.py
"""
import numpy as np
import skyfield
import jplephem

from common import SEED, ephemeris, header, iso, random_epochs, timescale, write

eph = ephemeris()
ts = timescale()
rng = np.random.default_rng(SEED)
epochs = random_epochs(40, rng)
rows = []
earth, sun, moon = eph["earth"], eph["sun"], eph["moon"]
for d in epochs:
    t = ts.from_datetime(d)
    s = earth.at(t).observe(sun).position.km
    m = earth.at(t).observe(moon).position.km
    rows.append([iso(d)] + [f"{x:.6f}" for x in (*s, *m)])
head = header("gen_sun_moon.py", {"skyfield": skyfield.__version__, "jplephem": jplephem.__version__, "ephemeris": "DE421 (skyfield-data)"})
write("sun_moon_de421.csv", head, ["epoch_utc", "sun_x_km", "sun_y_km", "sun_z_km", "moon_x_km", "moon_y_km", "moon_z_km"], rows)

# A dense Sun table: every 61 h over 2020-2029 (1440 epochs), to bound the worst case.
import datetime as dt

t0 = dt.datetime(2020, 1, 1, tzinfo=dt.timezone.utc)
dense = [t0 + dt.timedelta(hours=61 * k) for k in range(1440)]
pos = earth.at(ts.from_datetimes(dense)).observe(sun).position.km.T
write("sun_de421_dense.csv", head, ["epoch_utc", "sun_x_km", "sun_y_km", "sun_z_km"], [[iso(d)] + [f"{x:.6f}" for x in p] for d, p in zip(dense, pos)])
