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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse._validate import as_pose
from kinverse.exceptions import InputError, SolverError
from kinverse.model.robot import Robot
from kinverse.model.tree import Model
from kinverse.viewer.plant import ChainPlant, FramesPlant, LoopSettings, Plant

__all__ = ["TICK", "Follower", "LoopSettings", "Snapshot"]

FloatArray = NDArray[np.float64]

#: Period of the loop thread's wake-ups [s].
TICK = 0.01
#: Most loop steps taken in one tick (the run falls behind real time past it).
MAX_STEPS = 2000
_HISTORY = 500
#: Largest joint motion in one tick [rad or m] at which the loop counts as at rest and pauses.
REST = 1e-9


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A consistent copy of the loop's state for the display.

    Attributes:
        q: Joint values (n,).
        targets: Target poses (k, 4, 4), one per frame of :attr:`Follower.frames`.
        settings: The settings in force.
        time: Loop time [s] (steps times T).
        steps: Steps taken.
        history: (t (N,), position errors (N, k) [m], orientation errors (N, k) [rad],
            column norms (N, n)) over the last few seconds.
        status: ``"following"``, ``"held"`` or a problem, in words.
    """

    q: FloatArray
    targets: FloatArray
    settings: LoopSettings
    time: float
    steps: int
    history: tuple[FloatArray, FloatArray, FloatArray, FloatArray]
    status: str

    @property
    def target(self) -> FloatArray:
        """The first frame's target (4, 4)."""
        return self.targets[0]


def plant_of(robot: Robot | Model | Plant, frames: tuple[str, ...] | None = None) -> Plant:
    """The plant of a Robot (its tool), a Model (``frames``) or a plant as it is."""
    if isinstance(robot, Robot):
        return ChainPlant(robot)
    if isinstance(robot, Model):
        if frames is None:
            raise InputError("a whole Model needs the frames that follow targets")
        return FramesPlant(robot, frames)
    return robot


