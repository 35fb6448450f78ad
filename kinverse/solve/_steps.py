"""The pieces of one Levenberg-Marquardt step, compiled: task error, damped solve, limit wrap.

Private, used by :mod:`kinverse.solve._lm`. The task error and its Jacobian follow the
pose error of :mod:`kinverse.clik.tasks` (rows [linear; angular], weighted); the step is
dq = (J^T J + damping I)^-1 J^T e solved by Cholesky.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.model._kernels import rotation_log
from kinverse.solve._restarts import OPTIONS as _OPTIONS


@njit(**_OPTIONS)
def is_rigid(T, tolerance):
    """Whether T (4, 4) is finite with last row (0, 0, 0, 1) and |R R^T - I| <= tolerance."""
    for i in range(4):
        for j in range(4):
            v = T[i, j]
            if not math.isfinite(v):
                return False
    if abs(T[3, 0]) > 1e-12 or abs(T[3, 1]) > 1e-12 or abs(T[3, 2]) > 1e-12 or abs(T[3, 3] - 1.0) > 1e-12:
        return False
    for i in range(3):
        for j in range(3):
            d = T[i, 0] * T[j, 0] + T[i, 1] * T[j, 1] + T[i, 2] * T[j, 2]
            if i == j:
                d -= 1.0
            if abs(d) > tolerance:
                return False
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
           - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    return det > 0.0


@njit(**_OPTIONS)
def first_bad_pose(targets, tolerance):
    """Index of the first target (N, 4, 4) that is not a rigid transform, or -1."""
    for k in range(targets.shape[0]):
        if not is_rigid(targets[k], tolerance):
            return k
    return -1


@njit(**_OPTIONS)
def task_error(T_d, T, J, task, e, R, out2):
    """Weighted task error into e (6,), J (6, n) turned in place into the task Jacobian; returns E.

    Row tasks: e = w * [p_d - p; log(R_d R^T)], J <- w * J (rows of weight 0 drop out).
    Axis task: the angular rows are e_a = a x a_d with Jacobian -S(a_d) S(a) J_w.
    out2 = (norm of the selected position rows [m], norm of the selected rotation rows
    or the axis misalignment angle [rad]).
    """
    n = J.shape[1]
    e[0] = T_d[0, 3] - T[0, 3]
    e[1] = T_d[1, 3] - T[1, 3]
    e[2] = T_d[2, 3] - T[2, 3]
    axis = int(task[6])
    if axis < 0:
        if task[3] > 0.0 or task[4] > 0.0 or task[5] > 0.0:
            for i in range(3):
                for j in range(3):
                    R[i, j] = T_d[i, 0] * T[j, 0] + T_d[i, 1] * T[j, 1] + T_d[i, 2] * T[j, 2]
            rotation_log(R, e[3:])
        else:
            e[3] = e[4] = e[5] = 0.0
        s = 0.0
        for r in range(3, 6):
            if task[r] > 0.0:
                s += e[r] * e[r]
        out2[1] = math.sqrt(s)
    else:
        ax, ay, az = T[0, axis], T[1, axis], T[2, axis]
        dx, dy, dz = T_d[0, axis], T_d[1, axis], T_d[2, axis]
        cx = ay * dz - az * dy
        cy = az * dx - ax * dz
        cz = ax * dy - ay * dx
        e[3], e[4], e[5] = cx, cy, cz
        # -S(a_d) S(a) = (a_d . a) I - a a_d^T
        dot = ax * dx + ay * dy + az * dz
        for c in range(n):
            wx, wy, wz = J[3, c], J[4, c], J[5, c]
            dw = dx * wx + dy * wy + dz * wz
            J[3, c] = dot * wx - ax * dw
            J[4, c] = dot * wy - ay * dw
            J[5, c] = dot * wz - az * dw
        out2[1] = math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), dot)
    s = 0.0
    for r in range(3):
        if task[r] > 0.0:
            s += e[r] * e[r]
    out2[0] = math.sqrt(s)
    E = 0.0
    for r in range(6):
        w = task[r]
        if w != 1.0:
            e[r] *= w
            for c in range(n):
                J[r, c] *= w
        E += e[r] * e[r]
    return 0.5 * E


@njit(**_OPTIONS)
def _normal_equations(J, e, damping, A, g):
    """g = J^T e (n,) and the lower triangle of A = J^T J + damping I (n, n)."""
    n = J.shape[1]
    for i in range(n):
        s = 0.0
        for r in range(6):
            s += J[r, i] * e[r]
        g[i] = s
        for j in range(i + 1):
            s = 0.0
            for r in range(6):
                s += J[r, i] * J[r, j]
            A[i, j] = s
        A[i, i] += damping


@njit(**_OPTIONS)
def cholesky_solve(A, g, dq):
    """dq = A^-1 g from the lower triangle of A (n, n), factored in place; False if not positive definite.

    Shared by the single-frame and the multi-frame LM steps.
    """
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not (s > 0.0):
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / d
    for i in range(n):
        t = g[i]
        for k in range(i):
            t -= A[i, k] * dq[k]
        dq[i] = t / A[i, i]
    for i in range(n - 1, -1, -1):
        t = dq[i]
        for k in range(i + 1, n):
            t -= A[k, i] * dq[k]
        dq[i] = t / A[i, i]
    return True


@njit(**_OPTIONS)
def lm_step(J, e, damping, A, g, dq):
    """dq = (J^T J + damping I)^-1 J^T e by Cholesky; False if A is not positive definite."""
    _normal_equations(J, e, damping, A, g)
    return cholesky_solve(A, g, dq)


@njit(**_OPTIONS)
def bounded_step(J, e, damping, A, g, dq, q, limits):
    """The LM step restricted to the joints free to move: q + dq stays within the limits.

    An active set in the manner of Bertsekas' (1982) projected Newton method: a joint on
    a limit whose descent direction g_j = (J^T e)_j points out of the box is held
    (dq_j = 0) and the step is solved over the others, so they compensate for it instead
    of the step being cut afterwards; every joint is then clipped into the box (a free
    joint may still cross a limit within the step). Plain clipping of the free step
    (what ``P_PROJECT`` did before) lets a joint held on a limit distort every step of
    the others; holding it keeps them on the Gauss-Newton direction of the reduced problem.

    Returns (ok, clipped): ok False if the reduced A is not positive definite, clipped
    whether any joint was held or clipped onto a limit (q is updated in place).
    """
    n = q.shape[0]
    _normal_equations(J, e, damping, A, g)
    held = False
    for j in range(n):
        if (q[j] >= limits[1, j] and g[j] > 0.0) or (q[j] <= limits[0, j] and g[j] < 0.0):
            # Decouple joint j: its row and column become the identity, its right-hand side 0.
            held = True
            g[j] = 0.0
            for k in range(j):
                A[j, k] = 0.0
            for i in range(j + 1, n):
                A[i, j] = 0.0
            A[j, j] = 1.0
    if not cholesky_solve(A, g, dq):
        return False, held
    for j in range(n):
        v = q[j] + dq[j]
        if v < limits[0, j]:
            v = limits[0, j]
            held = True
        elif v > limits[1, j]:
            v = limits[1, j]
            held = True
        q[j] = v
    return True, held


@njit(**_OPTIONS)
def wrap_into_limits(q, limits, prismatic, q_out):
    """q_out = q with revolute joints shifted by whole turns into their limits where they fit.

    Returns the largest distance of q_out outside the limits, 0.0 when within them.
    """
    worst = 0.0
    for j in range(q.shape[0]):
        v = q[j]
        lo = limits[0, j]
        hi = limits[1, j]
        if (v < lo or v > hi) and not prismatic[j] and lo > -math.inf:
            turned = lo + (v - lo) % (2.0 * math.pi)
            if turned <= hi:
                v = turned
        if v < lo:
            worst = max(worst, lo - v)
        elif v > hi:
            worst = max(worst, v - hi)
        q_out[j] = v
    return worst


@njit(**_OPTIONS)
def jump_box(start, jump, limits, box):
    """box (2, n) = the limits intersected with start -+ jump, rounded inwards so |q - start| <= jump holds exactly."""
    for j in range(start.shape[0]):
        lo = start[j] - jump[j]
        hi = start[j] + jump[j]
        while start[j] - lo > jump[j]:
            lo = np.nextafter(lo, math.inf)
        while hi - start[j] > jump[j]:
            hi = np.nextafter(hi, -math.inf)
        box[0, j] = max(limits[0, j], lo)
        box[1, j] = min(limits[1, j], hi)
