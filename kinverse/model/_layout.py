"""The two layouts of a packed chain, and the compile-time choice between them.

Private: :mod:`kinverse.model._kernels` documents the layouts. Each function here is an
overload numba resolves by the chain's type when a kernel compiles: a plain chain (one
array) gets the plain line, a coupled chain (a tuple) the coupled one, so a kernel compiled
for a plain chain holds no code of the coupled layout. They are inlined into their callers.
Their Python bodies run only where stated (``chain_dof`` and ``coordinate_prismatic``, for
Python callers); the others exist for compiled code only.
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.extending import overload

__all__ = ["chain_dof", "coordinate_prismatic", "fold_jacobian", "joint_jacobian", "joint_values", "joints_of"]


def chain_dof(chain):
    """Number of coordinates n of a packed chain, either layout."""
    return chain[2].shape[0] if isinstance(chain, tuple) else chain.shape[0] - 2


@overload(chain_dof, inline="always")
def _chain_dof(chain):
    if isinstance(chain, types.BaseTuple):
        return lambda chain: chain[2].shape[0]
    return lambda chain: chain.shape[0] - 2


def coordinate_prismatic(chain, out):
    """Fill ``out`` (n,) with whether each coordinate of a packed chain is prismatic, either layout.

    Plain layout: coordinate i is joint i (its flag ``chain[i, 3, 3]``). Coupled layout: the
    joints' flags are not the coordinates' (a coordinate may be a joint off the chain), so
    the kinds of the coordinates are the third array of the tuple.
    """
    if isinstance(chain, tuple):
        _coupled_kinds(chain, out)
    else:
        _plain_kinds(chain, out)


def _plain_kinds(chain, out):
    for c in range(out.shape[0]):
        out[c] = chain[c, 3, 3] != 0.0


def _coupled_kinds(chain, out):
    kinds = chain[2]
    for c in range(out.shape[0]):
        out[c] = kinds[c] != 0.0


@overload(coordinate_prismatic, inline="always")
def _coordinate_prismatic(chain, out):
    return _coupled_kinds if isinstance(chain, types.BaseTuple) else _plain_kinds


def joints_of(chain):
    """The plain-layout array of a chain's moving joints (n + 2 or m + 2, 4, 4) (compiled code only)."""
    raise NotImplementedError("compiled code only")


@overload(joints_of, inline="always")
def _joints_of(chain):
    if isinstance(chain, types.BaseTuple):
        return lambda chain: chain[0]
    return lambda chain: chain


def joint_values(chain, q):
    """The values (m,) of the moving joints at coordinates q (n,): q itself for a plain chain,
    ``multiplier_i * q[index_i] + offset_i`` for a coupled one (compiled code only)."""
    raise NotImplementedError("compiled code only")


def _coupled_values(chain, q):
    coupling = chain[1]
    values = np.empty(coupling.shape[0])
    for i in range(coupling.shape[0]):
        values[i] = coupling[i, 1] * q[int(coupling[i, 0])] + coupling[i, 2]
    return values


@overload(joint_values, inline="always")
def _joint_values(chain, q):
    if isinstance(chain, types.BaseTuple):
        return _coupled_values
    return lambda chain, q: q


def joint_jacobian(chain, J_out):
    """Where the walk writes the moving joints' Jacobian columns (6, m): J_out itself for a
    plain chain, a new array for a coupled one, :func:`fold_jacobian` then adds its columns
    into J_out (compiled code only)."""
    raise NotImplementedError("compiled code only")


@overload(joint_jacobian, inline="always")
def _joint_jacobian(chain, J_out):
    if isinstance(chain, types.BaseTuple):
        return lambda chain, J_out: np.empty((6, chain[1].shape[0]))
    return lambda chain, J_out: J_out


def fold_jacobian(chain, J_joints, J_out):
    """Add each moving joint's column of J_joints (6, m), times its multiplier, into column
    ``index`` of J_out (6, n); nothing for a plain chain, whose walk wrote J_out (compiled
    code only)."""
    raise NotImplementedError("compiled code only")


def _coupled_fold(chain, J_joints, J_out):
    coupling = chain[1]
    for r in range(6):
        for c in range(J_out.shape[1]):
            J_out[r, c] = 0.0
    for i in range(coupling.shape[0]):
        k = int(coupling[i, 0])
        f = coupling[i, 1]
        for r in range(6):
            J_out[r, k] += f * J_joints[r, i]


def _no_fold(chain, J_joints, J_out):
    pass


@overload(fold_jacobian, inline="always")
def _fold_jacobian(chain, J_joints, J_out):
    return _coupled_fold if isinstance(chain, types.BaseTuple) else _no_fold
