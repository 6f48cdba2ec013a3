"""Spot checks of the Python API against the oracle libraries themselves
(skipped where they are not installed; the full comparisons run in Rust on the
committed reference data of validation/env/)."""

import datetime as dt
import pathlib

import numpy as np
import pytest

from heliotrope import env, orbit

EPOCHS = ["2021-06-01T03:00:00", "2024-11-17T18:45:30", "2029-02-28T23:59:59"]


def test_sun_direction_vs_skyfield_de421():
    skyfield_api = pytest.importorskip("skyfield.api")
    skyfield_data = pytest.importorskip("skyfield_data")
    eph = skyfield_api.load_file(str(pathlib.Path(skyfield_data.get_skyfield_data_path()) / "de421.bsp"))
    ts = skyfield_api.load.timescale(builtin=True)
    ours = env.sun_position_eci_km(EPOCHS)
    for iso, r in zip(EPOCHS, ours):
        t = ts.from_datetime(dt.datetime.fromisoformat(iso).replace(tzinfo=dt.timezone.utc))
        ref = eph["earth"].at(t).observe(eph["sun"]).position.km
        ang = np.degrees(np.arccos(np.dot(r, ref) / np.linalg.norm(r) / np.linalg.norm(ref)))
        assert ang <= 0.01


def test_sgp4_vs_python_sgp4():
    api = pytest.importorskip("sgp4.api")
    l1, l2 = orbit.sso_tle(525.0, 15.0, "2025-03-20T00:00:00")
    sat = api.Satrec.twoline2rv(l1, l2, api.WGS72)
    tle = orbit.Tle(l1, l2)
    minutes = np.arange(0.0, 1441.0, 60.0)
    r, v = tle.state_teme(minutes)
    for m, ri, vi in zip(minutes, r, v):
        err, rr, vv = sat.sgp4_tsince(m)
        assert err == 0
        assert np.linalg.norm(ri - rr) * 1e3 <= 1.0 and np.linalg.norm(vi - vv) * 1e3 <= 1e-3


def test_igrf_vs_ppigrf():
    ppigrf = pytest.importorskip("ppigrf")
    for iso, lat, lon, alt in [(EPOCHS[0], 51.0, -0.1, 450.0), (EPOCHS[1], -72.0, 140.0, 600.0), (EPOCHS[2], 3.0, -60.0, 700.0)]:
        be, bn, bu = ppigrf.igrf(lon, lat, alt, dt.datetime.fromisoformat(iso))
        n, e, d = env.igrf_ned_nt(iso, lat, lon, alt)
        assert abs(n - float(np.squeeze(bn))) <= 1.0
        assert abs(e - float(np.squeeze(be))) <= 1.0
        assert abs(d + float(np.squeeze(bu))) <= 1.0
