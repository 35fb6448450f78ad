"""Positional inverse kinematics: which joint values put the tool at a target pose.

:func:`solve` answers it for one target and :func:`solve_batch` for many, compiled and
on several threads: q such that f(q) = x_d (Eq. 1.1). The default method is
Levenberg-Marquardt with error-dependent damping (Sugihara 2011; NOTES section 5)::

    dq = (J^T W_E J + W_N)^-1 J^T W_E e,   W_N = lambda E I + W_bar,   E = 1/2 e^T W_E e,

e the task error (the pose error of :mod:`kinverse.tasks`), W_E = diag(w^2) from the
task weights, lambda = 0.1 and W_bar = 1e-9 I (see ``_DAMPING_SCALE`` and
``_DAMPING_BIAS`` for why not Sugihara's lambda = 1, W_bar = 1e-3 l^2). E is the
Lyapunov function of Eq. (2.1). The CLIK schemes of the paper run off-line through
:func:`kinverse.converge` (sampling time T = 1, limits clamped) are the other methods:
``"transpose"`` (Fig. 2.1, q_dot = K J^T e, gains half the trace bound of NOTES
section 2), ``"transpose-robust"`` (the gains k_i / max(|j_i|, eps) of Eq. 2.3-2.4),
``"pinv"`` (a Newton step, T k = 1) and ``"dls"``; they share LM's restart policy.

Joint limits: a configuration outside the limits is never a success. With
``joint_limits="reject"`` (default) LM steps are free, revolute joints are shifted by
whole turns into their limits, and a solution that still violates them is rejected (as
Robotics Toolbox's ``ik_LM``); with ``"project"`` every step is projected onto the limits.
Attempts that stall are restarted from configurations drawn uniformly within the limits
([-pi, pi] for unlimited joints) until success, the iteration budget, the restart cap
or the wall-clock budget, as TRAC-IK does.

Determinism: the restart configurations come from a counter-based generator keyed on
(seed, restart), so a given seed gives bitwise identical results across runs, processes
and threads, and :func:`solve_batch` target i with seed s gives exactly what
:func:`solve` gives for that target with seed s. The one exception is a wall-clock
``time_budget`` that actually binds: where it stops depends on the machine's speed.

Units: positions [m], angles [rad], time [s].
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache, lru_cache
from types import MappingProxyType
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import ROTATION_TOLERANCE, as_pose, positive_scalar, real_array
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.solve import _lm

__all__ = ["ATTEMPT_ITERATIONS", "METHODS", "REASONS", "BatchResult", "Method", "SolveResult", "solve", "solve_batch"]

FloatArray = NDArray[np.float64]
Method = Literal["lm", "transpose", "transpose-robust", "pinv", "dls"]
JointLimitMode = Literal["reject", "project"]

#: Valid ``method`` names.
METHODS: tuple[str, ...] = get_args(Method)
_LIMIT_MODES: tuple[str, ...] = get_args(JointLimitMode)

#: Default steps per attempt of each method (``attempt_iterations=None``).
ATTEMPT_ITERATIONS = MappingProxyType(
    {"lm": 30, "pinv": 100, "dls": 100, "transpose": 2000, "transpose-robust": 2000})

#: Reason names, indexed by the codes of :attr:`BatchResult.reason`.
REASONS = ("converged", "unreachable", "joint_limits", "iteration_budget", "time_budget")

# Sugihara's bias W_bar: 1e-3 l^2 in the paper, but that much damping turns the final
# Gauss-Newton convergence linear at near-singular targets (sigma_min^2 ~ 1e-4 m^2)
# and they stall short of 1e-6 m; 1e-9 [m^2] keeps A positive definite and barely acts.
_DAMPING_BIAS = 1e-9
# W_N = lambda E I + W_bar. Sugihara's lambda = 1 damps large errors so hard that a
# solve from a random seed takes ~1.5x the steps; lambda = 0.1 was the best of
# {1, 0.2, 0.1, 0.05, 0.01} on the benchmark robots (solve rate unchanged).
_DAMPING_SCALE = 0.1
# An attempt whose E = 1/2 |e|^2 is below this (|e| ~ 1.4e-2) while outside the limits is
# abandoned: it converges outside them. Saves ~10 % of the steps on the Panda.
_ABANDON_E = 1e-4
# lambda^2 of the "dls" method [task units^2]: 1 cm^2 keeps steps bounded near
# singularities and barely slows the final Newton-like convergence.
_CLIK_DAMPING = 1e-4


@dataclass(frozen=True, eq=False)
class SolveResult:
    """The outcome of one inverse-kinematics solve.

    Attributes:
        q: Joint values (n,) [rad] or [m], read-only, always within the joint limits:
            the solution, or the closest configuration found when ``success`` is False.
        success: Whether both errors are within the tolerances at ``q``.
        position_error: Norm of the task's position rows of p_d - p(q) [m] (0 if none).
        orientation_error: Norm of the task's rows of log(R_d R(q)^T), or the angle
            between the tool axis and its target for an axis task [rad] (0 if none).
        iterations: Steps taken, over all attempts (0 when q0 already solves it).
        restarts: Random restarts used (0 when the first attempt succeeded).
        time: Wall-clock time of the call [s].
        reason: ``"converged"``, or why not: ``"unreachable"`` (every attempt stalled at
            a non-zero error: out of reach, or a local minimum every restart found),
            ``"joint_limits"`` (the tolerances were met only outside the limits, or the
            best attempt stalled against one), ``"iteration_budget"`` (``max_iterations``
            spent, or every attempt hit its step cap while still improving) or
            ``"time_budget"``.
        method: The method used.
        task: The task solved.
    """

    q: FloatArray
    success: bool
    position_error: float
    orientation_error: float
    iterations: int
    restarts: int
    time: float
    reason: str
    method: str
    task: Task


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Outcomes of :func:`solve_batch`, one row per target; arrays are read-only.

    Attributes:
        q: Joint values (N, n), within the limits (see :class:`SolveResult`).
        success: (N,) bool.
        position_error: (N,) [m].
        orientation_error: (N,) [rad].
        iterations: (N,) int.
        restarts: (N,) int.
        reason: (N,) int8 codes into :data:`REASONS`.
        time: (N,) time per target inside the solver [s].
        seeds: (N,) uint64 seed of each target: ``solve(robot, targets[i], seed=seeds[i])``
            reproduces row i.
        elapsed: Wall-clock time of the whole call [s].
        method: The method used.
        task: The task solved.
    """

    q: FloatArray
    success: NDArray[np.bool_]
    position_error: FloatArray
    orientation_error: FloatArray
    iterations: NDArray[np.int64]
    restarts: NDArray[np.int64]
    reason: NDArray[np.int8]
    time: FloatArray
    seeds: NDArray[np.uint64]
    elapsed: float
    method: str
    task: Task

    def __len__(self) -> int:
        return int(self.success.shape[0])

    @property
    def reason_names(self) -> tuple[str, ...]:
        """The reason of each target as a name from :data:`REASONS`."""
        return tuple(REASONS[c] for c in self.reason)

    @property
    def success_rate(self) -> float:
        """Fraction of targets solved, in [0, 1] (1.0 for an empty batch)."""
        return float(self.success.mean()) if len(self) else 1.0

    def __getitem__(self, i: int) -> SolveResult:
        """Row i as a :class:`SolveResult` (its ``time`` is the solver time of that row)."""
        q = self.q[i].copy()
        q.setflags(write=False)
        return SolveResult(q, bool(self.success[i]), float(self.position_error[i]),
                           float(self.orientation_error[i]), int(self.iterations[i]),
                           int(self.restarts[i]), float(self.time[i]), REASONS[self.reason[i]],
                           self.method, self.task)


