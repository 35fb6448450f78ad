"""Closed-form inverse kinematics: every solution of six-joint arms with a special structure.

Two structures have closed forms, and both are recognised from the joint axes of the
model in its zero configuration (never from its name), so a DH table and a URDF of the
same arm, with any base and tool transform, give the same solutions:

- a **spherical wrist** (joints 4, 5, 6 revolute with axes through one point), with
  revolute joints 1 and 2 and a revolute or prismatic joint 3: PUMA 560, the Stanford arm
  (RRPRRR), KUKA- and ABB-like arms with a shoulder offset. Pieper's method: the wrist
  centre fixes joints 1-3 (up to 4 ways), the orientation fixes joints 4-6 (2 ways each);
- **three parallel axes** (joints 2, 3, 4), six revolute joints, axes 5 and 6 meeting:
  the Universal Robots family. Joint 1 from the height of the wrist point along the
  parallel axes (2 ways), joint 5 from the tool axis (2 ways), joint 6, then a planar
  two-link problem (2 ways).

So a generic target has at most 8 solutions modulo 2 pi (8 classes), and each is exact to
rounding: every candidate is checked by forward kinematics and polished by Newton steps
when the model is only nearly special (see :data:`GEOMETRY_TOLERANCE`). The derivation,
the detection and the degenerate cases are described in ``docs/analytic.md``.

Joint limits and turns: a class is a solution modulo 2 pi on the revolute joints.
Within limits (the default) each class gives every representative ``q_i + 2 pi k`` that
lies within the limits (``turns="all"``; a joint without limits on one side gives only
the representative nearest the reference) or only the nearest to the reference
(``turns="nearest"``); classes with no representative inside the limits are dropped. The
reference is ``q0``, or ``robot.home`` when it is not given.

Degenerate targets (a wrist singularity, where two wrist axes line up; a shoulder
singularity, where the wrist point lies on axis 1) have infinitely many solutions: the free
joint takes its reference value, one representative set is returned, and
:class:`Solutions` says so (``degenerate``, ``free_joints``, ``notes``).

One target: ``kinverse.solve(robot, T, q0, method="analytic")`` returns the solution within
the limits nearest to q0 (every class and every 2 pi representative considered), and
:func:`solver` prepares the same call once per robot for loops over many targets.

Example:
    >>> import numpy as np
    >>> from kinverse import analytic, robots
    >>> puma = robots.load("puma560")
    >>> T = puma.fk(np.array([0.3, 0.6, -1.2, 0.4, 0.9, -0.5]))
    >>> Q = analytic.all_solutions(puma, T, within_limits=False)
    >>> Q.shape
    (8, 6)
    >>> bool(np.abs(puma.fk(Q) - T).max() < 1e-12)
    True
"""

from __future__ import annotations

from kinverse.solve.analytic._geometry import GEOMETRY_TOLERANCE, Geometry, geometry, supports
from kinverse.solve.analytic._sets import (
    Solutions,
    SolutionsBatch,
    all_solutions,
    all_solutions_batch,
    analyze,
)
from kinverse.solve.analytic._solver import ClosedFormSolver, solver

__all__ = [
    "GEOMETRY_TOLERANCE",
    "ClosedFormSolver",
    "Geometry",
    "Solutions",
    "SolutionsBatch",
    "all_solutions",
    "all_solutions_batch",
    "analyze",
    "geometry",
    "solver",
    "supports",
]
