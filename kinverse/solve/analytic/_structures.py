"""Candidate solutions of the two structures: spherical wrist and three parallel axes (compiled).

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
    apply,
    apply_t,
    cross,
    dot,
    point,
    real_roots,
    rot_dot,
    rotate_cs,
    scaled,
    sub,
    subproblem1,
    subproblem1_cs,
    tmul,
    trig_roots,
    trig_solve,
    trig_solve_cs,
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
    PL_M,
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
    """:func:`arm_q3` for a revolute joint 3 when axes 1 and 2 intersect or are parallel:
    (count, q3, cos, sin, q3', cos', sin') without sine or cosine."""
    scale = plan[PL_SCALE]
    w1, w2, w3 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 6)
    p3, c, o2, a1 = vec(plan, PL_P + 6), vec(plan, PL_C), vec(plan, PL_O2), vec(plan, PL_A1)
    e = sub(pd, a1)
    u, r = sub(c, p3), sub(p3, o2)
    if plan[PL_CASE] == CASE_INTERSECTING:
        A, B, C = rot_dot(w3, u, r)
        n, t1, c1, s1, t2, c2, s2 = trig_solve_cs(2 * A, 2 * B, dot(e, e) - dot(u, u) - dot(r, r) - 2 * C,
                                                  DEGENERATE * scale * scale)
    else:
        A, B, C = rot_dot(w3, u, w2)
        n, t1, c1, s1, t2, c2, s2 = trig_solve_cs(A, B, dot(w1, e) * plan[PL_W1Z] - C - dot(w2, r),
                                                  DEGENERATE * scale)
    return max(n, 0), t1, c1, s1, t2, c2, s2


@njit(**INLINE)
def _reference_cs(value):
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


_NO_ARM = (0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, math.inf)


@njit(**INLINE)
def _arm(plan, qr, nearest, i3, branch, n3, roots, cosines, sines, pd, on_axis1):
    """Arm branch (i3, branch): ((valid, q1, c1, s1, q2, c2, s2, q3, c3, s3, d), flags) with d the
    squared distance of joints 1-3 to qr within the limits (nearest mode; inf outside them)."""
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
        q2, c2, s2 = _reference_cs(qr[1])  # the centre is on axis 2: any q2
        flags |= FLAG_ELBOW
    elif norm == 0.0:
        q2, c2, s2 = _reference_cs(-math.atan2(Yi, Yr))
    else:
        c2, s2 = (Zr * Yr + Zi * Yi) / norm, (Zi * Yr - Zr * Yi) / norm
        q2 = math.atan2(s2, c2)
    x = add(o2, rotate_cs(w2, c2, s2, yv))
    free, q1, c1, s1 = subproblem1_cs(w1, sub(x, a1), e, tol_len)
    if free or on_axis1:
        q1, c1, s1 = _reference_cs(qr[0])  # the centre is on axis 1: any q1
        flags |= FLAG_SHOULDER
    d = share(plan, qr, 0, q1) + share(plan, qr, 1, q2) + share(plan, qr, 2, q3) if nearest else 0.0
    return (1.0, q1, c1, s1, q2, c2, s2, q3, c3, s3, d), flags


