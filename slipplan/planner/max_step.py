"""The largest step NAO can walk on a surface, by the planner itself: :func:`max_walk_step`.

The paper's closed forms (:mod:`slipplan.model.safestep`) answer for its point-leg robot standing
on two point feet. For a robot with soles the question is dynamic: the step length ``L``
(forward, horizontal, between the feet when the new foot lands) is walkable when the
planner, with its contact model, finds a plan for the walk of :func:`step_walk`: from rest
with the feet side by side, three steps of exactly ``L`` (left ``L`` ahead, right ``2 L``,
left ``3 L``) and a fourth that closes the stance, ending at rest with the COM between the
feet. The footholds' x are fixed (their y stays free within the step width limits, z on the
terrain), and each solve stops after :data:`WALK_MAX_ITER` iterations (not walkable). The
answer is found by bisection on ``L`` between 0 and the robot's step limit
(``limits.length_max_m``, NAOqi's MaxStepX = 80 mm for NAO), to ``resolution_m``; the plan
at the answer is returned, and the limit that binds just above it is found by relaxing one
limit at a time and re-planning there: ``friction`` (mu x 100), ``leg reach`` (leg length
range and sideways tilt), ``CoP`` (the CoP margin 0 and a sole twice as large) or ``step
limit`` (the answer is the step limit itself).

The whole search has a wall-time budget (``time_budget_s``, default :data:`TIME_BUDGET_S`):
each solve's own wall-time limit is cut to what is left of it, and when it is spent the search
stops and says so (:attr:`WalkStep.complete` false, binding ``"time budget"``): ``step_m`` is
then the longest step found walkable so far and ``failed_m`` the shortest found not walkable
(or the step limit when none was), never a guess between them.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from slipplan.errors import ParameterError, SlipplanError, SolverFailed
from slipplan.model.robot import RobotParams
from slipplan.planner.diagnose import no_diagnosis
from slipplan.planner.result import Plan
from slipplan.problem import FrictionModel, Goal, Problem, SolverOptions, Stance, Steps, Timing
from slipplan.terrain import Flat, FrictionMap, Plane

#: Number of steps in the walk, three of the length tested and one that closes the stance.
WALK_STEPS = 4
#: Iteration limit of each walk's solve: feasible walks converge in 25-45 IPOPT iterations;
#: one that has not converged by then counts as not walkable (an infeasible walk otherwise
#: runs to the default 300 iterations before IPOPT gives up).
WALK_MAX_ITER = 100
#: Default bisection resolution (m).
RESOLUTION_M = 0.001
#: Default wall-time budget of a whole :func:`max_walk_step` search (s): about ten solves of
#: 5-30 s each on a loaded machine; an infeasible walk may take a solve's whole time limit.
TIME_BUDGET_S = 300.0
#: A search with less than this much of its budget left (s) does not start another solve.
MIN_SOLVE_S = 2.0
BINDINGS = ("friction", "leg reach", "CoP", "step limit", "combined", "time budget")


@dataclass(frozen=True)
class WalkStep:
    """Result of :func:`max_walk_step`.

    Attributes:
        mu: Friction coefficient.
        slope_rad: Slope (rad), walked ``direction`` (``"up"`` or ``"down"``).
        direction: ``"up"`` or ``"down"``.
        step_m: Largest walkable forward step (horizontal, m), to ``resolution_m``; 0 when even
            the shortest tested step fails.
        failed_m: The shortest step found not walkable (m); ``None`` when the step limit binds.
        binding: Which limit binds just above ``step_m`` (one of :data:`BINDINGS`).
        plan: The plan of the walk at ``step_m`` (``None`` when ``step_m`` is 0).
        solves: Number of planner runs.
        complete: Whether the search finished within its time budget (false: ``binding`` is
            ``"time budget"`` and the answer lies between ``step_m`` and ``failed_m``).
        wall_s: Wall time of the whole search (s).
        budget_s: Its wall-time budget (s).
    """

    mu: float
    slope_rad: float
    direction: str
    step_m: float
    failed_m: float | None
    binding: str
    plan: Plan | None
    solves: int
    complete: bool = True
    wall_s: float = 0.0
    budget_s: float = TIME_BUDGET_S


def step_walk(
    step_m: float,
    mu: float,
    slope_deg: float = 0.0,
    direction: str = "up",
    robot: RobotParams | None = None,
    model: FrictionModel | None = None,
) -> tuple[Problem, np.ndarray]:
    """The walk that tests ``step_m`` (module docstring) and its footholds' fixed x (m); the
    contact ``model`` defaults to the wrench model for a robot with soles (NAO), else the
    robot's default.

    Raises:
        ParameterError: Bad mu, slope or direction.
    """
    if not (math.isfinite(mu) and mu > 0):
        raise ParameterError("mu", mu, "a finite value > 0")
    if not (math.isfinite(slope_deg) and 0.0 <= slope_deg < 60.0):
        raise ParameterError("slope_deg", slope_deg, "[0, 60) deg")
    if direction not in ("up", "down"):
        raise ParameterError("direction", direction, "'up' or 'down'")
    robot = robot or RobotParams.nao()
    slope = math.radians(slope_deg)
    terrain = Flat() if slope == 0 else Plane(slope, 0.0 if direction == "up" else math.pi)
    xs = step_m * np.array([1.0, 2.0, 3.0, 3.0])
    problem = Problem(
        terrain=terrain,
        friction=FrictionMap(float(mu)),
        start=Stance(),
        goal=Goal((float(xs[-1]), 0.0)),
        steps=Steps(count=WALK_STEPS),
        timing=Timing(),
        robot=robot,
        model=model or FrictionModel("wrench" if robot.has_soles else None),
        solver=SolverOptions(max_iter=WALK_MAX_ITER),
        name=f"walk of {1e3 * step_m:.1f} mm steps",
    )
    return problem, xs


class _OutOfTime(Exception):
    """The search's time budget ran out (internal)."""


