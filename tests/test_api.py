"""The curated top-level API: every exported name exists, and each verb works on known values."""

from __future__ import annotations

import math

import numpy as np
import pytest

import slipplan


def test_every_name_in_all_exists_and_is_unique() -> None:
    missing = [name for name in slipplan.__all__ if not hasattr(slipplan, name)]
    assert missing == []
    assert len(set(slipplan.__all__)) == len(slipplan.__all__)


def test_version_matches_package_metadata() -> None:
    from importlib.metadata import version

    assert slipplan.__version__ == version("slipplan")


def test_classify_contact_states() -> None:
    # One contact per state: resting with a reaction inside the cone, sliding, lifted off.
    gap = np.array([0.0, 0.0, 0.01])
    vel = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0, 0.2]], dtype=float)
    reaction = np.array([[0.1, 0, 1.0], [-0.5, 0, 1.0], [0, 0, 0]], dtype=float)
    out = slipplan.classify_contact(gap, vel, reaction, 0.5)
    assert list(out.state) == [
        slipplan.ContactState.STICK,
        slipplan.ContactState.SLIP,
        slipplan.ContactState.SEPARATION,
    ]


def test_check_stance_lever_rule_and_eq15() -> None:
    # Feet 0.1 m apart, COM 0.02 m from foot 1 at 0.15 m: foot 1 carries 8/10 of the weight.
    robot = slipplan.RobotParams.paper()
    check = slipplan.check_stance([[0, 0, 0], [0.1, 0, 0]], [0.02, 0, 0.15], 0.5, robot=robot)
    np.testing.assert_allclose(
        check.normal_force_n, robot.weight_n * np.array([0.8, 0.2]), rtol=1e-9
    )
    alpha = np.arctan2(0.15, [0.02, 0.08])
    np.testing.assert_array_equal(check.stick, np.arctan(1 / 0.5) < alpha)


def test_region_map_and_critical_mu_agree() -> None:
    regions = slipplan.region_map(0.07, 0.5, resolution_m=0.002)
    crit = slipplan.critical_mu(0.07, resolution_m=0.002)
    np.testing.assert_array_equal(crit.labels(0.5), regions.labels)


def test_max_safe_step_closed_form_flat() -> None:
    step = slipplan.max_safe_step(0.5)
    phi = math.atan(0.5)
    assert float(step.step_m) == pytest.approx(2 * 0.2 * math.sin(phi), rel=1e-9)


def test_max_safe_step_too_steep_raises() -> None:
    with pytest.raises(slipplan.NoSafeStep):
        slipplan.max_safe_step(0.25, slope_deg=20.0)


def test_bad_mu_is_a_parameter_error() -> None:
    with pytest.raises(slipplan.ParameterError, match="mu"):
        slipplan.max_safe_step(-1.0)


def test_nao_urdf_is_packaged() -> None:
    path = slipplan.nao_urdf_path()
    assert path.is_file() and path.suffix == ".urdf"


def test_the_pipeline_verbs_chain_by_hand(tmp_path) -> None:
    # load_problem -> plan -> targets_from_plan -> to_joints -> verify, as a control pipeline
    # would call them, gives the same verdict as run().
    from slipplan.pipeline import default_problem_path

    problem = slipplan.load_problem(default_problem_path())
    planned = slipplan.plan(problem)
    assert planned.goal_reached
    targets = slipplan.targets_from_plan(planned, rate_hz=50.0)
    joints = slipplan.to_joints(targets)
    assert joints.n_samples == len(targets.times_s)
    left_start = next(f for f in planned.footholds if f.side == "left")
    report = slipplan.verify(
        joints, (problem.terrain, problem.friction), anchor_xy_m=left_start.position_m[:2]
    )
    assert report.verified
    result = slipplan.run(problem, tmp_path / "out", rate_hz=50.0)
    assert result.verified
    np.testing.assert_allclose(result.trajectory.positions_rad, joints.positions_rad, atol=1e-9)
