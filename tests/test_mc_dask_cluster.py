"""A campaign on a Dask scheduler and two workers started as separate processes on 127.0.0.1,
as one would point ``heliotrope mc --dask`` at an existing cluster."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROOT

if str(ROOT) not in sys.path:          # `tests.mc_fake` is imported by its dotted path, here and in workers
    sys.path.insert(0, str(ROOT))

from heliotrope import mc  # noqa: E402
from tests import mc_fake  # noqa: E402


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + 15
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.fixture
def cluster(tmp_path):
    """``dask scheduler`` + 2 x ``dask worker``, each in its own process group; yields the scheduler file."""
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT), **mc.SINGLE_THREAD_ENV}
    dask = [sys.executable, "-m", "dask"]
    kw = dict(env=env, cwd=tmp_path, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], **kw)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists():
            assert procs[0].poll() is None, "dask scheduler exited"
            assert time.monotonic() < deadline, "dask scheduler did not start"
            time.sleep(0.1)
        for i in range(2):
            procs.append(subprocess.Popen([*dask, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                                           "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}"], **kw))
        yield sched_file
    finally:
        _stop(procs)
    assert all(p.poll() is not None for p in procs)


def test_campaign_on_an_external_scheduler_and_two_workers(tmp_path, cluster):
    markers = tmp_path / "markers"
    markers.mkdir()
    s = mc_fake.scenario(sleep_s=0.05, marker_dir=str(markers))
    n = 12
    address = json.loads(cluster.read_text())["address"]
    assert address.startswith("tcp://127.0.0.1:")
    ex = mc.DaskExecutor(address, min_workers=2)
    try:
        df = mc.run_campaign(s, n, executor=ex, seed=5, runner=mc_fake.RUNNER, batch_size=1, out=tmp_path / "c")
        assert ex.workers == 2
    finally:
        ex.close()
    assert sorted(df["run_id"]) == list(range(n)) and (df["status"] == "ok").all()
    ref = mc.run_campaign(mc_fake.scenario(sleep_s=0.0), n, executor=mc.InlineExecutor(), seed=5,
                          runner=mc_fake.RUNNER)
    for k in mc.SUMMARY_KEYS:
        if k != "wall_time_s":
            assert np.array_equal(df[k].to_numpy().view(np.uint64), ref[k].to_numpy().view(np.uint64)), k
    pids = {pid for pids in mc_fake.calls(markers).values() for pid in pids}
    assert len(pids) == 2, pids                            # both workers computed runs
    assert os.getpid() not in pids

    # the scheduler file names the cluster as well (dask-jobqueue, dask-mpi, --scheduler-file)
    more = mc.run_campaign(s, 2, executor=mc.DaskExecutor(str(cluster)), seed=5, runner=mc_fake.RUNNER)
    assert list(more["seed"]) == list(df["seed"][:2]) and (more["status"] == "ok").all()
