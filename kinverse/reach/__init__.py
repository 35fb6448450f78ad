"""Workspace and reachability maps: where the tool reaches, with which orientations, how well.

A map is a voxel grid over a region of the world frame; each voxel centre gets K target
tool orientations and every (voxel, orientation) pair is one inverse-kinematics problem,
solved by :func:`kinverse.solve_batch`. Per voxel the map keeps how many orientations were
reached, the best manipulability of a reaching configuration and the best distance to
the joint limits.

Modes (``mode``):

- ``"pose"``: K rotations spread uniformly over SO(3) by a super-Fibonacci spiral
  (Alexa, "Super-Fibonacci spirals", CVPR 2022): quaternion i of K is
  (r sin a, r cos a, R sin b, R cos b) with s = i + 1/2, r = sqrt(s/K), R = sqrt(1 - s/K),
  a = 2 pi s / sqrt(2), b = 2 pi s / 1.533751168755204 - deterministic, no random state.
- ``"axis"``: a tool axis points along an approach direction, free to turn about it
  (:meth:`kinverse.tasks.Task.position_and_axis`): one fixed ``approach`` (default
  straight down, (0, 0, -1)), or K directions spread over the sphere by a Fibonacci
  lattice (z_i = 1 - (2i + 1)/K, azimuth i times the golden angle), the "capability map"
  of Zacharias et al. (2007).
- ``"position"``: the tool position only, one problem per voxel.

Voxels farther from the first joint than the robot's total length (:func:`sure_reach`)
cannot be reached and are answered without IK: in the Panda's default box these corners
are 47 % of the voxels, and the dearest ones, since an unreachable problem spends its
whole iteration budget.

Every problem starts at ``robot.home`` and has the seed ``seed + v K + k`` (voxel v in
C order, orientation k), so a voxel's result never depends on how the grid was split,
where a chunk ran, or whether the run was resumed.

The engine: the voxels (in C order) are split into chunks of ``chunk_voxels``; chunks are
independent tasks. ``scheduler=None`` runs them on Dask's local threaded scheduler when
Dask is installed and in this process otherwise (same results); ``"threads"``,
``"processes"`` and ``"in-process"`` choose explicitly; an address such as
``"tcp://10.0.0.5:8786"`` (or a ``distributed.Client``) sends them to an existing
``dask.distributed`` cluster, whose workers need kinverse installed. Results come back
to this process, which alone writes the store, so workers need no shared file system.

The store (``store=PATH``, Zarr): written chunk by chunk as chunks complete, with the
robot, grid, orientations and solver settings in its attributes. Running the same call
again resumes: only chunks not yet stored are computed. A store made for another robot,
grid or settings is refused (``overwrite=True`` replaces it).

Units: positions and voxel sizes [m], angles [rad].
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._io import progress
from kinverse.exceptions import InputError, SolverError, require
from kinverse.model.robot import Robot
from kinverse.reach._engine import (
    FORMAT_KEY,
    SCHEDULERS,
    Job,
    Sink,
    chunks_dask_local,
    chunks_distributed,
    chunks_in_process,
    metadata,
    positive_float,
    read_attrs,
    resolve_scheduler,
    with_threads,
)

__all__ = [
    "MAX_PROBLEMS",
    "MODES",
    "SCHEDULERS",
    "Grid",
    "ReachabilityMap",
    "plot_points",
    "plot_slice",
    "reach_region",
    "reachability",
    "so3_grid",
    "sphere_grid",
    "sure_reach",
]

FloatArray = NDArray[np.float64]
Mode = Literal["pose", "axis", "position"]
Quantity = Literal["reached", "manipulability", "joint_margin"]

#: Valid ``mode`` names.
MODES: tuple[str, ...] = get_args(Mode)
_QUANTITIES: tuple[str, ...] = get_args(Quantity)

#: Largest number of (voxel, orientation) problems accepted without ``force=True``: at
#: the ~5 k problems per second per core measured on a bounding-box Panda map
#: (benchmarks/results/reach.md) about an hour of one core; the per-voxel arrays stay
#: well under 1 GB. Larger maps are for a cluster, and ``force``.
MAX_PROBLEMS = 20_000_000

# Target problems per chunk: ~0.1-0.2 s of work, large against Dask's ~1 ms per task, small
# enough that two workers finish a small map together.
_CHUNK_PROBLEMS = 1024
# Joint-space samples of the default region; the bounding box of their tool positions
# is grown by this fraction of its size per side, as sampling misses the extremes.
_REGION_SAMPLES = 4096
_REGION_PADDING = 0.1
_DEFAULT_CELLS = 12
_DEFAULT_ORIENTATIONS = {"pose": 32, "axis": 1, "position": 1}
_SUPER_FIBONACCI_PSI = 1.533751168755204288118041  # Alexa (2022), Eq. (5)
_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


# ---------------------------------------------------------------------- grid
@dataclass(frozen=True, eq=False)
class Grid:
    """A box of cubic voxels in the world frame.

    Attributes:
        lower: Corner (3,) of the first voxel, the box's lowest x, y, z [m].
        voxel: Edge length of every voxel [m].
        shape: Voxels along x, y, z.
    """

    lower: FloatArray
    voxel: float
    shape: tuple[int, int, int]

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float)
        if lower.shape != (3,) or not np.all(np.isfinite(lower)):
            raise InputError(f"grid corner must be 3 finite numbers [m], got {self.lower!r}")
        if not (isinstance(self.voxel, (int, float, np.floating)) and 0.0 < float(self.voxel) < math.inf):
            raise InputError(f"voxel size must be a positive finite number [m], got {self.voxel!r}")
        shape = tuple(self.shape)
        if len(shape) != 3 or not all(isinstance(c, (int, np.integer)) and not isinstance(c, bool) for c in shape):
            raise InputError(f"grid shape must be 3 integers, got {self.shape!r}")
        if min(shape) < 1:
            raise InputError(f"the grid has no cells (shape {tuple(int(c) for c in shape)}); "
                             "every axis needs at least one voxel")
        lower.setflags(write=False)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "voxel", float(self.voxel))
        object.__setattr__(self, "shape", tuple(int(c) for c in shape))

    @classmethod
    def cover(cls, region: ArrayLike, voxel: float) -> Grid:
        """The grid of ``voxel`` cubes centred on ``region`` that covers it.

        Args:
            region: Box (2, 3) [[x, y, z] lower, [x, y, z] upper] [m]; an axis of zero
                extent (a planar arm) gets one voxel centred on it.
            voxel: Edge length [m].

        Raises:
            InputError: for a region that is not (2, 3) finite with lower <= upper, or a
                non-positive voxel size.
        """
        box = _region(region)
        try:
            size = float(voxel)
        except (TypeError, ValueError):
            raise InputError(f"voxel size must be a positive number [m], got {voxel!r}") from None
        if not 0.0 < size < math.inf:
            raise InputError(f"voxel size must be a positive finite number [m], got {voxel!r}")
        extent = box[1] - box[0]
        # A relative guard so that an extent of exactly k voxels is k, not k + 1, cells.
        cells = np.maximum(1, np.ceil(extent / size * (1.0 - 1e-12))).astype(np.int64)
        if float(np.prod(cells.astype(float))) > 1e15:
            raise InputError(f"voxel {size} m over region extent {extent.tolist()} m gives an absurd grid; "
                             "use a larger voxel")
        centre = 0.5 * (box[0] + box[1])
        return cls(centre - 0.5 * cells * size, size, tuple(int(c) for c in cells))  # type: ignore[arg-type]

    @property
    def size(self) -> int:
        """Number of voxels."""
        return int(np.prod(self.shape))

    @property
    def upper(self) -> FloatArray:
        """Upper corner (3,) of the box [m]."""
        return self.lower + self.voxel * np.array(self.shape)

    def centers(self, start: int = 0, stop: int | None = None) -> FloatArray:
        """Centres (V, 3) [m] of the voxels with flat (C order) indices start..stop-1."""
        stop = self.size if stop is None else stop
        index = np.unravel_index(np.arange(start, stop), self.shape)
        return self.lower + self.voxel * (np.stack(index, axis=-1) + 0.5)

    def describe(self) -> dict[str, Any]:
        """JSON-safe description (used in store metadata)."""
        return {"lower": self.lower.tolist(), "voxel": self.voxel, "shape": list(self.shape)}


def _region(region: ArrayLike) -> FloatArray:
    try:
        box = np.array(region, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"region must be a (2, 3) array [[xmin, ymin, zmin], [xmax, ymax, zmax]] [m], "
                         f"got {region!r}") from None
    if box.shape != (2, 3) or not np.all(np.isfinite(box)):
        raise InputError(f"region must be a finite (2, 3) array [[xmin, ymin, zmin], [xmax, ymax, zmax]] [m], "
                         f"got shape {box.shape}")
    if np.any(box[1] < box[0]):
        raise InputError(f"region is empty: upper {box[1].tolist()} is below lower {box[0].tolist()} "
                         "on some axis")
    return box


def reach_region(robot: Robot, samples: int = _REGION_SAMPLES, seed: int = 0) -> FloatArray:
    """The default map region: a box (2, 3) [m] around everything the tool can reach.

    The bounding box of the tool positions of ``samples`` configurations drawn uniformly
    within the joint limits (unlimited revolute joints over [-pi, pi]), grown by 10 % of
    its size per side, then clipped to the sure bound: the cube of half-side L about the
    first joint's origin, L the sum of the link offsets, the tool offset and the largest
    prismatic travel (rotations do not change lengths, so |p_tool - p_0| <= L).
    """
    rng = np.random.default_rng(seed)
    lower = np.where(np.isfinite(robot.lower), robot.lower, np.where(robot.prismatic, -1.0, -math.pi))
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.where(robot.prismatic, 1.0, math.pi))
    q = lower + (upper - lower) * rng.random((samples, robot.dof))
    p = robot.fk(q)[:, :3, 3]
    box = np.stack([p.min(axis=0), p.max(axis=0)])
    pad = _REGION_PADDING * (box[1] - box[0])
    box = box + np.stack([-pad, pad])
    origin, L = sure_reach(robot)
    if math.isfinite(L):
        box = np.clip(box, origin - L, origin + L)
    return box


def sure_reach(robot: Robot) -> tuple[FloatArray, float]:
    """A sphere (centre (3,) [m], radius L [m]) that the tool position never leaves.

    The centre is the first joint's origin; L sums the lengths of the later joint
    offsets, of the tool offset and the largest travel of each prismatic joint: rotations
    keep lengths, so |p_tool - centre| <= L for every configuration (inf for an unlimited
    prismatic joint). A voxel farther than L + the position tolerance is unreachable, and
    :func:`reachability` answers it without running IK.
    """
    origin = (robot.base @ robot._origins[0])[:3, 3]  # type: ignore[attr-defined]
    links = robot._origins[1:, :3, 3]  # type: ignore[attr-defined]
    travel = np.where(robot.prismatic, np.maximum(np.abs(robot.lower), np.abs(robot.upper)), 0.0)
    return origin, float(np.linalg.norm(links, axis=1).sum() + np.linalg.norm(robot.tool[:3, 3]) + travel.sum())


# ---------------------------------------------------------------------- orientations
def so3_grid(count: int) -> FloatArray:
    """``count`` rotations (count, 3, 3) spread uniformly over SO(3) (super-Fibonacci spiral).

    Deterministic (see the module docstring for the formula); rotations come from unit
    quaternions, whose antipodal pairs are the same rotation, so the spiral covers SO(3).
    """
    from kinverse.transforms import quaternion_to_matrix

    count = _positive_count(count, "orientations")
    s = np.arange(count) + 0.5
    r = np.sqrt(s / count)
    R = np.sqrt(1.0 - s / count)
    alpha = 2.0 * math.pi * s / math.sqrt(2.0)
    beta = 2.0 * math.pi * s / _SUPER_FIBONACCI_PSI
    quat = np.stack([r * np.sin(alpha), r * np.cos(alpha), R * np.sin(beta), R * np.cos(beta)], axis=-1)
    return np.stack([quaternion_to_matrix(qk) for qk in quat])


def sphere_grid(count: int) -> FloatArray:
    """``count`` unit directions (count, 3) spread uniformly over the sphere (Fibonacci lattice)."""
    count = _positive_count(count, "orientations")
    i = np.arange(count)
    z = 1.0 - (2.0 * i + 1.0) / count
    rho = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    phi = i * _GOLDEN_ANGLE
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=-1)


def _rotation_with_axis(direction: FloatArray, axis: int) -> FloatArray:
    """A rotation (3, 3) whose column ``axis`` is the unit ``direction``; the rest is arbitrary
    (the axis task leaves the turn about it free) but fixed, so runs repeat."""
    d = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, d)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    # Columns (u, v, d) form a right-handed frame; rotate them so d lands in column axis.
    cols = {0: (d, u, v), 1: (v, d, u), 2: (u, v, d)}[axis]
    return np.stack(cols, axis=-1)


def _positive_count(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


# ---------------------------------------------------------------------- the result
@dataclass(frozen=True, eq=False)
class ReachabilityMap:
    """A reachability map; arrays are read-only and indexed [ix, iy, iz] like ``grid``.

    Attributes:
        robot: Name of the robot.
        grid: The voxel grid.
        mode: ``"pose"``, ``"axis"`` or ``"position"``.
        rotations: Target tool rotations (K, 3, 3) tried in every voxel (for ``"axis"``
            only column ``axis`` of each matters; identity for ``"position"``).
        count: Orientations reached per voxel (nx, ny, nz), int.
        manipulability: Best sqrt(det(J J^T)) over the reaching configurations (nx, ny, nz),
            J the position rows in ``"position"`` mode, all six rows otherwise, less the
            rows the robot cannot move (a planar arm's z); 0 for more rows than joints and
            where nothing is reached. Units [m^3] for three position rows, mixed otherwise.
        joint_margin: Best distance to the joint limits over the reaching configurations,
            min over joints of min(q - lower, upper - q) / (upper - lower), in [0, 1/2];
            0 where nothing is reached.
        chunk_seconds: Compute time of each chunk [s] (as stored when it ran).
        chunks_computed: Chunks computed by the call that returned this map (the rest
            were read from the store).
        elapsed: Wall-clock time of that call [s].
        scheduler: Where the chunks ran.
        store: Path of the Zarr store, or None.
        settings: The metadata that identifies the map (robot, grid, orientations, solver).
    """

    robot: str
    grid: Grid
    mode: str
    rotations: FloatArray
    count: NDArray[np.int32]
    manipulability: FloatArray
    joint_margin: FloatArray
    chunk_seconds: FloatArray
    chunks_computed: int
    elapsed: float
    scheduler: str
    store: str | None
    settings: Mapping[str, Any] = field(repr=False)

    @property
    def orientations(self) -> int:
        """Orientations K per voxel."""
        return int(self.rotations.shape[0])

    @property
    def chunks(self) -> int:
        """Number of chunks the grid was split into."""
        return int(self.chunk_seconds.shape[0])

    @property
    def reached(self) -> FloatArray:
        """Fraction of orientations reached per voxel (nx, ny, nz), in [0, 1]."""
        return self.count / self.orientations

    @property
    def centers(self) -> FloatArray:
        """Voxel centres (nx, ny, nz, 3) [m]."""
        return self.grid.centers().reshape(*self.grid.shape, 3)

    def quantity(self, name: Quantity) -> FloatArray:
        """``"reached"``, ``"manipulability"`` or ``"joint_margin"`` per voxel (nx, ny, nz)."""
        if name not in _QUANTITIES:
            raise InputError(f"unknown map quantity {name!r}; valid quantities are {list(_QUANTITIES)}")
        return np.asarray(self.reached if name == "reached" else getattr(self, name), dtype=float)

    @classmethod
    def open(cls, store: str | os.PathLike[str]) -> ReachabilityMap:
        """Read a finished map back from its Zarr store; no robot or settings needed.

        Raises:
            InputError: if ``store`` is not a kinverse reachability store, or some of its
                chunks were never computed (run :func:`reachability` again with the same
                settings to finish it).
        """
        zarr = require("zarr", "reach")
        path = os.fspath(store)
        attrs = read_attrs(zarr, path)
        if FORMAT_KEY not in attrs:
            raise InputError(f"{path!r} is not a kinverse reachability store")
        meta = attrs[FORMAT_KEY]
        g = zarr.open_group(path, mode="r")
        done = g["done"][:]
        if not done.all():
            raise InputError(f"the store {path!r} is incomplete: {int((~done).sum())} of {done.size} chunks "
                             "missing; run reachability() again with the same settings to finish it")
        grid = Grid(meta["grid"]["lower"], meta["grid"]["voxel"], tuple(meta["grid"]["shape"]))
        arrays = [g["count"][:].reshape(grid.shape), g["manipulability"][:].reshape(grid.shape),
                  g["joint_margin"][:].reshape(grid.shape), g["chunk_seconds"][:], g["rotations"][:]]
        for a in arrays:
            a.setflags(write=False)
        return cls(meta["robot"]["name"], grid, meta["orientations"]["mode"], arrays[4], arrays[0], arrays[1],
                   arrays[2], arrays[3], 0, 0.0, "store", path, meta)

    def summary(self) -> dict[str, Any]:
        """Headline numbers, JSON-safe."""
        reached = self.reached
        bound = self.settings.get("reach_bound", {})
        outside = 0
        if bound.get("radius") is not None:
            d = np.linalg.norm(self.grid.centers() - np.array(bound["centre"]), axis=1)
            outside = int((d > bound["radius"]).sum())
        return {
            "robot": self.robot, "mode": self.mode, "voxels": self.grid.size, "shape": list(self.grid.shape),
            "voxel": self.grid.voxel, "lower": self.grid.lower.tolist(), "upper": self.grid.upper.tolist(),
            "orientations": self.orientations, "problems": self.grid.size * self.orientations,
            "reached_problems": int(self.count.sum()),
            "voxels_reached": int((self.count > 0).sum()),
            "voxels_fully_reached": int((self.count == self.orientations).sum()),
            "voxels_outside_sure_reach": outside,
            "mean_reached_fraction": float(reached.mean()),
            "best_manipulability": float(self.manipulability.max()),
            "chunks": self.chunks, "chunks_computed": self.chunks_computed,
            "elapsed": self.elapsed, "scheduler": self.scheduler, "store": self.store,
        }


# ---------------------------------------------------------------------- the map
def reachability(
    robot: Robot,
    *,
    region: ArrayLike | None = None,
    voxel: float | None = None,
    mode: Mode = "pose",
    orientations: int | None = None,
    approach: ArrayLike | None = None,
    axis: Literal["x", "y", "z"] = "z",
    method: str = "lm",
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 30,
    joint_limits: Literal["reject", "project"] = "reject",
    seed: int = 0,
    scheduler: str | Any | None = None,
    workers: int | None = None,
    chunk_voxels: int | None = None,
    connect_timeout: float = 10.0,
    store: str | os.PathLike[str] | None = None,
    overwrite: bool = False,
    force: bool = False,
    show_progress: bool | None = None,
) -> ReachabilityMap:
    """Compute a reachability map of ``robot`` (see the module docstring for the method).

    Args:
        robot: The robot.
        region: Box (2, 3) [[x, y, z] lower, upper] in the world frame [m];
            :func:`reach_region` (the robot's bounding reach) when None.
        voxel: Voxel edge [m]; the region's longest side / 12 when None.
        mode: One of :data:`MODES`.
        orientations: Orientations K per voxel: SO(3) samples for ``"pose"`` (default 32),
            approach directions over the sphere for ``"axis"`` (default: the one
            ``approach``); must be 1 or None for ``"position"``.
        approach: For ``"axis"``: the single approach direction (3,) of the tool ``axis``;
            (0, 0, -1) when neither it nor ``orientations`` is given.
        axis: The tool axis of ``"axis"`` mode.
        method, position_tolerance, orientation_tolerance, max_iterations, max_restarts,
        joint_limits: Passed to :func:`kinverse.solve_batch` [m], [rad]. Fewer restarts
            than ``solve``'s 500, as many voxels of a box are unreachable and each such
            problem spends all its restarts. IK from random restarts can miss a reachable
            target, so ``count`` is a lower bound: on a slice of a Panda pose map, 10 restarts found
            96 % and 30 restarts 99.4 % of what 100 found, at 2.3x the cost of 10.
        seed: Base seed; problem (v, k) uses ``seed + v K + k``.
        scheduler: None (Dask's threads if Dask is installed, else in-process), one of
            :data:`SCHEDULERS`, a ``dask.distributed`` address, or a ``distributed.Client``.
        workers: Local threads or processes (``os.cpu_count()`` when None); not allowed
            with a cluster, whose size is its own.
        chunk_voxels: Voxels per chunk (the unit of work and of the store); about 1024
            problems per chunk when None.
        connect_timeout: How long to wait for a cluster's scheduler to answer [s].
        store: Path of a Zarr store to write chunks to as they complete and to resume from.
        overwrite: Delete an existing store and start over, instead of resuming it (or
            refusing it when it was made for other settings).
        force: Accept more than :data:`MAX_PROBLEMS` problems.
        show_progress: Draw a progress bar over chunks (default: when stderr is a terminal).

    Returns:
        A :class:`ReachabilityMap`.

    Raises:
        InputError: for a bad region, voxel, orientation count or approach, a grid with no
            cells or above :data:`MAX_PROBLEMS` without ``force``, a store that belongs to
            another map, or a scheduler that does not answer within ``connect_timeout``.
        SolverError: for an unknown mode, scheduler name, axis or solver setting.
        MissingDependencyError: for Dask or Zarr features without them installed.

    Examples:
        >>> from kinverse import robots, reachability
        >>> m = reachability(robots.load("planar2r"), mode="position", voxel=0.5,
        ...                  scheduler="in-process")
        >>> m.grid.shape, int(m.count.sum()) > 0
        ((8, 8, 1), True)
    """
    start = time.perf_counter()
    job, meta = _prepare(robot, region, voxel, mode, orientations, approach, axis, method, position_tolerance,
                         orientation_tolerance, max_iterations, max_restarts, joint_limits, seed, chunk_voxels,
                         force)
    kind, client, own_client, n_workers = resolve_scheduler(scheduler, workers, connect_timeout)
    path = None if store is None else os.fspath(store)
    where = kind if client is None else f"dask.distributed {client.scheduler.address}"
    try:
        sink = Sink(job, path, meta, overwrite)
        missing = [int(c) for c in np.flatnonzero(~sink.done)]
        ticks = progress(range(len(missing)), len(missing), "reach chunks", enabled=show_progress)
        next(ticks, None)

        def take(result: tuple) -> None:
            sink.write(result)
            next(ticks, None)

        if missing:
            if kind == "in-process":
                local = with_threads(job, n_workers)
                for result in chunks_in_process(local, missing):
                    take(result)
            elif kind in ("threads", "processes"):
                chunks_dask_local(job, missing, kind, n_workers, take)
            else:
                token = hashlib.sha256(json.dumps(meta, sort_keys=True).encode()).hexdigest()[:16]
                for result in chunks_distributed(job, missing, client, token):
                    take(result)
        for _ in ticks:  # close the bar when nothing was missing
            pass
    finally:
        if own_client:
            client.close()
    shape = job.grid.shape
    arrays = [sink.count.reshape(shape), sink.manip.reshape(shape), sink.margin.reshape(shape), sink.seconds,
              job.rotations]
    arrays = [a.copy() for a in arrays]
    for a in arrays:
        a.setflags(write=False)
    return ReachabilityMap(robot.name, job.grid, job.mode, arrays[4], arrays[0], arrays[1], arrays[2], arrays[3],
                           len(missing), time.perf_counter() - start, where, path, meta)


def _prepare(robot: Robot, region: ArrayLike | None, voxel: float | None, mode: str, orientations: int | None,
             approach: ArrayLike | None, axis: str, method: str, position_tolerance: float,
             orientation_tolerance: float, max_iterations: int, max_restarts: int, joint_limits: str,
             seed: int, chunk_voxels: int | None, force: bool) -> tuple[Job, dict[str, Any]]:
    if not isinstance(robot, Robot):
        raise InputError(f"robot must be a kinverse.Robot, got {type(robot).__name__}")
    if mode not in MODES:
        raise SolverError(f"unknown reachability mode {mode!r}; valid modes are {list(MODES)}")
    if axis not in ("x", "y", "z"):
        raise SolverError(f"axis must be one of ['x', 'y', 'z'], got {axis!r}")
    box = reach_region(robot) if region is None else _region(region)
    if voxel is None:
        longest = float((box[1] - box[0]).max())
        if longest <= 0.0:
            raise InputError("the region has zero extent on every axis; give voxel explicitly")
        voxel = longest / _DEFAULT_CELLS
    grid = Grid.cover(box, voxel)
    axis_index = None
    if mode == "pose":
        if approach is not None:
            raise InputError("approach applies to mode='axis' only")
        rotations = so3_grid(_DEFAULT_ORIENTATIONS["pose"] if orientations is None else orientations)
    elif mode == "position":
        if approach is not None or orientations not in (None, 1):
            raise InputError(f"mode='position' has one problem per voxel: orientations must be 1 or None "
                             f"and approach None, got {orientations!r} and {approach!r}")
        rotations = np.eye(3)[np.newaxis]
    else:
        axis_index = "xyz".index(axis)
        if approach is not None:
            if orientations not in (None, 1):
                raise InputError(f"give either one approach direction or orientations={orientations!r} "
                                 "directions over the sphere, not both")
            try:
                d = np.array(approach, dtype=float)
            except (TypeError, ValueError):
                raise InputError(f"approach must be a direction (3,), got {approach!r}") from None
            if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
                raise InputError(f"approach must be a finite non-zero direction (3,), got {approach!r}")
            directions = d[np.newaxis] / np.linalg.norm(d)
        elif orientations is None:
            directions = np.array([[0.0, 0.0, -1.0]])
        else:
            directions = sphere_grid(orientations)
        rotations = np.stack([_rotation_with_axis(dk, axis_index) for dk in directions])
    K = rotations.shape[0]
    problems = grid.size * K
    if problems > MAX_PROBLEMS and not force:
        raise InputError(f"the map has {grid.size} voxels x {K} orientations = {problems} IK problems, above "
                         f"the limit of {MAX_PROBLEMS}; use a larger voxel or fewer orientations, or "
                         "force=True (--force)")
    if chunk_voxels is None:
        chunk_voxels = max(1, _CHUNK_PROBLEMS // K)
    elif isinstance(chunk_voxels, bool) or not isinstance(chunk_voxels, (int, np.integer)) or chunk_voxels < 1:
        raise SolverError(f"chunk_voxels must be a positive integer, got {chunk_voxels!r}")
    solver = (("method", method), ("position_tolerance", position_tolerance),
              ("orientation_tolerance", orientation_tolerance), ("max_iterations", max_iterations),
              ("max_restarts", max_restarts), ("joint_limits", joint_limits))
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        raise SolverError(f"seed must be an integer in [0, 2**63), got {seed!r}")
    rotations.setflags(write=False)
    # Rows the robot cannot move (a planar arm's z) would make every manipulability 0.
    moving = robot.moving_rows
    rows = tuple(r for r in ((0, 1, 2) if mode == "position" else range(6)) if moving[r])
    centre, radius = sure_reach(robot)
    # Grown by the position tolerance (a success may sit that far from a reachable point)
    # and by a rounding margin, so no voxel the solver could reach is ever skipped.
    radius += positive_float(position_tolerance, "position_tolerance", "m") + 1e-9 * (1.0 + radius)
    bound = (tuple(float(x) for x in centre), float(radius))
    job = Job(robot, grid, mode, axis_index, rotations, solver, int(seed), int(min(chunk_voxels, grid.size)),
               rows, bound)  # type: ignore[arg-type]
    _check_solver(job)
    return job, metadata(job)


def _check_solver(job: Job) -> None:
    """Validate the solver settings here, before any chunk is sent anywhere."""
    from kinverse.solve import solve_batch

    empty = np.empty((0, 3)) if job.mode == "position" else np.empty((0, 4, 4))
    solve_batch(job.robot, empty, task=job.task(), workers=1, **dict(job.solver))
    for name in ("position_tolerance", "orientation_tolerance"):
        value = dict(job.solver)[name]
        if not isinstance(value, (int, float, np.floating)) or isinstance(value, bool):
            raise SolverError(f"{name} must be a number, got {value!r}")


# ---------------------------------------------------------------------- pictures
def plot_slice(rmap: ReachabilityMap, axis: Literal["x", "y", "z"] = "z", index: int | None = None,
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


def plot_points(rmap: ReachabilityMap, ax: Any = None, quantity: Quantity = "reached",
                minimum: float = 0.0) -> Any:
    """A 3-D scatter of the voxel centres whose ``reached`` fraction exceeds ``minimum``,
    coloured by ``quantity``.

    Returns:
        The ``PathCollection`` drawn on a 3-D axes (new figure when ``ax`` is None). Never shows.
    """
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


# ---------------------------------------------------------------------- command line
def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``kinverse reach`` to the CLI's subcommands."""
    text = "workspace and reachability map, locally or on a Dask cluster"
    p = sub.add_parser("reach", help=text, description=text[0].upper() + text[1:] + ".",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="examples:\n  kinverse reach panda --voxel 0.1 --store panda.zarr --plot pictures\n"
                              "  kinverse reach panda --mode axis --approach 0 0 -1 --scheduler tcp://head:8786\n"
                              "  kinverse reach planar2r --mode position --voxel 0.05 --json")
    p.add_argument("robot", help="a built-in robot name (see 'kinverse robots') or a URDF path")
    p.add_argument("--base-link", help="URDF base link (default: the root)")
    p.add_argument("--tip-link", help="URDF tip link (default: the single leaf)")
    p.add_argument("--mode", default="pose", help=f"one of {list(MODES)} (default pose)")
    p.add_argument("--orientations", type=int, help="orientations per voxel (pose: default 32; axis: "
                                                    "directions over the sphere)")
    p.add_argument("--approach", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="axis mode: one approach direction (default 0 0 -1)")
    p.add_argument("--axis", default="z", help="axis mode: the tool axis (x, y or z; default z)")
    p.add_argument("--voxel", type=float, help="voxel edge [m] (default: longest side / 12)")
    p.add_argument("--region", type=float, nargs=6, metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
                   help="box to map [m] (default: the robot's bounding reach)")
    p.add_argument("--scheduler", help=f"one of {list(SCHEDULERS)} or a dask.distributed address "
                                       "(default: Dask threads, or in-process without Dask)")
    p.add_argument("--workers", type=int, help="local threads or processes (default: all cores)")
    p.add_argument("--chunk-voxels", type=int, help="voxels per chunk (default ~1024 problems per chunk)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for a cluster (default 10)")
    p.add_argument("--store", help="Zarr store to write as chunks complete and to resume from")
    p.add_argument("--overwrite", action="store_true", help="delete an existing store and start over")
    p.add_argument("--force", action="store_true", help=f"allow more than {MAX_PROBLEMS} problems")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--max-restarts", type=int, default=30, help="IK restarts per problem (default 30)")
    p.add_argument("--max-iterations", type=int, default=5000, help="IK iterations per problem (default 5000)")
    p.add_argument("--plot", metavar="FOLDER", help="write reach_slice.png and reach_points.png there")
    p.add_argument("--json", action="store_true", help="machine-readable output (JSON on stdout)")
    # SUPPRESS keeps the top-level value when the flag is not repeated after the subcommand.
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show the traceback of an error")
    p.set_defaults(run=run_cli)


def run_cli(args: argparse.Namespace) -> int:
    """Run ``kinverse reach``; 0 on success."""
    from kinverse._io import prepare_folder, write_atomic
    from kinverse.model import robots

    name = args.robot
    robot = (Robot.from_urdf(name, base_link=args.base_link, tip_link=args.tip_link)
             if name.endswith(".urdf") or "/" in name else robots.load(name))
    if args.plot is not None:
        require("matplotlib", "plot")  # fail before the run, not after
        prepare_folder(args.plot, ["reach_slice.png", "reach_points.png"], force=True)
    region = None if args.region is None else np.reshape(args.region, (2, 3))
    rmap = reachability(robot, region=region, voxel=args.voxel, mode=args.mode, orientations=args.orientations,
                        approach=args.approach, axis=args.axis, seed=args.seed, max_restarts=args.max_restarts,
                        max_iterations=args.max_iterations, scheduler=args.scheduler, workers=args.workers,
                        chunk_voxels=args.chunk_voxels, connect_timeout=args.timeout, store=args.store,
                        overwrite=args.overwrite, force=args.force)
    summary = rmap.summary()
    if args.plot is not None:
        for file, draw in (("reach_slice.png", plot_slice), ("reach_points.png", plot_points)):
            figure = draw(rmap).figure
            write_atomic(os.path.join(args.plot, file), lambda tmp, f=figure: f.savefig(tmp, format="png", dpi=120))
        summary["plots"] = [os.path.join(args.plot, f) for f in ("reach_slice.png", "reach_points.png")]
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    s = summary
    print(f"{s['robot']} {s['mode']} map: {s['shape'][0]}x{s['shape'][1]}x{s['shape'][2]} voxels of "
          f"{s['voxel']:.4g} m x {s['orientations']} orientations = {s['problems']} problems")
    print(f"region [m]: {np.round(s['lower'], 4).tolist()} .. {np.round(s['upper'], 4).tolist()}")
    print(f"reached: {s['reached_problems']} problems; {s['voxels_reached']} voxels at least once, "
          f"{s['voxels_fully_reached']} with every orientation; mean fraction {s['mean_reached_fraction']:.3f}")
    print(f"chunks: {s['chunks_computed']} computed of {s['chunks']} on {s['scheduler']} in {s['elapsed']:.2f} s"
          + (f"; store {s['store']}" if s["store"] else ""))
    for path in s.get("plots", []):
        print(f"wrote {path}")
    return 0
