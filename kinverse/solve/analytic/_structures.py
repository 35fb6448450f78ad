"""Candidate solutions of the spherical-wrist structure (compiled); the UR family is in ``_parallel``.

Private (see ``_kernels``; the derivation is in ``docs/analytic.md``). Each finds up to 8
candidates (more only in degenerate cases) and the degenerate flags; the kernel checks them.
Each angle costs one arctangent: the subproblems return its cosine and sine too
(``trig_solve_cs``, ``subproblem1_cs``), which the next steps rotate with, so no sine or
cosine is evaluated but for a free joint's reference value and the general quartic's roots.

Both take ``nearest``: False records every candidate in ``cand`` (``_limits.emit``); True
keeps in ``cand[0]`` only the one whose representatives within the limits are nearest to
``qr``, and skips the rest of a branch whose first joints are already farther than the best
so far, or outside the limits. They return (count, flags, best squared distance).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.solve.analytic._algebra import (
    add,
    angle,
    apply,
    cross,
    dot,
    point,
    real_roots,
    rot_dot,
    rotate_cs,
    scaled,
    sub,
    subproblem1_raw,
    tmul,
    trig_roots,
    trig_solve,
    trig_solve_raw,
    turn_bound,
    vec,
)
from kinverse.solve.analytic._limits import emit, share
from kinverse.solve.analytic._plan import (
    CASE_GENERAL,
    CASE_INTERSECTING,
    CASE_PARALLEL,
    DEGENERATE,
    FLAG_ELBOW,
    FLAG_SHOULDER,
    FLAG_WRIST,
    INLINE,
    OPTIONS,
    PL_A,
    PL_A1,
    PL_C,
    PL_CASE,
    PL_CM,
    PL_E6,
    PL_E6M,
    PL_O2,
    PL_P,
    PL_PRISMATIC,
    PL_SCALE,
    PL_W,
    PL_W1Y,
    PL_W1Z,
    PL_W6M,
    PL_X,
    PL_Y,
)


# ---------------------------------------------------------------------- spherical wrist
@njit(**OPTIONS)
def arm_q3(plan, pd, prismatic3, out):
    """Joint-3 values putting the wrist centre at the right height and distance from axis 1."""
    case = plan[PL_CASE]
    scale = plan[PL_SCALE]
    w1, w2, w3 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 6)
    p3, c, o2, a1 = vec(plan, PL_P + 6), vec(plan, PL_C), vec(plan, PL_O2), vec(plan, PL_A1)
    a, w1y, w1z = plan[PL_A], plan[PL_W1Y], plan[PL_W1Z]
    e = sub(pd, a1)
    h, rho2 = dot(w1, e), dot(e, e)
    u, r = sub(c, p3), sub(p3, o2)  # revolute joint 3: centre about axis 3
    d = sub(c, o2)  # prismatic joint 3: centre slides along w3
    tol2 = DEGENERATE * scale * scale
    if case == CASE_INTERSECTING:
        # |y - o2|^2 = rho^2: the distance from the shoulder point.
        if prismatic3:
            dw = dot(d, w3)
            disc = dw * dw - (dot(d, d) - rho2)
            if disc < -tol2:
                return 0
            sq = math.sqrt(max(disc, 0.0))
            out[0], out[1] = -dw + sq, -dw - sq
            return 2
        A, B, C = rot_dot(w3, u, r)
        n, t1, t2 = trig_solve(2 * A, 2 * B, rho2 - dot(u, u) - dot(r, r) - 2 * C, tol2)
        out[0], out[1] = t1, t2
        return max(n, 0)
    if case == CASE_PARALLEL:
        # w2 . (y - o2) = h w1z: the height along the (parallel) axes 1 and 2.
        target = h * w1z
        if prismatic3:
            out[0] = (target - dot(w2, d)) / dot(w2, w3)
            return 1
        A, B, C = rot_dot(w3, u, w2)
        n, t1, t2 = trig_solve(A, B, target - C - dot(w2, r), DEGENERATE * scale)
        out[0], out[1] = t1, t2
        return max(n, 0)
    # General: w1y^2 (P + a^2 - rho^2)^2 + 4 a^2 (h - w1z H)^2 - 4 a^2 w1y^2 (P - H^2) = 0
    # with P = |y - o2|^2 and H = w2 . (y - o2): a quartic (Pieper 1968).
    if prismatic3:
        dw, dd, hw, hd = dot(d, w3), dot(d, d), dot(w2, w3), dot(w2, d)
        Pp = np.array([dd + a * a - rho2, 2 * dw, 1.0])  # P + a^2 - rho^2 in powers of q3
        Pq = np.array([dd, 2 * dw, 1.0])
        G = np.array([h - w1z * hd, -w1z * hw])
        Hq = np.array([hd, hw])
        poly = np.zeros(5)
        for i in range(3):
            for j in range(3):
                poly[i + j] += w1y * w1y * Pp[i] * Pp[j]
        for i in range(2):
            for j in range(2):
                poly[i + j] += 4 * a * a * (G[i] * G[j] + w1y * w1y * Hq[i] * Hq[j])
        for i in range(3):
            poly[i] -= 4 * a * a * w1y * w1y * Pq[i]
        return real_roots(poly, 4, out)
    A, B, C = rot_dot(w3, u, r)
    P = (dot(u, u) + dot(r, r) + 2 * C, 2 * A, 2 * B)
    A, B, C = rot_dot(w3, u, w2)
    H = (C + dot(w2, r), A, B)
    Pp = (P[0] + a * a - rho2, P[1], P[2])
    G = (h - w1z * H[0], -w1z * H[1], -w1z * H[2])
    f1, f2, f3 = tmul(Pp, Pp), tmul(G, G), tmul(H, H)
    k1, k2 = w1y * w1y, 4 * a * a
    f = (k1 * f1[0] + k2 * f2[0] - k2 * k1 * P[0] + k2 * k1 * f3[0],
         k1 * f1[1] + k2 * f2[1] - k2 * k1 * P[1] + k2 * k1 * f3[1],
         k1 * f1[2] + k2 * f2[2] - k2 * k1 * P[2] + k2 * k1 * f3[2],
         k1 * f1[3] + k2 * f2[3] + k2 * k1 * f3[3],
         k1 * f1[4] + k2 * f2[4] + k2 * k1 * f3[4])
    return trig_roots(f, out)


@njit(**INLINE)
def arm_q3_closed(plan, pd):
    """:func:`arm_q3` for a revolute joint 3 when axes 1 and 2 intersect or are parallel, as
    cosines and sines: (count, cos, sin, cos', sin'); each angle is atan2(sin, cos)."""
    scale = plan[PL_SCALE]
    w1, w2, w3 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 6)
    p3, c, o2, a1 = vec(plan, PL_P + 6), vec(plan, PL_C), vec(plan, PL_O2), vec(plan, PL_A1)
    e = sub(pd, a1)
    u, r = sub(c, p3), sub(p3, o2)
    if plan[PL_CASE] == CASE_INTERSECTING:
        A, B, C = rot_dot(w3, u, r)
        n, c1, s1, c2, s2 = trig_solve_raw(2 * A, 2 * B, dot(e, e) - dot(u, u) - dot(r, r) - 2 * C,
                                           DEGENERATE * scale * scale)
    else:
        A, B, C = rot_dot(w3, u, w2)
        n, c1, s1, c2, s2 = trig_solve_raw(A, B, dot(w1, e) * plan[PL_W1Z] - C - dot(w2, r), DEGENERATE * scale)
    return max(n, 0), c1, s1, c2, s2


@njit(**INLINE)
def reference_cs(value):
    return value, math.cos(value), math.sin(value)


@njit(**INLINE)
def _swap(da, ia, db, ib):
    return (db, ib, da, ia) if da > db else (da, ia, db, ib)


@njit(**INLINE)
def _order4(d0, d1, d2, d3):
    """Indices 0-3 sorted by the distances d (stable: a bubble sort of strict comparisons)."""
    i0, i1, i2, i3 = 0, 1, 2, 3
    d0, i0, d1, i1 = _swap(d0, i0, d1, i1)
    d1, i1, d2, i2 = _swap(d1, i1, d2, i2)
    d2, i2, d3, i3 = _swap(d2, i2, d3, i3)
    d0, i0, d1, i1 = _swap(d0, i0, d1, i1)
    d1, i1, d2, i2 = _swap(d1, i1, d2, i2)
    d0, i0, d1, i1 = _swap(d0, i0, d1, i1)
    return (i0, i1, i2, i3)


_NAN = math.nan
#: An arm branch (see :func:`_arm`): valid, then (angle, cos, sin, y, x) for joints 1, 2 and 3,
#: then the bound.
_NO_ARM = (0.0, _NAN, 1.0, 0.0, 0.0, 1.0, _NAN, 1.0, 0.0, 0.0, 1.0, _NAN, 1.0, 0.0, 0.0, 1.0, math.inf)


@njit(**INLINE)
def _arm(plan, qr, nearest, i3, branch, n3, roots, cosines, sines, pd, on_axis1, cr, sr):
    """Arm branch (i3, branch): ((valid, then (angle, cos, sin, y, x) for joints 1, 2, 3, then
    bound), flags). An angle is NaN when not taken yet: it is ``atan2(y, x)`` (the arctangents
    of the branches that are passed over are never taken). In nearest mode ``bound`` is a lower
    bound of the squared distance of joints 1-3 to qr (:func:`turn_bound`, from the cosines
    ``cr`` and sines ``sr`` of qr)."""
    if i3 >= n3:
        return _NO_ARM, 0
    scale = plan[PL_SCALE]
    tol_len = DEGENERATE * scale
    case = plan[PL_CASE]
    w1, w2, w3 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 6)
    p3, c, o2, a1 = vec(plan, PL_P + 6), vec(plan, PL_C), vec(plan, PL_O2), vec(plan, PL_A1)
    a, w1y, w1z = plan[PL_A], plan[PL_W1Y], plan[PL_W1Z]
    e = sub(pd, a1)
    h, rho2 = dot(w1, e), dot(e, e)
    q3, c3, s3 = roots[i3], cosines[i3], sines[i3]
    prismatic3 = plan[PL_PRISMATIC + 2] != 0.0
    y = add(c, scaled(w3, q3)) if prismatic3 else add(p3, rotate_cs(w3, c3, s3, sub(c, p3)))
    yv = sub(y, o2)
    Yr, Yi, H = dot(yv, vec(plan, PL_X)), dot(yv, vec(plan, PL_Y)), dot(yv, w2)
    Ysq = Yr * Yr + Yi * Yi
    sign = 1.0 if branch == 0 else -1.0
    if case == CASE_GENERAL:
        Zr = (dot(yv, yv) + a * a - rho2) / (2 * a)
        Zi = (h - w1z * H) / w1y
    elif case == CASE_INTERSECTING:
        Zi = (h - w1z * H) / w1y
        z2 = Ysq - Zi * Zi
        if z2 < -DEGENERATE * scale * scale:
            return _NO_ARM, 0
        Zr = math.sqrt(max(z2, 0.0)) * sign
    else:
        Zr = (dot(yv, yv) + a * a - rho2) / (2 * a)
        z2 = Ysq - Zr * Zr
        if z2 < -DEGENERATE * scale * scale:
            return _NO_ARM, 0
        Zi = math.sqrt(max(z2, 0.0)) * sign
    flags = 0
    # q2 = arg(Z) - arg(Y): the cosine and sine of Z conj(Y) / (|Z| |Y|).
    norm = math.sqrt((Zr * Zr + Zi * Zi) * Ysq)
    if Ysq <= tol_len * tol_len:
        q2, c2, s2 = reference_cs(qr[1])  # the centre is on axis 2: any q2
        flags |= FLAG_ELBOW
    elif norm == 0.0:
        q2, c2, s2 = reference_cs(-math.atan2(Yi, Yr))
    else:
        q2, c2, s2 = _NAN, (Zr * Yr + Zi * Yi) / norm, (Zi * Yr - Zr * Yi) / norm
    x = add(o2, rotate_cs(w2, c2, s2, yv))
    free, c1, s1, y1, x1 = subproblem1_raw(w1, sub(x, a1), e, tol_len)
    q1 = _NAN
    if free or on_axis1:
        q1, c1, s1 = reference_cs(qr[0])  # the centre is on axis 1: any q1
        flags |= FLAG_SHOULDER
    bound = 0.0
    if nearest:
        bound = turn_bound(c1, s1, cr[0], sr[0]) + turn_bound(c2, s2, cr[1], sr[1])
        bound += (q3 - qr[2]) ** 2 if prismatic3 else turn_bound(c3, s3, cr[2], sr[2])
    return (1.0, q1, c1, s1, y1, x1, q2, c2, s2, s2, c2, q3, c3, s3, s3, c3, bound), flags


@njit(**INLINE)
def cos_sin(qr, nearest):
    """The cosines and sines of qr (6,), in nearest mode (else zeros)."""
    if not nearest:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return ((math.cos(qr[0]), math.cos(qr[1]), math.cos(qr[2]), math.cos(qr[3]), math.cos(qr[4]), math.cos(qr[5])),
            (math.sin(qr[0]), math.sin(qr[1]), math.sin(qr[2]), math.sin(qr[3]), math.sin(qr[4]), math.sin(qr[5])))


@njit(**OPTIONS)
def spherical_wrist(plan, T, qr, cand, nearest):
    """Candidates for a spherical wrist: arm (q1, q2, q3) from the wrist centre, then the wrist.

    The (up to) four arm branches come first; in nearest mode in the order of a lower bound of
    their distance, so that the others (their wrists, their arctangents) are mostly skipped.
    """
    scale = plan[PL_SCALE]
    prismatic3 = plan[PL_PRISMATIC + 2] != 0.0
    w1, w3 = vec(plan, PL_W), vec(plan, PL_W + 6)
    w2, w4, w5, w6 = vec(plan, PL_W + 3), vec(plan, PL_W + 9), vec(plan, PL_W + 12), vec(plan, PL_W + 15)
    case = plan[PL_CASE]
    pd = point(T, vec(plan, PL_CM))
    cr, sr = cos_sin(qr, nearest)
    if prismatic3 or case == CASE_GENERAL:
        found = np.empty(4)
        n3 = arm_q3(plan, pd, prismatic3, found)
        for i in range(n3, 4):
            found[i] = 0.0
        roots = (found[0], found[1], found[2], found[3])
        cosines = (math.cos(found[0]), math.cos(found[1]), math.cos(found[2]), math.cos(found[3]))
        sines = (math.sin(found[0]), math.sin(found[1]), math.sin(found[2]), math.sin(found[3]))
    else:
        n3, c1, s1, c2, s2 = arm_q3_closed(plan, pd)
        roots, cosines, sines = (_NAN, _NAN, 0.0, 0.0), (c1, c2, 1.0, 1.0), (s1, s2, 0.0, 0.0)
    # The target itself says whether it is degenerate (the roots found from it would only
    # be within sqrt(eps) of the exact tangency): the centre on axis 1.
    e = sub(pd, vec(plan, PL_A1))
    radial = sub(e, scaled(w1, dot(w1, e)))
    on_axis1 = math.sqrt(dot(radial, radial)) <= DEGENERATE * scale
    # Branch k is (root k, elbow 0) of the general quartic, else (root k // 2, elbow k % 2):
    # four inlined copies of _arm (eight, one per case, made this kernel take a minute to
    # compile; called rather than inlined, it cost the PUMA's solve 7 %).
    general = case == CASE_GENERAL
    arm0, f0 = _arm(plan, qr, nearest, 0, 0, n3, roots, cosines, sines, pd, on_axis1, cr, sr)
    arm1, f1 = _arm(plan, qr, nearest, 1 if general else 0, 0 if general else 1, n3, roots, cosines, sines, pd,
                    on_axis1, cr, sr)
    arm2, f2 = _arm(plan, qr, nearest, 2 if general else 1, 0, n3, roots, cosines, sines, pd, on_axis1, cr, sr)
    arm3, f3 = _arm(plan, qr, nearest, 3 if general else 1, 0 if general else 1, n3, roots, cosines, sines, pd,
                    on_axis1, cr, sr)
    arms = (arm0, arm1, arm2, arm3)
    flags = f0 | f1 | f2 | f3
    order = _order4(arm0[16], arm1[16], arm2[16], arm3[16]) if nearest else (0, 1, 2, 3)
    # The tool's axis 6 and its normal E6, in the world, as R_T R_M^T applied to them.
    a6 = apply(T, vec(plan, PL_W6M))
    b6 = apply(T, vec(plan, PL_E6M))
    e6 = vec(plan, PL_E6)
    A5, B5, C5 = rot_dot(w5, w6, w4)
    r5 = math.sqrt(A5 * A5 + B5 * B5)
    count = 0
    best = math.inf
    for k in range(4):
        arm = arms[order[k]]
        if arm[0] == 0.0 or (nearest and arm[16] >= best):
            continue  # no such branch, or no nearer than the best
        c1, s1, c2, s2, c3, s3 = arm[2], arm[3], arm[7], arm[8], arm[12], arm[13]
        q1, q2, q3 = angle(arm[1], arm[4], arm[5]), angle(arm[6], arm[9], arm[10]), angle(arm[11], arm[14], arm[15])
        d3 = 0.0
        if nearest:
            d3 = share(plan, qr, 0, q1) + share(plan, qr, 1, q2) + share(plan, qr, 2, q3)
            if d3 >= best:
                continue  # no nearer than the best, or outside the limits
        # The wrist rotation R_w = (R_1 R_2 R_3)^T R_g applied to axis 6 and to E6.
        v = rotate_cs(w2, c2, -s2, rotate_cs(w1, c1, -s1, a6))
        ev = rotate_cs(w2, c2, -s2, rotate_cs(w1, c1, -s1, b6))
        if not prismatic3:
            v = rotate_cs(w3, c3, -s3, v)
            ev = rotate_cs(w3, c3, -s3, ev)
        n5, c5a, s5a, c5b, s5b = trig_solve_raw(A5, B5, dot(w4, v) - C5, DEGENERATE)
        if n5 == 0:
            continue
        t5a, t5b = _NAN, _NAN
        vw = cross(w4, v)
        aligned = math.sqrt(dot(vw, vw)) <= DEGENERATE  # the target's axis 6 along axis 4
        if aligned and n5 > 0:
            # The two q5 roots merge at the extremum of A5 cos + B5 sin.
            sign = 1.0 if dot(w4, v) - C5 > 0.0 else -1.0
            c5a, s5a = sign * A5 / r5, sign * B5 / r5
        if n5 < 0:
            t5a, c5a, s5a = reference_cs(qr[4])
        elif nearest and not aligned and turn_bound(c5b, s5b, cr[4], sr[4]) < turn_bound(c5a, s5a, cr[4], sr[4]):
            t5a, c5a, s5a, t5b, c5b, s5b = t5b, c5b, s5b, t5a, c5a, s5a
        for i5 in range(1 if n5 < 0 or aligned else 2):
            t5, c5, s5 = (t5a, c5a, s5a) if i5 == 0 else (t5b, c5b, s5b)
            d5 = d3 + turn_bound(c5, s5, cr[4], sr[4]) if nearest else 0.0
            if nearest and d5 >= best:
                continue
            v5 = rotate_cs(w5, c5, s5, w6)
            free, c4, s4, y4, x4 = subproblem1_raw(w4, v5, v, DEGENERATE)
            t4 = _NAN
            if free or aligned:
                t4, c4, s4 = reference_cs(qr[3])  # axes 4 and 6 aligned: only q4 +- q6 is fixed
                flags |= FLAG_WRIST
            ep = rotate_cs(w5, c5, -s5, rotate_cs(w4, c4, -s4, ev))
            y6, x6 = dot(w6, cross(e6, ep)), dot(e6, ep)
            if nearest:
                r6 = math.sqrt(x6 * x6 + y6 * y6)
                c6, s6 = (x6 / r6, y6 / r6) if r6 > 0.0 else (1.0, 0.0)
                if d5 + turn_bound(c4, s4, cr[3], sr[3]) + turn_bound(c6, s6, cr[5], sr[5]) >= best:
                    continue
            q4, q5, q6 = angle(t4, y4, x4), angle(t5, s5, c5), math.atan2(y6, x6)
            count, best = emit(plan, qr, cand, count, best, nearest, q1, q2, q3, q4, q5, q6)
    return count, flags, best
