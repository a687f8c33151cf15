"""The infeasibility diagnosis (planner.diagnose): an elastic re-solve names the block whose
slack is needed, and the physics agrees with it.

``problems/infeasible/steep_ice.toml`` is a 20-degree slope on ice (mu 0.25, friction angle
atan(0.25 / 1.05) = 13.4 deg): no foot at rest sticks there, so friction is what binds. The
precheck refuses it before any solve; these tests build and solve its NLP directly (the
solver proves it infeasible, its last iterate violating ``dynamics`` most), under the paper's
leg-axis model (the wrench NLP takes a minute to prove it).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from slipplan.errors import PlanInfeasible
from slipplan.planner import build_nlp, solve
from slipplan.planner.diagnose import HARD_BLOCKS, SLACK_TOL, diagnose, no_diagnosis
from slipplan.problem import load_problem
from slipplan.terrain import FrictionMap

STEEP_ICE = Path(__file__).resolve().parents[1] / "problems" / "infeasible" / "steep_ice.toml"


def steep_ice(mu: float | None = None):  # type: ignore[no-untyped-def]
    problem = load_problem(STEEP_ICE)
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    problem = dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind="leg_axis"),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )
    return problem if mu is None else dataclasses.replace(problem, friction=FrictionMap(mu))


@pytest.fixture(scope="module")
def refused() -> PlanInfeasible:
    with pytest.raises(PlanInfeasible) as err:
        solve(build_nlp(steep_ice()))
    return err.value


def test_steep_ice_is_blamed_on_friction_and_relaxing_it_alone_suffices(refused) -> None:
    assert refused.status == "Infeasible_Problem_Detected"
    assert refused.block == "friction_cone"
    assert refused.blocks[0] == "friction_cone" and refused.slack["friction_cone"] > 0
    assert "relaxing only" in str(refused) and "makes it feasible" in str(refused)
    assert not set(refused.blocks) & HARD_BLOCKS


def test_the_physics_agrees_more_friction_makes_the_same_walk_feasible() -> None:
    """By hand: mu 1.0 (friction angle 43.6 deg, over the 20-degree slope) and nothing else
    changed plans the same problem, so friction is what binds."""
    p = solve(build_nlp(steep_ice(mu=1.0)))
    assert p.status == "Solve_Succeeded"
    assert p.required_mu > 0.25 / 1.05  # it needs more friction than the ice has


def test_relaxing_only_another_block_does_not_make_it_feasible() -> None:
    """The elastic problem with only the step limits (or only the leg lengths) relaxed stays
    infeasible: friction, not the reach, binds."""
    from slipplan.planner.diagnose import _elastic_solve

    nlp = build_nlp(steep_ice())
    for block in ("step_limits", "leg_length"):
        status, _, _ = _elastic_solve(nlp, [block], 60.0)
        assert status not in {"Solve_Succeeded", "Solved_To_Acceptable_Level"}, block
    status, slack, _ = _elastic_solve(nlp, ["friction_cone"], 60.0)
    assert status == "Solve_Succeeded" and slack["friction_cone"] > 0


def test_without_the_diagnosis_the_solver_last_iterate_is_reported(refused) -> None:
    with no_diagnosis(), pytest.raises(PlanInfeasible) as err:
        solve(build_nlp(steep_ice()))
    assert err.value.blocks == () and err.value.slack == {}
    assert "relaxing" not in str(err.value) and refused.blocks


def test_a_feasible_problem_needs_no_slack() -> None:
    diagnosis = diagnose(build_nlp(steep_ice(mu=1.0)), max_time_s=60.0)
    assert diagnosis.blocks == ()
    assert all(value <= SLACK_TOL for value in diagnosis.slack.values())
