"""Build the planning NLP: ``build_nlp(problem) -> Nlp`` (pure; the symbolic part is cached).

The NLP is written in labelled sections, one function each: variables and parameters
(:mod:`slipplan.planner.symbols`), objective, dynamics, boundary conditions, the path
constraints block by block (:mod:`slipplan.planner.sections`, the contact blocks from
:mod:`slipplan.planner.contact_model`) and the initial guess (:mod:`slipplan.planner.guess`).
Every number of the problem enters either through the parameter vector ``p`` or through the
bounds, so problems that share a structure (step count, knots, friction model, terrain,
options) share one solver: it is built once and re-solved, kept by a
:class:`~slipplan.planner.cache.SolverCache` (in memory, and on disk across processes). The
reusable physics are named :class:`casadi.Function` objects (:mod:`slipplan.planner.physics`).

Units and scalings: COM in m, velocities in m/s; forces as in
:mod:`slipplan.planner.contact_model`; the objective's terms in
:func:`slipplan.planner.sections.objective`.
"""

from __future__ import annotations

import time
from typing import Any

import casadi

from slipplan.errors import ParameterError
from slipplan.planner import sections
from slipplan.planner.cache import SolverCache, default_cache
from slipplan.planner.contact_model import contact_model
from slipplan.planner.guess import initial_guess
from slipplan.planner.layout import Constraints
from slipplan.planner.schedule import make_schedule
from slipplan.planner.structure import Nlp, Structure, disk_keys
from slipplan.planner.symbols import SWING_LIFT_M, make_symbols
from slipplan.problem import Problem

__all__ = ["SWING_LIFT_M", "Nlp", "build_nlp", "structure_key"]


def _terrain_key(terrain: Any) -> Any:
    """Terrains with value-like reprs are keyed by them, others by identity."""
    text = repr(terrain)
    return text if " at 0x" not in text else terrain


def structure_key(problem: Problem, n_steps: int) -> tuple:
    """What fixes the symbolic NLP of ``problem`` with ``n_steps`` steps."""
    t = problem.timing
    return (
        n_steps,
        problem.steps.first_side,
        round(t.single_support_s / t.knot_dt_s),
        round(t.double_support_s / t.knot_dt_s),
        t.free,
        problem.model.kind,
        problem.solver.maximise_margin,
        (problem.solver.weights.friction or 0.0) > 0,  # the required-mu variable and its cones
        bool(problem.friction.patches),  # whether the cones for mu and rho are the same
        problem.solver.name == "fatrop",  # staged layout
        problem.robot.leg_roll_max_rad is not None,
        _terrain_key(problem.terrain),
    )


def build_nlp(
    problem: Problem,
    n_steps: int | None = None,
    *,
    cache: SolverCache | None = None,
    warm: bool = False,
) -> Nlp:
    """The NLP of ``problem`` (``n_steps`` overrides the problem's step count).

    Args:
        problem: The problem.
        n_steps: The step count (default: the problem's exact or maximum count).
        cache: Where built structures are kept (default: the process's
            :func:`~slipplan.planner.cache.default_cache`).
        warm: Whether a warm-started solver will be asked for (which disk file to read the
            structure from first).
    """
    start = time.perf_counter()
    steps = int(n_steps or problem.steps.count or problem.steps.max_count or 1)
    key = structure_key(problem, int(steps))
    cache = cache if cache is not None else default_cache()
    skeys = disk_keys(problem.solver, warm)
    sched = make_schedule(steps, problem.steps.first_side, problem.timing)
    structure, source, load_s = cache.structure(
        key, lambda: _build_structure(problem, steps, key), skeys, sched
    )
    numbers = initial_guess(problem, structure)
    lbg, ubg = structure.g.bounds(numbers.bounds)
    return Nlp(
        problem=problem,
        structure=structure,
        x0=numbers.x0,
        lbx=numbers.lbx,
        ubx=numbers.ubx,
        lbg=lbg,
        ubg=ubg,
        p=numbers.p,
        foothold_mu=numbers.foothold_mu,
        build_s=time.perf_counter() - start,
        cached=source != "built",
        cache=source,
        load_s=load_s,
    )


def _build_structure(problem: Problem, n_steps: int, key: tuple) -> Structure:
    """The symbolic NLP. With fatrop's staged layout the feet are carried as states (so every
    constraint of knot ``k`` depends on knot ``k``'s variables only), the variables are ordered
    ``x_0, u_0, x_1, u_1, ...`` and each stage's constraints start with its dynamics."""
    start = time.perf_counter()
    sched = make_schedule(n_steps, problem.steps.first_side, problem.timing)
    if problem.solver.name == "fatrop" and problem.timing.free:
        raise ParameterError("timing.free", True, "false with solver 'fatrop' (use ipopt)")
    model = contact_model(str(problem.model.kind))
    sym = make_symbols(problem, sched, model.variables())
    acc = sections.accelerations(sym, model)
    objective = sections.objective(sym, model, acc)
    g = Constraints()
    for k in range(sched.n_intervals + 1):
        sections.dynamics(sym, g, k, acc)
        sections.boundary(sym, g, k, acc)
        sections.leg_roll(sym, g, k)
        sections.leg_length(sym, g, k)
        model.add_constraints(sym, g, k)
        sections.steps(sym, g, k)
    xv, pv, gv = sym.x.vector(), sym.p.vector(), g.vector()
    nlp = casadi.Function("nlp", [xv, pv], [objective, gv], ["x", "p"], ["f", "g"])
    g_function = casadi.Function("constraints", [xv, pv], [gv], ["x", "p"], ["g"])
    outputs = sections.outputs(sym, model, acc)
    return Structure(
        key, sched, sym.x, sym.p, g, nlp, outputs, g_function, time.perf_counter() - start
    )
