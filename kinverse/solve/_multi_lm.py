"""Compiled kernel of the multi-frame positional solve: Levenberg-Marquardt on a stacked task over a tree.

Private: the public entry point is :func:`kinverse.solve.multi.solve_frames`. One pass over the
tree gives every frame's pose; each target frame's weighted 6-row task error and Jacobian (the
single-frame solver's :func:`~kinverse.solve._steps.task_error`) are stacked, restricted to the
free coordinates, and one step is taken::

    dq_free = (J^T J + (lambda E + bias) I)^-1 J^T e,   E = 1/2 |e|^2     (J: (6k, f), e: (6k,))

(Sugihara 2011, as the single-frame solver). Joint limits are handled as that solver's default
``"reject"`` mode: steps are free and revolute joints are shifted by whole turns into their
limits; an attempt that converges (or nearly does) still outside them goes on from the nearest
point within them with projected steps, the joints on a limit that a step pushes outward held
(an active set), and is abandoned if that stalls. An attempt ends when every frame meets both tolerances within the limits,
when it stalls (E not cut by 10 % in ``_PATIENCE`` steps) or at its step cap. The next attempt
redraws, from the shared counter-based generator keyed on (seed, attempt), only the free
coordinates that move a frame not yet met within the limits (those shared with a met frame, every
other attempt); the others keep their values, so the frames of independent branches (the two arms
of a dual-arm robot) converge independently rather than in one lucky attempt for all. The best configuration within the limits is returned.

Arguments: ``frames`` (m, 4, 4) and ``links`` (m, 4) the model's compiled tree; ``index`` (k,)
the target frames; ``targets`` (N, k, 4, 4); ``tasks`` (k, 7) each frame's six row weights and
axis (-1 for row tasks); ``q0`` (1 or N, n); ``seeds`` (N,) uint64; ``limits`` (2, n);
``free`` (f,) the coordinates that move; ``moves`` (k, n) whether coordinate j moves frame t;
``prismatic`` (n,); ``params`` see ``P_*``; outputs
``q_out`` (N, n), ``frame_errors`` (N, k, 2) = (position [m], orientation [rad]) per frame and
``stats`` (N, ``N_STATS``) see ``S_*``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.model._kernels import rotation_log  # noqa: F401  (task_error's dependency, compiled with it)
from kinverse.model._tree_kernels import _jacobian, _poses
from kinverse.solve._restarts import (
    CONVERGED,
    ITERATION_BUDGET,
    JOINT_LIMITS,
    OPTIONS,
    TIME_BUDGET,
    UNREACHABLE,
    clock_ns,
    draw_configuration,
)
from kinverse.solve._steps import cholesky_solve, task_error, wrap_into_limits

P_TOL_POSITION, P_TOL_ORIENTATION, P_MAX_ITERATIONS, P_MAX_RESTARTS, P_ATTEMPT_ITERATIONS = 0, 1, 2, 3, 4
P_TIME_BUDGET, P_DAMPING_BIAS, P_DAMPING_SCALE = 5, 6, 7
N_PARAMS = 8
S_ITERATIONS, S_RESTARTS, S_REASON, S_TIME = 0, 1, 2, 3
N_STATS = 4

# As the single-frame solver: an attempt that has not cut E by 10 % in this many steps is
# abandoned, a fresh start being cheaper than creeping at a local minimum or on a limit.
_PATIENCE = 6
_PROGRESS = 0.9
# As the single-frame solver: an attempt nearly converged (E below _ABANDON_E) this far outside
# the limits [rad] or [m] will not come back, and is abandoned.
_FAR_OUTSIDE = 0.05
_ABANDON_E = 1e-4


@njit(**OPTIONS)
def _lm_step(J, e, damping, A, g, dq):
    """dq (f,) = (J^T J + damping I)^-1 J^T e by Cholesky, J (r, f); False if not positive definite.

    The normal equations over r stacked rows, then the single-frame solver's Cholesky solve.
    """
    f = J.shape[1]
    rows = J.shape[0]
    for i in range(f):
        s = 0.0
        for r in range(rows):
            s += J[r, i] * e[r]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for r in range(rows):
                s += J[r, i] * J[r, j]
            A[i, j] = s
        A[i, i] += damping
    return cholesky_solve(A, g, dq)


@njit(**OPTIONS)
def _evaluate(frames, links, needed, index, T_d, tasks, free, q, ws, frame_errors, tol_p, tol_o):
    """Stacked weighted error e and free-column Jacobian Js at q; returns (E, whether every frame meets the tolerances).

    frame_errors (k, 3) gets each frame's (position error, orientation error, E_t).
    """
    P, Jt, Js, e, et, R, errs = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6]
    _poses(frames, links, q, P, needed)
    E = 0.0
    met = True
    for t in range(index.shape[0]):
        _jacobian(frames, links, P, index[t], Jt)
        E_t = task_error(T_d[t], P[index[t]], Jt, tasks[t], et, R, errs)
        E += E_t
        frame_errors[t, 0] = errs[0]
        frame_errors[t, 1] = errs[1]
        frame_errors[t, 2] = E_t
        if not (errs[0] <= tol_p and errs[1] <= tol_o):
            met = False
        for r in range(6):
            e[6 * t + r] = et[r]
            for c in range(free.shape[0]):
                Js[6 * t + r, c] = Jt[r, free[c]]
    return E, met


@njit(**OPTIONS)
def _hold(Js, dq, q, free, limits):
    """Zero the columns of Js (r, f) of joints on a limit that dq would push past it; True if any."""
    held = False
    for c in range(free.shape[0]):
        j = free[c]
        if (q[j] <= limits[0, j] and dq[c] < 0.0) or (q[j] >= limits[1, j] and dq[c] > 0.0):
            held = True
            for r in range(Js.shape[0]):
                Js[r, c] = 0.0
    return held


@njit(**OPTIONS)
def _restart(q, qw, draw, free, moves, ferr, limits, prismatic, tol_p, tol_o, good, shared_too):
    """The next attempt's start in q, from the last attempt's end qw (wrapped) and a fresh draw.

    A frame is good when it meets the tolerances with all its coordinates within the limits.
    Coordinates that move only good frames keep their values; those that move only frames that are
    not good are redrawn; those shared by both (a humanoid's torso under two hands) are redrawn only
    when ``shared_too`` (every other attempt), so a met hand is not always thrown away with the
    other. Unlimited prismatic coordinates (a floating base's translation) are never redrawn.
    """
    k = moves.shape[0]
    for t in range(k):
        good[t] = ferr[t, 0] <= tol_p and ferr[t, 1] <= tol_o
        if good[t]:
            for c in range(free.shape[0]):
                m = free[c]
                if moves[t, m] and not (limits[0, m] <= qw[m] <= limits[1, m]):
                    good[t] = False
                    break
    for c in range(free.shape[0]):
        j = free[c]
        bad_frame = False
        good_frame = False
        for t in range(k):
            if moves[t, j]:
                if good[t]:
                    good_frame = True
                else:
                    bad_frame = True
        redraw = bad_frame and (shared_too or not good_frame)
        if prismatic[j] and not (limits[0, j] > -math.inf and limits[1, j] < math.inf):
            redraw = False
        q[j] = draw[j] if redraw else qw[j]


@njit(**OPTIONS)
def _solve_one(frames, links, needed, index, T_d, tasks, q_start, seed, limits, free, moves, prismatic, params,
               q_best, frame_best, stats, q, qw, draw, ws, A, g, dq, ferr, ref, good):
    start_ns = clock_ns()
    n = q.shape[0]
    k = index.shape[0]
    tol_p = params[P_TOL_POSITION]
    tol_o = params[P_TOL_ORIENTATION]
    max_iterations = params[P_MAX_ITERATIONS]
    budget_ns = params[P_TIME_BUDGET] * 1e9
    Js = ws[2]
    e = ws[3]
    for j in range(n):
        q[j] = q_start[j]
        q_best[j] = q_start[j]
    best_E = math.inf
    iterations = 0
    attempt = 0
    reason = UNREACHABLE
    met_outside = False
    while True:
        for t in range(k):
            ref[t] = math.inf
        since = 0
        in_attempt = 0
        projected = False
        while True:
            E, met = _evaluate(frames, links, needed, index, T_d, tasks, free, q, ws, ferr, tol_p, tol_o)
            # Steps are free; whole turns bring revolute joints back (the poses are unchanged).
            outside = wrap_into_limits(q, limits, prismatic, qw)
            inside = outside == 0.0
            if inside and (E < best_E or met):
                best_E = E
                for j in range(n):
                    q_best[j] = qw[j]
                for t in range(k):
                    frame_best[t, 0] = ferr[t, 0]
                    frame_best[t, 1] = ferr[t, 1]
            if met and inside:
                reason = CONVERGED
                break
            if (met or (outside > _FAR_OUTSIDE and E < _ABANDON_E)) and not inside:
                if projected:
                    met_outside = True
                    break
                # Converging outside the limits: go on from the nearest point within them with
                # projected steps, joints on a limit that the step pushes outward held (an
                # active set), as a solution on a limit is met from either side.
                projected = True
                met_outside = met_outside or met
                for c in range(free.shape[0]):
                    j = free[c]
                    q[j] = min(max(qw[j], limits[0, j]), limits[1, j])
                for t in range(k):
                    ref[t] = math.inf
                since = 0
                continue
            if iterations >= max_iterations:
                reason = ITERATION_BUDGET
                break
            if clock_ns() - start_ns > budget_ns:
                reason = TIME_BUDGET
                break
            # Progress of any frame still off its target keeps the attempt going: the sum E is
            # ruled by the worst frame and would end an attempt in which another one converges.
            since += 1
            for t in range(k):
                if ferr[t, 2] < _PROGRESS * ref[t] and not (ferr[t, 0] <= tol_p and ferr[t, 1] <= tol_o):
                    ref[t] = ferr[t, 2]
                    since = 0
            if since >= _PATIENCE or in_attempt >= params[P_ATTEMPT_ITERATIONS]:
                break
            damping = params[P_DAMPING_SCALE] * E + params[P_DAMPING_BIAS]
            if not _lm_step(Js, e, damping, A, g, dq):
                break
            if projected:
                if _hold(Js, dq, q, free, limits) and not _lm_step(Js, e, damping, A, g, dq):
                    break
                for c in range(free.shape[0]):
                    j = free[c]
                    q[j] = min(max(q[j] + dq[c], limits[0, j]), limits[1, j])
            else:
                for c in range(free.shape[0]):
                    q[free[c]] += dq[c]
            iterations += 1
            in_attempt += 1
        if reason != UNREACHABLE or attempt >= params[P_MAX_RESTARTS]:
            break
        attempt += 1
        draw_configuration(seed, attempt, limits, draw)
        wrap_into_limits(q, limits, prismatic, qw)
        _restart(q, qw, draw, free, moves, ferr, limits, prismatic, tol_p, tol_o, good, attempt % 2 == 0)
    if reason == UNREACHABLE and met_outside:
        reason = JOINT_LIMITS
    stats[S_ITERATIONS] = iterations
    stats[S_RESTARTS] = attempt
    stats[S_REASON] = reason
    stats[S_TIME] = (clock_ns() - start_ns) * 1e-9


@njit(**OPTIONS)
def solve_chunk(frames, links, index, targets, tasks, q0, seeds, limits, free, moves, prismatic, params,
                q_out, frame_errors, stats):
    """Solve N target sets (see the module docstring); the inputs are checked by the caller."""
    n = q_out.shape[1]
    k = index.shape[0]
    f = free.shape[0]
    ws = (np.empty((frames.shape[0], 4, 4)), np.empty((6, n)), np.empty((6 * k, f)), np.empty(6 * k),
          np.empty(6), np.empty((3, 3)), np.empty(2))
    A = np.empty((f, f))
    g = np.empty(f)
    dq = np.empty(f)
    ferr = np.empty((k, 3))
    ref = np.empty(k)
    needed = np.ones(frames.shape[0], dtype=np.bool_)  # the caller passes the targets' subtree only
    good = np.empty(k, dtype=np.bool_)
    q = np.empty(n)
    qw = np.empty(n)
    draw = np.empty(n)
    for i in range(targets.shape[0]):
        start = q0[i] if q0.shape[0] > 1 else q0[0]
        _solve_one(frames, links, needed, index, targets[i], tasks, start, seeds[i], limits, free, moves, prismatic, params,
                   q_out[i], frame_errors[i], stats[i], q, qw, draw, ws, A, g, dq, ferr, ref, good)
