"""Telemetry packed for the replay page: decimated state samples, strip-chart
envelopes and event spans, as little-endian float32 arrays in base64.

* ``state``: every ``stride``-th telemetry sample (so at most ``max_samples``) of
  the channels the 3D scene needs; the page interpolates between them (cubic
  Hermite for the orbit from position and velocity, slerp for the attitude,
  linear for angles, the previous sample for flags and modes). Positions are
  km (GCRF), velocities km/s; ``moon_*`` is the unit Moon direction from the
  spacecraft (GCRF), from :func:`heliotrope.env.moon_position_eci_km`.
* ``charts``: min/max of each strip-chart channel over at most ``max_buckets``
  equal buckets of the full-rate telemetry, so short spikes survive.
* ``events``: payload passes, slews and eclipses as [start, end] pairs in seconds
  from the full-rate telemetry.

:func:`pack_case` reads the telemetry chunk by chunk (a Parquet file's row groups), keeping only the
decimated samples, the bucket extremes and the spans, so its memory does not grow with the run.
"""

from __future__ import annotations

import base64
import math
import re

from typing import Any

import numpy as np

from heliotrope import env
from heliotrope.interchange import check_channels

__all__ = ["CHART_CHANNELS", "REQUIRED_CHANNELS", "channels_used", "pack_case"]

#: Channels the replay cannot do without.
REQUIRED_CHANNELS = (
    "t_s", "q_bi_e1", "q_bi_e2", "q_bi_e3", "q_bi_eta", "r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m",
    "v_gcrf_x_m_s", "v_gcrf_y_m_s", "v_gcrf_z_m_s", "sun_gcrf_x", "sun_gcrf_y", "sun_gcrf_z",
    "earth_rotation_angle_rad", "illumination", "target_id", "payload_op", "slewing", "mode",
    "pointing_error_deg", "body_rate_deg_s", "power_coeff", "dod",
)
#: Strip charts, in page order.
CHART_CHANNELS = ("pointing_error_deg", "body_rate_deg_s", "power_coeff", "dod")
#: Per-joint and per-head channels used when the telemetry has them.
_OPTIONAL = re.compile(r"^(theta_deg_\d+|flex_deflection_deg_\d+|knowledge_error_deg|star_tracker_valid\w*)$")
#: Orbit channels are sent in km and km/s, under names that say so.
_KM = {f"r_gcrf_{a}_m": f"r_gcrf_{a}_km" for a in "xyz"} | {f"v_gcrf_{a}_m_s": f"v_gcrf_{a}_km_s" for a in "xyz"}
_MOON_STEP_S = 600.0


def channels_used(names) -> list[str]:
    """The channels of ``names`` that :func:`pack_case` reads."""
    return [c for c in names if c in REQUIRED_CHANNELS or _OPTIONAL.match(c)]


def _b64(x: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(x, dtype="<f4").tobytes()).decode("ascii")


class _Spans:
    """Contiguous True runs of a flag over successive chunks, as [start, end] (end: the time of the
    sample after the run, or the last sample's), with ``tag`` of the run's first sample."""

    def __init__(self) -> None:
        self.spans: list[list] = []
        self._open: list | None = None
        self._last_t = 0.0

    def __call__(self, t: np.ndarray, mask: np.ndarray, tag: np.ndarray | None = None) -> None:
        was = np.array([self._open is not None], dtype=np.int8)
        edges = np.diff(np.concatenate((was, mask.astype(np.int8))))
        for i in np.flatnonzero(edges):
            if edges[i] > 0:
                self._open = [round(float(t[i]), 3), None] + ([] if tag is None else [int(tag[i])])
            else:
                self._close(float(t[i]))
        self._last_t = float(t[-1])

    def _close(self, end: float) -> None:
        self._open[1] = round(end, 3)
        self.spans.append(self._open)
        self._open = None

    def finish(self) -> list[list]:
        if self._open is not None:
            self._close(self._last_t)
        return self.spans


