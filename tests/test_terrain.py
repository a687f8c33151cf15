"""Tests of the terrain family (slipplan.terrain): heights, normals, CasADi, friction maps."""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipplan.errors import ParameterError
from slipplan.terrain import Box, Flat, FrictionMap, FrictionPatch, Plane

FD_STEP_M = 1e-6
coords = st.floats(-3.0, 3.0, allow_nan=False)


def fd_gradient(terrain, x, y, h=FD_STEP_M):
    """Central finite differences of the numeric height."""
    gx = (terrain.height(x + h, y) - terrain.height(x - h, y)) / (2 * h)
    gy = (terrain.height(x, y + h) - terrain.height(x, y - h)) / (2 * h)
    return gx, gy


def normal_from_fd(terrain, x, y):
    gx, gy = fd_gradient(terrain, x, y)
    n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def casadi_height_jacobian(terrain, x0, y0, sym=casadi.SX):
    """casadi.jacobian of height_expr at a point, with SX or MX symbols."""
    x, y = sym.sym("x"), sym.sym("y")
    z = terrain.height_expr(x, y)
    jac = casadi.Function("j", [x, y], [casadi.jacobian(z, casadi.vertcat(x, y))])
    return np.asarray(jac(x0, y0), dtype=float).ravel()


def casadi_eval(fn, x, y):
    return np.asarray(fn(x, y), dtype=float).ravel()


def check_normal_properties(terrain, x, y):
    """Unit, upward, perpendicular to the two surface tangents (1, 0, dz/dx), (0, 1, dz/dy)."""
    n = terrain.normal(x, y)
    gx, gy = fd_gradient(terrain, x, y)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    assert np.all(n[..., 2] > 0)
    np.testing.assert_allclose(n[..., 0] + n[..., 2] * gx, 0.0, atol=1e-7)
    np.testing.assert_allclose(n[..., 1] + n[..., 2] * gy, 0.0, atol=1e-7)


# ------------------------------------------------------------------------------------- Flat
def test_flat_height_normal_and_regions():
    terrain = Flat(0.25)
    x = np.linspace(-2, 2, 12).reshape(3, 4)
    np.testing.assert_array_equal(terrain.height(x, 0.5), np.full((3, 4), 0.25))
    assert terrain.normal(x, 0.5).shape == (3, 4, 3)
    np.testing.assert_array_equal(terrain.normal(1.0, 2.0), [0.0, 0.0, 1.0])
    assert terrain.bounds() == (-math.inf, math.inf, -math.inf, math.inf)
    assert terrain.foothold_regions() == [Box(-math.inf, math.inf, -math.inf, math.inf, 0.25)]
    assert terrain.contains(1e9, -1e9)
    assert float(terrain.height_expr(3.0, -1.0)) == 0.25
    assert casadi_eval(terrain.normal_function(), 3.0, 1.0).tolist() == [0.0, 0.0, 1.0]


def test_flat_refuses_non_finite_height():
    with pytest.raises(ParameterError, match="z_m"):
        Flat(math.nan)


# ------------------------------------------------------------------------------------ Plane
@given(
    slope=st.floats(0.0, 1.4),
    direction=st.floats(-math.pi, math.pi),
    z0=st.floats(-1, 1),
    x=coords,
    y=coords,
)
def test_plane_matches_closed_form(slope, direction, z0, x, y):
    terrain = Plane(slope, direction, z0)
    along = x * math.cos(direction) + y * math.sin(direction)
    expected_n = [
        -math.sin(slope) * math.cos(direction),
        -math.sin(slope) * math.sin(direction),
        math.cos(slope),
    ]
    assert terrain.height(x, y) == pytest.approx(z0 + math.tan(slope) * along, abs=1e-12)
    np.testing.assert_allclose(terrain.normal(x, y), expected_n, atol=1e-12)
    # the CasADi expressions agree with the numeric ones
    assert float(terrain.height_expr(x, y)) == pytest.approx(float(terrain.height(x, y)), abs=1e-12)
    np.testing.assert_allclose(casadi_eval(terrain.normal_function(), x, y), expected_n, atol=1e-12)


def test_plane_normal_is_unit_and_perpendicular_to_tangents():
    terrain = Plane(math.radians(10), math.radians(30), 0.1)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-2, 2, (2, 50))
    check_normal_properties(terrain, x, y)
    # the normal is tilted from vertical by exactly the slope, towards the downhill side
    n = terrain.normal(0.0, 0.0)
    assert math.acos(n[2]) == pytest.approx(math.radians(10), abs=1e-12)
    assert terrain.height(math.cos(math.radians(30)), math.sin(math.radians(30))) > 0.1


