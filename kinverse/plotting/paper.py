"""The figures of ``kinverse paper``: Figs. 3.2 and 3.3, the sweep, and every scheme side by side.

Each function takes a :class:`kinverse.paper.Report` (read through its attributes only) and
returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinverse.plotting._base import matplotlib

__all__ = ["figure_context", "figure_pair", "figure_sweep"]


def figure_pair(report: Any, set_name: str, joint: int, joint_label: str, title: str) -> Any:
    Figure = matplotlib().figure.Figure  # a bare Figure needs no GUI backend

    fig = Figure(figsize=(7.5, 6.0), constrained_layout=True)
    ax_e, ax_v = fig.subplots(2, 1, sharex=True)
    for scheme, label, style in (("plain", "1 - without gain adjusting", "-"),
                                 ("adjusted", "2 - with gain adjusting", "--")):
        r = report.get(set_name, scheme)
        ax_e.plot(r.result.t, r.result.error_norm * 1e3, style, label=label)
        ax_v.plot(r.result.t, r.result.qdot[:, joint], style, label=label)
    closest = report.get(set_name, "plain").closest_time
    for ax in (ax_e, ax_v):
        ax.axvline(closest, color="0.6", lw=0.8, ls=":")
        ax.grid(True, alpha=0.3)
    ax_e.set_ylabel("tracking error ||e|| [mm]")
    ax_e.set_title(f"{title} a) end-effector tracking error")
    ax_v.set_ylabel(joint_label)
    ax_v.set_xlabel("t [s]")
    ax_v.set_title(f"{title} b) {joint_label.split(' [')[0]}")
    ax_e.legend()
    fig.suptitle("DEXTER-like arm (assumed dimensions); dotted: closest approach / plane crossing", fontsize=9)
    return fig


def figure_sweep(report: Any) -> Any:
    Figure = matplotlib().figure.Figure

    fig = Figure(figsize=(10, 4.5), constrained_layout=True)
    ax_e, ax_r = fig.subplots(1, 2)
    for g in sorted({p.gain for p in report.sweep}):
        pts = sorted((p for p in report.sweep if p.gain == g), key=lambda p: p.distance)
        d = [p.distance * 100 for p in pts]
        (line,) = ax_e.semilogy(d, [p.plain * 1e3 for p in pts], "-o", ms=3, label=f"without, k = {g:g}")
        ax_e.semilogy(d, [p.adjusted * 1e3 for p in pts], "--s", ms=3, color=line.get_color(),
                      label=f"with, k = {g:g}")
        ax_r.plot(d, [p.ratio for p in pts], "-o", ms=3, color=line.get_color(), label=f"k = {g:g}")
    ax_r.axhline(1.0, color="0.5", lw=0.8)
    ax_e.set_xlabel("distance of the line from the q2 axis [cm]")
    ax_e.set_ylabel("peak tracking error [mm]")
    ax_e.legend(fontsize=7)
    ax_r.set_xlabel("distance of the line from the q2 axis [cm]")
    ax_r.set_ylabel("peak error without / with adjusting")
    ax_r.legend(fontsize=7)
    for ax in (ax_e, ax_r):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Set 1 geometry: where and by how much the gain adjustment helps")
    return fig


def figure_context(report: Any) -> Any:
    Figure = matplotlib().figure.Figure

    fig = Figure(figsize=(10, 4.0), constrained_layout=True)
    axes = fig.subplots(1, 2)
    for ax, set_name in zip(axes, ("set1", "set2")):
        for r in report.runs:
            if r.set == set_name:
                ax.semilogy(r.result.t, np.maximum(r.result.error_norm, 1e-12) * 1e3, label=r.scheme)
        ax.set_title(set_name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("||e|| [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("All schemes: transpose without/with adjusting, pseudo-inverse, damped least squares")
    return fig
