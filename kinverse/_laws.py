"""Compiled kernels of the Jacobian-transpose laws and of the closed loop around them.

Private: the public entry points are :class:`kinverse.JacobianTranspose`,
:func:`kinverse.track`, :func:`kinverse.converge` and :class:`kinverse.ClosedLoop`.
There is one implementation of the transpose law, :func:`transpose_law`; the Python
controller calls it, and so do the fused step (:func:`transpose_step`) and the loops
(:func:`transpose_track`, :func:`transpose_converge`), so the step API and ``track``
run the same code.

The loop kernels take a row task as a weight per pose row (0 = not controlled): the
weighted full Jacobian diag(w) J (6, n) has zero rows where the task has none, so
Jᵀ e, the column norms and J Jᵀ are those of the task Jacobian.

``cfg`` packs the loop parameters into one array, because every array argument costs
numba's dispatcher about 0.1 us::

    cfg[0]  robust (1.0) or plain (0.0) gains        cfg[1]  threshold eps
    cfg[2]  feed-forward (1.0) or not                cfg[3]  sampling time T [s]
    cfg[4]  clamp to the limits (1.0) or not         cfg[5:11]  task row weights (6,)
    cfg[11:11+n]  gains k_i    cfg[11+n:11+2n]  lower limits    cfg[11+2n:11+3n]  upper limits
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import _kernels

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
    transpose_law(J, e6, x6, cfg[0] != 0.0, cfg[1], cfg[2] != 0.0,
                  cfg[CFG_GAINS:CFG_GAINS + n], qdot, applied)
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
