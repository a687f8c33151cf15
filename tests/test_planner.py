"""The CasADi planner: every shipped problem solves and its Plan obeys the physics, recomputed
here from the plan's numbers and the problem (not from the NLP's own constraints)."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from pathlib import Path

import casadi
import numpy as np
import pytest
from plan_checks import assert_dynamics_and_newton, contacts

from slipplan.errors import ParameterError, PlanInfeasible, SolverFailed
from slipplan.planner import build_nlp, physics, plan, precheck, solve
from slipplan.planner.recheck import assemble_plan
from slipplan.planner.result import Plan
from slipplan.problem import SIDES, Stance, load_problem
from slipplan.terrain import FrictionMap

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FEASIBLE = sorted(PROBLEMS.glob("*.toml"))  # the infeasible one is in problems/infeasible/
#: The files these tests plan with the paper's leg-axis model (NAO's default is the wrench
#: model, tested in test_wrench_plans.py): flat_wet (mu 0.1) is infeasible under it.
LEG_AXIS_FEASIBLE = [p for p in FEASIBLE if p.stem != "flat_wet"]


def load_leg_axis(path):  # type: ignore[no-untyped-def]
    """A shipped problem under the paper's leg-axis model (its default objective)."""
    problem = load_problem(path)
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    return dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind="leg_axis"),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )


#: Every constraint block the planner may add (the README's list).
BLOCKS = (
    "dynamics",
    "boundary",
    "leg_roll",
    "leg_length",
    "unilateral",
    "friction_cone",
    "required_mu",
    "moment",
    "step_limits",
    "terrain_contact",
    "foothold_regions",
    "final_stance",
)


@pytest.fixture(scope="module")
def plans() -> dict[str, Plan]:
    """Every feasible shipped problem, solved once."""
    return {p.stem: plan(load_leg_axis(p)) for p in LEG_AXIS_FEASIBLE}


@pytest.mark.parametrize("path", LEG_AXIS_FEASIBLE, ids=lambda p: p.stem)
def test_every_feasible_problem_solves_with_small_residuals(path: Path, plans) -> None:
    p = plans[path.stem]
    assert p.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert set(p.residuals) <= {*BLOCKS, "bounds"}
    assert list(p.residuals)[:2] == ["dynamics", "boundary"]  # in the order they were added
    assert {"dynamics", "friction_cone", "leg_length", "boundary"} <= set(p.residuals)
    assert max(p.residuals.values()) < 1e-6
    assert p.timings["build_s"] > 0 and p.timings["solve_s"] > 0


@pytest.mark.parametrize("path", LEG_AXIS_FEASIBLE, ids=lambda p: p.stem)
def test_footholds_lie_on_the_terrain_in_its_regions(path: Path, plans) -> None:
    p = plans[path.stem]
    terrain = p.problem.terrain
    feet = np.array([f.position_m for f in p.footholds])
    assert np.allclose(terrain.height(feet[:, 0], feet[:, 1]), feet[:, 2], atol=1e-7)
    inside = np.zeros(len(feet), dtype=bool)
    for box in terrain.foothold_regions():
        inside |= box.contains(feet[:, 0], feet[:, 1])
    assert inside.all()
    normals = np.array([f.normal for f in p.footholds])
    assert np.allclose(normals, terrain.normal(feet[:, 0], feet[:, 1]))
    # sides alternate after the start stance and every step lands after the previous one
    sides = [f.side for f in p.footholds[2:]]
    assert all(a != b for a, b in itertools.pairwise(sides))
    starts = [f.t_start_s for f in p.footholds[2:]]
    assert starts == sorted(starts)


