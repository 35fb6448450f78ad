"""What a robot looks like: the visuals a URDF names, where their files are, and loading them.

A URDF's ``<visual>`` elements give each link geometry: a mesh file (STL, DAE, OBJ, and
what else trimesh reads) or a box, cylinder or sphere, at an ``origin`` in the link's
frame. Mesh URIs are resolved without a ROS installation:

- ``package://NAME/rest``: ``rest`` under a folder named ``NAME`` found among the URDF
  file's ancestors (a package is usually the folder that holds ``urdf/`` and
  ``meshes/``), the folders of ``ROS_PACKAGE_PATH``, and the ``share`` folders of the
  Python packages that ship robot descriptions (example-robot-data's, pybullet_data);
- ``file://PATH`` and absolute paths as they are;
- relative paths against the URDF file's folder.

The XML comes through defusedxml with DTDs, entities and external references refused,
as in :mod:`kinverse.model.urdf`. Mesh files are untrusted too: only regular files with a
mesh extension, below :data:`MAX_MESH_BYTES`, are handed to trimesh; anything that fails
to load is reported and drawn as a primitive instead (see :mod:`kinverse.viewer.scene`).
"""

from __future__ import annotations

import io
import os
import pathlib
import sys
import sysconfig
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import util as importlib_util

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException
from numpy.typing import NDArray

from kinverse.exceptions import URDFError, require
from kinverse.transforms import rpy_to_matrix, transform

__all__ = ["MAX_MESH_BYTES", "MESH_SUFFIXES", "Description", "Visual", "builtin_description", "glb_bytes",
           "package_roots", "read_description", "resolve_uri"]

FloatArray = NDArray[np.float64]

#: Largest mesh file handed to trimesh [bytes].
MAX_MESH_BYTES = 64 * 1024 * 1024
#: Largest URDF read for its visuals [bytes] (as the kinematic parser's limit).
MAX_URDF_BYTES = 16 * 1024 * 1024
#: File suffixes loaded as meshes.
MESH_SUFFIXES = (".stl", ".dae", ".obj", ".ply", ".glb", ".gltf", ".off")

# Built-in robots whose kinematics were copied from a package that also ships meshes:
# robot name -> (share-folder package, path of the full URDF inside it).
_BUILTIN_SOURCES = {
    "panda": ("example-robot-data", "robots/panda_description/urdf/panda.urdf"),
    "ur5": ("example-robot-data", "robots/ur_description/urdf/ur5_robot.urdf"),
    "iiwa14": ("pybullet_data", "kuka_iiwa/model.urdf"),
}


@dataclass(frozen=True, eq=False)
class Visual:
    """One ``<visual>`` of a link.

    Attributes:
        link: The link it belongs to.
        origin: Pose (4, 4) of the geometry in the link's frame.
        kind: ``"mesh"`` (a file), ``"box"``, ``"cylinder"``, ``"sphere"``, and from MJCF
            ``"capsule"``, ``"ellipsoid"`` and ``"triangles"`` (vertices and faces given).
        size: Box edges (3,) [m]; cylinder and capsule (radius, length of the axis) [m];
            sphere (radius,) [m]; ellipsoid radii (3,) [m]; mesh: the scale (3,).
        uri: The mesh URI as written (empty for primitives).
        path: The resolved mesh file, or None when it was not found.
        color: RGBA in [0, 1] from the visual's material, or None.
        vertices: ``"triangles"``: vertices (V, 3) in the visual's frame [m].
        faces: ``"triangles"``: vertex indices (F, 3).
        tag: Where it came from (an MJCF geom's index), or -1.
    """

    link: str
    origin: FloatArray
    kind: str
    size: tuple[float, ...]
    uri: str = ""
    path: str | None = None
    color: tuple[float, float, float, float] | None = None
    vertices: FloatArray | None = None
    faces: NDArray[np.int64] | None = None
    tag: int = -1


@dataclass(frozen=True, eq=False)
class Description:
    """The link tree and visuals of a URDF, enough to place every link.

    Attributes:
        source: Where it was read from (a path, or ``"<text>"``).
        visuals: Link name -> its visuals.
        parents: Child link -> (parent link, joint origin (4, 4), joint type).
        notes: Problems met while reading (missing meshes, unknown geometry), for the panel.
    """

    source: str
    visuals: dict[str, list[Visual]]
    parents: dict[str, tuple[str, FloatArray, str]]
    notes: list[str] = field(default_factory=list)

    @property
    def missing(self) -> list[Visual]:
        """Mesh visuals whose file was not found."""
        return [v for vs in self.visuals.values() for v in vs if v.kind == "mesh" and v.path is None]


