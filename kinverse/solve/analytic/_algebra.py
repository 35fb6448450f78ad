"""Small-vector algebra, the subproblems and polynomial roots of the closed forms (compiled).

Private (see ``_kernels``). Vectors are 3-tuples, which numba keeps in registers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.solve.analytic._plan import INLINE, OPTIONS, TWO_PI


# ---------------------------------------------------------------------- small vectors
@njit(**INLINE)
def vec(plan, k):
    return (plan[k], plan[k + 1], plan[k + 2])


@njit(**INLINE)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**INLINE)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**INLINE)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**INLINE)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**INLINE)
def scaled(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(**INLINE)
def rotate(w, angle, v):
    """v rotated by ``angle`` about the unit axis w (Rodrigues)."""
    return rotate_cs(w, math.cos(angle), math.sin(angle), v)


@njit(**INLINE)
def rotate_cs(w, c, s, v):
    """v rotated about the unit axis w by the angle of cosine c and sine s."""
    wv = cross(w, v)
    k = dot(w, v) * (1.0 - c)
    return (v[0] * c + wv[0] * s + w[0] * k, v[1] * c + wv[1] * s + w[1] * k, v[2] * c + wv[2] * s + w[2] * k)


@njit(**INLINE)
def apply(T, v):
    """The rotation block of the 4x4 T applied to v."""
    return (T[0, 0] * v[0] + T[0, 1] * v[1] + T[0, 2] * v[2],
            T[1, 0] * v[0] + T[1, 1] * v[1] + T[1, 2] * v[2],
            T[2, 0] * v[0] + T[2, 1] * v[1] + T[2, 2] * v[2])


@njit(**INLINE)
def apply_t(T, v):
    """The transpose of T's rotation block applied to v."""
    return (T[0, 0] * v[0] + T[1, 0] * v[1] + T[2, 0] * v[2],
            T[0, 1] * v[0] + T[1, 1] * v[1] + T[2, 1] * v[2],
            T[0, 2] * v[0] + T[1, 2] * v[1] + T[2, 2] * v[2])


@njit(**INLINE)
def point(T, v):
    r = apply(T, v)
    return (r[0] + T[0, 3], r[1] + T[1, 3], r[2] + T[2, 3])


@njit(**INLINE)
def wrap(angle):
    """``angle`` in (-pi, pi]."""
    return angle - TWO_PI * math.ceil((angle - math.pi) / TWO_PI)


# ---------------------------------------------------------------------- subproblems
@njit(**INLINE)
def rot_dot(w, u, v):
    """(A, B, C) such that v . R_w(theta) u = A cos(theta) + B sin(theta) + C."""
    wu, wv = dot(w, u), dot(w, v)
    return dot(v, u) - wu * wv, dot(v, cross(w, u)), wu * wv


@njit(**INLINE)
def trig_solve(A, B, C, tol):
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


@njit(**INLINE)
def trig_solve_raw(A, B, C, tol):
    """:func:`trig_solve` as each root's cosine and sine, without the arctangents.

    Returns (count, cos_1, sin_1, cos_2, sin_2); count -1 means every angle (cosines 1,
    sines 0). With (A, B) = r (cos phi, sin phi) and C / r = cos d the roots are phi +- d,
    whose cosines and sines follow from the sum formulas; root i is ``atan2(sin_i, cos_i)``
    in (-pi, pi], taken only for the roots that are needed (:func:`trig_solve_cs`).
    """
    r = math.sqrt(A * A + B * B)
    if r <= tol:
        return (-1 if abs(C) <= tol else 0), 1.0, 0.0, 1.0, 0.0
    if abs(C) > r + tol:
        return 0, 1.0, 0.0, 1.0, 0.0
    cp, sp = A / r, B / r
    k = max(-1.0, min(1.0, C / r))
    sd = math.sqrt(max(0.0, (1.0 - k) * (1.0 + k)))
    return 2, cp * k - sp * sd, sp * k + cp * sd, cp * k + sp * sd, sp * k - cp * sd  # phi + d, phi - d


@njit(**INLINE)
def trig_solve_cs(A, B, C, tol):
    """:func:`trig_solve_raw` with the angles: (count, theta_1, cos_1, sin_1, theta_2, cos_2, sin_2);
    count -1 means every angle (the angles are then 0)."""
    n, c1, s1, c2, s2 = trig_solve_raw(A, B, C, tol)
    if n != 2:
        return n, 0.0, c1, s1, 0.0, c2, s2
    return 2, math.atan2(s1, c1), c1, s1, math.atan2(s2, c2), c2, s2


