"""The wrench contact model's targets (issue 10), measured: every shipped problem planned with
NAO's sole wrench model (the default) and with the paper's leg-axis model (the planner before
it) in the same run: outcome, required mu, goal, iterations and solve time; then the smallest
mu on which NAO walks 4 cm steps and NAO's largest walking step.

    .venv/bin/python benchmarks/bench_wrench.py [--problems flat_wet flat_ice] [--skip-walks]

Solve times are the NLP solver call of one cold solve with the solver already built (the
build is timed separately), so they compare the two models on the same machine state only.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from slipplan.errors import SlipplanError
from slipplan.planner import plan
from slipplan.planner.max_step import max_walk_step, min_walk_mu
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def as_model(problem, kind: str):  # type: ignore[no-untyped-def]
    """``problem`` under contact model ``kind`` with that model's default friction weight."""
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    return dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind=kind),
        solver=dataclasses.replace(problem.solver, weights=weights),
    )


def row(name: str, kind: str, problem) -> str:  # type: ignore[no-untyped-def]
    try:
        plan(problem)  # builds the solver (cached by structure)
        start = time.perf_counter()
        result = plan(problem)
        wall = time.perf_counter() - start
    except SlipplanError as exc:
        return f"| {name} | {kind} | {type(exc).__name__}: {str(exc)[:90]} | | | | |"
    goal = "yes" if result.goal_reached else f"no ({1e3 * result.goal_error_m:.0f} mm short)"
    return (
        f"| {name} | {kind} | {result.required_mu:.3f} | {goal} | {result.iterations} | "
        f"{1e3 * result.timings['solve_s']:.0f} | {1e3 * wall:.0f} |"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--problems", nargs="*", default=None)
    parser.add_argument("--skip-walks", action="store_true")
    args = parser.parse_args(argv)
    names = args.problems or sorted(p.stem for p in PROBLEMS.glob("*.toml"))
    print("| problem | model | required mu | goal reached | iterations | solve ms | plan ms |")
    print("| --- | --- | ---: | --- | ---: | ---: | ---: |")
    for name in names:
        base = load_problem(PROBLEMS / f"{name}.toml")
        for kind in ("wrench", "leg_axis"):
            print(row(name, kind, as_model(base, kind)), flush=True)
    if args.skip_walks:
        return
    start = time.perf_counter()
    mu, walk = min_walk_mu(0.04)
    print(
        f"\nsmallest mu for 4 cm steps (wrench): {mu:.3f} (required mu {walk.required_mu:.4f}, "
        f"{time.perf_counter() - start:.0f} s)"
    )
    for slope in (0.0, 5.0):
        start = time.perf_counter()
        result = max_walk_step(0.3, slope)
        print(
            f"max step NAO mu 0.3 slope {slope:g} deg: {1e3 * result.step_m:.1f} mm, binding "
            f"{result.binding}, {result.solves} solves, {time.perf_counter() - start:.0f} s"
        )


if __name__ == "__main__":
    main()
