"""The runs: both sets of simulations, the sweep and the context schemes, and their measures."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse._io import progress
from kinverse.clik import trajectories
from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
from kinverse.clik.loop import TrackResult, track
from kinverse.clik.tasks import Task
from kinverse.kinematics import column_norms
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.paper.settings import Settings, arm_configuration, line, set1_points, set2_points

__all__ = ["Report", "Run", "SweepPoint", "run"]

FloatArray = NDArray[np.float64]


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
    start, end = set1_points(distance, settings.height, settings.half_length)
    trajectory = line(start, end, settings)
    return arm, trajectory, arm_configuration(start), 0.5 * trajectory.duration


def _set2(settings: Settings) -> tuple[Robot, trajectories.Trajectory, FloatArray, float]:
    robot = robots.load("dexter")
    start, end = set2_points(settings.height)
    trajectory = line(start, end, settings)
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
