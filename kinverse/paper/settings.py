"""The experiments' parameters and the assumed DEXTER geometry (lines, start configurations).

The geometry is **assumed**: the paper publishes no dimensions. ``docs/paper.md`` states the
assumed dimensions, the closed-form start configuration and the two lines.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinverse.clik import trajectories
from kinverse.exceptions import InputError
from kinverse.kinematics import column_norms
from kinverse.model import robots
from kinverse.model.robot import Robot

__all__ = ["JOINT_VOCABULARY", "OUTPUTS", "Settings", "arm_configuration", "dexter", "set1", "set2",
           "shared_gains"]

FloatArray = NDArray[np.float64]

# The assumed DEXTER-like geometry (kinverse/model/robot_data/dexter.json, docs/paper.md).
_HEIGHT = 0.5  # h, shoulder height [m]
_L2 = 0.4  # upper arm [m]
_L3 = 0.4  # forearm to the tool point [m]
_BLEND = 0.1  # trapezoidal profile: accelerate over the first and last 10 % of the time
OUTPUTS = ("fig3_2.png", "fig3_2.svg", "fig3_3.png", "fig3_3.svg", "fig3_3_rail.png", "fig3_3_rail.svg",
           "gain_bound.png", "gain_bound.svg", "sweep.png", "sweep.svg", "context.png", "context.svg",
           "table.csv", "sweep.csv", "summary.json")

#: The paper's names of the joints (Section 3) against the model's (``robots.load("dexter")``).
#: The paper calls q2 the "shoulder joint" (its axis holds the shoulder singularity); the
#: model, like a PUMA's manual, calls that vertical axis the waist.
JOINT_VOCABULARY = (("q1_rail", "sliding joint q1"), ("q2_waist", "shoulder joint q2"),
                    ("q3_shoulder", "joint q3"), ("q4_elbow", "joint q4"))


def _is_number(value: object) -> bool:
    """A real number (numpy's too), not a bool: True would pass as 1 m."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))

def _shown(value: object) -> str:
    """A value as a message shows it: numpy scalars as plain numbers, not ``np.float64(...)``."""
    return repr(value.item() if isinstance(value, np.generic) else value)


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
        context: Run the context schemes too: the pseudo-inverse and damped least squares
            (both always feed the desired velocity forward), the transpose schemes with that
            feed-forward (like for like), and a damped least squares whose damping is active
            where the line passes the singularity.
        rail_range: Set 2 is run a second time ("set2_rail") with the rail travel stated as
            ``[-rail_range, rail_range]`` [m], so that no scheme reaches the rail's stop; the
            original run ("set2") keeps the assumed +-0.5 m.
        gain_bound: Run the design-tool experiment (:mod:`kinverse.paper.design`).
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
    rail_range: float = 0.6
    gain_bound: bool = True

    def __post_init__(self) -> None:
        for name in ("dt", "gain", "threshold", "speed", "distance", "half_length", "rail_range"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a positive finite number, got {_shown(value)}")
        if not (_is_number(self.height) and math.isfinite(self.height)):
            raise InputError(f"height must be a finite number, got {_shown(self.height)}")
        if self.dt > 0.05:
            raise InputError(f"dt = {self.dt} s is too coarse for these experiments (at most 0.05 s)")
        for name in ("sweep_distances", "sweep_gains"):
            values = getattr(self, name)
            ok = isinstance(values, (tuple, list)) and values and all(
                _is_number(v) and math.isfinite(v) and v > 0 for v in values)
            if self.sweep and not ok:
                raise InputError(f"{name} must be a tuple of positive finite numbers, got {values!r}"[:200])
        for d in (self.distance, *(self.sweep_distances if self.sweep else ())):
            _check_reachable(set1_points(d, self.height, self.half_length), f"set 1 line at {d} m")
        _check_reachable(set2_points(self.height), "set 2 line")



# ---------------------------------------------------------------------------- geometry
def set1_points(distance: float, height: float, half_length: float) -> tuple[FloatArray, FloatArray]:
    return np.array([-half_length, distance, height]), np.array([half_length, distance, height])


def set2_points(height: float) -> tuple[FloatArray, FloatArray]:
    return np.array([-0.3, 0.3, height]), np.array([0.3, -0.3, height])


def _check_reachable(points: tuple[FloatArray, FloatArray], what: str) -> None:
    """Every point of the segment within the arm's reach from the shoulder (q1 = 0)."""
    shoulder = np.array([0.0, 0.0, _HEIGHT])
    for s in np.linspace(0.0, 1.0, 101):
        p = points[0] + s * (points[1] - points[0])
        if np.linalg.norm(p - shoulder) > 0.98 * (_L2 + _L3):
            raise InputError(f"{what} leaves the workspace: {np.round(p, 3).tolist()} is "
                             f"{np.linalg.norm(p - shoulder):.3f} m from the shoulder, the reach is {_L2 + _L3} m")


def arm_configuration(position: ArrayLike, rail: float = 0.0) -> FloatArray:
    """Closed-form q2, q3, q4 [rad] that put the DEXTER-like tool at ``position`` (elbow up).

    The forward kinematics of the assumed geometry (``docs/paper.md``): r = L2 cos q3 +
    L3 cos(q3 + q4), p = (q1 - r sin q2, r cos q2, h + L2 sin q3 + L3 sin(q3 + q4)).
    """
    x, y, z = (float(v) for v in np.asarray(position, dtype=float).reshape(3))
    q2 = math.atan2(-(x - rail), y)
    r = math.hypot(x - rail, y)
    c4 = (r * r + (z - _HEIGHT) ** 2 - _L2**2 - _L3**2) / (2 * _L2 * _L3)
    q4 = -math.acos(max(-1.0, min(1.0, c4)))
    q3 = math.atan2(z - _HEIGHT, r) - math.atan2(_L3 * math.sin(q4), _L2 + _L3 * math.cos(q4))
    return np.array([q2, q3, q4])


def line(start: FloatArray, end: FloatArray, settings: Settings) -> trajectories.Trajectory:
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


# ---------------------------------------------------------------------------- the sets
def dexter(rail_range: float | None = None) -> Robot:
    """The DEXTER-like arm; with ``rail_range`` [m] its rail travels [-rail_range, rail_range]."""
    robot = robots.load("dexter")
    if rail_range is None:
        return robot
    rail = dataclasses.replace(robot.joints[0], lower=-float(rail_range), upper=float(rail_range))
    return Robot(joints=(rail, *robot.joints[1:]), base=robot.base, tool=robot.tool, name=robot.name,
                 source=robot.source, home=robot.home)


def shared_gains(robot: Robot, q0: FloatArray, settings: Settings) -> FloatArray:
    """Adjusted-scheme gains k max(||j_i(q0)||, eps): equal to the plain gains at the start."""
    norms = column_norms(robot.jacobian(q0), rows=(0, 1, 2))
    return settings.gain * np.maximum(norms, settings.threshold)


def set1(settings: Settings, distance: float) -> tuple[Robot, trajectories.Trajectory, FloatArray, float]:
    """Set 1: the arm with the rail locked, the line, q0 on it, the time of closest approach [s]."""
    arm = robots.load("dexter").lock({"q1_rail": 0.0})
    start, end = set1_points(distance, settings.height, settings.half_length)
    trajectory = line(start, end, settings)
    return arm, trajectory, arm_configuration(start), 0.5 * trajectory.duration


def set2(settings: Settings, rail_range: float | None = None) -> tuple[Robot, trajectories.Trajectory,
                                                                      FloatArray, float]:
    """Set 2: the arm with the rail free, the line, q0 on it, the time of the plane crossing [s]."""
    robot = dexter(rail_range)
    start, end = set2_points(settings.height)
    trajectory = line(start, end, settings)
    q0 = np.concatenate([[0.0], arm_configuration(start)])
    return robot, trajectory, q0, 0.5 * trajectory.duration