@njit(**INLINE)
def subproblem1_raw(w, u, v, tol):
    """:func:`subproblem1` without the arctangent: (free, cos, sin, y, x), the angle being
    ``atan2(y, x)`` (0 when free, or when v has no part normal to w)."""
    up = sub(u, scaled(w, dot(w, u)))
    vp = sub(v, scaled(w, dot(w, v)))
    if math.sqrt(dot(up, up)) <= tol:
        return True, 1.0, 0.0, 0.0, 1.0
    y, x = dot(w, cross(up, vp)), dot(up, vp)
    r = math.sqrt(x * x + y * y)
    if r == 0.0:  # v has no part normal to w: any angle, this one is 0
        return False, 1.0, 0.0, 0.0, 0.0
    return False, x / r, y / r, y, x


@njit(**INLINE)
def subproblem1_cs(w, u, v, tol):
    """:func:`subproblem1` with the angle's cosine and sine: (free, angle, cos, sin)."""
    free, c, s, y, x = subproblem1_raw(w, u, v, tol)
    return free, math.atan2(y, x), c, s


@njit(**INLINE)
def angle(value, y, x):
    """``value``, or when it is NaN (an angle not taken yet) ``atan2(y, x)``."""
    return value if value == value else math.atan2(y, x)


@njit(**INLINE)
def turn_bound(c, s, cr, sr):
    """A lower bound of (v - r)^2 over the 2 pi shifts of v, from the cosines and sines of v and
    r: with x = 1 - cos(v - r) in [0, 2], acos(1 - x)^2 >= 2 x + x^2 / 3 (equal to second order
    at 0, 5.3 against pi^2 at 2), less a margin for rounding."""
    x = 1.0 - (c * cr + s * sr)
    return x * (2.0 + x * (1.0 / 3.0)) - 1e-12


@njit(**INLINE)
def subproblem1(w, u, v, tol):
    """(free, angle) rotating vector u onto v about the unit axis w (Paden-Kahan subproblem 1).

    Only the parts normal to w count; ``free`` when u's part is shorter than ``tol``.
    """
    up = sub(u, scaled(w, dot(w, u)))
    vp = sub(v, scaled(w, dot(w, v)))
    if math.sqrt(dot(up, up)) <= tol:
        return True, 0.0
    return False, math.atan2(dot(w, cross(up, vp)), dot(up, vp))


# ---------------------------------------------------------------------- real roots of a quartic
@njit(**INLINE)
def horner(c, deg, x):
    f = c[deg]
    d = 0.0
    for i in range(deg - 1, -1, -1):
        d = d * x + f
        f = f * x + c[i]
    return f, d


@njit(**OPTIONS)
def bracketed_root(c, deg, lo, hi, flo):
    """The root of the polynomial in [lo, hi] (a sign change): Newton steps guarded by bisection."""
    x = 0.5 * (lo + hi)
    for _ in range(200):
        f, d = horner(c, deg, x)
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


@njit(**INLINE)
def quadratic_roots(a, b, c, out):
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


@njit(**OPTIONS)
def real_roots(c, deg, out):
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
    ncrit = quadratic_roots(d[2], d[1], d[0], crit)
    for k in range(deg - 3, -1, -1):
        d = derivs[k]
        dd = deg - k
        n = 0
        left = -bound
        fl, _ = horner(d, dd, left)
        for j in range(ncrit + 1):
            right = min(max(crit[j], -bound), bound) if j < ncrit else bound
            fr, _ = horner(d, dd, right)
            if (fl < 0.0) != (fr < 0.0) and fl != 0.0:
                roots[n] = bracketed_root(d, dd, left, right, fl)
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


@njit(**INLINE)
def tmul(a, b):
    """Product of two first-order trigonometric polynomials a0 + a1 cos + a2 sin, as
    (f0, f1c, f1s, f2c, f2s) of f0 + f1c cos + f1s sin + f2c cos 2x + f2s sin 2x."""
    return (a[0] * b[0] + 0.5 * (a[1] * b[1] + a[2] * b[2]), a[0] * b[1] + a[1] * b[0],
            a[0] * b[2] + a[2] * b[0], 0.5 * (a[1] * b[1] - a[2] * b[2]), 0.5 * (a[1] * b[2] + a[2] * b[1]))


@njit(**INLINE)
def teval(f, x):
    return f[0] + f[1] * math.cos(x) + f[2] * math.sin(x) + f[3] * math.cos(2 * x) + f[4] * math.sin(2 * x)


@njit(**OPTIONS)
def trig_roots(f, out):
    """Angles where the second-order trigonometric polynomial f vanishes; returns the count.

    With x = phi + 2 atan(t) it becomes a quartic in t whose leading coefficient is
    f(phi + pi); phi is chosen where |f(phi + pi)| is largest among eight samples, so the
    substitution does not lose a root at t = infinity.
    """
    best, phi = -1.0, 0.0
    for k in range(8):
        x = k * (math.pi / 4.0)
        v = abs(teval(f, x))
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
    n = real_roots(poly, 4, ts)
    for i in range(n):
        out[i] = phi + 2.0 * math.atan(ts[i])
    return n
