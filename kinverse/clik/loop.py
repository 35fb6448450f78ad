"""The discrete-time closed loop of Fig. 2.1: on-line tracking, off-line convergence, one step.

At sampling time T the loop computes, for k = 0, 1, ...::

    e_k = x̂_k - f(q_k)            task error (Task.linearize)
    q̇_k = law(q_k, J_k, e_k, ẋ̂_k)
    q̇_k -> the joint velocity policy (velocity_limits)
    q_{k+1} = q_k + T q̇_k          Euler, then the joint-limit policy

- :func:`track` follows a :class:`~kinverse.trajectories.Trajectory` (on-line use);
- :func:`converge` drives q to a constant target (off-line use, the Lemma's steady
  state e = 0);
- :class:`ClosedLoop` is one step for a user's own real-time loop.

All three share one step and one driver (:func:`_drive`: stopping, time budget,
recording). The step is compiled (:mod:`kinverse.clik._loop_kernels`) when the law has a
compiled form (:meth:`~kinverse.clik.laws.Law.compiled`) and so do its null-space terms;
otherwise it runs the law's Python step (a user's law, a subclass that overrides its
step, a user's null-space callable).

Joint limits (``limits``):

- ``"clamp"``: q_{k+1} is clipped to the limits; the recorded q̇_k is the rate actually
  applied, (q_{k+1} - q_k) / T, and each clamping is recorded as an event.
- ``"null_space"``: laws with a null-space term (PseudoInverse): Liégeois joint-limit
  avoidance (:class:`~kinverse.clik.laws.JointLimitAvoidance`, gain ``limit_gain``) is added
  to the law's null-space term, and q is still clamped as a last resort.
- ``"ignore"``: limits are not enforced (nor is q0 checked against them); only the
  near-limit events are recorded.

Joint velocity limits (``velocity_limits``, the robot's :attr:`~kinverse.Robot.velocity_limits`):
``"scale"`` multiplies q̇ by the largest s <= 1 that brings every |q̇_i| within its limit
(the direction of q̇ is kept), ``"clip"`` clips each rate, None ignores them. Steps where
a rate was at its limit are recorded as ``"velocity_scaled"``/``"velocity_clipped"`` events.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, positive_int, positive_scalar
from kinverse.clik import frames_loop
from kinverse.clik.closed_loop import (
    LIMIT_POLICIES,
    VELOCITY_POLICIES,
    ClosedLoop,
    LimitPolicy,
    VelocityPolicy,
)
from kinverse.clik.frames_result import FramesTrackResult
from kinverse.clik.hierarchy import sample_steps
from kinverse.clik.laws.base import Law
from kinverse.clik.result import Event, TrackResult, read_only
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot

if TYPE_CHECKING:
    from kinverse.model.tree import Model

__all__ = ["LIMIT_POLICIES", "VELOCITY_POLICIES", "ClosedLoop", "Event", "TrackResult", "converge", "track"]

FloatArray = NDArray[np.float64]
# Steps between two looks at the clock in a compiled chunk (a step costs a few us).
_CLOCK_EVERY = 64


# ---------------------------------------------------------------------- the driver
def _python_run(loop: ClosedLoop, T_d: FloatArray, twists: FloatArray, dts: FloatArray, Q: FloatArray,
                QD: FloatArray, G: list[FloatArray], E6: FloatArray, start: int, stop: int, tolerance: float,
                bound: float) -> tuple[int, int]:
    """The Python half of the driver: the same contract as the compiled ``run`` kernels of
    :mod:`kinverse.clik._loop_kernels`."""
    rows = list(loop.task.rows)
    constant = T_d.shape[0] == 1
    for k in range(start, stop):
        i = 0 if constant else k
        qdot, q_next, e, g = loop._python_step(Q[k], T_d[i], twists[i], float(dts[i]))
        norm = float(np.sqrt(e @ e))
        if not (norm <= bound) or not np.all(np.isfinite(q_next)):
            return 2, k
        QD[k] = qdot
        E6[k] = 0.0
        E6[k, rows] = e
        G.append(g)
        if norm <= tolerance:
            return 0, k
        if k + 1 < Q.shape[0]:
            Q[k + 1] = q_next
    return 1, stop


def _drive(loop: ClosedLoop, q: FloatArray, T_d: FloatArray, twists: FloatArray, dts: FloatArray, rows: int,
           tolerance: float, bound: float, budget: float | None,
           start_time: float) -> tuple[str, int, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Run up to ``rows`` steps from q; the one loop of :func:`track` and :func:`converge`.

    Returns:
        ``(status, K, Q, QD, E, G)``: status ``"ran"``, ``"converged"``, ``"diverged"`` or
        ``"time_budget"``; the first K rows of the (rows, ...) arrays are valid steps.
    """
    n = loop.robot.dof
    compiled = loop._cfg is not None
    # Buffers grow by doubling, so a large iteration cap costs nothing until used; one spare
    # row takes the q_next of a chunk's last step.
    cap = rows if T_d.shape[0] > 1 else min(rows, 256)
    Q, QD, G, E6 = np.empty((cap + 1, n)), np.empty((cap + 1, n)), np.empty((cap + 1, n)), np.empty((cap + 1, 6))
    G_rows: list[FloatArray] = []
    Q[0] = q
    chunk = rows if budget is None else _CLOCK_EVERY if compiled else 1
    k, status, last = 0, "ran", rows - 1
    while k < rows:
        if k >= cap:
            new = min(rows, 2 * cap)
            Q, QD, G, E6 = (np.concatenate([a, np.empty((new - cap,) + a.shape[1:])]) for a in (Q, QD, G, E6))
            cap = new
        stop = min(cap, k + chunk)
        if compiled:
            code, at = loop._kernels[1](loop._chain, loop._cfg, T_d, twists, dts, Q, QD, G, E6, k, stop,  # type: ignore[index]
                                        tolerance, bound)
        else:
            code, at = _python_run(loop, T_d, twists, dts, Q, QD, G_rows, E6, k, stop, tolerance, bound)
        if code != 1:
            status, last = ("converged" if code == 0 else "diverged"), at
            break
        k = stop
        if budget is not None and k < rows and time.perf_counter() - start_time > budget:
            status, last = "time_budget", k - 1
            break
    K = last if status == "diverged" else last + 1
    E = E6[:K, list(loop.task.rows)]
    if not compiled:
        G = np.array(G_rows[:K]).reshape(K, -1) if K else np.empty((0, n))
    elif loop._task_gains is not None:
        G = np.broadcast_to(loop._task_gains, (K, loop._task_gains.size))
    return status, K, Q[:K], QD[:K], E, G[:K]


