"""Forward kinematics of the plan, pose errors and Newton polishing of candidates (compiled).

Private (see ``_kernels``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.solve.analytic._plan import (
    INLINE,
    NO,
    OPTIONS,
    PL_M,
    PL_P,
    PL_PRISMATIC,
    PL_SCALE,
    PL_W,
    POLISH_ORIENTATION,
    POLISH_POSITION,
    POLISH_STEPS,
    ROTATION_TOLERANCE,
    YES,
)


# ---------------------------------------------------------------------- checking by FK
@njit(**INLINE)
def _advance(plan, k, qk, r, t):
    """The chain through joint k: (r, t, z, o), r the rotation (9-tuple, row-major) and t the
    translation (3-tuple) of E_1 ... E_k, and z, o joint k's axis and point as the joints
    before it have moved them (what the Jacobian's column k is made of)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    tx, ty, tz = t
    w0, w1, w2 = plan[PL_W + 3 * k], plan[PL_W + 3 * k + 1], plan[PL_W + 3 * k + 2]
    p0, p1, p2 = plan[PL_P + 3 * k], plan[PL_P + 3 * k + 1], plan[PL_P + 3 * k + 2]
    # The axis as it is now: direction R w, through R p + t.
    z = (r00 * w0 + r01 * w1 + r02 * w2, r10 * w0 + r11 * w1 + r12 * w2, r20 * w0 + r21 * w1 + r22 * w2)
    o = (r00 * p0 + r01 * p1 + r02 * p2 + tx, r10 * p0 + r11 * p1 + r12 * p2 + ty,
         r20 * p0 + r21 * p1 + r22 * p2 + tz)
    zx, zy, zz = z
    if plan[PL_PRISMATIC + k] != 0.0:
        return r, (tx + zx * qk, ty + zy * qk, tz + zz * qk), z, o
    # E_k rotates by q_k about the current axis: R <- Rot(z) R, t <- o + Rot(z) (t - o).
    c, s = math.cos(qk), math.sin(qk)
    v = 1.0 - c
    a00, a01, a02 = c + v * zx * zx, v * zx * zy - s * zz, v * zx * zz + s * zy
    a10, a11, a12 = v * zy * zx + s * zz, c + v * zy * zy, v * zy * zz - s * zx
    a20, a21, a22 = v * zz * zx - s * zy, v * zz * zy + s * zx, c + v * zz * zz
    r = (a00 * r00 + a01 * r10 + a02 * r20, a00 * r01 + a01 * r11 + a02 * r21, a00 * r02 + a01 * r12 + a02 * r22,
         a10 * r00 + a11 * r10 + a12 * r20, a10 * r01 + a11 * r11 + a12 * r21, a10 * r02 + a11 * r12 + a12 * r22,
         a20 * r00 + a21 * r10 + a22 * r20, a20 * r01 + a21 * r11 + a22 * r21, a20 * r02 + a21 * r12 + a22 * r22)
    dx, dy, dz = tx - o[0], ty - o[1], tz - o[2]
    t = (o[0] + a00 * dx + a01 * dy + a02 * dz, o[1] + a10 * dx + a11 * dy + a12 * dz,
         o[2] + a20 * dx + a21 * dy + a22 * dz)
    return r, t, z, o


@njit(**INLINE)
def _tool(plan, r, t):
    """The tool pose (R 9-tuple, t 3-tuple) of E_1 ... E_6 = (r, t): times M."""
    m = (plan[PL_M], plan[PL_M + 1], plan[PL_M + 2], plan[PL_M + 4], plan[PL_M + 5], plan[PL_M + 6],
         plan[PL_M + 8], plan[PL_M + 9], plan[PL_M + 10])
    R = (r[0] * m[0] + r[1] * m[3] + r[2] * m[6], r[0] * m[1] + r[1] * m[4] + r[2] * m[7],
         r[0] * m[2] + r[1] * m[5] + r[2] * m[8],
         r[3] * m[0] + r[4] * m[3] + r[5] * m[6], r[3] * m[1] + r[4] * m[4] + r[5] * m[7],
         r[3] * m[2] + r[4] * m[5] + r[5] * m[8],
         r[6] * m[0] + r[7] * m[3] + r[8] * m[6], r[6] * m[1] + r[7] * m[4] + r[8] * m[7],
         r[6] * m[2] + r[7] * m[5] + r[8] * m[8])
    mx, my, mz = plan[PL_M + 3], plan[PL_M + 7], plan[PL_M + 11]
    return R, (r[0] * mx + r[1] * my + r[2] * mz + t[0], r[3] * mx + r[4] * my + r[5] * mz + t[1],
               r[6] * mx + r[7] * my + r[8] * mz + t[2])


_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@njit(**OPTIONS)
def fk_pose(plan, q):
    """Tool pose of T(q) = E_1 ... E_6 M as (R 9-tuple row-major, t 3-tuple); allocates nothing."""
    r, t = _IDENTITY, (0.0, 0.0, 0.0)
    for k in range(6):
        r, t, _, _ = _advance(plan, k, q[k], r, t)
    return _tool(plan, r, t)


@njit(**OPTIONS)
def fk(plan, q, R, t, J, with_jacobian):
    """Tool pose (R, t) of T(q) = E_1 ... E_6 M; with ``with_jacobian`` also J (6, 6),
    rows [linear; angular] in the world frame, as :meth:`kinverse.Robot.jacobian`."""
    r, tr = _IDENTITY, (0.0, 0.0, 0.0)
    for k in range(6):
        r, tr, z, o = _advance(plan, k, q[k], r, tr)
        if with_jacobian:
            J[3, k], J[4, k], J[5, k] = z  # linear rows filled once the tool is known
            J[0, k], J[1, k], J[2, k] = o
    Rt, tt = _tool(plan, r, tr)
    for i in range(3):
        R[i, 0], R[i, 1], R[i, 2] = Rt[3 * i], Rt[3 * i + 1], Rt[3 * i + 2]
        t[i] = tt[i]
    if with_jacobian:
        for k in range(6):
            zx, zy, zz = J[3, k], J[4, k], J[5, k]
            if plan[PL_PRISMATIC + k] != 0.0:
                J[0, k], J[1, k], J[2, k] = zx, zy, zz
                J[3, k], J[4, k], J[5, k] = 0.0, 0.0, 0.0
            else:
                dx, dy, dz = t[0] - J[0, k], t[1] - J[1, k], t[2] - J[2, k]
                J[0, k], J[1, k], J[2, k] = zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx


@njit(**INLINE)
def pose_error_values(T, R, t):
    """(|dp| [m], angle [rad], dp 3-tuple, rotation vector 3-tuple) of the target T against the
    pose (R 9-tuple, t 3-tuple): dp = p_d - p, the rotation vector that of R_d R^T."""
    dp = (T[0, 3] - t[0], T[1, 3] - t[1], T[2, 3] - t[2])
    # A = R_d R^T: only its trace and skew part are needed.
    a = (T[0, 0] * R[0] + T[0, 1] * R[1] + T[0, 2] * R[2], T[0, 0] * R[3] + T[0, 1] * R[4] + T[0, 2] * R[5],
         T[0, 0] * R[6] + T[0, 1] * R[7] + T[0, 2] * R[8],
         T[1, 0] * R[0] + T[1, 1] * R[1] + T[1, 2] * R[2], T[1, 0] * R[3] + T[1, 1] * R[4] + T[1, 2] * R[5],
         T[1, 0] * R[6] + T[1, 1] * R[7] + T[1, 2] * R[8],
         T[2, 0] * R[0] + T[2, 1] * R[1] + T[2, 2] * R[2], T[2, 0] * R[3] + T[2, 1] * R[4] + T[2, 2] * R[5],
         T[2, 0] * R[6] + T[2, 1] * R[7] + T[2, 2] * R[8])
    vx, vy, vz = a[7] - a[5], a[2] - a[6], a[3] - a[1]
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    cos = 0.5 * (a[0] + a[4] + a[8] - 1.0)
    angle = math.atan2(s, cos)
    k = 0.5 if s < 1e-12 else angle / (2.0 * s)
    return (math.sqrt(dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]), angle, dp, (k * vx, k * vy, k * vz))


