"""Compiled closed loop: one step (:func:`core`) run by the step API and by the loop driver.

Private: the public entry points are :func:`kinverse.track`, :func:`kinverse.converge`
and :class:`kinverse.ClosedLoop`, whose driver is :mod:`kinverse.clik.loop`.

``cfg`` packs the loop's parameters into one array, because every array argument costs
numba's dispatcher about 0.1 us. Its layout is named here (``H_*``, the loop's header)
and, for the law's block, in the law's module (``P_*`` in
:mod:`kinverse.clik.laws.transpose`, ``pseudo_inverse``, ``damped``, ``two_stage``)::

    cfg[:HEADER]                     the header below
    cfg[lower_at(n):+n]              lower joint limits
    cfg[upper_at(n):+n]              upper joint limits
    cfg[speed_at(n):+n]              joint velocity limits
    cfg[law_at(n):]                  the law's block

The loop kernels take a row task as a weight per pose row (0 = not controlled): the
weighted full Jacobian diag(w) J (6, n) has zero rows where the task has none, so
Jᵀ e, the column norms and J Jᵀ are those of the task Jacobian. An axis task
(``H_AXIS`` >= 0) replaces the angular rows by the axis error a × a_d and its Jacobian
-S(a_d) S(a) J_w.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kinverse.clik.laws import _kernels as law_kernels
from kinverse.clik.laws import damped, pseudo_inverse, transpose, two_stage
from kinverse.model import _kernels

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

# The header of cfg.
H_DT = 0            # sampling time T [s]
H_CLAMP = 1         # 1.0: clamp q to the limits
H_WEIGHTS = 2       # (6,) task row weights
H_AXIS = 8          # -1 row task, else the tool axis (0, 1, 2) of an axis task
H_LAW = 9           # the law's code
H_M = 10            # number of task rows
H_NS_LIMIT = 11     # gain of the compiled joint-limit null-space term (0: none)
H_NS_MANIP = 12     # gain of the compiled manipulability-gradient term (0: none)
H_NS_WEIGHTS = 13   # (6,) row weights of the manipulability's task
H_SPEED = 19        # joint velocity policy: 0 none, 1 scale, 2 clip
HEADER = 20

#: Codes of the joint velocity policies (``H_SPEED``).
SPEED_POLICIES = {None: 0, "scale": 1, "clip": 2}


def lower_at(n: int) -> int:
    """Offset of the lower joint limits (n,)."""
    return HEADER


def upper_at(n: int) -> int:
    """Offset of the upper joint limits (n,)."""
    return HEADER + n


def speed_at(n: int) -> int:
    """Offset of the joint velocity limits (n,)."""
    return HEADER + 2 * n


def law_at(n: int) -> int:
    """Offset of the law's block."""
    return HEADER + 3 * n


@njit(inline="always", **_OPTIONS)
def _task_rows(cfg, T_d, T, twist, J, e6, x6):
    """e6, x6 and J (6, n), in place, weighted by the task: rows [position; orientation or axis]."""
    n = J.shape[1]
    axis = int(cfg[H_AXIS])
    e6[0] = T_d[0, 3] - T[0, 3]
    e6[1] = T_d[1, 3] - T[1, 3]
    e6[2] = T_d[2, 3] - T[2, 3]
    for r in range(3):
        x6[r] = twist[r]
    if axis >= 0:
        a0, a1, a2 = T[0, axis], T[1, axis], T[2, axis]
        d0, d1, d2 = T_d[0, axis], T_d[1, axis], T_d[2, axis]
        e6[3] = a1 * d2 - a2 * d1
        e6[4] = a2 * d0 - a0 * d2
        e6[5] = a0 * d1 - a1 * d0
        # ẋ of e_a for a fixed a: a × (ω_d × a_d).
        o0, o1, o2 = twist[3], twist[4], twist[5]
        c0, c1, c2 = o1 * d2 - o2 * d1, o2 * d0 - o0 * d2, o0 * d1 - o1 * d0
        x6[3] = a1 * c2 - a2 * c1
        x6[4] = a2 * c0 - a0 * c2
        x6[5] = a0 * c1 - a1 * c0
        for i in range(n):
            # -S(a_d) S(a) ω = -(a_d × (a × ω)).
            w0, w1, w2 = J[3, i], J[4, i], J[5, i]
            b0, b1, b2 = a1 * w2 - a2 * w1, a2 * w0 - a0 * w2, a0 * w1 - a1 * w0
            J[3, i] = -(d1 * b2 - d2 * b1)
            J[4, i] = -(d2 * b0 - d0 * b2)
            J[5, i] = -(d0 * b1 - d1 * b0)
    elif cfg[H_WEIGHTS + 3] != 0.0 or cfg[H_WEIGHTS + 4] != 0.0 or cfg[H_WEIGHTS + 5] != 0.0:
        _kernels.pose_error(T_d, T, e6)
        for r in range(3, 6):
            x6[r] = twist[r]
    else:
        for r in range(3, 6):
            e6[r] = 0.0
            x6[r] = 0.0
    for r in range(6):
        wr = cfg[H_WEIGHTS + r]
        e6[r] *= wr
        x6[r] *= wr
        for i in range(n):
            J[r, i] *= wr


