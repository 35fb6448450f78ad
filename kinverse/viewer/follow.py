"""kinverse's closed loop following a moving target, in its own thread, in real time.

The thread runs :meth:`kinverse.ClosedLoop.step` at the loop's sampling time T: every
tick (:data:`TICK`, 10 ms) it takes as many steps as the wall clock owes, at most a
tick's worth of :data:`MAX_STEPS`, so a slow machine slows the run down instead of piling
up work. It never waits on the display or on a browser: the state it shares (q, the
target, the settings, a short history) sits behind one lock held only to copy arrays.
The display (:mod:`kinverse.viewer.server`) reads a :meth:`Follower.snapshot` at screen
rate.
"""

from __future__ import annotations

import collections
import sys
import threading
import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose, positive_scalar
from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
from kinverse.clik.loop import ClosedLoop
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, SolverError
from kinverse.kinematics import column_norms
from kinverse.model.robot import Robot
from kinverse.transforms import so3_log

__all__ = ["LAWS", "TICK", "Follower", "LoopSettings", "Snapshot", "controller_for", "task_for"]

FloatArray = NDArray[np.float64]

#: The control laws offered, by the names the panel shows.
LAWS = ("robust transpose", "transpose", "pseudo-inverse", "DLS")
#: Period of the loop thread's wake-ups [s].
TICK = 0.01
#: Most loop steps taken in one tick (the run falls behind real time past it).
MAX_STEPS = 2000
_HISTORY = 500
#: Largest joint motion in one tick [rad or m] at which the loop counts as at rest and pauses.
REST = 1e-9


@dataclass(frozen=True)
class LoopSettings:
    """What the panel controls.

    Attributes:
        law: One of :data:`LAWS`.
        gain: k [1/s], the same for every joint (task row for the inverse laws).
        threshold: eps: the robust transpose's floor on ‖j_i‖ [m]; the DLS threshold on
            the smallest singular value, with damping eps² at most.
        dt: Sampling time T [s].
        task: ``"position"`` or ``"pose"``.
        running: False holds q where it is.
    """

    law: str = "robust transpose"
    gain: float = 20.0
    threshold: float = 0.02
    dt: float = 1e-3
    task: Literal["position", "pose"] = "position"
    running: bool = True

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise SolverError(f"unknown law {self.law!r}; the viewer's laws are {list(LAWS)}")
        if self.task not in ("position", "pose"):
            raise SolverError(f"unknown task {self.task!r}; use 'position' or 'pose'")
        for name in ("gain", "threshold", "dt"):
            positive_scalar(getattr(self, name), name, error=SolverError)


def controller_for(settings: LoopSettings) -> JacobianTranspose | PseudoInverse | DampedLeastSquares:
    """The kinverse controller the settings describe."""
    k, eps = settings.gain, settings.threshold
    if settings.law == "robust transpose":
        return JacobianTranspose(k, robust=True, threshold=eps)
    if settings.law == "transpose":
        return JacobianTranspose(k, threshold=eps)
    if settings.law == "pseudo-inverse":
        return PseudoInverse(k)
    return DampedLeastSquares(k, damping=eps * eps, rule="singular_value", threshold=eps)


