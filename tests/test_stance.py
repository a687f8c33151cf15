"""The leg model (eq. 7-15): lever rule, free-body statics, eq. 15, boundary, slopes, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipplan.errors import ParameterError
from slipplan.model.robot import STANDARD_GRAVITY_MPS2, RobotParams
from slipplan.model.stance import check_stance

G_N = 5.12 * STANDARD_GRAVITY_MPS2

lengths = st.floats(0.005, 0.2)
fractions = st.floats(0.0, 1.0)
mus = st.floats(0.05, 3.0)


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@given(D=lengths, frac=fractions, h=st.floats(0.01, 0.2))
def test_lever_rule_nearer_foot_carries_more(D: float, frac: float, h: float) -> None:
    d1 = frac * D
    res = check_stance([[0, 0, 0], [D, 0, 0]], [d1, 0, h], 0.5)
    # Correct statics (the paper's eq. 8 with its indices swapped): G1 = G d2 / D.
    np.testing.assert_allclose(res.weight_share_n, [G_N * (D - d1) / D, G_N * d1 / D], atol=1e-9)
    np.testing.assert_allclose(res.weight_share_n.sum(), G_N, rtol=1e-12)
    # Axial force along each leg: lambda_i = G_i * L_i / h (the reaction is along the leg).
    np.testing.assert_allclose(res.axial_force_n, res.weight_share_n * res.leg_length_m / h)
    # Horizontal components cancel (no net friction push on a static point mass).
    assert abs(res.force_n[..., 0].sum()) < 1e-9
    assert res.balanced


@given(
    feet=st.lists(st.floats(-0.1, 0.1), min_size=6, max_size=6),
    com=st.lists(st.floats(-0.1, 0.1), min_size=2, max_size=2),
    h=st.floats(0.02, 0.2),
    acc=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
)
def test_forces_agree_with_free_body_lstsq(
    feet: list[float], com: list[float], h: float, acc: list[float]
) -> None:
    f = np.array(feet).reshape(2, 3) * np.array([1, 1, 0.1])
    c = np.array([com[0], com[1], h])
    res = check_stance(f, c, 1.0, com_acc_mps2=acc)
    units = (c - f) / np.linalg.norm(c - f, axis=1)[:, None]
    load = 5.12 * (np.array(acc) + np.array([0.0, 0.0, STANDARD_GRAVITY_MPS2]))
    lam, *_ = np.linalg.lstsq(units.T, load, rcond=None)
    parallel = abs(units[0] @ units[1]) > 1 - 1e-6  # split between the legs not unique
    if np.all(lam >= 0) and not parallel:  # the free-body solve is admissible: must coincide
        np.testing.assert_allclose(res.axial_force_n, lam, atol=1e-8)
    elif np.all(lam >= 0):  # same resultant force
        np.testing.assert_allclose(res.force_n.sum(axis=0), units.T @ lam, atol=1e-8)
    else:  # a leg would have to pull: ours keeps it at zero and is no worse than one leg
        assert np.min(res.axial_force_n) == 0.0
    np.testing.assert_allclose(
        res.residual_n, np.linalg.norm(load - res.force_n.sum(axis=0)), atol=1e-9
    )
    assert np.all(res.axial_force_n >= 0)
    for i in range(2):  # never worse than any single-leg solution (NNLS optimality)
        single = max(0.0, units[i] @ load) * units[i]
        assert res.residual_n <= np.linalg.norm(load - single) + 1e-9


@given(D=lengths, frac=fractions, h=st.floats(0.005, 0.2), mu=mus)
def test_eq15_equivalent_to_cone_on_axial_force(D: float, frac: float, h: float, mu: float) -> None:
    res = check_stance([[0, 0, 0], [D, 0, 0]], [frac * D, 0, h], mu)
    clear = np.abs(res.angle_margin_rad) > 1e-9
    loaded = res.axial_force_n > 1e-9
    sel = clear & loaded
    # eq. 4 on the actual axial force <=> the geometric condition of eq. 15.
    cone = res.tangential_force_n < mu * res.normal_force_n
    np.testing.assert_array_equal(res.stick[sel], cone[sel])
    np.testing.assert_array_equal(res.stick[clear], (np.arctan(1 / mu) < res.alpha_rad)[clear])
    # Margins: angle margin = alpha - arctan(1/mu) on flat ground; ratio = f_t/f_n.
    np.testing.assert_allclose(res.angle_margin_rad, res.alpha_rad - np.arctan(1 / mu), atol=1e-12)
    np.testing.assert_allclose(
        res.ratio[loaded], res.tangential_force_n[loaded] / res.normal_force_n[loaded], rtol=1e-9
    )
    np.testing.assert_allclose(res.utilisation, res.ratio / mu)


def test_cone_edge_is_limiting_and_counts_as_slip() -> None:
    # Dyadic numbers: t = 0.0625, c = 0.125, mu = 0.5 -> mu*c == t exactly.
    res = check_stance([[0, 0, 0]], [0.0625, 0, 0.125], 0.5)
    assert res.angle_margin_rad[0] == 0.0
    assert res.utilisation[0] == 1.0
    assert not res.stick[0]
    above = check_stance([[0, 0, 0]], [0.0625, 0, np.nextafter(0.125, 1)], 0.5)
    below = check_stance([[0, 0, 0]], [0.0625, 0, np.nextafter(0.125, 0)], 0.5)
    assert above.stick[0] and above.angle_margin_rad[0] > 0
    assert not below.stick[0] and below.angle_margin_rad[0] < 0


def test_leg_range_is_closed_interval() -> None:
    robot = RobotParams(leg_min_m=0.0625, leg_max_m=0.25)
    res = check_stance(
        [[[0, 0, 0]], [[0, 0, 0]], [[0, 0, 0]], [[0, 0, 0]]],
        [[0, 0, 0.0625], [0, 0, 0.25], [0, 0, 0.0624], [0, 0, 0.2501]],
        0.5,
        robot=robot,
    )
    np.testing.assert_array_equal(res.leg_in_range[:, 0], [True, True, False, False])


@given(
    frac=fractions,
    D=lengths,
    h=st.floats(0.01, 0.2),
    mu=mus,
    tilt=st.floats(-1.2, 1.2),
    yaw=st.floats(-np.pi, np.pi),
)
def test_margins_invariant_under_rotating_surface_with_stance(
    frac: float, D: float, h: float, mu: float, tilt: float, yaw: float
) -> None:
    feet = np.array([[0, 0, 0], [D, 0, 0]])
    com = np.array([frac * D, 0, h])
    flat = check_stance(feet, com, mu)
    rot = _rot_z(yaw) @ _rot_y(tilt)
    sloped = check_stance(feet @ rot.T, com @ rot.T, mu, normal=rot @ [0, 0, 1])
    np.testing.assert_allclose(sloped.angle_margin_rad, flat.angle_margin_rad, atol=1e-9)
    np.testing.assert_allclose(sloped.leg_length_m, flat.leg_length_m, rtol=1e-12)
    # A rotation about the vertical keeps gravity, so forces rotate with the stance.
    turned = check_stance(feet @ _rot_z(yaw).T, com @ _rot_z(yaw).T, mu)
    np.testing.assert_allclose(turned.axial_force_n, flat.axial_force_n, atol=1e-8)
    np.testing.assert_allclose(turned.tangential_force_n, flat.tangential_force_n, atol=1e-8)


def test_slope_normal_changes_the_verdict() -> None:
    # Vertical leg on a 20 degree slope: angle to the normal is 20 degrees.
    slope = np.deg2rad(20.0)
    normal = [-np.sin(slope), 0.0, np.cos(slope)]
    res = check_stance([[0, 0, 0]], [0, 0, 0.1], [0.3], normal=normal)
    np.testing.assert_allclose(res.angle_to_normal_rad, slope)
    np.testing.assert_allclose(res.angle_margin_rad, np.arctan(0.3) - slope)
    assert not res.stick[0]  # tan(20 deg) = 0.364 > 0.3
    assert check_stance([[0, 0, 0]], [0, 0, 0.1], 0.4, normal=normal).stick[0]
    np.testing.assert_allclose(res.ratio, np.tan(slope))


def test_lateral_offset_is_unbalanced_but_judged() -> None:
    res = check_stance([[0, 0, 0], [0.1, 0, 0]], [0.05, 0.03, 0.15], 0.5)
    assert not res.balanced and res.residual_n > 0.1
    np.testing.assert_allclose(res.ratio, np.hypot(0.05, 0.03) / 0.15)


def test_single_foot_below_com_carries_the_weight() -> None:
    res = check_stance([[0.01, 0.02, 0.0]], [0.01, 0.02, 0.12], 0.2)
    np.testing.assert_allclose(res.force_n[0], [0, 0, G_N], atol=1e-9)
    assert res.stick[0] and res.balanced


def test_com_on_a_foot_is_degenerate_not_an_error() -> None:
    res = check_stance([[0, 0, 0], [0.1, 0, 0]], [0, 0, 0], 0.5)
    assert not res.stick[0] and not res.leg_in_range[0] and res.axial_force_n[0] == 0.0
    assert not res.balanced


def test_batched_shapes_broadcast() -> None:
    feet = np.zeros((4, 5, 2, 3))
    feet[..., 1, 0] = 0.1
    com = np.array([0.05, 0.0, 0.15])
    res = check_stance(feet, com, np.full((4, 5, 2), 0.4))
    assert res.stick.shape == (4, 5, 2) and res.all_stick.shape == (4, 5)
    assert res.force_n.shape == (4, 5, 2, 3)
    # Per-sample normals and mu may carry the leading dimensions alone.
    one = check_stance(
        [[0, 0, 0], [0.1, 0, 0]], com, np.full((6, 2), 0.4), np.tile([0, 0, 1], (6, 2, 1))
    )
    assert one.stick.shape == (6, 2) and np.all(one.stick == one.stick[0])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mu": 0.0}, "mu"),
        ({"mu": -1.0}, "mu"),
        ({"mu": float("nan")}, "mu"),
        ({"mu": float("inf")}, "mu"),
        ({"feet_m": [[0, 0, np.nan], [1, 0, 0]]}, "feet_m"),
        ({"feet_m": [[0, 0], [1, 0]]}, "feet_m"),
        ({"feet_m": np.zeros((3, 3))}, "feet_m"),
        ({"com_m": [0, 0]}, "com_m"),
        ({"normal": [0, 0, 0]}, "normal"),
        ({"normal": [0, 1]}, "normal"),
        ({"mu": [0.5, 0.5, 0.5]}, "mu"),
    ],
)
def test_bad_input_names_the_parameter(kwargs: dict, name: str) -> None:
    args = {"feet_m": [[0, 0, 0], [0.1, 0, 0]], "com_m": [0.05, 0, 0.1], "mu": 0.5}
    args.update(kwargs)
    with pytest.raises(ParameterError) as info:
        check_stance(**args)
    assert name in info.value.name
