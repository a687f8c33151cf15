"""Robot models shipped as package data, and a small pinocchio wrapper around them.

The NAO H25 V5.0 URDF lives in ``slipplan/robots/nao/nao.urdf`` (generated from the documented
parameters in :mod:`slipplan.robots.nao.params`). :func:`nao_urdf_path` finds it through
:mod:`importlib.resources`, so it works from a source tree and from an installed wheel.
pinocchio is imported inside the functions only.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib.resources
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from slipplan.errors import ParameterError
from slipplan.robots.nao.params import NAOQI_JOINT_NAMES

__all__ = ["NaoModel", "load_nao", "nao_urdf_path"]

_EXTRACTED = contextlib.ExitStack()
atexit.register(_EXTRACTED.close)


@cache
def nao_urdf_path() -> Path:
    """Path of the packaged NAO H25 V5.0 URDF (extracted to a temporary file if zipped)."""
    resource = importlib.resources.files("slipplan.robots.nao").joinpath("nao.urdf")
    if isinstance(resource, Path):
        return resource
    return Path(_EXTRACTED.enter_context(importlib.resources.as_file(resource)))


@dataclass(frozen=True)
class NaoModel:
    """The NAO model with a free-flyer base, as a pinocchio model and data.

    Configuration vectors ``q`` follow pinocchio: ``q[:3]`` the torso position in the world (m),
    ``q[3:7]`` its orientation quaternion (x, y, z, w), then one angle per joint (rad) in
    pinocchio's order (see :attr:`joint_names`; use :meth:`configuration` to build ``q`` from
    NAOqi-named angles).

    Attributes:
        model: ``pinocchio.Model``.
        data: ``pinocchio.Data`` (mutable scratch space; one per thread).
        joint_names: Actuated joint names in pinocchio's order (NAOqi names).
        mass_kg: Total mass (kg).
    """

    model: Any
    data: Any
    joint_names: tuple[str, ...]
    mass_kg: float

    def q_index(self, name: str) -> int:
        """Index of joint ``name`` in the configuration vector."""
        if name not in self.joint_names:
            raise ParameterError("joint name", name, f"one of {', '.join(NAOQI_JOINT_NAMES)}")
        return int(self.model.joints[self.model.getJointId(name)].idx_q)

    def frame_id(self, name: str) -> int:
        """Index of frame ``name`` (e.g. ``"l_sole"``, ``"torso"``)."""
        if not self.model.existFrame(name):
            raise ParameterError("frame name", name, "a frame of the NAO model (e.g. 'l_sole')")
        return int(self.model.getFrameId(name))

    def neutral(self) -> np.ndarray:
        """Zero joint angles, torso at the origin, identity orientation."""
        import pinocchio as pin

        return np.asarray(pin.neutral(self.model), dtype=float)

    def configuration(
        self,
        joints_rad: dict[str, float] | None = None,
        base_position_m: ArrayLike = (0.0, 0.0, 0.0),
        base_quaternion_xyzw: ArrayLike = (0.0, 0.0, 0.0, 1.0),
    ) -> np.ndarray:
        """Configuration vector from NAOqi-named joint angles (rad) and a torso pose."""
        q = self.neutral()
        q[:3] = np.asarray(base_position_m, dtype=float)
        quat = np.asarray(base_quaternion_xyzw, dtype=float)
        q[3:7] = quat / np.linalg.norm(quat)
        for name, value in (joints_rad or {}).items():
            q[self.q_index(name)] = float(value)
        return q

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) position limits of :attr:`joint_names` (rad; hands: fraction)."""
        lower = np.array([self.model.lowerPositionLimit[self.q_index(n)] for n in self.joint_names])
        upper = np.array([self.model.upperPositionLimit[self.q_index(n)] for n in self.joint_names])
        return lower, upper


def load_nao(urdf_path: str | Path | None = None) -> NaoModel:
    """Load the NAO model with pinocchio (free-flyer base at the torso).

    Args:
        urdf_path: URDF to load; defaults to the packaged model (:func:`nao_urdf_path`).
    """
    import pinocchio as pin

    path = Path(urdf_path) if urdf_path is not None else nao_urdf_path()
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    names = tuple(str(n) for n in model.names[2:])
    return NaoModel(
        model=model,
        data=model.createData(),
        joint_names=names,
        mass_kg=float(pin.computeTotalMass(model)),
    )
