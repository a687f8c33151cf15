"""Typed, range-checked reading of TOML tables for problem files (internal).

Every error is a :class:`~slipplan.errors.ProblemFileError` naming the file, the dotted key,
the value and the valid range.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from slipplan.errors import ParameterError, ProblemFileError

T = TypeVar("T")


class Reader:
    """Typed, range-checked access to one file's tables."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, key: str, detail: str) -> ProblemFileError:
        return ProblemFileError(str(self.path), key, detail)

    def table(self, data: Any, key: str, allowed: set[str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.error(key, f"value {data!r} is invalid: expected a table")
        unknown = sorted(set(data) - allowed)
        if unknown:
            where = f"{key}.{unknown[0]}" if key else unknown[0]
            raise self.error(where, f"unknown key; valid keys here: {', '.join(sorted(allowed))}")
        return data

    def number(
        self,
        tbl: dict,
        key: str,
        prefix: str,
        default: float | None,
        *,
        low: float | None = None,
        high: float | None = None,
        low_open: bool = False,
    ) -> float | None:
        name = f"{prefix}.{key}"
        if key not in tbl:
            return default
        value = tbl[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"value {value!r} is invalid: expected a number")
        value = float(value)
        ok = math.isfinite(value)
        ok = ok and (low is None or (value > low if low_open else value >= low))
        ok = ok and (high is None or value <= high)
        if not ok:
            lo = "-inf" if low is None else f"{low:g}"
            hi = "inf" if high is None else f"{high:g}"
            bracket = "(" if low_open or low is None else "["
            raise self.error(
                name, f"value {value!r} is invalid: expected a finite value in {bracket}{lo}, {hi}]"
            )
        return value

    def num(self, tbl: dict, key: str, prefix: str, default: float, **bounds: Any) -> float:
        """Like :meth:`number` with a default: always a float."""
        value = self.number(tbl, key, prefix, default, **bounds)
        return default if value is None else value

    def integer(self, tbl: dict, key: str, prefix: str, low: int, high: int) -> int | None:
        if key not in tbl:
            return None
        value = tbl[key]
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.error(
                f"{prefix}.{key}",
                f"value {value!r} is invalid: expected an integer in [{low}, {high}]",
            )
        return value

    def choice(self, tbl: dict, key: str, prefix: str, default: str, options: tuple) -> str:
        value = tbl.get(key, default)
        if value not in options:
            valid = " or ".join(repr(o) for o in options)
            raise self.error(f"{prefix}.{key}", f"value {value!r} is invalid: expected {valid}")
        return value

    def flag(self, tbl: dict, key: str, prefix: str, default: bool) -> bool:
        value = tbl.get(key, default)
        if not isinstance(value, bool):
            raise self.error(f"{prefix}.{key}", f"value {value!r} is invalid: expected true/false")
        return value

    def vector(
        self, tbl: dict, key: str, prefix: str, size: int | None, default: Any = None
    ) -> Any:
        if key not in tbl:
            return default
        value = tbl[key]
        ok = (
            isinstance(value, list)
            and (size is None or len(value) == size)
            and all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in value
            )
        )
        if not ok or (size is None and not value):
            want = f"{size} numbers" if size else "a non-empty list of numbers"
            raise self.error(f"{prefix}.{key}", f"value {value!r} is invalid: expected {want}")
        return tuple(float(v) for v in value)

    def wrap(self, prefix: str, build: Callable[..., T], *args: Any) -> T:
        """Run ``build(*args)``, turning its ParameterError into a ProblemFileError."""
        try:
            return build(*args)
        except ParameterError as exc:
            key = exc.name if "." in exc.name or not prefix else f"{prefix}.{exc.name}"
            raise self.error(key, f"value {exc.value!r} is invalid: expected {exc.valid}") from exc
