"""The CLIK methods of :func:`kinverse.solve`: the paper's schemes run off-line, with restarts.

Private. Each attempt is one :func:`kinverse.converge` run with sampling time T = 1 and
every step clamped onto the joint limits; the restarts, budgets and final reasons are
those of the LM solver (:mod:`kinverse.solve._restarts`).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from kinverse.clik import laws
from kinverse.clik.laws import Law
from kinverse.clik.loop import converge
from kinverse.clik.tasks import Task
from kinverse.model.robot import Robot
from kinverse.solve import _restarts
from kinverse.solve._restarts import (
    CONTINUE,
    CONVERGED,
    ITERATION_BUDGET,
    JOINT_LIMITS,
    TIME_BUDGET,
    UNREACHABLE,
)
from kinverse.solve.results import REASONS, SolveResult
from kinverse.solve.settings import SolverSettings
from kinverse.transforms import so3_log

FloatArray = NDArray[np.float64]

def _controller(robot: Robot, task: Task, method: str, q: FloatArray) -> Law:
    """The registered law ``method`` for an off-line run with T = 1 starting at q."""
    return laws.get(method).for_solve(robot, task, q)


def errors(robot: Robot, T_d: FloatArray, q: FloatArray, task: Task) -> tuple[float, float]:
    """Unweighted (position [m], orientation [rad]) errors on the task's rows at q."""
    T = robot.fk(q)
    rows = task.rows
    dp = (T_d[:3, 3] - T[:3, 3])[[r for r in rows if r < 3]]
    if task.axis is not None:
        a, a_d = T[:3, task.axis], T_d[:3, task.axis]
        return float(np.linalg.norm(dp)), float(math.atan2(np.linalg.norm(np.cross(a, a_d)), a @ a_d))
    angular = [r - 3 for r in rows if r >= 3]
    if not angular:
        return float(np.linalg.norm(dp)), 0.0
    w = so3_log(T_d[:3, :3] @ T[:3, :3].T)[angular]
    return float(np.linalg.norm(dp)), float(np.linalg.norm(w))


def _movable_task(robot: Robot, task: Task) -> Task | None:
    """The task without the rows the robot can never move (:attr:`Robot.moving_rows`).

    The closed loop refuses such rows (:meth:`Task.check_robot`), but as a solve target
    they are legitimate, as with ``"lm"``: their error cannot change, so it still counts
    in the success check (:func:`errors` uses the full task). None when no row moves.
    """
    if task.axis is not None:
        return task  # the loop judges the axis rows jointly; left to it
    weights = np.where(robot.moving_rows, task.weights, 0.0)
    if np.array_equal(weights, task.weights):
        return task
    if not np.any(weights > 0):
        return None
    return Task(weights, name=task.name)


def solve_clik(robot: Robot, T_d: FloatArray, q_start: FloatArray, task: Task, method: str,
               settings: SolverSettings, key: np.uint64, start: float) -> SolveResult:
    """A CLIK scheme run off-line (:func:`kinverse.converge`, T = 1, limits clamped) with restarts.

    The restart configurations are the same draws as for ``"lm"``. Each attempt runs until
    the weighted task error norm is below min_i(tolerance_i * w_i), which implies both
    tolerances, for at most ``attempt_iterations`` steps. ``start`` is the
    :func:`time.perf_counter` of the call [s], for the result's time.
    """
    start_ns = _restarts.monotonic_ns()
    tol_p, tol_o = settings.position_tolerance, settings.orientation_tolerance
    loop_task = _movable_task(robot, task)
    if loop_task is None:  # nothing the joints can move: q_start is as good as any q
        p_err, o_err = errors(robot, T_d, q_start, task)
        q_out = q_start.copy()
        q_out.setflags(write=False)
        ok = bool(p_err <= tol_p and o_err <= tol_o)
        return SolveResult(q_out, ok, p_err, o_err, 0, 0, time.perf_counter() - start,
                           "converged" if ok else "unreachable", method, task)
    max_iterations = settings.max_iterations
    attempt_cap = max(1, settings.attempt_iterations)
    budget_ns = math.inf if settings.time_budget is None else settings.time_budget * 1e9
    w = loop_task.weights
    tolerance = min([tol_p * w[r] for r in loop_task.rows if r < 3]
                    + [tol_o * w[r] for r in loop_task.rows if r >= 3])
    limits = robot.compiled.limits
    q = q_start.copy()
    best = (math.inf, q_start.copy(), *errors(robot, T_d, q_start, task))
    best_end = ITERATION_BUDGET
    iterations, attempt = 0, 0
    while True:
        reason = _restarts.budget_reason(iterations, max_iterations, start_ns, budget_ns)
        if reason != CONTINUE:
            break
        remaining = (budget_ns - (_restarts.monotonic_ns() - start_ns)) * 1e-9
        run = converge(robot, T_d, q, _controller(robot, loop_task, method, q), dt=1.0, task=loop_task,
                       tolerance=tolerance, max_iterations=min(attempt_cap, max_iterations - iterations),
                       time_budget=None if math.isinf(remaining) else max(remaining, 1e-9), limits="clamp")
        iterations += max(len(run.q) - 1, 0)
        # The last finite iterate of this attempt (a diverged run keeps the steps before it).
        q_end = run.q[-1] if len(run.q) else q
        p_err, o_err = errors(robot, T_d, q_end, task)
        score = (p_err / tol_p) ** 2 + (o_err / tol_o) ** 2
        if score < best[0]:
            best = (score, q_end.copy(), p_err, o_err)
            at_limit = bool(np.any((q_end <= robot.lower) | (q_end >= robot.upper)))
            best_end = (ITERATION_BUDGET if run.status == "max_iterations"
                        else JOINT_LIMITS if at_limit else UNREACHABLE)
        if p_err <= tol_p and o_err <= tol_o:
            reason = CONVERGED
            break
        if run.status == "time_budget":
            reason = TIME_BUDGET
            break
        reason = _restarts.final_reason(attempt, settings.max_restarts, False, best_end)
        if reason != CONTINUE:
            break
        attempt += 1
        _restarts.draw_configuration(key, attempt, limits, q)
    q_out = np.clip(best[1], robot.lower, robot.upper)
    q_out.setflags(write=False)
    return SolveResult(q_out, reason == CONVERGED, best[2], best[3], iterations, attempt,
                       time.perf_counter() - start, REASONS[reason], method, task)
