"""MJCF models read through MuJoCo into a :class:`~kinverse.model.description.Description`.

MuJoCo compiles the file (``include``, defaults, ``childclass`` and frames resolved by MuJoCo
itself), and the compiled model's kinematic tree is read: bodies, hinge and slide joints with
their anchors, axes, ranges and reference positions, sites, and joint equality constraints.

- A body's frame is its parent's moved by ``body_pos``/``body_quat``; each of its joints then
  turns about (hinge) or slides along (slide) its axis through its anchor, as ``mj_kinematics``
  does. A body with an anchored joint or several joints gets hidden frames between them.
- A joint moves by ``qpos - qpos0`` (its ``ref``); kinverse's coordinate is ``qpos`` itself, so
  the reference rotation or slide is folded into the joint origin.
- A joint equality ``q1 = qpos0_1 + c0 + c1 (q2 - qpos0_2)`` (a linear ``polycoef``) is a mimic
  coupling; one without a second joint holds q1 still (a locked joint); higher polynomial
  terms are refused. Other equality constraints (connect, weld, tendon) close loops that
  MuJoCo's dynamics enforce and its kinematics ignore; they are ignored here as well.
- Ball joints are refused; a free joint is a floating base (see :class:`kinverse.Model`).

MJCF from outside is untrusted: the text and every included file pass :mod:`defusedxml`
(no DTD, entity or external reference) before MuJoCo sees them, each is capped at
:data:`MAX_MJCF_BYTES` and must be a regular file, and ``include`` and asset ``file`` paths
must stay inside the model file's folder.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from typing import Any

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from kinverse._io import read_file
from kinverse.exceptions import MJCFError, require
from kinverse.model.description import Description, JointSpec
from kinverse.model.joints import Mimic
from kinverse.model.urdf import tidy_xml
from kinverse.transforms import transform

__all__ = ["MAX_MJCF_BYTES", "compile_mjcf", "read_mjcf"]

#: Largest MJCF file (each included file too) accepted [bytes].
MAX_MJCF_BYTES = 16 * 1024 * 1024
_HINGE, _SLIDE, _BALL, _FREE = 3, 2, 1, 0
_EQ_JOINT = 2


def _read(path: str) -> bytes:
    # The one read rule (kinverse._io.read_file): regular files only, opened without blocking
    # and checked again on the descriptor, reads capped by the bytes actually read.
    return read_file(path, MAX_MJCF_BYTES, "MJCF file", MJCFError)


def _parse(text: str | bytes, where: str) -> ET.Element:
    try:
        return SafeET.fromstring(tidy_xml(text), forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise MJCFError(f"unsafe XML refused in {where} ({type(exc).__name__}): DTDs, entities and "
                        "external references are not allowed in MJCF") from None
    except ET.ParseError as exc:
        raise MJCFError(f"malformed XML in {where}: {exc}") from None
    except (ValueError, UnicodeError, LookupError) as exc:
        raise MJCFError(f"unreadable XML in {where}: {exc}") from None


def _inside(folder: str, name: str, what: str, root: str) -> str:
    """The real path of ``name`` (relative to ``folder``), which must lie inside ``root``."""
    path = os.path.realpath(os.path.join(folder, name))
    if os.path.commonpath([path, root]) != root:
        raise MJCFError(f"{what} resolves to {path!r}, outside the folder {root!r} that files of "
                        "this model may come from; refused (if the file is trusted, pass file_root=FOLDER, "
                        "at the command line --file-root FOLDER, a folder that holds it)")
    return path


#: Which compiler folder each kind of asset file is looked up in (MuJoCo: meshes, skins and
#: height fields in ``meshdir``, textures in ``texturedir``; both default to ``assetdir``).
_ASSET_DIR = {"mesh": "meshdir", "skin": "meshdir", "hfield": "meshdir", "texture": "texturedir"}
_SUBMODELS = ("include", "model")  # XML files MuJoCo reads itself, so they pass defusedxml first


def _gather(root: ET.Element, folder: str | None, where: str, file_root: str,
            seen: set[str], found: list[tuple[ET.Element, str]]) -> None:
    """Every element that names a file, the included files' too (each parsed safely, in order)."""
    for element in root.iter():
        for key, name in element.attrib.items():
            if not key.startswith("file"):  # file, and a cube texture's fileright, fileup, ...
                continue
            if folder is None:
                raise MJCFError(f"{where} names the file {name!r}; MJCF text cannot include or load files "
                                "(give the model's path)")
            if element.tag in _SUBMODELS:
                path = _inside(folder, name, f"{element.tag} {name!r}", file_root)
                if path in seen:
                    raise MJCFError(f"{element.tag} {name!r} is included twice or in a loop")
                seen.add(path)
                _gather(_parse(_read(path), path), folder, path, file_root, seen, found)
            else:
                found.append((element, name))
        if element.tag == "compiler":
            found.append((element, ""))


