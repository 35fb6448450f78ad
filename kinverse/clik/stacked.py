"""The multi-frame closed-loop step on compiled task rows: one step of every level's stacked task.

One implementation of the step that :class:`kinverse.ClosedLoop`, :func:`kinverse.track` and
:func:`kinverse.converge` run on a :class:`~kinverse.Model` with a target per frame
(:mod:`kinverse.clik.frames_loop`), and that the viewer's live loop runs
(:mod:`kinverse.viewer.plant`). At sample k, from q_k::

    T, J_f   = the target frames' poses and geometric Jacobians (one compiled pass over the tree)
    e_f      = [p_d - p; log(R_d R^T)] of each frame (the compiled pose error)
    e, J     = the task rows of every frame, weighted, stacked (:mod:`kinverse.clik.multi`)
    q̇        = law(q_k, J, e, xdot)                   the caller's law on the first level
    q̇       += (J_i N_{i-1})^# (xdot_i + K_i e_i - J_i q̇)    each level below (:mod:`kinverse.clik.hierarchy`)
    q̇        = velocity policy (scale or clip), q_{k+1} = q_k + T q̇, joint-limit policy (clamp)

Columns of coordinates that are not free (locked, or moving no target frame) are zero in every
J and their q̇ is zero.

How a level's rows are built is decided in one place, :func:`level_rows`: a level whose frames
all have row tasks (:meth:`kinverse.Task.select`, :meth:`~kinverse.Task.pose`,
:meth:`~kinverse.Task.position`, with weights) takes its rows straight from the compiled pose
error and Jacobian (:class:`TaskRows`); a level with an axis task
(:meth:`kinverse.Task.position_and_axis`) runs each frame's :meth:`kinverse.Task.linearize` (the Python
path, :meth:`kinverse.clik.multi.FrameTargets.stacked`). Both give the same rows to rounding
(``tests/test_frames_step.py``); the rest of the step is the same code for both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import real_array
from kinverse.clik.hierarchy import pinv_projector
from kinverse.clik.laws.base import Law
from kinverse.clik.multi import FrameTargets
from kinverse.exceptions import SolverError
from kinverse.model._kernels import pose_error

__all__ = ["RCOND", "Level", "StackedStep", "TaskRows", "level_rows"]

FloatArray = NDArray[np.float64]
#: Relative cut-off of the priority projectors' singular values.
RCOND = 1e-10
#: ``rows(q, poses (k, 4, 4), twists (k, 6) or None) -> (e (m,), J (m, n), xdot (m,))``.
Rows = Callable[[FloatArray, FloatArray, "FloatArray | None"], tuple[FloatArray, FloatArray, FloatArray]]


class TaskRows:
    """A level's stacked task from the compiled kernels: the rows of every frame's task at once.

    Args:
        model: The model.
        goal: The level's checked targets; every task must be a row task (no axis).

    Calling it with ``(q (n,), poses (k, 4, 4), twists (k, 6) or None)`` gives ``(e, J, xdot)``
    of shapes (m,), (m, n), (m,): the rows of :meth:`kinverse.clik.multi.FrameTargets.stacked`.
    The arrays are not checked (the loop checked them when it planned the level).

    Raises:
        SolverError: for an axis task.
    """

    def __init__(self, model: Any, goal: FrameTargets) -> None:
        if any(task.axis is not None for task in goal.tasks):
            raise SolverError("an axis task has no fixed rows: its level runs each task's linearize")
        self.model = model
        self.frames = list(goal.frames)
        self.k, self.n = len(goal.frames), model.dof
        rows = [task.rows for task in goal.tasks]
        weights = np.array([task.weights[r] for task in goal.tasks for r in task.rows])
        self.m = int(weights.size)
        # Every frame the same leading rows, unit weights (the viewer's position and pose tasks): a
        # reshape of the kernels' arrays, no gather.
        first = rows[0]
        self._leading = (len(first) if all(r == first for r in rows) and first == tuple(range(len(first)))
                         and bool(np.all(weights == 1.0)) else 0)
        self._flat = np.array([6 * i + r for i, task_rows in enumerate(rows) for r in task_rows], dtype=np.intp)
        self._weights = weights
        self._column = weights[:, None]

    def __call__(self, q: FloatArray, poses: FloatArray, twists: FloatArray | None = None
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(e (m,), J (m, n), xdot (m,))`` at q toward ``poses`` (k, 4, 4) with desired ``twists`` (k, 6)."""
        T, Jf = self.model.fk_jacobian(q, self.frames)
        full = np.empty((self.k, 6))
        for i in range(self.k):
            pose_error(poses[i], T[i], full[i])
        lead = self._leading
        if lead:
            e = full[:, :lead].reshape(-1)
            J = Jf[:, :lead].reshape(-1, self.n)
            xdot = np.zeros(self.m) if twists is None else np.ascontiguousarray(twists[:, :lead]).reshape(-1)
            return e, J, xdot
        flat = self._flat
        e = full.reshape(-1)[flat] * self._weights
        J = Jf.reshape(6 * self.k, self.n)[flat] * self._column
        xdot = np.zeros(self.m) if twists is None else twists.reshape(-1)[flat] * self._weights
        return e, J, xdot


