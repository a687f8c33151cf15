"""The elastic infeasibility diagnosis with and without its build kept per structure.

Steep ice (``problems/infeasible/steep_ice.toml``, 20 degrees, under the paper's leg-axis
model as in ``tests/test_diagnose.py``; the precheck is bypassed) is diagnosed three times in
one process, in this order:

* ``first``: mu 0.25, the structure's first diagnosis (the elastic NLP is built);
* ``kept``: mu 0.2 on the same structure, with the elastic NLP the first one kept;
* ``rebuilt``: mu 0.2 again with the kept build thrown away first (the baseline: what every
  diagnosis cost before the build was kept).

The build alone is timed too. Run from the repository root::

    .venv/bin/python benchmarks/bench_diagnose.py
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

from slipplan.planner import build_nlp
from slipplan.planner.diagnose import HARD_BLOCKS, _elastic, diagnose
from slipplan.problem import load_problem
from slipplan.terrain import FrictionMap

STEEP_ICE = Path(__file__).resolve().parents[1] / "problems" / "infeasible" / "steep_ice.toml"
#: Budget of each diagnosis (s): large enough that none runs out on a loaded machine.
BUDGET_S = 600.0


def steep_ice(mu: float):  # type: ignore[no-untyped-def]
    problem = load_problem(STEEP_ICE)
    weights = dataclasses.replace(problem.solver.weights, friction=None)
    return dataclasses.replace(
        problem,
        model=dataclasses.replace(problem.model, kind="leg_axis"),
        solver=dataclasses.replace(problem.solver, weights=weights),
        friction=FrictionMap(mu),
    )


def timed(nlp) -> tuple[float, str]:  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    found = diagnose(nlp, max_time_s=BUDGET_S)
    return time.perf_counter() - start, " + ".join(found.blocks) or found.status


def main() -> None:
    first = build_nlp(steep_ice(0.25))
    names = [b for b in first.structure.g.names if b not in HARD_BLOCKS]
    rows = [("first (builds)", *timed(first))]
    second = build_nlp(steep_ice(0.2))
    rows.append(("kept build", *timed(second)))
    second.structure.solvers.pop(("elastic",))  # the baseline: no kept build
    start = time.perf_counter()
    _elastic(second, names)
    build_s = time.perf_counter() - start
    second.structure.solvers.pop(("elastic",))
    rows.append(("rebuilt (baseline)", *timed(second)))
    print(f"load {os.getloadavg()[0]:.1f}; elastic build alone {build_s:.2f} s")
    print("| diagnosis | wall s | blocks |\n|---|---:|---|")
    for name, wall_s, blocks in rows:
        print(f"| {name} | {wall_s:.2f} | {blocks} |")


if __name__ == "__main__":
    main()
