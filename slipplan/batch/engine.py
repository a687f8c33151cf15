"""The batch engine: jobs in spawned worker processes, done markers, resume (internal)."""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing
import os
import pickle
import re
import secrets
import shutil
import signal
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from pathlib import Path
from typing import Any, TextIO

from slipplan._io import reason
from slipplan.batch.jobs import Job
from slipplan.batch.report import (
    BatchSummary,
    JobRecord,
    Outcome,
    Progress,
    one_line,
    write_atomic,
    write_summary,
)
from slipplan.errors import (
    OutputError,
    OutputExists,
    OutputLocked,
    ParameterError,
    PlanInfeasible,
    SlipplanError,
)

_MANIFEST = "batch.json"
_DONE = "done.json"
#: Lock file of a running batch in its folder, holding the batch's process id.
LOCK_FILE = ".batch.lock"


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
    job_fn: Callable[..., Any] | None = None,
    force: bool = False,
    progress: bool | TextIO = True,
    simulate: bool = False,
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
    out = Path(out_dir)
    with _folder_lock(out, force):
        return _run_locked(jobs, out, job_fn, force, workers, progress, simulate)


def _run_locked(
    jobs: list[Job],
    out: Path,
    job_fn: Any,
    force: bool,
    workers: int,
    progress: bool | TextIO,
    simulate: bool = False,
) -> BatchSummary:
    if not force:
        _check_same_batch(out, jobs)
    _write_manifest(out, jobs)
    run_id = secrets.token_hex(8)  # written into this run's markers
    records: dict[str, JobRecord] = {}
    todo: list[Job] = []
    for job in jobs:
        earlier = None if force else _read_done(out / job.name, job, "")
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
                record = _read_done(out / job.name, job, run_id)
                if record is not None and not record.resumed:
                    records[job.name] = record
        _remove_partial_outputs(out)
        what = "SIGTERM" if getattr(exc, "signum", signal.SIGINT) == signal.SIGTERM else "Ctrl-C"
        _fill_interrupted(jobs, records, f"interrupted ({what})")
        bar.close()
        unfinished = sum(r.outcome is Outcome.INTERRUPTED for r in records.values())
        bar.note(f"batch interrupted: {unfinished} job(s) unfinished; run again to resume")
        write_summary(out, jobs, records)
        raise
    bar.close()
    _remove_partial_outputs(out)
    unfinished = sum(r.outcome is Outcome.INTERRUPTED for r in records.values())
    if unfinished:
        bar.note(f"batch: a worker process died; {unfinished} job(s) unfinished; run again")
    return write_summary(out, jobs, records)


@contextlib.contextmanager
def _folder_lock(out: Path, force: bool) -> Iterator[None]:
    """Check ``out`` (empty, absent or an earlier batch's folder, unless ``force``), create
    it and hold its lock file for the batch's duration."""
    if out.exists() and not out.is_dir():
        raise OutputExists(str(out))
    lock = out / LOCK_FILE
    try:
        foreign = [p for p in out.iterdir() if p.name != LOCK_FILE] if out.is_dir() else []
        if foreign and not (out / _MANIFEST).is_file() and not force:
            raise OutputExists(str(out))
        out.mkdir(parents=True, exist_ok=True)
        return (yield from _hold_lock(out, lock))
    except OSError as exc:
        raise OutputError(str(out), f"cannot write the batch folder: {reason(exc)}") from exc


def _hold_lock(out: Path, lock: Path) -> Iterator[None]:
    for _ in range(2):  # a second try after removing a dead process's lock
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _lock_holder(lock)
            if holder is not None and _alive(holder):
                raise OutputLocked(str(out), holder) from None
            lock.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(f"{os.getpid()}\n")
        break
    else:
        raise OutputLocked(str(out), _lock_holder(lock) or -1)
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)


def _lock_holder(lock: Path) -> int | None:
    """Process id in a lock file (None: unreadable, e.g. half-written)."""
    try:
        return int(lock.read_text(encoding="utf-8").strip())
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (signal 0 probes without signalling)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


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


