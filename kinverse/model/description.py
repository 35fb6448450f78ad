"""A robot description as plain data: links, and the joints between them, as read from a file.

The URDF and MJCF readers return a :class:`Description`; :class:`~kinverse.Robot` (a chain of
it) and :class:`~kinverse.Model` (all of it) are built from one. The checks every source
shares live here: one parent per link, no cycle, one root, mimic couplings that name a
moving joint and do not loop. Names that are not found get the nearest ones in the message.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from kinverse.exceptions import ModelError
from kinverse.model.joints import Joint, Mimic

__all__ = ["ChainParts", "Description", "JointSpec", "listing", "near_matches", "resolve_couplings"]

FloatArray = NDArray[np.float64]
MOVING = ("revolute", "continuous", "prismatic")
#: Joint kinds a description may hold; only MOVING and "fixed" can be modelled.
KINDS = MOVING + ("fixed", "floating", "planar", "ball", "free")
#: How many names a message lists before it gives the count of the rest.
SHOWN = 8


def listing(names: Iterable[str], shown: int = SHOWN) -> str:
    """``['a', 'b'] and 3 more`` for messages: the first few names and how many are left."""
    names = list(names)
    text = repr(names[:shown])
    return text if len(names) <= shown else f"{text} and {len(names) - shown} more"


def near_matches(name: str, choices: Iterable[str], what: str) -> str:
    """A message for an unknown name: the nearest known ones, then how many there are."""
    choices = list(choices)
    close = difflib.get_close_matches(str(name), choices, n=5, cutoff=0.5)
    hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
    return f"{name!r} is not a {what} of the robot{hint} ({len(choices)} {what}s: {listing(choices)})"


@dataclass(frozen=True, eq=False)
class JointSpec:
    """A joint as the file states it (plain data).

    Attributes:
        name: Joint name.
        kind: One of ``revolute``, ``continuous``, ``prismatic``, ``fixed``, ``floating``,
            ``planar``, ``ball``, ``free``.
        parent: Parent link.
        child: Child link.
        origin: Parent link frame -> joint frame (4, 4).
        axis: Unit axis (3,) in the joint frame.
        lower: Lower limit [rad] or [m].
        upper: Upper limit [rad] or [m].
        velocity: Velocity limit [rad/s] or [m/s]; ``inf`` when not given.
        mimic: The coupling the joint follows, or None.
    """

    name: str
    kind: str
    parent: str
    child: str
    origin: FloatArray
    axis: FloatArray
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    mimic: Mimic | None = None

    def joint(self, origin: FloatArray | None = None, mimic: Mimic | None = None) -> Joint:
        """The moving joint of the chain form, with another origin (folded fixed joints)."""
        return Joint(name=self.name, kind="prismatic" if self.kind == "prismatic" else "revolute",
                     origin=self.origin if origin is None else origin, axis=self.axis, lower=self.lower,
                     upper=self.upper, velocity=self.velocity, child=self.child, mimic=mimic)


@dataclass(frozen=True)
class ChainParts:
    """What a serial :class:`~kinverse.Robot` is made of, cut from a description.

    Attributes:
        joints: Moving joints from base to tip (mimic joints coupled to their last source).
        sources: Independent joints off the chain that mimic joints on it follow.
        tool: Last moving joint frame -> tip link frame (4, 4).
        base_link: The base link.
        tip_link: The tip link.
    """

    joints: tuple[Joint, ...]
    sources: tuple[Joint, ...]
    tool: FloatArray
    base_link: str
    tip_link: str


@dataclass(frozen=True, eq=False)
class Description:
    """Links and joints of a robot, checked to form a tree.

    Attributes:
        name: Robot name.
        links: Link names in document order (MJCF: bodies, the hidden frames between a
            body's joints, and sites).
        joints: The joints.
        source: ``"URDF"`` or ``"MJCF"``.
        error: Exception class for problems of this description.
        hidden: Links that are not frames a user names (MJCF's frames between joints).

    Raises:
        ModelError: (``error``) for duplicate names, unknown links, a link with two parents,
            a cycle, or a mimic coupling of an unknown or fixed joint or in a cycle.
    """

    name: str
    links: tuple[str, ...]
    joints: tuple[JointSpec, ...]
    source: str = "URDF"
    error: type[ModelError] = ModelError
    hidden: frozenset[str] = frozenset()
    by_child: dict[str, JointSpec] = field(init=False, repr=False)
    by_name: dict[str, JointSpec] = field(init=False, repr=False)
    children: dict[str, list[str]] = field(init=False, repr=False)
    couplings: dict[str, tuple[str, float, float]] = field(init=False, repr=False)
    problems: dict[str, str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        error = self.error
        if not self.links:
            raise error(f"the {self.source} has no links")
        link_set = set(self.links)
        if len(link_set) != len(self.links):
            seen: set[str] = set()
            twice = next(link for link in self.links if link in seen or seen.add(link))  # type: ignore[func-returns-value]
            raise error(f"link {twice!r} is defined twice")
        by_child: dict[str, JointSpec] = {}
        by_name: dict[str, JointSpec] = {}
        children: dict[str, list[str]] = {link: [] for link in self.links}
        for joint in self.joints:
            if joint.name in by_name:
                raise error(f"joint {joint.name!r} is defined twice")
            for end in (joint.parent, joint.child):
                if end not in link_set:
                    raise error(f"joint {joint.name!r} names link {end!r}, which is not a link of the robot")
            if joint.child in by_child:
                raise error(f"link {joint.child!r} has two parents: joints "
                            f"{by_child[joint.child].name!r} and {joint.name!r}")
            by_name[joint.name] = joint
            by_child[joint.child] = joint
            children[joint.parent].append(joint.child)
        # With one parent per link, a cycle shows as links no root reaches. Links already
        # known to reach a root end the walk, so the check is linear in the number of links.
        rooted: set[str] = set()
        for link in self.links:
            seen_here = {link}
            walk = [link]
            current = link
            while current in by_child and current not in rooted:
                current = by_child[current].parent
                if current in seen_here:
                    raise error(f"the joints form a cycle through link {current!r}")
                seen_here.add(current)
                walk.append(current)
            rooted.update(walk)
        set_ = object.__setattr__
        set_(self, "by_child", by_child)
        set_(self, "by_name", by_name)
        set_(self, "children", children)
        # A broken coupling (real files have them) is an error only where the joint is used.
        problems: dict[str, str] = {}
        set_(self, "couplings", resolve_couplings(by_name, None, problems))
        set_(self, "problems", problems)

    # ------------------------------------------------------------------ queries
    def roots(self) -> list[str]:
        """Links without a parent, in document order."""
        return [link for link in self.links if link not in self.by_child]

    def root(self) -> str:
        """The one root link, or an error naming the roots."""
        roots = self.roots()
        if len(roots) != 1:
            raise self.error(f"the {self.source} has {len(roots)} root links {listing(roots)}; a robot is "
                             "one tree (choose one with base_link for a chain)")
        return roots[0]

    def check_link(self, link: object, what: str) -> str:
        """``link`` if it names a link, else an error with the nearest names."""
        if not isinstance(link, str):
            raise self.error(f"{what} must be a link name (str), got {type(link).__name__}")
        if link not in self.children or link in self.hidden:
            visible = [name for name in self.links if name not in self.hidden]
            raise self.error(f"{what} " + near_matches(link, visible, "link"))
        return link

    def leaves(self, link: str) -> list[str]:
        """Leaf links below ``link``, in document order (hidden frames never are leaves)."""
        found = []
        stack = [link]
        while stack:
            current = stack.pop()
            stack.extend(self.children[current])
            if not self.children[current]:
                found.append(current)
        order = {name: i for i, name in enumerate(self.links)}
        return sorted(found, key=order.__getitem__)

    def path(self, base: str, tip: str) -> list[JointSpec]:
        """Joints from ``base`` down to ``tip``, or an error if tip is not below base."""
        joints: list[JointSpec] = []
        link = tip
        while link != base:
            if link not in self.by_child:
                raise self.error(f"link {tip!r} does not descend from base_link {base!r}")
            joints.append(self.by_child[link])
            link = self.by_child[link].parent
        joints.reverse()
        return joints

    # ------------------------------------------------------------------ chains
    def chain(self, base_link: str | None = None, tip_link: str | None = None) -> ChainParts:
        """The serial chain between two links.

        Args:
            base_link: The chain's first link; the root of the tree by default.
            tip_link: The tool link; by default the single leaf below ``base_link``.

        Raises:
            ModelError: (``error``) for unknown links, an ambiguous root or tip (the message
                lists the first candidates and their count), a tip not below the base, a
                floating, planar, ball or free joint on the chain, or no moving joint.
        """
        base = self.root() if base_link is None else self.check_link(base_link, "base_link")
        if tip_link is None:
            leaves = self.leaves(base)
            if len(leaves) != 1:
                raise self.error(f"several leaf links below {base!r} ({len(leaves)}): {listing(leaves)}; "
                                 "choose one with tip_link")
            tip = leaves[0]
        else:
            tip = self.check_link(tip_link, "tip_link")
        joints: list[Joint] = []
        on_chain: set[str] = set()
        carried = np.eye(4)
        for spec in self.path(base, tip):
            if spec.kind == "fixed":
                carried = carried @ spec.origin
                continue
            if spec.kind not in MOVING:
                raise self.error(f"joint {spec.name!r} is {spec.kind}; only revolute, continuous, prismatic "
                                 "and fixed joints are supported on a chain (a floating base is an option "
                                 "of kinverse.Model)")
            if spec.name in self.problems:
                raise self.error(self.problems[spec.name])
            mimic = self._mimic(spec.name)
            joints.append(spec.joint(carried @ spec.origin, mimic))
            on_chain.add(spec.name)
            carried = np.eye(4)
        if not joints:
            raise self.error(f"the chain from {base!r} to {tip!r} has no moving joints")
        sources = []
        for joint in joints:
            if joint.mimic is not None and joint.mimic.joint not in on_chain:
                on_chain.add(joint.mimic.joint)
                sources.append(self.by_name[joint.mimic.joint].joint(np.eye(4)))
        return ChainParts(tuple(joints), tuple(sources), carried, base, tip)

    def _mimic(self, name: str) -> Mimic | None:
        if name not in self.couplings:
            return None
        source, multiplier, offset = self.couplings[name]
        return Mimic(source, multiplier, offset)


def resolve_couplings(by_name: Mapping[str, JointSpec | Joint], error: type[ModelError] | None,
                      problems: dict[str, str] | None = None) -> dict[str, tuple[str, float, float]]:
    """Every mimic joint's coupling to its last (independent) source, mimics of mimics folded:
    ``q_a = m_a q_b + o_a`` and ``q_b = m_b q_s + o_b`` give ``q_a = m_a m_b q_s + m_a o_b + o_a``.

    A mimic of a missing or fixed joint, or a cycle, raises ``error``; with ``error=None`` it is
    recorded in ``problems`` (joint name -> message) instead, to be raised when the joint is used.
    """
    problems = {} if problems is None else problems
    resolved: dict[str, tuple[str, float, float]] = {}
    for name, spec in by_name.items():
        if spec.mimic is None or name in resolved or name in problems:
            continue
        trail = [name]
        current = spec
        problem = ""
        while current.mimic is not None:
            source = current.mimic.joint
            if source not in by_name:
                problem = f"joint {current.name!r} mimics a missing joint: {near_matches(source, by_name, 'joint')}"
            elif source in trail:
                cycle = " -> ".join(trail[trail.index(source):] + [source])
                problem = f"mimic cycle: {cycle}; a mimic joint must end at an independent joint"
            elif by_name[source].kind not in MOVING:
                problem = (f"joint {current.name!r} mimics joint {source!r}, which is {by_name[source].kind}, "
                           "not a revolute, continuous or prismatic joint")
            elif source in problems:
                problem = problems[source]
            if problem:
                for joint_name in trail:
                    problems[joint_name] = problem
                break
            trail.append(source)
            current = by_name[source]
            if source in resolved:
                break
        if problem:
            continue
        # Fold from the end of the trail back to its start.
        last = trail[-1]
        root_source, multiplier, offset = resolved.get(last, (last, 1.0, 0.0))
        for joint_name in reversed(trail[:-1]):
            link = by_name[joint_name].mimic
            assert link is not None
            multiplier, offset = link.multiplier * multiplier, link.multiplier * offset + link.offset
            resolved[joint_name] = (root_source, multiplier, offset)
    if error is not None and problems:
        raise error(next(iter(problems.values())))
    return resolved