class _Envelope:
    """Min/max of a channel in each of at most ``max_buckets`` equal buckets of ``n`` samples (NaN
    where a bucket holds no finite value), over successive chunks."""

    def __init__(self, n: int, max_buckets: int):
        self.edges = np.linspace(0, n, min(n, max_buckets) + 1).round().astype(int)
        self.lo = np.full(self.edges.size - 1, np.inf)
        self.hi = np.full(self.edges.size - 1, -np.inf)

    def __call__(self, offset: int, y: np.ndarray) -> None:
        bucket = np.searchsorted(self.edges, offset + np.arange(y.size), side="right") - 1
        starts = np.flatnonzero(np.diff(bucket, prepend=-1))
        b = bucket[starts]
        finite = np.isfinite(y)
        self.lo[b] = np.fmin(self.lo[b], np.fmin.reduceat(np.where(finite, y, np.inf), starts))
        self.hi[b] = np.fmax(self.hi[b], np.fmax.reduceat(np.where(finite, y, -np.inf), starts))

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        empty = ~np.isfinite(self.lo)
        return np.where(empty, np.nan, self.lo), np.where(empty, np.nan, self.hi)


def _moon_direction(epoch0: str, t: np.ndarray, r_km: np.ndarray) -> np.ndarray:
    """Unit Moon direction from the spacecraft, GCRF; the geocentric Moon every 10 min, interpolated."""
    grid = np.arange(t[0], t[-1] + _MOON_STEP_S, _MOON_STEP_S)
    e0 = env.Epoch(epoch0)
    moon = np.asarray(env.moon_position_eci_km([e0 + float(s) for s in grid]), dtype=float).reshape(-1, 3)
    d = np.column_stack([np.interp(t, grid, moon[:, k]) for k in range(3)]) - r_km
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _flag(x: np.ndarray) -> np.ndarray:
    """A 0/1 channel as bool, missing values False."""
    return np.nan_to_num(x, nan=0.0) != 0.0


def pack_case(telemetry: Any, case: str, epoch0: str, *, max_samples: int = 20000,
              max_buckets: int = 8000) -> dict:
    """The page's data for one case (see the module doc) from ``telemetry`` (anything
    :func:`heliotrope.telemetry_file.open_telemetry` reads); raises ``ValueError`` naming missing channels."""
    tel = check_channels(telemetry, REQUIRED_CHANNELS, case, "the replay")
    n = tel.num_rows
    stride = max(1, math.ceil(n / max_samples))
    idx = np.unique(np.append(np.arange(0, n, stride), n - 1))
    columns = list(REQUIRED_CHANNELS) + sorted(c for c in channels_used(tel.columns) if c not in REQUIRED_CHANNELS)
    state: dict[str, list[np.ndarray]] = {c: [] for c in columns}
    envelopes = {c: _Envelope(n, max_buckets) for c in CHART_CHANNELS}
    edges = envelopes[CHART_CHANNELS[0]].edges
    bucket_t = []
    passes, slews, eclipse, umbra = _Spans(), _Spans(), _Spans(), _Spans()
    offset = 0
    for chunk in tel.chunks(columns):
        m = chunk["t_s"].size
        t = chunk["t_s"]
        rows = idx[(idx >= offset) & (idx < offset + m)] - offset
        for c in columns:
            state[c].append(chunk[c][rows])
        for c, envelope in envelopes.items():
            envelope(offset, chunk[c])
        bucket_t.append(t[edges[(edges >= offset) & (edges < offset + m)] - offset])
        passes(t, _flag(chunk["payload_op"]), chunk["target_id"])
        slews(t, _flag(chunk["slewing"]))
        eclipse(t, chunk["illumination"] < 0.999)
        umbra(t, chunk["illumination"] < 0.001)
        offset += m
    bucket_t.append(t[-1:])                           # the end of the last bucket
    packed = {}
    for c in columns:
        x = np.concatenate(state[c])
        packed[_KM.get(c, c)] = _b64(x * 1e-3 if c in _KM else x)
    t_idx = np.concatenate(state["t_s"])
    r_km = np.column_stack([np.concatenate(state[c]) for c in ("r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m")]) * 1e-3
    for k, axis in enumerate(_moon_direction(epoch0, t_idx, r_km).T):
        packed[f"moon_gcrf_{'xyz'[k]}"] = _b64(axis)
    charts = {}
    for c, envelope in envelopes.items():
        lo, hi = envelope.result()
        charts[c] = {"min": _b64(lo), "max": _b64(hi)}
    return {
        "n": int(idx.size), "stride": stride, "state": packed,
        "charts": {"t": _b64(np.concatenate(bucket_t)), "channels": charts},
        "events": {"passes": passes.finish(), "slews": slews.finish(),
                   "eclipse": eclipse.finish(), "umbra": umbra.finish()},
    }