def _result(loop: ClosedLoop, t: FloatArray, Q: FloatArray, QD: FloatArray, E: FloatArray, G: FloatArray,
            status: str, diverged_at: int | None, dt: float, poses: FloatArray) -> TrackResult:
    E = np.ascontiguousarray(E)
    norms = np.sqrt(np.einsum("ij,ij->i", E, E))
    Q, QD = np.ascontiguousarray(Q), np.ascontiguousarray(QD)
    read_only(Q, QD, E, G, norms)
    t = np.array(t)
    read_only(t)
    return TrackResult(t, Q, QD, E, norms, G, status, diverged_at, loop.task, repr(loop.controller), dt,
                       loop.robot, poses, loop.law.singular_threshold, loop.velocity_limits)


# ---------------------------------------------------------------------- track
@overload
def track(robot: Robot, trajectory: Trajectory, q0: ArrayLike, controller: Law, dt: float | None = None,
          task: Task | None = None, limits: LimitPolicy = "clamp", divergence: float = 1.0,
          limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None) -> TrackResult: ...
@overload
def track(robot: Model, trajectory: object, q0: ArrayLike, controller: Law, dt: float | None = None,
          task: Mapping[str, Task] | None = None, limits: LimitPolicy = "clamp", divergence: float = 1.0,
          limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None, *, free: Sequence[str] | None = None,
          locked: Mapping[str, float] | Sequence[str] | None = None) -> FramesTrackResult: ...
