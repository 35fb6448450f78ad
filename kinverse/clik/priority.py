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

:func:`track_frames` integrates the hierarchy over a trajectory per frame with sampling time dt
(q_{k+1} = q_k + dt qdot_k, clamped onto the joint limits); :func:`converge_frames` runs it toward
fixed targets until the first level meets its tolerances and the others are met or settled;
:func:`priority_step` is one such period, for a control loop the caller runs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_int, positive_scalar, real_array
from kinverse.clik.multi import FrameTargets, check_model, frame_targets, joint_subset
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError

__all__ = ["FramesTrackResult", "Level", "converge_frames", "priority_step", "prioritized_velocity", "track_frames"]

FloatArray = NDArray[np.float64]
#: [rad] or [m] per step: below this, lower levels that are not met count as settled (converge_frames).
_SETTLED = 1e-9


def _pinv(J: FloatArray, damping: float, rcond: float) -> tuple[FloatArray, FloatArray]:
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
        inverse, projector = _pinv(Jh, damping, rcond)
        qdot = qdot + inverse @ (v - J @ qdot)
        N = N - projector
    return qdot


@dataclass(frozen=True, eq=False)
class Level:
    """One level of a hierarchy: targets for some frames, their tasks, and a gain.

    Attributes:
        targets: ``{frame: Trajectory, pose (4, 4) or position (3,) [m]}``; a fixed target has
            zero desired velocity.
        gain: K [1/s] of the error feedback v = xdot_d + K e.
        tasks: Optional ``{frame: Task}`` as in :func:`kinverse.solve.multi.solve_frames`.
    """

    targets: Mapping[str, Trajectory | ArrayLike]
    gain: float = 10.0
    tasks: Mapping[str, Task] | None = None


def _levels(levels: object) -> list[Level]:
    if isinstance(levels, Mapping):
        levels = [levels]
    if isinstance(levels, (str, bytes)) or not isinstance(levels, Sequence) or not levels:
        raise InputError("levels must be a non-empty list of Level or {frame: target} dicts, highest first")
    out = []
    for i, level in enumerate(levels):
        if isinstance(level, Mapping):
            level = Level(level)
        if not isinstance(level, Level):
            raise InputError(f"levels[{i}] must be a Level or a {{frame: target}} dict, got {type(level).__name__}")
        out.append(level)
    return out


def _fixed(levels: list[Level], caller: str) -> list[Level]:
    for i, level in enumerate(levels):
        if isinstance(level.targets, Mapping) and any(isinstance(v, Trajectory) for v in level.targets.values()):
            raise InputError(f"levels[{i}] holds a trajectory: {caller} takes fixed targets (track_frames "
                             "follows trajectories)")
    return levels


@dataclass(frozen=True)
class _Plan:
    """A level checked against the model: its targets at every step."""

    goal: FrameTargets
    poses: FloatArray  # (N, k, 4, 4)
    twists: FloatArray  # (N, k, 6)
    gain: float


def _plan(model: Any, levels: list[Level], steps: int | None, dt: float | None
          ) -> tuple[list[_Plan], FloatArray]:
    """Every level's targets at each time step, and the times (N,) [s]."""
    times: FloatArray | None = None
    for level in levels:
        for frame, value in (level.targets.items() if isinstance(level.targets, Mapping) else ()):
            if isinstance(value, Trajectory):
                if times is None:
                    times = value.t
                elif value.t.shape != times.shape or not np.allclose(value.t, times):
                    raise InputError(f"trajectory of {frame!r} has other times than the first trajectory; "
                                     "sample every trajectory on the same times")
    if times is None:
        if steps is None or dt is None:
            raise InputError("fixed targets need dt and a number of steps")
        times = np.arange(steps + 1, dtype=np.float64) * dt
    plans = []
    for i, level in enumerate(levels):
        if not isinstance(level.targets, Mapping):
            raise InputError(f"levels[{i}].targets must be a dict {{frame: target}}")
        first = {f: (v.poses[0] if isinstance(v, Trajectory) else v) for f, v in level.targets.items()}
        goal = frame_targets(model, first, level.tasks, name=f"levels[{i}].targets")
        poses = np.repeat(goal.poses[np.newaxis], len(times), axis=0)
        twists = np.zeros((len(times), len(goal), 6))
        for t, frame in enumerate(goal.frames):
            value = level.targets[frame]
            if isinstance(value, Trajectory):
                poses[:, t] = value.poses
                twists[:, t] = value.twists
                if not goal.tasks[t].has_orientation:
                    poses[:, t, :3, :3] = np.eye(3)
        gain = positive_scalar(level.gain, f"levels[{i}].gain [1/s]", error=SolverError, allow_zero=True)
        plans.append(_Plan(goal, poses, twists, gain))
    return plans, np.asarray(times, dtype=float)


