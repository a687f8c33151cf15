"""What the atlas measures on one run: required mu, margins, step length, speed."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from slipplan.batch.worker import RunLike
    from slipplan.planner.result import Plan

#: A contact counts as loaded when its normal force exceeds this share of the plan's largest
#: normal force (below it the tangential/normal ratio is numerical noise of a lift-off).
LOADED_SHARE = 1e-4

#: The columns :func:`run_metrics` fills (NaN when a run produced no plan or no report).
METRIC_COLUMNS = (
    "longest_step_m",
    "distance_m",
    "duration_s",
    "speed_mps",
    "required_mu",
    "planned_utilisation",
    "max_utilisation",
    "friction_margin",
    "angle_margin_deg",
    "n_steps",
    "iterations",
    "build_s",
    "solve_s",
)


def required_mu(plan: Plan) -> float:
    """Largest ``|f_t| / f_n`` over the plan's loaded contacts: the smallest mu it needs.

    For every foothold, the planned force of each knot in its contact interval
    ``[t_start_s, t_end_s)`` is split along the foothold's unit normal into ``f_n`` and
    ``f_t``; knots whose ``f_n`` is at most :data:`LOADED_SHARE` of the plan's largest normal
    force are not loaded and are skipped.

    Args:
        plan: A :class:`~slipplan.planner.result.Plan` (``times_s``, ``footholds``, ``forces_n``).

    Returns:
        The ratio (dimensionless); NaN when no contact is loaded.
    """
    ratios: list[np.ndarray] = []
    normal_forces: list[np.ndarray] = []
    times = np.asarray(plan.times_s, dtype=float)
    for foothold in plan.footholds:
        forces = np.asarray(plan.forces_n[foothold.side], dtype=float)
        inside = (times >= foothold.t_start_s - 1e-12) & (times < foothold.t_end_s - 1e-12)
        if not np.any(inside):
            continue
        normal = np.asarray(foothold.normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        f = forces[inside]
        f_n = f @ normal
        f_t = np.linalg.norm(f - f_n[:, None] * normal, axis=1)
        normal_forces.append(f_n)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios.append(f_t / f_n)
    if not normal_forces:
        return math.nan
    f_n_all = np.concatenate(normal_forces)
    ratio_all = np.concatenate(ratios)
    peak = float(np.max(f_n_all)) if f_n_all.size else 0.0
    loaded = f_n_all > LOADED_SHARE * peak
    if peak <= 0.0 or not np.any(loaded):
        return math.nan
    return float(np.max(ratio_all[loaded]))


def run_metrics(result: RunLike) -> dict[str, float]:
    """The atlas's figures of one pipeline run (SI units; see :data:`METRIC_COLUMNS`).

    ``longest_step_m`` is the longest forward step of the plan, ``distance_m`` the horizontal
    COM travel, ``speed_mps`` their average speed, ``required_mu`` :func:`required_mu`,
    ``planned_utilisation`` the plan's largest ``|f_t| / (mu f_n)``, ``max_utilisation`` the
    same measured by the verification on the joint angles and ``friction_margin`` one minus it
    (the share of the surface's friction left unused), ``angle_margin_deg`` the verification's
    worst angle margin (degrees).

    Args:
        result: A :class:`~slipplan.pipeline.RunResult` (or any object with ``plan`` and
            ``report``; either may be missing).
    """
    out = dict.fromkeys(METRIC_COLUMNS, math.nan)
    plan = getattr(result, "plan", None)
    if plan is not None:
        steps = np.asarray(plan.step_lengths_m(), dtype=float)
        com = np.asarray(plan.com_m, dtype=float)
        distance = float(np.hypot(*(com[-1, :2] - com[0, :2])))
        duration = float(plan.duration_s)
        out.update(
            longest_step_m=float(steps.max()) if steps.size else 0.0,
            distance_m=distance,
            duration_s=duration,
            speed_mps=distance / duration if duration > 0 else math.nan,
            required_mu=required_mu(plan),
            planned_utilisation=float(plan.max_utilisation),
            n_steps=float(steps.size),
            iterations=float(plan.iterations),
            build_s=float(plan.timings.get("build_s", math.nan)),
            solve_s=float(plan.timings.get("solve_s", math.nan)),
        )
    report = getattr(result, "report", None)
    if report is not None:
        utilisation = float(report.max_utilisation)
        worst = report.worst
        out.update(
            max_utilisation=utilisation,
            friction_margin=1.0 - utilisation,
            angle_margin_deg=math.degrees(worst.margin_rad) if worst is not None else math.nan,
        )
    return out
