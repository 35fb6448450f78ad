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


@njit(**_OPTIONS)
def simple_law(code, p, J, e, x, m_task, q0dot, has_null, qdot, applied):
    """q̇ of the transpose, pseudo-inverse or DLS law with parameter block p; False for another code."""
    n = J.shape[1]
    if code == transpose.CODE:
        law_kernels.transpose_law(J, e, x, p[transpose.P_ROBUST] != 0.0, p[transpose.P_THRESHOLD],
                                  p[transpose.P_FEEDFORWARD] != 0.0, p[transpose.P_GAINS:transpose.P_GAINS + n],
                                  qdot, applied)
        return True
    if code == pseudo_inverse.CODE:
        gains = p[pseudo_inverse.P_TASK_GAINS:pseudo_inverse.P_TASK_GAINS + J.shape[0]]
        law_kernels.pinv_law(J, e, x, gains, p[pseudo_inverse.P_RCOND], q0dot, has_null, qdot)
    elif code == damped.CODE:
        gains = p[damped.P_TASK_GAINS:damped.P_TASK_GAINS + J.shape[0]]
        law_kernels.dls_law(J, e, x, gains, int(p[damped.P_RULE]), p[damped.P_DAMPING], p[damped.P_THRESHOLD],
                            m_task, qdot)
    else:
        return False
    # The inverse family's gains are per task row: recorded as they are (rows beyond n as 0).
    m = J.shape[0]
    for i in range(n):
        applied[i] = gains[i] if i < m else 0.0
    return True
