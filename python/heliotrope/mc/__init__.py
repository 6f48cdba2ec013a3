"""Monte Carlo campaigns: reproducible dispersions over the mission runner.

A campaign runs one scenario ``runs`` times, each time with the truth
dispersed by the scenario's ``[[dispersion]]`` tables, and collects one row
per run (``run_id``, ``seed``, ``status``, ``error``, ``attempts``, the sampled
dispersion values, and every ``summary.json`` metric) in a Parquet dataset
``OUT/runs/``::

    [[dispersion]]
    path = "spacecraft.body[0].inertia_kg_m2"   # a key path into the scenario
    kind = "scale_normal"                       # value * (1 + sigma z), element-wise
    sigma = 0.05
    symmetric = true                            # one draw per (i, j) = (j, i) pair

The modules of the package, each re-exported here:

* ``dispersions``: the dispersion kinds, their checks, the
  run seeds and how a sample is applied (``paths``: key paths);
* ``campaign``: ``run_campaign``, the campaign loop;
* ``executor``, ``local_executor``,
  ``dask_executor``: where runs are computed (a local
  process pool, the default, one per core; a Dask cluster; in-process);
* ``tasks``: the units of work and what a worker does;
* ``store``: ``campaign.json`` and ``runs/*.parquet``,
  ``read_results`` and ``replay_case``;
* ``stats`` and ``report``: statistics
  across runs and the campaign report;
* ``results``: the frame returned by ``run_campaign``.

Reproducibility: run ``i``'s seed is ``run_seed(campaign_seed, i)``, a pure
function (numpy ``SeedSequence(campaign_seed, spawn_key=(i,))``); each
dispersion draws from its own stream of that seed, keyed by its path. Results
therefore do not depend on the executor, the worker count or the order of
completion. The run seed is also passed to the runner (``seed=``) for its noise.

A run that raises, or whose worker process dies, is retried once and then
recorded with ``status = "failed"`` and its error; it never aborts the
campaign. Rows are written as runs finish, one Parquet file per batch,
atomically (temporary file + rename), so a killed campaign resumed with
``resume=True`` recomputes nothing that was saved and duplicates nothing.
"""

from heliotrope.mc.campaign import (MAX_ATTEMPTS, MAX_RUNS, CampaignProgress, _mission_validator, load_scenario,
                                    run_campaign)
from heliotrope.mc.dask_executor import DaskExecutor
from heliotrope.mc.dispersions import Dispersion, apply_sample, parse_dispersions, run_seed, sample_run
from heliotrope.mc.errors import CampaignMismatch
from heliotrope.mc.executor import Executor, InlineExecutor, make_executor
from heliotrope.mc.local_executor import LocalExecutor
from heliotrope.mc.paths import parse_path
from heliotrope.mc.report import fmt as _fmt, write_report
from heliotrope.mc.results import CampaignResults
from heliotrope.mc.stats import KEY_METRICS, SUMMARY_KEYS, campaign_stats, quantile_ci, worst_runs
from heliotrope.mc.store import ReplayCase, read_results, replay_case
from heliotrope.mc.tasks import DEFAULT_RUNNER, SINGLE_THREAD_ENV, Job, Outcome, Task

__all__ = [
    "DEFAULT_RUNNER", "SUMMARY_KEYS", "KEY_METRICS", "Dispersion", "Executor", "LocalExecutor",
    "DaskExecutor", "InlineExecutor", "CampaignProgress", "make_executor", "parse_dispersions",
    "run_seed", "sample_run", "apply_sample", "run_campaign", "read_results", "replay_case",
    "campaign_stats", "write_report", "load_scenario", "CampaignMismatch", "CampaignResults", "ReplayCase",
    "quantile_ci", "worst_runs", "parse_path", "Job", "Task", "Outcome", "SINGLE_THREAD_ENV", "MAX_ATTEMPTS",
    "MAX_RUNS",
]
