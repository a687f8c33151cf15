"""Contact states (eq. 1-6): each state, the limiting states, the boundary, slopes, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipplan.errors import ParameterError
from slipplan.model.contact import ContactState, classify_contact

S, K, P = ContactState.SEPARATION, ContactState.STICK, ContactState.SLIP


def test_the_three_states_and_the_limiting_ones() -> None:
    gap = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    vel = [[0, 0, 0.1], [0, 0, 0], [0, 0, 0], [0.2, 0, 0], [0, 0, 0], [0, 0, 0]]
    reac = [[0, 0, 0], [0, 0, 0], [1, 0, 10], [-5, 0, 10], [5, 0, 10], [6, 0, 10]]
    res = classify_contact(gap, vel, reac, 0.5)
    np.testing.assert_array_equal(res.state, [S, S, K, P, P, P])
    # Limiting: R = 0 at u3 = 0 (eq. 1), and at rest on the cone's edge.
    np.testing.assert_array_equal(res.limiting, [False, True, False, False, True, False])
    np.testing.assert_allclose(res.utilisation[2:], [0.2, 1.0, 1.0, 1.2])
    assert np.isinf(res.utilisation[0])
    # At rest outside the cone violates eq. 4; the other rows obey their law.
    np.testing.assert_array_equal(res.admissible, [True, True, True, True, True, False])


@given(
    rn=st.floats(0.1, 100.0),
    mu=st.floats(0.05, 2.0),
    frac=st.floats(0.0, 3.0),
    angle=st.floats(-np.pi, np.pi),
)
def test_stick_iff_strictly_inside_cone(rn: float, mu: float, frac: float, angle: float) -> None:
    rt = frac * mu * rn
    reaction = [rt * np.cos(angle), rt * np.sin(angle), rn]
    res = classify_contact(0.0, [0, 0, 0], reaction, mu)
    if abs(frac - 1.0) > 1e-9:
        assert (res.state == K) == (frac < 1.0)
        assert res.state in (K, P)
    np.testing.assert_allclose(res.utilisation, frac, rtol=1e-9, atol=1e-12)


@given(speed=st.floats(1e-3, 10.0), angle=st.floats(-np.pi, np.pi), rn=st.floats(0.1, 50.0))
def test_slip_law_eq6_is_admissible_and_wrong_direction_is_not(
    speed: float, angle: float, rn: float
) -> None:
    mu = 0.4
    v = [speed * np.cos(angle), speed * np.sin(angle), 0.0]
    friction = -mu * rn * np.array(v) / speed
    good = classify_contact(0.0, v, [*friction[:2], rn], mu)
    bad = classify_contact(0.0, v, [*(-friction[:2]), rn], mu)
    assert good.state == P and good.admissible
    assert bad.state == P and not bad.admissible
    np.testing.assert_allclose(good.sliding_speed_mps, speed)


def test_tilted_plane_uses_its_normal() -> None:
    slope = np.deg2rad(30.0)
    n = np.array([-np.sin(slope), 0.0, np.cos(slope)])
    # A purely vertical reaction on a 30 degree slope: ratio tan(30 deg) = 0.577.
    res = classify_contact(0.0, [0, 0, 0], [0, 0, 10.0], np.array([0.5, 0.6]), normal=n)
    np.testing.assert_array_equal(res.state, [P, K])
    np.testing.assert_allclose(res.utilisation, np.tan(slope) / np.array([0.5, 0.6]))


def test_gap_tolerance_boundary_is_closed() -> None:
    res = classify_contact([1e-6, 1.1e-6], [0, 0, 0], [0, 0, 1.0], 0.5)
    np.testing.assert_array_equal(res.state, [K, S])
    assert not res.admissible[1]  # open gap with a reaction violates eq. 1


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mu": 0.0}, "mu"),
        ({"mu": np.nan}, "mu"),
        ({"gap_m": np.nan}, "gap_m"),
        ({"velocity_mps": [0, 0]}, "velocity_mps"),
        ({"reaction_n": [[0, 0, 1], [0, 0, 1]], "gap_m": [0, 0, 0]}, "gap_m"),
        ({"normal": [0, 0, 0]}, "normal"),
        ({"gap_tol_m": -1.0}, "gap_tol_m"),
    ],
)
def test_bad_input_names_the_parameter(kwargs: dict, name: str) -> None:
    args = {"gap_m": 0.0, "velocity_mps": [0, 0, 0], "reaction_n": [0, 0, 1], "mu": 0.5}
    args.update(kwargs)
    with pytest.raises(ParameterError) as info:
        classify_contact(**args)
    assert name in info.value.name
