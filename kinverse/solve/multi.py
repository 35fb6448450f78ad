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

Units: positions [m], angles [rad], time [s].
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import ROTATION_TOLERANCE, as_poses, real_array
from kinverse.clik.multi import (
    FrameTargets,
    JointSubset,
    check_model,
    frame_targets,
    joint_subset,
    moving_coordinates,
    word_bad_pose,
)
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.solve import _multi_lm as K
from kinverse.solve._checks import check_seed
from kinverse.solve._pool import batch_seeds, pool_shape
from kinverse.solve._steps import first_bad_pose
from kinverse.solve.results import REASONS
from kinverse.solve.settings import DAMPING_BIAS, DAMPING_SCALE, SolverSettings, settings_for

__all__ = ["FramesBatchResult", "FramesResult", "solve_frames", "solve_frames_batch"]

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
class FramesBatchResult:
    """Outcomes of :func:`solve_frames_batch`, one row per target set; arrays are read-only.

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

    def __len__(self) -> int:
        return int(self.success.shape[0])

    @property
    def success_rate(self) -> float:
        """Fraction of rows solved, in [0, 1] (1.0 for an empty batch)."""
        return float(self.success.mean()) if len(self) else 1.0


def _settings(position_tolerance: float, orientation_tolerance: float, max_iterations: int, max_restarts: int,
              attempt_iterations: int, time_budget: float | None) -> FloatArray:
    """The kernel's parameter vector (``P_*``), checked as the single-frame solver checks its settings."""
    return _params(settings_for(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                                attempt_iterations, time_budget, "reject"))


@lru_cache(maxsize=64)
def _params(s: SolverSettings) -> FloatArray:
    params = np.empty(K.N_PARAMS)
    params[K.P_TOL_POSITION] = s.position_tolerance
    params[K.P_TOL_ORIENTATION] = s.orientation_tolerance
    params[K.P_MAX_ITERATIONS] = s.max_iterations
    params[K.P_MAX_RESTARTS] = s.max_restarts
    params[K.P_ATTEMPT_ITERATIONS] = s.attempt_iterations
    params[K.P_TIME_BUDGET] = np.inf if s.time_budget is None else float(s.time_budget)
    params[K.P_DAMPING_BIAS] = DAMPING_BIAS
    params[K.P_DAMPING_SCALE] = DAMPING_SCALE
    return params


def _check_method(method: str, joint_limits: str, max_jump: object) -> None:
    if method != "lm" or joint_limits != "reject":
        raise SolverError(f"several frames are solved with method 'lm' and joint_limits 'reject', got "
                          f"{method!r} and {joint_limits!r}")
    if max_jump is not None:
        raise SolverError("max_jump is not supported for several frames; lock joints (locked=...) or "
                          "solve each frame's chain")


def _start(model: Any, q0: ArrayLike | None, subset: JointSubset, name: str = "q0") -> FloatArray:
    """q0 (n,) checked to lie within the limits, with the locked values written in."""
    if q0 is None:
        q = np.array(model.home, dtype=float)
    else:
        q = np.array(model.check_q(q0, name), dtype=float)
        if q.shape != (model.dof,):
            raise InputError(f"{name} must have shape ({model.dof},), got {q.shape}")
        outside = np.flatnonzero((q < model.lower) | (q > model.upper))
        if outside.size:
            j = int(outside[0])
            raise InputError(f"{name}[{j}] ({model.joint_names[j]!r}) = {q[j]} is outside its limits "
                             f"[{model.lower[j]}, {model.upper[j]}]")
    return subset.apply(model, q)


@lru_cache(maxsize=64)
def _subtree(model: Any, index: tuple[int, ...]) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
    """The target frames and their ancestors only, as compiled tree arrays ``(frames, links, index)``.

    The solve needs no other frame: on a Baxter that is 26 of 57 frames per forward pass.
    Parents come before children as in the model; coordinates keep their numbers.
    """
    keep: set[int] = set()
    for k in index:
        a = k
        while a >= 0 and a not in keep:
            keep.add(a)
            a = int(model.links[a, 0])
    order = sorted(keep)
    new = {old: i for i, old in enumerate(order)}
    frames = np.ascontiguousarray(model.frame_data[order])
    links = np.array(model.links[order])
    links[:, 0] = [new[int(p)] if p >= 0 else -1 for p in links[:, 0]]
    return frames, np.ascontiguousarray(links), np.array([new[k] for k in index], dtype=np.intp)


