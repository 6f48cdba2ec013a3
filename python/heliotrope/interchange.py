"""The run's truth orbit and attitude in the field's interchange formats.

Per case, from the telemetry of the mission runner:

* ``orbit_<case>.oem``: CCSDS Orbit Ephemeris Message 2.0 (CCSDS 502.0-B-2), KVN;
  the spacecraft centre of mass in GCRF (``CENTER_NAME = EARTH``, ``REF_FRAME =
  GCRF``), km and km/s, UTC, every ``orbit_step_s`` (default 10 s) with
  ``INTERPOLATION = LAGRANGE`` of degree 7.
* ``attitude_<case>.aem``: CCSDS Attitude Ephemeris Message 1.0 (CCSDS 504.0-B-1),
  KVN, ``ATTITUDE_TYPE = QUATERNION``, ``QUATERNION_TYPE = LAST``, ``ATTITUDE_DIR =
  A2B`` from ``REF_FRAME_A = ICRF`` (the axes of GCRF) to ``REF_FRAME_B = SC_BODY_1``
  (the bus frame). ``Q1 Q2 Q3 QC`` are heliotrope's ``q_bi = [e1, e2, e3, eta]``
  unchanged: the direction cosine matrix ``(QC^2 - q.q) 1 + 2 q q^T - 2 QC [q x]``
  maps ICRF components to body components. One sample per telemetry sample
  (at most one per second); signs are kept continuous for interpolation.
* ``<case>.czml``: a CZML document (CesiumJS) with the spacecraft's ``position``
  (``referenceFrame = FIXED``, i.e. ITRF, metres, Lagrange degree 7) and
  ``orientation`` (every 5 s). CZML's orientation is the rotation that takes a
  vector in the object's body axes to the Earth-fixed axes: ``unitQuaternion [x, y, z, w]`` is
  the Hamilton quaternion of ``C_ITRF,B = C_ITRF,GCRF C_BI^T``, so Cesium's
  ``Matrix3.fromQuaternion`` of it maps body components to ITRF components. The
  target sites are points of their own.

Earth-fixed quantities use ``C_ITRF,GCRF(t) = R3(a(t)) P`` with ``a`` the
telemetry's ``earth_rotation_angle_rad`` and ``P`` the small precession-nutation
remainder taken once per run from :func:`heliotrope.env.c_itrf_eci` at mid-run
(over the 24 h sample mission the product stays within 0.33" of the full
transform); see :func:`itrf_from_gcrf`.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from heliotrope import env

__all__ = [
    "ORBIT_CHANNELS", "ATTITUDE_CHANNELS", "check_channels", "epoch_utc", "itrf_from_gcrf", "payload_axis_b",
    "pole_correction", "sample_times_utc", "write_aem", "write_case_files", "write_czml", "write_oem",
]

#: Telemetry channels the writers read.
ORBIT_CHANNELS = ("t_s", "r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m", "v_gcrf_x_m_s", "v_gcrf_y_m_s", "v_gcrf_z_m_s")
ATTITUDE_CHANNELS = ("t_s", "q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta")
_EARTH_CHANNELS = ("t_s", "earth_rotation_angle_rad")

_ORIGINATOR = "HELIOTROPE"
_LAGRANGE_DEGREE = 7


def check_channels(df: pd.DataFrame, channels: Sequence[str], case: str, what: str) -> None:
    """Raises ``ValueError`` naming every channel of ``channels`` that ``df`` lacks."""
    missing = [c for c in channels if c not in df.columns]
    if missing:
        raise ValueError(f"telemetry of case {case!r} lacks {', '.join(missing)} (needed for {what}); "
                         "rerun with this heliotrope version")
    if len(df) == 0:
        raise ValueError(f"telemetry of case {case!r} is empty")


def epoch_utc(scenario: Mapping[str, Any]) -> str:
    """The scenario's ``mission.epoch`` as hifitime reads it, ``YYYY-MM-DDTHH:MM:SS[.f]`` UTC."""
    try:
        text = scenario["mission"]["epoch"]
    except (KeyError, TypeError):
        raise ValueError("scenario lacks mission.epoch (needed to time-tag the interchange files)") from None
    return _iso(env.Epoch(str(text)))


