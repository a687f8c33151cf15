"""The NLP's data: :class:`Structure` (the symbolic NLP shared by every problem of one
structure, cached with its solvers) and :class:`Nlp` (one problem's numbers on top of it)."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi
import numpy as np

from slipplan.planner.layout import Constraints, Layout
from slipplan.planner.schedule import Schedule
from slipplan.problem import Problem


@dataclass
class Structure:
    """The symbolic NLP shared by every problem of one structure (cached, with its solvers)."""

    key: tuple
    schedule: Schedule
    x: Layout
    p: Layout
    g: Constraints
    nlp: dict[str, casadi.SX]
    outputs: casadi.Function
    g_function: casadi.Function
    build_s: float
    solvers: dict[tuple, casadi.Function] = field(default_factory=dict)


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
        cached: Whether the structure came from the cache.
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

    @property
    def schedule(self) -> Schedule:
        """The contact schedule."""
        return self.structure.schedule
