"""The estimated slide of a trailing sole (slipplan.verification.slide)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from postures import nao, standing

from slipplan.errors import ParameterError
from slipplan.verification.compliance import LEG_JOINTS
from slipplan.verification.kinematics import SOLE_FRAMES, configurations
from slipplan.verification.slide import ROTOR_INERTIA_KGM2, slide_path_m, sole_mass_kg
from slipplan.verification.verify import verify


def _constant(n: int, value: np.ndarray) -> np.ndarray:
    return np.repeat(np.asarray(value, dtype=float)[None], n, axis=0)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.0, 0.99), st.floats(0.0, 2 * np.pi), st.floats(1e3, 5e4))
def test_a_force_inside_the_cone_never_slides(share: float, angle: float, k: float) -> None:
    times = np.linspace(0.0, 0.2, 21)
    direction = np.array([np.cos(angle), np.sin(angle)])
    force = np.outer(np.linspace(0.0, share * 10.0, times.size), direction)
    path = slide_path_m(times, force, np.full(times.size, 10.0), _constant(21, k * np.eye(2)),
                        _constant(21, 0.6 * np.eye(2)), 0.01)  # fmt: skip
    assert np.all(path == 0.0)


def test_a_slow_ramp_past_the_cone_slides_until_the_spring_is_back_on_it() -> None:
    # Quasi-static (the ramp takes 2 s, the sole's period 30 ms): the sole slides until the
    # spring has taken the excess, (F - mu N) / K, the closed form of a Coulomb slider on a
    # spring.
    times = np.linspace(0.0, 2.0, 201)
    k, cap, top = 2e4, 5.0, 15.0
    force = np.outer(np.linspace(0.0, top, times.size), [0.6, -0.8])
    path = slide_path_m(times, force, np.full(times.size, cap), _constant(201, k * np.eye(2)),
                        _constant(201, 0.5 * np.eye(2)), 0.01)  # fmt: skip
    assert path[-1] == pytest.approx((top - cap) / k, rel=0.02)
    assert np.all(np.diff(path) >= 0.0)


def test_an_excess_without_a_spring_accelerates_the_mass_until_the_lift_off() -> None:
    # No spring: a constant excess E accelerates the mass m for the time T left before the
    # sole leaves, E T^2 / (2 m), however large the force it asks.
    times = np.array([0.0, 0.01, 0.02])
    excess, m = 3.0, 0.6
    force = _constant(3, [0.0, 4.0 + excess])
    path = slide_path_m(times, force, np.full(3, 4.0), np.zeros((3, 2, 2)),
                        _constant(3, m * np.eye(2)), 0.0)  # fmt: skip
    assert path[-1] == pytest.approx(excess * 0.02**2 / (2 * m), rel=0.01)


def test_the_sole_mass_is_the_kinetic_energy_of_a_sole_translation() -> None:
    # A translation v of the sole (orientation held) moves the leg's joints by J^-1 (v, 0);
    # pinocchio's kinetic energy of that motion plus the rotors' is v^T M v / 2.
    model = nao()
    q = configurations(standing((0.0, 0.05, 0.0), (0.0, -0.05, 0.0), (0.01, 0.0, 0.27), n=2),
                       model)[0]  # fmt: skip
    mass = sole_mass_kg(model, q)
    data = model.model.createData()
    pin.computeJointJacobians(model.model, data, q)
    rng = np.random.default_rng(3)
    for s, prefix in enumerate("LR"):
        cols = [model.model.joints[model.model.getJointId(prefix + j)].idx_v for j in LEG_JOINTS]
        jac = pin.getFrameJacobian(model.model, data, model.frame_id(SOLE_FRAMES[s]), pin.WORLD)
        v = rng.normal(size=3)
        rates = np.linalg.solve(jac[:, cols], np.concatenate([v, np.zeros(3)]))
        dq = np.zeros(model.model.nv)
        dq[cols] = rates
        energy = pin.computeKineticEnergy(model.model, data, q, dq)
        energy += 0.5 * ROTOR_INERTIA_KGM2 * float(rates @ rates)
        assert 0.5 * v @ mass[s] @ v == pytest.approx(energy, rel=1e-6)
        # the foot translates rigidly with the sole: at least its own mass moves
        foot = sum(model.model.inertias[model.model.getJointId(prefix + j)].mass
                   for j in ("AnklePitch", "AnkleRoll"))  # fmt: skip
        assert np.linalg.eigvalsh(mass[s]).min() > foot


def test_verify_names_the_slide_option_in_its_error() -> None:
    walk = standing((0.0, 0.05, 0.0), (0.0, -0.05, 0.0), (0.01, 0.0, 0.27), n=4)
    with pytest.raises(ParameterError, match="slide"):
        verify(walk, 0.5, double_support="slides")


def test_the_servo_and_margin_figures_are_the_replays() -> None:
    # the estimate is judged against slipplan simulate: its servos, rotors and slip margin
    from slipplan.verification import slide
    from slipplan.verification.simulate import ContactSettings
    from slipplan.verification.simulate.report import SLIP_MARGIN_M

    replay = ContactSettings()
    assert replay.kp_nm_per_rad == slide.SERVO_STIFFNESS_NM_PER_RAD
    assert replay.kd_nms_per_rad == slide.SERVO_DAMPING_NMS_PER_RAD
    assert replay.armature_kgm2 == slide.ROTOR_INERTIA_KGM2
    assert slide.SLIP_MARGIN_M == SLIP_MARGIN_M
