"""Hand-made gait targets (kinematic, not planned): standing still or swaying, and a straight
walk. For tests, benchmarks, the IK command's demos and the placo comparison; plans become
targets with :func:`slipplan.motion.targets.targets_from_plan`.

World frame: x forward, y left, z up (m).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.geometry import SIDES
from slipplan.motion.targets import ContactSpan, GaitTargets, sample_times, targets_from_footholds
from slipplan.terrain import Terrain

__all__ = ["standing_targets", "walk_targets"]


def standing_targets(
    duration_s: float = 1.0,
    *,
    rate_hz: float = 100.0,
    feet_y_m: float = 0.05,
    feet_x_m: float = 0.0,
    com_m: ArrayLike = (0.0, 0.0, 0.26),
    sway_m: ArrayLike = (0.0, 0.0, 0.0),
    sway_period_s: float = 1.0,
) -> GaitTargets:
    """Both feet flat on z = 0 and a COM holding still or swaying sinusoidally.

    Args:
        duration_s: Length (s).
        rate_hz: Sampling rate (Hz).
        feet_y_m: Left sole at y = +feet_y_m, right sole at -feet_y_m (m).
        feet_x_m: Left sole at x = +feet_x_m, right sole at -feet_x_m (m): a split stance.
        com_m: Mean COM position (3,), m.
        sway_m: Amplitude of the COM sway along x, y, z (3,), m.
        sway_period_s: Period of the sway (s).
    """
    duration = check_scalar("duration_s", duration_s, 0.0, None, low_inclusive=False, unit="s")
    rate = check_scalar("rate_hz", rate_hz, 0.0, None, low_inclusive=False, unit="Hz")
    period = check_scalar("sway_period_s", sway_period_s, 0.0, None, low_inclusive=False, unit="s")
    centre = as_float_array("com_m", com_m, shape=(3,)).reshape(3)
    sway = as_float_array("sway_m", sway_m, shape=(3,)).reshape(3)
    times = sample_times(0.0, duration, rate)
    com = centre + sway * np.sin(2.0 * np.pi * times / period)[:, None]
    soles = []
    for sign in (1.0, -1.0):
        pose = np.tile(np.eye(4), (times.size, 1, 1))
        pose[:, 0, 3] = sign * check_scalar("feet_x_m", feet_x_m, unit="m")
        pose[:, 1, 3] = sign * check_scalar("feet_y_m", feet_y_m, 0.0, None, unit="m")
        soles.append(pose)
    contacts = np.ones((times.size, 2), dtype=bool)
    return GaitTargets(times, com, soles[0], soles[1], np.zeros((times.size, 3)), contacts)


def walk_targets(
    n_steps: int = 3,
    *,
    step_length_m: float = 0.04,
    feet_y_m: float = 0.05,
    com_height_m: float = 0.26,
    single_support_s: float = 0.4,
    double_support_s: float = 0.2,
    com_sway_m: float = 0.02,
    rate_hz: float = 100.0,
    clearance_m: float = 0.02,
    terrain: Terrain | None = None,
) -> GaitTargets:
    """A hand-made straight walk (for tests and examples; kinematic, not dynamically planned).

    The feet start side by side at x = 0, y = +-feet_y_m; the left foot swings first. Each of
    the first ``n_steps - 1`` swings lands ``step_length_m`` ahead of the other foot; the last
    swing closes the stance (feet side by side again). Phases: double support, then
    ``n_steps`` times (single support, double support). The COM passes over each stance foot's
    x at mid-swing, shifted ``com_sway_m`` towards it, at ``com_height_m`` above the ground.
    """
    if not isinstance(n_steps, int | np.integer) or n_steps < 2:
        raise ParameterError("n_steps", n_steps, "an integer >= 2 (the last step closes)")
    ss = check_scalar("single_support_s", single_support_s, 0.0, None, low_inclusive=False)
    ds = check_scalar("double_support_s", double_support_s, 0.0, None, low_inclusive=False)
    step = check_scalar("step_length_m", step_length_m, unit="m")
    y = {"left": check_scalar("feet_y_m", feet_y_m, 0.0, None, low_inclusive=False)}
    y["right"] = -y["left"]
    x = {"left": 0.0, "right": 0.0}
    since = {"left": 0.0, "right": 0.0}
    ground = (lambda _x, _y: 0.0) if terrain is None else terrain.height
    spans: list[ContactSpan] = []
    knots_t = [0.0]
    knots_com = [(0.0, 0.0, float(ground(0.0, 0.0)) + com_height_m)]
    for k in range(n_steps):
        swing, stance = ("left", "right") if k % 2 == 0 else ("right", "left")
        lift = ds + k * (ss + ds)
        z = float(ground(x[swing], y[swing]))
        spans.append(
            ContactSpan(swing, (x[swing], y[swing], z), t_start_s=since[swing], t_end_s=lift)
        )
        sway = com_sway_m if stance == "left" else -com_sway_m
        z_stance = float(ground(x[stance], y[stance]))
        knots_t.append(lift + 0.5 * ss)
        knots_com.append((x[stance], sway, z_stance + com_height_m))
        x[swing] = x[stance] + (step if k < n_steps - 1 else 0.0)
        since[swing] = lift + ss
    end = ds + n_steps * (ss + ds)
    for side in SIDES:
        z = float(ground(x[side], y[side]))
        spans.append(ContactSpan(side, (x[side], y[side], z), t_start_s=since[side], t_end_s=end))
    knots_t.append(end)
    xm = x["left"]
    knots_com.append((xm, 0.0, float(ground(xm, 0.0)) + com_height_m))
    return targets_from_footholds(
        np.array(knots_t),
        np.array(knots_com),
        spans,
        rate_hz=rate_hz,
        clearance_m=clearance_m,
        terrain=terrain,
    )
