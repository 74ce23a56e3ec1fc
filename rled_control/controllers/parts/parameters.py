"""Checks of a controller's parameters: gains, vectors and their sizes, with named errors.

Shared by the controllers of this package (the SP-ID law, its desired-current step, the
baselines and their current loop). Every check raises
:class:`~rled_control.errors.InvalidParameterError` naming the parameter, the value and what
is valid; a checked array is returned read-only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rled_control.errors import InvalidParameterError

__all__ = ["as_array", "diagonal_gain", "jsonable", "scalar_gain", "sized", "vector"]


def as_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array (a number or a sequence of numbers)."""
    if isinstance(value, str | bytes):
        raise InvalidParameterError(name, value, "must be a number or a sequence of numbers")
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(
            name, value, "must be a number or a sequence of numbers"
        ) from exc
    return array


def diagonal_gain(name: str, value: Any, allow_zero: bool = False) -> np.ndarray:
    """A diagonal gain: a scalar (times identity), a 1-D diagonal or a diagonal matrix."""
    array = as_array(name, value)
    if array.ndim == 2:
        if array.shape[0] != array.shape[1] or np.any(array - np.diag(np.diag(array))):
            raise InvalidParameterError(
                name, value, "must be diagonal (give a scalar, its diagonal, or a diagonal matrix)"
            )
        array = np.diag(array).copy()
    elif array.ndim > 2:
        raise InvalidParameterError(name, value, f"must be a scalar or 1-D, got {array.shape}")
    if array.size == 0:
        raise InvalidParameterError(name, value, "must not be empty")
    if not np.all(np.isfinite(array)):
        raise InvalidParameterError(name, value, "every entry must be finite")
    if allow_zero:
        if not np.all(array >= 0.0):
            raise InvalidParameterError(name, value, "every entry must be >= 0")
    elif not np.all(array > 0.0):
        raise InvalidParameterError(name, value, "every entry must be > 0 (positive)")
    array.setflags(write=False)
    return array


def scalar_gain(name: str, value: Any) -> float:
    """A positive finite scalar gain."""
    array = as_array(name, value)
    if array.ndim != 0:
        raise InvalidParameterError(name, value, "must be a scalar")
    number = float(array)
    if not (math.isfinite(number) and number > 0.0):
        raise InvalidParameterError(name, value, "must be positive (> 0) and finite")
    return number


def sized(name: str, array: np.ndarray, size: int, what: str) -> np.ndarray:
    """Broadcast a 0-d array to (size,) or check a 1-D array has ``size`` entries."""
    if array.ndim == 0:
        out = np.full(size, float(array))
    elif array.shape == (size,):
        out = np.array(array, dtype=float)
    else:
        raise InvalidParameterError(
            name,
            array.tolist(),
            f"must be a scalar or have {size} entries ({what}), got shape {array.shape}",
        )
    out.setflags(write=False)
    return out


def vector(name: str, value: Any, finite: bool = True) -> np.ndarray:
    """A scalar or 1-D array without NaN (and, with ``finite``, without infinities)."""
    array = as_array(name, value)
    if array.ndim > 1:
        raise InvalidParameterError(name, value, f"must be a scalar or 1-D, got {array.shape}")
    if np.any(np.isnan(array)) or (finite and not np.all(np.isfinite(array))):
        raise InvalidParameterError(name, value, "every entry must be finite")
    array.setflags(write=False)
    return array


def jsonable(value: Any) -> Any:
    """An array as a list (anything else unchanged)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value
