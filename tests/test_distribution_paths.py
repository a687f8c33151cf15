"""The distribution's fast paths (:mod:`slipplan.verification.wrench`,
:mod:`slipplan.verification.share`) against independent references: the max-min of the
double-support split against a dense grid, a single sole's distribution against its closed
form (the sole carries the whole wrench, its CoP where the moment has no in-plane part), and a
batch of mixed supports against each sample distributed alone."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.verification.share import max_min
from slipplan.verification.sole import SOLE_CENTRE_M, SOLE_HALF_M, torsion_radius_m
from slipplan.verification.wrench import distribute

_UNIT = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    lines=st.lists(st.tuples(_UNIT, _UNIT), min_size=2, max_size=8),
    flat=st.integers(0, 3),
)
def test_max_min_is_the_maximum_over_a_dense_grid(lines, flat: int) -> None:
    """``max over lam in [0, 1] of min_j alpha_j + beta_j lam``: the value at the returned
    share is the objective there, and no point of a 20001-point grid does better (lines
    made flat, ``beta = 0``, give plateaus: ties)."""
    alpha, beta = (np.array([line[i] for line in lines])[None] for i in (0, 1))
    beta[0, :flat] = 0.0
    lam, best = max_min(alpha, beta)
    assert 0.0 <= lam[0] <= 1.0
    assert best[0] == np.min(alpha[0] + beta[0] * lam[0])
    grid = np.linspace(0.0, 1.0, 20001)
    dense = np.min(alpha[0][:, None] + beta[0][:, None] * grid, axis=0)
    assert best[0] >= dense.max() - 1e-12


def _pose(x: float, y: float, yaw: float) -> np.ndarray:
    pose = np.eye(4)
    pose[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    pose[:2, 3] = (x, y)
    return pose


@settings(max_examples=150, deadline=None)
@given(
    side=st.integers(0, 1),
    yaw=st.floats(-math.pi, math.pi),
    local=st.tuples(st.floats(-0.9, 0.9), st.floats(-0.9, 0.9)),
    tangential=st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0)),
    fz=st.floats(5.0, 80.0),
    twist=st.floats(-0.9, 0.9),
    mu=st.floats(0.05, 1.0),
)
def test_one_sole_carries_the_whole_wrench_at_its_zmp(
    side: int, yaw: float, local, tangential, fz: float, twist: float, mu: float
) -> None:
    """One sole on flat ground, a wrench built from a force F at a chosen CoP on the sole and
    a yaw moment tau within the sole's torsion there: the sole carries F at that CoP with tau,
    its margin is the CoP's distance to the rectangle's edges, its utilisation |F_t| / (mu F_n)."""
    poses = np.stack([_pose(0.01, 0.05, yaw), _pose(0.03, -0.05, yaw)])
    offset = np.array(local) * SOLE_HALF_M  # from the sole centre, in the sole's axes
    sole_xy = SOLE_CENTRE_M[side] + offset
    cop = poses[side, :3, :3] @ np.array([*sole_xy, 0.0]) + poses[side, :3, 3]
    force = np.array([*tangential, fz])
    radius = float(torsion_radius_m(*offset))
    tau = twist * mu * fz * radius * 0.5  # within capacity whatever F_t
    com = cop + np.array([0.01, -0.02, 0.25])
    moment = np.cross(cop - com, force) + np.array([0.0, 0.0, tau])
    on = np.array([[side == 0, side == 1]])
    dist = distribute(
        force[None], moment[None], com[None], poses[None], np.array([[[0.0, 0.0, 1.0]] * 2]),
        np.array([[mu, mu]]), on,
    )  # fmt: skip
    np.testing.assert_allclose(dist.force_n[0, side], force, atol=1e-9)
    np.testing.assert_allclose(dist.force_n[0, 1 - side], 0.0, atol=0.0)
    np.testing.assert_allclose(dist.cop_m[0, side], cop, atol=1e-9)
    np.testing.assert_allclose(dist.yaw_moment_nm[0, side], tau, atol=1e-9)
    margin = np.min(SOLE_HALF_M - np.abs(offset))
    np.testing.assert_allclose(dist.cop_margin_m[0, side], margin, atol=1e-9)
    assert np.isnan(dist.cop_margin_m[0, 1 - side]) and not dist.tip[0]
    utilisation = math.hypot(*tangential) / (mu * fz)
    np.testing.assert_allclose(dist.utilisation[0, side], utilisation, rtol=1e-9, atol=1e-12)
    assert dist.moment_residual_nm[0] < 1e-9 and dist.residual_n[0] < 1e-9
    assert dist.normal_force_n[0] == fz and dist.com_height_m[0] == 0.25


def test_a_batch_of_mixed_supports_is_each_sample_alone() -> None:
    """Samples on the left sole, the right, both and neither, in one call: every field of
    every sample is what distributing that sample alone gives (the batching and the writes
    of each support kind touch only their own samples and soles)."""
    rng = np.random.default_rng(5)
    n = 40
    on = np.array([[True, False], [False, True], [True, True], [False, False]] * (n // 4))
    rng.shuffle(on)
    poses = np.stack(
        [np.stack([_pose(0.0, 0.05, y), _pose(0.04, -0.05, y)]) for y in rng.normal(0, 0.2, n)]
    )
    force = np.column_stack([rng.normal(0, 8, (n, 2)), rng.uniform(10, 60, n)])
    force[::7, 2] = -5.0  # pulled away from the ground
    moment = rng.normal(0, 1.5, (n, 3))
    com = np.column_stack([rng.normal(0.02, 0.02, n), rng.normal(0, 0.03, n), np.full(n, 0.25)])
    normal = np.tile([0.0, 0.0, 1.0], (n, 2, 1))
    mu = rng.uniform(0.2, 0.8, (n, 2))
    whole = distribute(force, moment, com, poses, normal, mu, on)
    for k in range(n):
        alone = distribute(*(a[k : k + 1] for a in (force, moment, com, poses, normal, mu, on)))
        for name, value in vars(whole).items():
            np.testing.assert_array_equal(value[k : k + 1], getattr(alone, name), err_msg=name)