@njit(inline="always", **_OPTIONS)
def _begin(chain, cfg, q, T_d, twist, T, J, e6, x6):
    """fk and J, then the task rows in place; False on a bad q."""
    if not _kernels.fk_jacobian(chain, q, T, J):
        return False
    _task_rows(cfg, T_d, T, twist, J, e6, x6)
    return True


@njit(inline="always", **_OPTIONS)
def _finish(cfg, q, dt, qdot, q_next):
    """The joint velocity policy on q̇, then q_next = q + T q̇ (clamped); False on non-finite values."""
    n = q.shape[0]
    policy = cfg[H_SPEED]
    if policy != 0.0:
        vmax = cfg[HEADER + 2 * n:HEADER + 3 * n]
        if policy == 1.0:
            s = 1.0
            for i in range(n):
                a = abs(qdot[i])
                if a > vmax[i]:
                    s = min(s, vmax[i] / a)
            if s < 1.0:
                for i in range(n):
                    qdot[i] *= s
        else:
            for i in range(n):
                if qdot[i] > vmax[i]:
                    qdot[i] = vmax[i]
                elif qdot[i] < -vmax[i]:
                    qdot[i] = -vmax[i]
    clamp = cfg[H_CLAMP] != 0.0
    ok = True
    for i in range(n):
        v = q[i] + dt * qdot[i]
        if clamp:
            lo = cfg[HEADER + i]
            hi = cfg[HEADER + n + i]
            if v < lo:
                v = lo
            elif v > hi:
                v = hi
            # The recorded rate is the one applied, so q_next = q + T q̇ holds exactly.
            qdot[i] = (v - q[i]) / dt
        q_next[i] = v
        if not math.isfinite(v):
            ok = False
    return ok


@njit(inline="always", **_OPTIONS)
def _task_gains_applied(cfg, at, n, applied):
    """The inverse family's gains are per task row: recorded as they are (rows beyond n as 0)."""
    for i in range(n):
        applied[i] = cfg[at + i] if i < 6 else 0.0


