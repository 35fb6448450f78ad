"""The solution sets of the closed forms: :func:`analyze`, :func:`all_solutions` and the batch.

Every class of solutions (one per branch of the subproblems, modulo 2 pi) from the compiled
kernel, then per class the 2 pi representatives within the joint limits (``turns``), sorted by
distance to the reference; see :mod:`kinverse.analytic` for the rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, as_poses
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.solve.analytic import _plan as P
from kinverse.solve.analytic._geometry import Geometry, geometry
from kinverse.solve.analytic._kernels import run

__all__ = ["Solutions", "SolutionsBatch", "all_solutions", "all_solutions_batch", "analyze"]

FloatArray = NDArray[np.float64]
Turns = Literal["all", "nearest"]
_TURNS = ("all", "nearest")


@dataclass(frozen=True, eq=False)
class Solutions:
    """Every closed-form solution of one target (see :func:`analyze`); arrays read-only.

    Attributes:
        q: Solutions (k, n) [rad] or [m], sorted by distance to the reference; k = 0
            when the target is out of reach or every solution is outside the limits.
        position_error: |p_d - p(q)| of each row (k,) [m].
        orientation_error: Angle of R_d R(q)^T of each row (k,) [rad].
        classes: Index (k,) of each row's class (solutions equal modulo 2 pi share one).
        class_count: Number of classes found, before the joint limits (8 for a generic
            reachable target).
        degenerate: Whether the target has infinitely many solutions (a free joint).
        free_joints: Names of the joints set to their reference value because any value
            solves (empty when not degenerate).
        notes: A sentence on the degenerate case, or on why nothing was found; empty otherwise.
        geometry: The structure the solutions come from.
    """

    q: FloatArray
    position_error: FloatArray
    orientation_error: FloatArray
    classes: NDArray[np.int64]
    class_count: int
    degenerate: bool
    free_joints: tuple[str, ...]
    notes: str
    geometry: Geometry

    def __len__(self) -> int:
        return int(self.q.shape[0])


@dataclass(frozen=True, eq=False)
class SolutionsBatch:
    """Closed-form solutions of many targets (see :func:`all_solutions_batch`); arrays read-only.

    Attributes:
        q: (m, 8, n): row i holds ``count[i]`` solutions of target i, one per class (the
            representative nearest the reference), then NaN.
        count: Solutions per target (m,).
        position_error: (m, 8) [m], NaN where there is no solution.
        orientation_error: (m, 8) [rad], NaN where there is no solution.
        degenerate: (m,) whether target i has infinitely many solutions.
        geometry: The structure the solutions come from.
    """

    q: FloatArray
    count: NDArray[np.int64]
    position_error: FloatArray
    orientation_error: FloatArray
    degenerate: NDArray[np.bool_]
    geometry: Geometry

    def __len__(self) -> int:
        return int(self.count.shape[0])

    def solutions(self, i: int) -> FloatArray:
        """The solutions (count[i], n) of target i."""
        return self.q[i, : self.count[i]]


# ---------------------------------------------------------------------- single target
def _reference(robot: Robot, q0: ArrayLike | None) -> FloatArray:
    if q0 is None:
        return np.array(robot.home, dtype=float)
    q = robot.check_q(q0, "q0")
    if q.shape != (robot.dof,):
        raise InputError(f"q0 must have shape ({robot.dof},) for robot {robot.name!r}, got {q.shape}")
    return np.array(q, dtype=float)


def _check_turns(turns: str) -> str:
    if not isinstance(turns, str) or turns not in _TURNS:
        raise SolverError(f"unknown turns {turns!r}; expected one of {list(_TURNS)}")
    return turns


def _run(geo: Geometry, targets: FloatArray, qref: FloatArray, mode: int) -> tuple[FloatArray, FloatArray]:
    m = targets.shape[0]
    out = np.empty((m, P.MAX_CLASSES, 8))
    meta = np.empty((m, 3))
    bad = run(geo.plan, targets, qref, mode, out, meta)
    if bad >= 0:  # as_pose(s) checked these already; the kernel's check is a little stricter
        raise InputError(f"target {bad} is not a rigid transform (rotation block not orthonormal)")
    return out, meta


def _notes(robot: Robot, geo: Geometry, flags: int) -> tuple[tuple[str, ...], str]:
    # The flags name the structure's joints: the robot's in reverse order on a reversed chain.
    names = robot.joint_names[::-1] if geo.reversed else robot.joint_names
    free: list[str] = []
    notes: list[str] = []
    if flags & P.FLAG_SHOULDER:
        free.append(names[0])
        notes.append("shoulder singularity: the wrist point is on axis 1, so any value of "
                     f"{names[0]} works")
    if flags & P.FLAG_ELBOW:
        free.append(names[1])
        notes.append(f"the point joint 2 moves is on axis 2, so any value of {names[1]} works")
    if flags & P.FLAG_WRIST:
        if geo.kind == "spherical-wrist":
            free.append(names[3])
            notes.append(f"wrist singularity: axes 4 and 6 are aligned, so only {names[3]} +- {names[5]} "
                         f"is fixed")
        else:
            free.append(names[5])
            notes.append(f"wrist singularity: axis 6 is parallel to axes 2-4, so only {names[5]} +- "
                         f"({names[1]} + {names[2]} + {names[3]}) is fixed")
    text = "; ".join(notes)
    if notes and geo.reversed:
        text = "on the chain read from the tool to the base (axes numbered from the tool): " + text
    if free:
        text += f"; {', '.join(free)} set to the reference value (q0, or robot.home)"
    return tuple(free), text


def _representatives(geo: Geometry, value: float, i: int, ref: float) -> list[float]:
    """The values of joint i equal to ``value`` modulo 2 pi (revolute) within its limits."""
    plan = geo.plan
    k = 5 - i if geo.reversed else i  # the plan's joints are the reversed chain's
    lo, hi = plan[P.PL_LOWER + k], plan[P.PL_UPPER + k]
    tol = P.LIMIT_TOLERANCE
    if plan[P.PL_PRISMATIC + k] != 0.0:
        return [min(max(value, lo), hi)] if lo - tol <= value <= hi + tol else []
    two_pi = 2 * math.pi
    if math.isinf(lo) or math.isinf(hi):
        k = math.floor((ref - value) / two_pi + 0.5)
        if math.isfinite(hi):
            k = min(k, math.floor((hi + tol - value) / two_pi))
        if math.isfinite(lo):
            k = max(k, math.ceil((lo - tol - value) / two_pi))
        return [value + two_pi * k]
    kmin = math.ceil((lo - tol - value) / two_pi)
    kmax = math.floor((hi + tol - value) / two_pi)
    return [min(max(value + two_pi * k, lo), hi) for k in range(kmin, kmax + 1)]


def _nearest_value(values: list[float], ref: float) -> list[float]:
    return [min(values, key=lambda v: abs(v - ref))] if values else []


def analyze(
    robot: Robot,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    turns: Turns = "all",
    within_limits: bool = True,
) -> Solutions:
    """Every closed-form solution of one target, with what is known about them.

    Args:
        robot: A robot with a spherical wrist or three parallel axes (:func:`geometry`).
        target: Tool pose (4, 4) in the world frame.
        q0: Reference configuration (n,): free joints of a degenerate target take its values,
            representatives are chosen near it and rows are sorted by distance to it;
            ``robot.home`` when None.
        turns: ``"all"``: every 2 pi representative within the limits; ``"nearest"``: per
            class, the one nearest the reference.
        within_limits: False gives one row per class regardless of the limits (revolute
            joints nearest the reference when ``q0`` is given, else in (-pi, pi]); ``turns``
            is then ignored.

    Returns:
        A :class:`Solutions`.

    Raises:
        InputError: for a target that is not a rigid transform or a bad ``q0``.
        SolverError: for a robot without a supported structure.
        SolverError: for an unknown ``turns``.
    """
    geo = geometry(robot)
    _check_turns(turns)
    if not isinstance(within_limits, (bool, np.bool_)):
        raise SolverError(f"within_limits must be True or False, got {within_limits!r}")
    T = as_pose(target, "target")
    ref = _reference(robot, q0)
    out, meta = _run(geo, np.ascontiguousarray(T[np.newaxis]), ref[np.newaxis], P.MODE_CLASSES)
    count, flags = int(meta[0, P.M_COUNT]), int(meta[0, P.M_FLAGS])
    classes = out[0, :count]
    rows: list[tuple[int, FloatArray]] = []
    for j, row in enumerate(classes):
        q = row[:6]
        if not within_limits:
            if q0 is not None:
                q = np.where(robot.prismatic, q, q + 2 * np.pi * np.round((ref - q) / (2 * np.pi)))
            rows.append((j, np.array(q)))
            continue
        options = [_representatives(geo, float(q[i]), i, float(ref[i])) for i in range(robot.dof)]
        if turns == "nearest":
            options = [_nearest_value(o, float(ref[i])) for i, o in enumerate(options)]
        rows.extend((j, np.array(combo)) for combo in product(*options))
    Q = np.array([r for _, r in rows]).reshape(-1, robot.dof)
    index = np.array([j for j, _ in rows], dtype=np.int64)
    order = np.argsort(np.linalg.norm(Q - ref, axis=1), kind="stable")
    Q, index = Q[order], index[order]
    errors = _errors(robot, T, Q)
    free, notes = _notes(robot, geo, flags)
    if count == 0:
        notes = "no solution: the target is out of reach"
    elif not len(Q):
        notes = (f"{count} solution class(es), none within the joint limits"
                 + (f" ({notes})" if notes else ""))
    for a in (Q, index, *errors):
        a.setflags(write=False)
    return Solutions(Q, errors[0], errors[1], index, count, bool(free), free, notes, geo)


def _errors(robot: Robot, T: FloatArray, Q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Position [m] and orientation [rad] errors of each row of Q, by the robot's own FK."""
    if not len(Q):
        return np.zeros(0), np.zeros(0)
    F = robot.fk(Q)
    position = np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1)
    A = T[:3, :3] @ np.swapaxes(F[:, :3, :3], 1, 2)
    cos = np.clip((np.trace(A, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    sin = 0.5 * np.linalg.norm(np.stack([A[:, 2, 1] - A[:, 1, 2], A[:, 0, 2] - A[:, 2, 0],
                                         A[:, 1, 0] - A[:, 0, 1]], axis=1), axis=1)
    return position, np.arctan2(sin, cos)


def all_solutions(
    robot: Robot,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    turns: Turns = "all",
    within_limits: bool = True,
) -> FloatArray:
    """Every closed-form solution (k, n) of one target: :attr:`Solutions.q` of :func:`analyze`.

    Args:
        robot: A robot with a spherical wrist or three parallel axes.
        target: Tool pose (4, 4) in the world frame.
        q0: As in :func:`analyze`.
        turns: As in :func:`analyze`.
        within_limits: As in :func:`analyze`.

    Returns:
        Joint values (k, n) [rad] or [m], read-only; k = 0 when none exists.

    Raises:
        InputError, SolverError: as :func:`analyze`; a batch of targets goes to
            :func:`all_solutions_batch`.
    """
    arr = np.asarray(target) if isinstance(target, np.ndarray) else None
    if arr is not None and arr.ndim == 3:
        raise InputError(f"all_solutions takes one (4, 4) target; for a batch {arr.shape} use "
                         "kinverse.analytic.all_solutions_batch")
    return analyze(robot, target, q0, turns=turns, within_limits=within_limits).q


def all_solutions_batch(
    robot: Robot,
    targets: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    within_limits: bool = True,
) -> SolutionsBatch:
    """Closed-form solutions of many targets in one compiled call: one row per class.

    Args:
        robot: A robot with a spherical wrist or three parallel axes.
        targets: Tool poses (m, 4, 4) in the world frame.
        q0: Reference (n,) or (m, n): per class the 2 pi representative nearest to it
            within the limits, and the value of a free joint; ``robot.home`` when None.
        within_limits: False keeps every class, revolute joints in (-pi, pi].

    Returns:
        A :class:`SolutionsBatch`.

    Raises:
        InputError: for a target (named by index) that is not a rigid transform, or bad q0.
        SolverError: for a robot without a supported structure.
    """
    geo = geometry(robot)
    T = np.ascontiguousarray(as_poses(targets, "targets"))
    if T.ndim != 3:
        raise InputError(f"targets must have shape (m, 4, 4), got {T.shape}")
    m = T.shape[0]
    if q0 is None:
        ref = np.array(robot.home, dtype=float)[np.newaxis]
    else:
        ref = np.ascontiguousarray(robot.check_q(q0, "q0"), dtype=float)
        if ref.shape == (robot.dof,):
            ref = ref[np.newaxis]
        elif ref.shape != (m, robot.dof):
            raise InputError(f"q0 must have shape ({robot.dof},) or ({m}, {robot.dof}), got {ref.shape}")
    out, meta = _run(geo, T, ref, P.MODE_LIMITED if within_limits else P.MODE_CLASSES)
    count = meta[:, P.M_COUNT].astype(np.int64)
    q = np.ascontiguousarray(out[:, :, :6])
    position = np.ascontiguousarray(out[:, :, 6])
    orientation = np.ascontiguousarray(out[:, :, 7])
    empty = np.arange(P.MAX_CLASSES)[np.newaxis] >= count[:, np.newaxis]
    q[empty] = np.nan
    position[empty] = np.nan
    orientation[empty] = np.nan
    degenerate = meta[:, P.M_FLAGS] != 0
    for a in (q, count, position, orientation, degenerate):
        a.setflags(write=False)
    return SolutionsBatch(q, count, position, orientation, degenerate, geo)
