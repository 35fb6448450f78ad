"""Hypothesis strategies shared by the reliability tests (and by later solver tests).

Random robots are drawn as Denavit-Hartenberg tables plus a base and a tool given as
(xyz, rpy) pairs. Everything needed to check kinverse against them is computed here
independently of kinverse's own code: the DH product (:func:`dh_fk`), rotations from
scipy, and a URDF writer (:func:`dh_to_urdf`) that spells every DH factor as its own
URDF joint instead of reusing kinverse's folding of DH rows into joint origins.

Use::

    from strategies import dh_robots, dh_to_urdf, dh_fk, joint_values, urdf_trees
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

# Angles that make axes parallel (0, pi) or perpendicular (+-pi/2): the special cases
# of real arms, drawn often on purpose.
SPECIAL_ANGLES = (0.0, math.pi / 2, -math.pi / 2, math.pi)
REVOLUTE_LIMIT = 4.0  # [rad], limits of the random revolute joints
PRISMATIC_LIMIT = 1.0  # [m]


@dataclass(frozen=True)
class RandomDH:
    """A random DH robot: rows of (a, alpha, d, theta, kind) and base/tool as (xyz, rpy).

    ``continuous`` marks revolute joints written without limits (URDF ``continuous``).
    """

    rows: tuple[tuple[float, float, float, float, str, bool], ...]
    convention: str
    base: tuple[tuple[float, float, float], tuple[float, float, float]]
    tool: tuple[tuple[float, float, float], tuple[float, float, float]]

    @property
    def dof(self) -> int:
        return len(self.rows)

    def reach(self) -> float:
        """An upper bound on the distance of any frame from the base origin [m]."""
        total = float(np.abs(self.base[0]).sum() + np.abs(self.tool[0]).sum())
        for a, _alpha, d, _theta, kind, _cont in self.rows:
            total += abs(a) + abs(d) + (PRISMATIC_LIMIT if kind == "prismatic" else 0.0)
        return total

    def dh_rows(self) -> list[dict]:
        """Rows in the form :meth:`kinverse.Robot.from_dh` takes."""
        out = []
        for i, (a, alpha, d, theta, kind, cont) in enumerate(self.rows):
            limit = PRISMATIC_LIMIT if kind == "prismatic" else REVOLUTE_LIMIT
            row = {"a": a, "alpha": alpha, "d": d, "theta": theta, "kind": kind, "name": f"j{i}"}
            if not cont:
                row.update(lower=-limit, upper=limit)
            out.append(row)
        return out

    def base_matrix(self) -> np.ndarray:
        return xyz_rpy_matrix(*self.base)

    def tool_matrix(self) -> np.ndarray:
        return xyz_rpy_matrix(*self.tool)

    def robot(self):
        """The kinverse robot built from the DH table (the thing under test)."""
        from kinverse import Robot

        return Robot.from_dh(self.dh_rows(), convention=self.convention,
                             base=self.base_matrix(), tool=self.tool_matrix(), name="random")


# ---------------------------------------------------------------------- independent maths
def xyz_rpy_matrix(xyz, rpy) -> np.ndarray:
    """URDF origin (xyz [m], fixed-axis roll-pitch-yaw [rad]) as a (4, 4) matrix, via scipy."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix()  # extrinsic x, y, z = Rz Ry Rx
    T[:3, 3] = xyz
    return T


def _rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tz(d):
    T = np.eye(4)
    T[2, 3] = d
    return T


def _tx(a):
    T = np.eye(4)
    T[0, 3] = a
    return T


def dh_fk(model: RandomDH, q) -> np.ndarray:
    """Tool pose (4, 4) by multiplying the textbook DH matrices, for one q (n,)."""
    T = model.base_matrix()
    for (a, alpha, d, theta, kind, _c), qi in zip(model.rows, q):
        th = theta + (qi if kind == "revolute" else 0.0)
        dd = d + (qi if kind == "prismatic" else 0.0)
        if model.convention == "standard":
            T = T @ _rz(th) @ _tz(dd) @ _tx(a) @ _rx(alpha)
        else:
            T = T @ _rx(alpha) @ _tx(a) @ _rz(th) @ _tz(dd)
    return T @ model.tool_matrix()


def _fmt(x: float) -> str:
    return repr(float(x))


