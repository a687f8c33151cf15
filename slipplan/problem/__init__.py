"""A planning problem: the frozen dataclasses (:mod:`~slipplan.problem.spec`) and the TOML
reader (:mod:`~slipplan.problem.load`).

:func:`load_problem` reads a TOML problem file into a validated :class:`Problem`; the README's
section "Planning: problem files" lists its keys.
"""

from slipplan.problem.load import load_problem
from slipplan.problem.spec import (
    FRICTION_MODELS,
    NOMINAL_LEG_FRACTION,
    SIDES,
    SOLE_NOMINAL_LEG_FRACTION,
    SOLVERS,
    FrictionModel,
    Goal,
    Problem,
    SolverOptions,
    Stance,
    StepLimits,
    Steps,
    TerrainSpec,
    Timing,
    Weights,
    default_robot,
)

__all__ = [
    "FRICTION_MODELS",
    "NOMINAL_LEG_FRACTION",
    "SIDES",
    "SOLE_NOMINAL_LEG_FRACTION",
    "SOLVERS",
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