@pytest.mark.parametrize("path", LEG_AXIS_FEASIBLE, ids=lambda p: p.stem)
def test_forces_stick_in_the_cone_of_the_surface_under_each_foot(path: Path, plans) -> None:
    p = plans[path.stem]
    friction, terrain = p.problem.friction, p.problem.terrain
    in_contact = {side: np.zeros(len(p.times_s), dtype=bool) for side in SIDES}
    for side, knots, f in contacts(p):
        in_contact[side][knots] = True
        mu = float(friction.mu(f.position_m[0], f.position_m[1]))  # recomputed, not f.mu
        n = terrain.normal(f.position_m[0], f.position_m[1])
        force = p.forces_n[side][knots]
        f_n = force @ n
        f_t = np.linalg.norm(force - f_n[:, None] * n, axis=1)
        loaded = np.linalg.norm(force, axis=1) > 1e-6
        assert np.all(f_n[loaded] > 0)
        assert np.all(f_t[loaded] < mu * f_n[loaded])  # strict: the cone's edge is slip
        # leg-axis model: the force points along foot -> COM
        leg = p.com_m[knots] - np.asarray(f.position_m)
        assert np.allclose(np.cross(leg, force), 0.0, atol=1e-6)
        # leg-axis stick condition is geometric: the leg is inside the friction angle
        angle = np.arccos(leg @ n / np.linalg.norm(leg, axis=1))
        assert np.all(angle < math.atan(mu))
    for side in SIDES:
        assert np.all(p.forces_n[side][~in_contact[side]] == 0.0)


@pytest.mark.parametrize("path", LEG_AXIS_FEASIBLE, ids=lambda p: p.stem)
def test_dynamics_and_newton_recomputed_from_the_plan(path: Path, plans) -> None:
    p = plans[path.stem]
    assert_dynamics_and_newton(p)
    v, a = p.com_vel_mps, p.com_acc_mps2
    # starts and ends at rest; the start COM is the problem's
    assert np.allclose(v[0], 0.0, atol=1e-7) and np.allclose(v[-1], 0.0, atol=1e-7)
    assert np.allclose(a[-1], 0.0, atol=1e-6)


@pytest.mark.parametrize("path", LEG_AXIS_FEASIBLE, ids=lambda p: p.stem)
def test_leg_lengths_stay_in_range(path: Path, plans) -> None:
    p = plans[path.stem]
    robot = p.problem.robot
    offsets = dict(zip(SIDES, robot.hip_offsets(), strict=True))
    for side, knots, f in contacts(p):
        # hip = COM + hip offset; ankle = foothold + ankle height along the terrain normal
        normal = p.problem.terrain.normal(f.position_m[0], f.position_m[1])
        ankle = np.asarray(f.position_m) + robot.ankle_height_m * normal
        hip = p.com_m[knots] + offsets[side]
        length = np.linalg.norm(hip - ankle, axis=1)
        assert np.all(length >= robot.leg_min_m - 1e-7)
        assert np.all(length <= robot.leg_max_m + 1e-7)
        if robot.leg_roll_max_rad is not None:  # sideways tilt of the stance leg
            tilt = np.abs(hip[:, 1] - ankle[1]) / (hip[:, 2] - ankle[2])
            assert np.all(tilt <= math.tan(robot.leg_roll_max_rad) + 1e-6)


def test_lower_mu_gives_shorter_steps_and_a_higher_com(plans) -> None:
    """The paper's conclusion, emerging from the plans: same goal and step count."""
    carpet, wood, ice = plans["flat_carpet"], plans["flat_wood"], plans["flat_ice"]
    assert ice.step_lengths_m().max() < 0.9 * carpet.step_lengths_m().max()
    # 254.0 against 252.6 mm (the walks end side by side: both stand still at the nominal
    # height through the in-place first and last steps, which dilutes the mean)
    assert ice.com_m[:, 2].mean() > carpet.com_m[:, 2].mean() + 0.001
    assert ice.step_lengths_m().max() <= wood.step_lengths_m().max() + 1e-9
    # the goal (0.4 m) is out of reach on ice in eight safe steps, reached on carpet; each
    # plan says so itself
    assert np.linalg.norm(carpet.com_m[-1, :2] - carpet.problem.goal.position_m) < 0.01
    assert np.linalg.norm(ice.com_m[-1, :2] - ice.problem.goal.position_m) > 0.05
    assert carpet.goal_reached and not ice.goal_reached
    assert ice.goal_error_m == pytest.approx(
        np.linalg.norm(ice.com_m[-1, :2] - ice.problem.goal.position_m)
    )


