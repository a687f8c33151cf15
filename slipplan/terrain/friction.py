"""Friction over the terrain: polygonal patches with their own mu over a default mu.

A :class:`FrictionMap` holds a default coefficient of friction and an ordered sequence of
:class:`FrictionPatch` polygons (an ice patch, a carpet...). The mu at a point is the mu of the
**last** patch in the sequence whose closed polygon contains the point (later patches are laid
on top of earlier ones), or the default where no patch contains it. Points on a polygon's
boundary (within :data:`BOUNDARY_TOLERANCE_M`) count as inside that patch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from slipplan._validate import as_float_array, check_scalar
from slipplan.errors import ParameterError
from slipplan.limits import MAX_MU
from slipplan.terrain.base import Box, broadcast_xy

#: Points closer than this to a polygon edge count as on the polygon (m).
BOUNDARY_TOLERANCE_M = 1e-12

#: Smallest accepted polygon area (m^2): anything smaller is degenerate.
MIN_POLYGON_AREA_M2 = 1e-12


@dataclass(frozen=True)
class FrictionPatch:
    """A simple polygon of the xy plane with its own coefficient of friction.

    Attributes:
        name: Name of the surface (e.g. ``"ice"``), used in reports.
        mu: Coefficient of friction, in (0, :data:`~slipplan.limits.MAX_MU`].
        polygon_m: Vertices ``((x, y), ...)`` in m, at least 3, in either winding order, without
            repeating the first vertex; the polygon must be simple (no self-intersection) and
            have a positive area.
    """

    name: str
    mu: float
    polygon_m: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", self.name, "a non-empty string")
        mu = check_scalar(f"{self.name}.mu", self.mu, 0.0, MAX_MU, low_inclusive=False)
        object.__setattr__(self, "mu", mu)
        vertices = as_float_array(f"{self.name}.polygon_m", self.polygon_m, (None, 2))
        if vertices.ndim != 2 or len(vertices) < 3:
            raise ParameterError(
                f"{self.name}.polygon_m", self.polygon_m, "at least 3 (x, y) vertices in m"
            )
        _check_simple_polygon(f"{self.name}.polygon_m", vertices)
        object.__setattr__(self, "polygon_m", tuple((float(x), float(y)) for x, y in vertices))

    @classmethod
    def rectangle(
        cls, name: str, mu: float, x_min: float, x_max: float, y_min: float, y_max: float
    ) -> FrictionPatch:
        """An axis-aligned rectangle patch ``[x_min, x_max] x [y_min, y_max]`` (m).

        Raises:
            ParameterError: The bounds are not finite or ``x_max <= x_min`` / ``y_max <= y_min``.
        """
        x0 = check_scalar("x_min", x_min, unit="m")
        x1 = check_scalar("x_max", x_max, x0, low_inclusive=False, unit="m")
        y0 = check_scalar("y_min", y_min, unit="m")
        y1 = check_scalar("y_max", y_max, y0, low_inclusive=False, unit="m")
        return cls(name, mu, ((x0, y0), (x1, y0), (x1, y1), (x0, y1)))

    @property
    def vertices(self) -> NDArray:
        """Vertices as an ``(n, 2)`` array (m)."""
        return np.array(self.polygon_m)

    def contains(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray[np.bool_]:
        """Whether the points lie in the closed polygon (vectorised)."""
        x, y = broadcast_xy(x_m, y_m)
        return _inside(self.vertices, x, y) | (
            _edge_distance(self.vertices, x, y) <= BOUNDARY_TOLERANCE_M
        )

    def distance(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Distance from the points to the closed polygon (0 inside), vectorised (m)."""
        x, y = broadcast_xy(x_m, y_m)
        d = _edge_distance(self.vertices, x, y)
        return np.where(_inside(self.vertices, x, y), 0.0, d)