def package_roots() -> list[pathlib.Path]:
    """Folders searched for ``package://NAME`` besides the URDF's ancestors.

    ``ROS_PACKAGE_PATH`` first, then the ``share`` folders of this Python environment
    (where cmeel packages such as example-robot-data install), then pybullet_data's folder.
    """
    roots: list[pathlib.Path] = []
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            roots.append(pathlib.Path(entry))
    for base in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}:
        roots.append(pathlib.Path(base) / "cmeel.prefix" / "share")
    roots.append(pathlib.Path(sys.prefix) / "share")
    spec = importlib_util.find_spec("pybullet_data")
    if spec is not None and spec.origin:
        roots.append(pathlib.Path(spec.origin).parent)
    return [r for r in roots if r.is_dir()]


def resolve_uri(uri: str, base_dir: pathlib.Path | None, roots: Sequence[pathlib.Path] | None = None) -> str | None:
    """The file a mesh URI names, or None when no candidate exists.

    Args:
        uri: ``package://NAME/rest``, ``file://PATH``, an absolute or a relative path.
        base_dir: The URDF file's folder (None for URDF text: relative paths then fail).
        roots: Package search folders; :func:`package_roots` when None.
    """
    candidates: list[pathlib.Path] = []
    if uri.startswith("package://"):
        name, _, rest = uri[len("package://"):].partition("/")
        if not name or not rest:
            return None
        if base_dir is not None:
            for ancestor in (base_dir, *base_dir.parents):
                if ancestor.name == name:
                    candidates.append(ancestor / rest)
                candidates.append(ancestor / name / rest)
        for root in package_roots() if roots is None else roots:
            candidates.append(root / name / rest)
            candidates.append(root / rest)  # a root that is the package itself (pybullet_data)
    elif uri.startswith("file://"):
        candidates.append(pathlib.Path(uri[len("file://"):]))
    else:
        path = pathlib.Path(uri)
        candidates.append(path if path.is_absolute() or base_dir is None else base_dir / path)
    for candidate in candidates:
        if candidate.is_file():
            return str(candidate.resolve())
    return None


def _floats(text: str | None, count: int, default: Sequence[float]) -> FloatArray | None:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(p) for p in text.split()], dtype=float)
    except ValueError:
        return None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        return None
    return values


def _origin(element: ET.Element | None) -> FloatArray | None:
    xyz = _floats(element.get("xyz") if element is not None else None, 3, (0, 0, 0))
    rpy = _floats(element.get("rpy") if element is not None else None, 3, (0, 0, 0))
    if xyz is None or rpy is None:
        return None
    return transform(rpy_to_matrix(*rpy), xyz)


def _material_colors(root: ET.Element) -> dict[str, tuple[float, float, float, float]]:
    colors = {}
    for material in root.iter("material"):
        name, color = material.get("name"), material.find("color")
        if name and color is not None:
            rgba = _floats(color.get("rgba"), 4, (0.7, 0.7, 0.7, 1.0))
            if rgba is not None:
                colors[name] = (float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3]))
    return colors


def _visual(link: str, element: ET.Element, named: dict[str, tuple[float, float, float, float]],
            base_dir: pathlib.Path | None, roots: Sequence[pathlib.Path], notes: list[str]) -> Visual | None:
    origin = _origin(element.find("origin"))
    geometry = element.find("geometry")
    if origin is None or geometry is None or len(geometry) == 0:
        notes.append(f"link {link!r}: a visual without a readable origin or geometry is not drawn")
        return None
    color = None
    material = element.find("material")
    if material is not None:
        rgba = material.find("color")
        if rgba is not None:
            values = _floats(rgba.get("rgba"), 4, (0.7, 0.7, 0.7, 1.0))
            color = None if values is None else (float(values[0]), float(values[1]), float(values[2]),
                                                 float(values[3]))
        elif material.get("name") in named:
            color = named[material.get("name", "")]
    shape = geometry[0]
    if shape.tag == "mesh":
        uri = shape.get("filename", "")
        scale = _floats(shape.get("scale"), 3, (1, 1, 1))
        if not uri or scale is None:
            notes.append(f"link {link!r}: a mesh without a filename or with a bad scale is not drawn")
            return None
        path = resolve_uri(uri, base_dir, roots)
        if path is None:
            notes.append(f"link {link!r}: mesh {uri!r} not found; drawn as a capsule")
        return Visual(link, origin, "mesh", tuple(float(s) for s in scale), uri, path, color)
    sizes = {"box": (shape.get("size"), 3), "cylinder": (f"{shape.get('radius')} {shape.get('length')}", 2),
             "sphere": (shape.get("radius"), 1)}
    if shape.tag not in sizes:
        notes.append(f"link {link!r}: geometry <{shape.tag}> is not drawn")
        return None
    text, count = sizes[shape.tag]
    values = _floats(text, count, ())
    if values is None or np.any(values <= 0):
        notes.append(f"link {link!r}: <{shape.tag}> with bad dimensions {text!r} is not drawn")
        return None
    return Visual(link, origin, shape.tag, tuple(float(v) for v in values), color=color)