def task_for(settings: LoopSettings, robot: Robot) -> Task:
    """The task the settings describe, less the rows the robot can never move (a planar arm's z)."""
    rows = (0, 1, 2) if settings.task == "position" else (0, 1, 2, 3, 4, 5)
    moving = [r for r in rows if robot.moving_rows[r]]
    if len(moving) == len(rows):
        return Task.position() if settings.task == "position" else Task.pose()
    return Task.select(moving)


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A consistent copy of the loop's state for the display.

    Attributes:
        q: Joint values (n,).
        target: Target pose (4, 4).
        settings: The settings in force.
        time: Loop time [s] (steps times T).
        steps: Steps taken.
        history: (t (N,), position error (N,) [m], orientation error (N,) [rad],
            column norms (N, n)) over the last few seconds.
        status: ``"following"``, ``"held"`` or a problem, in words.
    """

    q: FloatArray
    target: FloatArray
    settings: LoopSettings
    time: float
    steps: int
    history: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    status: str


class Follower:
    """The loop thread.

    Args:
        robot: The robot.
        q0: Start configuration (n,), within the limits.
        target: Start target pose (4, 4); the tool pose at q0 when None.
        settings: Initial settings.
    """

    def __init__(self, robot: Robot, q0: ArrayLike, target: ArrayLike | None = None,
                 settings: LoopSettings | None = None) -> None:
        self.robot = robot
        self._lock = threading.Lock()
        self._settings = LoopSettings() if settings is None else settings
        self._loop = self._make_loop(self._settings)
        self._q = np.array(self._loop.check_start(q0), dtype=float)
        self._target = robot.fk(self._q) if target is None else as_pose(target, "target").copy()
        self._time = 0.0
        self._steps = 0
        self._generation = 0
        self._status = "following"
        self._resting = False
        self._target_version = 0
        self._history: collections.deque[tuple[float, float, float, FloatArray]] = collections.deque(maxlen=_HISTORY)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="kinverse-viewer-loop", daemon=True)

    def _make_loop(self, settings: LoopSettings) -> ClosedLoop:
        return ClosedLoop(self.robot, controller_for(settings), task_for(settings, self.robot), dt=settings.dt)

    # ------------------------------------------------------------------ control
    def start(self) -> None:
        """Start the thread."""
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the thread and wait for it."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)

    def warm_up(self) -> None:
        """One step and one record without moving the arm, so the kernels are compiled before the thread runs."""
        with self._lock:
            q, target, loop, settings = self._q.copy(), self._target.copy(), self._loop, self._settings
        loop.step(q, target)
        self._record(q, target, settings)

    @property
    def alive(self) -> bool:
        """True while the thread runs."""
        return self._thread.is_alive()

    def set_target(self, T: ArrayLike) -> None:
        """The pose (4, 4) the loop drives the tool to."""
        pose = as_pose(T, "target")
        with self._lock:
            self._target = pose.copy()
            self._target_version += 1
            self._resting = False

    def set_q(self, q: ArrayLike, hold: bool = True) -> None:
        """Put the arm at q (n,) (within the limits); with ``hold`` the target moves to the tool."""
        q = np.clip(self.robot.check_q(q), self.robot.lower, self.robot.upper)
        if q.shape != (self.robot.dof,):
            raise InputError(f"q must have shape ({self.robot.dof},), got {q.shape}")
        target = self.robot.fk(q) if hold else None
        with self._lock:
            self._q = q.astype(float).copy()
            if target is not None:
                self._target = target
            self._generation += 1
            self._resting = False
            self._status = "following"

    def update(self, **changes: object) -> LoopSettings:
        """Change settings (fields of :class:`LoopSettings`); returns the new settings.

        Raises:
            SolverError: for a bad value; the old settings stay in force.
        """
        with self._lock:
            settings = replace(self._settings, **changes)  # type: ignore[arg-type]
        loop = self._make_loop(settings)
        q, target = self.q, self.target
        loop.step(q, target)  # compiled here, in the caller's thread, not in the loop's
        self._record(q, target, settings)
        with self._lock:
            self._settings, self._loop = settings, loop
            self._generation += 1
            self._resting = False
        return settings

    @property
    def q(self) -> FloatArray:
        """Current joint values (n,), a copy."""
        with self._lock:
            return self._q.copy()

    @property
    def target(self) -> FloatArray:
        """Current target (4, 4), a copy."""
        with self._lock:
            return self._target.copy()

    @property
    def settings(self) -> LoopSettings:
        """The settings in force."""
        with self._lock:
            return self._settings

    def snapshot(self) -> Snapshot:
        """The state for the display."""
        with self._lock:
            rows = list(self._history)
            q, target, settings = self._q.copy(), self._target.copy(), self._settings
            t, steps, status = self._time, self._steps, self._status
        n = self.robot.dof
        if rows:
            history = (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                       np.array([r[2] for r in rows]), np.array([r[3] for r in rows]))
        else:
            history = (np.zeros(0), np.zeros(0), np.zeros(0), np.zeros((0, n)))
        return Snapshot(q, target, settings, t, steps, history, status)

    # ------------------------------------------------------------------ the thread
    def _record(self, q: FloatArray, target: FloatArray, settings: LoopSettings) -> tuple[float, float, FloatArray]:
        T, J = self.robot.fk_jacobian(q)
        position = float(np.linalg.norm(target[:3, 3] - T[:3, 3]))
        orientation = float(np.linalg.norm(so3_log(target[:3, :3] @ T[:3, :3].T)))
        return position, orientation, column_norms(J, rows=task_for(settings, self.robot).rows)

    def _run(self) -> None:
        last = time.perf_counter()
        owed = 0.0
        complained = False
        while not self._stop.wait(TICK):
            try:
                owed, last = self._tick(owed, last)
            except Exception as exc:  # the thread must outlive a bad tick; rest and say so
                with self._lock:
                    self._status = f"loop error {type(exc).__name__}: {exc}"
                    self._resting = True
                if not complained:
                    print(f"kinverse viewer: {self._status}", file=sys.stderr)
                    complained = True

    def _tick(self, owed: float, last: float) -> tuple[float, float]:
        """One wake-up: the steps the clock owes, then the shared state updated; (owed, now)."""
        now = time.perf_counter()
        with self._lock:
            q0, target, loop, settings = self._q, self._target.copy(), self._loop, self._settings
            generation, version, resting = self._generation, self._target_version, self._resting
        owed = min(owed + (now - last) / settings.dt, float(MAX_STEPS))
        if not settings.running or resting:
            return 0.0, now  # held, or at rest until the target, q or the settings change
        steps = int(owed)
        owed -= steps
        q, status = q0.copy(), "following"
        try:
            for _ in range(steps):
                q = loop.step(q, target)[1]
            if not np.all(np.isfinite(q)):
                raise FloatingPointError
        except (FloatingPointError, InputError):
            q, steps, status = q0.copy(), 0, "diverged: q left the finite numbers; the arm was put back"
        # At rest: the steps of this tick moved no joint by more than REST [rad or m].
        rest = steps > 0 and float(np.abs(q - q0).max()) <= REST
        record = self._record(q, target, settings)
        with self._lock:
            if generation != self._generation:
                return owed, now  # q or the law changed under the batch: drop it
            self._q = q
            self._steps += steps
            self._time += steps * settings.dt
            self._status = "at rest (waiting for the target to move)" if rest else status
            # A target set during the batch is not the one this tick rested at.
            self._resting = (rest or status != "following") and version == self._target_version
            self._history.append((self._time, record[0], record[1], record[2]))
        return owed, now
