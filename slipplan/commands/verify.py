"""``slipplan verify``: check a NAO joint trajectory against slipping, from its joint angles."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "verify"
HELP = "verify a NAO joint trajectory (CSV or NAOqi JSON) against slipping on a surface"

_EPILOG = """\
JOINTS is a CSV (time_s, then one column per NAOqi joint in rad, optionally contact_left,
contact_right and tracking errors) or a NAOqi angleInterpolation JSON, as written by
`slipplan ik`. The surface is either --mu (level ground, one friction coefficient) or
--problem (the terrain and friction patches of a TOML problem file; the first stance sole is
placed at the problem's start position). Forward kinematics gives the COM and the soles.
--model wrench (the default; NAO's soles are 160 x 88 mm): the whole-body centroidal momentum
gives the total ground wrench, distributed over the stance soles with each centre of pressure
on its sole and each force in its friction cone (the smallest worst utilisation); each foot
is stick, slip, tip (no distribution keeps the CoPs on the soles) or separation per sample.
--model leg_axis: the paper's model, each foot in contact pushes along sole -> COM. Contacts
come from the file, or are inferred from the sole gap and speed when the file has none (or
with --infer-contacts).

Exit status: 0 verified (no foot slips or tips at any sample); 1 a slip or tip was found;
2 bad input.
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan verify``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("joints", metavar="JOINTS", help="joint trajectory (.csv or .json)")
    surface = parser.add_mutually_exclusive_group(required=True)
    surface.add_argument("--mu", type=float, help="friction coefficient of level ground (> 0)")
    surface.add_argument("--problem", metavar="TOML", help="problem file: terrain and friction")
    parser.add_argument(
        "--model", default="wrench", metavar="{wrench,leg_axis}",
        help="contact model: sole wrench cones (default) or the paper's leg axis",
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
    from slipplan.errors import OutputExists, ParameterError
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.verification.kinematics import first_anchor
    from slipplan.verification.surface import Surface
    from slipplan.verification.verify import verify

    outputs = [(flag, Path(p)) for flag, p in (("--out", args.out), ("--plot", args.plot)) if p]
    for flag, path in outputs:
        if path.exists() and not args.force:
            raise OutputExists(str(path))
        if not path.parent.is_dir():
            raise ParameterError(flag, str(path), "a file in an existing folder")
    joints = Path(args.joints)
    suffix = joints.suffix.lower()
    if suffix == ".csv":
        trajectory = JointTrajectory.from_csv(joints)
    elif suffix == ".json":
        trajectory = JointTrajectory.from_naoqi_json(joints)
    else:
        raise ParameterError("JOINTS", str(joints), "a .csv or NAOqi .json joint trajectory")

    anchor = (0.0, 0.0)
    problem = None
    if args.problem is not None:
        from slipplan.problem import load_problem

        problem = load_problem(args.problem)
        surface = Surface(problem.terrain, problem.friction)
        used = None if args.infer_contacts else trajectory.contacts
        anchor = (problem.start.left_m, problem.start.right_m)[first_anchor(used)]
    else:
        surface = args.mu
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
    )
    if args.out:
        report.to_json(args.out, force=args.force)
    if args.plot:
        from slipplan.plots.verify import utilisation_figure

        name = problem.name if problem is not None else None
        utilisation_figure(report, name=name).savefig(args.plot, dpi=120)
    print(report.summary())
    return 0 if report.verified else 1
