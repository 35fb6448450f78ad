"""The viewer's server: :func:`serve` and the handle it returns.

Three threads, none waiting on another's work:

- viser's server thread (its event loop) talks to the browsers; messages to a client are
  queued, so a slow or vanished browser delays only its own updates;
- the loop thread (:class:`~kinverse.viewer.follow.Follower`) steps kinverse's closed
  loop at the sampling time T;
- the display thread copies the loop's state at screen rate (:data:`FRAME`), poses the
  robot and the target gizmo, and refreshes the panel a few times a second.

A browser that closes and comes back gets the scene replayed by viser; the loop never
notices. :meth:`Viewer.close` stops the display and loop threads, then viser, and
returns when the port is free.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import os
import socket
import sys
import threading
import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.exceptions import InputError, ModelError, require
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.transforms import matrix_to_quaternion, quaternion_to_matrix
from kinverse.viewer.controls import Panel
from kinverse.viewer.follow import Follower, LoopSettings
from kinverse.viewer.frames import link_frames
from kinverse.viewer.meshes import Description, builtin_description, read_description
from kinverse.viewer.scene import RobotScene

if TYPE_CHECKING:
    from typing_extensions import Self

__all__ = ["FRAME", "Viewer", "is_loopback", "load_robot", "serve"]

FloatArray = NDArray[np.float64]

#: Period of the display thread [s] (screen rate, 30 Hz).
FRAME = 1.0 / 30.0
_PANEL_EVERY = 6  # panel refresh every 6 frames: 5 Hz


def is_loopback(host: str) -> bool:
    """True for an address only this machine can reach (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def load_robot(robot: Robot | str | os.PathLike[str], base_link: str | None = None,
               tip_link: str | None = None) -> tuple[Robot, Description | None, str]:
    """A robot and its visuals from a Robot, a built-in name or a URDF file.

    Returns:
        ``(robot, description or None, note)``; the note says where the meshes come from.

    Raises:
        ModelError: for an unknown name (the message lists the built-in robots).
        URDFError: for a URDF that cannot be read or has no such chain.
    """
    if isinstance(robot, Robot):
        if robot.name in robots.names() and robot.base_link:
            description, note = builtin_description(robot.name)
            return robot, description, note
        return robot, None, f"{robot.name}: no visuals given; drawn as capsules"
    text = os.fspath(robot)
    if isinstance(text, str) and text in robots.names() and base_link is None and tip_link is None:
        built = robots.load(text)
        description, note = builtin_description(text) if built.base_link else (None, f"{text}: drawn as capsules")
        return built, description, note
    if not (os.path.exists(text) or str(text).lstrip().startswith("<")):
        raise ModelError(f"{text!r} is neither a built-in robot (built-in robots are {robots.names()}) nor a URDF file")
    built = Robot.from_urdf(text, base_link=base_link, tip_link=tip_link)
    description = read_description(text)
    return built, description, f"meshes from {description.source}"


class Viewer:
    """A running viewer; make one with :func:`serve`.

    Attributes:
        url: The page to open, e.g. ``http://127.0.0.1:8080``.
        port: The port the server listens on.
        host: The address it is bound to.
        robot: The robot shown.
        notes: What the panel says about the meshes (and the host).
    """

    def __init__(self, server: Any, robot: Robot, scene: RobotScene, follower: Follower, panel: Panel,
                 host: str, notes: list[str]) -> None:
        self._server = server
        self.robot = robot
        self.scene = scene
        self.follower = follower
        self.panel = panel
        self.host = host
        self.port = int(server.get_port())
        shown = f"[{host}]" if ":" in host else host
        self.url = f"http://{shown}:{self.port}"
        self.notes = notes
        self._closed = threading.Event()
        self._gizmo_version = 0
        self._pushed_version = -1
        self._lock = threading.Lock()
        self.gizmo = server.scene.add_transform_controls("/target", scale=0.15 * _reach(robot) + 0.05,
                                                         depth_test=False)
        self._place_gizmo(follower.target)

        @self.gizmo.on_update
        def _(event: Any) -> None:
            pose = np.eye(4)
            pose[:3, :3] = quaternion_to_matrix(np.asarray(self.gizmo.wxyz, dtype=float))
            pose[:3, 3] = np.asarray(self.gizmo.position, dtype=float)
            self.follower.set_target(pose)

        self._display = threading.Thread(target=self._show, name="kinverse-viewer-display", daemon=True)
        follower.start()
        self._display.start()

    # ------------------------------------------------------------------ the user's side
    @property
    def q(self) -> FloatArray:
        """The arm's current joint values (n,) (a copy)."""
        return self.follower.q

    @property
    def target(self) -> FloatArray:
        """The current target pose (4, 4) (a copy)."""
        return self.follower.target

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed.is_set()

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
        """Change the loop's settings (fields of :class:`~kinverse.viewer.follow.LoopSettings`)."""
        return self.follower.update(**settings)

    def solve(self) -> bool:
        """What the panel's "solve" button does: positional IK to the target, then jump there."""
        return self.panel.solve_to_target()

    def wait(self) -> None:
        """Block until :meth:`close` or Ctrl-C (which closes)."""
        try:
            while not self._closed.wait(0.25):
                pass
        except KeyboardInterrupt:
            self.close()

    def close(self) -> None:
        """Stop the threads and the server; the port is free when this returns. Idempotent."""
        if self._closed.is_set():
            return
        self._closed.set()
        self._display.join(30.0)
        self.follower.stop(30.0)
        _stop_quietly(self._server)
        _wait_port_free(self.host, self.port)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.robot.name!r}, url={self.url!r}, {'closed' if self.closed else 'running'})"

    # ------------------------------------------------------------------ the display thread
    def _place_gizmo(self, T: FloatArray) -> None:
        self.gizmo.wxyz = matrix_to_quaternion(T[:3, :3])
        self.gizmo.position = T[:3, 3]

    def _show(self) -> None:
        frame, shown_q, complained = 0, None, False
        while not self._closed.wait(FRAME):
            try:
                snap = self.follower.snapshot()
                with self._lock:
                    push = self._gizmo_version != self._pushed_version
                    self._pushed_version = self._gizmo_version
                if push:
                    self._place_gizmo(snap.target)
                if shown_q is None or not np.array_equal(shown_q, snap.q):
                    self.scene.set_q(snap.q)
                    shown_q = snap.q
                if frame % _PANEL_EVERY == 0:
                    self.scene.highlight(self.panel.refresh(snap))
                frame += 1
            except Exception as exc:  # noqa: BLE001  # the display must outlive a bad frame; say it once
                if not complained:
                    print(f"kinverse viewer: display error {type(exc).__name__}: {exc}", file=sys.stderr)
                    complained = True