def _read_done(job_dir: Path, job: Job, run_id: str) -> JobRecord | None:
    """The record of a complete run of ``job``, or None when it must run again; ``resumed``
    unless the marker was written by the batch run ``run_id``."""
    try:
        data = json.loads((job_dir / _DONE).read_text(encoding="utf-8"))
        if data["fingerprint"] != job.fingerprint():
            return None
        outputs = {str(k): str(v) for k, v in data["outputs"].items()}
        if not all((job_dir / p).exists() for p in outputs.values()):
            return None
        return JobRecord(
            job.name,
            Outcome(data["outcome"]),
            str(data["reason"]),
            str(data["error_type"]),
            float(data["wall_s"]),
            {str(k): float(v) for k, v in data["timings_s"].items()},
            outputs,
            resumed=data.get("run") != run_id,
            required_mu=None if data.get("required_mu") is None else float(data["required_mu"]),
            simulation=str(data.get("simulation", "")),
            goal_error_m=None if data.get("goal_error_m") is None else float(data["goal_error_m"]),
            goal_reached=None if data.get("goal_reached") is None else bool(data["goal_reached"]),
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _run_pool(
    todo: list[Job],
    out: Path,
    job_fn: Any,
    force: bool,
    workers: int,
    records: dict[str, JobRecord],
    bar: Progress,
    run_id: str,
) -> None:
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_worker_init)
    try:
        pending: dict[Future[JobRecord], Job] = {}
        for job in todo:
            job_force = force or (out / job.name).exists()
            future = pool.submit(_run_job, job, out / job.name, job_fn, job_force, run_id)
            pending[future] = job
        while pending:
            done, _ = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            bar.tick()
            for future in sorted(done, key=lambda f: pending[f].name):
                job = pending.pop(future)
                try:
                    record = future.result()
                except BrokenProcessPool:
                    record = JobRecord(job.name, Outcome.INTERRUPTED, "a worker process died")
                records[job.name] = record
                bar.finished(record)
    except BaseException:  # Ctrl-C, SIGTERM (cli), a bug: no worker may outlive the batch
        _stop_workers(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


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

#: Temporary folders and files of :mod:`slipplan._io` (``.<name>.<pid>.<hex>.tmp|old``).
_PARTIAL = re.compile(r"^\..+\.\d+\.[0-9a-f]{8}\.(tmp|old)$")


def _remove_partial_outputs(out: Path) -> None:
    """Remove the temporary folders of jobs that were stopped half-way (the batch holds the
    folder's lock, so no other process is writing them)."""
    with contextlib.suppress(OSError):
        for entry in out.iterdir():
            if _PARTIAL.match(entry.name):
                if entry.is_dir():
                    shutil.rmtree(entry, ignore_errors=True)
                else:
                    entry.unlink(missing_ok=True)


def _worker_init() -> None:
    """Worker start-up: Ctrl-C (SIGINT to the process group) and SIGTERM end the worker at
    once, even inside native code (the default actions), writing nothing more (no marker)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _run_job(job: Job, job_dir: Path, job_fn: Any, force: bool, run_id: str) -> JobRecord:
    """Worker side of one job; the only place that catches any ``Exception``.

    A job that raises something outside the SlipplanError family (a bug, a full disk) is
    recorded as failed with its type and message, its traceback goes to ``error.txt``, and it
    gets no done marker. KeyboardInterrupt and SystemExit are not caught: they end the batch.
    """
    start = time.perf_counter()
    try:
        return _execute(job, job_dir, job_fn, force, start, run_id)
    except Exception as exc:  # any bug in a job must not stop the batch: record it, no marker
        with contextlib.suppress(OSError):
            (job_dir / _DONE).unlink(missing_ok=True)
            job_dir.mkdir(parents=True, exist_ok=True)
            (job_dir / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        wall_s = time.perf_counter() - start
        return JobRecord(job.name, Outcome.FAILED, one_line(exc), type(exc).__name__, wall_s)


def _execute(
    job: Job, job_dir: Path, job_fn: Any, force: bool, start: float, run_id: str
) -> JobRecord:
    """Run one job, classify its outcome and write ``done.json`` last."""
    fingerprint = job.fingerprint()  # of the input as it is when the job starts
    error_type, reason = "", ""
    timings: dict[str, float] = {}
    outputs: dict[str, str] = {}
    required_mu: float | None = None
    simulation = ""
    if job_dir.is_dir():  # an earlier run's outputs and marker: this run replaces them all
        shutil.rmtree(job_dir)
    goal_error: float | None = None
    goal_reached: bool | None = None
    try:
        if job_fn is None:
            from slipplan.pipeline import run as pipeline_run

            job_fn = pipeline_run
        problem = job.load() if job.overrides else job.problem_path
        # progress(stage, seconds) is called in this process: it keeps the stage times of a
        # job that fails half-way, for the summary
        result = job_fn(problem, job_dir, force=force, progress=partial(_stage_time, timings))
        timings = {str(k): float(v) for k, v in dict(result.timings_s).items()}
        outputs = {str(k): _relative(Path(v), job_dir) for k, v in dict(result.outputs).items()}
        planned = getattr(getattr(result, "plan", None), "required_mu", None)
        required_mu = float(planned) if planned is not None else None
        simulation = str(getattr(result, "simulation", ""))
        plan = getattr(result, "plan", None)
        if plan is not None and math.isfinite(float(getattr(plan, "goal_error_m", math.nan))):
            goal_error, goal_reached = float(plan.goal_error_m), bool(plan.goal_reached)
        if result.verified:
            outcome = Outcome.VERIFIED
            if goal_error is not None and goal_reached is False:
                reason = f"goal NOT reached: final COM {goal_error * 1e3:.1f} mm from it"
        elif result.status == "slipped":
            outcome = Outcome.SLIPPED
            reason = _slip_reason(result)
        else:
            outcome, reason = Outcome.FAILED, f"unexpected status {result.status!r}"
    except PlanInfeasible as exc:
        outcome, error_type, reason = Outcome.INFEASIBLE, type(exc).__name__, str(exc)
    except SlipplanError as exc:
        outcome, error_type, reason = Outcome.FAILED, type(exc).__name__, str(exc)
    wall_s = time.perf_counter() - start
    record = JobRecord(
        job.name,
        outcome,
        one_line(reason),
        error_type,
        wall_s,
        timings,
        outputs,
        required_mu=required_mu,
        goal_error_m=goal_error,
        goal_reached=goal_reached,
        simulation=simulation,
    )
    job_dir.mkdir(parents=True, exist_ok=True)
    (job_dir / "error.txt").unlink(missing_ok=True)
    marker = {
        "job": job.name,
        "problem": str(job.problem_path),
        "overrides": dict(job.overrides),
        "fingerprint": fingerprint,
        "outcome": outcome.value,
        "reason": record.reason,
        "error_type": error_type,
        "wall_s": wall_s,
        "timings_s": timings,
        "outputs": outputs,
        "required_mu": required_mu,
        "simulation": simulation,
        "run": run_id,
        "goal_error_m": goal_error,
        "goal_reached": goal_reached,
    }
    write_atomic(job_dir / _DONE, json.dumps(marker, indent=2) + "\n")
    return record


def _stage_time(timings: dict[str, float], stage: str, seconds: float) -> None:
    timings[str(stage)] = float(seconds)


def _slip_reason(result: Any) -> str:
    """Why a run slipped: its ``reason``, else the verdict and worst-margin lines of its report."""
    reason = str(getattr(result, "reason", "") or "")
    summary = getattr(getattr(result, "report", None), "summary", None)
    if not reason and callable(summary):
        reason = "; ".join(str(summary()).splitlines()[:2])
    return reason or "the verification found a slip"


def _relative(path: Path, base: Path) -> str:
    try:
        return str(path.resolve().relative_to(base.resolve()))
    except ValueError:
        return str(path)


def _fill_interrupted(jobs: Iterable[Job], records: dict[str, JobRecord], reason: str) -> None:
    for job in jobs:
        records.setdefault(job.name, JobRecord(job.name, Outcome.INTERRUPTED, reason))
