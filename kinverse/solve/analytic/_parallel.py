"""Candidate solutions of the three-parallel-axes structure, the UR family (compiled).

Private, the companion of ``_structures`` (the spherical wrist), with the same contract:
``nearest`` False records every candidate in ``cand``, True keeps only the one nearest ``qr``;
it returns (count, flags, best squared distance). The derivation is in ``docs/analytic.md``.
"""

from __future__ import annotations

import math

from numba import njit

from kinverse.solve.analytic._algebra import (
    add,
    angle,
    apply,
    apply_t,
    cross,
    dot,
    point,
    rot_dot,
    rotate_cs,
    sub,
    subproblem1_raw,
    trig_solve_raw,
    turn_bound,
    vec,
)
from kinverse.solve.analytic._limits import emit
from kinverse.solve.analytic._plan import (
    DEGENERATE,
    FLAG_ELBOW,
    FLAG_SHOULDER,
    FLAG_WRIST,
    OPTIONS,
    PL_C,
    PL_CM,
    PL_M,
    PL_P,
    PL_SCALE,
    PL_W,
    PL_W6M,
    PL_X,
)
from kinverse.solve.analytic._structures import cos_sin, reference_cs

_NAN = math.nan


# ---------------------------------------------------------------------- three parallel axes
@njit(**OPTIONS)
def parallel_axes(plan, T, qr, cand, nearest):
    """Candidates for axes 2-4 parallel and axes 5, 6 meeting: q1, q5, q6, then the planar 2R.

    In nearest mode each level is passed over when a lower bound of its distance to qr
    (:func:`~kinverse.solve.analytic._algebra.turn_bound` of the joints so far) is no less
    than the best so far; the arctangents are taken only for the candidates that remain.
    """
    scale = plan[PL_SCALE]
    tol_len = DEGENERATE * scale
    w1, w, w5, w6 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 12), vec(plan, PL_W + 15)
    p1, p2, p3 = vec(plan, PL_P), vec(plan, PL_P + 3), vec(plan, PL_P + 6)
    p4, p5, p6 = vec(plan, PL_P + 9), vec(plan, PL_P + 12), vec(plan, PL_P + 15)
    c, e = vec(plan, PL_C), vec(plan, PL_X)
    # Axes 3 and 4 may point against axis 2 (a URDF axis "0 -1 0"): joint 3 then turns by
    # -q3 about w. The planar angles below are about w; these signs map them to the joints.
    sign3 = 1.0 if dot(vec(plan, PL_W + 6), w) > 0.0 else -1.0
    sign4 = 1.0 if dot(vec(plan, PL_W + 9), w) > 0.0 else -1.0
    pw = point(T, vec(plan, PL_CM))
    a6 = apply(T, vec(plan, PL_W6M))
    tM = (plan[PL_M + 3], plan[PL_M + 7], plan[PL_M + 11])
    cr, sr = cos_sin(qr, nearest)
    flags = 0
    count = 0
    best = math.inf
    # q1: the planar chain 2-4 keeps w . x, so w . E_1^-1 p_w = w . c.
    A, B, C = rot_dot(w1, sub(pw, p1), w)
    n1, c1a, s1a, c1b, s1b = trig_solve_raw(A, B, dot(w, c) - dot(w, p1) - C, tol_len)
    if n1 == 0:
        return 0, 0, best
    A5, B5, C5 = rot_dot(w5, w6, w)
    u3, r3 = sub(p4, p3), sub(p3, p2)
    A3, B3, C3 = rot_dot(w, u3, r3)
    k3 = dot(u3, u3) + dot(r3, r3) + 2 * C3
    # The equation is in -q1: q1 = -atan2(s, c), of cosine c and sine -s.
    if nearest and n1 > 0 and turn_bound(c1b, -s1b, cr[0], sr[0]) < turn_bound(c1a, -s1a, cr[0], sr[0]):
        c1a, s1a, c1b, s1b = c1b, s1b, c1a, s1a  # the nearer shoulder first
    for i1 in range(1 if n1 < 0 else 2):
        if n1 < 0:
            t1, c1, s1 = reference_cs(qr[0])
            flags |= FLAG_SHOULDER
        elif i1 == 0:
            t1, c1, s1 = _NAN, c1a, -s1a
        else:
            t1, c1, s1 = _NAN, c1b, -s1b
        d1 = turn_bound(c1, s1, cr[0], sr[0]) if nearest else 0.0
        if d1 >= best:
            continue
        r1w = rotate_cs(w1, c1, s1, w)
        # q5: w . R_5 w6 = (R_1 w) . (R_g w6).
        n5, c5a, s5a, c5b, s5b = trig_solve_raw(A5, B5, dot(r1w, a6) - C5, DEGENERATE)
        if n5 == 0:
            continue
        u = apply_t(T, r1w)  # R_g^T R_1 w = R_M R_T^T R_1 w
        u = (plan[PL_M] * u[0] + plan[PL_M + 1] * u[1] + plan[PL_M + 2] * u[2],
             plan[PL_M + 4] * u[0] + plan[PL_M + 5] * u[1] + plan[PL_M + 6] * u[2],
             plan[PL_M + 8] * u[0] + plan[PL_M + 9] * u[1] + plan[PL_M + 10] * u[2])
        if nearest and n5 > 0 and turn_bound(c5b, s5b, cr[4], sr[4]) < turn_bound(c5a, s5a, cr[4], sr[4]):
            c5a, s5a, c5b, s5b = c5b, s5b, c5a, s5a  # the nearer wrist first
        for i5 in range(1 if n5 < 0 else 2):
            if n5 < 0:
                t5, c5, s5 = reference_cs(qr[4])
            elif i5 == 0:
                t5, c5, s5 = _NAN, c5a, s5a
            else:
                t5, c5, s5 = _NAN, c5b, s5b
            d5 = d1 + turn_bound(c5, s5, cr[4], sr[4]) if nearest else 0.0
            if d5 >= best:
                continue
            # q6: R_6 (R_g^T R_1 w) = R_5^T w.
            free, c6, s6, y6, x6 = subproblem1_raw(w6, u, rotate_cs(w5, c5, -s5, w), DEGENERATE)
            t6 = _NAN
            if free:
                t6, c6, s6 = reference_cs(qr[5])  # axis 6 parallel to axes 2-4: only q6 + (q2 + q3 + q4) is fixed
                flags |= FLAG_WRIST
            d6 = d5 + turn_bound(c6, s6, cr[5], sr[5]) if nearest else 0.0
            if d6 >= best:
                continue
            # G = E_1^-1 g E_6^-1 E_5^-1 = E_2 E_3 E_4, a planar motion: where it takes a
            # point on axis 4, and the angle it turns about w.
            z = add(p5, rotate_cs(w5, c5, -s5, sub(p4, p5)))
            z = add(p6, rotate_cs(w6, c6, -s6, sub(z, p6)))
            d = sub(z, tM)
            z = (plan[PL_M] * d[0] + plan[PL_M + 4] * d[1] + plan[PL_M + 8] * d[2],
                 plan[PL_M + 1] * d[0] + plan[PL_M + 5] * d[1] + plan[PL_M + 9] * d[2],
                 plan[PL_M + 2] * d[0] + plan[PL_M + 6] * d[1] + plan[PL_M + 10] * d[2])
            z = point(T, z)
            y = add(p1, rotate_cs(w1, c1, -s1, sub(z, p1)))
            ev = rotate_cs(w6, c6, -s6, rotate_cs(w5, c5, -s5, e))
            ev = (plan[PL_M] * ev[0] + plan[PL_M + 4] * ev[1] + plan[PL_M + 8] * ev[2],
                  plan[PL_M + 1] * ev[0] + plan[PL_M + 5] * ev[1] + plan[PL_M + 9] * ev[2],
                  plan[PL_M + 2] * ev[0] + plan[PL_M + 6] * ev[1] + plan[PL_M + 10] * ev[2])
            ev = rotate_cs(w1, c1, -s1, apply(T, ev))
            yp, xp = dot(w, cross(e, ev)), dot(e, ev)  # phi = atan2(yp, xp) = q2 + q3 + q4
            rp = math.sqrt(xp * xp + yp * yp)
            cp, sp = (xp / rp, yp / rp) if rp > 0.0 else (1.0, 0.0)
            # q3: |E_3 p4 - p2| = |y - p2| (the elbow), then q2 (subproblem 1), q4 the rest;
            # (c3, s3) and (c4, s4) are turns about w, sign3 q3 and sign4 q4.
            yd = sub(y, p2)
            n3, c3a, s3a, c3b, s3b = trig_solve_raw(2 * A3, 2 * B3, dot(yd, yd) - k3, DEGENERATE * scale * scale)
            for i3 in range(max(n3, 0)):
                c3, s3 = (c3a, s3a) if i3 == 0 else (c3b, s3b)
                z3 = add(r3, rotate_cs(w, c3, s3, u3))
                free, c2, s2, y2, x2 = subproblem1_raw(w, z3, yd, tol_len)
                t2 = _NAN
                if free:
                    t2, c2, s2 = reference_cs(qr[1])
                    flags |= FLAG_ELBOW
                if nearest:
                    c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
                    c4, s4 = cp * c23 + sp * s23, sp * c23 - cp * s23  # the turn phi - q2 - sign3 q3
                    bound = (d6 + turn_bound(c3, sign3 * s3, cr[2], sr[2]) + turn_bound(c2, s2, cr[1], sr[1])
                             + turn_bound(c4, sign4 * s4, cr[3], sr[3]))
                    if bound >= best:
                        continue
                q1 = -math.atan2(s1a if i1 == 0 else s1b, c1a if i1 == 0 else c1b) if t1 != t1 else t1
                q2, turn3 = angle(t2, y2, x2), math.atan2(s3, c3)
                count, best = emit(plan, qr, cand, count, best, nearest, q1, q2, sign3 * turn3,
                                   sign4 * (math.atan2(yp, xp) - q2 - turn3), angle(t5, s5, c5), angle(t6, y6, x6))
    return count, flags, best
