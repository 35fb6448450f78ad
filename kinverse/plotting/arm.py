"""The arm itself: a 3-D stick figure at one configuration, and an animation of a run."""

from __future__ import annotations

import os
import pathlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._io import progress, write_atomic
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.plotting._base import matplotlib, new_axes, positions, series

__all__ = ["plot_arm", "save_animation"]


def _equal_3d(ax: Any, points: np.ndarray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * max(float(np.max(hi - lo)), 1e-3) * 1.1
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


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
    _equal_3d(ax, np.vstack(everything))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(robot.name if title is None else title)
    ax.legend(loc="upper left", fontsize="small")
    return ax



def save_animation(
    robot: Robot,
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
) -> Any:
    """Animate a run as a GIF: the arm moving along its path, the desired path dashed.

    Args:
        robot: The robot.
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
    tool = robot.fk(q_arr)[:, :3, 3] if actual is None else positions(actual, "actual")
    d = None if desired is None else positions(desired, "desired")
    indices = np.unique(np.linspace(0, len(t_arr) - 1, int(frames)).round().astype(int))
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
    _equal_3d(ax, np.vstack([arms.reshape(-1, 3), tool] + ([] if d is None else [d])))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize="small")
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
