"""Plots of an arm and of a closed-loop run (matplotlib, the ``plot`` extra).

matplotlib is imported inside each function, so ``import kinverse.plotting`` costs nothing
and works without it; calling a function without matplotlib raises
:class:`MissingDependencyError` with the command that fixes it. Figures are built as
:class:`matplotlib.figure.Figure` objects, not through ``pyplot``: no global figure state,
no GUI backend, nothing ever blocks (there is no ``show``). :class:`MissingDependencyError`
is :class:`kinverse.MissingDependencyError`. Every function takes an ``ax``
(or ``fig``) to draw into, creates one when it is ``None``, and returns what it drew into.

Typical use, on a run of :func:`kinverse.track`::

    figures = plotting.track_figures(robot, result)     # {"error": Figure, ...}
    plotting.save_figure(figures["error"], "error.png")
    plotting.save_animation(robot, result.t, result.q, "run.gif", desired=result.desired_poses)
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._io import progress, write_atomic
from kinverse.exceptions import InputError, require
from kinverse.model.robot import Robot

__all__ = [
    "plot_arm",
    "plot_conditioning",
    "plot_joints",
    "plot_series",
    "plot_tracking_error",
    "positions",
    "save_animation",
    "save_figure",
    "track_figures",
]

def _matplotlib() -> Any:
    """matplotlib with its Figure class (no pyplot), or MissingDependencyError with the fix."""
    require("matplotlib.figure", "plot")
    import matplotlib

    return matplotlib


def _new_axes(ax: Any, projection: str | None = None, figsize: tuple[float, float] = (7.0, 4.0)) -> Any:
    mpl = _matplotlib()
    if ax is not None:
        return ax
    fig = mpl.figure.Figure(figsize=figsize, layout="constrained")
    return fig.add_subplot(projection=projection)


def _series(t: ArrayLike, values: ArrayLike, what: str) -> tuple[np.ndarray, np.ndarray]:
    t_arr = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    if t_arr.ndim != 1 or t_arr.size == 0:
        raise InputError(f"t must be a non-empty 1-D array of times [s], got shape {t_arr.shape}")
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or v.shape[0] != t_arr.size:
        raise InputError(f"{what} must have shape ({t_arr.size},) or ({t_arr.size}, k) to match t, "
                         f"got {v.shape}")
    return t_arr, v


def positions(x: ArrayLike, what: str = "path") -> np.ndarray:
    """Positions (N, 3) [m] from poses (N, 4, 4) or positions (N, 3)."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 3 and arr.shape[1:] == (4, 4):
        return arr[:, :3, 3]
    if arr.ndim == 2 and arr.shape[1] == 3:
        return arr
    raise InputError(f"{what} must be poses (N, 4, 4) or positions (N, 3), got shape {arr.shape}")


def _shade_outside(ax: Any, lower: float, upper: float, values: np.ndarray, color: str = "tab:red") -> None:
    """Shade the band beyond each finite limit, so a reader sees where the joint may not go."""
    finite = values[np.isfinite(values)]
    lo_data = float(finite.min()) if finite.size else 0.0
    hi_data = float(finite.max()) if finite.size else 1.0
    span_lo = min(lo_data, lower if np.isfinite(lower) else lo_data)
    span_hi = max(hi_data, upper if np.isfinite(upper) else hi_data)
    margin = 0.1 * max(span_hi - span_lo, 1e-3)
    if np.isfinite(lower):
        ax.axhspan(span_lo - margin, lower, color=color, alpha=0.15, linewidth=0)
        ax.axhline(lower, color=color, linewidth=0.8)
    if np.isfinite(upper):
        ax.axhspan(upper, span_hi + margin, color=color, alpha=0.15, linewidth=0)
        ax.axhline(upper, color=color, linewidth=0.8)
    ax.set_ylim(span_lo - margin, span_hi + margin)


