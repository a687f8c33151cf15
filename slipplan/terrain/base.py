"""The abstract :class:`Terrain` and the :class:`Box` foothold region (internal module).

A terrain is a height field ``z = h(x, y)`` over an axis-aligned domain of the world xy plane
(x forward, y left, z up; metres). Every terrain answers the same questions twice:

* numerically, vectorised over numpy arrays (:meth:`Terrain.height`, :meth:`Terrain.normal`),
  for checking plans and trajectories;
* symbolically, as smooth CasADi expressions (:meth:`Terrain.height_expr`,
  :meth:`Terrain.normal_expr`) that an NLP can differentiate twice. They are built once per
  terrain as named :class:`casadi.Function` objects (:meth:`Terrain.height_function`,
  :meth:`Terrain.normal_function`), which accept floats, ``DM``, ``SX`` and ``MX`` arguments.

The surface normal is the upward unit normal of the height field,
``n = (-dh/dx, -dh/dy, 1) / sqrt(1 + dh/dx**2 + dh/dy**2)``.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any

import casadi
import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array
from slipplan.errors import ParameterError


@dataclass(frozen=True)
class Box:
    """An axis-aligned region of the xy plane where a foot may land.

    Bounds may be infinite (``math.inf`` / ``-math.inf``) for unbounded terrains.

    Attributes:
        x_min_m: Lower x bound (m).
        x_max_m: Upper x bound (m), ``>= x_min_m``.
        y_min_m: Lower y bound (m).
        y_max_m: Upper y bound (m), ``>= y_min_m``.
        z_m: Height of the region when it is level (a stair tread), else ``None`` (m).
    """

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    z_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("x_min_m", "x_max_m", "y_min_m", "y_max_m"):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError) as exc:
                raise ParameterError(name, value, "a number (m; +-inf allowed)") from exc
            if math.isnan(number):
                raise ParameterError(name, value, "a number, not NaN (m; +-inf allowed)")
            object.__setattr__(self, name, number)
        if self.x_max_m < self.x_min_m:
            raise ParameterError("x_max_m", self.x_max_m, f"a value >= x_min_m={self.x_min_m:g} m")
        if self.y_max_m < self.y_min_m:
            raise ParameterError("y_max_m", self.y_max_m, f"a value >= y_min_m={self.y_min_m:g} m")
        if self.z_m is not None:
            z = float(self.z_m)
            if not math.isfinite(z):
                raise ParameterError("z_m", self.z_m, "a finite height (m) or None")
            object.__setattr__(self, "z_m", z)

    def contains(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray[np.bool_]:
        """Whether the points ``(x_m, y_m)`` lie in the closed box (vectorised, m)."""
        x, y = broadcast_xy(x_m, y_m)
        return (x >= self.x_min_m) & (x <= self.x_max_m) & (y >= self.y_min_m) & (y <= self.y_max_m)


def broadcast_xy(x_m: ArrayLike, y_m: ArrayLike) -> tuple[NDArray, NDArray]:
    """Validate two coordinate arrays (finite floats, m) and broadcast them to one shape."""
    x = as_float_array("x_m", x_m)
    y = as_float_array("y_m", y_m)
    try:
        return tuple(np.broadcast_arrays(x, y))  # type: ignore[return-value]
    except ValueError as exc:
        raise ParameterError(
            "y_m", f"<array shape {y.shape}>", f"a shape broadcastable with x_m's {x.shape}"
        ) from exc


def vertical_normals(x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
    """The level-ground normal ``(0, 0, 1)`` at every point, shape ``(..., 3)`` (writable)."""
    x, _ = broadcast_xy(x_m, y_m)
    return np.broadcast_to(np.array([0.0, 0.0, 1.0]), (*x.shape, 3)).copy()


def unit_normal_from_gradient(dz_dx: NDArray, dz_dy: NDArray) -> NDArray:
    """Upward unit normals ``(..., 3)`` from the slopes of a height field (numpy)."""
    n = np.stack([-dz_dx, -dz_dy, np.ones_like(dz_dx)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


class Terrain(abc.ABC):
    """A height field ``z = h(x, y)`` with its surface normal, numerically and in CasADi.

    Subclasses implement ``__repr__`` (naming every parameter: equality and hashing use it),
    :meth:`height`, :meth:`normal`, :meth:`bounds`,
    :meth:`foothold_regions` and :meth:`_height_sym` (the smooth height on CasADi SX symbols);
    the normal expression follows from the gradient of :meth:`_height_sym` unless a subclass
    overrides :meth:`_normal_sym`.
    """

    #: Prefix of the names of the cached CasADi functions (``<name>_height``, ``<name>_normal``).
    name: str = "terrain"

    _height_fn: casadi.Function | None = None
    _normal_fn: casadi.Function | None = None

    # -------------------------------------------------------------------- value semantics
    def __eq__(self, other: object) -> bool:
        """Terrains are equal when they are of one type with one ``repr`` (all parameters)."""
        if not isinstance(other, Terrain):
            return NotImplemented
        return type(self) is type(other) and repr(self) == repr(other)

    def __hash__(self) -> int:
        return hash((type(self).__name__, repr(self)))

    # ----------------------------------------------------------------- numeric interface
    @abc.abstractmethod
    def height(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Terrain height at ``(x_m, y_m)`` (m), vectorised: broadcast shape ``(...)``."""

    @abc.abstractmethod
    def normal(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Upward unit surface normal at ``(x_m, y_m)``, shape ``(..., 3)``."""

    @abc.abstractmethod
    def bounds(self) -> tuple[float, float, float, float]:
        """Domain ``(x_min, x_max, y_min, y_max)`` in m; ``math.inf`` where unbounded."""

    @abc.abstractmethod
    def foothold_regions(self) -> list[Box]:
        """Axis-aligned boxes where a foot may land (whole domain, or stair treads)."""

    def contains(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray[np.bool_]:
        """Whether the points lie in the (closed) domain of the terrain (vectorised)."""
        x_min, x_max, y_min, y_max = self.bounds()
        return Box(x_min, x_max, y_min, y_max).contains(x_m, y_m)

    # ---------------------------------------------------------------- symbolic interface
    @abc.abstractmethod
    def _height_sym(self, x: casadi.SX, y: casadi.SX) -> casadi.SX:
        """Smooth height on scalar CasADi SX symbols (used once to build the Function)."""

    def _normal_sym(self, x: casadi.SX, y: casadi.SX) -> casadi.SX:
        """Unit normal (3x1) from the gradient of :meth:`_height_sym`."""
        z = self._height_sym(x, y)
        dz_dx = casadi.jacobian(z, x)
        dz_dy = casadi.jacobian(z, y)
        n = casadi.vertcat(-dz_dx, -dz_dy, 1)
        return n / casadi.sqrt(1 + dz_dx**2 + dz_dy**2)

    def height_function(self) -> casadi.Function:
        """The named CasADi function ``(x_m, y_m) -> z_m``, built once and cached."""
        if self._height_fn is None:
            x, y = casadi.SX.sym("x_m"), casadi.SX.sym("y_m")
            self._height_fn = casadi.Function(
                f"{self.name}_height", [x, y], [self._height_sym(x, y)], ["x_m", "y_m"], ["z_m"]
            )
        return self._height_fn

    def normal_function(self) -> casadi.Function:
        """The named CasADi function ``(x_m, y_m) -> n`` (3x1 unit normal), cached."""
        if self._normal_fn is None:
            x, y = casadi.SX.sym("x_m"), casadi.SX.sym("y_m")
            self._normal_fn = casadi.Function(
                f"{self.name}_normal", [x, y], [self._normal_sym(x, y)], ["x_m", "y_m"], ["n"]
            )
        return self._normal_fn

    def height_expr(self, x: Any, y: Any) -> Any:
        """Smooth CasADi height at scalar ``x``, ``y`` (SX, MX, DM or float; m)."""
        return self.height_function()(x, y)

    def normal_expr(self, x: Any, y: Any) -> Any:
        """Smooth CasADi 3x1 unit normal at scalar ``x``, ``y`` (SX, MX, DM or float)."""
        return self.normal_function()(x, y)


def evaluate_function(fn: casadi.Function, x: NDArray, y: NDArray) -> NDArray:
    """Evaluate a scalar-input CasADi function of ``(x, y)`` over broadcast numpy arrays.

    Returns an array of shape ``x.shape`` for a scalar output, or ``x.shape + (k,)`` for a
    ``k x 1`` output.
    """
    rows = fn.size1_out(0)
    flat_x = np.ascontiguousarray(x, dtype=float).reshape(1, -1)
    flat_y = np.ascontiguousarray(y, dtype=float).reshape(1, -1)
    if flat_x.size == 0:
        out = np.zeros((rows, 0))
    else:
        out = np.asarray(fn(flat_x, flat_y), dtype=float).reshape(rows, -1)
    if rows == 1:
        return out.reshape(x.shape)
    return out.T.reshape((*x.shape, rows))
