"""IPOPT option sets against the default on the shipped problems, in the same run: the CPU
time of a cold solve, its iterations and status, and how far the plan moves.

    .venv/bin/python benchmarks/bench_ipopt_steps.py [--repeats 2] [--problems flat_wood ...]
        [--variants full-steps qf4 mumps-mem-1000]

For each problem the NLP is built once; each variant creates its own IPOPT solver on it
(``nlpsol`` with the default options, ``solve.LEAN_STEPS`` taken out for ``full-steps``, or
more IPOPT options added) and solves from the default initial guess: the CPU time (user +
system of this process, fastest of ``--repeats``), the iterations and the status. Then
:func:`slipplan.planner.plan` runs with each variant's options on the same structure, cold and
warm-started (goal 1 cm nearer, from the variant's own cold plan), and the largest differences
from the default plan are printed: footholds and COM (mm), forces (N), required mu.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import time
from pathlib import Path
from typing import Any

import casadi
import numpy as np

from slipplan.errors import SlipplanError
from slipplan.planner import plan
from slipplan.planner.build import build_nlp
from slipplan.planner.cache import SolverCache
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
SHIPPED = ("flat_wood", "flat_carpet", "flat_ice", "flat_wet", "mixed_ice_patch", "rough",
           "slope_down_10deg", "slope_up_10deg", "stairs_2cm")  # fmt: skip
#: name -> IPOPT options added to the default (``None`` values: the option taken out).
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "full-steps": {"fast_step_computation": None, "min_refinement_steps": None},
    # fewer golden-section steps of the adaptive barrier's quality function (default 8)
    "qf4": {"quality_function_max_section_steps": 4},
    # IPOPT's own MUMPS working space (1000 % over MUMPS's estimate; the default is
    # solve.MUMPS_MEM_PERCENT)
    "mumps-mem-1000": {"mumps_mem_percent": 1000},
}

solve_module = importlib.import_module("slipplan.planner.solve")
DEFAULT_OPTIONS = solve_module.solver_options


def options_of(variant: dict[str, Any]):  # type: ignore[no-untyped-def]
    """``solver_options`` with the variant's IPOPT options applied."""

    def options(name: str, *args: Any, **kwargs: Any) -> dict[str, Any]:
        opts = DEFAULT_OPTIONS(name, *args, **kwargs)
        if name == "ipopt":
            for key, value in variant.items():
                if value is None:
                    opts["ipopt"].pop(key, None)
                else:
                    opts["ipopt"][key] = value
        return opts

    return options


def fresh(cache: SolverCache) -> SolverCache:
    """A memory cache with ``cache``'s structures and none of their solvers."""
    other = SolverCache(disk=False)
    for key, structure in cache.memory.items():
        other.memory[key] = dataclasses.replace(structure, solvers={})
    return other


def gaps(a: Any, b: Any) -> str:
    feet = max(np.max(np.abs(np.subtract(f.position_m, g.position_m)))
               for f, g in zip(a.footholds, b.footholds, strict=True))  # fmt: skip
    forces = max(np.max(np.abs(a.forces_n[s] - b.forces_n[s])) for s in a.forces_n)
    com = np.max(np.abs(a.com_m - b.com_m))
    return (f"{a.iterations}->{b.iterations} it, footholds {feet * 1e3:.4f} mm, COM "
            f"{com * 1e3:.4f} mm, forces {forces:.4f} N, required mu "
            f"{abs(a.required_mu - b.required_mu):.1e}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--problems", nargs="+", default=list(SHIPPED))
    parser.add_argument("--variants", nargs="+", default=[k for k in VARIANTS if k != "default"])
    args = parser.parse_args()
    names = ["default", *args.variants]
    print("| problem | variant | CPU s | iter | status | cold plan vs default | warm plan vs "
          "default |")  # fmt: skip
    print("| --- | --- | ---: | ---: | --- | --- | --- |")
    for name in args.problems:
        problem = load_problem(PROBLEMS / f"{name}.toml")
        cache = SolverCache(disk=False)
        nlp = build_nlp(problem, cache=cache)
        inputs = dict(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=nlp.p)
        goal = problem.goal
        nearer = (goal.position_m[0] - 0.01, *goal.position_m[1:])
        moved = dataclasses.replace(problem, goal=dataclasses.replace(goal, position_m=nearer))
        plans: dict[str, tuple[Any, Any]] = {}
        for variant in names:
            options = options_of(VARIANTS[variant])
            opts = problem.solver
            solver = casadi.nlpsol("bench", "ipopt", nlp.structure.nlp,
                                   options("ipopt", opts.max_iter, opts.tol, False, None,
                                           opts.max_time_s))  # fmt: skip
            cpu = []
            for _ in range(args.repeats):
                start = time.process_time()
                solver(**inputs)
                cpu.append(time.process_time() - start)
            stats = solver.stats()
            solve_module.solver_options = options  # what plan() creates its solvers with
            importlib.import_module("slipplan.planner.api").solver_options = options
            try:
                cold = plan(problem, cache=fresh(cache))
                warm = plan(moved, warm_start=cold, cache=fresh(cache))
            except SlipplanError as exc:  # a variant that fails: say so, keep going
                print(f"| {name} | {variant} | {min(cpu):.3f} | {stats['iter_count']} | "
                      f"{stats['return_status']} | failed: {exc} | |", flush=True)  # fmt: skip
                continue
            finally:
                solve_module.solver_options = DEFAULT_OPTIONS
                importlib.import_module("slipplan.planner.api").solver_options = DEFAULT_OPTIONS
            plans[variant] = (cold, warm)
            versus = ("", "") if variant == "default" else (
                gaps(plans["default"][0], cold), gaps(plans["default"][1], warm))  # fmt: skip
            row = f"| {name} | {variant} | {min(cpu):.3f} | {stats['iter_count']} | "
            print(row + f"{stats['return_status']} | {versus[0]} | {versus[1]} |", flush=True)


if __name__ == "__main__":
    main()
