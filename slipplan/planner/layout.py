"""Named slices of a flat vector: the decision variables ``x``, the parameters ``p``, and the
constraint blocks of ``g`` (internal)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple

import casadi
import numpy as np


@dataclass
class Layout:
    """Named SX matrices (column-major) inside one flat vector.

    By default the vector stacks the symbols in the order they were added; :meth:`reorder`
    interleaves their columns instead (stage-wise ordering, as fatrop's structure detection
    needs: ``x_0, u_0, x_1, u_1, ...``).
    """

    prefix: str
    shapes: dict[str, tuple[int, int]] = field(default_factory=dict)
    syms: dict[str, casadi.SX] = field(default_factory=dict)
    where: dict[str, np.ndarray] = field(default_factory=dict)
    order: list[tuple[str, int]] | None = None
    size: int = 0

    def add(self, name: str, rows: int, cols: int = 1) -> casadi.SX:
        """A new ``rows x cols`` symbol called ``name``."""
        sym = casadi.SX.sym(f"{self.prefix}_{name}", rows, cols)
        self.shapes[name] = (rows, cols)
        self.syms[name] = sym
        self.where[name] = self.size + np.arange(rows * cols).reshape((rows, cols), order="F")
        self.size += rows * cols
        return sym

    def reorder(self, order: list[tuple[str, int]]) -> None:
        """Lay the vector out as the given ``(name, column)`` pieces, in order (every column of
        every symbol exactly once)."""
        position = 0
        for name, col in order:
            rows = self.shapes[name][0]
            self.where[name][:, col] = position + np.arange(rows)
            position += rows
        if position != self.size:
            raise ValueError("reorder must place every column of every symbol once")
        self.order = order

    def vector(self) -> casadi.SX:
        """All symbols, stacked in layout order."""
        if not self.syms:
            return casadi.SX(0, 1)
        if self.order is None:
            return casadi.vertcat(*(casadi.vec(s) for s in self.syms.values()))
        return casadi.vertcat(*(self.syms[name][:, col] for name, col in self.order))

    def zeros(self) -> np.ndarray:
        """A numeric vector of this layout's size."""
        return np.zeros(self.size)

    def indices(self, name: str) -> np.ndarray:
        """Positions of ``name``'s entries in the vector (column-major order)."""
        return self.where[name].ravel(order="F")

    def get(self, vector: np.ndarray, name: str) -> np.ndarray:
        """The ``(rows, cols)`` values of ``name`` in a numeric vector."""
        return np.asarray(vector)[self.where[name]]

    def set(self, vector: np.ndarray, name: str, value: Any) -> None:
        """Write ``value`` (broadcast to ``(rows, cols)``) into ``vector``."""
        rows, cols = self.shapes[name]
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 1 and cols == 1:
            arr = arr[:, None]
        vector[self.where[name]] = np.broadcast_to(arr, (rows, cols))

    def has(self, name: str) -> bool:
        """Whether ``name`` was allocated."""
        return name in self.shapes


class Limit(StrEnum):
    """The problem-dependent constraint bounds: the keys of the numeric table that
    :func:`~slipplan.planner.guess.initial_guess` fills and :meth:`Constraints.bounds` reads
    (one cached NLP serves every problem of its structure)."""

    LEG_MIN_SQ = "leg_min_sq"
    LEG_MAX_SQ = "leg_max_sq"
    MIN_NORMAL_FORCE = "min_normal_force"
    STEP_X_LO = "step_x_lo"
    STEP_X_HI = "step_x_hi"
    STEP_Y_LO = "step_y_lo"
    STEP_Y_HI = "step_y_hi"
    STEP_Z_LO = "step_z_lo"
    STEP_Z_HI = "step_z_hi"
    REGION_X_LO = "region_x_lo"
    REGION_X_HI = "region_x_hi"
    REGION_Y_LO = "region_y_lo"
    REGION_Y_HI = "region_y_hi"
    FINAL_X_LO = "final_x_lo"
    FINAL_X_HI = "final_x_hi"


class Ref(NamedTuple):
    """A bound taken from the problem's table: item ``entry`` of ``limit``."""

    limit: Limit
    entry: int = 0


#: A bound: a constant, or a :class:`Ref` into the problem's numeric bound table.
Bound = float | Ref


@dataclass
class Constraints:
    """Constraint rows ``lb <= g <= ub`` collected by block name, in order.

    Bounds that depend on the problem's numbers are recorded by name so that one cached NLP
    serves every problem of the same structure (:meth:`bounds` resolves them).
    """

    rows: list[casadi.SX] = field(default_factory=list)
    blocks: dict[str, list[int]] = field(default_factory=dict)
    labels: list[str] = field(default_factory=list)
    lower: list[Bound] = field(default_factory=list)
    upper: list[Bound] = field(default_factory=list)
    size: int = 0

    def add(self, block: str, expr: casadi.SX, label: str, lb: Bound, ub: Bound) -> None:
        """Append the rows of ``expr`` to ``block`` with bounds ``lb``/``ub`` (each row)."""
        expr = casadi.vec(casadi.SX(expr))
        n = expr.numel()
        self.rows.append(expr)
        self.blocks.setdefault(block, []).extend(range(self.size, self.size + n))
        self.labels.extend([label] * n)
        self.lower.extend([lb] * n)
        self.upper.extend([ub] * n)
        self.size += n

    def equality(self) -> list[bool]:
        """Which rows are equalities (both bounds the same constant)."""
        return [
            isinstance(lo, float) and lo == hi
            for lo, hi in zip(self.lower, self.upper, strict=True)
        ]

    def bounds(self, table: dict[Limit, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Numeric ``(lbg, ubg)`` with the :class:`Ref` bounds taken from ``table``.

        Raises:
            KeyError: ``table`` lacks a limit that a row refers to.
        """

        def resolve(spec: list[Bound]) -> np.ndarray:
            return np.array(
                [b if isinstance(b, float) else float(table[b.limit][b.entry]) for b in spec]
            )

        return resolve(self.lower), resolve(self.upper)

    def vector(self) -> casadi.SX:
        """All rows, stacked."""
        return casadi.vertcat(*self.rows) if self.rows else casadi.SX(0, 1)

    @property
    def names(self) -> tuple[str, ...]:
        """The block names, in the order their first rows were added."""
        return tuple(self.blocks)

    def block_indices(self) -> dict[str, np.ndarray]:
        """Row indices of each block."""
        return {name: np.array(rows, dtype=int) for name, rows in self.blocks.items()}
