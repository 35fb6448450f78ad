"""Timing a joint path within velocity and acceleration limits: :func:`retime` (toppra, the ``retime`` extra).

:func:`kinverse.solve_path` gives the joint values along a path but no times a robot can
follow. :func:`retime` finds the fastest timing of the same geometric joint path that keeps
every joint within its velocity and acceleration limits, by time-optimal path
parameterization with reachability analysis (TOPP-RA: Pham and Pham 2018, the ``toppra``
package): the path is a cubic spline through the samples in a parameter s in [0, 1], and
TOPP-RA computes the largest feasible s_dot(s) on a grid, so the result is time-optimal on
that grid. toppra is imported lazily; without it, :class:`kinverse.MissingDependencyError`
says how to install it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar, real_array
from kinverse.exceptions import InputError, SolverError, require
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot

__all__ = ["TimedPath", "retime"]

FloatArray = NDArray[np.float64]

#: Default acceleration limit, as a multiple of the velocity limit [1/s]: full speed in 0.5 s.
#: The models carry no acceleration limits; give ``acceleration`` for a real robot.
ACCELERATION_PER_VELOCITY = 2.0


@dataclass(frozen=True, eq=False)
class TimedPath:
    """A joint path with times: what a robot controller takes. Arrays are read-only.

    Attributes:
        t: Times (M,) [s] from 0, uniform with step ``dt`` (the last step may be shorter).
        q: Joint positions (M, n) [rad] or [m].
        qdot: Joint velocities (M, n) [rad/s] or [m/s].
        qddot: Joint accelerations (M, n) [rad/s^2] or [m/s^2].
        duration: ``t[-1]`` [s].
        velocity: The velocity limits used (n,).
        acceleration: The acceleration limits used (n,).
    """

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    qddot: FloatArray
    duration: float
    velocity: FloatArray
    acceleration: FloatArray


def _limits(robot: Robot, value: ArrayLike | None, default: FloatArray, name: str) -> FloatArray:
    if value is None:
        arr = np.array(default, dtype=float)
    else:
        arr = real_array(value, f"{name} (a scalar or one limit per joint)", error=SolverError)
        arr = np.full(robot.dof, float(arr)) if arr.ndim == 0 else np.array(arr)
    if arr.shape != (robot.dof,):
        raise SolverError(f"{name} must be a scalar or have shape ({robot.dof},), got {arr.shape}")
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise SolverError(f"{name} limits must be positive and finite, got {arr.tolist()}"
                          + (" (the model has no limit for some joints: give them)" if value is None else ""))
    return arr


def retime(robot: Robot, q_path: ArrayLike, velocity: ArrayLike | None = None,
           acceleration: ArrayLike | None = None, *, dt: float = 0.01, grid: int | None = None) -> TimedPath:
    """The time-optimal timing of a joint path within joint velocity and acceleration limits.

    Args:
        robot: The robot (its joint velocity limits are the default).
        q_path: Joint path (N, n), N >= 2, within the joint limits (e.g. ``solve_path(...).q``);
            consecutive duplicates are dropped.
        velocity: Velocity limits, a scalar or (n,) [rad/s] or [m/s]; None for
            ``robot.velocity_limits``.
        acceleration: Acceleration limits, a scalar or (n,) [rad/s^2] or [m/s^2]; None for
            :data:`ACCELERATION_PER_VELOCITY` times the velocity limits (the models carry none).
        dt: Sampling step of the result [s].
        grid: Points of TOPP-RA's grid in s; None for max(100, 2 N).

    Returns:
        A :class:`TimedPath` from rest to rest.

    Raises:
        InputError: for a path that is not (N, n) finite values within the limits.
        SolverError: for limits that are not positive and finite, a bad dt or grid, or a path
            toppra cannot time.
        MissingDependencyError: without toppra (``pip install 'kinverse[retime]'``).
    """
    check_robot(robot)
    Q = real_array(q_path, "q_path (N, n) joint path")
    if Q.ndim != 2 or Q.shape[1] != robot.dof or Q.shape[0] < 2:
        raise InputError(f"q_path must have shape (N, {robot.dof}) with N >= 2, got {Q.shape}")
    outside = np.flatnonzero(((Q < robot.lower) | (Q > robot.upper)).any(axis=1))
    if outside.size:
        raise InputError(f"q_path[{int(outside[0])}] is outside the joint limits")
    v = _limits(robot, velocity, robot.velocity_limits, "velocity")
    a = _limits(robot, acceleration, ACCELERATION_PER_VELOCITY * v, "acceleration")
    step = positive_scalar(dt, "dt [s]", error=SolverError)
    keep = np.concatenate([[True], np.abs(np.diff(Q, axis=0)).max(axis=1) > 1e-12])
    Q = Q[keep]
    if len(Q) < 2:
        raise InputError("q_path does not move: every sample is the same configuration")
    points = max(100, 2 * len(Q)) if grid is None else int(grid)
    if points < 2:
        raise SolverError(f"grid must be at least 2, got {grid!r}")
    ta = require("toppra", "retime")
    constraint = require("toppra.constraint", "retime")
    algorithm = require("toppra.algorithm", "retime")
    ta.setup_logging("WARNING")  # type: ignore[attr-defined]
    # The spline's parameter: cumulative joint-space distance, so samples far apart get room.
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])
    s /= s[-1]
    path = ta.SplineInterpolator(s, Q)  # type: ignore[attr-defined]
    instance = algorithm.TOPPRA(  # type: ignore[attr-defined]
        [constraint.JointVelocityConstraint(np.stack([-v, v], axis=1)),  # type: ignore[attr-defined]
         constraint.JointAccelerationConstraint(np.stack([-a, a], axis=1))],  # type: ignore[attr-defined]
        path, gridpoints=np.linspace(0.0, 1.0, points), parametrizer="ParametrizeConstAccel")
    trajectory = instance.compute_trajectory(0.0, 0.0)
    if trajectory is None:
        raise SolverError("toppra found no timing of this path within the limits (is the path too sharp?)")
    duration = float(trajectory.duration)
    t = np.arange(0.0, duration, step)
    t = np.append(t, duration) if t[-1] < duration else t
    q = np.clip(trajectory(t), robot.lower, robot.upper)
    fields = [t, q, np.asarray(trajectory(t, 1)), np.asarray(trajectory(t, 2)), v, a]
    for arr in fields:
        arr.setflags(write=False)
    return TimedPath(fields[0], fields[1], fields[2], fields[3], duration, fields[4], fields[5])
