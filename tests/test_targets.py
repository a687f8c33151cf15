"""Gait targets: stance poses, swing clearance over terrain, smoothness, validation, files."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slipplan.errors import DataFileError, OutputExists, ParameterError
from slipplan.geometry import surface_frame
from slipplan.motion.swing import exp_so3, log_so3, natural_cubic, rpy_to_matrix
from slipplan.motion.targets import (
    ContactSpan,
    GaitTargets,
    targets_from_footholds,
    targets_from_plan,
)
from slipplan.motion.walks import standing_targets, walk_targets


class Bumps:
    """Smooth random terrain: a plane plus Gaussian bumps (vectorised height in m)."""

    def __init__(self, slope: tuple[float, float], bumps: list[tuple[float, float, float]]):
        self.slope = slope
        self.bumps = bumps

    def height(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        z = self.slope[0] * x + self.slope[1] * y
        for bx, by, bh in self.bumps:
            z = z + bh * np.exp(-((x - bx) ** 2 + (y - by) ** 2) / (2 * 0.03**2))
        return z

    def normal(self, x, y, eps=1e-6):
        gx = (self.height(x + eps, y) - self.height(x - eps, y)) / (2 * eps)
        gy = (self.height(x, y + eps) - self.height(x, y - eps)) / (2 * eps)
        n = np.array([-gx, -gy, 1.0])
        return n / np.linalg.norm(n)


def _walk_on(terrain, steps_x, swing_s, stance_s, feet_y=0.05):
    """Alternating footholds at the given x (left first), on the terrain, with their normals."""
    spans, t = [], 0.0
    x = {"left": 0.0, "right": 0.0}
    since = {"left": 0.0, "right": 0.0}
    y = {"left": feet_y, "right": -feet_y}
    for k, step in enumerate(steps_x):
        side = "left" if k % 2 == 0 else "right"
        t += stance_s
        p = (x[side], y[side], float(terrain.height(x[side], y[side])))
        spans.append(ContactSpan(side, p, tuple(terrain.normal(*p[:2])), since[side], t))
        x[side] += step
        since[side] = t + swing_s
        t += swing_s
    t += stance_s
    for side in ("left", "right"):
        p = (x[side], y[side], float(terrain.height(x[side], y[side])))
        spans.append(ContactSpan(side, p, tuple(terrain.normal(*p[:2])), since[side], t))
    times = np.array([0.0, t])
    com = np.array([[0.0, 0.0, 0.26], [max(x.values()), 0.0, 0.26]])
    return times, com, spans


terrains = st.builds(
    Bumps,
    st.tuples(st.floats(-0.15, 0.15), st.floats(-0.1, 0.1)),
    st.lists(
        st.tuples(st.floats(-0.05, 0.3), st.floats(-0.1, 0.1), st.floats(0.0, 0.04)), max_size=4
    ),
)


@settings(max_examples=40)
@given(
    terrain=terrains,
    steps=st.lists(st.floats(-0.04, 0.12), min_size=1, max_size=4),
    swing_s=st.floats(0.2, 0.6),
    clearance=st.floats(0.005, 0.04),
)
def test_swing_sole_never_below_terrain_plus_clearance(terrain, steps, swing_s, clearance):
    times, com, spans = _walk_on(terrain, steps, swing_s, 0.15)
    targets = targets_from_footholds(
        times, com, spans, terrain=terrain, clearance_m=clearance, rate_hz=200.0
    )
    for k, side in enumerate(("left", "right")):
        pose = targets.sole(side)
        air = ~targets.contacts[:, k]
        p = pose[air, :3, 3]
        ground = terrain.height(p[:, 0], p[:, 1])
        own = [s for s in spans if s.side == side]
        footholds = np.array([s.position_m for s in own])
        # Each airborne sample either sits exactly above a foothold (vertical lift-off or
        # touch-down: no sliding over the surface) no lower than it, or clears the terrain.
        dist = np.linalg.norm(p[:, None, :2] - footholds[None, :, :2], axis=2)
        above = dist.min(axis=1) < 1e-12
        nearest = footholds[dist.argmin(axis=1)]
        assert np.all(p[above, 2] >= nearest[above, 2] - 1e-12)
        assert np.all(p[~above, 2] >= ground[~above] + clearance - 1e-9)


def test_stance_samples_hit_the_footholds_with_the_surface_normal():
    terrain = Bumps((0.1, -0.05), [(0.1, 0.05, 0.02)])
    times, com, spans = _walk_on(terrain, [0.06, 0.1, 0.06], 0.4, 0.2)
    targets = targets_from_footholds(times, com, spans, terrain=terrain, yaw_rad=0.0)
    for span in spans:
        k = 0 if span.side == "left" else 1
        on = (targets.times_s >= span.t_start_s - 1e-9) & (targets.times_s <= span.t_end_s + 1e-9)
        assert on.any() and targets.contacts[on, k].all()
        pose = targets.sole(span.side)[on]
        np.testing.assert_allclose(pose[:, :3, 3], np.broadcast_to(span.position_m, (on.sum(), 3)))
        np.testing.assert_allclose(pose[:, :3, 2], np.broadcast_to(span.normal, (on.sum(), 3)))
        # Heading: the sole x axis is the world x axis (yaw 0) projected onto the surface.
        heading = np.array([1.0, 0.0, 0.0])
        np.testing.assert_allclose(pose[:, :3, 0] @ np.cross(span.normal, heading), 0.0, atol=1e-12)
        assert np.all(pose[:, :3, 0] @ heading > 0.9)
    # Out of every foothold's span the foot is in the air.
    assert (~targets.contacts).any(axis=0).all()


def test_swing_velocity_and_acceleration_match_the_quintic_bounds():
    swing_s, frac, clearance, step = 0.4, 0.25, 0.02, 0.08
    targets = walk_targets(
        3, step_length_m=step, single_support_s=swing_s, clearance_m=clearance, rate_hz=1000.0
    )
    dt = 1e-3
    p = targets.left_sole[:, :3, 3]
    vel = np.diff(p, axis=0) / dt
    acc = np.diff(p, n=2, axis=0) / dt**2
    # Quintic smoothstep: peak slope 15/8, peak curvature 10/sqrt(3) (per unit phase).
    t_lift, t_travel = frac * swing_s, (1 - 2 * frac) * swing_s
    travel = 2 * step  # the middle swing of the left foot travels two step lengths
    assert np.abs(vel[:, 2]).max() <= 15 / 8 * clearance / t_lift * 1.001
    assert np.abs(vel[:, 0]).max() <= 15 / 8 * travel / t_travel * 1.001
    assert np.abs(acc[:, 2]).max() <= 10 / np.sqrt(3) * clearance / t_lift**2 * 1.01
    assert np.abs(acc[:, 0]).max() <= 10 / np.sqrt(3) * travel / t_travel**2 * 1.01
    # The peaks are reached (the bound is tight, not vacuous).
    assert np.abs(vel[:, 2]).max() >= 0.99 * 15 / 8 * clearance / t_lift
    # No jumps anywhere: COM and feet move by a bounded amount per sample.
    assert np.abs(np.diff(targets.com_m, axis=0)).max() / dt < 1.0


def test_natural_cubic_spline_is_exact_on_lines_and_c2():
    x = np.array([0.0, 0.3, 0.5, 1.2, 2.0])
    y = np.column_stack([2 * x - 1, -x, np.full_like(x, 0.26)])
    xq = np.linspace(0, 2, 401)
    np.testing.assert_allclose(
        natural_cubic(x, y, xq), np.column_stack([2 * xq - 1, -xq, 0 * xq + 0.26]), atol=1e-12
    )
    y2 = np.sin(x)[:, None]
    f = natural_cubic(x, y2, xq)[:, 0]
    np.testing.assert_allclose(natural_cubic(x, y2, x)[:, 0], np.sin(x), atol=1e-12)
    h = xq[1] - xq[0]
    second = np.diff(f, 2) / h**2
    assert np.abs(np.diff(second)).max() < 0.1  # continuous second derivative
    assert abs(second[0]) < 0.05 and abs(second[-1]) < 0.05  # natural ends


def test_so3_helpers_round_trip_and_rpy_convention():
    rng = np.random.default_rng(0)
    vec = rng.uniform(-3.0, 3.0, (50, 3))
    vec = vec[np.linalg.norm(vec, axis=1) < np.pi - 1e-3]
    np.testing.assert_allclose(log_so3(exp_so3(vec)), vec, atol=1e-9)
    roll, pitch, yaw = 0.1, -0.2, 0.3
    rx = exp_so3(np.array([[roll, 0, 0]]))[0]
    ry = exp_so3(np.array([[0, pitch, 0]]))[0]
    rz = exp_so3(np.array([[0, 0, yaw]]))[0]
    np.testing.assert_allclose(rpy_to_matrix([roll, pitch, yaw]), rz @ ry @ rx, atol=1e-12)
    r = surface_frame([0.0, -np.sin(0.2), np.cos(0.2)], yaw_rad=0.0)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(r[:, 2], [0.0, -np.sin(0.2), np.cos(0.2)], atol=1e-12)


def test_standing_targets_and_resample():
    t = standing_targets(1.0, rate_hz=50.0, sway_m=(0.0, 0.02, 0.0))
    assert len(t) == 51 and t.contacts.all()
    np.testing.assert_allclose(t.left_sole[:, 1, 3], 0.05)
    fine = t.resample(100.0)
    assert len(fine) == 101
    np.testing.assert_allclose(fine.com_m[::2], t.com_m, atol=1e-12)
    np.testing.assert_allclose(fine.com_m[1::2], 0.5 * (t.com_m[1:] + t.com_m[:-1]), atol=1e-12)
    w = walk_targets(3, rate_hz=100.0)
    half = w.resample(50.0)
    np.testing.assert_allclose(half.left_sole, w.left_sole[::2], atol=1e-12)
    np.testing.assert_array_equal(half.contacts, w.contacts[::2])


def test_npz_round_trip_and_no_silent_overwrite(tmp_path):
    w = walk_targets(2, rate_hz=50.0)
    path = w.to_npz(tmp_path / "t.npz")
    back = GaitTargets.from_npz(path)
    for name in ("times_s", "com_m", "left_sole", "right_sole", "trunk_rpy_rad", "contacts"):
        np.testing.assert_array_equal(getattr(back, name), getattr(w, name))
    with pytest.raises(OutputExists):
        w.to_npz(path)
    w.to_npz(path, force=True)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(DataFileError):
        GaitTargets.from_npz(tmp_path / "bad.npz")


def test_bad_inputs_are_reported_by_name():
    t = standing_targets(0.1)
    bad = np.array(t.left_sole)
    bad[3, :3, :3] *= 2.0
    with pytest.raises(ParameterError, match=r"left_sole\[3\]"):
        GaitTargets(t.times_s, t.com_m, bad, t.right_sole, t.trunk_rpy_rad, t.contacts)
    with pytest.raises(ParameterError, match="times_s"):
        GaitTargets(
            t.times_s[::-1], t.com_m, t.left_sole, t.right_sole, t.trunk_rpy_rad, t.contacts
        )
    times, com = np.array([0.0, 1.0]), np.zeros((2, 3))
    left = ContactSpan("left", (0, 0.05, 0), t_start_s=0.0, t_end_s=1.0)
    with pytest.raises(ParameterError, match="right footholds covering"):
        targets_from_footholds(times, com, [left])
    overlap = [left, ContactSpan("left", (0.1, 0.05, 0), t_start_s=0.5, t_end_s=1.0)]
    right = ContactSpan("right", (0, -0.05, 0), t_start_s=0.0, t_end_s=1.0)
    with pytest.raises(ParameterError, match="t_start_s"):
        targets_from_footholds(times, com, [*overlap, right])
    teleport = [
        ContactSpan("left", (0, 0.05, 0), t_start_s=0.0, t_end_s=0.5),
        ContactSpan("left", (0.1, 0.05, 0), t_start_s=0.5, t_end_s=1.0),
        right,
    ]
    with pytest.raises(ParameterError, match="swing"):
        targets_from_footholds(times, com, teleport)
    with pytest.raises(ParameterError, match="side"):
        targets_from_footholds(times, com, [ContactSpan("middle", (0, 0, 0), t_end_s=1.0)])
    with pytest.raises(ParameterError, match=r"hips.*'body' or 'offset'"):
        targets_from_footholds(times, com, [left, right], hips="pelvis")


def test_targets_from_plan_use_the_exact_com_sampler_offset_and_problem_terrain():
    class Sample:
        def __init__(self, com):
            self.com_m = com

    class FakePlan:
        """COM with a kink at t = 0.5 (piecewise quadratic), on a 3 cm platform."""

        times_s = np.array([0.0, 0.5, 1.0])
        com_m = np.array([[0.0, 0.0, 0.28], [0.01, 0.0, 0.28], [0.04, 0.0, 0.28]])
        footholds = (
            ContactSpan("left", (0.0, 0.05, 0.03), t_start_s=0.0, t_end_s=1.0),
            ContactSpan("right", (0.0, -0.05, 0.03), t_start_s=0.0, t_end_s=0.3),
            ContactSpan("right", (0.05, -0.05, 0.03), t_start_s=0.7, t_end_s=1.0),
        )

        class problem:  # noqa: N801 - mimics plan.problem.terrain
            terrain = Bumps((0.0, 0.0), [])

        @staticmethod
        def com(t):
            t = np.asarray(t)
            x = np.where(t < 0.5, 0.04 * t**2, 0.01 + 0.04 * (t - 0.5) + 0.04 * (t - 0.5) ** 2)
            return np.stack([x, 0 * t, 0 * t + 0.28], axis=-1)

        def sample(self, t):
            return Sample(self.com(t))

    plan = FakePlan()
    plan.problem.terrain = Bumps((0.0, 0.0), [(0.02, -0.05, 0.03)])  # a 3 cm bump on the path
    targets = targets_from_plan(plan, rate_hz=100.0, com_offset_m=(0.0, 0.0, 0.02))
    np.testing.assert_allclose(
        targets.com_m, plan.com(targets.times_s) + np.array([0, 0, 0.02]), atol=1e-9
    )
    air = ~targets.contacts[:, 1]
    assert air.any()
    # The bump of the plan's terrain (0.03 m) is cleared by the default 2 cm clearance.
    assert targets.right_sole[air, 2, 3].max() >= 0.03 + 0.02 - 1e-9


def test_whole_sole_rectangle_clears_a_stair_edge_including_the_toe():
    """Brute force over the true 160 x 88 mm sole (a finer grid than the planner's probes):
    crossing a 2 cm riser whose edge is 5 mm ahead of the toe, every point of the sole stays
    ``clearance`` above the treads once the foot has left its foothold, and never dips below
    them on the vertical lift-off and touch-down. A 9 cm disc would leave the toe's last
    centimetre unchecked and 1 mm short of the clearance here."""
    from slipplan.motion.swing import NAO_FOOTPRINT_M
    from slipplan.terrain import Steps

    terrain = Steps(edges_x_m=[0.105], heights_m=[0.0, 0.02], edge_margin_m=0.005)
    clearance = 0.02
    spans = [
        ContactSpan("left", (0.0, 0.05, 0.0), t_start_s=0.0, t_end_s=0.3),
        ContactSpan("left", (0.2, 0.05, 0.02), t_start_s=1.0, t_end_s=1.3),
        ContactSpan("right", (0.0, -0.05, 0.0), t_start_s=0.0, t_end_s=1.3),
    ]
    times, com = np.array([0.0, 1.3]), np.array([[0.0, 0.0, 0.26], [0.1, 0.0, 0.28]])
    targets = targets_from_footholds(
        times, com, spans, terrain=terrain, clearance_m=clearance, rate_hz=500.0
    )
    x0, x1, y0, y1 = NAO_FOOTPRINT_M
    gx, gy = np.meshgrid(np.linspace(x0, x1, 65), np.linspace(y0, y1, 37))
    sole_pts = np.column_stack([gx.ravel(), gy.ravel(), 0 * gx.ravel(), 1 + 0 * gx.ravel()])
    air = ~targets.contacts[:, 0]
    poses = targets.left_sole[air]
    world = np.einsum("tij,kj->tki", poses, sole_pts)[..., :3]
    gap = world[..., 2] - terrain.height(world[..., 0], world[..., 1])
    moved = np.abs(poses[:, 0, 3] - np.round(poses[:, 0, 3] / 0.2) * 0.2) > 1e-12
    assert moved.sum() > 100 and (~moved).sum() > 100
    assert gap[moved].min() >= clearance - 1e-9
    assert gap[~moved].min() >= -1e-12
    # The bound is tight: the toe passes the edge with exactly the clearance (least lift).
    assert gap[moved].min() == pytest.approx(clearance, abs=2e-4)


def _sole_gaps(poses, terrain):
    """Gap (m) of every point of a fine grid over NAO's true sole rectangle above the terrain,
    (T, k), for sole poses (T, 4, 4)."""
    from slipplan.motion.swing import NAO_FOOTPRINT_M

    x0, x1, y0, y1 = NAO_FOOTPRINT_M
    gx, gy = np.meshgrid(np.linspace(x0, x1, 65), np.linspace(y0, y1, 37))
    pts = np.column_stack([gx.ravel(), gy.ravel(), 0 * gx.ravel(), 1 + 0 * gx.ravel()])
    world = np.einsum("tij,kj->tki", poses, pts)[..., :3]
    return world[..., 2] - terrain.height(world[..., 0], world[..., 1])


def test_raise_climbs_only_where_the_sole_passes_over_the_edge():
    """Crossing a 2 cm riser the foot leaves its tread at the clearance, climbs to clear the
    upper tread only as the toe nears the edge (within the 3 cm ramp), and never lets any point
    of the true sole rectangle come closer than the clearance once it has left its foothold."""
    from slipplan.terrain import Steps

    terrain = Steps(edges_x_m=[0.12], heights_m=[0.0, 0.02], edge_margin_m=0.01)
    clearance = 0.02
    spans = [
        ContactSpan("left", (-0.05, 0.05, 0.0), t_start_s=0.0, t_end_s=0.3),
        ContactSpan("left", (0.2, 0.05, 0.02), t_start_s=1.3, t_end_s=1.6),
        ContactSpan("right", (0.0, -0.05, 0.0), t_start_s=0.0, t_end_s=1.6),
    ]
    times, com = np.array([0.0, 1.6]), np.array([[0.0, 0.0, 0.26], [0.1, 0.0, 0.28]])
    targets = targets_from_footholds(
        times, com, spans, terrain=terrain, clearance_m=clearance, rate_hz=500.0
    )
    air = ~targets.contacts[:, 0]
    poses = targets.left_sole[air]
    x, z = poses[:, 0, 3], poses[:, 2, 3]
    gap = _sole_gaps(poses, terrain)
    moved = (np.abs(x + 0.05) > 1e-12) & (np.abs(x - 0.2) > 1e-12)
    assert gap[moved].min() >= clearance - 1e-9
    assert gap[~moved].min() >= -1e-12
    # The toe (100 mm ahead of the sole frame) reaches the edge at x = 0.02 m; 3 cm before
    # that (and more) the foot has risen only to about the clearance over the lower tread
    # (plus the line's own rise, 2 mm), not to the 4 cm it needs over the upper one.
    early = moved & (x < 0.02 - 0.03 - 0.005)
    assert early.sum() > 10
    assert z[early].max() < clearance + 0.005
    # Over the edge the whole sole clears the upper tread (0.02 m) by the clearance.
    assert z[moved & (x > 0.02)].min() >= 0.02 + clearance - 1e-9


def test_leg_angles_put_the_ankle_where_asked_by_forward_kinematics():
    """The closed-form leg angles of :mod:`slipplan.motion.leg_reach`, applied to the pinocchio
    model, put the ankle-pitch axis at the requested offset from the hip-pitch axis with the sole
    parallel to the torso (an independent forward kinematics)."""
    import pinocchio as pin

    from slipplan.motion.leg_reach import joint_margin_rad, leg_angles_rad
    from slipplan.robots import load_nao

    nao = load_nao()
    model, data = nao.model, nao.data
    rng = np.random.default_rng(3)
    for side, p in (("left", "L"), ("right", "R")):
        for _ in range(12):
            rel = np.array(
                [rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05), -rng.uniform(0.11, 0.19)]
            )
            angles = leg_angles_rad(side, rel)
            pin.forwardKinematics(
                model, data, nao.configuration({k: float(v) for k, v in angles.items()})
            )
            torso = data.oMi[1].rotation
            hip = data.oMi[model.getJointId(f"{p}HipPitch")].translation
            ankle = data.oMi[model.getJointId(f"{p}AnklePitch")]
            np.testing.assert_allclose(torso.T @ (ankle.translation - hip), rel, atol=1e-9)
            foot = torso.T @ data.oMi[model.getJointId(f"{p}AnkleRoll")].rotation
            np.testing.assert_allclose(foot, np.eye(3), atol=1e-9)
            # The margin is the nearest limit's distance: the angle within its limits iff >= 0.
            limits = {j: (model.lowerPositionLimit[model.joints[model.getJointId(j)].idx_q],
                          model.upperPositionLimit[model.joints[model.getJointId(j)].idx_q])
                      for j in angles}  # fmt: skip
            inside = all(lo <= float(angles[j]) <= hi for j, (lo, hi) in limits.items())
            assert inside == bool(joint_margin_rad(side, rel) >= 0.0)
    # Out of reach (beyond the straight leg) the margin is negative.
    assert joint_margin_rad("left", (0.0, 0.05, -0.25)) < 0.0


def _long_step(step_m):
    """The left foot steps ``step_m`` ahead while the COM waits over the right foot and comes
    forward only as the foot lands: the symmetric swing would hover far ahead of the hip."""
    spans = [
        ContactSpan("left", (0.0, 0.05, 0.0), t_start_s=0.0, t_end_s=0.6),
        ContactSpan("left", (step_m, 0.05, 0.0), t_start_s=1.4, t_end_s=2.0),
        ContactSpan("right", (0.0, -0.05, 0.0), t_start_s=0.0, t_end_s=2.0),
    ]
    half = step_m / 2
    times = np.array([0.0, 0.6, 1.0, 1.4, 2.0])
    com = np.array(
        [
            [0.0, 0.0, 0.245],
            [0.0, -0.035, 0.245],
            [0.0, -0.04, 0.24],
            [half - 0.005, -0.02, 0.235],
            [half, 0.0, 0.235],
        ]
    )
    return times, com, spans


def _swing_lengths(targets, robot):
    """The swinging left leg's hip -> ankle lengths (m), the hips where NAO's whole body
    puts them (:mod:`slipplan.motion.body_hips`, checked against pinocchio in its tests)."""
    from slipplan.motion.body_hips import body_hips_m

    hips = body_hips_m(targets.com_m, targets.left_sole, targets.right_sole, np.eye(3))[0]
    air = ~targets.contacts[:, 0]
    sole = targets.left_sole[air]
    ankle = sole[:, :3, 3] + robot.ankle_height_m * sole[:, :3, 2]
    return np.linalg.norm(ankle - hips[air], axis=1)


@pytest.mark.parametrize("step_m", [0.16, 0.18])
def test_swing_timing_keeps_the_ankle_in_reach_so_nao_can_track_a_long_step(step_m):
    """On the symmetric timing the swinging ankle of a long step passes the leg's reach
    (> leg_max + slack from the hip) and NAO's IK cannot hold the trunk; with the robot given,
    the timing keeps it within reach, the whole sole still clears the ground, the stance samples
    are unchanged, and NAO's whole-body IK tracks every target within tolerance."""
    from slipplan.errors import IKFailed
    from slipplan.model.robot import RobotParams
    from slipplan.motion.ik import to_joints
    from slipplan.motion.swing_timing import SWING_REACH_SLACK_M
    from slipplan.terrain import Flat

    nao = RobotParams.nao()
    times, com, spans = _long_step(step_m)
    plain = targets_from_footholds(times, com, spans)
    reach = targets_from_footholds(times, com, spans, robot=nao)
    longest = nao.leg_max_m + SWING_REACH_SLACK_M
    assert _swing_lengths(plain, nao).max() > longest + 0.005
    lengths = _swing_lengths(reach, nao)
    assert nao.leg_min_m <= lengths.min() and lengths.max() <= longest
    np.testing.assert_array_equal(plain.contacts, reach.contacts)
    for side in ("left", "right"):
        on = reach.contacts[:, 0 if side == "left" else 1]
        np.testing.assert_array_equal(plain.sole(side)[on], reach.sole(side)[on])
    air = ~reach.contacts[:, 0]
    gap = _sole_gaps(reach.left_sole[air], Flat())
    lifted = (
        np.abs(reach.left_sole[air, 0, 3] - np.round(reach.left_sole[air, 0, 3] / step_m) * step_m)
        > 1e-12
    )
    assert gap[lifted].min() >= 0.02 - 1e-9 and gap.min() >= -1e-12
    trajectory = to_joints(reach)  # raises IKFailed past any tolerance
    assert trajectory.tracking_errors["trunk_orientation"].max() < 0.05
    with pytest.raises(IKFailed):
        to_joints(plain)


def test_joint_speed_ratio_scales_with_the_pace_and_names_the_fastest_joint():
    """Along the same ankle path, twice as fast is twice the fraction of the velocity limit; the
    fraction is the largest joint rate over its documented limit (brute force over joints)."""
    from slipplan.motion.leg_reach import joint_speed_ratio, leg_angles_rad
    from slipplan.robots.nao.params import JOINTS

    s = np.linspace(0.0, 1.0, 41)[:, None]
    path = np.array([-0.06, 0.04, -0.17]) + s * np.array([0.14, -0.01, 0.04])
    slow = joint_speed_ratio("left", path, np.linspace(0.0, 0.8, 41))
    fast = joint_speed_ratio("left", path, np.linspace(0.0, 0.4, 41))
    assert fast == pytest.approx(2.0 * slow, rel=1e-12)
    limits = {j.name: j.velocity_radps for j in JOINTS}
    rates = [
        np.abs(np.diff(a)).max() / 0.02 / limits[n] for n, a in leg_angles_rad("left", path).items()
    ]
    assert slow == pytest.approx(max(rates), rel=1e-12)
    assert joint_speed_ratio("left", path[:1], [0.0]) == 0.0


@pytest.mark.parametrize("start_x", [0.2134, 0.2372, 0.2659])
def test_an_edge_crossed_between_the_raise_probes_is_cleared_too(start_x):
    """A swing up a riser (the stairs' second crossing, onto x = 0.38 m): sampled far finer
    than the raise's 1 mm probes, the whole sole keeps the clearance once off its foothold.
    The sole's line rises between two probes, so an edge crossed between them needs up to
    that rise more than the next probe says (up to 0.1 mm short without it)."""
    from slipplan.terrain import Steps

    terrain = Steps(edges_x_m=[0.12, 0.36], heights_m=[0.0, 0.02, 0.04], edge_margin_m=0.01)
    clearance = 0.02
    spans = [
        ContactSpan("left", (start_x, 0.05, 0.02), t_start_s=0.0, t_end_s=0.3),
        ContactSpan("left", (0.38, 0.05, 0.04), t_start_s=1.2, t_end_s=1.5),
        ContactSpan("right", (0.30, -0.05, 0.02), t_start_s=0.0, t_end_s=1.5),
    ]
    times = np.array([0.0, 1.5])
    com = np.array([[0.25, 0.0, 0.28], [0.34, 0.0, 0.29]])
    targets = targets_from_footholds(
        times, com, spans, terrain=terrain, clearance_m=clearance, rate_hz=20000.0
    )
    poses = targets.left_sole[~targets.contacts[:, 0]]
    x = poses[:, 0, 3]
    moved = (np.abs(x - start_x) > 1e-12) & (np.abs(x - 0.38) > 1e-12)
    gap = _sole_gaps(poses[moved], terrain)
    assert moved.sum() > 1000
    assert gap.min() >= clearance - 1e-9


def test_when_the_symmetric_timing_fails_the_swing_takes_the_fitting_candidate_slowest_to_lift():
    """Brute force over :func:`timing_candidates` on the first left crossing of ``stairs_2cm``
    (a 16 cm step up a 2 cm riser in 0.9 s, the hip on that plan's COM path): the symmetric
    timing runs a leg joint past its velocity limit, and :func:`choose_timing` returns, among
    the candidates that keep the ankle in reach and every joint within FIT_SPEED_RATIO of its
    velocity limit, the one whose shorter vertical phase (lift-off or touch-down) is longest,
    on a tie the one whose smaller room (the ankle's margin inside the reach, or SPEED_ROOM_M
    per unit of velocity room) is largest; not the first that fits (which runs a joint at 98 %
    of its limit: the IK then hit it), nor the one with the most room (a 15 % lift-off)."""
    import functools

    from slipplan.model.robot import RobotParams
    from slipplan.motion.swing import NAO_FOOTPRINT_M, footprint_points, swing_poses
    from slipplan.motion.swing_timing import (
        FIT_SPEED_RATIO,
        SPEED_ROOM_M,
        SWING_REACH_SLACK_M,
        LegReach,
        choose_timing,
        timing_candidates,
    )
    from slipplan.terrain import Steps

    nao = RobotParams.nao()
    # the plan's COM (x, y) every 0.1 s of the swing (m), at 0.267 m
    com_x = [0.0025, 0.0066, 0.0098, 0.0123, 0.0150, 0.0186, 0.0242, 0.0326, 0.0438, 0.0566]
    com_y = [
        -0.0246,
        -0.0346,
        -0.0397,
        -0.0422,
        -0.0436,
        -0.0446,
        -0.0445,
        -0.0417,
        -0.0344,
        -0.0218,
    ]
    n = 91
    times, knots = np.linspace(0.0, 0.9, n), np.linspace(0.0, 0.9, 10)
    com = np.column_stack([np.interp(times, knots, com_x), np.interp(times, knots, com_y)])
    hips = np.column_stack([com, np.full(n, 0.267)]) + nao.hip_offsets()[0]
    longest = nao.leg_max_m + SWING_REACH_SLACK_M
    reach = LegReach(hips, nao.leg_min_m, longest, nao.ankle_height_m, "left", times)
    start, end = np.eye(4), np.eye(4)
    start[:3, 3], end[:3, 3] = (-0.019, 0.04, 0.0), (0.14, 0.04, 0.02)
    rows = np.arange(1, n - 1)
    terrain = Steps([0.12], [0.0, 0.02], edge_margin_m=0.01)
    make = functools.partial(
        swing_poses,
        start,
        end,
        times[rows] / 0.9,
        terrain.height,
        0.02,
        footprint_points(NAO_FOOTPRINT_M),
    )
    progress = hips[rows, 0]
    candidates = timing_candidates(0.25)
    trials = [make(t, progress) for t in candidates]
    margins = np.array([reach.margin_m(p, rows) for p in trials])
    speeds = np.array([reach.speed_ratio(p, rows) for p in trials])
    assert speeds[0] > 1.0
    rooms = np.minimum(margins, SPEED_ROOM_M * (1.0 - speeds))
    phases = [sorted(round(v, 9) for v in (t.lift_end, 1.0 - t.drop_start)) for t in candidates]
    vertical = np.array([p[0] for p in phases])
    fitting = np.flatnonzero((margins >= 0.0) & (speeds <= FIT_SPEED_RATIO))
    best = max(fitting, key=lambda k: (*phases[k], rooms[k]))
    chosen = choose_timing(make, reach, rows, start, end, 0.25)
    np.testing.assert_array_equal(chosen, trials[best])
    assert speeds[best] <= FIT_SPEED_RATIO and margins[best] >= 0.0
    assert vertical[best] > vertical[int(np.argmax(rooms))]
    fits = np.flatnonzero((margins >= 0.003) & (speeds <= 1.0))
    assert speeds[fits[0]] > 0.95


def test_landing_tilt_lifts_toe_and_outer_edge_at_touch_down_and_is_gone_after_settling():
    from slipplan.motion.swing import LandingTilt

    terrain = Bumps((0.0, 0.0), [])
    times, com, spans = _walk_on(terrain, [0.06, 0.1, 0.06], 0.4, 0.2)
    plain = targets_from_footholds(times, com, spans, terrain=terrain, rate_hz=1000.0)
    tilt = LandingTilt(toe_up_rad=0.004, outer_edge_up_rad=0.006, settle_s=0.05)
    tilted = targets_from_footholds(
        times, com, spans, terrain=terrain, rate_hz=1000.0, landing=tilt
    )
    t = plain.times_s
    np.testing.assert_array_equal(tilted.contacts, plain.contacts)
    for side, outward in (("left", 1.0), ("right", -1.0)):
        a, b = plain.sole(side), tilted.sole(side)
        # A rotation about the sole frame's origin: positions are those of the plain track.
        np.testing.assert_allclose(b[:, :3, 3], a[:, :3, 3], atol=1e-15)
        rel = np.einsum("tji,tjk->tik", a[:, :3, :3], b[:, :3, :3])
        vec = log_so3(rel)
        starts = [s.t_start_s for s in spans if s.side == side and s.t_start_s > 0.0]
        for td in starts:
            k = int(np.argmin(np.abs(t - td)))
            # At the touch-down (level ground): the toe 0.1 m ahead is 0.1 sin(4 mrad) up,
            # the outer edge 0.05 m out is 0.05 sin(6 mrad) cos(4 mrad) up (R = Ry Rx).
            toe = b[k, :3, :3] @ (0.1, 0.0, 0.0)
            edge = b[k, :3, :3] @ (0.0, outward * 0.05, 0.0)
            assert toe[2] == pytest.approx(0.1 * np.sin(0.004), rel=1e-9)
            assert edge[2] == pytest.approx(0.05 * np.sin(0.006) * np.cos(0.004), rel=1e-9)
            after = (t >= td + 0.05 - 1e-9) & plain.contacts[:, 0 if side == "left" else 1]
            after &= t < td + 0.2
            np.testing.assert_allclose(vec[after], 0.0, atol=1e-12)
        # The angle moves no faster than the settling quintic's steepest slope (15/8 of the
        # tilt per settle_s): no jump at a touch-down or a lift-off.
        angle = np.linalg.norm(vec, axis=1)
        steepest = 15.0 / 8.0 * np.hypot(0.004, 0.006) / 0.05 * 1e-3
        assert np.max(np.abs(np.diff(angle))) <= steepest * (1.0 + 1e-6)
        first = plain.contacts[:, 0 if side == "left" else 1] & (t < min(starts) - 0.4)
        np.testing.assert_allclose(angle[first], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("field", "value"), [("toe_up_rad", 0.2), ("outer_edge_up_rad", np.nan), ("settle_s", 0.0)]
)
def test_landing_tilt_rejects_bad_values_by_name(field, value):
    from slipplan.motion.swing import LandingTilt

    with pytest.raises(ParameterError, match=field):
        LandingTilt(**{field: value})
