"""The record of a run of the closed loop (:func:`kinverse.track`, :func:`kinverse.converge`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from kinverse.clik import _loop_kernels
from kinverse.clik.tasks import Task
from kinverse.model.robot import Robot

__all__ = ["Event", "TrackResult"]

FloatArray = NDArray[np.float64]

#: Steps per block when events are computed (bounds the memory of long runs).
_EVENT_BLOCK = 50_000


class Event(NamedTuple):
    """A step where the run got near a singularity or a joint limit.

    ``kind`` is ``"singular"`` (task-Jacobian column ‖j_joint‖ fell below the singular
    threshold), ``"rank"`` (the smallest singular value of the task Jacobian fell below
    it; ``joint`` is -1), ``"limit"`` (joint within 1 % of its range from a limit) or
    ``"clamped"`` (the joint was held at a limit), or, with a joint velocity policy,
    ``"velocity_scaled"`` / ``"velocity_clipped"`` (the joint's rate was at its velocity
    limit: q̇ scaled uniformly, or this joint's rate clipped). Only the first step of each
    episode is recorded.
    """

    step: int
    kind: str
    joint: int


def read_only(*arrays: np.ndarray) -> None:
    """Mark arrays read-only (results are immutable)."""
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
        velocity_limits: The joint velocity policy of the run (``"scale"``, ``"clip"`` or None).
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
    velocity_limits: str | None = None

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
            _loop_kernels.rotation_vectors(np.ascontiguousarray(poses), six[:, 3:])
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
        events: list[Event] = []
        previous: dict[str, NDArray[np.bool_]] = {}
        # In blocks of steps: a million-step run never holds every Jacobian at once.
        for start in range(0, self.q.shape[0], _EVENT_BLOCK):
            for kind, f in self._flags(slice(start, start + _EVENT_BLOCK)):
                before = previous.get(kind, np.zeros((1, f.shape[1]), bool))
                rising = f & ~np.vstack([before, f[:-1]])
                previous[kind] = f[-1:]
                for step, joint in zip(*np.nonzero(rising)):
                    events.append(Event(start + int(step), kind, -1 if kind == "rank" else int(joint)))
        return tuple(sorted(events))

    def _flags(self, steps: slice) -> list[tuple[str, NDArray[np.bool_]]]:
        """(kind, flags (k, n) or (k, 1)) of every event kind over the steps ``steps``."""
        q, qdot = self.q[steps], self.qdot[steps]
        J = self.robot.jacobian(q)
        if self.task.axis is None:
            rows = list(self.task.rows)
            J = J[:, rows] * self.task.weights[rows][None, :, None]
        flags: list[tuple[str, NDArray[np.bool_]]] = []
        flags.append(("singular", np.linalg.norm(J, axis=1) < self.singular_threshold))
        sv = np.linalg.svd(J, compute_uv=False)
        flags.append(("rank", (sv[:, -1] < self.singular_threshold)[:, None]))
        lo, hi = self.robot.lower, self.robot.upper
        span = np.where(np.isfinite(hi - lo), hi - lo, np.inf)
        near = np.minimum(q - lo, hi - q) < 0.01 * span
        flags.append(("limit", near))
        flags.append(("clamped", (q == lo) | (q == hi)))
        if self.velocity_limits is not None:
            vmax = self.robot.velocity_limits
            # The policy puts the saturating joints exactly at their limit (rounding aside).
            at = np.abs(qdot) >= vmax * (1.0 - 1e-9)
            flags.append((f"velocity_{'scaled' if self.velocity_limits == 'scale' else 'clipped'}", at))
        return flags

    def __repr__(self) -> str:
        return (f"TrackResult(status={self.status!r}, steps={self.steps}, "
                f"max_error={float(self.error_norm.max()) if self.steps else float('nan'):.3g}, "
                f"final_error={float(self.error_norm[-1]) if self.steps else float('nan'):.3g}, "
                f"controller={self.controller})")
