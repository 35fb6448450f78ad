"""Where every drawn link is: world poses of links from the robot's forward kinematics.

The scene never asks a robot for more than :meth:`LinkFrames.poses`: one (L, 4, 4) array
of link poses per configuration. For a serial :class:`~kinverse.Robot` the poses come from
:meth:`~kinverse.Robot.frames` (joint frames after their motion, which are the URDF child
links' frames, and the tool); links the chain does not move (the base, links hung on fixed
joints, or on joints off the chain such as fingers) ride on their nearest moving ancestor at
a constant offset computed once from the URDF tree (off-chain joints at zero). For a whole
:class:`~kinverse.Model` (:func:`model_frames`, in :mod:`kinverse.viewer.tree_frames`) every
link is one of the model's frames and rides on its own pose from :meth:`kinverse.Model.fk`.

The skeleton (:attr:`LinkFrames.segments`) is what the primitive fallback draws: one
capsule per link from its frame's origin to the origin of the next joint, in the link's
frame, so it moves rigidly with the link.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import ModelError
from kinverse.model.robot import Robot
from kinverse.transforms import invert, transform
from kinverse.viewer.meshes import Description

__all__ = ["LinkFrames", "link_frames", "marker_pose"]

FloatArray = NDArray[np.float64]


def marker_pose(position: ArrayLike, direction: ArrayLike) -> FloatArray:
    """A pose (4, 4) at ``position`` (3,) whose z axis is the unit ``direction`` (3,)."""
    z = np.asarray(direction, dtype=float)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return transform(np.column_stack([x, np.cross(z, x), z]), np.asarray(position, dtype=float))


@dataclass(frozen=True, eq=False)
class LinkFrames:
    """Links of a robot and how to pose them.

    Attributes:
        source: q (n,) -> the poses (R, 4, 4) links ride on (a chain's ``frames(q)``, a
            model's ``fk(q)``).
        names: Link names (L,).
        anchor: Per link, the row of ``source(q)`` it rides on, -1 for the world (L,).
        offset: Per link, its pose in the anchor's frame (L, 4, 4).
        markers: Per coordinate, (link index, pose (4, 4) of its marker in that link's frame,
            z along the joint axis), or None where no drawn link carries it.
        segments: Skeleton capsules: (link index, start (3,), end (3,)) in the link's frame [m].
    """

    source: Callable[[FloatArray], FloatArray]
    names: tuple[str, ...]
    anchor: NDArray[np.int64]
    offset: FloatArray
    markers: tuple[tuple[int, FloatArray] | None, ...]
    segments: tuple[tuple[int, FloatArray, FloatArray], ...]

    def poses(self, q: ArrayLike) -> FloatArray:
        """World poses (L, 4, 4) of every link at configuration q (n,)."""
        rows = self.source(np.array(q, dtype=float))  # a writable copy: one compiled signature
        world = np.concatenate([rows, np.eye(4)[None]])  # row -1 is the world
        return np.einsum("lij,ljk->lik", world[self.anchor], self.offset)


def _chain_skeleton(robot: Robot) -> list[tuple[int, FloatArray, FloatArray]]:
    """Capsules of the bare chain: base -> first joint, joint i -> joint i + 1, last -> tool.

    Link k (k = 0 the base, k = i + 1 the link moved by joint i) gets the segment to the
    next joint's origin, which is constant in its frame.
    """
    n = robot.dof
    segments = [(0, np.zeros(3), (robot.base @ robot.joints[0].origin)[:3, 3])]
    for i in range(n):
        after = robot.joints[i + 1].origin if i + 1 < n else robot.tool
        segments.append((i + 1, np.zeros(3), after[:3, 3].copy()))
    return segments


def link_frames(robot: Robot, description: Description | None = None) -> LinkFrames:
    """The links to draw for a robot, with the URDF's extra links when a description is given.

    Without a description the links are the base (world frame), one per joint (its frame
    after the motion) and the tool. With one, every URDF link that the chain's links can
    place is added at its constant offset from its nearest moving ancestor.

    Raises:
        ModelError: when the description does not contain the robot's chain.
    """
    if not isinstance(robot, Robot):
        raise ModelError(f"the viewer draws a kinverse Robot, got {type(robot).__name__}")
    n = robot.dof
    base_name = robot.base_link or "base"
    joint_names = [j.child or f"link{i + 1}" for i, j in enumerate(robot.joints)]
    names = [base_name, *joint_names]
    anchor = [-1, *range(n)]
    offset = [np.eye(4)] * (n + 1)
    tip = robot.tip_link or "tool"
    if tip not in names:
        names.append(tip)
        anchor.append(n)
        offset.append(np.eye(4))
    segments = _chain_skeleton(robot)
    if description is not None:
        placed = {name: (a, o) for name, a, o in zip(names, anchor, offset)}
        missing = [name or f"(joint {j.name!r} names no child link)" for name, j in
                   zip((j.child for j in robot.joints), robot.joints) if name not in description.visuals]
        if robot.base_link not in description.visuals:
            missing.insert(0, robot.base_link or "(no base link)")
        if missing:
            raise ModelError(f"the description {description.source} has no links {missing} of robot {robot.name!r}")

        def root_pose(link: str, depth: int = 0) -> FloatArray:
            """Pose of a link in the URDF root's frame, off-chain joints at zero."""
            if link not in description.parents or depth > len(description.parents):
                return np.eye(4)
            parent, origin, _ = description.parents[link]
            return root_pose(parent, depth + 1) @ origin

        base_root = root_pose(base_name) if robot.base_link else np.eye(4)
        for link in description.visuals:
            if link in placed:
                continue
            ancestor, carried, depth = link, np.eye(4), 0
            while ancestor not in placed and ancestor in description.parents and depth <= len(description.parents):
                parent, origin, _ = description.parents[ancestor]
                carried = origin @ carried
                ancestor, depth = parent, depth + 1
            if ancestor in placed:
                a, o = placed[ancestor]
                placed[link] = (a, o @ carried)
            else:  # above or beside the base link: fixed in the world
                placed[link] = (-1, invert(base_root) @ root_pose(link))
            names.append(link)
            anchor.append(placed[link][0])
            offset.append(placed[link][1])
    markers = tuple((i + 1, marker_pose(np.zeros(3), j.axis)) for i, j in enumerate(robot.joints))
    return LinkFrames(robot.frames, tuple(names), np.array(anchor, dtype=np.int64), np.array(offset), markers,
                      tuple(segments))
