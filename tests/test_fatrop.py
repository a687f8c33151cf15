"""fatrop solves the NLP that IPOPT solves (issue 14).

casadi's fatrop interface keeps only the stage-diagonal blocks of the Lagrangian's Hessian;
the staged layout therefore has to put every objective term and constraint row of knot ``k``
on stage ``k``'s variables. Checked here: the structure (no Hessian entry across stages, the
same path rows at the same knots as the compact layout), and the optimum (IPOPT on the compact
layout and fatrop on the staged one land on the same plan on every shipped feasible problem,
under the model it asks for and under the paper's leg-axis model).
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from pathlib import Path

import casadi
import numpy as np
import pytest

from slipplan.errors import ParameterError
from slipplan.planner import build_nlp, plan
from slipplan.planner.solve import solver_options
from slipplan.planner.structure import symbolic
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
FEASIBLE = sorted(PROBLEMS.glob("*.toml"))  # the infeasible one is in problems/infeasible/
#: Coarser knots than the shipped 0.02 s keep the ten solve pairs within the test budget.
KNOT_DT_S = 0.04
#: The larger problems (about 250-430 knots, the wrench model): several seconds each.
SLOW = {"mixed_ice_patch", "rough", "stairs_2cm", "flat_wet"}


def _with(problem, solver: str, knot_dt_s: float | None = KNOT_DT_S):  # type: ignore[no-untyped-def]
    timing = problem.timing
    if knot_dt_s is not None:
        timing = dataclasses.replace(timing, knot_dt_s=knot_dt_s)
    return dataclasses.replace(
        problem, timing=timing, solver=dataclasses.replace(problem.solver, name=solver)
    )


def _stage_of_each_variable(layout) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The stage (knot) of every entry of the staged ``x``: a state or control of knot ``k``
    is in stage ``k``; a foothold is a control of the stage it is laid out in."""
    stage = np.empty(layout.size, dtype=int)
    position, current = 0, 0
    for name, col in layout.order:
        rows = layout.shapes[name][0]
        if name != "footholds":
            current = col
        stage[position : position + rows] = current
        position += rows
    return stage


@pytest.mark.parametrize("model", ["leg_axis", "wrench"])
def test_staged_lagrangian_hessian_has_no_entry_across_stages(model: str) -> None:
    problem = load_problem(PROBLEMS / "flat_wood.toml")
    problem = dataclasses.replace(problem, model=dataclasses.replace(problem.model, kind=model))
    structure = build_nlp(_with(problem, "fatrop"), 3).structure
    x, _, f, g = symbolic(structure.nlp)
    lam = casadi.SX.sym("lam", g.numel())
    rows, cols = casadi.hessian(f + casadi.dot(lam, g), x)[0].sparsity().get_triplet()
    stage = _stage_of_each_variable(structure.x)
    rows, cols = np.array(rows), np.array(cols)
    assert rows.size > 0 and np.count_nonzero(stage[rows] != stage[cols]) == 0
    # the compact layout couples the knots (the smoothness term): the check can fail
    compact = build_nlp(_with(problem, "ipopt"), 3).structure
    cx, _, cf, _ = symbolic(compact.nlp)
    hessian = casadi.hessian(cf, cx)[0].sparsity()
    r, c = (np.array(v) for v in hessian.get_triplet())
    force = compact.x.where["force"]
    assert np.any(np.isin(r, force[:, 10]) & np.isin(c, force[:, 11]))


def test_staged_layout_has_every_path_row_at_the_same_knot() -> None:
    """Every constraint row outside the dynamics and the boundary conditions (which carry the
    extra states) appears in both layouts with the same block and label: the touch-down
    leg_roll rows at every swing knot, not only at the last one."""
    problem = load_problem(PROBLEMS / "flat_wood.toml")

    def rows(solver: str) -> Counter:
        g = build_nlp(_with(problem, solver), 3).structure.g
        out: Counter = Counter()
        for block, indices in g.block_indices().items():
            if block not in ("dynamics", "boundary"):
                out.update((block, g.labels[i]) for i in indices)
        return out

    compact, staged = rows("ipopt"), rows("fatrop")
    assert compact == staged
    assert sum(n for (block, _), n in compact.items() if block == "leg_roll") > 0


def test_staged_layout_is_the_compact_nlp_under_ipopt() -> None:
    """IPOPT on the staged layout reproduces IPOPT's compact plan: the extra states change the
    transcription, not the problem."""
    problem = load_problem(PROBLEMS / "flat_wood.toml")
    compact = plan(_with(problem, "ipopt"))
    nlp = build_nlp(_with(problem, "fatrop"))
    opts = solver_options("ipopt", 300, 1e-8, False)
    solver = casadi.nlpsol("staged_ipopt", "ipopt", nlp.structure.nlp, opts)
    args = {k: getattr(nlp, k) for k in ("x0", "lbx", "ubx", "lbg", "ubg", "p")}
    result = solver(**args)
    assert solver.stats()["success"]
    com = nlp.structure.x.get(np.asarray(result["x"]).ravel(), "com")
    assert np.abs(com - compact.com_m.T).max() < 2e-4
    assert float(result["f"]) == pytest.approx(compact.objective, rel=1e-4)


def _cases() -> list:  # type: ignore[type-arg]
    """Every shipped feasible problem under the model it asks for (NAO's wrench default),
    and under the paper's leg-axis model where a leg-axis plan exists (flat_wet has none at
    mu 0.1)."""
    cases = []
    for path in FEASIBLE:
        for model in (None, "leg_axis"):
            if model == "leg_axis" and path.stem == "flat_wet":
                continue
            slow = path.stem in SLOW or (model == "leg_axis" and path.stem != "flat_wood")
            marks = [pytest.mark.slow] if slow else []
            cases.append(
                pytest.param(path, model, marks=marks, id=f"{path.stem}-{model or 'as_shipped'}")
            )
    return cases


@pytest.mark.parametrize(("path", "model"), _cases())
def test_fatrop_reaches_the_ipopt_optimum(path: Path, model: str | None) -> None:
    # Before fatrop's barrier schedule (solve.FATROP_BARRIER), mixed_ice_patch,
    # slope_down_10deg and stairs_2cm failed here under the wrench default (issue 14).
    problem = load_problem(path)
    if model is not None:
        problem = dataclasses.replace(problem, model=dataclasses.replace(problem.model, kind=model))
    reference = plan(_with(problem, "ipopt"))
    staged = plan(_with(problem, "fatrop"))
    assert staged.status == "Solve_Succeeded"
    assert max(staged.residuals.values()) < 1e-6
    # measured (benchmarks/bench_fatrop.py, 0.04 s knots): objective within 8e-5 of IPOPT's,
    # COM within 0.5 mm, footholds within 1 mm; IPOPT's own monotone and adaptive barriers
    # end 2e-4 apart on slope_down_10deg at tol 1e-6: the optimum is shallow along the walk
    assert staged.objective == pytest.approx(reference.objective, rel=5e-4)
    assert np.abs(staged.com_m - reference.com_m).max() < 2e-3
    feet = np.array([f.position_m for f in staged.footholds])
    assert np.abs(feet - [f.position_m for f in reference.footholds]).max() < 3e-3


def test_fatrop_refuses_free_timing() -> None:
    problem = _with(load_problem(PROBLEMS / "flat_wood.toml"), "fatrop")
    free = dataclasses.replace(problem, timing=dataclasses.replace(problem.timing, free=True))
    with pytest.raises(ParameterError, match=r"timing\.free"):
        build_nlp(free, 2)
