"""The voxel grid of a reachability map, and the regions it covers.

A :class:`Grid` is a box of cubic voxels in the world frame, numbered in C order
(x slowest, z fastest). :func:`reach_region` is the default region, a box around
everything the tool can reach; :func:`sure_reach` a sphere the tool never leaves, used to
answer far voxels without inverse kinematics. Units [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_int, sample_within_limits
from kinverse.exceptions import InputError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot

__all__ = ["Grid", "as_region", "reach_region", "sure_reach"]

FloatArray = NDArray[np.float64]

#: Joint-space samples of the default region; the bounding box of their tool positions
#: is grown by REGION_PADDING of its size per side, as sampling misses the extremes.
REGION_SAMPLES = 4096
REGION_PADDING = 0.1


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
            region: Box (2, 3), ``[[x, y, z] lower, [x, y, z] upper]`` [m]; an axis of zero
                extent (a planar arm) gets one voxel centred on it.
            voxel: Edge length [m].

        Raises:
            InputError: for a region that is not (2, 3) finite with lower <= upper, or a
                non-positive voxel size.
        """
        box = as_region(region)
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


def as_region(region: ArrayLike) -> FloatArray:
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


def reach_region(robot: Robot, samples: int = REGION_SAMPLES, seed: int = 0) -> FloatArray:
    """The default map region: a box (2, 3) [m] around everything the tool can reach.

    The bounding box of the tool positions of ``samples`` configurations drawn uniformly
    within the joint limits (:func:`kinverse._validate.sample_within_limits`: unlimited
    revolute joints over [-pi, pi] rad, unlimited prismatic ones over [-1, 1] m), grown by 10 % of
    its size per side, then clipped to the sure bound: the cube of half-side L about the
    first joint's origin, L the sum of the link offsets, the tool offset and the largest
    prismatic travel (rotations do not change lengths, so |p_tool - p_0| <= L).
    """
    check_robot(robot)
    count = positive_int(samples, "samples (configurations drawn)")
    q = sample_within_limits(robot.lower, robot.upper, robot.prismatic,
                             np.random.default_rng(positive_int(seed, "seed", minimum=0)), count)
    p = robot.fk(q)[:, :3, 3]
    box = np.stack([p.min(axis=0), p.max(axis=0)])
    pad = REGION_PADDING * (box[1] - box[0])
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
    check_robot(robot)
    origin = (robot.base @ robot.compiled.origins[0])[:3, 3]
    links = robot.compiled.origins[1:, :3, 3]
    travel = np.where(robot.prismatic, np.maximum(np.abs(robot.lower), np.abs(robot.upper)), 0.0)
    return origin, float(np.linalg.norm(links, axis=1).sum() + np.linalg.norm(robot.tool[:3, 3]) + travel.sum())
