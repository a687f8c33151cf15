"""The NLP solver's settings in a problem: the solver, its limits and the objective weights.

Part of a :class:`~slipplan.problem.spec.Problem` (its ``[solver]`` table in a problem file,
read by :mod:`slipplan.problem.load`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from slipplan._validate import check_positive
from slipplan.errors import ParameterError
from slipplan.limits import DEFAULT_DIAGNOSE_TIME_S, DEFAULT_SOLVE_TIME_S

SOLVERS = ("ipopt", "fatrop", "fastip")


@dataclass(frozen=True)
class Weights:
    """Objective weights (dimensionless; every term is normalised, see the planner docs).

    ``friction`` weighs the required mu (the largest ``|f_t| / f_n`` of the plan, minimised
    among the plans that reach the goal); ``None`` is the model's default, resolved by
    :class:`Problem`: 1 for the wrench model, 0 (off) for the paper's leg-axis and cone models,
    whose plans keep the paper's objective (their required mu is reported all the same).
    """

    goal: float = 100.0
    effort: float = 0.01
    smoothness: float = 0.001
    com_height: float = 1.0
    margin: float = 10.0
    friction: float | None = None

    def __post_init__(self) -> None:
        for name in ("goal", "effort", "smoothness", "com_height", "margin", "friction"):
            if name == "friction" and self.friction is None:
                continue
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ParameterError(f"solver.weights.{name}", value, "a finite value >= 0")


@dataclass(frozen=True)
class SolverOptions:
    """NLP solver settings.

    Attributes:
        name: ``"ipopt"`` (MUMPS), ``"fatrop"`` (on the staged layout) or ``"fastip"``
            (slipplan's interior point on qdldl, IPOPT as its fallback; the ``fast`` extra).
        max_iter: Iteration limit.
        tol: Convergence and constraint-violation tolerance, in (0, 0.1].
        weights: Objective weights.
        maximise_margin: Add a slack ``s`` with ``utilisation <= 1 - s`` at every contact and
            reward a large ``s`` (the smallest friction margin).
        foothold_search_m: Half-size of the square around each foothold's initial guess that the
            foothold must stay in (m); its mu is the lowest mu within that square.
        max_time_s: Wall-clock limit of one NLP solve (s), IPOPT and fastip (each of its
            two stages: the fast path, then the IPOPT fallback); default
            :data:`~slipplan.limits.DEFAULT_SOLVE_TIME_S` (60 s); ``None`` lifts it (``"none"``
            in a problem file: the iteration limit alone bounds the solve). A solve that hits
            it raises ``SolverFailed`` naming the limit. fatrop has no time limit: with it the
            default becomes ``None`` (its solves are bounded by ``max_iter``) and any other
            value is refused.
        diagnose: Whether a solver-proven infeasibility is diagnosed by the elastic re-solve
            of :mod:`slipplan.planner.diagnose` (``PlanInfeasible.blocks`` names the blocks
            that must give); ``False`` raises at once, naming the block the solver's last
            iterate violated most (an atlas turns it off unless its spec asks for it, and
            ``slipplan batch --no-diagnose`` for every job).
        diagnose_time_s: Wall-clock limit of that diagnosis (s, > 0): its build and both of
            its re-solves, on top of the solve itself; default
            :data:`~slipplan.limits.DEFAULT_DIAGNOSE_TIME_S` (30 s). A diagnosis that runs out
            of it is reported as inconclusive, with the solver's last iterate.
    """

    name: str = "ipopt"
    max_iter: int = 300
    tol: float = 1e-6
    weights: Weights = field(default_factory=Weights)
    maximise_margin: bool = False
    foothold_search_m: float = 0.05
    max_time_s: float | None = DEFAULT_SOLVE_TIME_S
    diagnose: bool = True
    diagnose_time_s: float = DEFAULT_DIAGNOSE_TIME_S

    def __post_init__(self) -> None:
        if self.name not in SOLVERS:
            raise ParameterError("solver.name", self.name, "'ipopt', 'fatrop' or 'fastip'")
        if not (isinstance(self.max_iter, int) and 1 <= self.max_iter <= 100000):
            raise ParameterError("solver.max_iter", self.max_iter, "an integer in [1, 100000]")
        if not (math.isfinite(self.tol) and 0 < self.tol <= 0.1):
            raise ParameterError("solver.tol", self.tol, "a value in (0, 0.1]")
        check_positive("solver.foothold_search_m", self.foothold_search_m)
        if not isinstance(self.diagnose, bool):
            raise ParameterError("solver.diagnose", self.diagnose, "true or false")
        check_positive("solver.diagnose_time_s", self.diagnose_time_s)
        if self.name == "fatrop" and self.max_time_s == DEFAULT_SOLVE_TIME_S:
            object.__setattr__(self, "max_time_s", None)  # fatrop: max_iter bounds the solve
        if self.max_time_s is not None:
            check_positive("solver.max_time_s", self.max_time_s)
            if self.name == "fatrop":
                raise ParameterError(
                    "solver.max_time_s", self.max_time_s, "unset with solver 'fatrop' (ipopt only)"
                )
