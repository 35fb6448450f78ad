"""Compiled kernels of the closed-form inverse kinematics.

Private: the public entry points are in :mod:`kinverse.analytic`; the derivation is in
``docs/analytic.md``. Everything works on the joint lines at q = 0 in the world frame
(``T(q) = E_1(q_1) ... E_6(q_6) M``, see ``_geometry``), packed with the joint limits
into one float array ``plan`` whose slots are the ``PL_*`` indices below (one array
argument instead of a dozen: each costs numba's dispatcher about 0.1 us).

One kernel, :func:`run`, serves every entry point so each helper is compiled once
(numba links a call to a compiled function to whichever copy loaded first; one caller
means one copy, and results that do not depend on what ran before). For each target it

1. checks that the target is a rigid transform (else ``STATUS_BAD_TARGET``);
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
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
_INLINE = {"inline": "always", **_OPTIONS}

# ---------------------------------------------------------------------- plan layout
PL_KIND = 0  # KIND_*
PL_CASE = 1  # spherical wrist: CASE_* (how axes 1 and 2 lie)
PL_SCALE = 2  # a length of the arm [m]: the unit of distance tolerances
PL_A = 3  # distance between axes 1 and 2 [m]
PL_W1Y = 4  # axis 1 in the frame (x, y, w2) at axis 2: (0, w1y, w1z)
PL_W1Z = 5
PL_W = 6  # (6, 3) unit axes at q = 0
PL_P = 24  # (6, 3) a point on each axis at q = 0 [m]
PL_M = 42  # (4, 4) tool pose at q = 0, row-major
PL_PRISMATIC = 58  # (6,) 1.0 for a prismatic joint
PL_LOWER = 64  # (6,) limits [rad] or [m], +-inf when unlimited
PL_UPPER = 70
PL_C = 76  # (3,) wrist centre / where axes 5 and 6 meet, world frame at q = 0
PL_CM = 79  # (3,) the same point in the tool frame M
PL_O2 = 82  # (3,) foot of the common normal of axes 1, 2 on axis 2
PL_A1 = 85  # (3,) its foot on axis 1
PL_X = 88  # (3,) spherical: the frame x at axis 2; parallel: a unit vector normal to axes 2-4
PL_Y = 91  # (3,) spherical: w2 x X
PL_E4 = 94  # (3,) a unit vector normal to axis 4
PL_E6 = 97  # (3,) a unit vector normal to axis 6
PL_W6M = 100  # (3,) axis 6 in the tool frame M
PL_E6M = 103  # (3,) E6 in the tool frame M
PL_WM = 106  # (3,) axis 2 in the tool frame M
PLAN_SIZE = 109

KIND_SPHERICAL = 0.0
KIND_PARALLEL = 1.0
CASE_INTERSECTING = 0.0
CASE_PARALLEL = 1.0
CASE_GENERAL = 2.0

MODE_CLASSES = 0  # every class, revolute joints in (-pi, pi]
MODE_LIMITED = 1  # every class with a representative within the limits: the one nearest qref
MODE_NEAREST = 2  # the class and representative within the limits nearest qref, in row 0

#: Most classes a target can have (2 x 2 x 2).
MAX_CLASSES = 8
_MAX_CANDIDATES = 16

# meta columns and codes
M_COUNT = 0
M_FLAGS = 1
M_STATUS = 2
STATUS_OK = 0
STATUS_UNREACHABLE = 1
STATUS_JOINT_LIMITS = 2
STATUS_BAD_TARGET = 3

#: Degenerate-flag bits: which joint's value is free (infinitely many solutions).
FLAG_SHOULDER = 1  # joint 1: the wrist point lies on axis 1
FLAG_ELBOW = 2  # joint 2: the point it must move lies on axis 2
FLAG_WRIST = 4  # joint 4 (spherical) or 6 (parallel): two wrist axes aligned

# A quantity below DEGENERATE (relative: times the scale for lengths) counts as zero when
# deciding that a subproblem has every angle as a solution.
DEGENERATE = 1e-9
# Candidates whose pose error is above this (times the scale, or [rad]) are polished.
POLISH_POSITION = 1e-12
POLISH_ORIENTATION = 1e-12
# And kept when it ends below this.
ACCEPT_POSITION = 1e-9
ACCEPT_ORIENTATION = 1e-9
_POLISH_STEPS = 4
# Two candidates closer than this [rad or m] in every joint are one class.
CLASS_TOLERANCE = 1e-7
# A class within this [rad or m] outside a limit is moved onto it.
LIMIT_TOLERANCE = 1e-9
_ROTATION_TOLERANCE = 1e-6
_TWO_PI = 2.0 * math.pi


def new_plan() -> np.ndarray:
    """A zeroed plan array (see the ``PL_*`` slots)."""
    return np.zeros(PLAN_SIZE)


# ---------------------------------------------------------------------- small vectors
@njit(**_INLINE)
def _v(plan, k):
    return (plan[k], plan[k + 1], plan[k + 2])


@njit(**_INLINE)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_INLINE)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_INLINE)
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**_INLINE)
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**_INLINE)
def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(**_INLINE)
def _rot(w, angle, v):
    """v rotated by ``angle`` about the unit axis w (Rodrigues)."""
    return _rot_cs(w, math.cos(angle), math.sin(angle), v)


@njit(**_INLINE)
def _rot_cs(w, c, s, v):
    """v rotated about the unit axis w by the angle of cosine c and sine s."""
    wv = _cross(w, v)
    k = _dot(w, v) * (1.0 - c)
    return (v[0] * c + wv[0] * s + w[0] * k, v[1] * c + wv[1] * s + w[1] * k, v[2] * c + wv[2] * s + w[2] * k)


@njit(**_INLINE)
def _apply(T, v):
    """The rotation block of the 4x4 T applied to v."""
    return (T[0, 0] * v[0] + T[0, 1] * v[1] + T[0, 2] * v[2],
            T[1, 0] * v[0] + T[1, 1] * v[1] + T[1, 2] * v[2],
            T[2, 0] * v[0] + T[2, 1] * v[1] + T[2, 2] * v[2])


@njit(**_INLINE)
def _apply_t(T, v):
    """The transpose of T's rotation block applied to v."""
    return (T[0, 0] * v[0] + T[1, 0] * v[1] + T[2, 0] * v[2],
            T[0, 1] * v[0] + T[1, 1] * v[1] + T[2, 1] * v[2],
            T[0, 2] * v[0] + T[1, 2] * v[1] + T[2, 2] * v[2])


