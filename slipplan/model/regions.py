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
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import check_scalar
from slipplan.model.robot import RobotParams

__all__ = [
    "FOOT_SNAP",
    "MAX_CELLS",
    "HipGrid",
    "Region",
    "RegionMap",
    "check_grid",
    "hip_grid",
    "point_leg_robot",
    "region_map",
    "region_map_loop",
]

#: A grid point within this fraction of a cell of a foot counts as above it.
FOOT_SNAP = 1e-9
#: Largest grid one region map may hold (cells), to refuse absurd resolutions early.
MAX_CELLS = 5e7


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


@dataclass(frozen=True)
class HipGrid:
    """The hip grid of Algorithm 1 (steps 1-2) for one or more feet distances.

    The x columns of every distance stand side by side (distance ``i`` holds columns
    ``starts[i]`` to ``starts[i] + sizes[i] - 1``); the heights are shared.

    Attributes:
        D_m: Distances between the feet (m), (n_D,).
        starts: First column of each distance, (n_D,).
        sizes: Number of columns of each distance, (n_D,).
        x_m: Hip position of each column, foot 1 at 0 and foot 2 at its ``D``, (cols,), m.
        h_m: Hip heights ``j * resolution_m``, (nh,), m.
        between: Whether the COM of each column is between the feet (step 3), (cols,).
        near_m: Horizontal offset of the nearer foot ``min_i |x - x_i|``, (cols,), m.
        far_m: Horizontal offset of the farther foot ``max_i |x - x_i|``, (cols,), m.
    """

    D_m: NDArray
    starts: NDArray
    sizes: NDArray
    x_m: NDArray
    h_m: NDArray
    between: NDArray
    near_m: NDArray
    far_m: NDArray


def hip_grid(D_m: ArrayLike, resolution_m: float, x_margin_m: float, h_max_m: float) -> HipGrid:
    """The hip grid of Algorithm 1 (steps 1-2) of one distance ``D_m`` or of many (m; the
    arguments are not checked here: :func:`check_grid`).

    Each distance's x axis is centred on the middle of its feet (see the module docstring);
    with several distances their columns are stacked (:class:`HipGrid`).
    """
    d = np.atleast_1d(np.asarray(D_m, dtype=float))
    res = resolution_m
    # The feet's lattice (as without margin), extended by whole cells on both sides.
    n = np.floor(d / res + 1e-9).astype(np.int64) + 2 * math.floor(x_margin_m / res + 1e-9)
    sizes = n + 1
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    k = np.arange(int(sizes.sum())) - np.repeat(starts, sizes)
    u = (k - np.repeat(n / 2.0, sizes)) * res  # offset from the middle of the feet
    half = np.repeat(d / 2.0, sizes)
    t1, t2 = np.abs(half + u), np.abs(half - u)
    return HipGrid(
        D_m=d,
        starts=starts,
        sizes=sizes,
        x_m=half + u,
        h_m=np.arange(math.floor(h_max_m / res + 1e-9) + 1) * res,
        between=np.abs(u) <= half + FOOT_SNAP * res,
        near_m=np.minimum(t1, t2),
        far_m=np.maximum(t1, t2),
    )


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
    grid = hip_grid(d, res, margin, h_max)
    t_max, t_min, hc = grid.far_m, grid.near_m, grid.h_m[:, None]
    long_leg = np.sqrt(t_max * t_max + hc * hc)
    short_leg = np.sqrt(t_min * t_min + hc * hc)
    reach = grid.between & (short_leg >= robot.leg_min_m) & (long_leg <= robot.leg_max_m)
    stick = mu_f * hc > t_max
    labels = np.where(reach, np.where(stick, Region.STICK, Region.SLIP), Region.UNREACHABLE)
    return RegionMap(d, mu_f, grid.x_m, grid.h_m, labels.astype(np.int8), robot)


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
    grid = hip_grid(d, res, margin, h_max)
    x, h = grid.x_m, grid.h_m
    lmin, lmax = robot.leg_min_m, robot.leg_max_m
    labels = np.zeros((h.size, x.size), dtype=np.int8)
    for j in range(h.size):  # step 2: every hip position
        hj = j * res
        for k in range(x.size):
            uk = (k - (x.size - 1) / 2.0) * res
            # Step 3: the COM between the feet and both legs within their range.
            if abs(uk) > d / 2.0 + FOOT_SNAP * res:
                continue
            offsets = (abs(d / 2.0 + uk), abs(d / 2.0 - uk))
            if not all(lmin <= math.sqrt(t * t + hj * hj) <= lmax for t in offsets):
                continue
            # Steps 4-6: eq. 14, cos(alpha_i) < mu sin(alpha_i), times the leg length.
            sticks = all(mu_f * hj > t for t in offsets)
            labels[j, k] = Region.STICK if sticks else Region.SLIP
    return RegionMap(d, mu_f, x, h, labels, robot)


def point_leg_robot(robot: RobotParams | None) -> RobotParams:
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
    robot = point_leg_robot(robot)
    d = check_scalar("D_m", D_m, 0.0, None, low_inclusive=False, unit="m")
    mu_f = check_scalar("mu", mu, 0.0, None, low_inclusive=False)
    res, margin, h_max = check_grid(robot, d, resolution_m, x_margin_m, h_max_m)
    return robot, d, mu_f, res, margin, h_max


def check_grid(
    robot: RobotParams,
    D_m: float,
    resolution_m: float,
    x_margin_m: float,
    h_max_m: float | None,
) -> tuple[float, float, float]:
    """Validated ``(resolution_m, x_margin_m, h_max_m)`` of a grid up to feet distance ``D_m``
    (m): positive, finite, and at most :data:`MAX_CELLS` cells.

    Raises:
        ParameterError: A value out of range, or a grid too fine for :data:`MAX_CELLS`.
    """
    res = check_scalar("resolution_m", resolution_m, 0.0, None, low_inclusive=False, unit="m")
    margin = check_scalar("x_margin_m", x_margin_m, 0.0, None, unit="m")
    h_max = robot.leg_max_m if h_max_m is None else h_max_m
    h_max = check_scalar("h_max_m", h_max, 0.0, None, low_inclusive=False, unit="m")
    cells = (h_max / res + 1.0) * ((D_m + 2.0 * margin) / res + 1.0)
    if cells > MAX_CELLS:
        finest = math.sqrt(h_max * (D_m + 2.0 * margin) / MAX_CELLS)
        check_scalar("resolution_m", res, finest, None, unit=f"m (at most {MAX_CELLS:.0e} cells)")
    return res, margin, h_max
