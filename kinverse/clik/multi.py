"""Several frames at once: a target per frame of a :class:`~kinverse.Model`, stacked into one task.

A multi-frame task is a mapping ``{frame name: target}``; each target is a pose (4, 4) or a
position (3,) [m] in the world frame, and each frame has its own :class:`~kinverse.Task`
(rows and weights; the full pose for a pose target and the position for a position target
unless given). The stacked task error and Jacobian are the frames' weighted task errors and
task Jacobians one above the other, in the order of the mapping::

    e = [e_1; e_2; ...; e_k]  (m_1 + ... + m_k,)      J = [J_1; J_2; ...; J_k]  (m, n)

with e_i = w_i * [p_d - p; log(R_d R^T)]_rows of frame i and J_i the matching weighted rows of
that frame's geometric Jacobian (world frame, rows [linear; angular]), so a least-squares step
on (e, J) minimizes sum_i |e_i|^2: the weights trade one frame's rows against another's.

The joint subset a solver or a loop may move is a :class:`JointSubset`: every coordinate that
moves any target frame, less the joints the caller locks, or just the joints the caller frees.

Used by :mod:`kinverse.clik.priority` (a hierarchy of such tasks) and :mod:`kinverse.solve.multi`
(the compiled positional solve).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache, lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, real_array, real_scalar
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.transforms import so3_log_batch

__all__ = ["FrameTargets", "JointSubset", "check_model", "frame_targets", "is_model", "joint_subset",
           "moving_coordinates", "per_frame", "refuse_subset_for_robot", "refuse_targets_for_robot", "word_bad_pose"]

FloatArray = NDArray[np.float64]


def _near(name: object, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(str(name), list(choices), n=3, cutoff=0.5)
    return f"{name!r} (did you mean {', '.join(map(repr, close))}?)" if close else repr(name)


def _listing(names: Sequence[str], shown: int = 8) -> str:
    text = repr(list(names[:shown]))
    return text if len(names) <= shown else f"{text} and {len(names) - shown} more"


@cache
def _default_task(is_pose: bool) -> Task:
    # Cached: building a Task costs about 17 us, more than a solve's own checks.
    return Task.pose() if is_pose else Task.position()


_NEEDED = ("frames", "joint_names", "lower", "upper", "frame_data", "links", "fk_jacobian")


def is_model(model: object) -> bool:
    """Whether ``model`` is a whole-robot :class:`~kinverse.Model` (the entry points' dict branch)."""
    return all(hasattr(model, a) for a in _NEEDED)


def per_frame(value: object) -> bool:
    """Whether ``value`` is given per frame: a dict, or a list of dicts or levels (not a nested-list pose)."""
    if isinstance(value, Mapping):
        return True
    return isinstance(value, (list, tuple)) and bool(value) and (isinstance(value[0], Mapping)
                                                                  or hasattr(value[0], "targets"))


def refuse_subset_for_robot(robot: object) -> None:
    """The error for ``free``/``locked`` on a serial Robot.

    Raises:
        SolverError: always.
    """
    raise SolverError(f"free and locked choose the joints of a kinverse.Model that may move; {type(robot).__name__} "
                      f"{getattr(robot, 'name', '')!r} moves all its joints (build a shorter chain to lock some)")


def refuse_targets_for_robot(robot: object, what: str) -> None:
    """The error for a dict or list of targets on a serial Robot (it has one tool).

    Raises:
        InputError: always.
    """
    raise InputError(f"{what} is a dict or list of targets per frame, but {type(robot).__name__} "
                     f"{getattr(robot, 'name', '')!r} is one serial chain with one tool: pass one target, or "
                     "use a kinverse.Model (Model.from_urdf, Model.from_mjcf) for several frames")


def check_model(model: object) -> Any:
    """``model`` if it is a whole-robot model (a :class:`~kinverse.Model`), else an InputError."""
    if not is_model(model):
        raise InputError(f"targets as a dict (one per frame) need a kinverse.Model (Model.from_urdf or "
                         f"Model.from_mjcf), got a {type(model).__name__}; a Robot has one tool: pass it one (4, 4) "
                         "target")
    return model


@dataclass(frozen=True, eq=False)
class FrameTargets:
    """Checked targets of several frames, with their tasks (see the module docstring).

    Attributes:
        frames: The frame names, in the order of the mapping.
        poses: Targets (k, 4, 4) in the world frame (a position target is a pose with the
            identity rotation; its task has no orientation rows), read-only.
        tasks: The :class:`Task` of each frame.
        index: The frames' indices in the model's compiled tree (k,).
        kernel_tasks: (k, 7) each task's weights and axis, as the compiled solver takes them.
    """

    frames: tuple[str, ...]
    poses: FloatArray
    tasks: tuple[Task, ...]
    index: NDArray[np.intp]
    kernel_tasks: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        kernel = np.empty((len(self.tasks), 7))
        for i, task in enumerate(self.tasks):
            kernel[i, :6] = task.weights
            kernel[i, 6] = -1.0 if task.axis is None else float(task.axis)
        for a in (self.poses, self.index):
            a.setflags(write=False)
        # A derived field of a frozen dataclass.
        object.__setattr__(self, "kernel_tasks", kernel)

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def m(self) -> int:
        """Rows of the stacked task."""
        return sum(t.m for t in self.tasks)

    def stacked(self, model: Any, q: ArrayLike, twists: FloatArray | None = None, poses: FloatArray | None = None
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The stacked task error, task Jacobian and desired task velocity at q, through each task's linearize.

        The general (Python) path: every task kind, axis tasks included. The loops take the rows
        of row tasks from the compiled kernels instead (:class:`kinverse.clik.stacked.TaskRows`,
        the same values).

        Args:
            model: The model the targets were checked against.
            q: Coordinates (n,).
            twists: Desired twists (k, 6) of the frames [m/s; rad/s], or None for zero.
            poses: Targets (k, 4, 4) of this instant in place of :attr:`poses` (a trajectory's
                sample, already checked), or None.

        Returns:
            ``(e, J, xdot)`` of shapes (m,), (m, n), (m,), such that de/dt = xdot - J q_dot
            to first order.
        """
        goal = self.poses if poses is None else poses
        T, Jf = model.fk_jacobian(q, list(self.frames))
        parts = [task.linearize(goal[i], T[i], Jf[i], None if twists is None else twists[i])
                 for i, task in enumerate(self.tasks)]
        return (np.concatenate([p[0] for p in parts]), np.vstack([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]))

    def errors(self, model: Any, q: ArrayLike, poses: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
        """Per-frame (position error [m], orientation error [rad]), unweighted, at q (n,) or along q (N, n).

        The position error is the norm of the task's position rows of p_d - p; the
        orientation error the norm of its rows of log(R_d R^T), or the axis angle for an
        axis task; 0 where the task has no such rows. Shapes (k,) each for q (n,), (N, k) for
        q (N, n); ``poses`` are targets (k, 4, 4) or (N, k, 4, 4) in place of :attr:`poses`.
        """
        goal = self.poses if poses is None else poses
        T = model.fk(q, list(self.frames))
        lead = T.shape[:-3]
        D = np.broadcast_to(goal, T.shape)
        pos = np.zeros(lead + (len(self),))
        ori = np.zeros(lead + (len(self),))
        for i, task in enumerate(self.tasks):
            rows = np.array(task.rows)
            Ti, Di = T[..., i, :, :], D[..., i, :, :]
            dp = (Di[..., :3, 3] - Ti[..., :3, 3])[..., rows[rows < 3]]
            pos[..., i] = np.sqrt(np.sum(dp * dp, axis=-1))
            if task.axis is not None:
                a, a_d = Ti[..., :3, task.axis], Di[..., :3, task.axis]
                ori[..., i] = np.arctan2(np.linalg.norm(np.cross(a, a_d), axis=-1), np.sum(a * a_d, axis=-1))
            elif np.any(rows >= 3):
                R = Di[..., :3, :3] @ np.swapaxes(Ti[..., :3, :3], -1, -2)
                w = so3_log_batch(R.reshape(-1, 3, 3)).reshape(lead + (3,))[..., rows[rows >= 3] - 3]
                ori[..., i] = np.sqrt(np.sum(w * w, axis=-1))
        return pos, ori


def frame_targets(model: Any, targets: object, tasks: Mapping[str, Task] | None = None,
                  name: str = "targets", check_rigid: bool = True) -> FrameTargets:
    """Check a mapping ``{frame: pose (4, 4) or position (3,)}`` against a model.

    Args:
        model: A :class:`~kinverse.Model`.
        targets: The mapping.
        tasks: Optional ``{frame: Task}`` for some of the frames (each must be a target frame).
        name: How messages name the mapping.
        check_rigid: Whether pose targets are checked to be rigid transforms here; a caller
            that passes False checks them itself (the compiled solver does, faster) and calls
            :func:`word_bad_pose` to name one that is not.

    Raises:
        InputError: for a mapping that is empty or not a mapping, unknown frames (all of them
            named, with near matches), a target of the wrong shape, non-finite, or a pose that
            is not a rigid transform (the frame named).
        SolverError: for a task that is not a :class:`Task`, a task for a frame without a
            target, or an orientation task on a position target.
    """
    check_model(model)
    if not isinstance(targets, Mapping):
        raise InputError(f"{name} must be a dict {{frame name: pose (4, 4) or position (3,)}}, "
                         f"got {type(targets).__name__}")
    if not targets:
        raise InputError(f"{name} is an empty dict: give at least one {{frame name: target}}")
    keys = list(targets)
    bad_keys = [k for k in keys if not isinstance(k, str)]
    if bad_keys:
        raise InputError(f"{name} keys must be frame names (str), got {bad_keys[:3]!r}")
    unknown = [k for k in keys if k not in model.index]
    if unknown:
        raise InputError(f"unknown frame{'s' if len(unknown) > 1 else ''} in {name}: "
                         f"{', '.join(_near(k, model.frames) for k in unknown)}; model {model.name!r} has "
                         f"{len(model.frames)} frames: {_listing(model.frames)}")
    tasks = {} if tasks is None else tasks
    if not isinstance(tasks, Mapping):
        raise SolverError(f"tasks must be a dict {{frame name: Task}}, got {type(tasks).__name__}")
    stray = [k for k in tasks if k not in targets]
    if stray:
        raise SolverError(f"tasks given for frames without a target: {stray!r}; targets are for {keys!r}")
    poses = np.empty((len(keys), 4, 4))
    chosen = []
    for i, frame in enumerate(keys):
        what = f"{name}[{frame!r}]"
        arr = real_array(targets[frame], what, finite=False)
        if arr.shape == (4, 4):
            poses[i] = as_pose(arr, what) if check_rigid else arr
            if not check_rigid and not np.all(np.isfinite(arr)):
                raise InputError(f"{what} contains NaN or infinite values")
            is_pose = True
        elif arr.shape == (3,):
            if not np.all(np.isfinite(arr)):
                raise InputError(f"{what} contains NaN or infinite values")
            poses[i] = np.eye(4)
            poses[i, :3, 3] = arr
            is_pose = False
        else:
            raise InputError(f"{what} must be a pose (4, 4) or a position (3,) [m], got shape {arr.shape}")
        task = tasks.get(frame)
        if task is None:
            task = _default_task(is_pose)
        elif not isinstance(task, Task):
            raise SolverError(f"tasks[{frame!r}] must be a kinverse Task, got {type(task).__name__}")
        elif task.has_orientation and not is_pose:
            raise SolverError(f"tasks[{frame!r}] controls orientation but {what} is a position; give a pose")
        chosen.append(task)
    index = np.array([model.index[k] for k in keys], dtype=np.intp)
    return FrameTargets(tuple(keys), poses, tuple(chosen), index)


def word_bad_pose(targets: Mapping[str, ArrayLike], frame: str, name: str = "targets") -> None:
    """Raise the InputError that says why ``targets[frame]`` is not a rigid transform."""
    as_pose(targets[frame], f"{name}[{frame!r}]")
    raise InputError(f"{name}[{frame!r}] is not a rigid transform")


@dataclass(frozen=True, eq=False)
class JointSubset:
    """Which coordinates move; the others are held at their start values.

    Attributes:
        free: Indices (f,) of the coordinates that may move, increasing.
        held: ``{name: value}`` of the coordinates the caller locked at a value.
    """

    free: NDArray[np.intp]
    held: dict[str, float]

    def names(self, model: Any) -> tuple[str, ...]:
        """Names of the free coordinates."""
        return tuple(model.joint_names[i] for i in self.free)

    def apply(self, model: Any, q: FloatArray) -> FloatArray:
        """A copy of q (n,) with the locked values written in."""
        out = np.array(q, dtype=float)
        for joint, value in self.held.items():
            out[model.joint_names.index(joint)] = value
        return out


def moving_coordinates(model: Any, index: NDArray[np.intp]) -> NDArray[np.bool_]:
    """(k, n) whether coordinate j moves tree frame ``index[t]`` (a joint of one of its ancestors).

    The array is cached and shared: never write to it. It stays writable because the compiled
    kernels dispatch read-only arrays far more slowly.
    """
    return _moving(model, tuple(int(k) for k in index))


@lru_cache(maxsize=64)
def _moving(model: Any, index: tuple[int, ...]) -> NDArray[np.bool_]:
    # Cached by model identity (a Model is immutable): the walk costs tens of microseconds a solve.
    moves = np.zeros((len(index), len(model.joint_names)), dtype=bool)
    links = model.links
    for t, k in enumerate(index):
        a = k
        while a >= 0:
            if model.frame_data[a, 3, 3] != 0.0:
                moves[t, int(links[a, 1])] = True
            a = int(links[a, 0])
    return moves


def joint_subset(model: Any, index: NDArray[np.intp], free: Sequence[str] | None = None,
                 locked: Mapping[str, float] | Sequence[str] | None = None) -> JointSubset:
    """The coordinates a solve may move.

    Args:
        model: The model.
        index: Tree indices of the target frames (only coordinates that move one of them are
            ever free: the others cannot change the task).
        free: Names of the coordinates that may move, or None for all of them.
        locked: Coordinates to hold: names (held at the start configuration) or
            ``{name: value}`` [rad] or [m] (held at that value, which must lie within the limits).

    Raises:
        InputError: for an unknown joint name (near matches listed), a name both free and
            locked, a locked value outside the limits or non-finite, or no free coordinate left
            that moves a target frame.
    """
    names = model.joint_names
    for group, what in ((free, "free"), (locked, "locked")):
        if group is None:
            continue
        if isinstance(group, (str, bytes)) or not isinstance(group, (Sequence, Mapping)):
            raise InputError(f"{what} must be a list of joint names{' or a dict {name: value}' if what == 'locked' else ''}"
                             f", got {group!r}")
        unknown = [g for g in group if g not in names]
        if unknown:
            raise InputError(f"unknown joint{'s' if len(unknown) > 1 else ''} in {what}: "
                             f"{', '.join(_near(g, names) for g in unknown)}; the model's coordinates are "
                             f"{_listing(names)}")
    mask: NDArray[np.bool_] = np.asarray(moving_coordinates(model, index).any(axis=0), dtype=np.bool_)
    if free is not None:
        chosen = np.zeros(len(names), dtype=bool)
        chosen[[names.index(g) for g in free]] = True
        mask &= chosen
    held: dict[str, float] = {}
    if locked is not None:
        both = [g for g in locked if free is not None and g in free]
        if both:
            raise InputError(f"joints both free and locked: {both!r}")
        for g in locked:
            i = names.index(g)
            mask[i] = False
            if isinstance(locked, Mapping):
                v = real_scalar(locked[g], f"locked[{g!r}]")
                if not model.lower[i] <= v <= model.upper[i]:
                    raise InputError(f"locked[{g!r}] = {v} is outside the joint's limits "
                                     f"[{model.lower[i]}, {model.upper[i]}]")
                held[g] = v
    if not mask.any():
        raise InputError("no free joint moves any target frame: check free and locked")
    return JointSubset(np.flatnonzero(mask).astype(np.intp), held)
