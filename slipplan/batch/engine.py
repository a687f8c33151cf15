"""The batch engine: the folder, its manifest, the worker pool and resume (internal).

The worker side of a job and its done marker are :mod:`slipplan.batch.worker`; the folder's
lock is :mod:`slipplan.batch.lock`.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import pickle
import secrets
import signal
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from pathlib import Path
from typing import Any, TextIO

from slipplan._io import remove_stale_temporaries
from slipplan.batch.jobs import Job
from slipplan.batch.lock import output_folder_lock
from slipplan.batch.report import (
    BatchSummary,
    JobRecord,
    Outcome,
    Progress,
    write_atomic,
    write_summary,
)
from slipplan.batch.worker import RunLike, read_done, run_job, undiagnosed, worker_init
from slipplan.errors import OutputError, ParameterError

_MANIFEST = "batch.json"


def default_workers() -> int:
    """``min(2, number of CPUs this process may use)``."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return max(1, min(2, cpus))


def run_batch(
    jobs: Sequence[Job],
    out_dir: str | os.PathLike[str],
    *,
    workers: int | None = None,
    job_fn: Callable[..., RunLike] | None = None,
    force: bool = False,
    progress: bool | TextIO = True,
    simulate: bool = False,
    diagnose: bool = True,
) -> BatchSummary:
    """Run jobs in parallel worker processes, one folder each, and write the summary table.

    Args:
        jobs: The jobs; names must be unique.
        out_dir: Batch output folder. Created if absent (with its parents); if it
            exists it must be empty or a folder of the same batch (its ``batch.json`` lists
            the same jobs), unless ``force``.
        workers: Worker processes (default :func:`default_workers`).
        job_fn: ``job_fn(problem, job_dir, *, force, progress=None)`` returning an object with
            ``.verified``, ``.status``, ``.timings_s`` and ``.outputs`` (default:
            :func:`slipplan.pipeline.run`). It must be picklable (a module-level function);
            ``problem`` is the problem file's path for jobs without overrides, else the
            modified Problem.
        force: Re-run every job, even those with a valid ``done.json``.
        progress: True: a progress bar on stderr (one line per finished job when stderr is
            not a terminal); False: silent; or a text stream to write to.
        simulate: Run the default pipeline with ``simulate=True`` (MuJoCo replay; the summary's
            ``simulation`` column); a job finished earlier without a simulation runs again.
        diagnose: False: an infeasible job is reported at once, without the elastic
            diagnosis of :mod:`slipplan.planner.diagnose` (whatever its ``[solver]
            diagnose``): its reason names the block the solver's last iterate violated most.
            The outcome is the same either way, so a resumed job is not re-run for it.

    Raises:
        OutputExists: ``out_dir`` holds files of something else than a batch, without ``force``.
        OutputError: ``out_dir`` holds another batch (a different job list), without
            ``force``, or cannot be written (permissions, read-only file system...).
        OutputLocked: Another live batch is writing to ``out_dir`` (its lock file
            ``.batch.lock`` holds its process id; a lock left by a process that died is taken
            over). ``force`` does not override it.
        ParameterError: Duplicate job names, ``workers`` < 1, or an unpicklable ``job_fn``.
        KeyboardInterrupt: Ctrl-C or (:class:`~slipplan.errors.Terminated`) SIGTERM, after
            stopping the workers and writing the summary of the jobs that finished.
    """
    jobs = list(jobs)
    names = [job.name for job in jobs]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ParameterError("jobs", dupes, "unique job names")
    workers = default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "an integer >= 1")
    try:
        pickle.dumps(job_fn)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise ParameterError("job_fn", job_fn, "a picklable, module-level function") from exc
    if simulate:
        if job_fn is not None:
            raise ParameterError("simulate", True, "False with a custom job_fn")
        from slipplan.pipeline import run as pipeline_run
        from slipplan.verification.simulate import require_mujoco

        require_mujoco()
        job_fn = partial(pipeline_run, simulate=True)
    if not diagnose:
        job_fn = partial(undiagnosed, job_fn)
    out = Path(out_dir)
    with output_folder_lock(out, manifest=_MANIFEST, force=force, what="batch"):
        return _run_locked(jobs, out, job_fn, force, workers, progress, simulate)