@pytest.mark.parametrize("sym", [casadi.SX, casadi.MX])
def test_plane_casadi_jacobian_matches_finite_differences(sym):
    terrain = Plane(math.radians(15), math.radians(-60), 0.0)
    jac = casadi_height_jacobian(terrain, 0.3, -0.7, sym)
    np.testing.assert_allclose(jac, fd_gradient(terrain, 0.3, -0.7), atol=1e-8)


@pytest.mark.parametrize("slope", [-0.1, math.pi / 2, 2.0, math.nan, math.inf])
def test_plane_refuses_bad_slope(slope):
    with pytest.raises(ParameterError, match="slope_rad") as info:
        Plane(slope)
    assert "1.5708" in str(info.value) or "finite" in str(info.value)


def test_cached_functions_are_built_once_and_named():
    terrain = Plane(0.2)
    assert terrain.height_function() is terrain.height_function()
    assert terrain.normal_function() is terrain.normal_function()
    assert terrain.height_function().name() == "plane_height"
    assert terrain.normal_function().name() == "plane_normal"


def test_shapes_broadcast_and_mismatch_is_refused():
    terrain = Plane(0.1)
    assert terrain.height(np.zeros((4, 1)), np.zeros(3)).shape == (4, 3)
    assert terrain.normal(np.zeros((4, 1)), np.zeros(3)).shape == (4, 3, 3)
    with pytest.raises(ParameterError, match="y_m"):
        terrain.height(np.zeros(4), np.zeros(3))
    with pytest.raises(ParameterError, match="x_m"):
        terrain.height(math.nan, 0.0)


def test_box_validation_and_contains():
    box = Box(0.0, 1.0, -0.5, 0.5)
    np.testing.assert_array_equal(
        box.contains([0.0, 1.0, 1.1, 0.5], [0.5, -0.5, 0.0, 0.6]), [1, 1, 0, 0]
    )
    with pytest.raises(ParameterError, match="x_max_m"):
        Box(1.0, 0.0, 0.0, 1.0)
    with pytest.raises(ParameterError, match="y_min_m"):
        Box(0.0, 1.0, math.nan, 1.0)


# ----------------------------------------------------------------------------- FrictionMap
def brute_force_inside(polygon, x, y):
    """Winding-number point-in-polygon test, one point at a time (independent reference)."""
    winding = 0
    n = len(polygon)
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        cross = (bx - ax) * (y - ay) - (x - ax) * (by - ay)
        if ay <= y < by and cross > 0:
            winding += 1
        elif by <= y < ay and cross < 0:
            winding -= 1
    return winding != 0


def brute_force_mu(fmap, x, y):
    mu = fmap.default_mu
    for patch in fmap.patches:
        if brute_force_inside(patch.polygon_m, x, y):
            mu = patch.mu
    return mu


def brute_force_boundary_distance(polygon, x, y):
    """Distance from a point to the polygon's edges, one edge at a time."""
    best = math.inf
    n = len(polygon)
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        t = ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2)
        t = min(1.0, max(0.0, t))
        best = min(best, math.hypot(x - ax - t * (bx - ax), y - ay - t * (by - ay)))
    return best


L_SHAPE = ((0.0, 0.0), (2.0, 0.0), (2.0, 0.5), (0.5, 0.5), (0.5, 1.5), (0.0, 1.5))
MIXED = FrictionMap(
    0.9,
    (
        FrictionPatch.rectangle("ice", 0.25, 1.0, 1.6, -1.0, 1.0),
        FrictionPatch("wood", 0.5, L_SHAPE),
        FrictionPatch("tile", 0.7, ((-1.0, -1.0), (0.0, -0.2), (-1.2, 0.4))),
    ),
)


@given(x=st.floats(-1.5, 2.5), y=st.floats(-1.5, 2.0))
def test_mu_matches_brute_force_point_in_polygon(x, y):
    boundary = min(brute_force_boundary_distance(p.polygon_m, x, y) for p in MIXED.patches)
    if boundary > 1e-9:  # on a boundary the patch wins by definition (tested below)
        assert float(MIXED.mu(x, y)) == brute_force_mu(MIXED, x, y)


def test_mu_vectorised_last_patch_wins_and_patch_at():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1.5, 2.5, (2, 400))
    mu = MIXED.mu(x, y)
    assert mu.shape == (400,)
    assert mu.tolist() == [brute_force_mu(MIXED, a, b) for a, b in zip(x, y, strict=True)]
    # (1.2, 0.2) is in the ice rectangle and in the later L-shaped wood: wood wins
    assert MIXED.patch_at(1.2, 0.2).name == "wood"
    assert MIXED.patch_at(1.2, 0.8).name == "ice"
    assert MIXED.patch_at(-2.0, 2.0) is None
    assert float(MIXED.mu(-2.0, 2.0)) == 0.9
    # reversing the order makes the ice win where they overlap
    reversed_map = FrictionMap(0.9, tuple(reversed(MIXED.patches)))
    assert float(reversed_map.mu(1.2, 0.2)) == 0.25
    # a point on a boundary belongs to the patch
    assert (
        float(FrictionMap(0.9, (FrictionPatch.rectangle("ice", 0.2, 0, 1, 0, 1),)).mu(1.0, 0.5))
        == 0.2
    )


