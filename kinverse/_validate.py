"""Argument checks shared by every layer of kinverse: the one place user input is validated.

Each check converts a value once, at the boundary, to the form the algorithms use (float64
arrays, Python floats and ints, rigid transforms) or raises a kinverse exception that names
the argument and says what was expected. Which exception class a mistake gets is stated in
``docs/errors.md``: a bad argument of a call is an :class:`~kinverse.exceptions.InputError`
unless the caller passes another class (a robot description raises ``ModelError``).

This module imports nothing from kinverse but the exceptions, so every module may use it.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import InputError

FloatArray = NDArray[np.float64]

#: Largest deviation from orthonormality accepted for a rotation given by a user.
ROTATION_TOLERANCE = 1e-6


def _shape_text(shape: tuple[object, ...]) -> str:
    # Free lengths (-1) are named n, or m, n when there are two (a matrix), or n1, n2, ... (not all equal).
    free = sum(1 for d in shape if d is not Ellipsis and d == -1)
    letters = iter(["n"] if free == 1 else ["m", "n"] if free == 2 else [f"n{i}" for i in range(1, free + 1)])
    return "(" + ", ".join("..." if d is Ellipsis else next(letters) if d == -1 else str(d) for d in shape) \
        + ("," if len(shape) == 1 else "") + ")"


def _shape_ok(actual: tuple[int, ...], shape: tuple[object, ...]) -> bool:
    if shape and shape[0] is Ellipsis:
        tail = shape[1:]
        return len(actual) >= len(tail) and _shape_ok(actual[len(actual) - len(tail):], tail)
    return len(actual) == len(shape) and all(d == -1 or d == a for a, d in zip(actual, shape))


def real_array(value: object, name: str, shape: tuple[object, ...] | None = None, *,
               error: type[Exception] = InputError, finite: bool = True) -> FloatArray:
    """``value`` as a float64 array, or a clear error naming the argument (internal helper).

    Refuses what ``np.asarray(value, dtype=float)`` would turn into a crash from inside
    numpy or into a silently wrong number: None, text, mappings, ragged sequences,
    complex numbers (their imaginary part would be dropped), booleans and objects.

    Args:
        value: What the caller passed.
        name: The argument, as the message should name it.
        shape: Expected shape; ``...`` first for any leading axes, ``-1`` for any length.
        error: The kinverse exception class to raise.
        finite: Whether NaN and infinite values are refused.

    Returns:
        A float64 array (a new one unless ``value`` already is a float64 array).
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        arr = value
    else:
        if value is None or isinstance(value, (str, bytes, dict, set)):
            raise error(f"{name} must be real numbers, got {type(value).__name__}")
        try:
            raw = np.asarray(value)
        except (ValueError, TypeError):
            raise error(f"{name} must be real numbers in a regular (non-ragged) array") from None
        if raw.dtype.kind not in "iuf":
            kind = {"b": "booleans", "c": "complex numbers", "O": "objects", "U": "text", "S": "bytes"}
            raise error(f"{name} must be real numbers, got {kind.get(raw.dtype.kind, raw.dtype.name)}")
        arr = raw.astype(np.float64)
    if shape is not None and not _shape_ok(arr.shape, shape):
        raise error(f"{name} must have shape {_shape_text(shape)}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise error(f"{name} contains NaN or infinite values")
    return arr


def loose_floats(value: object) -> FloatArray | None:
    """``value`` as floats for a fast path, or None when only the full checks can word its problem
    (ragged, text, complex, boolean or object values)."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        return None
    return arr.astype(float, copy=False) if arr.dtype.kind in "iuf" else None


def real_scalar(value: object, name: str, *, error: type[Exception] = InputError,
                finite: bool = True) -> float:
    """``value`` as a float, or a clear error naming the argument (internal helper).

    Accepts Python and numpy real numbers (and 0-d or one-element arrays of them);
    refuses booleans, text, None, complex numbers and arrays of other sizes.
    """
    if isinstance(value, (float, int)) and not isinstance(value, bool):
        out = float(value)
    else:
        arr = real_array(value, name, error=error, finite=False)
        if arr.size != 1:
            raise error(f"{name} must be a single number, got an array of shape {arr.shape}")
        out = float(arr.reshape(()))
    if math.isnan(out):
        raise error(f"{name} must be a number, got NaN")
    if finite and math.isinf(out):
        raise error(f"{name} must be a finite number, got {out}")
    return out


def positive_scalar(value: object, name: str, *, error: type[Exception] = InputError,
                    allow_zero: bool = False) -> float:
    """``value`` as a positive (or, with ``allow_zero``, non-negative) finite float, or a clear
    error naming the argument (internal helper; put the unit in ``name``, e.g. "dt [s]")."""
    out = real_scalar(value, name, error=error)
    if out < 0 or (out == 0 and not allow_zero):
        raise error(f"{name} must be {'non-negative' if allow_zero else 'positive'} and finite, got {value!r}")
    return out


def as_rotation(R: ArrayLike, name: str = "rotation") -> FloatArray:
    """Check that ``R`` is a (3, 3) rotation and return it as a new float array.

    Raises:
        InputError: if the shape is wrong, a value is not finite, or ``R`` is not
            orthonormal with determinant +1 (within :data:`ROTATION_TOLERANCE`).
    """
    R = np.array(real_array(R, name, finite=False))
    if R.shape != (3, 3):
        raise InputError(f"{name} must have shape (3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InputError(f"{name} contains NaN or infinite values")
    deviation = float(np.abs(R @ R.T - np.eye(3)).max())
    if deviation > ROTATION_TOLERANCE or np.linalg.det(R) < 0:
        raise InputError(
            f"{name} is not a rotation matrix (|R R^T - I| = {deviation:.3g}, "
            f"det = {np.linalg.det(R):.6g}; expected orthonormal with det +1)"
        )
    return R


def as_pose(T: ArrayLike, name: str = "pose") -> FloatArray:
    """Check that ``T`` is a (4, 4) rigid transform and return it as a new float array.

    Raises:
        InputError: if the shape is wrong, a value is not finite, the last row is not
            (0, 0, 0, 1), or the rotation block is not a rotation.
    """
    T = np.array(real_array(T, name, finite=False))
    if T.shape != (4, 4):
        raise InputError(f"{name} must be a (4, 4) homogeneous transform, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise InputError(f"{name} contains NaN or infinite values")
    if np.abs(T[3] - (0.0, 0.0, 0.0, 1.0)).max() > 1e-12:
        raise InputError(f"{name} must have last row (0, 0, 0, 1), got {T[3]}")
    as_rotation(T[:3, :3], f"rotation block of {name}")
    return T


def positive_int(value: object, name: str, *, minimum: int = 1, error: type[Exception] = InputError) -> int:
    """``value`` as a Python int of at least ``minimum``, or a clear error naming the argument.

    Accepts Python and numpy integers (and integral floats such as ``5.0``); refuses booleans,
    fractions, NaN, text and None.
    """
    if isinstance(value, bool) or value is None:
        raise error(f"{name} must be an integer >= {minimum}, got {value!r}")
    if isinstance(value, numbers.Integral):
        out = int(value)
    elif isinstance(value, numbers.Real) and math.isfinite(float(value)) and float(value).is_integer():
        out = int(float(value))
    else:
        raise error(f"{name} must be an integer >= {minimum}, got {value!r}")
    if out < minimum:
        raise error(f"{name} must be an integer >= {minimum}, got {out}")
    return out


def as_poses(T: ArrayLike, name: str = "poses") -> FloatArray:
    """Check that ``T`` is a batch of rigid transforms, shape (..., 4, 4), and return a new array.

    Raises:
        InputError: as :func:`check_rigid`, or for a wrong shape.
    """
    T = np.array(real_array(T, name, (..., 4, 4), finite=False))
    check_rigid(T, name)
    return T


def check_rigid(T: FloatArray, name: str) -> None:
    """Refuse a float array (..., 4, 4) unless every entry is a rigid transform; no copy.

    Raises:
        InputError: if a value is not finite, a last row is not (0, 0, 0, 1), or a rotation
            block is not a rotation (|R Rᵀ - I| above ROTATION_TOLERANCE, or det R < 0); the
            message names the first bad index.
    """
    if not T.size:
        return
    if not np.all(np.isfinite(T)):
        raise InputError(f"{name} contains NaN or infinite values")
    if np.abs(T[..., 3, :] - (0.0, 0.0, 0.0, 1.0)).max() > 1e-12:
        raise InputError(f"{name} must have last rows (0, 0, 0, 1)")
    R = T[..., :3, :3]
    if R.ndim == 3 and np.array_equal(R, np.broadcast_to(R[0], R.shape)):
        R = R[:1]  # one rotation held over a path: checking it once suffices
    deviation = np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max(axis=(-1, -2))
    # The determinant written out: numpy's LU per 3x3 matrix costs several times more, which
    # shows on path files of a million samples.
    det = (R[..., 0, 0] * (R[..., 1, 1] * R[..., 2, 2] - R[..., 1, 2] * R[..., 2, 1])
           - R[..., 0, 1] * (R[..., 1, 0] * R[..., 2, 2] - R[..., 1, 2] * R[..., 2, 0])
           + R[..., 0, 2] * (R[..., 1, 0] * R[..., 2, 1] - R[..., 1, 1] * R[..., 2, 0]))
    bad = (deviation > ROTATION_TOLERANCE) | (det < 0)
    if np.any(bad):
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"{name}{list(index)} is not a rigid transform (rotation block not orthonormal "
                         f"with det +1, |R R^T - I| = {float(deviation[index]):.3g})")


#: Half-width of the window an unlimited joint is sampled over: [rad] for revolute joints
#: (one full turn, -pi..pi), [m] for prismatic ones (a length, not an angle).
UNLIMITED_REVOLUTE_HALF_RANGE = math.pi
UNLIMITED_PRISMATIC_HALF_RANGE = 1.0


def sampling_window(lower: ArrayLike, upper: ArrayLike, prismatic: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The finite box (lo (n,), hi (n,)) that :func:`sample_within_limits` draws from.

    A finite limit is kept. A joint without limits gets [-h, h], h = pi rad for a revolute
    joint and 1 m for a prismatic one; a joint limited on one side only gets a window of
    width 2 h from its finite limit.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    half = np.where(np.asarray(prismatic, dtype=bool), UNLIMITED_PRISMATIC_HALF_RANGE, UNLIMITED_REVOLUTE_HALF_RANGE)
    lo = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper - 2.0 * half, -half))
    hi = np.where(np.isfinite(upper), upper, np.where(np.isfinite(lower), lower + 2.0 * half, half))
    return lo, hi


def sample_within_limits(lower: ArrayLike, upper: ArrayLike, prismatic: ArrayLike, rng: np.random.Generator,
                         count: int) -> FloatArray:
    """``count`` configurations (count, n) drawn uniformly within the joint limits.

    The one rule for sampling joints, unlimited ones included (see :func:`sampling_window`):
    configuration i is ``lo + (hi - lo) * u_i`` with ``u = rng.random((count, n))``.

    Args:
        lower, upper: Joint limits (n,) [rad or m]; infinite where a joint has none.
        prismatic: Which joints (n,) are prismatic.
        rng: The random generator (its state advances by count * n doubles).
        count: Number of configurations.
    """
    lo, hi = sampling_window(lower, upper, prismatic)
    return lo + (hi - lo) * rng.random((count, lo.size))