def _run_locked(
    jobs: list[Job],
    out: Path,
    job_fn: Callable[..., RunLike] | None,
    force: bool,
    workers: int,
    progress: bool | TextIO,
    simulate: bool = False,
) -> BatchSummary:
    if not force:
        _check_same_batch(out, jobs)
    remove_stale_temporaries(out)  # of an earlier batch that was killed (SIGKILL, a crash)
    _write_manifest(out, jobs)
    run_id = secrets.token_hex(8)  # written into this run's markers
    records: dict[str, JobRecord] = {}
    todo: list[Job] = []
    for job in jobs:
        earlier = None if force else read_done(out / job.name, job, "")
        if earlier is not None and simulate and not earlier.simulation:
            earlier = None  # finished without the simulation this batch asks for
        if earlier is None:
            todo.append(job)
        else:
            records[job.name] = earlier
    bar = Progress(len(jobs), progress)
    for job in jobs:
        if job.name in records:
            bar.finished(records[job.name])
    try:
        if todo:
            _run_pool(todo, out, job_fn, force, min(workers, len(todo)), records, bar, run_id)
    except KeyboardInterrupt as exc:
        # the workers are stopped; done.json is the truth about what finished meanwhile
        for job in todo:
            if job.name not in records:
                record = read_done(out / job.name, job, run_id)
                if record is not None and not record.resumed:
                    records[job.name] = record
        remove_stale_temporaries(out)  # the stopped jobs' half-written folders
        what = "SIGTERM" if getattr(exc, "signum", signal.SIGINT) == signal.SIGTERM else "Ctrl-C"
        _fill_interrupted(jobs, records, f"interrupted ({what})")
        bar.close()
        unfinished = sum(r.outcome is Outcome.INTERRUPTED for r in records.values())
        bar.note(f"batch interrupted: {unfinished} job(s) unfinished; run again to resume")
        write_summary(out, jobs, records)
        raise
    bar.close()
    remove_stale_temporaries(out)
    unfinished = sum(r.outcome is Outcome.INTERRUPTED for r in records.values())
    if unfinished:
        bar.note(f"batch: a worker process died; {unfinished} job(s) unfinished; run again")
    return write_summary(out, jobs, records)


def _manifest(jobs: Sequence[Job]) -> dict[str, Any]:
    return {
        "jobs": [
            {"name": j.name, "problem": str(j.problem_path), "overrides": dict(j.overrides)}
            for j in jobs
        ]
    }


