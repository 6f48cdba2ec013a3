"""The local executor: a pool of worker processes on this machine, each computing one run at a
time and reporting each run as it finishes."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import time
from collections import deque
from typing import Any

from heliotrope.mc.executor import Executor
from heliotrope.mc.tasks import SINGLE_THREAD_ENV, Job, Outcome, Task, resolve_runner, run_task, single_threaded


def _local_worker_entry(fd: int) -> None:  # pragma: no cover - runs in the worker processes
    """Main loop of a ``LocalExecutor`` worker: batches in, one report per run out."""
    from multiprocessing.connection import Connection

    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent handles Ctrl-C and stops us
    single_threaded()
    conn = Connection(fd)
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            job, batch = msg
            with contextlib.suppress(Exception):     # import the runner before the first run's clock starts
                resolve_runner(job.runner)           # (a failure is reported by the run itself)
            for task in batch:
                conn.send(("start", task.run_id))
                conn.send(("done", run_task(job, task)))
    except (EOFError, OSError):
        pass


_WORKER_CODE = ("import sys; from heliotrope.mc.local_executor import _local_worker_entry; "
                "_local_worker_entry(int(sys.argv[1]))")


@dataclasses.dataclass
class _Slot:
    proc: Any                        # subprocess.Popen
    conn: Any                        # multiprocessing.connection.Connection
    spawned: float                   # time.monotonic() at the start of the process
    assigned: deque = dataclasses.field(default_factory=deque)   # (job, batch) sent, in order
    reported: int = 0                # outcomes received for the first assigned batch
    current: int | None = None       # index in that batch of the run being computed
    started: float = 0.0
    timed_out: bool = False
    ever_started: bool = False       # this process began at least one run
    dead: bool = False


def _exit_description(code: int | None) -> str:
    if code is None:
        return "unknown exit status"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class LocalExecutor(Executor):
    """A pool of up to ``workers`` processes on this machine (default: one per core).

    Each worker is a fresh ``python`` process (the parent's ``sys.path`` and
    environment, plus a single-threaded native environment) computing one run
    at a time and reporting each run as it finishes; no ``__main__`` guard is
    needed in scripts, but the runner must be importable. Workers are started
    as work arrives, so a campaign with fewer runs than ``workers`` starts only
    as many processes as it has runs. A worker that dies (killed, crashed)
    costs only the run it was computing one attempt; the rest of its batch is
    requeued and a fresh worker takes its place. ``run_timeout_s`` kills a
    worker whose run takes longer (that run is recorded as a failed attempt).
    Runs are handed out ``batch`` at a time (default 1: the pool streams, so
    workers finish together at the end of a campaign); the campaign's batch
    size still sets the Parquet files.
    """

    def __init__(self, workers: int | None = None, *, run_timeout_s: float | None = None,
                 batch: int | None = 1) -> None:
        if workers is None:
            workers = os.cpu_count() or 1
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be a whole number >= 1 (or None: one per core), found {workers!r}")
        if run_timeout_s is not None and not run_timeout_s > 0:
            raise ValueError(f"run_timeout_s must be > 0 seconds, found {run_timeout_s!r}")
        if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
            raise ValueError(f"batch must be a whole number >= 1, found {batch!r}")
        self.workers = workers
        self.run_timeout_s = run_timeout_s
        self.max_batch = batch
        self._open = False
        self._peak = 0
        self._slots: list[_Slot] = []
        self._first_runs: list[float] = []   # seconds from each worker's start to its first run
        self._queue: deque[tuple[Job, list[Task]]] = deque()
        self._startup_deaths = 0         # workers dead before beginning any run, since the last run began

    def open(self) -> None:
        self._open = True

    @property
    def startup_s(self) -> float:
        """Worker-seconds from each worker's start to its first run (process start, imports)."""
        return sum(self._first_runs)

    @property
    def workers_used(self) -> int:
        """The most worker processes running at once (at most ``workers``)."""
        return self._peak

    @property
    def is_open(self) -> bool:
        return self._open

    def pids(self) -> list[int]:
        """Process ids of the current workers."""
        return [s.proc.pid for s in self._slots]

    def _spawn(self) -> _Slot:
        import socket
        import subprocess
        import sys
        from multiprocessing.connection import Connection

        ours, theirs = socket.socketpair()
        path = [p if p else os.getcwd() for p in sys.path]
        env = {**os.environ, **SINGLE_THREAD_ENV, "PYTHONPATH": os.pathsep.join(path)}
        try:
            proc = subprocess.Popen([sys.executable, "-c", _WORKER_CODE, str(theirs.fileno())],
                                    pass_fds=(theirs.fileno(),), env=env, stdin=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL)
        finally:
            theirs.close()
        return _Slot(proc=proc, conn=Connection(ours.detach()), spawned=time.monotonic())

    def submit(self, job: Job, batch: list[Task]) -> None:
        self.open()
        self._queue.append((job, list(batch)))
        self._dispatch()

    #: Batches sent ahead to a busy worker, so it never waits for this process between runs.
    _PREFETCH = 2

    def _dispatch(self) -> None:
        idle = sum(1 for s in self._slots if not s.assigned and not s.dead)
        while len(self._queue) > idle and len(self._slots) < self.workers:
            self._slots.append(self._spawn())         # a new worker only for work no idle one takes
            idle += 1
        self._peak = max(self._peak, len(self._slots))
        for depth in range(self._PREFETCH):          # idle workers first, then one batch ahead
            for slot in self._slots:
                if len(slot.assigned) == depth and not slot.dead and self._queue:
                    job, batch = self._queue.popleft()
                    slot.assigned.append((job, batch))
                    try:
                        slot.conn.send((job, batch))
                    except OSError:
                        slot.dead = True

    def in_flight(self) -> int:
        return len(self._queue) + sum(len(s.assigned) for s in self._slots)

    def _drain(self, slot: _Slot, outcomes: list[Outcome]) -> None:
        try:
            while slot.conn.poll():
                kind, value = slot.conn.recv()
                if kind == "start":
                    slot.current, slot.started = slot.reported, time.monotonic()
                    if not slot.ever_started:
                        self._first_runs.append(slot.started - slot.spawned)
                    slot.ever_started = True
                    self._startup_deaths = 0
                else:
                    outcomes.append(value)
                    slot.reported += 1
                    slot.current = None
                    if slot.reported == len(slot.assigned[0][1]):
                        slot.assigned.popleft()
                        slot.reported = 0
        except (EOFError, OSError):
            slot.dead = True

        except (EOFError, OSError):
            slot.dead = True

    def _bury(self, i: int, outcomes: list[Outcome]) -> None:
        slot = self._slots[i]
        try:
            code = slot.proc.wait(timeout=5)
        except Exception:  # noqa: BLE001
            slot.proc.kill()
            code = slot.proc.wait()
        if not slot.ever_started and slot.current is None:
            self._startup_deaths += 1
            if self._startup_deaths > 2 * self.workers + 2:
                raise RuntimeError(f"campaign worker processes keep dying before running anything "
                                   f"({_exit_description(code)}): does `python -c 'import heliotrope.mc'` "
                                   "work in this environment?")
        requeue = []
        for k, (job, batch) in enumerate(slot.assigned):
            rest = batch[slot.reported:] if k == 0 else batch
            if k == 0 and slot.current is not None and rest:
                task, rest = rest[0], rest[1:]
                why = (f"run exceeded run_timeout_s = {self.run_timeout_s:g} s" if slot.timed_out else
                       f"worker process died ({_exit_description(code)})")
                outcomes.append(Outcome(task.run_id, task.attempt, False, error=why))
            if rest:
                requeue.append((job, rest))
        self._queue.extendleft(reversed(requeue))
        slot.conn.close()
        self._slots[i] = self._spawn()

    def wait(self, timeout: float | None) -> list[Outcome]:
        from multiprocessing.connection import wait as mp_wait

        if not self.in_flight():
            return []
        self._dispatch()
        if self.run_timeout_s is not None:
            now = time.monotonic()
            for s in self._slots:
                if s.current is not None:
                    left = s.started + self.run_timeout_s - now
                    timeout = left if timeout is None else min(timeout, left)
            timeout = None if timeout is None else max(timeout, 0.0)
        outcomes: list[Outcome] = []
        if not any(s.dead for s in self._slots):
            ready = mp_wait([s.conn for s in self._slots], timeout)
            for s in self._slots:
                if s.conn in ready:
                    self._drain(s, outcomes)
        if self.run_timeout_s is not None:
            now = time.monotonic()
            for s in self._slots:
                if s.current is not None and not s.dead and now - s.started > self.run_timeout_s:
                    s.timed_out = s.dead = True
                    s.proc.kill()
        for i, s in enumerate(self._slots):
            if s.dead or s.proc.poll() is not None:
                self._drain(s, outcomes)
                self._bury(i, outcomes)
        self._dispatch()
        return outcomes

    def close(self) -> None:
        for s in self._slots:
            with contextlib.suppress(Exception):
                s.conn.send(None)
        deadline = time.monotonic() + 2.0
        for s in self._slots:
            try:
                s.proc.wait(timeout=max(0.01, deadline - time.monotonic()))
            except Exception:  # noqa: BLE001
                s.proc.kill()
                with contextlib.suppress(Exception):
                    s.proc.wait(timeout=5)
            with contextlib.suppress(Exception):
                s.conn.close()
        self._slots = []
        self._queue.clear()
        self._open = False


__all__ = ["LocalExecutor"]
