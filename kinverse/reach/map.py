"""A reachability map (:class:`ReachabilityMap`) and the call that computes it (:func:`reachability`).

Every (voxel, orientation) pair is one inverse-kinematics problem; the voxels (C order) are
split into chunks, each an independent task for :mod:`kinverse.reach.engine`; finished
chunks are kept in memory and, with ``store=``, in a Zarr store (:mod:`kinverse.reach.store`)
that the same call resumes.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from kinverse._io import progress
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.reach.engine import (
    ChunkResult,
    Job,
    chunks_dask_local,
    chunks_distributed,
    chunks_in_process,
    resolve_scheduler,
    with_threads,
)
from kinverse.reach.grid import Grid
from kinverse.reach.settings import ReachSettings, build_job
from kinverse.reach.store import Store, metadata, read_store

__all__ = ["QUANTITIES", "ReachabilityMap", "reachability"]

FloatArray = NDArray[np.float64]
Quantity = Literal["reached", "manipulability", "joint_margin"]

#: Valid quantity names of :meth:`ReachabilityMap.quantity`.
QUANTITIES: tuple[str, ...] = get_args(Quantity)
_RUN_OPTIONS = ("scheduler", "workers", "connect_timeout", "store", "overwrite", "show_progress")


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
        if not isinstance(name, str) or name not in QUANTITIES:
            raise InputError(f"unknown map quantity {name!r}; valid quantities are {list(QUANTITIES)}")
        return np.asarray(self.reached if name == "reached" else getattr(self, name), dtype=float)

    @classmethod
    def open(cls, store: str | os.PathLike[str]) -> ReachabilityMap:
        """Read a finished map back from its Zarr store; no robot or settings needed.

        Every chunk is verified against its digest and the rotations against the settings.

        Raises:
            InputError: naming the store and what is wrong: it is not a kinverse
                reachability store, its metadata or an array is unreadable, missing or
                resized, its rotations are damaged, or some chunks were never computed or
                are damaged (run :func:`reachability` again with the same settings to
                compute or repair them).
        """
        if not isinstance(store, (str, os.PathLike)):
            raise InputError(f"store must be the path of a kinverse reachability store, got {type(store).__name__}")
        path = os.fspath(store)
        meta, contents = read_store(path)
        grid = Grid(meta["grid"]["lower"], meta["grid"]["voxel"], tuple(meta["grid"]["shape"]))
        if contents.rotations is None:  # read_store refuses such a store; a guard for the type
            raise InputError(f"the store {path!r} has no readable rotations")
        count = contents.count.reshape(grid.shape)
        manip, margin = contents.manip.reshape(grid.shape), contents.margin.reshape(grid.shape)
        for a in (count, manip, margin, contents.seconds, contents.rotations):
            a.setflags(write=False)
        return cls(meta["robot"]["name"], grid, meta["orientations"]["mode"], contents.rotations, count, manip,
                   margin, contents.seconds, 0, 0.0, "store", path, meta)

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


class _Memory:
    """The map's arrays when no store is kept (the same interface as :class:`Store`)."""

    def __init__(self, job: Job) -> None:
        self.job = job
        self.count = np.zeros(job.grid.size, dtype=np.int32)
        self.manip = np.zeros(job.grid.size)
        self.margin = np.zeros(job.grid.size)
        self.seconds = np.zeros(job.chunks)
        self.done = np.zeros(job.chunks, dtype=bool)

    def write(self, result: ChunkResult) -> None:
        pass

    def close(self) -> None:
        pass


def _keep(sink: Store | _Memory, result: ChunkResult) -> None:
    chunk, count, manip, margin, seconds = result
    lo, hi = sink.job.span(chunk)
    sink.write(result)
    sink.count[lo:hi] = count
    sink.manip[lo:hi] = manip
    sink.margin[lo:hi] = margin
    sink.seconds[chunk] = seconds
    sink.done[chunk] = True


