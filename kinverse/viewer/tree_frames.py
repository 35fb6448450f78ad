"""The links of a whole :class:`~kinverse.Model` (a URDF or MJCF tree) for the scene.

Every drawn link is one of the model's frames and rides on its pose from
:meth:`kinverse.Model.fk`, so the scene's transforms are the model's forward kinematics. The
capsule skeleton joins each link's origin to the anchor of each joint below it (the joint
origin, in the link's frame: constant, whatever the joints do), and a link with no joint
below gets a ball. A joint's marker sits on its parent link along the axis (a revolute joint's
axis is fixed in its parent's frame); when the parent is one of the frames MuJoCo's
multi-joint bodies hide, the marker goes on the first drawn link below through fixed joints.

The default target frames (:func:`default_frames`) are the tree's leaves, one per moving
joint they hang from (the farthest from it at home), so a hand with fingers and cameras gets
one gizmo, not one per finger.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from kinverse.exceptions import ModelError
from kinverse.model.description import MOVING, JointSpec
from kinverse.model.tree import Model
from kinverse.transforms import invert
from kinverse.viewer.frames import LinkFrames, marker_pose

__all__ = ["default_frames", "model_frames"]

FloatArray = NDArray[np.float64]


def model_frames(model: Model, links: Sequence[str] | None = None) -> LinkFrames:
    """The links to draw for a whole model: ``links`` (frames of the model), or all its frames.

    Raises:
        ModelError: for a link the model does not have.
    """
    if not isinstance(model, Model):
        raise ModelError(f"model_frames takes a kinverse Model, got {type(model).__name__}")
    names = tuple(model.frames if links is None else links)
    if not names:
        raise ModelError(f"model {model.name!r} has no link to draw")
    unknown = [name for name in names if name not in model.index]
    if unknown:
        raise ModelError(f"model {model.name!r} has no frames {unknown[:5]}")
    d = model.description
    by_child = {spec.child: spec for spec in d.joints}
    children: dict[str, list[str]] = {}
    for joint in d.joints:
        children.setdefault(joint.parent, []).append(joint.child)
    where = {name: k for k, name in enumerate(names)}

    segments: list[tuple[int, FloatArray, FloatArray]] = []
    has_child = set()
    for name in names:
        spec: JointSpec | None = by_child.get(name)
        while spec is not None and spec.parent not in where:
            spec = by_child.get(spec.parent)
        if spec is not None:
            parent = where[spec.parent]
            has_child.add(parent)
            segments.append((parent, np.zeros(3), spec.origin[:3, 3].copy()))
    segments += [(k, np.zeros(3), np.zeros(3)) for k in range(len(names)) if k not in has_child]

    markers: list[tuple[int, FloatArray] | None] = []
    specs = {spec.name: spec for spec in d.joints}
    for coordinate in model.joint_names:
        spec = specs.get(coordinate)  # type: ignore[assignment]
        if spec is None or spec.kind not in MOVING:
            markers.append(None)  # the floating base
            continue
        at_joint = marker_pose(np.zeros(3), spec.axis)
        if spec.parent in where:
            markers.append((where[spec.parent], spec.origin @ at_joint))
            continue
        link, carried = spec.child, at_joint  # the marker's pose in ``link``'s frame
        chain: list[JointSpec]
        while link not in where:
            chain = [by_child[c] for c in children.get(link, ())]
            if len(chain) != 1 or chain[0].kind != "fixed":
                break
            link, carried = chain[0].child, invert(chain[0].origin) @ carried
        markers.append((where[link], carried) if link in where else None)

    everything = links is None or names == model.frames
    select = list(names)

    def source(q: FloatArray) -> FloatArray:
        return model.fk(q) if everything else model.fk(q, select)

    return LinkFrames(source, names, np.arange(len(names), dtype=np.int64), np.tile(np.eye(4), (len(names), 1, 1)),
                      tuple(markers), tuple(segments))


def default_frames(model: Model, links: Sequence[str] | None = None) -> tuple[str, ...]:
    """The ends of the tree's branches: leaves (among ``links``) that the most coordinates move.

    A leaf is moved by the coordinates of the joints between it and the root (a mimic joint
    counts as its source). A leaf is kept when no other leaf is moved by a strict superset of
    its coordinates (the elbow's visual leaf loses to the hand's), and of leaves moved by the
    same coordinates the one farthest from its nearest moving joint at home is kept (one of a
    gripper's two fingers). The floating base's coordinates do not count.

    Raises:
        ModelError: when no link moves.
    """
    d = model.description
    names = tuple(model.frames if links is None else links)
    by_child = {spec.child: spec for spec in d.joints}
    coordinates = set(model.joint_names)
    home = model.fk(np.array(model.home, dtype=float))
    pose = {name: home[k] for k, name in enumerate(model.frames)}
    moved: dict[str, tuple[frozenset[str], float]] = {}
    below: dict[str, list[str]] = {}
    for joint in d.joints:
        below.setdefault(joint.parent, []).append(joint.child)
    drawn = set(names)
    for leaf in names:
        if any(c in drawn or c in d.hidden for c in below.get(leaf, ())):
            continue  # not a leaf (MJCF sites below a body do not count)
        spec = by_child.get(leaf)
        found: set[str] = set()
        last: str | None = None
        while spec is not None:
            source = spec.name if spec.name in coordinates else model.mimic.get(spec.name, ("",))[0]
            if source in coordinates:
                found.add(source)
                last = spec.child if last is None else last
            spec = by_child.get(spec.parent)
        if found:
            origin = pose.get(last or leaf, pose[leaf])
            moved[leaf] = (frozenset(found), float(np.linalg.norm(pose[leaf][:3, 3] - origin[:3, 3])))
    best: dict[frozenset[str], tuple[float, str]] = {}
    for leaf, (moving, distance) in moved.items():
        if any(moving < other for other, _ in moved.values()):
            continue
        if moving not in best or distance > best[moving][0]:
            best[moving] = (distance, leaf)
    chosen = tuple(leaf for leaf in names if any(leaf == b[1] for b in best.values()))
    if not chosen:
        raise ModelError(f"model {model.name!r} has no link that a joint moves: nothing to drag")
    return chosen
