"""What the IK and verification benchmarks share: the walk they both measure (one definition,
so that they time the same trajectory by construction) and their timer."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from slipplan.motion.targets import GaitTargets
from slipplan.motion.walks import walk_targets


def benchmark_walk() -> GaitTargets:
    """A hand-made walk of 14 steps of 4 cm: 0.2 + 14 * (0.5 + 0.2) = 10.0 s, 1001 samples
    at 100 Hz, COM 0.25 m high."""
    return walk_targets(
        14,
        step_length_m=0.04,
        single_support_s=0.5,
        double_support_s=0.2,
        com_height_m=0.25,
        rate_hz=100.0,
    )


def median_time(fn: Callable[[], object], repeats: int, *, warmup: bool = False) -> float:
    """Median wall time (s) of ``repeats`` calls of ``fn``, after one untimed call if
    ``warmup``."""
    if warmup:
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)
