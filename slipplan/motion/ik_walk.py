"""The placo baseline: NAO walks from placo's own ``WalkPatternGenerator``, as gait targets.

placo's walk generator (LIPM/ZMP preview on flat ground, constant COM height) knows nothing
about friction; :mod:`examples.placo_walk_comparison` feeds its walks through slipplan's IK and
verification to show what that costs on slippery floors. placo is imported inside the function
only (this module and :mod:`slipplan.motion.ik` are the only ones that use it).

Step semantics (as placo's repetitive footstep planner and NAOqi's ``MaxStepX``): each
footstep lands ``step_length_m`` ahead of the previous one (of the other foot); the last one
closes the stance.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slipplan._validate import check_scalar
from slipplan.errors import ParameterError
from slipplan.motion.swing import matrix_to_rpy
from slipplan.motion.targets import GaitTargets


@dataclass(frozen=True)
class WalkSpec:
    """One placo walk (lengths in m, durations in s).

    Attributes:
        name: Label for reports.
        step_length_m: Forward distance of each footstep from the previous one (m).
        n_steps: Number of footsteps after the two start feet (the last closes the stance).
        single_support_s: Duration of each single support (s).
        double_support_s: Duration of each double support between steps (s).
        com_height_m: Constant COM height above the floor (m).
        foot_height_m: Swing-foot apex height (m).
    """

    name: str
    step_length_m: float
    n_steps: int = 4
    single_support_s: float = 0.4
    double_support_s: float = 0.2
    com_height_m: float = 0.25
    foot_height_m: float = 0.02


def placo_walk_targets(
    walk: WalkSpec,
    *,
    rate_hz: float = 100.0,
    feet_y_m: float = 0.05,
    urdf_path: str | Path | None = None,
) -> GaitTargets:
    """Sample placo's walk pattern for ``walk`` into :class:`GaitTargets`.

    The feet start side by side at y = +-feet_y_m; the left foot swings first. Contacts: both
    feet in double support, the support foot in single support.

    Note:
        placo's footstep planner refuses footsteps whose outlines come closer than 1 cm, so its
        foot width is set to 70 mm (NAO's soles are 88 mm wide, 100 mm apart); this only
        shrinks the ZMP support polygons, which makes placo's walk more conservative.
    """
    import placo

    from slipplan.robots import nao_urdf_path

    rate = check_scalar("rate_hz", rate_hz, 0.0, None, low_inclusive=False, unit="Hz")
    if not isinstance(walk.n_steps, int) or walk.n_steps < 2:
        raise ParameterError("n_steps", walk.n_steps, "an integer >= 2")
    ss = check_scalar("single_support_s", walk.single_support_s, 0.0, None, low_inclusive=False)
    ds = check_scalar("double_support_s", walk.double_support_s, 0.0, None)
    path = Path(urdf_path) if urdf_path is not None else nao_urdf_path()
    with _quiet_stderr():  # HumanoidRobot prints warnings about frames NAO does not need
        robot = placo.HumanoidRobot(str(path))
    params = placo.HumanoidParameters()
    params.single_support_timesteps = 10
    params.single_support_duration = ss
    params.double_support_ratio = ds / ss
    params.startend_double_support_ratio = max(1.0, 2.0 * ds / ss)
    params.planned_timesteps = 100
    params.walk_com_height = check_scalar("com_height_m", walk.com_height_m, 0.0, None)
    params.walk_foot_height = check_scalar("foot_height_m", walk.foot_height_m, 0.0, None)
    params.walk_trunk_pitch = 0.0
    params.walk_foot_rise_ratio = 0.2
    params.foot_length = 0.16
    params.foot_width = 0.07
    params.feet_spacing = 2.0 * feet_y_m
    params.zmp_margin = 0.01
    params.walk_max_dx_forward = max(0.08, walk.step_length_m)
    params.walk_max_dx_backward = 0.04
    params.walk_max_dy = 0.04
    params.walk_max_dtheta = 0.35
    left, right = np.eye(4), np.eye(4)
    left[1, 3], right[1, 3] = feet_y_m, -feet_y_m
    planner = placo.FootstepsPlannerRepetitive(params)
    planner.configure(float(walk.step_length_m), 0.0, 0.0, int(walk.n_steps))
    footsteps = planner.plan(placo.HumanoidRobot_Side.left, left, right)
    supports = placo.FootstepsPlanner.make_supports(
        footsteps, 0.0, True, params.has_double_support(), True
    )
    generator = placo.WalkPatternGenerator(robot, params)
    plan = generator.plan(supports, np.array([0.0, 0.0, walk.com_height_m]), 0.0)
    count = int(np.floor(plan.t_end * rate + 1e-6)) + 1
    times = np.arange(count) / rate
    com = np.array([plan.get_p_world_CoM(t) for t in times])
    soles = [np.array([plan.get_T_world_left(t) for t in times]),
             np.array([plan.get_T_world_right(t) for t in times])]  # fmt: skip
    trunk = matrix_to_rpy(np.array([plan.get_R_world_trunk(t) for t in times]))
    contacts = np.zeros((count, 2), dtype=bool)
    for k, t in enumerate(times):
        if plan.support_is_both(t):
            contacts[k] = True
        else:
            contacts[k, 0 if str(plan.support_side(t)) == "left" else 1] = True
    return GaitTargets(times, com, soles[0], soles[1], trunk, contacts)


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence C++ writes to file descriptor 2 for the duration."""
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