# One core per law (and per null-space variant of the pseudo-inverse), each with the
# signature core(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied) -> ok:
# one step e = x̂ - f(q), q̇ = the law, velocity policy, q_next = q + T q̇ (clamped). A run
# compiles only the core of its law (a kernel with every law inlined took a minute to compile).
# Each core is inlined into its law's step and run kernels: a run's loop is then optimized as
# one function (a called core cost the transpose loop about 50 ns, 9 %, per step).
@njit(inline="always", **_OPTIONS)
def core_transpose(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """The Jacobian-transpose family (block: :mod:`kinverse.clik.laws.transpose`)."""
    if not _begin(chain, cfg, q, T_d, twist, T, J, e6, x6):
        return False
    n = q.shape[0]
    at = HEADER + 3 * n
    g = at + transpose.P_GAINS
    law_kernels.transpose_law(J, e6, x6, cfg[at + transpose.P_ROBUST] != 0.0, cfg[at + transpose.P_THRESHOLD],
                              cfg[at + transpose.P_FEEDFORWARD] != 0.0, cfg[g:g + n], qdot, applied)
    return _finish(cfg, q, dt, qdot, q_next)


@njit(inline="always", **_OPTIONS)
def _pinv_tail(cfg, q, T_d, twist, dt, T, J, e6, x6, q0dot, has_null, qdot, q_next, applied):
    """The pseudo-inverse step after fk and the null-space velocity q0dot (used when has_null)."""
    n = q.shape[0]
    _task_rows(cfg, T_d, T, twist, J, e6, x6)
    at = HEADER + 3 * n
    g = at + pseudo_inverse.P_TASK_GAINS
    law_kernels.pinv_law(J, e6, x6, cfg[g:g + 6], cfg[at + pseudo_inverse.P_RCOND], q0dot, has_null, qdot)
    _task_gains_applied(cfg, g, n, applied)
    return _finish(cfg, q, dt, qdot, q_next)


@njit(inline="always", **_OPTIONS)
def core_pinv(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """The pseudo-inverse without a null-space term (block: :mod:`kinverse.clik.laws.pseudo_inverse`)."""
    if not _kernels.fk_jacobian(chain, q, T, J):
        return False
    return _pinv_tail(cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, False, qdot, q_next, applied)


@njit(inline="always", **_OPTIONS)
def core_pinv_limits(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """The pseudo-inverse with the joint-limit null-space term (gain ``H_NS_LIMIT``)."""
    if not _kernels.fk_jacobian(chain, q, T, J):
        return False
    n = q.shape[0]
    q0dot = np.zeros(n)
    law_kernels.joint_limit_gradient(q, cfg[HEADER:HEADER + n], cfg[HEADER + n:HEADER + 2 * n], cfg[H_NS_LIMIT],
                                     q0dot)
    return _pinv_tail(cfg, q, T_d, twist, dt, T, J, e6, x6, q0dot, True, qdot, q_next, applied)


@njit(inline="always", **_OPTIONS)
def core_pinv_null(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """The pseudo-inverse with the manipulability gradient, and the joint-limit term when its gain is set."""
    if not _kernels.fk_jacobian(chain, q, T, J):
        return False
    n = q.shape[0]
    q0dot = np.zeros(n)
    if cfg[H_NS_LIMIT] != 0.0:
        law_kernels.joint_limit_gradient(q, cfg[HEADER:HEADER + n], cfg[HEADER + n:HEADER + 2 * n],
                                         cfg[H_NS_LIMIT], q0dot)
    law_kernels.manipulability_gradient(chain, q, J, cfg[H_NS_WEIGHTS:H_NS_WEIGHTS + 6], cfg[H_NS_MANIP], q0dot)
    return _pinv_tail(cfg, q, T_d, twist, dt, T, J, e6, x6, q0dot, True, qdot, q_next, applied)


@njit(inline="always", **_OPTIONS)
def core_dls(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """Damped least squares (block: :mod:`kinverse.clik.laws.damped`)."""
    if not _begin(chain, cfg, q, T_d, twist, T, J, e6, x6):
        return False
    n = q.shape[0]
    at = HEADER + 3 * n
    g = at + damped.P_TASK_GAINS
    law_kernels.dls_law(J, e6, x6, cfg[g:g + 6], int(cfg[at + damped.P_RULE]), cfg[at + damped.P_DAMPING],
                        cfg[at + damped.P_THRESHOLD], int(cfg[H_M]), qdot)
    _task_gains_applied(cfg, g, n, applied)
    return _finish(cfg, q, dt, qdot, q_next)


@njit(inline="always", **_OPTIONS)
def core_two_stage(chain, cfg, q, T_d, twist, dt, T, J, e6, x6, qdot, q_next, applied):
    """The two-stage law (block: :mod:`kinverse.clik.laws.two_stage`); its stages take the geometric J."""
    if not _kernels.fk_jacobian(chain, q, T, J):
        return False
    n = q.shape[0]
    if not two_stage.step(cfg[HEADER + 3 * n:], T_d, T, twist, J, qdot, applied):
        return False
    _task_rows(cfg, T_d, T, twist, J, e6, x6)  # e6 is then the task's error
    return _finish(cfg, q, dt, qdot, q_next)


@njit(inline="always", **_OPTIONS)
def _step(core, chain, cfg, q, T_d, twist, out):
    n = q.shape[0]
    T = np.empty((4, 4))
    J = np.empty((6, n))
    x6 = np.empty(6)
    return core(chain, cfg, q, T_d, twist, cfg[H_DT], T, J, out[3 * n:3 * n + 6], x6, out[:n], out[n:2 * n],
                out[2 * n:3 * n])


@njit(inline="always", **_OPTIONS)
def _run(core, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):
    n = Q.shape[1]
    T = np.empty((4, 4))
    J = np.empty((6, n))
    x6 = np.empty(6)
    q_next = np.empty(n)
    constant = T_d.shape[0] == 1
    for k in range(start, stop):
        i = 0 if constant else k
        ok = core(chain, cfg, Q[k], T_d[i], twists[i], dts[i], T, J, E6[k], x6, QD[k], q_next, G[k])
        s = 0.0
        for r in range(6):
            s += E6[k, r] * E6[k, r]
        norm = math.sqrt(s)
        if not ok or not (norm <= bound):
            return 2, k
        if norm <= tolerance:
            return 0, k
        if k + 1 < Q.shape[0]:
            for i in range(n):  # a loop: a slice copy compiles numba's shape-error machinery
                Q[k + 1, i] = q_next[i]
    return 1, stop


# The step API and the loop driver's compiled half, per core. step(chain, cfg, q, T_d, twist,
# out): out[:n] = q̇, out[n:2n] = q_next, out[2n:3n] = applied gains, out[3n:3n+6] = e; False
# when q or the result is not finite. run(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start,
# stop, tolerance, bound): steps start..stop-1 from Q[start] (T_d (N or 1, 4, 4), twists
# (N or 1, 6), dts (N or 1,); outputs Q, QD, G (rows, n), E6 (rows, 6)), stopping when
# ‖e_k‖ <= tolerance (negative: never); returns (status, k): 0 converged at k, 1 ran every
# step (k = stop), 2 diverged at k (non-finite values or ‖e_k‖ > bound).
@njit(**_OPTIONS)
def step_transpose(chain, cfg, q, T_d, twist, out):  # noqa: D103
    return _step(core_transpose, chain, cfg, q, T_d, twist, out)


@njit(**_OPTIONS)
def run_transpose(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):  # noqa: D103
    return _run(core_transpose, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound)


@njit(**_OPTIONS)
def step_pinv(chain, cfg, q, T_d, twist, out):  # noqa: D103
    return _step(core_pinv, chain, cfg, q, T_d, twist, out)


@njit(**_OPTIONS)
def run_pinv(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):  # noqa: D103
    return _run(core_pinv, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound)


@njit(**_OPTIONS)
def step_pinv_limits(chain, cfg, q, T_d, twist, out):  # noqa: D103
    return _step(core_pinv_limits, chain, cfg, q, T_d, twist, out)


@njit(**_OPTIONS)
def run_pinv_limits(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):  # noqa: D103
    return _run(core_pinv_limits, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound)


@njit(**_OPTIONS)
def step_pinv_null(chain, cfg, q, T_d, twist, out):  # noqa: D103
    return _step(core_pinv_null, chain, cfg, q, T_d, twist, out)


@njit(**_OPTIONS)
def run_pinv_null(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):  # noqa: D103
    return _run(core_pinv_null, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound)


@njit(**_OPTIONS)
def step_dls(chain, cfg, q, T_d, twist, out):  # noqa: D103
    return _step(core_dls, chain, cfg, q, T_d, twist, out)


@njit(**_OPTIONS)
def run_dls(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):  # noqa: D103
    return _run(core_dls, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound)


@njit(**_OPTIONS)
def step_two_stage(chain, cfg, q, T_d, twist, out):  # noqa: D103
    return _step(core_two_stage, chain, cfg, q, T_d, twist, out)


@njit(**_OPTIONS)
def run_two_stage(chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound):  # noqa: D103
    return _run(core_two_stage, chain, cfg, T_d, twists, dts, Q, QD, G, E6, start, stop, tolerance, bound)


def kernels(code: int, limit: bool, manip: bool) -> tuple[object, object] | None:
    """(step, run) of the core for a law code and its null-space terms; None when there is none."""
    if code == pseudo_inverse.CODE:
        if manip:
            return step_pinv_null, run_pinv_null
        return (step_pinv_limits, run_pinv_limits) if limit else (step_pinv, run_pinv)
    if limit or manip:
        return None
    return _PLAIN.get(code)


_PLAIN = {transpose.CODE: (step_transpose, run_transpose), damped.CODE: (step_dls, run_dls),
          two_stage.CODE: (step_two_stage, run_two_stage)}


@njit(**_OPTIONS)
def rotation_vectors(poses, out):
    """Rotation vectors (N, 3) of the rotations of poses (N, 4, 4), angle in [0, pi]."""
    for k in range(poses.shape[0]):
        _kernels.rotation_log(poses[k, :3, :3], out[k])
