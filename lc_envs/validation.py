"""Argument checks shared by the environments, tasks and controllers.

Every error names the argument and the accepted range, so that a wrong keyword in
``gym.make(..., **kwargs)`` or a wrong gain reads as what it is. Numbers must be numbers:
strings such as ``"0.2"`` and booleans (``True`` would read as 1) are rejected, not converted.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

__all__ = ["as_integer", "as_matrix_spd", "as_scalar", "as_vector", "check_keys", "numeric_array"]


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def numeric_array(value: Any, name: str, what: str) -> np.ndarray:
    """``value`` as a float array, rejecting strings, booleans and anything not numeric."""
    try:  # strings and booleans would convert; they are not numbers here
        arr = np.asarray(None if isinstance(value, (str, bytes, bool)) else value)
    except ValueError:  # ragged sequences
        arr = np.asarray(None)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return arr.astype(float)


def as_scalar(value: Any, name: str, *, low: float | None = None, high: float | None = None,
              low_inclusive: bool = True) -> float:
    """A finite float inside [low, high] (or (low, high] with ``low_inclusive=False``)."""
    if not _is_number(value):
        raise ValueError(f"{name} must be a number, got {value!r}")
    out = float(value)
    _check_range(np.array([out]), name, low, high, low_inclusive)
    return out


def as_integer(value: Any, name: str, *, low: int, high: int | None = None) -> int:
    """An integer in [low, high] (a float with an integer value is accepted, a boolean is not)."""
    if (not _is_number(value) or not float(value).is_integer() or value < low
            or (high is not None and value > high)):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    return int(value)


def as_vector(value: Any, n: int, name: str, *, low: float | None = None, high: float | None = None,
              low_inclusive: bool = True) -> np.ndarray:
    """A finite float array of shape (n,), from a scalar (broadcast) or a length-n sequence."""
    arr = numeric_array(value, name, f"a number or a sequence of {n} numbers")
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a number or have {n} entries, got shape {arr.shape}")
    _check_range(arr, name, low, high, low_inclusive)
    return arr


def as_matrix_spd(value: Any, n: int, name: str) -> np.ndarray:
    """A symmetric positive definite n x n matrix, from a scalar, a diagonal or a full matrix."""
    arr = numeric_array(value, name, f"a positive number, {n} positive numbers or an {n}x{n} matrix")
    if arr.ndim <= 1:
        return np.diag(as_vector(arr, n, name, low=0.0, low_inclusive=False))
    if arr.shape != (n, n) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a positive number, {n} positive numbers or an {n}x{n} matrix")
    if not np.allclose(arr, arr.T) or np.linalg.eigvalsh(0.5 * (arr + arr.T)).min() <= 0:
        raise ValueError(f"{name} must be symmetric positive definite")
    return arr


def check_keys(given: Mapping[str, Any] | Iterable[str], accepted: Iterable[str], what: str) -> None:
    """Raise TypeError naming unknown keys and listing the accepted ones."""
    accepted = list(accepted)
    unknown = sorted(set(given) - set(accepted))
    if unknown:
        raise TypeError(f"unknown {what}: {', '.join(map(repr, unknown))}; accepted: {', '.join(sorted(accepted))}")


def _check_range(arr: np.ndarray, name: str, low: float | None, high: float | None, low_inclusive: bool) -> None:
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if low is not None:
        bad = arr < low if low_inclusive else arr <= low
        if np.any(bad):
            bound = f">= {low}" if low_inclusive else f"> {low}"
            raise ValueError(f"{name} must be {bound}" + (f" and <= {high}" if high is not None else "")
                             + f", got {arr.tolist() if arr.size > 1 else float(arr[0])}")
    if high is not None and np.any(arr > high):
        raise ValueError(f"{name} must be <= {high}, got {arr.tolist() if arr.size > 1 else float(arr[0])}")
