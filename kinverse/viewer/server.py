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

from kinverse.exceptions import InputError, ModelError
from kinverse.model import robots
from kinverse.model.mjcf import read_mjcf
from kinverse.model.robot import Robot
from kinverse.model.tree import Model
from kinverse.transforms import matrix_to_quaternion, quaternion_to_matrix
from kinverse.viewer.controls import Panel
from kinverse.viewer.follow import Follower, LoopSettings
from kinverse.viewer.frames import LinkFrames, link_frames
from kinverse.viewer.meshes import Description, builtin_description, read_description
from kinverse.viewer.mjcf_visuals import body_names, mjcf_description
from kinverse.viewer.overlay import ReachOverlay
from kinverse.viewer.scene import RobotScene
from kinverse.viewer.session import Session, add_stage, open_server, stop_quietly
from kinverse.viewer.tree_frames import default_frames, model_frames

__all__ = ["Viewer", "load_model", "load_robot", "reach_of", "serve"]

FloatArray = NDArray[np.float64]

_PANEL_EVERY = 6  # panel refresh every 6 frames: 5 Hz


def load_robot(robot: Robot | str | os.PathLike[str], base_link: str | None = None,
               tip_link: str | None = None, file_root: str | os.PathLike[str] | None = None
               ) -> tuple[Robot, Description | None, str]:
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
        if text in robots.names():
            raise ModelError(f"{text!r} is a built-in robot, drawn whole: base_link and tip_link (--base-link, "
                             "--tip-link) choose a chain of a URDF or MJCF file")
        raise ModelError(f"{text!r} is neither a built-in robot (built-in robots are {robots.names()}) "
                         "nor a URDF or MJCF file")
    if _is_mjcf(text):
        built = Robot.from_mjcf(text, base_link, tip_link, file_root)
        description, _ = mjcf_description(text, tree=read_mjcf(text, file_root), file_root=file_root)
        return built, description, f"{built.name}: one chain of an MJCF model, with its geoms"
    built = Robot.from_urdf(text, base_link=base_link, tip_link=tip_link)
    description = read_description(text)
    return built, description, f"meshes from {description.source}"


def _load_tree(text: str, mjcf: bool, file_root: str | os.PathLike[str] | None = None) -> Model:
    """The whole model of a file; a floating root (URDF floating, MJCF free joint) floats."""
    def read(floating: bool) -> Model:
        return Model.from_mjcf(text, floating, file_root) if mjcf else Model.from_urdf(text, floating)
    try:
        return read(False)
    except ModelError as exc:
        if "floating=True" not in str(exc):
            raise
        return read(True)


def load_model(model: Model | str | os.PathLike[str], frames: tuple[str, ...] | None = None,
               file_root: str | os.PathLike[str] | None = None
               ) -> tuple[Model, LinkFrames, Description | None, tuple[str, ...], list[str]]:
    """A whole robot for the viewer: the model, its links, their visuals, the target frames, notes.

    Args:
        model: A :class:`~kinverse.Model` (drawn as capsules: it does not keep its file) or a
            URDF or MJCF file (drawn with its meshes and geoms).
        frames: The frames that get a target; :func:`~kinverse.viewer.tree_frames.default_frames`
            (the ends of the branches) when None.

    Raises:
        ModelError: for an unknown frame (URDFError, MJCFError for a bad file).
        InputError: for a repeated frame.
    """
    notes: list[str] = []
    description: Description | None = None
    links: list[str] | None = None
    if isinstance(model, Model):
        built = model
        notes.append(f"{built.name}: a Model keeps no file, so no meshes; drawn as capsules "
                     "(serve the URDF or MJCF file to see them)")
    else:
        text = os.fspath(model)
        mjcf = _is_mjcf(text)
        built = _load_tree(text, mjcf, file_root)
        if mjcf:
            description, compiled = mjcf_description(text, file_root=file_root)
            links = [b for b in body_names(compiled) if b in built.index]
            notes.append(f"{built.name}: geoms from the MJCF model as MuJoCo compiled it")
        else:
            description = read_description(text)
            notes.append(f"meshes from {description.source}")
    if built.floating:
        notes.append(f"{built.name}: a floating base (its six coordinates move the whole robot)")
    chosen = default_frames(built, links) if frames is None else tuple(frames)
    if frames is not None and not chosen:
        raise InputError("frames is empty: give at least one frame to drag, or None for the default")
    return built, model_frames(built, links), description, chosen, notes


def _is_mjcf(text: str) -> bool:
    """An MJCF file (``.xml`` or ``.mjcf``) or MJCF text (a ``<mujoco>`` root), not a URDF."""
    if text.lstrip().startswith("<"):
        return "<mujoco" in text[:4096]
    return text.lower().endswith((".xml", ".mjcf"))


