"""Replays: a ``kinverse track`` run, or the paper's two sets side by side, on a timeline.

- A ``kinverse track --out DIR`` folder holds ``q.csv`` (t, the joint values, their rates,
  desired and actual tool positions, the error norm) and ``summary.json`` (the robot's
  name, the controller, ...). The replay shows the arm along the run with the desired path
  and the tool's trace. A run of several frames of a whole robot (``kinverse track FILE
  --frame A --frame B``) is replayed on the whole robot (its file given too), with the first
  frame's path drawn and the largest of the frames' errors plotted.
- A ``kinverse paper`` folder holds the settings in ``summary.json`` but no joint
  trajectories (figures and tables only); the replay runs the paper's two sets again with
  those settings (a fraction of a second) and shows each set's plain and robust arms
  together, the plain one ghosted, set 1 and set 2 side by side.

The display thread advances the timeline at the chosen speed; the panel has play/pause, a
time slider and the error plot of every arm.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import pathlib
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse import paper
from kinverse.exceptions import InputError
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.model.tree import Model
from kinverse.viewer.frames import LinkFrames, link_frames
from kinverse.viewer.overlay import ReachOverlay
from kinverse.viewer.scene import CAPSULE_COLOR, RobotScene
from kinverse.viewer.server import load_model, load_robot, reach_of
from kinverse.viewer.session import Session, add_stage, open_server, stop_quietly

__all__ = ["MAX_RUN_BYTES", "Replay", "Track", "read_paper_folder", "read_track_folder", "replay"]

FloatArray = NDArray[np.float64]

#: Largest q.csv or summary.json read [bytes].
MAX_RUN_BYTES = 512 * 1024 * 1024
ROBUST_COLOR = (40, 110, 220)
_GHOST = 0.35


@dataclass(frozen=True, eq=False)
class Track:
    """One arm's run on the timeline.

    Attributes:
        label: What the panel calls it.
        robot: The robot (a whole Model for a run of several frames).
        t: Times (N,) [s].
        q: Joint values (N, n).
        desired: Desired tool positions (N, 3) [m].
        error: Error norm (N,) [m].
        offset: Where the arm stands in the scene (3,) [m].
        ghost: Drawn see-through.
    """

    label: str
    robot: Robot | Model
    t: FloatArray
    q: FloatArray
    desired: FloatArray
    error: FloatArray
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ghost: bool = False

    def at(self, time_s: float) -> FloatArray:
        """q (n,) at time ``time_s`` [s] (the last sample at or before it)."""
        k = int(np.clip(np.searchsorted(self.t, time_s, side="right") - 1, 0, self.t.size - 1))
        return self.q[k]


def _read_text(path: pathlib.Path) -> str:
    if not path.is_file():
        raise InputError(f"{path} is missing or not a regular file")
    if path.stat().st_size > MAX_RUN_BYTES:
        raise InputError(f"{path} is above the limit of {MAX_RUN_BYTES} bytes")
    with open(path, encoding="utf-8", errors="strict") as handle:
        try:
            return handle.read(MAX_RUN_BYTES + 1)
        except UnicodeDecodeError as exc:
            raise InputError(f"{path} is not UTF-8 text: {exc}") from None


def _summary(folder: pathlib.Path) -> dict[str, Any]:
    try:
        data = json.loads(_read_text(folder / "summary.json"))
    except json.JSONDecodeError as exc:
        raise InputError(f"{folder / 'summary.json'} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"{folder / 'summary.json'} does not hold a JSON object")
    return data


def run_frames(folder: str | os.PathLike[str]) -> list[str] | None:
    """The frames of a ``kinverse track --frame`` run of a whole robot, or None for a chain's run."""
    frames = _summary(pathlib.Path(folder)).get("frames")
    if frames is None:
        return None
    if not isinstance(frames, list) or not frames or not all(isinstance(f, str) for f in frames):
        raise InputError(f"{pathlib.Path(folder) / 'summary.json'}: 'frames' is not a list of frame names")
    return frames


