"""Solve a built NLP: ``solve(nlp, warm_start=None) -> Plan`` (thin; the checks live in
:mod:`slipplan.planner.recheck`).

Solvers are created once per (structure, solver, options, cold/warm) and cached on the
structure. IPOPT runs with MUMPS, the exact Hessian and no output; a warm start passes the
earlier plan's primal and dual solution and turns on IPOPT's ``warm_start_init_point``.
``fastip`` (:mod:`slipplan.planner.fastip`) runs first and IPOPT only when it fails, stalls
or its solution fails the re-check: the plan's ``timings`` then carry both ``fastip_s`` and
``fallback_ipopt_s``, and its status and iterations are IPOPT's.
"""

from __future__ import annotations

import time
from typing import Any

import casadi
import numpy as np

from slipplan.errors import ParameterError, SolverFailed
from slipplan.limits import MAX_HESSIAN_PERTURBATION
from slipplan.planner.build import Nlp
from slipplan.planner.diagnose import infeasible
from slipplan.planner.recheck import assemble_plan
from slipplan.planner.result import Plan, SolverState
from slipplan.planner.structure import solver_key

#: IPOPT statuses that mean "no feasible point exists" rather than "the solver gave up".
INFEASIBLE_STATUSES = frozenset({"Infeasible_Problem_Detected", "Local_Infeasibility"})
#: Statuses accepted as a solution.
SUCCESS_STATUSES = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


#: fatrop's return flags (``stats()["fatrop"]["return_flag"]``, fatrop's
#: ``IpSolverReturnFlag``) as IPOPT's status names, so that both solvers print and record the
#: same words. casadi's own ``return_status`` is only 0 (success) or 1 (anything else: the
#: iteration limit, a failed line search or restoration, ...).
FATROP_STATUSES = {
    0: "Solve_Succeeded",
    1: "Maximum_Iterations_Exceeded",
    2: "Solved_To_Acceptable_Level",
    3: "Local_Infeasibility",
    4: "Restoration_Failed",
    5: "Error_In_Step_Computation",
}


#: fatrop's ``tol`` as a fraction of ``[solver] tol``: fatrop's stopping test is looser than
#: IPOPT's scaled one; at the same ``tol`` (1e-6) it stopped 1-2 iterations early on every
#: shipped problem, 0.01-2 % above IPOPT's optimum (13 mm in the footholds on flat_wood); at a
#: tenth it lands within 0.5 mm of IPOPT's plan (a hundredth: the wrench problem flat_wet
#: ends in fatrop's error code 1 after 78 iterations; issue 14).
FATROP_TOL_FACTOR = 1e-1

#: fatrop's barrier schedule (its only one is IPOPT's monotone rule,
#: ``mu <- max(min(0.2 mu, mu^power), tol / 11)``; IPOPT here runs ``adaptive``). With
#: fatrop's defaults (``mu_init`` 0.1, power 1.5) three wrench problems failed (issue 14):
#: on slope_down_10deg the barrier fell from 2e-6 to its floor 9e-9 in one step, after which
#: fatrop's Riccati factorisation called the KKT matrix indefinite (inertia correction
#: growing from 1 to 1e26, the line search stalling 0.07 % above the optimum) where IPOPT on
#: the same staged NLP, with the same monotone barrier sequence, needed no correction; on
#: mixed_ice_patch and stairs_2cm the start at 0.1 ended far from the optimum or in a failed
#: line search. A gentler decrease (power 1.2) and a start at 1e-3 converge on every shipped
#: problem under both models (``benchmarks/bench_fatrop.py``).
FATROP_BARRIER = {"mu_init": 1e-3, "mu_superlinear_decrease_power": 1.2}


#: fastip's ``tol`` (its dual and primal errors) as a fraction of ``[solver] tol``: at
#: IPOPT's own ``tol`` its objective stopped up to 0.2 % above IPOPT's optimum.
FASTIP_TOL_FACTOR = 1e-1
#: fastip's complementarity tolerance as a fraction of ``[solver] tol``. The objective's
#: distance from the optimum is about the complementarity gap, so where the objective is small
#: (flat_wood under leg-axis, 3.8e-4) the gap left at a tenth moved the plan 2.7 mm from
#: IPOPT's (objective +0.08 %); at a hundredth 0.4 mm (+0.005 %). A hundredth for all three
#: errors gives the same plans, with 5 iterations for a warm flat_wood re-solve instead of 4
#: (benchmarks/RESULTS.md, 2026-12-17 third run).
FASTIP_COMPL_FACTOR = 1e-2
#: fastip's own iteration limit (at most ``[solver] max_iter``): a solve that needs more has
#: stalled (IPOPT needs 18-35 iterations on the shipped problems) and IPOPT takes over.
FASTIP_MAX_ITER = 150
#: What fastip needs.
FASTIP_HINT = "install its linear solver: pip install 'slipplan[fast]' (qdldl)"