def reach_of(robot: Robot | Model) -> float:
    """A length [m] to frame the robot with: the farthest frame from the origin at home."""
    home = np.array(robot.home, dtype=float)
    frames = robot.frames(home) if isinstance(robot, Robot) else robot.fk(home)
    return float(max(np.linalg.norm(frames[:, :3, 3], axis=1).max(), 0.1))


class Viewer(Session):
    """A running live viewer; make one with :func:`serve`.

    Attributes:
        url: The page to open, e.g. ``http://127.0.0.1:8080``.
        port: The port the server listens on.
        host: The address it is bound to.
        robot: The robot shown: a :class:`~kinverse.Robot` (one target, at its tool) or a
            whole :class:`~kinverse.Model` (a target per frame of :attr:`frames`).
        frames: The frames with a target gizmo.
        scene: Its drawing.
        follower: The loop thread.
        panel: The GUI.
        gizmos: Frame -> its target gizmo.
        reach: The reachability overlay, or None.
        notes: What the panel says about the meshes (the host, the map).
    """

    def __init__(self, server: Any, robot: Robot | Model, scene: RobotScene, follower: Follower, panel: Panel,
                 host: str, notes: list[str], reach: ReachOverlay | None = None) -> None:
        super().__init__(server, host, notes)
        self.robot = robot
        self.frames = follower.frames
        self.scene = scene
        self.follower = follower
        self.panel = panel
        self.reach = reach
        self._gizmo_version = 0
        self._pushed_version = -1
        self._shown_q: FloatArray | None = None
        self._lock = threading.Lock()
        scale = (0.15 if len(self.frames) == 1 else 0.08) * reach_of(robot) + 0.05
        self.gizmos = {frame: server.scene.add_transform_controls(f"/target/{k}", scale=scale, depth_test=False)
                       for k, frame in enumerate(self.frames)}
        self.gizmo = self.gizmos[self.frames[0]]
        self._place_gizmos(follower.targets_array)
        for frame, gizmo in self.gizmos.items():
            self._wire(frame, gizmo)
        follower.start()
        self._start()

    def _wire(self, frame: str, gizmo: Any) -> None:
        @gizmo.on_update
        def _(event: Any) -> None:
            pose = np.eye(4)
            pose[:3, :3] = quaternion_to_matrix(np.asarray(gizmo.wxyz, dtype=float))
            pose[:3, 3] = np.asarray(gizmo.position, dtype=float)
            self.follower.set_target(pose, frame)

    # ------------------------------------------------------------------ the user's side
    @property
    def q(self) -> FloatArray:
        """The robot's current coordinates (n,) (a copy)."""
        return self.follower.q

    @property
    def target(self) -> FloatArray:
        """The current target pose (4, 4) of the first frame (a copy)."""
        return self.follower.target

    @property
    def targets(self) -> dict[str, FloatArray]:
        """Frame -> its current target pose (4, 4) (copies)."""
        return dict(zip(self.frames, self.follower.targets_array))

    def set_target(self, T: ArrayLike, frame: str | None = None) -> None:
        """Move the target (and its gizmo) of ``frame`` (the first when None) to pose T (4, 4).

        Raises:
            InputError: for a pose that is not a rigid transform, or a frame without a target.
        """
        self.follower.set_target(T, frame)
        with self._lock:
            self._gizmo_version += 1

    def set_q(self, q: ArrayLike) -> None:
        """Put the robot at q (n,), the targets at their frames."""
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
        """What the panel's "solve" button does: IK to the target(s), then jump there."""
        return self.panel.solve_to_target()

    def __repr__(self) -> str:
        return f"Viewer({self.robot.name!r}, url={self.url!r}, {'closed' if self.closed else 'running'})"

    # ------------------------------------------------------------------ the display thread
    def _place_gizmos(self, targets: FloatArray) -> None:
        for gizmo, T in zip(self.gizmos.values(), targets):
            gizmo.wxyz = matrix_to_quaternion(T[:3, :3])
            gizmo.position = T[:3, 3]

    def _frame(self, index: int) -> None:
        snap = self.follower.snapshot()
        with self._lock:
            push = self._gizmo_version != self._pushed_version
            self._pushed_version = self._gizmo_version
        if push:
            self._place_gizmos(snap.targets)
        if self._shown_q is None or not np.array_equal(self._shown_q, snap.q):
            self.scene.set_q(snap.q)
            self._shown_q = snap.q
        if index % _PANEL_EVERY == 0:
            self.scene.highlight(self.panel.refresh(snap))

    def _stop_work(self) -> None:
        self.follower.stop(30.0)


