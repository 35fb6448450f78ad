"""The compiled kernels Python calls with one configuration q (the loops' form).

Each is compiled for one signature that takes any 1-D float64 q (below), so that no caller's q
makes numba compile in the middle of a loop, and the Python wrappers need not test q's flags.
They are built on first use (:func:`chain_kernels`), not at import: numba compiles, or loads
from its cache, a function with a signature when it is decorated. The serial chain has one
pair per layout (:mod:`kinverse.model._kernels`), each holding one walk only: the plain
chain's is then as fast as a kernel written for it alone.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
from numba import njit, types

from kinverse.model._kernels import _OPTIONS, _chain_walk, _coupled_walk, all_finite, chain_dof

#: q as the single-configuration kernels Python calls take it: any 1-D float64 array (read-only,
#: strided, unaligned too, by numba's safe conversion), so that no q makes numba compile anew
#: in a loop and Python need not test q's flags. One signature: a second would cost every
#: call about 25 ns of overload matching.
ANY_Q = types.Array(types.float64, 1, "A", readonly=True, aligned=False)
_CHAIN = types.Array(types.float64, 3, "C")
_MATRIX = types.Array(types.float64, 2, "C")


def _fk_plain(chain, q, T_out):
    """:func:`~kinverse.model._kernels.fk` for Python callers, of a plain chain only."""
    if q.shape[0] != chain.shape[0] - 2 or chain[0, 3, 3] >= 2.0 or not all_finite(q):
        return False
    _chain_walk(chain, q, T_out, T_out, T_out[np.newaxis], 0)
    return True


def _fk_jacobian_plain(chain, q, T_out, J_out):
    """:func:`~kinverse.model._kernels.fk_jacobian` for Python callers, of a plain chain only."""
    if q.shape[0] != chain.shape[0] - 2 or chain[0, 3, 3] >= 2.0 or J_out.shape[1] != q.shape[0] \
            or not all_finite(q):
        return False
    _chain_walk(chain, q, T_out, J_out, T_out[np.newaxis], 1)
    return True


def _fk_coupled(chain, q, T_out):
    """:func:`~kinverse.model._kernels.fk` for Python callers, of a coupled chain only (False for a plain one)."""
    if chain[0, 3, 3] < 2.0 or q.shape[0] != chain_dof(chain) or not all_finite(q):
        return False
    _coupled_walk(chain, q, T_out, T_out, T_out[np.newaxis], 0)
    return True


def _fk_jacobian_coupled(chain, q, T_out, J_out):
    """:func:`~kinverse.model._kernels.fk_jacobian` for Python callers, of a coupled chain only."""
    if chain[0, 3, 3] < 2.0 or q.shape[0] != chain_dof(chain) or J_out.shape[1] != q.shape[0] \
            or not all_finite(q):
        return False
    _coupled_walk(chain, q, T_out, J_out, T_out[np.newaxis], 1)
    return True


@cache
def chain_kernels(coupled: bool) -> tuple[Any, Any]:
    """``(fk, fk_jacobian)`` for one q on a chain of the plain or the coupled layout."""
    fk, fk_jacobian = (_fk_coupled, _fk_jacobian_coupled) if coupled else (_fk_plain, _fk_jacobian_plain)
    return (njit([types.boolean(_CHAIN, ANY_Q, _MATRIX)], **_OPTIONS)(fk),
            njit([types.boolean(_CHAIN, ANY_Q, _MATRIX, _MATRIX)], **_OPTIONS)(fk_jacobian))
