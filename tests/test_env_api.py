"""Python API of heliotrope.env and heliotrope.orbit: the contract names,
vectorised forms, and clear ValueErrors naming the argument."""

import math

import numpy as np
import pytest

from heliotrope import env, orbit

EPOCH = "2025-03-20T00:00:00"


def test_epoch_class():
    e = env.Epoch(EPOCH)
    assert str(e) == "2025-03-20T00:00:00 UTC"
    assert env.Epoch("2025-03-20T00:00:00Z") == e
    later = e + 90.5
    assert later - e == pytest.approx(90.5)
    assert (later - 90.5) == e and later > e
    assert e.tt_centuries() == pytest.approx((e.jd_utc() + 69.184 / 86400 - 2451545.0) / 36525.0, abs=1e-12)
    assert len(env.epochs_between(e, 60.0, 10.0)) == 7
    with pytest.raises(ValueError, match="epoch"):
        env.Epoch("not a date")


def test_sun_accepts_strings_epochs_and_sequences():
    r = env.sun_position_eci_km(EPOCH)
    assert r.shape == (3,)
    assert np.linalg.norm(r) == pytest.approx(1.489e8, rel=2e-3)
    assert np.allclose(env.sun_position_eci_km(env.Epoch(EPOCH)), r)
    many = env.sun_position_eci_km([EPOCH, env.Epoch(EPOCH) + 86400.0])
    assert many.shape == (2, 3) and np.allclose(many[0], r)
    assert env.moon_position_eci_km(EPOCH).shape == (3,)
    with pytest.raises(ValueError, match="epoch"):
        env.sun_position_eci_km(12.0)
    with pytest.raises(ValueError, match=r"epoch\[1\]"):
        env.sun_position_eci_km([EPOCH, "garbage"])


def test_illumination_range_and_models():
    sun = env.sun_position_eci_km(EPOCH)
    u = sun / np.linalg.norm(sun)
    assert env.illumination(7000.0 * u, sun) == 1.0
    assert env.illumination(-7000.0 * u, sun) == 0.0
    assert env.illumination(-7000.0 * u, sun, model="cylindrical") == 0.0
    side = np.cross(u, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    # Along an arc through the terminator every value lies in [0, 1], with some in between.
    angles = np.linspace(math.pi - 1.3, math.pi - 1.0, 400)
    pts = 6903.0 * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * side)
    f = env.illumination(pts, sun)
    assert f.shape == (400,) and f.min() == 0.0 and f.max() == 1.0 and ((f > 0) & (f < 1)).any()
    with pytest.raises(ValueError, match="model"):
        env.illumination(pts[0], sun, model="flat")
    with pytest.raises(ValueError, match="r_sat_eci_km"):
        env.illumination([1.0, 0.0, 0.0], sun)
    with pytest.raises(ValueError, match="r_sun_eci_km"):
        env.illumination(pts[0], [1.0, 2.0])


def test_igrf_ned_scalars_arrays_and_dipole():
    n, e, d = env.igrf_ned_nt(EPOCH, 45.0, 10.0, 525.0)
    assert all(isinstance(x, float) for x in (n, e, d))
    assert 15_000 < math.sqrt(n * n + e * e + d * d) < 60_000
    arr = env.igrf_ned_nt(EPOCH, [45.0, -30.0], [10.0, 100.0], 525.0)
    assert arr[0].shape == (2,) and arr[0][0] == pytest.approx(n)
    dn, de, dd = env.igrf_ned_nt(EPOCH, 45.0, 10.0, 525.0, dipole=True)
    assert abs(dd - d) < 0.3 * abs(d)  # the dipole is the bulk of the field
    b_eci = env.igrf_eci_nt(EPOCH, [7000.0, 0.0, 0.0])
    assert b_eci.shape == (3,) and 10_000 < np.linalg.norm(b_eci) < 60_000
    with pytest.raises(ValueError, match="lat_deg"):
        env.igrf_ned_nt(EPOCH, 95.0, 0.0, 500.0)
    with pytest.raises(ValueError, match="epoch"):
        env.igrf_ned_nt("2035-01-01T00:00:00", 0.0, 0.0, 500.0)
    with pytest.raises(ValueError, match="lat_deg: expected 1 or 3 values"):
        env.igrf_ned_nt(EPOCH, [1.0, 2.0], [1.0, 2.0, 3.0], 500.0)
    # Inside the Earth the expansion diverges (1e28 nT at 100 km): refused, the surface itself is not.
    with pytest.raises(ValueError, match="r_eci_km: radius 100.0 km is inside the Earth"):
        env.igrf_eci_nt(EPOCH, [100.0, 0.0, 0.0])
    assert 10_000 < np.linalg.norm(env.igrf_eci_nt(EPOCH, [0.0, 0.0, 6357.0])) < 70_000