# ---------------------------------------------------------------------- checks
def _check_robot(robot: Robot) -> None:
    if not isinstance(robot, Robot):
        raise InputError(f"robot must be a kinverse Robot, got {type(robot).__name__}")


def _check_method(method: str) -> str:
    if not isinstance(method, str) or method not in METHODS:
        raise SolverError(f"unknown IK method {method!r}; valid methods are {list(METHODS)}")
    return method


def _count(value: int, name: str) -> int:
    if type(value) is not int and (isinstance(value, bool) or not isinstance(value, np.integer)):
        raise SolverError(f"{name} must be a non-negative integer, got {value!r}")
    if value < 0:
        raise SolverError(f"{name} must be a non-negative integer, got {value!r}")
    return int(value)


def _seed(value: int, name: str = "seed") -> np.uint64:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= int(value) < 2**64:
        raise SolverError(f"{name} must be an integer in [0, 2**64), got {value!r}")
    return np.uint64(int(value))


@cache
def _default_task(is_pose: bool) -> Task:
    # Cached: building a Task costs about 17 us, as much as a whole solve.
    return Task.pose() if is_pose else Task.position()


def _task_for(task: Task | None, is_pose: bool) -> Task:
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


def _check_q0(robot: Robot, q0: ArrayLike | None, name: str = "q0") -> FloatArray:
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
            f"limits {[(robot.lower[i], robot.upper[i]) for i in outside]})"
        )
    return np.array(q, dtype=float)