def _reach(robot: Robot) -> float:
    frames = robot.frames(np.array(robot.home, dtype=float))
    return float(max(np.linalg.norm(frames[:, :3, 3], axis=1).max(), 0.1))


def _stop_quietly(server: Any) -> None:
    """Stop viser without its "Server stopped" line (it joins its thread, so the line falls inside)."""
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def _wait_port_free(host: str, port: int, timeout: float = 5.0) -> None:
    """Return once ``port`` can be bound again on ``host`` (or after ``timeout`` [s])."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # closed browser sockets may linger
            try:
                probe.bind((host, port))
                return
            except OSError:
                pass
        time.sleep(0.05)


def serve(robot_or_model: Robot | str | os.PathLike[str], port: int | None = None, block: bool = True,
          host: str = "127.0.0.1", *, base_link: str | None = None, tip_link: str | None = None,
          q0: ArrayLike | None = None, settings: LoopSettings | None = None) -> Viewer:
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
        q0: Start configuration (n,); the robot's home when None.
        settings: Initial loop settings.

    Returns:
        The :class:`Viewer` handle (closed when ``block`` is True).

    Raises:
        MissingDependencyError: without the ``viewer`` extra (viser, trimesh).
        InputError: for a port that is taken or out of range, or a bad q0.
        ModelError: for an unknown robot; URDFError for a bad URDF.
    """
    viser = require("viser", "viewer")
    require("trimesh", "viewer")
    if port is not None and (isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536):
        raise InputError(f"port must be an integer in 1..65535 or None, got {port!r}")
    if not isinstance(host, str) or not host:
        raise InputError(f"host must be an address, got {host!r}")
    robot, description, note = load_robot(robot_or_model, base_link, tip_link)
    notes = [note]
    if not is_loopback(host):
        message = (f"the viewer listens on {host}, not on loopback: anyone who can reach this machine "
                   "can see and steer it")
        warnings.warn(message, stacklevel=2)
        notes.append(message)
    start: ArrayLike = np.array(robot.home, dtype=float) if q0 is None else q0
    follower = Follower(robot, start, settings=settings)
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own banner; the CLI prints the URL
        server = viser.ViserServer(host=host, port=0 if port is None else port, verbose=False)  # type: ignore[attr-defined]
    try:
        # The share button would send the scene through a relay on the internet: not here.
        server.gui.configure_theme(show_share_button=False, control_width="large")
        if port is not None and server.get_port() != port:
            raise InputError(f"port {port} is taken; choose another, or leave the port out for a free one")
        frames = link_frames(robot, description)
        scene = RobotScene(server, frames, description)
        notes.extend(scene.notes)
        reach = _reach(robot)
        server.scene.add_grid("/ground", width=4 * reach, height=4 * reach, cell_size=0.1)
        server.initial_camera.position = (1.1 * reach, -1.3 * reach, 0.9 * reach)
        server.initial_camera.look_at = (0.0, 0.0, 0.4 * reach)
        panel = Panel(server, follower, notes)
        # Compile (or load from numba's cache) every kernel the threads call, before they start.
        follower.warm_up()
        panel.refresh(follower.snapshot())
        scene.set_q(follower.q)
        viewer = Viewer(server, robot, scene, follower, panel, host, notes)
    except BaseException:
        follower.stop()
        _stop_quietly(server)
        raise
    if block:
        viewer.wait()
    return viewer
