"""Compiled kernels of the closed-form inverse kinematics.

Private: the public entry points are in :mod:`kinverse.analytic`; the derivation is in
``docs/analytic.md``. Everything works on the joint lines at q = 0 in the world frame
(``T(q) = E_1(q_1) ... E_6(q_6) M``, see ``_geometry``), packed with the joint limits
into one float array ``plan`` whose slots are the ``PL_*`` indices of ``_plan``.

One kernel, :func:`run`, serves every entry point so each helper is compiled once
(numba links a call to a compiled function to whichever copy loaded first; one caller
means one copy, and results that do not depend on what ran before). For each target it

1. checks that the target is a rigid transform (else ``STATUS_BAD_TARGET``) and, in
   ``MODE_NEAREST``, that the reference is within the limits (else ``STATUS_BAD_REFERENCE``);
2. computes up to 8 candidate solutions with the subproblems of the detected structure;
3. measures each candidate's pose error by forward kinematics (the product of
   exponentials), polishes it with damped Newton steps when the error is above
   ``POLISH_*`` (a description that is only nearly spherical or parallel), and keeps it
   when it is below ``ACCEPT_*``;
4. wraps revolute joints into (-pi, pi] and drops duplicates (one row per class);
5. in ``MODE_LIMITED``, replaces each class by its 2 pi representative within the limits
   nearest (Euclidean norm) to the reference row, dropping classes without one; in
   ``MODE_NEAREST``, keeps only the nearest of those.

Outputs: ``out[k, j, :6]`` the joint values of class j of target k, ``out[k, j, 6:8]`` its
position [m] and orientation [rad] errors; ``meta[k]`` = (count, degenerate flags,
status). In ``MODE_NEAREST`` row 0 holds the chosen configuration.

numba's cache checks only the file that defines a kernel: after editing ``_algebra``,
``_structures`` or ``_check``, clear the kernel cache (``docs/install.md``), or ``run``
keeps the old code it was compiled with.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.solve.analytic._algebra import wrap
from kinverse.solve.analytic._check import check, rigid
from kinverse.solve.analytic._plan import (
    ACCEPT_ORIENTATION,
    ACCEPT_POSITION,
    CLASS_TOLERANCE,
    KIND_SPHERICAL,
    LIMIT_TOLERANCE,
    M_COUNT,
    M_FLAGS,
    M_STATUS,
    MAX_CANDIDATES,
    MODE_LIMITED,
    MODE_NEAREST,
    OPTIONS,
    PL_KIND,
    PL_LOWER,
    PL_PRISMATIC,
    PL_SCALE,
    PL_UPPER,
    STATUS_BAD_REFERENCE,
    STATUS_BAD_TARGET,
    STATUS_JOINT_LIMITS,
    STATUS_OK,
    STATUS_UNREACHABLE,
    TWO_PI,
)
from kinverse.solve.analytic._structures import parallel_axes, spherical_wrist


# ---------------------------------------------------------------------- limits
@njit(**OPTIONS)
def _in_limits(plan, cls, q0, q):
    """The 2 pi representatives of class ``cls`` nearest to q0 within the limits into q.

    Returns the squared distance |q - q0|^2, or -(violation) < 0 when some joint has no
    value within its limits (q is then clipped onto them).
    """
    dist = 0.0
    violation = 0.0
    for i in range(6):
        lo, hi = plan[PL_LOWER + i], plan[PL_UPPER + i]
        v = cls[i]
        if plan[PL_PRISMATIC + i] == 0.0:
            k = math.floor((q0[i] - v) / TWO_PI + 0.5)
            kmin = math.ceil((lo - LIMIT_TOLERANCE - v) / TWO_PI) if lo > -math.inf else -math.inf
            kmax = math.floor((hi + LIMIT_TOLERANCE - v) / TWO_PI) if hi < math.inf else math.inf
            if kmin > kmax:
                # No turn fits: the representative nearest the interval, then clipped.
                k = kmin if abs(v + TWO_PI * kmin - lo) < abs(v + TWO_PI * kmax - hi) else kmax
            else:
                k = min(max(k, kmin), kmax)
            v = v + TWO_PI * k
        if v < lo - LIMIT_TOLERANCE or v > hi + LIMIT_TOLERANCE:
            violation += max(lo - v, v - hi)
        v = min(max(v, lo), hi)
        q[i] = v
        dist += (v - q0[i]) ** 2
    return dist if violation == 0.0 else -violation


# ---------------------------------------------------------------------- entry point
@njit(**OPTIONS)
def _accepted(scale, ep, eo):
    return ep <= ACCEPT_POSITION * max(1.0, scale) and eo <= ACCEPT_ORIENTATION


@njit(**OPTIONS)
def _nearest(plan, T, qr, cand, n, q, work, R, t, J, e, A):
    """The accepted candidate nearest qr within the limits into q (row 0 of ``work`` gets its
    errors); returns STATUS_OK, STATUS_JOINT_LIMITS (q: the least violating, clipped) or
    STATUS_UNREACHABLE. Candidates are checked by FK in order of distance, so usually once."""
    scale = plan[PL_SCALE]
    dist = np.empty(MAX_CANDIDATES)
    for j in range(n):
        dist[j] = _in_limits(plan, cand[j], qr, q)
    order = np.argsort(dist[:n])
    # Feasible candidates (dist >= 0) nearest first.
    for idx in range(n):
        j = order[idx]
        if dist[j] < 0.0:
            continue
        _in_limits(plan, cand[j], qr, q)
        check(plan, T, q, R, t, J, e, A, True)
        for i in range(6):  # polishing may step a rounding error past a limit
            q[i] = min(max(q[i], plan[PL_LOWER + i]), plan[PL_UPPER + i])
        ep, eo = check(plan, T, q, R, t, J, e, A, False)
        if _accepted(scale, ep, eo):
            work[0], work[1] = ep, eo
            return STATUS_OK
    # None within the limits: the least violating true solution, clipped onto them.
    for idx in range(n - 1, -1, -1):
        j = order[idx]
        if dist[j] >= 0.0:
            continue
        work[2:8] = cand[j]
        ep, eo = check(plan, T, work[2:8], R, t, J, e, A, True)
        if _accepted(scale, ep, eo):
            _in_limits(plan, work[2:8], qr, q)
            ep, eo = check(plan, T, q, R, t, J, e, A, False)
            work[0], work[1] = ep, eo
            return STATUS_JOINT_LIMITS
    return STATUS_UNREACHABLE


@njit(**OPTIONS)
def _inside(plan, q):
    """Whether q is finite and within the limits (not NaN-tolerant: NaN fails every comparison)."""
    for i in range(6):
        if not (plan[PL_LOWER + i] <= q[i] <= plan[PL_UPPER + i]) or abs(q[i]) == math.inf:
            return False
    return True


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
    work = np.empty(8)
    first_bad = -1
    spherical = plan[PL_KIND] == KIND_SPHERICAL
    scale = plan[PL_SCALE]
    for k in range(m):
        T = targets[k]
        qr = qref[k if qref.shape[0] > 1 else 0]
        meta[k, M_COUNT] = 0
        meta[k, M_FLAGS] = 0
        if not rigid(T):
            meta[k, M_STATUS] = STATUS_BAD_TARGET
            if first_bad < 0:
                first_bad = k
            continue
        if mode == MODE_NEAREST and not _inside(plan, qr):
            meta[k, M_STATUS] = STATUS_BAD_REFERENCE
            if first_bad < 0:
                first_bad = k
            continue
        if spherical:
            n, flags = spherical_wrist(plan, T, qr, cand)
        else:
            n, flags = parallel_axes(plan, T, qr, cand)
        meta[k, M_FLAGS] = flags
        if mode == MODE_NEAREST:
            status = _nearest(plan, T, qr, cand, n, q, work, R, t, J, e, A)
            meta[k, M_STATUS] = status
            if status != STATUS_UNREACHABLE:
                meta[k, M_COUNT] = 1
                out[k, 0, :6] = q
                out[k, 0, 6], out[k, 0, 7] = work[0], work[1]
            continue
        count = 0
        for j in range(n):
            q[:] = cand[j]
            ep, eo = check(plan, T, q, R, t, J, e, A, True)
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
                if _in_limits(plan, out[k, j], qr, q) >= 0.0:
                    ep, eo = check(plan, T, q, R, t, J, e, A, False)
                    out[k, kept, :6] = q
                    out[k, kept, 6] = ep
                    out[k, kept, 7] = eo
                    kept += 1
            meta[k, M_COUNT] = kept
            if count and not kept:
                meta[k, M_STATUS] = STATUS_JOINT_LIMITS
    return first_bad
