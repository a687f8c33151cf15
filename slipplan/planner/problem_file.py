"""Where a plan's problem file is: ``plan.json``'s ``problem_file`` written and found again.

``plan.json`` names the problem file its plan was made from, so that ``slipplan simulate``
and ``verify`` can take the plan's terrain and friction from its folder alone. The name is
relative to plan.json's folder (``/``-separated; absolute only where no relative name exists,
another drive on Windows), so a tree that holds both can be moved or copied, and no path of
the machine that wrote it is kept. A folder moved away from its problem file loses it, unless
the file is :data:`BESIDE_PLAN` in the folder itself (a batch or atlas job's own problem):
reading, the named file comes first, then :data:`BESIDE_PLAN` beside plan.json; the first
that loads and gives every foothold's height, normal and mu is the plan's problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from slipplan._io import relative_name
from slipplan.errors import SlipplanError

if TYPE_CHECKING:
    from slipplan.problem import Problem

__all__ = ["BESIDE_PLAN", "MATCH_TOL", "Placed", "describes", "plan_problem", "problem_file_entry"]

#: The problem file a job folder holds beside its plan.json (batch and atlas jobs).
BESIDE_PLAN = "problem.toml"
#: How far a foothold may be from the problem's terrain and friction and still be described by
#: it (m, unit-normal components, relative mu): far below any terrain feature.
MATCH_TOL = 1e-6


class Placed(Protocol):
    """What a foothold gives to be checked against a problem (a :class:`Foothold
    <slipplan.planner.result.Foothold>`): its position (m), unit normal and mu."""

    @property
    def position_m(self) -> tuple[float, float, float]: ...
    @property
    def normal(self) -> tuple[float, float, float]: ...
    @property
    def mu(self) -> float: ...


def problem_file_entry(source: str | Path | None, folder: str | Path | None) -> str | None:
    """``plan.json``'s ``problem_file`` for a problem loaded from ``source``, with plan.json
    written into ``folder``: relative to it (``/`` on every system), absolute where no relative
    name exists (another drive) or without a folder; ``None`` without a source. A source named
    :data:`BESIDE_PLAN` that does not exist yet is a batch or atlas job's problem, written
    into the job's folder beside plan.json once the job is done (plan.json itself may be
    written elsewhere first, in a worker's temporary folder): its entry is that name."""
    if source is None:
        return None
    absolute = Path(source).resolve()
    if absolute.name == BESIDE_PLAN and not absolute.exists():
        return BESIDE_PLAN
    if folder is None:
        return str(absolute)
    return relative_name(absolute, folder)


def plan_problem(
    entry: str | None, folder: str | Path, footholds: Sequence[Placed]
) -> Problem | None:
    """The problem of a plan read from ``folder``/plan.json: the file ``entry`` names
    (relative to ``folder`` unless absolute), else :data:`BESIDE_PLAN` in ``folder``; the
    first that loads and :func:`describes` the footholds, or ``None``."""
    from slipplan.problem import load_problem

    folder = Path(folder)
    candidates = [] if not entry else [folder / Path(entry)]  # an absolute entry stays whole
    candidates.append(folder / BESIDE_PLAN)
    tried: set[Path] = set()
    for candidate in candidates:
        path = candidate.resolve()
        if path in tried or not path.is_file():
            continue
        tried.add(path)
        try:
            problem = load_problem(path)
        except SlipplanError:  # not a problem file (any more): the next candidate
            continue
        if describes(problem, footholds):
            return problem
    return None


def describes(problem: Problem, footholds: Sequence[Placed]) -> bool:
    """Whether ``problem``'s terrain and friction give every foothold's height, normal and mu.

    A plan's ``problem_file`` names the file it was loaded from; a batch or atlas job changes
    that problem's mu, slope or steps before planning, and a file can be edited afterwards, so
    a file that no longer gives the plan's own footholds does not describe the plan.
    """
    if not footholds:
        return True
    x = np.array([f.position_m[0] for f in footholds])
    y = np.array([f.position_m[1] for f in footholds])
    z = np.array([f.position_m[2] for f in footholds])
    normals = np.array([f.normal for f in footholds])
    mus = np.array([f.mu for f in footholds])
    return bool(
        np.allclose(problem.terrain.height(x, y), z, rtol=0.0, atol=MATCH_TOL)
        and np.allclose(np.asarray(problem.terrain.normal(x, y)), normals, rtol=0.0, atol=MATCH_TOL)
        and np.allclose(problem.friction.mu(x, y), mus, rtol=MATCH_TOL, atol=0.0)
    )
