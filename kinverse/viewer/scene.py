"""The robot in the viser scene: one node per link, its meshes or capsules, joint markers.

Each link is a viser frame node whose pose is set from :meth:`LinkFrames.poses`; its
visuals are children at their constant URDF origins, so a configuration update is one pose
per link. A link whose meshes cannot be had (a file missing or unreadable) is drawn as the
capsules of the skeleton instead, and the reason is kept in :attr:`RobotScene.notes` for
the panel. Joint markers are short cylinders along each joint axis; the singularity report
colours them.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import URDFError, require
from kinverse.transforms import matrix_to_quaternion
from kinverse.viewer.frames import LinkFrames, marker_pose
from kinverse.viewer.meshes import Description, Visual, glb_bytes

__all__ = ["CAPSULE_COLOR", "HIGHLIGHT_COLOR", "RobotScene"]

FloatArray = NDArray[np.float64]

#: Colour of the capsule fallback (RGB 0-255); the browser test looks for it.
CAPSULE_COLOR = (235, 120, 30)
#: Joint markers of the joints a singularity report names.
HIGHLIGHT_COLOR = (220, 20, 60)
_MARKER_COLOR = (70, 90, 120)


def _scale(frames: LinkFrames) -> float:
    """A length [m] for capsule radii: a fifth of the skeleton's median segment."""
    lengths = [float(np.linalg.norm(end - start)) for _, start, end in frames.segments]
    typical = float(np.median([v for v in lengths if v > 1e-6] or [0.1]))
    return float(np.clip(0.2 * typical, 0.004, 0.08))


