"""``slipplan simulate``: replay an output folder's joint trajectory in MuJoCo."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from slipplan.verification.simulate import SimReport

NAME = "simulate"
#: How far from z = 0 and from a vertical normal a foothold may be and count as level (m, -).
_LEVEL_TOL_M = 1e-6
HELP = "replay an output folder's joints.csv in MuJoCo (physics ground truth: walks/slips/falls)"

_EPILOG = """\
OUT is a folder written by `slipplan run` (or any folder with a joints.csv; plan.json, when
present, gives the COM to track and the first stance foothold). The floor is --mu (level
ground) or --problem (terrain and friction patches of a TOML problem file); with neither, the
problem file that plan.json names (its problem_file, relative to OUT: the stairs, slope or
height map the plan was made for; a batch or atlas job folder's problem.toml), else a
problem.toml beside plan.json (a moved or renamed job folder); if neither gives the plan's
footholds (gone, or edited since), the mu of plan.json's footholds on level ground,
refused when the footholds are not on level ground at z = 0 (then give --problem). NAO (the
package's URDF, free-floating, 160 x 88 mm sole boxes) stands in the first posture, settles for
0.5 s, the PD servos track the joints at 1 kHz, and the last posture is held for 0.5 s. The
same joints are replayed on a floor of --control-mu to measure the noise floor: a stance phase
slips when its sole slides more than 1 mm beyond the control run's slide of that phase. The
robot falls when its trunk tilts more than 30 deg or its COM sinks below 70 % of its settled
height. NAO's LHipYawPitch and RHipYawPitch are one motor; the replay drives them as two
servos tracking the same angle unless --couple-hip-yaw-pitch ties them (an equality
constraint, the left servo driving both within one motor's effort limit).

Writes OUT/sim.json (figures and thresholds, SI units) and OUT/sim.png, and prints one line.
Exit status: 0 walks; 1 slips, falls or needs more than the effort limits (--torque-limits
off); 2 bad input (or mujoco missing: pip install "slipplan[sim]").
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan simulate``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument("out", metavar="OUT", help="output folder holding joints.csv")
    surface = parser.add_mutually_exclusive_group()
    surface.add_argument("--mu", type=float, help="friction coefficient of level ground (> 0)")
    surface.add_argument("--problem", metavar="TOML", help="problem file: terrain and friction")
    parser.add_argument("--force", action="store_true", help="overwrite sim.json / sim.png")
    parser.add_argument(
        "--torque-limits", choices=("urdf", "off"), default="off",
        help="clamp the servos and joints to the URDF effort limits (urdf) or replay "
        "ideal servos (off, default)",
    )  # fmt: skip
    parser.add_argument(
        "--control-mu", type=float, default=2.0,
        help="friction of the noise-floor control run (default 2)",
    )  # fmt: skip
    parser.add_argument(
        "--couple-hip-yaw-pitch", action="store_true",
        help="replay LHipYawPitch and RHipYawPitch as NAO's one motor (an equality "
        "constraint, the left servo driving both) instead of two servos (default)",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan simulate``."""
    from slipplan.errors import OutputExists, ParameterError
    from slipplan.verification.simulate import require_mujoco

    require_mujoco()
    out = Path(args.out)
    joints = out / "joints.csv"
    if not joints.is_file():
        raise ParameterError("OUT", str(out), "a folder holding joints.csv (slipplan run -o OUT)")
    targets = [out / "sim.json", out / "sim.png"]
    for path in targets:
        if path.exists() and not args.force:
            raise OutputExists(str(path))
    report = simulate_folder(
        out,
        mu=args.mu,
        problem=args.problem,
        torque_limits=args.torque_limits == "urdf",
        control_mu=args.control_mu,
        couple_hip_yaw_pitch=args.couple_hip_yaw_pitch,
    )
    report.to_json(targets[0], force=args.force)
    from slipplan.plots.simulate import report_figure

    report_figure(report).savefig(targets[1], dpi=110)
    print(report.summary())
    return 0 if report.walks else 1


def simulate_folder(
    out: Path,
    *,
    mu: float | None = None,
    problem: str | Path | None = None,
    torque_limits: bool = False,
    control_mu: float | None = 2.0,
    couple_hip_yaw_pitch: bool = False,
) -> SimReport:
    """Simulate ``out/joints.csv`` on the surface chosen like the command line does
    (``couple_hip_yaw_pitch``: :attr:`ContactSettings.couple_hip_yaw_pitch
    <slipplan.verification.simulate.ContactSettings.couple_hip_yaw_pitch>`)."""
    from slipplan.errors import ParameterError
    from slipplan.motion.trajectory import JointTrajectory
    from slipplan.planner.result import Plan
    from slipplan.verification.simulate import ContactSettings, simulate

    trajectory = JointTrajectory.from_csv(out / "joints.csv")
    plan = Plan.from_json(out / "plan.json") if (out / "plan.json").is_file() else None
    surface: object
    if problem is not None:
        from slipplan.problem import load_problem

        surface = load_problem(problem)
    elif mu is not None:
        surface = mu
    elif plan is not None and plan.problem is not None:
        surface = plan.problem  # the terrain and friction the plan was made for
    elif plan is not None:
        level = all(
            abs(f.position_m[2]) <= _LEVEL_TOL_M and abs(f.normal[2] - 1.0) <= _LEVEL_TOL_M
            for f in plan.footholds
        )
        if not level:
            raise ParameterError(
                "--problem",
                None,
                "the problem file: plan.json's footholds are not on level ground and its "
                "problem_file is gone or no longer gives them (a batch or atlas job's floor)",
            )
        surface = min(f.mu for f in plan.footholds)
    else:
        raise ParameterError("--mu / --problem", None, "a floor: --mu MU or --problem TOML")
    settings = ContactSettings(couple_hip_yaw_pitch=couple_hip_yaw_pitch)
    return simulate(
        trajectory,
        surface,
        plan=plan,
        torque_limits=torque_limits,
        control_mu=control_mu,
        settings=settings,
    )
