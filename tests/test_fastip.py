"""The fastip solver (slipplan's interior point on qdldl) against IPOPT, the reference, on every
shipped feasible problem; IPOPT as its fallback proves infeasibility (issue 14)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipplan.errors import PlanInfeasible
from slipplan.planner import build_nlp, plan, solve
from slipplan.planner.barrier import Bounds, fraction_to_boundary
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FEASIBLE = sorted(PROBLEMS.glob("*.toml"))  # the infeasible one is in problems/infeasible/
SLOW = {"mixed_ice_patch", "rough", "stairs_2cm", "flat_wet"}
#: Problems fastip may leave to its IPOPT fallback: the two whose constraints are still being
#: reshaped for the replay (issue 10); it solves every shipped problem itself today.
MAY_FALL_BACK = {"rough", "stairs_2cm"}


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
    if path.stem not in MAY_FALL_BACK:
        assert "fallback_ipopt_s" not in fast.timings  # fastip solved it itself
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
    assert warm.iterations <= 4  # 4 at fastip's tol (5 when all three errors stopped at 1e-8)
    assert np.abs(warm.com_m - cold.com_m).max() < 1e-3


def test_fastip_meets_ipopt_where_the_objective_is_small() -> None:
    """flat_wood under the paper's leg-axis model (objective 3.8e-4, no friction term): the
    complementarity gap fastip stops at is the objective's distance from the optimum, so it
    must stop at a gap small against the objective; at a tenth of IPOPT's tol for all three
    errors the plan was 2.7 mm from IPOPT's (objective +0.08 %), at a hundredth for the
    complementarity 0.4 mm."""
    problem = load_problem(PROBLEMS / "flat_wood.toml")
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    problem = dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind="leg_axis"),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )
    reference = solve(build_nlp(_named(problem, "ipopt")))
    fast = solve(build_nlp(_named(problem, "fastip")))
    assert "fallback_ipopt_s" not in fast.timings
    assert fast.objective == pytest.approx(reference.objective, rel=5e-4)
    assert np.abs(fast.com_m - reference.com_m).max() < 1e-3


def test_a_fastip_solve_leaves_other_problems_of_its_structure_alone() -> None:
    """fastip keeps one evaluation buffer per structure: solving a problem with another goal
    (same structure) must not write its numbers into the first problem's NLP, whose cold
    re-solve then gives the first plan again (it once aliased the first NLP's ``p``)."""
    problem = _named(load_problem(PROBLEMS / "flat_wood.toml"), "fastip")
    nlp = build_nlp(problem)
    p_before = np.array(nlp.p, dtype=float)
    first = solve(nlp)
    x, y = problem.goal.position_m
    goal = dataclasses.replace(problem.goal, position_m=(x + 0.02, y))
    other = solve(build_nlp(dataclasses.replace(problem, goal=goal)))
    assert abs(other.com_m[-1, 0] - first.com_m[-1, 0]) > 5e-3  # a different plan
    np.testing.assert_array_equal(np.asarray(nlp.p, dtype=float), p_before)
    again = solve(nlp)
    np.testing.assert_allclose(again.com_m, first.com_m, atol=1e-9)


def test_steep_ice_is_proven_infeasible_through_the_fallback() -> None:
    """Past the precheck (which refuses it first in plan()), the NLP itself: fastip cannot
    prove infeasibility, IPOPT's fallback does."""
    problem = _named(load_problem(PROBLEMS / "infeasible" / "steep_ice.toml"), "fastip")
    # leg-axis: under the wrench model IPOPT runs into the 60 s wall-time limit before its
    # infeasibility proof on this file (a SolverFailed, not a proof)
    problem = dataclasses.replace(
        problem, model=dataclasses.replace(problem.model, kind="leg_axis")
    )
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


@given(st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_the_flat_bound_list_is_the_per_side_arithmetic(seed: int, size: int) -> None:
    """Bounds keeps the lower and upper bounds of ``v`` as one list: its distances, their
    rates along a step, the signed multipliers (casadi's ``z_hi - z_lo``) and the barrier
    diagonal equal the two-sided formulas written out per entry, and a distance moves
    linearly with its rate."""
    rng = np.random.default_rng(seed)
    lo = np.where(rng.random(size) < 0.3, -np.inf, rng.uniform(-2, -0.2, size))
    hi = np.where(rng.random(size) < 0.3, np.inf, rng.uniform(0.5, 2, size))
    v, dv = rng.uniform(-0.1, 0.4, size), rng.standard_normal(size)
    b = Bounds(lo, hi)
    low, high = np.flatnonzero(np.isfinite(lo)), np.flatnonzero(np.isfinite(hi))
    d = b.dist(v)
    np.testing.assert_allclose(d, np.concatenate([v[low] - lo[low], hi[high] - v[high]]))
    assert np.all(d > 0)
    np.testing.assert_allclose(b.dist(v + 0.3 * dv), d + 0.3 * b.rate(dv), atol=1e-12)
    z = rng.uniform(0.1, 3.0, d.size)
    expected = np.zeros(size)
    for k, i in enumerate(low):
        expected[i] -= z[k]
    for k, i in enumerate(high):
        expected[i] += z[low.size + k]
    np.testing.assert_allclose(b.signed(z), expected, atol=1e-12)
    sigma = np.zeros(size)
    np.add.at(sigma, np.concatenate([low, high]), z / d)
    np.testing.assert_allclose(b.total(z / d), sigma, rtol=1e-12)


def _tiny(f_expr, x, g_expr, **numbers):  # type: ignore[no-untyped-def]
    import casadi

    from slipplan.planner.fastip import solve_fast

    p = casadi.SX.sym("p", 0)
    nlp = {"x": x, "p": p, "f": f_expr, "g": g_expr}
    args = {"p": np.zeros(0), **{k: np.asarray(v, float) for k, v in numbers.items()}}
    return solve_fast({}, nlp, args, max_iter=100, tol=1e-10, max_time_s=None, warm=False)


def test_fastip_finds_a_projection_and_its_multipliers() -> None:
    """min |x - (2, 1)|^2 s.t. x0 + x1 <= 1, x0 >= 0, and a fixed x2 = 3 that enters the
    objective as x2 * x0: the minimiser of (x0 - 2)^2 + 3 x0 + (x1 - 1)^2 on the half plane
    is (0.25, 0.75) with lam_g = 0.5 (the gradient (2 (x0 - 2) + 3, 2 (x1 - 1)) = (-0.5, -0.5)
    balanced by lam_g (1, 1)); the fixed variable's multiplier balances d f / d x2 = x0."""
    import casadi

    x = casadi.SX.sym("x", 3)
    f = (x[0] - 2) ** 2 + (x[1] - 1) ** 2 + x[2] * x[0]
    r = _tiny(
        f, x, x[0] + x[1], x0=[0.5, 0.0, 3.0], lbx=[0, -np.inf, 3], ubx=[np.inf, np.inf, 3],
        lbg=[-np.inf], ubg=[1.0],
    )  # fmt: skip
    assert r.success
    # stationarity: 2 (x0 - 2) + 3 + lam = 0 and 2 (x1 - 1) + lam = 0, x0 + x1 = 1
    assert np.allclose(r.x, [0.25, 0.75, 3.0], atol=1e-7)
    assert r.lam_g[0] == pytest.approx(0.5, abs=1e-7)
    assert r.lam_x[2] == pytest.approx(-0.25, abs=1e-7)  # d f / d x2 = x0, balanced
    assert abs(r.lam_x[0]) < 1e-7 and abs(r.lam_x[1]) < 1e-7


def test_fastip_corrects_the_inertia_of_a_concave_objective() -> None:
    """min -x^2 on [-1, 2] from 0.5: the Hessian is negative (regularised to descend); the
    local minimiser reached is the upper bound, with multiplier -f'(2) = 4."""
    import casadi

    x = casadi.SX.sym("x", 1)
    r = _tiny(-(x[0] ** 2), x, casadi.SX(0, 1), x0=[0.5], lbx=[-1], ubx=[2], lbg=[], ubg=[])
    assert r.success
    assert r.x[0] == pytest.approx(2.0, abs=1e-7)
    assert r.lam_x[0] == pytest.approx(4.0, rel=1e-6)


@pytest.fixture(scope="module")
def wood_functions():  # type: ignore[no-untyped-def]
    """fastip's Functions and KKT pattern of flat_wood's structure, at a point off the
    initial guess (x0 moved by a seeded perturbation) with seeded multipliers."""
    from slipplan.planner.kkt import Evaluator, functions, make_kkt

    nlp = build_nlp(_named(load_problem(PROBLEMS / "flat_wood.toml"), "fastip"))
    funcs = functions(nlp.structure.nlp)
    rng = np.random.default_rng(7)
    x = np.asarray(nlp.x0, float) + 1e-2 * rng.standard_normal(nlp.x0.size)
    y = rng.standard_normal(nlp.lbg.size)
    ev = Evaluator(funcs, nlp.p, nlp.x0.size, nlp.lbg.size)
    return nlp, funcs, ev, make_kkt(funcs, nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg), x, y, rng


def _full(rows, cols, data, shape):  # type: ignore[no-untyped-def]
    import scipy.sparse as sp

    return sp.csc_matrix((data, (rows, cols)), shape=shape)


def test_fastip_derivatives_match_finite_differences(wood_functions) -> None:  # type: ignore[no-untyped-def]
    """grad f, J and the Lagrangian Hessian W (from its upper triangle) against central
    differences of f, g and grad L = grad f + J'y along seeded directions."""
    from slipplan.planner.kkt import _triplets

    nlp, funcs, ev, _, x, y, rng = wood_functions
    nx, ng = x.size, nlp.lbg.size
    f0, grad, _ = ev.fg(x)
    j_data, h_data = (a.copy() for a in ev.jh(x, y))
    jac = _full(*_triplets(funcs[1].sparsity_out(0)), j_data, (ng, nx))
    h_rows, h_cols = _triplets(funcs[1].sparsity_out(1))
    upper = _full(h_rows, h_cols, h_data, (nx, nx))
    w = upper + upper.T - _full(h_rows, h_cols, h_data * (h_rows == h_cols), (nx, nx))

    def grad_lagrangian(z: np.ndarray) -> np.ndarray:
        _, g_z, _ = ev.fg(z)
        j_z = _full(*_triplets(funcs[1].sparsity_out(0)), ev.jh(z, y)[0].copy(), (ng, nx))
        return g_z + j_z.T @ y

    eps = 1e-6
    for _ in range(3):
        d = rng.standard_normal(nx)
        (fp, _, gp), (fm, _, gm) = ev.fg(x + eps * d), ev.fg(x - eps * d)
        assert (fp - fm) / (2 * eps) == pytest.approx(grad @ d, rel=1e-5, abs=1e-9)
        np.testing.assert_allclose((gp - gm) / (2 * eps), jac @ d, rtol=1e-5, atol=1e-6)
        fd_w = (grad_lagrangian(x + eps * d) - grad_lagrangian(x - eps * d)) / (2 * eps)
        np.testing.assert_allclose(fd_w, w @ d, rtol=1e-4, atol=1e-5)
    assert np.isfinite(f0)


def test_fastip_kkt_matrix_curvature_and_step_solve_the_condensed_system(wood_functions) -> None:  # type: ignore[no-untyped-def]
    """The assembled KKT matrix is [W + D_x, J'; J, -D] on the free variables and bounded
    rows (built here independently from casadi's full J and W), its factor solves it, and
    the curvature the inertia-free test uses is u'(W + D_x)u."""
    nlp, funcs, ev, K, x, y, rng = wood_functions
    import scipy.sparse as sp

    from slipplan.planner.kkt import _triplets

    nx, ng = x.size, nlp.lbg.size
    j_data, h_data = (a.copy() for a in ev.jh(x, y))
    jac = _full(*_triplets(funcs[1].sparsity_out(0)), j_data, (ng, nx)).tocsr()
    h_rows, h_cols = _triplets(funcs[1].sparsity_out(1))
    upper = _full(h_rows, h_cols, h_data, (nx, nx))
    w = (upper + upper.T - sp.diags(upper.diagonal())).tocsc()
    w_free = w[K.free][:, K.free]
    j_free = jac[K.rows][:, K.free]
    d_x = rng.uniform(0.5, 2.0, K.n)
    d_c = -rng.uniform(0.5, 2.0, K.m)
    expected = sp.bmat([[w_free + sp.diags(d_x), j_free.T], [j_free, sp.diags(d_c)]]).tocsc()
    K.jf.data[:] = j_data[K.j_sel]
    upper_k = K.matrix(h_data[K.h_sel], d_x, d_c).copy()
    assert sp.tril(upper_k, -1).nnz == 0  # the upper triangle only
    got = upper_k + sp.triu(upper_k, 1).T
    assert abs(got - expected).max() <= 1e-12 * abs(expected).max()
    u = rng.standard_normal(K.n)
    assert K.curvature(h_data[K.h_sel], d_x, u) == pytest.approx(
        u @ (w_free @ u) + (d_x * u) @ u, rel=1e-10
    )
    assert K.refactor(K.matrix(h_data[K.h_sel], d_x, d_c))
    rhs = rng.standard_normal(K.n + K.m)
    residual = expected @ K.solve(rhs) - rhs
    assert np.abs(residual).max() < 1e-6 * max(1.0, abs(expected).max())


def test_a_fastip_fallback_is_recorded_in_plan_json(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """When fastip fails, IPOPT finishes and plan.json says so: the solver is fastip with its
    IPOPT fallback options, the timings carry fastip's attempt and IPOPT's solve."""
    import json

    import slipplan.planner.fastip as fastip

    real = fastip.solve_fast

    def failing(*args, **kwargs):  # type: ignore[no-untyped-def]
        result = real(*args, **{**kwargs, "max_iter": 1})
        assert not result.success  # one iteration cannot solve flat_wood
        return result

    monkeypatch.setattr(fastip, "solve_fast", failing)
    problem = _named(load_problem(PROBLEMS / "flat_wood.toml"), "fastip")
    fell_back = plan(problem)
    data = json.loads(fell_back.to_json(tmp_path / "plan.json").read_text())
    assert data["solver"]["name"] == "fastip"
    assert data["solver"]["options"]["tol"] == pytest.approx(1e-7)  # a tenth of IPOPT's 1e-6
    assert data["solver"]["options"]["compl_tol"] == pytest.approx(1e-8)
    assert data["solver"]["options"]["fallback_ipopt"]["ipopt"]["linear_solver"] == "mumps"
    assert data["timings"]["fastip_s"] > 0 and data["timings"]["fallback_ipopt_s"] > 0
    assert data["status"] == "Solve_Succeeded"  # IPOPT's
    monkeypatch.undo()
    itself = plan(problem)
    assert "fallback_ipopt_s" not in itself.timings and itself.iterations > 1
