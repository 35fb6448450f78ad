"""One target, the solution nearest q0, with as little Python as possible around the kernel.

:func:`solve_one` is what ``kinverse.solve(robot, T, q0, method="analytic")`` runs; with the
other options at their defaults, :func:`kinverse.solve` calls :func:`solve_lean` first, which
skips the generic preamble (settings, seed, task). :func:`solver` prepares a callable for one
robot that skips the rest of the per-call work (finding the robot's structure).

The fast path tests types only (exact dtype, C-contiguous and writable: numba dispatches
anything else far more slowly), and the kernel checks the values (a rigid transform, a q0
finite and within the limits); the checks of ``_validate`` (through ``solve._checks``) run to
convert any other input and to word the error the kernel signalled.
"""

from __future__ import annotations

import time
import weakref
from functools import partial

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.solve._checks import check_q0, check_target, task_for
from kinverse.solve.analytic import _plan as P
from kinverse.solve.analytic._geometry import Geometry, geometry
from kinverse.solve.analytic._kernels import nearest
from kinverse.solve.results import REASONS, SolveResult, quick_result

__all__ = ["ClosedFormSolver", "solve_lean", "solve_one", "solver"]

FloatArray = NDArray[np.float64]
_F64 = np.dtype(np.float64)
_ndarray = np.ndarray
_empty = np.empty
_clock = time.perf_counter
_CONVERGED, _UNREACHABLE, _JOINT_LIMITS = "converged", "unreachable", "joint_limits"
_OK, _LIMITED, _BAD = P.STATUS_OK, P.STATUS_JOINT_LIMITS, P.STATUS_BAD_TARGET  # _BAD and above: refused
assert all(r in REASONS for r in (_CONVERGED, _UNREACHABLE, _JOINT_LIMITS))

# Per robot (by id, with a weak reference that removes the entry when the robot goes): the
# plan and a writable copy of robot.home. A WeakKeyDictionary lookup costs ~0.3 us, a tenth of
# a solve; this one ~0.1 us.
_PREPARED: dict[int, tuple[weakref.ref[Robot], FloatArray, FloatArray]] = {}


def _forget(ref: weakref.ref[Robot], key: int) -> None:
    entry = _PREPARED.get(key)
    if entry is not None and entry[0] is ref:
        del _PREPARED[key]


def _prepared(robot: Robot) -> tuple[FloatArray, FloatArray]:
    """(plan, home) of ``robot``; InputError / SolverError as :func:`~kinverse.analytic.geometry`."""
    key = id(robot)
    entry = _PREPARED.get(key)
    if entry is not None and entry[0]() is robot:
        return entry[1], entry[2]
    geo = geometry(robot)
    home = np.array(robot.home, dtype=float)
    _PREPARED[key] = (weakref.ref(robot, partial(_forget, key=key)), geo.plan, home)
    return geo.plan, home


def _pose(target: ArrayLike) -> FloatArray:
    """Any other target as a new (4, 4) float array, or the error of ``solve``."""
    T, is_pose = check_target(target, check=False)
    if not is_pose:
        raise SolverError("method 'analytic' solves full (4, 4) pose targets; got a (3,) position "
                          "(use method 'lm' for positions)")
    return T


def _reference(robot: Robot, q0: ArrayLike) -> FloatArray:
    """Any other q0 as a new writable (n,) float array (the kernel checks the values)."""
    if isinstance(q0, np.ndarray) and q0.dtype == np.float64 and q0.shape == (robot.dof,):
        return np.array(q0)  # a read-only or strided array: numba would dispatch it slowly
    return check_q0(robot, q0)


def _refuse(robot: Robot, T: FloatArray, q0: FloatArray) -> None:
    """The kernel refused T or q0: the full checks name the problem."""
    check_target(T)
    check_q0(robot, q0)
    raise InputError("target or q0 rejected")  # the checks above name the problem first


def solve_one(robot: Robot, plan: FloatArray, home: FloatArray, target: ArrayLike, q0: ArrayLike | None,
              position_tolerance: float, orientation_tolerance: float, task: Task, start: float) -> SolveResult:
    """The closed-form solution of ``target`` nearest to q0 as a :class:`SolveResult`.

    Raises:
        InputError: for a target that is not a (4, 4) rigid transform, or a q0 of the wrong
            shape, not finite or outside the limits.
        SolverError: for a (3,) position target.
    """
    T = target
    if not (type(T) is _ndarray and T.dtype is _F64 and T.flags.carray and T.shape == (4, 4)):  # type: ignore
        T = _pose(target)
    if q0 is None:
        ref = home
    elif type(q0) is _ndarray and q0.dtype is _F64 and q0.flags.carray and q0.shape == home.shape:  # type: ignore
        ref = q0
    else:
        ref = _reference(robot, q0)
    q = _empty(6)
    status, ep, eo = nearest(plan, T, ref, q)
    if status >= _BAD:
        _refuse(robot, T, ref)  # type: ignore[arg-type]
    q.setflags(write=False)
    if status == _OK and ep <= position_tolerance and eo <= orientation_tolerance:
        return quick_result(q, True, ep, eo, _clock() - start, _CONVERGED, "analytic", task)
    reason = _JOINT_LIMITS if status == _LIMITED else _UNREACHABLE
    return quick_result(q, False, ep, eo, _clock() - start, reason, "analytic", task)