#: IPOPT's nlpsol options that drop ``lam_p`` and the function that computes it.
LEAN_NLPSOL = {"calc_lam_p": False, "no_nlp_grad": True}

#: IPOPT's search directions without a residual check and without a forced iterative
#: refinement step: MUMPS's solution of the (well scaled) KKT system is used as it is. It
#: saves 0-27 % of a cold solve's CPU time on the shipped problems (6 % on flat_wood), with
#: the same iterations and plans within rounding on 8 of 9; on flat_carpet the iterates
#: differ in rounding and IPOPT takes another path to the same optimum (49 iterations instead
#: of 55): the plan moves by 0.021 mm and 0.024 N (tests/test_solver_cache.py holds it within
#: 0.1 mm and 0.1 N; benchmarks/bench_ipopt_steps.py; RESULTS.md, "First plan of a process").
LEAN_STEPS: dict[str, Any] = {"fast_step_computation": "yes", "min_refinement_steps": 0}

#: MUMPS's working space as a percentage over its own estimate (IPOPT's default is 1000: an
#: 11-fold allocation that MUMPS sets up at every factorisation). Twice the estimate gives the
#: same pivots and the same iterates, bit for bit, on every shipped problem, and 2-17 % less
#: CPU per solve (RESULTS.md, "First plan of a process"); should a factorisation need more,
#: IPOPT raises the percentage and factors again (the same numbers, more time).
MUMPS_MEM_PERCENT = 100


def status_name(raw: Any) -> str:
    """A readable solver status: IPOPT's names as they are, fatrop's flags by name."""
    if isinstance(raw, bool) or not isinstance(raw, int | np.integer):
        return str(raw)
    return FATROP_STATUSES.get(int(raw), f"Fatrop_Error_{int(raw)}")


def solver_status(stats: dict[str, Any]) -> str:
    """The status of a finished nlpsol call from its ``stats()``: fatrop's own return flag
    where it has one (casadi's code 1 covers every failure), else the solver's status."""
    fatrop = stats.get("fatrop")
    if isinstance(fatrop, dict) and "return_flag" in fatrop:
        return status_name(int(fatrop["return_flag"]))
    return status_name(stats.get("return_status", stats.get("success")))


def solver_options(
    name: str,
    max_iter: int,
    tol: float,
    warm: bool,
    equality: list[bool] | None = None,
    max_time_s: float | None = None,
) -> dict[str, Any]:
    """The nlpsol options of a solver (``equality``: fatrop's equality rows; ``max_time_s``:
    IPOPT's wall-clock limit in s).

    IPOPT goes without casadi's ``nlp_grad`` (the Lagrangian's gradient, used only for the
    parameters' multipliers ``lam_p``, which nothing reads): it is 37 % of the 8-step flat
    solver's graph; without it creating the solver takes half the time and its cache file is a
    third smaller, with bit-identical solutions (``benchmarks/RESULTS.md``). casadi's fatrop
    interface calls ``nlp_grad`` itself, so fatrop keeps it."""
    if name == "fatrop":
        fatrop: dict[str, Any] = {
            "print_level": 0,
            "max_iter": max_iter,
            "tol": tol * FATROP_TOL_FACTOR,
            **FATROP_BARRIER,
        }
        if warm:  # fatrop starts from x0, lam_g0 given by the caller; a small barrier
            fatrop.update({"mu_init": 1e-5, "bound_push": 1e-8, "bound_frac": 1e-8})
        return {
            "expand": True,
            "print_time": False,
            "structure_detection": "auto",
            "equality": equality,
            "fatrop": fatrop,
        }
    ipopt: dict[str, Any] = {
        "print_level": 0,
        "sb": "yes",
        "max_iter": max_iter,
        "tol": tol,
        "constr_viol_tol": tol,
        "linear_solver": "mumps",
        "hessian_approximation": "exact",
        "mu_strategy": "adaptive",
        # The KKT system is already well scaled (normalised forces and constraints): MUMPS's
        # own scaling only costs time (about 12 % of a cold solve, same iterations).
        "mumps_scaling": 0,
        "mumps_permuting_scaling": 0,
        # AMD ordering: the banded (knot-by-knot) KKT matrix factors about 15 % faster than
        # with MUMPS's automatic choice (same pivots, same iterations).
        "mumps_pivot_order": 0,
        "mumps_mem_percent": MUMPS_MEM_PERCENT,
        **LEAN_STEPS,
        "max_hessian_perturbation": MAX_HESSIAN_PERTURBATION,
    }
    if max_time_s is not None:
        ipopt["max_wall_time"] = float(max_time_s)
    if warm:
        ipopt.update(
            {
                "warm_start_init_point": "yes",
                "warm_start_bound_push": 1e-8,
                "warm_start_slack_bound_push": 1e-8,
                "warm_start_mult_bound_push": 1e-8,
                "mu_init": 1e-6,
            }
        )
    return {"expand": True, "print_time": False, **LEAN_NLPSOL, "ipopt": ipopt}


def get_solver(nlp: Nlp, warm: bool, name: str | None = None) -> casadi.Function:
    """The cached solver of ``nlp``'s structure for its solver options (``name`` overrides
    the problem's solver: IPOPT as fastip's fallback)."""
    opts = nlp.problem.solver
    name = name or opts.name
    if name == "fastip":  # fastip's own solver is not an nlpsol: this is its IPOPT fallback
        name = "ipopt"
    key = solver_key(opts, warm)
    solvers = nlp.structure.solvers
    if key not in solvers:
        solvers[key] = casadi.nlpsol(
            "slipplan_" + name,
            name,
            nlp.structure.nlp,
            solver_options(
                name,
                opts.max_iter,
                opts.tol,
                warm,
                nlp.structure.g.equality(),
                opts.max_time_s,
            ),
        )
    return solvers[key]


def block_residuals(
    nlp: Nlp, x: np.ndarray
) -> tuple[dict[str, float], dict[str, tuple[float, str]]]:
    """Largest violation of each constraint block at ``x``, and where it is (its row label)."""
    g = np.asarray(nlp.structure.g_function(x, nlp.p)).ravel()
    viol = np.maximum(np.maximum(nlp.lbg - g, g - nlp.ubg), 0.0)
    residuals: dict[str, float] = {}
    worst: dict[str, tuple[float, str]] = {}
    for name, rows in nlp.structure.g.block_indices().items():
        if rows.size == 0:
            continue
        i = int(rows[np.argmax(viol[rows])])
        residuals[name] = float(viol[i])
        worst[name] = (float(viol[i]), nlp.structure.g.labels[i])
    bound_viol = np.maximum(np.maximum(nlp.lbx - x, x - nlp.ubx), 0.0)
    residuals["bounds"] = float(bound_viol.max()) if bound_viol.size else 0.0
    ordered = {b: residuals[b] for b in (*nlp.structure.g.names, "bounds") if b in residuals}
    return ordered, worst


def _worst_block(worst: dict[str, tuple[float, str]]) -> tuple[str, str]:
    name = max(worst, key=lambda b: worst[b][0])
    value, label = worst[name]
    return name, f"largest violation {value:.3g} at {label}"


#: IPOPT statuses of a solve stopped by its wall-clock or CPU-time limit.
TIME_LIMIT_STATUSES = frozenset({"Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"})


def _limit_hit(nlp: Nlp, status: str, iterations: int, solve_s: float) -> str:
    """The end of a SolverFailed message: the iterations, and the limit that stopped it."""
    opts = nlp.problem.solver
    text = f" after {iterations} iterations ({solve_s:.1f} s)"
    if status in TIME_LIMIT_STATUSES:
        text += (
            f"; stopped by the wall-time limit solver.max_time_s = {opts.max_time_s:g} s "
            '(raise it, or max_time_s = "none" in [solver] to lift it)'
        )
    elif status == "Maximum_Iterations_Exceeded":
        text += f"; stopped by the iteration limit solver.max_iter = {opts.max_iter}"
    return text


def solve(nlp: Nlp, warm_start: Plan | SolverState | None = None) -> Plan:
    """Solve ``nlp`` and return its re-checked :class:`~slipplan.planner.result.Plan`.

    Args:
        nlp: From :func:`~slipplan.planner.build.build_nlp`.
        warm_start: An earlier plan of a problem with the same structure (or its solver
            state, e.g. shifted in time); its primal and dual solution start the solver.

    Raises:
        ParameterError: ``warm_start`` has no solver state or another structure.
        PlanInfeasible: The solver proved the problem (locally) infeasible.
        SolverFailed: The solver stopped without a solution, or its solution failed the
            independent re-check.
    """
    args: dict[str, Any] = {
        "x0": nlp.x0,
        "lbx": nlp.lbx,
        "ubx": nlp.ubx,
        "lbg": nlp.lbg,
        "ubg": nlp.ubg,
        "p": nlp.p,
    }
    if warm_start is not None:
        state = warm_start if isinstance(warm_start, SolverState) else warm_start.solver_state
        if state is None or state.key != nlp.structure.key:
            raise ParameterError(
                "warm_start",
                "a plan of another structure (or read from JSON)",
                "a Plan solved in this session for a problem with the same structure",
            )
        args.update({"x0": state.x, "lam_x0": state.lam_x, "lam_g0": state.lam_g})
    timings: dict[str, float] = {"build_s": nlp.build_s}
    if nlp.problem.solver.name == "fastip":
        fast = _fast_plan(nlp, args, warm_start is not None, timings)
        if fast is not None:
            return fast
        args = {k: args[k] for k in ("x0", "lbx", "ubx", "lbg", "ubg", "p")}  # IPOPT cold
        warm_start = None
    name = "ipopt" if nlp.problem.solver.name == "fastip" else None
    solver = get_solver(nlp, warm_start is not None, name)
    start = time.perf_counter()
    result = solver(**args)
    solve_s = time.perf_counter() - start
    stats = solver.stats()
    status = solver_status(stats)
    iterations = int(stats.get("iter_count", -1))
    x = np.asarray(result["x"]).ravel()
    residuals, worst = block_residuals(nlp, x)
    if not (stats.get("success") or status in SUCCESS_STATUSES):
        block, detail = _worst_block(worst)
        if status in INFEASIBLE_STATUSES:
            raise infeasible(  # the block an elastic re-solve relaxes (planner.diagnose)
                nlp, status, block, detail + f" after {iterations} iterations"
            )
        raise SolverFailed(status, block, detail + _limit_hit(nlp, status, iterations, solve_s))
    state = SolverState(
        nlp.structure.key,
        x,
        np.asarray(result["lam_x"]).ravel(),
        np.asarray(result["lam_g"]).ravel(),
    )
    if "fastip_s" in timings:
        timings["fallback_ipopt_s"] = solve_s
        solve_s += timings["fastip_s"]
    timings["solve_s"] = solve_s
    return assemble_plan(
        nlp,
        state,
        status=status,
        iterations=iterations,
        timings=timings,
        residuals=residuals,
        objective=float(result["f"]),
    )


def fast_cache(nlp: Nlp) -> dict[str, Any]:
    """The fastip solver's per-structure store (its casadi Functions, KKT patterns and
    evaluation buffers: :func:`slipplan.planner.fastip.solve_fast`), kept with the structure's
    solvers."""
    return nlp.structure.solvers.setdefault(("fastip",), {})  # type: ignore[arg-type, return-value]


def _fast_plan(
    nlp: Nlp, args: dict[str, Any], warm: bool, timings: dict[str, float]
) -> Plan | None:
    """The plan of the fastip solver, or ``None`` (and ``timings["fastip_s"]``) when it fails,
    stalls or its solution fails the re-check: the caller then runs IPOPT."""
    opts = nlp.problem.solver
    cache = fast_cache(nlp)
    try:
        from slipplan.planner.fastip import solve_fast  # needs qdldl and scipy (the extra)

        result = solve_fast(
            cache,
            nlp.structure.nlp if "functions" not in cache else None,  # no NLP read if cached
            args,
            max_iter=min(opts.max_iter, FASTIP_MAX_ITER),
            tol=opts.tol * FASTIP_TOL_FACTOR,
            compl_tol=opts.tol * FASTIP_COMPL_FACTOR,
            max_time_s=opts.max_time_s,
            warm=warm,
        )
    except ImportError as exc:
        raise ParameterError(
            "solver.name", "fastip", "'ipopt' or 'fatrop' without qdldl", hint=FASTIP_HINT
        ) from exc
    timings["fastip_s"] = result.solve_s
    if not result.success:
        return None
    residuals, _ = block_residuals(nlp, result.x)
    state = SolverState(nlp.structure.key, result.x, result.lam_x, result.lam_g)
    try:
        return assemble_plan(
            nlp,
            state,
            status=result.status,
            iterations=result.iterations,
            timings={"build_s": nlp.build_s, "solve_s": result.solve_s, **timings},
            residuals=residuals,
            objective=result.f,
        )
    except SolverFailed:
        return None
