"""Which task directions a configuration can move: :func:`task_directions`, for targets only partly reached.

A robot that cannot reach a full pose (a 5-joint arm, an arm with a locked joint) or a
task whose Jacobian loses rank at the answer leaves an error that no joint motion can
reduce. The task Jacobian J (the task's rows of [linear; angular], m x n) at q says which:
its left singular vectors with non-zero singular value span the directions the joints can
move the tool in (``achieved``: any error left along them is a local minimum or a limit),
the others the directions they cannot (``unreachable``). The error at q is split along both.
:func:`kinverse.solve` attaches this report to a result that did not converge, worked out when
it is first read (:class:`DirectionsLater`), so that a failed solve returns at its budget.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, real_array
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.transforms import so3_log

__all__ = ["DirectionsLater", "TaskDirections", "task_directions"]

FloatArray = NDArray[np.float64]

_AXES = ("x", "y", "z", "rx", "ry", "rz")
# A singular value below this fraction of the largest counts as zero (rank deficiency).
RANK_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class TaskDirections:
    """The task directions a configuration can and cannot move; arrays are read-only.

    Attributes:
        rows: The task rows, indices into [x y z rx ry rz].
        rank: Rank of the task Jacobian at q (singular values above ``RANK_TOLERANCE``
            times the largest).
        singular_values: Of the task Jacobian, largest first (m,).
        achieved: (rank, 6) orthonormal directions in [x y z rx ry rz] coordinates ([m] and
            [rad] rows mixed as in the Jacobian) that the joints move at q.
        unreachable: (m - rank, 6) the directions of the task they cannot move at q.
        error: The task error at q (6,) [m; rad], zero outside the task's rows.
        error_achieved: Norm of the error along ``achieved``.
        error_unreachable: Norm of the error along ``unreachable``: what no motion from q reduces.
    """

    rows: tuple[int, ...]
    rank: int
    singular_values: FloatArray
    achieved: FloatArray
    unreachable: FloatArray
    error: FloatArray
    error_achieved: float
    error_unreachable: float

    @property
    def full_rank(self) -> bool:
        """Whether the joints move every direction of the task at q."""
        return self.rank == len(self.rows)

    def describe(self) -> str:
        """One line per unreachable direction, with the error left along it."""
        if self.full_rank:
            return f"task rank {self.rank} of {len(self.rows)}: every direction of the task is reachable at q"
        lines = [f"task rank {self.rank} of {len(self.rows)}: {len(self.unreachable)} direction(s) the joints "
                 f"cannot move at q (error along them {self.error_unreachable:.3g}, along the others "
                 f"{self.error_achieved:.3g})"]
        for u in self.unreachable:
            terms = " + ".join(f"{c:.3f} {_AXES[i]}" for i, c in enumerate(u) if abs(c) > 1e-3)
            lines.append(f"  unreachable: {terms}")
        return "\n".join(lines)


def task_directions(robot: Robot, q: ArrayLike, target: ArrayLike, task: Task | None = None) -> TaskDirections:
    """The directions of ``task`` that configuration q can and cannot move, and the error along each.

    Args:
        robot: The robot.
        q: Configuration (n,) [rad] or [m].
        target: Tool pose (4, 4) or position (3,) [m].
        task: The task (rows of [x y z rx ry rz]); the full pose for a pose, the position
            for a position. Axis tasks are not supported.

    Returns:
        A :class:`TaskDirections`.

    Raises:
        InputError: for a bad q or target, or an axis task.

    Examples:
        >>> import numpy as np
        >>> from kinverse import robots
        >>> ur5 = robots.load("ur5")
        >>> arm = ur5.lock({5: 0.0})              # the last joint locked: 5 joints for 6 rows
        >>> d = task_directions(arm, np.array([0.1, -1.2, 1.4, -1.6, -1.5]), ur5.fk(ur5.home))
        >>> d.rank, len(d.unreachable)
        (5, 1)
    """
    qv = robot.check_q(q, "q")
    if qv.shape != (robot.dof,):
        raise InputError(f"q must have shape ({robot.dof},), got {qv.shape}")
    arr = real_array(target, "target (a (4, 4) pose or a (3,) position)")
    if arr.shape == (3,):
        T_d = np.eye(4)
        T_d[:3, 3] = arr
        task = Task.position() if task is None else task
    else:
        T_d = as_pose(arr, "target")
        task = Task.pose() if task is None else task
    if task.axis is not None:
        raise InputError("task_directions takes a task of rows; an axis task is not supported")
    rows = list(task.rows)
    T = robot.fk(qv)
    full = np.concatenate([T_d[:3, 3] - T[:3, 3], so3_log(T_d[:3, :3] @ T[:3, :3].T)])
    error = np.zeros(6)
    error[rows] = full[rows]
    J = robot.jacobian(qv)[rows]
    U, S, _ = np.linalg.svd(J, full_matrices=True)
    rank = int(np.sum(S > RANK_TOLERANCE * S.max(initial=0.0))) if S.size and S.max() > 0 else 0
    basis = np.zeros((len(rows), 6))
    basis[:, rows] = U.T  # each left singular vector in [x y z rx ry rz] coordinates
    achieved, unreachable = basis[:rank], basis[rank:]
    e_rows = error[rows]
    along = U.T @ e_rows
    out = [np.pad(S, (0, max(0, len(rows) - S.size))), achieved, unreachable, error]
    for a in out:
        a.setflags(write=False)
    return TaskDirections(tuple(rows), rank, out[0], out[1], out[2], out[3],
                          float(np.linalg.norm(along[:rank])), float(np.linalg.norm(along[rank:])))


class DirectionsLater:
    """The arguments of :func:`task_directions`, kept by a failed result until its ``directions``
    is first read (:attr:`kinverse.solve.results.SolveResult.directions`): the SVD and the
    forward kinematics then run once, after the solve has returned.

    Args:
        robot: The robot.
        q: The result's configuration (n,), read-only.
        target: The target pose (4, 4), a copy no caller changes.
        task: The task (of rows).
    """

    __slots__ = ("q", "robot", "target", "task")

    def __init__(self, robot: Robot, q: FloatArray, target: FloatArray, task: Task) -> None:
        self.robot, self.q, self.target, self.task = robot, q, target, task

    def __call__(self) -> TaskDirections:
        """The report :func:`task_directions` gives for the kept arguments."""
        return task_directions(self.robot, self.q, self.target, self.task)
