"""Which closed form a robot admits, read from its joint axes in the zero configuration.

Private: :func:`kinverse.analytic.geometry` is the public entry point. The derivation is
in ``docs/analytic.md``.

Every robot's forward kinematics is a product of exponentials of its joint twists, taken
in the world frame at q = 0 (Brockett 1984)::

    T(q) = E_1(q_1) E_2(q_2) ... E_6(q_6) M,    M = T(0),

E_i a rotation by q_i about the line through ``points[i]`` along ``axes[i]`` (revolute)
or a translation by q_i along ``axes[i]`` (prismatic). These lines are all the solvers
need, so a DH table, a URDF and any base or tool transform of the same arm give the same
lines and the same solutions. Two structures are recognised:

- ``"spherical-wrist"``: joints 4, 5, 6 revolute with axes through one point (the wrist
  centre), joints 1 and 2 revolute, joint 3 revolute or prismatic (PUMA 560, Stanford
  arm, KUKA- and ABB-like arms with a shoulder offset).
- ``"parallel-axes"``: six revolute joints, axes 2, 3, 4 parallel, axes 5 and 6 meeting
  in a point, axis 1 not parallel to the other three, axis 5 not parallel to them
  (the Universal Robots family).

Either may also be found on the chain **reversed**, read from the tool to the base (a
humanoid leg: hip axes meeting in a point, ankle axes meeting, three parallel pitch axes).
``T(q)^-1 = M^-1 E_6(q_6)^-1 ... E_1(q_1)^-1`` is again a product of exponentials, of the
lines taken through ``M^-1`` with their directions reversed, in the order 6 to 1, with the
tool pose ``M^-1``; the kernel then solves ``T^-1`` and reverses the joint values.

Tolerances are relative: a direction within :data:`GEOMETRY_TOLERANCE` rad of parallel,
or lines within ``GEOMETRY_TOLERANCE * scale`` metres of meeting, count as such (URDF
files round pi / 2 to a few digits). The closed form then solves the ideal structure and
the kernel polishes each solution with Newton steps on the real model, so a slightly
imperfect description still gets exact solutions.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from kinverse.exceptions import SolverError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.solve.analytic import _plan as P

FloatArray = NDArray[np.float64]
GeometryKind = Literal["spherical-wrist", "parallel-axes"]

#: Relative tolerance [rad, and metres per metre of arm] of "parallel" and "meeting".
GEOMETRY_TOLERANCE = 1e-5


@dataclass(frozen=True, eq=False)
class Geometry:
    """The closed-form structure detected in a robot (see :func:`kinverse.analytic.geometry`).

    Attributes:
        kind: ``"spherical-wrist"`` or ``"parallel-axes"``.
        description: One sentence naming what was found, for messages and reports.
        axes: Unit joint axes (6, 3) in the world frame at q = 0, read-only.
        points: A point on each joint axis (6, 3) [m], world frame at q = 0, read-only.
        home: Tool pose M = T(0) (4, 4), read-only.
        centre: The wrist centre (spherical wrist) or the point where axes 5 and 6 meet
            (parallel axes) (3,) [m], world frame at q = 0, read-only.
        position_case: For a spherical wrist, how axes 1 and 2 lie: ``"intersecting"``,
            ``"parallel"`` or ``"general"`` (a quartic); empty for parallel axes.
        scale: A length of the arm [m] (sum of the distances between consecutive axis
            points and the tool), the unit of the distance tolerances.
        plan: The packed array the kernel reads (private layout, see ``_kernels``).
        reversed: Whether the structure is that of the chain read from the tool to the base
            (joint 6 is then the structure's joint 1; ``centre`` is still in the world frame).
    """

    kind: GeometryKind
    description: str
    axes: FloatArray
    points: FloatArray
    home: FloatArray
    centre: FloatArray
    position_case: str
    scale: float
    plan: FloatArray = field(repr=False)
    reversed: bool = False


def zero_configuration_lines(robot: Robot) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Joint axes (n, 3), points on them (n, 3) and the tool pose (4, 4), all at q = 0."""
    T = np.array(robot.base, dtype=float)
    axes = np.empty((robot.dof, 3))
    points = np.empty((robot.dof, 3))
    for i, joint in enumerate(robot.joints):
        T = T @ joint.origin  # a joint's motion is the identity at q = 0
        axes[i] = T[:3, :3] @ joint.axis
        points[i] = T[:3, 3]
    home = T @ robot.tool
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes, points, home


def _closest_points(p1: FloatArray, w1: FloatArray, p2: FloatArray, w2: FloatArray,
                    tol: float) -> tuple[FloatArray, FloatArray, bool]:
    """Feet of the common normal of two lines (on line 1, on line 2) and whether they are parallel."""
    cross = np.cross(w1, w2)
    if np.linalg.norm(cross) <= tol:
        # Parallel: any foot on line 2 and its projection on line 1.
        foot2 = p2
        foot1 = p1 + w1 * (w1 @ (p2 - p1))
        return foot1, foot2, True
    d = p2 - p1
    b = w1 @ w2
    denom = 1.0 - b * b
    s = (w1 @ d - b * (w2 @ d)) / denom
    t = (b * (w1 @ d) - w2 @ d) / denom
    return p1 + s * w1, p2 + t * w2, False


def _line_distance(p1: FloatArray, w1: FloatArray, p2: FloatArray, w2: FloatArray, tol: float) -> float:
    f1, f2, _ = _closest_points(p1, w1, p2, w2, tol)
    return float(np.linalg.norm(f1 - f2))


def _perpendicular(w: FloatArray) -> FloatArray:
    """A unit vector perpendicular to the unit vector w."""
    other = np.array([1.0, 0.0, 0.0]) if abs(w[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e = np.cross(w, other)
    return e / np.linalg.norm(e)


def _angle(w1: FloatArray, w2: FloatArray) -> float:
    """Angle [rad] between two lines with directions w1, w2 (0 when parallel either way)."""
    return math.asin(min(1.0, float(np.linalg.norm(np.cross(w1, w2)))))


def _common_point(points: FloatArray, axes: FloatArray) -> tuple[FloatArray, float]:
    """The point nearest to the given lines (least squares) and its largest distance to them."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for p, w in zip(points, axes):
        P = np.eye(3) - np.outer(w, w)
        A += P
        b += P @ p
    c = np.asarray(np.linalg.lstsq(A, b, rcond=None)[0], dtype=float)
    worst = max(float(np.linalg.norm((np.eye(3) - np.outer(w, w)) @ (c - p))) for p, w in zip(points, axes))
    return c, worst


def _scale(points: FloatArray, home: FloatArray) -> float:
    chain = np.vstack([points, home[:3, 3]])
    length = float(np.linalg.norm(np.diff(chain, axis=0), axis=1).sum())
    return max(length, 1e-3)


def _spherical(limits: _Limits, axes: FloatArray, points: FloatArray, home: FloatArray, scale: float,
               kinds: str) -> Geometry | str:
    """The spherical-wrist structure, or why not (a phrase)."""
    ang, dist = GEOMETRY_TOLERANCE, GEOMETRY_TOLERANCE * scale
    if kinds[3:] != "RRR":
        return f"joints 4-6 are {kinds[3:]}, not three revolute joints"
    for i, j in ((3, 4), (4, 5)):
        if _angle(axes[i], axes[j]) <= ang:
            return f"axes {i + 1} and {j + 1} are parallel"
    centre, worst = _common_point(points[3:], axes[3:])
    if worst > dist:
        return f"axes 4-6 do not meet in a point (they pass {worst:.3g} m apart)"
    if kinds[:2] != "RR":
        return f"joints 1-2 are {kinds[:2]}, not revolute"
    w1, w2, w3 = axes[0], axes[1], axes[2]
    foot1, foot2, parallel = _closest_points(points[0], w1, points[1], w2, ang)
    a = float(np.linalg.norm(foot1 - foot2))
    if parallel and a <= dist:
        return "axes 1 and 2 coincide"
    prismatic3 = kinds[2] == "P"
    if not prismatic3 and np.linalg.norm(np.cross(w3, centre - points[2])) <= dist:
        return "axis 3 passes through the wrist centre (joint 3 cannot move it)"
    if parallel:
        case = "parallel"
        if not prismatic3 and _angle(w3, w2) <= ang:
            return "axes 1, 2 and 3 are parallel (the wrist centre would move in a plane)"
        if prismatic3 and abs(w3 @ w2) <= ang:
            return "axes 1 and 2 are parallel and joint 3 slides perpendicular to them"
        x = (foot1 - foot2) / a
    elif a <= dist:
        case = "intersecting"
        x = np.cross(w2, w1)
        x /= np.linalg.norm(x)
        if not prismatic3:
            reach = np.linalg.norm(np.cross(w3, points[2] - foot2))
            if reach <= dist:
                return "axis 3 passes through the point where axes 1 and 2 meet (the reach cannot change)"
    else:
        case = "general"
        x = (foot1 - foot2) / a
    y = np.cross(w2, x)
    if case == "intersecting":
        a = 0.0
        foot1 = foot2
    plan = P.new_plan()
    _pack_common(plan, limits, axes, points, home, scale, P.KIND_SPHERICAL)
    plan[P.PL_CASE] = {"intersecting": P.CASE_INTERSECTING, "parallel": P.CASE_PARALLEL,
                       "general": P.CASE_GENERAL}[case]
    plan[P.PL_C:P.PL_C + 3] = centre
    plan[P.PL_CM:P.PL_CM + 3] = _to_home(home, centre)
    plan[P.PL_O2:P.PL_O2 + 3] = foot2
    plan[P.PL_A1:P.PL_A1 + 3] = foot1
    plan[P.PL_X:P.PL_X + 3] = x
    plan[P.PL_Y:P.PL_Y + 3] = y
    plan[P.PL_A] = a
    plan[P.PL_W1Y] = w1 @ y
    plan[P.PL_W1Z] = w1 @ w2
    kind3 = "prismatic" if prismatic3 else "revolute"
    description = (f"spherical wrist: axes 4-6 meet at {np.round(centre, 6).tolist()} m (q = 0, world frame); "
                   f"axes 1 and 2 {case}" + ("" if case != "general" else f" ({a:.6g} m apart)")
                   + f"; joint 3 {kind3}")
    return _geometry("spherical-wrist", description, axes, points, home, centre, case, scale, plan)


def _parallel(limits: _Limits, axes: FloatArray, points: FloatArray, home: FloatArray, scale: float,
              kinds: str) -> Geometry | str:
    """The three-parallel-axes structure, or why not (a phrase)."""
    ang, dist = GEOMETRY_TOLERANCE, GEOMETRY_TOLERANCE * scale
    if kinds != "RRRRRR":
        return f"joints are {kinds}, not six revolute joints"
    w = axes[1]
    for i in (2, 3):
        if _angle(axes[i], w) > ang:
            return f"axes 2 and {i + 1} are not parallel ({np.degrees(_angle(axes[i], w)):.3g} deg)"
    for i, j in ((1, 2), (2, 3)):
        if _line_distance(points[i], axes[i], points[j], axes[j], ang) <= dist:
            return f"axes {i + 1} and {j + 1} coincide"
    if _angle(axes[0], w) <= ang:
        return "axis 1 is parallel to axes 2-4"
    if _angle(axes[4], w) <= ang:
        return "axis 5 is parallel to axes 2-4"
    if _angle(axes[4], axes[5]) <= ang:
        return "axes 5 and 6 are parallel"
    foot5, foot6, _ = _closest_points(points[4], axes[4], points[5], axes[5], ang)
    gap = float(np.linalg.norm(foot5 - foot6))
    if gap > dist:
        return f"axes 5 and 6 do not meet (they pass {gap:.3g} m apart)"
    centre = 0.5 * (foot5 + foot6)
    plan = P.new_plan()
    _pack_common(plan, limits, axes, points, home, scale, P.KIND_PARALLEL)
    plan[P.PL_C:P.PL_C + 3] = centre
    plan[P.PL_CM:P.PL_CM + 3] = _to_home(home, centre)
    plan[P.PL_X:P.PL_X + 3] = _perpendicular(w)
    description = (f"three parallel axes: axes 2-4 along {np.round(w, 6).tolist()}, axes 5 and 6 meet at "
                   f"{np.round(centre, 6).tolist()} m (q = 0, world frame)")
    return _geometry("parallel-axes", description, axes, points, home, centre, "", scale, plan)


def _to_home(home: FloatArray, point: FloatArray) -> FloatArray:
    """A world point at q = 0 expressed in the tool frame M."""
    return home[:3, :3].T @ (point - home[:3, 3])


class _Limits(NamedTuple):
    """Per joint of the chain as solved (6,): prismatic flags and limits [rad] or [m]."""

    prismatic: NDArray[np.bool_]
    lower: FloatArray
    upper: FloatArray


def _pack_common(plan: FloatArray, limits: _Limits, axes: FloatArray, points: FloatArray, home: FloatArray,
                 scale: float, kind: float) -> None:
    plan[P.PL_KIND] = kind
    plan[P.PL_SCALE] = scale
    plan[P.PL_W:P.PL_W + 18] = axes.ravel()
    plan[P.PL_P:P.PL_P + 18] = points.ravel()
    plan[P.PL_M:P.PL_M + 16] = home.ravel()
    plan[P.PL_PRISMATIC:P.PL_PRISMATIC + 6] = limits.prismatic
    plan[P.PL_LOWER:P.PL_LOWER + 6] = limits.lower
    plan[P.PL_UPPER:P.PL_UPPER + 6] = limits.upper
    # Unit vectors perpendicular to axes 4 and 6 (spherical) or 6 (parallel): the angle of
    # a rotation about an axis is read from what it does to them.
    plan[P.PL_E4:P.PL_E4 + 3] = _perpendicular(axes[3])
    plan[P.PL_E6:P.PL_E6 + 3] = _perpendicular(axes[5])
    R_M = home[:3, :3]
    plan[P.PL_W6M:P.PL_W6M + 3] = R_M.T @ axes[5]
    plan[P.PL_E6M:P.PL_E6M + 3] = R_M.T @ plan[P.PL_E6:P.PL_E6 + 3]
    plan[P.PL_WM:P.PL_WM + 3] = R_M.T @ axes[1]


def _geometry(kind: GeometryKind, description: str, axes: FloatArray, points: FloatArray, home: FloatArray,
              centre: FloatArray, case: str, scale: float, plan: FloatArray, reversed_: bool = False) -> Geometry:
    axes, points, home, centre = (np.array(a, dtype=float) for a in (axes, points, home, centre))
    for a in (axes, points, home, centre):
        a.setflags(write=False)
    return Geometry(kind, description, axes, points, home, centre, case, scale, plan, reversed_)


def reversed_lines(axes: FloatArray, points: FloatArray, home: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The lines (6, 3), (6, 3) and tool pose (4, 4) of the chain read from the tool to the base.

    ``T(q)^-1 = M^-1 E_6(-q_6) ... E_1(-q_1) = E'_1(q_6) ... E'_6(q_1) M^-1`` with
    ``E'_k = M^-1 E_(7-k)(-.) M``: the motion about (or along) the line ``M^-1 line_(7-k)``
    with its direction reversed, by the same joint value.
    """
    R, t = home[:3, :3], home[:3, 3]
    inverse = np.eye(4)
    inverse[:3, :3] = R.T
    inverse[:3, 3] = -R.T @ t
    return -(axes[::-1] @ R), (points[::-1] - t) @ R, inverse


def _structure(limits: _Limits, axes: FloatArray, points: FloatArray, home: FloatArray,
               kinds: str) -> Geometry | tuple[str, str]:
    """The first structure of the lines, or why neither (two phrases)."""
    scale = _scale(points, home)
    found = _spherical(limits, axes, points, home, scale, kinds)
    if isinstance(found, Geometry):
        return found
    other = _parallel(limits, axes, points, home, scale, kinds)
    if isinstance(other, Geometry):
        return other
    return found, other


def detect(robot: Robot) -> Geometry:
    """The closed-form structure of ``robot``, or a :class:`SolverError` naming what was checked."""
    kinds = "".join("P" if p else "R" for p in robot.prismatic)
    if robot.dof != 6:
        raise SolverError(f"robot {robot.name!r} has {robot.dof} joints; the closed forms need 6 "
                          "(a spherical wrist, or three parallel axes as in the UR family)")
    axes, points, home = zero_configuration_lines(robot)
    limits = _Limits(np.asarray(robot.prismatic), np.asarray(robot.lower, dtype=float),
                     np.asarray(robot.upper, dtype=float))
    found = _structure(limits, axes, points, home, kinds)
    if isinstance(found, Geometry):
        return found
    back = _Limits(limits.prismatic[::-1].copy(), limits.lower[::-1].copy(), limits.upper[::-1].copy())
    axes_r, points_r, home_r = reversed_lines(axes, points, home)
    other = _structure(back, axes_r, points_r, home_r, kinds[::-1])
    if isinstance(other, Geometry):
        other.plan[P.PL_REVERSED] = 1.0
        centre = home[:3, :3] @ other.centre + home[:3, 3]  # the reversed chain's world is the tool frame at q = 0
        description = ("on the chain read from the tool to the base (joints 6 to 1 numbered 1 to 6), "
                       + other.description.replace(" m (q = 0, world frame)", " m (q = 0, tool frame)"))
        return _geometry(other.kind, description, axes, points, home, centre, other.position_case, other.scale,
                         other.plan, reversed_=True)
    scale = _scale(points, home)
    raise SolverError(
        f"robot {robot.name!r} ({kinds}) has no closed form kinverse supports, from its joint axes at q = 0: "
        f"spherical wrist (joints 4-6 revolute through one point, joints 1-2 revolute): {found[0]}; "
        f"UR-like (six revolute joints, axes 2-4 parallel, axes 5 and 6 meeting): {found[1]}; "
        f"read from the tool to the base (joints 6 to 1 as joints 1 to 6): spherical wrist: {other[0]}; "
        f"UR-like: {other[1]}; tolerance {GEOMETRY_TOLERANCE:g} rad and {GEOMETRY_TOLERANCE * scale:.3g} m"
    )


# Detected structures (or the refusal), per robot: robots are immutable, and detection
# costs ~100 us, far more than a solve. Weak keys: a robot dropped by the caller goes.
_GEOMETRIES: weakref.WeakKeyDictionary[Robot, Geometry | SolverError] = weakref.WeakKeyDictionary()


def geometry(robot: Robot) -> Geometry:
    """The closed-form structure of ``robot`` (detected once per robot, then cached).

    Raises:
        InputError: if ``robot`` is not a :class:`kinverse.Robot`.
        SolverError: if the robot has neither structure (the closed forms cannot solve it);
            the message says what was checked and where each check failed.
    """
    check_robot(robot)
    found = _GEOMETRIES.get(robot)
    if found is None:
        try:
            found = detect(robot)
        except SolverError as exc:
            found = exc
        _GEOMETRIES[robot] = found
    if isinstance(found, SolverError):
        raise SolverError(str(found))
    return found


def supports(robot: Robot) -> bool:
    """Whether ``robot`` has a structure with a closed form (see :func:`geometry`)."""
    try:
        geometry(robot)
    except SolverError:
        return False
    return True
