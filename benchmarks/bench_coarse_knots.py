"""Fewer knots against the fine plan (issue 14, item 3): what a coarser transcription saves in
solve time and loses in accuracy, measured in the same run.

    .venv/bin/python benchmarks/bench_coarse_knots.py [--problem flat_wood]
        [--knot-dt 0.04 0.07 0.1] [--repeats 3]

The fine plan is the problem as shipped (0.02 s knots). Each coarse plan is the same problem
with a larger ``knot_dt_s`` (whole phases: 0.7 s single and 0.2 s double support), solved by
IPOPT (and fastip, when installed); every plan re-checked. Compared with the fine plan at the
fine plan's knot times: the COM, as the plan's own piecewise-quadratic trajectory
(``Plan.sample``, exact for its piecewise-constant acceleration) and as a cubic Hermite
through the coarse knots' positions and velocities (a higher-order reconstruction of the same
solution); the stance forces (N, ``Plan.sample``) as a share of the weight; the footholds.
Times are the solver call's, medians of ``--repeats`` cold solves.

The transcription itself stays piecewise-constant in acceleration: a quintic-per-phase COM
(fewer knots of higher order in the NLP) was not built; this measures the cheaper question of
how much accuracy fewer knots of today's transcription keep.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from slipplan.planner import build_nlp, solve
from slipplan.problem import SIDES, load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _plan(problem, knot_dt_s: float, solver: str, repeats: int):  # type: ignore[no-untyped-def]
    problem = dataclasses.replace(
        problem,
        timing=dataclasses.replace(problem.timing, knot_dt_s=knot_dt_s),
        solver=dataclasses.replace(problem.solver, name=solver),
    )
    nlp = build_nlp(problem)
    solve(nlp)  # builds the solver (nlpsol, or fastip's Functions)
    plans = [solve(nlp) for _ in range(repeats)]
    return plans[-1], 1e3 * statistics.median(p.timings["solve_s"] for p in plans)


def compare(fine, coarse) -> dict[str, float]:  # type: ignore[no-untyped-def]
    t = fine.times_s
    own = coarse.sample(t)
    hermite = CubicHermiteSpline(coarse.times_s, coarse.com_m, coarse.com_vel_mps)(t)
    ref = fine.sample(t)
    weight = fine.problem.robot.mass_kg * fine.problem.robot.gravity_mps2
    force = max(np.abs(own.forces_n[s] - ref.forces_n[s]).max() for s in SIDES) / weight
    rms = np.sqrt(np.mean([np.mean((own.forces_n[s] - ref.forces_n[s]) ** 2) for s in SIDES]))
    feet = np.array([f.position_m for f in coarse.footholds])
    feet_fine = np.array([f.position_m for f in fine.footholds])
    return {
        "com_mm": 1e3 * np.abs(own.com_m - fine.com_m).max(),
        "hermite_mm": 1e3 * np.abs(hermite - fine.com_m).max(),
        "force_pct": 100 * force,
        "force_rms_pct": 100 * rms / weight,
        "feet_mm": 1e3 * np.abs(feet - feet_fine).max(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="flat_wood")
    parser.add_argument("--knot-dt", type=float, nargs="+", default=[0.04, 0.07, 0.1])
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fastip"])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    problem = load_problem(PROBLEMS / f"{args.problem}.toml")
    fine_dt = problem.timing.knot_dt_s
    print(
        f"{args.problem}: fine plan at {fine_dt:g} s against coarser knots; medians of "
        f"{args.repeats} cold solves\n"
    )
    print(
        "| knot_dt s | solver | knots | cold ms | COM max diff mm (own / Hermite) | "
        "force max / RMS diff, % weight | footholds max diff mm |"
    )
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    for solver in args.solvers:
        fine, fine_ms = _plan(problem, fine_dt, solver, args.repeats)
        print(
            f"| {fine_dt:g} (fine) | {solver} | {fine.times_s.size} | {fine_ms:.1f} | 0 | 0 | 0 |"
        )
        for dt in args.knot_dt:
            coarse, ms = _plan(problem, dt, solver, args.repeats)
            d = compare(fine, coarse)
            print(
                f"| {dt:g} | {solver} | {coarse.times_s.size} | {ms:.1f} | "
                f"{d['com_mm']:.2f} / {d['hermite_mm']:.2f} | "
                f"{d['force_pct']:.1f} / {d['force_rms_pct']:.2f} | {d['feet_mm']:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
