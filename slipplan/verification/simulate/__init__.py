"""Physics ground truth: replay a NAO joint trajectory in MuJoCo and judge it.

:func:`simulate` builds the model (:mod:`.model`: the package's NAO URDF, free-floating, sole
boxes as the only contacts, PD servos with velocity feed-forward, the problem's terrain and
friction), replays the trajectory (:mod:`.replay`), measures it (:mod:`.metrics`) and gives the
verdict against a high-friction control run of the same joints (:mod:`.report`).

``mujoco`` is an optional dependency (``pip install "slipplan[sim]"``), imported only when a
simulation runs.
"""

from __future__ import annotations

import importlib.util
import math
import numbers
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from slipplan.errors import MissingExtra, ParameterError
from slipplan.motion.trajectory import JointTrajectory
from slipplan.verification.simulate.metrics import LOADED_FRACTION, Metrics, StancePhase, measure
from slipplan.verification.simulate.model import ContactSettings, build_model
from slipplan.verification.simulate.replay import Replay, replay
from slipplan.verification.simulate.report import (
    NOISE_FLOOR_CAP_M,
    SLIP_MARGIN_M,
    VERDICTS,
    SimReport,
)

if TYPE_CHECKING:
    from slipplan.planner.result import Plan
    from slipplan.problem import Problem
    from slipplan.terrain import FrictionMap, Terrain

__all__ = [
    "LOADED_FRACTION",
    "NOISE_FLOOR_CAP_M",
    "SLIP_MARGIN_M",
    "VERDICTS",
    "ContactSettings",
    "Metrics",
    "Replay",
    "SimReport",
    "StancePhase",
    "require_mujoco",
    "simulate",
]

#: How to install the simulation's dependency (the ``sim`` extra: MuJoCo).
INSTALL_HINT = 'pip install "slipplan[sim]"'
#: Rate of the time series kept in the report for its figure (Hz).
_SERIES_RATE_HZ = 100.0


def require_mujoco() -> None:
    """Raise :class:`~slipplan.errors.MissingExtra` unless ``mujoco`` can be imported."""
    try:
        found = importlib.util.find_spec("mujoco") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise MissingExtra("mujoco", INSTALL_HINT)
    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise MissingExtra("mujoco", INSTALL_HINT) from None


def _surface(surface: Any) -> tuple[Any, Any, str, tuple[float, float] | None]:
    """(terrain, friction map, description, start anchor or None)."""
    from slipplan.problem import Problem
    from slipplan.terrain import Flat, FrictionMap

    def is_mu(v: Any) -> bool:
        return isinstance(v, numbers.Real) and not isinstance(v, bool)

    if isinstance(surface, Problem):
        return surface.terrain, surface.friction, f"{surface.name}", None
    if is_mu(surface):
        mu = float(surface)
        return Flat(0.0), FrictionMap(mu), f"flat, mu {mu:g}", None
    if isinstance(surface, FrictionMap):
        return Flat(0.0), surface, f"flat, mu {surface.default_mu:g} with patches", None
    if isinstance(surface, tuple | list) and len(surface) == 2:
        terrain, friction = surface
        if is_mu(friction):
            friction = FrictionMap(float(friction))
        if not isinstance(friction, FrictionMap):
            raise ParameterError("surface[1]", friction, "a mu > 0 or a FrictionMap")
        return terrain, friction, f"{type(terrain).__name__}, mu {friction.default_mu:g}", None
    raise ParameterError(
        "surface", surface, "a mu > 0, a FrictionMap, a (terrain, friction) pair or a Problem"
    )


def _plan_anchor(plan: Any, left_first: bool) -> tuple[float, float]:
    first = float(plan.times_s[0])
    side = "left" if left_first else "right"
    for foothold in plan.footholds:
        if foothold.side == side and foothold.t_start_s <= first <= foothold.t_end_s:
            return float(foothold.position_m[0]), float(foothold.position_m[1])
    raise ParameterError("plan.footholds", f"no {side} foothold at t=0", "a stance at the start")


