"""Target orientations of a reachability map: rotations spread over SO(3), directions over the sphere.

- :func:`so3_grid`: K rotations by a super-Fibonacci spiral (Alexa, "Super-Fibonacci
  spirals", CVPR 2022): quaternion i of K is (r sin a, r cos a, R sin b, R cos b) with
  s = i + 1/2, r = sqrt(s/K), R = sqrt(1 - s/K), a = 2 pi s / sqrt(2),
  b = 2 pi s / 1.533751168755204; deterministic, no random state.
- :func:`sphere_grid`: K unit directions by a Fibonacci lattice (z_i = 1 - (2i + 1)/K,
  azimuth i times the golden angle).
- :func:`rotation_with_axis`: a fixed rotation whose given column is a direction (the
  axis task leaves the turn about it free).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from kinverse.exceptions import InputError
from kinverse.transforms import quaternion_to_matrix

__all__ = ["positive_count", "rotation_with_axis", "so3_grid", "sphere_grid"]

FloatArray = NDArray[np.float64]

SUPER_FIBONACCI_PSI = 1.533751168755204288118041  # Alexa (2022), Eq. (5)
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def so3_grid(count: int) -> FloatArray:
    """``count`` rotations (count, 3, 3) spread uniformly over SO(3) (super-Fibonacci spiral).

    Deterministic (see the module docstring for the formula); rotations come from unit
    quaternions, whose antipodal pairs are the same rotation, so the spiral covers SO(3).
    """
    count = positive_count(count, "orientations")
    s = np.arange(count) + 0.5
    r = np.sqrt(s / count)
    R = np.sqrt(1.0 - s / count)
    alpha = 2.0 * math.pi * s / math.sqrt(2.0)
    beta = 2.0 * math.pi * s / SUPER_FIBONACCI_PSI
    quat = np.stack([r * np.sin(alpha), r * np.cos(alpha), R * np.sin(beta), R * np.cos(beta)], axis=-1)
    return np.stack([quaternion_to_matrix(qk) for qk in quat])


def sphere_grid(count: int) -> FloatArray:
    """``count`` unit directions (count, 3) spread uniformly over the sphere (Fibonacci lattice)."""
    count = positive_count(count, "orientations")
    i = np.arange(count)
    z = 1.0 - (2.0 * i + 1.0) / count
    rho = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = i * GOLDEN_ANGLE
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=-1)


def rotation_with_axis(direction: FloatArray, axis: int) -> FloatArray:
    """A rotation (3, 3) whose column ``axis`` is the unit ``direction``; the rest is arbitrary
    (the axis task leaves the turn about it free) but fixed, so runs repeat."""
    d = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, d)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    # Columns (u, v, d) form a right-handed frame; rotate them so d lands in column axis.
    cols = {0: (d, u, v), 1: (v, d, u), 2: (u, v, d)}[axis]
    return np.stack(cols, axis=-1)


def positive_count(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
