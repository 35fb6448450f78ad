"""Workspace and reachability maps: where the tool reaches, with which orientations, how well.

A map is a voxel grid over a region of the world frame (:mod:`~kinverse.reach.grid`); each
voxel centre gets K target tool orientations (:mod:`~kinverse.reach.orientations`) and
every (voxel, orientation) pair is one inverse-kinematics problem, solved by
:func:`kinverse.solve_batch`. Per voxel the map keeps how many orientations were reached,
the best manipulability of a reaching configuration and the best distance to the joint
limits.

Modes (``mode``):

- ``"pose"``: K rotations spread uniformly over SO(3) by a super-Fibonacci spiral.
- ``"axis"``: a tool axis points along an approach direction, free to turn about it
  (:meth:`kinverse.tasks.Task.position_and_axis`): one fixed ``approach`` (default
  straight down, (0, 0, -1)), or K directions spread over the sphere by a Fibonacci
  lattice, the "capability map" of Zacharias et al. (2007).
- ``"position"``: the tool position only, one problem per voxel.

Voxels farther from the first joint than the robot's total length (:func:`sure_reach`)
cannot be reached and are answered without IK: in the Panda's default box these corners
are 47 % of the voxels, and the dearest ones, since an unreachable problem spends its
whole iteration budget.

Every problem starts at ``robot.home`` and has the seed ``seed + v K + k`` (voxel v in
C order, orientation k), so a voxel's result never depends on how the grid was split,
where a chunk ran, or whether the run was resumed.

The engine (:mod:`~kinverse.reach.engine`): the voxels (in C order) are split into chunks
of ``chunk_voxels``; chunks are independent tasks. ``scheduler=None`` runs them on Dask's
local threaded scheduler when Dask is installed and in this process otherwise (same
results); ``"threads"``, ``"processes"`` and ``"in-process"`` choose explicitly; an address
such as ``"tcp://10.0.0.5:8786"`` (or a ``distributed.Client``) sends them to an existing
``dask.distributed`` cluster, whose workers need kinverse installed. Results come back to
this process, which alone writes the store, so workers need no shared file system.

The store (``store=PATH``, Zarr, :mod:`~kinverse.reach.store`): written chunk by chunk as
chunks complete, each chunk with a digest, the settings in a marker file and in the group's
attributes. Running the same call again resumes: only chunks not stored, or stored but
damaged, are computed. A store made for other settings is refused (``overwrite=True``
replaces it); a folder kinverse did not make is never deleted.

Modules: ``grid`` (voxels, regions), ``orientations``, ``settings`` (:class:`ReachSettings`,
the job), ``engine`` (chunks, schedulers), ``store`` (Zarr, digests, lock), ``map``
(:class:`ReachabilityMap`, :func:`reachability`). Figures are in
:mod:`kinverse.plotting.reach`, the command in :mod:`kinverse.cli.reach`.

Units: positions and voxel sizes [m], angles [rad].
"""

from __future__ import annotations

from kinverse.reach.engine import SCHEDULERS
from kinverse.reach.grid import Grid, reach_region, sure_reach
from kinverse.reach.map import QUANTITIES, ReachabilityMap, reachability
from kinverse.reach.orientations import so3_grid, sphere_grid
from kinverse.reach.settings import MAX_PROBLEMS, MODES, ReachSettings

__all__ = [
    "MAX_PROBLEMS",
    "MODES",
    "QUANTITIES",
    "SCHEDULERS",
    "Grid",
    "ReachSettings",
    "ReachabilityMap",
    "reach_region",
    "reachability",
    "so3_grid",
    "sphere_grid",
    "sure_reach",
]