_POSE = task_for(None, True)


_INF = float("inf")


def solve_lean(robot: Robot, target: ArrayLike, q0: ArrayLike | None, position_tolerance: float,
               orientation_tolerance: float) -> SolveResult | None:
    """``solve(robot, target, q0, method="analytic", position_tolerance=..., orientation_tolerance=...)``
    when the target is an array and both tolerances are positive finite floats, else None (the
    generic path decides: lists, frames, other tolerances)."""
    start = _clock()
    if not (type(target) is _ndarray and type(position_tolerance) is float and 0.0 < position_tolerance < _INF
            and type(orientation_tolerance) is float and 0.0 < orientation_tolerance < _INF):
        return None
    entry = _PREPARED.get(id(robot))
    if entry is not None and entry[0]() is robot:
        plan, home = entry[1], entry[2]
    else:
        plan, home = _prepared(robot)
    return solve_one(robot, plan, home, target, q0, position_tolerance, orientation_tolerance, _POSE, start)


class ClosedFormSolver:
    """A closed-form solver prepared for one robot (see :func:`solver`).

    ``solver(T)`` or ``solver(T, q0)`` returns what ``kinverse.solve(robot, T, q0,
    method="analytic")`` with the solver's tolerances returns (a :class:`~kinverse.SolveResult`,
    the solution within the limits nearest q0, ``robot.home`` when None), without the per-call
    argument handling ``solve`` shares with every method.

    Attributes:
        robot: The robot.
        geometry: Its closed-form structure (:class:`~kinverse.analytic.Geometry`).
        position_tolerance: Success threshold on the position error [m].
        orientation_tolerance: Success threshold on the orientation error [rad].
    """

    __slots__ = ("_home", "_plan", "geometry", "orientation_tolerance", "position_tolerance", "robot")

    def __init__(self, robot: Robot, position_tolerance: float = 1e-6, orientation_tolerance: float = 1e-5) -> None:
        self.geometry: Geometry = geometry(robot)
        self.robot = robot
        self.position_tolerance = positive_scalar(position_tolerance, "position_tolerance [m]", error=SolverError)
        self.orientation_tolerance = positive_scalar(orientation_tolerance, "orientation_tolerance [rad]",
                                                     error=SolverError)
        self._plan = self.geometry.plan
        self._home = np.array(robot.home, dtype=float)

    def __call__(self, target: ArrayLike, q0: ArrayLike | None = None) -> SolveResult:
        """The solution of ``target`` (4, 4) nearest to ``q0`` (n,) within the limits.

        Raises:
            InputError: for a target that is not a (4, 4) rigid transform, or a q0 of the
                wrong shape, not finite or outside the limits.
        """
        return solve_one(self.robot, self._plan, self._home, target, q0, self.position_tolerance,
                         self.orientation_tolerance, _POSE, _clock())

    def __repr__(self) -> str:
        return f"ClosedFormSolver({self.robot.name!r}, {self.geometry.kind})"


def solver(robot: Robot, *, position_tolerance: float = 1e-6, orientation_tolerance: float = 1e-5) -> ClosedFormSolver:
    """A callable ``(T, q0=None) -> SolveResult`` solving ``robot`` in closed form, prepared once.

    Same answers as ``kinverse.solve(robot, T, q0, method="analytic")``, about 0.5 us (a
    tenth) sooner per call (``benchmarks/results/analytic.md``): for loops over many targets
    one at a time (for arrays of targets, ``kinverse.solve_batch(..., method="analytic")``).

    Args:
        robot: A robot with a spherical wrist or three parallel axes.
        position_tolerance: Success threshold on the position error [m].
        orientation_tolerance: Success threshold on the orientation error [rad].

    Returns:
        A :class:`ClosedFormSolver`.

    Raises:
        InputError: if ``robot`` is not a :class:`kinverse.Robot`.
        SolverError: for a robot without a supported structure, or non-positive tolerances.

    Example:
        >>> import numpy as np
        >>> from kinverse import analytic, robots
        >>> puma = robots.load("puma560")
        >>> ik = analytic.solver(puma)
        >>> r = ik(puma.fk(np.array([0.3, 0.6, -1.2, 0.4, 0.9, -0.5])))
        >>> r.success, r.reason
        (True, 'converged')
    """
    return ClosedFormSolver(robot, position_tolerance, orientation_tolerance)