def plot_series(
    t: ArrayLike,
    values: ArrayLike,
    ax: Any = None,
    *,
    labels: Sequence[str] | None = None,
    ylabel: str = "",
    title: str = "",
    limits: tuple[float, float] | None = None,
) -> Any:
    """Any quantity against time.

    Args:
        t: Times (N,) [s].
        values: Samples (N,) or (N, k), one line per column.
        ax: Axes to draw into; a new figure's when ``None``.
        labels: One legend label per column.
        ylabel: Y axis label, with its unit.
        title: Axes title.
        limits: (lower, upper) bounds; the bands beyond the finite ones are shaded.

    Returns:
        The matplotlib Axes drawn into.
    """
    t_arr, v = _series(t, values, "values")
    ax = _new_axes(ax)
    if labels is not None and len(labels) != v.shape[1]:
        raise InputError(f"labels must have one entry per column ({v.shape[1]}), got {len(labels)}")
    for k in range(v.shape[1]):
        ax.plot(t_arr, v[:, k], label=None if labels is None else labels[k])
    if limits is not None:
        _shade_outside(ax, float(limits[0]), float(limits[1]), v)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if labels is not None:
        ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax


def plot_tracking_error(
    t: ArrayLike,
    error_norm: ArrayLike,
    ax: Any = None,
    *,
    label: str | None = None,
    tolerance: float | None = None,
    log: bool = False,
    unit: str = "m",
) -> Any:
    """The tracking error norm ||e(t)|| against time (the paper's Figs. 3.2a and 3.3a).

    Call it again on the same ``ax`` to compare runs (plain against robust gains).

    Args:
        t: Times (N,) [s].
        error_norm: ||e|| (N,), in ``unit``.
        ax: Axes to draw into; a new figure's when ``None``.
        label: Legend label of this run.
        tolerance: Draws a horizontal line at this error.
        log: Logarithmic error axis (for convergence runs).
        unit: Unit of the error, for the axis label.

    Returns:
        The matplotlib Axes drawn into.
    """
    t_arr, e = _series(t, error_norm, "error_norm")
    ax = _new_axes(ax)
    ax.plot(t_arr, e[:, 0], label=label)
    if tolerance is not None:
        ax.axhline(float(tolerance), color="0.4", linestyle=":", linewidth=1.0, label="tolerance")
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"tracking error ||e|| [{unit}]")
    ax.grid(True, alpha=0.3)
    if label is not None or tolerance is not None:
        ax.legend(loc="best", fontsize="small")
    return ax


def plot_joints(
    robot: Robot, t: ArrayLike, q: ArrayLike, qdot: ArrayLike | None = None, fig: Any = None
) -> Any:
    """Joint positions and velocities against time, one row per joint, limits shaded.

    Args:
        robot: The robot (names, kinds, position and velocity limits).
        t: Times (N,) [s].
        q: Joint positions (N, n) [rad] or [m].
        qdot: Joint velocities (N, n) [rad/s] or [m/s]; the column is left out when ``None``.
        fig: Figure to draw into (cleared); a new one when ``None``.

    Returns:
        The matplotlib Figure, with ``n`` rows of one or two axes.
    """
    mpl = _matplotlib()
    t_arr, q_arr = _series(t, q, "q")
    if q_arr.shape[1] != robot.dof:
        raise InputError(f"q must have {robot.dof} columns for robot {robot.name!r}, got {q_arr.shape[1]}")
    qd_arr = None
    if qdot is not None:
        _, qd_arr = _series(t, qdot, "qdot")
        if qd_arr.shape != q_arr.shape:
            raise InputError(f"qdot must have the shape of q {q_arr.shape}, got {qd_arr.shape}")
    n = robot.dof
    columns = 1 if qd_arr is None else 2
    if fig is None:
        fig = mpl.figure.Figure(figsize=(5.0 * columns, 1.6 * n + 0.6), layout="constrained")
    else:
        fig.clear()
    axes = np.atleast_2d(fig.subplots(n, columns, sharex=True, squeeze=False))
    for i in range(n):
        unit = "m" if robot.prismatic[i] else "rad"
        ax = axes[i, 0]
        ax.plot(t_arr, q_arr[:, i], color="tab:blue")
        _shade_outside(ax, float(robot.lower[i]), float(robot.upper[i]), q_arr[:, i])
        ax.set_ylabel(f"{robot.joint_names[i]}\n[{unit}]", fontsize="small")
        ax.grid(True, alpha=0.3)
        if qd_arr is not None:
            ax = axes[i, 1]
            limit = float(robot.velocity_limits[i])
            ax.plot(t_arr, qd_arr[:, i], color="tab:green")
            _shade_outside(ax, -limit, limit, qd_arr[:, i])
            ax.set_ylabel(f"[{unit}/s]", fontsize="small")
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_title("joint positions q")
    if qd_arr is not None:
        axes[0, 1].set_title("joint velocities q̇")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return fig


