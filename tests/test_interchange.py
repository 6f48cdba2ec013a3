"""CCSDS OEM/AEM and CZML of a real run, read back by independent readers.

Readers: ``oem`` (OEM 2.0 KVN, with its own Lagrange interpolation),
``ccsds-ndm`` (OEM and AEM KVN into the CCSDS XML schema's data classes) and
``czml3`` (CZML packets as pydantic models). Geometry is checked with astropy
(IAU 2006/2000A GCRS -> ITRS, WGS-84 geodetic) and scipy's rotations, not with
heliotrope's own frames. astropy is told UT1 = UTC, as the sample mission
assumes (``dut1_s = 0``); polar motion, which heliotrope leaves out, stays in:
0.3" moves a point by 10 m, the largest part of every tolerance below.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from heliotrope import env, interchange, mission

astropy_units = pytest.importorskip("astropy.units")
from astropy.coordinates import GCRS, ITRS, CartesianRepresentation, EarthLocation  # noqa: E402
from astropy.time import Time  # noqa: E402
from astropy.utils import iers  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

iers.conf.auto_download = False   # the bundled astropy-iers-data tables; no network
u = astropy_units

CASE = "sun_track"
HOURS = 0.5


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    scenario = mission.default_scenario()
    r = mission.run(scenario, hours=HOURS, case=CASE)
    out = tmp_path_factory.mktemp("interchange")
    paths = interchange.write_case_files(out, {CASE: r.telemetry}, scenario, r.targets)
    return scenario, r.telemetry, r.targets, {p.suffix: p for p in paths}


@pytest.fixture(scope="module")
def aem_quaternions(run):
    """The AEM's [Q1, Q2, Q3, QC] rows as ccsds-ndm reads them, and its metadata."""
    from ccsds_ndm.ndm_io import NdmIo

    seg = NdmIo().from_path(run[3][".aem"]).body.segment[0]
    q = np.array([[a.quaternion_state.quaternion.q1, a.quaternion_state.quaternion.q2,
                   a.quaternion_state.quaternion.q3, a.quaternion_state.quaternion.qc] for a in seg.data.attitude_state])
    return q, seg.metadata


def _times(scenario, t_s):
    t = Time(interchange.epoch_utc(scenario), scale="utc") + np.asarray(t_s) * u.s
    t.delta_ut1_utc = np.zeros(t.shape)
    return t


def _r_gcrf_km(df):
    return df[["r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m"]].to_numpy() / 1000.0


def _rows_at(df, t_s):
    return np.searchsorted(df["t_s"].to_numpy(), np.round(np.asarray(t_s, dtype=float), 6))


def _payload_i_from_telemetry(df, axis_b):
    """C_BI^T p_b with C_BI = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x (docs/DESIGN convention), per row."""
    q = df[["q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta"]].to_numpy()
    e, eta = q[:, :3], q[:, 3]
    ex = np.zeros((len(q), 3, 3))
    ex[:, 0, 1], ex[:, 0, 2], ex[:, 1, 2] = -e[:, 2], e[:, 1], -e[:, 0]
    ex = ex - ex.transpose(0, 2, 1)
    c_bi = ((eta**2 - np.sum(e * e, 1))[:, None, None] * np.eye(3) + 2 * e[:, :, None] * e[:, None, :]
            - 2 * eta[:, None, None] * ex)
    return np.einsum("nji,j->ni", c_bi, axis_b)


def _angle_deg(a, b):
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, -1)))


# --------------------------------------------------------------------------- OEM


