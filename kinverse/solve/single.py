"""One target: :func:`solve`, the positional solver's single entry point (see :mod:`kinverse.solve`)."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.solve import _lm
from kinverse.solve._checks import (
    check_method,
    check_q0,
    check_robot,
    check_seed,
    check_target,
    q0_array,
    task_for,
)
from kinverse.solve._clik import solve_clik
from kinverse.solve.results import REASONS, SolveResult
from kinverse.solve.settings import ATTEMPT_ITERATIONS, JointLimitMode, Method, settings_for

__all__ = ["solve"]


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
) -> SolveResult:
    """Joint values q that put the tool at ``target``: f(q) = x_d (Eq. 1.1) within the limits.

    Args:
        robot: The robot.
        target: A tool pose (4, 4) in the world frame (checked to be a rigid transform),
            or a tool position (3,) [m].
        q0: Start configuration (n,) within the limits; ``robot.home`` when None.
        task: Rows to solve for (:class:`kinverse.tasks.Task`); the full pose for a pose
            target, the position for a position target.
        method: One of :data:`METHODS`.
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

    Returns:
        A :class:`SolveResult`; not converging is ``success=False`` with a reason.

    Raises:
        InputError: for a target that is not a (4, 4) rigid transform or a finite (3,)
            position, or a q0 of the wrong shape, non-finite or outside the limits.
        SolverError: for an unknown method, a bad task, or non-positive tolerances,
            negative budgets or a bad seed.

    Examples:
        >>> from kinverse import robots, solve
        >>> panda = robots.load("panda")
        >>> target = panda.fk([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.4])
        >>> result = solve(panda, target)
        >>> result.success, result.reason
        (True, 'converged')
    """
    start = time.perf_counter()
    check_robot(robot)
    check_method(method)
    if method != "lm":
        T_d, is_pose = check_target(target)
        q_start = check_q0(robot, q0)
    else:
        # Shapes only: the kernel checks values, and the full checks run only to word an error.
        T_d, is_pose = check_target(target, check=False)
        q_start = q0_array(robot, q0)
    task = task_for(task, is_pose)
    if attempt_iterations is None:
        attempt_iterations = ATTEMPT_ITERATIONS[method]
    settings = settings_for(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                            attempt_iterations, time_budget, joint_limits)
    key = check_seed(seed)
    if method != "lm":
        return solve_clik(robot, T_d, q_start, task, method, settings, key, start)
    out = np.empty(robot.dof)
    stats = np.empty(_lm.N_STATS)
    if _lm.solve_single(robot._packed, T_d, q_start, key, robot._limit_pairs, task._kernel_array,  # type: ignore[attr-defined]
                        settings.params, out, stats) >= 0:
        check_target(target)
        check_q0(robot, q0)
        raise InputError("target or q0 rejected")  # the checks above name the problem first
    s = stats.tolist()
    out.setflags(write=False)
    reason = int(s[_lm.S_REASON])
    return SolveResult(out, reason == _lm.CONVERGED, s[_lm.S_POSITION_ERROR], s[_lm.S_ORIENTATION_ERROR],
                       int(s[_lm.S_ITERATIONS]), int(s[_lm.S_RESTARTS]), time.perf_counter() - start,
                       REASONS[reason], method, task)