def track(robot: Robot | Model, trajectory: object, q0: ArrayLike, controller: Law, dt: float | None = None,
          task: Task | Mapping[str, Task] | None = None, limits: LimitPolicy = "clamp", divergence: float = 1.0,
          limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None, *,
          free: Sequence[str] | None = None, locked: Mapping[str, float] | Sequence[str] | None = None
          ) -> TrackResult | FramesTrackResult:
    """Track a desired trajectory with the discrete-time closed loop (on-line use of Fig. 2.1).

    Args:
        robot: The robot.
        trajectory: Desired poses and twists; the loop runs one step per sample.
        q0: Initial joint values (n,), within the limits unless ``limits="ignore"``.
        controller: A control law (JacobianTranspose, PseudoInverse, DampedLeastSquares, ...).
        dt: Sampling time T [s]; None uses the trajectory's own steps. A value different
            from a uniform trajectory's step is refused (no resampling).
        task: The task; the tool position by default.
        limits: ``"clamp"``, ``"null_space"`` or ``"ignore"`` (see the module docstring).
        divergence: Bound on ‖e_k‖ [task units]: past it (or on non-finite values) the
            run stops with status ``"diverged"``. Default 1.0 (1 m for a position task).
        limit_gain: Joint-limit avoidance gain for ``limits="null_space"``.
        velocity_limits: ``"scale"``, ``"clip"`` or None (see the module docstring).
        free: With a Model: the joints that may move (default: all that move a target frame).
        locked: With a Model: the joints held (names, or ``{name: value}``).

    Returns:
        A :class:`TrackResult` with status ``"completed"`` or ``"diverged"``. With a
        :class:`~kinverse.Model` for ``robot`` and ``{frame: Trajectory}`` (or a list of levels:
        task priority) for ``trajectory``, a :class:`~kinverse.clik.frames_result.FramesTrackResult`
        (:mod:`kinverse.clik.frames_loop`; ``task`` is then ``{frame: Task}``).

    Raises:
        InputError: for a bad q0 or trajectory.
        SolverError: for bad dt, limits, divergence, or a task the robot cannot have.
    """
    if type(robot) is not Robot and frames_loop.is_model(robot):  # several frames: kinverse.clik.frames_loop
        return frames_loop.track(robot, trajectory, q0, controller, dt, task, limits, divergence,  # type: ignore[arg-type]
                                 limit_gain, velocity_limits, free=free, locked=locked)
    if not isinstance(trajectory, Trajectory):
        if frames_loop.per_frame(trajectory):
            frames_loop.refuse_targets_for_robot(robot, "trajectory")
        raise InputError(f"trajectory must be a kinverse.trajectories.Trajectory, got {type(trajectory).__name__}")
    if free is not None or locked is not None:
        frames_loop.refuse_subset_for_robot(robot)
    bound = positive_scalar(divergence, "divergence bound", error=SolverError)
    dts, mean_dt = sample_steps(trajectory.t, dt, "the trajectory")
    loop = ClosedLoop(robot, controller, Task.position() if task is None else task, float(dts[0]), limits,  # type: ignore[arg-type]
                      limit_gain, velocity_limits)
    q = loop.check_start(q0)
    N = len(trajectory)
    poses = np.ascontiguousarray(trajectory.poses)
    twists = np.ascontiguousarray(trajectory.twists)
    if N == 1:  # the driver reads a single row as a constant target
        poses, twists = poses[:1], twists[:1]
    status, K, Q, QD, E, G = _drive(loop, q, poses, twists, dts, N, -1.0, bound, None, 0.0)
    return _result(loop, trajectory.t[:K], Q, QD, E, G, "diverged" if status == "diverged" else "completed",
                   K if status == "diverged" else None, mean_dt, trajectory.poses[:K])


# ---------------------------------------------------------------------- converge
@overload
def converge(robot: Robot, target_pose: ArrayLike, q0: ArrayLike, controller: Law, dt: float = 1.0,
             task: Task | None = None, tolerance: float = 1e-6, max_iterations: int = 1000,
             time_budget: float | None = None, limits: LimitPolicy = "clamp", divergence: float = 10.0,
             limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None) -> TrackResult: ...
@overload
def converge(robot: Model, target_pose: object, q0: ArrayLike, controller: Law, dt: float = 1.0,
             task: Mapping[str, Task] | None = None, tolerance: float = 1e-6, max_iterations: int = 1000,
             time_budget: float | None = None, limits: LimitPolicy = "clamp", divergence: float = 10.0,
             limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None, *, free: Sequence[str] | None = None,
             locked: Mapping[str, float] | Sequence[str] | None = None) -> FramesTrackResult: ...
