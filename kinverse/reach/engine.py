"""The engine behind :func:`kinverse.reachability`: chunks and where they run.

A :class:`Job` holds everything a worker needs; :func:`run_chunk` turns one chunk of
voxels into per-voxel results with :func:`kinverse.solve_batch`; the chunk runners send
chunks to this process, to Dask's local schedulers or to a ``dask.distributed`` cluster,
and hand each finished chunk back to this process (which alone writes the store,
:mod:`kinverse.reach.store`).
"""

from __future__ import annotations

import os
import socket
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from kinverse._validate import positive_int, positive_scalar
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, MissingDependencyError, SolverError, require
from kinverse.kinematics import manipulability
from kinverse.model.robot import Robot
from kinverse.reach.grid import Grid
from kinverse.solve import solve_batch

FloatArray = NDArray[np.float64]
Scheduler = Literal["threads", "processes", "in-process"]

#: Named local schedulers; anything else must be a ``dask.distributed`` address.
SCHEDULERS: tuple[str, ...] = get_args(Scheduler)
_ADDRESS_PREFIXES = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")
#: One chunk's result: (chunk, reached count (V,), best manipulability (V,), best joint margin (V,), seconds).
ChunkResult = tuple[int, NDArray[np.int32], NDArray[np.float64], NDArray[np.float64], float]


