"""The fast solve path (``[solver] name = "fastip"``) against IPOPT, fatrop and the plain
``casadi.Opti`` baseline, all measured in the same run (issue 14, item 3).

    .venv/bin/python benchmarks/bench_fastip.py [--repeats 7] [--problems flat_wood ...]
        [--solvers ipopt fastip fatrop] [--no-opti]

For each problem (as shipped: its own knots and contact model) and solver: "cold" = the solve
from the default initial guess with everything built beforehand (IPOPT/fatrop: the nlpsol;
fastip: its casadi Functions and KKT pattern, built by one untimed solve); "warm" = a re-solve
with the goal moved 1 cm from the first plan (its primal-dual solution). Times are the
solver's own (``Plan.timings["solve_s"]``, fastip's fallback included when it runs), medians of
``--repeats``; "fallback" says whether IPOPT had to finish the solve. Plan quality: the goal
error, the largest friction utilisation the re-check finds (the margin is one minus it), the
objective. The plain-Opti baseline is ``bench_planner.plain_opti`` on flat_wood, written for
the paper's leg-axis model (MX symbols, default IPOPT options; without the blocks added since,
so not exactly today's NLP): the ratios are given for flat_wood as shipped (NAO's wrench
default) and under leg-axis (extra rows, same run).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
from pathlib import Path

import casadi
from bench_planner import leg_axis, plain_opti

from slipplan.planner import build_nlp, solve
from slipplan.planner.solve import get_solver
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _named(problem, solver: str):  # type: ignore[no-untyped-def]
    return dataclasses.replace(problem, solver=dataclasses.replace(problem.solver, name=solver))


def _moved(problem):  # type: ignore[no-untyped-def]
    x, y = problem.goal.position_m
    return dataclasses.replace(
        problem, goal=dataclasses.replace(problem.goal, position_m=(x + 0.01, y))
    )


def bench(path: Path, solver: str, repeats: int, legaxis: bool = False) -> dict[str, object]:
    problem = _named(load_problem(path), solver)
    if legaxis:
        problem = leg_axis(problem)
    nlp = build_nlp(problem)
    if solver == "fastip":
        solve(nlp)  # generates its Functions and KKT pattern (once per structure)
    else:
        get_solver(nlp, warm=False)
    cold = [solve(nlp) for _ in range(repeats)]
    first = cold[-1]
    moved = build_nlp(_moved(problem))
    if solver != "fastip":
        get_solver(moved, warm=True)
    warm = [solve(moved, warm_start=first) for _ in range(repeats)]
    return {
        "problem": path.stem + (" (leg-axis)" if legaxis else ""),
        "solver": solver,
        "knots": nlp.schedule.n_intervals + 1,
        "cold_ms": 1e3 * statistics.median(p.timings["solve_s"] for p in cold),
        "cold_iter": first.iterations,
        "warm_ms": 1e3 * statistics.median(p.timings["solve_s"] for p in warm),
        "warm_iter": warm[-1].iterations,
        "fallback": "yes" if "fallback_ipopt_s" in first.timings else "no",
        "warm_fallback": "yes" if "fallback_ipopt_s" in warm[-1].timings else "no",
        "goal_mm": 1e3 * first.goal_error_m,
        "util": first.max_utilisation,
        "objective": first.objective,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--problems", nargs="+", default=["flat_wood"])
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fastip", "fatrop"])
    parser.add_argument("--no-opti", action="store_true", help="skip the plain-Opti baseline")
    args = parser.parse_args()
    print(f"casadi {casadi.__version__}; medians of {args.repeats} runs; problems as shipped\n")
    print(
        "| problem | solver | knots | cold ms | iter | warm ms | iter | fallback cold / warm "
        "| goal error mm | max utilisation | objective |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |")
    rows = []
    jobs = [(name, solver, False) for name in args.problems for solver in args.solvers]
    if not args.no_opti:  # the like-for-like NLP of the plain-Opti baseline
        jobs += [("flat_wood", s, True) for s in args.solvers if s in ("ipopt", "fastip")]
    for name, solver, legaxis in jobs:
        r = bench(PROBLEMS / f"{name}.toml", solver, args.repeats, legaxis)
        rows.append(r)
        print(
            f"| {r['problem']} | {solver} | {r['knots']} | {r['cold_ms']:.1f} | "
            f"{r['cold_iter']} | {r['warm_ms']:.1f} | {r['warm_iter']} | "
            f"{r['fallback']} / {r['warm_fallback']} | {r['goal_mm']:.2f} | "
            f"{r['util']:.4f} | {r['objective']:.6g} |",
            flush=True,
        )
    if args.no_opti:
        return
    opti = plain_opti(PROBLEMS / "flat_wood.toml", args.repeats)
    print(
        f"| flat_wood (leg-axis, plain Opti, MX) | ipopt | | {opti['cold_ms']:.1f} "
        f"(first {opti['first_ms']:.0f}) | {opti['cold_iter']} | | | | | | "
        f"{opti['objective']:.6g} |\n"
    )
    for r in rows:
        if str(r["problem"]).startswith("flat_wood"):
            same = "the script's model" if "leg-axis" in str(r["problem"]) else "as shipped"
            print(
                f"{r['problem']} {r['solver']}: {opti['cold_ms'] / r['cold_ms']:.1f}x the plain "
                f"Opti baseline cold, {opti['cold_ms'] / r['warm_ms']:.1f}x warm ({same})"
            )


if __name__ == "__main__":
    main()
