"""One batch job in a worker process, and its done marker (internal).

:func:`run_job` runs in a worker: it calls the job function, classifies the outcome and writes
the job's ``done.json`` last (:data:`DONE_FILE`); :func:`read_done` reads that marker back
when a batch resumes. The marker's keys are written and read here only.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import Any, Protocol

from slipplan.batch.derived import DERIVED_FILE, derived_problem
from slipplan.batch.jobs import Job
from slipplan.batch.report import JobRecord, Outcome, one_line, write_atomic
from slipplan.errors import PlanInfeasible, SlipplanError

#: The marker a finished job writes last into its folder.
DONE_FILE = "done.json"


class RunLike(Protocol):
    """What a job function returns: a :class:`~slipplan.pipeline.RunResult` or any object
    with these attributes (``plan``, ``report`` and ``simulation`` are read when present)."""

    @property
    def verified(self) -> bool: ...
    @property
    def status(self) -> str: ...
    @property
    def timings_s(self) -> Mapping[str, float]: ...
    @property
    def outputs(self) -> Mapping[str, str | os.PathLike[str]]: ...


def read_done(job_dir: Path, job: Job, run_id: str) -> JobRecord | None:
    """The record of a complete run of ``job``, or None when it must run again; ``resumed``
    unless the marker was written by the batch run ``run_id``."""
    try:
        data = json.loads((job_dir / DONE_FILE).read_text(encoding="utf-8"))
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


def worker_init() -> None:
    """Worker start-up: SIGINT and SIGTERM are ignored (the batch process alone handles them:
    a Ctrl-C reaches the whole process group, and a worker that died of it first would break
    the pool before the batch knew why; the batch kills its workers at once itself), and the
    worker ends itself (no marker) within :data:`PARENT_POLL_S` of its batch process dying.

    The batch starts its workers with both signals blocked (so none arrives before they are
    ignored); they are unblocked here."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    threading.Thread(
        target=_exit_without_parent, args=(os.getppid(),), name="slipplan-parent", daemon=True
    ).start()


#: How often (s) a worker looks whether its batch process still lives.
PARENT_POLL_S = 0.5
#: A worker's exit code when its batch process died (no job of its is finished after it).
EXIT_ORPHANED = 70


def _exit_without_parent(parent: int) -> None:
    """End this process once its parent ``parent`` is gone (it is then re-parented)."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(EXIT_ORPHANED)


def run_job(
    job: Job, job_dir: Path, job_fn: Callable[..., RunLike] | None, force: bool, run_id: str
) -> JobRecord:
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
            (job_dir / DONE_FILE).unlink(missing_ok=True)
            job_dir.mkdir(parents=True, exist_ok=True)
            (job_dir / "error.txt").write_text(traceback.format_exc(), encoding="utf-8")
        wall_s = time.perf_counter() - start
        return JobRecord(job.name, Outcome.FAILED, one_line(exc), type(exc).__name__, wall_s)


def _execute(
    job: Job,
    job_dir: Path,
    job_fn: Callable[..., RunLike] | None,
    force: bool,
    start: float,
    run_id: str,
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
    derived = ""
    try:
        if job_fn is None:
            from slipplan.pipeline import run as pipeline_run

            job_fn = pipeline_run
        problem: Any = job.problem_path
        if job.overrides:  # its own problem file: plan.json names one that gives the plan
            problem, derived = derived_problem(job.load(), job.problem_path, job_dir / DERIVED_FILE)
        # progress(stage, seconds) is called in this process: it keeps the stage times of a
        # job that fails half-way, for the summary
        result = job_fn(problem, job_dir, force=force, progress=partial(stage_time, timings))
        timings = {str(k): float(v) for k, v in dict(result.timings_s).items()}
        outputs = {str(k): relative(Path(v), job_dir) for k, v in dict(result.outputs).items()}
        planned = getattr(getattr(result, "plan", None), "required_mu", None)
        required_mu = float(planned) if planned is not None else None
        simulation = str(getattr(result, "simulation", ""))
        plan = getattr(result, "plan", None)
        if plan is not None and math.isfinite(float(getattr(plan, "goal_error_m", math.nan))):
            goal_error, goal_reached = float(plan.goal_error_m), bool(plan.goal_reached)
        outcome, reason = run_verdict(result)
        if outcome is Outcome.VERIFIED and goal_error is not None and goal_reached is False:
            reason = f"goal NOT reached: final COM {goal_error * 1e3:.1f} mm from it"
    except SlipplanError as exc:
        outcome, error_type, reason = error_verdict(exc)
    if derived:  # beside the pipeline's files, or alone when the job raised
        job_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(job_dir / DERIVED_FILE, derived)
        outputs[DERIVED_FILE] = DERIVED_FILE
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
    write_atomic(job_dir / DONE_FILE, json.dumps(marker, indent=2) + "\n")
    return record


def undiagnosed(job_fn: Callable[..., RunLike] | None, *args: Any, **kwargs: Any) -> RunLike:
    """``job_fn(*args, **kwargs)`` (default :func:`slipplan.pipeline.run`) without the
    elastic infeasibility diagnosis (:func:`slipplan.planner.diagnose.no_diagnosis`): what
    ``run_batch(..., diagnose=False)`` runs in its workers (picklable as a ``partial``)."""
    from slipplan.planner.diagnose import no_diagnosis

    run = job_fn
    if run is None:
        from slipplan.pipeline import run as pipeline_run

        run = pipeline_run
    with no_diagnosis():
        return run(*args, **kwargs)


def run_verdict(result: RunLike) -> tuple[Outcome, str]:
    """The outcome of a pipeline run that returned (a :class:`~slipplan.pipeline.RunResult` or
    alike) and its reason: verified (``""``), slipped (why) or failed (an unexpected status).
    The batch and the atlas classify their jobs with it."""
    if result.verified:
        return Outcome.VERIFIED, ""
    if result.status == "slipped":
        return Outcome.SLIPPED, _slip_reason(result)
    return Outcome.FAILED, f"unexpected status {result.status!r}"


def error_verdict(exc: SlipplanError) -> tuple[Outcome, str, str]:
    """``(outcome, error type, reason)`` of a run that raised a SlipplanError: infeasible for
    :class:`~slipplan.errors.PlanInfeasible` (a deterministic answer), failed otherwise."""
    outcome = Outcome.INFEASIBLE if isinstance(exc, PlanInfeasible) else Outcome.FAILED
    return outcome, type(exc).__name__, str(exc)


def stage_time(timings: dict[str, float], stage: str, seconds: float) -> None:
    """``progress(stage, seconds)`` of a pipeline run that records into ``timings``."""
    timings[str(stage)] = float(seconds)


def _slip_reason(result: Any) -> str:
    """Why a run slipped: its ``reason``, else the verdict and worst-margin lines of its report."""
    reason = str(getattr(result, "reason", "") or "")
    summary = getattr(getattr(result, "report", None), "summary", None)
    if not reason and callable(summary):
        reason = "; ".join(str(summary()).splitlines()[:2])
    return reason or "the verification found a slip"


def relative(path: Path, base: Path) -> str:
    """``path`` relative to ``base`` when inside it, else as given."""
    try:
        return str(path.resolve().relative_to(base.resolve()))
    except ValueError:
        return str(path)