def dh_to_urdf(model: RandomDH) -> str:
    """URDF text of a DH robot, one URDF joint per DH factor.

    Standard row: moving joint about / along z, then fixed joints Rz(theta), Tz(d),
    Tx(a), Rx(alpha) (the motion commutes with Rz(theta) Tz(d), so it may come first).
    Modified row: fixed Rx(alpha), Tx(a), Rz(theta), Tz(d), then the moving joint.
    The base and the tool are fixed joints with xyz / rpy origins.
    """
    links = ["world"]
    joints: list[str] = []

    def add(kind: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), limit: float | None = None,
            name: str | None = None) -> None:
        parent = links[-1]
        child = f"link{len(links)}"
        links.append(child)
        jname = name or f"fixed{len(joints)}"
        body = (f'<origin xyz="{" ".join(map(_fmt, xyz))}" rpy="{" ".join(map(_fmt, rpy))}"/>'
                f'<parent link="{parent}"/><child link="{child}"/>')
        if kind != "fixed":
            body += '<axis xyz="0 0 1"/>'
            if limit is not None:
                body += f'<limit lower="{-limit!r}" upper="{limit!r}" effort="1" velocity="1"/>'
        joints.append(f'<joint name="{jname}" type="{kind}">{body}</joint>')

    add("fixed", xyz=model.base[0], rpy=model.base[1], name="base_joint")
    for i, (a, alpha, d, theta, kind, cont) in enumerate(model.rows):
        if kind == "prismatic":
            moving = ("prismatic", PRISMATIC_LIMIT)
        else:
            moving = ("continuous", None) if cont else ("revolute", REVOLUTE_LIMIT)
        constant_z = [("fixed", dict(rpy=(0.0, 0.0, theta))), ("fixed", dict(xyz=(0.0, 0.0, d)))]
        constant_x = [("fixed", dict(xyz=(a, 0.0, 0.0))), ("fixed", dict(rpy=(alpha, 0.0, 0.0)))]
        if model.convention == "standard":
            add(moving[0], limit=moving[1], name=f"j{i}")
            for k, kw in constant_z + constant_x:
                add(k, **kw)
        else:
            for k, kw in constant_x[::-1] + constant_z:
                add(k, **kw)
            add(moving[0], limit=moving[1], name=f"j{i}")
    add("fixed", xyz=model.tool[0], rpy=model.tool[1], name="tool_joint")
    body = "".join(f'<link name="{name}"/>' for name in links) + "".join(joints)
    return f'<?xml version="1.0"?>\n<robot name="random">{body}</robot>'


# ---------------------------------------------------------------------- strategies
def lengths(max_value: float = 1.0) -> st.SearchStrategy[float]:
    """Link lengths [m]: zero often, otherwise any value in [-max, max]."""
    return st.one_of(st.just(0.0), st.floats(-max_value, max_value, allow_nan=False))


def angles() -> st.SearchStrategy[float]:
    """Twists and offsets [rad]: the parallel / perpendicular cases often, else random."""
    return st.one_of(st.sampled_from(SPECIAL_ANGLES), st.floats(-math.pi, math.pi, allow_nan=False))


@st.composite
def dh_row(draw):
    kind = draw(st.sampled_from(["revolute", "revolute", "prismatic"]))
    return (draw(lengths()), draw(angles()), draw(lengths()), draw(angles()), kind,
            kind == "revolute" and draw(st.booleans()))


@st.composite
def poses_xyz_rpy(draw, identity_often: bool = True):
    if identity_often and draw(st.booleans()):
        return ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    xyz = tuple(draw(st.floats(-1.0, 1.0, allow_nan=False)) for _ in range(3))
    rpy = (draw(angles()), draw(st.floats(-1.5, 1.5)), draw(angles()))
    return (xyz, rpy)


@st.composite
def dh_robots(draw, min_dof: int = 1, max_dof: int = 30):
    """Random DH robots of ``min_dof`` to ``max_dof`` joints (see :class:`RandomDH`)."""
    rows = draw(st.lists(dh_row(), min_size=min_dof, max_size=max_dof))
    return RandomDH(tuple(rows), draw(st.sampled_from(["standard", "modified"])),
                    draw(poses_xyz_rpy()), draw(poses_xyz_rpy()))


def joint_values(model: RandomDH, rng: np.random.Generator, count: int | None = None) -> np.ndarray:
    """Configurations inside the random robot's limits (unlimited joints in [-pi, pi])."""
    limit = np.array([PRISMATIC_LIMIT if r[4] == "prismatic" else
                      (math.pi if r[5] else REVOLUTE_LIMIT) for r in model.rows])
    size = (model.dof,) if count is None else (count, model.dof)
    return rng.uniform(-limit, limit, size=size)


# ---------------------------------------------------------------------- hostile XML
_TAGS = ["robot", "link", "joint", "parent", "child", "origin", "axis", "limit", "mimic",
         "visual", "inertial", "transmission", "gazebo", "material", "xacro:macro"]
_ATTRS = ["name", "type", "link", "xyz", "rpy", "lower", "upper", "velocity", "effort",
          "joint", "multiplier"]
_VALUES = st.one_of(
    st.sampled_from(["revolute", "continuous", "prismatic", "fixed", "floating", "planar",
                     "l0", "l1", "l2", "j0", "j1", "0 0 1", "0 0 0", "1 0", "nan 0 0",
                     "inf 0 0", "1e308 1e308 1e308", "-1", "1", "0", "1e400", "-inf", "",
                     " ", "1 2 3 4", "0x10", "1_000"]),
    st.text(max_size=12),
)


def _xml_escape(text: str) -> str:
    # Characters XML 1.0 cannot carry at all are dropped; the rest is escaped.
    allowed = "".join(c for c in text if c in "\t\n\r" or 0x20 <= ord(c) < 0xD800
                      or 0xE000 <= ord(c) <= 0xFFFD or ord(c) >= 0x10000)
    return (allowed.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


@st.composite
def _element(draw, depth: int):
    tag = draw(st.sampled_from(_TAGS))
    attrs = draw(st.dictionaries(st.sampled_from(_ATTRS), _VALUES, max_size=4))
    attr_text = "".join(f' {k}="{_xml_escape(v)}"' for k, v in attrs.items())
    children = draw(st.lists(_element(depth - 1), max_size=3)) if depth > 0 else []
    return f"<{tag}{attr_text}>{''.join(children)}</{tag}>"


@st.composite
def urdf_trees(draw, max_depth: int = 2):
    """Well-formed XML of random robot / link / joint elements with random attributes."""
    children = draw(st.lists(_element(max_depth), max_size=8))
    name = _xml_escape(draw(st.text(max_size=8)))
    return f'<robot name="{name}">{"".join(children)}</robot>'
