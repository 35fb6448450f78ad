"""The compiled kernels Python calls with one configuration q (the loops' form).

Each is compiled for one signature that takes any 1-D float64 q (below), so that no caller's q
makes numba compile in the middle of a loop, and the Python wrappers need not test q's flags.
Each is built on its first use (:func:`fk_kernel`, :func:`fk_jacobian_kernel`), not at import: numba compiles, or loads
from its cache, a function with a signature when it is decorated. There is one pair per
layout of the packed chain (:mod:`kinverse.model._kernels`), compiled for that layout's type.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from numba import njit, types

from kinverse.model._kernels import _OPTIONS, fk, fk_jacobian

#: q as the single-configuration kernels Python calls take it: any 1-D float64 array (read-only,
#: strided, unaligned too, by numba's safe conversion), so that no q makes numba compile anew
#: in a loop and Python need not test q's flags. One signature: a second would cost every
#: call about 25 ns of overload matching.
ANY_Q = types.Array(types.float64, 1, "A", readonly=True, aligned=False)
_CHAIN = types.Array(types.float64, 3, "C")
_MATRIX = types.Array(types.float64, 2, "C")
_COUPLED = types.Tuple((_CHAIN, _MATRIX, types.Array(types.float64, 1, "C")))


def _fk(chain, q, T_out):
    """:func:`~kinverse.model._kernels.fk` for Python callers."""
    return fk(chain, q, T_out)


def _fk_jacobian(chain, q, T_out, J_out):
    """:func:`~kinverse.model._kernels.fk_jacobian` for Python callers."""
    return fk_jacobian(chain, q, T_out, J_out)


@cache
def fk_kernel(coupled: bool) -> Any:
    """:func:`~kinverse.model._kernels.fk` for one q on a chain of the plain or the coupled layout."""
    return njit([types.boolean(_COUPLED if coupled else _CHAIN, ANY_Q, _MATRIX)], **_OPTIONS)(_fk)


@cache
def fk_jacobian_kernel(coupled: bool) -> Any:
    """:func:`~kinverse.model._kernels.fk_jacobian` for one q on a chain of either layout."""
    return njit([types.boolean(_COUPLED if coupled else _CHAIN, ANY_Q, _MATRIX, _MATRIX)], **_OPTIONS)(_fk_jacobian)
