"""Validation at the boundary.

Every public constructor and solver checks its input with these helpers, so that bad
input is refused with a ``ValueError`` that names the parameter and its allowed range,
before anything reaches numpy, scipy or gmsh.
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np


#: The largest force magnitude accepted (any force unit): solvers form squares of forces
#: (norms, energies), which overflow beyond about 1e154 (a load of 1e300 left NaN in
#: results); 1e100 keeps a wide margin and any physical scale.
MAX_FORCE = 1e100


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


def boolean(name: str, value) -> bool:
    """``True`` or ``False`` (also numpy's): a string such as ``"yes"`` or ``"no"`` is truthy
    and would silently switch an option on."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def instance(name: str, value, types, what: str):
    """``value`` if it is one of ``types``; else a ``ValueError`` naming ``name`` and
    ``what`` was expected (``None`` or a string where a network is expected would
    otherwise end in an AttributeError deep inside)."""
    if not isinstance(value, types):
        raise ValueError(f"{name} must be {what}, got {type(value).__name__}")
    return value


def _all_real(value) -> bool:
    """Every element a real number (no strings, booleans, None, complex)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return True
        if value.dtype.kind != "O":
            return False
        return all(_all_real(v) for v in value.flat)
    if isinstance(value, (list, tuple)):
        return all(_all_real(v) for v in value)
    return _is_real(value)


def finite_array(name: str, value, *, shape=None, dtype=np.float64, limit=None, allow_nan=False) -> np.ndarray:
    """A float64 array with no NaN or infinity; ``shape`` may use ``None`` for any size.

    Only real numbers are coordinates: strings (``"0"``) and booleans (``[True]``), which
    numpy would convert to floats, are refused.  ``limit``: the largest magnitude allowed
    (coordinates whose squares must stay finite); ``allow_nan``: NaN (not available) is
    let through, infinities are not.
    """
    if not _all_real(value):
        raise ValueError(f"{name} must be an array of real numbers (not strings, booleans or None), "
                         f"got {_short(value)}")
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of real numbers (a rectangular one)") from None
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    bad = ~np.isfinite(arr)
    if allow_nan:
        bad &= ~np.isnan(arr)
    if np.any(bad):
        raise ValueError(f"{name} must contain only finite values")
    if limit is not None and arr.size and np.nanmax(np.abs(arr)) > limit:
        raise ValueError(f"{name} must lie within +-{limit:g}, got a magnitude of {np.nanmax(np.abs(arr)):.3g}")
    return arr


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def index_array(name: str, value, n: int, *, shape=None) -> np.ndarray:
    """An integer array of indices into ``n`` items (``0 <= i < n``); ``shape`` as for
    :func:`finite_array`."""
    arr = np.asarray(value)
    if arr.size == 0:
        arr = arr.astype(np.int64)
    if arr.dtype.kind not in "iu":
        raise ValueError(f"{name} must be an integer array of indices, got dtype {arr.dtype}")
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise ValueError(f"{name} must index 0..{n - 1}, got values {arr.min()}..{arr.max()}")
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

    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"{name} must be a folder path (a str or Path), got {type(path).__name__}")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{name}: the folder {str(path)!r} cannot be created ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK):
        raise ValueError(f"{name}: the folder {str(path)!r} is not writable")
    return path
