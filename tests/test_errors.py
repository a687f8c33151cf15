"""The error family: messages name the parameter, the value and the valid range."""

from __future__ import annotations

import math

import pytest

from slipplan import ParameterError, RobotParams, SlipplanError
from slipplan._validate import as_float_array, check_range


def test_parameter_error_names_parameter_value_and_range() -> None:
    with pytest.raises(ParameterError) as info:
        check_range("mu", -0.5, 0.0, None, low_inclusive=False)
    err = info.value
    assert isinstance(err, SlipplanError)
    assert err.name == "mu" and err.value == -0.5
    assert "mu=-0.5" in str(err) and "> 0" in str(err)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(bad: float) -> None:
    with pytest.raises(ParameterError, match="finite"):
        as_float_array("x_m", [0.0, bad])


def test_shape_checked() -> None:
    with pytest.raises(ParameterError, match=r"shape \(\.\.\., 3\)"):
        as_float_array("feet_m", [[0.0, 1.0]], shape=(3,))


def test_robot_params_reject_inverted_leg_range() -> None:
    with pytest.raises(ParameterError, match="leg_min_m"):
        RobotParams(leg_min_m=0.2, leg_max_m=0.1)


def test_robot_params_defaults_are_table_1() -> None:
    robot = RobotParams.paper()
    assert (robot.leg_min_m, robot.leg_max_m, robot.mass_kg) == (0.055, 0.200, 5.12)
    offsets = robot.hip_offsets()
    assert offsets.shape == (2, 3) and not offsets.any()


def test_paper_closed_forms_refuse_robots_with_hip_offsets_or_ankles() -> None:
    # Algorithm 1 and the safe-step closed forms assume legs from the COM to the sole point;
    # NAO's real geometry (hips below the COM, ankles above the soles) is the planner's job.
    from slipplan.model.regions import region_map
    from slipplan.model.safestep import max_safe_step

    nao = RobotParams.nao()
    assert not nao.point_legs and RobotParams.paper().point_legs
    with pytest.raises(ParameterError, match="point-leg"):
        max_safe_step(0.5, robot=nao)
    with pytest.raises(ParameterError, match="point-leg"):
        region_map(0.07, 0.5, robot=nao)
    stretched = RobotParams(leg_min_m=0.1, leg_max_m=0.19)
    assert float(max_safe_step(0.5, robot=stretched).step_m) < float(max_safe_step(0.5).step_m)
