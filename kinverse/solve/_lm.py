"""Compiled kernels of the positional IK solver: Levenberg-Marquardt with restarts.

Private: the public entry points are :func:`kinverse.solve` and
:func:`kinverse.solve_batch`. One kernel, :func:`solve_chunk`, solves a run of targets
one after another (:func:`solve_single` is its N = 1 case with fewer arguments), so
``solve`` and ``solve_batch`` give bitwise identical results for the same target and
seed, and a batch split over threads gives the same results whatever the chunk size.

The step is Sugihara's (2011) Levenberg-Marquardt step with error-dependent damping
(NOTES section 5)::

    dq = (J^T W_E J + W_N)^-1 J^T W_E e,   W_N = lambda E I + W_bar,   E = 1/2 e^T W_E e

with W_E = diag(w^2) from the task weights (J^T W_E J + W_N is solved by Cholesky).
Joint limits (``P_PROJECT``): either q + dq is projected onto the limits every step, or
(default) steps are free, revolute joints are shifted by whole turns into their limits,
and a converged q still outside them is tried once clipped onto the nearest limit, then
rejected. An attempt ends when the task error meets both tolerances, when it stalls (E
not cut by 10 % in ``_PATIENCE`` steps), when it nearly converges well outside the limits,
or after its step cap; the next starts from a configuration drawn uniformly within the
limits by a counter-based generator (SplitMix64) keyed on (seed, attempt), so no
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
import sys

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from kinverse.model._kernels import fk_jacobian, rotation_log

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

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
S_POSITION_ERROR = 0
S_ORIENTATION_ERROR = 1
S_ITERATIONS = 2
S_RESTARTS = 3
S_REASON = 4
S_TIME = 5
N_STATS = 6

#: Reason codes, in the order of :data:`kinverse.solve.REASONS`.
CONVERGED, UNREACHABLE, JOINT_LIMITS, ITERATION_BUDGET, TIME_BUDGET = 0, 1, 2, 3, 4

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

# CLOCK_MONOTONIC differs between Linux and macOS; resolved once per compilation.
_CLOCK_MONOTONIC = 6 if sys.platform == "darwin" else 1

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@intrinsic
def _monotonic_ns(typingctx):  # type: ignore[no-untyped-def]
    """Monotonic clock [ns] from libc ``clock_gettime``, callable without the GIL.

    An intrinsic rather than a ctypes call: it names the symbol instead of embedding
    its address, so the kernels that use it can still be cached.
    """
    sig = types.int64()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        i64, i32 = ir.IntType(64), ir.IntType(32)
        timespec = ir.LiteralStructType([i64, i64])
        fnty = ir.FunctionType(i32, [i32, timespec.as_pointer()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, _CLOCK_MONOTONIC), ts])
        sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
        nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return sig, codegen


@njit(**_OPTIONS)
def monotonic_ns():
    """The kernels' monotonic clock [ns], for tests."""
    return _monotonic_ns()


@njit(**_OPTIONS)
def _mix(x):
    """SplitMix64 finalizer (Steele, Lea and Flood 2014): a counter-based generator."""
    z = x + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(**_OPTIONS)
def draw_configuration(seed, attempt, limits, q_out):
    """q_out (n,) uniform within the limits ([-pi, pi] where unlimited), keyed on (seed, attempt)."""
    key = _mix(_mix(seed) ^ np.uint64(attempt))
    for j in range(q_out.shape[0]):
        z = _mix(key + np.uint64(j) * _GOLDEN)
        u = np.float64(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)
        lo = limits[0, j]
        hi = limits[1, j]
        if not (lo > -math.inf):
            lo = -math.pi
        if not (hi < math.inf):
            hi = math.pi
        q_out[j] = lo + u * (hi - lo)


