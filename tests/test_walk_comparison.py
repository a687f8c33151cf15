"""The placo walk-generator comparison (examples/placo_walk_comparison.py) on a short walk."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "placo_walk_comparison.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("placo_walk_comparison", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def rows(example):
    return example.compare(["4cm", "8cm-fast"], [0.9, 0.5, 0.25, 0.1], n_steps=3)


def test_utilisation_scales_as_one_over_mu(rows):
    # The same joint angles give the same force ratio; utilisation = ratio / mu exactly.
    for walk in ("4cm", "8cm-fast"):
        mine = [r for r in rows if r.walk == walk]
        ratio = [r.worst_utilisation * r.mu for r in mine]
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
        assert len({r.stance_samples for r in mine}) == 1


def test_slip_grows_as_friction_drops_and_ice_defeats_placo(rows):
    for walk in ("4cm", "8cm-fast"):
        mine = sorted((r for r in rows if r.walk == walk), key=lambda r: -r.mu)
        shares = [r.slip_share for r in mine]
        assert np.all(np.diff(shares) >= 0)
        assert all(r.over_cone_share <= r.slip_share for r in mine)
        carpet, ice = mine[0], mine[-1]
        assert carpet.over_cone_share == 0.0 and carpet.worst_utilisation < 1.0
        assert carpet.slip_share == 0.0
        # placo's fast walk is no leg-axis motion at 8.7 % of its loaded samples (more than
        # the 5 % a verdict allows): the paper's model gives it no verdict rather than
        # "verified"; the slow one (4.5 %) is verified
        assert carpet.verified == (walk == "4cm")
        assert ice.over_cone_share > 0.5 and not ice.verified


def test_main_prints_one_row_per_walk_and_mu(example, capsys):
    assert example.main(["--walks", "4cm", "--mu", "0.5", "0.1", "--steps", "2"]) == 0
    out = capsys.readouterr().out
    table = [line for line in out.splitlines() if line.startswith("| 4cm")]
    assert len(table) == 2 and "| 0.5 |" in table[0] and "| 0.1 |" in table[1]


@pytest.fixture(scope="module")
def plan_rows(example):
    return example.plan_rows([0.5, 0.25, 0.1])


def test_slipplans_own_plans_never_slip_where_it_returns_a_plan(plan_rows):
    returned = [r for r in plan_rows if r.stance_samples > 0]
    assert {r.mu for r in returned} >= {0.5, 0.25}
    for r in returned:
        # From the joint angles alone (forward kinematics + the paper's classifier), on the
        # same floor: no stance sample slips or leaves the cone.
        assert r.verified and r.slip_share == 0.0 and r.over_cone_share == 0.0
        assert r.worst_utilisation < 1.0
        # The planner's own margin is what the joints realise.
        assert r.worst_utilisation == pytest.approx(r.planned_utilisation, abs=0.05)
        assert r.longest_step_m <= 0.08 + 1e-6  # NAO's step limit in the planner
    # Less friction, the planner uses more of it (the same walk would not be safe on less).
    by_mu = sorted(returned, key=lambda r: r.mu)
    assert by_mu[0].worst_utilisation > by_mu[-1].worst_utilisation


def test_planner_refuses_floors_where_nao_cannot_even_stand_at_the_start(example, plan_rows):
    """Closed form: standing with the feet 2 b apart, each leg axis (sole -> COM) leans by
    arctan(b / h) from the normal, so the start stance sticks only if mu > b / h. The highest
    COM NAO can hold there (legs vertical below the hips, at their longest) bounds h."""
    from slipplan.problem import load_problem

    problem = load_problem(example.PLAN_PROBLEM)
    robot = problem.robot
    b = 0.5 * abs(problem.start.left_m[1] - problem.start.right_m[1])
    h_max = robot.ankle_height_m + robot.leg_max_m - robot.hip_offset_m[2]
    needed = b / h_max
    assert 0.15 < needed < 0.25  # feet 10 cm apart, COM at most 0.27 m above the soles
    assert any(r.mu < needed for r in plan_rows)
    for r in plan_rows:
        if r.mu < needed:
            assert r.outcome == "PlanInfeasible" and "friction_cone" in r.reason
            assert r.stance_samples == 0
