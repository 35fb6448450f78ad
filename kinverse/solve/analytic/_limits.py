"""The joint limits in the closed-form kernels: 2 pi representatives and the nearest candidate (compiled).

Private (see ``_kernels``). A class fixes a revolute joint modulo 2 pi; its representative
is the value ``v + 2 pi k`` within the limits nearest to a reference, and the distance of a
candidate to the reference is the Euclidean norm over joints of those (each joint chooses
its turn independently, so the per-joint choice minimises the sum).
"""

from __future__ import annotations

import math

from numba import njit

from kinverse.solve.analytic._plan import (
    INLINE,
    LIMIT_TOLERANCE,
    PL_LOWER,
    PL_PRISMATIC,
    PL_UPPER,
    TWO_PI,
)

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
    # Joint by joint, leaving as soon as the candidate is outside the limits or no nearer;
    # the values are written (computed again, the same) only for a nearer candidate. Loops
    # rather than six written-out joints: two inlined copies of representative instead of six,
    # about 15 s less to compile, for a search a few per cent slower (docs/analytic.md).
    qs = (q1, q2, q3, q4, q5, q6)
    d = 0.0
    for i in range(6):
        value, off = representative(plan, i, qs[i], qr[i])
        d += (value - qr[i]) ** 2
        if off != 0.0 or d >= best:
            return count + 1, best
    for i in range(6):
        cand[0, i] = representative(plan, i, qs[i], qr[i])[0]
    return count + 1, d
