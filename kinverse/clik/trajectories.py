"""Desired tool trajectories x̂(t) for the closed loop: lines, arcs, sampled and joint paths.

A :class:`Trajectory` is samples of the tool pose and twist at strictly increasing
times. Constructors:

- :func:`line` a straight line in position, orientation held or slerped;
- :func:`arc` and :func:`circle` circular paths in position;
- :func:`sampled` any array of positions or poses (twists by finite differences);
- :func:`joint_path` a joint-space path turned into tool poses by forward kinematics.

Paths are time-scaled by a profile s(τ), τ = t / duration in [0, 1]: ``"quintic"``
(zero velocity and acceleration at both ends), ``"trapezoidal"`` (constant
acceleration over the first and last quarter, constant velocity between) or
``"linear"`` (constant velocity). The scalings are functions too: :func:`quintic`,
:func:`trapezoidal`, :func:`linear_scaling`.

Twists are [v; w] in the world frame, [m/s; rad/s], as the rows of the Jacobian.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_rotation, check_rigid, real_array, real_scalar
from kinverse.exceptions import InputError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.transforms import so3_exp_batch, so3_log, so3_log_batch

__all__ = [
    "PROFILES",
    "Trajectory",
    "arc",
    "circle",
    "joint_path",
    "line",
    "linear_scaling",
    "quintic",
    "sampled",
    "trapezoidal",
]

FloatArray = NDArray[np.float64]
Profile = Literal["quintic", "trapezoidal", "linear"]


# ---------------------------------------------------------------------- time scalings
def quintic(tau: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """s(τ) = 10τ³ - 15τ⁴ + 6τ⁵ and ds/dτ, for τ (N,) in [0, 1] (clipped).

    Examples:
        >>> s, ds = quintic([0.0, 0.5, 1.0]); s.tolist(), ds.tolist()
        ([0.0, 0.5, 1.0], [0.0, 1.875, 0.0])
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return t**3 * (10 - 15 * t + 6 * t**2), 30 * t**2 * (1 - t) ** 2


def trapezoidal(tau: ArrayLike, blend: float = 0.25) -> tuple[FloatArray, FloatArray]:
    """Trapezoidal velocity: constant acceleration over [0, blend] and [1 - blend, 1].

    Returns s(τ) and ds/dτ; the cruise rate is 1 / (1 - blend).

    Raises:
        InputError: unless 0 < blend <= 0.5.
    """
    if not 0.0 < blend <= 0.5:
        raise InputError(f"trapezoidal blend must be in (0, 0.5], got {blend}")
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    a = 1.0 / (blend * (1.0 - blend))
    v = 1.0 / (1.0 - blend)
    s = np.where(t < blend, 0.5 * a * t**2,
                 np.where(t > 1 - blend, 1.0 - 0.5 * a * (1 - t) ** 2, v * (t - 0.5 * blend)))
    ds = np.where(t < blend, a * t, np.where(t > 1 - blend, a * (1 - t), v))
    return s, ds


