"""Validation at the boundary.

Every public constructor and solver checks its input with these helpers, so that bad
input is refused with a ``ValueError`` that names the parameter and its allowed range,
before anything reaches numpy, scipy or gmsh.
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np


def _is_real(value) -> bool:
    return isinstance(value, (Real, np.floating, np.integer)) and not isinstance(value, bool)


def real(name: str, value, *, low=None, high=None, low_open=False, high_open=False) -> float:
    """Return ``value`` as a finite float in the given range, or raise ``ValueError``.

    ``low``/``high`` are inclusive bounds unless ``low_open``/``high_open`` is set.
    """
    if not _is_real(value):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        raise ValueError(f"{name} must be {range_text(low, high, low_open, high_open)}, got {value!r}")
    if high is not None and (value > high or (high_open and value == high)):
        raise ValueError(f"{name} must be {range_text(low, high, low_open, high_open)}, got {value!r}")
    return value


def positive(name: str, value) -> float:
    """A finite float > 0."""
    return real(name, value, low=0.0, low_open=True)


def nonnegative(name: str, value) -> float:
    """A finite float >= 0."""
    return real(name, value, low=0.0)


def integer(name: str, value, *, low=None, high=None) -> int:
    """An integer in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, (Integral, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer {range_text(low, high)}, got {value!r}")
    return value


def choice(name: str, value, allowed) -> str:
    """One of a fixed set of strings."""
    allowed = tuple(allowed)
    # compare member by member, of the member's type: ``in`` would let a one-element numpy
    # array through (``array(['roller']) == 'roller'`` is truthy) and later string
    # comparisons with it would return arrays
    if not any(isinstance(value, type(a)) and value == a for a in allowed):
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def finite_array(name: str, value, *, shape=None, dtype=np.float64) -> np.ndarray:
    """A float64 array with no NaN or infinity; ``shape`` may use ``None`` for any size."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of real numbers") from None
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite values")
    return arr


def range_text(low, high, low_open=False, high_open=False, fmt="", unbounded="a real number") -> str:
    """``"in [0, 1)"``, ``"> 0"``, ...: the allowed range for an error message; ``fmt`` is
    the format spec of the bounds (e.g. ``"g"``)."""
    if low is not None and high is not None:
        return f"in {'(' if low_open else '['}{low:{fmt}}, {high:{fmt}}{')' if high_open else ']'}"
    if low is not None:
        return f"{'>' if low_open else '>='} {low:{fmt}}"
    if high is not None:
        return f"{'<' if high_open else '<='} {high:{fmt}}"
    return unbounded





def folder(name: str, path) -> str:
    """Create the output folder ``path`` (and parents) or raise ``ValueError`` naming it."""
    import os

    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{name}: the folder {str(path)!r} cannot be created ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK):
        raise ValueError(f"{name}: the folder {str(path)!r} is not writable")
    return path