def plan_walk(problem: Problem, xs: np.ndarray, deadline: float | None = None) -> Plan:
    """Plan ``problem`` with each step's foothold x fixed at ``xs`` (m); the plan passed the
    planner's re-check. With a ``deadline`` (``time.monotonic()``, s) the solve's wall-time
    limit is cut to what is left after the NLP is built (internal: :func:`max_walk_step`).

    Raises:
        PlanInfeasible, SolverFailed: As :func:`slipplan.planner.solve`.
    """
    from slipplan.planner import build_nlp, precheck, solve

    precheck(problem)
    nlp = build_nlp(problem)
    if deadline is not None:
        left = deadline - time.monotonic()
        if left < MIN_SOLVE_S:
            raise _OutOfTime
        limit = problem.solver.max_time_s
        if limit is None or left < limit:
            solver = dataclasses.replace(problem.solver, max_time_s=left)
            nlp = dataclasses.replace(nlp, problem=dataclasses.replace(problem, solver=solver))
    layout = nlp.structure.x
    lbx, ubx, x0 = nlp.lbx.copy(), nlp.ubx.copy(), nlp.x0.copy()
    rows = layout.where["footholds"][0]  # the x row of every step
    lbx[rows], ubx[rows], x0[rows] = xs, xs, xs
    return solve(dataclasses.replace(nlp, lbx=lbx, ubx=ubx, x0=x0))


def _walkable(problem: Problem, xs: np.ndarray, deadline: float | None = None) -> Plan | None:
    """The walk's plan, ``None`` when it does not plan; raises :class:`_OutOfTime` when the
    budget ending at ``deadline`` (``time.monotonic()``, s) is spent before or during the solve."""
    from slipplan.planner.solve import TIME_LIMIT_STATUSES

    try:
        with no_diagnosis():  # a bisection expects infeasible trials: no elastic re-solve
            return plan_walk(problem, xs, deadline)
    except SolverFailed as exc:
        timed_out = exc.status in TIME_LIMIT_STATUSES
        if timed_out and deadline is not None and deadline - time.monotonic() < MIN_SOLVE_S:
            raise _OutOfTime from None
        return None
    except SlipplanError:
        return None


def _relaxed(problem: Problem) -> dict[str, Problem]:
    robot, model = problem.robot, problem.model
    reach = dataclasses.replace(
        robot,
        leg_min_m=0.5 * robot.leg_min_m,
        leg_max_m=1.5 * robot.leg_max_m,
        leg_roll_max_rad=None if robot.leg_roll_max_rad is None else 1.4,
    )
    sole = dataclasses.replace(
        robot,
        foot_extent_m=tuple(2 * v for v in robot.foot_extent_m),  # type: ignore[arg-type]
        foot_lateral_m=tuple(2 * v for v in robot.foot_lateral_m),  # type: ignore[arg-type]
    )
    return {
        "friction": dataclasses.replace(
            problem, friction=FrictionMap(100 * problem.friction.default_mu)
        ),
        "leg reach": dataclasses.replace(problem, robot=reach),
        "CoP": dataclasses.replace(
            problem, robot=sole, model=dataclasses.replace(model, cop_margin_m=0.0)
        ),
    }


