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

__all__ = ["CompiledChain", "PackedChain", "compile_chain"]

FloatArray = NDArray[np.float64]
#: A chain as the kernels take it: one array (plain) or (joints, coupling, kinds) (mimic joints).
PackedChain = FloatArray | tuple[FloatArray, FloatArray, FloatArray]


@dataclass(frozen=True, eq=False)
class CompiledChain:
    """The flat form of a serial chain (read-only except where stated).

    Attributes:
        packed: The chain for the kernels: an array (n + 2, 4, 4), or with mimic joints the
            tuple (joints (m + 2, 4, 4), coupling (m, 3), kinds (n,)) (layouts in
            :mod:`kinverse.model._kernels`). Left writable because numba dispatches
            read-only arrays more slowly; never write it.
        limits: Position limits (2, n) of the coordinates, rows (lower, upper); writable for
            the same reason, never written.
        origins: Origins (m, 4, 4) of the m moving joints, base to tool.
        axes: Unit axes (m, 3) of the moving joints, each in its joint frame.
        coordinate: Coordinate index (m,) each moving joint follows.
        multiplier: Factor (m,) of each joint's coupling (1 for an independent joint).
        offset: Offset (m,) of each joint's coupling (0 for an independent joint).
        coupled: Whether any joint mimics another (the coupled layout).
    """

    packed: PackedChain
    limits: FloatArray
    origins: FloatArray
    axes: FloatArray
    coordinate: NDArray[np.int64]
    multiplier: FloatArray
    offset: FloatArray
    coupled: bool

    @property
    def packed_arrays(self) -> tuple[FloatArray, ...]:
        """The arrays of ``packed`` (one, or three with mimic joints), for hashing and copying."""
        return self.packed if isinstance(self.packed, tuple) else (self.packed,)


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
    joints_array = np.zeros((m + 2, 4, 4))
    joints_array[:m] = origins
    joints_array[:m, 3, :3] = axes
    joints_array[:m, 3, 3] = prismatic
    joints_array[m] = base
    joints_array[m + 1] = tool
    packed: PackedChain = joints_array
    if coupled:
        coupling = np.ascontiguousarray(np.stack([index.astype(float), factor, shift], axis=1))
        packed = (joints_array, coupling, np.array(prismatic_coordinates, dtype=float))
    limits = np.stack([lower, upper]).astype(float)
    for arr in (origins, axes, index, factor, shift):
        arr.setflags(write=False)
    return CompiledChain(packed, limits, origins, axes, index, factor, shift, coupled)
