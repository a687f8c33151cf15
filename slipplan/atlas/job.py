"""The worker side of one atlas job: run the pipeline, measure it, send the files back.

:func:`run_atlas_job` runs in a worker process (a local one or a Dask worker on another
machine). It writes the pipeline's outputs into a private temporary folder, reads them back and
returns them with the outcome and the metrics in one :class:`JobResult`, so the driver is the
only process that writes into the atlas folder and a worker needs no shared file system. A
worker keeps running between jobs, so the planner's per-process cache of built NLP structures
and solvers (:mod:`slipplan.planner.build`) serves every later job of the same structure.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import socket
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from slipplan.atlas.metrics import METRIC_COLUMNS, run_metrics
from slipplan.batch import Outcome
from slipplan.batch.report import one_line
from slipplan.batch.worker import RunLike, error_verdict, relative, run_verdict, stage_time
from slipplan.errors import SlipplanError

if TYPE_CHECKING:
    from slipplan.problem import Problem

#: One job at a time per process: a Dask worker started with several threads would otherwise
#: run two solves at once on the same cached casadi solver objects.
_PROCESS_LOCK = threading.Lock()


@dataclasses.dataclass(frozen=True)
class JobResult:
    """What a worker sends back for one job.

    Attributes:
        name: The job's name.
        outcome: How it ended (never ``interrupted``: the driver says that).
        reason: One line: why it did not verify, or ``""``.
        error_type: Exception class name for infeasible/failed jobs, else ``""``.
        metrics: :data:`~slipplan.atlas.metrics.METRIC_COLUMNS` -> value (NaN when absent).
        timings_s: Pipeline stage -> wall time (s).
        wall_s: Wall time of the job in its worker (s).
        files: Output file name (relative to the job folder) -> its bytes.
        outputs: Output name -> file name relative to the job folder.
        worker: ``host:pid`` of the process that ran it.
        deterministic: Whether the outcome may be marked done (False for an unexpected
            exception, which a resume retries, like :func:`slipplan.batch.run_batch`).
    """

    name: str
    outcome: Outcome
    reason: str
    error_type: str
    metrics: Mapping[str, float]
    timings_s: Mapping[str, float]
    wall_s: float
    files: Mapping[str, bytes]
    outputs: Mapping[str, str]
    worker: str
    deterministic: bool = True


def worker_id() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def run_atlas_job(
    name: str, problem: Problem, job_fn: Callable[..., RunLike] | None = None
) -> JobResult:
    """Run one job in this process and return its outcome, metrics and output files.

    Args:
        name: The job's name.
        problem: The loaded :class:`~slipplan.problem.Problem` (loaded by the driver, so a
            worker needs no copy of the spec or problem files).
        job_fn: ``job_fn(problem, out_dir, *, force, progress, figures)`` returning a
            :class:`~slipplan.pipeline.RunResult`-like object (default
            :func:`slipplan.pipeline.run`); it must be importable or picklable by the engine.

    Any exception outside the SlipplanError family is recorded as ``failed`` with its type and
    message (and the traceback in ``error.txt``) and is not marked done.
    """
    with _PROCESS_LOCK, tempfile.TemporaryDirectory(prefix="slipplan-atlas-") as tmp:
        start = time.perf_counter()
        folder = Path(tmp) / name
        timings: dict[str, float] = {}
        try:
            return _execute(name, problem, job_fn, folder, timings, start)
        except Exception as exc:  # any bug in a job must not stop the atlas: record it
            text = traceback.format_exc().encode()
            return JobResult(
                name,
                Outcome.FAILED,
                one_line(exc),
                type(exc).__name__,
                dict.fromkeys(METRIC_COLUMNS, math.nan),
                timings,
                time.perf_counter() - start,
                {"error.txt": text},
                {"error.txt": "error.txt"},
                worker_id(),
                deterministic=False,
            )


def _execute(
    name: str,
    problem: Any,
    job_fn: Callable[..., Any] | None,
    folder: Path,
    timings: dict[str, float],
    start: float,
) -> JobResult:
    if job_fn is None:
        from slipplan.pipeline import run as default_run

        job_fn = default_run
    metrics = dict.fromkeys(METRIC_COLUMNS, math.nan)
    outputs: dict[str, str] = {}
    error_type, reason = "", ""
    try:
        result = job_fn(
            problem, folder, force=True, progress=partial(stage_time, timings), figures=False
        )
        timings.update({str(k): float(v) for k, v in dict(result.timings_s).items()})
        outputs = {str(k): relative(Path(v), folder) for k, v in dict(result.outputs).items()}
        metrics.update(run_metrics(result))
        outcome, reason = run_verdict(result)
    except SlipplanError as exc:
        outcome, error_type, reason = error_verdict(exc)
    files = _read_files(folder)
    return JobResult(
        name,
        outcome,
        one_line(reason),
        error_type,
        metrics,
        timings,
        time.perf_counter() - start,
        files,
        {k: v for k, v in outputs.items() if v in files},
        worker_id(),
    )


def _read_files(folder: Path) -> dict[str, bytes]:
    files: dict[str, bytes] = {}
    with contextlib.suppress(FileNotFoundError):
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                files[str(path.relative_to(folder))] = path.read_bytes()
    return files
