"""What the multi-frame solve checks and hands its compiled kernel (private to :mod:`kinverse.solve.multi`).

:func:`prepare` checks a target dict, the joint subset, q0 and the settings once, and returns a
:class:`Problem`; :meth:`Problem.run` solves a block of rows of target sets with the kernel of
:mod:`kinverse.solve._multi_lm`, and :meth:`Problem.result` words one row as a
:class:`~kinverse.solve.multi_results.FramesResult`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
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
from kinverse.solve._steps import first_bad_pose
from kinverse.solve.multi_results import FramesResult
from kinverse.solve.results import REASONS
from kinverse.solve.settings import DAMPING_BIAS, DAMPING_SCALE, SolverSettings, settings_for

__all__ = ["Problem", "batch_targets", "prepare"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Problem:
    """A checked multi-frame solve: targets and tasks, joints, start, settings and the kernel's arrays.

    Attributes:
        model: The model.
        goal: The checked targets (the first row's for a batch) and tasks.
        subset: The coordinates that move.
        q_start: Start configuration (1, n), locked values written in.
        params: The kernel's parameters (``P_*`` of :mod:`kinverse.solve._multi_lm`).
        frames: The compiled subtree's frames (the targets and their ancestors).
        links: The compiled subtree's links.
        index: The target frames in the subtree (k,).
        limits: (2, n) lower and upper limits.
        prismatic: (n,) whether each coordinate is prismatic.
        moves: (k, n) whether coordinate j moves target frame t.
    """

    model: Any
    goal: FrameTargets
    subset: JointSubset
    q_start: FloatArray
    params: FloatArray
    frames: FloatArray
    links: FloatArray
    index: NDArray[np.intp]
    limits: FloatArray
    prismatic: NDArray[np.bool_]
    moves: NDArray[np.bool_]

    def run(self, targets: FloatArray, seeds: NDArray[np.uint64], q_out: FloatArray, errors: FloatArray,
            stats: FloatArray) -> None:
        """Solve target sets (r, k, 4, 4) with their seeds (r,) into q_out (r, n), errors (r, k, 2), stats (r, S)."""
        K.solve_chunk(self.frames, self.links, self.index, targets, self.goal.kernel_tasks, self.q_start, seeds,
                      self.limits, self.subset.free, self.moves, self.prismatic, self.params, q_out, errors, stats)

    def result(self, q: FloatArray, errors: FloatArray, stats: FloatArray, elapsed: float) -> FramesResult:
        """One row's :class:`~kinverse.solve.multi_results.FramesResult` (q (n,), errors (k, 2), stats (S,))."""
        pos = np.ascontiguousarray(errors[:, 0])
        ori = np.ascontiguousarray(errors[:, 1])
        met = (pos <= self.params[K.P_TOL_POSITION]) & (ori <= self.params[K.P_TOL_ORIENTATION])
        for a in (q, pos, ori, met):
            a.setflags(write=False)
        reason = int(stats[K.S_REASON])
        return FramesResult(q, reason == K.CONVERGED, self.goal.frames, pos, ori, met, int(stats[K.S_ITERATIONS]),
                            int(stats[K.S_RESTARTS]), elapsed, REASONS[reason], self.goal.tasks,
                            self.subset.names(self.model))


def prepare(model: Any, targets: Mapping[str, ArrayLike], q0: ArrayLike | None, tasks: Mapping[str, Task] | None,
            free: Sequence[str] | None, locked: Mapping[str, float] | Sequence[str] | None,
            settings: tuple[float, float, int, int, int, float | None], method: str, joint_limits: str,
            max_jump: object, poses_checked: bool) -> Problem:
    """Check everything a multi-frame solve takes (see :func:`kinverse.solve.multi.solve_frames`).

    ``settings`` is (position_tolerance, orientation_tolerance, max_iterations, max_restarts,
    attempt_iterations, time_budget). Unless ``poses_checked`` (a batch checks its rows itself),
    the poses are tested to be rigid here by the compiled test (faster than one by one).
    """
    check_model(model)
    _check_method(method, joint_limits, max_jump)
    goal = frame_targets(model, targets, tasks, check_rigid=False)
    if not poses_checked:
        bad = first_bad_pose(goal.poses, ROTATION_TOLERANCE)
        if bad >= 0:
            word_bad_pose(targets, goal.frames[bad])
    subset = joint_subset(model, goal.index, free, locked)
    q_start = _start(model, q0, subset)[np.newaxis]
    params = _settings(*settings)
    limits, prismatic = _kernel_inputs(model)
    frames, links, index = _subtree(model, tuple(int(k) for k in goal.index))
    return Problem(model, goal, subset, q_start, params, frames, links, index, limits, prismatic,
                   moving_coordinates(model, goal.index))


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


def batch_targets(model: Any, targets: Any) -> tuple[dict[str, FloatArray], FloatArray]:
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