def test_double_support_foot_spread_obeys_the_closed_form_bound(plans) -> None:
    """Both sole -> COM lines within the friction angle and at most L long: the feet are at
    most 2 L sin(atan(mu)) apart horizontally (two-leg geometry, eq. 15). The sole -> COM
    distance is at most leg_max + |hip offset| + ankle height (triangle inequality)."""
    for name in ("flat_carpet", "flat_wood", "flat_ice"):
        p = plans[name]
        mu = p.problem.friction.default_mu
        robot = p.problem.robot
        reach = robot.leg_max_m + np.linalg.norm(robot.hip_offset_m) + robot.ankle_height_m
        bound = 2 * reach * mu / math.sqrt(1 + mu**2)
        current = {f.side: f for f in p.footholds[:2]}
        for f in p.footholds[2:]:
            current[f.side] = f
            d = np.subtract(current["left"].position_m, current["right"].position_m)
            assert np.hypot(d[0], d[1]) < bound


def test_ice_patch_shortens_the_steps_on_the_ice(plans) -> None:
    p = plans["mixed_ice_patch"]
    ice = [f for f in p.footholds if f.mu == 0.25]
    assert ice, "some footholds are on the ice"
    lengths = p.step_lengths_m()
    on_ice = np.array([f.mu == 0.25 for f in p.footholds[2:]])
    assert lengths[on_ice].max() < lengths[~on_ice].max()


def test_infeasible_problem_is_reported_with_its_reason() -> None:
    problem = load_leg_axis(PROBLEMS / "infeasible" / "steep_ice.toml")
    with pytest.raises(PlanInfeasible) as err:
        plan(problem)
    assert err.value.status == "precheck" and err.value.block == "friction_cone"
    assert "20.0 deg" in str(err.value) and "friction angle" in str(err.value)
    with pytest.raises(PlanInfeasible):
        precheck(problem)


def test_unreachable_start_is_an_error_naming_a_block_never_a_plan() -> None:
    base = load_leg_axis(PROBLEMS / "flat_wood.toml")
    problem = dataclasses.replace(
        base,
        start=dataclasses.replace(base.start, com_m=(0.0, 0.0, 0.5)),  # above the longest leg
        solver=dataclasses.replace(base.solver, max_iter=40),
    )
    with pytest.raises((PlanInfeasible, SolverFailed)) as err:
        plan(problem)
    assert err.value.block in BLOCKS


def test_wall_time_limit_fails_the_solve_and_a_loose_one_changes_nothing(plans) -> None:
    base = load_leg_axis(PROBLEMS / "flat_wood.toml")
    tight = dataclasses.replace(base, solver=dataclasses.replace(base.solver, max_time_s=1e-4))
    with pytest.raises(SolverFailed) as err:
        plan(tight)
    assert err.value.status == "Maximum_WallTime_Exceeded"
    loose = dataclasses.replace(base, solver=dataclasses.replace(base.solver, max_time_s=600.0))
    reference = plans["flat_wood"]
    result = plan(loose)
    assert result.iterations == reference.iterations
    assert np.array_equal(result.com_m, reference.com_m)


def test_recheck_refuses_a_solution_that_slips_on_the_true_surface(plans) -> None:
    """A carpet solution re-checked against ice is caught by the classifier."""
    carpet = plans["flat_carpet"]
    nlp = build_nlp(carpet.problem)
    icy = dataclasses.replace(carpet.problem, friction=FrictionMap(0.25))
    fake = dataclasses.replace(nlp, problem=icy, foothold_mu=np.full_like(nlp.foothold_mu, 0.25))
    with pytest.raises(SolverFailed) as err:
        assemble_plan(
            fake,
            carpet.solver_state,
            status="x",
            iterations=0,
            timings={"build_s": 0.0, "solve_s": 0.0},
            residuals={},
            objective=0.0,
        )
    assert err.value.block == "friction_cone" and "slips" in str(err.value)


def test_warm_start_converges_in_fewer_iterations(plans) -> None:
    base = plans["flat_wood"]
    gx, gy = base.problem.goal.position_m
    moved = dataclasses.replace(
        base.problem, goal=dataclasses.replace(base.problem.goal, position_m=(gx + 0.02, gy))
    )
    cold = plan(moved)
    warm = plan(moved, warm_start=base)
    assert warm.iterations < cold.iterations
    assert np.allclose(warm.com_m, cold.com_m, atol=2e-3)
    with pytest.raises(ParameterError, match="warm_start"):
        solve(build_nlp(moved, 3), warm_start=base)


