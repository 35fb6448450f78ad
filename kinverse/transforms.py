"""Rotations and homogeneous transforms.

Conventions, kept throughout kinverse:

- A pose is a plain ``(4, 4)`` homogeneous transform ``[[R, p], [0, 0, 0, 1]]``,
  ``R`` a rotation matrix and ``p`` a position in metres.
- Roll-pitch-yaw follows URDF: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (fixed axes
  x, y, z), angles in radians.
- Quaternions are ordered ``wxyz`` (scalar first) and the names say so.
- A rotation vector (axis-angle) ``w`` of shape ``(3,)`` is ``angle * axis``; the
  exponential and logarithm maps of SO(3) convert between it and ``R``.

All functions take and return new arrays; none modifies its arguments.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import InputError

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "transform",
    "translation",
    "invert",
    "rpy_to_matrix",
    "matrix_to_rpy",
    "quaternion_to_matrix",
    "matrix_to_quaternion",
    "so3_exp",
    "so3_log",
    "as_pose",
    "as_rotation",
]

FloatArray = NDArray[np.float64]

#: Largest deviation from orthonormality accepted for a rotation given by a user.
ROTATION_TOLERANCE = 1e-6


def _shape_text(shape: tuple[object, ...]) -> str:
    return "(" + ", ".join("..." if d is Ellipsis else "n" if d == -1 else str(d) for d in shape) \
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


def rot_x(angle: float) -> FloatArray:
    """Rotation about x by ``angle`` [rad], shape (3, 3)."""
    angle = real_scalar(angle, "angle")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> FloatArray:
    """Rotation about y by ``angle`` [rad], shape (3, 3)."""
    angle = real_scalar(angle, "angle")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> FloatArray:
    """Rotation about z by ``angle`` [rad], shape (3, 3)."""
    angle = real_scalar(angle, "angle")
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def transform(rotation: ArrayLike | None = None, position: ArrayLike | None = None) -> FloatArray:
    """Homogeneous transform from a rotation (3, 3) and a position (3,) [m].

    Examples:
        >>> transform(position=[1.0, 2.0, 3.0])[:3, 3]
        array([1., 2., 3.])
    """
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = real_array(rotation, "rotation", (3, 3))
    if position is not None:
        T[:3, 3] = real_array(position, "position", (3,))
    return T


def translation(x: float, y: float, z: float) -> FloatArray:
    """Pure translation by (x, y, z) [m], shape (4, 4)."""
    return transform(position=[real_scalar(v, k) for k, v in (("x", x), ("y", y), ("z", z))])


def invert(T: ArrayLike) -> FloatArray:
    """Inverse of a rigid transform, shape (..., 4, 4), using R^T rather than a general inverse."""
    T = real_array(T, "transform T", (..., 4, 4))
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> FloatArray:
    """Rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (URDF's rpy), angles [rad], shape (3, 3)."""
    angles = [real_scalar(v, k) for k, v in (("roll", roll), ("pitch", pitch), ("yaw", yaw))]
    return rot_z(angles[2]) @ rot_y(angles[1]) @ rot_x(angles[0])


def matrix_to_rpy(R: ArrayLike) -> FloatArray:
    """Roll, pitch, yaw [rad] of a rotation, the inverse of :func:`rpy_to_matrix`.

    Pitch lies in [-pi/2, pi/2]; at pitch = +-pi/2 (gimbal lock) roll is set to 0.

    Returns:
        Array (3,) of (roll, pitch, yaw).
    """
    R = real_array(R, "rotation R", (3, 3))
    sy = -R[2, 0]
    pitch = math.asin(max(-1.0, min(1.0, sy)))
    if abs(sy) > 1.0 - 1e-12:
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    else:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def quaternion_to_matrix(quaternion_wxyz: ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a quaternion ordered ``wxyz``.

    Raises:
        InputError: if the quaternion is not finite or not of unit norm (within 1e-6).
    """
    qv = real_array(quaternion_wxyz, "quaternion (w, x, y, z)", finite=False)
    if qv.shape != (4,) or not np.all(np.isfinite(qv)):
        raise InputError(f"quaternion must be 4 finite numbers (w, x, y, z), got {qv!r}"[:200])
    norm = float(np.linalg.norm(qv))
    if abs(norm - 1.0) > ROTATION_TOLERANCE:
        raise InputError(f"quaternion (w, x, y, z) must have unit norm, got norm {norm:.9g}")
    w, x, y, z = qv / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(R: ArrayLike) -> FloatArray:
    """Unit quaternion ``wxyz`` of a rotation matrix, with w >= 0 (Shepperd's method)."""
    R = real_array(R, "rotation R", (3, 3))
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    out /= np.linalg.norm(out)
    return -out if out[0] < 0 else out


def so3_exp(w: ArrayLike) -> FloatArray:
    """Rotation matrix of a rotation vector ``w`` = angle * axis [rad] (Rodrigues), shape (3, 3)."""
    w = real_array(w, "rotation vector w", (3,))
    theta = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if theta < 1e-8:
        # Second-order Taylor terms keep the result orthonormal to rounding for tiny angles.
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (math.sin(theta) / theta) * K + ((1 - math.cos(theta)) / theta**2) * K @ K


def so3_log(R: ArrayLike) -> FloatArray:
    """Rotation vector (3,) [rad] of a rotation matrix, angle in [0, pi].

    Accurate near the identity and near a half turn, where the usual
    ``angle / (2 sin angle)`` formula loses all precision.
    """
    R = real_array(R, "rotation R", (3, 3))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = 0.5 * float(np.linalg.norm(v))
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, c)
    if theta < 1e-7:
        return 0.5 * v * (1.0 + theta * theta / 6.0)
    if theta < math.pi - 1e-4:
        return (theta / (2.0 * s)) * v
    # Near a half turn the axis comes from the symmetric part: R + I = 2 a a^T (1 - cos) + ...
    B = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    axis = B[k] / math.sqrt(max(B[k, k], 1e-300))
    axis /= np.linalg.norm(axis)
    if float(axis @ v) < 0:
        axis = -axis
    return theta * axis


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
