"""``kinverse reach``: a workspace and reachability map, locally or on a Dask cluster.

The options and the run still live in :mod:`kinverse.reach` (``register``), until they move
into this module.
"""

from __future__ import annotations

from kinverse.reach import register

__all__ = ["register"]
