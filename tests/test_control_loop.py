"""The receding-horizon control loop (examples/control_loop.py): every cycle re-plans from the
measured (perturbed) state at a touch-down, starts exactly there, obeys the physics, and the
time-shifted warm start takes fewer iterations than a cold solve of the same problem (after
the first re-plan)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from plan_checks import assert_dynamics_and_newton

from slipplan.problem import load_problem

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "control_loop.py"


def load_example() -> ModuleType:
    spec = importlib.util.spec_from_file_location("example_control_loop", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def loop():  # type: ignore[no-untyped-def]
    module = load_example()
    return module, module.run_loop(load_problem(module.DEFAULT_PROBLEM), 3)


def test_every_cycle_starts_at_the_measured_state_and_obeys_the_physics(loop) -> None:
    _, records = loop
    assert [r["cycle"] for r in records] == [1, 2, 3]
    for r in records:
        problem, p = r["problem"], r["plan"]
        start = problem.start
        assert np.allclose(p.com_m[0], start.com_m, atol=1e-8)
        assert np.allclose(p.com_vel_mps[0], start.com_vel_mps, atol=1e-8)
        assert np.linalg.norm(start.com_vel_mps) > 0.05  # re-planned while walking
        assert np.allclose(p.footholds[0].position_m[:2], start.left_m)
        assert np.allclose(p.footholds[1].position_m[:2], start.right_m)
        assert p.footholds[2].side == problem.steps.first_side
        assert_dynamics_and_newton(p)  # recomputed from the plan's numbers
        # every loaded contact inside the cone of the true surface (mu from the problem)
        mu = problem.friction.default_mu
        for side in ("left", "right"):
            f = p.forces_n[side]
            loaded = np.linalg.norm(f, axis=1) > 1e-6
            assert np.all(np.hypot(f[loaded, 0], f[loaded, 1]) < mu * f[loaded, 2])
        assert r["max_utilisation"] < 1.0
        assert p.goal_error_m < problem.goal.tolerance_m  # the same goal, still reached


def test_the_shifted_warm_start_takes_fewer_iterations_than_a_cold_solve(loop) -> None:
    """Fewer iterations than the cold solve of the same problem in every cycle after the first
    and over the loop; a cold solve that ran out of its generous wall-time budget lost to the
    warm start too, but one that proved the problem infeasible would contradict the plan. The
    first re-plan (warm-started from the whole walk's plan, shifted) may lose: under NAO's wrench
    default on flat_wood it took 39 iterations against the cold solve's 29 (then 13 against 35
    and 16 against 36)."""
    _, records = loop
    warm = cold = 0
    for r in records:
        if r["cold_iterations"] < 0:
            assert "Maximum_WallTime_Exceeded" in r["cold_error"], r["cold_error"]
            assert "infeasible" not in r["cold_error"].lower()
            continue
        warm, cold = warm + r["iterations"], cold + r["cold_iterations"]
        if r["cycle"] > 1:
            assert r["iterations"] < r["cold_iterations"]
    assert warm < cold


def test_the_horizon_shrinks_over_the_whole_walk_and_a_refused_replan_is_never_used() -> None:
    module = load_example()
    problem = load_problem(module.DEFAULT_PROBLEM)
    records = module.run_loop(problem, None, cold=False)
    solved = [r for r in records if r["plan"] is not None]
    assert len(solved) >= 4
    expected = problem.steps.count - module.walked_steps(0)
    for r in solved:
        # each re-plan takes the steps that remain, and still reaches the goal with them
        assert r["steps"] == expected == r["problem"].steps.count
        assert len(r["plan"].footholds) == 2 + expected
        assert r["plan"].goal_error_m < problem.goal.tolerance_m
        assert r["plan"].max_utilisation < 1.0
        expected -= 1
    refused = [r for r in records if r["plan"] is None]
    # a refusal (the solver's reason) can only end the loop; it never yields a plan
    assert len(refused) <= 1 and (not refused or records[-1] is refused[0])
    for r in refused:
        assert "infeasible" in r["refused"] or "solver failed" in r["refused"]


def test_main_runs_headless_and_prints_each_cycle(capsys: pytest.CaptureFixture[str]) -> None:
    assert load_example().main(["--cycles", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("cycle") and lines[1].split()[0] == "1"
    assert lines[-1].startswith("time per cycle: median")
