"""Executors: where the runs of a campaign are computed. One small interface (``Executor``),
the in-process ``InlineExecutor``, and ``make_executor``, the CLI's choice between a
local process pool (``LocalExecutor``) and a Dask cluster
(``DaskExecutor``)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from typing import Any

from heliotrope.mc.tasks import Job, Outcome, Task, run_task


class Executor(ABC):
    """Runs batches of tasks; every submitted task yields exactly one ``Outcome``.

    ``open`` starts or connects (idempotent), ``submit`` queues a batch,
    ``wait`` blocks up to ``timeout`` seconds and returns the outcomes that
    finished (possibly none), ``in_flight`` counts the batches not yet fully
    reported, ``close`` releases what ``open`` acquired. Executors are
    context managers.
    """

    workers: int = 1

    @property
    def max_in_flight(self) -> int:
        """How many batches the campaign keeps submitted (default: two per worker)."""
        return 2 * max(1, self.workers)

    #: Most runs per submitted batch (None: the campaign's batch size).
    max_batch: int | None = None

    @property
    def workers_used(self) -> int:
        """How many workers computed (or could compute) runs since the executor was made."""
        return self.workers

    @property
    def is_open(self) -> bool:
        """Whether ``open`` holds resources (processes, a client) that ``close`` would release."""
        return False

    @abstractmethod
    def open(self) -> None: ...

    @abstractmethod
    def submit(self, job: Job, batch: list[Task]) -> None: ...

    @abstractmethod
    def wait(self, timeout: float | None) -> list[Outcome]: ...

    @abstractmethod
    def in_flight(self) -> int: ...

    @abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Executor:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineExecutor(Executor):
    """Runs each batch in the calling process (debugging; a run that kills its process kills the campaign)."""

    workers = 1

    def __init__(self) -> None:
        self._queue: deque[tuple[Job, list[Task]]] = deque()

    def open(self) -> None:
        pass

    def submit(self, job: Job, batch: list[Task]) -> None:
        self._queue.append((job, batch))

    def wait(self, timeout: float | None) -> list[Outcome]:
        if not self._queue:
            return []
        job, batch = self._queue.popleft()
        return [run_task(job, t) for t in batch]

    def in_flight(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        self._queue.clear()



def make_executor(workers: int | None = None, dask: Any = None) -> Executor:
    """The CLI's choice: ``dask`` (an address, a scheduler file or ``local:N``) or a local pool."""
    if dask:
        from heliotrope.mc.dask_executor import DaskExecutor

        return DaskExecutor(dask)
    from heliotrope.mc.local_executor import LocalExecutor

    return LocalExecutor(workers)


__all__ = ["Executor", "InlineExecutor", "make_executor"]
