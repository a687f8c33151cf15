"""Tests of the terrain family (slipplan.terrain): heights, normals, CasADi, friction maps."""

from __future__ import annotations

import importlib.util
import math
import pickle
from pathlib import Path

import casadi
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipplan.errors import DataFileError, ParameterError
from slipplan.terrain import Box, Flat, FrictionMap, FrictionPatch, HeightMap, Plane, Steps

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
        ({"name": "ice", "mu": 0.0, "polygon_m": L_SHAPE}, "ice.mu"),
        ({"name": "ice", "mu": math.inf, "polygon_m": L_SHAPE}, "ice.mu"),
        ({"name": "ice", "mu": -0.3, "polygon_m": L_SHAPE}, "ice.mu"),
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


# ------------------------------------------------------------------------------------ Steps
STAIRS = Steps([0.2, 0.4, 0.6], [0.0, 0.02, 0.04, 0.06], edge_margin_m=0.01)
MIXED_STEPS = Steps([-0.5, 0.1, 0.25, 1.0], [0.3, -0.2, 0.5, 0.5, 0.1], edge_margin_m=0.03)


@pytest.mark.parametrize("terrain", [STAIRS, MIXED_STEPS])
def test_steps_numeric_height_is_exact_on_treads(terrain):
    edges, heights = terrain.edges_x_m, terrain.heights_m
    lows = np.r_[edges[0] - 5.0, edges]
    highs = np.r_[edges, edges[-1] + 5.0]
    rng = np.random.default_rng(1)
    for lo, hi, z in zip(lows, highs, heights, strict=True):
        x = rng.uniform(lo, hi, 200)
        x = x[x < hi]
        assert np.all(terrain.height(x, rng.uniform(-3, 3, x.size)) == z)
    # a point exactly on an edge belongs to the tread after it
    np.testing.assert_array_equal(terrain.height(edges, 0.0), heights[1:])
    np.testing.assert_array_equal(terrain.height(np.nextafter(edges, -np.inf), 0.0), heights[:-1])
    np.testing.assert_array_equal(
        terrain.normal(edges, 0.0), np.tile([0.0, 0.0, 1.0], (edges.size, 1))
    )


@pytest.mark.parametrize("terrain", [STAIRS, MIXED_STEPS])
def test_steps_casadi_height_matches_treads_in_foothold_regions(terrain):
    fn = terrain.height_function()
    for box in terrain.foothold_regions():
        lo = box.x_min_m if math.isfinite(box.x_min_m) else box.x_max_m - 2.0
        hi = box.x_max_m if math.isfinite(box.x_max_m) else box.x_min_m + 2.0
        x = np.r_[np.linspace(lo, hi, 101), lo, hi]  # the margin itself is the worst case
        smooth = casadi_eval(fn, x.reshape(1, -1), np.zeros((1, x.size)))
        assert np.max(np.abs(smooth - box.z_m)) < 1e-9
        np.testing.assert_array_equal(terrain.height(x, 0.0), box.z_m)
        normals = np.asarray(terrain.normal_function()(x.reshape(1, -1), 0.0)).T
        np.testing.assert_allclose(normals, np.tile([0.0, 0.0, 1.0], (x.size, 1)), atol=1e-6)


def test_steps_regions_are_treads_minus_margin():
    regions = STAIRS.foothold_regions()
    assert [r.z_m for r in regions] == [0.0, 0.02, 0.04, 0.06]
    assert regions[0].x_min_m == -math.inf and regions[-1].x_max_m == math.inf
    for box, edge in zip(regions[:-1], STAIRS.edges_x_m, strict=True):
        assert box.x_max_m == pytest.approx(edge - 0.01)
    for box, edge in zip(regions[1:], STAIRS.edges_x_m, strict=True):
        assert box.x_min_m == pytest.approx(edge + 0.01)
    # no region reaches within the margin of an edge
    rng = np.random.default_rng(2)
    for edge in STAIRS.edges_x_m:
        x = edge + rng.uniform(-0.0099, 0.0099, 100)
        assert not any(np.any(r.contains(x, 0.0)) for r in regions)