def reachability(robot: Robot, settings: ReachSettings | None = None, *, scheduler: str | Any | None = None,
                 workers: int | None = None, connect_timeout: float = 10.0,
                 store: str | os.PathLike[str] | None = None, overwrite: bool = False,
                 show_progress: bool | None = None, **map_settings: Any) -> ReachabilityMap:
    """Compute a reachability map of ``robot`` (see :mod:`kinverse.reach` for the method).

    What the map is comes from ``settings`` (a :class:`ReachSettings`) and/or its fields as
    keywords (``region``, ``voxel``, ``mode``, ``orientations``, ``approach``, ``axis``,
    ``method``, ``position_tolerance``, ``orientation_tolerance``, ``max_iterations``,
    ``max_restarts``, ``joint_limits``, ``seed``, ``chunk_voxels``, ``force``; keywords
    override ``settings``); how it runs from the other keywords.

    Args:
        robot: The robot.
        settings: The map's settings; :class:`ReachSettings` defaults when None.
        scheduler: None (Dask's threads if Dask is installed, else in-process), one of
            :data:`kinverse.reach.SCHEDULERS`, a ``dask.distributed`` address, or a
            ``distributed.Client``.
        workers: Local threads or processes (``os.cpu_count()`` when None); not allowed
            with a cluster, whose size is its own.
        connect_timeout: How long to wait for a cluster's scheduler to answer [s].
        store: Path of a Zarr store to write chunks to as they complete and to resume from;
            chunks missing or damaged in it are computed again.
        overwrite: Replace a store kinverse made for other settings, instead of refusing it.
            A folder kinverse does not identify as its own store, or one holding files it did
            not write, is never deleted.
        show_progress: Draw a progress bar over chunks (default: when stderr is a terminal).
        **map_settings: Fields of :class:`ReachSettings`.

    Returns:
        A :class:`ReachabilityMap`.

    Raises:
        InputError: for a bad region, voxel, orientation count or approach, a grid with no
            cells or above :data:`kinverse.reach.MAX_PROBLEMS` without ``force``, a store that
            belongs to another map or is in use by another run, a folder that is not a
            kinverse store, or a scheduler that does not answer within ``connect_timeout``.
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
    unknown = sorted(set(map_settings) - set(ReachSettings.names()))
    if unknown:
        raise InputError(f"reachability() got unknown keyword {', '.join(map(repr, unknown))}; valid ones are "
                         f"{list(ReachSettings.names()) + list(_RUN_OPTIONS)}")
    if settings is None:
        settings = ReachSettings(**map_settings)
    elif not isinstance(settings, ReachSettings):
        raise InputError(f"settings must be a kinverse.reach.ReachSettings, got {type(settings).__name__}")
    elif map_settings:
        settings = replace(settings, **map_settings)
    job = build_job(robot, settings)
    meta = metadata(job)
    kind, client, own_client, n_workers = resolve_scheduler(scheduler, workers, connect_timeout)
    path = None if store is None else os.fspath(store)
    where = kind if client is None else f"dask.distributed {client.scheduler.address}"
    sink: Store | _Memory | None = None
    try:
        sink = kept = _Memory(job) if path is None else Store(path, job, meta, overwrite)
        missing = [int(c) for c in np.flatnonzero(~sink.done)]
        ticks = progress(range(len(missing)), len(missing), "reach chunks", enabled=show_progress)
        next(ticks, None)

        def take(result: ChunkResult) -> None:
            _keep(kept, result)
            next(ticks, None)

        if missing:
            if kind == "in-process":
                for result in chunks_in_process(with_threads(job, n_workers), missing):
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
        if sink is not None:
            sink.close()
        if own_client:
            client.close()
    shape = job.grid.shape
    count = kept.count.reshape(shape).copy()
    manip, margin = kept.manip.reshape(shape).copy(), kept.margin.reshape(shape).copy()
    seconds, rotations = kept.seconds.copy(), job.rotations.copy()
    for a in (count, manip, margin, seconds, rotations):
        a.setflags(write=False)
    return ReachabilityMap(robot.name, job.grid, job.mode, rotations, count, manip, margin, seconds,
                           len(missing), time.perf_counter() - start, where, path, meta)