@given(
    x=st.floats(-1.5, 2.5),
    y=st.floats(-1.5, 2.0),
    radius=st.floats(0.0, 0.6),
    angle=st.floats(0, 2 * math.pi),
    fraction=st.floats(0, 1),
)
def test_min_mu_within_is_conservative(x, y, radius, angle, fraction):
    bound = float(MIXED.min_mu_within(x, y, radius))
    # every point of the disc has at least that mu (a ring of points plus a random one)
    rho = radius * np.append(np.linspace(0, 1, 6), fraction)
    phi = np.append(np.full(6, angle), angle + 1.0)
    for k in range(8):
        px = x + rho * np.cos(phi + k * math.pi / 4)
        py = y + rho * np.sin(phi + k * math.pi / 4)
        assert np.all(MIXED.mu(px, py) >= bound)
    assert bound <= float(MIXED.mu(x, y))


def test_min_mu_within_values():
    fmap = FrictionMap(0.9, (FrictionPatch.rectangle("ice", 0.25, 1.0, 2.0, -1.0, 1.0),))
    assert float(fmap.min_mu_within(0.5, 0.0, 0.4)) == 0.9  # the ice is 0.5 m away
    assert float(fmap.min_mu_within(0.5, 0.0, 0.5)) == 0.25  # it touches the disc
    assert float(fmap.min_mu_within(1.5, 0.0, 0.2)) == 0.25  # disc inside the ice: no default
    carpet = FrictionMap(0.5, (FrictionPatch.rectangle("carpet", 0.9, 0.0, 1.0, 0.0, 1.0),))
    assert float(carpet.min_mu_within(0.5, 0.5, 0.4)) == 0.9
    assert float(carpet.min_mu_within(0.5, 0.5, 0.6)) == 0.5  # disc reaches the default
    assert carpet.min_mu_within(np.zeros((2, 3)), 0.5, 0.1).shape == (2, 3)
    with pytest.raises(ParameterError, match="radius_m"):
        carpet.min_mu_within(0.0, 0.0, -0.1)


def test_regions_for_box():
    names = [p.name for p in MIXED.regions_for(Box(1.1, 1.3, 0.6, 0.9))]
    assert names == ["ice"]
    assert [p.name for p in MIXED.regions_for(Box(-math.inf, math.inf, 0.6, 0.9))] == [
        "ice",
        "wood",
    ]
    assert MIXED.regions_for(Box(3.0, 4.0, 3.0, 4.0)) == ()
    # touching along an edge only (zero area) is no overlap
    assert MIXED.regions_for(Box(1.6, 1.7, 0.6, 0.9)) == ()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"name": "ice", "mu": 0.0, "polygon_m": L_SHAPE}, "mu"),
        ({"name": "ice", "mu": math.inf, "polygon_m": L_SHAPE}, "mu"),
        ({"name": "ice", "mu": -0.3, "polygon_m": L_SHAPE}, "mu"),
        ({"name": "ice", "mu": 0.3, "polygon_m": ((0, 0), (1, 0))}, "ice.polygon_m"),
        ({"name": "ice", "mu": 0.3, "polygon_m": ((0, 0), (1, 0), (2, 0))}, "ice.polygon_m"),
        (
            {"name": "ice", "mu": 0.3, "polygon_m": ((0, 0), (1, 1), (1, 0), (0, 1))},
            "ice.polygon_m",
        ),
        (
            {"name": "ice", "mu": 0.3, "polygon_m": ((0, 0), (0, 0), (1, 0), (0, 1))},
            "ice.polygon_m",
        ),
        ({"name": "ice", "mu": 0.3, "polygon_m": ((0, 0), (math.nan, 0), (0, 1))}, "ice.polygon_m"),
        ({"name": "", "mu": 0.3, "polygon_m": L_SHAPE}, "name"),
    ],
)
def test_friction_patch_validation(kwargs, name):
    with pytest.raises(ParameterError) as info:
        FrictionPatch(**kwargs)
    assert info.value.name == name


def test_friction_map_validation():
    with pytest.raises(ParameterError, match="default_mu"):
        FrictionMap(0.0)
    with pytest.raises(ParameterError, match=r"patches\[0\]"):
        FrictionMap(0.5, ("ice",))
    with pytest.raises(ParameterError, match="x_max"):
        FrictionPatch.rectangle("ice", 0.2, 1.0, 1.0, 0.0, 1.0)
