"""Track a circle with the closed loop and look at the run: error, joints, conditioning, arm.

The tool of a UR5 follows one turn of a 10 cm circle in a vertical plane with the
singularity-robust Jacobian transpose (Eq. 2.3-2.4); kinverse.plotting draws the standard
figures of the run, and an animation.

Run: python examples/track_circle.py [OUTPUT_FOLDER]   (KINVERSE_EXAMPLES_QUICK=1: a short animation)
The same from the shell:
    kinverse track ur5 --circle 0.4 0.1 0.4 0.1 --normal 1 0 0 --out circle --gif
"""

import os
import pathlib
import sys

import numpy as np

import kinverse
from kinverse import robots, trajectories

quick = os.environ.get("KINVERSE_EXAMPLES_QUICK") == "1"
out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "example-output") / "track_circle"

robot = robots.load("ur5")
centre, radius, normal = np.array([0.4, 0.1, 0.4]), 0.1, np.array([1.0, 0.0, 0.0])
dt = 1e-3  # [s]
circle = trajectories.circle(centre, radius, normal, duration=4.0, dt=dt)

# A start configuration on the circle, found off-line by the same loop (DLS, damped Newton steps).
q_guess = np.array([0.3, -1.2, 1.5, -1.0, 1.2, 0.4])
start = kinverse.converge(robot, circle.poses[0], q_guess, kinverse.DampedLeastSquares(0.5, damping=1e-2))
assert start.success, start

controller = kinverse.JacobianTranspose(200.0, robust=True)
result = kinverse.track(robot, circle, start.q[-1], controller, dt=dt)
print(result)
print(f"max error {result.error_norm.max() * 1e3:.2f} mm, final {result.error_norm[-1] * 1e3:.3f} mm")
for event in result.events[:5]:
    print("event:", event)
assert result.success and result.error_norm.max() < 0.01

try:
    from kinverse import plotting

    figures = plotting.track_figures(robot, result, tolerance=1e-3)
except kinverse.MissingDependencyError as exc:  # matplotlib is the optional 'plot' extra
    print(exc)
    sys.exit(0)
out.mkdir(parents=True, exist_ok=True)
for name, fig in figures.items():
    print("wrote", plotting.save_figure(fig, out / f"{name}.png"))
plotting.save_animation(robot, result.t, result.q, out / "run.gif", desired=result.desired_poses,
                        frames=8 if quick else 60)
print("wrote", out / "run.gif")
