"""``slipplan atlas``: the best verified gait per surface, on local processes or a cluster."""

from __future__ import annotations

import argparse

NAME = "atlas"
HELP = "a safe-gait atlas: the best verified gait per surface (mu x slope), local or on Dask"

_EPILOG = """\
The spec (TOML, like a sweep file) names a base problem, the criterion and value lists:
  base = "../flat_wood.toml"
  criterion = "longest_step"     # or "fastest", "largest_margin"
  mu = [0.3, 0.5, 0.9]           # surface cells ...
  slope_deg = [-10.0, 0.0, 10.0] # ... (degrees, + uphill; or stair_height_m, in m)
  steps = [4]                    # gait candidates tried in every cell ...
  step_length_m = [0.06, 0.08]   # ... (longest step allowed, m; the goal is set beyond reach)
  single_support_s = [0.7]       # ... and double_support_s (s)

Every job (cell x candidate) runs the full pipeline (plan, NAO joints, verification, no
figures) into OUT/jobs/<job>/. OUT/atlas.parquet and OUT/atlas.csv hold one row per cell:
its best verified gait by the criterion (longest forward step, average speed, or friction
margin left by the verification), its required mu, margins, timings and output folder;
OUT/jobs.parquet/.csv one row per job; OUT/atlas.png maps the best step and its required mu.
Running the same command again computes only the jobs not done yet or whose input changed.

--replay (or `replay = true` in the spec; needs the sim extra: pip install 'slipplan[sim]')
then confirms each cell's best verified gait by a MuJoCo replay, as `slipplan simulate
OUT/jobs/JOB --torque-limits urdf` does (the job's own floor, NAO's effort limits, a control
run at mu 2): a gait that slips, falls or runs out of --replay-time-s is passed over for the
next best, until one walks. Each replay's verdict and slide are in both tables and in
OUT/jobs/JOB/replay.json and sim.json (kept: a rerun replays only what changed); best_job is
then the best replay-confirmed gait and best_verified_job verify's own.

Engines: local (worker processes on this machine, --workers N) or dask (a running Dask
scheduler: --scheduler tcp://HOST:8786; start workers with `dask worker ADDRESS --nthreads 1`
in an environment where slipplan is installed). Needs the atlas extra: pip install
'slipplan[atlas]'.

Exit status: 0 every cell has a verified gait (with --replay: a replay-confirmed one); 1 some
cell has none or a job was lost; 2 bad
input (spec, folder, missing extra, unreachable scheduler); 130 Ctrl-C or SIGTERM (the
cluster's pending jobs are cancelled; run again to resume).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan atlas``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("spec", metavar="SPEC.toml", help="atlas spec file")
    parser.add_argument("-o", "--out", required=True, metavar="OUT", help="atlas output folder")
    parser.add_argument(
        "--engine", choices=("local", "dask"), default="local", help="where jobs run [local]"
    )
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="Dask scheduler address (with --engine dask)"
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: min(2, CPUs))",
    )
    parser.add_argument(
        "--replay",
        action="store_true",
        help="confirm each cell's best verified gait by a MuJoCo replay (spec: replay = true)",
    )
    parser.add_argument(
        "--replay-time-s",
        type=float,
        default=None,
        metavar="S",
        help="wall-time limit of one replay in seconds (spec: replay_time_s; default 120)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="recompute every job and write into an existing non-atlas folder",
    )


def run(args: argparse.Namespace) -> int:
    """Check the spec, the engine and the extras, then compute the atlas."""
    import dataclasses
    import math
    import signal

    from slipplan.atlas.engines import import_extra, make_engine
    from slipplan.atlas.runner import run_atlas
    from slipplan.atlas.spec import REPLAY_TIME_MAX_S, load_atlas_spec
    from slipplan.errors import ParameterError

    import_extra("pyarrow")
    spec = load_atlas_spec(args.spec)
    if args.replay:
        spec = dataclasses.replace(spec, replay=True)
    if args.replay_time_s is not None:
        limit = args.replay_time_s
        if not (math.isfinite(limit) and 0.0 < limit <= REPLAY_TIME_MAX_S):
            valid = f"seconds, 0 < s <= {REPLAY_TIME_MAX_S:g}"
            raise ParameterError("--replay-time-s", limit, valid)
        spec = dataclasses.replace(spec, replay_time_s=float(limit))
    if spec.replay:
        from slipplan.verification.simulate import require_mujoco

        require_mujoco()  # before any job (exit 2)
    for job in spec.jobs():  # bad values fail here, before any worker starts (exit 2)
        job.load()
    engine = make_engine(args.engine, workers=args.workers, scheduler=args.scheduler)
    previous = signal.signal(signal.SIGTERM, _terminate)  # SIGTERM: the same clean stop
    try:
        result = run_atlas(spec, args.out, engine=engine, force=args.force)
    finally:
        signal.signal(signal.SIGTERM, previous)
    counts = ", ".join(f"{n} {o}" for o, n in result.counts.items() if n)
    covered = sum(bool(c["best_job"]) for c in result.cells)
    kind = "replay-confirmed" if spec.replay else "verified"
    replayed = ""
    if spec.replay:
        n = sum(int(c["n_replayed"]) for c in result.cells)
        moved = sum(c["best_job"] != c["best_verified_job"] for c in result.cells)
        replayed = f"; {n} gaits replayed, {moved} cell(s) whose best verified gait did not walk"
    print(
        f"{len(result.rows)} jobs: {counts}{replayed}; {covered}/{len(result.cells)} cells "
        f"with a {kind} gait; table: {result.paths['atlas.parquet']}"
    )
    return 0 if result.complete and covered == len(result.cells) else 1


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt
