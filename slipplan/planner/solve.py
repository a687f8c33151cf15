"""Solve a built NLP: ``solve(nlp, warm_start=None) -> Plan`` (thin; the checks live in
:mod:`slipplan.planner.recheck`).

Solvers are created once per (structure, solver, options, cold/warm) and cached on the
structure. IPOPT runs with MUMPS, the exact Hessian and no output; a warm start passes the
earlier plan's primal and dual solution and turns on IPOPT's ``warm_start_init_point``.
"""

from __future__ import annotations

import time
from typing import Any

import casadi
import numpy as np

from slipplan.errors import ParameterError, SolverFailed
from slipplan.planner.build import Nlp
from slipplan.planner.diagnose import infeasible
from slipplan.planner.recheck import assemble_plan
from slipplan.planner.result import Plan, SolverState

#: IPOPT statuses that mean "no feasible point exists" rather than "the solver gave up".
INFEASIBLE_STATUSES = frozenset({"Infeasible_Problem_Detected", "Local_Infeasibility"})
#: Statuses accepted as a solution.
SUCCESS_STATUSES = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


#: fatrop's integer return codes (through CasADi) as IPOPT's status names, so that both
#: solvers print and record the same words (0: converged; 1: the iteration limit, seen with
#: ``max_iter`` 3 on flat_wood).
FATROP_STATUSES = {0: "Solve_Succeeded", 1: "Maximum_Iterations_Exceeded"}


def status_name(raw: Any) -> str:
    """A readable solver status: IPOPT's names as they are, fatrop's codes by name."""
    if isinstance(raw, bool) or not isinstance(raw, int | np.integer):
        return str(raw)
    return FATROP_STATUSES.get(int(raw), f"Fatrop_Error_{int(raw)}")


def solver_options(
    name: str,
    max_iter: int,
    tol: float,
    warm: bool,
    equality: list[bool] | None = None,
    max_time_s: float | None = None,
) -> dict[str, Any]:
    """The nlpsol options of a solver (``equality``: fatrop's equality rows; ``max_time_s``:
    IPOPT's wall-clock limit in s)."""
    if name == "fatrop":
        fatrop: dict[str, Any] = {"print_level": 0, "max_iter": max_iter, "tol": tol}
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
    return {"expand": True, "print_time": False, "ipopt": ipopt}


def get_solver(nlp: Nlp, warm: bool) -> casadi.Function:
    """The cached solver of ``nlp``'s structure for its solver options."""
    opts = nlp.problem.solver
    key = (opts.name, opts.max_iter, opts.tol, opts.max_time_s, warm)
    solvers = nlp.structure.solvers
    if key not in solvers:
        solvers[key] = casadi.nlpsol(
            "slipplan_" + opts.name,
            opts.name,
            nlp.structure.nlp,
            solver_options(
                opts.name,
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
    solver = get_solver(nlp, warm_start is not None)
    start = time.perf_counter()
    result = solver(**args)
    solve_s = time.perf_counter() - start
    stats = solver.stats()
    status = status_name(stats.get("return_status", stats.get("success")))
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
    timings = {"build_s": nlp.build_s, "solve_s": solve_s}
    return assemble_plan(
        nlp,
        state,
        status=status,
        iterations=iterations,
        timings=timings,
        residuals=residuals,
        objective=float(result["f"]),
    )
