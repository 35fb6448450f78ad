"""Solve many targets at once: ``kinverse.solve_batch``, compiled and on several threads.

Targets are the forward kinematics of random configurations within the limits (the TRAC-IK
protocol), so every one is reachable; the solutions are checked with forward kinematics.
Row i of the batch equals ``kinverse.solve`` of target i with seed ``seed + i``.

Run: python examples/batch_solve.py          (KINVERSE_EXAMPLES_QUICK=1: 50 targets)
"""

import os

import numpy as np

import kinverse
from kinverse import robots
from kinverse.transforms import so3_log

quick = os.environ.get("KINVERSE_EXAMPLES_QUICK") == "1"
count = 50 if quick else 2000
robot = robots.load("ur5")
rng = np.random.default_rng(7)
q_true = rng.uniform(robot.lower, robot.upper, size=(count, robot.dof))
targets = robot.fk(q_true)  # (count, 4, 4)

batch = kinverse.solve_batch(robot, targets, seed=100)
print(f"{count} targets: {batch.success_rate:.1%} solved in {batch.elapsed * 1e3:.1f} ms "
      f"({count / batch.elapsed:,.0f} solves/s), mean {batch.iterations.mean():.1f} iterations")

# An independent check of every claimed success.
T = robot.fk(batch.q)
position = np.linalg.norm(T[:, :3, 3] - targets[:, :3, 3], axis=1)
orientation = np.array([np.linalg.norm(so3_log(a[:3, :3] @ b[:3, :3].T)) for a, b in zip(targets, T)])
ok = batch.success
assert np.all(position[ok] < 1e-5) and np.all(orientation[ok] < 1e-4)
assert batch.success_rate > 0.95

# Row i is solve(target i, seed 100 + i).
single = kinverse.solve(robot, targets[3], seed=103)
assert np.array_equal(single.q, batch.q[3])
print("row 3 equals kinverse.solve(targets[3], seed=103): ok")

# Positions only: (N, 3) targets give a position task.
positions = kinverse.solve_batch(robot, targets[:, :3, 3], seed=100)
print(f"position-only batch: {positions.success_rate:.1%} solved")
