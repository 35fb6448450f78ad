"""A reachability map over the scene: one square point per reached voxel, coloured by reach fraction.

The fraction is :attr:`kinverse.ReachabilityMap.reached` (orientations reached / tried);
unreached voxels are left out so the arm stays visible. Colours run from dark purple (few
orientations) through teal to yellow (all), a five-stop approximation of matplotlib's
viridis written out here so the viewer needs no matplotlib.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse.reach import ReachabilityMap

__all__ = ["VIRIDIS", "ReachOverlay", "colors"]

#: Colour stops (RGB 0-255) at fractions 0, 1/4, 1/2, 3/4, 1.
VIRIDIS = np.array([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=float)


def colors(fraction: NDArray[np.float64]) -> NDArray[np.uint8]:
    """RGB colours (N, 3) for reach fractions (N,) in [0, 1]."""
    f = np.clip(np.asarray(fraction, dtype=float), 0.0, 1.0) * (len(VIRIDIS) - 1)
    low = np.minimum(f.astype(int), len(VIRIDIS) - 2)
    w = (f - low)[:, None]
    return np.round((1 - w) * VIRIDIS[low] + w * VIRIDIS[low + 1]).astype(np.uint8)


class ReachOverlay:
    """A reachability map drawn in a viser scene, with its note and a visibility toggle.

    Args:
        server: The ``viser.ViserServer``.
        store: The map's Zarr store (a folder written by ``kinverse reach --store``).
        robot_name: The robot shown; a map of another robot is drawn with a warning note.

    Raises:
        InputError: for a store that is not a reachability map (from
            :meth:`kinverse.ReachabilityMap.open`).
    """

    def __init__(self, server: Any, store: str | os.PathLike[str], robot_name: str | None = None) -> None:
        self.map = ReachabilityMap.open(store)
        reached = np.asarray(self.map.reached)
        mask = reached > 0
        points = np.asarray(self.map.centers)[mask]
        fraction = reached[mask]
        self.points = int(points.shape[0])
        self.handle = server.scene.add_point_cloud(
            "/reach", points=points.astype(np.float32), colors=colors(fraction),
            point_size=float(self.map.grid.voxel) * 0.9, point_shape="square", precision="float32")
        total = int(reached.size)
        self.note = (f"reachability map {os.fspath(store)}: {self.points} of {total} voxels reached "
                     f"({self.map.mode} mode, {self.map.orientations} orientations, voxel "
                     f"{self.map.grid.voxel:g} m); colour = fraction reached, purple few, yellow all")
        if robot_name is not None and self.map.robot != robot_name:
            self.note += f". **It is a map of {self.map.robot!r}, not of {robot_name!r}.**"

    def set_visible(self, visible: bool) -> None:
        """Show or hide the map."""
        self.handle.visible = visible
