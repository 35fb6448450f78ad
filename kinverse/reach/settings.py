"""What a reachability map is: :class:`ReachSettings`, and the :class:`~kinverse.reach.engine.Job` built from it.

The settings are everything that decides the map's values (the region and voxel, the
orientations, the solver and its seed, the chunking); two runs with equal settings on the
same robot give the same map bit for bit, and a store is resumed only by a run with the
same settings. How a run is executed (scheduler, workers, store path) is not part of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Literal, get_args

import numpy as np

from kinverse._validate import positive_int, positive_scalar, real_array
from kinverse.exceptions import InputError, SolverError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.reach.engine import Job
from kinverse.reach.grid import Grid, as_region, reach_region, sure_reach
from kinverse.reach.orientations import positive_count, rotation_with_axis, so3_grid, sphere_grid
from kinverse.solve import solve_batch

__all__ = ["MAX_PROBLEMS", "MODES", "ReachSettings", "build_job"]

Mode = Literal["pose", "axis", "position"]

#: Valid ``mode`` names.
MODES: tuple[str, ...] = get_args(Mode)

#: Largest number of (voxel, orientation) problems accepted without ``force=True``: at
#: the ~5 k problems per second per core measured on a bounding-box Panda map
#: (benchmarks/results/reach.md) about an hour of one core; the per-voxel arrays stay
#: well under 1 GB. Larger maps are for a cluster, and ``force``.
MAX_PROBLEMS = 20_000_000

# Target problems per chunk: ~0.1-0.2 s of work, large against Dask's ~1 ms per task, small
# enough that two workers finish a small map together.
_CHUNK_PROBLEMS = 1024
_DEFAULT_CELLS = 12
_DEFAULT_ORIENTATIONS = {"pose": 32, "axis": 1, "position": 1}


@dataclass(frozen=True)
class ReachSettings:
    """The settings that define a reachability map (frozen; numbers converted to Python types).

    Attributes:
        region: Box (2, 3) [[x, y, z] lower, upper] in the world frame [m]; the robot's
            bounding reach (:func:`kinverse.reach.reach_region`) when None.
        voxel: Voxel edge [m]; the region's longest side / 12 when None.
        mode: One of :data:`MODES`.
        orientations: Orientations K per voxel: SO(3) samples for ``"pose"`` (default 32),
            approach directions over the sphere for ``"axis"`` (default: the one
            ``approach``); must be 1 or None for ``"position"``.
        approach: For ``"axis"``: the single approach direction (3,) of the tool ``axis``;
            (0, 0, -1) when neither it nor ``orientations`` is given.
        axis: The tool axis of ``"axis"`` mode.
        method: Passed to :func:`kinverse.solve_batch`.
        position_tolerance: Passed to :func:`kinverse.solve_batch` [m].
        orientation_tolerance: Passed to :func:`kinverse.solve_batch` [rad].
        max_iterations: Passed to :func:`kinverse.solve_batch`.
        joint_limits: Passed to :func:`kinverse.solve_batch`.
        max_restarts: Passed to :func:`kinverse.solve_batch`. Fewer restarts
            than ``solve``'s 500, as many voxels of a box are unreachable and each such
            problem spends all its restarts; ``count`` is a lower bound (on a slice of a
            Panda pose map, 10 restarts found 96 % and 30 restarts 99.4 % of what 100 found).
        seed: Base seed; problem (v, k) uses ``seed + v K + k``.
        chunk_voxels: Voxels per chunk (the unit of work and of the store); about 1024
            problems per chunk when None.
        force: Accept more than :data:`MAX_PROBLEMS` problems.

    Raises:
        SolverError: for an unknown mode or axis, or a solver setting that is not a
            number of the right kind (numpy scalars are accepted and converted).
        InputError: for a bad orientation count.
    """

    region: Any = None
    voxel: float | None = None
    mode: Mode = "pose"
    orientations: int | None = None
    approach: Any = None
    axis: Literal["x", "y", "z"] = "z"
    method: str = "lm"
    position_tolerance: float = 1e-6
    orientation_tolerance: float = 1e-5
    max_iterations: int = 5000
    max_restarts: int = 30
    joint_limits: Literal["reject", "project"] = "reject"
    seed: int = 0
    chunk_voxels: int | None = None
    force: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.mode, str) or self.mode not in MODES:
            raise SolverError(f"unknown reachability mode {self.mode!r}; valid modes are {list(MODES)}")
        if not isinstance(self.axis, str) or self.axis not in ("x", "y", "z"):
            raise SolverError(f"axis must be one of ['x', 'y', 'z'], got {self.axis!r}")
        seed = positive_int(self.seed, "seed", minimum=0, error=SolverError)
        if seed >= 2**63:
            raise SolverError(f"seed must be an integer in [0, 2**63), got {self.seed!r}")
        converted = {
            "region": None if self.region is None else as_region(self.region),
            "voxel": None if self.voxel is None else positive_scalar(self.voxel, "voxel size [m]"),
            "orientations": None if self.orientations is None else positive_count(self.orientations, "orientations"),
            "position_tolerance": positive_scalar(self.position_tolerance, "position_tolerance [m]",
                                                  error=SolverError),
            "orientation_tolerance": positive_scalar(self.orientation_tolerance, "orientation_tolerance [rad]",
                                                     error=SolverError),
            "max_iterations": positive_int(self.max_iterations, "max_iterations", error=SolverError),
            "max_restarts": positive_int(self.max_restarts, "max_restarts", minimum=0, error=SolverError),
            "seed": seed,
            "chunk_voxels": None if self.chunk_voxels is None
            else positive_int(self.chunk_voxels, "chunk_voxels", error=SolverError),
            "force": bool(self.force),
        }
        for name, value in converted.items():
            object.__setattr__(self, name, value)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The field names (the keywords :func:`kinverse.reachability` takes for them)."""
        return tuple(f.name for f in fields(cls))


