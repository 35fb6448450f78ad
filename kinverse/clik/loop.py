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

import dataclasses
import time
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, positive_int, positive_scalar, real_array
from kinverse.clik import _loop_kernels as lk
from kinverse.clik.laws.base import Compiled, Law, as_law
from kinverse.clik.laws.null_space import Criterion, JointLimitAvoidance
from kinverse.clik.result import Event, TrackResult, _readonly
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot

__all__ = ["LIMIT_POLICIES", "VELOCITY_POLICIES", "ClosedLoop", "Event", "TrackResult", "converge", "track"]

FloatArray = NDArray[np.float64]
LimitPolicy = Literal["clamp", "null_space", "ignore"]
VelocityPolicy = Literal["scale", "clip"] | None
LIMIT_POLICIES = ("clamp", "null_space", "ignore")
VELOCITY_POLICIES = ("scale", "clip", None)
# Steps between two looks at the clock in a compiled chunk (a step costs a few us).
_CLOCK_EVERY = 64


@dataclasses.dataclass(frozen=True, eq=False)
class ClosedLoop:
    """One step of the closed loop, for a user's own real-time loop (same code as :func:`track`).

    Args:
        robot: The robot.
        controller: A control law (:class:`~kinverse.clik.laws.Law`).
        task: What the loop controls; the tool position by default.
        dt: Sampling time T > 0 [s].
        limits: ``"clamp"``, ``"null_space"`` (laws with a null space) or ``"ignore"``.
        limit_gain: Gain [1/s] of the joint-limit avoidance of ``"null_space"``. Default
            100: with the gradient 1/n (q - q̄)/range², a Panda joint is pulled toward
            mid-range at about 0.4 (q - q̄) [rad/s]. **Assumed**.
        velocity_limits: ``"scale"``, ``"clip"`` or None (see the module docstring).

    Raises:
        SolverError: for T <= 0, an unknown policy, ``"null_space"`` with a law without a
            null space, a controller that is not a Law, or a task the robot cannot have.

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
    controller: Law
    task: Task = dataclasses.field(default_factory=Task.position)
    dt: float = 1e-3
    limits: LimitPolicy = "clamp"
    limit_gain: float = 100.0
    velocity_limits: VelocityPolicy = None
    _law: Law = dataclasses.field(init=False, repr=False)
    _cfg: FloatArray | None = dataclasses.field(init=False, repr=False)  # None: the Python step
    _task_gains: FloatArray | None = dataclasses.field(init=False, repr=False)
    _zero_twist: FloatArray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "dt", positive_scalar(self.dt, "sampling time dt [s]", error=SolverError))
        if not isinstance(self.limits, str) or self.limits not in LIMIT_POLICIES:
            raise SolverError(f"unknown limits policy {self.limits!r}; valid policies are {list(LIMIT_POLICIES)}")
        if self.velocity_limits not in VELOCITY_POLICIES or isinstance(self.velocity_limits, bool):
            raise SolverError(f"unknown velocity_limits policy {self.velocity_limits!r}; valid policies are "
                              f"{list(VELOCITY_POLICIES)}")
        if not isinstance(self.task, Task):
            raise SolverError(f"task must be a kinverse Task, got {self.task!r}")
        self.task.check_robot(self.robot)
        if self.velocity_limits is not None and not np.all(np.isfinite(self.robot.velocity_limits)):
            missing = [self.robot.joint_names[i] for i in np.flatnonzero(~np.isfinite(self.robot.velocity_limits))]
            raise SolverError(f"velocity_limits={self.velocity_limits!r} needs a velocity limit on every joint; "
                              f"robot {self.robot.name!r} has none for {missing}")
        law = as_law(self.controller).bind(self.robot, self.task)
        if self.limits == "null_space":
            law = law.with_null_space(
                JointLimitAvoidance(self.robot, positive_scalar(self.limit_gain, "limit_gain", error=SolverError)))
        set_(self, "_law", law)
        set_(self, "_zero_twist", np.zeros(6))
        form = law.compiled(self.robot.dof, self.task)
        set_(self, "_cfg", None if form is None else self._pack(law, form))
        gains = None
        if self._cfg is not None and form is not None and form.constant_gains:
            gains = np.asarray(law.applied_gains(np.zeros((self.task.m, self.robot.dof))), dtype=float)
        set_(self, "_task_gains", gains)

    def _pack(self, law: Law, form: Compiled) -> FloatArray | None:
        """The loop's cfg (see :mod:`kinverse.clik._loop_kernels`), or None for the Python step."""
        n = self.robot.dof
        term = law.null_space_term()
        ns = None
        if term is not None:
            ns = term.compiled(self.robot) if isinstance(term, Criterion) else None
            if ns is None or not form.null_space:
                return None
        cfg = np.zeros(lk.law_at(n) + form.params.size)
        cfg[lk.H_DT] = self.dt
        cfg[lk.H_CLAMP] = 1.0 if self.limits != "ignore" else 0.0
        cfg[lk.H_WEIGHTS:lk.H_WEIGHTS + 6] = self.task.weights
        cfg[lk.H_AXIS] = -1.0 if self.task.axis is None else float(self.task.axis)
        cfg[lk.H_LAW] = form.code
        cfg[lk.H_M] = self.task.m
        if ns is not None:
            cfg[lk.H_NS_LIMIT] = ns.limit_gain
            cfg[lk.H_NS_MANIP] = ns.manip_gain
            cfg[lk.H_NS_WEIGHTS:lk.H_NS_WEIGHTS + 6] = ns.manip_weights
        cfg[lk.H_SPEED] = lk.SPEED_POLICIES[self.velocity_limits]
        cfg[lk.lower_at(n):lk.lower_at(n) + n] = self.robot.lower
        cfg[lk.upper_at(n):lk.upper_at(n) + n] = self.robot.upper
        cfg[lk.speed_at(n):lk.speed_at(n) + n] = self.robot.velocity_limits
        cfg[lk.law_at(n):] = form.params
        # Private and writable: numba dispatches read-only arrays more slowly.
        return cfg

    @property
    def law(self) -> Law:
        """The law as the loop runs it (bound to the robot, with the joint-limit term if any)."""
        return self._law

    @property
    def compiled(self) -> bool:
        """Whether the step runs compiled (else the law's Python step)."""
        return self._cfg is not None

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

    # ------------------------------------------------------------------ the Python step
    def _python_step(self, q: FloatArray, T_d: FloatArray, twist_d: FloatArray | None,
                     dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(q̇, q_next, e, applied gains) through the law's own Python step."""
        n = self.robot.dof
        T, J = self.robot.fk_jacobian(q)
        e, J_task, xdot = self.task.linearize(T_d, T, J, twist_d)
        law = self._law
        qdot = real_array(law.joint_velocity(q, J_task, e, xdot), f"the joint velocity of {law!r}",
                          error=SolverError, finite=False)
        if qdot.shape != (n,):
            raise SolverError(f"{law!r}.joint_velocity must return ({n},) values, got shape {qdot.shape}"[:300])
        vmax = self.robot.velocity_limits
        if self.velocity_limits == "scale":
            over = np.abs(qdot) > vmax
            if np.any(over):
                qdot = qdot * float(np.min(vmax[over] / np.abs(qdot[over])))
        elif self.velocity_limits == "clip":
            qdot = np.clip(qdot, -vmax, vmax)
        q_next = q + dt * qdot
        if self.limits != "ignore":
            q_next = np.clip(q_next, self.robot.lower, self.robot.upper)
            qdot = (q_next - q) / dt
        return qdot, q_next, e, np.asarray(law.applied_gains(J_task), dtype=float)

    # ------------------------------------------------------------------ the step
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
        if type(q) is not np.ndarray or q.dtype != np.float64 or not q.flags.c_contiguous:
            q = np.ascontiguousarray(real_array(q, "q", finite=False))
        if type(T_d) is not np.ndarray or T_d.dtype != np.float64 or not T_d.flags.c_contiguous:
            T_d = np.ascontiguousarray(real_array(T_d, "T_d", finite=False))
        n = self.robot.dof
        if q.shape != (n,) or T_d.shape != (4, 4):
            raise InputError(f"step needs q of shape ({n},) and T_d of shape (4, 4), got {q.shape} and {T_d.shape}")
        if twist_d is None:
            twist = self._zero_twist
        else:
            twist = np.ascontiguousarray(real_array(twist_d, "twist_d", finite=False))
            if twist.shape != (6,):
                raise InputError(f"twist_d must have shape (6,), got {twist.shape}")
        if self._cfg is not None:
            out = np.empty(3 * n + 6)
            if not lk.step(self.robot._packed, self._cfg, q, T_d, twist, out):  # type: ignore[attr-defined]
                raise InputError("step got NaN or infinite values in q, T_d or twist_d")
            return out[:n], out[n:2 * n]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(T_d)) and np.all(np.isfinite(twist))):
            raise InputError("step got NaN or infinite values in q, T_d or twist_d")
        qdot, q_next, _, _ = self._python_step(q, T_d, twist, self.dt)
        return qdot, q_next


