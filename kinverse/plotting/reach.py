"""Figures of reachability maps: a slice through the voxels, and the reached voxels in 3-D.

matplotlib is imported inside each function (the ``plot`` extra); each call draws on a
bare Figure of its own (no pyplot state, no GUI backend) and never shows it. ``rmap`` is a
:class:`kinverse.ReachabilityMap` (only its attributes are used, so this module does not
import the reach package).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from kinverse.exceptions import InputError, require
from kinverse.plotting._base import require_fields

__all__ = ["plot_points", "plot_slice"]

_MAP_FIELDS = ("quantity", "grid", "reached", "centers", "robot")

Quantity = Literal["reached", "manipulability", "joint_margin"]


def plot_slice(rmap: Any, axis: Literal["x", "y", "z"] = "z", index: int | None = None,
               ax: Any = None, quantity: Quantity = "reached") -> Any:
    """A heat map of one slice of the map through the voxel layer ``index`` normal to ``axis``.

    Args:
        rmap: The map.
        axis: The slice normal.
        index: Voxel layer along ``axis``; the middle one when None.
        ax: Matplotlib axes to draw on; a new figure when None.
        quantity: ``"reached"``, ``"manipulability"`` or ``"joint_margin"``.

    Returns:
        The ``AxesImage`` drawn (its ``.axes`` and ``.figure`` are at hand). Never shows.
    """
    require_fields(rmap, _MAP_FIELDS, "a kinverse.ReachabilityMap")
    if axis not in ("x", "y", "z"):
        raise InputError(f"axis must be one of ['x', 'y', 'z'], got {axis!r}")
    values = rmap.quantity(quantity)
    k = "xyz".index(axis)
    n = rmap.grid.shape[k]
    index = n // 2 if index is None else index
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < n:
        raise InputError(f"slice index must be an integer in [0, {n}) along {axis}, got {index!r}")
    if ax is None:
        # A bare Figure: no pyplot state, no GUI backend, nothing to close.
        ax = require("matplotlib.figure", "plot").Figure().add_subplot()  # type: ignore[attr-defined]
    image = np.take(values, index, axis=k)
    u, v = [i for i in range(3) if i != k]
    lo, hi = rmap.grid.lower, rmap.grid.upper
    at = lo[k] + (index + 0.5) * rmap.grid.voxel
    drawn = ax.imshow(image.T, origin="lower", extent=(lo[u], hi[u], lo[v], hi[v]), aspect="equal",
                      interpolation="nearest", cmap="viridis",
                      vmin=0.0, vmax=1.0 if quantity == "reached" else None)
    ax.set_xlabel(f"{'xyz'[u]} [m]")
    ax.set_ylabel(f"{'xyz'[v]} [m]")
    ax.set_title(f"{rmap.robot}: {quantity.replace('_', ' ')}, {axis} = {at:.3f} m")
    ax.figure.colorbar(drawn, ax=ax)
    return drawn


def plot_points(rmap: Any, ax: Any = None, quantity: Quantity = "reached",
                minimum: float = 0.0) -> Any:
    """A 3-D scatter of the voxel centres whose ``reached`` fraction exceeds ``minimum``,
    coloured by ``quantity``.

    Returns:
        The ``PathCollection`` drawn on a 3-D axes (new figure when ``ax`` is None). Never shows.
    """
    require_fields(rmap, _MAP_FIELDS, "a kinverse.ReachabilityMap")
    values = rmap.quantity(quantity)
    if ax is None:
        ax = require("matplotlib.figure", "plot").Figure().add_subplot(projection="3d")  # type: ignore[attr-defined]
    keep = rmap.reached > minimum
    p = rmap.centers[keep]
    drawn = ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=values[keep], cmap="viridis", s=8,
                       vmin=0.0, vmax=1.0 if quantity == "reached" else None)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{rmap.robot}: {quantity.replace('_', ' ')} ({int(keep.sum())} voxels)")
    ax.figure.colorbar(drawn, ax=ax)
    return drawn