def _iso(epoch) -> str:
    return epoch.isoformat().removesuffix(" UTC")


def sample_times_utc(epoch0: str, t_s: np.ndarray) -> np.ndarray:
    """ISO-8601 UTC strings (microseconds) of ``epoch0 + t_s``.

    The simulation adds durations to its UTC epoch in the UTC scale (hifitime:
    a leap second is not counted), which is what numpy's datetimes do too;
    tests/test_interchange.py checks the two agree across a leap second.
    """
    t_ns = np.round(np.asarray(t_s, dtype=float) * 1e9).astype("timedelta64[ns]")
    return np.datetime_as_string(np.datetime64(epoch0, "ns") + t_ns, unit="us")


def _r3(a: np.ndarray) -> np.ndarray:
    """Frame rotations about Z by ``a`` [rad]: R3(a), shape (N, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((a.size, 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2] = c, s, -s, c, 1.0
    return m


def pole_correction(epoch0: str, t_s: np.ndarray, era_rad: np.ndarray) -> np.ndarray:
    """``P = R3(a)^T C_ITRF,GCRF`` at mid-run (3x3): what R3 of the telemetry's angle leaves out."""
    k = len(t_s) // 2
    c = np.asarray(env.c_itrf_eci(env.Epoch(epoch0) + float(t_s[k])), dtype=float)
    return _r3(np.array([float(era_rad[k])]))[0].T @ c


def itrf_from_gcrf(df: pd.DataFrame, epoch0: str, case: str = "case") -> np.ndarray:
    """``C_ITRF,GCRF`` per telemetry sample, (N, 3, 3): ``R3(a(t)) P``."""
    check_channels(df, _EARTH_CHANNELS, case, "Earth-fixed positions")
    t = df["t_s"].to_numpy(dtype=float)
    a = df["earth_rotation_angle_rad"].to_numpy(dtype=float)
    return _r3(a) @ pole_correction(epoch0, t, a)


# --------------------------------------------------------------------------- quaternions (scalar last)


def _hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products p q of [x, y, z, w] quaternions (rows): R(p q) = R(p) R(q)."""
    pv, pw, qv, qw = p[..., :3], p[..., 3:], q[..., :3], q[..., 3:]
    return np.concatenate([pw * qv + qw * pv + np.cross(pv, qv), pw * qw - np.sum(pv * qv, -1, keepdims=True)], -1)


def _quat_of_rotation(m: np.ndarray) -> np.ndarray:
    """The [x, y, z, w] quaternion with active rotation matrix ``m`` (largest-component method)."""
    tr = np.trace(m)
    k = int(np.argmax([m[0, 0], m[1, 1], m[2, 2], tr]))
    if k == 3:
        w = 0.5 * math.sqrt(1.0 + tr)
        q = np.array([(m[2, 1] - m[1, 2]) / (4 * w), (m[0, 2] - m[2, 0]) / (4 * w), (m[1, 0] - m[0, 1]) / (4 * w), w])
    else:
        i, j, l = k, (k + 1) % 3, (k + 2) % 3
        v = np.zeros(3)
        v[i] = 0.5 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[l, l])
        v[j] = (m[j, i] + m[i, j]) / (4 * v[i])
        v[l] = (m[l, i] + m[i, l]) / (4 * v[i])
        q = np.array([*v, (m[l, j] - m[j, l]) / (4 * v[i])])
    return q / np.linalg.norm(q)


def _continuous(q: np.ndarray) -> np.ndarray:
    """Flips signs so consecutive quaternions lie in the same hemisphere (same rotations)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    flips = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0.0])
    return q * np.where(np.logical_xor.accumulate(flips), -1.0, 1.0)[:, None]