def test_cone_model_forces_stick_with_zero_moment_about_the_com() -> None:
    base = load_leg_axis(PROBLEMS / "flat_wood.toml")
    problem = dataclasses.replace(base, model=dataclasses.replace(base.model, kind="cone"))
    p = plan(problem)
    moment = np.zeros((len(p.times_s), 3))
    for side, knots, f in contacts(p):
        force = p.forces_n[side][knots]
        f_t = np.linalg.norm(force[:, :2], axis=1)
        assert np.all(f_t < 0.5 * force[:, 2] + 1e-12)
        moment[knots] += np.cross(np.asarray(f.position_m) - p.com_m[knots], force)
    assert np.allclose(moment, 0.0, atol=1e-4)  # N m: the solver tolerance on u = f / (m g)


def test_maximise_margin_lowers_the_worst_utilisation(plans) -> None:
    base = plans["flat_wood"]
    problem = dataclasses.replace(
        base.problem, solver=dataclasses.replace(base.problem.solver, maximise_margin=True)
    )
    assert plan(problem).max_utilisation < base.max_utilisation - 0.1


def test_max_step_count_uses_the_fewest_steps_that_reach_the_goal() -> None:
    base = load_leg_axis(PROBLEMS / "flat_wood.toml")
    problem = dataclasses.replace(
        base,
        goal=dataclasses.replace(base.goal, position_m=(0.3, 0.0)),
        steps=dataclasses.replace(base.steps, count=None, max_count=8),
    )
    p = plan(problem)
    n = len(p.footholds) - 2
    assert n <= 8
    assert np.linalg.norm(p.com_m[-1, :2] - (0.3, 0.0)) <= problem.goal.tolerance_m
    fewer = dataclasses.replace(problem, steps=dataclasses.replace(base.steps, count=n - 1))
    assert np.linalg.norm(plan(fewer).com_m[-1, :2] - (0.3, 0.0)) > problem.goal.tolerance_m


def test_sample_is_exact_between_knots_and_its_velocity_is_the_derivative(plans) -> None:
    p = plans["flat_carpet"]
    s = p.sample(p.times_s)
    assert np.allclose(s.com_m, p.com_m, atol=1e-8)  # the dynamics rows hold to ~1e-10 m
    t = np.linspace(0.0, p.duration_s, 777)
    h = 1e-6
    mid = np.clip(t, h, p.duration_s - h)
    # away from the knots, where the piecewise-constant acceleration jumps
    away = np.abs(mid[:, None] - p.times_s[None, :]).min(axis=1) > 10 * h
    fd = (p.sample(mid + h).com_m - p.sample(mid - h).com_m) / (2 * h)
    assert away.sum() > 700
    assert np.allclose(fd[away], p.sample(mid[away]).com_vel_mps, atol=1e-6)
    assert s.contact["left"][0] and s.contact["right"][0]


def test_json_round_trip(plans, tmp_path: Path) -> None:
    p = plans["mixed_ice_patch"]
    back = Plan.from_json(p.to_json(tmp_path / "plan.json"))
    for field in ("times_s", "com_m", "com_vel_mps", "com_acc_mps2"):
        assert np.array_equal(getattr(back, field), getattr(p, field))
    assert back.footholds == p.footholds
    for side in SIDES:
        assert np.array_equal(back.forces_n[side], p.forces_n[side])
        assert np.array_equal(back.utilisation[side], p.utilisation[side], equal_nan=True)
    assert (back.status, back.iterations, back.residuals) == (p.status, p.iterations, p.residuals)
    assert back.problem is not None and back.problem.name == p.problem.name


def test_a_problem_file_that_no_longer_gives_the_footholds_is_not_the_plans_problem(
    plans, tmp_path: Path
) -> None:
    """A sweep job (batch, atlas) plans its base file with another mu or slope, and a file can
    be edited afterwards: plan.json's problem_file then must not stand for the plan's floor
    (``simulate`` would replay the walk on the wrong one)."""
    p = plans["mixed_ice_patch"]
    data = json.loads(p.to_json(tmp_path / "plan.json").read_text())
    source = Path(data["problem_file"])
    assert Plan.from_json(tmp_path / "plan.json").problem is not None
    text = source.read_text()
    assert "mu = 0.9\n" in text and "mu = 0.25\n" in text
    for name, edited in (
        ("carpet.toml", text.replace("mu = 0.9\n", "mu = 0.8\n")),  # the floor's mu edited
        ("ice.toml", text.replace("mu = 0.25\n", "mu = 0.3\n")),  # the patch's mu swept
    ):
        (tmp_path / name).write_text(edited)
        data["problem_file"] = str(tmp_path / name)
        (tmp_path / "plan.json").write_text(json.dumps(data))
        assert Plan.from_json(tmp_path / "plan.json").problem is None, name