@njit(**OPTIONS)
def spherical_wrist(plan, T, qr, cand, nearest):
    """Candidates for a spherical wrist: arm (q1, q2, q3) from the wrist centre, then the wrist.

    The (up to) four arm branches come first; nearest first in nearest mode, so that the
    wrists of the others are mostly skipped.
    """
    scale = plan[PL_SCALE]
    prismatic3 = plan[PL_PRISMATIC + 2] != 0.0
    w1, w3 = vec(plan, PL_W), vec(plan, PL_W + 6)
    w2, w4, w5, w6 = vec(plan, PL_W + 3), vec(plan, PL_W + 9), vec(plan, PL_W + 12), vec(plan, PL_W + 15)
    case = plan[PL_CASE]
    pd = point(T, vec(plan, PL_CM))
    if prismatic3 or case == CASE_GENERAL:
        found = np.empty(4)
        n3 = arm_q3(plan, pd, prismatic3, found)
        for i in range(n3, 4):
            found[i] = 0.0
        roots = (found[0], found[1], found[2], found[3])
        cosines = (math.cos(found[0]), math.cos(found[1]), math.cos(found[2]), math.cos(found[3]))
        sines = (math.sin(found[0]), math.sin(found[1]), math.sin(found[2]), math.sin(found[3]))
    else:
        n3, t1, c1, s1, t2, c2, s2 = arm_q3_closed(plan, pd)
        roots, cosines, sines = (t1, t2, 0.0, 0.0), (c1, c2, 1.0, 1.0), (s1, s2, 0.0, 0.0)
    # The target itself says whether it is degenerate (the roots found from it would only
    # be within sqrt(eps) of the exact tangency): the centre on axis 1.
    e = sub(pd, vec(plan, PL_A1))
    radial = sub(e, scaled(w1, dot(w1, e)))
    on_axis1 = math.sqrt(dot(radial, radial)) <= DEGENERATE * scale
    if case == CASE_GENERAL:  # one branch per root of the quartic
        arm0, f0 = _arm(plan, qr, nearest, 0, 0, n3, roots, cosines, sines, pd, on_axis1)
        arm1, f1 = _arm(plan, qr, nearest, 1, 0, n3, roots, cosines, sines, pd, on_axis1)
        arm2, f2 = _arm(plan, qr, nearest, 2, 0, n3, roots, cosines, sines, pd, on_axis1)
        arm3, f3 = _arm(plan, qr, nearest, 3, 0, n3, roots, cosines, sines, pd, on_axis1)
    else:  # two branches (elbow) per root of joint 3
        arm0, f0 = _arm(plan, qr, nearest, 0, 0, n3, roots, cosines, sines, pd, on_axis1)
        arm1, f1 = _arm(plan, qr, nearest, 0, 1, n3, roots, cosines, sines, pd, on_axis1)
        arm2, f2 = _arm(plan, qr, nearest, 1, 0, n3, roots, cosines, sines, pd, on_axis1)
        arm3, f3 = _arm(plan, qr, nearest, 1, 1, n3, roots, cosines, sines, pd, on_axis1)
    arms = (arm0, arm1, arm2, arm3)
    flags = f0 | f1 | f2 | f3
    order = _order4(arm0[10], arm1[10], arm2[10], arm3[10]) if nearest else (0, 1, 2, 3)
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
        if arm[0] == 0.0 or (nearest and arm[10] >= best):
            continue  # no such branch, or no nearer than the best (or outside the limits)
        q1, c1, s1, q2, c2, s2, q3, c3, s3 = arm[1], arm[2], arm[3], arm[4], arm[5], arm[6], arm[7], arm[8], arm[9]
        # The wrist rotation R_w = (R_1 R_2 R_3)^T R_g applied to axis 6 and to E6.
        v = rotate_cs(w2, c2, -s2, rotate_cs(w1, c1, -s1, a6))
        ev = rotate_cs(w2, c2, -s2, rotate_cs(w1, c1, -s1, b6))
        if not prismatic3:
            v = rotate_cs(w3, c3, -s3, v)
            ev = rotate_cs(w3, c3, -s3, ev)
        n5, t5a, c5a, s5a, t5b, c5b, s5b = trig_solve_cs(A5, B5, dot(w4, v) - C5, DEGENERATE)
        if n5 == 0:
            continue
        vw = cross(w4, v)
        aligned = math.sqrt(dot(vw, vw)) <= DEGENERATE  # the target's axis 6 along axis 4
        if aligned and n5 > 0:
            # The two q5 roots merge at the extremum of A5 cos + B5 sin.
            sign = 1.0 if dot(w4, v) - C5 > 0.0 else -1.0
            c5a, s5a = sign * A5 / r5, sign * B5 / r5
            t5a = math.atan2(s5a, c5a)
        if n5 < 0:
            t5a, c5a, s5a = _reference_cs(qr[4])
        elif nearest and not aligned and share(plan, qr, 4, t5b) < share(plan, qr, 4, t5a):
            t5a, c5a, s5a, t5b, c5b, s5b = t5b, c5b, s5b, t5a, c5a, s5a
        for i5 in range(1 if n5 < 0 or aligned else 2):
            q5, c5, s5 = (t5a, c5a, s5a) if i5 == 0 else (t5b, c5b, s5b)
            if nearest and arm[10] + share(plan, qr, 4, q5) >= best:
                continue
            v5 = rotate_cs(w5, c5, s5, w6)
            free, q4, c4, s4 = subproblem1_cs(w4, v5, v, DEGENERATE)
            if free or aligned:
                q4, c4, s4 = _reference_cs(qr[3])  # axes 4 and 6 aligned: only q4 +- q6 is fixed
                flags |= FLAG_WRIST
            ep = rotate_cs(w5, c5, -s5, rotate_cs(w4, c4, -s4, ev))
            q6 = math.atan2(dot(w6, cross(e6, ep)), dot(e6, ep))
            count, best = emit(plan, qr, cand, count, best, nearest, q1, q2, q3, q4, q5, q6)
    return count, flags, best


