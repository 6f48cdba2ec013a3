"""Sensor and actuator models (truth side), driven from Python for unit use
and checks. Specs are dicts with the same keys as the scenario's ``[hw.*]``
tables (see ``validation/hw/README.md`` for every key, unit and default);
omitted keys take the documented defaults, unknown or bad keys raise
``heliotrope.ConfigError`` naming each one.

The gyro's bias instability is flicker noise (Allan floor 0.664 x B, IEEE
Std 952) produced as a sum of first-order Gauss-Markov processes spanning
``flicker_tau_min_s`` .. ``flicker_tau_max_s``.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from heliotrope._native import hw as _hw

#: sqrt(2 ln 2 / pi): Allan floor of flicker noise per unit bias instability.
FLICKER_FLOOR = float(np.sqrt(2.0 * np.log(2.0) / np.pi))

__all__ = [
    "FLICKER_FLOOR",
    "allan_deviation",
    "fit_allan",
    "gyro_flicker_poles",
    "sample_star_tracker",
    "simulate_gyro",
]


def simulate_gyro(spec: Mapping[str, Any] | None, omega_b_true, duration_s: float, seed: int, *, name: str = "gyro") -> np.ndarray:
    """Samples a gyro at its ``rate_hz`` for ``duration_s`` under a constant
    true body rate ``omega_b_true`` [rad/s]; returns an (N, 3) array [rad/s].

    ``spec`` keys (at least): ``rate_hz``, ``arw_deg_rt_h``,
    ``bias_instability_deg_h``, ``rrw_deg_h_rt_h``, ``bias_deg_h`` (scalar or
    per axis), ``scale_factor_ppm``, ``quantization_rad_s`` (0 disables).
    The random stream is derived from ``(seed, name)``.
    """
    return _hw.simulate_gyro(spec, np.asarray(omega_b_true, dtype=float), float(duration_s), int(seed), name=name)


def gyro_flicker_poles(spec: Mapping[str, Any] | None = None) -> tuple[np.ndarray, float]:
    """Time constants [s] and common variance [(rad/s)^2] of the Gauss-Markov
    processes that make the gyro's flicker (bias instability) noise."""
    return _hw.gyro_flicker_poles(spec)


def sample_star_tracker(
    spec: Mapping[str, Any] | None,
    q_bi,
    sun_b,
    nadir_b,
    earth_angular_radius_rad,
    seed: int,
    *,
    omega_b=None,
    moon_b=None,
    name: str = "star_tracker",
) -> dict[str, np.ndarray]:
    """One star-tracker sample per row of the truth arrays: ``q_bi`` (N, 4)
    scalar-last, ``sun_b``/``nadir_b``/``moon_b`` (N, 3) directions in B,
    ``earth_angular_radius_rad`` (N,) or scalar, ``omega_b`` (N, 3) [rad/s].

    Returns ``q_bi`` (N, 4) measured, ``valid`` (N,), ``status`` (N,) (0 valid,
    1 Sun, 2 Earth limb, 3 Moon keep-out, 4 rate too high) and ``c_bs`` (3, 3),
    the sensor-to-body DCM (sensor +Z = boresight).
    """
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q_bi, dtype=float)))
    n = q.shape[0]

    def rows(x):
        a = np.asarray(x, dtype=float)
        if a.ndim == 1:
            a = np.broadcast_to(a, (n, a.shape[0]))
        return np.ascontiguousarray(a)

    rad = np.ascontiguousarray(np.broadcast_to(np.asarray(earth_angular_radius_rad, dtype=float), (n,)))
    return _hw.sample_star_tracker(
        spec,
        q,
        rows(sun_b),
        rows(nadir_b),
        rad,
        int(seed),
        omega_b=None if omega_b is None else rows(omega_b),
        moon_b=None if moon_b is None else rows(moon_b),
        name=name,
    )


def allan_deviation(rate, dt_s: float, m=None, *, per_decade: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Overlapping Allan deviation of rate samples (1-D, or (N, k) pooled
    over columns as the root of the mean Allan variance).

    ``m``: averaging factors in samples (default about ``per_decade`` per
    decade up to N/9). Returns ``(tau_s, adev)``.
    """
    x = np.asarray(rate, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 3:
        raise ValueError(f"rate: expected at least 3 samples, 1-D or (N, k), found shape {np.shape(rate)}")
    if not np.all(np.isfinite(x)):
        raise ValueError("rate: every sample must be finite")
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"dt_s: must be a finite sample period > 0 s, found {dt_s}")
    if int(per_decade) < 1:
        raise ValueError(f"per_decade: must be at least 1, found {per_decade}")
    n = x.shape[0]
    if m is None:
        m = np.unique(np.round(10.0 ** (np.arange(0, np.log10(max(n // 9, 1)) + 1e-9, 1.0 / per_decade))).astype(int))
    m = np.atleast_1d(np.asarray(m, dtype=int))
    if m.size == 0 or m.min() < 1 or m.max() > n // 2:
        raise ValueError(f"m: averaging factors must lie in [1, {n // 2}] samples for {n} samples, found {m.tolist()}")
    theta = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0) * dt_s])
    out = np.empty(len(m))
    for i, mi in enumerate(m):
        d = theta[2 * mi :] - 2.0 * theta[mi:-mi] + theta[: -2 * mi]
        tau = mi * dt_s
        out[i] = np.sqrt(np.mean(d * d) / (2.0 * tau * tau))
    return m * dt_s, out


def fit_allan(tau_s, adev) -> dict[str, float]:
    """Fits ``sigma^2 = N^2/tau + (0.664 B)^2 + K^2 tau/3`` (relative
    residuals in variance). Returns ``arw_deg_rt_h``, ``bias_instability_deg_h``
    and ``rrw_deg_h_rt_h``."""
    tau = np.asarray(tau_s, dtype=float)
    dev = np.asarray(adev, dtype=float)
    if tau.ndim != 1 or tau.shape != dev.shape or tau.size < 3:
        raise ValueError(f"tau_s, adev: expected two 1-D arrays of the same length, at least 3 points (three terms to fit), found shapes {tau.shape} and {dev.shape}")
    for name, v in (("tau_s", tau), ("adev", dev)):
        if not np.all(np.isfinite(v) & (v > 0)):
            raise ValueError(f"{name}: every value must be finite and > 0")
    var = dev**2
    a = np.column_stack([1.0 / tau, np.ones_like(tau), tau]) / var[:, None]
    c, *_ = np.linalg.lstsq(a, np.ones_like(tau), rcond=None)
    c = np.clip(c, 0.0, None)
    deg = np.pi / 180.0
    return {
        "arw_deg_rt_h": float(np.sqrt(c[0]) / (deg / 60.0)),
        "bias_instability_deg_h": float(np.sqrt(c[1]) / FLICKER_FLOOR / (deg / 3600.0)),
        "rrw_deg_h_rt_h": float(np.sqrt(3.0 * c[2]) / (deg / 3600.0 / 60.0)),
    }
