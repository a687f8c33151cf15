"""A receding-horizon control loop: re-plan at every touch-down from the measured state.

Each cycle takes the "measured" state at the previous plan's next touch-down (both feet on the
ground): the previous plan sampled there, with a small deterministic perturbation standing in
for sensor noise (the COM velocity, and a common drift of the COM and the feet in contact, as
a localisation error would shift them). It builds the Problem from it with
``dataclasses.replace`` (start feet, COM and velocity, the next swing side, the same goal and
step count) and calls ``plan(problem, warm_start=previous)``: the previous solution, shifted
in time by the step just walked, starts the solver. It prints per cycle the solve time,
iterations, goal distance and the largest friction utilisation, and at the end the median and
largest time per cycle against a cold solve of the same problems.

    /work/venv/bin/python examples/control_loop.py [--cycles 3] [--problem problems/X.toml]

Known limit: the horizon keeps the problem's step count, so near the goal the re-plans squeeze
eight steps into the last few centimetres; on ``flat_wood`` the fourth cycle (t = 4.5 s) stops
at IPOPT's iteration limit (a SolverFailed, never a plan). A loop that shortens its horizon
there needs one more cached structure per step count.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import numpy as np

from slipplan.plan import Plan
from slipplan.planner import plan
from slipplan.problem import Problem, load_problem

DEFAULT_PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "flat_wood.toml"
#: Amplitudes of the stand-in sensor noise: COM velocity (m/s) and position drift (m).
VELOCITY_NOISE_MPS = 0.003
DRIFT_M = 0.001


def measured_problem(previous: Plan, cycle: int) -> tuple[Problem, float]:
    """The problem of the next cycle: from ``previous``'s state at its next touch-down,
    perturbed deterministically, with the same goal and step count; and that time (s)."""
    problem = previous.problem
    # The next touch-down; from rest the first step only shuffles sideways (a point mass at
    # rest above its feet starts moving forward once a foot is behind it): take the second.
    landed = previous.footholds[3 if cycle == 0 else 2]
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
    steps = dataclasses.replace(problem.steps, first_side=swing)
    return dataclasses.replace(problem, start=start, steps=steps), t_s


def run_loop(problem: Problem, cycles: int, *, cold: bool = True) -> list[dict[str, object]]:
    """Run ``cycles`` re-planning cycles after a first plan; one record per cycle."""
    previous = plan(problem)
    records = []
    elapsed = 0.0
    for cycle in range(cycles):
        measured, t_s = measured_problem(previous, cycle)
        elapsed += t_s
        start = time.perf_counter()
        current = plan(measured, warm_start=previous)
        wall = time.perf_counter() - start
        record: dict[str, object] = {
            "cycle": cycle + 1,
            "time_s": elapsed,
            "problem": measured,
            "plan": current,
            "solve_ms": 1e3 * current.timings["solve_s"],
            "wall_ms": 1e3 * wall,
            "iterations": current.iterations,
            "goal_m": current.goal_error_m,
            "max_utilisation": current.max_utilisation,
        }
        if cold:
            reference = plan(measured)
            record["cold_ms"] = 1e3 * reference.timings["solve_s"]
            record["cold_iterations"] = reference.iterations
        records.append(record)
        previous = current
    return records


def main(argv: list[str] | None = None) -> int:
    """Run the loop and print one line per cycle and the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3, help="re-planning cycles (steps)")
    parser.add_argument("--problem", type=Path, default=DEFAULT_PROBLEM, help="TOML problem")
    args = parser.parse_args(argv)
    records = run_loop(load_problem(args.problem), args.cycles)
    print("cycle  t (s)  solve ms  iter  cold ms  cold iter  goal dist (m)  max util")
    for r in records:
        print(
            f"{r['cycle']:5d}  {r['time_s']:5.2f}  {r['solve_ms']:8.1f}  {r['iterations']:4d}  "
            f"{r['cold_ms']:7.1f}  {r['cold_iterations']:9d}  {r['goal_m']:13.4f}  "
            f"{r['max_utilisation']:8.3f}"
        )
    warm = [float(r["solve_ms"]) for r in records]
    cold = [float(r["cold_ms"]) for r in records]
    print(
        f"time per cycle: median {statistics.median(warm):.1f} ms, max {max(warm):.1f} ms "
        f"(cold solves of the same problems: median {statistics.median(cold):.1f} ms, "
        f"max {max(cold):.1f} ms)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
