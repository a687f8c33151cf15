"""Algorithm 1 of the paper: stick/slip regions of the hip for two feet on flat ground.

Foot 1 stands at x = 0 and foot 2 at x = D; the hip (= the COM) at (x, h). Each cell of a hip
grid is labelled (steps 1-8 of Algorithm 1):

* :attr:`Region.UNREACHABLE` when the COM is not between the feet (``0 <= x <= D``, step 3)
  or a leg is shorter than ``leg_min_m`` or longer than ``leg_max_m`` (closed range);
* :attr:`Region.STICK` when both feet stick: ``mu * h > |x - x_foot|`` for both feet, which
  is eq. 14 (``cos(alpha) < mu sin(alpha)``) multiplied by the leg length, i.e. eq. 15;
* :attr:`Region.SLIP` otherwise (at least one foot slips; a leg exactly on the cone's edge,
  ``mu * h == |x - x_foot|``, is limiting and counted as slip, as in :mod:`slipplan.model.stance`).

The verdict does not depend on the weight shares of step 4 (eq. 15 holds for any load along
the leg), so it is evaluated in that product form; it is the same float64 expression as
:func:`slipplan.model.stance.check_stance`, and both agree cell for cell.

Grid. The x axis is centred on the middle of the feet, ``x_k = D/2 + (k - N/2) * resolution``,
so it is exactly mirror-symmetric; it spans ``[0, D]`` plus whole cells up to ``x_margin_m``
beyond each foot (the margin cells are unreachable; a margin never shifts the cells inside),
and contains both feet when ``D`` is a multiple of the resolution. A cell within ``1e-9``
resolution of a foot counts as above it. Heights are ``h_j = j * resolution`` from 0 to
``h_max_m`` (default ``leg_max_m``). Labels are stored ``labels[j, k]`` (height, x), int8.

The critical mu of every cell, for many mu at once, is :mod:`slipplan.model.critical_mu`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import check_scalar
from slipplan.model.robot import RobotParams

__all__ = [
    "Region",
    "RegionMap",
    "hip_grid",
    "region_map",
    "region_map_loop",
]

#: A grid point within this fraction of a cell of a foot counts as above it.
_FOOT_SNAP = 1e-9
#: Largest grid one region map may hold (cells), to refuse absurd resolutions early.
_MAX_CELLS = 5e7


class Region(enum.IntEnum):
    """Label of a hip cell in a region map."""

    UNREACHABLE = 0
    STICK = 1
    SLIP = 2


@dataclass(frozen=True)
class RegionMap:
    """Labelled hip grid for one feet distance and one friction coefficient.

    Attributes:
        D_m: Distance between the feet (m).
        mu: Friction coefficient.
        x_m: Hip positions along the feet, foot 1 at 0 and foot 2 at ``D_m``, (nx,), m.
        h_m: Hip heights, (nh,), m.
        labels: :class:`Region` values, int8, (nh, nx) (row = height).
        robot: Leg range used.
    """

    D_m: float
    mu: float
    x_m: NDArray
    h_m: NDArray
    labels: NDArray
    robot: RobotParams

    def fraction(self, region: Region) -> float:
        """Fraction of the grid cells carrying ``region``."""
        return float(np.mean(self.labels == region))


def hip_grid(
    D_m: float, resolution_m: float, x_margin_m: float, h_max_m: float
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The hip grid of Algorithm 1 (steps 1-2).

    Returns:
        ``(x_m, h_m, u_m, between)``: x positions (nx,), heights (nh,), offsets from the middle
        of the feet ``u = x - D/2`` (nx,), and whether the COM is between the feet (nx,).
    """
    # The feet's lattice (as without margin), extended by whole cells on both sides.
    n = math.floor(D_m / resolution_m + 1e-9) + 2 * math.floor(x_margin_m / resolution_m + 1e-9)
    u = (np.arange(n + 1) - n / 2.0) * resolution_m
    between = np.abs(u) <= D_m / 2.0 + _FOOT_SNAP * resolution_m
    h = np.arange(math.floor(h_max_m / resolution_m + 1e-9) + 1) * resolution_m
    return D_m / 2.0 + u, h, u, between