@njit(**_INLINE)
def _point(T, v):
    r = _apply(T, v)
    return (r[0] + T[0, 3], r[1] + T[1, 3], r[2] + T[2, 3])


@njit(**_INLINE)
def _wrap(angle):
    """``angle`` in (-pi, pi]."""
    return angle - _TWO_PI * math.ceil((angle - math.pi) / _TWO_PI)


# ---------------------------------------------------------------------- subproblems
@njit(**_INLINE)
def _rot_dot(w, u, v):
    """(A, B, C) such that v . R_w(theta) u = A cos(theta) + B sin(theta) + C."""
    wu, wv = _dot(w, u), _dot(w, v)
    return _dot(v, u) - wu * wv, _dot(v, _cross(w, u)), wu * wv


@njit(**_INLINE)
def _trig(A, B, C, tol):
    """Angles with A cos + B sin = C: (count, theta_1, theta_2); count -1 means every angle.

    ``tol`` is an absolute tolerance in the unit of A, B and C: below it the amplitude is
    zero, and a right side up to it beyond the amplitude is taken as touching it.
    """
    r = math.hypot(A, B)
    if r <= tol:
        return (-1 if abs(C) <= tol else 0), 0.0, 0.0
    if abs(C) > r + tol:
        return 0, 0.0, 0.0
    phi = math.atan2(B, A)
    d = math.acos(max(-1.0, min(1.0, C / r)))
    return 2, phi + d, phi - d


@njit(**_INLINE)
def _sp1(w, u, v, tol):
    """(free, angle) rotating vector u onto v about the unit axis w (Paden-Kahan subproblem 1).

    Only the parts normal to w count; ``free`` when u's part is shorter than ``tol``.
    """
    up = _sub(u, _scale(w, _dot(w, u)))
    vp = _sub(v, _scale(w, _dot(w, v)))
    if math.sqrt(_dot(up, up)) <= tol:
        return True, 0.0
    return False, math.atan2(_dot(w, _cross(up, vp)), _dot(up, vp))


# ---------------------------------------------------------------------- real roots of a quartic
@njit(**_INLINE)
def _horner(c, deg, x):
    f = c[deg]
    d = 0.0
    for i in range(deg - 1, -1, -1):
        d = d * x + f
        f = f * x + c[i]
    return f, d


@njit(**_OPTIONS)
def _bracketed_root(c, deg, lo, hi, flo):
    """The root of the polynomial in [lo, hi] (a sign change): Newton steps guarded by bisection."""
    x = 0.5 * (lo + hi)
    for _ in range(200):
        f, d = _horner(c, deg, x)
        if f == 0.0:
            return x
        if (f < 0.0) == (flo < 0.0):
            lo, flo = x, f
        else:
            hi = x
        step = x - f / d if d != 0.0 else 0.5 * (lo + hi)
        if not (lo < step < hi):
            step = 0.5 * (lo + hi)
        if abs(step - x) <= 1e-15 * max(1.0, abs(x)) or hi - lo <= 1e-15 * max(1.0, abs(lo)):
            return step
        x = step
    return x


@njit(**_INLINE)
def _quadratic_roots(a, b, c, out):
    disc = b * b - 4.0 * a * c
    if disc < -1e-14 * (b * b + abs(4.0 * a * c)):
        return 0
    sq = math.sqrt(max(disc, 0.0))
    qq = -0.5 * (b + math.copysign(sq, b))
    if qq == 0.0:
        out[0] = 0.0
        return 1
    r1, r2 = qq / a, c / qq
    out[0], out[1] = min(r1, r2), max(r1, r2)
    return 2


