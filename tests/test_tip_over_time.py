"""Tipping judged over time: a CoP beyond the sole for a few milliseconds rocks the sole, one
held beyond it pivots the robot off (issue 10: the wrench verification's false tip verdicts on
placo's walks)."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots.nao.params import SOLE_LENGTH_M
from slipplan.verification.labels import tip_lift_m
from slipplan.verification.verify import verify
from slipplan.verification.wrench import UNBALANCED_FRACTION, Distribution

G = 9.80665
MASS_KG, HEIGHT_M = 5.3, 0.25


def _episode(excess_m: np.ndarray, dt_s: float = 0.01) -> Distribution:
    """A single-support distribution with the needed CoP ``excess_m`` beyond the edge (T,)
    under a static load: only the fields :func:`tip_lift_m` reads."""
    n = excess_m.size
    nan = np.full((n, 2), np.nan)
    return Distribution(
        force_n=np.zeros((n, 2, 3)), cop_m=np.zeros((n, 2, 3)), yaw_moment_nm=np.zeros((n, 2)),
        utilisation=nan, yaw_utilisation=nan, cop_margin_m=nan, tip=excess_m > 0.0,
        exact=np.ones(n, bool), residual_n=np.zeros(n), moment_residual_nm=np.zeros(n),
        tip_tolerance_m=np.zeros(n), friction_utilisation=nan, edge_excess_m=excess_m,
        normal_force_n=np.full(n, MASS_KG * G), com_height_m=np.full(n, HEIGHT_M),
    )  # fmt: skip


def test_pivot_lift_is_the_rigid_rotation_about_the_edge() -> None:
    """A CoP 10 mm beyond the edge for ``k`` samples, then 10 mm inside: the robot pivots with
    ``theta'' = g e / h^2`` (static load, inertia m h^2) and the inside margin stops it;
    ``tip_lift_m`` is the largest ``theta`` times the sole length. Semi-implicit Euler steps:
    ``theta = a dt^2 k (k + 1) / 2`` after ``k`` steps out and ``a dt^2 k (k - 1) / 2`` more
    until it stops, ``a (k dt)^2`` in all: the continuous rotation of ``T = k dt`` out and as
    long back, ``a T^2``."""
    dt, e = 0.01, 0.01
    alpha = G * e / HEIGHT_M**2
    for k in (2, 20):
        excess = np.concatenate([np.full(k, e), np.full(3 * k, -e)])
        lift = tip_lift_m(np.arange(excess.size) * dt, _episode(excess, dt), MASS_KG)
        peak = alpha * (k * dt) ** 2
        np.testing.assert_allclose(lift.max(), peak * SOLE_LENGTH_M, rtol=1e-9)
        assert np.all(lift[:k] == lift.max())  # every sample of the episode carries its peak
        assert lift[-1] == 0.0  # back flat, the episode over
    # 20 ms out lifts the far edge 0.1 mm (rocks); 200 ms out 10 mm (tips: gap tol 1 mm)
    short = tip_lift_m(np.arange(8) * dt, _episode(np.r_[e, e, -np.full(6, e)]), MASS_KG)
    assert 0.9e-4 < short.max() < 1.1e-4


def test_a_cop_still_beyond_the_edge_at_the_end_tips_and_one_back_inside_is_extrapolated() -> None:
    dt, e = 0.01, 0.01
    held = tip_lift_m(np.arange(3) * dt, _episode(np.full(3, e)), MASS_KG)
    assert np.all(np.isinf(held))  # the posture held after the trajectory pivots on
    excess = np.array([e, e, -e])
    lift = tip_lift_m(np.arange(3) * dt, _episode(excess), MASS_KG)
    alpha = G * e / HEIGHT_M**2
    omega = alpha * dt  # after two steps out and one back
    theta = alpha * dt**2 * 3 + omega * dt
    np.testing.assert_allclose(lift.max(), (theta + omega**2 / (2 * alpha)) * SOLE_LENGTH_M)


@cache
def _placo_walk() -> JointTrajectory:
    """placo's walk generator, four 4 cm footsteps, through slipplan's IK (the walk of the
    README's verify-vs-simulate table; the simulation says it walks at mu 0.5)."""
    from slipplan.motion.ik import to_joints
    from slipplan.motion.ik_walk import WalkSpec, placo_walk_targets

    return to_joints(placo_walk_targets(WalkSpec("placo 4cm", 0.04, 4, 0.5, 0.25)))


def test_placo_walk_lift_off_rocks_the_sole_and_is_not_a_tip() -> None:
    """The known false verdict: at placo's first lift-off the ZMP of the joints is still
    between the feet for two samples (the swing leg's momentum changes within a sample
    interval), 10 mm beyond the stance sole's inner edge, more than the instant's noise floor
    (2 % of the COM height, 5 mm). An instant's test called that tip; over time it lifts the
    far edge of the sole by well under the 1 mm contact tolerance, so the walk verifies, and
    the flagged instants are exactly those lift-off samples."""
    trajectory = _placo_walk()
    report = verify(trajectory, 0.5, anchor_xy_m=(0.0, 0.05))
    assert report.verdict == "verified" and not np.any(report.tip)
    assert report.unbalanced_share == 0.0
    # the cause is still there: the CoP the motion needs leaves the sole right at lift-off
    single = report.contacts[:, 0] ^ report.contacts[:, 1]
    beyond = single & np.any(report.cop_margin_m < -UNBALANCED_FRACTION * HEIGHT_M, axis=1)
    assert 1 <= np.sum(beyond) <= 3
    first_single = int(np.flatnonzero(single)[0])
    assert np.flatnonzero(beyond)[0] - first_single <= 1


@pytest.mark.parametrize("hold_s", [0.02, 0.3])
def test_a_com_beyond_the_toe_tips_when_held_not_when_passing(hold_s: float) -> None:
    """The same verify on a synthetic single support: the needed CoP 10 mm beyond the toe for
    ``hold_s`` then back 10 mm inside (a lift-off transient) rocks for 20 ms and tips when held
    for 0.3 s (rigid pivot: ``a T^2`` is 0.63 mrad, 0.1 mm at the heel, against 0.14 rad)."""
    dt, e = 0.01, 0.01
    k = round(hold_s / dt)
    excess = np.concatenate([np.full(k, e), np.full(40, -e)])
    lift = tip_lift_m(np.arange(excess.size) * dt, _episode(excess), MASS_KG)
    assert (lift.max() > 1e-3) == (hold_s > 0.1)
    # held beyond the gap tolerance: the whole episode is the tip
    if hold_s > 0.1:
        assert np.all(lift[:k] > 1e-3)
