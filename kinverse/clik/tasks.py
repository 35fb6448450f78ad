"""Tasks: which part of the tool pose a loop or a solver controls, and its error.

The task vector of the paper, x (m,), is a selection of the six rows of the pose,
[position; orientation], each with a weight. Its error is taken from the 6-D pose error

    e = [p_d - p ; log(R_d R^T)]            (world frame, [m] and [rad])

whose orientation part is the rotation vector (axis * angle) that turns the current
tool orientation R into the desired R_d. It pairs with the rows of the geometric
Jacobian (for small errors d/dt log(R_d R^T) = -omega), so the Jacobian transpose,
pseudo-inverse and damped least-squares schemes all converge with it, also from
errors near 180 degrees (docs/clik.md, "The orientation error"; Robotics Toolbox uses
the same error).

A weighted task multiplies both the selected error rows and the Jacobian rows by the
weights, so a least-squares scheme minimizes sum_i (w_i e_i)^2.

Besides row selections there is one task of another kind, ``Task.position_and_axis``:
the tool position plus the direction of one tool axis (free rotation about it), with
the error e_a = a x a_d and its exact Jacobian.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import real_array, real_scalar
from kinverse.exceptions import SolverError
from kinverse.model import _kernels
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot

__all__ = ["ROW_NAMES", "Task"]

FloatArray = NDArray[np.float64]

#: Names of the six rows of the pose error and of the geometric Jacobian.
ROW_NAMES = ("x", "y", "z", "rx", "ry", "rz")
_AXES = {"x": 0, "y": 1, "z": 2}


def _weight(value: object, name: str) -> float:
    """A task weight as a float; its sign and finiteness are checked with the others."""
    return real_scalar(value, f"task {name}", error=SolverError, finite=False)


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True, eq=False)
class Task:
    """What the loop controls: weighted rows of the pose error, or position plus an axis.

    Build one with the class methods :meth:`position`, :meth:`pose`,
    :meth:`orientation`, :meth:`select` or :meth:`position_and_axis`.

    Attributes:
        weights: Weight (6,) per row of [x, y, z, rx, ry, rz]; rows of weight 0 are not
            controlled. For an axis task the last three weights apply to e_a.
        axis: For :meth:`position_and_axis`, the tool axis (0, 1, 2 for x, y, z) to
            align; ``None`` for row tasks.
        name: A short name for reports.
    """

    weights: FloatArray
    axis: int | None = None
    name: str = "task"
    rows: tuple[int, ...] = field(init=False)
    _selected: FloatArray = field(init=False, repr=False)
    _index: NDArray[np.intp] = field(init=False, repr=False)
    _kernel_array: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        w = np.array(real_array(self.weights, "task weights", error=SolverError, finite=False))
        if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise SolverError(
                f"task weights must be 6 finite non-negative numbers, got {self.weights!r}"[:200])
        if not np.any(w > 0):
            raise SolverError("a task needs at least one row of positive weight")
        is_index = isinstance(self.axis, (int, np.integer)) and not isinstance(self.axis, bool)
        if self.axis is not None and (not is_index or self.axis not in (0, 1, 2)):
            raise SolverError(f"task axis must be 0, 1 or 2 (x, y, z), got {self.axis!r}")
        w.setflags(write=False)
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "rows", tuple(int(i) for i in np.flatnonzero(w > 0)))
        selected = w[list(self.rows)].copy()
        selected.setflags(write=False)
        object.__setattr__(self, "_selected", selected)
        object.__setattr__(self, "_index", np.array(self.rows))
        # (7,) the weights and the axis (-1 for row tasks), as the solver kernels take them.
        kernel = np.empty(7)
        kernel[:6] = w
        kernel[6] = -1.0 if self.axis is None else float(self.axis)
        object.__setattr__(self, "_kernel_array", kernel)

    # -------------------------------------------------------------- constructors
    # Unit weights give one shared instance per kind (a Task is immutable): building one costs
    # about 17 us, as much as a whole solve, and every track, converge and solve without a
    # task asks for one.
    @classmethod
    def position(cls, weight: float = 1.0) -> Task:
        """The tool position only (m = 3), the paper's case."""
        if cls is Task and type(weight) is float and weight == 1.0:
            return _unit("position")
        return cls(np.array([_weight(weight, "weight")] * 3 + [0.0] * 3), name="position")

    @classmethod
    def orientation(cls, weight: float = 1.0) -> Task:
        """The tool orientation only (m = 3)."""
        if cls is Task and type(weight) is float and weight == 1.0:
            return _unit("orientation")
        return cls(np.array([0.0] * 3 + [_weight(weight, "weight")] * 3), name="orientation")

    @classmethod
    def pose(cls, position_weight: float = 1.0, orientation_weight: float = 1.0) -> Task:
        """The full pose (m = 6); the orientation weight converts [rad] into task units."""
        if (cls is Task and type(position_weight) is float and position_weight == 1.0
                and type(orientation_weight) is float and orientation_weight == 1.0):
            return _unit("pose")
        return cls(np.array([_weight(position_weight, "position_weight")] * 3
                            + [_weight(orientation_weight, "orientation_weight")] * 3), name="pose")

    @classmethod
    def select(cls, rows: Sequence[int | str], weights: Sequence[float] | None = None) -> Task:
        """Chosen rows of the pose, by index (0-5) or name (x, y, z, rx, ry, rz).

        Examples:
            >>> Task.select(["x", "y"]).rows        # a planar x-y task
            (0, 1)
        """
        if rows is None or isinstance(rows, (str, bytes)) or not hasattr(rows, "__iter__") \
                or (isinstance(rows, np.ndarray) and rows.ndim == 0):
            raise SolverError(
                f"task rows must be a sequence of indices 0-5 or names {list(ROW_NAMES)}, got {rows!r}")
        index = []
        for r in rows:
            if isinstance(r, str):
                if r not in ROW_NAMES:
                    raise SolverError(f"unknown task row {r!r}; rows are {list(ROW_NAMES)}")
                index.append(ROW_NAMES.index(r))
            elif isinstance(r, (int, np.integer)) and not isinstance(r, bool) and 0 <= r < 6:
                index.append(int(r))
            else:
                raise SolverError(f"task rows are indices 0-5 or names {list(ROW_NAMES)}, got {r!r}")
        if len(set(index)) != len(index) or not index:
            raise SolverError(f"task rows must be distinct and non-empty, got {list(rows)}")
        values = [1.0] * len(index) if weights is None else \
            list(real_array(weights, "task weights", (-1,), error=SolverError, finite=False))
        if len(values) != len(index):
            raise SolverError(f"{len(index)} task rows but {len(values)} weights")
        w = np.zeros(6)
        w[index] = values
        if np.any(w[index] <= 0):
            raise SolverError(f"selected task rows need positive weights, got {values}")
        return cls(w, name="rows " + ",".join(ROW_NAMES[i] for i in sorted(index)))

    @classmethod
    def position_and_axis(cls, axis: str = "z", position_weight: float = 1.0,
                          axis_weight: float = 1.0) -> Task:
        """Tool position plus the direction of one tool axis, free to turn about it (m = 6, rank 5).

        The axis error is e_a = a x a_d, a and a_d the current and desired directions of
        the chosen tool axis in the world frame; its Jacobian is -S(a_d) S(a) J_w.
        """
        if not isinstance(axis, str) or axis not in _AXES:
            raise SolverError(f"axis must be one of {list(_AXES)}, got {axis!r}")
        return cls(np.array([_weight(position_weight, "position_weight")] * 3
                            + [_weight(axis_weight, "axis_weight")] * 3), axis=_AXES[axis],
                   name=f"position+{axis}-axis")

    # -------------------------------------------------------------- properties
    @property
    def m(self) -> int:
        """Number of task rows."""
        return len(self.rows)

    @property
    def has_orientation(self) -> bool:
        """Whether the task involves the tool orientation."""
        return self.axis is not None or any(r >= 3 for r in self.rows)

    # -------------------------------------------------------------- error and Jacobian
    def error(self, T_d: ArrayLike, T: ArrayLike) -> FloatArray:
        """Weighted task error e (m,) between a desired pose T_d (4, 4) and a pose T (4, 4)."""
        full = np.empty(6)
        T_d = real_array(T_d, "desired pose T_d", (4, 4))
        T = real_array(T, "current pose T", (4, 4))
        if self.axis is None:
            _kernels.pose_error(T_d, T, full)
        else:
            full[:3] = T_d[:3, 3] - T[:3, 3]
            full[3:] = np.cross(T[:3, self.axis], T_d[:3, self.axis])
        return full[self._index] * self._selected

    def linearize(
        self,
        T_d: FloatArray,
        T: FloatArray,
        J: FloatArray,
        twist_d: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Task error, task Jacobian and desired task velocity at one instant.

        Args:
            T_d: Desired tool pose (4, 4).
            T: Current tool pose (4, 4).
            J: Geometric Jacobian (6, n) at the current configuration.
            twist_d: Desired tool twist (6,) [m/s; rad/s], world frame; zero when None.

        Returns:
            ``(e, J_task, xdot_d)`` of shapes (m,), (m, n), (m,), such that
            de/dt = xdot_d - J_task @ qdot to first order.
        """
        w = self._selected
        index = self._index
        T_d = real_array(T_d, "desired pose T_d", (4, 4))
        T = real_array(T, "current pose T", (4, 4))
        J = real_array(J, "Jacobian J", (6, -1))
        if twist_d is not None:
            twist_d = real_array(twist_d, "desired twist twist_d", (6,))
        if self.axis is None:
            full = np.empty(6)
            _kernels.pose_error(T_d, T, full)
            e = full[index] * w
            J_task = J[index] * w[:, None]
            xdot = np.zeros(len(index)) if twist_d is None else twist_d[index] * w
            return e, J_task, xdot
        a = T[:3, self.axis]
        a_d = T_d[:3, self.axis]
        e = np.concatenate([T_d[:3, 3] - T[:3, 3], np.cross(a, a_d)])
        J_axis = -_skew(a_d) @ _skew(a) @ J[3:]
        J_task = np.vstack([J[:3], J_axis])
        if twist_d is None:
            xdot = np.zeros(6)
        else:
            xdot = np.concatenate([twist_d[:3], np.cross(a, np.cross(twist_d[3:], a_d))])
        return e[index] * w, J_task[index] * w[:, None], xdot[index] * w

    def check_robot(self, robot: Robot) -> None:
        """Refuse a task the robot cannot have, such as 6 rows on a planar arm.

        A task row the robot can never move (:attr:`Robot.moving_rows`) can never be
        controlled.

        Raises:
            InputError: if ``robot`` is not a Robot.
            SolverError: naming the rows the robot cannot move.
        """
        check_robot(robot)
        moving = robot.moving_rows.copy()
        if self.axis is not None:
            # The axis error lives in the angular rows jointly: any moving one serves it.
            moving[3:] = moving[3:].any()
        dead = [ROW_NAMES[r] for r in self.rows if not moving[r]]
        if dead:
            raise SolverError(
                f"task {self.name!r} controls rows {dead} that robot {robot.name!r} cannot move "
                f"(its Jacobian rows are always zero); choose other rows with Task.select"
            )


_UNIT_ROWS = {"position": (1.0, 1.0, 1.0, 0.0, 0.0, 0.0), "orientation": (0.0, 0.0, 0.0, 1.0, 1.0, 1.0),
              "pose": (1.0,) * 6}


@cache
def _unit(kind: str) -> Task:
    """The shared unit-weight task of ``kind`` (:meth:`Task.position`, ``orientation``, ``pose``)."""
    return Task(np.array(_UNIT_ROWS[kind]), name=kind)
