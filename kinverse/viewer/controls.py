"""The side panel: the law and its parameters, the gain bound, joint sliders, solve, plots.

Every control writes to the :class:`~kinverse.viewer.follow.Follower` and nothing else;
the display thread calls :meth:`Panel.refresh` a few times a second to show what the
loop is doing: the gain bound at the current q beside the gain slider, the tracking error
and the column norms ‖j_i‖ with eps marked, and the singularity report whose joints the
scene highlights. Callbacks triggered by :meth:`refresh` itself (``event.client is None``)
are ignored, so the panel and the loop never chase each other.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse.clik import laws
from kinverse.exceptions import KinverseError
from kinverse.viewer.follow import Follower, Snapshot
from kinverse.viewer.overlay import ReachOverlay
from kinverse.viewer.plant import REPORT_TOLERANCE, Plant

__all__ = ["REPORT_TOLERANCE", "Panel", "slider_range"]

FloatArray = NDArray[np.float64]

_PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
            "#bcbd22", "#17becf")


def slider_range(robot: Plant, i: int) -> tuple[float, float]:
    """Slider limits of coordinate i: its limits, or ±pi [rad] / ±1 m when unlimited."""
    lo, hi = float(robot.lower[i]), float(robot.upper[i])
    wide = 1.0 if robot.prismatic[i] else math.pi
    return (lo if math.isfinite(lo) else -wide), (hi if math.isfinite(hi) else wide)


class Panel:
    """The viewer's GUI.

    Args:
        server: The ``viser.ViserServer``.
        follower: The loop it steers.
        notes: Lines shown under the title (meshes found or missing, the host warning).
        overlay: A reachability map to give a visibility toggle, or None.
        solve_seed: Seed of the "solve" button's restarts.
    """

    def __init__(self, server: Any, follower: Follower, notes: list[str], overlay: ReachOverlay | None = None,
                 solve_seed: int = 0) -> None:
        from viser import uplot  # the caller has already required viser

        self._follower = follower
        self._plant = plant = follower.plant
        self._seed = solve_seed
        self.report: list[str] = []
        self._last_key: tuple[object, ...] | None = None
        self._last_highlight: set[int] = set()
        gui = server.gui
        settings = follower.settings
        n, k = len(plant.joint_names), len(plant.frames)
        frames = "" if k == 1 else f", {k} target frames: " + ", ".join(f"`{f}`" for f in plant.frames)
        gui.add_markdown(f"**kinverse** · {plant.name} ({n} coordinates{frames})")
        self.notes = gui.add_markdown("\n\n".join(f"_{line}_" for line in notes) if notes else "")
        if overlay is not None:
            toggle = gui.add_checkbox("reachability map", initial_value=True)
            toggle.on_update(lambda _: overlay.set_visible(bool(toggle.value)))
        with gui.add_folder("Closed loop"):
            self.law = gui.add_dropdown("law", laws.names(), initial_value=settings.law)
            self.task = gui.add_dropdown("task", ("position", "pose"), initial_value=settings.task)
            self.gain = gui.add_slider("gain k [1/s]", min=0.5, max=500.0, step=0.5, initial_value=settings.gain)
            self.bound = gui.add_markdown("")
            self.threshold = gui.add_number("eps [m]", initial_value=settings.threshold, min=1e-4, max=1.0,
                                            step=1e-3)
            self.dt = gui.add_number("T [s]", initial_value=settings.dt, min=1e-4, max=0.05, step=1e-4)
            self.running = gui.add_checkbox("follow the target", initial_value=settings.running)
            self.status = gui.add_markdown("")
        with gui.add_folder("Target"):
            self.solve_button = gui.add_button("solve (IK to the target" + ("s)" if k > 1 else ")"))
            self.to_tool = gui.add_button("targets to the frames" if k > 1 else "target to the tool")
            self.solve_text = gui.add_markdown("")
        with gui.add_folder("Joints", expand_by_default=False):
            self.sliders = []
            for i, name in enumerate(plant.joint_names):
                lo, hi = slider_range(plant, i)
                step = (hi - lo) / 1000.0
                self.sliders.append(gui.add_slider(name, min=lo, max=hi, step=step,
                                                   initial_value=float(np.clip(follower.q[i], lo, hi))))
        with gui.add_folder("Plots"):
            named = [""] if k == 1 else [f" {f}" for f in plant.frames]
            errors = [uplot.Series(label="t [s]")]
            errors += [uplot.Series(label=f"position error{f} [m]", stroke=_PALETTE[(2 * i + 3) % 10], width=2)
                       for i, f in enumerate(named)]
            errors += [uplot.Series(label=f"orientation error{f} [rad]", stroke=_PALETTE[2 * i % 10], width=1)
                       for i, f in enumerate(named)]
            self.error_plot = gui.add_uplot(
                data=tuple(np.zeros(2) for _ in errors), series=tuple(errors), title="tracking error",
                scales={"x": uplot.Scale(time=False, auto=True)}, aspect=1.6)
            series = [uplot.Series(label="t [s]")]
            series += [uplot.Series(label=f"‖j{i + 1}‖", stroke=_PALETTE[i % len(_PALETTE)], width=1.5)
                       for i in range(n)]
            series.append(uplot.Series(label="eps", stroke="#000000", width=2, dash=(6.0, 4.0)))
            self.norm_plot = gui.add_uplot(data=tuple(np.zeros(2) for _ in series), series=tuple(series),
                                           title="column norms ‖j_i‖ with eps", aspect=1.6,
                                           scales={"x": uplot.Scale(time=False, auto=True)})
            self.report_text = gui.add_markdown("")
        self._wire()

    # ------------------------------------------------------------------ callbacks
    def _wire(self) -> None:
        def setting(field: str, handle: Any, cast: Any) -> None:
            @handle.on_update
            def _(event: Any) -> None:
                if event.client is None:
                    return
                try:
                    self._follower.update(**{field: cast(handle.value)})
                    self.status.content = ""
                except KinverseError as exc:
                    self.status.content = f"**refused:** {exc}"

        setting("law", self.law, str)
        setting("task", self.task, str)
        setting("gain", self.gain, float)
        setting("threshold", self.threshold, float)
        setting("dt", self.dt, float)
        setting("running", self.running, bool)

        for slider in self.sliders:
            @slider.on_update
            def _(event: Any) -> None:
                if event.client is None:
                    return
                self._follower.set_q([s.value for s in self.sliders], hold=True)

        @self.solve_button.on_click
        def _(_: Any) -> None:
            self.solve_to_target()

        @self.to_tool.on_click
        def _(_: Any) -> None:
            self._follower.set_q(self._follower.q, hold=True)

    def solve_to_target(self) -> bool:
        """Run :func:`kinverse.solve` from the current q to the target(s); jump there when solved."""
        follower = self._follower
        try:
            solved, q, text = self._plant.solve(follower.q, follower.targets_array, follower.settings, self._seed)
        except KinverseError as exc:
            self.solve_text.content = f"**solve refused:** {exc}"
            return False
        if solved:
            follower.set_q(q, hold=False)
        self.solve_text.content = text
        return solved

    # ------------------------------------------------------------------ display
    def refresh(self, snap: Snapshot) -> set[int]:
        """Bring plots, bound, report and sliders up to date; returns the joints to highlight.

        Nothing is sent when nothing changed since the last call, so a loop at rest keeps
        the browsers quiet.
        """
        key = (snap.steps, snap.settings, snap.status, snap.q.tobytes(), snap.targets.tobytes())
        if key == self._last_key:
            return self._last_highlight
        self._last_key = key
        plant, settings = self._plant, snap.settings
        try:
            c = plant.bound(snap.q, settings)
            bound = (f"stable below k* = {c * settings.gain:.4g} 1/s here (c* = {c:.3g} × k, "
                     f"2 / (T λ_max))") if math.isfinite(c) else "no bound here (zero task Jacobian)"
            unstable = math.isfinite(c) and c <= 1.0
        except KinverseError as exc:
            bound, unstable = f"gain bound: {exc}", False
        self.bound.content = ("**above the gain bound:** " if unstable else "") + bound
        self.status.content = f"{snap.status} · loop time {snap.time:.2f} s · {snap.steps} steps"
        t, pos, ori, norms = snap.history
        if t.size >= 2:
            shown_ori = ori if settings.task == "pose" else np.full_like(ori, np.nan)
            self.error_plot.data = (t, *pos.T, *shown_ori.T)
            self.norm_plot.data = (t, *norms.T, np.full_like(t, settings.threshold))
        try:
            lines, highlight = plant.report(snap.q, settings)
        except KinverseError as exc:
            lines, highlight = [f"no report: {exc}"], set()
        self.report = lines
        self.report_text.content = (f"**singularity report** (relative tolerance {REPORT_TOLERANCE:g}; "
                                    "highlighted joints in red)\n\n" + "\n\n".join(lines))
        # Settings changed through the handle show in the controls (their callbacks ignore this).
        self.law.value, self.task.value, self.gain.value = settings.law, settings.task, float(settings.gain)
        self.threshold.value, self.dt.value = float(settings.threshold), float(settings.dt)
        self.running.value = settings.running
        for slider, value in zip(self.sliders, snap.q):
            slider.value = float(np.clip(value, slider.min, slider.max))
        self._last_highlight = highlight
        return highlight
