"""``slipplan batch``: run many problems (and sweeps) through the pipeline, in parallel."""

from __future__ import annotations

import argparse

NAME = "batch"
HELP = "run many problems (or a sweep over mu x slope x steps) in parallel, with resume"

_EPILOG = """\
Each job runs the full pipeline (plan, NAO joints, verification) into OUT/<job>/ and the
table OUT/summary.csv / OUT/summary.md lists job, outcome (solved-verified, slipped,
infeasible, failed, interrupted), reason and times. A job is named after its problem file's
stem; sweep jobs after their values, e.g. mu0.50_slope+10_steps8. A finished job writes
OUT/<job>/done.json last: running the same command again skips it (unless its problem file
changed) and runs only the others, so an interrupted batch resumes where it stopped.

A sweep file (TOML) names a base problem and lists values (slope in degrees, positive uphill):
  base = "../flat_wood.toml"
  mu = [0.5, 0.9]
  slope_deg = [0.0, 10.0]
  steps = [4]

Exit status: 0 every job solved and verified; 1 some job slipped, was infeasible, failed or
was interrupted by a dying worker (see the summary); 2 bad input (a missing or invalid problem
or sweep file, an output folder that is not this batch's folder without --force, an output
that cannot be written); 130 Ctrl-C, 143 SIGTERM (the workers are stopped, finished jobs keep
their done.json and the summary says which were interrupted; run again to finish the rest).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan batch``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("problems", nargs="*", metavar="PROBLEM.toml", help="problem files")
    parser.add_argument("-o", "--out", required=True, metavar="OUT", help="batch output folder")
    parser.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="SWEEP.toml",
        help="a sweep file over mu x slope_deg x steps (repeatable)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: min(2, CPUs))",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="re-run every job and write into an existing non-batch folder",
    )
    parser.add_argument(
        "--simulate",
        action="store_true",
        help='also replay each job in MuJoCo (sim.json; summary column "simulation")',
    )
    parser.add_argument(
        "--no-diagnose",
        action="store_true",
        help="report an infeasible job at once, without the elastic re-solve that names the "
        "blocks that must give (it may add up to [solver] diagnose_time_s, default 30 s, per "
        "infeasible job)",
    )
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="workers build the planner's solvers afresh: neither read nor write the on-disk "
        "solver cache (SLIPPLAN_CACHE_DIR, else ~/.cache/slipplan)",
    )


def run(args: argparse.Namespace) -> int:
    """Expand the jobs, check every problem loads, run them; 0 all verified, else 1."""
    from pathlib import Path

    from slipplan.batch import Job, expand_sweep, run_batch
    from slipplan.errors import ParameterError, ProblemFileError

    if args.out == "":
        raise ParameterError("--out", "", "a folder name")
    if not args.problems and not args.sweep:
        raise ParameterError("problems", [], "at least one problem file or --sweep file")
    jobs: list[Job] = []
    for name in args.problems:
        if not Path(name).is_file():
            raise ProblemFileError(name, "", "no such problem file")
        jobs.append(Job.from_file(name))
    for sweep in args.sweep:
        jobs.extend(expand_sweep(sweep))
    from slipplan.batch.derived import DERIVED_FILE, derived_problem

    for job in jobs:  # bad input fails here, before any worker starts (exit 2)
        problem = job.load()
        if job.overrides:  # a sweep job's values must fit a problem file of its own
            derived_problem(problem, job.problem_path, Path(args.out) / job.name / DERIVED_FILE)
    if args.no_cache:
        from slipplan.planner.cache import disable_disk_cache

        disable_disk_cache()
    summary = run_batch(
        jobs,
        args.out,
        workers=args.workers,
        force=args.force,
        simulate=args.simulate,
        diagnose=not args.no_diagnose,
    )
    counts = ", ".join(f"{n} {o}" for o, n in summary.counts.items() if n)
    print(f"{len(summary.records)} jobs: {counts}; summary: {summary.summary_md}")
    return 0 if summary.all_verified else 1
