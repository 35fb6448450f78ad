"""One target, the solution nearest q0, with as little Python as possible around the kernel.

:func:`solve_fast` is what ``kinverse.solve(robot, T, q0, method="analytic")`` runs; with the
other options at their defaults, :func:`kinverse.solve` calls :func:`solve_lean` first, which
skips the generic preamble (settings, seed, task). :func:`solver` prepares a callable for one
robot that skips the rest of the per-call work (finding the robot's structure).

The fast path tests nothing in Python: the kernel (``_kernels.nearest_into``) is compiled for
one signature, float64 C-contiguous writable arrays, and may not compile others, so numba's
own dispatch is the type test (anything else raises TypeError, and is converted); the kernel
checks the shapes and the values (a rigid transform, a q0 finite and within the limits), and
the checks of ``_validate`` (through ``solve._checks``) run to convert any other input and to
word the error the kernel signalled.

Each result's q is a read-only row of a block of rows the kernel writes into (one block of
:data:`_ROWS` rows at a time per robot, each row handed out once: no later call writes it),
which saves the allocation of q and the ``setflags`` call of every solve.
"""

from __future__ import annotations

import itertools
import time
import weakref
from functools import partial

import numpy as np
from numba import types
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.solve._checks import check_q0, check_target, task_for
from kinverse.solve.analytic import _plan as P
from kinverse.solve.analytic._geometry import Geometry, geometry
from kinverse.solve.analytic._kernels import nearest_into
from kinverse.solve.results import REASONS, SolveResult

__all__ = ["ClosedFormSolver", "solve_fast", "solve_lean", "solver"]

FloatArray = NDArray[np.float64]
_ndarray = np.ndarray
_new = object.__new__
_clock = time.perf_counter
_CONVERGED, _UNREACHABLE, _JOINT_LIMITS = "converged", "unreachable", "joint_limits"
_OK, _LIMITED, _BAD = P.STATUS_OK, P.STATUS_JOINT_LIMITS, P.STATUS_BAD_TARGET  # _BAD and above: refused
assert all(r in REASONS for r in (_CONVERGED, _UNREACHABLE, _JOINT_LIMITS))

_SHIFT = 6
_ROWS = 1 << _SHIFT  # rows per block (3 kB)
_MASK = _ROWS - 1
_SIGNATURE = (types.float64[::1], types.float64[:, ::1], types.float64[::1], types.float64[:, ::1], types.int64)
_entry = nearest_into  # compiled for _SIGNATURE only, by _compile_entry


def _compile_entry() -> None:
    """Compile (or load from the cache) the one signature of the entry kernel, then forbid others."""
    if not _READY:
        nearest_into.compile(_SIGNATURE)
        nearest_into.disable_compile()
        _READY.append(True)


_READY: list[bool] = []


def _block(number: int) -> tuple[int, FloatArray, list[FloatArray]]:
    """Block ``number``: (number, rows the kernel writes, read-only views of its rows)."""
    rows = np.empty((_ROWS, 6))
    view = rows.view()
    view.setflags(write=False)
    return number, rows, list(view)


class _Prepared:
    """Per robot: its plan, a writable copy of ``robot.home`` and the current block of rows.

    Thread-safe without a lock: ``next`` on a counter is atomic, row j is row ``j % _ROWS`` of
    a block made for ``j // _ROWS``, and a call whose block number is not the current one
    makes a new block (two threads may both make one: each row is still used once).
    """

    __slots__ = ("block", "count", "home", "plan")

    def __init__(self, plan: ArrayLike, home: ArrayLike) -> None:
        _compile_entry()
        self.plan = np.array(plan, dtype=float)
        self.home = np.array(home, dtype=float)
        self.count = itertools.count()
        self.block = _block(-1)


# Per robot (by id, with a weak reference that removes the entry when the robot goes). A
# WeakKeyDictionary lookup costs ~0.3 us, a tenth of a solve; this one ~0.1 us.
_PREPARED: dict[int, tuple[weakref.ref[Robot], _Prepared]] = {}


def _forget(ref: weakref.ref[Robot], key: int) -> None:
    entry = _PREPARED.get(key)
    if entry is not None and entry[0] is ref:
        del _PREPARED[key]


def _prepared(robot: Robot) -> _Prepared:
    """The :class:`_Prepared` of ``robot``; InputError / SolverError as :func:`~kinverse.analytic.geometry`."""
    key = id(robot)
    entry = _PREPARED.get(key)
    if entry is not None and entry[0]() is robot:
        return entry[1]
    prep = _Prepared(geometry(robot).plan, np.array(robot.home, dtype=float))
    _PREPARED[key] = (weakref.ref(robot, partial(_forget, key=key)), prep)
    return prep


def _pose(target: ArrayLike) -> FloatArray:
    """Any other target as a new (4, 4) float array, or the error of ``solve``."""
    T, is_pose = check_target(target, check=False)
    if not is_pose:
        raise SolverError("method 'analytic' solves full (4, 4) pose targets; got a (3,) position "
                          "(use method 'lm' for positions)")
    return np.array(T, dtype=float, order="C")


