"""The Dask executor: batches of runs as tasks on a ``dask.distributed`` cluster (an existing
scheduler, a scheduler file, or a throwaway ``LocalCluster``)."""

from __future__ import annotations

import contextlib
import os
import socket
import time
import uuid
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from heliotrope.mc.executor import Executor
from heliotrope.mc.tasks import ERROR_MAX_CHARS, SINGLE_THREAD_ENV, Job, Outcome, Task, run_batch, single_threaded

_SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")
_ADDRESS_FORMS = "tcp://HOST:PORT of a scheduler, an existing scheduler file, or local:N (N >= 1)"


def _local_workers(address: str) -> int:
    """N of ``"local:N"`` (``"local:"``: one per core); ``ValueError`` for anything else."""
    text = address.split(":", 1)[1]
    if not text:
        return os.cpu_count() or 1
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"Dask address {address!r}: local:N needs a whole number of workers N >= 1")
    return n


def _check_address(address: Any) -> None:
    """Rejects an address that cannot name a cluster, before anything connects (quick errors)."""
    if isinstance(address, str) and address.startswith("local:"):
        _local_workers(address)
    elif isinstance(address, str) and address.startswith(_SCHEMES):
        parts = urlsplit(address)
        try:
            port = parts.port
        except ValueError:
            port = None
        if not parts.hostname or (port is None and address.startswith(("tcp://", "tls://"))):
            raise ValueError(f"Dask address {address!r}: expected {_ADDRESS_FORMS}")
    elif isinstance(address, (str, os.PathLike)):
        if not Path(address).is_file():
            raise ValueError(f"Dask address {str(address)!r} is not a scheduler address and no such scheduler "
                             f"file exists: expected {_ADDRESS_FORMS}")
    elif type(address).__name__ != "Client":
        raise TypeError(f"Dask address must be a string or a distributed.Client, found {type(address).__name__}")


def _probe(address: str, timeout_s: float) -> None:
    """Fails at once (``OSError``) when nothing listens at a ``tcp://``/``tls://`` address."""
    if not address.startswith(("tcp://", "tls://")):
        return
    parts = urlsplit(address)
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout_s):
            pass
    except OSError as e:
        raise OSError(f"no Dask scheduler answers at {address} ({e.strerror or e})") from None