def test_oem_reads_back_with_the_oem_package(run):
    from oem import OrbitEphemerisMessage

    scenario, df, _, paths = run
    msg = OrbitEphemerisMessage.open(paths[".oem"])
    assert msg.version == "2.0"
    states = list(msg.states)
    assert {s.frame for s in states} == {"GCRF"} and {s.center for s in states} == {"EARTH"}
    t_rel = np.array([(Time(s.epoch) - Time(states[0].epoch)).sec for s in states])
    assert t_rel[0] == 0 and t_rel[-1] == pytest.approx(HOURS * 3600.0)
    assert np.allclose(np.diff(t_rel), 10.0)                       # the 10 s grid
    rows = _rows_at(df, t_rel)
    r_oem = np.array([s.position for s in states])
    r_true = _r_gcrf_km(df)[rows]
    # Radius and position of the truth orbit, to the file's 1 mm rounding.
    assert np.max(np.abs(np.linalg.norm(r_oem, axis=1) - np.linalg.norm(r_true, axis=1))) < 2e-6
    assert np.max(np.abs(r_oem - r_true)) < 2e-6
    v_true = df[["v_gcrf_x_m_s", "v_gcrf_y_m_s", "v_gcrf_z_m_s"]].to_numpy()[rows] / 1000.0
    assert np.max(np.abs(np.array([s.velocity for s in states]) - v_true)) < 2e-9
    # The reader's own Lagrange interpolation between the 10 s samples: off-grid
    # telemetry seconds within 5 cm (degree 7 over 80 s of a 95 min orbit).
    off = np.arange(3.0, HOURS * 3600.0 - 10.0, 37.0)
    r_i = np.array([msg(Time(states[0].epoch) + s * u.s).position for s in off])
    assert np.max(np.linalg.norm(r_i - _r_gcrf_km(df)[_rows_at(df, off)], axis=1)) < 5e-5


def test_oem_ground_track_matches_the_telemetry(run):
    """OEM positions through astropy's GCRS -> ITRS and WGS-84: the run's lat/lon within 0.001 deg (110 m)."""
    from oem import OrbitEphemerisMessage

    scenario, df, _, paths = run
    states = list(OrbitEphemerisMessage.open(paths[".oem"]).states)
    t_rel = np.array([(Time(s.epoch) - Time(states[0].epoch)).sec for s in states])
    obstime = _times(scenario, t_rel)
    r = np.array([s.position for s in states]).T * u.km
    itrs = GCRS(CartesianRepresentation(r), obstime=obstime).transform_to(ITRS(obstime=obstime))
    geo = EarthLocation.from_geocentric(*itrs.cartesian.xyz)
    rows = _rows_at(df, t_rel)
    dlat = geo.lat.deg - df["lat_deg"].to_numpy()[rows]
    dlon = (geo.lon.deg - df["lon_deg"].to_numpy()[rows] + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(dlat)) < 1e-3 and np.max(np.abs(dlon)) < 1e-3
    assert np.allclose(geo.height.to(u.km).value, 525.0, atol=30.0)   # the sample mission's altitude


def test_oem_and_aem_read_back_with_ccsds_ndm(run, aem_quaternions):
    from ccsds_ndm.ndm_io import NdmIo

    _, df, _, paths = run
    oem = NdmIo().from_path(paths[".oem"])
    seg = oem.body.segment[0]
    assert (seg.metadata.ref_frame.value if hasattr(seg.metadata.ref_frame, "value") else seg.metadata.ref_frame) == "GCRF"
    sv = seg.data.state_vector
    assert len(sv) == HOURS * 360 + 1
    assert sv[5].x.value == pytest.approx(df["r_gcrf_x_m"].iloc[50] / 1000.0, abs=1e-6)

    q, meta = aem_quaternions
    assert meta.ref_frame_a == "ICRF" and meta.ref_frame_b == "SC_BODY_1"
    assert meta.attitude_dir.value == "A2B" and meta.quaternion_type.value == "LAST"
    assert meta.attitude_type.value == "QUATERNION"
    assert len(q) == len(df)                                       # 1 Hz telemetry, one row each
    q_tel = df[["q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta"]].to_numpy()
    assert np.allclose(np.abs(np.sum(q * q_tel, axis=1)), 1.0, atol=1e-10)   # same rotations (sign free)
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)                          # continuous for interpolation


