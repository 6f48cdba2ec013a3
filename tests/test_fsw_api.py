"""Python contract of heliotrope.fsw (issue 5): align_constrain and
sun_tracking_angle, config validation, and the flight software for unit use."""

from __future__ import annotations

import math

import numpy as np
import pytest

import heliotrope
import heliotrope.fsw as fsw


def dcm(q):
    e, eta = np.asarray(q[:3]), q[3]
    ex = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return (eta**2 - e @ e) * np.eye(3) + 2 * np.outer(e, e) - 2 * eta * ex


def angle(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.atan2(np.linalg.norm(np.cross(a, b)), a @ b)


def test_align_constrain_contract():
    rng = np.random.default_rng(1)
    for _ in range(200):
        los, sun = rng.normal(size=3) * 7e6, rng.normal(size=3)
        q = fsw.align_constrain([0, 0, 1], los, [0, 1, 0], sun)
        assert q.shape == (4,) and abs(np.linalg.norm(q) - 1) < 1e-14
        c = dcm(q)
        assert angle(c @ los, [0, 0, 1]) < 1e-12
        assert abs(angle(c @ sun, [0, 1, 0]) - abs(angle(los, sun) - math.pi / 2)) < 1e-12
    # Parallel targets still give the primary exactly.
    q = fsw.align_constrain([0, 0, 1], [1, 2, 3], [0, 1, 0], [2, 4, 6])
    assert angle(dcm(q) @ np.array([1, 2, 3]), [0, 0, 1]) < 1e-12
    with pytest.raises(ValueError):
        fsw.align_constrain([0, 0, 1], [1, 0, 0], [0, 0, 2], [0, 1, 0])
    with pytest.raises(ValueError):
        fsw.align_constrain([0, 0, 1], [1, 0], [0, 1, 0], [0, 1, 0])


def test_sun_tracking_angle_contract_and_printed_form_is_wrong():
    rng = np.random.default_rng(2)
    wrong = 0
    n = 2000
    for _ in range(n):
        s = rng.normal(size=3)
        th = rng.uniform(-8, 8)
        d = fsw.sun_tracking_angle(s, th)
        assert abs(d - th) <= math.pi + 1e-12
        normal = np.array([0, -math.sin(d), math.cos(d)])
        best = math.asin(abs(s[0]) / np.linalg.norm(s))
        assert abs(angle(normal, s) - best) < 1e-9
        p = fsw.sun_tracking_angle_printed_eq24(s, th)
        if abs(angle([0, -math.sin(p), math.cos(p)], s) - best) > 1e-6:
            wrong += 1
    assert abs(wrong / n - 0.5) < 0.05
    assert fsw.sun_tracking_angle([1, 0, 0], 0.3) == 0.3
    # A zero vector is no direction: refused by name, not held at theta_est_rad.
    for f in (fsw.sun_tracking_angle, fsw.sun_tracking_angle_printed_eq24):
        with pytest.raises(ValueError, match="sun_b: must be a non-zero vector"):
            f([0.0, 0.0, 0.0], 0.3)


def test_check_config_collects_every_problem_with_paths():
    fsw.check_config({"control": {"damping": 0.7}, "guidance": {"target": [{"lat_deg": 10, "lon_deg": 20}]}})
    with pytest.raises(heliotrope.ConfigError) as e:
        fsw.check_config({"cycle_hz": -1, "control": {"dampng": 0.7}, "guidance": {"slew_rate_max_deg_s": "fast", "target": [{"lat_deg": 95}]}, "articulation": {"mode": "wobble"}})
    paths = {p for p, _ in e.value.problems}
    assert {"fsw.cycle_hz", "fsw.control.dampng", "fsw.guidance.slew_rate_max_deg_s", "fsw.guidance.target[0].lon_deg", "fsw.guidance.target[0].lat_deg", "fsw.articulation.mode"} <= paths


def test_flight_software_cycle_from_python():
    sc = heliotrope.Spacecraft.reference()
    f = fsw.FlightSoftware(sc, {"guidance": {"target": [{"name": "toronto", "lat_deg": 43.7, "lon_deg": -79.4}]}})
    assert f.cycle_ns == 100_000_000
    r = np.array([6.903e6, 0.0, 0.0])
    v = np.array([0.0, -1000.0, 7530.0])
    q = np.array([0.0, 0.0, 0.0, 1.0])
    for k in range(20):
        out = f.step(k * f.cycle_ns, gyro_omega_b=[0, 0, 0], star_tracker_q_bi=q, gps_r_ecef_m=r, gps_v_ecef_m_s=v, encoder_rad=[0.0, 0.0], wheel_speed_rad_s=[0.0] * 4)
    assert out["mode"] == "slew" and out["nav_mode"] in ("startracker", "propagating")
    assert out["wheel_torque_nm"].shape == (4,) and np.all(np.isfinite(out["wheel_torque_nm"]))
    assert np.all(np.abs(out["wheel_torque_nm"]) <= 0.02 + 1e-15)
    assert out["slew_count"] == 1 and out["last_slew_duration_s"] > 0


def test_flight_software_refuses_time_that_does_not_advance_and_impossible_samples():
    f = fsw.FlightSoftware(heliotrope.Spacecraft.reference())
    c = f.cycle_ns
    f.step(c, gyro_omega_b=[0, 0, 0])
    for t in (c, 0):
        with pytest.raises(ValueError, match=f"t_ns: must be after the previous cycle's {c} ns, found {t} ns"):
            f.step(t, gyro_omega_b=[0, 0, 0])
    with pytest.raises(ValueError, match="star_tracker_t_ns: a sample's time cannot be after t_ns"):
        f.step(2 * c, star_tracker_q_bi=[0, 0, 0, 1.0], star_tracker_t_ns=3 * c)
    with pytest.raises(ValueError, match="gps_r_ecef_m: radius 0.1 km is inside the Earth"):
        f.step(2 * c, gps_r_ecef_m=[100.0, 0, 0], gps_v_ecef_m_s=[0, 0, 0])
    # A refused call leaves the flight software as it was: the next cycle goes on.
    out = f.step(2 * c, gyro_omega_b=[0, 0, 0])
    assert np.all(np.isfinite(out["wheel_torque_nm"]))
