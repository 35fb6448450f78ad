"""The discrete-time gain bound as a design tool (Section 2.2), on the set-1 line.

With Euler integration at sampling time T the error of the loop obeys, to first order,
e_{k+1} = (I - T M) e_k (``docs/clik.md``); the loop is stable while every eigenvalue of T M
stays in (0, 2). :func:`kinverse.stability.gain_bound` gives the largest stable multiplier c*
of a controller's gains at one configuration; here it is evaluated along the set-1 line for
both schemes (plain K = k I, adjusted k_i / max(||j_i||, eps) with the shared gains of
:mod:`kinverse.paper.runs`), expressed as the largest stable base gain k* = c* k [1/s].

The paper's argument: with plain gains the bound follows ||j_i||^2, with adjusted gains only
||j_i||, so it changes less along a path and the gains can be set once from it. The check:
both schemes run the line at 0.9 and 1.1 times the smallest k* along it; at 0.9 the loop
converges, at 1.1 it oscillates and diverges where the bound is violated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from kinverse.clik import stability
from kinverse.clik.controllers import JacobianTranspose
from kinverse.clik.loop import TrackResult, track
from kinverse.clik.tasks import Task
from kinverse.paper.settings import Settings, arm_configuration, set1, shared_gains

__all__ = ["GainBound", "MULTIPLIERS", "gain_bound_experiment", "gain_bound_summary"]

FloatArray = NDArray[np.float64]

#: Multiples of the smallest bound along the line at which both schemes run.
MULTIPLIERS = (0.9, 1.1)
_SAMPLES = 161  # configurations along the line where the bound is evaluated


@dataclass(frozen=True, eq=False)
class GainBound:
    """The gain bound along the set-1 line and the runs just below and above it.

    Attributes:
        x: Position of the tool along the line (S,) [m].
        plain: Largest stable base gain k* [1/s] of the plain scheme at each x (S,).
        adjusted: The same for the adjusted scheme (S,).
        runs: ``{(scheme, multiplier): TrackResult}`` at multiplier x min(k*) for both schemes.
        base_gain: The base gain k [1/s] of the shared-gain rule.
    """

    x: FloatArray
    plain: FloatArray
    adjusted: FloatArray
    runs: dict[tuple[str, float], TrackResult]
    base_gain: float


def _controller(scheme: str, gains: Any, settings: Settings) -> JacobianTranspose:
    if scheme == "plain":
        return JacobianTranspose(gains)
    return JacobianTranspose(gains, robust=True, threshold=settings.threshold)


def gain_bound_experiment(settings: Settings) -> GainBound:
    """Evaluate k* along the set-1 line and run both schemes at :data:`MULTIPLIERS` x min k*."""
    arm, trajectory, q0, _ = set1(settings, settings.distance)
    points = trajectory.poses[np.linspace(0, len(trajectory.t) - 1, _SAMPLES).round().astype(int), :3, 3]
    configurations = [arm_configuration(p) for p in points]
    k = settings.gain
    shared = shared_gains(arm, q0, settings)
    plain = np.array([stability.gain_bound(arm, q, settings.dt, _controller("plain", k, settings))
                      for q in configurations]) * k
    adjusted = np.array([stability.gain_bound(arm, q, settings.dt, _controller("adjusted", shared, settings))
                         for q in configurations]) * k
    runs: dict[tuple[str, float], TrackResult] = {}
    for scheme, bound in (("plain", plain), ("adjusted", adjusted)):
        for multiplier in MULTIPLIERS:
            scale = multiplier * float(bound.min()) / k
            gains = k * scale if scheme == "plain" else shared * scale
            runs[scheme, multiplier] = track(arm, trajectory, q0, _controller(scheme, gains, settings),
                                             task=Task.position())
    return GainBound(x=points[:, 0].copy(), plain=plain, adjusted=adjusted, runs=runs, base_gain=k)


def _run_fields(result: TrackResult) -> dict[str, Any]:
    error = np.asarray(result.error_norm, dtype=float)
    finite = error[np.isfinite(error)]
    return {"status": str(result.status), "diverged": result.diverged_at is not None,
            "steps": int(len(result.t)), "max_error_m": float(finite.max()) if finite.size else None,
            "final_error_m": float(error[-1]) if error.size and np.isfinite(error[-1]) else None}


def gain_bound_summary(experiment: GainBound) -> dict[str, Any]:
    """The ``gain_bound`` key of ``kinverse paper --json``."""
    out: dict[str, Any] = {
        "line": "set 1", "base_gain": experiment.base_gain,
        "rule": "k* = c* k, c* = 2 / (T max|eig(M)|) of the loop matrix M (docs/clik.md); adjusted: shared gains",
        "x_m": experiment.x.tolist(),
    }
    for scheme in ("plain", "adjusted"):
        bound = getattr(experiment, scheme)
        out[scheme] = {
            "k_star": bound.tolist(), "min": float(bound.min()), "max": float(bound.max()),
            "max_over_min": float(bound.max() / bound.min()), "at_x_m": float(experiment.x[np.argmin(bound)]),
            "runs": [{"multiplier": m, "gain": m * float(bound.min()), **_run_fields(experiment.runs[scheme, m])}
                     for m in MULTIPLIERS],
        }
    return out
