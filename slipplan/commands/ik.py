"""``slipplan ik``: a plan or gait targets -> NAO joint trajectory (CSV or NAOqi JSON)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

NAME = "ik"
HELP = "turn a plan.json or a targets .npz into NAO joint angles with whole-body IK (placo)"

_EPILOG = """\
TARGETS is either a plan.json written by `slipplan plan` (its times, com and footholds are
used; a file with just those keys works too), a folder holding one (`slipplan plan -o OUT`,
a batch or atlas job folder), or a gait-targets .npz written by
slipplan.motion.targets.GaitTargets.to_npz. The output is a CSV (time_s, then one column per NAOqi
joint in rad, then contacts and tracking errors) or, for a .json name, the arguments of
NAOqi's ALMotion.angleInterpolation.

Exit status: 0 the trajectory tracks every target within tolerance; 2 bad input, or a target
the IK cannot track (the message names the sample, its time, the task and the error).
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``slipplan ik``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = _EPILOG
    parser.add_argument(
        "targets", metavar="TARGETS", help="plan.json, a folder holding one, or targets .npz"
    )
    parser.add_argument("-o", "--out", required=True, metavar="JOINTS", help="joints .csv/.json")
    parser.add_argument(
        "--rate-hz",
        type=float,
        default=100.0,
        help="sampling rate of the joints (Hz, 50 <= rate <= 1000, default 100)",
    )
    parser.add_argument(
        "--clearance-m",
        type=float,
        default=0.02,
        help="swing-foot clearance over the terrain, for plans (m, 0 to 0.05, default 0.02)",
    )
    parser.add_argument(
        "--com-offset-m",
        type=float,
        default=0.0,
        help="height added to a plan's COM (m, -0.2 to 0.2, default 0). Plans of the NAO model "
        "already carry the whole-body COM the IK tracks; use it only for plans made with the "
        "paper's point-leg robot "
        '(`model = "paper"`), whose point mass sits at the hips',
    )
    parser.add_argument(
        "--tolerance-m",
        type=float,
        default=1e-3,
        help="COM/sole tolerance (m, 0 < tol <= 0.05, default 0.001)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite JOINTS if it exists")


def run(args: argparse.Namespace) -> int:
    """Run ``slipplan ik``."""
    from slipplan._io import check_output_file
    from slipplan._validate import check_scalar
    from slipplan.limits import MAX_CLEARANCE_M, MAX_RATE_HZ
    from slipplan.motion.ik import to_joints

    # its lower bound (MIN_RATE_HZ) is the IK's own check, named rate_hz
    check_scalar("--rate-hz", args.rate_hz, 0.0, MAX_RATE_HZ, low_inclusive=False, unit="Hz")
    check_scalar("--clearance-m", args.clearance_m, 0.0, MAX_CLEARANCE_M, unit="m")
    check_scalar("--com-offset-m", args.com_offset_m, -0.2, 0.2, unit="m")
    check_scalar("--tolerance-m", args.tolerance_m, 0.0, 0.05, low_inclusive=False, unit="m")
    out = check_output_file("--out", args.out, force=args.force, suffixes=(".csv", ".json"))
    targets = _load_targets(Path(args.targets), args.rate_hz, args.clearance_m, args.com_offset_m)
    trajectory = to_joints(targets, rate_hz=args.rate_hz, tolerance_m=args.tolerance_m)
    if out.suffix.lower() == ".csv":
        trajectory.to_csv(out, force=args.force)
    else:
        trajectory.to_naoqi_json(out, force=args.force)
    worst = {task: float(err.max()) for task, err in trajectory.tracking_errors.items()}
    sole_rad = max(worst["left_sole_orientation"], worst["right_sole_orientation"])
    print(
        f"{out}: {len(trajectory.times_s)} samples over {trajectory.times_s[-1]:.3f} s at "
        f"{args.rate_hz:g} Hz; worst COM error {worst['com'] * 1e3:.3f} mm, sole "
        f"{max(worst['left_sole_position'], worst['right_sole_position']) * 1e3:.3f} mm and "
        f"{sole_rad * 1e3:.2f} mrad, trunk {worst['trunk_orientation'] * 1e3:.1f} mrad",
        file=sys.stdout,
    )
    return 0


def _load_targets(path: Path, rate_hz: float, clearance_m: float, com_dz_m: float):  # type: ignore[no-untyped-def]
    """GaitTargets from a targets .npz or a plan JSON."""
    from slipplan._io import read_text
    from slipplan.errors import DataFileError, ParameterError
    from slipplan.motion.targets import GaitTargets, targets_from_plan

    if path.is_dir():  # a plan's folder
        path = path / "plan.json"
    if not path.is_file():
        raise ParameterError(
            "TARGETS", str(path), "an existing plan.json, a folder holding one, or a targets .npz"
        )
    if path.suffix.lower() == ".npz":
        return GaitTargets.from_npz(path)
    try:
        data = json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise DataFileError(str(path), f"not valid JSON ({exc.msg}, line {exc.lineno})") from exc
    plan: Any
    if isinstance(data, dict) and "format" in data:
        from slipplan.planner.result import Plan

        plan = Plan.from_json(path)
    else:
        plan = _minimal_plan(path, data)
    try:
        return targets_from_plan(
            plan, rate_hz=rate_hz, clearance_m=clearance_m, com_offset_m=(0.0, 0.0, com_dz_m)
        )
    except ParameterError as exc:
        raise DataFileError(
            str(path), f"footholds and COM do not make gait targets: {exc}"
        ) from exc


class _MinimalPlan:
    """The keys of plan.json the IK needs: times, com, footholds (no exact COM sampler)."""

    def __init__(self, times_s, com_m, footholds) -> None:  # type: ignore[no-untyped-def]
        self.times_s, self.com_m, self.footholds = times_s, com_m, footholds


def _minimal_plan(path: Path, data: object) -> _MinimalPlan:
    import numpy as np

    from slipplan.errors import DataFileError
    from slipplan.motion.targets import ContactSpan

    try:
        fields = data if isinstance(data, dict) else {}
        times = np.asarray(fields["times"], dtype=float)
        com = np.asarray(fields["com"], dtype=float)
        footholds = [
            ContactSpan(
                side=str(f["side"]),
                position_m=tuple(float(v) for v in f["position"]),  # type: ignore[arg-type]
                normal=tuple(float(v) for v in f.get("normal", (0, 0, 1))),  # type: ignore[arg-type]
                t_start_s=float(f["t_start"]),
                t_end_s=float(f["t_end"]),
            )
            for f in fields["footholds"]
        ]
    except (KeyError, TypeError, ValueError) as exc:
        need = "times, com and footholds with side, position, t_start, t_end"
        raise DataFileError(str(path), f"not a plan (needs {need}): {exc!r}") from exc
    return _MinimalPlan(times, com, footholds)