def _wants_tree(robot_or_model: object, base_link: str | None, tip_link: str | None,
                frames: tuple[str, ...] | None) -> bool:
    """A whole robot: a Model, frames asked for, or a file with no chain named."""
    if frames is not None and (base_link is not None or tip_link is not None):
        raise InputError("give frames (a target per frame of the whole robot) or base_link/tip_link "
                         "(one serial chain), not both")
    if isinstance(robot_or_model, Model):
        return True
    if isinstance(robot_or_model, Robot) or not isinstance(robot_or_model, (str, os.PathLike)):
        if frames is not None:
            raise InputError("frames need a whole robot: a kinverse.Model or a URDF or MJCF file")
        return False
    text = os.fspath(robot_or_model)
    if text in robots.names() and base_link is None and tip_link is None:
        if frames is not None:
            raise InputError(f"{text!r} is a built-in serial chain with one tool; frames need a URDF or MJCF file")
        return False
    return base_link is None and tip_link is None and (os.path.isfile(text) or text.lstrip().startswith("<"))


def serve(robot_or_model: Robot | Model | str | os.PathLike[str], port: int | None = None, block: bool = True,
          host: str = "127.0.0.1", *, base_link: str | None = None, tip_link: str | None = None,
          frames: list[str] | tuple[str, ...] | None = None, q0: ArrayLike | None = None,
          settings: LoopSettings | None = None, reach: str | os.PathLike[str] | None = None,
          file_root: str | os.PathLike[str] | None = None) -> Viewer:
    """Serve the interactive viewer of a robot in the browser (viser).

    Drag a target gizmo and kinverse's closed loop follows it; the panel sets the law (any
    registered law: :func:`kinverse.clik.laws.names`), k, eps and T, shows the gain bound,
    the tracking error, the column norms and the singularity report, and has joint sliders
    and a "solve" button.

    Args:
        robot_or_model: A :class:`~kinverse.Robot` or a built-in robot's name (a serial
            chain: one target at its tool); a :class:`~kinverse.Model`, or a URDF or MJCF
            file without ``base_link``/``tip_link`` (the whole robot: every link drawn, a
            target per frame of ``frames``); a file with ``tip_link`` for one chain of it.
            URDF meshes and MJCF geoms are drawn; a built-in robot with the meshes of the
            package its kinematics came from when that package is installed.
        port: TCP port; a free one when None.
        block: Serve until Ctrl-C (then close) before returning.
        host: Address to bind; loopback by default. Any other address lets other machines
            steer the viewer, and warns.
        base_link: Base link of one chain of a URDF or MJCF file.
        tip_link: Tool link of one chain of a URDF or MJCF file.
        frames: The whole robot's frames that get a target; the ends of its branches
            (:func:`~kinverse.viewer.tree_frames.default_frames`) when None.
        q0: Start configuration (n,) within the limits; the robot's home when None.
        settings: Initial loop settings.
        reach: A reachability map's store to overlay (``kinverse reach --store``).
        file_root: MJCF: the folder its files must lie inside (as :meth:`kinverse.Model.from_mjcf`).

    Returns:
        The :class:`Viewer` handle (closed when ``block`` is True).

    Raises:
        MissingDependencyError: without the ``viewer`` extra (viser, trimesh).
        InputError: for a port that is taken or out of range, a bad q0 or map store, frames
            with a chain.
        ModelError: for an unknown robot or frame; URDFError, MJCFError for a bad file.
    """
    wanted = None if frames is None else (frames,) if isinstance(frames, str) else tuple(frames)
    if _wants_tree(robot_or_model, base_link, tip_link, wanted):
        model, link_poses, description, chosen, notes = load_model(robot_or_model, wanted,  # type: ignore[arg-type]
                                                                   file_root)
        robot: Robot | Model = model
        follower = Follower(model, model.home if q0 is None else q0, settings=settings, frames=chosen)
    else:
        robot, description, note = load_robot(robot_or_model, base_link, tip_link, file_root)  # type: ignore[arg-type]
        notes = [note]
        start: ArrayLike = np.array(robot.home, dtype=float) if q0 is None else q0  # home is set by Robot
        follower = Follower(robot, start, settings=settings)
        try:
            link_poses = link_frames(robot, description)
        except ModelError as exc:  # a robot named like a built-in one but with other links
            notes.append(f"{exc}; drawn as capsules")
            description, link_poses = None, link_frames(robot)
    server = open_server(host, port, notes)
    try:
        overlay = None if reach is None else ReachOverlay(server, reach, robot.name)
        if overlay is not None:
            notes.append(overlay.note)
        scene = RobotScene(server, link_poses, description)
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