def test_aem_quaternion_reproduces_the_payload_axis_and_the_pointing_error(run, aem_quaternions):
    """AEM (A2B, scalar last) read as a rotation by scipy: the payload axis in ICRF equals the
    telemetry's q_bi under heliotrope's C_BI, and its angle to the line of sight of the tracked
    target (site by astropy, spacecraft from the OEM) is the run's pointing error within 0.002 deg."""
    from oem import OrbitEphemerisMessage

    scenario, df, targets, paths = run
    q = aem_quaternions[0]
    axis_b = interchange.payload_axis_b(scenario)                  # the true line of sight, [hw.payload]
    mis = np.asarray(scenario["hw"]["payload"]["misalignment_rad"])       # the sample mission's 25 arcsec
    assert np.degrees(np.arccos(axis_b[2])) == pytest.approx(np.degrees(np.linalg.norm(mis)), rel=1e-6)
    # A2B quaternion = frame rotation ICRF -> body, so the body axis in ICRF is its active rotation.
    payload_i = Rotation.from_quat(q).apply(axis_b)
    # The AEM prints each component to 1e-10 (%.10f): |dq| <= 2 x 0.5e-10 over four components, a
    # rotation of at most 2 |dq| = 2e-10 rad = 1.15e-8 deg (1e-8 held only for some trajectories).
    assert np.max(_angle_deg(payload_i, _payload_i_from_telemetry(df, axis_b))) < 1.2e-8

    ops = np.flatnonzero(df["payload_op"].to_numpy())
    assert ops.size > 300                                          # ~15 min of payload operations
    k = ops[:: max(1, ops.size // 60)]
    t_s = df["t_s"].to_numpy()[k]
    msg = OrbitEphemerisMessage.open(paths[".oem"])
    t0 = Time(next(iter(msg.states)).epoch)
    r_sc = np.array([msg(t0 + s * u.s).position for s in t_s])   # OEM, interpolated to the sample
    obstime = _times(scenario, t_s)
    tgt = targets.set_index("target_id").loc[df["target_id"].to_numpy()[k]]
    site = EarthLocation.from_geodetic(tgt["lon_deg"].to_numpy() * u.deg, tgt["lat_deg"].to_numpy() * u.deg,
                                       tgt["alt_km"].to_numpy() * u.km)
    site_i = site.get_itrs(obstime=obstime).transform_to(GCRS(obstime=obstime)).cartesian.xyz.to(u.km).value.T
    pe = _angle_deg(payload_i[k], site_i - r_sc)
    assert np.max(np.abs(pe - df["pointing_error_deg"].to_numpy()[k])) < 2e-3


# --------------------------------------------------------------------------- CZML


def test_czml_validates_and_round_trips_with_czml3(run):
    from czml3 import Document, Packet

    _, df, targets, paths = run
    packets = json.loads(paths[".czml"].read_text())
    doc = Document(packets=[Packet.model_validate(p) for p in packets])
    back = json.loads(doc.dumps())
    assert back[0]["id"] == "document" and len(back) == 2 + len(targets)
    sc = next(p for p in back if p["id"] == f"spacecraft/{CASE}")
    orig = next(p for p in packets if p["id"] == f"spacecraft/{CASE}")
    assert sc["position"]["referenceFrame"] == "FIXED"
    assert np.allclose(sc["position"]["cartesian"], orig["position"]["cartesian"])
    assert np.allclose(sc["orientation"]["unitQuaternion"], orig["orientation"]["unitQuaternion"])
    assert len(sc["orientation"]["unitQuaternion"]) == 5 * (HOURS * 720 + 1)      # every 5 s


def test_czml_position_and_orientation_in_earth_fixed_axes(run):
    """CZML's position (ITRF) against astropy's ITRS of the true orbit, within 30 m; its orientation,
    applied as Cesium does (Matrix3.fromQuaternion = scipy's active rotation), takes the body +Z axis
    to its ITRF direction (telemetry attitude, heliotrope's full C_ITRF,GCRF) within 1 arcsec."""
    scenario, df, _, paths = run
    sc = next(p for p in json.loads(paths[".czml"].read_text()) if p["id"] == f"spacecraft/{CASE}")
    pos = np.array(sc["position"]["cartesian"]).reshape(-1, 4)
    rows = _rows_at(df, pos[:, 0])
    obstime = _times(scenario, pos[:, 0])
    r = _r_gcrf_km(df)[rows].T * u.km
    itrs = GCRS(CartesianRepresentation(r), obstime=obstime).transform_to(ITRS(obstime=obstime))
    assert np.max(np.linalg.norm(pos[:, 1:] - itrs.cartesian.xyz.to(u.m).value.T, axis=1)) < 30.0

    quat = np.array(sc["orientation"]["unitQuaternion"]).reshape(-1, 5)
    axis_b = np.array([0.0, 0.0, 1.0])                             # any body axis
    payload_f = Rotation.from_quat(quat[:, 1:]).apply(axis_b)
    payload_i = _payload_i_from_telemetry(df, axis_b)
    e0 = env.Epoch(interchange.epoch_utc(scenario))
    for k in range(0, len(quat), 97):
        row = _rows_at(df, [quat[k, 0]])[0]
        want = np.asarray(env.c_itrf_eci(e0 + float(quat[k, 0]))) @ payload_i[row]
        assert _angle_deg(payload_f[k], want) < 1.0 / 3600.0


# --------------------------------------------------------------------------- frames, times, bad input


def test_earth_rotation_angle_with_the_pole_correction_is_the_full_transform(run):
    scenario, df, _, _ = run
    c = interchange.itrf_from_gcrf(df, interchange.epoch_utc(scenario))
    e0 = env.Epoch(interchange.epoch_utc(scenario))
    for k in range(0, len(df), 250):
        full = np.asarray(env.c_itrf_eci(e0 + float(df["t_s"].iloc[k])))
        assert Rotation.from_matrix(full @ c[k].T).magnitude() < np.radians(0.5 / 3600.0)


def test_true_payload_axis_turns_the_boresight_by_its_misalignment():
    phi = np.array([2e-4, -1e-4, 3e-4])
    got = interchange.payload_axis_b({"hw": {"payload": {"boresight_b": [0, 0, 2], "misalignment_rad": phi.tolist()}}})
    assert np.allclose(got, Rotation.from_rotvec(phi).apply([0.0, 0.0, 1.0]), atol=1e-15)
    assert np.allclose(got, np.array([0.0, 0.0, 1.0]) + np.cross(phi, [0.0, 0.0, 1.0]), atol=1e-7)   # v + phi x v
    assert np.allclose(interchange.payload_axis_b({}), [0.0, 0.0, 1.0])


def test_sample_times_agree_with_hifitime_across_a_leap_second():
    t = np.array([0.0, 1.0, 1.5, 2.0, 3.25, 86400.0])
    got = interchange.sample_times_utc("2016-12-31T23:59:58", t)
    e0 = env.Epoch("2016-12-31T23:59:58")
    for s, g in zip(t, got):
        want = np.datetime64((e0 + float(s)).isoformat().removesuffix(" UTC"), "us")
        assert np.datetime64(g) == want


def test_missing_channels_and_epoch_are_named(run, tmp_path):
    scenario, df, _, _ = run
    with pytest.raises(ValueError, match="q_bi_eta"):
        interchange.write_aem(tmp_path / "a.aem", df.drop(columns=["q_bi_eta"]), scenario, CASE)
    with pytest.raises(ValueError, match="r_gcrf_y_m.*v_gcrf_z_m_s"):
        interchange.write_oem(tmp_path / "o.oem", df.drop(columns=["r_gcrf_y_m", "v_gcrf_z_m_s"]), scenario, CASE)
    with pytest.raises(ValueError, match="earth_rotation_angle_rad"):
        interchange.write_czml(tmp_path / "c.czml", df.drop(columns=["earth_rotation_angle_rad"]), scenario, CASE)
    with pytest.raises(ValueError, match="mission.epoch"):
        interchange.write_oem(tmp_path / "o.oem", df, {"mission": {}}, CASE)
    with pytest.raises(ValueError, match="empty"):
        interchange.write_oem(tmp_path / "o.oem", df.iloc[:0], scenario, CASE)
    with pytest.raises(ValueError, match="step_s"):
        interchange.write_oem(tmp_path / "o.oem", df, scenario, CASE, orbit_step_s=0.0)
    assert not list(tmp_path.iterdir())