def _rotations(settings: ReachSettings) -> tuple[np.ndarray, int | None]:
    mode, orientations, approach = settings.mode, settings.orientations, settings.approach
    if mode == "pose":
        if approach is not None:
            raise InputError("approach applies to mode='axis' only")
        return so3_grid(_DEFAULT_ORIENTATIONS["pose"] if orientations is None else orientations), None
    if mode == "position":
        if approach is not None or orientations not in (None, 1):
            raise InputError(f"mode='position' has one problem per voxel: orientations must be 1 or None "
                             f"and approach None, got {orientations!r} and {approach!r}")
        return np.eye(3)[np.newaxis], None
    axis_index = "xyz".index(settings.axis)
    if approach is not None:
        if orientations not in (None, 1):
            raise InputError(f"give either one approach direction or orientations={orientations!r} "
                             "directions over the sphere, not both")
        d = real_array(approach, "approach direction")
        if d.shape != (3,) or np.linalg.norm(d) < 1e-9:
            raise InputError(f"approach must be a finite non-zero direction (3,), got {approach!r}")
        directions = d[np.newaxis] / np.linalg.norm(d)
    elif orientations is None:
        directions = np.array([[0.0, 0.0, -1.0]])
    else:
        directions = sphere_grid(orientations)
    return np.stack([rotation_with_axis(dk, axis_index) for dk in directions]), axis_index


def build_job(robot: Robot, settings: ReachSettings) -> Job:
    """The :class:`~kinverse.reach.engine.Job` of a map: grid, rotations, solver, bound; every check done.

    Raises:
        InputError: for a bad robot, region, voxel, orientation count or approach, or a
            map above :data:`MAX_PROBLEMS` problems without ``force``.
        SolverError: for a solver setting :func:`kinverse.solve_batch` refuses.
    """
    check_robot(robot)
    box = reach_region(robot) if settings.region is None else settings.region
    voxel = settings.voxel
    if voxel is None:
        longest = float((box[1] - box[0]).max())
        if longest <= 0.0:
            raise InputError("the region has zero extent on every axis; give voxel explicitly")
        voxel = longest / _DEFAULT_CELLS
    grid = Grid.cover(box, voxel)
    rotations, axis_index = _rotations(settings)
    K = rotations.shape[0]
    problems = grid.size * K
    if problems > MAX_PROBLEMS and not settings.force:
        raise InputError(f"the map has {grid.size} voxels x {K} orientations = {problems} IK problems, above "
                         f"the limit of {MAX_PROBLEMS}; use a larger voxel or fewer orientations, or "
                         "force=True (--allow-large)")
    chunk_voxels = max(1, _CHUNK_PROBLEMS // K) if settings.chunk_voxels is None else settings.chunk_voxels
    solver = tuple((name, getattr(settings, name)) for name in (
        "method", "position_tolerance", "orientation_tolerance", "max_iterations", "max_restarts", "joint_limits"))
    rotations.setflags(write=False)
    # Rows the robot cannot move (a planar arm's z) would make every manipulability 0.
    moving = robot.moving_rows
    rows = tuple(r for r in ((0, 1, 2) if settings.mode == "position" else range(6)) if moving[r])
    centre, radius = sure_reach(robot)
    # Grown by the position tolerance (a success may sit that far from a reachable point)
    # and by a rounding margin, so no voxel the solver could reach is ever skipped.
    radius += settings.position_tolerance + 1e-9 * (1.0 + radius)
    bound = (tuple(float(x) for x in centre), float(radius) if math.isfinite(radius) else math.inf)
    job = Job(robot, grid, settings.mode, axis_index, rotations, solver, settings.seed,
              int(min(chunk_voxels, grid.size)), rows, bound)  # type: ignore[arg-type]
    # The solver settings are checked here, before any chunk is sent anywhere.
    empty = np.empty((0, 3)) if job.mode == "position" else np.empty((0, 4, 4))
    solve_batch(robot, empty, task=job.task(), workers=1, **dict(solver))
    return job
