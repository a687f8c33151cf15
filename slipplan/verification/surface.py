"""The ground a joint trajectory is verified on: a terrain and its friction, one typed value.

:class:`Surface` replaces the ad-hoc ``(terrain, friction)`` pair; :meth:`Surface.of` still
takes what :func:`~slipplan.verification.verify.verify` always took (a mu, a friction map, or
that pair) and turns it into a Surface.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from numpy.typing import ArrayLike, NDArray

from slipplan._validate import check_scalar
from slipplan.errors import ParameterError
from slipplan.terrain import Flat, FrictionMap

__all__ = ["FLAT", "FrictionLike", "Surface", "TerrainLike", "describe"]

#: The default terrain: level ground at z = 0.
FLAT = Flat()


@runtime_checkable
class TerrainLike(Protocol):
    """Anything with vectorised ``height(x_m, y_m)`` (m) and ``normal(x_m, y_m)`` (..., 3)."""

    def height(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray: ...
    def normal(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray: ...


@runtime_checkable
class FrictionLike(Protocol):
    """Anything with a vectorised coefficient of friction ``mu(x_m, y_m)`` (> 0)."""

    def mu(self, x_m: ArrayLike, y_m: ArrayLike) -> NDArray: ...


def _is_mu(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _constant_mu(mu: float) -> FrictionMap:
    """A friction map of one coefficient (validated under the name ``mu``)."""
    return FrictionMap(check_scalar("mu", mu, 0.0, None, low_inclusive=False))


def describe(terrain: TerrainLike, friction: FrictionLike) -> str:
    """A readable name of a surface: ``"flat, mu 0.5"``, ``"plane, mu 0.9 (1 patch: ice mu
    0.25)"`` (the terrain's kind and the friction's default mu and patches, not class names)."""
    kind = type(terrain).__name__.lower()
    default = getattr(friction, "default_mu", None)
    text = f"{kind}, " + (f"mu {default:g}" if default is not None else type(friction).__name__)
    patches = getattr(friction, "patches", ())
    if patches:
        named = ", ".join(f"{p.name} mu {p.mu:g}" for p in patches)
        text += f" ({len(patches)} patch{'es' if len(patches) > 1 else ''}: {named})"
    return text


@dataclass(frozen=True)
class Surface:
    """A terrain and the friction on it.

    Attributes:
        terrain: The ground (:class:`TerrainLike`, e.g. any :class:`~slipplan.terrain.Terrain`).
        friction: The coefficient of friction over it (:class:`FrictionLike`, e.g. a
            :class:`~slipplan.terrain.FrictionMap`).
        description: How reports name it; default :func:`describe`'s (``"flat, mu 0.5"``).
    """

    terrain: TerrainLike
    friction: FrictionLike
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.terrain, TerrainLike):
            raise ParameterError(
                "surface.terrain", self.terrain, "a terrain with height() and normal()"
            )
        if not isinstance(self.friction, FrictionLike):
            raise ParameterError(
                "surface.friction", self.friction, "a mu > 0 or a FrictionMap with mu()"
            )
        if not self.description:
            object.__setattr__(self, "description", describe(self.terrain, self.friction))

    @classmethod
    def of(cls, surface: Any) -> Surface:
        """A Surface from a Surface, a mu (level ground at z = 0), a friction map (level
        ground, or the map's own terrain when it has ``height``/``normal``), or a
        ``(terrain, friction or mu)`` pair.

        Raises:
            ParameterError: Anything else, or a mu that is not finite and > 0.
        """
        if isinstance(surface, Surface):
            return surface
        if _is_mu(surface):
            return cls(FLAT, _constant_mu(float(surface)))
        if isinstance(surface, tuple | list) and len(surface) == 2:
            terrain, friction = surface
            if not isinstance(terrain, TerrainLike):
                raise ParameterError("surface[0]", terrain, "a terrain with height() and normal()")
            if _is_mu(friction):
                return cls(terrain, _constant_mu(float(friction)))
            if not isinstance(friction, FrictionLike):
                raise ParameterError("surface[1]", friction, "a mu > 0 or a FrictionMap with mu()")
            return cls(terrain, friction)
        if isinstance(surface, FrictionLike):
            return cls(surface if isinstance(surface, TerrainLike) else FLAT, surface)
        valid = "a Surface, a friction coefficient > 0, a FrictionMap, or a (terrain, mu) pair"
        raise ParameterError("surface", surface, valid)