@pytest.mark.parametrize("sym", [casadi.SX, casadi.MX])
def test_steps_smoothed_height_derivative_matches_finite_differences(sym):
    fn = STAIRS.height_function()
    for x0 in [0.2, 0.2003, 0.3995, 0.41, 0.55]:  # across and beside the transitions
        h = 1e-7
        fd = (float(fn(x0 + h, 0.1)) - float(fn(x0 - h, 0.1))) / (2 * h)
        jac = casadi_height_jacobian(STAIRS, x0, 0.1, sym)
        assert jac[0] == pytest.approx(fd, rel=1e-5, abs=1e-7)
        assert jac[1] == 0.0
        n = casadi_eval(STAIRS.normal_function(), x0, 0.1)
        np.testing.assert_allclose(
            n, np.array([-jac[0], 0.0, 1.0]) / math.hypot(jac[0], 1.0), atol=1e-12
        )


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (([0.4, 0.2], [0, 1, 2]), "edges_x_m"),
        (([0.2, 0.2], [0, 1, 2]), "edges_x_m"),
        (([], [0.0]), "edges_x_m"),
        (([0.2, 0.4], [0, 1]), "heights_m"),
        (([0.2, 0.4], [0, 1, math.nan]), "heights_m"),
        (([0.2, 0.3], [0, 1, 2], 0.05), "edge_margin_m"),
        (([0.2, 0.3], [0, 1, 2], 0.0), "edge_margin_m"),
    ],
)
def test_steps_validation(args, name):
    with pytest.raises(ParameterError) as info:
        Steps(*args)
    assert info.value.name == name


# -------------------------------------------------------------------------------- HeightMap
RNG_GRID = np.random.default_rng(5).normal(scale=0.01, size=(7, 11))
RANDOM_MAP = HeightMap(RNG_GRID, 0.05, (0.3, -0.2))


def smooth_surface(x, y):
    return 0.02 * np.sin(2.0 * x) * np.cos(3.0 * y) + 0.01 * x


def smooth_map():
    xs = -0.4 + 0.02 * np.arange(81)
    ys = 0.1 + 0.02 * np.arange(41)
    xx, yy = np.meshgrid(xs, ys)
    return HeightMap(smooth_surface(xx, yy), 0.02, (-0.4, 0.1))


def interior_points(terrain, n, seed, inset=0.01):
    x_min, x_max, y_min, y_max = terrain.bounds()
    rng = np.random.default_rng(seed)
    return rng.uniform(x_min + inset, x_max - inset, n), rng.uniform(
        y_min + inset, y_max - inset, n
    )


def test_heightmap_reproduces_grid_values_at_nodes():
    xx, yy = np.meshgrid(RANDOM_MAP.node_x_m, RANDOM_MAP.node_y_m)
    np.testing.assert_allclose(RANDOM_MAP.height(xx, yy), RNG_GRID, atol=1e-12)
    assert RANDOM_MAP.bounds() == pytest.approx((0.3, 0.8, -0.2, 0.1))


def test_heightmap_is_casadis_own_bspline_interpolant():
    """The axis-by-axis fit equals casadi.interpolant("bspline"), fitted in one system."""
    grid = np.random.default_rng(14).normal(scale=0.01, size=(9, 13))
    terrain = HeightMap(grid, 0.04, (-0.1, 0.2))
    reference = casadi.interpolant(
        "ref", "bspline", [terrain.node_x_m, terrain.node_y_m], grid.ravel(order="C")
    )
    x, y = interior_points(terrain, 100, 15, inset=0.0)
    expected = np.asarray(reference(np.vstack([x, y])), dtype=float).ravel()
    np.testing.assert_allclose(terrain.height(x, y), expected, atol=1e-12)
    p = casadi.MX.sym("p", 2)
    ref_jac = casadi.Function("rj", [p], [casadi.jacobian(reference(p), p)])
    for x0, y0 in zip(x[:10], y[:10], strict=True):
        np.testing.assert_allclose(
            casadi_height_jacobian(terrain, x0, y0),
            np.asarray(ref_jac([x0, y0])).ravel(),
            atol=1e-9,
        )


def test_heightmap_of_a_plane_is_that_plane():
    plane = Plane(math.radians(12), math.radians(40), 0.05)
    xs, ys = 0.1 * np.arange(6), -0.3 + 0.1 * np.arange(5)
    xx, yy = np.meshgrid(xs, ys)
    terrain = HeightMap(plane.height(xx, yy), 0.1, (0.0, -0.3))
    x, y = interior_points(terrain, 50, 7, inset=0.0)
    np.testing.assert_allclose(terrain.height(x, y), plane.height(x, y), atol=1e-12)
    np.testing.assert_allclose(terrain.normal(x, y), plane.normal(x, y), atol=1e-10)
    # on the domain's edges and corners too (where an NLP bound may hold a foothold)
    x = np.array([0.0, 0.5, 0.0, 0.5, 0.25, 0.25, 0.0, 0.5])
    y = np.array([-0.3, -0.3, 0.1, 0.1, -0.3, 0.1, -0.05, -0.05])
    np.testing.assert_allclose(terrain.normal(x, y), plane.normal(x, y), atol=1e-10)
    np.testing.assert_allclose(terrain.height(x, y), plane.height(x, y), atol=1e-12)


