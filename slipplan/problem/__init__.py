"""A planning problem: the frozen dataclasses (:mod:`~slipplan.problem.spec`, with the solver
settings in :mod:`~slipplan.problem.solver_options` and the step limits in
:mod:`~slipplan.problem.step_limits`) and the TOML reader (:mod:`~slipplan.problem.load`).

:func:`load_problem` reads a TOML problem file into a validated :class:`Problem`; the README's
section "Planning: problem files" lists its keys.
"""

from slipplan.problem.load import load_problem
from slipplan.problem.solver_options import SOLVERS, SolverOptions, Weights
from slipplan.problem.spec import (
    FRICTION_MODELS,
    NOMINAL_LEG_FRACTION,
    SIDES,
    WRENCH_NOMINAL_LEG_FRACTION,
    FrictionModel,
    Goal,
    Problem,
    Stance,
    Steps,
    TerrainSpec,
    Timing,
    default_robot,
)
from slipplan.problem.step_limits import StepLimits

__all__ = [
    "FRICTION_MODELS",
    "NOMINAL_LEG_FRACTION",
    "SIDES",
    "SOLVERS",
    "WRENCH_NOMINAL_LEG_FRACTION",
    "FrictionModel",
    "Goal",
    "Problem",
    "SolverOptions",
    "Stance",
    "StepLimits",
    "Steps",
    "TerrainSpec",
    "Timing",
    "Weights",
    "default_robot",
    "load_problem",
]
