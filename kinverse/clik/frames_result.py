"""The record of a multi-frame run of the closed loop (:func:`kinverse.track`, :func:`kinverse.converge`
on a :class:`~kinverse.Model` with a target per frame).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse.clik.hierarchy import Plan
from kinverse.clik.result import Event, TrackResult, read_only
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError

__all__ = ["FramesTrackResult", "record"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FramesTrackResult:
    """Joint motion of a multi-frame run, with a :class:`~kinverse.TrackResult` per frame; arrays are read-only.

    ``result["left_gripper"]`` is the frame's own record: a :class:`~kinverse.TrackResult` on the
    serial chain from the root to that frame (``model.chain(frame)``), with the chain's columns of
    q and qdot, the frame's weighted task error, its desired poses, and its events (near-singular
    columns and rank of the frame's task Jacobian, joint limits, clamping, velocity limits).

    Attributes:
        t: Times (N,) [s].
        q: Coordinates (N, n) of the model at each step.
        qdot: Joint rates (N, n) applied at each step, q[k + 1] = q[k] + T qdot[k].
        frames: The frames of each level, highest priority first.
        position_errors: Per level, (N, k_i) position error of each frame [m] (unweighted norm of
            the task's position rows of p_d - p).
        orientation_errors: Per level, (N, k_i) orientation error of each frame [rad] (norm of the
            task's rows of log(R_d R^T), or the axis angle of an axis task; 0 without such rows).
        converged: Whether the first level met its tolerance at the end (converge), None for track.
        status: ``"completed"`` (track), ``"converged"``, ``"max_iterations"``, ``"time_budget"``
            (converge) or ``"diverged"``.
        diverged_at: The step at which the run diverged, else None.
        error: The first level's stacked weighted task error (N, m) (:mod:`kinverse.clik.multi`).
        error_norm: ‖error‖ (N,).
        gains: The gains the law applied (N, g), as :attr:`kinverse.TrackResult.gains`.
        controller: The control law's repr (it runs the first level).
        dt: Sampling time T [s] (the mean step for a non-uniform trajectory).
        model: The model.
        tasks: Per level, the task of each frame.
        desired_poses: Per level, the desired poses (N, k_i, 4, 4).
        level_errors: Per level, its stacked weighted task error (N, m_i) (the first is :attr:`error`).
        singular_threshold: Level of the per-frame ``"singular"`` and ``"rank"`` events.
        velocity_limits: The joint velocity policy of the run.
    """

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    frames: tuple[tuple[str, ...], ...]
    position_errors: tuple[FloatArray, ...]
    orientation_errors: tuple[FloatArray, ...]
    converged: bool | None = None
    status: str = "completed"
    diverged_at: int | None = None
    error: FloatArray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    error_norm: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    gains: FloatArray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    controller: str = ""
    dt: float = 0.0
    model: Any = field(default=None, repr=False)
    tasks: tuple[tuple[Task, ...], ...] = field(default=(), repr=False)
    desired_poses: tuple[FloatArray, ...] = field(default=(), repr=False)
    level_errors: tuple[FloatArray, ...] = field(default=(), repr=False)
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

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame, level by level."""
        return tuple(f for level in self.frames for f in level)

    def _where(self, frame: str) -> tuple[int, int]:
        for i, level in enumerate(self.frames):
            if frame in level:
                return i, level.index(frame)
        close = difflib.get_close_matches(str(frame), self.frame_names, n=3, cutoff=0.5)
        hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
        raise InputError(f"no frame {frame!r} in this run{hint}; its frames are {list(self.frame_names)}")

    def __getitem__(self, frame: str) -> TrackResult:
        """The record of ``frame`` (the first level it appears in), as a :class:`~kinverse.TrackResult`.

        Raises:
            InputError: for a frame the run did not control, or a model with a floating base (the
                chain's record would be in the chain's base frame, not the world's).
        """
        return self._records[self._where(frame)]

    @cached_property
    def _records(self) -> dict[tuple[int, int], TrackResult]:
        return _Records(self)  # type: ignore[return-value]

    @cached_property
    def events(self) -> tuple[Event, ...]:
        """Joint-limit, clamping and velocity-limit episodes on the model's coordinates, by step.

        Per-frame singularity events are in each frame's record (``result[frame].events``).
        """
        if self.steps == 0:
            return ()
        lo, hi = self.model.lower, self.model.upper
        span = np.where(np.isfinite(hi - lo), hi - lo, np.inf)
        flags = [("limit", np.minimum(self.q - lo, hi - self.q) < 0.01 * span),
                 ("clamped", (self.q == lo) | (self.q == hi))]
        if self.velocity_limits is not None:
            kind = f"velocity_{'scaled' if self.velocity_limits == 'scale' else 'clipped'}"
            flags.append((kind, np.abs(self.qdot) >= self.model.velocity_limits * (1.0 - 1e-9)))
        events = []
        for kind, f in flags:
            rising = f & ~np.vstack([np.zeros((1, f.shape[1]), bool), f[:-1]])
            events += [Event(int(s), kind, int(j)) for s, j in zip(*np.nonzero(rising))]
        return tuple(sorted(events))

    def __repr__(self) -> str:
        final = float(self.error_norm[-1]) if self.error_norm.size else float("nan")
        return (f"FramesTrackResult(status={self.status!r}, steps={self.steps}, frames={list(self.frames)}, "
                f"final_error={final:.3g}, controller={self.controller})")


class _Records(dict):  # type: ignore[type-arg]
    """Per-frame TrackResults, built on first use (each needs the frame's chain)."""

    def __init__(self, run: FramesTrackResult) -> None:
        super().__init__()
        self.run = run

    def __missing__(self, key: tuple[int, int]) -> TrackResult:
        run = self.run
        model = run.model
        level, t = key
        frame = run.frames[level][t]
        if getattr(model, "floating", False):
            raise InputError(f"a per-frame record of {frame!r} needs a fixed base (the chain's poses are in its "
                             "base frame); read position_errors and orientation_errors instead")
        chain = model.chain(frame)
        cols = [model.joint_names.index(j) for j in chain.joint_names]
        task = run.tasks[level][t]
        start = sum(other.m for other in run.tasks[level][:t])
        E = np.ascontiguousarray(run.level_errors[level][:, start:start + task.m])
        norms = np.sqrt(np.einsum("ij,ij->i", E, E))
        Q, QD = np.ascontiguousarray(run.q[:, cols]), np.ascontiguousarray(run.qdot[:, cols])
        read_only(Q, QD, norms)
        record = TrackResult(run.t, Q, QD, E, norms, run.gains, run.status, run.diverged_at, task, run.controller,
                             run.dt, chain, run.desired_poses[level][:, t], run.singular_threshold,
                             run.velocity_limits)
        self[key] = record
        return record


def record(model: Any, plans: list[Plan], t: FloatArray, out: dict[str, Any], status: str, dt: float,
           converged: bool | None, controller: str, singular_threshold: float,
           velocity_limits: str | None) -> FramesTrackResult:
    """The :class:`FramesTrackResult` of a run of :meth:`kinverse.clik.frames_loop.FramesLoop.run` (``out``)."""
    Q, QD = out["q"], out["qdot"]
    K = Q.shape[0]
    pos, ori, poses = [], [], []
    for plan in plans:
        poses.append(plan.poses[:K] if plan.poses.shape[0] > 1 else np.repeat(plan.poses, K, axis=0))
        p, o = plan.goal.errors(model, Q, poses[-1]) if K else (np.zeros((0, len(plan.goal))),) * 2
        pos.append(np.ascontiguousarray(p))
        ori.append(np.ascontiguousarray(o))
    errors = out["errors"]
    norms = np.sqrt(np.einsum("ij,ij->i", errors[0], errors[0]))
    t = np.array(t[:K], dtype=float)
    read_only(t, Q, QD, norms, out["gains"], *errors, *pos, *ori, *poses)
    return FramesTrackResult(t, Q, QD, tuple(p.goal.frames for p in plans), tuple(pos), tuple(ori), converged,
                             status, out["diverged_at"], errors[0], norms, out["gains"], controller, dt, model,
                             tuple(p.goal.tasks for p in plans), tuple(poses), tuple(errors), singular_threshold,
                             velocity_limits)