def _position_pose(p: FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _q0_array(robot: Robot, q0: ArrayLike | None) -> FloatArray:
    """q0 as a new (n,) float array, shape checked only (values are checked by the kernel)."""
    if q0 is None:
        return np.array(robot.home, dtype=float)
    if not (isinstance(q0, np.ndarray) and q0.dtype == np.float64):
        return _check_q0(robot, q0)  # lists, complex, text...: the full checks name the problem
    q = np.array(q0)
    return q if q.shape == (robot.dof,) else _check_q0(robot, q0)


def _target(target: ArrayLike, check: bool = True) -> tuple[FloatArray, bool]:
    """The target as a (4, 4) pose and whether it was a pose (else a position (3,)).

    With ``check=False`` only the shape is checked (the kernel checks the values).
    """
    arr = real_array(target, "target (a (4, 4) pose or a (3,) position)", finite=False)
    if arr.shape == (3,):
        if check and not np.all(np.isfinite(arr)):
            raise InputError("target position contains NaN or infinite values")
        return _position_pose(arr), False
    if arr.shape != (4, 4):
        raise InputError(f"target must be a (4, 4) pose or a (3,) position, got shape {arr.shape}")
    # A copy: numba dispatches read-only arrays some 50x more slowly.
    T = np.array(arr, order="C")
    if check and not _lm.is_rigid(T, ROTATION_TOLERANCE):
        as_pose(T, "target")
        raise InputError("target is not a rigid transform")  # as_pose is laxer: never here in practice
    return T, True


def _params(position_tolerance: float, orientation_tolerance: float, max_iterations: int,
            max_restarts: int, attempt_iterations: int, time_budget: float | None,
            joint_limits: str) -> FloatArray:
    """The kernel's parameter vector (see the ``P_*`` indices of :mod:`kinverse._lm`).

    Cached by argument values (the kernels never write it): checking and packing them
    costs a few microseconds, a fifth of a whole solve.
    """
    args = (position_tolerance, orientation_tolerance, max_iterations, max_restarts, attempt_iterations,
            time_budget, joint_limits)
    try:
        # Keyed on types too: True == 1 and 1.0 == 1, but only the int passes the checks.
        return _cached_params(tuple((type(a), a) for a in args))
    except TypeError:  # unhashable arguments: checked (and refused) without the cache
        return _checked_params(*args)


def _checked_params(position_tolerance: float, orientation_tolerance: float, max_iterations: int,
                    max_restarts: int, attempt_iterations: int, time_budget: float | None,
                    joint_limits: str) -> FloatArray:
    if not isinstance(joint_limits, str) or joint_limits not in _LIMIT_MODES:
        raise SolverError(f"unknown joint_limits mode {joint_limits!r}; valid modes are {list(_LIMIT_MODES)}")
    # One array from a list: this runs on every solve, and each numpy call costs ~0.5 us.
    return np.array([
        positive_scalar(position_tolerance, "position_tolerance [m]", error=SolverError),
        positive_scalar(orientation_tolerance, "orientation_tolerance [rad]", error=SolverError),
        _count(max_iterations, "max_iterations"),
        _count(max_restarts, "max_restarts"),
        _count(attempt_iterations, "attempt_iterations"),
        math.inf if time_budget is None else positive_scalar(time_budget, "time_budget [s]", error=SolverError),
        _DAMPING_BIAS,
        1.0 if joint_limits == "project" else 0.0,
        _DAMPING_SCALE,
        _ABANDON_E,
        ROTATION_TOLERANCE,
    ])


@lru_cache(maxsize=64)
def _cached_params(key: tuple[tuple[type, object], ...]) -> FloatArray:
    return _checked_params(*(value for _, value in key))  # type: ignore[arg-type]


# ---------------------------------------------------------------------- solve
def solve(
    robot: Robot,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    task: Task | None = None,
    method: Method = "lm",
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 500,
    attempt_iterations: int | None = None,
    time_budget: float | None = None,
    joint_limits: JointLimitMode = "reject",
    seed: int = 0,
) -> SolveResult:
    """Joint values q that put the tool at ``target``: f(q) = x_d (Eq. 1.1) within the limits.

    Args:
        robot: The robot.
        target: A tool pose (4, 4) in the world frame (checked to be a rigid transform),
            or a tool position (3,) [m].
        q0: Start configuration (n,) within the limits; ``robot.home`` when None.
        task: Rows to solve for (:class:`kinverse.tasks.Task`); the full pose for a pose
            target, the position for a position target.
        method: One of :data:`METHODS`.
        position_tolerance: Success threshold on the position error [m].
        orientation_tolerance: Success threshold on the orientation error [rad]. The
            defaults (1e-6 m, 1e-5 rad) are ten times inside TRAC-IK's 1e-5 criterion.
        max_iterations: Budget of steps over all attempts.
        max_restarts: Cap on random restarts after the first attempt.
        attempt_iterations: Steps per attempt before a restart; None for the method's
            default (:data:`ATTEMPT_ITERATIONS`: 30 for ``"lm"``, whose attempts also end
            when E has not dropped by 10 % in 6 steps; more for the linearly converging
            CLIK schemes).
        time_budget: Wall-clock budget [s], or None. When it binds, the result depends
            on the machine's speed (the one exception to determinism).
        joint_limits: ``"reject"`` or ``"project"`` for ``"lm"`` (see the module docstring);
            the CLIK methods always clamp each step onto the limits.
        seed: Seed of the restart configurations, an integer in [0, 2**64).

    Returns:
        A :class:`SolveResult`; not converging is ``success=False`` with a reason.

    Raises:
        InputError: for a target that is not a (4, 4) rigid transform or a finite (3,)
            position, or a q0 of the wrong shape, non-finite or outside the limits.
        SolverError: for an unknown method, a bad task, or non-positive tolerances,
            negative budgets or a bad seed.

    Examples:
        >>> from kinverse import robots, solve
        >>> panda = robots.load("panda")
        >>> target = panda.fk([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.4])
        >>> result = solve(panda, target)
        >>> result.success, result.reason
        (True, 'converged')
    """
    start = time.perf_counter()
    _check_robot(robot)
    _check_method(method)
    if method != "lm":
        T_d, is_pose = _target(target)
        q_start = _check_q0(robot, q0)
    else:
        # Shapes only: the kernel checks values, and the full checks run only to word an error.
        T_d, is_pose = _target(target, check=False)
        q_start = _q0_array(robot, q0)
    task = _task_for(task, is_pose)
    if attempt_iterations is None:
        attempt_iterations = ATTEMPT_ITERATIONS[method]
    params = _params(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                     attempt_iterations, time_budget, joint_limits)
    key = _seed(seed)
    if method != "lm":
        return _solve_clik(robot, T_d, q_start, task, method, params, key, start)
    out = np.empty(robot.dof)
    stats = np.empty(_lm.N_STATS)
    if _lm.solve_single(robot._packed, T_d, q_start, key, robot._limit_pairs, task._kernel_array,  # type: ignore[attr-defined]
                        params, out, stats) >= 0:
        _target(target)
        _check_q0(robot, q0)
        raise InputError("target or q0 rejected")  # the checks above name the problem first
    s = stats.tolist()
    out.setflags(write=False)
    reason = int(s[_lm.S_REASON])
    return SolveResult(out, reason == _lm.CONVERGED, s[_lm.S_POSITION_ERROR], s[_lm.S_ORIENTATION_ERROR],
                       int(s[_lm.S_ITERATIONS]), int(s[_lm.S_RESTARTS]), time.perf_counter() - start,
                       REASONS[reason], method, task)


def _clik_controller(robot: Robot, task: Task, method: str, q: FloatArray) -> object:
    """The CLIK controller of ``method`` for an off-line run with T = 1 starting at q."""
    from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
    from kinverse.clik.stability import trace_bound

    if method == "pinv":
        return PseudoInverse(1.0)  # T k = 1: a Newton step (NOTES section 2)
    if method == "dls":
        return DampedLeastSquares(1.0, damping=_CLIK_DAMPING)
    robust = method == "transpose-robust"
    # Half the sufficient bound T sum_i k_i |j_i|^2 < 2 (NOTES section 2) at the start of
    # the attempt; the loop's divergence check ends an attempt that outgrows it.
    bound = trace_bound(robot, q, 1.0, JacobianTranspose(1.0, robust=robust), task)
    gain = 0.5 * bound if math.isfinite(bound) else 1.0
    return JacobianTranspose(gain, robust=robust)


def _errors(robot: Robot, T_d: FloatArray, q: FloatArray, task: Task) -> tuple[float, float]:
    """Unweighted (position [m], orientation [rad]) errors on the task's rows at q."""
    T = robot.fk(q)
    rows = task.rows
    dp = (T_d[:3, 3] - T[:3, 3])[[r for r in rows if r < 3]]
    if task.axis is not None:
        a, a_d = T[:3, task.axis], T_d[:3, task.axis]
        return float(np.linalg.norm(dp)), float(math.atan2(np.linalg.norm(np.cross(a, a_d)), a @ a_d))
    angular = [r - 3 for r in rows if r >= 3]
    if not angular:
        return float(np.linalg.norm(dp)), 0.0
    from kinverse.transforms import so3_log

    w = so3_log(T_d[:3, :3] @ T[:3, :3].T)[angular]
    return float(np.linalg.norm(dp)), float(np.linalg.norm(w))


def _movable_task(robot: Robot, task: Task) -> Task | None:
    """The task without the rows the robot can never move (:attr:`Robot.moving_rows`).

    The closed loop refuses such rows (:meth:`Task.check_robot`), but as a solve target
    they are legitimate, as with ``"lm"``: their error cannot change, so it still counts
    in the success check (:func:`_errors` uses the full task). None when no row moves.
    """
    if task.axis is not None:
        return task  # the loop judges the axis rows jointly; left to it
    weights = np.where(robot.moving_rows, task.weights, 0.0)
    if np.array_equal(weights, task.weights):
        return task
    if not np.any(weights > 0):
        return None
    return Task(weights, name=task.name)


def _solve_clik(robot: Robot, T_d: FloatArray, q_start: FloatArray, task: Task, method: str,
                params: FloatArray, key: np.uint64, start: float) -> SolveResult:
    """A CLIK scheme run off-line (:func:`kinverse.converge`, T = 1, limits clamped) with restarts.

    The restart configurations are the same draws as for ``"lm"``. Each attempt runs until
    the weighted task error norm is below min_i(tolerance_i * w_i), which implies both
    tolerances, for at most ``attempt_iterations`` steps.
    """
    from kinverse.clik.loop import converge

    tol_p, tol_o = params[_lm.P_TOL_POSITION], params[_lm.P_TOL_ORIENTATION]
    loop_task = _movable_task(robot, task)
    if loop_task is None:  # nothing the joints can move: q_start is as good as any q
        p_err, o_err = _errors(robot, T_d, q_start, task)
        q_out = q_start.copy()
        q_out.setflags(write=False)
        ok = bool(p_err <= tol_p and o_err <= tol_o)
        return SolveResult(q_out, ok, p_err, o_err, 0, 0, time.perf_counter() - start,
                           "converged" if ok else "unreachable", method, task)
    max_iterations = int(params[_lm.P_MAX_ITERATIONS])
    max_restarts = int(params[_lm.P_MAX_RESTARTS])
    attempt_cap = max(1, int(params[_lm.P_ATTEMPT_ITERATIONS]))
    budget = params[_lm.P_TIME_BUDGET]
    w = loop_task.weights
    tolerance = min([tol_p * w[r] for r in loop_task.rows if r < 3]
                    + [tol_o * w[r] for r in loop_task.rows if r >= 3])
    limits = robot._limit_pairs
    q = q_start.copy()
    best = (math.inf, q_start.copy(), *_errors(robot, T_d, q_start, task))
    best_status = "max_iterations"
    iterations, attempt, reason = 0, 0, "unreachable"
    while True:
        remaining = budget - (time.perf_counter() - start)
        steps = min(attempt_cap, max_iterations - iterations)
        if remaining <= 0:
            reason = "time_budget"
            break
        if steps < 1:
            reason = "iteration_budget"
            break
        run = converge(robot, T_d, q, _clik_controller(robot, loop_task, method, q), dt=1.0, task=loop_task,
                       tolerance=tolerance, max_iterations=steps,
                       time_budget=None if math.isinf(remaining) else remaining, limits="clamp")
        iterations += max(len(run.q) - 1, 0)
        # The last finite iterate of this attempt (a diverged run keeps the steps before it).
        q_end = run.q[-1] if len(run.q) else q
        p_err, o_err = _errors(robot, T_d, q_end, task)
        score = (p_err / tol_p) ** 2 + (o_err / tol_o) ** 2
        if score < best[0]:
            best = (score, q_end.copy(), p_err, o_err)
            best_status = run.status
        if p_err <= tol_p and o_err <= tol_o:
            reason = "converged"
            break
        if run.status == "time_budget":
            reason = "time_budget"
            break
        if attempt >= max_restarts:
            at_limit = bool(np.any((best[1] <= robot.lower) | (best[1] >= robot.upper)))
            reason = ("iteration_budget" if best_status == "max_iterations"
                      else "joint_limits" if at_limit else "unreachable")
            break
        attempt += 1
        _lm.draw_configuration(key, attempt, limits, q)
    q_out = np.clip(best[1], robot.lower, robot.upper)
    q_out.setflags(write=False)
    return SolveResult(q_out, reason == "converged", best[2], best[3], iterations, attempt,
                       time.perf_counter() - start, reason, method, task)


# ---------------------------------------------------------------------- batch
def solve_batch(
    robot: Robot,
    targets: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    task: Task | None = None,
    method: Method = "lm",
    seeds: ArrayLike | None = None,
    seed: int = 0,
    workers: int | None = None,
    chunk_size: int | None = None,
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 500,
    attempt_iterations: int | None = None,
    time_budget: float | None = None,
    joint_limits: JointLimitMode = "reject",
) -> BatchResult:
    """Solve many targets: row i is what :func:`solve` gives for ``targets[i]`` with ``seeds[i]``.

    The throughput path: chunks of targets are solved by one compiled kernel that
    releases the GIL, on a pool of threads; memory beyond the results is a few arrays
    of size n^2 per thread, so a million targets fit. Results do not depend on
    ``workers`` or ``chunk_size``. Methods other than ``"lm"`` run :func:`solve` per
    target on the same pool.

    Args:
        robot: The robot.
        targets: Tool poses (N, 4, 4) or tool positions (N, 3) [m].
        q0: Start configurations (N, n), or one (n,) for all; ``robot.home`` when None.
        task: As in :func:`solve`.
        method: One of :data:`METHODS`.
        seeds: Per-target seeds (N,) of non-negative integers; ``seed + i`` when None.
        seed: Base seed when ``seeds`` is None.
        workers: Threads; ``os.cpu_count()`` when None.
        chunk_size: Targets per task of the pool; when None about a quarter of
            N / workers, at most 1024.
        position_tolerance, orientation_tolerance, max_iterations, max_restarts,
        attempt_iterations, time_budget, joint_limits: As in :func:`solve`, per target
            (the time budget applies to each target) [m], [rad], [s].

    Returns:
        A :class:`BatchResult`.

    Raises:
        InputError: for a target (named by index) that is not a rigid transform or a finite
            position, or bad q0 rows.
        SolverError: as :func:`solve`, and for bad seeds, workers or chunk size.
    """
    start = time.perf_counter()
    _check_robot(robot)
    _check_method(method)
    arr = real_array(targets, "targets (an (N, 4, 4) or (N, 3) array)", finite=False)
    if arr.ndim == 3 and arr.shape[1:] == (4, 4):
        is_pose = True
        arr = np.ascontiguousarray(arr)
        bad = _lm.first_bad_pose(arr, ROTATION_TOLERANCE)
        if bad >= 0:
            as_pose(arr[bad], f"targets[{bad}]")
            raise InputError(f"targets[{bad}] is not a rigid transform")
    elif arr.ndim == 2 and arr.shape[1] == 3:
        is_pose = False
        arr = np.ascontiguousarray(arr)
        finite = np.isfinite(arr).all(axis=1)
        if not finite.all():
            raise InputError(f"targets[{int(np.argmin(finite))}] contains NaN or infinite values")
    else:
        raise InputError(f"targets must be an (N, 4, 4) pose or (N, 3) position array, got shape {arr.shape}")
    task = _task_for(task, is_pose)
    N = arr.shape[0]
    n = robot.dof
    Q0 = _batch_q0(robot, q0, N)
    if attempt_iterations is None:
        attempt_iterations = ATTEMPT_ITERATIONS[method]
    params = _params(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                     attempt_iterations, time_budget, joint_limits)
    seed_array = _batch_seeds(seeds, seed, N)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise SolverError(f"workers must be a positive integer, got {workers!r}")
    if chunk_size is None:
        chunk_size = max(1, min(1024, -(-N // (4 * int(workers)))))
    elif isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise SolverError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    chunk_size = int(chunk_size)

    q_out = np.empty((N, n))
    stats = np.empty((N, _lm.N_STATS))
    limits = robot._limit_pairs
    task_array = task._kernel_array

    def run(lo: int) -> None:
        hi = min(N, lo + chunk_size)
        block = arr[lo:hi]
        if not block.flags.writeable:
            block = block.copy()  # numba dispatches read-only arrays far more slowly
        if not is_pose:
            poses = np.zeros((hi - lo, 4, 4))
            poses[:, 0, 0] = poses[:, 1, 1] = poses[:, 2, 2] = poses[:, 3, 3] = 1.0
            poses[:, :3, 3] = block
            block = poses
        starts = Q0 if Q0.shape[0] == 1 else Q0[lo:hi]
        if method == "lm":
            bad = _lm.solve_chunk(robot._packed, block, starts, seed_array[lo:hi], limits,  # type: ignore[attr-defined]
                                  task_array, params, q_out[lo:hi], stats[lo:hi])
            if bad >= 0:  # checked above already; never leave unsolved rows in the result
                raise InputError(f"targets[{lo + bad}] or its q0 was rejected by the solver")
            return
        for k in range(hi - lo):
            r = solve(robot, block[k], starts[k if starts.shape[0] > 1 else 0], task=task, method=method,
                      position_tolerance=position_tolerance, orientation_tolerance=orientation_tolerance,
                      max_iterations=max_iterations, max_restarts=max_restarts,
                      attempt_iterations=attempt_iterations, time_budget=time_budget,
                      joint_limits=joint_limits, seed=int(seed_array[lo + k]))
            q_out[lo + k] = r.q
            stats[lo + k] = (r.position_error, r.orientation_error, r.iterations, r.restarts,
                             REASONS.index(r.reason), r.time)

    starts_at = range(0, N, chunk_size)
    if workers == 1 or N <= chunk_size:
        for lo in starts_at:
            run(lo)
    else:
        with ThreadPoolExecutor(max_workers=int(workers)) as pool:
            for f in [pool.submit(run, lo) for lo in starts_at]:
                f.result()

    reason = stats[:, _lm.S_REASON].astype(np.int8)
    fields = {
        "q": q_out,
        "success": reason == _lm.CONVERGED,
        "position_error": np.ascontiguousarray(stats[:, _lm.S_POSITION_ERROR]),
        "orientation_error": np.ascontiguousarray(stats[:, _lm.S_ORIENTATION_ERROR]),
        "iterations": stats[:, _lm.S_ITERATIONS].astype(np.int64),
        "restarts": stats[:, _lm.S_RESTARTS].astype(np.int64),
        "reason": reason,
        "time": np.ascontiguousarray(stats[:, _lm.S_TIME]),
        "seeds": seed_array,
    }
    for a in fields.values():
        a.setflags(write=False)
    return BatchResult(**fields, elapsed=time.perf_counter() - start, method=method, task=task)


def _batch_q0(robot: Robot, q0: ArrayLike | None, N: int) -> FloatArray:
    if q0 is None:
        return np.array(robot.home, dtype=float)[np.newaxis]
    arr = np.array(robot.check_q(q0, "q0"), order="C")
    if arr.shape == (robot.dof,):
        return _check_q0(robot, arr)[np.newaxis]
    if arr.shape != (N, robot.dof):
        raise InputError(f"q0 must have shape ({robot.dof},) or ({N}, {robot.dof}), got {arr.shape}")
    outside = (arr < robot.lower) | (arr > robot.upper)
    if outside.any():
        row = int(np.flatnonzero(outside.any(axis=1))[0])
        _check_q0(robot, arr[row], f"q0[{row}]")
    return np.ascontiguousarray(arr)


def _batch_seeds(seeds: ArrayLike | None, seed: int, N: int) -> NDArray[np.uint64]:
    if seeds is None:
        base = int(_seed(seed))
        if base + N > 2**64:
            raise SolverError(f"seed + N must stay below 2**64, got seed {seed} and N {N}")
        return np.arange(N, dtype=np.uint64) + np.uint64(base)
    try:
        arr = np.asarray(seeds)
    except (TypeError, ValueError):
        raise SolverError(f"seeds must be N = {N} non-negative integers, got {type(seeds).__name__}") from None
    if arr.shape != (N,) or not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == object):
        raise SolverError(f"seeds must be N = {N} integers, got shape {arr.shape} and dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.signedinteger) and (arr < 0).any():
        raise SolverError("seeds must be non-negative integers")
    if arr.dtype == object:
        return np.array([_seed(s, "seeds[i]") for s in arr], dtype=np.uint64)
    return np.ascontiguousarray(arr.astype(np.uint64))
