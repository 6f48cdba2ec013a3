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
"""

from __future__ import annotations

import base64
import math
import re

import numpy as np
import pandas as pd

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


def _spans(t: np.ndarray, mask: np.ndarray) -> list[list[float]]:
    """Contiguous True runs of ``mask`` as [start, end] (end: the next sample's time)."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    t_end = np.append(t[1:], t[-1])
    return [[round(float(t[a]), 3), round(float(t_end[b - 1]), 3)] for a, b in zip(starts, ends)]


def _envelope(y: np.ndarray, max_buckets: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bucket edges (sample indices) and the min and max of ``y`` in each (NaN where all NaN)."""
    n = y.size
    edges = np.linspace(0, n, min(n, max_buckets) + 1).round().astype(int)
    lo = np.full(edges.size - 1, np.nan)
    hi = np.full(edges.size - 1, np.nan)
    finite = np.isfinite(y)
    ok = np.add.reduceat(finite.astype(int), edges[:-1]) > 0
    lo[ok] = np.fmin.reduceat(np.where(finite, y, np.inf), edges[:-1])[ok]
    hi[ok] = np.fmax.reduceat(np.where(finite, y, -np.inf), edges[:-1])[ok]
    return edges, lo, hi


def _moon_direction(epoch0: str, t: np.ndarray, r_km: np.ndarray) -> np.ndarray:
    """Unit Moon direction from the spacecraft, GCRF; the geocentric Moon every 10 min, interpolated."""
    grid = np.arange(t[0], t[-1] + _MOON_STEP_S, _MOON_STEP_S)
    e0 = env.Epoch(epoch0)
    moon = np.asarray(env.moon_position_eci_km([e0 + float(s) for s in grid]), dtype=float).reshape(-1, 3)
    d = np.column_stack([np.interp(t, grid, moon[:, k]) for k in range(3)]) - r_km
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def pack_case(df: pd.DataFrame, case: str, epoch0: str, *, max_samples: int = 20000,
              max_buckets: int = 8000) -> dict:
    """The page's data for one case (see the module doc); raises ``ValueError`` naming missing channels."""
    check_channels(df, REQUIRED_CHANNELS, case, "the replay")
    n = len(df)
    stride = max(1, math.ceil(n / max_samples))
    idx = np.unique(np.append(np.arange(0, n, stride), n - 1))
    columns = list(REQUIRED_CHANNELS) + sorted(c for c in channels_used(df.columns) if c not in REQUIRED_CHANNELS)
    state = {}
    for c in columns:
        x = df[c].to_numpy(dtype=float, na_value=np.nan)[idx]
        state[_KM.get(c, c)] = _b64(x * 1e-3 if c in _KM else x)
    t = df["t_s"].to_numpy(dtype=float)
    r_km = df[["r_gcrf_x_m", "r_gcrf_y_m", "r_gcrf_z_m"]].to_numpy(dtype=float)[idx] * 1e-3
    for k, axis in enumerate(_moon_direction(epoch0, t[idx], r_km).T):
        state[f"moon_gcrf_{'xyz'[k]}"] = _b64(axis)
    charts = {}
    for c in CHART_CHANNELS:
        edges, lo, hi = _envelope(df[c].to_numpy(dtype=float, na_value=np.nan), max_buckets)
        charts[c] = {"min": _b64(lo), "max": _b64(hi)}
    bucket_t = np.append(t, t[-1])[edges]
    flag = lambda c: df[c].fillna(False).to_numpy(dtype=bool)  # noqa: E731
    ops = flag("payload_op")
    tid = df["target_id"].to_numpy(dtype=float)
    illum = df["illumination"].to_numpy(dtype=float)
    passes = [[a, b, int(tid[np.searchsorted(t, a)])] for a, b in _spans(t, ops)]
    return {
        "n": int(idx.size), "stride": stride, "state": state,
        "charts": {"t": _b64(bucket_t), "channels": charts},
        "events": {"passes": passes, "slews": _spans(t, flag("slewing")),
                   "eclipse": _spans(t, illum < 0.999), "umbra": _spans(t, illum < 0.001)},
    }