def _q_bi(df: pd.DataFrame) -> np.ndarray:
    return df[list(ATTITUDE_CHANNELS[1:])].to_numpy(dtype=float)


# --------------------------------------------------------------------------- writers


def _every(t: np.ndarray, step_s: float) -> np.ndarray:
    """Indices of samples at least ``step_s`` apart (first and last always kept)."""
    if not (step_s > 0 and math.isfinite(step_s)):
        raise ValueError(f"step_s: must be positive, found {step_s}")
    slot = np.floor((t - t[0]) / step_s + 1e-9)
    keep = np.flatnonzero(np.diff(slot, prepend=-1.0) > 0)
    return keep if keep[-1] == t.size - 1 else np.append(keep, t.size - 1)


def _header(kind: str, version: str, comments: Sequence[str]) -> list[str]:
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    return [f"CCSDS_{kind}_VERS = {version}", *(f"COMMENT {c}" for c in comments), f"CREATION_DATE = {now}",
            f"ORIGINATOR = {_ORIGINATOR}", ""]


def _object(scenario: Mapping[str, Any], case: str) -> tuple[str, str]:
    name = str(scenario.get("name") or "HELIOTROPE SPACECRAFT")
    return name.replace("\n", " "), f"HELIOTROPE-{case.upper()}"


def _rows(stamps: np.ndarray, values: np.ndarray, fmt: str) -> str:
    """One line per sample: the time stamp, then ``values``' row in ``fmt`` (one format pass for all)."""
    cells = np.empty((len(stamps), 1 + values.shape[1]), dtype=object)
    cells[:, 0] = stamps
    cells[:, 1:] = values
    return (("%s " + fmt + "\n") * len(stamps) % tuple(cells.ravel())).rstrip("\n")


