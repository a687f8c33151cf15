"""Benchmark: verification time of a 10 s NAO walk at 100 Hz, against the IK in the same run.

The trajectory is the one of ``bench_ik.py`` (a hand-made walk of 14 steps of 4 cm, 10.0 s at
100 Hz = 1001 samples) turned into joints by :func:`slipplan.motion.ik.to_joints`. Measured, as
medians over the repeats (wall clock, ``time.perf_counter``):

* ``to_joints`` - the IK baseline. Targets: the wrench verification (the default model) at
  least 5 times faster, the leg-axis verification at least 10 times; each ratio is the median
  over interleaved IK / verification pairs, so that both see the same load;
* ``verify(trajectory, 0.5)`` with each model, with the IK's contacts and with contacts
  inferred;
* the same right after each ``to_joints`` run (the pipeline's order), with the minor page
  faults it takes, and with the default model (``nao=None``, loaded once per process);
* its parts: relative forward kinematics (batched numpy) against the same quantities from one
  pinocchio call per sample (the baseline the batching replaces), the world placement, and the
  centroidal wrench (batched) against pinocchio's ``computeCentroidalMomentum`` per sample;
* the distribution of the walk's total ground wrench over the soles
  (:func:`slipplan.verification.wrench.distribute`, the arithmetic of issue 10 item 3's last
  open row), alone;
* the same walk with every joint moving: slipplan's IK holds the arms and head still, which the
  verification exploits (those bodies are placed once and summed as one rigid body with the
  torso); nudging every joint by 1e-13 rad at the last sample takes that away, so this row is
  the cost of a trajectory that moves all 26 joints (the IK / verification ratio is given for
  it too).

Run: ``python benchmarks/bench_verify.py --repeats 15``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import resource
import statistics
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from _common import benchmark_walk, median_time

from slipplan.motion.ik import build_ik, solve_ik, to_joints
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import load_nao
from slipplan.verification.centroidal import centroidal_wrench_from_bodies, placed_wrench
from slipplan.verification.kinematics import (
    batched_kinematics,
    configurations,
    relative_kinematics,
    relative_kinematics_pinocchio,
    trajectory_kinematics,
)
from slipplan.verification.verify import verify
from slipplan.verification.wrench import distribute


def _pinocchio_momentum(trajectory: JointTrajectory, kin, nao) -> None:
    """Centroidal momentum per sample by pinocchio (velocities: central Lie-group
    differences of the placed configurations), the baseline of the batched wrench."""
    import numpy as np
    import pinocchio as pin

    q = configurations(trajectory, nao)
    for k in range(q.shape[0]):
        pose = kin.torso_pose[k]
        q[k, :7] = pin.SE3ToXYZQUAT(pin.SE3(pose[:3, :3], pose[:3, 3]))
    t = trajectory.times_s
    hg = np.empty((q.shape[0], 6))
    for k in range(1, q.shape[0] - 1):
        v = pin.difference(nao.model, q[k - 1], q[k + 1]) / (t[k + 1] - t[k - 1])
        hg[k] = pin.computeCentroidalMomentum(nao.model, nao.data, q[k], v).vector


def _rss_mb() -> float:
    """Resident set size (MB, Linux /proc; NaN elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, ValueError, IndexError):
        return float("nan")
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def _thread_pools() -> str:
    """BLAS / OpenMP thread pools loaded in this process (threadpoolctl, when installed)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "thread pools: threadpoolctl not installed"
    pools = [f"{p['internal_api']} {p['num_threads']} threads" for p in threadpool_info()]
    return "thread pools: " + (", ".join(pools) or "none")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args(argv)
    targets = benchmark_walk()
    trajectory = to_joints(targets)
    bare = JointTrajectory(trajectory.times_s, trajectory.joint_names, trajectory.positions_rad)
    nudged = trajectory.positions_rad.copy()
    nudged[-1] += 1e-13  # no joint still: every body through the moving-body path
    moving = dataclasses.replace(trajectory, positions_rad=nudged)
    n = trajectory.n_samples
    nao = load_nao()
    batched = batched_kinematics(nao)
    q = configurations(trajectory, nao)
    com_rel, sole_rel, bodies = batched.with_bodies(q)
    kin = trajectory_kinematics(trajectory, nao=nao, relative=(com_rel, sole_rel))
    placed, wrench = placed_wrench(trajectory, nao)
    mu = np.full((n, 2), 0.5)
    soles = (wrench.force_n, wrench.moment_nm, wrench.com_m, placed.sole_pose, placed.normal)

    def timed(fn) -> float:
        return median_time(fn, args.repeats, warmup=True)

    rows = [
        ("to_joints (IK baseline)", timed(lambda: to_joints(targets))),
        ("verify wrench, IK contacts", timed(lambda: verify(trajectory, 0.5, nao=nao))),
        ("verify wrench, default model (nao=None)", timed(lambda: verify(trajectory, 0.5))),
        ("verify wrench, inferred contacts", timed(lambda: verify(bare, 0.5, nao=nao))),
        (
            "verify wrench, every joint moving",
            timed(lambda: verify(moving, 0.5, nao=nao)),
        ),
        (
            "verify leg_axis, IK contacts",
            timed(lambda: verify(trajectory, 0.5, nao=nao, model="leg_axis")),
        ),
        (
            "verify leg_axis, inferred contacts",
            timed(lambda: verify(bare, 0.5, nao=nao, model="leg_axis")),
        ),
        ("relative FK, batched numpy", timed(lambda: relative_kinematics(trajectory, nao))),
        (
            "relative FK, one pinocchio call per sample",
            timed(lambda: relative_kinematics_pinocchio(trajectory, nao)),
        ),
        ("relative FK + body poses, batched", timed(lambda: batched.with_bodies(q))),
        (
            "world kinematics (FK + placement + differences)",
            timed(lambda: trajectory_kinematics(trajectory, nao=nao)),
        ),
        (
            "centroidal wrench, batched (from the body poses)",
            timed(
                lambda: centroidal_wrench_from_bodies(
                    kin.times_s, kin.torso_pose, q, bodies, batched
                )
            ),
        ),
        (
            "distribution over the soles (wrench.distribute)",
            timed(lambda: distribute(*soles, mu, placed.contacts)),
        ),
        (
            "centroidal momentum, one pinocchio call per sample",
            timed(lambda: _pinocchio_momentum(trajectory, kin, nao)),
        ),
    ]
    print(f"{n} samples, {trajectory.duration_s:.1f} s; median of {args.repeats} runs")
    print("| measurement | per sample | whole trajectory |")
    print("| --- | ---: | ---: |")
    for label, seconds in rows:
        print(f"| {label} | {seconds / n * 1e3:.4f} ms | {seconds * 1e3:.2f} ms |")
    timings = dict(rows)
    batched = timings["relative FK, batched numpy"]
    looped = timings["relative FK, one pinocchio call per sample"]
    # The ratios from interleaved pairs (IK, then verification), so both see the same load;
    # minor page faults counted around each verification (fresh heap pages after placo).
    # The same ratios in CPU time of this process (time.process_time), which a loaded machine
    # disturbs less than the wall clock.
    variants = {"wrench": trajectory, "leg_axis": trajectory, "wrench, every joint moving": moving}
    ratios: dict[str, list[float]] = {name: [] for name in variants}
    cpu_ratios: dict[str, list[float]] = {name: [] for name in variants}
    after_ik, faults = [], []
    for _ in range(args.repeats):
        for model in ratios:
            start, cpu = time.perf_counter(), time.process_time()
            to_joints(targets)
            ik, ik_cpu = time.perf_counter() - start, time.process_time() - cpu
            before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            start, cpu = time.perf_counter(), time.process_time()
            verify(variants[model], 0.5, nao=nao, model=model.split(",")[0])
            ver, ver_cpu = time.perf_counter() - start, time.process_time() - cpu
            cpu_ratios[model].append(ik_cpu / max(ver_cpu, 1e-9))
            if model == "wrench":
                faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
                after_ik.append(ver)
            ratios[model].append(ik / ver)
    block_faults = []
    for _ in range(args.repeats):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        verify(trajectory, 0.5, nao=nao)
        block_faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    # The same after solve_ik on one reused placo robot (no new RobotWrapper per run).
    ik = build_ik()
    reused, reused_faults = [], []
    for _ in range(args.repeats):
        solve_ik(ik, targets)
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        start = time.perf_counter()
        verify(trajectory, 0.5, nao=nao)
        reused.append(time.perf_counter() - start)
        reused_faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    rss = _rss_mb()
    for _ in range(10):
        to_joints(targets)
    print(f"resident memory growth per to_joints run: {(_rss_mb() - rss) / 10:.2f} MB")
    print(f"verify (wrench) right after solve_ik on a reused robot: "
          f"{statistics.median(reused) * 1e3:.2f} ms, "
          f"{statistics.median(reused_faults):.0f} minor page faults")  # fmt: skip
    print(f"verify (wrench) right after to_joints: {statistics.median(after_ik) * 1e3:.2f} ms "
          f"(median), {statistics.median(faults):.0f} minor page faults per call; "
          f"in a block: {statistics.median(block_faults):.0f}")  # fmt: skip
    for model, target in (("wrench", 5.0), ("leg_axis", 10.0), ("wrench, every joint moving", 5.0)):
        ratio = statistics.median(ratios[model])
        print(f"verification ({model}) speed-up over to_joints (median of {args.repeats} "
              f"interleaved pairs): {ratio:.1f}x, range {min(ratios[model]):.1f}-"
              f"{max(ratios[model]):.1f}x (target >= {target:g}x): "
              f"{'met' if ratio >= target else 'MISSED'}")  # fmt: skip
        cpu = statistics.median(cpu_ratios[model])
        print(f"  in CPU time: {cpu:.1f}x, range {min(cpu_ratios[model]):.1f}-"
              f"{max(cpu_ratios[model]):.1f}x: {'met' if cpu >= target else 'MISSED'}")  # fmt: skip
    momentum = timings["centroidal momentum, one pinocchio call per sample"]
    wrench = timings["centroidal wrench, batched (from the body poses)"]
    print(f"batched centroidal wrench speed-up over per-sample pinocchio: {momentum / wrench:.1f}x")
    print(f"batched FK speed-up over per-sample pinocchio: {looped / batched:.1f}x")
    for model in ("wrench", "leg_axis"):
        report = verify(trajectory, 0.5, nao=nao, model=model)
        print(f"{model} verdict on mu=0.5: {report.verdict}; "
              f"max utilisation {report.max_utilisation:.3f}")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {_thread_pools()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
