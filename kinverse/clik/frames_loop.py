"""Several frames at once in the closed loop: :func:`kinverse.track`, :func:`kinverse.converge` and
:class:`kinverse.ClosedLoop` on a :class:`~kinverse.Model` with a target per frame.

The targets are ``{frame: target}`` (one level: the frames' tasks stacked, :mod:`kinverse.clik.multi`)
or a list of such dicts or :class:`~kinverse.clik.hierarchy.Level` objects, highest priority
first. At each sample k the loop computes::

    e_1, J_1, xdot_1 = the first level's stacked task at q_k
    q̇ = law(q_k, J_1, e_1, xdot_1)                    the caller's law and its null-space term
    N_1 = I - J_1^+ J_1
    q̇ += (J_i N_{i-1})^# (xdot_i + K_i e_i - J_i q̇)  for each level i below, N_i = N_{i-1} - ...

then the joint-velocity policy, q_{k+1} = q_k + T q̇ and the joint-limit policy, as the serial
loop (:mod:`kinverse.clik.loop`). Every correction of a lower level lies in the null space of the
levels above it, so it never disturbs them (:mod:`kinverse.clik.hierarchy`, ``docs/priority.md``).
Coordinates that move no target frame, or that the caller locks, keep their start values.

The step itself is :class:`kinverse.clik.stacked.StackedStep`: the stacked rows come from the
compiled kernels (the tree's poses and Jacobians, the pose error) unless a level has an axis task,
and the law runs its :meth:`~kinverse.clik.laws.Law.joint_velocity` on them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import loose_floats, positive_int, positive_scalar
from kinverse.clik.frames_result import FramesTrackResult, record
from kinverse.clik.hierarchy import Plan, as_levels, plan_levels, sample_steps, step_twists
from kinverse.clik.laws.base import Law, as_law
from kinverse.clik.laws.null_space import JointLimitAvoidance
from kinverse.clik.multi import (
    JointSubset,
    check_model,
    is_model,
    joint_subset,
    per_frame,
    refuse_subset_for_robot,
    refuse_targets_for_robot,
)
from kinverse.clik.policies import check_policies
from kinverse.clik.stacked import Level, StackedStep, level_rows
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError

__all__ = ["FramesLoop", "converge", "is_model", "per_frame", "refuse_subset_for_robot", "refuse_targets_for_robot",
           "track"]

FloatArray = NDArray[np.float64]
#: [rad] or [m] per step: below this, lower levels that are not met count as settled (converge).
SETTLED = 1e-9
Stop = Callable[[FloatArray, list[FloatArray], FloatArray], tuple[bool, bool]]


def _quiet() -> Any:
    """A finite but absurd target (1e300 m) squares to inf in the norms: diverged, without numpy's warnings."""
    return np.errstate(over="ignore", invalid="ignore")


