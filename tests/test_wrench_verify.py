"""The wrench verification: centroidal wrench from the joints, its distribution over the soles,
and the stick / slip / tip labels."""

from __future__ import annotations

import dataclasses
import json
import math
from functools import partial
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from postures import nao, standing

from slipplan.model.sole_friction import torsion_bound_m, twist_radius_m
from slipplan.plots.verify import utilisation_figure
from slipplan.robots.nao.posture import stance_posture
from slipplan.verification.centroidal import centroidal_wrench
from slipplan.verification.sole import SOLE_BOX_M, FootLabel, torsion_radius_m
from slipplan.verification.verify import verify
from slipplan.verification.wrench import UNBALANCED_FRACTION, distribute

G = 9.80665


_nao = nao
_standing = partial(standing, n=5)


# --- the two cases ----------------------------------------------------------------


def test_standing_feet_10cm_apart_verifies_at_mu_005_and_slips_under_leg_axis() -> None:
    left, right = [0.0, 0.05, 0.0], [0.0, -0.05, 0.0]
    trajectory = _standing(left, right, [0.0, 0.0, 0.26])
    wrench = verify(trajectory, 0.05, anchor_xy_m=left[:2])
    assert wrench.model == "wrench" and wrench.verified
    assert np.all(wrench.state == FootLabel.STICK)
    weight = wrench.mass_kg * G
    np.testing.assert_allclose(wrench.force_n.sum(axis=1), [[0.0, 0.0, weight]] * 5, atol=1e-6)
    np.testing.assert_allclose(wrench.force_n[..., 2], weight / 2, rtol=1e-9)  # symmetric
    assert np.nanmax(wrench.utilisation) < 1e-6  # standing still needs no friction
    assert np.all(wrench.cop_margin_m > 0.04) and wrench.moment_residual_nm.max() < 1e-9
    # the paper's model: each foot pushes along sole -> COM, 5 cm out over 26 cm up
    leg_axis = verify(trajectory, 0.05, anchor_xy_m=left[:2], model="leg_axis")
    assert not leg_axis.verified and np.all(leg_axis.slip)
    np.testing.assert_allclose(leg_axis.utilisation, 0.05 / 0.26 / 0.05, rtol=1e-6)


@pytest.mark.parametrize(("com_x", "label"), [(0.12, "tip"), (-0.08, "tip"), (0.09, "stick")])
def test_single_support_with_the_cop_off_the_sole_tips(com_x: float, label: str) -> None:
    """At rest on the left sole (100 mm of sole ahead of its point, 60 mm behind), the CoP is
    under the COM: beyond the toe or the heel no distribution keeps it on the sole."""
    left = [0.0, 0.05, 0.0]
    contacts = np.tile([True, False], (5, 1))
    trajectory = _standing(left, [com_x, -0.05, 0.03], [com_x, 0.05, 0.22], contacts=contacts)
    # an analytic posture past NAO's joint limits (the lifted right ankle rolls 0.6 rad, its
    # limit is 0.4): a study of the sole's tipping, so the limit check is lifted
    report = verify(trajectory, 0.5, anchor_xy_m=left[:2], joint_limit_tol_rad=None)
    assert np.all(report.state[:, 0] == FootLabel[label.upper()])
    assert np.all(report.state[:, 1] == FootLabel.SEPARATION)
    expected_margin = min(0.10 - com_x, com_x + 0.06)  # along x; the y margin is 44 mm
    np.testing.assert_allclose(report.cop_margin_m[:, 0], expected_margin, atol=1e-6)
    assert report.verified == (label == "stick")
    assert report.verdict == ("verified" if label == "stick" else "tip found")
    if label == "stick":
        np.testing.assert_allclose(report.cop_m[:, 0, :2], report.com_m[:, :2], atol=1e-6)


# --- the distribution against independent references --------------------------------------


def _corners(pose: np.ndarray, side: int) -> np.ndarray:
    x0, x1, y0, y1 = SOLE_BOX_M[side]
    local = np.array([[x0, y0, 0, 1], [x1, y0, 0, 1], [x1, y1, 0, 1], [x0, y1, 0, 1]])
    return (local @ pose.T)[:, :2]