def _read_text(urdf: str | os.PathLike[str]) -> tuple[str | bytes, pathlib.Path | None, str]:
    if isinstance(urdf, str) and urdf.lstrip("\ufeff \t\r\n").startswith("<"):
        return urdf.lstrip("\ufeff"), None, "<text>"
    path = pathlib.Path(os.fspath(urdf))
    if not path.is_file():
        raise URDFError(f"URDF path {str(path)!r} is not a regular file")
    if path.stat().st_size > MAX_URDF_BYTES:
        raise URDFError(f"URDF file {str(path)!r} is above the limit of {MAX_URDF_BYTES} bytes")
    with open(path, "rb") as handle:
        return handle.read(MAX_URDF_BYTES + 1), path.resolve().parent, str(path)


def read_description(urdf: str | os.PathLike[str], roots: Sequence[pathlib.Path] | None = None) -> Description:
    """The link tree and the visuals of a URDF file or text.

    Args:
        urdf: A path to a URDF file, or the URDF text (a string starting with ``<``).
        roots: Package search folders; :func:`package_roots` when None.

    Raises:
        URDFError: for a file that cannot be read, unsafe or malformed XML.
    """
    text, base_dir, source = _read_text(urdf)
    try:
        root = SafeET.fromstring(text, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise URDFError(f"{source}: unsafe XML refused ({type(exc).__name__})") from None
    except (ET.ParseError, ValueError, UnicodeError, LookupError) as exc:
        raise URDFError(f"{source}: malformed XML: {exc}") from None
    search = package_roots() if roots is None else list(roots)
    named = _material_colors(root)
    notes: list[str] = []
    visuals: dict[str, list[Visual]] = {}
    for link in root.findall("link"):
        name = link.get("name", "")
        visuals[name] = [v for v in (_visual(name, el, named, base_dir, search, notes)
                                     for el in link.findall("visual")) if v is not None]
    parents: dict[str, tuple[str, FloatArray, str]] = {}
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        origin = _origin(joint.find("origin"))
        if parent is None or child is None or origin is None:
            continue
        parents[child.get("link", "")] = (parent.get("link", ""), origin, joint.get("type", "fixed"))
    return Description(source, visuals, parents, notes)


def builtin_description(name: str, roots: Sequence[pathlib.Path] | None = None) -> tuple[Description | None, str]:
    """The full URDF (with visuals) of a built-in robot, from the package it was copied from.

    Returns:
        ``(description, note)``: the description, or None with a note saying which
        package would bring the meshes.
    """
    if name not in _BUILTIN_SOURCES:
        return None, f"{name}: a kinematic model without meshes; drawn as capsules"
    package, rest = _BUILTIN_SOURCES[name]
    for root in package_roots() if roots is None else roots:
        for candidate in (root / package / rest, root / rest):
            if candidate.is_file():
                return read_description(candidate, roots), f"{name}: meshes from the {package} package"
    return None, (f"{name}: meshes come from the {package} package, which is not installed "
                  f"(pip install {package}); drawn as capsules")


def glb_bytes(visual: Visual) -> bytes:
    """The visual's mesh file as binary glTF, its scale applied.

    Raises:
        URDFError: when the file is missing, not a regular file, too large, of an
            unknown kind, or trimesh cannot read it.
    """
    trimesh = require("trimesh", "viewer")
    if visual.path is None:
        raise URDFError(f"mesh {visual.uri!r} was not found")
    path = pathlib.Path(visual.path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise URDFError(f"mesh {visual.uri!r}: unknown mesh kind {path.suffix!r}; known: {list(MESH_SUFFIXES)}")
    if not path.is_file() or path.stat().st_size > MAX_MESH_BYTES:
        raise URDFError(f"mesh {visual.uri!r} is not a regular file below {MAX_MESH_BYTES} bytes")
    try:
        loaded = trimesh.load(str(path))  # type: ignore[attr-defined]
        scene = loaded if isinstance(loaded, trimesh.Scene) else trimesh.Scene(loaded)  # type: ignore[attr-defined]
        if not scene.geometry:
            raise ValueError("no geometry")
        if not np.allclose(visual.size, 1.0):
            scene = scene.scaled(np.array(visual.size))
        with io.BytesIO() as buffer:
            scene.export(buffer, file_type="glb")
            return buffer.getvalue()
    except Exception as exc:  # trimesh and its loaders raise many kinds: "cannot draw it"
        raise URDFError(f"mesh {visual.uri!r} could not be read: {type(exc).__name__}: {exc}"[:300]) from None