@njit(**_OPTIONS)
def is_rigid(T, tolerance):
    """Whether T (4, 4) is finite with last row (0, 0, 0, 1) and |R R^T - I| <= tolerance."""
    for i in range(4):
        for j in range(4):
            v = T[i, j]
            if not math.isfinite(v):
                return False
    if abs(T[3, 0]) > 1e-12 or abs(T[3, 1]) > 1e-12 or abs(T[3, 2]) > 1e-12 or abs(T[3, 3] - 1.0) > 1e-12:
        return False
    for i in range(3):
        for j in range(3):
            d = T[i, 0] * T[j, 0] + T[i, 1] * T[j, 1] + T[i, 2] * T[j, 2]
            if i == j:
                d -= 1.0
            if abs(d) > tolerance:
                return False
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
           - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return det > 0.0


@njit(**_OPTIONS)
def first_bad_pose(targets, tolerance):
    """Index of the first target (N, 4, 4) that is not a rigid transform, or -1."""
    for k in range(targets.shape[0]):
        if not is_rigid(targets[k], tolerance):
            return k
    return -1


@njit(**_OPTIONS)
def _task_error(T_d, T, J, task, e, R, out2):
    """Weighted task error into e (6,), J (6, n) turned in place into the task Jacobian; returns E.

    Row tasks: e = w * [p_d - p; log(R_d R^T)], J <- w * J (rows of weight 0 drop out).
    Axis task: the angular rows are e_a = a x a_d with Jacobian -S(a_d) S(a) J_w.
    out2 = (norm of the selected position rows [m], norm of the selected rotation rows
    or the axis misalignment angle [rad]).
    """
    n = J.shape[1]
    e[0] = T_d[0, 3] - T[0, 3]
    e[1] = T_d[1, 3] - T[1, 3]
    e[2] = T_d[2, 3] - T[2, 3]
    axis = int(task[6])
    if axis < 0:
        if task[3] > 0.0 or task[4] > 0.0 or task[5] > 0.0:
            for i in range(3):
                for j in range(3):
                    R[i, j] = T_d[i, 0] * T[j, 0] + T_d[i, 1] * T[j, 1] + T_d[i, 2] * T[j, 2]
            rotation_log(R, e[3:])
        else:
            e[3] = e[4] = e[5] = 0.0
        s = 0.0
        for r in range(3, 6):
            if task[r] > 0.0:
                s += e[r] * e[r]
        out2[1] = math.sqrt(s)
    else:
        ax, ay, az = T[0, axis], T[1, axis], T[2, axis]
        dx, dy, dz = T_d[0, axis], T_d[1, axis], T_d[2, axis]
        cx = ay * dz - az * dy
        cy = az * dx - ax * dz
        cz = ax * dy - ay * dx
        e[3], e[4], e[5] = cx, cy, cz
        # -S(a_d) S(a) = (a_d . a) I - a a_d^T
        dot = ax * dx + ay * dy + az * dz
        for c in range(n):
            wx, wy, wz = J[3, c], J[4, c], J[5, c]
            dw = dx * wx + dy * wy + dz * wz
            J[3, c] = dot * wx - ax * dw
            J[4, c] = dot * wy - ay * dw
            J[5, c] = dot * wz - az * dw
        out2[1] = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)
    s = 0.0
    for r in range(3):
        if task[r] > 0.0:
            s += e[r] * e[r]
    out2[0] = math.sqrt(s)
    E = 0.0
    for r in range(6):
        w = task[r]
        if w != 1.0:
            e[r] *= w
            for c in range(n):
                J[r, c] *= w
        E += e[r] * e[r]
    return 0.5 * E


@njit(**_OPTIONS)
def _lm_step(J, e, damping, A, g, dq):
    """dq = (J^T J + damping I)^-1 J^T e by Cholesky; False if A is not positive definite."""
    n = J.shape[1]
    for i in range(n):
        s = 0.0
        for r in range(6):
            s += J[r, i] * e[r]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for r in range(6):
                s += J[r, i] * J[r, j]
            A[i, j] = s
        A[i, i] += damping
    # In-place Cholesky A = L L^T (lower triangle).
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not (s > 0.0):
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / d
    for i in range(n):
        t = g[i]
        for k in range(i):
            t -= A[i, k] * dq[k]
        dq[i] = t / A[i, i]
    for i in range(n - 1, -1, -1):
        t = dq[i]
        for k in range(i + 1, n):
            t -= A[k, i] * dq[k]
        dq[i] = t / A[i, i]
    return True


