"""A serial chain compiled to the flat arrays the kernels read.

:class:`CompiledChain` is what other packages' compiled code takes from a robot
(``robot.compiled.packed``, ``robot.compiled.limits``): one owner for the layout, which
:mod:`kinverse.model._kernels` documents.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinverse.model.joints import Joint

__all__ = ["CompiledChain", "compile_chain"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class CompiledChain:
    """The flat form of a serial chain (read-only except where stated).

    Attributes:
        packed: The chain for the kernels, (n + 2, 4, 4) or (2 m + 2, 4, 4) with mimic
            joints (layout in :mod:`kinverse.model._kernels`). Left writable because numba
            dispatches read-only arrays more slowly; never write it.
        limits: Position limits (2, n) of the coordinates, rows (lower, upper); writable for
            the same reason, never written.
        origins: Origins (m, 4, 4) of the m moving joints, base to tool.
        axes: Unit axes (m, 3) of the moving joints, each in its joint frame.
        coordinate: Coordinate index (m,) each moving joint follows.
        multiplier: Factor (m,) of each joint's coupling (1 for an independent joint).
        offset: Offset (m,) of each joint's coupling (0 for an independent joint).
        coupled: Whether any joint mimics another (the coupled layout).
    """

    packed: FloatArray
    limits: FloatArray
    origins: FloatArray
    axes: FloatArray
    coordinate: NDArray[np.int64]
    multiplier: FloatArray
    offset: FloatArray
    coupled: bool


def compile_chain(joints: tuple[Joint, ...], coordinate: list[int], multiplier: list[float],
                  offset: list[float], dof: int, base: FloatArray, tool: FloatArray,
                  lower: FloatArray, upper: FloatArray, prismatic_coordinates: list[bool]) -> CompiledChain:
    """Pack the moving joints of a chain and their couplings.

    Args:
        joints: The m moving joints, base to tool.
        coordinate: Per joint, the index of the coordinate it follows.
        multiplier: Per joint, the coupling factor.
        offset: Per joint, the coupling offset [rad] or [m].
        dof: Number of coordinates n.
        base: World -> first origin transform (4, 4).
        tool: Last joint frame -> tool transform (4, 4).
        lower: Lower limits (n,) of the coordinates.
        upper: Upper limits (n,) of the coordinates.
        prismatic_coordinates: Per coordinate, whether it is prismatic (n,).
    """
    m = len(joints)
    origins = np.ascontiguousarray(np.stack([j.origin for j in joints]))
    axes = np.ascontiguousarray(np.stack([j.axis for j in joints]))
    prismatic = np.array([j.kind == "prismatic" for j in joints], dtype=float)
    index = np.array(coordinate, dtype=np.int64)
    factor = np.array(multiplier, dtype=float)
    shift = np.array(offset, dtype=float)
    coupled = not (m == dof and np.array_equal(index, np.arange(m)) and np.all(factor == 1.0)
                   and np.all(shift == 0.0))
    rows = 2 * m + 2 if coupled else m + 2
    packed = np.zeros((rows, 4, 4))
    packed[:m] = origins
    packed[:m, 3, :3] = axes
    packed[:m, 3, 3] = prismatic + (2.0 if coupled else 0.0)
    if coupled:
        packed[m:2 * m, 0, 0] = index
        packed[m:2 * m, 0, 1] = factor
        packed[m:2 * m, 0, 2] = shift
        packed[m:2 * m, 1, 0] = dof
        packed[m:m + dof, 2, 0] = np.asarray(prismatic_coordinates, dtype=float)  # the kinds of q
    packed[-2] = base
    packed[-1] = tool
    limits = np.stack([lower, upper]).astype(float)
    for arr in (origins, axes, index, factor, shift):
        arr.setflags(write=False)
    return CompiledChain(packed, limits, origins, axes, index, factor, shift, coupled)