def converge(robot: Robot | Model, target_pose: object, q0: ArrayLike, controller: Law, dt: float = 1.0,
             task: Task | Mapping[str, Task] | None = None, tolerance: float = 1e-6, max_iterations: int = 1000,
             time_budget: float | None = None, limits: LimitPolicy = "clamp", divergence: float = 10.0,
             limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None, *,
             free: Sequence[str] | None = None, locked: Mapping[str, float] | Sequence[str] | None = None
             ) -> TrackResult | FramesTrackResult:
    """Drive q toward a constant target with the closed loop (off-line use of Fig. 2.1).

    The loop of :func:`track` with x̂ constant and ẋ̂ = 0, stopped when ‖e_k‖ <= tolerance.
    With the default T = 1 the gains are step sizes per iteration.

    Args:
        robot: The robot.
        target_pose: Desired tool pose (4, 4).
        q0: Initial joint values (n,).
        controller: A control law.
        dt: Sampling time T [s] (> 0).
        task: The task; the tool position by default.
        tolerance: Stop when ‖e_k‖ <= tolerance [task units] (> 0).
        max_iterations: Iteration cap (>= 1).
        time_budget: Optional wall-clock budget [s]: the clock is read after every step of
            the Python path and every 64 steps of the compiled one.
        limits: ``"clamp"``, ``"null_space"`` or ``"ignore"``.
        divergence: The run has diverged when ‖e_k‖ > divergence * max(‖e_0‖, tolerance)
            or a value is not finite. Default 10.
        limit_gain: Joint-limit avoidance gain for ``limits="null_space"``.
        velocity_limits: ``"scale"``, ``"clip"`` or None.
        free: With a Model: the joints that may move (default: all that move a target frame).
        locked: With a Model: the joints held (names, or ``{name: value}``).

    Returns:
        A :class:`TrackResult` whose status is ``"converged"``, ``"max_iterations"``,
        ``"time_budget"`` or ``"diverged"``; the last row is the final iterate. With a
        :class:`~kinverse.Model` and ``{frame: pose or position}`` (or a list of levels), a
        :class:`~kinverse.clik.frames_result.FramesTrackResult` (:mod:`kinverse.clik.frames_loop`).

    Raises:
        InputError: for a bad target or q0.
        SolverError: for bad dt, tolerance, budgets, limits or task.
    """
    if type(robot) is not Robot and frames_loop.is_model(robot):  # several frames: kinverse.clik.frames_loop
        return frames_loop.converge(robot, target_pose, q0, controller, dt, task, tolerance,  # type: ignore[arg-type]
                                    max_iterations, time_budget, limits, divergence, limit_gain, velocity_limits,
                                    free=free, locked=locked)
    if type(target_pose) is not np.ndarray and frames_loop.per_frame(target_pose):
        frames_loop.refuse_targets_for_robot(robot, "target_pose")
    if free is not None or locked is not None:
        frames_loop.refuse_subset_for_robot(robot)
    T_d = np.ascontiguousarray(as_pose(target_pose, "target_pose"))  # type: ignore[arg-type]
    tol = positive_scalar(tolerance, "tolerance", error=SolverError)
    ratio = positive_scalar(divergence, "divergence ratio", error=SolverError)
    iterations = positive_int(max_iterations, "max_iterations", error=SolverError)
    budget = None if time_budget is None else positive_scalar(time_budget, "time_budget [s]", error=SolverError)
    start_time = time.perf_counter()
    loop = ClosedLoop(robot, controller, Task.position() if task is None else task, dt, limits, limit_gain,  # type: ignore[arg-type]
                      velocity_limits)
    q = loop.check_start(q0)
    e0 = loop.task.error(T_d, robot.fk(q))
    bound = ratio * max(float(np.linalg.norm(e0)), tol)
    status, K, Q, QD, E, G = _drive(loop, q, T_d[None], loop._zero_twist[None], np.array([loop.dt]),
                                    iterations + 1, tol, bound, budget, start_time)
    status = "max_iterations" if status == "ran" else status
    t = np.arange(K, dtype=float) * loop.dt
    return _result(loop, t, Q, QD, E, G, status, K if status == "diverged" else None, loop.dt,
                   np.broadcast_to(T_d, (K, 4, 4)))
