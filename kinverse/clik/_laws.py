"""Compiled kernels of the control laws and of the closed loop around them.

Private: the public entry points are :class:`kinverse.JacobianTranspose`,
:class:`kinverse.PseudoInverse`, :class:`kinverse.DampedLeastSquares`,
:func:`kinverse.track`, :func:`kinverse.converge` and :class:`kinverse.ClosedLoop`.
There is one implementation of each law (:func:`transpose_law`, :func:`pinv_law`,
:func:`dls_law`); the Python controllers call them, and so do the fused step
(:func:`transpose_step`) and the loops (:func:`transpose_track`,
:func:`transpose_converge`, which despite their names run any of the three laws), so
the step API and ``track`` run the same code.

The loop kernels take a row task as a weight per pose row (0 = not controlled): the
weighted full Jacobian diag(w) J (6, n) has zero rows where the task has none, so
Jᵀ e, the column norms and J Jᵀ are those of the task Jacobian.

``cfg`` packs the loop parameters into one array, because every array argument costs
numba's dispatcher about 0.1 us::

    cfg[0]  robust (1.0) or plain (0.0) gains        cfg[1]  threshold eps
    cfg[2]  feed-forward (1.0) or not                cfg[3]  sampling time T [s]
    cfg[4]  clamp to the limits (1.0) or not         cfg[5:11]  task row weights (6,)
    cfg[11:11+n]  gains k_i    cfg[11+n:11+2n]  lower limits    cfg[11+2n:11+3n]  upper limits
    cfg[11+3n]  law: 0 transpose, 1 pseudo-inverse, 2 damped least squares
    cfg[12+3n]  damping rule (0 constant, 1 manipulability, 2 singular value)
    cfg[13+3n]  damping    cfg[14+3n]  rcond (pseudo-inverse) or DLS threshold
    cfg[15+3n:21+3n]  task-row gains (6,) of the inverse family
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.model import _kernels

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: Offset of the gains in ``cfg``.
CFG_GAINS = 11


@njit(**_OPTIONS)
def transpose_law(J, e, xdot, robust, eps, feedforward, gains, qdot, applied):
    """q̇ = K Jᵀ e (Fig. 2.1), robust gains k_i / max(‖j_i‖, eps) (Eq. 2.3-2.4), optional feed-forward.

    The feed-forward term is alpha Jᵀ xdot with alpha = <xdot, J Jᵀ xdot> / ‖J Jᵀ xdot‖²
    (the exact line search of Buss 2004 applied to the desired velocity), capped at
    1 / eps² so that it cannot blow up near a singularity.

    Args:
        J: Task Jacobian (m, n).
        e: Task error (m,).
        xdot: Desired task velocity (m,), used only with feed-forward.
        robust: Normalize the gains by the column norms.
        eps: Threshold on the column norms (> 0).
        feedforward: Add the feed-forward term.
        gains: k_i (n,).
        qdot: Output (n,).
        applied: Output (n,), the gains actually applied.
    """
    m, n = J.shape
    alpha = 0.0
    if feedforward:
        for i in range(n):
            s = 0.0
            for r in range(m):
                s += J[r, i] * xdot[r]
            qdot[i] = s
        num = 0.0
        den = 0.0
        for r in range(m):
            v = 0.0
            for i in range(n):
                v += J[r, i] * qdot[i]
            num += xdot[r] * v
            den += v * v
        if den > 0.0 and num > 0.0:
            alpha = min(num / den, 1.0 / (eps * eps))
    for i in range(n):
        s = 0.0
        c2 = 0.0
        for r in range(m):
            s += J[r, i] * e[r]
            c2 += J[r, i] * J[r, i]
        k = gains[i]
        if robust:
            k = k / max(math.sqrt(c2), eps)
        applied[i] = k
        qdot[i] = alpha * qdot[i] + k * s if feedforward else k * s


@njit(**_OPTIONS)
def small_svd(J, U, S, V):
    """Thin SVD J = U diag(S) Vᵀ of a small (m, n) matrix by one-sided Jacobi (Hestenes 1958).

    Writes U (m, r), S (r,) sorted largest first and V (n, r), r = min(m, n). One-sided
    Jacobi gives every singular value to high relative accuracy and, for the at most
    six task rows here, is several times faster than LAPACK through numba.
    """
    m, n = J.shape
    wide = m <= n
    p = n if wide else m  # length of the vectors being orthogonalized
    r = m if wide else n  # their number
    # Row-major storage of the vectors (A[j] is the j-th), so the inner loops are contiguous.
    A = np.empty((r, p))
    W = np.zeros((r, r))
    d = np.zeros(r)  # squared norms, updated by each rotation instead of recomputed
    for j in range(r):
        for k in range(p):
            v = J[j, k] if wide else J[k, j]
            A[j, k] = v
            d[j] += v * v
        W[j, j] = 1.0
    for _sweep in range(60):
        rotated = False
        for i in range(r - 1):
            for j in range(i + 1, r):
                gamma = 0.0
                for k in range(p):
                    gamma += A[i, k] * A[j, k]
                if gamma == 0.0 or abs(gamma) <= 1e-15 * math.sqrt(d[i] * d[j]):
                    continue
                rotated = True
                zeta = (d[j] - d[i]) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for k in range(p):
                    ai, aj = A[i, k], A[j, k]
                    A[i, k] = c * ai - s * aj
                    A[j, k] = s * ai + c * aj
                for k in range(r):
                    wi, wj = W[i, k], W[j, k]
                    W[i, k] = c * wi - s * wj
                    W[j, k] = s * wi + c * wj
                d[i] -= t * gamma
                d[j] += t * gamma
        if not rotated:
            break
    norms = np.empty(r)
    for j in range(r):
        v = 0.0
        for k in range(p):
            v += A[j, k] * A[j, k]
        norms[j] = math.sqrt(v)
    order = np.argsort(-norms)
    for jj in range(r):
        j = order[jj]
        sj = norms[j]
        S[jj] = sj
        # The normalized vectors of A are one side's singular vectors, W's rows the other's.
        for k in range(p):
            a = A[j, k] / sj if sj > 0.0 else 0.0
            if wide:
                V[k, jj] = a
            else:
                U[k, jj] = a
        for k in range(r):
            if wide:
                U[k, jj] = W[j, k]
            else:
                V[k, jj] = W[j, k]


@njit(**_OPTIONS)
def pinv_law(J, e, xdot, gains, rcond, q0dot, has_null, qdot):
    """q̇ = J†(ẋ̂ + K e) + (I - J†J) q̇0 (Eq. 1.3), J† from the SVD.

    Singular values at or below rcond * σ_max count as zero (numpy.linalg.pinv's rule),
    so the projector I - J†J = I - V_r V_rᵀ over the kept right singular vectors V_r.

    Args:
        J: Task Jacobian (m, n), C-contiguous. e, xdot, gains: (m,). rcond: cut-off.
        q0dot: (n,) null-space velocity, used when has_null. qdot: output (n,).
    """
    m, n = J.shape
    r = min(m, n)
    U, S, V = np.empty((m, r)), np.empty(r), np.empty((n, r))
    small_svd(J, U, S, V)
    cut = rcond * S[0] if r > 0 else 0.0
    for i in range(n):
        qdot[i] = 0.0
    for j in range(r):
        if S[j] <= cut or S[j] == 0.0:
            continue
        c = 0.0
        for a in range(m):
            c += U[a, j] * (xdot[a] + gains[a] * e[a])
        c /= S[j]
        for i in range(n):
            qdot[i] += V[i, j] * c
    if has_null:
        for i in range(n):
            qdot[i] += q0dot[i]
        for j in range(r):
            if S[j] <= cut or S[j] == 0.0:
                continue
            c = 0.0
            for i in range(n):
                c += V[i, j] * q0dot[i]
            for i in range(n):
                qdot[i] -= V[i, j] * c


@njit(**_OPTIONS)
def dls_damping(S, m, n, rule, damping, threshold):
    """λ² from the singular values S (largest first) of an (m, n) task Jacobian.

    rule 0: λ² = damping (Wampler 1986); 1: damping (1 - w/w0)² for w = Π σ < w0
    (Nakamura and Hanafusa 1986); 2: (1 - (σ_min/eps)²) damping for σ_min < eps
    (Chiaverini 1997). With more rows than joints, w = σ_min = 0.
    """
    if rule == 0:
        return damping
    if rule == 1:
        w = 0.0
        if m <= n:
            w = 1.0
            for j in range(m):
                w *= S[j]
        return damping * (1.0 - w / threshold) ** 2 if w < threshold else 0.0
    s_min = S[m - 1] if m <= n else 0.0
    return damping * (1.0 - (s_min / threshold) ** 2) if s_min < threshold else 0.0


@njit(**_OPTIONS)
def dls_law(J, e, xdot, gains, rule, damping, threshold, m_task, qdot):
    """q̇ = Jᵀ(J Jᵀ + λ² I)⁻¹(ẋ̂ + K e) = Σ_j v_j σ_j / (σ_j² + λ²) u_jᵀ(ẋ̂ + K e); returns λ².

    The SVD form equals the damped inverse for λ > 0 and is the minimum-norm
    least-squares solution when the rule gives λ = 0 at an exact singularity.
    m_task is the number of task rows (J may carry zero rows for unselected ones).
    """
    m, n = J.shape
    r = min(m, n)
    U, S, V = np.empty((m, r)), np.empty(r), np.empty((n, r))
    small_svd(J, U, S, V)
    lam2 = dls_damping(S, m_task, n, rule, damping, threshold)
    # Undamped (λ = 0) at an exact singularity this is the least-squares solution; singular
    # values at rounding level (numpy.linalg.lstsq's default cut-off) are zero.
    cut = max(m, n) * 2.220446049250313e-16 * S[0] if r > 0 else 0.0
    for i in range(n):
        qdot[i] = 0.0
    for j in range(r):
        den = S[j] * S[j] + lam2
        if S[j] <= cut or den <= 0.0:
            continue
        c = 0.0
        for a in range(m):
            c += U[a, j] * (xdot[a] + gains[a] * e[a])
        c *= S[j] / den
        for i in range(n):
            qdot[i] += V[i, j] * c
    return lam2


@njit(**_OPTIONS)
def _core(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """One step of the loop: e = x̂ - f(q), q̇ = law, q_next = q + T q̇ (clamped); False on non-finite."""
    n = q.shape[0]
    if not _kernels.fk_jacobian(chain, q, T, J):
        return False
    has_orientation = cfg[8] != 0.0 or cfg[9] != 0.0 or cfg[10] != 0.0
    if has_orientation:
        _kernels.pose_error(T_d, T, e6)
    else:
        e6[0] = T_d[0, 3] - T[0, 3]
        e6[1] = T_d[1, 3] - T[1, 3]
        e6[2] = T_d[2, 3] - T[2, 3]
        e6[3] = 0.0
        e6[4] = 0.0
        e6[5] = 0.0
    for r in range(6):
        w = cfg[5 + r]
        e6[r] *= w
        x6[r] = w * twist[r]
        for i in range(n):
            J[r, i] *= w
    base = CFG_GAINS + 3 * n
    law = cfg[base]
    if law == 0.0:
        transpose_law(J, e6, x6, cfg[0] != 0.0, cfg[1], cfg[2] != 0.0,
                      cfg[CFG_GAINS:CFG_GAINS + n], qdot, applied)
    else:
        task_gains = cfg[base + 4:base + 10]
        if law == 1.0:
            pinv_law(J, e6, x6, task_gains, cfg[base + 3], qdot, False, qdot)
        else:
            m_task = 0
            for r in range(6):
                if cfg[5 + r] != 0.0:
                    m_task += 1
            dls_law(J, e6, x6, task_gains, int(cfg[base + 1]), cfg[base + 2], cfg[base + 3], m_task, qdot)
        for i in range(n):
            applied[i] = 0.0
    clamp = cfg[4] != 0.0
    ok = True
    for i in range(n):
        v = q[i] + dt * qdot[i]
        if clamp:
            lo = cfg[CFG_GAINS + n + i]
            hi = cfg[CFG_GAINS + 2 * n + i]
            if v < lo:
                v = lo
            elif v > hi:
                v = hi
            # The recorded rate is the one applied, so q_next = q + T q̇ holds exactly.
            qdot[i] = (v - q[i]) / dt
        q_next[i] = v
        if not (v == v) or v == math.inf or v == -math.inf:
            ok = False
    return ok


@njit(**_OPTIONS)
def transpose_step(chain, cfg, q, T_d, twist, out):
    """The step API: out[:n] = q̇, out[n:2n] = q_next, out[2n:3n] = applied gains, out[3n:3n+6] = e.

    Returns False when q or the result is not finite.
    """
    n = q.shape[0]
    T = np.empty((4, 4))
    J = np.empty((6, n))
    x6 = np.empty(6)
    return _core(chain, cfg, q, T_d, twist, cfg[3], T, J, out[3 * n:3 * n + 6], x6,
                 out[:n], out[n:2 * n], out[2 * n:3 * n])


@njit(**_OPTIONS)
def transpose_track(chain, cfg, T_d, twists, dts, Q, QD, G, E6, bound):
    """The loop of :func:`kinverse.track` for the transpose family, from Q[0].

    Args:
        T_d: Desired poses (N, 4, 4); twists (N, 6); dts (N,) the step after each sample.
        Q, QD, G: Outputs (N, n): q (Q[0] is the start), q̇, applied gains.
        E6: Output (N, 6), weighted error rows.
        bound: Error norm beyond which the run has diverged.

    Returns:
        -1 when every step ran, else the step k at which the run diverged (non-finite
        values or ‖e_k‖ > bound); rows from k on are not valid.
    """
    N, n = Q.shape
    T = np.empty((4, 4))
    J = np.empty((6, n))
    x6 = np.empty(6)
    q_next = np.empty(n)
    for k in range(N):
        ok = _core(chain, cfg, Q[k], T_d[k], twists[k], dts[k], T, J, E6[k], x6, QD[k], q_next, G[k])
        s = 0.0
        for r in range(6):
            s += E6[k, r] * E6[k, r]
        if not ok or not (math.sqrt(s) <= bound):
            return k
        if k + 1 < N:
            Q[k + 1, :] = q_next
    return -1


@njit(**_OPTIONS)
def transpose_converge(chain, cfg, T_d, Q, QD, G, E6, start, stop, tolerance, bound):
    """Iterations start..stop-1 of :func:`kinverse.converge` toward a constant target T_d.

    Q[start] holds the current q. Returns (status, k): status 0 converged at k
    (‖e_k‖ <= tolerance), 1 ran out of rows (k = stop), 2 diverged at k.
    """
    n = Q.shape[1]
    T = np.empty((4, 4))
    J = np.empty((6, n))
    x6 = np.empty(6)
    zero = np.zeros(6)
    q_next = np.empty(n)
    dt = cfg[3]
    for k in range(start, stop):
        ok = _core(chain, cfg, Q[k], T_d, zero, dt, T, J, E6[k], x6, QD[k], q_next, G[k])
        s = 0.0
        for r in range(6):
            s += E6[k, r] * E6[k, r]
        norm = math.sqrt(s)
        if not ok or not (norm <= bound):
            return 2, k
        if norm <= tolerance:
            return 0, k
        if k + 1 < Q.shape[0]:
            Q[k + 1, :] = q_next
    return 1, stop


@njit(**_OPTIONS)
def rotation_vectors(poses, out):
    """Rotation vectors (N, 3) of the rotations of poses (N, 4, 4), angle in [0, pi]."""
    for k in range(poses.shape[0]):
        _kernels.rotation_log(poses[k, :3, :3], out[k])
