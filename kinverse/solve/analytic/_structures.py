"""Candidate solutions of the two structures: spherical wrist and three parallel axes (compiled).

Private (see ``_kernels``; the derivation is in ``docs/analytic.md``). Each returns up to 8
candidates (more only in degenerate cases) and the degenerate flags; the kernel checks them.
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
    rotate,
    rotate_cs,
    scaled,
    sub,
    subproblem1,
    tmul,
    trig_roots,
    trig_solve,
    vec,
)
from kinverse.solve.analytic._plan import (
    CASE_GENERAL,
    CASE_INTERSECTING,
    CASE_PARALLEL,
    DEGENERATE,
    FLAG_ELBOW,
    FLAG_SHOULDER,
    FLAG_WRIST,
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


@njit(**OPTIONS)
def spherical_wrist(plan, T, qr, cand):
    """Candidates for a spherical wrist: arm (q1, q2, q3) from the wrist centre, then the wrist."""
    scale = plan[PL_SCALE]
    prismatic3 = plan[PL_PRISMATIC + 2] != 0.0
    w1, w2, w3 = vec(plan, PL_W), vec(plan, PL_W + 3), vec(plan, PL_W + 6)
    w4, w5, w6 = vec(plan, PL_W + 9), vec(plan, PL_W + 12), vec(plan, PL_W + 15)
    p3, c, o2, a1 = vec(plan, PL_P + 6), vec(plan, PL_C), vec(plan, PL_O2), vec(plan, PL_A1)
    x_hat, y_hat = vec(plan, PL_X), vec(plan, PL_Y)
    a, w1y, w1z = plan[PL_A], plan[PL_W1Y], plan[PL_W1Z]
    case = plan[PL_CASE]
    pd = point(T, vec(plan, PL_CM))
    e = sub(pd, a1)
    h, rho2 = dot(w1, e), dot(e, e)
    q3s = np.empty(4)
    n3 = arm_q3(plan, pd, prismatic3, q3s)
    # The tool's axis 6 and its normal E6, in the world, as R_T R_M^T applied to them.
    a6 = apply(T, vec(plan, PL_W6M))
    b6 = apply(T, vec(plan, PL_E6M))
    e6 = vec(plan, PL_E6)
    A5, B5, C5 = rot_dot(w5, w6, w4)
    tol_len = DEGENERATE * scale
    # The target itself says whether it is degenerate (the roots found from it would only
    # be within sqrt(eps) of the exact tangency): the centre on axis 1.
    radial = sub(e, scaled(w1, h))
    on_axis1 = math.sqrt(dot(radial, radial)) <= tol_len
    flags = 0
    count = 0
    for i3 in range(n3):
        q3 = q3s[i3]
        c3, s3 = math.cos(q3), math.sin(q3)
        y = add(c, scaled(w3, q3)) if prismatic3 else add(p3, rotate_cs(w3, c3, s3, sub(c, p3)))
        yv = sub(y, o2)
        Yr, Yi, H = dot(yv, x_hat), dot(yv, y_hat), dot(yv, w2)
        Ysq = Yr * Yr + Yi * Yi
        for branch in range(2):
            if case == CASE_GENERAL:
                if branch == 1:
                    break
                Zr = (dot(yv, yv) + a * a - rho2) / (2 * a)
                Zi = (h - w1z * H) / w1y
            elif case == CASE_INTERSECTING:
                Zi = (h - w1z * H) / w1y
                z2 = Ysq - Zi * Zi
                if z2 < -DEGENERATE * scale * scale:
                    break
                Zr = math.sqrt(max(z2, 0.0)) * (1.0 if branch == 0 else -1.0)
            else:
                Zr = (dot(yv, yv) + a * a - rho2) / (2 * a)
                z2 = Ysq - Zr * Zr
                if z2 < -DEGENERATE * scale * scale:
                    break
                Zi = math.sqrt(max(z2, 0.0)) * (1.0 if branch == 0 else -1.0)
            if Ysq <= tol_len * tol_len:
                q2 = qr[1]  # the centre is on axis 2: any q2
                flags |= FLAG_ELBOW
            else:
                q2 = math.atan2(Zi, Zr) - math.atan2(Yi, Yr)
            c2, s2 = math.cos(q2), math.sin(q2)
            x = add(o2, rotate_cs(w2, c2, s2, yv))
            free, q1 = subproblem1(w1, sub(x, a1), e, tol_len)
            if free or on_axis1:
                q1 = qr[0]  # the centre is on axis 1: any q1
                flags |= FLAG_SHOULDER
            # The wrist rotation R_w = (R_1 R_2 R_3)^T R_g applied to axis 6 and to E6.
            c1, s1 = math.cos(q1), math.sin(q1)
            v = rotate_cs(w2, c2, -s2, rotate_cs(w1, c1, -s1, a6))
            ev = rotate_cs(w2, c2, -s2, rotate_cs(w1, c1, -s1, b6))
            if not prismatic3:
                v = rotate_cs(w3, c3, -s3, v)
                ev = rotate_cs(w3, c3, -s3, ev)
            n5, t1, t2 = trig_solve(A5, B5, dot(w4, v) - C5, DEGENERATE)
            if n5 == 0:
                continue
            vw = cross(w4, v)
            aligned = math.sqrt(dot(vw, vw)) <= DEGENERATE  # the target's axis 6 along axis 4
            if aligned:
                # The two q5 roots merge at the extremum of A5 cos + B5 sin.
                t1 = math.atan2(B5, A5) + (0.0 if dot(w4, v) - C5 > 0.0 else math.pi)
            for i5 in range(1 if n5 < 0 or aligned else 2):
                q5 = qr[4] if n5 < 0 else (t1 if i5 == 0 else t2)
                c5, s5 = math.cos(q5), math.sin(q5)
                v5 = rotate_cs(w5, c5, s5, w6)
                free, q4 = subproblem1(w4, v5, v, DEGENERATE)
                if free or aligned:
                    q4 = qr[3]  # axes 4 and 6 aligned: only q4 +- q6 is fixed
                    flags |= FLAG_WRIST
                ep = rotate_cs(w5, c5, -s5, rotate(w4, -q4, ev))
                q6 = math.atan2(dot(w6, cross(e6, ep)), dot(e6, ep))
                if count < cand.shape[0]:
                    cand[count, 0], cand[count, 1], cand[count, 2] = q1, q2, q3
                    cand[count, 3], cand[count, 4], cand[count, 5] = q4, q5, q6
                    count += 1
    return count, flags


# ---------------------------------------------------------------------- three parallel axes
@njit(**OPTIONS)
def parallel_axes(plan, T, qr, cand):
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
    # q1: the planar chain 2-4 keeps w . x, so w . E_1^-1 p_w = w . c.
    A, B, C = rot_dot(w1, sub(pw, p1), w)
    n1, t1, t2 = trig_solve(A, B, dot(w, c) - dot(w, p1) - C, tol_len)
    if n1 == 0:
        return 0, 0
    A5, B5, C5 = rot_dot(w5, w6, w)
    u3, r3 = sub(p4, p3), sub(p3, p2)
    for i1 in range(1 if n1 < 0 else 2):
        if n1 < 0:
            q1 = qr[0]
            flags |= FLAG_SHOULDER
        else:
            q1 = -(t1 if i1 == 0 else t2)  # the equation is in -q1
        c1, s1 = math.cos(q1), math.sin(q1)
        r1w = rotate_cs(w1, c1, s1, w)
        # q5: w . R_5 w6 = (R_1 w) . (R_g w6).
        n5, r5a, r5b = trig_solve(A5, B5, dot(r1w, a6) - C5, DEGENERATE)
        if n5 == 0:
            continue
        u = apply_t(T, r1w)  # R_g^T R_1 w = R_M R_T^T R_1 w
        u = (plan[PL_M] * u[0] + plan[PL_M + 1] * u[1] + plan[PL_M + 2] * u[2],
             plan[PL_M + 4] * u[0] + plan[PL_M + 5] * u[1] + plan[PL_M + 6] * u[2],
             plan[PL_M + 8] * u[0] + plan[PL_M + 9] * u[1] + plan[PL_M + 10] * u[2])
        for i5 in range(1 if n5 < 0 else 2):
            q5 = qr[4] if n5 < 0 else (r5a if i5 == 0 else r5b)
            # q6: R_6 (R_g^T R_1 w) = R_5^T w.
            c5, s5 = math.cos(q5), math.sin(q5)
            free, q6 = subproblem1(w6, u, rotate_cs(w5, c5, -s5, w), DEGENERATE)
            if free:
                q6 = qr[5]  # axis 6 parallel to axes 2-4: only q6 + (q2 + q3 + q4) is fixed
                flags |= FLAG_WRIST
            # G = E_1^-1 g E_6^-1 E_5^-1 = E_2 E_3 E_4, a planar motion: where it takes a
            # point on axis 4, and the angle it turns about w.
            c6, s6 = math.cos(q6), math.sin(q6)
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
            A, B, C = rot_dot(w, u3, r3)
            n3, s3a, s3b = trig_solve(2 * A, 2 * B, dot(yd, yd) - dot(u3, u3) - dot(r3, r3) - 2 * C,
                                 DEGENERATE * scale * scale)
            for i3 in range(max(n3, 0)):
                q3 = s3a if i3 == 0 else s3b
                z3 = add(r3, rotate(w, q3, u3))
                free, q2 = subproblem1(w, z3, yd, tol_len)
                if free:
                    q2 = qr[1]
                    flags |= FLAG_ELBOW
                q4 = phi - q2 - q3
                if count < cand.shape[0]:
                    cand[count, 0], cand[count, 1], cand[count, 2] = q1, q2, q3
                    cand[count, 3], cand[count, 4], cand[count, 5] = q4, q5, q6
                    count += 1
    return count, flags
