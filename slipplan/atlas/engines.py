"""Where atlas jobs run: local worker processes, or a Dask distributed cluster.

Both engines have one interface: ``with engine: futures = engine.submit_all(calls)``, then
``for future, result in engine.as_completed(futures)`` yields each job's
:class:`~slipplan.atlas.job.JobResult` (or the exception that stopped it) as soon as it
finishes, and ``engine.cancel(futures)`` drops whatever has not finished.

* :class:`LocalEngine`: a :class:`~concurrent.futures.ProcessPoolExecutor` of ``spawn``-started
  processes that live for the whole run (casadi, IPOPT and placo hold native state a forked
  child must not inherit). Workers exit at once on Ctrl-C (they write nothing: the driver is
  the only writer); a worker that dies breaks the pool: a new pool runs the unfinished jobs
  again (at most :data:`POOL_RESTARTS` times per run).
* :class:`DaskEngine`: a ``distributed.Client`` connected to a running scheduler. Dask's
  workers are long-lived processes that run many tasks each; the scheduler re-runs the task of
  a worker that is lost mid-job on another worker (up to its ``allowed-failures``, 3 by
  default, after which the job is reported interrupted); :meth:`DaskEngine.cancel` removes the
  run's tasks from the cluster. A task already executing cannot be stopped inside its thread:
  it finishes on its worker and its result is discarded, so nothing reaches the atlas folder.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import signal
import uuid
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from types import ModuleType
from typing import Any

from slipplan.errors import MissingExtra, ParameterError

#: The engines ``--engine`` accepts.
ENGINES = ("local", "dask")
#: pip command that installs the atlas's optional dependencies.
INSTALL_HINT = "pip install 'slipplan[atlas]'"

#: New local process pools a run may start after a worker died.
POOL_RESTARTS = 3
#: A call: (job name, function, positional arguments).
Call = tuple[str, Any, tuple[Any, ...]]


def _worker_init() -> None:
    """Local worker start-up: leave at once on Ctrl-C (the driver writes, workers do not)."""
    signal.signal(signal.SIGINT, lambda signum, frame: os._exit(130))


class LocalEngine:
    """Jobs in local ``spawn``-started worker processes that live for the whole run.

    A worker process that dies (killed, out of memory, a crash in native code) breaks a
    process pool and every job it had not finished; the engine then starts a new pool and
    submits those jobs again, at most :data:`POOL_RESTARTS` times per run (after that they are
    reported lost, and a rerun resumes them).

    Args:
        workers: Number of worker processes (>= 1).
    """

    name = "local"

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ParameterError("workers", workers, "an integer >= 1")
        self.workers = workers
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._calls: dict[Any, Call] = {}  # the caller's future -> its call
        self._current: dict[Any, Any] = {}  # the caller's future -> the one running it now
        self.restarts = 0

    def _new_pool(self) -> concurrent.futures.ProcessPoolExecutor:
        context = multiprocessing.get_context("spawn")
        return concurrent.futures.ProcessPoolExecutor(
            self.workers, mp_context=context, initializer=_worker_init
        )

    def __enter__(self) -> LocalEngine:
        self._pool = self._new_pool()
        self.restarts = 0
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def submit_all(self, calls: Sequence[Call]) -> dict[Any, str]:
        """Submit every call; returns future -> job name."""
        if self._pool is None:
            raise RuntimeError("use the engine as a context manager")
        out = {}
        for call in calls:
            name, fn, args = call
            future = self._pool.submit(fn, *args)
            self._calls[future], self._current[future] = call, future
            out[future] = name
        return out

    def as_completed(self, futures: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """``(future, result or exception)`` as each finishes (the futures of
        :meth:`submit_all`, also for a job that ran again in a new pool)."""
        waiting = {self._current[f]: f for f in futures}
        while waiting:
            lost = []
            for running in concurrent.futures.as_completed(list(waiting)):
                original = waiting.pop(running)
                try:
                    yield original, running.result()
                except BrokenProcessPool:
                    lost.append(original)
                except Exception as exc:  # a pickling error: the job is lost
                    yield original, exc
            if lost and self.restarts >= POOL_RESTARTS:
                for original in lost:
                    yield original, BrokenProcessPool(f"{POOL_RESTARTS} worker pools broke")
            elif lost:
                self.restarts += 1
                if self._pool is not None:
                    self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()
                for original in lost:
                    _, fn, args = self._calls[original]
                    running = self._pool.submit(fn, *args)
                    self._current[original], waiting[running] = running, original

    def cancel(self, futures: Iterable[Any]) -> None:
        """Cancel the futures that have not started (running ones end with their worker)."""
        for future in futures:
            self._current.get(future, future).cancel()


class DaskEngine:
    """Jobs on a Dask distributed cluster.

    Args:
        scheduler: The scheduler's address (``tcp://host:8786``), or a ``distributed.Client``
            or cluster object (tests pass a ``LocalCluster``).

    Raises:
        MissingExtra: ``distributed`` is not installed.
    """

    name = "dask"

    def __init__(self, scheduler: Any) -> None:
        if isinstance(scheduler, str) and not scheduler.strip():
            raise ParameterError("scheduler", scheduler, "a scheduler address, tcp://HOST:PORT")
        self._distributed = import_extra("distributed")
        self.scheduler = scheduler
        self._client: Any = None
        self._own_client = False
        self._run = uuid.uuid4().hex[:8]
        self._submitted = 0  # calls submitted so far (a serial number in each task key)

    def __enter__(self) -> DaskEngine:
        distributed = self._distributed
        if isinstance(self.scheduler, distributed.Client):
            self._client = self.scheduler
        else:
            try:
                self._client = distributed.Client(self.scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(
                    "--scheduler", str(self.scheduler), "the address of a running Dask scheduler"
                ) from exc
            self._own_client = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._own_client and self._client is not None:
            self._client.close()
        self._client = None

    def submit_all(self, calls: Sequence[Call]) -> dict[Any, str]:
        """Submit every call as one task with a unique key; returns future -> job name.

        A key is never used twice in a run (a serial number in it): Dask gives a new task
        with the key of a finished one that task's result, so a job's replay submitted under
        the job's name would get the job's result back.
        """
        client = self._client
        out = {}
        for name, fn, args in calls:
            self._submitted += 1
            key = f"slipplan-atlas-{self._run}-{self._submitted}-{name}"
            out[client.submit(fn, *args, key=key, pure=False, retries=0)] = name
        return out

    def as_completed(self, futures: Iterable[Any]) -> Iterator[tuple[Any, Any]]:
        """``(future, result or exception)`` as each finishes on the cluster."""
        # results are gathered in batches as they complete, not one round trip per job
        completed = self._distributed.as_completed(
            list(futures), with_results=True, raise_errors=False
        )
        for future, result in completed:
            if future.status == "finished":
                yield future, result
            else:  # KilledWorker, CancelledError: the job is lost
                yield future, result if isinstance(result, BaseException) else future.exception()

    def cancel(self, futures: Iterable[Any]) -> None:
        """Remove the run's tasks from the cluster (pending ones never start)."""
        futures = list(futures)
        if self._client is not None and futures:
            self._client.cancel(futures, force=True)


def make_engine(
    name: str, *, workers: int | None = None, scheduler: Any = None
) -> LocalEngine | DaskEngine:
    """The engine ``name`` (:data:`ENGINES`), checked before any work starts.

    Raises:
        ParameterError: An unknown engine, ``--scheduler`` missing for dask (or given for
            local), or bad ``workers``.
        MissingExtra: The engine's package is not installed.
    """
    if name == "local":
        if scheduler is not None:
            raise ParameterError("--scheduler", scheduler, "no scheduler with --engine local")
        from slipplan.batch import default_workers

        return LocalEngine(default_workers() if workers is None else workers)
    if name == "dask":
        if scheduler is None:
            raise ParameterError("--scheduler", None, "a scheduler address with --engine dask")
        if workers is not None:
            raise ParameterError("--workers", workers, "no --workers with --engine dask")
        return DaskEngine(scheduler)
    raise ParameterError("--engine", name, f"one of {', '.join(ENGINES)}")


def import_extra(module: str) -> ModuleType:
    """Import an optional dependency of the atlas, or raise :class:`MissingExtra`."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtra(module, INSTALL_HINT) from exc
