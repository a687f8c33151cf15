"""Plans under the wrench contact model (NAO's flat soles), checked from their numbers:
momentum balance from plan.json alone, CoPs on the soles, the friction they need, standing
where the point-foot model cannot, and NAO's largest walking step against the planner."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from slipplan.errors import PlanInfeasible, SlipplanError, SolverFailed
from slipplan.planner import plan
from slipplan.planner.max_step import max_walk_step, plan_walk, step_walk
from slipplan.planner.recheck_wrench import check_wrenches
from slipplan.problem import FrictionModel, Goal, Problem, Stance, Steps, Timing, load_problem
from slipplan.robots.nao.params import (
    SOLE_CENTRE_X_M,
    SOLE_CENTRE_Y_OUT_M,
    SOLE_LENGTH_M,
    SOLE_WIDTH_M,
)
from slipplan.terrain import Flat, FrictionMap

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@pytest.fixture(scope="module")
def wet_plan():
    """flat_wet (mu 0.1) planned from rest; plan() returns only re-checked plans."""
    return plan(load_problem(PROBLEMS / "flat_wet.toml"))


@pytest.fixture(scope="module")
def wet_json(wet_plan, tmp_path_factory):
    path = wet_plan.to_json(tmp_path_factory.mktemp("wet") / "plan.json")
    return json.loads(path.read_text(encoding="utf-8"))


def _contact_normals(data: dict, side: str) -> np.ndarray:
    """Per knot the normal of the foothold ``side`` stands on (NaN in the air), from JSON."""
    times = np.asarray(data["times"])
    out = np.full((len(times), 3), np.nan)
    for f in data["footholds"]:
        if f["side"] == side:
            on = (times >= f["t_start"] - 1e-9) & (times <= f["t_end"] + 1e-9)
            out[on] = f["normal"]
    return out


def test_flat_wet_plans_reaches_the_goal_and_needs_little_friction(wet_plan) -> None:
    assert wet_plan.model == "wrench"
    assert wet_plan.goal_reached
    assert len(wet_plan.step_lengths_m()) == 8
    # it needs less friction than the floor has, with the safety factor
    assert wet_plan.required_mu <= 0.1 / wet_plan.problem.model.safety_factor + 1e-6
    assert wet_plan.max_utilisation < 1.0


def test_momentum_balance_from_plan_json_alone(wet_json) -> None:
    """m (a - g) = sum f and sum (p - c) x f + tau n = 0 at every knot, from plan.json."""
    d = wet_json
    mass, gravity = d["robot"]["mass_kg"], d["robot"]["gravity_mps2"]
    com, acc = np.asarray(d["com"]), np.asarray(d["com_acc"])
    total_f = np.zeros_like(com)
    total_m = np.zeros_like(com)
    for side in ("left", "right"):
        f = np.asarray(d["forces"][side])
        cop = np.array([[np.nan] * 3 if r is None else r for r in d["cop"][side]])
        tau = np.asarray(d["yaw_moment"][side])
        normals = _contact_normals(d, side)
        loaded = ~np.isnan(cop[:, 0])
        assert np.all(np.linalg.norm(f[~loaded], axis=1) == 0.0)  # no CoP, no force
        assert np.all(~np.isnan(normals[loaded, 0]))  # a CoP only on a foothold
        total_f += f
        total_m[loaded] += np.cross(cop[loaded] - com[loaded], f[loaded])
        total_m[loaded] += tau[loaded, None] * normals[loaded]
    weight = mass * gravity
    linear = total_f - mass * (acc + np.array([0.0, 0.0, gravity]))
    assert np.max(np.abs(linear)) < 1e-6 * weight
    assert np.max(np.linalg.norm(total_m, axis=1)) < 1e-5 * weight  # 10 um lever arm
    # the COM integrates its accelerations exactly
    t = np.asarray(d["times"])
    dt = np.diff(t)[:, None]
    vel = np.asarray(d["com_vel"])
    assert np.allclose(com[1:], com[:-1] + vel[:-1] * dt + 0.5 * acc[:-1] * dt**2, atol=1e-6)
    # single support really uses the sole: some CoP leaves the sole point by over 5 mm
    offsets = [
        np.linalg.norm(np.asarray(r) - np.asarray(f["position"]))
        for f in d["footholds"]
        for k, r in enumerate(d["cop"][f["side"]])
        if r is not None and f["t_start"] - 1e-9 <= t[k] <= f["t_end"] + 1e-9
    ]
    assert max(offsets) > 0.005


def test_cops_inside_the_sole_less_the_margin(wet_json) -> None:
    """Every loaded CoP lies in NAO's 160 x 88 mm sole rectangle less the margin, in the
    sole frame (flat floor: x forward, y left), from plan.json and NAO's sole dimensions."""
    d = wet_json
    margin = d["cop_margin"]
    assert margin == pytest.approx(0.03)
    t = np.asarray(d["times"])
    x_lo = SOLE_CENTRE_X_M - SOLE_LENGTH_M / 2 + margin
    x_hi = SOLE_CENTRE_X_M + SOLE_LENGTH_M / 2 - margin
    out_hi = SOLE_CENTRE_Y_OUT_M + SOLE_WIDTH_M / 2 - margin  # outwards
    in_hi = SOLE_WIDTH_M / 2 - SOLE_CENTRE_Y_OUT_M - margin  # inwards
    count = 0
    for f in d["footholds"]:
        sign = 1.0 if f["side"] == "left" else -1.0  # outwards is +y for the left foot
        for k, row in enumerate(d["cop"][f["side"]]):
            if row is None or not f["t_start"] - 1e-9 <= t[k] <= f["t_end"] + 1e-9:
                continue
            dx, dy, dz = np.asarray(row) - np.asarray(f["position"])
            assert x_lo - 1e-6 <= dx <= x_hi + 1e-6
            assert -in_hi - 1e-6 <= sign * dy <= out_hi + 1e-6
            assert abs(dz) < 1e-9
            count += 1
    assert count > len(t)  # both feet in double support


