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

The writers take the telemetry as anything :func:`heliotrope.telemetry_file.open_telemetry`
reads (a DataFrame, arrays by channel, or the run's Parquet file) and read it chunk by chunk
(a file's row groups), writing each chunk's samples as they go (the OEM counts its samples in a
first pass over ``t_s``, the CZML reads the file once for positions and once for orientations),
so their memory does not grow with the run's duration.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Iterator, TextIO

import numpy as np

from heliotrope import env
from heliotrope.telemetry_file import Telemetry, num_rows, open_telemetry

__all__ = [
    "ORBIT_CHANNELS", "ATTITUDE_CHANNELS", "check_channels", "epoch_utc", "itrf_from_gcrf", "mid_run_pole_correction",
    "payload_axis_b", "pole_correction", "sample_times_utc", "write_aem", "write_case_files", "write_czml", "write_oem",
]

#: Telemetry channels the writers read.
ORBIT_CHANNELS = ("t_s", "r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m", "v_gcrf_x_m_s", "v_gcrf_y_m_s", "v_gcrf_z_m_s")
ATTITUDE_CHANNELS = ("t_s", "q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta")
_EARTH_CHANNELS = ("t_s", "earth_rotation_angle_rad")

_ORIGINATOR = "HELIOTROPE"
_LAGRANGE_DEGREE = 7


def check_channels(telemetry: Any, channels: Sequence[str], case: str, what: str) -> Telemetry:
    """``telemetry`` (see :func:`heliotrope.telemetry_file.open_telemetry`) as :class:`Telemetry`;
    raises ``ValueError`` naming every channel of ``channels`` that it lacks, or if it is empty."""
    tel = open_telemetry(telemetry)
    missing = [c for c in channels if c not in tel.columns]
    if missing:
        raise ValueError(f"telemetry of case {case!r} lacks {', '.join(missing)} (needed for {what}); "
                         "rerun with this heliotrope version")
    if tel.num_rows == 0:
        raise ValueError(f"telemetry of case {case!r} is empty")
    return tel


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
    return _pole_correction_at(epoch0, float(t_s[k]), float(era_rad[k]))


def _pole_correction_at(epoch0: str, t_s: float, era_rad: float) -> np.ndarray:
    c = np.asarray(env.c_itrf_eci(env.Epoch(epoch0) + t_s), dtype=float)
    return _r3(np.array([era_rad]))[0].T @ c


def mid_run_pole_correction(telemetry: Telemetry, epoch0: str) -> np.ndarray:
    """:func:`pole_correction` of ``telemetry``, reading its mid-run sample only."""
    mid = telemetry.at([telemetry.num_rows // 2], _EARTH_CHANNELS)
    return _pole_correction_at(epoch0, float(mid["t_s"][0]), float(mid["earth_rotation_angle_rad"][0]))


def itrf_from_gcrf(telemetry: Any, epoch0: str, case: str = "case") -> np.ndarray:
    """``C_ITRF,GCRF`` per telemetry sample, (N, 3, 3): ``R3(a(t)) P``."""
    tel = check_channels(telemetry, _EARTH_CHANNELS, case, "Earth-fixed positions")
    a = np.concatenate([c["earth_rotation_angle_rad"] for c in tel.chunks(_EARTH_CHANNELS[1:])])
    return _r3(a) @ mid_run_pole_correction(tel, epoch0)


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


class _Continuous:
    """Flips signs so consecutive quaternions lie in the same hemisphere (same rotations), over
    successive blocks of rows: each block continues the previous one."""

    def __init__(self) -> None:
        self._last: np.ndarray | None = None     # the previous block's last quaternion, unflipped
        self._flipped = False                    # whether that one was flipped

    def __call__(self, q: np.ndarray) -> np.ndarray:
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        if q.shape[0] == 0:
            return q
        prev = q[:1] if self._last is None else self._last[None, :]
        flips = np.sum(q * np.concatenate([prev, q[:-1]]), axis=1) < 0.0
        flips[0] ^= self._flipped
        flipped = np.logical_xor.accumulate(flips)
        self._last, self._flipped = q[-1], bool(flipped[-1])
        return q * np.where(flipped, -1.0, 1.0)[:, None]


def _q_bi(chunk: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.column_stack([chunk[c] for c in ATTITUDE_CHANNELS[1:]])


# --------------------------------------------------------------------------- writers


class _Every:
    """Indices of samples at least ``step_s`` apart (first and last always kept), over successive
    chunks of a run's times: :meth:`__call__` gives each chunk's kept rows (chunk indices)."""

    def __init__(self, step_s: float, num_rows: int):
        if not (step_s > 0 and math.isfinite(step_s)):
            raise ValueError(f"step_s: must be positive, found {step_s}")
        self.step_s, self._left = step_s, num_rows
        self._t0: float | None = None
        self._slot = -1.0

    def __call__(self, t: np.ndarray) -> np.ndarray:
        if self._t0 is None and t.size:
            self._t0 = float(t[0])
        slot = np.floor((t - self._t0) / self.step_s + 1e-9) if t.size else t
        keep = np.flatnonzero(np.diff(slot, prepend=self._slot) > 0)
        if t.size:
            self._slot = float(slot[-1])
        self._left -= t.size
        if self._left == 0 and t.size and (keep.size == 0 or keep[-1] != t.size - 1):
            keep = np.append(keep, t.size - 1)
        return keep


def _sampled(telemetry: Telemetry, channels: Sequence[str], step_s: float) -> Iterator[dict[str, np.ndarray]]:
    """Per chunk, the rows kept at ``step_s`` of ``channels`` (``t_s`` included); checks the step
    at once, before the first chunk is asked for."""
    every = _Every(step_s, telemetry.num_rows)

    def rows() -> Iterator[dict[str, np.ndarray]]:
        for chunk in telemetry.chunks(list(dict.fromkeys(("t_s", *channels)))):
            idx = every(chunk["t_s"])
            yield {c: v[idx] for c, v in chunk.items()}

    return rows()


def _kept_count(telemetry: Telemetry, step_s: float) -> int:
    """How many samples ``step_s`` keeps (a pass over ``t_s`` only)."""
    return sum(rows["t_s"].size for rows in _sampled(telemetry, ("t_s",), step_s))


def _header(kind: str, version: str, comments: Sequence[str]) -> list[str]:
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")
    return [f"CCSDS_{kind}_VERS = {version}", *(f"COMMENT {c}" for c in comments), f"CREATION_DATE = {now}",
            f"ORIGINATOR = {_ORIGINATOR}", ""]


def _object(scenario: Mapping[str, Any], case: str) -> tuple[str, str]:
    name = str(scenario.get("name") or "HELIOTROPE SPACECRAFT")
    return name.replace("\n", " "), f"HELIOTROPE-{case.upper()}"


#: Rows formatted and written per block, bounding the text held at once.
_BLOCK_ROWS = 20000


def _write_rows(f: TextIO, stamps: np.ndarray, values: np.ndarray, fmt: str) -> None:
    """One line per sample: the time stamp, then ``values``' row in ``fmt``, each line ended."""
    for a in range(0, len(stamps), _BLOCK_ROWS):
        s, v = stamps[a:a + _BLOCK_ROWS], values[a:a + _BLOCK_ROWS]
        cells = np.empty((len(s), 1 + v.shape[1]), dtype=object)
        cells[:, 0] = s
        cells[:, 1:] = v
        f.write(("%s " + fmt + "\n") * len(s) % tuple(cells.ravel()))


def _stamps(telemetry: Telemetry, epoch0: str, rows: Sequence[int]) -> np.ndarray:
    return sample_times_utc(epoch0, telemetry.at(rows, ["t_s"])["t_s"])


def _opened(telemetry: Any, scenario: Mapping[str, Any], channels: Sequence[str], case: str,
            what: str) -> tuple[Telemetry, str]:
    """The telemetry and the epoch, both checked (before anything is written)."""
    return check_channels(telemetry, channels, case, what), epoch_utc(scenario)


def write_oem(path: str | Path, telemetry: Any, scenario: Mapping[str, Any], case: str,
              *, orbit_step_s: float = 10.0) -> Path:
    """Writes the true orbit of ``telemetry`` as a CCSDS OEM 2.0 (KVN) at ``path``."""
    tel, epoch0 = _opened(telemetry, scenario, ORBIT_CHANNELS, case, "the OEM")
    kept = _kept_count(tel, orbit_step_s)
    start, stop = _stamps(tel, epoch0, [0, tel.num_rows - 1])     # both always kept
    name, object_id = _object(scenario, case)
    lines = _header("OEM", "2.0", [
        f"heliotrope truth orbit, case {case}: the spacecraft centre of mass (not the navigation estimate).",
    ]) + [
        "META_START", f"OBJECT_NAME = {name}", f"OBJECT_ID = {object_id}", "CENTER_NAME = EARTH",
        "REF_FRAME = GCRF", "TIME_SYSTEM = UTC", f"START_TIME = {start}", f"STOP_TIME = {stop}",
        "INTERPOLATION = LAGRANGE", f"INTERPOLATION_DEGREE = {min(_LAGRANGE_DEGREE, max(1, kept - 1))}",
        "META_STOP", "",
        "COMMENT Epoch X Y Z [km] X_DOT Y_DOT Z_DOT [km/s]", "",
    ]
    out = Path(path)
    with out.open("w", encoding="ascii") as f:
        f.write("\n".join(lines))
        for rows in _sampled(tel, ORBIT_CHANNELS, orbit_step_s):
            state_km = np.column_stack([rows[c] for c in ORBIT_CHANNELS[1:]]) / 1000.0
            _write_rows(f, sample_times_utc(epoch0, rows["t_s"]), state_km, "%.6f %.6f %.6f %.9f %.9f %.9f")
    return out


def write_aem(path: str | Path, telemetry: Any, scenario: Mapping[str, Any], case: str,
              *, attitude_step_s: float = 1.0) -> Path:
    """Writes the true attitude of ``telemetry`` as a CCSDS AEM 1.0 (KVN) at ``path``, chunk by chunk."""
    tel, epoch0 = _opened(telemetry, scenario, ATTITUDE_CHANNELS, case, "the AEM")
    samples = _sampled(tel, ATTITUDE_CHANNELS, attitude_step_s)
    start, stop = _stamps(tel, epoch0, [0, tel.num_rows - 1])
    name, object_id = _object(scenario, case)
    lines = _header("AEM", "1.0", [f"heliotrope true attitude, case {case}."]) + [
        "META_START",
        "COMMENT Q1 Q2 Q3 QC = heliotrope q_bi [e1, e2, e3, eta], scalar last, rotation from REF_FRAME_A",
        "COMMENT (ICRF axes, i.e. GCRF) to REF_FRAME_B (SC_BODY_1 = the bus frame): the matrix",
        "COMMENT (QC^2 - q.q) 1 + 2 q q^T - 2 QC [q x], q = (Q1, Q2, Q3), maps ICRF to body components.",
        f"COMMENT True payload line of sight in SC_BODY_1: {payload_axis_b(scenario).round(9).tolist()}",
        f"OBJECT_NAME = {name}", f"OBJECT_ID = {object_id}", "CENTER_NAME = EARTH",
        "REF_FRAME_A = ICRF", "REF_FRAME_B = SC_BODY_1", "ATTITUDE_DIR = A2B", "TIME_SYSTEM = UTC",
        f"START_TIME = {start}", f"STOP_TIME = {stop}", "ATTITUDE_TYPE = QUATERNION",
        "QUATERNION_TYPE = LAST", "INTERPOLATION_METHOD = LINEAR", "INTERPOLATION_DEGREE = 1", "META_STOP", "",
        "DATA_START", "",
    ]
    continuous = _Continuous()
    out = Path(path)
    with out.open("w", encoding="ascii") as f:
        f.write("\n".join(lines))
        for rows in samples:
            _write_rows(f, sample_times_utc(epoch0, rows["t_s"]), continuous(_q_bi(rows)), "%.10f %.10f %.10f %.10f")
        f.write("DATA_STOP\n")
    return out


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



#: Placeholders of the CZML's long number lists, written block by block in their place.
_CZML_LISTS = ("\x00cartesian", "\x00unitQuaternion")


def _write_numbers(f: TextIO, blocks: Iterator[np.ndarray]) -> None:
    """The rows of ``blocks`` as the one JSON list ``json.dumps(rows.ravel().tolist())`` writes."""
    f.write("[")
    first = True
    for values in blocks:
        if values.size:
            f.write(("" if first else ",") + ",".join(map(repr, values.ravel().tolist())))
            first = False
    f.write("]")


def write_czml(path: str | Path, telemetry: Any, scenario: Mapping[str, Any], case: str,
               targets: Mapping[str, Any] | None = None, *, orbit_step_s: float = 10.0,
               attitude_step_s: float = 5.0) -> Path:
    """Writes a CZML document of ``telemetry``'s position and orientation (see the module doc).

    CZML is for viewing: the orientation is sampled every ``attitude_step_s``
    (default 5 s, i.e. 7.5 deg apart at the 1.5 deg/s slew rate, interpolated by
    Cesium); the AEM keeps every telemetry sample. ``targets`` is the target table
    (a DataFrame or arrays by column: ``target_id, lat_deg, lon_deg, alt_km``).
    """
    tel, epoch0 = _opened(telemetry, scenario, ORBIT_CHANNELS + ATTITUDE_CHANNELS[1:] + _EARTH_CHANNELS[1:], case,
                          "the CZML")
    p = mid_run_pole_correction(tel, epoch0)
    q_p = _quat_of_rotation(p)
    t_first = float(tel.at([0], ["t_s"])["t_s"][0])
    start, stop = _stamps(tel, epoch0, [0, tel.num_rows - 1])     # both samplings keep first and last

    orbit = _sampled(tel, (*ORBIT_CHANNELS[1:4], _EARTH_CHANNELS[1]), orbit_step_s)     # steps checked here
    attitude = _sampled(tel, (*ATTITUDE_CHANNELS[1:], _EARTH_CHANNELS[1]), attitude_step_s)

    def positions() -> Iterator[np.ndarray]:
        for rows in orbit:
            r_gcrf = np.column_stack([rows[c] for c in ORBIT_CHANNELS[1:4]])
            r_f = np.einsum("nij,nj->ni", _r3(rows["earth_rotation_angle_rad"]) @ p, r_gcrf)
            yield np.column_stack([rows["t_s"] - t_first, r_f]).round(3)

    def orientations() -> Iterator[np.ndarray]:
        # R(q_cz) = C_ITRF,GCRF C_BI^T = R3(a) P R(q_bi): C_BI^T is the active matrix of q_bi itself.
        continuous = _Continuous()
        for rows in attitude:
            a = rows["earth_rotation_angle_rad"]
            q_r3 = np.stack([np.zeros_like(a), np.zeros_like(a), -np.sin(a / 2), np.cos(a / 2)], axis=1)
            q_cz = continuous(_hamilton(_hamilton(q_r3, np.broadcast_to(q_p, q_r3.shape)), _q_bi(rows)))
            yield np.column_stack([rows["t_s"] - t_first, q_cz]).round(10)

    name, object_id = _object(scenario, case)
    interval = f"{start}Z/{stop}Z"
    packets: list[dict[str, Any]] = [
        {"id": "document", "name": f"heliotrope {case}", "version": "1.0",
         "clock": {"interval": interval, "currentTime": f"{start}Z", "multiplier": 60, "range": "LOOP_STOP",
                   "step": "SYSTEM_CLOCK_MULTIPLIER"}},
        {"id": f"spacecraft/{case}", "name": f"{name} ({case})", "availability": interval,
         "description": "heliotrope truth: position in ITRF (FIXED) and orientation body -> ITRF.",
         "position": {"epoch": f"{start}Z", "referenceFrame": "FIXED", "interpolationAlgorithm": "LAGRANGE",
                      "interpolationDegree": _LAGRANGE_DEGREE, "cartesian": _CZML_LISTS[0]},
         "orientation": {"epoch": f"{start}Z", "interpolationAlgorithm": "LINEAR", "interpolationDegree": 1,
                         "unitQuaternion": _CZML_LISTS[1]},
         "point": {"pixelSize": 8, "color": {"rgba": [255, 196, 0, 255]}},
         "label": {"text": object_id, "font": "12pt sans-serif", "pixelOffset": {"cartesian2": [12, 0]}},
         "path": {"width": 1, "leadTime": 0, "trailTime": 5400, "resolution": 60,
                  "material": {"solidColor": {"color": {"rgba": [255, 196, 0, 180]}}}}},
    ]
    if targets is not None and num_rows(targets):
        for tid, lat, lon, alt in zip(*(np.asarray(targets[c]).tolist()
                                        for c in ("target_id", "lat_deg", "lon_deg", "alt_km"))):
            packets.append({"id": f"target/{int(tid)}", "name": f"target {int(tid)}",
                            "position": {"cartographicDegrees": [float(lon), float(lat), float(alt) * 1000.0]},
                            "point": {"pixelSize": 5, "color": {"rgba": [230, 230, 230, 255]}}})
    text = json.dumps(packets, separators=(",", ":"))
    head, rest = text.split(json.dumps(_CZML_LISTS[0]))
    middle, tail = rest.split(json.dumps(_CZML_LISTS[1]))
    out = Path(path)
    with out.open("w", encoding="ascii") as f:
        f.write(head)
        _write_numbers(f, positions())
        f.write(middle)
        _write_numbers(f, orientations())
        f.write(tail)
    return out


def write_case_files(out_dir: str | Path, telemetry: Mapping[str, Any], scenario: Mapping[str, Any],
                     targets: Mapping[str, Any] | None = None) -> list[Path]:
    """``orbit_<case>.oem``, ``attitude_<case>.aem`` and ``<case>.czml`` for every case in ``out_dir``
    (``telemetry``: by case name, anything :func:`heliotrope.telemetry_file.open_telemetry` reads)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for case, source in telemetry.items():
        tel = open_telemetry(source)
        paths.append(write_oem(out / f"orbit_{case}.oem", tel, scenario, case))
        paths.append(write_aem(out / f"attitude_{case}.aem", tel, scenario, case))
        paths.append(write_czml(out / f"{case}.czml", tel, scenario, case, targets))
    return paths
