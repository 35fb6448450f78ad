"""Forward kinematics of the plan, pose errors and Newton polishing of candidates (compiled).

Private (see ``_kernels``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.solve.analytic._plan import (
    INLINE,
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
)


# ---------------------------------------------------------------------- checking by FK
@njit(**OPTIONS)
def fk(plan, q, R, t, J, with_jacobian):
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


@njit(**OPTIONS)
def pose_error(T, R, t, e):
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


@njit(**OPTIONS)
def check(plan, T, q, R, t, J, e, A, polish):
    """Pose errors (position [m], orientation [rad]) of q, after Newton polishing when asked."""
    scale = plan[PL_SCALE]
    fk(plan, q, R, t, J, False)
    ep, eo = pose_error(T, R, t, e)
    if not polish:
        return ep, eo
    for _ in range(POLISH_STEPS):
        if (ep <= POLISH_POSITION * scale and eo <= POLISH_ORIENTATION) or eo > 0.1 or ep > 0.1 * scale:
            break
        fk(plan, q, R, t, J, True)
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
        fk(plan, trial, R, t, J, False)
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
