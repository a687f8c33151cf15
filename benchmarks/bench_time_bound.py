"""IPOPT's iterations on problems that drive its inertia correction up, with and without the
cap on the Hessian regularisation (``slipplan.planner.solve.MAX_HESSIAN_PERTURBATION``).

IPOPT checks ``max_time_s`` only between iterations, so the wall time of a solve that hits the
limit is the limit plus its last iteration. Two cases, both under NAO's default wrench model
with the default 60 s limit:

* ``steep_ice``: ``problems/infeasible/steep_ice.toml`` (20 deg, mu 0.25) with the precheck
  bypassed (``solve(build_nlp(problem))``);
* ``ice_strip``: the path that reaches IPOPT through ``plan()``: a 20 deg plane of carpet
  (mu 0.9) with an ice strip (mu 0.25) across the path; the start and the goal are on the
  carpet, so the precheck (which looks at them) lets it through.

Each runs with IPOPT's default cap (1e20, the baseline) and with slipplan's, in one process,
the disk cache off. Printed: status, iterations, IPOPT's wall time, the longest iteration (an
iteration callback's clock) and the largest regularisation. Run from the repository root::

    .venv/bin/python benchmarks/bench_time_bound.py [steep_ice|ice_strip ...]
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np

from slipplan.planner import build_nlp
from slipplan.planner.cache import disable_disk_cache
from slipplan.planner.callback import IterationCallback
from slipplan.planner.solve import MAX_HESSIAN_PERTURBATION, solver_options, solver_status
from slipplan.problem import load_problem

ROOT = Path(__file__).resolve().parents[1]
IPOPT_DEFAULT_CAP = 1e20
ICE_STRIP = """\
name = "ice_strip_20deg"
[terrain]
kind = "plane"
slope_deg = 20.0
[friction]
mu = 0.9
[[friction.patches]]
name = "ice"
mu = 0.25
box_m = [0.25, 0.45, -1.0, 1.0]
[start]
left_m = [0.0, 0.05]
right_m = [0.0, -0.05]
[goal]
distance_m = 0.7
[steps]
count = 13
[solver]
foothold_search_m = 0.04
"""


class Clock(IterationCallback):
    """IPOPT's iteration callback: the time (s, ``perf_counter``) of every iteration's end."""

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        super().__init__("bench_clock", nx, ng, np_)
        self.times: list[float] = []

    def iteration(self) -> bool:
        self.times.append(time.perf_counter())
        return False


def problem_of(case: str):  # type: ignore[no-untyped-def]
    if case == "steep_ice":
        return load_problem(ROOT / "problems" / "infeasible" / "steep_ice.toml")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ice_strip.toml"
        path.write_text(ICE_STRIP, encoding="utf-8")
        return load_problem(path)


def run(case: str, cap: float) -> str:
    problem = problem_of(case)
    nlp = build_nlp(problem)
    opts = problem.solver
    options = solver_options("ipopt", opts.max_iter, opts.tol, False, None, opts.max_time_s)
    options["ipopt"]["max_hessian_perturbation"] = cap
    clock = Clock(int(np.size(nlp.x0)), int(np.size(nlp.lbg)), int(np.size(nlp.p)))
    options["iteration_callback"] = clock
    solver = casadi.nlpsol("bench", "ipopt", nlp.structure.nlp, options)
    start = time.perf_counter()
    solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=nlp.p)
    wall_s = time.perf_counter() - start
    stats = solver.stats()
    ends = np.array([start, *clock.times])
    longest = float(np.diff(ends).max()) if ends.size > 1 else math.nan
    reg = np.asarray(stats["iterations"]["regularization_size"], dtype=float)
    top = math.log10(reg.max()) if reg.size and reg.max() > 0 else -math.inf
    return (
        f"| {case} | {cap:g} | {solver_status(stats)} | {int(stats['iter_count'])} | "
        f"{wall_s:.1f} | {longest:.2f} | {top:.1f} |"
    )


def main(argv: list[str]) -> None:
    disable_disk_cache()
    cases = argv or ["steep_ice", "ice_strip"]
    print(f"load {os.getloadavg()[0]:.1f}")
    print("| case | cap | status | iterations | IPOPT wall s | longest iteration s | lg(max reg) |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for case in cases:
        for cap in (IPOPT_DEFAULT_CAP, MAX_HESSIAN_PERTURBATION):
            print(run(case, cap), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
