"""Terrain family: height fields with normals (numeric and CasADi) and friction maps.

* :class:`Terrain` — the abstract base (height, normal, bounds, foothold regions).
* :class:`Flat`, :class:`Plane` — level ground and an inclined plane.
* :class:`FrictionMap`, :class:`FrictionPatch` — mu over the terrain.
* :class:`Box` — an axis-aligned foothold region.
"""

from slipplan.terrain.base import Box, Terrain
from slipplan.terrain.flat import Flat
from slipplan.terrain.friction import FrictionMap, FrictionPatch
from slipplan.terrain.plane import Plane

__all__ = [
    "Box",
    "Flat",
    "FrictionMap",
    "FrictionPatch",
    "Plane",
    "Terrain",
]
