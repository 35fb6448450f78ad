"""Solve for a full tool pose (position and orientation), and what failure looks like.

``kinverse.solve`` defaults to Levenberg-Marquardt with error-dependent damping (Sugihara
2011) and random restarts within the joint limits; a seed makes it deterministic. Not
reaching the target is a result (``success=False`` with a reason), not an exception.

Run: python examples/full_pose_solve.py
"""

import numpy as np

import kinverse
from kinverse import robots
from kinverse.transforms import rpy_to_matrix, so3_log, transform

panda = robots.load("panda")

# A pose: 45 cm ahead, 10 cm to the side, 40 cm up, the tool pointing down (roll = pi).
target = transform(rpy_to_matrix(np.pi, 0.0, np.pi / 4), [0.45, 0.1, 0.4])
result = kinverse.solve(panda, target, seed=1)
print(result)
assert result.success

# Check the answer with forward kinematics, independently of the solver's own claim.
T = panda.fk(result.q)
position_error = np.linalg.norm(T[:3, 3] - target[:3, 3])
orientation_error = np.linalg.norm(so3_log(target[:3, :3] @ T[:3, :3].T))
print(f"FK check: {position_error:.2e} m, {orientation_error:.2e} rad; "
      f"within limits: {panda.within_limits(result.q)}")
assert position_error < 1e-5 and orientation_error < 1e-4 and panda.within_limits(result.q)

# Same seed, same answer (the restarts come from a counter-based generator).
assert np.array_equal(kinverse.solve(panda, target, seed=1).q, result.q)

# Other tasks: position only, or position plus the tool's z axis (free rotation about it).
for task in (kinverse.Task.position(), kinverse.Task.position_and_axis("z")):
    r = kinverse.solve(panda, target, task=task, seed=1)
    print(f"{task.name:24s} success {r.success}, {r.iterations} iterations, {r.time * 1e3:.2f} ms")

# Out of reach: the closest configuration found, success False and why.
far = transform(np.eye(3), [2.0, 0.0, 0.5])
miss = kinverse.solve(panda, far, max_restarts=5, seed=1)
print(f"out of reach: success {miss.success}, reason {miss.reason!r}, "
      f"position error {miss.position_error:.3f} m")
assert not miss.success