def simulate(
    trajectory: JointTrajectory | str | Path,
    surface: Problem | float | FrictionMap | tuple[Terrain, FrictionMap | float],
    *,
    plan: Plan | None = None,
    anchor_xy_m: ArrayLike | None = None,
    anchor_yaw_rad: float = 0.0,
    torque_limits: bool = False,
    control_mu: float | None = 2.0,
    settings: ContactSettings | None = None,
    settle_s: float = 0.5,
    hold_s: float = 0.5,
    max_duration_s: float = 60.0,
) -> SimReport:
    """Replay a NAO joint trajectory in MuJoCo and judge whether it walks, slips or falls.

    Args:
        trajectory: The joints (a :class:`~slipplan.motion.trajectory.JointTrajectory` or a
            joints.csv); its contact flags mark the stance phases (inferred from the
            kinematics when it has none).
        surface: A mu (level floor at z = 0), a FrictionMap (level floor), a
            ``(terrain, friction)`` pair or a :class:`~slipplan.problem.Problem`.
        plan: The :class:`~slipplan.planner.result.Plan` the joints came from, for the COM tracking
            error and the placement of the first stance sole.
        anchor_xy_m: World (x, y) of the first stance sole (m); default the plan's first
            foothold of that foot, else the problem's start foot, else (0, 0).
        anchor_yaw_rad: Heading of the first stance sole (rad).
        torque_limits: Clamp the servos to the URDF effort limits (False: ideal servos,
            neither actuator nor joint clamped).
        control_mu: Friction of the control run that measures the noise floor (None: no
            control run; every slide then counts).
        settings: Time step, servo gains and contact softness.
        settle_s: Time the first posture is held before the trajectory plays (s).
        hold_s: Time the last posture is held after it (s).
        max_duration_s: Longest trajectory accepted (s).

    Returns:
        A :class:`SimReport` (``verdict``, ``summary()``, ``to_json``, ``plot``).

    Raises:
        MissingExtra: ``mujoco`` is not installed.
        ParameterError: A bad surface or setting, a too long trajectory, or a first posture
            that does not stand on its stance soles.
    """
    require_mujoco()
    if not isinstance(trajectory, JointTrajectory):
        trajectory = JointTrajectory.from_csv(trajectory)
    terrain, friction, description, _ = _surface(surface)
    if control_mu is not None and not (math.isfinite(control_mu) and 0.0 < control_mu <= 100.0):
        raise ParameterError("control_mu", control_mu, "(0, 100] or None")
    if trajectory.contacts is None:
        from slipplan.verification.kinematics import trajectory_kinematics

        kin = trajectory_kinematics(trajectory, terrain=terrain)
        trajectory = JointTrajectory(
            trajectory.times_s, trajectory.joint_names, trajectory.positions_rad, kin.contacts
        )
    left_first = bool(trajectory.contacts[0, 0])  # type: ignore[index]
    if anchor_xy_m is None:
        from slipplan.problem import Problem

        if plan is not None:
            anchor_xy_m = _plan_anchor(plan, left_first)
        elif isinstance(surface, Problem):
            anchor_xy_m = surface.start.left_m if left_first else surface.start.right_m
        else:
            anchor_xy_m = (0.0, 0.0)
    plan_com = None
    if plan is not None:

        def plan_com(t: Any) -> Any:
            return plan.sample(np.clip(t, 0.0, plan.duration_s)).com_m

    settings = ContactSettings() if settings is None else settings
    started = time.perf_counter()
    runs = [(friction, None)]
    if control_mu is not None:
        from slipplan.terrain import FrictionMap

        runs.append((FrictionMap(float(control_mu)), None))
    replays: list[Replay] = []
    for floor_friction, _ in runs:
        sim = build_model(terrain, floor_friction, torque_limits=torque_limits, settings=settings)
        replays.append(
            replay(
                sim,
                trajectory,
                terrain,
                anchor_xy_m=anchor_xy_m,
                anchor_yaw_rad=anchor_yaw_rad,
                settle_s=settle_s,
                hold_s=hold_s,
                max_duration_s=max_duration_s,
            )
        )
    wall = time.perf_counter() - started
    main = replays[0]
    control = measure(replays[1], plan_com) if len(replays) > 1 else None
    return SimReport(
        metrics=measure(main, plan_com),
        control=control,
        control_mu=None if control_mu is None else float(control_mu),
        surface=description,
        torque_limits=bool(torque_limits),
        settings=settings,
        duration_s=main.duration_s,
        wall_time_s=wall,
        missing_joints=main.missing_joints,
        series=_series(replays),
    )


def _series(replays: list[Replay]) -> dict[str, Any]:
    def ratio(r: Replay) -> Any:
        f_n = np.einsum("tij,tij->ti", r.force_n, r.sole_normal)
        f_t = np.linalg.norm(r.force_n - f_n[..., None] * r.sole_normal, axis=-1)
        loaded = f_n > LOADED_FRACTION * r.weight_n
        return np.where(loaded, f_t / np.where(loaded, f_n, 1.0), np.nan)

    main = replays[0]
    dt = float(main.times_s[1] - main.times_s[0]) if main.times_s.size > 1 else 1.0
    stride = max(1, round(1.0 / (_SERIES_RATE_HZ * dt)))
    pick = slice(None, None, stride)
    out = {
        "times_s": main.times_s[pick],
        "ratio": ratio(main)[pick],
        "mu": main.mu[pick],
    }
    if len(replays) > 1:
        control = ratio(replays[1])[pick]
        n = out["times_s"].size
        padded = np.full((n, 2), np.nan)
        padded[: min(n, control.shape[0])] = control[:n]
        out["control_ratio"] = padded
    return out
