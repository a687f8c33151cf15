"""``slipplan animate``: the robot walking, from the outputs of ``slipplan run``."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "animate"
#: The help's defaults; tests keep them equal to slipplan.plots.walk's ANIMATION_* constants
#: (not imported here: ``slipplan --help`` imports every command module).
DEFAULT_FPS = 12.5
DEFAULT_MAX_FRAMES = 150
HELP = "animate a run: NAO's joints as a stick-and-box figure with forces and friction cones"

_EPILOG = """\
RUN is a folder written by `slipplan run` (plan.json and joints.csv; the problem file that
plan.json names gives the terrain and the friction, or pass --problem). The robot is placed
from its joint angles alone as the verification does (a sole in contact does not move), and
drawn in side, front and top views with the terrain, the planned footholds, the COM, each
stance foot's ground force and its friction cone coloured by utilisation |f_t| / (mu f_n),
and a time bar. The animation plays in real time at --fps frames per second of walk time,
with at most --max-frames frames (fewer frames per second for long walks).

Output: .gif (pillow) or, where matplotlib finds ffmpeg, .mp4. An existing file is refused
unless --force. Exit status: 0 written; 2 bad input.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan animate``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("run", metavar="RUN", help="output folder of `slipplan run`")
    parser.add_argument(
        "-o", "--out", metavar="FILE", default=None,
        help="animation file (.gif or .mp4; default RUN/walk.gif)",
    )  # fmt: skip
    parser.add_argument("--problem", metavar="TOML", help="problem file, if plan.json's is gone")
    parser.add_argument(
        "--fps", type=float, default=None,
        help=f"frames per second of walk time (default {DEFAULT_FPS:g}, as run --animate)",
    )  # fmt: skip
    parser.add_argument(
        "--max-frames", type=int, default=None,
        help=f"largest number of frames (default {DEFAULT_MAX_FRAMES}, as run --animate)",
    )  # fmt: skip
    parser.add_argument(
        "--dpi", type=float, default=72.0, help="frame resolution (dots per inch, default 72)"
    )
    parser.add_argument("--force", action="store_true", help="overwrite FILE if it exists")


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan animate``."""
    import dataclasses

    from slipplan.errors import OutputExists, ParameterError
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.pipeline import ANIMATION_FILE, verification_model
    from slipplan.planner.result import Plan
    from slipplan.plots.walk import ANIMATION_FPS, ANIMATION_MAX_FRAMES, animate_walk
    from slipplan.verification.anchor import verification_anchor_m
    from slipplan.verification.surface import Surface
    from slipplan.verification.verify import verify

    folder = Path(args.run)
    for name in ("plan.json", "joints.csv"):
        if not (folder / name).is_file():
            raise ParameterError("RUN", str(folder), f"a `slipplan run` folder with {name}")
    out = Path(args.out) if args.out else folder / ANIMATION_FILE
    if out.exists() and not args.force:
        raise OutputExists(str(out))
    if not out.parent.is_dir():
        raise ParameterError("--out", str(out), "a file in an existing folder")
    if not 10.0 <= args.dpi <= 300.0:
        raise ParameterError("--dpi", args.dpi, "10 to 300 dots per inch")
    planned = Plan.from_json(folder / "plan.json")
    if args.problem is not None:
        from slipplan.problem import load_problem

        planned = dataclasses.replace(planned, problem=load_problem(args.problem))
    if planned.problem is None:
        raise ParameterError(
            "--problem", None, "the problem file (plan.json's problem_file is gone)"
        )
    trajectory = JointTrajectory.from_csv(folder / "joints.csv")
    anchor = verification_anchor_m(planned, trajectory.contacts)[:2]
    surface = Surface(planned.problem.terrain, planned.problem.friction)
    model = verification_model(planned.problem)  # as `slipplan run` verified it
    report = verify(trajectory, surface, anchor_xy_m=anchor, model=model)
    animate_walk(
        trajectory, report, planned, out, anchor_xy_m=anchor,
        fps=ANIMATION_FPS if args.fps is None else args.fps,
        max_frames=ANIMATION_MAX_FRAMES if args.max_frames is None else args.max_frames,
        dpi=args.dpi,
    )  # fmt: skip
    print(f"{out}: {report.verdict}, {trajectory.times_s[-1]:.2f} s of walk")
    return 0