def test_recheck_rejects_a_cop_off_the_sole(wet_plan) -> None:
    """The independent re-check fails a plan whose CoP is moved off the sole."""
    problem = wet_plan.problem
    from slipplan.planner.schedule import make_schedule

    sched = make_schedule(8, problem.steps.first_side, problem.timing)
    feet = np.array([f.position_m for f in wet_plan.footholds])
    normals = np.array([f.normal for f in wet_plan.footholds])
    mu = np.array([f.mu for f in wet_plan.footholds])
    args = (problem, sched, wet_plan.times_s, wet_plan.com_m, feet, normals, mu)
    forces, yaws = wet_plan.forces_n, wet_plan.yaw_moment_nm
    required = check_wrenches(*args, forces, dict(wet_plan.cop_m), yaws)
    assert required == pytest.approx(wet_plan.required_mu)
    cops = {s: v.copy() for s, v in wet_plan.cop_m.items()}
    k = int(np.flatnonzero(~np.isnan(cops["left"][:, 0]))[3])
    cops["left"][k, 0] += 0.2
    with pytest.raises(SolverFailed, match=r"cop|moment"):
        check_wrenches(*args, forces, cops, yaws)


def test_required_mu_is_the_largest_tangential_ratio(wet_plan) -> None:
    ratios = []
    for side in ("left", "right"):
        f = wet_plan.forces_n[side]
        for k in np.flatnonzero(~np.isnan(wet_plan.cop_m[side][:, 0])):
            ratios.append(math.hypot(f[k, 0], f[k, 1]) / f[k, 2])  # flat floor: n = z
    assert wet_plan.required_mu == pytest.approx(max(ratios), rel=1e-9)


def as_wrench(problem: Problem) -> Problem:
    """``problem`` under the wrench model (opt-in: NAO's default is still the leg axis)."""
    weights = dataclasses.replace(problem.solver.weights, friction=None)  # the model's own
    return dataclasses.replace(
        problem,
        model=FrictionModel("wrench"),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )


def _standing(kind: str, mu: float) -> Problem:
    """Feet 10 cm apart, one step in place and back to rest, the COM to end where it began."""
    return Problem(
        terrain=Flat(),
        friction=FrictionMap(mu),
        start=Stance(left_m=(0.0, 0.05), right_m=(0.0, -0.05)),
        goal=Goal((0.0, 0.0)),
        steps=Steps(count=1),
        timing=Timing(double_support_s=0.8, double_support_max_s=1.0),
        model=FrictionModel(kind),
        name=f"standing ({kind})",
    )