def _check_tree(root: ET.Element, folder: str | None, where: str, seen: set[str],
                file_root: str | None = None) -> None:
    """Every include and asset file of a parsed MJCF (recursively) stays inside ``file_root``.

    Relative paths resolve as MuJoCo resolves them: against the main file's ``folder``, through
    the compiler's ``meshdir``, ``texturedir`` or ``assetdir``. Compiler settings hold for the
    whole model wherever they stand (an included file's too), the last one winning.
    """
    limit = os.path.realpath(file_root if file_root is not None else folder or ".")
    found: list[tuple[ET.Element, str]] = []
    _gather(root, folder, where, limit, seen, found)
    dirs = {"meshdir": "", "texturedir": "", "assetdir": ""}
    for element, _ in found:
        if element.tag == "compiler":
            dirs.update({key: element.get(key, "") for key in dirs if element.get(key) is not None})
    for element, name in found:
        if element.tag != "compiler" and folder is not None:
            key = _ASSET_DIR.get(element.tag, "assetdir")
            sub, key = (dirs[key], key) if dirs.get(key) else (dirs["assetdir"], "assetdir")
            where_from = f" (through {key} {sub!r})" if sub else ""
            _inside(folder, os.path.join(sub, name), f"{element.tag} file {name!r}{where_from}", limit)


def _compile(mjcf: str | os.PathLike[str], file_root: str | os.PathLike[str] | None = None) -> tuple[Any, str]:
    mujoco: Any = require("mujoco", "mjcf")
    if isinstance(mjcf, str) and mjcf.lstrip("\ufeff \t\r\n").startswith("<"):
        if len(mjcf) > MAX_MJCF_BYTES:
            raise MJCFError(f"MJCF text is {len(mjcf)} characters, above the limit of {MAX_MJCF_BYTES}")
        root = _parse(mjcf, "the MJCF text")
        _check_tree(root, None, "the MJCF text", set())
        load, argument = mujoco.MjModel.from_xml_string, mjcf
    elif isinstance(mjcf, (str, os.PathLike)):
        path = os.path.realpath(os.fsdecode(os.fspath(mjcf)))
        root = _parse(_read(path), path)
        if file_root is not None and not os.path.isdir(file_root):
            raise MJCFError(f"file_root {os.fspath(file_root)!r} is not a folder")
        _check_tree(root, os.path.dirname(path), path, {path},
                    None if file_root is None else os.fsdecode(os.fspath(file_root)))
        load, argument = mujoco.MjModel.from_xml_path, path
    else:
        raise MJCFError(f"MJCF must be a path or the MJCF text, got {type(mjcf).__name__}")
    if root.tag != "mujoco":
        raise MJCFError(f"the root element must be <mujoco>, got <{root.tag}>")
    try:
        model = load(argument)
    except ValueError as exc:  # MuJoCo's compiler errors
        raise MJCFError(f"MuJoCo refused the model: {str(exc).strip()}") from None
    return model, root.get("model") or "mjcf"


def compile_mjcf(mjcf: str | os.PathLike[str], file_root: str | os.PathLike[str] | None = None) -> Any:
    """The ``mujoco.MjModel`` of an MJCF file or text, through the same checks as :func:`read_mjcf`.

    Raises:
        MJCFError, MissingDependencyError: as :func:`read_mjcf`.
    """
    return _compile(mjcf, file_root)[0]