@dataclass(frozen=True, eq=False)
class FramesTrackResult:
    """Joint motion of :func:`track_frames` or :func:`converge_frames`; arrays are read-only.

    Attributes:
        t: Times (N,) [s].
        q: Coordinates (N, n) at each time.
        qdot: Joint velocities (N, n) commanded at each time (the last row zero).
        frames: The frames of each level.
        position_errors: Per level, (N, k_i) position error of each frame [m].
        orientation_errors: Per level, (N, k_i) orientation error of each frame [rad].
        converged: For :func:`converge_frames`, whether the first level met its tolerances at the
            end; None for :func:`track_frames`.
    """

    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    frames: tuple[tuple[str, ...], ...]
    position_errors: tuple[FloatArray, ...]
    orientation_errors: tuple[FloatArray, ...]
    converged: bool | None = None


def _velocity(model: Any, plans: list[_Plan], k: int, q: FloatArray, cols: NDArray[np.intp], damping: float,
              pos: list[FloatArray] | None = None, ori: list[FloatArray] | None = None) -> FloatArray:
    """qdot (n,) of the hierarchy at step k (each level's errors written into pos, ori when given)."""
    stacks = []
    for level, plan in enumerate(plans):
        goal = FrameTargets(plan.goal.frames, plan.poses[k], plan.goal.tasks, plan.goal.index)
        if pos is not None and ori is not None:
            pos[level][k], ori[level][k] = goal.errors(model, q)
        e, J, xdot = goal.stacked(model, q, plan.twists[k])
        stacks.append((J[:, cols], xdot + plan.gain * e))
    qdot = np.zeros(model.dof)
    qdot[cols] = prioritized_velocity(stacks, damping)
    return qdot


def _start(model: Any, q0: ArrayLike, index: NDArray[np.intp], free: Sequence[str] | None,
           locked: Mapping[str, float] | Sequence[str] | None) -> tuple[FloatArray, NDArray[np.intp]]:
    subset = joint_subset(model, index, free, locked)
    q = np.array(model.check_q(q0, "q0"), dtype=float)
    if q.shape != (model.dof,):
        raise InputError(f"q0 must have shape ({model.dof},), got {q.shape}")
    return subset.apply(model, np.clip(q, model.lower, model.upper)), subset.free


def priority_step(model: Any, levels: Sequence[Level | Mapping[str, Any]] | Mapping[str, Any], q: ArrayLike,
                  dt: float, *, twists: Sequence[Mapping[str, ArrayLike] | None] | None = None,
                  damping: float = 0.0, free: Sequence[str] | None = None,
                  locked: Mapping[str, float] | Sequence[str] | None = None) -> tuple[FloatArray, FloatArray]:
    """One sampling period of the hierarchy, for a control loop run by the caller.

    Args:
        model: A :class:`~kinverse.Model`.
        levels: As :func:`track_frames`, each target the desired pose or position at this instant.
        q: Current coordinates (n,) (clamped onto the limits).
        dt: Sampling time [s].
        twists: Per level, ``{frame: desired twist (6,) [m/s; rad/s]}`` (the feed-forward) or None.
        damping: As :func:`track_frames`.
        free: As :func:`track_frames`.
        locked: As :func:`track_frames`.

    Returns:
        ``(q_next, qdot)``: q + dt qdot clamped onto the limits (n,), and qdot (n,).

    Raises:
        InputError, SolverError: as :func:`track_frames`, and for twists of other frames or shapes.
    """
    check_model(model)
    dt = positive_scalar(dt, "dt [s]", error=SolverError)
    plans, _ = _plan(model, _fixed(_levels(levels), "priority_step"), 0, dt)
    for i, given in enumerate(twists or ()):
        if i >= len(plans):
            raise InputError(f"twists has {len(twists or ())} entries for {len(plans)} levels")
        for frame, twist in (given or {}).items():
            if frame not in plans[i].goal.frames:
                raise InputError(f"twists[{i}] names {frame!r}, which has no target in level {i}")
            plans[i].twists[0, plans[i].goal.frames.index(frame)] = real_array(twist, f"twists[{i}][{frame!r}]", (6,))
    q_now, cols = _start(model, q, np.concatenate([p.goal.index for p in plans]), free, locked)
    damping = positive_scalar(damping, "damping", error=SolverError, allow_zero=True)
    qdot = _velocity(model, plans, 0, q_now, cols, damping)
    return np.clip(q_now + dt * qdot, model.lower, model.upper), qdot


