"""Benchmark: MuJoCo replay time per simulated second for a 10 s walk at 1 kHz, against the IK
of the same walk measured in the same run.

Target (issue 9): faster than real time on one core (under 1 s of wall time per simulated
second), the replay of the walk compared with ``to_joints`` on it. Run::

    python benchmarks/bench_simulate.py [--repeats 3]

The walk is the one bench_ik and bench_verify time (14 steps of 4 cm, 10.0 s, 100 Hz
samples). Each replay plays it at a 1 ms time step (10,000 physics steps) after a 0.5 s settle
and before a 0.5 s hold, so 11 s are simulated per replay; the table gives the wall time of
the play alone and per simulated second. Figures are medians over the repeats.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

from _common import benchmark_walk, median_time

from slipplan.motion.ik import to_joints
from slipplan.terrain import Flat, FrictionMap
from slipplan.verification.simulate import ContactSettings, simulate
from slipplan.verification.simulate.model import build_model
from slipplan.verification.simulate.replay import replay


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    targets = benchmark_walk()
    duration = float(targets.times_s[-1] - targets.times_s[0])
    t_ik = median_time(lambda: to_joints(targets), args.repeats, warmup=True)
    trajectory = to_joints(targets)
    settings = ContactSettings(timestep_s=1e-3)
    sim = build_model(Flat(0.0), FrictionMap(0.5), settings=settings)
    t_build = median_time(lambda: build_model(Flat(0.0), FrictionMap(0.5)), args.repeats)

    def play(settle_s: float, hold_s: float) -> None:
        replay(sim, trajectory, Flat(0.0), settle_s=settle_s, hold_s=hold_s)

    t_settle_only = median_time(lambda: play(0.5, 0.0), args.repeats, warmup=True)
    n_steps = round((duration + 0.5) / settings.timestep_s)

    def bare_steps() -> None:  # the floor under the replay: mj_step alone, same model
        import mujoco

        data = mujoco.MjData(sim.model)
        data.qpos[2] = 0.33  # the torso at standing height; the servos hold all joints at 0
        for _ in range(n_steps):
            mujoco.mj_step(sim.model, data)

    t_bare = median_time(bare_steps, args.repeats, warmup=True)
    simulated = duration + 0.5  # play + settle in that call
    t_full = median_time(
        lambda: simulate(trajectory, 0.5, control_mu=2.0, settings=settings), args.repeats
    )
    per_s = t_settle_only / simulated
    print(
        f"walk: {trajectory.n_samples} samples, {duration:.1f} s; MuJoCo time step "
        f"{settings.timestep_s * 1e3:g} ms; {os.cpu_count()} cores visible, one used; median "
        f"of {args.repeats}\n"
    )
    print("| measurement | wall time | per simulated second |")
    print("| --- | ---: | ---: |")
    rows = [
        ("to_joints (placo IK) of the walk (baseline)", t_ik, t_ik / duration),
        ("build_model (URDF -> MjModel)", t_build, float("nan")),
        ("bare mj_step loop, same model and step count (floor)", t_bare, t_bare / simulated),
        (f"replay: settle 0.5 s + play {duration:.1f} s", t_settle_only, per_s),
        ("simulate(): 2 replays (floor + mu-2 control) + metrics", t_full,
         t_full / (2 * (duration + 1.0))),
    ]  # fmt: skip
    for label, wall, per in rows:
        per_text = "-" if per != per else f"{per:.3f} s"
        print(f"| {label} | {wall:.3f} s | {per_text} |")
    print()
    print(
        f"replay per simulated second: {per_s:.3f} s (target < 1 s, faster than real time): "
        f"{'met' if per_s < 1.0 else 'MISSED'}; replay / IK of the same walk: "
        f"{t_settle_only / t_ik:.1f}x"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