class RobotScene:
    """A robot drawn in a viser server's scene.

    Args:
        server: The ``viser.ViserServer``.
        frames: The links and how to pose them.
        description: The URDF visuals; None draws capsules only.
        root: Scene-tree name of the robot's node, e.g. ``"/robot"``.
        color: Capsule colour (RGB 0-255).
        opacity: Capsule opacity in (0, 1], None for opaque (ghosts use less).
        markers: Draw joint markers.
    """

    def __init__(self, server: Any, frames: LinkFrames, description: Description | None = None,
                 root: str = "/robot", color: tuple[int, int, int] = CAPSULE_COLOR, opacity: float | None = None,
                 markers: bool = True) -> None:
        self.frames = frames
        self.notes: list[str] = [] if description is None else list(description.notes)
        self.meshes_drawn = 0
        self._server = server
        self._root = root
        self._radius = _scale(frames)
        self._color = color
        self._opacity = opacity
        self._highlighted: frozenset[int] = frozenset()
        scene = server.scene
        self.links = [scene.add_frame(f"{root}/{k}", show_axes=False) for k in range(len(frames.names))]
        #: The visuals drawn: (link index, the visual, its viser node).
        self.visuals: list[tuple[int, Visual, Any]] = []
        drawn = set()
        if description is not None:
            for k, name in enumerate(frames.names):
                for j, visual in enumerate(description.visuals.get(name, [])):
                    handle = self._add_visual(f"{root}/{k}/v{j}", visual)
                    if handle is not None:
                        drawn.add(k)
                        self.visuals.append((k, visual, handle))
        # Capsules for links whose visuals could not be drawn, or for every link without a
        # description; a described link with no visual at all is an empty frame (not drawn).
        bare = {k for k in range(len(frames.names)) if k not in drawn and
                (description is None or description.visuals.get(frames.names[k]))}
        for k, start, end in frames.segments:
            if k in bare:
                self._add_capsule(f"{root}/{k}/capsule", start, end)
        if description is not None:
            fallback = sorted({frames.names[k] for k in bare})
            if fallback:
                self.notes.append("drawn as capsules (no mesh): " + ", ".join(fallback))
        self.markers: list[tuple[int, Any]] = []  # (coordinate, node)
        if markers:
            trimesh = require("trimesh", "viewer")
            cylinder = trimesh.creation.cylinder(radius=1.1 * self._radius, height=3.2 * self._radius,  # type: ignore[attr-defined]
                                                 sections=20)
            for i, marker in enumerate(frames.markers):
                if marker is None:
                    continue
                link, pose = marker
                self.markers.append((i, scene.add_mesh_simple(
                    f"{root}/{link}/joint{i}", np.asarray(cylinder.vertices, np.float32),
                    np.asarray(cylinder.faces, np.uint32), color=_MARKER_COLOR, opacity=0.6 if opacity is None
                    else opacity, wxyz=matrix_to_quaternion(pose[:3, :3]), position=pose[:3, 3], cast_shadow=False)))

    # ------------------------------------------------------------------ building
    def _add_visual(self, name: str, visual: Visual) -> Any:
        """The visual's node, or None when it cannot be drawn (the reason joins the notes)."""
        scene = self._server.scene
        wxyz, position = matrix_to_quaternion(visual.origin[:3, :3]), visual.origin[:3, 3]
        rgb = (180, 180, 190) if visual.color is None else tuple(int(255 * c) for c in visual.color[:3])
        opacity = None if visual.color is None or visual.color[3] >= 1 else float(visual.color[3])
        if visual.kind == "mesh":
            try:
                data = glb_bytes(visual)
            except URDFError as exc:
                if visual.path is not None:
                    self.notes.append(str(exc))
                return None
            self.meshes_drawn += 1
            return scene.add_glb(name, data, wxyz=wxyz, position=position)
        if visual.kind == "box":
            return scene.add_box(name, color=rgb, dimensions=visual.size, wxyz=wxyz, position=position,
                                 opacity=opacity)
        if visual.kind == "sphere":
            return scene.add_icosphere(name, radius=visual.size[0], color=rgb, wxyz=wxyz, position=position,
                                       opacity=opacity)
        if visual.kind == "triangles":
            vertices, faces = visual.vertices, visual.faces
            self.meshes_drawn += 1
        else:
            trimesh = require("trimesh", "viewer")
            creation: Any = trimesh.creation  # type: ignore[attr-defined]
            if visual.kind == "capsule":
                mesh = creation.capsule(height=visual.size[1], radius=visual.size[0], count=[16, 16])
            elif visual.kind == "ellipsoid":
                mesh = creation.icosphere(subdivisions=3, radius=1.0)
                mesh.vertices = mesh.vertices * np.asarray(visual.size)
            else:
                mesh = creation.cylinder(radius=visual.size[0], height=visual.size[1], sections=24)
            vertices, faces = mesh.vertices, mesh.faces
        return scene.add_mesh_simple(name, np.asarray(vertices, np.float32), np.asarray(faces, np.uint32),
                                     color=rgb, opacity=opacity, wxyz=wxyz, position=position)

    def _add_capsule(self, name: str, start: FloatArray, end: FloatArray) -> None:
        trimesh = require("trimesh", "viewer")
        length = float(np.linalg.norm(end - start))
        if length < 1e-9:
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=self._radius)  # type: ignore[attr-defined]
            R = np.eye(3)
        else:
            mesh = trimesh.creation.capsule(height=length, radius=self._radius, count=[16, 16])  # type: ignore[attr-defined]
            R = marker_pose(np.zeros(3), end - start)[:3, :3]
        self._server.scene.add_mesh_simple(
            name, np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32), color=self._color,
            opacity=self._opacity, wxyz=matrix_to_quaternion(R), position=0.5 * (start + end))

    # ------------------------------------------------------------------ updates
    def set_q(self, q: ArrayLike) -> None:
        """Pose every link at configuration q (n,)."""
        poses = self.frames.poses(q)
        with self._server.atomic():
            for handle, T in zip(self.links, poses):
                handle.wxyz = matrix_to_quaternion(T[:3, :3])
                handle.position = T[:3, 3]

    def highlight(self, joints: Iterable[int]) -> None:
        """Colour the markers of ``joints``, the others back to normal."""
        chosen = frozenset(int(i) for i in joints)
        if chosen == self._highlighted:
            return
        for i, marker in self.markers:
            marker.color = HIGHLIGHT_COLOR if i in chosen else _MARKER_COLOR
        self._highlighted = chosen

    @property
    def highlighted(self) -> frozenset[int]:
        """The joints whose markers are highlighted."""
        return self._highlighted

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole robot."""
        for handle in self.links:
            handle.visible = visible

    def remove(self) -> None:
        """Take the robot out of the scene."""
        for handle in self.links:
            handle.remove()
