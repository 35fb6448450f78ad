"""The joint limits in the closed-form kernels: 2 pi representatives and the nearest candidate (compiled).

Private (see ``_kernels``). A class fixes a revolute joint modulo 2 pi; its representative
is the value ``v + 2 pi k`` within the limits nearest to a reference, and the distance of a
candidate to the reference is the Euclidean norm over joints of those (each joint chooses
its turn independently, so the per-joint choice minimises the sum).
"""

from __future__ import annotations

import math

from numba import njit

from kinverse.solve.analytic._plan import INLINE, LIMIT_TOLERANCE, PL_LOWER, PL_PRISMATIC, PL_UPPER, TWO_PI

_TURNS_PER_RADIAN = 1.0 / TWO_PI


@njit(**INLINE)
def representative(plan, i, v, ref):
    """(value, violation) of joint i's value ``v``: for a revolute joint the 2 pi shift of v
    within the limits nearest to ``ref`` (the one nearest the interval when none fits), clipped
    onto the limits; ``violation`` > 0 by how far it lies outside them (beyond the tolerance)."""
    lo, hi = plan[PL_LOWER + i], plan[PL_UPPER + i]
    if plan[PL_PRISMATIC + i] == 0.0:
        k = math.floor((ref - v) * _TURNS_PER_RADIAN + 0.5)
        kmin = math.ceil((lo - LIMIT_TOLERANCE - v) * _TURNS_PER_RADIAN) if lo > -math.inf else -math.inf
        kmax = math.floor((hi + LIMIT_TOLERANCE - v) * _TURNS_PER_RADIAN) if hi < math.inf else math.inf
        if kmin > kmax:
            # No turn fits: the representative nearest the interval, then clipped.
            k = kmin if abs(v + TWO_PI * kmin - lo) < abs(v + TWO_PI * kmax - hi) else kmax
        else:
            k = min(max(k, kmin), kmax)
        v = v + TWO_PI * k
    violation = 0.0
    if v < lo - LIMIT_TOLERANCE or v > hi + LIMIT_TOLERANCE:
        violation = max(lo - v, v - hi)
    return min(max(v, lo), hi), violation


@njit(**INLINE)
def share(plan, qr, i, v):
    """Joint i's part (value - qr_i)^2 of the squared distance, or inf when no turn of v fits."""
    value, violation = representative(plan, i, v, qr[i])
    return (value - qr[i]) ** 2 if violation == 0.0 else math.inf


@njit(**INLINE)
def in_limits(plan, cls, q0, q):
    """The 2 pi representatives of class ``cls`` nearest to q0 within the limits into q.

    Returns the squared distance |q - q0|^2, or -(violation) < 0 when some joint has no
    value within its limits (q is then clipped onto them).
    """
    dist = 0.0
    violation = 0.0
    for i in range(6):
        value, off = representative(plan, i, cls[i], q0[i])
        violation += off
        q[i] = value
        dist += (value - q0[i]) ** 2
    return dist if violation == 0.0 else -violation


@njit(**INLINE)
def emit(plan, qr, cand, count, best, nearest, q1, q2, q3, q4, q5, q6):
    """Record a candidate; returns (count, best) updated.

    All candidates (``nearest`` False): row ``count`` of ``cand``, counted, while there is room.
    Nearest: ``cand[0]`` takes the candidate's representatives when they are all within the
    limits and nearer to ``qr`` than ``best`` (a squared distance), which it then becomes.
    """
    if not nearest:
        if count >= cand.shape[0]:
            return count, best
        cand[count, 0], cand[count, 1], cand[count, 2] = q1, q2, q3
        cand[count, 3], cand[count, 4], cand[count, 5] = q4, q5, q6
        return count + 1, best
    # Joint by joint, leaving as soon as the candidate is outside the limits or no nearer.
    v1, off = representative(plan, 0, q1, qr[0])
    d = (v1 - qr[0]) ** 2
    if off != 0.0 or d >= best:
        return count + 1, best
    v2, off = representative(plan, 1, q2, qr[1])
    d += (v2 - qr[1]) ** 2
    if off != 0.0 or d >= best:
        return count + 1, best
    v3, off = representative(plan, 2, q3, qr[2])
    d += (v3 - qr[2]) ** 2
    if off != 0.0 or d >= best:
        return count + 1, best
    v4, off = representative(plan, 3, q4, qr[3])
    d += (v4 - qr[3]) ** 2
    if off != 0.0 or d >= best:
        return count + 1, best
    v5, off = representative(plan, 4, q5, qr[4])
    d += (v5 - qr[4]) ** 2
    if off != 0.0 or d >= best:
        return count + 1, best
    v6, off = representative(plan, 5, q6, qr[5])
    d += (v6 - qr[5]) ** 2
    if off != 0.0 or d >= best:
        return count + 1, best
    cand[0, 0], cand[0, 1], cand[0, 2], cand[0, 3], cand[0, 4], cand[0, 5] = v1, v2, v3, v4, v5, v6
    return count + 1, d
