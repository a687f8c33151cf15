"""Benchmark: verification time of a 10 s NAO walk at 100 Hz, against the IK in the same run.

The trajectory is the one of ``bench_ik.py`` (a hand-made walk of 14 steps of 4 cm, 10.0 s at
100 Hz = 1001 samples) turned into joints by :func:`slipplan.motion.ik.to_joints`. Measured, as
medians over the repeats (wall clock, ``time.perf_counter``):

* ``to_joints`` - the IK baseline (target: verification at least 10 times faster; the ratio
  is the median over interleaved IK / verification pairs, so that both see the same load);
* ``verify(trajectory, 0.5)`` with the IK's contacts, and with contacts inferred;
* the same right after each ``to_joints`` run (the pipeline's order), with the minor page
  faults it takes, and with the default model (``nao=None``, loaded once per process);
* its parts: relative forward kinematics (batched numpy) against the same quantities from one
  pinocchio call per sample (the baseline the batching replaces), and the world placement.

Run: ``python benchmarks/bench_verify.py --repeats 15``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import time
from collections.abc import Sequence
from pathlib import Path

from _common import benchmark_walk, median_time

from slipplan.motion.ik import build_ik, solve_ik, to_joints
from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import load_nao
from slipplan.verification.kinematics import (
    relative_kinematics,
    relative_kinematics_pinocchio,
    trajectory_kinematics,
)
from slipplan.verification.verify import verify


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
    n = trajectory.n_samples
    nao = load_nao()
    rows = [
        (
            "to_joints (IK baseline)",
            median_time(lambda: to_joints(targets), args.repeats, warmup=True),
        ),
        (
            "verify, IK contacts",
            median_time(lambda: verify(trajectory, 0.5, nao=nao), args.repeats, warmup=True),
        ),
        (
            "verify, IK contacts, default model (nao=None)",
            median_time(lambda: verify(trajectory, 0.5), args.repeats, warmup=True),
        ),
        (
            "verify, inferred contacts",
            median_time(lambda: verify(bare, 0.5, nao=nao), args.repeats, warmup=True),
        ),
        (
            "relative FK, batched numpy",
            median_time(lambda: relative_kinematics(trajectory, nao), args.repeats, warmup=True),
        ),
        (
            "relative FK, one pinocchio call per sample",
            median_time(
                lambda: relative_kinematics_pinocchio(trajectory, nao), args.repeats, warmup=True
            ),
        ),
        (
            "world kinematics (FK + placement + differences)",
            median_time(
                lambda: trajectory_kinematics(trajectory, nao=nao), args.repeats, warmup=True
            ),
        ),
    ]
    report = verify(trajectory, 0.5, nao=nao)
    print(f"{n} samples, {trajectory.duration_s:.1f} s; median of {args.repeats} runs")
    print("| measurement | per sample | whole trajectory |")
    print("| --- | ---: | ---: |")
    for label, seconds in rows:
        print(f"| {label} | {seconds / n * 1e3:.4f} ms | {seconds * 1e3:.2f} ms |")
    timings = dict(rows)
    batched = timings["relative FK, batched numpy"]
    looped = timings["relative FK, one pinocchio call per sample"]
    # The ratio from interleaved pairs (IK, then verification), so both see the same load;
    # minor page faults counted around each verification (fresh heap pages after placo).
    ratios, after_ik, faults = [], [], []
    for _ in range(args.repeats):
        start = time.perf_counter()
        to_joints(targets)
        ik = time.perf_counter() - start
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        start = time.perf_counter()
        verify(trajectory, 0.5, nao=nao)
        ver = time.perf_counter() - start
        faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
        after_ik.append(ver)
        ratios.append(ik / ver)
    ratio = statistics.median(ratios)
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
    print(f"verify right after solve_ik on a reused robot: {statistics.median(reused) * 1e3:.2f} "
          f"ms, {statistics.median(reused_faults):.0f} minor page faults")  # fmt: skip
    print(f"verify right after to_joints: {statistics.median(after_ik) * 1e3:.2f} ms "
          f"(median), {statistics.median(faults):.0f} minor page faults per call; "
          f"in a block: {statistics.median(block_faults):.0f}")  # fmt: skip
    print(f"verification speed-up over to_joints (median of {args.repeats} interleaved pairs): "
          f"{ratio:.1f}x, range {min(ratios):.1f}-{max(ratios):.1f}x (target >= 10x): "
          f"{'met' if ratio >= 10 else 'MISSED'}")  # fmt: skip
    print(f"batched FK speed-up over per-sample pinocchio: {looped / batched:.1f}x")
    print(f"verdict on mu=0.5: {report.verdict}; max utilisation {report.max_utilisation:.3f}")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {_thread_pools()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