@njit(**_OPTIONS)
def _real_roots(c, deg, out):
    """Real roots of sum c[i] t^i (degree <= 4), ascending, into ``out``; returns their count.

    Bracketing by derivatives: the real roots of the k-th derivative split the line into
    intervals each holding at most one root of the (k-1)-th, found by guarded Newton
    steps, from the quadratic (closed form) up to the polynomial itself. A critical point
    where a polynomial nearly vanishes is taken as a double root (a target on the
    boundary of the workspace).
    """
    big = 0.0
    for i in range(deg + 1):
        big = max(big, abs(c[i]))
    if big == 0.0:
        return 0
    while deg > 0 and abs(c[deg]) <= 1e-14 * big:
        deg -= 1
    if deg == 0:
        return 0
    if deg == 1:
        out[0] = -c[0] / c[1]
        return 1
    # derivs[k] = k-th derivative, coefficients in powers of t.
    derivs = np.zeros((deg - 1, 5))
    derivs[0, :deg + 1] = c[:deg + 1]
    for k in range(1, deg - 1):
        for i in range(deg - k + 1):
            derivs[k, i] = (i + 1) * derivs[k - 1, i + 1]
    bound = 0.0
    for i in range(deg):
        bound = max(bound, abs(c[i] / c[deg]))
    bound = 1.0 + bound
    roots = np.empty(4)
    crit = np.empty(4)
    k = deg - 2  # the quadratic
    d = derivs[k]
    ncrit = _quadratic_roots(d[2], d[1], d[0], crit)
    for k in range(deg - 3, -1, -1):
        d = derivs[k]
        dd = deg - k
        n = 0
        left = -bound
        fl, _ = _horner(d, dd, left)
        for j in range(ncrit + 1):
            right = min(max(crit[j], -bound), bound) if j < ncrit else bound
            fr, _ = _horner(d, dd, right)
            if (fl < 0.0) != (fr < 0.0) and fl != 0.0:
                roots[n] = _bracketed_root(d, dd, left, right, fl)
                n += 1
            elif j < ncrit:
                size = 0.0
                p = 1.0
                for i in range(dd + 1):
                    size += abs(d[i]) * p
                    p *= abs(right)
                if abs(fr) <= 1e-12 * size:
                    roots[n] = right
                    n += 1
            left, fl = right, fr
        crit[:n] = roots[:n]
        ncrit = n
    out[:ncrit] = crit[:ncrit]
    return ncrit


@njit(**_INLINE)
def _tmul(a, b):
    """Product of two first-order trigonometric polynomials a0 + a1 cos + a2 sin, as
    (f0, f1c, f1s, f2c, f2s) of f0 + f1c cos + f1s sin + f2c cos 2x + f2s sin 2x."""
    return (a[0] * b[0] + 0.5 * (a[1] * b[1] + a[2] * b[2]), a[0] * b[1] + a[1] * b[0],
            a[0] * b[2] + a[2] * b[0], 0.5 * (a[1] * b[1] - a[2] * b[2]), 0.5 * (a[1] * b[2] + a[2] * b[1]))


@njit(**_INLINE)
def _teval(f, x):
    return f[0] + f[1] * math.cos(x) + f[2] * math.sin(x) + f[3] * math.cos(2 * x) + f[4] * math.sin(2 * x)


@njit(**_OPTIONS)
def _trig_roots(f, out):
    """Angles where the second-order trigonometric polynomial f vanishes; returns the count.

    With x = phi + 2 atan(t) it becomes a quartic in t whose leading coefficient is
    f(phi + pi); phi is chosen where |f(phi + pi)| is largest among eight samples, so the
    substitution does not lose a root at t = infinity.
    """
    best, phi = -1.0, 0.0
    for k in range(8):
        x = k * (math.pi / 4.0)
        v = abs(_teval(f, x))
        if v > best:
            best, phi = v, x - math.pi
    c1, s1 = math.cos(phi), math.sin(phi)
    c2, s2 = math.cos(2 * phi), math.sin(2 * phi)
    g0 = f[0]
    g1c, g1s = f[1] * c1 + f[2] * s1, f[2] * c1 - f[1] * s1
    g2c, g2s = f[3] * c2 + f[4] * s2, f[4] * c2 - f[3] * s2
    poly = np.empty(5)
    poly[4] = g0 - g1c + g2c
    poly[3] = 2.0 * g1s - 4.0 * g2s
    poly[2] = 2.0 * g0 - 6.0 * g2c
    poly[1] = 2.0 * g1s + 4.0 * g2s
    poly[0] = g0 + g1c + g2c
    ts = np.empty(4)
    n = _real_roots(poly, 4, ts)
    for i in range(n):
        out[i] = phi + 2.0 * math.atan(ts[i])
    return n


