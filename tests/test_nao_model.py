"""The packaged NAO H25 V5.0 model: generator, reference cross-check, limits, loaders, legs."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from slipplan.model.robot import RobotParams
from slipplan.robots import load_nao, nao_urdf_path
from slipplan.robots.nao import params
from slipplan.robots.nao.generate import generate_urdf
from slipplan.robots.nao.legs import (
    IK_MARGIN_M,
    NOMINAL_COM_HEIGHT_M,
    NOMINAL_HIP_OFFSET_M,
    NOMINAL_LEG_FRACTION,
    leg_length_m,
    leg_length_range_m,
    nominal_hip_offset_m,
)

REPO = Path(__file__).resolve().parents[1]

# Documented differences from the ROS reference (see slipplan/robots/nao/params.py): sole
# 45.19 mm below the ankle instead of 45.11 mm, right HandOffsetZ 12.31 mm instead of 12.13 mm.
SOLE_SHIFT_M = np.array([0.0, 0.0, -(45.19 - 45.11) / 1000.0])
RIGHT_HAND_SHIFT_M = np.array([0.0, 0.0, -(12.31 - 12.13) / 1000.0])
#: frame -> (frame whose orientation expresses the shift, shift in that frame)
SHIFTED = {
    "l_sole": ("l_ankle", SOLE_SHIFT_M),
    "r_sole": ("r_ankle", SOLE_SHIFT_M),
    "RHand": ("r_wrist", RIGHT_HAND_SHIFT_M),
    "r_gripper": ("r_wrist", RIGHT_HAND_SHIFT_M),
}


def _reference(path: Path):
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    return model, model.createData()


def _same_joints(nao, ref_model, q: np.ndarray) -> np.ndarray:
    """Reference configuration with the base and every shared joint of ``q`` (fingers at 0)."""
    q_ref = pin.neutral(ref_model)
    q_ref[:7] = q[:7]
    for name in nao.joint_names:
        q_ref[ref_model.joints[ref_model.getJointId(name)].idx_q] = q[nao.q_index(name)]
    return q_ref


def test_committed_urdf_is_the_generators_output() -> None:
    assert nao_urdf_path().read_text(encoding="utf-8") == generate_urdf()


def test_forward_kinematics_matches_reference_at_random_configurations(reference_urdf) -> None:
    nao = load_nao()
    ref_model, ref_data = _reference(reference_urdf)
    common = [(f.name, f.type) for f in nao.model.frames if ref_model.existFrame(f.name, f.type)]
    assert len(common) >= 50  # every link and joint frame of head, arms and legs
    rng = np.random.default_rng(7)
    for _ in range(25):
        q = pin.randomConfiguration(nao.model)
        q[:3] = rng.uniform(-1.0, 1.0, 3)
        q_ref = _same_joints(nao, ref_model, q)
        pin.framesForwardKinematics(nao.model, nao.data, q)
        pin.framesForwardKinematics(ref_model, ref_data, q_ref)
        for name, kind in common:
            ours = nao.data.oMf[nao.model.getFrameId(name, kind)]
            theirs = ref_data.oMf[ref_model.getFrameId(name, kind)]
            expected = theirs.translation
            if name in SHIFTED:
                parent, shift = SHIFTED[name]
                expected = expected + ref_data.oMf[ref_model.getFrameId(parent)].rotation @ shift
            np.testing.assert_allclose(ours.translation, expected, atol=1e-9, err_msg=name)
            np.testing.assert_allclose(ours.rotation, theirs.rotation, atol=1e-9, err_msg=name)
        # Whole-body COM: the reference's 2 mg finger/sensor placeholders move it < 1e-6 m.
        com = pin.centerOfMass(nao.model, nao.data, q)
        com_ref = pin.centerOfMass(ref_model, ref_data, q_ref)
        np.testing.assert_allclose(com, com_ref, atol=2e-6)


def test_total_mass_matches_reference(reference_urdf) -> None:
    ref_model, _ = _reference(reference_urdf)
    masses = [float(m.get("value")) for m in ET.parse(reference_urdf).getroot().iter("mass")]
    assert pin.computeTotalMass(ref_model) == pytest.approx(sum(masses), abs=1e-9)
    # The reference adds 2 mg placeholder masses on finger and sensor frames, which we omit.
    body = sum(m for m in masses if m > 1e-4)
    assert load_nao().mass_kg == pytest.approx(body, abs=1e-9)
    assert abs(load_nao().mass_kg - pin.computeTotalMass(ref_model)) < 1e-4


def test_limits_present_sane_and_match_reference(reference_urdf) -> None:
    nao = load_nao()
    ref_model, _ = _reference(reference_urdf)
    assert set(nao.joint_names) == set(params.NAOQI_JOINT_NAMES)
    assert len(nao.joint_names) == 26
    lower, upper = nao.joint_limits()
    for name, lo, hi in zip(nao.joint_names, lower, upper, strict=True):
        i = nao.q_index(name)
        v = nao.model.velocityLimit[i - 1]
        e = nao.model.effortLimit[i - 1]
        assert lo < hi and v > 0.0 and e > 0.0, name
        assert -math.pi < lo and hi < math.pi, name
        j = ref_model.joints[ref_model.getJointId(name)]
        ref_lo = ref_model.lowerPositionLimit[j.idx_q]
        ref_hi = ref_model.upperPositionLimit[j.idx_q]
        tol = 0.012 if name == "RKneePitch" else 2e-4  # documented right-knee range differs
        assert lo == pytest.approx(ref_lo, abs=tol), name
        assert hi == pytest.approx(ref_hi, abs=tol), name
        assert v == pytest.approx(ref_model.velocityLimit[j.idx_v], rel=1e-9), name
        assert e == pytest.approx(ref_model.effortLimit[j.idx_v], rel=1e-9), name
    # Standing straight (all zeros) is inside every leg and head joint's range.
    for name in (*params.LEFT_LEG, *params.RIGHT_LEG, "HeadYaw", "HeadPitch"):
        k = nao.joint_names.index(name)
        assert lower[k] < 0.0 < upper[k], name


def test_hip_yaw_pitch_axes_are_45_degrees_in_the_y_z_plane() -> None:
    nao = load_nao()
    q = nao.neutral()
    pin.forwardKinematics(nao.model, nao.data, q)
    for name, sign in (("LHipYawPitch", -1.0), ("RHipYawPitch", 1.0)):
        joint_id = nao.model.getJointId(name)
        axis = nao.model.joints[joint_id].extract().axis
        np.testing.assert_allclose(axis, [0.0, math.sqrt(0.5), sign * math.sqrt(0.5)], atol=1e-12)


def test_soles_are_foot_height_below_the_ankles_and_carry_the_collision_box() -> None:
    nao = load_nao()
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(nao.model)
    q[:3] = rng.normal(size=3)
    pin.framesForwardKinematics(nao.model, nao.data, q)
    for side in ("l", "r"):
        ankle = nao.data.oMf[nao.frame_id(f"{side}_ankle")]
        sole = nao.data.oMf[nao.frame_id(f"{side}_sole")]
        offset = ankle.rotation.T @ (sole.translation - ankle.translation)
        np.testing.assert_allclose(offset, [0.0, 0.0, -0.04519], atol=1e-12)
    root = ET.parse(nao_urdf_path()).getroot()
    for side in ("l", "r"):
        link = root.find(f"link[@name='{side}_sole']")
        box = link.find("collision/geometry/box")
        origin = link.find("collision/origin")
        size = [float(v) for v in box.get("size").split()]
        centre = [float(v) for v in origin.get("xyz").split()]
        assert size[:2] == [0.16, 0.088]
        assert centre[2] - size[2] / 2.0 == pytest.approx(0.0, abs=1e-12)  # bottom on the sole


def test_alias_frames_coincide_in_pinocchio() -> None:
    nao = load_nao()
    q = pin.randomConfiguration(nao.model)
    pin.framesForwardKinematics(nao.model, nao.data, q)
    for alias, frame in (("trunk", "torso"), ("left_foot", "l_sole"), ("right_foot", "r_sole")):
        a = nao.data.oMf[nao.frame_id(alias)]
        b = nao.data.oMf[nao.frame_id(frame)]
        np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=1e-12)


def test_urdf_path_is_package_data_and_has_no_ros_paths() -> None:
    path = nao_urdf_path()
    assert path.is_file()
    assert path.parent == REPO / "slipplan" / "robots" / "nao" or "site-packages" in str(path)
    text = path.read_text(encoding="utf-8")
    assert "package://" not in text and "../shared" not in text


def _build_wheel(out: Path) -> Path:
    """Build the slipplan wheel from a copy of the sources (the repository stays untouched;
    the venv's setuptools first, else an isolated build)."""
    source = out.parent / "source"
    shutil.copytree(
        REPO / "slipplan", source / "slipplan", ignore=shutil.ignore_patterns("__pycache__")
    )
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        if (REPO / name).is_file():
            shutil.copy2(REPO / name, source / name)
    base = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out)]
    errors = []
    for extra in (["--no-build-isolation"], []):
        result = subprocess.run(
            [*base, *extra, str(source)], capture_output=True, text=True, check=False, timeout=300
        )
        if result.returncode == 0:
            return next(out.glob("slipplan-*.whl"))
        errors.append(result.stderr.strip().splitlines()[-1:] or ["?"])
    pytest.skip(f"cannot build a wheel here: {errors}")


