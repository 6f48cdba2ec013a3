"""The summary metrics of a mission run (the ``summary.json`` keys): a label and a formatter for
each, shared by the command line's tables, ``report.html`` and the notebook displays, and a small
HTML table writer for the latter. No plotting or dataframe library is imported here."""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any


def _pct(v: float) -> str:
    return f"{100.0 * v:.1f} %"


def _hours(v: float) -> str:
    return f"{v / 3600.0:.2f} h"


#: Rows of the summary tables, in order: (key, label, formatter of a finite value).
METRICS: list[tuple[str, str, Callable[[float], str]]] = [
    ("pointing_error_2sigma_deg", "Payload pointing error, 2σ (payload ops)", lambda v: f"{v:.3f}°"),
    ("pointing_error_max_deg", "Payload pointing error, max (payload ops)", lambda v: f"{v:.3f}°"),
    ("pointing_ratio", "Pointing 2σ, articulating / fixed", lambda v: f"{v:.2f}×"),
    ("pointing_error_2sigma_sunlit_deg", "Payload pointing error, 2σ (payload ops, sunlit)", lambda v: f"{v:.3f}°"),
    ("pointing_error_2sigma_eclipse_deg", "Payload pointing error, 2σ (payload ops, eclipse)", lambda v: f"{v:.3f}°"),
    ("pointing_knowledge_error_2sigma_deg", "Pointing knowledge error, 2σ (true vs estimated payload axis)", lambda v: f"{v:.4f}°"),
    ("pointing_control_error_2sigma_deg", "Pointing control error, 2σ (estimated axis vs reference)", lambda v: f"{v:.4f}°"),
    ("attitude_knowledge_error_2sigma_deg", "Attitude knowledge error, 2σ", lambda v: f"{v:.4f}°"),
    ("estimator_3sigma_containment", "Estimator error inside 3σ, all axes", _pct),
    ("star_tracker_valid_fraction", "Star tracker valid (not in a keep-out)", _pct),
    ("array_sun_angle_mean_deg", "Array-to-Sun angle, mean (sunlit)", lambda v: f"{v:.2f}°"),
    ("power_coefficient_mean_sunlit", "Power coefficient γ, mean (sunlit)", lambda v: f"{v:.4f}"),
    ("energy_generated_wh", "Energy generated", lambda v: f"{v:,.1f} Wh"),
    ("dod_max", "Battery depth of discharge, max", _pct),
    ("dod_min", "Battery depth of discharge, min", _pct),
    ("dod_max_after_first_orbit", "Battery depth of discharge, max after the first orbit", _pct),
    ("payload_duty_cycle", "Payload duty cycle", _pct),
    ("slew_count", "Slews", lambda v: f"{int(v):d}"),
    ("max_body_rate_deg_s", "Body rate, max", lambda v: f"{v:.3f} °/s"),
    ("max_slew_rate_deg_s", "Slew rate, max", lambda v: f"{v:.3f} °/s"),
    ("array_steps", "Array drive steps commanded", lambda v: f"{int(v):,d}"),
    ("drive_missed_steps", "Array drive full steps missed", lambda v: f"{int(v):,d}"),
    ("drive_torque_max_nm", "Array drive torque, max", lambda v: f"{v:.3f} N·m"),
    ("joint_substeps_mean", "Joint sub-steps per dynamics step, mean", lambda v: f"{v:.2f}"),
    ("wheel_momentum_max_nms", "Wheel momentum, max", lambda v: f"{v:.4f} N·m·s"),
    ("sim_duration_s", "Simulated duration", _hours),
    ("wall_time_s", "Wall time", lambda v: f"{v:.2f} s"),
]

_BY_KEY = {key: (label, fmt) for key, label, fmt in METRICS}

#: Keys of a case's summary that describe the run rather than measure it.
STATUS_KEYS = ("status", "interrupted", "divergence")


def finite(v: Any) -> float | None:
    """``v`` as a float when it is a finite number (not a bool), else None."""
    if isinstance(v, bool) or v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def label(key: str) -> str:
    """The readable name of a metric (the key itself for one without a label)."""
    return _BY_KEY.get(key, (key, None))[0]


def format_value(key: str, value: Any) -> str:
    """A metric's value with its unit, ``"—"`` when undefined (None, NaN); strings as they are."""
    if isinstance(value, str):
        return value
    f = finite(value)
    if f is None:
        return "—"
    fmt = _BY_KEY.get(key, (None, lambda x: f"{x:.6g}"))[1]
    try:
        return fmt(f)
    except (TypeError, ValueError):
        return str(value)


def ordered_keys(summaries: Iterable[Mapping[str, Any]]) -> list[str]:
    """The metric keys of ``summaries``: the labelled ones in table order, then the others sorted."""
    present = {k for s in summaries for k in s}
    return [k for k, _, _ in METRICS if k in present] + sorted(present - set(_BY_KEY))


def html_table(header: Sequence[str], rows: Iterable[Sequence[str]], caption: str | None = None) -> str:
    """A small HTML table (every cell escaped), for ``_repr_html_``."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def summary_html(summaries: Mapping[str, Mapping[str, Any]], caption: str | None = None) -> str:
    """The metrics of one or more cases side by side, as an HTML table."""
    names = list(summaries)
    rows = [[label(k), *(format_value(k, summaries[n].get(k)) for n in names)]
            for k in ordered_keys(summaries.values()) if k not in STATUS_KEYS]
    return html_table(["metric", *names], rows, caption)


def result_html(result: Any) -> str:
    """A mission result (``case``, ``summary``, ``interrupted``) as an HTML table: Jupyter's display."""
    status = getattr(result, "status", None) or ("interrupted" if result.interrupted else "ok")
    n = len(getattr(result, "telemetry", ()))
    return summary_html({result.case: result.summary}, f"Mission result: case {result.case}, {status}, "
                                                      f"{n} telemetry samples")


__all__ = ["METRICS", "STATUS_KEYS", "finite", "format_value", "html_table", "label", "ordered_keys", "result_html", "summary_html"]
