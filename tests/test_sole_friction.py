"""The soft-finger bound shared by the planner and the verification
(:mod:`slipplan.model.sole_friction`)."""

from __future__ import annotations

import casadi
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.model.sole_friction import (
    disc_radius_m,
    soft_finger_rows,
    soft_finger_utilisation,
    torsion_bound_m,
    torsion_radius_m,
    twist_radius_m,
)
from slipplan.planner.physics import torsion_cone

A, B = 0.08, 0.044  # NAO's half sole


@settings(max_examples=200)
@given(
    f=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(0.5, 60)),
    tau=st.floats(-3, 3),
    mu=st.floats(0.05, 1.0),
    radius=st.floats(0.005, 0.09),
)
def test_planner_rows_and_verify_utilisation_are_one_condition(f, tau, mu, radius) -> None:
    """The planner's casadi rows (all >= 0) hold exactly when the verification's utilisation is
    at most 1, for the same radius."""
    force = np.array(f)
    along, linear, cone = torsion_cone()(force, [0, 0, 1.0], mu, tau / radius)
    rows = np.concatenate([linear.full().ravel(), cone.full().ravel()])  # DM -> numpy
    u = soft_finger_utilisation(np.hypot(f[0], f[1]), tau, f[2], mu, radius)
    if abs(float(u) - 1.0) > 1e-9:
        assert bool(np.all(rows >= 0.0)) == (float(u) <= 1.0)
    assert float(along) == f[2]
    # the shared rows are plain arithmetic: numpy gives the casadi function's numbers
    reach, squared = soft_finger_rows(f[2], f[0] ** 2 + f[1] ** 2, mu, tau / radius)
    np.testing.assert_allclose(rows, np.r_[reach, squared], rtol=1e-12, atol=1e-12)
    sym = soft_finger_rows(casadi.SX.sym("n"), casadi.SX.sym("t2"), mu, casadi.SX.sym("t"))
    assert all(isinstance(r, casadi.SX) for r in (*sym[0], *sym[1]))


@settings(max_examples=200)
@given(
    margin=st.floats(0.001, 0.043),
    u=st.floats(-1.0, 1.0),
    v=st.floats(-1.0, 1.0),
)
def test_the_planners_disc_radius_never_exceeds_the_sole_torsion_radius(margin, u, v) -> None:
    """Every CoP at least ``m`` inside each edge: ``m`` <= the largest mean distance there,
    so a wrench the planner accepts the verification accepts too."""
    x, y = u * (A - margin), v * (B - margin)
    assert disc_radius_m(margin) <= float(torsion_radius_m(x, y, A, B)) + 1e-12


@settings(max_examples=100)
@given(
    u=st.floats(-0.95, 0.95),
    v=st.floats(-0.95, 0.95),
    share=st.floats(0.0, 1.0),
    angle=st.floats(0.0, 2 * np.pi),
    twist_sign=st.sampled_from([-1.0, 1.0]),
)
def test_every_wrench_on_the_bound_is_realised_by_tractions_inside_their_cones(
    u, v, share, angle, twist_sign
) -> None:
    """Brute force of the sufficiency argument: equal loads at the corners of the largest
    rectangle centred on the CoP; traction ``mu p (1 - s) e`` (slide) plus ``mu p s`` around
    the CoP (twist) at each corner stays inside each corner's cone and sums to the force
    ``mu f_n (1 - s) e`` and the moment ``mu f_n s r``: utilisation exactly 1."""
    mu, fn = 0.4, 50.0
    x, y = u * A, v * B
    radius = float(torsion_radius_m(x, y, A, B))
    half = np.array([A - abs(x), B - abs(y)])
    corners = np.array([x, y]) + half * np.array([[1, 1], [-1, -1], [1, -1], [-1, 1]])
    assert np.all(np.abs(corners) <= [A + 1e-12, B + 1e-12])  # on the sole
    p = np.full(4, fn / 4)  # corner loads, N
    arm = corners - [x, y]
    dist = np.linalg.norm(arm, axis=1)
    np.testing.assert_allclose(p @ dist / fn, radius, atol=1e-12)
    e = np.array([np.cos(angle), np.sin(angle)])
    around = np.stack([-arm[:, 1], arm[:, 0]], axis=1) / dist[:, None]
    traction = mu * p[:, None] * ((1 - share) * e + share * twist_sign * around)
    assert np.all(np.linalg.norm(traction, axis=1) <= mu * p + 1e-9)
    f_t = traction.sum(axis=0)
    tau = float(np.sum(arm[:, 0] * traction[:, 1] - arm[:, 1] * traction[:, 0]))
    np.testing.assert_allclose(f_t, mu * fn * (1 - share) * e, atol=1e-9)
    np.testing.assert_allclose(tau, twist_sign * share * mu * fn * radius, atol=1e-9)
    np.testing.assert_allclose(
        soft_finger_utilisation(np.linalg.norm(f_t), tau, fn, mu, radius), 1.0, atol=1e-9
    )
    assert radius <= float(torsion_bound_m(x, y, A, B)) + 1e-12


@settings(max_examples=25, deadline=None)
@given(u=st.floats(-0.98, 0.98), v=st.floats(-0.98, 0.98))
def test_twist_radius_against_brute_force_and_its_bounds(u, v) -> None:
    """The exact twist radius ``max_t min_c sum w_i(t) |x_i - c|`` by brute force (a grid of
    medians c, 1 mm, and of corner weights t): never above it (the value is certified from
    below), within 3 % of it, between the cheap radius and the mean-distance bound."""
    x, y = u * A, v * B
    radius = float(twist_radius_m(x, y, A, B))
    corners = np.array([[A, B], [-A, -B], [A, -B], [-A, B]])
    base = np.array([(1 + u) * (1 + v), (1 - u) * (1 - v), (1 + u) * (1 - v), (1 - u) * (1 + v)])
    t = np.linspace(max(-base[0], -base[1]) / 4, min(base[2], base[3]) / 4, 101)
    w = np.maximum(base / 4 + t[:, None] * np.array([1, 1, -1, -1]), 0.0)  # (101, 4)
    gx, gy = np.meshgrid(np.linspace(-A, A, 161), np.linspace(-B, B, 89))
    grid = np.concatenate([np.stack([gx.ravel(), gy.ravel()], 1), corners])
    dist = np.linalg.norm(grid[:, None] - corners[None], axis=2)  # (G, 4)
    brute_upper = float(np.max(np.min(w @ dist.T, axis=1)))  # a grid c overestimates the min
    assert radius <= brute_upper + 1e-9
    assert radius >= 0.97 * brute_upper - 5e-4  # 1 mm grid, 101 weights
    assert float(torsion_radius_m(x, y, A, B)) - 1e-12 <= radius
    assert radius <= float(torsion_bound_m(x, y, A, B)) + 1e-12


def test_twist_radius_known_values() -> None:
    """Symmetric CoPs: the centre (equal corner loads, median at the centre) and the middles
    of the edges, where the cheap radius is already exact; a sample of the flat_wood plan's
    single support (CoP 53 mm behind the sole centre) gains a third over the cheap radius."""
    r = twist_radius_m([0.0, A, 0.0], [0.0, 0.0, B], A, B)
    np.testing.assert_allclose(r, [np.hypot(A, B), B, A], rtol=1e-6)
    back = float(twist_radius_m(-0.053, -0.004, A, B))
    assert 0.062 < back < 0.064 and back > 1.25 * float(torsion_radius_m(-0.053, -0.004, A, B))