@dataclass(frozen=True, eq=False)
class Job:
    """Everything a worker needs to compute chunks; small and picklable."""

    robot: Robot
    grid: Grid
    mode: str
    axis: int | None
    rotations: FloatArray  # (K, 3, 3)
    solver: tuple[tuple[str, Any], ...]
    seed: int
    chunk_voxels: int
    rows: tuple[int, ...]  # Jacobian rows of the manipulability
    bound: tuple[tuple[float, float, float], float]  # sure_reach sphere, radius grown by the tolerance
    threads: int = 1

    @property
    def orientations(self) -> int:
        return int(self.rotations.shape[0])

    @property
    def chunks(self) -> int:
        return -(-self.grid.size // self.chunk_voxels)

    def task(self) -> Task:
        if self.mode == "position":
            return Task.position()
        if self.mode == "axis":
            return Task.position_and_axis("xyz"[self.axis or 0])
        return Task.pose()

    def span(self, chunk: int) -> tuple[int, int]:
        lo = chunk * self.chunk_voxels
        return lo, min(self.grid.size, lo + self.chunk_voxels)

    def within_bound(self, chunk: int) -> NDArray[np.bool_]:
        """Which voxels (V,) of a chunk are inside the sure-reach sphere (the rest cannot be reached)."""
        lo, hi = self.span(chunk)
        centre, radius = self.bound
        return np.linalg.norm(self.grid.centers(lo, hi) - np.array(centre), axis=1) <= radius

    def targets(self, chunk: int, voxels: NDArray[np.bool_]) -> tuple[FloatArray, NDArray[np.uint64]]:
        """Targets (V' K, 4, 4) or (V', 3) of the chunk's selected ``voxels`` and their seeds (V' K,)."""
        lo, hi = self.span(chunk)
        p = self.grid.centers(lo, hi)[voxels]
        K = self.orientations
        v = np.uint64(lo) + np.flatnonzero(voxels).astype(np.uint64)
        seeds = ((v[:, None] * np.uint64(K) + np.arange(K, dtype=np.uint64)).ravel()
                 + np.uint64(self.seed)).astype(np.uint64, copy=False)
        if self.mode == "position":
            return p, seeds
        T = np.zeros((p.shape[0], K, 4, 4))
        T[:, :, :3, :3] = self.rotations
        T[:, :, :3, 3] = p[:, None, :]
        T[:, :, 3, 3] = 1.0
        return T.reshape(-1, 4, 4), seeds


def joint_margin(robot: Robot, q: FloatArray) -> FloatArray:
    """min over joints of min(q - lower, upper - q) / (upper - lower), (M,) in [0, 1/2]; joints
    without finite limits do not count (1/2 when none has them)."""
    finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
    if not finite.any():
        return np.full(q.shape[0], 0.5)
    lo = robot.lower[finite]
    hi = robot.upper[finite]
    qf = q[:, finite]
    margin = np.minimum(qf - lo, hi - qf) / (hi - lo)
    return np.clip(margin.min(axis=1), 0.0, 0.5)


def run_chunk(job: Job, chunk: int) -> ChunkResult:
    """Solve one chunk: (chunk, reached count (V,), best manipulability (V,), best joint margin (V,), seconds)."""
    start = time.perf_counter()
    lo, hi = job.span(chunk)
    V, K = hi - lo, job.orientations
    near = job.within_bound(chunk)
    success = np.zeros((V, K), dtype=bool)
    w = np.zeros((V, K))
    margin = np.zeros((V, K))
    if near.any():
        targets, seeds = job.targets(chunk, near)
        result = solve_batch(job.robot, targets, task=job.task(), seeds=seeds, workers=job.threads,
                             **dict(job.solver))
        ok = np.asarray(result.success).reshape(-1, K)
        success[near] = ok
        hit = np.flatnonzero(ok.ravel())
        if hit.size:
            q = np.asarray(result.q)[hit]
            wn = np.zeros(ok.size)
            mn = np.zeros(ok.size)
            wn[hit] = manipulability(job.robot.jacobian(q), job.rows)
            mn[hit] = joint_margin(job.robot, q)
            w[near] = wn.reshape(-1, K)
            margin[near] = mn.reshape(-1, K)
    count = success.sum(axis=1).astype(np.int32)
    return chunk, count, w.max(axis=1), margin.max(axis=1), time.perf_counter() - start


# ---------------------------------------------------------------------- engine
def chunks_in_process(job: Job, missing: list[int]) -> Iterator[ChunkResult]:
    for chunk in missing:
        yield run_chunk(job, chunk)


def chunks_dask_local(job: Job, missing: list[int], scheduler: str, workers: int,
                       on_result: Callable[[ChunkResult], None]) -> None:
    dask = require("dask", "reach")
    from dask.callbacks import Callback

    def posttask(key: object, result: object, dsk: object, state: object, worker_id: object) -> None:
        # Runs in the thread that called compute, as each chunk finishes: the store grows as they do.
        if isinstance(result, tuple) and len(result) == 5:
            on_result(result)

    run = dask.delayed(run_chunk, pure=False)
    tasks = [run(job, c, dask_key_name=f"kinverse-reach-chunk-{c}") for c in missing]
    with Callback(posttask=posttask):
        dask.compute(*tasks, scheduler=scheduler, num_workers=workers)


def connect(address: str, timeout: float) -> Any:
    distributed = require("distributed", "reach")
    hint = "start one with 'dask scheduler', or pass scheduler=None for a local run"
    if address.startswith(("tcp://", "tls://")):
        # A plain TCP probe first: a closed port or a silent host fails here, within the
        # timeout, without a half-built Client left to complain when it is collected.
        host, _, port = address.split("://", 1)[1].rpartition(":")
        try:
            socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
        except (OSError, ValueError) as exc:
            raise InputError(f"no Dask scheduler answers at {address!r} within {timeout:g} s "
                             f"({type(exc).__name__}: {exc}); {hint}") from None
    try:
        return distributed.Client(address, timeout=timeout, set_as_default=False)
    except Exception as exc:  # noqa: BLE001  # whatever answered is no working scheduler (OSError, MemoryError...)
        raise InputError(f"no Dask scheduler answers at {address!r} within {timeout:g} s "
                         f"({type(exc).__name__}: {str(exc)[:200]}); {hint}") from None


def chunks_distributed(job: Job, missing: list[int], client: Any, token: str) -> Iterator[ChunkResult]:
    distributed = require("distributed", "reach")
    futures = [client.submit(run_chunk, job, c, key=f"kinverse-reach-{token}-{c}", pure=False)
               for c in missing]
    try:
        for future in distributed.as_completed(futures, loop=client.loop):
            try:
                result = future.result()
            except ImportError as exc:
                raise MissingDependencyError(
                    f"a Dask worker failed to import what a chunk needs ({exc}); install kinverse "
                    "(the same version) on every worker of the cluster") from None
            yield result
            future.release()
    finally:
        client.cancel([f for f in futures if not f.done()])


def with_threads(job: Job, threads: int) -> Job:
    return replace(job, threads=threads)


def resolve_scheduler(scheduler: object, workers: int | None, timeout: float) -> tuple[str, Any, bool, int]:
    """(kind, client or None, whether we own the client, local worker count)."""
    n = positive_int(workers, "workers", error=SolverError) if workers is not None else (os.cpu_count() or 1)
    if scheduler is None:
        try:
            import dask  # noqa: F401
        except ImportError:
            return "in-process", None, False, n
        return "threads", None, False, n
    if isinstance(scheduler, str):
        if scheduler in SCHEDULERS:
            if scheduler != "in-process":
                require("dask", "reach")
            return scheduler, None, False, n
        if not scheduler.startswith(_ADDRESS_PREFIXES):
            raise SolverError(f"unknown scheduler {scheduler!r}; valid schedulers are {list(SCHEDULERS)} "
                              f"or a dask.distributed address starting with one of {list(_ADDRESS_PREFIXES)}")
        if workers is not None:
            raise SolverError("workers applies to local schedulers only; a cluster's size is its own")
        seconds = positive_scalar(timeout, "connect_timeout [s]", error=SolverError)
        return "distributed", connect(scheduler, seconds), True, n
    distributed = sys.modules.get("distributed")
    if distributed is not None and isinstance(scheduler, distributed.Client):
        if workers is not None:
            raise SolverError("workers applies to local schedulers only; a cluster's size is its own")
        return "distributed", scheduler, False, n
    raise SolverError(f"scheduler must be None, one of {list(SCHEDULERS)}, a dask.distributed address "
                      f"or a distributed.Client, got {type(scheduler).__name__}")
