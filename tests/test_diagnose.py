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
from slipplan.limits import DEFAULT_DIAGNOSE_TIME_S
from slipplan.planner import build_nlp, solve
from slipplan.planner.diagnose import HARD_BLOCKS, SLACK_TOL, diagnose, no_diagnosis
from slipplan.problem import load_problem
from slipplan.terrain import FrictionMap

STEEP_ICE = Path(__file__).resolve().parents[1] / "problems" / "infeasible" / "steep_ice.toml"


def steep_ice(mu: float | None = None):  # type: ignore[no-untyped-def]
    problem = load_problem(STEEP_ICE)
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    # a diagnosis budget that a loaded machine cannot exhaust: these tests judge its answer
    solver = dataclasses.replace(problem.solver, weights=weights, diagnose_time_s=600.0)
    problem = dataclasses.replace(
        problem, model=dataclasses.replace(problem.model, kind="leg_axis"), solver=solver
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


# --- the diagnosis' own time budget and its opt-out -----------------------------------------------


def test_a_spent_budget_starts_no_elastic_solve_and_the_infeasibility_is_still_raised() -> None:
    """A budget shorter than the elastic build: no re-solve runs, the diagnosis says it ran
    out of ``solver.diagnose_time_s``, and the solve still raises PlanInfeasible naming the
    solver's last iterate."""
    problem = steep_ice()
    solver = dataclasses.replace(problem.solver, diagnose_time_s=1e-6)
    nlp = build_nlp(dataclasses.replace(problem, solver=solver))
    found = diagnose(nlp)
    assert found.blocks == () and not found.confirmed
    assert "diagnose_time_s = 1e-06 s" in found.status
    with pytest.raises(PlanInfeasible) as err:
        solve(nlp)
    assert err.value.blocks == () and err.value.block == "dynamics"
    assert "inconclusive" in str(err.value) and "diagnose_time_s" in str(err.value)


def test_the_deadline_stops_an_elastic_solve_at_its_first_iteration() -> None:
    """A deadline already passed stops IPOPT through the iteration callback (one built
    solver serves solves of any budget), reported as the wall-time limit."""
    import time

    from slipplan.planner.diagnose import _Elastic

    nlp = build_nlp(steep_ice())
    elastic = _Elastic(nlp, ["friction_cone", "step_limits"])
    status, _, _ = elastic.solve(nlp, ["friction_cone"], time.perf_counter())
    assert status == "Maximum_WallTime_Exceeded"
    assert elastic.solver.stats()["iter_count"] == 0
    # the same solver, given time, confirms friction alone (as the separate build does)
    status, slack, _ = elastic.solve(nlp, ["friction_cone"], time.perf_counter() + 60.0)
    assert status == "Solve_Succeeded" and slack["friction_cone"] > 0
    assert set(slack) == {"friction_cone"}


def test_the_elastic_build_is_kept_with_its_structure_for_the_next_infeasible_problem() -> None:
    """A second infeasible problem of the same structure (ice of mu 0.2 instead of 0.25 on
    the same slope) is diagnosed with the elastic NLP built for the first, and the answer is
    still the physics' (friction, confirmed alone); another block list builds its own."""
    from slipplan.planner.diagnose import _elastic

    first = build_nlp(steep_ice())
    names = [b for b in first.structure.g.names if b not in HARD_BLOCKS]
    built = _elastic(first, names)
    second = build_nlp(steep_ice(mu=0.2))
    assert second.structure is first.structure  # mu is a number, not structure
    assert _elastic(second, names) is built
    found = diagnose(second, max_time_s=600.0)
    assert _elastic(second, names) is built  # the diagnosis used it, built nothing new
    assert found.blocks == ("friction_cone",) and found.confirmed
    assert _elastic(second, names[:1]) is not built


def test_diagnose_false_in_the_problem_skips_the_diagnosis(tmp_path: Path) -> None:
    text = STEEP_ICE.read_text(encoding="utf-8") + "\n[solver]\ndiagnose = false\n"
    path = tmp_path / "steep_ice.toml"
    path.write_text(text, encoding="utf-8")
    problem = load_problem(path)
    assert problem.solver.diagnose is False
    assert load_problem(STEEP_ICE).solver.diagnose is True
    assert load_problem(STEEP_ICE).solver.diagnose_time_s == DEFAULT_DIAGNOSE_TIME_S == 30.0
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    leg_axis = dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind="leg_axis"),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )
    with pytest.raises(PlanInfeasible) as err:
        solve(build_nlp(leg_axis))
    assert err.value.blocks == () and "elastic" not in str(err.value)


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("diagnose = 1", "solver.diagnose"),
        ("diagnose_time_s = 0", "solver.diagnose_time_s"),
        ("diagnose_time_s = -3.0", "solver.diagnose_time_s"),
    ],
)
def test_bad_diagnosis_settings_are_refused(tmp_path: Path, line: str, key: str) -> None:
    from slipplan.errors import SlipplanError

    path = tmp_path / "p.toml"
    path.write_text(STEEP_ICE.read_text(encoding="utf-8") + f"\n[solver]\n{line}\n")
    with pytest.raises(SlipplanError, match=key.replace(".", r"\.")):
        load_problem(path)


def test_the_elastic_solver_takes_the_planners_cap_on_the_hessian_regularisation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The elastic re-solve is an IPOPT solve of the same KKT structure: the planner's cap on
    the inertia correction (``limits.MAX_HESSIAN_PERTURBATION``, the one constant both use)
    bounds its iterations too, read when the elastic NLP is built (IPOPT refuses an unknown
    option, so the builds below also show casadi passes it on)."""
    import importlib

    from slipplan import limits
    from slipplan.planner.diagnose import _Elastic

    solve_module = importlib.import_module("slipplan.planner.solve")  # not planner's solve()
    planner_cap = solve_module.solver_options("ipopt", 300, 1e-6, False)["ipopt"]
    nlp = build_nlp(steep_ice())
    built = _Elastic(nlp, ["friction_cone"])
    cap = built.options["ipopt"]["max_hessian_perturbation"]
    assert cap == planner_cap["max_hessian_perturbation"] == limits.MAX_HESSIAN_PERTURBATION
    monkeypatch.setattr(limits, "MAX_HESSIAN_PERTURBATION", 123.0)
    assert _Elastic(nlp, ["friction_cone"]).options["ipopt"]["max_hessian_perturbation"] == 123.0
