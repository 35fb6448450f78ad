"""Closed-loop inverse kinematics: tasks, control laws, the loop, trajectories, the gain bound."""

from kinverse.clik.controllers import DampedLeastSquares, JacobianTranspose, PseudoInverse
from kinverse.clik.loop import ClosedLoop, TrackResult, converge, track
from kinverse.clik.tasks import Task

__all__ = [
    "ClosedLoop",
    "DampedLeastSquares",
    "JacobianTranspose",
    "PseudoInverse",
    "Task",
    "TrackResult",
    "converge",
    "track",
]
