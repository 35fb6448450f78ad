"""Limit-pinned IK targets and the real arms of example-robot-data, for bench_ik.py and bench_paths.py.

A limit-pinned configuration is uniform within the limits, then each joint is set to its
lower or upper limit (half and half) with probability 0.4; the target is its FK. Real
arms sit on their stops all the time, and such targets are where a solver that treats
limits as an afterthought fails.
"""

from __future__ import annotations

import importlib.metadata
import time
from pathlib import Path

import numpy as np
from peers import RobotSpec

from kinverse import Robot, solve

PIN_PROBABILITY = 0.4


def _robots_dir() -> str | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    return str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))


def real_arms() -> dict[str, RobotSpec]:
    """Humanoid and mobile-manipulator arms (7 joints each) of example-robot-data, if installed."""
    d = _robots_dir()
    if d is None:
        return {}
    return {
        "talos_left": RobotSpec("talos_left", f"{d}/talos_data/robots/talos_reduced.urdf", "torso_2_link",
                                "arm_left_7_link"),
        "talos_right": RobotSpec("talos_right", f"{d}/talos_data/robots/talos_reduced.urdf", "torso_2_link",
                                 "arm_right_7_link"),
        "tiago": RobotSpec("tiago", f"{d}/tiago_description/robots/tiago_no_hand.urdf", "torso_lift_link",
                           "arm_7_link"),
        "baxter_left": RobotSpec("baxter_left", f"{d}/baxter_description/urdf/baxter.urdf", "torso", "left_gripper"),
        "pr2_right": RobotSpec("pr2_right", f"{d}/pr2_description/urdf/pr2.urdf", "torso_lift_link",
                               "r_wrist_roll_link"),
    }


def for_peers(spec: RobotSpec, folder: str) -> RobotSpec:
    """A copy of an example-robot-data URDF with ``package://`` mesh URIs made absolute.

    roboticstoolbox runs xacro on every URDF, which fails on a package it cannot find;
    kinverse and pinocchio ignore meshes. The kinematics are untouched.
    """
    d = _robots_dir()
    if d is None or not spec.urdf.startswith(d):
        return spec
    text = Path(spec.urdf).read_text(encoding="utf-8")
    path = Path(folder) / f"{spec.name}.urdf"
    path.write_text(text.replace("package://example-robot-data/", str(Path(d).parent) + "/"), encoding="utf-8")
    return RobotSpec(spec.name, str(path), spec.base, spec.tip)


def load_arm(spec: RobotSpec) -> Robot:
    return Robot.from_urdf(spec.urdf, spec.base, spec.tip)


def sampling_box(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The limits, with [-pi, pi] where a joint is unlimited."""
    return np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)


def pinned_configurations(robot: Robot, rng: np.random.Generator, N: int, p: float = PIN_PROBABILITY) -> np.ndarray:
    """(N, n) configurations, each joint on a (finite) limit with probability p."""
    lo, hi = sampling_box(robot)
    Q = rng.uniform(lo, hi, (N, robot.dof))
    pin = rng.random((N, robot.dof)) < p
    limit = np.where(rng.random((N, robot.dof)) < 0.5, robot.lower, robot.upper)
    pin &= np.isfinite(limit)
    Q[pin] = limit[pin]
    return Q


def time_solves(call, targets, starts):
    """(success (N,), times (N,) [s]) of call(T, q0) -> (q or None), with 5 warm-up calls."""
    for k in range(min(5, len(targets))):
        call(targets[-1 - k], starts[-1 - k])
    times = np.empty(len(targets))
    qs = []
    for k in range(len(targets)):
        t = time.perf_counter()
        qs.append(call(targets[k], starts[k]))
        times[k] = time.perf_counter() - t
    return qs, times


def kinverse_default(robot: Robot):
    """kinverse's default solve (``joint_limits="reject"``, no time budget), one seed per call."""
    counter = {"k": 0}

    def call(T, q0):
        counter["k"] += 1
        r = solve(robot, T, q0, seed=counter["k"])
        return r.q if r.success else None

    return call
