"""What the verification refuses to judge: checks of a joint trajectory before any physics.

A verdict is only as true as its input. :func:`check_trajectory` refuses, with a
:class:`~slipplan.errors.ParameterError` naming the joint or the times, a trajectory that

* lacks a leg joint (a missing column would be read as 0 rad and make up a posture),
* puts a joint (hands aside) outside its URDF position limits by more than
  :data:`JOINT_LIMIT_TOLERANCE_RAD` (NAO cannot be there; its forward kinematics means nothing),
* has times that are not seconds: a median sample spacing outside
  [:data:`MIN_SAMPLE_DT_S`, :data:`MAX_SAMPLE_DT_S`] s (milliseconds read as seconds make a
  100 Hz walk last minutes and its accelerations vanish).

:func:`sole_tilt_rad` measures how far the soles are from level relative to the trunk, for
the CLI's warning when ``--mu`` (level ground) is used on a trajectory made for a slope.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import ParameterError

if TYPE_CHECKING:
    from slipplan.robots import NaoModel

__all__ = [
    "JOINT_LIMIT_TOLERANCE_RAD",
    "LEG_JOINT_PREFIXES",
    "LEVEL_TOLERANCE_RAD",
    "MAX_SAMPLE_DT_S",
    "MAX_UNBALANCED_SHARE",
    "MIN_SAMPLE_DT_S",
    "check_trajectory",
    "sole_tilt_rad",
]

#: How far (rad) a joint may pass its URDF position limit and still be judged: 0.1 rad
#: (5.7 deg) leaves room for a controller's overshoot and for limits that differ between NAO
#: versions, and refuses what is no NAO posture (a hip roll of 40 rad: wrong units or
#: columns). ``verify(..., joint_limit_tol_rad=None)`` lifts the check for analytic postures
#: beyond NAO's range. The hands (an opening fraction, no effect on the kinematics) are not
#: checked.
JOINT_LIMIT_TOLERANCE_RAD = 0.1

#: Median sample spacing (s) of a trajectory in seconds: from 0.1 ms (10 kHz) to 0.5 s (2 Hz,
#: sparse keyframes of slow postures). A 100 Hz walk written in milliseconds reads as 10.
MIN_SAMPLE_DT_S = 1e-4
MAX_SAMPLE_DT_S = 0.5

#: Largest share of the loaded samples the contact model may fail to balance (residual above
#: ``UNBALANCED_FRACTION`` of the load) for a verdict: beyond it the trajectory does not match
#: the surface or the model (a wrong slope, mu given for a slope, wrong units), and the
#: verification says so instead of "verified".
MAX_UNBALANCED_SHARE = 0.05

#: A stance sole tilted more than this (rad, 3 deg) from the trunk's horizontal is not on
#: level ground: ``--mu`` (level ground) then misjudges it.
LEVEL_TOLERANCE_RAD = math.radians(3.0)

#: Joints whose names start with these are leg joints: the soles and most of the COM depend
#: on them, so none may be missing.
LEG_JOINT_PREFIXES = ("LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle")


def check_trajectory(
    trajectory: Any, nao: NaoModel, joint_limit_tol_rad: float | None = JOINT_LIMIT_TOLERANCE_RAD
) -> None:
    """Refuse a trajectory the verification cannot judge (see the module docstring).

    ``joint_limit_tol_rad`` is how far past its limits a joint may be (``None``: unchecked).

    Raises:
        ParameterError: Not a JointTrajectory, a missing leg joint, a joint outside its
            limits, or times that are not seconds.
    """
    from slipplan.motion.trajectory import JointTrajectory

    if not isinstance(trajectory, JointTrajectory):
        raise ParameterError("trajectory", trajectory, "a slipplan.JointTrajectory")
    names = trajectory.joint_names
    legs = [n for n in nao.joint_names if n.startswith(LEG_JOINT_PREFIXES)]
    missing = [n for n in legs if n not in names]
    if missing:
        raise ParameterError(
            "trajectory joints",
            f"no {', '.join(missing)}",
            f"every leg joint ({', '.join(legs)})",
            hint="a missing joint would be read as 0 rad",
        )
    times = np.asarray(trajectory.times_s, dtype=float)
    if times.size >= 2:
        steps = np.diff(times)
        # every spacing in range puts the median there too (the median only when one is not)
        low, high = float(np.min(steps)), float(np.max(steps))
        inside = low >= MIN_SAMPLE_DT_S and high <= MAX_SAMPLE_DT_S
        dt = float(steps[0]) if inside else float(np.median(steps))
        if not MIN_SAMPLE_DT_S <= dt <= MAX_SAMPLE_DT_S:
            raise ParameterError(
                "times_s",
                f"a median sample spacing of {dt:g} ({1.0 / dt:g} samples per unit)",
                f"seconds: a spacing in [{MIN_SAMPLE_DT_S:g}, {MAX_SAMPLE_DT_S:g}] s "
                f"({1.0 / MAX_SAMPLE_DT_S:g} Hz to {1.0 / MIN_SAMPLE_DT_S:g} Hz)",
                hint="times in milliseconds? resample sparse keyframes to at least 2 Hz",
            )
    if joint_limit_tol_rad is None:
        return
    columns, lower, upper = _limits(nao, names)
    positions = np.asarray(trajectory.positions_rad, dtype=float)
    tol = float(joint_limit_tol_rad)
    # one pass over the checked columns; the first joint (in column order) found outside
    # its limits, at its first sample outside, is the one reported
    checked = positions[:, columns]
    outside = (checked < lower - tol) | (checked > upper + tol)
    bad = np.flatnonzero(np.any(outside, axis=0))
    if bad.size:
        c = int(bad[0])
        j, k = int(columns[c]), int(np.argmax(outside[:, c]))
        raise ParameterError(
            f"joint {names[j]}",
            f"{positions[k, j]:.4g} rad at t = {times[k]:.3f} s",
            f"its URDF limits [{lower[c]:.3f}, {upper[c]:.3f}] rad within {tol:g} rad",
            hint="NAO cannot take that posture",
        )


_LAST_LIMITS: list[tuple[Any, tuple[str, ...], tuple[NDArray, NDArray, NDArray]]] = []


def _limits(nao: NaoModel, names: tuple[str, ...]) -> tuple[NDArray, NDArray, NDArray]:
    """The trajectory's columns whose joints have checked limits (not the hands), and those
    limits (rad); kept for the last model and joint names."""
    if not _LAST_LIMITS or _LAST_LIMITS[0][0] is not nao or _LAST_LIMITS[0][1] != names:
        lower, upper = nao.joint_limits()
        limits = dict(zip(nao.joint_names, zip(lower, upper, strict=True), strict=True))
        columns = [
            j for j, name in enumerate(names) if name in limits and not name.endswith("Hand")
        ]
        low = np.array([limits[names[j]][0] for j in columns], dtype=float)
        high = np.array([limits[names[j]][1] for j in columns], dtype=float)
        _LAST_LIMITS[:] = [(nao, tuple(names), (np.array(columns, dtype=np.intp), low, high))]
    return _LAST_LIMITS[0][2]


def sole_tilt_rad(sole_relative: NDArray, contacts: NDArray | None = None) -> float:
    """How far the stance soles are from the trunk's horizontal (rad): per sample the
    flatter of the soles in contact (both when ``contacts`` is None), median over samples.

    Args:
        sole_relative: Sole poses in the trunk frame (T, 2, 4, 4).
        contacts: Feet in contact (T, 2) or None.
    """
    z = np.asarray(sole_relative)[..., :3, 2]  # sole z axes in the trunk frame (T, 2, 3)
    tilt = np.arccos(np.clip(z[..., 2], -1.0, 1.0))
    if contacts is not None:
        tilt = np.where(np.asarray(contacts, dtype=bool), tilt, np.inf)
    flattest = np.min(tilt, axis=1)
    flattest = flattest[np.isfinite(flattest)]
    return float(np.median(flattest)) if flattest.size else 0.0
