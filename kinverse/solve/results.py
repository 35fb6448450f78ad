"""Results of the positional solver: :class:`SolveResult` (one target) and :class:`BatchResult` (many)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, overload

import numpy as np
from numpy.typing import NDArray

from kinverse.clik.tasks import Task
from kinverse.solve.directions import DirectionsLater, TaskDirections

if TYPE_CHECKING:
    from kinverse.model.robot import Robot

__all__ = ["REASONS", "BatchResult", "BatchRows", "SolveResult", "quick_result"]

FloatArray = NDArray[np.float64]

#: Reason names, indexed by the codes of :attr:`BatchResult.reason`.
REASONS = ("converged", "unreachable", "joint_limits", "iteration_budget", "time_budget", "max_jump")


class _Directions:
    """The ``directions`` field of :class:`SolveResult`, worked out on its first read.

    A failed solve stores a :class:`~kinverse.solve.directions.DirectionsLater` (what the
    report needs) instead of the report, so that it returns at its budget; the first read
    works the report out and keeps it in place of the arguments. Every reader (the attribute,
    ``repr``, ``dataclasses.asdict``, ``replace``, pickling) sees the report.
    """

    @overload
    def __get__(self, obj: None, owner: type) -> None: ...
    @overload
    def __get__(self, obj: SolveResult, owner: type) -> TaskDirections | None: ...

    def __get__(self, obj: SolveResult | None, owner: type) -> TaskDirections | None:
        if obj is None:
            return None  # the field's default
        value = obj.__dict__["directions"]
        if type(value) is DirectionsLater:
            value = obj.__dict__["directions"] = value()
        return value  # type: ignore[no-any-return]

    def __set__(self, obj: SolveResult, value: TaskDirections | DirectionsLater | None) -> None:
        obj.__dict__["directions"] = value  # only the dataclass's __init__ gets here: the class is frozen


@dataclass(frozen=True, eq=False)
class SolveResult:
    """The outcome of one inverse-kinematics solve.

    Attributes:
        q: Joint values (n,) [rad] or [m], read-only, always within the joint limits:
            the solution, or the closest configuration found when ``success`` is False.
        success: Whether both errors are within the tolerances at ``q``.
        position_error: Norm of the task's position rows of p_d - p(q) [m] (0 if none).
        orientation_error: Norm of the task's rows of log(R_d R(q)^T), or the angle
            between the tool axis and its target for an axis task [rad] (0 if none).
        iterations: Steps taken, over all attempts (0 when q0 already solves it).
        restarts: Random restarts used (0 when the first attempt succeeded).
        time: Wall-clock time of the call [s].
        reason: ``"converged"``, or why not: ``"unreachable"`` (every attempt stalled at
            a non-zero error: out of reach, or a local minimum every restart found),
            ``"joint_limits"`` (the tolerances were met only outside the limits, or the
            best attempt stalled against one), ``"iteration_budget"`` (``max_iterations``
            spent, or every attempt hit its step cap while still improving) or
            ``"time_budget"``, or ``"max_jump"`` (no solution found within ``max_jump`` of q0:
            the closest configuration found lies on the bound).
        method: The method used.
        task: The task solved.
        directions: For a result that did not converge (and a task of rows), which task
            directions the joints can and cannot move at q and the error left along each
            (:class:`kinverse.solve.directions.TaskDirections`): a 5-joint arm on a full pose
            shows rank 5 and one unreachable direction. None for a success. Worked out when
            first read (the solve returns without the SVD it takes), then kept.
    """

    q: FloatArray
    success: bool
    position_error: float
    orientation_error: float
    iterations: int
    restarts: int
    time: float
    reason: str
    method: str
    task: Task
    directions: TaskDirections | None = _Directions()  # type: ignore[assignment]

    def __getstate__(self) -> dict[str, Any]:
        """The fields, with the directions worked out: a pickle holds the report, not the robot."""
        self.directions  # noqa: B018 (the read works the report out)
        return self.__dict__


_new = object.__new__


def quick_result(q: FloatArray, success: bool, position_error: float, orientation_error: float, time: float,
                 reason: str, method: str, task: Task, iterations: int = 0, restarts: int = 0,
                 directions: TaskDirections | DirectionsLater | None = None) -> SolveResult:
    """A :class:`SolveResult` built without the frozen dataclass's ``__init__`` (one
    ``object.__setattr__`` per field, about 1 us: as much as a whole closed-form solve). The
    same object as ``SolveResult(...)`` gives."""
    result = _new(SolveResult)
    fields = result.__dict__
    fields["q"] = q
    fields["success"] = success
    fields["position_error"] = position_error
    fields["orientation_error"] = orientation_error
    fields["iterations"] = iterations
    fields["restarts"] = restarts
    fields["time"] = time
    fields["reason"] = reason
    fields["method"] = method
    fields["task"] = task
    fields["directions"] = directions
    return result


class BatchRows:
    """What every batch result has, one row per target (:class:`BatchResult`, and
    :class:`~kinverse.solve.multi_results.FramesBatchResult` for several frames): its length,
    reasons by name and success rate, read from its ``success`` (N,) and ``reason`` (N,) fields."""

    success: NDArray[np.bool_]
    reason: NDArray[np.int8]

    def __len__(self) -> int:
        return int(self.success.shape[0])

    @property
    def reason_names(self) -> tuple[str, ...]:
        """The reason of each row as a name from :data:`REASONS`."""
        return tuple(REASONS[c] for c in self.reason)

    @property
    def success_rate(self) -> float:
        """Fraction of rows solved, in [0, 1] (1.0 for an empty batch)."""
        return float(self.success.mean()) if len(self) else 1.0


@dataclass(frozen=True, eq=False)
class BatchResult(BatchRows):
    """Outcomes of :func:`solve_batch`, one row per target; arrays are read-only.

    Attributes:
        q: Joint values (N, n), within the limits (see :class:`SolveResult`).
        success: (N,) bool.
        position_error: (N,) [m].
        orientation_error: (N,) [rad].
        iterations: (N,) int.
        restarts: (N,) int.
        reason: (N,) int8 codes into :data:`REASONS`.
        time: (N,) time per target inside the solver [s].
        seeds: (N,) uint64 seed of each target: ``solve(robot, targets[i], seed=seeds[i])``
            reproduces row i.
        elapsed: Wall-clock time of the whole call [s].
        method: The method used.
        task: The task solved.
        robot: The robot solved for (None when not recorded).
        failed_targets: The targets of the rows that did not converge, in row order, as
            given ((F, 4, 4) poses or (F, 3) positions), kept so that a failed row's
            :attr:`SolveResult.directions` can be worked out when it is looked at.
    """

    q: FloatArray
    success: NDArray[np.bool_]
    position_error: FloatArray
    orientation_error: FloatArray
    iterations: NDArray[np.int64]
    restarts: NDArray[np.int64]
    reason: NDArray[np.int8]
    time: FloatArray
    seeds: NDArray[np.uint64]
    elapsed: float
    method: str
    task: Task
    robot: Robot | None = field(default=None, repr=False)
    failed_targets: FloatArray | None = field(default=None, repr=False)

    @cached_property
    def _failed_rows(self) -> NDArray[np.intp]:
        return np.flatnonzero(~self.success)

    def __getitem__(self, i: int) -> SolveResult:
        """Row i as a :class:`SolveResult` (its ``time`` is the solver time of that row).

        A failed row carries its :attr:`SolveResult.directions`, as :func:`kinverse.solve`
        gives them, when the batch recorded its robot and failed targets.
        """
        i = range(len(self))[i]  # negative indices count from the end; IndexError past it
        q = self.q[i].copy()
        q.setflags(write=False)
        success = bool(self.success[i])
        directions = None
        if not success and self.robot is not None and self.failed_targets is not None \
                and self.task.axis is None:
            k = int(np.searchsorted(self._failed_rows, i))  # row i's place among the failed rows
            directions = DirectionsLater(self.robot, q, self.failed_targets[k], self.task)
        return SolveResult(q, success, float(self.position_error[i]),
                           float(self.orientation_error[i]), int(self.iterations[i]),
                           int(self.restarts[i]), float(self.time[i]), REASONS[self.reason[i]],
                           self.method, self.task, directions)  # type: ignore[arg-type]

