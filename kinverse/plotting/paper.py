"""The figures of ``kinverse paper``: Figs. 3.2 and 3.3, the gain bound, the sweep, every scheme.

Each function takes a :class:`kinverse.paper.Report` (read through its attributes only) and
returns a :class:`matplotlib.figure.Figure`. Every figure carries the parameters it was made
with (k, T, eps and the gain rule), and limit events (a joint clamped at its stop) are marked
where they happen.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from kinverse.plotting._base import matplotlib

__all__ = ["figure_context", "figure_gain_bound", "figure_pair", "figure_sweep", "parameters_text"]

_SHARED_RULE = "gain rule: shared, k_i = k max(||j_i(q0)||, eps), the same joint gains at q0 in both schemes"


def parameters_text(report: Any, gain: float | None = None) -> str:
    """k, T, eps and the gain rule, as a figure states them."""
    s = report.settings
    k = s.gain if gain is None else gain
    return f"k = {k:g} 1/s, T = {s.dt * 1e3:g} ms, eps = {s.threshold * 100:g} cm; {_SHARED_RULE}"


def _figure(size: tuple[float, float]) -> Any:
    # A bare Figure needs no GUI backend.
    return matplotlib().figure.Figure(figsize=size, constrained_layout=True)


def _mark_stops(ax: Any, run: Any, style: str, label: str) -> None:
    """A vertical line where the loop first clamped each joint of ``run`` at a limit."""
    names = run.result.robot.joint_names
    seen: set[int] = set()
    for event in run.result.events:
        if event.kind == "clamped" and event.joint not in seen:
            seen.add(event.joint)
            t = float(run.result.t[event.step])
            ax.axvline(t, color="tab:red", lw=0.9, ls=style, alpha=0.8)
            ax.annotate(f"{names[event.joint]} at its stop ({label})", (t, 0.98), xycoords=("data", "axes fraction"),
                        rotation=90, ha="right", va="top", fontsize=7, color="tab:red")


def figure_pair(report: Any, set_name: str, joint: int, joint_label: str, title: str) -> Any:
    """a) the tracking error and b) one joint's velocity, without (1) and with (2) adjusting."""
    fig = _figure((7.5, 6.2))
    ax_e, ax_v = fig.subplots(2, 1, sharex=True)
    for scheme, label, style, short in (("plain", "1 - without gain adjusting", "-", "curve 1"),
                                        ("adjusted", "2 - with gain adjusting", "--", "curve 2")):
        r = report.get(set_name, scheme)
        ax_e.plot(r.result.t, r.result.error_norm * 1e3, style, label=label)
        ax_v.plot(r.result.t, r.result.qdot[:, joint], style, label=label)
        for ax in (ax_e, ax_v):
            _mark_stops(ax, r, style, short)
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
    fig.suptitle("DEXTER-like arm (assumed dimensions); dotted: closest approach / plane crossing; "
                 f"red: a joint clamped at its stop\n{parameters_text(report)}", fontsize=8)
    return fig


def figure_gain_bound(report: Any) -> Any:
    """The largest stable base gain k* along the set-1 line, and runs at 0.9x and 1.1x its minimum."""
    design = report.gain_bound
    fig = _figure((11, 4.5))
    ax_b, ax_r = fig.subplots(1, 2)
    for scheme, label, style in (("plain", "without adjusting (K = k I)", "-"),
                                 ("adjusted", "with adjusting (shared gains)", "--")):
        bound = getattr(design, scheme)
        (drawn,) = ax_b.plot(design.x, bound, style, label=f"{label}: max/min {bound.max() / bound.min():.2f}")
        ax_b.axhline(bound.min(), color=drawn.get_color(), lw=0.7, ls=":")
        for multiplier, marker in ((0.9, "-"), (1.1, ":")):
            run = design.runs[scheme, multiplier]
            error = np.maximum(np.nan_to_num(run.error_norm, nan=1e3, posinf=1e3), 1e-12) * 1e3
            ax_r.semilogy(run.t, error, marker, color=drawn.get_color(),
                          label=f"{scheme}, {multiplier:g} x min k* = {multiplier * bound.min():.0f} 1/s"
                                + (" (diverged)" if run.diverged_at is not None else ""))
    ax_b.set_xlabel("tool position x along the set-1 line [m]")
    ax_b.set_ylabel("largest stable base gain k* [1/s]")
    ax_b.set_title("discrete-time gain bound k* = 2 k / (T max|eig(M)|)")
    ax_b.legend(fontsize=7)
    ax_r.set_xlabel("t [s]")
    ax_r.set_ylabel("||e|| [mm]")
    ax_r.set_title("set 1 at 0.9x (converges) and 1.1x (oscillates) min k*")
    ax_r.legend(fontsize=7)
    for ax in (ax_b, ax_r):
        ax.grid(True, alpha=0.3)
    s = report.settings
    fig.suptitle(f"The gain bound as a design tool (Section 2.2); T = {s.dt * 1e3:g} ms, eps = {s.threshold * 100:g} cm, "
                 f"base gain k = {design.base_gain:g} 1/s scaled; {_SHARED_RULE}", fontsize=8)
    return fig