# ---------------------------------------------------------------------- spherical wrist
@njit(**_OPTIONS)
def _arm_q3(plan, pd, prismatic3, out):
    """Joint-3 values putting the wrist centre at the right height and distance from axis 1."""
    case = plan[PL_CASE]
    scale = plan[PL_SCALE]
    w1, w2, w3 = _v(plan, PL_W), _v(plan, PL_W + 3), _v(plan, PL_W + 6)
    p3, c, o2, a1 = _v(plan, PL_P + 6), _v(plan, PL_C), _v(plan, PL_O2), _v(plan, PL_A1)
    a, w1y, w1z = plan[PL_A], plan[PL_W1Y], plan[PL_W1Z]
    e = _sub(pd, a1)
    h, rho2 = _dot(w1, e), _dot(e, e)
    u, r = _sub(c, p3), _sub(p3, o2)  # revolute joint 3: centre about axis 3
    d = _sub(c, o2)  # prismatic joint 3: centre slides along w3
    tol2 = DEGENERATE * scale * scale
    if case == CASE_INTERSECTING:
        # |y - o2|^2 = rho^2: the distance from the shoulder point.
        if prismatic3:
            dw = _dot(d, w3)
            disc = dw * dw - (_dot(d, d) - rho2)
            if disc < -tol2:
                return 0
            sq = math.sqrt(max(disc, 0.0))
            out[0], out[1] = -dw + sq, -dw - sq
            return 2
        A, B, C = _rot_dot(w3, u, r)
        n, t1, t2 = _trig(2 * A, 2 * B, rho2 - _dot(u, u) - _dot(r, r) - 2 * C, tol2)
        out[0], out[1] = t1, t2
        return max(n, 0)
    if case == CASE_PARALLEL:
        # w2 . (y - o2) = h w1z: the height along the (parallel) axes 1 and 2.
        target = h * w1z
        if prismatic3:
            out[0] = (target - _dot(w2, d)) / _dot(w2, w3)
            return 1
        A, B, C = _rot_dot(w3, u, w2)
        n, t1, t2 = _trig(A, B, target - C - _dot(w2, r), DEGENERATE * scale)
        out[0], out[1] = t1, t2
        return max(n, 0)
    # General: w1y^2 (P + a^2 - rho^2)^2 + 4 a^2 (h - w1z H)^2 - 4 a^2 w1y^2 (P - H^2) = 0
    # with P = |y - o2|^2 and H = w2 . (y - o2): a quartic (Pieper 1968).
    if prismatic3:
        dw, dd, hw, hd = _dot(d, w3), _dot(d, d), _dot(w2, w3), _dot(w2, d)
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
        return _real_roots(poly, 4, out)
    A, B, C = _rot_dot(w3, u, r)
    P = (_dot(u, u) + _dot(r, r) + 2 * C, 2 * A, 2 * B)
    A, B, C = _rot_dot(w3, u, w2)
    H = (C + _dot(w2, r), A, B)
    Pp = (P[0] + a * a - rho2, P[1], P[2])
    G = (h - w1z * H[0], -w1z * H[1], -w1z * H[2])
    f1, f2, f3 = _tmul(Pp, Pp), _tmul(G, G), _tmul(H, H)
    k1, k2 = w1y * w1y, 4 * a * a
    f = (k1 * f1[0] + k2 * f2[0] - k2 * k1 * P[0] + k2 * k1 * f3[0],
         k1 * f1[1] + k2 * f2[1] - k2 * k1 * P[1] + k2 * k1 * f3[1],
         k1 * f1[2] + k2 * f2[2] - k2 * k1 * P[2] + k2 * k1 * f3[2],
         k1 * f1[3] + k2 * f2[3] + k2 * k1 * f3[3],
         k1 * f1[4] + k2 * f2[4] + k2 * k1 * f3[4])
    return _trig_roots(f, out)


