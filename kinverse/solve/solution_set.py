"""Every solution of one target: :func:`solutions`, distinct joint configurations sorted by distance to q0.

For arms with a closed form (a 6R arm with a spherical wrist, or with three parallel
axes as the UR family; :mod:`kinverse.solve.analytic`) the set is complete: every
solution within the limits. For any other arm it is a deterministic multi-start search
with the compiled LM solver: rounds of starts drawn uniformly within the limits (keyed
on ``seed``, as the solver's restarts), each solved, until ``count`` distinct solutions
are found, or for a non-redundant arm until a whole round finds nothing new. A
redundant arm has infinitely many solutions (its self-motion), so it needs a ``count``.

Distinct means: two configurations whose joint values all agree within ``tolerance``
are one solution, the difference of revolute joints taken modulo 2 pi: values a whole
turn apart put the arm in the same place, so a UR5 (limits of +-2 pi) has 8 solutions for
a generic pose, not 8 x 2^6. Of each such class the value returned on a revolute joint is
the turn within the limits nearest q0 (nearest the value found when q0 is None). Distance
to q0 is the Euclidean norm of q - q0 [rad, m] of that representative.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_int, positive_scalar
from kinverse.clik.tasks import Task
from kinverse.exceptions import SolverError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.solve import _restarts, analytic
from kinverse.solve._checks import check_q0, check_seed, check_target, task_for
from kinverse.solve.batch import solve_batch

__all__ = ["solutions"]

FloatArray = NDArray[np.float64]

# Starts per round of the multi-start search, and the cap on rounds.
_ROUND = 32
_MAX_ROUNDS = 16


def joint_difference(robot: Robot, q: FloatArray, q_ref: FloatArray) -> FloatArray:
    """q - q_ref (..., n), wrapped into [-pi, pi) on revolute joints."""
    d = np.asarray(q, dtype=float) - q_ref
    return np.where(robot.prismatic, d, (d + math.pi) % (2.0 * math.pi) - math.pi)


def nearest_turns(robot: Robot, Q: FloatArray, q_ref: FloatArray) -> FloatArray:
    """Q (k, n) with each revolute joint moved by whole turns to the value within the limits nearest q_ref."""
    turns = 2.0 * math.pi * np.arange(-3, 4)[:, None, None]
    candidates = Q[None] + np.where(robot.prismatic, 0.0, turns)  # (7, k, n)
    valid = (candidates >= robot.lower) & (candidates <= robot.upper)
    cost = np.where(valid, np.abs(candidates - q_ref), np.inf)
    best = np.argmin(cost, axis=0)  # ties (the same value) and a joint with no other valid turn keep Q
    out = np.take_along_axis(candidates, best[None], axis=0)[0]
    return np.where(np.isfinite(cost.min(axis=0)), out, Q)


def distinct(robot: Robot, Q: FloatArray, tolerance: float) -> FloatArray:
    """The rows of Q (k, n) with duplicates (all joints within tolerance, modulo 2 pi where unlimited) removed.

    The first of each group is kept, so the order of Q decides which representative stays.
    """
    kept: list[FloatArray] = []
    for q in Q:
        if all(np.abs(joint_difference(robot, q, other)).max(initial=0.0) > tolerance for other in kept):
            kept.append(q)
    return np.array(kept).reshape(len(kept), robot.dof)


def solutions(
    robot: Robot,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    count: int | None = None,
    seed: int = 0,
    *,
    task: Task | None = None,
    tolerance: float = 1e-3,
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
) -> FloatArray:
    """Distinct joint configurations q (k, n) that all put the tool at ``target``, within the limits.

    Args:
        robot: The robot.
        target: A tool pose (4, 4) or a tool position (3,) [m], as in :func:`kinverse.solve`.
        q0: Reference configuration (n,) within the limits: the solutions are sorted by
            their distance to it (the module docstring states the metric), nearest first;
            None keeps the order found (the closed form's, or the search's).
        count: At most this many solutions (the nearest ones when q0 is given); None for
            all of them, which a redundant arm without a closed form does not have.
        seed: Seed of the multi-start search, an integer in [0, 2**64).
        task: As in :func:`kinverse.solve`; the closed forms serve the full pose only.
        tolerance: Two solutions closer than this on every joint are one [rad] or [m].
        position_tolerance: Accuracy of each solution [m].
        orientation_tolerance: Accuracy of each solution [rad].

    Returns:
        A read-only (k, n) array, k = 0 when no solution was found (out of reach).

    Raises:
        InputError: for a bad target or a q0 outside the limits.
        SolverError: for a count that is not a positive integer, a non-positive tolerance,
            or ``count=None`` on a redundant arm without a closed form.

    Examples:
        >>> import numpy as np
        >>> from kinverse import robots, solutions
        >>> panda = robots.load("panda")
        >>> Q = solutions(panda, panda.fk(panda.home), q0=panda.home, count=5)
        >>> Q.shape, bool(np.allclose(Q[0], panda.home, atol=1e-3))
        ((5, 7), True)
    """
    check_robot(robot)
    T_d, is_pose = check_target(target)
    task = task_for(task, is_pose)
    q_ref = None if q0 is None else check_q0(robot, q0)
    if count is not None:
        count = positive_int(count, "count (solutions wanted)", error=SolverError)
    tolerance = positive_scalar(tolerance, "tolerance [rad or m]", error=SolverError)
    key = int(check_seed(seed))
    if is_pose and task.name == "pose" and analytic.supports(robot):
        Q = np.asarray(analytic.all_solutions(robot, T_d), dtype=float).reshape(-1, robot.dof)
        Q = distinct(robot, Q, tolerance)
    else:
        m = len(task.rows) if task.axis is None else 5
        if count is None and robot.dof > m:
            raise SolverError(
                f"robot {robot.name!r} has {robot.dof} joints for a {m}-row task: its solutions form a "
                "continuum (self-motion); give count= for that many distinct ones")
        Q = _search(robot, T_d, task, q_ref, count, key, tolerance, position_tolerance, orientation_tolerance)
    if q_ref is not None and len(Q):
        Q = nearest_turns(robot, Q, q_ref)
        Q = Q[np.argsort(np.linalg.norm(Q - q_ref, axis=1), kind="stable")]
    if count is not None:
        Q = Q[:count]
    Q = np.ascontiguousarray(Q)
    Q.setflags(write=False)
    return Q


def _search(robot: Robot, T_d: FloatArray, task: Task, q_ref: FloatArray | None, count: int | None, key: int,
            tolerance: float, position_tolerance: float, orientation_tolerance: float) -> FloatArray:
    """The multi-start search: rounds of starts until count distinct solutions, or a round with nothing new."""
    limits = robot.compiled.limits
    found = np.empty((0, robot.dof))
    targets = np.broadcast_to(T_d if task.has_orientation else T_d[:3, 3], (_ROUND, *T_d.shape)
                              if task.has_orientation else (_ROUND, 3))
    q = np.empty(robot.dof)
    for r in range(_MAX_ROUNDS):
        starts = np.empty((_ROUND, robot.dof))
        for i in range(_ROUND):
            # Attempt 0 of key + i: a draw the solver's own restarts (attempts >= 1) never make.
            _restarts.draw_configuration(np.uint64((key + r * _ROUND + i) % 2**64), 0, limits, q)
            starts[i] = q
        if r == 0 and q_ref is not None:
            starts[0] = q_ref  # the solution nearest q0 is most likely reached from q0
        batch = solve_batch(robot, np.ascontiguousarray(targets), starts, task=task, workers=1, max_restarts=0, position_tolerance=position_tolerance,
                            orientation_tolerance=orientation_tolerance)
        before = len(found)
        found = distinct(robot, np.concatenate([found, batch.q[batch.success]]), tolerance)
        if count is not None and len(found) >= count:
            break
        if count is None and r > 0 and len(found) == before:
            break
    return found
