"""Checks of a Plan's physics recomputed from its numbers, shared by the planner and control
loop tests (independent of the NLP's own constraints)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from slipplan.planner.result import Foothold, Plan
from slipplan.problem import SIDES


def contacts(p: Plan) -> Iterator[tuple[str, np.ndarray, Foothold]]:
    """(side, knot indices, foothold per knot) for both feet, from the footholds' intervals."""
    for side in SIDES:
        for f in p.footholds:
            if f.side != side:
                continue
            knots = np.flatnonzero(
                (p.times_s >= f.t_start_s - 1e-9) & (p.times_s <= f.t_end_s + 1e-9)
            )
            yield side, knots, f


def assert_dynamics_and_newton(p: Plan) -> None:
    """The point mass integrated exactly over each interval (constant acceleration), and the
    acceleration equal to the contact forces over the mass plus gravity."""
    robot = p.problem.robot
    dt = np.diff(p.times_s)[:, None]
    c, v, a = p.com_m, p.com_vel_mps, p.com_acc_mps2
    assert np.allclose(c[1:], c[:-1] + v[:-1] * dt + 0.5 * a[:-1] * dt**2, atol=1e-6)
    assert np.allclose(v[1:], v[:-1] + a[:-1] * dt, atol=1e-6)
    total = p.forces_n["left"] + p.forces_n["right"]
    gravity = np.array([0.0, 0.0, -robot.gravity_mps2])
    assert np.allclose(total / robot.mass_kg + gravity, a, atol=1e-6)
