"""``slipplan verify``: check a NAO joint trajectory against slipping, from its joint angles."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from slipplan.problem import Problem

NAME = "verify"
HELP = "verify a NAO joint trajectory (CSV or NAOqi JSON) against slipping on a surface"

_EPILOG = """\
JOINTS is a CSV (time_s, then one column per NAOqi joint in rad, optionally contact_left,
contact_right and tracking errors) or a NAOqi angleInterpolation JSON, as written by
`slipplan ik`, or a folder holding joints.csv (written by `slipplan run -o OUT`). The surface
is either --mu (level ground, one friction coefficient) or --problem (the terrain and
friction patches of a TOML problem file; the first stance sole is placed at the problem's
start position); with neither, a folder's plan.json gives the problem file (the one it names,
relative to the folder, else the problem.toml beside it; either only if it still gives the
plan's footholds). Forward kinematics gives the COM and the soles.
--model wrench (the default; NAO's soles are 160 x 88 mm): the whole-body centroidal momentum
gives the total ground wrench, distributed over the stance soles with each centre of pressure
on its sole and each force in its friction cone (the smallest worst utilisation); each foot
is stick, slip, tip (no distribution keeps the CoPs on the soles) or separation per sample.
--model leg_axis: the paper's model, each foot in contact pushes along sole -> COM. Contacts
come from the file, or are inferred from the sole gap and speed when the file has none (or
with --infer-contacts). --double-support (wrench model only) picks how a double support is
judged: compliance and slide are measured against the MuJoCo replay in the README.

Refused (exit 2, one line): a missing leg joint, a joint past its URDF limits by more than
0.1 rad, times that are not seconds (a median spacing outside 0.1 ms to 0.5 s), and a
trajectory the contact model cannot balance at more than 5 % of its loaded samples (it does
not match the surface or the model: a slope checked with --mu, wrong units). With --mu, soles
tilted more than 3 deg from the trunk's horizontal draw a one-line warning (use --problem).

Exit status: 0 verified (no foot slips or tips at any sample); 1 a slip or tip was found;
2 bad input or a trajectory that cannot be judged.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan verify``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument(
        "joints", metavar="JOINTS", help="joint trajectory (.csv or .json) or a run folder"
    )
    surface = parser.add_mutually_exclusive_group()
    surface.add_argument("--mu", type=float, help="friction coefficient of level ground (> 0)")
    surface.add_argument("--problem", metavar="TOML", help="problem file: terrain and friction")
    parser.add_argument(
        "--model", default="wrench", metavar="{wrench,leg_axis}",
        help="contact model: sole wrench cones (default) or the paper's leg axis",
    )  # fmt: skip
    parser.add_argument(
        "--double-support", default="friction_optimal",
        choices=("friction_optimal", "compliance", "slide"),
        help="wrench model's double-support check: the split that loads the cones least "
        "(default), also the servo-compliance split's trailing sole in its cone, or that "
        "sole's estimated slide within 1 mm (README: 'Where verify and the replay part')",
    )  # fmt: skip
    parser.add_argument(
        "--no-effort-limits", dest="effort_limits", action="store_false",
        help="wrench model: judge friction alone, without the stance ankles' URDF effort limits "
        "(on by default; README: 'Where verify and the replay part')",
    )  # fmt: skip
    parser.add_argument("-o", "--out", metavar="REPORT", help="write the report as JSON")
    parser.add_argument("--plot", metavar="PNG", help="write the utilisation figure")
    parser.add_argument("--force", action="store_true", help="overwrite REPORT / PNG")
    parser.add_argument(
        "--infer-contacts", action="store_true", help="ignore the file's contact columns"
    )
    parser.add_argument(
        "--anchor-xy", type=float, nargs=2, metavar=("X", "Y"), default=None,
        help="world x y of the first stance sole (m); default the problem's start or 0 0",
    )  # fmt: skip
    from slipplan.verification.kinematics import GAP_TOL_M, VELOCITY_TOL_MPS

    parser.add_argument(
        "--gap-tol-m", type=float, default=GAP_TOL_M,
        help="largest gap of a sole in contact (m; default %(default)g)",
    )  # fmt: skip
    parser.add_argument(
        "--velocity-tol-mps", type=float, default=VELOCITY_TOL_MPS,
        help="largest speed of a sole at rest (m/s; default %(default)g)",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan verify``."""
    from slipplan._io import check_image_file, check_output_file, write_files
    from slipplan.errors import DataFileError, ParameterError
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.verification.kinematics import first_anchor
    from slipplan.verification.surface import Surface
    from slipplan.verification.verify import verify

    if args.model != "wrench" and args.double_support != "friction_optimal":
        raise ParameterError("--double-support", args.double_support, "a check of --model wrench")
    if args.out is not None:
        check_output_file("--out", args.out, force=args.force)
    if args.plot is not None:
        check_image_file("--plot", args.plot, force=args.force)
    if args.out is not None and args.plot is not None and Path(args.out) == Path(args.plot):
        raise ParameterError("--plot", args.plot, "a file other than --out")
    folder = Path(args.joints) if Path(args.joints).is_dir() else None
    joints = Path(args.joints) if folder is None else folder / "joints.csv"
    if folder is not None and not joints.is_file():
        raise ParameterError("JOINTS", str(folder), "a folder holding joints.csv (run -o OUT)")
    problem = None
    if args.problem is not None:
        from slipplan.problem import load_problem

        problem = load_problem(args.problem)
    elif args.mu is None:
        problem = folder_problem(folder)
    suffix = joints.suffix.lower()
    if suffix == ".csv":
        trajectory = JointTrajectory.from_csv(joints)
    elif suffix == ".json":
        trajectory = JointTrajectory.from_naoqi_json(joints)
    else:
        raise ParameterError("JOINTS", str(joints), "a .csv or NAOqi .json joint trajectory")

    anchor = (0.0, 0.0)
    if problem is not None:
        surface = Surface(problem.terrain, problem.friction)
        used = None if args.infer_contacts else trajectory.contacts
        anchor = (problem.start.left_m, problem.start.right_m)[first_anchor(used)]
    else:
        surface = args.mu
        _warn_if_not_level(trajectory)
    if args.anchor_xy is not None:
        anchor = tuple(args.anchor_xy)
    contacts = None
    if args.infer_contacts:
        trajectory = JointTrajectory(
            trajectory.times_s, trajectory.joint_names, trajectory.positions_rad
        )
    report = verify(
        trajectory,
        surface,
        contacts,
        anchor_xy_m=anchor,
        gap_tol_m=args.gap_tol_m,
        velocity_tol_mps=args.velocity_tol_mps,
        model=args.model,
        double_support=args.double_support,
        effort_limits=None if args.effort_limits else False,
    )
    if not report.matches:  # no verdict to give: nothing is written
        raise DataFileError(str(joints), report.mismatch)
    files: list[tuple[str, Callable[[Path], object]]] = []
    if args.out is not None:
        files.append((args.out, lambda tmp: report.to_json(tmp, force=True)))
    if args.plot is not None:
        from slipplan.plots.verify import utilisation_figure

        fmt = Path(args.plot).suffix[1:].lower()
        name = problem.name if problem is not None else None
        figure = utilisation_figure(report, name=name)
        files.append((args.plot, lambda tmp: figure.savefig(tmp, format=fmt, dpi=120)))
    write_files(files, force=args.force)  # both or neither
    print(report.summary())
    return 0 if report.verified else 1


def folder_problem(folder: Path | None) -> Problem:
    """The problem of a run folder's plan.json (``Plan.from_json``: the problem file it names,
    else the problem.toml beside it), for a command given no floor.

    Raises:
        ParameterError: No folder, no plan.json in it, or no problem file that gives the
            plan's footholds.
    """
    from slipplan.errors import ParameterError
    from slipplan.planner.result import Plan

    plan = folder / "plan.json" if folder is not None else None
    problem = Plan.from_json(plan).problem if plan is not None and plan.is_file() else None
    if problem is None:
        raise ParameterError(
            "--mu / --problem",
            None,
            "a floor: --mu MU or --problem TOML (or a folder whose plan.json names a problem "
            "file, or holds a problem.toml beside it, that gives the plan's footholds)",
        )
    return problem


def _warn_if_not_level(trajectory: object) -> None:
    """One line on stderr when the stance soles are tilted against the trunk: the trajectory
    was made for a slope, and ``--mu`` (level ground) misjudges it."""
    import math
    import sys

    from slipplan.verification.inputs import LEVEL_TOLERANCE_RAD, check_trajectory, sole_tilt_rad
    from slipplan.verification.kinematics import default_nao, relative_kinematics

    nao = default_nao()
    check_trajectory(trajectory, nao)  # refuse bad input before measuring it
    _, soles = relative_kinematics(trajectory, nao)  # type: ignore[arg-type]
    tilt = sole_tilt_rad(soles, getattr(trajectory, "contacts", None))
    if tilt > LEVEL_TOLERANCE_RAD:
        print(
            f"slipplan verify: warning: the stance soles are tilted {math.degrees(tilt):.1f} deg "
            f"from the trunk's horizontal (more than {math.degrees(LEVEL_TOLERANCE_RAD):g} deg): "
            "--mu means level ground; give the terrain with --problem",
            file=sys.stderr,
        )
