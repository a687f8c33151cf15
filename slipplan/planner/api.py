"""The planner's verbs: :func:`plan` and :func:`precheck` (Problem -> Plan).

:func:`plan` is the user verb: it runs a precheck for obvious infeasibility, chooses the step
count (the exact count, or the fewest steps up to the maximum that reach the goal), builds and
solves the NLP, and returns a Plan re-checked by the foundation's classifier. Built NLPs and
their solvers come from a :class:`~slipplan.planner.cache.SolverCache` (the process default
unless one is passed); the Plan records which solver, which options and which cache level
produced it (:attr:`Plan.solver`) and how long creating or loading the solver took
(:attr:`Plan.timings`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from slipplan.errors import ParameterError, PlanInfeasible
from slipplan.limits import MAX_KNOTS, MAX_NLP_VARIABLES
from slipplan.planner.build import Nlp, build_nlp
from slipplan.planner.cache import SolverCache, default_cache
from slipplan.planner.cache_file import casadi_version
from slipplan.planner.guess import start_feet
from slipplan.planner.result import Plan, SolverState
from slipplan.planner.shift import shifted_state
from slipplan.planner.solve import (
    FASTIP_COMPL_FACTOR,
    FASTIP_HINT,
    FASTIP_MAX_ITER,
    FASTIP_TOL_FACTOR,
    fast_cache,
    get_solver,
    solve,
    solver_options,
)
from slipplan.planner.structure import FASTIP_FUNCTIONS_KEY, solver_key
from slipplan.problem import Problem

__all__ = [
    "check_plan_arguments",
    "check_size",
    "check_variables",
    "n_knots",
    "plan",
    "precheck",
]


def precheck(problem: Problem) -> None:
    """Reject problems that are infeasible on their face, before any solve.

    A robot at rest on two feet needs the vertical (its weight) inside the friction cones at its
    feet, so where the terrain is steeper than the friction angle ``arctan(mu / safety)`` no
    static stance sticks. The plan ends at rest at the goal, so this is checked at the goal;
    the start stance is checked too, and the start COM velocity against the COM speed limits.

    Raises:
        PlanInfeasible: With status ``"precheck"``, the block and the reason.
    """
    speed = problem.robot.com_speed_max_mps
    vel0 = np.asarray(problem.start.com_vel_mps, dtype=float)
    if speed is not None and np.any(np.abs(vel0) > np.asarray(speed)):
        raise PlanInfeasible(
            "precheck",
            "boundary",
            f"the start COM velocity {vel0.tolist()} m/s exceeds the COM speed limits "
            f"{list(speed)} m/s along x, y, z",
        )
    goal = np.asarray(problem.goal.position_m, dtype=float)
    feet = start_feet(problem)
    places = [("the goal", goal)] + [
        (f"the start {s} foot", feet[i, :2]) for i, s in enumerate(("left", "right"))
    ]
    for where, xy in places:
        normal = problem.terrain.normal(xy[0], xy[1])
        slope = math.degrees(math.acos(min(1.0, float(normal[2]))))
        radius = problem.solver.foothold_search_m * math.sqrt(2.0)
        mu = float(problem.friction.min_mu_within(xy[0], xy[1], radius))
        angle = math.degrees(math.atan(mu / problem.model.safety_factor))
        if slope >= angle:
            raise PlanInfeasible(
                "precheck",
                "friction_cone",
                f"the terrain at {where} ({xy[0]:.3g}, {xy[1]:.3g}) m slopes {slope:.1f} deg, "
                f"steeper than the friction angle atan(mu {mu:g} / safety "
                f"{problem.model.safety_factor:g}) = {angle:.1f} deg: no stance at rest sticks",
            )


def check_plan_arguments(problem: Any, warm_start: Any = None, cache: Any = None) -> None:
    """The types :func:`plan` takes, checked first.

    Raises:
        ParameterError: ``problem`` is not a Problem (a path: load it with
            :func:`slipplan.problem.load_problem`), ``warm_start`` is not a Plan or None, or
            ``cache`` is not a SolverCache or None.
    """
    if not isinstance(problem, Problem):
        hint = "load a problem file with slipplan.load_problem(path)"
        raise ParameterError("problem", problem, "a slipplan.Problem", hint=hint)
    if warm_start is not None and not isinstance(warm_start, Plan):
        raise ParameterError("warm_start", warm_start, "a slipplan.Plan or None")
    if cache is not None and not isinstance(cache, SolverCache):
        raise ParameterError("cache", cache, "a slipplan.planner.cache.SolverCache or None")


def n_knots(problem: Problem, n_steps: int) -> int:
    """Knot intervals of the NLP of ``problem`` with ``n_steps`` steps (as
    :func:`~slipplan.planner.schedule.make_schedule` counts them), without building it."""
    timing = problem.timing
    n_ss = max(1, round(timing.single_support_s / timing.knot_dt_s))
    n_ds = max(1, round(timing.double_support_s / timing.knot_dt_s))
    return n_ds * (n_steps + 1) + n_ss * n_steps


def check_size(problem: Problem, n_steps: int) -> None:
    """Refuse an NLP larger than :data:`~slipplan.limits.MAX_KNOTS` before building it.

    Raises:
        ParameterError: Naming the knot count, the limit, and what makes it large.
    """
    knots = n_knots(problem, n_steps)
    if knots > MAX_KNOTS:
        timing = problem.timing
        raise ParameterError(
            "timing",
            f"{knots} knots ({n_steps} steps of {timing.single_support_s:g} s + "
            f"{timing.double_support_s:g} s at knot_dt_s = {timing.knot_dt_s:g} s)",
            f"at most {MAX_KNOTS} knots (slipplan.limits.MAX_KNOTS)",
            hint="use fewer steps, shorter phases or a larger knot_dt_s",
        )


def check_variables(nlp: Nlp) -> None:
    """Refuse an NLP with more than :data:`~slipplan.limits.MAX_NLP_VARIABLES` variables.

    Raises:
        ParameterError: Naming the count and the limit.
    """
    count = int(np.size(nlp.x0))
    if count > MAX_NLP_VARIABLES:
        raise ParameterError(
            "problem",
            f"an NLP of {count} variables",
            f"at most {MAX_NLP_VARIABLES} (slipplan.limits.MAX_NLP_VARIABLES)",
            hint="use fewer steps or a larger knot_dt_s",
        )


def _step_counts(problem: Problem) -> list[int]:
    if problem.steps.count is not None:
        return [problem.steps.count]
    mid = start_feet(problem)[:, :2].mean(axis=0)
    distance = float(np.linalg.norm(np.asarray(problem.goal.position_m) - mid))
    low = max(1, math.ceil(distance / problem.limits.length_max_m))
    return list(range(min(low, problem.steps.max_count or low), (problem.steps.max_count or 1) + 1))


def solver_record(nlp: Nlp, warm: bool, cache: str) -> dict[str, Any]:
    """What :attr:`Plan.solver` records: the solver's name, its options (as passed to
    :func:`casadi.nlpsol`, without fatrop's per-row equality flags), the casadi version, whether
    it was warm-started, and where the solver came from (``cache``: ``"memory"``, ``"disk"``,
    ``"miss"`` (created, then stored on disk) or ``"disabled"`` (created, no disk layer))."""
    opts = nlp.problem.solver
    fallback = "ipopt" if opts.name == "fastip" else opts.name
    options = solver_options(fallback, opts.max_iter, opts.tol, warm, None, opts.max_time_s)
    options.pop("equality", None)
    if opts.name == "fastip":
        options = {
            "tol": opts.tol * FASTIP_TOL_FACTOR,
            "compl_tol": opts.tol * FASTIP_COMPL_FACTOR,
            "max_iter": min(opts.max_iter, FASTIP_MAX_ITER),
            "max_time_s": opts.max_time_s,
            "fallback_ipopt": options,
        }
    return {
        "name": opts.name,
        "options": options,
        "warm_start": warm,
        "casadi_version": casadi_version(),
        "cache": cache,
    }


def _fastip_functions(nlp: Nlp) -> tuple[Any, ...]:
    """fastip's Functions of ``nlp``'s structure (:func:`slipplan.planner.kkt.functions`)."""
    try:
        from slipplan.planner.kkt import functions  # needs scipy (the fast extra)
    except ImportError as exc:
        hint = FASTIP_HINT
        raise ParameterError("solver.name", "fastip", "'ipopt' or 'fatrop'", hint=hint) from exc
    return functions(nlp.structure.nlp)


def _prepare_solver(
    nlp: Nlp, start: Plan | SolverState | None, cache: SolverCache
) -> dict[str, Any] | None:
    """Create or load the solver :func:`solve` will use (so that its cost is timed here):
    :meth:`SolverCache.solver`'s timers and the plan's solver record (``"record"``); ``None``
    for a warm start of another structure (which :func:`solve` refuses). fastip's Functions
    come from the cache like a solver (its IPOPT fallback is created only if it runs)."""
    state = start.solver_state if isinstance(start, Plan) else start
    if start is not None and (state is None or state.key != nlp.structure.key):
        return None
    warm = start is not None
    opts = nlp.problem.solver
    if opts.name == "fastip":
        made, info = cache.solver(
            nlp.structure, FASTIP_FUNCTIONS_KEY, lambda: _fastip_functions(nlp)
        )
        fast_cache(nlp)["functions"] = made
    else:
        options = None
        if opts.name == "ipopt":  # what get_solver passes nlpsol: a compiled library serves it
            options = solver_options("ipopt", opts.max_iter, opts.tol, warm, None, opts.max_time_s)
        skey = solver_key(opts, warm)
        _, info = cache.solver(nlp.structure, skey, lambda: get_solver(nlp, warm), options)
    info["cache_load_s"] += nlp.load_s
    info["record"] = solver_record(nlp, warm, info.pop("cache"))
    info["record"]["compiled"] = bool(info.pop("compiled", False))
    return info


def plan(
    problem: Problem, *, warm_start: Plan | None = None, cache: SolverCache | None = None
) -> Plan:
    """Plan COM and footsteps for ``problem``; the returned Plan has passed the re-check.

    With ``steps.count`` the plan takes exactly that many steps and may stop short of the goal:
    ``Plan.goal_error_m`` / ``Plan.goal_reached`` say so. With ``steps.max`` a plan that misses
    the goal is never returned.

    Args:
        problem: The problem (e.g. from :func:`slipplan.problem.load_problem`).
        warm_start: An earlier Plan of a problem with the same structure (same step count,
            knots, model and terrain): its primal-dual solution starts the solver. In a
            receding-horizon loop, an earlier plan whose double-support knot the problem starts
            from (its start feet on that knot's footholds, the same step count): its solution
            shifted in time starts the solver (the first swing may be the other side).
        cache: Where built NLPs and solvers are kept (default: the process's
            :func:`~slipplan.planner.cache.default_cache`; ``SolverCache(disk=False)`` keeps
            nothing on disk).

    Raises:
        ParameterError: ``problem`` is not a Problem, a bad ``warm_start`` or ``cache``, or an
            NLP larger
            than :data:`~slipplan.limits.MAX_KNOTS` / :data:`~slipplan.limits.MAX_NLP_VARIABLES`
            (checked before the build / the solve).
        PlanInfeasible: Precheck failure, a solver-proven infeasibility, or (with a maximum
            step count) no count reaches the goal.
        SolverFailed: The solver stopped without a solution (its iteration or wall-time
            limit, ``[solver] max_iter`` / ``max_time_s``), or it failed the re-check.
    """
    check_plan_arguments(problem, warm_start, cache)
    cache = cache if cache is not None else default_cache()
    precheck(problem)
    counts = _step_counts(problem)
    check_size(problem, max(counts))
    best: Plan | None = None
    for n_steps in counts:
        nlp = build_nlp(problem, n_steps, cache=cache, warm=warm_start is not None)
        check_variables(nlp)
        warm = (
            warm_start
            if (
                warm_start is not None
                and warm_start.solver_state is not None
                and warm_start.solver_state.key == nlp.structure.key
            )
            else None
        )
        shifted = None
        if warm_start is not None and warm is None:
            # re-planning further along: the earlier plan shifted in time (see planner.shift)
            shifted = shifted_state(warm_start, nlp, cache.memory)
            if shifted is None and len(counts) == 1:
                warm = warm_start  # let solve() report the mismatch
        start = shifted if shifted is not None else warm
        info = _prepare_solver(nlp, start, cache)
        result = solve(nlp, warm_start=start)
        if info is not None:
            timings = dict(result.timings)
            timings.update({k: v for k, v in info.items() if k.endswith("_s")})
            result = dataclasses.replace(result, timings=timings, solver=info["record"])
        if problem.steps.count is not None:
            return result
        if result.goal_reached:
            return result
        best = result
    if best is None:  # pragma: no cover - counts is never empty
        raise PlanInfeasible("none", "boundary", "no step count to try")
    miss = best.goal_error_m
    raise PlanInfeasible(
        best.status,
        "boundary",
        f"the goal is not reached within steps.max = {problem.steps.max_count} steps "
        f"(closest: {miss:.3g} m, tolerance {problem.goal.tolerance_m:g} m)",
    )