def linear_scaling(tau: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """s(τ) = τ, ds/dτ = 1 (a velocity step at both ends)."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    return t, np.ones_like(t)


PROFILES: dict[str, Callable[[ArrayLike], tuple[FloatArray, FloatArray]]] = {
    "quintic": quintic,
    "trapezoidal": trapezoidal,
    "linear": linear_scaling,
}


# ---------------------------------------------------------------------- the data
@dataclass(frozen=True, eq=False)
class Trajectory:
    """Samples of a desired tool motion.

    Attributes:
        t: Times (N,) [s], strictly increasing.
        poses: Desired tool poses (N, 4, 4) in the world frame.
        twists: Desired tool twists (N, 6) [m/s; rad/s], world frame, rows [v; w].

    Raises:
        InputError: for NaN or infinite values, times not strictly increasing, shapes
            that do not match, or poses that are not rigid transforms.
    """

    t: FloatArray
    poses: FloatArray
    twists: FloatArray

    def __post_init__(self) -> None:
        t = np.array(real_array(self.t, "trajectory times t", finite=False))
        poses = np.array(real_array(self.poses, "trajectory poses", finite=False))
        twists = np.array(real_array(self.twists, "trajectory twists", finite=False))
        if t.ndim != 1 or t.size == 0:
            raise InputError(f"trajectory times must have shape (N,) with N >= 1, got {t.shape}")
        N = t.size
        if poses.shape != (N, 4, 4):
            raise InputError(f"trajectory poses must have shape ({N}, 4, 4) to match {N} times, got {poses.shape}")
        if twists.shape != (N, 6):
            raise InputError(f"trajectory twists must have shape ({N}, 6) to match {N} times, got {twists.shape}")
        for name, arr in (("times", t), ("poses", poses), ("twists", twists)):
            if not np.all(np.isfinite(arr)):
                raise InputError(f"trajectory {name} contain NaN or infinite values")
        if N > 1 and np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise InputError(f"trajectory times must be strictly increasing; t[{k + 1}] = {t[k + 1]} "
                             f"<= t[{k}] = {t[k]}")
        check_rigid(poses, "trajectory poses")
        for name, arr in (("t", t), ("poses", poses), ("twists", twists)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def _owned(cls, t: FloatArray, poses: FloatArray, twists: FloatArray) -> Trajectory:
        """A trajectory of new arrays that a constructor here built and checked as
        ``__post_init__`` would: frozen in place, neither copied nor checked twice."""
        self = object.__new__(cls)
        for name, arr in (("t", t), ("poses", poses), ("twists", twists)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        return self

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def positions(self) -> FloatArray:
        """Desired tool positions (N, 3) [m]."""
        return self.poses[:, :3, 3]

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, ``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def dt(self) -> float | None:
        """The sampling step [s] if uniform (to 1e-9 relative), else None."""
        if len(self) < 2:
            return None
        d = np.diff(self.t)
        return float(d.mean()) if np.ptp(d) <= 1e-9 * d.mean() else None

    def __repr__(self) -> str:
        return f"Trajectory(N={len(self)}, t=[{self.t[0]:g}, {self.t[-1]:g}] s)"


# ---------------------------------------------------------------------- constructors
def _times(duration: float, dt: float) -> FloatArray:
    duration, dt = real_scalar(duration, "duration [s]"), real_scalar(dt, "dt [s]")
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be positive and finite [s], got {duration}")
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be positive and finite [s], got {dt}")
    if duration / dt > 1e8:
        raise InputError(f"duration / dt = {duration / dt:.3g} samples is too many (limit 1e8)")
    N = math.ceil(duration / dt - 1e-9) + 1
    return np.arange(N, dtype=np.float64) * dt


def _scaling(profile: str, t: FloatArray, duration: float) -> tuple[FloatArray, FloatArray]:
    if not isinstance(profile, str) or profile not in PROFILES:
        raise InputError(f"unknown profile {profile!r}; valid profiles are {list(PROFILES)}")
    s, ds = PROFILES[profile](t / duration)
    sdot = np.where(t <= duration, ds / duration, 0.0)
    return s, sdot


def _vector(value: ArrayLike, shape: tuple[int, ...], what: str) -> FloatArray:
    arr = np.array(real_array(value, what, finite=False))
    if arr.shape != shape:
        raise InputError(f"{what} must have shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} contains NaN or infinite values")
    return arr


def _endpoint(value: ArrayLike, what: str) -> tuple[FloatArray, FloatArray | None]:
    arr = real_array(value, what, finite=False)
    if arr.shape == (4, 4):
        pose = _vector(arr, (4, 4), what)
        check_rigid(pose, what)
        return pose[:3, 3], pose[:3, :3]
    return _vector(arr, (3,), f"{what} (a position (3,) or a pose (4, 4))"), None


def _assemble(t: FloatArray, p: FloatArray, R: FloatArray, v: FloatArray, w: FloatArray) -> Trajectory:
    poses = np.zeros((t.size, 4, 4))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = p
    poses[:, 3, 3] = 1.0
    return Trajectory(t, poses, np.hstack([v, w]))


def line(start: ArrayLike, end: ArrayLike, duration: float, dt: float, profile: Profile = "quintic",
         orientation: ArrayLike | None = None) -> Trajectory:
    """A straight line from ``start`` to ``end``.

    Args:
        start: Start position (3,) [m] or pose (4, 4).
        end: End position (3,) [m] or pose (4, 4) (both of the same kind).
        duration: Time to travel [s]; samples run from 0 to the first multiple of dt at
            or after ``duration`` (held at the end).
        dt: Sampling step [s].
        profile: ``"quintic"``, ``"trapezoidal"`` or ``"linear"``.
        orientation: For positions, the tool orientation (3, 3) held along the line
            (identity by default). For poses the orientation is slerped,
            R(s) = R0 exp(s log(R0ᵀ R1)), with the same time scaling as the position.

    Raises:
        InputError: for bad shapes, non-finite values, non-positive duration or dt, an
            unknown profile, or mixing a position with a pose.
    """
    p0, R0 = _endpoint(start, "line start")
    p1, R1 = _endpoint(end, "line end")
    if (R0 is None) != (R1 is None):
        raise InputError("line start and end must both be positions (3,) or both poses (4, 4)")
    t = _times(duration, dt)
    s, sdot = _scaling(profile, t, float(duration))
    p = p0 + s[:, None] * (p1 - p0)
    v = sdot[:, None] * (p1 - p0)
    if R0 is None:
        R_hold = np.eye(3) if orientation is None else _vector(orientation, (3, 3), "orientation")
        if orientation is not None:
            as_rotation(R_hold, "orientation")
        return _assemble(t, p, np.broadcast_to(R_hold, (t.size, 3, 3)), v, np.zeros_like(v))
    if orientation is not None:
        raise InputError("orientation is only for position endpoints; poses carry their own")
    assert R1 is not None  # both endpoints are poses here (checked above)
    phi = so3_log(R0.T @ R1)
    R = R0 @ so3_exp_batch(s[:, None] * phi)
    w = sdot[:, None] * (R0 @ phi)
    return _assemble(t, p, R, v, w)


def arc(center: ArrayLike, start: ArrayLike, angle: float, normal: ArrayLike, duration: float, dt: float,
        profile: Profile = "quintic", orientation: ArrayLike | None = None) -> Trajectory:
    """A circular arc from ``start`` about the axis through ``center`` along ``normal``.

    The start point is projected onto the plane through ``center`` perpendicular to
    ``normal``; the arc turns by ``angle`` [rad] (positive: right-handed about normal).

    Args:
        center: Circle center (3,) [m].
        start: Start point (3,) [m], not on the axis.
        angle: Swept angle [rad], non-zero.
        normal: Axis direction (3,), non-zero.
        duration: Time to travel [s], as for :func:`line`.
        dt: Sampling step [s].
        profile: ``"quintic"``, ``"trapezoidal"`` or ``"linear"``.
        orientation: Tool orientation (3, 3) held along the arc (identity by default).
    """
    c = _vector(center, (3,), "arc center")
    n = _vector(normal, (3,), "arc normal")
    if np.linalg.norm(n) < 1e-12:
        raise InputError("arc normal must be a non-zero vector")
    n = n / np.linalg.norm(n)
    r0 = _vector(start, (3,), "arc start") - c
    r0 = r0 - n * (n @ r0)
    radius = float(np.linalg.norm(r0))
    if radius < 1e-12:
        raise InputError("arc start lies on the axis: the radius would be zero")
    angle = real_scalar(angle, "arc angle [rad]", finite=False)
    if not math.isfinite(angle) or angle == 0.0:
        raise InputError(f"arc angle must be finite and non-zero [rad], got {angle}")
    u = r0 / radius
    v_axis = np.cross(n, u)
    t = _times(duration, dt)
    s, sdot = _scaling(profile, t, float(duration))
    theta = angle * s
    p = c + radius * (np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * v_axis)
    vel = radius * angle * sdot[:, None] * (-np.sin(theta)[:, None] * u + np.cos(theta)[:, None] * v_axis)
    R_hold = np.eye(3) if orientation is None else _vector(orientation, (3, 3), "orientation")
    return _assemble(t, p, np.broadcast_to(R_hold, (t.size, 3, 3)), vel, np.zeros_like(vel))


def circle(center: ArrayLike, radius: float, normal: ArrayLike, duration: float, dt: float, turns: float = 1.0,
           profile: Profile = "quintic", orientation: ArrayLike | None = None) -> Trajectory:
    """``turns`` full turns of a circle of ``radius`` [m] about ``normal`` through ``center``.

    It starts at center + radius * u, u the unit vector perpendicular to the normal
    closest to world x (world y if the normal is along x). See :func:`arc`.
    """
    n = _vector(normal, (3,), "circle normal")
    radius = real_scalar(radius, "circle radius [m]", finite=False)
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"circle radius must be positive [m], got {radius}")
    if np.linalg.norm(n) < 1e-12:
        raise InputError("circle normal must be a non-zero vector")
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = ref - n * (n @ ref)
    u /= np.linalg.norm(u)
    c = _vector(center, (3,), "circle center")
    turns = real_scalar(turns, "circle turns")
    return arc(c, c + radius * u, 2 * math.pi * turns, n, duration, dt, profile, orientation)


def _rotation_rates(t: FloatArray, R: FloatArray) -> FloatArray:
    """World angular velocities (N, 3) of sampled rotations, central differences inside."""
    N = t.size
    if N < 2 or np.array_equal(R, np.broadcast_to(R[0], R.shape)):
        return np.zeros((N, 3))  # a held orientation turns at no rate
    k = np.arange(N)
    a, b = np.maximum(k - 1, 0), np.minimum(k + 1, N - 1)
    return so3_log_batch(R[b] @ np.swapaxes(R[a], 1, 2)) / (t[b] - t[a])[:, None]


def sampled(t: ArrayLike, poses_or_positions: ArrayLike) -> Trajectory:
    """A trajectory through given samples; twists by finite differences.

    Args:
        t: Times (N,) [s], strictly increasing, N >= 2.
        poses_or_positions: Positions (N, 3) [m] (orientation held at identity) or poses
            (N, 4, 4).

    Raises:
        InputError: for mismatched shapes, NaN, non-monotonic times, non-rigid poses.
    """
    t = np.array(real_array(t, "sampled trajectory times t", finite=False))
    x = np.array(real_array(poses_or_positions, "sampled trajectory samples", finite=False))
    if t.ndim != 1 or t.size < 2:
        raise InputError(f"sampled trajectories need times of shape (N,) with N >= 2, got {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("sampled trajectory times must be finite and strictly increasing")
    N = t.size
    if x.shape == (N, 3):
        poses = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
        poses[:, :3, 3] = x
    elif x.shape == (N, 4, 4):
        poses = x
    else:
        raise InputError(f"samples must have shape ({N}, 3) (positions) or ({N}, 4, 4) (poses) "
                         f"to match {N} times, got {x.shape}")
    if not np.all(np.isfinite(poses)):
        raise InputError("sampled trajectory contains NaN or infinite values")
    check_rigid(poses, "sampled trajectory poses")  # before the rates, which assume rotations
    with np.errstate(over="ignore", invalid="ignore"):  # refused just below, by name
        twists = np.hstack([np.gradient(poses[:, :3, 3], t, axis=0), _rotation_rates(t, poses[:, :3, :3])])
    if not np.all(np.isfinite(twists)):
        raise InputError("sampled trajectory twists overflow: samples too far apart for their times")
    # t and the poses are this function's copies, checked above as Trajectory would check them.
    return Trajectory._owned(t, np.ascontiguousarray(poses), twists)


def joint_path(robot: Robot, t: ArrayLike, q: ArrayLike) -> Trajectory:
    """The tool trajectory of a joint-space path: poses f(q_k), twists J(q_k) q̇_k.

    Args:
        robot: The robot.
        t: Times (N,) [s], strictly increasing, N >= 2.
        q: Joint values (N, n); q̇ by finite differences (numpy.gradient).
    """
    check_robot(robot)
    t = np.array(real_array(t, "joint path times t", finite=False))
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("joint path times must be finite, strictly increasing, of shape (N,), N >= 2")
    Q = robot.check_q(q, "joint path q")
    if Q.shape != (t.size, robot.dof):
        raise InputError(f"joint path q must have shape ({t.size}, {robot.dof}), got {Q.shape}")
    T, J = robot.fk_jacobian(Q)
    qdot = np.gradient(Q, t, axis=0)
    return Trajectory(t, T, np.einsum("krn,kn->kr", J, qdot))