def _quat_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _pose(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    q = quat / np.linalg.norm(quat)
    return transform(_quat_matrix(*q), pos)


def read_mjcf(mjcf: str | os.PathLike[str], file_root: str | os.PathLike[str] | None = None) -> Description:
    """Read the kinematic tree of an MJCF model through MuJoCo.

    Args:
        mjcf: Path of an MJCF file, or the MJCF text (a string starting with ``<``; it may
            not include or load other files).
        file_root: The folder every included and asset file (mesh, texture, height field,
            skin) must lie inside, after the compiler's ``meshdir``/``texturedir``/``assetdir``
            and symbolic links; the model file's own folder by default. Packages that keep
            meshes and textures beside the model's folder (``../meshes``) need their top folder.

    Returns:
        Bodies (``"world"`` is the root), sites and hinge, slide and free joints.

    Raises:
        MJCFError: for unsafe XML, a file outside ``file_root``, a model MuJoCo refuses,
            a ball joint, or a nonlinear joint coupling.
        MissingDependencyError: without the ``mujoco`` package (``pip install 'kinverse[mjcf]'``).
    """
    mujoco: Any = require("mujoco", "mjcf")
    m, name = _compile(mjcf, file_root)

    def label(kind: Any, i: int, fallback: str) -> str:
        return mujoco.mj_id2name(m, kind, i) or f"{fallback}{i}"

    bodies = [label(mujoco.mjtObj.mjOBJ_BODY, i, "body") for i in range(m.nbody)]
    joint_names = [label(mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in range(m.njnt)]
    couplings: dict[int, Mimic] = {}
    held: dict[int, float] = {}
    for e in range(m.neq):
        if m.eq_type[e] != _EQ_JOINT or not m.eq_active0[e]:
            continue
        j1, j2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
        c = m.eq_data[e, :5]
        if np.any(c[2:] != 0):
            raise MJCFError(f"joint equality on {joint_names[j1]!r} has polycoef {c.tolist()}: only linear "
                            "couplings (c0 + c1 q) are supported")
        ref1 = float(m.qpos0[m.jnt_qposadr[j1]])
        if j2 < 0:
            held[j1] = ref1 + float(c[0])
        else:
            ref2 = float(m.qpos0[m.jnt_qposadr[j2]])
            couplings[j1] = Mimic(joint_names[j2], float(c[1]), ref1 + float(c[0]) - float(c[1]) * ref2)
    links: list[str] = list(bodies)
    hidden: set[str] = set()
    joints: list[JointSpec] = []
    for b in range(1, m.nbody):
        parent = bodies[int(m.body_parentid[b])]
        origin = _pose(m.body_pos[b], m.body_quat[b])
        anchor = np.zeros(3)
        first, count = int(m.body_jntadr[b]), int(m.body_jntnum[b])
        if count == 0:
            joints.append(JointSpec(f"{bodies[b]}(fixed)", "fixed", parent, bodies[b], origin, np.zeros(3)))
            continue
        for j in range(first, first + count):
            kind = int(m.jnt_type[j])
            jname = joint_names[j]
            if kind == _BALL:
                raise MJCFError(f"joint {jname!r} of body {bodies[b]!r} is a ball joint; kinverse models "
                                "hinge, slide and fixed joints (and a free joint at the root as a floating base)")
            last = j == first + count - 1
            child = bodies[b] if last and not np.any(m.jnt_pos[j]) else f"({bodies[b]}:{jname})"
            if child != bodies[b]:
                links.append(child)
                hidden.add(child)
            if kind == _FREE:
                joints.append(JointSpec(jname, "free", parent, child, origin, np.zeros(3)))
            else:
                axis = np.array(m.jnt_axis[j], dtype=float)
                axis = axis / np.linalg.norm(axis)
                here = transform(position=m.jnt_pos[j])
                ref = float(m.qpos0[m.jnt_qposadr[j]])
                if kind == _HINGE:
                    ref_motion = JointSpec("", "revolute", "", "", np.eye(4), axis)
                    fold = ref_motion.joint().motion(-ref)
                else:
                    fold = transform(position=-ref * axis)
                joint_origin = origin @ transform(position=-anchor) @ here @ fold
                lower, upper = -np.inf, np.inf
                if m.jnt_limited[j]:
                    lower, upper = (float(v) for v in m.jnt_range[j])
                if j in held:
                    lower = upper = held[j]
                joints.append(JointSpec(jname, "revolute" if kind == _HINGE else "prismatic", parent, child,
                                        joint_origin, axis, lower, upper, np.inf, couplings.get(j)))
            origin, anchor, parent = np.eye(4), np.array(m.jnt_pos[j], dtype=float), child
        if parent != bodies[b]:
            joints.append(JointSpec(f"{bodies[b]}(anchor)", "fixed", parent, bodies[b],
                                    transform(position=-anchor), np.zeros(3)))
    names = set(links)
    for s in range(m.nsite):
        site = label(mujoco.mjtObj.mjOBJ_SITE, s, "site")
        frame = site if site not in names else f"{site}(site)"
        names.add(frame)
        links.append(frame)
        joints.append(JointSpec(f"{frame}(site)", "fixed", bodies[int(m.site_bodyid[s])], frame,
                                _pose(m.site_pos[s], m.site_quat[s]), np.zeros(3)))
    return Description(name, tuple(links), tuple(joints), "MJCF", MJCFError, frozenset(hidden))
