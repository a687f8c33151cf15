"""A receding-horizon control loop: re-plan at every touch-down from the measured state.

Each cycle takes the "measured" state at the previous plan's next touch-down (both feet on the
ground): the previous plan sampled there, with a small deterministic perturbation standing in
for sensor noise (the COM velocity, and a common drift of the COM and the feet in contact, as
a localisation error would shift them). It builds the Problem from it with
``dataclasses.replace`` (start feet, COM and velocity, the next swing side, the same goal) and
calls ``plan(problem, warm_start=previous)``: the previous solution, shifted in time by the
step just walked, starts the solver.

The horizon shrinks: each re-plan takes the steps that remain of the walk (the first plan's
step count minus the steps walked), so the shifted previous solution covers the whole new
horizon. ``--horizon fixed`` keeps the first plan's step count instead (a receding horizon):
its last step lies beyond the previous plan and starts from the default guess, and near the
goal it squeezes all steps into the last centimetres: on ``flat_wood`` all six fixed-horizon
cycles solve, but warm-started they take 32-60 IPOPT iterations against 28-33 cold, slower
than a cold solve (the shrinking horizon: 37 in the first re-plan, then 9-27).

A re-plan that is infeasible or fails (an IPOPT wall-time limit of ``MAX_TIME_S`` per solve
is set) is never used: the loop reports the reason and stops re-planning, and the controller
keeps following the previous plan, which is still valid. The first visit of each step count
builds its NLP and solver once (reported as build ms and solver ms); later visits reuse them
from one explicit :class:`~slipplan.planner.cache.SolverCache`, which also keeps them on disk
for the next run of the loop (``SolverCache(disk=False)`` does not).

    .venv/bin/python examples/control_loop.py [--cycles N] [--horizon shrinking|fixed]
        [--problem problems/X.toml]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from slipplan.errors import ParameterError, PlanInfeasible, SolverFailed
from slipplan.planner import plan
from slipplan.planner.cache import SolverCache
from slipplan.planner.result import Plan
from slipplan.problem import Problem, load_problem

DEFAULT_PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "flat_wood.toml"
#: Amplitudes of the stand-in sensor noise: COM velocity (m/s) and position drift (m).
VELOCITY_NOISE_MPS = 0.003
DRIFT_M = 0.001
#: Wall-clock limit of each solve in the loop (s).
MAX_TIME_S = 10.0
#: Wall-clock limit of the cold comparison solves (s): generous, so that a loaded machine
#: does not turn the comparison into a failure (they are not used by the loop).
COLD_MAX_TIME_S = 60.0


def measured_problem(previous: Plan, cycle: int, steps_left: int) -> tuple[Problem, float]:
    """The problem of the next cycle: from ``previous``'s state at its next touch-down,
    perturbed deterministically, with the same goal and ``steps_left`` steps; and that time (s)
    after ``previous``'s start."""
    problem = _problem_of(previous)
    landed = previous.footholds[walked_steps(cycle) + 1]
    t_s = landed.t_start_s
    state = previous.sample(t_s)
    feet = {
        f.side: np.asarray(f.position_m[:2])
        for f in previous.footholds
        if f.t_start_s - 1e-9 <= t_s <= f.t_end_s + 1e-9
    }
    phase = 0.7 * (cycle + 1)  # deterministic "noise"
    drift = DRIFT_M * np.array([np.cos(phase), np.sin(phase)])
    noise = VELOCITY_NOISE_MPS * np.array([np.sin(2 * phase), np.cos(3 * phase), 0.0])
    start = dataclasses.replace(
        problem.start,
        left_m=tuple(feet["left"] + drift),
        right_m=tuple(feet["right"] + drift),
        com_m=tuple(state.com_m + np.append(drift, 0.0)),
        com_vel_mps=tuple(state.com_vel_mps + noise),
    )
    swing = "right" if landed.side == "left" else "left"  # the other foot swings next
    steps = dataclasses.replace(problem.steps, count=steps_left, first_side=swing)
    return dataclasses.replace(problem, start=start, steps=steps), t_s


def _problem_of(planned: Plan) -> Problem:
    """The problem ``planned`` was made for (every plan of :func:`slipplan.planner.plan` keeps
    it; a plan read from JSON without its problem file has none).

    Raises:
        ParameterError: ``planned`` carries no problem.
    """
    if planned.problem is None:
        raise ParameterError("previous", "a plan without its problem", "a plan of slipplan.plan")
    return planned.problem


def walked_steps(cycle: int) -> int:
    """Steps of the previous plan walked before re-plan ``cycle`` (0-based). From rest the
    first step only shuffles sideways (a point mass at rest above its feet starts moving
    forward once a foot is behind it), so the first re-plan waits for the second touch-down."""
    return 2 if cycle == 0 else 1


