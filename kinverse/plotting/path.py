"""Figures of a joint path from :func:`kinverse.solve_path`: joints with limits and breaks, errors, comparison."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from kinverse._validate import real_array
from kinverse.model.robot import Robot
from kinverse.plotting._base import matplotlib, require_fields
from kinverse.plotting.track import plot_joints

__all__ = ["path_figures", "plot_path_comparison", "plot_path_errors"]

_PATH_FIELDS = ("t", "q", "position_error", "orientation_error", "breaks")
_PATH_KIND = "a kinverse.PathResult (from kinverse.solve_path)"


def _mark_breaks(ax: Any, result: Any) -> None:
    for b in result.breaks:
        ax.axvline(b.time, color="tab:red", alpha=0.6, linewidth=1.0)


def plot_path_errors(result: Any, fig: Any = None) -> Any:
    """Position [m] and orientation [rad] error at every sample, breaks marked in red.

    Args:
        result: A :class:`kinverse.PathResult`.
        fig: Figure to draw into (cleared); a new one when ``None``.

    Returns:
        The matplotlib Figure.
    """
    require_fields(result, _PATH_FIELDS, _PATH_KIND)
    mpl = matplotlib()
    if fig is None:
        fig = mpl.figure.Figure(figsize=(7.0, 4.0), layout="constrained")
    else:
        fig.clear()
    top, bottom = fig.subplots(2, 1, sharex=True)
    floor = 1e-16  # a log axis cannot show an exact zero
    top.semilogy(result.t, np.maximum(result.position_error, floor), color="tab:blue")
    top.set_ylabel("position error [m]")
    bottom.semilogy(result.t, np.maximum(result.orientation_error, floor), color="tab:green")
    bottom.set_ylabel("orientation error [rad]")
    bottom.set_xlabel("t [s]")
    for ax in (top, bottom):
        _mark_breaks(ax, result)
        ax.grid(True, alpha=0.3)
    top.set_title(f"error along the path ({len(result.breaks)} break(s), red)")
    return fig


def plot_path_comparison(robot: Robot, result: Any, q_independent: ArrayLike, fig: Any = None) -> Any:
    """The path's joints beside the same samples solved one by one: the jumps per-sample solving makes.

    Args:
        robot: The robot.
        result: A :class:`kinverse.PathResult`.
        q_independent: The samples solved independently (N, n) [rad] or [m].
        fig: Figure to draw into (cleared); a new one when ``None``.

    Returns:
        The matplotlib Figure with two axes (solve_path, per-sample).
    """
    require_fields(result, _PATH_FIELDS, _PATH_KIND)
    mpl = matplotlib()
    Q = real_array(q_independent, "q_independent (the samples solved one by one)", (len(result.t), robot.dof),
                   finite=False)
    if fig is None:
        fig = mpl.figure.Figure(figsize=(10.0, 3.8), layout="constrained")
    else:
        fig.clear()
    left, right = fig.subplots(1, 2, sharey=True)
    for j in range(robot.dof):
        left.plot(result.t, result.q[:, j], label=robot.joint_names[j])
        right.plot(result.t, Q[:, j], label=robot.joint_names[j])
    jumps = np.abs(np.diff(Q, axis=0)).max(axis=1, initial=0.0)
    big = np.abs(np.diff(result.q, axis=0)).max(axis=1, initial=0.0)
    left.set_title(f"solve_path: largest step {big.max(initial=0.0):.3g}")
    right.set_title(f"each sample solved alone: largest step {jumps.max(initial=0.0):.3g}")
    _mark_breaks(left, result)
    left.set_ylabel("joint value [rad] or [m]")
    for ax in (left, right):
        ax.set_xlabel("t [s]")
        ax.grid(True, alpha=0.3)
    right.legend(loc="upper right", fontsize="x-small")
    return fig


def path_figures(robot: Robot, result: Any, q_independent: ArrayLike | None = None) -> dict[str, Any]:
    """The standard figures of a path: ``joints`` (with limits), ``error`` and, given the
    per-sample solutions, ``comparison``."""
    require_fields(result, _PATH_FIELDS, _PATH_KIND)
    figures = {"joints": plot_joints(robot, result.t, result.q), "error": plot_path_errors(result)}
    for ax in figures["joints"].axes:
        _mark_breaks(ax, result)
    if q_independent is not None:
        figures["comparison"] = plot_path_comparison(robot, result, q_independent)
    return figures