@njit(**_OPTIONS)
def _spherical(plan, T, qr, cand):
    """Candidates for a spherical wrist: arm (q1, q2, q3) from the wrist centre, then the wrist."""
    scale = plan[PL_SCALE]
    prismatic3 = plan[PL_PRISMATIC + 2] != 0.0
    w1, w2, w3 = _v(plan, PL_W), _v(plan, PL_W + 3), _v(plan, PL_W + 6)
    w4, w5, w6 = _v(plan, PL_W + 9), _v(plan, PL_W + 12), _v(plan, PL_W + 15)
    p3, c, o2, a1 = _v(plan, PL_P + 6), _v(plan, PL_C), _v(plan, PL_O2), _v(plan, PL_A1)
    x_hat, y_hat = _v(plan, PL_X), _v(plan, PL_Y)
    a, w1y, w1z = plan[PL_A], plan[PL_W1Y], plan[PL_W1Z]
    case = plan[PL_CASE]
    pd = _point(T, _v(plan, PL_CM))
    e = _sub(pd, a1)
    h, rho2 = _dot(w1, e), _dot(e, e)
    q3s = np.empty(4)
    n3 = _arm_q3(plan, pd, prismatic3, q3s)
    # The tool's axis 6 and its normal E6, in the world, as R_T R_M^T applied to them.
    a6 = _apply(T, _v(plan, PL_W6M))
    b6 = _apply(T, _v(plan, PL_E6M))
    e6 = _v(plan, PL_E6)
    A5, B5, C5 = _rot_dot(w5, w6, w4)
    tol_len = DEGENERATE * scale
    flags = 0
    count = 0
    for i3 in range(n3):
        q3 = q3s[i3]
        c3, s3 = math.cos(q3), math.sin(q3)
        y = _add(c, _scale(w3, q3)) if prismatic3 else _add(p3, _rot_cs(w3, c3, s3, _sub(c, p3)))
        yv = _sub(y, o2)
        Yr, Yi, H = _dot(yv, x_hat), _dot(yv, y_hat), _dot(yv, w2)
        Ysq = Yr * Yr + Yi * Yi
        for branch in range(2):
            if case == CASE_GENERAL:
                if branch == 1:
                    break
                Zr = (_dot(yv, yv) + a * a - rho2) / (2 * a)
                Zi = (h - w1z * H) / w1y
            elif case == CASE_INTERSECTING:
                Zi = (h - w1z * H) / w1y
                z2 = Ysq - Zi * Zi
                if z2 < -DEGENERATE * scale * scale:
                    break
                Zr = math.sqrt(max(z2, 0.0)) * (1.0 if branch == 0 else -1.0)
            else:
                Zr = (_dot(yv, yv) + a * a - rho2) / (2 * a)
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
            x = _add(o2, _rot_cs(w2, c2, s2, yv))
            free, q1 = _sp1(w1, _sub(x, a1), e, tol_len)
            if free:
                q1 = qr[0]  # the centre is on axis 1: any q1
                flags |= FLAG_SHOULDER
            # The wrist rotation R_w = (R_1 R_2 R_3)^T R_g applied to axis 6 and to E6.
            c1, s1 = math.cos(q1), math.sin(q1)
            v = _rot_cs(w2, c2, -s2, _rot_cs(w1, c1, -s1, a6))
            ev = _rot_cs(w2, c2, -s2, _rot_cs(w1, c1, -s1, b6))
            if not prismatic3:
                v = _rot_cs(w3, c3, -s3, v)
                ev = _rot_cs(w3, c3, -s3, ev)
            n5, t1, t2 = _trig(A5, B5, _dot(w4, v) - C5, DEGENERATE)
            if n5 == 0:
                continue
            for i5 in range(1 if n5 < 0 else 2):
                q5 = qr[4] if n5 < 0 else (t1 if i5 == 0 else t2)
                c5, s5 = math.cos(q5), math.sin(q5)
                v5 = _rot_cs(w5, c5, s5, w6)
                free, q4 = _sp1(w4, v5, v, DEGENERATE)
                if free:
                    q4 = qr[3]  # axes 4 and 6 aligned: only q4 +- q6 is fixed
                    flags |= FLAG_WRIST
                ep = _rot_cs(w5, c5, -s5, _rot(w4, -q4, ev))
                q6 = math.atan2(_dot(w6, _cross(e6, ep)), _dot(e6, ep))
                if count < cand.shape[0]:
                    cand[count, 0], cand[count, 1], cand[count, 2] = q1, q2, q3
                    cand[count, 3], cand[count, 4], cand[count, 5] = q4, q5, q6
                    count += 1
    return count, flags