class DaskExecutor(Executor):
    """Batches as tasks on a ``dask.distributed`` cluster.

    ``address``: ``"tcp://host:port"`` of a running scheduler, the path of a
    scheduler file (``dask scheduler --scheduler-file``, dask-jobqueue,
    dask-mpi), ``"local:N"`` to start a ``LocalCluster`` of N single-threaded
    worker processes on 127.0.0.1 (closed again by ``close``), or a
    ``distributed.Client``. Tasks are submitted with ``pure=False`` and
    unique keys, so Dask never merges two runs. A batch whose worker dies
    reports each of its runs as a failed attempt (the campaign retries them
    one by one). On a ``LocalCluster`` Dask's own rescheduling is off
    (``allowed-failures = 0``); an external scheduler applies its own
    ``distributed.scheduler.allowed-failures`` first. One batch per worker
    thread is in flight at a time, so a dying worker loses only the batch it
    was computing. The workers need ``heliotrope`` and the runner's module
    importable. (``local:N`` starts processes the way ``multiprocessing``
    does: a script using it needs the ``if __name__ == "__main__":`` guard.)

    A malformed address, ``local:0`` or a missing scheduler file raises
    ``ValueError`` at construction; ``open`` raises ``OSError`` at once when
    nothing listens at a ``tcp://`` address, and ``TimeoutError`` when no
    worker joins within ``connect_timeout_s``.
    """

    def __init__(self, address: Any, *, min_workers: int = 1, connect_timeout_s: float = 60.0) -> None:
        _check_address(address)
        self.address = address
        self.min_workers = min_workers
        self.connect_timeout_s = connect_timeout_s
        self._client = None
        self._cluster = None
        self._own_client = False
        self._futures: dict[Any, list[Task]] = {}
        self._token = uuid.uuid4().hex[:12]
        self._count = 0

    def open(self) -> None:
        if self._client is not None:
            return
        import dask
        import distributed

        addr = self.address
        if isinstance(addr, distributed.Client):
            self._client = addr
        elif isinstance(addr, str) and addr.startswith("local:"):
            n = _local_workers(addr)
            import logging

            env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **SINGLE_THREAD_ENV}
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                                  "distributed.scheduler.worker-saturation": 1.0,
                                  "distributed.nanny.pre-spawn-environ": env}):
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address=None, silence_logs=logging.ERROR, env=dict(SINGLE_THREAD_ENV))
            self._client = distributed.Client(self._cluster)
            self._own_client = True
        elif isinstance(addr, (str, os.PathLike)) and not str(addr).startswith(_SCHEMES):
            self._client = distributed.Client(scheduler_file=str(addr), timeout=self.connect_timeout_s)
            self._own_client = True
        else:
            _probe(addr, min(10.0, self.connect_timeout_s))
            self._client = distributed.Client(addr, timeout=self.connect_timeout_s)
            self._own_client = True
        try:
            self._client.wait_for_workers(self.min_workers, timeout=self.connect_timeout_s)
        except TimeoutError:
            self.close()
            raise TimeoutError(f"no Dask worker joined {self.address} within {self.connect_timeout_s:g} s") from None
        with contextlib.suppress(Exception):
            self._client.run(single_threaded)
        info = self._client.scheduler_info(n_workers=-1) if _accepts_n_workers(self._client) else \
            self._client.scheduler_info()
        self.workers = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        self._workers_checked = time.monotonic()

    @property
    def max_in_flight(self) -> int:
        """One batch per worker thread (re-counted every few seconds, for clusters that scale): a
        worker then holds only the batch it computes, and a worker that dies takes no queued batch with it."""
        if self._client is not None and time.monotonic() - self._workers_checked > 5.0:
            with contextlib.suppress(Exception):
                self.workers = max(1, sum(self._client.nthreads().values()))
            self._workers_checked = time.monotonic()
        return max(1, self.workers)

    @property
    def is_open(self) -> bool:
        return self._client is not None

    def submit(self, job: Job, batch: list[Task]) -> None:
        self.open()
        self._count += 1
        key = f"heliotrope-mc-{self._token}-{self._count}-run{batch[0].run_id}x{len(batch)}-try{batch[0].attempt}"
        fut = self._client.submit(run_batch, job, list(batch), key=key, pure=False, retries=0)
        self._futures[fut] = list(batch)

    def in_flight(self) -> int:
        return len(self._futures)

    def wait(self, timeout: float | None) -> list[Outcome]:
        import distributed

        if not self._futures:
            return []
        try:
            done, _ = distributed.wait(list(self._futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        outcomes: list[Outcome] = []
        for fut in done:
            batch = self._futures.pop(fut)
            if fut.status == "finished":
                outcomes.extend(fut.result())
            else:
                try:
                    exc = fut.exception()
                    why = f"batch lost on the Dask cluster ({type(exc).__name__}: {exc})"
                except Exception as e:  # noqa: BLE001
                    why = f"batch lost on the Dask cluster ({type(e).__name__}: {e})"
                outcomes.extend(Outcome(t.run_id, t.attempt, False, error=why[:ERROR_MAX_CHARS]) for t in batch)
            fut.release()
        return outcomes

    def close(self) -> None:
        for fut in list(self._futures):
            with contextlib.suppress(Exception):
                fut.cancel()
        self._futures.clear()
        if self._client is not None and self._own_client:
            with contextlib.suppress(Exception):
                self._client.close()
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
        self._client = self._cluster = None


def _accepts_n_workers(client: Any) -> bool:
    import inspect

    try:
        return "n_workers" in inspect.signature(client.scheduler_info).parameters
    except (TypeError, ValueError):
        return False


__all__ = ["DaskExecutor"]
