"""The compiled dispatch over the laws that act on one task Jacobian (private).

The loop kernel (:mod:`kinverse.clik._loop_kernels`) and the two-stage law
(:mod:`kinverse.clik.laws.two_stage`) call :func:`simple_law` with a law's code and its
parameter block, laid out as that law's module names it.
"""

from __future__ import annotations

from numba import njit

from kinverse.clik.laws import _kernels as law_kernels
from kinverse.clik.laws import damped, pseudo_inverse, transpose

_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(inline="always", **_OPTIONS)
def simple_law(code, cfg, at, J, e, x, m_task, q0dot, has_null, qdot, applied):
    """q̇ of the transpose, pseudo-inverse or DLS law whose block starts at cfg[at]; False for another code."""
    n = J.shape[1]
    if code == transpose.CODE:
        g = at + transpose.P_GAINS
        law_kernels.transpose_law(J, e, x, cfg[at + transpose.P_ROBUST] != 0.0, cfg[at + transpose.P_THRESHOLD],
                                  cfg[at + transpose.P_FEEDFORWARD] != 0.0, cfg[g:g + n], qdot, applied)
        return True
    if code == pseudo_inverse.CODE:
        g = at + pseudo_inverse.P_TASK_GAINS
        gains = cfg[g:g + J.shape[0]]
        law_kernels.pinv_law(J, e, x, gains, cfg[at + pseudo_inverse.P_RCOND], q0dot, has_null, qdot)
    elif code == damped.CODE:
        g = at + damped.P_TASK_GAINS
        gains = cfg[g:g + J.shape[0]]
        law_kernels.dls_law(J, e, x, gains, int(cfg[at + damped.P_RULE]), cfg[at + damped.P_DAMPING],
                            cfg[at + damped.P_THRESHOLD], m_task, qdot)
    else:
        return False
    # The inverse family's gains are per task row: recorded as they are (rows beyond n as 0).
    m = J.shape[0]
    for i in range(n):
        applied[i] = gains[i] if i < m else 0.0
    return True
