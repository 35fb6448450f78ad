"""The live viewer: :func:`serve` and the :class:`Viewer` handle it returns.

Three threads, none waiting on another's work:

- viser's server thread (its event loop) talks to the browsers; messages to a client are
  queued, so a slow or vanished browser delays only its own updates;
- the loop thread (:class:`~kinverse.viewer.follow.Follower`) steps kinverse's closed
  loop at the sampling time T;
- the display thread (:class:`~kinverse.viewer.session.Session`) copies the loop's state
  at screen rate, poses the robot and the target gizmo, and refreshes the panel five times
  a second.

A browser that closes and comes back gets the scene replayed by viser; the loop never
notices.
"""

from __future__ import annotations

import os
import threading
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import ModelError
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.transforms import matrix_to_quaternion, quaternion_to_matrix
from kinverse.viewer.controls import Panel
from kinverse.viewer.follow import Follower, LoopSettings
from kinverse.viewer.frames import link_frames
from kinverse.viewer.meshes import Description, builtin_description, read_description
from kinverse.viewer.overlay import ReachOverlay
from kinverse.viewer.scene import RobotScene
from kinverse.viewer.session import Session, add_stage, open_server, stop_quietly

__all__ = ["Viewer", "load_robot", "reach_of", "serve"]

FloatArray = NDArray[np.float64]

_PANEL_EVERY = 6  # panel refresh every 6 frames: 5 Hz


def load_robot(robot: Robot | str | os.PathLike[str], base_link: str | None = None,
               tip_link: str | None = None) -> tuple[Robot, Description | None, str]:
    """A robot and its visuals from a Robot, a built-in name, a URDF or an MJCF file.

    Returns:
        ``(robot, description or None, note)``; the note says where the meshes come from.

    Raises:
        ModelError: for a name that is neither a built-in robot (the message lists them)
            nor a file.
        URDFError: for a URDF that cannot be read or has no such chain.
    """
    if isinstance(robot, Robot):
        if robot.name in robots.names() and robot.base_link:
            description, note = builtin_description(robot.name)
            return robot, description, note
        return robot, None, f"{robot.name}: no visuals given; drawn as capsules"
    if not isinstance(robot, (str, os.PathLike)):
        raise ModelError(f"the viewer takes a Robot, a built-in robot's name or a URDF file, got {type(robot).__name__}")
    text = os.fspath(robot)
    if text in robots.names() and base_link is None and tip_link is None:
        built = robots.load(text)
        if built.base_link:
            description, note = builtin_description(text)
            return built, description, note
        return built, None, f"{text}: a kinematic model without meshes; drawn as capsules"
    if not (os.path.isfile(text) or text.lstrip().startswith("<")):
        raise ModelError(f"{text!r} is neither a built-in robot (built-in robots are {robots.names()}) "
                         "nor a URDF file")
    if _is_mjcf(text):
        built = Robot.from_mjcf(text, base_link=base_link, tip_link=tip_link)
        return built, None, f"{built.name}: MJCF geometry is not drawn yet; drawn as capsules"
    built = Robot.from_urdf(text, base_link=base_link, tip_link=tip_link)
    description = read_description(text)
    return built, description, f"meshes from {description.source}"


def _is_mjcf(text: str) -> bool:
    """An MJCF file (``.xml`` or ``.mjcf``) or MJCF text (a ``<mujoco>`` root), not a URDF."""
    if text.lstrip().startswith("<"):
        return "<mujoco" in text[:4096]
    return text.lower().endswith((".xml", ".mjcf"))


def reach_of(robot: Robot) -> float:
    """A length [m] to frame the robot with: the farthest joint frame from the base at home."""
    frames = robot.frames(np.array(robot.home, dtype=float))
    return float(max(np.linalg.norm(frames[:, :3, 3], axis=1).max(), 0.1))


