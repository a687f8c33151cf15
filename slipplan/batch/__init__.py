"""Batch gait generation: many problems (or a sweep over mu x slope x step count) in parallel.

A :class:`Job` names one problem file, optionally with overrides (``mu``, ``slope_deg``,
``steps``) applied to the loaded problem with :func:`dataclasses.replace`. :func:`run_batch`
runs every job in worker processes, each into its own folder ``out_dir/<job name>/``, and writes
``summary.csv`` and ``summary.md`` (job, outcome, reason, times) into ``out_dir``.

Outcomes: ``solved-verified``; ``slipped`` (planned, but the verification found a slip);
``infeasible`` (:class:`~slipplan.errors.PlanInfeasible`); ``failed`` (any other error, with its
type and message); ``interrupted`` (not finished: Ctrl-C or a worker process that died).

Resuming: a finished job writes ``done.json`` into its folder, atomically and last, holding the
outcome and a fingerprint of its input (the problem file's SHA-256 and the overrides). Running
the same batch again skips every job whose marker is present, matches its input and lists
outputs that all exist, and re-runs the others (an earlier run's folder of a job that runs
again is removed first, so no stale file survives beside the new ones). A job with overrides
plans the problem read back from its own problem file, ``<job>/problem.toml``
(:func:`~slipplan.batch.derived.derived_problem`), which ``plan.json``'s ``problem_file``
names: the job folder says which floor its plan was made for.
Only deterministic outcomes get a marker: verified, slipped and every
:class:`~slipplan.errors.SlipplanError`. An unexpected exception (a bug, a full disk) is
recorded in the summary and in ``<job>/error.txt`` but gets no marker, so a resume retries it.
Interrupted jobs get no marker either. A folder holding another batch (a different job list)
is refused without ``force``: its summary is not overwritten.

Worker processes use the ``spawn`` start method: casadi, IPOPT and placo hold threads and
native state that a forked child must not inherit, and ``spawn`` behaves the same on Linux,
macOS and Windows. Workers ignore SIGINT and SIGTERM (they start with both blocked): the
batch process alone takes them, records them while its pool runs and acts on them between two
waits for its jobs, never inside the pool's locks; a worker whose batch process died ends
itself within half a second. When the parent is interrupted (Ctrl-C reaches the whole process
group; ``kill -INT`` or ``kill -TERM`` of its pid reaches only it; the CLI turns SIGTERM into
:class:`~slipplan.errors.Terminated`), it kills (SIGKILL, effective even inside native code)
and reaps every worker (no orphans, no marker), removes their half-written temporary folders,
records as finished exactly the jobs whose ``done.json`` this run wrote, writes the summary
and re-raises; the CLI exits 130 (SIGINT) or 143 (SIGTERM), and running the batch again
completes exactly the rest.
A worker that dies (killed, out of memory, a crash in native code) breaks the pool: every job
not finished by then is reported ``interrupted``, without a marker, and the batch returns;
running it again resumes them.

Module layout: :mod:`slipplan.batch.jobs` (jobs, sweep files, overrides),
:mod:`slipplan.batch.derived` (a job's own problem file), :mod:`slipplan.batch.engine` (the
folder, the worker pool, resume), :mod:`slipplan.batch.worker`
(one job in a worker, its verdict and done marker), :mod:`slipplan.batch.lock` (the folder lock,
shared with the atlas) and :mod:`slipplan.batch.report` (records, summary table, progress bar).
"""

from slipplan.batch.derived import DERIVED_FILE, derived_problem
from slipplan.batch.engine import (
    BatchSummary,
    JobRecord,
    Outcome,
    default_workers,
    run_batch,
)
from slipplan.batch.jobs import SWEEP_KEYS, Job, apply_overrides, expand_sweep

__all__ = [
    "DERIVED_FILE",
    "SWEEP_KEYS",
    "BatchSummary",
    "Job",
    "JobRecord",
    "Outcome",
    "apply_overrides",
    "default_workers",
    "derived_problem",
    "expand_sweep",
    "run_batch",
]
