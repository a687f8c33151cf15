"""The NLP's data: :class:`Structure` (the symbolic NLP shared by every problem of one
structure, cached with its solvers) and :class:`Nlp` (one problem's numbers on top of it), and
:func:`solver_key` (which of a structure's solvers a problem's solver options select)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np

from slipplan.planner.layout import Constraints, Layout
from slipplan.planner.schedule import Schedule
from slipplan.problem import Problem

#: The key of fastip's casadi Functions among a structure's solvers (one pair serves every
#: fastip option set, cold and warm; fastip's IPOPT fallback has its :func:`solver_key`).
FASTIP_FUNCTIONS_KEY = ("fastip", "functions")


def solver_key(options: Any, warm: bool) -> tuple:
    """The key of the solver that ``options`` (a problem's ``solver`` section) select among a
    structure's solvers, cold or ``warm``-started (:attr:`Structure.solvers`)."""
    return (options.name, options.max_iter, options.tol, options.max_time_s, bool(warm))


def disk_keys(options: Any, warm: bool) -> tuple[tuple, ...]:
    """The solver keys whose disk files can give a structure to a problem with these solver
    ``options``, the most useful first (fastip: its Functions' file)."""
    if options.name == "fastip":
        return (FASTIP_FUNCTIONS_KEY,)
    return (solver_key(options, warm), solver_key(options, not warm))


def symbolic(nlp: casadi.Function) -> tuple[casadi.SX, casadi.SX, casadi.SX, casadi.SX]:
    """``x, p, f, g`` as SX expressions of a structure's ``nlp(x, p) -> (f, g)`` (as built or
    read from the solver cache): for solvers and diagnoses that derive their own functions."""
    fn = nlp if nlp.is_a("SXFunction") else nlp.expand()
    x = casadi.SX.sym("x", fn.sparsity_in(0))
    p = casadi.SX.sym("p", fn.sparsity_in(1))
    f, g = fn(x, p)
    return x, p, f, g


@dataclass
class Structure:
    """The NLP shared by every problem of one structure (cached, with its solvers).

    Attributes:
        key: What fixes the NLP (:func:`slipplan.planner.build.structure_key`).
        schedule: The contact schedule.
        x, p: Variable and parameter layouts (their symbols empty when read from disk).
        g: The constraint blocks, labels and bounds (rows empty when read from disk).
        nlp: ``nlp(x, p) -> (f, g)``, what :func:`casadi.nlpsol` takes (read from the disk
            cache only when first asked for: a solver from the cache does not need it).
        outputs: ``plan_outputs(x, p)`` (:func:`slipplan.planner.sections.outputs`).
        g_function: ``constraints(x, p) -> g``.
        build_s: Time the symbolic build took (s; 0 when read from disk).
        solvers: The solvers created or loaded so far, by :func:`solver_key` (nlpsol
            Functions; fastip's Functions under :data:`FASTIP_FUNCTIONS_KEY`, its per-structure
            store under ``("fastip",)``).
        source: ``"built"`` or ``"disk"`` (read from the on-disk cache).
    """

    key: tuple
    schedule: Schedule
    x: Layout
    p: Layout
    g: Constraints
    _nlp: casadi.Function | Callable[[], casadi.Function]
    outputs: casadi.Function
    g_function: casadi.Function
    build_s: float
    solvers: dict[tuple, Any] = field(default_factory=dict)
    source: str = "built"

    @property
    def nlp(self) -> casadi.Function:
        """``nlp(x, p) -> (f, g)`` (deserialized on first use when read from disk)."""
        if not isinstance(self._nlp, casadi.Function):
            self._nlp = self._nlp()
        return self._nlp

    @nlp.setter
    def nlp(self, value: casadi.Function) -> None:
        self._nlp = value


@dataclass(frozen=True)
class Nlp:
    """One problem's NLP: the cached structure and this problem's numbers.

    Attributes:
        problem: The problem.
        structure: The symbolic NLP (shared, cached).
        x0, lbx, ubx: Initial guess and variable bounds.
        lbg, ubg: Constraint bounds.
        p: Parameter values.
        foothold_mu: The (conservative) mu of each foothold used in the cone constraints.
        build_s: Time to build (s): the symbolic structure when it was not cached, plus numbers.
        cached: Whether the structure came from the cache (memory or disk).
        cache: Where the structure came from: ``"memory"``, ``"disk"`` or ``"built"``.
        load_s: Time to read it from the disk cache (s; 0 otherwise).
    """

    problem: Problem
    structure: Structure
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    p: np.ndarray
    foothold_mu: np.ndarray
    build_s: float
    cached: bool
    cache: str = "built"
    load_s: float = 0.0

    @property
    def schedule(self) -> Schedule:
        """The contact schedule."""
        return self.structure.schedule
