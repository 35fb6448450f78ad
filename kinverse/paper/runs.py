"""The runs: both sets of simulations, the sweep and the context schemes, and their measures."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse._io import progress
from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
from kinverse.clik.laws import Law
from kinverse.clik.loop import TrackResult, track
from kinverse.clik.tasks import Task
from kinverse.clik.trajectories import Trajectory
from kinverse.model import robots
from kinverse.model.robot import Robot
from kinverse.paper.design import GainBound, gain_bound_experiment
from kinverse.paper.settings import Settings, set1, set2, shared_gains

__all__ = ["Report", "Run", "SweepPoint", "run"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Run:
    """One simulation and its measures.

    Attributes:
        set: ``"set1"``, ``"set2"``, or ``"set2_rail"`` (set 2 with the stated rail range).
        scheme: ``"plain"`` (curve 1), ``"adjusted"`` (curve 2), and for context
            ``"plain_ff"``, ``"adjusted_ff"`` (the same with the desired velocity fed forward),
            ``"pinv"``, ``"dls"`` (damping inactive on these lines), ``"dls_active"``, and
            ``"pinv_noff"``, ``"dls_noff"`` (without the desired velocity fed forward).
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
        runs: Every simulation of sets 1 and 2 (and of set 2 with the stated rail range).
        sweep: The distance x gain sweep (empty when not run).
        gain_rule: The rule by which both schemes share their gains, in words.
        assumed: The assumed DEXTER dimensions, (name, value) pairs.
        claims: The paper's claims, each with its measure and verdict.
        gain_bound: The design-tool experiment (None when not run).
    """

    settings: Settings
    runs: tuple[Run, ...]
    sweep: tuple[SweepPoint, ...]
    gain_rule: str
    assumed: tuple[tuple[str, str], ...]
    claims: tuple[dict[str, Any], ...] = field(default=())
    gain_bound: GainBound | None = None

    def get(self, set_name: str, scheme: str) -> Run:
        """The run of a set and scheme."""
        for r in self.runs:
            if r.set == set_name and r.scheme == scheme:
                return r
        raise KeyError(f"no run {set_name}/{scheme}")



# Set 2 with the rail range stated so that no scheme reaches the stop (Settings.rail_range).
RAIL_SET = "set2_rail"
#: The damped least squares whose damping acts on these lines: sigma_min of the position
#: Jacobian along set 1 falls to about 0.14 m near the closest approach, so a threshold of
#: 0.2 m damps over about a third of the line (lambda^2 up to 0.02 m^2, Chiaverini's rule).
ACTIVE_DLS = {"damping": 0.02, "rule": "singular_value", "threshold": 0.2}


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


def _controllers(robot: Robot, q0: FloatArray, settings: Settings, context: bool) -> Iterator[tuple[str, Law]]:
    shared = shared_gains(robot, q0, settings)
    yield "plain", JacobianTranspose(settings.gain)
    yield "adjusted", JacobianTranspose(shared, robust=True, threshold=settings.threshold)
    if context:
        yield "pinv", PseudoInverse(settings.gain)
        yield "dls", DampedLeastSquares(settings.gain, damping=settings.threshold**2, rule="singular_value",
                                        threshold=settings.threshold)
        yield "plain_ff", JacobianTranspose(settings.gain, feedforward=True)
        yield "adjusted_ff", JacobianTranspose(shared, robust=True, threshold=settings.threshold, feedforward=True)
        yield "dls_active", DampedLeastSquares(settings.gain, **ACTIVE_DLS)  # type: ignore[arg-type]
        # The inverse laws always add the desired velocity; fed a trajectory without it they
        # run on the error alone, as the paper's transpose scheme does.
        yield "pinv_noff", PseudoInverse(settings.gain)
        yield "dls_noff", DampedLeastSquares(settings.gain, damping=settings.threshold**2, rule="singular_value",
                                             threshold=settings.threshold)


def _without_feedforward(trajectory: Trajectory) -> Trajectory:
    """The same desired poses with zero desired velocity: a law's feed-forward term vanishes."""
    return Trajectory(t=trajectory.t, poses=trajectory.poses, twists=np.zeros_like(trajectory.twists))


def _sweep_point(settings: Settings, distance: float, gain: float) -> SweepPoint:
    local = Settings(**{**asdict(settings), "gain": gain, "distance": distance, "sweep": False})
    arm, trajectory, q0, _ = set1(local, distance)
    peaks = []
    for _, controller in list(_controllers(arm, q0, local, context=False)):
        peaks.append(float(track(arm, trajectory, q0, controller, task=Task.position()).error_norm.max()))
    return SweepPoint(distance, gain, peaks[0], peaks[1])


def stop_time(run: Run, joint: int = 0) -> float | None:
    """First time [s] the loop clamped ``joint`` at a position limit, or None."""
    for event in run.result.events:
        if event.kind == "clamped" and event.joint == joint:
            return float(run.result.t[event.step])
    return None