def _reference(robot: Robot, q0: ArrayLike) -> FloatArray:
    """Any other q0 as a new writable (n,) float array (the kernel checks the values)."""
    if isinstance(q0, np.ndarray) and q0.dtype == np.float64 and q0.shape == (robot.dof,):
        return np.array(q0)  # a read-only or strided array
    return np.array(check_q0(robot, q0), dtype=float)


def _refuse(robot: Robot, T: FloatArray, q0: FloatArray) -> None:
    """The kernel refused T or q0: the full checks name the problem."""
    check_target(T)
    check_q0(robot, q0)
    raise InputError("target or q0 rejected")  # the checks above name the problem first


def _converted(prep: _Prepared, robot: Robot, target: ArrayLike, q0: ArrayLike | None, rows: FloatArray,
               k: int) -> tuple[int, float, float]:
    """The kernel's call on a target or q0 of other types or shapes, converted (or refused)."""
    T = _pose(target)
    ref = prep.home if q0 is None else _reference(robot, q0)
    status, ep, eo = _entry(prep.plan, T, ref, rows, k)
    if status >= _BAD:
        _refuse(robot, T, ref)
    return status, ep, eo


def solve_fast(prep: _Prepared, robot: Robot, target: ArrayLike, q0: ArrayLike | None, position_tolerance: float,
               orientation_tolerance: float, task: Task, start: float) -> SolveResult:
    """The closed-form solution of ``target`` nearest to q0 as a :class:`SolveResult`.

    Raises:
        InputError: for a target that is not a (4, 4) rigid transform, or a q0 of the wrong
            shape, not finite or outside the limits.
        SolverError: for a (3,) position target.
    """
    j = next(prep.count)
    number, k = j >> _SHIFT, j & _MASK
    block = prep.block
    if block[0] != number:
        block = prep.block = _block(number)
    try:
        status, ep, eo = _entry(prep.plan, target, prep.home if q0 is None else q0, block[1], k)
    except TypeError:  # not float64 C-contiguous writable arrays
        status = _BAD
    if status >= _BAD:
        status, ep, eo = _converted(prep, robot, target, q0, block[1], k)
    if status == _OK and ep <= position_tolerance and eo <= orientation_tolerance:
        success, reason = True, _CONVERGED
    else:
        success, reason = False, _JOINT_LIMITS if status == _LIMITED else _UNREACHABLE
    # The SolveResult of quick_result, built in place (a call less).
    result = _new(SolveResult)
    fields = result.__dict__
    fields["q"] = block[2][k]
    fields["success"] = success
    fields["position_error"] = ep
    fields["orientation_error"] = eo
    fields["iterations"] = 0
    fields["restarts"] = 0
    fields["time"] = _clock() - start
    fields["reason"] = reason
    fields["method"] = "analytic"
    fields["task"] = task
    fields["directions"] = None
    return result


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
    prep = entry[1] if entry is not None and entry[0]() is robot else _prepared(robot)
    return solve_fast(prep, robot, target, q0, position_tolerance, orientation_tolerance, _POSE, start)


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

    __slots__ = ("_prep", "geometry", "orientation_tolerance", "position_tolerance", "robot")

    def __init__(self, robot: Robot, position_tolerance: float = 1e-6, orientation_tolerance: float = 1e-5) -> None:
        self.geometry: Geometry = geometry(robot)
        self.robot = robot
        self.position_tolerance = positive_scalar(position_tolerance, "position_tolerance [m]", error=SolverError)
        self.orientation_tolerance = positive_scalar(orientation_tolerance, "orientation_tolerance [rad]",
                                                     error=SolverError)
        self._prep = _Prepared(self.geometry.plan, np.array(robot.home, dtype=float))

    def __call__(self, target: ArrayLike, q0: ArrayLike | None = None) -> SolveResult:
        """The solution of ``target`` (4, 4) nearest to ``q0`` (n,) within the limits.

        Raises:
            InputError: for a target that is not a (4, 4) rigid transform, or a q0 of the
                wrong shape, not finite or outside the limits.
        """
        return solve_fast(self._prep, self.robot, target, q0, self.position_tolerance, self.orientation_tolerance,
                          _POSE, _clock())

    def __reduce__(self) -> tuple[type[ClosedFormSolver], tuple[Robot, float, float]]:
        # Rebuilt from its arguments: the prepared rows and their counter belong to one process
        # (and pickling an itertools.count is deprecated).
        return ClosedFormSolver, (self.robot, self.position_tolerance, self.orientation_tolerance)

    def __repr__(self) -> str:
        return f"ClosedFormSolver({self.robot.name!r}, {self.geometry.kind})"


def solver(robot: Robot, *, position_tolerance: float = 1e-6, orientation_tolerance: float = 1e-5) -> ClosedFormSolver:
    """A callable ``(T, q0=None) -> SolveResult`` solving ``robot`` in closed form, prepared once.

    Same answers as ``kinverse.solve(robot, T, q0, method="analytic")``, about 0.4 us (an
    eighth) sooner per call (``benchmarks/results/analytic.md``): for loops over many targets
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