def test_standing_on_mu_005_wrench_feasible_leg_axis_not() -> None:
    """NAO standing (and stepping in place) with the feet 10 cm apart on mu 0.05: feasible on
    flat soles; under the paper's point-foot model the legs lean 14 deg from the vertical,
    beyond atan(0.05) = 2.9 deg, so no plan exists (the paper's result)."""
    ok = plan(_standing("wrench", 0.05))
    assert ok.required_mu <= 0.05 / 1.05 + 1e-6
    with pytest.raises(PlanInfeasible):
        plan(_standing("leg_axis", 0.05))


@pytest.fixture(scope="module")
def nao_step():
    return max_walk_step(0.3)


def test_max_step_nao_agrees_with_the_planner(nao_step) -> None:
    """A walk of steps just below the answer plans; just above it does not (unless the step
    limit binds, when the answer is that limit)."""
    result = nao_step
    assert result.plan is not None and result.step_m > 0.0
    below, xs = step_walk(0.97 * result.step_m, 0.3)
    assert plan_walk(below, xs).required_mu <= 0.3 / 1.05 + 1e-6
    if result.binding == "step limit":
        assert result.step_m == pytest.approx(below.limits.length_max_m)
        assert result.failed_m is None
    else:
        above, xs = step_walk(result.failed_m, 0.3)
        with pytest.raises(SlipplanError):
            plan_walk(above, xs)


def test_max_step_nao_stops_at_its_time_budget(capsys: pytest.CaptureFixture[str]) -> None:
    """A budget too small for the first solve stops the search before an answer: no plan, the
    step limit as the shortest step not shown to walk, binding "time budget", within the
    budget plus the one NLP build the solver's wall-time limit does not cover; the CLI says so
    and exits 1."""
    from slipplan.cli import main

    result = max_walk_step(0.1, 5.0, time_budget_s=2.5)
    assert not result.complete and result.binding == "time budget"
    assert result.plan is None and result.step_m == 0.0
    assert result.failed_m == pytest.approx(0.08)
    assert 1 <= result.solves <= 2 and result.wall_s < 2.5 + 30.0
    code = main(["max-step", "--robot", "nao", "--mu", "0.1", "--slope-deg", "5",
                 "--time-budget-s", "2.5"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 1 and "stopped by the time budget" in out and "no step walked yet" in out


def test_wrench_and_leg_axis_structures_differ() -> None:
    wood = as_wrench(load_problem(PROBLEMS / "flat_wood.toml"))
    paper = dataclasses.replace(wood, model=dataclasses.replace(wood.model, kind="leg_axis"))
    assert wood.model.kind == "wrench"
    from slipplan.planner import build_nlp

    a, b = build_nlp(wood), build_nlp(paper)
    assert a.structure.x.has("cop") and not b.structure.x.has("cop")
    assert "moment" in a.structure.g.names and "moment" not in b.structure.g.names


SHIPPED = sorted(PROBLEMS.glob("*.toml"))  # the infeasible one is in problems/infeasible/


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_problem_plans_under_the_wrench_model(path: Path) -> None:
    """The wrench model plans every feasible shipped file to its goal, its forces in the
    cones of the true surface and its contact moments balanced about the COM."""
    p = plan(as_wrench(load_problem(path)))
    assert p.model == "wrench" and p.goal_reached
    assert max(p.residuals.values()) < 1e-6
    assert 0.0 < p.required_mu <= max(f.mu for f in p.footholds) / 1.05 + 1e-6
    robot = p.problem.robot
    total = p.forces_n["left"] + p.forces_n["right"]
    gravity = np.array([0.0, 0.0, robot.gravity_mps2])
    assert np.allclose(total / robot.mass_kg, p.com_acc_mps2 + gravity, atol=1e-6)
    for f in p.footholds:
        on = (p.times_s >= f.t_start_s - 1e-9) & (p.times_s <= f.t_end_s + 1e-9)
        force = p.forces_n[f.side][on]
        n = np.asarray(f.normal)
        f_n = force @ n
        f_t = np.linalg.norm(force - f_n[:, None] * n, axis=1)
        loaded = f_n > 1e-6
        assert np.all(f_t[loaded] < f.mu * f_n[loaded])


def test_infeasible_steep_ice_is_still_refused() -> None:
    with pytest.raises(PlanInfeasible, match="friction_cone"):
        plan(load_problem(PROBLEMS / "infeasible" / "steep_ice.toml"))
