"""Statistics across the runs of a campaign: per-metric summaries and the 2-sigma and 3-sigma
values (quantiles on the worse side) with distribution-free confidence intervals."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heliotrope.mission import SUMMARY_KEYS

#: Metrics plotted and tabulated by the report, with the direction that is worse.
KEY_METRICS = {
    "pointing_error_2sigma_deg": "high",
    "pointing_error_max_deg": "high",
    "attitude_knowledge_error_2sigma_deg": "high",
    "estimator_3sigma_containment": "low",
    "array_sun_angle_mean_deg": "high",
    "power_coefficient_mean_sunlit": "low",
    "energy_generated_wh": "low",
    "dod_max": "high",
    "payload_duty_cycle": "low",
    "max_body_rate_deg_s": "high",
    "wheel_momentum_max_nms": "high",
}
#: The worse direction of every metric with one.
WORSE = {**KEY_METRICS, "dod_min": "high", "max_slew_rate_deg_s": "high", "slew_count": "low",
         "array_steps": "high", "wall_time_s": "high"}

#: The quantile levels called 2-sigma and 3-sigma.
SIGMA_LEVELS = {"2sigma": 0.9544997361036416, "3sigma": 0.9973002039367398}



def _binom_cdf(n: int, p: float) -> np.ndarray:
    k = np.arange(n + 1)
    lg = np.array([math.lgamma(i + 1) for i in range(n + 1)])
    with np.errstate(divide="ignore"):
        logpmf = lg[n] - lg - lg[::-1] + k * math.log(p) + (n - k) * math.log1p(-p)
    return np.cumsum(np.exp(logpmf))


def quantile_ci(x: np.ndarray, p: float, confidence: float = 0.95) -> tuple[float, float | None, float | None]:
    """The p-quantile of ``x`` with a distribution-free (order-statistic) confidence interval.

    The interval is ``[x_(l), x_(u)]`` with ``P(l <= B < u) >= confidence`` for
    ``B ~ Binomial(n, p)``; a bound is None when ``n`` is too small to give it
    (e.g. the upper bound of a 3-sigma value needs about 1100 runs)."""
    xs = np.sort(np.asarray(x, float))
    n = len(xs)
    if n == 0:
        return float("nan"), None, None
    q = float(np.quantile(xs, p))
    a = (1.0 - confidence) / 2.0
    cdf = _binom_cdf(n, p)            # cdf[k] = P(B <= k)
    # lower: the largest l (1-based) with P(B <= l - 1) <= a; upper: the smallest u with P(B <= u - 1) >= 1 - a
    lows = np.nonzero(cdf <= a)[0]
    lo = float(xs[lows[-1]]) if len(lows) else None          # l - 1 = index -> x_(l) = xs[l - 1]
    ups = np.nonzero(cdf >= 1.0 - a)[0]
    u = int(ups[0]) + 1 if len(ups) else n + 1
    hi = float(xs[u - 1]) if u <= n else None
    return q, lo, hi


def campaign_stats(df, confidence: float = 0.95) -> dict[str, dict[str, Any]]:
    """Per metric over the successful runs: n, mean, std, min, max, and the 2-sigma and 3-sigma values
    (the 95.45 % and 99.73 % quantiles on the worse side) with order-statistic confidence intervals."""
    ok = df[df["status"] == "ok"] if len(df) else df
    out: dict[str, dict[str, Any]] = {}
    for key in [k for k in df.columns if k in SUMMARY_KEYS or k in WORSE]:
        x = ok[key].to_numpy(dtype=float) if len(ok) else np.array([])
        x = x[np.isfinite(x)]
        worse = WORSE.get(key, "high")
        entry: dict[str, Any] = {"n": int(len(x)), "worse": worse}
        if len(x):
            entry.update(mean=float(np.mean(x)), std=float(np.std(x, ddof=1)) if len(x) > 1 else 0.0,
                         min=float(np.min(x)), max=float(np.max(x)))
            for name, level in SIGMA_LEVELS.items():
                p = level if worse == "high" else 1.0 - level
                q, lo, hi = quantile_ci(x, p, confidence)
                entry[name] = {"quantile": p, "value": q, "ci_low": lo, "ci_high": hi, "confidence": confidence}
        out[key] = entry
    return out


def worst_runs(df, metric: str, count: int = 5):
    """The ``count`` successful runs worst in ``metric`` (run_id, seed, value)."""
    ok = df[(df["status"] == "ok") & df[metric].notna()]
    asc = WORSE.get(metric, "high") == "low"
    return ok.sort_values([metric, "run_id"], ascending=[asc, True]).head(count)[["run_id", "seed", metric]]


__all__ = ["KEY_METRICS", "SIGMA_LEVELS", "SUMMARY_KEYS", "WORSE", "campaign_stats", "quantile_ci", "worst_runs"]
