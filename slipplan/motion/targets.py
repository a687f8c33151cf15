"""Whole-body gait targets: COM, sole poses and trunk orientation sampled in time.

:class:`GaitTargets` is what the inverse kinematics (:mod:`slipplan.motion.ik`) tracks. It is built
from a COM trajectory and a sequence of footholds by :func:`targets_from_footholds`, which adds
swing-foot trajectories between the footholds of each foot:

* lift-off and touch-down are vertical (the sole moves along z only, above its foothold), so
  the sole never slides over the surface it leaves or reaches;
* between them the sole travels along the straight line from one foothold to the next, raised
  by the least smooth profile that keeps the whole sole rectangle (``footprint_m``, default
  NAO's 160 x 88 mm sole, 100 mm ahead of and 60 mm behind the sole frame), carried along the
  path with the sole's orientation, at least ``clearance_m`` above the terrain
  (:func:`slipplan.motion.swing.swing_raise_m`);
* with a ``robot``, each swing's timing keeps the swinging ankle within the leg's reach from
  the hip (:func:`slipplan.motion.swing_timing.choose_timing`), the hip where NAO's whole body
  puts it (:mod:`slipplan.motion.body_hips`);
* with a ``landing`` tilt (:class:`slipplan.motion.swing.LandingTilt`), each swinging sole's
  reference is rotated toe- and outer-edge-up before its touch-down and back at the start of
  the stance (off by default);
* every phase is a quintic blend with zero velocity and acceleration at its ends, so positions,
  velocities and accelerations are continuous;
* on the ground the sole frame is the foothold: origin at its position, z axis along the
  surface normal, x axis along the heading ``yaw_rad`` projected onto the surface.

World frame: x forward, y left, z up (m). Contacts are ``[left, right]`` booleans.
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import DataFileError, ParameterError
from slipplan.geometry import SIDES
from slipplan.model.robot import RobotParams
from slipplan.motion.swing import (
    NAO_FOOTPRINT_M,
    LandingTilt,
    exp_so3,
    footprint_points,
    log_so3,
    natural_cubic,
    rpy_to_matrix,
    side_spans,
    sole_track,
)
from slipplan.motion.swing_timing import LegReach
from slipplan.planner.result import Plan
from slipplan.terrain import Terrain

_ORTHO_TOL = 1e-6
#: How the swing timing may place the hips (see :func:`targets_from_footholds`).
HIP_MODELS = ("body", "offset")
#: Most re-timings of the swings on the whole body's hips (each one body-hip solve and one
#: timing of every swing); the timing settles after one or two on the shipped walks.
BODY_HIP_TIMING_PASSES = 3


class FootholdLike(Protocol):
    """Anything with the fields of the planner's ``Foothold`` (duck-typed, read-only)."""

    @property
    def side(self) -> str: ...
    @property
    def position_m(self) -> ArrayLike: ...
    @property
    def normal(self) -> ArrayLike: ...
    @property
    def t_start_s(self) -> float: ...
    @property
    def t_end_s(self) -> float: ...


@dataclass(frozen=True)
class ContactSpan:
    """A sole resting on the ground at one place over a time span.

    Attributes:
        side: ``"left"`` or ``"right"``.
        position_m: Sole-frame origin on the terrain (3,), m.
        normal: Unit surface normal there (3,).
        t_start_s: Touch-down time (s).
        t_end_s: Lift-off time (s).
    """

    side: str
    position_m: tuple[float, float, float]
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    t_start_s: float = 0.0
    t_end_s: float = 0.0