def test_structure_is_cached_and_blocks_partition_the_constraints() -> None:
    problem = load_leg_axis(PROBLEMS / "flat_wood.toml")
    first = build_nlp(problem, 5)
    again = build_nlp(dataclasses.replace(problem, friction=FrictionMap(0.3)), 5)
    assert again.cached and again.structure is first.structure
    rows = np.concatenate(list(first.structure.g.block_indices().values()))
    assert np.array_equal(np.sort(rows), np.arange(first.structure.g.size))
    assert np.all(again.p[first.structure.p.indices("mu")] == 0.3)


def test_physics_functions_match_closed_forms() -> None:
    c, v, a, dt = (
        np.array([0.1, 0.2, 0.3]),
        np.array([1.0, -0.5, 0.2]),
        np.array([0.0, 2.0, -9.8]),
        0.03,
    )
    c1, v1 = physics.dynamics_step()(c, v, a, dt)
    assert np.allclose(np.asarray(c1).ravel(), c + v * dt + 0.5 * a * dt**2)
    assert np.allclose(np.asarray(v1).ravel(), v + a * dt)
    # the leg-axis cone is >= 0 exactly when the leg is within atan(mu) of the normal
    n = np.array([0.0, 0.0, 1.0])
    for angle in np.radians([5.0, 20.0, 26.0, 27.0, 40.0]):
        com = np.array([np.sin(angle), 0.0, np.cos(angle)]) * 0.2
        along, cone = physics.cone_leg_axis()(com, np.zeros(3), n, 0.5, 0.2)
        assert (float(cone) >= 0) == (angle <= math.atan(0.5))
        assert float(along) == pytest.approx(math.cos(angle))
    # gradient of the squared cone is finite at zero tangential force (the plain norm's is not)
    f = casadi.SX.sym("f", 3)
    _, cone = physics.cone_force()(f, n, 0.5)
    grad = casadi.Function("g", [f], [casadi.gradient(cone, f)])(np.array([0.0, 0.0, 1.0]))
    assert np.all(np.isfinite(np.asarray(grad)))


def test_free_timing_keeps_each_phase_within_its_bounds(plans) -> None:
    base = plans["flat_wood"]
    timing = dataclasses.replace(base.problem.timing, free=True)
    problem = dataclasses.replace(base.problem, timing=timing)
    p = plan(problem)
    sched = build_nlp(problem).schedule
    dt = np.diff(p.times_s)
    bounds = {
        "ss": (timing.single_support_min_s, timing.single_support_max_s),
        "ds": (timing.double_support_min_s, timing.double_support_max_s),
    }
    start = 0
    for kind, count in zip(sched.phase_kinds, sched.phase_knots, strict=True):
        phase = dt[start : start + count]
        assert np.allclose(phase, phase[0])  # equal knots inside a phase
        lo, hi = bounds[kind]
        assert lo - 1e-9 <= phase.sum() <= hi + 1e-9
        start += count
    assert not np.allclose(dt, np.diff(base.times_s))  # the durations did move


def assert_plan_physics(p: Plan) -> None:
    """Dynamics integrated exactly, Newton's law, and every contact force inside the cone of
    the true surface under its foot, along foot -> COM (recomputed from the plan's numbers)."""
    assert_dynamics_and_newton(p)
    for side, knots, f in contacts(p):
        knots = knots[knots < len(p.times_s) - 1]  # the force of interval [t_k, t_k+1]
        mu = float(p.problem.friction.mu(f.position_m[0], f.position_m[1]))
        n = p.problem.terrain.normal(f.position_m[0], f.position_m[1])
        force = p.forces_n[side][knots]
        f_n = force @ n
        f_t = np.linalg.norm(force - f_n[:, None] * n, axis=1)
        loaded = np.linalg.norm(force, axis=1) > 1e-6
        assert np.all(f_t[loaded] < mu * f_n[loaded])
        leg = p.com_m[knots] - np.asarray(f.position_m)
        assert np.allclose(np.cross(leg, force), 0.0, atol=1e-6)


