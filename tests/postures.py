"""Standing NAO joint trajectories for the verification and simulation tests: one posture of
:func:`slipplan.robots.nao.posture.stance_posture` held still for a few samples."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any

import numpy as np

from slipplan.motion.trajectory import JointTrajectory
from slipplan.robots import NaoModel, load_nao
from slipplan.robots.nao.posture import stance_posture


@cache
def nao() -> NaoModel:
    """The packaged NAO model, loaded once for the whole test session."""
    return load_nao()


def standing(
    left: Any,
    right: Any,
    com: Any,
    n: int = 4,
    rate_hz: float = 100.0,
    contacts: Any = True,
    overrides: Mapping[str, float] | None = None,
    **posture: Any,
) -> JointTrajectory:
    """``n`` samples at ``rate_hz`` (Hz) of NAO standing with its soles at ``left`` and
    ``right`` and its COM at ``com`` (world, m).

    Args:
        contacts: True (both soles in contact throughout) or the (n, 2) contact flags.
        overrides: Joint angles (rad) that replace the posture's (a posture that does not
            stand, for the placement checks).
        posture: Further keywords of :func:`~slipplan.robots.nao.posture.stance_posture`.
    """
    found = stance_posture(
        np.asarray(left, dtype=float),
        np.asarray(right, dtype=float),
        np.asarray(com, dtype=float),
        nao=nao(),
        **posture,
    )
    joints = dict(found.joints_rad) | dict(overrides or {})
    names = tuple(joints)
    positions = np.tile([joints[name] for name in names], (n, 1))
    flags = np.ones((n, 2), dtype=bool) if contacts is True else contacts
    return JointTrajectory(np.arange(n) / rate_hz, names, positions, contacts=flags)