class Follower:
    """The loop thread.

    Args:
        robot: A :class:`~kinverse.Robot` (its tool follows), a :class:`~kinverse.Model`
            with ``frames``, or a plant (:mod:`kinverse.viewer.plant`).
        q0: Start configuration (n,), within the limits.
        target: Start target pose (4, 4) of the first frame, or targets (k, 4, 4); the
            frames' poses at q0 when None.
        settings: Initial settings.
        frames: The Model's frames that follow targets.
    """

    def __init__(self, robot: Robot | Model | Plant, q0: ArrayLike, target: ArrayLike | None = None,
                 settings: LoopSettings | None = None, frames: tuple[str, ...] | None = None) -> None:
        self.plant = plant = plant_of(robot, frames)
        self.robot = plant.robot
        self.frames = plant.frames
        self._lock = threading.Lock()
        if settings is not None and not isinstance(settings, LoopSettings):
            raise SolverError(f"settings must be a kinverse.viewer.LoopSettings (or None), got {type(settings).__name__}; "
                              "build one, e.g. LoopSettings(law='pinv', gain=20.0)")
        self._settings = LoopSettings() if settings is None else settings
        self._step = plant.stepper(self._settings)
        given = plant.check_q(q0, "q0")
        q = np.clip(given, plant.lower, plant.upper)
        if not np.array_equal(q, given):
            raise InputError(f"q0 lies outside the joint limits of {plant.name!r}")
        self._q = q
        self._targets = plant.poses(q).copy()
        if target is not None:
            given = np.asarray(target, dtype=float)
            if given.shape == (4, 4):
                self._targets[0] = as_pose(given, "target")
            else:
                if given.shape != self._targets.shape:
                    raise InputError(f"targets must have shape {self._targets.shape}, got {given.shape}")
                self._targets = np.array([as_pose(T, "target") for T in given])
        self._time = 0.0
        self._steps = 0
        self._generation = 0
        self._status = "following"
        self._resting = False
        self._target_version = 0
        self._history: collections.deque[tuple[float, FloatArray, FloatArray, FloatArray]] = \
            collections.deque(maxlen=_HISTORY)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="kinverse-viewer-loop", daemon=True)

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
            q, targets, step, settings = self._q.copy(), self._targets.copy(), self._step, self._settings
        step(q, targets)
        self.plant.measure(q, targets, settings)

    @property
    def alive(self) -> bool:
        """True while the thread runs."""
        return self._thread.is_alive()

    def frame_index(self, frame: str | None) -> int:
        """The row of ``frame`` in the targets (the first frame for None).

        Raises:
            InputError: for a frame without a target (the message lists those with one).
        """
        if frame is None:
            return 0
        if frame not in self.frames:
            raise InputError(f"frame {frame!r} has no target; the frames with targets are {list(self.frames)}")
        return self.frames.index(frame)

    def set_target(self, T: ArrayLike, frame: str | None = None) -> None:
        """The pose (4, 4) the loop drives ``frame`` to (the first frame when None)."""
        pose = as_pose(T, "target")
        k = self.frame_index(frame)
        with self._lock:
            self._targets[k] = pose
            self._target_version += 1
            self._resting = False

    def set_q(self, q: ArrayLike, hold: bool = True) -> None:
        """Put the robot at q (n,) (clamped onto the limits); with ``hold`` the targets move to the frames."""
        q = np.clip(self.plant.check_q(q), self.plant.lower, self.plant.upper)
        targets = self.plant.poses(q).copy() if hold else None
        with self._lock:
            self._q = q.copy()
            if targets is not None:
                self._targets = targets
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
        step = self.plant.stepper(settings)
        q, targets = self.q, self.targets_array
        step(q, targets)  # compiled here, in the caller's thread, not in the loop's
        self.plant.measure(q, targets, settings)
        with self._lock:
            self._settings, self._step = settings, step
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
        """Current target (4, 4) of the first frame, a copy."""
        with self._lock:
            return self._targets[0].copy()

    @property
    def targets_array(self) -> FloatArray:
        """Current targets (k, 4, 4), a copy."""
        with self._lock:
            return self._targets.copy()

    @property
    def settings(self) -> LoopSettings:
        """The settings in force."""
        with self._lock:
            return self._settings

    def snapshot(self) -> Snapshot:
        """The state for the display."""
        with self._lock:
            rows = list(self._history)
            q, targets, settings = self._q.copy(), self._targets.copy(), self._settings
            t, steps, status = self._time, self._steps, self._status
        n, k = len(self.plant.joint_names), len(self.frames)
        if rows:
            history = (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
                       np.array([r[2] for r in rows]), np.array([r[3] for r in rows]))
        else:
            history = (np.zeros(0), np.zeros((0, k)), np.zeros((0, k)), np.zeros((0, n)))
        return Snapshot(q, targets, settings, t, steps, history, status)

    # ------------------------------------------------------------------ the thread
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
            q0, targets, step, settings = self._q, self._targets.copy(), self._step, self._settings
            generation, version, resting = self._generation, self._target_version, self._resting
        owed = min(owed + (now - last) / settings.dt, float(MAX_STEPS))
        if not settings.running or resting:
            return 0.0, now  # held, or at rest until the target, q or the settings change
        steps = int(owed)
        owed -= steps
        q, status, taken = q0.copy(), "following", 0
        try:
            while taken < steps:
                q = step(q, targets)
                taken += 1
                if taken % 64 == 0 and time.perf_counter() - now > 4 * TICK:
                    owed = 0.0  # a slow step (a large tree, a Python law): fall behind real time
                    break
            steps = taken
            if not np.all(np.isfinite(q)):
                raise FloatingPointError
        except (FloatingPointError, InputError):
            q, steps, status = q0.copy(), 0, "diverged: q left the finite numbers; the robot was put back"
        # At rest: the steps of this tick moved no joint by more than REST [rad or m].
        rest = steps > 0 and float(np.abs(q - q0).max()) <= REST
        position, orientation, norms = self.plant.measure(q, targets, settings)
        with self._lock:
            if generation != self._generation:
                return owed, now  # q or the law changed under the batch: drop it
            self._q = q
            self._steps += steps
            self._time += steps * settings.dt
            self._status = "at rest (waiting for the target to move)" if rest else status
            # A target set during the batch is not the one this tick rested at.
            self._resting = (rest or status != "following") and version == self._target_version
            self._history.append((self._time, position, orientation, norms))
        return owed, now