def measured_start(p: Plan, t_s: float) -> Stance:
    """The start stance of a re-plan from plan ``p``'s state at ``t_s`` (both feet down)."""
    s = p.sample(t_s)
    feet = {f.side: f.position_m for f in p.footholds if f.t_start_s <= t_s <= f.t_end_s}
    assert set(feet) == set(SIDES), "both feet on the ground at the re-plan time"
    return dataclasses.replace(
        p.problem.start,
        left_m=tuple(feet["left"][:2]),
        right_m=tuple(feet["right"][:2]),
        com_m=tuple(s.com_m),
        com_vel_mps=tuple(s.com_vel_mps),
    )


def test_a_plan_from_a_moving_measured_state_starts_there_and_obeys_the_physics(plans) -> None:
    """Re-planning mid-walk (double support after the second step, the COM moving forward at
    about 0.15 m/s): the plan starts at the measured COM, velocity and feet, re-uses the
    cached solver (same structure), and its physics re-check holds."""
    base = plans["flat_wood"]
    start = measured_start(base, 1.9)
    assert start.com_vel_mps[0] > 0.1
    problem = dataclasses.replace(base.problem, start=start)
    assert build_nlp(problem).cached  # the velocity is a parameter: no rebuild
    p = plan(problem)
    assert np.allclose(p.com_vel_mps[0], start.com_vel_mps, atol=1e-9)
    assert np.allclose(p.com_m[0], start.com_m, atol=1e-9)
    assert np.allclose(p.footholds[0].position_m[:2], start.left_m)
    assert np.allclose(p.footholds[1].position_m[:2], start.right_m)
    assert_plan_physics(p)
    assert np.allclose(p.com_vel_mps[-1], 0.0, atol=1e-6)  # it still ends at rest
    # a start faster than NAO's COM speed limit is refused before any solve
    fast = dataclasses.replace(start, com_vel_mps=(0.9, 0.0, 0.0))
    with pytest.raises(PlanInfeasible, match="velocity") as err:
        plan(dataclasses.replace(problem, start=fast))
    assert err.value.block == "boundary"


@pytest.mark.parametrize("name", ["flat_wood", "slope_up_10deg", "stairs_2cm"])
def test_acceleration_is_the_in_contact_forces_over_the_mass_at_every_time(plans, name) -> None:
    """Closed form from the plan's own data, on a dense grid and just after every lift-off
    and before every touch-down: a foot that ``sample`` reports lifted carries no force, and
    ``a(t) = sum of the in-contact forces of the interval holding t / m - g``."""
    p = plans[name]
    robot = p.problem.robot
    edges = [t for f in p.footholds for t in (f.t_end_s + 1e-4, f.t_start_s - 1e-4)]
    t = np.concatenate([np.linspace(0.0, p.duration_s, 2001), edges])
    t = t[(t >= 0) & (t <= p.duration_s)]
    s = p.sample(t)
    k = np.clip(np.searchsorted(p.times_s, t, side="right") - 1, 0, len(p.times_s) - 2)
    total = np.zeros((t.size, 3))
    for side in SIDES:
        force = p.forces_n[side][k]  # the force of the interval holding t
        assert np.array_equal(s.forces_n[side], force)
        lifted = ~s.contact[side]
        assert lifted.any()  # every foot swings at least once in these plans
        assert np.all(force[lifted] == 0.0)
        total += np.where(s.contact[side][:, None], force, 0.0)
    gravity = np.array([0.0, 0.0, robot.gravity_mps2])
    assert np.allclose(s.com_acc_mps2, total / robot.mass_kg - gravity, atol=1e-6)
    # the swing foot lifts off at the end of the last interval it pushes in, i.e. when the
    # single support starts: the swing lasts exactly the single-support time
    timing = p.problem.timing
    for side in SIDES:
        spans = sorted((f.t_start_s, f.t_end_s) for f in p.footholds if f.side == side)
        for (_, lift), (land, _) in itertools.pairwise(spans):
            assert land - lift == pytest.approx(timing.single_support_s)


