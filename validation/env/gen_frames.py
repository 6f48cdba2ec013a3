"""Reference GCRS->ITRS and GCRS->TEME rotations from skyfield at 30 epochs.

skyfield: IAU 2006 precession, full IAU 2000A nutation, ERA-based GAST; UT1
from its bundled IERS table (written as dut1_s so the Rust side uses the same
UT1); no polar motion (none loaded), matching heliotrope's default.
Run: .venv/bin/python validation/env/gen_frames.py
"""
import numpy as np
import skyfield
from skyfield.framelib import itrs
from skyfield.sgp4lib import TEME

from common import SEED, header, iso, random_epochs, timescale, write

ts = timescale()
rng = np.random.default_rng(SEED + 1)
rows = []
for d in random_epochs(30, rng):
    t = ts.from_datetime(d)
    m_itrs = itrs.rotation_at(t)
    m_teme = TEME.rotation_at(t)
    rows.append([iso(d), f"{float(t.dut1):.7f}"] + [f"{x:.17e}" for x in (*m_itrs.ravel(), *m_teme.ravel())])
cols = ["epoch_utc", "dut1_s"] + [f"itrs_{i}{j}" for i in range(3) for j in range(3)] + [f"teme_{i}{j}" for i in range(3) for j in range(3)]
write("frames_skyfield.csv", header("gen_frames.py", {"skyfield": skyfield.__version__}), cols, rows)
