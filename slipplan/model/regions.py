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

Critical mu. For every cell both feet stick iff ``mu > max_i |x - x_i| / h`` — a single
number per cell, :func:`critical_mu`, so a whole range of mu costs one pass over the cells
(inf where unreachable, and at h = 0). Along one x column the reachable heights form one
interval (both legs lengthen with h: the shorter one must reach ``leg_min_m``, the longer one
stay within ``leg_max_m``) and the stick heights are ``h > max offset / mu``:
:func:`critical_mu_sweep` finds each column's reachable rows from the closed form (made exact
by the cell rule at the interval ends) and then makes one pass over the cells. Labels derived
from it (:meth:`CriticalMu.labels`, :meth:`CriticalMu.first_stick_row`) use the product rule
and equal :func:`region_map` exactly; comparing ``mu > critical_mu`` directly can differ from
them only for cells within float rounding of the cone's edge.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from numpy.typing import NDArray

from slipplan._validate import check_range, check_scalar
from slipplan.model.robot import RobotParams

__all__ = [
    "CriticalMu",
    "CriticalMuSweep",
    "Region",
    "RegionMap",
    "critical_mu",
    "critical_mu_sweep",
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


@dataclass(frozen=True)
class CriticalMu:
    """Per-cell critical friction coefficient for one feet distance.

    Attributes:
        D_m: Distance between the feet (m).
        x_m: Hip positions along the feet, (nx,), m.
        h_m: Hip heights, (nh,), m.
        critical_mu: ``max offset / h`` where reachable, ``inf`` elsewhere, (nh, nx): both
            feet stick for every mu above it (the edge itself is slip).
        max_offset_m: ``max_i |x - x_i|``, horizontal offset of the farther foot, (nx,), m.
        row_lo: First reachable row of each column, (nx,) (``row_lo > row_hi``: none).
        row_hi: Last reachable row of each column, (nx,).
        resolution_m: Grid spacing (m); ``h_m[j] = j * resolution_m``.
        robot: Leg range used.
    """

    D_m: float
    x_m: NDArray
    h_m: NDArray
    critical_mu: NDArray
    max_offset_m: NDArray
    row_lo: NDArray
    row_hi: NDArray
    resolution_m: float
    robot: RobotParams

    @property
    def reachable(self) -> NDArray:
        """Reachable cells, (nh, nx) bool."""
        rows = np.arange(self.h_m.size)[:, None]
        return (rows >= self.row_lo) & (rows <= self.row_hi)

    def labels(self, mu: Any) -> NDArray:
        """Region labels for one mu (nh, nx) or an array of mu (..., nh, nx), int8.

        Exactly the labels of :func:`region_map` (same float64 product rule).
        """
        mu_arr = check_range("mu", mu, 0.0, None, low_inclusive=False)[..., None, None]
        stick = mu_arr * self.h_m[:, None] > self.max_offset_m
        out = np.where(stick, np.int8(Region.STICK), np.int8(Region.SLIP))
        return np.where(self.reachable, out, np.int8(Region.UNREACHABLE)).astype(np.int8)

    def first_stick_row(self, mu: Any) -> NDArray:
        """Per column and mu, the lowest row where both feet stick, (..., nx) int.

        Rows ``>=`` it and inside ``[row_lo, row_hi]`` are STICK, the other reachable rows
        SLIP: with :attr:`row_lo` / :attr:`row_hi` this encodes the whole label cube in
        ``O(columns * len(mu))`` numbers.
        """
        return _first_stick_row(self.max_offset_m, mu, self.resolution_m, self.h_m.size)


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


def critical_mu(
    D_m: float,
    *,
    robot: RobotParams | None = None,
    resolution_m: float = 0.001,
    x_margin_m: float = 0.0,
    h_max_m: float | None = None,
) -> CriticalMu:
    """Per-cell smallest mu above which both feet stick (Algorithm 1 for all mu at once).

    Args:
        D_m: Distance between the feet, > 0 (m).
        robot: Leg range; defaults to the paper's Table 1 (55-200 mm).
        resolution_m: Grid spacing, > 0 (m).
        x_margin_m: Extra grid beyond each foot, >= 0 (m); those cells are unreachable.
        h_max_m: Highest hip row (m); defaults to ``robot.leg_max_m``.

    Raises:
        ParameterError: A parameter out of range or not finite.
    """
    d = check_scalar("D_m", D_m, 0.0, None, low_inclusive=False, unit="m")
    return critical_mu_sweep(
        [d], robot=robot, resolution_m=resolution_m, x_margin_m=x_margin_m, h_max_m=h_max_m
    )[0]


def critical_mu_sweep(
    D_values_m: Any,
    *,
    robot: RobotParams | None = None,
    resolution_m: float = 0.001,
    x_margin_m: float = 0.0,
    h_max_m: float | None = None,
) -> CriticalMuSweep:
    """:func:`critical_mu` for many feet distances in one vectorised pass.

    The x columns of every distance are stacked side by side, so the whole sweep costs a few
    array operations over all cells, independent of the number of mu values.

    Returns:
        A :class:`CriticalMuSweep`: a sequence of :class:`CriticalMu`, one per distance.
    """
    robot = _point_leg_robot(robot)
    d_arr = check_range("D_m", D_values_m, 0.0, None, low_inclusive=False, unit="m").ravel()
    res, margin, h_max = _check_grid(robot, float(d_arr.max()), resolution_m, x_margin_m, h_max_m)
    # Every distance's hip grid (as hip_grid builds it), stacked column-wise.
    n_d = np.floor(d_arr / res + 1e-9).astype(np.int64) + 2 * math.floor(margin / res + 1e-9)
    sizes = n_d + 1
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    k = np.arange(int(sizes.sum())) - np.repeat(starts, sizes)
    u = (k - np.repeat(n_d / 2.0, sizes)) * res
    half = np.repeat(d_arr / 2.0, sizes)
    between = np.abs(u) <= half + _FOOT_SNAP * res
    h = np.arange(math.floor(h_max / res + 1e-9) + 1) * res
    t1 = np.abs(half + u)
    t2 = np.abs(half - u)
    t_max = np.maximum(t1, t2)
    t_min = np.minimum(t1, t2)
    nh = h.size
    shape = t_max.shape
    lmin, lmax = robot.leg_min_m, robot.leg_max_m

    # Reachable rows of each column: [first row whose shorter leg >= min, last row whose
    # longer leg <= max]; candidates from the closed form, made exact by the cell rule.
    lo_guess = np.ceil(np.sqrt(np.maximum(lmin * lmin - t_min * t_min, 0.0)) / res)
    row_lo = _first_true(
        lambda j: np.sqrt(t_min * t_min + (j * res) * (j * res)) >= lmin,
        lo_guess,
        nh,
        shape,
    )
    hi_guess = np.floor(np.sqrt(np.maximum(lmax * lmax - t_max * t_max, 0.0)) / res) + 1.0
    hi_guess = np.where(t_max > lmax, 0.0, hi_guess)
    row_hi = (
        _first_true(
            lambda j: np.sqrt(t_max * t_max + (j * res) * (j * res)) > lmax,
            hi_guess,
            nh,
            shape,
        )
        - 1
    )
    row_hi = np.where(between, row_hi, -1)

    # One pass over the cells: critical mu = farther foot's offset / height.
    small = np.int16 if nh < np.iinfo(np.int16).max else np.int64
    rows = np.arange(nh, dtype=small)[:, None]
    reach = (rows >= row_lo.astype(small)) & (rows <= row_hi.astype(small))
    # Unreachable cells get a zero height, hence inf (t_max >= D/2 > 0): two plain passes.
    cm = np.multiply(h[:, None], reach)
    with np.errstate(divide="ignore"):
        np.divide(t_max, cm, out=cm)
    return CriticalMuSweep(
        D_m=d_arr,
        starts=starts,
        sizes=sizes,
        x_m=half + u,
        h_m=h,
        critical_mu=cm,
        max_offset_m=t_max,
        row_lo=row_lo,
        row_hi=row_hi,
        resolution_m=res,
        robot=robot,
    )


@dataclass(frozen=True)
class CriticalMuSweep(Sequence[CriticalMu]):
    """Critical mu of many feet distances, columns stacked; item ``i`` is distance ``i``.

    Attributes:
        D_m: Distances (m), (n_D,).
        starts: First stacked column of each distance, (n_D,).
        sizes: Number of columns of each distance, (n_D,).
        x_m, max_offset_m, row_lo, row_hi: Per stacked column, as in :class:`CriticalMu`.
        h_m: Hip heights shared by all distances (m).
        critical_mu: (nh, total columns).
        resolution_m: Grid spacing (m).
        robot: Leg range used.
    """

    D_m: NDArray
    starts: NDArray
    sizes: NDArray
    x_m: NDArray
    h_m: NDArray
    critical_mu: NDArray
    max_offset_m: NDArray
    row_lo: NDArray
    row_hi: NDArray
    resolution_m: float
    robot: RobotParams

    def __len__(self) -> int:
        return int(self.D_m.size)

    @overload
    def __getitem__(self, index: int) -> CriticalMu: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[CriticalMu]: ...

    def __getitem__(self, index: int | slice) -> CriticalMu | Sequence[CriticalMu]:
        if isinstance(index, slice):
            return [self[i] for i in range(*index.indices(len(self)))]
        i = range(len(self))[index]
        sl = slice(int(self.starts[i]), int(self.starts[i] + self.sizes[i]))
        return CriticalMu(
            D_m=float(self.D_m[i]),
            x_m=self.x_m[sl],
            h_m=self.h_m,
            critical_mu=self.critical_mu[:, sl],
            max_offset_m=self.max_offset_m[sl],
            row_lo=self.row_lo[sl],
            row_hi=self.row_hi[sl],
            resolution_m=self.resolution_m,
            robot=self.robot,
        )

    def first_stick_row(self, mu: Any) -> NDArray:
        """:meth:`CriticalMu.first_stick_row` for every stacked column at once, (..., cols)."""
        return _first_stick_row(self.max_offset_m, mu, self.resolution_m, self.h_m.size)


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


def _first_stick_row(t_m: NDArray, mu: Any, res: float, nh: int) -> NDArray:
    """Lowest row ``j`` with ``mu * (j * res) > t`` per column and mu (``nh`` if none)."""
    mu_arr = check_range("mu", mu, 0.0, None, low_inclusive=False)[..., None]
    shape = np.broadcast_shapes(mu_arr.shape, t_m.shape)
    t = np.broadcast_to(t_m, shape)
    mu_b = np.broadcast_to(mu_arr, shape)
    guess = np.floor(t / (mu_b * res)) + 1.0
    return _first_true(lambda j: mu_b * (j * res) > t, guess, nh, shape)


def _first_true(
    pred: Callable[[NDArray], NDArray], guess: NDArray, n: int, shape: tuple[int, ...]
) -> NDArray:
    """First index in ``[0, n]`` where a monotone (False..True) row predicate holds.

    ``pred(j)`` evaluates the predicate (pure arithmetic, any integer rows) element-wise at
    rows ``j`` of shape ``shape``. ``guess`` is a close estimate; it is corrected step by step.
    """
    j = np.clip(np.broadcast_to(guess, shape), 0, n).astype(np.int64)
    while True:  # move down while the row below already satisfies the predicate
        down = (j > 0) & pred(j - 1)
        if not down.any():
            break
        j -= down
    while True:  # move up while the predicate fails
        up = (j < n) & ~pred(j)
        if not up.any():
            break
        j += up
    return j