def run_loop(
    problem: Problem,
    cycles: int | None = None,
    *,
    cold: bool = True,
    horizon: str = "shrinking",
    cache: SolverCache | None = None,
) -> list[dict[str, Any]]:
    """Run up to ``cycles`` re-planning cycles after a first plan (``None``: until the walk's
    steps are used up or a re-plan is refused); one record per cycle. A refused re-plan ends
    the loop with a record whose ``plan`` is ``None`` and whose ``refused`` says why. Every
    plan takes its NLP and solver from ``cache`` (default: a new one with a disk layer)."""
    cache = cache if cache is not None else SolverCache()
    # a refused re-plan keeps the previous plan at once: no elastic diagnosis of why (up to
    # [solver] diagnose_time_s on top of the solve)
    solver = dataclasses.replace(problem.solver, max_time_s=MAX_TIME_S, diagnose=False)
    problem = dataclasses.replace(problem, solver=solver)
    previous = plan(problem, cache=cache)
    walk_steps = int(_problem_of(previous).steps.count or len(previous.footholds) - 2)
    walk_left = walk_steps  # steps of the first plan's walk not walked yet (either horizon)
    records: list[dict[str, Any]] = []
    elapsed = 0.0
    cycle = 0
    while cycles is None or cycle < cycles:
        walk_left -= walked_steps(cycle)
        if walk_left < 1:
            break
        steps_left = walk_left if horizon == "shrinking" else walk_steps
        measured, t_s = measured_problem(previous, cycle, steps_left)
        elapsed += t_s
        record: dict[str, Any] = {"cycle": cycle + 1, "time_s": elapsed, "problem": measured}
        start = time.perf_counter()
        try:
            current = plan(measured, warm_start=previous, cache=cache)
        except (PlanInfeasible, SolverFailed) as error:
            record.update({"plan": None, "refused": str(error)})
            records.append(record)
            break
        record.update(
            {
                "plan": current,
                "refused": None,
                "steps": steps_left,
                "build_ms": 1e3 * current.timings["build_s"],
                "solver_ms": 1e3 * current.timings["solver_create_s"],
                "solve_ms": 1e3 * current.timings["solve_s"],
                "wall_ms": 1e3 * (time.perf_counter() - start),
                "iterations": current.iterations,
                "goal_m": current.goal_error_m,
                "max_utilisation": current.max_utilisation,
            }
        )
        if cold:  # the comparison only: a cold solve that fails is noted, not fatal
            try:
                cold_solver = dataclasses.replace(measured.solver, max_time_s=COLD_MAX_TIME_S)
                reference = plan(dataclasses.replace(measured, solver=cold_solver), cache=cache)
                record["cold_ms"] = 1e3 * reference.timings["solve_s"]
                record["cold_iterations"] = reference.iterations
            except (PlanInfeasible, SolverFailed) as error:
                record.update(
                    {"cold_ms": math.nan, "cold_iterations": -1, "cold_error": str(error)}
                )
        records.append(record)
        previous = current
        cycle += 1
    return records


def main(argv: list[str] | None = None) -> int:
    """Run the loop and print one line per cycle and the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--cycles", type=int, default=None, help="re-planning cycles (default: the whole walk)"
    )
    parser.add_argument("--horizon", choices=("shrinking", "fixed"), default="shrinking")
    parser.add_argument("--problem", type=Path, default=DEFAULT_PROBLEM, help="TOML problem")
    args = parser.parse_args(argv)
    records = run_loop(load_problem(args.problem), args.cycles, horizon=args.horizon)
    print(
        "cycle  t (s)  steps  build ms  solver ms  solve ms  iter  cold ms  cold iter  "
        "goal dist (m)  max util"
    )
    solved = [r for r in records if r["plan"] is not None]
    for r in solved:
        print(
            f"{r['cycle']:5d}  {r['time_s']:5.2f}  {r['steps']:5d}  {r['build_ms']:8.1f}  "
            f"{r['solver_ms']:9.1f}  {r['solve_ms']:8.1f}  {r['iterations']:4d}  "
            f"{r['cold_ms']:7.1f}  "
            f"{r['cold_iterations']:9d}  {r['goal_m']:13.4f}  {r['max_utilisation']:8.3f}"
        )
    for r in solved:
        if "cold_error" in r:
            print(f"{r['cycle']:5d}  the cold solve failed (not used): {r['cold_error']}")
    for r in records:
        if r["plan"] is None:
            print(
                f"{r['cycle']:5d}  {r['time_s']:5.2f}  re-plan refused, the previous plan is "
                f"kept: {r['refused']}"
            )
    if solved:
        warm = [float(r["solve_ms"]) for r in solved]
        cold = [float(r["cold_ms"]) for r in solved if "cold_error" not in r] or [math.nan]
        print(
            f"time per cycle: median {statistics.median(warm):.1f} ms, max {max(warm):.1f} ms "
            f"(cold solves of the same problems: median {statistics.median(cold):.1f} ms, "
            f"max {max(cold):.1f} ms)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
