"""IPOPT's iterations stay bounded where the problem drives its inertia correction up: the
Hessian regularisation is capped (``MAX_HESSIAN_PERTURBATION``), and the solve still ends as
a failure, never as a plan."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from slipplan.errors import PlanInfeasible, SolverFailed
from slipplan.planner import build_nlp, solve
from slipplan.planner.solve import MAX_HESSIAN_PERTURBATION, get_solver, solver_options
from slipplan.problem import load_problem

STEEP_ICE = Path(__file__).resolve().parents[1] / "problems" / "infeasible" / "steep_ice.toml"


def test_every_ipopt_solver_caps_the_hessian_regularisation() -> None:
    for warm in (False, True):
        options = solver_options("ipopt", 300, 1e-6, warm, None, 60.0)
        assert options["ipopt"]["max_hessian_perturbation"] == MAX_HESSIAN_PERTURBATION


def test_steep_ice_past_the_precheck_keeps_the_regularisation_under_the_cap() -> None:
    """Steep ice (20 deg, mu 0.25) under the wrench model, the precheck bypassed: uncapped,
    IPOPT's regularisation passes 10^6 within 20 iterations, where one iteration took up to
    minutes (benchmarks/RESULTS.md); capped, the iterations run on and the solve fails."""
    if not STEEP_ICE.is_file():
        pytest.skip("problems/infeasible/steep_ice.toml not present")
    problem = load_problem(STEEP_ICE)
    solver = dataclasses.replace(problem.solver, max_iter=40, diagnose=False)
    nlp = build_nlp(dataclasses.replace(problem, solver=solver))
    with pytest.raises((SolverFailed, PlanInfeasible)):
        solve(nlp)
    sizes = np.asarray(get_solver(nlp, False).stats()["iterations"]["regularization_size"])
    assert sizes.max() <= MAX_HESSIAN_PERTURBATION
    assert sizes.max() > 1e-2 * MAX_HESSIAN_PERTURBATION  # the correction did climb to it
