"""Compiled kernels of the closed-form inverse kinematics.

Private: the public entry points are in :mod:`kinverse.analytic`; the derivation is in
``docs/analytic.md``. Everything works on the joint lines at q = 0 in the world frame
(``T(q) = E_1(q_1) ... E_6(q_6) M``, see ``_geometry``), packed with the joint limits
into one float array ``plan`` whose slots are the ``PL_*`` indices of ``_plan``.

Two entry points, :func:`nearest` (one target, the solution nearest a reference: what
``solve(method="analytic")`` calls) and :func:`run` (many targets, every mode; its
``MODE_NEAREST`` calls :func:`nearest` per target, so a batch gives the single call's
rows). :func:`run`, for each target,

1. checks that the target is a rigid transform (else ``STATUS_BAD_TARGET``) and, in
   ``MODE_NEAREST``, that the reference is within the limits (else ``STATUS_BAD_REFERENCE``);
2. computes up to 8 candidate solutions with the subproblems of the detected structure;
3. measures each candidate's pose error by forward kinematics (the product of
   exponentials), polishes it with damped Newton steps when the error is above
   ``POLISH_*`` (a description that is only nearly spherical or parallel), and keeps it
   when it is below ``ACCEPT_*``;
4. wraps revolute joints into (-pi, pi] and drops duplicates (one row per class);
5. in ``MODE_LIMITED``, replaces each class by its 2 pi representative within the limits
   nearest (Euclidean norm) to the reference row, dropping classes without one.

A plan marked ``PL_REVERSED`` holds the chain read from the tool to the base: the kernels
solve T^-1 on it with the reference in reverse order, then reverse each row and measure its
errors at the tool (``_check.tool_errors``), so callers see the robot's own joint order.

Outputs: ``out[k, j, :6]`` the joint values of class j of target k, ``out[k, j, 6:8]`` its
position [m] and orientation [rad] errors; ``meta[k]`` = (count, degenerate flags,
status). In ``MODE_NEAREST`` row 0 holds the chosen configuration (q0 when unreachable).

numba's own cache checks only the file that defines a kernel; :mod:`kinverse._numba_cache`
also stamps each cache with the kinverse modules that file imports (``_algebra``,
``_structures``, ``_parallel``, ``_limits``, ``_check``, ...), followed transitively, so an
edit of any of them recompiles these kernels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.solve.analytic._algebra import wrap
from kinverse.solve.analytic._check import check, errors, invert_into, rigid, tool_errors
from kinverse.solve.analytic._limits import in_limits
from kinverse.solve.analytic._parallel import parallel_axes
from kinverse.solve.analytic._plan import (
    ACCEPT_ORIENTATION,
    ACCEPT_POSITION,
    CLASS_TOLERANCE,
    EVERY,
    INLINE,
    KIND_SPHERICAL,
    M_COUNT,
    M_FLAGS,
    M_STATUS,
    MAX_CANDIDATES,
    MODE_LIMITED,
    MODE_NEAREST,
    NEAREST,
    NO,
    OPTIONS,
    PL_KIND,
    PL_LOWER,
    PL_PRISMATIC,
    PL_REVERSED,
    PL_SCALE,
    PL_UPPER,
    POLISH_ORIENTATION,
    POLISH_POSITION,
    STATUS_BAD_REFERENCE,
    STATUS_BAD_SHAPE,
    STATUS_BAD_TARGET,
    STATUS_JOINT_LIMITS,
    STATUS_OK,
    STATUS_UNREACHABLE,
    TWO_PI,
    YES,
)
from kinverse.solve.analytic._structures import spherical_wrist


@njit(**OPTIONS)
def _candidates(plan, T, qr, cand, nearest):
    if plan[PL_KIND] == KIND_SPHERICAL:
        return spherical_wrist(plan, T, qr, cand, nearest)
    return parallel_axes(plan, T, qr, cand, nearest)


@njit(**OPTIONS)
def _accepted(scale, ep, eo):
    return ep <= ACCEPT_POSITION * max(1.0, scale) and eo <= ACCEPT_ORIENTATION


@njit(**OPTIONS)
def _nearest_checked(plan, T, qr, q):
    """Every candidate, checked by FK nearest first and polished, the first accepted into q:
    (status, position error, orientation error) with STATUS_OK, STATUS_JOINT_LIMITS (q: the
    least violating true solution, clipped onto the limits) or STATUS_UNREACHABLE (q
    untouched). Candidates are checked in order of distance, so usually once."""
    scale = plan[PL_SCALE]
    cand = np.empty((MAX_CANDIDATES, 6))
    n, _, _ = _candidates(plan, T, qr, cand, EVERY)
    R, t, J, e, A = np.empty((3, 3)), np.empty(3), np.empty((6, 6)), np.empty(6), np.empty((6, 6))
    dist = np.empty(MAX_CANDIDATES)
    for j in range(n):
        dist[j] = in_limits(plan, cand[j], qr, q)
    # Indices by distance, ties in index order (a stable insertion sort: n <= 16, and
    # numba's argsort costs its own seconds of compile time).
    order = np.empty(max(n, 1), dtype=np.int64)
    for j in range(n):
        k = j
        while k > 0 and dist[order[k - 1]] > dist[j]:
            order[k] = order[k - 1]
            k -= 1
        order[k] = j
    # Feasible candidates (dist >= 0) nearest first.
    for idx in range(n):
        j = order[idx]
        if dist[j] < 0.0:
            continue
        in_limits(plan, cand[j], qr, q)
        check(plan, T, q, R, t, J, e, A, YES)
        for i in range(6):  # polishing may step a rounding error past a limit
            q[i] = min(max(q[i], plan[PL_LOWER + i]), plan[PL_UPPER + i])
        ep, eo = check(plan, T, q, R, t, J, e, A, NO)
        if _accepted(scale, ep, eo):
            return STATUS_OK, ep, eo
    # None within the limits: the least violating true solution, clipped onto them.
    row = np.empty(6)
    for idx in range(n - 1, -1, -1):
        j = order[idx]
        if dist[j] >= 0.0:
            continue
        row[:] = cand[j]
        ep, eo = check(plan, T, row, R, t, J, e, A, YES)
        if _accepted(scale, ep, eo):
            in_limits(plan, row, qr, q)
            ep, eo = check(plan, T, q, R, t, J, e, A, NO)
            return STATUS_JOINT_LIMITS, ep, eo
    return STATUS_UNREACHABLE, 0.0, 0.0


@njit(**OPTIONS)
def _inside(plan, q):
    """Whether q is finite and within the limits (not NaN-tolerant: NaN fails every comparison)."""
    for i in range(6):
        if not (plan[PL_LOWER + i] <= q[i] <= plan[PL_UPPER + i]) or abs(q[i]) == math.inf:
            return False
    return True


@njit(**OPTIONS)
def nearest(plan, T, q0, q):
    """:func:`forward_nearest`, for a reversed plan (``PL_REVERSED``) on T^-1 and the joints
    in reverse order, its errors measured at the tool."""
    if plan[PL_REVERSED] != 0.0:
        return _reversed_nearest(plan, T, q0, q)
    return _forward_nearest(plan, T, q0, q)  # inlined: no call on the common path


@njit(**INLINE)
def _reverse_into(src, dst):
    """dst (6,) = src (6,) in reverse order: joint values between the robot and a reversed plan."""
    for i in range(6):
        dst[i] = src[5 - i]


@njit(**OPTIONS)
def _reversed_nearest(plan, T, q0, q):
    if not rigid(T):
        return STATUS_BAD_TARGET, 0.0, 0.0
    inverse, ref, row = np.empty((4, 4)), np.empty(6), np.empty(6)
    invert_into(T, inverse)
    _reverse_into(q0, ref)
    status, ep, eo = forward_nearest(plan, inverse, ref, row)
    if status == STATUS_BAD_TARGET or status == STATUS_BAD_REFERENCE:
        return status, ep, eo
    ep, eo = tool_errors(plan, T, row)
    _reverse_into(row, q)
    return status, ep, eo


@njit(**OPTIONS)
def forward_nearest(plan, T, q0, q):
    """:func:`_forward_nearest` as a function of its own (what a reversed plan calls)."""
    return _forward_nearest(plan, T, q0, q)


@njit(**INLINE)
def _forward_nearest(plan, T, q0, q):
    """The solution within the limits nearest to q0 (6,) of the target T (4, 4), into q (6,).

    Returns (status, position error [m], orientation error [rad]) of q: STATUS_OK;
    STATUS_JOINT_LIMITS (solutions exist, none within the limits: q is the least violating,
    clipped onto them); STATUS_UNREACHABLE (q is q0); STATUS_BAD_TARGET or
    STATUS_BAD_REFERENCE (q untouched). The common case allocates nothing: the candidates
    stream through, the nearest kept (``_limits.emit``), and it alone is checked by FK; only
    when that check would polish it, or no candidate is within the limits, are all
    candidates kept and checked in order (:func:`_nearest_checked`), which gives the same
    answer in the common case.
    """
    if not rigid(T):
        return STATUS_BAD_TARGET, 0.0, 0.0
    if not _inside(plan, q0):
        return STATUS_BAD_REFERENCE, 0.0, 0.0
    _, _, best = _candidates(plan, T, q0, q.reshape((1, 6)), NEAREST)
    if best < math.inf:
        ep, eo = errors(plan, T, q)
        if ep <= POLISH_POSITION * plan[PL_SCALE] and eo <= POLISH_ORIENTATION:
            return STATUS_OK, ep, eo
    # Polishing, or no candidate within the limits (the stream skips those, so it cannot
    # tell "out of reach" from "outside the limits"): every candidate, checked in order.
    status, ep, eo = _nearest_checked(plan, T, q0, q)
    if status != STATUS_UNREACHABLE:
        return status, ep, eo
    q[:] = q0
    ep, eo = errors(plan, T, q)
    return STATUS_UNREACHABLE, ep, eo


@njit(**OPTIONS)
def nearest_into(plan, T, q0, rows, k):
    """:func:`nearest` into row k of ``rows`` (m, 6), after checking the shapes: what one call of
    ``analytic.solver`` runs (the row is the result's q; see ``_solver``). STATUS_BAD_SHAPE
    (nothing written) for a T that is not (4, 4), a q0 that is not (6,) or a k outside rows."""
    if T.shape[0] != 4 or T.shape[1] != 4 or q0.shape[0] != 6 or not 0 <= k < rows.shape[0]:
        return STATUS_BAD_SHAPE, 0.0, 0.0
    return nearest(plan, T, q0, rows[k])


@njit(**OPTIONS)
def run(plan, targets, qref, mode, out, meta):
    """Solve targets (m, 4, 4) for the robot of ``plan``; see the module docstring.

    ``qref`` (1 or m, 6): the value given to a free joint in a degenerate case, and in
    ``MODE_LIMITED`` and ``MODE_NEAREST`` the configuration representatives are nearest to.
    Returns the index of the first target that is not a rigid transform (or, in
    ``MODE_NEAREST``, whose reference is outside the limits), or -1.
    """
    m = targets.shape[0]
    cand = np.empty((MAX_CANDIDATES, 6))
    R = np.empty((3, 3))
    t = np.empty(3)
    J = np.empty((6, 6))
    e = np.empty(6)
    A = np.empty((6, 6))
    q = np.empty(6)
    first_bad = -1
    scale = plan[PL_SCALE]
    backwards = plan[PL_REVERSED] != 0.0
    inverse = np.empty((4, 4))  # a reversed plan's chain sees T^-1, and the reference reversed
    back = np.empty(6)
    for k in range(m):
        target = targets[k]
        ref = qref[k if qref.shape[0] > 1 else 0]
        meta[k, M_COUNT] = 0
        meta[k, M_FLAGS] = 0
        if mode == MODE_NEAREST:
            status, ep, eo = nearest(plan, target, ref, q)
            meta[k, M_STATUS] = status
            if status == STATUS_BAD_TARGET or status == STATUS_BAD_REFERENCE:
                if first_bad < 0:
                    first_bad = k
                continue
            meta[k, M_COUNT] = 1
            out[k, 0, :6] = q
            out[k, 0, 6], out[k, 0, 7] = ep, eo
            continue
        if not rigid(target):
            meta[k, M_STATUS] = STATUS_BAD_TARGET
            if first_bad < 0:
                first_bad = k
            continue
        T, qr = target, ref
        if backwards:
            invert_into(target, inverse)
            _reverse_into(ref, back)
            T, qr = inverse, back
        n, flags, _ = _candidates(plan, T, qr, cand, EVERY)
        meta[k, M_FLAGS] = flags
        count = 0
        for j in range(n):
            q[:] = cand[j]
            ep, eo = check(plan, T, q, R, t, J, e, A, YES)
            if not _accepted(scale, ep, eo):
                continue
            for i in range(6):
                if plan[PL_PRISMATIC + i] == 0.0:
                    q[i] = wrap(q[i])
            duplicate = False
            for other in range(count):
                same = True
                for i in range(6):
                    d = abs(q[i] - out[k, other, i])
                    if plan[PL_PRISMATIC + i] == 0.0:
                        d = min(d, TWO_PI - d)
                    if d > CLASS_TOLERANCE:
                        same = False
                        break
                if same:
                    duplicate = True
                    break
            if duplicate or count >= out.shape[1]:
                continue
            out[k, count, :6] = q
            out[k, count, 6] = ep
            out[k, count, 7] = eo
            count += 1
        meta[k, M_COUNT] = count
        meta[k, M_STATUS] = STATUS_OK if count else STATUS_UNREACHABLE
        if mode == MODE_LIMITED:
            kept = 0
            for j in range(count):
                if in_limits(plan, out[k, j], qr, q) >= 0.0:
                    ep, eo = check(plan, T, q, R, t, J, e, A, NO)
                    out[k, kept, :6] = q
                    out[k, kept, 6] = ep
                    out[k, kept, 7] = eo
                    kept += 1
            meta[k, M_COUNT] = kept
            if count and not kept:
                meta[k, M_STATUS] = STATUS_JOINT_LIMITS
        if backwards:  # the rows in the robot's joint order, their errors at the tool
            for j in range(int(meta[k, M_COUNT])):
                q[:] = out[k, j, :6]
                out[k, j, 6], out[k, j, 7] = tool_errors(plan, target, q)
                _reverse_into(q, out[k, j])
    return first_bad
