"""Argument checks of the positional solver (robot, method, seeds, task, q0, target).

Private. The hot path (``method="lm"``) checks shapes only and lets the compiled kernel
check values; the full checks here run only to word the error the kernel signalled.
"""

from __future__ import annotations

from functools import cache, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import ROTATION_TOLERANCE, as_pose, real_array
from kinverse.clik import laws
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.solve._steps import is_rigid

_F64 = np.dtype(np.float64)

FloatArray = NDArray[np.float64]


def check_method(method: str) -> str:
    # "lm", "analytic" (the closed forms) and every registered control law (kinverse.clik.laws.register).
    if not isinstance(method, str) or (method not in ("lm", "analytic") and method not in laws.names()):
        raise SolverError(f"unknown IK method {method!r}; valid methods are {['lm', 'analytic', *laws.names()]}")
    return method


def check_seed(value: int, name: str = "seed") -> np.uint64:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) < 2**64:
        raise SolverError(f"{name} must be an integer in [0, 2**64), got {value!r}")
    return np.uint64(int(value))


@cache
def _default_task(is_pose: bool) -> Task:
    # Cached: building a Task costs about 17 us, as much as a whole solve.
    return Task.pose() if is_pose else Task.position()


def task_for(task: Task | None, is_pose: bool) -> Task:
    if task is None:
        return _default_task(is_pose)
    if not isinstance(task, Task):
        raise SolverError(f"task must be a kinverse.tasks.Task, got {type(task).__name__}")
    if not is_pose and task.has_orientation:
        raise SolverError(
            f"task {task.name!r} controls the orientation but the target is a position (3,); "
            "give a (4, 4) pose target or a position task"
        )
    return task


def check_q0(robot: Robot, q0: ArrayLike | None, name: str = "q0") -> FloatArray:
    """q0 as a new (n,) float array within the limits (``robot.home`` when None), else InputError."""
    if q0 is None:
        return np.array(robot.home, dtype=float)
    q = robot.check_q(q0, name)
    if q.shape != (robot.dof,):
        raise InputError(f"{name} must have shape ({robot.dof},) for robot {robot.name!r}, got {q.shape}")
    outside = np.flatnonzero((q < robot.lower) | (q > robot.upper))
    if outside.size:
        raise InputError(
            f"{name} is outside the joint limits of robot {robot.name!r} at joints "
            f"{[robot.joint_names[i] for i in outside]} (values {q[outside].tolist()}, "
            f"limits {[(float(robot.lower[i]), float(robot.upper[i])) for i in outside]})"
        )
    return np.array(q, dtype=float)


def q0_array(robot: Robot, q0: ArrayLike | None) -> FloatArray:
    """q0 as a new (n,) float array, shape checked only (values are checked by the kernel)."""
    if q0 is None:
        return np.array(robot.home, dtype=float)
    if not (isinstance(q0, np.ndarray) and q0.dtype == np.float64):
        return check_q0(robot, q0)  # lists, complex, text...: the full checks name the problem
    q = np.array(q0)
    return q if q.shape == (robot.dof,) else check_q0(robot, q0)


def position_pose(p: FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def check_target(target: ArrayLike, check: bool = True) -> tuple[FloatArray, bool]:
    """The target as a (4, 4) pose and whether it was a pose (else a position (3,)).

    With ``check=False`` only the shape is checked (the kernel checks the values), and a
    C-contiguous writable float (4, 4) array is returned itself: the kernels read it, never write it.
    """
    if (not check and type(target) is np.ndarray and target.dtype == _F64 and target.shape == (4, 4)
            and target.flags.c_contiguous and target.flags.writeable):
        return target, True
    arr = real_array(target, "target (a (4, 4) pose or a (3,) position)", finite=False)
    if arr.shape == (3,):
        if check and not np.all(np.isfinite(arr)):
            raise InputError("target position contains NaN or infinite values")
        return position_pose(arr), False
    if arr.shape != (4, 4):
        raise InputError(f"target must be a (4, 4) pose or a (3,) position, got shape {arr.shape}")
    # A copy: numba dispatches read-only arrays some 50x more slowly.
    T = np.array(arr, order="C")
    if check and not is_rigid(T, ROTATION_TOLERANCE):
        as_pose(T, "target")
        raise InputError("target is not a rigid transform")  # as_pose is laxer: never here in practice
    return T, True


def check_max_jump(robot: Robot, max_jump: ArrayLike) -> FloatArray:
    """max_jump as a (n,) array of positive bounds [rad] or [m] (inf: no bound on that joint), else SolverError."""
    if type(max_jump) is float or type(max_jump) is int:
        return _scalar_jump(robot.dof, max_jump)  # cached: checking and filling costs microseconds
    arr = real_array(max_jump, "max_jump [rad or m] (a scalar or one bound per joint)", error=SolverError,
                     finite=False)
    if arr.ndim == 0:
        arr = np.full(robot.dof, float(arr))
    if arr.shape != (robot.dof,):
        raise SolverError(f"max_jump must be a scalar or have shape ({robot.dof},) for robot {robot.name!r}, "
                          f"got shape {arr.shape}")
    bad = np.flatnonzero(~(arr > 0))  # NaN fails too
    if bad.size:
        raise SolverError(f"max_jump must be positive (or inf for no bound), got {arr[bad].tolist()} at joints "
                          f"{[robot.joint_names[i] for i in bad]}")
    return np.ascontiguousarray(arr, dtype=float)


@lru_cache(maxsize=64)
def _scalar_jump(n: int, value: float) -> FloatArray:
    if not value > 0:  # NaN fails too
        raise SolverError(f"max_jump must be positive (or inf for no bound), got {value!r}")
    return np.full(n, float(value))  # never written by the kernels; writable for numba's fast dispatch


def beyond_jump(q: FloatArray, q_ref: FloatArray, jump: FloatArray) -> bool:
    """Whether |q - q_ref| > jump on any joint."""
    return bool(np.any(np.abs(q - q_ref) > jump))


def on_jump_face(robot: Robot, q: FloatArray, q_ref: FloatArray, jump: FloatArray) -> bool:
    """Whether q lies (within 1e-9) on the bound |q - q_ref| = jump at a joint where it is inside the limits."""
    lower = (q <= q_ref - jump + 1e-9) & (q_ref - jump > robot.lower)
    upper = (q >= q_ref + jump - 1e-9) & (q_ref + jump < robot.upper)
    return bool(np.any(lower | upper))
