"""Several frames at once: :func:`solve_frames` and :func:`solve_frames_batch` on a whole-robot model.

``kinverse.solve(model, {"left_gripper": T1, "right_gripper": T2})`` lands here: one
configuration q of the whole tree that puts every named frame at its target, within the joint
limits. The task is the stacked weighted task of :mod:`kinverse.clik.multi` (a pose or a
position per frame, rows and weights per frame), solved by Levenberg-Marquardt with
error-dependent damping on the free coordinates only, with random restarts (the compiled
kernel of :mod:`kinverse.solve._multi_lm`). A solve succeeds when every frame meets both
tolerances; the result reports each frame's errors.

Only coordinates that move a target frame take part (a Baxter's head pan never moves for its
grippers), less the locked ones (``locked``), or only those in ``free``; the others keep their
values from q0. Determinism is as for :func:`kinverse.solve`: restarts are keyed on (seed,
attempt), so a seed gives the same bits in every run, and batch row i with seed s equals the
single solve of that row with seed s.

The checks and the kernel's inputs are in :mod:`kinverse.solve._multi_setup`, the result types in
:mod:`kinverse.solve.multi_results` (both re-exported here).

Units: positions [m], angles [rad], time [s].
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.clik.multi import check_model
from kinverse.clik.tasks import Task
from kinverse.solve import _multi_lm as K
from kinverse.solve._checks import check_seed
from kinverse.solve._multi_setup import Problem, batch_targets, prepare
from kinverse.solve._pool import batch_seeds, pool_shape
from kinverse.solve.multi_results import FramesBatchResult, FramesResult

__all__ = ["FramesBatchResult", "FramesResult", "solve_frames", "solve_frames_batch"]

FloatArray = NDArray[np.float64]


def solve_frames(
    model: Any,
    targets: Mapping[str, ArrayLike],
    q0: ArrayLike | None = None,
    *,
    tasks: Mapping[str, Task] | None = None,
    free: Sequence[str] | None = None,
    locked: Mapping[str, float] | Sequence[str] | None = None,
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 500,
    attempt_iterations: int = 30,
    time_budget: float | None = None,
    seed: int = 0,
    method: str = "lm",
    joint_limits: str = "reject",
    max_jump: object = None,
) -> FramesResult:
    """One configuration of the whole model that puts every frame of ``targets`` at its target.

    Args:
        model: A :class:`~kinverse.Model`.
        targets: ``{frame name: pose (4, 4) or position (3,) [m]}`` in the world frame.
        q0: Start configuration (n,) within the limits; ``model.home`` when None.
        tasks: Optional ``{frame: Task}``: rows and weights of some frames (the full pose for a
            pose target and the position for a position target otherwise).
        free: Names of the coordinates that may move (None: all that move a target frame).
        locked: Coordinates held fixed: names (at their q0 values) or ``{name: value}``.
        position_tolerance: Success threshold on each frame's position error [m].
        orientation_tolerance: Success threshold on each frame's orientation error [rad].
        max_iterations: Budget of steps over all attempts.
        max_restarts: Cap on random restarts after the first attempt.
        attempt_iterations: Steps per attempt before a restart.
        time_budget: Wall-clock budget [s], or None.
        seed: Seed of the restart configurations, an integer in [0, 2**64).
        method: ``"lm"``, the one method for several frames (an argument so that
            :func:`kinverse.solve` can pass its own through).
        joint_limits: ``"reject"``, the one limit mode here (see :mod:`kinverse.solve._multi_lm`).
        max_jump: None: a bound on |q - q0| is not supported for several frames (refused).

    Returns:
        A :class:`FramesResult`; not converging is ``success=False`` with a reason.

    Raises:
        InputError: for a model that is not a :class:`~kinverse.Model`, a bad target dict (empty,
            unknown frames listed with near matches, wrong shapes, non-rigid poses), bad joint
            names in ``free`` or ``locked``, or a bad q0.
        SolverError: for bad tasks, tolerances, budgets or seed.
    """
    start = time.perf_counter()
    problem = prepare(model, targets, q0, tasks, free, locked, (position_tolerance, orientation_tolerance,
                      max_iterations, max_restarts, attempt_iterations, time_budget), method, joint_limits, max_jump,
                      poses_checked=False)
    seeds = np.full(1, check_seed(seed), dtype=np.uint64)
    q_out, errors, stats = _solve_rows(problem, np.array(problem.goal.poses)[np.newaxis], seeds, 1, 1)
    return problem.result(q_out[0], errors[0], stats[0], time.perf_counter() - start)


def solve_frames_batch(
    model: Any,
    targets: Mapping[str, ArrayLike],
    q0: ArrayLike | None = None,
    *,
    tasks: Mapping[str, Task] | None = None,
    free: Sequence[str] | None = None,
    locked: Mapping[str, float] | Sequence[str] | None = None,
    seeds: ArrayLike | None = None,
    seed: int = 0,
    workers: int | None = None,
    chunk_size: int | None = None,
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 500,
    attempt_iterations: int = 30,
    time_budget: float | None = None,
    method: str = "lm",
    joint_limits: str = "reject",
    max_jump: object = None,
) -> FramesBatchResult:
    """Many target sets: row i is what :func:`solve_frames` gives for row i of every frame with ``seeds[i]``.

    Args:
        targets: ``{frame: poses (N, 4, 4) or positions (N, 3)}``, the same N for every frame.
        q0: One start configuration (n,) for every row, or None for ``model.home``.
        seeds: Per-row seeds (N,); ``seed + i`` when None.
        workers: As in :func:`kinverse.solve_batch`.
        chunk_size: As in :func:`kinverse.solve_batch`.
        model: As in :func:`solve_frames` (per row).
        tasks: As in :func:`solve_frames` (per row).
        free: As in :func:`solve_frames` (per row).
        locked: As in :func:`solve_frames` (per row).
        position_tolerance: As in :func:`solve_frames` (per row).
        orientation_tolerance: As in :func:`solve_frames` (per row).
        max_iterations: As in :func:`solve_frames` (per row).
        max_restarts: As in :func:`solve_frames` (per row).
        attempt_iterations: As in :func:`solve_frames` (per row).
        time_budget: As in :func:`solve_frames` (per row).
        method: As in :func:`solve_frames` (per row).
        joint_limits: As in :func:`solve_frames` (per row).
        max_jump: As in :func:`solve_frames` (per row).

    Returns:
        A :class:`FramesBatchResult`.

    Raises:
        InputError, SolverError: as :func:`solve_frames`, and for frames with different
            numbers of rows, bad seeds, workers or chunk size.
    """
    start = time.perf_counter()
    check_model(model)
    first, stacked = batch_targets(model, targets)
    problem = prepare(model, first, q0, tasks, free, locked, (position_tolerance, orientation_tolerance,
                      max_iterations, max_restarts, attempt_iterations, time_budget), method, joint_limits, max_jump,
                      poses_checked=True)
    N = stacked.shape[0]
    seed_array = batch_seeds(seeds, seed, N)
    workers, chunk_size = pool_shape(workers, chunk_size, N)
    q_out, errors, stats = _solve_rows(problem, stacked, seed_array, workers, chunk_size)
    reason = stats[:, K.S_REASON].astype(np.int8)
    fields = {"q": q_out, "success": reason == K.CONVERGED,
              "position_errors": np.ascontiguousarray(errors[:, :, 0]),
              "orientation_errors": np.ascontiguousarray(errors[:, :, 1]),
              "iterations": stats[:, K.S_ITERATIONS].astype(np.int64),
              "restarts": stats[:, K.S_RESTARTS].astype(np.int64), "reason": reason,
              "time": np.ascontiguousarray(stats[:, K.S_TIME]), "seeds": seed_array}
    for a in fields.values():
        a.setflags(write=False)
    return FramesBatchResult(**fields, elapsed=time.perf_counter() - start, frames=problem.goal.frames,
                             tasks=problem.goal.tasks, free=problem.subset.names(model))


def _solve_rows(problem: Problem, poses: FloatArray, seeds: NDArray[np.uint64], workers: int,
                chunk_size: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Solve every row of ``poses`` (N, k, 4, 4) with its seed, in chunks on ``workers`` threads.

    Returns:
        (q, errors, stats): coordinates (N, n), each frame's position and orientation errors
        (N, k, 2) [m, rad], and the kernel's stats rows (N, ``N_STATS``).
    """
    N = poses.shape[0]
    q_out = np.empty((N, problem.model.dof))
    errors = np.empty((N, len(problem.goal), 2))
    stats = np.empty((N, K.N_STATS))

    def run(lo: int) -> None:
        hi = min(N, lo + chunk_size)
        problem.run(poses[lo:hi], seeds[lo:hi], q_out[lo:hi], errors[lo:hi], stats[lo:hi])

    if workers == 1 or N <= chunk_size:
        for lo in range(0, N, chunk_size):
            run(lo)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for f in [pool.submit(run, lo) for lo in range(0, N, chunk_size)]:
                f.result()
    return q_out, errors, stats