@njit(**_OPTIONS)
def _wrap_into_limits(q, limits, prismatic, q_out):
    """q_out = q with revolute joints shifted by whole turns into their limits where they fit.

    Returns the largest distance of q_out outside the limits, 0.0 when within them.
    """
    worst = 0.0
    for j in range(q.shape[0]):
        v = q[j]
        lo = limits[0, j]
        hi = limits[1, j]
        if (v < lo or v > hi) and not prismatic[j] and lo > -math.inf:
            turned = lo + (v - lo) % (2.0 * math.pi)
            if turned <= hi:
                v = turned
        if v < lo:
            worst = max(worst, lo - v)
        elif v > hi:
            worst = max(worst, v - hi)
        q_out[j] = v
    return worst


@njit(**_OPTIONS)
def _solve_one(chain, T_d, q_start, seed, limits, task, params, q_best, stats,
               T, J, A, R, e, g, dq, q, qw, errs, prismatic):
    """Solve one target into q_best (n,) and stats (6,); see the module docstring."""
    start_ns = _monotonic_ns()
    n = q_start.shape[0]
    tol_p = params[P_TOL_POSITION]
    tol_o = params[P_TOL_ORIENTATION]
    max_iterations = params[P_MAX_ITERATIONS]
    max_restarts = params[P_MAX_RESTARTS]
    attempt_cap = params[P_ATTEMPT_ITERATIONS]
    budget_ns = params[P_TIME_BUDGET] * 1e9
    bias = params[P_DAMPING_BIAS]
    project = params[P_PROJECT] != 0.0
    scale = params[P_DAMPING_SCALE]
    abandon_E = params[P_ABANDON]

    for j in range(n):
        q[j] = q_start[j]
        q_best[j] = q_start[j]
    best_E = math.inf
    best_p = math.inf
    best_o = math.inf
    best_end = UNREACHABLE
    best_attempt = 0
    outside_limits = False
    E = math.inf
    iterations = 0
    attempt = 0
    reason = UNREACHABLE
    done = False
    while not done:
        ref_E = math.inf
        since = 0
        in_attempt = 0
        clamped = False
        retried = False
        end = UNREACHABLE
        while True:
            if not fk_jacobian(chain, q, T, J):
                # Unreachable for finite inputs; kept so a NaN can never leak out.
                end = UNREACHABLE
                break
            E = _task_error(T_d, T, J, task, e, R, errs)
            outside = _wrap_into_limits(q, limits, prismatic, qw)
            inside = outside == 0.0
            if inside and E < best_E:
                best_E = E
                best_p = errs[0]
                best_o = errs[1]
                best_attempt = attempt
                for j in range(n):
                    q_best[j] = qw[j]
            if errs[0] <= tol_p and errs[1] <= tol_o:
                if inside:
                    reason = CONVERGED
                    done = True
                    best_p = errs[0]
                    best_o = errs[1]
                    for j in range(n):
                        q_best[j] = qw[j]
                    break
                if not retried:
                    # Solutions on a limit are met from either side: try the nearest
                    # point within the limits once before rejecting the solution.
                    retried = True
                    for j in range(n):
                        q[j] = min(max(qw[j], limits[0, j]), limits[1, j])
                    continue
                end = JOINT_LIMITS
                outside_limits = True
                break
            if retried or (outside > _FAR_OUTSIDE and E < abandon_E):
                # Nearly converged, and well outside the limits: it will not come back.
                end = JOINT_LIMITS
                outside_limits = True
                break
            if iterations >= max_iterations:
                reason = ITERATION_BUDGET
                done = True
                break
            if _monotonic_ns() - start_ns > budget_ns:
                reason = TIME_BUDGET
                done = True
                break
            if E < _PROGRESS * ref_E:
                ref_E = E
                since = 0
            else:
                since += 1
            if since >= _PATIENCE:
                end = JOINT_LIMITS if clamped else UNREACHABLE
                break
            if in_attempt >= attempt_cap:
                end = ITERATION_BUDGET
                break
            if not _lm_step(J, e, scale * E + bias, A, g, dq):
                end = UNREACHABLE
                break
            clamped = False
            for j in range(n):
                v = q[j] + dq[j]
                if project:
                    if v < limits[0, j]:
                        v = limits[0, j]
                        clamped = True
                    elif v > limits[1, j]:
                        v = limits[1, j]
                        clamped = True
                q[j] = v
            iterations += 1
            in_attempt += 1
        if best_attempt == attempt:
            best_end = end
        if done:
            break
        if attempt >= max_restarts:
            # An attempt that met the tolerances outside the limits shows the target is
            # reachable, only not within them.
            reason = JOINT_LIMITS if outside_limits else best_end
            break
        attempt += 1
        draw_configuration(seed, attempt, limits, q)
    if reason != CONVERGED and reason != TIME_BUDGET and iterations < max_iterations:
        # Every attempt stopped early: descend from the best point found to the closest
        # configuration within the limits, by classic LM with step acceptance (Nielsen
        # style damping updates) and steps projected onto the limits.
        for j in range(n):
            q[j] = q_best[j]
        mu = -1.0
        evaluate = True
        for _ in range(_POLISH_ITERATIONS):
            if evaluate:
                fk_jacobian(chain, q, T, J)
                E = _task_error(T_d, T, J, task, e, R, errs)
                if mu < 0.0:
                    mu = scale * E + bias
            if iterations >= max_iterations:
                break
            if _monotonic_ns() - start_ns > budget_ns:
                reason = TIME_BUDGET
                break
            if not _lm_step(J, e, mu, A, g, dq):
                break
            for j in range(n):
                qw[j] = min(max(q[j] + dq[j], limits[0, j]), limits[1, j])
            iterations += 1
            fk_jacobian(chain, qw, T, J)
            E_trial = _task_error(T_d, T, J, task, e, R, errs)
            if E_trial < E:
                gain = E - E_trial
                for j in range(n):
                    q[j] = qw[j]
                E = E_trial
                evaluate = False  # e, J and errs already belong to the accepted point
                mu *= 0.3
                if E < best_E:
                    best_E = E
                    best_p = errs[0]
                    best_o = errs[1]
                    for j in range(n):
                        q_best[j] = q[j]
                if errs[0] <= tol_p and errs[1] <= tol_o:
                    reason = CONVERGED
                    break
                if gain <= 1e-12 * E:
                    break
            else:
                evaluate = True
                mu *= 10.0
                if mu > 1e12:
                    break
    stats[S_POSITION_ERROR] = best_p
    stats[S_ORIENTATION_ERROR] = best_o
    stats[S_ITERATIONS] = iterations
    stats[S_RESTARTS] = attempt
    stats[S_REASON] = reason
    stats[S_TIME] = (_monotonic_ns() - start_ns) * 1e-9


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
    T = np.empty((4, 4))
    J = np.empty((6, n))
    A = np.empty((n, n))
    R = np.empty((3, 3))
    e = np.empty(6)
    g = np.empty(n)
    dq = np.empty(n)
    q = np.empty(n)
    qw = np.empty(n)
    prismatic = np.empty(n, dtype=np.bool_)
    for j in range(n):
        prismatic[j] = chain[j, 3, 3] != 0.0
    errs = np.empty(2)
    for k in range(targets.shape[0]):
        start = q0[k] if q0.shape[0] > 1 else q0[0]
        _solve_one(chain, targets[k], start, seeds[k], limits, task, params, q_out[k], stats_out[k],
                   T, J, A, R, e, g, dq, q, qw, errs, prismatic)
    return -1
