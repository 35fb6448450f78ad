"""What an MJCF robot looks like: its geoms, as MuJoCo compiled them.

The model is compiled once more through :func:`kinverse.model.mjcf.compile_mjcf` (the same
checks as the kinematics: defusedxml first, files inside the model's folder, size caps), and
every geom becomes a :class:`~kinverse.viewer.meshes.Visual` of its body, at ``geom_pos`` /
``geom_quat`` in the body's frame:

- box (half sizes, drawn with full edges), sphere, capsule and cylinder (radius, half length),
  ellipsoid (radii), all about the geom's z axis as MuJoCo has them;
- mesh: the compiled vertices ``mesh_vert`` and faces ``mesh_face`` of its mesh (MuJoCo has
  already scaled them and moved them to the mesh's own frame, which ``geom_pos`` /
  ``geom_quat`` place);
- the colour is ``geom_rgba``, or the material's when the geom keeps the default grey.

Geoms MuJoCo's own viewer hides by default (groups 3 to 5) and fully transparent ones are not
drawn; planes (a floor), height fields and SDFs are not drawn either, and the panel says so.
The bodies are the frames :class:`kinverse.Model` computes, so the scene places each geom
where ``mj_kinematics`` puts it (``geom_xpos``, ``geom_xmat``).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse.exceptions import require
from kinverse.model.description import Description as KinematicTree
from kinverse.model.mjcf import compile_mjcf
from kinverse.transforms import quaternion_to_matrix, transform
from kinverse.viewer.meshes import Description, Visual

__all__ = ["body_names", "mjcf_description"]

FloatArray = NDArray[np.float64]
# MuJoCo's geom types (mjtGeom).
_PLANE, _HFIELD, _SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX, _MESH = range(8)
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
#: Geom groups MuJoCo's viewer shows by default.
VISIBLE_GROUPS = (0, 1, 2)


def body_names(m: Any) -> list[str]:
    """The bodies' names as kinverse's MJCF reader gives them (an unnamed body ``body<i>``)."""
    mujoco: Any = require("mujoco", "mjcf")
    return [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(m.nbody)]


def _visual(m: Any, g: int, body: str) -> Visual | None:
    kind, size = int(m.geom_type[g]), np.asarray(m.geom_size[g], dtype=float)
    origin = transform(quaternion_to_matrix(np.asarray(m.geom_quat[g], dtype=float)),
                       np.asarray(m.geom_pos[g], dtype=float))
    rgba = tuple(float(c) for c in m.geom_rgba[g])
    if int(m.geom_matid[g]) >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = tuple(float(c) for c in m.mat_rgba[int(m.geom_matid[g])])
    color = (rgba[0], rgba[1], rgba[2], rgba[3])
    if kind == _SPHERE:
        return Visual(body, origin, "sphere", (size[0],), color=color, tag=g)
    if kind in (_CAPSULE, _CYLINDER):
        return Visual(body, origin, "capsule" if kind == _CAPSULE else "cylinder", (size[0], 2 * size[1]),
                      color=color, tag=g)
    if kind == _ELLIPSOID:
        return Visual(body, origin, "ellipsoid", tuple(size[:3]), color=color, tag=g)
    if kind == _BOX:
        return Visual(body, origin, "box", tuple(2 * size[:3]), color=color, tag=g)
    if kind == _MESH:
        mesh = int(m.geom_dataid[g])
        va, vn = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
        fa, fn = int(m.mesh_faceadr[mesh]), int(m.mesh_facenum[mesh])
        vertices = np.array(m.mesh_vert[va:va + vn], dtype=float)
        faces = np.array(m.mesh_face[fa:fa + fn], dtype=np.int64)
        return Visual(body, origin, "triangles", (1.0, 1.0, 1.0), color=color, vertices=vertices, faces=faces, tag=g)
    return None


def mjcf_description(mjcf: str | os.PathLike[str], model: Any | None = None,
                     tree: KinematicTree | None = None,
                     file_root: str | os.PathLike[str] | None = None) -> tuple[Description, Any]:
    """The geoms of an MJCF model per body, and the compiled ``mujoco.MjModel``.

    Args:
        mjcf: The MJCF file or text (as :meth:`kinverse.Model.from_mjcf`).
        model: An ``MjModel`` compiled from it already, or None to compile it here.
        tree: kinverse's description of the same model (:func:`~kinverse.model.mjcf.read_mjcf`)
            to fill the link tree (every link, hidden frames between a body's joints too, and
            each one's parent and joint origin), as a chain's scene needs it; None leaves it empty.
        file_root: The folder the model's files must lie inside (as :meth:`kinverse.Model.from_mjcf`).

    Raises:
        MJCFError, MissingDependencyError: as :func:`kinverse.model.mjcf.read_mjcf`.
    """
    m = compile_mjcf(mjcf, file_root) if model is None else model
    bodies = body_names(m)
    visuals: dict[str, list[Visual]] = {name: [] for name in bodies}
    skipped: dict[str, int] = {}
    for g in range(m.ngeom):
        body = bodies[int(m.geom_bodyid[g])]
        if int(m.geom_group[g]) not in VISIBLE_GROUPS or float(m.geom_rgba[g][3]) == 0.0:
            continue  # hidden in MuJoCo's viewer too (collision geoms, usually)
        visual = _visual(m, g, body)
        if visual is None:
            what = {_PLANE: "plane", _HFIELD: "height field"}.get(int(m.geom_type[g]), "SDF")
            skipped[what] = skipped.get(what, 0) + 1
            continue
        visuals[body].append(visual)
    parents: dict[str, tuple[str, FloatArray, str]] = {}
    if tree is not None:
        for link in tree.links:
            visuals.setdefault(link, [])
        parents = {j.child: (j.parent, j.origin, j.kind) for j in tree.joints}
    notes = [f"{count} {what} geom{'s' if count > 1 else ''} not drawn" for what, count in skipped.items()]
    source = os.fspath(mjcf) if not (isinstance(mjcf, str) and mjcf.lstrip().startswith("<")) else "<text>"
    return Description(source, visuals, parents, notes), m
