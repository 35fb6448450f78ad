"""The arm itself: a 3-D stick figure at one configuration (a serial chain or a whole tree), and an
animation of a run."""

from __future__ import annotations

import os
import pathlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._io import progress, write_atomic
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.model.tree import Model
from kinverse.plotting._base import matplotlib, new_axes, positions, series

__all__ = ["plot_arm", "plot_model", "save_animation", "tree_segments"]


def _equal_3d(ax: Any, points: np.ndarray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * max(float(np.max(hi - lo)), 1e-3) * 1.1
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _finish(ax: Any, points: np.ndarray, title: str | None) -> None:
    """Equal axes around ``points`` (k, 3), axis labels [m], the title and the legend."""
    _equal_3d(ax, points)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if title is not None:
        ax.set_title(title)
    ax.legend(loc="upper left", fontsize="small")


def _arm_points(robot: Robot, q: np.ndarray) -> np.ndarray:
    frames = robot.frames(q)
    return np.vstack([robot.base[:3, 3], frames[:, :3, 3]])


def plot_arm(
    robot: Robot,
    q: ArrayLike,
    ax: Any = None,
    *,
    desired: ArrayLike | None = None,
    actual: ArrayLike | None = None,
    title: str | None = None,
) -> Any:
    """A 3-D stick figure of the arm at ``q``, with the desired and actual tool paths.

    The links join the base origin, every joint frame origin (from ``robot.frames``) and
    the tool point; joints are dots, the tool a triangle.

    Args:
        robot: The robot.
        q: Configuration (n,).
        ax: A 3-D Axes to draw into; a new figure's when ``None``.
        desired: Desired tool path, poses (N, 4, 4) or positions (N, 3) [m] (dashed).
        actual: Actual tool path, same forms (solid).
        title: Axes title; the robot's name by default.

    Returns:
        The matplotlib 3-D Axes drawn into.
    """
    q_arr = robot.check_q(q)
    if q_arr.ndim != 1:
        raise InputError(f"plot_arm draws one configuration (n,), got shape {q_arr.shape}")
    ax = new_axes(ax, projection="3d", figsize=(6.0, 6.0))
    points = _arm_points(robot, q_arr)
    ax.plot(points[:, 0], points[:, 1], points[:, 2], "-o", color="0.25", linewidth=3, markersize=4,
            label="arm")
    ax.plot(*points[-1], marker="^", color="tab:red", markersize=8, linestyle="none")
    everything = [points]
    if desired is not None:
        d = positions(desired, "desired")
        ax.plot(d[:, 0], d[:, 1], d[:, 2], "--", color="tab:blue", linewidth=1.5, label="desired path")
        everything.append(d)
    if actual is not None:
        a = positions(actual, "actual")
        ax.plot(a[:, 0], a[:, 1], a[:, 2], "-", color="tab:orange", linewidth=1.2, label="actual path")
        everything.append(a)
    _finish(ax, np.vstack(everything), robot.name if title is None else title)
    return ax


def tree_segments(model: Model, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The world poses of a model's frames and the segments that join them.

    A segment joins each frame to its child frames (through frames the model does not name, such
    as a floating base's, to the nearest named ancestor).

    Args:
        model: The model.
        q: Coordinates (n,).

    Returns:
        ``(poses, pairs)``: the poses (k, 4, 4) of ``model.frames`` and the segments (s, 2) as
        (parent, child) indices into them.
    """
    poses = model.fk(q)
    position = {int(k): i for i, k in enumerate(model.public)}
    pairs = []
    for i, k in enumerate(model.public):
        parent = int(model.links[int(k), 0])
        while parent >= 0 and parent not in position:
            parent = int(model.links[parent, 0])
        if parent >= 0:
            pairs.append((position[parent], i))
    return poses, np.array(pairs, dtype=np.intp).reshape(-1, 2)


def _tree_lines(model: Model, q: np.ndarray, with_origins: bool = False) -> Any:
    """The segments of :func:`tree_segments` as one polyline (3 s, 3): parent, child, NaN row."""
    poses, pairs = tree_segments(model, q)
    origins = poses[:, :3, 3]
    lines = np.full((3 * len(pairs), 3), np.nan)
    lines[0::3], lines[1::3] = origins[pairs[:, 0]], origins[pairs[:, 1]]
    return (lines, origins) if with_origins else lines


def plot_model(
    model: Model,
    q: ArrayLike,
    frames: str | list[str] | tuple[str, ...] | None = None,
    ax: Any = None,
    *,
    desired: ArrayLike | list[ArrayLike] | None = None,
    actual: ArrayLike | list[ArrayLike] | None = None,
    title: str | None = None,
) -> Any:
    """A 3-D stick figure of a whole tree at ``q``: every frame-to-child segment, frames marked.

    The segments are one line (gid ``"links"``, segments separated by NaN rows), the frame origins
    dots (gid ``"frames"``), and each selected frame a labelled triangle (gid ``"frame:NAME"``).

    Args:
        model: The model.
        q: Coordinates (n,).
        frames: Frames to highlight (a name or a list of names).
        ax: A 3-D Axes to draw into; a new figure's when ``None``.
        desired: Desired paths of the selected frames, one per frame (or one for the first),
            poses (N, 4, 4) or positions (N, 3) [m] (dashed).
        actual: Actual paths, the same forms (solid).
        title: Axes title; the model's name by default.

    Returns:
        The matplotlib 3-D Axes drawn into.

    Raises:
        InputError: for a bad ``q`` or paths; ModelError for an unknown frame (near matches listed).
    """
    q_arr = model.check_q(q)
    if q_arr.ndim != 1:
        raise InputError(f"plot_model draws one configuration ({model.dof},), got shape {q_arr.shape}")
    chosen = [] if frames is None else [frames] if isinstance(frames, str) else list(frames)
    index = [int(i) for i in np.searchsorted(np.asarray(model.public), model.frame_indices(chosen))] \
        if chosen else []
    ax = new_axes(ax, projection="3d", figsize=(6.0, 6.0))
    lines, origins = _tree_lines(model, q_arr, with_origins=True)
    ax.plot(lines[:, 0], lines[:, 1], lines[:, 2], "-", color="0.25", linewidth=2, label="links", gid="links")
    ax.plot(origins[:, 0], origins[:, 1], origins[:, 2], "o", color="0.25", markersize=2.5, linestyle="none",
            gid="frames")
    for name, i in zip(chosen, index):
        ax.plot(*origins[i], marker="^", color="tab:red", markersize=8, linestyle="none", gid=f"frame:{name}")
        ax.text(*origins[i], f" {name}", color="tab:red", fontsize="small")
    everything = [origins]
    for paths, style, color, label in ((desired, "--", "tab:blue", "desired path"),
                                       (actual, "-", "tab:orange", "actual path")):
        if paths is None:
            continue
        for k, path in enumerate(paths if isinstance(paths, list) else [paths]):
            xyz = positions(path, label)
            ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], style, color=color, linewidth=1.3,
                    label=label if k == 0 else None)
            everything.append(xyz)
    _finish(ax, np.vstack(everything), model.name if title is None else title)
    return ax


def save_animation(
    robot: Robot | Model,
    t: ArrayLike,
    q: ArrayLike,
    path: str | os.PathLike[str],
    *,
    desired: ArrayLike | None = None,
    actual: ArrayLike | None = None,
    frames: int = 60,
    fps: int = 15,
    dpi: int = 72,
    fig: Any = None,
    show_progress: bool | None = False,
    frame: str | None = None,
) -> Any:
    """Animate a run as a GIF: the arm (or the whole tree) moving along its path, the desired path dashed.

    Args:
        robot: The robot, or a :class:`~kinverse.Model` (drawn as :func:`plot_model` does).
        t: Times (N,) [s].
        q: Joint positions (N, n).
        path: The GIF to write (through a temporary file, renamed when complete).
        desired: Desired tool path, poses (N, 4, 4) or positions (N, 3) [m].
        actual: Actual tool path; computed from ``q`` when ``None``.
        frames: Number of frames (the run is subsampled evenly), at least 2.
        fps: Frames per second of the GIF.
        dpi: Resolution of each frame.
        fig: Figure to draw into (cleared); a new one when ``None``.
        show_progress: Draw a progress bar on stderr while rendering; ``None`` draws it
            only when stderr is a terminal.
        frame: For a Model, the frame whose path is traced (required there).

    Returns:
        The matplotlib Figure of the last frame.
    """
    mpl = matplotlib()
    from matplotlib import animation

    t_arr, q_arr = series(t, q, "q")
    if q_arr.shape[1] != robot.dof:
        raise InputError(f"q must have {robot.dof} columns for robot {robot.name!r}, got {q_arr.shape[1]}")
    if int(frames) < 2 or int(fps) < 1:
        raise InputError(f"an animation needs frames >= 2 and fps >= 1, got frames={frames}, fps={fps}")
    d = None if desired is None else positions(desired, "desired")
    indices = np.unique(np.linspace(0, len(t_arr) - 1, int(frames)).round().astype(int))
    if isinstance(robot, Model):
        if frame is None:
            raise InputError("save_animation of a Model needs frame=NAME, the frame whose path is traced")
        tool = robot.fk(q_arr, frame)[:, :3, 3] if actual is None else positions(actual, "actual")
        arms = np.stack([_tree_lines(robot, q_arr[i]) for i in indices])
    else:
        tool = robot.fk(q_arr)[:, :3, 3] if actual is None else positions(actual, "actual")
        arms = np.stack([_arm_points(robot, q_arr[i]) for i in indices])
    if fig is None:
        fig = mpl.figure.Figure(figsize=(5.0, 5.0))
    else:
        fig.clear()
    ax = fig.add_subplot(projection="3d")
    if d is not None:
        ax.plot(d[:, 0], d[:, 1], d[:, 2], "--", color="tab:blue", linewidth=1.2, label="desired path")
    (trace,) = ax.plot([], [], [], "-", color="tab:orange", linewidth=1.2, label="actual path")
    (arm,) = ax.plot([], [], [], "-o", color="0.25", linewidth=3, markersize=4, label="arm")
    points = arms.reshape(-1, 3)
    _finish(ax, np.vstack([points[np.isfinite(points[:, 0])], tool] + ([] if d is None else [d])), None)
    final = pathlib.Path(path)

    def write(temporary: str) -> None:
        # Pillow picks the format from the extension, so render to a .gif beside the
        # temporary file and move it over.
        gif = temporary + ".gif"
        writer = animation.PillowWriter(fps=int(fps))
        try:
            with writer.saving(fig, gif, dpi):
                frames_done = progress(enumerate(indices), len(indices), f"rendering {final.name}",
                                       enabled=show_progress)
                for frame, i in frames_done:
                    arm.set_data_3d(arms[frame, :, 0], arms[frame, :, 1], arms[frame, :, 2])
                    trace.set_data_3d(tool[: i + 1, 0], tool[: i + 1, 1], tool[: i + 1, 2])
                    ax.set_title(f"{robot.name}  t = {t_arr[i]:.2f} s")
                    writer.grab_frame()
            os.replace(gif, temporary)
        finally:
            if os.path.exists(gif):
                os.unlink(gif)

    write_atomic(final, write)
    return fig