def _sampled(telemetry: pd.DataFrame, scenario: Mapping[str, Any], channels: Sequence[str], case: str,
             what: str, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Checks ``channels``; the rows kept at ``step_s`` and their UTC time stamps."""
    check_channels(telemetry, channels, case, what)
    epoch0 = epoch_utc(scenario)
    t = telemetry["t_s"].to_numpy(dtype=float)
    idx = _every(t, step_s)
    return idx, sample_times_utc(epoch0, t[idx])


def _write(path: str | Path, lines: Sequence[str]) -> Path:
    out = Path(path)
    out.write_text("\n".join(lines), encoding="ascii")
    return out


def write_oem(path: str | Path, telemetry: pd.DataFrame, scenario: Mapping[str, Any], case: str,
              *, orbit_step_s: float = 10.0) -> Path:
    """Writes the true orbit of ``telemetry`` as a CCSDS OEM 2.0 (KVN) at ``path``."""
    idx, stamps = _sampled(telemetry, scenario, ORBIT_CHANNELS, case, "the OEM", orbit_step_s)
    state_km = telemetry[list(ORBIT_CHANNELS[1:])].to_numpy(dtype=float)[idx] / 1000.0
    name, object_id = _object(scenario, case)
    lines = _header("OEM", "2.0", [
        f"heliotrope truth orbit, case {case}: the spacecraft centre of mass (not the navigation estimate).",
    ]) + [
        "META_START", f"OBJECT_NAME = {name}", f"OBJECT_ID = {object_id}", "CENTER_NAME = EARTH",
        "REF_FRAME = GCRF", "TIME_SYSTEM = UTC", f"START_TIME = {stamps[0]}", f"STOP_TIME = {stamps[-1]}",
        "INTERPOLATION = LAGRANGE", f"INTERPOLATION_DEGREE = {min(_LAGRANGE_DEGREE, max(1, idx.size - 1))}",
        "META_STOP", "",
        "COMMENT Epoch X Y Z [km] X_DOT Y_DOT Z_DOT [km/s]",
        _rows(stamps, state_km, "%.6f %.6f %.6f %.9f %.9f %.9f"), "",
    ]
    return _write(path, lines)


def write_aem(path: str | Path, telemetry: pd.DataFrame, scenario: Mapping[str, Any], case: str,
              *, attitude_step_s: float = 1.0) -> Path:
    """Writes the true attitude of ``telemetry`` as a CCSDS AEM 1.0 (KVN) at ``path``."""
    idx, stamps = _sampled(telemetry, scenario, ATTITUDE_CHANNELS, case, "the AEM", attitude_step_s)
    q = _continuous(_q_bi(telemetry)[idx])
    name, object_id = _object(scenario, case)
    lines = _header("AEM", "1.0", [f"heliotrope true attitude, case {case}."]) + [
        "META_START",
        "COMMENT Q1 Q2 Q3 QC = heliotrope q_bi [e1, e2, e3, eta], scalar last, rotation from REF_FRAME_A",
        "COMMENT (ICRF axes, i.e. GCRF) to REF_FRAME_B (SC_BODY_1 = the bus frame): the matrix",
        "COMMENT (QC^2 - q.q) 1 + 2 q q^T - 2 QC [q x], q = (Q1, Q2, Q3), maps ICRF to body components.",
        f"COMMENT True payload line of sight in SC_BODY_1: {payload_axis_b(scenario).round(9).tolist()}",
        f"OBJECT_NAME = {name}", f"OBJECT_ID = {object_id}", "CENTER_NAME = EARTH",
        "REF_FRAME_A = ICRF", "REF_FRAME_B = SC_BODY_1", "ATTITUDE_DIR = A2B", "TIME_SYSTEM = UTC",
        f"START_TIME = {stamps[0]}", f"STOP_TIME = {stamps[-1]}", "ATTITUDE_TYPE = QUATERNION",
        "QUATERNION_TYPE = LAST", "INTERPOLATION_METHOD = LINEAR", "INTERPOLATION_DEGREE = 1", "META_STOP", "",
        "DATA_START", _rows(stamps, q, "%.10f %.10f %.10f %.10f"), "DATA_STOP", "",
    ]
    return _write(path, lines)


def payload_axis_b(scenario: Mapping[str, Any]) -> np.ndarray:
    """The payload's true line of sight in the bus frame (unit): ``[hw.payload] boresight_b``
    (default +Z) turned by its ``misalignment_rad`` rotation vector, as ``crates/hw/src/payload.rs``."""
    spec = (scenario.get("hw") or {}).get("payload") or {}
    b = np.asarray(spec.get("boresight_b", [0.0, 0.0, 1.0]), dtype=float)
    b = b / np.linalg.norm(b)
    phi = np.asarray(spec.get("misalignment_rad", [0.0, 0.0, 0.0]), dtype=float)
    angle = float(np.linalg.norm(phi))
    if angle == 0.0:
        return b
    k = phi / angle       # Rodrigues: b turned by +angle about k
    return b * math.cos(angle) + np.cross(k, b) * math.sin(angle) + k * np.dot(k, b) * (1.0 - math.cos(angle))


def write_czml(path: str | Path, telemetry: pd.DataFrame, scenario: Mapping[str, Any], case: str,
               targets: pd.DataFrame | None = None, *, orbit_step_s: float = 10.0,
               attitude_step_s: float = 5.0) -> Path:
    """Writes a CZML document of ``telemetry``'s position and orientation (see the module doc).

    CZML is for viewing: the orientation is sampled every ``attitude_step_s``
    (default 5 s, i.e. 7.5 deg apart at the 1.5 deg/s slew rate, interpolated by
    Cesium); the AEM keeps every telemetry sample.
    """
    check_channels(telemetry, ORBIT_CHANNELS + ATTITUDE_CHANNELS[1:] + _EARTH_CHANNELS[1:], case, "the CZML")
    epoch0 = epoch_utc(scenario)
    t = telemetry["t_s"].to_numpy(dtype=float)
    era = telemetry["earth_rotation_angle_rad"].to_numpy(dtype=float)
    p = pole_correction(epoch0, t, era)
    t_rel = t - t[0]
    start, stop = sample_times_utc(epoch0, t[[0, -1]])
    ip = _every(t, orbit_step_s)
    r_f = np.einsum("nij,nj->ni", _r3(era[ip]) @ p, telemetry[list(ORBIT_CHANNELS[1:4])].to_numpy(dtype=float)[ip])
    ia = _every(t, attitude_step_s)
    # R(q_cz) = C_ITRF,GCRF C_BI^T = R3(a) P R(q_bi): C_BI^T is the active matrix of q_bi itself.
    a = era[ia]
    q_r3 = np.stack([np.zeros_like(a), np.zeros_like(a), -np.sin(a / 2), np.cos(a / 2)], axis=1)
    q_p = np.broadcast_to(_quat_of_rotation(p), q_r3.shape)
    q_cz = _continuous(_hamilton(_hamilton(q_r3, q_p), _q_bi(telemetry)[ia]))
    name, object_id = _object(scenario, case)
    interval = f"{start}Z/{stop}Z"
    packets: list[dict[str, Any]] = [
        {"id": "document", "name": f"heliotrope {case}", "version": "1.0",
         "clock": {"interval": interval, "currentTime": f"{start}Z", "multiplier": 60, "range": "LOOP_STOP",
                   "step": "SYSTEM_CLOCK_MULTIPLIER"}},
        {"id": f"spacecraft/{case}", "name": f"{name} ({case})", "availability": interval,
         "description": "heliotrope truth: position in ITRF (FIXED) and orientation body -> ITRF.",
         "position": {"epoch": f"{start}Z", "referenceFrame": "FIXED", "interpolationAlgorithm": "LAGRANGE",
                      "interpolationDegree": _LAGRANGE_DEGREE,
                      "cartesian": np.column_stack([t_rel[ip], r_f]).round(3).ravel().tolist()},
         "orientation": {"epoch": f"{start}Z", "interpolationAlgorithm": "LINEAR", "interpolationDegree": 1,
                         "unitQuaternion": np.column_stack([t_rel[ia], q_cz]).round(10).ravel().tolist()},
         "point": {"pixelSize": 8, "color": {"rgba": [255, 196, 0, 255]}},
         "label": {"text": object_id, "font": "12pt sans-serif", "pixelOffset": {"cartesian2": [12, 0]}},
         "path": {"width": 1, "leadTime": 0, "trailTime": 5400, "resolution": 60,
                  "material": {"solidColor": {"color": {"rgba": [255, 196, 0, 180]}}}}},
    ]
    if targets is not None and len(targets):
        for row in targets.itertuples(index=False):
            packets.append({"id": f"target/{int(row.target_id)}", "name": f"target {int(row.target_id)}",
                            "position": {"cartographicDegrees": [float(row.lon_deg), float(row.lat_deg),
                                                                 float(row.alt_km) * 1000.0]},
                            "point": {"pixelSize": 5, "color": {"rgba": [230, 230, 230, 255]}}})
    return _write(path, [json.dumps(packets, separators=(",", ":"))])


def write_case_files(out_dir: str | Path, telemetry: Mapping[str, pd.DataFrame], scenario: Mapping[str, Any],
                     targets: pd.DataFrame | None = None) -> list[Path]:
    """``orbit_<case>.oem``, ``attitude_<case>.aem`` and ``<case>.czml`` for every case in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for case, df in telemetry.items():
        paths.append(write_oem(out / f"orbit_{case}.oem", df, scenario, case))
        paths.append(write_aem(out / f"attitude_{case}.aem", df, scenario, case))
        paths.append(write_czml(out / f"{case}.czml", df, scenario, case, targets))
    return paths