@dataclass(frozen=True)
class FrictionMap:
    """A default mu with friction patches laid on top of it, in order (last one wins).

    Attributes:
        default_mu: Coefficient of friction where no patch applies, in
            (0, :data:`~slipplan.limits.MAX_MU`].
        patches: The patches, in layering order.
    """

    default_mu: float
    patches: tuple[FrictionPatch, ...] = ()

    def __post_init__(self) -> None:
        mu = check_scalar("default_mu", self.default_mu, 0.0, MAX_MU, low_inclusive=False)
        object.__setattr__(self, "default_mu", mu)
        patches = tuple(self.patches)
        for i, patch in enumerate(patches):
            if not isinstance(patch, FrictionPatch):
                raise ParameterError(f"patches[{i}]", patch, "a FrictionPatch")
        object.__setattr__(self, "patches", patches)

    def patch_index(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray[np.int_]:
        """Index of the patch that sets mu at each point, ``-1`` for the default (vectorised)."""
        x, y = broadcast_xy(x_m, y_m)
        index = np.full(x.shape, -1, dtype=int)
        for i, patch in enumerate(self.patches):
            index[patch.contains(x, y)] = i
        return index

    def mu(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray:
        """Coefficient of friction at each point (vectorised; last matching patch wins)."""
        index = self.patch_index(x_m, y_m)
        table = np.array([*(p.mu for p in self.patches), self.default_mu])
        return table[index]  # index -1 picks the default, stored last

    def patch_at(self, x_m: float, y_m: float) -> FrictionPatch | None:
        """The patch that sets mu at one point, or ``None`` where the default applies."""
        x = check_scalar("x_m", x_m, unit="m")
        y = check_scalar("y_m", y_m, unit="m")
        i = int(self.patch_index(x, y))
        return None if i < 0 else self.patches[i]

    def min_mu_within(self, x_m: ArrayLike, y_m: ArrayLike, radius_m: float) -> NDArray:
        """A conservative (lowest) mu over the disc of ``radius_m`` around each point.

        The result is the smallest mu of every patch whose polygon comes within ``radius_m`` of
        the point, and of the default unless the whole disc lies inside one single patch. It is
        never above the true mu anywhere in the disc (it may be below it where patches overlap).

        Args:
            x_m: x of the centres (m), broadcast with ``y_m``.
            y_m: y of the centres (m).
            radius_m: Radius of the disc (m, >= 0), e.g. the foot's half-diagonal plus a margin.
        """
        x, y = broadcast_xy(x_m, y_m)
        r = check_scalar("radius_m", radius_m, 0.0, unit="m")
        result = np.full(x.shape, math.inf)
        default_excluded = np.zeros(x.shape, dtype=bool)
        for patch in self.patches:
            v = patch.vertices
            edge = _edge_distance(v, x, y)
            inside = _inside(v, x, y)
            near = inside | (edge <= r + BOUNDARY_TOLERANCE_M)
            result = np.where(near, np.minimum(result, patch.mu), result)
            default_excluded |= inside & (edge >= r)
        return np.where(default_excluded, result, np.minimum(result, self.default_mu))

    def regions_for(self, box: Box) -> tuple[FrictionPatch, ...]:
        """The patches whose polygon overlaps ``box`` with a positive area, in layering order."""
        if not isinstance(box, Box):
            raise ParameterError("box", box, "a terrain Box")
        return tuple(p for p in self.patches if _clipped_area(p.vertices, box) > 0.0)


# ---------------------------------------------------------------------------- geometry helpers
def _inside(v: NDArray, x: NDArray, y: NDArray) -> NDArray[np.bool_]:
    """Even-odd (crossing number) point-in-polygon test, vectorised over points."""
    inside = np.zeros(x.shape, dtype=bool)
    for (ax, ay), (bx, by) in zip(v, np.roll(v, -1, axis=0), strict=True):
        straddles = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = ax + (bx - ax) * (y - ay) / (by - ay)
        inside ^= straddles & (x < x_cross)
    return inside


def _edge_distance(v: NDArray, x: NDArray, y: NDArray) -> NDArray:
    """Distance from points to the polygon's boundary (its edges), vectorised (m)."""
    best = np.full(x.shape, math.inf)
    for (ax, ay), (bx, by) in zip(v, np.roll(v, -1, axis=0), strict=True):
        dx, dy = bx - ax, by - ay
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        best = np.minimum(best, np.hypot(x - (ax + t * dx), y - (ay + t * dy)))
    return best


def _cross(o: NDArray, a: NDArray, b: NDArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _segments_touch(p1: NDArray, p2: NDArray, q1: NDArray, q2: NDArray) -> bool:
    """Whether the closed segments p1p2 and q1q2 share a point."""
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True

    def on(a: NDArray, b: NDArray, c: NDArray, d: float) -> bool:
        return (
            d == 0
            and min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and (min(a[1], b[1]) <= c[1] <= max(a[1], b[1]))
        )

    return on(q1, q2, p1, d1) or on(q1, q2, p2, d2) or on(p1, p2, q1, d3) or on(p1, p2, q2, d4)


def _polygon_area(v: NDArray) -> float:
    """Unsigned shoelace area (m^2)."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _check_simple_polygon(name: str, v: NDArray) -> None:
    """Refuse zero-length edges, self-intersections and zero area."""
    n = len(v)
    nxt = np.roll(v, -1, axis=0)
    for i in range(n):
        if np.array_equal(v[i], nxt[i]):
            raise ParameterError(
                name, v.tolist(), "distinct consecutive vertices", f"vertex {i} repeats"
            )
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # adjacent through the closing edge
            if _segments_touch(v[i], nxt[i], v[j], nxt[j]):
                raise ParameterError(
                    name, v.tolist(), "a simple polygon", f"edges {i} and {j} intersect"
                )
    area = _polygon_area(v)
    if area < MIN_POLYGON_AREA_M2:
        raise ParameterError(
            name, v.tolist(), f"a polygon of area >= {MIN_POLYGON_AREA_M2:g} m^2", f"area {area:g}"
        )


def _clipped_area(v: NDArray, box: Box) -> float:
    """Area of the polygon clipped to the box (Sutherland-Hodgman; infinite sides skipped)."""
    poly = [tuple(p) for p in v]
    planes = [  # (axis, bound, keep points with coordinate >= bound if sign > 0)
        (0, box.x_min_m, 1.0),
        (0, box.x_max_m, -1.0),
        (1, box.y_min_m, 1.0),
        (1, box.y_max_m, -1.0),
    ]
    for axis, bound, sign in planes:
        if math.isinf(bound) or not poly:
            continue
        out: list[tuple[float, float]] = []
        for k, cur in enumerate(poly):
            prev = poly[k - 1]
            cur_in = sign * (cur[axis] - bound) >= 0
            prev_in = sign * (prev[axis] - bound) >= 0
            if cur_in != prev_in:
                t = (bound - prev[axis]) / (cur[axis] - prev[axis])
                out.append(tuple(p + t * (c - p) for p, c in zip(prev, cur, strict=True)))  # type: ignore[arg-type]
            if cur_in:
                out.append(cur)
        poly = out
    return _polygon_area(np.array(poly)) if len(poly) >= 3 else 0.0
