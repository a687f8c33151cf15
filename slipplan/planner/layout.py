"""Named slices of a flat vector: the decision variables ``x``, the parameters ``p``, and the
constraint blocks of ``g`` (internal)."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi
import numpy as np


@dataclass
class Layout:
    """Allocates named SX symbols (matrices, column-major) inside one flat vector."""

    prefix: str
    entries: dict[str, tuple[int, tuple[int, int]]] = field(default_factory=dict)
    symbols: list[casadi.SX] = field(default_factory=list)
    size: int = 0

    def add(self, name: str, rows: int, cols: int = 1) -> casadi.SX:
        """A new ``rows x cols`` symbol called ``name``."""
        sym = casadi.SX.sym(f"{self.prefix}_{name}", rows, cols)
        self.entries[name] = (self.size, (rows, cols))
        self.symbols.append(casadi.vec(sym))
        self.size += rows * cols
        return sym

    def vector(self) -> casadi.SX:
        """All symbols, stacked."""
        return casadi.vertcat(*self.symbols) if self.symbols else casadi.SX(0, 1)

    def zeros(self) -> np.ndarray:
        """A numeric vector of this layout's size."""
        return np.zeros(self.size)

    def indices(self, name: str) -> slice:
        """The slice of ``name``."""
        start, (rows, cols) = self.entries[name]
        return slice(start, start + rows * cols)

    def get(self, vector: np.ndarray, name: str) -> np.ndarray:
        """The ``(rows, cols)`` values of ``name`` in a numeric vector."""
        start, (rows, cols) = self.entries[name]
        return np.asarray(vector[start : start + rows * cols]).reshape((rows, cols), order="F")

    def set(self, vector: np.ndarray, name: str, value: np.ndarray | float) -> None:
        """Write ``value`` (broadcast to ``(rows, cols)``) into ``vector``."""
        start, (rows, cols) = self.entries[name]
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 1 and cols == 1:
            arr = arr[:, None]
        full = np.broadcast_to(arr, (rows, cols))
        vector[start : start + rows * cols] = full.reshape(-1, order="F")

    def has(self, name: str) -> bool:
        """Whether ``name`` was allocated."""
        return name in self.entries


#: A bound: a constant, or ``(name, index)`` looked up in the problem's numeric bound table.
Bound = float | tuple[str, int]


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

    def bounds(self, table: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Numeric ``(lbg, ubg)`` with named bounds taken from ``table``."""

        def resolve(spec: list[Bound]) -> np.ndarray:
            return np.array([b if isinstance(b, float) else float(table[b[0]][b[1]]) for b in spec])

        return resolve(self.lower), resolve(self.upper)

    def vector(self) -> casadi.SX:
        """All rows, stacked."""
        return casadi.vertcat(*self.rows) if self.rows else casadi.SX(0, 1)

    def block_indices(self) -> dict[str, np.ndarray]:
        """Row indices of each block."""
        return {name: np.array(rows, dtype=int) for name, rows in self.blocks.items()}
