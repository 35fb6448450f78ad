"""Task priority over several frames with the pseudo-inverse at every level: the short forms.

:func:`kinverse.track`, :func:`kinverse.converge` and :class:`kinverse.ClosedLoop` take a
:class:`~kinverse.Model` and targets per frame, or a list of levels (highest priority first),
with any control law for the first level (:mod:`kinverse.clik.frames_loop`). The functions here
are those entry points with the law fixed to the pseudo-inverse (damped least squares with
``damping`` > 0) at the first level's gain, the hierarchy's recursion below it
(:mod:`kinverse.clik.hierarchy`), and the start configuration clamped onto the limits:

- :func:`track_frames` = ``kinverse.track(model, levels, q0, PseudoInverse(levels[0].gain))``,
  which also holds fixed targets for ``steps`` samples of ``dt``;
- :func:`converge_frames` = ``kinverse.converge(...)`` stopped on per-frame position and
  orientation tolerances;
- :func:`priority_step` = ``ClosedLoop(model, PseudoInverse(...), dt=dt).step`` returning
  ``(q_next, qdot)``.

Each returns what the entry point returns (a :class:`FramesTrackResult`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_int, positive_scalar
from kinverse.clik.frames_loop import SETTLED, FramesLoop, converge
from kinverse.clik.frames_result import FramesTrackResult
from kinverse.clik.hierarchy import Level, as_levels, prioritized_velocity
from kinverse.clik.laws.base import Law
from kinverse.clik.laws.damped import DampedLeastSquares
from kinverse.clik.laws.pseudo_inverse import PseudoInverse
from kinverse.clik.multi import check_model
from kinverse.exceptions import InputError, SolverError

__all__ = ["FramesTrackResult", "Level", "converge_frames", "priority_step", "prioritized_velocity", "track_frames"]

FloatArray = NDArray[np.float64]
Levels = Sequence[Level | Mapping[str, Any]] | Mapping[str, Any]


def _law(levels: object, damping: float) -> tuple[list[Level], Law]:
    """The levels (each with this damping) and the first level's law."""
    damping = positive_scalar(damping, "damping", error=SolverError, allow_zero=True)
    checked = [dataclasses.replace(level, damping=damping) for level in as_levels(levels)]
    gain = positive_scalar(checked[0].gain, "levels[0].gain [1/s]", error=SolverError)
    law: Law = PseudoInverse(gain) if damping == 0.0 else DampedLeastSquares(gain, damping=damping * damping)
    return checked, law


def _clamped(model: Any, q: ArrayLike, name: str) -> FloatArray:
    q = np.array(model.check_q(q, name), dtype=float)
    if q.shape != (model.dof,):
        raise InputError(f"{name} must have shape ({model.dof},), got {q.shape}")
    return np.clip(q, model.lower, model.upper)


def track_frames(model: Any, levels: Levels, q0: ArrayLike, *, dt: float | None = None, steps: int | None = None,
                 damping: float = 0.0, free: Sequence[str] | None = None,
                 locked: Mapping[str, float] | Sequence[str] | None = None) -> FramesTrackResult:
    """Track a trajectory (or hold a target) per frame with a task hierarchy, in discrete time.

    Args:
        model: A :class:`~kinverse.Model`.
        levels: The hierarchy, highest priority first: :class:`Level` objects or plain
            ``{frame: target}`` dicts (gain 10 1/s); one dict alone is a single level.
            Trajectories must share their times.
        q0: Start configuration (n,) (clamped onto the limits).
        dt: Sampling time [s]; the trajectories' own when None.
        steps: Number of steps when every target is fixed (no trajectory): steps + 1 samples.
        damping: lambda of damped least squares at every level (0: pseudo-inverse).
        free: The joints that may move, as in :func:`kinverse.solve.multi.solve_frames`.
        locked: The joints held still, as in :func:`kinverse.solve.multi.solve_frames`.

    Returns:
        A :class:`FramesTrackResult` (status ``"completed"`` or ``"diverged"``: the first level's
        error past 1 m or rad).

    Raises:
        InputError: for a model that is not a :class:`~kinverse.Model`, bad targets,
            trajectories on different times, fixed targets without dt and steps, or a bad q0.
        SolverError: for bad gains, dt, steps or damping.
    """
    check_model(model)
    checked, law = _law(levels, damping)
    if steps is not None:
        steps = positive_int(steps, "steps", error=SolverError)
    loop = FramesLoop(model, law, None, 1.0 if dt is None else dt, free=free, locked=locked)
    plans, times = loop.plans(checked)
    if times is None:
        if steps is None or dt is None:
            raise InputError("fixed targets need dt and a number of steps")
        times = np.arange(steps + 1, dtype=np.float64) * loop.dt
    elif dt is None and times.size < 2:
        raise InputError("a trajectory of one sample needs dt")
    dts = np.diff(times) if dt is None else np.full(times.size, loop.dt)
    dts = np.append(dts, dts[-1]) if dt is None else dts
    out = loop.run(plans, _clamped(model, q0, "q0"), dts, times.size, 1.0, None)
    status = "diverged" if out["status"] == "diverged" else "completed"
    return loop.result(plans, times, out, status, float(dts.mean()), None)


def converge_frames(model: Any, levels: Levels, q0: ArrayLike, *, dt: float = 0.01, max_steps: int = 2000,
                    position_tolerance: float = 1e-6, orientation_tolerance: float = 1e-5, damping: float = 0.0,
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
    checked, law = _law(levels, damping)
    max_steps = positive_int(max_steps, "max_steps", error=SolverError)
    tolerances = (positive_scalar(position_tolerance, "position_tolerance [m]", error=SolverError),
                  positive_scalar(orientation_tolerance, "orientation_tolerance [rad]", error=SolverError))
    plans = FramesLoop(model, law, None, dt).plans(checked)[0]

    def met(q: FloatArray, errors: list[FloatArray], qdot: FloatArray) -> tuple[bool, bool]:
        ok = []
        for plan in plans:
            pos, ori = plan.goal.errors(model, q)
            ok.append(bool(np.all(pos <= tolerances[0]) and np.all(ori <= tolerances[1])))
        return ok[0] and (all(ok) or float(np.abs(dt * qdot).max()) < SETTLED), ok[0]

    return converge(model, checked, _clamped(model, q0, "q0"), law, dt, None, 1.0, max_steps, divergence=1e300,
                    free=free, locked=locked, stop=met)


def priority_step(model: Any, levels: Levels, q: ArrayLike, dt: float, *,
                  twists: Sequence[Mapping[str, ArrayLike] | None] | None = None, damping: float = 0.0,
                  free: Sequence[str] | None = None,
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
    checked, law = _law(levels, damping)
    loop = FramesLoop(model, law, None, dt, free=free, locked=locked)
    if twists is not None and (isinstance(twists, (Mapping, str, bytes)) or not isinstance(twists, Sequence)):
        raise InputError("twists must be a list with one {frame: twist (6,)} dict (or None) per level")
    qdot, q_next = loop.step(_clamped(model, q, "q"), checked, None if twists is None else list(twists))
    return q_next, qdot
