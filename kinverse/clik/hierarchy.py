"""Task priority: several multi-frame tasks in a strict hierarchy (Siciliano and Slotine 1991).

Each level i is a multi-frame task (:mod:`kinverse.clik.multi`) with a stacked Jacobian J_i (m_i, n)
and a commanded task velocity v_i = xdot_d,i + K_i e_i [m/s, rad/s] (feed-forward plus a
proportional correction of the error, as the closed-loop schemes of the paper). The joint velocity
is built level by level (the recursive form of the hierarchy)::

    qdot_0 = 0,  N_0 = I
    Jh_i   = J_i N_{i-1}                               (level i seen through the null space of those above)
    qdot_i = qdot_{i-1} + Jh_i^+ (v_i - J_i qdot_{i-1})
    N_i    = N_{i-1} - Jh_i^+ Jh_i

For two levels this is qdot = J1^+ v1 + (J2 N1)^+ (v2 - J2 J1^+ v1), N1 = I - J1^+ J1: the paper's
Eq. (1.3) null-space term, with the secondary's velocity chosen as the least-squares best for
level 2 among those that leave level 1 untouched. Because Jh_i^T = N_{i-1} J_i^T, every
correction of level i lies in the null space of all the levels above it, so J_j (qdot_i - qdot_{i-1})
= 0 for j < i: a lower level never disturbs a higher one, whatever it asks, and it is met exactly
when it is compatible with them (``docs/priority.md``). The pseudo-inverses are truncated SVDs
(singular values below ``rcond`` times the largest are dropped, so the projectors stay exact), or
damped least squares with ``damping`` > 0 (Jh^T (Jh Jh^T + lambda^2 I)^-1, still in the null space
above, so still no disturbance; it trades accuracy near an algorithmic singularity for bounded
velocities).

In the loops (:func:`kinverse.track`, :func:`kinverse.converge`, :class:`kinverse.ClosedLoop`
on a :class:`~kinverse.Model`) the first level is run by the caller's control law and the
levels below it by this recursion; ``docs/priority.md`` states the rule.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar, real_array
from kinverse.clik.multi import FrameTargets, frame_targets
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError

__all__ = ["Level", "Plan", "as_levels", "pinv_projector", "plan_levels", "prioritized_velocity", "sample_steps",
           "step_twists"]

FloatArray = NDArray[np.float64]


def pinv_projector(J: FloatArray, damping: float, rcond: float) -> tuple[FloatArray, FloatArray]:
    """(J^# (n, m) for the velocity, J^+ J (n, n) the projector onto J's row space)."""
    n = J.shape[1]
    if J.shape[0] == 0:
        return np.zeros((n, 0)), np.zeros((n, n))
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > rcond * (s[0] if s.size else 0.0)
    V, Uk, sk = Vt[keep].T, U[:, keep], s[keep]
    inverse = sk / (sk * sk + damping * damping) if damping > 0 else 1.0 / sk
    return (V * inverse) @ Uk.T, V @ V.T


def prioritized_velocity(levels: Sequence[tuple[ArrayLike, ArrayLike]], damping: float = 0.0,
                         rcond: float = 1e-10) -> FloatArray:
    """Joint velocity (n,) of a strict task hierarchy, highest priority first (see the module docstring).

    Args:
        levels: ``(J_i (m_i, n), v_i (m_i,))`` per level: the task Jacobian and the commanded task
            velocity [m/s, rad/s].
        damping: lambda of a damped least-squares inverse at every level [task units]; 0 for the
            truncated pseudo-inverse.
        rcond: Singular values below ``rcond`` times the largest of a level are dropped.

    Returns:
        qdot (n,) [rad/s or m/s].

    Raises:
        InputError: for no level, non-finite or mismatched shapes.
        SolverError: for a negative damping or a bad rcond.

    Examples:
        >>> import numpy as np
        >>> J1, J2 = np.array([[1.0, 0.0, 0.0]]), np.array([[1.0, 1.0, 0.0]])
        >>> prioritized_velocity([(J1, [1.0]), (J2, [0.0])]).round(6).tolist()   # x1 = 1 first, then x1 + x2 = 0
        [1.0, -1.0, 0.0]
    """
    damping = positive_scalar(damping, "damping", error=SolverError, allow_zero=True)
    rcond = positive_scalar(rcond, "rcond", error=SolverError)
    if isinstance(levels, (str, bytes)) or not isinstance(levels, Sequence) or not levels:
        raise InputError("levels must be a non-empty list of (J, v) pairs, highest priority first")
    qdot = np.zeros(0)
    N = np.zeros((0, 0))
    for i, pair in enumerate(levels):
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise InputError(f"levels[{i}] must be a pair (J, v)")
        J = real_array(pair[0], f"levels[{i}] J", (-1, -1))
        v = real_array(pair[1], f"levels[{i}] v", (-1,))
        if v.shape[0] != J.shape[0]:
            raise InputError(f"levels[{i}]: J has {J.shape[0]} rows but v has {v.shape[0]}")
        if i == 0:
            qdot, N = np.zeros(J.shape[1]), np.eye(J.shape[1])
        elif J.shape[1] != qdot.shape[0]:
            raise InputError(f"levels[{i}] J has {J.shape[1]} columns, level 0 has {qdot.shape[0]}")
        Jh = J @ N
        inverse, projector = pinv_projector(Jh, damping, rcond)
        qdot = qdot + inverse @ (v - J @ qdot)
        N = N - projector
    return qdot




@dataclass(frozen=True, eq=False)
class Level:
    """One level of a hierarchy: targets for some frames, their tasks, a gain and a damping.

    Attributes:
        targets: ``{frame: Trajectory, pose (4, 4) or position (3,) [m]}``; a fixed target has
            zero desired velocity.
        gain: K [1/s] of the error feedback v = xdot_d + K e of a level below the first (the
            first level is run by the loop's control law, whose own gains apply; the
            pseudo-inverse aliases :func:`kinverse.track_frames` and
            :func:`kinverse.converge_frames` use the first level's gain for its law).
        tasks: Optional ``{frame: Task}`` as in :func:`kinverse.solve.multi.solve_frames`.
        damping: lambda [task units] of the damped least-squares inverse of this level (0: the
            truncated pseudo-inverse); a level below the first only.
    """

    targets: Mapping[str, Trajectory | ArrayLike]
    gain: float = 10.0
    tasks: Mapping[str, Task] | None = None
    damping: float = 0.0


def as_levels(levels: object) -> list[Level]:
    """``levels`` as a list of :class:`Level`: one ``{frame: target}`` dict is one level.

    Raises:
        InputError: for an empty list, or an entry that is neither a Level nor a dict.
    """
    if isinstance(levels, Mapping):
        levels = [levels]
    if isinstance(levels, np.ndarray):
        raise InputError(f"targets are one array of shape {levels.shape}, but a kinverse.Model has many frames: "
                         "pass {frame name: pose (4, 4) or position (3,)}, or a list of such dicts (levels)")
    if isinstance(levels, (str, bytes)) or not isinstance(levels, Sequence) or not levels:
        raise InputError("levels must be a non-empty list of Level or {frame: target} dicts, highest first")
    out = []
    for i, level in enumerate(levels):
        if isinstance(level, Mapping):
            level = Level(level)
        if not isinstance(level, Level):
            raise InputError(f"levels[{i}] must be a Level or a {{frame: target}} dict, got {type(level).__name__}")
        if not isinstance(level.targets, Mapping):
            raise InputError(f"levels[{i}].targets must be a dict {{frame: target}}, got "
                             f"{type(level.targets).__name__}")
        out.append(level)
    return out


@dataclass(frozen=True, eq=False)
class Plan:
    """A level checked against the model, with its targets at every sample.

    Attributes:
        goal: The level's checked targets (its first sample) and tasks.
        poses: Targets (N, k, 4, 4) at each sample (N = 1 for fixed targets only).
        twists: Desired twists (N, k, 6) [m/s; rad/s].
        gain: K [1/s] (levels below the first).
        damping: lambda of the level's inverse (levels below the first).
    """

    goal: FrameTargets
    poses: FloatArray
    twists: FloatArray
    gain: float
    damping: float

    def stacked(self, model: Any, q: FloatArray, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The level's stacked ``(e, J, xdot)`` at q toward its targets of sample k (the last past the end)."""
        k = min(k, self.poses.shape[0] - 1)
        return self.goal.stacked(model, q, self.twists[k], self.poses[k])


def _times(levels: list[Level]) -> tuple[FloatArray | None, str]:
    times: FloatArray | None = None
    first = ""
    for i, level in enumerate(levels):
        for frame, value in level.targets.items():
            if not isinstance(value, Trajectory):
                continue
            if times is None:
                times, first = value.t, f"levels[{i}][{frame!r}]"
            elif value.t.shape != times.shape:
                raise InputError(f"the trajectory of levels[{i}][{frame!r}] has {value.t.size} samples, the one of "
                                 f"{first} {times.size}: sample every trajectory on the same times")
            elif not np.allclose(value.t, times, rtol=1e-12, atol=1e-12):
                at = int(np.flatnonzero(~np.isclose(value.t, times, rtol=1e-12, atol=1e-12))[0])
                raise InputError(f"the trajectory of levels[{i}][{frame!r}] has other times than the one of {first} "
                                 f"(sample {at}: {value.t[at]} s against {times[at]} s): sample every trajectory "
                                 "on the same times")
    return times, first


def plan_levels(model: Any, levels: list[Level], tasks: Mapping[str, Task] | None = None
                ) -> tuple[list[Plan], FloatArray | None]:
    """Every level's targets at each sample, and the trajectories' shared times (N,) [s] or None.

    Args:
        model: A :class:`~kinverse.Model`.
        levels: The hierarchy, highest first.
        tasks: ``{frame: Task}`` for frames of any level (a :class:`Level`'s own tasks win).

    Raises:
        InputError: for bad targets (:func:`kinverse.clik.multi.frame_targets`), a frame in two
            trajectories of different lengths or times.
        SolverError: for bad tasks, gains or damping, or a task for a frame without a target.
    """
    times, _ = _times(levels)
    tasks = {} if tasks is None else tasks
    if not isinstance(tasks, Mapping):
        raise SolverError(f"task must be a kinverse Task for a Robot or a dict {{frame name: Task}} for a Model, "
                          f"got {type(tasks).__name__}")
    named = {f for level in levels for f in level.targets}
    stray = [f for f in tasks if f not in named]
    if stray:
        raise SolverError(f"tasks given for frames without a target: {stray!r}; targets are for {sorted(named)!r}")
    N = 1 if times is None else times.size
    plans = []
    for i, level in enumerate(levels):
        own = {**{f: t for f, t in tasks.items() if f in level.targets}, **(level.tasks or {})}
        # A trajectory's frame without a task of its own tracks the position, as one chain's does.
        first = {f: ((v.poses[0] if f in own else v.poses[0][:3, 3]) if isinstance(v, Trajectory) else v)
                 for f, v in level.targets.items()}
        goal = frame_targets(model, first, own, name=f"levels[{i}]" if len(levels) > 1 else "targets")
        poses = np.repeat(goal.poses[np.newaxis], N, axis=0)
        twists = np.zeros((N, len(goal), 6))
        for t, frame in enumerate(goal.frames):
            value = level.targets[frame]
            if isinstance(value, Trajectory):
                poses[:, t] = value.poses
                twists[:, t] = value.twists
                if not goal.tasks[t].has_orientation:
                    poses[:, t, :3, :3] = np.eye(3)
        gain = positive_scalar(level.gain, f"levels[{i}].gain [1/s]", error=SolverError, allow_zero=True)
        damping = positive_scalar(level.damping, f"levels[{i}].damping", error=SolverError, allow_zero=True)
        plans.append(Plan(goal, poses, twists, gain, damping))
    return plans, None if times is None else np.asarray(times, dtype=float)


def step_twists(plans: list[Plan], twist_d: object) -> list[FloatArray | None]:
    """Per level, the desired twists (k_i, 6) of a step written into its plan's first sample, or None.

    Args:
        plans: The step's levels.
        twist_d: ``{frame: twist (6,) [m/s; rad/s]}`` (the first level), one such dict (or None)
            per level, or None (zero twists).

    Raises:
        InputError: for twists of frames without a target in their level, or of bad shapes.
    """
    twists: list[FloatArray | None] = [None] * len(plans)
    if twist_d is None:
        return twists
    given: Any = [twist_d] if isinstance(twist_d, Mapping) else twist_d
    if isinstance(given, (str, bytes)) or not isinstance(given, Sequence) or len(given) > len(plans):
        raise InputError(f"twist_d must be {{frame: twist (6,)}} or one such dict per level ({len(plans)}), "
                         f"got {type(twist_d).__name__}")
    for i, level in enumerate(given):
        if level is None:
            continue
        if not isinstance(level, Mapping):
            raise InputError(f"twist_d[{i}] must be a dict {{frame: twist (6,)}}, got {type(level).__name__}")
        frames = plans[i].goal.frames
        twist = plans[i].twists[0]
        twist[:] = 0.0
        for frame, value in level.items():
            if frame not in frames:
                raise InputError(f"twist_d names {frame!r}, which has no target in level {i} (frames {list(frames)})")
            twist[frames.index(frame)] = real_array(value, f"twist_d[{frame!r}]", (6,))
        twists[i] = twist
    return twists


def sample_steps(times: FloatArray, dt: float | None, what: str) -> tuple[FloatArray, float]:
    """Per-sample steps (N,) [s] of sample times (N,) and the mean step: the trajectory's own, or a
    given ``dt`` [s] that they must match (to 1e-9 relative); ``what`` names them in the error."""
    N = times.size
    if dt is None:
        if N < 2:
            raise SolverError("a single-sample trajectory needs an explicit dt")
        d = np.diff(times)
        return np.append(d, d[-1]), float(d.mean())
    dt = positive_scalar(dt, "sampling time dt [s]", error=SolverError)
    if N > 1:
        d = np.diff(times)
        if not np.allclose(d, dt, rtol=1e-9, atol=0.0):
            raise SolverError(f"dt = {dt} s differs from the step of {what} (from {d.min()} to {d.max()} s); the loop "
                              "samples a trajectory at its own times: build it with this dt, or pass dt=None")
    return np.full(N, dt), dt
