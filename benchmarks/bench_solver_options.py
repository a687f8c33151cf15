"""Planner solver variants on one problem, measured in the same run: IPOPT option sets, the
other linear solvers, fatrop options, and the problem without its ``leg_roll`` rows.

Each variant is a cold solve of the same NLP from the default initial guess (the solver built
beforehand), median over ``--repeats`` runs, with its iteration count and the share of the
wall time spent outside the NLP function evaluations (IPOPT's and fatrop's own work: linear
algebra, line search, barrier updates).

    .venv/bin/python benchmarks/bench_solver_options.py [--problem flat_carpet]
        [--knot-dt 0.04] [--repeats 5] [--variants default probing ...] [--warm]

The ``timing`` variant (not in the default list) prints IPOPT's own timing statistics; ``lbfgs``
(IPOPT's limited-memory Hessian, not in the default list either) runs into the iteration limit.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path
from typing import Any

import casadi

from slipplan.planner import build_nlp
from slipplan.planner.solve import solver_options
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

#: name -> (solver, extra solver options, drop the leg_roll rows)
VARIANTS: dict[str, tuple[str, dict[str, Any], bool]] = {
    "default": ("ipopt", {}, False),
    "timing": ("ipopt", {"print_level": 3, "print_timing_statistics": "yes"}, False),  # split
    "probing": ("ipopt", {"mu_oracle": "probing"}, False),
    "loqo": ("ipopt", {"mu_oracle": "loqo"}, False),
    "monotone-1e-2": ("ipopt", {"mu_strategy": "monotone", "mu_init": 1e-2}, False),
    "monotone-1e-3": ("ipopt", {"mu_strategy": "monotone", "mu_init": 1e-3}, False),
    "spral": ("ipopt", {"linear_solver": "spral"}, False),
    "lbfgs": ("ipopt", {"hessian_approximation": "limited-memory"}, False),  # slow: not default
    "no-leg-roll": ("ipopt", {}, True),
    "fatrop": ("fatrop", {}, False),
    "fatrop-mu-1e-2": ("fatrop", {"mu_init": 1e-2}, False),
}


def run_variant(
    name: str, problem_name: str, knot_dt_s: float, repeats: int, warm: bool = False
) -> str:
    solver_name, extra, no_roll = VARIANTS[name]
    problem = load_problem(PROBLEMS / f"{problem_name}.toml")
    problem = dataclasses.replace(
        problem,
        timing=dataclasses.replace(problem.timing, knot_dt_s=knot_dt_s),
        solver=dataclasses.replace(problem.solver, name=solver_name),
    )
    if no_roll:
        problem = dataclasses.replace(
            problem, robot=dataclasses.replace(problem.robot, leg_roll_max_rad=None)
        )
    nlp = build_nlp(problem)
    opts = solver_options(
        solver_name, problem.solver.max_iter, problem.solver.tol, False, nlp.structure.g.equality()
    )
    opts[solver_name].update(extra)
    solver = casadi.nlpsol("variant", solver_name, nlp.structure.nlp, opts)
    args = {k: getattr(nlp, k) for k in ("x0", "lbx", "ubx", "lbg", "ubg", "p")}
    walls, outside = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        solver(**args)
        wall = time.perf_counter() - start
        stats = solver.stats()
        evals = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
        walls.append(wall)
        outside.append(1.0 - evals / wall)
    stats = solver.stats()
    status = stats.get("return_status", stats.get("success"))
    row = (
        f"| {name} | {nlp.x0.size} | {nlp.lbg.size} | {1e3 * statistics.median(walls):.1f} | "
        f"{stats['iter_count']} | {100 * statistics.median(outside):.0f} % | {status} |"
    )
    if not warm:
        return row
    # warm: the goal moved by 1 cm, started from the cold solution's primal and dual values
    result = solver(**args)
    wopts = solver_options(
        solver_name, problem.solver.max_iter, problem.solver.tol, True, nlp.structure.g.equality()
    )
    wopts[solver_name].update(extra)
    warm_solver = casadi.nlpsol("variant_warm", solver_name, nlp.structure.nlp, wopts)
    moved = nlp.p.copy()
    moved[nlp.structure.p.indices("goal")[0]] += 0.01
    warm_args = dict(args, p=moved, x0=result["x"], lam_x0=result["lam_x"])
    warm_args["lam_g0"] = result["lam_g"]
    warm_walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        warm_solver(**warm_args)
        warm_walls.append(time.perf_counter() - start)
    iterations = warm_solver.stats()["iter_count"]
    return row + f" {1e3 * statistics.median(warm_walls):.1f} | {iterations} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="flat_carpet")
    parser.add_argument("--knot-dt", type=float, default=0.04, help="knot spacing (s)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--warm", action="store_true", help="also a warm re-solve with the goal moved by 1 cm"
    )
    default = [name for name in VARIANTS if name not in ("timing", "lbfgs")]
    parser.add_argument("--variants", nargs="+", default=default, choices=list(VARIANTS))
    args = parser.parse_args()
    print(f"{args.problem}, knot_dt {args.knot_dt} s, medians of {args.repeats} cold solves")
    head = "| variant | variables | constraints | cold ms | iter | outside f/g/H evals | status |"
    rule = "| --- | ---: | ---: | ---: | ---: | ---: | --- |"
    if args.warm:
        head, rule = head + " warm ms | warm iter |", rule + " ---: | ---: |"
    print(head)
    print(rule)
    for name in args.variants:
        print(run_variant(name, args.problem, args.knot_dt, args.repeats, args.warm), flush=True)


if __name__ == "__main__":
    main()
