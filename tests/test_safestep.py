"""Maximum safe step: closed forms against brute force on the region grid and on slopes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.errors import NoSafeStep, ParameterError
from slipplan.model.critical_mu import critical_mu_sweep
from slipplan.model.regions import Region
from slipplan.model.robot import RobotParams
from slipplan.model.safestep import SURFACES, max_safe_step, surface_table
from slipplan.model.stance import check_stance

L_MAX = 0.2


def _feasible_on_slope(
    mu: float, slope_deg: float, policy: str, direction: str, D: float, res: float = 5e-4
) -> bool:
    """Brute force: any hip cell with both feet sticking, legs in range, weight carried."""
    th = np.deg2rad(slope_deg) * (1.0 if direction == "up" else -1.0)
    along = np.array([np.cos(th), 0.0, np.sin(th)])
    normal = np.array([-np.sin(th), 0.0, np.cos(th)])
    front = D * along
    xs = np.arange(-0.02, front[0] + 0.02, res) if policy == "free" else np.array([front[0] / 2])
    zs = np.arange(min(0.0, front[2]) - 0.01, max(0.0, front[2]) + L_MAX + 0.01, res)
    xx, zz = np.meshgrid(xs, zs)
    com = np.stack([xx, np.zeros_like(xx), zz], axis=-1)
    feet = np.broadcast_to(np.array([[0.0, 0.0, 0.0], front]), (*xx.shape, 2, 3))
    r = check_stance(feet, com, mu, normal=normal)
    return bool(np.any(r.all_stick & np.all(r.leg_in_range, axis=-1) & r.balanced))


def test_flat_free_step_matches_brute_force_over_the_region_grid() -> None:
    D = np.arange(1, 280) * 1e-3
    sweep = critical_mu_sweep(D)
    for mu in (0.25, 0.5, 0.7, 0.9):
        best = max(c.D_m for c in sweep if np.any(c.labels(mu) == Region.STICK))
        closed = float(max_safe_step(mu).step_m)
        np.testing.assert_allclose(closed, 2 * L_MAX * mu / np.sqrt(1 + mu**2))
        assert closed - 3e-3 <= best < closed  # supremum: never reached, approached on 1 mm


@settings(max_examples=8)
@given(
    mu=st.floats(0.2, 1.5),
    frac=st.floats(0.0, 0.85),
    policy=st.sampled_from(["free", "centred"]),
    direction=st.sampled_from(["up", "down"]),
)
def test_sloped_step_matches_brute_force(
    mu: float, frac: float, policy: str, direction: str
) -> None:
    slope_deg = float(np.rad2deg(frac * np.arctan(mu)))
    res = max_safe_step(mu, slope_deg, policy=policy, direction=direction)
    D = float(res.step_m)
    if D > 8e-3:
        assert _feasible_on_slope(mu, slope_deg, policy, direction, D - 4e-3)
    assert not _feasible_on_slope(mu, slope_deg, policy, direction, D)
    assert not _feasible_on_slope(mu, slope_deg, policy, direction, D + 1e-3)


def test_centred_step_where_the_short_leg_binds_matches_brute_force() -> None:
    res = max_safe_step(5.0, 68.0, policy="centred")
    assert res.binding == "leg_length"
    D = float(res.step_m)
    assert 2 * L_MAX * np.sin(np.arctan(5.0) - np.deg2rad(68)) / np.cos(np.deg2rad(68)) > D
    assert _feasible_on_slope(5.0, 68.0, "centred", "up", D - 2e-3)
    assert not _feasible_on_slope(5.0, 68.0, "centred", "up", D + 5e-4)


@given(mu=st.floats(0.1, 3.0), frac=st.floats(0.0, 0.99))
def test_closed_forms_and_the_limiting_posture(mu: float, frac: float) -> None:
    phi = np.arctan(mu)
    theta = frac * phi
    deg = float(np.rad2deg(theta))
    free_up = max_safe_step(mu, deg)
    free_down = max_safe_step(mu, deg, direction="down")
    np.testing.assert_allclose(free_up.step_m, 2 * L_MAX * np.sin(phi))  # slope-independent
    np.testing.assert_allclose(free_down.step_m, free_up.step_m)
    centred = max_safe_step(mu, deg, policy="centred")
    if centred.binding == "friction+leg_length":
        expected = 2 * L_MAX * np.sin(phi - theta) / np.cos(theta)
        np.testing.assert_allclose(centred.step_m, expected, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(centred.com_m[0], centred.horizontal_step_m / 2, atol=1e-12)
    assert centred.step_m <= free_up.step_m * (1 + 1e-12)
    # At the optimum both legs of the free policy are at L_max and on the cone's edge.
    th = np.deg2rad(deg)
    front = float(free_up.step_m) * np.array([np.cos(th), 0.0, np.sin(th)])
    st_ = check_stance([[0, 0, 0], front], free_up.com_m, mu, normal=[-np.sin(th), 0.0, np.cos(th)])
    np.testing.assert_allclose(st_.leg_length_m, L_MAX, rtol=1e-9)
    np.testing.assert_allclose(st_.angle_margin_rad, 0.0, atol=1e-9)
    assert st_.balanced
    # Walking down mirrors the posture: same height above the plane.
    np.testing.assert_allclose(free_down.com_height_m, free_up.com_height_m)


@given(scale=st.floats(0.5, 3.0), mu=st.floats(0.1, 2.0))
def test_step_scales_with_the_legs(scale: float, mu: float) -> None:
    robot = RobotParams(leg_min_m=0.001, leg_max_m=L_MAX * scale)
    np.testing.assert_allclose(
        max_safe_step(mu, robot=robot).step_m, scale * max_safe_step(mu).step_m, rtol=1e-12
    )


def test_vectorised_equals_scalar_calls_and_infeasible_gives_nan() -> None:
    mus = np.array([[0.1, 0.25], [0.5, 0.9]])
    slopes = np.array([10.0, 5.0])
    res = max_safe_step(mus, slopes, policy="centred")
    assert res.step_m.shape == (2, 2) and res.com_m.shape == (2, 2, 3)
    assert not res.feasible[0, 0] and np.isnan(res.step_m[0, 0]) and res.binding[0, 0] == "slope"
    assert "friction angle" in res.reason[0, 0] and res.reason[1, 1] == ""
    for i in range(2):
        for j in range(2):
            if res.feasible[i, j]:
                one = max_safe_step(float(mus[i, j]), float(slopes[j]), policy="centred")
                assert one.step_m == res.step_m[i, j]


def test_scalar_beyond_or_at_the_friction_angle_raises_no_safe_step() -> None:
    with pytest.raises(NoSafeStep) as info:
        max_safe_step(0.25, 20.0)
    assert "friction angle" in info.value.reason and info.value.mu == 0.25
    with pytest.raises(NoSafeStep):
        max_safe_step(1.0, 45.0)  # exactly on the friction angle: limiting, not safe


def test_surface_table_defaults_and_user_surfaces() -> None:
    table = surface_table()
    assert table.names == ("ice", "wood", "carpet")
    np.testing.assert_array_equal(table.steps.mu, [SURFACES[n] for n in table.names])
    rows = surface_table({"tile": 0.3, "rubber": 1.2}, slope_deg=20.0).rows()
    assert [r["surface"] for r in rows] == ["tile", "rubber"]
    assert rows[0]["step_m"] is None and "friction angle" in rows[0]["reason"]
    assert rows[1]["step_m"] == pytest.approx(float(max_safe_step(1.2, 20.0).step_m))


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: max_safe_step(0.0), "mu"),
        (lambda: max_safe_step(np.nan), "mu"),
        (lambda: max_safe_step(0.5, 90.0), "slope_deg"),
        (lambda: max_safe_step(0.5, -1.0), "slope_deg"),
        (lambda: max_safe_step(0.5, np.nan), "slope_deg"),
        (lambda: max_safe_step([0.5, 0.6], [1.0, 2.0, 3.0]), "mu/slope_deg"),
        (lambda: max_safe_step(0.5, policy="middle"), "policy"),
        (lambda: max_safe_step(0.5, direction="left"), "direction"),
        (lambda: surface_table({"ice": -0.1}), "mu[ice]"),
        (lambda: surface_table({}), "surfaces"),
    ],
)
def test_bad_input_names_the_parameter(call, name: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError) as info:
        call()
    assert info.value.name == name