def _python_rows(model: Any, goal: FrameTargets) -> Rows:
    def rows(q: FloatArray, poses: FloatArray, twists: FloatArray | None = None
             ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return goal.stacked(model, q, twists, poses)
    return rows


def level_rows(model: Any, goal: FrameTargets, compiled: bool = True) -> tuple[Rows, bool]:
    """How a level's stacked task is built, and whether that is the compiled form (the one place it is decided).

    Args:
        model: The model.
        goal: The level's checked targets and tasks.
        compiled: False runs every task's Python :meth:`~kinverse.Task.linearize` (the reference).

    Returns:
        ``(rows, is_compiled)``: :class:`TaskRows` when every task is a row task (and
        ``compiled``), else the Python path :meth:`~kinverse.clik.multi.FrameTargets.stacked`.
    """
    if compiled and all(task.axis is None for task in goal.tasks):
        return TaskRows(model, goal), True
    return _python_rows(model, goal), False


class Level:
    """A level of the step: its rows, and the gain K [1/s] and damping of a level below the first."""

    __slots__ = ("damping", "gain", "rows")

    def __init__(self, rows: Rows, gain: float = 0.0, damping: float = 0.0) -> None:
        self.rows, self.gain, self.damping = rows, gain, damping


class StackedStep:
    """One step of a multi-frame hierarchy (see the module docstring).

    Args:
        model: The model.
        law: The bound law (it runs the first level).
        levels: The levels, highest first.
        free: (n,) which coordinates may move.
        dt: Sampling time T [s] of :meth:`__call__`.
        limits: ``"clamp"``, ``"null_space"`` (the law carries the term; q is clamped too) or ``"ignore"``.
        velocity_limits: ``"scale"``, ``"clip"`` or None.
    """

    def __init__(self, model: Any, law: Law, levels: Sequence[Level], free: NDArray[np.bool_], dt: float,
                 limits: str = "clamp", velocity_limits: str | None = None) -> None:
        self.model, self.law, self.levels = model, law, list(levels)
        self.free = np.asarray(free, dtype=bool)
        self._held = np.flatnonzero(~self.free)
        self._cols = np.flatnonzero(self.free)
        self.dt, self.limits, self.velocity_limits = dt, limits, velocity_limits
        self._lower, self._upper = model.lower, model.upper
        self._vmax = model.velocity_limits if velocity_limits is not None else None

    def velocity(self, q: FloatArray, poses: Sequence[FloatArray], twists: Sequence[FloatArray | None]
                 ) -> tuple[FloatArray, list[FloatArray], FloatArray]:
        """(q̇ (n,) before the policies, each level's stacked error, the first level's J) at q.

        Args:
            q: Coordinates (n,).
            poses: Per level, the targets (k_i, 4, 4) of this instant.
            twists: Per level, the desired twists (k_i, 6) or None.

        Raises:
            SolverError: for a law whose step returns the wrong shape.
        """
        law, levels = self.law, self.levels
        e, J, xdot = levels[0].rows(q, poses[0], twists[0])
        held = self._held
        if held.size:
            J[:, held] = 0.0  # a joint that is not free does not move the task
        qdot = law.joint_velocity(q, J, e, xdot)
        if type(qdot) is not np.ndarray or qdot.dtype != np.float64:
            qdot = real_array(qdot, f"the joint velocity of {law!r}", error=SolverError, finite=False)
        if qdot.shape != q.shape:
            raise SolverError(f"{law!r}.joint_velocity must return ({q.size},) values, got shape {qdot.shape}"[:300])
        qdot = np.where(self.free, qdot, 0.0) if held.size else qdot.copy()
        errors = [e]
        if len(levels) > 1:
            cols = self._cols
            N = np.eye(cols.size) - pinv_projector(J[:, cols], 0.0, RCOND)[1]
            qd = qdot[cols]
            for i in range(1, len(levels)):
                level = levels[i]
                e_i, J_i, xdot_i = level.rows(q, poses[i], twists[i])
                Jc = J_i[:, cols]
                inverse, projector = pinv_projector(Jc @ N, level.damping, RCOND)
                qd = qd + inverse @ (xdot_i + level.gain * e_i - Jc @ qd)
                N = N - projector
                errors.append(e_i)
            qdot[cols] = qd
        return qdot, errors, J

    def advance(self, q: FloatArray, qdot: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
        """(q̇, q_next) after the velocity policy, the Euler step and the joint-limit policy."""
        vmax = self._vmax
        if vmax is not None:
            if self.velocity_limits == "scale":
                over = np.abs(qdot) > vmax
                if np.any(over):
                    qdot = qdot * float(np.min(vmax[over] / np.abs(qdot[over])))
            else:
                qdot = np.clip(qdot, -vmax, vmax)
        q_next = q + dt * qdot
        if self.limits != "ignore":
            q_next = np.clip(q_next, self._lower, self._upper)
            qdot = (q_next - q) / dt
        return qdot, q_next

    def __call__(self, q: FloatArray, poses: FloatArray, twists: FloatArray | None = None
                 ) -> tuple[FloatArray, FloatArray]:
        """One step of a one-level task: ``(q̇, q_next)`` from q (n,) toward ``poses`` (k, 4, 4).

        Nothing is checked: q is a float64 (n,) inside the limits (unless ``limits="ignore"``)
        and the poses are the level's frames' (the caller checked them); use
        :meth:`kinverse.ClosedLoop.step` for checked input.
        """
        qdot, _, _ = self.velocity(q, (poses,), (twists,))
        return self.advance(q, qdot, self.dt)
