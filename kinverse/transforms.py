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

from kinverse._validate import ROTATION_TOLERANCE, as_pose, as_rotation, real_array, real_scalar
from kinverse.exceptions import InputError

__all__ = [
    "ROTATION_TOLERANCE",
    "as_pose",
    "as_rotation",
    "invert",
    "matrix_to_quaternion",
    "matrix_to_rpy",
    "quaternion_to_matrix",
    "rot_x",
    "rot_y",
    "rot_z",
    "rpy_to_matrix",
    "so3_exp",
    "so3_exp_batch",
    "so3_log",
    "so3_log_batch",
    "transform",
    "translation",
]

FloatArray = NDArray[np.float64]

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

    Raises:
        InputError: if ``R`` is not a finite (3, 3) rotation (orthonormal, det +1, within 1e-6).
    """
    R = as_rotation(R, "rotation R")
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
    """Unit quaternion ``wxyz`` of a rotation matrix, with w >= 0 (Shepperd's method).

    Raises:
        InputError: if ``R`` is not a finite (3, 3) rotation (orthonormal, det +1, within 1e-6).
    """
    R = as_rotation(R, "rotation R")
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


def so3_exp_batch(w: ArrayLike) -> FloatArray:
    """Rotation matrices (N, 3, 3) of rotation vectors ``w`` (N, 3) [rad] (Rodrigues).

    The batched :func:`so3_exp`: R = I + a K + b K², K = [w]x, with
    a = sin θ / θ, b = (1 - cos θ) / θ² (a = 1, b = 1/2 below 1e-8 rad, its second-order
    branch), written out element by element through K² = w wᵀ - θ² I; equal to it to rounding.
    """
    w = real_array(w, "rotation vectors w", (..., 3)).reshape(-1, 3)
    x, y, z = w[:, 0], w[:, 1], w[:, 2]
    theta = np.sqrt(x * x + y * y + z * z)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0, np.sin(safe) / safe)
    b = np.where(small, 0.5, (1.0 - np.cos(safe)) / (safe * safe))
    R = np.empty((w.shape[0], 3, 3))
    R[:, 0, 0] = 1.0 - b * (y * y + z * z)
    R[:, 1, 1] = 1.0 - b * (x * x + z * z)
    R[:, 2, 2] = 1.0 - b * (x * x + y * y)
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    R[:, 0, 1], R[:, 1, 0] = bxy - a * z, bxy + a * z
    R[:, 0, 2], R[:, 2, 0] = bxz + a * y, bxz - a * y
    R[:, 1, 2], R[:, 2, 1] = byz - a * x, byz + a * x
    return R


def so3_log_batch(R: ArrayLike) -> FloatArray:
    """Rotation vectors (N, 3) [rad] of rotation matrices ``R`` (N, 3, 3), angles in [0, pi].

    The batched :func:`so3_log`, with its three branches (near the
    identity, general, near a half turn), equal to it to rounding.
    """
    R = real_array(R, "rotations R", (..., 3, 3))
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    s = 0.5 * np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    theta = np.arctan2(s, c)
    small = theta < 1e-7
    general = ~small & (theta < math.pi - 1e-4)
    out = np.where(small[..., None], 0.5 * v * (1.0 + theta * theta / 6.0)[..., None],
                   (theta / (2.0 * np.where(general, s, 1.0)))[..., None] * v)
    half = ~small & ~general
    if np.any(half):
        # Near a half turn the axis comes from the symmetric part, as in so3_log.
        Rh, ch, vh = R[half], c[half], v[half]
        B = 0.5 * (Rh + np.swapaxes(Rh, -1, -2)) - ch[:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        row = np.take_along_axis(B, k[:, None, None], axis=1)[:, 0]
        diag = np.take_along_axis(np.diagonal(B, axis1=-2, axis2=-1), k[:, None], axis=1)[:, 0]
        axis = row / np.sqrt(np.maximum(diag, 1e-300))[:, None]
        axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
        axis = np.where((np.einsum("ni,ni->n", axis, vh) < 0)[:, None], -axis, axis)
        out[half] = theta[half][:, None] * axis
    return out
