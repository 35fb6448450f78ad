"""Checks of law parameters shared by the law modules (private)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array
from kinverse.exceptions import SolverError

FloatArray = NDArray[np.float64]


def gains(value: ArrayLike, what: str) -> FloatArray:
    """Positive gains, a scalar or (k,), read-only."""
    g = np.array(real_array(value, what, error=SolverError, finite=False))
    if g.ndim > 1 or g.size == 0 or not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise SolverError(f"{what} must be a positive number or a 1-D array of positive numbers, got {value!r}")
    g.setflags(write=False)
    return g


def expand(g: FloatArray, size: int, what: str) -> FloatArray:
    """A scalar gain repeated ``size`` times, or the (size,) gains."""
    if g.ndim == 0:
        return np.full(size, float(g))
    if g.shape != (size,):
        raise SolverError(f"{what} has {g.size} entries but {size} are needed")
    return g


def fmt(g: FloatArray) -> str:
    """Gains for a repr; cheaper than numpy's array repr, which costs tens of microseconds."""
    return repr(g.tolist())


def contiguous(a: ArrayLike) -> FloatArray:
    """A C-contiguous float64 array (no copy when it already is one)."""
    return np.ascontiguousarray(a, dtype=float)
