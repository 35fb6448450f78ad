"""Serial chains from URDF.

Only the kinematic tree is read: links, and joints with their ``origin``, ``axis`` and
``limit``. Visuals, collisions, inertials, transmissions and simulator extensions are
ignored. The XML comes through :mod:`defusedxml` with DTDs, entities and external
references forbidden, so a hostile file is refused before anything is expanded.

URDF semantics: a joint's frame is its parent link's frame moved by ``origin``
(``xyz`` [m], then ``rpy`` [rad], fixed-axis roll-pitch-yaw); the child link's frame is
the joint frame moved by the joint's motion about or along ``axis`` (default (1, 0, 0)).
``continuous`` joints are revolute joints without position limits; ``fixed`` joints fold
into the next moving joint's origin, or into the tool transform after the last one.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from kinverse.exceptions import URDFError
from kinverse.model.robot import Joint, Robot
from kinverse.transforms import rpy_to_matrix, transform

__all__ = ["MAX_URDF_BYTES", "parse_urdf"]

#: Largest URDF accepted [bytes]; real robot descriptions are far below it.
MAX_URDF_BYTES = 16 * 1024 * 1024

_SPEC_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass(frozen=True)
class _UrdfJoint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float
    mimic: bool


def _read_source(urdf: str | os.PathLike[str] | bytes) -> str | bytes:
    if isinstance(urdf, bytes):
        text: str | bytes = urdf
    elif isinstance(urdf, str) and urdf.lstrip("\ufeff \t\r\n").startswith("<"):
        # A byte order mark left by a decoder would be taken for text before the root.
        text = urdf.lstrip("\ufeff")
    elif isinstance(urdf, (str, os.PathLike)):
        path = os.fspath(urdf)
        if isinstance(path, bytes):
            path = os.fsdecode(path)
        try:
            size = os.path.getsize(path)
        except (OSError, ValueError) as exc:  # ValueError: a NUL character in the path
            reason = getattr(exc, "strerror", None) or exc
            raise URDFError(f"cannot read URDF file {path!r}: {reason}") from None
        if size > MAX_URDF_BYTES:
            raise URDFError(f"URDF file {path!r} is {size} bytes, above the limit of {MAX_URDF_BYTES}")
        if not os.path.isfile(path):
            # A FIFO or a device would block the read (or never end): only regular files.
            raise URDFError(f"URDF path {path!r} is not a regular file")
        try:
            with open(path, "rb") as handle:
                text = handle.read(MAX_URDF_BYTES + 1)
        except OSError as exc:
            raise URDFError(f"cannot read URDF file {path!r}: {exc.strerror or exc}") from None
    else:
        raise URDFError(f"URDF must be a path or the URDF text, got {type(urdf).__name__}")
    if len(text) > MAX_URDF_BYTES:
        raise URDFError(f"URDF text is {len(text)} characters, above the limit of {MAX_URDF_BYTES}")
    return text


def _parse_xml(text: str | bytes) -> ET.Element:
    try:
        root = SafeET.fromstring(text, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise URDFError(f"unsafe XML refused ({type(exc).__name__}): DTDs, entities and external "
                        "references are not allowed in URDF") from None
    except ET.ParseError as exc:
        raise URDFError(f"malformed XML: {exc}") from None
    except (ValueError, UnicodeError, LookupError) as exc:  # LookupError: unknown encoding
        raise URDFError(f"unreadable XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"the root element must be <robot>, got <{root.tag}>")
    return root


def _floats(text: str | None, count: int, what: str, default: Sequence[float]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    parts = text.split()
    try:
        values = np.array([float(p) for p in parts], dtype=float)
    except ValueError:
        raise URDFError(f"{what} must be {count} numbers, got {text!r}") from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise URDFError(f"{what} must be {count} finite numbers, got {text!r}")
    return values


def _float_attr(element: ET.Element, key: str, what: str, default: float) -> float:
    text = element.get(key)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise URDFError(f"{what}: attribute {key!r} must be a number, got {text!r}") from None
    if math.isnan(value):
        raise URDFError(f"{what}: attribute {key!r} is NaN")
    return value


def _joint_from_element(element: ET.Element, links: set[str]) -> _UrdfJoint:
    name = element.get("name")
    if not name:
        raise URDFError("a <joint> element has no 'name' attribute")
    kind = element.get("type")
    if kind is None:
        raise URDFError(f"joint {name!r} has no 'type' attribute")
    if kind not in _SPEC_TYPES:
        raise URDFError(f"joint {name!r} has unknown type {kind!r}; URDF types are {list(_SPEC_TYPES)}")
    ends = {}
    for tag in ("parent", "child"):
        sub = element.find(tag)
        link = sub.get("link") if sub is not None else None
        if not link:
            raise URDFError(f"joint {name!r} needs a <{tag} link='...'> element")
        if link not in links:
            raise URDFError(f"joint {name!r} names {tag} link {link!r}, which is not a <link> of the robot")
        ends[tag] = link
    origin_el = element.find("origin")
    xyz = _floats(origin_el.get("xyz") if origin_el is not None else None, 3,
                  f"origin xyz of joint {name!r}", (0, 0, 0))
    rpy = _floats(origin_el.get("rpy") if origin_el is not None else None, 3,
                  f"origin rpy of joint {name!r}", (0, 0, 0))
    origin = transform(rpy_to_matrix(*rpy), xyz)
    axis_el = element.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3,
                   f"axis of joint {name!r}", (1, 0, 0))
    lower, upper, velocity = -math.inf, math.inf, math.inf
    if kind in ("revolute", "prismatic", "continuous"):
        # Scaled first so that an axis such as (1e200, 1e200, 0) does not overflow.
        scale = float(np.abs(axis).max())
        norm = scale * float(np.linalg.norm(axis / scale)) if scale > 0 else 0.0
        if norm < 1e-9:
            raise URDFError(f"joint {name!r} has a zero axis {axis.tolist()}")
        axis = axis / scale / (norm / scale)  # URDF asks for unit axes; parsers normalize, as urdfdom does
        limit = element.find("limit")
        if limit is None and kind != "continuous":
            raise URDFError(f"{kind} joint {name!r} needs a <limit> element")
        if limit is not None:
            what = f"limit of joint {name!r}"
            if kind != "continuous":
                lower = _float_attr(limit, "lower", what, 0.0)
                upper = _float_attr(limit, "upper", what, 0.0)
                if lower > upper:
                    raise URDFError(f"joint {name!r}: lower limit {lower} exceeds upper limit {upper}")
                if lower == math.inf or upper == -math.inf:
                    raise URDFError(f"joint {name!r}: limits [{lower}, {upper}] leave no finite position")
            velocity = _float_attr(limit, "velocity", what, math.inf)
            if velocity <= 0:
                velocity = math.inf  # zero in many files means "not given"
    return _UrdfJoint(name, kind, ends["parent"], ends["child"], origin, axis, lower, upper,
                      velocity, element.find("mimic") is not None)


def _tree(root: ET.Element) -> tuple[list[str], dict[str, _UrdfJoint]]:
    """Links in document order and, per child link, the joint that moves it."""
    links: list[str] = []
    link_set: set[str] = set()  # membership in the list would make large files quadratic
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise URDFError("a <link> element has no 'name' attribute")
        if name in link_set:
            raise URDFError(f"link {name!r} is defined twice")
        links.append(name)
        link_set.add(name)
    if not links:
        raise URDFError("the URDF has no <link> elements")
    by_child: dict[str, _UrdfJoint] = {}
    names: set[str] = set()
    for element in root.findall("joint"):
        joint = _joint_from_element(element, link_set)
        if joint.name in names:
            raise URDFError(f"joint {joint.name!r} is defined twice")
        names.add(joint.name)
        if joint.child in by_child:
            raise URDFError(f"link {joint.child!r} has two parents: joints "
                            f"{by_child[joint.child].name!r} and {joint.name!r}")
        by_child[joint.child] = joint
    # With one parent per link, a cycle shows as links no root reaches. Links already
    # known to reach a root end the walk, so the check is linear in the number of links.
    rooted: set[str] = set()
    for link in links:
        seen = {link}
        walk = [link]
        current = link
        while current in by_child and current not in rooted:
            current = by_child[current].parent
            if current in seen:
                raise URDFError(f"the joints form a cycle through link {current!r}")
            seen.add(current)
            walk.append(current)
        rooted.update(walk)
    return links, by_child


def parse_urdf(
    urdf: str | os.PathLike[str] | bytes,
    *,
    base_link: str | None = None,
    tip_link: str | None = None,
) -> Robot:
    """Build a :class:`~kinverse.Robot` from the chain of a URDF.

    Args:
        urdf: Path of a URDF file, or the URDF text (a string starting with ``<``, or bytes).
        base_link: The link the chain starts from; the root of the tree by default.
        tip_link: The tool link; by default the single leaf of the tree below ``base_link``.

    Returns:
        The robot whose joints are the moving joints from ``base_link`` to ``tip_link``,
        with ``base`` = identity (the base link's frame is the world frame) and the fixed
        joints after the last moving joint in ``tool``.

    Raises:
        URDFError: for unsafe or malformed XML, missing or bad attributes, unknown links
            or joint types, two parents, cycles, an ambiguous root or tip (the message
            lists the candidates), or a ``mimic``, ``floating`` or ``planar`` joint on
            the chain.
    """
    for key, value in (("base_link", base_link), ("tip_link", tip_link)):
        if value is not None and not isinstance(value, str):
            raise URDFError(f"{key} must be a link name (str) or None, got {type(value).__name__}")
    root = _parse_xml(_read_source(urdf))
    robot_name = root.get("name") or "robot"
    links, by_child = _tree(root)
    children: dict[str, list[str]] = {link: [] for link in links}
    for joint in by_child.values():
        children[joint.parent].append(joint.child)
    if base_link is None:
        roots = [link for link in links if link not in by_child]
        if len(roots) != 1:
            raise URDFError(f"the URDF has {len(roots)} root links {roots}; choose one with base_link")
        base_link = roots[0]
    elif base_link not in children:
        raise URDFError(f"base_link {base_link!r} is not a link of the robot; links are {links}")
    if tip_link is None:
        leaves = []
        stack = [base_link]
        while stack:
            link = stack.pop()
            stack.extend(children[link])
            if not children[link]:
                leaves.append(link)
        if len(leaves) != 1:
            order = {name: i for i, name in enumerate(links)}
            leaves.sort(key=order.__getitem__)
            raise URDFError(f"several leaf links below {base_link!r}: {leaves}; choose one with tip_link")
        tip_link = leaves[0]
    elif tip_link not in children:
        raise URDFError(f"tip_link {tip_link!r} is not a link of the robot; links are {links}")
    path: list[_UrdfJoint] = []
    link = tip_link
    while link != base_link:
        if link not in by_child:
            raise URDFError(f"link {tip_link!r} does not descend from base_link {base_link!r}")
        path.append(by_child[link])
        link = by_child[link].parent
    path.reverse()

    joints: list[Joint] = []
    carried = np.eye(4)
    for uj in path:
        if uj.kind == "fixed":
            carried = carried @ uj.origin
            continue
        if uj.kind in ("floating", "planar"):
            raise URDFError(f"joint {uj.name!r} is {uj.kind}; only revolute, continuous, prismatic "
                            "and fixed joints are supported on the chain")
        if uj.mimic:
            raise URDFError(f"joint {uj.name!r} mimics another joint; mimic joints on the chain are "
                            "not supported (lock it or remove the <mimic> element)")
        joints.append(
            Joint(
                name=uj.name,
                kind="prismatic" if uj.kind == "prismatic" else "revolute",
                origin=carried @ uj.origin,
                axis=uj.axis,
                lower=uj.lower,
                upper=uj.upper,
                velocity=uj.velocity,
                child=uj.child,
            )
        )
        carried = np.eye(4)
    if not joints:
        raise URDFError(f"the chain from {base_link!r} to {tip_link!r} has no moving joints")
    return Robot(
        joints=tuple(joints),
        tool=carried,
        name=robot_name,
        base_link=base_link,
        tip_link=tip_link,
        source="URDF",
    )
