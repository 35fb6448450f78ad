"""URDF files read into a :class:`~kinverse.model.description.Description` (plain data).

Only the kinematic tree is read: links, and joints with their ``origin``, ``axis``,
``limit`` and ``mimic``. Visuals, collisions, inertials, transmissions and simulator extensions are
ignored. The XML comes through :mod:`defusedxml` with DTDs, entities and external
references forbidden, so a hostile file is refused before anything is expanded.

URDF semantics: a joint's frame is its parent link's frame moved by ``origin``
(``xyz`` [m], then ``rpy`` [rad], fixed-axis roll-pitch-yaw); the child link's frame is
the joint frame moved by the joint's motion about or along ``axis`` (default (1, 0, 0)).
``continuous`` joints are revolute joints without position limits, and so is a revolute or
prismatic joint whose ``<limit>`` gives neither ``lower`` nor ``upper`` (the specification's
defaults, 0 and 0, would hold it still), or that writes all of lower, upper and velocity as 0
(a placeholder); other equal limits lock the joint; ``fixed`` joints fold
into the next moving joint's origin, or into the tool transform after the last one. A
``<mimic joint multiplier offset>`` couples a joint to another: ``q = multiplier q_joint +
offset`` (defaults 1 and 0).

Numbers are read strictly: Python's ``float`` also takes ``"1_0"`` (as 10), ``"nan"`` and
``"infinity"``; only decimal numbers (and ``inf`` in limits) are accepted.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import defusedxml.ElementTree as SafeET
import numpy as np
from defusedxml import DefusedXmlException

from kinverse._io import parse_number, read_file
from kinverse.exceptions import URDFError
from kinverse.model.description import Description, JointSpec
from kinverse.model.joints import Mimic, plain
from kinverse.transforms import rpy_to_matrix, transform

__all__ = ["MAX_URDF_BYTES", "read_urdf", "tidy_xml"]

#: Largest URDF accepted [bytes]; real robot descriptions are far below it.
MAX_URDF_BYTES = 16 * 1024 * 1024

_SPEC_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def number(text: str) -> float:
    """A decimal number (:func:`kinverse._io.parse_number`) that is not NaN; ValueError otherwise."""
    value = parse_number(text)
    if value != value:
        raise ValueError(f"not a number: {text[:40]!r}")
    return value


def _read_source(urdf: str | os.PathLike[str] | bytes) -> str | bytes:
    if isinstance(urdf, bytes):
        text: str | bytes = urdf
    elif isinstance(urdf, str) and urdf.lstrip("\ufeff \t\r\n").startswith("<"):
        # A byte order mark left by a decoder would be taken for text before the root.
        text = urdf.lstrip("\ufeff")
    elif isinstance(urdf, (str, os.PathLike)):
        # Regular files only, bounded reads: a FIFO would block, a device never end.
        text = read_file(urdf, MAX_URDF_BYTES, "URDF file", URDFError)
    else:
        raise URDFError(f"URDF must be a path or the URDF text, got {type(urdf).__name__}")
    if len(text) > MAX_URDF_BYTES:
        raise URDFError(f"URDF text is {len(text)} characters, above the limit of {MAX_URDF_BYTES}")
    return text


def tidy_xml(text: str | bytes) -> str | bytes:
    """XML text without the blank lines before its declaration or the NUL bytes after its root.

    tinyxml (urdfdom, pybullet, MuJoCo) reads both; expat refuses ``<?xml ...?>`` after blank
    lines ("XML or text declaration not at start of entity") and a trailing NUL ("invalid token"),
    and real files have both. UTF-16 and UTF-32 text (a byte order mark) is left as it is: its
    NUL bytes are parts of characters.
    """
    if isinstance(text, str):
        return text.lstrip(" \t\r\n").rstrip("\x00")
    if text.startswith((b"\xff\xfe", b"\xfe\xff", b"\x00\x00\xfe\xff")):
        return text
    bom = b"\xef\xbb\xbf" if text.startswith(b"\xef\xbb\xbf") else b""  # UTF-8's mark stays in front
    return bom + text[len(bom):].lstrip(b" \t\r\n").rstrip(b"\x00")


def _parse_xml(text: str | bytes) -> ET.Element:
    text = tidy_xml(text)
    try:
        root = SafeET.fromstring(text, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise URDFError(f"unsafe XML refused ({type(exc).__name__}): DTDs, entities and external "
                        "references are not allowed in URDF") from None
    except ET.ParseError as exc:
        unbound = " (a prefix such as xacro: without its xmlns declaration?)" if "unbound prefix" in str(exc) else ""
        raise URDFError(f"malformed XML: {exc}{unbound}") from None
    except (ValueError, UnicodeError, LookupError) as exc:  # LookupError: unknown encoding
        raise URDFError(f"unreadable XML: {exc}") from None
    if root.tag != "robot":
        raise URDFError(f"the root element must be <robot>, got <{root.tag}>")
    for element in root.iter():
        namespace, _, tag = str(element.tag).rpartition("}")
        if "xacro" in namespace:
            # Macros, includes and properties would be skipped, leaving a part of the robot.
            raise URDFError(f"the file is xacro, not URDF: it has <xacro:{tag}> elements, which only the xacro "
                            "tool expands; run 'xacro FILE > robot.urdf' and read its output")
    return root


def _xacro(text: str) -> str:
    """A hint for a value that is an unexpanded xacro expression (``${...}``, ``$(arg x)``)."""
    return " (an unexpanded xacro expression: run xacro on the file first)" if "${" in text or "$(" in text else ""


def _floats(text: str | None, count: int, what: str, default: Sequence[float]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    parts = text.split()
    try:
        values = np.array([number(p) for p in parts], dtype=float)
    except ValueError:
        raise URDFError(f"{what} must be {count} finite decimal numbers separated by spaces, got "
                        f"{text!r}{_xacro(text)}") from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise URDFError(f"{what} must be {count} finite numbers, got {len(values)} in {text!r}")
    return values


def _float_attr(element: ET.Element, key: str, what: str, default: float) -> float:
    text = element.get(key)
    if text is None:
        return default
    try:
        return number(text)
    except ValueError:
        kind = " (NaN)" if text.strip().lower() == "nan" else ""
        raise URDFError(f"{what}: attribute {key!r} must be a number (decimal notation), got "
                        f"{text!r}{kind}{_xacro(text)}") from None


def _joint_from_element(element: ET.Element, links: set[str]) -> JointSpec:
    name = element.get("name")
    if not name:
        raise URDFError("a <joint> element has no 'name' attribute")
    kind = element.get("type")
    if kind is None:
        raise URDFError(f"joint {name!r} has no 'type' attribute")
    if kind == "spherical":  # pybullet's extension
        raise URDFError(f"joint {name!r} has unknown type 'spherical' (pybullet's ball joint, not URDF); "
                        "kinverse models revolute, continuous, prismatic and fixed joints")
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
    origin = transform(rpy_to_matrix(*rpy), xyz) if rpy.any() or xyz.any() else np.eye(4)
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
                # The spec's defaults (0, 0) would hold the joint still; files that give
                # neither bound mean an unlimited joint, and a joint with equal bounds is locked.
                given = limit.get("lower") is not None or limit.get("upper") is not None
                lower = _float_attr(limit, "lower", what, 0.0 if given else -math.inf)
                upper = _float_attr(limit, "upper", what, 0.0 if given else math.inf)
                if lower > upper:
                    # pybullet reads lower > upper as "no limits"; urdfdom keeps the numbers.
                    raise URDFError(f"joint {name!r}: lower limit {plain(lower)} exceeds upper limit "
                                    f"{plain(upper)} (for an unlimited joint, leave out lower and upper)")
                if lower == math.inf or upper == -math.inf:
                    raise URDFError(f"joint {name!r}: limits [{plain(lower)}, {plain(upper)}] leave no "
                                    "finite position")
            velocity = _float_attr(limit, "velocity", what, math.inf)
            if velocity <= 0:
                velocity = math.inf  # zero in many files means "not given"
                if lower == upper == 0.0:
                    # lower = upper = velocity = 0: a placeholder <limit>, not a locked joint.
                    lower, upper = -math.inf, math.inf
    mimic = None
    mimic_el = element.find("mimic")
    if mimic_el is not None and kind != "fixed":
        source = mimic_el.get("joint")
        if not source:
            raise URDFError(f"the <mimic> of joint {name!r} has no 'joint' attribute")
        what = f"mimic of joint {name!r}"
        multiplier = _float_attr(mimic_el, "multiplier", what, 1.0)
        offset = _float_attr(mimic_el, "offset", what, 0.0)
        if not (math.isfinite(multiplier) and math.isfinite(offset)):
            raise URDFError(f"{what}: multiplier and offset must be finite")
        if source == name:
            raise URDFError(f"mimic cycle: joint {name!r} mimics itself")
        mimic = Mimic(source, multiplier, offset)
    return JointSpec(name, kind, ends["parent"], ends["child"], origin, axis, lower, upper, velocity, mimic)


def read_urdf(urdf: str | os.PathLike[str] | bytes) -> Description:
    """Read the kinematic tree of a URDF.

    Args:
        urdf: Path of a URDF file, or the URDF text (a string starting with ``<``, or bytes).

    Returns:
        The links and joints, checked to form a tree (see :class:`Description`).

    Raises:
        URDFError: for unsafe or malformed XML, missing or bad attributes, unknown links
            or joint types, two parents, cycles, or a mimic of an unknown joint or in a cycle.
    """
    root = _parse_xml(_read_source(urdf))
    links: list[str] = []
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise URDFError("a <link> element has no 'name' attribute")
        links.append(name)
    if not links:
        raise URDFError("the URDF has no <link> elements")
    link_set = set(links)
    joints = tuple(_joint_from_element(element, link_set) for element in root.findall("joint"))
    return Description(root.get("name") or "robot", tuple(links), joints, "URDF", URDFError)