def _set2_claims(set_name: str, plain: Run, adjusted: Run, where: str) -> tuple[dict[str, Any], ...]:
    ratio = plain.max_error / adjusted.max_error
    stops = [stop_time(r) for r in (plain, adjusted)]
    stop = ("; the rail reaches its stop at " + ", ".join(f"{t:.2f} s" if t is not None else "never" for t in stops)
            + " (without, with)") if any(t is not None for t in stops) else "; the rail never reaches its stop"
    mean_p, mean_a = (float(np.abs(r.result.qdot[:, 0]).mean()) for r in (plain, adjusted))
    return (
        {"claim": f"{where}: the tracking error also improves (Fig. 3.3a)",
         "measure": f"peak error ratio without/with = {ratio:.2f} (margin: at least 1.2){stop}",
         "holds": ratio >= 1.2, "set": set_name},
        {"claim": f"{where}: the sliding joint velocity qdot1 decreases (Fig. 3.3b), read as its peak",
         "measure": (f"peak |qdot1| {plain.peak_rates[0]:.4f} m/s without, {adjusted.peak_rates[0]:.4f} m/s with; "
                     f"its mean {mean_p:.4f} and {mean_a:.4f} m/s ({mean_a / mean_p - 1:+.0%} with adjusting): "
                     "the claim holds for the peak; the mean changes little, as both schemes slide the rail "
                     "by about the same distance"),
         "holds": bool(adjusted.peak_rates[0] < plain.peak_rates[0]), "set": set_name},
    )


def _claims(report_runs: dict[tuple[str, str], Run]) -> tuple[dict[str, Any], ...]:
    s1p, s1a = report_runs["set1", "plain"], report_runs["set1", "adjusted"]
    ratio1 = s1p.max_error / s1a.max_error
    rise_a, rise_p = s1a.waist_rise_time, s1p.waist_rise_time
    earlier = rise_a is not None and (rise_p is None or rise_a < rise_p) and rise_a < s1a.closest_time
    claims = [
        {"claim": "set 1: the tracking error becomes considerably smaller with gain adjusting (Fig. 3.2a)",
         "measure": f"peak error ratio without/with = {ratio1:.2f} (margin: at least 2)", "holds": ratio1 >= 2.0,
         "set": "set1"},
        {"claim": "set 1: the shoulder joint q2 anticipates its motion (Fig. 3.2b)",
         "measure": (f"|qdot2| reaches half the rate speed/distance at t = {rise_a} s with adjusting, "
                     f"{rise_p} s without; closest approach at {s1a.closest_time:.3f} s"), "holds": bool(earlier),
         "set": "set1"},
        *_set2_claims("set2", report_runs["set2", "plain"], report_runs["set2", "adjusted"], "set 2"),
    ]
    if (RAIL_SET, "plain") in report_runs:
        claims += _set2_claims(RAIL_SET, report_runs[RAIL_SET, "plain"], report_runs[RAIL_SET, "adjusted"],
                               "set 2, rail range stated so that it never reaches its stop")
    return tuple(claims)


def run(settings: Settings | None = None, show_progress: bool | None = None) -> Report:
    """Run both sets of simulations, the sweep, the context runs and the gain-bound experiment.

    Args:
        settings: Parameters; :class:`Settings` defaults when None.
        show_progress: Draw a progress bar on stderr (default: only on a terminal).

    Returns:
        A :class:`Report`.
    """
    settings = Settings() if settings is None else settings
    jobs: list[tuple[str, Any]] = [("set1", None), ("set2", None), (RAIL_SET, None)]
    if settings.gain_bound:
        jobs.append(("gain_bound", None))
    if settings.sweep:
        jobs += [("sweep", (d, g)) for g in settings.sweep_gains for d in settings.sweep_distances]
    runs: dict[tuple[str, str], Run] = {}
    sweep: list[SweepPoint] = []
    design: GainBound | None = None
    for kind, job in progress(jobs, len(jobs), "kinverse paper", enabled=show_progress):
        if kind == "sweep":
            sweep.append(_sweep_point(settings, *job))
            continue
        if kind == "gain_bound":
            design = gain_bound_experiment(settings)
            continue
        robot, trajectory, q0, closest = (set1(settings, settings.distance) if kind == "set1" else
                                          set2(settings, settings.rail_range if kind == RAIL_SET else None))
        required = settings.speed / settings.distance if kind == "set1" else None
        for scheme, controller in _controllers(robot, q0, settings, settings.context):
            desired = _without_feedforward(trajectory) if scheme.endswith("_noff") else trajectory
            result = track(robot, desired, q0, controller, task=Task.position())
            runs[kind, scheme] = _measure(kind, scheme, controller, result, closest, required)
    rule = (f"shared base gain k = {settings.gain:g} 1/s; plain K = k I; adjusted k_i = k max(||j_i(q0)||, eps) with "
            f"eps = {settings.threshold:g} m, so both apply the same joint gains at the initial configuration q0; "
            f"same T = {settings.dt:g} s, trajectory and q0")
    return Report(settings=settings, runs=tuple(runs.values()), sweep=tuple(sweep), gain_rule=rule,
                  assumed=robots.info("dexter").assumed, claims=_claims(runs), gain_bound=design)
