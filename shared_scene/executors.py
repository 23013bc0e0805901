"""Where independent jobs run, behind one small interface (:class:`Executor`): :meth:`Executor.map` yields
``(index, result)`` of ``fn(item)`` as each finishes, in any order; :attr:`Executor.workers` says how many run at once.

- :class:`LocalExecutor`: in this process (``processes=0``, the default), or in a pool of spawned processes;
- :class:`DaskExecutor`: a ``dask.distributed`` cluster at ``tcp://HOST:PORT``, or ``"local"`` for a
  ``LocalCluster`` on this machine, through futures and ``as_completed`` (dask is imported only then). A scheduler
  that does not answer within :data:`CONNECT_SECONDS` is a :class:`ClaybenchError`, not a hang.

Its users: a reference set's seeds (:func:`offline.render_reference`) and a tune's trials (:mod:`tuning.search`);
each job is a module-level function of a picklable item, so it runs the same whichever executor runs it.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Protocol, runtime_checkable

from .errors import ClaybenchError

CONNECT_SECONDS = 10.0


@runtime_checkable
class Executor(Protocol):
    """The interface every executor offers (module docstring)."""

    workers: int

    def map(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        """``(index, fn(item))`` for each of ``items``, as each finishes, in any order."""

    def close(self) -> None:
        """Release the workers."""

    def describe(self) -> str:
        """Where the jobs run, for messages."""


class LocalExecutor:
    """Jobs in this process, or in ``processes`` spawned worker processes (each imports the project afresh)."""

    def __init__(self, processes: int = 0):
        self.workers = max(1, processes)
        self._pool = None
        if processes > 0:
            self._pool = ProcessPoolExecutor(processes, mp_context=multiprocessing.get_context("spawn"))

    def map(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        if self._pool is None:
            for i, item in enumerate(items):
                yield i, fn(item)
            return
        futures = {self._pool.submit(fn, item): i for i, item in enumerate(items)}
        for future in as_completed(futures):
            yield futures[future], future.result()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()

    def describe(self) -> str:
        return "this process" if self._pool is None else f"{self.workers} local processes"


class DaskExecutor:
    """Jobs on a Dask cluster: ``address`` ``tcp://HOST:PORT`` of a running scheduler, or ``"local"`` for a
    ``LocalCluster`` of ``local_workers`` single-threaded worker processes."""

    LOCAL_WORKERS = 2

    def __init__(self, address: str, local_workers: int = LOCAL_WORKERS):
        from dask.distributed import Client, LocalCluster

        self.address = address
        self._cluster = None
        try:
            if address == "local":
                self._cluster = LocalCluster(
                    n_workers=local_workers, threads_per_worker=1, processes=True, dashboard_address=None
                )
                self._client = Client(self._cluster, timeout=CONNECT_SECONDS)
            else:
                self._client = Client(address, timeout=CONNECT_SECONDS)
        except (OSError, TimeoutError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise ClaybenchError(
                f"--scheduler {address}: no Dask scheduler answered within {CONNECT_SECONDS:g} s ({exc})"
            ) from None
        self.workers = max(1, sum(self._client.nthreads().values()))

    def map(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, object]]:
        from dask.distributed import as_completed as dask_completed

        futures = {self._client.submit(fn, item, pure=False): i for i, item in enumerate(items)}
        for future in dask_completed(futures):
            yield futures[future], future.result()

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def describe(self) -> str:
        return f"Dask at {self.address} ({self.workers} workers)"


def executor(scheduler: str | None = None, processes: int = 0) -> Executor:
    """The executor a command asks for: Dask at ``scheduler`` when given, else local."""
    return LocalExecutor(processes) if scheduler is None else DaskExecutor(scheduler)