def test_heightmap_interpolates_a_smooth_surface_with_the_right_axes():
    terrain = smooth_map()  # 81 columns (x) x 41 rows (y): a transposition would be caught
    x, y = interior_points(terrain, 200, 8)
    np.testing.assert_allclose(terrain.height(x, y), smooth_surface(x, y), atol=1e-7)
    h = 1e-6
    gx = (smooth_surface(x + h, y) - smooth_surface(x - h, y)) / (2 * h)
    gy = (smooth_surface(x, y + h) - smooth_surface(x, y - h)) / (2 * h)
    expected = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    np.testing.assert_allclose(terrain.normal(x, y), expected, atol=1e-4)


@pytest.mark.parametrize("sym", [casadi.SX, casadi.MX])
def test_heightmap_casadi_jacobian_matches_finite_differences(sym):
    x, y = interior_points(RANDOM_MAP, 10, 9)
    for x0, y0 in zip(x, y, strict=True):
        jac = casadi_height_jacobian(RANDOM_MAP, x0, y0, sym)
        np.testing.assert_allclose(jac, fd_gradient(RANDOM_MAP, x0, y0), atol=1e-7)


def test_heightmap_normal_is_unit_and_has_a_second_derivative():
    x, y = interior_points(RANDOM_MAP, 60, 10)
    check_normal_properties(RANDOM_MAP, x, y)
    xs, ys = casadi.MX.sym("x"), casadi.MX.sym("y")
    n = RANDOM_MAP.normal_expr(xs, ys)
    dn = casadi.Function("dn", [xs, ys], [casadi.jacobian(n, casadi.vertcat(xs, ys))])
    h = 1e-6
    for x0, y0 in zip(x[:5], y[:5], strict=True):
        fd_x = (RANDOM_MAP.normal(x0 + h, y0) - RANDOM_MAP.normal(x0 - h, y0)) / (2 * h)
        fd_y = (RANDOM_MAP.normal(x0, y0 + h) - RANDOM_MAP.normal(x0, y0 - h)) / (2 * h)
        np.testing.assert_allclose(np.asarray(dn(x0, y0)), np.c_[fd_x, fd_y], atol=1e-5)


@given(u=st.floats(0, 1), v=st.floats(0, 1))
def test_numeric_and_casadi_agree_at_random_points(u, v):
    for terrain in (RANDOM_MAP, Plane(0.3, 1.0, 0.2), Flat(-0.1)):
        x_min, x_max, y_min, y_max = terrain.bounds()
        x = x_min + u * (x_max - x_min) if math.isfinite(x_min) else 4 * u - 2
        y = y_min + v * (y_max - y_min) if math.isfinite(y_min) else 4 * v - 2
        xs, ys = casadi.MX.sym("x"), casadi.MX.sym("y")
        fn = casadi.Function(
            "f", [xs, ys], [terrain.height_expr(xs, ys), terrain.normal_expr(xs, ys)]
        )
        z, n = fn(x, y)
        assert float(z) == pytest.approx(float(terrain.height(x, y)), abs=1e-12)
        np.testing.assert_allclose(np.asarray(n).ravel(), terrain.normal(x, y), atol=1e-12)
    for box in STAIRS.foothold_regions():
        x = (
            box.x_min_m + u * (box.x_max_m - box.x_min_m)
            if math.isfinite(box.x_max_m - box.x_min_m)
            else 0.7 + u
        )
        if box.x_min_m <= x <= box.x_max_m:
            assert float(STAIRS.height_expr(x, v)) == pytest.approx(
                float(STAIRS.height(x, v)), abs=1e-9
            )


def test_heightmap_outside_domain_numeric_refuses_casadi_clamps():
    with pytest.raises(ParameterError, match=r"x_m=0\.9.*\[0\.3, 0\.8\] m"):
        RANDOM_MAP.height([0.5, 0.9], 0.0)
    with pytest.raises(ParameterError, match="y_m"):
        RANDOM_MAP.normal(0.5, -0.5)
    assert not RANDOM_MAP.contains(0.9, 0.0) and RANDOM_MAP.contains(0.8, 0.1)
    assert float(RANDOM_MAP.height_expr(2.0, 0.05)) == pytest.approx(
        float(RANDOM_MAP.height(0.8, 0.05))
    )
    assert RANDOM_MAP.foothold_regions() == [Box(*RANDOM_MAP.bounds())]