class Viewer(Session):
    """A running live viewer; make one with :func:`serve`.

    Attributes:
        url: The page to open, e.g. ``http://127.0.0.1:8080``.
        port: The port the server listens on.
        host: The address it is bound to.
        robot: The robot shown.
        scene: Its drawing.
        follower: The loop thread.
        panel: The GUI.
        reach: The reachability overlay, or None.
        notes: What the panel says about the meshes (the host, the map).
    """

    def __init__(self, server: Any, robot: Robot, scene: RobotScene, follower: Follower, panel: Panel,
                 host: str, notes: list[str], reach: ReachOverlay | None = None) -> None:
        super().__init__(server, host, notes)
        self.robot = robot
        self.scene = scene
        self.follower = follower
        self.panel = panel
        self.reach = reach
        self._gizmo_version = 0
        self._pushed_version = -1
        self._shown_q: FloatArray | None = None
        self._lock = threading.Lock()
        self.gizmo = server.scene.add_transform_controls("/target", scale=0.15 * reach_of(robot) + 0.05,
                                                         depth_test=False)
        self._place_gizmo(follower.target)

        @self.gizmo.on_update
        def _(event: Any) -> None:
            pose = np.eye(4)
            pose[:3, :3] = quaternion_to_matrix(np.asarray(self.gizmo.wxyz, dtype=float))
            pose[:3, 3] = np.asarray(self.gizmo.position, dtype=float)
            self.follower.set_target(pose)

        follower.start()
        self._start()

    # ------------------------------------------------------------------ the user's side
    @property
    def q(self) -> FloatArray:
        """The arm's current joint values (n,) (a copy)."""
        return self.follower.q

    @property
    def target(self) -> FloatArray:
        """The current target pose (4, 4) (a copy)."""
        return self.follower.target

    def set_target(self, T: ArrayLike) -> None:
        """Move the target (and its gizmo) to pose T (4, 4); the loop follows it.

        Raises:
            InputError: for a pose that is not a rigid transform.
        """
        self.follower.set_target(T)
        with self._lock:
            self._gizmo_version += 1

    def set_q(self, q: ArrayLike) -> None:
        """Put the arm at q (n,), the target at its tool."""
        self.follower.set_q(q, hold=True)
        with self._lock:
            self._gizmo_version += 1

    def configure(self, **settings: object) -> LoopSettings:
        """Change the loop's settings (fields of :class:`~kinverse.viewer.follow.LoopSettings`).

        Raises:
            SolverError: for a bad value (the old settings stay).
        """
        return self.follower.update(**settings)

    def solve(self) -> bool:
        """What the panel's "solve" button does: positional IK to the target, then jump there."""
        return self.panel.solve_to_target()

    def __repr__(self) -> str:
        return f"Viewer({self.robot.name!r}, url={self.url!r}, {'closed' if self.closed else 'running'})"

    # ------------------------------------------------------------------ the display thread
    def _place_gizmo(self, T: FloatArray) -> None:
        self.gizmo.wxyz = matrix_to_quaternion(T[:3, :3])
        self.gizmo.position = T[:3, 3]

    def _frame(self, index: int) -> None:
        snap = self.follower.snapshot()
        with self._lock:
            push = self._gizmo_version != self._pushed_version
            self._pushed_version = self._gizmo_version
        if push:
            self._place_gizmo(snap.target)
        if self._shown_q is None or not np.array_equal(self._shown_q, snap.q):
            self.scene.set_q(snap.q)
            self._shown_q = snap.q
        if index % _PANEL_EVERY == 0:
            self.scene.highlight(self.panel.refresh(snap))

    def _stop_work(self) -> None:
        self.follower.stop(30.0)


def serve(robot_or_model: Robot | str | os.PathLike[str], port: int | None = None, block: bool = True,
          host: str = "127.0.0.1", *, base_link: str | None = None, tip_link: str | None = None,
          q0: ArrayLike | None = None, settings: LoopSettings | None = None,
          reach: str | os.PathLike[str] | None = None) -> Viewer:
    """Serve the interactive viewer of a robot in the browser (viser).

    Drag the target gizmo and kinverse's closed loop follows it; the panel sets the law
    (robust transpose, transpose, pseudo-inverse, DLS), k, eps and T, shows the gain bound,
    the tracking error, the column norms and the singularity report, and has joint
    sliders and a "solve" button.

    Args:
        robot_or_model: A :class:`~kinverse.Robot`, a built-in robot's name or a URDF
            file. A built-in robot is drawn with the meshes of the package its
            kinematics came from when that package is installed; a URDF with its own
            meshes; anything else as capsules.
        port: TCP port; a free one when None.
        block: Serve until Ctrl-C (then close) before returning.
        host: Address to bind; loopback by default. Any other address lets other machines
            steer the viewer, and warns.
        base_link: Base link for a URDF file.
        tip_link: Tool link for a URDF file.
        q0: Start configuration (n,) within the limits; the robot's home when None.
        settings: Initial loop settings.
        reach: A reachability map's store to overlay (``kinverse reach --store``).

    Returns:
        The :class:`Viewer` handle (closed when ``block`` is True).

    Raises:
        MissingDependencyError: without the ``viewer`` extra (viser, trimesh).
        InputError: for a port that is taken or out of range, a bad q0 or map store.
        ModelError: for an unknown robot; URDFError for a bad URDF.
    """
    robot, description, note = load_robot(robot_or_model, base_link, tip_link)
    start: ArrayLike = np.array(robot.home, dtype=float) if q0 is None else q0
    follower = Follower(robot, start, settings=settings)
    notes = [note]
    server = open_server(host, port, notes)
    try:
        overlay = None if reach is None else ReachOverlay(server, reach, robot.name)
        if overlay is not None:
            notes.append(overlay.note)
        try:
            frames = link_frames(robot, description)
        except ModelError as exc:  # a robot named like a built-in one but with other links
            notes.append(f"{exc}; drawn as capsules")
            description, frames = None, link_frames(robot)
        scene = RobotScene(server, frames, description)
        notes.extend(scene.notes)
        add_stage(server, reach_of(robot))
        panel = Panel(server, follower, notes, overlay)
        # Compile (or load from numba's cache) every kernel the threads call, before they start.
        follower.warm_up()
        panel.refresh(follower.snapshot())
        scene.set_q(follower.q)
        viewer = Viewer(server, robot, scene, follower, panel, host, notes, overlay)
    except BaseException:
        follower.stop()
        stop_quietly(server)
        raise
    if block:
        viewer.wait()
    return viewer
