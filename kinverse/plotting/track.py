"""Figures of a closed-loop run against time: any series, the tracking error, joints, conditioning."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._validate import positive_scalar
from kinverse.exceptions import InputError
from kinverse.model.robot import Robot
from kinverse.plotting._base import matplotlib, new_axes, require_fields, series, shade_outside
from kinverse.plotting.arm import plot_arm

__all__ = ["plot_conditioning", "plot_joints", "plot_series", "plot_tracking_error", "track_figures"]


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
    t_arr, v = series(t, values, "values")
    ax = new_axes(ax)
    if labels is not None and len(labels) != v.shape[1]:
        raise InputError(f"labels must have one entry per column ({v.shape[1]}), got {len(labels)}")
    for k in range(v.shape[1]):
        ax.plot(t_arr, v[:, k], label=None if labels is None else labels[k])
    if limits is not None:
        shade_outside(ax, float(limits[0]), float(limits[1]), v)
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
    t_arr, e = series(t, error_norm, "error_norm")
    tolerance = None if tolerance is None else positive_scalar(tolerance, "tolerance")
    ax = new_axes(ax)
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
    mpl = matplotlib()
    t_arr, q_arr = series(t, q, "q")
    if q_arr.shape[1] != robot.dof:
        raise InputError(f"q must have {robot.dof} columns for robot {robot.name!r}, got {q_arr.shape[1]}")
    qd_arr = None
    if qdot is not None:
        _, qd_arr = series(t, qdot, "qdot")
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
        shade_outside(ax, float(robot.lower[i]), float(robot.upper[i]), q_arr[:, i])
        ax.set_ylabel(f"{robot.joint_names[i]}\n[{unit}]", fontsize="small")
        ax.grid(True, alpha=0.3)
        if qd_arr is not None:
            ax = axes[i, 1]
            limit = float(robot.velocity_limits[i])
            ax.plot(t_arr, qd_arr[:, i], color="tab:green")
            shade_outside(ax, -limit, limit, qd_arr[:, i])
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
    mpl = matplotlib()
    t_arr, q_arr = series(t, q, "q")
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
    require_fields(result, ("t", "q", "qdot", "error_norm", "desired_poses"), "a kinverse.TrackResult")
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
