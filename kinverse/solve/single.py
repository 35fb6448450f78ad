"""One target: :func:`solve`, the positional solver's single entry point (see :mod:`kinverse.solve`)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.solve import _lm
from kinverse.solve._checks import (
    beyond_jump,
    check_max_jump,
    check_method,
    check_q0,
    check_seed,
    check_target,
    on_jump_face,
    q0_array,
    task_for,
)
from kinverse.solve._clik import solve_clik
from kinverse.solve._restarts import MAX_JUMP, TIME_BUDGET
from kinverse.solve.analytic._solve import solve_analytic, solve_analytic_within
from kinverse.solve.analytic._solver import solve_lean
from kinverse.solve.directions import DirectionsLater
from kinverse.solve.multi import solve_frames
from kinverse.solve.results import REASONS, SolveResult, quick_result
from kinverse.solve.settings import JointLimitMode, Method, SolverSettings, settings_for
from kinverse.solve.settings import attempt_iterations as default_attempt_iterations

__all__ = ["solve"]

FloatArray = NDArray[np.float64]


def solve(
    robot: Robot,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    task: Task | None = None,
    method: Method = "lm",
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 500,
    attempt_iterations: int | None = None,
    time_budget: float | None = None,
    joint_limits: JointLimitMode = "reject",
    seed: int = 0,
    max_jump: ArrayLike | None = None,
) -> SolveResult:
    """Joint values q that put the tool at ``target``: f(q) = x_d (Eq. 1.1) within the limits.

    Args:
        robot: The robot.
        target: A tool pose (4, 4) in the world frame (checked to be a rigid transform),
            or a tool position (3,) [m]. With a :class:`~kinverse.Model` as ``robot``, a dict
            ``{frame: pose or position}`` solves several frames at once (``task`` then is an
            optional ``{frame: Task}``; :func:`kinverse.solve.multi.solve_frames`, which also
            locks or frees joints, returns a :class:`~kinverse.solve.multi.FramesResult`).
        q0: Start configuration (n,) within the limits; ``robot.home`` when None.
        task: Rows to solve for (:class:`kinverse.tasks.Task`); the full pose for a pose
            target, the position for a position target.
        method: One of :data:`METHODS`. ``"analytic"``: the closed forms of
            :mod:`kinverse.analytic` (arms with a spherical wrist or three parallel axes),
            the solution within the limits nearest to q0; other robots raise SolverError.
        position_tolerance: Success threshold on the position error [m].
        orientation_tolerance: Success threshold on the orientation error [rad]. The
            defaults (1e-6 m, 1e-5 rad) are ten times inside TRAC-IK's 1e-5 criterion.
        max_iterations: Budget of steps over all attempts.
        max_restarts: Cap on random restarts after the first attempt.
        attempt_iterations: Steps per attempt before a restart; None for the method's
            default (:data:`ATTEMPT_ITERATIONS`: 30 for ``"lm"``, whose attempts also end
            when E has not dropped by 10 % in 6 steps; more for the linearly converging
            CLIK schemes).
        time_budget: Wall-clock budget [s], or None. When it binds, the result depends
            on the machine's speed (the one exception to determinism).
        joint_limits: ``"reject"`` or ``"project"`` for ``"lm"`` (see the module docstring);
            the CLIK methods always clamp each step onto the limits.
        seed: Seed of the restart configurations, an integer in [0, 2**64).
        max_jump: A bound on |q_i - q0_i| for every joint (L-infinity), a scalar or (n,)
            [rad] or [m] (inf: no bound on that joint), or None. A hard constraint: the
            search runs within the limits intersected with q0 -+ max_jump (restarts are
            drawn there too, and a revolute joint's whole turns are folded into it), so the
            returned q never lies beyond it; when no solution is found there the result
            is unsolved with reason ``"max_jump"``. Among solutions, the one found first
            from q0 is returned: the first attempt starts at q0 (for all solutions sorted
            by distance to q0, :func:`kinverse.solutions`). The CLIK methods run
            unconfined and a solution beyond the bound is refused (``"max_jump"``).

    Returns:
        A :class:`SolveResult`; not converging is ``success=False`` with a reason.

    Raises:
        InputError: for a target that is not a (4, 4) rigid transform or a finite (3,)
            position, or a q0 of the wrong shape, non-finite or outside the limits.
        SolverError: for an unknown method, a bad task, or non-positive tolerances,
            negative budgets, a bad seed or a max_jump that is not positive.

    Examples:
        >>> from kinverse import robots, solve
        >>> panda = robots.load("panda")
        >>> target = panda.fk([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.4])
        >>> result = solve(panda, target)
        >>> result.success, result.reason
        (True, 'converged')
    """
    if (type(method) is str and method == "analytic" and task is None and max_jump is None
            and max_iterations is _MAX_ITERATIONS and max_restarts is _MAX_RESTARTS and attempt_iterations is None
            and time_budget is None and joint_limits is _JOINT_LIMITS and seed is _SEED):
        # The closed forms with the other options untouched (the default objects): no settings to build.
        lean = solve_lean(robot, target, q0, position_tolerance, orientation_tolerance)
        if lean is not None:
            return lean
    if type(target) is not np.ndarray and isinstance(target, Mapping):  # a target per frame: kinverse.solve.multi
        return solve_frames(robot, target, q0, tasks=task, method=method, joint_limits=joint_limits,  # type: ignore
                            position_tolerance=position_tolerance, orientation_tolerance=orientation_tolerance,
                            max_iterations=max_iterations, max_restarts=max_restarts, time_budget=time_budget,
                            attempt_iterations=30 if attempt_iterations is None else attempt_iterations, seed=seed,
                            max_jump=max_jump)
    start = time.perf_counter()
    check_robot(robot, "{frame name: pose (4, 4) or position (3,)}")
    check_method(method)
    if method not in ("lm", "analytic"):
        T_d, is_pose = check_target(target)
        q_start = check_q0(robot, q0)
    else:
        # Shapes only: the kernel checks values, and the full checks run only to word an error.
        T_d, is_pose = check_target(target, check=False)
        q_start = q0_array(robot, q0)
    task = task_for(task, is_pose)
    lm_defaults = method == "lm" and attempt_iterations is None
    if attempt_iterations is None:
        attempt_iterations = default_attempt_iterations(method)
    if (lm_defaults and position_tolerance is _POSITION_TOLERANCE and orientation_tolerance is _ORIENTATION_TOLERANCE
            and max_iterations is _MAX_ITERATIONS and max_restarts is _MAX_RESTARTS and time_budget is None
            and joint_limits is _JOINT_LIMITS):
        settings = _LM_DEFAULTS  # the defaults' objects themselves: checked once
    else:
        settings = settings_for(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                                attempt_iterations, time_budget, joint_limits)
    key = _SEED_KEY if seed is _SEED else check_seed(seed)
    if max_jump is not None:
        if method != "lm":
            q_start = check_q0(robot, q0)
        return _explained(robot, T_d, _solve_within(robot, target, T_d, q0, q_start, check_max_jump(robot, max_jump),
                                                    task, method, settings, key, start))
    if method == "analytic":
        return solve_analytic(robot, T_d, q_start, task, settings, start)
    if method != "lm":
        return _explained(robot, T_d, solve_clik(robot, T_d, q_start, task, method, settings, key, start))
    out = np.empty(q_start.shape[0])
    stats = np.empty(_lm.N_STATS)
    if _lm.solve_single(robot.packed, T_d, q_start, key, robot.compiled.limits, task._kernel_array,
                        settings.params, out, stats) >= 0:
        check_target(target)
        check_q0(robot, q0)
        raise InputError("target or q0 rejected")  # the checks above name the problem first
    s = stats.tolist()
    out.setflags(write=False)
    reason = int(s[_lm.S_REASON])
    success = reason == _lm.CONVERGED
    later = None if success else _directions_later(robot, out, T_d, task)
    return quick_result(out, success, s[_lm.S_POSITION_ERROR], s[_lm.S_ORIENTATION_ERROR],
                        time.perf_counter() - start, REASONS[reason], method, task, int(s[_lm.S_ITERATIONS]),
                        int(s[_lm.S_RESTARTS]), later)


_DEFAULTS: dict[str, Any] = solve.__kwdefaults__  # type: ignore[assignment]
_MAX_ITERATIONS, _MAX_RESTARTS, _JOINT_LIMITS, _SEED = (_DEFAULTS[k] for k in
                                                          ("max_iterations", "max_restarts", "joint_limits", "seed"))
_POSITION_TOLERANCE, _ORIENTATION_TOLERANCE = _DEFAULTS["position_tolerance"], _DEFAULTS["orientation_tolerance"]
_LM_DEFAULTS = settings_for(_POSITION_TOLERANCE, _ORIENTATION_TOLERANCE, _MAX_ITERATIONS, _MAX_RESTARTS,
                            default_attempt_iterations("lm"), None, _JOINT_LIMITS)
_SEED_KEY = check_seed(_SEED)


def _directions_later(robot: Robot, q: FloatArray, T_d: FloatArray, task: Task) -> DirectionsLater | None:
    """What a failed result keeps to work out, when first read, the task directions its q can and
    cannot move (:mod:`~kinverse.solve.directions`); None for an axis task (no rows to split)."""
    return None if task.axis is not None else DirectionsLater(robot, q, np.array(T_d), task)


def _explained(robot: Robot, T_d: FloatArray, result: SolveResult) -> SolveResult:
    """A failed result with its directions (:func:`_directions_later`); a success as it is."""
    later = None if result.success else _directions_later(robot, result.q, T_d, result.task)
    return result if later is None else replace(result, directions=later)  # type: ignore[arg-type]


def _solve_within(robot: Robot, target: ArrayLike, T_d: FloatArray, q0: ArrayLike | None, q_ref: FloatArray,
                  jump: FloatArray, task: Task, method: str, settings: SolverSettings, key: np.uint64,
                  start: float) -> SolveResult:
    """:func:`solve` with |q - q_ref| <= jump as a hard constraint (see ``max_jump``)."""
    if method == "analytic":
        return solve_analytic_within(robot, T_d, q_ref, jump, task, settings, start)
    if method != "lm":
        r = solve_clik(robot, T_d, q_ref, task, method, settings, key, start)
        if r.success and beyond_jump(r.q, q_ref, jump):
            return replace(r, success=False, reason="max_jump")
        return r
    out = np.empty(robot.dof)
    stats = np.empty(_lm.N_STATS)
    if _lm.solve_single_within(robot.packed, T_d, q_ref, key, robot.compiled.limits, jump,
                               task._kernel_array, settings.params, out, stats) >= 0:
        check_target(target)
        check_q0(robot, q0)
        raise InputError("target or q0 rejected")  # the checks above name the problem first
    s = stats.tolist()
    reason = int(s[_lm.S_REASON])
    if reason not in (_lm.CONVERGED, TIME_BUDGET) and on_jump_face(robot, out, q_ref, jump):
        reason = MAX_JUMP
    out.setflags(write=False)
    return SolveResult(out, reason == _lm.CONVERGED, s[_lm.S_POSITION_ERROR], s[_lm.S_ORIENTATION_ERROR],
                       int(s[_lm.S_ITERATIONS]), int(s[_lm.S_RESTARTS]), time.perf_counter() - start,
                       REASONS[reason], method, task)