def _hull_violation(points: np.ndarray, p: np.ndarray) -> float:
    """Largest distance of ``p`` outside a supporting line of the convex hull of ``points``
    (brute force over all pairs; negative: inside by that much)."""
    worst = -math.inf
    for i in range(len(points)):
        for j in range(len(points)):
            if i == j:
                continue
            edge = points[j] - points[i]
            normal = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)  # right of i -> j
            side = (points - points[i]) @ normal
            if np.all(side <= 1e-12):  # a hull edge: every corner on its left
                worst = max(worst, float((p - points[i]) @ normal))
    return worst


def _pose(x: float, y: float, yaw: float) -> np.ndarray:
    pose = np.eye(4)
    pose[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    pose[:2, 3] = x, y
    return pose


@settings(max_examples=150)
@given(
    dx=st.floats(-0.15, 0.15),
    dy=st.floats(0.06, 0.2),
    yaw=st.floats(-0.5, 0.5),
    zmp=st.tuples(st.floats(-0.25, 0.25), st.floats(-0.2, 0.2)),
    ft=st.tuples(st.floats(-15.0, 15.0), st.floats(-15.0, 15.0)),
    fz=st.floats(20.0, 90.0),
    yaw_share=st.floats(-1.0, 1.0),
    mu=st.floats(0.05, 1.0),
)
def test_double_support_distribution_against_the_support_polygon(
    dx, dy, yaw, zmp, ft, fz, yaw_share, mu
) -> None:
    """Random double stances (one heading, flat ground) and total wrenches built from a
    chosen ZMP: tip exactly when the ZMP is outside the brute-force convex hull of the soles;
    otherwise a balanced distribution with the CoPs on the soles and, when the yaw need fits,
    the least utilisation there is, ``|F_t| / (mu F_n)`` (no split does better: the sum of
    forces inside equal cones is inside the cone)."""
    poses = np.stack([_pose(0.0, 0.0, yaw), _pose(dx, -dy, yaw)])
    com = np.array([dx / 2, -dy / 2, 0.25])
    force = np.array([ft[0], ft[1], fz])
    p = np.array([zmp[0], zmp[1], 0.0])
    capacity = mu * fz * torsion_radius_m(0.0, 0.0)  # at the sole centre
    moment_ground = np.cross(p, force) + np.array([0.0, 0.0, yaw_share * capacity])
    moment = moment_ground - np.cross(com, force)  # about the COM
    dist = distribute(
        force[None], moment[None], com[None], poses[None], np.array([[[0, 0, 1.0]] * 2]),
        np.array([[mu, mu]]), np.array([[True, True]]),
    )  # fmt: skip
    corners = np.concatenate([_corners(poses[0], 0), _corners(poses[1], 1)])
    violation = _hull_violation(corners, p[:2])
    tol = UNBALANCED_FRACTION * 0.25
    if violation > 2 * tol:
        assert dist.tip[0]
        return
    if violation < -1e-4:
        assert not dist.tip[0]
        assert np.all(dist.cop_margin_m[0] >= -1e-9)
        assert dist.residual_n[0] < 1e-9
        if np.nanmax(dist.yaw_utilisation[0]) <= 1.0:  # else that sole's yaw slips
            assert dist.moment_residual_nm[0] < 1e-7
        np.testing.assert_allclose(dist.force_n[0].sum(axis=0), force, atol=1e-9)
        # the combined CoP is the ZMP
        fn = dist.force_n[0, :, 2]
        np.testing.assert_allclose((fn @ dist.cop_m[0]) / fn.sum(), p, atol=1e-9)
        bound = math.hypot(*ft) / (mu * fz)
        assert np.nanmax(dist.utilisation[0]) >= bound - 1e-9
        if dist.exact[0] and np.nanmax(dist.yaw_utilisation[0]) < 1.0:
            np.testing.assert_allclose(np.nanmax(dist.utilisation[0]), bound, atol=1e-9)


def test_yaw_need_beyond_the_soles_torsion_is_carried_by_a_couple_or_slips() -> None:
    """A pure yaw moment on a standing robot: up to the soles' torsional capacity they twist
    without tangential force; beyond it, in double support, the feet push sideways against
    each other (the couple's utilisation, by brute force over its free component); on one
    foot the sole slips."""
    fz, mu = 50.0, 0.3
    poses = np.stack([_pose(0.0, 0.05, 0.0), _pose(0.0, -0.05, 0.0)])
    com = np.array([0.02, 0.0, 0.25])
    normal = np.array([[[0, 0, 1.0]] * 2])
    kappa = float(torsion_radius_m(0.0, 0.0))  # the CoPs stay at the sole centres
    capacity = mu * fz * kappa
    for need in (0.5 * capacity, 2.0 * capacity):
        args = (np.array([[0, 0, fz]]), np.array([[0, 0, need]]), com[None], poses[None], normal)
        dist = distribute(*args, np.array([[mu, mu]]), np.array([[True, True]]))
        assert dist.moment_residual_nm[0] < 1e-6 and not dist.tip[0]
        if need <= capacity:
            assert np.nanmax(dist.utilisation[0]) < 1e-12 and dist.exact[0]
            np.testing.assert_allclose(dist.yaw_moment_nm[0], [need / 2] * 2, rtol=1e-9)
        else:
            # the CoPs sit at the sole centres, 106.8 mm apart along y: a couple +-g with
            # g_x = -(need - capacity) / 0.1068 N, g_y free; each sole carries half the load
            g_y = np.linspace(-20.0, 20.0, 40001)
            brute = np.min(np.hypot((need - capacity) / 0.1068, g_y)) / (mu * fz / 2)
            np.testing.assert_allclose(np.nanmax(dist.utilisation[0]), brute, rtol=1e-6)
            assert not dist.exact[0]
            np.testing.assert_allclose(np.sum(dist.yaw_moment_nm[0]), capacity, rtol=1e-9)
        # on the left sole alone, the COM above its centre: the sole twists or slips
        above = np.array([[0.02, 0.0534, 0.25]])
        single = distribute(
            args[0], args[1], above, poses[None], normal, np.array([[mu, mu]]),
            np.array([[True, False]]),
        )  # fmt: skip
        assert not single.tip[0]
        assert single.yaw_utilisation[0, 0] == pytest.approx(need / capacity, rel=1e-9)


@settings(max_examples=200)
@given(
    points=st.lists(
        st.tuples(st.floats(-0.08, 0.08), st.floats(-0.044, 0.044), st.floats(0.01, 1.0)),
        min_size=1,
        max_size=6,
    )
)
def test_torsion_bound_bounds_every_pressure_with_that_cop(points) -> None:
    """Any pressure on the sole (point loads anywhere on it) has a mean distance from its own
    CoP no larger than the radius there; the corners reach it (brute force over the one free
    corner weight)."""
    xy = np.array([p[:2] for p in points])
    w = np.array([p[2] for p in points])
    w /= w.sum()
    cop = np.clip(w @ xy, [-0.08, -0.044], [0.08, 0.044])  # on the edge to rounding
    mean = float(w @ np.hypot(*(xy - cop).T))
    kappa = float(torsion_bound_m(cop[0], cop[1], 0.08, 0.044))
    assert mean <= kappa + 1e-12
    assert float(torsion_radius_m(cop[0], cop[1])) <= kappa + 1e-12  # the radius verify uses
    corners = np.array([[0.08, 0.044], [-0.08, -0.044], [0.08, -0.044], [-0.08, 0.044]])
    dist = np.hypot(*(corners - cop).T)
    u, v = cop[0] / 0.08, cop[1] / 0.044
    t = np.linspace(-0.25, 0.25, 100001)[:, None]
    base = np.array([(1 + u) * (1 + v), (1 - u) * (1 - v), (1 + u) * (1 - v), (1 - u) * (1 + v)])
    weights = base / 4 + t * np.array([1, 1, -1, -1])
    ok = np.all(weights >= -1e-12, axis=1)
    np.testing.assert_allclose((weights[ok] @ corners), np.tile(cop, (ok.sum(), 1)), atol=1e-12)
    assert kappa == pytest.approx(float(np.max(weights[ok] @ dist)), abs=1e-6)


def test_torsion_radius_known_values() -> None:
    assert float(torsion_radius_m(0.0, 0.0)) == pytest.approx(math.hypot(0.08, 0.044))
    assert float(torsion_radius_m(0.08, 0.0)) == pytest.approx(0.044)  # middle of the toe
    assert float(torsion_radius_m(0.0, -0.044)) == pytest.approx(0.08)  # middle of a side
    assert float(torsion_radius_m(0.08, 0.044)) == pytest.approx(0.0)  # a corner
    assert float(torsion_radius_m(0.09, 0.0)) == 0.0  # outside
    # between them: the corners of the 2 (80 - 40) x 2 (44 - 22) mm rectangle about the CoP
    assert float(torsion_radius_m(0.04, -0.022)) == pytest.approx(math.hypot(0.04, 0.022))


def test_unequal_friction_moves_the_load_to_the_grippier_sole() -> None:
    fz, ft = 50.0, 6.0
    poses = np.stack([_pose(0.0, 0.05, 0.0), _pose(0.0, -0.05, 0.0)])
    com = np.array([0.02, 0.0, 0.25])
    zmp = np.array([0.02, 0.0, 0.0])
    force = np.array([ft, 0.0, fz])
    moment = np.cross(zmp, force) - np.cross(com, force)
    dist = distribute(
        force[None], moment[None], com[None], poses[None], np.array([[[0, 0, 1.0]] * 2]),
        np.array([[0.4, 0.1]]), np.array([[True, True]]),
    )  # fmt: skip
    shares = dist.force_n[0, :, 2] / fz
    # the ZMP midway lets the left sole carry up to (0.0534 + 0.044) / 0.1068 of the load
    np.testing.assert_allclose(shares[0], (0.0534 + 0.044) / 0.1068, rtol=1e-9)
    u = dist.utilisation[0]
    np.testing.assert_allclose(u[0], u[1], rtol=1e-9)  # equalised
    np.testing.assert_allclose(u[0], ft / (fz * (0.4 * shares[0] + 0.1 * shares[1])), rtol=1e-9)


# --- the centroidal wrench ------------------------------------------------------------------


def _posture_q() -> np.ndarray:
    posture = stance_posture(np.array([0, 0.05, 0.0]), np.array([0, -0.05, 0.0]),
                             np.array([0.01, 0.0, 0.25]), nao=_nao())  # fmt: skip
    return posture.q


def test_constant_acceleration_translation_needs_m_a_minus_g_and_no_moment() -> None:
    nao = _nao()
    q = np.tile(_posture_q(), (9, 1))
    t = np.array([0.0, 0.01, 0.025, 0.03, 0.05, 0.06, 0.08, 0.085, 0.1])  # uneven
    a = np.array([0.7, -0.4, 1.3])
    pose = np.tile(np.eye(4), (t.size, 1, 1))
    pose[:, :3, 3] = 0.5 * a * t[:, None] ** 2 + np.array([0.1, 0.2, 0.3])
    cw = centroidal_wrench(t, pose, q, nao)
    np.testing.assert_allclose(
        cw.force_n, [nao.mass_kg * (a + np.array([0, 0, G]))] * t.size, atol=1e-9
    )
    np.testing.assert_allclose(cw.moment_nm, 0.0, atol=1e-9)


def _tangent_motion(seed: int):
    """q(t) = q0 (+) (v t) with a constant tangent v (base twist in its frame, joint rates):
    pinocchio's momentum at q(t), v is then exact."""
    model = _nao().model
    rng = np.random.default_rng(seed)
    v = np.concatenate([rng.normal(0.0, 0.2, 6), rng.normal(0.0, 0.6, model.nv - 6)])
    q0 = _posture_q()
    t = np.arange(41) * 0.005
    qs = np.array([pin.integrate(model, q0, v * tk) for tk in t])
    return t, qs, v


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_centroidal_momentum_and_its_rate_match_pinocchio(seed: int) -> None:
    nao = _nao()
    model, data = nao.model, nao.data
    t, qs, v = _tangent_motion(seed)
    poses = []
    for q in qs:
        pin.forwardKinematics(model, data, q)
        poses.append(data.oMi[1].homogeneous.copy())
    cw = centroidal_wrench(t, np.array(poses), qs, nao)
    for k in range(2, t.size - 2):
        pin.computeCentroidalMomentumTimeVariation(model, data, qs[k], v, np.zeros(model.nv))
        np.testing.assert_allclose(cw.angular_momentum[k], data.hg.angular, atol=2e-5)
        np.testing.assert_allclose(cw.moment_nm[k], data.dhg.angular, atol=2e-3)
        weight = np.array([0.0, 0.0, nao.mass_kg * G])
        np.testing.assert_allclose(cw.force_n[k], data.dhg.linear + weight, atol=2e-3)
        np.testing.assert_allclose(cw.com_m[k], data.com[0], atol=1e-12)


# --- reports, CLI, pipeline -------------------------------------------------------------------


def test_report_json_summary_and_plot_carry_the_wrench_fields(tmp_path: Path) -> None:
    left = [0.0, 0.05, 0.0]
    contacts = np.tile([True, False], (5, 1))
    trajectory = _standing(left, [0.12, -0.05, 0.03], [0.12, 0.05, 0.22], contacts=contacts)
    report = verify(trajectory, 0.5, anchor_xy_m=left[:2], joint_limit_tol_rad=None)
    data = json.loads(report.to_json(tmp_path / "r.json").read_text())
    assert data["model"] == "wrench" and data["verdict"] == "tip found"
    assert data["samples"]["state"][0] == ["tip", "separation"]
    assert len(data["samples"]["cop_m"]) == 5 and "moment_residual_nm" in data["samples"]
    assert "tip" in report.summary() and "CoP margin" in report.summary()
    assert report.worst is not None and report.worst.cop_margin_m == pytest.approx(-0.02, abs=1e-6)
    utilisation_figure(report).savefig(tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 0
    with pytest.raises(Exception, match="model"):
        verify(trajectory, 0.5, model="point")


def test_cli_model_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from slipplan.cli import main

    joints = _standing([0.0, 0.05, 0.0], [0.0, -0.05, 0.0], [0.0, 0.0, 0.26]).to_csv(
        tmp_path / "joints.csv"
    )
    assert main(["verify", str(joints), "--mu", "0.05"]) == 0
    assert main(["verify", str(joints), "--mu", "0.05", "--model", "wrench"]) == 0
    assert main(["verify", str(joints), "--mu", "0.05", "--model", "leg_axis"]) == 1
    capsys.readouterr()
    assert main(["verify", str(joints), "--mu", "0.05", "--model", "point"]) == 2
    assert "\n" not in capsys.readouterr().err.strip()


def test_cli_double_support_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from slipplan.cli import main

    joints = _standing([0.0, 0.05, 0.0], [0.0, -0.05, 0.0], [0.0, 0.0, 0.26]).to_csv(
        tmp_path / "joints.csv"
    )
    for check in ("friction_optimal", "compliance", "slide"):
        out = tmp_path / f"{check}.json"
        code = main(
            ["verify", str(joints), "--mu", "0.05", "--double-support", check, "-o", str(out)]
        )
        assert code == 0  # standing still: no check finds a slip
        slide = json.loads(out.read_text())["samples"].get("slide_m")
        assert (slide is not None) == (check == "slide")  # the option reached verify
    capsys.readouterr()
    leg_axis = ["--model", "leg_axis", "--double-support", "slide"]
    assert main(["verify", str(joints), "--mu", "0.05", *leg_axis]) == 2
    assert "--double-support" in capsys.readouterr().err


def test_pipeline_verifies_with_the_plans_model() -> None:
    from slipplan.pipeline import default_problem, verification_model

    problem = default_problem()
    for kind, model in (("leg_axis", "leg_axis"), ("cone", "wrench")):
        changed = dataclasses.replace(problem, model=dataclasses.replace(problem.model, kind=kind))
        assert verification_model(changed) == model


def test_a_yaw_need_beyond_the_cheap_radius_uses_the_exact_twist_radius() -> None:
    """One sole, the COM above a point 53 mm behind the sole centre (as in flat_wood's single
    support, where the swing leg needs a yaw moment): 90 % of the exact twist capacity
    holds (friction utilisation 0.9), although it is 117 % of the cheap radius's."""
    fz, mu = 50.0, 0.25
    poses = _pose(0.0, 0.05, 0.0)[None].repeat(2, axis=0)
    centre = np.array([SOLE_BOX_M[0][0] + 0.08, SOLE_BOX_M[0][2] + 0.044])
    spot = centre + np.array([-0.053, -0.004])
    com = np.array([spot[0], spot[1] + 0.05, 0.25])
    exact = float(twist_radius_m(-0.053, -0.004, 0.08, 0.044))
    cheap = float(torsion_radius_m(-0.053, -0.004))
    need = 0.9 * mu * fz * exact
    dist = distribute(
        np.array([[0, 0, fz]]), np.array([[0, 0, need]]), com[None], poses[None],
        np.array([[[0, 0, 1.0]] * 2]), np.array([[mu, mu]]), np.array([[True, False]]),
    )  # fmt: skip
    assert need / (mu * fz * cheap) > 1.15
    np.testing.assert_allclose(dist.friction_utilisation[0, 0], 0.9, rtol=1e-9)
    np.testing.assert_allclose(dist.yaw_moment_nm[0, 0], need, rtol=1e-9)
    assert dist.moment_residual_nm[0] < 1e-9 and not dist.tip[0]