# ------------------------------------------------------------------------------ grid files
PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def write_csv(path, grid):
    path.write_text("\n".join(",".join(repr(float(v)) for v in row) for row in grid) + "\n")
    return path


def test_heightmap_files_round_trip(tmp_path):
    csv_path = write_csv(tmp_path / "grid.csv", RNG_GRID)
    npy_path = tmp_path / "grid.NPY"
    with npy_path.open("wb") as stream:  # np.save would append ".npy" to this name
        np.save(stream, RNG_GRID.astype(np.float32))
    from_csv = HeightMap.from_file(csv_path, 0.05, (0.3, -0.2))
    from_npy = HeightMap.from_file(npy_path, 0.05, (0.3, -0.2))
    np.testing.assert_array_equal(from_csv.grid_m, RNG_GRID)
    np.testing.assert_allclose(from_npy.grid_m, RNG_GRID, atol=1e-8)
    x, y = interior_points(RANDOM_MAP, 20, 11)
    np.testing.assert_allclose(from_csv.height(x, y), RANDOM_MAP.height(x, y), atol=1e-15)


def test_shipped_rough_heightmap_is_gentle_and_regenerates_exactly(tmp_path):
    terrain = HeightMap.from_file(PROBLEMS / "rough_heightmap.csv", 0.02, (0.0, -0.5))
    assert terrain.grid_m.shape == (51, 101)
    assert terrain.bounds() == pytest.approx((0.0, 2.0, -0.5, 0.5))
    assert 0.001 < np.max(np.abs(terrain.grid_m)) <= 0.005  # a few mm of bumps
    x, y = interior_points(terrain, 500, 12, inset=0.0)
    assert np.all(terrain.normal(x, y)[:, 2] > math.cos(math.radians(5)))  # gentle slopes
    spec = importlib.util.spec_from_file_location(
        "make_rough", PROBLEMS / "make_rough_heightmap.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "again.csv"
    assert module.main(["-o", str(out)]) == 0
    assert out.read_bytes() == (PROBLEMS / "rough_heightmap.csv").read_bytes()
    with pytest.raises(SystemExit):
        module.main(["-o", str(out)])  # refuses to overwrite without --force


def bad_file(tmp_path, kind):
    grid = np.zeros((5, 6))
    if kind == "nan.csv":
        path = tmp_path / kind
        path.write_text("0,0,0,0\n0,nan,0,0\n0,0,0,0\n0,0,0,0\n")
    elif kind == "inf.npy":
        grid[2, 3] = np.inf
        np.save(tmp_path / kind, grid)
    elif kind == "absurd.csv":
        grid[4, 1] = 1.0e3
        write_csv(tmp_path / kind, grid)
    elif kind == "1d.npy":
        np.save(tmp_path / kind, np.zeros(20))
    elif kind == "3d.npy":
        np.save(tmp_path / kind, np.zeros((4, 4, 4)))
    elif kind == "small.csv":
        write_csv(tmp_path / kind, np.zeros((3, 10)))
    elif kind == "ragged.csv":
        (tmp_path / kind).write_text("0,0,0,0\n0,0,0\n0,0,0,0\n0,0,0,0\n")
    elif kind == "text.csv":
        (tmp_path / kind).write_text("0,0,0,0\n0,zero,0,0\n0,0,0,0\n0,0,0,0\n")
    elif kind == "empty.csv":
        (tmp_path / kind).write_text("# only a comment\n\n")
    elif kind == "object.npy":
        np.save(tmp_path / kind, np.array([[0.0] * 4] * 3 + [[0.0, 0.0, 0.0, "x"]], dtype=object))
    elif kind == "pickle.npy":
        (tmp_path / kind).write_bytes(pickle.dumps({"grid": [[0.0] * 4] * 4}))
    elif kind == "complex.npy":
        np.save(tmp_path / kind, np.zeros((4, 4), dtype=complex))
    elif kind == "large.npy":
        np.save(tmp_path / kind, np.zeros((4097, 4)))
    elif kind == "large.csv":
        (tmp_path / kind).write_text("0,0,0,0\n" * 4097)
    elif kind == "grid.txt":
        write_csv(tmp_path / kind, grid)
    elif kind == "grid.npz":
        np.savez(tmp_path / kind, grid=grid)
    return tmp_path / kind


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("nan.csv", r"row 1, column 1.*finite"),
        ("inf.npy", r"value inf at row 2, column 3 is invalid: expected finite"),
        ("absurd.csv", r"value 1000\.0 at row 4, column 1.*\[-100, 100\] m"),
        ("1d.npy", r"<array shape \(20,\)> is invalid.*2-D"),
        ("3d.npy", r"shape \(4, 4, 4\).*2-D"),
        ("small.csv", r"shape \(3, 10\).*between 4 and 4096"),
        ("ragged.csv", r"line 2: 3 values, expected 4"),
        ("text.csv", r"line 2: not a number"),
        ("empty.csv", r"no data rows"),
        ("object.npy", r"not a plain numeric \.npy"),
        ("pickle.npy", r"not a plain numeric \.npy"),
        ("complex.npy", r"dtype complex128.*real numbers"),
        ("large.npy", r"\(4097, 4\) is too large: at most 4096"),
        ("large.csv", r"line 4097: grid too large: at most 4096"),
        ("grid.txt", r"unsupported suffix '\.txt'"),
        ("grid.npz", r"unsupported suffix '\.npz'"),
        ("missing.csv", r"no such file"),
    ],
)
def test_bad_grid_files_give_clear_errors(tmp_path, kind, message):
    path = bad_file(tmp_path, kind)
    with pytest.raises(DataFileError, match=message) as info:
        HeightMap.from_file(path, 0.02)
    assert info.value.path == str(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "name", "message"),
    [
        ({"grid_m": np.zeros((3, 8))}, "grid_m", "between 4 and 4096"),
        ({"grid_m": np.zeros(16)}, "grid_m", "2-D"),
        ({"grid_m": np.full((4, 4), np.nan)}, "grid_m", "finite"),
        ({"grid_m": [["a"] * 4] * 4}, "grid_m", "2-D"),
        ({"grid_m": np.full((4, 4), -200.0)}, "grid_m", r"\[-100, 100\] m"),
        ({"resolution_m": 0.0}, "resolution_m", r"\(0, 10\] m"),
        ({"resolution_m": math.inf}, "resolution_m", "finite"),
        ({"origin_m": (0.0,)}, "origin_m", r"\(\.\.\., 2\)"),
        ({"origin_m": (0.0, math.nan)}, "origin_m", "finite"),
    ],
)
def test_heightmap_parameter_validation(kwargs, name, message):
    args = {"grid_m": np.zeros((4, 4)), "resolution_m": 0.1, "origin_m": (0.0, 0.0)} | kwargs
    with pytest.raises(ParameterError, match=message) as info:
        HeightMap(**args)
    assert info.value.name == name


