"""Many targets: :func:`solve_batch`, compiled chunks on a pool of threads (see :mod:`kinverse.solve`)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import ROTATION_TOLERANCE, as_pose, real_array
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.solve import _lm
from kinverse.solve._checks import (
    beyond_jump,
    check_max_jump,
    check_method,
    check_q0,
    task_for,
)
from kinverse.solve._clik import solve_clik
from kinverse.solve._pool import batch_seeds, pool_shape
from kinverse.solve._restarts import MAX_JUMP, TIME_BUDGET
from kinverse.solve.analytic._solve import solve_rows
from kinverse.solve.multi import solve_frames_batch
from kinverse.solve.results import REASONS, BatchResult
from kinverse.solve.settings import JointLimitMode, Method, settings_for
from kinverse.solve.settings import attempt_iterations as default_attempt_iterations

__all__ = ["solve_batch"]

FloatArray = NDArray[np.float64]


def solve_batch(
    robot: Robot,
    targets: ArrayLike,
    q0: ArrayLike | None = None,
    *,
    task: Task | None = None,
    method: Method = "lm",
    seeds: ArrayLike | None = None,
    seed: int = 0,
    workers: int | None = None,
    chunk_size: int | None = None,
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 5000,
    max_restarts: int = 500,
    attempt_iterations: int | None = None,
    time_budget: float | None = None,
    joint_limits: JointLimitMode = "reject",
    max_jump: ArrayLike | None = None,
) -> BatchResult:
    """Solve many targets: row i is what :func:`solve` gives for ``targets[i]`` with ``seeds[i]``.

    The throughput path: chunks of targets are solved by one compiled kernel that
    releases the GIL, on a pool of threads; memory beyond the results is a few arrays
    of size n^2 per thread, so a million targets fit. Results do not depend on
    ``workers`` or ``chunk_size``. Methods other than ``"lm"`` run :func:`solve` per
    target on the same pool.

    Args:
        robot: The robot.
        targets: Tool poses (N, 4, 4) or tool positions (N, 3) [m]; with a
            :class:`~kinverse.Model` as ``robot``, a dict ``{frame: (N, 4, 4) or (N, 3)}``
            (:func:`kinverse.solve.multi.solve_frames_batch`).
        q0: Start configurations (N, n), or one (n,) for all; ``robot.home`` when None.
        task: As in :func:`solve`.
        method: One of :data:`METHODS`.
        seeds: Per-target seeds (N,) of non-negative integers; ``seed + i`` when None.
        seed: Base seed when ``seeds`` is None.
        workers: Threads; ``os.cpu_count()`` when None.
        chunk_size: Targets per task of the pool; when None about a quarter of
            N / workers, at most 1024.
        position_tolerance: As in :func:`solve`, per target [m].
        orientation_tolerance: As in :func:`solve`, per target [rad].
        max_iterations: As in :func:`solve`, per target.
        max_restarts: As in :func:`solve`, per target.
        attempt_iterations: As in :func:`solve`, per target.
        time_budget: As in :func:`solve`, applied to each target [s].
        joint_limits: As in :func:`solve`.
        max_jump: As in :func:`solve`, a scalar or (n,) bound on |q - q0| around each
            row's q0 (reason code ``REASONS.index("max_jump")`` where none was found).

    Returns:
        A :class:`BatchResult`.

    Raises:
        InputError: for a target (named by index) that is not a rigid transform or a finite
            position, or bad q0 rows.
        SolverError: as :func:`solve`, and for bad seeds, workers or chunk size.
    """
    if isinstance(targets, Mapping):  # {frame: (N, 4, 4) or (N, 3)} on a whole Model: kinverse.solve.multi
        return solve_frames_batch(robot, targets, q0, tasks=task, seeds=seeds, seed=seed, workers=workers,  # type: ignore
                                  method=method, joint_limits=joint_limits,
                                  chunk_size=chunk_size, position_tolerance=position_tolerance,
                                  orientation_tolerance=orientation_tolerance, max_iterations=max_iterations,
                                  max_restarts=max_restarts, time_budget=time_budget,
                                  attempt_iterations=30 if attempt_iterations is None else attempt_iterations,
                                  max_jump=max_jump)
    start = time.perf_counter()
    check_robot(robot, "{frame name: poses (N, 4, 4) or positions (N, 3)}")
    check_method(method)
    arr = real_array(targets, "targets (an (N, 4, 4) or (N, 3) array)", finite=False)
    if arr.ndim == 3 and arr.shape[1:] == (4, 4):
        is_pose = True
        arr = np.ascontiguousarray(arr)
        bad = _lm.first_bad_pose(arr, ROTATION_TOLERANCE)
        if bad >= 0:
            as_pose(arr[bad], f"targets[{bad}]")
            raise InputError(f"targets[{bad}] is not a rigid transform")
    elif arr.ndim == 2 and arr.shape[1] == 3:
        is_pose = False
        arr = np.ascontiguousarray(arr)
        finite = np.isfinite(arr).all(axis=1)
        if not finite.all():
            raise InputError(f"targets[{int(np.argmin(finite))}] contains NaN or infinite values")
    else:
        raise InputError(f"targets must be an (N, 4, 4) pose or (N, 3) position array, got shape {arr.shape}")
    task = task_for(task, is_pose)
    N = arr.shape[0]
    n = robot.dof
    Q0 = _batch_q0(robot, q0, N)
    if attempt_iterations is None:
        attempt_iterations = default_attempt_iterations(method)
    settings = settings_for(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                            attempt_iterations, time_budget, joint_limits)
    seed_array = batch_seeds(seeds, seed, N)
    workers, chunk_size = pool_shape(workers, chunk_size, N)
    jump = None if max_jump is None else check_max_jump(robot, max_jump)

    q_out = np.empty((N, n))
    stats = np.empty((N, _lm.N_STATS))
    limits = robot.compiled.limits
    task_array = task._kernel_array

    def run(lo: int) -> None:
        hi = min(N, lo + chunk_size)
        block = arr[lo:hi]
        if not block.flags.writeable:
            block = block.copy()  # numba dispatches read-only arrays far more slowly
        if not is_pose:
            poses = np.zeros((hi - lo, 4, 4))
            poses[:, 0, 0] = poses[:, 1, 1] = poses[:, 2, 2] = poses[:, 3, 3] = 1.0
            poses[:, :3, 3] = block
            block = poses
        starts = Q0 if Q0.shape[0] == 1 else Q0[lo:hi]
        if method == "lm" and jump is not None:
            bad = _lm.solve_chunk_within(robot.packed, block, starts, seed_array[lo:hi], limits, jump,
                                         task_array, settings.params, q_out[lo:hi], stats[lo:hi])
        elif method == "lm":
            bad = _lm.solve_chunk(robot.packed, block, starts, seed_array[lo:hi], limits,
                                  task_array, settings.params, q_out[lo:hi], stats[lo:hi])
        if method == "lm":
            if bad >= 0:  # checked above already; never leave unsolved rows in the result
                raise InputError(f"targets[{lo + bad}] or its q0 was rejected by the solver")
            return
        if method == "analytic":
            solve_rows(robot, block, starts, task, settings, q_out[lo:hi], stats[lo:hi], jump)
            return
        for k in range(hi - lo):
            # The inputs are checked: straight to the CLIK solver, as solve() does after its checks.
            q_start = np.array(starts[k if starts.shape[0] > 1 else 0])
            r = solve_clik(robot, np.array(block[k]), q_start, task, method, settings, seed_array[lo + k],
                           time.perf_counter())
            reason = r.reason
            if jump is not None and r.success and beyond_jump(r.q, q_start, jump):
                reason = "max_jump"
            q_out[lo + k] = r.q
            stats[lo + k] = (r.position_error, r.orientation_error, r.iterations, r.restarts,
                             REASONS.index(reason), r.time)

    starts_at = range(0, N, chunk_size)
    if workers == 1 or N <= chunk_size:
        for lo in starts_at:
            run(lo)
    else:
        with ThreadPoolExecutor(max_workers=int(workers)) as pool:
            for f in [pool.submit(run, lo) for lo in starts_at]:
                f.result()

    reason = stats[:, _lm.S_REASON].astype(np.int8)
    if jump is not None and method == "lm":
        failed = (reason != _lm.CONVERGED) & (reason != TIME_BUDGET)
        if failed.any():
            on_face = ((q_out <= Q0 - jump + 1e-9) & (Q0 - jump > robot.lower)
                       | (q_out >= Q0 + jump - 1e-9) & (Q0 + jump < robot.upper)).any(axis=1)
            reason[failed & on_face] = MAX_JUMP
    fields = {
        "q": q_out,
        "success": reason == _lm.CONVERGED,
        "position_error": np.ascontiguousarray(stats[:, _lm.S_POSITION_ERROR]),
        "orientation_error": np.ascontiguousarray(stats[:, _lm.S_ORIENTATION_ERROR]),
        "iterations": stats[:, _lm.S_ITERATIONS].astype(np.int64),
        "restarts": stats[:, _lm.S_RESTARTS].astype(np.int64),
        "reason": reason,
        "time": np.ascontiguousarray(stats[:, _lm.S_TIME]),
        "seeds": seed_array,
    }
    failed_targets = arr[~fields["success"]].copy()  # a copy: the caller may change its array
    for a in (*fields.values(), failed_targets):
        a.setflags(write=False)
    return BatchResult(**fields, elapsed=time.perf_counter() - start, method=method, task=task, robot=robot,
                       failed_targets=failed_targets)


def _batch_q0(robot: Robot, q0: ArrayLike | None, N: int) -> FloatArray:
    if q0 is None:
        return np.array(robot.home, dtype=float)[np.newaxis]
    arr = np.array(robot.check_q(q0, "q0"), order="C")
    if arr.shape == (robot.dof,):
        return check_q0(robot, arr)[np.newaxis]
    if arr.shape != (N, robot.dof):
        raise InputError(f"q0 must have shape ({robot.dof},) or ({N}, {robot.dof}), got {arr.shape}")
    outside = (arr < robot.lower) | (arr > robot.upper)
    if outside.any():
        row = int(np.flatnonzero(outside.any(axis=1))[0])
        check_q0(robot, arr[row], f"q0[{row}]")
    return np.ascontiguousarray(arr)