# ---------------------------------------------------------------------- three parallel axes
@njit(**_OPTIONS)
def _parallel(plan, T, qr, cand):
    """Candidates for axes 2-4 parallel and axes 5, 6 meeting: q1, q5, q6, then the planar 2R."""
    scale = plan[PL_SCALE]
    tol_len = DEGENERATE * scale
    w1, w, w5, w6 = _v(plan, PL_W), _v(plan, PL_W + 3), _v(plan, PL_W + 12), _v(plan, PL_W + 15)
    p1, p2, p3 = _v(plan, PL_P), _v(plan, PL_P + 3), _v(plan, PL_P + 6)
    p4, p5, p6 = _v(plan, PL_P + 9), _v(plan, PL_P + 12), _v(plan, PL_P + 15)
    c, e = _v(plan, PL_C), _v(plan, PL_X)
    pw = _point(T, _v(plan, PL_CM))
    a6 = _apply(T, _v(plan, PL_W6M))
    tM = (plan[PL_M + 3], plan[PL_M + 7], plan[PL_M + 11])
    flags = 0
    count = 0
    # q1: the planar chain 2-4 keeps w . x, so w . E_1^-1 p_w = w . c.
    A, B, C = _rot_dot(w1, _sub(pw, p1), w)
    n1, t1, t2 = _trig(A, B, _dot(w, c) - _dot(w, p1) - C, tol_len)
    if n1 == 0:
        return 0, 0
    A5, B5, C5 = _rot_dot(w5, w6, w)
    u3, r3 = _sub(p4, p3), _sub(p3, p2)
    for i1 in range(1 if n1 < 0 else 2):
        if n1 < 0:
            q1 = qr[0]
            flags |= FLAG_SHOULDER
        else:
            q1 = -(t1 if i1 == 0 else t2)  # the equation is in -q1
        c1, s1 = math.cos(q1), math.sin(q1)
        r1w = _rot_cs(w1, c1, s1, w)
        # q5: w . R_5 w6 = (R_1 w) . (R_g w6).
        n5, r5a, r5b = _trig(A5, B5, _dot(r1w, a6) - C5, DEGENERATE)
        if n5 == 0:
            continue
        u = _apply_t(T, r1w)  # R_g^T R_1 w = R_M R_T^T R_1 w
        u = (plan[PL_M] * u[0] + plan[PL_M + 1] * u[1] + plan[PL_M + 2] * u[2],
             plan[PL_M + 4] * u[0] + plan[PL_M + 5] * u[1] + plan[PL_M + 6] * u[2],
             plan[PL_M + 8] * u[0] + plan[PL_M + 9] * u[1] + plan[PL_M + 10] * u[2])
        for i5 in range(1 if n5 < 0 else 2):
            q5 = qr[4] if n5 < 0 else (r5a if i5 == 0 else r5b)
            # q6: R_6 (R_g^T R_1 w) = R_5^T w.
            c5, s5 = math.cos(q5), math.sin(q5)
            free, q6 = _sp1(w6, u, _rot_cs(w5, c5, -s5, w), DEGENERATE)
            if free:
                q6 = qr[5]  # axis 6 parallel to axes 2-4: only q6 + (q2 + q3 + q4) is fixed
                flags |= FLAG_WRIST
            # G = E_1^-1 g E_6^-1 E_5^-1 = E_2 E_3 E_4, a planar motion: where it takes a
            # point on axis 4, and the angle it turns about w.
            c6, s6 = math.cos(q6), math.sin(q6)
            z = _add(p5, _rot_cs(w5, c5, -s5, _sub(p4, p5)))
            z = _add(p6, _rot_cs(w6, c6, -s6, _sub(z, p6)))
            d = _sub(z, tM)
            z = (plan[PL_M] * d[0] + plan[PL_M + 4] * d[1] + plan[PL_M + 8] * d[2],
                 plan[PL_M + 1] * d[0] + plan[PL_M + 5] * d[1] + plan[PL_M + 9] * d[2],
                 plan[PL_M + 2] * d[0] + plan[PL_M + 6] * d[1] + plan[PL_M + 10] * d[2])
            z = _point(T, z)
            y = _add(p1, _rot_cs(w1, c1, -s1, _sub(z, p1)))
            ev = _rot_cs(w6, c6, -s6, _rot_cs(w5, c5, -s5, e))
            ev = (plan[PL_M] * ev[0] + plan[PL_M + 4] * ev[1] + plan[PL_M + 8] * ev[2],
                  plan[PL_M + 1] * ev[0] + plan[PL_M + 5] * ev[1] + plan[PL_M + 9] * ev[2],
                  plan[PL_M + 2] * ev[0] + plan[PL_M + 6] * ev[1] + plan[PL_M + 10] * ev[2])
            ev = _rot_cs(w1, c1, -s1, _apply(T, ev))
            phi = math.atan2(_dot(w, _cross(e, ev)), _dot(e, ev))
            # q3: |E_3 p4 - p2| = |y - p2| (the elbow), then q2 (subproblem 1), q4 the rest.
            yd = _sub(y, p2)
            A, B, C = _rot_dot(w, u3, r3)
            n3, s3a, s3b = _trig(2 * A, 2 * B, _dot(yd, yd) - _dot(u3, u3) - _dot(r3, r3) - 2 * C,
                                 DEGENERATE * scale * scale)
            for i3 in range(max(n3, 0)):
                q3 = s3a if i3 == 0 else s3b
                z3 = _add(r3, _rot(w, q3, u3))
                free, q2 = _sp1(w, z3, yd, tol_len)
                if free:
                    q2 = qr[1]
                    flags |= FLAG_ELBOW
                q4 = phi - q2 - q3
                if count < cand.shape[0]:
                    cand[count, 0], cand[count, 1], cand[count, 2] = q1, q2, q3
                    cand[count, 3], cand[count, 4], cand[count, 5] = q4, q5, q6
                    count += 1
    return count, flags


