"""The closed forms as ``method="analytic"`` of :func:`kinverse.solve` and :func:`kinverse.solve_batch`.

Private: called by :mod:`kinverse.solve.single` and :mod:`kinverse.solve.batch` after they
have checked the target(s), q0 and the settings. The answer is the solution within the
joint limits nearest to q0 in the Euclidean norm of q - q0 (radians and metres added as
numbers), over every class and every 2 pi representative the limits allow.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model.robot import Robot
from kinverse.solve import _lm
from kinverse.solve.analytic import _plan as P
from kinverse.solve.analytic._geometry import geometry
from kinverse.solve.analytic._sets import _errors, _run, analyze
from kinverse.solve.analytic._solver import _prepared, solve_fast
from kinverse.solve.results import REASONS, SolveResult
from kinverse.solve.settings import SolverSettings

FloatArray = NDArray[np.float64]
_CONVERGED = REASONS.index("converged")
_UNREACHABLE = REASONS.index("unreachable")
_JOINT_LIMITS = REASONS.index("joint_limits")
_MAX_JUMP = REASONS.index("max_jump")


_FULL = (0, 1, 2, 3, 4, 5)


def check_task(task: Task) -> None:
    """The closed forms solve the full pose: refuse any other task."""
    if task.rows != _FULL or task.axis is not None:
        raise SolverError(f"method 'analytic' solves full (4, 4) pose targets; task {task.name!r} selects "
                          f"rows {list(task.rows)}{' and an axis' if task.axis is not None else ''} "
                          "(use method 'lm' for partial tasks)")


def _reasons(meta: FloatArray, out: FloatArray, settings: SolverSettings) -> NDArray[np.int64]:
    status = meta[:, P.M_STATUS]
    ok = ((status == P.STATUS_OK) & (out[:, 0, 6] <= settings.position_tolerance)
          & (out[:, 0, 7] <= settings.orientation_tolerance))
    return np.where(ok, _CONVERGED, np.where(status == P.STATUS_JOINT_LIMITS, _JOINT_LIMITS, _UNREACHABLE))


def solve_analytic(robot: Robot, T_d: FloatArray, q_start: FloatArray, task: Task, settings: SolverSettings,
                   start: float) -> SolveResult:
    """One target: the closed-form solution nearest ``q_start`` as a :class:`SolveResult`
    (:func:`~kinverse.solve.analytic._solver.solve_fast`, after the settings and the task).

    ``T_d`` (4, 4) and ``q_start`` (6,) are float arrays whose shapes are checked; the kernel
    checks their values (a rigid transform; finite and within the limits), and the full checks
    run only to word the error.

    Raises:
        InputError: for a target that is not a rigid transform, or a q0 outside the limits.
        SolverError: for a robot without a supported structure or a task other than the full pose.
    """
    prep = _prepared(robot)
    check_task(task)
    return solve_fast(prep, robot, T_d, q_start, settings.position_tolerance, settings.orientation_tolerance, task,
                      start)


def solve_analytic_within(robot: Robot, T_d: FloatArray, q_ref: FloatArray, jump: FloatArray, task: Task,
                          settings: SolverSettings, start: float) -> SolveResult:
    """The nearest solution (Euclidean norm) with |q_i - q_ref_i| <= jump_i for every joint, the hard
    bound of ``max_jump``; reason ``"max_jump"`` when solutions exist within the limits but none
    within the bound (``q`` is then ``q_ref``).

    Raises:
        SolverError: as :func:`solve_analytic`.
    """
    geometry(robot)
    check_task(task)
    sol = analyze(robot, T_d, q_ref)  # every representative within the limits, nearest first
    inside = np.flatnonzero(np.all(np.abs(sol.q - q_ref) <= jump, axis=1)) if len(sol) else np.zeros(0, int)
    if inside.size:
        i = int(inside[0])
        q, ep, eo = sol.q[i].copy(), float(sol.position_error[i]), float(sol.orientation_error[i])
        ok = ep <= settings.position_tolerance and eo <= settings.orientation_tolerance
        code = _CONVERGED if ok else _UNREACHABLE
    else:
        q = q_ref.copy()
        errors = _errors(robot, T_d, q[np.newaxis])
        ep, eo = float(errors[0][0]), float(errors[1][0])
        code = _MAX_JUMP if len(sol) else _JOINT_LIMITS if sol.class_count else _UNREACHABLE
    q.setflags(write=False)
    return SolveResult(q, code == _CONVERGED, ep, eo, 0, 0, time.perf_counter() - start, REASONS[code],
                       "analytic", task)


def solve_rows(robot: Robot, targets: FloatArray, starts: FloatArray, task: Task, settings: SolverSettings,
               q_out: FloatArray, stats: FloatArray, jump: FloatArray | None = None) -> None:
    """Checked targets (m, 4, 4) with starts (1 or m, 6) into ``q_out`` (m, 6) and ``stats`` (m, N_STATS)
    (the columns of :mod:`kinverse.solve._lm`), in one compiled call; with a ``jump`` bound
    (``max_jump``) row by row through :func:`solve_analytic_within`.

    Raises:
        SolverError: as :func:`solve_analytic`.
    """
    geo = geometry(robot)
    check_task(task)
    start = time.perf_counter()
    if jump is not None:
        for k in range(targets.shape[0]):
            r = solve_analytic_within(robot, targets[k], starts[k if starts.shape[0] > 1 else 0], jump, task,
                                      settings, time.perf_counter())
            q_out[k] = r.q
            stats[k] = 0.0
            stats[k, _lm.S_POSITION_ERROR] = r.position_error
            stats[k, _lm.S_ORIENTATION_ERROR] = r.orientation_error
            stats[k, _lm.S_REASON] = REASONS.index(r.reason)
            stats[k, _lm.S_TIME] = r.time
        return
    out, meta = _run(geo, np.ascontiguousarray(targets), np.ascontiguousarray(starts), P.MODE_NEAREST)
    q_out[:] = out[:, 0, :6]
    stats[:] = 0.0
    stats[:, _lm.S_POSITION_ERROR] = out[:, 0, 6]
    stats[:, _lm.S_ORIENTATION_ERROR] = out[:, 0, 7]
    stats[:, _lm.S_REASON] = _reasons(meta, out, settings)
    stats[:, _lm.S_TIME] = (time.perf_counter() - start) / max(1, targets.shape[0])