# ---------------------------------------------------------------------- the driver
def _python_run(loop: ClosedLoop, T_d: FloatArray, twists: FloatArray, dts: FloatArray, Q: FloatArray,
                QD: FloatArray, G: list[FloatArray], E6: FloatArray, start: int, stop: int, tolerance: float,
                bound: float) -> tuple[int, int]:
    """The Python half of the driver: the same contract as :func:`kinverse.clik._loop_kernels.run`."""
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
            code, at = lk.run(loop.robot._packed, loop._cfg, T_d, twists, dts, Q, QD, G, E6, k, stop,  # type: ignore[attr-defined]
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
    _readonly(Q, QD, E, G, norms)
    t = np.array(t)
    _readonly(t)
    return TrackResult(t, Q, QD, E, norms, G, status, diverged_at, loop.task, repr(loop.controller), dt,
                       loop.robot, poses, loop.law.singular_threshold, loop.velocity_limits)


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


def track(robot: Robot, trajectory: Trajectory, q0: ArrayLike, controller: Law, dt: float | None = None,
          task: Task | None = None, limits: LimitPolicy = "clamp", divergence: float = 1.0,
          limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None) -> TrackResult:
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
def converge(robot: Robot, target_pose: ArrayLike, q0: ArrayLike, controller: Law, dt: float = 1.0,
             task: Task | None = None, tolerance: float = 1e-6, max_iterations: int = 1000,
             time_budget: float | None = None, limits: LimitPolicy = "clamp", divergence: float = 10.0,
             limit_gain: float = 100.0, velocity_limits: VelocityPolicy = None) -> TrackResult:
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
    iterations = positive_int(max_iterations, "max_iterations", error=SolverError)
    budget = None if time_budget is None else positive_scalar(time_budget, "time_budget [s]", error=SolverError)
    start_time = time.perf_counter()
    loop = ClosedLoop(robot, controller, Task.position() if task is None else task, dt, limits, limit_gain,
                      velocity_limits)
    q = loop.check_start(q0)
    e0 = loop.task.error(T_d, robot.fk(q))
    bound = ratio * max(float(np.linalg.norm(e0)), tol)
    status, K, Q, QD, E, G = _drive(loop, q, T_d[None], loop._zero_twist[None], np.array([loop.dt]),
                                    iterations + 1, tol, bound, budget, start_time)
    status = "max_iterations" if status == "ran" else status
    t = np.arange(K) * loop.dt
    return _result(loop, t, Q, QD, E, G, status, K if status == "diverged" else None, loop.dt,
                   np.broadcast_to(T_d, (K, 4, 4)))
