"""Figures and a self-contained HTML report from mission telemetry.

The paper's Figs. 4-7 (Magner, Sec. IV) for our run, plus a ground track:

* ``rate_pointing_<case>``: body-rate magnitude and payload pointing error
  (Figs. 4 and 5, one figure per case, shared axis limits);
* ``articulation``: articulation angle against the desired Sun-tracking
  trajectory for one array, with a zoomed inset showing the stepping, and the
  articulation control error with the array-to-Sun angle (Fig. 6);
* ``power_dod``: power coefficient and battery depth of discharge over the
  whole run, both cases, with the DoD limit (Fig. 7);
* ``ground_track``: sub-satellite track on plain lat/lon axes, targets and
  the tracked passes.

Input is the telemetry contract of the mission runner: one pandas DataFrame per
case (``t_s``, ``body_rate_deg_s``, ``pointing_error_deg``, ``payload_op``,
``slewing``, ``target_id``, ``theta_deg_<a>``, ``theta_des_deg_<a>``,
``artic_error_deg_<a>``, ``array_sun_angle_deg_<a>``, ``power_coeff``,
``illumination``, ``power_w``, ``dod``, ``lat_deg``, ``lon_deg``,
``wheel_momentum_nms``), the targets table (``target_id, lat_deg, lon_deg,
alt_km``) and the tracked passes (``target_id, start_s, end_s``).

Matplotlib is used through ``matplotlib.figure.Figure`` only (Agg canvas,
no pyplot, no global backend switch), so this module is safe to call from a
notebook or a worker thread; it is imported by the figure functions when they
first run, so writing ``report.html`` alone never loads it.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import re
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from heliotrope.metrics import METRICS, STATUS_KEYS, finite

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["figures", "figure_channels", "figure_jobs", "write_report", "default_window", "is_paper_duration", "PAPER", "PAPER_DURATION_S",
           "SUMMARY_ROWS"]

# --------------------------------------------------------------------------- constants

#: The paper's reported figures (Sec. IV) as printed, by summary key: (fixed, articulating, source).
PAPER: dict[str, tuple[str | None, str | None, str]] = {
    "pointing_error_2sigma_deg": ("0.55°", "0.62°", "2σ over all payload operations, 24 h"),
    "pointing_error_max_deg": ("1.2°", "1.4°", "“spiking up to at worst 1.2° or 1.4°”"),
    "pointing_ratio": (None, "1.13×", "0.62 / 0.55"),
    "power_coefficient_mean_sunlit": (None, "≈ 1", "“very near 1 overall”, dips during slews"),
    "dod_max": (None, "< 20 %", "initial 18 %, limit 20 %"),
    "dod_min": (None, "0 %", "full charge in every sunlit period"),
    "max_body_rate_deg_s": ("1.5 °/s", "1.5 °/s", "≈ 1 °/s over a target, 1.5 °/s in slews"),
    "max_slew_rate_deg_s": ("1.5 °/s", "1.5 °/s", "specified slew rate"),
}

_CASE_LABELS = {"fixed": "Fixed arrays", "sun_track": "Sun-tracking arrays"}
_CASE_COLORS = {"fixed": "#6a3d9a", "sun_track": "#1f77b4"}
_OTHER_COLORS = ["#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf"]

_C_OPS = "#2ca02c"      # payload operation shading
_C_SLEW = "#ff7f0e"     # slew shading
_C_ECL = "#404040"      # eclipse shading

_DPI = 110

_REQUIRED_WINDOW = ("t_s", "body_rate_deg_s", "pointing_error_deg", "payload_op", "slewing")
_REQUIRED_POWER = ("t_s", "power_coeff", "dod", "illumination")
_REQUIRED_TRACK = ("t_s", "lat_deg", "lon_deg")


#: Rows of the summary table: (key, label, formatter); see ``heliotrope.metrics``.
SUMMARY_ROWS = METRICS

#: Runs this long (within a second) are compared with the paper's 24 h figures.
PAPER_DURATION_S = 86400.0

_NOTES = {
    "estimator_3sigma_containment": "Gaussian ideal ≈ 99.2 % (3 axes)",
}

_FIG_CAPTIONS = {
    "articulation": ("Fig. 6", "Sun-tracking articulation angle of array 0 against the desired "
                     "trajectory (inset: the 4° stepping), and articulation control error with the "
                     "array-to-Sun angle. Orange bands: slews; grey bands: eclipse."),
    "power_dod": ("Fig. 7", "Solar-array power coefficient γ and battery depth of discharge over the "
                  "whole run, both cases. Grey bands: eclipse; dashed red line: DoD limit."),
    "ground_track": ("Map", "Ground track (plain latitude/longitude), targets and tracked passes."),
}


# --------------------------------------------------------------------------- helpers


def _case_label(name: str) -> str:
    return _CASE_LABELS.get(name, name.replace("_", " "))


def _case_color(name: str, i: int) -> str:
    return _CASE_COLORS.get(name, _OTHER_COLORS[i % len(_OTHER_COLORS)])


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("_") or "case"


def _check_columns(df: pd.DataFrame, cols: tuple[str, ...], what: str, case: str) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise ValueError(f"telemetry of case {case!r} lacks {', '.join(missing)} (needed for {what})")


def _arr(df: pd.DataFrame, col: str) -> np.ndarray:
    return np.asarray(df[col].to_numpy(dtype=float, na_value=np.nan), dtype=float)


def _bool(df: pd.DataFrame, col: str) -> np.ndarray:
    return np.asarray(df[col].fillna(False).to_numpy(dtype=bool), dtype=bool)


def _spans(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Contiguous True runs of ``mask`` as (t_start, t_end) pairs."""
    if t.size == 0 or not mask.any():
        return []
    m = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    return [(float(t[s]), float(t[e]) + dt) for s, e in zip(starts, ends)]


def _shade(ax, spans, color, alpha, scale=1.0, offset=0.0) -> None:
    for a, b in spans:
        ax.axvspan((a - offset) * scale, (b - offset) * scale, color=color, alpha=alpha, lw=0, zorder=0)