def max_walk_step(
    mu: float,
    slope_deg: float = 0.0,
    direction: str = "up",
    *,
    robot: RobotParams | None = None,
    model: FrictionModel | None = None,
    resolution_m: float = RESOLUTION_M,
    time_budget_s: float = TIME_BUDGET_S,
) -> WalkStep:
    """The largest step walkable by the planner on ``mu`` and the slope (module docstring).

    Args:
        mu: Friction coefficient (> 0).
        slope_deg: Slope (deg, in [0, 60)), walked ``direction``.
        direction: ``"up"`` or ``"down"``.
        robot: The robot (default NAO); its step limit is NAO's ``limits.length_max_m``.
        model: The contact model (default: the robot's, the wrench model for NAO).
        resolution_m: Bisection resolution (m, > 0).
        time_budget_s: Wall-time budget of the whole search (s, > 0; module docstring).

    Raises:
        ParameterError: Bad input.
    """
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise ParameterError("resolution_m", resolution_m, "a finite value > 0 (m)")
    if not (math.isfinite(time_budget_s) and time_budget_s > 0):
        raise ParameterError("time_budget_s", time_budget_s, "a finite value > 0 (s)")
    start = time.monotonic()
    deadline = start + time_budget_s
    probe, _ = step_walk(resolution_m, mu, slope_deg, direction, robot, model)
    high = probe.limits.length_max_m
    slope = math.radians(slope_deg)
    solves = 0
    low, failed, best = 0.0, high, None

    def result(binding: str, failed_m: float | None, complete: bool = True) -> WalkStep:
        wall = time.monotonic() - start
        return WalkStep(
            mu, slope, direction, low, failed_m, binding, best, solves, complete, wall,
            time_budget_s,
        )  # fmt: skip

    def attempt(step: float) -> Plan | None:
        nonlocal solves
        problem, xs = step_walk(step, mu, slope_deg, direction, robot, model)
        solves += 1
        return _walkable(problem, xs, deadline)

    try:
        best = attempt(high)
        if best is not None:
            low = high
            return result("step limit", None)
        while failed - low > resolution_m:
            mid = 0.5 * (low + failed)
            plan = attempt(mid)
            if plan is None:
                failed = mid
            else:
                low, best = mid, plan
        problem, xs = step_walk(failed, mu, slope_deg, direction, robot, model)  # to relax
        for name, relaxed in _relaxed(problem).items():
            solves += 1
            if _walkable(relaxed, xs, deadline) is not None:
                return result(name, failed)
    except _OutOfTime:
        return result("time budget", failed, complete=False)
    return result("combined", failed)


def min_walk_mu(
    step_m: float,
    slope_deg: float = 0.0,
    direction: str = "up",
    *,
    robot: RobotParams | None = None,
    model: FrictionModel | None = None,
    high_mu: float = 1.0,
) -> tuple[float, Plan]:
    """The smallest mu on which the walk of :func:`step_walk` with steps of ``step_m`` plans,
    and its plan.

    The planner minimises the required mu (the wrench model's objective), so a plan on
    ``high_mu`` needs ``rho`` = its required mu, and the cones admit it on every mu of at least
    ``rho * safety_factor``: that is the answer, confirmed by planning the walk on it (0.1 %
    above, for the solver's tolerance). Two solves, both feasible (an infeasible solve costs
    its whole iteration limit).

    Raises:
        ParameterError: Bad input, or the walk does not plan even on ``high_mu``.
        PlanInfeasible, SolverFailed: The confirmation failed (a local optimum of the required
            mu that the lower friction no longer reaches).
    """
    problem, xs = step_walk(step_m, high_mu, slope_deg, direction, robot, model)
    first = _walkable(problem, xs)
    if first is None:
        raise ParameterError("step_m", step_m, f"a step that plans on mu {high_mu:g}")
    mu = first.required_mu * problem.model.safety_factor * 1.001
    problem, xs = step_walk(step_m, mu, slope_deg, direction, robot, model)
    return mu, plan_walk(problem, xs)
