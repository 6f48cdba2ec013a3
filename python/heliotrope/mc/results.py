"""The frame ``run_campaign`` returns: the rows of a campaign (a pandas
DataFrame) that Jupyter displays as the campaign's summary."""

from __future__ import annotations

import pandas as pd

from heliotrope import metrics
from heliotrope.mc.report import fmt
from heliotrope.mc.stats import KEY_METRICS, campaign_stats


class CampaignResults(pd.DataFrame):
    """One row per run (``run_id``, ``seed``, ``status``, ``error``, ``attempts``, the sampled
    dispersion values and every metric), with ``attrs["campaign"]`` (timings, counts).

    A plain DataFrame in every respect but its notebook display, which is the campaign's
    summary: runs ok and failed, throughput, and each key metric's mean and 2/3-sigma values
    across the successful runs. Operations on it (``head``, selections) give plain frames.
    """

    @property
    def _constructor(self):
        return pd.DataFrame

    def _repr_html_(self) -> str:
        n_ok = int((self["status"] == "ok").sum()) if len(self) else 0
        c = self.attrs.get("campaign", {})
        caption = f"Monte Carlo campaign: {len(self)} runs, {n_ok} ok, {len(self) - n_ok} failed"
        rate = metrics.finite(c.get("runs_per_minute"))
        if rate is not None:
            caption += f"; {rate:.1f} runs/min on {c.get('workers')} workers"
        stats = campaign_stats(self)
        rows = []
        for key, worse in KEY_METRICS.items():
            s = stats.get(key)
            if not s or not s["n"]:
                continue
            rows.append([metrics.label(key), worse, str(s["n"]), fmt(s["mean"]), fmt(s["2sigma"]["value"]),
                         fmt(s["3sigma"]["value"])])
        return metrics.html_table(["metric", "worse", "runs", "mean", "2-sigma", "3-sigma"], rows, caption)


__all__ = ["CampaignResults"]