def figure_sweep(report: Any) -> Any:
    """Peak errors and their ratio across line distances and gains (set 1 geometry)."""
    fig = _figure((10, 4.8))
    ax_e, ax_r = fig.subplots(1, 2)
    for g in sorted({p.gain for p in report.sweep}):
        pts = sorted((p for p in report.sweep if p.gain == g), key=lambda p: p.distance)
        d = [p.distance * 100 for p in pts]
        (line,) = ax_e.semilogy(d, [p.plain * 1e3 for p in pts], "-o", ms=3, label=f"without, k = {g:g}")
        ax_e.semilogy(d, [p.adjusted * 1e3 for p in pts], "--s", ms=3, color=line.get_color(),
                      label=f"with, k = {g:g}")
        ax_r.plot(d, [p.ratio for p in pts], "-o", ms=3, color=line.get_color(), label=f"k = {g:g}")
    ax_r.axhline(1.0, color="0.5", lw=0.8)
    ax_r.text(0.02, 0.02, "below 1: worse with adjusting", transform=ax_r.transAxes, fontsize=7, color="0.3")
    ax_e.set_xlabel("distance of the line from the q2 axis [cm]")
    ax_e.set_ylabel("peak tracking error [mm]")
    ax_e.legend(fontsize=7)
    ax_r.set_xlabel("distance of the line from the q2 axis [cm]")
    ax_r.set_ylabel("peak error without / with adjusting")
    ax_r.legend(fontsize=7)
    for ax in (ax_e, ax_r):
        ax.grid(True, alpha=0.3)
    s = report.settings
    fig.suptitle("Set 1 geometry: where and by how much the gain adjustment helps\n"
                 f"k as in the legend, T = {s.dt * 1e3:g} ms, eps = {s.threshold * 100:g} cm; {_SHARED_RULE}",
                 fontsize=9)
    return fig


def figure_context(report: Any) -> Any:
    """Every scheme's tracking error on each set."""
    sets = [name for name in ("set1", "set2", "set2_rail") if any(r.set == name for r in report.runs)]
    fig = _figure((5 * len(sets), 4.4))
    axes = np.atleast_1d(fig.subplots(1, len(sets)))
    for ax, set_name in zip(axes, sets):
        drawn: list[tuple[str, Any]] = []
        for r in report.runs:
            if r.set != set_name:
                continue
            error = np.maximum(r.result.error_norm, 1e-12) * 1e3
            # A curve equal to one already drawn would hide it: dashed on top, and named.
            same = next((name for name, other in drawn if other.shape == error.shape
                         and np.allclose(other, error, rtol=1e-6, atol=1e-9)), None)
            ax.semilogy(r.result.t, error, linestyle="-" if same is None else (0, (4, 3)),
                        label=r.scheme if same is None else f"{r.scheme} (= {same})")
            drawn.append((r.scheme, error))
        ax.set_title(set_name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("||e|| [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("All schemes: transpose without/with adjusting, pseudo-inverse, damped least squares; _ff: with the "
                 "desired velocity fed forward (pinv and dls always are), _noff: without it;\ndls: damping inactive "
                 "on these lines, dls_active: sigma_min threshold 0.2 m; " + parameters_text(report), fontsize=8)
    return fig
