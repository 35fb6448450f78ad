"""Plots of an arm, of a closed-loop run and of the paper's experiments (matplotlib, the ``plot`` extra).

matplotlib is imported inside each function, so ``import kinverse.plotting`` costs nothing
and works without it; calling a function without matplotlib raises
:class:`kinverse.MissingDependencyError` with the command that fixes it. Figures are built as
:class:`matplotlib.figure.Figure` objects, not through ``pyplot``: no global figure state,
no GUI backend, nothing ever blocks (there is no ``show``). Every function takes an ``ax``
(or ``fig``) to draw into, creates one when it is ``None``, and returns what it drew into.
No module here parses command lines: the CLI calls these functions.

Modules: :mod:`~kinverse.plotting.track` (series, tracking error, joints, conditioning, the
standard figures of a run), :mod:`~kinverse.plotting.arm` (the arm or a whole tree in 3-D, animations),
:mod:`~kinverse.plotting.paper` (the figures of ``kinverse paper``), :mod:`~kinverse.plotting.path`
(joint paths of :func:`kinverse.solve_path`).

Typical use, on a run of :func:`kinverse.track`::

    figures = plotting.track_figures(robot, result)     # {"error": Figure, ...}
    plotting.save_figure(figures["error"], "error.png")
    plotting.save_animation(robot, result.t, result.q, "run.gif", desired=result.desired_poses)
"""

from kinverse.plotting._base import positions, save_figure
from kinverse.plotting.arm import plot_arm, plot_model, save_animation, tree_segments
from kinverse.plotting.path import path_figures, plot_path_comparison, plot_path_errors
from kinverse.plotting.track import (
    plot_conditioning,
    plot_joints,
    plot_series,
    plot_tracking_error,
    track_figures,
)

__all__ = [
    "path_figures",
    "plot_arm",
    "plot_conditioning",
    "plot_joints",
    "plot_model",
    "plot_path_comparison",
    "plot_path_errors",
    "plot_series",
    "plot_tracking_error",
    "positions",
    "save_animation",
    "save_figure",
    "track_figures",
    "tree_segments",
]
