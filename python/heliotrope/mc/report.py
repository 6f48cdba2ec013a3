"""The campaign report: ``OUT/report/`` with ``report.md``, ``stats.json`` and one histogram and
empirical CDF per key metric."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from heliotrope.mc.stats import KEY_METRICS, SIGMA_LEVELS, campaign_stats, worst_runs
from heliotrope.mc.store import atomic_write_bytes, campaign_meta, read_results


def fmt(v: Any) -> str:
    """A statistic for a table: 6 significant digits, "n/a" for a missing bound."""
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_report(out: str | os.PathLike, *, confidence: float = 0.95) -> Path:
    """``out/report/``: ``report.md``, ``stats.json`` and one histogram + empirical CDF PNG per key
    metric; the worst runs with their seeds and the failed runs with their errors. Returns the
    path of ``report.md``."""
    from matplotlib.figure import Figure      # no pyplot: no global state, no GUI backend

    out = Path(out)
    meta = campaign_meta(out)
    df = read_results(out)
    rdir = out / "report"
    rdir.mkdir(parents=True, exist_ok=True)
    stats = campaign_stats(df, confidence)
    n_ok = int((df["status"] == "ok").sum()) if len(df) else 0
    n_failed = int((df["status"] == "failed").sum()) if len(df) else 0
    plots = []
    for key in KEY_METRICS:
        if key not in df.columns:
            continue
        x = df.loc[df["status"] == "ok", key].to_numpy(dtype=float)
        x = x[np.isfinite(x)]
        if not len(x):
            continue
        fig = Figure(figsize=(9, 3.4))
        ax_h, ax_c = fig.subplots(1, 2)
        ax_h.hist(x, bins=max(5, min(50, int(np.sqrt(len(x))) * 2)), color="#4477aa", edgecolor="white")
        ax_h.set_xlabel(key)
        ax_h.set_ylabel("runs")
        xs = np.sort(x)
        ax_c.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post", color="#4477aa")
        ax_c.set_xlabel(key)
        ax_c.set_ylabel("empirical CDF")
        for name, style in (("2sigma", "--"), ("3sigma", ":")):
            s = stats[key].get(name)
            if s:
                for ax in (ax_h, ax_c):
                    ax.axvline(s["value"], color="#cc3311", ls=style, lw=1.2,
                               label=f"{name.replace('sigma', '-sigma')} ({s['quantile'] * 100:.2f} %)")
        ax_c.legend(fontsize=7, loc="lower right")
        ax_c.grid(alpha=0.3)
        fig.suptitle(f"{key}: {len(x)} runs (worse: {KEY_METRICS[key]})", fontsize=10)
        fig.tight_layout()
        png = rdir / f"{key}.png"
        fig.savefig(png, dpi=110)
        plots.append(png.name)

    lines = [
        f"# Monte Carlo campaign report: {out.name}", "",
        f"* runs recorded: {len(df)} of {meta.get('runs')} ({n_ok} ok, {n_failed} failed)",
        f"* campaign seed {meta.get('campaign_seed')}, hours {meta.get('hours')}, runner `{meta.get('runner')}`",
        f"* scenario sha256 `{meta.get('scenario_sha256')}`, heliotrope {meta.get('heliotrope_version')}",
        f"* 2-sigma / 3-sigma values: the {100 * SIGMA_LEVELS['2sigma']:.2f} % / "
        f"{100 * SIGMA_LEVELS['3sigma']:.2f} % quantiles across runs on the worse side of each metric, "
        f"with {100 * confidence:g} % distribution-free (order-statistic) confidence intervals; "
        "n/a: too few runs for that bound.", "",
        "## Statistics across runs", "",
        "| metric | worse | n | mean | std | min | max | 2-sigma [CI] | 3-sigma [CI] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for key, s in stats.items():
        if not s["n"]:
            lines.append(f"| {key} | {s['worse']} | 0 | | | | | | |")
            continue
        cells = [f"{fmt(s[name]['value'])} [{fmt(s[name]['ci_low'])}, {fmt(s[name]['ci_high'])}]"
                 for name in SIGMA_LEVELS]
        lines.append(f"| {key} | {s['worse']} | {s['n']} | {fmt(s['mean'])} | {fmt(s['std'])} | "
                     f"{fmt(s['min'])} | {fmt(s['max'])} | {cells[0]} | {cells[1]} |")
    lines += ["", "## Worst runs", "", f"Replay one with `heliotrope run --mc-run {out} ID`.", ""]
    worst_json: dict[str, list] = {}
    for key in KEY_METRICS:
        if key not in df.columns or not stats.get(key, {}).get("n"):
            continue
        w = worst_runs(df, key)
        worst_json[key] = [{"run_id": int(r.run_id), "seed": int(r.seed), "value": float(getattr(r, key))}
                           for r in w.itertuples()]
        lines.append(f"* **{key}** ({KEY_METRICS[key]} is worse): " + ", ".join(
            f"run {e['run_id']} (seed {e['seed']}): {fmt(e['value'])}" for e in worst_json[key]))
    failed_rows = df[df["status"] == "failed"] if len(df) else df
    lines += ["", f"## Failed runs ({len(failed_rows)})", ""]
    for r in failed_rows.itertuples():
        lines.append(f"* run {r.run_id} (seed {r.seed}, {r.attempts} attempts): {r.error}")
    if plots:
        lines += ["", "## Distributions", ""] + [f"![{p}]({p})" for p in plots]
    report = rdir / "report.md"
    atomic_write_bytes(report, ("\n".join(lines) + "\n").encode())
    atomic_write_bytes(rdir / "stats.json", json.dumps(
        {"runs": len(df), "ok": n_ok, "failed": n_failed, "stats": stats, "worst": worst_json,
         "failed_runs": [{"run_id": int(r.run_id), "seed": int(r.seed), "error": r.error}
                         for r in failed_rows.itertuples()]}, indent=1, allow_nan=True).encode())
    return report


__all__ = ["fmt", "write_report"]