@dataclass(frozen=True, eq=False)
class GaitTargets:
    """Targets for whole-body IK, sampled at ``times_s`` (arrays are read-only copies).

    Attributes:
        times_s: Strictly increasing sample times (T,), s.
        com_m: Whole-body centre of mass (T, 3), m, world frame.
        left_sole: World pose of the left sole frame (T, 4, 4), homogeneous, m.
        right_sole: World pose of the right sole frame (T, 4, 4).
        trunk_rpy_rad: Trunk (torso) roll, pitch, yaw (T, 3), rad (R = Rz(yaw) Ry(pitch) Rx(roll)).
        contacts: Whether each sole is on the ground (T, 2) bool, ``[left, right]``.
    """

    times_s: NDArray
    com_m: NDArray
    left_sole: NDArray
    right_sole: NDArray
    trunk_rpy_rad: NDArray
    contacts: NDArray

    def __post_init__(self) -> None:
        times = as_float_array("times_s", self.times_s)
        if times.ndim != 1 or times.size == 0:
            raise ParameterError("times_s", f"<array shape {times.shape}>", "a non-empty 1-D array")
        if np.any(np.diff(times) <= 0.0):
            bad = int(np.argmax(np.diff(times) <= 0.0)) + 1
            raise ParameterError("times_s", float(times[bad]), "strictly increasing times (s)")
        n = times.size
        fields = {"times_s": times}
        for name, shape in (("com_m", (n, 3)), ("trunk_rpy_rad", (n, 3))):
            fields[name] = _exact(name, getattr(self, name), shape)
        for name in ("left_sole", "right_sole"):
            fields[name] = _check_poses(name, _exact(name, getattr(self, name), (n, 4, 4)))
        contacts = np.asarray(self.contacts)
        if contacts.shape != (n, 2) or not np.all(np.isin(contacts, (0, 1))):
            raise ParameterError(
                "contacts", f"<array shape {contacts.shape}>", f"a ({n}, 2) array of booleans"
            )
        fields["contacts"] = contacts.astype(bool)
        for name, value in fields.items():
            value = np.array(value)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return int(self.times_s.size)

    def sole(self, side: str) -> NDArray:
        """Sole poses (T, 4, 4) of ``side`` ("left" or "right")."""
        if side not in SIDES:
            raise ParameterError("side", side, "'left' or 'right'")
        return self.left_sole if side == "left" else self.right_sole

    def trunk_rotation(self) -> NDArray:
        """Trunk rotation matrices (T, 3, 3) from :attr:`trunk_rpy_rad`."""
        return rpy_to_matrix(self.trunk_rpy_rad)

    def resample(self, rate_hz: float) -> GaitTargets:
        """The same targets sampled at ``rate_hz`` over the same time span.

        Positions and roll/pitch/yaw are interpolated linearly, rotations of the soles by the
        geodesic between neighbouring samples; a contact holds from its sample onwards.
        """
        rate = check_scalar("rate_hz", rate_hz, 0.0, None, low_inclusive=False, unit="Hz")
        times = sample_times(float(self.times_s[0]), float(self.times_s[-1]), rate)
        idx = np.clip(np.searchsorted(self.times_s, times, side="right") - 1, 0, len(self) - 1)
        nxt = np.minimum(idx + 1, len(self) - 1)
        span = self.times_s[nxt] - self.times_s[idx]
        w = np.where(span > 0, (times - self.times_s[idx]) / np.where(span > 0, span, 1.0), 0.0)

        def lin(a: NDArray) -> NDArray:
            shape = (-1,) + (1,) * (a.ndim - 1)
            return a[idx] + (a[nxt] - a[idx]) * w.reshape(shape)

        soles = []
        for poses in (self.left_sole, self.right_sole):
            out = lin(poses)
            rel = np.einsum("tji,tjk->tik", poses[idx, :3, :3], poses[nxt, :3, :3])
            out[:, :3, :3] = poses[idx, :3, :3] @ exp_so3(log_so3(rel) * w[:, None])
            out[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
            soles.append(out)
        return GaitTargets(
            times,
            lin(self.com_m),
            soles[0],
            soles[1],
            lin(self.trunk_rpy_rad),
            self.contacts[idx],
        )

    def to_npz(self, path: str | Path, *, force: bool = False) -> Path:
        """Write the targets to a ``.npz`` file (no pickles); refuses to overwrite without force."""
        from slipplan._io import write_file

        def write(tmp: Path) -> None:
            with tmp.open("wb") as stream:
                np.savez(stream, **{name: getattr(self, name) for name in _FIELDS})

        return write_file(path, write, force=force)

    @classmethod
    def from_npz(cls, path: str | Path) -> GaitTargets:
        """Read targets written by :meth:`to_npz`.

        Raises:
            DataFileError: Unreadable file, a missing array, or arrays of the wrong shape.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                arrays = {name: np.array(data[name]) for name in _FIELDS}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise DataFileError(str(path), f"not a slipplan targets file ({exc})") from exc
        try:
            return cls(**arrays)
        except ParameterError as exc:
            raise DataFileError(str(path), str(exc)) from exc


_FIELDS = ("times_s", "com_m", "left_sole", "right_sole", "trunk_rpy_rad", "contacts")


def targets_from_footholds(
    times_s: ArrayLike,
    com_m: ArrayLike,
    footholds: Sequence[FootholdLike],
    *,
    rate_hz: float = 100.0,
    terrain: Terrain | None = None,
    clearance_m: float = 0.02,
    footprint_m: ArrayLike | None = None,
    vertical_fraction: float = 0.25,
    yaw_rad: float = 0.0,
    trunk_rpy_rad: ArrayLike | None = None,
    robot: RobotParams | None = None,
    landing: LandingTilt | None = None,
    hips: str = "body",
) -> GaitTargets:
    """Targets sampled at ``rate_hz`` from a COM trajectory and footholds.

    Args:
        times_s: Times of the COM samples (N,), s, strictly increasing.
        com_m: COM positions (N, 3), m; interpolated by a natural cubic spline (C2).
        footholds: Objects with ``side``, ``position_m`` (3,), ``normal`` (3,), ``t_start_s``
            and ``t_end_s`` (s), e.g. the planner's ``Foothold`` or :class:`ContactSpan`. Each
            side's footholds must not overlap in time and must cover the first and last times.
        rate_hz: Output sampling rate (Hz).
        terrain: Object with a vectorised ``height(x_m, y_m)`` (m), e.g. a
            :class:`slipplan.terrain.Terrain`; ``None`` means flat ground at z = 0.
        clearance_m: Minimum height of the swinging footprint above the terrain (m).
        footprint_m: The left sole's outline ``(x_min, x_max, y_min, y_max)`` in its sole
            frame (m), checked for clearance along each swing; the right sole's is its mirror
            image (y negated). Default: NAO's sole box,
            :data:`slipplan.motion.swing.NAO_FOOTPRINT_M`.
        vertical_fraction: Share of each swing spent lifting off, and again touching down, in
            (0, 0.5).
        yaw_rad: Heading of the soles (rad), projected onto each surface.
        trunk_rpy_rad: Constant trunk roll, pitch, yaw (3,), rad; default ``(0, 0, yaw_rad)``.
        robot: A :class:`slipplan.model.robot.RobotParams` whose point mass is ``com_m`` (hip
            offsets, ankle height, leg range), e.g. :meth:`~slipplan.model.robot.RobotParams.nao`:
            each swing then keeps its ankle within the leg's reach from its hip (the longest
            leg plus :data:`~slipplan.motion.swing_timing.SWING_REACH_SLACK_M`, and NAO's joint
            position and velocity limits), taking an earlier lift-off, a later touch-down
            and a travel that follows the hip where the symmetric timing of
            ``vertical_fraction`` would not (:func:`slipplan.motion.swing_timing.choose_timing`).
            ``None``: the symmetric timing.
        landing: A :class:`slipplan.motion.swing.LandingTilt` tilting each swinging sole's
            reference before its touch-down and back over the start of the stance; ``None``
            (default): the sole stays parallel to its foothold (measured in the replay: the
            README's ``slipplan simulate`` section, "Landing").
        hips: Where the swing timing (with a ``robot``) puts each leg's hip: ``"body"``
            (default), where NAO's whole body puts it for the COM and both soles
            (:func:`slipplan.motion.body_hips.body_hips_m`, on the targets of a first pass,
            re-timed until the timing settles, at most :data:`BODY_HIP_TIMING_PASSES` times);
            ``"offset"``, the COM plus the robot's constant hip offset (the planner's hips).

    Raises:
        ParameterError: Bad shapes or values, overlapping footholds, a foot with no foothold at
            the start or end, or a foot asked to jump between footholds in zero time.
    """
    times_in = as_float_array("times_s", times_s)
    if times_in.ndim != 1 or times_in.size < 2 or np.any(np.diff(times_in) <= 0):
        raise ParameterError(
            "times_s", f"<array shape {times_in.shape}>", "2+ increasing times (s)"
        )
    com_in = _exact("com_m", com_m, (times_in.size, 3))
    rate = check_scalar("rate_hz", rate_hz, 0.0, None, low_inclusive=False, unit="Hz")
    clearance = check_scalar("clearance_m", clearance_m, 0.0, None, unit="m")
    box = NAO_FOOTPRINT_M if footprint_m is None else footprint_m
    points = {"left": footprint_points(box)}
    points["right"] = points["left"] * (1.0, -1.0, 1.0)
    frac = check_scalar(
        "vertical_fraction", vertical_fraction, 0.0, 0.5, low_inclusive=False, high_inclusive=False
    )
    yaw = check_scalar("yaw_rad", yaw_rad, unit="rad")
    trunk = (0.0, 0.0, yaw) if trunk_rpy_rad is None else trunk_rpy_rad
    trunk = as_float_array("trunk_rpy_rad", trunk, shape=(3,)).reshape(3)

    def height(x: NDArray, y: NDArray) -> NDArray:
        if terrain is None:
            return np.zeros(np.broadcast(x, y).shape)
        return np.asarray(terrain.height(x, y), dtype=float)

    if hips not in HIP_MODELS:
        raise ParameterError("hips", hips, " or ".join(repr(h) for h in HIP_MODELS))
    times = sample_times(float(times_in[0]), float(times_in[-1]), rate)
    com = natural_cubic(times_in, com_in, times)
    rpy = np.broadcast_to(trunk, (times.size, 3))
    spans = [side_spans(footholds, side, yaw) for side in SIDES]

    def track(reaches: Sequence[LegReach | None]) -> tuple[list[NDArray], list[NDArray]]:
        tracks = [
            sole_track(spans[s], side, times, height, clearance, points[side], frac, reach, landing)
            for s, (side, reach) in enumerate(zip(SIDES, reaches, strict=True))
        ]
        return [t[0] for t in tracks], [t[1] for t in tracks]

    rotation = rpy_to_matrix(trunk)
    reaches: list[LegReach | None] = [None, None]
    if robot is not None:
        offsets = np.einsum("ij,sj->si", rotation, robot.hip_offsets())
        reaches = [
            LegReach.of(robot, com + offsets[s], side, times) for s, side in enumerate(SIDES)
        ]
    poses, contacts = track(reaches)
    for _ in range(BODY_HIP_TIMING_PASSES if robot is not None and hips == "body" else 0):
        from slipplan.motion.body_hips import body_reaches

        again, _ = track(body_reaches(robot, com, poses, contacts, rotation, times))
        settled = all(np.array_equal(a, b) for a, b in zip(again, poses, strict=True))
        poses = again
        if settled:
            break
    return GaitTargets(times, com, poses[0], poses[1], rpy, np.stack(contacts, axis=1))


def targets_from_plan(
    plan: Plan,
    *,
    rate_hz: float = 100.0,
    terrain: Terrain | None = None,
    clearance_m: float = 0.02,
    com_offset_m: ArrayLike = (0.0, 0.0, 0.0),
    **options: Any,
) -> GaitTargets:
    """Targets from a :class:`slipplan.planner.result.Plan` (or any object with ``times_s``,
    ``com_m`` and ``footholds``; a ``sample(t_s)`` method, if present, gives the exact COM).

    The terrain defaults to the plan's problem's terrain when it is known, else flat ground.
    Plans made with NAO's geometry (:meth:`slipplan.model.robot.RobotParams.nao`) plan the
    whole-body COM the IK tracks, so they need no offset (the default). ``com_offset_m`` (3,),
    m, is added to the plan's COM for plans whose point mass is not the whole-body COM: e.g. a
    plan made with the paper's model (:meth:`~slipplan.model.robot.RobotParams.paper`, point mass at
    the hips, legs to the soles), or a plan file written by another tool, tracked by NAO. Other
    keyword options go to :func:`targets_from_footholds`; its ``robot`` (the swing legs' reach)
    defaults to the plan's problem's robot when that has a real leg geometry (hip offsets or an
    ankle height, e.g. NAO's) and no ``com_offset_m`` is added, else none.
    """
    rate = check_scalar("rate_hz", rate_hz, 0.0, None, low_inclusive=False, unit="Hz")
    times_in = as_float_array("plan.times_s", plan.times_s)
    times, com = times_in, plan.com_m
    if callable(getattr(plan, "sample", None)):
        times = sample_times(float(times_in[0]), float(times_in[-1]), rate)
        com = plan.sample(times).com_m
    com = np.asarray(com, dtype=float) + as_float_array("com_offset_m", com_offset_m, shape=(3,))
    problem = getattr(plan, "problem", None)
    if terrain is None:
        terrain = getattr(problem, "terrain", None)
    if "robot" not in options:
        robot = getattr(problem, "robot", None)
        offset = np.any(as_float_array("com_offset_m", com_offset_m) != 0.0)
        legs = robot is not None and not getattr(robot, "point_legs", True)
        options["robot"] = robot if legs and not offset else None
    return targets_from_footholds(
        times,
        com,
        plan.footholds,
        rate_hz=rate,
        terrain=terrain,
        clearance_m=clearance_m,
        **options,
    )


# --- internals -------------------------------------------------------------------------------


def _exact(name: str, value: Any, shape: tuple[int, ...]) -> NDArray:
    arr = as_float_array(name, value)
    if arr.shape != shape:
        raise ParameterError(name, f"<array shape {arr.shape}>", f"an array of shape {shape}")
    return arr


def _check_poses(name: str, poses: NDArray) -> NDArray:
    rot = poses[:, :3, :3]
    gram = np.einsum("tji,tjk->tik", rot, rot) - np.eye(3)
    bad = (np.abs(gram).max(axis=(1, 2)) > _ORTHO_TOL) | (np.linalg.det(rot) <= 0)
    bad |= np.abs(poses[:, 3, :] - (0.0, 0.0, 0.0, 1.0)).max(axis=1) > 0
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ParameterError(
            f"{name}[{k}]", "<4x4 matrix>", "a rigid transform (rotation, last row 0 0 0 1)"
        )
    return poses


def sample_times(t0: float, t1: float, rate_hz: float) -> NDArray:
    """Sample times (s) from ``t0`` every ``1 / rate_hz`` up to ``t1`` (included when on the
    grid)."""
    count = int(np.floor((t1 - t0) * rate_hz + 1e-6)) + 1
    return t0 + np.arange(count) / rate_hz