def plot_conditioning(
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    rows: Sequence[int] | None = None,
    fig: Any = None,
) -> Any:
    """Manipulability sqrt(det J J^T) and the smallest singular value of J along a run.

    Args:
        robot: The robot.
        t: Times (N,) [s].
        q: Joint positions (N, n).
        rows: Task rows of J examined (default all six; (0, 1, 2) for a position task).
        fig: Figure to draw into (cleared); a new one when ``None``.

    Returns:
        The matplotlib Figure, with two axes (manipulability above, sigma_min below).
    """
    mpl = _matplotlib()
    t_arr, q_arr = _series(t, q, "q")
    if q_arr.shape[1] != robot.dof:
        raise InputError(f"q must have {robot.dof} columns for robot {robot.name!r}, got {q_arr.shape[1]}")
    row_list = list(range(6)) if rows is None else [int(r) for r in rows]
    _, J = robot.fk_jacobian(q_arr)
    sigma = np.linalg.svd(J[:, row_list, :], compute_uv=False)
    # sqrt(det J J^T) is the product of the singular values, and 0 when m > n.
    w = np.prod(sigma, axis=1) if len(row_list) <= robot.dof else np.zeros(len(t_arr))
    sigma_min = sigma[:, -1] if len(row_list) <= robot.dof else np.zeros(len(t_arr))
    if fig is None:
        fig = mpl.figure.Figure(figsize=(7.0, 4.5), layout="constrained")
    else:
        fig.clear()
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(t_arr, w, color="tab:purple")
    top.set_ylabel("manipulability w")
    top.set_title(f"conditioning of J (rows {row_list})")
    top.grid(True, alpha=0.3)
    bottom.plot(t_arr, sigma_min, color="tab:orange")
    bottom.set_ylabel("smallest singular value")
    bottom.set_xlabel("t [s]")
    bottom.grid(True, alpha=0.3)
    return fig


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
    ax = _new_axes(ax, projection="3d", figsize=(6.0, 6.0))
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


def track_figures(robot: Robot, result: Any, tolerance: float | None = None) -> dict[str, Any]:
    """The standard figures of a tracking run.

    Args:
        robot: The robot that ran.
        result: A :class:`kinverse.TrackResult` (uses ``t``, ``q``, ``qdot``, ``error_norm``,
            ``desired_poses`` and ``task.rows``; the actual path is f(q)).
        tolerance: Drawn on the error plot when given.

    Returns:
        ``{"error": Figure, "joints": Figure, "conditioning": Figure, "arm": Figure}``.
    """
    if len(result.t) == 0:
        raise InputError("the run has no samples to plot (it diverged at its first step)")
    error_ax = plot_tracking_error(result.t, result.error_norm, tolerance=tolerance)
    error_ax.set_title(f"{robot.name}: tracking error")
    task = getattr(result, "task", None)
    rows = None if task is None or task.axis is not None else task.rows
    actual = robot.fk(result.q)
    arm_ax = plot_arm(robot, result.q[-1], desired=result.desired_poses, actual=actual,
                      title=f"{robot.name} at t = {float(result.t[-1]):.3g} s")
    return {
        "error": error_ax.figure,
        "joints": plot_joints(robot, result.t, result.q, result.qdot),
        "conditioning": plot_conditioning(robot, result.t, result.q, rows=rows),
        "arm": arm_ax.figure,
    }


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 100) -> pathlib.Path:
    """Write a figure to ``path`` (format from its extension) through a temporary file.

    Returns:
        The final path.
    """
    final = pathlib.Path(path)
    fmt = final.suffix.lstrip(".").lower() or "png"
    return write_atomic(final, lambda temporary: fig.savefig(temporary, format=fmt, dpi=dpi))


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
    mpl = _matplotlib()
    from matplotlib import animation

    t_arr, q_arr = _series(t, q, "q")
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