# ---------------------------------------------------------------------- three parallel axes
@njit(**OPTIONS)
def parallel_axes(plan, T, qr, cand, nearest):
    """Candidates for axes 2-4 parallel and axes 5, 6 meeting: q1, q5, q6, then the planar 2R."""
    scale = plan[PL_SCALE]
    tol_len = DEGENERATE * scale
    w1, w, w5, w6 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 12), vec(plan, PL_W + 15)
    p1, p2, p3 = vec(plan, PL_P), vec(plan, PL_P + 3), vec(plan, PL_P + 6)
    p4, p5, p6 = vec(plan, PL_P + 9), vec(plan, PL_P + 12), vec(plan, PL_P + 15)
    c, e = vec(plan, PL_C), vec(plan, PL_X)
    pw = point(T, vec(plan, PL_CM))
    a6 = apply(T, vec(plan, PL_W6M))
    tM = (plan[PL_M + 3], plan[PL_M + 7], plan[PL_M + 11])
    flags = 0
    count = 0
    best = math.inf
    # q1: the planar chain 2-4 keeps w . x, so w . E_1^-1 p_w = w . c.
    A, B, C = rot_dot(w1, sub(pw, p1), w)
    n1, t1a, c1a, s1a, t1b, c1b, s1b = trig_solve_cs(A, B, dot(w, c) - dot(w, p1) - C, tol_len)
    if n1 == 0:
        return 0, 0, best
    A5, B5, C5 = rot_dot(w5, w6, w)
    u3, r3 = sub(p4, p3), sub(p3, p2)
    A3, B3, C3 = rot_dot(w, u3, r3)
    k3 = dot(u3, u3) + dot(r3, r3) + 2 * C3
    if nearest and n1 > 0 and share(plan, qr, 0, -t1b) < share(plan, qr, 0, -t1a):
        t1a, c1a, s1a, t1b, c1b, s1b = t1b, c1b, s1b, t1a, c1a, s1a  # the nearer shoulder first
    for i1 in range(1 if n1 < 0 else 2):
        if n1 < 0:
            q1, c1, s1 = _reference_cs(qr[0])
            flags |= FLAG_SHOULDER
        elif i1 == 0:
            q1, c1, s1 = -t1a, c1a, -s1a  # the equation is in -q1
        else:
            q1, c1, s1 = -t1b, c1b, -s1b
        d1 = share(plan, qr, 0, q1) if nearest else 0.0
        if d1 >= best:
            continue
        r1w = rotate_cs(w1, c1, s1, w)
        # q5: w . R_5 w6 = (R_1 w) . (R_g w6).
        n5, t5a, c5a, s5a, t5b, c5b, s5b = trig_solve_cs(A5, B5, dot(r1w, a6) - C5, DEGENERATE)
        if n5 == 0:
            continue
        u = apply_t(T, r1w)  # R_g^T R_1 w = R_M R_T^T R_1 w
        u = (plan[PL_M] * u[0] + plan[PL_M + 1] * u[1] + plan[PL_M + 2] * u[2],
             plan[PL_M + 4] * u[0] + plan[PL_M + 5] * u[1] + plan[PL_M + 6] * u[2],
             plan[PL_M + 8] * u[0] + plan[PL_M + 9] * u[1] + plan[PL_M + 10] * u[2])
        if nearest and n5 > 0 and share(plan, qr, 4, t5b) < share(plan, qr, 4, t5a):
            t5a, c5a, s5a, t5b, c5b, s5b = t5b, c5b, s5b, t5a, c5a, s5a  # the nearer wrist first
        for i5 in range(1 if n5 < 0 else 2):
            if n5 < 0:
                q5, c5, s5 = _reference_cs(qr[4])
            elif i5 == 0:
                q5, c5, s5 = t5a, c5a, s5a
            else:
                q5, c5, s5 = t5b, c5b, s5b
            d5 = d1 + share(plan, qr, 4, q5) if nearest else 0.0
            if d5 >= best:
                continue
            # q6: R_6 (R_g^T R_1 w) = R_5^T w.
            free, q6, c6, s6 = subproblem1_cs(w6, u, rotate_cs(w5, c5, -s5, w), DEGENERATE)
            if free:
                q6, c6, s6 = _reference_cs(qr[5])  # axis 6 parallel to axes 2-4: only q6 + (q2 + q3 + q4) is fixed
                flags |= FLAG_WRIST
            if nearest and d5 + share(plan, qr, 5, q6) >= best:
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
            phi = math.atan2(dot(w, cross(e, ev)), dot(e, ev))
            # q3: |E_3 p4 - p2| = |y - p2| (the elbow), then q2 (subproblem 1), q4 the rest.
            yd = sub(y, p2)
            n3, t3a, c3a, s3a, t3b, c3b, s3b = trig_solve_cs(2 * A3, 2 * B3, dot(yd, yd) - k3,
                                                             DEGENERATE * scale * scale)
            for i3 in range(max(n3, 0)):
                q3, c3, s3 = (t3a, c3a, s3a) if i3 == 0 else (t3b, c3b, s3b)
                z3 = add(r3, rotate_cs(w, c3, s3, u3))
                free, q2 = subproblem1(w, z3, yd, tol_len)
                if free:
                    q2 = qr[1]
                    flags |= FLAG_ELBOW
                count, best = emit(plan, qr, cand, count, best, nearest, q1, q2, q3, phi - q2 - q3, q5, q6)
    return count, flags, best