def test_reprs_tell_different_terrains_apart():
    """Caches key on repr: terrains that differ must not share one (the planner relies on it)."""
    other = RNG_GRID.copy()
    other[3, 4] += 1e-6
    a, b = HeightMap(RNG_GRID, 0.05, (0.3, -0.2)), HeightMap(other, 0.05, (0.3, -0.2))
    assert repr(a) == repr(RANDOM_MAP) and repr(a) != repr(b)
    assert repr(Steps([0.2], [0.0, 0.02])) != repr(Steps([0.2], [0.0, 0.03]))
    assert repr(Plane(0.1, 0.2)) != repr(Plane(0.1, 0.2 + 1e-12))
    assert repr(Flat(0.0)) != repr(Flat(1e-9))


def test_terrains_compare_by_value_and_pickle():
    terrains = [Flat(0.1), Plane(0.2, 0.3), STAIRS, RANDOM_MAP]
    for terrain in terrains:
        terrain.normal_function()  # a cached casadi Function must not break pickling
        copy = pickle.loads(pickle.dumps(terrain))
        assert copy == terrain and hash(copy) == hash(terrain)
        x, y = interior_points(RANDOM_MAP, 5, 13)
        np.testing.assert_array_equal(copy.height(x, y), terrain.height(x, y))
        np.testing.assert_array_equal(copy.normal(x, y), terrain.normal(x, y))
    assert Flat(0.0) != Plane(0.0) and Flat(0.0) == Flat(0.0) and Flat(0.0) != 0.0
    assert HeightMap(RNG_GRID, 0.05) != HeightMap(RNG_GRID, 0.05, (0.0, 1e-9))
    assert pickle.loads(pickle.dumps(MIXED)) == MIXED
