"""The results of the multi-frame solve (:func:`kinverse.solve.multi.solve_frames` and its batch)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from kinverse.clik.tasks import Task
from kinverse.solve.results import BatchRows

__all__ = ["FramesBatchResult", "FramesResult"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class FramesResult:
    """The outcome of one multi-frame solve; arrays are read-only.

    Attributes:
        q: Coordinates (n,) of the whole model, within the limits: the solution, or the best
            configuration found when ``success`` is False.
        success: Whether every frame meets both tolerances at q.
        frames: The target frames, in the order of the target dict.
        position_errors: (k,) per frame, norm of the task's position rows of p_d - p [m].
        orientation_errors: (k,) per frame, norm of the task's rows of log(R_d R^T) or the
            axis angle [rad] (0 for a position task).
        frame_success: (k,) whether each frame meets both tolerances at q.
        iterations: LM steps over all attempts.
        restarts: Random restarts used.
        time: Wall-clock time of the call [s].
        reason: ``"converged"``, ``"unreachable"`` (every attempt stalled: a frame out of
            reach, or targets no configuration meets together), ``"iteration_budget"`` or
            ``"time_budget"``.
        tasks: Each frame's task.
        free: Names of the coordinates the solve moved.
    """

    q: FloatArray
    success: bool
    frames: tuple[str, ...]
    position_errors: FloatArray
    orientation_errors: FloatArray
    frame_success: NDArray[np.bool_]
    iterations: int
    restarts: int
    time: float
    reason: str
    tasks: tuple[Task, ...]
    free: tuple[str, ...]

    @property
    def position_error(self) -> float:
        """The largest frame position error [m]."""
        return float(self.position_errors.max())

    @property
    def orientation_error(self) -> float:
        """The largest frame orientation error [rad]."""
        return float(self.orientation_errors.max())


@dataclass(frozen=True, eq=False)
class FramesBatchResult(BatchRows):
    """Outcomes of :func:`solve_frames_batch`, one row per target set; arrays are read-only.

    ``len``, ``reason_names`` and ``success_rate`` as for every batch (:class:`~kinverse.solve.results.BatchRows`).

    Attributes:
        q: (N, n).  success: (N,).  position_errors, orientation_errors: (N, k) [m], [rad].
        iterations, restarts: (N,).  reason: (N,) int8 codes into :data:`kinverse.solve.REASONS`.
        time: (N,) per row inside the solver [s].  seeds: (N,) the seed of each row.
        elapsed: Wall-clock time of the call [s].  frames, tasks, free: as in :class:`FramesResult`.
    """

    q: FloatArray
    success: NDArray[np.bool_]
    position_errors: FloatArray
    orientation_errors: FloatArray
    iterations: NDArray[np.int64]
    restarts: NDArray[np.int64]
    reason: NDArray[np.int8]
    time: FloatArray
    seeds: NDArray[np.uint64]
    elapsed: float
    frames: tuple[str, ...]
    tasks: tuple[Task, ...]
    free: tuple[str, ...]
