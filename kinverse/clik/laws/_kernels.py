"""Compiled primitives of the control laws and of their null-space terms (private).

One implementation of each law: the Python steps of :mod:`kinverse.clik.laws` call these
kernels, and so does the compiled loop (:mod:`kinverse.clik._loop_kernels`), so the step
API, ``track`` and ``converge`` run the same arithmetic. The parameters each law packs
for the loop are named in its own module (``transpose.py``, ``pseudo_inverse.py``,
``damped.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.model import _kernels

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(**_OPTIONS)
def fk_jacobian(chain, q, T, J):
    """:func:`kinverse.model._kernels.fk_jacobian` as a function of its own, not inlined.

    The model's walk is inlined wherever it is called; the loop cores and the manipulability
    gradient call this one instead, so a process compiles the walk once for them all.
    """
    return _kernels.fk_jacobian(chain, q, T, J)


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
    # Largest first: a stable insertion sort of -norms, NaN last (np.argsort's order for at
    # most six values, without compiling numba's general sort).
    order = np.empty(r, dtype=np.int64)
    for i in range(r):
        k = i
        v = -norms[i]
        while k > 0:
            w = -norms[order[k - 1]]
            if not (v < w or (w != w and v == v)):
                break
            order[k] = order[k - 1]
            k -= 1
        order[k] = i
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
def joint_limit_gradient(q, lower, upper, gain, out):
    """out += gain * grad w, w = -1/(2n) Σ ((q_i - q̄_i)/(q_iM - q_im))² (Liégeois 1977).

    Joints without two finite limits do not contribute.
    """
    n = q.shape[0]
    for i in range(n):
        lo, hi = lower[i], upper[i]
        if math.isfinite(lo) and math.isfinite(hi):
            span = hi - lo
            out[i] += gain * (-(q[i] - 0.5 * (lo + hi)) / (span * span)) / n


@njit(**_OPTIONS)
def _weighted_rows(J, weights, Jt):
    """Jt (m, n) = the rows of J (6, n) of positive weight, times the weight; returns m."""
    m = 0
    for r in range(6):
        if weights[r] != 0.0:
            for i in range(J.shape[1]):
                Jt[m, i] = weights[r] * J[r, i]
            m += 1
    return m


@njit(**_OPTIONS)
def _manipulability(Jt):
    m, n = Jt.shape
    if m > n:
        return 0.0
    U, S, V = np.empty((m, m)), np.empty(m), np.empty((n, m))
    small_svd(Jt, U, S, V)
    w = 1.0
    for j in range(m):
        w *= S[j]
    return w


@njit(**_OPTIONS)
def manipulability_gradient(chain, q, J, weights, gain, out):
    """out += gain * ∂w/∂q, w = Π σ_j of the weighted task rows of the geometric Jacobian J (6, n).

    ∂w/∂q_i = w Σ_rk A_rk ∂Jt_rk/∂q_i with A = (Jt Jtᵀ)⁻¹ Jt = U S⁻¹ Vᵀ and ∂J/∂q_i from
    the cross products of the columns (see ``jacobian_derivative`` in
    :mod:`kinverse.clik.laws.null_space`); near a singularity, where A does not exist,
    a central difference of w with step 1e-6.
    """
    n = q.shape[0]
    m = 0
    for r in range(6):
        if weights[r] != 0.0:
            m += 1
    rows = np.empty(m, np.int64)
    m = 0
    for r in range(6):
        if weights[r] != 0.0:
            rows[m] = r
            m += 1
    Jt = np.empty((m, n))
    _weighted_rows(J, weights, Jt)
    singular = m > n
    if not singular:
        U, S, V = np.empty((m, m)), np.empty(m), np.empty((n, m))
        small_svd(Jt, U, S, V)
        singular = S[m - 1] < 1e-9 * max(S[0], 1e-300)
    if singular:
        h = 1e-6
        T = np.empty((4, 4))
        Jh = np.empty((6, n))
        qh = q.copy()
        for i in range(n):
            qh[i] = q[i] + h
            fk_jacobian(chain, qh, T, Jh)
            _weighted_rows(Jh, weights, Jt)
            wp = _manipulability(Jt)
            qh[i] = q[i] - h
            fk_jacobian(chain, qh, T, Jh)
            _weighted_rows(Jh, weights, Jt)
            wm = _manipulability(Jt)
            qh[i] = q[i]
            out[i] += gain * (wp - wm) / (2.0 * h)
        return
    w = 1.0
    for j in range(m):
        w *= S[j]
    A = np.zeros((m, n))
    for j in range(m):
        for a in range(m):
            for k in range(n):
                A[a, k] += U[a, j] * V[k, j] / S[j]
    d = np.empty(6)
    for i in range(n):
        g = 0.0
        for k in range(n):
            # dJ[i, :, k]: i < k: [w_i x v_k; w_i x w_k]; i >= k: [w_k x v_i; 0].
            if i < k:
                a0, a1, a2 = J[3, i], J[4, i], J[5, i]
                b0, b1, b2 = J[0, k], J[1, k], J[2, k]
                c0, c1, c2 = J[3, k], J[4, k], J[5, k]
                d[3] = a1 * c2 - a2 * c1
                d[4] = a2 * c0 - a0 * c2
                d[5] = a0 * c1 - a1 * c0
            else:
                a0, a1, a2 = J[3, k], J[4, k], J[5, k]
                b0, b1, b2 = J[0, i], J[1, i], J[2, i]
                d[3] = 0.0
                d[4] = 0.0
                d[5] = 0.0
            d[0] = a1 * b2 - a2 * b1
            d[1] = a2 * b0 - a0 * b2
            d[2] = a0 * b1 - a1 * b0
            for a in range(m):
                r = rows[a]
                g += A[a, k] * weights[r] * d[r]
        out[i] += gain * w * g
