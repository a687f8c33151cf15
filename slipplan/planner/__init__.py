"""The CasADi planner: Problem -> :func:`build_nlp` -> :func:`solve` -> :class:`Plan`.

:func:`plan` (in :mod:`~slipplan.planner.api`) is the user verb: a precheck, the step count,
build, solve and the re-check by the paper's classifier. :mod:`~slipplan.planner.result` holds
the :class:`Plan` it returns.
"""

from slipplan.planner.api import plan, precheck
from slipplan.planner.build import BLOCKS, Nlp, build_nlp
from slipplan.planner.result import Foothold, Plan
from slipplan.planner.solve import solve

__all__ = ["BLOCKS", "Foothold", "Nlp", "Plan", "build_nlp", "plan", "precheck", "solve"]
