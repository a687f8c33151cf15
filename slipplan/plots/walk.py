"""The robot walking, as an animation: a verified joint trajectory with its forces.

:func:`animate_walk` places the robot as the verification placed it and draws, frame by
frame, its skeleton, the contact forces, their friction cones and the utilisation
(:class:`~slipplan.plots.animation.WalkAnimation`). ``slipplan run --animate`` and
``slipplan animate`` write it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from slipplan.errors import ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.planner.result import Plan
from slipplan.verification.anchor import verification_anchor_m
from slipplan.verification.verify import VerificationReport

__all__ = ["ANIMATION_FPS", "ANIMATION_MAX_FRAMES", "animate_walk"]

#: Animation defaults: frames per second of walk time, and at most this many frames.
ANIMATION_FPS = 12.5
ANIMATION_MAX_FRAMES = 150


def animate_walk(
    trajectory: JointTrajectory,
    report: VerificationReport,
    planned: Plan,
    path: str | Path,
    *,
    anchor_xy_m: ArrayLike | None = None,
    fps: float = ANIMATION_FPS,
    max_frames: int = ANIMATION_MAX_FRAMES,
    dpi: float = 72.0,
) -> Path:
    """Write an animation of the robot walking (``.gif``; ``.mp4`` where ffmpeg is installed).

    The robot is placed as the verification placed it (:func:`slipplan.verification.kinematics.
    trajectory_kinematics` on the plan's terrain, first stance sole at ``anchor_xy_m``);
    forces, cones and utilisation come from ``report``.

    Args:
        trajectory: The joint angles that were verified.
        report: Their verification (same samples).
        planned: The plan: footholds, its problem's terrain, name and mu for the title.
        path: Output file (``.gif`` or ``.mp4``).
        anchor_xy_m: World (x, y) of the first stance sole (m); default the plan's.
        fps: Frames per second of walk time; the animation plays in real time (when
            ``max_frames`` caps the frames, at a lower frame rate).
        max_frames: Largest number of frames (>= 2).
        dpi: Resolution of the frames (dots per inch; the figure is 9 x 5.6 in).

    Returns:
        ``path``.

    Raises:
        ParameterError: Bad ``fps``, ``max_frames`` or file suffix, or ``report`` not of
            ``trajectory``.
    """
    from slipplan.plots.animation import WalkAnimation
    from slipplan.plots.style import problem_title
    from slipplan.verification.kinematics import trajectory_kinematics
    from slipplan.verification.skeleton import frame_samples, skeleton

    if report.times_s.shape != trajectory.times_s.shape:
        raise ParameterError("report", "<other samples>", "the verification of `trajectory`")
    terrain = planned.problem.terrain if planned.problem is not None else None
    if anchor_xy_m is None:
        anchor_xy_m = verification_anchor_m(planned, trajectory.contacts)[:2]
    anchor = anchor_xy_m
    kin = trajectory_kinematics(trajectory, terrain=terrain, anchor_xy_m=anchor)
    samples = frame_samples(trajectory.times_s, fps, max_frames)
    name = planned.problem.name if planned.problem is not None else None
    title = f"{problem_title(name, [f.mu for f in planned.footholds])}: {report.verdict}"
    figure = WalkAnimation(
        skeleton(trajectory, kin, samples),
        report,
        terrain=terrain,
        footholds=[(f.side, f.position_m) for f in planned.footholds],
        title=title,
        dpi=dpi,
    )
    step_s = float(np.mean(np.diff(trajectory.times_s[samples]))) if samples.size > 1 else 1.0
    return figure.save(path, fps=1.0 / step_s)
