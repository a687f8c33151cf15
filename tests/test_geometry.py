"""The sole frame on a surface (geometry.surface_frame), against its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from slipplan.errors import ParameterError
from slipplan.geometry import FRAME_TOL, surface_frame

unit = st.floats(-1.0, 1.0)


@given(unit, unit, st.floats(0.05, 1.0), st.floats(-math.pi, math.pi))
def test_frame_is_a_rotation_with_z_on_the_normal_and_x_under_the_heading(
    nx: float, ny: float, nz: float, yaw: float
) -> None:
    normal = np.array([nx, ny, nz])
    rot = surface_frame(normal, yaw)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert math.isclose(float(np.linalg.det(rot)), 1.0, abs_tol=1e-12)
    np.testing.assert_allclose(rot[:, 2], normal / np.linalg.norm(normal), atol=1e-12)
    # x is the heading with its normal component removed, normalised, pointing forward.
    heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    expected = heading - (heading @ rot[:, 2]) * rot[:, 2]
    np.testing.assert_allclose(rot[:, 0], expected / np.linalg.norm(expected), atol=1e-9)
    assert rot[:, 0] @ heading > 0.0


def test_level_ground_frame_is_the_yaw_rotation() -> None:
    yaw = 0.4
    c, s = math.cos(yaw), math.sin(yaw)
    np.testing.assert_allclose(
        surface_frame((0.0, 0.0, 2.0), yaw), [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    )


def test_degenerate_normals_are_parameter_errors() -> None:
    with pytest.raises(ParameterError, match="non-zero"):
        surface_frame((0.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="not horizontal"):
        surface_frame((1.0, 0.0, 0.0), 0.0)  # a wall facing the heading
    with pytest.raises(ParameterError, match="not horizontal"):
        surface_frame((1.0, 0.0, 0.5 * FRAME_TOL), 0.0)
    surface_frame((1.0, 0.0, 2.0 * FRAME_TOL), 0.0)  # just steep enough to have a frame
    with pytest.raises(ParameterError, match="normal"):
        surface_frame((0.0, 1.0))