# ---------------------------------------------------------------------- checking by FK
@njit(**_OPTIONS)
def _fk(plan, q, R, t, J, with_jacobian):
    """Tool pose (R, t) of T(q) = E_1 ... E_6 M; with ``with_jacobian`` also J (6, 6),
    rows [linear; angular] in the world frame, as :meth:`kinverse.Robot.jacobian`."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    tx, ty, tz = 0.0, 0.0, 0.0
    for k in range(6):
        w0, w1, w2 = plan[PL_W + 3 * k], plan[PL_W + 3 * k + 1], plan[PL_W + 3 * k + 2]
        p0, p1, p2 = plan[PL_P + 3 * k], plan[PL_P + 3 * k + 1], plan[PL_P + 3 * k + 2]
        # The axis as it is now: direction R w, through R p + t.
        zx = r00 * w0 + r01 * w1 + r02 * w2
        zy = r10 * w0 + r11 * w1 + r12 * w2
        zz = r20 * w0 + r21 * w1 + r22 * w2
        ox = r00 * p0 + r01 * p1 + r02 * p2 + tx
        oy = r10 * p0 + r11 * p1 + r12 * p2 + ty
        oz = r20 * p0 + r21 * p1 + r22 * p2 + tz
        if with_jacobian:
            J[3, k], J[4, k], J[5, k] = zx, zy, zz  # linear rows filled once the tool is known
            J[0, k], J[1, k], J[2, k] = ox, oy, oz
        if plan[PL_PRISMATIC + k] != 0.0:
            tx += zx * q[k]
            ty += zy * q[k]
            tz += zz * q[k]
            continue
        # E_k rotates by q_k about the current axis: R <- Rot(z) R, t <- o + Rot(z) (t - o).
        c, s = math.cos(q[k]), math.sin(q[k])
        v = 1.0 - c
        a00, a01, a02 = c + v * zx * zx, v * zx * zy - s * zz, v * zx * zz + s * zy
        a10, a11, a12 = v * zy * zx + s * zz, c + v * zy * zy, v * zy * zz - s * zx
        a20, a21, a22 = v * zz * zx - s * zy, v * zz * zy + s * zx, c + v * zz * zz
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            a00 * r00 + a01 * r10 + a02 * r20, a00 * r01 + a01 * r11 + a02 * r21, a00 * r02 + a01 * r12 + a02 * r22,
            a10 * r00 + a11 * r10 + a12 * r20, a10 * r01 + a11 * r11 + a12 * r21, a10 * r02 + a11 * r12 + a12 * r22,
            a20 * r00 + a21 * r10 + a22 * r20, a20 * r01 + a21 * r11 + a22 * r21, a20 * r02 + a21 * r12 + a22 * r22)
        dx, dy, dz = tx - ox, ty - oy, tz - oz
        tx = ox + a00 * dx + a01 * dy + a02 * dz
        ty = oy + a10 * dx + a11 * dy + a12 * dz
        tz = oz + a20 * dx + a21 * dy + a22 * dz
    for i in range(3):
        R[0, i] = r00 * plan[PL_M + i] + r01 * plan[PL_M + 4 + i] + r02 * plan[PL_M + 8 + i]
        R[1, i] = r10 * plan[PL_M + i] + r11 * plan[PL_M + 4 + i] + r12 * plan[PL_M + 8 + i]
        R[2, i] = r20 * plan[PL_M + i] + r21 * plan[PL_M + 4 + i] + r22 * plan[PL_M + 8 + i]
    mx, my, mz = plan[PL_M + 3], plan[PL_M + 7], plan[PL_M + 11]
    t[0] = r00 * mx + r01 * my + r02 * mz + tx
    t[1] = r10 * mx + r11 * my + r12 * mz + ty
    t[2] = r20 * mx + r21 * my + r22 * mz + tz
    if with_jacobian:
        for k in range(6):
            zx, zy, zz = J[3, k], J[4, k], J[5, k]
            if plan[PL_PRISMATIC + k] != 0.0:
                J[0, k], J[1, k], J[2, k] = zx, zy, zz
                J[3, k], J[4, k], J[5, k] = 0.0, 0.0, 0.0
            else:
                dx, dy, dz = t[0] - J[0, k], t[1] - J[1, k], t[2] - J[2, k]
                J[0, k], J[1, k], J[2, k] = zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx


@njit(**_OPTIONS)
def _pose_error(T, R, t, e):
    """e (6,) = [p_d - p; rotation vector of R_d R^T]; returns (|dp| [m], angle [rad])."""
    for i in range(3):
        e[i] = T[i, 3] - t[i]
    # A = R_d R^T
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            A[i, j] = T[i, 0] * R[j, 0] + T[i, 1] * R[j, 1] + T[i, 2] * R[j, 2]
    vx, vy, vz = A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    cos = 0.5 * (A[0, 0] + A[1, 1] + A[2, 2] - 1.0)
    angle = math.atan2(s, cos)
    k = 0.5 if s < 1e-12 else angle / (2.0 * s)
    e[3], e[4], e[5] = k * vx, k * vy, k * vz
    return math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), angle


@njit(**_OPTIONS)
def _check(plan, T, q, R, t, J, e, A, polish):
    """Pose errors (position [m], orientation [rad]) of q, after Newton polishing when asked."""
    scale = plan[PL_SCALE]
    _fk(plan, q, R, t, J, False)
    ep, eo = _pose_error(T, R, t, e)
    if not polish:
        return ep, eo
    for _ in range(_POLISH_STEPS):
        if (ep <= POLISH_POSITION * scale and eo <= POLISH_ORIENTATION) or eo > 0.1 or ep > 0.1 * scale:
            break
        _fk(plan, q, R, t, J, True)
        ep, eo = _pose_error(T, R, t, e)
        # (J^T J + lambda I) dq = J^T e by Cholesky; lambda keeps a singular J solvable.
        for i in range(6):
            for j in range(6):
                s = 0.0
                for k in range(6):
                    s += J[k, i] * J[k, j]
                A[i, j] = s
            A[i, i] += 1e-14 * (1.0 + scale * scale)
        g = np.empty(6)
        for i in range(6):
            s = 0.0
            for k in range(6):
                s += J[k, i] * e[k]
            g[i] = s
        for i in range(6):
            for j in range(i + 1):
                s = A[i, j]
                for k in range(j):
                    s -= A[i, k] * A[j, k]
                if i == j:
                    A[i, i] = math.sqrt(max(s, 1e-300))
                else:
                    A[i, j] = s / A[j, j]
        for i in range(6):
            s = g[i]
            for k in range(i):
                s -= A[i, k] * g[k]
            g[i] = s / A[i, i]
        for i in range(5, -1, -1):
            s = g[i]
            for k in range(i + 1, 6):
                s -= A[k, i] * g[k]
            g[i] = s / A[i, i]
        trial = np.empty(6)
        for i in range(6):
            trial[i] = q[i] + g[i]
        _fk(plan, trial, R, t, J, False)
        tp, to = _pose_error(T, R, t, e)
        if tp + to * scale >= ep + eo * scale:
            break
        q[:] = trial
        ep, eo = tp, to
    return ep, eo


@njit(**_INLINE)
def _rigid(T):
    for i in range(4):
        for j in range(4):
            v = T[i, j]
            if not (v == v) or v == math.inf or v == -math.inf:
                return False
    if T[3, 0] != 0.0 or T[3, 1] != 0.0 or T[3, 2] != 0.0 or T[3, 3] != 1.0:
        return False
    for i in range(3):
        for j in range(3):
            s = T[i, 0] * T[j, 0] + T[i, 1] * T[j, 1] + T[i, 2] * T[j, 2]
            if abs(s - (1.0 if i == j else 0.0)) > _ROTATION_TOLERANCE:
                return False
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return det > 0.0


# ---------------------------------------------------------------------- limits
@njit(**_OPTIONS)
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
            k = math.floor((q0[i] - v) / _TWO_PI + 0.5)
            kmin = math.ceil((lo - LIMIT_TOLERANCE - v) / _TWO_PI) if lo > -math.inf else -math.inf
            kmax = math.floor((hi + LIMIT_TOLERANCE - v) / _TWO_PI) if hi < math.inf else math.inf
            if kmin > kmax:
                # No turn fits: the representative nearest the interval, then clipped.
                k = kmin if abs(v + _TWO_PI * kmin - lo) < abs(v + _TWO_PI * kmax - hi) else kmax
            else:
                k = min(max(k, kmin), kmax)
            v = v + _TWO_PI * k
        if v < lo - LIMIT_TOLERANCE or v > hi + LIMIT_TOLERANCE:
            violation += max(lo - v, v - hi)
        v = min(max(v, lo), hi)
        q[i] = v
        dist += (v - q0[i]) ** 2
    return dist if violation == 0.0 else -violation


# ---------------------------------------------------------------------- entry point
@njit(**_OPTIONS)
def _accepted(scale, ep, eo):
    return ep <= ACCEPT_POSITION * max(1.0, scale) and eo <= ACCEPT_ORIENTATION


@njit(**_OPTIONS)
def _nearest(plan, T, qr, cand, n, q, work, R, t, J, e, A):
    """The accepted candidate nearest qr within the limits into q (row 0 of ``work`` gets its
    errors); returns STATUS_OK, STATUS_JOINT_LIMITS (q: the least violating, clipped) or
    STATUS_UNREACHABLE. Candidates are checked by FK in order of distance, so usually once."""
    scale = plan[PL_SCALE]
    dist = np.empty(_MAX_CANDIDATES)
    for j in range(n):
        dist[j] = _in_limits(plan, cand[j], qr, q)
    order = np.argsort(dist[:n])
    # Feasible candidates (dist >= 0) nearest first.
    for idx in range(n):
        j = order[idx]
        if dist[j] < 0.0:
            continue
        _in_limits(plan, cand[j], qr, q)
        _check(plan, T, q, R, t, J, e, A, True)
        for i in range(6):  # polishing may step a rounding error past a limit
            q[i] = min(max(q[i], plan[PL_LOWER + i]), plan[PL_UPPER + i])
        ep, eo = _check(plan, T, q, R, t, J, e, A, False)
        if _accepted(scale, ep, eo):
            work[0], work[1] = ep, eo
            return STATUS_OK
    # None within the limits: the least violating true solution, clipped onto them.
    for idx in range(n - 1, -1, -1):
        j = order[idx]
        if dist[j] >= 0.0:
            continue
        work[2:8] = cand[j]
        ep, eo = _check(plan, T, work[2:8], R, t, J, e, A, True)
        if _accepted(scale, ep, eo):
            _in_limits(plan, work[2:8], qr, q)
            ep, eo = _check(plan, T, q, R, t, J, e, A, False)
            work[0], work[1] = ep, eo
            return STATUS_JOINT_LIMITS
    return STATUS_UNREACHABLE


@njit(**_OPTIONS)
def run(plan, targets, qref, mode, out, meta):
    """Solve targets (m, 4, 4) for the robot of ``plan``; see the module docstring.

    ``qref`` (1 or m, 6): the value given to a free joint in a degenerate case, and in
    ``MODE_LIMITED`` and ``MODE_NEAREST`` the configuration representatives are nearest to.
    Returns the index of the first target that is not a rigid transform, or -1.
    """
    m = targets.shape[0]
    cand = np.empty((_MAX_CANDIDATES, 6))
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
        if not _rigid(T):
            meta[k, M_STATUS] = STATUS_BAD_TARGET
            if first_bad < 0:
                first_bad = k
            continue
        if spherical:
            n, flags = _spherical(plan, T, qr, cand)
        else:
            n, flags = _parallel(plan, T, qr, cand)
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
            ep, eo = _check(plan, T, q, R, t, J, e, A, True)
            if not _accepted(scale, ep, eo):
                continue
            for i in range(6):
                if plan[PL_PRISMATIC + i] == 0.0:
                    q[i] = _wrap(q[i])
            duplicate = False
            for other in range(count):
                same = True
                for i in range(6):
                    d = abs(q[i] - out[k, other, i])
                    if plan[PL_PRISMATIC + i] == 0.0:
                        d = min(d, _TWO_PI - d)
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
                    ep, eo = _check(plan, T, q, R, t, J, e, A, False)
                    out[k, kept, :6] = q
                    out[k, kept, 6] = ep
                    out[k, kept, 7] = eo
                    kept += 1
            meta[k, M_COUNT] = kept
            if count and not kept:
                meta[k, M_STATUS] = STATUS_JOINT_LIMITS
    return first_bad