def read_track_folder(folder: str | os.PathLike[str], robot: Robot | Model | None = None) -> Track:
    """The run a ``kinverse track --out`` folder holds.

    Args:
        folder: The folder.
        robot: The robot it ran; by default the built-in robot ``summary.json`` names. A run
            of several frames needs the whole :class:`~kinverse.Model`.

    Raises:
        InputError: for a missing or malformed file, or joints that do not match the robot.
    """
    folder = pathlib.Path(folder)
    summary = _summary(folder)
    frames = run_frames(folder)
    if frames is not None and not isinstance(robot, Model):
        raise InputError(f"{folder} is a run of frames {frames} of a whole robot; give its URDF or MJCF file too")
    if robot is None:
        name = summary.get("robot")
        if not isinstance(name, str) or name not in robots.names():
            raise InputError(f"{folder} ran robot {name!r}, which is not built in; give the robot (its URDF) too")
        robot = robots.load(name)
    rows = list(csv.reader(io.StringIO(_read_text(folder / "q.csv"))))
    if len(rows) < 2:
        raise InputError(f"{folder / 'q.csv'} has no samples")
    header = rows[0]
    columns = {name: i for i, name in enumerate(header)}
    tail = ["x_desired", "y_desired", "z_desired", "error_norm"] if frames is None else \
        [f"{axis}_desired_{frames[0]}" for axis in "xyz"] + [f"error_{f}" for f in frames]
    wanted = ["t", *(f"q_{n}" for n in robot.joint_names), *tail]
    missing = [w for w in wanted if w not in columns]
    if missing:
        raise InputError(f"{folder / 'q.csv'} lacks columns {missing[:6]} for robot {robot.name!r} "
                         f"(joints {list(robot.joint_names)})")
    try:
        table = np.array([[float(row[columns[w]]) for w in wanted] for row in rows[1:] if row], dtype=float)
    except (ValueError, IndexError) as exc:
        raise InputError(f"{folder / 'q.csv'}: a row is not {len(header)} numbers ({exc})") from None
    if not np.all(np.isfinite(table)) or np.any(np.diff(table[:, 0]) < 0):
        raise InputError(f"{folder / 'q.csv'} has non-finite values or times that go back")
    n = robot.dof
    label = f"{robot.name}, {summary.get('controller', 'run')} (gain {summary.get('gain', '?')})"
    return Track(label, robot, table[:, 0], table[:, 1:1 + n], table[:, 1 + n:4 + n], table[:, 4 + n:].max(axis=1))


def read_paper_folder(folder: str | os.PathLike[str]) -> list[Track]:
    """The paper's two sets, run again with the settings a ``kinverse paper`` folder records.

    Set 1 stands at y = -0.8 m, set 2 at y = +0.8 m; in each the plain scheme is ghosted.

    Raises:
        InputError: for a folder without the paper's summary, or settings it refuses.
    """
    folder = pathlib.Path(folder)
    summary = _summary(folder)
    recorded = summary.get("settings")
    if not isinstance(recorded, dict):
        raise InputError(f"{folder / 'summary.json'} has no 'settings': not a kinverse paper folder")
    known = {f.name for f in dataclasses.fields(paper.Settings)}
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in recorded.items() if k in known}
    values.update(sweep=False, context=False)
    try:
        report = paper.run(paper.Settings(**values), show_progress=False)
    except TypeError as exc:
        raise InputError(f"{folder / 'summary.json'}: settings the paper does not take ({exc})") from None
    tracks = []
    for set_name, y in (("set1", -0.8), ("set2", 0.8)):
        runs = [r for r in report.runs if r.set == set_name]
        for r in runs:
            robust = "robust=True" in r.controller
            result = r.result
            tracks.append(Track(f"{set_name} {'robust' if robust else 'plain'} (peak error {r.max_error * 1e3:.1f} mm)",
                                result.robot, np.asarray(result.t), np.asarray(result.q),
                                np.asarray(result.desired_poses)[:, :3, 3], np.asarray(result.error_norm),
                                (0.0, y, 0.0), ghost=not robust))
    return tracks


