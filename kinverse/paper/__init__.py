"""The paper's practical example (Section 3): DEXTER, with and without gain adjusting.

Reproduces the two sets of simulations of Figs. 3.2 and 3.3 on the built-in
DEXTER-like arm, whose dimensions are **assumed** (the paper publishes none; see
``kinverse.robots.info("dexter")`` and NOTES section 3):

- **Set 1**: the rail q1 blocked, the arm q2-q4 non-redundant for a 3-D position task; a
  straight line parallel to the floor passing ``distance`` (15 cm) from the q2 axis, on
  which the shoulder singularity lies (||j_2|| is the distance of the tool from it).
- **Set 2**: q1 released (4 joints for 3 task rows); a horizontal line crossing the
  plane of the q1 and q2 axes, with a component along the rail.

Each set runs the Jacobian-transpose scheme of Fig. 2.1 without (curve 1) and with
(curve 2) the gain adjustment k_i / max(||j_i(q)||, eps) of Eq. (2.3), in discrete time.

**The fair comparison.** Both schemes share the sampling time, trajectory, initial
configuration and the base gain k. Plain: K = k I. Adjusted: k_i = k max(||j_i(q0)||, eps),
so that at the start both schemes apply exactly the same joint gains (the robust gains
normalized at the initial configuration); any difference later comes from the adjustment
alone. Beyond the paper: a sweep of the line's distance from the singular axis and of the
gain level, and both sets run with the pseudo-inverse (Eq. 1.3) and damped least squares
(Nakamura and Hanafusa) for context.

Python: ``report = kinverse.paper.run()`` then ``kinverse.paper.write_outputs(report, folder)``;
command line: ``kinverse paper [--out FOLDER] [--json] ...``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse._io import prepare_folder, progress, write_atomic
from kinverse.clik import trajectories
from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
from kinverse.clik.loop import TrackResult, track
from kinverse.clik.tasks import Task
from kinverse.exceptions import InputError, require
from kinverse.kinematics import column_norms
from kinverse.model import robots
from kinverse.model.robot import Robot

__all__ = ["Report", "Run", "Settings", "SweepPoint", "add_arguments", "run", "run_cli", "write_outputs"]

FloatArray = NDArray[np.float64]

# The assumed DEXTER-like geometry (kinverse/model/robot_data/dexter.json, NOTES section 3).
_HEIGHT = 0.5  # h, shoulder height [m]
_L2 = 0.4  # upper arm [m]
_L3 = 0.4  # forearm to the tool point [m]
_BLEND = 0.1  # trapezoidal profile: accelerate over the first and last 10 % of the time
_OUTPUTS = ("fig3_2.png", "fig3_2.svg", "fig3_3.png", "fig3_3.svg", "sweep.png", "sweep.svg",
            "context.png", "context.svg", "table.csv", "sweep.csv", "summary.json")


def _is_number(value: object) -> bool:
    """A real number (numpy's too), not a bool: True would pass as 1 m."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class Settings:
    """Parameters of the experiments (defaults mimic Section 3; all in SI units).

    Attributes:
        dt: Sampling time T [s] of the discrete-time loop.
        gain: Base gain k [1/s] of every joint.
        threshold: eps [m], the floor on ||j_i|| in Eq. (2.3).
        speed: Cruise speed of the tool along the lines [m/s].
        distance: Set 1: distance of the line from the q2 axis [m] (paper: 15 cm).
        height: Height of both lines above the floor [m].
        half_length: Set 1 runs from x = -half_length to +half_length [m].
        sweep_distances: Line distances [m] of the sweep (beyond the paper).
        sweep_gains: Base gains [1/s] of the sweep.
        sweep: Run the sweep.
        context: Run the pseudo-inverse and damped least-squares schemes too.
    """

    dt: float = 1e-3
    gain: float = 50.0
    threshold: float = 0.02
    speed: float = 0.1
    distance: float = 0.15
    height: float = 0.2
    half_length: float = 0.4
    sweep_distances: tuple[float, ...] = (0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3)
    sweep_gains: tuple[float, ...] = (25.0, 50.0, 100.0, 200.0)
    sweep: bool = True
    context: bool = True

    def __post_init__(self) -> None:
        for name in ("dt", "gain", "threshold", "speed", "distance", "half_length"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a positive finite number, got {value!r}")
        if not (_is_number(self.height) and math.isfinite(self.height)):
            raise InputError(f"height must be a finite number, got {self.height!r}")
        if self.dt > 0.05:
            raise InputError(f"dt = {self.dt} s is too coarse for these experiments (at most 0.05 s)")
        for name in ("sweep_distances", "sweep_gains"):
            values = getattr(self, name)
            ok = isinstance(values, (tuple, list)) and values and all(
                _is_number(v) and math.isfinite(v) and v > 0 for v in values)
            if self.sweep and not ok:
                raise InputError(f"{name} must be a tuple of positive finite numbers, got {values!r}"[:200])
        for d in (self.distance, *(self.sweep_distances if self.sweep else ())):
            _check_reachable(_set1_points(d, self.height, self.half_length), f"set 1 line at {d} m")
        _check_reachable(_set2_points(self.height), "set 2 line")


@dataclass(frozen=True, eq=False)
class Run:
    """One simulation and its measures.

    Attributes:
        set: ``"set1"`` or ``"set2"``.
        scheme: ``"plain"`` (curve 1), ``"adjusted"`` (curve 2), ``"pinv"`` or ``"dls"``.
        controller: The controller's repr.
        result: The full record of the loop.
        max_error: Peak tracking error norm [m].
        rms_error: RMS tracking error norm [m].
        peak_time: Time of the peak error [s].
        peak_rates: Peak |qdot_i| per joint (n,) [m/s or rad/s].
        waist_rise_time: Set 1: first time |qdot_2| (the waist, q2) reaches half the rate the
            line needs at its closest approach, speed / distance [s]; None in set 2 or if never.
        closest_time: Time of the closest approach to the q2 axis (set 1) or of the
            crossing of the q1-q2 plane (set 2) [s].
    """

    set: str
    scheme: str
    controller: str
    result: TrackResult
    max_error: float
    rms_error: float
    peak_time: float
    peak_rates: FloatArray
    waist_rise_time: float | None
    closest_time: float


@dataclass(frozen=True)
class SweepPoint:
    """Peak errors [m] of both schemes for one line distance [m] and base gain [1/s]."""

    distance: float
    gain: float
    plain: float
    adjusted: float

    @property
    def ratio(self) -> float:
        """Peak error without / with gain adjusting (> 1: the adjustment helps)."""
        return self.plain / self.adjusted


@dataclass(frozen=True, eq=False)
class Report:
    """Everything the experiments produced.

    Attributes:
        settings: The parameters used.
        runs: Every simulation of sets 1 and 2.
        sweep: The distance x gain sweep (empty when not run).
        gain_rule: The rule by which both schemes share their gains, in words.
        assumed: The assumed DEXTER dimensions, (name, value) pairs.
        claims: The paper's claims, each with its measure and verdict.
    """

    settings: Settings
    runs: tuple[Run, ...]
    sweep: tuple[SweepPoint, ...]
    gain_rule: str
    assumed: tuple[tuple[str, str], ...]
    claims: tuple[dict[str, Any], ...] = field(default=())

    def get(self, set_name: str, scheme: str) -> Run:
        """The run of a set and scheme."""
        for r in self.runs:
            if r.set == set_name and r.scheme == scheme:
                return r
        raise KeyError(f"no run {set_name}/{scheme}")


# ---------------------------------------------------------------------------- geometry
def _set1_points(distance: float, height: float, half_length: float) -> tuple[FloatArray, FloatArray]:
    return np.array([-half_length, distance, height]), np.array([half_length, distance, height])


def _set2_points(height: float) -> tuple[FloatArray, FloatArray]:
    return np.array([-0.3, 0.3, height]), np.array([0.3, -0.3, height])


def _check_reachable(points: tuple[FloatArray, FloatArray], what: str) -> None:
    """Every point of the segment within the arm's reach from the shoulder (q1 = 0)."""
    shoulder = np.array([0.0, 0.0, _HEIGHT])
    for s in np.linspace(0.0, 1.0, 101):
        p = points[0] + s * (points[1] - points[0])
        if np.linalg.norm(p - shoulder) > 0.98 * (_L2 + _L3):
            raise InputError(f"{what} leaves the workspace: {np.round(p, 3).tolist()} is "
                             f"{np.linalg.norm(p - shoulder):.3f} m from the shoulder, the reach is {_L2 + _L3} m")


def arm_configuration(position: Sequence[float], rail: float = 0.0) -> FloatArray:
    """Closed-form q2, q3, q4 [rad] that put the DEXTER-like tool at ``position`` (elbow up).

    From NOTES section 3: r = L2 cos q3 + L3 cos(q3 + q4), p = (q1 - r sin q2, r cos q2,
    h + L2 sin q3 + L3 sin(q3 + q4)).
    """
    x, y, z = (float(v) for v in position)
    q2 = math.atan2(-(x - rail), y)
    r = math.hypot(x - rail, y)
    c4 = (r * r + (z - _HEIGHT) ** 2 - _L2**2 - _L3**2) / (2 * _L2 * _L3)
    q4 = -math.acos(max(-1.0, min(1.0, c4)))
    q3 = math.atan2(z - _HEIGHT, r) - math.atan2(_L3 * math.sin(q4), _L2 + _L3 * math.cos(q4))
    return np.array([q2, q3, q4])


def _line(start: FloatArray, end: FloatArray, settings: Settings) -> trajectories.Trajectory:
    """A straight line with a trapezoidal speed profile cruising at ``settings.speed``.

    The tool accelerates over the first and last 10 % of the time, so it passes the
    singular region at the cruise speed.
    """
    length = float(np.linalg.norm(end - start))
    duration = length / (settings.speed * (1.0 - _BLEND))
    t = np.arange(0.0, duration + 0.5 * settings.dt, settings.dt)
    s, ds = trajectories.trapezoidal(t / duration, blend=_BLEND)
    poses = np.broadcast_to(np.eye(4), (t.size, 4, 4)).copy()
    poses[:, :3, 3] = start + s[:, None] * (end - start)
    twists = np.zeros((t.size, 6))
    twists[:, :3] = (ds / duration)[:, None] * (end - start)
    return trajectories.Trajectory(t=t, poses=poses, twists=twists)


# ---------------------------------------------------------------------------- runs
def _shared_gains(robot: Robot, q0: FloatArray, settings: Settings) -> FloatArray:
    """Adjusted-scheme gains k max(||j_i(q0)||, eps): equal to the plain gains at the start."""
    norms = column_norms(robot.jacobian(q0), rows=(0, 1, 2))
    return settings.gain * np.maximum(norms, settings.threshold)


def _measure(set_name: str, scheme: str, controller: object, result: TrackResult,
             closest_time: float, required_rate: float | None) -> Run:
    norm = result.error_norm
    k = int(np.argmax(norm))
    rise = np.empty(0, dtype=int)
    if required_rate is not None:  # set 1: the waist is joint 0 of the arm with the rail locked
        rise = np.flatnonzero(np.abs(result.qdot[:, 0]) >= 0.5 * required_rate)
    return Run(
        set=set_name,
        scheme=scheme,
        controller=repr(controller),
        result=result,
        max_error=float(norm[k]),
        rms_error=float(np.sqrt(np.mean(norm**2))),
        peak_time=float(result.t[k]),
        peak_rates=np.abs(result.qdot).max(axis=0),
        waist_rise_time=float(result.t[rise[0]]) if rise.size else None,
        closest_time=closest_time,
    )


def _controllers(robot: Robot, q0: FloatArray, settings: Settings, context: bool) -> Iterator[tuple[str, object]]:
    yield "plain", JacobianTranspose(settings.gain)
    yield "adjusted", JacobianTranspose(_shared_gains(robot, q0, settings), robust=True,
                                        threshold=settings.threshold)
    if context:
        yield "pinv", PseudoInverse(settings.gain)
        yield "dls", DampedLeastSquares(settings.gain, damping=settings.threshold**2, rule="singular_value",
                                        threshold=settings.threshold)


def _set1(settings: Settings, distance: float) -> tuple[Robot, trajectories.Trajectory, FloatArray, float]:
    arm = robots.load("dexter").lock({"q1_rail": 0.0})
    start, end = _set1_points(distance, settings.height, settings.half_length)
    trajectory = _line(start, end, settings)
    return arm, trajectory, arm_configuration(start), 0.5 * trajectory.duration


def _set2(settings: Settings) -> tuple[Robot, trajectories.Trajectory, FloatArray, float]:
    robot = robots.load("dexter")
    start, end = _set2_points(settings.height)
    trajectory = _line(start, end, settings)
    q0 = np.concatenate([[0.0], arm_configuration(start)])
    return robot, trajectory, q0, 0.5 * trajectory.duration


def _sweep_point(settings: Settings, distance: float, gain: float) -> SweepPoint:
    local = Settings(**{**asdict(settings), "gain": gain, "distance": distance, "sweep": False})
    arm, trajectory, q0, _ = _set1(local, distance)
    peaks = []
    for _, controller in list(_controllers(arm, q0, local, context=False)):
        peaks.append(float(track(arm, trajectory, q0, controller, task=Task.position()).error_norm.max()))
    return SweepPoint(distance, gain, peaks[0], peaks[1])


def _claims(report_runs: dict[tuple[str, str], Run]) -> tuple[dict[str, Any], ...]:
    s1p, s1a = report_runs["set1", "plain"], report_runs["set1", "adjusted"]
    s2p, s2a = report_runs["set2", "plain"], report_runs["set2", "adjusted"]
    ratio1 = s1p.max_error / s1a.max_error
    ratio2 = s2p.max_error / s2a.max_error
    rise_a, rise_p = s1a.waist_rise_time, s1p.waist_rise_time
    earlier = rise_a is not None and (rise_p is None or rise_a < rise_p) and rise_a < s1a.closest_time
    return (
        {"claim": "set 1: the tracking error becomes considerably smaller with gain adjusting (Fig. 3.2a)",
         "measure": f"peak error ratio without/with = {ratio1:.2f} (margin: at least 2)", "holds": ratio1 >= 2.0},
        {"claim": "set 1: the shoulder joint q2 anticipates its motion (Fig. 3.2b)",
         "measure": (f"|qdot2| reaches half the rate speed/distance at t = {rise_a} s with adjusting, "
                     f"{rise_p} s without; closest approach at {s1a.closest_time:.3f} s"), "holds": bool(earlier)},
        {"claim": "set 2: the tracking error also improves (Fig. 3.3a)",
         "measure": f"peak error ratio without/with = {ratio2:.2f} (margin: at least 1.2)", "holds": ratio2 >= 1.2},
        {"claim": "set 2: the sliding joint velocity qdot1 decreases (Fig. 3.3b)",
         "measure": f"peak |qdot1| {s2p.peak_rates[0]:.4f} m/s without, {s2a.peak_rates[0]:.4f} m/s with",
         "holds": bool(s2a.peak_rates[0] < s2p.peak_rates[0])},
    )


def run(settings: Settings | None = None, show_progress: bool | None = None) -> Report:
    """Run both sets of simulations, the sweep and the context runs.

    Args:
        settings: Parameters; :class:`Settings` defaults when None.
        show_progress: Draw a progress bar on stderr (default: only on a terminal).

    Returns:
        A :class:`Report`.
    """
    settings = Settings() if settings is None else settings
    jobs: list[tuple[str, Any]] = [("set1", None), ("set2", None)]
    if settings.sweep:
        jobs += [("sweep", (d, g)) for g in settings.sweep_gains for d in settings.sweep_distances]
    runs: dict[tuple[str, str], Run] = {}
    sweep: list[SweepPoint] = []
    for kind, job in progress(jobs, len(jobs), "kinverse paper", enabled=show_progress):
        if kind == "sweep":
            sweep.append(_sweep_point(settings, *job))
            continue
        robot, trajectory, q0, closest = _set1(settings, settings.distance) if kind == "set1" else _set2(settings)
        required = settings.speed / settings.distance if kind == "set1" else None
        for scheme, controller in _controllers(robot, q0, settings, settings.context):
            result = track(robot, trajectory, q0, controller, task=Task.position())
            runs[kind, scheme] = _measure(kind, scheme, controller, result, closest, required)
    rule = (f"shared base gain k = {settings.gain:g} 1/s; plain K = k I; adjusted k_i = k max(||j_i(q0)||, eps) with "
            f"eps = {settings.threshold:g} m, so both apply the same joint gains at the initial configuration q0; same T = {settings.dt:g} s, "
            "trajectory and q0")
    return Report(settings=settings, runs=tuple(runs.values()), sweep=tuple(sweep), gain_rule=rule,
                  assumed=robots.info("dexter").assumed, claims=_claims(runs))


# ---------------------------------------------------------------------------- outputs
_TABLE_HEADER = ["set", "scheme", "max_error_m", "rms_error_m", "peak_time_s", "peak_qdot",
                 "max_error_ratio_plain_over_this", "limits_clamped"]


def _clamped(r: Run) -> str:
    """Joints the loop clamped at a position limit, with the first time it happened."""
    names = r.result.robot.joint_names
    first: dict[int, float] = {}
    for event in r.result.events:
        if event.kind == "clamped" and event.joint not in first:
            first[event.joint] = float(r.result.t[event.step])
    return " ".join(f"{names[j]}@{t:.2f}s" for j, t in sorted(first.items()))


def _table_rows(report: Report) -> list[list[Any]]:
    rows = []
    for r in report.runs:
        plain = report.get(r.set, "plain").max_error
        rows.append([r.set, r.scheme, f"{r.max_error:.6g}", f"{r.rms_error:.6g}", f"{r.peak_time:.4f}",
                     " ".join(f"{v:.4g}" for v in r.peak_rates), f"{plain / r.max_error:.3f}", _clamped(r)])
    return rows


def summary(report: Report) -> dict[str, Any]:
    """The machine-readable summary (what ``--json`` prints)."""
    return {
        "settings": asdict(report.settings),
        "assumed_dexter_dimensions": dict(report.assumed),
        "gain_rule": report.gain_rule,
        "runs": [{"set": r.set, "scheme": r.scheme, "controller": r.controller, "max_error_m": r.max_error,
                  "rms_error_m": r.rms_error, "peak_time_s": r.peak_time, "peak_qdot": r.peak_rates.tolist(),
                  "waist_rise_time_s": r.waist_rise_time, "closest_time_s": r.closest_time,
                  "status": r.result.status, "joints": list(r.result.robot.joint_names)} for r in report.runs],
        "sweep": [{"distance_m": p.distance, "gain": p.gain, "plain_max_error_m": p.plain,
                   "adjusted_max_error_m": p.adjusted, "ratio": p.ratio} for p in report.sweep],
        "claims": list(report.claims),
    }


def describe(report: Report) -> str:
    """The printed explanation: what ran, the assumptions, the table, the claims, the sweep."""
    s = report.settings
    lines = [
        "kinverse paper: Chiacchio and Siciliano, Section 3 (DEXTER), Figs. 3.2 and 3.3",
        "Robot: DEXTER-like arm, sliding q1 (rail along x) + PUMA-like q2 (waist), q3 (shoulder), q4 (elbow).",
        "ASSUMED dimensions (the paper gives none): " + "; ".join(f"{k} = {v}" for k, v in report.assumed),
        f"Set 1: q1 blocked at 0; line x = {-s.half_length:g} -> {s.half_length:g} m at y = {s.distance:g} m, "
        f"z = {s.height:g} m ({s.distance * 100:g} cm from the q2 axis), {s.speed:g} m/s.",
        f"Set 2: q1 free; line (-0.3, 0.3, {s.height:g}) -> (0.3, -0.3, {s.height:g}) m, crossing the q1-q2 plane.",
        f"Scheme: Jacobian transpose (Fig. 2.1), Euler, T = {s.dt:g} s; curve 1 without, curve 2 with the "
        f"gain adjustment k_i / max(||j_i||, eps) of Eq. (2.3).",
        f"Gains: {report.gain_rule}.",
        "",
        f"{'set':5s} {'scheme':9s} {'max err [mm]':>12s} {'rms [mm]':>9s} {'t peak [s]':>10s} "
        f"{'vs plain':>9s}  {'peak |qdot_i| [m/s, rad/s]':28s} clamped at a limit",
    ]
    for row in _table_rows(report):
        lines.append(f"{row[0]:5s} {row[1]:9s} {float(row[2]) * 1e3:12.3f} {float(row[3]) * 1e3:9.3f} "
                     f"{float(row[4]):10.3f} {float(row[6]):8.2f}x  {row[5]:28s} {row[7] or '-'}")
    lines.append("")
    lines.append("The paper's claims:")
    for c in report.claims:
        lines.append(f"  [{'holds' if c['holds'] else 'FAILS'}] {c['claim']}: {c['measure']}")
    if report.sweep:
        lines.append("")
        lines.append("Beyond the paper: peak error without / with gain adjusting, by line distance and gain")
        distances = sorted({p.distance for p in report.sweep})
        gains = sorted({p.gain for p in report.sweep})
        lines.append("  k [1/s] " + " ".join(f"{d * 100:6.1f}cm" for d in distances))
        for g in gains:
            ratios = {p.distance: p.ratio for p in report.sweep if p.gain == g}
            lines.append(f"  {g:7g} " + " ".join(f"{ratios[d]:8.2f}" for d in distances))
        best = max(report.sweep, key=lambda p: p.ratio)
        lines.append(f"  Largest gain from adjusting: {best.ratio:.2f}x at {best.distance * 100:g} cm, k = {best.gain:g}.")
        helps = sorted({p.distance for p in report.sweep if p.ratio >= 2.0})
        if helps:
            lines.append(f"  At least 2x for some gain at distances {', '.join(f'{d * 100:g}' for d in helps)} cm.")
        lost = sorted({p.distance for p in report.sweep if p.ratio < 1.1 and min(p.plain, p.adjusted) > p.distance})
        if lost:
            lines.append(f"  No help (ratio < 1.1) at {', '.join(f'{d * 100:g}' for d in lost)} cm for some gains: "
                         "there both schemes lose the line (peak error larger than the distance itself), as "
                         "the waist would have to turn half a revolution while the tool passes the axis.")
        far = max(report.sweep, key=lambda p: (p.distance, -p.ratio))
        lines.append(f"  Far from the axis ({far.distance * 100:g} cm) the ratio falls to {far.ratio:.2f}: the column "
                     "norms change little along the line, so the normalization changes little.")
    return "\n".join(lines)


def _figure_pair(report: Report, set_name: str, joint: int, joint_label: str, title: str) -> Any:
    from matplotlib.figure import Figure  # a bare Figure needs no GUI backend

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


def _figure_sweep(report: Report) -> Any:
    from matplotlib.figure import Figure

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


def _figure_context(report: Report) -> Any:
    from matplotlib.figure import Figure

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


def write_outputs(report: Report, folder: str = "kinverse-paper", force: bool = False) -> list[str]:
    """Write figures (PNG and SVG), the table and sweep (CSV) and the summary (JSON).

    Each file is written under a temporary name and renamed when complete.

    Raises:
        InputError: if the folder cannot be written, or files exist and ``force`` is false.
    """
    require("matplotlib", "plot")
    names = [n for n in _OUTPUTS if report.sweep or not n.startswith("sweep")]
    if not any(r.scheme == "pinv" for r in report.runs):
        names = [n for n in names if not n.startswith("context")]
    path = prepare_folder(folder, names, force)
    written = []

    def save(fig: Any, stem: str) -> None:
        for ext in ("png", "svg"):
            written.append(str(write_atomic(path / f"{stem}.{ext}",
                                            lambda tmp, e=ext: fig.savefig(tmp, format=e, dpi=120))))

    save(_figure_pair(report, "set1", 0, "shoulder joint velocity qdot2 [rad/s]", "Fig. 3.2"), "fig3_2")
    save(_figure_pair(report, "set2", 0, "sliding joint velocity qdot1 [m/s]", "Fig. 3.3"), "fig3_3")
    if report.sweep:
        save(_figure_sweep(report), "sweep")
    if "context.png" in names:
        save(_figure_context(report), "context")

    def write_csv(name: str, header: list[str], rows: list[list[Any]]) -> None:
        def fill(tmp: str) -> None:
            with open(tmp, "w", newline="") as handle:
                writer = csv.writer(handle)
                writer.writerow(header)
                writer.writerows(rows)
        written.append(str(write_atomic(path / name, fill)))

    write_csv("table.csv", _TABLE_HEADER, _table_rows(report))
    if report.sweep:
        write_csv("sweep.csv", ["distance_m", "gain", "plain_max_error_m", "adjusted_max_error_m", "ratio"],
                  [[p.distance, p.gain, p.plain, p.adjusted, p.ratio] for p in report.sweep])
    data = json.dumps(summary(report), indent=2)
    written.append(str(write_atomic(path / "summary.json", lambda tmp: open(tmp, "w").write(data))))
    return written


# ---------------------------------------------------------------------------- command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``kinverse paper``."""
    d = Settings()
    parser.add_argument("--out", default="kinverse-paper", help="output folder (default ./kinverse-paper)")
    parser.add_argument("--force", action="store_true", help="replace existing output files")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON instead of the table")
    parser.add_argument("--dt", type=float, default=d.dt, help=f"sampling time T [s] (default {d.dt})")
    parser.add_argument("--gain", type=float, default=d.gain, help=f"base gain k [1/s] (default {d.gain})")
    parser.add_argument("--threshold", type=float, default=d.threshold, help=f"eps [m] (default {d.threshold})")
    parser.add_argument("--speed", type=float, default=d.speed, help=f"tool speed [m/s] (default {d.speed})")
    parser.add_argument("--distance", type=float, default=d.distance,
                        help=f"set 1: line distance from the q2 axis [m] (default {d.distance})")
    parser.add_argument("--no-sweep", action="store_true", help="skip the distance x gain sweep")
    parser.add_argument("--no-context", action="store_true", help="skip the pseudo-inverse and DLS runs")


def run_cli(args: argparse.Namespace) -> int:
    """Run ``kinverse paper``; 0 when every claim holds, 1 otherwise."""
    settings = Settings(dt=args.dt, gain=args.gain, threshold=args.threshold, speed=args.speed,
                        distance=args.distance, sweep=not args.no_sweep, context=not args.no_context)
    require("matplotlib", "plot")  # fail before running, not after
    prepare_folder(args.out, _OUTPUTS, force=args.force)
    report = run(settings)
    written = write_outputs(report, args.out, force=args.force)
    if args.json:
        print(json.dumps(summary(report), indent=2))
    else:
        print(describe(report))
        print(f"\nWrote {len(written)} files to {args.out}/: " + ", ".join(p.split("/")[-1] for p in written))
    sys.stdout.flush()
    return 0 if all(c["holds"] for c in report.claims) else 1
