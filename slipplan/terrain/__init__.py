"""Terrain family: height fields with normals (numeric and CasADi) and friction maps.

* :class:`Terrain` — the abstract base (height, normal, bounds, foothold regions).
* :class:`Flat`, :class:`Plane` — level ground and an inclined plane.
* :class:`Steps` — stairs along x (exact numerically, smoothed in CasADi).
* :class:`HeightMap` — a grid of heights (CSV or ``.npy``), cubic B-spline interpolated.
* :class:`FrictionMap`, :class:`FrictionPatch` — mu over the terrain.
* :class:`Box` — an axis-aligned foothold region.
"""

from slipplan.terrain.base import Box, Terrain
from slipplan.terrain.flat import Flat
from slipplan.terrain.friction import FrictionMap, FrictionPatch
from slipplan.terrain.heightmap import HeightMap
from slipplan.terrain.plane import Plane
from slipplan.terrain.steps import Steps

__all__ = [
    "Box",
    "Flat",
    "FrictionMap",
    "FrictionPatch",
    "HeightMap",
    "Plane",
    "Steps",
    "Terrain",
]