def test_installed_wheel_ships_and_loads_the_urdf(tmp_path: Path) -> None:
    wheel = _build_wheel(tmp_path / "wheel")
    with zipfile.ZipFile(wheel) as archive:
        shipped = archive.read("slipplan/robots/nao/nao.urdf").decode("utf-8")
    assert shipped == nao_urdf_path().read_text(encoding="utf-8")
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
         str(wheel)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    probe = (
        "from slipplan.robots import load_nao, nao_urdf_path; "
        "print(nao_urdf_path()); print(load_nao().mass_kg)"
    )
    result = subprocess.run(
        [sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(target)!r}); {probe}"],
        capture_output=True, text=True, check=True, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    path_line, mass_line = result.stdout.split()
    assert Path(path_line).resolve().is_relative_to(target.resolve())
    assert float(mass_line) == pytest.approx(load_nao().mass_kg, abs=1e-12)


def test_placo_loads_the_model_with_its_frames() -> None:
    placo = pytest.importorskip("placo")
    path = str(nao_urdf_path())
    wrapper = placo.RobotWrapper(path)
    humanoid = placo.HumanoidRobot(path)
    nao = load_nao()
    for name in ("trunk", "left_foot", "right_foot", "l_sole", "r_sole", "torso"):
        assert wrapper.model.existFrame(name)
    assert set(humanoid.joint_names()) >= set(params.NAOQI_JOINT_NAMES)
    # Same forward kinematics as our pinocchio model at a random joint configuration.
    rng = np.random.default_rng(11)
    angles = {n: rng.uniform(-0.3, 0.3) for n in params.LEFT_LEG + params.RIGHT_LEG}
    for name, value in angles.items():
        humanoid.set_joint(name, value)
    humanoid.update_kinematics()
    q = nao.configuration(angles)
    pin.framesForwardKinematics(nao.model, nao.data, q)
    trunk = humanoid.get_T_world_frame("trunk")
    for frame in ("left_foot", "right_foot"):
        ours = nao.data.oMf[nao.frame_id(frame)].homogeneous
        theirs = np.linalg.inv(trunk) @ humanoid.get_T_world_frame(frame)
        np.testing.assert_allclose(theirs, ours, atol=1e-9)


