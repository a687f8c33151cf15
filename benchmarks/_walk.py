"""The walk that the IK and verification benchmarks both measure (one definition, so that
they time the same trajectory by construction)."""

from __future__ import annotations

from slipplan.targets import GaitTargets
from slipplan.walks import walk_targets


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
