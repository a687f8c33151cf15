"""The servo-compliance split of a double support (slipplan.verification.compliance)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from postures import nao, standing

from slipplan.errors import ParameterError
from slipplan.verification.compliance import (
    LEG_JOINTS,
    compliance_split,
    leg_stiffness,
    share,
    trailing_utilisation,
)
from slipplan.verification.kinematics import SOLE_FRAMES, configurations
from slipplan.verification.verify import verify


def _spd(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=(6, 6))
    return a @ a.T + 0.5 * np.eye(6)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_share_balances_the_total_and_keeps_the_touch_down_load(seed: int) -> None:
    rng = np.random.default_rng(seed)
    trailing, leading = _spd(rng), _spd(rng)
    before, total = rng.normal(size=6), rng.normal(size=6)
    deflection = -np.linalg.solve(trailing, before)  # the trailing leg carries `before`
    held, landed = share(trailing, leading, deflection, total)
    np.testing.assert_allclose(held + landed, total, atol=1e-9)
    # an unchanged total stays on the trailing sole; the landing one carries nothing
    held, landed = share(trailing, leading, deflection, before)
    np.testing.assert_allclose(held, before, atol=1e-9)
    np.testing.assert_allclose(landed, 0.0, atol=1e-9)
    # legs of equal stiffness share a change of the total equally (the position-controlled
    # model of examples/wrench_vs_replay.py)
    held, landed = share(trailing, trailing, deflection, total)
    np.testing.assert_allclose(held, before + 0.5 * (total - before), atol=1e-9)
    np.testing.assert_allclose(landed, 0.5 * (total - before), atol=1e-9)


def _crouched():  # type: ignore[no-untyped-def]
    return standing((0.0, 0.05, 0.0), (0.0, -0.05, 0.0), (0.01, 0.0, 0.27), n=6)


def test_leg_stiffness_is_the_inverse_of_the_finite_difference_compliance() -> None:
    model = nao()
    q = configurations(_crouched(), model)[0]
    stiffness = leg_stiffness(model, q)
    data = model.model.createData()
    for s, prefix in enumerate("LR"):
        frame = model.frame_id(SOLE_FRAMES[s])
        pin.framesForwardKinematics(model.model, data, q)
        base = data.oMf[frame].copy()
        jac = np.empty((6, 6))
        for c, joint in enumerate(LEG_JOINTS):
            dq = np.zeros(model.model.nv)
            dq[model.model.joints[model.model.getJointId(prefix + joint)].idx_v] = 1e-6
            pin.framesForwardKinematics(model.model, data, pin.integrate(model.model, q, dq))
            jac[:, c] = pin.log6(data.oMf[frame] * base.inverse()).vector / 1e-6
        np.testing.assert_allclose(np.linalg.inv(stiffness[s]), jac @ jac.T, rtol=1e-4, atol=1e-9)


def test_compliance_split_keeps_a_steady_load_on_the_trailing_sole() -> None:
    model = nao()
    q = configurations(_crouched(), model)
    torso = np.repeat(np.eye(4)[None], 6, axis=0)
    com = np.tile([0.01, 0.0, 0.27], (6, 1))
    force, moment = np.tile([1.0, 0.5, 50.0], (6, 1)), np.tile([0.0, 0.3, 0.0], (6, 1))
    contacts = np.array([[0, 1], [0, 1], [0, 1], [1, 1], [1, 1], [1, 1]], dtype=bool)
    out = compliance_split(model, q, torso, com, force, moment, contacts)
    assert np.all(np.isnan(out[:3]))
    np.testing.assert_allclose(out[3:, 1], force[3:], atol=1e-6)
    np.testing.assert_allclose(out[3:, 0], 0.0, atol=1e-6)
    # a double support from the start has no touch-down: not split
    assert np.all(np.isnan(compliance_split(model, q, torso, com, force, moment, True | contacts)))
    normal = np.tile([0.0, 0.0, 1.0], (6, 2, 1))
    util = trailing_utilisation(
        model, q, torso, com, force, moment, contacts, normal, np.full((6, 2), 0.5)
    )
    np.testing.assert_allclose(util[3:, 1], np.hypot(1.0, 0.5) / (0.5 * 50.0), rtol=1e-6)
    assert np.all(np.isnan(util[:, 0]))  # the landing sole is not judged


def test_verify_names_its_double_support_choices() -> None:
    with pytest.raises(ParameterError, match="double_support"):
        verify(_crouched(), 0.5, double_support="rigid")
    # standing still: the servo split changes nothing a still robot needs
    a = verify(_crouched(), 0.5)
    b = verify(_crouched(), 0.5, double_support="compliance")
    assert a.verdict == b.verdict == "verified"
    np.testing.assert_array_equal(a.utilisation, b.utilisation)


def test_trailing_soles_marks_the_sole_that_carried_the_single_support() -> None:
    from slipplan.verification.compliance import trailing_soles

    both, left, right, none = (True, True), (True, False), (False, True), (False, False)
    contacts = np.array([both, both, left, both, both, right, both, none, both, both, left])
    held = trailing_soles(contacts)
    expected = np.zeros((11, 2), dtype=bool)
    expected[[3, 4], 0] = True  # after the left single support: the left sole trails
    expected[6, 1] = True  # after the right one: the right sole
    # the start's double support and the one after a flight follow no single support
    np.testing.assert_array_equal(held, expected)
