"""The fastip solver (slipplan's interior point on qdldl) against IPOPT, the reference, on every
shipped feasible problem; IPOPT as its fallback proves infeasibility (issue 14)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from slipplan.errors import PlanInfeasible
from slipplan.planner import build_nlp, plan, solve
from slipplan.planner.fastip import fraction_to_boundary
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FEASIBLE = sorted(PROBLEMS.glob("*.toml"))  # the infeasible one is in problems/infeasible/
SLOW = {"mixed_ice_patch", "rough", "stairs_2cm", "flat_wet"}


def _named(problem, solver: str):  # type: ignore[no-untyped-def]
    return dataclasses.replace(problem, solver=dataclasses.replace(problem.solver, name=solver))


@pytest.fixture(scope="module")
def wood():  # type: ignore[no-untyped-def]
    problem = load_problem(PROBLEMS / "flat_wood.toml")
    return plan(_named(problem, "ipopt")), plan(_named(problem, "fastip"))


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=pytest.mark.slow) if p.stem in SLOW else p for p in FEASIBLE],
    ids=lambda p: p.stem,
)
def test_fastip_reaches_the_ipopt_optimum_or_falls_back(path: Path) -> None:
    problem = load_problem(path)
    reference = plan(_named(problem, "ipopt"))
    fast = plan(_named(problem, "fastip"))
    assert fast.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert max(fast.residuals.values()) < 1e-6  # and it passed the re-check (plan() raises)
    assert fast.goal_error_m == pytest.approx(reference.goal_error_m, abs=2e-3)
    if "fallback_ipopt_s" in fast.timings:  # IPOPT's own plan, said so in the timings
        assert np.allclose(fast.com_m, reference.com_m, atol=1e-6)
        return
    assert fast.objective == pytest.approx(reference.objective, rel=2e-3)
    assert np.abs(fast.com_m - reference.com_m).max() < 5e-3
    feet = np.array([f.position_m for f in fast.footholds])
    assert np.abs(feet - [f.position_m for f in reference.footholds]).max() < 5e-3


def test_fastip_solves_flat_wood_itself_at_ipopts_optimum(wood) -> None:  # type: ignore[no-untyped-def]
    reference, fast = wood
    assert "fallback_ipopt_s" not in fast.timings and fast.timings["fastip_s"] > 0
    assert np.abs(fast.com_m - reference.com_m).max() < 1e-3
    assert fast.objective == pytest.approx(reference.objective, rel=1e-3)


def test_fastip_warm_start_converges_in_a_few_iterations(wood) -> None:  # type: ignore[no-untyped-def]
    _, fast = wood
    problem = fast.problem
    goal = dataclasses.replace(
        problem.goal,
        position_m=(problem.goal.position_m[0] + 0.01, problem.goal.position_m[1]),
    )
    moved = dataclasses.replace(problem, goal=goal)
    warm = plan(moved, warm_start=fast)
    cold = plan(_named(moved, "ipopt"))
    assert "fallback_ipopt_s" not in warm.timings
    assert warm.iterations <= 6
    assert np.abs(warm.com_m - cold.com_m).max() < 1e-3


def test_steep_ice_is_proven_infeasible_through_the_fallback() -> None:
    """Past the precheck (which refuses it first in plan()), the NLP itself: fastip cannot
    prove infeasibility, IPOPT's fallback does."""
    problem = _named(load_problem(PROBLEMS / "infeasible" / "steep_ice.toml"), "fastip")
    with pytest.raises(PlanInfeasible) as err:
        solve(build_nlp(problem))
    assert err.value.status in ("Infeasible_Problem_Detected", "Local_Infeasibility")


def testfraction_to_boundary_keeps_the_given_share_of_each_distance() -> None:
    dist = np.array([1.0, 0.5, 2.0])
    step = np.array([-4.0, 1.0, -1.0])
    alpha = fraction_to_boundary(dist, step, 0.99)
    assert alpha == pytest.approx(0.99 / 4.0)
    assert np.all(dist + alpha * step >= (1 - 0.99) * dist - 1e-15)
    assert fraction_to_boundary(dist, np.abs(step), 0.99) == 1.0
