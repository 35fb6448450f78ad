"""Joint paths from Cartesian paths: :func:`solve_path` follows the samples step by step.

The paper's fourth advantage of CLIK: "given the initial configuration, uniqueness of the
solution is assured as the algorithm generates adjacent solutions step-by-step". Each
sample is solved by the compiled LM solver seeded with the previous sample's solution
and confined to |q_k - q_{k-1}| <= ``max_step`` on every joint (a box, so consecutive
samples never jump, whatever the restarts find), converged to the solver's tolerances
(the polish). Where no solution lies within the bound the path breaks, and the break
says where and why:

- ``"out_of_reach"``: no solution of the sample at all (the closest configuration is
  kept, and the path resumes when the samples come back into reach);
- ``"joint_limit"``: the branch being followed runs into a joint limit;
- ``"singularity"``: the branch passes a singularity (the smallest singular value of the
  task Jacobian before the break is below ``singular_threshold``), where the joints would
  have to move faster than the bound allows;
- ``"step"``: the sample needs a larger step than ``max_step`` without any of the above
  (the path is sampled too coarsely for the bound).

At a break the continuation is the sample's solution nearest the previous configuration
(:func:`kinverse.solutions` sorted by distance), on another branch; the path goes on
from it (``on_break="continue"``) or stops (``"stop"``). No branch change is ever silent:
every step larger than ``max_step`` is a break.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_poses, positive_scalar, real_array
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.exceptions import InputError, SolverError
from kinverse.kinematics import singular_values
from kinverse.model.checks import check_robot
from kinverse.model.robot import Robot
from kinverse.solve import _lm
from kinverse.solve._checks import check_max_jump, check_q0, task_for
from kinverse.solve._clik import errors as _errors
from kinverse.solve._follow import follow
from kinverse.solve.settings import SolverSettings, settings_for
from kinverse.solve.single import solve
from kinverse.solve.solution_set import solutions

__all__ = ["BREAK_REASONS", "PathBreak", "PathResult", "solve_path"]

FloatArray = NDArray[np.float64]
OnBreak = Literal["continue", "stop"]

#: Why a path breaks (see the module docstring).
BREAK_REASONS = ("out_of_reach", "joint_limit", "singularity", "step")

_DEFAULT_STEP = 0.2  # [rad] or [m] between samples


@dataclass(frozen=True, eq=False)
class PathBreak:
    """A sample where the joint path cannot go on continuously.

    Attributes:
        index: The sample.
        time: Its time [s] (the sample index when the path had no times).
        reason: One of :data:`BREAK_REASONS`.
        q_before: The configuration at the previous sample (n,) (q0 for sample 0).
        q_after: The continuation at this sample (n,): its solution nearest ``q_before``, on
            another branch; None when the sample is out of reach.
        jump: max_i |q_after_i - q_before_i| [rad] or [m] (inf when out of reach).
        sigma_min: Smallest singular value of the task Jacobian at ``q_before``.
        resume: When there is no continuation (``q_after`` None), the first later sample
            solved again (None if none); the samples in between keep the closest
            configuration within the step bound, unsolved.
    """

    index: int
    time: float
    reason: str
    q_before: FloatArray
    q_after: FloatArray | None
    jump: float
    sigma_min: float
    resume: int | None = None


@dataclass(frozen=True, eq=False)
class PathResult:
    """The joint path of :func:`solve_path`; arrays are read-only.

    Attributes:
        t: Sample times (N,) [s] (sample indices when the path had none).
        q: Joint path (N, n) [rad] or [m].
        success: (N,) whether each sample is solved within the tolerances.
        position_error: (N,) [m].
        orientation_error: (N,) [rad].
        breaks: The breaks, in order (empty for a continuous path).
        max_step: The step bound (n,) [rad] or [m] between consecutive samples.
        task: The task solved.
    """

    t: FloatArray
    q: FloatArray
    success: NDArray[np.bool_]
    position_error: FloatArray
    orientation_error: FloatArray
    breaks: tuple[PathBreak, ...]
    max_step: FloatArray
    task: Task

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def continuous(self) -> bool:
        """Every sample solved and no break: the path can be sent to the robot as it is."""
        return not self.breaks and bool(self.success.all())

    @property
    def steps(self) -> FloatArray:
        """max_i |q_k,i - q_k-1,i| (N - 1,) between consecutive samples [rad] or [m]."""
        return np.abs(np.diff(self.q, axis=0)).max(axis=1, initial=0.0)


def _samples(path: Trajectory | ArrayLike, t: ArrayLike | None) -> tuple[FloatArray, FloatArray, bool]:
    """(times (N,), poses (N, 4, 4), whether the path is poses) from a Trajectory or an array."""
    if isinstance(path, Trajectory):
        if t is not None:
            raise InputError("t is given by the trajectory; pass t only with an array of poses or positions")
        return np.array(path.t), np.array(path.poses), True
    arr = real_array(path, "path (a Trajectory, (N, 4, 4) poses or (N, 3) positions)", finite=False)
    if arr.ndim == 2 and arr.shape[1] == 3:
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise InputError(f"path sample {int(np.argmax(bad))} contains NaN or infinite values")
        poses = np.tile(np.eye(4), (arr.shape[0], 1, 1))
        poses[:, :3, 3] = arr
        is_pose = False
    elif arr.ndim == 3 and arr.shape[1:] == (4, 4):
        bad = ~np.isfinite(arr).all(axis=(1, 2))
        if bad.any():
            raise InputError(f"path sample {int(np.argmax(bad))} contains NaN or infinite values")
        for k in range(arr.shape[0]):
            if not _lm.is_rigid(np.ascontiguousarray(arr[k]), 1e-6):
                as_poses(arr[k], f"path sample {k}")
                raise InputError(f"path sample {k} is not a rigid transform")
        poses = np.ascontiguousarray(arr)
        is_pose = True
    else:
        raise InputError(f"path must be a Trajectory, (N, 4, 4) poses or (N, 3) positions, got shape {arr.shape}")
    if poses.shape[0] == 0:
        raise InputError("path has no samples")
    if t is None:
        times = np.arange(poses.shape[0], dtype=float)
    else:
        times = real_array(t, "t (sample times [s])")
        if times.shape != (poses.shape[0],):
            raise InputError(f"t must have shape ({poses.shape[0]},) to match the path, got {times.shape}")
        step = np.diff(times)
        if np.any(step <= 0):
            k = int(np.flatnonzero(step <= 0)[0])
            what = "duplicate" if step[k] == 0 else "decreasing"
            raise InputError(f"path times must strictly increase: {what} time t[{k + 1}] = {times[k + 1]} "
                             f"after t[{k}] = {times[k]}")
    return times, poses, is_pose


def solve_path(
    robot: Robot,
    path: Trajectory | ArrayLike,
    q0: ArrayLike,
    *,
    t: ArrayLike | None = None,
    task: Task | None = None,
    max_step: ArrayLike = _DEFAULT_STEP,
    on_break: OnBreak = "continue",
    singular_threshold: float = 0.02,
    position_tolerance: float = 1e-6,
    orientation_tolerance: float = 1e-5,
    max_iterations: int = 500,
    max_restarts: int = 3,
) -> PathResult:
    """A joint path q (N, n) through every sample of a Cartesian path, without jumps.

    Args:
        robot: The robot.
        path: A :class:`kinverse.trajectories.Trajectory`, or tool poses (N, 4, 4) or tool
            positions (N, 3) [m] in the world frame.
        q0: The configuration (n,) the robot starts from, within the limits.
        t: Sample times (N,) [s], strictly increasing, with an array path; None for the
            sample indices.
        task: As in :func:`kinverse.solve`.
        max_step: Bound on |q_k - q_{k-1}| per joint between consecutive samples, a scalar
            or (n,) [rad] or [m] (see the module docstring). Default 0.2.
        on_break: ``"continue"`` on the continuation branch after a break, or ``"stop"``
            (the remaining samples keep the last configuration, unsolved).
        singular_threshold: sigma_min of the task Jacobian below which a break is put down
            to a singularity.
        position_tolerance: Per sample [m].
        orientation_tolerance: Per sample [rad].
        max_iterations: Per sample.
        max_restarts: Per sample (restarts stay within the step bound).

    Returns:
        A :class:`PathResult`.

    Raises:
        InputError: for a path with NaN samples, non-rigid poses, times that do not
            strictly increase (duplicates), or a q0 of the wrong shape or outside the limits.
        SolverError: for a max_step that is not positive, an unknown ``on_break`` or bad
            tolerances.

    Examples:
        >>> import numpy as np
        >>> from kinverse import robots, solve_path
        >>> ur5 = robots.load("ur5")
        >>> q = np.linspace([0.1, -1.2, 1.4, -1.6, -1.5, 0.2], [0.6, -1.0, 1.0, -1.4, -1.3, 0.6], 50)
        >>> result = solve_path(ur5, ur5.fk(q), q[0])
        >>> result.continuous, bool(np.abs(result.q - q).max() < 1e-4)
        (True, True)
    """
    check_robot(robot)
    times, poses, is_pose = _samples(path, t)
    task = task_for(task, is_pose)
    q_start = check_q0(robot, q0)
    jump = check_max_jump(robot, max_step)
    if on_break not in ("continue", "stop"):
        raise SolverError(f"unknown on_break {on_break!r}; valid choices are ['continue', 'stop']")
    threshold = positive_scalar(singular_threshold, "singular_threshold", error=SolverError)
    settings = settings_for(position_tolerance, orientation_tolerance, max_iterations, max_restarts, 30, None,
                            "reject")
    N, n = poses.shape[0], robot.dof
    q_out = np.empty((N, n))
    stats = np.empty((N, _lm.N_STATS))
    breaks: list[PathBreak] = []
    k0, q_prev = 0, q_start
    pending: PathBreak | None = None  # a run of samples without any solution, not yet over
    while k0 < N:
        k = follow(robot.packed, poses, q_prev, k0, robot.compiled.limits, jump,
                   task._kernel_array, settings.params, q_out, stats)
        if pending is not None and k != k0:  # the samples came back within reach of the branch
            breaks.append(replace(pending, resume=k0))
            pending = None
        if k < 0:
            break
        q_before = q_start if k == 0 else q_out[k - 1].copy()
        brk = _classify(robot, poses[k], times[k], k, q_before, q_out[k], jump, task, threshold, settings)
        if brk.q_after is None:
            # No solution at all: keep the closest configuration within the step bound (the
            # kernel's), and go on from it; the break closes at the next sample solved.
            if pending is None:
                pending = brk
        else:
            if pending is not None:  # solved again, on another branch: both breaks are recorded
                breaks.append(replace(pending, resume=k))
                pending = None
            breaks.append(brk)
            q_out[k] = brk.q_after
            stats[k, _lm.S_POSITION_ERROR], stats[k, _lm.S_ORIENTATION_ERROR] = _errors(robot, poses[k],
                                                                                        brk.q_after, task)
            stats[k, _lm.S_REASON] = 0
        k0 = k + 1
        q_prev = q_out[k].copy()
        if on_break == "stop" and k0 < N:
            q_out[k0:] = q_out[k0 - 1]
            stats[k0:, _lm.S_REASON] = -1
            for i in range(k0, N):
                stats[i, _lm.S_POSITION_ERROR], stats[i, _lm.S_ORIENTATION_ERROR] = _errors(robot, poses[i],
                                                                                            q_out[i], task)
            break
    if pending is not None:
        breaks.append(pending)  # never solved again
    success = stats[:, _lm.S_REASON] == 0
    fields = [times, q_out, success, np.ascontiguousarray(stats[:, _lm.S_POSITION_ERROR]),
              np.ascontiguousarray(stats[:, _lm.S_ORIENTATION_ERROR]), jump.copy()]
    for a in fields:
        a.setflags(write=False)
    return PathResult(fields[0], fields[1], fields[2], fields[3], fields[4], tuple(breaks), fields[5], task)


def _sigma_min(robot: Robot, q: FloatArray, task: Task) -> float:
    rows = list(task.rows) if task.axis is None else [0, 1, 2, 3, 4, 5]
    return float(singular_values(robot.jacobian(q), rows)[-1])


def _classify(robot: Robot, T_d: FloatArray, time: float, k: int, q_before: FloatArray, q_boxed: FloatArray,
              max_step: FloatArray, task: Task, threshold: float, settings: SolverSettings) -> PathBreak:
    """Why sample k has no solution within the step bound, with the continuation (None: no solution at all)."""
    sigma = _sigma_min(robot, q_before, task)
    target = T_d if task.has_orientation else T_d[:3, 3]
    found = solutions(robot, target, q0=q_before, count=1, task=task,
                      position_tolerance=settings.position_tolerance,
                      orientation_tolerance=settings.orientation_tolerance)
    if len(found):
        q_after = np.array(found[0])
    else:  # a last look, with the solver's full restarts, before calling it out of reach
        r = solve(robot, target, q_before, task=task, seed=k, position_tolerance=settings.position_tolerance,
                  orientation_tolerance=settings.orientation_tolerance)
        if not r.success:
            why = "joint_limit" if r.reason == "joint_limits" else "out_of_reach"
            return PathBreak(k, float(time), why, q_before.copy(), None, np.inf, sigma)
        q_after = np.array(r.q)
    # The branch ran into a joint limit if the closest q within the step bound sits on a
    # limit that lies inside the bound (the kernel's own "joint_limits" also counts the bound).
    jump = max_step
    on_limit = (((np.abs(q_boxed - robot.lower) < 1e-9) & (robot.lower > q_before - jump))
                | ((np.abs(q_boxed - robot.upper) < 1e-9) & (robot.upper < q_before + jump)))
    if on_limit.any():
        why = "joint_limit"
    elif sigma < threshold or _sigma_min(robot, q_after, task) < threshold:
        why = "singularity"
    else:
        why = "step"
    q_after.setflags(write=False)
    return PathBreak(k, float(time), why, q_before.copy(), q_after, float(np.abs(q_after - q_before).max()), sigma)