def _run(model: Any, plans: list[_Plan], times: FloatArray, q0: ArrayLike, dt: float, damping: float,
         free: Sequence[str] | None, locked: Mapping[str, float] | Sequence[str] | None,
         stop: tuple[float, float] | None) -> FramesTrackResult:
    q, cols = _start(model, q0, np.concatenate([p.goal.index for p in plans]), free, locked)
    steps = len(times)
    Q = np.empty((steps, model.dof))
    QD = np.zeros((steps, model.dof))
    pos = [np.empty((steps, len(p.goal))) for p in plans]
    ori = [np.empty((steps, len(p.goal))) for p in plans]
    converged = None if stop is None else False
    last = steps - 1
    for k in range(steps):
        Q[k] = q
        qdot = _velocity(model, plans, k, q, cols, damping, pos, ori)
        if stop is not None:
            met = [bool(np.all(pos[i][k] <= stop[0]) and np.all(ori[i][k] <= stop[1])) for i in range(len(plans))]
            converged = met[0]
            # Done when the first level is met and the others are met too or have stopped moving
            # (a lower level that is not compatible settles at its best in the null space above).
            if met[0] and (all(met) or float(np.abs(dt * qdot).max()) < _SETTLED):
                last = k
                break
        if k == steps - 1:
            break
        QD[k] = qdot
        q = np.clip(q + dt * qdot, model.lower, model.upper)
    out = [times[:last + 1], Q[:last + 1], QD[:last + 1]]
    out[2][last] = 0.0
    errors = [tuple(a[:last + 1] for a in pos), tuple(a[:last + 1] for a in ori)]
    for a in out + list(errors[0]) + list(errors[1]):
        a.setflags(write=False)
    return FramesTrackResult(out[0], out[1], out[2], tuple(p.goal.frames for p in plans), errors[0], errors[1],
                             converged)


def track_frames(model: Any, levels: Sequence[Level | Mapping[str, Any]] | Mapping[str, Any], q0: ArrayLike, *,
                 dt: float | None = None, steps: int | None = None, damping: float = 0.0,
                 free: Sequence[str] | None = None,
                 locked: Mapping[str, float] | Sequence[str] | None = None) -> FramesTrackResult:
    """Track a trajectory (or hold a target) per frame with a task hierarchy, in discrete time.

    Args:
        model: A :class:`~kinverse.Model`.
        levels: The hierarchy, highest priority first: :class:`Level` objects or plain
            ``{frame: target}`` dicts (gain 10 1/s); one dict alone is a single level (multi-frame
            CLIK with the pseudo-inverse). Trajectories must share their times.
        q0: Start configuration (n,) (clamped onto the limits).
        dt: Sampling time [s]; the trajectories' own when None.
        steps: Number of steps when every target is fixed (no trajectory).
        damping: lambda of damped least squares at every level (0: pseudo-inverse).
        free: The joints that may move, as in :func:`kinverse.solve.multi.solve_frames`.
        locked: The joints held still, as in :func:`kinverse.solve.multi.solve_frames`.

    Returns:
        A :class:`FramesTrackResult`.

    Raises:
        InputError: for a model that is not a :class:`~kinverse.Model`, bad targets (as
            :func:`kinverse.solve.multi.solve_frames`), trajectories on
            different times, fixed targets without dt and steps, or a bad q0.
        SolverError: for bad gains, dt or damping.
    """
    check_model(model)
    plans_in = _levels(levels)
    if steps is not None:
        steps = positive_int(steps, "steps", error=SolverError)
    if dt is not None:
        dt = positive_scalar(dt, "dt [s]", error=SolverError)
    plans, times = _plan(model, plans_in, steps, dt)
    if dt is None:
        if len(times) < 2:
            raise InputError("a trajectory of one sample needs dt")
        dt = float(times[1] - times[0])
    return _run(model, plans, times, q0, dt, damping, free, locked, None)


def converge_frames(model: Any, levels: Sequence[Level | Mapping[str, Any]] | Mapping[str, Any], q0: ArrayLike,
                    *, dt: float = 0.01, max_steps: int = 2000, position_tolerance: float = 1e-6,
                    orientation_tolerance: float = 1e-5, damping: float = 0.0,
                    free: Sequence[str] | None = None,
                    locked: Mapping[str, float] | Sequence[str] | None = None) -> FramesTrackResult:
    """Run the hierarchy toward fixed targets until every level is met or has settled.

    Args are as :func:`track_frames` (targets must be fixed poses or positions), with
    ``position_tolerance`` [m] and ``orientation_tolerance`` [rad] on every frame and
    ``max_steps`` the cap. The run stops when the first level meets the tolerances and every
    other level does too, or no joint moves more than 1e-9 per step (a lower level that is not
    compatible with the ones above settles at its best in their null space). Lower levels are
    reported, not required.

    Returns:
        A :class:`FramesTrackResult`; ``converged`` says whether the first level met the
        tolerances at the end.
    """
    check_model(model)
    plans_in = _fixed(_levels(levels), "converge_frames")
    dt = positive_scalar(dt, "dt [s]", error=SolverError)
    max_steps = positive_int(max_steps, "max_steps", error=SolverError)
    stop = (positive_scalar(position_tolerance, "position_tolerance [m]", error=SolverError),
            positive_scalar(orientation_tolerance, "orientation_tolerance [rad]", error=SolverError))
    plans, times = _plan(model, plans_in, max_steps, dt)
    return _run(model, plans, times, q0, dt, damping, free, locked, stop)
