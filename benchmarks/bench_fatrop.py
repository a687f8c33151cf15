"""fatrop against IPOPT on every shipped feasible problem (issue 14 item 1): the same NLP
(IPOPT on the compact layout, fatrop on the staged one), compared by iterations, solve time and
how far apart the two optima are, measured in the same run.

    .venv/bin/python benchmarks/bench_fatrop.py [--knot-dt 0.04] [--model leg_axis]
        [--repeats 1] [--problems flat_wood stairs_2cm]

Without ``--knot-dt`` the problems' own knots (0.02 s); without ``--model`` the model each
problem asks for (NAO's wrench default unless it says otherwise). Times are the solver call
alone (``Plan.timings["solve_s"]``, the solver built and cached), medians over ``--repeats``
cold solves; "objective" is fatrop's objective relative to IPOPT's, "COM" and "feet" the
largest distance between the two plans' COM paths and footholds.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
from pathlib import Path

import numpy as np

from slipplan.errors import SlipplanError
from slipplan.planner import plan
from slipplan.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _variant(problem, solver: str, knot_dt_s: float | None, model: str | None):  # type: ignore[no-untyped-def]
    timing = problem.timing
    if knot_dt_s is not None:
        timing = dataclasses.replace(timing, knot_dt_s=knot_dt_s)
    kind = problem.model if model is None else dataclasses.replace(problem.model, kind=model)
    return dataclasses.replace(
        problem,
        timing=timing,
        model=kind,
        solver=dataclasses.replace(problem.solver, name=solver),
    )


def _solve(problem, repeats: int):  # type: ignore[no-untyped-def]
    """The last plan and the median solver time (ms) of ``repeats`` cold solves."""
    times, result = [], None
    for _ in range(repeats):
        result = plan(problem)
        times.append(1e3 * result.timings["solve_s"])
    return result, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", nargs="*", default=None)
    parser.add_argument("--knot-dt", type=float, default=None, help="knot spacing, s")
    parser.add_argument("--model", default=None, help="leg_axis, cone or wrench")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    names = args.problems or sorted(p.stem for p in PROBLEMS.glob("*.toml"))
    print(
        "| problem | model | knots | IPOPT iter | IPOPT ms | fatrop iter | fatrop ms "
        "| fatrop status | objective | COM mm | feet mm |"
    )
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |")
    for name in names:
        problem = load_problem(PROBLEMS / f"{name}.toml")
        model = args.model or str(problem.model.kind)
        ref, ref_ms = _solve(_variant(problem, "ipopt", args.knot_dt, args.model), args.repeats)
        try:
            got, got_ms = _solve(
                _variant(problem, "fatrop", args.knot_dt, args.model), args.repeats
            )
        except SlipplanError as exc:
            print(
                f"| {name} | {model} | {ref.com_m.shape[0]} | {ref.iterations} | {ref_ms:.0f} "
                f"| | | {type(exc).__name__}: {exc} | | | |"
            )
            continue
        com_mm = 1e3 * float(np.abs(got.com_m - ref.com_m).max())
        feet = [f.position_m for f in ref.footholds]
        feet_mm = 1e3 * float(np.abs(np.array([f.position_m for f in got.footholds]) - feet).max())
        rel = got.objective / ref.objective - 1
        print(
            f"| {name} | {model} | {ref.com_m.shape[0]} | {ref.iterations} | {ref_ms:.0f} "
            f"| {got.iterations} | {got_ms:.0f} | {got.status} | {rel:+.2e} "
            f"| {com_mm:.3f} | {feet_mm:.3f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
