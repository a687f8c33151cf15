"""The frictional oscillator: ramp switch time, slip law, exact stick, lift-off, work <= 0."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.errors import ParameterError
from slipplan.model.contact import ContactState, classify_contact
from slipplan.model.oscillator import simulate_oscillator

S, K, P = ContactState.SEPARATION, ContactState.STICK, ContactState.SLIP
M, G = 2.0, 9.81


def test_ramp_switches_stick_to_slip_at_mu_r3_and_then_follows_closed_form() -> None:
    mu, normal, rate, dt = 0.4, M * G, 10.3, 1e-4  # F1 = rate * t crosses mu N at t_c
    t_c = mu * normal / rate
    res = simulate_oscillator(
        lambda t: [rate * t, 0.0, -normal], mass_kg=M, mu=mu, duration_s=t_c + 0.5, dt_s=dt
    )
    contact = res.state[1:]
    first_slip = res.times_s[1:][np.argmax(contact == P)]
    assert np.all(contact[res.times_s[1:] < first_slip] == K)
    assert np.all(contact[res.times_s[1:] >= first_slip] == P)
    assert t_c < first_slip <= t_c + dt * (1 + 1e-9)
    # Stick is stick: not a nanometre of creep before the switch.
    assert np.all(res.position_m[res.times_s < t_c, :2] == 0.0)
    np.testing.assert_allclose(res.reaction_n[1:, 2], normal, rtol=1e-12)
    # After t_c: M u1'' = rate (t - t_c)  ->  u1 = rate (t - t_c)^3 / (6 M).
    tau = res.times_s[-1] - t_c
    np.testing.assert_allclose(res.position_m[-1, 0], rate * tau**3 / (6 * M), rtol=2e-3)
    np.testing.assert_allclose(res.velocity_mps[-1, 0], rate * tau**2 / (2 * M), rtol=2e-3)


def test_slip_friction_is_mu_r3_against_the_velocity_in_the_plane() -> None:
    mu, dt = 0.3, 1e-4
    # A rotating tangential push larger than mu N: the mass slides along a curve.
    res = simulate_oscillator(
        lambda t: [12.0 * np.cos(3 * t), 12.0 * np.sin(3 * t), -M * G],
        mass_kg=M,
        mu=mu,
        duration_s=1.0,
        dt_s=dt,
        stiffness_npm=np.diag([40.0, 25.0, 0.0]),
    )
    slip = res.state == P
    assert slip.sum() > 1000
    r_t = res.reaction_n[slip, :2]
    v_t = res.velocity_mps[slip, :2]
    np.testing.assert_allclose(np.linalg.norm(r_t, axis=1), mu * res.reaction_n[slip, 2])
    unit_v = v_t / np.linalg.norm(v_t, axis=1)[:, None]
    np.testing.assert_allclose(r_t, -mu * res.reaction_n[slip, 2][:, None] * unit_v, atol=1e-9)
    # The independent classifier agrees with the integrator's states and finds the law obeyed.
    cls = classify_contact(
        res.position_m[1:, 2], res.velocity_mps[1:], res.reaction_n[1:], mu, velocity_tol_mps=0
    )
    np.testing.assert_array_equal(cls.state, res.state[1:])
    assert np.all(cls.admissible[res.state[1:] != S])


def test_lift_off_gives_separation_at_the_closed_form_time() -> None:
    dt = 1e-4
    # Weight pressed down, then an upward pull growing as 30 t: F3 = 30 t - M g > 0 after t_l.
    t_l = M * G / 30.0
    res = simulate_oscillator(
        lambda t: [0.0, 0.0, 30.0 * t - M * G], mass_kg=M, mu=0.5, duration_s=t_l + 0.2, dt_s=dt
    )
    on = res.times_s < t_l - dt
    off = res.times_s > t_l + dt
    assert np.all(res.state[1:][on[1:]] == K)
    assert np.all(res.state[off] == S)
    assert np.all(res.reaction_n[off] == 0.0)
    assert np.all(res.position_m[off, 2] > 0.0)
    tau = res.times_s[-1] - t_l  # free flight: M u3'' = 30 (t - t_l)
    np.testing.assert_allclose(res.position_m[-1, 2], 30.0 * tau**3 / (6 * M), rtol=1e-2)


def test_drop_lands_and_sticks() -> None:
    res = simulate_oscillator(
        lambda t: [0.0, 0.0, -M * G], mass_kg=M, mu=0.5, duration_s=0.5, position0_m=[0, 0, 0.1]
    )
    landed = res.times_s > np.sqrt(2 * 0.1 / G) + 0.01
    assert np.all(res.state[landed] == K)
    assert np.all(res.position_m[landed, 2] == 0.0)
    assert np.all(res.position_m[:, 2] >= 0.0)


@settings(max_examples=25)
@given(
    k=st.lists(st.floats(0.0, 500.0), min_size=3, max_size=3),
    c=st.floats(0.0, 5.0),
    amp=st.lists(st.floats(-30.0, 30.0), min_size=3, max_size=3),
    freq=st.floats(0.5, 10.0),
    mu=st.floats(0.05, 1.5),
    v0=st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=2),
)
def test_friction_work_is_never_positive(
    k: list[float], c: float, amp: list[float], freq: float, mu: float, v0: list[float]
) -> None:
    q = np.linalg.qr(np.array([[1.0, 0.3, 0.1], [0.2, 1.0, 0.4], [0.1, 0.5, 1.0]]))[0]
    stiff = q @ np.diag(k) @ q.T  # coupled, symmetric positive semi-definite support
    res = simulate_oscillator(
        lambda t: [amp[0] * np.sin(freq * t), amp[1] * np.cos(freq * t), amp[2] - M * G],
        mass_kg=M,
        mu=mu,
        duration_s=0.3,
        dt_s=5e-4,
        stiffness_npm=stiff,
        damping_nspm=c * np.eye(3),
        velocity0_mps=[*v0, 0.0],
    )
    assert np.all(res.friction_power_w <= 0.0)
    assert np.all(np.diff(res.friction_work_j) <= 0.0)
    assert np.all(res.position_m[:, 2] >= 0.0)
    stick = res.state == K
    assert np.all(res.velocity_mps[stick, :2] == 0.0)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"mu": 0.0}, "mu"),
        ({"mu": np.nan}, "mu"),
        ({"dt_s": -1e-3}, "dt_s"),
        ({"dt_s": 0.1, "stiffness_npm": np.eye(3) * 1e4}, "dt_s"),
        ({"stiffness_npm": np.eye(2)}, "stiffness_npm"),
        ({"position0_m": [0, 0, -0.01]}, "position0_m"),
        ({"velocity0_mps": [0, 0]}, "velocity0_mps"),
        ({"force_n": np.zeros((5, 3))}, "force_n"),
        ({"force_n": lambda t: [0.0, 0.0]}, "force_n"),
    ],
)
def test_bad_input_names_the_parameter(kwargs: dict, name: str) -> None:
    args = {"force_n": lambda t: [0, 0, -M * G], "mass_kg": M, "mu": 0.5, "duration_s": 0.01}
    args.update(kwargs)
    with pytest.raises(ParameterError) as info:
        simulate_oscillator(**args)
    assert info.value.name == name
