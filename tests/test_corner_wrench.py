"""The exact sole friction test (corner forces in their cones) against closed forms, a brute
force and the soft-finger bound it replaces where that fails; flat_wet's verdict against the
replay."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.model.sole_friction import torsion_bound_m, torsion_radius_m
from slipplan.verification.corner_wrench import FACETS, corner_utilisation, rectangle_corners_m

A, B = 0.08, 0.044  # NAO's half sole (m)
MU, N = 0.1, 50.0
SLACK = 1.0 / math.cos(math.pi / FACETS)  # the upper bound's largest excess


def _judge(cop, tangential, yaw):
    corners = rectangle_corners_m(A, B) - np.asarray(cop, dtype=float)
    out = corner_utilisation(
        corners[None], np.full((1, 4), MU), np.array([N]), np.array([tangential], float),
        np.array([yaw], float),
    )  # fmt: skip
    return out.lower_bound[0], out.utilisation[0], out


def _bracket(exact, lower, upper):
    assert lower <= exact * (1 + 1e-6) + 1e-9
    assert upper >= exact * (1 - 1e-6) - 1e-9
    assert upper <= exact * SLACK * (1 + 1e-6) + 1e-9


@pytest.mark.parametrize(
    ("cop", "radius"),
    [((0.0, 0.0), math.hypot(A, B)), ((A, 0.0), B), ((0.0, B), A), ((-A, 0.0), B)],
)
def test_pure_yaw_at_the_closed_form_twist_radius(cop, radius) -> None:
    """Pure twist about the centre of a rectangle: the corners at sqrt(a^2 + b^2) resist
    mu N sqrt(a^2 + b^2); at the middle of an end edge the two corners resist mu N b, at the
    middle of a side mu N a."""
    for share in (0.3, 0.999):
        lower, upper, _ = _judge(cop, (0.0, 0.0), share * MU * N * radius)
        _bracket(share, lower, upper)


def test_cop_at_a_corner_slides_to_mu_and_resists_no_yaw() -> None:
    lower, upper, _ = _judge((A, B), (0.6 * MU * N, -0.2 * MU * N), 0.0)
    _bracket(math.hypot(0.6, 0.2), lower, upper)
    lower, upper, _ = _judge((A, B), (0.0, 0.0), 1e-4)
    assert lower == upper == math.inf


@given(
    x=st.floats(-0.95, 0.95), y=st.floats(-0.95, 0.95), angle=st.floats(0, 2 * math.pi),
    share=st.floats(0.05, 1.5),
)  # fmt: skip
@settings(max_examples=30, deadline=None)
def test_pure_sliding_is_eq_4(x, y, angle, share) -> None:
    """No yaw moment: every CoP on the sole slides at |T| = mu N, as a point foot."""
    t = share * MU * N * np.array([math.cos(angle), math.sin(angle)])
    lower, upper, _ = _judge((x * A, y * B), t, 0.0)
    _bracket(share, lower, upper)


@given(
    # corner loads of 0 or at least 1 % (below that the LP's tolerances, 1e-7, dominate)
    weights=st.lists(st.just(0.0) | st.floats(0.01, 1.0), min_size=4, max_size=4).filter(
        lambda w: sum(w) > 0.1
    ),
    shares=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4),
    angles=st.lists(st.floats(0, 2 * math.pi), min_size=4, max_size=4),
)
@settings(max_examples=40, deadline=None)
def test_a_wrench_built_from_corner_forces_is_judged_no_worse_than_them(
    weights, shares, angles
) -> None:
    """Corner forces inside their cones (utilisation ``max(shares)``) give a wrench whose
    smallest worst utilisation is at most that; it is at least the outer bounds (sliding:
    |T| / mu N; twist: the largest mean distance of a pressure with that CoP) and at most the
    soft-finger bound with the cheap radius (a sufficient condition)."""
    corners = rectangle_corners_m(A, B)
    n_i = N * np.asarray(weights) / sum(weights)
    t_i = (MU * n_i * np.asarray(shares))[:, None] * np.stack(
        [np.cos(angles), np.sin(angles)], axis=1
    )
    cop = np.clip(n_i @ corners / N, [-A, -B], [A, B])  # on an edge to rounding
    r = corners - cop
    tangential = t_i.sum(axis=0)
    yaw = float(np.sum(r[:, 0] * t_i[:, 1] - r[:, 1] * t_i[:, 0]))
    lower, upper, out = _judge(cop, tangential, yaw)
    assert lower <= max(shares) + 1e-6
    assert upper <= lower * SLACK + 1e-6
    slide = np.hypot(*tangential) / (MU * N)
    twist = abs(yaw) / (MU * N * max(float(torsion_bound_m(*cop, A, B)), 1e-12))
    assert upper >= max(slide, twist) - 1e-6  # the exact value is, the polygon's less so
    assert lower >= max(slide, twist) / SLACK - 1e-6
    radius = float(torsion_radius_m(*cop, A, B))
    if radius > 1e-6:
        assert lower <= slide + abs(yaw) / (MU * N * radius) + 1e-6
    # the corner forces returned hold the wrench asked for
    assert out.residual[0] < 1e-6


def _brute_force_twist_m(cop, steps: int = 161) -> float:
    """The largest pure yaw moment over mu N of corner loads with CoP ``cop``, by brute force:
    over the one-parameter family of corner weights, the smallest over turning points ``c`` (a
    grid over the sole) of ``sum w_i |p_i - c|`` (no net force: the yaw is resisted about the
    weighted median of the loads)."""
    corners = rectangle_corners_m(A, B)
    u, v = cop[0] / A, cop[1] / B
    base = np.array([(1 + u) * (1 + v), (1 + u) * (1 - v), (1 - u) * (1 - v), (1 - u) * (1 + v)])
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    lo = max(-base[0], -base[2]) / 4
    hi = min(base[1], base[3]) / 4
    gx, gy = np.meshgrid(np.linspace(-A, A, steps), np.linspace(-B, B, steps))
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    dist = np.linalg.norm(grid[:, None] - corners[None], axis=2)  # (G, 4)
    best = 0.0
    for t in np.linspace(lo, hi, 81):
        w = base / 4 + t * sign
        best = max(best, float(np.min(dist @ w)))
    return best


@pytest.mark.parametrize("cop", [(0.03, 0.01), (0.06, 0.03), (-0.05, -0.02), (0.07, 0.0)])
def test_pure_yaw_capacity_matches_a_brute_force(cop) -> None:
    """Off-centre CoPs: the capacity implied by the LP's bracket contains the brute force's
    (grid of 161 x 161 turning points, 81 corner weights: about 0.5 % resolution)."""
    reference = _brute_force_twist_m(cop)
    tau = 0.5 * MU * N * reference
    lower, upper, _ = _judge(cop, (0.0, 0.0), tau)
    assert 0.5 / upper * (1 - 0.01) <= 0.5 / lower  # the bracket itself
    capacity_lo, capacity_hi = tau / (MU * N * upper), tau / (MU * N * lower)
    assert capacity_lo * (1 - 0.01) <= reference <= capacity_hi * (1 + 0.01)


def test_two_soles_in_one_plane_share_the_load() -> None:
    """Two side-by-side soles (10 cm apart) under a pure yaw moment about the midpoint: the
    eight corners resist more than one sole alone, and the two-sole LP finds it."""
    one = rectangle_corners_m(A, B)
    shift = np.array([0.0, 0.05])
    both = np.concatenate([one + shift, one - shift])
    mean_distance = float(np.mean(np.linalg.norm(both, axis=1)))  # equal loads, no net force
    tau = 0.9 * MU * N * mean_distance
    out = corner_utilisation(both[None], np.full((1, 8), MU), np.array([N]),
                             np.zeros((1, 2)), np.array([tau]))  # fmt: skip
    assert out.utilisation[0] < 1.0
    assert out.lower_bound[0] <= 0.9 + 1e-6


PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _random_wrenches(seed: int, samples: int = 60):
    """Two soles side by side (C = 8) with CoPs, forces and yaw moments near their limits."""
    rng = np.random.default_rng(seed)
    soles = rectangle_corners_m(A, B)
    side = np.array([0.0, 0.05])  # m, each sole 5 cm off the middle
    corners = np.concatenate([soles + side, soles - side])
    offsets = corners[None] - rng.uniform(-0.06, 0.06, (samples, 2))[:, None]
    normal = rng.uniform(50.0, 100.0, samples)
    tangential = rng.normal(0.0, 1.0, (samples, 2)) * normal[:, None] * 0.04
    yaw = rng.normal(0.0, 1.0, samples) * normal * 0.003
    return offsets, np.full((samples, 8), 0.06), normal, tangential, yaw


def test_a_sample_is_judged_alone_whatever_was_solved_before(monkeypatch) -> None:
    """HiGHS keeps its basis and its run-time clock between solves of one solver: the same
    samples judged again after other solves (more HiGHS time than its limit), or in another
    order, get the same corner forces and verdicts."""
    import slipplan.verification.corner_wrench as cw

    monkeypatch.setattr(cw, "_MAX_TIME_S", 0.05)
    first = corner_utilisation(*_random_wrenches(1))
    assert np.isfinite(first.utilisation).all()
    assert (first.utilisation > 1.0).any() and (first.utilisation <= 1.0).any()
    for seed in (2, 3, 4):  # about 0.2 s of HiGHS each, four times its limit
        corner_utilisation(*_random_wrenches(seed))
    again = corner_utilisation(*_random_wrenches(1))
    order = np.random.default_rng(5).permutation(60)
    shuffled = corner_utilisation(*(np.asarray(x)[order] for x in _random_wrenches(1)))
    for other, index in ((again, slice(None)), (shuffled, np.argsort(order))):
        np.testing.assert_array_equal(other.utilisation[index], first.utilisation)
        np.testing.assert_array_equal(other.normal_n[index], first.normal_n)


@pytest.mark.slow
def test_flat_wet_verdict_agrees_with_the_replay(tmp_path) -> None:
    """flat_wet (mu 0.1): its joints verify (the first lift-off needs about 0.91 of the exact
    sole cone, where the soft-finger bound said 1.05), and the MuJoCo replay with NAO's effort
    limits walks."""
    pytest.importorskip("mujoco")
    from slipplan.pipeline import run
    from slipplan.verification.simulate import simulate

    result = run(PROBLEMS / "flat_wet.toml", tmp_path / "wet")
    assert result.verified, result.report.summary()
    replay = simulate(result.trajectory, result.problem, plan=result.plan, torque_limits=True)
    assert replay.walks == result.verified
