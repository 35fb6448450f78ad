"""The discrete-time closed loop of Fig. 2.1: on-line tracking, off-line convergence, one step.

At sampling time T the loop computes, for k = 0, 1, ...::

    e_k = x̂_k - f(q_k)            task error (Task.linearize)
    q̇_k = controller(q_k, J_k, e_k, ẋ̂_k)
    q_{k+1} = q_k + T q̇_k          Euler, then the joint-limit policy

- :func:`track` follows a :class:`~kinverse.trajectories.Trajectory` (on-line use);
- :func:`converge` drives q to a constant target (off-line use, the Lemma's steady
  state e = 0);
- :class:`ClosedLoop` is one step for a user's own real-time loop.

All three share one step: on row tasks the Jacobian-transpose family, damped least
squares and the pseudo-inverse without a null-space term run the compiled kernels of
:mod:`kinverse.clik._laws` (the loop and the step call the same compiled step); every other
combination (axis tasks, null-space criteria, user controllers) runs
:meth:`ClosedLoop._python_step`, whose controllers call the same compiled laws.

Joint limits (``limits``):

- ``"clamp"``: q_{k+1} is clipped to the limits; the recorded q̇_k is the rate actually
  applied, (q_{k+1} - q_k) / T, and each clamping is recorded as an event.
- ``"null_space"``: PseudoInverse only: Liégeois joint-limit avoidance
  (:class:`~kinverse.controllers.JointLimitAvoidance`, gain ``limit_gain``) is added to
  the controller's null-space term, and q is still clamped as a last resort.
- ``"ignore"``: limits are not enforced (nor is q0 checked against them); only the
  near-limit events are recorded.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, positive_scalar, real_array
from kinverse.clik import _laws
from kinverse.clik.controllers import (
    _RULES,
    DampedLeastSquares,
    JacobianTranspose,
    JointLimitAvoidance,
    PseudoInverse,
)
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot

__all__ = ["LIMIT_POLICIES", "ClosedLoop", "Event", "TrackResult", "converge", "track"]

FloatArray = NDArray[np.float64]
LimitPolicy = Literal["clamp", "null_space", "ignore"]
LIMIT_POLICIES = ("clamp", "null_space", "ignore")


class Event(NamedTuple):
    """A step where the run got near a singularity or a joint limit.

    ``kind`` is ``"singular"`` (task-Jacobian column ‖j_joint‖ fell below the singular
    threshold), ``"rank"`` (the smallest singular value of the task Jacobian fell below
    it; ``joint`` is -1), ``"limit"`` (joint within 1 % of its range from a limit) or
    ``"clamped"`` (the joint was held at a limit). Only the first step of each episode is
    recorded.
    """

    step: int
    kind: str
    joint: int


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


@dataclass(frozen=True, eq=False)
class TrackResult:
    """The record of a run of the closed loop, the same for every controller.

    Attributes:
        t: Times (N,) [s].
        q: Joint values (N, n).
        qdot: Joint rates applied (N, n), q[k + 1] = q[k] + T qdot[k].
        error: Task error e_k (N, m), weighted as the task defines (orientation rows are
            log(R_d Rᵀ), not desired - actual).
        error_norm: ‖e_k‖ (N,).
        gains: Gains applied (N, n) for the transpose family (the normalized k_i /
            max(‖j_i‖, eps) when robust), (N, m) task-row gains for the inverse family.
        status: ``"completed"`` (track ran every step), ``"converged"``,
            ``"max_iterations"``, ``"time_budget"`` (converge) or ``"diverged"``.
        diverged_at: The step at which the run diverged (non-finite values or the error
            past the divergence bound), else None; the arrays hold steps before it.
        task: The task.
        controller: The controller's repr.
        dt: Sampling time T [s] (the mean step for a non-uniform trajectory).
        robot: The robot.
        desired_poses: Desired tool poses (N, 4, 4).
        singular_threshold: Column-norm / singular-value level of the ``"singular"`` and
            ``"rank"`` events.
    """

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    error: FloatArray
    error_norm: FloatArray
    gains: FloatArray
    status: str
    diverged_at: int | None
    task: Task
    controller: str
    dt: float
    robot: Robot
    desired_poses: FloatArray
    singular_threshold: float = 0.01

    @property
    def success(self) -> bool:
        """True when the run completed (track) or converged (converge)."""
        return self.status in ("completed", "converged")

    @property
    def steps(self) -> int:
        """Number of recorded steps N."""
        return int(self.t.size)

    def _values(self, poses: FloatArray) -> FloatArray:
        N = poses.shape[0]
        six = np.empty((N, 6))
        six[:, :3] = poses[:, :3, 3]
        if self.task.axis is None:
            _laws.rotation_vectors(np.ascontiguousarray(poses), six[:, 3:])
        else:
            six[:, 3:] = poses[:, :3, self.task.axis]
        out = six[:, list(self.task.rows)]
        out.setflags(write=False)
        return out

    @cached_property
    def desired(self) -> FloatArray:
        """Desired task values (N, m), unweighted: position [m], then the rotation vector
        [rad] of R_d (row tasks) or the desired tool-axis direction (axis task)."""
        return self._values(self.desired_poses)

    @cached_property
    def actual(self) -> FloatArray:
        """Actual task values (N, m), as :attr:`desired` for f(q_k)."""
        return self._values(self.robot.fk(self.q) if self.steps else np.zeros((0, 4, 4)))

    @cached_property
    def events(self) -> tuple[Event, ...]:
        """Near-singularity and near-limit episodes, by step."""
        if self.q.shape[0] == 0:
            return ()
        J = self.robot.jacobian(self.q)
        if self.task.axis is None:
            rows = list(self.task.rows)
            J = J[:, rows] * self.task.weights[rows][None, :, None]
        flags: list[tuple[str, NDArray[np.bool_]]] = []
        flags.append(("singular", np.linalg.norm(J, axis=1) < self.singular_threshold))
        sv = np.linalg.svd(J, compute_uv=False)
        flags.append(("rank", (sv[:, -1] < self.singular_threshold)[:, None]))
        lo, hi = self.robot.lower, self.robot.upper
        span = np.where(np.isfinite(hi - lo), hi - lo, np.inf)
        near = np.minimum(self.q - lo, hi - self.q) < 0.01 * span
        flags.append(("limit", near))
        flags.append(("clamped", (self.q == lo) | (self.q == hi)))
        events = []
        for kind, f in flags:
            rising = f & ~np.vstack([np.zeros((1, f.shape[1]), bool), f[:-1]])
            for step, joint in zip(*np.nonzero(rising)):
                events.append(Event(int(step), kind, -1 if kind == "rank" else int(joint)))
        return tuple(sorted(events))

    def __repr__(self) -> str:
        return (f"TrackResult(status={self.status!r}, steps={self.steps}, "
                f"max_error={float(self.error_norm.max()) if self.steps else float('nan'):.3g}, "
                f"final_error={float(self.error_norm[-1]) if self.steps else float('nan'):.3g}, "
                f"controller={self.controller})")


class _SumNullSpace:
    """q̇0 = the user's criterion + joint-limit avoidance."""

    def __init__(self, first: Callable[[FloatArray], FloatArray], second: Callable[[FloatArray], FloatArray]):
        self.first, self.second = first, second

    def __call__(self, q: FloatArray) -> FloatArray:
        return np.asarray(self.first(q)) + np.asarray(self.second(q))

    def __repr__(self) -> str:
        return f"{self.first!r} + {self.second!r}"


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """One step of the closed loop, for a user's own real-time loop (same code as :func:`track`).

    Args:
        robot: The robot.
        controller: A controller of :mod:`kinverse.controllers`.
        task: What the loop controls; the tool position by default.
        dt: Sampling time T > 0 [s].
        limits: ``"clamp"``, ``"null_space"`` (PseudoInverse only) or ``"ignore"``.
        limit_gain: Gain [1/s] of the joint-limit avoidance of ``"null_space"``. Default
            100: with the gradient of NOTES section 6 (1/n of (q - q̄)/range²), a Panda
            joint is pulled toward mid-range at about 0.4 (q - q̄) [rad/s]. **Assumed**.

    Raises:
        SolverError: for T <= 0, an unknown limit policy, ``"null_space"`` without a
            PseudoInverse, or a task the robot cannot have.

    Examples:
        >>> import numpy as np
        >>> from kinverse import robots, JacobianTranspose, ClosedLoop
        >>> robot = robots.load("panda")
        >>> loop = ClosedLoop(robot, JacobianTranspose(5.0, robust=True), dt=1e-3)
        >>> qdot, q_next = loop.step(robot.home, robot.fk(robot.home))
        >>> float(np.abs(qdot).max())
        0.0
    """

    robot: Robot
    controller: object
    task: Task = dataclasses.field(default_factory=Task.position)
    dt: float = 1e-3
    limits: LimitPolicy = "clamp"
    limit_gain: float = 100.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "dt", positive_scalar(self.dt, "sampling time dt [s]", error=SolverError))
        if not isinstance(self.limits, str) or self.limits not in LIMIT_POLICIES:
            raise SolverError(f"unknown limits policy {self.limits!r}; valid policies are {list(LIMIT_POLICIES)}")
        if not hasattr(self.controller, "joint_velocity"):
            raise SolverError(f"controller must have a joint_velocity(q, J, e, xdot_d) method, got {self.controller!r}")
        if not isinstance(self.task, Task):
            raise SolverError(f"task must be a kinverse Task, got {self.task!r}")
        self.task.check_robot(self.robot)
        law = self.controller
        if self.limits == "null_space":
            if not isinstance(law, PseudoInverse):
                raise SolverError('limits="null_space" needs a PseudoInverse controller (it avoids limits through '
                                  f'the null space of J); got {type(law).__name__}; use "clamp" or "ignore"')
            avoid = JointLimitAvoidance(self.robot, positive_scalar(self.limit_gain, "limit_gain", error=SolverError))
            law = dataclasses.replace(law, null_space=avoid if law.null_space is None
                                      else _SumNullSpace(law.null_space, avoid))
        set_(self, "_law", law)
        n = self.robot.dof
        transpose = isinstance(law, JacobianTranspose)
        inverse = isinstance(law, DampedLeastSquares) or (isinstance(law, PseudoInverse) and law.null_space is None)
        compiled = (transpose or inverse) and self.task.axis is None
        set_(self, "_compiled", compiled)
        set_(self, "_clamp", self.limits != "ignore")
        if compiled:
            base = _laws.CFG_GAINS + 3 * n
            cfg = np.zeros(base + 10)
            cfg[3] = self.dt
            cfg[4] = 1.0 if self.limits != "ignore" else 0.0
            cfg[5:11] = self.task.weights
            cfg[_laws.CFG_GAINS + n:_laws.CFG_GAINS + 2 * n] = self.robot.lower
            cfg[_laws.CFG_GAINS + 2 * n:base] = self.robot.upper
            if transpose:
                cfg[0] = 1.0 if law.robust else 0.0
                cfg[1] = law.threshold
                cfg[2] = 1.0 if law.feedforward else 0.0
                cfg[_laws.CFG_GAINS:_laws.CFG_GAINS + n] = law.joint_gains(n)
            else:
                task_gains = law.applied_gains(np.zeros((self.task.m, n)))
                cfg[base + 4 + np.array(self.task.rows)] = task_gains
                set_(self, "_task_gains", task_gains)
                if isinstance(law, PseudoInverse):
                    cfg[base] = 1.0
                    cfg[base + 3] = law.damping_floor
                else:
                    cfg[base] = 2.0
                    cfg[base + 1] = _RULES.index(law.rule)
                    cfg[base + 2] = law.damping
                    cfg[base + 3] = law.threshold
            # Private and writable: numba dispatches read-only arrays more slowly.
            set_(self, "_cfg", cfg)
            set_(self, "_zero_twist", np.zeros(6))

    # ------------------------------------------------------------------ checks
    def check_start(self, q0: ArrayLike) -> FloatArray:
        """q0 as (n,) floats; outside the limits is refused unless ``limits="ignore"``.

        Raises:
            InputError: for a wrong shape, NaN, or q0 outside the limits.
        """
        q = self.robot.check_q(q0, "q0")
        if q.shape != (self.robot.dof,):
            raise InputError(f"q0 must have shape ({self.robot.dof},), got {q.shape}")
        if self.limits != "ignore":
            out = np.flatnonzero((q < self.robot.lower) | (q > self.robot.upper))
            if out.size:
                names = [self.robot.joint_names[i] for i in out]
                raise InputError(f"q0 is outside the joint limits at joints {names} "
                                 f"(values {q[out].tolist()}); pass limits='ignore' to run anyway")
        return q

    def _gain_record(self, G: FloatArray) -> FloatArray:
        """The compiled loops record joint gains; the inverse family's task gains are constant."""
        task_gains = getattr(self, "_task_gains", None)
        return G if task_gains is None else np.broadcast_to(task_gains, (G.shape[0], task_gains.size))

    # ------------------------------------------------------------------ the step
    def _python_step(self, q: FloatArray, T_d: FloatArray, twist_d: FloatArray | None,
                     dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(q̇, q_next, e, applied gains) for any controller and task."""
        T, J = self.robot.fk_jacobian(q)
        e, J_task, xdot = self.task.linearize(T_d, T, J, twist_d)
        law = self._law  # type: ignore[attr-defined]
        qdot = np.asarray(law.joint_velocity(q, J_task, e, xdot), dtype=float)
        q_next = q + dt * qdot
        if self._clamp:  # type: ignore[attr-defined]
            q_next = np.clip(q_next, self.robot.lower, self.robot.upper)
            qdot = (q_next - q) / dt
        return qdot, q_next, e, np.asarray(law.applied_gains(J_task), dtype=float)

    def step(self, q: ArrayLike, T_d: ArrayLike, twist_d: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """One step: q̇_k from e_k = x̂_k - f(q_k), and q_{k+1} = q_k + T q̇_k (limits applied).

        Args:
            q: Current joint values (n,).
            T_d: Desired tool pose (4, 4) (only its shape is checked, for speed).
            twist_d: Desired tool twist (6,) [m/s; rad/s], world frame; zero when None.

        Returns:
            ``(qdot, q_next)``, each (n,), new arrays.

        Raises:
            InputError: for wrong shapes or non-finite values.
        """
        if type(q) is not np.ndarray or q.dtype != np.float64:
            q = real_array(q, "q", finite=False)
        if type(T_d) is not np.ndarray or T_d.dtype != np.float64:
            T_d = real_array(T_d, "T_d", finite=False)
        n = self.robot.dof
        if q.shape != (n,) or T_d.shape != (4, 4):
            raise InputError(f"step needs q of shape ({n},) and T_d of shape (4, 4), got {q.shape} and {T_d.shape}")
        if twist_d is None:
            twist = self._zero_twist if self._compiled else None  # type: ignore[attr-defined]
        else:
            twist = real_array(twist_d, "twist_d", finite=False)
            if twist.shape != (6,):
                raise InputError(f"twist_d must have shape (6,), got {twist.shape}")
        if self._compiled:  # type: ignore[attr-defined]
            out = np.empty(3 * n + 6)
            if not _laws.transpose_step(self.robot._packed, self._cfg, q, T_d, twist, out):  # type: ignore[attr-defined]
                raise InputError("step got NaN or infinite values in q, T_d or twist_d")
            return out[:n], out[n:2 * n]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(T_d))):
            raise InputError("step got NaN or infinite values in q or T_d")
        qdot, q_next, _, _ = self._python_step(q, T_d, twist, self.dt)
        return qdot, q_next


# ---------------------------------------------------------------------- track
def _steps(trajectory: Trajectory, dt: float | None) -> tuple[FloatArray, float]:
    N = len(trajectory)
    own = trajectory.dt
    if dt is None:
        if N < 2:
            raise SolverError("a single-sample trajectory needs an explicit dt")
        d = np.diff(trajectory.t)
        return np.append(d, d[-1]), float(d.mean())
    dt = positive_scalar(dt, "sampling time dt [s]", error=SolverError)
    if N > 1 and (own is None or abs(own - dt) > 1e-9 * dt):
        raise SolverError(f"dt = {dt} s differs from the trajectory's step "
                          f"({'non-uniform' if own is None else f'{own} s'}); the loop samples the trajectory "
                          "at its own times: build it with this dt, or pass dt=None")
    return np.full(N, dt), dt


def track(robot: Robot, trajectory: Trajectory, q0: ArrayLike, controller: object, dt: float | None = None,
          task: Task | None = None, limits: LimitPolicy = "clamp", divergence: float = 1.0,
          limit_gain: float = 100.0) -> TrackResult:
    """Track a desired trajectory with the discrete-time closed loop (on-line use of Fig. 2.1).

    Args:
        robot: The robot.
        trajectory: Desired poses and twists; the loop runs one step per sample.
        q0: Initial joint values (n,), within the limits unless ``limits="ignore"``.
        controller: A controller (JacobianTranspose, PseudoInverse, DampedLeastSquares).
        dt: Sampling time T [s]; None uses the trajectory's own steps. A value different
            from a uniform trajectory's step is refused (no resampling).
        task: The task; the tool position by default.
        limits: ``"clamp"``, ``"null_space"`` or ``"ignore"`` (see the module docstring).
        divergence: Bound on ‖e_k‖ [task units]: past it (or on non-finite values) the
            run stops with status ``"diverged"``. Default 1.0 (1 m for a position task).
        limit_gain: Joint-limit avoidance gain for ``limits="null_space"``.

    Returns:
        A :class:`TrackResult` with status ``"completed"`` or ``"diverged"``.

    Raises:
        InputError: for a bad q0 or trajectory.
        SolverError: for bad dt, limits, divergence, or a task the robot cannot have.
    """
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"trajectory must be a kinverse.trajectories.Trajectory, got {type(trajectory).__name__}")
    bound = positive_scalar(divergence, "divergence bound", error=SolverError)
    dts, mean_dt = _steps(trajectory, dt)
    loop = ClosedLoop(robot, controller, Task.position() if task is None else task, float(dts[0]), limits,
                      limit_gain)
    q = loop.check_start(q0)
    N, n, m = len(trajectory), robot.dof, loop.task.m
    Q = np.empty((N, n))
    QD = np.empty((N, n))
    Q[0] = q
    if loop._compiled:  # type: ignore[attr-defined]
        G = np.empty((N, n))
        E6 = np.empty((N, 6))
        poses = np.ascontiguousarray(trajectory.poses)
        twists = np.ascontiguousarray(trajectory.twists)
        stop = _laws.transpose_track(robot._packed, loop._cfg, poses, twists, dts, Q, QD, G, E6,  # type: ignore[attr-defined]
                                     bound)
        E = E6[:, list(loop.task.rows)]
        G = loop._gain_record(G)
    else:
        E = np.empty((N, m))
        G_rows: list[FloatArray] = []
        stop = -1
        for k in range(N):
            qdot, q_next, e, g = loop._python_step(Q[k], trajectory.poses[k], trajectory.twists[k], dts[k])
            norm = float(np.sqrt(e @ e))
            if not (norm <= bound) or not np.all(np.isfinite(q_next)):
                stop = k
                break
            QD[k], E[k] = qdot, e
            G_rows.append(g)
            if k + 1 < N:
                Q[k + 1] = q_next
        G = np.array(G_rows) if G_rows else np.empty((0, n))
    K = N if stop < 0 else stop
    return _result(loop, trajectory.t[:K], Q[:K], QD[:K], E[:K], G[:K], "completed" if stop < 0 else "diverged",
                   None if stop < 0 else stop, mean_dt, trajectory.poses[:K])


def _singular_threshold(controller: object) -> float:
    return float(getattr(controller, "threshold", 0.01))


def _result(loop: ClosedLoop, t: FloatArray, Q: FloatArray, QD: FloatArray, E: FloatArray, G: FloatArray,
            status: str, diverged_at: int | None, dt: float, poses: FloatArray) -> TrackResult:
    E = np.ascontiguousarray(E)
    norms = np.sqrt(np.einsum("ij,ij->i", E, E))
    _readonly(Q, QD, E, G, norms)
    t = np.array(t)
    _readonly(t)
    return TrackResult(t, Q, QD, E, norms, G, status, diverged_at, loop.task, repr(loop.controller), dt,
                       loop.robot, poses, _singular_threshold(loop.controller))


# ---------------------------------------------------------------------- converge
def converge(robot: Robot, target_pose: ArrayLike, q0: ArrayLike, controller: object, dt: float = 1.0,
             task: Task | None = None, tolerance: float = 1e-6, max_iterations: int = 1000,
             time_budget: float | None = None, limits: LimitPolicy = "clamp", divergence: float = 10.0,
             limit_gain: float = 100.0) -> TrackResult:
    """Drive q toward a constant target with the closed loop (off-line use of Fig. 2.1).

    The loop of :func:`track` with x̂ constant and ẋ̂ = 0, stopped when ‖e_k‖ <= tolerance.
    With the default T = 1 the gains are step sizes per iteration.

    Args:
        robot: The robot.
        target_pose: Desired tool pose (4, 4).
        q0: Initial joint values (n,).
        controller: A controller.
        dt: Sampling time T [s] (> 0).
        task: The task; the tool position by default.
        tolerance: Stop when ‖e_k‖ <= tolerance [task units] (> 0).
        max_iterations: Iteration cap (>= 1).
        time_budget: Optional wall-clock budget [s], checked every 64 iterations.
        limits: ``"clamp"``, ``"null_space"`` or ``"ignore"``.
        divergence: The run has diverged when ‖e_k‖ > divergence * max(‖e_0‖, tolerance)
            or a value is not finite. Default 10.
        limit_gain: Joint-limit avoidance gain for ``limits="null_space"``.

    Returns:
        A :class:`TrackResult` whose status is ``"converged"``, ``"max_iterations"``,
        ``"time_budget"`` or ``"diverged"``; the last row is the final iterate.

    Raises:
        InputError: for a bad target or q0.
        SolverError: for bad dt, tolerance, budgets, limits or task.
    """
    T_d = np.ascontiguousarray(as_pose(target_pose, "target_pose"))
    tol = positive_scalar(tolerance, "tolerance", error=SolverError)
    ratio = positive_scalar(divergence, "divergence ratio", error=SolverError)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) or max_iterations < 1:
        raise SolverError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    budget = None if time_budget is None else positive_scalar(time_budget, "time_budget [s]", error=SolverError)
    loop = ClosedLoop(robot, controller, Task.position() if task is None else task, dt, limits, limit_gain)
    q = loop.check_start(q0)
    start_time = time.perf_counter()
    n = robot.dof
    rows = int(max_iterations) + 1
    e0 = loop.task.error(T_d, robot.fk(q))
    bound = ratio * max(float(np.linalg.norm(e0)), tol)
    status, last = "max_iterations", rows - 1
    if loop._compiled:  # type: ignore[attr-defined]
        # Buffers grow by doubling, so a large iteration cap costs nothing until used; one
        # spare row takes the q_next of a chunk's last iteration.
        cap = min(rows, 256)
        Q, QD, G, E6 = np.empty((cap + 1, n)), np.empty((cap + 1, n)), np.empty((cap + 1, n)), np.empty((cap + 1, 6))
        Q[0] = q
        k = 0
        while k < rows:
            if k >= cap:
                new = min(rows, 2 * cap)
                Q, QD, G, E6 = (np.concatenate([a, np.empty((new - cap,) + a.shape[1:])]) for a in (Q, QD, G, E6))
                cap = new
            stop = min(cap, k + 64) if budget is not None else cap
            code, at = _laws.transpose_converge(robot._packed, loop._cfg, T_d, Q, QD, G, E6, k, stop,  # type: ignore[attr-defined]
                                                tol, bound)
            if code == 0:
                status, last = "converged", at
                break
            if code == 2:
                status, last = "diverged", at
                break
            k = stop
            if budget is not None and k < rows and time.perf_counter() - start_time > budget:
                status, last = "time_budget", k - 1
                break
        E = E6[:, list(loop.task.rows)]
        G = loop._gain_record(G)
    else:
        q_rows, qd_rows, e_rows, g_rows = [q], [], [], []
        for k in range(rows):
            qdot, q_next, e, g = loop._python_step(q_rows[k], T_d, None, loop.dt)
            norm = float(np.sqrt(e @ e))
            if not (norm <= bound) or not np.all(np.isfinite(q_next)):
                status, last = "diverged", k
                break
            qd_rows.append(qdot)
            e_rows.append(e)
            g_rows.append(g)
            if norm <= tol:
                status, last = "converged", k
                break
            q_rows.append(q_next)
            if budget is not None and k % 64 == 63 and time.perf_counter() - start_time > budget:
                status, last = "time_budget", k
                break
        K = len(qd_rows)
        Q = np.array(q_rows[:K]).reshape(K, n)
        QD = np.array(qd_rows).reshape(K, n)
        E = np.array(e_rows).reshape(K, loop.task.m)
        G = np.array(g_rows).reshape(K, -1) if g_rows else np.empty((0, n))
    K = last if status == "diverged" else last + 1
    t = np.arange(K) * loop.dt
    return _result(loop, t, Q[:K], QD[:K], E[:K], G[:K], status, last if status == "diverged" else None,
                   loop.dt, np.broadcast_to(T_d, (K, 4, 4)))