@njit(**OPTIONS)
def pose_error(T, R, t, e):
    """e (6,) = [p_d - p; rotation vector of R_d R^T]; returns (|dp| [m], angle [rad])."""
    Rt = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    ep, eo, dp, rv = pose_error_values(T, Rt, (t[0], t[1], t[2]))
    e[0], e[1], e[2] = dp
    e[3], e[4], e[5] = rv
    return ep, eo


@njit(**OPTIONS)
def errors(plan, T, q):
    """(position [m], orientation [rad]) errors of q against T, by the plan's FK; allocates nothing."""
    R, t = fk_pose(plan, q)
    ep, eo, _, _ = pose_error_values(T, R, t)
    return ep, eo


@njit(**OPTIONS)
def tool_errors(plan, T, q):
    """:func:`errors` at the tool of a reversed plan: q (6,) of the reversed chain, T the tool
    pose (4, 4) itself (the plan's FK gives T(q)^-1; its inverse is compared with T)."""
    r, u = fk_pose(plan, q)
    R = (r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8])  # R^T
    t = (-(R[0] * u[0] + R[1] * u[1] + R[2] * u[2]), -(R[3] * u[0] + R[4] * u[1] + R[5] * u[2]),
         -(R[6] * u[0] + R[7] * u[1] + R[8] * u[2]))
    ep, eo, _, _ = pose_error_values(T, R, t)
    return ep, eo


@njit(**OPTIONS)
def invert_into(T, out):
    """out (4, 4) = T^-1 of a rigid transform T (4, 4)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = T[j, i]
        out[i, 3] = -(T[0, i] * T[0, 3] + T[1, i] * T[1, 3] + T[2, i] * T[2, 3])
        out[3, i] = 0.0
    out[3, 3] = 1.0


@njit(**OPTIONS)
def check(plan, T, q, R, t, J, e, A, polish):
    """Pose errors (position [m], orientation [rad]) of q, after Newton polishing when asked."""
    scale = plan[PL_SCALE]
    ep, eo = errors(plan, T, q)  # R, t, J, e, A are work arrays of the polishing only
    if not polish:
        return ep, eo
    for _ in range(POLISH_STEPS):
        if (ep <= POLISH_POSITION * scale and eo <= POLISH_ORIENTATION) or eo > 0.1 or ep > 0.1 * scale:
            break
        fk(plan, q, R, t, J, YES)
        ep, eo = pose_error(T, R, t, e)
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
        fk(plan, trial, R, t, J, NO)
        tp, to = pose_error(T, R, t, e)
        if tp + to * scale >= ep + eo * scale:
            break
        q[:] = trial
        ep, eo = tp, to
    return ep, eo


@njit(**INLINE)
def rigid(T):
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
            if abs(s - (1.0 if i == j else 0.0)) > ROTATION_TOLERANCE:
                return False
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return det > 0.0