@lru_cache(maxsize=64)
def _kernel_inputs(model: Any) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The limits (2, n) and which coordinates are prismatic (n,); cached by model (immutable)."""
    limits = np.ascontiguousarray(np.vstack([model.lower, model.upper]))
    prismatic = np.zeros(model.dof, dtype=bool)
    moving = model.frame_data[:, 3, 3] != 0.0
    coords = model.links[moving, 1].astype(np.intp)
    prismatic[coords[model.frame_data[moving, 3, 3] == 2.0]] = True
    return limits, prismatic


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
    check_model(model)
    _check_method(method, joint_limits, max_jump)
    goal = frame_targets(model, targets, tasks, check_rigid=False)
    bad = first_bad_pose(goal.poses, ROTATION_TOLERANCE)
    if bad >= 0:
        word_bad_pose(targets, goal.frames[bad])
    subset = joint_subset(model, goal.index, free, locked)
    q_start = _start(model, q0, subset)
    params = _settings(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                       attempt_iterations, time_budget)
    key = check_seed(seed)
    limits, prismatic = _kernel_inputs(model)
    moves = moving_coordinates(model, goal.index)
    q_out = np.empty((1, model.dof))
    errors = np.empty((1, len(goal), 2))
    stats = np.empty((1, K.N_STATS))
    frames, links, index = _subtree(model, tuple(int(k) for k in goal.index))
    K.solve_chunk(frames, links, index, np.array(goal.poses)[np.newaxis], goal.kernel_tasks,
                  q_start[np.newaxis], np.full(1, key, dtype=np.uint64), limits, subset.free, moves, prismatic, params,
                  q_out, errors, stats)
    return _result(goal, subset, model, q_out[0], errors[0], stats[0], params, time.perf_counter() - start)


def _result(goal: FrameTargets, subset: JointSubset, model: Any, q: FloatArray, errors: FloatArray,
            stats: FloatArray, params: FloatArray, elapsed: float) -> FramesResult:
    pos = np.ascontiguousarray(errors[:, 0])
    ori = np.ascontiguousarray(errors[:, 1])
    met = (pos <= params[K.P_TOL_POSITION]) & (ori <= params[K.P_TOL_ORIENTATION])
    for a in (q, pos, ori, met):
        a.setflags(write=False)
    reason = int(stats[K.S_REASON])
    return FramesResult(q, reason == K.CONVERGED, goal.frames, pos, ori, met, int(stats[K.S_ITERATIONS]),
                        int(stats[K.S_RESTARTS]), elapsed, REASONS[reason], goal.tasks, subset.names(model))


def _batch_targets(model: Any, targets: Any) -> tuple[dict[str, FloatArray], FloatArray]:
    """The target sets (N, k, 4, 4), checked: each value (N, 4, 4) or (N, 3), the same N for every frame."""
    if not isinstance(targets, Mapping) or not targets:
        # frame_targets words the error for a non-mapping or an empty one
        frame_targets(model, targets, name="targets")
    arrays = {}
    first = {}
    for frame, value in targets.items():
        what = f"targets[{frame!r}]"
        arr = real_array(value, what, finite=False)
        if arr.ndim == 3 and arr.shape[1:] == (4, 4):
            arrays[frame] = as_poses(arr, what)
        elif arr.ndim == 2 and arr.shape[1] == 3:
            if not np.all(np.isfinite(arr)):
                raise InputError(f"{what} contains NaN or infinite values")
            poses = np.zeros((arr.shape[0], 4, 4))
            poses[:] = np.eye(4)
            poses[:, :3, 3] = arr
            arrays[frame] = poses
        else:
            raise InputError(f"{what} must be poses (N, 4, 4) or positions (N, 3) [m], got shape {arr.shape}")
        first[frame] = arr[0] if arr.shape[0] else arr
    counts = {frame: a.shape[0] for frame, a in arrays.items()}
    if len(set(counts.values())) != 1:
        raise InputError(f"every frame needs the same number N of targets, got {counts}")
    if next(iter(counts.values())) == 0:
        raise InputError("targets hold no rows (N = 0)")
    return first, np.ascontiguousarray(np.stack([arrays[f] for f in targets], axis=1))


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
    _check_method(method, joint_limits, max_jump)
    first, stacked = _batch_targets(model, targets)
    goal = frame_targets(model, first, tasks)
    subset = joint_subset(model, goal.index, free, locked)
    q_start = _start(model, q0, subset)[np.newaxis]
    params = _settings(position_tolerance, orientation_tolerance, max_iterations, max_restarts,
                       attempt_iterations, time_budget)
    N = stacked.shape[0]
    seed_array = batch_seeds(seeds, seed, N)
    workers, chunk_size = pool_shape(workers, chunk_size, N)
    limits, prismatic = _kernel_inputs(model)
    moves = moving_coordinates(model, goal.index)
    frames, links, index = _subtree(model, tuple(int(k) for k in goal.index))
    q_out = np.empty((N, model.dof))
    errors = np.empty((N, len(goal), 2))
    stats = np.empty((N, K.N_STATS))

    def run(lo: int) -> None:
        hi = min(N, lo + chunk_size)
        K.solve_chunk(frames, links, index, stacked[lo:hi], goal.kernel_tasks, q_start,
                      seed_array[lo:hi], limits, subset.free, moves, prismatic, params, q_out[lo:hi], errors[lo:hi],
                      stats[lo:hi])

    if workers == 1 or N <= chunk_size:
        for lo in range(0, N, chunk_size):
            run(lo)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for f in [pool.submit(run, lo) for lo in range(0, N, chunk_size)]:
                f.result()
    reason = stats[:, K.S_REASON].astype(np.int8)
    fields = {"q": q_out, "success": reason == K.CONVERGED,
              "position_errors": np.ascontiguousarray(errors[:, :, 0]),
              "orientation_errors": np.ascontiguousarray(errors[:, :, 1]),
              "iterations": stats[:, K.S_ITERATIONS].astype(np.int64),
              "restarts": stats[:, K.S_RESTARTS].astype(np.int64), "reason": reason,
              "time": np.ascontiguousarray(stats[:, K.S_TIME]), "seeds": seed_array}
    for a in fields.values():
        a.setflags(write=False)
    return FramesBatchResult(**fields, elapsed=time.perf_counter() - start, frames=goal.frames,
                             tasks=goal.tasks, free=subset.names(model))
