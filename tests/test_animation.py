"""``slipplan animate``: the frames show the robot where forward kinematics puts it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from matplotlib import colormaps
from PIL import Image

from slipplan.cli import main
from slipplan.errors import ParameterError
from slipplan.pipeline import RunResult, run
from slipplan.plots.animation import VIEWS, WalkAnimation
from slipplan.plots.style import UTILISATION_CMAP
from slipplan.plots.walk import animate_walk
from slipplan.verification.anchor import verification_anchor_m
from slipplan.verification.kinematics import configurations, default_nao, trajectory_kinematics
from slipplan.verification.skeleton import frame_samples, skeleton


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[RunResult, Path]:
    out = tmp_path_factory.mktemp("anim") / "out"
    return run(None, out, animate=True), out


@pytest.fixture(scope="module")
def drawn(default_run):
    result, _ = default_run
    terrain = result.problem.terrain
    kin = trajectory_kinematics(
        result.trajectory,
        terrain=terrain,
        anchor_xy_m=verification_anchor_m(result.plan, result.trajectory.contacts)[:2],
    )
    samples = frame_samples(result.trajectory.times_s, 12.5, 20)
    sk = skeleton(result.trajectory, kin, samples)
    footholds = [(f.side, f.position_m) for f in result.plan.footholds]
    return kin, sk, WalkAnimation(sk, result.report, terrain=terrain, footholds=footholds)


def test_the_command_help_states_the_pipelines_defaults() -> None:
    import slipplan.commands.animate as command
    import slipplan.pipeline as pipeline
    import slipplan.plots.walk as walk

    assert command.DEFAULT_FPS == walk.ANIMATION_FPS
    assert command.DEFAULT_MAX_FRAMES == walk.ANIMATION_MAX_FRAMES
    assert pipeline.ANIMATION_FILE == "walk.gif"


def test_frame_samples_are_bounded_and_span_the_walk() -> None:
    t = np.arange(381) * 0.01
    s = frame_samples(t, 12.5, 150)
    assert s[0] == 0 and s[-1] == 380 and s.size == 49  # 3.8 s at 12.5 frames/s: 47.5 -> 48 steps
    np.testing.assert_allclose(t[s], np.linspace(0, 3.8, 49), atol=0.005 + 1e-12)  # nearest
    capped = frame_samples(t, 100.0, 10)
    assert capped.size == 10 and capped[0] == 0 and capped[-1] == 380
    for fps, frames in ((0.0, 10), (12.5, 1)):
        with pytest.raises(ParameterError):
            frame_samples(t, fps, frames)


def test_drawn_links_are_pinocchio_fk_placed_like_the_verification(default_run, drawn) -> None:
    result, _ = default_run
    kin, sk, anim = drawn
    nao = default_nao()
    model, data = nao.model, pin.Data(nao.model)
    q = configurations(result.trajectory, nao)
    knee = sk.names.index("LKneePitch")
    for frame in (0, sk.samples.size // 2, sk.samples.size - 1):
        k = int(sk.samples[frame])
        anim.update(frame)
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        torso = kin.torso_pose[k]
        expected = {
            name: (torso @ np.append(data.oMi[model.getJointId(name)].translation, 1.0))[:3]
            for name in ("LKneePitch", "RKneePitch", "HeadYaw", "LElbowRoll")
        }
        sole_l = (torso @ data.oMf[model.getFrameId("l_sole")].homogeneous)[:3, 3]
        # The sole the figure draws is where the verification placed it, and FK agrees.
        np.testing.assert_allclose(sole_l, result.report.sole_position_m[k, 0], atol=1e-9)
        np.testing.assert_allclose(sk.points_m[frame, knee], expected["LKneePitch"], atol=1e-9)
        for view, (h, v) in VIEWS.items():
            xs, ys = (np.asarray(a) for a in anim.artists[view, "links"].get_data())
            drawn_pts = np.column_stack([xs, ys])
            for name, point in expected.items():
                gap = np.nanmin(np.linalg.norm(drawn_pts - point[[h, v]], axis=1))
                assert gap < 1e-9, (view, name)
            com = np.ravel(anim.artists[view, "com"].get_data())
            np.testing.assert_allclose(com, result.report.com_m[k, [h, v]], atol=1e-12)
            for i, foot in enumerate(("left", "right")):
                sole = np.ravel(anim.artists[view, f"sole_{foot}"].get_data())
                np.testing.assert_allclose(sole, result.report.sole_position_m[k, i, [h, v]])


def test_forces_and_cones_are_the_reports(default_run, drawn) -> None:
    result, _ = default_run
    report = result.report
    _, sk, anim = drawn
    cmap = colormaps[UTILISATION_CMAP]
    seen_single = False
    for frame in range(sk.samples.size):
        k = int(sk.samples[frame])
        anim.update(frame)
        for i, foot in enumerate(("left", "right")):
            line = anim.artists["side", f"force_{foot}"]
            cone = anim.artists["side", f"cone_{foot}"]
            loaded = bool(report.contacts[k, i])
            assert line.get_visible() == cone.get_visible() == loaded
            if not loaded:
                seen_single = True
                continue
            xs, zs = (np.asarray(a) for a in line.get_data())
            base = report.sole_position_m if report.cop_m is None else report.cop_m
            np.testing.assert_allclose([xs[0], zs[0]], base[k, i, [0, 2]], atol=1e-12)
            drawn_force = np.array([xs[1] - xs[0], zs[1] - zs[0]]) / anim.force_scale
            np.testing.assert_allclose(drawn_force, report.force_n[k, i, [0, 2]], atol=1e-9)
            colour = cmap(float(report.utilisation[k, i]))
            np.testing.assert_allclose(cone.get_facecolor()[:3], colour[:3], atol=1e-6)
            # The cone's half-angle is arctan(mu) about the (level) normal.
            apex, a, b = cone.get_xy()[:3]
            half = np.arctan2(abs(a[0] - apex[0]), a[1] - apex[1])
            assert half == pytest.approx(np.arctan(report.mu[k, i]), abs=1e-9)
            assert (b[0] - apex[0]) == pytest.approx(-(a[0] - apex[0]))
    assert seen_single  # the walk has single support: the lifted foot shows no force


def test_animation_file_has_one_frame_per_sample_and_the_cli_guards(default_run) -> None:
    result, out = default_run
    # run(animate=True) (the CLI's run --animate) wrote walk.gif: real time at 12.5 frames/s
    assert result.outputs["walk.gif"] == out / "walk.gif" and "animate" in result.timings_s
    with Image.open(out / "walk.gif") as im:
        assert im.n_frames == frame_samples(result.trajectory.times_s, 12.5, 150).size == 49
    assert main(["run", "-o", str(out), "--animate", "--quiet"]) == 2  # walk.gif exists
    gif = out / "short.gif"
    animate_walk(result.trajectory, result.report, result.plan, gif, max_frames=6)
    with Image.open(gif) as im:
        assert im.n_frames == 6
        assert im.info["duration"] == pytest.approx(1000 * 3.8 / 5, abs=10)  # real time
    # A second frame differs from the first: the robot moves.
    anim_frames = []
    with Image.open(gif) as im:
        for k in (0, 3):
            im.seek(k)
            anim_frames.append(np.asarray(im.convert("RGB"), dtype=int))
    assert np.abs(anim_frames[0] - anim_frames[1]).sum() > 0
    assert main(["animate", str(out), "-o", str(gif), "--max-frames", "3"]) == 2  # exists
    assert main(["animate", str(out), "-o", str(out / "walk.avi"), "--max-frames", "3"]) == 2
    assert main(["animate", str(out), "--max-frames", "3", "--fps", "5", "--force"]) == 0
    with Image.open(out / "walk.gif") as im:
        assert im.n_frames == 3


def test_with_the_wrench_model_forces_start_at_each_soles_centre_of_pressure(
    default_run, drawn
) -> None:
    from slipplan.verification.surface import Surface
    from slipplan.verification.verify import verify

    result, _ = default_run
    _, sk, _ = drawn
    problem = result.problem
    report = verify(
        result.trajectory,
        Surface(problem.terrain, problem.friction),
        anchor_xy_m=verification_anchor_m(result.plan, result.trajectory.contacts)[:2],
        model="wrench",
    )
    anim = WalkAnimation(sk, report, terrain=problem.terrain)
    moved = 0.0
    for frame in range(sk.samples.size):
        k = int(sk.samples[frame])
        anim.update(frame)
        for i, foot in enumerate(("left", "right")):
            if not report.contacts[k, i]:
                continue
            xs, ys = (np.asarray(a) for a in anim.artists["top", f"force_{foot}"].get_data())
            np.testing.assert_allclose([xs[0], ys[0]], report.cop_m[k, i, :2], atol=1e-12)
            moved = max(
                moved, float(np.linalg.norm(report.cop_m[k, i] - sk.sole_position_m[frame, i]))
            )
    assert moved > 0.005  # the CoP is not the sole point: it moves over the 160 x 88 mm sole
