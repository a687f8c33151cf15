"""Benchmark: whole-body IK time per sample and for a 10 s trajectory at 100 Hz, against the
verification of the same joint angles and a bare placo QP solve measured in the same run.

Targets (issue 3): at most 0.1 ms of IK per sample; verification at least 10 times faster than
the IK. Run::

    python benchmarks/bench_ik.py [--repeats 5]

Every figure is the median over the repeats (wall clock, ``time.perf_counter``).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
from _common import benchmark_walk, median_time

from slipplan.motion.ik import solve_ik, to_joints
from slipplan.motion.ik_problem import IKSample, build_ik
from slipplan.verification.verify import verify


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    targets = benchmark_walk()
    n = len(targets)
    duration = float(targets.times_s[-1] - targets.times_s[0])

    ik = build_ik()
    trunk = targets.trunk_rotation()
    samples = [
        IKSample(targets.com_m[k], targets.left_sole[k], targets.right_sole[k], trunk[k])
        for k in range(n)
    ]
    solve_ik(ik, targets)  # warm-up run; leaves the robot on the first sample afterwards

    def steps_only() -> None:
        for sample in samples[1:]:
            ik.step(sample, dt_s=0.01, iterations=1)

    ik.reset(samples[0])
    solver = ik._solver  # the bare placo baseline: one QP solve with the same tasks

    def bare_placo() -> None:
        robot = ik._robot
        for _ in range(n - 1):
            robot.update_kinematics()
            solver.solve(True)

    t_bare = median_time(bare_placo, args.repeats) / (n - 1)
    solve_ik(ik, targets)
    t_step = median_time(steps_only, args.repeats) / (n - 1)
    t_solve = median_time(lambda: solve_ik(ik, targets), args.repeats)
    trajectory = to_joints(targets)
    t_joints = median_time(lambda: to_joints(targets), args.repeats)
    t_verify = median_time(lambda: verify(trajectory, 0.5), args.repeats)

    print(f"trajectory: {n} samples, {duration:.1f} s at 100 Hz; median of {args.repeats} runs\n")
    print("| measurement | per sample | whole trajectory |")
    print("| --- | ---: | ---: |")
    rows = [
        ("bare placo QP solve + update_kinematics (baseline)", t_bare, t_bare * (n - 1)),
        ("slipplan IK step (set targets, one QP, kinematics)", t_step, t_step * (n - 1)),
        ("solve_ik (steps + warm start + pinocchio error check)", t_solve / n, t_solve),
        ("to_joints (build, solve_ik, JointTrajectory)", t_joints / n, t_joints),
        ("verify(trajectory, mu=0.5)", t_verify / n, t_verify),
    ]
    for label, per, total in rows:
        print(f"| {label} | {per * 1e3:.4f} ms | {total * 1e3:.1f} ms |")
    print()
    print(
        f"IK per sample (solve_ik): {t_solve / n * 1e3:.4f} ms (target <= 0.1 ms): "
        f"{'met' if t_solve / n <= 1e-4 else 'MISSED'}"
    )
    print(
        f"verification speed-up over to_joints: {t_joints / t_verify:.1f}x (target >= 10x): "
        f"{'met' if t_joints / t_verify >= 10 else 'MISSED'}"
    )
    np.set_printoptions(precision=4)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