def _check_same_batch(out: Path, jobs: Sequence[Job]) -> None:
    """Refuse a folder that holds another batch (a different job list): its summary is not
    this batch's to overwrite without ``force``."""
    try:
        earlier = json.loads((out / _MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return
    except (OSError, ValueError):
        earlier = None
    # JSON round trip: tuples become lists, as in the file
    if earlier != json.loads(json.dumps(_manifest(jobs))):
        raise OutputError(
            str(out),
            "holds another batch (its job list differs from this one): refusing to overwrite "
            "its summary; use --force or another folder",
        )


def _write_manifest(out: Path, jobs: Sequence[Job]) -> None:
    write_atomic(out / _MANIFEST, json.dumps(_manifest(jobs), indent=2) + "\n")


def _run_pool(
    todo: list[Job],
    out: Path,
    job_fn: Callable[..., RunLike] | None,
    force: bool,
    workers: int,
    records: dict[str, JobRecord],
    bar: Progress,
    run_id: str,
) -> None:
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=worker_init)
    with _Deferred() as stop:
        try:
            _run_futures(pool, stop, todo, out, job_fn, force, records, bar, run_id)
        except BaseException:  # Ctrl-C, SIGTERM (cli), a bug: no worker may outlive the batch
            _stop_workers(pool)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        stop.check()  # a signal that came while the pool shut down


def _run_futures(
    pool: ProcessPoolExecutor,
    stop: _Deferred,
    todo: list[Job],
    out: Path,
    job_fn: Callable[..., RunLike] | None,
    force: bool,
    records: dict[str, JobRecord],
    bar: Progress,
    run_id: str,
) -> None:
    """Submit the jobs and collect their records; a deferred signal is raised only between
    two waits (``stop.check()``), never inside the pool's own locking."""
    pending: dict[Future[JobRecord], Job] = {}
    with _blocked():  # the workers start (spawn) with SIGINT and SIGTERM blocked
        for job in todo:
            job_force = force or (out / job.name).exists()
            future = pool.submit(run_job, job, out / job.name, job_fn, job_force, run_id)
            pending[future] = job
    while pending:
        done, _ = wait(pending, timeout=_POLL_S, return_when=FIRST_COMPLETED)
        stop.check()  # before a finished job is recorded: done.json is the truth then
        bar.tick()
        for future in sorted(done, key=lambda f: pending[f].name):
            job = pending.pop(future)
            try:
                record = future.result()
            except BrokenProcessPool:
                record = JobRecord(job.name, Outcome.INTERRUPTED, "a worker process died")
            records[job.name] = record
            bar.finished(record)


#: The batch's longest wait (s) between two looks at its jobs and at a deferred signal.
_POLL_S = 0.1
#: The signals the batch process handles for its workers (they ignore them).
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Deferred:
    """While the pool runs, SIGINT and SIGTERM are recorded instead of raising at whatever
    line the main thread is on (inside :mod:`concurrent.futures`' locks, which an exception
    there can leave held, hanging the pool's shutdown); :meth:`check` then calls the handler
    they had (Python's KeyboardInterrupt, the CLI's :class:`~slipplan.errors.Terminated`).
    A signal whose handler is not a Python function (default, ignored), or a batch run
    outside the main thread, is left as it is."""

    def __init__(self) -> None:
        self.previous: dict[int, Any] = {}
        self.caught: list[int] = []

    def __enter__(self) -> _Deferred:
        if threading.current_thread() is threading.main_thread():
            for signum in _STOP_SIGNALS:
                handler = signal.getsignal(signum)
                if callable(handler):
                    self.previous[signum] = signal.signal(signum, self._record)
        return self

    def _record(self, signum: int, frame: object) -> None:
        self.caught.append(signum)

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)

    def check(self) -> None:
        """Call the first recorded signal's own handler (it raises), once."""
        if self.caught:
            signum = self.caught[0]
            self.caught.clear()
            self.previous[signum](signum, None)


@contextlib.contextmanager
def _blocked() -> Iterator[None]:
    """SIGINT and SIGTERM blocked in this thread for the block (POSIX; elsewhere nothing):
    a process started meanwhile inherits the mask, so a signal cannot reach a worker before
    :func:`~slipplan.batch.worker.worker_init` ignores it (Python's start-up would print a
    KeyboardInterrupt traceback); the signals wait and arrive when the block ends."""
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    before = mask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, before)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's worker processes at once and reap them (the jobs they run leave no
    marker; their half-written folders are temporary ones, removed afterwards).

    Python 3.14 has ``ProcessPoolExecutor.kill_workers``; before it, the executor's own
    ``_processes`` (pid -> Process) is the only handle on them.
    """
    kill = getattr(pool, "kill_workers", None)
    if callable(kill):
        kill()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.kill()
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.join(_REAP_TIMEOUT_S)


#: Longest wait (s) for a killed worker process to be reaped.
_REAP_TIMEOUT_S = 10.0


def _fill_interrupted(jobs: Iterable[Job], records: dict[str, JobRecord], reason: str) -> None:
    for job in jobs:
        records.setdefault(job.name, JobRecord(job.name, Outcome.INTERRUPTED, reason))