# --- leg-length range -------------------------------------------------------------------------


def test_leg_length_closed_form_matches_forward_kinematics_sweep() -> None:
    nao = load_nao()
    rng = np.random.default_rng(5)
    for side, prefix in (("left", "L"), ("right", "R")):
        knee = next(j for j in params.JOINTS if j.name == f"{prefix}KneePitch")
        lengths = []
        for knee_rad in np.linspace(knee.lower_rad, knee.upper_rad, 401):
            # Other leg joints random: they must not change the axis-to-axis distance.
            angles = {
                f"{prefix}HipYawPitch": rng.uniform(-0.5, 0.5),
                f"{prefix}HipRoll": rng.uniform(-0.3, 0.3),
                f"{prefix}HipPitch": rng.uniform(-1.0, 0.4),
                f"{prefix}KneePitch": knee_rad,
                f"{prefix}AnklePitch": rng.uniform(-1.0, 0.8),
                f"{prefix}AnkleRoll": rng.uniform(-0.3, 0.3),
            }
            pin.forwardKinematics(nao.model, nao.data, nao.configuration(angles))
            hip = nao.data.oMi[nao.model.getJointId(f"{prefix}HipPitch")].translation
            ankle = nao.data.oMi[nao.model.getJointId(f"{prefix}AnklePitch")].translation
            length = float(np.linalg.norm(ankle - hip))
            assert length == pytest.approx(leg_length_m(knee_rad), abs=1e-12)
            lengths.append(length)
        low, high = leg_length_range_m(side)
        assert min(lengths) == pytest.approx(low, abs=1e-12)  # sweep ends at the knee limit
        assert max(lengths) == pytest.approx(high, abs=1e-6)  # straight knee on the grid
    both = leg_length_range_m()
    assert both == (
        max(leg_length_range_m("left")[0], leg_length_range_m("right")[0]),
        min(leg_length_range_m("left")[1], leg_length_range_m("right")[1]),
    )