def region_map(
    D_m: float,
    mu: float,
    *,
    robot: RobotParams | None = None,
    resolution_m: float = 0.001,
    x_margin_m: float = 0.0,
    h_max_m: float | None = None,
) -> RegionMap:
    """Label every hip cell UNREACHABLE, STICK or SLIP (Algorithm 1, vectorised).

    Args:
        D_m: Distance between the feet, > 0 (m).
        mu: Friction coefficient, > 0.
        robot: Leg range; defaults to the paper's Table 1 (55-200 mm).
        resolution_m: Grid spacing, > 0 (m); 1 mm by default.
        x_margin_m: Extra grid beyond each foot, >= 0 (m).
        h_max_m: Highest hip row (m); defaults to ``robot.leg_max_m``.

    Returns:
        A :class:`RegionMap`.

    Raises:
        ParameterError: A parameter out of range or not finite.
    """
    robot, d, mu_f, res, margin, h_max = _map_inputs(
        D_m, mu, robot, resolution_m, x_margin_m, h_max_m
    )
    x, h, u, between = hip_grid(d, res, margin, h_max)
    t_max = np.maximum(np.abs(d / 2.0 + u), np.abs(d / 2.0 - u))
    t_min = np.minimum(np.abs(d / 2.0 + u), np.abs(d / 2.0 - u))
    hc = h[:, None]
    long_leg = np.sqrt(t_max * t_max + hc * hc)
    short_leg = np.sqrt(t_min * t_min + hc * hc)
    reach = between & (short_leg >= robot.leg_min_m) & (long_leg <= robot.leg_max_m)
    stick = mu_f * hc > t_max
    labels = np.where(reach, np.where(stick, Region.STICK, Region.SLIP), Region.UNREACHABLE)
    return RegionMap(d, mu_f, x, h, labels.astype(np.int8), robot)


def region_map_loop(
    D_m: float,
    mu: float,
    *,
    robot: RobotParams | None = None,
    resolution_m: float = 0.001,
    x_margin_m: float = 0.0,
    h_max_m: float | None = None,
) -> RegionMap:
    """Reference: Algorithm 1 steps 2-7 as a literal Python loop over the cells.

    Same arguments and result as :func:`region_map`; for tests and the benchmark.
    """
    robot, d, mu_f, res, margin, h_max = _map_inputs(
        D_m, mu, robot, resolution_m, x_margin_m, h_max_m
    )
    x, h, _, _ = hip_grid(d, res, margin, h_max)
    lmin, lmax = robot.leg_min_m, robot.leg_max_m
    labels = np.zeros((h.size, x.size), dtype=np.int8)
    for j in range(h.size):  # step 2: every hip position
        hj = j * res
        for k in range(x.size):
            uk = (k - (x.size - 1) / 2.0) * res
            # Step 3: the COM between the feet and both legs within their range.
            if abs(uk) > d / 2.0 + _FOOT_SNAP * res:
                continue
            offsets = (abs(d / 2.0 + uk), abs(d / 2.0 - uk))
            if not all(lmin <= math.sqrt(t * t + hj * hj) <= lmax for t in offsets):
                continue
            # Steps 4-6: eq. 14, cos(alpha_i) < mu sin(alpha_i), times the leg length.
            sticks = all(mu_f * hj > t for t in offsets)
            labels[j, k] = Region.STICK if sticks else Region.SLIP
    return RegionMap(d, mu_f, x, h, labels, robot)


def _point_leg_robot(robot: RobotParams | None) -> RobotParams:
    """The robot of Algorithm 1: the paper's by default; point legs required."""
    robot = RobotParams.paper() if robot is None else robot
    robot.require_point_legs("Algorithm 1")
    return robot


def _map_inputs(
    D_m: Any,
    mu: Any,
    robot: RobotParams | None,
    resolution_m: float,
    x_margin_m: float,
    h_max_m: float | None,
) -> tuple[RobotParams, float, float, float, float, float]:
    """Validated ``(robot, D, mu, resolution, margin, h_max)`` of one region map."""
    robot = _point_leg_robot(robot)
    d = check_scalar("D_m", D_m, 0.0, None, low_inclusive=False, unit="m")
    mu_f = check_scalar("mu", mu, 0.0, None, low_inclusive=False)
    res, margin, h_max = _check_grid(robot, d, resolution_m, x_margin_m, h_max_m)
    return robot, d, mu_f, res, margin, h_max


def _check_grid(
    robot: RobotParams,
    D_m: float,
    resolution_m: float,
    x_margin_m: float,
    h_max_m: float | None,
) -> tuple[float, float, float]:
    res = check_scalar("resolution_m", resolution_m, 0.0, None, low_inclusive=False, unit="m")
    margin = check_scalar("x_margin_m", x_margin_m, 0.0, None, unit="m")
    h_max = robot.leg_max_m if h_max_m is None else h_max_m
    h_max = check_scalar("h_max_m", h_max, 0.0, None, low_inclusive=False, unit="m")
    cells = (h_max / res + 1.0) * ((D_m + 2.0 * margin) / res + 1.0)
    if cells > _MAX_CELLS:
        finest = math.sqrt(h_max * (D_m + 2.0 * margin) / _MAX_CELLS)
        check_scalar("resolution_m", res, finest, None, unit=f"m (at most {_MAX_CELLS:.0e} cells)")
    return res, margin, h_max
