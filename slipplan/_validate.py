"""Input validation helpers shared by every module (internal).

Each helper raises :class:`~slipplan.errors.ParameterError` naming the parameter, the value and
the valid range. They accept scalars and arrays; arrays are checked element-wise and the first
offending element is reported.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from slipplan.errors import ParameterError


def as_float_array(name: str, value: Any, shape: tuple[int | None, ...] | None = None) -> NDArray:
    """Convert ``value`` to a finite float64 array, optionally checking its trailing shape.

    Args:
        name: Parameter name for the error message.
        value: Scalar or array-like.
        shape: Required trailing shape; ``None`` entries match any size.

    Raises:
        ParameterError: Not numeric, not finite, or of the wrong shape.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, value, "a number or an array of numbers") from exc
    if shape is not None:
        tail = arr.shape[arr.ndim - len(shape) :] if arr.ndim >= len(shape) else None
        if tail is None or any(s is not None and s != t for s, t in zip(shape, tail, strict=True)):
            want = "(..., " + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ParameterError(name, f"<array shape {arr.shape}>", f"an array of shape {want}")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0] if arr.ndim else arr
        raise ParameterError(name, float(bad), "finite values (no NaN or infinity)")
    return arr


def check_range(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    unit: str = "",
) -> NDArray:
    """Check that every element of ``value`` is finite and inside ``[low, high]``.

    Open ends are chosen with ``low_inclusive`` / ``high_inclusive``; ``None`` means unbounded.

    Returns:
        The value as a float64 array.
    """
    arr = as_float_array(name, value)
    ok = np.ones(arr.shape, dtype=bool)
    if low is not None:
        ok &= arr >= low if low_inclusive else arr > low
    if high is not None:
        ok &= arr <= high if high_inclusive else arr < high
    if not np.all(ok):
        bad = float(arr[~ok].flat[0]) if arr.ndim else float(arr)
        raise ParameterError(name, bad, _describe(low, high, low_inclusive, high_inclusive, unit))
    return arr


def check_scalar(
    name: str, value: Any, low: float | None = None, high: float | None = None, **kwargs: Any
) -> float:
    """Like :func:`check_range` for one number; returns a Python float."""
    arr = check_range(name, value, low, high, **kwargs)
    if arr.ndim != 0:
        raise ParameterError(name, value, "a single number")
    return float(arr)


def check_positive(name: str, value: Any) -> float:
    """``value`` as a float, which must be finite and > 0.

    Raises:
        ParameterError: Naming ``name``, the value and the range "a finite value > 0".
    """
    number = float(value)
    if not (math.isfinite(number) and number > 0):
        raise ParameterError(name, number, "a finite value > 0")
    return number


def _describe(
    low: float | None, high: float | None, low_inc: bool, high_inc: bool, unit: str
) -> str:
    u = f" {unit}" if unit else ""
    if low is not None and high is not None:
        lb = "[" if low_inc else "("
        hb = "]" if high_inc else ")"
        return f"a finite value in {lb}{low:g}, {high:g}{hb}{u}"
    if low is not None:
        return f"a finite value {'>=' if low_inc else '>'} {low:g}{u}"
    if high is not None:
        return f"a finite value {'<=' if high_inc else '<'} {high:g}{u}"
    return "a finite value"
