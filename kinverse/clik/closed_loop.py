"""One step of the closed loop (:class:`ClosedLoop`), compiled or through the law's Python step.

The loop around it, shared by :func:`kinverse.track` and :func:`kinverse.converge`, is
:mod:`kinverse.clik.loop`, whose docstring states the joint-limit and joint-velocity
policies.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar, real_array
from kinverse.clik import _loop_kernels as lk
from kinverse.clik import frames_loop
from kinverse.clik.laws.base import Compiled, Law, as_law
from kinverse.clik.laws.null_space import Criterion, JointLimitAvoidance
from kinverse.clik.policies import (
    LIMIT_POLICIES,
    VELOCITY_POLICIES,
    LimitPolicy,
    VelocityPolicy,
    check_policies,
)
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot

__all__ = ["LIMIT_POLICIES", "VELOCITY_POLICIES", "ClosedLoop", "LimitPolicy", "VelocityPolicy"]

FloatArray = NDArray[np.float64]
_F8 = np.dtype(np.float64)


@dataclasses.dataclass(frozen=True, eq=False)
class ClosedLoop:
    """One step of the closed loop, for a user's own real-time loop (same code as :func:`track`).

    With a :class:`~kinverse.Model` for ``robot`` it is the multi-frame loop
    (:class:`~kinverse.clik.frames_loop.FramesLoop`): ``task`` is then ``{frame: Task}`` or None,
    it also takes ``free`` and ``locked``, and ``step(q, {frame: T_d}, twist_d)`` takes a target per
    frame or a list of levels (task priority, ``docs/priority.md``).

    Args:
        robot: The robot (or a Model, see above).
        controller: A control law (:class:`~kinverse.clik.laws.Law`).
        task: What the loop controls; the tool position by default.
        dt: Sampling time T > 0 [s].
        limits: ``"clamp"``, ``"null_space"`` (laws with a null space) or ``"ignore"``.
        limit_gain: Gain [1/s] of the joint-limit avoidance of ``"null_space"``. Default
            100: with the gradient 1/n (q - q̄)/range², a Panda joint is pulled toward
            mid-range at about 0.4 (q - q̄) [rad/s]. **Assumed**.
        velocity_limits: ``"scale"``, ``"clip"`` or None (see :mod:`kinverse.clik.loop`).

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
    # The compiled (step, run) kernels of the law's core (see kinverse.clik._loop_kernels.kernels),
    # and the chain and n read once: each attribute look-up costs the step API about 0.05 us.
    _kernels: tuple[Callable[..., bool], Callable[..., tuple[int, int]]] | None = dataclasses.field(init=False,
                                                                                                 repr=False)
    _chain: FloatArray = dataclasses.field(init=False, repr=False)
    _n: int = dataclasses.field(init=False, repr=False)

    def __new__(cls, *args: object, **kwargs: object) -> ClosedLoop:
        robot = args[0] if args else kwargs.get("robot")
        if cls is ClosedLoop and type(robot) is not Robot and frames_loop.is_model(robot):
            # Several frames: the loop of kinverse.clik.frames_loop, same arguments plus free/locked.
            return frames_loop.FramesLoop(*args, **kwargs)  # type: ignore[arg-type, return-value]
        return super().__new__(cls)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "dt", positive_scalar(self.dt, "sampling time dt [s]", error=SolverError))
        check_policies(self.limits, self.velocity_limits)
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
        set_(self, "_chain", self.robot.packed)
        set_(self, "_n", self.robot.dof)
        set_(self, "_kernels", None)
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
        kernels = lk.kernels(form.code, ns is not None and ns.limit_gain != 0.0, ns is not None and ns.manip_gain != 0.0)
        if kernels is None:  # a code without a compiled core: the law's Python step
            return None
        object.__setattr__(self, "_kernels", kernels)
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
        # ``dtype is`` (numpy's float64 descriptor is one object) is cheaper than ``!=``; any other
        # float64 descriptor takes the slow path, which converts.
        if type(q) is not np.ndarray or q.dtype is not _F8 or not q.flags.c_contiguous:
            q = np.ascontiguousarray(real_array(q, "q", finite=False))
        if type(T_d) is not np.ndarray or T_d.dtype is not _F8 or not T_d.flags.c_contiguous:
            if frames_loop.per_frame(T_d):
                frames_loop.refuse_targets_for_robot(self.robot, "T_d")
            T_d = np.ascontiguousarray(real_array(T_d, "T_d", finite=False))
        n = self._n
        if q.shape != (n,) or T_d.shape != (4, 4):
            raise InputError(f"step needs q of shape ({n},) and T_d of shape (4, 4), got {q.shape} and {T_d.shape}")
        if twist_d is None:
            twist = self._zero_twist
        else:
            twist = np.ascontiguousarray(real_array(twist_d, "twist_d", finite=False))
            if twist.shape != (6,):
                raise InputError(f"twist_d must have shape (6,), got {twist.shape}")
        kernels = self._kernels
        if kernels is not None:
            out = np.empty(3 * n + 6)
            if not kernels[0](self._chain, self._cfg, q, T_d, twist, out):
                raise InputError("step got NaN or infinite values in q, T_d or twist_d")
            return out[:n], out[n:2 * n]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(T_d)) and np.all(np.isfinite(twist))):
            raise InputError("step got NaN or infinite values in q, T_d or twist_d")
        qdot, q_next, _, _ = self._python_step(q, T_d, twist, self.dt)
        return qdot, q_next
