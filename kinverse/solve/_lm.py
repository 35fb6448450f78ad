"""Compiled kernels of the positional IK solver: Levenberg-Marquardt with restarts.

Private: the public entry points are :func:`kinverse.solve` and
:func:`kinverse.solve_batch`. One kernel, :func:`solve_chunk`, solves a run of targets
one after another (:func:`solve_single` is its N = 1 case with fewer arguments), so
``solve`` and ``solve_batch`` give bitwise identical results for the same target and
seed, and a batch split over threads gives the same results whatever the chunk size.

The step is Sugihara's (2011) Levenberg-Marquardt step with error-dependent damping
(``docs/solve.md``)::

    dq = (J^T W_E J + W_N)^-1 J^T W_E e,   W_N = lambda E I + W_bar,   E = 1/2 e^T W_E e

with W_E = diag(w^2) from the task weights (J^T W_E J + W_N is solved by Cholesky).
Joint limits (``P_PROJECT``): either q + dq is projected onto the limits every step, or
(default) steps are free, revolute joints are shifted by whole turns into their limits,
and a converged q still outside them is tried once clipped onto the nearest limit, then
rejected. An attempt ends when the task error meets both tolerances, when it stalls (E
not cut by 10 % in ``_PATIENCE`` steps), when it nearly converges well outside the limits,
or after its step cap; the next starts from a configuration drawn uniformly within the
limits (the window of the one sampling rule, :func:`kinverse._validate.sampling_window`)
by a counter-based generator (SplitMix64) keyed on (seed, attempt), so no
generator state is shared between targets or threads. When every attempt failed, a
final projected LM descent with step acceptance (the classic Levenberg-Marquardt update
of the damping) from the best point returns the closest configuration within the limits.

Every loop is bounded by the iteration budget and checks a monotonic clock (libc
``clock_gettime``, callable without the GIL) against the time budget every step.

Argument packing (each array argument costs the dispatcher about 0.1 us):
``limits`` (2, n) = lower, upper (``+-inf`` when unlimited); ``task`` (7,) = the six row
weights, then the axis index (0, 1, 2) of a position-and-axis task or -1; ``params``
(``N_PARAMS``,) see the ``P_*`` indices; ``stats`` (N, 6) see the ``S_*`` indices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.model._kernels import fk_jacobian
from kinverse.model._layout import coordinate_prismatic
from kinverse.solve._restarts import (
    CONTINUE,
    CONVERGED,
    ITERATION_BUDGET,
    JOINT_LIMITS,
    OPTIONS,
    TIME_BUDGET,
    UNREACHABLE,
    budget_reason,
    clock_ns,
    draw_configuration,
    draw_within_limits,
    final_reason,
)
from kinverse.solve._steps import (
    bounded_step,
    first_bad_pose,
    is_rigid,
    jump_box,
    lm_step,
    task_error,
    wrap_into_limits,
)

_OPTIONS = OPTIONS

# params indices
P_TOL_POSITION = 0  # [m]
P_TOL_ORIENTATION = 1  # [rad]
P_MAX_ITERATIONS = 2  # total over all attempts
P_MAX_RESTARTS = 3
P_ATTEMPT_ITERATIONS = 4  # cap per attempt
P_TIME_BUDGET = 5  # [s]; inf when none
P_DAMPING_BIAS = 6  # W_bar = bias * I
P_PROJECT = 7  # 1: project every step onto the limits; 0: free steps, limits checked at the end
P_DAMPING_SCALE = 8  # W_N = scale * E * I + W_bar (Sugihara: scale 1)
P_ABANDON = 9  # E below which an attempt outside the limits is abandoned
P_ROTATION_TOLERANCE = 10  # |R R^T - I| accepted in a target
N_PARAMS = 11

# stats indices
S_POSITION_ERROR, S_ORIENTATION_ERROR, S_ITERATIONS, S_RESTARTS, S_REASON, S_TIME = 0, 1, 2, 3, 4, 5
N_STATS = 6

__all__ = ["CONVERGED", "draw_configuration", "first_bad_pose", "is_rigid", "solve_chunk", "solve_chunk_within",
           "solve_single", "solve_single_within"]

# An attempt that has not cut E by 10 % within this many iterations is abandoned: LM
# with E-scaled damping creeps at a local minimum or against a limit, and a fresh
# start is cheaper than waiting (as rtb's 30-iteration searches and TRAC-IK's restarts).
_PATIENCE = 6
_PROGRESS = 0.9
# [rad] or [m]: an attempt this far outside the limits when nearly converged is abandoned;
# closer ones may converge onto a limit and are kept.
_FAR_OUTSIDE = 0.05
# Steps of the final descent to the closest configuration when every attempt failed.
_POLISH_ITERATIONS = 200

@njit(**_OPTIONS)
def _task_rows(task):
    """Task dimension m: rows of non-zero weight (an axis task's angular rows count 2)."""
    m = 0
    for r in range(3):
        if task[r] > 0.0:
            m += 1
    if task[6] >= 0.0:
        return m + 2
    for r in range(3, 6):
        if task[r] > 0.0:
            m += 1
    return m


@njit(**_OPTIONS)
def _attempt(chain, T_d, limits, task, params, prismatic, q, q_best, best, iterations, start_ns, ws):
    """One LM attempt from q (n,), overwritten; see the module docstring.

    ``best`` (3,) = (E, position error, orientation error) of the best configuration
    within the limits so far, kept in q_best (n,) and updated in place.

    Returns:
        (final, end, iterations, improved, met_outside): final is CONVERGED, ITERATION_BUDGET
        or TIME_BUDGET when the solve ends here, else CONTINUE; end how the attempt stopped
        (UNREACHABLE, JOINT_LIMITS or ITERATION_BUDGET for its own step cap); improved
        whether it found a new best; met_outside whether it met the tolerances outside the limits.
    """
    T, J, A, R, e, g, dq, qw, errs = ws
    n = q.shape[0]
    tol_p = params[P_TOL_POSITION]
    tol_o = params[P_TOL_ORIENTATION]
    max_iterations = params[P_MAX_ITERATIONS]
    attempt_cap = params[P_ATTEMPT_ITERATIONS]
    budget_ns = params[P_TIME_BUDGET] * 1e9
    bias = params[P_DAMPING_BIAS]
    scale = params[P_DAMPING_SCALE]
    abandon_E = params[P_ABANDON]
    ref_E = math.inf
    since = 0
    in_attempt = 0
    clamped = False
    # Free steps first (default): they may leave the box and come back, and revolute joints
    # wrap by whole turns. Once a redundant arm's attempt meets the tolerances outside the
    # limits, or nearly converges well outside them, it goes on with bounded steps from the
    # nearest point within them (solutions on the stops; docs/solve.md). ``P_PROJECT`` bounds
    # every step.
    bounded = params[P_PROJECT] != 0.0
    redundant = n > _task_rows(task)
    retried = False
    met_outside = False
    improved = False
    while True:
        if not fk_jacobian(chain, q, T, J):
            # Unreachable for finite inputs; kept so a NaN can never leak out.
            return CONTINUE, UNREACHABLE, iterations, improved, met_outside
        E = task_error(T_d, T, J, task, e, R, errs)
        outside = wrap_into_limits(q, limits, prismatic, qw)
        inside = outside == 0.0
        if inside and E < best[0]:
            best[0] = E
            best[1] = errs[0]
            best[2] = errs[1]
            improved = True
            for j in range(n):
                q_best[j] = qw[j]
        converged = errs[0] <= tol_p and errs[1] <= tol_o
        if converged and inside:
            best[1] = errs[0]
            best[2] = errs[1]
            for j in range(n):
                q_best[j] = qw[j]
            return CONVERGED, UNREACHABLE, iterations, improved, met_outside
        if converged or retried or (outside > _FAR_OUTSIDE and E < abandon_E):
            # Converged (or about to) outside the limits. Never here in bounded mode, which
            # stays within them.
            met_outside = True
            if redundant and not bounded:
                # On with bounded steps from the nearest point within the limits: the
                # self-motion of a redundant arm can bring it back onto a solution there.
                bounded = True
                ref_E = math.inf
                since = 0
                in_attempt = 0
            elif converged and not retried:
                # A non-redundant arm's solutions are isolated: one on a limit is met from
                # either side, so try the nearest point within the limits once.
                retried = True
            else:
                return CONTINUE, JOINT_LIMITS, iterations, improved, met_outside
            for j in range(n):
                q[j] = min(max(qw[j], limits[0, j]), limits[1, j])
            continue
        spent = budget_reason(iterations, max_iterations, start_ns, budget_ns)
        if spent != CONTINUE:
            return spent, UNREACHABLE, iterations, improved, met_outside
        if E < _PROGRESS * ref_E:
            ref_E = E
            since = 0
        else:
            since += 1
        if since >= _PATIENCE:
            return CONTINUE, JOINT_LIMITS if clamped else UNREACHABLE, iterations, improved, met_outside
        if in_attempt >= attempt_cap:
            return CONTINUE, ITERATION_BUDGET, iterations, improved, met_outside
        if bounded:
            ok, clamped = bounded_step(J, e, scale * E + bias, A, g, dq, q, limits)
            if not ok:
                return CONTINUE, UNREACHABLE, iterations, improved, met_outside
        else:
            if not lm_step(J, e, scale * E + bias, A, g, dq):
                return CONTINUE, UNREACHABLE, iterations, improved, met_outside
            for j in range(n):
                q[j] += dq[j]
        iterations += 1
        in_attempt += 1


@njit(**_OPTIONS)
def _polish(chain, T_d, limits, task, params, q, q_best, best, iterations, reason, start_ns, ws):
    """The final descent when every attempt failed: from q_best to the closest configuration within the limits.

    Classic LM with step acceptance (Nielsen-style damping updates) and steps projected
    onto the limits; ``best`` and q_best are updated in place as in :func:`_attempt`.

    Returns:
        (reason, iterations): CONVERGED if the descent met the tolerances, TIME_BUDGET if
        the clock ran out, else the ``reason`` given.
    """
    T, J, A, R, e, g, dq, qw, errs = ws
    n = q.shape[0]
    tol_p = params[P_TOL_POSITION]
    tol_o = params[P_TOL_ORIENTATION]
    max_iterations = params[P_MAX_ITERATIONS]
    budget_ns = params[P_TIME_BUDGET] * 1e9
    for j in range(n):
        q[j] = q_best[j]
        qw[j] = q_best[j]
    mu = -1.0
    E = math.inf
    # One FK + Jacobian call site (each inlined copy of the walk costs compile time): qw is
    # evaluated as a trial step, or as q itself at the start and after a rejected step.
    trial = False
    steps = 1
    while True:
        fk_jacobian(chain, qw, T, J)
        E_at = task_error(T_d, T, J, task, e, R, errs)
        if trial:
            if E_at < E:
                gain = E - E_at
                for j in range(n):
                    q[j] = qw[j]
                E = E_at  # e, J and errs belong to the accepted point
                mu *= 0.3
                if E < best[0]:
                    best[0] = E
                    best[1] = errs[0]
                    best[2] = errs[1]
                    for j in range(n):
                        q_best[j] = q[j]
                if errs[0] <= tol_p and errs[1] <= tol_o:
                    return CONVERGED, iterations
                if gain <= 1e-12 * E or steps >= _POLISH_ITERATIONS:
                    break
                steps += 1
            else:
                mu *= 10.0
                if mu > 1e12 or steps >= _POLISH_ITERATIONS:
                    break
                steps += 1
                for j in range(n):
                    qw[j] = q[j]
                trial = False
                continue
        else:
            E = E_at
            if mu < 0.0:
                mu = params[P_DAMPING_SCALE] * E + params[P_DAMPING_BIAS]
        spent = budget_reason(iterations, max_iterations, start_ns, budget_ns)
        if spent == ITERATION_BUDGET:
            break
        if spent == TIME_BUDGET:
            return TIME_BUDGET, iterations
        if not lm_step(J, e, mu, A, g, dq):
            break
        for j in range(n):
            qw[j] = min(max(q[j] + dq[j], limits[0, j]), limits[1, j])
        iterations += 1
        trial = True
    return reason, iterations


@njit(**_OPTIONS)
def solve_one(chain, T_d, q_start, seed, limits, task, params, q_best, stats, prismatic, q, best, ws):
    """Solve one target into q_best (n,) and stats (6,): attempts with restarts, then a polish."""
    start_ns = clock_ns()
    n = q_start.shape[0]
    for j in range(n):
        q[j] = q_start[j]
        q_best[j] = q_start[j]
    best[0] = best[1] = best[2] = math.inf
    best_end = UNREACHABLE
    outside_limits = False
    iterations = np.int64(0)  # a literal 0 would compile _attempt twice (for Literal[int](0) and int64)
    attempt = 0
    while True:
        reason, end, iterations, improved, met_outside = _attempt(
            chain, T_d, limits, task, params, prismatic, q, q_best, best, iterations, start_ns, ws)
        outside_limits = outside_limits or met_outside
        if attempt == 0 or improved:
            best_end = end  # how the attempt that came closest ended
        if reason != CONTINUE:
            break
        reason = final_reason(attempt, params[P_MAX_RESTARTS], outside_limits, best_end)
        if reason != CONTINUE:
            break
        attempt += 1
        draw_within_limits(seed, attempt, limits, prismatic, q)
    if reason != CONVERGED and reason != TIME_BUDGET and iterations < params[P_MAX_ITERATIONS]:
        reason, iterations = _polish(chain, T_d, limits, task, params, q, q_best, best, iterations, reason,
                                     start_ns, ws)
    stats[S_POSITION_ERROR] = best[1]
    stats[S_ORIENTATION_ERROR] = best[2]
    stats[S_ITERATIONS] = iterations
    stats[S_RESTARTS] = attempt
    stats[S_REASON] = reason
    stats[S_TIME] = (clock_ns() - start_ns) * 1e-9

@njit(**_OPTIONS)
def solve_single(chain, T_d, q0, seed, limits, task, params, q_out, stats):
    """One target T_d (4, 4) from q0 (n,): :func:`solve_chunk` for N = 1 with fewer arguments.

    The same code path as :func:`solve_chunk`, hence bitwise the same results.
    """
    return solve_chunk(chain, T_d.reshape(1, 4, 4), q0.reshape(1, q0.shape[0]),
                       np.full(1, seed, dtype=np.uint64), limits, task, params,
                       q_out.reshape(1, q0.shape[0]), stats.reshape(1, N_STATS))


@njit(**_OPTIONS)
def solve_chunk(chain, targets, q0, seeds, limits, task, params, q_out, stats_out):
    """Solve targets (N, 4, 4) from q0 (1 or N, n) with seeds (N,) into q_out (N, n), stats_out (N, 6).

    Checks the inputs first (checking here saves ~5 us of numpy per single solve):
    returns -1 when solved, else the first row k whose target is not a rigid transform
    or whose q0 is not finite or outside the limits, without solving anything.
    """
    return _solve_rows(chain, targets, q0, seeds, limits, None, task, params, q_out, stats_out)


@njit(**_OPTIONS)
def solve_single_within(chain, T_d, q0, seed, limits, jump, task, params, q_out, stats):
    """:func:`solve_single` confined to |q - q0| <= jump (n,): :func:`solve_chunk_within` for N = 1."""
    return _solve_rows(chain, T_d.reshape(1, 4, 4), q0.reshape(1, q0.shape[0]), np.full(1, seed, dtype=np.uint64),
                       limits, jump, task, params, q_out.reshape(1, q0.shape[0]), stats.reshape(1, N_STATS))


@njit(**_OPTIONS)
def solve_chunk_within(chain, targets, q0, seeds, limits, jump, task, params, q_out, stats_out):
    """:func:`solve_chunk` with every row confined to |q - q0[k]| <= jump (n,) [rad] or [m].

    The bound is a box: row k is solved within the limits intersected with
    [q0[k] - jump, q0[k] + jump] (restarts drawn in it too), so no q beyond it is returned.
    """
    return _solve_rows(chain, targets, q0, seeds, limits, jump, task, params, q_out, stats_out)


@njit(**_OPTIONS)
def _solve_rows(chain, targets, q0, seeds, limits, jump, task, params, q_out, stats_out):
    n = q_out.shape[1]
    tolerance = params[P_ROTATION_TOLERANCE]
    for k in range(max(targets.shape[0], q0.shape[0])):
        if k < targets.shape[0] and not is_rigid(targets[k], tolerance):
            return k
        if k < q0.shape[0]:
            for j in range(n):
                v = q0[k, j]
                if not (limits[0, j] <= v <= limits[1, j]) or v == math.inf or v == -math.inf:
                    return k
    # Scratch, allocated once per chunk: T, J, A, R, e, g, dq, qw, errs.
    ws = (np.empty((4, 4)), np.empty((6, n)), np.empty((n, n)), np.empty((3, 3)), np.empty(6), np.empty(n),
          np.empty(n), np.empty(n), np.empty(2))
    q = np.empty(n)
    best = np.empty(3)
    box = np.empty((2, 0 if jump is None else n))
    prismatic = np.empty(n, dtype=np.bool_)
    coordinate_prismatic(chain, prismatic)
    for k in range(targets.shape[0]):
        start = q0[k] if q0.shape[0] > 1 else q0[0]
        if jump is None:
            solve_one(chain, targets[k], start, seeds[k], limits, task, params, q_out[k], stats_out[k],
                       prismatic, q, best, ws)
        else:
            jump_box(start, jump, limits, box)
            solve_one(chain, targets[k], start, seeds[k], box, task, params, q_out[k], stats_out[k],
                       prismatic, q, best, ws)
    return -1
