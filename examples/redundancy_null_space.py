"""Redundancy: a secondary objective in the null space of the task (Eq. 1.3).

Panda has 7 joints; a position task uses 3 of them, leaving a 4-dimensional null space.
The closed-loop pseudo-inverse q̇ = J†(ẋ̂ + K e) + (I − J†J) q̇0 spends it on q̇0: here the
joint-limit avoidance of Liégeois (1977) and the manipulability gradient of Yoshikawa (1985).
The projector keeps the task untouched: the tracking error is the same with and without q̇0.

Run: python examples/redundancy_null_space.py      (KINVERSE_EXAMPLES_QUICK=1 for a short run)
"""

import os

import numpy as np

import kinverse
from kinverse import robots, trajectories
from kinverse.clik.controllers import JointLimitAvoidance, ManipulabilityGradient

quick = os.environ.get("KINVERSE_EXAMPLES_QUICK") == "1"
robot = robots.load("panda")
q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
p0 = robot.fk(q0)[:3, 3]
line = trajectories.line(p0, p0 + [0.0, 0.3, -0.1], duration=1.0 if quick else 3.0, dt=2e-3)


def limit_margin(q):
    """Smallest distance to a limit, as a fraction of each joint's range (0 = at a limit)."""
    span = robot.upper - robot.lower
    return float(np.min(np.minimum(q - robot.lower, robot.upper - q) / span))


controllers = {
    "no null-space term": kinverse.PseudoInverse(20.0),
    "joint-limit avoidance": kinverse.PseudoInverse(20.0, null_space=JointLimitAvoidance(robot, gain=50.0)),
    "manipulability gradient": kinverse.PseudoInverse(20.0,
                                                      null_space=ManipulabilityGradient(robot, gain=5.0)),
}
results = {}
for name, controller in controllers.items():
    result = kinverse.track(robot, line, q0, controller)
    results[name] = result
    w = kinverse.manipulability(robot.jacobian(result.q[-1]), (0, 1, 2))
    print(f"{name:24s} max error {result.error_norm.max():.2e} m, final limit margin "
          f"{limit_margin(result.q[-1]):.3f}, final manipulability {w:.4f}")

plain = results["no null-space term"]
for name in ("joint-limit avoidance", "manipulability gradient"):
    other = results[name]
    # The null-space motion changes q but not the tool path.
    assert np.abs(other.q[-1] - plain.q[-1]).max() > 1e-3
    assert other.error_norm.max() < 1e-3
assert limit_margin(results["joint-limit avoidance"].q[-1]) > limit_margin(plain.q[-1])
w_plain, w_grad = (kinverse.manipulability(robot.jacobian(results[k].q[-1]), (0, 1, 2))
                   for k in ("no null-space term", "manipulability gradient"))
assert w_grad > w_plain
print("the null-space terms moved the joints without disturbing the task: ok")