def test_epochs_between_bounds_its_count():
    assert len(env.epochs_between(EPOCH, 10.0, 1.0)) == 11
    with pytest.raises(ValueError, match="stop_s / step_s: .* epochs is more than 10000000"):
        env.epochs_between(EPOCH, 1e12, 1e-3)


def test_elevation_of_a_point_straight_above_the_target():
    c = env.c_itrf_eci(EPOCH)
    lat, lon = math.radians(40.0), math.radians(-3.0)
    a, f = 6378.137, 1 / 298.257223563
    e2 = f * (2 - f)
    nrad = a / math.sqrt(1 - e2 * math.sin(lat) ** 2)
    h = 525.0
    r_itrf = [(nrad + h) * math.cos(lat) * math.cos(lon), (nrad + h) * math.cos(lat) * math.sin(lon), (nrad * (1 - e2) + h) * math.sin(lat)]
    r_eci = c.T @ np.array(r_itrf)
    assert env.elevation_deg(EPOCH, r_eci, 40.0, -3.0, 0.0) == pytest.approx(90.0, abs=1e-6)
    el, az, rng = env.look_angles(EPOCH, r_eci, 40.0, -3.0, 0.0)
    assert rng == pytest.approx(525.0, abs=1e-6)
    els = env.elevation_deg([EPOCH, EPOCH], np.array([r_eci, r_eci]), 40.0, -3.0, 0.0)
    assert els.shape == (2,)
    with pytest.raises(ValueError, match="dut1_s"):
        env.elevation_deg(EPOCH, r_eci, 40.0, -3.0, 0.0, dut1_s=5.0)


def test_density():
    assert env.density_kg_m3(525.0) == pytest.approx(4.709e-13, rel=1e-3)
    assert env.density_kg_m3([0.0, 500.0]).shape == (2,)
    with pytest.raises(ValueError, match="alt_km"):
        env.density_kg_m3(-1.0)


def test_sso_design_and_tle():
    assert orbit.sso_inclination_deg(525.0) == pytest.approx(97.497, abs=1e-3)
    l1, l2 = orbit.sso_tle(525.0, 15.0, EPOCH)
    assert len(l1) == len(l2) == 69 and l1.startswith("1 ") and l2.startswith("2 ")
    tle = orbit.Tle(l1, l2)
    assert tle.epoch == env.Epoch(EPOCH)
    assert float(l2[8:16]) == pytest.approx(97.497, abs=1e-3)
    # RAAN = Sun RA + 45 deg at 15:00.
    assert float(l2[17:25]) == pytest.approx(orbit.sso_raan_deg(15.0, EPOCH), abs=1e-4)
    with pytest.raises(ValueError, match="alt_km"):
        orbit.sso_inclination_deg(10.0)
    with pytest.raises(ValueError, match="ltan_h"):
        orbit.sso_tle(525.0, 25.0, EPOCH)


def test_tle_and_j2_state_shapes_and_agreement():
    tle = orbit.sso_orbit(525.0, 15.0, EPOCH)
    r, v = tle.state_teme(0.0)
    assert r.shape == v.shape == (3,)
    assert 6890 < np.linalg.norm(r) < 6920 and 7.5 < np.linalg.norm(v) < 7.7
    rs, vs = tle.state_eci(np.arange(0.0, 90.0, 10.0))
    assert rs.shape == vs.shape == (9, 3)
    j2 = orbit.J2Orbit(EPOCH, rs[0], vs[0])
    rj, vj = j2.state_eci(np.arange(0.0, 90.0, 10.0))
    assert rj.shape == (9, 3) and np.allclose(rj[0], rs[0])
    # SGP4 (mean elements, with drag off) and J2 from the same osculating state stay within ~20 km over an orbit.
    assert np.max(np.linalg.norm(rj - rs, axis=1)) < 20.0
    with pytest.raises(ValueError, match="tle"):
        orbit.Tle("1 bad", "2 bad")
    with pytest.raises(ValueError, match="minutes"):
        tle.state_teme(float("nan"))
    with pytest.raises(ValueError, match="r_eci_km"):
        orbit.J2Orbit(EPOCH, [1.0, 0.0, 0.0], vs[0])


def test_eclipse_events_and_visibility_windows():
    tle = orbit.sso_orbit(525.0, 15.0, EPOCH)
    ev = tle.eclipse_events(86400.0)
    kinds = [k for k, _ in ev]
    assert kinds[:4] == ["penumbra_entry", "umbra_entry", "umbra_exit", "penumbra_exit"]
    assert 14 <= len(ev) // 4 <= 16  # one eclipse per 95-min orbit
    windows = tle.visibility_windows(45.0, 10.0, 0.0, 86400.0, mask_deg=10.0)
    assert windows and all(0 <= a < b <= 86400.0 and b - a < 900.0 for a, b in windows)
    with pytest.raises(ValueError, match="step_s"):
        tle.eclipse_events(100.0, step_s=0.0)