def _polyline(points: FloatArray, most: int = 400) -> FloatArray:
    step = max(1, points.shape[0] // most)
    p = points[::step]
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


class Replay(Session):
    """A running replay; make one with :func:`replay`.

    Attributes:
        tracks: The arms on the timeline.
        scenes: Their drawings, in the same order.
        duration: The longest run [s].
    """

    def __init__(self, server: Any, tracks: list[Track], scenes: list[RobotScene], host: str, notes: list[str]) -> None:
        super().__init__(server, host, notes)
        self.tracks, self.scenes = tracks, scenes
        self.duration = max(float(tr.t[-1]) for tr in tracks)
        self._time, self._speed, self._playing = 0.0, 1.0, True
        self._shown = -1.0
        self._last = time.perf_counter()
        gui = server.gui
        gui.add_markdown("**kinverse** replay")
        gui.add_markdown("\n\n".join(f"_{line}_" for line in notes))
        self.play_button = gui.add_button("pause")
        self.slider = gui.add_slider("time [s]", min=0.0, max=self.duration, step=self.duration / 1000,
                                     initial_value=0.0)
        self.speed = gui.add_dropdown("speed", ("0.1x", "0.25x", "0.5x", "1x", "2x"), initial_value="1x")
        self.readout = gui.add_markdown("")
        self._plot(gui)

        @self.play_button.on_click
        def _(_: Any) -> None:
            self._playing = not self._playing
            self.play_button.label = "pause" if self._playing else "play"

        @self.slider.on_update
        def _(event: Any) -> None:
            if event.client is not None:
                self._time = float(self.slider.value)

        @self.speed.on_update
        def _(_: Any) -> None:
            self._speed = float(self.speed.value.rstrip("x"))

        self._start()

    def _plot(self, gui: Any) -> None:
        from viser import uplot  # the session has already required viser

        t = np.linspace(0.0, self.duration, 400)
        data = [t] + [np.interp(t, tr.t, tr.error, right=np.nan) for tr in self.tracks]
        palette = ("#f07814", "#286edc", "#d62728", "#2ca02c", "#9467bd", "#8c564b")
        series = [uplot.Series(label="t [s]")] + [uplot.Series(label=tr.label, stroke=palette[i % len(palette)],
                                                               width=1.5) for i, tr in enumerate(self.tracks)]
        gui.add_uplot(data=tuple(data), series=tuple(series), title="tracking error [m]", aspect=1.4,
                      scales={"x": uplot.Scale(time=False, auto=True)})

    @property
    def time(self) -> float:
        """The timeline's position [s]."""
        return self._time

    def set_time(self, t: float) -> None:
        """Jump the timeline to ``t`` [s] (clipped to the runs) and pause."""
        self._time = float(np.clip(t, 0.0, self.duration))
        self._playing = False
        self.play_button.label = "play"

    def play(self) -> None:
        """Run the timeline (it loops)."""
        self._playing = True
        self.play_button.label = "pause"

    def _frame(self, index: int) -> None:
        now = time.perf_counter()
        if self._playing:
            self._time += (now - self._last) * self._speed
            if self._time > self.duration:
                self._time = 0.0
        self._last = now
        if self._time == self._shown:
            return  # paused: nothing to send
        self._shown = self._time
        for tr, scene in zip(self.tracks, self.scenes):
            scene.set_q(tr.at(self._time))
        self.slider.value = round(self._time, 6)
        errors = ", ".join(f"{tr.label.split(' (')[0]} {1e3 * np.interp(self._time, tr.t, tr.error):.2f} mm"
                           for tr in self.tracks)
        self.readout.content = f"t = {self._time:.2f} s · error: {errors}"


def replay(folder: str | os.PathLike[str], robot: Robot | Model | str | os.PathLike[str] | None = None,
           port: int | None = None, block: bool = True, host: str = "127.0.0.1",
           reach: str | os.PathLike[str] | None = None) -> Replay:
    """Serve the replay of a ``kinverse track`` or ``kinverse paper`` output folder.

    Args:
        folder: The folder.
        robot: For a track run of a robot that is not built in: the Robot or its URDF; for
            a run of several frames (``kinverse track FILE --frame ...``): the URDF or MJCF
            file, or the :class:`~kinverse.Model`.
        port: TCP port; a free one when None.
        block: Serve until Ctrl-C (then close) before returning.
        host: Address to bind; loopback by default (others warn).
        reach: A reachability map's store to overlay.

    Raises:
        InputError: for a folder that is neither kind, or files that do not match the robot.
    """
    if not isinstance(folder, (str, os.PathLike)):
        raise InputError(f"folder must be the path of a kinverse track or paper output folder, got {type(folder).__name__}")
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise InputError(f"--run {folder}: no such folder")
    description = None
    notes: list[str] = []
    links: LinkFrames | None = None
    frames = run_frames(folder) if (folder / "q.csv").exists() else None
    if frames is not None:
        if robot is None or isinstance(robot, Robot):
            raise InputError(f"{folder} is a run of frames {frames} of a whole robot; give its URDF or MJCF file too")
        model, links, description, _, more = load_model(robot, tuple(frames))
        notes += more
        tracks = [read_track_folder(folder, model)]
        notes.insert(0, f"kinverse track run {folder}: {frames[0]} along its path, {', '.join(frames[1:]) or 'no frame'} "
                     "held; the error plotted is the largest of the frames'")
    elif (folder / "q.csv").exists():
        built = None
        if robot is not None:
            built, description, note = load_robot(robot)  # type: ignore[arg-type]
            notes.append(note)
        tracks = [read_track_folder(folder, built)]
        if robot is None:
            built, description, note = load_robot(tracks[0].robot)  # type: ignore[arg-type]
            notes.append(note)
        notes.insert(0, f"kinverse track run {folder}")
    elif (folder / "summary.json").exists():
        tracks = read_paper_folder(folder)
        notes.append(f"kinverse paper {folder}: both sets run again with its settings; plain ghosted, "
                     "robust solid; set 1 (rail blocked) at y = -0.8 m, set 2 at y = +0.8 m")
    else:
        raise InputError(f"{folder} holds neither q.csv (kinverse track) nor summary.json (kinverse paper)")
    server = open_server(host, port, notes)
    try:
        scenes = []
        for i, tr in enumerate(tracks):
            root = f"/arm{i}"
            server.scene.add_frame(root, show_axes=False, position=tr.offset)
            drawn = links if links is not None else link_frames(tr.robot, description)  # type: ignore[arg-type]
            scenes.append(RobotScene(server, drawn, description, root=f"{root}/robot",
                                     color=CAPSULE_COLOR if tr.ghost or len(tracks) == 1 else ROBUST_COLOR,
                                     opacity=_GHOST if tr.ghost else None, markers=not tr.ghost))
            server.scene.add_line_segments(f"{root}/desired", _polyline(tr.desired), (40, 160, 60), thickness=0.004)
            if i == 0 or tracks[i - 1].offset != tr.offset:
                server.scene.add_label(f"{root}/label", tr.label.split(" ")[0], position=(0.0, 0.0, -0.05))
        for scene in scenes:
            notes.extend(n for n in scene.notes if n not in notes)
        if reach is not None:
            overlay = ReachOverlay(server, reach, tracks[0].robot.name)
            notes.append(overlay.note)
        add_stage(server, max(reach_of(tr.robot) for tr in tracks) * (1.8 if len(tracks) > 1 else 1.0))
        session = Replay(server, tracks, scenes, host, notes)
    except BaseException:
        stop_quietly(server)
        raise
    if block:
        session.wait()
    return session
