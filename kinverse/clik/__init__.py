"""Closed-loop inverse kinematics: tasks, control laws, the loop, trajectories, the gain bound."""

from kinverse.clik.laws import DampedLeastSquares, JacobianTranspose, Law, PseudoInverse
from kinverse.clik.loop import ClosedLoop, converge, track
from kinverse.clik.result import TrackResult
from kinverse.clik.tasks import Task

__all__ = [
    "ClosedLoop",
    "DampedLeastSquares",
    "JacobianTranspose",
    "Law",
    "PseudoInverse",
    "Task",
    "TrackResult",
    "converge",
    "track",
]
