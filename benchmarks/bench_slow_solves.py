"""Why some solves are slow: iterations, time per IPOPT iteration and the share spent in
function evaluations, for a problem and variants of it (issue 11, item 7).

Run from the repository root::

    .venv/bin/python benchmarks/bench_slow_solves.py
    .venv/bin/python benchmarks/bench_slow_solves.py mixed_ice_patch search=0.04 search=0.01

Each variant changes one key of the shipped problem: ``search=<m>`` sets
``[solver] foothold_search_m``, ``free`` sets ``[timing] free = true``; ``base`` is the file
as shipped. Every solve runs under the default time limit (``[solver] max_time_s``, 60 s).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from slipplan import load_problem
from slipplan.planner import build_nlp
from slipplan.planner.api import _step_counts
from slipplan.planner.solve import get_solver

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
DEFAULT_RUNS = (
    ("flat_wood", "base"),
    ("flat_wood", "free"),
    ("stairs_2cm", "base"),
    ("mixed_ice_patch", "base"),
    ("mixed_ice_patch", "search=0.01"),
)


def variant(problem, spec: str):  # type: ignore[no-untyped-def]
    if spec == "free":
        return dataclasses.replace(problem, timing=dataclasses.replace(problem.timing, free=True))
    if spec.startswith("search="):
        value = float(spec.split("=", 1)[1])
        solver = dataclasses.replace(problem.solver, foothold_search_m=value)
        return dataclasses.replace(problem, solver=solver)
    return problem


def measure(name: str, spec: str) -> str:
    problem = variant(load_problem(PROBLEMS / f"{name}.toml"), spec)
    nlp = build_nlp(problem, _step_counts(problem)[-1])
    solver = get_solver(nlp, False)
    start = time.perf_counter()
    solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=nlp.p)
    wall = time.perf_counter() - start
    stats = solver.stats()
    iterations = max(1, int(stats["iter_count"]))
    evals = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
    return (
        f"| {name} | {spec} | {nlp.x0.size} | {stats['return_status']} | {iterations} | "
        f"{wall:.1f} | {1e3 * wall / iterations:.0f} | {100 * evals / wall:.0f} % |"
    )


def main(argv: list[str]) -> None:
    runs = [(argv[0], spec) for spec in argv[1:]] if argv else list(DEFAULT_RUNS)
    print("| problem | variant | variables | status | iterations | solve s | ms/iter | f evals |")
    print("|---|---|---|---|---|---|---|---|")
    for name, spec in runs:
        print(measure(name, spec), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