def _wrap180(x: np.ndarray) -> np.ndarray:
    return (np.asarray(x, dtype=float) + 180.0) % 360.0 - 180.0


def _nan_unwrap(x: np.ndarray) -> np.ndarray:
    """Unwrap angles in degrees across NaN gaps (NaNs kept in place)."""
    out = np.full_like(x, np.nan, dtype=float)
    ok = np.isfinite(x)
    if ok.any():
        out[ok] = np.unwrap(x[ok], period=360.0)
    return out


def _break_jumps(x: np.ndarray, jump: float, *ys: np.ndarray) -> list[np.ndarray]:
    """Insert NaN into ``x`` and every ``ys`` where ``x`` jumps by more than ``jump`` (lon wrap)."""
    arrays = [np.asarray(a, dtype=float) for a in (x, *ys)]
    if x.size < 2:
        return arrays
    idx = np.flatnonzero(np.abs(np.diff(x)) > jump) + 1
    if idx.size == 0:
        return arrays
    return [np.insert(a, idx, np.nan) for a in arrays]


def _envelope(t: np.ndarray, y: np.ndarray, max_points: int = 6000) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation: keeps short dips (slews) visible in a 24 h plot."""
    n = t.size
    if n <= max_points:
        return t, y
    nb = max_points // 2
    edges = np.linspace(0, n, nb + 1).astype(int)
    tt = np.empty(2 * nb)
    yy = np.empty(2 * nb)
    for k in range(nb):
        a, b = edges[k], max(edges[k + 1], edges[k] + 1)
        seg = y[a:b]
        if np.all(np.isnan(seg)):
            ia = ib = a
        else:
            ia = a + int(np.nanargmin(seg))
            ib = a + int(np.nanargmax(seg))
        first, second = (ia, ib) if ia <= ib else (ib, ia)
        tt[2 * k], tt[2 * k + 1] = t[first], t[second]
        yy[2 * k], yy[2 * k + 1] = y[first], y[second]
    return tt, yy


def _stride(n: int, max_points: int) -> slice:
    return slice(None, None, max(1, int(math.ceil(n / max_points))))


def _ops_2sigma(df: pd.DataFrame) -> float:
    pe = _arr(df, "pointing_error_deg")
    ops = _bool(df, "payload_op") & np.isfinite(pe)
    return float(np.percentile(pe[ops], 95.45)) if ops.any() else float("nan")


def _articulating_case(cases: Mapping[str, pd.DataFrame]) -> str | None:
    """The case shown in Fig. 6: ``sun_track`` if present, else the one whose joints move most."""
    if "sun_track" in cases:
        return "sun_track"
    best, best_span = None, 4.0
    for name, df in cases.items():
        if "theta_deg_0" not in df.columns:
            continue
        th = _nan_unwrap(_arr(df, "theta_deg_0"))
        if np.isfinite(th).any():
            span = float(np.nanmax(th) - np.nanmin(th))
            if span > best_span:
                best, best_span = name, span
    return best


def default_window(df: pd.DataFrame, passes: pd.DataFrame | None = None,
                   length_s: float = 3600.0) -> tuple[float, float]:
    """A ``length_s`` stretch for Figs. 4-6: most complete passes, preferring sunlight.

    Candidate windows start shortly before each tracked pass (or each payload
    operation span when no pass table is given); the score is the number of
    passes entirely inside plus 5x the sunlit fraction of the window (Fig. 6
    needs the Sun: one more pass is worth at most 12 min of eclipse in an hour).
    Runs shorter than ``length_s`` are shown whole.
    """
    t = _arr(df, "t_s")
    if t.size == 0:
        return (0.0, length_s)
    t0, t1 = float(t[0]), float(t[-1])
    if t1 - t0 <= length_s:
        return (t0, t1)
    if passes is not None and len(passes) and {"start_s", "end_s"} <= set(passes.columns):
        ps = np.asarray(passes["start_s"], dtype=float)
        pe = np.asarray(passes["end_s"], dtype=float)
    else:
        sp = _spans(t, _bool(df, "payload_op")) if "payload_op" in df.columns else []
        ps = np.array([a for a, _ in sp], dtype=float)
        pe = np.array([b for _, b in sp], dtype=float)
    if ps.size == 0:
        return (t0, t0 + length_s)
    lit = _arr(df, "illumination") > 0.5 if "illumination" in df.columns else np.ones_like(t, bool)
    lead = min(300.0, 0.1 * length_s)
    best, best_score = None, -np.inf
    for s in np.unique(ps):
        a = min(max(t0, s - lead), t1 - length_s)
        b = a + length_s
        n_in = int(np.sum((ps >= a) & (pe <= b)))
        sel = (t >= a) & (t <= b)
        frac = float(lit[sel].mean()) if sel.any() else 0.0
        score = n_in + 5.0 * frac
        if score > best_score + 1e-9:
            best, best_score = (a, b), score
    return best if best is not None else (t0, t0 + length_s)


def _window_slice(df: pd.DataFrame, window: tuple[float, float]) -> pd.DataFrame:
    t = _arr(df, "t_s")
    return df.loc[(t >= window[0]) & (t <= window[1])]


# --------------------------------------------------------------------------- figures


def _fig_rate_pointing(name, i, dfw, ylim_rate, ylim_pe, two_sigma, passes, window, path):
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    t = _arr(dfw, "t_s")
    tm = t / 60.0
    rate = _arr(dfw, "body_rate_deg_s")
    pe = _arr(dfw, "pointing_error_deg")
    ops = _bool(dfw, "payload_op")
    slew = _bool(dfw, "slewing")
    color = _case_color(name, i)

    fig = Figure(figsize=(10.0, 6.2), dpi=_DPI, layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ops_sp, slew_sp = _spans(t, ops), _spans(t, slew)
    for ax in (ax1, ax2):
        _shade(ax, ops_sp, _C_OPS, 0.13, 1 / 60.0)
        _shade(ax, slew_sp, _C_SLEW, 0.18, 1 / 60.0)
        ax.grid(True, alpha=0.3)

    ax1.plot(tm, rate, color=color, lw=0.9)
    ax1.set_ylim(*ylim_rate)
    ax1.set_ylabel("Body rate |ω| [deg/s]")
    ax1.set_title(f"Body rate magnitude and payload pointing error — {_case_label(name)}")
    if passes is not None and len(passes):
        for _, p in passes.iterrows():
            mid = 0.5 * (float(p["start_s"]) + float(p["end_s"]))
            if window[0] <= mid <= window[1]:
                ax1.text(mid / 60.0, ylim_rate[1] * 0.97, f"T{int(p['target_id'])}", ha="center",
                         va="top", fontsize=8, color="#1a5e1a")

    top = ylim_pe[1]
    off = pe > top
    ax2.plot(tm, np.where(ops, np.nan, pe), color="#a8a8a8", lw=0.7, label="outside payload ops")
    ax2.plot(tm, np.where(ops, pe, np.nan), color=color, lw=0.9, label="payload operations")
    if off.any():
        ax2.plot(tm[off], np.full(int(off.sum()), top * 0.985), ls="none", marker="|", ms=5,
                 color="#b22222", label=f"off scale (up to {np.nanmax(pe):.0f}°)")
    if np.isfinite(two_sigma):
        ax2.axhline(two_sigma, color="k", ls="--", lw=0.9, label=f"2σ over whole run: {two_sigma:.3f}°")
    ax2.set_ylim(*ylim_pe)
    ax2.set_ylabel("Pointing error [deg]")
    ax2.set_xlabel("Time since scenario start [min]")
    ax2.set_xlim(window[0] / 60.0, window[1] / 60.0)
    handles, labels = ax2.get_legend_handles_labels()
    handles += [Patch(color=_C_OPS, alpha=0.3), Patch(color=_C_SLEW, alpha=0.35)]
    labels += ["payload operation", "slew"]
    fig.legend(handles, labels, loc="outside lower center", fontsize=8, ncol=len(labels), frameon=False)
    fig.savefig(path)
    return path


def _zoom_span(t, theta_u, ops_ok, window):
    """A short span inside the window showing a few 4-deg steps during steady tracking."""
    moving = np.abs(np.diff(theta_u, prepend=theta_u[:1])) > 0.05
    onset = np.flatnonzero(moving & ~np.roll(moving, 1))
    steps = t[onset] if onset.size else np.array([])
    if steps.size >= 2:
        width = float(np.clip(3.5 * np.median(np.diff(steps)), 60.0, 900.0))
    else:
        width = min(300.0, window[1] - window[0])
    # Centre on a step inside the longest steady (sunlit, not slewing) stretch.
    sp = _spans(t, ops_ok)
    if sp:
        a, b = max(sp, key=lambda s: s[1] - s[0])
        inside = steps[(steps >= a) & (steps <= b)]
        centre = float(inside[inside.size // 2]) if inside.size else 0.5 * (a + b)
    else:
        centre = 0.5 * (window[0] + window[1])
    lo = max(window[0], centre - 0.5 * width)
    hi = min(window[1], lo + width)
    return lo, hi


def _fig_articulation(name, dfw, array, path):
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator

    sfx = f"_{array}"
    t = _arr(dfw, "t_s")
    tm = t / 60.0
    theta = _arr(dfw, "theta_deg" + sfx)
    des = _arr(dfw, "theta_des_deg" + sfx)
    err = _arr(dfw, "artic_error_deg" + sfx)
    sun = _arr(dfw, "array_sun_angle_deg" + sfx)
    slew = _bool(dfw, "slewing")
    lit = _arr(dfw, "illumination") > 0.5 if "illumination" in dfw.columns else np.ones_like(t, bool)

    theta_u = _nan_unwrap(theta)
    des_u = np.where(np.isfinite(des) & np.isfinite(theta_u), theta_u + _wrap180(des - theta), np.nan)
    if not np.isfinite(theta_u).any():
        des_u = _nan_unwrap(des)
    # Keep the plotted range near the principal interval.
    ref = np.nanmedian(theta_u) if np.isfinite(theta_u).any() else 0.0
    shift = 360.0 * np.round((ref if np.isfinite(ref) else 0.0) / 360.0)
    theta_u, des_u = theta_u - shift, des_u - shift

    fig = Figure(figsize=(10.0, 6.6), dpi=_DPI, layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=[1.25, 1.0])
    slew_sp, ecl_sp = _spans(t, slew), _spans(t, ~lit)
    for ax in (ax1, ax2):
        _shade(ax, ecl_sp, _C_ECL, 0.12, 1 / 60.0)
        _shade(ax, slew_sp, _C_SLEW, 0.18, 1 / 60.0)
        ax.grid(True, alpha=0.3)

    ax1.plot(tm, des_u, color="#d62728", lw=1.0, ls="--", label="desired (Sun tracking)")
    ax1.plot(tm, theta_u, color="#1f77b4", lw=1.1, drawstyle="steps-post", label="actual")
    ax1.set_ylabel(f"Articulation angle θ{array} [deg]")
    ax1.set_title(f"Array {array} articulation — {_case_label(name)}")
    ax1.legend(loc="lower right" if np.nanmean(np.diff(theta_u)) >= 0 else "upper right", fontsize=8)

    window = (float(t[0]), float(t[-1])) if t.size else (0.0, 1.0)
    if t.size > 10 and np.isfinite(theta_u).any():
        za, zb = _zoom_span(t, theta_u, lit & ~slew, window)
        sel = (t >= za) & (t <= zb)
        yz = np.concatenate([theta_u[sel], des_u[sel]])
        yz = yz[np.isfinite(yz)]
        if yz.size:
            ya, yb = float(yz.min()) - 1.0, float(yz.max()) + 1.0
            box = _inset_box(ax1, tm, theta_u)
            axins = ax1.inset_axes(box)
            axins.plot(tm[sel], des_u[sel], color="#d62728", lw=1.0, ls="--")
            axins.plot(tm[sel], theta_u[sel], color="#1f77b4", lw=1.2, drawstyle="steps-post")
            axins.set_xlim(za / 60.0, zb / 60.0)
            axins.set_ylim(ya, yb)
            axins.tick_params(labelsize=7)
            axins.xaxis.set_major_locator(MaxNLocator(4))
            axins.grid(True, alpha=0.3)
            axins.text(0.03, 0.95, "zoom: drive steps", transform=axins.transAxes, fontsize=7.5,
                       va="top", ha="left", bbox=dict(fc="white", ec="none", alpha=0.8, pad=1.5))
            ax1.indicate_inset_zoom(axins, edgecolor="#333333")

    ax2.plot(tm, err, color="#1f77b4", lw=0.9, label="control error θ_error (desired − estimated)")
    ax2.plot(tm, sun, color="#ff7f0e", lw=0.9, label="array-to-Sun angle θ_array-to-Sun")
    ax2.set_ylabel("Angle [deg]")
    ax2.set_xlabel("Time since scenario start [min]")
    ax2.set_xlim(window[0] / 60.0, window[1] / 60.0)
    fin = np.concatenate([err[np.isfinite(err)], sun[np.isfinite(sun)]])
    if fin.size:
        ax2.set_ylim(min(0.0, float(fin.min())) - 1.0, max(10.0, float(np.percentile(fin, 99.9))) * 1.08)
    handles, labels = ax2.get_legend_handles_labels()
    handles += [Patch(color=_C_SLEW, alpha=0.35), Patch(color=_C_ECL, alpha=0.25)]
    labels += ["slew", "eclipse"]
    fig.legend(handles, labels, loc="outside lower center", fontsize=8, ncol=len(labels), frameon=False)
    fig.savefig(path)
    return path


def _inset_box(ax, x, y) -> list[float]:
    """The corner (axes fraction) of ``ax`` that the curve (x, y) crosses least."""
    ok = np.isfinite(x) & np.isfinite(y)
    w, h = 0.32, 0.40
    corners = {"ul": [0.09, 0.55], "lr": [0.64, 0.07], "ur": [0.64, 0.55], "ll": [0.09, 0.07]}
    if not ok.any():
        return corners["ul"] + [w, h]
    xs, ys = x[ok], y[ok]
    xn = (xs - xs.min()) / max(xs.max() - xs.min(), 1e-12)
    pad = 0.06 * max(ys.max() - ys.min(), 1e-12)
    yn = (ys - ys.min() + pad) / (ys.max() - ys.min() + 2 * pad)
    best, best_n = "ul", None
    for k, (cx, cy) in corners.items():
        n = int(np.sum((xn >= cx) & (xn <= cx + w) & (yn >= cy) & (yn <= cy + h)))
        if best_n is None or n < best_n:
            best, best_n = k, n
    return corners[best] + [w, h]


def _fig_power(cases, dod_limit, path):
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(10.0, 6.2), dpi=_DPI, layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    first = next(iter(cases.values()))
    t_all = _arr(first, "t_s")
    ecl = _spans(t_all, _arr(first, "illumination") <= 0.5)
    for ax in (ax1, ax2):
        _shade(ax, ecl, _C_ECL, 0.12, 1 / 3600.0)
        ax.grid(True, alpha=0.3)
    t_max = 0.0
    # Draw the fixed case first so the articulating one lies on top.
    order = sorted(cases, key=lambda n: (n != "fixed", list(cases).index(n)))
    for name in order:
        df = cases[name]
        i = list(cases).index(name)
        t = _arr(df, "t_s")
        t_max = max(t_max, float(t[-1]) if t.size else 0.0)
        g = _arr(df, "power_coeff")
        lit = _arr(df, "illumination") > 0.5
        mean_lit = float(np.nanmean(g[lit])) if lit.any() else float("nan")
        tt, gg = _envelope(t, g)
        ax1.plot(tt / 3600.0, gg, color=_case_color(name, i), lw=0.8,
                 label=f"{_case_label(name)} (sunlit mean {mean_lit:.3f})")
        dod = _arr(df, "dod")
        s = _stride(t.size, 8000)
        ax2.plot(t[s] / 3600.0, 100.0 * dod[s], color=_case_color(name, i), lw=1.1,
                 label=f"{_case_label(name)} (max {100.0 * np.nanmax(dod):.1f} %)")
    ax1.set_ylim(-0.03, 1.05)
    ax1.set_ylabel("Power coefficient γ [–]")
    ax1.set_title("Solar-array power generation coefficient and battery depth of discharge")
    ax1.legend(loc="lower right", fontsize=8, framealpha=0.9)
    ax2.axhline(100.0 * dod_limit, color="#d62728", ls="--", lw=1.1, label=f"DoD limit {100 * dod_limit:.0f} %")
    ax2.set_ylabel("Depth of discharge [%]")
    ax2.set_xlabel("Time since scenario start [h]")
    ax2.set_xlim(float(t_all[0]) / 3600.0 if t_all.size else 0.0, t_max / 3600.0)
    top = max(100.0 * dod_limit * 1.25, ax2.get_ylim()[1])
    ax2.set_ylim(0.0, top)
    handles, labels = ax2.get_legend_handles_labels()
    handles.append(Patch(color=_C_ECL, alpha=0.25))
    labels.append("eclipse")
    fig.legend(handles, labels, loc="outside lower center", fontsize=8, ncol=len(labels), frameon=False)
    fig.savefig(path)
    return path


def _fig_ground_track(name, df, targets, passes, path):
    from matplotlib.figure import Figure

    t = _arr(df, "t_s")
    lat = _arr(df, "lat_deg")
    lon = _wrap180(_arr(df, "lon_deg"))
    lit = _arr(df, "illumination") > 0.5 if "illumination" in df.columns else np.ones_like(t, bool)
    s = _stride(t.size, 20000)
    t, lat, lon, lit = t[s], lat[s], lon[s], lit[s]

    fig = Figure(figsize=(11.0, 6.0), dpi=_DPI, layout="constrained")
    ax = fig.subplots()
    ax.set_facecolor("#f4f8fb")
    x, y, litb = _break_jumps(lon, 180.0, lat, np.where(lit, lat, np.nan))
    ax.plot(x, y, color="#8a8a8a", lw=0.7, label="ground track (eclipse)")
    ax.plot(x, litb, color="#e0a000", lw=0.9, label="ground track (sunlit)")

    tracked_ids: set[int] = set()
    if passes is not None and len(passes):
        first = True
        for _, p in passes.iterrows():
            sel = (t >= float(p["start_s"])) & (t <= float(p["end_s"]))
            if not sel.any():
                continue
            tracked_ids.add(int(p["target_id"]))
            px, py = _break_jumps(lon[sel], 180.0, lat[sel])
            ax.plot(px, py, color="#2ca02c", lw=2.6, alpha=0.8, solid_capstyle="round",
                    label="tracked pass" if first else None)
            first = False
    if targets is not None and len(targets):
        tid = np.asarray(targets["target_id"], dtype=int)
        tla = np.asarray(targets["lat_deg"], dtype=float)
        tlo = _wrap180(np.asarray(targets["lon_deg"], dtype=float))
        hit = np.isin(tid, list(tracked_ids))
        ax.scatter(tlo[~hit], tla[~hit], s=10, marker="o", facecolor="none", edgecolor="#555555",
                   lw=0.6, label=f"target ({int((~hit).sum())} not tracked)", zorder=3)
        ax.scatter(tlo[hit], tla[hit], s=45, marker="*", color="#d62728",
                   label=f"tracked target ({int(hit.sum())})", zorder=4)
        for k in np.flatnonzero(hit) if hit.sum() <= 30 else ():   # labels only while readable
            ax.annotate(f"T{tid[k]}", (tlo[k], tla[k]), xytext=(3, 3), textcoords="offset points",
                        fontsize=7, color="#8b0000")
    if t.size:
        ax.plot(lon[0], lat[0], marker=">", color="k", ms=7, ls="none", label="start", zorder=5)
    ax.set_xlim(-180, 180)
    ax.set_ylim(-90, 90)
    ax.set_xticks(np.arange(-180, 181, 30))
    ax.set_yticks(np.arange(-90, 91, 30))
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.35)
    ax.set_xlabel("Longitude [deg]")
    ax.set_ylabel("Geodetic latitude [deg]")
    dur_h = (t[-1] - t[0]) / 3600.0 if t.size > 1 else 0.0
    ax.set_title(f"Ground track ({dur_h:.1f} h, {_case_label(name)}), targets and tracked passes")
    fig.legend(loc="outside lower center", fontsize=8, ncol=6, frameon=False)
    fig.savefig(path)
    return path


def _columns(df: pd.DataFrame, cols: tuple[str, ...]) -> pd.DataFrame:
    """Only the columns a figure reads (what is shipped to a worker process)."""
    return df[[c for c in cols if c in df.columns]]


_POWER_COLS = ("t_s", "power_coeff", "illumination", "dod")
_TRACK_COLS = ("t_s", "lat_deg", "lon_deg", "illumination")
#: Fig. 6's per-array channels (``theta_deg_<a>`` ...).
_ARRAY_COLS = re.compile(r"^(theta_deg|theta_des_deg|artic_error_deg|array_sun_angle_deg)_\d+$")


def figure_channels(names) -> list[str]:
    """The channels of ``names`` that the figures read (all a telemetry file needs to give them)."""
    used = {*_REQUIRED_WINDOW, *_REQUIRED_POWER, *_REQUIRED_TRACK, *_POWER_COLS, *_TRACK_COLS}
    return [c for c in names if c in used or _ARRAY_COLS.match(c)]


def figure_jobs(cases: Mapping[str, pd.DataFrame], targets: pd.DataFrame | None,
                passes: pd.DataFrame | Mapping[str, pd.DataFrame] | None, out_dir: str | Path,
                window: tuple[float, float] | None = None, *, array: int = 0,
                dod_limit: float = 0.2) -> dict[str, tuple[Any, tuple]]:
    """The figures of ``figures`` as independent jobs ``{key: (function, args)}``: each
    call ``function(*args)`` renders one PNG from the data it was given (shared axis limits
    already computed) and returns its path, so jobs may run in other processes."""
    if not cases:
        raise ValueError("figures() needs at least one telemetry case")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, df in cases.items():
        _check_columns(df, _REQUIRED_WINDOW, "Figs. 4/5", name)
        _check_columns(df, _REQUIRED_POWER, "Fig. 7", name)
        _check_columns(df, _REQUIRED_TRACK, "the ground track", name)
        if len(df) == 0:
            raise ValueError(f"telemetry of case {name!r} is empty")

    def passes_for(name: str) -> pd.DataFrame | None:
        if isinstance(passes, Mapping):
            return passes.get(name, next(iter(passes.values()), None))
        return passes

    art = _articulating_case(cases)
    main = art if art is not None else next(iter(cases))
    if window is None:
        window = default_window(cases[main], passes_for(main))
    window = (float(window[0]), float(window[1]))
    if not window[1] > window[0]:
        raise ValueError(f"window must have end > start, got {window}")

    jobs: dict[str, tuple[Any, tuple]] = {}

    # Figs. 4/5: shared limits so the two cases compare at a glance.
    wins = {n: _window_slice(df, window) for n, df in cases.items()}
    rates = np.concatenate([_arr(w, "body_rate_deg_s") for w in wins.values()])
    rmax = float(np.nanmax(rates)) if np.isfinite(rates).any() else 1.0
    ylim_rate = (0.0, max(0.5, rmax) * 1.12)
    ops_pe = np.concatenate([_arr(w, "pointing_error_deg")[_bool(w, "payload_op")] for w in wins.values()])
    ops_pe = ops_pe[np.isfinite(ops_pe)]
    pe_top = max(1.0, 1.25 * float(ops_pe.max())) if ops_pe.size else 2.0
    pe_top = min(pe_top, 20.0)
    for i, (name, df) in enumerate(cases.items()):
        if name == "fixed":
            fname = "fig4_rate_pointing_fixed.png"
        elif name == "sun_track":
            fname = "fig5_rate_pointing_sun_track.png"
        else:
            fname = f"fig_rate_pointing_{_slug(name)}.png"
        jobs[f"rate_pointing_{name}"] = (_fig_rate_pointing, (
            name, i, _columns(wins[name], _REQUIRED_WINDOW), ylim_rate, (0.0, pe_top), _ops_2sigma(df),
            passes_for(name), window, out / fname))

    # Fig. 6: the articulating case.
    if art is not None:
        df = cases[art]
        cols = tuple(c + f"_{array}" for c in ("theta_deg", "theta_des_deg", "artic_error_deg", "array_sun_angle_deg"))
        _check_columns(df, cols, "Fig. 6", art)
        jobs["articulation"] = (_fig_articulation, (
            art, _columns(wins[art], ("t_s", "slewing", "illumination", *cols)), array, out / "fig6_articulation.png"))

    # Fig. 7 and the map.
    jobs["power_dod"] = (_fig_power, ({n: _columns(df, _POWER_COLS) for n, df in cases.items()}, dod_limit,
                                      out / "fig7_power_dod.png"))
    jobs["ground_track"] = (_fig_ground_track, (main, _columns(cases[main], _TRACK_COLS), targets, passes_for(main),
                                                out / "ground_track.png"))
    return jobs


def figures(cases: Mapping[str, pd.DataFrame], targets: pd.DataFrame | None,
            passes: pd.DataFrame | Mapping[str, pd.DataFrame] | None, out_dir: str | Path,
            window: tuple[float, float] | None = None, *, array: int = 0,
            dod_limit: float = 0.2, executor: Executor | None = None) -> dict[str, Path]:
    """Write the paper's Figs. 4-7 and a ground-track map as PNGs into ``out_dir``.

    ``cases`` maps a case name (``"fixed"``, ``"sun_track"``, or any other) to
    its telemetry DataFrame; ``passes`` is the tracked-pass table (or a dict of
    them by case). ``window`` is the (start, end) in seconds since scenario start
    shown in Figs. 4-6; by default ``default_window`` picks a one-hour
    stretch with the most complete passes, in sunlight. ``array`` picks the
    array of Fig. 6, ``dod_limit`` (fraction) the limit line of Fig. 7.
    ``executor`` (a ``concurrent.futures`` executor, e.g. a process pool)
    renders the figures in parallel; None renders them here, one by one.

    Returns the written paths by key: ``rate_pointing_<case>`` (one per case),
    ``articulation`` (only when a case articulates), ``power_dod`` and
    ``ground_track``.
    """
    jobs = figure_jobs(cases, targets, passes, out_dir, window, array=array, dod_limit=dod_limit)
    if executor is None:
        return {key: fn(*args) for key, (fn, args) in jobs.items()}
    futures = {key: executor.submit(fn, *args) for key, (fn, args) in jobs.items()}
    return {key: f.result() for key, f in futures.items()}


# --------------------------------------------------------------------------- report

_CSS = """
:root { --fg:#1d2329; --muted:#5f6b76; --line:#d8dee4; --accent:#1f5fa8; --bg:#ffffff; --band:#f5f7fa; }
* { box-sizing: border-box; }
body { margin:0; font:15px/1.45 -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif;
       color:var(--fg); background:var(--bg); }
header { background:#14324f; color:#fff; padding:22px 32px 18px; }
header h1 { margin:0 0 4px; font-size:24px; font-weight:600; }
header p { margin:0; color:#c9d6e3; font-size:13px; }
main { max-width:1140px; margin:0 auto; padding:18px 28px 40px; }
h2 { font-size:19px; margin:28px 0 10px; padding-bottom:4px; border-bottom:2px solid var(--line); }
table { border-collapse:collapse; width:100%; font-size:14px; }
th, td { padding:5px 10px; border-bottom:1px solid var(--line); text-align:right; vertical-align:top; }
td { white-space:nowrap; } td:first-child, td.note { white-space:normal; }
th:first-child, td:first-child { text-align:left; }
thead th { background:#e9eef4; font-weight:600; }
tbody tr:nth-child(even) { background:var(--band); }
td.paper { color:#6a4a00; background:rgba(255,214,102,0.12); }
td.note, th.note { text-align:left; color:var(--muted); font-size:12.5px; }
.badge { display:inline-block; min-width:48px; text-align:center; padding:1px 8px; border-radius:10px;
         font-size:12px; font-weight:700; color:#fff; }
.pass { background:#2e8540; } .fail { background:#c0392b; } .na { background:#8a949e; }
figure { margin:18px 0 26px; padding:10px; border:1px solid var(--line); border-radius:6px; background:#fff; }
figure img { display:block; width:100%; height:auto; }
figcaption { margin-top:6px; color:var(--muted); font-size:13.5px; }
figcaption b { color:var(--fg); }
details { border:1px solid var(--line); border-radius:6px; padding:8px 12px; background:var(--band); }
summary { cursor:pointer; font-weight:600; }
pre { overflow:auto; font:12.5px/1.4 "DejaVu Sans Mono", Menlo, Consolas, monospace; margin:10px 0 0; }
.muted { color:var(--muted); font-size:13px; }
.banner { margin:16px 0 4px; padding:10px 14px; border-radius:6px; font-weight:600; border-left:6px solid; }
.banner.bad { background:#fdecea; border-color:#c0392b; color:#7b1d14; }
.banner.warn { background:#fff6e0; border-color:#d99a00; color:#5c4300; }
"""


def _cell(v: Any, fmt) -> str:
    if v is None:
        return "—"
    if isinstance(v, str):
        return html.escape(v)
    f = finite(v)
    if f is None:
        return "—"
    try:
        return html.escape(fmt(f))
    except (TypeError, ValueError):
        return html.escape(str(v))


def _find_key(obj: Any, pattern: str) -> Any:
    """First value in a nested dict/list whose key matches ``pattern`` (regex)."""
    rx = re.compile(pattern)
    stack = [obj]
    while stack:
        o = stack.pop(0)
        if isinstance(o, Mapping):
            for k, v in o.items():
                if isinstance(k, str) and rx.search(k) and finite(v) is not None:
                    return v
            stack.extend(o.values())
        elif isinstance(o, (list, tuple)):
            stack.extend(o)
    return None




def _summary_table(summaries: Mapping[str, Mapping[str, Any]], paper: bool) -> str:
    """Every case side by side; with the paper's 24 h figures beside them when ``paper``."""
    names = list(summaries)
    derived: dict[str, dict[str, Any]] = {n: dict(summaries[n]) for n in names}
    fx = finite(summaries.get("fixed", {}).get("pointing_error_2sigma_deg"))
    if fx and fx > 0:
        for n in names:
            v = finite(summaries[n].get("pointing_error_2sigma_deg"))
            if n != "fixed":
                derived[n]["pointing_ratio"] = v / fx if v is not None else None
    head = "".join(f"<th>{html.escape(_case_label(n))}</th>" for n in names)
    paper_head = "<th>Paper, fixed</th><th>Paper, articulating</th>" if paper else ""
    rows = [f"<thead><tr><th>Quantity</th>{head}{paper_head}<th class='note'>Note</th></tr></thead><tbody>"]
    known = {k for k, _, _ in SUMMARY_ROWS}
    for key, label, fmt in SUMMARY_ROWS:
        if key == "pointing_ratio" and "fixed" not in summaries:
            continue
        cells = "".join(f"<td>{_cell(derived[n].get(key), fmt)}</td>" for n in names)
        pf, pa, src = PAPER.get(key, (None, None, "")) if paper else (None, None, "")
        note = "; ".join(x for x in (src, _NOTES.get(key, "")) if x)
        paper_cells = (f"<td class='paper'>{_cell(pf, fmt)}</td><td class='paper'>{_cell(pa, fmt)}</td>"
                       if paper else "")
        rows.append(f"<tr><td>{html.escape(label)}</td>{cells}{paper_cells}"
                    f"<td class='note'>{html.escape(note)}</td></tr>")
    extra = sorted({k for n in names for k in summaries[n]} - known - set(STATUS_KEYS))
    for key in extra:
        vals = []
        for n in names:
            v = summaries[n].get(key)
            if isinstance(v, (Mapping, list, tuple)):
                vals.append(f"<td>{html.escape(json.dumps(v, default=_json_default))}</td>")
            else:
                vals.append(f"<td>{_cell(v, lambda x: f'{x:.6g}')}</td>")
        paper_cells = "<td class='paper'>—</td><td class='paper'>—</td>" if paper else ""
        rows.append(f"<tr><td><code>{html.escape(key)}</code></td>{''.join(vals)}{paper_cells}"
                    f"<td class='note'></td></tr>")
    rows.append("</tbody>")
    return "<table class='summary'>" + "".join(rows) + "</table>"


def _duration_s(summaries: Mapping[str, Mapping[str, Any]]) -> float | None:
    """The longest simulated duration among the cases [s] (None when no case states it)."""
    durations = [d for d in (finite(s.get("sim_duration_s")) for s in summaries.values()) if d is not None]
    return max(durations) if durations else None


def is_paper_duration(summaries: Mapping[str, Mapping[str, Any]]) -> bool:
    """Whether every case ran the paper's 24 h (only then are its figures a reference)."""
    durations = [finite(s.get("sim_duration_s")) for s in summaries.values()]
    return bool(durations) and all(d is not None and abs(d - PAPER_DURATION_S) <= 1.0 for d in durations)


def _banners(summaries: Mapping[str, Mapping[str, Any]], notes: list[str]) -> list[tuple[str, str]]:
    """What a reader must know before trusting the numbers: (css class, text), worst first."""
    out = []
    for name, s in summaries.items():
        status = s.get("status") or ("interrupted" if s.get("interrupted") else None)
        detail = f": {s['divergence']}" if s.get("divergence") else ""
        if status == "diverged":
            out.append(("bad", f"{_case_label(name)}: the simulation DIVERGED{detail}. The metrics and "
                               "figures cover the run up to the divergence only and are not results."))
        elif status == "interrupted":
            d = finite(s.get("sim_duration_s"))
            out.append(("warn", f"{_case_label(name)}: the run was INTERRUPTED after "
                                f"{'?' if d is None else f'{d / 3600.0:.2f} h'}{detail}; the figures cover "
                                "what was simulated."))
        elif status not in (None, "ok"):
            out.append(("warn", f"{_case_label(name)}: status {status}{detail}."))
    out.extend(("warn", n) for n in notes)
    return sorted(out, key=lambda b: b[0] != "bad")


def _checks(summaries: Mapping[str, Mapping[str, Any]], dod_limit: float) -> list[tuple[str, bool | None, str]]:
    """The sample mission's acceptance figures, evaluated on the articulating case."""
    a = summaries.get("sun_track")
    f = summaries.get("fixed")
    if a is None:
        return []
    pa, pf = finite(a.get("pointing_error_2sigma_deg")), finite((f or {}).get("pointing_error_2sigma_deg"))
    ga, gf = finite(a.get("power_coefficient_mean_sunlit")), finite((f or {}).get("power_coefficient_mean_sunlit"))
    da = finite(a.get("dod_max"))

    def chk(cond, ok):
        return None if not cond else bool(ok)

    out = [
        ("Articulating 2σ pointing error ≤ 0.1°", chk(pa is not None, pa is not None and pa <= 0.1),
         f"{pa:.3f}°" if pa is not None else "—"),
        ("Articulating 2σ pointing ≤ 1.05 × fixed (paper: 1.13×)",
         chk(pa is not None and pf, pa is not None and pf and pa <= 1.05 * pf),
         f"{pa / pf:.3f}×" if pa is not None and pf else "—"),
        ("Articulating sunlit power coefficient ≥ 0.97", chk(ga is not None, ga is not None and ga >= 0.97),
         f"{ga:.4f}" if ga is not None else "—"),
        ("Articulating sunlit power coefficient > fixed",
         chk(ga is not None and gf is not None, ga is not None and gf is not None and ga > gf),
         f"{ga:.4f} vs {gf:.4f}" if ga is not None and gf is not None else "—"),
        (f"Articulating DoD never above {100 * dod_limit:.0f} %",
         chk(da is not None, da is not None and da <= dod_limit + 1e-12),
         f"max {100 * da:.2f} %" if da is not None else "—"),
    ]
    return out


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Mapping):
        return dict(o)
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    return str(o)


def _img_tag(path: Path, alt: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f"<img alt='{html.escape(alt, quote=True)}' src='data:image/png;base64,{data}'>"


def _figure_caption(key: str) -> tuple[str, str]:
    if key.startswith("rate_pointing_"):
        case = key[len("rate_pointing_"):]
        num = {"fixed": "Fig. 4", "sun_track": "Fig. 5"}.get(case, "Fig. 4/5")
        return num, (f"Body rate magnitude and payload pointing error with respect to the true desired "
                     f"trajectory — {_case_label(case)}. Green bands: payload operations; orange bands: "
                     f"slews; dashed line: 2σ over all payload operations of the run.")
    if key in _FIG_CAPTIONS:
        return _FIG_CAPTIONS[key]
    return "Figure", key.replace("_", " ")


def _figure_order(keys: list[str]) -> list[str]:
    def rank(k: str) -> tuple[int, int, str]:
        if k == "rate_pointing_fixed":
            return (0, 0, k)
        if k == "rate_pointing_sun_track":
            return (0, 1, k)
        if k.startswith("rate_pointing_"):
            return (0, 2, k)
        return ({"articulation": 1, "power_dod": 2, "ground_track": 3}.get(k, 4), 0, k)
    return sorted(keys, key=rank)


def write_report(out_dir: str | Path, summaries: Mapping[str, Mapping[str, Any]],
                 figure_paths: Mapping[str, str | Path], scenario: Mapping[str, Any] | None,
                 *, title: str = "heliotrope mission report", notes: Sequence[str] = (),
                 figures_note: str = "No figures.") -> Path:
    """Write ``out_dir/report.html``: one self-contained page, returned as a Path.

    The page opens with what the reader must know first: a diverged or
    interrupted case (``status`` or ``interrupted`` in its summary) and the
    ``notes`` given. It states the simulated duration and holds the summary
    table of every case; for runs of the paper's 24 h the paper's figures
    (2σ pointing 0.55° fixed, 0.62° articulating) stand beside ours, with the
    sample mission's acceptance checks (when a ``sun_track`` case is present).
    Then the figures, embedded as base64 PNG data URIs (``figures_note`` when
    there are none), and the resolved scenario in a collapsible block. No
    external assets: CSS is inline, nothing is fetched.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(summaries)
    scenario = dict(scenario or {})
    lim = finite(_find_key(scenario, r"dod_limit")) or 0.2
    if lim > 1.0:  # given in percent
        lim /= 100.0

    try:
        from importlib.metadata import version
        ver = version("heliotrope")
    except Exception:  # pragma: no cover - not installed as a distribution
        ver = "unknown"
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    duration = _duration_s(summaries)
    dur_txt = f"{duration / 3600.0:.2f} h simulated · " if duration is not None else ""
    paper = is_paper_duration(summaries)
    if paper:
        intro = ("Our 24 h run beside the paper's (Magner, Sec. IV: 525 km SSO, 15:00 LTAN, 24 h). ")
    else:
        run_len = "of unstated length" if duration is None else f"of {duration / 3600.0:.2f} h"
        intro = (f"A run {run_len}. The paper's figures (Magner, Sec. IV) are for 24 h and are shown, "
                 "with the acceptance checks, only beside 24 h runs. ")

    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<header><h1>{html.escape(title)}</h1><p>{dur_txt}cases: "
        f"{html.escape(', '.join(_case_label(n) for n in names) or 'none')} · heliotrope {html.escape(ver)}"
        f" · generated {now}</p></header><main>",
    ]
    for kind, text in _banners(summaries, list(notes)):
        parts.append(f"<div class='banner {kind}'>{html.escape(text)}</div>")
    parts += [
        "<h2>Summary</h2>",
        f"<p class='muted'>{html.escape(intro)}Pointing errors are over payload-operation samples (target "
        "visible, post-slew settle over), against the true desired target direction.</p>",
        _summary_table(summaries, paper) if names else "<p>No summaries.</p>",
    ]
    checks = _checks(summaries, lim) if paper else []
    if checks:
        parts.append("<h2>Acceptance checks</h2><table class='checks'><thead><tr><th>Check</th>"
                     "<th>Value</th><th>Result</th></tr></thead><tbody>")
        for label, ok, val in checks:
            badge = ("<span class='badge na'>n/a</span>" if ok is None else
                     "<span class='badge pass'>PASS</span>" if ok else "<span class='badge fail'>FAIL</span>")
            parts.append(f"<tr><td>{html.escape(label)}</td><td>{html.escape(val)}</td><td>{badge}</td></tr>")
        parts.append("</tbody></table>")

    parts.append("<h2>Figures</h2>")
    if not figure_paths:
        parts.append(f"<p class='muted'>{html.escape(figures_note)}</p>")
    for key in _figure_order(list(figure_paths)):
        num, cap = _figure_caption(key)
        parts.append(f"<figure id='{html.escape(_slug(key), quote=True)}'>"
                     f"{_img_tag(Path(figure_paths[key]), f'{num}: {key}')}"
                     f"<figcaption><b>{html.escape(num)}.</b> {html.escape(cap)}</figcaption></figure>")

    parts.append("<h2>Scenario</h2>")
    scen_json = json.dumps(scenario, indent=2, default=_json_default, ensure_ascii=False)
    parts.append(f"<details><summary>Resolved scenario ({len(scenario)} top-level keys)</summary>"
                 f"<pre>{html.escape(scen_json)}</pre></details>")
    parts.append("</main></body></html>\n")

    path = out / "report.html"
    path.write_text("".join(parts), encoding="utf-8")
    return path
