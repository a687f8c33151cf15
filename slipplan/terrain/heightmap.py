"""Height maps: a regular grid of heights, interpolated by a cubic B-spline.

Grid convention: ``grid_m[iy, ix]`` is the height (m) at ``x = origin_m[0] + ix * resolution_m``
and ``y = origin_m[1] + iy * resolution_m``: rows run along y, columns along x. In a CSV file,
row ``k`` (counting data rows only) is ``iy = k``; lines starting with ``#`` and blank lines are
skipped; values are separated by commas.

The surface is the bicubic "not-a-knot" interpolating spline of the nodes (the spline that
``casadi.interpolant(name, "bspline", ...)`` and Matlab build: twice continuously
differentiable, through every node). Its coefficients are fitted here axis by axis
(``C = Ay^-1 G Ax^-T`` with the 1-D collocation matrices ``Ax``, ``Ay``), which costs
``O(n^3)`` for an ``n x n`` grid, where ``casadi.interpolant`` solves one sparse system in all
``n^2`` unknowns (minutes beyond a few hundred nodes per axis). The fitted tensor-product
B-spline is one named CasADi function (``casadi.bspline``) that serves both the CasADi
expressions and the numeric :meth:`HeightMap.height` / :meth:`HeightMap.normal`, so the two
always agree. Grid files are data, never code: ``.npy`` files are read with
``allow_pickle=False``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import DataFileError, ParameterError
from slipplan.terrain.base import Box, Terrain, broadcast_xy, evaluate_function

#: Fewest nodes per axis (a cubic spline needs 4).
MIN_NODES = 4
#: Most nodes per axis (4096 x 4096 is the largest grid accepted; fitting it took 33-49 s
#: and 2 GB peak memory on a 2-core machine, 1024 x 1024 about 1.5 s).
MAX_NODES = 4096
#: Largest accepted ``|height|`` of a node (m).
MAX_ABS_HEIGHT_M = 100.0
#: Largest accepted grid spacing (m).
MAX_RESOLUTION_M = 10.0
#: Points this close outside the domain are moved onto it (m); farther ones are refused.
DOMAIN_TOLERANCE_M = 1e-9


class HeightMap(Terrain):
    """A height field sampled on a regular grid, smoothly interpolated (cubic B-spline).

    The domain is the rectangle spanned by the nodes. Numeric queries outside it raise
    :class:`ParameterError`; the CasADi expressions clamp their arguments to it (constant
    extension, so an NLP iterate that strays outside still gets a finite value).

    Args:
        grid_m: Heights (m), shape ``(ny, nx)``, both between :data:`MIN_NODES` and
            :data:`MAX_NODES`, finite, within +-:data:`MAX_ABS_HEIGHT_M`.
        resolution_m: Node spacing in x and y (m), in ``(0, MAX_RESOLUTION_M]``.
        origin_m: ``(x, y)`` of node ``[0, 0]`` (m).
    """

    name = "heightmap"

    def __init__(
        self, grid_m: ArrayLike, resolution_m: float, origin_m: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        try:
            grid = np.asarray(grid_m, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError("grid_m", grid_m, "a 2-D (ny, nx) array of heights") from exc
        problem = _grid_problem(grid)
        if problem is not None:
            raise ParameterError("grid_m", problem[0], problem[1], problem[2])
        self._init(grid, resolution_m, origin_m)

    def _init(self, grid: NDArray, resolution_m: float, origin_m: Any) -> None:
        self._res = check_scalar(
            "resolution_m", resolution_m, 0.0, MAX_RESOLUTION_M, low_inclusive=False, unit="m"
        )
        origin = as_float_array("origin_m", origin_m, (2,))
        if origin.shape != (2,):
            raise ParameterError("origin_m", origin_m, "an (x, y) pair in m")
        self._grid = np.array(grid, dtype=float)
        self._grid.setflags(write=False)
        self._origin = (float(origin[0]), float(origin[1]))
        ny, nx = grid.shape
        self._xs = self._origin[0] + self._res * np.arange(nx)
        self._ys = self._origin[1] + self._res * np.arange(ny)
        self._spline = _bicubic_spline("heightmap_z", self._xs, self._ys, self._grid)

    @classmethod
    def from_file(
        cls, path: str | Path, resolution_m: float, origin_m: tuple[float, float] = (0.0, 0.0)
    ) -> HeightMap:
        """Read a grid from a ``.csv`` or ``.npy`` file (see the module docstring for layout).

        Raises:
            DataFileError: The file is missing, unreadable, of another type, not a 2-D numeric
                grid, too small or too large, or holds NaN, infinite or absurd heights.
            ParameterError: ``resolution_m`` or ``origin_m`` is invalid.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".csv", ".npy"):
            raise DataFileError(str(path), f"unsupported suffix {suffix!r}: expected .csv or .npy")
        if not path.is_file():
            raise DataFileError(str(path), "no such file")
        grid = _read_npy(path) if suffix == ".npy" else _read_csv(path)
        problem = _grid_problem(grid)
        if problem is not None:
            value, valid, where = problem
            at = f" at {where}" if where else ""
            raise DataFileError(str(path), f"grid value {value}{at} is invalid: expected {valid}")
        terrain = cls.__new__(cls)
        terrain._init(grid, resolution_m, origin_m)
        return terrain

    @property
    def grid_m(self) -> NDArray:
        """The node heights ``(ny, nx)`` (m, read-only)."""
        return self._grid

    @property
    def resolution_m(self) -> float:
        """Node spacing (m)."""
        return self._res

    @property
    def origin_m(self) -> tuple[float, float]:
        """``(x, y)`` of node ``[0, 0]`` (m)."""
        return self._origin

    @property
    def node_x_m(self) -> NDArray:
        """x of the grid columns (m)."""
        return self._xs.copy()

    @property
    def node_y_m(self) -> NDArray:
        """y of the grid rows (m)."""
        return self._ys.copy()

    def __repr__(self) -> str:
        """Names the grid by shape and content digest: equal reprs mean equal height maps."""
        ny, nx = self._grid.shape
        digest = hashlib.sha256(self._grid.tobytes()).hexdigest()[:16]
        return (
            f"HeightMap(<{ny}x{nx} grid sha256:{digest}>, resolution_m={self._res!r}, "
            f"origin_m={self._origin!r})"
        )

    def bounds(self) -> tuple[float, float, float, float]:
        """The rectangle spanned by the nodes (m)."""
        return (float(self._xs[0]), float(self._xs[-1]), float(self._ys[0]), float(self._ys[-1]))

    def foothold_regions(self) -> list[Box]:
        """The whole domain."""
        return [Box(*self.bounds())]

    def height(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Interpolated height (m); raises ParameterError outside the domain."""
        x, y = self._inside(x_m, y_m)
        return evaluate_function(self.height_function(), x, y)

    def normal(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Upward unit normal of the interpolated surface, ``(..., 3)``."""
        x, y = self._inside(x_m, y_m)
        return evaluate_function(self.normal_function(), x, y)

    def _inside(self, x_m: Any, y_m: Any) -> tuple[NDArray, NDArray]:
        x, y = broadcast_xy(x_m, y_m)
        x_min, x_max, y_min, y_max = self.bounds()
        for name, values, low, high in (("x_m", x, x_min, x_max), ("y_m", y, y_min, y_max)):
            bad = (values < low - DOMAIN_TOLERANCE_M) | (values > high + DOMAIN_TOLERANCE_M)
            if np.any(bad):
                raise ParameterError(
                    name,
                    float(values[bad].flat[0]),
                    f"a value in [{low:g}, {high:g}] m (the height map's domain)",
                )
        return np.clip(x, x_min, x_max), np.clip(y, y_min, y_max)

    def _height_sym(self, x: casadi.SX, y: casadi.SX) -> casadi.SX:
        x_min, x_max, y_min, y_max = self.bounds()
        return self._spline(casadi.vertcat(_clamp(x, x_min, x_max), _clamp(y, y_min, y_max)))


def _not_a_knot(nodes: NDArray) -> tuple[NDArray, NDArray]:
    """Knots of the cubic not-a-knot spline through ``nodes`` and its collocation matrix.

    The knots repeat each end node four times and leave out the second and the last-but-one
    node; ``colloc[i, j]`` is the B-spline basis function ``j`` at ``nodes[i]`` (evaluated by
    casadi itself, with identity coefficients, so the conventions cannot drift apart).
    """
    n = nodes.size
    knots = np.concatenate([np.full(4, nodes[0]), nodes[2:-2], np.full(4, nodes[-1])])
    basis = casadi.Function.bspline("basis", [knots], np.eye(n).ravel(), [3], n)
    colloc = np.asarray(basis.map(n)(nodes.reshape(1, -1)), dtype=float).T
    return knots, colloc


def _bicubic_spline(name: str, xs: NDArray, ys: NDArray, grid: NDArray) -> casadi.Function:
    """The named CasADi function ``p (2x1) -> z`` of the bicubic spline through ``grid``.

    ``grid[iy, ix]`` is the value at ``(xs[ix], ys[iy])``. The function is never inlined, so
    SX graphs hold it as one call node (its B-spline has no SX form) with exact derivatives.
    """
    knots_x, ax = _not_a_knot(xs)
    knots_y, ay = _not_a_knot(ys)
    # sum_jk C[k, j] Bx_j(x) By_k(y) = grid at the nodes  <=>  Ay C Ax^T = grid
    coeffs = np.linalg.solve(ay, np.linalg.solve(ax, grid.T).T)
    p = casadi.MX.sym("p", 2)
    # casadi wants the coefficients with the first axis (x) varying fastest: C order of (ny, nx)
    z = casadi.bspline(
        p, casadi.DM(coeffs.ravel(order="C")), [list(knots_x), list(knots_y)], [3, 3], 1, {}
    )
    return casadi.Function(name, [p], [z], ["p_m"], ["z_m"], {"never_inline": True})


def _clamp(value: casadi.SX, low: float, high: float) -> casadi.SX:
    """Clamp to ``[low, high]``, passing ``value`` through (derivative 1) on the bounds too.

    ``fmin``/``fmax`` would halve the derivative at a tie, i.e. halve the slope, and so tilt
    the normal, of a foothold lying exactly on the domain's edge (an active NLP bound).
    """
    return casadi.if_else(value < low, low, casadi.if_else(value > high, high, value))


def _grid_problem(grid: NDArray) -> tuple[Any, str, str | None] | None:
    """``(value, valid, where)`` describing what is wrong with a grid, ``None`` if it is fine."""
    if grid.ndim != 2:
        return f"<array shape {grid.shape}>", "a 2-D (ny, nx) array of heights", None
    ny, nx = grid.shape
    if not (MIN_NODES <= ny <= MAX_NODES and MIN_NODES <= nx <= MAX_NODES):
        valid = f"between {MIN_NODES} and {MAX_NODES} nodes per axis (rows y, columns x)"
        return f"<array shape ({ny}, {nx})>", valid, None
    finite = np.isfinite(grid)
    if not np.all(finite):
        iy, ix = np.argwhere(~finite)[0]
        return float(grid[iy, ix]), "finite heights (no NaN or inf)", f"row {iy}, column {ix}"
    absurd = np.abs(grid) > MAX_ABS_HEIGHT_M
    if np.any(absurd):
        iy, ix = np.argwhere(absurd)[0]
        valid = f"heights within [-{MAX_ABS_HEIGHT_M:g}, {MAX_ABS_HEIGHT_M:g}] m"
        return float(grid[iy, ix]), valid, f"row {iy}, column {ix}"
    return None


def _read_npy(path: Path) -> NDArray:
    """Load a ``.npy`` grid without pickle, checking shape and dtype before reading it all."""
    try:
        mapped = np.load(path, mmap_mode="r", allow_pickle=False)
    except OSError as exc:
        raise DataFileError(str(path), f"cannot read the file ({exc})") from exc
    except (ValueError, EOFError) as exc:
        # numpy's own message invites loading pickles unsafely; grid files are data, not code
        raise DataFileError(
            str(path),
            "not a plain numeric .npy array (corrupt, pickled or object data is refused; save "
            "the grid with numpy.save of a float array)",
        ) from exc
    if not isinstance(mapped, np.ndarray):
        raise DataFileError(str(path), "not a single .npy array (an .npz archive?)")
    if mapped.dtype.kind not in "iuf":
        raise DataFileError(str(path), f"dtype {mapped.dtype} is invalid: expected real numbers")
    if mapped.ndim == 2 and max(mapped.shape) > MAX_NODES:
        raise DataFileError(
            str(path), f"grid of shape {mapped.shape} is too large: at most {MAX_NODES} per axis"
        )
    return np.array(mapped, dtype=float)


def _read_csv(path: Path) -> NDArray:
    """Parse a comma-separated grid line by line, stopping early on an oversized file."""
    rows: list[NDArray] = []
    try:
        with path.open(encoding="utf-8") as stream:
            for line_no, line in enumerate(stream, start=1):
                text = line.strip()
                if not text or text.startswith("#"):
                    continue
                fields = text.split(",")
                if len(rows) >= MAX_NODES or len(fields) > MAX_NODES:
                    raise DataFileError(
                        str(path), f"line {line_no}: grid too large: at most {MAX_NODES} per axis"
                    )
                try:
                    row = np.array([float(f) for f in fields])
                except ValueError as exc:
                    raise DataFileError(str(path), f"line {line_no}: not a number ({exc})") from exc
                if rows and row.size != rows[0].size:
                    raise DataFileError(
                        str(path),
                        f"line {line_no}: {row.size} values, expected {rows[0].size} like the "
                        "first row",
                    )
                rows.append(row)
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(str(path), f"cannot read the file ({exc})") from exc
    if not rows:
        raise DataFileError(str(path), "no data rows")
    return np.vstack(rows)