def test_robot_params_nao_uses_the_model() -> None:
    nao = RobotParams.nao()
    low, high = leg_length_range_m()
    assert (nao.leg_min_m, nao.leg_max_m) == (low, high - IK_MARGIN_M)
    assert nao.ankle_height_m == params.link_m("FootHeight")
    paper = RobotParams.paper()
    assert paper.hip_offset_m == (0.0, 0.0, 0.0) and paper.ankle_height_m == 0.0
    assert (paper.leg_min_m, paper.leg_max_m, paper.mass_kg) == (0.055, 0.200, 5.12)
    assert nao.mass_kg == pytest.approx(load_nao().mass_kg, abs=1e-12)
    # Longest leg = straight knee = ThighLength + TibiaLength; the paper's 200 mm is close to it,
    # its 55 mm minimum is far below what NAO's knee allows.
    assert high == pytest.approx(0.1000 + 0.1029, abs=1e-12)
    assert 0.099 < low < 0.100
    assert RobotParams.paper().leg_min_m < low


def test_nominal_hip_offset_constants_match_the_model() -> None:
    """The shipped constants are what the documented procedure computes from the model now."""
    offset, height = nominal_hip_offset_m()
    assert np.allclose(offset, NOMINAL_HIP_OFFSET_M, atol=1e-4)
    assert height == pytest.approx(NOMINAL_COM_HEIGHT_M, abs=1e-4)
    # independent check of the posture: hip y is HipOffsetY (feet under the hips, legs
    # vertical sideways) and hip-to-ankle is the nominal fraction of the straight leg
    assert offset[1] == pytest.approx(params.link_m("HipOffsetY"), abs=1e-6)
    assert RobotParams.nao().hip_offset_m == NOMINAL_HIP_OFFSET_M
    # the nominal COM height follows: hip below the COM + leg + ankle above the sole
    leg = NOMINAL_LEG_FRACTION * leg_length_range_m()[1]
    vertical = math.sqrt(leg**2 - offset[0] ** 2)  # the ankle under the COM, the hip behind
    assert height == pytest.approx(-offset[2] + vertical + params.link_m("FootHeight"), abs=1e-5)
