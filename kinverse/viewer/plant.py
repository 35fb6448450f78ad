"""What the live loop drives: a serial chain to one target, or a whole tree to a target per frame.

The loop thread (:mod:`kinverse.viewer.follow`) and the panel (:mod:`kinverse.viewer.controls`)
see a robot only through a plant:

- :class:`ChainPlant`: a :class:`~kinverse.Robot` whose tool follows one target, stepped by
  :class:`kinverse.ClosedLoop` (compiled);
- :class:`FramesPlant`: a :class:`~kinverse.Model` (a URDF or MJCF tree) whose selected frames
  follow one target each, all at once: the step is the library's multi-frame step
  (:class:`kinverse.clik.stacked.StackedStep`, what :class:`kinverse.ClosedLoop` runs on a Model):
  the frames' compiled task rows stacked (errors e (m,), Jacobian J (m, n)), the chosen law turns
  them into one joint velocity, q <- clamp(q + T q̇) within the limits. Mimic joints follow their
  sources, since the model's coordinates are its independent joints.

The law is the registry's (:mod:`kinverse.clik.laws`, the names of ``solve(method=)`` and the
CLI's ``--controller``): :func:`law_for` makes it from the panel's settings, so a law a user
registers is offered too. The panel's eps goes to the law's ``threshold`` option and, as eps²,
to its ``damping`` option, where the law takes them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import positive_scalar
from kinverse.clik import laws
from kinverse.clik.closed_loop import ClosedLoop
from kinverse.clik.frames_loop import FramesLoop
from kinverse.clik.multi import frame_targets
from kinverse.clik.stability import gain_bound
from kinverse.clik.stacked import TaskRows
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, KinverseError, SolverError
from kinverse.kinematics import column_norms, singularity_report
from kinverse.model.robot import Robot
from kinverse.model.tree import Model
from kinverse.solve import solve
from kinverse.transforms import so3_log

__all__ = ["REPORT_TOLERANCE", "ChainPlant", "FramesPlant", "LoopSettings", "Plant", "law_for", "task_for"]

FloatArray = NDArray[np.float64]
#: Relative tolerance of the panel's singularity report: near-null and near-collinear columns.
REPORT_TOLERANCE = 1e-2


@dataclass(frozen=True)
class LoopSettings:
    """What the panel controls.

    Attributes:
        law: A registered law's name (:func:`kinverse.clik.laws.names`: ``"transpose-robust"``,
            ``"transpose"``, ``"pinv"``, ``"dls"`` and any law a user registers).
        gain: k [1/s], the same for every joint (task row for the inverse laws).
        threshold: eps [m]: given to the law's ``threshold`` option (the robust transpose's
            floor on ‖j_i‖) and, as eps², to its ``damping`` option (DLS's λ²), where the law
            takes them.
        dt: Sampling time T [s].
        task: ``"position"`` or ``"pose"`` (of every target frame).
        running: False holds q where it is.
    """

    law: str = "transpose-robust"
    gain: float = 20.0
    threshold: float = 0.02
    dt: float = 1e-3
    task: Literal["position", "pose"] = "position"
    running: bool = True

    def __post_init__(self) -> None:
        laws.get(self.law)  # SolverError naming the registered laws
        if self.task not in ("position", "pose"):
            raise SolverError(f"unknown task {self.task!r}; use 'position' or 'pose'")
        for name in ("gain", "threshold", "dt"):
            positive_scalar(getattr(self, name), name, error=SolverError)
        if not isinstance(self.running, (bool, np.bool_)):
            raise SolverError(f"running must be True or False, got {self.running!r}")


def law_for(settings: LoopSettings) -> laws.Law:
    """The registered law the settings name, with their gain, and eps where the law takes it.

    Raises:
        SolverError: for a law name that is not registered (the message lists them).
    """
    entry = laws.get(settings.law)
    eps = settings.threshold
    options = {"threshold": eps, "damping": eps * eps}
    return entry.make(settings.gain, **{k: v for k, v in options.items() if k in entry.options})


def task_for(settings: LoopSettings, robot: Robot) -> Task:
    """The task the settings describe, less the rows the robot can never move (a planar arm's z)."""
    rows = (0, 1, 2) if settings.task == "position" else (0, 1, 2, 3, 4, 5)
    moving = [r for r in rows if robot.moving_rows[r]]
    if len(moving) == len(rows):
        return Task.position() if settings.task == "position" else Task.pose()
    return Task.select(moving)


def _errors(target: FloatArray, T: FloatArray) -> tuple[float, float]:
    return (float(np.linalg.norm(target[:3, 3] - T[:3, 3])),
            float(np.linalg.norm(so3_log(target[:3, :3] @ T[:3, :3].T))))


class Stepper(Protocol):
    """One period of the loop: ``step(q (n,), targets (k, 4, 4)) -> q_next (n,)``."""

    def __call__(self, q: FloatArray, targets: FloatArray) -> FloatArray: ...


class Plant(Protocol):
    """The robot as the loop and the panel see it (see the module docstring).

    Attributes:
        robot: The serial chain or the whole model.
        name: The robot's name.
        frames: The frames that follow targets (k,); a chain's one is its tool.
        joint_names: The coordinates (n,).
        lower: Lower limits (n,).
        upper: Upper limits (n,).
        prismatic: Which coordinates are lengths [m] (n,).
        home: A start configuration (n,).
    """

    robot: Robot | Model
    name: str
    frames: tuple[str, ...]
    joint_names: tuple[str, ...]
    lower: FloatArray
    upper: FloatArray
    prismatic: NDArray[np.bool_]
    home: FloatArray

    def check_q(self, q: ArrayLike, name: str = ...) -> FloatArray: ...
    def poses(self, q: FloatArray) -> FloatArray: ...
    def stepper(self, settings: LoopSettings) -> Stepper: ...
    def measure(self, q: FloatArray, targets: FloatArray, settings: LoopSettings
                ) -> tuple[FloatArray, FloatArray, FloatArray]: ...
    def bound(self, q: FloatArray, settings: LoopSettings) -> float: ...
    def report(self, q: FloatArray, settings: LoopSettings) -> tuple[list[str], set[int]]: ...
    def solve(self, q: FloatArray, targets: FloatArray, settings: LoopSettings, seed: int
              ) -> tuple[bool, FloatArray, str]: ...


class ChainPlant:
    """A serial :class:`~kinverse.Robot`: its tool follows one target through :class:`~kinverse.ClosedLoop`."""

    def __init__(self, robot: Robot) -> None:
        self.robot: Robot | Model = robot
        self.chain = robot  # the same, typed as a Robot
        self.name = robot.name
        self.frames: tuple[str, ...] = (robot.tip_link or "tool",)
        self.joint_names = tuple(robot.joint_names)
        self.lower, self.upper = robot.lower, robot.upper
        self.prismatic = np.asarray(robot.prismatic, dtype=bool)
        self.home = np.array(robot.home, dtype=float)

    def check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """q (n,) as floats, or an InputError naming it ``name``."""
        arr = self.chain.check_q(q, name)
        if arr.shape != (self.chain.dof,):
            raise InputError(f"{name} must have shape ({self.chain.dof},), got {arr.shape}")
        return np.array(arr, dtype=float)

    def poses(self, q: FloatArray) -> FloatArray:
        """The tool pose (1, 4, 4) at q."""
        return self.chain.fk(q)[None]

    def stepper(self, settings: LoopSettings) -> Stepper:
        """The compiled closed loop of the settings."""
        loop = ClosedLoop(self.chain, law_for(settings), task_for(settings, self.chain), dt=settings.dt)
        return lambda q, targets: loop.step(q, targets[0])[1]

    def measure(self, q: FloatArray, targets: FloatArray, settings: LoopSettings
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position [m] and orientation [rad] errors (1,) and the task rows' column norms (n,)."""
        T, J = self.chain.fk_jacobian(q)
        position, orientation = _errors(targets[0], T)
        return (np.array([position]), np.array([orientation]),
                column_norms(J, rows=task_for(settings, self.chain).rows))

    def bound(self, q: FloatArray, settings: LoopSettings) -> float:
        """c* = 2 / (T λ_max(M)) at q (:func:`kinverse.stability.gain_bound`)."""
        return gain_bound(self.chain, q, settings.dt, law_for(settings), task_for(settings, self.chain))

    def report(self, q: FloatArray, settings: LoopSettings) -> tuple[list[str], set[int]]:
        """The singularity report's lines and the joints it names."""
        report = singularity_report(self.chain, q, rows=task_for(settings, self.chain).rows,
                                    tolerance=REPORT_TOLERANCE)
        joints = set(report.null_columns)
        for i, k in report.collinear_pairs:
            joints.update((i, k))
        below = [i for i, v in enumerate(report.column_norms) if v < settings.threshold]
        lines = report.describe(self.chain.joint_names).split("\n")
        if below:
            lines.append("‖j_i‖ below eps: " + ", ".join(self.joint_names[i] for i in below))
        return lines, joints | set(below)

    def solve(self, q: FloatArray, targets: FloatArray, settings: LoopSettings, seed: int
              ) -> tuple[bool, FloatArray, str]:
        """:func:`kinverse.solve` from q to the target: (solved, q, what happened)."""
        result = solve(self.chain, targets[0], q, task=task_for(settings, self.chain), seed=seed)
        if result.success:
            return True, result.q, (f"solved: position error {result.position_error:.2e} m "
                                    f"({result.iterations} iterations)")
        return False, q, f"not solved ({result.reason}); the arm stays"


class FramesPlant:
    """A :class:`~kinverse.Model` whose ``frames`` each follow a target, stepped together.

    Args:
        model: The tree.
        frames: The frames given targets (k,), each a frame of the model.

    Raises:
        InputError: for no frame, a repeated one, or one the model does not have.
    """

    def __init__(self, model: Model, frames: tuple[str, ...]) -> None:
        if not frames:
            raise InputError("a whole-robot viewer needs at least one frame to give a target")
        if len(set(frames)) != len(frames):
            raise InputError(f"frames are repeated: {list(frames)}")
        model.frame_indices(list(frames))  # an unknown name lists the nearest ones
        self.model = model
        self.robot: Robot | Model = model
        self.name = model.name
        self.frames = tuple(frames)
        self.joint_names = tuple(model.joint_names)
        self.lower, self.upper = model.lower, model.upper
        kinds = {int(model.links[k, 1]): float(model.frame_data[k, 3, 3])
                 for k in range(len(model.links)) if model.links[k, 1] >= 0}
        self.prismatic = np.array([kinds.get(i) == 2.0 for i in range(model.dof)], dtype=bool)
        self.home = np.array(model.home, dtype=float)
        self._rows: dict[str, TaskRows] = {}

    def check_q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        """q (n,) as floats, or an InputError naming it ``name``."""
        arr = self.model.check_q(q, name)
        if arr.shape != (self.model.dof,):
            raise InputError(f"{name} must have shape ({self.model.dof},), got {arr.shape}")
        return np.array(arr, dtype=float)

    def poses(self, q: FloatArray) -> FloatArray:
        """The frames' poses (k, 4, 4) at q."""
        return self.model.fk(q, list(self.frames))

    def _goal(self, task: str) -> dict[str, Any]:
        """Targets of every frame at home, as the library takes them for this task kind."""
        poses = self.poses(self.home)
        return dict(zip(self.frames, poses if task == "pose" else poses[:, :3, 3]))

    def stacked(self, q: FloatArray, targets: FloatArray, task: str) -> tuple[FloatArray, FloatArray]:
        """The stacked error e (m,) and Jacobian J (m, n) of every frame's task at q toward ``targets`` (k, 4, 4).

        The library's compiled rows (:class:`kinverse.clik.stacked.TaskRows`) with unit weights
        (position: p_d - p; pose: and log(R_d R^T)); the targets are not re-checked (they were
        when they were set).
        """
        rows = self._rows.get(task)
        if rows is None:
            made = Task.position() if task == "position" else Task.pose()
            rows = self._rows[task] = TaskRows(self.model, frame_targets(self.model, self._goal(task),
                                                                          {f: made for f in self.frames}))
        e, J, _ = rows(q, targets)
        return e, J

    def stepper(self, settings: LoopSettings) -> Stepper:
        """One period of the library's multi-frame step under the registered law: q <- clamp(q + T q̇).

        The step of :class:`kinverse.ClosedLoop` on the model (:meth:`FramesLoop.step_of`),
        without its per-step checks: q is the loop's own (inside the limits) and the targets
        (k, 4, 4) were checked when they were set.
        """
        made = Task.position() if settings.task == "position" else Task.pose()
        loop = FramesLoop(self.model, law_for(settings), {f: made for f in self.frames}, dt=settings.dt)
        step = loop.step_of(self._goal(settings.task))
        return lambda q, targets: step(q, targets)[1]

    def measure(self, q: FloatArray, targets: FloatArray, settings: LoopSettings
                ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per-frame position [m] and orientation [rad] errors (k,), column norms of the stacked task (n,)."""
        T, J = self.model.fk_jacobian(q, list(self.frames))
        errors = np.array([_errors(targets[i], T[i]) for i in range(len(self.frames))])
        rows = 3 if settings.task == "position" else 6
        return errors[:, 0], errors[:, 1], np.linalg.norm(J[:, :rows].reshape(-1, self.model.dof), axis=0)

    def _stacked(self, q: FloatArray, settings: LoopSettings) -> FloatArray:
        return self.stacked(q, self.poses(q), settings.task)[1]

    def bound(self, q: FloatArray, settings: LoopSettings) -> float:
        """c* = 2 / (T λ_max(M)) of the law on the stacked task at q; inf for a zero Jacobian."""
        J = self._stacked(q, settings)
        lam = float(np.max(np.abs(np.linalg.eigvals(law_for(settings).loop_matrix(J, q)))))
        return float("inf") if lam <= 0 else 2.0 / (settings.dt * lam)

    def report(self, q: FloatArray, settings: LoopSettings) -> tuple[list[str], set[int]]:
        """Rank of the stacked task Jacobian and its near-null columns (coordinates that move no frame)."""
        J = self._stacked(q, settings)
        sigma = np.linalg.svd(J, compute_uv=False)
        rank = int(np.sum(sigma > REPORT_TOLERANCE * sigma[0])) if sigma.size and sigma[0] > 0 else 0
        norms = np.linalg.norm(J, axis=0)
        null = {int(i) for i in np.flatnonzero(norms <= REPORT_TOLERANCE * max(float(norms.max()), 1e-300))}
        full = min(J.shape)
        lines = [f"stacked task of {len(self.frames)} frames: rank {rank} of {full}"
                 + (" (singular)" if rank < full else "")]
        if null:
            lines.append("coordinates that move no target frame: "
                         + ", ".join(self.joint_names[i] for i in sorted(null)))
        below = {i for i, v in enumerate(norms) if v < settings.threshold} - null
        if below:
            lines.append("‖j_i‖ below eps: " + ", ".join(self.joint_names[i] for i in sorted(below)))
        return lines, below

    def solve(self, q: FloatArray, targets: FloatArray, settings: LoopSettings, seed: int
              ) -> tuple[bool, FloatArray, str]:
        """:func:`kinverse.solve` of every frame at once from q: (solved, q, what happened)."""
        goal: dict[str, Any] = dict(zip(self.frames, targets if settings.task == "pose" else targets[:, :3, 3]))
        try:
            result = solve(self.model, goal, q, seed=seed)  # type: ignore[arg-type]
        except KinverseError as exc:
            return False, q, f"solve refused: {exc}"
        if result.success:
            return True, np.asarray(result.q, dtype=float), f"solved all {len(self.frames)} frames"
        return False, q, f"not solved ({getattr(result, 'reason', 'no solution')}); the robot stays"
