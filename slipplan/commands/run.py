"""``slipplan run``: plan, map to NAO joints, verify from the joint angles, write everything."""

from __future__ import annotations

import argparse
import sys

NAME = "run"
HELP = "the whole job: plan a problem, map it to NAO joints, verify them, write the outputs"

_EPILOG = """\
PROBLEM is a TOML problem file (see the README, "Planning: problem files"); without it the
built-in default runs: a few steps on level wood (mu 0.5). The outputs go into OUT: plan.json
and the plan's figures, joints.csv (time s, then one column per NAOqi joint, rad),
joints_naoqi.json (ALMotion.angleInterpolation names / angleLists / timeLists),
verification.json and verification.png (the verdict and margins, checked from the joint angles
alone), summary.txt and, with --animate, walk.gif (see `slipplan animate`); with --simulate
also sim.json and sim.png (the joints replayed in MuJoCo on the problem's floor, see
`slipplan simulate --help`). They are written into a temporary folder beside OUT and moved
into place when the run has finished, so a run that fails leaves nothing behind and an earlier
OUT unchanged. An OUT that holds files is refused unless --force, which replaces it whole (no
file of the earlier run survives) and only when it holds nothing but a run's outputs.
Progress goes to stderr, one line per stage with its time.

Exit status: 0 planned and verified (and, with --simulate, the simulation walks); 1 the
joints slip somewhere (or the simulation does not walk) (outputs kept for inspection);
2 bad input, an output that cannot be written, an infeasible problem, a solver failure or an
IK failure (one line: the reason; nothing is written).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan run``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("problem", metavar="PROBLEM", nargs="?", help="problem file (.toml)")
    parser.add_argument(
        "-o", "--out", metavar="OUT", default="slipplan-out", help="output folder (slipplan-out)"
    )
    parser.add_argument("--force", action="store_true", help="replace an earlier run's OUT whole")
    parser.add_argument(
        "--rate-hz",
        type=float,
        default=100.0,
        help="joint trajectory rate (Hz, 50 to 1000, default 100)",
    )
    parser.add_argument(
        "--clearance-m", type=float, default=0.02,
        help="swing-foot clearance over the terrain (m, 0 to 0.05, default 0.02; as ik's)",
    )  # fmt: skip
    parser.add_argument(
        "--animate", action="store_true",
        help="also write walk.gif: the robot walking (see `slipplan animate --help`)",
    )  # fmt: skip
    parser.add_argument(
        "--simulate", action="store_true",
        help='also replay the joints in MuJoCo (sim.json, sim.png; needs "slipplan[sim]")',
    )  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="build the planner's solver afresh: neither read nor write the on-disk solver "
        "cache (SLIPPLAN_CACHE_DIR, else ~/.cache/slipplan)",
    )


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan run``."""
    from slipplan._io import check_output_folder
    from slipplan._validate import check_scalar
    from slipplan.limits import MAX_CLEARANCE_M, MAX_RATE_HZ
    from slipplan.motion.ik import MIN_RATE_HZ
    from slipplan.pipeline import REPLACEABLE
    from slipplan.pipeline import run as run_pipeline

    # every argument is checked before the planner starts
    check_scalar("--rate-hz", args.rate_hz, MIN_RATE_HZ, MAX_RATE_HZ, unit="Hz")
    check_scalar("--clearance-m", args.clearance_m, 0.0, MAX_CLEARANCE_M, unit="m")
    check_output_folder("--out", args.out, force=args.force, replaceable=REPLACEABLE)
    if args.no_cache:
        from slipplan.planner.cache import disable_disk_cache

        disable_disk_cache()

    def progress(stage: str, seconds: float) -> None:
        if not args.quiet:
            print(f"slipplan run: {stage:<8} {seconds:8.3f} s", file=sys.stderr)

    result = run_pipeline(
        args.problem,
        args.out,
        force=args.force,
        rate_hz=args.rate_hz,
        clearance_m=args.clearance_m,
        progress=progress,
        simulate=args.simulate,
        animate=args.animate,
    )
    print(result.summary(), end="")
    print(f"outputs: {args.out}/")
    walks = result.sim is None or result.sim.walks
    return 0 if result.verified and walks else 1
