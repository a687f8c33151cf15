"""The critical mu of the hip cells of Algorithm 1 (the grid of :mod:`slipplan.model.regions`).

For every cell both feet stick iff ``mu > max_i |x - x_i| / h`` — a single
number per cell, :func:`critical_mu`, so a whole range of mu costs one pass over the cells
(inf where unreachable, and at h = 0). Along one x column the reachable heights form one
interval (both legs lengthen with h: the shorter one must reach ``leg_min_m``, the longer one
stay within ``leg_max_m``) and the stick heights are ``h > max offset / mu``:
:func:`critical_mu_sweep` finds each column's reachable rows from the closed form (made exact
by the cell rule at the interval ends) and then makes one pass over the cells. Labels derived
from it (:meth:`CriticalMu.labels`, :meth:`CriticalMu.first_stick_row`) use the product rule
and equal :func:`~slipplan.model.regions.region_map` exactly; comparing ``mu > critical_mu``
directly can differ from them only for cells within float rounding of the cone's edge.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import check_range, check_scalar
from slipplan.errors import ParameterError
from slipplan.model.regions import Region, check_grid, hip_grid, point_leg_robot
from slipplan.model.robot import RobotParams

__all__ = ["CriticalMu", "CriticalMuSweep", "critical_mu", "critical_mu_sweep"]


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

    def labels(self, mu: ArrayLike) -> NDArray:
        """Region labels for one mu (nh, nx) or an array of mu (..., nh, nx), int8.

        Exactly the labels of :func:`region_map` (same float64 product rule).
        """
        mu_arr = check_range("mu", mu, 0.0, None, low_inclusive=False)[..., None, None]
        stick = mu_arr * self.h_m[:, None] > self.max_offset_m
        out = np.where(stick, np.int8(Region.STICK), np.int8(Region.SLIP))
        return np.where(self.reachable, out, np.int8(Region.UNREACHABLE)).astype(np.int8)

    def first_stick_row(self, mu: ArrayLike) -> NDArray:
        """Per column and mu, the lowest row where both feet stick, (..., nx) int.

        Rows ``>=`` it and inside ``[row_lo, row_hi]`` are STICK, the other reachable rows
        SLIP: with :attr:`row_lo` / :attr:`row_hi` this encodes the whole label cube in
        ``O(columns * len(mu))`` numbers.
        """
        return _first_stick_row(self.max_offset_m, mu, self.resolution_m, self.h_m.size)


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
    D_values_m: ArrayLike,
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
    robot = point_leg_robot(robot)
    d_arr = check_range("D_m", D_values_m, 0.0, None, low_inclusive=False, unit="m").ravel()
    if d_arr.size == 0:
        raise ParameterError("D_m", D_values_m, "at least one feet distance (m)")
    res, margin, h_max = check_grid(robot, float(d_arr.max()), resolution_m, x_margin_m, h_max_m)
    grid = hip_grid(d_arr, res, margin, h_max)  # every distance's columns, stacked
    h, between, t_max, t_min = grid.h_m, grid.between, grid.far_m, grid.near_m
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
        starts=grid.starts,
        sizes=grid.sizes,
        x_m=grid.x_m,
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

    def first_stick_row(self, mu: ArrayLike) -> NDArray:
        """:meth:`CriticalMu.first_stick_row` for every stacked column at once, (..., cols)."""
        return _first_stick_row(self.max_offset_m, mu, self.resolution_m, self.h_m.size)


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
