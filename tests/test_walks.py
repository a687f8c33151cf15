"""The default job's walk looks like a walk (issue 13): every foothold advances, the last step
lands beside the other foot (block ``final_stance``), the COM reaches the goal.

Under NAO's flat-sole wrench model every step advances. Under the paper's leg-axis model the
first and the last step stay in place, as the model needs (see the README's per-problem
table): each foot pushes along sole point -> COM, so with the COM at rest above the sole points
of a side-by-side stance every force is vertical in x, and the COM cannot leave rest in x until
a foot is placed behind it (the first step, 0.1-0.3 mm back); the dynamics are reversible in
time, so the walk comes to rest above a side-by-side stance by the same step played backwards.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from slipplan.planner import plan
from slipplan.planner.result import Plan
from slipplan.problem import load_problem

DEFAULT = Path(__file__).resolve().parents[1] / "slipplan" / "data" / "default_wood.toml"
#: Feet "side by side" at the end: their sole points this close along x (m).
SIDE_BY_SIDE_TOL_M = 1e-3
#: A step "advances" when its foot moves at least this far forward (m).
ADVANCE_M = 0.02
#: A step "in place" moves its foot at most this far (m).
IN_PLACE_M = 1e-3


def strides(p: Plan) -> np.ndarray:
    """How far each step moves its foot along x (m), in step order."""
    last = {f.side: f.position_m for f in p.footholds[:2]}
    out = []
    for f in p.footholds[2:]:
        out.append(f.position_m[0] - last[f.side][0])
        last[f.side] = f.position_m
    return np.array(out)


def final_feet_dx(p: Plan) -> float:
    """The final stance's left less right sole point along x (m)."""
    last = {f.side: f.position_m for f in p.footholds}
    return float(last["left"][0] - last["right"][0])


def default_under(kind: str):  # type: ignore[no-untyped-def]
    problem = load_problem(DEFAULT)
    weights = dataclasses.replace(problem.solver.weights, friction=None)  # the model's own
    return dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind=kind),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )


@pytest.fixture(scope="module", params=["wrench", "leg_axis"])
def default_plan(request) -> tuple[str, Plan]:  # type: ignore[no-untyped-def]
    return request.param, plan(default_under(request.param))


def test_the_default_walk_advances_ends_side_by_side_and_reaches_its_goal(default_plan) -> None:
    kind, p = default_plan
    moved = strides(p)
    if kind == "wrench":
        assert np.all(moved >= ADVANCE_M), moved
    else:  # the leg-axis model's first and last steps stay in place (module docstring)
        assert np.all(np.abs(moved[[0, -1]]) <= IN_PLACE_M), moved
        assert np.all(moved[1:-1] >= ADVANCE_M), moved
    assert abs(final_feet_dx(p)) <= SIDE_BY_SIDE_TOL_M
    assert p.goal_reached and p.goal_error_m <= p.goal_tolerance_m
    assert p.residuals["final_stance"] <= 1e-6


def test_the_walk_covers_the_goal_distance_in_its_strides(default_plan) -> None:
    """Both feet end beside the goal: each side's strides sum to the COM's travel (the
    independent check of the footholds against the goal, with the COM above the stance)."""
    _, p = default_plan
    last = {f.side: np.array(f.position_m) for f in p.footholds}
    start = {f.side: np.array(f.position_m) for f in p.footholds[:2]}
    travel = p.com_m[-1, 0] - p.com_m[0, 0]
    for side in ("left", "right"):
        assert last[side][0] - start[side][0] == pytest.approx(travel, abs=0.03)