def _back_bound_gaps(p: Plan) -> np.ndarray:
    """For each planned step on a tread with a back edge: how far its sole point is ahead of the
    back of that tread's foothold region (the edge plus the edge margin), m."""
    regions = p.problem.terrain.foothold_regions()
    gaps = []
    for f in p.footholds[2:]:
        box = next(b for b in regions if b.contains(f.position_m[0], f.position_m[1]))
        if math.isfinite(box.x_min_m):
            gaps.append(f.position_m[0] - box.x_min_m)
    return np.asarray(gaps)


def test_heel_overhang_lets_footholds_closer_to_a_back_edge_by_at_most_that_much(plans) -> None:
    """stairs_2cm lets the heel reach ``heel_overhang_m`` behind a tread's foothold region:
    its crossings land that much closer to the back edge than the whole foot would allow, and
    never closer; the same problem with no overhang keeps the whole heel on the tread. The
    toe never overhangs the front edge (the riser up)."""
    p = plans["stairs_2cm"]
    heel, toe = p.problem.robot.foot_extent_m
    overhang = p.problem.limits.heel_overhang_m
    assert 0.0 < overhang <= heel
    gaps = _back_bound_gaps(p)
    assert gaps.size >= 4
    assert gaps.min() >= heel - overhang - 1e-9
    assert gaps.min() < heel - 0.5 * overhang  # the crossings use the overhang
    edges = np.asarray(p.problem.terrain.edges_x_m)
    margin = p.problem.terrain.edge_margin_m
    for f in p.footholds:
        ahead = edges[edges > f.position_m[0]]
        if ahead.size:
            assert f.position_m[0] + toe <= ahead[0] - margin + 1e-9
    # with the whole foot on the tread a crossing is longer: allow 20 cm steps
    limits = dataclasses.replace(p.problem.limits, heel_overhang_m=0.0, length_max_m=0.2)
    whole_gaps = _back_bound_gaps(plan(dataclasses.replace(p.problem, limits=limits)))
    assert whole_gaps.min() >= heel - 1e-9
    # both crossings press against their bound: the overhang moved it by exactly its length
    assert whole_gaps.min() == pytest.approx(heel, abs=1e-5)
    assert gaps.min() == pytest.approx(heel - overhang, abs=1e-5)


def test_heel_overhang_never_reaches_into_a_riser_going_down() -> None:
    """Down the same stairs the terrain behind each tread is higher: the overhang is refused
    there and every tread's bound keeps the whole heel on it, from the terrain's own edges."""
    from slipplan.planner.guess import initial_guess
    from slipplan.problem import StepLimits, Steps, Timing
    from slipplan.terrain import Steps as StepsTerrain

    edges, margin = (0.12, 0.36), 0.01
    bounds = {}
    for name, heights in (("up", (0.0, 0.02, 0.04)), ("down", (0.04, 0.02, 0.0))):
        problem = dataclasses.replace(
            load_leg_axis(PROBLEMS / "flat_wood.toml"),
            terrain=StepsTerrain(list(edges), list(heights), margin),
            limits=StepLimits(length_max_m=0.2, heel_overhang_m=0.05),
            steps=Steps(count=6),
            timing=Timing(),
        )
        nlp = build_nlp(problem)
        bounds[name] = initial_guess(problem, nlp.structure).bounds["region_x_lo"]
    # a Python-built problem with more overhang than NAO's 60 mm heel is refused by name
    longer = dataclasses.replace(problem.limits, heel_overhang_m=0.07)
    with pytest.raises(ParameterError, match=r"limits\.heel_overhang_m.*\[0, 0\.06\]"):
        build_nlp(dataclasses.replace(problem, limits=longer))
    heel = load_leg_axis(PROBLEMS / "flat_wood.toml").robot.foot_extent_m[0]
    backs = np.asarray(edges) + margin
    for name, shift in (("up", 0.05), ("down", 0.0)):
        lows = bounds[name][np.isfinite(bounds[name])]
        assert lows.size >= 2
        # each bound is a tread's back edge + margin + the heel (less the overhang going up)
        allowed = backs + heel - shift
        assert np.abs(lows[:, None] - allowed[None, :]).min(axis=1).max() < 1e-5