class FramesLoop:
    """:class:`kinverse.ClosedLoop` on a :class:`~kinverse.Model`: one step toward a target per frame.

    ``ClosedLoop(model, law, ...)`` builds one (a FramesLoop, not a ClosedLoop subclass). Its
    :meth:`step` takes the targets of this instant: ``{frame: pose (4, 4) or position (3,)}`` or
    a list of levels (see the module).

    Args:
        model: The model.
        controller: A control law (it runs the first level).
        task: None, or ``{frame: Task}`` (unless given: the full pose for a pose target, the
            position for a position target or a trajectory, as :func:`kinverse.track` on one chain).
        dt: Sampling time T > 0 [s].
        limits: ``"clamp"``, ``"null_space"`` or ``"ignore"`` (as the serial loop).
        limit_gain: Gain of the joint-limit avoidance of ``"null_space"``.
        velocity_limits: ``"scale"``, ``"clip"`` or None (the model's velocity limits).
        free: Names of the coordinates that may move (default: all that move a target frame).
        locked: Coordinates held: names, or ``{name: value}``.
        compiled: False stacks every level through each task's Python ``linearize`` (the
            reference the compiled rows are tested against; :func:`kinverse.clik.stacked.level_rows`).

    Raises:
        SolverError: as :class:`kinverse.ClosedLoop`, and for a task that is not a dict.
    """

    def __init__(self, model: Any, controller: Law, task: Mapping[str, Task] | None = None, dt: float = 1e-3,
                 limits: str = "clamp", limit_gain: float = 100.0, velocity_limits: str | None = None, *,
                 free: Sequence[str] | None = None,
                 locked: Mapping[str, float] | Sequence[str] | None = None, compiled: bool = True) -> None:
        self.model = check_model(model)
        self.controller = controller
        if task is not None and not isinstance(task, Mapping):
            raise SolverError(f"with a Model, task must be a dict {{frame name: Task}}, got {type(task).__name__}; "
                              "a Task alone belongs to one serial chain (model.chain(frame))")
        self.task = task
        self.dt = positive_scalar(dt, "sampling time dt [s]", error=SolverError)
        check_policies(limits, velocity_limits)
        self.limits, self.velocity_limits = limits, velocity_limits
        self.free, self.locked = free, locked
        law = as_law(controller).bind(model, Task.pose())
        if limits == "null_space":
            term = JointLimitAvoidance(model, positive_scalar(limit_gain, "limit_gain", error=SolverError))
            law = law.with_null_space(term)
        self.law = law
        self._compiled = bool(compiled)
        self._rows_compiled = self._compiled
        # The last step's (key, levels, plans, subset, stepper) and, for a plain dict, its frames and shapes.
        self._last: tuple[object, object, list[Plan], JointSubset, StackedStep] | None = None
        self._plain: tuple[tuple[str, ...], tuple[Any, ...]] | None = None

    def __repr__(self) -> str:
        return (f"ClosedLoop(model={self.model.name!r}, controller={self.controller!r}, dt={self.dt}, "
                f"limits={self.limits!r}, velocity_limits={self.velocity_limits!r})")

    @property
    def compiled(self) -> bool:
        """Whether the last step or run stacked the compiled task rows (:func:`kinverse.clik.stacked.level_rows`).

        False when a level has an axis task or the loop was built with ``compiled=False``; the
        law runs its Python step on the stacked rows either way.
        """
        return self._rows_compiled

    def stepper(self, plans: list[Plan], free: NDArray[np.bool_]) -> StackedStep:
        """The step of these levels with these free coordinates (:class:`kinverse.clik.stacked.StackedStep`)."""
        levels, compiled = [], True
        for plan in plans:
            rows, fast = level_rows(self.model, plan.goal, self._compiled)
            levels.append(Level(rows, plan.gain, plan.damping))
            compiled &= fast
        self._rows_compiled = compiled
        return StackedStep(self.model, self.law, levels, free, self.dt, self.limits, self.velocity_limits)

    @property
    def robot(self) -> Any:
        """The model (the name :class:`kinverse.ClosedLoop` gives its first argument)."""
        return self.model

    def plans(self, targets: object, what: str = "targets") -> tuple[list[Plan], FloatArray | None]:
        """The checked levels of ``targets`` and the trajectories' times (or None)."""
        if isinstance(targets, Trajectory):
            raise InputError(f"{what} is one trajectory, but model {self.model.name!r} has many frames: pass "
                             "{frame name: trajectory}")
        if not isinstance(targets, (Mapping, Sequence)) or isinstance(targets, (str, bytes)):
            raise InputError(f"{what} must be a dict {{frame name: target}} or a list of levels for model "
                             f"{self.model.name!r}, got {type(targets).__name__}")
        return plan_levels(self.model, as_levels(targets), self.task)

    def start(self, plans: list[Plan], q0: ArrayLike, name: str = "q0", subset: JointSubset | None = None
              ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """q0 checked (inside the limits unless ``limits="ignore"``, locked values written in) and the free mask."""
        model = self.model
        if subset is None:
            subset = joint_subset(model, np.concatenate([p.goal.index for p in plans]), self.free, self.locked)
        if not (type(q0) is np.ndarray and q0.dtype == np.float64 and q0.shape == (model.dof,)
                and np.isfinite(q0).all()):
            q0 = np.array(model.check_q(q0, name), dtype=float)
            if q0.shape != (model.dof,):
                raise InputError(f"{name} must have shape ({model.dof},), got {q0.shape}")
        q = subset.apply(model, q0)
        if self.limits != "ignore" and ((q < model.lower) | (q > model.upper)).any():
            out = np.flatnonzero((q < model.lower) | (q > model.upper))
            if out.size:
                raise InputError(f"{name} is outside the joint limits at joints {[model.joint_names[i] for i in out]} "
                                 f"(values {q[out].tolist()}); pass limits='ignore' to run anyway")
        free = np.zeros(model.dof, dtype=bool)
        free[subset.free] = True
        if self.velocity_limits is not None and not np.all(np.isfinite(model.velocity_limits[free])):
            missing = [model.joint_names[i] for i in np.flatnonzero(free & ~np.isfinite(model.velocity_limits))]
            raise SolverError(f"velocity_limits={self.velocity_limits!r} needs a velocity limit on every free joint; "
                              f"model {model.name!r} has none for {missing}")
        return q, free

    def step(self, q: ArrayLike, targets: object, twist_d: object = None) -> tuple[FloatArray, FloatArray]:
        """One step: q̇_k toward this instant's targets, and q_{k+1} = q_k + T q̇_k (policies applied).

        Args:
            q: Current coordinates (n,) (locked coordinates are held at their values).
            targets: ``{frame: pose (4, 4) or position (3,)}`` or a list of levels.
            twist_d: Desired twists ``{frame: (6,) [m/s; rad/s]}`` (one level), or one such dict
                (or None) per level; zero when None.

        Returns:
            ``(qdot, q_next)``, each (n,).

        Raises:
            InputError: for bad targets, q, or twists of unknown frames or shapes.

        The targets are checked fully on the first step and whenever their frames, shapes,
        tasks, gains or dampings change; otherwise only their shapes and finiteness (speed).
        """
        plans, subset, stack = self._step_plans(targets)
        twists = step_twists(plans, twist_d)
        q_now, _ = self.start(plans, q, "q", subset)
        qdot, _, _ = stack.velocity(q_now, [plan.poses[0] for plan in plans], twists)
        return stack.advance(q_now, qdot, self.dt)

    def step_of(self, targets: object) -> StackedStep:
        """The step toward one level of targets of these frames, shapes and tasks, for a caller's own loop.

        ``step(q, poses (k, 4, 4))`` returns ``(qdot, q_next)`` as :meth:`step` does, without its
        checks: q must be float64 (n,) inside the limits, and the poses are the frames' in the
        order of ``targets`` (a position target's rotation is ignored).

        Raises:
            InputError: for bad or several levels of targets (as :meth:`step`).
        """
        plans, _, stack = self._step_plans(targets)
        if len(plans) != 1:
            raise InputError(f"step_of takes one level of targets, got {len(plans)}")
        return stack

    def _step_plans(self, targets: object) -> tuple[list[Plan], JointSubset, StackedStep]:
        """The checked levels of a step, their joint subset and their step.

        A step with the frames, target shapes, tasks, gains and dampings of the previous one
        reuses its checks and only writes the new targets in, checked for shape and finite
        values (as the serial step checks T_d: no rigidity test, for speed).
        """
        last, plain = self._last, self._plain
        if last is not None and plain is not None and type(targets) is dict and tuple(targets) == plain[0]:
            # The same plain dict of frames as the last step: write the values in.
            poses = last[2][0].poses[0]
            shapes = plain[1]
            for t, value in enumerate(targets.values()):
                arr = value if type(value) is np.ndarray else loose_floats(value)
                if arr is None or arr.shape != shapes[t]:
                    break
                if shapes[t] == (4, 4):
                    poses[t] = arr
                else:
                    poses[t, :3, 3] = arr
            else:
                if not np.isfinite(poses).all():
                    raise InputError("step got NaN or infinite values in the targets")
                return last[2], last[3], last[4]
        levels = as_levels(targets) if not isinstance(targets, (Trajectory, str, bytes)) else None
        key = None if levels is None else tuple(
            (tuple(lv.targets), tuple(getattr(loose_floats(v), "shape", None) if not isinstance(v, Trajectory) else None
                                      for v in lv.targets.values()), lv.gain, lv.damping,
             None if lv.tasks is None else tuple((f, id(t)) for f, t in lv.tasks.items())) for lv in levels)
        if key is not None and last is not None and last[0] == key:
            plans = last[2]
            for plan, level in zip(plans, levels or ()):
                for t, frame in enumerate(plan.goal.frames):
                    value = np.asarray(level.targets[frame], dtype=float)
                    if value.shape == (4, 4):
                        plan.poses[0, t] = value
                    else:
                        plan.poses[0, t, :3, 3] = value
                if not np.all(np.isfinite(plan.poses)):
                    raise InputError("step got NaN or infinite values in the targets")
            return plans, last[3], last[4]
        self._last = self._plain = None
        plans, times = self.plans(targets)
        if times is not None:
            raise InputError("step takes fixed targets for this instant (poses or positions), not trajectories")
        subset = joint_subset(self.model, np.concatenate([p.goal.index for p in plans]), self.free, self.locked)
        free = np.zeros(self.model.dof, dtype=bool)
        free[subset.free] = True
        stack = self.stepper(plans, free)
        # The levels are kept so that the ids of their tasks in the key stay theirs.
        self._last = (key, levels, plans, subset, stack)
        if type(targets) is dict and key is not None:
            self._plain = (key[0][0], key[0][1])
        return plans, subset, stack

    def run(self, plans: list[Plan], q0: ArrayLike, dts: FloatArray, rows: int, bound: float | Callable[[float], float],
            stop: Stop | None, budget: float | None = None, start_time: float = 0.0) -> dict[str, Any]:
        """Up to ``rows`` steps from q0: the multi-frame driver of track and converge.

        ``bound`` is the divergence bound on the first level's ‖e‖, or a function of the initial
        ‖e‖ of all levels stacked that gives the bound on that norm;
        ``stop(q, errors, qdot)`` returns (done, first level met) for converge.
        """
        model, law = self.model, self.law
        q, free = self.start(plans, q0)
        stack = self.stepper(plans, free)
        Q, QD, G = [], [], []
        E: list[list[FloatArray]] = [[] for _ in plans]
        status, diverged_at, met = "ran", None, False
        relative = callable(bound)
        last = [plan.poses.shape[0] - 1 for plan in plans]
        for k in range(rows):
            at = [min(k, j) for j in last]
            qdot, errors, J = stack.velocity(q, [p.poses[i] for p, i in zip(plans, at)],
                                             [p.twists[i] for p, i in zip(plans, at)])
            gains = np.asarray(law.applied_gains(J), dtype=float)
            # A relative bound (converge) reads every level: a met first level grows a little while the
            # levels below move in its null space (second order), which is no divergence.
            norm = float(np.sqrt(sum(e @ e for e in (errors if relative else errors[:1]))))
            if k == 0 and callable(bound):
                bound = bound(norm)
            if not (norm <= bound) or not np.all(np.isfinite(qdot)):  # type: ignore[operator]
                status, diverged_at = "diverged", k
                break
            qdot, q_next = stack.advance(q, qdot, float(dts[min(k, dts.size - 1)]))
            Q.append(q)
            QD.append(qdot)
            G.append(gains)
            for i, e in enumerate(errors):
                E[i].append(e)
            if stop is not None:
                done, met = stop(q, errors, qdot)
                if done:
                    status = "converged"
                    break
            if budget is not None and k + 1 < rows and time.perf_counter() - start_time > budget:
                status = "time_budget"
                break
            q = q_next
        K = len(Q)
        return {"q": np.array(Q).reshape(K, model.dof), "qdot": np.array(QD).reshape(K, model.dof),
                "gains": np.array(G).reshape(K, -1) if K else np.zeros((0, 0)),
                "errors": [np.array(e).reshape(K, p.goal.m) for e, p in zip(E, plans)],
                "status": status, "diverged_at": diverged_at, "met": met}

    def result(self, plans: list[Plan], t: FloatArray, out: dict[str, Any], status: str, dt: float,
               converged: bool | None) -> FramesTrackResult:
        """The run's :class:`~kinverse.clik.frames_result.FramesTrackResult`."""
        return record(self.model, plans, t, out, status, dt, converged, repr(self.controller),
                      self.law.singular_threshold, self.velocity_limits)


def track(model: Any, targets: object, q0: ArrayLike, controller: Law, dt: float | None = None,
          task: Mapping[str, Task] | None = None, limits: str = "clamp", divergence: float = 1.0,
          limit_gain: float = 100.0, velocity_limits: str | None = None, *, free: Sequence[str] | None = None,
          locked: Mapping[str, float] | Sequence[str] | None = None, compiled: bool = True) -> FramesTrackResult:
    """:func:`kinverse.track` on a Model: a trajectory per frame (fixed targets may be mixed in).

    Every trajectory must have the same times; ``divergence`` bounds the first level's ‖e‖.

    Raises:
        InputError: for bad targets (unknown frames with near matches, shapes), trajectories of
            different lengths or times, no trajectory at all, or a bad q0.
        SolverError: for bad dt, policies, tasks or gains.
    """
    loop = FramesLoop(model, controller, task, 1.0 if dt is None else dt, limits, limit_gain, velocity_limits,
                      free=free, locked=locked, compiled=compiled)
    plans, times = loop.plans(targets)
    if times is None:
        raise InputError("track follows trajectories: give at least one frame a kinverse Trajectory "
                         "(converge drives fixed targets)")
    dts, mean_dt = sample_steps(times, dt, "the trajectories")
    bound = positive_scalar(divergence, "divergence bound", error=SolverError)
    with _quiet():
        out = loop.run(plans, q0, dts, times.size, bound, None)
        status = "diverged" if out["status"] == "diverged" else "completed"
        return loop.result(plans, times, out, status, mean_dt, None)


def converge(model: Any, targets: object, q0: ArrayLike, controller: Law, dt: float = 1.0,
             task: Mapping[str, Task] | None = None, tolerance: float = 1e-6, max_iterations: int = 1000,
             time_budget: float | None = None, limits: str = "clamp", divergence: float = 10.0,
             limit_gain: float = 100.0, velocity_limits: str | None = None, *, free: Sequence[str] | None = None,
             locked: Mapping[str, float] | Sequence[str] | None = None,
             stop: Stop | None = None, compiled: bool = True) -> FramesTrackResult:
    """:func:`kinverse.converge` on a Model: fixed targets per frame.

    The run stops when the first level's ‖e‖ <= tolerance and every lower level's is too, or
    no joint moves more than 1e-9 per step (a lower level incompatible with those above settles
    at its best in their null space); ``converged`` says whether the first level was met.
    ``stop`` replaces that rule: ``stop(q, errors, qdot) -> (done, first level met)``. The run
    has diverged when the norm of every level's error stacked exceeds ``divergence`` times
    max(its first value, tolerance), or a value is not finite.

    Raises:
        InputError: for bad targets (trajectories included) or q0.
        SolverError: for bad dt, tolerance, budgets, policies or tasks.
    """
    tol = positive_scalar(tolerance, "tolerance", error=SolverError)
    ratio = positive_scalar(divergence, "divergence ratio", error=SolverError)
    iterations = positive_int(max_iterations, "max_iterations", error=SolverError)
    budget = None if time_budget is None else positive_scalar(time_budget, "time_budget [s]", error=SolverError)
    start_time = time.perf_counter()
    loop = FramesLoop(model, controller, task, dt, limits, limit_gain, velocity_limits, free=free, locked=locked,
                      compiled=compiled)
    plans, times = loop.plans(targets)
    if times is not None:
        raise InputError("converge takes fixed targets (poses or positions); track follows trajectories")

    def by_norm(q: FloatArray, errors: list[FloatArray], qdot: FloatArray) -> tuple[bool, bool]:
        met = [float(np.sqrt(e @ e)) <= tol for e in errors]
        return met[0] and (all(met) or float(np.abs(loop.dt * qdot).max()) < SETTLED), met[0]

    with _quiet():
        out = loop.run(plans, q0, np.array([loop.dt]), iterations + 1, lambda e0: ratio * max(e0, tol),
                       by_norm if stop is None else stop, budget, start_time)
        status = "max_iterations" if out["status"] == "ran" else out["status"]
        t = np.arange(out["q"].shape[0], dtype=float) * loop.dt
        converged = status == "converged" or bool(out["met"])
        return loop.result(plans, t, out, status, loop.dt, converged)
